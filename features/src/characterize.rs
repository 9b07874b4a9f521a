//! Thesis II D: unit pattern characterization. From the labels, every REGION field that does
//! not need the spatial network: TYPE, LOCATION, BOTTOM, AREA, BOUNDARY_TRACE, INTENSITY,
//! SHADE_VECTOR and the stack of line intervals EYES scans.
//!
//! SHADE_VECTOR counts the region's internal arrows only (both pixels in the region: "boundary
//! excluded"), per direction the arrow points, with their mean gradient intensity
//! |I(bright) − I(dark)|.

use crate::arrows::GradientArrows;
use crate::grouping::Grouping;
use crate::trace::{trace, Trace};
use image::GrayImage;
use protocol::{ArrowDirection, Interval, Location, RegionType, ShadeEntry, ShadeVector};

/// The network-independent part of a region.
#[derive(Debug, Clone, PartialEq)]
pub struct Characterized {
    pub region_type: RegionType,
    pub location: Location,
    pub bottom: u32,
    pub area: u32,
    pub trace: Trace,
    pub intensity: f32,
    pub shade_vector: ShadeVector,
    pub intervals: Vec<Interval>,
}

pub fn characterize(
    image: &GrayImage,
    arrows: &GradientArrows,
    grouping: &Grouping,
) -> Vec<Characterized> {
    let (w, h) = (grouping.width, grouping.height);
    let labels = &grouping.labels;
    let px = image.as_raw();
    let n = grouping.region_count();
    let mut sums = vec![0u64; n];
    let mut intervals: Vec<Vec<Interval>> = vec![Vec::new(); n];
    let mut location = vec![None::<Location>; n];
    let mut bottom = vec![0u32; n];
    // Per region and direction: (count, sum of gradients).
    let mut shade = vec![[(0u32, 0u64); 4]; n];
    for y in 0..h {
        let row = y * w;
        let mut x = 0;
        while x < w {
            let label = labels[row + x];
            let start = x;
            while x < w && labels[row + x] == label {
                sums[label as usize] += px[row + x] as u64;
                x += 1;
            }
            let r = label as usize;
            location[r].get_or_insert(Location {
                line: y as u32,
                column: start as u32,
            });
            bottom[r] = y as u32;
            intervals[r].push(Interval {
                line: y as u32,
                start: start as u32,
                end: (x - 1) as u32,
            });
        }
        for x in 0..w {
            let i = row + x;
            let cell = arrows.cells[i];
            if cell.is_arrowless() {
                continue;
            }
            let r = labels[i] as usize;
            // Each internal arrow once: across the east and the south edge of its cell.
            for (edge, j) in [
                (ArrowDirection::East, i + 1),
                (ArrowDirection::South, i + w),
            ] {
                if !cell.has_arrow(edge) || labels[j] as usize != r {
                    continue;
                }
                let points_out = cell.0 & crate::arrows::ArrowCell::out_bit(edge) != 0;
                let direction = if points_out { edge } else { edge.opposite() };
                let entry = &mut shade[r][direction as usize];
                entry.0 += 1;
                entry.1 += (px[i] as i64 - px[j] as i64).unsigned_abs();
            }
        }
    }
    (0..n)
        .map(|r| {
            let location = location[r].expect("every region has a first cell");
            let area: u32 = intervals[r].iter().map(Interval::len).sum();
            let shade_vector = ShadeVector(shade[r].map(|(count, sum)| ShadeEntry {
                count,
                intensity: if count == 0 {
                    0.0
                } else {
                    sum as f32 / count as f32
                },
            }));
            let region_type = if area == 1 {
                RegionType::Point
            } else if grouping.uniform[r] {
                RegionType::Uniform
            } else if shade_vector.arrows() > 0 {
                RegionType::Shaded
            } else {
                RegionType::Change
            };
            let trace = trace(labels, w, h, r as u32, (location.column, location.line));
            Characterized {
                region_type,
                location,
                bottom: bottom[r],
                area,
                trace,
                intensity: sums[r] as f32 / area as f32,
                shade_vector,
                intervals: std::mem::take(&mut intervals[r]),
            }
        })
        .collect()
}
