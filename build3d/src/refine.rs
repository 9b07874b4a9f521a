//! Issue 14, items 2–3: the per-pixel step, bounded by the steregions. The mold's disparity
//! (the steregions' surfaces rasterised, at the fused images' size) is carried to the input
//! images' own size, and each pixel's disparity is searched again on those images, only within
//! a band around its surface: the fusion stays the decision-maker, the pixels only place its
//! surfaces. A pixel is kept where the right-referenced map, made the same way, agrees (the
//! left-right check); where it does not, or no steregion covers it, it is unknown, or filled
//! from its checked neighbours, the background first (see [`Fill`]).
//!
//! Connected pieces of checked pixels smaller than a thousandth of the image are speckles and
//! unknown too.
//!
//! Readings: the cost of a disparity at a pixel is the Hamming distance of census signatures
//! (7×7, one bit per neighbour darker than the centre) summed over a 5×5 box, the family of
//! EYES's photometric evidence; the best integer disparity of the band is placed to a fraction
//! of a pixel by a parabola through its neighbours' costs. The right image's surface is the
//! left one's, each pixel moved by its disparity (the nearer surface wins where two land on one
//! pixel; gaps of a pixel or two left by rounding take the farther side's). Where every
//! disparity of the band costs the same (a patch without texture), the pixel has no evidence
//! and no disparity.

use protocol::pfm::DisparityMap;
use protocol::GreyImage;

/// How the pixels without a checked disparity are given one.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Fill {
    /// Left unknown (+inf).
    None,
    /// From the nearest checked pixels west, east, north and south: the lower median of those
    /// found, so that of a west and an east one the farther (smaller-disparity) one, the surface
    /// an occluder hides being the background; with more, a vote that does not streak along
    /// the line. A pixel the right camera cannot see, west of its image's edge at the
    /// disparity of the surface east of it, takes that surface.
    #[default]
    Background,
}

#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RefineParams {
    /// Half the width of the band around the surface, in pixels of the input images.
    pub band: f32,
    /// The largest disagreement of the left and right maps a pixel keeps.
    pub check: f32,
    /// Connected pieces of checked pixels (4-neighbours whose disparities differ by at most
    /// `check`) smaller than this share of the image are speckles, made unknown before the fill
    /// (as OpenCV's filterSpeckles; measured in ARCHITECTURE.md, "Seeing right").
    pub speckle_share: f64,
    pub fill: Fill,
    /// Threads: with two or more, the left and right images' census and searches run side by
    /// side (the same result; issue 15).
    pub threads: usize,
}

impl Default for RefineParams {
    fn default() -> Self {
        RefineParams {
            band: 2.0,
            check: 1.0,
            speckle_share: 0.001,
            fill: Fill::Background,
            threads: 1,
        }
    }
}

const CENSUS_RADIUS: i64 = 3;
const BOX_RADIUS: i64 = 2;

/// The census signature of each pixel: bit k set when the k-th neighbour of its 7×7 window
/// (clamped at the edges) is darker than it. Made one neighbour at a time over a whole line of
/// an edge-replicated copy, so that the comparisons run as vectors.
fn census(image: &GreyImage) -> Vec<u64> {
    let (w, h) = (image.width as usize, image.height as usize);
    if w == 0 || h == 0 {
        return Vec::new();
    }
    let r = CENSUS_RADIUS as usize;
    let pw = w + 2 * r;
    let mut padded = vec![0u8; pw * (h + 2 * r)];
    for (py, line) in padded.chunks_exact_mut(pw).enumerate() {
        let y = py.saturating_sub(r).min(h - 1);
        for (px, p) in line.iter_mut().enumerate() {
            *p = image.pixels[y * w + px.saturating_sub(r).min(w - 1)];
        }
    }
    // The neighbours in the signature's bit order, eight to a byte of comparisons.
    let offsets: Vec<usize> = (0..=2 * r)
        .flat_map(|dy| (0..=2 * r).map(move |dx| (dx, dy)))
        .filter(|&(dx, dy)| dx != r || dy != r)
        .map(|(dx, dy)| dy * pw + dx)
        .collect();
    let mut out = vec![0u64; w * h];
    let mut byte = vec![0u8; w];
    for (y, bits) in out.chunks_exact_mut(w).enumerate() {
        let centre = &padded[(y + r) * pw + r..][..w];
        for (g, group) in offsets.chunks(8).enumerate() {
            byte.fill(0);
            for (j, &offset) in group.iter().enumerate() {
                let neighbour = &padded[y * pw + offset..][..w];
                for ((b, &n), &c) in byte.iter_mut().zip(neighbour).zip(centre) {
                    *b |= ((n < c) as u8) << j;
                }
            }
            for (b, &v) in bits.iter_mut().zip(&byte) {
                *b |= (v as u64) << (8 * g);
            }
        }
    }
    out
}

/// One image's census and size, for costs against the other.
struct Signatures {
    bits: Vec<u64>,
    w: i64,
    h: i64,
}

/// One search's column sums: the Hamming distances of one column of the box's lines, for one
/// disparity, kept per disparity and column with the line they were made for. The next line's
/// sum is the last one less the line that leaves the box and plus the line that enters, and
/// each box's cost is five of them: the same integers as summing afresh.
struct Columns {
    sums: Vec<u32>,
    /// The line each sum was made for, plus one (0: never).
    made_for: Vec<u32>,
    /// Per disparity, the last box's cost and the (line + 1, column + 1) it serves next.
    box_sum: Vec<u32>,
    box_at: Vec<(u32, usize)>,
}

/// The best disparity of each pixel of `this` within its `band` (a disparity d pairs column
/// x with column x + sign × d of `other`), to a fraction of a pixel; +inf where it has none.
fn search(
    (this, other): (&Signatures, &Signatures),
    sign: i64,
    bands: impl Fn(usize) -> Option<(i64, i64)>,
    max_disparity: u32,
) -> Vec<f32> {
    let (w, h) = (this.w as usize, this.h as usize);
    let mut out = vec![f32::INFINITY; w * h];
    // A disparity of the image's width or more leaves the other image everywhere.
    let disparities = (max_disparity as usize).min(w.saturating_sub(1)) + 1;
    let mut columns = Columns {
        sums: vec![0; w * disparities],
        made_for: vec![0; w * disparities],
        box_sum: vec![0; disparities],
        box_at: vec![(0, 0); disparities],
    };
    let distance = |y: usize, x: usize, xo: usize| {
        (this.bits[y * w + x] ^ other.bits[y * w + xo]).count_ones()
    };
    let r = BOX_RADIUS as usize;
    let mut costs = Vec::new();
    for y in 0..h {
        let stamp = y as u32 + 1;
        let lines = y.saturating_sub(r)..=(y + r).min(h - 1);
        for x in 0..w {
            let Some((a, b)) = bands(y * w + x) else {
                continue;
            };
            let (x0, x1) = (x.saturating_sub(r), (x + r).min(w - 1));
            costs.clear();
            for d in a..=b {
                let d = d as usize;
                let inside = d < disparities && if sign < 0 { x0 >= d } else { x1 + d < w };
                if !inside {
                    costs.push(None);
                    continue;
                }
                // The box of (x − 1, d) less its west column plus the east one, where this
                // line has it; else its five columns.
                let rolled = columns.box_at[d] == (stamp, x);
                let mut sum = if rolled { columns.box_sum[d] } else { 0 };
                if rolled && x > r {
                    sum -= columns.sums[d * w + x - r - 1];
                }
                // (At the east edge the box only shrinks.)
                let first = match (rolled, x + r < w) {
                    (false, _) => x0,
                    (true, true) => x1,
                    (true, false) => x1 + 1,
                };
                for xx in first..=x1 {
                    let i = d * w + xx;
                    if columns.made_for[i] != stamp {
                        let xo = if sign < 0 { xx - d } else { xx + d };
                        columns.sums[i] = if stamp > 1 && columns.made_for[i] == stamp - 1 {
                            let mut s = columns.sums[i];
                            if y > r {
                                s -= distance(y - r - 1, xx, xo);
                            }
                            if y + r < h {
                                s += distance(y + r, xx, xo);
                            }
                            s
                        } else {
                            lines.clone().map(|yy| distance(yy, xx, xo)).sum()
                        };
                        columns.made_for[i] = stamp;
                    }
                    sum += columns.sums[i];
                }
                columns.box_sum[d] = sum;
                columns.box_at[d] = (stamp, x + 1);
                costs.push(Some(sum));
            }
            if let Some(d) = best(a, &costs) {
                out[y * w + x] = d;
            }
        }
    }
    out
}

/// The best disparity of a band starting at `lo`, given its `costs` (`None` where the box
/// leaves the other image), to a fraction of a pixel.
fn best(lo: i64, costs: &[Option<u32>]) -> Option<f32> {
    let (k, c) = costs
        .iter()
        .enumerate()
        .filter_map(|(k, c)| c.map(|c| (k, c)))
        .min_by_key(|&(k, c)| (c, k))?;
    // Every disparity of the band equally good (a textureless patch): no evidence, no
    // disparity.
    if costs.iter().flatten().all(|&other| other == c) && costs.len() > 1 {
        return None;
    }
    let fraction = match (
        k.checked_sub(1).and_then(|j| costs[j]),
        costs.get(k + 1).copied().flatten(),
    ) {
        (Some(a), Some(b)) => {
            let (a, b, c) = (a as f32, b as f32, c as f32);
            let curvature = a - 2.0 * c + b;
            if curvature > 0.0 {
                ((a - b) / (2.0 * curvature)).clamp(-0.5, 0.5)
            } else {
                0.0
            }
        }
        _ => 0.0,
    };
    Some((lo + k as i64) as f32 + fraction)
}

/// The map `surface` of block-`block` images carried to the images' own `w`×`h` (its
/// disparities times the block): each fused pixel stands for a k×k block, bilinear between the
/// fused pixels' centres where all four are known and within a pixel of each other (not across
/// a jump between surfaces), the fused pixel's own value elsewhere.
pub fn carried(surface: &DisparityMap, block: u32, w: u32, h: u32) -> DisparityMap {
    let k = block.max(1);
    let mut s_left = vec![f32::INFINITY; (w * h) as usize];
    let (sw, sh) = (surface.width as i64, surface.height as i64);
    for y in 0..h {
        let sy = (y / k).min(surface.height.saturating_sub(1));
        for x in 0..w {
            let sx = (x / k).min(surface.width.saturating_sub(1));
            let d = surface.get(sx, sy);
            if !d.is_finite() {
                continue;
            }
            // Between the fused pixels' centres, bilinearly where all four are known.
            let fx = (x as f32 + 0.5) / k as f32 - 0.5;
            let fy = (y as f32 + 0.5) / k as f32 - 0.5;
            let (x0, y0) = (fx.floor() as i64, fy.floor() as i64);
            let (tx, ty) = (fx - x0 as f32, fy - y0 as f32);
            let get =
                |x: i64, y: i64| surface.get(x.clamp(0, sw - 1) as u32, y.clamp(0, sh - 1) as u32);
            let q = [
                get(x0, y0),
                get(x0 + 1, y0),
                get(x0, y0 + 1),
                get(x0 + 1, y0 + 1),
            ];
            // (Not across a jump: a neighbour more than a pixel away is another surface.)
            let v = if q.iter().all(|v| v.is_finite() && (v - d).abs() <= 1.0) {
                (q[0] * (1.0 - tx) + q[1] * tx) * (1.0 - ty) + (q[2] * (1.0 - tx) + q[3] * tx) * ty
            } else {
                d
            };
            s_left[(y * w + x) as usize] = v * k as f32;
        }
    }
    DisparityMap {
        width: w,
        height: h,
        values: s_left,
    }
}

/// The mold's map `surface` (the fused images' size, their pixels as units) refined on the
/// input `images` (`block` times larger), each disparity within `max_disparity` (pixels of the
/// input images). Returns the refined map at the images' size.
pub fn refine(
    surface: &DisparityMap,
    block: u32,
    (left, right): (&GreyImage, &GreyImage),
    max_disparity: u32,
    params: &RefineParams,
) -> DisparityMap {
    let (w, h) = (left.width, left.height);
    let s_left = carried(surface, block, w, h).values;
    // The right image's surface: each left pixel moved by its disparity, nearer winning.
    let mut s_right = vec![f32::INFINITY; (w * h) as usize];
    for y in 0..h {
        for x in 0..w {
            let d = s_left[(y * w + x) as usize];
            if d.is_finite() {
                let xr = (x as f32 - d).round();
                if xr >= 0.0 {
                    let v = &mut s_right[(y * w + xr as u32) as usize];
                    if !v.is_finite() || d > *v {
                        *v = d;
                    }
                }
            }
        }
        close_small_gaps(&mut s_right[(y * w) as usize..((y + 1) * w) as usize], 2);
    }
    let parallel = params.threads > 1;
    let (cl, cr) = both(parallel, || census(left), || census(right));
    let sig = |bits| Signatures {
        bits,
        w: w as i64,
        h: h as i64,
    };
    let (cl, cr) = (sig(cl), sig(cr));
    let band = |s: f32| -> Option<(i64, i64)> {
        if !s.is_finite() {
            return None;
        }
        let lo = ((s - params.band).ceil() as i64).max(0);
        let hi = ((s + params.band).floor() as i64).min(max_disparity as i64);
        (lo <= hi).then_some((lo, hi))
    };
    let (d_left, d_right) = both(
        parallel,
        || search((&cl, &cr), -1, |i| band(s_left[i]), max_disparity),
        || search((&cr, &cl), 1, |i| band(s_right[i]), max_disparity),
    );
    let mut values = vec![f32::INFINITY; (w * h) as usize];
    for y in 0..h {
        for x in 0..w {
            let i = (y * w + x) as usize;
            let d = d_left[i];
            if !d.is_finite() {
                continue;
            }
            let xr = (x as f32 - d).round();
            if xr < 0.0 {
                continue;
            }
            let e = d_right[(y * w + xr as u32) as usize];
            if e.is_finite() && (d - e).abs() <= params.check {
                values[i] = d;
            }
        }
    }
    // Speckles: pieces too small to be a surface a robot would care about, and mostly wrong
    // (a scatter of pixels whose band's best happened to agree), are unknown, to be filled.
    let smallest = ((w as f64 * h as f64) * params.speckle_share).round() as usize;
    remove_speckles(&mut values, w as usize, h as usize, smallest, params.check);
    let checked = DisparityMap {
        width: w,
        height: h,
        values,
    };
    match params.fill {
        Fill::None => checked,
        Fill::Background => filled(&checked),
    }
}

/// `a` and `b`, on two threads when `parallel`.
fn both<A: Send, B: Send>(
    parallel: bool,
    a: impl FnOnce() -> A + Send,
    b: impl FnOnce() -> B + Send,
) -> (A, B) {
    if !parallel {
        return (a(), b());
    }
    std::thread::scope(|scope| {
        let b = scope.spawn(b);
        let a = a();
        (a, b.join().unwrap_or_else(|e| std::panic::resume_unwind(e)))
    })
}

/// `map` with its unknown pixels filled from the background (see [`Fill`]).
pub fn filled(map: &DisparityMap) -> DisparityMap {
    let (w, h) = (map.width as usize, map.height as usize);
    let v = &map.values;
    // The nearest known disparity in each of the four directions, by one sweep each (line by
    // line, the north and south ones carrying a line of what each column saw last).
    let mut nearest = [(); 4].map(|_| vec![f32::INFINITY; w * h]);
    let [west, east, north, south] = &mut nearest;
    for y in 0..h {
        let line = y * w..(y + 1) * w;
        let mut seen = f32::INFINITY;
        for i in line.clone() {
            if v[i].is_finite() {
                seen = v[i];
            }
            west[i] = seen;
        }
        seen = f32::INFINITY;
        for i in line.rev() {
            if v[i].is_finite() {
                seen = v[i];
            }
            east[i] = seen;
        }
    }
    let mut seen = vec![f32::INFINITY; w];
    for (lines, out) in [
        (&mut (0..h) as &mut dyn Iterator<Item = usize>, north),
        (&mut (0..h).rev(), south),
    ] {
        seen.fill(f32::INFINITY);
        for y in lines {
            for (x, s) in seen.iter_mut().enumerate() {
                let i = y * w + x;
                if v[i].is_finite() {
                    *s = v[i];
                }
                out[i] = *s;
            }
        }
    }
    let mut values = v.clone();
    for (i, value) in values.iter_mut().enumerate() {
        if value.is_finite() {
            continue;
        }
        // West of the right image's left edge at the disparity of the surface east of it
        // (x < d), the right camera cannot see the pixel, and that surface is the only one
        // beside it: it goes on to the image's edge. (Above and below such a strip lie other
        // surfaces, whose vote would draw stripes down it.)
        let east = nearest[1][i]; // [west, east, north, south]
        if east.is_finite() && ((i % w) as f32) < east {
            *value = east;
            continue;
        }
        let mut found = [f32::INFINITY; 4];
        let mut n = 0;
        for d in nearest.iter().map(|m| m[i]).filter(|d| d.is_finite()) {
            found[n] = d;
            n += 1;
        }
        if n == 0 {
            continue;
        }
        found[..n].sort_by(f32::total_cmp);
        // The lower median: of two, the farther (the occluded background); of three or four, a
        // vote that one stray neighbour does not carry.
        *value = found[(n - 1) / 2];
    }
    DisparityMap {
        width: map.width,
        height: map.height,
        values,
    }
}

/// Pixels of connected pieces (4-neighbours within `step` of each other) smaller than
/// `smallest` pixels become unknown.
fn remove_speckles(values: &mut [f32], w: usize, h: usize, smallest: usize, step: f32) {
    let mut label = vec![u32::MAX; w * h];
    let mut stack = Vec::new();
    let mut piece = Vec::new();
    for start in 0..w * h {
        if !values[start].is_finite() || label[start] != u32::MAX {
            continue;
        }
        piece.clear();
        stack.push(start);
        label[start] = start as u32;
        while let Some(i) = stack.pop() {
            piece.push(i);
            let (x, y) = (i % w, i / w);
            let mut visit = |j: usize| {
                if label[j] == u32::MAX
                    && values[j].is_finite()
                    && (values[j] - values[i]).abs() <= step
                {
                    label[j] = start as u32;
                    stack.push(j);
                }
            };
            if x > 0 {
                visit(i - 1);
            }
            if x + 1 < w {
                visit(i + 1);
            }
            if y > 0 {
                visit(i - w);
            }
            if y + 1 < h {
                visit(i + w);
            }
        }
        if piece.len() < smallest {
            for &i in &piece {
                values[i] = f32::INFINITY;
            }
        }
    }
}

/// Gaps of at most `widest` unknown pixels between two known ones take the farther of them.
fn close_small_gaps(row: &mut [f32], widest: usize) {
    let mut last: Option<usize> = None;
    for x in 0..row.len() {
        if !row[x].is_finite() {
            continue;
        }
        if let Some(a) = last {
            if x - a > 1 && x - a - 1 <= widest {
                let v = row[a].min(row[x]);
                row[a + 1..x].fill(v);
            }
        }
        last = Some(x);
    }
}

/// The refined surfaces as a model, for the views a person looks at (issue 14; given the map
/// before any fill, so that only what the pixels confirmed is drawn): a vertex every
/// `step` pixels of `map` where its disparity is known, two triangles per grid square whose four
/// corners are known and lie within `step` pixels of disparity of each other (a disparity
/// gradient of 1, as the mold's covering cuts; steeper is a jump between surfaces, not a
/// surface). `camera` is the camera of the map's images.
pub fn surface_model(
    map: &DisparityMap,
    camera: &crate::rig::Camera,
    step: u32,
    frame: u64,
) -> crate::model::Model {
    use crate::outline::StereoVertex;
    let step = step.max(1);
    let (gw, gh) = (map.width.div_ceil(step), map.height.div_ceil(step));
    let mut index = vec![u32::MAX; (gw * gh) as usize];
    let mut stereo = Vec::new();
    for gy in 0..gh {
        for gx in 0..gw {
            let (x, y) = (
                (gx * step).min(map.width - 1),
                (gy * step).min(map.height - 1),
            );
            let d = map.get(x, y);
            if d.is_finite() {
                index[(gy * gw + gx) as usize] = stereo.len() as u32;
                stereo.push(StereoVertex {
                    line: y as f64,
                    column_left: x as f64,
                    disparity: d as f64,
                });
            }
        }
    }
    let mut polygons = Vec::new();
    for gy in 0..gh.saturating_sub(1) {
        for gx in 0..gw.saturating_sub(1) {
            let at = |dx: u32, dy: u32| index[((gy + dy) * gw + gx + dx) as usize];
            let corners = [at(0, 0), at(1, 0), at(1, 1), at(0, 1)];
            if corners.contains(&u32::MAX) {
                continue;
            }
            let d = corners.map(|c| stereo[c as usize].disparity);
            let spread = d.iter().copied().fold(f64::MIN, f64::max)
                - d.iter().copied().fold(f64::MAX, f64::min);
            if spread > step as f64 {
                continue;
            }
            let [a, b, c, e] = corners;
            polygons.push(crate::polygons::Polygon {
                ring: vec![a, e, c, b],
                triangles: vec![[a, e, c], [a, c, b]],
                steregion: u32::MAX,
            });
        }
    }
    let positions = stereo
        .iter()
        .map(|v| camera.robot_point(v.line, v.column_left, v.disparity))
        .collect();
    crate::model::Model {
        frame,
        width: map.width,
        height: map.height,
        stereo,
        positions,
        polygons,
        edges: Vec::new(),
        stats: Default::default(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn map(width: u32, height: u32, d: impl Fn(u32, u32) -> f32) -> DisparityMap {
        let values = (0..height)
            .flat_map(|y| (0..width).map(move |x| (x, y)))
            .map(|(x, y)| d(x, y))
            .collect();
        DisparityMap {
            width,
            height,
            values,
        }
    }

    #[test]
    fn the_census_is_the_clamped_7x7_comparison() {
        let (w, h) = (11i64, 9i64);
        let pixels: Vec<u8> = (0..w * h).map(|i| ((i * 97 + 13) % 251) as u8).collect();
        let image = GreyImage {
            width: w as u32,
            height: h as u32,
            pixels: pixels.clone(),
        };
        let at = |x: i64, y: i64| pixels[(y.clamp(0, h - 1) * w + x.clamp(0, w - 1)) as usize];
        let fast = census(&image);
        for y in 0..h {
            for x in 0..w {
                let mut bits = 0u64;
                let mut k = 0;
                for dy in -3..=3 {
                    for dx in -3..=3 {
                        if dx != 0 || dy != 0 {
                            bits |= ((at(x + dx, y + dy) < at(x, y)) as u64) << k;
                            k += 1;
                        }
                    }
                }
                assert_eq!(fast[(y * w + x) as usize], bits, "({x}, {y})");
            }
        }
    }

    #[test]
    fn the_carried_sums_are_the_box_sums() {
        // Random-looking signatures and bands: every pixel's result as summing each box afresh.
        let (w, h) = (37usize, 23usize);
        let mut state = 0x9e37_79b9_7f4a_7c15u64;
        let mut next = move || {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            state
        };
        let signatures = |bits: Vec<u64>| Signatures {
            bits,
            w: w as i64,
            h: h as i64,
        };
        let this = signatures((0..w * h).map(|_| next()).collect());
        let other = signatures((0..w * h).map(|_| next()).collect());
        let bands: Vec<Option<(i64, i64)>> = (0..w * h)
            .map(|_| {
                let lo = (next() % 11) as i64;
                (next() % 5 != 0).then_some((lo, lo + (next() % 5) as i64))
            })
            .collect();
        for sign in [-1i64, 1] {
            let fast = search((&this, &other), sign, |i| bands[i], 14);
            for y in 0..h as i64 {
                for x in 0..w as i64 {
                    let i = y as usize * w + x as usize;
                    let expected = bands[i].and_then(|(a, b)| {
                        let costs: Vec<Option<u32>> = (a..=b)
                            .map(|d| {
                                let mut sum = 0;
                                for xx in (x - 2).max(0)..=(x + 2).min(w as i64 - 1) {
                                    let xo = xx + sign * d;
                                    if xo < 0 || xo >= w as i64 {
                                        return None;
                                    }
                                    for yy in (y - 2).max(0)..=(y + 2).min(h as i64 - 1) {
                                        let k = yy as usize * w;
                                        sum += (this.bits[k + xx as usize]
                                            ^ other.bits[k + xo as usize])
                                            .count_ones();
                                    }
                                }
                                Some(sum)
                            })
                            .collect();
                        best(a, &costs)
                    });
                    let got = fast[i];
                    match expected {
                        Some(e) => assert_eq!(got, e, "({x}, {y}) sign {sign}"),
                        None => assert!(got.is_infinite(), "({x}, {y}) sign {sign}"),
                    }
                }
            }
        }
    }

    #[test]
    fn the_background_fills_a_gap_with_the_farther_side() {
        let m = map(6, 1, |x, _| match x {
            0 => 9.0,
            4 => 3.0,
            _ => f32::INFINITY,
        });
        assert_eq!(filled(&m).values, vec![9.0, 3.0, 3.0, 3.0, 3.0, 3.0]);
    }

    #[test]
    fn the_strip_the_right_camera_cannot_see_takes_the_surface_east_of_it() {
        // A far surface (1 px) along the top; below it a near one (5 px) from column 2 on. The
        // pixels west of it are beyond the right image's edge at 5 px: they take the near
        // surface, not the far one above them.
        let m = map(4, 3, |x, y| match (x, y) {
            (_, 0) => 1.0,
            (0 | 1, _) => f32::INFINITY,
            _ => 5.0,
        });
        let f = filled(&m);
        for y in 1..3 {
            assert_eq!((f.get(0, y), f.get(1, y)), (5.0, 5.0), "line {y}");
        }
    }

    #[test]
    fn a_hole_takes_the_lower_median_of_its_four_neighbours() {
        // A hole at (9, 1) of a 12×3 map (the right camera sees it): west 2, east 8, north 5,
        // south 6.
        let m = map(12, 3, |x, y| match (x, y) {
            (8, 1) => 2.0,
            (10, 1) => 8.0,
            (9, 0) => 5.0,
            (9, 2) => 6.0,
            _ => f32::INFINITY,
        });
        assert_eq!(filled(&m).get(9, 1), 5.0);
    }

    #[test]
    fn a_speckle_is_removed_and_a_surface_kept() {
        // A 2×2 piece at 9 px inside a 6×6 surface at 3 px: smaller than 5 pixels, it goes.
        let mut values: Vec<f32> = (0..36)
            .map(|i| {
                if [14, 15, 20, 21].contains(&i) {
                    9.0
                } else {
                    3.0
                }
            })
            .collect();
        remove_speckles(&mut values, 6, 6, 5, 1.0);
        assert!([14, 15, 20, 21].iter().all(|&i| values[i].is_infinite()));
        assert_eq!(values.iter().filter(|v| v.is_finite()).count(), 32);
    }

    #[test]
    fn surfaces_are_covered_and_jumps_are_not() {
        let camera = crate::rig::Rig::nominal(16).camera(16, 8);
        // A slanted plane on the west half, a step of 6 px to the east half.
        let m = map(
            16,
            8,
            |x, _| if x < 8 { 4.0 + 0.25 * x as f32 } else { 12.0 },
        );
        let model = surface_model(&m, &camera, 2, 0);
        assert_eq!(model.stereo.len(), 8 * 4);
        // 7 × 3 grid squares, of which the column across the step is not covered.
        assert_eq!(model.polygons.len(), 6 * 3);
        assert!(model.polygons.iter().all(|p| p.triangles.len() == 2));
    }

    #[test]
    fn a_pixel_is_found_within_its_band_and_checked() {
        // A textured pair shifted by 5 px; a surface of 4 px: the band (±2) holds 5.
        let (w, h) = (48u32, 24u32);
        let texture = |x: i64, y: i64| ((x * 37 + y * 11) % 23 * 11) as u8;
        let image = |shift: i64| GreyImage {
            width: w,
            height: h,
            pixels: (0..h as i64)
                .flat_map(|y| (0..w as i64).map(move |x| texture(x + shift, y)))
                .collect(),
        };
        let (left, right) = (image(0), image(5));
        let surface = map(w, h, |_, _| 4.0);
        let params = RefineParams {
            fill: Fill::None,
            ..RefineParams::default()
        };
        let refined = refine(&surface, 1, (&left, &right), 16, &params);
        let inner = refined.get(24, 12);
        assert!((inner - 5.0).abs() < 0.25, "{inner}");
        // Two threads give the same map.
        let two = RefineParams {
            threads: 2,
            ..params
        };
        let again = refine(&surface, 1, (&left, &right), 16, &two);
        assert_eq!(
            refined
                .values
                .iter()
                .map(|v| v.to_bits())
                .collect::<Vec<_>>(),
            again.values.iter().map(|v| v.to_bits()).collect::<Vec<_>>()
        );
    }
}
