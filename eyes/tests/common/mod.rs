//! Hand-built networks for the EYES tests.

use protocol::*;
use std::collections::HashMap;

/// A network from a picture: each character is a region (numbered by first appearance, as
/// L_EYE numbers them), of intensity `intensity(char)`, with no arrows. Adjacent regions are
/// each other's outsiders, except that a region not touching the border is an insider of the
/// ground `.` (enough for these pictures, where only the ground encloses).
pub fn network(
    side: Side,
    rows: &[&str],
    intensity: impl Fn(char) -> f32,
) -> (RegionNetwork, HashMap<char, u32>) {
    let (w, h) = (rows[0].chars().count() as u32, rows.len() as u32);
    let mut ids: HashMap<char, u32> = HashMap::new();
    let mut order = Vec::new();
    let mut runs: Vec<Vec<Interval>> = Vec::new();
    for (y, row) in rows.iter().enumerate() {
        let chars: Vec<char> = row.chars().collect();
        let mut x = 0;
        while x < chars.len() {
            let c = chars[x];
            let start = x;
            while x < chars.len() && chars[x] == c {
                x += 1;
            }
            let id = *ids.entry(c).or_insert_with(|| {
                order.push(c);
                runs.push(Vec::new());
                (order.len() - 1) as u32
            });
            runs[id as usize].push(Interval {
                line: y as u32,
                start: start as u32,
                end: (x - 1) as u32,
            });
        }
    }
    let params = ExtractionParams {
        contrast: 8,
        block: 1,
        window: None,
        consume_gradient: 16,
        nearest_reach: 16,
    };
    let mut net = RegionNetwork::empty(side, 0, w, h, params);
    for (id, c) in order.iter().enumerate() {
        let list = &runs[id];
        let start = net.intervals.len() as u32;
        net.intervals.extend_from_slice(list);
        let area: u32 = list.iter().map(|iv| iv.len()).sum();
        net.regions.push(Region {
            region_type: if area == 1 {
                RegionType::Point
            } else {
                RegionType::Uniform
            },
            location: Location {
                line: list[0].line,
                column: list[0].start,
            },
            bottom: list.last().unwrap().line,
            area,
            vertical_size: 0,
            intensity: intensity(*c),
            shade_vector: ShadeVector::default(),
            boundary_trace: Span::default(),
            intervals: Span {
                start,
                len: list.len() as u32,
            },
            insiders: Span::default(),
            outsiders: Span::default(),
            nearest: Span { start: 0, len: 0 },
        });
    }
    // Adjacency from the picture.
    let grid: Vec<Vec<u32>> = rows
        .iter()
        .map(|r| r.chars().map(|c| ids[&c]).collect())
        .collect();
    let mut adjacent = vec![std::collections::BTreeSet::new(); order.len()];
    let mut border = vec![false; order.len()];
    for y in 0..h as usize {
        for x in 0..w as usize {
            let a = grid[y][x];
            if x == 0 || y == 0 || x + 1 == w as usize || y + 1 == h as usize {
                border[a as usize] = true;
            }
            for (nx, ny) in [(x + 1, y), (x, y + 1)] {
                if nx < w as usize && ny < h as usize && grid[ny][nx] != a {
                    adjacent[a as usize].insert(grid[ny][nx]);
                    adjacent[grid[ny][nx] as usize].insert(a);
                }
            }
        }
    }
    let ground = ids.get(&'.').copied();
    for (r, neighbours) in adjacent.iter().enumerate() {
        let encloses = |outer: u32, inner: usize| {
            Some(outer) == ground && !border[inner] && inner as u32 != outer
        };
        let ins_start = net.insiders.len() as u32;
        let out_start = net.outsiders.len() as u32;
        for &q in neighbours {
            if encloses(r as u32, q as usize) {
                net.insiders.push(q);
            } else {
                net.outsiders.push(Outsider {
                    region: q,
                    interface: Span::default(),
                });
            }
        }
        net.regions[r].insiders = Span {
            start: ins_start,
            len: net.insiders.len() as u32 - ins_start,
        };
        net.regions[r].outsiders = Span {
            start: out_start,
            len: net.outsiders.len() as u32 - out_start,
        };
    }
    net.check().expect("a consistent hand-built network");
    (net, ids)
}

/// The fusion parameters of the pictures' tests: disparities up to 6, the defaults otherwise.
#[allow(dead_code)] // (not every test that builds networks fuses them)
pub const FUSION: eyes::FusionParams = eyes::FusionParams {
    max_disparity: 6,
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
