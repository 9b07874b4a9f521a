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
    /// Threads: with two or more, the left and right images' census run side by side, and the
    /// searches share out the tiles' lines (the same result; issue 15).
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
/// (clamped at the edges) is darker than it. Made a byte (eight neighbours) at a time over a
/// whole line of an edge-replicated copy, so that the comparisons run as vectors.
fn census(image: &GreyImage, padded: &mut Vec<u8>, out: &mut Vec<u64>) {
    let (w, h) = (image.width as usize, image.height as usize);
    // (Every signature is written below, its first byte first.)
    out.resize(w * h, 0);
    if w == 0 || h == 0 {
        return;
    }
    let r = CENSUS_RADIUS as usize;
    const { assert!(((2 * CENSUS_RADIUS + 1) * (2 * CENSUS_RADIUS + 1) - 1) % 8 == 0) };
    let pw = w + 2 * r;
    // (Every byte is written below.)
    padded.resize(pw * (h + 2 * r), 0);
    for (py, line) in padded.chunks_exact_mut(pw).enumerate() {
        let row = &image.pixels[py.saturating_sub(r).min(h - 1) * w..][..w];
        line[..r].fill(row[0]);
        line[r..r + w].copy_from_slice(row);
        line[r + w..].fill(row[w - 1]);
    }
    // The neighbours in the signature's bit order, eight to a byte of comparisons.
    let offsets: Vec<usize> = (0..=2 * r)
        .flat_map(|dy| (0..=2 * r).map(move |dx| (dx, dy)))
        .filter(|&(dx, dy)| dx != r || dy != r)
        .map(|(dx, dy)| dy * pw + dx)
        .collect();
    let mut byte = vec![0u8; w];
    for (y, bits) in out.chunks_exact_mut(w).enumerate() {
        let centre = &padded[(y + r) * pw + r..][..w];
        for (g, group) in offsets.chunks_exact(8).enumerate() {
            // The byte's eight neighbours in one pass, so that it is written once.
            let n = |j: usize| &padded[y * pw + group[j]..][..w];
            let lines = byte
                .iter_mut()
                .zip(centre)
                .zip(n(0))
                .zip(n(1))
                .zip(n(2))
                .zip(n(3));
            let lines = lines.zip(n(4)).zip(n(5)).zip(n(6)).zip(n(7));
            lines.for_each(
                |(((((((((b, &c), &n0), &n1), &n2), &n3), &n4), &n5), &n6), &n7)| {
                    *b = [n0, n1, n2, n3, n4, n5, n6, n7]
                        .iter()
                        .enumerate()
                        .fold(0u8, |v, (j, &n)| v | ((n < c) as u8) << j)
                },
            );
            if g == 0 {
                bits.iter_mut().zip(&byte).for_each(|(b, &v)| *b = v as u64);
            } else {
                bits.iter_mut()
                    .zip(&byte)
                    .for_each(|(b, &v)| *b |= (v as u64) << (8 * g));
            }
        }
    }
}

/// One image's census and size, for costs against the other.
struct Signatures<'a> {
    bits: &'a [u64],
    w: i64,
    h: i64,
}

/// The side of the left search's tiles, in pixels. Each tile is scored densely over the union
/// of its pixels' bands: within a surface that union is a few disparities wider than one band,
/// and the costs are then sums of whole arrays, which run as vectors.
const TILE: usize = 16;

/// A scored tile of the left image: the box cost of each of its pixels (line by line, `w`
/// wide) at each disparity of [`lo`, `hi`], lane `hi − d`; none when `lo > hi`.
#[derive(Default)]
struct Tile {
    lo: usize,
    hi: usize,
    w: usize,
    boxes: Vec<u16>,
}

impl Tile {
    /// The box cost of the tile's pixel (`x`, `y`) (within the tile) at `d`, if scored.
    #[inline]
    fn cost(&self, x: usize, y: usize, d: usize) -> Option<u16> {
        if self.lo <= d && d <= self.hi {
            let lanes = self.hi - self.lo + 1;
            self.boxes
                .get((y * self.w + x) * lanes + self.hi - d)
                .copied()
        } else {
            None
        }
    }
}

/// A pixel's band of disparities, lo..=hi; empty (lo > hi) where it has none.
type Band = (u32, u32);

/// What a tile's scoring works in, kept from tile to tile.
#[derive(Default)]
struct Scratch {
    distances: Vec<u16>,
    columns: Vec<u16>,
}

/// The best disparity of each pixel of the left and of the right image within its band (a
/// left pixel x at disparity d pairs with right pixel x − d), to a fraction of a pixel; +inf
/// where it has none. The bands are given per pixel of each image, empty (lo > hi) where it
/// has none. With `threads` > 1 the tiles' lines are shared out (the same result).
///
/// The left image is scored tile by tile (see [`score_tile`]). A right pixel's box at d is the
/// left box at x + d, the same five column pairs, wherever neither box is clipped by an
/// image's edge: it is read from the left tiles where they scored that disparity, and summed
/// afresh elsewhere (near the edges, and where the two images' bands part, as in occlusions).
fn searches(
    (left, right): (&Signatures, &Signatures),
    (left_bands, right_bands): (&[Band], &[Band]),
    max_disparity: u32,
    threads: usize,
    (d_left, d_right): (&mut Vec<f32>, &mut Vec<f32>),
) {
    let (w, h) = (left.w as usize, left.h as usize);
    for found in [&mut *d_left, &mut *d_right] {
        found.clear();
        found.resize(w * h, f32::INFINITY);
    }
    if w == 0 || h == 0 {
        return;
    }
    let rows = h.div_ceil(TILE);
    let share = rows.div_ceil(threads.clamp(1, rows));
    let work = |first: usize, (out_left, out_right): (&mut [f32], &mut [f32])| {
        let mut scratch = Scratch::default();
        let mut tiles: Vec<Tile> = (0..w.div_ceil(TILE)).map(|_| Tile::default()).collect();
        let lines = TILE * w;
        for (k, (out_left, out_right)) in out_left
            .chunks_mut(lines)
            .zip(out_right.chunks_mut(lines))
            .enumerate()
        {
            let ty = (first + k) * TILE;
            let search = Search {
                images: (left, right),
                bands: (left_bands, right_bands),
                disparities: (max_disparity as usize).min(w - 1) + 1,
            };
            for (t, tile) in tiles.iter_mut().enumerate() {
                search.score_tile((t * TILE, ty), tile, &mut scratch, out_left);
            }
            search.right_lines(ty, &tiles, out_right);
        }
    };
    let lines = share * TILE * w;
    std::thread::scope(|scope| {
        let mut parts = d_left.chunks_mut(lines).zip(d_right.chunks_mut(lines));
        let mine = parts.next();
        let helpers: Vec<_> = parts
            .enumerate()
            .map(|(k, part)| scope.spawn(move || work((k + 1) * share, part)))
            .collect();
        if let Some(part) = mine {
            work(0, part);
        }
        for helper in helpers {
            helper
                .join()
                .unwrap_or_else(|e| std::panic::resume_unwind(e));
        }
    });
}

/// One pair's searches: the census signatures, the bands, and how many disparities the images
/// allow (a disparity of the image's width or more leaves the other image everywhere).
struct Search<'a> {
    images: (&'a Signatures<'a>, &'a Signatures<'a>),
    bands: (&'a [Band], &'a [Band]),
    disparities: usize,
}

impl Search<'_> {
    /// Scores the left tile at (`tx`, `ty`) into `tile`, and writes its pixels' best
    /// disparities into `out` (the lines of the tile's row).
    ///
    /// Over the union of the tile's bands: the Hamming distances of every pixel its boxes
    /// reach (columns beyond the image's edges zeros, so that a box clipped by an edge is the
    /// sum of what is left); then line by line the sums of each column's box lines (rolled down
    /// the tile: less the line that leaves the box, plus the line that enters) and the sums of
    /// five columns. The same integers as summing each box afresh.
    fn score_tile(
        &self,
        (tx, ty): (usize, usize),
        tile: &mut Tile,
        scratch: &mut Scratch,
        out: &mut [f32],
    ) {
        let (this, other) = self.images;
        let (w, h) = (this.w as usize, this.h as usize);
        let band = self.bands.0;
        let r = BOX_RADIUS as usize;
        let (y1, x1) = ((ty + TILE).min(h), (tx + TILE).min(w));
        let (mut lo, mut hi) = (usize::MAX, 0);
        for y in ty..y1 {
            for &(a, b) in &band[y * w + tx..y * w + x1] {
                if a <= b {
                    lo = lo.min(a as usize);
                    hi = hi.max(b as usize);
                }
            }
        }
        // (A band wholly beyond the largest disparity has no costs, so no disparity.)
        hi = hi.min(self.disparities - 1);
        (tile.lo, tile.hi, tile.w) = (lo, hi, x1 - tx);
        if lo > hi {
            return;
        }
        let nd = hi - lo + 1;
        // The lines the tile's boxes reach, and its columns with r more either side: padded
        // column j is the image's column tx + j − r. Lane k is disparity hi − k, so that lane
        // k's partner is column xx − hi + k: a column's partners are consecutive.
        let (ly0, ly1) = (ty.saturating_sub(r), (y1 + r).min(h));
        let tw = x1 - tx;
        let stride = (tw + 2 * r) * nd;
        let distances = &mut scratch.distances;
        distances.resize(distances.len().max((ly1 - ly0) * stride), 0);
        for (yy, line) in (ly0..ly1).zip(distances.chunks_exact_mut(stride)) {
            let (row_this, row_other) = (&this.bits[yy * w..][..w], &other.bits[yy * w..][..w]);
            for (j, at) in line.chunks_exact_mut(nd).enumerate() {
                let xx = (tx + j).wrapping_sub(r);
                // Beyond the image's edge, or the lanes whose partner lies west of the other
                // image (their boxes have no cost, so they are never read): zeros.
                let k0 = if xx < w {
                    hi.saturating_sub(xx).min(nd)
                } else {
                    nd
                };
                if k0 > 0 {
                    at[..k0].fill(0);
                }
                if k0 == nd {
                    continue;
                }
                let t = row_this[xx];
                let partners = &row_other[xx + k0 - hi..][..nd - k0];
                // (Four at a time: the loop's own work is most of a distance's.)
                let (at, partners) = (&mut at[k0..], partners);
                let mut quads = at.chunks_exact_mut(4).zip(partners.chunks_exact(4));
                for (o, q) in quads.by_ref() {
                    o[0] = (t ^ q[0]).count_ones() as u16;
                    o[1] = (t ^ q[1]).count_ones() as u16;
                    o[2] = (t ^ q[2]).count_ones() as u16;
                    o[3] = (t ^ q[3]).count_ones() as u16;
                }
                let done = at.len() / 4 * 4;
                for (o, &q) in at[done..].iter_mut().zip(&partners[done..]) {
                    *o = (t ^ q).count_ones() as u16;
                }
            }
        }
        let distances = &scratch.distances;
        let line = |yy: usize| &distances[(yy - ly0) * stride..][..stride];
        let columns = &mut scratch.columns;
        columns.clear();
        columns.resize(stride, 0);
        tile.boxes.resize((y1 - ty) * tw * nd, 0);
        for (y, boxes) in (ty..y1).zip(tile.boxes.chunks_exact_mut(tw * nd)) {
            if y == ty {
                for yy in y.saturating_sub(r)..=(y + r).min(h - 1) {
                    add(columns, line(yy));
                }
            } else {
                if y > r {
                    let leaving = line(y - r - 1);
                    columns.iter_mut().zip(leaving).for_each(|(c, &v)| *c -= v);
                }
                if y + r < h {
                    add(columns, line(y + r));
                }
            }
            // The box of the tile's column i is padded columns i..=i + 2r.
            boxes.copy_from_slice(&columns[..tw * nd]);
            for j in 1..=2 * r {
                add(boxes, &columns[j * nd..][..tw * nd]);
            }
            for (x, at) in (tx..x1).zip(boxes.chunks_exact(nd)) {
                let (a, b) = (band[y * w + x].0 as usize, band[y * w + x].1 as usize);
                if a > b {
                    continue;
                }
                // The disparities whose box stays within the other image.
                let inside = x.saturating_sub(r).min(self.disparities - 1);
                let cost = |k: usize| {
                    let d = a + k;
                    if d <= inside {
                        at[hi - d] as u32
                    } else {
                        NO_COST
                    }
                };
                if let Some(d) = best_in(a, b - a + 1, cost) {
                    out[(y - ty) * w + x] = d;
                }
            }
        }
    }

    /// The right image's pixels of the lines of the tile row at `ty`, whose left `tiles` are
    /// scored, into `out` (those lines).
    fn right_lines(&self, ty: usize, tiles: &[Tile], out: &mut [f32]) {
        let (left, right) = self.images;
        let (w, h) = (left.w as usize, left.h as usize);
        let r = BOX_RADIUS as usize;
        for y in ty..(ty + TILE).min(h) {
            let lines = y.saturating_sub(r)..=(y + r).min(h - 1);
            for xr in 0..w {
                let (a, b) = (
                    self.bands.1[y * w + xr].0 as usize,
                    self.bands.1[y * w + xr].1 as usize,
                );
                if a > b {
                    continue;
                }
                let (bx0, bx1) = (xr.saturating_sub(r), (xr + r).min(w - 1));
                // The disparities whose box stays within the left image.
                let inside = (w - 1 - bx1).min(self.disparities - 1);
                // Not clipped by an edge: the left box at xr + d is the same.
                let interior = xr >= r && xr + r < w;
                // Mostly the band's left boxes lie in one tile that scored them all: along the
                // band, one pixel east and one disparity more, `lanes − 1` costs on.
                let (t, x0) = ((xr + a) / TILE, (xr + a) % TILE);
                let tile = &tiles[t];
                if interior && b <= inside && x0 + (b - a) < TILE && tile.lo <= a && b <= tile.hi {
                    let lanes = tile.hi - tile.lo + 1;
                    let first = ((y - ty) * tile.w + x0) * lanes + tile.hi - a;
                    let cost = |k: usize| tile.boxes[first + k * (lanes - 1)] as u32;
                    if let Some(d) = best_in(a, b - a + 1, cost) {
                        out[(y - ty) * w + xr] = d;
                    }
                    continue;
                }
                let cost = |k: usize| {
                    let d = a + k;
                    if d > inside {
                        NO_COST
                    } else {
                        let x = xr + d;
                        match tiles[x / TILE].cost(x % TILE, y - ty, d) {
                            Some(c) if interior => c as u32,
                            _ => lines
                                .clone()
                                .map(|yy| {
                                    let (rr, ll) = (&right.bits[yy * w..], &left.bits[yy * w..]);
                                    (bx0..=bx1)
                                        .map(|xx| (rr[xx] ^ ll[xx + d]).count_ones())
                                        .sum::<u32>()
                                })
                                .sum(),
                        }
                    }
                };
                if let Some(d) = best_in(a, b - a + 1, cost) {
                    out[(y - ty) * w + xr] = d;
                }
            }
        }
    }
}

/// `sums` plus `v`, element by element.
fn add(sums: &mut [u16], v: &[u16]) {
    sums.iter_mut().zip(v).for_each(|(s, &v)| *s += v);
}

/// A disparity whose box leaves the other image.
const NO_COST: u32 = u32::MAX;

/// The best disparity of the band of `n` disparities from `lo`, the k-th's cost being
/// `cost(k)` ([`NO_COST`] where the box leaves the other image), to a fraction of a pixel (see
/// [`best`]).
#[inline]
fn best_in(lo: usize, n: usize, cost: impl Fn(usize) -> u32) -> Option<f32> {
    let (mut k, mut least, mut most) = (usize::MAX, NO_COST, 0);
    for j in 0..n {
        let c = cost(j);
        if c < least {
            (k, least) = (j, c);
        }
        if c != NO_COST {
            most = most.max(c);
        }
    }
    if k == usize::MAX || (n > 1 && least == most) {
        return None;
    }
    let near = |j: usize| (j < n).then(|| cost(j)).filter(|&c| c != NO_COST);
    let fraction = match (k.checked_sub(1).and_then(near), near(k + 1)) {
        (Some(a), Some(b)) => {
            let (a, b, c) = (a as f32, b as f32, least as f32);
            let curvature = a - 2.0 * c + b;
            if curvature > 0.0 {
                ((a - b) / (2.0 * curvature)).clamp(-0.5, 0.5)
            } else {
                0.0
            }
        }
        _ => 0.0,
    };
    Some((lo + k) as f32 + fraction)
}

/// The best disparity of a band starting at `lo`, given its `costs` ([`NO_COST`] where the box
/// leaves the other image), to a fraction of a pixel: the first of the least, placed by the
/// parabola through its neighbours' costs; none where every disparity of the band costs the
/// same (a textureless patch: no evidence).
#[cfg(test)]
fn best(lo: usize, costs: &[u32]) -> Option<f32> {
    best_in(lo, costs.len(), |k| costs[k])
}

/// The map `surface` of block-`block` images carried to the images' own `w`×`h` (its
/// disparities times the block): each fused pixel stands for a k×k block, bilinear between the
/// fused pixels' centres where all four are known and within a pixel of each other (not across
/// a jump between surfaces), the fused pixel's own value elsewhere.
pub fn carried(surface: &DisparityMap, block: u32, w: u32, h: u32) -> DisparityMap {
    let mut values = Vec::new();
    carried_into(surface, block, (w, h), &mut values, 1);
    DisparityMap {
        width: w,
        height: h,
        values,
    }
}

/// [`carried`], into `s_left`, its lines shared out among `threads`.
fn carried_into(
    surface: &DisparityMap,
    block: u32,
    (w, h): (u32, u32),
    s_left: &mut Vec<f32>,
    threads: usize,
) {
    let k = block.max(1);
    let (w, h) = (w as usize, h as usize);
    s_left.clear();
    s_left.resize(w * h, f32::INFINITY);
    let (sw, sh) = (surface.width as usize, surface.height as usize);
    if sw == 0 || sh == 0 {
        return;
    }
    // Per column (and likewise per line): its fused pixel, the two fused pixels whose centres
    // it lies between (clamped at the edges), and how far along; made once, not per pixel.
    let place = |x: usize, n: usize| {
        let fx = (x as f32 + 0.5) / k as f32 - 0.5;
        let x0 = fx.floor() as i64;
        let clamp = |x: i64| x.clamp(0, n as i64 - 1) as usize;
        let own = (x / k as usize).min(n - 1);
        (own, clamp(x0), clamp(x0 + 1), fx - x0 as f32)
    };
    let columns: Vec<_> = (0..w).map(|x| place(x, sw)).collect();
    let values = &surface.values;
    by_lines(s_left, w, threads, |first, lines| {
        for (y, out) in (first..).zip(lines.chunks_exact_mut(w)) {
            carry_line(out, place(y, sh), &columns, (values, sw), k);
        }
    });
}

/// One line of [`carried`]: `out`, given its place among the fused lines and each column's.
fn carry_line(
    out: &mut [f32],
    (sy, y0, y1, ty): (usize, usize, usize, f32),
    columns: &[(usize, usize, usize, f32)],
    (values, sw): (&[f32], usize),
    k: u32,
) {
    let (own, above, below) = (
        &values[sy * sw..][..sw],
        &values[y0 * sw..][..sw],
        &values[y1 * sw..][..sw],
    );
    for (o, &(sx, x0, x1, tx)) in out.iter_mut().zip(columns) {
        let d = own[sx];
        if !d.is_finite() {
            continue;
        }
        // Between the fused pixels' centres, bilinearly where all four are known.
        let q = [above[x0], above[x1], below[x0], below[x1]];
        // (Not across a jump: a neighbour more than a pixel away is another surface.)
        let v = if q.iter().all(|v| v.is_finite() && (v - d).abs() <= 1.0) {
            (q[0] * (1.0 - tx) + q[1] * tx) * (1.0 - ty) + (q[2] * (1.0 - tx) + q[3] * tx) * ty
        } else {
            d
        };
        *o = v * k as f32;
    }
}

/// The mold's map `surface` (the fused images' size, their pixels as units) refined on the
/// input `images` (`block` times larger), each disparity within `max_disparity` (pixels of the
/// input images). Returns the refined map at the images' size. (One refinement; a run of
/// frames keeps a [`Refiner`].)
pub fn refine(
    surface: &DisparityMap,
    block: u32,
    images: (&GreyImage, &GreyImage),
    max_disparity: u32,
    params: &RefineParams,
) -> DisparityMap {
    Refiner::default().refine(surface, block, images, max_disparity, params)
}

/// `map` with its unknown pixels filled from the background (see [`Fill`]).
pub fn filled(map: &DisparityMap) -> DisparityMap {
    Refiner::default().filled(map)
}

/// The per-pixel step's working arrays, kept from one frame to the next. Made afresh for each
/// frame, a full-size frame's dozen arrays are pages the kernel must find and clear every time:
/// on Cones that cost a fifth of the step (ARCHITECTURE.md, session 16).
#[derive(Default)]
pub struct Refiner {
    surfaces: [Vec<f32>; 2],
    padded: [Vec<u8>; 2],
    signatures: [Vec<u64>; 2],
    bands: [Vec<Band>; 2],
    found: [Vec<f32>; 2],
    runs: Vec<(usize, usize)>,
    parents: Vec<u32>,
    above: Vec<u32>,
    south: Vec<f32>,
    lines: Vec<f32>,
}

impl Refiner {
    /// See [`refine`].
    pub fn refine(
        &mut self,
        surface: &DisparityMap,
        block: u32,
        (left, right): (&GreyImage, &GreyImage),
        max_disparity: u32,
        params: &RefineParams,
    ) -> DisparityMap {
        let (w, h) = (left.width, left.height);
        let [s_left, s_right] = &mut self.surfaces;
        let threads = params.threads;
        carried_into(surface, block, (w, h), s_left, threads);
        // The right image's surface: each left pixel moved by its disparity, nearer winning.
        // (Unknown is −inf while the nearer is taken, so that it is a plain max; +inf after.)
        s_right.clear();
        s_right.resize((w * h) as usize, f32::NEG_INFINITY);
        let w_ = w as usize;
        let s_left = &*s_left;
        by_lines(s_right, w_, threads, |first, lines| {
            let from = s_left[first * w_..].chunks_exact(w_);
            for (from, to) in from.zip(lines.chunks_exact_mut(w_)) {
                for (x, &d) in from.iter().enumerate() {
                    let xr = (x as f32 - d).round();
                    // (xr is NaN or −inf where d is unknown.)
                    if xr >= 0.0 {
                        let v = &mut to[xr as usize];
                        *v = v.max(d);
                    }
                }
                close_small_gaps(to, 2);
            }
        });
        let parallel = params.threads > 1;
        let ([pl, pr], [cl, cr]) = (&mut self.padded, &mut self.signatures);
        both(parallel, || census(left, pl, cl), || census(right, pr, cr));
        let sig = |bits| Signatures {
            bits,
            w: w as i64,
            h: h as i64,
        };
        let (cl, cr) = (sig(cl), sig(cr));
        // Each pixel's band; empty (lo > hi) where it has none.
        // (Through i32, which runs as vectors: a band lies within 0..=max_disparity.)
        let (half, most) = (params.band, max_disparity.min(i32::MAX as u32) as f32);
        let [left_bands, right_bands] = &mut self.bands;
        for (bands, surface) in [(&mut *left_bands, s_left), (&mut *right_bands, &*s_right)] {
            bands.resize(surface.len(), (1, 0));
            by_lines(bands, w_, threads, |first, lines| {
                for (band, &s) in lines.iter_mut().zip(&surface[first * w_..]) {
                    let lo = (s - half).ceil().max(0.0);
                    let hi = (s + half).floor().min(most);
                    *band = if s.is_finite() && lo <= hi {
                        (lo as i32 as u32, hi as i32 as u32)
                    } else {
                        (1, 0)
                    };
                }
            });
        }
        let [d_left, d_right] = &mut self.found;
        searches(
            (&cl, &cr),
            (left_bands, right_bands),
            max_disparity,
            params.threads,
            (d_left, d_right),
        );
        // The check: each left pixel's disparity kept where the right pixel it lands on
        // (rounded) found one within `check` of it.
        let mut values = vec![f32::INFINITY; (w * h) as usize];
        let (d_left, d_right) = (&*d_left, &*d_right);
        by_lines(&mut values, w_, threads, |first, lines| {
            for (y, line) in (first..).zip(lines.chunks_exact_mut(w_)) {
                let (from, to) = (&d_left[y * w_..][..w_], &d_right[y * w_..][..w_]);
                for (x, (value, &d)) in line.iter_mut().zip(from).enumerate() {
                    if !d.is_finite() {
                        continue;
                    }
                    let xr = (x as f32 - d).round();
                    if xr < 0.0 {
                        continue;
                    }
                    let e = to[xr as usize];
                    if e.is_finite() && (d - e).abs() <= params.check {
                        *value = d;
                    }
                }
            }
        });
        // Speckles: pieces too small to be a surface a robot would care about, and mostly wrong
        // (a scatter of pixels whose band's best happened to agree), are unknown, to be filled.
        let smallest = ((w as f64 * h as f64) * params.speckle_share).round() as usize;
        let buffers = (&mut self.runs, &mut self.parents, &mut self.above);
        remove_speckles(
            &mut values,
            (w as usize, h as usize),
            smallest,
            params.check,
            buffers,
        );
        let checked = DisparityMap {
            width: w,
            height: h,
            values,
        };
        match params.fill {
            Fill::None => checked,
            Fill::Background => self.filled(&checked),
        }
    }

    /// See [`filled`].
    pub fn filled(&mut self, map: &DisparityMap) -> DisparityMap {
        filled_with(map, &mut self.south, &mut self.lines)
    }
}

/// `f(first line, lines)` over the lines (of `w`) of `data`, shared out among `threads` in
/// bands of whole lines: each line is made by one call, so the result is the same however
/// many.
fn by_lines<T: Send>(data: &mut [T], w: usize, threads: usize, f: impl Fn(usize, &mut [T]) + Sync) {
    let h = data.len() / w.max(1);
    let threads = threads.clamp(1, h.max(1));
    if threads == 1 {
        return f(0, data);
    }
    let lines = h.div_ceil(threads);
    std::thread::scope(|scope| {
        let f = &f;
        let mut parts = data.chunks_mut(lines * w).enumerate();
        let mine = parts.next();
        for (k, part) in parts {
            scope.spawn(move || f(k * lines, part));
        }
        if let Some((_, part)) = mine {
            f(0, part);
        }
    });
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

/// [`filled`], with the south sweep made in `south` and a line of the east and north ones in
/// `lines`.
fn filled_with(map: &DisparityMap, south: &mut Vec<f32>, lines: &mut Vec<f32>) -> DisparityMap {
    let (w, h) = (map.width as usize, map.height as usize);
    let v = &map.values;
    // The nearest known disparity in each of the four directions: south by a sweep up the
    // image (carrying a line of what each column saw last, every pixel written), then line by
    // line down it east by a sweep along the line, and west and north as they come.
    south.resize(w * h, f32::INFINITY);
    lines.clear();
    lines.resize(3 * w, f32::INFINITY);
    let (east, rest) = lines.split_at_mut(w);
    let (north, west) = rest.split_at_mut(w);
    for y in (0..h).rev() {
        let (line, out) = (&v[y * w..][..w], &mut south[y * w..][..w]);
        for ((s, &d), o) in north.iter_mut().zip(line).zip(out) {
            if d.is_finite() {
                *s = d;
            }
            *o = *s;
        }
    }
    north.fill(f32::INFINITY);
    west.fill(f32::INFINITY);
    let mut values = v.clone();
    for (y, filled) in values.chunks_exact_mut(w).enumerate() {
        let line = &v[y * w..][..w];
        let mut seen = f32::INFINITY;
        for (e, &d) in east.iter_mut().zip(line).rev() {
            *e = seen;
            if d.is_finite() {
                seen = d;
            }
        }
        seen = f32::INFINITY;
        for (o, &d) in west.iter_mut().zip(line) {
            *o = seen;
            if d.is_finite() {
                seen = d;
            }
        }
        // (Without a branch per pixel, whether known or not: it runs as vectors.)
        let south = &south[y * w..][..w];
        for x in 0..w {
            let (d, west, east, up, down) = (line[x], west[x], east[x], north[x], south[x]);
            // West of the right image's left edge at the disparity of the surface east of it
            // (x < d), the right camera cannot see the pixel, and that surface is the only one
            // beside it: it goes on to the image's edge. (Above and below such a strip lie
            // other surfaces, whose vote would draw stripes down it.)
            let strip = east.is_finite() && (x as f32) < east;
            // The lower median of the known ones among the four (the unknown, +inf, sort
            // last): of one or two the least, the farther (the occluded background); of three
            // or four the second, a vote that one stray neighbour does not carry.
            let (a, b) = (west.min(east), west.max(east));
            let (c, e) = (up.min(down), up.max(down));
            let (least, second) = (a.min(c), a.max(c).min(b.min(e)));
            let known = [west, east, up, down]
                .iter()
                .filter(|d| d.is_finite())
                .count();
            let fill = if strip {
                east
            } else if known >= 3 {
                second
            } else {
                least
            };
            let here = d.is_finite();
            north[x] = if here { d } else { up };
            filled[x] = if here { d } else { fill };
        }
    }
    DisparityMap {
        width: map.width,
        height: map.height,
        values,
    }
}

/// Pixels of connected pieces (4-neighbours within `step` of each other) smaller than
/// `smallest` pixels become unknown.
///
/// By runs, in one sweep down the image: a run is a line's stretch of known pixels each within
/// `step` of the one before; it joins (union-find) each run above it that it touches within
/// `step`. The pieces are then their runs' sets, and a piece's size the sum of its runs'
/// lengths: the pieces a flood fill would find, read in order rather than at random.
fn remove_speckles(
    values: &mut [f32],
    (w, h): (usize, usize),
    smallest: usize,
    step: f32,
    (runs, parents, above): (&mut Vec<(usize, usize)>, &mut Vec<u32>, &mut Vec<u32>),
) {
    fn root(parents: &mut [u32], mut r: u32) -> u32 {
        while parents[r as usize] != r {
            let up = parents[parents[r as usize] as usize];
            parents[r as usize] = up;
            r = up;
        }
        r
    }
    runs.clear();
    parents.clear();
    above.clear();
    above.resize(2 * w, u32::MAX);
    let (above, here) = above.split_at_mut(w);
    let near = |a: f32, b: f32| (a - b).abs() <= step;
    for y in 0..h {
        let line = &values[y * w..][..w];
        let previous = y.checked_sub(1).map(|p| &values[p * w..][..w]);
        let mut joined = (u32::MAX, u32::MAX);
        for x in 0..w {
            let d = line[x];
            if !d.is_finite() {
                here[x] = u32::MAX;
                continue;
            }
            // The run of the pixel west, or a new one.
            let run = if x > 0 && here[x - 1] != u32::MAX && near(d, line[x - 1]) {
                let run = here[x - 1];
                runs[run as usize].1 += 1;
                run
            } else {
                let run = runs.len() as u32;
                runs.push((y * w + x, 1));
                parents.push(run);
                run
            };
            here[x] = run;
            // Joined to the run above where this pixel touches it (once per pair of runs).
            if let Some(previous) = previous {
                let up = above[x];
                if up != u32::MAX && joined != (run, up) && near(d, previous[x]) {
                    joined = (run, up);
                    let (a, b) = (root(parents, run), root(parents, up));
                    if a != b {
                        parents[a.max(b) as usize] = a.min(b);
                    }
                }
            }
        }
        above.copy_from_slice(here);
    }
    // Each piece's size at its root, then the small pieces' runs made unknown.
    let mut sizes = vec![0usize; runs.len()];
    for (r, &(_, len)) in runs.iter().enumerate() {
        sizes[root(parents, r as u32) as usize] += len;
    }
    for (r, &(start, len)) in runs.iter().enumerate() {
        if sizes[root(parents, r as u32) as usize] < smallest {
            values[start..start + len].fill(f32::INFINITY);
        }
    }
}

/// Gaps of at most `widest` unknown pixels between two known ones take the farther of them;
/// the unknown ones left are +inf.
fn close_small_gaps(row: &mut [f32], widest: usize) {
    let mut last: Option<usize> = None;
    for x in 0..row.len() {
        if !row[x].is_finite() {
            row[x] = f32::INFINITY;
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
        let mut fast = Vec::new();
        census(&image, &mut Vec::new(), &mut fast);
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
    fn the_tiled_and_shared_sums_are_the_box_sums() {
        // Random-looking signatures and bands: every pixel's result as summing each box afresh,
        // on one thread and on three.
        let (w, h) = (37usize, 39usize);
        let mut state = 0x9e37_79b9_7f4a_7c15u64;
        let mut next = move || {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            state
        };
        let (left_bits, right_bits): (Vec<u64>, Vec<u64>) =
            (0..w * h).map(|_| (next(), next())).unzip();
        let (left, right) = [&left_bits, &right_bits]
            .map(|bits| Signatures {
                bits,
                w: w as i64,
                h: h as i64,
            })
            .into();
        let mut bands = || -> Vec<Band> {
            (0..w * h)
                .map(|_| {
                    let lo = (next() % 11) as u32;
                    let hi = lo + (next() % 5) as u32;
                    if next() % 5 != 0 {
                        (lo, hi)
                    } else {
                        (1, 0)
                    }
                })
                .collect()
        };
        let left_bands = bands();
        // The right bands: half the left ones moved by their disparity (so that the left
        // tiles' boxes serve them), half random.
        let mut right_bands = bands();
        for y in 0..h {
            for x in 0..w {
                let (a, b) = left_bands[y * w + x];
                if a <= b && x >= a as usize && next() % 2 == 0 {
                    right_bands[y * w + x - a as usize] = (a, b);
                }
            }
        }
        for threads in [1, 3] {
            let (mut d_left, mut d_right) = (Vec::new(), Vec::new());
            let found = (&mut d_left, &mut d_right);
            searches(
                (&left, &right),
                (&left_bands, &right_bands),
                14,
                threads,
                found,
            );
            for (this, other, sign, bands, found) in [
                (&left, &right, -1i64, &left_bands, &d_left),
                (&right, &left, 1, &right_bands, &d_right),
            ] {
                for y in 0..h as i64 {
                    for x in 0..w as i64 {
                        let i = y as usize * w + x as usize;
                        let (a, b) = bands[i];
                        let costs: Vec<u32> = (a..=b)
                            .map(|d| {
                                let mut sum = 0;
                                for xx in (x - 2).max(0)..=(x + 2).min(w as i64 - 1) {
                                    let xo = xx + sign * d as i64;
                                    if xo < 0 || xo >= w as i64 {
                                        return NO_COST;
                                    }
                                    for yy in (y - 2).max(0)..=(y + 2).min(h as i64 - 1) {
                                        let k = yy as usize * w;
                                        sum += (this.bits[k + xx as usize]
                                            ^ other.bits[k + xo as usize])
                                            .count_ones();
                                    }
                                }
                                sum
                            })
                            .collect();
                        let expected = if a <= b {
                            best(a as usize, &costs)
                        } else {
                            None
                        };
                        let got = found[i];
                        match expected {
                            Some(e) => assert_eq!(got, e, "({x}, {y}) sign {sign}"),
                            None => assert!(got.is_infinite(), "({x}, {y}) sign {sign}"),
                        }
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
        let buffers = (&mut Vec::new(), &mut Vec::new(), &mut Vec::new());
        remove_speckles(&mut values, (6, 6), 5, 1.0, buffers);
        assert!([14, 15, 20, 21].iter().all(|&i| values[i].is_infinite()));
        assert_eq!(values.iter().filter(|v| v.is_finite()).count(), 32);
    }

    #[test]
    fn the_pieces_by_runs_are_the_flooded_ones() {
        // Random maps of a few levels with holes (U-shapes, spirals and joins from below
        // among them): the pixels kept are those a flood fill keeps.
        let (w, h) = (23usize, 19usize);
        let mut state = 0x2545_f491_4f6c_dd1du64;
        let mut next = move || {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            state
        };
        for smallest in [2, 5, 12, 40] {
            let values: Vec<f32> = (0..w * h)
                .map(|_| match next() % 5 {
                    0 => f32::INFINITY,
                    k => k as f32 * 0.8,
                })
                .collect();
            let mut fast = values.clone();
            let buffers = (&mut Vec::new(), &mut Vec::new(), &mut Vec::new());
            remove_speckles(&mut fast, (w, h), smallest, 1.0, buffers);
            // The flood fill.
            let mut flooded = values.clone();
            let mut seen = vec![false; w * h];
            for start in 0..w * h {
                if !values[start].is_finite() || seen[start] {
                    continue;
                }
                let (mut stack, mut piece) = (vec![start], Vec::new());
                seen[start] = true;
                while let Some(i) = stack.pop() {
                    piece.push(i);
                    let (x, y) = (i % w, i / w);
                    let neighbours = [
                        (x > 0).then(|| i - 1),
                        (x + 1 < w).then_some(i + 1),
                        (y > 0).then(|| i - w),
                        (y + 1 < h).then_some(i + w),
                    ];
                    for j in neighbours.into_iter().flatten() {
                        if !seen[j] && values[j].is_finite() && (values[j] - values[i]).abs() <= 1.0
                        {
                            seen[j] = true;
                            stack.push(j);
                        }
                    }
                }
                if piece.len() < smallest {
                    piece.iter().for_each(|&i| flooded[i] = f32::INFINITY);
                }
            }
            let bits = |v: &[f32]| v.iter().map(|v| v.to_bits()).collect::<Vec<_>>();
            assert_eq!(bits(&fast), bits(&flooded), "smallest {smallest}");
        }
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
