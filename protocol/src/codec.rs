//! The body codec: bincode 2 over serde, kept behind this one module so that it can be
//! swapped (postcard, wincode) without touching any stage.

use serde::{de::DeserializeOwned, Serialize};

/// Fixed-size little-endian integers would waste space on the many small numbers of a
/// network; bincode's standard configuration (varints, little endian) is used, with a
/// decode limit so a hostile length prefix cannot make the decoder allocate without bound.
fn config() -> impl bincode::config::Config {
    bincode::config::standard().with_limit::<{ crate::MAX_BODY_LEN }>()
}

pub(crate) fn body_len<T: Serialize>(value: &T) -> Result<usize, String> {
    let mut size = bincode::enc::write::SizeWriter::default();
    bincode::serde::encode_into_writer(value, &mut size, config()).map_err(|e| e.to_string())?;
    Ok(size.bytes_written)
}

/// Why a body did not encode.
pub(crate) enum EncodeFailure {
    /// The destination slice ended before the body did.
    DestinationTooSmall,
    Other(String),
}

pub(crate) fn encode_body<T: Serialize>(value: &T, dst: &mut [u8]) -> Result<usize, EncodeFailure> {
    bincode::serde::encode_into_slice(value, dst, config()).map_err(|e| match e {
        bincode::error::EncodeError::UnexpectedEnd => EncodeFailure::DestinationTooSmall,
        other => EncodeFailure::Other(other.to_string()),
    })
}

pub(crate) fn decode_body<T: DeserializeOwned>(body: &[u8]) -> Result<(T, usize), String> {
    bincode::serde::decode_from_slice(body, config()).map_err(|e| e.to_string())
}
