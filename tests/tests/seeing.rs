//! Issues 13 and 14: what the default pipeline sees on the real Middlebury pairs, at the
//! images' own size, end to end through the four processes (`launch eval`): its disparity map
//! meets floors the current code meets, well below the thesis's own process (`--thesis`) run
//! the same way; and EYES's coarse-to-fine fusion with sub-pixel points, diagnosed against the
//! ground truth (`tests::diagnose`), keeps its floors and is deterministic.

use std::process::Command;
use tests::{binary, block4, data, network_at, scratch};

fn eval(out: &std::path::Path, extra: &[&str]) -> serde_json::Value {
    for stage in ["l_eye", "r_eye", "eyes", "build3d"] {
        binary(stage);
    }
    let o = Command::new(binary("launch"))
        .args(["eval", "--scenes"])
        .arg(data("middlebury2003"))
        .arg("--out")
        .arg(out)
        .args(extra)
        .output()
        .unwrap();
    assert!(
        o.status.success(),
        "launch eval {extra:?}: {}",
        String::from_utf8_lossy(&o.stderr)
    );
    serde_json::from_slice(&std::fs::read(out.join("eval.json")).unwrap()).unwrap()
}

#[test]
fn the_default_pipeline_sees_cones_and_teddy_at_their_own_size() {
    let dir = scratch("seeing");
    let default = eval(&dir.join("default"), &[]);
    let thesis = eval(&dir.join("thesis"), &["--thesis"]);
    let mold = eval(&dir.join("mold"), &["--refine", "off"]);
    // (scene, most bad-1 with missing pixels counted as bad, the same without the per-pixel
    // step): measured 4.0 / 35.4 % and 6.4 / 32.1 % (session 19, slanted boxes and the weighted
    // median along intensity edges; the mold's figures are session 15's); session 34, a pair
    // fused at block 2 by default, 3.3 / 24.5 % and 5.7 / 30.1 %.
    let scenes = [("cones", 0.04, 0.28), ("teddy", 0.065, 0.33)];
    for (k, (scene, most, most_mold)) in scenes.into_iter().enumerate() {
        let (d, t, m) = (&default[k], &thesis[k], &mold[k]);
        assert_eq!(d["scene"], scene);
        let bad1 = d["bad1"].as_f64().unwrap();
        let mold_bad1 = m["bad1"].as_f64().unwrap();
        eprintln!(
            "{scene}: bad-1 {:.1} % (--refine off {:.1} %, thesis {:.1} %), density {:.1} %",
            100.0 * bad1,
            100.0 * mold_bad1,
            100.0 * t["bad1"].as_f64().unwrap(),
            100.0 * d["density"].as_f64().unwrap()
        );
        assert!(bad1 <= most, "{scene}: bad-1 {bad1}");
        assert!(
            mold_bad1 <= most_mold,
            "{scene}: --refine off bad-1 {mold_bad1}"
        );
        assert!(
            bad1 + 0.2 < t["bad1"].as_f64().unwrap(),
            "{scene}: {d} vs {t}"
        );
    }
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn coarse_to_fine_fusion_with_subpixel_points_keeps_its_floors() {
    use eyes::{FusionParams, View};
    // (scene, least share of fused points within 1 px of the full-size ground truth, the same
    // of the points not occluded, most share of the ground-truth pixels in wrong matches,
    // least in right ones): measured 77.9 / 81.7 %, 84.1 / 86.6 % and 12.2 / 13.8 % (session
    // 15, points located by the census, downhill beyond the search); session 32, at most 80 %
    // of a match occluded, 78.2 / 82.8 %, 84.6 / 87.8 %, 11.1 / 10.8 % and 81.6 / 73.4 %;
    // session 33, half of a boundary may cross other matches, 78.5 / 81.1 %, 85.0 / 86.7 %,
    // 11.2 / 12.7 % and 84.3 / 77.7 %.
    let scenes = [
        ("teddy", 0.76, 0.82, 0.13, 0.82),
        ("cones", 0.80, 0.84, 0.13, 0.75),
    ];
    for (scene, within, within_visible, wrong, right_matched) in scenes {
        use protocol::Side::{Left, Right};
        let (ln, rn) = (
            network_at(scene, "im2.png", Left, 4),
            network_at(scene, "im6.png", Right, 4),
        );
        let (cl, cr) = (
            network_at(scene, "im2.png", Left, 8),
            network_at(scene, "im6.png", Right, 8),
        );
        let (lv, rv, clv, crv) = (
            View::new(&ln),
            View::new(&rn),
            View::new(&cl),
            View::new(&cr),
        );
        let params = FusionParams::defaults(ln.width / 4);
        let fuse = || {
            eyes::coarse_to_fine::fuse_levels(
                &[(&clv, &crv), (&lv, &rv)],
                params,
                eyes::coarse_to_fine::DEFAULT_WINDOW,
                None,
            )
            .expect("fusion halts")
        };
        let fusion = fuse();
        let message = |f: &eyes::Fusion| {
            let mut m = f.to_message(0, ln.width, ln.height, params.max_disparity);
            m.subpixel = eyes::subpixel::refine(&m.points, &lv, &rv, params.max_disparity);
            protocol::encode_to_vec(&m, 0).unwrap()
        };
        assert!(
            message(&fusion) == message(&fuse()),
            "{scene}: not deterministic"
        );
        let points: Vec<eyes::FusedPoint> = fusion
            .steregions
            .iter()
            .flat_map(|s| s.points.iter().copied())
            .collect();
        let refined = eyes::subpixel::refine(&points, &lv, &rv, params.max_disparity);
        let gt = block4(scene, "disp2.png");
        let gt_full = image::open(data(&format!("middlebury2003/{scene}/disp2.png")))
            .unwrap()
            .into_luma8();
        let gt_right = image::open(data(&format!("middlebury2003/{scene}/disp6.png")))
            .unwrap()
            .into_luma8();
        let d = tests::diagnose(
            &ln,
            &fusion,
            (&gt, Some((&gt_full, Some(&gt_right)))),
            16.0,
            4,
            Some(&refined),
        );
        eprintln!("{}", tests::Diagnosis::HEADER);
        eprintln!("{}", d.row(scene));
        let share = tests::Diagnosis::share;
        assert!(
            share(d.within_1px_full, d.points_full) >= within,
            "{scene}: {d:?}"
        );
        assert!(
            share(d.within_1px_visible, d.points_visible) >= within_visible,
            "{scene}: {d:?}"
        );
        // Ground-truth pixels in right matches (session 32: in matched regions, 95.9 / 93.7 %,
        // counted the mostly occluded, mostly wrong matches that `eyes::DEFAULT_MOST_OCCLUDED`
        // no longer makes; in right ones 82.5 / 75.6 % then, 81.6 / 73.4 % now).
        assert!(
            share(d.gt_matched - d.gt_in_wrong, d.gt_pixels) >= right_matched,
            "{scene}: {d:?}"
        );
        assert!(share(d.gt_in_wrong, d.gt_pixels) <= wrong, "{scene}: {d:?}");
    }
}

/// Issue 13 (`eyes::DEFAULT_TOLERATED_DISORDER`): at full size, a tall region whose boundary
/// crosses, on a few of its lines, a small match already made is still matched. The 250×190
/// window of Teddy's roof and the head in front of it, fused coarse to fine down to full size:
/// the roof's 1-to-1 crossed a small correct match of the head on six of its lines, so with
/// order imposed on every point (0) it was never made again once broken, and a third of the
/// window's truth stayed unmatched (measured: 66.5 % of it in matched regions against 95.4 %
/// with half tolerated, the fused points, before location, 69.9 and 68.8 % within 1 px).
#[test]
fn a_boundary_partly_out_of_order_leaves_no_surface_unmatched() {
    use eyes::{FusionParams, View};
    use protocol::Side::{Left, Right};
    let open = |name: &str| {
        let image = image::open(data(&format!("middlebury2003/teddy/{name}")))
            .unwrap()
            .into_luma8();
        image::imageops::crop_imm(&image, 180, 110, 250, 190).to_image()
    };
    let (left, right, gt) = (open("im2.png"), open("im6.png"), open("disp2.png"));
    let pyramid = |image: &image::GrayImage, side| -> Vec<protocol::RegionNetwork> {
        [8, 4, 2, 1]
            .iter()
            .map(|&k| tests::network_of_image(image, side, k))
            .collect()
    };
    let (ln, rn) = (pyramid(&left, Left), pyramid(&right, Right));
    let lv: Vec<View> = ln.iter().map(View::new).collect();
    let rv: Vec<View> = rn.iter().map(View::new).collect();
    let levels: Vec<(&View, &View)> = lv.iter().zip(&rv).collect();
    let score = |tolerated_disorder: f64| {
        let params = FusionParams {
            tolerated_disorder,
            ..FusionParams::defaults(64)
        };
        let window = eyes::coarse_to_fine::DEFAULT_WINDOW;
        let fusion =
            eyes::coarse_to_fine::fuse_levels(&levels, params, window, None).expect("fusion halts");
        tests::fusion_score(&ln[3], &fusion, &gt, 4.0)
    };
    let (tolerant, strict) = (score(eyes::DEFAULT_TOLERATED_DISORDER), score(0.0));
    eprintln!("tolerated: {tolerant:?}\nnone tolerated: {strict:?}");
    assert!(tolerant.matched >= 0.9, "{tolerant:?}");
    assert!(strict.matched < 0.8, "{strict:?}");
    assert!(
        tolerant.within_1px >= strict.within_1px - 0.02,
        "{tolerant:?} against {strict:?}"
    );
}
