//! Thesis chapter II as a library: from an 8-bit image to the spatial network of regions that
//! L_EYE and R_EYE pass to EYES. No I/O, no IPC: the eye binaries convert at the boundary.
//!
//! The pipeline, one module per mechanism: [`input`] (I C: window, block averaging),
//! [`arrows`] (II B: gradient arrows, the 8-bit cell), [`grouping`] (II C: regions of uniform
//! intensity and of change, consumption), [`trace`] and [`characterize`] (II D), [`network`]
//! (II E: OUTSIDE / INSIDE) and [`nearest`] (Appendix 2); [`plot`] draws the thesis's pictures.

pub mod arrows;
pub mod characterize;
pub mod fuzzing;
pub mod grouping;
pub mod input;
pub mod nearest;
pub mod network;
pub mod plot;
pub mod rectify;
pub mod trace;
mod union_find;

use image::GrayImage;
use protocol::{ExtractionParams, Region, RegionNetwork, Side, Span};

/// Defaults chosen from measurements on real images; see `ARCHITECTURE.md`, "Defaults".
pub const DEFAULT_CONTRAST: u8 = 8;
pub const DEFAULT_CONSUME_GRADIENT: u8 = 16;
pub const DEFAULT_NEAREST_REACH: u32 = 16;

/// The default parameters for an image used whole at full resolution.
pub fn default_params() -> ExtractionParams {
    ExtractionParams {
        contrast: DEFAULT_CONTRAST,
        block: 1,
        window: None,
        consume_gradient: DEFAULT_CONSUME_GRADIENT,
        nearest_reach: DEFAULT_NEAREST_REACH,
    }
}

/// Everything extraction computes, for callers (plots, tests) that want more than the network.
pub struct Extraction {
    pub arrows: arrows::GradientArrows,
    pub grouping: grouping::Grouping,
    pub network: RegionNetwork,
}

/// Extracts the spatial network of `image` (already windowed and block-averaged as
/// `params.window` and `params.block` record).
pub fn extract(image: &GrayImage, side: Side, frame: u64, params: &ExtractionParams) -> Extraction {
    let arrows = arrows::GradientArrows::compute(image, params.contrast);
    let grouping = grouping::group(
        image,
        &arrows,
        grouping::GroupingParams {
            contrast: params.contrast,
            consume_gradient: params.consume_gradient,
        },
    );
    let (w, h) = (grouping.width, grouping.height);
    let n = grouping.region_count();
    let ch = characterize::characterize(image, &arrows, &grouping);
    // The traces' scans give the enclosers, and one walk along every trace each region's
    // outsiders with their interfaces, and its insiders.
    let enclosers = network::enclosers(
        &ch.padded,
        &ch.outer,
        ch.stats
            .iter()
            .map(|s| (s.location.column, s.location.line)),
    );
    let walked = network::Walked::walk(&ch.padded, &ch.positions, &ch.position_spans, &enclosers);
    let (nearest, nearest_spans) = nearest::nearest(
        &grouping.labels,
        w,
        h,
        &ch.positions,
        &ch.position_spans,
        &enclosers,
        &walked,
        params.nearest_reach,
    );
    let network::Walked {
        outsiders,
        outsider_spans,
        interfaces,
        insiders,
        insider_spans,
    } = walked;
    let mut network = RegionNetwork {
        nearest,
        insiders,
        outsiders,
        interfaces,
        ..RegionNetwork::empty(side, frame, w as u32, h as u32, *params)
    };
    network.regions.reserve_exact(n);
    for (r, stats) in ch.stats.iter().enumerate() {
        network.regions.push(Region {
            region_type: stats.region_type,
            location: stats.location,
            bottom: stats.bottom,
            area: stats.area,
            vertical_size: stats.vertical_size,
            intensity: stats.intensity,
            shade_vector: stats.shade_vector,
            boundary_trace: ch.trace_spans[r],
            intervals: ch.interval_spans[r],
            insiders: insider_spans[r],
            outsiders: outsider_spans[r],
            nearest: nearest_spans[r],
        });
    }
    network.trace_codes = ch.trace_codes;
    network.intervals = ch.intervals;
    Extraction {
        arrows,
        grouping,
        network,
    }
}

/// `items` (key, value) grouped by key into one pool and one span per key in `0..keys`, each
/// group in the items' order: a counting sort, into the layout of the message's pools.
pub(crate) fn grouped<T: Copy>(
    keys: usize,
    items: impl Iterator<Item = (u32, T)> + Clone,
    fill: T,
) -> (Vec<T>, Vec<Span>) {
    let mut spans = vec![Span { start: 0, len: 0 }; keys];
    for (k, _) in items.clone() {
        spans[k as usize].len += 1;
    }
    let mut total = 0;
    for span in &mut spans {
        span.start = total;
        total += span.len;
    }
    let mut pool = vec![fill; total as usize];
    let mut cursor: Vec<u32> = spans.iter().map(|s| s.start).collect();
    for (k, value) in items {
        let slot = &mut cursor[k as usize];
        pool[*slot as usize] = value;
        *slot += 1;
    }
    (pool, spans)
}
