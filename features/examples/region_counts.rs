//! Measures region counts against CONTRAST, block averaging and consumption (issue 2, item 3):
//! the figures behind the defaults in ARCHITECTURE.md.
//!
//! `cargo run --release -p features --example region_counts -- IMAGE...`

use features::input::{load, InputOptions};
use protocol::{RegionType, Side};
use std::{fs::File, io::BufReader, time::Instant};

fn main() {
    let paths: Vec<String> = std::env::args().skip(1).collect();
    println!("| image | block | CONTRAST | consume | regions | uniform | shaded | change | point | point % | ms |");
    println!("|---|---|---|---|---|---|---|---|---|---|---|");
    for path in &paths {
        for block in [1u32, 2] {
            let file = BufReader::new(File::open(path).expect("open image"));
            let image = load(
                file,
                InputOptions {
                    window: None,
                    block,
                },
            )
            .expect("decode image");
            for contrast in [6u8, 8, 12] {
                for consume in [0u8, contrast * 3 / 2, contrast * 2, contrast * 3] {
                    let params = protocol::ExtractionParams {
                        contrast,
                        block,
                        consume_gradient: consume,
                        ..features::default_params()
                    };
                    let start = Instant::now();
                    let net = features::extract(&image, Side::Left, 0, &params).network;
                    let ms = start.elapsed().as_secs_f64() * 1e3;
                    let count =
                        |t: RegionType| net.regions.iter().filter(|r| r.region_type == t).count();
                    let points = count(RegionType::Point);
                    let name = std::path::Path::new(path)
                        .iter()
                        .rev()
                        .take(2)
                        .collect::<Vec<_>>();
                    println!(
                        "| {:?} | {block} | {contrast} | {consume} | {} | {} | {} | {} | {points} | {:.0} | {ms:.1} |",
                        name.iter().rev().collect::<std::path::PathBuf>(),
                        net.regions.len(),
                        count(RegionType::Uniform),
                        count(RegionType::Shaded),
                        count(RegionType::Change),
                        100.0 * points as f64 / net.regions.len() as f64,
                    );
                }
            }
        }
    }
}
