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
    photometric: false,
    // The thesis's evaluator: no limit on the share occluded (its doubts are what is tested).
    most_occluded: 1.0,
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
fn a_match_mostly_occluded_is_impossible_beyond_the_limit() {
    // Five lines in the left image, one of them in the right: four fifths must be occluded,
    // a geometric doubt of 8 (issue 13, `EvaluatorParams::most_occluded`).
    let (l, li) = network(
        Side::Left,
        &[
            "....XXX...",
            "....XXX...",
            "....XXX...",
            "....XXX...",
            "....XXX...",
        ],
        grey,
    );
    let (r, ri) = network(
        Side::Right,
        &[
            "..........",
            "..........",
            "..XXX.....",
            "..........",
            "..........",
        ],
        grey,
    );
    let (lv, rv) = (View::new(&l), View::new(&r));
    let hypothesis = Hypothesis {
        left: &[li[&'X']],
        right: &[ri[&'X']],
    };
    let with = |most_occluded| {
        let params = EvaluatorParams {
            most_occluded,
            ..PARAMS
        };
        evaluate(&lv, &rv, hypothesis, params, &NoContext, Bounds::NONE)
    };
    // The thesis's evaluator makes it possible, at a doubt of 8; so does a limit of 0.8.
    let e = with(1.0).expect("possible without a limit");
    assert!(close(e.local_doubt, 8.0), "{}", e.local_doubt);
    assert!(with(0.8).is_some());
    // Past the limit it is impossible.
    assert!(with(0.75).is_none());
    assert!(with(eyes::DEFAULT_MOST_OCCLUDED - 0.1).is_none());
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

/// The correlation of intensity (III D, "horizontal, west-to-east trends of intensity change
/// within fusible lines should be correlated"): two features of one mean intensity whose
/// pixels run bright to dark in one image and dark to bright in the other are told apart by
/// it, not by the regions' means; the same trend in both images costs nothing.
#[test]
fn the_correlation_of_intensity_sees_opposite_trends() {
    let (mut l, li) = network(Side::Left, &["..XXXX..", "..XXXX.."], grey);
    let (mut r, ri) = network(Side::Right, &[".XXXX...", ".XXXX..."], grey);
    // Ground 200; the feature 45, 55, 65, 75 west to east (mean 60, the region's intensity).
    let ramp = |start: usize, rising: bool| -> Vec<u8> {
        (0..2)
            .flat_map(|_| {
                (0..8usize).map(move |x| match x.checked_sub(start) {
                    Some(k) if k < 4 => {
                        let k = if rising { k } else { 3 - k };
                        45 + 10 * k as u8
                    }
                    _ => 200,
                })
            })
            .collect()
    };
    let parts = |li: &std::collections::HashMap<char, u32>,
                 ri: &std::collections::HashMap<char, u32>| {
        (vec![li[&'X']], vec![ri[&'X']])
    };
    let (lp, rp) = parts(&li, &ri);
    let doubt = |l: &protocol::RegionNetwork, r: &protocol::RegionNetwork, intensity| {
        let params = EvaluatorParams {
            intensity,
            ..PARAMS
        };
        let hypothesis = Hypothesis {
            left: &lp,
            right: &rp,
        };
        evaluate(
            &View::new(l),
            &View::new(r),
            hypothesis,
            params,
            &NoContext,
            Bounds::NONE,
        )
        .unwrap()
        .local_doubt
    };
    use eyes::IntensityComparison::{Correlation, LineByLine};
    l.intensity_image = Some(ramp(2, true));
    r.intensity_image = Some(ramp(1, true));
    assert!(close(doubt(&l, &r, Correlation), 0.0));
    r.intensity_image = Some(ramp(1, false));
    assert!(close(doubt(&l, &r, LineByLine), 0.0));
    // Slopes +10 and −10 per pixel over 4 columns: 20 · 3 / 2 = 30 grey levels at the ends.
    let opposite = doubt(&l, &r, Correlation);
    assert!(close(opposite, 30.0 * 10.0 / 255.0), "{opposite}");
    // Without the images the correlation falls back to the regions' means.
    r.intensity_image = None;
    assert!(close(doubt(&l, &r, Correlation), 0.0));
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

/// A context of one match (region 0 of each image) with given fused points.
struct Neighbour {
    points: Vec<eyes::FusedPoint>,
}

impl Context for Neighbour {
    fn match_of(&self, _: Side, region: u32) -> Option<MatchId> {
        (region == 0).then_some(MatchId(0))
    }
    fn local_doubt(&self, _: MatchId) -> f64 {
        1.0
    }
    fn minimum_disparity(&self, _: MatchId) -> u32 {
        0
    }
    fn points_on(&self, _: MatchId, line: u32) -> &[eyes::FusedPoint] {
        eyes::evaluate::points_on_line(&self.points, line)
    }
}

/// The intermatch smoothness test (III D, contextual): across a cohesive west neighbour, a
/// disparity trend that runs straight costs only the neighbour's local doubt; one that breaks
/// costs more, never more than an unmatched neighbour; a boundary on the image frame joins no
/// trend.
#[test]
fn a_rough_context_is_more_doubtful_than_a_smooth_one() {
    let point = |column_left: u32, disparity: u32, east: bool| eyes::FusedPoint {
        line: 4,
        column_left,
        column_right: column_left - disparity,
        east,
    };
    let pairs = [eyes::NeighborPair {
        left: Some(0),
        right: Some(0),
        doubt_factor: 1.0,
    }];
    // The match's west boundary at column 15 (disparity 3), its east one at 20 (disparity 4).
    let facings = [eyes::evaluate::Facing {
        line: 4,
        east: false,
        column: 15,
        disparity: 3,
        other: Some((20, 4)),
        pair: 0,
        weight: 1.0,
        last_column: 39,
    }];
    let doubt = |points: Vec<eyes::FusedPoint>| {
        eyes::contextual_doubt(&pairs, &[], &[], &facings, 0, &Neighbour { points })
    };
    // The neighbour from column 10 (disparity 2) to 14 (3): deviations 0.2 at 14 and 1/6 at 15,
    // over the trend's 11 columns: 1 + 10 · 0.367 / 11.
    let smooth = doubt(vec![point(10, 2, false), point(14, 3, true)]);
    assert!(
        close(smooth, 1.0 + 10.0 * (0.2 + 1.0 / 6.0) / 11.0),
        "{smooth}"
    );
    // Its far boundary at disparity 7: the trend breaks (0.8 at 14).
    let rough = doubt(vec![point(10, 7, false), point(14, 3, true)]);
    assert!(
        close(rough, 1.0 + 10.0 * (0.8 + 1.0 / 6.0) / 11.0),
        "{rough}"
    );
    // On the image frame (column 0) the far boundary's disparity says nothing: the trend is the
    // near boundary and the match's two, whose deviation at 15 is 1/6 over 7 columns.
    let framed = doubt(vec![
        eyes::FusedPoint {
            column_left: 0,
            column_right: 0,
            ..point(0, 0, false)
        },
        point(14, 3, true),
    ]);
    assert!(close(framed, 1.0 + 10.0 / 6.0 / 7.0), "{framed}");
    // Unmatched, the neighbour is the worst context.
    let alone = eyes::contextual_doubt(&pairs, &[], &[], &facings, 0, &NoContext);
    assert!(close(alone, MAX_DOUBT));
}
