//! iceoryx2 service names of the pipeline (DESIGN.md, IPC).
//!
//! A `prefix` lets two pipelines run side by side on one machine without crosstalk; the
//! empty prefix gives the canonical names.

use crate::Side;

/// The service on which an eye publishes its [`crate::RegionNetwork`].
pub fn network(prefix: &str, side: Side) -> String {
    match side {
        Side::Left => format!("{prefix}stereopsis/left/network"),
        Side::Right => format!("{prefix}stereopsis/right/network"),
    }
}

/// The event service that wakes the subscribers of [`network`].
pub fn network_event(prefix: &str, side: Side) -> String {
    format!("{}/event", network(prefix, side))
}

/// The service on which `eyes` publishes its fusion.
pub fn fusion(prefix: &str) -> String {
    format!("{prefix}stereopsis/fusion")
}

/// The service on which `build3d` publishes its mesh.
pub fn mesh(prefix: &str) -> String {
    format!("{prefix}stereopsis/mesh")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn canonical_names_match_the_design() {
        assert_eq!(network("", Side::Left), "stereopsis/left/network");
        assert_eq!(network("", Side::Right), "stereopsis/right/network");
        assert_eq!(fusion(""), "stereopsis/fusion");
        assert_eq!(mesh(""), "stereopsis/mesh");
        assert_eq!(network("t1/", Side::Left), "t1/stereopsis/left/network");
    }
}
