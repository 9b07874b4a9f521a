//! Helpers for the integration tests: finding the workspace's binaries and data, and synthetic
//! scenes with exact ground truth.

pub mod rds;
pub mod scenes;

use std::path::PathBuf;

/// The path of a workspace binary built beside the running test. `cargo test --workspace`
/// builds another package's binaries only in test mode, so each binary is built here (once per
/// test process, with the same profile, by the cargo that runs the tests): it is never missing
/// and never stale.
pub fn binary(name: &str) -> PathBuf {
    static BUILT: std::sync::Mutex<Vec<String>> = std::sync::Mutex::new(Vec::new());
    let mut dir = std::env::current_exe().expect("test executable path");
    dir.pop(); // the test executable
    if dir.ends_with("deps") {
        dir.pop();
    }
    let mut built = BUILT.lock().unwrap_or_else(|e| e.into_inner());
    if !built.iter().any(|b| b == name) {
        let cargo = std::env::var_os("CARGO").unwrap_or_else(|| "cargo".into());
        let mut build = std::process::Command::new(cargo);
        // Each stage binary lives in the package of its own name.
        build.args(["build", "--quiet", "-p", name, "--bin", name]);
        if dir.ends_with("release") {
            build.arg("--release");
        }
        let status = build.status().expect("running cargo build");
        assert!(status.success(), "cargo build -p {name} failed");
        built.push(name.to_string());
    }
    let path = dir.join(name);
    assert!(path.exists(), "{} was not built", path.display());
    path
}

/// Extracts both images with the default parameters and fuses them with the defaults (seed 1,
/// line-by-line intensity): the left network and the fusion.
pub fn fuse_images(
    left: &image::GrayImage,
    right: &image::GrayImage,
    max_disparity: u32,
) -> (protocol::RegionNetwork, eyes::Fusion) {
    fuse_images_with(left, right, max_disparity, eyes::DEFAULT_SMOOTHNESS)
}

/// [`fuse_images`] with the intermatch smoothness test on or off.
pub fn fuse_images_with(
    left: &image::GrayImage,
    right: &image::GrayImage,
    max_disparity: u32,
    smoothness: bool,
) -> (protocol::RegionNetwork, eyes::Fusion) {
    let (ln, rn) = networks(left, right);
    let fusion = fuse_networks(&ln, &rn, max_disparity, smoothness);
    (ln, fusion)
}

/// Both images' networks with the default parameters and their intensity images, as the eye
/// processes send them by default.
pub fn networks(
    left: &image::GrayImage,
    right: &image::GrayImage,
) -> (protocol::RegionNetwork, protocol::RegionNetwork) {
    let params = features::default_params();
    let network = |image: &image::GrayImage, side| {
        let mut network = features::extract(image, side, 0, &params).network;
        network.intensity_image = Some(image.as_raw().clone());
        network
    };
    (
        network(left, protocol::Side::Left),
        network(right, protocol::Side::Right),
    )
}

/// Fuses two networks as [`fuse_images_with`] does.
pub fn fuse_networks(
    ln: &protocol::RegionNetwork,
    rn: &protocol::RegionNetwork,
    max_disparity: u32,
    smoothness: bool,
) -> eyes::Fusion {
    use eyes::{fuse, FusionParams, View};
    fuse(
        &View::new(ln),
        &View::new(rn),
        FusionParams {
            max_disparity,
            seed: 1,
            intensity: eyes::DEFAULT_INTENSITY,
            smoothness,
            stop_after: None,
        },
    )
    .expect("fusion halts")
}

/// A file of a Middlebury 2003 scene (`data/middlebury2003/SCENE/NAME`), averaged in blocks of
/// 4 as the committed fusions were made.
pub fn block4(scene: &str, name: &str) -> image::GrayImage {
    let image = image::open(data(&format!("middlebury2003/{scene}/{name}")))
        .unwrap()
        .into_luma8();
    let options = features::input::InputOptions {
        window: None,
        block: 4,
    };
    features::input::prepare(&image, options).unwrap()
}

/// How a fusion of a real pair scores against its ground truth (issue 3): `gt` is the left
/// ground-truth image as prepared with the images (windowed, block-averaged), whose grey level
/// is `scale` times the disparity in the fused image's pixels (0: unknown).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FusionScore {
    /// The share of ground-truth pixels whose region is a part of some steregion.
    pub matched: f64,
    /// The share of fused boundary points (with ground truth) within 1 px of it.
    pub within_1px: f64,
    pub points_with_truth: u64,
}

pub fn fusion_score(
    left: &protocol::RegionNetwork,
    fusion: &eyes::Fusion,
    gt: &image::GrayImage,
    scale: f32,
) -> FusionScore {
    let mut matched = vec![false; left.regions.len()];
    for s in &fusion.steregions {
        for &p in &s.left_parts {
            matched[p as usize] = true;
        }
    }
    let (mut gt_pixels, mut gt_matched) = (0u64, 0u64);
    for (r, &m) in matched.iter().enumerate() {
        for iv in left.intervals_of(r) {
            for x in iv.start..=iv.end {
                if gt.get_pixel(x, iv.line)[0] > 0 {
                    gt_pixels += 1;
                    gt_matched += m as u64;
                }
            }
        }
    }
    let (mut good, mut with_gt) = (0u64, 0u64);
    for p in fusion.steregions.iter().flat_map(|s| &s.points) {
        let g = gt.get_pixel(p.column_left, p.line)[0];
        if g == 0 {
            continue;
        }
        with_gt += 1;
        let d = p.column_left as f32 - p.column_right as f32;
        good += ((d - g as f32 / scale).abs() <= 1.0) as u64;
    }
    FusionScore {
        matched: gt_matched as f64 / gt_pixels.max(1) as f64,
        within_1px: good as f64 / with_gt.max(1) as f64,
        points_with_truth: with_gt,
    }
}

/// A file of the repository's `data/` directory.
pub fn data(relative: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../data")
        .join(relative)
}

/// A fresh scratch directory for one test.
pub fn scratch(test: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("stereopsis-{test}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).expect("scratch directory");
    dir
}

/// The next message of `subscriber`, waiting up to `seconds`; panics (failing the test) when none
/// comes or it is malformed.
pub fn receive_within<M: protocol::Message>(
    subscriber: &protocol::ipc::Subscriber,
    seconds: u64,
) -> (protocol::Header, M, usize) {
    let deadline = std::time::Instant::now() + std::time::Duration::from_secs(seconds);
    loop {
        if let Some(message) = subscriber.receive::<M>().expect("receiving") {
            return message.expect("a well-formed message");
        }
        assert!(
            std::time::Instant::now() < deadline,
            "nothing received within {seconds} s"
        );
        std::thread::sleep(std::time::Duration::from_millis(20));
    }
}
