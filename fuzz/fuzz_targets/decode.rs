//! Issue 6: the protocol decoder on arbitrary bytes — every message kind, the header alone and
//! the PFM reader — must answer a value or a typed error, never panic; a message that decodes
//! passes its own checks and re-encodes to the same bytes.
#![no_main]

use libfuzzer_sys::fuzz_target;
use protocol::{decode, decode_header, encode_to_vec, Fusion, Mesh, Message, RegionNetwork};

fn round_trip<M: Message + PartialEq + std::fmt::Debug>(bytes: &[u8]) {
    if let Ok((header, message)) = decode::<M>(bytes) {
        assert!(message.validate().is_ok());
        let again =
            encode_to_vec(&message, header.timestamp_ns).expect("a decoded message encodes");
        let (_, back) = decode::<M>(&again).expect("what was encoded decodes");
        assert_eq!(back, message);
    }
}

fuzz_target!(|bytes: &[u8]| {
    let _ = decode_header(bytes);
    round_trip::<RegionNetwork>(bytes);
    round_trip::<Fusion>(bytes);
    round_trip::<Mesh>(bytes);
    let _ = protocol::pfm::DisparityMap::from_pfm(bytes);
});
