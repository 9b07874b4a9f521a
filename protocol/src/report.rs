//! The per-frame report each stage binary prints on standard output, one JSON line per
//! frame, for the launcher's `report.json` (DESIGN.md, outputs): which process did the work,
//! how long it took on the wall and on the CPU (process start excluded), what it published.

use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

/// The marker that opens a report line, so the launcher can tell it from other output.
pub const REPORT_PREFIX: &str = "stereopsis-report ";

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct StageReport {
    pub stage: String,
    pub frame: u64,
    pub pid: u32,
    pub wall_ms: f64,
    pub cpu_ms: f64,
    /// Bytes of the message published for the frame (envelope included).
    pub bytes: u64,
    /// The process's peak resident memory so far (VmHWM), KiB.
    #[serde(default)]
    pub peak_rss_kib: u64,
    /// Stage-specific counts: regions, matches, polygons, ...
    pub counts: BTreeMap<String, f64>,
}

/// The process's peak resident set size (`VmHWM` of /proc/self/status), KiB; 0 if unknown.
pub fn peak_rss_kib() -> u64 {
    std::fs::read_to_string("/proc/self/status")
        .ok()
        .and_then(|s| {
            s.lines()
                .find_map(|l| l.strip_prefix("VmHWM:"))
                .and_then(|v| v.trim().trim_end_matches("kB").trim().parse().ok())
        })
        .unwrap_or(0)
}

/// CPU time of the process, all its threads, in milliseconds: over a frame, more than the wall
/// time when the frame's work runs on several threads (`build3d --threads`).
pub fn cpu_ms() -> f64 {
    let mut t = libc::timespec {
        tv_sec: 0,
        tv_nsec: 0,
    };
    // SAFETY: clock_gettime writes one timespec through the pointer it is given.
    if unsafe { libc::clock_gettime(libc::CLOCK_PROCESS_CPUTIME_ID, &mut t) } != 0 {
        return 0.0;
    }
    t.tv_sec as f64 * 1e3 + t.tv_nsec as f64 / 1e6
}

impl StageReport {
    /// The report of `stage`'s work on `frame`, begun at `started` with the thread's CPU clock
    /// at `cpu_started` ([`cpu_ms`]).
    pub fn of_frame(
        stage: &str,
        frame: u64,
        started: std::time::Instant,
        cpu_started: f64,
        bytes: usize,
        counts: &[(&str, f64)],
    ) -> StageReport {
        StageReport {
            stage: stage.to_string(),
            frame,
            pid: std::process::id(),
            wall_ms: started.elapsed().as_secs_f64() * 1e3,
            cpu_ms: cpu_ms() - cpu_started,
            bytes: bytes as u64,
            peak_rss_kib: peak_rss_kib(),
            counts: counts.iter().map(|&(k, v)| (k.to_string(), v)).collect(),
        }
    }

    /// The line to print: [`REPORT_PREFIX`] then the JSON object.
    pub fn line(&self) -> String {
        format!(
            "{REPORT_PREFIX}{}",
            serde_json::to_string(self).unwrap_or_default()
        )
    }

    /// Whether this is EYES's report of a frame whose fusion failed (its `failed` count; the
    /// frame went on with nothing fused).
    pub fn fusion_failed(&self) -> bool {
        self.counts.get("failed").is_some_and(|&f| f > 0.0)
    }

    /// Parses a line printed by [`StageReport::line`]; `None` for any other line.
    pub fn parse(line: &str) -> Option<StageReport> {
        serde_json::from_str(line.strip_prefix(REPORT_PREFIX)?).ok()
    }
}
