//! Extractions of one image, for instruction-count profiles (`valgrind --tool=callgrind`) and
//! the wall time per extraction.
//! `cargo run --release -p features --example extract_once -- IMAGE [REPEAT]`
use features::input::{load, InputOptions};

fn main() {
    let mut args = std::env::args().skip(1);
    let path = args.next().expect("an image path");
    let repeat: usize = args.next().map_or(1, |s| s.parse().expect("a count"));
    let file = std::fs::File::open(&path).expect("a readable image");
    let image = load(
        std::io::BufReader::new(file),
        InputOptions {
            window: None,
            block: 1,
        },
    )
    .expect("a decodable image");
    // As l_eye and the bench do: a frame's buffers are kept for the next.
    protocol::process::keep_freed_memory();
    let params = features::default_params();
    let mut regions = 0;
    let start = std::time::Instant::now();
    for _ in 0..repeat {
        regions = features::extract(&image, protocol::Side::Left, 0, &params)
            .network
            .regions
            .len();
    }
    let each = start.elapsed().as_secs_f64() * 1e3 / repeat.max(1) as f64;
    println!("{regions} regions, {each:.2} ms per extraction");
}
