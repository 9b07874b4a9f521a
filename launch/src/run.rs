//! `launch run`: the four stages as four OS processes over iceoryx2 shared memory, fed one
//! stereo pair or a stereo movie, until every frame's outputs are written; then every process
//! is stopped and `report.json` written.
//!
//! The stages overlap as the thesis's jobs could not: l_eye and r_eye extract frame n+1 while
//! eyes fuses frame n and build3d builds frame n−1 (publishers hold a full subscriber back, so
//! no frame is lost however far the eyes run ahead).

use crate::child::Stage;
use crate::inputs::{self, RigSummary};
use crate::record::{Recorder, Taps};
use crate::stages::Binaries;
use anyhow::{bail, Context, Result};
use protocol::report::StageReport;
use serde_json::{json, Value};
use std::collections::BTreeMap;
use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

/// A validated run.
pub struct Plan {
    pub pairs: Vec<(PathBuf, PathBuf)>,
    pub sample: bool,
    pub out: PathBuf,
    pub rig: Option<(PathBuf, RigSummary)>,
    pub block: u32,
    /// Of the images as the eyes see them (after block averaging).
    pub width: u32,
    pub height: u32,
    pub max_disparity: u32,
    pub prefix: String,
    pub binaries: Binaries,
    pub timeout: Option<Duration>,
    /// Extra environment of every stage.
    pub env: Vec<(String, String)>,
    /// Record every message between stages into an MCAP file, serve Foxglove live, or both.
    pub taps: Taps,
    /// The thesis's own process (issue 13): no photometric evidence, no sub-pixel points, no
    /// carried growth, no hysteresis of breaking, no limit on a match's occluded share, no
    /// coarse-to-fine fusion.
    pub thesis: bool,
    /// The coarser block factors the eyes extract too, for coarse-to-fine fusion (coarsest
    /// first; empty: none).
    pub levels: Vec<u32>,
    /// The thesis's pictures (issue 16): each eye's gradient arrows and region boundaries and
    /// the fusion's match links, into `out/plots` beside the views.
    pub plots: bool,
    /// Threads of every stage (`--threads`: the eyes' pyramid levels, EYES's frames and
    /// evaluations, 3-BUILD's per-pixel step); `None`: the machine's cores. Outputs are the
    /// same with any number.
    pub threads: Option<usize>,
    /// A movie's frames fused from the previous frame's (issue 15; off with `--thesis`).
    pub hot_start: bool,
    /// 3-BUILD's per-pixel step (issue 14; off with `--thesis`): off, the thesis's mold.
    pub refine: bool,
    /// The cameras' calibration files (issue 16), given to the eyes (which rectify) and to
    /// 3-BUILD (whose rig they are).
    pub cameras: Option<Cameras>,
}

/// A calibrated pair's files and what they hold.
pub struct Cameras {
    pub left: PathBuf,
    pub right: PathBuf,
    pub calibration: protocol::camera::StereoCalibration,
}

impl Cameras {
    /// The stage flags that name the files.
    pub fn flags(&self) -> Vec<String> {
        vec![
            "--left-camera".into(),
            self.left.display().to_string(),
            "--right-camera".into(),
            self.right.display().to_string(),
        ]
    }
}

/// The coarsest level of the default coarse-to-fine pyramid keeps its longer side at least
/// this many pixels (about the thesis's working size, halved: measured, ARCHITECTURE.md).
pub const COARSEST_SIDE: u32 = 48;

/// The coarse-to-fine levels for images of `size` fused at `block`: `auto` doubles the block
/// factor while the image keeps its longer side at least [`COARSEST_SIDE`] pixels, `none` is
/// none, else a comma-separated list of multiples of `block`.
pub fn levels_for(levels: &str, block: u32, (w, h): (u32, u32)) -> Result<Vec<u32>> {
    let mut found = match levels {
        "auto" => {
            let mut found = Vec::new();
            let mut k = block * 2;
            while w.max(h) / k >= COARSEST_SIDE && found.len() < protocol::MAX_PYRAMID_LEVELS {
                found.push(k);
                k *= 2;
            }
            found
        }
        "none" => Vec::new(),
        list => list
            .split(',')
            .map(|t| match t.trim().parse::<u32>() {
                Ok(k) if k > block && k % block == 0 && w / k >= 2 && h / k >= 2 => Ok(k),
                _ => bail!("--levels {list}: `{t}` is not a coarser multiple of the block factor {block} that leaves the image at least 2×2"),
            })
            .collect::<Result<Vec<u32>>>()?,
    };
    if found.len() > protocol::MAX_PYRAMID_LEVELS {
        bail!(
            "--levels {levels}: {} levels, at most {}",
            found.len(),
            protocol::MAX_PYRAMID_LEVELS
        );
    }
    found.sort_unstable_by(|a, b| b.cmp(a));
    found.dedup();
    Ok(found)
}

/// Checks the inputs and settles every parameter.
#[allow(clippy::too_many_arguments)]
pub fn plan(
    pairs: Vec<(PathBuf, PathBuf)>,
    sample: bool,
    out: PathBuf,
    rig: Option<PathBuf>,
    (block, thesis, levels): (&str, bool, &str),
    max_disparity: Option<u32>,
    prefix: Option<String>,
    stages: &[String],
    timeout: Option<u64>,
) -> Result<Plan> {
    let binaries = Binaries::resolve(stages)?;
    let size = inputs::common_size(&pairs)?;
    let block = inputs::block_for(block, size, inputs::auto_side(thesis, pairs.len()))?;
    let (width, height) = (size.0 / block, size.1 / block);
    // The thesis's process has no levels unless asked for some.
    let levels = if thesis && levels == "auto" {
        Vec::new()
    } else {
        levels_for(levels, block, size)?
    };
    let rig = match rig {
        None => None,
        Some(path) => {
            let summary = inputs::check_rig(binaries.of("build3d"), &path)?;
            Some((path, summary))
        }
    };
    let max_disparity = max_disparity
        .map(|d| d / block)
        .or_else(|| {
            rig.as_ref()
                .and_then(|(_, r)| r.max_disparity)
                .map(|d| d / block)
        })
        .unwrap_or(width / 4);
    if max_disparity >= width {
        bail!("maximum disparity {max_disparity} is not below the image width {width} (after {block}×{block} averaging)");
    }
    std::fs::create_dir_all(&out)
        .with_context(|| format!("{}: cannot create the output directory", out.display()))?;
    let probe = out.join(".launch.probe");
    std::fs::write(&probe, b"")
        .with_context(|| format!("{}: cannot write into the output directory", out.display()))?;
    let _ = std::fs::remove_file(probe);
    Ok(Plan {
        pairs,
        sample,
        out,
        rig,
        block,
        width,
        height,
        max_disparity,
        prefix: prefix.unwrap_or_else(|| format!("run{}/", std::process::id())),
        binaries,
        timeout: timeout.map(Duration::from_secs),
        env: Vec::new(),
        taps: Taps::default(),
        thesis,
        levels,
        plots: false,
        threads: None,
        hot_start: !thesis,
        refine: !thesis,
        cameras: None,
    })
}

impl Plan {
    /// The build3d stage's arguments beyond the frames, block and rig.
    pub fn build3d_flags(&self) -> Vec<String> {
        if !self.refine {
            vec!["--refine".into(), "off".into()]
        } else {
            Vec::new()
        }
    }

    /// The eyes stage's arguments beyond the frames and the disparity range.
    pub fn eyes_flags(&self) -> Vec<String> {
        let mut flags = Vec::new();
        if self.thesis {
            flags.extend([
                "--photometric",
                "false",
                "--subpixel",
                "false",
                "--carried-growth",
                "false",
                "--lazy-growth",
                "false",
                "--hysteresis",
                "0",
                "--most-occluded",
                "1",
                "--tolerated-disorder",
                "1",
                "--resume-scan",
                "off",
            ]);
        }
        if !self.hot_start {
            flags.extend(["--hot-start", "off"]);
        }
        flags.into_iter().map(String::from).collect()
    }
}

/// Runs the plan to the end.
pub fn run(plan: &Plan) -> Result<()> {
    let frames = plan.pairs.len();
    let logs = plan.out.join("logs");
    std::fs::create_dir_all(&logs).with_context(|| format!("{}: cannot create", logs.display()))?;
    let s = |v: &dyn ToString| v.to_string();
    let common = vec!["--prefix".to_string(), plan.prefix.clone()];
    let rig = plan.rig.as_ref().map(|(path, _)| path.as_path());
    let mut build3d_args = build3d_args(&plan.prefix, frames, &plan.out, &s(&plan.block), rig);
    build3d_args.extend(plan.build3d_flags());
    let camera_flags = plan
        .cameras
        .as_ref()
        .map(Cameras::flags)
        .unwrap_or_default();
    build3d_args.extend(camera_flags.clone());
    if let Some(n) = plan.threads {
        build3d_args.extend(["--threads".to_string(), n.to_string()]);
    }
    let mut eyes_args = eyes_args(&plan.prefix, frames, Some(&s(&plan.max_disparity)));
    eyes_args.extend(plan.eyes_flags());
    if let Some(n) = plan.threads {
        eyes_args.extend(["--threads".to_string(), n.to_string()]);
    }
    // The thesis's pictures at a size a person reads: the fused images scaled to about 900
    // pixels along the longer side.
    let plots = plan.plots.then(|| {
        let scale = (900 / plan.width.max(plan.height).max(1)).clamp(1, 8);
        vec![
            "--plots".to_string(),
            plan.out.join("plots").display().to_string(),
            "--plot-scale".to_string(),
            s(&scale),
        ]
    });
    eyes_args.extend(plots.clone().unwrap_or_default());
    // Each stage paces itself by the next, so that a restarted stage loses no frame.
    let pace = vec!["--pace".to_string(), s(&protocol::ipc::WINDOW)];
    eyes_args.extend(pace.clone());
    let eye_args = |side: usize| {
        let mut a: Vec<String> = plan
            .pairs
            .iter()
            .map(|p| if side == 0 { &p.0 } else { &p.1 })
            .map(|p| p.display().to_string())
            .collect();
        a.extend(
            [
                common.clone(),
                vec!["--block".into(), s(&plan.block), "--hold".into()],
                pace.clone(),
                plots.clone().unwrap_or_default(),
                camera_flags.clone(),
            ]
            .concat(),
        );
        if !plan.levels.is_empty() {
            let levels: Vec<String> = plan.levels.iter().map(|k| k.to_string()).collect();
            a.extend(["--levels".into(), levels.join(",")]);
        }
        if let Some(n) = plan.threads {
            a.extend(["--threads".into(), n.to_string()]);
        }
        a
    };
    let start = |name: &str, args: &[String]| {
        Stage::start(
            name,
            plan.binaries.of(name),
            args,
            (&logs.join(format!("{name}.log")), false),
            &plan.env,
        )
    };
    let recorder = if plan.taps.any() {
        Some(Recorder::start(
            &plan.taps,
            &plan.prefix,
            run_metadata(plan)?,
        )?)
    } else {
        None
    };
    // Consumers first; publishers' history would serve them anyway.
    let mut stages = vec![
        start("build3d", &build3d_args)?,
        start("eyes", &eyes_args)?,
        start("l_eye", &eye_args(0))?,
        start("r_eye", &eye_args(1))?,
    ];
    let began = Instant::now();
    let outcome = until_built(&mut stages, frames, plan.timeout, &mut || Ok(()));
    for stage in stages.iter_mut().rev() {
        let _ = stage.stop(Duration::from_secs(5))?;
    }
    if let Some(recorder) = recorder {
        let messages = recorder.finish()?;
        if plan.taps.record.is_some() {
            eprintln!("launch: recorded {messages} messages");
        }
    }
    outcome?;
    write_reports(plan, &stages, began.elapsed())
}

/// The build3d stage's arguments: `frames` frames into `out` (a directory each when more than
/// one), for images averaged `block`×`block`, with the rig file if there is one.
pub fn build3d_args(
    prefix: &str,
    frames: usize,
    out: &Path,
    block: &str,
    rig: Option<&Path>,
) -> Vec<String> {
    let mut args = vec![
        "--prefix".to_string(),
        prefix.to_string(),
        "--frames".into(),
        frames.to_string(),
        "--out".into(),
        out.display().to_string(),
        "--block".into(),
        block.to_string(),
    ];
    if frames > 1 {
        args.push("--per-frame".into());
    }
    if let Some(rig) = rig {
        args.extend(["--rig".into(), rig.display().to_string()]);
    }
    args
}

/// The eyes stage's arguments: `frames` frames, the disparity range if given.
pub fn eyes_args(prefix: &str, frames: usize, max_disparity: Option<&str>) -> Vec<String> {
    let mut args = vec![
        "--prefix".to_string(),
        prefix.to_string(),
        "--frames".into(),
        frames.to_string(),
    ];
    if let Some(d) = max_disparity {
        args.extend(["--max-disparity".into(), d.to_string()]);
    }
    args
}

/// What a replay needs to reproduce the run: the disparity range, the block averaging and the
/// rig file's text (or the cameras' calibration files').
fn run_metadata(plan: &Plan) -> Result<BTreeMap<String, String>> {
    let mut m = BTreeMap::new();
    m.insert("max_disparity".into(), plan.max_disparity.to_string());
    m.insert("block".into(), plan.block.to_string());
    m.insert("eyes_flags".into(), plan.eyes_flags().join(" "));
    m.insert("build3d_flags".into(), plan.build3d_flags().join(" "));
    if let Some((path, _)) = &plan.rig {
        let text = std::fs::read_to_string(path)
            .with_context(|| format!("{}: cannot read", path.display()))?;
        m.insert("rig".into(), text);
    }
    // A calibrated run's rig is its calibration: both files' text.
    if let Some(c) = &plan.cameras {
        for (key, path) in [("left_camera", &c.left), ("right_camera", &c.right)] {
            let text = std::fs::read_to_string(path)
                .with_context(|| format!("{}: cannot read", path.display()))?;
            m.insert(key.into(), text);
        }
    }
    Ok(m)
}

/// Which stage was still working, on what, and how far each had come: the first stage (upstream
/// first) with fewer frames done than `frames`, and its log's last line.
fn still_working(stages: &[Stage], frames: usize) -> String {
    let done: Vec<(String, usize)> = stages
        .iter()
        .map(|s| {
            let mut reported: Vec<u64> = s.reports().iter().map(|r| r.frame).collect();
            reported.sort_unstable();
            reported.dedup();
            (s.name.clone(), reported.len())
        })
        .collect();
    let order = |name: &str| crate::stages::STAGES.iter().position(|s| *s == name);
    let mut by_order: Vec<&(String, usize)> = done.iter().collect();
    by_order.sort_by_key(|(name, _)| order(name));
    let counts = by_order
        .iter()
        .map(|(name, n)| format!("{name} {n}/{frames}"))
        .collect::<Vec<_>>()
        .join(", ");
    let Some((name, n)) = by_order.iter().find(|(_, n)| *n < frames) else {
        return format!("every stage had done its frames ({counts}), build3d had not exited");
    };
    let doing = match name.as_str() {
        "eyes" => "fusing",
        "build3d" => "building",
        _ => "extracting",
    };
    let last = stages
        .iter()
        .find(|s| &s.name == name)
        .map(|s| s.log_tail(1))
        .filter(|l| !l.trim().is_empty())
        .map_or(String::new(), |l| format!("; its log's last line: {l}"));
    format!(
        "{name} was still {doing}, {n} of {frames} frames done (l_eye … build3d: {counts}){last}"
    )
}

/// Watches the stages until build3d has built `frames` frames and exited; any other stage
/// ending first is a failure (the eyes hold until stopped), as are SIGINT, SIGTERM and the
/// timeout. With more than one frame on a terminal, shows the progress.
pub fn until_built(
    stages: &mut [Stage],
    frames: usize,
    timeout: Option<Duration>,
    tick: &mut dyn FnMut() -> Result<()>,
) -> Result<()> {
    crate::signals::install();
    let began = Instant::now();
    // A progress bar for a stereo movie on a terminal (indicatif draws nothing elsewhere).
    let bar = (frames > 1 && std::io::stderr().is_terminal()).then(|| {
        let bar = indicatif::ProgressBar::new(frames as u64);
        bar.set_style(
            indicatif::ProgressStyle::with_template(
                "{bar:40} {pos}/{len} frames, {per_sec}, {elapsed} ({eta} left)",
            )
            .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
        );
        bar
    });
    let outcome = loop {
        if crate::signals::stop_requested() {
            break Err(anyhow::anyhow!("interrupted"));
        }
        if let Some(limit) = timeout {
            if began.elapsed() > limit {
                break Err(anyhow::anyhow!(
                    "the run took longer than {} s: {}",
                    limit.as_secs(),
                    still_working(stages, frames)
                ));
            }
        }
        let mut failed = None;
        let mut done = false;
        for stage in stages.iter_mut() {
            if let Some(status) = stage.exited()? {
                if stage.name == "build3d" && status.success() {
                    done = true;
                } else if !status.success() || stage.name.ends_with("_eye") {
                    failed = Some(format!(
                        "the {} stage ({}) exited with {status}:\n{}",
                        stage.name,
                        stage.binary.display(),
                        stage.log_tail(8)
                    ));
                }
            }
        }
        if let Some(f) = failed {
            break Err(anyhow::anyhow!(f));
        }
        tick()?;
        if done {
            break Ok(());
        }
        if let Some(bar) = &bar {
            let built = stages
                .iter()
                .find(|s| s.name == "build3d")
                .map_or(0, |s| s.reports().len());
            bar.set_position(built as u64);
        }
        std::thread::sleep(Duration::from_millis(20));
    };
    if let Some(bar) = bar {
        bar.finish();
    }
    outcome
}

fn stage_entry(stage: &Stage, report: Option<&StageReport>) -> Value {
    match report {
        Some(r) => json!({
            "pid": r.pid,
            "binary": stage.binary.display().to_string(),
            "wall_ms": r.wall_ms,
            "cpu_ms": r.cpu_ms,
            "bytes": r.bytes,
            "peak_rss_kib": r.peak_rss_kib,
            "counts": r.counts,
        }),
        None => {
            json!({ "pid": stage.pid(), "binary": stage.binary.display().to_string(), "missing": "the stage reported nothing for this frame" })
        }
    }
}

pub fn write_reports(plan: &Plan, stages: &[Stage], elapsed: Duration) -> Result<()> {
    let reports: Vec<(&Stage, Vec<StageReport>)> =
        stages.iter().map(|s| (s, s.reports())).collect();
    let rig = match (&plan.rig, &plan.cameras) {
        (_, Some(c)) => {
            let k = &c.calibration;
            let t = k.pose.translation.vector;
            let (roll, pitch, yaw) = k.pose.rotation.euler_angles();
            json!({ "nominal": false, "left_camera": c.left.display().to_string(), "right_camera": c.right.display().to_string(), "rectified": true, "focal_px": k.focal_px, "baseline_m": k.baseline_m, "cx": k.cx, "cy": k.cy, "frame": "the original left camera (x right, y up, z forward)", "rig_origin_m": [t.x, t.y, t.z], "rig_rotation_rad_xyz": [roll, pitch, yaw] })
        }
        (Some((path, r)), None) => {
            json!({ "nominal": false, "file": path.display().to_string(), "focal_px": r.focal_px, "baseline_m": r.baseline_m, "cx": r.cx, "cy": r.cy })
        }
        (None, None) => {
            json!({ "nominal": true, "focal_px": plan.width, "baseline_m": 0.1, "note": "no rig file: focal length = image width, baseline 0.1 m, maximum disparity a quarter of the width" })
        }
    };
    let frame_report = |frame: u64, left: &Path, right: &Path| -> Value {
        let stages: serde_json::Map<String, Value> = reports
            .iter()
            .map(|(stage, list)| {
                (
                    stage.name.clone(),
                    stage_entry(stage, list.iter().find(|r| r.frame == frame)),
                )
            })
            .collect();
        json!({
            "frame": frame,
            "left": left.display().to_string(),
            "right": right.display().to_string(),
            "sample": plan.sample.then_some(crate::sample::CITATION),
            "block": plan.block,
            "levels": plan.levels,
            "thesis": plan.thesis,
            "hot_start": plan.hot_start,
            "width": plan.width,
            "height": plan.height,
            "max_disparity": plan.max_disparity,
            "rig": rig,
            "stages": stages,
        })
    };
    let write = |path: PathBuf, value: &Value| -> Result<()> {
        let temporary = path.with_extension("json.partial");
        std::fs::write(&temporary, serde_json::to_string_pretty(value)? + "\n")
            .with_context(|| format!("{}: cannot write", temporary.display()))?;
        std::fs::rename(&temporary, &path)
            .with_context(|| format!("{}: cannot write", path.display()))
    };
    if plan.pairs.len() == 1 {
        let (l, r) = &plan.pairs[0];
        return write(plan.out.join("report.json"), &frame_report(0, l, r));
    }
    let mut frames = Vec::new();
    for (k, (l, r)) in plan.pairs.iter().enumerate() {
        let report = frame_report(k as u64, l, r);
        write(
            plan.out.join(format!("{k:06}")).join("report.json"),
            &report,
        )?;
        frames.push(report);
    }
    // Frames whose fusion failed (built with nothing fused), by number (issue 17).
    let failed: Vec<u64> = reports
        .iter()
        .filter(|(stage, _)| stage.name == "eyes")
        .flat_map(|(_, list)| list.iter())
        .filter(|r| r.fusion_failed())
        .map(|r| r.frame)
        .collect();
    if !failed.is_empty() {
        eprintln!("launch: the fusion of frame(s) {failed:?} failed; built with nothing fused (see eyes.log)");
    }
    // Each frame's latency, from its capture (the later eye's reading of its image) to its
    // outputs written, as 3-BUILD measured it.
    let latencies: Vec<f64> = reports
        .iter()
        .filter(|(stage, _)| stage.name == "build3d")
        .flat_map(|(_, list)| list.iter())
        .filter_map(|r| r.counts.get("latency_ms").copied())
        .collect();
    let latency = (!latencies.is_empty()).then(|| {
        json!({
            "mean_ms": latencies.iter().sum::<f64>() / latencies.len() as f64,
            "max_ms": latencies.iter().copied().fold(0.0, f64::max),
            "min_ms": latencies.iter().copied().fold(f64::INFINITY, f64::min),
        })
    });
    let summary = json!({
        "frames": plan.pairs.len(),
        "latency": latency,
        "fusion_failed_frames": failed,
        "seconds": elapsed.as_secs_f64(),
        "frames_per_second": plan.pairs.len() as f64 / elapsed.as_secs_f64(),
        "per_frame": frames,
    });
    write(plan.out.join("report.json"), &summary)
}
