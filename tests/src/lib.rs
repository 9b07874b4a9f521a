//! Helpers for the integration tests: finding the workspace's binaries and data, and synthetic
//! scenes with exact ground truth.

pub mod calibrated;
pub mod movie;
pub mod rds;
pub mod scenes;

use std::path::{Path, PathBuf};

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
        // From the workspace's root, where cargo finds `.cargo/config.toml`, as the launcher
        // builds (the same flags: no build undoes another's).
        build.current_dir(concat!(env!("CARGO_MANIFEST_DIR"), "/.."));
        // All the binaries, as the launcher and `cargo build --workspace` build them (the same
        // features for the shared crates: no build undoes another's).
        build.args(["build", "--quiet", "--workspace", "--bins"]);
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
    fuse_networks_with(
        ln,
        rn,
        eyes::FusionParams {
            smoothness,
            ..eyes::FusionParams::defaults(max_disparity)
        },
    )
}

/// Fuses two networks with these parameters.
pub fn fuse_networks_with(
    ln: &protocol::RegionNetwork,
    rn: &protocol::RegionNetwork,
    params: eyes::FusionParams,
) -> eyes::Fusion {
    use eyes::{fuse, View};
    fuse(&View::new(ln), &View::new(rn), params).expect("fusion halts")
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

/// The network of a Middlebury 2003 image (`data/middlebury2003/SCENE/NAME`) averaged in
/// blocks of `block`, extracted with the default parameters (its `block` recorded) and carrying
/// its intensity image and, when block-averaged, its original, as `l_eye --block` sends it: a level
/// of a coarse-to-fine pyramid.
pub fn network_at(
    scene: &str,
    name: &str,
    side: protocol::Side,
    block: u32,
) -> protocol::RegionNetwork {
    network_of(
        &data(&format!("middlebury2003/{scene}/{name}")),
        side,
        block,
    )
}

/// [`network_at`] for any image file.
pub fn network_of(path: &Path, side: protocol::Side, block: u32) -> protocol::RegionNetwork {
    network_of_image(&image::open(path).unwrap().into_luma8(), side, block)
}

/// [`network_at`] for an image in memory.
pub fn network_of_image(
    image: &image::GrayImage,
    side: protocol::Side,
    block: u32,
) -> protocol::RegionNetwork {
    let options = features::input::InputOptions {
        window: None,
        block,
    };
    let averaged = features::input::prepare(image, options).unwrap();
    let params = protocol::ExtractionParams {
        block,
        ..features::default_params()
    };
    let mut network = features::extract(&averaged, side, 0, &params).network;
    network.intensity_image = Some(averaged.as_raw().clone());
    network.original = (block > 1).then(|| grey_image(image));
    network
}

/// The number in the environment variable `name`, else `default`: how the measurement examples
/// (`fuse_pair`, `suite`, `suite_points`) take a parameter to override.
pub fn env_number(name: &str, default: f64) -> f64 {
    std::env::var(name).map_or(default, |v| {
        v.parse()
            .unwrap_or_else(|_| panic!("{name}: a number, not {v:?}"))
    })
}

/// An image as the messages carry it.
pub fn grey_image(image: &image::GrayImage) -> protocol::GreyImage {
    protocol::GreyImage {
        width: image.width(),
        height: image.height(),
        pixels: image.as_raw().clone(),
    }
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

/// Issue 13's diagnosis of a fusion against ground truth: the error of the fused boundary points
/// split into *wrong matches* (the match's disparity, the median of its points', is far from the
/// median ground truth over its left parts' pixels: they are not the same surface) and *right
/// matches with mislocated points* (the match is the right surface, the point is off by more
/// than 1 px). `gt` and `scale` as for [`fusion_score`]; `block` is the factor the fused images
/// were averaged by, so that distances are also counted in full-size pixels.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Diagnosis {
    /// Fused points with ground truth.
    pub points: u64,
    /// Of them, in wrong matches.
    pub in_wrong_matches: u64,
    /// In right matches, within 1 px of the ground truth (of the fused image).
    pub right_within_1px: u64,
    /// In right matches, more than 1 px off.
    pub right_mislocated: u64,
    /// All points within 1 px at the ground truth's full size: |d × block − truth| ≤ 1, the
    /// truth that of the full-size pixel at the fused pixel's centre where the full-size ground
    /// truth is given (else the block-averaged one, which mixes surfaces at depth edges).
    pub within_1px_full: u64,
    /// Of the points, those with a full-size ground truth (the denominator of
    /// `within_1px_full` when it was given).
    pub points_full: u64,
    /// The same two counts over the points whose full-size pixel is visible in both images (the
    /// left-right check of the ground truth, as `launch eval` scores maps), when the right
    /// image's full-size truth is given: an occluded point has nothing to be fused with.
    pub within_1px_visible: u64,
    pub points_visible: u64,
    /// Ground-truth pixels of the left image, those in matched regions, those in wrong matches.
    pub gt_pixels: u64,
    pub gt_matched: u64,
    pub gt_in_wrong: u64,
    /// Of the ground-truth pixels, those not occluded (as for `within_1px_visible`), and those
    /// of them in matched regions: an occluded region left unmatched is the fusion right.
    pub gt_visible: u64,
    pub gt_visible_matched: u64,
    /// Steregions with ground truth, and the wrong ones among them.
    pub matches: u64,
    pub wrong_matches: u64,
}

impl Diagnosis {
    /// The far in "far from the match's": one pixel of the fused image or two of the full-size
    /// one, whichever is more.
    pub fn tolerance(block: u32) -> f32 {
        (2.0 / block as f32).max(1.0)
    }

    pub fn share(part: u64, whole: u64) -> f64 {
        part as f64 / whole.max(1) as f64
    }

    /// One Markdown table row: points, wrong, right within 1 px, right mislocated, within 1 px
    /// at full size (of all points, of the non-occluded), gt pixels matched (of all, of the
    /// non-occluded), gt pixels in wrong matches (shares in %).
    pub fn row(&self, name: &str) -> String {
        let p = |a: u64, b: u64| format!("{:.1}", 100.0 * Self::share(a, b));
        format!(
            "| {name} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {}/{} |",
            self.points,
            p(self.in_wrong_matches, self.points),
            p(self.right_within_1px, self.points),
            p(self.right_mislocated, self.points),
            p(self.within_1px_full, self.points_full),
            p(self.within_1px_visible, self.points_visible),
            p(self.gt_matched, self.gt_pixels),
            p(self.gt_visible_matched, self.gt_visible),
            p(self.gt_in_wrong, self.gt_pixels),
            self.wrong_matches,
            self.matches
        )
    }

    pub const HEADER: &'static str = "| pair | points | in wrong matches % | right, within 1 px % | right, mislocated % | within 1 px full size % | the same, non-occluded % | gt pixels matched % | the same, non-occluded % | gt pixels in wrong matches % | wrong / matches |\n|---|---|---|---|---|---|---|---|---|---|---|";
}

/// `refined`: the points' sub-pixel disparities ([`eyes::subpixel::refine`]), in the order of
/// the steregions' points, to be judged instead of the integer ones. `full`: the ground truth
/// at full size (disparities × `scale / block`), for `within_1px_full`, and the right image's,
/// for `within_1px_visible`.
pub fn diagnose(
    left: &protocol::RegionNetwork,
    fusion: &eyes::Fusion,
    (gt, full): (
        &image::GrayImage,
        Option<(&image::GrayImage, Option<&image::GrayImage>)>,
    ),
    scale: f32,
    block: u32,
    refined: Option<&[f32]>,
) -> Diagnosis {
    let mut next = 0usize;
    let mut disparity_of = |p: &eyes::FusedPoint| {
        next += 1;
        refined.map_or(p.column_left as f32 - p.column_right as f32, |r| {
            r[next - 1]
        })
    };
    let mut d = Diagnosis::default();
    let truth = |x: u32, y: u32| {
        let g = gt.get_pixel(x, y)[0];
        (g > 0).then(|| g as f32 / scale)
    };
    let median = |v: &mut Vec<f32>| {
        v.sort_by(f32::total_cmp);
        v[v.len() / 2]
    };
    let tolerance = Diagnosis::tolerance(block);
    let visible = full
        .and_then(|(l, r)| r.map(|r| launch::eval::non_occluded(l, Some(r), scale / block as f32)));
    let full = full.map(|(l, _)| l);
    // A fused pixel is visible where the full-size pixel at its centre is.
    let visible_at = |x: u32, y: u32| {
        let (Some(full), Some(visible)) = (full, &visible) else {
            return false;
        };
        let (x, y) = (x * block + block / 2, y * block + block / 2);
        x < full.width() && y < full.height() && visible[(y * full.width() + x) as usize].is_some()
    };
    let mut matched = vec![false; left.regions.len()];
    for s in &fusion.steregions {
        let mut under = Vec::new();
        for &p in &s.left_parts {
            matched[p as usize] = true;
            for iv in left.intervals_of(p as usize) {
                under.extend((iv.start..=iv.end).filter_map(|x| truth(x, iv.line)));
            }
        }
        let disparities: Vec<f32> = s.points.iter().map(&mut disparity_of).collect();
        let mut own = disparities.clone();
        if under.is_empty() || own.is_empty() {
            continue;
        }
        let wrong = (median(&mut own) - median(&mut under)).abs() > tolerance;
        d.matches += 1;
        d.wrong_matches += wrong as u64;
        if wrong {
            d.gt_in_wrong += under.len() as u64;
        }
        for (p, &disparity) in s.points.iter().zip(&disparities) {
            let Some(g) = truth(p.column_left, p.line) else {
                continue;
            };
            d.points += 1;
            let full_truth = match full {
                None => Some(g * block as f32),
                Some(full) => {
                    let (x, y) = (
                        p.column_left * block + block / 2,
                        p.line * block + block / 2,
                    );
                    (x < full.width() && y < full.height())
                        .then(|| full.get_pixel(x, y)[0])
                        .filter(|&t| t > 0)
                        .map(|t| t as f32 * block as f32 / scale)
                }
            };
            if let Some(t) = full_truth {
                let within = ((disparity * block as f32 - t).abs() <= 1.0) as u64;
                d.points_full += 1;
                d.within_1px_full += within;
                if visible_at(p.column_left, p.line) {
                    d.points_visible += 1;
                    d.within_1px_visible += within;
                }
            }
            if wrong {
                d.in_wrong_matches += 1;
            } else if (disparity - g).abs() <= 1.0 {
                d.right_within_1px += 1;
            } else {
                d.right_mislocated += 1;
            }
        }
    }
    for (r, &m) in matched.iter().enumerate() {
        for iv in left.intervals_of(r) {
            let known = (iv.start..=iv.end).filter(|&x| truth(x, iv.line).is_some());
            let (n, seen) = known.fold((0, 0), |(n, seen), x| {
                (n + 1, seen + visible_at(x, iv.line) as u64)
            });
            d.gt_pixels += n;
            d.gt_matched += if m { n } else { 0 };
            d.gt_visible += seen;
            d.gt_visible_matched += if m { seen } else { 0 };
        }
    }
    d
}

/// 3-BUILD's per-pixel step (`build3d --refine on`, default parameters) of a model made on
/// `left` and `right` themselves (block 1), the band centred as `build3d` centres it.
pub fn per_pixel_step(
    model: &build3d::Model,
    camera: &build3d::Camera,
    left: &image::GrayImage,
    right: &image::GrayImage,
    max_disparity: u32,
) -> build3d::disparity::DisparityMap {
    per_pixel_step_of(
        model,
        camera,
        (&grey_image(left), &grey_image(right)),
        max_disparity,
    )
}

/// [`per_pixel_step`] of the images as the messages carry them (a `Fusion`'s).
pub fn per_pixel_step_of(
    model: &build3d::Model,
    camera: &build3d::Camera,
    images: (&protocol::GreyImage, &protocol::GreyImage),
    max_disparity: u32,
) -> build3d::disparity::DisparityMap {
    let centre = build3d::surfaces::band_centre(model, camera, 1, &Default::default());
    build3d::refine::refine(
        &centre,
        1,
        images,
        max_disparity,
        &build3d::refine::RefineParams::default(),
    )
}

/// The lines of a child's output as they come (a launcher's standard error, read by a thread
/// until it closes), and that thread.
pub fn lines_of(
    stream: impl std::io::Read + Send + 'static,
) -> (
    std::sync::Arc<std::sync::Mutex<Vec<String>>>,
    std::thread::JoinHandle<()>,
) {
    use std::io::BufRead;
    let lines = std::sync::Arc::new(std::sync::Mutex::new(Vec::new()));
    let sink = std::sync::Arc::clone(&lines);
    let reader = std::thread::spawn(move || {
        for line in std::io::BufReader::new(stream)
            .lines()
            .map_while(Result::ok)
        {
            sink.lock().unwrap_or_else(|e| e.into_inner()).push(line);
        }
    });
    (lines, reader)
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

/// The bounds (full-size pixels) of [`located_errors`]' classes: at most 1, 2, 4, 8, 16, and more.
pub const LOCATED_ERROR_BOUNDS: [f32; 5] = [1.0, 2.0, 4.0, 8.0, 16.0];

/// How far located points (`refined`, in pixels of the image fused at `block`) are from the
/// full-size truth `gt_full` (disparities times `gt_scale`, 0 unknown) at their pixel's centre,
/// counted by [`LOCATED_ERROR_BOUNDS`]: first those the sub-pixel step located, then those it
/// left at their fused disparity (a flat window, or no optimum within its reach).
pub fn located_errors(
    points: &[eyes::FusedPoint],
    refined: &[f32],
    gt_full: &image::GrayImage,
    block: u32,
    gt_scale: f32,
) -> [[u32; 6]; 2] {
    let mut counts = [[0u32; 6]; 2];
    for (p, &r) in points.iter().zip(refined) {
        let (x, y) = (
            p.column_left * block + block / 2,
            p.line * block + block / 2,
        );
        if x >= gt_full.width() || y >= gt_full.height() || gt_full.get_pixel(x, y)[0] == 0 {
            continue;
        }
        let truth = gt_full.get_pixel(x, y)[0] as f32 / gt_scale;
        let kept = r == p.column_left as f32 - p.column_right as f32;
        let error = (r * block as f32 - truth).abs();
        let class = LOCATED_ERROR_BOUNDS
            .iter()
            .take_while(|&&b| error > b)
            .count();
        counts[kept as usize][class] += 1;
    }
    counts
}

/// [`located_errors`] as two lines of a table.
pub fn print_located_errors(counts: &[[u32; 6]; 2]) {
    println!("error at full size (px):  <=1 <=2 <=4 <=8 <=16 >16");
    println!("located:                  {:?}", counts[0]);
    println!("left at the fused one:    {:?}", counts[1]);
}
