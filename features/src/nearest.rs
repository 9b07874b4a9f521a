//! Thesis Appendix 2: completing the spatial network with the *nearest* relation.
//!
//! "Instead of looking only one image cell beyond R's boundary, a multi-cell search could be
//! made perpendicular to the boundary until a neighbor's boundary is encountered." From every
//! pixel of R's boundary trace, in each of the four directions whose first cell is not R, the
//! search steps on while it stays within R's encloser (the region A of the thesis's figure,
//! across which B's boundary is visible), up to `reach` cells; the first cell of another
//! region ends it, and that region is *nearest* R at the separation distance (the number of
//! steps). A search that leaves the image or comes back into R finds nothing.
//!
//! Reading chosen: distance 1 "is simply the old outside relation", already held by
//! OUTSIDERS/INSIDERS, so only distances ≥ 2 between non-adjacent regions are recorded; the
//! relation is made symmetric with the smaller distance, so that two dots each see the other.

use crate::network::Walked;
use protocol::{ArrowDirection, Nearest, Span};

/// The nearest links of every region, ascending by region: a pool and one span per region.
/// `positions[position_spans[r]]` are the trace pixels of region r.
#[allow(clippy::too_many_arguments)]
pub fn nearest(
    labels: &[u32],
    w: usize,
    h: usize,
    positions: &[(u32, u32)],
    position_spans: &[Span],
    enclosers: &[Option<u32>],
    walked: &Walked,
    reach: u32,
) -> (Vec<Nearest>, Vec<Span>) {
    let n = position_spans.len();
    // (region, other, distance), both ways round.
    let mut found: Vec<(u32, u32, u32)> = Vec::new();
    if reach >= 2 {
        for (r, span) in position_spans.iter().enumerate() {
            let Some(medium) = enclosers[r] else { continue };
            for &(x, y) in &positions[span.range()] {
                for direction in ArrowDirection::ALL {
                    let (dy, dx) = direction.delta();
                    let (mut cx, mut cy) = (x as i64, y as i64);
                    for k in 1..=reach {
                        cx += dx as i64;
                        cy += dy as i64;
                        if cx < 0 || cy < 0 || cx as usize >= w || cy as usize >= h {
                            break;
                        }
                        let label = labels[cy as usize * w + cx as usize];
                        if label == medium {
                            continue;
                        }
                        if k >= 2 && label != r as u32 {
                            found.push((r as u32, label, k));
                            found.push((label, r as u32, k));
                        }
                        break;
                    }
                }
            }
        }
    }
    found.sort_unstable();
    // The smallest distance of each pair comes first; pairs that also touch are already related.
    found.dedup_by_key(|&mut (r, l, _)| (r, l));
    found.retain(|&(r, l, _)| !walked.touch(r, l));
    let mut pool = Vec::with_capacity(found.len());
    let mut spans = Vec::with_capacity(n);
    let mut entries = found.iter().peekable();
    for r in 0..n as u32 {
        let start = pool.len();
        while let Some(&(_, region, distance)) = entries.next_if(|(e, _, _)| *e == r) {
            pool.push(Nearest { region, distance });
        }
        spans.push(Span {
            start: start as u32,
            len: (pool.len() - start) as u32,
        });
    }
    (pool, spans)
}
