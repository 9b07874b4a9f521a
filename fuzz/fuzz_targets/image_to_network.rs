//! Issue 6: the image → network path on arbitrary bytes (`features::fuzzing::image_to_network`):
//! decoding in any supported format, the size limits, and for small images all of chapter II,
//! whose network must pass `check()` and survive the wire.
#![no_main]

use libfuzzer_sys::fuzz_target;

fuzz_target!(|bytes: &[u8]| features::fuzzing::image_to_network(bytes));
