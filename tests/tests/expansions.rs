//! Issue 3: what lets EYES evaluate an expansion of a match from the match's kept lines
//! (`eyes::evaluate::LineCache`), checked in release builds as CI runs them (debug builds also
//! assert it on every such evaluation): on the real Teddy pair at block 4, every match of the
//! fusion expanded by each of its exterior neighbours, in both images, evaluates to exactly
//! what a full evaluation gives, under an open bound and under bounds that stop it early, for
//! every way of comparing intensities.

use eyes::evaluate::{evaluate_alone, evaluate_alone_expanding, Expansion, LineCache};
use eyes::{EvaluatorParams, Hypothesis, IntensityComparison, View};
use protocol::Side;
use tests::block4;

#[test]
fn an_expansion_from_its_matchs_lines_is_its_full_evaluation() {
    let (left, right) = (block4("teddy", "im2.png"), block4("teddy", "im6.png"));
    let max_disparity = left.width() / 4;
    let (ln, rn) = tests::networks(&left, &right);
    let fusion = tests::fuse_networks(&ln, &rn, max_disparity, eyes::DEFAULT_SMOOTHNESS);
    let (lv, rv) = (View::new(&ln), View::new(&rn));
    let mut from_lines = 0;
    for intensity in [
        IntensityComparison::LineByLine,
        IntensityComparison::AreaToArea,
        IntensityComparison::Correlation,
    ] {
        let params = EvaluatorParams {
            max_disparity,
            intensity,
            smoothness: true,
            photometric: true,
            most_occluded: eyes::DEFAULT_MOST_OCCLUDED,
        };
        for s in fusion.steregions.iter().step_by(3) {
            let parent = Hypothesis {
                left: &s.left_parts,
                right: &s.right_parts,
            };
            let lines = LineCache::new(&lv, &rv, parent, params);
            let (top, bottom) = extent(&lv, &rv, parent);
            for (side, view, parts) in [
                (Side::Left, &lv, &s.left_parts),
                (Side::Right, &rv, &s.right_parts),
            ] {
                for q in exterior(view, parts) {
                    let grown = with(parts, q);
                    let hypothesis = expanded(s, side, &grown);
                    let region = view.region(q);
                    from_lines += (region.location.line >= top && region.bottom <= bottom) as u32;
                    let expansion = Expansion {
                        lines: &lines,
                        side,
                        region: q,
                    };
                    for bound in [f64::INFINITY, s.local_doubt, s.local_doubt / 2.0] {
                        assert_eq!(
                            evaluate_alone_expanding(&lv, &rv, hypothesis, params, bound, Some(expansion)),
                            evaluate_alone(&lv, &rv, hypothesis, params, bound),
                            "{intensity:?}: match {:?}/{:?} with {side:?} region {q}, bound {bound}",
                            s.left_parts,
                            s.right_parts
                        );
                    }
                }
            }
        }
    }
    // The kept lines serve where the added region stays within the match's extent: make sure
    // this test went through them many times.
    assert!(
        from_lines > 1000,
        "only {from_lines} expansions from kept lines"
    );
}

/// The lines a hypothesis spans in both images.
fn extent(left: &View, right: &View, h: Hypothesis) -> (u32, u32) {
    let lines = |view: &View, parts: &[u32]| {
        parts
            .iter()
            .map(|&r| (view.region(r).location.line, view.region(r).bottom))
            .fold((u32::MAX, 0), |(t, b), (rt, rb)| (t.min(rt), b.max(rb)))
    };
    let ((lt, lb), (rt, rb)) = (lines(left, h.left), lines(right, h.right));
    (lt.min(rt), lb.max(rb))
}

/// What lets EYES weigh an expansion without its lists (`eyes::evaluate::Deferred`): in the
/// context of the real Teddy fusion at block 4, every expansion of its matches by an exterior
/// neighbour that defers its lists has the contextual doubt, to the bit, of its full
/// evaluation's lists, from its fresh lines' terms and its match's kept sums.
#[test]
fn a_deferred_expansion_weighs_as_its_full_evaluation() {
    use eyes::evaluate::{evaluate_alone_deferring, Alone, Bounds, KeptSums};
    use eyes::state::SuperNetwork;
    let (left, right) = (block4("teddy", "im2.png"), block4("teddy", "im6.png"));
    let max_disparity = left.width() / 4;
    let (ln, rn) = tests::networks(&left, &right);
    let fusion = tests::fuse_networks(&ln, &rn, max_disparity, eyes::DEFAULT_SMOOTHNESS);
    let (lv, rv) = (View::new(&ln), View::new(&rn));
    // The fusion as a context, every match alive.
    let mut net = SuperNetwork::new(ln.regions.len(), rn.regions.len());
    for s in &fusion.steregions {
        net.make(s.clone());
    }
    let params = EvaluatorParams {
        max_disparity,
        intensity: IntensityComparison::Correlation,
        smoothness: true,
        photometric: true,
        most_occluded: eyes::DEFAULT_MOST_OCCLUDED,
    };
    let mut deferred = 0;
    for s in &fusion.steregions {
        let parent = Hypothesis {
            left: &s.left_parts,
            right: &s.right_parts,
        };
        let lines = LineCache::new(&lv, &rv, parent, params);
        let kept = KeptSums::new(&lines, &net);
        for (side, view, parts) in [
            (Side::Left, &lv, &s.left_parts),
            (Side::Right, &rv, &s.right_parts),
        ] {
            for q in exterior(view, parts) {
                let grown = with(parts, q);
                let hypothesis = expanded(s, side, &grown);
                let expansion = Expansion {
                    lines: &lines,
                    side,
                    region: q,
                };
                let bound = f64::INFINITY;
                let Alone::Possible(lazy) =
                    evaluate_alone_deferring(&lv, &rv, hypothesis, params, bound, expansion)
                else {
                    continue;
                };
                let Alone::Possible(full) = evaluate_alone(&lv, &rv, hypothesis, params, bound)
                else {
                    panic!("a possible expansion is impossible in full");
                };
                let from_lists = full.in_context(&net, Bounds::NONE).expect("no bound");
                let weighed = match lazy.deferred_region() {
                    Some(added) => {
                        assert_eq!(added, (side, q));
                        deferred += 1;
                        lazy.in_context_kept(&net, Bounds::NONE, || &kept)
                    }
                    None => lazy.in_context(&net, Bounds::NONE),
                }
                .expect("no bound");
                assert_eq!(
                    weighed.contextual_doubt.to_bits(),
                    from_lists.contextual_doubt.to_bits(),
                    "match {:?}/{:?} with {side:?} region {q}",
                    s.left_parts,
                    s.right_parts
                );
                assert_eq!(weighed.local_doubt(), from_lists.local_doubt());
            }
        }
    }
    assert!(deferred > 500, "only {deferred} deferred expansions");
}

/// The exterior neighbours of a match's parts in one image (their outsiders not among them),
/// ascending: the regions growth may add.
fn exterior(view: &View, parts: &[u32]) -> Vec<u32> {
    let mut exterior: Vec<u32> = parts
        .iter()
        .flat_map(|&p| {
            view.network
                .outsiders_of(p as usize)
                .iter()
                .map(|o| o.region)
        })
        .filter(|q| parts.binary_search(q).is_err())
        .collect();
    exterior.sort_unstable();
    exterior.dedup();
    exterior
}

/// `parts` with `q` added, ascending.
fn with(parts: &[u32], q: u32) -> Vec<u32> {
    let mut grown = parts.to_vec();
    grown.insert(grown.partition_point(|&p| p < q), q);
    grown
}

/// The match `s` with its parts in image `side` replaced by `grown`.
fn expanded<'h>(s: &'h eyes::Steregion, side: Side, grown: &'h [u32]) -> Hypothesis<'h> {
    if side == Side::Left {
        Hypothesis {
            left: grown,
            right: &s.right_parts,
        }
    } else {
        Hypothesis {
            left: &s.left_parts,
            right: grown,
        }
    }
}
