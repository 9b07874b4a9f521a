//! Disjoint sets of runs of cells, with cannot-link constraints: the bookkeeping under the
//! grouping of II C. A constraint (u, v) forbids any union that would put u and v in one
//! region; the diagonal rule uses it so that regions never intersect (see `grouping`). Each
//! element is a run of cells (`grouping`), and a set's size counts cells.
//!
//! A region's root is always its smallest element (its LOCATION in raster order), so every
//! element's parent precedes it and one forward pass resolves all roots. Each root keeps its constraints
//! as an intrusive list (O(1) concatenation on a union); a constraint sits in the lists of both
//! its elements' regions, each entry naming the element at the other end.

/// "No entry": list entries are numbered from 1, so that zeroed memory is empty lists.
const NIL: u32 = 0;

pub(crate) struct UnionFind {
    parent: Vec<u32>,
    size: Vec<u32>,
    /// Per root: first and last entry of its constraint list, and the list's length.
    head: Vec<u32>,
    tail: Vec<u32>,
    count: Vec<u32>,
    /// Per entry (index − 1): the element at the other end of the constraint, and the next entry.
    other: Vec<u32>,
    next: Vec<u32>,
}

impl UnionFind {
    /// One element per size (in cells), each a set of its own.
    pub(crate) fn from_sizes(sizes: impl Iterator<Item = u32>) -> Self {
        let size: Vec<u32> = sizes.collect();
        let n = size.len();
        UnionFind {
            parent: (0..n as u32).collect(),
            size,
            head: vec![NIL; n],
            tail: vec![NIL; n],
            count: vec![0; n],
            other: Vec::new(),
            next: Vec::new(),
        }
    }

    /// `n` elements of one cell each.
    #[cfg(test)]
    pub(crate) fn new(n: usize) -> Self {
        Self::from_sizes(std::iter::repeat_n(1, n))
    }

    pub(crate) fn len(&self) -> usize {
        self.parent.len()
    }

    pub(crate) fn find(&mut self, mut x: u32) -> u32 {
        while self.parent[x as usize] != x {
            let grand = self.parent[self.parent[x as usize] as usize];
            self.parent[x as usize] = grand;
            x = grand;
        }
        x
    }

    /// Every element's root, by one forward pass that points each element straight at its root
    /// (valid because parents precede their children).
    pub(crate) fn roots(&mut self) -> &[u32] {
        for i in 0..self.parent.len() {
            let p = self.parent[i] as usize;
            self.parent[i] = self.parent[p];
        }
        &self.parent
    }

    /// True if `x` is a region of one cell (one element of one cell).
    pub(crate) fn is_singleton(&self, x: u32) -> bool {
        // Both read, so that a loop of it needs no branch.
        (self.parent[x as usize] == x) & (self.size[x as usize] == 1)
    }

    pub(crate) fn size_of_root(&self, root: u32) -> u32 {
        self.size[root as usize]
    }

    /// Forbids `u` and `v` from ever sharing a region. If they already share one (the union
    /// that asked for the constraint joined them), it could never bind: nothing is kept.
    pub(crate) fn forbid(&mut self, u: u32, v: u32) {
        let (ru, rv) = (self.find(u), self.find(v));
        if ru == rv {
            return;
        }
        self.push(ru, v);
        self.push(rv, u);
    }

    /// Adds to `root`'s list an entry naming `other_end`.
    fn push(&mut self, root: u32, other_end: u32) {
        self.other.push(other_end);
        self.next.push(self.head[root as usize]);
        let entry = self.other.len() as u32;
        if self.head[root as usize] == NIL {
            self.tail[root as usize] = entry;
        }
        self.head[root as usize] = entry;
        self.count[root as usize] += 1;
    }

    /// True if some constraint forbids merging the regions of roots `ra` and `rb`: an entry of
    /// the shorter list whose other end lies in the other region.
    fn forbidden(&mut self, ra: u32, rb: u32) -> bool {
        let (la, lb) = (self.count[ra as usize], self.count[rb as usize]);
        if la == 0 || lb == 0 {
            return false;
        }
        let (mine, theirs) = if la <= lb { (ra, rb) } else { (rb, ra) };
        let mut entry = self.head[mine as usize];
        while entry != NIL {
            let at = self.other[entry as usize - 1];
            if self.find(at) == theirs {
                return true;
            }
            entry = self.next[entry as usize - 1];
        }
        false
    }

    /// Merges the regions of `a` and `b` while no constraint exists yet (steps 1-3 of grouping):
    /// [`UnionFind::union`] without the constraint lists, small enough to inline where the
    /// unions are many.
    #[inline]
    pub(crate) fn union_unconstrained(&mut self, a: u32, b: u32) {
        debug_assert!(self.other.is_empty(), "constraints exist");
        let (ra, rb) = (self.find(a), self.find(b));
        let (big, small) = (ra.min(rb) as usize, ra.max(rb) as usize);
        if big != small {
            self.parent[small] = big as u32;
            self.size[big] += self.size[small];
        }
    }

    /// Merges the regions of `a` and `b` unless a constraint forbids it; returns the new root,
    /// or `None` if they were not merged (forbidden or already one).
    pub(crate) fn union(&mut self, a: u32, b: u32) -> Option<u32> {
        let (ra, rb) = (self.find(a), self.find(b));
        if ra == rb || self.forbidden(ra, rb) {
            return None;
        }
        // The root is always the smaller element (see the module header); path halving in
        // `find` keeps the trees shallow.
        let (big, small) = if ra < rb { (ra, rb) } else { (rb, ra) };
        let (big_u, small_u) = (big as usize, small as usize);
        self.parent[small_u] = big;
        self.size[big_u] += self.size[small_u];
        if self.count[small_u] > 0 {
            if self.count[big_u] == 0 {
                self.head[big_u] = self.head[small_u];
            } else {
                self.next[self.tail[big_u] as usize - 1] = self.head[small_u];
            }
            self.tail[big_u] = self.tail[small_u];
            self.count[big_u] += self.count[small_u];
            self.count[small_u] = 0;
        }
        Some(big)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn constraints_survive_unions() {
        let mut sets = UnionFind::new(6);
        sets.forbid(0, 5);
        assert!(sets.union(0, 1).is_some());
        assert!(sets.union(4, 5).is_some());
        assert!(sets.union(1, 2).is_some());
        assert!(sets.union(2, 4).is_none(), "would put 0 and 5 together");
        assert!(sets.union(3, 4).is_some());
        assert_eq!(sets.find(3), sets.find(5));
        assert_ne!(sets.find(0), sets.find(5));
        let root = sets.find(0);
        assert_eq!(sets.size_of_root(root), 3);
    }

    #[test]
    fn constraint_lists_concatenate() {
        let mut sets = UnionFind::new(8);
        sets.forbid(0, 7);
        sets.forbid(2, 6);
        sets.forbid(3, 5);
        assert!(sets.union(0, 2).is_some());
        assert!(sets.union(3, 0).is_some());
        assert!(sets.union(5, 6).is_some());
        // {0, 2, 3} against {5, 6}: three constraints on the left, two on the right.
        assert!(sets.union(2, 6).is_none());
        assert!(sets.union(1, 7).is_some());
        assert!(sets.union(7, 3).is_none());
        assert!(sets.union(4, 3).is_some());
        assert_eq!(sets.find(4), 0);
    }
}
