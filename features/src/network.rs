//! Thesis II E: the spatial network — OUTSIDE and INSIDE.
//!
//! R_a is OUTSIDE R_b if R_a is not enclosed by R_b and some cell of R_a is 4-adjacent to a
//! cell of R_b; R_a is INSIDE R_b if R_b is OUTSIDE R_a and R_a is not OUTSIDE R_b. So every
//! adjacent pair is related one of two ways: side by side (each OUTSIDE the other), or one
//! enclosing the other (the enclosed one INSIDE, the encloser OUTSIDE it).
//!
//! "Enclosed": R encloses Q when every 4-connected path from Q to the image's border crosses R,
//! i.e. Q lies in a hole of R. This equals "inside the closed BOUNDARY_TRACE", which the
//! property tests check. Everything here comes from the traces, without the region adjacency
//! graph: the trace's own scan says which of its sides face the outside ([`enclosers`]), and one
//! walk along each trace finds the regions it touches ([`Walked`]).

use crate::trace::Padded;
use protocol::{Outsider, Span, TraceSpan};

/// What one walk along every trace finds: each region's outsiders, ascending, with the maximal
/// runs of trace positions whose pixel is 4-adjacent to each (the interface substrings of II E),
/// and each region's insiders, ascending; as pools and one span per region, the message's own.
///
/// Why the trace suffices: a neighbour that a region does not enclose lies beyond its outer
/// boundary, so it touches the trace; and a region's trace touches its encloser when they are
/// adjacent (it does not enclose its encloser). The regions a trace touches are then its
/// outsiders, and those of its insiders it touches where it is one pixel thick around a hole,
/// which the enclosers tell apart.
pub struct Walked {
    pub outsiders: Vec<Outsider>,
    pub outsider_spans: Vec<Span>,
    pub interfaces: Vec<TraceSpan>,
    pub insiders: Vec<u32>,
    pub insider_spans: Vec<Span>,
}

/// A region the walk of the current trace has touched: its interface span being extended (of
/// length 0 for a region not yet touched), and the last span it closed (an index into the
/// walk's closed spans plus one, 0 for none).
#[derive(Debug, Clone, Copy)]
struct Touching {
    open: TraceSpan,
    closed: u32,
}

impl Touching {
    const NONE: Touching = Touching {
        open: TraceSpan { start: 0, len: 0 },
        closed: 0,
    };
}

impl Walked {
    /// Walks every region's trace (`positions[position_spans[r]]`, region r's) over the framed
    /// labels it was traced on, with every region's innermost encloser ([`enclosers`]).
    pub fn walk(
        padded: &Padded,
        positions: &[(u32, u32)],
        position_spans: &[Span],
        enclosers: &[Option<u32>],
    ) -> Self {
        let n = position_spans.len();
        // Sized so that the pools rarely grow (and copy) while they are filled: on real images
        // about one outsider per trace position, and a fifth more interface spans.
        let room = positions.len() + 4 * n;
        let mut outsiders = Vec::with_capacity(room);
        let mut outsider_spans = Vec::with_capacity(n);
        let mut interfaces = Vec::with_capacity(room);
        // (encloser, insider), in the order of the insiders.
        let mut inside: Vec<(u32, u32)> = Vec::new();
        // Per region, what the walk of the current trace knows of it, so that a side of a trace
        // pixel finds its region's state in one read; reset for each region it touched.
        let mut state = vec![Touching::NONE; n];
        // The interface spans closed so far, each with the one its region closed before it.
        let mut closed: Vec<(TraceSpan, u32)> = Vec::new();
        let mut touched: Vec<u32> = Vec::new();
        let four = padded.four();
        for (r, span) in position_spans.iter().enumerate() {
            closed.clear();
            touched.clear();
            for (i, &(x, y)) in positions[span.range()].iter().enumerate() {
                let at = padded.index(x, y);
                let i = i as u32;
                // West, east, north, south (Freeman 4, 0, 2, 6), those of another label only;
                // the frame (`u32::MAX`) has no state. Written out, so that the four stay
                // unrolled.
                let alike = padded.alike(at);
                let mut side = |step: isize, bit: u8| {
                    if alike & (1 << bit) != 0 {
                        return;
                    }
                    let label = padded.at(at.wrapping_add_signed(step));
                    let Some(touching) = state.get_mut(label as usize) else {
                        return;
                    };
                    let span = &mut touching.open;
                    let end = span.start + span.len;
                    if span.len > 0 && end == i {
                        span.len += 1;
                    } else if span.len == 0 || end != i + 1 {
                        // Not a pixel already counted (it touches the region on two sides):
                        // the open span closes, and a new one opens.
                        if span.len > 0 {
                            closed.push((*span, touching.closed));
                            touching.closed = closed.len() as u32;
                        } else {
                            touched.push(label);
                        }
                        *span = TraceSpan { start: i, len: 1 };
                    }
                };
                side(four[0], 4);
                side(four[1], 0);
                side(four[2], 2);
                side(four[3], 6);
            }
            touched.sort_unstable();
            let (me, encloser) = (Some(r as u32), enclosers[r]);
            let start = outsiders.len();
            for &q in &touched {
                let touching = std::mem::replace(&mut state[q as usize], Touching::NONE);
                if Some(q) == encloser {
                    inside.push((q, r as u32));
                }
                if enclosers[q as usize] == me {
                    continue;
                }
                let first = interfaces.len();
                interfaces.push(touching.open);
                // Last closed first: reversed into trace order.
                let mut entry = touching.closed;
                while entry != 0 {
                    let (span, before) = closed[entry as usize - 1];
                    interfaces.push(span);
                    entry = before;
                }
                interfaces[first..].reverse();
                outsiders.push(Outsider {
                    region: q,
                    interface: Span {
                        start: first as u32,
                        len: (interfaces.len() - first) as u32,
                    },
                });
            }
            outsider_spans.push(Span {
                start: start as u32,
                len: (outsiders.len() - start) as u32,
            });
        }
        // The insiders grouped by encloser, each group in the order of the regions.
        let (insiders, insider_spans) = crate::grouped(n, inside.into_iter(), 0);
        Walked {
            outsiders,
            outsider_spans,
            interfaces,
            insiders,
            insider_spans,
        }
    }

    /// Whether regions `r` and `q` are 4-adjacent: every neighbour is an outsider or an insider.
    pub fn touch(&self, r: u32, q: u32) -> bool {
        self.outsiders[self.outsider_spans[r as usize].range()]
            .binary_search_by_key(&q, |o| o.region)
            .is_ok()
            || self.insiders[self.insider_spans[r as usize].range()]
                .binary_search(&q)
                .is_ok()
    }
}

/// For every region, its innermost encloser (`None` if nothing encloses it), from the region P
/// on the cell above its LOCATION, in the order of the regions (P's LOCATION comes first).
///
/// Why: Q's LOCATION is on Q's top line, so the cell above it reaches the top of the image
/// without crossing Q: Q encloses neither that cell nor P. A region R other than P that
/// encloses Q has the 4-adjacent P in the same hole, so it encloses P; and one that encloses P
/// encloses Q likewise (R is not Q). So Q's enclosers are P's, and P itself if P encloses Q:
/// unless the side between P and Q is one that P's outer trace found outside P. (The scan finds
/// only outside sides, and every one of them on some visit of its cell: Moore tracing with
/// Jacob's stopping rule goes round the whole outer boundary. The property tests' enclosure by
/// filling each trace checks both.) A LOCATION on the first line has nothing above it, and
/// nothing encloses the region.
///
/// `outer` is [`Characterization::outer`](crate::characterize::Characterization::outer).
pub fn enclosers(
    padded: &Padded,
    outer: &[u8],
    locations: impl Iterator<Item = (u32, u32)>,
) -> Vec<Option<u32>> {
    const SOUTH: u8 = 1 << 6;
    let mut encloser: Vec<Option<u32>> = Vec::new();
    for (x, y) in locations {
        encloser.push(if y == 0 {
            None
        } else {
            let above = padded.index(x, y - 1);
            let p = padded.at(above);
            if outer[above] & SOUTH != 0 {
                encloser[p as usize]
            } else {
                Some(p)
            }
        });
    }
    encloser
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Enclosers, insiders and contacts of a picture of labels (one character a region,
    /// numbered in the order of their first cells, as grouping numbers them).
    /// Per region: its innermost encloser, its insiders and its outsiders.
    type Relations = (Vec<Option<u32>>, Vec<Vec<u32>>, Vec<Vec<u32>>);

    fn network_of(rows: &[&str]) -> Relations {
        let (h, w) = (rows.len(), rows[0].len());
        let mut names: Vec<char> = Vec::new();
        let mut locations = Vec::new();
        let mut labels = Vec::new();
        for (y, row) in rows.iter().enumerate() {
            for (x, c) in row.chars().enumerate() {
                if !names.contains(&c) {
                    names.push(c);
                    locations.push((x as u32, y as u32));
                }
                labels.push(names.iter().position(|&n| n == c).unwrap() as u32);
            }
        }
        let padded = Padded::new(&labels, w, h);
        let mut outer = vec![0; padded.len()];
        let (mut codes, mut positions, mut spans) = (Vec::new(), Vec::new(), Vec::new());
        for (r, &at) in locations.iter().enumerate() {
            let start = positions.len();
            padded.trace_into(r as u32, at, &mut codes, &mut positions, &mut outer);
            spans.push(Span {
                start: start as u32,
                len: (positions.len() - start) as u32,
            });
        }
        let enclosers = enclosers(&padded, &outer, locations.into_iter());
        let walked = Walked::walk(&padded, &positions, &spans, &enclosers);
        (
            enclosers,
            walked
                .insider_spans
                .iter()
                .map(|s| walked.insiders[s.range()].to_vec())
                .collect(),
            walked
                .outsider_spans
                .iter()
                .map(|s| {
                    walked.outsiders[s.range()]
                        .iter()
                        .map(|o| o.region)
                        .collect()
                })
                .collect(),
        )
    }

    #[test]
    fn a_thin_ring_touches_its_insider_along_its_trace_and_still_encloses_it() {
        // 0 the world, 1 a ring one cell thick, 2 its hole.
        let (enclosers, insiders, outsiders) = network_of(&["00000", "01110", "01210", "01110"]);
        assert_eq!(enclosers, vec![None, None, Some(1)]);
        assert_eq!(insiders, vec![vec![], vec![2], vec![]]);
        // The hole touches the ring's trace, yet is an insider, not an outsider.
        assert_eq!(outsiders[1], vec![0]);
        assert_eq!(outsiders[2], vec![1]);
    }

    #[test]
    fn nested_rings_enclose_innermost_first() {
        let (enclosers, insiders, _) = network_of(&[
            "1111111", "1222221", "1233321", "1234321", "1233321", "1222221", "1111111",
        ]);
        assert_eq!(enclosers, vec![None, Some(0), Some(1), Some(2)]);
        assert_eq!(insiders, vec![vec![1], vec![2], vec![3], vec![]]);
    }

    #[test]
    fn a_region_enclosed_by_two_together_is_enclosed_by_neither() {
        // 2 and 3 together surround 4 within the ring 1 (itself within 0); neither alone
        // encloses it, so 4's innermost encloser is 1, which it does not touch: an insider of
        // no region.
        let (enclosers, insiders, outsiders) = network_of(&[
            "0000000", "0111110", "0123310", "0124310", "0122310", "0111110", "0000000",
        ]);
        assert_eq!(
            enclosers,
            vec![None, Some(0), Some(1), Some(1), Some(1)],
            "2 and 3 are in 1's hole, and 4 with them"
        );
        assert_eq!(insiders[0], vec![1]);
        assert_eq!(insiders[1], vec![2, 3]);
        assert!(insiders[2].is_empty() && insiders[3].is_empty());
        assert_eq!(outsiders[4], vec![2, 3]);
    }
}
