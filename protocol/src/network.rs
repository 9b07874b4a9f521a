//! The spatial network of regions (thesis II D, II E, Appendix 2): what L_EYE and R_EYE pass
//! up to EYES, carrying every REGION field of II D.
//!
//! Conventions: lines count top-down from 0, columns left-to-right from 0; a region's
//! identifier is its index in [`RegionNetwork::regions`]. STEREGION and TOUCHED_TIME, the two
//! REGION fields used only during fusion, belong to EYES and are not sent.

use serde::{Deserialize, Serialize};

/// Which camera a network comes from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub enum Side {
    Left,
    Right,
}

/// A window of the original image (thesis I C: only windows of the image were used).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct Window {
    pub x: u32,
    pub y: u32,
    pub width: u32,
    pub height: u32,
}

/// The parameters the network was extracted with, so that a consumer (or a replay) knows
/// exactly what it has.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct ExtractionParams {
    /// CONTRAST: an arrow is placed where neighbouring pixels differ by more than this.
    pub contrast: u8,
    /// Block averaging factor k: each window pixel is the mean of a k×k block.
    pub block: u32,
    /// The window of the original image, before block averaging; `None` is the whole image.
    pub window: Option<Window>,
    /// Consumption (II C): point regions whose strongest arrow is at most this gradient are
    /// consumed into the major trend of their area; 0 disables consumption.
    pub consume_gradient: u8,
    /// How far (in cells) the *nearest* search of Appendix 2 looks across an enclosing region.
    pub nearest_reach: u32,
}

/// TYPE (II D).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub enum RegionType {
    /// A region of uniform intensity: grouped arrowless cells, extended to its enclosing edge.
    Uniform,
    /// A region of change with internal arrows (arrows between two of its own cells).
    Shaded,
    /// A region of change of more than one cell without internal arrows, e.g. a one-cell-wide
    /// line of double arrows along an edge. The thesis's TYPE has no name for it; like a
    /// uniform region it needs no SHADE_VECTOR.
    Change,
    /// A single-cell region, plotted as `+`.
    Point,
}

/// LOCATION: the upper-most, left-most pixel of a region.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
pub struct Location {
    pub line: u32,
    pub column: u32,
}

/// One line interval of a region: columns `start..=end` of `line`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub struct Interval {
    pub line: u32,
    pub start: u32,
    pub end: u32,
}

impl Interval {
    pub fn len(&self) -> u32 {
        self.end - self.start + 1
    }

    /// Never true: an interval holds at least one cell.
    pub fn is_empty(&self) -> bool {
        false
    }
}

/// The 8 directions of a BOUNDARY_TRACE link, Freeman's numbering: 0 = east, counting
/// counter-clockwise as seen on the screen (lines grow downward, so north is line − 1).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum ChainDirection {
    East = 0,
    NorthEast = 1,
    North = 2,
    NorthWest = 3,
    West = 4,
    SouthWest = 5,
    South = 6,
    SouthEast = 7,
}

impl ChainDirection {
    pub const ALL: [ChainDirection; 8] = [
        Self::East,
        Self::NorthEast,
        Self::North,
        Self::NorthWest,
        Self::West,
        Self::SouthWest,
        Self::South,
        Self::SouthEast,
    ];

    /// The direction of a trace code, `None` if the code is not 0..=7.
    pub fn from_code(code: u8) -> Option<Self> {
        Self::ALL.get(code as usize).copied()
    }

    /// (Δline, Δcolumn) of one move.
    pub fn delta(self) -> (i32, i32) {
        match self {
            Self::East => (0, 1),
            Self::NorthEast => (-1, 1),
            Self::North => (-1, 0),
            Self::NorthWest => (-1, -1),
            Self::West => (0, -1),
            Self::SouthWest => (1, -1),
            Self::South => (1, 0),
            Self::SouthEast => (1, 1),
        }
    }
}

/// The four directions a gradient arrow can point (from brighter to darker pixel).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum ArrowDirection {
    North = 0,
    East = 1,
    South = 2,
    West = 3,
}

impl ArrowDirection {
    pub const ALL: [ArrowDirection; 4] = [Self::North, Self::East, Self::South, Self::West];

    /// (Δline, Δcolumn) of the pixel the arrow points into.
    pub fn delta(self) -> (i32, i32) {
        match self {
            Self::North => (-1, 0),
            Self::East => (0, 1),
            Self::South => (1, 0),
            Self::West => (0, -1),
        }
    }

    pub fn opposite(self) -> Self {
        Self::ALL[(self as usize + 2) % 4]
    }
}

/// One row of a SHADE_VECTOR: how many internal arrows point one way, and their mean
/// gradient intensity (the absolute intensity difference across the arrow).
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct ShadeEntry {
    pub count: u32,
    pub intensity: f32,
}

/// SHADE_VECTOR (II D), indexed by [`ArrowDirection`]; boundary arrows excluded.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct ShadeVector(pub [ShadeEntry; 4]);

impl ShadeVector {
    pub fn get(&self, direction: ArrowDirection) -> ShadeEntry {
        self.0[direction as usize]
    }

    /// Total count of internal arrows.
    pub fn arrows(&self) -> u32 {
        self.0.iter().map(|e| e.count).sum()
    }
}

/// A run of positions along a BOUNDARY_TRACE: positions `start .. start + len`, where
/// position 0 is LOCATION and position i is the pixel reached after i moves.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub struct TraceSpan {
    pub start: u32,
    pub len: u32,
}

/// A slice `start .. start + len` of one of the [`RegionNetwork`]'s pools. The variable-length
/// fields of all regions live in a few shared arrays rather than one allocation per field per
/// region: tens of thousands of regions cost a handful of allocations, on the wire and off.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default, Serialize, Deserialize)]
pub struct Span {
    pub start: u32,
    pub len: u32,
}

impl Span {
    pub fn range(self) -> std::ops::Range<usize> {
        self.start as usize..self.start as usize + self.len as usize
    }

    pub fn within(self, pool: usize) -> bool {
        self.start as u64 + self.len as u64 <= pool as u64
    }
}

/// One OUTSIDE link (II E): the neighbour, and the substrings of this region's boundary
/// trace that touch it (the interface, a span of [`RegionNetwork::interfaces`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct Outsider {
    pub region: u32,
    pub interface: Span,
}

/// One *nearest* link (Appendix 2): a region met by the search perpendicular to this
/// region's boundary across an enclosing region, and the separation distance in cells.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub struct Nearest {
    pub region: u32,
    pub distance: u32,
}

/// REGION (II D): the characterization of one feature. Its lists are spans of the network's
/// pools; read them with the [`RegionNetwork`] accessors (`trace_of`, `intervals_of`, ...).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Region {
    pub region_type: RegionType,
    pub location: Location,
    /// The last line that contains the region.
    pub bottom: u32,
    /// Number of cells.
    pub area: u32,
    /// Count of the trace's moves with a vertical component: the "vertical_size" subfield the
    /// thesis proposes (III E) to order the unfused list by stereo information.
    pub vertical_size: u32,
    /// Mean intensity of the region's pixels.
    pub intensity: f32,
    pub shade_vector: ShadeVector,
    /// BOUNDARY_TRACE, in [`RegionNetwork::trace_codes`]: the outer boundary as chain codes
    /// ([`ChainDirection`] numbers), starting and ending at LOCATION; empty for a point region.
    pub boundary_trace: Span,
    /// The stack of line intervals, top-down, left-to-right, in [`RegionNetwork::intervals`].
    pub intervals: Span,
    /// Adjacent regions this region encloses, in [`RegionNetwork::insiders`].
    pub insiders: Span,
    /// Adjacent regions this region does not enclose, with the interface on this region's
    /// trace, in [`RegionNetwork::outsiders`].
    pub outsiders: Span,
    /// Regions at separation distance ≥ 2 (distance 1 is the OUTSIDE/INSIDE relation itself),
    /// in [`RegionNetwork::nearest`].
    pub nearest: Span,
}

impl Region {
    /// Number of image lines the region spans.
    pub fn height(&self) -> u32 {
        self.bottom - self.location.line + 1
    }

    /// Number of distinct positions along the trace (at least 1: LOCATION itself).
    pub fn trace_positions(&self) -> u32 {
        self.boundary_trace.len.max(1)
    }
}

/// The spatial network of one image (II E): every pixel in exactly one region.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RegionNetwork {
    pub side: Side,
    pub frame: u64,
    /// Size of the (windowed, block-averaged) image the regions partition.
    pub width: u32,
    pub height: u32,
    pub params: ExtractionParams,
    pub regions: Vec<Region>,
    /// The pools the regions' spans index.
    pub trace_codes: Vec<u8>,
    pub intervals: Vec<Interval>,
    pub insiders: Vec<u32>,
    pub outsiders: Vec<Outsider>,
    pub interfaces: Vec<TraceSpan>,
    pub nearest: Vec<Nearest>,
    /// The windowed intensity image, row-major, if the eye was asked to pass it (II D's
    /// suggested alternative, for line-by-line intensity correlation in EYES).
    pub intensity_image: Option<Vec<u8>>,
    /// The same image's networks at coarser block factors, coarsest first, for EYES's
    /// coarse-to-fine fusion (issue 13); each level's own pyramid is empty, and each level's
    /// block factor is a multiple of the next finer one's (the last one's of this network's).
    pub pyramid: Vec<RegionNetwork>,
    /// The windowed image before block averaging, when the network was extracted from a
    /// block-averaged one (issue 13): what the per-pixel steps work on at the images' own size.
    pub original: Option<GreyImage>,
}

/// An 8-bit grey image, row by row.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct GreyImage {
    pub width: u32,
    pub height: u32,
    pub pixels: Vec<u8>,
}

impl GreyImage {
    /// Its pixels are exactly width × height, within [`MAX_IMAGE_PIXELS`].
    pub fn check(&self) -> Result<(), String> {
        let n = self.width as u64 * self.height as u64;
        if n > MAX_IMAGE_PIXELS || self.pixels.len() as u64 != n {
            return Err(format!(
                "a {}×{} image of {} bytes",
                self.width,
                self.height,
                self.pixels.len()
            ));
        }
        Ok(())
    }

    pub fn at(&self, x: u32, y: u32) -> u8 {
        self.pixels[(y * self.width + x) as usize]
    }
}

/// The largest image a message carries (pixels): the eyes' own limit.
pub const MAX_IMAGE_PIXELS: u64 = 64 << 20;

/// The most levels a pyramid may carry (a block factor doubles per level: 2^8 is beyond any
/// image the eyes accept).
pub const MAX_PYRAMID_LEVELS: usize = 8;

/// Why a decoded network is not self-consistent.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("region {region}: {problem}")]
pub struct InvalidNetwork {
    pub region: usize,
    pub problem: String,
}

impl RegionNetwork {
    /// A network with no regions yet, whose pools are filled in region order.
    pub fn empty(
        side: Side,
        frame: u64,
        width: u32,
        height: u32,
        params: ExtractionParams,
    ) -> Self {
        RegionNetwork {
            side,
            frame,
            width,
            height,
            params,
            regions: Vec::new(),
            trace_codes: Vec::new(),
            intervals: Vec::new(),
            insiders: Vec::new(),
            outsiders: Vec::new(),
            interfaces: Vec::new(),
            nearest: Vec::new(),
            intensity_image: None,
            pyramid: Vec::new(),
            original: None,
        }
    }

    /// BOUNDARY_TRACE of region `r`.
    pub fn trace_of(&self, r: usize) -> &[u8] {
        &self.trace_codes[self.regions[r].boundary_trace.range()]
    }

    /// The line intervals of region `r`.
    pub fn intervals_of(&self, r: usize) -> &[Interval] {
        &self.intervals[self.regions[r].intervals.range()]
    }

    /// INSIDERS of region `r`, ascending.
    pub fn insiders_of(&self, r: usize) -> &[u32] {
        &self.insiders[self.regions[r].insiders.range()]
    }

    /// OUTSIDERS of region `r`, ascending by region.
    pub fn outsiders_of(&self, r: usize) -> &[Outsider] {
        &self.outsiders[self.regions[r].outsiders.range()]
    }

    /// The interface substrings of one OUTSIDE link.
    pub fn interface_of(&self, outsider: &Outsider) -> &[TraceSpan] {
        &self.interfaces[outsider.interface.range()]
    }

    /// The *nearest* links of region `r`, ascending by region.
    pub fn nearest_of(&self, r: usize) -> &[Nearest] {
        &self.nearest[self.regions[r].nearest.range()]
    }

    /// Checks the invariants a consumer indexes by: every span inside its pool, every
    /// reference in range, every coordinate inside the image, intervals ordered and summing to
    /// AREA, every intensity a grey level. After this the accessors cannot panic.
    pub fn check(&self) -> Result<(), InvalidNetwork> {
        let fail = |region: usize, problem: String| Err(InvalidNetwork { region, problem });
        if self.pyramid.len() > MAX_PYRAMID_LEVELS {
            return fail(0, format!("a pyramid of {} levels", self.pyramid.len()));
        }
        let mut finer = self.params.block.max(1);
        for (k, level) in self.pyramid.iter().enumerate().rev() {
            let block = level.params.block;
            let coarser = block > finer && block % finer == 0;
            if !coarser || !level.pyramid.is_empty() || level.side != self.side {
                return fail(0, format!("pyramid level {k} (block {block}) is not a coarser level of this one (block {finer})"));
            }
            level.check().map_err(|e| InvalidNetwork {
                region: e.region,
                problem: format!("pyramid level {k}: {}", e.problem),
            })?;
            finer = block;
        }
        if let Some(original) = &self.original {
            original.check().map_err(|p| InvalidNetwork {
                region: 0,
                problem: format!("original image: {p}"),
            })?;
            let k = self.params.block.max(1);
            if original.width / k != self.width || original.height / k != self.height {
                return fail(
                    0,
                    format!(
                        "original image of {}×{} for {}×{} at block {k}",
                        original.width, original.height, self.width, self.height
                    ),
                );
            }
        }
        if let Some(image) = &self.intensity_image {
            if image.len() as u64 != self.width as u64 * self.height as u64 {
                return fail(0, format!("intensity image of {} bytes", image.len()));
            }
        }
        if self.trace_codes.iter().any(|&c| c > 7) {
            return fail(0, "trace code above 7".into());
        }
        let count = self.regions.len() as u64;
        let in_range = |id: u32| (id as u64) < count;
        for (index, region) in self.regions.iter().enumerate() {
            let spans = [
                (region.boundary_trace, self.trace_codes.len(), "trace"),
                (region.intervals, self.intervals.len(), "intervals"),
                (region.insiders, self.insiders.len(), "insiders"),
                (region.outsiders, self.outsiders.len(), "outsiders"),
                (region.nearest, self.nearest.len(), "nearest"),
            ];
            for (span, pool, name) in spans {
                if !span.within(pool) {
                    return fail(
                        index,
                        format!("{name} span {span:?} outside its pool of {pool}"),
                    );
                }
            }
            // Intensities are means and differences of 8-bit pixels: NaN or out of range
            // would poison every doubt computed from them.
            let grey = |v: f32| (0.0..=255.0).contains(&v);
            if !grey(region.intensity) {
                return fail(
                    index,
                    format!("intensity {} not in 0..=255", region.intensity),
                );
            }
            if let Some(e) = region.shade_vector.0.iter().find(|e| !grey(e.intensity)) {
                return fail(
                    index,
                    format!("shade-vector intensity {} not in 0..=255", e.intensity),
                );
            }
            let loc = region.location;
            if loc.line >= self.height || loc.column >= self.width {
                return fail(index, format!("location {loc:?} outside the image"));
            }
            if region.bottom < loc.line || region.bottom >= self.height {
                return fail(index, format!("bottom {} out of range", region.bottom));
            }
            let mut area = 0u64;
            let mut previous: Option<Interval> = None;
            for interval in self.intervals_of(index) {
                if interval.start > interval.end || interval.end >= self.width {
                    return fail(index, format!("bad interval {interval:?}"));
                }
                if interval.line < loc.line || interval.line > region.bottom {
                    return fail(index, format!("interval {interval:?} outside its lines"));
                }
                if let Some(p) = previous {
                    let ordered = p.line < interval.line
                        || (p.line == interval.line && p.end < interval.start);
                    if !ordered {
                        return fail(index, format!("intervals out of order at {interval:?}"));
                    }
                }
                previous = Some(*interval);
                area += interval.len() as u64;
            }
            if area != region.area as u64 {
                return fail(
                    index,
                    format!("area {} but intervals hold {area}", region.area),
                );
            }
            let positions = region.trace_positions();
            for o in self.outsiders_of(index) {
                if !in_range(o.region) || o.region as usize == index {
                    return fail(index, format!("outsider {} out of range", o.region));
                }
                if !o.interface.within(self.interfaces.len()) {
                    return fail(
                        index,
                        format!("interface span {:?} outside its pool", o.interface),
                    );
                }
                let off_trace = self
                    .interface_of(o)
                    .iter()
                    .any(|s| s.len == 0 || s.start as u64 + s.len as u64 > positions as u64);
                if off_trace {
                    return fail(index, format!("interface with {} off the trace", o.region));
                }
            }
            if self
                .insiders_of(index)
                .iter()
                .any(|&i| !in_range(i) || i as usize == index)
            {
                return fail(index, "insider out of range".into());
            }
            if self
                .nearest_of(index)
                .iter()
                .any(|n| !in_range(n.region) || n.region as usize == index)
            {
                return fail(index, "nearest out of range".into());
            }
        }
        Ok(())
    }
}

impl crate::Message for RegionNetwork {
    const KIND: crate::MessageKind = crate::MessageKind::RegionNetwork;

    fn frame(&self) -> u64 {
        self.frame
    }

    fn validate(&self) -> Result<(), String> {
        self.check().map_err(|e| e.to_string())
    }
}
