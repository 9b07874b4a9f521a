//! Thesis II D, BOUNDARY_TRACE: the chain encoding of a region's outer boundary.
//!
//! Moore-neighbour tracing over the region's 8-neighbourhood, clockwise as seen on the screen
//! (east first along the top line), from LOCATION back to LOCATION; it stops when it stands at
//! LOCATION about to repeat its first move (Jacob's criterion), so regions that pass through
//! LOCATION twice are traced whole. Each link is a Freeman code (`protocol::ChainDirection`).
//! Tracing by 8-adjacency is consistent because grouping never lets two regions intersect
//! diagonally.

use protocol::ChainDirection;

/// A traced outer boundary: the codes, and the pixel at each position (position i is reached
/// after i moves; position 0 is LOCATION).
#[derive(Debug, Clone, PartialEq, Eq, Default)]
pub struct Trace {
    pub codes: Vec<u8>,
    /// (x, y) of each position; one entry (LOCATION) for a point region.
    pub positions: Vec<(u32, u32)>,
}

/// Traces the region `label` whose LOCATION is `start` = (x, y).
pub fn trace(labels: &[u32], width: usize, height: usize, label: u32, start: (u32, u32)) -> Trace {
    let padded = Padded::new(labels, width, height);
    let mut result = Trace::default();
    let mut outer = vec![0; padded.len()];
    padded.trace_into(
        label,
        start,
        &mut result.codes,
        &mut result.positions,
        &mut outer,
    );
    result
}

/// Per direction of arrival, the order of the Moore scan: clockwise (decreasing Freeman
/// index), starting at the background pixel examined just before the current one was found
/// (2 past an even move, 3 past an odd one).
const SCAN: [[u8; 8]; 8] = {
    let mut table = [[0u8; 8]; 8];
    let mut arrived = 0;
    while arrived < 8 {
        let first = (if arrived % 2 == 0 {
            arrived + 2
        } else {
            arrived + 3
        }) % 8;
        let mut k = 0;
        while k < 8 {
            table[arrived][k] = ((first + 8 - k) % 8) as u8;
            k += 1;
        }
        arrived += 1;
    }
    table
};

/// Per direction of arrival and 8-neighbour mask (bit d: the neighbour in Freeman direction d
/// is of the same region), the Moore scan's next move: the first direction of [`SCAN`] whose
/// neighbour is of the region, or 8 if none is (a point).
const NEXT: [[u8; 256]; 8] = {
    let mut table = [[8u8; 256]; 8];
    let mut arrived = 0;
    while arrived < 8 {
        let mut mask = 0;
        while mask < 256 {
            let mut k = 0;
            while k < 8 {
                let d = SCAN[arrived][k];
                if mask & (1 << d) != 0 {
                    table[arrived][mask] = d;
                    break;
                }
                k += 1;
            }
            mask += 1;
        }
        arrived += 1;
    }
    table
};

/// Per direction of arrival and 8-neighbour mask, the 4-sides (bit d for Freeman d = 0, 2, 4, 6)
/// that the Moore scan looks across, and finds outside the region, before its next move: all
/// four for a point.
const SCANNED: [[u8; 256]; 8] = {
    let mut table = [[0u8; 256]; 8];
    let mut arrived = 0;
    while arrived < 8 {
        let mut mask = 0;
        while mask < 256 {
            let mut sides = 0u8;
            let mut k = 0;
            while k < 8 {
                let d = SCAN[arrived][k];
                if mask & (1 << d) != 0 {
                    break;
                }
                if d & 1 == 0 {
                    sides |= 1 << d;
                }
                k += 1;
            }
            table[arrived][mask] = sides;
            mask += 1;
        }
        arrived += 1;
    }
    table
};

/// The labels with a one-cell frame of "no region" (`u32::MAX`) around them, so that the
/// 8-neighbour scan of tracing, and the 4-neighbour walk of the interfaces, need no bounds
/// checks; and per cell, which of its 8 neighbours share its label, so that a step of the
/// trace is one table read.
#[derive(Debug, Clone, PartialEq, Eq, Default)]
pub struct Padded {
    cells: Vec<u32>,
    /// Per cell, bit d: the neighbour in Freeman direction d has the cell's label (never on
    /// or across the frame).
    alike: Vec<u8>,
    stride: usize,
    /// Offset of the neighbour in each Freeman direction.
    step: [isize; 8],
}

impl Padded {
    pub fn new(labels: &[u32], width: usize, height: usize) -> Self {
        let stride = width + 2;
        let mut cells = vec![u32::MAX; stride * (height + 2)];
        for y in 0..height {
            cells[(y + 1) * stride + 1..(y + 1) * stride + 1 + width]
                .copy_from_slice(&labels[y * width..(y + 1) * width]);
        }
        let step = ChainDirection::ALL.map(|d| {
            let (dy, dx) = d.delta();
            dy as isize * stride as isize + dx as isize
        });
        // A line and direction at a time, over equal-length slices, so that the comparisons
        // vectorise. The frame's cells stay 0: no label is `u32::MAX`.
        let mut alike = vec![0u8; cells.len()];
        for y in 1..=height {
            let row = y * stride + 1;
            let here = &cells[row..row + width];
            let out = &mut alike[row..row + width];
            for (d, &offset) in step.iter().enumerate() {
                let from = row.wrapping_add_signed(offset);
                let there = &cells[from..from + width];
                for ((m, a), b) in out.iter_mut().zip(here).zip(there) {
                    *m |= ((a == b) as u8) << d;
                }
            }
        }
        Padded {
            cells,
            alike,
            stride,
            step,
        }
    }

    /// The 8-neighbour mask of the cell at an index (bit d: the neighbour in Freeman direction
    /// d has its label).
    pub fn alike(&self, index: usize) -> u8 {
        self.alike[index]
    }

    /// The index of pixel (x, y).
    pub fn index(&self, x: u32, y: u32) -> usize {
        (y as usize + 1) * self.stride + x as usize + 1
    }

    /// The label at an index, `u32::MAX` on the frame.
    pub fn at(&self, index: usize) -> u32 {
        self.cells[index]
    }

    /// The number of framed cells (the length of an `outer` mask of [`Padded::trace_into`]).
    pub fn len(&self) -> usize {
        self.cells.len()
    }

    pub fn is_empty(&self) -> bool {
        self.cells.is_empty()
    }

    /// The offsets of the west, east, north and south neighbours.
    pub fn four(&self) -> [isize; 4] {
        let stride = self.stride as isize;
        [-1, 1, -stride, stride]
    }

    /// [`trace`], appending the codes and positions to shared pools, and marking in `outer`
    /// (one mask per framed cell, as [`Padded::outer_sides`] reads it) the 4-sides of each
    /// traced cell that the scan found outside the region.
    ///
    /// Why the scan's cells are outside: each is found where the scan turns from the cell
    /// examined before it, 4-adjacent to it on the ring around the traced cell, and the first
    /// of them is LOCATION's north, beyond the region. So every cell the outer trace's scan
    /// crosses into lies in the one component of the region's complement that reaches the
    /// image's frame.
    pub fn trace_into(
        &self,
        label: u32,
        start: (u32, u32),
        codes: &mut Vec<u8>,
        positions: &mut Vec<(u32, u32)>,
        outer: &mut [u8],
    ) {
        // Every cell the trace stands on is of the region, so "the neighbour is of the region"
        // is "the neighbour shares the cell's label": the cell's mask.
        let mut next = |at: usize, arrived: u8| {
            let mask = self.alike[at] as usize;
            outer[at] |= SCANNED[arrived as usize][mask];
            NEXT[arrived as usize][mask]
        };
        let codes_start = codes.len();
        positions.push(start);
        let origin = self.index(start.0, start.1);
        debug_assert_eq!(self.cells[origin], label);
        // At LOCATION the west, north-west, north and north-east cells are outside: scan as if
        // LOCATION had been entered by a move north.
        let first_move = next(origin, ChainDirection::North as u8);
        if first_move == 8 {
            return;
        }
        let (mut at, mut arrived) = (origin, ChainDirection::North as u8);
        let (mut x, mut y) = (start.0, start.1);
        loop {
            // Never 8: a cell of a region of more than one cell has a neighbour in it.
            let d = next(at, arrived);
            if at == origin && codes.len() > codes_start && d == first_move {
                break;
            }
            let (dy, dx) = ChainDirection::ALL[d as usize].delta();
            x = x.wrapping_add_signed(dx);
            y = y.wrapping_add_signed(dy);
            at = at.wrapping_add_signed(self.step[d as usize]);
            arrived = d;
            codes.push(d);
            positions.push((x, y));
        }
        // The last position is LOCATION again; positions hold each pixel of the loop once.
        positions.pop();
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn trace_of(rows: &[&str]) -> Vec<u8> {
        let height = rows.len();
        let width = rows[0].len();
        let labels: Vec<u32> = rows
            .iter()
            .flat_map(|r| r.chars().map(|c| (c == '#') as u32))
            .collect();
        let start = labels.iter().position(|&l| l == 1).unwrap();
        trace(
            &labels,
            width,
            height,
            1,
            ((start % width) as u32, (start / width) as u32),
        )
        .codes
    }

    #[test]
    fn a_square_is_traced_clockwise() {
        assert_eq!(trace_of(&["##", "##"]), vec![0, 6, 4, 2]);
    }

    #[test]
    fn a_diagonal_line_goes_out_and_back() {
        assert_eq!(trace_of(&[".#", "#."]), vec![5, 1]);
    }

    #[test]
    fn a_point_has_an_empty_trace() {
        assert_eq!(trace_of(&["...", ".#.", "..."]), Vec::<u8>::new());
    }

    #[test]
    fn a_region_through_its_location_twice_is_traced_whole() {
        // LOCATION is a cut point: two lobes hang below it.
        let codes = trace_of(&["..#..", ".#.#.", "#...#"]);
        assert_eq!(codes.len(), 8);
        let (mut x, mut y) = (0i32, 0i32);
        for &c in &codes {
            let (dy, dx) = ChainDirection::ALL[c as usize].delta();
            x += dx;
            y += dy;
        }
        assert_eq!((x, y), (0, 0));
    }
}
