//! Issue 13, item 4: coarse-to-fine fusion, "from known to unknown" (III E). III E runs in full
//! on the coarsest level of a pyramid of block-averaged networks; each finer level is fused
//! by III E again, every region's opposing regions narrowed to the disparities the level above
//! gives where it covers the region ([`crate::prior`]); regions it left unfused search the full
//! range.

use crate::control::{fuse_with_prior, Fusion, FusionError, FusionParams, FusionStats};
use crate::prior::Prior;
use crate::view::View;

/// The window added to each side of a region's known disparities at a finer level, in that
/// level's pixels (measured: ARCHITECTURE.md, "Seeing right").
pub const DEFAULT_WINDOW: u32 = 2;

/// Fuses the pyramid `levels` (left and right views, coarsest first, each level's block factor
/// a multiple of the next one's, as the networks' `params.block` say) and returns the finest
/// level's fusion, its stats the sum over the levels. `params.max_disparity` is in the finest
/// level's pixels; each coarser level fuses up to that range divided by its factor, rounded up.
/// `prior` (the previous frame's fusion, say), at the coarsest level's size, narrows that level.
/// `levels` must not be empty (the eyes process calls it with at least the finest level).
pub fn fuse_levels(
    levels: &[(&View, &View)],
    params: FusionParams,
    window: u32,
    prior: Option<&Prior>,
) -> Result<Fusion, FusionError> {
    let block = |v: &View| v.network.params.block.max(1);
    let finest = block(levels.last().expect("a level").0);
    let mut stats = FusionStats::default();
    let mut above: Option<(Fusion, &View, &View)> = None;
    for &(left, right) in levels {
        // (Decoded networks' pyramids are checked to be coarser multiples; a caller's levels out
        // of order fuse as if finest.)
        let factor = (block(left) / finest).max(1);
        let level_params = FusionParams {
            max_disparity: params.max_disparity.div_ceil(factor),
            ..params
        };
        let known = match &above {
            Some((fusion, l, r)) => {
                let coarse = Prior::of_fusion(fusion, l, r, 0);
                let f = (block(l) / block(left)).max(1);
                Some(coarse.refined(f, left.width(), left.height(), window))
            }
            None => prior.cloned(),
        };
        let start = std::time::Instant::now();
        let fusion = fuse_with_prior(left, right, level_params, known.as_ref())?;
        let s = fusion.stats;
        tracing::debug!(
            block = block(left),
            regions_left = left.network.regions.len(),
            regions_right = right.network.regions.len(),
            ms = start.elapsed().as_secs_f64() * 1e3,
            evaluations = s.evaluations,
            growth_evaluations = s.growth_evaluations,
            made = s.made,
            broken = s.broken,
            "level fused"
        );
        stats.evaluations += s.evaluations;
        stats.remembered += s.remembered;
        stats.growth_evaluations += s.growth_evaluations;
        stats.made += s.made;
        stats.broken += s.broken;
        stats.grown += s.grown;
        stats.random_choices += s.random_choices;
        stats.passes += s.passes;
        above = Some((fusion, left, right));
    }
    let (mut fusion, ..) = above.expect("a level");
    fusion.stats = stats;
    Ok(fusion)
}
