//! Measures region counts against CONTRAST, block averaging and consumption (issue 2, item 3):
//! the figures behind the defaults in ARCHITECTURE.md.
//!
//! `cargo run --release -p features --example region_counts -- IMAGE...`

use features::input::{load, InputOptions};
use protocol::{RegionType, Side};
use std::{fs::File, io::BufReader, time::Instant};

/// Immerkær's estimate of the image noise σ (Fast noise variance estimation, CVIU 1996): the
/// mean absolute response of a Laplacian-difference mask that cancels smooth structure.
fn noise_sigma(image: &image::GrayImage) -> f64 {
    let (w, h) = image.dimensions();
    let p = |x: u32, y: u32| image.get_pixel(x, y)[0] as i64;
    let mut sum = 0i64;
    for y in 1..h - 1 {
        for x in 1..w - 1 {
            let v = p(x - 1, y - 1) + p(x + 1, y - 1) + p(x - 1, y + 1) + p(x + 1, y + 1)
                - 2 * (p(x, y - 1) + p(x - 1, y) + p(x + 1, y) + p(x, y + 1))
                + 4 * p(x, y);
            sum += v.abs();
        }
    }
    (std::f64::consts::PI / 2.0).sqrt() * sum as f64 / (6.0 * (w - 2) as f64 * (h - 2) as f64)
}

fn main() {
    let paths: Vec<String> = std::env::args().skip(1).collect();
    for path in &paths {
        let file = BufReader::new(File::open(path).expect("open image"));
        let image = load(
            file,
            InputOptions {
                window: None,
                block: 1,
            },
        )
        .expect("decode image");
        let sigma = noise_sigma(&image);
        // A difference of two pixels carries √2 σ of noise; an arrow threshold at 3 × that
        // leaves about 0.3 % of flat-area pixel pairs with a noise arrow.
        println!(
            "{path}: noise σ = {sigma:.2}, 3·√2·σ = {:.1}",
            3.0 * 2f64.sqrt() * sigma
        );
    }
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
