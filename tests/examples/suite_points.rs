//! The fused points of the synthetic suite (issue 6's scenes, larger) fused at a block factor,
//! located on the block-averaged images and on the full-size ones (issue 13, item 3): the share
//! of points within 1 px of the full-size truth at the fused pixel's centre. Scenes other than
//! the Middlebury pairs, for the choice of the location.
//!
//! `cargo run --release -p tests --example suite_points -- [SIZE] [BLOCK]` (default 256, 4)

#[global_allocator]
static ALLOCATOR: eyes::heap::Allocator = eyes::heap::Allocator;

use tests::scenes::{random_bar, rocks, slanted_plane, wedding_cake};

fn main() {
    eyes::heap::without_huge_pages();
    let args: Vec<u32> = std::env::args()
        .skip(1)
        .map(|a| a.parse().expect("a number"))
        .collect();
    let (size, block) = (
        args.first().copied().unwrap_or(256),
        args.get(1).copied().unwrap_or(4),
    );
    let mut scenes = vec![
        wedding_cake(size, 1),
        slanted_plane(size, 2),
        rocks(size, 4),
    ];
    scenes.extend((3..8).map(|seed| random_bar(size, seed)));
    let (mut sum_old, mut sum_new) = (0.0, 0.0);
    for scene in &scenes {
        let (w, _) = scene.left.dimensions();
        // A network of the block-averaged image, with (`full`) or without its original.
        let network = |image: &image::GrayImage, side, full: bool| {
            let mut n = tests::network_of_image(image, side, block);
            if !full {
                n.original = None;
            }
            n
        };
        use protocol::Side::{Left, Right};
        let (ln, rn) = (
            network(&scene.left, Left, true),
            network(&scene.right, Right, true),
        );
        let (lb, rb) = (
            network(&scene.left, Left, false),
            network(&scene.right, Right, false),
        );
        let max_disparity = scene.max_disparity.div_ceil(block);
        let fusion = tests::fuse_networks_with(
            &ln,
            &rn,
            eyes::FusionParams {
                max_disparity,
                intensity: eyes::DEFAULT_INTENSITY,
                smoothness: eyes::DEFAULT_SMOOTHNESS,
                photometric: eyes::DEFAULT_PHOTOMETRIC,
                carried_growth: eyes::DEFAULT_CARRIED_GROWTH,
                lazy_growth: eyes::DEFAULT_LAZY_GROWTH,
                hysteresis: eyes::DEFAULT_HYSTERESIS,
                seed: 1,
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
        );
        let points: Vec<eyes::FusedPoint> = fusion
            .steregions
            .iter()
            .flat_map(|s| s.points.iter().copied())
            .collect();
        let share = |located: &[f32]| {
            let (mut n, mut good) = (0u64, 0u64);
            for (p, &d) in points.iter().zip(located) {
                let (x, y) = (
                    p.column_left * block + block / 2,
                    p.line * block + block / 2,
                );
                let Some(Some(t)) = scene.truth.get((y * w + x) as usize) else {
                    continue;
                };
                n += 1;
                good += ((d * block as f32 - t).abs() <= 1.0) as u64;
            }
            good as f64 / n.max(1) as f64
        };
        let old = eyes::subpixel::refine(
            &points,
            &eyes::View::new(&lb),
            &eyes::View::new(&rb),
            max_disparity,
        );
        let new = eyes::subpixel::refine(
            &points,
            &eyes::View::new(&ln),
            &eyes::View::new(&rn),
            max_disparity,
        );
        let (o, n) = (share(&old), share(&new));
        println!(
            "{}: {} points; within 1 px at full size: located on the averaged images {:.1} %, on the full-size images {:.1} %",
            scene.name,
            points.len(),
            100.0 * o,
            100.0 * n
        );
        sum_old += o;
        sum_new += n;
    }
    let k = scenes.len() as f64;
    println!(
        "mean: {:.1} % -> {:.1} %",
        100.0 * sum_old / k,
        100.0 * sum_new / k
    );
}
