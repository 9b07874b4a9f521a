//! Thesis II B and II C (the 8-bit arrow cell): gradient arrows and their encoding.
//!
//! An arrow lies across every edge between 4-neighbours whose intensities differ by more than
//! CONTRAST, pointing from the brighter pixel to the darker. Each cell records, per edge, one
//! of three states in two bits: arrow pointing out (this pixel is the brighter), arrow
//! pointing in, or none.
//!
//! Reading of the missing figure "8-bit arrow cell": edge e ∈ {north 0, east 1, south 2,
//! west 3} owns bits 2e (out) and 2e+1 (in), so (B1 AND B2) OR … can never be true: no edge
//! has both bits set.

use image::GrayImage;
use protocol::ArrowDirection;

/// The 8-bit code of one cell (II C).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
pub struct ArrowCell(pub u8);

impl ArrowCell {
    pub const NONE: ArrowCell = ArrowCell(0);

    /// Bit of "arrow pointing out across edge `edge`".
    pub const fn out_bit(edge: ArrowDirection) -> u8 {
        1 << (2 * edge as u8)
    }

    /// Bit of "arrow pointing in across edge `edge`".
    pub const fn in_bit(edge: ArrowDirection) -> u8 {
        2 << (2 * edge as u8)
    }

    pub fn is_arrowless(self) -> bool {
        self.0 == 0
    }

    /// True if the edge carries an arrow either way.
    pub fn has_arrow(self, edge: ArrowDirection) -> bool {
        self.0 & (3 << (2 * edge as u8)) != 0
    }

    /// II C's merge test: the Hamming difference (the number of differing bits) is at most 1.
    /// Tested as "at most one bit of the XOR set", without a popcount, so that loops of it
    /// vectorise.
    pub fn alike(self, other: ArrowCell) -> bool {
        let differ = self.0 ^ other.0;
        differ & differ.wrapping_sub(1) == 0
    }

    /// The same cell with every arrow reversed (out ↔ in).
    pub fn reversed(self) -> ArrowCell {
        ArrowCell(((self.0 & 0x55) << 1) | ((self.0 & 0xAA) >> 1))
    }

    /// Number of arrows on the cell's edges.
    pub fn arrows(self) -> u32 {
        self.0.count_ones()
    }
}

/// The gradient-arrow representation of an image: one [`ArrowCell`] per pixel.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct GradientArrows {
    pub width: usize,
    pub height: usize,
    pub cells: Vec<ArrowCell>,
}

impl GradientArrows {
    /// Places the arrows of `image` at threshold `contrast`.
    pub fn compute(image: &GrayImage, contrast: u8) -> Self {
        let (width, height) = (image.width() as usize, image.height() as usize);
        let pixels = image.as_raw();
        let mut cells = vec![ArrowCell::NONE; width * height];
        let c = contrast as i16;
        let east_out = ArrowCell::out_bit(ArrowDirection::East);
        let east_in = ArrowCell::in_bit(ArrowDirection::East);
        let west_out = ArrowCell::out_bit(ArrowDirection::West);
        let west_in = ArrowCell::in_bit(ArrowDirection::West);
        let south_out = ArrowCell::out_bit(ArrowDirection::South);
        let south_in = ArrowCell::in_bit(ArrowDirection::South);
        let north_out = ArrowCell::out_bit(ArrowDirection::North);
        let north_in = ArrowCell::in_bit(ArrowDirection::North);
        // The bits one edge gives its two cells, by the sign of the difference across it.
        let edge = |a: u8, b: u8, out_a: u8, in_a: u8, out_b: u8, in_b: u8| -> (u8, u8) {
            let d = a as i16 - b as i16;
            let brighter = ((d > c) as u8).wrapping_neg();
            let darker = ((d < -c) as u8).wrapping_neg();
            (
                (brighter & out_a) | (darker & in_a),
                (brighter & in_b) | (darker & out_b),
            )
        };
        // Row by row, branch-free over slices, so the compiler can vectorise the loops.
        for y in 0..height {
            let row = &pixels[y * width..(y + 1) * width];
            let cells_row = &mut cells[y * width..(y + 1) * width];
            for x in 0..width.saturating_sub(1) {
                let (a, b) = edge(row[x], row[x + 1], east_out, east_in, west_out, west_in);
                cells_row[x].0 |= a;
                cells_row[x + 1].0 |= b;
            }
        }
        for y in 0..height.saturating_sub(1) {
            let (upper, lower) = pixels[y * width..(y + 2) * width].split_at(width);
            let (cells_upper, cells_lower) = cells[y * width..(y + 2) * width].split_at_mut(width);
            for x in 0..width {
                let (a, b) = edge(upper[x], lower[x], south_out, south_in, north_out, north_in);
                cells_upper[x].0 |= a;
                cells_lower[x].0 |= b;
            }
        }
        GradientArrows {
            width,
            height,
            cells,
        }
    }

    pub fn cell(&self, x: usize, y: usize) -> ArrowCell {
        self.cells[y * self.width + x]
    }

    /// Total number of arrows (each counted once, not once per cell).
    pub fn count(&self) -> usize {
        self.cells
            .iter()
            .map(|c| c.arrows() as usize)
            .sum::<usize>()
            / 2
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use image::Luma;

    #[test]
    fn arrows_point_from_bright_to_dark_and_are_recorded_on_both_cells() {
        let image = GrayImage::from_fn(2, 2, |x, y| {
            Luma([[[100, 50], [120, 100]][y as usize][x as usize]])
        });
        let arrows = GradientArrows::compute(&image, 8);
        let tl = arrows.cell(0, 0);
        assert_eq!(
            tl.0 & ArrowCell::out_bit(ArrowDirection::East),
            ArrowCell::out_bit(ArrowDirection::East)
        );
        assert_eq!(
            arrows.cell(1, 0).0 & ArrowCell::in_bit(ArrowDirection::West),
            ArrowCell::in_bit(ArrowDirection::West)
        );
        // (0,1)=120 is brighter than (0,0)=100: the arrow points north, into (0,0).
        assert!(tl.0 & ArrowCell::in_bit(ArrowDirection::South) != 0);
        assert!(arrows.cell(0, 1).0 & ArrowCell::out_bit(ArrowDirection::North) != 0);
        assert_eq!(arrows.count(), 4);
    }

    #[test]
    fn differences_at_the_threshold_make_no_arrow() {
        let image = GrayImage::from_fn(2, 1, |x, _| Luma([if x == 0 { 108 } else { 100 }]));
        assert_eq!(GradientArrows::compute(&image, 8).count(), 0);
        assert_eq!(GradientArrows::compute(&image, 7).count(), 1);
    }

    #[test]
    fn reversal_swaps_out_and_in_bits() {
        let cell = ArrowCell(
            ArrowCell::out_bit(ArrowDirection::North) | ArrowCell::in_bit(ArrowDirection::West),
        );
        let back = cell.reversed();
        assert_eq!(
            back.0,
            ArrowCell::in_bit(ArrowDirection::North) | ArrowCell::out_bit(ArrowDirection::West)
        );
        assert_eq!(back.reversed(), cell);
    }
}
