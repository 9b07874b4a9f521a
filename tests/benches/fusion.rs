//! Fusion time (issues 3 and 6) at four sizes and a fixed disparity range, to see how it grows
//! with image area (the thesis predicts linear growth when the maximum disparity is fixed): on
//! random-dot stereograms, and on windows of the real Cones pair (block 4, the top-left
//! quarter, half, three quarters and all of its area, maximum disparity 16 block-4 pixels, which
//! covers the scene's 0–59 full-size pixels). Networks are extracted once, outside the timing.
//!
//! And (issue 13) the real pairs at block 4 fused on one level, coarse to fine, and as the
//! thesis did. These on one thread (`eyes::pool::with_threads(1, …)`): figures of one core.
//!
//! And (issue 15) the real pairs fused coarse to fine on one thread and on two: Cones and Teddy
//! at block 4 (levels 8, 4) and Teddy at block 2 (levels 8, 4, 2).
//!
//! And (issue 13) windows of full-size Teddy at four sizes, fused coarse to fine down to full
//! size on one thread, for the exponent of the full-size fusion's growth with area.
//!
//! And (issue 13) the sub-pixel location of a fusion's points on the full-size images: the
//! committed block-4 fusions of Cones and Teddy (`data/fusions/`), about 5 500 points each.
//!
//! `cargo bench -p tests --bench fusion`

/// EYES's allocator, so that the figures are the `eyes` process's (see `eyes/src/main.rs`).
#[global_allocator]
static ALLOCATOR: eyes::heap::Allocator = eyes::heap::Allocator;

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion, Throughput};
use eyes::{fuse, FusionParams, IntensityComparison, View};
use features::input::{prepare, InputOptions};
use protocol::Side;
use tests::rds::Stereogram;

fn fusion(c: &mut Criterion) {
    eyes::heap::without_huge_pages();
    eyes::pool::set_threads(1);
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
            carried_growth: eyes::DEFAULT_CARRIED_GROWTH,
            lazy_growth: eyes::DEFAULT_LAZY_GROWTH,
            hysteresis: eyes::DEFAULT_HYSTERESIS,
            most_occluded: eyes::DEFAULT_MOST_OCCLUDED,
            tolerated_disorder: eyes::DEFAULT_TOLERATED_DISORDER,
            resume_scan: false,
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
    eyes::pool::set_threads(1);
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
            carried_growth: eyes::DEFAULT_CARRIED_GROWTH,
            lazy_growth: eyes::DEFAULT_LAZY_GROWTH,
            hysteresis: eyes::DEFAULT_HYSTERESIS,
            most_occluded: eyes::DEFAULT_MOST_OCCLUDED,
            tolerated_disorder: eyes::DEFAULT_TOLERATED_DISORDER,
            resume_scan: false,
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

/// Issue 13: the default fusion of the real pairs at block 4 (with the intensity images the
/// eyes send, so that the photometric evidence is on), one level against coarse to fine from
/// block 8, and the thesis's process (no photometric evidence, one level).
fn fusion_levels(c: &mut Criterion) {
    eyes::pool::set_threads(1);
    let mut group = c.benchmark_group("fuse_levels");
    group.sample_size(10);
    for scene in ["cones", "teddy"] {
        let network = |name: &str, side, block| tests::network_at(scene, name, side, block);
        let (l4, r4) = (
            network("im2.png", Side::Left, 4),
            network("im6.png", Side::Right, 4),
        );
        let (l8, r8) = (
            network("im2.png", Side::Left, 8),
            network("im6.png", Side::Right, 8),
        );
        let (lv, rv, cl, cr) = (
            View::new(&l4),
            View::new(&r4),
            View::new(&l8),
            View::new(&r8),
        );
        let params = FusionParams {
            max_disparity: l4.width / 4,
            seed: 1,
            intensity: eyes::DEFAULT_INTENSITY,
            smoothness: eyes::DEFAULT_SMOOTHNESS,
            photometric: true,
            carried_growth: eyes::DEFAULT_CARRIED_GROWTH,
            lazy_growth: eyes::DEFAULT_LAZY_GROWTH,
            hysteresis: eyes::DEFAULT_HYSTERESIS,
            most_occluded: eyes::DEFAULT_MOST_OCCLUDED,
            tolerated_disorder: eyes::DEFAULT_TOLERATED_DISORDER,
            resume_scan: false,
            stop_after: None,
        };
        let thesis = FusionParams {
            photometric: false,
            carried_growth: false,
            lazy_growth: eyes::DEFAULT_LAZY_GROWTH,
            hysteresis: 0.0,
            ..params
        };
        group.bench_function(BenchmarkId::new(scene, "one level"), |b| {
            b.iter(|| fuse(&lv, &rv, params).unwrap())
        });
        group.bench_function(BenchmarkId::new(scene, "coarse to fine 8-4"), |b| {
            b.iter(|| {
                eyes::coarse_to_fine::fuse_levels(
                    &[(&cl, &cr), (&lv, &rv)],
                    params,
                    eyes::coarse_to_fine::DEFAULT_WINDOW,
                    None,
                )
                .unwrap()
            })
        });
        group.bench_function(BenchmarkId::new(scene, "thesis"), |b| {
            b.iter(|| fuse(&lv, &rv, thesis).unwrap())
        });
    }
    group.finish();
}

/// Issue 15: the same fusion on one thread and on two (the same fusion whatever the number).
fn fusion_threads(c: &mut Criterion) {
    let mut group = c.benchmark_group("fuse_threads");
    group.sample_size(10);
    for (scene, blocks) in [
        ("cones", &[8, 4][..]),
        ("teddy", &[8, 4]),
        ("teddy", &[8, 4, 2]),
    ] {
        let finest = *blocks.last().expect("a level");
        let networks: Vec<_> = blocks
            .iter()
            .map(|&k| {
                (
                    tests::network_at(scene, "im2.png", Side::Left, k),
                    tests::network_at(scene, "im6.png", Side::Right, k),
                )
            })
            .collect();
        let views: Vec<(View, View)> = networks
            .iter()
            .map(|(l, r)| (View::new(l), View::new(r)))
            .collect();
        let levels: Vec<(&View, &View)> = views.iter().map(|(l, r)| (l, r)).collect();
        let params = FusionParams {
            max_disparity: networks.last().expect("a level").0.width / 4,
            seed: 1,
            intensity: eyes::DEFAULT_INTENSITY,
            smoothness: eyes::DEFAULT_SMOOTHNESS,
            photometric: true,
            carried_growth: eyes::DEFAULT_CARRIED_GROWTH,
            lazy_growth: eyes::DEFAULT_LAZY_GROWTH,
            hysteresis: eyes::DEFAULT_HYSTERESIS,
            most_occluded: eyes::DEFAULT_MOST_OCCLUDED,
            tolerated_disorder: eyes::DEFAULT_TOLERATED_DISORDER,
            resume_scan: false,
            stop_after: None,
        };
        let window = eyes::coarse_to_fine::DEFAULT_WINDOW;
        for threads in [1, 2] {
            group.bench_function(
                BenchmarkId::new(
                    format!("{scene} block {finest}"),
                    format!("{threads} threads"),
                ),
                |b| {
                    b.iter(|| {
                        eyes::pool::with_threads(threads, || {
                            eyes::coarse_to_fine::fuse_levels(&levels, params, window, None)
                                .unwrap()
                        })
                    })
                },
            );
        }
    }
    group.finish();
}

/// Issue 13: the fusion's growth with image area at full size (no block averaging): centred
/// windows of full-size Teddy, each twice the area of the last, fused coarse to fine (levels 8,
/// 4, 2, 1) on one thread with the maximum disparity fixed at 64 full-size pixels (the
/// scene's reach), so that the fitted exponent of time against area is the full size's.
fn fusion_full_size(c: &mut Criterion) {
    eyes::pool::set_threads(1);
    let mut group = c.benchmark_group("fuse_full_size");
    group.sample_size(10);
    let open = |name: &str| {
        image::open(tests::data(&format!("middlebury2003/teddy/{name}")))
            .expect("the Teddy pair")
            .into_luma8()
    };
    let (left, right) = (open("im2.png"), open("im6.png"));
    for (w, h) in [(80, 67), (112, 94), (160, 133), (225, 188)] {
        let window = |image: &image::GrayImage| {
            let (x, y) = ((image.width() - w) / 2, (image.height() - h) / 2);
            image::imageops::crop_imm(image, x, y, w, h).to_image()
        };
        let pyramid = |image: &image::GrayImage, side| -> Vec<protocol::RegionNetwork> {
            [8, 4, 2, 1]
                .iter()
                .map(|&k| tests::network_of_image(&window(image), side, k))
                .collect()
        };
        let (ln, rn) = (pyramid(&left, Side::Left), pyramid(&right, Side::Right));
        let lv: Vec<View> = ln.iter().map(View::new).collect();
        let rv: Vec<View> = rn.iter().map(View::new).collect();
        let levels: Vec<(&View, &View)> = lv.iter().zip(&rv).collect();
        let params = FusionParams::defaults(64);
        let window = eyes::coarse_to_fine::DEFAULT_WINDOW;
        let fuse_all = || eyes::coarse_to_fine::fuse_levels(&levels, params, window, None).unwrap();
        let stats = fuse_all().stats;
        eprintln!(
            "teddy {w}×{h} at full size: {} + {} regions, {} match evaluations, {} made",
            ln[3].regions.len(),
            rn[3].regions.len(),
            stats.evaluations,
            stats.made
        );
        group.throughput(Throughput::Elements(u64::from(w * h)));
        group.bench_function(BenchmarkId::new("teddy", format!("{w}x{h}")), |b| {
            b.iter(fuse_all)
        });
    }
    group.finish();
}

fn subpixel(c: &mut Criterion) {
    let mut group = c.benchmark_group("subpixel");
    group.sample_size(20);
    for scene in ["cones", "teddy"] {
        let bytes = std::fs::read(tests::data(&format!("fusions/{scene}_block4.fusion"))).unwrap();
        let fusion = protocol::decode::<protocol::Fusion>(&bytes).unwrap().1;
        let image = |name: &str| {
            image::open(tests::data(&format!("middlebury2003/{scene}/{name}")))
                .unwrap()
                .into_luma8()
        };
        let (left, right) = (image("im2.png"), image("im6.png"));
        fn view(i: &image::GrayImage) -> eyes::subpixel::Image<'_> {
            eyes::subpixel::Image {
                width: i.width(),
                height: i.height(),
                pixels: i.as_raw(),
            }
        }
        let dead_band = features::DEFAULT_CONTRAST / 2;
        group.throughput(Throughput::Elements(fusion.points.len() as u64));
        group.bench_function(scene, |b| {
            b.iter(|| {
                eyes::subpixel::refine_on(
                    &fusion.points,
                    (view(&left), view(&right)),
                    4,
                    fusion.max_disparity,
                    dead_band,
                )
            })
        });
    }
    group.finish();
}

criterion_group!(
    benches,
    fusion,
    fusion_real,
    fusion_levels,
    fusion_threads,
    fusion_full_size,
    subpixel
);
criterion_main!(benches);
