//! Issue 15: when a movie's frame starts hot, and what it inherits (on hand-built networks,
//! which carry no intensity images, so that nothing is confirmed photometrically and every
//! inheritance stands).

mod common;
use common::{network, FUSION};
use eyes::hot_start::{HotStart, Start};
use eyes::{fuse, View};
use protocol::Side;

const LEFT: [&str; 5] = [
    "..............",
    "..aaa...bbb...",
    "..aaa...bbb...",
    "..aaa...bbb...",
    "..............",
];
const RIGHT: [&str; 5] = [
    "..............",
    ".aaa...bbb....",
    ".aaa...bbb....",
    ".aaa...bbb....",
    "..............",
];

fn grey(c: char) -> f32 {
    match c {
        '.' => 200.0,
        'a' => 40.0,
        _ => 90.0,
    }
}

/// How each of `frames` starts, each fused (hot where it may) and remembered in turn.
fn starts(hot: &mut HotStart, frames: &[u64]) -> Vec<&'static str> {
    let (l, _) = network(Side::Left, &LEFT, grey);
    let (r, _) = network(Side::Right, &RIGHT, grey);
    let (lv, rv) = (View::new(&l), View::new(&r));
    frames
        .iter()
        .map(|&frame| {
            let (start, prior) = hot.start(frame, &lv, &rv);
            assert_eq!(prior.is_some(), matches!(start, Start::Hot { .. }));
            let fusion = eyes::fuse_with_prior(&lv, &rv, FUSION, prior).unwrap();
            let inheritance = hot.inheritance(&fusion, &lv, &rv);
            hot.remember(frame, inheritance, !matches!(start, Start::Hot { .. }));
            start.name()
        })
        .collect()
}

#[test]
fn a_frame_starts_hot_from_the_one_before_until_the_refresh() {
    let mut hot = HotStart::new(3, 0.8, 2, 1);
    assert_eq!(
        starts(&mut hot, &[0, 1, 2, 3, 4, 5, 6]),
        ["full", "hot", "hot", "full", "hot", "hot", "full"]
    );
}

#[test]
fn a_gap_in_the_frames_starts_from_nothing() {
    let mut hot = HotStart::new(10, 0.8, 2, 1);
    assert_eq!(
        starts(&mut hot, &[0, 1, 3, 4]),
        ["full", "hot", "full", "hot"]
    );
}

#[test]
fn with_a_lag_of_two_each_chain_inherits_its_own() {
    let mut hot = HotStart::new(10, 0.8, 2, 2);
    assert_eq!(
        starts(&mut hot, &[0, 1, 2, 3, 4]),
        ["full", "full", "hot", "hot", "hot"]
    );
    // A frame two on from the last of its chain only.
    let mut hot = HotStart::new(10, 0.8, 2, 2);
    assert_eq!(
        starts(&mut hot, &[0, 1, 3, 5]),
        ["full", "full", "hot", "hot"]
    );
    assert_eq!(starts(&mut hot, &[8]), ["full"]);
}

#[test]
fn hot_start_off_starts_every_frame_from_nothing() {
    let mut hot = HotStart::new(0, 0.8, 2, 1);
    assert_eq!(starts(&mut hot, &[0, 1, 2]), ["full", "full", "full"]);
}

#[test]
fn a_hot_frame_fuses_as_the_full_one_did() {
    let (l, li) = network(Side::Left, &LEFT, grey);
    let (r, ri) = network(Side::Right, &RIGHT, grey);
    let (lv, rv) = (View::new(&l), View::new(&r));
    let full = fuse(&lv, &rv, FUSION).unwrap();
    let mut hot = HotStart::new(10, 0.8, 2, 1);
    hot.remember(0, hot.inheritance(&full, &lv, &rv), true);
    let (start, prior) = hot.start(1, &lv, &rv);
    assert!(matches!(start, Start::Hot { .. }), "{start:?}");
    let again = eyes::fuse_with_prior(&lv, &rv, FUSION, prior).unwrap();
    let parts = |f: &eyes::Fusion| {
        let mut p: Vec<_> = f
            .steregions
            .iter()
            .map(|s| {
                (
                    s.left_parts.clone(),
                    s.right_parts.clone(),
                    s.minimum_disparity,
                )
            })
            .collect();
        p.sort();
        p
    };
    assert_eq!(parts(&again), parts(&full));
    let a = again
        .steregions
        .iter()
        .find(|s| s.left_parts == vec![li[&'a']])
        .expect("a matched");
    assert_eq!(a.right_parts, vec![ri[&'a']]);
}
