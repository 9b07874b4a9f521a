//! The disparity map of the mold (DESIGN.md, outputs): the polygons rasterised into the left
//! camera with a z-buffer, left-referenced disparity, +inf where nothing was fused — the
//! convention of Middlebury's PFM files — and a colour picture of it for people.

use crate::model::Model;
use crate::raster;
use crate::rig::Camera;
use image::{Rgb, RgbImage};

pub use protocol::pfm::DisparityMap;

/// Rasterises the model's triangles and lone edges into the left camera; the nearest surface
/// (largest disparity) wins.
pub fn disparity_map(model: &Model, camera: &Camera) -> DisparityMap {
    labelled_disparity_map(model, camera).0
}

/// [`disparity_map`] and, for each pixel, the steregion whose polygon won it (`u32::MAX`:
/// none, or a lone edge).
pub fn labelled_disparity_map(model: &Model, camera: &Camera) -> (DisparityMap, Vec<u32>) {
    let (w, h) = (model.width, model.height);
    let mut values = vec![f32::INFINITY; (w * h) as usize];
    let mut labels = vec![u32::MAX; (w * h) as usize];
    let seen: Vec<Option<[f64; 3]>> = model
        .positions
        .iter()
        .map(|p| camera.to_left_image(p))
        .collect();
    let mut put = |x: u32, y: u32, d: f64, label: u32| {
        let i = (y * w + x) as usize;
        let d = d as f32;
        if !values[i].is_finite() || d > values[i] {
            values[i] = d;
            labels[i] = label;
        }
    };
    for polygon in &model.polygons {
        for t in &polygon.triangles {
            let Some(p) = t
                .iter()
                .map(|&i| seen[i as usize])
                .collect::<Option<Vec<_>>>()
            else {
                continue;
            };
            let screen = [[p[0][0], p[0][1]], [p[1][0], p[1][1]], [p[2][0], p[2][1]]];
            raster::triangle(w, h, screen, |x, y, l| {
                put(
                    x,
                    y,
                    l[0] * p[0][2] + l[1] * p[1][2] + l[2] * p[2][2],
                    polygon.steregion,
                )
            });
        }
    }
    for ([a, b], _) in &model.edges {
        if let (Some(p), Some(q)) = (seen[*a as usize], seen[*b as usize]) {
            raster::segment(w, h, [p[0], p[1]], [q[0], q[1]], |x, y, t| {
                put(x, y, p[2] + t * (q[2] - p[2]), u32::MAX)
            });
        }
    }
    (
        DisparityMap {
            width: w,
            height: h,
            values,
        },
        labels,
    )
}

/// The turbo colour map at `t` in [0, 1] (see [`protocol::colour::turbo`]).
pub fn turbo(t: f64) -> Rgb<u8> {
    Rgb(protocol::colour::turbo(t))
}

/// The map in colour: near (large disparity) red, far blue, unknown black; `max_disparity`
/// fixes the scale so that the frames of a sequence compare.
pub fn disparity_picture(map: &DisparityMap, max_disparity: u32) -> RgbImage {
    let scale = max_disparity.max(1) as f64;
    RgbImage::from_fn(map.width, map.height, |x, y| {
        let d = map.get(x, y);
        if d.is_finite() {
            turbo(d as f64 / scale)
        } else {
            Rgb([0, 0, 0])
        }
    })
}
