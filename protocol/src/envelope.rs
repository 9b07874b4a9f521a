//! The envelope every message travels in (DESIGN.md, "Messages and wire format").
//!
//! Layout, little endian, [`HEADER_LEN`] bytes then the body:
//!
//! | offset | size | field |
//! |---|---|---|
//! | 0 | 4 | magic `b"STRP"` |
//! | 4 | 2 | protocol version |
//! | 6 | 2 | message kind |
//! | 8 | 8 | frame number |
//! | 16 | 8 | capture timestamp, nanoseconds since the Unix epoch |
//! | 24 | 4 | body length in bytes |
//! | 28 | n | body (bincode, see `codec`) |
//!
//! A reader checks magic, version, kind and length before it decodes a byte of the body, and
//! answers a [`DecodeError`], never a panic.

use crate::codec;
use serde::{de::DeserializeOwned, Serialize};

/// The first four bytes of every message.
pub const MAGIC: [u8; 4] = *b"STRP";
/// Bumped whenever a message type changes shape or what a valid one may hold (4: a sub-pixel
/// disparity may lie up to [`crate::MAX_SUBPIXEL_SHIFT`] from its integer one; 5: that shift
/// widened from 4.5 to 16.5 pixels for fusions finer than block 4).
pub const PROTOCOL_VERSION: u16 = 5;
/// Size of the fixed header that precedes every body.
pub const HEADER_LEN: usize = 28;
/// The largest body accepted (256 MiB): far above a network of a 64-megapixel image
/// (the largest input the eyes accept), small enough to bound what a reader allocates.
pub const MAX_BODY_LEN: usize = 256 << 20;

/// What a message is; the numbers are part of the wire format.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[repr(u16)]
pub enum MessageKind {
    RegionNetwork = 1,
    Fusion = 2,
    Mesh = 3,
}

impl MessageKind {
    fn from_u16(value: u16) -> Option<Self> {
        match value {
            1 => Some(Self::RegionNetwork),
            2 => Some(Self::Fusion),
            3 => Some(Self::Mesh),
            _ => None,
        }
    }
}

/// A message type of the pipeline.
pub trait Message: Serialize + DeserializeOwned {
    const KIND: MessageKind;
    /// The frame number carried in the envelope.
    fn frame(&self) -> u64;
    /// Semantic checks a well-formed body must also pass (indices in range, ...), so that a
    /// consumer can index without checking again.
    fn validate(&self) -> Result<(), String>;
}

/// The decoded fixed header.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Header {
    pub kind: MessageKind,
    pub frame: u64,
    pub timestamp_ns: u64,
    pub body_len: usize,
}

#[derive(Debug, thiserror::Error, PartialEq, Eq)]
pub enum DecodeError {
    #[error("message truncated: {needed} bytes needed, {actual} present")]
    Truncated { needed: usize, actual: usize },
    #[error("bad magic {found:02x?}: not a stereopsis message")]
    BadMagic { found: [u8; 4] },
    #[error("protocol version {found} is not supported (this build speaks {PROTOCOL_VERSION})")]
    UnknownVersion { found: u16 },
    #[error("unknown message kind {found}")]
    UnknownKind { found: u16 },
    #[error("expected a {expected:?} message, got {found:?}")]
    WrongKind {
        expected: MessageKind,
        found: MessageKind,
    },
    #[error("body of {len} bytes exceeds the limit of {MAX_BODY_LEN} bytes")]
    Oversized { len: usize },
    #[error("body does not decode: {0}")]
    Body(String),
    #[error("body has {extra} bytes after the message")]
    TrailingBytes { extra: usize },
    #[error("header says frame {header}, body says frame {body}")]
    FrameMismatch { header: u64, body: u64 },
    #[error("message is inconsistent: {0}")]
    Invalid(String),
}

#[derive(Debug, thiserror::Error, PartialEq, Eq)]
pub enum EncodeError {
    #[error("body of {len} bytes exceeds the limit of {MAX_BODY_LEN} bytes")]
    Oversized { len: usize },
    #[error("destination of {actual} bytes is too small for a message of {needed} bytes")]
    BufferTooSmall { needed: usize, actual: usize },
    #[error("body does not encode: {0}")]
    Body(String),
}

/// Total length (header + body) of `message` on the wire.
pub fn encoded_len<M: Message>(message: &M) -> Result<usize, EncodeError> {
    let len = codec::body_len(message).map_err(EncodeError::Body)?;
    if len > MAX_BODY_LEN {
        return Err(EncodeError::Oversized { len });
    }
    Ok(HEADER_LEN + len)
}

/// Writes `message` into `dst` (e.g. an iceoryx2 loaned sample) and returns the bytes used.
/// `dst` must hold at least [`encoded_len`] bytes.
pub fn encode_into<M: Message>(
    message: &M,
    timestamp_ns: u64,
    dst: &mut [u8],
) -> Result<usize, EncodeError> {
    if dst.len() < HEADER_LEN {
        return Err(EncodeError::BufferTooSmall {
            needed: HEADER_LEN,
            actual: dst.len(),
        });
    }
    let (head, body) = dst.split_at_mut(HEADER_LEN);
    let len = codec::encode_body(message, body).map_err(|failure| match failure {
        codec::EncodeFailure::DestinationTooSmall => EncodeError::BufferTooSmall {
            needed: codec::body_len(message).map_or(0, |len| len + HEADER_LEN),
            actual: HEADER_LEN + body.len(),
        },
        codec::EncodeFailure::Other(e) => EncodeError::Body(e),
    })?;
    if len > MAX_BODY_LEN {
        return Err(EncodeError::Oversized { len });
    }
    head[0..4].copy_from_slice(&MAGIC);
    head[4..6].copy_from_slice(&PROTOCOL_VERSION.to_le_bytes());
    head[6..8].copy_from_slice(&(M::KIND as u16).to_le_bytes());
    head[8..16].copy_from_slice(&message.frame().to_le_bytes());
    head[16..24].copy_from_slice(&timestamp_ns.to_le_bytes());
    head[24..28].copy_from_slice(&(len as u32).to_le_bytes());
    Ok(HEADER_LEN + len)
}

/// `message` on the wire, in a fresh vector (files, tests; IPC uses [`encode_into`]).
pub fn encode_to_vec<M: Message>(message: &M, timestamp_ns: u64) -> Result<Vec<u8>, EncodeError> {
    let mut buffer = vec![0u8; encoded_len(message)?];
    let used = encode_into(message, timestamp_ns, &mut buffer)?;
    buffer.truncate(used);
    Ok(buffer)
}

/// Checks and decodes the fixed header only.
pub fn decode_header(bytes: &[u8]) -> Result<Header, DecodeError> {
    if bytes.len() < HEADER_LEN {
        return Err(DecodeError::Truncated {
            needed: HEADER_LEN,
            actual: bytes.len(),
        });
    }
    let magic: [u8; 4] = bytes[0..4].try_into().expect("4 bytes");
    if magic != MAGIC {
        return Err(DecodeError::BadMagic { found: magic });
    }
    let version = u16::from_le_bytes(bytes[4..6].try_into().expect("2 bytes"));
    if version != PROTOCOL_VERSION {
        return Err(DecodeError::UnknownVersion { found: version });
    }
    let raw_kind = u16::from_le_bytes(bytes[6..8].try_into().expect("2 bytes"));
    let kind =
        MessageKind::from_u16(raw_kind).ok_or(DecodeError::UnknownKind { found: raw_kind })?;
    let frame = u64::from_le_bytes(bytes[8..16].try_into().expect("8 bytes"));
    let timestamp_ns = u64::from_le_bytes(bytes[16..24].try_into().expect("8 bytes"));
    let body_len = u32::from_le_bytes(bytes[24..28].try_into().expect("4 bytes")) as usize;
    if body_len > MAX_BODY_LEN {
        return Err(DecodeError::Oversized { len: body_len });
    }
    Ok(Header {
        kind,
        frame,
        timestamp_ns,
        body_len,
    })
}

/// Checks the envelope, decodes the body as `M` and validates it.
pub fn decode<M: Message>(bytes: &[u8]) -> Result<(Header, M), DecodeError> {
    let header = decode_header(bytes)?;
    if header.kind != M::KIND {
        return Err(DecodeError::WrongKind {
            expected: M::KIND,
            found: header.kind,
        });
    }
    let needed = HEADER_LEN + header.body_len;
    if bytes.len() < needed {
        return Err(DecodeError::Truncated {
            needed,
            actual: bytes.len(),
        });
    }
    let body = &bytes[HEADER_LEN..needed];
    let (message, used): (M, usize) = codec::decode_body(body).map_err(DecodeError::Body)?;
    if used != body.len() {
        return Err(DecodeError::TrailingBytes {
            extra: body.len() - used,
        });
    }
    if message.frame() != header.frame {
        return Err(DecodeError::FrameMismatch {
            header: header.frame,
            body: message.frame(),
        });
    }
    message.validate().map_err(DecodeError::Invalid)?;
    Ok((header, message))
}
