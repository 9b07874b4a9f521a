//! Fusion time (issues 3 and 6) at four sizes and a fixed disparity range, to see how it grows
//! with image area (the thesis predicts linear growth when the maximum disparity is fixed): on
//! random-dot stereograms, and on windows of the real Cones pair (block 4, the top-left
//! quarter, half, three quarters and all of its area, maximum disparity 16 block-4 pixels, which
//! covers the scene's 0–59 full-size pixels). Networks are extracted once, outside the timing.
//!
//! `cargo bench -p tests --bench fusion`

/// EYES's allocator, so that the figures are the `eyes` process's (see `eyes/src/main.rs`).
#[global_allocator]
static ALLOCATOR: mimalloc::MiMalloc = mimalloc::MiMalloc;

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion, Throughput};
use eyes::{fuse, FusionParams, IntensityComparison, View};
use features::input::{prepare, InputOptions};
use protocol::Side;
use tests::rds::Stereogram;

fn fusion(c: &mut Criterion) {
    eyes::heap::without_huge_pages();
    let mut group = c.benchmark_group("fuse");
    group.sample_size(10);
    for size in [32u32, 48, 64, 96] {
        let sg = Stereogram::new(size, 50, 1);
        let params = features::default_params();
        let left = features::extract(&sg.left, Side::Left, 0, &params).network;
        let right = features::extract(&sg.right, Side::Right, 0, &params).network;
        let (lv, rv) = (View::new(&left), View::new(&right));
        let fusion_params = FusionParams {
            max_disparity: 10,
            seed: 1,
            intensity: IntensityComparison::LineByLine,
            smoothness: eyes::DEFAULT_SMOOTHNESS,
            photometric: eyes::DEFAULT_PHOTOMETRIC,
            stop_after: None,
        };
        let evaluations = fuse(&lv, &rv, fusion_params).unwrap().stats.evaluations;
        eprintln!(
            "rds {size}×{size}: {} + {} regions, {evaluations} match evaluations",
            left.regions.len(),
            right.regions.len()
        );
        group.throughput(Throughput::Elements((size * size) as u64));
        group.bench_with_input(
            BenchmarkId::new("rds", format!("{size}x{size}")),
            &(),
            |b, _| b.iter(|| fuse(&lv, &rv, fusion_params).unwrap()),
        );
    }
    group.finish();
}

fn fusion_real(c: &mut Criterion) {
    let mut group = c.benchmark_group("fuse_real");
    group.sample_size(10);
    let open = |name: &str| {
        image::open(tests::data(&format!("middlebury2003/cones/{name}")))
            .expect("the Cones pair")
            .into_luma8()
    };
    let (left, right) = (open("im2.png"), open("im6.png"));
    let (w, h) = left.dimensions();
    for quarters in [1u32, 2, 3, 4] {
        let f = (quarters as f64 / 4.0).sqrt();
        // Whole blocks of 4: the window's size in full-size pixels.
        let window = protocol::Window {
            x: 0,
            y: 0,
            width: ((w as f64 * f) as u32 / 4) * 4,
            height: ((h as f64 * f) as u32 / 4) * 4,
        };
        let options = InputOptions {
            window: Some(window),
            block: 4,
        };
        let params = features::default_params();
        let extract = |image: &image::GrayImage, side| {
            let image = prepare(image, options).unwrap();
            features::extract(&image, side, 0, &params).network
        };
        let (ln, rn) = (extract(&left, Side::Left), extract(&right, Side::Right));
        let (lv, rv) = (View::new(&ln), View::new(&rn));
        let fusion_params = FusionParams {
            max_disparity: 16,
            seed: 1,
            intensity: IntensityComparison::LineByLine,
            smoothness: eyes::DEFAULT_SMOOTHNESS,
            photometric: eyes::DEFAULT_PHOTOMETRIC,
            stop_after: None,
        };
        let stats = fuse(&lv, &rv, fusion_params).unwrap().stats;
        let (bw, bh) = (window.width / 4, window.height / 4);
        eprintln!(
            "cones {bw}×{bh}: {} + {} regions, {} match evaluations ({} from the memo)",
            ln.regions.len(),
            rn.regions.len(),
            stats.evaluations,
            stats.remembered
        );
        group.throughput(Throughput::Elements((bw * bh) as u64));
        group.bench_with_input(
            BenchmarkId::new("cones_block4", format!("{bw}x{bh}")),
            &(),
            |b, _| b.iter(|| fuse(&lv, &rv, fusion_params).unwrap()),
        );
    }
    group.finish();
}

criterion_group!(benches, fusion, fusion_real);
criterion_main!(benches);
