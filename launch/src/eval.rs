//! Middlebury-style scoring of a left-referenced disparity map against ground truth
//! (Scharstein & Szeliski): on non-occluded pixels, the density of estimates and the bad-1 /
//! bad-2 rates (share of pixels whose estimate is missing or off by more than 1 / 2 pixels),
//! and the same rates among the estimated pixels only. A map made from block-averaged images
//! is scored at the ground truth's full resolution: each estimate covers its k×k block and
//! counts k times its disparity, so thresholds are in full-size pixels.

use image::GrayImage;

/// Scores of one map.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Score {
    /// Non-occluded ground-truth pixels.
    pub pixels: u64,
    /// Share of them with an estimate.
    pub density: f64,
    /// Share of them missing or off by more than 1 (2) pixels.
    pub bad1: f64,
    pub bad2: f64,
    /// Among the estimated ones, share off by more than 1 (2) pixels.
    pub bad1_estimated: f64,
    pub bad2_estimated: f64,
}

/// Ground truth: `left` (and optionally `right`) disparities as grey images with `scale` grey
/// levels per pixel of disparity, 0 = unknown. With the right image, a pixel is non-occluded
/// when the right ground truth at its correspondence agrees within 1 pixel.
pub fn non_occluded(left: &GrayImage, right: Option<&GrayImage>, scale: f32) -> Vec<Option<f32>> {
    let (w, h) = left.dimensions();
    let mut out = Vec::with_capacity((w * h) as usize);
    for y in 0..h {
        for x in 0..w {
            let g = left.get_pixel(x, y)[0];
            let d = g as f32 / scale;
            let visible = g > 0
                && right.is_none_or(|r| {
                    let xr = (x as f32 - d).round();
                    xr >= 0.0 && {
                        let gr = r.get_pixel(xr as u32, y)[0];
                        gr > 0 && (gr as f32 / scale - d).abs() <= 1.0
                    }
                });
            out.push(visible.then_some(d));
        }
    }
    out
}

/// Scores `estimate` (row-major, non-finite = none) against `truth` from [`non_occluded`].
pub fn score(estimate: &[f32], truth: &[Option<f32>]) -> Score {
    let (mut pixels, mut known, mut off1, mut off2) = (0u64, 0u64, 0u64, 0u64);
    for (e, t) in estimate.iter().zip(truth) {
        let Some(t) = t else { continue };
        pixels += 1;
        if e.is_finite() {
            known += 1;
            let error = (e - t).abs();
            off1 += (error > 1.0) as u64;
            off2 += (error > 2.0) as u64;
        }
    }
    let share = |n: u64, of: u64| if of == 0 { 0.0 } else { n as f64 / of as f64 };
    Score {
        pixels,
        density: share(known, pixels),
        bad1: share(pixels - known + off1, pixels),
        bad2: share(pixels - known + off2, pixels),
        bad1_estimated: share(off1, known),
        bad2_estimated: share(off2, known),
    }
}

/// A map of block-averaged images (`k`×`k`) brought to the ground truth's `width`×`height`:
/// nearest block, disparity × k; pixels beyond the last whole block are unknown.
pub fn upsample(map: &protocol::pfm::DisparityMap, k: u32, width: u32, height: u32) -> Vec<f32> {
    let mut out = Vec::with_capacity((width * height) as usize);
    for y in 0..height {
        for x in 0..width {
            let (bx, by) = (x / k, y / k);
            out.push(if bx < map.width && by < map.height {
                map.get(bx, by) * k as f32
            } else {
                f32::INFINITY
            });
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn missing_and_wrong_estimates_are_bad() {
        let truth = [Some(4.0), Some(4.0), Some(4.0), None];
        let s = score(&[4.5, 5.5, f32::INFINITY, 0.0], &truth);
        assert_eq!(s.pixels, 3);
        assert!((s.density - 2.0 / 3.0).abs() < 1e-12);
        assert!((s.bad1 - 2.0 / 3.0).abs() < 1e-12);
        assert!((s.bad2 - 1.0 / 3.0).abs() < 1e-12);
        assert!((s.bad1_estimated - 0.5).abs() < 1e-12);
        assert_eq!(s.bad2_estimated, 0.0);
    }

    #[test]
    fn the_left_right_check_removes_occluded_pixels() {
        // Left sees disparity 2 at x = 3 (→ right x = 1); the right truth there says 5.
        let left = GrayImage::from_fn(4, 1, |x, _| image::Luma([if x == 3 { 8 } else { 0 }]));
        let right = GrayImage::from_fn(4, 1, |_, _| image::Luma([20]));
        assert_eq!(non_occluded(&left, None, 4.0)[3], Some(2.0));
        assert_eq!(non_occluded(&left, Some(&right), 4.0)[3], None);
    }
}
