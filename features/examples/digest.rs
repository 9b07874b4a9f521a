//! Prints a digest of the encoded network of each image (block 1 and block 4) and of seeded
//! random images, to check that a change of the extraction code changes no network. (The
//! standard library's hasher: compare digests made with one toolchain.)
//! `cargo run --release -p features --example digest -- IMAGE...`
use features::input::{load, InputOptions};
use image::GrayImage;
use protocol::Side;
use std::hash::Hasher;

fn digest(image: &GrayImage) -> (u64, usize) {
    let params = features::default_params();
    let network = features::extract(image, Side::Left, 0, &params).network;
    let bytes = protocol::encode_to_vec(&network, 0).unwrap();
    let mut h = std::collections::hash_map::DefaultHasher::new();
    h.write(&bytes);
    (h.finish(), network.regions.len())
}

fn main() {
    for path in std::env::args().skip(1) {
        for block in [1, 4] {
            let image = load(
                std::io::BufReader::new(std::fs::File::open(&path).unwrap()),
                InputOptions {
                    window: None,
                    block,
                },
            )
            .unwrap();
            let (d, n) = digest(&image);
            println!("{path} block {block}: {n} regions, digest {d:016x}");
        }
    }
    let mut state = 7u64;
    let mut all = std::collections::hash_map::DefaultHasher::new();
    for k in 0..300u32 {
        let (w, h) = (5 + k % 37, 3 + (k * 7) % 41);
        let levels = [2u32, 4, 16, 256][k as usize % 4];
        let image = GrayImage::from_fn(w, h, |_, _| {
            state = state
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            image::Luma([(((state >> 33) as u32 % levels) * (255 / (levels - 1).max(1))) as u8])
        });
        all.write_u64(digest(&image).0);
    }
    println!("random images: digest {:016x}", all.finish());
}
