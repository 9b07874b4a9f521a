//! IV: "On a line by line basis, the east/west boundary of a match's region(s) in the left
//! image fuses with the east/west boundary of the match's region(s) in the right image. If the
//! match has multiple vertical parts, each part is considered separately" — the dotted outline
//! of a match in 3-space, as *rungs* (a west and an east point on one line) stacked into
//! *ladders* (rungs of one part on consecutive lines).
//!
//! Readings. On a line, a match's points are taken west to east; a west point followed by an
//! east point is one rung. A boundary fused on one side only (the other occluded or
//! dissolved by the ordering) gives a rung of one point: it still places that line of the
//! part in space. A rung continues the ladder of the line above when their left-column spans
//! overlap one to one; where a part splits or merges, new ladders start.

use protocol::FusedPoint;

/// A point of the outline in stereo space: line, left column and disparity (fractional once
/// welded to a neighbour's).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StereoVertex {
    pub line: f64,
    pub column_left: f64,
    pub disparity: f64,
}

impl StereoVertex {
    pub fn of(p: &FusedPoint) -> Self {
        StereoVertex {
            line: p.line as f64,
            column_left: p.column_left as f64,
            disparity: (p.column_left - p.column_right) as f64,
        }
    }
}

/// A west and an east vertex of one part on one line.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Rung {
    pub line: u32,
    pub west: u32,
    pub east: u32,
    /// Left columns of the two ends.
    pub west_column: u32,
    pub east_column: u32,
    /// The steregion the rung models.
    pub owner: u32,
    /// For a rung that reaches out to a neighbour (`scope`), that neighbour; a ladder holds the
    /// rungs of one (owner, partner).
    pub partner: Option<u32>,
}

impl Rung {
    pub fn key(&self) -> (u32, u32) {
        (self.owner, self.partner.map_or(u32::MAX, |p| p))
    }
}

/// The rungs of one steregion's kept points (by line, then west to east), with `vertex`
/// giving each point's vertex.
pub fn rungs_of(
    owner: u32,
    points: &[FusedPoint],
    vertex: &mut impl FnMut(&FusedPoint) -> u32,
) -> Vec<Rung> {
    let mut rungs = Vec::new();
    let mut pending: Option<&FusedPoint> = None;
    let mut push = |w: &FusedPoint, e: Option<&FusedPoint>, rungs: &mut Vec<Rung>| {
        let west = vertex(w);
        let (east, east_column) = match e {
            Some(e) => (vertex(e), e.column_left),
            None => (west, w.column_left),
        };
        rungs.push(Rung {
            line: w.line,
            west,
            east,
            west_column: w.column_left,
            east_column,
            owner,
            partner: None,
        });
    };
    for p in points {
        if let Some(w) = pending.take() {
            if w.line == p.line && p.east && p.column_left >= w.column_left {
                push(w, Some(p), &mut rungs);
                continue;
            }
            push(w, None, &mut rungs);
        }
        if p.east {
            push(p, None, &mut rungs);
        } else {
            pending = Some(p);
        }
    }
    if let Some(w) = pending {
        push(w, None, &mut rungs);
    }
    rungs
}

/// Stacks rungs into ladders: each ladder is a list of rung indices on consecutive lines,
/// top to bottom. Deterministic: ladders come out ordered by (key, first line, column).
pub fn ladders(rungs: &[Rung]) -> Vec<Vec<usize>> {
    // (The keys made once and the index among them, so that an unstable sort gives the stable
    // order.)
    let mut keyed: Vec<_> = (0..rungs.len())
        .map(|i| (rungs[i].key(), rungs[i].line, rungs[i].west_column, i))
        .collect();
    keyed.sort_unstable();
    let order: Vec<usize> = keyed.into_iter().map(|(.., i)| i).collect();
    let mut ladders: Vec<Vec<usize>> = Vec::new();
    // Ladders open on the previous line of the current key: (ladder, rung).
    let mut open: Vec<(usize, usize)> = Vec::new();
    let mut current: Vec<(usize, usize)> = Vec::new();
    let overlaps =
        |a: &Rung, b: &Rung| a.west_column <= b.east_column && b.west_column <= a.east_column;
    let mut k = 0;
    while k < order.len() {
        // One line of one key.
        let first = &rungs[order[k]];
        let mut end = k;
        while end < order.len()
            && rungs[order[end]].key() == first.key()
            && rungs[order[end]].line == first.line
        {
            end += 1;
        }
        let line_rungs = &order[k..end];
        open.retain(|&(_, r)| rungs[r].key() == first.key() && rungs[r].line + 1 == first.line);
        current.clear();
        for &r in line_rungs {
            let above: Vec<usize> = open
                .iter()
                .filter(|&&(_, o)| overlaps(&rungs[o], &rungs[r]))
                .map(|&(l, _)| l)
                .collect();
            let continues = match above.as_slice() {
                [l] => {
                    let o = open.iter().find(|&&(m, _)| m == *l).unwrap().1;
                    line_rungs
                        .iter()
                        .filter(|&&s| overlaps(&rungs[o], &rungs[s]))
                        .count()
                        == 1
                }
                _ => false,
            };
            if continues {
                ladders[above[0]].push(r);
                current.push((above[0], r));
            } else {
                ladders.push(vec![r]);
                current.push((ladders.len() - 1, r));
            }
        }
        std::mem::swap(&mut open, &mut current);
        k = end;
    }
    ladders
}

#[cfg(test)]
mod tests {
    use super::*;

    fn point(line: u32, l: u32, r: u32, east: bool) -> FusedPoint {
        FusedPoint {
            line,
            column_left: l,
            column_right: r,
            east,
        }
    }

    #[test]
    fn west_east_pairs_are_rungs_and_lone_points_rungs_of_one() {
        let points = [
            point(0, 2, 1, false),
            point(0, 5, 4, true),
            point(1, 6, 5, true),
            point(2, 2, 1, false),
        ];
        let mut n = 0;
        let rungs = rungs_of(7, &points, &mut |_| {
            n += 1;
            n - 1
        });
        assert_eq!(rungs.len(), 3);
        assert_eq!((rungs[0].west_column, rungs[0].east_column), (2, 5));
        assert_eq!(rungs[1].west, rungs[1].east);
        assert_eq!(rungs[2].line, 2);
    }

    #[test]
    fn a_part_that_splits_starts_new_ladders() {
        let r = |line, w, e| Rung {
            line,
            west: 0,
            east: 0,
            west_column: w,
            east_column: e,
            owner: 0,
            partner: None,
        };
        // Lines 0–1 one interval, line 2 two intervals (a hole), line 3 one again.
        let rungs = [
            r(0, 0, 10),
            r(1, 0, 10),
            r(2, 0, 3),
            r(2, 7, 10),
            r(3, 0, 10),
            r(4, 1, 9),
        ];
        let ladders = ladders(&rungs);
        assert_eq!(ladders, vec![vec![0, 1], vec![2], vec![3], vec![4, 5]]);
    }
}
