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

/// Issue 13 (session 26): at full size III E changed its mind back and forth, the same matches
/// broken and grown back dozens of times, and full-size Cones did not halt within an hour. The
/// hysteresis of breaking (`eyes::control::FREE_RELEASES`, `FusionParams::hysteresis`) bounds
/// how often a region is freed. On the 160×133 centre of full-size Teddy (levels 8, 4, 2 and 1,
/// maximum disparity 64) the thesis's breaking made 20 598 changes for its 1 728 regions, 11.9
/// each; with the hysteresis 11 803, 6.8 each, and the points as close to the truth (79.7 and
/// 79.5 % within 1 px, `fuse_pair`).
#[test]
fn a_full_size_window_of_teddy_settles_without_cycling() {
    let full = |name: &str| {
        let image = image::open(tests::data(&format!("middlebury2003/teddy/{name}")))
            .unwrap()
            .into_luma8();
        let (w, h) = (160, 133);
        let (x, y) = ((image.width() - w) / 2, (image.height() - h) / 2);
        image::imageops::crop_imm(&image, x, y, w, h).to_image()
    };
    let (left, right) = (full("im2.png"), full("im6.png"));
    let pyramid = |image: &image::GrayImage, side: Side| -> Vec<protocol::RegionNetwork> {
        [8, 4, 2, 1]
            .iter()
            .map(|&k| tests::network_of_image(image, side, k))
            .collect()
    };
    let (ln, rn) = (pyramid(&left, Side::Left), pyramid(&right, Side::Right));
    let lv: Vec<eyes::View> = ln.iter().map(eyes::View::new).collect();
    let rv: Vec<eyes::View> = rn.iter().map(eyes::View::new).collect();
    let levels: Vec<(&eyes::View, &eyes::View)> = lv.iter().zip(&rv).collect();
    let fusion = eyes::coarse_to_fine::fuse_levels(
        &levels,
        eyes::FusionParams::defaults(64),
        eyes::coarse_to_fine::DEFAULT_WINDOW,
        None,
    )
    .unwrap();
    let regions = (ln[3].regions.len() + rn[3].regions.len()) as u64;
    // The changes of every level, the coarser ones included.
    let changes = fusion.stats.made + fusion.stats.broken;
    let unfused = (fusion.unfused_left.len() + fusion.unfused_right.len()) as u64;
    eprintln!(
        "{} steregions, {unfused} of {regions} regions unfused, {changes} changes",
        fusion.steregions.len()
    );
    assert!(
        changes < 9 * regions,
        "{changes} changes for {regions} regions"
    );
    assert!(4 * unfused < regions, "{unfused} of {regions} unfused");
}
