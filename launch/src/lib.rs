//! The launcher's library part: what other tools reuse of it — the Middlebury-style scoring of
//! a run's disparity map (`eval`) and the reading of a recording (`recording`). The process
//! management lives in the `launch` binary.

pub mod eval;
pub mod recording;
