//! Issue 14's per-pixel step, last: each depth edge moved onto the intensity edge beside it.
//!
//! A box straddling a depth edge is dominated by the nearer surface's texture, so the nearer
//! surface's disparity spreads a few pixels past its edge (foreground fattening), and the left-
//! right check keeps it, both images fattening alike. After the slanted boxes, those strips
//! were most of what the step got wrong: four fifths of the wrong pixels on Cones and Teddy lay
//! within 4 px of a depth edge, too near by more than a pixel (ARCHITECTURE.md, "Session 19").
//! An edge of the scene is mostly an edge of intensity (the thesis's regions of change), so
//! a pixel near a depth edge whose own surface holds less than half of its square's weight
//! takes the weighted median of the known disparities around it, each weighing less the
//! farther it lies and the more its intensity differs from the pixel's: the disparities of its
//! own side of the intensity edge outweigh the others. Elsewhere (within a surface, or where
//! the pixel's own surface outweighs the rest) the map is left as it is.

use protocol::GreyImage;

/// The intensity difference at which a neighbour weighs 1/e as much, in grey levels: twice
/// the eyes' contrast threshold (8), the consumption gradient's "near the threshold of
/// sensitivity"; 10 to 30 measured alike (ARCHITECTURE.md, "Session 19").
pub(super) const INTENSITY_SCALE: f32 = 16.0;

/// A weight of 1, in the integers weights are counted in: 2^15, so that the product of two
/// weights (at most 2^30) fits 32 bits.
const ONE: u32 = 1 << 15;

/// The weights of a square of `radius`, in [`ONE`]ths: spatial (1/e at `radius` pixels) by
/// offset, row by row, and by intensity difference 0..=255. A pair weighs their product (in
/// [`ONE`]ths again): integers, so that the weights' sums are exact in any order.
pub(super) struct Weights {
    radius: usize,
    spatial: Vec<u32>,
    intensity: [u32; 256],
}

impl Weights {
    pub(super) fn new(radius: u32) -> Self {
        let r = radius as i64;
        let fixed = |v: f64| (v * ONE as f64).round() as u32;
        let spatial = (-r..=r)
            .flat_map(|dy| (-r..=r).map(move |dx| (dx, dy)))
            .map(|(dx, dy)| {
                let distance = ((dx * dx + dy * dy) as f64).sqrt();
                fixed((-distance / (radius.max(1) as f64)).exp())
            })
            .collect();
        let mut intensity = [0u32; 256];
        for (k, v) in intensity.iter_mut().enumerate() {
            *v = fixed((-(k as f64) / INTENSITY_SCALE as f64).exp());
        }
        Weights {
            radius: radius as usize,
            spatial,
            intensity,
        }
    }
}

/// Working memory of [`medians_into`].
#[derive(Default)]
pub(super) struct Scratch {
    /// Order key and weight of the pairs among which the median is chosen, as one integer
    /// (the key the high half): ordered as the keys.
    keyed: Vec<u64>,
}

/// `v`'s place in the order of f32s (`f32::total_cmp`'s): as unsigned integers, compared in
/// one instruction.
fn key(v: f32) -> u32 {
    let bits = v.to_bits();
    if bits >> 31 == 1 {
        !bits
    } else {
        bits | 1 << 31
    }
}

/// The f32 of a [`key`].
fn value(key: u32) -> f32 {
    f32::from_bits(if key >> 31 == 1 {
        key & !(1 << 31)
    } else {
        !key
    })
}

/// Whether each pixel of a `w`-wide `map` is a depth edge: a 4-neighbour known and more than
/// `check` from it (1.0), or not (unknown: −inf, so that a square's greatest says whether it
/// holds one).
pub(super) fn edges(map: &[f32], w: usize, check: f32, out: &mut Vec<f32>) {
    out.clear();
    out.resize(map.len(), f32::NEG_INFINITY);
    let apart = |a: f32, b: f32| a.is_finite() && b.is_finite() && (a - b).abs() > check;
    for (i, &d) in map.iter().enumerate() {
        let (x, n) = (i % w, map.len());
        let west = x > 0 && apart(d, map[i - 1]);
        let east = x + 1 < w && apart(d, map[i + 1]);
        let north = i >= w && apart(d, map[i - w]);
        let south = i + w < n && apart(d, map[i + w]);
        if west || east || north || south {
            out[i] = 1.0;
        }
    }
}

/// Into `out` (the lines `first..` of a `map` of `image`'s size): each known pixel whose
/// square of the weights' radius holds a depth edge (`near`: the square's greatest of
/// [`edges`]) takes the weighted median of the known disparities in its square (near the map's
/// edges, the largest square about it within the map; none on its border): the least whose
/// weights up to it make half the square's. Other pixels keep theirs.
///
/// A pixel whose own surface (the disparities within `check` of its own) holds half the
/// square's weight keeps its own disparity: the median lies on that surface, and the pixel's
/// own evidence places it there best. So only the pixels that move are selected among.
pub(super) fn medians_into(
    (map, image): (&[f32], &GreyImage),
    (near, check): (&[f32], f32),
    weights: &Weights,
    (first, out): (usize, &mut [f32]),
    scratch: &mut Scratch,
) {
    let (w, h) = (image.width as usize, image.height as usize);
    let r = weights.radius;
    let side = 2 * r + 1;
    let keyed = &mut scratch.keyed;
    for (y, line) in (first..).zip(out.chunks_exact_mut(w)) {
        for (x, o) in line.iter_mut().enumerate() {
            let i = y * w + x;
            let d = map[i];
            *o = d;
            if !d.is_finite() || near[i] <= 0.0 {
                continue;
            }
            let centre = image.pixels[i];
            // The square stays centred on the pixel, smaller near the map's edges: clipped on
            // one side only, a sloping surface's median would be pulled towards the other.
            let q = r.min(x).min(y).min(w - 1 - x).min(h - 1 - y);
            if q == 0 {
                continue;
            }
            let lines = y - q..=y + q;
            let (x0, x1) = (x - q, x + q);
            // Each line of the square: its disparities, intensities and spatial weights.
            let line_of = |yy: usize| {
                let spatial = &weights.spatial[(yy + r - y) * side + x0 + r - x..][..=x1 - x0];
                let (row, columns) = (yy * w, x0..=x1);
                let grey = &image.pixels[row + x0..=row + x1];
                (&map[row..][columns], grey, spatial)
            };
            let weight = |g: u8, s: u32| (s * weights.intensity[g.abs_diff(centre) as usize]) >> 15;
            // The pixel's own surface: the disparities within the check of its own (an unknown
            // pixel weighs nothing). Most pixels keep theirs, so the pairs are made only for
            // those that move.
            let (mut total, mut own) = (0u64, 0u64);
            for yy in lines.clone() {
                let (values, grey, spatial) = line_of(yy);
                for ((&v, &g), &s) in values.iter().zip(grey).zip(spatial) {
                    let k = if v.is_finite() {
                        weight(g, s) as u64
                    } else {
                        0
                    };
                    total += k;
                    own += if (v - d).abs() <= check { k } else { 0 };
                }
            }
            if 2 * own >= total {
                continue;
            }
            keyed.clear();
            for yy in lines.clone() {
                let (values, grey, spatial) = line_of(yy);
                for ((&v, &g), &s) in values.iter().zip(grey).zip(spatial) {
                    if v.is_finite() {
                        keyed.push((key(v) as u64) << 32 | weight(g, s) as u64);
                    }
                }
            }
            *o = value(weighted_median(keyed, total));
        }
    }
}

/// The least key of `pairs` (each key << 32 | weight; not empty) whose weights up to it make
/// half of `total`, theirs (the last key if none do): sorted, and summed up to it.
fn weighted_median(pairs: &mut [u64], total: u64) -> u32 {
    pairs.sort_unstable();
    let mut sum = 0;
    for &p in pairs.iter() {
        sum += p & 0xffff_ffff;
        if 2 * sum >= total {
            return (p >> 32) as u32;
        }
    }
    (pairs[pairs.len() - 1] >> 32) as u32
}

#[cfg(test)]
mod tests {
    use super::*;

    fn image(w: u32, h: u32, f: impl Fn(u32, u32) -> u8) -> GreyImage {
        GreyImage {
            width: w,
            height: h,
            pixels: (0..h)
                .flat_map(|y| (0..w).map(move |x| (x, y)))
                .map(|(x, y)| f(x, y))
                .collect(),
        }
    }

    /// The medians of `map` of `grey`, its squares' depth edges found by definition.
    fn medians(map: &[f32], grey: &GreyImage, r: usize) -> Vec<f32> {
        let (w, h) = (grey.width as usize, grey.height as usize);
        let mut jumps = Vec::new();
        edges(map, w, 1.0, &mut jumps);
        let near: Vec<f32> = (0..h)
            .flat_map(|y| (0..w).map(move |x| (x, y)))
            .map(|(x, y)| {
                let ys = y.saturating_sub(r)..=(y + r).min(h - 1);
                let any = ys.flat_map(|yy| {
                    (x.saturating_sub(r)..=(x + r).min(w - 1)).map(move |xx| yy * w + xx)
                });
                any.map(|i| jumps[i]).fold(f32::NEG_INFINITY, f32::max)
            })
            .collect();
        let mut out = vec![0.0; map.len()];
        let weights = Weights::new(r as u32);
        let near = (&near[..], 1.0);
        medians_into(
            (map, grey),
            near,
            &weights,
            (0, &mut out),
            &mut Scratch::default(),
        );
        out
    }

    #[test]
    fn the_weighted_median_is_the_least_value_whose_weights_make_half() {
        let mut next = crate::refine::testing::xorshift(0x5851_f42d_4c95_7f2d);
        for n in 1..60 {
            let pairs: Vec<(f32, u32)> = (0..n)
                .map(|_| ((next() % 9) as f32 * 0.5 - 1.0, (next() % 17) as u32))
                .collect();
            let mut sorted = pairs.clone();
            sorted.sort_by(|a, b| a.0.total_cmp(&b.0));
            let total: u64 = sorted.iter().map(|p| p.1 as u64).sum();
            let mut sum = 0;
            let expected = sorted
                .iter()
                .find(|p| {
                    sum += p.1 as u64;
                    2 * sum >= total
                })
                .unwrap()
                .0;
            let mut keyed: Vec<u64> = pairs
                .iter()
                .map(|&(v, w)| (key(v) as u64) << 32 | w as u64)
                .collect();
            let got = value(weighted_median(&mut keyed, total));
            assert_eq!(got, expected, "{pairs:?}");
        }
    }

    #[test]
    fn keys_order_as_the_values_and_give_them_back() {
        let values = [-3.5f32, -0.25, -0.0, 0.0, 0.25, 1.0, 7.75, 300.5];
        for pair in values.windows(2) {
            assert!(key(pair[0]) < key(pair[1]), "{pair:?}");
        }
        for v in values {
            assert_eq!(value(key(v)).to_bits(), v.to_bits());
        }
    }

    #[test]
    fn a_fattened_depth_edge_moves_onto_the_intensity_edge() {
        // A near surface (disparity 20, dark) west of x = 16, a far one (5, bright) east of
        // it; the map has the near disparity two pixels too far east.
        let (w, h) = (32u32, 16u32);
        let grey = image(w, h, |x, _| if x < 16 { 40 } else { 200 });
        let map: Vec<f32> = (0..w * h)
            .map(|i| if i % w < 18 { 20.0 } else { 5.0 })
            .collect();
        let out = medians(&map, &grey, 5);
        for y in 0..h as usize {
            for x in 0..w as usize {
                // The lines whose whole square lies within the map; the border keeps its own.
                let expected = if (5..h as usize - 5).contains(&y) {
                    if x < 16 {
                        20.0
                    } else {
                        5.0
                    }
                } else if y == 0 || y == h as usize - 1 {
                    map[y * w as usize + x]
                } else {
                    continue;
                };
                assert_eq!(out[y * w as usize + x], expected, "({x}, {y})");
            }
        }
    }

    #[test]
    fn a_sloping_floor_near_the_map_s_edge_is_not_pulled_up_it() {
        // A floor whose disparity grows 0.8 px a line, bright, and a dark near object (40) in
        // its first three columns: near the bottom, a square clipped by the edge would hold
        // only the floor above the pixel, and its median would lie farther than the pixel.
        let (w, h) = (24u32, 16u32);
        let grey = image(w, h, |x, _| if x < 3 { 0 } else { 200 });
        let map: Vec<f32> = (0..w * h)
            .map(|i| {
                if i % w < 3 {
                    40.0
                } else {
                    0.8 * (i / w) as f32
                }
            })
            .collect();
        let out = medians(&map, &grey, 5);
        for y in h as usize - 3..h as usize {
            for x in 3..w as usize {
                let (got, own) = (out[y * w as usize + x], map[y * w as usize + x]);
                assert!((got - own).abs() <= 1.0, "({x}, {y}): {got} for {own}");
            }
        }
    }

    #[test]
    fn within_a_surface_and_at_unknown_pixels_the_map_is_kept() {
        // A slanted surface (0.05 px a pixel: its squares span half a pixel) with an unknown pixel,
        // on a textured image: nothing moves.
        let (w, h) = (20u32, 10u32);
        let grey = image(w, h, |x, y| ((x * 37 + y * 11) % 23 * 11) as u8);
        let mut map: Vec<f32> = (0..w * h).map(|i| 3.0 + 0.05 * (i % w) as f32).collect();
        map[45] = f32::INFINITY;
        let out = medians(&map, &grey, 5);
        assert_eq!(
            out.iter().map(|v| v.to_bits()).collect::<Vec<_>>(),
            map.iter().map(|v| v.to_bits()).collect::<Vec<_>>()
        );
    }
}
