//! IV, the refinement of 3-BUILD the thesis designed with the *nearest* relation but did not
//! build: "the surface scope of a match should correspond to the contextual scope of the
//! match". Three rules, applied line by line to the rungs of all matches, west to east:
//!
//! - *Welding.* Two matches whose boundaries touch (adjacent pixels) and are cohesive there
//!   (disparities within `cohesion_px`) share one vertex, so that the mold has no crack
//!   between them.
//! - *Reaching out.* Two cohesive matches facing each other across at most `reach_px`
//!   unmatched pixels (the reach of the nearest relation, Appendix 2) are joined by a rung that
//!   belongs to the smaller of them: "the dot's polygon(s) should extend outward to cohesive
//!   neighbors" rather than covering only the interior of each dot.
//! - *Holes and mounds.* "If a single large region is a hole or a mound, the matches of regions
//!   inside of it define the interior contour": a rung of a larger match that lies between two
//!   smaller matches that are cohesive with each other but not with it is dissolved, and the two
//!   are joined instead.
//!
//! Reading: cohesion here is geometric (the disparities where the boundaries face each other),
//! as the fused points are all 3-BUILD receives; "smaller" counts fused points.

use crate::outline::{Rung, StereoVertex};

/// The rules' distances, in pixels of the fused images (the fusion's points' unit).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ScopeParams {
    /// Largest disparity difference (pixels) at which two facing boundaries are cohesive.
    pub cohesion_px: f64,
    /// Widest gap (pixels) a match reaches across to a cohesive neighbour; 0 disables reaching
    /// out and the hole-or-mound rule (welding stays).
    pub reach_px: u32,
}

/// The widest gap reached across, in pixels of the input images: the nearest relation's 16
/// cells at the thesis's working size (block 4 of the 450-pixel Middlebury pairs, where the
/// rule was built and measured). A gap between two surfaces is a distance in the scene's
/// image, so a fusion at another block reaches as far in the input image: at full size four
/// times as many fused pixels (session 32: with 16 there, full-size Cones' mold missed 4.5 %
/// of its pixels in cohesive gaps of 17–64 pixels).
pub const REACH_INPUT_PX: u32 = 64;

/// The cohesion, in pixels of disparity of the input images. Two facing boundaries of one
/// surface differ by what the surface's slant over the gap and the points' error make, which
/// are the scene's, not the block's; at the working size the step of the fused disparities
/// (4 input pixels) is the larger ([`ScopeParams::at_block`]). Measured at full size against 1
/// and 4 (ARCHITECTURE.md, "3-BUILD"): 4 covers more of Cones and Teddy but fuses a random bar
/// stereogram's bars across their steps.
pub const COHESION_INPUT_PX: f64 = 2.0;

impl ScopeParams {
    /// The rules for a fusion of images block-averaged `block`×`block`: the input-pixel
    /// distances above in its pixels, the cohesion never under one fused pixel (the step of
    /// its integer disparities).
    pub fn at_block(block: u32) -> Self {
        ScopeParams {
            cohesion_px: (COHESION_INPUT_PX / block.max(1) as f64).max(1.0),
            reach_px: reach_at_block(REACH_INPUT_PX, block),
        }
    }
}

/// A reach of `input_px` pixels of the input images in pixels of images block-averaged
/// `block`×`block`, to the nearest.
pub fn reach_at_block(input_px: u32, block: u32) -> u32 {
    let block = block.max(1);
    (input_px + block / 2) / block
}

impl Default for ScopeParams {
    /// At the images' own size ([`ScopeParams::at_block`] 1).
    fn default() -> Self {
        ScopeParams::at_block(1)
    }
}

/// What the surface scope changed.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct ScopeStats {
    pub welds: u32,
    pub reaches: u32,
    pub dissolved: u32,
}

/// Applies the three rules. `size[s]` is the number of fused points of steregion `s`. Returns
/// the new rungs (vertex ids into the returned vertices) and what was done.
pub fn surface_scope(
    rungs: &[Rung],
    vertices: &[StereoVertex],
    size: &[u32],
    params: &ScopeParams,
) -> (Vec<Rung>, Vec<StereoVertex>, ScopeStats) {
    let mut stats = ScopeStats::default();
    // (The keys made once and the index among them, so that an unstable sort gives the stable
    // order.)
    let mut keyed: Vec<_> = (0..rungs.len())
        .map(|i| {
            let r = &rungs[i];
            (r.line, r.west_column, r.east_column, r.owner, i)
        })
        .collect();
    keyed.sort_unstable();
    let order: Vec<usize> = keyed.into_iter().map(|(.., i)| i).collect();
    let d = |v: u32| vertices[v as usize].disparity;
    let cohesive = |a: u32, b: u32| (d(a) - d(b)).abs() <= params.cohesion_px;
    let gap = |a: &Rung, b: &Rung| b.west_column as i64 - a.east_column as i64 - 1;
    let mut parent: Vec<u32> = (0..vertices.len() as u32).collect();
    let mut out = Vec::with_capacity(rungs.len());
    let mut line_start = 0;
    while line_start < order.len() {
        let line = rungs[order[line_start]].line;
        let mut line_end = line_start;
        while line_end < order.len() && rungs[order[line_end]].line == line {
            line_end += 1;
        }
        let mut row: Vec<Rung> = order[line_start..line_end]
            .iter()
            .map(|&i| rungs[i])
            .collect();
        if params.reach_px > 0 && row.len() >= 3 {
            let mut keep = vec![true; row.len()];
            for i in 1..row.len() - 1 {
                let (a, m, b) = (&row[i - 1], &row[i], &row[i + 1]);
                let larger = |x: &Rung| size[m.owner as usize] > size[x.owner as usize];
                if a.owner != m.owner
                    && b.owner != m.owner
                    && larger(a)
                    && larger(b)
                    && !cohesive(a.east, m.west)
                    && !cohesive(m.east, b.west)
                    && cohesive(a.east, b.west)
                    && (0..=params.reach_px as i64).contains(&gap(a, b))
                {
                    keep[i] = false;
                    stats.dissolved += 1;
                }
            }
            let mut k = 0;
            row.retain(|_| {
                k += 1;
                keep[k - 1]
            });
        }
        for i in 0..row.len() {
            out.push(row[i]);
            if i + 1 == row.len() {
                break;
            }
            let (a, b) = (row[i], row[i + 1]);
            if a.owner == b.owner || !cohesive(a.east, b.west) {
                continue;
            }
            match gap(&a, &b) {
                0 => {
                    let (x, y) = (find(&mut parent, a.east), find(&mut parent, b.west));
                    if x != y {
                        parent[x.max(y) as usize] = x.min(y);
                        stats.welds += 1;
                    }
                }
                g if g > 0 && g <= params.reach_px as i64 => {
                    let smaller_first =
                        (size[a.owner as usize], a.owner) <= (size[b.owner as usize], b.owner);
                    let (owner, partner) = if smaller_first {
                        (a.owner, b.owner)
                    } else {
                        (b.owner, a.owner)
                    };
                    out.push(Rung {
                        line,
                        west: a.east,
                        east: b.west,
                        west_column: a.east_column,
                        east_column: b.west_column,
                        owner,
                        partner: Some(partner),
                    });
                    stats.reaches += 1;
                }
                _ => {}
            }
        }
        line_start = line_end;
    }
    // Welded vertices become one, at the mean of their members.
    let mut sum = vec![(0.0, 0.0, 0.0, 0u32); vertices.len()];
    for v in 0..vertices.len() as u32 {
        let root = find(&mut parent, v) as usize;
        let p = &vertices[v as usize];
        let s = &mut sum[root];
        s.0 += p.line;
        s.1 += p.column_left;
        s.2 += p.disparity;
        s.3 += 1;
    }
    let mut index = vec![u32::MAX; vertices.len()];
    let mut welded = Vec::new();
    for (root, s) in sum.iter().enumerate() {
        if s.3 > 0 {
            index[root] = welded.len() as u32;
            let n = s.3 as f64;
            welded.push(StereoVertex {
                line: s.0 / n,
                column_left: s.1 / n,
                disparity: s.2 / n,
            });
        }
    }
    for r in &mut out {
        r.west = index[find(&mut parent, r.west) as usize];
        r.east = index[find(&mut parent, r.east) as usize];
    }
    (out, welded, stats)
}

fn find(parent: &mut [u32], mut v: u32) -> u32 {
    while parent[v as usize] != v {
        let up = parent[parent[v as usize] as usize];
        parent[v as usize] = up;
        v = up;
    }
    v
}

#[cfg(test)]
mod tests {
    use super::*;

    fn vertex(column: f64, disparity: f64) -> StereoVertex {
        StereoVertex {
            line: 0.0,
            column_left: column,
            disparity,
        }
    }

    fn rung(owner: u32, w: u32, e: u32, columns: (u32, u32)) -> Rung {
        Rung {
            line: 0,
            west: w,
            east: e,
            west_column: columns.0,
            east_column: columns.1,
            owner,
            partner: None,
        }
    }

    #[test]
    fn touching_cohesive_matches_share_a_vertex() {
        let vertices = [
            vertex(0.0, 5.0),
            vertex(9.0, 5.0),
            vertex(10.0, 6.0),
            vertex(20.0, 6.0),
        ];
        let rungs = [rung(0, 0, 1, (0, 9)), rung(1, 2, 3, (10, 20))];
        let (out, welded, stats) =
            surface_scope(&rungs, &vertices, &[2, 2], &ScopeParams::at_block(4));
        assert_eq!(stats.welds, 1);
        assert_eq!(welded.len(), 3);
        assert_eq!(out[0].east, out[1].west);
        assert_eq!(welded[out[0].east as usize].disparity, 5.5);
    }

    #[test]
    fn the_rules_reach_as_far_in_the_input_images_at_every_block() {
        let at = |block| {
            let p = ScopeParams::at_block(block);
            (p.reach_px, p.cohesion_px)
        };
        assert_eq!(at(1), (64, 2.0));
        assert_eq!(at(2), (32, 1.0));
        assert_eq!(at(3), (21, 1.0));
        assert_eq!(at(4), (16, 1.0));
        // Never cohesive under a step of the fused disparities.
        assert_eq!(at(8), (8, 1.0));
        assert_eq!(ScopeParams::default(), ScopeParams::at_block(1));
    }

    #[test]
    fn a_dot_reaches_out_but_not_across_a_depth_step() {
        let vertices = [
            vertex(0.0, 5.0),
            vertex(3.0, 5.0),
            vertex(10.0, 5.0),
            vertex(13.0, 5.0),
            vertex(20.0, 9.0),
            vertex(23.0, 9.0),
        ];
        let rungs = [
            rung(0, 0, 1, (0, 3)),
            rung(1, 2, 3, (10, 13)),
            rung(2, 4, 5, (20, 23)),
        ];
        let (out, _, stats) =
            surface_scope(&rungs, &vertices, &[2, 2, 2], &ScopeParams::at_block(4));
        assert_eq!(stats.reaches, 1);
        assert_eq!(out.len(), 4);
        let reach = out.iter().find(|r| r.partner.is_some()).unwrap();
        assert_eq!(
            (reach.west_column, reach.east_column, reach.owner),
            (3, 10, 0)
        );
    }

    #[test]
    fn a_large_region_between_cohesive_insiders_is_their_hole_or_mound() {
        // Dots at disparity 8 at 0..3 and 12..15; the large background match at disparity 2
        // between them.
        let vertices = [
            vertex(0.0, 8.0),
            vertex(3.0, 8.0),
            vertex(4.0, 2.0),
            vertex(11.0, 2.0),
            vertex(12.0, 8.0),
            vertex(15.0, 8.0),
        ];
        let rungs = [
            rung(0, 0, 1, (0, 3)),
            rung(9, 2, 3, (4, 11)),
            rung(1, 4, 5, (12, 15)),
        ];
        let mut size = vec![2; 10];
        size[9] = 500;
        let (out, _, stats) = surface_scope(&rungs, &vertices, &size, &ScopeParams::at_block(4));
        assert_eq!((stats.dissolved, stats.reaches), (1, 1));
        assert!(out.iter().all(|r| r.owner != 9));
        let off = ScopeParams {
            reach_px: 0,
            ..ScopeParams::at_block(4)
        };
        let (out, _, stats) = surface_scope(&rungs, &vertices, &size, &off);
        assert_eq!((stats.dissolved, stats.reaches, out.len()), (0, 0, 3));
    }
}
