//! A random-dot stereogram fused by the libraries and scored per pixel against its exact
//! disparity. `cargo run --release -p tests --example rds -- [SIZE] [DENSITY%] [SEED]`

use eyes::{fuse, FusionParams, IntensityComparison, View};
use protocol::Side;
use tests::rds::{disparity_of, Stereogram};

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let size: u32 = args.first().map_or(96, |s| s.parse().unwrap());
    let density: u64 = args.get(1).map_or(50, |s| s.parse().unwrap());
    let seed: u64 = args.get(2).map_or(7, |s| s.parse().unwrap());
    let sg = Stereogram::new(size, density, seed);
    let params = features::default_params();
    let ln = features::extract(&sg.left, Side::Left, 0, &params).network;
    let rn = features::extract(&sg.right, Side::Right, 0, &params).network;
    let t = std::time::Instant::now();
    let fusion = fuse(
        &View::new(&ln),
        &View::new(&rn),
        FusionParams {
            max_disparity: 10,
            seed: 1,
            intensity: IntensityComparison::LineByLine,
            stop_after: None,
        },
    )
    .unwrap();
    let ms = t.elapsed().as_secs_f64() * 1e3;
    let (dense, good) = sg.score(&disparity_of(&fusion, &ln));
    println!(
        "{size}×{size}, {density} % dots, seed {seed}: regions {} + {}, steregions {}, fuse {ms:.0} ms; non-occluded pixels with a disparity {:.1} %, within 1 px {:.1} %",
        ln.regions.len(), rn.regions.len(), fusion.steregions.len(), 100.0 * dense, 100.0 * good
    );
}
