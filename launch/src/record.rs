//! Recordings of the messages between stages, in MCAP (the container of ROS 2 bags and
//! Foxglove): one channel per service, named by its canonical service name; each message is
//! the protocol envelope as it travelled (message encoding `stereopsis-envelope`), logged at
//! the time the recorder received it, published at the envelope's capture timestamp. The
//! schema of a channel names the message kind and the protocol version. A `stereopsis.run`
//! metadata record keeps what a replay needs to reproduce the run (disparity range, block
//! averaging, the rig file's text).

use anyhow::{Context, Result};
use protocol::{ipc, services, Side, PROTOCOL_VERSION};
use std::collections::BTreeMap;
use std::path::Path;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::{Duration, SystemTime, UNIX_EPOCH};

pub const ENCODING: &str = "stereopsis-envelope";
pub const RUN_METADATA: &str = "stereopsis.run";

/// The recorded services: (canonical service name, message kind).
pub fn channels() -> [(String, &'static str); 4] {
    [
        (services::network("", Side::Left), "RegionNetwork"),
        (services::network("", Side::Right), "RegionNetwork"),
        (services::fusion(""), "Fusion"),
        (services::mesh(""), "Mesh"),
    ]
}

fn now_ns() -> u64 {
    SystemTime::now()
        .duration_since(UNIX_EPOCH)
        .map_or(0, |d| d.as_nanos() as u64)
}

/// A recorder running on its own thread until stopped.
pub struct Recorder {
    stop: Arc<AtomicBool>,
    thread: Option<std::thread::JoinHandle<Result<u64>>>,
}

impl Recorder {
    /// Subscribes to the four services under `prefix` and records into `path`. Returns once
    /// subscribed, so that nothing published afterwards is missed.
    pub fn start(
        path: &Path,
        prefix: &str,
        metadata: BTreeMap<String, String>,
    ) -> Result<Recorder> {
        let file = std::fs::File::create(path)
            .with_context(|| format!("{}: cannot create the recording", path.display()))?;
        let stop = Arc::new(AtomicBool::new(false));
        let (ready_tx, ready_rx) = std::sync::mpsc::channel::<Result<()>>();
        let flag = Arc::clone(&stop);
        let prefix = prefix.to_string();
        let path_name = path.display().to_string();
        let thread = std::thread::spawn(move || -> Result<u64> {
            let setup = || -> Result<_> {
                let node = ipc::node("launch_recorder").context("starting iceoryx2")?;
                let mut writer = mcap::Writer::new(std::io::BufWriter::new(file))
                    .context("starting the recording")?;
                writer
                    .write_metadata(&mcap::records::Metadata {
                        name: RUN_METADATA.into(),
                        metadata,
                    })
                    .context("writing the recording")?;
                let mut subscribers = Vec::new();
                for (service, kind) in channels() {
                    let schema = writer
                        .add_schema(
                            &format!("stereopsis.{kind}"),
                            "text",
                            format!("stereopsis protocol version {PROTOCOL_VERSION}: 28-byte envelope (magic STRP, version, kind, frame, timestamp, body length) then the bincode body of {kind}").as_bytes(),
                        )
                        .context("writing the recording")?;
                    let channel = writer
                        .add_channel(schema, &service, ENCODING, &BTreeMap::new())
                        .context("writing the recording")?;
                    let name = format!("{prefix}{service}");
                    let subscriber = ipc::Subscriber::new(&node, &name)
                        .with_context(|| format!("subscribing to {name}"))?;
                    subscribers.push((subscriber, channel));
                }
                Ok((node, writer, subscribers))
            };
            let (_node, mut writer, subscribers) = match setup() {
                Ok(s) => {
                    let _ = ready_tx.send(Ok(()));
                    s
                }
                Err(e) => {
                    let _ = ready_tx.send(Err(anyhow::anyhow!("{e:#}")));
                    return Err(e);
                }
            };
            let mut sequence = 0u32;
            let mut drained_after_stop = false;
            loop {
                let stopping = flag.load(Ordering::SeqCst);
                let refs: Vec<&ipc::Subscriber> = subscribers.iter().map(|(s, _)| s).collect();
                ipc::wait_for_any(&refs, Duration::from_millis(50))?;
                let mut any = false;
                for (subscriber, channel) in &subscribers {
                    while let Some(bytes) = subscriber.receive_bytes()? {
                        any = true;
                        let published =
                            protocol::decode_header(&bytes).map_or(0, |h| h.timestamp_ns);
                        let header = mcap::records::MessageHeader {
                            channel_id: *channel,
                            sequence,
                            log_time: now_ns(),
                            publish_time: published,
                        };
                        writer
                            .write_to_known_channel(&header, &bytes)
                            .with_context(|| format!("{path_name}: cannot write the recording"))?;
                        sequence += 1;
                    }
                }
                if stopping && !any {
                    if drained_after_stop {
                        break;
                    }
                    drained_after_stop = true;
                }
            }
            writer
                .finish()
                .with_context(|| format!("{path_name}: cannot finish the recording"))?;
            Ok(sequence as u64)
        });
        ready_rx.recv().context("the recorder thread ended")??;
        Ok(Recorder {
            stop,
            thread: Some(thread),
        })
    }

    /// Takes what is still waiting, closes the file; returns the messages recorded.
    pub fn finish(mut self) -> Result<u64> {
        self.stop.store(true, Ordering::SeqCst);
        match self.thread.take().map(|t| t.join()) {
            Some(Ok(result)) => result,
            _ => anyhow::bail!("the recorder thread panicked"),
        }
    }
}

/// One recorded message.
pub struct Recorded {
    pub topic: String,
    pub log_time: u64,
    pub bytes: Vec<u8>,
}

/// A recording read back: its run metadata and its messages in log-time order.
pub struct Recording {
    pub metadata: BTreeMap<String, String>,
    pub messages: Vec<Recorded>,
}

pub fn read(path: &Path) -> Result<Recording> {
    let bytes = std::fs::read(path)
        .with_context(|| format!("{}: cannot read the recording", path.display()))?;
    let mut messages = Vec::new();
    for m in mcap::MessageStream::new(&bytes)
        .with_context(|| format!("{}: not an MCAP recording", path.display()))?
    {
        let m = m.with_context(|| format!("{}: damaged recording", path.display()))?;
        messages.push(Recorded {
            topic: m.channel.topic.clone(),
            log_time: m.log_time,
            bytes: m.data.into_owned(),
        });
    }
    messages.sort_by_key(|m| m.log_time);
    let mut metadata = BTreeMap::new();
    for record in mcap::read::LinearReader::new(&bytes)
        .with_context(|| format!("{}: not an MCAP recording", path.display()))?
    {
        if let Ok(mcap::records::Record::Metadata(m)) = record {
            if m.name == RUN_METADATA {
                metadata = m.metadata;
            }
        }
    }
    Ok(Recording { metadata, messages })
}
