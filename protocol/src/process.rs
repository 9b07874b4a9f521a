//! What every stage binary does the same way (binaries only, behind the `ipc` feature): its
//! log on standard error (`RUST_LOG`, default info), its exit code (0, or 2 with the error and
//! its causes), files written atomically (a temporary name, then a rename: a crash never
//! leaves a half-written file), and the heap kept between frames.

use std::path::Path;
use std::process::ExitCode;

/// Keeps the memory a frame freed for the next frame (glibc's allocator; elsewhere nothing).
/// By default glibc maps buffers above 128 KiB afresh and hands the top of its heap back to the
/// kernel, so that each frame of a movie faults its per-pixel buffers in again: over 40
/// extractions of Cones, 75 600 page faults and 0.12–0.19 s in the kernel, against 4 400 and
/// none with this, for 0.6 MiB more peak RSS (bench/README.md). Buffers above 32 MiB (images
/// of about 8 M pixels and more) are still mapped and returned one by one.
pub fn keep_freed_memory() {
    #[cfg(all(target_os = "linux", target_env = "gnu"))]
    // SAFETY: mallopt takes plain integers and only changes the allocator's thresholds.
    unsafe {
        // Refused values leave glibc's defaults: slower, never wrong.
        libc::mallopt(libc::M_MMAP_THRESHOLD, 32 << 20);
        libc::mallopt(libc::M_TRIM_THRESHOLD, -1);
    }
}

/// The log on standard error, coloured only when that is a terminal (a log file under the
/// launcher holds plain text), without the crate's name (r_eye runs l_eye's library: its lines
/// would say `l_eye`; each stage has its own log).
///
/// Also restores the default action of SIGPIPE (Rust ignores it, so that a report line
/// written to a closed standard output panics): a stage whose reader has gone — `l_eye … |
/// head`, or a launcher killed outright — ends quietly at its next line, as Unix tools do,
/// instead of panicking or running on as an orphan.
pub fn init_logging() {
    use std::io::IsTerminal;
    #[cfg(unix)]
    // SAFETY: signal(2) with SIG_DFL changes only what this process does on SIGPIPE.
    unsafe {
        libc::signal(libc::SIGPIPE, libc::SIG_DFL);
    }
    tracing_subscriber::fmt()
        .with_env_filter(
            tracing_subscriber::EnvFilter::try_from_default_env().unwrap_or_else(|_| "info".into()),
        )
        .with_ansi(std::io::stderr().is_terminal())
        .with_target(false)
        .with_writer(std::io::stderr)
        .init();
}

/// The worker threads a stage uses: `requested` (`--threads`), or the machine's cores.
pub fn threads(requested: Option<usize>) -> Result<usize, String> {
    match requested {
        Some(0) => Err("--threads 0: a stage needs at least one thread".into()),
        Some(n) => Ok(n),
        None => Ok(std::thread::available_parallelism().map_or(1, |n| n.get())),
    }
}

/// 0 for success; otherwise prints `program: error: …` (with the causes, `{:#}`) and gives 2.
pub fn exit_code<E: std::fmt::Display>(program: &str, result: Result<(), E>) -> ExitCode {
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(error) => {
            eprintln!("{program}: error: {error:#}");
            ExitCode::from(2)
        }
    }
}

/// Writes `bytes` to `.NAME.partial` beside `target`, then renames it to `target`.
pub fn write_atomically(target: &Path, bytes: &[u8]) -> Result<(), String> {
    let name = target
        .file_name()
        .ok_or_else(|| format!("{}: not a file name", target.display()))?;
    let temporary = target.with_file_name(format!(".{}.partial", name.to_string_lossy()));
    std::fs::write(&temporary, bytes)
        .map_err(|e| format!("{}: cannot write: {e}", temporary.display()))?;
    std::fs::rename(&temporary, target)
        .map_err(|e| format!("{}: cannot write: {e}", target.display()))
}
