//! End to end through the three libraries (issue 6): both eyes' extraction, the fusion, the
//! model and its disparity map, on random-dot stereograms of four sizes at a fixed disparity
//! range (10), and per stage on the 64² one — the thesis predicts time linear in image area.
//! The processes and IPC add little on top (see `report.json` of `launch run`).
//!
//! `cargo bench -p tests --bench pipeline`

/// EYES's allocator, so that the figures are the `eyes` process's (see `eyes/src/main.rs`).
#[global_allocator]
static ALLOCATOR: eyes::heap::Allocator = eyes::heap::Allocator;

use build3d::{build, disparity::disparity_map, BuildParams, Rig};
use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion, Throughput};
use eyes::{fuse, FusionParams, IntensityComparison, View};
use protocol::Side;
use tests::rds::Stereogram;

const FUSION: FusionParams = FusionParams {
    max_disparity: 10,
    seed: 1,
    intensity: IntensityComparison::LineByLine,
    smoothness: eyes::DEFAULT_SMOOTHNESS,
    photometric: eyes::DEFAULT_PHOTOMETRIC,
    carried_growth: eyes::DEFAULT_CARRIED_GROWTH,
    lazy_growth: eyes::DEFAULT_LAZY_GROWTH,
    hysteresis: eyes::DEFAULT_HYSTERESIS,
    most_occluded: eyes::DEFAULT_MOST_OCCLUDED,
    tolerated_disorder: eyes::DEFAULT_TOLERATED_DISORDER,
    resume_scan: false,
    stop_after: None,
};

fn end_to_end(sg: &Stereogram) -> usize {
    let params = features::default_params();
    let left = features::extract(&sg.left, Side::Left, 0, &params).network;
    let right = features::extract(&sg.right, Side::Right, 0, &params).network;
    let fusion = fuse(&View::new(&left), &View::new(&right), FUSION).unwrap();
    let message = fusion.to_message(0, sg.size, sg.size, 10);
    let camera = Rig::nominal(sg.size).camera(sg.size, sg.size);
    let model = build(&message, &camera, &BuildParams::default());
    disparity_map(&model, &camera).known()
}

fn pipeline(c: &mut Criterion) {
    eyes::heap::without_huge_pages();
    let mut group = c.benchmark_group("pipeline");
    group.sample_size(10);
    for size in [32u32, 48, 64, 96] {
        let sg = Stereogram::new(size, 50, 1);
        group.throughput(Throughput::Elements((size * size) as u64));
        group.bench_with_input(
            BenchmarkId::new("rds", format!("{size}x{size}")),
            &sg,
            |b, sg| b.iter(|| end_to_end(sg)),
        );
    }
    group.finish();
    // Per stage, 64².
    let sg = Stereogram::new(64, 50, 1);
    let params = features::default_params();
    let mut stages = c.benchmark_group("stage");
    stages.sample_size(10);
    stages.bench_function("l_eye", |b| {
        b.iter(|| features::extract(&sg.left, Side::Left, 0, &params))
    });
    let left = features::extract(&sg.left, Side::Left, 0, &params).network;
    let right = features::extract(&sg.right, Side::Right, 0, &params).network;
    let (lv, rv) = (View::new(&left), View::new(&right));
    stages.bench_function("eyes", |b| b.iter(|| fuse(&lv, &rv, FUSION).unwrap()));
    let message = fuse(&lv, &rv, FUSION).unwrap().to_message(0, 64, 64, 10);
    let camera = Rig::nominal(64).camera(64, 64);
    stages.bench_function("build3d", |b| {
        b.iter(|| {
            let model = build(&message, &camera, &BuildParams::default());
            disparity_map(&model, &camera)
        })
    });
    stages.finish();
}

criterion_group!(benches, pipeline);
criterion_main!(benches);
