//! The thesis's patterns come out as the thesis says (II B, II C, Appendix 1, Appendix 2).

use features::extract;
use image::{GrayImage, Luma};
use protocol::{Region, RegionNetwork, RegionType, Side};

fn network(image: &GrayImage) -> RegionNetwork {
    extract(image, Side::Left, 0, &features::default_params()).network
}

fn region_at(net: &RegionNetwork, x: u32, y: u32) -> (usize, &Region) {
    let r = (0..net.regions.len())
        .find(|&r| {
            net.intervals_of(r)
                .iter()
                .any(|iv| iv.line == y && iv.start <= x && x <= iv.end)
        })
        .expect("every pixel is in a region");
    (r, &net.regions[r])
}

/// A Lambertian sphere lit from the upper left of the camera, on a dark ground: the gradient
/// exceeds CONTRAST in a ring around the highlight, as on the thesis's egg.
fn sphere(size: u32, radius: f64) -> GrayImage {
    let c = size as f64 / 2.0;
    let light = {
        let l = [-0.25f64, -0.25, 0.93];
        let n = (l[0] * l[0] + l[1] * l[1] + l[2] * l[2]).sqrt();
        [l[0] / n, l[1] / n, l[2] / n]
    };
    GrayImage::from_fn(size, size, |x, y| {
        let (dx, dy) = ((x as f64 + 0.5 - c) / radius, (y as f64 + 0.5 - c) / radius);
        let rr = dx * dx + dy * dy;
        if rr >= 1.0 {
            return Luma([10]);
        }
        let dz = (1.0 - rr).sqrt();
        let lambert = (dx * light[0] + dy * light[1] + dz * light[2]).max(0.0);
        Luma([(30.0 + 220.0 * lambert).round() as u8])
    })
}

#[test]
fn a_shaded_sphere_gives_one_shade_region_around_a_uniform_highlight() {
    let (size, radius) = (64, 26.0);
    let net = network(&sphere(size, radius));
    // The highlight: where the surface faces the light.
    let c = size as f64 / 2.0;
    let (hx, hy) = ((c - 0.25 * radius) as u32, (c - 0.25 * radius) as u32);
    let (h, highlight) = region_at(&net, hx, hy);
    assert_eq!(highlight.region_type, RegionType::Uniform);
    // The highlight is inside exactly one region, a shade region.
    assert_eq!(net.outsiders_of(h).len(), 1, "{:?}", net.outsiders_of(h));
    let s = net.outsiders_of(h)[0].region as usize;
    let shade = &net.regions[s];
    assert_eq!(shade.region_type, RegionType::Shaded);
    assert!(net.insiders_of(s).contains(&(h as u32)));
    // The shade region is the bulk of the sphere outside the highlight.
    let disk = std::f64::consts::PI * radius * radius;
    assert!(
        shade.area as f64 > 0.5 * (disk - highlight.area as f64),
        "shade {} of disk {disk:.0}, highlight {}",
        shade.area,
        highlight.area
    );
    // Its arrows point away from the highlight: down and right dominate up and left.
    let sv = shade.shade_vector;
    use protocol::ArrowDirection::*;
    assert!(sv.get(South).count > sv.get(North).count);
    assert!(sv.get(East).count > sv.get(West).count);
}

#[test]
fn a_step_edge_gives_one_line_of_shade_region() {
    // The edge splits a pixel column (II B: "edges will usually split a pixel"), and, as a
    // camera blurs it, a two-pixel ramp.
    for profile in [&[200u8, 120, 40][..], &[200, 150, 90, 40]] {
        let image = GrayImage::from_fn(24, 16, |x, _| {
            let i = (x as i64 - 10).clamp(0, profile.len() as i64 - 1);
            Luma([profile[i as usize]])
        });
        let net = network(&image);
        let change: Vec<&Region> = net
            .regions
            .iter()
            .filter(|r| r.region_type != RegionType::Uniform)
            .collect();
        assert_eq!(
            change.len(),
            1,
            "profile {profile:?}: {} regions of change",
            change.len()
        );
        let edge = change[0];
        assert_eq!(edge.height(), 16, "the line runs the whole height");
        assert_eq!(edge.area, 16 * (profile.len() as u32 - 2));
        assert_eq!(net.regions.len(), 3, "uniform | edge | uniform");
    }
}

#[test]
fn a_bar_gives_a_bar_region() {
    for (bar, ground) in [(40u8, 200u8), (220, 60)] {
        let vertical = GrayImage::from_fn(20, 18, |x, y| {
            Luma([if x == 9 && (3..15).contains(&y) {
                bar
            } else {
                ground
            }])
        });
        let horizontal = GrayImage::from_fn(18, 20, |x, y| {
            Luma([if y == 9 && (3..15).contains(&x) {
                bar
            } else {
                ground
            }])
        });
        for (image, vertical_bar) in [(vertical, true), (horizontal, false)] {
            let net = network(&image);
            let (x, y) = if vertical_bar { (9, 8) } else { (8, 9) };
            let (r, region) = region_at(&net, x, y);
            assert_eq!(
                region.region_type,
                RegionType::Change,
                "bar {bar} on {ground}"
            );
            assert_eq!(region.area, 12);
            if vertical_bar {
                assert_eq!(region.height(), 12);
            } else {
                assert_eq!(region.height(), 1);
            }
            // The bar is one region inside the ground.
            assert_eq!(net.outsiders_of(r).len(), 1);
        }
    }
}

/// A random-dot image: 3×3 dark dots on a bright ground, on a jittered grid (seeded LCG),
/// at least two pixels from the border and three from each other (a one-pixel gap would be a
/// bright bar, a region of its own).
fn random_dots(width: u32, height: u32, seed: u64) -> (GrayImage, Vec<(u32, u32)>) {
    let mut state = seed;
    let mut next = move || {
        state = state
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (state >> 33) as u32
    };
    let mut dots = Vec::new();
    for gy in 0..(height - 2) / 8 {
        for gx in 0..(width - 2) / 8 {
            dots.push((gx * 8 + 2 + next() % 3, gy * 8 + 2 + next() % 3));
        }
    }
    let image = GrayImage::from_fn(width, height, |x, y| {
        let on = dots
            .iter()
            .any(|&(dx, dy)| (dx..dx + 3).contains(&x) && (dy..dy + 3).contains(&y));
        Luma([if on { 40 } else { 200 }])
    });
    (image, dots)
}

#[test]
fn random_dots_are_related_to_their_near_neighbours_by_nearest() {
    let (image, dots) = random_dots(66, 66, 7);
    let net = network(&image);
    let reach = net.params.nearest_reach;
    let ids: Vec<usize> = dots
        .iter()
        .map(|&(x, y)| region_at(&net, x + 1, y + 1).0)
        .collect();
    // Expected from the dots' geometry alone: from each side of each dot, along each of its
    // three lines or columns, the first dot met across the ground within reach.
    let mut expected = std::collections::BTreeMap::new();
    for (k, &(ax, ay)) in dots.iter().enumerate() {
        for offset in 0..3 {
            let (row, col) = (ay + offset, ax + offset);
            let same_row = |&(_, by): &(u32, u32)| (by..by + 3).contains(&row);
            let same_col = |&(bx, _): &(u32, u32)| (bx..bx + 3).contains(&col);
            let candidates = [
                dots.iter()
                    .enumerate()
                    .filter(|(_, d)| same_row(d) && d.0 > ax)
                    .map(|(j, d)| (j, d.0 - (ax + 2)))
                    .min_by_key(|c| c.1),
                dots.iter()
                    .enumerate()
                    .filter(|(_, d)| same_row(d) && d.0 < ax)
                    .map(|(j, d)| (j, ax - (d.0 + 2)))
                    .min_by_key(|c| c.1),
                dots.iter()
                    .enumerate()
                    .filter(|(_, d)| same_col(d) && d.1 > ay)
                    .map(|(j, d)| (j, d.1 - (ay + 2)))
                    .min_by_key(|c| c.1),
                dots.iter()
                    .enumerate()
                    .filter(|(_, d)| same_col(d) && d.1 < ay)
                    .map(|(j, d)| (j, ay - (d.1 + 2)))
                    .min_by_key(|c| c.1),
            ];
            for (j, distance) in candidates.into_iter().flatten() {
                if distance <= reach {
                    for key in [(k, j), (j, k)] {
                        let e = expected.entry(key).or_insert(distance);
                        *e = (*e).min(distance);
                    }
                }
            }
        }
    }
    for (k, _) in dots.iter().enumerate() {
        let dot = &net.regions[ids[k]];
        assert_eq!(dot.area, 9, "each dot is one region");
        assert_eq!(net.outsiders_of(ids[k]).len(), 1, "inside the ground");
        let nearest = net.nearest_of(ids[k]);
        assert!(!nearest.is_empty(), "dot {k} has near neighbours");
        for n in nearest {
            let j = ids
                .iter()
                .position(|&id| id == n.region as usize)
                .expect("nearest of a dot is a dot");
            assert_eq!(Some(&n.distance), expected.get(&(k, j)), "dots {k} and {j}");
        }
        let count = expected.keys().filter(|(a, _)| *a == k).count();
        assert_eq!(nearest.len(), count, "dot {k}");
    }
}

/// Writes the pictures of the synthetic patterns when `STEREOPSIS_PLOTS` names a directory.
#[test]
fn pictures_of_the_patterns() {
    let Some(dir) = std::env::var_os("STEREOPSIS_PLOTS") else {
        return;
    };
    let dir = std::path::PathBuf::from(dir);
    std::fs::create_dir_all(&dir).unwrap();
    for (name, image) in [
        ("sphere", sphere(64, 26.0)),
        ("dots", random_dots(66, 66, 7).0),
    ] {
        let ex = extract(&image, Side::Left, 0, &features::default_params());
        features::plot::arrows_picture(&image, &ex.arrows, 10)
            .save(dir.join(format!("{name}_arrows.png")))
            .unwrap();
        features::plot::regions_picture(&ex.grouping, &ex.network, 10)
            .save(dir.join(format!("{name}_regions.png")))
            .unwrap();
    }
}
