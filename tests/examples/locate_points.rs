//! Locates fused points again (issue 13, item 3) without fusing: the points `fuse_pair` kept
//! (`POINTS=file`), located on the full-size pair and scored against its truth as `fuse_pair`
//! scores them. For the choice of the sub-pixel location on a full-size fusion, which takes
//! minutes, when the location takes milliseconds.
//!
//! `cargo run --release -p tests --example locate_points -- LEFT RIGHT GT POINTS [SCALE] [MAX_DISPARITY]`
//! (the points of a fusion at block 1; Middlebury 2003: GT = disp2.png, SCALE = 4).

#[global_allocator]
static ALLOCATOR: eyes::heap::Allocator = eyes::heap::Allocator;

use eyes::{FusedPoint, View};
use protocol::Side;

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    if args.len() < 4 {
        eprintln!("usage: locate_points LEFT RIGHT GT POINTS [SCALE] [MAX_DISPARITY]");
        std::process::exit(2);
    }
    let open = |p: &str| {
        image::open(p)
            .unwrap_or_else(|e| panic!("{p}: {e}"))
            .into_luma8()
    };
    let (left, right, gt) = (open(&args[0]), open(&args[1]), open(&args[2]));
    let scale: f32 = args
        .get(4)
        .map_or(4.0, |s| s.parse().expect("SCALE: a number"));
    let max_disparity: u32 = args.get(5).map_or(left.width() / 4, |s| {
        s.parse().expect("MAX_DISPARITY: a number")
    });
    let text = std::fs::read_to_string(&args[3]).unwrap_or_else(|e| panic!("{}: {e}", args[3]));
    let points: Vec<FusedPoint> = text
        .lines()
        .map(|l| {
            let v: Vec<u32> = l
                .split_whitespace()
                .map(|x| x.parse().expect("a point's numbers"))
                .collect();
            FusedPoint {
                line: v[0],
                column_left: v[1],
                column_right: v[2],
                east: v[3] == 1,
            }
        })
        .collect();
    let ln = tests::network_of_image(&left, Side::Left, 1);
    let rn = tests::network_of_image(&right, Side::Right, 1);
    let (lv, rv) = (View::new(&ln), View::new(&rn));
    let refined = eyes::subpixel::refine(&points, &lv, &rv, max_disparity);
    let counts = tests::located_errors(&points, &refined, &gt, 1, scale);
    let with_truth: u32 = counts.iter().flatten().sum();
    println!(
        "{} points, {with_truth} with truth: within 1 px {:.2} %",
        points.len(),
        100.0 * (counts[0][0] + counts[1][0]) as f64 / with_truth.max(1) as f64
    );
    tests::print_located_errors(&counts);
}
