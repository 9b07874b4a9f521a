//! EYES, thesis chapter III, as a library: fusing the spatial networks of a stereo pair into
//! a super-network of stereo regions. No I/O, no IPC; it knows the networks only through
//! `protocol` (it never imports `features`).
//!
//! Built so far: [`view`] (an image of the pair as EYES scans it, line by line) and
//! [`evaluate`] (III D, the match evaluator: local and contextual doubt). The control
//! structure of III E (unfused list, active list, growth, unsettling) is the next piece.

pub mod evaluate;
pub mod view;

pub use evaluate::{
    contextual_doubt, evaluate, Bounds, Context, Evaluation, EvaluatorParams, FusedLine,
    Hypothesis, MatchId, NeighborPair, OcclusionExcuse, MAX_DOUBT,
};
pub use view::View;
