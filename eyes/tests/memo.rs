//! The memo (III E support) answers exactly as the evaluator: random hypotheses over random
//! pictures, asked again and again under random bounds and contexts, in random order.

mod common;
use common::network;
use eyes::memo::Memo;
use eyes::{evaluate, Bounds, Context, EvaluatorParams, Hypothesis, MatchId, View};
use proptest::prelude::*;
use protocol::Side;

/// A context binding each region `r` to match `r % matches` (or to none when `matches` is 0).
struct Striped {
    matches: u32,
    doubt: f64,
    points: Vec<eyes::FusedPoint>,
}

impl Context for Striped {
    fn match_of(&self, side: Side, region: u32) -> Option<MatchId> {
        let offset = if side == Side::Left { 0 } else { 1 };
        (self.matches > 0).then(|| MatchId((region + offset) % self.matches))
    }
    fn local_doubt(&self, m: MatchId) -> f64 {
        self.doubt * (1 + m.0 % 3) as f64 / 3.0
    }
    fn minimum_disparity(&self, m: MatchId) -> u32 {
        m.0 % 4
    }
    fn points_on(&self, _: MatchId, line: u32) -> &[eyes::FusedPoint] {
        eyes::evaluate::points_on_line(&self.points, line)
    }
}

fn picture(width: usize, cells: &[u8]) -> Vec<String> {
    cells
        .chunks(width)
        .map(|row| row.iter().map(|&c| (b'a' + c) as char).collect())
        .collect()
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 300, ..ProptestConfig::default() })]

    #[test]
    fn the_memo_answers_as_the_evaluator(
        (w, left, right) in (4usize..12, 2usize..6).prop_flat_map(|(w, h)| (
            Just(w),
            proptest::collection::vec(0u8..5, w * h),
            proptest::collection::vec(0u8..5, w * h),
        )),
        queries in proptest::collection::vec(
            (proptest::collection::vec(0u32..5, 1..3), proptest::collection::vec(0u32..5, 1..3),
             prop_oneof![Just(f64::INFINITY), 0.0f64..3.0, 0.0f64..11.0],
             prop_oneof![Just(f64::INFINITY), 0.0f64..6.0, 0.0f64..21.0],
             0u32..5, 0.0f64..10.0),
            1..60),
        max_disparity in 0u32..6,
        smoothness in any::<bool>(),
        tiny in any::<bool>(),
    ) {
        let shade = |c: char| 20.0 + 41.0 * (c as u32 - 'a' as u32) as f32;
        let rows = |cells: &[u8]| picture(w, cells);
        let (l_rows, r_rows) = (rows(&left), rows(&right));
        let l_refs: Vec<&str> = l_rows.iter().map(String::as_str).collect();
        let r_refs: Vec<&str> = r_rows.iter().map(String::as_str).collect();
        let (l, _) = network(Side::Left, &l_refs, shade);
        let (r, _) = network(Side::Right, &r_refs, shade);
        let (lv, rv) = (View::new(&l), View::new(&r));
        let params = EvaluatorParams { max_disparity, intensity: eyes::IntensityComparison::LineByLine, smoothness, photometric: false, most_occluded: eyes::DEFAULT_MOST_OCCLUDED };
        // A budget of a few entries makes the memo forget again and again.
        let mut memo = if tiny { Memo::with_budget(2_000) } else { Memo::default() };
        for (lp, rp, local, total, matches, doubt) in queries {
            let parts = |p: Vec<u32>, n: usize| {
                let mut p: Vec<u32> = p.into_iter().map(|q| q % n as u32).collect();
                p.sort_unstable();
                p.dedup();
                p
            };
            let (lp, rp) = (parts(lp, l.regions.len()), parts(rp, r.regions.len()));
            let hypothesis = Hypothesis { left: &lp, right: &rp };
            let bounds = Bounds { local, total };
            // Every match has a boundary point in every other column of every line.
            let points = (0..6u32)
                .flat_map(|line| (0..w as u32).step_by(2).map(move |x| eyes::FusedPoint {
                    line,
                    column_left: x,
                    column_right: x.saturating_sub(line % 3),
                    east: x % 4 == 2,
                }))
                .collect();
            let context = Striped { matches, doubt, points };
            let expected = evaluate(&lv, &rv, hypothesis, params, &context, bounds);
            let remembered = memo
                .evaluate(&lv, &rv, hypothesis, params, &context, bounds)
                .map(eyes::evaluate::Evaluated::into_evaluation);
            prop_assert_eq!(remembered, expected);
        }
    }
}
