//! Issue 14, item 1: a surface per steregion fitted robustly to its fused (sub-pixel) boundary
//! points, the centre of the per-pixel step's band where it holds better than the mold's
//! polygons.
//!
//! Reading: the thesis's polygons (IV) interpolate between neighbouring boundary points, so
//! one mislocated point tilts every polygon that shares it. A plane d = a·x + b·y + c fitted to
//! all of a steregion's points by iteratively reweighted least squares (Huber's weights) gives
//! such a point little say. It "holds" when most points lie near it; where it does not (a
//! curved or folded surface), the polygons stay.

use crate::disparity::DisparityMap;
use crate::model::Model;
use crate::rig::Camera;
use nalgebra::{Matrix3, Vector3};

#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SurfaceParams {
    /// Fit the planes (`build3d --surface planes`), or keep the polygons everywhere.
    pub planes: bool,
    /// Points within this many pixels of disparity of the plane (the input images' pixels)
    /// are inliers, and Huber's weights fall off beyond it: the per-pixel step's band, so that
    /// a plane holds where its points lie within the band it will search.
    pub tolerance_px: f64,
    /// The plane holds when at least this share of the steregion's points are inliers.
    pub holds: f64,
    /// Fewest points a plane is fitted to.
    pub fewest: usize,
}

impl Default for SurfaceParams {
    fn default() -> Self {
        SurfaceParams {
            planes: true,
            tolerance_px: crate::refine::RefineParams::default().band as f64,
            holds: 0.7,
            fewest: 8,
        }
    }
}

/// Weighted least-squares plane through `points` (x, y, d) with `weights`.
fn plane(points: &[[f64; 3]], weights: &[f64]) -> Option<Vector3<f64>> {
    let mut m = Matrix3::zeros();
    let mut v = Vector3::zeros();
    for (p, &w) in points.iter().zip(weights) {
        let a = Vector3::new(p[0], p[1], 1.0);
        m += w * a * a.transpose();
        v += w * p[2] * a;
    }
    let solution = m.try_inverse()? * v;
    solution.iter().all(|c| c.is_finite()).then_some(solution)
}

/// The robust plane of each steregion (indexed by steregion number) where it holds, points
/// within `tolerance` (the fused images' pixels) being inliers.
pub fn planes(model: &Model, tolerance: f64, params: &SurfaceParams) -> Vec<Option<Vector3<f64>>> {
    let count = model
        .polygons
        .iter()
        .map(|p| p.steregion as usize + 1)
        .filter(|&n| n != u32::MAX as usize + 1)
        .max()
        .unwrap_or(0);
    let mut members: Vec<Vec<u32>> = vec![Vec::new(); count];
    for p in model.polygons.iter().filter(|p| p.steregion != u32::MAX) {
        members[p.steregion as usize].extend(&p.ring);
    }
    members
        .into_iter()
        .map(|mut vertices| {
            vertices.sort_unstable();
            vertices.dedup();
            if vertices.len() < params.fewest {
                return None;
            }
            let points: Vec<[f64; 3]> = vertices
                .iter()
                .map(|&i| {
                    let v = &model.stereo[i as usize];
                    [v.column_left, v.line, v.disparity]
                })
                .collect();
            let mut weights = vec![1.0; points.len()];
            let mut fit = plane(&points, &weights)?;
            // Huber's weights first (convex: one minimum, found from the least-squares
            // start), then Tukey's (a point beyond three tolerances has no say at all).
            for round in 0..12 {
                for (w, p) in weights.iter_mut().zip(&points) {
                    let r = (fit[0] * p[0] + fit[1] * p[1] + fit[2] - p[2]).abs();
                    *w = if round >= 6 {
                        (1.0 - (r / (3.0 * tolerance)).powi(2)).max(0.0).powi(2)
                    } else if r <= tolerance {
                        1.0
                    } else {
                        tolerance / r
                    };
                }
                fit = plane(&points, &weights)?;
            }
            let inliers = points
                .iter()
                .filter(|p| (fit[0] * p[0] + fit[1] * p[1] + fit[2] - p[2]).abs() <= tolerance)
                .count();
            (inliers as f64 >= params.holds * points.len() as f64).then_some(fit)
        })
        .collect()
}

/// The centre of the per-pixel step's band: the mold's map (`camera` is the fused images'),
/// each pixel of a steregion whose plane holds moved onto that plane. `block` is the fusion's.
pub fn band_centre(
    model: &Model,
    camera: &Camera,
    block: u32,
    params: &SurfaceParams,
) -> DisparityMap {
    if !params.planes {
        return crate::disparity::disparity_map(model, camera);
    }
    let (mut map, labels) = crate::disparity::labelled_disparity_map(model, camera);
    let planes = planes(model, params.tolerance_px / block.max(1) as f64, params);
    for (i, (value, &label)) in map.values.iter_mut().zip(&labels).enumerate() {
        let Some(Some(p)) = planes.get(label as usize) else {
            continue;
        };
        let (x, y) = (
            (i as u32 % model.width) as f64,
            (i as u32 / model.width) as f64,
        );
        let d = p[0] * x + p[1] * y + p[2];
        if d.is_finite() && d >= 0.0 {
            *value = d as f32;
        }
    }
    map
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::outline::StereoVertex;
    use crate::polygons::Polygon;

    #[test]
    fn a_plane_holds_through_one_mislocated_point_and_a_fold_does_not() {
        // Twelve points of d = 0.1 x + 5, one of them 6 px off.
        let mut stereo: Vec<StereoVertex> = (0..12)
            .map(|i| StereoVertex {
                line: (i / 4) as f64 * 3.0,
                column_left: (i % 4) as f64 * 5.0,
                disparity: 0.1 * (i % 4) as f64 * 5.0 + 5.0,
            })
            .collect();
        stereo[5].disparity += 6.0;
        let model = |stereo: Vec<StereoVertex>| Model {
            frame: 0,
            width: 32,
            height: 16,
            positions: Vec::new(),
            polygons: vec![Polygon {
                ring: (0..stereo.len() as u32).collect(),
                triangles: Vec::new(),
                steregion: 0,
            }],
            stereo,
            edges: Vec::new(),
            stats: Default::default(),
        };
        let params = SurfaceParams::default();
        let p = planes(&model(stereo.clone()), 0.5, &params)[0].expect("a plane");
        assert!(
            (p[0] - 0.1).abs() < 1e-3 && p[1].abs() < 1e-3 && (p[2] - 5.0).abs() < 1e-2,
            "{p}"
        );
        // A roof folding at x = 7.5 (d = 11, 7, 7, 11 along each line): no plane within half
        // a pixel of most points.
        for v in stereo.iter_mut() {
            v.disparity = 5.0 + 0.8 * (v.column_left - 7.5).abs();
        }
        assert!(planes(&model(stereo), 0.5, &params)[0].is_none());
    }
}
