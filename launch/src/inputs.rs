//! What `launch run` is given, checked before any process starts: the stereo pairs (one pair,
//! or two directories paired by sorted name), their sizes, the block averaging, the rig and
//! the disparity range. Every problem is an error that names the file.

use anyhow::{bail, Context, Result};
use std::path::{Path, PathBuf};

/// The largest image accepted (pixels), as the eyes enforce it.
pub const MAX_PIXELS: u64 = 64 << 20;
/// `--block auto` averages a stereo pair down until the longer side is at most this. Without
/// `--thesis` it is the finest level of the coarse-to-fine fusion, and 3-BUILD's per-pixel
/// step works at the images' own size. On Middlebury's 450×375 pairs (block 2) it measured as
/// well as fusing at full size, at an eighth of the time, and better than the thesis's working
/// size ([`PACED_SIDE`], block 4), at three to four times its time (ARCHITECTURE.md, "Session
/// 34"): bad-1 Cones 3.3 / Teddy 5.7 % against 3.2 / 5.7 % at full size and 3.7 / 6.2 % at block 4.
pub const AUTO_SIDE: u32 = 256;

/// `--block auto` for a movie (frames must keep pace) and for `--thesis` (the thesis worked on
/// 100×100 windows averaged from 500×500): the longer side at most this.
pub const PACED_SIDE: u32 = 128;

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

/// The longest side `--block auto` leaves a run's images: [`PACED_SIDE`] for a movie of
/// `frames` and for the thesis's process, else [`AUTO_SIDE`].
pub fn auto_side(thesis: bool, frames: usize) -> u32 {
    if thesis || frames > 1 {
        PACED_SIDE
    } else {
        AUTO_SIDE
    }
}

/// `--block`: a factor, or `auto` (the longer side at most `auto_side`).
pub fn block_for(block: &str, (w, h): (u32, u32), auto_side: u32) -> Result<u32> {
    let k = if block == "auto" {
        w.max(h).div_ceil(auto_side).max(1)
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

#[cfg(test)]
mod tests {
    use super::{auto_side, block_for};

    #[test]
    fn a_pair_fuses_at_twice_the_thesis_size_and_a_movie_at_it() {
        let middlebury = (450, 375);
        let auto = |thesis, frames| block_for("auto", middlebury, auto_side(thesis, frames));
        assert_eq!(auto(false, 1).unwrap(), 2);
        assert_eq!(auto(false, 30).unwrap(), 4);
        assert_eq!(auto(true, 1).unwrap(), 4);
        // A 1.5 Mpixel pair: its longer side down to at most 256.
        assert_eq!(
            block_for("auto", (1400, 1100), auto_side(false, 1)).unwrap(),
            6
        );
        assert_eq!(block_for("3", middlebury, auto_side(false, 1)).unwrap(), 3);
        assert!(block_for("0", middlebury, 256).is_err());
        assert!(block_for("300", middlebury, 256).is_err());
    }
}
