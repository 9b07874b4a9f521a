//! The fusion process (III E) on hand-built networks.

mod common;
use common::{network, FUSION};
use eyes::{fuse, FusionParams, View};
use protocol::Side;

fn grey(c: char) -> f32 {
    match c {
        '.' => 200.0,
        'a' => 40.0,
        'b' => 80.0,
        'c' => 120.0,
        'd' => 160.0,
        'S' => 20.0,
        _ => 100.0 + (c as u32 % 50) as f32,
    }
}

/// The left part of every steregion matched with this right part, by character.
fn partners(
    left: &std::collections::HashMap<char, u32>,
    right: &std::collections::HashMap<char, u32>,
    fusion: &eyes::Fusion,
) -> Vec<(char, char)> {
    let name = |ids: &std::collections::HashMap<char, u32>, r: u32| {
        *ids.iter().find(|(_, &v)| v == r).unwrap().0
    };
    let mut out: Vec<(char, char)> = fusion
        .steregions
        .iter()
        .flat_map(|s| {
            s.left_parts
                .iter()
                .flat_map(move |&l| s.right_parts.iter().map(move |&r| (l, r)))
        })
        .map(|(l, r)| (name(left, l), name(right, r)))
        .collect();
    out.sort();
    out
}

/// Two distinct features over a ground, at disparity 1.
const TWO_FEATURES_LEFT: [&str; 5] = [
    "..............",
    "..aaa...bbb...",
    "..aaa...bbb...",
    "..aaa...bbb...",
    "..............",
];
const TWO_FEATURES_RIGHT: [&str; 5] = [
    "..............",
    ".aaa...bbb....",
    ".aaa...bbb....",
    ".aaa...bbb....",
    "..............",
];

#[test]
fn distinct_features_fuse_with_their_counterparts() {
    let (left, right) = (TWO_FEATURES_LEFT, TWO_FEATURES_RIGHT);
    let (l, li) = network(Side::Left, &left, grey);
    let (r, ri) = network(Side::Right, &right, grey);
    let fusion = fuse(&View::new(&l), &View::new(&r), FUSION).unwrap();
    let pairs = partners(&li, &ri, &fusion);
    assert!(pairs.contains(&('a', 'a')), "{pairs:?}");
    assert!(pairs.contains(&('b', 'b')), "{pairs:?}");
    assert!(
        !pairs.contains(&('a', 'b')) && !pairs.contains(&('b', 'a')),
        "{pairs:?}"
    );
    let a = fusion
        .steregions
        .iter()
        .find(|s| s.left_parts == vec![li[&'a']])
        .unwrap();
    assert_eq!(a.minimum_disparity, 1);
}

#[test]
fn fusion_is_deterministic() {
    let left = ["..........", ".ab.cd.ab.", ".ab.cd.ab.", ".........."];
    let right = ["..........", "ab.cd.ab..", "ab.cd.ab..", ".........."];
    let (l, _) = network(Side::Left, &left, grey);
    let (r, _) = network(Side::Right, &right, grey);
    let (lv, rv) = (View::new(&l), View::new(&r));
    let one = fuse(&lv, &rv, FUSION).unwrap();
    let two = fuse(&lv, &rv, FUSION).unwrap();
    assert_eq!(one.steregions, two.steregions);
    assert_eq!(one.stats, two.stats);
}

/// Paints `(char, line, column, height, width)` rectangles on a ground of `.`.
fn paint(width: usize, height: usize, shapes: &[(char, usize, i32, usize, usize)]) -> Vec<String> {
    let mut grid = vec![vec!['.'; width]; height];
    for &(c, line, column, h, w) in shapes {
        for row in grid.iter_mut().skip(line).take(h) {
            for x in column..column + w as i32 {
                row[x as usize] = c;
            }
        }
    }
    grid.into_iter().map(|r| r.into_iter().collect()).collect()
}

/// III C's numbered features and a sheet: features 0–7 in a line (disparity 7), a nearer sheet
/// S (disparity 13) hiding 4 and 5 from the left camera and 2 and 3 from the right. The numbers
/// are distinct features (each its own height and intensity), except that 2 looks like 4 and 3
/// like 5: for lack of competition, 2 and 3 (left) could be matched to 4 and 5 (right), which
/// would define an illusionary surface behind the features, out of west-to-east order with S.
/// Correct: 0, 1, 6, 7 and S matched; 2, 3 (left) and 4, 5 (right) unmatched.
#[test]
fn occluded_features_behind_a_sheet_are_not_fused_into_an_illusion() {
    let names = ['0', '1', '2', '3', '4', '5', '6', '7'];
    let heights = [4, 2, 3, 5, 3, 5, 2, 4];
    let look = |c: char| match c {
        '.' => 200.0,
        'S' => 10.0,
        '0' => 60.0,
        '1' => 140.0,
        '2' | '4' => 100.0,
        '3' | '5' => 170.0,
        '6' => 230.0,
        _ => 90.0,
    };
    let feature_x = |k: usize| 16 + 3 * k as i32;
    let mut left_shapes = Vec::new();
    let mut right_shapes = Vec::new();
    for (k, &c) in names.iter().enumerate() {
        if ![4, 5].contains(&k) {
            left_shapes.push((c, 2, feature_x(k), heights[k], 2));
        }
        if ![2, 3].contains(&k) {
            right_shapes.push((c, 2, feature_x(k) - 7, heights[k], 2));
        }
    }
    left_shapes.push(('S', 1, 27, 8, 7));
    right_shapes.push(('S', 1, 14, 8, 7));
    let (left_rows, right_rows) = (paint(42, 10, &left_shapes), paint(42, 10, &right_shapes));
    let l_refs: Vec<&str> = left_rows.iter().map(String::as_str).collect();
    let r_refs: Vec<&str> = right_rows.iter().map(String::as_str).collect();
    let (l, li) = network(Side::Left, &l_refs, look);
    let (r, ri) = network(Side::Right, &r_refs, look);
    let params = FusionParams {
        max_disparity: 16,
        seed: 3,
        intensity: eyes::IntensityComparison::LineByLine,
        smoothness: eyes::DEFAULT_SMOOTHNESS,
        photometric: eyes::DEFAULT_PHOTOMETRIC,
        carried_growth: eyes::DEFAULT_CARRIED_GROWTH,
        lazy_growth: eyes::DEFAULT_LAZY_GROWTH,
        hysteresis: eyes::DEFAULT_HYSTERESIS,
        most_occluded: eyes::DEFAULT_MOST_OCCLUDED,
        tolerated_disorder: eyes::DEFAULT_TOLERATED_DISORDER,
        resume_scan: false,
        stop_after: None,
    };
    let fusion = fuse(&View::new(&l), &View::new(&r), params).unwrap();
    let pairs = partners(&li, &ri, &fusion);
    for c in ['0', '1', '6', '7', 'S'] {
        assert!(pairs.contains(&(c, c)), "{c}-{c} missing from {pairs:?}");
    }
    for (a, b) in &pairs {
        assert!(
            !['2', '3'].contains(a),
            "{a}_l is occluded in the right image, matched to {b}: {pairs:?}"
        );
        assert!(
            !['4', '5'].contains(b),
            "{b}_r is occluded in the left image, matched to {a}: {pairs:?}"
        );
    }
    let disparity = |c: char| {
        fusion
            .steregions
            .iter()
            .find(|s| s.left_parts.contains(&li[&c]))
            .unwrap()
            .minimum_disparity
    };
    assert_eq!(disparity('0'), 7);
    assert_eq!(disparity('S'), 13);
}

#[test]
fn the_fusion_plot_links_matched_features() {
    let (left, right) = (TWO_FEATURES_LEFT, TWO_FEATURES_RIGHT);
    let (l, _) = network(Side::Left, &left, grey);
    let (r, _) = network(Side::Right, &right, grey);
    let (lv, rv) = (View::new(&l), View::new(&r));
    let fusion = fuse(&lv, &rv, FUSION).unwrap();
    let picture = eyes::plot::fusion_picture(&lv, &rv, &fusion, 4);
    assert_eq!(picture.dimensions(), (14 * 4 * 2 + 8, 5 * 4));
    let coloured = picture
        .pixels()
        .filter(|p| !(p[0] == p[1] && p[1] == p[2]))
        .count();
    assert!(
        coloured > 50,
        "the links are drawn in colour: {coloured} pixels"
    );
    // Watching a run: after one change only one match is drawn.
    let first = fuse(
        &lv,
        &rv,
        FusionParams {
            stop_after: Some(1),
            ..FUSION
        },
    )
    .unwrap();
    assert_eq!(first.steregions.len(), 1);
}
