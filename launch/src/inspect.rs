//! `launch inspect FILE [--json]`: what a recording holds — per channel the messages, bytes,
//! frames and time span, and the run's metadata, then Foxglove's channels with their schema and
//! count; with `--json`, every message of our channels, one JSON object per line, with what its
//! body says (sizes and counts).

use crate::record;
use anyhow::Result;
use protocol::{decode, decode_header, Fusion, Mesh, MessageKind, RegionNetwork};
use serde_json::{json, Value};
use std::collections::BTreeMap;
use std::path::Path;

fn describe(bytes: &[u8]) -> Value {
    let header = match decode_header(bytes) {
        Ok(h) => h,
        Err(e) => return json!({ "error": e.to_string() }),
    };
    let body = match header.kind {
        MessageKind::RegionNetwork => decode::<RegionNetwork>(bytes).map(|(_, n)| json!({ "side": format!("{:?}", n.side), "width": n.width, "height": n.height, "regions": n.regions.len() })),
        MessageKind::Fusion => decode::<Fusion>(bytes).map(|(_, f)| json!({ "width": f.width, "height": f.height, "steregions": f.steregions.len(), "points": f.points.len(), "unfused_left": f.unfused_left.len(), "unfused_right": f.unfused_right.len() })),
        MessageKind::Mesh => decode::<Mesh>(bytes).map(|(_, m)| json!({ "vertices": m.vertices.len(), "polygons": m.polygons.len() })),
    };
    json!({
        "kind": format!("{:?}", header.kind),
        "frame": header.frame,
        "timestamp_ns": header.timestamp_ns,
        "body": body.unwrap_or_else(|e| json!({ "error": e.to_string() })),
    })
}

/// Writes a line to `out`, returning early (with success) when the reader has gone: `launch
/// inspect … | head` ends quietly.
macro_rules! outln {
    ($out:expr, $($arg:tt)*) => {
        if let Err(e) = writeln!($out, $($arg)*) {
            return closed(e);
        }
    };
}

fn closed(e: std::io::Error) -> Result<()> {
    if e.kind() == std::io::ErrorKind::BrokenPipe {
        Ok(())
    } else {
        Err(anyhow::Error::new(e).context("writing to standard output"))
    }
}

pub fn inspect(file: &Path, as_json: bool) -> Result<()> {
    use std::io::Write as _;
    let recording = record::read(file)?;
    let mut out = std::io::BufWriter::new(std::io::stdout().lock());
    if as_json {
        for m in &recording.messages {
            let mut v = describe(&m.bytes);
            v["topic"] = json!(m.topic);
            v["log_time_ns"] = json!(m.log_time);
            v["bytes"] = json!(m.bytes.len());
            outln!(out, "{v}");
        }
        return out.flush().or_else(closed);
    }
    outln!(
        out,
        "{}: {} messages",
        file.display(),
        recording.messages.len()
    );
    for (k, v) in &recording.metadata {
        let v = if v.contains('\n') {
            format!("({} lines)", v.lines().count())
        } else {
            v.clone()
        };
        outln!(out, "  {k} = {v}");
    }
    let mut per: BTreeMap<&str, (usize, usize, u64, u64, Vec<u64>)> = BTreeMap::new();
    for m in &recording.messages {
        let e = per
            .entry(&m.topic)
            .or_insert((0, 0, u64::MAX, 0, Vec::new()));
        e.0 += 1;
        e.1 += m.bytes.len();
        e.2 = e.2.min(m.log_time);
        e.3 = e.3.max(m.log_time);
        if let Ok(h) = decode_header(&m.bytes) {
            e.4.push(h.frame);
        }
    }
    for (topic, (count, bytes, first, last, frames)) in per {
        let (lo, hi) = (frames.iter().min(), frames.iter().max());
        outln!(
            out,
            "  {topic}: {count} messages, {bytes} bytes, frames {}–{}, over {:.3} s",
            lo.map_or("-".into(), |f| f.to_string()),
            hi.map_or("-".into(), |f| f.to_string()),
            (last - first) as f64 / 1e9
        );
    }
    if !recording.others.is_empty() {
        outln!(out, "  Foxglove's channels (not replayed):");
    }
    for (topic, (schema, count, bytes)) in &recording.others {
        outln!(
            out,
            "    {topic} ({schema}): {count} messages, {bytes} bytes"
        );
    }
    out.flush().or_else(closed)
}
