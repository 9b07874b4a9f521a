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

use protocol::{Outsider, Span, TraceSpan};

/// Adjacency of regions in compressed rows; `border[r]`: region r touches the image border.
pub struct Adjacency {
    offsets: Vec<u32>,
    targets: Vec<u32>,
    pub border: Vec<bool>,
}

impl Adjacency {
    pub fn build(labels: &[u32], w: usize, h: usize, regions: usize) -> Self {
        // Counting pass, filling pass, then sort and deduplicate each region's row in place.
        let mut count = vec![0u32; regions + 1];
        each_pair(labels, w, h, |a, b| {
            count[a as usize] += 1;
            count[b as usize] += 1;
        });
        let mut offsets = Vec::with_capacity(regions + 1);
        let mut total = 0u32;
        for &c in &count[..regions] {
            offsets.push(total);
            total += c;
        }
        offsets.push(total);
        let mut targets = vec![0u32; total as usize];
        let mut cursor = offsets.clone();
        each_pair(labels, w, h, |a, b| {
            targets[cursor[a as usize] as usize] = b;
            cursor[a as usize] += 1;
            targets[cursor[b as usize] as usize] = a;
            cursor[b as usize] += 1;
        });
        let mut write = 0usize;
        let mut compact_offsets = Vec::with_capacity(regions + 1);
        for r in 0..regions {
            let row = &mut targets[offsets[r] as usize..offsets[r + 1] as usize];
            row.sort_unstable();
            compact_offsets.push(write as u32);
            let mut last = u32::MAX;
            for k in offsets[r] as usize..offsets[r + 1] as usize {
                let t = targets[k];
                if t != last {
                    targets[write] = t;
                    write += 1;
                    last = t;
                }
            }
        }
        compact_offsets.push(write as u32);
        targets.truncate(write);
        let mut border = vec![false; regions];
        for x in 0..w {
            border[labels[x] as usize] = true;
            border[labels[(h - 1) * w + x] as usize] = true;
        }
        for y in 0..h {
            border[labels[y * w] as usize] = true;
            border[labels[y * w + w - 1] as usize] = true;
        }
        Adjacency {
            offsets: compact_offsets,
            targets,
            border,
        }
    }

    /// The regions 4-adjacent to `r`, ascending.
    pub fn of(&self, r: u32) -> &[u32] {
        &self.targets[self.offsets[r as usize] as usize..self.offsets[r as usize + 1] as usize]
    }

    pub fn len(&self) -> usize {
        self.border.len()
    }

    pub fn is_empty(&self) -> bool {
        self.border.is_empty()
    }
}

/// Calls `visit(a, b)` for every pair of 4-adjacent pixels in two different regions.
fn each_pair(labels: &[u32], w: usize, h: usize, mut visit: impl FnMut(u32, u32)) {
    for y in 0..h {
        let row = &labels[y * w..(y + 1) * w];
        for x in 0..w - 1 {
            if row[x] != row[x + 1] {
                visit(row[x], row[x + 1]);
            }
        }
        if y + 1 < h {
            let below = &labels[(y + 1) * w..(y + 2) * w];
            for x in 0..w {
                if row[x] != below[x] {
                    visit(row[x], below[x]);
                }
            }
        }
    }
}

/// For every region, its innermost encloser (`None` if nothing encloses it).
pub fn enclosers(adjacency: &Adjacency) -> Vec<Option<u32>> {
    let n = adjacency.len();
    // Node 0 is the world beyond the border; region r is node r + 1.
    let neighbours = |v: usize| -> Box<dyn Iterator<Item = usize> + '_> {
        if v == 0 {
            Box::new((0..n).filter(|&r| adjacency.border[r]).map(|r| r + 1))
        } else {
            let r = v - 1;
            let world = adjacency.border[r].then_some(0);
            Box::new(
                world
                    .into_iter()
                    .chain(adjacency.of(r as u32).iter().map(|&q| q as usize + 1)),
            )
        }
    };
    const UNSEEN: u32 = u32::MAX;
    let mut disc = vec![UNSEEN; n + 1];
    let mut low = vec![0u32; n + 1];
    let mut parent = vec![usize::MAX; n + 1];
    let mut preorder = Vec::with_capacity(n + 1);
    let mut stack: Vec<(usize, Box<dyn Iterator<Item = usize> + '_>)> = Vec::new();
    disc[0] = 0;
    low[0] = 0;
    preorder.push(0);
    stack.push((0, neighbours(0)));
    while let Some((v, iter)) = stack.last_mut() {
        let v = *v;
        match iter.next() {
            Some(u) if disc[u] == UNSEEN => {
                disc[u] = preorder.len() as u32;
                low[u] = disc[u];
                parent[u] = v;
                preorder.push(u);
                stack.push((u, neighbours(u)));
            }
            Some(u) => {
                if u != parent[v] {
                    low[v] = low[v].min(disc[u]);
                }
            }
            None => {
                stack.pop();
                if let Some((p, _)) = stack.last() {
                    low[*p] = low[*p].min(low[v]);
                }
            }
        }
    }
    let mut encloser: Vec<Option<u32>> = vec![None; n + 1];
    for &v in preorder.iter().skip(1) {
        let p = parent[v];
        encloser[v] = if p != 0 && low[v] >= disc[p] {
            Some((p - 1) as u32)
        } else {
            encloser[p]
        };
    }
    encloser.remove(0);
    encloser
}

/// True if `outer` encloses `region` (somewhere up its encloser chain).
pub fn encloses(enclosers: &[Option<u32>], outer: u32, region: u32) -> bool {
    let mut current = enclosers[region as usize];
    while let Some(e) = current {
        if e == outer {
            return true;
        }
        current = enclosers[e as usize];
    }
    false
}

/// Appends to `pool` one [`Outsider`] per region of `outsiders` (ascending), each with the
/// maximal runs of trace positions whose pixel is 4-adjacent to it (the interface substrings of
/// II E) appended to `interfaces`. `scratch` is reused between calls.
pub struct OutsiderScratch {
    /// Per region: index in the current `outsiders` list plus one, 0 if not an outsider.
    slot: Vec<u32>,
    events: Vec<(u32, u32)>,
}

impl OutsiderScratch {
    pub fn new(regions: usize) -> Self {
        OutsiderScratch {
            slot: vec![0; regions],
            events: Vec::new(),
        }
    }
}

#[allow(clippy::too_many_arguments)]
pub fn outsiders_into(
    labels: &[u32],
    w: usize,
    h: usize,
    positions: &[(u32, u32)],
    outsiders: &[u32],
    scratch: &mut OutsiderScratch,
    interfaces: &mut Vec<TraceSpan>,
    pool: &mut Vec<Outsider>,
) {
    for (k, &q) in outsiders.iter().enumerate() {
        scratch.slot[q as usize] = k as u32 + 1;
    }
    let events = &mut scratch.events;
    events.clear();
    for (i, &(x, y)) in positions.iter().enumerate() {
        let (x, y) = (x as usize, y as usize);
        let at = y * w + x;
        let mut visit = |label: u32| {
            let k = scratch.slot[label as usize];
            if k != 0 {
                events.push((k - 1, i as u32));
            }
        };
        if x > 0 {
            visit(labels[at - 1]);
        }
        if x + 1 < w {
            visit(labels[at + 1]);
        }
        if y > 0 {
            visit(labels[at - w]);
        }
        if y + 1 < h {
            visit(labels[at + w]);
        }
    }
    for &q in outsiders {
        scratch.slot[q as usize] = 0;
    }
    events.sort_unstable();
    events.dedup();
    let mut events = events.iter().peekable();
    for (k, &region) in outsiders.iter().enumerate() {
        let start = interfaces.len();
        while let Some(&(_, at)) = events.next_if(|(e, _)| *e == k as u32) {
            match interfaces[start..].last_mut() {
                Some(span) if span.start + span.len == at => span.len += 1,
                _ => interfaces.push(TraceSpan { start: at, len: 1 }),
            }
        }
        pool.push(Outsider {
            region,
            interface: Span {
                start: start as u32,
                len: (interfaces.len() - start) as u32,
            },
        });
    }
}
