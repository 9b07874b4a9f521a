//! III E, "It halts": fusion terminates on thousands of random network pairs, and what it
//! leaves is a consistent super-network.

mod common;
use common::network;
use eyes::{fuse, FusionParams, IntensityComparison, View};
use proptest::prelude::*;
use protocol::Side;

fn picture(width: usize, height: usize, cells: &[u8]) -> Vec<String> {
    (0..height)
        .map(|y| {
            (0..width)
                .map(|x| (b'a' + cells[y * width + x]) as char)
                .collect()
        })
        .collect()
}

fn pictures() -> impl Strategy<Value = (Vec<String>, Vec<String>, u32, u64)> {
    (3usize..14, 2usize..7, 1u8..6)
        .prop_flat_map(|(w, h, labels)| {
            (
                proptest::collection::vec(0..labels, w * h),
                proptest::collection::vec(0..labels, w * h),
                Just((w, h)),
                0u32..8,
                any::<u64>(),
            )
        })
        .prop_map(|(l, r, (w, h), d, seed)| (picture(w, h, &l), picture(w, h, &r), d, seed))
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 3000, ..ProptestConfig::default() })]

    #[test]
    fn fusion_halts_with_a_consistent_super_network((left, right, max_disparity, seed) in pictures()) {
        let shade = |c: char| 20.0 + 37.0 * (c as u32 - 'a' as u32) as f32;
        let l_refs: Vec<&str> = left.iter().map(String::as_str).collect();
        let r_refs: Vec<&str> = right.iter().map(String::as_str).collect();
        let (l, _) = network(Side::Left, &l_refs, shade);
        let (r, _) = network(Side::Right, &r_refs, shade);
        // (The scan that goes on after a change, as a stream's frames are fused, with the
        // first: it halts alike.)
        for (intensity, smoothness, resume_scan) in [(IntensityComparison::LineByLine, true, false), (IntensityComparison::AreaToArea, false, false), (IntensityComparison::LineByLine, true, true)] {
            let fusion = fuse(&View::new(&l), &View::new(&r), FusionParams { max_disparity, seed, intensity, smoothness, photometric: false, carried_growth: eyes::DEFAULT_CARRIED_GROWTH, lazy_growth: eyes::DEFAULT_LAZY_GROWTH, hysteresis: eyes::DEFAULT_HYSTERESIS, most_occluded: eyes::DEFAULT_MOST_OCCLUDED, tolerated_disorder: eyes::DEFAULT_TOLERATED_DISORDER, resume_scan, stop_after: None })
                .map_err(|e| TestCaseError::fail(e.to_string()))?;
            // Every region is in at most one steregion, and unfused exactly when in none.
            let mut seen = [vec![false; l.regions.len()], vec![false; r.regions.len()]];
            for s in &fusion.steregions {
                prop_assert!(!s.left_parts.is_empty() && !s.right_parts.is_empty());
                for (k, parts) in [(0, &s.left_parts), (1, &s.right_parts)] {
                    for &p in parts.iter() {
                        prop_assert!(!seen[k][p as usize], "region in two steregions");
                        seen[k][p as usize] = true;
                    }
                }
                prop_assert!(s.local_doubt >= 0.0 && s.local_doubt <= 10.0);
                prop_assert!(s.total_doubt >= s.local_doubt - 1e-9 && s.total_doubt <= 20.0 + 1e-9);
                prop_assert!(s.minimum_disparity <= max_disparity);
            }
            for &u in &fusion.unfused_left {
                prop_assert!(!seen[0][u as usize]);
            }
            for &u in &fusion.unfused_right {
                prop_assert!(!seen[1][u as usize]);
            }
            prop_assert_eq!(fusion.unfused_left.len() + seen[0].iter().filter(|&&b| b).count(), l.regions.len());
        }
    }
}
