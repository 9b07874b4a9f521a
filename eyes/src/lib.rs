//! EYES, thesis chapter III, as a library: fusing the spatial networks of a stereo pair into
//! a super-network of stereo regions. No I/O, no IPC; it knows the networks only through
//! `protocol` (it never imports `features`).
//!
//! Modules: [`view`] (an image of the pair as EYES scans it, line by line), [`evaluate`](mod@evaluate) (III D,
//! the match evaluator), [`steregion`] (STEREGION, NEEDS), [`state`] (the super-network, the
//! clock *now*), [`unfused`] (the unfused list) and [`control`] (III E: find, unsettle, grow);
//! [`memo`] and [`heap`] serve its speed.

pub mod coarse_to_fine;
pub mod control;
pub mod evaluate;
pub mod heap;
pub mod hot_start;
pub mod memo;
mod message;
pub mod pairing;
pub mod plot;
pub mod pool;
pub mod prior;
pub mod state;
pub mod steregion;
pub mod subpixel;
pub mod unfused;
pub mod view;

pub use control::{
    fuse, fuse_with_prior, Fusion, FusionError, FusionParams, FusionStats, DEFAULT_CARRIED_GROWTH,
    DEFAULT_HYSTERESIS, DEFAULT_INTENSITY, DEFAULT_LAZY_GROWTH, DEFAULT_MOST_OCCLUDED,
    DEFAULT_PHOTOMETRIC, DEFAULT_SMOOTHNESS, DEFAULT_TOLERATED_DISORDER,
};
pub use evaluate::{
    contextual_doubt, evaluate, Bounds, Context, Evaluation, EvaluatorParams, FusedPoint,
    Hypothesis, IntensityComparison, MatchId, NeighborPair, OcclusionExcuse, MAX_DOUBT,
};
pub use steregion::{Needs, Steregion};
pub use view::View;
