//! Fuses a stereo pair with the libraries (no IPC) and scores it against ground truth:
//! the share of ground-truth pixels whose region was matched, and the share of fused boundary
//! points within 1 px of the ground truth (issue 3).
//!
//! `cargo run --release -p tests --example fuse_pair -- LEFT RIGHT GT [SCALE] [MAX_DISPARITY] [BLOCK] [area]`
//! (`area`: compare intensities area to area instead of line by line). `LEVELS=8,4` fuses coarse
//! to fine from those block factors down to BLOCK, `WINDOW=2` its window (issue 13).
//! (Middlebury 2003: GT = disp2.png, SCALE = 4). Last, issue 13's diagnosis table ([`tests::diagnose`]):
//! the fused points in wrong matches, in right matches within 1 px, and mislocated; within 1 px
//! at full size, of all points and of those not occluded (by the left-right check of the truth,
//! `disp6.png` beside GT's `disp2.png`); and how far the located points are from the full-size
//! truth. `POINTS=file` keeps the fused points for `locate_points`, `FUSION=file` the Fusion
//! message for `mold_of`. `GT_PRIOR=w` (a diagnosis) narrows BLOCK by the ground truth instead of
//! coarser levels.

/// EYES's allocator, so that the figures are the `eyes` process's (see `eyes/src/main.rs`).
#[global_allocator]
static ALLOCATOR: eyes::heap::Allocator = eyes::heap::Allocator;

use eyes::{FusionParams, IntensityComparison, View};
use features::input::{load, InputOptions};
use protocol::Side;
use std::time::Instant;

fn main() {
    eyes::heap::without_huge_pages();
    // `RUST_LOG=eyes=debug` shows each level's time and counts.
    protocol::process::init_logging();
    if let Ok(t) = std::env::var("THREADS") {
        eyes::pool::set_threads(t.parse().expect("THREADS: a number"));
    }
    let args: Vec<String> = std::env::args().skip(1).collect();
    let block: u32 = args.get(5).map_or(1, |s| s.parse().unwrap());
    // Each image decoded once, at its own size.
    let (full_left, full_right) = (open_full(&args[0]), open_full(&args[1]));
    let gt_full = image::open(&args[2]).unwrap().into_luma8();
    // The right image's truth, for the left-right check, where GT is Middlebury's disp2.png.
    let gt_right = Some(args[2].replace("disp2.png", "disp6.png"))
        .filter(|p| *p != args[2] && std::path::Path::new(p).is_file())
        .map(|p| image::open(p).unwrap().into_luma8());
    let gt = features::input::prepare(
        &gt_full,
        InputOptions {
            window: None,
            block,
        },
    )
    .unwrap();
    // Block averaging divides disparities by the block factor too.
    let scale: f32 = args.get(3).map_or(4.0, |s| s.parse().unwrap()) * block as f32;
    let max_disparity: u32 = args
        .get(4)
        .map_or(full_left.width() / block / 4, |s| s.parse().unwrap());
    let t = Instant::now();
    // Each network carries its image and, when block-averaged, the original (as `l_eye` sends
    // them), for the points' sub-pixel location at full size.
    let ln = tests::network_of_image(&full_left, Side::Left, block);
    let rn = tests::network_of_image(&full_right, Side::Right, block);
    // LEVELS=8,4: coarse-to-fine from these block factors down to BLOCK (issue 13).
    let coarse: Vec<u32> = std::env::var("LEVELS").map_or(Vec::new(), |v| {
        v.split(',').map(|s| s.parse().unwrap()).collect()
    });
    let pyramid: Vec<_> = coarse
        .iter()
        .map(|&k| {
            (
                tests::network_of_image(&full_left, Side::Left, k),
                tests::network_of_image(&full_right, Side::Right, k),
            )
        })
        .collect();
    let extract_ms = t.elapsed().as_secs_f64() * 1e3;
    let (lv, rv) = (View::new(&ln), View::new(&rn));
    let views: Vec<(View, View)> = pyramid
        .iter()
        .map(|(l, r)| (View::new(l), View::new(r)))
        .collect();
    let mut levels: Vec<(&View, &View)> = views.iter().map(|(l, r)| (l, r)).collect();
    levels.push((&lv, &rv));
    let window: u32 = std::env::var("WINDOW")
        .map_or(eyes::coarse_to_fine::DEFAULT_WINDOW, |v| v.parse().unwrap());
    // GT_PRIOR=w, a diagnosis only: BLOCK fused alone, narrowed by the ground truth of both
    // images (widened by w pixels) instead of a coarser fusion, for what a perfect prior would
    // save (the truth's 0 is unknown: the full range).
    let gt_prior = std::env::var("GT_PRIOR").ok().map(|v| {
        let (w, h) = (lv.width(), lv.height());
        let of = |truth: &image::GrayImage| -> Vec<Option<(u32, u32)>> {
            let at_block = features::input::prepare(
                truth,
                InputOptions {
                    window: None,
                    block,
                },
            )
            .unwrap();
            (0..h)
                .flat_map(|y| (0..w).map(move |x| (x, y)))
                .map(|(x, y)| {
                    let d = at_block.get_pixel(x, y)[0] as f32 / scale;
                    (d > 0.0).then(|| (d.floor() as u32, d.ceil() as u32))
                })
                .collect()
        };
        let right_truth = gt_right
            .as_ref()
            .expect("GT_PRIOR: the right image's truth");
        eyes::prior::Prior {
            width: w,
            height: h,
            known: [of(&gt_full), of(right_truth)],
            window: v.parse().expect("GT_PRIOR: a window in pixels"),
        }
    });
    if gt_prior.is_some() {
        levels = vec![(&lv, &rv)];
    }
    let t = Instant::now();
    let fusion = eyes::coarse_to_fine::fuse_levels(
        &levels,
        FusionParams {
            max_disparity,
            seed: 1,
            intensity: match args.get(6).map(String::as_str) {
                Some("area") => IntensityComparison::AreaToArea,
                Some("line") => IntensityComparison::LineByLine,
                Some("correlation") => IntensityComparison::Correlation,
                _ => eyes::DEFAULT_INTENSITY,
            },
            // SMOOTHNESS=1 or 0 overrides the default of the intermatch smoothness test.
            smoothness: std::env::var("SMOOTHNESS").map_or(eyes::DEFAULT_SMOOTHNESS, |v| v == "1"),
            // PHOTOMETRIC=1 or 0 overrides the default of the photometric evidence.
            photometric: std::env::var("PHOTOMETRIC")
                .map_or(eyes::DEFAULT_PHOTOMETRIC, |v| v == "1"),
            // CARRIED=1 or 0 overrides the default of carried growth.
            carried_growth: std::env::var("CARRIED")
                .map_or(eyes::DEFAULT_CARRIED_GROWTH, |v| v == "1"),
            // LAZY=1 or 0 overrides the default of lazy growth.
            lazy_growth: std::env::var("LAZY").map_or(eyes::DEFAULT_LAZY_GROWTH, |v| v == "1"),
            // HYSTERESIS=h overrides the default hysteresis of breaking (0: the thesis's).
            hysteresis: tests::env_number("HYSTERESIS", eyes::DEFAULT_HYSTERESIS),
            // MOST_OCCLUDED=s overrides the largest share of a match that may be exclusively virtual.
            most_occluded: tests::env_number("MOST_OCCLUDED", eyes::DEFAULT_MOST_OCCLUDED),
            // TOLERATED_DISORDER=s overrides the share of a change's points that may cross matches.
            tolerated_disorder: tests::env_number(
                "TOLERATED_DISORDER",
                eyes::DEFAULT_TOLERATED_DISORDER,
            ),
            // RESUME_SCAN=1: the scan goes on after a change (as `eyes` does for a stream).
            resume_scan: std::env::var("RESUME_SCAN").is_ok_and(|v| v == "1"),
            stop_after: None,
        },
        window,
        gt_prior.as_ref(),
    )
    .unwrap();
    let fuse_ms = t.elapsed().as_secs_f64() * 1e3;
    let score = tests::fusion_score(&ln, &fusion, &gt, scale);
    let points: usize = fusion.steregions.iter().map(|s| s.points.len()).sum();
    let mut sizes: Vec<usize> = fusion
        .steregions
        .iter()
        .map(|s| s.left_parts.len() + s.right_parts.len())
        .collect();
    sizes.sort_unstable();
    println!(
        "parts per steregion: median {}, max {}",
        sizes.get(sizes.len() / 2).unwrap_or(&0),
        sizes.last().unwrap_or(&0)
    );
    println!(
        "regions {} + {}, steregions {}, extract {extract_ms:.1} ms, fuse {fuse_ms:.0} ms, {:?}",
        ln.regions.len(),
        rn.regions.len(),
        fusion.steregions.len(),
        fusion.stats
    );
    println!(
        "ground-truth pixels whose region was matched: {:.1} %; fused boundary points within 1 px: {:.1} % of {} with ground truth ({points} points)",
        100.0 * score.matched,
        100.0 * score.within_1px,
        score.points_with_truth
    );
    // Issue 13's diagnosis: wrong matches against right matches with mislocated points.
    let diagnose = |refined: Option<&[f32]>| {
        let truth = (&gt, Some((&gt_full, gt_right.as_ref())));
        tests::diagnose(&ln, &fusion, truth, scale, block, refined)
    };
    let d = diagnose(None);
    println!("{}", tests::Diagnosis::HEADER);
    println!("{}", d.row(&args[0]));
    let points: Vec<eyes::FusedPoint> = fusion
        .steregions
        .iter()
        .flat_map(|s| s.points.iter().copied())
        .collect();
    // POINTS=file keeps the fused points, one a line (`locate_points` locates them again).
    if let Ok(path) = std::env::var("POINTS") {
        let text: String = points
            .iter()
            .map(|p| {
                format!(
                    "{} {} {} {}\n",
                    p.line, p.column_left, p.column_right, p.east as u8
                )
            })
            .collect();
        std::fs::write(&path, text).expect("POINTS: a writable file");
    }
    let t = Instant::now();
    let refined = eyes::subpixel::refine(&points, &lv, &rv, max_disparity);
    println!(
        "{} points located in {:.1} ms",
        points.len(),
        t.elapsed().as_secs_f64() * 1e3
    );
    let d = diagnose(Some(&refined));
    println!("{}", d.row("sub-pixel"));
    // FUSION=file keeps the Fusion message as the `eyes` process sends it (located points, the
    // full-size images), for `mold_of`.
    if let Ok(path) = std::env::var("FUSION") {
        let (w, h) = (ln.width, ln.height);
        let mut message = fusion.to_message(0, w, h, max_disparity);
        message.subpixel = refined.clone();
        message.images = Some((
            tests::grey_image(&full_left),
            tests::grey_image(&full_right),
        ));
        message.block = block;
        std::fs::write(
            &path,
            protocol::encode_to_vec(&message, 0).expect("an encodable fusion"),
        )
        .expect("FUSION: a writable file");
    }
    let gt_scale = args.get(3).map_or(4.0, |s| s.parse().unwrap());
    tests::print_located_errors(&tests::located_errors(
        &points, &refined, &gt_full, block, gt_scale,
    ));
}

fn open_full(p: &str) -> image::GrayImage {
    load(
        std::io::BufReader::new(std::fs::File::open(p).unwrap()),
        InputOptions {
            window: None,
            block: 1,
        },
    )
    .unwrap()
}
