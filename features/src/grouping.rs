//! Thesis II C: fragmenting the image into regions of uniform intensity and regions of change.
//!
//! Steps, in the thesis's order, then the two it asks for but leaves open:
//! 1. arrowless cells are grouped with their arrowless 4-neighbours;
//! 2. each group's boundary is extended one cell outward by "stepping into" arrow cells that
//!    have an arrow on the edge opposing the step (reading of the missing figures "Group" /
//!    "Don't group": the cell's far edge carries the arrow, so the uniform region reaches its
//!    enclosing edge). A cell claimed by two groups joins the one closest in intensity (ties:
//!    north, west, east, south), so an extension never merges two uniform regions;
//! 3. 4-adjacent arrow cells merge when their Hamming difference is 0 or 1 and, where an arrow
//!    lies between them, the 4-pixel line P1..P4 across it is smooth (D1, D2, D3 all of one
//!    sign and |(D1 + D3)/2 − D2| < CONTRAST), unless P1 or P4 is uniform or off the image;
//! 4. diagonal cells merge by the same Hamming rule, but regions never intersect: in a 2×2
//!    block at most one diagonal links, none where both could (the ambiguous "Go" case), none
//!    where the other two cells already share a region, and the other two cells are forbidden
//!    ever to share one (a cannot-link constraint kept by the union-find);
//! 5. consumption: a point region whose strongest arrow is at most `consume_gradient` — a
//!    trendless gradient near the threshold, at the resolution — joins the neighbouring
//!    region (of more than one cell) it shares most edges with, provided no arrow of the
//!    point reverses an arrow of the neighbour's adjacent cell (consumed into a trend, not
//!    against it) and, for a uniform neighbour, their shared edge has no arrow. Points with
//!    a stronger arrow (a random-dot stereogram's dots) keep their identity.
//!
//! Steps 1–3 only link 4-neighbours and no constraint exists before step 4, so their result
//! cannot depend on the order of the links: the west links cut each line into runs, then the
//! north links unite runs, each a line of cells at a time. Steps 4 and 5, whose constraints
//! and sizes do depend on order, follow in the thesis's order, over the runs' sets.
//!
//! The result is a label per pixel (every pixel in exactly one region, regions numbered by
//! LOCATION: top-down, then left-to-right) and the runs of equal labels, which
//! characterization reads instead of the pixels.

use crate::arrows::{ArrowCell, GradientArrows};
use crate::union_find::UnionFind;
use image::GrayImage;
use protocol::ArrowDirection;

/// The parameters of grouping.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct GroupingParams {
    pub contrast: u8,
    /// 0 disables consumption.
    pub consume_gradient: u8,
}

/// A maximal run of equal labels on one line (characterization reads these, not the pixels).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Run {
    pub line: u32,
    /// First and last column, inclusive.
    pub start: u32,
    pub end: u32,
    pub label: u32,
}

/// Regions as labels: `labels[y * width + x]` is the region of pixel (x, y).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Grouping {
    pub width: usize,
    pub height: usize,
    pub labels: Vec<u32>,
    /// Per region: true for a region of uniform intensity.
    pub uniform: Vec<bool>,
    /// The maximal runs of equal labels, in raster order.
    pub runs: Vec<Run>,
}

impl Grouping {
    pub fn region_count(&self) -> usize {
        self.uniform.len()
    }
}

/// The cells being grouped: the image, its arrows, and step 2's claims.
struct Cells<'a> {
    w: usize,
    h: usize,
    px: &'a [u8],
    code: &'a [ArrowCell],
    claim: Vec<u8>,
    /// Per cell: claimed for a region of uniform intensity (steps 1 and 2).
    claimed: Vec<bool>,
}

/// The runs of steps 1-3: maximal line intervals of cells each linked to its west neighbour.
struct Runs {
    /// Per cell, its run.
    run_of: Vec<u32>,
    /// Per run, its first cell; one more entry, the number of cells.
    start: Vec<u32>,
}

/// Groups the cells of `image` (with its `arrows`) into regions.
///
/// The union-find works on runs, not cells (issue 15, "extraction by runs"): a run lies in one
/// region whatever steps 4 and 5 do. Runs are numbered in raster order and a set's root is its
/// smallest run, so numbering regions by root is numbering them by LOCATION, and every union,
/// constraint and size (in cells) is the one the cells would give.
pub fn group(image: &GrayImage, arrows: &GradientArrows, params: GroupingParams) -> Grouping {
    let (w, h) = (arrows.width, arrows.height);
    let (px, code) = (image.as_raw().as_slice(), arrows.cells.as_slice());
    let claim = claims(px, code, w, h);
    let claimed = claim.iter().map(|&c| c != UNCLAIMED).collect();
    let cells = Cells {
        w,
        h,
        px,
        code,
        claim,
        claimed,
    };
    let runs = runs(&cells, params.contrast as i16);
    let mut sets = north_links(&cells, &runs, params.contrast as i16);
    // Per root: region of uniform intensity?
    let mut uniform_root: Vec<bool> = runs.start[..sets.len()]
        .iter()
        .map(|&i| cells.claimed[i as usize])
        .collect();
    diagonals(&cells, &runs, &mut sets);
    if params.consume_gradient > 0 {
        consume(
            &cells,
            &runs,
            params.consume_gradient,
            &mut sets,
            &mut uniform_root,
        );
    }
    number(w, h, &runs, &mut sets, &uniform_root)
}

/// Steps 1-3 along each line: the west links cut it into runs.
fn runs(cells: &Cells, contrast: i16) -> Runs {
    let (w, h) = (cells.w, cells.h);
    let mut run_of = vec![0u32; w * h];
    // One entry per cell at most, and one past the last run for the unconditional write.
    let mut start: Vec<u32> = vec![0; w * h + 1];
    let mut runs = 0;
    let mut link = vec![false; w];
    for y in 0..h {
        let row = y * w..(y + 1) * w;
        west_links(
            &mut link,
            &cells.claim[row.clone()],
            &cells.code[row.clone()],
            &cells.px[row.clone()],
            &cells.claimed[row.clone()],
            contrast,
        );
        // Branch-free (runs are a few cells long, so a branch on the link is a coin toss):
        // every cell writes itself as the next run's start, and only an unlinked one keeps it.
        for (x, i) in row.enumerate() {
            let opens = !link[x] as usize;
            start[runs] = i as u32;
            runs += opens;
            run_of[i] = (runs - 1) as u32;
        }
    }
    start.truncate(runs);
    start.push((w * h) as u32);
    Runs { run_of, start }
}

/// Steps 1-3 across lines: each run is united with the runs above it that a north link
/// reaches. No constraint exists yet, so the order of these unions does not matter.
fn north_links(cells: &Cells, runs: &Runs, contrast: i16) -> UnionFind {
    let (w, h) = (cells.w, cells.h);
    let (px, code, claim, claimed) = (cells.px, cells.code, &cells.claim, &cells.claimed);
    let mut sets = UnionFind::from_sizes(runs.start.windows(2).map(|r| r[1] - r[0]));
    let mut link = vec![false; w];
    let no_far = vec![true; w];
    for y in 1..h {
        let (above, row) = ((y - 1) * w, y * w);
        // The far pixels of the 4-pixel line: a line above the pair and a line below it, or
        // none (a missing far pixel makes the line smooth, as a claimed one does).
        let (p1, p1_claimed) = if y >= 2 {
            (&px[above - w..above], &claimed[above - w..above])
        } else {
            (&px[row..row + w], &no_far[..])
        };
        let (p4, p4_claimed) = if y + 1 < h {
            (&px[row + w..row + 2 * w], &claimed[row + w..row + 2 * w])
        } else {
            (&px[row..row + w], &no_far[..])
        };
        let pairs = Pairs {
            claim: [&claim[above..above + w], &claim[row..row + w]],
            code: [&code[above..above + w], &code[row..row + w]],
            line: [p1, &px[above..above + w], &px[row..row + w], p4],
            far_claimed: [p1_claimed, p4_claimed],
        };
        pairs.links(&mut link, ArrowDirection::South, contrast);
        // A run and the run above it need one link: once united, the next cells of the same
        // pair are skipped.
        let mut united = (u32::MAX, u32::MAX);
        let (below, over) = (&runs.run_of[row..row + w], &runs.run_of[above..above + w]);
        for ((&linked, &here), &there) in link.iter().zip(below).zip(over) {
            let pair = (here, there);
            if linked && pair != united {
                sets.union_unconstrained(pair.0, pair.1);
                united = pair;
            }
        }
    }
    sets
}

/// Step 4: diagonal cells, without intersecting regions.
fn diagonals(cells: &Cells, runs: &Runs, sets: &mut UnionFind) {
    let (w, h, code, claimed, run_of) =
        (cells.w, cells.h, cells.code, &cells.claimed, &runs.run_of);
    // Per 2×2 block of a line, whether its main (a–d) and anti (b–c) diagonal pass the cell
    // tests (both cells of change, Hamming difference at most 1): computed for the whole line
    // at once, branch-free, so that only the blocks that pass need the union-find.
    let mut main = vec![false; w];
    let mut anti = vec![false; w];
    let mut passing = vec![0u32; w];
    for y in 0..h.saturating_sub(1) {
        let (upper, lower) = (y * w..(y + 1) * w, (y + 1) * w..(y + 2) * w);
        let (ku, kl) = (&code[upper.clone()], &code[lower.clone()]);
        let (cu, cl) = (&claimed[upper], &claimed[lower]);
        let n = w - 1;
        let (main, anti) = (&mut main[..n], &mut anti[..n]);
        let (ka, kb, kc, kd) = (&ku[..n], &ku[1..], &kl[..n], &kl[1..]);
        let (ca, cb, cc, cd) = (&cu[..n], &cu[1..], &cl[..n], &cl[1..]);
        for x in 0..n {
            main[x] = !ca[x] & !cd[x] & ka[x].alike(kd[x]);
            anti[x] = !cb[x] & !cc[x] & kb[x].alike(kc[x]);
        }
        // The blocks where a diagonal passes, gathered branch-free (a branch per block would
        // be a coin toss).
        let mut blocks = 0;
        for x in 0..n {
            passing[blocks] = x as u32;
            blocks += (main[x] | anti[x]) as usize;
        }
        for &x in &passing[..blocks] {
            let x = x as usize;
            let (a, b) = (y * w + x, y * w + x + 1);
            let (c, d) = (a + w, b + w);
            let mut apart = |p: usize, q: usize| sets.find(run_of[p]) != sets.find(run_of[q]);
            let main = main[x] && apart(a, d);
            let anti = anti[x] && apart(b, c);
            let (p, q, r, s) = match (main, anti) {
                (true, false) => (a, d, b, c),
                (false, true) => (b, c, a, d),
                _ => continue,
            };
            let (p, q, r, s) = (run_of[p], run_of[q], run_of[r], run_of[s]);
            if sets.find(r) == sets.find(s) {
                continue;
            }
            if sets.union(p, q).is_some() {
                sets.forbid(r, s);
            }
        }
    }
}

/// Numbers regions by LOCATION (a region's root is its first run in raster order) and labels
/// the cells. Runs of one line that fell into one region merge into one run of equal labels.
fn number(
    w: usize,
    h: usize,
    runs: &Runs,
    sets: &mut UnionFind,
    uniform_root: &[bool],
) -> Grouping {
    let count = sets.len();
    let roots = sets.roots();
    // Branch-free: a run that is its own root opens the next region (an unconditional write
    // that only a root keeps), any other takes its root's label.
    let mut label_of = vec![0u32; count];
    let mut uniform = vec![false; count + 1];
    let mut regions = 0u32;
    for r in 0..count {
        let root = roots[r] as usize;
        let opens = root == r;
        uniform[regions as usize] = uniform_root[r];
        label_of[r] = if opens { regions } else { label_of[root] };
        regions += opens as u32;
    }
    uniform.truncate(regions as usize);
    let labels: Vec<u32> = runs.run_of.iter().map(|&r| label_of[r as usize]).collect();
    let mut merged: Vec<Run> = Vec::with_capacity(count);
    let mut line = 0;
    for (&label, bounds) in label_of.iter().zip(runs.start.windows(2)) {
        let (from, to) = (bounds[0] as usize, bounds[1] as usize);
        // Runs never cross a line's end: a run that starts at a line's first cell opens it.
        let row = line * w;
        if from == row + w {
            line += 1;
        }
        let (start, end) = ((from - line * w) as u32, (to - 1 - line * w) as u32);
        match merged.last_mut() {
            Some(last) if start > 0 && last.label == label => last.end = end,
            _ => {
                merged.push(Run {
                    line: line as u32,
                    start,
                    end,
                    label,
                });
            }
        }
    }
    debug_assert_eq!(labels.len(), w * h);
    Grouping {
        width: w,
        height: h,
        labels,
        uniform,
        runs: merged,
    }
}

/// Steps 1-3's link between 4-neighbours a (west or north) and b, across the edge `across`
/// from a: arrowless with arrowless (1), an arrowless cell with the arrow cell that extends
/// into it (2), two cells of change (3) whose 4-pixel line P1 a b P4 across an arrow between
/// them is smooth (D1, D2, D3 of one sign and |(D1 + D3)/2 − D2| < CONTRAST) unless P1 or P4
/// is uniform or off the image (`far_claimed`). Links of the same kind never join cells of
/// different kinds, so a set is uniform exactly when its cells are claimed.
///
/// `claim` and `code` are a's and b's, `line` is P1, a, b, P4. Branch-free (`&`, `|`), so
/// that a line of pairs vectorises.
#[inline(always)]
fn linked(
    claim: [u8; 2],
    code: [ArrowCell; 2],
    line: [u8; 4],
    far_claimed: bool,
    across: ArrowDirection,
    contrast: i16,
) -> bool {
    let [ca, cb] = claim;
    let (ua, ub) = (ca == ARROWLESS, cb == ARROWLESS);
    let arrowless = ua & (ub | (cb == EXTENDS + across.opposite() as u8));
    let extended = !ua & ub & (ca == EXTENDS + across as u8);
    let alike = code[0].alike(code[1]);
    let arrow = code[0].has_arrow(across);
    let [p1, pa, pb, p4] = line.map(|v| v as i16);
    let (d1, d2, d3) = (p1 - pa, pa - pb, pb - p4);
    let monotone = ((d1 > 0) & (d2 > 0) & (d3 > 0)) | ((d1 < 0) & (d2 < 0) & (d3 < 0));
    let smooth = far_claimed | (monotone & ((d1 + d3 - 2 * d2).abs() < 2 * contrast));
    let change = (ca == UNCLAIMED) & (cb == UNCLAIMED) & alike & (!arrow | smooth);
    arrowless | extended | change
}

/// The west links of one line: `link[x]` for the pair (x − 1, x); `link[0]` is false.
fn west_links(
    link: &mut [bool],
    claim: &[u8],
    code: &[ArrowCell],
    px: &[u8],
    claimed: &[bool],
    contrast: i16,
) {
    let w = link.len();
    link.fill(false);
    let far = |x: usize| -> (u8, bool) {
        if x < w {
            (px[x], claimed[x])
        } else {
            (0, true)
        }
    };
    // The ends of the line, whose 4-pixel line leaves the image.
    for x in [1, w.saturating_sub(1)] {
        if x == 0 || x >= w {
            continue;
        }
        let (p1, c1) = if x >= 2 { far(x - 2) } else { (0, true) };
        let (p4, c4) = far(x + 1);
        link[x] = linked(
            [claim[x - 1], claim[x]],
            [code[x - 1], code[x]],
            [p1, px[x - 1], px[x], p4],
            c1 | c4,
            ArrowDirection::East,
            contrast,
        );
    }
    // The inside of the line, x in 2..w − 1, over equal-length slices so that the bounds
    // checks go and the loop vectorises.
    if w < 4 {
        return;
    }
    let n = w - 3;
    let pairs = Pairs {
        claim: [&claim[1..1 + n], &claim[2..2 + n]],
        code: [&code[1..1 + n], &code[2..2 + n]],
        line: [&px[..n], &px[1..1 + n], &px[2..2 + n], &px[3..3 + n]],
        far_claimed: [&claimed[..n], &claimed[3..3 + n]],
    };
    pairs.links(&mut link[2..2 + n], ArrowDirection::East, contrast);
}

/// A line of pairs (a, b) for [`linked`], as slices: a's and b's claims and codes, the
/// 4-pixel lines P1 a b P4, and whether P1 and P4 are claimed (or off the image).
struct Pairs<'a> {
    claim: [&'a [u8]; 2],
    code: [&'a [ArrowCell]; 2],
    line: [&'a [u8]; 4],
    far_claimed: [&'a [bool]; 2],
}

impl Pairs<'_> {
    /// `link[k]` for the k-th pair; over equal-length slices, so that the bounds checks go and
    /// the loop vectorises.
    fn links(&self, link: &mut [bool], across: ArrowDirection, contrast: i16) {
        let n = link.len();
        let ([ca, cb], [ka, kb]) = (self.claim.map(|s| &s[..n]), self.code.map(|s| &s[..n]));
        let [p1, pa, pb, p4] = self.line.map(|s| &s[..n]);
        let [c1, c4] = self.far_claimed.map(|s| &s[..n]);
        for k in 0..n {
            link[k] = linked(
                [ca[k], cb[k]],
                [ka[k], kb[k]],
                [p1[k], pa[k], pb[k], p4[k]],
                c1[k] | c4[k],
                across,
                contrast,
            );
        }
    }
}

/// What claims a cell for a region of uniform intensity: nothing (a cell of change), its own
/// arrowlessness (step 1), or, `EXTENDS + d`, the arrowless neighbour in direction d that
/// extends into it (step 2).
const UNCLAIMED: u8 = 0;
const ARROWLESS: u8 = 1;
const EXTENDS: u8 = 2;

/// Step 2's claims: an arrow cell with an arrow on the edge opposing the step from an
/// arrowless neighbour is claimed by the neighbour closest in intensity (ties: north, west,
/// east, south).
fn claims(px: &[u8], code: &[ArrowCell], w: usize, h: usize) -> Vec<u8> {
    // The edge of the arrow cell that must carry an arrow for each step (the opposing edge).
    let far_edge = |step: ArrowDirection| 3u8 << (2 * step.opposite() as u8);
    let steps = [
        ArrowDirection::North,
        ArrowDirection::West,
        ArrowDirection::East,
        ArrowDirection::South,
    ];
    let masks = steps.map(far_edge);
    let mut claim = vec![UNCLAIMED; w * h];
    // A line at a time, each step over equal-length slices and branch-free, so that the loops
    // vectorise. A missing neighbour is the cell itself, which has arrows and so never
    // qualifies.
    let mut best_diff = vec![0u8; w];
    // The line's claims before and after a step: a step reads one and writes the other, so that
    // taking a claim is a blend, not a store made on a coin toss per cell.
    let (mut before, mut after) = (vec![UNCLAIMED; w], vec![UNCLAIMED; w]);
    for y in 0..h {
        let row = y * w..(y + 1) * w;
        let (cells, here) = (&code[row.clone()], &px[row.clone()]);
        before.fill(UNCLAIMED);
        best_diff.fill(u8::MAX);
        for (k, &step) in steps.iter().enumerate() {
            // The cells lo..hi of the line that have a neighbour in this step's direction, and
            // the index of the neighbour of cell lo.
            let (lo, hi, from) = match step {
                ArrowDirection::North if y > 0 => (0, w, row.start - w),
                ArrowDirection::South if y + 1 < h => (0, w, row.start + w),
                ArrowDirection::West => (1, w, row.start),
                ArrowDirection::East => (0, w - 1, row.start + 1),
                _ => continue,
            };
            let n = hi.saturating_sub(lo);
            let (them, their_px) = (&code[from..from + n], &px[from..from + n]);
            let (mine, my_px) = (&cells[lo..lo + n], &here[lo..lo + n]);
            after.copy_from_slice(&before);
            let (was, out) = (&before[lo..lo + n], &mut after[lo..lo + n]);
            let best = &mut best_diff[lo..lo + n];
            let claim_k = EXTENDS + step as u8;
            for j in 0..n {
                let diff = my_px[j].abs_diff(their_px[j]);
                // Closest in intensity; ties go to the earlier step (the first qualifier is
                // taken whatever its difference).
                let qualifies = (them[j].0 == 0) & (mine[j].0 & masks[k] != 0);
                let take = qualifies & ((diff < best[j]) | (was[j] == UNCLAIMED));
                out[j] = if take { claim_k } else { was[j] };
                best[j] = if take { diff } else { best[j] };
            }
            std::mem::swap(&mut before, &mut after);
        }
        for ((c, &was), cell) in claim[row].iter_mut().zip(&before).zip(cells) {
            *c = if cell.0 == 0 { ARROWLESS } else { was };
        }
    }
    claim
}

/// Consumption repeats while it makes progress, up to this many rounds: a point next to a
/// consumed point can join the grown region in the next round.
const CONSUMPTION_ROUNDS: usize = 4;

/// Step 5, in rounds. Within a round a point only joins a region that was more than one cell
/// when the round began (the joins are applied after the scan), so points never chain into
/// regions of points.
fn consume(
    cells: &Cells,
    runs: &Runs,
    consume_gradient: u8,
    sets: &mut UnionFind,
    uniform_root: &mut [bool],
) {
    let (w, h, px, code, claimed) = (cells.w, cells.h, cells.px, cells.code, &cells.claimed);
    let (run_of, run_start) = (&runs.run_of, &runs.start);
    let limit = consume_gradient;
    if w == 0 {
        return;
    }
    // Points (a point is a run of one cell that is a set of its own), with their candidate
    // edges. A dot (arrows on all four edges, all out or all in) is a feature at the
    // resolution, not a trendless gradient: it keeps its identity. The runs that may be points
    // are gathered first, branch-free (whether a run is one is a coin toss), in raster order.
    let count = run_start.len() - 1;
    let mut maybe = vec![0u32; count];
    let mut found = 0;
    for r in 0..count as u32 {
        let c = code[run_start[r as usize] as usize].0;
        maybe[found] = r;
        found += (sets.is_singleton(r) & (c != 0x55) & (c != 0xAA)) as usize;
    }
    let mut points: Vec<Point> = Vec::new();
    // The runs come in raster order: the line is followed, not divided out.
    let mut y = 0;
    for &r in &maybe[..found] {
        let i = run_start[r as usize] as usize;
        while i >= (y + 1) * w {
            y += 1;
        }
        let x = i - y * w;
        // The edges a point may be consumed across, keyed by gradient and then by the
        // order the scan weighs them in (north, east, south, west): the weakest edge to a
        // region of more than one cell wins, ties to the earlier. Branch-free (points are
        // many and their edges a coin toss): a missing neighbour reads the cell itself and
        // is then masked off.
        let (this, cell) = (px[i], code[i]);
        let key = |order: u64, step: ArrowDirection, q: Option<usize>| -> u64 {
            let (exists, q) = (q.is_some(), q.unwrap_or(i));
            let gradient = this.abs_diff(px[q]);
            // Into a uniform region only across an arrowless edge.
            let open = !(claimed[q] & cell.has_arrow(step));
            let key = ((gradient as u64) << 2 | order) << 32 | (q + w - i) as u64;
            if exists & open & (gradient <= limit) {
                key
            } else {
                u64::MAX
            }
        };
        let mut c = [
            key(0, ArrowDirection::North, (y > 0).then(|| i - w)),
            key(1, ArrowDirection::East, (x + 1 < w).then(|| i + 1)),
            key(2, ArrowDirection::South, (y + 1 < h).then(|| i + w)),
            key(3, ArrowDirection::West, (x > 0).then(|| i - 1)),
        ];
        // Sorted by a network of five compare-exchanges.
        for (a, b) in [(0, 1), (2, 3), (0, 2), (1, 3), (1, 2)] {
            let (lo, hi) = (c[a].min(c[b]), c[a].max(c[b]));
            (c[a], c[b]) = (lo, hi);
        }
        let point = Point {
            run: r,
            cell: i as u32,
            candidates: c,
        };
        if point.candidates[0] != u64::MAX {
            points.push(point);
        }
    }
    // (point, the neighbour cell's run, the neighbour's root when the round began)
    let mut joins: Vec<(u32, u32, u32)> = Vec::new();
    // Per run: a point consumed in the last round, whose joins are `last`.
    let mut consumed = vec![false; count];
    let mut last: Vec<(u32, u32, u32)> = Vec::new();
    let neighbour = |point: &Point, key: u64| point.cell as usize + (key as u32) as usize - w;
    for round in 0..CONSUMPTION_ROUNDS {
        joins.clear();
        // The joins wait until the scan is over: finds within the scan see the round's start.
        for point in &points {
            let candidates = point.candidates.iter().take_while(|&&key| key != u64::MAX);
            // After the first round a point chooses, or fails to find, the same neighbour as
            // in the last, unless one of its neighbours was a point the last round consumed:
            // a neighbour of more than one cell stays so, and a region that forbade a union
            // forbids it still.
            if round > 0
                && !candidates
                    .clone()
                    .any(|&key| consumed[run_of[neighbour(point, key)] as usize])
            {
                continue;
            }
            for &key in candidates {
                let q = neighbour(point, key);
                let root = sets.find(run_of[q]);
                if sets.size_of_root(root) >= 2 {
                    joins.push((point.run, run_of[q], root));
                    break;
                }
            }
        }
        if joins.is_empty() {
            break;
        }
        for &(p, q, target) in &joins {
            let target_uniform = uniform_root[target as usize];
            if let Some(root) = sets.union(p, q) {
                uniform_root[root as usize] = target_uniform;
            }
        }
        points.retain(|point| sets.is_singleton(point.run));
        for &(p, _, _) in &last {
            consumed[p as usize] = false;
        }
        for &(p, _, _) in &joins {
            consumed[p as usize] = !sets.is_singleton(p);
        }
        std::mem::swap(&mut last, &mut joins);
    }
}

/// A point that consumption may join to a neighbour: its run and cell, and its candidate edges,
/// best first. Each key holds the edge's gradient and order of preference (the high word) and
/// the neighbour's offset from the cell plus the line width (the low word); `u64::MAX` for
/// none.
struct Point {
    run: u32,
    cell: u32,
    candidates: [u64; 4],
}
