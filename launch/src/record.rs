//! Recordings of the messages between stages, in MCAP (the container of ROS 2 bags and
//! Foxglove), written through the `foxglove` crate: one channel per service, named by its
//! canonical service name; each message is the protocol envelope as it travelled (message
//! encoding `stereopsis-envelope`), logged (and published) at the time the recorder received
//! it; the envelope keeps the capture timestamp. The schema of a channel names the message kind
//! and the protocol version. A `stereopsis.run` metadata record keeps what a replay needs to
//! reproduce the run (disparity range, block averaging, the rig file's text). Beside them, the
//! same messages in Foxglove's own schemas ([`crate::foxglove`]), which the live server serves
//! too; a replay reads our channels only.

use anyhow::{Context, Result};
use protocol::{ipc, services, Side, PROTOCOL_VERSION};
use std::collections::BTreeMap;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::{Duration, SystemTime, UNIX_EPOCH};

pub use launch::recording::{read, Recorded, Recording, ENCODING, RUN_METADATA};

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

/// Where the messages between the stages go besides the stages: a recording, a live Foxglove
/// server, or both.
#[derive(Debug, Clone, Default)]
pub struct Taps {
    /// The MCAP file to record into: our own channels (bit-exact, for replay) and Foxglove's.
    pub record: Option<std::path::PathBuf>,
    /// The address of the live Foxglove WebSocket server (Foxglove's channels only).
    pub live: Option<std::net::SocketAddr>,
}

impl Taps {
    pub fn any(&self) -> bool {
        self.record.is_some() || self.live.is_some()
    }
}

/// The default address of `--foxglove`: Foxglove's own default, on the loopback address.
pub const FOXGLOVE_ADDR: &str = "127.0.0.1:8765";

/// A recorder (and live Foxglove server) running on its own thread until stopped.
pub struct Recorder {
    stop: Arc<AtomicBool>,
    thread: Option<std::thread::JoinHandle<Result<u64>>>,
    server: Option<foxglove::WebSocketServerHandle>,
}

type McapHandle = foxglove::McapWriterHandle<std::io::BufWriter<std::fs::File>>;

impl Recorder {
    /// Subscribes to the four services under `prefix` and logs what arrives to `taps`. Returns
    /// once subscribed (and serving), so that nothing published afterwards is missed.
    pub fn start(
        taps: &Taps,
        prefix: &str,
        metadata: BTreeMap<String, String>,
    ) -> Result<Recorder> {
        let ctx = foxglove::Context::new();
        let mcap = match &taps.record {
            Some(path) => {
                let file = std::fs::File::create(path)
                    .with_context(|| format!("{}: cannot create the recording", path.display()))?;
                // Uncompressed, as before Foxglove's channels joined: any MCAP reader opens it.
                let options = mcap::WriteOptions::default().compression(None);
                let handle = ctx
                    .mcap_writer_with_options(options)
                    .create(std::io::BufWriter::new(file))
                    .with_context(|| format!("{}: cannot start the recording", path.display()))?;
                handle
                    .write_metadata(RUN_METADATA, metadata)
                    .with_context(|| format!("{}: cannot write the recording", path.display()))?;
                Some((handle, path.display().to_string()))
            }
            None => None,
        };
        let server = match taps.live {
            Some(addr) => Some(
                ctx.websocket_server()
                    .name("stereopsis")
                    .bind(addr.ip().to_string(), addr.port())
                    // Our envelopes mean nothing to Foxglove: the server offers its schemas only.
                    .channel_filter_fn(|c| c.message_encoding() != ENCODING)
                    .start_blocking()
                    .with_context(|| format!("cannot serve Foxglove on {addr}"))?,
            ),
            None => None,
        };
        let mut ours = Vec::new();
        for (service, kind) in channels() {
            let schema = foxglove::Schema::new(
                format!("stereopsis.{kind}"),
                "text",
                format!("stereopsis protocol version {PROTOCOL_VERSION}: 28-byte envelope (magic STRP, version, kind, frame, timestamp, body length) then the bincode body of {kind}").into_bytes(),
            );
            let channel = ctx
                .channel_builder(service.clone())
                .message_encoding(ENCODING)
                .schema(schema)
                .build_raw()
                .context("opening the recording's channels")?;
            ours.push((service, channel));
        }
        let views = crate::foxglove::Channels::new(&ctx);
        let stop = Arc::new(AtomicBool::new(false));
        let (ready_tx, ready_rx) = std::sync::mpsc::channel::<Result<()>>();
        let flag = Arc::clone(&stop);
        let prefix = prefix.to_string();
        let thread = std::thread::spawn(move || -> Result<u64> {
            // The context binds channels to sinks only while it lives.
            let _ctx = ctx;
            let setup = || -> Result<_> {
                let node = ipc::node("launch_recorder").context("starting iceoryx2")?;
                let mut subscribers = Vec::new();
                for (service, channel) in ours {
                    let name = format!("{prefix}{service}");
                    let subscriber = ipc::Subscriber::new(&node, &name)
                        .with_context(|| format!("subscribing to {name}"))?;
                    subscribers.push((subscriber, channel));
                }
                Ok((node, subscribers))
            };
            let (_node, subscribers) = match setup() {
                Ok(s) => {
                    let _ = ready_tx.send(Ok(()));
                    s
                }
                Err(e) => {
                    let _ = ready_tx.send(Err(anyhow::anyhow!("{e:#}")));
                    return Err(e);
                }
            };
            let mut messages = 0u64;
            let mut drained_after_stop = false;
            loop {
                let stopping = flag.load(Ordering::SeqCst);
                let refs: Vec<&ipc::Subscriber> = subscribers.iter().map(|(s, _)| s).collect();
                ipc::wait_for_any(&refs, Duration::from_millis(50))?;
                let mut any = false;
                for (subscriber, channel) in &subscribers {
                    while let Some(bytes) = subscriber.receive_bytes()? {
                        any = true;
                        let log_time = now_ns();
                        channel.log_with_meta(
                            &bytes,
                            foxglove::PartialMetadata::with_log_time(log_time),
                        );
                        views.log(&bytes, log_time);
                        messages += 1;
                    }
                }
                if stopping && !any {
                    if drained_after_stop {
                        break;
                    }
                    drained_after_stop = true;
                }
            }
            finish(mcap)?;
            Ok(messages)
        });
        ready_rx.recv().context("the recorder thread ended")??;
        let recorder = Recorder {
            stop,
            thread: Some(thread),
            server,
        };
        if let (Some(port), Some(addr)) = (recorder.live_port(), taps.live) {
            eprintln!(
                "launch: Foxglove live on ws://{}:{port} (in Foxglove: Open connection, Foxglove WebSocket)",
                addr.ip()
            );
        }
        Ok(recorder)
    }

    /// The port the live Foxglove server listens on (the one asked for, or the one the system
    /// gave for port 0).
    pub fn live_port(&self) -> Option<u16> {
        self.server.as_ref().map(|s| s.port())
    }

    /// Takes what is still waiting, closes the file and the server; returns the messages
    /// between the stages that were taken.
    pub fn finish(mut self) -> Result<u64> {
        self.stop.store(true, Ordering::SeqCst);
        let result = match self.thread.take().map(|t| t.join()) {
            Some(Ok(result)) => result,
            _ => anyhow::bail!("the recorder thread panicked"),
        };
        if let Some(server) = self.server.take() {
            server.stop().wait_blocking();
        }
        result
    }
}

fn finish(mcap: Option<(McapHandle, String)>) -> Result<()> {
    if let Some((handle, path)) = mcap {
        use std::io::Write as _;
        let mut file = handle
            .close()
            .with_context(|| format!("{path}: cannot finish the recording"))?;
        file.flush()
            .with_context(|| format!("{path}: cannot finish the recording"))?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use foxglove::Decode as _;
    use std::io::{Read, Write};
    use std::net::TcpStream;

    /// One WebSocket frame from the server (never masked): (opcode, payload).
    fn read_frame(stream: &mut TcpStream) -> (u8, Vec<u8>) {
        let mut head = [0u8; 2];
        stream.read_exact(&mut head).unwrap();
        let len = match head[1] & 0x7f {
            126 => {
                let mut b = [0u8; 2];
                stream.read_exact(&mut b).unwrap();
                u16::from_be_bytes(b) as usize
            }
            127 => {
                let mut b = [0u8; 8];
                stream.read_exact(&mut b).unwrap();
                u64::from_be_bytes(b) as usize
            }
            n => n as usize,
        };
        let mut payload = vec![0u8; len];
        stream.read_exact(&mut payload).unwrap();
        (head[0] & 0x0f, payload)
    }

    /// A masked text frame from the client.
    fn send_text(stream: &mut TcpStream, text: &str) {
        let mask = [0x12u8, 0x34, 0x56, 0x78];
        let bytes = text.as_bytes();
        let mut frame = vec![0x81u8];
        if bytes.len() < 126 {
            frame.push(0x80 | bytes.len() as u8);
        } else {
            frame.push(0x80 | 126);
            frame.extend((bytes.len() as u16).to_be_bytes());
        }
        frame.extend(mask);
        frame.extend(bytes.iter().enumerate().map(|(i, b)| b ^ mask[i % 4]));
        stream.write_all(&frame).unwrap();
    }

    /// The live server answers on the loopback address as the Foxglove app expects: it
    /// advertises Foxglove's channels (not our envelopes), and an eye's network published
    /// between the stages arrives as its image.
    #[test]
    fn the_live_server_serves_an_eyes_image_to_a_foxglove_client() {
        let prefix = format!("fxlive{}/", std::process::id());
        let taps = Taps {
            record: None,
            live: Some("127.0.0.1:0".parse().unwrap()),
        };
        let recorder = Recorder::start(&taps, &prefix, BTreeMap::new()).unwrap();
        let port = recorder.live_port().unwrap();
        let mut stream = TcpStream::connect(("127.0.0.1", port)).unwrap();
        stream
            .set_read_timeout(Some(Duration::from_secs(20)))
            .unwrap();
        write!(
            stream,
            "GET / HTTP/1.1\r\nHost: 127.0.0.1:{port}\r\nUpgrade: websocket\r\nConnection: Upgrade\r\n\
             Sec-WebSocket-Key: dGhlIHNhbXBsZSBub25jZQ==\r\nSec-WebSocket-Version: 13\r\n\
             Sec-WebSocket-Protocol: foxglove.sdk.v1\r\n\r\n"
        )
        .unwrap();
        let mut response = Vec::new();
        while !response.ends_with(b"\r\n\r\n") {
            let mut byte = [0u8];
            stream.read_exact(&mut byte).unwrap();
            response.push(byte[0]);
        }
        let response = String::from_utf8_lossy(&response);
        assert!(response.starts_with("HTTP/1.1 101"), "{response}");

        // The advertisements, until the left image's channel is among them.
        let mut advertised = BTreeMap::new();
        while !advertised.contains_key("/left/image") {
            let (opcode, payload) = read_frame(&mut stream);
            if opcode != 1 {
                continue;
            }
            let op: serde_json::Value = serde_json::from_slice(&payload).unwrap();
            if op["op"] == "advertise" {
                for c in op["channels"].as_array().unwrap() {
                    let topic = c["topic"].as_str().unwrap().to_string();
                    advertised.insert(topic, (c["id"].as_u64().unwrap(), c["schemaName"].clone()));
                }
            }
        }
        assert!(
            advertised.keys().all(|t| !t.starts_with("stereopsis/")),
            "{advertised:?}"
        );
        let (id, schema) = &advertised["/left/image"];
        assert_eq!(schema, "foxglove.RawImage");
        send_text(
            &mut stream,
            &format!(r#"{{"op":"subscribe","subscriptions":[{{"id":7,"channelId":{id}}}]}}"#),
        );

        let mut network = protocol::RegionNetwork::empty(
            Side::Left,
            0,
            5,
            4,
            protocol::ExtractionParams {
                contrast: 4,
                block: 1,
                window: None,
                consume_gradient: 0,
                nearest_reach: 8,
            },
        );
        network.intensity_image = Some((0..20).collect());
        // Until the subscription has reached the server, what is published is not sent: publish
        // again until a message arrives.
        let stop = Arc::new(AtomicBool::new(false));
        let publishing = {
            let stop = Arc::clone(&stop);
            std::thread::spawn(move || {
                let node = ipc::node("fxlive_test").unwrap();
                let service = format!("{prefix}{}", services::network("", Side::Left));
                let publisher = ipc::Publisher::new(&node, &service).unwrap();
                let mut frame = 0;
                while !stop.load(Ordering::SeqCst) && frame < 200 {
                    network.frame = frame;
                    publisher.publish(&network, now_ns()).unwrap();
                    frame += 1;
                    std::thread::sleep(Duration::from_millis(50));
                }
            })
        };
        let image = loop {
            let (opcode, payload) = read_frame(&mut stream);
            // Message data: op 1, subscription id, log time, the message.
            if opcode == 2 && payload[0] == 1 {
                assert_eq!(u32::from_le_bytes(payload[1..5].try_into().unwrap()), 7);
                break foxglove::messages::RawImage::decode(&payload[13..]).unwrap();
            }
        };
        stop.store(true, Ordering::SeqCst);
        publishing.join().unwrap();
        assert_eq!(
            (image.width, image.height, image.encoding.as_str()),
            (5, 4, "mono8")
        );
        assert_eq!(&image.data[..], &(0..20).collect::<Vec<u8>>()[..]);
        recorder.finish().unwrap();
    }
}
