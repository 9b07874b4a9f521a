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

use crate::network::Adjacency;
use protocol::{ArrowDirection, Nearest};

/// The nearest links of every region, ascending by region.
pub fn nearest(
    labels: &[u32],
    w: usize,
    h: usize,
    traces: &[&[(u32, u32)]],
    enclosers: &[Option<u32>],
    adjacency: &Adjacency,
    reach: u32,
) -> Vec<Vec<Nearest>> {
    let n = traces.len();
    let mut found: Vec<Vec<Nearest>> = vec![Vec::new(); n];
    if reach >= 2 {
        for (r, positions) in traces.iter().enumerate() {
            let Some(medium) = enclosers[r] else { continue };
            for &(x, y) in positions.iter() {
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
                            found[r].push(Nearest {
                                region: label,
                                distance: k,
                            });
                            found[label as usize].push(Nearest {
                                region: r as u32,
                                distance: k,
                            });
                        }
                        break;
                    }
                }
            }
        }
    }
    for (r, list) in found.iter_mut().enumerate() {
        list.sort_unstable_by_key(|l| (l.region, l.distance));
        list.dedup_by_key(|l| l.region);
        let adjacent = adjacency.of(r as u32);
        list.retain(|l| adjacent.binary_search(&l.region).is_err());
    }
    found
}
