//! Thesis III D: feature match evaluation — the match evaluator.
//!
//! Given the left and right parts of a hypothetical match, it answers "is the match possible?"
//! and, if so, its local doubt, contextual doubt, total doubt, minimum disparity, the neighbour
//! pairs of the cohesion test and the occlusion excuses, stopping early when a bound is passed.
//!
//! Readings chosen where the text is silent or its figures are missing:
//! - H, the match's height, counts lines: (BOTTOM_L max BOTTOM_R) − (TOP_L min TOP_R) + 1, so a
//!   one-line match has H = 1 (the printed formula would give 0).
//! - Several intervals on a line (Appendix 3): the parts' intervals (touching ones merged) are
//!   distributed in west-to-east order into groups, each one interval of one image against
//!   one or more consecutive intervals of the other; a gap inside a group is exclusively virtual
//!   (spliced, exception 3), a gap between groups is not (the hole of a region with insiders).
//!   The distribution chosen is the least doubtful locally counting only exclusively virtual
//!   area (the thesis's implementation), found by dynamic programming; a line's geometric
//!   doubt is the mean over its groups (refinement 1: each interval's share is normalised by
//!   the number of intervals). Lines with more than `MAX_DISTRIBUTION` interval pairs are
//!   taken as one group. The distribution depends only on the intervals' extents and covered
//!   pixels, so that of a line with many intervals is kept per thread and found again when a
//!   large match's expansions ask for the same line (an economy: the same groups).
//! - Widening (exception 2): an edge pair whose disparity is negative, or above the maximum
//!   disparity, is brought into range by moving the edge of one image outward, never inward:
//!   the virtual image is never smaller than the actual one.
//! - The geometric doubt of a line sums both images' W_O/W_V and is capped at 10/H per line, so
//!   that its total stays within [0, 10].
//! - Disparity smoothness needs three consecutive lines fusible on the same side; its doubt
//!   takes what the geometric doubt left of the line's 10/H, and P is the mean over lines of
//!   the fraction still left (III D, page 55).
//! - TOTAL_AREA is the sum of the left and right parts' areas, so ARROWS_PER_PIXEL ≤ 2. Arrows
//!   "conjured up" along the interface of touching parts take the parts' mean intensities.
//! - The neighbour on a side of a line is the region of the pixel just beyond the line's
//!   west-most (east-most) part pixel; beyond the image border there is none, and that side is
//!   never cohesive. The "virtual disparity" of an occluded line is the match's minimum
//!   disparity, as implemented in the thesis; a line present in one image only is placed in the
//!   other image at that disparity to find its possible occluders.

use crate::memo::FxHasher;
use crate::view::View;
use protocol::Side;
use std::collections::HashMap;
use std::hash::{BuildHasherDefault, Hasher};
use std::sync::Arc;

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
    /// The fused boundary points of `m` on `line`, west to east (for the smoothness test; a
    /// context that does not know them answers none, and smoothness is not measured).
    fn points_on(&self, _m: MatchId, _line: u32) -> &[FusedPoint] {
        &[]
    }
    /// The least disparity and local doubt of the match `region` is bound to, if one: what an
    /// occlusion bound asks of each occluder.
    fn bound_doubts(&self, side: Side, region: u32) -> Option<(u32, f64)> {
        self.match_of(side, region)
            .map(|m| (self.minimum_disparity(m), self.local_doubt(m)))
    }
}

/// The fused points of one line among points ordered by line.
pub fn points_on_line(points: &[FusedPoint], line: u32) -> &[FusedPoint] {
    let from = points.partition_point(|p| p.line < line);
    let to = from + points[from..].partition_point(|p| p.line == line);
    &points[from..to]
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
    /// How INT_DIF compares intensities: line by line over the fusible groups (the thesis's
    /// recommendation, "the best way"), or area to area (its implementation).
    pub intensity: IntensityComparison,
    /// The contextual criterion of intermatch disparity smoothness (III D, which the thesis
    /// describes but did not build): cohesion across a vertical boundary counts as much less
    /// when the disparity does not change nearly linearly across it.
    pub smoothness: bool,
    /// Photometric evidence (issue 13, III D's "best way" built pixel by pixel): each fusible
    /// group of each line compares the census signatures of its left pixels with those of
    /// the right pixels the line's own linear stretch brings onto them. That doubt takes the
    /// tie breakers' range [0, 10] in the proportion of the fusible lines where the census sees
    /// texture; the thesis's intensity and shade differences keep the rest (the lines where
    /// the pixels have nothing to say). Measured against fixed shares of 0.5, 0.75 and 1 in
    /// ARCHITECTURE.md, "Seeing right". Needs both intensity images; without them it is off.
    pub photometric: bool,
    /// The largest share of a hypothesis that may be exclusively virtual: its geometric doubt
    /// (each line's W_O/W_V of both images, at most the line's 10/H) over [`MAX_DOUBT`]. A
    /// hypothesis more occluded than that is impossible (1: no limit, the thesis's process).
    /// See [`crate::DEFAULT_MOST_OCCLUDED`].
    pub most_occluded: f64,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum IntensityComparison {
    /// Mean intensity of each fusible group of each line, left against right, averaged with
    /// each line's weight: a difference in a small part of a large match is not diluted.
    #[default]
    LineByLine,
    /// The parts' average intensities, area to area.
    AreaToArea,
    /// The thesis's "stereo correlation of intensity" over the intensity images the eyes pass
    /// (II D, III D): per fusible group of each line, the actual pixels' mean intensity and
    /// their west-to-east trend (least-squares slope), left against right. Without the
    /// images it is [`IntensityComparison::LineByLine`].
    Correlation,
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

/// One side of one line of a match where its boundary is fused and faces a neighbour pair: the
/// unit of the intermatch smoothness test (recorded only when it is on).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Facing {
    pub line: u32,
    /// The match's east boundary (else its west one).
    pub east: bool,
    /// The boundary's column in the left image and its disparity.
    pub column: u32,
    pub disparity: u32,
    /// The match's opposite boundary on the same line (same group), if fused.
    pub other: Option<(u32, u32)>,
    /// Index of the neighbour pair in `neighbor_pairs`.
    pub pair: u32,
    /// Its share of the match's vertical boundaries (the pair's doubt factor is the sum).
    pub weight: f64,
    /// The last column of the images: a boundary on the image frame is no surface boundary,
    /// and its disparity joins no trend.
    pub last_column: u32,
}

impl Facing {
    /// The fused boundary point it stands on.
    pub fn point(&self) -> FusedPoint {
        FusedPoint {
            line: self.line,
            column_left: self.column,
            column_right: self.column - self.disparity,
            east: self.east,
        }
    }
}

/// One fused boundary point (the wire type: EYES's points go to 3-BUILD as they are).
pub use protocol::FusedPoint;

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
    /// Each search for occluders: the excuse it found (its index in `occlusion_excuses`) and its
    /// share of the match's height, those of one excuse together, in the excuses' order. An
    /// excuse's doubt factor is the sum of its searches' shares; the contextual doubt weighs
    /// each search.
    pub occlusion_shares: Vec<(u32, f64)>,
    /// Where the boundary faces a pair, line by line (empty unless smoothness is tested).
    pub facings: Vec<Facing>,
    /// Fused boundary points, by line then west to east.
    pub points: Vec<FusedPoint>,
    /// H, in lines.
    pub height: u32,
}

impl Evaluation {
    /// Every region whose binding its contextual doubt reads (the neighbours of its pairs and
    /// facings, the occluders of its excuses), each once, as [`read_region`] decodes them:
    /// while none of them is bound anew or freed, its contextual doubt stays as it is (the
    /// matches it reads give their local doubts, least disparities and points, which never
    /// change).
    pub fn regions_read(&self) -> Vec<u32> {
        let tagged = |side: Side, q: u32| q | ((side == Side::Right) as u32) << 31;
        let mut read: Vec<u32> = self
            .neighbor_pairs
            .iter()
            .flat_map(|p| {
                let left = p.left.map(|q| tagged(Side::Left, q));
                let right = p.right.map(|q| tagged(Side::Right, q));
                left.into_iter().chain(right)
            })
            .chain(
                self.occlusion_excuses
                    .iter()
                    .flat_map(|e| e.occluders.iter().map(|&q| tagged(e.side, q))),
            )
            .collect();
        read.sort_unstable();
        read.dedup();
        read
    }
}

/// The image and region of an entry of [`Evaluation::regions_read`].
pub fn read_region(x: u32) -> (Side, u32) {
    let side = if x >> 31 == 1 {
        Side::Right
    } else {
        Side::Left
    };
    (side, x & !(1 << 31))
}

/// Above this many (left × right) intervals on one line, the line is taken as one group.
pub const MAX_DISTRIBUTION: usize = 256;

/// A run of part pixels in one image: west-most and east-most pixel, and how many part pixels
/// lie between them.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Span {
    west: i64,
    east: i64,
    covered: i64,
    /// Sum of the covered pixels' intensities (each pixel at its region's mean intensity, or
    /// its own for the correlation of intensity).
    light: f64,
    /// For the correlation: sums over the covered pixels of x·I, x and x².
    moments: [f64; 3],
}

impl Span {
    /// The least-squares slope of intensity along the line over the covered pixels (0 for one
    /// column or without the moments).
    fn slope(&self) -> f64 {
        let n = self.covered as f64;
        let [sxi, sx, sxx] = self.moments;
        let det = n * sxx - sx * sx;
        if det <= 0.5 {
            return 0.0;
        }
        (n * sxi - sx * self.light) / det
    }

    /// The spans as one: one pass, each sum in the spans' order from −0.0, as `Iterator::sum`
    /// adds floats (so the same bits as five sums).
    fn join(spans: &[Span]) -> Span {
        let mut joined = Span {
            west: spans[0].west,
            east: spans[spans.len() - 1].east,
            covered: 0,
            light: -0.0,
            moments: [-0.0; 3],
        };
        for s in spans {
            joined.covered += s.covered;
            joined.light += s.light;
            for k in 0..3 {
                joined.moments[k] += s.moments[k];
            }
        }
        joined
    }
}

/// The parts' intervals line by line from `top` to `bottom`, west to east, touching ones
/// merged: `spans[starts[k]..starts[k + 1]]` is line `top + k`. One pass over the parts'
/// intervals, rather than a search per part and line (a match of many parts spans many lines
/// that most of its parts do not reach).
#[derive(Debug, Clone, PartialEq)]
struct LineSpans {
    spans: Vec<Span>,
    starts: Vec<usize>,
}

impl LineSpans {
    /// `pixels`: take each pixel's own intensity (and the moments of the correlation) where the
    /// view has its intensity image.
    fn new(view: &View, parts: &[u32], top: u32, bottom: u32, pixels: bool) -> Self {
        Self::unmerged(view, parts, top, bottom, pixels).merged()
    }

    /// These spans (of lines `top..`) with `added` (spans of lines `from..`, none on a line
    /// these lack or overlapping them) merged into their rows, over lines `new_top..=new_bottom`,
    /// which hold both: what [`LineSpans::unmerged`] gives for the parts of both.
    fn extended(
        &self,
        top: u32,
        added: Option<(&LineSpans, u32)>,
        new_top: u32,
        new_bottom: u32,
    ) -> Self {
        let on = |spans: &'_ LineSpans, first: u32, y: u32| -> std::ops::Range<usize> {
            let lines = spans.starts.len() - 1;
            match y.checked_sub(first).map(|k| k as usize) {
                Some(k) if k < lines => spans.starts[k]..spans.starts[k + 1],
                _ => 0..0,
            }
        };
        let lines = (new_bottom - new_top + 1) as usize;
        let extra = added.map_or(0, |(a, _)| a.spans.len());
        let mut spans = Vec::with_capacity(self.spans.len() + extra);
        let mut starts = Vec::with_capacity(lines + 1);
        for y in new_top..=new_bottom {
            starts.push(spans.len());
            let known = &self.spans[on(self, top, y)];
            match added {
                Some((a, from)) => merge_by_west(known, &a.spans[on(a, from, y)], &mut spans),
                None => spans.extend_from_slice(known),
            }
        }
        starts.push(spans.len());
        LineSpans { spans, starts }
    }

    /// Touching intervals merged west to east, compacted in place.
    fn merged(self) -> Self {
        let mut spans = self;
        let mut kept = 0;
        for k in 0..spans.starts.len() - 1 {
            let (begin, end) = (spans.starts[k], spans.starts[k + 1]);
            let n = merge_touching(&mut spans.spans[begin..end]);
            // In place until a line merged some spans (most lines' spans stay where they are).
            if begin != kept {
                spans.spans.copy_within(begin..begin + n, kept);
            }
            spans.starts[k] = kept;
            kept += n;
        }
        *spans.starts.last_mut().expect("a line") = kept;
        spans.spans.truncate(kept);
        spans
    }

    /// The parts' intervals as spans, line by line west to east, not merged.
    fn unmerged(view: &View, parts: &[u32], top: u32, bottom: u32, pixels: bool) -> Self {
        let lines = (bottom - top + 1) as usize;
        let intervals = |r: u32| view.network.intervals_of(r as usize);
        // A counting sort by line (each part's intervals are already in raster order), then
        // west to east within each line: no sort of the whole match per evaluation.
        let mut first = vec![0usize; lines + 1];
        for &r in parts {
            for iv in intervals(r) {
                first[(iv.line - top) as usize + 1] += 1;
            }
        }
        for k in 0..lines {
            first[k + 1] += first[k];
        }
        let empty = Span {
            west: 0,
            east: 0,
            covered: 0,
            light: 0.0,
            moments: [0.0; 3],
        };
        let mut raw = vec![empty; first[lines]];
        // `first[k]` is the cursor of line k while placing.
        for &r in parts {
            for iv in intervals(r) {
                let k = (iv.line - top) as usize;
                raw[first[k]] = Span::of(view, r, iv, pixels);
                first[k] += 1;
            }
        }
        // Each cursor has reached the start of the next line: shifted by one, they are the
        // starts.
        first.copy_within(0..lines, 1);
        first[0] = 0;
        let starts = first;
        for k in 0..lines {
            if starts[k + 1] - starts[k] > 1 {
                // Intervals of distinct regions never overlap: the order is the same whatever
                // order they came in.
                raw[starts[k]..starts[k + 1]].sort_unstable_by_key(|s| s.west);
            }
        }
        LineSpans { spans: raw, starts }
    }

    fn on(&self, k: usize) -> &[Span] {
        &self.spans[self.starts[k]..self.starts[k + 1]]
    }
}

impl Span {
    /// The span of one interval of region `r`.
    fn of(view: &View, r: u32, iv: &protocol::Interval, pixels: bool) -> Span {
        let light = view.region(r).intensity as f64;
        let n = iv.len() as f64;
        let (a, b) = (iv.start as f64, iv.end as f64);
        let (sum, moments) = match pixels
            .then(|| view.intensity_sums(iv.line, iv.start, iv.end))
            .flatten()
        {
            Some([i, xi]) => {
                // Σx and Σx² over a..=b, in closed form.
                let sx = (a + b) * n / 2.0;
                let sxx = (b * (b + 1.0) * (2.0 * b + 1.0) - (a - 1.0) * a * (2.0 * a - 1.0)) / 6.0;
                (i, [xi, sx, sxx])
            }
            None => (light * n, [0.0; 3]),
        };
        Span {
            west: iv.start as i64,
            east: iv.end as i64,
            covered: iv.len() as i64,
            light: sum,
            moments,
        }
    }
}

/// Where [`evaluate_alone_expanding`] takes a hypothesis's lines from.
enum LineSource<'c> {
    /// Its spans, merged (left, right).
    Spans(LineSpans, LineSpans),
    /// A match's lines, and the added region's unmerged spans on its rows, in image `side`
    /// (0 left, 1 right).
    Expansion {
        cache: &'c LineCache,
        side: usize,
        region: u32,
        rows: std::ops::RangeInclusive<u32>,
        added: LineSpans,
    },
}

/// The spans of `a` and of `b` (each west to east, none overlapping) west to east into `out`.
fn merge_by_west(a: &[Span], b: &[Span], out: &mut Vec<Span>) {
    // Most lines of a large match's expansion have nothing of the added region: one copy.
    if b.is_empty() {
        out.extend_from_slice(a);
        return;
    }
    out.reserve(a.len() + b.len());
    let (mut i, mut j) = (0, 0);
    while i < a.len() || j < b.len() {
        if j == b.len() || (i < a.len() && a[i].west < b[j].west) {
            out.push(a[i]);
            i += 1;
        } else {
            out.push(b[j]);
            j += 1;
        }
    }
}

/// The spans of `a` and of `b` (each west to east, none overlapping) into `row`, west to east
/// and the touching ones merged: a line's spans as a hypothesis gives them.
fn merged_row(a: &[Span], b: &[Span], row: &mut Vec<Span>) {
    row.clear();
    merge_by_west(a, b, row);
    let n = merge_touching(row);
    row.truncate(n);
}

/// Merges the touching spans of one line (west to east) in place; returns how many remain,
/// at the front.
fn merge_touching(spans: &mut [Span]) -> usize {
    let mut kept = 0;
    for i in 0..spans.len() {
        let s = spans[i];
        if kept > 0 && spans[kept - 1].east + 1 == s.west {
            let m = &mut spans[kept - 1];
            m.east = s.east;
            m.covered += s.covered;
            m.light += s.light;
            for k in 0..3 {
                m.moments[k] += s.moments[k];
            }
        } else {
            spans[kept] = s;
            kept += 1;
        }
    }
    kept
}

/// The lines of a match's hypothesis, kept so that its expansions by one region (III E: growth
/// evaluates every exterior neighbour of a match, and the match finder every unfused region
/// opposite one of its parts) compute only the lines that region lies on. A line's geometry
/// depends on that line's spans alone, so the other lines are the match's own, bit for bit.
#[derive(Debug, PartialEq)]
pub struct LineCache {
    top: u32,
    bottom: u32,
    /// Per image (left, right), the parts' spans line by line, not merged.
    unmerged: [LineSpans; 2],
    /// Each line's geometry, before the smoothness test.
    lines: Vec<Line>,
    /// The match's searches for occluders ([`excuse_scans`]), line by line (`scan_starts`),
    /// each with what it found in `found` (the match's own parts left out). A line the added
    /// region does not lie on finds the same: the region's pixels are on its own lines only.
    scans: Vec<Scan>,
    scan_starts: Vec<u32>,
    found: Vec<u32>,
    /// Each search's excuse (image and occluders), interned: an expansion's lists are made
    /// from these without hashing the lines it keeps ([`AloneEvaluation::with_lists_from`]).
    excuses: InternedScans,
    /// The match's minimum disparity, at which its lines were searched (`None`: no line is
    /// possible, and nothing was searched).
    minimum_disparity: Option<u32>,
    /// The match's fused boundaries, line by line (`facing_starts`), each with the regions
    /// beyond it: with the searches, a line's whole context (when smoothness is tested).
    facings: Vec<(Pair, Facing)>,
    facing_starts: Vec<u32>,
    /// The match's composites, left and right.
    composites: [Composite; 2],
    /// What the match's lines add to its local doubt, summed from its first line:
    /// `prefix[k]` over the lines above its `k`th (with their least disparities).
    prefix: Vec<Totals>,
    /// The least fused and least possible disparities of the `k`th line and below.
    least_below: Vec<(i64, i64)>,
}

impl Totals {
    /// The terms of `line`, between `prev` and `next` (the smoothness test needs both);
    /// `widths` of the images.
    fn of_line(
        prev: Option<&Line>,
        line: &Line,
        next: Option<&Line>,
        per_line: f64,
        pixels: bool,
        (width_left, width_right): (i64, i64),
    ) -> Self {
        let groups: &[Group] = &line.groups;
        let mut shape = line.doubt;
        if let (Some(prev), Some(next)) = (prev, next) {
            // Disparity smoothness along the outer vertical boundaries (each line's groups
            // looked up once for both).
            let ends = |l: &Line| {
                let groups: &[Group] = &l.groups;
                (
                    groups.first().and_then(|g| g.west),
                    groups.last().and_then(|g| g.east),
                )
            };
            let (above, here, below) = (ends(prev), ends(line), ends(next));
            let trend = |a: Option<i64>, b: Option<i64>, c: Option<i64>| -> f64 {
                match (a, b, c) {
                    (Some(a), Some(b), Some(c)) => ((a + c) as f64 / 2.0 - b as f64).abs(),
                    _ => 0.0,
                }
            };
            let dif = trend(above.0, here.0, below.0) + trend(above.1, here.1, below.1);
            if dif != 0.0 {
                let (mut wl, mut wr, mut fl, mut fr) = (0i64, 0i64, 0i64, 0i64);
                for g in groups {
                    wl += g.virtual_width.0;
                    wr += g.virtual_width.1;
                    fl += g.virtual_width.0 - g.occluded.0;
                    fr += g.virtual_width.1 - g.occluded.1;
                }
                let rough = per_line
                    * ((dif / 2.0).min(fl as f64) / wl as f64
                        + (dif / 2.0).min(fr as f64) / wr as f64);
                shape = (shape + rough).min(per_line);
            }
        }
        // Each line with fusible groups weighs equally; within a line, each group. One pass
        // over the groups (the sum of intensities in their order from −0.0, as
        // `Iterator::sum` adds).
        let (mut seen, mut fusible, mut sum) = (false, 0usize, -0.0f64);
        let (mut least_fused, mut least_possible) = (i64::MAX, i64::MAX);
        for g in groups {
            seen |= (g.west.is_some() && g.left.west > 0 && g.right.west > 0)
                || (g.east.is_some()
                    && g.left.east < width_left - 1
                    && g.right.east < width_right - 1);
            for d in [g.west, g.east].into_iter().flatten() {
                least_fused = least_fused.min(d);
            }
            if !g.possible {
                continue;
            }
            fusible += 1;
            least_possible = least_possible.min((g.left.west - g.right.east).max(0));
            let mean = (g.left.light / g.left.covered as f64
                - g.right.light / g.right.covered as f64)
                .abs();
            sum += if pixels {
                // The west-to-east trends: the difference of the slopes, as the intensity it
                // makes at the group's ends.
                let n = g.left.covered.min(g.right.covered) as f64;
                mean + (g.left.slope() - g.right.slope()).abs() * (n - 1.0) / 2.0
            } else {
                mean
            };
        }
        let possible = fusible > 0;
        let intensity = if possible {
            exact(sum / fusible as f64)
        } else {
            0
        };
        let textured = possible && line.photo[1] > 0;
        Totals {
            geometric: exact(line.doubt),
            shape: exact(shape),
            possible: possible as u32,
            seen: seen as u32,
            intensity,
            textured: textured as u32,
            photo: if textured {
                exact(line.photo[0] as f64 / line.photo[1] as f64)
            } else {
                0
            },
            least_fused,
            least_possible,
        }
    }
}

/// What lines add to a hypothesis's local doubt (III D), summed: each doubt in the exact units
/// of [`exact`], so that the sums do not depend on the lines' order. An expansion's sums are
/// its match's with its fresh lines' terms (and their neighbours', whose smoothness they
/// change) put in place of the match's there.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Totals {
    /// The geometric doubt, and the doubt with the lines' disparity smoothness.
    geometric: i64,
    shape: i64,
    /// Fusible lines (with a possible group), and lines with a fused boundary inside both
    /// images (see "No evidence, no match").
    possible: u32,
    seen: u32,
    /// Over the fusible lines, each line's intensity difference, the mean over its possible
    /// groups (INT_DIF line by line).
    intensity: i64,
    /// Fusible lines whose census sees texture, and the sum of their shares of census bits
    /// that differ.
    textured: u32,
    photo: i64,
    /// The least disparity of the fused boundaries, and of the possible groups (`i64::MAX`:
    /// none).
    least_fused: i64,
    least_possible: i64,
}

impl Default for Totals {
    fn default() -> Self {
        Totals {
            geometric: 0,
            shape: 0,
            possible: 0,
            seen: 0,
            intensity: 0,
            textured: 0,
            photo: 0,
            least_fused: i64::MAX,
            least_possible: i64::MAX,
        }
    }
}

impl Totals {
    fn add(&mut self, t: &Totals) {
        self.geometric += t.geometric;
        self.shape += t.shape;
        self.possible += t.possible;
        self.seen += t.seen;
        self.intensity += t.intensity;
        self.textured += t.textured;
        self.photo += t.photo;
        self.least_fused = self.least_fused.min(t.least_fused);
        self.least_possible = self.least_possible.min(t.least_possible);
    }

    /// These sums plus `other`'s (the least disparities left out).
    fn sum(&self, other: &Totals) -> Totals {
        Totals {
            geometric: self.geometric + other.geometric,
            shape: self.shape + other.shape,
            possible: self.possible + other.possible,
            seen: self.seen + other.seen,
            intensity: self.intensity + other.intensity,
            textured: self.textured + other.textured,
            photo: self.photo + other.photo,
            ..Totals::default()
        }
    }

    /// These sums less `other`'s, which they include (the least disparities left out).
    fn less(&self, other: &Totals) -> Totals {
        Totals {
            geometric: self.geometric - other.geometric,
            shape: self.shape - other.shape,
            possible: self.possible - other.possible,
            seen: self.seen - other.seen,
            intensity: self.intensity - other.intensity,
            textured: self.textured - other.textured,
            photo: self.photo - other.photo,
            ..Totals::default()
        }
    }

    /// The least disparity of lines whose least disparities are `least` (fused, possible):
    /// the least fused one, or, with none fused, the least of the possible groups; `None`
    /// with neither.
    fn minimum_disparity_of(&(fused, possible): &(i64, i64)) -> Option<u32> {
        [fused, possible]
            .into_iter()
            .find(|&d| d < i64::MAX)
            .map(|d| d as u32)
    }

    /// The least disparity among the fused boundaries, or, with none fused, the least of the
    /// possible groups (there is one).
    fn minimum_disparity(&self) -> u32 {
        if self.least_fused < i64::MAX {
            self.least_fused as u32
        } else {
            self.least_possible as u32
        }
    }

    /// The photometric doubt in [0, 10]: per fusible line where anything is textured, the share
    /// of census bits that differ among those set in either image, averaged over those lines
    /// (each line weighs equally, as III D normalises by H); and the evidence, the share of the
    /// fusible lines that are textured (0 and 0 without any).
    fn photometric_doubt(&self) -> (f64, f64) {
        if self.textured == 0 {
            (0.0, 0.0)
        } else {
            (
                MAX_DOUBT * inexact(self.photo) / self.textured as f64,
                self.textured as f64 / self.possible as f64,
            )
        }
    }
}

/// One search for occluders of a match's line, and where in [`LineCache::found`] its answer is.
#[derive(Debug, PartialEq)]
struct Scan {
    side: Side,
    range: (i64, i64),
    share: f64,
    found: std::ops::Range<u32>,
}

/// A match's contextual doubt line by line in one context, summed from its first line:
/// `0[k]` is the sum of its terms on the lines above its `k`th (exact, in the units of
/// `exact`), so that any run of its lines sums in two reads.
#[derive(Debug)]
pub struct KeptSums(Vec<i64>);

impl KeptSums {
    /// The terms of `lines`' match in `context`, line by line.
    pub fn new(lines: &LineCache, context: &impl Context) -> Self {
        let md = lines.minimum_disparity.unwrap_or(0);
        let mut sums = Vec::with_capacity(lines.lines.len() + 1);
        let mut sum = 0i64;
        sums.push(sum);
        for k in 0..lines.lines.len() {
            // (Lines with no minimum disparity, no possible line, list nothing.)
            if let (Some(&f0), Some(&f1)) =
                (lines.facing_starts.get(k), lines.facing_starts.get(k + 1))
            {
                for (beyond, f) in &lines.facings[f0 as usize..f1 as usize] {
                    sum += facing_term(f, *beyond, context);
                }
            }
            if let (Some(&s0), Some(&s1)) = (lines.scan_starts.get(k), lines.scan_starts.get(k + 1))
            {
                for scan in &lines.scans[s0 as usize..s1 as usize] {
                    let occluders =
                        &lines.found[scan.found.start as usize..scan.found.end as usize];
                    sum += scan_term(scan.side, occluders, scan.share, md, context);
                }
            }
            sums.push(sum);
        }
        KeptSums(sums)
    }
}

/// The occlusion excuses (image and occluders) a match's searches found, each once, numbered in
/// the order first interned. A match hands its table to the match it grows into, so the keys
/// of the lines the two share are hashed once, when first searched; the table may hold keys
/// that no line of the match finds any more (those of the lines a growth step searched again).
#[derive(Debug, Clone, Default)]
pub(crate) struct ExcuseTable {
    keys: Vec<(Side, std::ops::Range<u32>)>,
    occluders: Vec<u32>,
    /// The last key of each hash, and per key the previous one of the same hash (plus one; 0
    /// for none).
    index: HashMap<u64, u32, BuildHasherDefault<FxHasher>>,
    same_hash: Vec<u32>,
}

impl ExcuseTable {
    fn len(&self) -> usize {
        self.keys.len()
    }

    fn key(&self, id: u32) -> (Side, &[u32]) {
        let (side, ref range) = self.keys[id as usize];
        (
            side,
            &self.occluders[range.start as usize..range.end as usize],
        )
    }

    /// The number of the excuse of `side` and `occluders` (whose [`Excuses::hash`] is `hash`).
    fn find(&self, side: Side, occluders: &[u32], hash: u64) -> Option<u32> {
        let mut entry = self.index.get(&hash).map_or(0, |&k| k + 1);
        while entry != 0 {
            if self.key(entry - 1) == (side, occluders) {
                return Some(entry - 1);
            }
            entry = self.same_hash[entry as usize - 1];
        }
        None
    }

    /// The number of the excuse of `side` and `occluders`, interned if new.
    fn intern(&mut self, side: Side, occluders: &[u32]) -> u32 {
        let hash = Excuses::hash(side, occluders);
        if let Some(id) = self.find(side, occluders, hash) {
            return id;
        }
        let id = self.keys.len() as u32;
        let from = self.occluders.len() as u32;
        self.occluders.extend_from_slice(occluders);
        self.keys.push((side, from..self.occluders.len() as u32));
        let previous = self.index.insert(hash, id);
        self.same_hash.push(previous.map_or(0, |p| p + 1));
        id
    }
}

/// A match's searches' excuses: its [`ExcuseTable`] and, per search in order, its excuse's
/// number there. Two are equal when their searches find the same excuses, whatever their
/// tables' numbering (a match's lines made afresh and grown from its parent's are the same).
#[derive(Debug, Clone, Default)]
struct InternedScans {
    table: ExcuseTable,
    ids: Vec<u32>,
}

impl PartialEq for InternedScans {
    fn eq(&self, other: &Self) -> bool {
        self.ids.len() == other.ids.len()
            && self
                .ids
                .iter()
                .zip(&other.ids)
                .all(|(&a, &b)| self.table.key(a) == other.table.key(b))
    }
}

impl LineCache {
    /// The lines of `hypothesis` (which must have parts in both images).
    pub fn new(left: &View, right: &View, hypothesis: Hypothesis, params: EvaluatorParams) -> Self {
        let (top, bottom) = extent(left, right, hypothesis);
        let pixels = correlates(left, right, params);
        let unmerged = [
            LineSpans::unmerged(left, hypothesis.left, top, bottom, pixels),
            LineSpans::unmerged(right, hypothesis.right, top, bottom, pixels),
        ];
        let (l, r) = (unmerged[0].clone().merged(), unmerged[1].clone().merged());
        let per_line = MAX_DOUBT / (bottom - top + 1) as f64;
        let max_d = params.max_disparity as i64;
        let lines: Vec<Line> = (top..=bottom)
            .map(|y| {
                let k = (y - top) as usize;
                let census = census_rows(left, right, y, params);
                geometry(l.on(k), r.on(k), y, max_d, per_line, census)
            })
            .collect();
        let composites = [
            Composite::of(left, Parts::new(hypothesis.left)),
            Composite::of(right, Parts::new(hypothesis.right)),
        ];
        LineCache::finished(
            (left, right),
            hypothesis,
            params,
            (top, bottom),
            unmerged,
            lines,
            composites,
            None,
            ExcuseTable::default(),
        )
    }

    /// The lines of `hypothesis`, which is this match with `region` of image `side` added: its
    /// lines but the region's rows are this match's, and where the minimum disparity stays, so
    /// are their searches for occluders and fused boundaries. The same as [`LineCache::new`].
    /// The match's excuse table goes to the grown match's lines (this match's are left without).
    pub fn grown(
        &mut self,
        left: &View,
        right: &View,
        hypothesis: Hypothesis,
        params: EvaluatorParams,
        side: Side,
        region: u32,
    ) -> Self {
        let view = if side == Side::Left { left } else { right };
        let r = view.region(region);
        let (from, to) = (r.location.line, r.bottom);
        if from < self.top || to > self.bottom {
            return LineCache::new(left, right, hypothesis, params);
        }
        let (top, bottom) = (self.top, self.bottom);
        let pixels = correlates(left, right, params);
        let per_line = MAX_DOUBT / (bottom - top + 1) as f64;
        let max_d = params.max_disparity as i64;
        let s = crate::state::side_index(side);
        let (a, b) = ((from - top) as usize, (to - top) as usize + 1);
        let added = LineSpans::unmerged(view, &[region], from, to, pixels);
        // The image's spans with the region's merged into its rows, west to east.
        let mut unmerged = [self.unmerged[0].clone(), self.unmerged[1].clone()];
        let known = &self.unmerged[s];
        let mut spans = Vec::with_capacity(known.spans.len() + added.spans.len());
        let mut starts = Vec::with_capacity(known.starts.len());
        for k in 0..self.lines.len() {
            starts.push(spans.len());
            if (a..b).contains(&k) {
                merge_by_west(known.on(k), added.on(k - a), &mut spans);
            } else {
                spans.extend_from_slice(known.on(k));
            }
        }
        starts.push(spans.len());
        unmerged[s] = LineSpans { spans, starts };
        let mut scratch = [Vec::new(), Vec::new()];
        let lines: Vec<Line> = (0..self.lines.len())
            .map(|k| {
                if !(a..b).contains(&k) {
                    return self.lines[k].clone();
                }
                for (image, row) in scratch.iter_mut().enumerate() {
                    merged_row(unmerged[image].on(k), &[], row);
                }
                let y = top + k as u32;
                let census = census_rows(left, right, y, params);
                geometry(&scratch[0], &scratch[1], y, max_d, per_line, census)
            })
            .collect();
        let mut composites = self.composites;
        let parts = Parts::new(if side == Side::Left {
            hypothesis.left
        } else {
            hypothesis.right
        });
        // (The region itself is never asked of the parts.)
        composites[s].add(view, parts, region);
        let table = std::mem::take(&mut self.excuses.table);
        let cache = LineCache::finished(
            (left, right),
            hypothesis,
            params,
            (top, bottom),
            unmerged,
            lines,
            composites,
            Some((self, a..b)),
            table,
        );
        debug_assert!(
            cache == LineCache::new(left, right, hypothesis, params),
            "a grown match's lines differ from its lines made afresh"
        );
        cache
    }

    /// A match's lines with what is made of them: the sums of their terms, the searches for
    /// occluders and the fused boundaries. A `parent` (the match without the region added, and
    /// the region's rows) gives its lines' searches and boundaries where they are the same;
    /// `table` is the parent's excuse table (empty without one), its keys' numbers kept.
    #[allow(clippy::too_many_arguments)]
    fn finished(
        (left, right): (&View, &View),
        hypothesis: Hypothesis,
        params: EvaluatorParams,
        (top, bottom): (u32, u32),
        unmerged: [LineSpans; 2],
        lines: Vec<Line>,
        composites: [Composite; 2],
        parent: Option<(&LineCache, std::ops::Range<usize>)>,
        table: ExcuseTable,
    ) -> Self {
        let pixels = correlates(left, right, params);
        let per_line = MAX_DOUBT / (bottom - top + 1) as f64;
        let max_d = params.max_disparity as i64;
        let mut cache = LineCache {
            top,
            bottom,
            unmerged,
            lines,
            scans: Vec::new(),
            scan_starts: vec![0],
            found: Vec::new(),
            excuses: InternedScans {
                table,
                ids: Vec::new(),
            },
            minimum_disparity: None,
            facings: Vec::new(),
            facing_starts: vec![0],
            prefix: Vec::new(),
            least_below: Vec::new(),
            composites,
        };
        let h = cache.lines.len();
        let widths = (left.width() as i64, right.width() as i64);
        let mut sum = Totals::default();
        cache.prefix.reserve(h + 1);
        // Each line's own least disparities, for the sums from below.
        let mut least = Vec::with_capacity(h);
        for k in 0..h {
            cache.prefix.push(sum);
            let (prev, next) = (k.checked_sub(1), (k + 1 < h).then_some(k + 1));
            let line = &cache.lines;
            let terms = Totals::of_line(
                prev.map(|j| &line[j]),
                &line[k],
                next.map(|j| &line[j]),
                per_line,
                pixels,
                widths,
            );
            least.push((terms.least_fused, terms.least_possible));
            sum.add(&terms);
        }
        cache.prefix.push(sum);
        cache.least_below = vec![(i64::MAX, i64::MAX); h + 1];
        for k in (0..h).rev() {
            let (below, here) = (cache.least_below[k + 1], least[k]);
            cache.least_below[k] = (below.0.min(here.0), below.1.min(here.1));
        }
        cache.minimum_disparity =
            Totals::minimum_disparity_of(&(sum.least_fused, sum.least_possible));
        // Without a minimum disparity (no possible line) no expansion keeps a line's excuses.
        let Some(d) = cache.minimum_disparity else {
            return cache;
        };
        // A parent searched its lines at the same disparity: theirs are these lines' own.
        let parent = parent.filter(|(p, _)| p.minimum_disparity == Some(d));
        let parts = [Parts::new(hypothesis.left), Parts::new(hypothesis.right)];
        let whole = 1.0 / (bottom - top + 1) as f64;
        let last_column = left.width() - 1;
        let mut found = Vec::new();
        for (k, line) in cache.lines.iter().enumerate() {
            match &parent {
                Some((p, fresh)) if !fresh.contains(&k) => {
                    let (s0, s1) = (p.scan_starts[k] as usize, p.scan_starts[k + 1] as usize);
                    cache.excuses.ids.extend_from_slice(&p.excuses.ids[s0..s1]);
                    for scan in &p.scans[s0..s1] {
                        let from = cache.found.len() as u32;
                        cache.found.extend_from_slice(
                            &p.found[scan.found.start as usize..scan.found.end as usize],
                        );
                        cache.scans.push(Scan {
                            found: from..cache.found.len() as u32,
                            ..*scan
                        });
                    }
                    let (f0, f1) = (p.facing_starts[k] as usize, p.facing_starts[k + 1] as usize);
                    cache.facings.extend_from_slice(&p.facings[f0..f1]);
                }
                _ => line_context(
                    line,
                    (left, right),
                    (d as i64, max_d, whole),
                    |side, range, share| {
                        let (view, parts) = match side {
                            Side::Left => (left, parts[0]),
                            Side::Right => (right, parts[1]),
                        };
                        occluders_into(view, parts, line.y, range, &mut found);
                        let id = cache.excuses.table.intern(side, &found);
                        cache.excuses.ids.push(id);
                        let from = cache.found.len() as u32;
                        cache.found.extend_from_slice(&found);
                        cache.scans.push(Scan {
                            side,
                            range,
                            share,
                            found: from..cache.found.len() as u32,
                        });
                    },
                    |b| {
                        if params.smoothness {
                            cache
                                .facings
                                .push((b.beyond, b.facing(line.y, 0, last_column)));
                        }
                    },
                ),
            }
            cache.scan_starts.push(cache.scans.len() as u32);
            cache.facing_starts.push(cache.facings.len() as u32);
        }
        cache
    }

    /// Where the geometric doubt of the match's lines `lines` (from its first), summed in
    /// order after `offset` (exact units), first passes `bound`: the sum there.
    fn exceeds(&self, lines: std::ops::Range<usize>, offset: i64, bound: f64) -> Option<f64> {
        let past = |k: usize| inexact(offset + self.prefix[k].geometric) > bound;
        if lines.is_empty() || !past(lines.end) {
            return None;
        }
        // The sums only grow: the first line past the bound, by bisection.
        let (mut lo, mut hi) = (lines.start + 1, lines.end);
        while lo < hi {
            let mid = (lo + hi) / 2;
            if past(mid) {
                hi = mid;
            } else {
                lo = mid + 1;
            }
        }
        Some(inexact(offset + self.prefix[lo].geometric))
    }

    /// What the match's `i`th search for occluders on its line `k` found, if it searched
    /// `range` of image `side`.
    fn occluders(&self, k: usize, i: usize, side: Side, range: (i64, i64)) -> Option<&[u32]> {
        let (from, to) = (*self.scan_starts.get(k)?, *self.scan_starts.get(k + 1)?);
        let scan = self.scans[from as usize..to as usize].get(i)?;
        (scan.side == side && scan.range == range)
            .then(|| &self.found[scan.found.start as usize..scan.found.end as usize])
    }
}

/// A hypothesis that adds one region to a match whose lines are known.
#[derive(Clone, Copy)]
pub struct Expansion<'c> {
    pub lines: &'c LineCache,
    pub side: Side,
    pub region: u32,
}

/// The lines `top..=bottom` of a hypothesis: its parts' extent in both images.
pub(crate) fn extent(left: &View, right: &View, hypothesis: Hypothesis) -> (u32, u32) {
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
    (lt.min(rt), lb.max(rb))
}

/// Whether intensities are correlated pixel by pixel: that needs both intensity images;
/// without them, region means.
fn correlates(left: &View, right: &View, params: EvaluatorParams) -> bool {
    params.intensity == IntensityComparison::Correlation
        && left.has_intensity()
        && right.has_intensity()
}

/// One group of a line's distribution: a left span against a right span.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Group {
    left: Span,
    right: Span,
    /// Disparity of the west / east boundary where fusible.
    west: Option<i64>,
    east: Option<i64>,
    /// Virtual widths and exclusively virtual pixel counts (left, right).
    virtual_width: (i64, i64),
    occluded: (i64, i64),
    possible: bool,
    /// Share of the group that must be occluded, W_O/W_V of both images, at most 1.
    share: f64,
}

fn group(l: Span, r: Span, max_d: i64) -> Group {
    let (mut vlw, mut vle, mut vrw, mut vre) = (l.west, l.east, r.west, r.east);
    let (mut west, mut east) = (None, None);
    let dw = l.west - r.west;
    if dw < 0 {
        vrw = l.west;
    } else if dw > max_d {
        vlw = r.west + max_d;
    } else {
        west = Some(dw);
    }
    let de = l.east - r.east;
    if de < 0 {
        vle = r.east;
    } else if de > max_d {
        vre = l.east - max_d;
    } else {
        east = Some(de);
    }
    let (wl, wr) = (vle - vlw + 1, vre - vrw + 1);
    let occluded = (wl - l.covered, wr - r.covered);
    let possible = l.east >= r.west && l.west - r.east <= max_d;
    let share = if possible {
        (occluded.0 as f64 / wl as f64 + occluded.1 as f64 / wr as f64).min(1.0)
    } else {
        1.0
    };
    Group {
        left: l,
        right: r,
        west,
        east,
        virtual_width: (wl, wr),
        occluded,
        possible,
        share,
    }
}

/// Appendix 3: the distribution of a line's intervals into groups, in west-to-east order, of
/// least total exclusively virtual share (ties: fewer groups).
fn distribute(left: &[Span], right: &[Span], max_d: i64) -> Groups {
    let (n, m) = (left.len(), right.len());
    if n == 1 && m == 1 || n * m > MAX_DISTRIBUTION {
        return Groups::One(group(Span::join(left), Span::join(right), max_d));
    }
    let build = |steps: &[(u16, u16)]| {
        let (mut i, mut j) = (0, 0);
        let groups = steps
            .iter()
            .map(|&(a, b)| {
                let (a, b) = (a as usize, b as usize);
                let g = group(
                    Span::join(&left[i..i + a]),
                    Span::join(&right[j..j + b]),
                    max_d,
                );
                i += a;
                j += b;
                g
            })
            .collect();
        Groups::Many(groups)
    };
    if n * m < DISTRIBUTIONS_KEPT_FROM {
        return build(&distribution_steps(left, right, max_d));
    }
    // The same line of intervals is distributed again and again: a large match's expansions
    // on the lines a growth step did not touch ask for the distributions they asked for
    // before. What the steps depend on is the intervals' extents and covered pixels.
    DISTRIBUTIONS.with(|kept| {
        let mut kept = kept.borrow_mut();
        let key = || {
            [n as i64, m as i64, max_d].into_iter().chain(
                left.iter()
                    .chain(right)
                    .flat_map(|s| [s.west, s.east, s.covered]),
            )
        };
        let slot = slot_of(key().map(|x| x as u64), DISTRIBUTION_SLOTS);
        if kept.is_empty() {
            kept.resize_with(DISTRIBUTION_SLOTS, || None);
        }
        if let Some((k, steps)) = &kept[slot] {
            if k.iter().copied().eq(key()) {
                debug_assert_eq!(*steps, distribution_steps(left, right, max_d));
                return build(steps);
            }
        }
        let steps = distribution_steps(left, right, max_d);
        let groups = build(&steps);
        kept[slot] = Some((key().collect(), steps));
        groups
    })
}

/// The slot of a direct-mapped table of `slots` where the key `words` is kept (FNV-1a over the
/// words, its high bits).
fn slot_of(words: impl Iterator<Item = u64>, slots: usize) -> usize {
    let hash = words.fold(0xcbf2_9ce4_8422_2325u64, |h, x| {
        (h ^ x).wrapping_mul(0x0000_0100_0000_01b3)
    });
    (hash >> 40) as usize % slots
}

/// Lines with at least this many (left × right) intervals have their distributions kept.
const DISTRIBUTIONS_KEPT_FROM: usize = 64;

/// The distributions kept per thread (direct-mapped: a new one takes its slot).
const DISTRIBUTION_SLOTS: usize = 4096;

/// The distribution of a line's intervals: a key of the intervals' extents, and its steps.
type KeptDistribution = (Vec<i64>, Vec<(u16, u16)>);

thread_local! {
    /// Each thread's kept distributions ([`distribute`]): a pure function of its key, so
    /// the same whichever thread found it.
    static DISTRIBUTIONS: std::cell::RefCell<Vec<Option<KeptDistribution>>> =
        const { std::cell::RefCell::new(Vec::new()) };
}

/// The steps of [`distribute`]'s least doubtful distribution: how many left and right
/// intervals each group takes, west to east.
fn distribution_steps(left: &[Span], right: &[Span], max_d: i64) -> Vec<(u16, u16)> {
    let (n, m) = (left.len(), right.len());
    // best[i * (m + 1) + j]: (cost, groups, next step) from intervals (i, j) to the end.
    let at = |i: usize, j: usize| i * (m + 1) + j;
    let mut best = vec![(f64::INFINITY, usize::MAX, (0usize, 0usize)); (n + 1) * (m + 1)];
    best[at(n, m)] = (0.0, 0, (0, 0));
    // A group's share needs only its extent and covered pixels: spans grown one interval at
    // a time, in the order the steps are tried (a left intervals against one right, then one
    // left against b right).
    let grow = |s: Span, next: &Span| Span {
        east: next.east,
        covered: s.covered + next.covered,
        ..s
    };
    for i in (0..n).rev() {
        for j in (0..m).rev() {
            let mut consider = |a: usize, b: usize, l: Span, r: Span| {
                let (rest, count, _) = best[at(i + a, j + b)];
                if !rest.is_finite() {
                    return;
                }
                let candidate = (group(l, r, max_d).share + rest, count + 1);
                let current = (best[at(i, j)].0, best[at(i, j)].1);
                if candidate.0 < current.0 - 1e-12
                    || (candidate.0 <= current.0 + 1e-12 && candidate.1 < current.1)
                {
                    best[at(i, j)] = (candidate.0, candidate.1, (a, b));
                }
            };
            let mut l = left[i];
            for a in 1..=n - i {
                if a > 1 {
                    l = grow(l, &left[i + a - 1]);
                }
                consider(a, 1, l, right[j]);
            }
            let mut r = right[j];
            for b in 2..=m - j {
                r = grow(r, &right[j + b - 1]);
                consider(1, b, left[i], r);
            }
        }
    }
    // Each step takes at least one interval of each image.
    let mut steps = Vec::with_capacity(n.min(m));
    let (mut i, mut j) = (0, 0);
    while i < n || j < m {
        let (a, b) = best[at(i, j)].2;
        steps.push((a as u16, b as u16));
        i += a;
        j += b;
    }
    steps
}

/// A line's groups: nearly always one, kept inline (no allocation per line and evaluation).
#[derive(Debug, Clone, PartialEq)]
enum Groups {
    None,
    One(Group),
    Many(Vec<Group>),
}

impl std::ops::Deref for Groups {
    type Target = [Group];

    fn deref(&self) -> &[Group] {
        match self {
            Groups::None => &[],
            Groups::One(g) => std::slice::from_ref(g),
            Groups::Many(v) => v,
        }
    }
}

/// The geometry of one line of the match.
#[derive(Debug, Clone, PartialEq)]
struct Line {
    y: u32,
    /// Present in the left / right image: its west and east columns there.
    in_left: Option<(i64, i64)>,
    in_right: Option<(i64, i64)>,
    groups: Groups,
    /// Doubt of this line so far (geometric, then smoothness), within 10/H.
    doubt: f64,
    /// The photometric comparison of the line's fusible groups: census bits that differ, and
    /// bits set in either image (zero when it is off, or where nothing is textured).
    photo: [u32; 2],
}

/// The census rows of line y of both images, when the photometric evidence is on, with the
/// views' numbers and the line (what a kept comparison is known by).
type CensusRows<'v> = Option<(&'v [u128], &'v [u128], [u64; 2], u32)>;

fn census_rows<'v>(
    left: &'v View,
    right: &'v View,
    y: u32,
    params: EvaluatorParams,
) -> CensusRows<'v> {
    if !params.photometric {
        return None;
    }
    Some((
        left.census_row(y)?,
        right.census_row(y)?,
        [left.id(), right.id()],
        y,
    ))
}

fn geometry(
    ls: &[Span],
    rs: &[Span],
    y: u32,
    max_d: i64,
    per_line: f64,
    census: CensusRows,
) -> Line {
    let extent = |spans: &[Span]| Some((spans.first()?.west, spans.last()?.east));
    let (in_left, in_right) = (extent(ls), extent(rs));
    if ls.is_empty() || rs.is_empty() {
        // Exclusively virtual in at least one image: the whole line must be occluded.
        return Line {
            y,
            in_left,
            in_right,
            groups: Groups::None,
            doubt: per_line,
            photo: [0, 0],
        };
    }
    let groups = distribute(ls, rs, max_d);
    let doubt = per_line * groups.iter().map(|g| g.share).sum::<f64>() / groups.len() as f64;
    let mut photo = [0u32; 2];
    if let Some(rows) = census {
        for g in groups.iter().filter(|g| g.possible) {
            let [differ, set] = compare_kept(g, rows);
            photo[0] += differ;
            photo[1] += set;
        }
    }
    Line {
        y,
        in_left,
        in_right,
        groups,
        doubt,
        photo,
    }
}

/// Groups at least this wide in the left image have their comparisons kept.
const COMPARISONS_KEPT_FROM: i64 = 16;

/// The comparisons kept per thread (direct-mapped: a new one takes its slot).
const COMPARISON_SLOTS: usize = 4096;

/// A kept comparison: its key (the views' numbers, the line, the group's extents and which of
/// its boundaries are fusible, packed) and [bits that differ, bits set in either].
type KeptComparison = ([u64; 4], [u32; 2]);

thread_local! {
    /// Each thread's kept comparisons ([`compare_kept`]): a pure function of the key, as the
    /// views' numbers are never reused, so the same whichever thread found it.
    static COMPARISONS: std::cell::RefCell<Vec<KeptComparison>> =
        const { std::cell::RefCell::new(Vec::new()) };
}

/// [`compare_stretched`], kept for wide groups: a large match's expansions on the lines a
/// growth step did not touch compare the groups they compared before (in the full-size centre
/// of Teddy, 225×188, 86 % of the wide groups' comparisons), and a group costs its width, at
/// full size the match's whole width on the line.
fn compare_kept(
    g: &Group,
    (left, right, [left_id, right_id], y): (&[u128], &[u128], [u64; 2], u32),
) -> [u32; 2] {
    let rows = (left, right);
    let narrow = g.left.east - g.left.west + 1 < COMPARISONS_KEPT_FROM;
    // (Numbers past 32 bits are never kept: four thousand million views into a process.)
    if narrow || left_id >> 32 != 0 || right_id >> 32 != 0 {
        return compare_stretched(g, rows);
    }
    // The fusible boundaries' disparities are the extents' (see `group`): which are fusible
    // is all the key needs of them. Extents are columns, within 32 bits.
    let column = |x: i64| x as u32 as u64;
    let fusible = g.west.is_some() as u64 | (g.east.is_some() as u64) << 1;
    let key = [
        left_id << 32 | right_id,
        (y as u64) << 32 | column(g.left.west),
        column(g.left.east) << 32 | column(g.right.west),
        column(g.right.east) << 32 | fusible << 1 | 1,
    ];
    let slot = slot_of(key.iter().copied(), COMPARISON_SLOTS);
    COMPARISONS.with(|kept| {
        let mut kept = kept.borrow_mut();
        if kept.is_empty() {
            // (No kept key ends in a clear bit.)
            kept.resize(COMPARISON_SLOTS, ([0; 4], [0; 2]));
        }
        let (k, found) = kept[slot];
        if k == key {
            debug_assert_eq!(found, compare_stretched(g, rows));
            return found;
        }
        let found = compare_stretched(g, rows);
        kept[slot] = (key, found);
        found
    })
}

/// III D's line-by-line comparison, pixel by pixel: the group's right pixels brought onto its
/// left pixels by the group's own linear stretch (the virtual image's mapping: the fused west
/// boundary onto the fused west boundary, the east onto the east, linearly between, to the
/// nearest pixel), each pair of census signatures compared bit by bit. The thesis's two
/// arguments against pixel-to-pixel comparison are answered here: parts of different widths
/// are stretched onto each other, and a census, comparing only the order of intensities in a
/// window, is not thrown by an edge redistributed among neighbouring pixels. Where only one
/// boundary is fusible the other image is shifted by that boundary's disparity; where none is,
/// nothing is compared. Returns [bits that differ, bits set in either].
fn compare_stretched(g: &Group, (left, right): (&[u128], &[u128])) -> [u32; 2] {
    let (lw, le, rw, re) = (g.left.west, g.left.east, g.right.west, g.right.east);
    let mut differ = 0u32;
    let mut set = 0u32;
    let mut compare = |xl: i64, xr: i64| {
        let (a, b) = (left[xl as usize], right[xr as usize]);
        differ += (a ^ b).count_ones();
        set += (a | b).count_ones();
    };
    match (g.west, g.east) {
        (Some(_), Some(_)) => {
            let (wl, wr) = (le - lw, re - rw);
            if wl == 0 {
                compare(lw, rw);
            } else {
                // xr = rw + ((xl − lw)·2wr + wl) div 2wl, rounded to the nearest pixel in
                // integers, stepped west to east without a division per pixel.
                let (step, carry) = ((2 * wr) / (2 * wl), (2 * wr) % (2 * wl));
                let (mut xr, mut rest) = (rw + wl / (2 * wl), wl % (2 * wl));
                for xl in lw..=le {
                    compare(xl, xr);
                    xr += step;
                    rest += carry;
                    if rest >= 2 * wl {
                        rest -= 2 * wl;
                        xr += 1;
                    }
                }
            }
        }
        (Some(d), None) => {
            for xl in lw..=le.min(re + d) {
                compare(xl, xl - d);
            }
        }
        (None, Some(d)) => {
            for xl in lw.max(rw + d)..=le {
                compare(xl, xl - d);
            }
        }
        (None, None) => {}
    }
    [differ, set]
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
    match evaluate_alone(left, right, hypothesis, params, bounds.local) {
        Alone::Possible(alone) => alone
            .in_context(context, bounds)
            .map(Evaluated::into_evaluation),
        Alone::Impossible | Alone::Exceeds(_) => None,
    }
}

/// What the evaluator finds of a hypothesis without looking at the fusion's state: everything
/// but the contextual doubt, which alone depends on the other matches (III D). It is the same
/// whenever the same parts are evaluated again, so the control structure may remember it.
#[derive(Debug, Clone, PartialEq)]
pub enum Alone {
    /// No line is fusible: impossible under any bounds and in any context.
    Impossible,
    /// The local doubt exceeds every bound below this value (evaluation stopped there).
    Exceeds(f64),
    Possible(Arc<AloneEvaluation>),
}

/// A possible match's evaluation before its context is consulted.
#[derive(Debug, Clone, PartialEq)]
pub struct AloneEvaluation {
    /// The geometric doubt alone (at most the local doubt, up to rounding): the evaluation
    /// stops at a local bound below it, or below the local doubt.
    geometric: f64,
    /// `contextual_doubt` is 0 and `total_doubt` the local doubt until [`Self::in_context`].
    /// Its lists are empty when it is `deferred`.
    evaluation: Evaluation,
    /// For an expansion evaluated from its match's lines: the context of its fresh lines only
    /// (see [`Deferred`]).
    deferred: Option<Box<Deferred>>,
}

/// The context of an expansion's fresh lines (those of the region added to its match), whose
/// other lines' context is its match's: its contextual doubt is its match's terms over those
/// lines ([`KeptSums`]) plus these lines' terms, and its lists are made only for a candidate
/// that stands ([`evaluate_alone_expanding`] with its match's lines).
#[derive(Debug, Clone, PartialEq)]
pub struct Deferred {
    /// The region added to the match, its image and identifier.
    side: Side,
    region: u32,
    /// The match's first line, and the added region's first and last lines.
    top: u32,
    rows: (u32, u32),
    /// The fresh lines' fused boundaries, each with the regions beyond it.
    facings: Vec<(Pair, Facing)>,
    /// The fresh lines' searches for occluders: image, share, and what it found in `found`.
    scans: Vec<(Side, f64, std::ops::Range<u32>)>,
    found: Vec<u32>,
}

impl Deferred {
    /// An estimate of the heap it holds.
    pub(crate) fn bytes(&self) -> usize {
        std::mem::size_of::<Self>()
            + std::mem::size_of_val(self.facings.as_slice())
            + std::mem::size_of_val(self.scans.as_slice())
            + std::mem::size_of_val(self.found.as_slice())
    }
}

impl AloneEvaluation {
    /// The least local bound under which this hypothesis is not cut off early.
    pub fn least_local_bound(&self) -> f64 {
        self.geometric.max(self.evaluation.local_doubt)
    }

    /// The evaluation with no context yet (contextual doubt 0).
    pub fn evaluation(&self) -> &Evaluation {
        &self.evaluation
    }

    /// An estimate of the heap its deferred context holds (0 when its lists are made).
    pub(crate) fn deferred_bytes(&self) -> usize {
        self.deferred.as_ref().map_or(0, |d| d.bytes())
    }

    /// A deferred expansion with its lists, made from the lines of its match (`lines`, those
    /// it was evaluated from) and its fresh lines' context: what [`evaluate_alone_expanding`]
    /// gives it, without evaluating it again. The lists are in the order the evaluator makes
    /// them: searches and boundaries line by line, each list's entries in order of first
    /// appearance.
    pub fn with_lists_from(&self, lines: &LineCache) -> Arc<AloneEvaluation> {
        let d = self.deferred.as_ref().expect("a deferred evaluation");
        let (a, b) = ((d.rows.0 - d.top) as usize, (d.rows.1 - d.top) as usize + 1);
        let h = lines.lines.len();
        let cached = |k: usize| lines.scan_starts[k] as usize;
        let (occlusion_excuses, occlusion_shares) = interned_lists(
            &lines.excuses,
            &lines.scans,
            (cached(a), cached(b), cached(h)),
            d.scans.iter().map(|(side, share, f)| {
                (*side, *share, &d.found[f.start as usize..f.end as usize])
            }),
        );
        let faced = |k: usize| lines.facing_starts[k] as usize;
        let boundaries = lines.facings[..faced(a)]
            .iter()
            .chain(&d.facings)
            .chain(&lines.facings[faced(b)..faced(h)]);
        let mut pairs = Pairs::default();
        let mut facings = Vec::with_capacity(faced(h) + d.facings.len());
        let mut points = Vec::with_capacity(facings.capacity());
        for (beyond, f) in boundaries {
            let pair = pairs.add(*beyond, f.weight);
            facings.push(Facing { pair, ..*f });
            points.push(f.point());
        }
        let e = &self.evaluation;
        Arc::new(AloneEvaluation {
            geometric: self.geometric,
            evaluation: Evaluation {
                neighbor_pairs: pairs.finish(),
                occlusion_excuses,
                occlusion_shares,
                facings,
                points,
                ..e.clone()
            },
            deferred: None,
        })
    }

    /// The added region (image and identifier) of an expansion whose lists are deferred.
    pub fn deferred_region(&self) -> Option<(Side, u32)> {
        self.deferred.as_ref().map(|d| (d.side, d.region))
    }

    /// The full evaluation in `context`, exactly as [`evaluate`] gives it under `bounds`. Not
    /// for a deferred evaluation (see [`Self::in_context_kept`]).
    pub fn in_context(
        self: &Arc<Self>,
        context: &impl Context,
        bounds: Bounds,
    ) -> Option<Evaluated> {
        debug_assert!(
            self.deferred.is_none(),
            "a deferred evaluation without its match"
        );
        self.weighed(bounds, |past| self.contextual_within(context, past))
    }

    /// The contextual doubt in `context`, unbounded. Not for a deferred evaluation.
    pub fn contextual_in(&self, context: &impl Context) -> f64 {
        debug_assert!(
            self.deferred.is_none(),
            "a deferred evaluation without its match"
        );
        self.contextual_within(context, &Past::NEVER)
            .expect("no bound is passed")
    }

    /// [`contextual_sum_within`] of the evaluation's lists: the contextual doubt, or the terms
    /// summed when it passed `past`.
    pub(crate) fn contextual_sum(&self, context: &impl Context, past: &Past) -> Result<f64, i64> {
        debug_assert!(
            self.deferred.is_none(),
            "a deferred evaluation without its match"
        );
        let e = &self.evaluation;
        contextual_sum_within(
            &e.neighbor_pairs,
            &e.occlusion_excuses,
            &e.occlusion_shares,
            &e.facings,
            e.minimum_disparity,
            context,
            past,
        )
    }

    /// [`contextual_sum_within`] of the evaluation's lists, `None` once past.
    fn contextual_within(&self, context: &impl Context, past: &Past) -> Option<f64> {
        self.contextual_sum(context, past).ok()
    }

    /// [`Self::in_context`], with the contextual doubt given by `contextual` (asked only when
    /// the bounds let it count, with where they pass; `None`: the doubt passes them): one
    /// known to stand in the context, say.
    pub(crate) fn in_context_known(
        self: &Arc<Self>,
        bounds: Bounds,
        contextual: impl FnOnce(&Past) -> Option<f64>,
    ) -> Option<Evaluated> {
        self.weighed(bounds, contextual)
    }

    /// [`Self::in_context`] of a deferred expansion, with `kept` its match's terms in
    /// `context` ([`KeptSums`]): the same doubt, from the fresh lines' terms alone.
    pub fn in_context_kept<K: std::ops::Deref<Target = KeptSums>>(
        self: &Arc<Self>,
        context: &impl Context,
        bounds: Bounds,
        kept: impl FnOnce() -> K,
    ) -> Option<Evaluated> {
        let d = self.deferred.as_ref().expect("a deferred evaluation");
        let md = self.evaluation.minimum_disparity;
        self.weighed(bounds, |past| {
            let (a, b) = ((d.rows.0 - d.top) as usize, (d.rows.1 - d.top) as usize + 1);
            let kept = kept();
            let p = &kept.0;
            let mut sum = p[a] + (p[p.len() - 1] - p[b]);
            for (beyond, f) in &d.facings {
                sum += facing_term(f, *beyond, context);
                if past.by(sum) {
                    return None;
                }
            }
            for (side, share, found) in &d.scans {
                let occluders = &d.found[found.start as usize..found.end as usize];
                sum += scan_term(*side, occluders, *share, md, context);
                if past.by(sum) {
                    return None;
                }
            }
            Some(inexact(sum).min(MAX_DOUBT))
        })
    }

    /// The evaluation with the contextual doubt `contextual` (found only when the bounds let
    /// it count; `None` from it once its terms so far pass the total bound).
    fn weighed(
        self: &Arc<Self>,
        bounds: Bounds,
        contextual: impl FnOnce(&Past) -> Option<f64>,
    ) -> Option<Evaluated> {
        let e = &self.evaluation;
        // Contextual doubt is never negative: past the total bound already.
        if bounds.local < self.least_local_bound() || e.local_doubt > bounds.total {
            return None;
        }
        let contextual = contextual(&Past {
            local: e.local_doubt,
            total: bounds.total,
        })?;
        let total_doubt = e.local_doubt + contextual;
        if total_doubt > bounds.total {
            return None;
        }
        Some(Evaluated {
            alone: Arc::clone(self),
            contextual_doubt: contextual,
            total_doubt,
        })
    }
}

/// An evaluation in a context that shares its context-free part (with the memo): what the
/// control structure weighs, copied into an [`Evaluation`] only when a match is made of it.
#[derive(Debug, Clone)]
pub struct Evaluated {
    alone: Arc<AloneEvaluation>,
    pub contextual_doubt: f64,
    pub total_doubt: f64,
}

impl Evaluated {
    /// Whether its lists are deferred (an expansion from its match's lines; see
    /// [`Self::with_lists`]).
    pub fn is_deferred(&self) -> bool {
        self.alone.deferred.is_some()
    }

    /// Its context-free part.
    pub fn alone(&self) -> &Arc<AloneEvaluation> {
        &self.alone
    }

    /// The same evaluation with the lists of `alone`, the same hypothesis evaluated in full.
    pub fn with_lists(self, alone: Arc<AloneEvaluation>) -> Evaluated {
        debug_assert!(
            alone.deferred.is_none()
                && alone.evaluation.local_doubt == self.alone.evaluation.local_doubt
                && alone.evaluation.minimum_disparity == self.alone.evaluation.minimum_disparity,
            "lists of another hypothesis"
        );
        Evaluated { alone, ..self }
    }

    pub fn local_doubt(&self) -> f64 {
        self.alone.evaluation.local_doubt
    }
    pub fn minimum_disparity(&self) -> u32 {
        self.alone.evaluation.minimum_disparity
    }
    pub fn neighbor_pairs(&self) -> &[NeighborPair] {
        &self.alone.evaluation.neighbor_pairs
    }
    pub fn occlusion_excuses(&self) -> &[OcclusionExcuse] {
        &self.alone.evaluation.occlusion_excuses
    }
    pub fn occlusion_shares(&self) -> &[(u32, f64)] {
        &self.alone.evaluation.occlusion_shares
    }
    pub fn facings(&self) -> &[Facing] {
        &self.alone.evaluation.facings
    }
    pub fn points(&self) -> &[FusedPoint] {
        &self.alone.evaluation.points
    }
    pub fn into_evaluation(self) -> Evaluation {
        let (contextual_doubt, total_doubt) = (self.contextual_doubt, self.total_doubt);
        let evaluation = Arc::try_unwrap(self.alone)
            .map(|a| a.evaluation)
            .unwrap_or_else(|shared| shared.evaluation.clone());
        Evaluation {
            contextual_doubt,
            total_doubt,
            ..evaluation
        }
    }
}

/// The context-free part of [`evaluate`], stopping early when the local doubt passes
/// `local_bound`.
pub fn evaluate_alone(
    left: &View,
    right: &View,
    hypothesis: Hypothesis,
    params: EvaluatorParams,
    local_bound: f64,
) -> Alone {
    evaluate_alone_expanding(left, right, hypothesis, params, local_bound, None)
}

/// [`evaluate_alone`] of a hypothesis that is `expansion`'s match with its region added, if
/// given: the same answer, computing only the lines the region lies on.
pub fn evaluate_alone_expanding(
    left: &View,
    right: &View,
    hypothesis: Hypothesis,
    params: EvaluatorParams,
    local_bound: f64,
    expansion: Option<Expansion>,
) -> Alone {
    let alone = evaluate_lines(
        left,
        right,
        hypothesis,
        params,
        local_bound,
        expansion,
        false,
    );
    debug_assert!(
        expansion.is_none()
            || alone == evaluate_lines(left, right, hypothesis, params, local_bound, None, false),
        "an expansion evaluated from its match's lines differs from its full evaluation"
    );
    alone
}

/// [`evaluate_alone_expanding`] of an expansion, its lists deferred where its match's lines
/// hold their context (see [`Deferred`]): the same doubts, and its contextual doubt from
/// [`AloneEvaluation::in_context_kept`].
pub fn evaluate_alone_deferring(
    left: &View,
    right: &View,
    hypothesis: Hypothesis,
    params: EvaluatorParams,
    local_bound: f64,
    expansion: Expansion,
) -> Alone {
    let alone = evaluate_lines(
        left,
        right,
        hypothesis,
        params,
        local_bound,
        Some(expansion),
        true,
    );
    debug_assert!(
        {
            let full = evaluate_lines(left, right, hypothesis, params, local_bound, None, false);
            match (&alone, &full) {
                (Alone::Possible(a), Alone::Possible(b)) if a.deferred.is_some() => {
                    a.geometric == b.geometric
                        && a.evaluation.local_doubt == b.evaluation.local_doubt
                        && a.evaluation.minimum_disparity == b.evaluation.minimum_disparity
                        && a.evaluation.height == b.evaluation.height
                }
                _ => alone == full,
            }
        },
        "an expansion evaluated from its match's lines differs from its full evaluation"
    );
    alone
}

fn evaluate_lines(
    left: &View,
    right: &View,
    hypothesis: Hypothesis,
    params: EvaluatorParams,
    local_bound: f64,
    expansion: Option<Expansion>,
    defer: bool,
) -> Alone {
    if hypothesis.left.is_empty() || hypothesis.right.is_empty() {
        return Alone::Impossible;
    }
    // An expansion's extent is its match's and its region's (its parts are theirs).
    let (top, bottom) = match expansion {
        Some(e) => {
            let view = if e.side == Side::Left { left } else { right };
            let region = view.region(e.region);
            (
                e.lines.top.min(region.location.line),
                e.lines.bottom.max(region.bottom),
            )
        }
        None => extent(left, right, hypothesis),
    };
    debug_assert_eq!((top, bottom), extent(left, right, hypothesis));
    let height = bottom - top + 1;
    let per_line = MAX_DOUBT / height as f64;
    let max_d = params.max_disparity as i64;
    let pixels = correlates(left, right, params);
    // The match's composites serve whatever the region does to the extent (they are sums over
    // the parts, line-free); its known lines only where the extent stays as it was.
    let grown_from = expansion.as_ref().map(|e| (e.lines, e.side, e.region));
    let expansion = expansion.filter(|e| e.lines.top == top && e.lines.bottom == bottom);
    let source = match expansion {
        Some(e) => {
            let view = if e.side == Side::Left { left } else { right };
            let region = view.region(e.region);
            let (from, to) = (region.location.line, region.bottom);
            LineSource::Expansion {
                cache: e.lines,
                side: crate::state::side_index(e.side),
                region: e.region,
                rows: from..=to,
                added: LineSpans::unmerged(view, &[e.region], from, to, pixels),
            }
        }
        // An expansion that lengthens its match: the match's spans, the region's merged into
        // its rows, over the longer extent (no sort of the whole match's intervals).
        None => {
            let spans = match grown_from {
                Some((cache, side, region)) => {
                    let view = if side == Side::Left { left } else { right };
                    let r = view.region(region);
                    let from = r.location.line;
                    let added = LineSpans::unmerged(view, &[region], from, r.bottom, pixels);
                    let s = crate::state::side_index(side);
                    [0, 1].map(|image| {
                        let added = (image == s).then_some((&added, from));
                        cache.unmerged[image]
                            .extended(cache.top, added, top, bottom)
                            .merged()
                    })
                }
                None => [
                    LineSpans::new(left, hypothesis.left, top, bottom, pixels),
                    LineSpans::new(right, hypothesis.right, top, bottom, pixels),
                ],
            };
            debug_assert_eq!(
                spans,
                [
                    LineSpans::new(left, hypothesis.left, top, bottom, pixels),
                    LineSpans::new(right, hypothesis.right, top, bottom, pixels),
                ]
            );
            let [l, r] = spans;
            LineSource::Spans(l, r)
        }
    };

    // Geometric invariance, line by line, with early termination: the geometric doubt summed
    // exactly in line order, and the first line past the bound stops it. An expansion's kept
    // lines are summed where they lie ([`LineCache::exceeds`]); the region's rows, computed
    // afresh, are one block.
    let mut fresh: Vec<Line> = Vec::with_capacity(match &source {
        LineSource::Expansion { rows, .. } => rows.clone().count(),
        LineSource::Spans(..) => height as usize,
    });
    let mut geometric: i64 = 0;
    // The hypothesis's lines `a..b` (from `top`) are `fresh`; the others its match's.
    let (a, b) = match &source {
        LineSource::Spans(l, r) => {
            for y in top..=bottom {
                let k = (y - top) as usize;
                let census = census_rows(left, right, y, params);
                let line = geometry(l.on(k), r.on(k), y, max_d, per_line, census);
                geometric += exact(line.doubt);
                if inexact(geometric) > local_bound {
                    return Alone::Exceeds(inexact(geometric));
                }
                fresh.push(line);
            }
            (0, height as usize)
        }
        LineSource::Expansion {
            cache,
            side,
            rows,
            added,
            ..
        } => {
            let (a, b) = (
                (rows.start() - top) as usize,
                (rows.end() - top) as usize + 1,
            );
            if let Some(past) = cache.exceeds(0..a, 0, local_bound) {
                return Alone::Exceeds(past);
            }
            geometric = cache.prefix[a].geometric;
            let mut scratch = [Vec::new(), Vec::new()];
            for y in rows.clone() {
                let k = (y - top) as usize;
                // The line's spans as the whole hypothesis would give them: the match's and
                // the region's intervals west to east, then merged.
                for (image, row) in scratch.iter_mut().enumerate() {
                    let region = if image == *side {
                        added.on((y - rows.start()) as usize)
                    } else {
                        &[]
                    };
                    merged_row(cache.unmerged[image].on(k), region, row);
                }
                let census = census_rows(left, right, y, params);
                let line = geometry(&scratch[0], &scratch[1], y, max_d, per_line, census);
                geometric += exact(line.doubt);
                if inexact(geometric) > local_bound {
                    return Alone::Exceeds(inexact(geometric));
                }
                fresh.push(line);
            }
            let offset = geometric - cache.prefix[b].geometric;
            if let Some(past) = cache.exceeds(b..height as usize, offset, local_bound) {
                return Alone::Exceeds(past);
            }
            geometric = offset + cache.prefix[height as usize].geometric;
            (a, b)
        }
    };
    let geometric = inexact(geometric);
    // Issue 13: a match almost wholly hidden in one image is a hypothesis with next to no
    // evidence; beyond the limit it is impossible, in any context.
    if params.most_occluded < 1.0 && geometric > params.most_occluded * MAX_DOUBT {
        return Alone::Impossible;
    }
    let kept = match &source {
        LineSource::Expansion { cache, .. } => Some(*cache),
        LineSource::Spans(..) => None,
    };
    let line_at = |k: usize| -> &Line {
        if (a..b).contains(&k) {
            &fresh[k - a]
        } else {
            &kept.expect("a kept line").lines[k]
        }
    };
    // What the lines add to the local doubt: an expansion's lines but the fresh ones and their
    // neighbours (whose smoothness they change) are its match's ([`LineCache::prefix`]).
    let h = height as usize;
    let widths = (left.width() as i64, right.width() as i64);
    let (from, to) = match kept {
        Some(_) => (a.saturating_sub(1), (b + 1).min(h)),
        None => (0, h),
    };
    let mut totals = match kept {
        Some(cache) => cache.prefix[from]
            .sum(&cache.prefix[h])
            .less(&cache.prefix[to]),
        None => Totals::default(),
    };
    for k in from..to {
        let prev = k.checked_sub(1).map(line_at);
        let next = (k + 1 < h).then(|| line_at(k + 1));
        totals.add(&Totals::of_line(
            prev,
            line_at(k),
            next,
            per_line,
            pixels,
            widths,
        ));
    }
    if let Some(cache) = kept {
        let (above, below) = (&cache.prefix[from], cache.least_below[to]);
        totals.least_fused = totals.least_fused.min(above.least_fused).min(below.0);
        totals.least_possible = totals.least_possible.min(above.least_possible).min(below.1);
    }
    if totals.possible == 0 {
        return Alone::Impossible;
    }
    // No evidence, no match (issue 17): a match's disparity is told by its fused boundaries,
    // and a boundary at the border of either image is where that image ends, not an edge of
    // the scene. A match none of whose fused boundaries lies inside both images (a whole-image
    // region of a covered lens, of a uniform grey) has nothing that tells one disparity from
    // another.
    if totals.seen == 0 {
        return Alone::Impossible;
    }
    let minimum_disparity = totals.minimum_disparity();
    let shape_doubt = inexact(totals.shape);
    // The mean over lines of the fraction of 10/H the line's doubt leaves.
    let p = 1.0 - shape_doubt / MAX_DOUBT;

    let (left_parts, right_parts) = (Parts::new(hypothesis.left), Parts::new(hypothesis.right));
    // Tie breakers: average intensity and shade vectors, area to area.
    // An expansion's composites are its match's with the region's terms added (the sums are
    // exact, so the same in any order).
    let composites = match grown_from {
        Some((cache, side, region)) => {
            let mut known = cache.composites;
            let (view, parts) = if side == Side::Left {
                (left, left_parts)
            } else {
                (right, right_parts)
            };
            known[crate::state::side_index(side)].add(view, parts, region);
            known
        }
        None => [
            Composite::of(left, left_parts),
            Composite::of(right, right_parts),
        ],
    };
    debug_assert_eq!(
        composites,
        [
            Composite::of(left, left_parts),
            Composite::of(right, right_parts)
        ]
    );
    let (al, il, sl) = composites[0].averaged();
    let (ar, ir, sr) = composites[1].averaged();
    let total_area = al + ar;
    let shade_dif: f64 = (0..4).map(|k| (sl[k].1 - sr[k].1).abs()).sum::<f64>() * MAX_DOUBT
        / (4.0 * total_area * 255.0);
    let int_dif = match params.intensity {
        IntensityComparison::AreaToArea => (il - ir).abs() * MAX_DOUBT / 255.0,
        IntensityComparison::LineByLine | IntensityComparison::Correlation => {
            // Each line with fusible groups weighs equally ([`Totals::intensity`]).
            inexact(totals.intensity) / totals.possible as f64 * MAX_DOUBT / 255.0
        }
    };
    let arrows_per_pixel: f64 = (0..4).map(|k| sl[k].0 + sr[k].0).sum::<f64>() / total_area;
    let tie_breakers = (shade_dif + int_dif * (1.0 - arrows_per_pixel / 4.0)).clamp(0.0, MAX_DOUBT);
    let intensity_doubt = if params.photometric && left.has_intensity() && right.has_intensity() {
        let (photo, evidence) = totals.photometric_doubt();
        (1.0 - evidence) * tie_breakers + evidence * photo
    } else {
        tie_breakers
    };
    let local_doubt = (shape_doubt + p * intensity_doubt).min(MAX_DOUBT);
    if local_doubt > local_bound {
        return Alone::Exceeds(local_doubt.max(geometric));
    }

    // The context: neighbour pairs on fusible sides, occlusion excuses elsewhere.
    let d = minimum_disparity as i64;
    let whole = 1.0 / height as f64;
    let last_column = left.width() - 1;
    // An expansion whose match's lines searched for occluders at its own minimum disparity
    // finds on those lines what its match found there: only its fresh lines' context is
    // listed, and its contextual doubt adds their terms to the match's (`KeptSums`).
    if let LineSource::Expansion {
        cache,
        side,
        region,
        rows,
        ..
    } = &source
    {
        if defer && params.smoothness && cache.minimum_disparity == Some(minimum_disparity) {
            let mut deferred = Deferred {
                side: if *side == 0 { Side::Left } else { Side::Right },
                region: *region,
                top,
                rows: (*rows.start(), *rows.end()),
                facings: Vec::new(),
                scans: Vec::new(),
                found: Vec::new(),
            };
            let mut found = Vec::new();
            for line in &fresh {
                line_context(
                    line,
                    (left, right),
                    (d, max_d, whole),
                    |side, range, share| {
                        let parts = match side {
                            Side::Left => left_parts,
                            Side::Right => right_parts,
                        };
                        let view = if side == Side::Left { left } else { right };
                        occluders_into(view, parts, line.y, range, &mut found);
                        let from = deferred.found.len() as u32;
                        deferred.found.extend_from_slice(&found);
                        deferred
                            .scans
                            .push((side, share, from..deferred.found.len() as u32));
                    },
                    |b| {
                        deferred
                            .facings
                            .push((b.beyond, b.facing(line.y, 0, last_column)))
                    },
                );
            }
            return Alone::Possible(Arc::new(AloneEvaluation {
                geometric,
                evaluation: Evaluation {
                    local_doubt,
                    contextual_doubt: 0.0,
                    total_doubt: local_doubt,
                    minimum_disparity,
                    neighbor_pairs: Vec::new(),
                    occlusion_excuses: Vec::new(),
                    occlusion_shares: Vec::new(),
                    facings: Vec::new(),
                    points: Vec::new(),
                    height,
                },
                deferred: Some(Box::new(deferred)),
            }));
        }
    }
    let lines: Vec<&Line> = (0..h).map(line_at).collect();
    // (left neighbour, right neighbour) with its doubt factor.
    let mut pairs = Pairs::default();
    let mut excuses = Excuses::default();
    // A fused point (and a facing) for every fusible boundary of a group: sized at once.
    let fused_boundaries: usize = lines
        .iter()
        .flat_map(|l| l.groups.iter())
        .map(|g| g.west.is_some() as usize + g.east.is_some() as usize)
        .sum();
    let mut facings = Vec::with_capacity(if params.smoothness {
        fused_boundaries
    } else {
        0
    });
    // The occluders of an excuse are found into one buffer and copied into the list only when
    // the excuse is new (most repeat one of an earlier line). An expansion's kept lines search
    // what its match's lines searched, and find what they found (see [`LineCache`]).
    let mut found: Vec<u32> = Vec::new();
    let mut points = Vec::with_capacity(fused_boundaries);
    for (k, &line) in lines.iter().enumerate() {
        let y = line.y;
        let kept = match &source {
            LineSource::Expansion { cache, rows, .. } if !rows.contains(&y) => Some(*cache),
            _ => None,
        };
        let mut scan = 0;
        line_context(
            line,
            (left, right),
            (d, max_d, whole),
            |side, range, share| {
                let known = kept.and_then(|c| c.occluders(k, scan, side, range));
                scan += 1;
                let occluders = match known {
                    Some(known) => known,
                    None => {
                        let (view, parts) = match side {
                            Side::Left => (left, left_parts),
                            Side::Right => (right, right_parts),
                        };
                        occluders_into(view, parts, y, range, &mut found);
                        found.as_slice()
                    }
                };
                excuses.add(side, occluders, share);
            },
            |b| {
                let pair = pairs.add(b.beyond, b.share);
                let facing = b.facing(y, pair, last_column);
                points.push(facing.point());
                if params.smoothness {
                    facings.push(facing);
                }
            },
        );
    }
    let (occlusion_excuses, occlusion_shares) = excuses.finish();
    let neighbor_pairs = pairs.finish();
    Alone::Possible(Arc::new(AloneEvaluation {
        geometric,
        evaluation: Evaluation {
            local_doubt,
            contextual_doubt: 0.0,
            total_doubt: local_doubt,
            minimum_disparity,
            neighbor_pairs,
            occlusion_excuses,
            occlusion_shares,
            facings,
            points,
            height,
        },
        deferred: None,
    }))
}

/// The excuses and searches' shares of an expansion, as [`Excuses`] makes them from its
/// searches in order: its match's searches `scans` before `a` and from `b` to `h` (with their
/// interned excuses, `interned`), and the `fresh` searches of the lines between. The match's
/// searches are numbered by their table numbers, not hashed: only the fresh ones are (a large
/// match's thousands of searches were hashed at every growth step: a quarter of a full-size
/// fusion's serial work). The same lists as `Excuses`: the same first appearances, in order,
/// and each excuse's shares summed in the same order.
fn interned_lists<'s>(
    interned: &InternedScans,
    scans: &[Scan],
    (a, b, h): (usize, usize, usize),
    fresh: impl Iterator<Item = (Side, f64, &'s [u32])>,
) -> (Vec<OcclusionExcuse>, Vec<(u32, f64)>) {
    const NONE: u32 = u32::MAX;
    let table = &interned.table;
    // Fresh excuses the table does not know, numbered after its own.
    let mut extra = ExcuseTable::default();
    // Per table (then extra) number, the excuse's place in the list (NONE: not yet found).
    let mut place = vec![NONE; table.len()];
    let mut list: Vec<(u32, f64)> = Vec::with_capacity(h - b + a);
    let mut shares: Vec<(u32, f64)> = Vec::with_capacity(h - b + a);
    let mut add = |id: u32, share: f64, place: &mut Vec<u32>| {
        let slot = &mut place[id as usize];
        if *slot == NONE {
            *slot = list.len() as u32;
            list.push((id, share));
        } else {
            list[*slot as usize].1 += share;
        }
        shares.push((*slot, share));
    };
    for (&id, scan) in interned.ids[..a].iter().zip(&scans[..a]) {
        add(id, scan.share, &mut place);
    }
    for (side, share, occluders) in fresh {
        let id = match table.find(side, occluders, Excuses::hash(side, occluders)) {
            Some(id) => id,
            None => {
                let id = table.len() as u32 + extra.intern(side, occluders);
                if place.len() <= id as usize {
                    place.resize(id as usize + 1, NONE);
                }
                id
            }
        };
        add(id, share, &mut place);
    }
    for (&id, scan) in interned.ids[b..h].iter().zip(&scans[b..h]) {
        add(id, scan.share, &mut place);
    }
    shares.sort_by_key(|&(e, _)| e);
    let key = |id: u32| match id.checked_sub(table.len() as u32) {
        None => table.key(id),
        Some(e) => extra.key(e),
    };
    let excuses = list
        .into_iter()
        .map(|(id, doubt_factor)| {
            let (side, occluders) = key(id);
            OcclusionExcuse {
                side,
                occluders: occluders.to_vec(),
                doubt_factor,
            }
        })
        .collect();
    (excuses, shares)
}

/// The neighbour pairs of an evaluation as its fused boundaries are added: one per pair, in
/// order of first appearance, with the boundaries' summed shares. A line's neighbours are
/// mostly the line above's, so a short list is searched from its end; but a large match faces
/// thousands of pairs, so past [`Pairs::INDEXED`] of them each is found through a hash (a
/// search of the list made a large match's lists quadratic: 9 % of a full-size fusion).
/// Pairs are unique, so either way finds the same entry.
#[derive(Default)]
struct Pairs {
    list: Vec<(Pair, f64)>,
    /// Once indexed: each pair's place in the list.
    index: HashMap<Pair, u32, BuildHasherDefault<FxHasher>>,
}

impl Pairs {
    const INDEXED: usize = 32;

    /// Adds `factor` to the entry of `pair`, appending it if new; its index.
    fn add(&mut self, pair: Pair, factor: f64) -> u32 {
        let found = if self.index.is_empty() {
            self.list
                .iter()
                .rposition(|(k, _)| *k == pair)
                .map(|k| k as u32)
        } else {
            self.index.get(&pair).copied()
        };
        if let Some(k) = found {
            self.list[k as usize].1 += factor;
            return k;
        }
        self.list.push((pair, factor));
        let k = self.list.len() as u32 - 1;
        if !self.index.is_empty() {
            self.index.insert(pair, k);
        } else if self.list.len() == Pairs::INDEXED {
            self.index.reserve(4 * Pairs::INDEXED);
            for (i, &(p, _)) in self.list.iter().enumerate() {
                self.index.insert(p, i as u32);
            }
        }
        k
    }

    fn finish(self) -> Vec<NeighborPair> {
        self.list
            .into_iter()
            .map(|((left, right), doubt_factor)| NeighborPair {
                left,
                right,
                doubt_factor,
            })
            .collect()
    }
}

/// The occlusion excuses of an evaluation as its searches are added: one per image and
/// occluders, in order of first appearance, with the searches' shares. A large match makes
/// thousands of distinct excuses, so past [`Excuses::INDEXED`] of them each is found through
/// a hash of its key instead of by a search of the list (which made building a large match's
/// lists quadratic: 15 % of a 224×187 crop's fusion at full size). Keys are unique, so either
/// way finds the same entry.
#[derive(Default)]
struct Excuses {
    list: Vec<((Side, Vec<u32>), f64)>,
    shares: Vec<(u32, f64)>,
    /// Once indexed: the last excuse of each hash, and per excuse the previous one of the same
    /// hash (plus one; 0 for none).
    index: HashMap<u64, u32, BuildHasherDefault<FxHasher>>,
    same_hash: Vec<u32>,
}

impl Excuses {
    /// Below this many excuses a search from the list's end is quicker than a hash (most
    /// repeat the line above's).
    const INDEXED: usize = 32;

    fn hash(side: Side, occluders: &[u32]) -> u64 {
        let mut h = FxHasher::default();
        h.write_u32(side as u32);
        for &o in occluders {
            h.write_u32(o);
        }
        h.finish()
    }

    /// Adds one search for occluders (its image, what it found, its share).
    fn add(&mut self, side: Side, occluders: &[u32], share: f64) {
        let indexed = !self.same_hash.is_empty();
        let found = if indexed {
            let hash = Excuses::hash(side, occluders);
            let mut entry = self.index.get(&hash).map_or(0, |&k| k + 1);
            while entry != 0 {
                let ((s, o), _) = &self.list[entry as usize - 1];
                if *s == side && o.as_slice() == occluders {
                    break;
                }
                entry = self.same_hash[entry as usize - 1];
            }
            entry.checked_sub(1).map(|k| k as usize)
        } else {
            self.list
                .iter()
                .rposition(|((s, o), _)| *s == side && o.as_slice() == occluders)
        };
        let at = match found {
            Some(k) => {
                self.list[k].1 += share;
                k
            }
            None => {
                self.list.push(((side, occluders.to_vec()), share));
                let k = self.list.len() - 1;
                if indexed {
                    self.index(k);
                } else if self.list.len() == Excuses::INDEXED {
                    for k in 0..self.list.len() {
                        self.index(k);
                    }
                }
                k
            }
        };
        self.shares.push((at as u32, share));
    }

    /// Indexes the list's excuse `k` (excuses are indexed in order).
    fn index(&mut self, k: usize) {
        let ((side, ref occluders), _) = self.list[k];
        let hash = Excuses::hash(side, occluders);
        let previous = self.index.insert(hash, k as u32);
        self.same_hash.push(previous.map_or(0, |p| p + 1));
    }

    /// The excuses, and the searches' shares with each excuse's together (so that the
    /// contextual doubt finds its occluders' best match once for all of them; its terms are
    /// exact, so their order does not matter).
    fn finish(self) -> (Vec<OcclusionExcuse>, Vec<(u32, f64)>) {
        let mut shares = self.shares;
        shares.sort_by_key(|&(e, _)| e);
        let excuses = self
            .list
            .into_iter()
            .map(|((side, occluders), doubt_factor)| OcclusionExcuse {
                side,
                occluders,
                doubt_factor,
            })
            .collect();
        (excuses, shares)
    }
}

/// A neighbour pair's regions: the left and right neighbours beyond a fused boundary.
type Pair = (Option<u32>, Option<u32>);

/// One fused boundary of a line's group, as [`line_context`] finds it.
struct Boundary {
    /// The regions just beyond it in both images.
    beyond: Pair,
    /// Its column in the left image and its disparity.
    column: i64,
    disparity: i64,
    /// The group's opposite boundary, if fused.
    other: Option<(i64, i64)>,
    east: bool,
    /// Its share of the match's vertical boundaries.
    share: f64,
}

impl Boundary {
    fn facing(&self, line: u32, pair: u32, last_column: u32) -> Facing {
        Facing {
            line,
            east: self.east,
            column: self.column as u32,
            disparity: self.disparity as u32,
            other: self.other.map(|(x, d)| (x as u32, d as u32)),
            pair,
            weight: self.share,
            last_column,
        }
    }
}

/// A line's context, in the order the evaluator lists it: its searches for occluders
/// ([`excuse_scans`], at the minimum disparity `d`, each with its share of the match's height
/// `whole`), then its groups' fused boundaries west to east, each facing the regions beyond it.
fn line_context(
    line: &Line,
    (left, right): (&View, &View),
    (d, max_d, whole): (i64, i64, f64),
    scan: impl FnMut(Side, (i64, i64), f64),
    mut boundary: impl FnMut(Boundary),
) {
    excuse_scans(line, d, max_d, whole, scan);
    if line.groups.is_empty() {
        return;
    }
    let yi = line.y as i64;
    let share = whole / (2.0 * line.groups.len() as f64);
    for g in line.groups.iter() {
        let (l, r) = (g.left, g.right);
        if let Some(dw) = g.west {
            boundary(Boundary {
                beyond: (
                    left.region_at(yi, l.west - 1),
                    right.region_at(yi, r.west - 1),
                ),
                column: l.west,
                disparity: dw,
                other: g.east.map(|de| (l.east, de)),
                east: false,
                share,
            });
        }
        if let Some(de) = g.east {
            boundary(Boundary {
                beyond: (
                    left.region_at(yi, l.east + 1),
                    right.region_at(yi, r.east + 1),
                ),
                column: l.east,
                disparity: de,
                other: g.west.map(|dw| (l.west, dw)),
                east: true,
                share,
            });
        }
    }
}

/// A hypothesis's parts in one image, with a membership test that searches them when they are
/// ascending, as the control structure gives them (a match may have many parts).
#[derive(Clone, Copy)]
struct Parts<'p> {
    ids: &'p [u32],
    ascending: bool,
}

impl<'p> Parts<'p> {
    fn new(ids: &'p [u32]) -> Self {
        Parts {
            ids,
            ascending: ids.windows(2).all(|w| w[0] < w[1]),
        }
    }

    fn contains(&self, q: u32) -> bool {
        if self.ascending {
            self.ids.binary_search(&q).is_ok()
        } else {
            self.ids.contains(&q)
        }
    }
}

/// The searches for occluders that a line's occlusion excuses make, in the order the
/// evaluator makes them: the image whose regions may occlude, the columns searched there (on
/// the line itself) and the excuse's share of the match. A line present in one image only is
/// searched at the minimum disparity `d`; a group's boundary that is not fused, between its
/// two images' boundaries (within the range `max_d`). The lists of neighbour pairs and of
/// excuses are separate, so the excuses may be found apart from the pairs.
fn excuse_scans(
    line: &Line,
    d: i64,
    max_d: i64,
    whole: f64,
    mut scan: impl FnMut(Side, (i64, i64), f64),
) {
    if line.groups.is_empty() {
        match (line.in_left, line.in_right) {
            (Some((west, east)), None) => scan(Side::Right, (west - d, east - d), whole),
            (None, Some((west, east))) => scan(Side::Left, (west + d, east + d), whole),
            // Nothing to search: an excuse without occluders.
            _ => scan(Side::Left, (1, 0), whole),
        }
        return;
    }
    let half = whole / (2.0 * line.groups.len() as f64);
    for g in line.groups.iter() {
        let (l, r) = (g.left, g.right);
        if g.west.is_none() {
            if l.west < r.west {
                scan(Side::Right, (l.west, r.west - 1), half);
            } else {
                scan(Side::Left, (r.west + max_d, l.west - 1), half);
            }
        }
        if g.east.is_none() {
            if l.east < r.east {
                scan(Side::Left, (l.east + 1, r.east), half);
            } else {
                scan(Side::Right, (r.east + 1, l.east - max_d), half);
            }
        }
    }
}

/// The regions of `view` on line `y` within the columns `range`, but `parts`, ascending, into
/// `found`.
fn occluders_into(view: &View, parts: Parts, y: u32, (from, to): (i64, i64), found: &mut Vec<u32>) {
    // A run of pixels is mostly one region: keep each run once, then sort.
    found.clear();
    let (from, to) = (from.max(0), to.min(view.width() as i64 - 1));
    if from <= to {
        for &q in &view.labels_on(y)[from as usize..=to as usize] {
            if found.last() != Some(&q) {
                found.push(q);
            }
        }
    }
    found.sort_unstable();
    found.dedup();
    found.retain(|&q| !parts.contains(q));
}

/// The composite of a match's parts in one image (III D's tie breakers): their area, the sum
/// of area times mean intensity, and per arrow direction the count and summed intensity of
/// their shade vectors' arrows, with the arrows conjured along touching parts' interfaces.
/// Sums are in fixed point (2⁻³² of a grey level), each term rounded once, so that they are
/// exact and the same in any order: an expansion adds its region's terms to its match's sums
/// and gets what its parts summed afresh would give.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
struct Composite {
    area: u64,
    light: i128,
    shade: [(u64, i128); 4],
}

/// Grey levels in the fixed point of [`Composite`]'s sums.
const FIXED: f64 = (1u64 << 32) as f64;

fn fixed(x: f64) -> i128 {
    (x * FIXED).round() as i128
}

impl Composite {
    fn of(view: &View, parts: Parts) -> Self {
        let mut c = Composite::default();
        for &r in parts.ids {
            c.region(view, r);
        }
        for &p in parts.ids {
            // Each touching pair is listed once, by its smaller region.
            for q in view
                .conjuring(p)
                .iter()
                .filter(|q| parts.contains(q.region))
            {
                c.conjure(view, p, q);
            }
        }
        c
    }

    /// The composite of `parts` and `r` (not among them), from that of `parts`.
    fn add(&mut self, view: &View, parts: Parts, r: u32) {
        self.region(view, r);
        for q in view
            .conjuring(r)
            .iter()
            .filter(|q| parts.contains(q.region))
        {
            self.conjure(view, r, q);
        }
        for p in view.touching(r).filter(|&p| p < r && parts.contains(p)) {
            if let Some(q) = view.conjuring(p).iter().find(|q| q.region == r) {
                self.conjure(view, p, q);
            }
        }
    }

    /// A part's own terms: its area, intensity and shade vector.
    fn region(&mut self, view: &View, r: u32) {
        let region = view.region(r);
        self.area += region.area as u64;
        self.light += region.area as i128 * fixed(region.intensity as f64);
        for (k, entry) in region.shade_vector.0.iter().enumerate() {
            self.shade[k].0 += entry.count as u64;
            self.shade[k].1 += entry.count as i128 * fixed(entry.intensity as f64);
        }
    }

    /// III D: "When the match consists of multiple features from an image and they are
    /// touching neighbors, arrows are conjured up along their interface and added to the
    /// composite shade vector." Each pixel edge between the touching parts `p` and `c.region`
    /// (their mean intensities differing by more than the network's CONTRAST) gets an arrow
    /// from the brighter part to the darker, of that difference's intensity.
    fn conjure(&mut self, view: &View, p: u32, c: &crate::view::Conjuring) {
        use protocol::ArrowDirection::{East, North, South, West};
        let ([p_west, q_west], [p_above, q_above]) = (c.west, c.above);
        // The arrow points from the brighter part to the darker one.
        let ip = view.region(p).intensity as f64;
        let iq = view.region(c.region).intensity as f64;
        let (brighter_west, darker_west, brighter_above, darker_above) = if ip > iq {
            (p_west, q_west, p_above, q_above)
        } else {
            (q_west, p_west, q_above, p_above)
        };
        let difference = fixed(c.difference);
        for (direction, count) in [
            (East, brighter_west),
            (West, darker_west),
            (South, brighter_above),
            (North, darker_above),
        ] {
            self.shade[direction as usize].0 += count as u64;
            self.shade[direction as usize].1 += count as i128 * difference;
        }
    }

    /// The area, the mean intensity and per direction (count, summed intensity), as the tie
    /// breakers weigh them.
    fn averaged(&self) -> (f64, f64, [(f64, f64); 4]) {
        let area = self.area as f64;
        let shade = self.shade.map(|(n, sum)| (n as f64, sum as f64 / FIXED));
        (area, self.light as f64 / FIXED / area, shade)
    }
}

/// Contextual doubt (III D) of a match with these neighbour pairs and excuses, in the current
/// context. Skeptical: an unmatched neighbour is as bad as the worst context, so making a
/// match never raises a neighbour's doubt and breaking one never lowers it. With `facings`
/// (the smoothness test on), cohesion is weighed line by line and a cohesive neighbour counts
/// its match's local doubt plus the roughness of the disparity trend across the boundary,
/// never more than an unmatched neighbour.
pub fn contextual_doubt(
    pairs: &[NeighborPair],
    excuses: &[OcclusionExcuse],
    shares: &[(u32, f64)],
    facings: &[Facing],
    minimum_disparity: u32,
    context: &impl Context,
) -> f64 {
    contextual_sum_within(
        pairs,
        excuses,
        shares,
        facings,
        minimum_disparity,
        context,
        &Past::NEVER,
    )
    .expect("no bound is passed")
}

/// Where a hypothesis's contextual doubt makes its total doubt pass a bound: its terms are
/// never negative, so once the terms summed so far pass it, the whole sum does, and the rest
/// need not be read (an economy that never changes a result: the same sums, cut short).
pub(crate) struct Past {
    pub local: f64,
    pub total: f64,
}

impl Past {
    /// No bound: the whole sum is found.
    pub const NEVER: Past = Past {
        local: 0.0,
        total: f64::INFINITY,
    };

    /// Whether contextual doubt `sum` (exact) or more makes the total doubt pass the bound,
    /// computed as [`AloneEvaluation::in_context`] computes the total doubt.
    pub(crate) fn by(&self, sum: i64) -> bool {
        self.local + inexact(sum).min(MAX_DOUBT) > self.total
    }
}

/// [`contextual_doubt`], or, as soon as it makes the total doubt `past` its bound, the terms
/// summed so far (exact, a lower bound of the whole sum).
pub(crate) fn contextual_sum_within(
    pairs: &[NeighborPair],
    excuses: &[OcclusionExcuse],
    shares: &[(u32, f64)],
    facings: &[Facing],
    minimum_disparity: u32,
    context: &impl Context,
    past: &Past,
) -> Result<f64, i64> {
    let facings = (!facings.is_empty()).then_some(facings);
    contextual_terms(
        pairs,
        facings,
        excuses,
        shares,
        minimum_disparity,
        context,
        past,
    )
    .map(doubt_of_terms)
}

/// The exact sum of the contextual terms of `pairs` (without facings: the smoothness test is
/// off) or of `facings` (each reading its pair in `pairs`), then of the searches' `shares`; or,
/// as soon as the sum so far makes the total doubt `past` its bound, that sum. Any run of the
/// lists may be summed so, and the runs' sums add up to the whole ([`exact`]).
pub(crate) fn contextual_terms(
    pairs: &[NeighborPair],
    facings: Option<&[Facing]>,
    excuses: &[OcclusionExcuse],
    shares: &[(u32, f64)],
    minimum_disparity: u32,
    context: &impl Context,
    past: &Past,
) -> Result<i64, i64> {
    let mut sum: i64 = 0;
    match facings {
        None => {
            for pair in pairs {
                let bound =
                    cohesive((pair.left, pair.right), context).map(|m| context.local_doubt(m));
                sum += exact(pair.doubt_factor * bound.unwrap_or(MAX_DOUBT));
                if past.by(sum) {
                    return Err(sum);
                }
            }
        }
        Some(facings) => {
            for f in facings {
                let pair = &pairs[f.pair as usize];
                sum += facing_term(f, (pair.left, pair.right), context);
                if past.by(sum) {
                    return Err(sum);
                }
            }
        }
    }
    // Shares of one excuse are together (see `occlusion_shares`): its best match found once.
    let mut best = (u32::MAX, MAX_DOUBT);
    for &(e, share) in shares {
        if best.0 != e {
            let excuse = &excuses[e as usize];
            best = (
                e,
                occlusion_bound(excuse.side, &excuse.occluders, minimum_disparity, context),
            );
        }
        sum += exact(share * best.1);
        if past.by(sum) {
            return Err(sum);
        }
    }
    Ok(sum)
}

/// The contextual doubt of its terms' exact sum.
pub(crate) fn doubt_of_terms(sum: i64) -> f64 {
    inexact(sum).min(MAX_DOUBT)
}

/// Contextual doubt sums its terms exactly, each rounded once to 2⁻⁴⁰ (terms are at most 10 and
/// never negative, so a sum of a hundred thousand fits), so that the terms of some lines plus
/// those of the others are the terms of all, in any order: an expansion's contextual doubt is
/// its match's terms on the lines it shares ([`KeptSums`]) plus its fresh lines'.
const EXACT: f64 = (1u64 << 40) as f64;

fn exact(x: f64) -> i64 {
    // Nearest, for a term that is never negative.
    (x * EXACT + 0.5) as i64
}

fn inexact(sum: i64) -> f64 {
    sum as f64 / EXACT
}

/// The match both neighbours of a pair are bound to, if one.
fn cohesive((left, right): Pair, context: &impl Context) -> Option<MatchId> {
    match (left, right) {
        (Some(l), Some(r)) => match (
            context.match_of(Side::Left, l),
            context.match_of(Side::Right, r),
        ) {
            (Some(a), Some(b)) if a == b => Some(a),
            _ => None,
        },
        _ => None,
    }
}

/// One facing's term: its weight times its cohesive neighbour's local doubt plus the
/// roughness of the trend across it (never more than an unmatched neighbour), or the most.
fn facing_term(f: &Facing, beyond: Pair, context: &impl Context) -> i64 {
    let doubt = cohesive(beyond, context).map(|m| {
        let trend = roughness(f, context.points_on(m, f.line));
        (context.local_doubt(m) + MAX_DOUBT * trend).min(MAX_DOUBT)
    });
    exact(f.weight * doubt.unwrap_or(MAX_DOUBT))
}

/// One search for occluders' term: its share times the least local doubt of a match of its
/// occluders at least as near as the match (minimum disparity), or the most.
fn scan_term(
    side: Side,
    occluders: &[u32],
    share: f64,
    minimum_disparity: u32,
    context: &impl Context,
) -> i64 {
    exact(share * occlusion_bound(side, occluders, minimum_disparity, context))
}

/// The least local doubt of a match of `occluders` at least as near as a match of this minimum
/// disparity, or the most.
fn occlusion_bound(
    side: Side,
    occluders: &[u32],
    minimum_disparity: u32,
    context: &impl Context,
) -> f64 {
    occluders
        .iter()
        .filter_map(|&q| context.bound_doubts(side, q))
        .filter(|&(d, _)| d >= minimum_disparity)
        .map(|(_, l)| l)
        .fold(None, |best: Option<f64>, l| {
            Some(best.map_or(l, |b| b.min(l)))
        })
        .unwrap_or(MAX_DOUBT)
}

/// The roughness of the disparity trend across one facing, in [0, 1]: the trend runs along the
/// line through the cohesive neighbour's far and near boundaries, the match's facing boundary
/// and its opposite one (up to four disparities on each side, so one line gives the thesis's
/// trends of 4 to 6); each interior disparity's distance from the straight line through its
/// two neighbours in the trend (linear in the column, so a slanted plane is smooth) is summed,
/// and taken relative to the trend's length in pixels: a deviation as long as the trend (a
/// disparity gradient of 1, Pollard–Mayhew–Frisby's limit) is maximally doubtful. Reading: a
/// neighbour with an insider on the line has its nearest border there, as the thesis asks.
fn roughness(f: &Facing, neighbour: &[FusedPoint]) -> f64 {
    let inside = |(x, d): (u32, u32)| x != 0 && x != f.last_column && x - d != 0;
    // The trend, outward from the match's opposite boundary: at most four points, kept off the
    // heap (this runs for every facing of every evaluation in context).
    let mut trend = [(0.0f64, 0.0f64); 4];
    let mut len = 0;
    for point in f
        .other
        .filter(|&p| inside(p))
        .into_iter()
        .chain([(f.column, f.disparity)])
    {
        trend[len] = (point.0 as f64, point.1 as f64);
        len += 1;
    }
    let start = len;
    // The neighbour's two boundaries beyond the match's facing one, nearest first, each kept
    // if off the image frame.
    let mut taken = 0;
    let mut take = |p: &FusedPoint, trend: &mut [(f64, f64); 4], len: &mut usize| {
        let point = (p.column_left, p.column_left - p.column_right);
        if inside(point) {
            trend[*len] = (point.0 as f64, point.1 as f64);
            *len += 1;
        }
        taken += 1;
        taken == 2
    };
    if f.east {
        for p in neighbour.iter().filter(|p| p.column_left > f.column) {
            if take(p, &mut trend, &mut len) {
                break;
            }
        }
    } else {
        for p in neighbour.iter().rev().filter(|p| p.column_left < f.column) {
            if take(p, &mut trend, &mut len) {
                break;
            }
        }
    }
    if len == start {
        return 0.0;
    }
    let trend = &mut trend[..len];
    // West to east.
    if !f.east {
        trend.reverse();
    }
    let span = trend[len - 1].0 - trend[0].0 + 1.0;
    let mut deviation = 0.0;
    for w in trend.windows(3) {
        let ((x0, d0), (x1, d1), (x2, d2)) = (w[0], w[1], w[2]);
        let expected = if x2 > x0 {
            d0 + (d2 - d0) * (x1 - x0) / (x2 - x0)
        } else {
            (d0 + d2) / 2.0
        };
        deviation += (d1 - expected).abs();
    }
    (deviation / span).min(1.0)
}

#[cfg(test)]
mod tests {
    use super::{compare_kept, compare_stretched, group, Span, COMPARISONS_KEPT_FROM};
    use crate::control::SplitMix64;

    fn span(west: i64, east: i64) -> Span {
        Span {
            west,
            east,
            covered: east - west + 1,
            light: 0.0,
            moments: [0.0; 3],
        }
    }

    /// A kept comparison answers as the comparison does, and the rows of other views (under
    /// their own numbers) are never answered by what was kept of the first.
    #[test]
    fn a_kept_comparison_is_the_comparison_of_its_own_views() {
        const W: usize = 160;
        let mut rng = SplitMix64(7);
        let row = |rng: &mut SplitMix64| -> Vec<u128> {
            (0..W)
                .map(|_| (rng.next_u64() as u128) << 64 | rng.next_u64() as u128)
                .collect()
        };
        let views = [
            (row(&mut rng), row(&mut rng), [1u64, 2u64]),
            (row(&mut rng), row(&mut rng), [3u64, 4u64]),
        ];
        let mut kept = 0;
        for _ in 0..400 {
            let lw = (rng.next_u64() % 60) as i64;
            let le = lw + (rng.next_u64() % 90) as i64;
            let rw = (lw - (rng.next_u64() % 20) as i64 + 5).max(0);
            let re = (le - (rng.next_u64() % 20) as i64 + 5).clamp(rw, W as i64 - 1);
            let g = group(span(lw, le), span(rw, re), 16);
            if !g.possible {
                continue;
            }
            kept += (le - lw + 1 >= COMPARISONS_KEPT_FROM) as u32;
            // Each group twice on each view, the views alternating.
            for _ in 0..2 {
                for (left, right, ids) in &views {
                    let rows = (&left[..], &right[..]);
                    assert_eq!(
                        compare_kept(&g, (left, right, *ids, 3)),
                        compare_stretched(&g, rows),
                        "group {lw}..{le} / {rw}..{re}"
                    );
                }
            }
        }
        assert!(kept > 100, "wide groups are kept: {kept}");
    }
}
