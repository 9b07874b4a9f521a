//! Issue 6: the image → network path on arbitrary bytes: decoding (any of the supported
//! formats), the size limits, and for images that decode (small ones, to keep each run short)
//! the whole of chapter II — whose network must pass `check()` and survive the wire.
#![no_main]

use features::input::{load, InputOptions};
use libfuzzer_sys::fuzz_target;

fuzz_target!(|bytes: &[u8]| {
    let Ok(image) = load(
        std::io::Cursor::new(bytes),
        InputOptions {
            window: None,
            block: 1,
        },
    ) else {
        return;
    };
    if image.width() as u64 * image.height() as u64 > 96 * 96 {
        return;
    }
    let params = features::default_params();
    let network = features::extract(&image, protocol::Side::Left, 0, &params).network;
    network.check().expect("a consistent network");
    let bytes = protocol::encode_to_vec(&network, 0).expect("encodes");
    let (_, back) = protocol::decode::<protocol::RegionNetwork>(&bytes).expect("decodes");
    assert_eq!(back, network);
});
