//! The embedded sample: a real stereo pair that ships inside the launcher, so that a bare
//! `cargo run --release` shows the whole system working. Middlebury 2003 "Teddy" (left im2,
//! right im6, quarter size), by D. Scharstein and R. Szeliski, "High-accuracy stereo depth maps
//! using structured light", IEEE CVPR 2003; used with the citation Middlebury asks for.

use anyhow::{Context, Result};
use std::path::PathBuf;

pub const CITATION: &str = "Middlebury 2003 \"Teddy\" (D. Scharstein and R. Szeliski, \"High-accuracy stereo depth maps using structured light\", CVPR 2003)";

const LEFT: &[u8] = include_bytes!("../../data/middlebury2003/teddy/im2.png");
const RIGHT: &[u8] = include_bytes!("../../data/middlebury2003/teddy/im6.png");

/// Writes the pair into a fresh directory under the system's temporary directory.
pub fn write() -> Result<(PathBuf, PathBuf)> {
    let dir = std::env::temp_dir().join(format!("stereopsis-sample-{}", std::process::id()));
    std::fs::create_dir_all(&dir).with_context(|| format!("{}: cannot create", dir.display()))?;
    let (left, right) = (dir.join("teddy_im2.png"), dir.join("teddy_im6.png"));
    for (path, bytes) in [(&left, LEFT), (&right, RIGHT)] {
        std::fs::write(path, bytes).with_context(|| format!("{}: cannot write", path.display()))?;
    }
    Ok((left, right))
}
