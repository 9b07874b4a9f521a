//! `launch replay FILE --out DIR [--from eyes|build3d] [--rate R | --fast]`: the recorded
//! messages published again into the downstream stages, which write the same outputs as the
//! run that was recorded. From `eyes` (the default), the two eyes' networks are replayed into
//! eyes and build3d; from `build3d`, the fusions into build3d alone. With `--rate R` the
//! recorded timing is kept, R times faster; `--fast` publishes as fast as the stages take the
//! messages (publishers wait for a full subscriber, so nothing is lost).

use crate::child::Stage;
use crate::record::{self, Recording};
use crate::stages::Binaries;
use anyhow::{bail, Context, Result};
use protocol::{ipc, services, Side};
use serde_json::json;
use std::path::Path;
use std::time::{Duration, Instant};

#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum From {
    Eyes,
    Build3d,
}

pub struct ReplayArgs<'a> {
    pub file: &'a Path,
    pub out: &'a Path,
    pub from: From,
    /// `None`: as fast as possible.
    pub rate: Option<f64>,
    pub stages: &'a [String],
    pub timeout: Option<u64>,
}

pub fn replay(args: &ReplayArgs) -> Result<()> {
    let recording: Recording = record::read(args.file)?;
    let binaries = Binaries::resolve(args.stages)?;
    let topics: Vec<String> = match args.from {
        From::Eyes => vec![
            services::network("", Side::Left),
            services::network("", Side::Right),
        ],
        From::Build3d => vec![services::fusion("")],
    };
    let messages: Vec<&record::Recorded> = recording
        .messages
        .iter()
        .filter(|m| topics.contains(&m.topic))
        .collect();
    let frame_of = |m: &record::Recorded| protocol::decode_header(&m.bytes).map(|h| h.frame).ok();
    let mut frames: Vec<u64> = messages
        .iter()
        .filter(|m| m.topic == topics[0])
        .filter_map(|m| frame_of(m))
        .collect();
    frames.sort_unstable();
    frames.dedup();
    if frames.is_empty() {
        // Messages there, but none readable (a recording of another protocol version): say why.
        if let Some(error) = messages
            .iter()
            .find_map(|m| protocol::decode_header(&m.bytes).err())
        {
            bail!(
                "{}: its {} messages cannot be replayed: {error}",
                args.file.display(),
                topics[0]
            );
        }
        bail!(
            "{}: no {} messages to replay",
            args.file.display(),
            topics[0]
        );
    }
    std::fs::create_dir_all(args.out)
        .with_context(|| format!("{}: cannot create the output directory", args.out.display()))?;
    let logs = args.out.join("logs");
    std::fs::create_dir_all(&logs).with_context(|| format!("{}: cannot create", logs.display()))?;
    let prefix = format!("replay{}/", std::process::id());
    let meta = |key: &str| recording.metadata.get(key).cloned();
    let rig = match meta("rig") {
        Some(text) => {
            let path = logs.join("rig.toml");
            std::fs::write(&path, text)
                .with_context(|| format!("{}: cannot write", path.display()))?;
            Some(path)
        }
        None => None,
    };
    let block = meta("block").unwrap_or_else(|| "1".into());
    let mut build3d_args =
        crate::run::build3d_args(&prefix, frames.len(), args.out, &block, rig.as_deref());
    if let Some(flags) = meta("build3d_flags") {
        build3d_args.extend(flags.split_whitespace().map(String::from));
    }
    if let (Some(left), Some(right)) = (meta("left_camera"), meta("right_camera")) {
        for (flag, name, text) in [
            ("--left-camera", "left_camera.yaml", left),
            ("--right-camera", "right_camera.yaml", right),
        ] {
            let path = logs.join(name);
            std::fs::write(&path, text)
                .with_context(|| format!("{}: cannot write", path.display()))?;
            build3d_args.extend([flag.to_string(), path.display().to_string()]);
        }
    }
    let env = Vec::new();
    let start = |name: &str, a: &[String]| {
        Stage::start(
            name,
            binaries.of(name),
            a,
            (&logs.join(format!("{name}.log")), false),
            &env,
        )
    };
    let mut stages = vec![start("build3d", &build3d_args)?];
    if args.from == From::Eyes {
        let mut eyes_args =
            crate::run::eyes_args(&prefix, frames.len(), meta("max_disparity").as_deref());
        // The recorded run's switches (e.g. the thesis's process), so that a replay fuses alike.
        if let Some(flags) = meta("eyes_flags") {
            eyes_args.extend(flags.split_whitespace().map(String::from));
        }
        stages.push(start("eyes", &eyes_args)?);
    }
    let node = ipc::node("launch_replay").context("starting iceoryx2")?;
    let publishers: Vec<(String, ipc::Publisher)> = topics
        .iter()
        .map(|t| {
            let name = format!("{prefix}{t}");
            ipc::Publisher::new(&node, &name)
                .with_context(|| format!("opening {name}"))
                .map(|p| (t.clone(), p))
        })
        .collect::<Result<_>>()?;
    let began = Instant::now();
    let first = messages.first().map_or(0, |m| m.log_time);
    for m in &messages {
        if let Some(rate) = args.rate {
            let due = Duration::from_nanos(((m.log_time - first) as f64 / rate) as u64);
            if let Some(wait) = due.checked_sub(began.elapsed()) {
                std::thread::sleep(wait);
            }
        }
        let publisher = &publishers
            .iter()
            .find(|(t, _)| *t == m.topic)
            .expect("a publisher per topic")
            .1;
        publisher
            .publish_bytes(&m.bytes)
            .context("publishing a recorded message")?;
    }
    // Serve the publishers' history to stages that subscribe after the messages went out.
    let mut serve = || -> Result<()> {
        for (_, p) in &publishers {
            p.update_connections()
                .context("serving the replayed messages")?;
        }
        Ok(())
    };
    let outcome = crate::run::until_built(
        &mut stages,
        frames.len(),
        args.timeout.map(Duration::from_secs),
        &mut serve,
    );
    for stage in stages.iter_mut().rev() {
        stage.stop(Duration::from_secs(5))?;
    }
    outcome?;
    let report = json!({
        "replay": args.file.display().to_string(),
        "from": format!("{:?}", args.from).to_lowercase(),
        "frames": frames,
        "messages": messages.len(),
        "seconds": began.elapsed().as_secs_f64(),
        "stages": stages.iter().map(|s| (s.name.clone(), json!({ "pid": s.pid(), "binary": s.binary.display().to_string(), "reports": s.reports() }))).collect::<serde_json::Map<_, _>>(),
    });
    let path = args.out.join("report.json");
    std::fs::write(&path, serde_json::to_string_pretty(&report)? + "\n")
        .with_context(|| format!("{}: cannot write", path.display()))?;
    eprintln!(
        "launch: replayed {} messages, {} frame(s) written to {}",
        messages.len(),
        frames.len(),
        args.out.display()
    );
    Ok(())
}
