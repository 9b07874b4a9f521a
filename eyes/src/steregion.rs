//! Thesis III D, "The match's data structure": STEREGION, and the NEEDS of III E.

use crate::evaluate::{Evaluation, Facing, FusedPoint, NeighborPair, OcclusionExcuse};

/// NEEDS (III E): a match's need to grow.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Needs {
    /// Just made or expanded: growth not yet tried.
    Unknown,
    /// An expansion lowered local doubt but failed another condition: worth trying again when
    /// the context changes.
    Exists,
    /// No expansion lowers its local doubt, and no change of context can alter that.
    Needless,
}

/// STEREGION: one match of regions of the left image to regions of the right.
#[derive(Debug, Clone, PartialEq)]
pub struct Steregion {
    /// Ascending region identifiers.
    pub left_parts: Vec<u32>,
    pub right_parts: Vec<u32>,
    pub local_doubt: f64,
    /// Changes with the context.
    pub total_doubt: f64,
    pub minimum_disparity: u32,
    pub neighbor_pairs: Vec<NeighborPair>,
    pub occlusion_excuses: Vec<OcclusionExcuse>,
    /// Each search for occluders: its excuse (index) and share (see [`Evaluation`]).
    pub occlusion_shares: Vec<(u32, f64)>,
    /// Where the boundary faces a neighbour pair (the smoothness test; empty when it is off).
    pub facings: Vec<Facing>,
    pub needs: Needs,
    /// The fused boundary points, by line then west to east.
    pub points: Vec<FusedPoint>,
    /// False once broken (identifiers are never reused, so the history stays deterministic);
    /// a broken match's parts and lists are emptied ([`crate::state::SuperNetwork::break_match`]).
    pub alive: bool,
}

impl Steregion {
    pub fn new(left_parts: Vec<u32>, right_parts: Vec<u32>, evaluation: Evaluation) -> Self {
        Steregion {
            left_parts,
            right_parts,
            local_doubt: evaluation.local_doubt,
            total_doubt: evaluation.total_doubt,
            minimum_disparity: evaluation.minimum_disparity,
            neighbor_pairs: evaluation.neighbor_pairs,
            occlusion_excuses: evaluation.occlusion_excuses,
            occlusion_shares: evaluation.occlusion_shares,
            facings: evaluation.facings,
            needs: Needs::Unknown,
            points: evaluation.points,
            alive: true,
        }
    }
}
