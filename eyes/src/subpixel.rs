//! Issue 13, item 3: sub-pixel fused points. The regions' boundaries locate a fused point to the
//! pixel at best, and a boundary drawn a pixel differently in the two images moves its
//! disparity by one. Each fused point's disparity is therefore located again on the intensity
//! images: the disparity near the fused one at which a window around the point matches best,
//! to a fraction of a pixel.
//!
//! Readings: the window is 7 columns by 3 lines centred on the point's left pixel (the boundary
//! pixel, so it straddles the edge the region ends at); the measure is the sum of absolute
//! differences after each window's mean is removed (robust to an offset between the cameras);
//! the disparities tried are the fused one ± [`SEARCH`]; a parabola through the best one and its
//! two neighbours gives the fraction. Where the best is at the end of the search, or the window
//! is flat (no evidence where the point is), the fused disparity stays as it is.

use crate::view::View;
use protocol::FusedPoint;

/// How far (pixels) from its fused disparity a point's disparity is searched.
pub const SEARCH: i64 = 2;
const HALF_WIDTH: i64 = 3;
const HALF_HEIGHT: i64 = 1;

/// The disparity of each of `points`, to a fraction of a pixel, within `0..=max_disparity`;
/// the fused disparity itself where the images cannot say more (or carry no intensities).
pub fn refine(points: &[FusedPoint], left: &View, right: &View, max_disparity: u32) -> Vec<f32> {
    points
        .iter()
        .map(|p| {
            let d = (p.column_left - p.column_right) as f64;
            located(p, left, right, max_disparity).map_or(d, |r| r) as f32
        })
        .collect()
}

fn located(p: &FusedPoint, left: &View, right: &View, max_disparity: u32) -> Option<f64> {
    let (w, h) = (left.width() as i64, left.height() as i64);
    let (li, ri) = (left.intensity()?, right.intensity()?);
    let (y, xl) = (p.line as i64, p.column_left as i64);
    let d0 = xl - p.column_right as i64;
    // The window, clipped to the image, the same for every disparity tried.
    let (x0, x1) = ((xl - HALF_WIDTH).max(0), (xl + HALF_WIDTH).min(w - 1));
    let (y0, y1) = ((y - HALF_HEIGHT).max(0), (y + HALF_HEIGHT).min(h - 1));
    let at = |image: &[u8], y: i64, x: i64| image[(y * w + x) as usize] as f64;
    let n = ((x1 - x0 + 1) * (y1 - y0 + 1)) as f64;
    let mean_left = (y0..=y1)
        .flat_map(|y| (x0..=x1).map(move |x| (y, x)))
        .map(|(y, x)| at(li, y, x))
        .sum::<f64>()
        / n;
    let flat = (y0..=y1)
        .flat_map(|y| (x0..=x1).map(move |x| (y, x)))
        .all(|(y, x)| (at(li, y, x) - mean_left).abs() < 2.0);
    if flat {
        return None;
    }
    let cost = |d: i64| -> Option<f64> {
        if d < 0 || d > max_disparity as i64 || x0 - d < 0 || x1 - d >= w {
            return None;
        }
        let mut mean_right = 0.0;
        for y in y0..=y1 {
            for x in x0..=x1 {
                mean_right += at(ri, y, x - d);
            }
        }
        mean_right /= n;
        let mut sum = 0.0;
        for y in y0..=y1 {
            for x in x0..=x1 {
                sum += ((at(li, y, x) - mean_left) - (at(ri, y, x - d) - mean_right)).abs();
            }
        }
        Some(sum)
    };
    let costs: Vec<Option<f64>> = (-SEARCH..=SEARCH).map(|k| cost(d0 + k)).collect();
    // The best disparity tried; ties go to the one nearest the fused disparity.
    let (best, _) = costs
        .iter()
        .enumerate()
        .filter_map(|(k, c)| c.map(|c| (k as i64 - SEARCH, c)))
        .min_by(|a, b| a.1.total_cmp(&b.1).then(a.0.abs().cmp(&b.0.abs())))?;
    if best.abs() == SEARCH {
        return None;
    }
    let c = |k: i64| costs[(k + SEARCH) as usize];
    let (a, b, e) = (c(best - 1)?, c(best)?, c(best + 1)?);
    let curvature = a - 2.0 * b + e;
    let fraction = if curvature > 0.0 {
        ((a - e) / (2.0 * curvature)).clamp(-0.5, 0.5)
    } else {
        0.0
    };
    Some(((d0 + best) as f64 + fraction).clamp(0.0, max_disparity as f64))
}
