//! Reading back a recording of the messages between stages (`launch run --record`, written by
//! the binary's `record` module): what the launcher's replay and inspection read, and what
//! tools outside it (`tests/examples/mold_of`) read a recorded fusion with.

use anyhow::{Context, Result};
use std::collections::BTreeMap;
use std::path::Path;

/// The message encoding of our channels: the protocol envelope as it travelled.
pub const ENCODING: &str = "stereopsis-envelope";
/// The metadata record that keeps what a replay needs to reproduce the run.
pub const RUN_METADATA: &str = "stereopsis.run";

/// One recorded message.
pub struct Recorded {
    pub topic: String,
    pub log_time: u64,
    pub bytes: Vec<u8>,
}

/// A recording read back: its run metadata, our own messages in log-time order, and per
/// other channel (Foxglove's) its schema and message count.
pub struct Recording {
    pub metadata: BTreeMap<String, String>,
    pub messages: Vec<Recorded>,
    pub others: BTreeMap<String, (String, u64, u64)>,
}

/// The recording at `path`: a clear error naming the file if it is not one.
pub fn read(path: &Path) -> Result<Recording> {
    let bytes = std::fs::read(path)
        .with_context(|| format!("{}: cannot read the recording", path.display()))?;
    let mut messages = Vec::new();
    let mut others: BTreeMap<String, (String, u64, u64)> = BTreeMap::new();
    for m in mcap::MessageStream::new(&bytes)
        .with_context(|| format!("{}: not an MCAP recording", path.display()))?
    {
        let m = m.with_context(|| format!("{}: damaged recording", path.display()))?;
        if m.channel.message_encoding != ENCODING {
            let schema = m
                .channel
                .schema
                .as_ref()
                .map_or("-".into(), |s| s.name.clone());
            let entry = others
                .entry(m.channel.topic.clone())
                .or_insert((schema, 0, 0));
            entry.1 += 1;
            entry.2 += m.data.len() as u64;
            continue;
        }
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
    Ok(Recording {
        metadata,
        messages,
        others,
    })
}
