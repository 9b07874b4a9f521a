//! III E's halting, on a real window that once cycled: frame 7 of the sliding-window Cones movie
//! (400×340 at x = 14, y = 7, grey as Pillow makes it; block 4, maximum disparity 16) made
//! 200 000 changes without halting before growth's free absorptions were bounded
//! (`eyes::FREE_ABSORPTIONS`). It must halt, with most of its regions matched.

use protocol::Side;
use tests::{data, fuse_networks, network_of};

#[test]
fn a_window_of_cones_that_cycled_now_halts() {
    let window = |side: &str| data(&format!("regressions/cones_400x340_at_14_7_{side}.png"));
    let ln = network_of(&window("left"), Side::Left, 4);
    let rn = network_of(&window("right"), Side::Right, 4);
    // `fuse_networks` panics when the progress guard trips.
    let fusion = fuse_networks(&ln, &rn, 16, eyes::DEFAULT_SMOOTHNESS);
    let regions = ln.regions.len() + rn.regions.len();
    let unfused = fusion.unfused_left.len() + fusion.unfused_right.len();
    let changes = fusion.stats.made + fusion.stats.broken;
    eprintln!(
        "{} steregions, {unfused} of {regions} regions unfused, {changes} changes",
        fusion.steregions.len()
    );
    assert!(changes < 20 * regions as u64, "{changes} changes");
    assert!(2 * unfused < regions, "{unfused} of {regions} unfused");
}
