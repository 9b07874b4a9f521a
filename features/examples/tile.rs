//! Writes a K×K mirror-tiling of an image as 8-bit PGM: large textured test images with the
//! statistics of a real one, for the memory and scaling figures of `bench/README.md`.
//! `cargo run --release -p features --example tile -- IMAGE K OUT.pgm`
use image::{GrayImage, Luma};

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let [path, k, out] = args.as_slice() else {
        eprintln!("usage: tile IMAGE K OUT.pgm");
        std::process::exit(2);
    };
    let k: u32 = k.parse().expect("K: a positive integer");
    let source = image::open(path).expect("a readable image").into_luma8();
    let (w, h) = source.dimensions();
    let tiled = GrayImage::from_fn(w * k, h * k, |x, y| {
        // Mirrored on odd tiles, so that no seam makes an edge.
        let (tx, ty) = (x / w, y / h);
        let sx = if tx % 2 == 0 { x % w } else { w - 1 - x % w };
        let sy = if ty % 2 == 0 { y % h } else { h - 1 - y % h };
        Luma([source.get_pixel(sx, sy)[0]])
    });
    tiled.save(out).expect("a writable output");
}
