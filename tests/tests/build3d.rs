//! Issue 4: 3-BUILD on fusions of synthetic scenes with exact ground truth — the disparity map
//! of the mold scored pixel by pixel, for the default build and for the thesis's own (whole
//! matches, no surface scope), so that the refinements are shown to pay.

use build3d::{build, disparity::disparity_map, BuildParams, OrderRule, Rig, ScopeParams};
use tests::rds::Stereogram;

fn fusion_of(sg: &Stereogram) -> protocol::Fusion {
    tests::fuse_images(&sg.left, &sg.right, 10)
        .1
        .to_message(0, sg.size, sg.size, 10)
}

fn score(sg: &Stereogram, params: &BuildParams, views: Option<&str>) -> (f64, f64) {
    let message = fusion_of(sg);
    let camera = Rig::nominal(sg.size).camera(sg.size, sg.size);
    let model = build(&message, &camera, params);
    let map = disparity_map(&model, &camera);
    if let Some(name) = views {
        let dir = tests::scratch(name);
        build3d::disparity::disparity_picture(&map, 10)
            .save(dir.join("disparity.png"))
            .unwrap();
        for yaw in [0.0, 23.0, 90.0] {
            build3d::views::view(&model, &camera, 10, yaw, &Default::default())
                .save(dir.join(format!("view_{yaw}.png")))
                .unwrap();
        }
    }
    let values: Vec<Option<f32>> = map
        .values
        .iter()
        .map(|v| v.is_finite().then_some(*v))
        .collect();
    sg.score(&values)
}

#[test]
fn the_mold_of_a_random_dot_stereogram_has_the_square_and_the_background() {
    for (size, density, seed) in [(64, 50, 1), (72, 35, 3)] {
        let sg = Stereogram::new(size, density, seed);
        let (dense, good) = score(
            &sg,
            &BuildParams::default(),
            Some(&format!("build3d_rds_{seed}")),
        );
        let thesis = BuildParams {
            order: OrderRule::WholeMatches,
            scope: ScopeParams {
                reach_px: 0,
                ..ScopeParams::default()
            },
            ..BuildParams::default()
        };
        let (dense0, good0) = score(&sg, &thesis, None);
        eprintln!(
            "seed {seed}: default {:.1} % dense, {:.1} % good; thesis {:.1} % dense, {:.1} % good",
            100.0 * dense,
            100.0 * good,
            100.0 * dense0,
            100.0 * good0
        );
        assert!(
            good >= 0.80,
            "seed {seed}: {:.1} % within 1 px",
            100.0 * good
        );
        assert!(good >= good0);
    }
}
