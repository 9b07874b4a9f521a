//! The iceoryx2 transport of the pipeline (DESIGN.md, IPC), shared by every stage binary so
//! that publishers and subscribers agree on each service's settings (iceoryx2 refuses to open
//! a service whose settings differ from its creator's).
//!
//! Each service is publish-subscribe over `[u8]` (one envelope per sample, written straight
//! into the loaned sample) paired with an event service: `publish` notifies after `send`, so a
//! subscriber waits on a WaitSet instead of polling.

use crate::{decode, encode_into, encoded_len, DecodeError, Header, Message};
use iceoryx2::port::notifier::Notifier;
use iceoryx2::port::publisher::Publisher as IoxPublisher;
use iceoryx2::port::subscriber::Subscriber as IoxSubscriber;
use iceoryx2::port::update_connections::UpdateConnections;
use iceoryx2::port::{BackpressureAction, BackpressureInfo};
use iceoryx2::prelude::*;
use iceoryx2::service::port_factory::event::PortFactory as EventFactory;
use iceoryx2::service::port_factory::publish_subscribe::PortFactory as PubSubFactory;
use iceoryx2::waitset::WaitSetRunResult;

/// Frames a publisher keeps for subscribers that start (or restart) late.
pub const HISTORY: usize = 8;
/// Frames a subscriber can hold unread: room for two pacing windows ([`WINDOW`]). A stage
/// that restarts publishes up to a window of frames before it has heard how far downstream
/// has come (they may all be frames downstream already has), then a window beyond that. Its
/// new connection to a subscriber holds them until the subscriber's end connects (at the
/// subscriber's next receive, which may be a whole fusion away); iceoryx2 cannot hold a
/// publisher back for a subscriber not yet connected, so a sample sent while that queue is
/// full is lost, silently (`NoConnectedReceiverAndBufferIsFull`).
pub const BUFFER: usize = 2 * HISTORY;
/// Publishers per service: the running stage plus a swapped-in replacement.
pub const MAX_PUBLISHERS: usize = 2;
/// Subscribers per service: the consumer, a recorder, a replacement, a monitor, and the
/// upstream stages that pace themselves by it ([`Progress`]) with their replacements.
pub const MAX_SUBSCRIBERS: usize = 8;
/// How long a publisher waits for a full subscriber before that subscriber loses the frame.
pub const BACKPRESSURE_LIMIT: core::time::Duration = core::time::Duration::from_secs(120);
/// First allocation of a publisher's sample memory; it grows by powers of two.
pub const INITIAL_SLICE_LEN: usize = 1 << 20;

pub type Node = iceoryx2::node::Node<ipc::Service>;

#[derive(Debug, thiserror::Error)]
pub enum IpcError {
    #[error("iceoryx2: {0}")]
    Iceoryx(String),
    #[error(transparent)]
    Encode(#[from] crate::EncodeError),
}

fn iox(e: impl core::fmt::Debug) -> IpcError {
    IpcError::Iceoryx(format!("{e:?}"))
}

/// Creates this process's node. Silences iceoryx2's own log (it warns when no config file
/// exists, which is the normal case), and removes what dead processes left behind, so that a
/// killed stage never stops the next run from starting.
pub fn node(name: &str) -> Result<Node, IpcError> {
    set_log_level(LogLevel::Error);
    let node = NodeBuilder::new()
        .name(&NodeName::new(name).map_err(iox)?)
        .signal_handling_mode(SignalHandlingMode::HandleTerminationRequests)
        .create::<ipc::Service>()
        .map_err(iox)?;
    let _ = node.try_cleanup_dead_nodes();
    Ok(node)
}

/// Removes the files every dead node left behind (a process killed before it could clean up),
/// as the launcher does before it starts a pipeline; returns how many were removed, and for each
/// that could not be (another user's, in use, or left half-made by a process killed while it
/// created its node) its files and iceoryx2's reason.
pub fn remove_dead_nodes() -> Result<(usize, Vec<String>), IpcError> {
    set_log_level(LogLevel::Error);
    let (mut removed, mut failed) = (0, Vec::new());
    iceoryx2::node::Node::<ipc::Service>::list(Config::global_config(), |state| {
        if let NodeState::Dead(view) = state {
            // Its files are named by its id's value, under the nodes' directory.
            let id = iceoryx2::node::NodeView::id(&view).value();
            match view.try_remove_stale_resources() {
                Ok(_) => removed += 1,
                Err(e) => failed.push(format!(
                    "{}/{id}*: {e:?}",
                    Config::global_config().global.node_dir()
                )),
            }
        }
        CallbackProgression::Continue
    })
    .map_err(iox)?;
    Ok((removed, failed))
}

fn pubsub(node: &Node, service: &str) -> Result<PubSubFactory<ipc::Service, [u8], ()>, IpcError> {
    node.service_builder(&service.try_into().map_err(iox)?)
        .publish_subscribe::<[u8]>()
        .history_size(HISTORY)
        .subscriber_max_buffer_size(BUFFER)
        .max_publishers(MAX_PUBLISHERS)
        .max_subscribers(MAX_SUBSCRIBERS)
        // A full subscriber holds its publisher back instead of losing its oldest frame: a
        // stereo movie's eyes run far ahead of the fusion.
        .enable_safe_overflow(false)
        .open_or_create()
        .map_err(iox)
}

fn event(node: &Node, service: &str) -> Result<EventFactory<ipc::Service>, IpcError> {
    node.service_builder(
        &format!("{service}/event")
            .as_str()
            .try_into()
            .map_err(iox)?,
    )
    .event()
    .open_or_create()
    .map_err(iox)
}

/// Publishes messages of one service.
pub struct Publisher {
    publisher: IoxPublisher<ipc::Service, [u8], ()>,
    notifier: Notifier<ipc::Service>,
}

impl Publisher {
    pub fn new(node: &Node, service: &str) -> Result<Self, IpcError> {
        let publisher = pubsub(node, service)?
            .publisher_builder()
            .initial_max_slice_len(INITIAL_SLICE_LEN)
            .allocation_strategy(AllocationStrategy::PowerOfTwo)
            .backpressure_strategy(BackpressureStrategy::RetryUntilDelivered)
            .set_backpressure_handler(|info: &BackpressureInfo| {
                // A subscriber that has not read for this long is stuck or gone: it loses the
                // frame rather than stalling the pipeline for ever.
                if info.elapsed_time > BACKPRESSURE_LIMIT {
                    BackpressureAction::DiscardData
                } else {
                    BackpressureAction::Retry
                }
            })
            .create()
            .map_err(iox)?;
        let notifier = event(node, service)?
            .notifier_builder()
            .create()
            .map_err(iox)?;
        Ok(Publisher {
            publisher,
            notifier,
        })
    }

    /// Encodes `message` straight into a loaned sample, sends it and wakes the subscribers.
    /// Returns the bytes sent.
    pub fn publish<M: Message>(&self, message: &M, timestamp_ns: u64) -> Result<usize, IpcError> {
        let len = encoded_len(message)?;
        let mut sample = self.publisher.loan_slice(len).map_err(iox)?;
        encode_into(message, timestamp_ns, sample.payload_mut())?;
        sample.send().map_err(iox)?;
        self.notifier.notify().map_err(iox)?;
        Ok(len)
    }

    /// Sends an already encoded envelope as it is (a replayed recording) and wakes the
    /// subscribers; they check it as they check any message.
    pub fn publish_bytes(&self, bytes: &[u8]) -> Result<usize, IpcError> {
        let mut sample = self.publisher.loan_slice(bytes.len()).map_err(iox)?;
        sample.payload_mut().copy_from_slice(bytes);
        sample.send().map_err(iox)?;
        self.notifier.notify().map_err(iox)?;
        Ok(bytes.len())
    }

    /// Delivers history to subscribers that connected since the last send.
    pub fn update_connections(&self) -> Result<(), IpcError> {
        self.publisher.update_connections().map_err(iox)
    }
}

/// One received message: its header, the decoded message and its size on the wire; or why
/// it did not decode.
pub type Received<M> = Result<(Header, M, usize), DecodeError>;

/// How far the stage downstream has come, for a stage that paces itself by it (issue 17, no
/// frame lost): a stage publishes frame n only once the stage downstream has published frame
/// n − `window` (or, before it has published anything, while n is within `window` of the first
/// frame). The frames downstream has received and not finished are then never more than
/// `window` + 1 behind the newest published, so with `window` below [`HISTORY`] a restarted or
/// swapped downstream stage finds every one of them in the publisher's history.
pub struct Progress {
    subscriber: Subscriber,
    newest: Option<u64>,
    first: Option<u64>,
    window: u64,
}

/// The window the launcher gives the stages it starts: everything a restart must recover stays
/// in the history.
pub const WINDOW: u64 = HISTORY as u64 - 1;

impl Progress {
    /// Follows the messages of `service` (the downstream stage's output).
    pub fn new(node: &Node, service: &str, window: u64) -> Result<Self, IpcError> {
        Ok(Progress {
            subscriber: Subscriber::new(node, service)?,
            newest: None,
            first: None,
            window,
        })
    }

    /// The newest frame downstream has published (reading every waiting header).
    pub fn newest(&mut self) -> Result<Option<u64>, IpcError> {
        let _ = self.subscriber.listener.try_wait(|_| {});
        while let Some(sample) = self.subscriber.subscriber.receive().map_err(iox)? {
            if let Ok(header) = crate::decode_header(sample.payload()) {
                self.newest = self.newest.max(Some(header.frame));
            }
        }
        Ok(self.newest)
    }

    /// Whether downstream has already published frame `frame` (or a later one): a stage that
    /// restarted resumes there, since downstream needs nothing of it before.
    pub fn passed(&mut self, frame: u64) -> Result<bool, IpcError> {
        Ok(self.newest()?.is_some_and(|done| frame <= done))
    }

    /// Waits until frame `frame` may be published by `publisher`; false when the process was
    /// asked to stop. Meanwhile `publisher` serves its history to subscribers that connect (a
    /// restarted downstream stage, which is what the wait is for).
    pub fn wait_for_turn(&mut self, frame: u64, publisher: &Publisher) -> Result<bool, IpcError> {
        let first = *self.first.get_or_insert(frame);
        loop {
            let allowed = match self.newest()? {
                Some(done) => frame <= done + self.window,
                None => frame < first + self.window,
            };
            if allowed {
                return Ok(true);
            }
            publisher.update_connections()?;
            if !wait_for_any(&[&self.subscriber], core::time::Duration::from_millis(200))? {
                return Ok(false);
            }
        }
    }
}

/// Receives messages of one service; `listener` is attached to a WaitSet by the caller.
pub struct Subscriber {
    subscriber: IoxSubscriber<ipc::Service, [u8], ()>,
    pub listener: iceoryx2::port::listener::Listener<ipc::Service>,
}

impl Subscriber {
    pub fn new(node: &Node, service: &str) -> Result<Self, IpcError> {
        let subscriber = pubsub(node, service)?
            .subscriber_builder()
            .create()
            .map_err(iox)?;
        let listener = event(node, service)?
            .listener_builder()
            .create()
            .map_err(iox)?;
        Ok(Subscriber {
            subscriber,
            listener,
        })
    }

    /// The next message, if one is waiting: `Some(Err(..))` for a malformed one, which the
    /// caller logs and skips.
    pub fn receive<M: Message>(&self) -> Result<Option<Received<M>>, IpcError> {
        // Drain the wake-ups; the samples themselves are what counts.
        let _ = self.listener.try_wait(|_| {});
        let Some(sample) = self.subscriber.receive().map_err(iox)? else {
            return Ok(None);
        };
        let bytes = sample.payload();
        Ok(Some(decode::<M>(bytes).map(|(h, m)| (h, m, bytes.len()))))
    }
}

impl Subscriber {
    /// The next sample's bytes, undecoded (for a recorder), if one is waiting.
    pub fn receive_bytes(&self) -> Result<Option<Vec<u8>>, IpcError> {
        let _ = self.listener.try_wait(|_| {});
        Ok(self
            .subscriber
            .receive()
            .map_err(iox)?
            .map(|s| s.payload().to_vec()))
    }
}

/// Waits until one of `subscribers` is notified or `timeout` passes. False when the process
/// was asked to stop (SIGINT, SIGTERM).
pub fn wait_for_any(
    subscribers: &[&Subscriber],
    timeout: core::time::Duration,
) -> Result<bool, IpcError> {
    let waitset = WaitSetBuilder::new()
        .create::<ipc::Service>()
        .map_err(iox)?;
    let mut guards = Vec::with_capacity(subscribers.len());
    for s in subscribers {
        guards.push(waitset.attach_notification(&s.listener).map_err(iox)?);
    }
    let result = waitset
        .wait_and_process_once_with_timeout(|_| CallbackProgression::Continue, timeout)
        .map_err(iox)?;
    drop(guards);
    Ok(!matches!(
        result,
        WaitSetRunResult::TerminationRequest | WaitSetRunResult::Interrupt
    ))
}
