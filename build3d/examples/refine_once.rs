//! The per-pixel step (issue 14) on a committed block-4 fusion and its full-size pair, `N`
//! times on `THREADS` threads (one unless given), for instruction counts that do not drift
//! with the machine's speed: `valgrind --tool=callgrind target/release/examples/refine_once
//! cones 3` (the bench, `cargo bench -p build3d --bench build -- refine`, gives the wall time).
//! Prints a digest of the refined map, so that a change that must not change the map can be
//! checked, and the mean and least wall time of a refinement. `REACH=R` sets the reach of a
//! pixel's band (`RefineParams::reach`), `SLANT=S` the steepest slant of its boxes
//! (`RefineParams::slant`), `MEDIAN=R` the weighted median's radius
//! (`RefineParams::median_radius`).

use build3d::{build, disparity, BuildParams, Rig};

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let scene = args.first().map_or("cones", String::as_str);
    let times: usize = args.get(1).map_or(1, |n| n.parse().expect("N: a number"));
    let threads: usize = args
        .get(2)
        .map_or(1, |n| n.parse().expect("THREADS: a number"));
    let reach = std::env::var("REACH")
        .ok()
        .map(|r| r.parse().expect("REACH: a number of pixels"));
    let slant = std::env::var("SLANT").map_or(build3d::refine::DEFAULT_SLANT, |s| {
        s.parse().expect("SLANT: pixels of disparity a line")
    });
    let median_radius = std::env::var("MEDIAN")
        .ok()
        .map(|r| r.parse().expect("MEDIAN: a radius in pixels"));
    let data = format!("{}/../data", env!("CARGO_MANIFEST_DIR"));
    let path = format!("{data}/fusions/{scene}_block4.fusion");
    let bytes = std::fs::read(&path).unwrap_or_else(|e| panic!("{path}: {e}"));
    let fusion = protocol::decode::<protocol::Fusion>(&bytes)
        .expect("a valid fusion")
        .1;
    let camera = Rig::nominal(fusion.width).camera(fusion.width, fusion.height);
    let model = build(&fusion, &camera, &BuildParams::at_block(4));
    let mold = disparity::disparity_map(&model, &camera);
    let image = |file: &str| {
        let path = format!("{data}/middlebury2003/{scene}/{file}");
        let grey = image::open(&path).expect("an image").into_luma8();
        protocol::GreyImage {
            width: grey.width(),
            height: grey.height(),
            pixels: grey.into_raw(),
        }
    };
    let (left, right) = (image("im2.png"), image("im6.png"));
    let mut digest = 0u64;
    let (mut took, mut least) = (std::time::Duration::ZERO, std::time::Duration::MAX);
    let mut refiner = build3d::refine::Refiner::default();
    for _ in 0..times {
        let start = std::time::Instant::now();
        let map = refiner.refine(
            &mold,
            4,
            (&left, &right),
            4 * fusion.max_disparity,
            &build3d::refine::RefineParams {
                threads,
                reach,
                slant,
                median_radius,
                ..Default::default()
            },
        );
        took += start.elapsed();
        least = least.min(start.elapsed());
        // FNV-1a over the values' bits.
        digest = 0xcbf2_9ce4_8422_2325;
        for v in &map.values {
            for b in v.to_bits().to_le_bytes() {
                digest = (digest ^ b as u64).wrapping_mul(0x0100_0000_01b3);
            }
        }
    }
    let each = took.as_secs_f64() * 1e3 / times.max(1) as f64;
    let least = least.as_secs_f64() * 1e3;
    println!(
        "{scene}: refined map digest {digest:016x}, {each:.1} ms a refinement (least {least:.1})"
    );
}
