//! Issue 13, item 3: sub-pixel fused points. The regions' boundaries locate a fused point to the
//! pixel at best, and a boundary drawn a pixel differently in the two images moves its
//! disparity by one. Each fused point's disparity is therefore located again on the intensity
//! images at their own size: the disparity near the fused one at which a window around the
//! point matches best, to a fraction of a pixel.
//!
//! Readings: the window is 7 columns by 5 lines of the full-size images, centred on the
//! point's pixel (at block k, the full-size pixel (k·x + k/2, k·y + k/2) of the fused pixel
//! (x, y)), so that it straddles the edge the region ends at; the measure is the Hamming
//! distance of the pixels' census signatures over the window, the same ternary 7×7 census
//! ([`crate::view::census`], dead band half the CONTRAST) as III D's photometric evidence:
//! it depends only on the order of intensities, so a gain or an offset between the cameras
//! changes nothing. The disparities tried are the fused one ± [`SEARCH`] pixels of the fused
//! image (each image's boundary may be off by a pixel of the fused image: at block k, ± k·SEARCH
//! full-size pixels), and never fewer than block 4's ([`FULL_SIZE_SEARCH`]: a finer fusion's
//! disparities are no surer). Where the best of them is at the search's end and the cost still
//! falls beyond it, the cost is followed downhill to its minimum (at most [`DESCENT`] fused
//! pixels out, and [`FULL_SIZE_DESCENT`] full-size ones): the optimum nearest the fused
//! disparity, which the fusion's disparity leads to, not
//! the best over the whole range, which would replace the fusion's decision. A parabola through
//! the best one and its two neighbours gives the fraction. Where the descent reaches its end,
//! or the window is flat (no evidence where the point is), the fused disparity stays as it
//! is. The result is in the fused image's pixels, as the points' columns are.
//!
//! Measured (`fuse_pair`, Teddy / Cones at block 4, within 1 px at full size; `suite_points`
//! at 256×256, block 4): zero-mean SAD within ± SEARCH, 73.8 / 76.1 %, suite 89.8 %; with the
//! descent, 75.9 / 79.3 %, 90.9 %; the census instead, 77.9 / 81.7 %, 91.2 %. Windows shifted
//! to the best of three offsets (shiftable windows) gained on the two pairs (78.3 / 82.4 %
//! with the SAD) but lost on the suite's random bars (90.9 → 89.3 %).

use crate::view::{census, View};
use protocol::{FusedPoint, GreyImage, RegionNetwork};

/// How far (pixels of the fused image) from its fused disparity a point's disparity is searched,
/// and at least [`FULL_SIZE_SEARCH`] full-size pixels.
pub const SEARCH: i64 = 2;
/// How far (pixels of the fused image) a point's cost is followed downhill beyond [`SEARCH`],
/// where the best within it is at its end, and at least [`FULL_SIZE_DESCENT`] full-size
/// pixels. Measured at block 4: the same points at 4 as at 12.
pub const DESCENT: i64 = 4;
/// The least search, in full-size pixels: block 4's. A finer fusion's boundaries are drawn to a
/// finer pixel, but its points' errors beyond a pixel are not only a pixel or two: at block 1,
/// a fifth of Teddy's and a sixth of Cones' points in right matches are more than a pixel off
/// before location (`fuse_pair`'s diagnosis), many of them 3–8 px. The reach is still the one
/// session 14 judged to place the fusion's points rather than replace them (± 8 full-size
/// pixels, not the whole range). Measured at block 1 (`locate_points` on full-size fusions),
/// within 1 px with the reach in fused pixels (± 2, descent to 4) and in full-size pixels as at
/// block 4 (± 8, to 16): Teddy 79.6 → 83.2 %, Cones 85.0 → 87.9 %; the synthetic suite at
/// block 1 the same (91.0 %), at block 4 unchanged by construction.
pub const FULL_SIZE_SEARCH: i64 = 4 * SEARCH;
/// The least descent, in full-size pixels: block 4's (see [`FULL_SIZE_SEARCH`]).
pub const FULL_SIZE_DESCENT: i64 = 4 * DESCENT;
// A located point must stay within what the protocol accepts, at every block factor (the reach
// in fused pixels is the larger of DESCENT and FULL_SIZE_DESCENT / block).
const _: () = assert!(DESCENT as f32 + 0.5 <= protocol::MAX_SUBPIXEL_SHIFT);
const _: () = assert!(FULL_SIZE_DESCENT as f32 + 0.5 <= protocol::MAX_SUBPIXEL_SHIFT);
const HALF_WIDTH: i64 = 3;
const HALF_HEIGHT: i64 = 2;

/// An intensity image, row by row, borrowed.
#[derive(Debug, Clone, Copy)]
pub struct Image<'a> {
    pub width: u32,
    pub height: u32,
    pub pixels: &'a [u8],
}

impl<'a> Image<'a> {
    pub fn of(image: &'a GreyImage) -> Self {
        Image {
            width: image.width,
            height: image.height,
            pixels: &image.pixels,
        }
    }

    /// The image `network` was extracted from at its own size, if it carries it: the original
    /// of a block-averaged network, or a block-1 network's intensity image.
    pub fn full_size_of(network: &'a RegionNetwork) -> Option<Self> {
        match (&network.original, &network.intensity_image) {
            (Some(original), _) => Some(Self::of(original)),
            (None, Some(pixels)) if network.params.block <= 1 => Some(Image {
                width: network.width,
                height: network.height,
                pixels,
            }),
            _ => None,
        }
    }
}

/// The disparity of each of `points` (fused on `left` and `right`), to a fraction of a pixel,
/// within `0..=max_disparity`: located on the networks' full-size images when they carry them,
/// else on their intensity images; the fused disparity itself where the images cannot say
/// more (or none is carried).
pub fn refine(points: &[FusedPoint], left: &View, right: &View, max_disparity: u32) -> Vec<f32> {
    let full = (
        Image::full_size_of(left.network),
        Image::full_size_of(right.network),
    );
    let block = left.network.params.block.max(1);
    let dead_band = left.network.params.contrast / 2;
    let (images, block) = match full {
        (Some(l), Some(r)) if (l.width, l.height) == (r.width, r.height) => ((l, r), block),
        _ => match (intensity_of(left), intensity_of(right)) {
            (Some(l), Some(r)) => ((l, r), 1),
            _ => return points.iter().map(disparity).collect(),
        },
    };
    // Where the images are the views' own (block 1), the views' census is already made, with
    // the same dead band, for the fusion's photometric evidence.
    let same_band = right.network.params.contrast / 2 == dead_band;
    match (cached(left, images.0), cached(right, images.1)) {
        (Some(l), Some(r)) if same_band => {
            located_all(points, images.0, (l, r), block, max_disparity)
        }
        _ => refine_on(points, images, block, max_disparity, dead_band),
    }
}

/// `view`'s census when `image` is the view's own intensity image.
fn cached<'v>(view: &'v View, image: Image) -> Option<&'v [u128]> {
    let own = view
        .intensity()
        .is_some_and(|pixels| std::ptr::eq(pixels, image.pixels));
    own.then(|| view.census()).flatten()
}

fn intensity_of<'v>(view: &'v View) -> Option<Image<'v>> {
    view.intensity().map(|pixels| Image {
        width: view.width(),
        height: view.height(),
        pixels,
    })
}

/// [`refine`] on `images`, which are the fused images' originals before averaging by `block`,
/// compared by their census with `dead_band`.
pub fn refine_on(
    points: &[FusedPoint],
    images: (Image, Image),
    block: u32,
    max_disparity: u32,
    dead_band: u8,
) -> Vec<f32> {
    if points.is_empty() {
        return Vec::new();
    }
    let signatures = |image: Image| {
        census(
            image.pixels,
            image.width as usize,
            image.height as usize,
            dead_band,
        )
    };
    // The two images' signatures side by side when the fusion has threads to spare.
    let signatures = if crate::pool::threads() > 1 {
        std::thread::scope(|s| {
            let right = s.spawn(|| signatures(images.1));
            let left = signatures(images.0);
            (left, right.join().expect("the census does not panic"))
        })
    } else {
        (signatures(images.0), signatures(images.1))
    };
    located_all(
        points,
        images.0,
        (&signatures.0, &signatures.1),
        block,
        max_disparity,
    )
}

/// Each of `points` located on `left` by the two images' census `signatures`.
fn located_all(
    points: &[FusedPoint],
    left: Image,
    signatures: (&[u128], &[u128]),
    block: u32,
    max_disparity: u32,
) -> Vec<f32> {
    points
        .iter()
        .map(|p| {
            located(p, left, signatures, block as i64, max_disparity)
                .unwrap_or_else(|| disparity(p))
        })
        .collect()
}

fn disparity(p: &FusedPoint) -> f32 {
    (p.column_left - p.column_right) as f32
}

fn located(
    p: &FusedPoint,
    left: Image,
    (left_census, right_census): (&[u128], &[u128]),
    b: i64,
    max_disparity: u32,
) -> Option<f32> {
    let (w, h) = (left.width as i64, left.height as i64);
    let li = left.pixels;
    let (y, xl) = (p.line as i64 * b + b / 2, p.column_left as i64 * b + b / 2);
    if y >= h || xl >= w {
        return None;
    }
    let d0 = (p.column_left as i64 - p.column_right as i64) * b;
    let search = (SEARCH * b).max(FULL_SIZE_SEARCH);
    let max_d = max_disparity as i64 * b;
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
    let cost = |d: i64| -> Option<u32> {
        if d < 0 || d > max_d || x0 - d < 0 || x1 - d >= w {
            return None;
        }
        let mut sum = 0;
        for y in y0..=y1 {
            let row = (y * w) as usize;
            for x in x0 as usize..=x1 as usize {
                sum += (left_census[row + x] ^ right_census[row + x - d as usize]).count_ones();
            }
        }
        Some(sum)
    };
    let reach = (DESCENT * b).max(FULL_SIZE_DESCENT);
    let c = |k: i64| if k.abs() <= reach { cost(d0 + k) } else { None };
    // The best disparity within the search; ties go to the one nearest the fused disparity.
    let (mut best, mut here) = (-search..=search)
        .filter_map(|k| c(k).map(|c| (k, c)))
        .min_by(|a, b| a.1.cmp(&b.1).then(a.0.abs().cmp(&b.0.abs())))?;
    // At the search's end the cost may still fall outward: follow it down to its minimum, the
    // optimum nearest the fused disparity.
    if best.abs() == search {
        let step = best.signum();
        while let Some(next) = c(best + step).filter(|&next| next < here) {
            (best, here) = (best + step, next);
        }
        if best.abs() == reach {
            return None;
        }
    }
    let (a, m, e) = (c(best - 1)? as f64, here as f64, c(best + 1)? as f64);
    let curvature = a - 2.0 * m + e;
    let fraction = if curvature > 0.0 {
        ((a - e) / (2.0 * curvature)).clamp(-0.5, 0.5)
    } else {
        0.0
    };
    let full = ((d0 + best) as f64 + fraction).clamp(0.0, max_d as f64);
    Some((full / b as f64) as f32)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A textured pair whose right image is the left shifted by `shift` full-size pixels.
    fn pair(width: u32, height: u32, shift: u32) -> (Vec<u8>, Vec<u8>) {
        // A deterministic random texture, a hash of the pixel's place.
        let at = |x: u32, y: u32| {
            let mut v = x.wrapping_mul(0x9e37_79b9) ^ y.wrapping_mul(0x85eb_ca6b);
            v ^= v >> 15;
            v = v.wrapping_mul(0x2c1b_3c6d);
            v ^= v >> 12;
            (v % 200 + 20) as u8
        };
        let left = (0..height)
            .flat_map(|y| (0..width).map(move |x| at(x, y)))
            .collect();
        let right = (0..height)
            .flat_map(|y| (0..width).map(move |x| at(x + shift, y)))
            .collect();
        (left, right)
    }

    #[test]
    fn a_point_fused_a_block_off_is_located_on_the_full_size_images() {
        let (w, h) = (96, 24);
        let (left, right) = pair(w, h, 10);
        let image = |pixels| Image {
            width: w,
            height: h,
            pixels,
        };
        // At block 4 the true disparity is 2.5 pixels of the fused image; the point was fused
        // at 2 (a boundary a block off).
        let point = FusedPoint {
            line: 3,
            column_left: 12,
            column_right: 10,
            east: false,
        };
        let refined = refine_on(&[point], (image(&left), image(&right)), 4, 20, 4);
        assert!((refined[0] - 2.5).abs() < 0.1, "{refined:?}");
        // Fused further off than the search reaches (at 5: 20 ± 8 full-size pixels), the cost
        // is followed down to its optimum where it falls toward it: a smooth texture.
        let smooth = |shift: u32| -> Vec<u8> {
            (0..h)
                .flat_map(|y| {
                    (0..w).map(move |x| {
                        let x = (x + shift) as f64;
                        (128.0 + 60.0 * (x / 6.0).sin() + 30.0 * (y as f64 / 3.0 + x / 13.0).sin())
                            as u8
                    })
                })
                .collect()
        };
        let (smooth_left, smooth_right) = (smooth(0), smooth(10));
        let beyond = FusedPoint {
            line: 3,
            column_left: 12,
            column_right: 7,
            east: false,
        };
        let refined = refine_on(
            &[beyond],
            (image(&smooth_left), image(&smooth_right)),
            4,
            20,
            4,
        );
        assert!((refined[0] - 2.5).abs() < 0.1, "{refined:?}");
        // At block 1 the search reaches as many full-size pixels as at block 4: a point fused
        // 1 or 7 pixels off the random texture's disparity (which has no slope to descend
        // outside its optimum) is located on it, and one 9 off is not.
        let off = |d: u32| FusedPoint {
            line: 12,
            column_left: 48,
            column_right: 48 - d,
            east: false,
        };
        let near = off(9);
        for point in [near, off(3)] {
            let refined = refine_on(&[point], (image(&left), image(&right)), 1, 20, 4);
            assert!((refined[0] - 10.0).abs() < 0.1, "{point:?}: {refined:?}");
        }
        let far = refine_on(&[off(19)], (image(&left), image(&right)), 1, 20, 4);
        assert!((far[0] - 10.0).abs() > 1.0, "{far:?}");
        // Where the window is flat there is no evidence: the fused disparity stays.
        let flat = vec![128; (w * h) as usize];
        assert_eq!(
            refine_on(&[near], (image(&flat), image(&flat)), 1, 20, 4),
            [9.0]
        );
    }
}
