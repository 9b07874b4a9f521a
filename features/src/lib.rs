//! Thesis chapter II as a library: from an 8-bit image to the spatial network of regions that
//! L_EYE and R_EYE pass to EYES. No I/O, no IPC: the eye binaries convert at the boundary.
//!
//! The pipeline, one module per mechanism: [`input`] (I C: window, block averaging),
//! [`arrows`] (II B: gradient arrows, the 8-bit cell), [`grouping`] (II C: regions of uniform
//! intensity and of change, consumption), [`trace`] and [`characterize`] (II D), [`network`]
//! (II E: OUTSIDE / INSIDE) and [`nearest`] (Appendix 2); [`plot`] draws the thesis's pictures.

pub mod arrows;
pub mod characterize;
pub mod grouping;
pub mod input;
pub mod nearest;
pub mod network;
pub mod plot;
pub mod trace;
mod union_find;

use image::GrayImage;
use protocol::{ExtractionParams, Outsider, Region, RegionNetwork, Side};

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
    let characterized = characterize::characterize(image, &arrows, &grouping);
    let adjacency = network::Adjacency::build(&grouping.labels, w, h, grouping.region_count());
    let enclosers = network::enclosers(&adjacency);
    let traces: Vec<&[(u32, u32)]> = characterized
        .iter()
        .map(|c| c.trace.positions.as_slice())
        .collect();
    let nearest = nearest::nearest(
        &grouping.labels,
        w,
        h,
        &traces,
        &enclosers,
        &adjacency,
        params.nearest_reach,
    );
    let regions = characterized
        .into_iter()
        .zip(nearest)
        .enumerate()
        .map(|(r, (c, nearest))| {
            let (insiders, outsiders): (Vec<u32>, Vec<u32>) = adjacency
                .of(r as u32)
                .iter()
                .partition(|&&q| enclosers[q as usize] == Some(r as u32));
            let interfaces =
                network::interfaces(&grouping.labels, w, h, &c.trace.positions, &outsiders);
            let vertical_size = c.trace.codes.iter().filter(|&&d| d % 4 != 0).count() as u32;
            Region {
                region_type: c.region_type,
                location: c.location,
                bottom: c.bottom,
                area: c.area,
                boundary_trace: c.trace.codes,
                vertical_size,
                intensity: c.intensity,
                shade_vector: c.shade_vector,
                insiders,
                outsiders: outsiders
                    .into_iter()
                    .zip(interfaces)
                    .map(|(region, interface)| Outsider { region, interface })
                    .collect(),
                nearest,
                intervals: c.intervals,
            }
        })
        .collect();
    let network = RegionNetwork {
        side,
        frame,
        width: w as u32,
        height: h as u32,
        params: *params,
        regions,
        intensity_image: None,
    };
    Extraction {
        arrows,
        grouping,
        network,
    }
}
