//! A random-dot stereogram fused by the libraries and scored per pixel against its exact
//! disparity. `cargo run --release -p tests --example rds -- [SIZE] [DENSITY%] [SEED]`

use tests::rds::{fuse_and_score, Stereogram};

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let size: u32 = args.first().map_or(96, |s| s.parse().unwrap());
    let density: u64 = args.get(1).map_or(50, |s| s.parse().unwrap());
    let seed: u64 = args.get(2).map_or(7, |s| s.parse().unwrap());
    let sg = Stereogram::new(size, density, seed);
    let t = std::time::Instant::now();
    let ((dense, good), left, steregions) = fuse_and_score(&sg);
    let ms = t.elapsed().as_secs_f64() * 1e3;
    println!(
        "{size}×{size}, {density} % dots, seed {seed}: left regions {left}, steregions {steregions}, extract and fuse {ms:.0} ms; non-occluded pixels with a disparity {:.1} %, within 1 px {:.1} %",
        100.0 * dense,
        100.0 * good
    );
}
