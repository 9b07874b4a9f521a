//! Thesis II E: the spatial network — OUTSIDE and INSIDE.
//!
//! R_a is OUTSIDE R_b if R_a is not enclosed by R_b and some cell of R_a is 4-adjacent to a
//! cell of R_b; R_a is INSIDE R_b if R_b is OUTSIDE R_a and R_a is not OUTSIDE R_b. So every
//! adjacent pair is related one of two ways: side by side (each OUTSIDE the other), or one
//! enclosing the other (the enclosed one INSIDE, the encloser OUTSIDE it).
//!
//! "Enclosed" is computed on the region adjacency graph plus one node for the world beyond the
//! image border: R encloses Q when every 4-connected path from Q to the border crosses R, i.e.
//! R is an articulation point separating Q from the border node. One depth-first search
//! (Tarjan's low-link) yields, for every region, its innermost encloser; the encloser chain
//! holds every region that encloses it. This equals "inside the closed BOUNDARY_TRACE", which
//! the property tests check.

use crate::trace::Padded;
use protocol::{Interval, Outsider, Span, TraceSpan};

/// Adjacency of regions in compressed rows; `border[r]`: region r touches the image border.
pub struct Adjacency {
    offsets: Vec<u32>,
    targets: Vec<u32>,
    pub border: Vec<bool>,
}

impl Adjacency {
    /// Builds the adjacency from each region's line intervals: the cells beside each interval
    /// and along the lines above and below it, each neighbour taken once per region (a stamp
    /// per region instead of sorting every contact).
    pub fn build(
        labels: &[u32],
        w: usize,
        h: usize,
        intervals: &[Interval],
        spans: &[Span],
    ) -> Self {
        let regions = spans.len();
        let mut stamp = vec![u32::MAX; regions];
        let mut offsets = Vec::with_capacity(regions + 1);
        let mut targets = Vec::with_capacity(8 * regions);
        let mut border = vec![false; regions];
        for (r, span) in spans.iter().enumerate() {
            let start = targets.len();
            offsets.push(start as u32);
            let me = r as u32;
            stamp[r] = me;
            let mut touch = |q: u32, targets: &mut Vec<u32>| {
                if stamp[q as usize] != me {
                    stamp[q as usize] = me;
                    targets.push(q);
                }
            };
            for iv in &intervals[span.range()] {
                let (y, a, b) = (iv.line as usize, iv.start as usize, iv.end as usize);
                let row = y * w;
                if a > 0 {
                    touch(labels[row + a - 1], &mut targets);
                }
                if b + 1 < w {
                    touch(labels[row + b + 1], &mut targets);
                }
                if y > 0 {
                    for &q in &labels[row - w + a..=row - w + b] {
                        touch(q, &mut targets);
                    }
                }
                if y + 1 < h {
                    for &q in &labels[row + w + a..=row + w + b] {
                        touch(q, &mut targets);
                    }
                }
                if y == 0 || y + 1 == h || a == 0 || b + 1 == w {
                    border[r] = true;
                }
            }
            targets[start..].sort_unstable();
        }
        offsets.push(targets.len() as u32);
        Adjacency {
            offsets,
            targets,
            border,
        }
    }

    /// The regions 4-adjacent to `r`, ascending.
    pub fn of(&self, r: u32) -> &[u32] {
        &self.targets[self.offsets[r as usize] as usize..self.offsets[r as usize + 1] as usize]
    }

    /// The number of (region, neighbour) pairs, each way round.
    pub fn contacts(&self) -> usize {
        self.targets.len()
    }

    pub fn len(&self) -> usize {
        self.border.len()
    }

    pub fn is_empty(&self) -> bool {
        self.border.is_empty()
    }
}

/// For every region, its innermost encloser (`None` if nothing encloses it).
pub fn enclosers(adjacency: &Adjacency) -> Vec<Option<u32>> {
    let n = adjacency.len();
    // Node 0 is the world beyond the border; region r is node r + 1. A node's neighbours are
    // the world (first, if it touches the border) and then its regions, ascending; the world's
    // are the border regions, ascending.
    let border: Vec<u32> = (0..n as u32)
        .filter(|&r| adjacency.border[r as usize])
        .collect();
    const UNSEEN: u32 = u32::MAX;
    let mut disc = vec![UNSEEN; n + 1];
    let mut low = vec![0u32; n + 1];
    let mut parent = vec![u32::MAX; n + 1];
    let mut preorder: Vec<u32> = Vec::with_capacity(n + 1);
    // (node, the next and the end of its neighbour regions, as indices into `targets`, or
    // into `border` for the world); the world as a neighbour is taken when the node is entered.
    let targets = &adjacency.targets;
    let mut stack: Vec<(u32, u32, u32)> = vec![(0, 0, border.len() as u32)];
    disc[0] = 0;
    preorder.push(0);
    while let Some(&mut (v, ref mut next, end)) = stack.last_mut() {
        if *next == end {
            stack.pop();
            if let Some(&(p, _, _)) = stack.last() {
                low[p as usize] = low[p as usize].min(low[v as usize]);
            }
            continue;
        }
        let r = if v == 0 {
            border[*next as usize]
        } else {
            targets[*next as usize]
        };
        *next += 1;
        let u = r as usize + 1;
        if disc[u] == UNSEEN {
            disc[u] = preorder.len() as u32;
            low[u] = disc[u];
            parent[u] = v;
            preorder.push(u as u32);
            // The world, a neighbour of every border region, was seen first of all.
            if adjacency.border[r as usize] && v != 0 {
                low[u] = 0;
            }
            let (from, to) = (
                adjacency.offsets[r as usize],
                adjacency.offsets[r as usize + 1],
            );
            stack.push((u as u32, from, to));
        } else if u as u32 != parent[v as usize] {
            low[v as usize] = low[v as usize].min(disc[u]);
        }
    }
    let mut encloser: Vec<Option<u32>> = vec![None; n + 1];
    for &v in preorder.iter().skip(1) {
        let p = parent[v as usize];
        encloser[v as usize] = if p != 0 && low[v as usize] >= disc[p as usize] {
            Some(p - 1)
        } else {
            encloser[p as usize]
        };
    }
    encloser.remove(0);
    encloser
}

/// Reusable memory of [`outsiders_into`].
pub struct OutsiderScratch {
    /// Per region, what the walk of the current region's trace knows of it (all zero for a
    /// region that is not one of its outsiders), so that a side of a trace pixel finds its
    /// outsider's state in one read.
    state: Vec<Touching>,
    /// The interface spans closed so far, each with the one its outsider closed before it (as
    /// `Touching::closed`).
    closed: Vec<(TraceSpan, u32)>,
}

/// An outsider of the region being walked: its index in the outsiders list plus one (0 for a
/// region that is not an outsider), its interface span being extended, and the last span it
/// closed (an index into `OutsiderScratch::closed` plus one, 0 for none).
#[derive(Debug, Clone, Copy)]
struct Touching {
    slot: u32,
    open: TraceSpan,
    closed: u32,
}

impl Touching {
    const NONE: Touching = Touching {
        slot: 0,
        open: TraceSpan { start: 0, len: 0 },
        closed: 0,
    };
}

impl OutsiderScratch {
    pub fn new(regions: usize) -> Self {
        OutsiderScratch {
            state: vec![Touching::NONE; regions],
            closed: Vec::new(),
        }
    }
}

/// Appends to `pool` one [`Outsider`] per region of `outsiders` (ascending), each with the
/// maximal runs of trace positions whose pixel is 4-adjacent to it (the interface substrings of
/// II E) appended to `interfaces`, in one walk along the trace over the framed labels.
pub fn outsiders_into(
    padded: &Padded,
    positions: &[(u32, u32)],
    outsiders: &[u32],
    scratch: &mut OutsiderScratch,
    interfaces: &mut Vec<TraceSpan>,
    pool: &mut Vec<Outsider>,
) {
    // A point (a trace of one position): every outsider touches its one pixel.
    if positions.len() == 1 {
        for &region in outsiders {
            pool.push(Outsider {
                region,
                interface: Span {
                    start: interfaces.len() as u32,
                    len: 1,
                },
            });
            interfaces.push(TraceSpan { start: 0, len: 1 });
        }
        return;
    }
    let (state, closed) = (&mut scratch.state, &mut scratch.closed);
    for (k, &q) in outsiders.iter().enumerate() {
        state[q as usize].slot = k as u32 + 1;
    }
    closed.clear();
    let four = padded.four();
    for (i, &(x, y)) in positions.iter().enumerate() {
        let at = padded.index(x, y);
        let i = i as u32;
        // West, east, north, south (Freeman 4, 0, 2, 6), those of another label only; the
        // frame (`u32::MAX`) has no state.
        let alike = padded.alike(at);
        for (step, bit) in four.into_iter().zip([4, 0, 2, 6]) {
            if alike & (1 << bit) != 0 {
                continue;
            }
            let label = padded.at(at.wrapping_add_signed(step));
            let Some(touching) = state.get_mut(label as usize) else {
                continue;
            };
            if touching.slot == 0 {
                continue;
            }
            let span = &mut touching.open;
            let end = span.start + span.len;
            if span.len > 0 && end == i {
                span.len += 1;
            } else if span.len == 0 || end != i + 1 {
                // Not a pixel already counted (it touches the neighbour on two sides): the
                // open span closes, and a new one opens.
                if span.len > 0 {
                    closed.push((*span, touching.closed));
                    touching.closed = closed.len() as u32;
                }
                *span = TraceSpan { start: i, len: 1 };
            }
        }
    }
    for &region in outsiders {
        let touching = std::mem::replace(&mut state[region as usize], Touching::NONE);
        let start = interfaces.len();
        if touching.open.len > 0 {
            interfaces.push(touching.open);
        }
        // Last closed first: reversed into trace order.
        let mut entry = touching.closed;
        while entry != 0 {
            let (span, before) = closed[entry as usize - 1];
            interfaces.push(span);
            entry = before;
        }
        interfaces[start..].reverse();
        pool.push(Outsider {
            region,
            interface: Span {
                start: start as u32,
                len: (interfaces.len() - start) as u32,
            },
        });
    }
}
