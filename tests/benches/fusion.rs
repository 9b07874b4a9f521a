//! Fusion time (issue 3) on random-dot stereograms of four sizes at a fixed disparity range,
//! to see how it grows with image area (the thesis predicts linear growth when the maximum
//! disparity is fixed). Networks are extracted once, outside the timing.
//!
//! `cargo bench -p tests --bench fusion`

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion, Throughput};
use eyes::{fuse, FusionParams, IntensityComparison, View};
use protocol::Side;
use tests::rds::Stereogram;

fn fusion(c: &mut Criterion) {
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

criterion_group!(benches, fusion);
criterion_main!(benches);
