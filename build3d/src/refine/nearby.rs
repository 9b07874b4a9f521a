//! Issue 14's per-pixel step, its band: a pixel may take any surface the fusion put near it.
//!
//! The mold's surface at a pixel is wrong where the polygons cover a gap between two surfaces
//! (the background between two cones takes the cones' disparity) and where a steregion's edge
//! is a few fused pixels off its depth edge. The surface the pixel belongs to is then beside
//! it, and a band about the pixel's own surface alone cannot reach it. So a pixel's band spans
//! the least to the greatest surface within a square about it (`RefineParams::reach`): the
//! fusion's surfaces still bound the search, and the pixel's evidence says which of them it
//! is on. So does a pixel that no steregion covers (a hole in the mold), which was left to the
//! fill before. Measured in ARCHITECTURE.md (session 17).

/// Each pixel's least and greatest known value of `surface` (a `w`-wide map; a non-finite
/// value is unknown) within the square of side 2 · `reach` + 1 about it, clipped by the map's
/// edges, into `lo` and `hi`: +inf and −inf where the square holds none. `scratch` is working
/// memory, kept by the caller from frame to frame.
pub(super) fn spans(
    surface: &[f32],
    w: usize,
    reach: usize,
    (lo, hi): (&mut Vec<f32>, &mut Vec<f32>),
    scratch: &mut Scratch,
) {
    let known = |v: f32, unknown: f32| if v.is_finite() { v } else { unknown };
    lo.clear();
    lo.extend(surface.iter().map(|&v| known(v, f32::INFINITY)));
    hi.clear();
    hi.extend(surface.iter().map(|&v| known(v, f32::NEG_INFINITY)));
    if reach == 0 || w == 0 {
        return;
    }
    // Across the lines (whole lines at a time), then along each line: the square's extreme is
    // the extreme of its columns' extremes.
    let Scratch { ahead, behind } = scratch;
    sliding(lo, w, reach, f32::INFINITY, f32::min, (ahead, behind));
    sliding(hi, w, reach, f32::NEG_INFINITY, f32::max, (ahead, behind));
    for (lo, hi) in lo.chunks_exact_mut(w).zip(hi.chunks_exact_mut(w)) {
        along(lo, reach, f32::INFINITY, f32::min, (ahead, behind));
        along(hi, reach, f32::NEG_INFINITY, f32::max, (ahead, behind));
    }
}

/// [`sliding`] of the values of one line (items of one value), value by value: written apart
/// because `sliding`'s per-item slices are slow at a width of one (a Cones map's spans took
/// 2.7 ms with it along the lines, 1.1 ms with this).
fn along(
    line: &mut [f32],
    reach: usize,
    identity: f32,
    extreme: impl Fn(f32, f32) -> f32 + Copy,
    (ahead, behind): (&mut Vec<f32>, &mut Vec<f32>),
) {
    let (n, k) = (line.len(), 2 * reach + 1);
    let padded = (n + 2 * reach).div_ceil(k) * k;
    ahead.clear();
    ahead.resize(reach, identity);
    ahead.extend_from_slice(line);
    ahead.resize(padded, identity);
    behind.clear();
    behind.extend_from_slice(ahead);
    for block in ahead.chunks_exact_mut(k) {
        let mut run = identity;
        for v in block {
            run = extreme(run, *v);
            *v = run;
        }
    }
    for block in behind.chunks_exact_mut(k) {
        let mut run = identity;
        for v in block.iter_mut().rev() {
            run = extreme(run, *v);
            *v = run;
        }
    }
    for ((v, &s), &p) in line.iter_mut().zip(&behind[..]).zip(&ahead[2 * reach..]) {
        *v = extreme(s, p);
    }
}

/// Working memory of [`spans`].
#[derive(Default)]
pub(super) struct Scratch {
    ahead: Vec<f32>,
    behind: Vec<f32>,
}

/// `data`, items of `width` values each, replaced by the `extreme` of the items within `reach`
/// of each (value by value; beyond the ends, `identity`), in three passes whatever the reach
/// (van Herk and Gil–Werman): the items, padded by `reach` identities before, are cut into
/// blocks of the window's length, and a window is the extreme of a block's suffix and the next
/// block's prefix. With `width` a whole line, each step is an operation on whole lines, which
/// vectorises.
fn sliding(
    data: &mut [f32],
    width: usize,
    reach: usize,
    identity: f32,
    extreme: impl Fn(f32, f32) -> f32 + Copy,
    (ahead, behind): (&mut Vec<f32>, &mut Vec<f32>),
) {
    let n = data.len() / width;
    let k = 2 * reach + 1;
    let padded = (n + 2 * reach).div_ceil(k) * k;
    // The padded items: `reach` identities, the data, identities to the last block's end.
    let fill = |out: &mut Vec<f32>| {
        out.clear();
        out.resize(reach * width, identity);
        out.extend_from_slice(&data[..n * width]);
        out.resize(padded * width, identity);
    };
    fill(ahead);
    fill(behind);
    // Prefixes within each block, first to last; suffixes, last to first.
    for i in 0..padded {
        if i % k != 0 {
            let (before, now) = ahead.split_at_mut(i * width);
            let previous = &before[(i - 1) * width..];
            for (v, &p) in now[..width].iter_mut().zip(previous) {
                *v = extreme(*v, p);
            }
        }
    }
    for i in (0..padded).rev() {
        if i % k != k - 1 {
            let (now, after) = behind.split_at_mut((i + 1) * width);
            for (v, &a) in now[i * width..].iter_mut().zip(&after[..width]) {
                *v = extreme(*v, a);
            }
        }
    }
    // The window about item x is padded items x ..= x + 2·reach: the suffix of its block from
    // x and the prefix of the next block up to x + 2·reach.
    let windows = behind
        .chunks_exact(width)
        .zip(ahead[2 * reach * width..].chunks_exact(width));
    for (out, (suffix, prefix)) in data.chunks_exact_mut(width).zip(windows) {
        for ((v, &s), &p) in out.iter_mut().zip(suffix).zip(prefix) {
            *v = extreme(s, p);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::refine::testing::xorshift;

    /// The spans by their definition: every pixel of the clipped square looked at.
    fn spans_by_definition(surface: &[f32], w: usize, reach: usize) -> (Vec<f32>, Vec<f32>) {
        let h = surface.len() / w;
        let (mut lo, mut hi) = (vec![f32::INFINITY; w * h], vec![f32::NEG_INFINITY; w * h]);
        for y in 0..h {
            for x in 0..w {
                for yy in y.saturating_sub(reach)..(y + reach + 1).min(h) {
                    for xx in x.saturating_sub(reach)..(x + reach + 1).min(w) {
                        let v = surface[yy * w + xx];
                        if v.is_finite() {
                            lo[y * w + x] = lo[y * w + x].min(v);
                            hi[y * w + x] = hi[y * w + x].max(v);
                        }
                    }
                }
            }
        }
        (lo, hi)
    }

    #[test]
    fn spans_are_the_extremes_of_the_known_values_in_the_square_about_each_pixel() {
        let mut next = xorshift(7);
        let mut scratch = Scratch::default();
        for (w, h, reach) in [
            (1, 1, 3),
            (9, 5, 0),
            (9, 5, 1),
            (13, 11, 4),
            (7, 20, 16),
            (30, 3, 2),
        ] {
            let surface: Vec<f32> = (0..w * h)
                .map(|_| match next() % 5 {
                    0 => f32::NAN,
                    1 => f32::INFINITY,
                    2 => f32::NEG_INFINITY,
                    r => (next() % 60) as f32 + 0.25 * r as f32,
                })
                .collect();
            let (mut lo, mut hi) = (Vec::new(), Vec::new());
            spans(&surface, w, reach, (&mut lo, &mut hi), &mut scratch);
            let expected = spans_by_definition(&surface, w, reach);
            assert_eq!((lo, hi), expected, "{w}×{h}, reach {reach}");
        }
    }
}
