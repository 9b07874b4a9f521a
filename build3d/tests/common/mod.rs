//! Fusion messages built by hand, as EYES would send them.

use protocol::{FusedPoint, Fusion, Span, SteregionRecord};

/// One match: its total doubt and, for each of its lines, (line, west column L, west
/// disparity, east column L, east disparity).
pub struct Match {
    pub doubt: f32,
    pub lines: Vec<(u32, u32, f64, u32, f64)>,
}

/// A rectangle from `top` to `bottom` (inclusive), columns `west..=east` of the left image,
/// with disparity `d(column, line)` rounded to whole pixels as EYES fuses them.
pub fn rectangle(
    doubt: f32,
    top: u32,
    bottom: u32,
    west: u32,
    east: u32,
    d: impl Fn(f64, f64) -> f64,
) -> Match {
    Match {
        doubt,
        lines: (top..=bottom)
            .map(|y| {
                (
                    y,
                    west,
                    d(west as f64, y as f64),
                    east,
                    d(east as f64, y as f64),
                )
            })
            .collect(),
    }
}

pub fn fusion(width: u32, height: u32, max_disparity: u32, matches: &[Match]) -> Fusion {
    let mut fusion = Fusion {
        frame: 3,
        width,
        height,
        max_disparity,
        steregions: Vec::new(),
        parts: Vec::new(),
        points: Vec::new(),
        unfused_left: Vec::new(),
        unfused_right: Vec::new(),
        subpixel: Vec::new(),
        images: None,
        block: 1,
    };
    for (k, m) in matches.iter().enumerate() {
        let start = fusion.points.len() as u32;
        for &(line, w, dw, e, de) in &m.lines {
            for (column, d, east) in [(w, dw, false), (e, de, true)] {
                fusion.points.push(FusedPoint {
                    line,
                    column_left: column,
                    column_right: column - d.round() as u32,
                    east,
                });
            }
        }
        fusion.parts.extend([k as u32, k as u32]);
        fusion.steregions.push(SteregionRecord {
            left_parts: Span {
                start: 2 * k as u32,
                len: 1,
            },
            right_parts: Span {
                start: 2 * k as u32 + 1,
                len: 1,
            },
            local_doubt: m.doubt,
            total_doubt: m.doubt,
            minimum_disparity: 0,
            points: Span {
                start,
                len: fusion.points.len() as u32 - start,
            },
        });
    }
    fusion.check().expect("a consistent fusion");
    fusion
}
