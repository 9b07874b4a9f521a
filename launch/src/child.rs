//! A stage running as an OS process: its standard output read for the per-frame reports
//! (`protocol::report`), its standard error kept in a log file, stopped with SIGTERM (which
//! `node.wait()` and the WaitSets of the stages turn into a clean exit) and SIGKILL after a
//! grace period.

use anyhow::{Context, Result};
use protocol::report::StageReport;
use std::io::BufRead;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, ExitStatus, Stdio};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

pub struct Stage {
    pub name: String,
    pub binary: PathBuf,
    pub log: PathBuf,
    child: Child,
    reports: Arc<Mutex<Vec<StageReport>>>,
    reader: Option<std::thread::JoinHandle<()>>,
}

impl Stage {
    /// Starts `binary` with `args`; its standard error goes to `log`, appended to what is
    /// there when `append` (a restarted stage keeps its predecessor's log, after a marker line).
    pub fn start(
        name: &str,
        binary: &Path,
        args: &[String],
        (log, append): (&Path, bool),
        env: &[(String, String)],
    ) -> Result<Stage> {
        use std::io::Write as _;
        let mut log_file = std::fs::OpenOptions::new()
            .create(true)
            .write(true)
            .append(append)
            .truncate(!append)
            .open(log)
            .with_context(|| format!("{}: cannot create the log", log.display()))?;
        if append {
            let _ = writeln!(log_file, "--- launch: {name} restarted ---");
        }
        let mut child = Command::new(binary)
            .args(args)
            .envs(env.iter().map(|(k, v)| (k, v)))
            .stdin(Stdio::null())
            .stdout(Stdio::piped())
            .stderr(log_file)
            .spawn()
            .with_context(|| format!("{}: cannot start the {name} stage", binary.display()))?;
        let reports = Arc::new(Mutex::new(Vec::new()));
        let stdout = child.stdout.take().expect("piped");
        let sink = Arc::clone(&reports);
        let reader = std::thread::spawn(move || {
            for line in std::io::BufReader::new(stdout).lines() {
                let Ok(line) = line else { break };
                if let Some(report) = StageReport::parse(&line) {
                    sink.lock().unwrap_or_else(|e| e.into_inner()).push(report);
                }
            }
        });
        Ok(Stage {
            name: name.to_string(),
            binary: binary.to_path_buf(),
            log: log.to_path_buf(),
            child,
            reports,
            reader: Some(reader),
        })
    }

    pub fn pid(&self) -> u32 {
        self.child.id()
    }

    /// The reports received so far.
    pub fn reports(&self) -> Vec<StageReport> {
        self.reports
            .lock()
            .unwrap_or_else(|e| e.into_inner())
            .clone()
    }

    /// The exit status, if the process has ended.
    pub fn exited(&mut self) -> Result<Option<ExitStatus>> {
        self.child
            .try_wait()
            .with_context(|| format!("watching the {} stage", self.name))
    }

    /// Kills the process (SIGKILL: works on a stopped or hung one too); `exited` then reports it.
    pub fn kill(&mut self) {
        let _ = self.child.kill();
    }

    /// Asks the process to stop (SIGTERM), waits up to `grace`, then kills it.
    pub fn stop(&mut self, grace: Duration) -> Result<ExitStatus> {
        if let Some(status) = self.exited()? {
            return Ok(self.finish(status));
        }
        // SAFETY: kill(2) on the pid of a child we have not yet reaped.
        unsafe {
            libc::kill(self.child.id() as i32, libc::SIGTERM);
        }
        let deadline = Instant::now() + grace;
        while Instant::now() < deadline {
            if let Some(status) = self.exited()? {
                return Ok(self.finish(status));
            }
            std::thread::sleep(Duration::from_millis(20));
        }
        let _ = self.child.kill();
        let status = self
            .child
            .wait()
            .with_context(|| format!("stopping the {} stage", self.name))?;
        Ok(self.finish(status))
    }

    fn finish(&mut self, status: ExitStatus) -> ExitStatus {
        if let Some(reader) = self.reader.take() {
            let _ = reader.join();
        }
        status
    }

    /// The last lines of the stage's log, for an error message.
    pub fn log_tail(&self, lines: usize) -> String {
        let text = std::fs::read_to_string(&self.log).unwrap_or_default();
        let all: Vec<&str> = text.lines().collect();
        all[all.len().saturating_sub(lines)..].join("\n")
    }
}

impl Drop for Stage {
    fn drop(&mut self) {
        if let Ok(None) = self.child.try_wait() {
            let _ = self.stop(Duration::from_secs(2));
        }
    }
}
