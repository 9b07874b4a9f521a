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
    let mut result = Trace::default();
    trace_into(
        labels,
        width,
        height,
        label,
        start,
        &mut result.codes,
        &mut result.positions,
    );
    result
}

/// [`trace`], appending the codes and positions to shared pools.
pub fn trace_into(
    labels: &[u32],
    width: usize,
    height: usize,
    label: u32,
    start: (u32, u32),
    codes: &mut Vec<u8>,
    positions: &mut Vec<(u32, u32)>,
) {
    let inside = |x: i64, y: i64| {
        x >= 0
            && y >= 0
            && (x as usize) < width
            && (y as usize) < height
            && labels[y as usize * width + x as usize] == label
    };
    let (sx, sy) = (start.0 as i64, start.1 as i64);
    let next = |x: i64, y: i64, arrived: u8| -> Option<u8> {
        // Scan clockwise (decreasing Freeman index), starting at the background pixel examined
        // just before the current one was found: 2 past an even move, 3 past an odd one.
        let first = (if arrived.is_multiple_of(2) {
            arrived + 2
        } else {
            arrived + 3
        }) % 8;
        (0..8u8).map(|k| (first + 8 - k) % 8).find(|&d| {
            let (dy, dx) = ChainDirection::ALL[d as usize].delta();
            inside(x + dx as i64, y + dy as i64)
        })
    };
    let codes_start = codes.len();
    positions.push(start);
    // At LOCATION the west, north-west, north and north-east cells are outside: scan as if
    // LOCATION had been entered by a move north.
    let Some(first_move) = next(sx, sy, ChainDirection::North as u8) else {
        return;
    };
    let (mut x, mut y, mut arrived) = (sx, sy, ChainDirection::North as u8);
    loop {
        let d =
            next(x, y, arrived).expect("a region of more than one cell has a next boundary pixel");
        if x == sx && y == sy && codes.len() > codes_start && d == first_move {
            break;
        }
        let (dy, dx) = ChainDirection::ALL[d as usize].delta();
        x += dx as i64;
        y += dy as i64;
        arrived = d;
        codes.push(d);
        positions.push((x as u32, y as u32));
    }
    // The last position is LOCATION again; positions hold each pixel of the loop once.
    positions.pop();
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
