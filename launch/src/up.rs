//! `launch up FILE.toml`: the pipeline on the robot computer, from a launch file — the stages,
//! their binaries, arguments and environment, a restart policy — supervised until SIGINT or
//! SIGTERM.
//!
//! Supervision: a stage that crashes (exits with a failure or is killed by a signal) is
//! restarted, after a back-off, up to `max_restarts` times; it picks up the frames it had not
//! processed from its upstream publishers' history, and downstream stages skip the frames they
//! already handled. A stage that exits cleanly is not restarted under `on-failure` (the
//! default): that is how a user swaps a stage by hand — SIGTERM it, start their own build with
//! the same `--prefix`, and the others carry on.
//!
//! Liveness: eyes consumes the frames l_eye and r_eye report, build3d those eyes reports. A
//! stage whose upstream has had a frame ready for `hang_after_s` seconds (default 300: a
//! large frame's fusion takes minutes) while the stage reported nothing is hung: it is
//! killed, reported, and restarted under its policy like a crashed one.
//!
//! ```toml
//! prefix = "robot/"                # service-name prefix, passed to every stage
//! logs = "logs"                    # directory of the stages' standard error
//! [[stage]]
//! name = "eyes"                    # l_eye, r_eye, eyes or build3d
//! binary = "/opt/stereopsis/eyes"  # default: beside the launcher
//! args = ["--max-disparity", "24"]
//! env = { RUST_LOG = "info" }
//! restart = "on-failure"           # always, on-failure or never
//! max_restarts = 10
//! hang_after_s = 300.0
//! ```

use crate::child::Stage;
use crate::signals;
use crate::stages::{Binaries, STAGES};
use anyhow::{bail, Context, Result};
use serde::Deserialize;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, Default)]
#[serde(rename_all = "kebab-case")]
pub enum Restart {
    Always,
    #[default]
    OnFailure,
    Never,
}

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StageSpec {
    pub name: String,
    pub binary: Option<PathBuf>,
    #[serde(default)]
    pub args: Vec<String>,
    #[serde(default)]
    pub env: BTreeMap<String, String>,
    #[serde(default)]
    pub restart: Restart,
    #[serde(default = "default_restarts")]
    pub max_restarts: u32,
    /// Liveness: a stage whose upstream has had a frame ready for this long while the stage
    /// reported no progress is hung; it is killed and restarted like a crashed one.
    #[serde(default = "default_hang_after")]
    pub hang_after_s: f64,
}

fn default_hang_after() -> f64 {
    300.0
}

/// The stages whose frames a stage consumes.
fn upstream(stage: &str) -> &'static [&'static str] {
    match stage {
        "eyes" => &["l_eye", "r_eye"],
        "build3d" => &["eyes"],
        _ => &[],
    }
}

fn default_restarts() -> u32 {
    10
}

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LaunchFile {
    #[serde(default)]
    pub prefix: String,
    pub logs: Option<PathBuf>,
    #[serde(rename = "stage")]
    pub stages: Vec<StageSpec>,
}

impl LaunchFile {
    pub fn read(path: &Path) -> Result<LaunchFile> {
        let text = std::fs::read_to_string(path)
            .with_context(|| format!("{}: cannot read the launch file", path.display()))?;
        let file: LaunchFile = toml::from_str(&text)
            .with_context(|| format!("{}: bad launch file", path.display()))?;
        for s in &file.stages {
            if !(s.hang_after_s > 0.0 && s.hang_after_s.is_finite()) {
                bail!(
                    "{}: stage {}: hang_after_s must be a positive number of seconds",
                    path.display(),
                    s.name
                );
            }
            if !STAGES.contains(&s.name.as_str()) {
                bail!(
                    "{}: unknown stage {:?} (stages: {})",
                    path.display(),
                    s.name,
                    STAGES.join(", ")
                );
            }
        }
        if file.stages.is_empty() {
            bail!("{}: no [[stage]]", path.display());
        }
        Ok(file)
    }
}

struct Supervised {
    spec: StageSpec,
    binary: PathBuf,
    stage: Option<Stage>,
    restarts: u32,
    /// When a crashed stage may start again.
    restart_at: Option<Instant>,
    /// The newest frame it reported, and when it last reported or started.
    newest: Option<u64>,
    progress_at: Instant,
}

/// Back-off before restart n (from 0): 0.2 s doubling to 5 s.
fn back_off(n: u32) -> Duration {
    Duration::from_millis((200u64 << n.min(5)).min(5000))
}

pub fn up(file: &Path, overrides: &[String], taps: &crate::record::Taps) -> Result<()> {
    let launch = LaunchFile::read(file)?;
    let binaries = Binaries::resolve(overrides)?;
    let logs = launch.logs.clone().unwrap_or_else(|| PathBuf::from("logs"));
    std::fs::create_dir_all(&logs).with_context(|| format!("{}: cannot create", logs.display()))?;
    signals::install();
    let recorder = if taps.any() {
        Some(crate::record::Recorder::start(
            taps,
            &launch.prefix,
            Default::default(),
        )?)
    } else {
        None
    };
    let mut supervised: Vec<Supervised> = launch
        .stages
        .iter()
        .map(|spec| {
            let overridden = overrides
                .iter()
                .any(|o| o.split_once('=').is_some_and(|(n, _)| n == spec.name));
            let binary = match (&spec.binary, overridden) {
                (Some(b), false) => b.clone(),
                _ => binaries.of(&spec.name).to_path_buf(),
            };
            Supervised {
                spec: spec.clone(),
                binary,
                stage: None,
                restarts: 0,
                restart_at: Some(Instant::now()),
                newest: None,
                progress_at: Instant::now(),
            }
        })
        .collect();
    let start = |s: &mut Supervised| -> Result<()> {
        let mut args = s.spec.args.clone();
        args.extend(["--prefix".to_string(), launch.prefix.clone()]);
        // Each stage paces itself by the next (unless the launch file says otherwise), so
        // that a restarted or swapped stage finds every frame it had not finished.
        if s.spec.name != "build3d" && !args.iter().any(|a| a == "--pace") {
            args.extend(["--pace".to_string(), protocol::ipc::WINDOW.to_string()]);
        }
        let env: Vec<(String, String)> = s.spec.env.clone().into_iter().collect();
        let log = logs.join(format!("{}.log", s.spec.name));
        let stage = Stage::start(&s.spec.name, &s.binary, &args, (&log, s.restarts > 0), &env)?;
        eprintln!("launch: {} started (pid {})", s.spec.name, stage.pid());
        s.stage = Some(stage);
        s.restart_at = None;
        s.progress_at = Instant::now();
        Ok(())
    };
    let mut reported = BTreeMap::<String, usize>::new();
    let mut ledger = Ledger::default();
    // Per stage: the newest frame it has reported and since when (for liveness).
    let mut ready: BTreeMap<String, (u64, Instant)> = BTreeMap::new();
    while !signals::stop_requested() {
        for s in &mut supervised {
            if let Some(stage) = &mut s.stage {
                // Frames done, as the stages report them.
                let reports = stage.reports();
                let seen = reported.entry(s.spec.name.clone()).or_default();
                for r in &reports[(*seen).min(reports.len())..] {
                    ledger.note(&s.spec.name, r);
                    if s.spec.name == "build3d" {
                        eprintln!("launch: frame {} built ({:.0} ms)", r.frame, r.wall_ms);
                    }
                    s.newest = s.newest.max(Some(r.frame));
                    s.progress_at = Instant::now();
                    ready.insert(s.spec.name.clone(), (s.newest.unwrap_or(0), Instant::now()));
                }
                *seen = reports.len();
                // Liveness: upstream has a frame this stage has not done, for too long.
                let up = upstream(&s.spec.name);
                let available = up
                    .iter()
                    .map(|u| ready.get(*u).copied())
                    .collect::<Option<Vec<_>>>();
                if let Some(available) = available.filter(|a| !a.is_empty()) {
                    let frame = available.iter().map(|a| a.0).min().unwrap_or(0);
                    let since = available
                        .iter()
                        .map(|a| a.1)
                        .max()
                        .unwrap_or_else(Instant::now)
                        .max(s.progress_at);
                    let waited = since.elapsed().as_secs_f64();
                    if s.newest.is_none_or(|n| n < frame) && waited > s.spec.hang_after_s {
                        eprintln!(
                            "launch: {} (pid {}) is hung: frame {frame} ready for {waited:.1} s with no progress; killing it",
                            s.spec.name,
                            stage.pid()
                        );
                        stage.kill();
                    }
                }
                if let Some(status) = stage.exited()? {
                    let crashed = !status.success();
                    let again = match s.spec.restart {
                        Restart::Always => true,
                        Restart::OnFailure => crashed,
                        Restart::Never => false,
                    } && s.restarts < s.spec.max_restarts;
                    if !crashed && !again && !signals::stop_requested() {
                        // Ended cleanly on its own or stopped by someone else (a hand swap,
                        // whose replacement this launcher does not watch).
                        ledger.swapped.insert(s.spec.name.clone());
                    }
                    eprintln!(
                        "launch: {} (pid {}) exited with {status}{}",
                        s.spec.name,
                        stage.pid(),
                        if again {
                            format!(
                                "; restarting ({} of {})",
                                s.restarts + 1,
                                s.spec.max_restarts
                            )
                        } else {
                            String::new()
                        }
                    );
                    if crashed {
                        eprintln!("{}", stage.log_tail(5));
                    }
                    s.stage = None;
                    reported.insert(s.spec.name.clone(), 0);
                    if again {
                        s.restart_at = Some(Instant::now() + back_off(s.restarts));
                        s.restarts += 1;
                    }
                }
            } else if s.restart_at.is_some_and(|t| Instant::now() >= t) {
                start(s)?;
            }
        }
        if supervised
            .iter()
            .all(|s| s.stage.is_none() && s.restart_at.is_none())
        {
            eprintln!("launch: every stage has ended");
            break;
        }
        std::thread::sleep(Duration::from_millis(50));
    }
    eprintln!("launch: stopping");
    for s in supervised.iter_mut().rev() {
        if let Some(stage) = &mut s.stage {
            stage.stop(Duration::from_secs(5))?;
        }
    }
    if let Some(recorder) = recorder {
        let messages = recorder.finish()?;
        if taps.record.is_some() {
            eprintln!("launch: recorded {messages} messages");
        }
    }
    eprintln!("launch: {}", ledger.summary());
    Ok(())
}

/// Which frames the eyes extracted, EYES failed and 3-BUILD built, so that a frame that is
/// lost is reported by number, never silently (issue 17).
#[derive(Default)]
struct Ledger {
    /// Per frame, which eyes extracted it (left, right; a restarted eye extracts again).
    extracted: BTreeMap<u64, [bool; 2]>,
    built: std::collections::BTreeSet<u64>,
    failed: std::collections::BTreeSet<u64>,
    dropped: std::collections::BTreeSet<u64>,
    /// Stages that ended cleanly while the pipeline ran (done, or swapped by hand): what a
    /// replacement did is not in this ledger.
    swapped: std::collections::BTreeSet<String>,
}

impl Ledger {
    fn note(&mut self, stage: &str, report: &protocol::report::StageReport) {
        let frame = report.frame;
        match stage {
            "l_eye" | "r_eye" => {
                self.extracted.entry(frame).or_default()[(stage == "r_eye") as usize] = true
            }
            "eyes" if report.fusion_failed() && self.failed.insert(frame) => {
                eprintln!(
                    "launch: frame {frame}: EYES's fusion failed; it is built with nothing fused (see eyes.log)"
                );
            }
            "build3d" => {
                self.built.insert(frame);
                // A frame both eyes extracted, further behind the newest built than any
                // restart can bring back (the publishers' history), will not come.
                let reach = protocol::ipc::HISTORY as u64 + 1;
                let lost: Vec<u64> = self
                    .extracted
                    .iter()
                    .filter(|&(&k, &both)| both == [true; 2] && k + reach < frame)
                    .map(|(&k, _)| k)
                    .filter(|k| !self.built.contains(k) && !self.dropped.contains(k))
                    .collect();
                for k in lost {
                    eprintln!("launch: frame {k} was dropped: extracted, never built");
                    self.dropped.insert(k);
                }
            }
            _ => {}
        }
    }

    fn summary(&self) -> String {
        let unbuilt: Vec<u64> = self
            .extracted
            .iter()
            .filter(|&(k, &both)| both == [true; 2] && !self.built.contains(k))
            .map(|(&k, _)| k)
            .collect();
        let list = |v: &[u64]| {
            if v.is_empty() {
                "none".to_string()
            } else {
                v.iter().map(u64::to_string).collect::<Vec<_>>().join(", ")
            }
        };
        let failed: Vec<u64> = self.failed.iter().copied().collect();
        let swapped = if self.swapped.is_empty() {
            String::new()
        } else {
            let names: Vec<&str> = self.swapped.iter().map(String::as_str).collect();
            format!(
                " (as far as this launcher saw: {} ended cleanly while the pipeline ran; a hand swap's replacement is not watched)",
                names.join(", ")
            )
        };
        format!(
            "{} frame(s) built; extracted but not built: {}; fusion failed (built empty): {}{swapped}",
            self.built.len(),
            list(&unbuilt),
            list(&failed)
        )
    }
}
