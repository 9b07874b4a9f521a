//! Issue 14, item 2: the per-pixel step's searches, of both images at once. The cost of a
//! disparity at a pixel is the Hamming distance of census signatures (7×7, one bit per
//! neighbour darker than the centre) summed over a box (5×5 up to 562 pixels wide); each
//! pixel's band is searched for its least, placed to a fraction of a pixel by a parabola (see
//! [`super`] for the readings).

use protocol::GreyImage;

/// The radius of the census window (7×7).
pub(super) const CENSUS_RADIUS: i64 = 3;
/// The radius of the box a cost sums over unless asked otherwise: 2 (5×5), or a 225th of the
/// images' width where that is more (from 563 pixels wide), so that on larger images the box
/// holds as much of the scene's texture: on Cones upsampled to 900 wide, radius 2 scored bad-1
/// 8.1 %, 4 6.6 % (ARCHITECTURE.md, "Session 18"); as the reach (see
/// [`super::default_reach`]), it does not shrink below what was measured best at 450, nor grow
/// beyond [`MAX_BOX_RADIUS`] (from 3600 pixels wide).
pub fn default_box_radius(width: u32) -> u32 {
    ((width as f32 / 225.0).round() as u32).clamp(2, MAX_BOX_RADIUS)
}

/// The spacing of the census window's samples unless asked otherwise: 1 (7×7 neighbours), or
/// the images' width over 450 where that is more (from 675 pixels wide), so that the
/// signature's 48 neighbours span as much of the scene on larger images as on Middlebury's
/// 450: 13×13 at 900 (ARCHITECTURE.md, "Session 18").
pub fn default_census_stride(width: u32) -> u32 {
    ((width as f32 / 450.0).round() as u32).max(1)
}

/// The census signature of each pixel: bit k set when the k-th neighbour of its 7×7 window
/// (clamped at the edges), its samples `stride` pixels apart, is darker than it. With a
/// `slant` of s, the window's line dy is moved s · dy pixels west: the window a surface
/// slanting down towards the camera by s pixels of disparity a line shows in the right image
/// when its left window is square (see [`Search`]). Made a byte (eight neighbours) at a time
/// over a whole line of an edge-replicated copy, so that the comparisons run as vectors.
pub(super) fn census(
    image: &GreyImage,
    (stride, slant): (u32, u32),
    padded: &mut Vec<u8>,
    out: &mut Vec<u64>,
) {
    let (w, h) = (image.width as usize, image.height as usize);
    // (Every signature is written below, its first byte first.)
    out.resize(w * h, 0);
    if w == 0 || h == 0 {
        return;
    }
    const { assert!(((2 * CENSUS_RADIUS + 1) * (2 * CENSUS_RADIUS + 1) - 1) % 8 == 0) };
    let (s, n, k) = (
        stride.max(1) as usize,
        CENSUS_RADIUS as usize,
        slant as usize,
    );
    // The padding: the window's reach, down and across (where the slant moves its lines).
    let (r, rx) = (n * s, n * s * (1 + k));
    let pw = w + 2 * rx;
    // (Every byte is written below.)
    padded.resize(pw * (h + 2 * r), 0);
    for (py, line) in padded.chunks_exact_mut(pw).enumerate() {
        let row = &image.pixels[py.saturating_sub(r).min(h - 1) * w..][..w];
        line[..rx].fill(row[0]);
        line[rx..rx + w].copy_from_slice(row);
        line[rx + w..].fill(row[w - 1]);
    }
    // The neighbours in the signature's bit order, eight to a byte of comparisons, as offsets
    // from the window's north-west reach (line dy − n moved (dy − n) · slant west).
    let offsets: Vec<usize> = (0..=2 * n)
        .flat_map(|dy| (0..=2 * n).map(move |dx| (dx, dy)))
        .filter(|&(dx, dy)| dx != n || dy != n)
        .map(|(dx, dy)| dy * s * pw + rx - n * s + dx * s + n * k * s - dy * k * s)
        .collect();
    let mut byte = vec![0u8; w];
    for (y, bits) in out.chunks_exact_mut(w).enumerate() {
        let centre = &padded[(y + r) * pw + rx..][..w];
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
pub(super) struct Signatures<'a> {
    pub(super) bits: &'a [u64],
    pub(super) w: i64,
    pub(super) h: i64,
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
pub(super) type Band = (u32, u32);

/// What a tile's scoring works in, kept from tile to tile.
#[derive(Default)]
struct Scratch {
    distances: Vec<u16>,
    columns: Vec<u16>,
    /// A slanted box's line sums, line by line.
    rows: Vec<u16>,
    slanted: Vec<u16>,
}

/// A box whose pairs leave the other image (or a slant's box that cannot be scored there), in
/// a tile: every real box costs less (48 bits over at most [`MAX_BOX_RADIUS`]'s 33 × 33).
const UNSCORED: u16 = u16::MAX;

/// The largest box radius: its sums of 48-bit distances must fit a tile's 16-bit costs.
pub const MAX_BOX_RADIUS: u32 = 16;
const _: () = assert!(48 * (2 * MAX_BOX_RADIUS + 1) * (2 * MAX_BOX_RADIUS + 1) < UNSCORED as u32);

/// The best disparity of each pixel of the left and of the right image within its band (a
/// left pixel x at disparity d pairs with right pixel x − d), to a fraction of a pixel; +inf
/// where it has none. The bands are given per pixel of each image, empty (lo > hi) where it
/// has none. With `threads` > 1 the tiles' lines are shared out (the same result).
///
/// `rights` holds the right image's signatures for each slant 0, 1, …: a disparity's cost is
/// the least over the slants of its box's (see [`Search`]).
///
/// The left image is scored tile by tile (see [`Search::score_tile`]). A right pixel's box at
/// d is the left box at x + d, the same column pairs, wherever neither box is clipped by
/// an image's edge: it is read from the left tiles where they scored that disparity, and
/// summed afresh elsewhere (near the edges, and where the two images' bands part, as in
/// occlusions).
pub(super) fn searches(
    (left, rights): (&Signatures, &[Signatures]),
    (left_bands, right_bands): (&[Band], &[Band]),
    max_disparity: u32,
    (box_radius, threads): (u32, usize),
    (d_left, d_right): (&mut Vec<f32>, &mut Vec<f32>),
) {
    assert!(
        box_radius <= MAX_BOX_RADIUS,
        "a box's costs must fit 16 bits"
    );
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
    let search = Search {
        left,
        rights,
        bands: (left_bands, right_bands),
        disparities: (max_disparity as usize).min(w - 1) + 1,
        r: box_radius as usize,
    };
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
///
/// The box of slant s at a left pixel (x, y) and disparity d pairs each left pixel
/// (x + dx, y + dy) of the square box with the right pixel (x + dx − d − s · dy, y + dy): the
/// box of a surface whose disparity grows by s pixels a line downwards (the ground before the
/// camera, a floor, a table top), on which a square box's lines below its centre lie nearer
/// than its centre and those above farther. Its right pixels' signatures are those of slant s
/// (see [`census`]), so that they sample the same points of that surface as the left's. Slant
/// 0 is the square box of both images. A slanted box is scored only where all its pairs lie
/// within both images and at disparities of at least s · r (so that no line's is negative):
/// near the edges a pixel has the square box alone.
struct Search<'a> {
    left: &'a Signatures<'a>,
    /// The right image's signatures of each slant.
    rights: &'a [Signatures<'a>],
    bands: (&'a [Band], &'a [Band]),
    disparities: usize,
    /// The box's radius (at most [`MAX_BOX_RADIUS`]).
    r: usize,
}

impl Search<'_> {
    /// The disparities at which the left pixel `x`'s box of slant `s` can be scored (lo..=hi,
    /// empty when lo > hi): its pairs within the right image (those of the box's west
    /// column, unclipped by the left image's edge, as the square box's) and at most the
    /// largest disparity; for a slant beyond 0, no line's disparity negative.
    fn slanted_range(&self, x: usize, s: usize) -> (usize, usize) {
        let last = self.disparities - 1;
        if s == 0 {
            return (0, x.saturating_sub(self.r).min(last));
        }
        let spread = s * self.r;
        match x.checked_sub(self.r + spread) {
            Some(top) if top >= spread => (spread, top.min(last)),
            _ => (1, 0),
        }
    }

    /// Scores the left tile at (`tx`, `ty`) into `tile`, and writes its pixels' best
    /// disparities into `out` (the lines of the tile's row).
    ///
    /// Over the union of the tile's bands: the Hamming distances of every pixel its boxes
    /// reach (columns beyond the image's edges zeros, so that a box clipped by an edge is the
    /// sum of what is left); then line by line the sums of each column's box lines (rolled down
    /// the tile: less the line that leaves the box, plus the line that enters) and the sums of
    /// the box's columns. The same integers as summing each box afresh. Each slant beyond 0
    /// (see [`Search`]) is then scored over the same disparities and kept where it is less.
    fn score_tile(
        &self,
        (tx, ty): (usize, usize),
        tile: &mut Tile,
        scratch: &mut Scratch,
        out: &mut [f32],
    ) {
        let (w, h) = (self.left.w as usize, self.left.h as usize);
        let band = self.bands.0;
        let r = self.r;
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
        let tw = x1 - tx;
        // The lines the tile's boxes reach.
        let (ly0, ly1) = (ty.saturating_sub(r), (y1 + r).min(h));
        // Slant 0: padded column j is the image's column tx + j − r.
        self.distances(0, (tx, tw), (ly0, ly1), (hi, nd), &mut scratch.distances);
        let stride = (tw + 2 * r) * nd;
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
            // (The disparities whose box leaves the other image.)
            for (x, at) in (tx..x1).zip(boxes.chunks_exact_mut(nd)) {
                let (_, top) = self.slanted_range(x, 0);
                if top < hi {
                    at[..(hi - top).min(nd)].fill(UNSCORED);
                }
            }
        }
        for s in 1..self.rights.len() {
            self.score_slant(s, (tx, ty), tile, scratch);
        }
        for (y, boxes) in (ty..y1).zip(tile.boxes.chunks_exact(tw * nd)) {
            for (x, at) in (tx..x1).zip(boxes.chunks_exact(nd)) {
                let (a, b) = (band[y * w + x].0 as usize, band[y * w + x].1 as usize);
                if a > b {
                    continue;
                }
                let cost = |k: usize| {
                    let d = a + k;
                    match d <= hi {
                        true if at[hi - d] != UNSCORED => at[hi - d] as u32,
                        _ => NO_COST,
                    }
                };
                if let Some(d) = best_in(a, b - a + 1, cost) {
                    out[(y - ty) * w + x] = d;
                }
            }
        }
    }

    /// The Hamming distances of slant `s` of the lines `ly0..ly1` over the columns of the
    /// tile at `tx`, `tw` wide, with r more either side, into `out`: line by line,
    /// column by column, lane k the distance to the right pixel at the column less `top` − k
    /// (the `lanes` disparities from `top` down); zeros beyond the image's edges and where
    /// the partner lies west of the right image.
    fn distances(
        &self,
        s: usize,
        (tx, tw): (usize, usize),
        (ly0, ly1): (usize, usize),
        (top, lanes): (usize, usize),
        out: &mut Vec<u16>,
    ) {
        let (this, other) = (self.left, &self.rights[s]);
        let (w, r) = (this.w as usize, self.r);
        let stride = (tw + 2 * r) * lanes;
        out.resize(out.len().max((ly1 - ly0) * stride), 0);
        for (yy, line) in (ly0..ly1).zip(out.chunks_exact_mut(stride)) {
            let (row_this, row_other) = (&this.bits[yy * w..][..w], &other.bits[yy * w..][..w]);
            for (j, at) in line.chunks_exact_mut(lanes).enumerate() {
                let xx = (tx + j).wrapping_sub(r);
                // Beyond the image's edge, or the lanes whose partner lies west of the other
                // image (their boxes have no cost, so they are never read): zeros.
                let k0 = if xx < w {
                    top.saturating_sub(xx).min(lanes)
                } else {
                    lanes
                };
                if k0 > 0 {
                    at[..k0].fill(0);
                }
                if k0 == lanes {
                    continue;
                }
                let t = row_this[xx];
                let partners = &row_other[xx + k0 - top..][..lanes - k0];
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
    }

    /// Scores the boxes of slant `s` of the scored tile at (`tx`, `ty`) and keeps them in
    /// `tile` where they cost less. Line dy of a box at disparity d is that line's sum along
    /// it at d + s · dy: the distances are made over s · r more disparities either side, and
    /// each line's box sums are added across the box's lines, lane-shifted.
    fn score_slant(
        &self,
        s: usize,
        (tx, ty): (usize, usize),
        tile: &mut Tile,
        scratch: &mut Scratch,
    ) {
        let h = self.left.h as usize;
        let r = self.r;
        let (lo, hi, tw) = (tile.lo, tile.hi, tile.w);
        let nd = hi - lo + 1;
        let spread = s * r;
        // Disparities below s · r are never scored with this slant (see `slanted_range`).
        let least = lo.max(spread);
        if least > hi {
            return;
        }
        // Tile lanes 0..n (disparities hi down to least); lane k of a line d + s · dy is
        // k + spread − s · dy of the distances' lanes, from hi + spread down.
        let n = hi - least + 1;
        let (top, lanes) = (hi + spread, n + 2 * spread);
        let y1 = (ty + TILE).min(h);
        let (ly0, ly1) = (ty.saturating_sub(r), (y1 + r).min(h));
        self.distances(
            s,
            (tx, tw),
            (ly0, ly1),
            (top, lanes),
            &mut scratch.distances,
        );
        // Each line's box sums along it (the tile's column i is padded columns i..=i + 2r),
        // rolled east: less the column that leaves the box, plus the column that enters.
        let stride = (tw + 2 * r) * lanes;
        let row_len = tw * lanes;
        let rows = &mut scratch.rows;
        rows.clear();
        rows.resize((ly1 - ly0) * row_len, 0);
        for (line, sums) in scratch
            .distances
            .chunks_exact(stride)
            .zip(rows.chunks_exact_mut(row_len))
        {
            let (first, rest) = sums.split_at_mut(lanes);
            first.copy_from_slice(&line[..lanes]);
            for j in 1..=2 * r {
                add(first, &line[j * lanes..][..lanes]);
            }
            let mut west: &[u16] = first;
            for (i, sum) in rest.chunks_exact_mut(lanes).enumerate() {
                let (leaving, entering) = (
                    &line[i * lanes..][..lanes],
                    &line[(i + 1 + 2 * r) * lanes..][..lanes],
                );
                for (((o, &w), &l), &e) in sum.iter_mut().zip(west).zip(leaving).zip(entering) {
                    *o = w - l + e;
                }
                west = sum;
            }
        }
        let slanted = &mut scratch.slanted;
        slanted.resize(tw * n, 0);
        for (y, boxes) in (ty..y1).zip(tile.boxes.chunks_exact_mut(tw * nd)) {
            slanted.fill(0);
            for yy in y.saturating_sub(r)..=(y + r).min(h - 1) {
                let shift = spread + s * y - s * yy;
                let sums = &rows[(yy - ly0) * row_len..][..row_len];
                for (o, i) in slanted.chunks_exact_mut(n).zip(sums.chunks_exact(lanes)) {
                    add(o, &i[shift..][..n]);
                }
            }
            for (x, (at, new)) in
                (tx..tx + tw).zip(boxes.chunks_exact_mut(nd).zip(slanted.chunks_exact(n)))
            {
                let (a, b) = self.slanted_range(x, s);
                let (a, b) = (a.max(least), b.min(hi));
                if a > b {
                    continue;
                }
                let lanes = hi - b..=hi - a;
                let (at, new) = (&mut at[lanes.clone()], &new[lanes]);
                at.iter_mut().zip(new).for_each(|(c, &v)| *c = (*c).min(v));
            }
        }
    }

    /// The box of slant `s` (beyond 0) of the left pixel (`x`, `y`) at `d`, summed afresh.
    fn slanted_box(&self, s: usize, (x, y): (usize, usize), d: usize) -> u32 {
        let (w, h) = (self.left.w as usize, self.left.h as usize);
        let (left, right) = (self.left.bits, self.rights[s].bits);
        let r = self.r;
        (y.saturating_sub(r)..=(y + r).min(h - 1))
            .map(|yy| {
                // (A scored slanted box keeps every line's disparity within 0..=x − r.)
                let dd = d + s * yy - s * y;
                let (ll, rr) = (&left[yy * w..][..w], &right[yy * w..][..w]);
                (x.saturating_sub(r)..=(x + r).min(w - 1))
                    .map(|xx| (ll[xx] ^ rr[xx - dd]).count_ones())
                    .sum::<u32>()
            })
            .sum()
    }

    /// The right image's pixels of the lines of the tile row at `ty`, whose left `tiles` are
    /// scored, into `out` (those lines).
    fn right_lines(&self, ty: usize, tiles: &[Tile], out: &mut [f32]) {
        let (left, right) = (self.left, &self.rights[0]);
        let (w, h) = (left.w as usize, left.h as usize);
        let r = self.r;
        let mut costs = Vec::new();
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
                if a > inside {
                    // Every box of the band leaves the left image: no evidence.
                    continue;
                }
                // Not clipped by an edge: the left box at xr + d is the same, of every slant.
                let interior = xr >= r && xr + r < w;
                // The band, cut where its left boxes pass from one tile to the next, read run
                // by run from the tiles that scored them (mostly one run: along the band, one
                // pixel east and one disparity more, `lanes − 1` costs on), the rest summed
                // afresh: the square box about the right pixel, and each slant's left box at
                // xr + d where it can be scored.
                costs.clear();
                let fresh = |d: usize| -> u32 {
                    let square = lines
                        .clone()
                        .map(|yy| {
                            let (rr, ll) = (&right.bits[yy * w..], &left.bits[yy * w..]);
                            (bx0..=bx1)
                                .map(|xx| (rr[xx] ^ ll[xx + d]).count_ones())
                                .sum::<u32>()
                        })
                        .sum();
                    (1..self.rights.len())
                        .filter(|&s| {
                            let (lo, hi) = self.slanted_range(xr + d, s);
                            lo <= d && d <= hi
                        })
                        .map(|s| self.slanted_box(s, (xr + d, y), d))
                        .fold(square, u32::min)
                };
                let last = b.min(inside);
                let mut d = a;
                while d <= last {
                    let (t, x0) = ((xr + d) / TILE, (xr + d) % TILE);
                    let end = last.min(d + TILE - 1 - x0);
                    let tile = &tiles[t];
                    if interior && tile.lo <= d && end <= tile.hi {
                        let lanes = tile.hi - tile.lo + 1;
                        let first = ((y - ty) * tile.w + x0) * lanes + tile.hi - d;
                        let run = (0..=end - d).map(|k| tile.boxes[first + k * (lanes - 1)]);
                        costs.extend(run.map(u32::from));
                    } else {
                        costs.extend((d..=end).map(|d| {
                            let x = xr + d;
                            match tiles[x / TILE].cost(x % TILE, y - ty, d) {
                                Some(c) if interior => c as u32,
                                _ => fresh(d),
                            }
                        }));
                    }
                    d = end + 1;
                }
                // (Beyond `inside`, the box leaves the left image.)
                costs.resize(b - a + 1, NO_COST);
                let cost = |k: usize| costs[k];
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
/// `cost(k)` ([`NO_COST`] where the box leaves the other image), to a fraction of a pixel: the
/// first of the least, placed by the parabola through its neighbours' costs; none where every
/// disparity of the band costs the same (a textureless patch: no evidence).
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

/// [`best_in`] of a band starting at `lo`, given its `costs`.
#[cfg(test)]
fn best(lo: usize, costs: &[u32]) -> Option<f32> {
    best_in(lo, costs.len(), |k| costs[k])
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_census_is_the_clamped_7x7_comparison_at_any_stride_and_slant() {
        let (w, h) = (11i64, 9i64);
        let pixels: Vec<u8> = (0..w * h).map(|i| ((i * 97 + 13) % 251) as u8).collect();
        let image = GreyImage {
            width: w as u32,
            height: h as u32,
            pixels: pixels.clone(),
        };
        let at = |x: i64, y: i64| pixels[(y.clamp(0, h - 1) * w + x.clamp(0, w - 1)) as usize];
        for (stride, slant) in [(1, 0), (2, 0), (3, 0), (1, 1), (2, 1), (1, 2)] {
            let mut fast = Vec::new();
            census(
                &image,
                (stride as u32, slant as u32),
                &mut Vec::new(),
                &mut fast,
            );
            for y in 0..h {
                for x in 0..w {
                    let mut bits = 0u64;
                    let mut k = 0;
                    for dy in -3..=3 {
                        for dx in -3..=3 {
                            if dx != 0 || dy != 0 {
                                let n = at(x + stride * dx - slant * stride * dy, y + stride * dy);
                                bits |= ((n < at(x, y)) as u64) << k;
                                k += 1;
                            }
                        }
                    }
                    assert_eq!(
                        fast[(y * w + x) as usize],
                        bits,
                        "stride {stride}, slant {slant}: ({x}, {y})"
                    );
                }
            }
        }
    }

    #[test]
    fn the_tiled_and_shared_sums_are_the_least_of_the_slanted_box_sums() {
        // Random-looking signatures and bands: every pixel's result as summing each box of
        // each slant afresh, on one thread and on three.
        let (w, h) = (37usize, 39usize);
        let mut next = super::super::testing::xorshift(0x9e37_79b9_7f4a_7c15);
        let mut bits = || -> Vec<u64> { (0..w * h).map(|_| next()).collect() };
        let (left_bits, right_bits) = (bits(), [bits(), bits(), bits()]);
        let sig = |bits| Signatures {
            bits,
            w: w as i64,
            h: h as i64,
        };
        let left = sig(&left_bits[..]);
        let rights: Vec<Signatures> = right_bits.iter().map(|b| sig(&b[..])).collect();
        let mut bands = || -> Vec<Band> {
            (0..w * h)
                .map(|_| {
                    let lo = (next() % 11) as u32;
                    let hi = lo + (next() % 5) as u32;
                    if !next().is_multiple_of(5) {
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
                if a <= b && x >= a as usize && next().is_multiple_of(2) {
                    right_bands[y * w + x - a as usize] = (a, b);
                }
            }
        }
        let (wi, hi) = (w as i64, h as i64);
        let bit = |s: &Signatures, x: i64, y: i64| s.bits[y as usize * w + x as usize];
        for (radius, threads, slant) in [(2, 1, 1), (2, 3, 1), (1, 1, 0), (3, 3, 2), (2, 1, 0)] {
            let (mut d_left, mut d_right) = (Vec::new(), Vec::new());
            let found = (&mut d_left, &mut d_right);
            let rights = &rights[..=slant];
            searches(
                (&left, rights),
                (&left_bands, &right_bands),
                14,
                (radius, threads),
                found,
            );
            let r = radius as i64;
            // The square box about (x, y) of `this` at d, its partners `sign` · d away.
            let square =
                |(this, other): (&Signatures, &Signatures), sign: i64, x: i64, y: i64, d: i64| {
                    let mut sum = 0;
                    for xx in (x - r).max(0)..=(x + r).min(wi - 1) {
                        let xo = xx + sign * d;
                        if xo < 0 || xo >= wi {
                            return NO_COST;
                        }
                        for yy in (y - r).max(0)..=(y + r).min(hi - 1) {
                            sum += (bit(this, xx, yy) ^ bit(other, xo, yy)).count_ones();
                        }
                    }
                    sum
                };
            // The left box of slant s about (x, y) at d, where it can be scored: all its pairs
            // within the right image, no line's disparity negative.
            let slanted = |s: usize, x: i64, y: i64, d: i64| {
                let k = s as i64;
                if d < k * r || d > x - r - k * r {
                    return NO_COST;
                }
                let mut sum = 0;
                for yy in (y - r).max(0)..=(y + r).min(hi - 1) {
                    for xx in (x - r).max(0)..=(x + r).min(wi - 1) {
                        let xo = xx - d - k * (yy - y);
                        sum += (bit(&left, xx, yy) ^ bit(&rights[s], xo, yy)).count_ones();
                    }
                }
                sum
            };
            for (sign, bands, found) in [(-1i64, &left_bands, &d_left), (1, &right_bands, &d_right)]
            {
                for y in 0..hi {
                    for x in 0..wi {
                        let i = y as usize * w + x as usize;
                        let (a, b) = bands[i];
                        let costs: Vec<u32> = (a as i64..=b as i64)
                            .map(|d| {
                                let (images, at) = if sign < 0 {
                                    ((&left, &rights[0]), x)
                                } else {
                                    ((&rights[0], &left), x + d)
                                };
                                match square(images, sign, x, y, d) {
                                    NO_COST => NO_COST,
                                    c => {
                                        (1..=slant).map(|s| slanted(s, at, y, d)).fold(c, u32::min)
                                    }
                                }
                            })
                            .collect();
                        let expected = if a <= b {
                            best(a as usize, &costs)
                        } else {
                            None
                        };
                        let got = found[i];
                        let case =
                            format!("radius {radius}, slant {slant}: ({x}, {y}) sign {sign}");
                        match expected {
                            Some(e) => assert_eq!(got, e, "{case}"),
                            None => assert!(got.is_infinite(), "{case}"),
                        }
                    }
                }
            }
        }
    }
}
