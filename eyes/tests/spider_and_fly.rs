//! III E, the spider and the fly: a perfect checked pattern, a fly sitting on it and a spider
//! dangling in front. Only the spider and the fly match uniquely; the pattern's matches are
//! ambiguous (its period equals the spider's disparity) and postponed until a context decides
//! them. "Assuming the images of the spider are larger, the spider will 'get' the fly ... If the
//! fly had been larger than the spider, the fusion would have been correct."

mod common;
use common::network;
use eyes::{fuse, Fusion, FusionParams, View};
use protocol::Side;
use std::collections::HashMap;

/// Squares of the pattern, in pixels; the period is two squares.
const SQUARE: usize = 3;
const COLUMNS: usize = 16;
const ROWS: usize = 3;
/// The spider's disparity: one period of the pattern, which lies at disparity 0.
const SPIDER_D: usize = 2 * SQUARE;

/// The character of pattern square (row, column): each square its own region.
fn square(row: usize, column: usize) -> char {
    char::from_u32(0x4E00 + (row * 64 + column) as u32).expect("a character")
}

fn intensity(c: char) -> f32 {
    match c {
        'X' => 20.0,
        'O' => 240.0,
        _ => {
            let k = c as u32 - 0x4E00;
            if (k / 64 + k % 64).is_multiple_of(2) {
                70.0
            } else {
                170.0
            }
        }
    }
}

/// One image: the pattern, the fly at disparity 0 and the spider at `SPIDER_D`, each given by
/// (row, column, height, width) in pixels of the left image.
fn picture(
    side: Side,
    spider: (usize, usize, usize, usize),
    fly: (usize, usize, usize, usize),
) -> Vec<String> {
    let (w, h) = (COLUMNS * SQUARE, ROWS * SQUARE);
    let shift = if side == Side::Left { 0 } else { SPIDER_D };
    (0..h)
        .map(|y| {
            (0..w)
                .map(|x| {
                    let within = |(r, c, hh, ww): (usize, usize, usize, usize), dx: usize| {
                        y >= r && y < r + hh && x + dx >= c && x + dx < c + ww
                    };
                    if within(spider, shift) {
                        'X'
                    } else if within(fly, 0) {
                        'O'
                    } else {
                        square(y / SQUARE, x / SQUARE)
                    }
                })
                .collect()
        })
        .collect()
}

/// What a fusion made of the scene.
struct Outcome {
    /// Pattern squares (row, column) matched to the square of the same place (disparity 0)
    /// and to the square one period west (the spider's disparity).
    at_zero: Vec<(u32, u32)>,
    at_spider: Vec<(u32, u32)>,
    /// The spider matched with itself, and the fly with itself.
    spider: bool,
    fly: bool,
}

fn outcome(left: &HashMap<char, u32>, right: &HashMap<char, u32>, fusion: &Fusion) -> Outcome {
    let name = |ids: &HashMap<char, u32>, r: u32| *ids.iter().find(|(_, &v)| v == r).unwrap().0;
    let mut o = Outcome {
        at_zero: Vec::new(),
        at_spider: Vec::new(),
        spider: false,
        fly: false,
    };
    for s in &fusion.steregions {
        for &l in &s.left_parts {
            for &r in &s.right_parts {
                let (a, b) = (name(left, l), name(right, r));
                o.spider |= a == 'X' && b == 'X';
                o.fly |= a == 'O' && b == 'O';
                let (Some(a), Some(b)) = (
                    (a as u32).checked_sub(0x4E00),
                    (b as u32).checked_sub(0x4E00),
                ) else {
                    continue;
                };
                if a / 64 != b / 64 {
                    continue;
                }
                let place = (a / 64, a % 64);
                match (a % 64) as i64 - (b % 64) as i64 {
                    0 => o.at_zero.push(place),
                    2 => o.at_spider.push(place),
                    _ => {}
                }
            }
        }
    }
    o.at_zero.sort();
    o.at_spider.sort();
    o
}

fn fused(spider: (usize, usize, usize, usize), fly: (usize, usize, usize, usize)) -> Outcome {
    let rows = |side| picture(side, spider, fly);
    let (lr, rr) = (rows(Side::Left), rows(Side::Right));
    let l_refs: Vec<&str> = lr.iter().map(String::as_str).collect();
    let r_refs: Vec<&str> = rr.iter().map(String::as_str).collect();
    let (l, li) = network(Side::Left, &l_refs, intensity);
    let (r, ri) = network(Side::Right, &r_refs, intensity);
    let params = FusionParams {
        max_disparity: SPIDER_D as u32,
        seed: 1,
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
    outcome(&li, &ri, &fusion)
}

/// Reading: a finite pattern is not perfect: the squares at its ends (and at the image border)
/// have one candidate only, at the true disparity, so the true context also spreads inward
/// from there. What the thesis describes still happens where the spider's context arrives first:
/// along the spider's row the pattern takes the spider's disparity, outward from the spider,
/// an illusionary surface in front of the pattern. With a larger fly nothing of the kind.
#[test]
fn the_larger_of_spider_and_fly_decides_the_pattern() {
    // A large spider (two squares wide and a square tall, in front of the middle row's
    // columns 6 and 7) and a one-pixel fly on column 12 of that row.
    let large_spider = fused((3, 18, 3, 6), (4, 37, 1, 1));
    assert!(large_spider.spider && large_spider.fly);
    // The spider's neighbours on its row (columns 5 and 8) and beyond, outward.
    let illusion: Vec<(u32, u32)> = [2, 3, 4, 5, 8, 9, 10, 11].map(|c| (1, c)).into();
    assert!(
        illusion.iter().all(|p| large_spider.at_spider.contains(p)),
        "{:?}",
        large_spider.at_spider
    );
    assert!(large_spider.at_spider.iter().all(|&(row, _)| row == 1));

    // A one-pixel spider and a large fly (two squares wide): the pattern is fused right.
    let large_fly = fused((4, 19, 1, 1), (3, 36, 3, 6));
    // (The one-pixel spider, amid a pattern fused at the pattern's disparity, is not matched
    // to itself alone: the pattern's matches absorb it.)
    assert!(large_fly.fly);
    assert!(large_fly.at_spider.is_empty(), "{:?}", large_fly.at_spider);
    assert!(large_fly.at_zero.len() >= 40, "{}", large_fly.at_zero.len());
}
