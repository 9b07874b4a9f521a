//! Issue 3: a random-dot stereogram (a square raised over a background) is fused, with at
//! least 90 % of its non-occluded pixels within 1 px of the true disparity — what the thesis's
//! own implementation could not do (it lacked the *nearest* relation). Three textures, two
//! densities, so that the floor is not a property of one image.

use tests::rds::{fuse_and_score, Stereogram};

#[test]
fn random_dot_stereograms_are_fused() {
    for (size, density, seed) in [(64, 50, 1), (64, 50, 2), (72, 35, 3)] {
        let ((dense, good), ..) = fuse_and_score(&Stereogram::new(size, density, seed));
        assert!(
            good >= 0.90,
            "seed {seed}: {:.1} % within 1 px ({:.1} % with a disparity)",
            100.0 * good,
            100.0 * dense
        );
    }
}
