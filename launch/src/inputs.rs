//! What `launch run` is given, checked before any process starts: the stereo pairs (one pair,
//! or two directories paired by sorted name), their sizes, the block averaging, the rig and
//! the disparity range. Every problem is an error that names the file.

use anyhow::{bail, Context, Result};
use std::path::{Path, PathBuf};

/// The largest image accepted (pixels), as the eyes enforce it.
pub const MAX_PIXELS: u64 = 64 << 20;
/// `--block auto` averages down until the longer side is at most this: the thesis worked on
/// 100×100 windows averaged from 500×500, and the fusion's cost grows with the image. Without
/// `--thesis` it is the finest level of the coarse-to-fine fusion, and 3-BUILD's per-pixel step
/// works at the images' own size: fusing at twice this size measured no better and fifteen
/// times slower (ARCHITECTURE.md, "Defaults").
pub const AUTO_SIDE: u32 = 128;

const EXTENSIONS: [&str; 8] = ["png", "pgm", "ppm", "pnm", "jpg", "jpeg", "tif", "tiff"];

/// The frames of a run: (left, right) image paths.
pub fn pairs(left_dir: &Path, right_dir: &Path) -> Result<Vec<(PathBuf, PathBuf)>> {
    let list = |dir: &Path| -> Result<Vec<PathBuf>> {
        let mut files: Vec<PathBuf> = std::fs::read_dir(dir)
            .with_context(|| format!("{}: cannot read the directory", dir.display()))?
            .filter_map(|e| e.ok().map(|e| e.path()))
            .filter(|p| {
                p.extension()
                    .and_then(|e| e.to_str())
                    .is_some_and(|e| EXTENSIONS.contains(&e.to_ascii_lowercase().as_str()))
            })
            .collect();
        files.sort();
        Ok(files)
    };
    let (left, right) = (list(left_dir)?, list(right_dir)?);
    if left.is_empty() {
        bail!("{}: no images", left_dir.display());
    }
    if left.len() != right.len() {
        bail!(
            "{} has {} images but {} has {}: frames are paired by sorted name",
            left_dir.display(),
            left.len(),
            right_dir.display(),
            right.len()
        );
    }
    Ok(left.into_iter().zip(right).collect())
}

/// The size of an image, read from its header only.
pub fn size_of(path: &Path) -> Result<(u32, u32)> {
    let reader = image::ImageReader::open(path)
        .with_context(|| format!("{}: cannot open", path.display()))?
        .with_guessed_format()
        .with_context(|| format!("{}: cannot read", path.display()))?;
    let (w, h) = reader
        .into_dimensions()
        .with_context(|| format!("{}: not a readable image", path.display()))?;
    if w < 2 || h < 2 {
        bail!("{}: {w}×{h} is too small (at least 2×2)", path.display());
    }
    if w as u64 * h as u64 > MAX_PIXELS {
        bail!(
            "{}: {w}×{h} is above the limit of {MAX_PIXELS} pixels",
            path.display()
        );
    }
    Ok((w, h))
}

/// Checks that every pair has two images of one size, and all frames the same size.
pub fn common_size(pairs: &[(PathBuf, PathBuf)]) -> Result<(u32, u32)> {
    let mut size = None;
    for (l, r) in pairs {
        let (a, b) = (size_of(l)?, size_of(r)?);
        if a != b {
            bail!(
                "{} is {}×{} but {} is {}×{}: a stereo pair has one size",
                l.display(),
                a.0,
                a.1,
                r.display(),
                b.0,
                b.1
            );
        }
        match size {
            None => size = Some(a),
            Some(s) if s != a => bail!(
                "{}: {}×{} differs from the first frame's {}×{}",
                l.display(),
                a.0,
                a.1,
                s.0,
                s.1
            ),
            _ => {}
        }
    }
    size.context("no frames")
}

/// `--block`: a factor, or `auto`.
pub fn block_for(block: &str, (w, h): (u32, u32)) -> Result<u32> {
    let k = if block == "auto" {
        w.max(h).div_ceil(AUTO_SIDE).max(1)
    } else {
        match block.parse::<u32>() {
            Ok(k) if k >= 1 => k,
            _ => bail!("--block {block}: expected a positive integer or auto"),
        }
    };
    if w / k < 2 || h / k < 2 {
        bail!("--block {k}: a {w}×{h} image would shrink below 2×2");
    }
    Ok(k)
}

/// What the rig file holds, as checked by the build3d stage (which owns the rig's meaning).
#[derive(Debug, Clone, serde::Deserialize, serde::Serialize)]
pub struct RigSummary {
    pub focal_px: f64,
    pub baseline_m: f64,
    pub cx: Option<f64>,
    pub cy: Option<f64>,
    pub max_disparity: Option<u32>,
}

/// Has the build3d binary check the rig file, so that a bad one fails before anything runs.
pub fn check_rig(build3d: &Path, rig: &Path) -> Result<RigSummary> {
    let output = std::process::Command::new(build3d)
        .args(["--check-rig", "--rig"])
        .arg(rig)
        .output()
        .with_context(|| format!("{}: cannot run", build3d.display()))?;
    if !output.status.success() {
        let message = String::from_utf8_lossy(&output.stderr);
        bail!("{}", message.trim().trim_start_matches("build3d: error: "));
    }
    serde_json::from_slice(&output.stdout).with_context(|| {
        format!(
            "{}: unexpected answer checking {}",
            build3d.display(),
            rig.display()
        )
    })
}
