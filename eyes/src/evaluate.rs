//! Thesis III D: feature match evaluation — the match evaluator.
//!
//! Given the left and right parts of a hypothetical match, it answers "is the match possible?"
//! and, if so, its local doubt, contextual doubt, total doubt, minimum disparity, the neighbour
//! pairs of the cohesion test and the occlusion excuses, stopping early when a bound is passed.
//!
//! Readings chosen where the text is silent or its figures are missing:
//! - H, the match's height, counts lines: (BOTTOM_L max BOTTOM_R) − (TOP_L min TOP_R) + 1, so a
//!   one-line match has H = 1 (the printed formula would give 0).
//! - A line is the span from its west-most to its east-most part pixel; gaps between parts on
//!   a line are exclusively virtual ("virtually spliced", exception 3). Appendix 3's
//!   distribution of several intervals per line is not yet built.
//! - Widening (exception 2): an edge pair whose disparity is negative, or above the maximum
//!   disparity, is brought into range by moving the edge of one image outward, never inward:
//!   the virtual image is never smaller than the actual one.
//! - The geometric doubt of a line sums both images' W_O/W_V and is capped at 10/H per line, so
//!   that its total stays within [0, 10].
//! - Disparity smoothness needs three consecutive lines fusible on the same side; its doubt
//!   takes what the geometric doubt left of the line's 10/H, and P is the mean over lines of
//!   the fraction still left (III D, page 55).
//! - TOTAL_AREA is the sum of the left and right parts' areas, so ARROWS_PER_PIXEL ≤ 2. Arrows
//!   "conjured up" along the interface of touching parts are not added yet.
//! - The neighbour on a side of a line is the region of the pixel just beyond the line's
//!   west-most (east-most) part pixel; beyond the image border there is none, and that side is
//!   never cohesive. The "virtual disparity" of an occluded line is the match's minimum
//!   disparity, as implemented in the thesis; a line present in one image only is placed in the
//!   other image at that disparity to find its possible occluders.

use crate::view::View;
use protocol::Side;

/// The upper bound of local and of contextual doubt; total doubt lies in [0, 2 × MAX_DOUBT].
pub const MAX_DOUBT: f64 = 10.0;

/// Identifies a match (a steregion) of the current fusion state.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct MatchId(pub u32);

/// What the evaluator needs to know of the current fusion: which regions are bound to which
/// matches, and those matches' local doubts and minimum disparities.
pub trait Context {
    fn match_of(&self, side: Side, region: u32) -> Option<MatchId>;
    fn local_doubt(&self, m: MatchId) -> f64;
    fn minimum_disparity(&self, m: MatchId) -> u32;
}

/// The context in which nothing is matched yet.
pub struct NoContext;

impl Context for NoContext {
    fn match_of(&self, _: Side, _: u32) -> Option<MatchId> {
        None
    }
    fn local_doubt(&self, _: MatchId) -> f64 {
        MAX_DOUBT
    }
    fn minimum_disparity(&self, _: MatchId) -> u32 {
        0
    }
}

#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EvaluatorParams {
    /// The largest disparity fusible (the range of convergence).
    pub max_disparity: u32,
}

/// The parts of a hypothetical match: region identifiers of the left and right networks.
#[derive(Debug, Clone, Copy)]
pub struct Hypothesis<'h> {
    pub left: &'h [u32],
    pub right: &'h [u32],
}

/// Upper bounds for acceptable doubt: evaluation stops as soon as one is exceeded.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Bounds {
    pub local: f64,
    pub total: f64,
}

impl Bounds {
    pub const NONE: Bounds = Bounds {
        local: f64::INFINITY,
        total: f64::INFINITY,
    };
}

/// NEIGHBOR_PAIRS: two neighbours, one from each image, that face the match on the same side
/// of the same lines; the pair is cohesive with the match when they are bound to one match.
#[derive(Debug, Clone, PartialEq)]
pub struct NeighborPair {
    pub left: Option<u32>,
    pub right: Option<u32>,
    /// The proportion of the match's vertical boundaries across which they face it.
    pub doubt_factor: f64,
}

/// OCCLUSION_EXCUSES: regions of one image that could hide part of the match there.
#[derive(Debug, Clone, PartialEq)]
pub struct OcclusionExcuse {
    /// The image whose regions are the occluders.
    pub side: Side,
    /// Ascending; empty when nothing could excuse the part (never holds).
    pub occluders: Vec<u32>,
    /// The proportion of the match's virtual height that must be occluded by them.
    pub doubt_factor: f64,
}

/// The fused boundary points of one line: (column left, column right) of the west and the east
/// boundary, where that boundary is fusible.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct FusedLine {
    pub line: u32,
    pub west: Option<(u32, u32)>,
    pub east: Option<(u32, u32)>,
}

/// What the evaluator returns for a possible match within its bounds.
#[derive(Debug, Clone, PartialEq)]
pub struct Evaluation {
    pub local_doubt: f64,
    pub contextual_doubt: f64,
    pub total_doubt: f64,
    /// The least disparity among the fusible boundaries.
    pub minimum_disparity: u32,
    pub neighbor_pairs: Vec<NeighborPair>,
    pub occlusion_excuses: Vec<OcclusionExcuse>,
    pub lines: Vec<FusedLine>,
    /// H, in lines.
    pub height: u32,
}

/// A line's actual span in one image: west-most and east-most part pixels, and how many
/// pixels of the parts lie between them.
#[derive(Debug, Clone, Copy)]
struct Span {
    west: i64,
    east: i64,
    covered: i64,
}

fn line_span(view: &View, parts: &[u32], line: u32) -> Option<Span> {
    let mut span: Option<Span> = None;
    for &r in parts {
        for iv in view.intervals_on(r, line) {
            let (w, e) = (iv.start as i64, iv.end as i64);
            let s = span.get_or_insert(Span {
                west: w,
                east: e,
                covered: 0,
            });
            s.west = s.west.min(w);
            s.east = s.east.max(e);
            s.covered += e - w + 1;
        }
    }
    span
}

/// The geometry of one line of the match.
#[derive(Debug, Clone, Copy)]
struct Line {
    y: u32,
    left: Option<Span>,
    right: Option<Span>,
    /// Disparity of the west / east boundary where fusible.
    west: Option<i64>,
    east: Option<i64>,
    /// Virtual widths and exclusively virtual pixel counts (left, right).
    virtual_width: (i64, i64),
    occluded: (i64, i64),
    possible: bool,
    /// Doubt of this line so far (geometric, then smoothness), within 10/H.
    doubt: f64,
}

fn geometry(y: u32, left: Option<Span>, right: Option<Span>, max_d: i64, per_line: f64) -> Line {
    let mut line = Line {
        y,
        left,
        right,
        west: None,
        east: None,
        virtual_width: (0, 0),
        occluded: (0, 0),
        possible: false,
        doubt: per_line,
    };
    let (Some(l), Some(r)) = (left, right) else {
        // Exclusively virtual in at least one image: the whole line must be occluded.
        return line;
    };
    let (mut vlw, mut vle, mut vrw, mut vre) = (l.west, l.east, r.west, r.east);
    let dw = l.west - r.west;
    if dw < 0 {
        vrw = l.west;
    } else if dw > max_d {
        vlw = r.west + max_d;
    } else {
        line.west = Some(dw);
    }
    let de = l.east - r.east;
    if de < 0 {
        vle = r.east;
    } else if de > max_d {
        vre = l.east - max_d;
    } else {
        line.east = Some(de);
    }
    let (wl, wr) = (vle - vlw + 1, vre - vrw + 1);
    line.virtual_width = (wl, wr);
    line.occluded = (wl - l.covered, wr - r.covered);
    line.possible = l.east >= r.west && l.west - r.east <= max_d;
    let share = line.occluded.0 as f64 / wl as f64 + line.occluded.1 as f64 / wr as f64;
    line.doubt = per_line * share.min(1.0);
    line
}

/// Evaluates the hypothetical match `hypothesis` in `context`; `None` if it is impossible or
/// exceeds `bounds`.
pub fn evaluate(
    left: &View,
    right: &View,
    hypothesis: Hypothesis,
    params: EvaluatorParams,
    context: &impl Context,
    bounds: Bounds,
) -> Option<Evaluation> {
    if hypothesis.left.is_empty() || hypothesis.right.is_empty() {
        return None;
    }
    let extent = |view: &View, parts: &[u32]| {
        let top = parts
            .iter()
            .map(|&r| view.region(r).location.line)
            .min()
            .expect("parts");
        let bottom = parts
            .iter()
            .map(|&r| view.region(r).bottom)
            .max()
            .expect("parts");
        (top, bottom)
    };
    let (lt, lb) = extent(left, hypothesis.left);
    let (rt, rb) = extent(right, hypothesis.right);
    let (top, bottom) = (lt.min(rt), lb.max(rb));
    let height = bottom - top + 1;
    let per_line = MAX_DOUBT / height as f64;
    let max_d = params.max_disparity as i64;

    // Geometric invariance, line by line, with early termination.
    let mut lines = Vec::with_capacity(height as usize);
    let mut geometric = 0.0;
    for y in top..=bottom {
        let line = geometry(
            y,
            line_span(left, hypothesis.left, y),
            line_span(right, hypothesis.right, y),
            max_d,
            per_line,
        );
        geometric += line.doubt;
        if geometric > bounds.local {
            return None;
        }
        lines.push(line);
    }
    if !lines.iter().any(|l| l.possible) {
        return None;
    }
    let minimum_disparity = lines
        .iter()
        .flat_map(|l| [l.west, l.east])
        .flatten()
        .min()
        .or_else(|| {
            lines
                .iter()
                .filter(|l| l.possible)
                .map(|l| (l.left.unwrap().west - l.right.unwrap().east).max(0))
                .min()
        })
        .expect("a possible line") as u32;

    // Disparity smoothness along the vertical boundaries.
    for i in 1..lines.len().saturating_sub(1) {
        let trend = |side: fn(&Line) -> Option<i64>| -> f64 {
            match (side(&lines[i - 1]), side(&lines[i]), side(&lines[i + 1])) {
                (Some(a), Some(b), Some(c)) => ((a + c) as f64 / 2.0 - b as f64).abs(),
                _ => 0.0,
            }
        };
        let dif = trend(|l| l.west) + trend(|l| l.east);
        if dif == 0.0 {
            continue;
        }
        let line = &mut lines[i];
        let (wl, wr) = line.virtual_width;
        let (fl, fr) = (wl - line.occluded.0, wr - line.occluded.1);
        let rough = per_line
            * ((dif / 2.0).min(fl as f64) / wl as f64 + (dif / 2.0).min(fr as f64) / wr as f64);
        line.doubt = (line.doubt + rough).min(per_line);
    }
    let shape_doubt: f64 = lines.iter().map(|l| l.doubt).sum();
    let p = lines.iter().map(|l| 1.0 - l.doubt / per_line).sum::<f64>() / lines.len() as f64;

    // Tie breakers: average intensity and shade vectors, area to area.
    let composite = |view: &View, parts: &[u32]| {
        let mut area = 0.0;
        let mut intensity = 0.0;
        let mut shade = [(0.0f64, 0.0f64); 4];
        for &r in parts {
            let region = view.region(r);
            area += region.area as f64;
            intensity += region.area as f64 * region.intensity as f64;
            for (k, entry) in region.shade_vector.0.iter().enumerate() {
                shade[k].0 += entry.count as f64;
                shade[k].1 += entry.count as f64 * entry.intensity as f64;
            }
        }
        (area, intensity / area, shade)
    };
    let (al, il, sl) = composite(left, hypothesis.left);
    let (ar, ir, sr) = composite(right, hypothesis.right);
    let total_area = al + ar;
    let shade_dif: f64 = (0..4).map(|k| (sl[k].1 - sr[k].1).abs()).sum::<f64>() * MAX_DOUBT
        / (4.0 * total_area * 255.0);
    let int_dif = (il - ir).abs() * MAX_DOUBT / 255.0;
    let arrows_per_pixel: f64 = (0..4).map(|k| sl[k].0 + sr[k].0).sum::<f64>() / total_area;
    let intensity_doubt =
        (shade_dif + int_dif * (1.0 - arrows_per_pixel / 4.0)).clamp(0.0, MAX_DOUBT);
    let local_doubt = (shape_doubt + p * intensity_doubt).min(MAX_DOUBT);
    if local_doubt > bounds.local {
        return None;
    }

    // The context: neighbour pairs on fusible sides, occlusion excuses elsewhere.
    let half = 1.0 / (2.0 * height as f64);
    let mut pairs: Vec<(Option<u32>, Option<u32>)> = Vec::new();
    let mut pair_factors: Vec<f64> = Vec::new();
    let mut excuses: Vec<(Side, Vec<u32>)> = Vec::new();
    let mut excuse_factors: Vec<f64> = Vec::new();
    let mut add_pair =
        |pair: (Option<u32>, Option<u32>), factor: f64| match pairs.iter().position(|p| *p == pair)
        {
            Some(k) => pair_factors[k] += factor,
            None => {
                pairs.push(pair);
                pair_factors.push(factor);
            }
        };
    let mut add_excuse =
        |excuse: (Side, Vec<u32>), factor: f64| match excuses.iter().position(|e| *e == excuse) {
            Some(k) => excuse_factors[k] += factor,
            None => {
                excuses.push(excuse);
                excuse_factors.push(factor);
            }
        };
    let occluders = |view: &View, parts: &[u32], y: u32, from: i64, to: i64| -> Vec<u32> {
        let mut found: Vec<u32> = (from.max(0)..=to.min(view.width() as i64 - 1))
            .filter_map(|x| view.region_at(y as i64, x))
            .filter(|q| !parts.contains(q))
            .collect();
        found.sort_unstable();
        found.dedup();
        found
    };
    let d = minimum_disparity as i64;
    let mut fused = Vec::new();
    for line in &lines {
        let y = line.y;
        match (line.left, line.right) {
            (Some(l), Some(r)) => {
                if line.west.is_some() {
                    add_pair(
                        (
                            left.region_at(y as i64, l.west - 1),
                            right.region_at(y as i64, r.west - 1),
                        ),
                        half,
                    );
                } else if l.west < r.west {
                    add_excuse(
                        (
                            Side::Right,
                            occluders(right, hypothesis.right, y, l.west, r.west - 1),
                        ),
                        half,
                    );
                } else {
                    add_excuse(
                        (
                            Side::Left,
                            occluders(left, hypothesis.left, y, r.west + max_d, l.west - 1),
                        ),
                        half,
                    );
                }
                if line.east.is_some() {
                    add_pair(
                        (
                            left.region_at(y as i64, l.east + 1),
                            right.region_at(y as i64, r.east + 1),
                        ),
                        half,
                    );
                } else if l.east < r.east {
                    add_excuse(
                        (
                            Side::Left,
                            occluders(left, hypothesis.left, y, l.east + 1, r.east),
                        ),
                        half,
                    );
                } else {
                    add_excuse(
                        (
                            Side::Right,
                            occluders(right, hypothesis.right, y, r.east + 1, l.east - max_d),
                        ),
                        half,
                    );
                }
                let point = |dsp: Option<i64>, xl: i64| dsp.map(|dd| (xl as u32, (xl - dd) as u32));
                if line.west.is_some() || line.east.is_some() {
                    fused.push(FusedLine {
                        line: y,
                        west: point(line.west, l.west),
                        east: point(line.east, l.east),
                    });
                }
            }
            (Some(l), None) => add_excuse(
                (
                    Side::Right,
                    occluders(right, hypothesis.right, y, l.west - d, l.east - d),
                ),
                2.0 * half,
            ),
            (None, Some(r)) => add_excuse(
                (
                    Side::Left,
                    occluders(left, hypothesis.left, y, r.west + d, r.east + d),
                ),
                2.0 * half,
            ),
            (None, None) => add_excuse((Side::Left, Vec::new()), 2.0 * half),
        }
    }
    let neighbor_pairs: Vec<NeighborPair> = pairs
        .into_iter()
        .zip(pair_factors)
        .map(|((left, right), doubt_factor)| NeighborPair {
            left,
            right,
            doubt_factor,
        })
        .collect();
    let occlusion_excuses: Vec<OcclusionExcuse> = excuses
        .into_iter()
        .zip(excuse_factors)
        .map(|((side, occluders), doubt_factor)| OcclusionExcuse {
            side,
            occluders,
            doubt_factor,
        })
        .collect();
    let contextual = contextual_doubt(
        &neighbor_pairs,
        &occlusion_excuses,
        minimum_disparity,
        context,
    );
    let total_doubt = local_doubt + contextual;
    if total_doubt > bounds.total {
        return None;
    }
    Some(Evaluation {
        local_doubt,
        contextual_doubt: contextual,
        total_doubt,
        minimum_disparity,
        neighbor_pairs,
        occlusion_excuses,
        lines: fused,
        height,
    })
}

/// Contextual doubt (III D) of a match with these neighbour pairs and excuses, in the current
/// context. Skeptical: an unmatched neighbour is as bad as the worst context, so making a
/// match never raises a neighbour's doubt and breaking one never lowers it.
pub fn contextual_doubt(
    pairs: &[NeighborPair],
    excuses: &[OcclusionExcuse],
    minimum_disparity: u32,
    context: &impl Context,
) -> f64 {
    let cohesion: f64 = pairs
        .iter()
        .map(|pair| {
            let bound = match (pair.left, pair.right) {
                (Some(l), Some(r)) => match (
                    context.match_of(Side::Left, l),
                    context.match_of(Side::Right, r),
                ) {
                    (Some(a), Some(b)) if a == b => Some(context.local_doubt(a)),
                    _ => None,
                },
                _ => None,
            };
            pair.doubt_factor * bound.unwrap_or(MAX_DOUBT)
        })
        .sum();
    let occlusion: f64 = excuses
        .iter()
        .map(|excuse| {
            let best = excuse
                .occluders
                .iter()
                .filter_map(|&q| context.match_of(excuse.side, q))
                .filter(|&m| context.minimum_disparity(m) >= minimum_disparity)
                .map(|m| context.local_doubt(m))
                .fold(None, |best: Option<f64>, l| {
                    Some(best.map_or(l, |b| b.min(l)))
                });
            excuse.doubt_factor * best.unwrap_or(MAX_DOUBT)
        })
        .sum();
    (cohesion + occlusion).min(MAX_DOUBT)
}
