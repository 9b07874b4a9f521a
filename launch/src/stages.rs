//! The four stages of the pipeline (thesis I D: L_EYE, R_EYE, EYES, 3-BUILD) and where their
//! binaries are: a `--stage NAME=PATH` override, else beside the launcher.

use anyhow::{bail, Context, Result};
use std::path::{Path, PathBuf};

/// The stages, upstream first.
pub const STAGES: [&str; 4] = ["l_eye", "r_eye", "eyes", "build3d"];

/// Binary paths of the four stages.
#[derive(Debug, Clone)]
pub struct Binaries {
    paths: Vec<(String, PathBuf)>,
}

impl Binaries {
    /// Resolves each stage: an override from `overrides` (`NAME=PATH`), else the binary of that
    /// name beside the running launcher (under cargo, built first). Refuses a stage that is
    /// stale or speaks another protocol, and removes dead nodes' files.
    pub fn resolve(overrides: &[String]) -> Result<Binaries> {
        let mut paths = Vec::new();
        for o in overrides {
            let Some((name, path)) = o.split_once('=') else {
                bail!("--stage {o}: expected NAME=PATH");
            };
            if !STAGES.contains(&name) {
                bail!(
                    "--stage {o}: unknown stage {name:?} (stages: {})",
                    STAGES.join(", ")
                );
            }
            // Absolute, so that a relative path is not looked up on PATH (nor against the
            // stage's own working directory).
            let path = std::path::absolute(path)
                .with_context(|| format!("--stage {o}: cannot resolve the path"))?;
            if !path.is_file() {
                bail!("--stage {o}: {}: no such file", path.display());
            }
            paths.push((name.to_string(), path));
        }
        let exe = std::env::current_exe().context("locating the launcher")?;
        let dir = exe.parent().map(Path::to_path_buf).unwrap_or_default();
        let own: Vec<&str> = STAGES
            .into_iter()
            .filter(|name| !paths.iter().any(|(n, _)| n == name))
            .collect();
        // Under cargo, the stages are built every time (cargo builds only the launcher's own
        // package; a no-op when they are fresh), so that an edited stage never runs stale.
        build_under_cargo(&own, &dir)?;
        for name in own {
            let path = dir.join(name);
            if !path.is_file() {
                bail!(
                    "{}: stage binary not found beside the launcher (build the workspace: cargo build --release --workspace)",
                    path.display()
                );
            }
            not_older_than_its_sources(name, &path)?;
            paths.push((name.to_string(), path));
        }
        for (name, path) in &paths {
            speaks_our_protocol(name, path)?;
        }
        // What killed stages of earlier runs left under iceoryx2's directories goes before a
        // pipeline starts (each stage's node also tries, but a run whose stages all died left
        // no one to).
        match protocol::ipc::remove_dead_nodes() {
            Ok((removed, failed)) => {
                if removed > 0 {
                    eprintln!("launch: removed the files of {removed} dead iceoryx2 node(s)");
                }
                // Harmless to this run (its stages make nodes of their own), but named, so that
                // a user can remove what iceoryx2 cannot.
                for failure in failed {
                    eprintln!(
                        "launch: warning: the files of a dead iceoryx2 node could not be removed \
                         ({failure}); they do not affect this run"
                    );
                }
            }
            Err(e) => eprintln!("launch: warning: listing iceoryx2's nodes: {e}"),
        }
        Ok(Binaries { paths })
    }

    pub fn of(&self, stage: &str) -> &Path {
        &self
            .paths
            .iter()
            .find(|(n, _)| n == stage)
            .expect("every stage resolved")
            .1
    }
}

/// When the launcher runs under cargo and some of its stages are its own (`names`), builds the
/// workspace's binaries with cargo, with the launcher's profile.
fn build_under_cargo(names: &[&str], dir: &Path) -> Result<()> {
    let Some(cargo) = std::env::var_os("CARGO") else {
        return Ok(());
    };
    if names.is_empty() {
        return Ok(());
    }
    // The workspace the launcher was built from, whatever the working directory.
    let Some(manifest) = Path::new(env!("CARGO_MANIFEST_DIR"))
        .parent()
        .map(|w| w.join("Cargo.toml"))
        .filter(|m| m.is_file())
    else {
        return Ok(());
    };
    let mut command = std::process::Command::new(cargo);
    // From the workspace's root, whatever the launcher's working directory: cargo finds its
    // configuration (`.cargo/config.toml`, the target CPU) from there, and a build without it
    // would rebuild everything for another CPU, undoing the user's build and the next one.
    if let Some(root) = manifest.parent() {
        command.current_dir(root);
    }
    // All the workspace's binaries, as `cargo build --workspace` builds them: the same
    // features for every shared crate, so that this build and the user's own do not undo each
    // other's (a build of a few packages can resolve features differently).
    command.args([
        "build",
        "--quiet",
        "--workspace",
        "--bins",
        "--manifest-path",
    ]);
    command.arg(manifest);
    if dir.ends_with("release") {
        command.arg("--release");
    }
    let status = command
        .status()
        .context("running cargo build for the stages")?;
    if !status.success() {
        bail!("cargo build of the stages ({}) failed", names.join(", "));
    }
    Ok(())
}

/// The workspace the launcher was built from, if it is still there (a developer's checkout):
/// a stage binary beside the launcher that is older than a source it is built from is stale.
fn not_older_than_its_sources(name: &str, binary: &Path) -> Result<()> {
    let Some(workspace) = Path::new(env!("CARGO_MANIFEST_DIR")).parent() else {
        return Ok(());
    };
    // The stage's crate and the workspace crates it is built from (its Cargo.toml's).
    let mut sources = vec![workspace.join(name), workspace.join("protocol")];
    if name.ends_with("_eye") {
        sources.extend([workspace.join("l_eye"), workspace.join("features")]);
    }
    if !sources.iter().all(|d| d.join("Cargo.toml").is_file()) {
        return Ok(());
    }
    let built = std::fs::metadata(binary)
        .and_then(|m| m.modified())
        .with_context(|| format!("{}: cannot read its time", binary.display()))?;
    let mut newest: Option<(std::time::SystemTime, PathBuf)> = None;
    let mut stack: Vec<PathBuf> = sources
        .iter()
        .flat_map(|d| [d.join("src"), d.join("Cargo.toml")])
        .collect();
    while let Some(path) = stack.pop() {
        let Ok(meta) = std::fs::metadata(&path) else {
            continue;
        };
        if meta.is_dir() {
            if let Ok(entries) = std::fs::read_dir(&path) {
                stack.extend(entries.flatten().map(|e| e.path()));
            }
        } else if let Ok(t) = meta.modified() {
            if newest.as_ref().is_none_or(|(n, _)| t > *n) {
                newest = Some((t, path));
            }
        }
    }
    match newest {
        Some((t, source)) if t > built => bail!(
            "{}: the {name} stage is older than its source {}: build the workspace (cargo build --release --workspace)",
            binary.display(),
            source.display()
        ),
        _ => Ok(()),
    }
}

/// Asks `binary` which protocol version it speaks (`--protocol-version`) and refuses a stage
/// that speaks another than this launcher's, or none.
fn speaks_our_protocol(name: &str, binary: &Path) -> Result<()> {
    let mut child = std::process::Command::new(binary)
        .arg("--protocol-version")
        .stdin(std::process::Stdio::null())
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::null())
        .spawn()
        .with_context(|| format!("{}: cannot start the {name} stage", binary.display()))?;
    let deadline = std::time::Instant::now() + std::time::Duration::from_secs(10);
    while child.try_wait()?.is_none() {
        if std::time::Instant::now() > deadline {
            let _ = child.kill();
            let _ = child.wait();
            bail!(
                "{}: the {name} stage did not answer --protocol-version within 10 s",
                binary.display()
            );
        }
        std::thread::sleep(std::time::Duration::from_millis(5));
    }
    let mut text = String::new();
    if let Some(mut out) = child.stdout.take() {
        use std::io::Read as _;
        let _ = out.read_to_string(&mut text);
    }
    match text.trim().parse::<u16>() {
        Ok(v) if v == protocol::PROTOCOL_VERSION => Ok(()),
        Ok(v) => bail!(
            "{}: the {name} stage speaks protocol version {v}, this launcher {}: refused (rebuild it)",
            binary.display(),
            protocol::PROTOCOL_VERSION
        ),
        Err(_) => bail!(
            "{}: the {name} stage does not report its protocol version (`--protocol-version` printed {:?}): refused",
            binary.display(),
            text.trim()
        ),
    }
}
