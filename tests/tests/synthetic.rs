//! Issue 6: the synthetic suite with exact ground truth, through the three libraries (no IPC),
//! with accuracy floors the current code meets: a regression fails the build. The floors are
//! the shares of non-occluded pixels of `disparity.pfm` within 1 px of the truth, measured when
//! they were set and lowered by a margin (the figures are in the issue notes).

use build3d::{build, disparity::disparity_map, BuildParams, Rig};
use tests::scenes::{random_bar, rocks, slanted_plane, wedding_cake, Scene};

/// The mold's score and the per-pixel step's (3-BUILD's `--refine on`, on the scene's images).
fn run(scene: &Scene) -> ((f64, f64), (f64, f64)) {
    let (model, camera) = model(scene, eyes::DEFAULT_SMOOTHNESS, eyes::DEFAULT_PHOTOMETRIC);
    let mold = disparity_map(&model, &camera);
    let refined = tests::per_pixel_step(
        &model,
        &camera,
        &scene.left,
        &scene.right,
        scene.max_disparity,
    );
    (scene.score(&mold.values), scene.score(&refined.values))
}

fn run_with(scene: &Scene, smoothness: bool, photometric: bool) -> (f64, f64) {
    let (model, camera) = model(scene, smoothness, photometric);
    scene.score(&disparity_map(&model, &camera).values)
}

fn model(scene: &Scene, smoothness: bool, photometric: bool) -> (build3d::Model, build3d::Camera) {
    let fusion = fused(scene, smoothness, photometric, Growth::default());
    model_of(scene, &fusion)
}

/// Growth's economies beyond the thesis (carried, lazy).
#[derive(Clone, Copy)]
struct Growth {
    carried: bool,
    lazy: bool,
}

impl Default for Growth {
    fn default() -> Self {
        Growth {
            carried: eyes::DEFAULT_CARRIED_GROWTH,
            lazy: eyes::DEFAULT_LAZY_GROWTH,
        }
    }
}

fn fused(scene: &Scene, smoothness: bool, photometric: bool, growth: Growth) -> eyes::Fusion {
    let (ln, rn) = tests::networks(&scene.left, &scene.right);
    tests::fuse_networks_with(
        &ln,
        &rn,
        eyes::FusionParams {
            max_disparity: scene.max_disparity,
            seed: 1,
            intensity: eyes::DEFAULT_INTENSITY,
            smoothness,
            photometric,
            carried_growth: growth.carried,
            lazy_growth: growth.lazy,
            hysteresis: eyes::DEFAULT_HYSTERESIS,
            most_occluded: eyes::DEFAULT_MOST_OCCLUDED,
            tolerated_disorder: eyes::DEFAULT_TOLERATED_DISORDER,
            resume_scan: false,
            stop_after: None,
        },
    )
}

fn model_of(scene: &Scene, fusion: &eyes::Fusion) -> (build3d::Model, build3d::Camera) {
    let (w, h) = scene.left.dimensions();
    let message = fusion.to_message(0, w, h, scene.max_disparity);
    let camera = Rig::nominal(w).camera(w, h);
    let model = build(&message, &camera, &BuildParams::default());
    (model, camera)
}

#[test]
fn synthetic_scenes_meet_their_floors() {
    let mut failures = Vec::new();
    // (scene, floor of the mold, floor of the per-pixel step), measured at 89.4 / 90.5,
    // 97.2 / 100, 83.9 / 87.1 and 80.5 / 91.9 % (issues 13 and 14; the rocks after the
    // robust planes of session 8).
    for (scene, floor, refined_floor) in [
        (wedding_cake(64, 1), 0.86, 0.88),
        (slanted_plane(64, 2), 0.95, 0.98),
        (random_bar(64, 3), 0.80, 0.84),
        (rocks(64, 4), 0.77, 0.89),
    ] {
        if let Some(dir) = std::env::var_os("STEREOPSIS_SCENES") {
            // To look at them: STEREOPSIS_SCENES=DIR cargo test -p tests --test synthetic
            let stem = std::path::Path::new(&dir).join(scene.name.replace(' ', "_"));
            scene.left.save(stem.with_extension("left.png")).unwrap();
            scene.right.save(stem.with_extension("right.png")).unwrap();
        }
        let ((dense, good), (_, refined)) = run(&scene);
        eprintln!(
            "{}: {:.1} % with a disparity, {:.1} % within 1 px (floor {:.0} %); after the per-pixel step {:.1} % (floor {:.0} %)",
            scene.name,
            100.0 * dense,
            100.0 * good,
            100.0 * floor,
            100.0 * refined,
            100.0 * refined_floor
        );
        if good < floor || refined < refined_floor {
            failures.push(scene.name);
        }
    }
    assert!(failures.is_empty(), "below their floors: {failures:?}");
}

/// Fuses two synthetic scenes with `economy` and with the thesis's growth, and checks that the
/// economy evaluates fewer growth expansions and that its mold sees as well (within 2 points).
fn evaluates_fewer_expansions_and_sees_as_well(name: &str, economy: Growth) {
    let thesis = Growth {
        carried: false,
        lazy: false,
    };
    for scene in [wedding_cake(64, 1), rocks(64, 4)] {
        let score = |fusion: &eyes::Fusion| {
            let (model, camera) = model_of(&scene, fusion);
            scene.score(&disparity_map(&model, &camera).values).1
        };
        let [with, without] = [economy, thesis].map(|growth| {
            fused(
                &scene,
                eyes::DEFAULT_SMOOTHNESS,
                eyes::DEFAULT_PHOTOMETRIC,
                growth,
            )
        });
        let (a, b) = (
            with.stats.growth_evaluations,
            without.stats.growth_evaluations,
        );
        let (sa, sb) = (score(&with), score(&without));
        eprintln!(
            "{}: growth evaluations {a} {name}, {b} not; within 1 px {:.1} % vs {:.1} %",
            scene.name,
            100.0 * sa,
            100.0 * sb
        );
        assert!(a < b, "{}: {a} vs {b} growth evaluations", scene.name);
        assert!(sa >= sb - 0.02, "{}: {sa} vs {sb} within 1 px", scene.name);
    }
}

/// Issue 13: carried growth (a grown match does not try again the expansions its predecessor
/// could not lower its local doubt with, unless the added region touched their lines) makes
/// growth evaluate fewer expansions, and the mold sees as well as with the thesis's growth
/// (measured on the synthetic suite: the same mean within 1 px, 85.2 %).
#[test]
fn carried_growth_tries_fewer_expansions_and_sees_as_well() {
    let carried = Growth {
        carried: true,
        lazy: false,
    };
    evaluates_fewer_expansions_and_sees_as_well("carried", carried);
}

/// Issue 13: lazy growth (a grown match's expansions that the added region left untouched are
/// estimated from the step before, and evaluated only when estimated better than the best
/// evaluated) makes growth evaluate fewer expansions, and the mold sees as well as with the
/// thesis's growth (measured on the synthetic suite: the same mean within 1 px, 85.2 %).
#[test]
fn lazy_growth_evaluates_fewer_expansions_and_sees_as_well() {
    let lazy = Growth {
        carried: false,
        lazy: true,
    };
    evaluates_fewer_expansions_and_sees_as_well("lazy", lazy);
}

/// Issue 3, item 3: "a random bar stereogram can be correctly fused only by using the
/// smoothness test" (III D). Measured on five of them (seeds 3–7): with the test, 56.1 % of the
/// pixels within 1 px on average, without it 53.3 %, better on three of five: it helps, but does
/// not by itself fuse them (see ARCHITECTURE.md, "EYES"). The test guards the average, on the
/// thesis's own evidence: with issue 13's photometric evidence the pixels decide the bars, and
/// with or without the test they are fused alike (76.0 against 76.4 % on average).
#[test]
fn the_smoothness_test_helps_fuse_random_bar_stereograms() {
    let (mut with, mut without) = (0.0, 0.0);
    for seed in 3..8 {
        let scene = random_bar(64, seed);
        let (on, off) = (
            run_with(&scene, true, false).1,
            run_with(&scene, false, false).1,
        );
        eprintln!(
            "random bar, seed {seed}: {:.1} % within 1 px with the smoothness test, {:.1} % without",
            100.0 * on,
            100.0 * off
        );
        with += on / 5.0;
        without += off / 5.0;
    }
    assert!(with > without + 0.01, "{with} vs {without}");
}

/// Issue 17: no evidence, no surface. A covered lens (two black images) and two uniform grey
/// images hold one region each, bounded only by the images' borders: nothing tells one
/// disparity from another, so nothing is fused, and 3-BUILD has no polygon and no pixel.
#[test]
fn images_without_evidence_give_no_surface() {
    for grey in [0u8, 128] {
        let image = image::GrayImage::from_pixel(64, 48, image::Luma([grey]));
        let (ln, rn) = tests::networks(&image, &image);
        let fusion = tests::fuse_networks_with(&ln, &rn, eyes::FusionParams::defaults(16));
        assert!(
            fusion.steregions.is_empty(),
            "grey {grey}: {} matches",
            fusion.steregions.len()
        );
        let message = fusion.to_message(0, 64, 48, 16);
        let camera = Rig::nominal(64).camera(64, 48);
        let model = build(&message, &camera, &BuildParams::default());
        assert!(model.polygons.is_empty());
        let refined = tests::per_pixel_step(&model, &camera, &image, &image, 16);
        assert!(
            refined.values.iter().all(|d| d.is_infinite()),
            "grey {grey}"
        );
    }
}
