//! Disjoint sets of cells, with cannot-link constraints: the bookkeeping under the grouping
//! of II C. A constraint (u, v) forbids any union that would put u and v in one region; the
//! diagonal rule uses it so that regions never intersect (see `grouping`).

use std::collections::HashMap;
use std::hash::{BuildHasherDefault, Hasher};

/// A multiplicative hash for cell indices: deterministic and far cheaper than SipHash, which
/// guards against adversarial keys that cell indices cannot be.
#[derive(Default)]
struct CellHasher(u64);

impl Hasher for CellHasher {
    fn finish(&self) -> u64 {
        self.0
    }

    fn write(&mut self, bytes: &[u8]) {
        for &b in bytes {
            self.0 = (self.0 ^ b as u64).wrapping_mul(0x0100_0000_01b3);
        }
    }

    fn write_u32(&mut self, value: u32) {
        self.0 = (value as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15);
    }
}

type CellMap<V> = HashMap<u32, V, BuildHasherDefault<CellHasher>>;

pub(crate) struct UnionFind {
    parent: Vec<u32>,
    size: Vec<u32>,
    /// The constraints, as pairs of cells.
    constraints: Vec<(u32, u32)>,
    /// For each root that has any, the indices of its constraints.
    constrained: CellMap<Vec<u32>>,
    /// Per root: does `constrained` hold a list for it? (The fast path of every union.)
    has_constraints: Vec<bool>,
}

impl UnionFind {
    pub(crate) fn new(n: usize) -> Self {
        UnionFind {
            parent: (0..n as u32).collect(),
            size: vec![1; n],
            constraints: Vec::new(),
            constrained: CellMap::default(),
            has_constraints: vec![false; n],
        }
    }

    pub(crate) fn find(&mut self, mut x: u32) -> u32 {
        while self.parent[x as usize] != x {
            let grand = self.parent[self.parent[x as usize] as usize];
            self.parent[x as usize] = grand;
            x = grand;
        }
        x
    }

    /// Every cell's root, by one forward pass (valid because parents precede their children).
    pub(crate) fn roots(&mut self) -> &[u32] {
        self.flatten();
        &self.parent
    }

    /// Points every cell straight at its root (one forward pass: parents precede children).
    pub(crate) fn flatten(&mut self) {
        for i in 0..self.parent.len() {
            let p = self.parent[i] as usize;
            self.parent[i] = self.parent[p];
        }
    }

    /// Every cell's parent: its root, right after [`Self::flatten`].
    pub(crate) fn parents(&self) -> &[u32] {
        &self.parent
    }

    /// True if `x` is a region of one cell.
    pub(crate) fn is_singleton(&self, x: u32) -> bool {
        self.parent[x as usize] == x && self.size[x as usize] == 1
    }

    pub(crate) fn size_of_root(&self, root: u32) -> u32 {
        self.size[root as usize]
    }

    /// Forbids `u` and `v` from ever sharing a region.
    pub(crate) fn forbid(&mut self, u: u32, v: u32) {
        let index = self.constraints.len() as u32;
        self.constraints.push((u, v));
        let (ru, rv) = (self.find(u), self.find(v));
        self.constrained.entry(ru).or_default().push(index);
        self.constrained.entry(rv).or_default().push(index);
        self.has_constraints[ru as usize] = true;
        self.has_constraints[rv as usize] = true;
    }

    /// True if some constraint forbids merging the regions of roots `ra` and `rb`.
    fn forbidden(&mut self, ra: u32, rb: u32) -> bool {
        if !self.has_constraints[ra as usize] || !self.has_constraints[rb as usize] {
            return false;
        }
        let (la, lb) = (
            self.constrained.get(&ra).map_or(0, Vec::len),
            self.constrained.get(&rb).map_or(0, Vec::len),
        );
        if la == 0 || lb == 0 {
            return false;
        }
        let key = if la <= lb { ra } else { rb };
        let list = self.constrained.remove(&key).unwrap_or_default();
        let found = list.iter().any(|&k| {
            let (u, v) = self.constraints[k as usize];
            let (fu, fv) = (self.find(u), self.find(v));
            (fu == ra && fv == rb) || (fu == rb && fv == ra)
        });
        self.constrained.insert(key, list);
        found
    }

    /// Merges the regions of `a` and `b` unless a constraint forbids it; returns the new root,
    /// or `None` if they were not merged (forbidden or already one).
    pub(crate) fn union(&mut self, a: u32, b: u32) -> Option<u32> {
        let (ra, rb) = (self.find(a), self.find(b));
        if ra == rb || self.forbidden(ra, rb) {
            return None;
        }
        // The root is always the smaller cell index, so a region's root is its first cell in
        // raster order (its LOCATION) and every cell's parent precedes it: `labels` resolves
        // all cells in one forward pass. Path halving in `find` keeps the trees shallow.
        let (big, small) = if ra < rb { (ra, rb) } else { (rb, ra) };
        self.parent[small as usize] = big;
        self.size[big as usize] += self.size[small as usize];
        if self.has_constraints[small as usize] {
            if let Some(moved) = self.constrained.remove(&small) {
                // Append the shorter list to the longer, whichever root keeps it.
                let mut kept = self.constrained.remove(&big).unwrap_or_default();
                let mut moved = moved;
                if kept.len() < moved.len() {
                    std::mem::swap(&mut kept, &mut moved);
                }
                kept.extend(moved);
                self.constrained.insert(big, kept);
                self.has_constraints[big as usize] = true;
            }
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
}
