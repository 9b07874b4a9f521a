//! Issues 4 and 6: 3-BUILD on the committed fusions of the real Middlebury pairs (block 4,
//! `data/fusions/`), scored against their ground truth with accuracy floors the current code
//! meets (block-4 pixels; non-occluded from the left-right check), and the refinements shown to
//! beat the thesis's own ordering on both scenes. Milliseconds: the fusions are not redone.

use build3d::{build, disparity::disparity_map, BuildParams, OrderRule, Rig, ScopeParams};
use features::input::{prepare, InputOptions};
use launch::eval::{non_occluded, score, Score};
use tests::data;

fn scored(scene: &str, params: &BuildParams) -> Score {
    let bytes = std::fs::read(data(&format!("fusions/{scene}_block4.fusion"))).unwrap();
    let fusion = protocol::decode::<protocol::Fusion>(&bytes).unwrap().1;
    let options = InputOptions {
        window: None,
        block: 4,
    };
    let truth = |name: &str| {
        let image = image::open(data(&format!("middlebury2003/{scene}/{name}")))
            .unwrap()
            .into_luma8();
        prepare(&image, options).unwrap()
    };
    // Ground truth in quarter pixels, averaged 4×4: 16 grey levels per pixel of disparity.
    let truth = non_occluded(&truth("disp2.png"), Some(&truth("disp6.png")), 16.0);
    let camera = Rig::nominal(fusion.width).camera(fusion.width, fusion.height);
    let model = build(&fusion, &camera, params);
    score(&disparity_map(&model, &camera).values, &truth)
}

#[test]
fn the_molds_of_cones_and_teddy_meet_their_floors() {
    // (scene, least density, most bad-1 among estimated pixels)
    for (scene, density, bad) in [("cones", 0.68, 0.42), ("teddy", 0.83, 0.34)] {
        let s = scored(scene, &BuildParams::default());
        eprintln!(
            "{scene}: density {:.1} %, bad-1 {:.1} %, bad-1 among estimated {:.1} %",
            100.0 * s.density,
            100.0 * s.bad1,
            100.0 * s.bad1_estimated
        );
        assert!(
            s.density >= density && s.bad1_estimated <= bad,
            "{scene}: {s:?}"
        );
        let thesis = BuildParams {
            order: OrderRule::WholeMatches,
            scope: ScopeParams {
                reach_px: 0,
                ..ScopeParams::default()
            },
            gradient_limit: None,
            ..BuildParams::default()
        };
        let t = scored(scene, &thesis);
        assert!(
            s.bad1 < t.bad1 && s.density > t.density,
            "{scene}: refinements {s:?} vs thesis {t:?}"
        );
    }
}
