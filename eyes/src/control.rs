//! Thesis III E: the fusion process control structure — find new match, unsettle the context
//! of a change, grow active matches — until it halts.
//!
//! Readings and simplifications, stated so they can be held against the text:
//! - Opposing regions are found directly by line number (the "distributed" lookup the thesis
//!   recommends): the label map of the other image is read on each line of R_u, over the
//!   columns fusible with R_u's extent.
//! - An unfused region is reconsidered in full whenever it, the region it waits for, or any of
//!   its opposing regions was touched since its `last_time`; otherwise it is skipped.
//! - An expansion replaces a match by a new one (a fresh identifier), so that every change is a
//!   make or a break of the super-network and the history stays deterministic.
//! - The common condition for breaking a match is checked with the after-change total doubts of
//!   every match touching the changed ones; a neighbour's local doubt never changes, so among
//!   the improved matches only the new (or expanded) one counts.
//! - Ambiguity: best total doubts within `TIE` of each other are equal.
//! - Deviation: when the match finder adds an unfused region to an existing match (its third
//!   kind of possible match), the expansion's local doubt may not rise, although the thesis
//!   allows it. With skeptical contextual doubt, absorbing a neighbour trades a little
//!   intensity doubt for a lot of cohesion, and the features beside a sheet were absorbed into
//!   it (the numbered-features test). Expanding by a non-neighbour (fragmentation) stays allowed.
//! - Refinement: a match out of west-to-east order with an existing match on some line (west
//!   of it in one image, east of it in the other) must break that match to be made (III C:
//!   fusing disordered features defines illusionary surfaces) — unless it crosses alive matches
//!   on at most [`FusionParams::tolerated_disorder`] of its fused boundary points: such a
//!   change is made beside them, and 3-BUILD dissolves the disorderly boundaries line by line,
//!   as IV recommends ("Order is not imposed during the fusion process", III E; 1 for the
//!   thesis's process).
//! - Deviation (issue 13, [`FusionParams::hysteresis`]; none in the thesis's process): once the
//!   parts of a match have been freed by breaks more than [`FREE_RELEASES`] times, a change
//!   must beat it by a margin growing with every further free, so that a fusion which keeps
//!   changing its mind settles instead of cycling (the breaks are then bounded).
//! - Deviation (issue 13, [`FusionParams::most_occluded`]; none in the thesis's process): a
//!   hypothesis of which more than 80 % must be occluded (its geometric doubt above 8) is
//!   impossible, so that a match seen almost only in one image, whose doubt is just under
//!   that of no match, is not made and does not grow into a sink of that image's regions.
//! - From known to unknown (issue 13, [`crate::prior`]): given a prior (a coarser level's
//!   fusion), a region's opposing regions lie within its known disparities widened by a
//!   window, and growth does not add a region to a match whose fused disparities all lie
//!   outside that region's window; regions without a prior are searched over the full range.
//! - Economy, never changing a result: every evaluation goes through the memo
//!   ([`crate::memo`]), and growth retries, for a match, only the expansions whose local doubt
//!   was below the match's at its first attempt (local doubt is context-free). An expansion of
//!   a match by one region is evaluated from the match's lines ([`LineCache`]), computing only
//!   the lines the region lies on, their searches for occluders, and the region's terms of the
//!   composites. The finder keeps each region's possible 1-to-1 evaluations beside its
//!   opposing regions, as they never change (up to [`ONE_TO_ONE_BYTES`]). A change is bounded,
//!   before its disorder and context are checked, by the total doubts of the matches it
//!   breaks (breaking never lowers a contextual doubt, so its doubt now is a lower bound of
//!   its doubt after). The finder keeps, per
//!   unfused region and opposing region, what is hopeless in any context (the 1-to-1 match
//!   impossible, the expansion of a given match impossible or above that match's local
//!   doubt) and does not ask again. A kept 1-to-1's contextual doubt is summed again only when
//!   a region it reads changed its binding since it was last summed
//!   ([`crate::state::SuperNetwork::unchanged_since`]); a contextual doubt stops summing once
//!   past its bound, and a kept 1-to-1 so cut short keeps the terms summed, which answer
//!   every ask they pass while what it reads stands; the disorder check reads only the
//!   entries of a line a point can cross (`LineMatches`); the common condition sums an
//!   affected match's doubt after a change only when the new match is not already better
//!   than it, and the new match's only until it reaches the least breakable doubt.
//! - Economy, an approximation (issue 13, `FusionParams::carried_growth`, off by default and
//!   for the thesis's process): a grown match inherits which expansions could not lower its
//!   predecessor's local doubt, and growth tries those again only where the added region
//!   changed their lines.

use crate::evaluate::{
    contextual_doubt, evaluate_alone_deferring, evaluate_alone_expanding, extent, Alone,
    AloneEvaluation, Bounds, Context, Evaluated, EvaluatorParams, Expansion, Hypothesis, KeptSums,
    LineCache, MatchId,
};
use crate::memo::Memo;
use crate::pool::Pool;
use crate::state::{other_side, side_index, SuperNetwork};
use crate::steregion::{Needs, Steregion};
use crate::unfused::{Positions, RegionRef, UnfusedList};
use crate::view::View;
use protocol::Side;
use std::collections::BTreeSet;
use std::sync::{Arc, Mutex};

/// Whether the intermatch disparity smoothness test is on unless asked otherwise (chosen by
/// measurement: ARCHITECTURE.md, "EYES").
pub const DEFAULT_SMOOTHNESS: bool = true;

/// How intensities are compared unless asked otherwise (chosen by measurement: ARCHITECTURE.md,
/// "EYES").
pub const DEFAULT_INTENSITY: crate::evaluate::IntensityComparison =
    crate::evaluate::IntensityComparison::LineByLine;

/// Whether the photometric evidence is in local doubt unless asked otherwise (issue 13,
/// chosen by measurement: ARCHITECTURE.md, "Seeing right").
pub const DEFAULT_PHOTOMETRIC: bool = true;

/// Whether growth carries what it learned of a match's expansions to the match it grows into
/// unless asked otherwise (see [`FusionParams::carried_growth`]). Off: it makes the fusion
/// about a fifth faster at block 4 but the disparity map a little worse (Cones bad-1 19.0 →
/// 20.3 %, Teddy 16.2 → 16.5 %; ARCHITECTURE.md, "Session 13"), and seeing right comes first.
pub const DEFAULT_CARRIED_GROWTH: bool = false;

/// Whether growth estimates the expansions its last step did not touch unless asked otherwise
/// (see [`FusionParams::lazy_growth`]).
pub const DEFAULT_LAZY_GROWTH: bool = false;

/// Lazy growth evaluates at most this many estimated expansions at once, the best first: the
/// estimates are close, so the first few usually settle the step; fixed, so that the fusion is
/// the same with any number of threads.
const LAZY_BATCH: usize = 4;

/// Two total doubts closer than this are equal (the match is ambiguous).
pub const TIE: f64 = 1e-9;

/// How many times growth may absorb a region unfused without the common condition. Absorbing
/// an unfused region (III E, change 2a) lowers the grown match's doubt and breaks nothing, but
/// its new boundary can raise a neighbour's contextual doubt above where that neighbour was
/// made. Unchecked, that lets a fusion cycle: a neighbour steals a part of the grown match
/// (breaking it), the freed regions fuse and grow back, the neighbour's doubt rises, it is
/// broken, and the steal is possible again (a 400×340 window of Cones at block 4 made 200 000
/// changes so). From a region's third absorption on, growth into it must pass the common
/// condition like every other change, so the unchecked changes are bounded by twice the
/// regions. Checking every absorption also halts, but measured worse (synthetic suite
/// within 1 px 85.2 → 84.6 %; Cones' points in wrong matches 15.4 → 17.0 %); with two free
/// absorptions Teddy's fusion and the suite are unchanged.
pub const FREE_ABSORPTIONS: u32 = 2;

/// How much better than a match a change must be to break it, per time beyond
/// [`FREE_RELEASES`] a part of that match was already freed by a break, unless asked otherwise
/// (see [`FusionParams::hysteresis`]; chosen by measurement: ARCHITECTURE.md, "Session 26").
pub const DEFAULT_HYSTERESIS: f64 = 1.0;

/// The largest share of a match that may be exclusively virtual unless asked otherwise
/// ([`FusionParams::most_occluded`]). III D lets a match be partly occluded, and its geometric
/// doubt grows with the share that must be; but a match is made whenever its total doubt beats
/// the regions' being unmatched, so a hypothesis seen almost only in one image (local doubt
/// 9.9 of 10) was made, and grew by the regions of that image it reached, none of which lowers
/// or raises that doubt much: at full size such sinks held a third of Teddy's ground-truth
/// pixels in wrong matches (a roof of 24 left regions against 3 right ones, fused on 2 of its
/// 139 lines), and cost most of the fusion's time. With at most 0.8 (of the limits 0.5–0.95
/// measured, ARCHITECTURE.md, "Session 32"), full-size Teddy's ground truth in wrong matches
/// falls 33 → 11 %, the per-pixel step's bad-1 7.2 → 6.4 % (Cones 3.6 → 3.2 %), full-size
/// Cones fuses in 35 s instead of 205 s, and the synthetic suite keeps its mean (85.5 → 85.4
/// %). What it costs: the regions those matches held are left unmatched, so the share of the
/// truth in matched regions falls (Cones 93 → 71 %).
pub const DEFAULT_MOST_OCCLUDED: f64 = 0.8;

/// The share of a change's fused boundary points that may cross alive matches without the
/// change having to break them, unless asked otherwise ([`FusionParams::tolerated_disorder`]).
/// III E imposes no order during fusion; this project's fusion does (III C's illusionary
/// surfaces), and at full size that left a correct 1-to-1 of Teddy's roof unmade for good: its
/// tall boundary crossed, on six of its lines, a small correct match of the head in front, which
/// it could not beat. With half tolerated (of 0, 0.1, 0.25, 0.5 and 1 measured, ARCHITECTURE.md,
/// "Session 33"), full-size Teddy's truth in matched regions rises 76 → 95 %, Cones' 71 → 92 %,
/// 3-BUILD's own maps improve (bad-1 Teddy 36.0 → 27.1 %, Cones 26.8 → 23.9 %) and so does
/// Teddy's per-pixel step (6.4 → 5.7 %), while the fused points stay nearly as right (Cones
/// 88.6 → 87.6 %, Teddy 84.1 → 83.4 % within 1 px); with no order imposed (1) those fall to 83.5
/// / 78.5 %. A change whose boundary crosses on most of its lines, the numbered features behind
/// a sheet, must still break what it crosses. The cost: full-size Cones fuses about 45 % slower
/// (its larger matches grow at greater expense).
pub const DEFAULT_TOLERATED_DISORDER: f64 = 0.5;

/// How many times a region may be freed by breaks before the hysteresis of breaking holds its
/// match. A fusion that changes its mind about a region once or twice is III E at work; one
/// that frees it a ninth time is in a cycle (a 450×64 strip of full-size Teddy made the
/// same match, grown to 11 parts and broken again, 47 times). Measured: with 8, the default
/// block-4 fusions are all but the thesis's (Cones bad-1 4.0 %, Teddy 6.4 %, as without); with
/// 0 to 2 Teddy's rose to 6.7–6.8 %.
pub const FREE_RELEASES: u32 = 8;

#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FusionParams {
    pub max_disparity: u32,
    pub intensity: crate::evaluate::IntensityComparison,
    /// The intermatch disparity smoothness test (see [`EvaluatorParams::smoothness`]).
    pub smoothness: bool,
    /// Photometric evidence in local doubt (see [`EvaluatorParams::photometric`]).
    pub photometric: bool,
    /// Growth carries, from a match to the match it grows into, which of its expansions could
    /// not lower its local doubt, and does not try them again unless the added region lies on
    /// one of their lines or lengthens the match (issue 13; beyond the thesis: see
    /// `Fuser::growable_after`).
    pub carried_growth: bool,
    /// Growth, after a step, estimates the total doubt of each expansion the added region did
    /// not touch by what the step found it would change, and evaluates only the touched ones
    /// and those estimated better than the best evaluated (issue 13; beyond the thesis: see
    /// `Heritage`).
    pub lazy_growth: bool,
    /// Hysteresis of breaking (issue 13; beyond the thesis, 0 for its process): a change breaks
    /// a match only if its total doubt is below the match's by this much for every time beyond
    /// [`FREE_RELEASES`] that a part of the match was freed by an earlier break (the most over
    /// its parts). With contextual doubt, III E's common condition lets a fusion change its
    /// mind back and forth: at full size a 450×128 strip of Teddy made 81 000 matches for
    /// 4 462 regions, the same ones again and again (a match broken by a two-region match,
    /// grown back, broken again), and full-size Cones did not halt within an hour. Total doubt
    /// lies in [0, 20], so with a hysteresis h > 0 no region is freed more than
    /// `FREE_RELEASES` + 20 / h + 1 times, and the breaks are bounded by that times the regions.
    pub hysteresis: f64,
    /// The largest share of a match that may be exclusively virtual (issue 13; beyond the
    /// thesis, 1 for its process): see [`EvaluatorParams::most_occluded`] and
    /// [`DEFAULT_MOST_OCCLUDED`].
    pub most_occluded: f64,
    /// The share of a change's fused boundary points that may cross alive matches without the
    /// change having to break them (issue 13; beyond this project's reading of III C, 1 for
    /// the thesis's process, where order is not imposed during fusion): see
    /// [`DEFAULT_TOLERATED_DISORDER`] and `Fuser::disordered_with`.
    pub tolerated_disorder: f64,
    /// Beyond the thesis (issue 15): after a change, the match finder goes on down the unfused
    /// list from the region that made it, back to the front only once it reaches the end,
    /// instead of starting again at the front (III E: "the regions at the beginning of the
    /// unfused list may be repeatedly considered"). A region touched again and again is then
    /// attempted once per scan, not once per change: on a stereo movie with the hot start 24 to
    /// 57 % more frames a second for at most 0.1 point of bad-1; on a single
    /// pair, whose tall regions must decide first, it costs accuracy (ARCHITECTURE.md,
    /// "Session 34"), so `eyes` sets it for a stream of frames only.
    pub resume_scan: bool,
    /// Seed of the random choice made when every unfused region is postponed.
    pub seed: u64,
    /// Stop after this many changes (makes and breaks) and return the fusion so far: the
    /// thesis watched the plotter draw matches one by one; this is how a run is watched.
    pub stop_after: Option<u64>,
}

impl FusionParams {
    /// The defaults the `eyes` process fuses with (seed 1, every `DEFAULT_*`), over
    /// `0..=max_disparity`.
    pub fn defaults(max_disparity: u32) -> Self {
        FusionParams {
            max_disparity,
            intensity: DEFAULT_INTENSITY,
            smoothness: DEFAULT_SMOOTHNESS,
            photometric: DEFAULT_PHOTOMETRIC,
            carried_growth: DEFAULT_CARRIED_GROWTH,
            lazy_growth: DEFAULT_LAZY_GROWTH,
            hysteresis: DEFAULT_HYSTERESIS,
            most_occluded: DEFAULT_MOST_OCCLUDED,
            tolerated_disorder: DEFAULT_TOLERATED_DISORDER,
            resume_scan: false,
            seed: 1,
            stop_after: None,
        }
    }
}

/// Counts of what the process did.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct FusionStats {
    pub evaluations: u64,
    /// Of which answered from memory: the memo (only their contextual doubt computed again) or
    /// the finder's record of hypotheses hopeless in any context.
    pub remembered: u64,
    /// Of which by the match grower.
    pub growth_evaluations: u64,
    pub made: u64,
    pub broken: u64,
    pub grown: u64,
    pub random_choices: u64,
    pub passes: u64,
}

#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum FusionError {
    #[error("fusion made {changes} changes without halting (limit {limit}): the breakable condition was violated")]
    NoProgress { changes: u64, limit: u64 },
}

/// The result of fusing one stereo pair.
pub struct Fusion {
    pub steregions: Vec<Steregion>,
    pub unfused_left: Vec<u32>,
    pub unfused_right: Vec<u32>,
    pub stats: FusionStats,
}

/// SplitMix64: the seeded generator behind the random choice (deterministic for a seed).
pub struct SplitMix64(pub u64);

impl SplitMix64 {
    pub fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }
}

/// A candidate change found for an unfused region.
#[derive(Debug, Clone)]
struct Candidate {
    left: Vec<u32>,
    right: Vec<u32>,
    evaluation: Evaluated,
    /// The matches this change breaks (the match stolen from or expanded).
    breaks: Vec<MatchId>,
    /// For a 1-to-1 match with another unfused region: that region.
    partner: Option<RegionRef>,
}

/// The context as it would be after breaking `removed` and making a match of `parts`.
struct Hypothetical<'a> {
    base: &'a SuperNetwork,
    removed: &'a [MatchId],
    left: &'a [u32],
    right: &'a [u32],
    local: f64,
    minimum_disparity: u32,
    /// The new match's fused points.
    points: &'a [crate::evaluate::FusedPoint],
}

/// A match's west-most fused point on one line.
#[derive(Debug, Clone, Copy)]
struct LineEntry {
    m: MatchId,
    column_left: u32,
    column_right: u32,
}

/// The alive matches with fused points on one line, ordered by their entries' left columns
/// (then identifiers), and the least and most disparity of every entry it ever held (never
/// narrowed, so that they bound the entries held): a point can cross only the entries whose
/// left column lies within that range of its own right column, so the disorder check reads
/// those alone (at full size a line holds a hundred matches, and most lie far off).
#[derive(Debug, Clone, Default)]
struct LineMatches {
    entries: Vec<LineEntry>,
    disparities: Option<(i64, i64)>,
}

impl LineMatches {
    fn add(&mut self, e: LineEntry) {
        let at = self
            .entries
            .partition_point(|x| (x.column_left, x.m) < (e.column_left, e.m));
        self.entries.insert(at, e);
        let d = i64::from(e.column_left) - i64::from(e.column_right);
        self.disparities = Some(
            self.disparities
                .map_or((d, d), |(lo, hi)| (lo.min(d), hi.max(d))),
        );
    }

    fn remove(&mut self, m: MatchId) {
        self.entries.retain(|e| e.m != m);
    }

    /// The entries a point at these columns may cross: one west of it in one image and east
    /// of it in the other lies, by its disparity, between the point's left column and its
    /// right column plus the line's least or most disparity.
    fn near(&self, column_left: u32, column_right: u32) -> &[LineEntry] {
        let Some((lo, hi)) = self.disparities else {
            return &[];
        };
        let (l, r) = (i64::from(column_left), i64::from(column_right));
        let (from, to) = (l.min(r + lo), l.max(r + hi));
        let start = self
            .entries
            .partition_point(|e| i64::from(e.column_left) < from);
        let end = self
            .entries
            .partition_point(|e| i64::from(e.column_left) <= to);
        &self.entries[start..end.max(start)]
    }
}

/// What the common condition for breaking needs of a match's evaluation.
#[derive(Clone, Copy)]
struct Doubts<'e> {
    local: f64,
    minimum_disparity: u32,
    pairs: &'e [crate::evaluate::NeighborPair],
    excuses: &'e [crate::evaluate::OcclusionExcuse],
    shares: &'e [(u32, f64)],
    facings: &'e [crate::evaluate::Facing],
    points: &'e [crate::evaluate::FusedPoint],
}

impl<'e> Doubts<'e> {
    fn of(e: &'e Evaluated) -> Self {
        Doubts {
            local: e.local_doubt(),
            minimum_disparity: e.minimum_disparity(),
            pairs: e.neighbor_pairs(),
            excuses: e.occlusion_excuses(),
            shares: e.occlusion_shares(),
            facings: e.facings(),
            points: e.points(),
        }
    }
}

/// From how many terms a new match's total after a change is summed on two threads
/// ([`Fuser::total_after_within`]): below, a batch's hand-over costs more than half the sum.
const SPLIT_TERMS: usize = 1024;

const NEW: MatchId = MatchId(u32::MAX);

/// Whether every element of ascending `a` is in ascending `b`.
fn ascending_subset(a: &[u32], b: &[u32]) -> bool {
    let mut rest = b.iter();
    a.iter().all(|x| rest.any(|y| y == x))
}

/// A hypothesis that no context can make possible under its local bound.
#[derive(Debug)]
struct Hopeless;

impl Context for Hypothetical<'_> {
    fn match_of(&self, side: Side, region: u32) -> Option<MatchId> {
        let parts = if side == Side::Left {
            self.left
        } else {
            self.right
        };
        // A change breaks every match that holds a part of the new match, so a region of a
        // match that stays is none of its parts: asked first, the base spares most lookups the
        // search of the new match's parts (hundreds, at full size). Parts are ascending, as a
        // steregion's are.
        match self.base.match_of(side, region) {
            Some(m) if !self.removed.contains(&m) => {
                debug_assert!(parts.binary_search(&region).is_err());
                Some(m)
            }
            _ => parts.binary_search(&region).is_ok().then_some(NEW),
        }
    }
    fn local_doubt(&self, m: MatchId) -> f64 {
        if m == NEW {
            self.local
        } else {
            self.base.local_doubt(m)
        }
    }
    fn minimum_disparity(&self, m: MatchId) -> u32 {
        if m == NEW {
            self.minimum_disparity
        } else {
            self.base.minimum_disparity(m)
        }
    }
    fn points_on(&self, m: MatchId, line: u32) -> &[crate::evaluate::FusedPoint] {
        if m == NEW {
            crate::evaluate::points_on_line(self.points, line)
        } else {
            self.base.points_on(m, line)
        }
    }
}

pub struct Fuser<'a> {
    left: &'a View<'a>,
    right: &'a View<'a>,
    params: FusionParams,
    net: SuperNetwork,
    unfused: UnfusedList,
    /// ACTIVE STEREGIONS, ordered by total doubt (bits of a non-negative f64 order like it).
    active: BTreeSet<(u64, MatchId)>,
    /// Per match: its key in `active`, if there.
    active_key: Vec<Option<u64>>,
    /// Per image and region: the opposing regions that pass the fusability test, best first
    /// (geometry only, so computed once), with what is known to be hopeless with each.
    opposing: [Vec<Vec<Opposing>>; 2],
    /// Positions in the unfused list of the regions touched since their last attempt (or never
    /// attempted): the ones the match finder must reconsider, front first.
    dirty: Positions,
    /// Per image and region: the positions in the unfused list that touching it makes dirty
    /// (its own and its opposing regions'; the relation is symmetric).
    touches: [Vec<Box<[u32]>>; 2],
    /// The regions touched since the match finder last looked at `dirty`, each once, and per
    /// image and region whether it is among them: their `touches` are made dirty only when the
    /// finder looks (between two looks, growth touches the same regions step after step).
    touched: [Vec<u32>; 2],
    is_touched: [Vec<bool>; 2],
    /// Where the match finder's next scan of the unfused list goes on from when
    /// [`FusionParams::resume_scan`] is set: past the region whose attempt made the last change.
    cursor: usize,
    /// Per line: the alive matches with fused points on it, each with its west-most point
    /// there (for the disorder check).
    line_matches: Vec<LineMatches>,
    rng: SplitMix64,
    stats: FusionStats,
    memo: Memo,
    /// Per match, once growth was tried (or carried from the match it grew from): the
    /// expansions by one neighbour a later attempt can make.
    growable: Vec<Option<Vec<(Side, u32)>>>,
    /// Per match grown and not yet tried again (lazy growth): what the step that made it knew
    /// of its other expansions.
    heritage: Vec<Option<Heritage>>,
    /// Per alive match, once one of its expansions was evaluated afresh: its lines, from which
    /// its other expansions are evaluated.
    line_caches: Vec<std::sync::OnceLock<LineCache>>,
    /// Per alive match, once asked for: its contextual doubt's terms line by line, in the
    /// context of the clock's time given, from which its deferred expansions' doubts are found.
    kept_sums: Vec<KeptSlot>,
    /// Per image, region and opposing region (as in `opposing`): the context-free evaluation
    /// of their 1-to-1 match once it was found possible. It never changes (III D), and the
    /// match finder asks for it at every attempt of the region: kept here, it is not looked up
    /// in the memo again. At most [`ONE_TO_ONE_BYTES`] of them (estimated, in
    /// `one_to_one_bytes`); past that only their two doubts are kept, which answer most
    /// attempts (those whose bounds they exceed), and the others are asked of the memo.
    one_to_one: [Vec<Vec<Option<OneToOne>>>; 2],
    one_to_one_bytes: usize,
    /// Per image and region, the disparities a prior allows it (`None`: any).
    windows: [Vec<Option<(u32, u32)>>; 2],
    /// Per image and region: how many times growth has absorbed it unfused (the first
    /// [`FREE_ABSORPTIONS`] without the common condition).
    absorbed: [Vec<u32>; 2],
    /// Per image and region: how many times a break has freed it (the hysteresis of breaking,
    /// [`FusionParams::hysteresis`]).
    freed: [Vec<u32>; 2],
    /// Per match: the most times one of its parts had been freed when it was made.
    most_freed: Vec<u32>,
    /// The threads the match finder's and the grower's evaluations are made on.
    pool: Pool,
}

/// A match's [`KeptSums`] and the time of the clock they were made at.
type KeptSlot = Mutex<Option<(u64, Arc<KeptSums>)>>;

/// An opposing region of an unfused region R_u, and which of R_u's possible matches with it
/// are known to be hopeless whatever the context: the evaluator's verdicts on them are
/// context-free (III D: only the contextual doubt reads the fusion's state), so they are kept
/// here and these hypotheses are not looked up again.
#[derive(Debug, Clone, Copy)]
struct Opposing {
    region: u32,
    /// Fusable height over virtual height.
    ratio: f64,
    /// The 1-to-1 match of R_u with it has no fusible line (with it unfused or stolen alike:
    /// the hypothesis is the same).
    impossible: bool,
    /// The match it was in when R_u's expansion of that match was found impossible or above
    /// the match's local doubt (the ceiling of that change, fixed while the match lives).
    hopeless_expansion_of: Option<MatchId>,
}

/// The most the match finder's kept 1-to-1 evaluations may hold, in (estimated) bytes, as the
/// memo's [`crate::memo::MEMO_BYTES`] bounds the memo: a full-size image has hundreds of
/// thousands of opposing pairs, each asked again at every attempt of its region. Measured on
/// full-size Teddy (ARCHITECTURE.md, "Session 24"): with 32 MiB its fusion took 628 s, with
/// 256 MiB 676 s (the first pairs asked fill it, and the fusion's later work asks others), with
/// no bound 328 s; so the bound is 1 GiB. Full-size Teddy keeps 723 MiB by its end, its block-2
/// level 91 MiB, its block-4 level 16 MiB.
pub const ONE_TO_ONE_BYTES: usize = 1 << 30;

/// A possible 1-to-1 evaluation kept by the match finder, with the two doubts its bounds are
/// tested against; past [`ONE_TO_ONE_BYTES`], the doubts alone. At full size most of the
/// finder's asks of a 1-to-1 end at these bounds (Teddy: 87 % of those not kept whole), and
/// an evaluation made afresh costs tens of microseconds.
#[derive(Clone)]
struct OneToOne {
    least_local_bound: f64,
    local_doubt: f64,
    whole: Option<Whole>,
}

/// A 1-to-1 evaluation kept whole, with what its contextual doubt reads and its last value.
#[derive(Clone)]
struct Whole {
    alone: Arc<AloneEvaluation>,
    /// The regions its contextual doubt reads ([`crate::evaluate::Evaluation::regions_read`]).
    read: Box<[u32]>,
    /// Once found: what is known of its contextual doubt and the time of the clock it was
    /// found at. The match finder asks for it at every attempt of the region, and at full size
    /// it is the same nearly every time (Teddy's 450×128 strip: 94 % of the asks); while none
    /// of the regions it reads changed its binding since, it stands and is not summed again.
    contextual: Option<(u64, KnownContextual)>,
}

/// What an ask found of a kept 1-to-1's contextual doubt.
#[derive(Debug, Clone, Copy, PartialEq)]
enum KnownContextual {
    /// The doubt itself.
    Exact(f64),
    /// The terms summed before they passed the ask's bound (exact units): the doubt is at
    /// least that, so an ask whose bound that sum passes is answered without a sum.
    AtLeast(i64),
}

/// The match finder hands out up to this many regions' attempts per thread of the pool at
/// once, looking at them as they come ([`Pool::map_until`]): longer batches wait less often
/// for their last attempt, and make more attempts ahead of one that turns out to change the
/// fusion, all dropped. Measured on the top half of full-size Cones, two threads
/// (ARCHITECTURE.md, "Session 30"): 4 a thread as before the attempts were looked at as they
/// come, 16 a tenth to a fifth quicker, 64 slower.
const BATCH_PER_THREAD: usize = 16;

/// How many independent items to make at once on `threads` threads: one on one thread (so
/// that a caller stopping at the first that decides makes no more), else
/// [`BATCH_PER_THREAD`] each.
fn batch_size(threads: usize) -> usize {
    match threads {
        1 => 1,
        n => BATCH_PER_THREAD * n,
    }
}

/// A 1-to-1 evaluation found possible: its slot (image, region, index among its opposing
/// regions), the evaluation, and the regions it reads if it may be kept whole.
type FoundOneToOne = ((Side, u32, u32), Arc<AloneEvaluation>, Option<Vec<u32>>);

/// What evaluations made while the fusion is only read (on the pool's threads) found, for
/// [`Fuser::commit`]: counts, and the memo's entries to make (fresh answers, and answers of its
/// older generation to bring back), in the order found.
#[derive(Default)]
struct Local {
    evaluations: u64,
    remembered: u64,
    hits: u64,
    learned: Vec<(crate::memo::Key, Alone)>,
    /// 1-to-1 evaluations found possible: (image, region, index among its opposing regions).
    /// With the regions each reads, found where it may be kept whole (on the pool's threads).
    one_to_one: Vec<FoundOneToOne>,
    /// Contextual doubts of kept 1-to-1 evaluations found afresh: their slot (as above), the
    /// time of the clock and what was found of the doubt.
    contextual: Vec<((Side, u32, u32), u64, KnownContextual)>,
}

/// What a growth step learned of one of the match's expansions (lazy growth).
#[derive(Debug, Clone, Copy)]
enum Known {
    /// It could not lower the match's local doubt.
    Hopeless,
    /// Its total doubt was past the bound of the step.
    Above,
    /// Its total doubt less the match's.
    Gain(f64),
}

/// What the growth step that made a match knew of the match's other expansions (lazy growth,
/// [`FusionParams::lazy_growth`]): the lines of the region it added, whether that region
/// lengthened the match, and each expansion it evaluated or estimated, ordered by image and
/// region.
struct Heritage {
    lines: (u32, u32),
    lengthens: bool,
    known: Vec<((Side, u32), Known)>,
}

impl Heritage {
    /// What is known of the expansion by region `q` of `side` if the added region left it
    /// untouched: it lies on none of the added region's lines, nor on the lines beside them
    /// (the disparity smoothness of a line reads its neighbours), and the match was not
    /// lengthened (its doubts are normalised by its height). `None`: evaluate it.
    fn untouched(&self, view: &View, side: Side, q: u32) -> Option<Known> {
        if self.lengthens {
            return None;
        }
        let region = view.region(q);
        let (from, to) = (self.lines.0.saturating_sub(1), self.lines.1 + 1);
        if region.location.line <= to && region.bottom >= from {
            return None;
        }
        let i = self
            .known
            .binary_search_by_key(&(side_index(side), q), |&((s, r), _)| (side_index(s), r))
            .ok()?;
        Some(self.known[i].1)
    }
}

/// An expansion that would lower its match's total doubt: its place in the order tried, the
/// region added, its parts (left, right) and its evaluation.
type Standing = (usize, (Side, u32), Vec<u32>, Vec<u32>, Evaluated);

/// An expansion's evaluation ([`Fuser::eval`]).
type Expanded = Result<Option<Evaluated>, Hopeless>;

/// Adds `region` on `side` to the match `of`.
#[derive(Clone, Copy)]
struct Adding {
    of: MatchId,
    side: Side,
    region: u32,
}

impl<'a> Fuser<'a> {
    pub fn new(left: &'a View<'a>, right: &'a View<'a>, params: FusionParams) -> Self {
        Self::with_prior(left, right, params, None)
    }

    /// A fuser whose fast fusability test looks only where `prior` knows each region's
    /// disparities to lie (issue 13: from known to unknown; [`crate::prior`]).
    pub fn with_prior(
        left: &'a View<'a>,
        right: &'a View<'a>,
        params: FusionParams,
        prior: Option<&crate::prior::Prior>,
    ) -> Self {
        let unfused = UnfusedList::new(left, right);
        let dirty = Positions::all(unfused.entries.len());
        let mut fuser = Fuser {
            left,
            right,
            params,
            net: SuperNetwork::new(left.network.regions.len(), right.network.regions.len()),
            unfused,
            active: BTreeSet::new(),
            active_key: Vec::new(),
            opposing: [Vec::new(), Vec::new()],
            dirty,
            touches: [Vec::new(), Vec::new()],
            touched: [Vec::new(), Vec::new()],
            is_touched: [
                vec![false; left.network.regions.len()],
                vec![false; right.network.regions.len()],
            ],
            line_matches: vec![LineMatches::default(); left.height() as usize],
            rng: SplitMix64(params.seed),
            stats: FusionStats::default(),
            memo: Memo::default(),
            growable: Vec::new(),
            heritage: Vec::new(),
            line_caches: Vec::new(),
            kept_sums: Vec::new(),
            one_to_one: [Vec::new(), Vec::new()],
            one_to_one_bytes: 0,
            windows: [Vec::new(), Vec::new()],
            absorbed: [
                vec![0; left.network.regions.len()],
                vec![0; right.network.regions.len()],
            ],
            freed: [
                vec![0; left.network.regions.len()],
                vec![0; right.network.regions.len()],
            ],
            most_freed: Vec::new(),
            pool: Pool::new(crate::pool::threads()),
            cursor: 0,
        };
        for side in [Side::Left, Side::Right] {
            let view = fuser.view(side);
            let count = view.network.regions.len() as u32;
            fuser.windows[side_index(side)] = (0..count)
                .map(|region| {
                    prior.and_then(|p| p.window_of(view, side, region, params.max_disparity))
                })
                .collect();
            let lists: Vec<Vec<Opposing>> = (0..count)
                .map(|region| {
                    let window = fuser.windows[side_index(side)][region as usize];
                    fuser
                        .find_opposing(RegionRef { side, region }, window)
                        .into_iter()
                        .map(|(region, ratio)| Opposing {
                            region,
                            ratio,
                            impossible: false,
                            hopeless_expansion_of: None,
                        })
                        .collect()
                })
                .collect();
            fuser.one_to_one[side_index(side)] =
                lists.iter().map(|l| vec![None; l.len()]).collect();
            fuser.opposing[side_index(side)] = lists;
        }
        for side in [Side::Left, Side::Right] {
            let other = other_side(side);
            let lists = &fuser.opposing[side_index(side)];
            let touches = (0..lists.len() as u32)
                .map(|region| {
                    std::iter::once(fuser.unfused.position(RegionRef { side, region }))
                        .chain(lists[region as usize].iter().map(|o| {
                            fuser.unfused.position(RegionRef {
                                side: other,
                                region: o.region,
                            })
                        }))
                        .map(|k| k as u32)
                        .collect()
                })
                .collect();
            fuser.touches[side_index(side)] = touches;
        }
        fuser
    }

    /// Marks `region` touched: it and every region that counts it among its opposing regions
    /// must be reconsidered by the match finder (made dirty when it looks, [`Fuser::dirty`]).
    fn touch(&mut self, side: Side, region: u32) {
        let s = side_index(side);
        if !std::mem::replace(&mut self.is_touched[s][region as usize], true) {
            self.touched[s].push(region);
        }
    }

    /// The positions the match finder must reconsider, with those of every region touched
    /// since it last looked.
    fn dirty(&mut self) -> &mut Positions {
        for s in 0..2 {
            for region in self.touched[s].drain(..) {
                self.is_touched[s][region as usize] = false;
                for &k in &self.touches[s][region as usize] {
                    self.dirty.insert(k as usize);
                }
            }
        }
        &mut self.dirty
    }

    /// Whether the per-line index holds exactly the alive matches, each once on every line of
    /// its fused points, at its west-most point there.
    fn line_index_is_current(&self) -> bool {
        let mut expected: Vec<Vec<(MatchId, u32, u32)>> = vec![Vec::new(); self.line_matches.len()];
        for (k, s) in self.net.steregions.iter().enumerate() {
            let mut previous = None;
            for p in s.points.iter().filter(|_| s.alive) {
                if previous != Some(p.line) {
                    expected[p.line as usize].push((
                        MatchId(k as u32),
                        p.column_left,
                        p.column_right,
                    ));
                    previous = Some(p.line);
                }
            }
        }
        self.line_matches
            .iter()
            .zip(expected)
            .all(|(line, mut expected)| {
                let ordered = line
                    .entries
                    .windows(2)
                    .all(|w| (w[0].column_left, w[0].m) < (w[1].column_left, w[1].m));
                let bounded = line.entries.iter().all(|e| {
                    let d = i64::from(e.column_left) - i64::from(e.column_right);
                    line.disparities.is_some_and(|(lo, hi)| lo <= d && d <= hi)
                });
                let mut held: Vec<_> = line
                    .entries
                    .iter()
                    .map(|e| (e.m, e.column_left, e.column_right))
                    .collect();
                held.sort_unstable();
                expected.sort_unstable();
                ordered && bounded && held == expected
            })
    }

    /// Records `m` (just made) in the per-line index, or removes it (broken).
    fn index_lines(&mut self, m: MatchId, add: bool) {
        let points = &self.net.get(m).points;
        let mut previous = None;
        for p in points {
            if previous == Some(p.line) {
                continue;
            }
            previous = Some(p.line);
            let list = &mut self.line_matches[p.line as usize];
            if add {
                list.add(LineEntry {
                    m,
                    column_left: p.column_left,
                    column_right: p.column_right,
                });
            } else {
                list.remove(m);
            }
        }
    }

    fn view(&self, side: Side) -> &'a View<'a> {
        if side == Side::Left {
            self.left
        } else {
            self.right
        }
    }

    fn evaluator(&self) -> EvaluatorParams {
        EvaluatorParams {
            max_disparity: self.params.max_disparity,
            intensity: self.params.intensity,
            smoothness: self.params.smoothness,
            photometric: self.params.photometric,
            most_occluded: self.params.most_occluded,
        }
    }

    /// Evaluates a hypothesis in the current context; `Err` when it is hopeless under
    /// `bounds.local` in any context (impossible, or its local doubt above the bound). Reads
    /// the fusion only: what it finds for the memo and the counts goes into `local`, for
    /// [`Fuser::commit`].
    fn eval(
        &self,
        local: &mut Local,
        left: &[u32],
        right: &[u32],
        bounds: Bounds,
        adding: Option<Adding>,
        one_to_one: Option<(Side, u32, u32)>,
    ) -> Result<Option<Evaluated>, Hopeless> {
        local.evaluations += 1;
        let known = one_to_one.and_then(|slot @ (side, r, i)| {
            self.one_to_one[side_index(side)][r as usize][i as usize]
                .as_ref()
                .map(|known| (slot, known))
        });
        if let Some((slot, known)) = known {
            // The bounds first, from the entry itself (the evaluation is elsewhere in memory):
            // as `in_context` tests them.
            if known.least_local_bound > bounds.local {
                local.hits += 1;
                return Err(Hopeless);
            }
            if known.local_doubt > bounds.total {
                local.hits += 1;
                return Ok(None);
            }
            if let Some(Whole {
                alone,
                read,
                contextual,
            }) = &known.whole
            {
                local.hits += 1;
                let stands = contextual.filter(|&(time, _)| self.net.unchanged_since(read, time));
                // What stands and passes the bound answers from the entry alone, as
                // `in_context` would: most asks end so, and the evaluation is elsewhere in
                // memory.
                let past = crate::evaluate::Past {
                    local: known.local_doubt,
                    total: bounds.total,
                };
                let passed = match stands {
                    Some((_, KnownContextual::Exact(doubt))) => {
                        known.local_doubt + doubt > bounds.total
                    }
                    Some((_, KnownContextual::AtLeast(sum))) => past.by(sum),
                    None => false,
                };
                if passed {
                    debug_assert!(alone.in_context(&self.net, bounds).is_none());
                    return Ok(None);
                }
                return Ok(alone.in_context_known(bounds, |past| {
                    if let Some((_, KnownContextual::Exact(doubt))) = stands {
                        debug_assert_eq!(doubt, alone.contextual_in(&self.net));
                        return Some(doubt);
                    }
                    // Summed afresh, only until it passes the bound.
                    let (found, known) = match alone.contextual_sum(&self.net, past) {
                        Ok(doubt) => (Some(doubt), KnownContextual::Exact(doubt)),
                        Err(sum) => (None, KnownContextual::AtLeast(sum)),
                    };
                    // A lower bound replaces one that still stands only if it is more (a
                    // tighter bound stops the sum earlier).
                    let keep = match (stands, known) {
                        (Some((_, KnownContextual::AtLeast(a))), KnownContextual::AtLeast(b)) => {
                            b > a
                        }
                        _ => true,
                    };
                    if keep {
                        local.contextual.push((slot, self.net.now, known));
                    }
                    found
                }));
            }
            // Only its doubts were kept: asked of the memo, or evaluated again.
        }
        let hypothesis = Hypothesis { left, right };
        // An expansion's key from its match's, in constant time.
        let key = match adding {
            Some(a) => self
                .net
                .key(a.of)
                .wrapping_add(crate::memo::part_word(a.side, a.region)),
            None => Memo::key_of(hypothesis),
        };
        debug_assert_eq!(key, Memo::key_of(hypothesis), "an expansion's key");
        // A deferred answer serves only the expansion it was made for: the match of the key's
        // parts but the added region, growing by that region.
        let serves = |alone: &Alone| match alone {
            Alone::Possible(a) => a
                .deferred_region()
                .is_none_or(|r| adding.is_some_and(|x| (x.side, x.region) == r)),
            Alone::Impossible | Alone::Exceeds(_) => true,
        };
        let alone = match self
            .memo
            .peek(key, bounds.local)
            .filter(|(known, _)| serves(known))
        {
            Some((known, older)) => {
                local.hits += 1;
                if older {
                    local.learned.push((key, known.clone()));
                }
                known
            }
            None => {
                let params = self.evaluator();
                let expansion = adding.map(|a| Expansion {
                    lines: self.lines_of(a.of),
                    side: a.side,
                    region: a.region,
                });
                let alone = match expansion {
                    Some(e) => evaluate_alone_deferring(
                        self.left,
                        self.right,
                        hypothesis,
                        params,
                        bounds.local,
                        e,
                    ),
                    None => evaluate_alone_expanding(
                        self.left,
                        self.right,
                        hypothesis,
                        params,
                        bounds.local,
                        None,
                    ),
                };
                local.learned.push((key, alone.clone()));
                alone
            }
        };
        if let (Some(slot), Alone::Possible(alone), None) = (one_to_one, &alone, known) {
            // The regions it reads, if it may be kept whole: the bytes kept only grow, so one
            // that fits when committed fits now.
            let fits =
                self.one_to_one_bytes + crate::memo::evaluation_bytes(alone) <= ONE_TO_ONE_BYTES;
            let read = fits.then(|| alone.evaluation().regions_read());
            local.one_to_one.push((slot, Arc::clone(alone), read));
        }
        match alone {
            Alone::Possible(alone) if alone.least_local_bound() <= bounds.local => {
                Ok(match (alone.deferred_region(), adding) {
                    (Some(_), Some(a)) => {
                        alone.in_context_kept(&self.net, bounds, || self.kept_sums(a.of))
                    }
                    _ => alone.in_context(&self.net, bounds),
                })
            }
            Alone::Possible(_) | Alone::Impossible | Alone::Exceeds(_) => Err(Hopeless),
        }
    }

    /// Takes in what evaluations found: counts, and the memo's new entries in the order found.
    fn commit(&mut self, local: Local) {
        self.stats.evaluations += local.evaluations;
        self.stats.remembered += local.remembered;
        self.memo.hits += local.hits;
        for (key, alone) in local.learned {
            self.memo.learn(key, alone);
        }
        for ((side, r, i), alone, read) in local.one_to_one {
            let slot = &mut self.one_to_one[side_index(side)][r as usize][i as usize];
            if slot.is_some() {
                continue;
            }
            let (least_local_bound, local_doubt) =
                (alone.least_local_bound(), alone.evaluation().local_doubt);
            // Kept whole while it fits, with the regions it reads; what they read is found only
            // for an evaluation that may fit.
            let evaluation_bytes = crate::memo::evaluation_bytes(&alone);
            let whole = (self.one_to_one_bytes + evaluation_bytes <= ONE_TO_ONE_BYTES)
                .then(|| read.unwrap_or_else(|| alone.evaluation().regions_read()))
                .and_then(|read| {
                    let bytes = evaluation_bytes + std::mem::size_of_val(&read[..]);
                    (self.one_to_one_bytes + bytes <= ONE_TO_ONE_BYTES).then(|| {
                        self.one_to_one_bytes += bytes;
                        Whole {
                            alone,
                            read: read.into(),
                            contextual: None,
                        }
                    })
                });
            *slot = Some(OneToOne {
                least_local_bound,
                local_doubt,
                whole,
            });
        }
        for ((side, r, i), time, known) in local.contextual {
            let kept = &mut self.one_to_one[side_index(side)][r as usize][i as usize];
            if let Some(whole) = kept.as_mut().and_then(|k| k.whole.as_mut()) {
                whole.contextual = Some((time, known));
            }
        }
    }

    /// The lines of alive match `m`, made on first use (by whichever thread asks first: they
    /// are the same whoever makes them). [`Fuser::lines_ready`] must have run since `m` was
    /// made.
    fn lines_of(&self, m: MatchId) -> &LineCache {
        self.line_caches[m.0 as usize].get_or_init(|| {
            let s = self.net.get(m);
            let hypothesis = Hypothesis {
                left: &s.left_parts,
                right: &s.right_parts,
            };
            LineCache::new(self.left, self.right, hypothesis, self.evaluator())
        })
    }

    /// Makes room for the lines of every match made so far.
    fn lines_ready(&mut self) {
        let n = self.net.steregions.len();
        if self.line_caches.len() < n {
            self.line_caches.resize_with(n, std::sync::OnceLock::new);
            self.kept_sums.resize_with(n, Default::default);
        }
    }

    /// Forgets the lines of a match that is no longer alive.
    fn forget_lines(&mut self, m: MatchId) {
        if let Some(cache) = self.line_caches.get_mut(m.0 as usize) {
            *cache = std::sync::OnceLock::new();
        }
        if let Some(sums) = self.kept_sums.get_mut(m.0 as usize) {
            *sums = Mutex::new(None);
        }
    }

    /// The contextual doubt's terms of alive match `m`'s lines in the current context, made
    /// once per time of the clock (every make and break moves it: they are all the context
    /// reads). [`Fuser::lines_ready`] must have run since `m` was made.
    fn kept_sums(&self, m: MatchId) -> Arc<KeptSums> {
        let mut slot = self.kept_sums[m.0 as usize]
            .lock()
            .unwrap_or_else(|poisoned| poisoned.into_inner());
        match &*slot {
            Some((time, sums)) if *time == self.net.now => Arc::clone(sums),
            _ => {
                let sums = Arc::new(KeptSums::new(self.lines_of(m), &self.net));
                *slot = Some((self.net.now, Arc::clone(&sums)));
                sums
            }
        }
    }

    /// A candidate's lists, when its evaluation deferred them (an expansion from its match's
    /// lines): made from those lines and its fresh lines' context. They are not put in the
    /// memo: a match of hundreds of lines has lists of tens of kilobytes, and at full size a
    /// few hundred of them turned the memo's generation (measured: ARCHITECTURE.md, session
    /// 21).
    fn complete(
        &self,
        evaluation: Evaluated,
        left: &[u32],
        right: &[u32],
        adding: Option<Adding>,
    ) -> Evaluated {
        if !evaluation.is_deferred() {
            return evaluation;
        }
        let a = adding.expect("a deferred evaluation is an expansion");
        let lines = self.lines_of(a.of);
        let hypothesis = Hypothesis { left, right };
        let full = evaluation.alone().with_lists_from(lines);
        debug_assert!(
            Alone::Possible(Arc::clone(&full))
                == evaluate_alone_expanding(
                    self.left,
                    self.right,
                    hypothesis,
                    self.evaluator(),
                    f64::INFINITY,
                    Some(Expansion {
                        lines,
                        side: a.side,
                        region: a.region,
                    }),
                ),
            "a deferred expansion's lists differ from its evaluation's"
        );
        let evaluation = evaluation.with_lists(full);
        debug_assert_eq!(
            contextual_doubt(
                evaluation.neighbor_pairs(),
                evaluation.occlusion_excuses(),
                evaluation.occlusion_shares(),
                evaluation.facings(),
                evaluation.minimum_disparity(),
                &self.net,
            ),
            evaluation.contextual_doubt,
            "a deferred expansion's contextual doubt differs from its lists'"
        );
        evaluation
    }

    /// Runs the process until it halts.
    pub fn run(mut self) -> Result<Fusion, FusionError> {
        let started = std::time::Instant::now();
        let regions = (self.left.network.regions.len() + self.right.network.regions.len()) as u64;
        let limit = 64 * regions + 1024;
        loop {
            self.stats.passes += 1;
            let changed = self.find_pass();
            if !changed && !self.random_choice() {
                break;
            }
            let changes = self.stats.made + self.stats.broken;
            if changes > limit {
                return Err(FusionError::NoProgress { changes, limit });
            }
            if self.params.stop_after.is_some_and(|n| changes >= n) {
                break;
            }
        }
        debug_assert!(
            self.line_index_is_current(),
            "the disorder check's line index is out of date"
        );
        let unfused = |side: usize| -> Vec<u32> {
            (0..self.net.bound[side].len() as u32)
                .filter(|&r| self.net.bound[side][r as usize].is_none())
                .collect()
        };
        let (unfused_left, unfused_right) = (unfused(0), unfused(1));
        self.stats.remembered += self.memo.hits;
        let s = self.stats;
        // With helpers: the time outside batches is the serial work left (issue 15).
        let usage = self.pool.usage();
        let wall = started.elapsed().as_secs_f64();
        tracing::debug!(
            threads = self.pool.threads(),
            wall_s = wall,
            serial_s = wall - usage.in_batches,
            batches = usage.batches,
            items = usage.items,
            waiting_s = usage.waiting,
            helping_s = usage.helping,
            "fusion's threads"
        );
        tracing::debug!(
            evaluations = s.evaluations,
            growth_evaluations = s.growth_evaluations,
            remembered = s.remembered,
            memo_resets = self.memo.resets,
            one_to_one_mib = self.one_to_one_bytes >> 20,
            made = s.made,
            broken = s.broken,
            grown = s.grown,
            random_choices = s.random_choices,
            "fusion halted"
        );
        Ok(Fusion {
            steregions: self
                .net
                .steregions
                .into_iter()
                .filter(|s| s.alive)
                .collect(),
            unfused_left,
            unfused_right,
            stats: self.stats,
        })
    }

    /// The regions of the opposing image that pass the fusability test with `r`, ordered by
    /// fusable height over virtual height (best first), with that ratio; within the disparity
    /// `window` where one is known.
    fn find_opposing(&self, r: RegionRef, window: Option<(u32, u32)>) -> Vec<(u32, f64)> {
        let own = self.view(r.side);
        let other = self.view(other_side(r.side));
        let region = own.region(r.region);
        let intervals = own.network.intervals_of(r.region as usize);
        let c0 = intervals.iter().map(|iv| iv.start).min().unwrap_or(0) as i64;
        let c1 = intervals.iter().map(|iv| iv.end).max().unwrap_or(0) as i64;
        let (lo, hi) = window.unwrap_or((0, self.params.max_disparity));
        let (lo, hi) = (lo as i64, hi as i64);
        // Left x matches right x − δ, δ ∈ [lo, hi] (the full range [0, D] unless known).
        let (from, to) = if r.side == Side::Left {
            (c0 - hi, c1 - lo)
        } else {
            (c0 + lo, c1 + hi)
        };
        let mut found = Vec::new();
        for y in region.location.line..=region.bottom {
            let mut last = u32::MAX;
            for x in from.max(0)..=to.min(other.width() as i64 - 1) {
                let q = other.region_at(y as i64, x).expect("inside");
                if q != last {
                    found.push(q);
                    last = q;
                }
            }
        }
        found.sort_unstable();
        found.dedup();
        let mut ranked: Vec<(u32, f64)> = found
            .into_iter()
            .map(|q| {
                let o = other.region(q);
                let fusable = region.bottom.min(o.bottom) as f64
                    - region.location.line.max(o.location.line) as f64
                    + 1.0;
                let virtual_height = region.bottom.max(o.bottom) as f64
                    - region.location.line.min(o.location.line) as f64
                    + 1.0;
                (q, fusable / virtual_height)
            })
            .collect();
        ranked.sort_by(|a, b| b.1.total_cmp(&a.1).then(a.0.cmp(&b.0)));
        ranked
    }

    /// The total doubt a change making `left`/`right` must be below to break `b`: `b`'s own,
    /// less the hysteresis for every time a part of `b` was freed before, unless `b` lies
    /// within the new match (the match an expansion grows: its parts are not freed).
    fn breakable_below(&self, b: MatchId, left: &[u32], right: &[u32]) -> f64 {
        let total = self.net.get(b).total_doubt;
        // Most matches have no free beyond the free ones: no subset test for them.
        let beyond = self.times_freed(b).saturating_sub(FREE_RELEASES);
        if self.params.hysteresis == 0.0 || beyond == 0 || self.lies_within(b, left, right) {
            return total;
        }
        total - self.params.hysteresis * f64::from(beyond)
    }

    /// Whether every part of `b` is in the new match of `left`/`right` (ascending): `b` is the
    /// match a growth step or an expansion grows.
    fn lies_within(&self, b: MatchId, left: &[u32], right: &[u32]) -> bool {
        let s = self.net.get(b);
        ascending_subset(&s.left_parts, left) && ascending_subset(&s.right_parts, right)
    }

    /// The least of [`Self::breakable_below`] over `breaks` (infinite for none).
    fn least_breakable(&self, breaks: &[MatchId], left: &[u32], right: &[u32]) -> f64 {
        breaks
            .iter()
            .map(|&b| self.breakable_below(b, left, right))
            .fold(f64::INFINITY, f64::min)
    }

    /// The most times a part of `m` was freed by a break, kept when `m` was made: it does not
    /// change while `m` lives (a part is freed only when its match is broken).
    fn times_freed(&self, m: MatchId) -> u32 {
        self.most_freed[m.0 as usize]
    }

    /// Keeps [`Self::times_freed`] of `m`, just made.
    fn keep_most_freed(&mut self, m: MatchId) {
        let s = self.net.get(m);
        let left = s.left_parts.iter().map(|&q| self.freed[0][q as usize]);
        let right = s.right_parts.iter().map(|&q| self.freed[1][q as usize]);
        let most = left.chain(right).max().unwrap_or(0);
        if self.most_freed.len() <= m.0 as usize {
            self.most_freed.resize(m.0 as usize + 1, 0);
        }
        self.most_freed[m.0 as usize] = most;
    }

    /// Appends the matches touching these parts (one neighbour-distance) to `found`, with
    /// repetitions.
    fn neighbour_matches(&self, left: &[u32], right: &[u32], found: &mut Vec<MatchId>) {
        for (side, parts) in [(Side::Left, left), (Side::Right, right)] {
            let net = self.view(side).network;
            let bound = &self.net.bound[side_index(side)];
            for &p in parts {
                found.extend(neighbours(net, p).filter_map(|q| bound[q as usize]));
            }
        }
    }

    /// The common condition for breaking a match (III E): for the dual change "break `breaks`,
    /// make a match of `left`/`right` with `evaluation`", the new match's after-change total
    /// doubt must be below the before-change doubt of every match broken and of every match
    /// that the change worsens.
    fn breakable(
        &self,
        left: &[u32],
        right: &[u32],
        evaluation: &Evaluated,
        breaks: &[MatchId],
    ) -> bool {
        // What lets the callers bound a change by the doubts of the matches it breaks:
        // breaking matches never lowers a contextual doubt (cohesion and excuses are lost,
        // never gained), so the doubt after the change is at least the doubt now.
        debug_assert!(
            self.total_after(left, right, Doubts::of(evaluation), breaks) >= evaluation.total_doubt,
            "a change's doubt fell by breaking matches"
        );
        self.breakable_as(
            left,
            right,
            Doubts::of(evaluation),
            breaks,
            None,
            Some(evaluation.total_doubt),
        )
    }

    /// [`Self::breakable`] where the new match already exists as `made` (a conflict found
    /// while unsettling it): it stands for the new match and is not among the affected.
    /// `now`: the new match's total doubt in the current context, when it was evaluated in it.
    fn breakable_as(
        &self,
        left: &[u32],
        right: &[u32],
        evaluation: Doubts,
        breaks: &[MatchId],
        made: Option<MatchId>,
        now: Option<f64>,
    ) -> bool {
        let removed: Vec<MatchId> = breaks.iter().copied().chain(made).collect();
        // The regions of a match broken within the new one (the match growth or an expansion
        // grows) are its parts, and so neither its neighbours nor its occluders: breaking it
        // leaves the new match's context as it is now.
        let within = now.filter(|_| removed.iter().all(|&b| self.lies_within(b, left, right)));
        // The change must beat every match it breaks by the margin: below the least of them.
        let limit = breaks
            .iter()
            .map(|&b| self.breakable_below(b, left, right) - TIE)
            .fold(f64::INFINITY, f64::min);
        let new_total = match within {
            Some(now) => {
                debug_assert_eq!(now, self.total_after(left, right, evaluation, &removed));
                now
            }
            // Summed only until it reaches the limit.
            None => match self.total_after_below(left, right, evaluation, &removed, limit) {
                Some(total) => total,
                None => return false,
            },
        };
        if new_total >= limit {
            return false;
        }
        let after = Hypothetical {
            base: &self.net,
            removed: &removed,
            left,
            right,
            local: evaluation.local,
            minimum_disparity: evaluation.minimum_disparity,
            points: evaluation.points,
        };
        let mut affected = Vec::new();
        self.neighbour_matches(left, right, &mut affected);
        for &b in breaks {
            // A broken match within the new one (the match a growth step grows) has no
            // neighbour the new match lacks.
            if self.lies_within(b, left, right) {
                continue;
            }
            let s = self.net.get(b);
            self.neighbour_matches(&s.left_parts, &s.right_parts, &mut affected);
        }
        affected.sort_unstable();
        affected.dedup();
        affected.retain(|m| !removed.contains(m));
        // Whether the change worsens affected match `m` past the new match's doubt (the cheap
        // test first: most affected matches are worse than the new one already).
        let worsened = |m: MatchId| {
            let before = self.net.get(m).total_doubt;
            new_total >= before - TIE && self.net.total_in_above(m, &after, before + TIE)
        };
        // Independent reads of the same state, on the pool's threads, looked at as they come
        // until the first worsened.
        !self
            .pool
            .map_until(affected.len(), |k| worsened(affected[k]), |&w| w)
            .contains(&true)
    }

    /// [`Self::total_after`] if it is below `limit`; `None` once its terms reach it.
    fn total_after_below(
        &self,
        left: &[u32],
        right: &[u32],
        evaluation: Doubts,
        removed: &[MatchId],
        limit: f64,
    ) -> Option<f64> {
        // Past a bound is above it; reaching `limit` is above the float just below it.
        let past = crate::evaluate::Past {
            local: evaluation.local,
            total: limit.next_down(),
        };
        let total = self.total_after_within(left, right, evaluation, removed, &past);
        debug_assert_eq!(
            total,
            Some(self.total_after(left, right, evaluation, removed)).filter(|&t| t < limit)
        );
        total
    }

    /// The total doubt of a new match of `left`/`right` with `evaluation` once `removed` are
    /// broken and it is made.
    fn total_after(
        &self,
        left: &[u32],
        right: &[u32],
        evaluation: Doubts,
        removed: &[MatchId],
    ) -> f64 {
        self.total_after_within(
            left,
            right,
            evaluation,
            removed,
            &crate::evaluate::Past::NEVER,
        )
        .expect("no bound is passed")
    }

    /// The total doubt after the change ([`Self::total_after`]), or `None` once it is `past`.
    fn total_after_within(
        &self,
        left: &[u32],
        right: &[u32],
        evaluation: Doubts,
        removed: &[MatchId],
        past: &crate::evaluate::Past,
    ) -> Option<f64> {
        let after = Hypothetical {
            base: &self.net,
            removed,
            left,
            right,
            local: evaluation.local,
            minimum_disparity: evaluation.minimum_disparity,
            points: evaluation.points,
        };
        let (pairs, facings, shares) = (evaluation.pairs, evaluation.facings, evaluation.shares);
        let smooth = !facings.is_empty();
        let terms = if smooth { facings.len() } else { pairs.len() } + shares.len();
        // A large match's lists are summed half on each thread (the new total was an eighth of
        // a full-size fusion's serial work): the halves' exact sums add up to the whole, and a
        // half past the bound alone puts the whole past it.
        let halves = if terms >= SPLIT_TERMS { 2 } else { 1 };
        let half = |k: usize| {
            let part = |n: usize| (k * n / halves)..((k + 1) * n / halves);
            let (pairs, facings) = if smooth {
                (pairs, Some(&facings[part(facings.len())]))
            } else {
                (&pairs[part(pairs.len())], None)
            };
            crate::evaluate::contextual_terms(
                pairs,
                facings,
                evaluation.excuses,
                &shares[part(shares.len())],
                evaluation.minimum_disparity,
                &after,
                past,
            )
        };
        let mut sum = 0;
        for part in self.pool.map(halves, half) {
            sum += part.ok()?;
        }
        (!past.by(sum)).then(|| evaluation.local + crate::evaluate::doubt_of_terms(sum))
    }

    /// The alive matches (other than `exclude`) with which a match of these fused lines would
    /// be out of west-to-east order on some line: west of one in the left image and east of
    /// it in the right. Fusing disordered features defines illusionary surfaces (III C, the
    /// numbered features behind a sheet), so such a match must break them to be made. None
    /// when at most [`FusionParams::tolerated_disorder`] of its west boundary points (each
    /// line's west point stands for its boundary pair there) cross any: a tall boundary that
    /// crosses a small match on a few lines is partly wrong on those lines, which 3-BUILD's
    /// dissolving of disorderly boundaries removes (IV), not a reason to refuse the rest.
    fn disordered_with(&self, evaluation: &Evaluated, exclude: &[MatchId]) -> Vec<MatchId> {
        let mut found: Vec<MatchId> = Vec::new();
        let (mut checked, mut crossing) = (0usize, 0usize);
        for c in evaluation.points().iter().filter(|c| !c.east) {
            checked += 1;
            let before = found.len();
            for n in self.line_matches[c.line as usize].near(c.column_left, c.column_right) {
                let crosses = (c.column_left < n.column_left && c.column_right > n.column_right)
                    || (c.column_left > n.column_left && c.column_right < n.column_right);
                if crosses && !exclude.contains(&n.m) {
                    found.push(n.m);
                }
            }
            crossing += usize::from(found.len() > before);
        }
        if crossing as f64 <= self.params.tolerated_disorder * checked as f64 {
            return Vec::new();
        }
        found.sort_unstable();
        found.dedup();
        found
    }

    /// Evaluates every possible match of the unfused region `r`; returns the best candidates
    /// (several when ambiguous).
    ///
    /// What it learns of the opposing regions (a hypothesis hopeless in any context) goes to
    /// `learned`, each entry's index with its new value, for the caller to keep: the list is
    /// only read here, so an attempt on a pool thread neither copies it nor hands a copy back.
    fn best_for(
        &self,
        r: RegionRef,
        opposing: &[Opposing],
        only_changed: bool,
        local: &mut Local,
        learned: &mut Vec<(u32, Opposing)>,
    ) -> Vec<Candidate> {
        // III E, time: unless R_u itself (or what it waits for) was touched since its last
        // attempt, only the opposing regions touched since, and its last best, can have changed
        // their evaluation; the others were no better then and are the same now.
        let entry = *self.unfused.entry(r);
        let other = other_side(r.side);
        let mut best: Vec<Candidate> = Vec::new();
        let mut best_total = f64::INFINITY;
        for (i, &before) in opposing.iter().enumerate() {
            // An attempt past the one that changes the fusion is dropped unseen: no need to end it.
            if self.pool.cancelled() {
                break;
            }
            let mut o = before;
            let (q, ratio) = (o.region, o.ratio);
            let slot = (r.side, r.region, i as u32);
            // Lines of the virtual height outside the fusable height are exclusively virtual:
            // local doubt at least 10 (1 − ratio). Past that, nothing better can follow.
            if best_total < crate::MAX_DOUBT * (1.0 - ratio) - TIE {
                break;
            }
            let changed = self.net.touched_time[side_index(other)][q as usize] > entry.last_time
                || entry.best == Some(q)
                || entry.waiting_for.is_some_and(|w| w.region == q);
            if only_changed && !changed {
                continue;
            }
            let bounds = Bounds {
                local: f64::INFINITY,
                total: best_total + TIE,
            };
            // The part lists and the breaks are copied only for an evaluation that stands. False
            // when the hypothesis is hopeless in any context.
            let mut consider = |fuser: &Self,
                                local: &mut Local,
                                left: &[u32],
                                right: &[u32],
                                breaks: &[MatchId],
                                mut partner: Option<RegionRef>,
                                local_ceiling: f64,
                                adding: Option<Adding>| {
                // A change must beat every match it breaks (the common condition), and its
                // total doubt in the current context is a lower bound of its doubt after the
                // change (breaking a match never lowers a contextual doubt): a bound.
                let below_breaks = fuser.least_breakable(breaks, left, right) - TIE;
                let bounds = Bounds {
                    local: local_ceiling,
                    total: bounds.total.min(below_breaks),
                };
                // A hypothesis that adds nothing to a match is R_u's 1-to-1 with q, kept
                // in `q`'s slot of R_u's opposing regions.
                let one_to_one = adding.is_none().then_some(slot);
                let Ok(evaluation) = fuser.eval(local, left, right, bounds, adding, one_to_one)
                else {
                    return false;
                };
                let Some(evaluation) = evaluation else {
                    return true;
                };
                if evaluation.total_doubt >= below_breaks {
                    return true;
                }
                let evaluation = fuser.complete(evaluation, left, right, adding);
                let mut breaks = breaks.to_vec();
                let disordered = fuser.disordered_with(&evaluation, &breaks);
                if !disordered.is_empty() {
                    if evaluation.total_doubt
                        >= fuser.least_breakable(&disordered, left, right) - TIE
                    {
                        return true;
                    }
                    breaks.extend(disordered);
                    partner = None;
                }
                if !breaks.is_empty() && !fuser.breakable(left, right, &evaluation, &breaks) {
                    return true;
                }
                let total = evaluation.total_doubt;
                if total < best_total - TIE {
                    best_total = total;
                    best.clear();
                }
                if total <= best_total + TIE {
                    best.push(Candidate {
                        left: left.to_vec(),
                        right: right.to_vec(),
                        evaluation,
                        breaks,
                        partner,
                    });
                }
                true
            };
            let (left, right) = if r.side == Side::Left {
                ([r.region], [q])
            } else {
                ([q], [r.region])
            };
            // A hopeless hypothesis is answered from `o` (counted as remembered).
            let bound = self.net.bound[side_index(other)][q as usize];
            let known =
                o.impossible as u64 + (bound.is_some() && o.hopeless_expansion_of == bound) as u64;
            local.evaluations += known;
            local.remembered += known;
            match bound {
                None if o.impossible => {}
                None => {
                    let partner = Some(RegionRef {
                        side: other,
                        region: q,
                    });
                    o.impossible = !consider(
                        self,
                        local,
                        &left,
                        &right,
                        &[],
                        partner,
                        f64::INFINITY,
                        None,
                    );
                    if o.impossible {
                        learned.push((i as u32, o));
                    }
                }
                Some(m) => {
                    // R_u with a matched region, breaking its match; and R_u expanding that match.
                    if !o.impossible {
                        o.impossible =
                            !consider(self, local, &left, &right, &[m], None, f64::INFINITY, None);
                        if o.impossible {
                            learned.push((i as u32, o));
                        }
                    }
                    if o.hopeless_expansion_of == Some(m) {
                        continue;
                    }
                    let s = self.net.get(m);
                    let ceiling = s.local_doubt + TIE;
                    let adding = Adding {
                        of: m,
                        side: r.side,
                        region: r.region,
                    };
                    let possible =
                        with_expanded(&s.left_parts, &s.right_parts, r.side, r.region, |l, rt| {
                            consider(self, local, l, rt, &[m], None, ceiling, Some(adding))
                        });
                    if !possible {
                        o.hopeless_expansion_of = Some(m);
                        learned.push((i as u32, o));
                    }
                }
            }
            debug_assert!(
                (o.impossible, o.hopeless_expansion_of)
                    == (before.impossible, before.hopeless_expansion_of)
                    || learned.last().is_some_and(|&(k, _)| k == i as u32),
                "every change to an opposing region is handed back"
            );
        }
        best
    }

    /// One scan of the unfused list from its front, over the regions touched since their last
    /// attempt; true if it changed the super-network.
    ///
    /// Until a change is made, every attempt reads the same super-network, so the next few
    /// regions' attempts ([`BATCH_PER_THREAD`] per thread of the pool) are made at once, looked
    /// at in order as they come ([`decision`] foresees which one changes the fusion), then
    /// decided in order, as one by one; those after the first that makes a change are dropped
    /// unseen (they stay dirty and are attempted again in the changed fusion). So the fusion is
    /// the same with any number of threads.
    fn find_pass(&mut self) -> bool {
        let _span = tracing::trace_span!("find").entered();
        let batch_size = batch_size(self.pool.threads());
        loop {
            // The next dirty regions still unfused, front first (or, when the scan resumes,
            // from the cursor on, and from the front once none is left past it).
            let mut batch: Vec<(usize, RegionRef, bool)> = Vec::with_capacity(batch_size);
            while batch.len() < batch_size {
                let next = if self.params.resume_scan {
                    let from = self.cursor;
                    match self.dirty().pop_from(from) {
                        Some(k) => Some(k),
                        None if batch.is_empty() => {
                            self.cursor = 0;
                            self.dirty().pop_first()
                        }
                        None => None,
                    }
                } else {
                    self.dirty().pop_first()
                };
                let Some(k) = next else {
                    break;
                };
                let r = self.unfused.entries[k].region;
                if self.net.bound[side_index(r.side)][r.region as usize].is_some() {
                    continue;
                }
                let entry = *self.unfused.entry(r);
                let touched =
                    |x: RegionRef| self.net.touched_time[side_index(x.side)][x.region as usize];
                let full = entry.last_time == 0
                    || touched(r) > entry.last_time
                    || entry
                        .waiting_for
                        .is_some_and(|w| touched(w) > entry.last_time);
                batch.push((k, r, full));
            }
            if batch.is_empty() {
                return false;
            }
            self.lines_ready();
            // What the decisions looked at so far wrote of whom each waits for: a decision reads
            // only its partner's entry, and until the first change a decision writes only its
            // own region's (see `Fuser::decide`).
            let mut waits: Vec<(RegionRef, Option<RegionRef>, bool)> = Vec::new();
            // (Debug builds: each foreseen decision, checked against `decide`.)
            let mut foreseen = Vec::new();
            let attempts = self.pool.map_until(
                batch.len(),
                |i| {
                    let (k, r, full) = batch[i];
                    let opposing = &self.opposing[side_index(r.side)][r.region as usize];
                    let mut local = Local::default();
                    let mut learned = Vec::new();
                    let best = self.best_for(r, opposing, !full, &mut local, &mut learned);
                    (k, r, learned, best, local)
                },
                |(_, r, _, best, _)| {
                    let entry = |x: RegionRef| {
                        waits
                            .iter()
                            .rev()
                            .find(|w| w.0 == x)
                            .map_or_else(|| self.unfused.wait_of(x), |w| (w.1, w.2))
                    };
                    let (change, wait) = decision(*r, best, entry);
                    waits.extend(wait.map(|(w, unique)| (*r, w, unique)));
                    if cfg!(debug_assertions) {
                        foreseen.push(change);
                    }
                    change
                },
            );
            let decided = attempts.len();
            for (i, (_, r, learned, best, local)) in attempts.into_iter().enumerate() {
                self.commit(local);
                self.learn_opposing(r, learned);
                let changed = self.decide(r, best);
                debug_assert_eq!(changed, foreseen[i], "as foreseen");
                if changed {
                    // Dropped unseen: dirty again, for the changed fusion.
                    for &(k, ..) in &batch[decided..] {
                        self.dirty.insert(k);
                    }
                    // (Read only when the scan resumes.)
                    self.cursor = batch[decided - 1].0 + 1;
                    return true;
                }
            }
        }
    }

    /// Keeps what an attempt of `r` learned of its opposing regions ([`Fuser::best_for`]).
    fn learn_opposing(&mut self, r: RegionRef, learned: Vec<(u32, Opposing)>) {
        let opposing = &mut self.opposing[side_index(r.side)][r.region as usize];
        for (k, o) in learned {
            opposing[k as usize] = o;
        }
    }

    /// What the match finder does with `best`, the best candidates of the unfused region `r`
    /// it has just attempted; true if it made a change ([`decision`] says which).
    fn decide(&mut self, r: RegionRef, best: Vec<Candidate>) -> bool {
        let now = self.net.now.max(1);
        let (change, wait) = decision(r, &best, |x| self.unfused.wait_of(x));
        let entry = self.unfused.entry_mut(r);
        entry.last_time = now;
        entry.best = best.first().map(|c| {
            let parts = if r.side == Side::Left {
                &c.right
            } else {
                &c.left
            };
            parts[0]
        });
        if let Some((waiting_for, unique)) = wait {
            // Postponed: waiting for the partner (or one of the equally good partners).
            entry.waiting_for = waiting_for;
            entry.unique = unique;
        }
        if change {
            self.apply(best.into_iter().next().expect("one candidate"));
        }
        change
    }

    /// When every unfused region is postponed: match one, chosen at random among those that
    /// have a possible match. False if none has.
    fn random_choice(&mut self) -> bool {
        let waiting: Vec<RegionRef> = self
            .unfused
            .entries
            .iter()
            .filter(|e| {
                e.waiting_for.is_some()
                    && self.net.bound[side_index(e.region.side)][e.region.region as usize].is_none()
            })
            .map(|e| e.region)
            .collect();
        if waiting.is_empty() {
            return false;
        }
        let r = waiting[(self.rng.next_u64() % waiting.len() as u64) as usize];
        self.lines_ready();
        let mut local = Local::default();
        let mut learned = Vec::new();
        let opposing = &self.opposing[side_index(r.side)][r.region as usize];
        let best = self.best_for(r, opposing, false, &mut local, &mut learned);
        self.commit(local);
        self.learn_opposing(r, learned);
        let Some(candidate) = best.into_iter().next() else {
            self.unfused.entry_mut(r).waiting_for = None;
            return true;
        };
        self.stats.random_choices += 1;
        self.apply(candidate);
        true
    }

    /// Makes a change (breaking what it breaks), unsettles its context and grows.
    fn apply(&mut self, candidate: Candidate) {
        for &b in &candidate.breaks {
            // The match an expansion grows keeps its parts.
            let frees = !self.lies_within(b, &candidate.left, &candidate.right);
            self.break_and_unsettle(b, frees);
        }
        let steregion = Steregion::new(
            candidate.left,
            candidate.right,
            candidate.evaluation.into_evaluation(),
        );
        let m = self.net.make(steregion);
        self.keep_most_freed(m);
        self.index_lines(m, true);
        self.stats.made += 1;
        self.net.refresh_total(m);
        self.unsettle(m, true);
        self.grow();
    }

    /// Breaks `m` and unsettles its context; `frees`: its parts are freed (not taken into a
    /// match that grows from it), which the hysteresis of breaking counts.
    fn break_and_unsettle(&mut self, m: MatchId, frees: bool) {
        if !self.net.get(m).alive {
            return;
        }
        if frees {
            let s = self.net.get(m);
            for (k, parts) in [(0, &s.left_parts), (1, &s.right_parts)] {
                for &q in parts {
                    self.freed[k][q as usize] += 1;
                }
            }
        }
        self.index_lines(m, false);
        let (left, right) = self.net.break_match(m);
        self.forget_lines(m);
        self.deactivate(m);
        if let Some(growable) = self.growable.get_mut(m.0 as usize) {
            *growable = None;
        }
        if let Some(heritage) = self.heritage.get_mut(m.0 as usize) {
            *heritage = None;
        }
        self.stats.broken += 1;
        self.unsettle_parts(&left, &right);
    }

    fn activate(&mut self, m: MatchId) {
        let s = self.net.get(m);
        if s.alive && s.needs != Needs::Needless {
            let key = s.total_doubt.to_bits();
            self.deactivate(m);
            self.active.insert((key, m));
            self.active_key[m.0 as usize] = Some(key);
        }
    }

    fn deactivate(&mut self, m: MatchId) {
        if self.active_key.len() <= m.0 as usize {
            self.active_key.resize(m.0 as usize + 1, None);
        }
        if let Some(key) = self.active_key[m.0 as usize].take() {
            self.active.remove(&(key, m));
        }
    }

    /// Unsettles the context of a change to the matches of these parts: the direct neighbour
    /// matches are re-evaluated, every needy match within two neighbour-distances is activated
    /// and every region there is touched with `now`.
    fn unsettle_parts(&mut self, left: &[u32], right: &[u32]) -> Vec<MatchId> {
        let _span = tracing::trace_span!("unsettle").entered();
        self.net.now += 1;
        let now = self.net.now;
        let mut direct = Vec::new();
        let mut indirect = Vec::new();
        let (mut first, mut second) = (Vec::new(), Vec::new());
        for (side, parts) in [(Side::Left, left), (Side::Right, right)] {
            let net = self.view(side).network;
            let s = side_index(side);
            // Each region once: its touched time, set to `now` on the first visit, marks it
            // (no region had the new time before).
            let times = &mut self.net.touched_time[s];
            let mut visit = |q: u32, into: &mut Vec<u32>| {
                if times[q as usize] != now {
                    times[q as usize] = now;
                    into.push(q);
                }
            };
            first.clear();
            second.clear();
            for &p in parts {
                visit(p, &mut first);
                for q in neighbours(net, p) {
                    visit(q, &mut first);
                }
            }
            for &q in &first {
                for n in neighbours(net, q) {
                    visit(n, &mut second);
                }
            }
            let bound = &self.net.bound[s];
            direct.extend(first.iter().filter_map(|&q| bound[q as usize]));
            indirect.extend(second.iter().filter_map(|&q| bound[q as usize]));
            // Both distances are touched alike.
            for &q in first.iter().chain(&second) {
                self.touch(side, q);
            }
        }
        direct.sort_unstable();
        direct.dedup();
        indirect.sort_unstable();
        indirect.dedup();
        // Independent reads of the same state, on the pool's threads.
        let totals = self
            .pool
            .map(direct.len(), |k| self.net.total_now(direct[k]));
        for (&m, total) in direct.iter().zip(totals) {
            self.net.get_mut(m).total_doubt = total;
        }
        for &m in direct.iter().chain(indirect.iter()) {
            self.activate(m);
        }
        direct
    }

    /// Unsettles the context of a new or expanded match `m`, breaking the neighbours that
    /// conflict with it when the breakable condition allows.
    fn unsettle(&mut self, m: MatchId, check_conflicts: bool) {
        let (left, right) = {
            let s = self.net.get(m);
            (s.left_parts.clone(), s.right_parts.clone())
        };
        let direct = self.unsettle_parts(&left, &right);
        self.activate(m);
        if !check_conflicts {
            return;
        }
        // Which neighbours conflict, found for all of them in one pass over m's lists (a large
        // match's, once per neighbour, was a sixteenth of a full-size fusion's serial work),
        // and found again after a break, which rebinds regions.
        let mut conflicting = self.conflicting(m, &direct);
        for (k, &n) in direct.iter().enumerate() {
            if n == m || !self.net.get(n).alive || !self.net.get(m).alive {
                continue;
            }
            debug_assert_eq!(
                conflicting[k],
                self.conflicts(m, n),
                "conflicts found at once"
            );
            if !conflicting[k] {
                continue;
            }
            let s = self.net.get(m);
            let doubts = Doubts {
                local: s.local_doubt,
                minimum_disparity: s.minimum_disparity,
                pairs: &s.neighbor_pairs,
                excuses: &s.occlusion_excuses,
                shares: &s.occlusion_shares,
                facings: &s.facings,
                points: &s.points,
            };
            // The dual change "make m, break n", with m already made: m is the improved match.
            if self.breakable_as(&s.left_parts, &s.right_parts, doubts, &[n], Some(m), None) {
                self.break_and_unsettle(n, true);
                self.net.refresh_total(m);
                conflicting = self.conflicting(m, &direct);
            }
        }
    }

    /// [`Self::conflicts`] of `c` with each of `neighbours` (ascending), in one pass over
    /// `c`'s lists.
    fn conflicting(&self, c: MatchId, neighbours: &[MatchId]) -> Vec<bool> {
        const INTERFACE: u8 = 1;
        const COHESIVE: u8 = 2;
        const EXCUSED: u8 = 4;
        let mut flags = vec![0u8; neighbours.len()];
        let mut mark = |n: Option<MatchId>, flag: u8| {
            if let Some(k) = n.and_then(|n| neighbours.binary_search(&n).ok()) {
                flags[k] |= flag;
            }
        };
        let sc = self.net.get(c);
        let of = |side: Side, region: Option<u32>| region.and_then(|q| self.net.match_of(side, q));
        for pair in &sc.neighbor_pairs {
            let (l, r) = (of(Side::Left, pair.left), of(Side::Right, pair.right));
            if l.is_some() && l == r {
                mark(l, COHESIVE);
            }
            mark(l, INTERFACE);
            mark(r, INTERFACE);
        }
        for e in &sc.occlusion_excuses {
            for &q in &e.occluders {
                let n = self.net.match_of(e.side, q);
                if n.is_some_and(|n| self.net.get(n).minimum_disparity >= sc.minimum_disparity) {
                    mark(n, EXCUSED);
                }
            }
        }
        flags.into_iter().map(|f| f == INTERFACE).collect()
    }

    /// M_c conflicts with its neighbour M_n when M_n satisfies none of M_c's occlusion
    /// excuses and there is no cohesion along their interface.
    fn conflicts(&self, c: MatchId, n: MatchId) -> bool {
        let sc = self.net.get(c);
        let sn = self.net.get(n);
        let of_n = |side: Side, region: Option<u32>| {
            region.is_some_and(|q| self.net.match_of(side, q) == Some(n))
        };
        let mut interface = false;
        for pair in &sc.neighbor_pairs {
            let (l, r) = (of_n(Side::Left, pair.left), of_n(Side::Right, pair.right));
            if l && r {
                return false;
            }
            interface |= l || r;
        }
        let excuses = sc.occlusion_excuses.iter().any(|e| {
            sn.minimum_disparity >= sc.minimum_disparity
                && e.occluders
                    .iter()
                    .any(|&q| self.net.match_of(e.side, q) == Some(n))
        });
        interface && !excuses
    }

    /// Grow active matches (III E), best first, until the active list is empty.
    fn grow(&mut self) {
        let _span = tracing::trace_span!("grow").entered();
        while let Some((_, m)) = self.active.pop_first() {
            self.active_key[m.0 as usize] = None;
            if !self.net.get(m).alive {
                continue;
            }
            if let Some(grown) = self.try_grow(m) {
                self.unsettle(grown, true);
            }
        }
    }

    /// The exterior, non-enclosing neighbours of a match's parts (an outsider that does not
    /// enclose the part), left image first, each ascending: the regions growth may add.
    fn exterior_neighbours(&self, left: &[u32], right: &[u32]) -> Vec<(Side, u32)> {
        let mut found = Vec::new();
        for (side, parts) in [(Side::Left, left), (Side::Right, right)] {
            let net = self.view(side).network;
            let mut candidates: Vec<u32> = parts
                .iter()
                .flat_map(|&p| exterior_of(net, p, parts))
                .collect();
            candidates.sort_unstable();
            candidates.dedup();
            found.extend(candidates.into_iter().map(|q| (side, q)));
        }
        found
    }

    /// The evaluations of the expansions `tried` (image, region) of match `m` in the current
    /// context, as [`Fuser::eval`] gives them under `local` and `total` bounds, with each
    /// expansion's parts, in order, made on the pool's threads (each expansion read from `m`'s
    /// kept lines): every expansion of a match is evaluated in the same context, and the memo's
    /// new entries are made in order, so the fusion is the same with any number of threads.
    fn expansions_of(
        &mut self,
        m: MatchId,
        tried: &[(Side, u32)],
        local: f64,
        total: f64,
    ) -> Vec<Expanded> {
        self.lines_ready();
        let bounds = Bounds { local, total };
        let s = self.net.get(m);
        let (parts_left, parts_right) = (&s.left_parts, &s.right_parts);
        // Each expansion's parts made on the thread that evaluates it, in its scratch lists:
        // only the evaluation comes back.
        let evaluate = |k: usize| {
            let (side, region) = tried[k];
            let mut found = Local::default();
            let adding = Adding {
                of: m,
                side,
                region,
            };
            let evaluation = with_expanded(parts_left, parts_right, side, region, |l, r| {
                self.eval(&mut found, l, r, bounds, Some(adding), None)
            });
            (evaluation, found)
        };
        let evaluated = self.pool.map(tried.len(), evaluate);
        evaluated
            .into_iter()
            .map(|(expanded, found)| {
                self.commit(found);
                expanded
            })
            .collect()
    }

    /// Tries to expand `m` with one exterior, non-enclosing neighbour; returns the new match.
    fn try_grow(&mut self, m: MatchId) -> Option<MatchId> {
        // What growth reads of the match (not its evaluation's lists: no copy of them).
        struct Grown {
            left_parts: Vec<u32>,
            right_parts: Vec<u32>,
            needs: Needs,
            local_doubt: f64,
            total_doubt: f64,
        }
        let s = {
            let s = self.net.get(m);
            Grown {
                left_parts: s.left_parts.clone(),
                right_parts: s.right_parts.clone(),
                needs: s.needs,
                local_doubt: s.local_doubt,
                total_doubt: s.total_doubt,
            }
        };
        let mut local_improves = false;
        let total_bound = if s.needs == Needs::Exists {
            s.total_doubt
        } else {
            f64::INFINITY
        };
        let local_bound = s.local_doubt - TIE;
        let candidates = match self.growable.get_mut(m.0 as usize).and_then(Option::take) {
            Some(known) => known,
            None => self.exterior_neighbours(&s.left_parts, &s.right_parts),
        };
        let mut kept = Vec::with_capacity(candidates.len());
        let mut hopeless = Vec::new();
        // What the prior knows: a region is not grown into a match whose disparities lie
        // outside the region's window.
        let span = {
            let points = &self.net.get(m).points;
            let d = |p: &crate::evaluate::FusedPoint| p.column_left - p.column_right;
            points.iter().map(d).min().zip(points.iter().map(d).max())
        };
        // Lazy growth: what the step that made this match knew of its other expansions.
        let lazy = self.params.lazy_growth;
        let heritage = if lazy {
            self.heritage.get_mut(m.0 as usize).and_then(Option::take)
        } else {
            None
        };
        // The expansions to try, in order, each with its place in that order; those outside
        // the prior's window are kept untried, and (lazy growth) those the last step's
        // addition did not touch are estimated, not evaluated.
        let mut tried = Vec::with_capacity(candidates.len());
        let mut estimated: Vec<(usize, (Side, u32), f64)> = Vec::new();
        // What this step learns of each expansion, for the match it makes (lazy growth only).
        let mut known: Vec<((Side, u32), Known)> = Vec::new();
        for (order, (side, q)) in candidates.into_iter().enumerate() {
            let window = self.windows[side_index(side)]
                .get(q as usize)
                .copied()
                .flatten();
            if let (Some((lo, hi)), Some((a, b))) = (window, span) {
                if b < lo || a > hi {
                    kept.push((side, q));
                    continue;
                }
            }
            match heritage
                .as_ref()
                .and_then(|h| h.untouched(self.view(side), side, q))
            {
                Some(Known::Hopeless) => known.push(((side, q), Known::Hopeless)),
                Some(Known::Above) => {
                    kept.push((side, q));
                    known.push(((side, q), Known::Above));
                }
                Some(Known::Gain(gain)) => {
                    kept.push((side, q));
                    local_improves = true;
                    let estimate = s.total_doubt + gain;
                    if estimate < s.total_doubt - TIE {
                        estimated.push((order, (side, q), estimate));
                    } else {
                        known.push(((side, q), Known::Gain(gain)));
                    }
                }
                None => tried.push((order, (side, q))),
            }
        }
        // Weighed one by one in the order tried, each under the total doubt of the last that
        // passed the checks below, the best is the least total doubt among those that pass
        // them (of equal ones, the last tried). So they are checked best first, until one
        // passes: the same choice, and only its lists made (most are deferred). An estimated
        // expansion ranked before the best evaluated one is evaluated first.
        // The ranking of (place tried, total doubt): the lesser doubt first, of equal ones the
        // later tried.
        let ranked = |(i, a): (usize, f64), (j, b): (usize, f64)| a.total_cmp(&b).then(j.cmp(&i));
        // The estimates worst first, so that the best is last.
        estimated.sort_by(|a, b| ranked((b.0, b.2), (a.0, a.2)));
        // The standing expansions (those that would lower the match's total doubt), worst
        // first, so that the best is last.
        let mut standing: Vec<Standing> = Vec::new();
        let mut chosen = None;
        loop {
            if !tried.is_empty() {
                // Every expansion is evaluated in the same context, so all at once (on the
                // pool's threads) under the loosest total bound, then weighed in order as one
                // by one: the bound only narrows, and an evaluation past it is what the
                // narrower bound cuts off.
                let regions: Vec<(Side, u32)> = tried.iter().map(|&(_, c)| c).collect();
                let evaluated = self.expansions_of(m, &regions, local_bound, total_bound);
                for ((order, (side, q)), evaluation) in tried.drain(..).zip(evaluated) {
                    self.stats.growth_evaluations += 1;
                    // Local doubt is context-free: an expansion that does not lower it now never
                    // will, and is not tried again for this match.
                    let Ok(evaluation) = evaluation else {
                        if self.params.carried_growth {
                            hopeless.push((side, q));
                        }
                        if lazy {
                            known.push(((side, q), Known::Hopeless));
                        }
                        continue;
                    };
                    kept.push((side, q));
                    let Some(evaluation) = evaluation.filter(|e| e.total_doubt <= total_bound)
                    else {
                        if lazy {
                            known.push(((side, q), Known::Above));
                        }
                        continue;
                    };
                    local_improves = true;
                    if lazy {
                        known.push((
                            (side, q),
                            Known::Gain(evaluation.total_doubt - s.total_doubt),
                        ));
                    }
                    if evaluation.total_doubt >= s.total_doubt - TIE {
                        continue;
                    }
                    let (left, right) = expanded(&s.left_parts, &s.right_parts, side, q);
                    standing.push((order, (side, q), left, right, evaluation));
                }
                standing.sort_by(|a, b| ranked((b.0, b.4.total_doubt), (a.0, a.4.total_doubt)));
            }
            // The estimates ranked before the best evaluated expansion are evaluated next.
            let best = standing.last().map(|b| (b.0, b.4.total_doubt));
            let mut due = Vec::new();
            while let Some(&(order, c, estimate)) = estimated.last() {
                if due.len() == LAZY_BATCH
                    || best.is_some_and(|b| ranked((order, estimate), b).is_ge())
                {
                    break;
                }
                due.push((order, c));
                estimated.pop();
            }
            if !due.is_empty() {
                tried = due;
                continue;
            }
            let Some((_, (side, q), left, right, evaluation)) = standing.pop() else {
                break;
            };
            let adding = Adding {
                of: m,
                side,
                region: q,
            };
            let mut breaks = vec![m];
            if let Some(other) = self.net.bound[side_index(side)][q as usize] {
                breaks.push(other);
                // The common condition below, against the match the region is taken from,
                // before the expansion's lists are made (those of a large match are long):
                // breaking disordered matches too only lowers the bound.
                if evaluation.total_doubt >= self.least_breakable(&breaks, &left, &right) - TIE {
                    continue;
                }
            }
            let evaluation = self.complete(evaluation, &left, &right, Some(adding));
            breaks.extend(self.disordered_with(&evaluation, &breaks));
            // The common condition, bounded by the doubts now (see `breakable`).
            if breaks.len() > 1
                && evaluation.total_doubt >= self.least_breakable(&breaks, &left, &right) - TIE
            {
                continue;
            }
            // Absorbing an unfused region lowers local doubt and replaces no context (III E,
            // change 2a): the first times a region is absorbed, no check. But the grown
            // boundary can worsen a neighbour below the grown match's doubt, and a region
            // absorbed again and again is in such a cycle (see `FREE_ABSORPTIONS`).
            let free =
                breaks.len() == 1 && self.absorbed[side_index(side)][q as usize] < FREE_ABSORPTIONS;
            if !free && !self.breakable(&left, &right, &evaluation, &breaks) {
                continue;
            }
            chosen = Some((
                (side, q),
                Candidate {
                    left,
                    right,
                    evaluation,
                    breaks,
                    partner: None,
                },
            ));
            break;
        }
        // What is known of the expansions not evaluated stays as it was.
        known.extend(
            estimated
                .into_iter()
                .map(|(_, c, estimate)| (c, Known::Gain(estimate - s.total_doubt))),
        );
        let (best_added, best) = match chosen {
            Some((added, candidate)) => (added, Some(candidate)),
            None => ((Side::Left, 0), None),
        };
        if self.growable.len() <= m.0 as usize {
            self.growable.resize(m.0 as usize + 1, None);
        }
        let Some(candidate) = best else {
            self.growable[m.0 as usize] = Some(kept);
            self.net.get_mut(m).needs = if local_improves {
                Needs::Exists
            } else {
                Needs::Needless
            };
            return None;
        };
        for &b in &candidate.breaks {
            if b != m {
                self.break_and_unsettle(b, true);
            }
        }
        if candidate.breaks.len() == 1 {
            let (side, q) = best_added;
            self.absorbed[side_index(side)][q as usize] += 1;
        }
        self.index_lines(m, false);
        self.net.break_match(m);
        // The grown match's lines are made from the match's (only the region's rows afresh).
        let parent = self
            .line_caches
            .get_mut(m.0 as usize)
            .and_then(std::sync::OnceLock::take);
        self.forget_lines(m);
        self.stats.broken += 1;
        let grown = self.net.make(Steregion::new(
            candidate.left,
            candidate.right,
            candidate.evaluation.into_evaluation(),
        ));
        self.keep_most_freed(grown);
        if let Some(mut parent) = parent {
            self.lines_ready();
            let g = self.net.get(grown);
            let hypothesis = Hypothesis {
                left: &g.left_parts,
                right: &g.right_parts,
            };
            let (side, q) = best_added;
            let lines = parent.grown(self.left, self.right, hypothesis, self.evaluator(), side, q);
            self.line_caches[grown.0 as usize] = std::sync::OnceLock::from(lines);
        }
        self.index_lines(grown, true);
        // The lines the match spanned before the region was added (both economies ask).
        let extent = (self.params.carried_growth || lazy).then(|| {
            extent(
                self.left,
                self.right,
                Hypothesis {
                    left: &s.left_parts,
                    right: &s.right_parts,
                },
            )
        });
        if let (true, Some(extent)) = (self.params.carried_growth, extent) {
            let carried = self.growable_after(grown, best_added, extent, kept, hopeless);
            if self.growable.len() <= grown.0 as usize {
                self.growable.resize(grown.0 as usize + 1, None);
            }
            self.growable[grown.0 as usize] = Some(carried);
        }
        self.stats.made += 1;
        self.stats.grown += 1;
        self.net.refresh_total(grown);
        if let (true, Some((top, bottom))) = (lazy, extent) {
            let (side, q) = best_added;
            let region = self.view(side).region(q);
            known.retain(|&(c, _)| c != best_added);
            known.sort_unstable_by_key(|&((side, r), _)| (side_index(side), r));
            if self.heritage.len() <= grown.0 as usize {
                self.heritage.resize_with(grown.0 as usize + 1, || None);
            }
            self.heritage[grown.0 as usize] = Some(Heritage {
                lines: (region.location.line, region.bottom),
                lengthens: region.location.line < top || region.bottom > bottom,
                known,
            });
        }
        Some(grown)
    }
}

impl Fuser<'_> {
    /// The expansions growth may try for `grown`, the match made by adding `added` to a match
    /// whose lines spanned `extent`: that match's expansions still possible (`kept`: those that
    /// lowered its local doubt, or lay outside the prior's window), the added region's own
    /// exterior, non-enclosing neighbours, and those of the `hopeless` expansions (the ones
    /// that could not lower its local doubt) that the addition may have changed: a region
    /// sharing a line with the added one, or all of them when it lengthens the match.
    ///
    /// Beyond the thesis, an approximation (issue 13): III E's *needs* holds that an expansion
    /// failing the local growth condition fails it in any context, for the same match. Local
    /// doubt sums line by line, so adding a region leaves the other lines' geometry as it
    /// was; an expansion it does not touch is taken to fail again. Only the tie breakers'
    /// averages over the whole match move. Without it, a match grown one region at a time tried
    /// every neighbour again at each step: growth's cost grew with the square of a match's
    /// size, and at the finer levels matches have hundreds of parts.
    fn growable_after(
        &self,
        grown: MatchId,
        added: (Side, u32),
        (top, bottom): (u32, u32),
        kept: Vec<(Side, u32)>,
        hopeless: Vec<(Side, u32)>,
    ) -> Vec<(Side, u32)> {
        let (side, q) = added;
        let region = self.view(side).region(q);
        let (from, to) = (region.location.line, region.bottom);
        let lengthens = from < top || to > bottom;
        let mut carried: Vec<(Side, u32)> = kept.into_iter().filter(|&c| c != added).collect();
        carried.extend(hopeless.into_iter().filter(|&(s, r)| {
            let r = self.view(s).region(r);
            lengthens || (r.location.line <= to && r.bottom >= from)
        }));
        let net = self.view(side).network;
        let g = self.net.get(grown);
        let parts = if side == Side::Left {
            &g.left_parts
        } else {
            &g.right_parts
        };
        carried.extend(exterior_of(net, q, parts).map(|o| (side, o)));
        // In the order `exterior_neighbours` gives: the left image first, each ascending.
        carried.sort_by_key(|&(s, r)| (side_index(s), r));
        carried.dedup();
        carried
    }
}

/// The parts of a match (each ascending) with `q` added on `side`, still ascending.
fn expanded(left: &[u32], right: &[u32], side: Side, q: u32) -> (Vec<u32>, Vec<u32>) {
    let with = |parts: &[u32]| {
        let mut v = Vec::with_capacity(parts.len() + 1);
        insert_into(&mut v, parts, q);
        v
    };
    if side == Side::Left {
        (with(left), right.to_vec())
    } else {
        (left.to_vec(), with(right))
    }
}

/// Appends the ascending `parts` with `q` in its place to `into`.
fn insert_into(into: &mut Vec<u32>, parts: &[u32], q: u32) {
    let at = parts.partition_point(|&p| p < q);
    into.extend_from_slice(&parts[..at]);
    into.push(q);
    into.extend_from_slice(&parts[at..]);
}

/// What [`Fuser::decide`] will do with the best candidates `best` of unfused region `r`, given
/// `entry`, whom a region waits for and whether uniquely: whether it makes a change, and
/// otherwise what it writes of whom `r` waits for (and whether uniquely) if it writes that.
/// Read only, so that the finder knows which attempt ends a batch as the attempts come in.
fn decision(
    r: RegionRef,
    best: &[Candidate],
    entry: impl Fn(RegionRef) -> (Option<RegionRef>, bool),
) -> (bool, Option<(Option<RegionRef>, bool)>) {
    match best {
        [] => (false, Some((None, entry(r).1))),
        [candidate] => match candidate.partner {
            Some(partner) if entry(partner) != (Some(r), true) => {
                (false, Some((Some(partner), true)))
            }
            _ => (true, None),
        },
        _ => (false, Some((best.iter().find_map(|c| c.partner), false))),
    }
}

/// `f` of the parts of a match (`left`, `right`) with `q` added on `side`, the grown list made
/// in this thread's scratch list (no allocation once it is long enough).
fn with_expanded<T>(
    left: &[u32],
    right: &[u32],
    side: Side,
    q: u32,
    f: impl FnOnce(&[u32], &[u32]) -> T,
) -> T {
    thread_local! {
        static SCRATCH: std::cell::Cell<Vec<u32>> = const { std::cell::Cell::new(Vec::new()) };
    }
    // Taken out while in use (a nested use would find it empty and allocate its own).
    let mut with = SCRATCH.with(|s| s.take());
    with.clear();
    insert_into(&mut with, if side == Side::Left { left } else { right }, q);
    let out = if side == Side::Left {
        f(&with, right)
    } else {
        f(left, &with)
    };
    SCRATCH.with(|s| s.set(with));
    out
}

/// The exterior, non-enclosing neighbours of part `p` of a match whose parts on `p`'s side are
/// `parts` (ascending): its outsiders that do not enclose it and are not parts already.
fn exterior_of<'n>(
    net: &'n protocol::RegionNetwork,
    p: u32,
    parts: &'n [u32],
) -> impl Iterator<Item = u32> + 'n {
    net.outsiders_of(p as usize)
        .iter()
        .map(|o| o.region)
        .filter(move |&o| {
            !net.insiders_of(o as usize).contains(&p) && parts.binary_search(&o).is_err()
        })
}

/// A region's neighbours in its network: outsiders, insiders and *nearest*.
fn neighbours(net: &protocol::RegionNetwork, r: u32) -> impl Iterator<Item = u32> + '_ {
    net.outsiders_of(r as usize)
        .iter()
        .map(|o| o.region)
        .chain(net.insiders_of(r as usize).iter().copied())
        .chain(net.nearest_of(r as usize).iter().map(|n| n.region))
}

/// Fuses a stereo pair of networks.
pub fn fuse(left: &View, right: &View, params: FusionParams) -> Result<Fusion, FusionError> {
    fuse_with_prior(left, right, params, None)
}

/// Fuses a stereo pair of networks knowing `prior` (a coarser fusion, or the previous frame's).
pub fn fuse_with_prior(
    left: &View,
    right: &View,
    params: FusionParams,
    prior: Option<&crate::prior::Prior>,
) -> Result<Fusion, FusionError> {
    Fuser::with_prior(left, right, params, prior).run()
}
