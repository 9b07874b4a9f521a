//! Issue 6: the property the `image_to_network` fuzz target checks, as a function shared by the
//! fuzzer (nightly, `fuzz/`) and the stable test suite (corpus replay and seeded mutation in CI).

use crate::input::{load, InputOptions};

/// The largest image (in pixels) taken through all of chapter II, to keep each run short.
pub const LARGEST_EXTRACTED: u64 = 96 * 96;

/// Arbitrary bytes through image decoding (any supported format) and the size limits; an image
/// that decodes, up to [`LARGEST_EXTRACTED`] pixels, through all of chapter II, whose network
/// must pass `check()` and survive the wire. Panics when the property fails.
pub fn image_to_network(bytes: &[u8]) {
    let options = InputOptions {
        window: None,
        block: 1,
    };
    let Ok(image) = load(std::io::Cursor::new(bytes), options) else {
        return;
    };
    if image.width() as u64 * image.height() as u64 > LARGEST_EXTRACTED {
        return;
    }
    let params = crate::default_params();
    let network = crate::extract(&image, protocol::Side::Left, 0, &params).network;
    network.check().expect("a consistent network");
    let bytes = protocol::encode_to_vec(&network, 0).expect("encodes");
    let (_, back) = protocol::decode::<protocol::RegionNetwork>(&bytes).expect("decodes");
    assert_eq!(back, network);
}
