//! IV, Imposing order: the filter that removes matches out of west-to-east order (the
//! illusionary surfaces of III C), and the refinement the thesis recommends but did not
//! build: dissolving only the disorderly boundaries, line by line.
//!
//! Reading. Two fused boundary points on one line are *out of order* when their left columns
//! and their right columns are in opposite orders (strictly: one is west of the other in the
//! left image and east of it in the right). Equal columns in one image are not a reversal
//! (one ray seeing two surfaces is occlusion, not disorder). The fixed points of each line
//! are kept sorted; they form a chain whose right columns never decrease, so a candidate is
//! in order exactly when it lies between its west and east neighbours in the chain.

use protocol::{FusedPoint, Fusion};

/// Which of the thesis's two orderings 3-BUILD imposes.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum OrderRule {
    /// The thesis's filter: a match out of order with any fixed match is dropped whole.
    WholeMatches,
    /// The refinement: only the boundary points out of order are dissolved, line by line.
    #[default]
    Boundaries,
}

/// The fixed points of every line, sorted by (column_L, column_R).
struct FixedLines {
    lines: Vec<Vec<(u32, u32)>>,
}

impl FixedLines {
    fn new(height: u32) -> Self {
        FixedLines {
            lines: vec![Vec::new(); height as usize],
        }
    }

    fn in_order(&self, p: &FusedPoint) -> bool {
        let line = &self.lines[p.line as usize];
        let west = line.partition_point(|&(l, _)| l < p.column_left);
        let east = line.partition_point(|&(l, _)| l <= p.column_left);
        let after_west = west == 0 || line[west - 1].1 <= p.column_right;
        let before_east = east == line.len() || p.column_right <= line[east].1;
        after_west && before_east
    }

    fn fix(&mut self, p: &FusedPoint) {
        let line = &mut self.lines[p.line as usize];
        let at = line.partition_point(|&q| q <= (p.column_left, p.column_right));
        line.insert(at, (p.column_left, p.column_right));
    }
}

/// The points of every steregion that survive the ordering, indexed like `fusion.steregions`.
///
/// Steps 1–4 of IV: matches are taken by total doubt, least first (ties by index, so the
/// result is deterministic), and each is fixed unless it is out of order with what is fixed.
pub fn impose_order(fusion: &Fusion, rule: OrderRule) -> Vec<Vec<FusedPoint>> {
    let mut order: Vec<usize> = (0..fusion.steregions.len()).collect();
    order.sort_by(|&a, &b| {
        let (da, db) = (
            fusion.steregions[a].total_doubt,
            fusion.steregions[b].total_doubt,
        );
        da.total_cmp(&db).then(a.cmp(&b))
    });
    let mut fixed = FixedLines::new(fusion.height);
    let mut kept = vec![Vec::new(); fusion.steregions.len()];
    for s in order {
        let points = fusion.points_of(s);
        let survivors: Vec<FusedPoint> = match rule {
            OrderRule::WholeMatches => {
                if points.iter().all(|p| fixed.in_order(p)) {
                    points.to_vec()
                } else {
                    Vec::new()
                }
            }
            OrderRule::Boundaries => points
                .iter()
                .filter(|p| fixed.in_order(p))
                .copied()
                .collect(),
        };
        for p in &survivors {
            fixed.fix(p);
        }
        kept[s] = survivors;
    }
    kept
}

#[cfg(test)]
mod tests {
    use super::*;
    use protocol::{Span, SteregionRecord};

    /// A fusion of one-line matches, each (doubt, [(column_L, column_R)...]) on line 0.
    pub(crate) fn one_line(matches: &[(f32, &[(u32, u32)])]) -> Fusion {
        let mut fusion = Fusion {
            frame: 0,
            width: 100,
            height: 1,
            max_disparity: 50,
            steregions: Vec::new(),
            parts: Vec::new(),
            points: Vec::new(),
            unfused_left: Vec::new(),
            unfused_right: Vec::new(),
            subpixel: Vec::new(),
            images: None,
            block: 1,
        };
        for (k, (doubt, points)) in matches.iter().enumerate() {
            let start = fusion.points.len() as u32;
            for (i, &(l, r)) in points.iter().enumerate() {
                fusion.points.push(FusedPoint {
                    line: 0,
                    column_left: l,
                    column_right: r,
                    east: i % 2 == 1,
                });
            }
            fusion.parts.extend([k as u32, k as u32]);
            fusion.steregions.push(SteregionRecord {
                left_parts: Span {
                    start: 2 * k as u32,
                    len: 1,
                },
                right_parts: Span {
                    start: 2 * k as u32 + 1,
                    len: 1,
                },
                local_doubt: *doubt,
                total_doubt: *doubt,
                minimum_disparity: 0,
                points: Span {
                    start,
                    len: points.len() as u32,
                },
            });
        }
        fusion
    }

    #[test]
    fn the_doubtful_match_out_of_order_is_dropped() {
        // 1 2 | 3 in the left, the doubtful match pairs left 40..45 with right 5..10: reversed
        // against the match at left 10..15 / right 8..12.
        let fusion = one_line(&[(1.0, &[(10, 8), (15, 12)]), (5.0, &[(40, 5), (45, 10)])]);
        for rule in [OrderRule::WholeMatches, OrderRule::Boundaries] {
            let kept = impose_order(&fusion, rule);
            assert_eq!(kept[0].len(), 2);
            assert!(kept[1].is_empty(), "{rule:?}");
        }
    }

    #[test]
    fn boundaries_dissolve_only_the_disorderly_border() {
        // A large match whose east border (left 60, right 20) crosses a fixed match at left
        // 50 / right 30; its west border (left 5, right 1) is in order.
        let fusion = one_line(&[(1.0, &[(50, 30), (55, 35)]), (5.0, &[(5, 1), (60, 20)])]);
        let whole = impose_order(&fusion, OrderRule::WholeMatches);
        assert!(whole[1].is_empty());
        let lines = impose_order(&fusion, OrderRule::Boundaries);
        assert_eq!(lines[1].len(), 1);
        assert_eq!((lines[1][0].column_left, lines[1][0].column_right), (5, 1));
    }

    #[test]
    fn equal_columns_are_occlusion_not_disorder() {
        let fusion = one_line(&[(1.0, &[(20, 10)]), (2.0, &[(20, 15)]), (3.0, &[(30, 15)])]);
        let kept = impose_order(&fusion, OrderRule::WholeMatches);
        assert!(kept.iter().all(|k| k.len() == 1));
    }
}
