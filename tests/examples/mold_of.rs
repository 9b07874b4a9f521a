//! 3-BUILD's mold alone (no per-pixel step: `launch run --refine off`) from a saved `Fusion`
//! message, scored against ground truth at the images' own size, the Middlebury way — so that
//! 3-BUILD's parameters can be weighed on a full-size fusion in a second instead of fusing
//! again for minutes.
//!
//! `cargo run --release -p tests --example mold_of -- FUSION GT_LEFT GT_RIGHT [SCALE] [PNG]`
//! FUSION is an encoded `Fusion` (`build_pair`'s `fusion.bin`, `fuse_pair`'s `FUSION=file`) or
//! a `launch run --record` recording (`.mcap`: its first fusion, and its left network for
//! `DIAG`); SCALE is the ground truth's grey levels per pixel (Middlebury 2003: 4); with PNG,
//! the mold's disparity map in colour is written there.
//! `REACH`, `COHESION` (in pixels of the fused images), `TOLERANCE` and `GRADIENT` (0: none)
//! set [`build3d::BuildParams`], whose defaults are those of the fusion's block (`BLOCK`
//! overrides it: the committed block-4 fusions carry no images, so theirs reads 1).
//! `REFINE=1` scores the per-pixel step too, and `DIAG=1` says where the mold misses pixels
//! ([`diagnose`]): both of a full-size fusion (block 1; `REFINE` with its images).

use build3d::{build, BuildParams, Rig, ScopeParams};
use launch::eval::{non_occluded, score, upsample};

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    if args.len() < 3 {
        eprintln!("usage: mold_of FUSION GT_LEFT GT_RIGHT [SCALE] [PNG]");
        std::process::exit(2);
    }
    let (bytes, network) = read(&args[0]);
    let fusion = protocol::decode::<protocol::Fusion>(&bytes)
        .unwrap_or_else(|e| panic!("{}: {e}", args[0]))
        .1;
    let scale: f32 = args
        .get(3)
        .map_or(4.0, |s| s.parse().expect("SCALE: a number"));
    let number = |name: &str, default: f64| {
        std::env::var(name).map_or(default, |v| v.parse().expect("a number"))
    };
    let block: u32 =
        std::env::var("BLOCK").map_or(fusion.block, |b| b.parse().expect("BLOCK: a number"));
    let defaults = BuildParams::at_block(block);
    let gradient = number("GRADIENT", defaults.gradient_limit.unwrap_or(0.0));
    let params = BuildParams {
        scope: ScopeParams {
            reach_px: number("REACH", defaults.scope.reach_px as f64) as u32,
            cohesion_px: number("COHESION", defaults.scope.cohesion_px),
        },
        plane_tolerance_px: number("TOLERANCE", defaults.plane_tolerance_px),
        gradient_limit: (gradient > 0.0).then_some(gradient),
        ..defaults
    };
    let open = |p: &str| {
        image::open(p)
            .unwrap_or_else(|e| panic!("{p}: {e}"))
            .into_luma8()
    };
    let (gt_left, gt_right) = (open(&args[1]), open(&args[2]));
    let truth = non_occluded(&gt_left, Some(&gt_right), scale);
    let camera = Rig::nominal(fusion.width).camera(fusion.width, fusion.height);
    let model = build(&fusion, &camera, &params);
    let map = build3d::disparity::disparity_map(&model, &camera);
    let (w, h) = gt_left.dimensions();
    let full = upsample(&map, block, w, h);
    let s = score(&full, &truth);
    println!(
        "{params:?}\ndensity {:.1} %, bad-1 {:.1} %, bad-2 {:.1} %, among estimated {:.1} / {:.1} %; {} polygons, {} edges",
        100.0 * s.density,
        100.0 * s.bad1,
        100.0 * s.bad2,
        100.0 * s.bad1_estimated,
        100.0 * s.bad2_estimated,
        model.polygons.len(),
        model.edges.len()
    );
    let full_size = block == 1 && (fusion.width, fusion.height) == (w, h);
    if std::env::var("REFINE").is_ok() && (!full_size || fusion.images.is_none()) {
        eprintln!("REFINE: needs a full-size fusion with its images; skipped");
    }
    if let (Ok(_), Some((left, right)), true) = (std::env::var("REFINE"), &fusion.images, full_size)
    {
        let refined =
            tests::per_pixel_step_of(&model, &camera, (left, right), fusion.max_disparity);
        let r = score(&refined.values, &truth);
        println!(
            "per-pixel step: density {:.1} %, bad-1 {:.1} %, bad-2 {:.1} %",
            100.0 * r.density,
            100.0 * r.bad1,
            100.0 * r.bad2
        );
    }
    if std::env::var("DIAG").is_ok() && !full_size {
        eprintln!("DIAG: needs a full-size fusion (block 1, the ground truth's size); skipped");
    }
    if std::env::var("DIAG").is_ok() && full_size {
        let network = std::env::var("NETWORK").map_or(network, |path| {
            Some(std::fs::read(&path).unwrap_or_else(|e| panic!("{path}: {e}")))
        });
        diagnose(&fusion, &params, &full, &truth, network.as_deref());
    }
    if let Some(png) = args.get(4) {
        build3d::disparity::disparity_picture(&map, fusion.max_disparity)
            .save(png)
            .unwrap_or_else(|e| panic!("{png}: {e}"));
    }
}

/// The fusion's bytes, from a file of one message or the first fusion of a recording (with
/// that recording's first left network).
fn read(path: &str) -> (Vec<u8>, Option<Vec<u8>>) {
    if !path.ends_with(".mcap") {
        return (
            std::fs::read(path).unwrap_or_else(|e| panic!("{path}: {e}")),
            None,
        );
    }
    let recording =
        launch::recording::read(std::path::Path::new(path)).unwrap_or_else(|e| panic!("{e:#}"));
    let first = |service: &str| {
        recording
            .messages
            .iter()
            .find(|m| m.topic.ends_with(service))
            .map(|m| m.bytes.clone())
    };
    (
        first("stereopsis/fusion").unwrap_or_else(|| panic!("{path}: no fusion recorded")),
        first("stereopsis/left/network"),
    )
}

/// Where the mold misses non-occluded pixels. Beside the outline: how far the nearest rung
/// of the line is. With the left network (the recording's, or `NETWORK`, a file of an encoded
/// `RegionNetwork`), whose region each missed pixel is in:
/// an unmatched one, or a match's on a line where the match has no fused point (beyond its
/// first or last such line, or between two), or on a line where it has some; and the matches
/// that miss most on lines without points, with their parts.
fn diagnose(
    fusion: &protocol::Fusion,
    params: &BuildParams,
    map: &[f32],
    truth: &[Option<f32>],
    network: Option<&[u8]>,
) {
    use std::collections::BTreeSet;
    let rungs = build3d::model::outline(fusion, params).rungs;
    let (w, h) = (fusion.width as usize, fusion.height as usize);
    let mut by_line = vec![Vec::new(); h];
    for r in &rungs {
        by_line[r.line as usize].push((r.west_column, r.east_column));
    }
    let missed: Vec<usize> = (0..w * h)
        .filter(|&i| truth[i].is_some() && !map[i].is_finite())
        .collect();
    let n = truth.iter().filter(|t| t.is_some()).count() as f64 / 100.0;
    let share = |k: u64| k as f64 / n;
    let mut beside = [0u64; 5];
    for &i in &missed {
        let x = (i % w) as u32;
        let nearest = by_line[i / w]
            .iter()
            .map(|&(a, b)| if x < a { a - x } else { x.saturating_sub(b) })
            .min();
        beside[match nearest {
            Some(0) => 0,
            Some(1..=4) => 1,
            Some(5..=16) => 2,
            Some(_) => 3,
            None => 4,
        }] += 1;
    }
    println!(
        "missed {:.1} %: under a rung {:.1} %; beside, the nearest rung 1-4 px away {:.1} %, 5-16 {:.1} %, farther {:.1} %; no rung on the line {:.1} %",
        share(missed.len() as u64),
        share(beside[0]),
        share(beside[1]),
        share(beside[2]),
        share(beside[3]),
        share(beside[4])
    );
    let Some(bytes) = network else {
        return;
    };
    let network = protocol::decode::<protocol::RegionNetwork>(bytes)
        .expect("a left network")
        .1;
    assert_eq!(
        (network.width as usize, network.height as usize),
        (w, h),
        "the left network is of another size"
    );
    let mut label = vec![u32::MAX; w * h];
    for (r, region) in network.regions.iter().enumerate() {
        for iv in &network.intervals[region.intervals.range()] {
            for x in iv.start..=iv.end {
                label[iv.line as usize * w + x as usize] = r as u32;
            }
        }
    }
    let mut owner = vec![u32::MAX; network.regions.len()];
    for s in 0..fusion.steregions.len() {
        for &r in fusion.left_parts_of(s) {
            owner[r as usize] = s as u32;
        }
    }
    // The lines where each match keeps a point after order is imposed.
    let point_lines: Vec<BTreeSet<u32>> = build3d::order::impose_order(fusion, params.order)
        .iter()
        .map(|points| points.iter().map(|p| p.line).collect())
        .collect();
    let (mut unmatched, mut beyond, mut between, mut on) = (0u64, 0u64, 0u64, 0u64);
    let mut by_match = vec![0u64; fusion.steregions.len()];
    for &i in &missed {
        let s = owner[label[i] as usize];
        if s == u32::MAX {
            unmatched += 1;
            continue;
        }
        let (lines, y) = (&point_lines[s as usize], (i / w) as u32);
        if lines.contains(&y) {
            on += 1;
            continue;
        }
        by_match[s as usize] += 1;
        match (lines.range(..y).next_back(), lines.range(y..).next()) {
            (Some(_), Some(_)) => between += 1,
            _ => beyond += 1,
        }
    }
    println!(
        "missed in unmatched regions {:.1} %; in matches on lines without their points {:.1} % (beyond the first or last {:.1} %, between {:.1} %), on lines with them {:.1} %",
        share(unmatched),
        share(beyond + between),
        share(beyond),
        share(between),
        share(on)
    );
    // The matched pixels by their match's local doubt (session 32: the mostly occluded
    // matches, near the doubt of no match, held whole surfaces without points on their lines).
    let mut by_doubt = [[0u64; 2]; 4];
    for i in (0..w * h).filter(|&i| truth[i].is_some()) {
        let s = owner[label[i] as usize];
        if s == u32::MAX {
            continue;
        }
        let k = match fusion.steregions[s as usize].local_doubt {
            d if d < 5.0 => 0,
            d if d < 8.0 => 1,
            d if d < 9.5 => 2,
            _ => 3,
        };
        by_doubt[k][0] += 1;
        by_doubt[k][1] += map[i].is_finite() as u64;
    }
    for (k, name) in ["under 5", "5-8", "8-9.5", "9.5 or more"]
        .iter()
        .enumerate()
    {
        println!(
            "  matches of local doubt {name}: {:.1} % of the pixels, {:.1} % of those in the mold",
            share(by_doubt[k][0]),
            100.0 * by_doubt[k][1] as f64 / by_doubt[k][0].max(1) as f64
        );
    }
    let mut worst: Vec<usize> = (0..by_match.len()).filter(|&s| by_match[s] > 0).collect();
    worst.sort_by_key(|&s| (std::cmp::Reverse(by_match[s]), s));
    for &s in worst.iter().take(5) {
        let lines = |parts: &[u32]| {
            let mut span = (u32::MAX, 0);
            for &r in parts {
                let region = &network.regions[r as usize];
                span = (span.0.min(region.location.line), span.1.max(region.bottom));
            }
            span
        };
        let points = &point_lines[s];
        println!(
            "  steregion {s}: {:.1} % missed on lines without points; {} left parts on lines {:?}, {} right parts; points on lines {:?}–{:?}",
            share(by_match[s]),
            fusion.left_parts_of(s).len(),
            lines(fusion.left_parts_of(s)),
            fusion.right_parts_of(s).len(),
            points.first(),
            points.last()
        );
    }
}
