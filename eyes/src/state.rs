//! Thesis III E, "Global data structures": the super-network of steregions that connects the
//! two spatial networks, the REGION fields EYES adds (STEREGION, TOUCHED_TIME) and the clock
//! *now*.

use crate::evaluate::{
    contextual_sum_within, points_on_line, Context, FusedPoint, Hypothesis, MatchId, Past,
};
use crate::memo::{Key, Memo};
use crate::steregion::Steregion;
use protocol::Side;

/// Index 0 is the left image, 1 the right.
pub(crate) fn side_index(side: Side) -> usize {
    match side {
        Side::Left => 0,
        Side::Right => 1,
    }
}

/// The other image of the pair.
pub(crate) fn other_side(side: Side) -> Side {
    match side {
        Side::Left => Side::Right,
        Side::Right => Side::Left,
    }
}

/// The [`SuperNetwork::bound_doubts`] of a region bound to no match.
const UNBOUND: (u32, f64) = (u32::MAX, 0.0);

pub struct SuperNetwork {
    pub steregions: Vec<Steregion>,
    /// Per match: its memo key ([`crate::memo::Memo::key_of`]), so that an expansion's key is
    /// made in constant time.
    keys: Vec<Key>,
    /// Per match: (minimum disparity, local doubt), which never change once it is made, side
    /// by side: every evaluation in context reads them for each occluder of each excuse, and
    /// a steregion's own fields are a cache miss apart.
    doubts: Vec<(u32, f64)>,
    /// Per image and region: the match it is bound to (the REGION's `<STEREGION>` field).
    pub bound: [Vec<Option<MatchId>>; 2],
    /// Per image and region: the least disparity and local doubt of the match it is bound to
    /// (`u32::MAX` for none), beside `bound`: an occlusion bound reads them for each occluder.
    bound_doubts: [Vec<(u32, f64)>; 2],
    /// Per image and region: TOUCHED_TIME.
    pub touched_time: [Vec<u64>; 2],
    /// Per image and region: the time of the clock its binding last changed at (made or
    /// broken), so that a contextual doubt found at an earlier time is known to stand while
    /// none of the regions it reads changed since ([`SuperNetwork::unchanged_since`]).
    bound_time: [Vec<u64>; 2],
    /// The clock of fusion progress.
    pub now: u64,
}

impl SuperNetwork {
    pub fn new(left_regions: usize, right_regions: usize) -> Self {
        SuperNetwork {
            steregions: Vec::new(),
            keys: Vec::new(),
            doubts: Vec::new(),
            bound: [vec![None; left_regions], vec![None; right_regions]],
            bound_doubts: [vec![UNBOUND; left_regions], vec![UNBOUND; right_regions]],
            touched_time: [vec![0; left_regions], vec![0; right_regions]],
            bound_time: [vec![0; left_regions], vec![0; right_regions]],
            now: 0,
        }
    }

    pub fn get(&self, m: MatchId) -> &Steregion {
        &self.steregions[m.0 as usize]
    }

    pub fn get_mut(&mut self, m: MatchId) -> &mut Steregion {
        &mut self.steregions[m.0 as usize]
    }

    /// Records a new match and binds its parts to it.
    pub fn make(&mut self, steregion: Steregion) -> MatchId {
        let m = MatchId(self.steregions.len() as u32);
        for &r in &steregion.left_parts {
            debug_assert!(
                self.bound[0][r as usize].is_none(),
                "left {r} is bound twice"
            );
            self.bound[0][r as usize] = Some(m);
        }
        for &r in &steregion.right_parts {
            debug_assert!(
                self.bound[1][r as usize].is_none(),
                "right {r} is bound twice"
            );
            self.bound[1][r as usize] = Some(m);
        }
        self.keys.push(Memo::key_of(Hypothesis {
            left: &steregion.left_parts,
            right: &steregion.right_parts,
        }));
        let doubts = (steregion.minimum_disparity, steregion.local_doubt);
        for (s, parts) in [&steregion.left_parts, &steregion.right_parts]
            .into_iter()
            .enumerate()
        {
            for &r in parts {
                self.bound_doubts[s][r as usize] = doubts;
                self.bound_time[s][r as usize] = self.now + 1;
            }
        }
        self.doubts.push(doubts);
        self.steregions.push(steregion);
        self.now += 1;
        m
    }

    /// The memo key of match `m`'s parts (kept when it is broken).
    pub fn key(&self, m: MatchId) -> Key {
        self.keys[m.0 as usize]
    }

    /// Breaks a match, unbinding its parts, and returns them (left, right).
    ///
    /// A broken match is never read again (every reader asks for a bound match, or skips the
    /// dead), and identifiers are not reused, so its lists are freed here: at full size nearly
    /// every match made is broken again, and keeping them all grew the fusion's memory with
    /// its churn (issue 13: full-size Cones passed 6 GB). Callers index the match's points
    /// out of the per-line lists before they break it.
    pub fn break_match(&mut self, m: MatchId) -> (Vec<u32>, Vec<u32>) {
        let s = &mut self.steregions[m.0 as usize];
        debug_assert!(s.alive, "match {m:?} broken twice");
        s.alive = false;
        for &r in &s.left_parts {
            self.bound[0][r as usize] = None;
            self.bound_doubts[0][r as usize] = UNBOUND;
            self.bound_time[0][r as usize] = self.now + 1;
        }
        for &r in &s.right_parts {
            self.bound[1][r as usize] = None;
            self.bound_doubts[1][r as usize] = UNBOUND;
            self.bound_time[1][r as usize] = self.now + 1;
        }
        self.now += 1;
        s.neighbor_pairs = Vec::new();
        s.occlusion_excuses = Vec::new();
        s.occlusion_shares = Vec::new();
        s.facings = Vec::new();
        s.points = Vec::new();
        (
            std::mem::take(&mut s.left_parts),
            std::mem::take(&mut s.right_parts),
        )
    }

    /// Whether none of the regions `read` (as [`crate::evaluate::Evaluation::regions_read`]
    /// gives them) changed its binding after time `time`: a contextual doubt found then reads
    /// the same context now.
    pub fn unchanged_since(&self, read: &[u32], time: u64) -> bool {
        read.iter().all(|&x| {
            let (side, region) = crate::evaluate::read_region(x);
            self.bound_time[side_index(side)][region as usize] <= time
        })
    }

    /// Re-evaluates the contextual doubt of `m` in the current context.
    pub fn refresh_total(&mut self, m: MatchId) {
        let total = self.total_now(m);
        self.get_mut(m).total_doubt = total;
    }

    /// The total doubt of `m` in the current context. The context reads other matches' local
    /// doubts, least disparities and points, never their total doubts, so the totals of many
    /// matches may be found at once and then set.
    pub fn total_now(&self, m: MatchId) -> f64 {
        self.total_in(m, self)
    }

    /// Whether the total doubt of `m` in `context` ([`Self::total_in`]) is above `bound`,
    /// found without summing the rest of its contextual doubt once the terms so far pass it.
    pub fn total_in_above(&self, m: MatchId, context: &impl Context, bound: f64) -> bool {
        let local = self.get(m).local_doubt;
        let past = Past {
            local,
            total: bound,
        };
        match self.contextual_within(m, context, &past) {
            None => true,
            Some(contextual) => local + contextual > bound,
        }
    }

    /// The total doubt of `m` in `context` (the current one, or one after a change).
    pub fn total_in(&self, m: MatchId, context: &impl Context) -> f64 {
        let contextual = self.contextual_within(m, context, &Past::NEVER);
        self.get(m).local_doubt + contextual.expect("no bound is passed")
    }

    /// [`contextual_sum_within`] of `m`'s lists in `context`, `None` once past.
    fn contextual_within(&self, m: MatchId, context: &impl Context, past: &Past) -> Option<f64> {
        let s = self.get(m);
        contextual_sum_within(
            &s.neighbor_pairs,
            &s.occlusion_excuses,
            &s.occlusion_shares,
            &s.facings,
            s.minimum_disparity,
            context,
            past,
        )
        .ok()
    }
}

impl Context for SuperNetwork {
    fn match_of(&self, side: Side, region: u32) -> Option<MatchId> {
        self.bound[side_index(side)][region as usize]
    }

    fn local_doubt(&self, m: MatchId) -> f64 {
        self.doubts[m.0 as usize].1
    }

    fn minimum_disparity(&self, m: MatchId) -> u32 {
        self.doubts[m.0 as usize].0
    }

    fn points_on(&self, m: MatchId, line: u32) -> &[FusedPoint] {
        points_on_line(&self.get(m).points, line)
    }

    fn bound_doubts(&self, side: Side, region: u32) -> Option<(u32, f64)> {
        let doubts = self.bound_doubts[side_index(side)][region as usize];
        debug_assert_eq!(
            Some(doubts).filter(|d| d.0 != u32::MAX),
            self.match_of(side, region)
                .map(|m| (self.minimum_disparity(m), self.local_doubt(m)))
        );
        (doubts.0 != u32::MAX).then_some(doubts)
    }
}
