//! The contract between the stereopsis stages: message types, the wire envelope and codec,
//! and the iceoryx2 service names. It depends on no stage; every stage depends on it.
//!
//! The thesis's "data structure history" (I D) passes a spatial network of regions from
//! L_EYE and R_EYE up to EYES; [`RegionNetwork`] is that network on the wire.

pub mod camera;
mod codec;
pub mod colour;
mod envelope;
mod fusion;
pub mod fuzzing;
#[cfg(feature = "ipc")]
pub mod ipc;
mod mesh;
mod network;
pub mod pfm;
#[cfg(feature = "ipc")]
pub mod process;
#[cfg(feature = "ipc")]
pub mod report;
pub mod services;

pub use envelope::{
    decode, decode_header, encode_into, encode_to_vec, encoded_len, DecodeError, EncodeError,
    Header, Message, MessageKind, HEADER_LEN, MAGIC, MAX_BODY_LEN, PROTOCOL_VERSION,
};
pub use fusion::{FusedPoint, Fusion, SteregionRecord, MAX_SUBPIXEL_SHIFT};
pub use mesh::{Mesh, RigCamera};
pub use network::{
    ArrowDirection, ChainDirection, ExtractionParams, GreyImage, Interval, InvalidNetwork,
    Location, Nearest, Outsider, Region, RegionNetwork, RegionType, ShadeEntry, ShadeVector, Side,
    Span, TraceSpan, Window, MAX_IMAGE_PIXELS, MAX_PYRAMID_LEVELS,
};
