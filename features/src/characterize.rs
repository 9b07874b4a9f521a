//! Thesis II D: unit pattern characterization. From the labels, every REGION field that does
//! not need the spatial network: TYPE, LOCATION, BOTTOM, AREA, BOUNDARY_TRACE, INTENSITY,
//! SHADE_VECTOR and the stack of line intervals EYES scans.
//!
//! SHADE_VECTOR counts the region's internal arrows only (both pixels in the region: "boundary
//! excluded"), per direction the arrow points, with their mean gradient intensity
//! |I(bright) − I(dark)|. The variable-length fields go to shared pools, one span per region.

use crate::arrows::{ArrowCell, GradientArrows};
use crate::grouping::Grouping;
use crate::trace::Padded;
use image::GrayImage;
use protocol::{ArrowDirection, Interval, Location, RegionType, ShadeEntry, ShadeVector, Span};

/// The scalar fields of one region.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RegionStats {
    pub region_type: RegionType,
    pub location: Location,
    pub bottom: u32,
    pub area: u32,
    pub intensity: f32,
    pub shade_vector: ShadeVector,
    pub vertical_size: u32,
}

/// Every region's characterization: scalars, and spans of the interval and trace pools.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Characterization {
    pub stats: Vec<RegionStats>,
    pub intervals: Vec<Interval>,
    pub interval_spans: Vec<Span>,
    pub trace_codes: Vec<u8>,
    pub trace_spans: Vec<Span>,
    /// (x, y) of each trace position; a point region has one (its LOCATION).
    pub positions: Vec<(u32, u32)>,
    pub position_spans: Vec<Span>,
    /// The labels the traces were made on, framed (the network's interfaces walk them too).
    pub padded: Padded,
    /// Per framed cell, the 4-sides (bit d for Freeman d) its region's outer trace found
    /// outside the region (see [`Padded::trace_into`]).
    pub outer: Vec<u8>,
}

pub fn characterize(
    image: &GrayImage,
    arrows: &GradientArrows,
    grouping: &Grouping,
) -> Characterization {
    let (w, h) = (grouping.width, grouping.height);
    let labels = &grouping.labels;
    let px = image.as_raw();
    let n = grouping.region_count();
    let mut sums = vec![0u64; n];
    let mut area = vec![0u32; n];
    let mut location = vec![
        Location {
            line: u32::MAX,
            column: 0
        };
        n
    ];
    let mut bottom = vec![0u32; n];
    // Per region and direction: (count, sum of gradients).
    let mut shade = vec![[(0u32, 0u64); 4]; n];
    let runs = &grouping.runs;
    let cells = &arrows.cells;
    let (east, south) = (ArrowDirection::East, ArrowDirection::South);
    for run in runs {
        let (y, start, end, r) = (
            run.line as usize,
            run.start as usize,
            run.end as usize,
            run.label as usize,
        );
        let row = y * w;
        sums[r] += px[row + start..=row + end]
            .iter()
            .map(|&v| v as u64)
            .sum::<u64>();
        if location[r].line == u32::MAX {
            location[r] = Location {
                line: y as u32,
                column: start as u32,
            };
        }
        bottom[r] = y as u32;
        area[r] += (end - start + 1) as u32;
        // Internal arrows, each once: across the east edge of a cell whose east neighbour is
        // in the run, and across the south edge of a cell whose south neighbour has the run's
        // label. Branch-free: an edge without an internal arrow adds nothing. Directions are
        // indexed north 0, east 1, south 2, west 3; an arrow pointing out of the cell points
        // across its edge, else the opposite way.
        let entry = &mut shade[r];
        for i in row + start..row + end {
            let (cell, has) = (cells[i].0, cells[i].has_arrow(east) as u32);
            let out = (cell & ArrowCell::out_bit(east) != 0) as usize;
            let d = &mut entry[3 - 2 * out];
            d.0 += has;
            d.1 += has as u64 * px[i].abs_diff(px[i + 1]) as u64;
        }
        if y + 1 < h {
            for i in row + start..=row + end {
                let cell = cells[i].0;
                let has = (cells[i].has_arrow(south) & (labels[i + w] as usize == r)) as u32;
                let out = (cell & ArrowCell::out_bit(south) != 0) as usize;
                let d = &mut entry[2 * out];
                d.0 += has;
                d.1 += has as u64 * px[i].abs_diff(px[i + w]) as u64;
            }
        }
    }
    // Intervals, grouped by region (keeping raster order within a region).
    let interval = |run: &crate::grouping::Run| Interval {
        line: run.line,
        start: run.start,
        end: run.end,
    };
    let (intervals, interval_spans) = crate::grouped(
        n,
        runs.iter().map(|run| (run.label, interval(run))),
        Interval {
            line: 0,
            start: 0,
            end: 0,
        },
    );
    // A trace has about two positions per interval of its region (one down each side), and a
    // point one: sized so that the pools rarely grow (and copy) while they are filled.
    let traced = 2 * runs.len() + n;
    let mut out = Characterization {
        stats: Vec::with_capacity(n),
        intervals,
        interval_spans,
        trace_codes: Vec::with_capacity(traced),
        trace_spans: Vec::with_capacity(n),
        positions: Vec::with_capacity(traced),
        position_spans: Vec::with_capacity(n),
        ..Characterization::default()
    };
    out.padded = Padded::new(labels, w, h);
    out.outer = vec![0; out.padded.len()];
    let padded = &out.padded;
    for r in 0..n {
        let codes_start = out.trace_codes.len();
        let positions_start = out.positions.len();
        padded.trace_into(
            r as u32,
            (location[r].column, location[r].line),
            &mut out.trace_codes,
            &mut out.positions,
            &mut out.outer,
        );
        let codes = &out.trace_codes[codes_start..];
        out.trace_spans.push(Span {
            start: codes_start as u32,
            len: codes.len() as u32,
        });
        out.position_spans.push(Span {
            start: positions_start as u32,
            len: (out.positions.len() - positions_start) as u32,
        });
        let vertical_size = codes.iter().filter(|&&d| d % 4 != 0).count() as u32;
        let shade_vector = ShadeVector(shade[r].map(|(count, sum)| ShadeEntry {
            count,
            intensity: if count == 0 {
                0.0
            } else {
                sum as f32 / count as f32
            },
        }));
        let region_type = if area[r] == 1 {
            RegionType::Point
        } else if grouping.uniform[r] {
            RegionType::Uniform
        } else if shade_vector.arrows() > 0 {
            RegionType::Shaded
        } else {
            RegionType::Change
        };
        out.stats.push(RegionStats {
            region_type,
            location: location[r],
            bottom: bottom[r],
            area: area[r],
            intensity: sums[r] as f32 / area[r] as f32,
            shade_vector,
            vertical_size,
        });
    }
    out
}
