//! Issue 14, item 3: the holes of the checked map. Speckles (pieces too small to be a surface)
//! made unknown, the right surface's gaps of a pixel or two closed, and the unknown pixels
//! filled from the background (see [`super::Fill`]).

use protocol::pfm::DisparityMap;

/// [`super::filled`], the strip along the right image's edge `edge_margin` pixels wide (see
/// [`super::RefineParams::edge_margin`]), with the south sweep made in `south` and a line of
/// the east and north ones in `lines`.
pub(super) fn filled_with(
    map: &DisparityMap,
    edge_margin: i64,
    south: &mut Vec<f32>,
    lines: &mut Vec<f32>,
) -> DisparityMap {
    let (w, h) = (map.width as usize, map.height as usize);
    if w == 0 || h == 0 {
        return map.clone();
    }
    let v = &map.values;
    // The nearest known disparity in each of the four directions: south by a sweep up the
    // image (carrying a line of what each column saw last, every pixel written), then line by
    // line down it east by a sweep along the line, and west and north as they come.
    south.resize(w * h, f32::INFINITY);
    lines.clear();
    lines.resize(3 * w, f32::INFINITY);
    let (east, rest) = lines.split_at_mut(w);
    let (north, west) = rest.split_at_mut(w);
    for y in (0..h).rev() {
        let (line, out) = (&v[y * w..][..w], &mut south[y * w..][..w]);
        for ((s, &d), o) in north.iter_mut().zip(line).zip(out) {
            if d.is_finite() {
                *s = d;
            }
            *o = *s;
        }
    }
    north.fill(f32::INFINITY);
    west.fill(f32::INFINITY);
    let mut values = v.clone();
    for (y, filled) in values.chunks_exact_mut(w).enumerate() {
        let line = &v[y * w..][..w];
        let mut seen = f32::INFINITY;
        for (e, &d) in east.iter_mut().zip(line).rev() {
            *e = seen;
            if d.is_finite() {
                seen = d;
            }
        }
        seen = f32::INFINITY;
        for (o, &d) in west.iter_mut().zip(line) {
            *o = seen;
            if d.is_finite() {
                seen = d;
            }
        }
        // (Without a branch per pixel, whether known or not: it runs as vectors.)
        let south = &south[y * w..][..w];
        for x in 0..w {
            let (d, west, east, up, down) = (line[x], west[x], east[x], north[x], south[x]);
            // West of the right image's left edge at the disparity of the surface east of it,
            // or so near it that the signatures of the box about the partner are clipped by
            // the edge (x < d + the box's and the census's radii), the search cannot find the
            // pixel at that disparity, and that surface is the only one beside it: it goes on
            // to the image's edge. (Above and below such a strip lie other surfaces, whose vote
            // would draw stripes down it.)
            let strip = east.is_finite() && (x as f32) < east + edge_margin as f32;
            // The lower median of the known ones among the four (the unknown, +inf, sort
            // last): of one or two the least, the farther (the occluded background); of three
            // or four the second, a vote that one stray neighbour does not carry.
            let (a, b) = (west.min(east), west.max(east));
            let (c, e) = (up.min(down), up.max(down));
            let (least, second) = (a.min(c), a.max(c).min(b.min(e)));
            let known = [west, east, up, down]
                .iter()
                .filter(|d| d.is_finite())
                .count();
            let fill = if strip {
                east
            } else if known >= 3 {
                second
            } else {
                least
            };
            let here = d.is_finite();
            north[x] = if here { d } else { up };
            filled[x] = if here { d } else { fill };
        }
    }
    DisparityMap {
        width: map.width,
        height: map.height,
        values,
    }
}

/// Pixels of connected pieces (4-neighbours within `step` of each other) smaller than
/// `smallest` pixels become unknown.
///
/// By runs, in one sweep down the image: a run is a line's stretch of known pixels each within
/// `step` of the one before; it joins (union-find) each run above it that it touches within
/// `step`. The pieces are then their runs' sets, and a piece's size the sum of its runs'
/// lengths: the pieces a flood fill would find, read in order rather than at random.
pub(super) fn remove_speckles(
    values: &mut [f32],
    (w, h): (usize, usize),
    smallest: usize,
    step: f32,
    (runs, parents, above): (&mut Vec<(usize, usize)>, &mut Vec<u32>, &mut Vec<u32>),
) {
    fn root(parents: &mut [u32], mut r: u32) -> u32 {
        while parents[r as usize] != r {
            let up = parents[parents[r as usize] as usize];
            parents[r as usize] = up;
            r = up;
        }
        r
    }
    runs.clear();
    parents.clear();
    above.clear();
    above.resize(2 * w, u32::MAX);
    let (above, here) = above.split_at_mut(w);
    let near = |a: f32, b: f32| (a - b).abs() <= step;
    for y in 0..h {
        let line = &values[y * w..][..w];
        let previous = y.checked_sub(1).map(|p| &values[p * w..][..w]);
        let mut joined = (u32::MAX, u32::MAX);
        for x in 0..w {
            let d = line[x];
            if !d.is_finite() {
                here[x] = u32::MAX;
                continue;
            }
            // The run of the pixel west, or a new one.
            let run = if x > 0 && here[x - 1] != u32::MAX && near(d, line[x - 1]) {
                let run = here[x - 1];
                runs[run as usize].1 += 1;
                run
            } else {
                let run = runs.len() as u32;
                runs.push((y * w + x, 1));
                parents.push(run);
                run
            };
            here[x] = run;
            // Joined to the run above where this pixel touches it (once per pair of runs).
            if let Some(previous) = previous {
                let up = above[x];
                if up != u32::MAX && joined != (run, up) && near(d, previous[x]) {
                    joined = (run, up);
                    let (a, b) = (root(parents, run), root(parents, up));
                    if a != b {
                        parents[a.max(b) as usize] = a.min(b);
                    }
                }
            }
        }
        above.copy_from_slice(here);
    }
    // Each piece's size at its root, then the small pieces' runs made unknown.
    let mut sizes = vec![0usize; runs.len()];
    for (r, &(_, len)) in runs.iter().enumerate() {
        sizes[root(parents, r as u32) as usize] += len;
    }
    for (r, &(start, len)) in runs.iter().enumerate() {
        if sizes[root(parents, r as u32) as usize] < smallest {
            values[start..start + len].fill(f32::INFINITY);
        }
    }
}

/// Gaps of at most `widest` unknown pixels between two known ones take the farther of them;
/// the unknown ones left are +inf.
pub(super) fn close_small_gaps(row: &mut [f32], widest: usize) {
    let mut last: Option<usize> = None;
    for x in 0..row.len() {
        if !row[x].is_finite() {
            row[x] = f32::INFINITY;
            continue;
        }
        if let Some(a) = last {
            if x - a > 1 && x - a - 1 <= widest {
                let v = row[a].min(row[x]);
                row[a + 1..x].fill(v);
            }
        }
        last = Some(x);
    }
}

#[cfg(test)]
mod tests {
    use super::super::testing::map;
    use super::*;

    fn filled(map: &DisparityMap) -> DisparityMap {
        let margin = super::super::RefineParams::default().edge_margin(map.width);
        filled_with(map, margin, &mut Vec::new(), &mut Vec::new())
    }

    #[test]
    fn the_background_fills_a_gap_with_the_farther_side() {
        let m = map(6, 1, |x, _| match x {
            0 => 9.0,
            4 => 3.0,
            _ => f32::INFINITY,
        });
        assert_eq!(filled(&m).values, vec![9.0, 3.0, 3.0, 3.0, 3.0, 3.0]);
    }

    #[test]
    fn the_strip_the_right_camera_cannot_see_takes_the_surface_east_of_it() {
        // A far surface (1 px) along the top; below it a near one (5 px) from column 2 on. The
        // pixels west of it are beyond the right image's edge at 5 px: they take the near
        // surface, not the far one above them.
        let m = map(4, 3, |x, y| match (x, y) {
            (_, 0) => 1.0,
            (0 | 1, _) => f32::INFINITY,
            _ => 5.0,
        });
        let f = filled(&m);
        for y in 1..3 {
            assert_eq!((f.get(0, y), f.get(1, y)), (5.0, 5.0), "line {y}");
        }
    }

    #[test]
    fn the_pixels_whose_box_is_clipped_by_the_right_image_take_the_surface_east_of_them() {
        // As above, with the near surface (4 px) from column 10 on, and a hole at 9: columns 4
        // to 8 are in the right image at 4 px, but the signatures of a box about their
        // partners (columns 0 to 4) are clipped by its edge; column 9's are not, and it takes
        // the lower median (the far surface above it). (450 wide: the default box's radius
        // is 2, its margin with the census's 5.)
        let m = map(450, 3, |x, y| match (x, y) {
            (_, 0) => 1.0,
            (0..=9, _) => f32::INFINITY,
            _ => 4.0,
        });
        let f = filled(&m);
        for y in 1..3 {
            for x in 0..9 {
                assert_eq!(f.get(x, y), 4.0, "({x}, {y})");
            }
            assert_eq!(f.get(9, y), 1.0, "(9, {y})");
        }
    }

    #[test]
    fn a_hole_takes_the_lower_median_of_its_four_neighbours() {
        // A hole at (15, 1) of an 18×3 map (the right camera sees it, and its box unclipped):
        // west 2, east 8, north 5, south 6.
        let m = map(18, 3, |x, y| match (x, y) {
            (14, 1) => 2.0,
            (16, 1) => 8.0,
            (15, 0) => 5.0,
            (15, 2) => 6.0,
            _ => f32::INFINITY,
        });
        assert_eq!(filled(&m).get(15, 1), 5.0);
    }

    #[test]
    fn a_speckle_is_removed_and_a_surface_kept() {
        // A 2×2 piece at 9 px inside a 6×6 surface at 3 px: smaller than 5 pixels, it goes.
        let mut values: Vec<f32> = (0..36)
            .map(|i| {
                if [14, 15, 20, 21].contains(&i) {
                    9.0
                } else {
                    3.0
                }
            })
            .collect();
        let buffers = (&mut Vec::new(), &mut Vec::new(), &mut Vec::new());
        remove_speckles(&mut values, (6, 6), 5, 1.0, buffers);
        assert!([14, 15, 20, 21].iter().all(|&i| values[i].is_infinite()));
        assert_eq!(values.iter().filter(|v| v.is_finite()).count(), 32);
    }

    #[test]
    fn the_pieces_by_runs_are_the_flooded_ones() {
        // Random maps of a few levels with holes (U-shapes, spirals and joins from below
        // among them): the pixels kept are those a flood fill keeps.
        let (w, h) = (23usize, 19usize);
        let mut next = super::super::testing::xorshift(0x2545_f491_4f6c_dd1d);
        for smallest in [2, 5, 12, 40] {
            let values: Vec<f32> = (0..w * h)
                .map(|_| match next() % 5 {
                    0 => f32::INFINITY,
                    k => k as f32 * 0.8,
                })
                .collect();
            let mut fast = values.clone();
            let buffers = (&mut Vec::new(), &mut Vec::new(), &mut Vec::new());
            remove_speckles(&mut fast, (w, h), smallest, 1.0, buffers);
            // The flood fill.
            let mut flooded = values.clone();
            let mut seen = vec![false; w * h];
            for start in 0..w * h {
                if !values[start].is_finite() || seen[start] {
                    continue;
                }
                let (mut stack, mut piece) = (vec![start], Vec::new());
                seen[start] = true;
                while let Some(i) = stack.pop() {
                    piece.push(i);
                    let (x, y) = (i % w, i / w);
                    let neighbours = [
                        (x > 0).then(|| i - 1),
                        (x + 1 < w).then_some(i + 1),
                        (y > 0).then(|| i - w),
                        (y + 1 < h).then_some(i + w),
                    ];
                    for j in neighbours.into_iter().flatten() {
                        if !seen[j] && values[j].is_finite() && (values[j] - values[i]).abs() <= 1.0
                        {
                            seen[j] = true;
                            stack.push(j);
                        }
                    }
                }
                if piece.len() < smallest {
                    piece.iter().for_each(|&i| flooded[i] = f32::INFINITY);
                }
            }
            let bits = |v: &[f32]| v.iter().map(|v| v.to_bits()).collect::<Vec<_>>();
            assert_eq!(bits(&fast), bits(&flooded), "smallest {smallest}");
        }
    }
}
