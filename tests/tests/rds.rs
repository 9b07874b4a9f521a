//! Issue 3: a random-dot stereogram (a square raised over a background) is fused, with at
//! least 90 % of its non-occluded pixels within 1 px of the true disparity — what the thesis's
//! own implementation could not do (it lacked the *nearest* relation). Three textures, two
//! densities, so that the floor is not a property of one image.

use eyes::{fuse, FusionParams, IntensityComparison, View};
use protocol::Side;
use tests::rds::{disparity_of, Stereogram};

#[test]
fn random_dot_stereograms_are_fused() {
    for (size, density, seed) in [(64, 50, 1), (64, 50, 2), (72, 35, 3)] {
        let sg = Stereogram::new(size, density, seed);
        let params = features::default_params();
        let ln = features::extract(&sg.left, Side::Left, 0, &params).network;
        let rn = features::extract(&sg.right, Side::Right, 0, &params).network;
        let fusion = fuse(
            &View::new(&ln),
            &View::new(&rn),
            FusionParams {
                max_disparity: 10,
                seed: 1,
                intensity: IntensityComparison::LineByLine,
                stop_after: None,
            },
        )
        .expect("fusion halts");
        let (dense, good) = sg.score(&disparity_of(&fusion, &ln));
        assert!(
            good >= 0.90,
            "seed {seed}: {:.1} % within 1 px ({:.1} % with a disparity)",
            100.0 * good,
            100.0 * dense
        );
    }
}
