//! The synthetic suite (wedding cake, slanted plane, random bars, rocks; issue 6) and the
//! random-dot stereograms (issue 3) scored through EYES and 3-BUILD with the libraries, as the
//! tests score them, under the switches of the environment: `SMOOTHNESS=0|1`, `PHOTOMETRIC=0|1`,
//! `CARRIED=0|1` (carried growth), `LAZY=0|1` (lazy growth; default: the defaults). Prints one line per scene: share with a disparity, share within
//! 1 px, and their mean.
//!
//! `cargo run --release -p tests --example suite`

#[global_allocator]
static ALLOCATOR: eyes::heap::Allocator = eyes::heap::Allocator;

use build3d::{build, disparity::disparity_map, BuildParams, Rig};
use tests::rds::{disparity_of, Stereogram};
use tests::scenes::{random_bar, rocks, slanted_plane, wedding_cake};

fn main() {
    eyes::heap::without_huge_pages();
    let flag = |name: &str, default: bool| std::env::var(name).map_or(default, |v| v == "1");
    let params = |max_disparity| eyes::FusionParams {
        max_disparity,
        intensity: eyes::DEFAULT_INTENSITY,
        smoothness: flag("SMOOTHNESS", eyes::DEFAULT_SMOOTHNESS),
        photometric: flag("PHOTOMETRIC", eyes::DEFAULT_PHOTOMETRIC),
        carried_growth: flag("CARRIED", eyes::DEFAULT_CARRIED_GROWTH),
        lazy_growth: flag("LAZY", eyes::DEFAULT_LAZY_GROWTH),
        // HYSTERESIS=h overrides the default hysteresis of breaking.
        hysteresis: tests::env_number("HYSTERESIS", eyes::DEFAULT_HYSTERESIS),
        seed: 1,
        // MOST_OCCLUDED=s overrides the largest share of a match that may be exclusively virtual.
        most_occluded: tests::env_number("MOST_OCCLUDED", eyes::DEFAULT_MOST_OCCLUDED),
        // TOLERATED_DISORDER=s overrides the share of a change's points that may cross matches.
        tolerated_disorder: tests::env_number(
            "TOLERATED_DISORDER",
            eyes::DEFAULT_TOLERATED_DISORDER,
        ),
        // RESUME_SCAN=1: the scan goes on after a change (as `eyes` does for a stream).
        resume_scan: std::env::var("RESUME_SCAN").is_ok_and(|v| v == "1"),
        stop_after: None,
    };
    let mut sum = 0.0;
    let mut refined_sum = 0.0;
    let mut count = 0;
    let mut scenes = vec![wedding_cake(64, 1), slanted_plane(64, 2), rocks(64, 4)];
    scenes.extend((3..8).map(|seed| random_bar(64, seed)));
    for scene in &scenes {
        let (ln, rn) = tests::networks(&scene.left, &scene.right);
        let fusion = tests::fuse_networks_with(&ln, &rn, params(scene.max_disparity));
        let (w, h) = scene.left.dimensions();
        let message = fusion.to_message(0, w, h, scene.max_disparity);
        let camera = Rig::nominal(w).camera(w, h);
        let model = build(&message, &camera, &BuildParams::default());
        let mold = disparity_map(&model, &camera);
        let (dense, good) = scene.score(&mold.values);
        let refined = tests::per_pixel_step(
            &model,
            &camera,
            &scene.left,
            &scene.right,
            scene.max_disparity,
        );
        let (rdense, rgood) = scene.score(&refined.values);
        println!(
            "{}: mold {:.1} % with a disparity, {:.1} % within 1 px; per-pixel step {:.1} %, {:.1} %",
            scene.name,
            100.0 * dense,
            100.0 * good,
            100.0 * rdense,
            100.0 * rgood
        );
        sum += good;
        refined_sum += rgood;
        count += 1;
    }
    for (size, density, seed) in [(64, 50, 1), (64, 50, 2), (72, 35, 3)] {
        let sg = Stereogram::new(size, density, seed);
        let (ln, rn) = tests::networks(&sg.left, &sg.right);
        let fusion = tests::fuse_networks_with(&ln, &rn, params(10));
        let (dense, good) = sg.score(&disparity_of(&fusion, &ln));
        println!("random dots {size} / {density} / seed {seed}: {:.1} % with a disparity, {:.1} % within 1 px", 100.0 * dense, 100.0 * good);
        sum += good;
        count += 1;
    }
    println!("mean within 1 px: {:.1} %", 100.0 * sum / count as f64);
    println!(
        "mean within 1 px of the synthetic scenes after the per-pixel step: {:.1} %",
        100.0 * refined_sum / scenes.len() as f64
    );
}
