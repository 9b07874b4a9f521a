//! Issue 6: the property the `decode` fuzz target checks, as a function, so that the fuzzer
//! (nightly, `fuzz/`) and the stable test suite (which replays the committed corpus and a seeded
//! mutation of it in CI) check one and the same thing.

use crate::{decode, decode_header, encode_to_vec, Fusion, Mesh, Message, RegionNetwork};

/// Arbitrary bytes into `decode_header`, `decode` of every message kind and the PFM reader:
/// each answers a value or a typed error, never a panic; a message that decodes passes its own
/// checks and re-encodes to an equal message. Panics when the property fails.
pub fn decode_anything(bytes: &[u8]) {
    let _ = decode_header(bytes);
    round_trip::<RegionNetwork>(bytes);
    round_trip::<Fusion>(bytes);
    round_trip::<Mesh>(bytes);
    let _ = crate::pfm::DisparityMap::from_pfm(bytes);
}

fn round_trip<M: Message + PartialEq + std::fmt::Debug>(bytes: &[u8]) {
    if let Ok((header, message)) = decode::<M>(bytes) {
        assert!(
            message.validate().is_ok(),
            "a decoded message passes its checks"
        );
        let again =
            encode_to_vec(&message, header.timestamp_ns).expect("a decoded message encodes");
        let (_, back) = decode::<M>(&again).expect("what was encoded decodes");
        assert_eq!(back, message);
    }
}
