//! Issue 6: the protocol decoder on arbitrary bytes (`protocol::fuzzing::decode_anything`):
//! every message kind, the header alone and the PFM reader answer a value or a typed error,
//! never a panic; a message that decodes passes its own checks and re-encodes to the same value.
#![no_main]

use libfuzzer_sys::fuzz_target;

fuzz_target!(|bytes: &[u8]| protocol::fuzzing::decode_anything(bytes));
