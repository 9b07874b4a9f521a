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
//! cannot depend on the order of the links: they are made in one raster scan. Steps 4 and 5,
//! whose constraints and sizes do depend on order, follow in the thesis's order.
//!
//! The result is a label per pixel: every pixel in exactly one region, regions numbered by
//! LOCATION (top-down, then left-to-right).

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

/// Regions as labels: `labels[y * width + x]` is the region of pixel (x, y).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Grouping {
    pub width: usize,
    pub height: usize,
    pub labels: Vec<u32>,
    /// Per region: true for a region of uniform intensity.
    pub uniform: Vec<bool>,
}

impl Grouping {
    pub fn region_count(&self) -> usize {
        self.uniform.len()
    }
}

/// Groups the cells of `image` (with its `arrows`) into regions.
pub fn group(image: &GrayImage, arrows: &GradientArrows, params: GroupingParams) -> Grouping {
    let (w, h) = (arrows.width, arrows.height);
    let px = image.as_raw();
    let code = &arrows.cells;
    let claim = claims(px, code, w, h);
    let claimed: Vec<bool> = claim.iter().map(|&c| c != UNCLAIMED).collect();
    let contrast = params.contrast as i32;
    // Step 3's smoothness of the 4-pixel line P1 a b P4 across the arrow between a and b.
    let smooth = |a: usize, b: usize, far_a: Option<usize>, far_b: Option<usize>| -> bool {
        let (Some(p1), Some(p4)) = (far_a, far_b) else {
            return true;
        };
        if claimed[p1] || claimed[p4] {
            return true;
        }
        let d1 = px[p1] as i32 - px[a] as i32;
        let d2 = px[a] as i32 - px[b] as i32;
        let d3 = px[b] as i32 - px[p4] as i32;
        let monotone = (d1 > 0 && d2 > 0 && d3 > 0) || (d1 < 0 && d2 < 0 && d3 < 0);
        monotone && (d1 + d3 - 2 * d2).abs() < 2 * contrast
    };
    // Steps 1-3 link 4-neighbours a (west or north) and b: arrowless with arrowless (1), an
    // arrowless cell with the arrow cell that extends into it (2), two cells of change (3).
    // Links of the same kind never join cells of different kinds, so a set is uniform exactly
    // when its cells are claimed, and the sets are the connected components of the links.
    let linked = |a: usize, b: usize, across: ArrowDirection, far_a, far_b| -> bool {
        let (ca, cb) = (claim[a], claim[b]);
        if ca == ARROWLESS {
            cb == ARROWLESS || cb == EXTENDS + across.opposite() as u8
        } else if cb == ARROWLESS {
            ca == EXTENDS + across as u8
        } else {
            ca == UNCLAIMED
                && cb == UNCLAIMED
                && code[a].hamming(code[b]) <= 1
                && (!code[a].has_arrow(across) || smooth(a, b, far_a, far_b))
        }
    };
    // One raster scan: a cell joins the region of its west neighbour (whose root the scan
    // holds) and is united with its north neighbour's. No constraint exists yet.
    let mut sets = UnionFind::new(w * h);
    for y in 0..h {
        let mut west_root = 0u32;
        for x in 0..w {
            let i = y * w + x;
            let west = x > 0
                && linked(
                    i - 1,
                    i,
                    ArrowDirection::East,
                    (x >= 2).then(|| i - 2),
                    (x + 1 < w).then(|| i + 1),
                );
            let north = y > 0
                && linked(
                    i - w,
                    i,
                    ArrowDirection::South,
                    (y >= 2).then(|| i - 2 * w),
                    (y + 1 < h).then(|| i + w),
                );
            west_root = match (west, north) {
                (false, false) => i as u32,
                (true, false) => {
                    sets.attach(i as u32, west_root);
                    west_root
                }
                (false, true) => {
                    let root = sets.find((i - w) as u32);
                    sets.attach(i as u32, root);
                    root
                }
                (true, true) => {
                    sets.attach(i as u32, west_root);
                    sets.union(i as u32, (i - w) as u32).unwrap_or(west_root)
                }
            };
        }
    }
    // Per root: region of uniform intensity?
    let mut uniform_root = claimed.clone();

    // 4. Diagonal cells, without intersecting regions.
    for y in 0..h.saturating_sub(1) {
        for x in 0..w - 1 {
            let (a, b) = (y * w + x, y * w + x + 1);
            let (c, d) = (a + w, b + w);
            let linkable = |p: usize, q: usize, sets: &mut UnionFind| {
                !claimed[p]
                    && !claimed[q]
                    && code[p].hamming(code[q]) <= 1
                    && sets.find(p as u32) != sets.find(q as u32)
            };
            let main = linkable(a, d, &mut sets);
            let anti = linkable(b, c, &mut sets);
            let (p, q, r, s) = match (main, anti) {
                (true, false) => (a, d, b, c),
                (false, true) => (b, c, a, d),
                _ => continue,
            };
            if sets.find(r as u32) == sets.find(s as u32) {
                continue;
            }
            if sets.union(p as u32, q as u32).is_some() {
                sets.forbid(r as u32, s as u32);
            }
        }
    }

    // 5. Consumption of weak point regions.
    if params.consume_gradient > 0 {
        consume(
            px,
            code,
            w,
            h,
            params.consume_gradient,
            &claimed,
            &mut sets,
            &mut uniform_root,
        );
    }

    // Number regions by LOCATION: a region's root is its first cell in raster order.
    let roots = sets.roots();
    let mut labels = vec![0u32; w * h];
    let mut uniform = Vec::new();
    for i in 0..w * h {
        let root = roots[i] as usize;
        labels[i] = if root == i {
            uniform.push(uniform_root[i]);
            (uniform.len() - 1) as u32
        } else {
            labels[root]
        };
    }
    Grouping {
        width: w,
        height: h,
        labels,
        uniform,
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
    for y in 0..h {
        for x in 0..w {
            let i = y * w + x;
            let cell = code[i].0;
            if cell == 0 {
                claim[i] = ARROWLESS;
                continue;
            }
            let neighbours = [
                if y > 0 { i - w } else { i },
                if x > 0 { i - 1 } else { i },
                if x + 1 < w { i + 1 } else { i },
                if y + 1 < h { i + w } else { i },
            ];
            // Closest in intensity; ties go to the earlier step. (A missing neighbour is the
            // cell itself, which has arrows and so never qualifies.)
            let (mut best, mut best_diff) = (UNCLAIMED, i16::MAX);
            for k in 0..4 {
                let u = neighbours[k];
                if code[u].0 == 0 && cell & masks[k] != 0 {
                    let diff = (px[i] as i16 - px[u] as i16).abs();
                    if diff < best_diff {
                        (best, best_diff) = (EXTENDS + steps[k] as u8, diff);
                    }
                }
            }
            claim[i] = best;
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
#[allow(clippy::too_many_arguments)]
fn consume(
    px: &[u8],
    code: &[ArrowCell],
    w: usize,
    h: usize,
    consume_gradient: u8,
    claimed: &[bool],
    sets: &mut UnionFind,
    uniform_root: &mut [bool],
) {
    // A dot (arrows on all four edges, all out or all in) is a feature at the resolution, not
    // a trendless gradient: it keeps its identity.
    let mut points: Vec<u32> = (0..(w * h) as u32)
        .filter(|&i| {
            sets.is_singleton(i) && code[i as usize].0 != 0x55 && code[i as usize].0 != 0xAA
        })
        .collect();
    let limit = consume_gradient as i16;
    // (point, neighbour cell, the neighbour's root when the round began)
    let mut joins: Vec<(u32, u32, u32)> = Vec::new();
    for _ in 0..CONSUMPTION_ROUNDS {
        joins.clear();
        // The joins wait until the scan is over: finds within the scan see the round's start.
        for &p in &points {
            let i = p as usize;
            let (x, y) = (i % w, i / w);
            // The weakest edge to a neighbouring region of more than one cell.
            let mut best: Option<(i16, usize, u32)> = None;
            for (step, q) in [
                (ArrowDirection::North, (y > 0).then(|| i - w)),
                (ArrowDirection::East, (x + 1 < w).then(|| i + 1)),
                (ArrowDirection::South, (y + 1 < h).then(|| i + w)),
                (ArrowDirection::West, (x > 0).then(|| i - 1)),
            ] {
                let Some(q) = q else { continue };
                // Into a uniform region only across an arrowless edge.
                if claimed[q] && code[i].has_arrow(step) {
                    continue;
                }
                let gradient = (px[i] as i16 - px[q] as i16).abs();
                if gradient > limit || best.is_some_and(|(g, _, _)| gradient >= g) {
                    continue;
                }
                let root = sets.find(q as u32);
                if sets.size_of_root(root) >= 2 {
                    best = Some((gradient, q, root));
                }
            }
            if let Some((_, q, root)) = best {
                joins.push((p, q as u32, root));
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
        points.retain(|&p| sets.is_singleton(p));
    }
}
