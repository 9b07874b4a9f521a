//! Invariants of chapter II under property tests on random images (issue 2, "What it must
//! show"): regions partition the image; each trace closes at LOCATION and encloses exactly its
//! own cells plus those of the regions it encloses; no cell has both bits of an edge set;
//! INSIDE / OUTSIDE are consistent as II E defines them; nearest distances are those of a
//! brute-force search; regions never intersect diagonally; extraction is deterministic.

use features::{extract, Extraction};
use image::{GrayImage, Luma};
use proptest::prelude::*;
use protocol::{ChainDirection, ExtractionParams, Side};
use std::collections::{BTreeMap, BTreeSet};

/// Images with structure at several scales: blocks of a few levels, plus noise and a ramp.
fn images() -> impl Strategy<Value = GrayImage> {
    (3usize..30, 3usize..30, 1usize..4, 0u8..24, 0u8..3)
        .prop_flat_map(|(w, h, scale, noise, ramp)| {
            let cells = w.div_ceil(scale) * h.div_ceil(scale);
            (
                Just((w, h, scale, ramp)),
                proptest::collection::vec(0u8..6, cells),
                proptest::collection::vec(0..=noise, w * h),
            )
        })
        .prop_map(|((w, h, scale, ramp), levels, noise)| {
            let bw = w.div_ceil(scale);
            GrayImage::from_fn(w as u32, h as u32, |x, y| {
                let (x, y) = (x as usize, y as usize);
                let level = levels[(y / scale) * bw + x / scale] as i32 * 40;
                let value = level + noise[y * w + x] as i32 + (ramp as i32 * 7 * x as i32);
                Luma([value.clamp(0, 255) as u8])
            })
        })
}

fn params() -> impl Strategy<Value = ExtractionParams> {
    (1u8..20, prop_oneof![Just(0u8), 1u8..40], 0u32..8).prop_map(|(contrast, consume, reach)| {
        ExtractionParams {
            contrast,
            consume_gradient: consume,
            nearest_reach: reach,
            ..features::default_params()
        }
    })
}

/// Pixels (x, y) on or inside the closed polygon through the trace positions.
fn filled(positions: &[(u32, u32)], w: usize, h: usize) -> BTreeSet<(usize, usize)> {
    let on: BTreeSet<(usize, usize)> = positions
        .iter()
        .map(|&(x, y)| (x as usize, y as usize))
        .collect();
    let mut out = on.clone();
    let n = positions.len();
    for py in 0..h {
        for px in 0..w {
            if on.contains(&(px, py)) {
                continue;
            }
            let (fx, fy) = (px as f64, py as f64);
            let mut inside = false;
            for k in 0..n {
                let (x1, y1) = (positions[k].0 as f64, positions[k].1 as f64);
                let (x2, y2) = (
                    positions[(k + 1) % n].0 as f64,
                    positions[(k + 1) % n].1 as f64,
                );
                if (y1 > fy) != (y2 > fy) {
                    let xi = x1 + (fy - y1) * (x2 - x1) / (y2 - y1);
                    if fx < xi {
                        inside = !inside;
                    }
                }
            }
            if inside {
                out.insert((px, py));
            }
        }
    }
    out
}

/// The pixel positions along a region's trace, by walking its chain codes from LOCATION.
fn walk(network: &protocol::RegionNetwork, r: usize) -> (Vec<(u32, u32)>, (i64, i64)) {
    let region = &network.regions[r];
    let (mut x, mut y) = (region.location.column as i64, region.location.line as i64);
    let mut positions = vec![(x as u32, y as u32)];
    for &code in network.trace_of(r) {
        let (dy, dx) = ChainDirection::from_code(code).expect("code 0..7").delta();
        x += dx as i64;
        y += dy as i64;
        positions.push((x as u32, y as u32));
    }
    if positions.len() > 1 {
        positions.pop();
    }
    (positions, (x, y))
}

fn check_all(image: &GrayImage, params: &ExtractionParams) -> Result<(), TestCaseError> {
    let Extraction {
        arrows,
        grouping,
        network,
    } = extract(image, Side::Left, 3, params);
    let (w, h) = (grouping.width, grouping.height);
    let labels = &grouping.labels;
    let regions = &network.regions;
    prop_assert!(network.check().is_ok(), "{:?}", network.check());

    // No cell code has both bits of an edge set.
    for cell in &arrows.cells {
        for edge in 0..4 {
            prop_assert_ne!((cell.0 >> (2 * edge)) & 3, 3);
        }
    }

    // Partition: every pixel in exactly one region, and the intervals are the labels.
    let mut seen = vec![false; w * h];
    for (r, region) in regions.iter().enumerate() {
        for iv in network.intervals_of(r) {
            for x in iv.start..=iv.end {
                let i = iv.line as usize * w + x as usize;
                prop_assert!(!seen[i], "pixel in two regions");
                seen[i] = true;
                prop_assert_eq!(labels[i], r as u32);
            }
            // Maximal: the cells beside an interval on its line are of other regions.
            let row = iv.line as usize * w;
            prop_assert!(iv.start == 0 || labels[row + iv.start as usize - 1] != r as u32);
            prop_assert!(iv.end as usize + 1 == w || labels[row + iv.end as usize + 1] != r as u32);
        }
        let first = labels.iter().position(|&l| l == r as u32).unwrap();
        prop_assert_eq!(
            (
                region.location.column as usize,
                region.location.line as usize
            ),
            (first % w, first / w)
        );
    }
    prop_assert!(seen.iter().all(|&s| s));

    // No intersecting regions: no 2×2 block whose diagonals are two different regions.
    for y in 0..h - 1 {
        for x in 0..w - 1 {
            let (a, b, c, d) = (
                labels[y * w + x],
                labels[y * w + x + 1],
                labels[(y + 1) * w + x],
                labels[(y + 1) * w + x + 1],
            );
            prop_assert!(
                !(a == d && b == c && a != b),
                "regions intersect at ({x}, {y})"
            );
        }
    }

    // Brute-force adjacency and enclosure (by filling each closed trace).
    let mut adjacent: BTreeMap<u32, BTreeSet<u32>> = BTreeMap::new();
    for y in 0..h {
        for x in 0..w {
            let a = labels[y * w + x];
            for (nx, ny) in [(x + 1, y), (x, y + 1)] {
                if nx < w && ny < h && labels[ny * w + nx] != a {
                    let b = labels[ny * w + nx];
                    adjacent.entry(a).or_default().insert(b);
                    adjacent.entry(b).or_default().insert(a);
                }
            }
        }
    }
    let mut fills = Vec::new();
    for (r, region) in regions.iter().enumerate() {
        let (positions, end) = walk(&network, r);
        prop_assert_eq!(
            end,
            (region.location.column as i64, region.location.line as i64),
            "trace does not close"
        );
        for &(x, y) in &positions {
            prop_assert_eq!(
                labels[y as usize * w + x as usize],
                r as u32,
                "trace leaves its region"
            );
        }
        fills.push(filled(&positions, w, h));
    }
    let encloses = |outer: usize, inner: usize| -> bool {
        let loc = regions[inner].location;
        outer != inner && fills[outer].contains(&(loc.column as usize, loc.line as usize))
    };
    for (r, fill) in fills.iter().enumerate() {
        let mut expected: BTreeSet<(usize, usize)> = BTreeSet::new();
        for q in 0..regions.len() {
            if q == r || encloses(r, q) {
                for iv in network.intervals_of(q) {
                    for x in iv.start..=iv.end {
                        expected.insert((x as usize, iv.line as usize));
                    }
                }
            }
        }
        prop_assert_eq!(fill, &expected, "region {} trace encloses other cells", r);
    }

    // OUTSIDE / INSIDE as II E defines them.
    let outsiders =
        |r: usize| -> BTreeSet<u32> { network.outsiders_of(r).iter().map(|o| o.region).collect() };
    for r in 0..regions.len() {
        let neighbours = adjacent.get(&(r as u32)).cloned().unwrap_or_default();
        let expected_out: BTreeSet<u32> = neighbours
            .iter()
            .copied()
            .filter(|&q| !encloses(r, q as usize))
            .collect();
        let expected_in: BTreeSet<u32> = neighbours
            .iter()
            .copied()
            .filter(|&q| encloses(r, q as usize))
            .collect();
        prop_assert_eq!(outsiders(r), expected_out);
        prop_assert_eq!(
            network
                .insiders_of(r)
                .iter()
                .copied()
                .collect::<BTreeSet<u32>>(),
            expected_in.clone()
        );
        for &q in &expected_in {
            // Q INSIDE R  ⇔  R OUTSIDE Q and Q not OUTSIDE R.
            prop_assert!(outsiders(q as usize).contains(&(r as u32)));
            prop_assert!(!outsiders(r).contains(&q));
        }
        // Every interface is a non-empty run of trace pixels that touch the outsider.
        let (positions, _) = walk(&network, r);
        for o in network.outsiders_of(r) {
            prop_assert!(
                o.interface.len > 0,
                "outsider {} without interface",
                o.region
            );
            for span in network.interface_of(o) {
                for p in span.start..span.start + span.len {
                    let (x, y) = positions[p as usize];
                    let (x, y) = (x as usize, y as usize);
                    let touches = [
                        (x.wrapping_sub(1), y),
                        (x + 1, y),
                        (x, y.wrapping_sub(1)),
                        (x, y + 1),
                    ]
                    .iter()
                    .any(|&(nx, ny)| nx < w && ny < h && labels[ny * w + nx] == o.region);
                    prop_assert!(touches);
                }
            }
        }
    }

    // Nearest, by brute force from every cell of every region.
    let mut expected: BTreeMap<(u32, u32), u32> = BTreeMap::new();
    for r in 0..regions.len() {
        let encloser = network
            .outsiders_of(r)
            .iter()
            .map(|o| o.region as usize)
            .find(|&m| encloses(m, r));
        let Some(m) = encloser else { continue };
        for iv in network.intervals_of(r) {
            for x0 in iv.start..=iv.end {
                for (dx, dy) in [(0i64, -1i64), (1, 0), (0, 1), (-1, 0)] {
                    let (mut x, mut y) = (x0 as i64, iv.line as i64);
                    for k in 1..=params.nearest_reach {
                        x += dx;
                        y += dy;
                        if x < 0 || y < 0 || x as usize >= w || y as usize >= h {
                            break;
                        }
                        let l = labels[y as usize * w + x as usize];
                        if l as usize == m {
                            continue;
                        }
                        if k >= 2 && l as usize != r {
                            for key in [(r as u32, l), (l, r as u32)] {
                                let e = expected.entry(key).or_insert(k);
                                *e = (*e).min(k);
                            }
                        }
                        break;
                    }
                }
            }
        }
    }
    expected.retain(|(a, b), _| !adjacent.get(a).is_some_and(|s| s.contains(b)));
    let mut actual: BTreeMap<(u32, u32), u32> = BTreeMap::new();
    for r in 0..regions.len() {
        for n in network.nearest_of(r) {
            actual.insert((r as u32, n.region), n.distance);
        }
    }
    prop_assert_eq!(actual, expected);

    // Determinism.
    prop_assert_eq!(&extract(image, Side::Left, 3, params).network, &network);
    Ok(())
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 600, ..ProptestConfig::default() })]

    #[test]
    fn chapter_ii_invariants_hold(image in images(), params in params()) {
        check_all(&image, &params)?;
    }
}
