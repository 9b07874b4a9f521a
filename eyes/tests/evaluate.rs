//! The match evaluator (III D) on hand-built networks.

use eyes::evaluate::NoContext;
use eyes::{evaluate, Bounds, Context, EvaluatorParams, Hypothesis, MatchId, View, MAX_DOUBT};
mod common;
use common::network;
use protocol::*;
use std::collections::HashMap;

fn grey(c: char) -> f32 {
    match c {
        '.' => 200.0,
        'X' => 60.0,
        'Y' => 120.0,
        _ => 90.0,
    }
}

const PARAMS: EvaluatorParams = EvaluatorParams {
    max_disparity: 6,
    intensity: eyes::IntensityComparison::LineByLine,
    smoothness: false,
};

/// A context in which some regions are bound to matches.
struct Fixed {
    bound: HashMap<(bool, u32), MatchId>,
    local: HashMap<MatchId, (f64, u32)>,
}

impl Context for Fixed {
    fn match_of(&self, side: Side, region: u32) -> Option<MatchId> {
        self.bound.get(&(side == Side::Left, region)).copied()
    }
    fn local_doubt(&self, m: MatchId) -> f64 {
        self.local[&m].0
    }
    fn minimum_disparity(&self, m: MatchId) -> u32 {
        self.local[&m].1
    }
}

/// The evaluation of a match with nothing else matched and no bounds.
fn alone(left: &View, right: &View, parts: Hypothesis) -> Option<eyes::Evaluation> {
    evaluate(left, right, parts, PARAMS, &NoContext, Bounds::NONE)
}

fn close(a: f64, b: f64) -> bool {
    (a - b).abs() < 1e-9
}

#[test]
fn an_identical_shifted_feature_has_no_local_doubt_and_a_skeptical_context() {
    let (l, li) = network(
        Side::Left,
        &[
            "..........",
            "....XXX...",
            "....XXX...",
            "....XXX...",
            "..........",
        ],
        grey,
    );
    let (r, ri) = network(
        Side::Right,
        &[
            "..........",
            "..XXX.....",
            "..XXX.....",
            "..XXX.....",
            "..........",
        ],
        grey,
    );
    let (lv, rv) = (View::new(&l), View::new(&r));
    let e = alone(
        &lv,
        &rv,
        Hypothesis {
            left: &[li[&'X']],
            right: &[ri[&'X']],
        },
    )
    .expect("possible");
    assert!(close(e.local_doubt, 0.0), "{e:?}");
    assert_eq!(e.minimum_disparity, 2);
    assert_eq!(e.height, 3);
    assert_eq!(e.points.len(), 6, "a west and an east point on each line");
    let point = |p: &eyes::FusedPoint| (p.line, p.column_left, p.column_right, p.east);
    assert_eq!(point(&e.points[0]), (1, 4, 2, false));
    assert_eq!(point(&e.points[1]), (1, 6, 4, true));
    // The ground faces the match on both sides of every line, in both images: one pair,
    // the whole boundary. Nothing is matched: the context is as bad as can be.
    assert_eq!(e.neighbor_pairs.len(), 1);
    assert!(close(e.neighbor_pairs[0].doubt_factor, 1.0));
    assert!(close(e.contextual_doubt, MAX_DOUBT));
    assert!(e.occlusion_excuses.is_empty());
}

#[test]
fn a_line_missing_in_one_image_must_be_occluded() {
    let (l, li) = network(
        Side::Left,
        &["....XXX...", "....XXX...", "....XXX...", "....XXX..."],
        grey,
    );
    let (r, ri) = network(
        Side::Right,
        &["..........", "..XXX.....", "..XXX.....", "..XXX....."],
        grey,
    );
    let e = alone(
        &View::new(&l),
        &View::new(&r),
        Hypothesis {
            left: &[li[&'X']],
            right: &[ri[&'X']],
        },
    )
    .unwrap();
    // H = 4: the first line is exclusively virtual in the right image, 10/H of doubt.
    assert_eq!(e.height, 4);
    assert!(close(e.local_doubt, 2.5), "{}", e.local_doubt);
    assert_eq!(e.occlusion_excuses.len(), 1);
    assert_eq!(e.occlusion_excuses[0].side, Side::Right);
    assert!(close(e.occlusion_excuses[0].doubt_factor, 0.25));
}

#[test]
fn edges_out_of_range_are_widened_and_need_an_excuse() {
    // Widths may differ within the range of disparity: no doubt.
    let (l, li) = network(
        Side::Left,
        &["...XXX....", "...XXX....", "...XXX...."],
        grey,
    );
    let (r, ri) = network(
        Side::Right,
        &["..YXXX....", "..YXXX....", "..YXXX...."],
        grey,
    );
    let parts = Hypothesis {
        left: &[li[&'X']],
        right: &[ri[&'X']],
    };
    let e = alone(&View::new(&l), &View::new(&r), parts).unwrap();
    assert!(close(e.local_doubt, 0.0), "exact shapes: {}", e.local_doubt);
    // A right X that begins east of the left one: disparity −1 on the west, impossible for a
    // surface seen by both cameras, so the right line is widened west to meet the left one.
    let (r2, ri2) = network(
        Side::Right,
        &["....XX....", "....XX....", "....XX...."],
        grey,
    );
    let parts = Hypothesis {
        left: &[li[&'X']],
        right: &[ri2[&'X']],
    };
    let e = alone(&View::new(&l), &View::new(&r2), parts).unwrap();
    // One exclusively virtual pixel of three in every right line: 1/3 of each line's 10/H.
    assert!(close(e.local_doubt, 10.0 / 3.0), "{}", e.local_doubt);
    let excuse = &e.occlusion_excuses[0];
    assert_eq!(excuse.side, Side::Right);
    assert_eq!(excuse.occluders, vec![ri2[&'.']]);
    assert!(
        close(excuse.doubt_factor, 0.5),
        "the west side of every line"
    );
    assert_eq!(e.points.len(), 3, "only the east boundaries are fusible");
    assert!(e
        .points
        .iter()
        .all(|p| p.east && p.column_left == 5 && p.column_right == 5));
}

#[test]
fn a_match_against_the_geometry_is_impossible() {
    // In the right image the feature is east of where it is in the left: negative disparity.
    let (l, li) = network(Side::Left, &["XXX.......", "XXX......."], grey);
    let (r, ri) = network(Side::Right, &["......XXX.", "......XXX."], grey);
    let none = alone(
        &View::new(&l),
        &View::new(&r),
        Hypothesis {
            left: &[li[&'X']],
            right: &[ri[&'X']],
        },
    );
    assert!(none.is_none());
}

#[test]
fn intensity_differences_are_doubtful() {
    let (l, li) = network(Side::Left, &["..XX..", "..XX.."], grey);
    let (r, ri) = network(Side::Right, &[".YY...", ".YY..."], grey);
    let e = alone(
        &View::new(&l),
        &View::new(&r),
        Hypothesis {
            left: &[li[&'X']],
            right: &[ri[&'Y']],
        },
    )
    .unwrap();
    // No arrows: INT_DIF alone, |60 − 120| · 10 / 255.
    assert!(
        close(e.local_doubt, 60.0 * 10.0 / 255.0),
        "{}",
        e.local_doubt
    );
}

#[test]
fn bounds_stop_a_losing_evaluation() {
    let (l, li) = network(Side::Left, &["..XX..", "..XX.."], grey);
    let (r, ri) = network(Side::Right, &[".YY...", ".YY..."], grey);
    let parts = Hypothesis {
        left: &[li[&'X']],
        right: &[ri[&'Y']],
    };
    let (lv, rv) = (View::new(&l), View::new(&r));
    assert!(evaluate(
        &lv,
        &rv,
        parts,
        PARAMS,
        &NoContext,
        Bounds {
            local: 1.0,
            total: f64::INFINITY
        }
    )
    .is_none());
    assert!(evaluate(
        &lv,
        &rv,
        parts,
        PARAMS,
        &NoContext,
        Bounds {
            local: 10.0,
            total: 5.0
        }
    )
    .is_none());
    assert!(evaluate(
        &lv,
        &rv,
        parts,
        PARAMS,
        &NoContext,
        Bounds {
            local: 10.0,
            total: 20.0
        }
    )
    .is_some());
}

#[test]
fn cohesive_neighbours_lower_contextual_doubt() {
    // Two features side by side; when the west one is matched, the east one's west side is
    // cohesive with it.
    let rows_l = ["........", ".AABB...", ".AABB...", "........"];
    let rows_r = ["........", "AABB....", "AABB....", "........"];
    let (l, li) = network(Side::Left, &rows_l, grey);
    let (r, ri) = network(Side::Right, &rows_r, grey);
    let (lv, rv) = (View::new(&l), View::new(&r));
    let b = Hypothesis {
        left: &[li[&'B']],
        right: &[ri[&'B']],
    };
    let alone = alone(&lv, &rv, b).unwrap();
    assert!(close(alone.contextual_doubt, MAX_DOUBT));
    let m = MatchId(0);
    let context = Fixed {
        bound: [((true, li[&'A']), m), ((false, ri[&'A']), m)]
            .into_iter()
            .collect(),
        local: [(m, (1.0, 1))].into_iter().collect(),
    };
    let with_a = evaluate(&lv, &rv, b, PARAMS, &context, Bounds::NONE).unwrap();
    // West half of the boundary: A's local doubt 1.0; east half: the unmatched ground, 10.
    assert!(
        close(with_a.contextual_doubt, 0.5 * 1.0 + 0.5 * 10.0),
        "{}",
        with_a.contextual_doubt
    );
}

#[test]
fn a_closer_occluder_excuses_a_missing_line() {
    // X's bottom line is hidden in the right image by S, which is matched closer (disparity 3).
    let (l, li) = network(
        Side::Left,
        &["....XX....", "....XX....", "....XX....", ".........."],
        grey,
    );
    let (r, ri) = network(
        Side::Right,
        &["...XX.....", "...XX.....", ".SSSSS....", ".........."],
        grey,
    );
    let (lv, rv) = (View::new(&l), View::new(&r));
    let x = Hypothesis {
        left: &[li[&'X']],
        right: &[ri[&'X']],
    };
    let unexcused = alone(&lv, &rv, x).unwrap();
    let m = MatchId(7);
    let near = Fixed {
        bound: [((false, ri[&'S']), m)].into_iter().collect(),
        local: [(m, (2.0, 3))].into_iter().collect(),
    };
    let far = Fixed {
        bound: [((false, ri[&'S']), m)].into_iter().collect(),
        local: [(m, (2.0, 0))].into_iter().collect(),
    };
    let excused = evaluate(&lv, &rv, x, PARAMS, &near, Bounds::NONE).unwrap();
    let not_closer = evaluate(&lv, &rv, x, PARAMS, &far, Bounds::NONE).unwrap();
    assert!(excused.contextual_doubt < unexcused.contextual_doubt);
    assert!(close(
        unexcused.contextual_doubt - excused.contextual_doubt,
        (10.0 - 2.0) / 3.0
    ));
    assert!(
        close(not_closer.contextual_doubt, unexcused.contextual_doubt),
        "an occluder behind is no excuse"
    );
}

#[test]
fn a_rough_disparity_is_more_doubtful_than_a_smooth_one() {
    let (l, li) = network(
        Side::Left,
        &[
            "...XXX....",
            "...XXX....",
            "...XXX....",
            "...XXX....",
            "...XXX....",
        ],
        grey,
    );
    let (smooth, si) = network(
        Side::Right,
        &[
            "..XXX.....",
            "..XXX.....",
            "..XXX.....",
            "..XXX.....",
            "..XXX.....",
        ],
        grey,
    );
    let (rough, ri) = network(
        Side::Right,
        &[
            "..XXX.....",
            "XXX.......",
            "..XXX.....",
            "XXX.......",
            "..XXX.....",
        ],
        grey,
    );
    let lv = View::new(&l);
    let a = alone(
        &lv,
        &View::new(&smooth),
        Hypothesis {
            left: &[li[&'X']],
            right: &[si[&'X']],
        },
    )
    .unwrap();
    let b = alone(
        &lv,
        &View::new(&rough),
        Hypothesis {
            left: &[li[&'X']],
            right: &[ri[&'X']],
        },
    )
    .unwrap();
    assert!(close(a.local_doubt, 0.0));
    assert!(b.local_doubt > 1.0, "{}", b.local_doubt);
}

#[test]
fn a_one_to_two_match_splices_the_gap() {
    // Fragmentation: one feature on the left is two on the right, with a one-pixel gap.
    let (l, li) = network(Side::Left, &["...XXXXX..", "...XXXXX.."], grey);
    let (r, ri) = network(Side::Right, &[".XX.XX....", ".XXYXX...."], |c| {
        if c == 'Y' {
            60.0
        } else {
            grey(c)
        }
    });
    let lv = View::new(&l);
    let rv = View::new(&r);
    let whole = alone(
        &lv,
        &rv,
        Hypothesis {
            left: &[li[&'X']],
            right: &[ri[&'X']],
        },
    )
    .unwrap();
    let with_y = alone(
        &lv,
        &rv,
        Hypothesis {
            left: &[li[&'X']],
            right: &[ri[&'X'], ri[&'Y']],
        },
    )
    .unwrap();
    // The gap in line 0 is virtually spliced (1 pixel of 5); adding Y closes line 1's gap.
    assert!(
        with_y.local_doubt < whole.local_doubt,
        "{} vs {}",
        with_y.local_doubt,
        whole.local_doubt
    );
    assert!(
        close(with_y.local_doubt, 0.5 * (1.0 / 5.0) * 10.0),
        "{}",
        with_y.local_doubt
    );
}
