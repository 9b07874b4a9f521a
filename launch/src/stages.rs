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
    /// name beside the running launcher. Under `cargo run` a missing stage is built first
    /// (cargo builds only the launcher's own package), with the launcher's profile.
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
            let path = PathBuf::from(path);
            if !path.is_file() {
                bail!("--stage {o}: {}: no such file", path.display());
            }
            paths.push((name.to_string(), path));
        }
        let exe = std::env::current_exe().context("locating the launcher")?;
        let dir = exe.parent().map(Path::to_path_buf).unwrap_or_default();
        for name in STAGES {
            if paths.iter().any(|(n, _)| n == name) {
                continue;
            }
            let path = dir.join(name);
            if !path.is_file() {
                build_under_cargo(name, &dir)?;
            }
            if !path.is_file() {
                bail!(
                    "{}: stage binary not found beside the launcher (build the workspace: cargo build --release --workspace)",
                    path.display()
                );
            }
            paths.push((name.to_string(), path));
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

/// When the launcher runs under cargo, builds a missing stage binary with cargo.
fn build_under_cargo(name: &str, dir: &Path) -> Result<()> {
    let Some(cargo) = std::env::var_os("CARGO") else {
        return Ok(());
    };
    eprintln!("launch: building the {name} stage");
    let mut command = std::process::Command::new(cargo);
    command.args(["build", "--quiet", "-p", name, "--bin", name]);
    if dir.ends_with("release") {
        command.arg("--release");
    }
    let status = command
        .status()
        .with_context(|| format!("running cargo build -p {name}"))?;
    if !status.success() {
        bail!("cargo build -p {name} failed");
    }
    Ok(())
}
