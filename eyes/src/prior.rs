//! Issue 13, item 4 (thesis III E, "from known to unknown"): what is already known of a pair's
//! disparities — a coarser fusion of the same pair, or the previous frame's fusion — as the
//! disparity range of each pixel, so that a region's fast fusability test looks only where its
//! pixels are known to lie.
//!
//! A reading: III E's unfused list, growth, unsettling and breaking are untouched; only the
//! opposing regions of an unfused region narrow, to the columns its known disparities (widened
//! by a window) allow. A region less than half of whose pixels are known keeps the full range:
//! what the coarse fusion left unfused, or did not see, is searched as the thesis searched it.

use crate::control::Fusion;
use crate::view::View;
use protocol::{FusedPoint, Side};

/// The disparity range known at each pixel of both images of a pair, `lo..=hi`.
#[derive(Debug, Clone, PartialEq)]
pub struct Prior {
    pub width: u32,
    pub height: u32,
    /// Per pixel of the left image, then of the right image, row by row.
    pub known: [Vec<Option<(u32, u32)>>; 2],
    /// Added to each side of a region's known range: the uncertainty of the prior in pixels of
    /// the images it is used on.
    pub window: u32,
}

impl Prior {
    /// What a fusion of `left` and `right` knows, at their resolution: each pixel of a matched
    /// part lies between the disparities of its match's fused points to its west and east on
    /// its line (the one of them on one side only; the range of all of the match's points on a
    /// line that has none).
    pub fn of_fusion(fusion: &Fusion, left: &View, right: &View, window: u32) -> Prior {
        let (w, h) = (left.width(), left.height());
        let mut known = [vec![None; (w * h) as usize], vec![None; (w * h) as usize]];
        let disparity = |p: &FusedPoint| p.column_left - p.column_right;
        for s in &fusion.steregions {
            let whole = s
                .points
                .iter()
                .map(disparity)
                .fold(None, |r: Option<(u32, u32)>, d| {
                    Some(r.map_or((d, d), |(lo, hi)| (lo.min(d), hi.max(d))))
                })
                .unwrap_or((s.minimum_disparity, s.minimum_disparity));
            for (k, view, parts) in [(0, left, &s.left_parts), (1, right, &s.right_parts)] {
                let column = |p: &FusedPoint| {
                    if k == 0 {
                        p.column_left
                    } else {
                        p.column_right
                    }
                };
                for &r in parts {
                    for iv in view.network.intervals_of(r as usize) {
                        let on_line = crate::evaluate::points_on_line(&s.points, iv.line);
                        for x in iv.start..=iv.end {
                            let west = on_line.iter().rev().find(|p| column(p) <= x);
                            let east = on_line.iter().find(|p| column(p) >= x);
                            let range = match (west, east) {
                                (None, None) => whole,
                                (Some(a), None) | (None, Some(a)) => (disparity(a), disparity(a)),
                                (Some(a), Some(b)) => {
                                    let (da, db) = (disparity(a), disparity(b));
                                    (da.min(db), da.max(db))
                                }
                            };
                            known[k][(iv.line * w + x) as usize] = Some(range);
                        }
                    }
                }
            }
        }
        Prior {
            width: w,
            height: h,
            known,
            window,
        }
    }

    /// This prior on images `factor` times finer, of `width`×`height`: each pixel stands for a
    /// factor × factor block (clamped at the coarse image's edge, which block averaging drops),
    /// each disparity × factor, widened by `factor − 1` (a coarse pixel's disparity is known to
    /// its width), with the window of the finer level.
    pub fn refined(&self, factor: u32, width: u32, height: u32, window: u32) -> Prior {
        let known = self.known.each_ref().map(|coarse| {
            let mut fine = Vec::with_capacity((width * height) as usize);
            for y in 0..height {
                let cy = (y / factor).min(self.height - 1);
                for x in 0..width {
                    let cx = (x / factor).min(self.width - 1);
                    fine.push(
                        coarse[(cy * self.width + cx) as usize]
                            .map(|(lo, hi)| (lo * factor, hi * factor + factor - 1)),
                    );
                }
            }
            fine
        });
        Prior {
            width,
            height,
            known,
            window,
        }
    }

    /// This prior with each pixel knowing the union of the ranges known within `reach` pixels of
    /// it (a square; unknown pixels add nothing): what a pixel may see after the scene has moved
    /// by up to `reach` pixels in the image, as between two frames of a movie.
    pub fn spread(&self, reach: u32) -> Prior {
        let (w, h, r) = (self.width as usize, self.height as usize, reach as usize);
        let union = |a: Option<(u32, u32)>, b: Option<(u32, u32)>| match (a, b) {
            (Some((a0, a1)), Some((b0, b1))) => Some((a0.min(b0), a1.max(b1))),
            (a, None) => a,
            (None, b) => b,
        };
        // Separable: the union over the square is the union over rows of unions over columns.
        let known = self.known.each_ref().map(|known| {
            let mut across = vec![None; w * h];
            for y in 0..h {
                let row = &known[y * w..(y + 1) * w];
                for x in 0..w {
                    let span = &row[x.saturating_sub(r)..(x + r + 1).min(w)];
                    across[y * w + x] = span.iter().copied().fold(None, union);
                }
            }
            let mut out = vec![None; w * h];
            for y in 0..h {
                for x in 0..w {
                    out[y * w + x] = (y.saturating_sub(r)..(y + r + 1).min(h))
                        .map(|v| across[v * w + x])
                        .fold(None, union);
                }
            }
            out
        });
        Prior {
            width: self.width,
            height: self.height,
            known,
            window: self.window,
        }
    }

    /// The disparities region `r` of image `side` may be matched at: its known pixels' range,
    /// widened by the window and within `0..=max_disparity`, if at least half its pixels are
    /// known; `None` (the full range) otherwise.
    pub fn window_of(
        &self,
        view: &View,
        side: Side,
        r: u32,
        max_disparity: u32,
    ) -> Option<(u32, u32)> {
        if (view.width(), view.height()) != (self.width, self.height) {
            return None;
        }
        let known = &self.known[crate::state::side_index(side)];
        let (mut lo, mut hi, mut count) = (u32::MAX, 0u32, 0u64);
        for iv in view.network.intervals_of(r as usize) {
            let row = (iv.line * self.width) as usize;
            for k in &known[row + iv.start as usize..=row + iv.end as usize] {
                if let Some((a, b)) = *k {
                    lo = lo.min(a);
                    hi = hi.max(b);
                    count += 1;
                }
            }
        }
        let area = view.region(r).area as u64;
        (2 * count >= area && count > 0).then(|| {
            (
                lo.saturating_sub(self.window).min(max_disparity),
                (hi + self.window).min(max_disparity),
            )
        })
    }
}

#[cfg(test)]
mod tests {
    use super::Prior;

    #[test]
    fn spreading_is_the_union_over_the_square() {
        // A 7×5 grid with some pixels known, by a fixed pattern.
        let (w, h) = (7usize, 5usize);
        let known: Vec<Option<(u32, u32)>> = (0..w * h)
            .map(|i| (i % 3 == 0).then_some(((i % 11) as u32, (i % 11 + i % 4) as u32)))
            .collect();
        let prior = Prior {
            width: w as u32,
            height: h as u32,
            known: [known.clone(), known.clone()],
            window: 1,
        };
        for reach in [0usize, 1, 2] {
            let spread = prior.spread(reach as u32);
            for y in 0..h {
                for x in 0..w {
                    // Each pixel: the least and greatest of what is known within reach.
                    let mut union: Option<(u32, u32)> = None;
                    for v in y.saturating_sub(reach)..(y + reach + 1).min(h) {
                        for u in x.saturating_sub(reach)..(x + reach + 1).min(w) {
                            if let Some((lo, hi)) = known[v * w + u] {
                                union =
                                    Some(union.map_or((lo, hi), |(a, b)| (a.min(lo), b.max(hi))));
                            }
                        }
                    }
                    assert_eq!(
                        spread.known[0][y * w + x],
                        union,
                        "({x}, {y}) within {reach}"
                    );
                }
            }
        }
        assert_eq!(prior.spread(0), prior);
    }
}
