//! Thesis III E: the unfused list — every region of both images, ordered by the stereo
//! information it can give: height (tallest first), then area (largest first), then location
//! (top-down, left-to-right; left image first on a tie). Each entry remembers `last_time`, the
//! time of the last attempt to match it, and `waiting_for` (with `unique`), the region whose
//! decision it awaits.

use crate::view::View;
use protocol::Side;

/// A region of one image.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct RegionRef {
    pub side: Side,
    pub region: u32,
}

impl PartialOrd for SideKey {
    fn partial_cmp(&self, other: &Self) -> Option<std::cmp::Ordering> {
        Some(self.cmp(other))
    }
}

/// Orders Left before Right without making `Side` itself ordered.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
struct SideKey(Side);

impl Ord for SideKey {
    fn cmp(&self, other: &Self) -> std::cmp::Ordering {
        let rank = |s: Side| matches!(s, Side::Right) as u8;
        rank(self.0).cmp(&rank(other.0))
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Entry {
    pub region: RegionRef,
    pub last_time: u64,
    pub waiting_for: Option<RegionRef>,
    /// Whether `waiting_for` is a uniquely best match (true) or one of several equal ones.
    pub unique: bool,
    /// The opposing region of the best possible match found at the last attempt, if any: with
    /// `last_time`, it lets the next attempt re-evaluate only what changed since (III E).
    pub best: Option<u32>,
}

pub struct UnfusedList {
    pub entries: Vec<Entry>,
    /// Per image and region: its position in `entries`.
    position: [Vec<usize>; 2],
}

impl UnfusedList {
    pub fn new(left: &View, right: &View) -> Self {
        let mut entries: Vec<Entry> = [(Side::Left, left), (Side::Right, right)]
            .iter()
            .flat_map(|&(side, view)| {
                (0..view.network.regions.len() as u32).map(move |region| Entry {
                    region: RegionRef { side, region },
                    last_time: 0,
                    waiting_for: None,
                    unique: false,
                    best: None,
                })
            })
            .collect();
        let key = |e: &Entry| {
            let view = if e.region.side == Side::Left {
                left
            } else {
                right
            };
            let r = view.region(e.region.region);
            (
                std::cmp::Reverse(r.height()),
                std::cmp::Reverse(r.area),
                r.location,
                SideKey(e.region.side),
            )
        };
        entries.sort_by_key(key);
        let mut position = [
            vec![0; left.network.regions.len()],
            vec![0; right.network.regions.len()],
        ];
        for (k, e) in entries.iter().enumerate() {
            position[crate::state::side_index(e.region.side)][e.region.region as usize] = k;
        }
        UnfusedList { entries, position }
    }

    /// The position of `region` in the list.
    pub fn position(&self, region: RegionRef) -> usize {
        self.position[crate::state::side_index(region.side)][region.region as usize]
    }

    pub fn entry(&self, region: RegionRef) -> &Entry {
        &self.entries[self.position[crate::state::side_index(region.side)][region.region as usize]]
    }

    /// Whom `region` waits for, and whether as its uniquely best match.
    pub fn wait_of(&self, region: RegionRef) -> (Option<RegionRef>, bool) {
        let e = self.entry(region);
        (e.waiting_for, e.unique)
    }

    pub fn entry_mut(&mut self, region: RegionRef) -> &mut Entry {
        &mut self.entries
            [self.position[crate::state::side_index(region.side)][region.region as usize]]
    }
}

/// A set of positions in the unfused list, taken front first: the regions the match finder
/// must reconsider. A bit per position, so that touching a region's whole context is cheap.
#[derive(Debug, Clone)]
pub struct Positions {
    words: Vec<u64>,
    /// No position below this word is in the set.
    low: usize,
}

impl Positions {
    /// Every position of a list of `n`.
    pub fn all(n: usize) -> Self {
        let mut words = vec![u64::MAX; n.div_ceil(64)];
        if !n.is_multiple_of(64) {
            *words.last_mut().expect("n > 0") = (1u64 << (n % 64)) - 1;
        }
        Positions { words, low: 0 }
    }

    /// No position of a list of `n`.
    pub fn none(n: usize) -> Self {
        Positions {
            words: vec![0; n.div_ceil(64)],
            low: 0,
        }
    }

    pub fn insert(&mut self, k: usize) {
        self.words[k / 64] |= 1 << (k % 64);
        self.low = self.low.min(k / 64);
    }

    /// Removes and returns the front-most position at or after `from`.
    pub fn pop_from(&mut self, from: usize) -> Option<usize> {
        // Scanned whole from `low`, the empty words passed hold nothing until an insert lowers
        // `low` again: it moves past them.
        let from_low = from <= self.low * 64;
        let mut w = (from / 64).max(self.low);
        let mut mask = if w == from / 64 {
            u64::MAX << (from % 64)
        } else {
            u64::MAX
        };
        while w < self.words.len() {
            let bits = self.words[w] & mask;
            if bits != 0 {
                let bit = bits.trailing_zeros() as usize;
                self.words[w] &= !(1u64 << bit);
                return Some(w * 64 + bit);
            }
            mask = u64::MAX;
            w += 1;
            if from_low {
                self.low = w;
            }
        }
        None
    }

    /// Removes and returns the front-most position.
    pub fn pop_first(&mut self) -> Option<usize> {
        self.pop_from(0)
    }
}

#[cfg(test)]
mod tests {
    use super::Positions;

    #[test]
    fn positions_come_front_first_once_each() {
        let mut p = Positions::all(130);
        let mut seen = Vec::new();
        while let Some(k) = p.pop_first() {
            seen.push(k);
            if k == 70 {
                p.insert(3);
                p.insert(129);
            }
        }
        let mut expected: Vec<usize> = (0..=70).collect();
        expected.push(3);
        expected.extend(71..130);
        assert_eq!(seen, expected);
        assert_eq!(Positions::all(0).pop_first(), None);
    }

    #[test]
    fn positions_from_a_cursor_come_in_order_and_none_past_the_last() {
        let mut p = Positions::none(200);
        for k in [2, 63, 64, 65, 130, 199] {
            p.insert(k);
        }
        assert_eq!(p.pop_from(64), Some(64));
        assert_eq!(p.pop_from(64), Some(65));
        assert_eq!(p.pop_from(66), Some(130));
        assert_eq!(p.pop_from(131), Some(199));
        assert_eq!(p.pop_from(200), None);
        assert_eq!(p.pop_from(3), Some(63));
        assert_eq!(p.pop_first(), Some(2));
        assert_eq!(p.pop_from(0), None);
    }
}
