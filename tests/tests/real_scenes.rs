//! Issues 4 and 6: 3-BUILD on the committed fusions of the real Middlebury pairs (block 4,
//! `data/fusions/`), scored against their ground truth with accuracy floors the current code
//! meets (block-4 pixels; non-occluded from the left-right check), and the refinements shown to
//! beat the thesis's own ordering on both scenes; and EYES itself on the same pairs, whose fusions
//! must be the committed ones (a few seconds).

use build3d::{build, disparity::disparity_map, BuildParams, OrderRule, Rig, ScopeParams};
use launch::eval::{non_occluded, score, Score};
use tests::{block4, data};

fn scored(scene: &str, params: &BuildParams) -> Score {
    let bytes = std::fs::read(data(&format!("fusions/{scene}_block4.fusion"))).unwrap();
    let fusion = protocol::decode::<protocol::Fusion>(&bytes).unwrap().1;
    let truth = |name: &str| block4(scene, name);
    // Ground truth in quarter pixels, averaged 4×4: 16 grey levels per pixel of disparity.
    let truth = non_occluded(&truth("disp2.png"), Some(&truth("disp6.png")), 16.0);
    let camera = Rig::nominal(fusion.width).camera(fusion.width, fusion.height);
    let model = build(&fusion, &camera, params);
    score(&disparity_map(&model, &camera).values, &truth)
}

#[test]
fn the_molds_of_cones_and_teddy_meet_their_floors() {
    // (scene, least density, most bad-1 among estimated pixels)
    for (scene, density, bad) in [("cones", 0.78, 0.24), ("teddy", 0.83, 0.21)] {
        let s = scored(scene, &BuildParams::at_block(4));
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
                ..ScopeParams::at_block(4)
            },
            gradient_limit: None,
            ..BuildParams::at_block(4)
        };
        let t = scored(scene, &thesis);
        assert!(
            s.bad1 < t.bad1 && s.density > t.density,
            "{scene}: refinements {s:?} vs thesis {t:?}"
        );
    }
}

/// Issues 3 and 6: EYES on the real pairs, fused afresh at block 4 (maximum disparity a quarter
/// of the width, as `build_pair` fuses them): the fusion is the committed one, byte for byte (so
/// the floors above judge today's EYES; `REGENERATE=1` rewrites the files after a deliberate
/// change), and its accuracy meets floors the current code meets. Issue 15: fused on one
/// thread and on three, the same bytes and the same counts of evaluations and changes.
#[test]
fn eyes_fuses_cones_and_teddy_as_committed_and_above_its_floors() {
    // (scene, least share of ground-truth pixels in matched regions, least share of fused
    // boundary points within 1 px). Session 32: a match may be at most 80 % occluded
    // (`eyes::DEFAULT_MOST_OCCLUDED`), and Cones' matched share fell 90.5 → 83.5 % with the
    // regions its mostly occluded, mostly wrong matches had held: its ground truth in wrong
    // matches 20.4 → 11.4 %, in right ones 70.1 → 72.1 % (`fuse_pair … 4 28 4`, located).
    // Session 33: half of a change's boundary may cross other matches
    // (`eyes::DEFAULT_TOLERATED_DISORDER`): matched 83.5 → 90.1 % (Cones), 95.2 % (Teddy), and
    // 69.4 / 68.7 % of the points within 1 px.
    for (scene, matched, within) in [("cones", 0.88, 0.68), ("teddy", 0.93, 0.66)] {
        let open = |name: &str| block4(scene, name);
        let (left, right) = (open("im2.png"), open("im6.png"));
        let max_disparity = left.width() / 4;
        let (network, fusion) =
            eyes::pool::with_threads(1, || tests::fuse_images(&left, &right, max_disparity));
        let (_, threaded) =
            eyes::pool::with_threads(3, || tests::fuse_images(&left, &right, max_disparity));
        // All but how many answers came from memory: regions attempted together learn into
        // the memo together, so its generations turn at other moments.
        let counts = |s: eyes::FusionStats| eyes::FusionStats { remembered: 0, ..s };
        assert_eq!(
            counts(fusion.stats),
            counts(threaded.stats),
            "{scene}: one thread against three"
        );
        let s = tests::fusion_score(&network, &fusion, &open("disp2.png"), 16.0);
        eprintln!(
            "{scene}: {:.1} % of ground-truth pixels matched, {:.1} % of {} points within 1 px",
            100.0 * s.matched,
            100.0 * s.within_1px,
            s.points_with_truth
        );
        assert!(
            s.matched >= matched && s.within_1px >= within,
            "{scene}: {s:?}"
        );

        let message = fusion.to_message(0, left.width(), left.height(), max_disparity);
        let bytes = protocol::encode_to_vec(&message, 0).unwrap();
        let message = threaded.to_message(0, left.width(), left.height(), max_disparity);
        assert!(
            protocol::encode_to_vec(&message, 0).unwrap() == bytes,
            "{scene}: the fusion on three threads differs from the one on one"
        );
        let path = data(&format!("fusions/{scene}_block4.fusion"));
        if std::env::var_os("REGENERATE").is_some() {
            std::fs::write(&path, &bytes).unwrap();
        }
        assert!(
            std::fs::read(&path).unwrap() == bytes,
            "{} is not what EYES fuses today: rerun with REGENERATE=1 if the change is meant",
            path.display()
        );
    }
}

/// Issue 15: the scan that goes on after a change (`FusionParams::resume_scan`, what `eyes`
/// fuses a stream of frames with) fuses the block-4 pairs the same on one thread and three,
/// halts with fewer evaluations than the thesis's scan from the front, and keeps floors the
/// current code meets. Session 34: Cones 89.0 % of the ground truth matched and 69.2 % of the
/// points within 1 px, with 306 k evaluations against 1.95 M; Teddy 94.9 / 68.0 %, 171 k against
/// 759 k.
#[test]
fn the_resumed_scan_is_deterministic_and_cheaper() {
    for (scene, matched, within) in [("cones", 0.88, 0.67), ("teddy", 0.93, 0.65)] {
        let open = |name: &str| block4(scene, name);
        let (left, right) = (open("im2.png"), open("im6.png"));
        let max_disparity = left.width() / 4;
        let (ln, rn) = tests::networks(&left, &right);
        let params = |resume_scan| eyes::FusionParams {
            resume_scan,
            ..eyes::FusionParams::defaults(max_disparity)
        };
        let fuse = |threads, resume| {
            eyes::pool::with_threads(threads, || {
                tests::fuse_networks_with(&ln, &rn, params(resume))
            })
        };
        let (resumed, threaded, front) = (fuse(1, true), fuse(3, true), fuse(1, false));
        assert_eq!(resumed.steregions, threaded.steregions, "{scene}");
        let s = tests::fusion_score(&ln, &resumed, &open("disp2.png"), 16.0);
        eprintln!(
            "{scene}: {:.1} % matched, {:.1} % of the points within 1 px; {} evaluations against {}",
            100.0 * s.matched,
            100.0 * s.within_1px,
            resumed.stats.evaluations,
            front.stats.evaluations
        );
        assert!(
            s.matched >= matched && s.within_1px >= within,
            "{scene}: {s:?}"
        );
        assert!(
            resumed.stats.evaluations < front.stats.evaluations,
            "{scene}: {:?} against {:?}",
            resumed.stats,
            front.stats
        );
    }
}
