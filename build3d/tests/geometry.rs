//! Issue 4, geometry: a fronto-parallel plane lies at Z = f·B/d exactly; a slanted plane comes
//! out planar within the tolerance; imposing order removes the illusionary surface of III C's
//! numbered features and sheet, and keeps the rest.

mod common;

use build3d::disparity::disparity_map;
use build3d::order::impose_order;
use build3d::{build, BuildParams, OrderRule, Rig};
use common::{fusion, rectangle, Match};

fn camera(width: u32, height: u32) -> build3d::Camera {
    Rig::from_toml("focal_px = 400.0\nbaseline_m = 0.12\n")
        .unwrap()
        .camera(width, height)
}

#[test]
fn a_fronto_parallel_plane_lies_at_f_b_over_d() {
    for d in [1.0, 4.0, 9.0, 31.0] {
        let f = fusion(128, 64, 40, &[rectangle(1.0, 10, 40, 40, 90, |_, _| d)]);
        let cam = camera(128, 64);
        let model = build(&f, &cam, &BuildParams::default());
        assert_eq!(model.polygons.len(), 1, "one plane, one polygon");
        assert!(
            model.positions.iter().all(|p| p.z == 400.0 * 0.12 / d),
            "d = {d}"
        );
        // The disparity map holds d on the rectangle and nothing elsewhere.
        let map = disparity_map(&model, &cam);
        for y in 0..64 {
            for x in 0..128 {
                let inside = (10..=40).contains(&y) && (40..=90).contains(&x);
                let v = map.get(x, y);
                assert!(
                    if inside {
                        (v as f64 - d).abs() < 1e-4
                    } else {
                        v == f32::INFINITY
                    },
                    "({x}, {y}): {v}"
                );
            }
        }
    }
}

#[test]
fn a_slanted_plane_gives_a_planar_mesh() {
    // Disparity 6 + 0.05 x + 0.1 y, rounded to whole pixels as fused.
    let plane = |x: f64, y: f64| 6.0 + 0.05 * x + 0.1 * y;
    let f = fusion(160, 100, 40, &[rectangle(1.0, 5, 90, 20, 140, plane)]);
    let cam = camera(160, 100);
    let model = build(&f, &cam, &BuildParams::default());
    assert!(
        model.polygons.len() <= 2,
        "{} polygons",
        model.polygons.len()
    );
    // Every vertex within the plane tolerance (1 px of disparity) of the true plane.
    for v in &model.stereo {
        assert!((v.disparity - plane(v.column_left, v.line)).abs() <= 1.0);
    }
    // In 3-space: the vertices lie on one plane, to within the depth of half a pixel's rounding.
    let points: Vec<nalgebra::Vector3<f64>> = model.positions.iter().map(|p| p.coords).collect();
    let centroid = points.iter().sum::<nalgebra::Vector3<f64>>() / points.len() as f64;
    let scatter = points.iter().fold(nalgebra::Matrix3::zeros(), |m, p| {
        m + (p - centroid) * (p - centroid).transpose()
    });
    let eigen = scatter.symmetric_eigen();
    let normal = eigen
        .eigenvectors
        .column(eigen.eigenvalues.imin())
        .into_owned();
    let worst = points
        .iter()
        .map(|p| (p - centroid).dot(&normal).abs())
        .fold(0.0, f64::max);
    let depth_of_half_pixel = points
        .iter()
        .map(|p| p.z * p.z / (400.0 * 0.12) * 0.5)
        .fold(0.0, f64::max);
    assert!(worst <= depth_of_half_pixel, "{worst} m off the plane");
}

/// III C's numbered features and a sheet: features 0–7 at disparity 30, four pixels wide, ten
/// apart; a nearer sheet (disparity 50) hides left 4–5 and right 2–3. EYES may pair the
/// unmatched 2_l, 3_l with 4_r, 5_r (disparity 10, behind the line): the illusion.
fn sheet_example() -> (protocol::Fusion, Vec<usize>) {
    let feature =
        |k: u32, d: f64, doubt| rectangle(doubt, 0, 5, 40 + 10 * k, 43 + 10 * k, move |_, _| d);
    let mut matches: Vec<Match> = [0, 1, 6, 7]
        .iter()
        .map(|&k| feature(k, 30.0, 1.0))
        .collect();
    matches.push(rectangle(0.5, 0, 5, 80, 99, |_, _| 50.0));
    let illusions = vec![matches.len(), matches.len() + 1];
    matches.push(feature(2, 10.0, 6.0));
    matches.push(feature(3, 10.0, 6.0));
    (fusion(128, 6, 60, &matches), illusions)
}

#[test]
fn imposing_order_removes_the_illusion_behind_the_sheet() {
    let (f, illusions) = sheet_example();
    for rule in [OrderRule::WholeMatches, OrderRule::Boundaries] {
        let kept = impose_order(&f, rule);
        for (s, points) in kept.iter().enumerate() {
            if illusions.contains(&s) {
                assert!(points.is_empty(), "{rule:?}: illusion {s} kept");
            } else {
                assert_eq!(
                    points.len(),
                    f.points_of(s).len(),
                    "{rule:?}: match {s} lost points"
                );
            }
        }
        let model = build(
            &f,
            &camera(128, 6),
            &BuildParams {
                order: rule,
                ..BuildParams::default()
            },
        );
        assert!(model
            .polygons
            .iter()
            .all(|p| !illusions.contains(&(p.steregion as usize))));
    }
}
