//! Round trips and typed rejections of the envelope (issue 2, item 6).

use proptest::prelude::*;
use protocol::*;

/// A network of `regions` two-line bars, each the outsider and nearest of the next.
fn network(frame: u64, regions: usize) -> RegionNetwork {
    let params = ExtractionParams {
        contrast: 8,
        block: 1,
        window: Some(Window {
            x: 1,
            y: 2,
            width: 64,
            height: 40,
        }),
        consume_gradient: 12,
        nearest_reach: 16,
    };
    let mut net = RegionNetwork::empty(Side::Left, frame, 64, 2 * regions as u32 + 2, params);
    let span = |start: usize, len: usize| Span {
        start: start as u32,
        len: len as u32,
    };
    for i in 0..regions {
        let (line, column, width) = (2 * i as u32, 3, 5);
        let neighbour = (regions > 1).then_some(((i + 1) % regions) as u32);
        let trace = span(net.trace_codes.len(), 4);
        net.trace_codes.extend_from_slice(&[0, 6, 4, 2]);
        let intervals = span(net.intervals.len(), 2);
        net.intervals.push(Interval {
            line,
            start: column,
            end: column + width - 1,
        });
        net.intervals.push(Interval {
            line: line + 1,
            start: column,
            end: column + width - 1,
        });
        let outsiders = span(net.outsiders.len(), neighbour.is_some() as usize);
        let nearest = span(net.nearest.len(), neighbour.is_some() as usize);
        if let Some(region) = neighbour {
            let interface = span(net.interfaces.len(), 1);
            net.interfaces.push(TraceSpan { start: 0, len: 2 });
            net.outsiders.push(Outsider { region, interface });
            net.nearest.push(Nearest {
                region,
                distance: 3,
            });
        }
        net.regions.push(Region {
            region_type: RegionType::Shaded,
            location: Location { line, column },
            bottom: line + 1,
            area: 2 * width,
            vertical_size: 2,
            intensity: 101.5,
            shade_vector: ShadeVector([
                ShadeEntry {
                    count: 3,
                    intensity: 9.0,
                },
                ShadeEntry::default(),
                ShadeEntry {
                    count: 1,
                    intensity: 30.0,
                },
                ShadeEntry::default(),
            ]),
            boundary_trace: trace,
            intervals,
            insiders: span(0, 0),
            outsiders,
            nearest,
        });
    }
    net
}

#[test]
fn a_network_round_trips() {
    let net = network(7, 3);
    let bytes = encode_to_vec(&net, 123_456).unwrap();
    assert_eq!(bytes.len(), encoded_len(&net).unwrap());
    let (header, back): (Header, RegionNetwork) = decode(&bytes).unwrap();
    assert_eq!(header.frame, 7);
    assert_eq!(header.timestamp_ns, 123_456);
    assert_eq!(header.kind, MessageKind::RegionNetwork);
    assert_eq!(back, net);
}

#[test]
fn wrong_magic_version_kind_are_typed_errors() {
    let bytes = encode_to_vec(&network(1, 2), 0).unwrap();
    let mut bad = bytes.clone();
    bad[0] = b'X';
    assert!(matches!(
        decode::<RegionNetwork>(&bad),
        Err(DecodeError::BadMagic { .. })
    ));
    let mut bad = bytes.clone();
    bad[4..6].copy_from_slice(&99u16.to_le_bytes());
    assert_eq!(
        decode::<RegionNetwork>(&bad).unwrap_err(),
        DecodeError::UnknownVersion { found: 99 }
    );
    let mut bad = bytes.clone();
    bad[6..8].copy_from_slice(&77u16.to_le_bytes());
    assert_eq!(
        decode::<RegionNetwork>(&bad).unwrap_err(),
        DecodeError::UnknownKind { found: 77 }
    );
}

#[test]
fn truncated_and_oversized_bodies_are_typed_errors() {
    let bytes = encode_to_vec(&network(1, 2), 0).unwrap();
    for cut in [0, 5, HEADER_LEN - 1, HEADER_LEN, bytes.len() - 1] {
        assert!(
            matches!(
                decode::<RegionNetwork>(&bytes[..cut]),
                Err(DecodeError::Truncated { .. })
            ),
            "cut at {cut}"
        );
    }
    let mut bad = bytes.clone();
    bad[24..28].copy_from_slice(&u32::MAX.to_le_bytes());
    assert!(matches!(
        decode::<RegionNetwork>(&bad),
        Err(DecodeError::Oversized { .. })
    ));
    let mut long = bytes.clone();
    long.extend_from_slice(&[0, 0]);
    let len = (long.len() - HEADER_LEN) as u32;
    long[24..28].copy_from_slice(&len.to_le_bytes());
    assert_eq!(
        decode::<RegionNetwork>(&long).unwrap_err(),
        DecodeError::TrailingBytes { extra: 2 }
    );
}

#[test]
fn a_frame_mismatch_and_an_inconsistent_network_are_rejected() {
    let mut bytes = encode_to_vec(&network(4, 2), 0).unwrap();
    bytes[8..16].copy_from_slice(&5u64.to_le_bytes());
    assert_eq!(
        decode::<RegionNetwork>(&bytes).unwrap_err(),
        DecodeError::FrameMismatch { header: 5, body: 4 }
    );
    let mut net = network(4, 2);
    net.outsiders[0].region = 9;
    let bytes = encode_to_vec(&net, 0).unwrap();
    assert!(matches!(
        decode::<RegionNetwork>(&bytes),
        Err(DecodeError::Invalid(_))
    ));
}

/// Found by the mutation replay of the fuzz corpus: a NaN intensity decoded, passed the checks
/// and could not round-trip (NaN ≠ NaN); every doubt EYES computed from it would be NaN.
#[test]
fn a_non_finite_or_out_of_range_intensity_is_rejected() {
    for bad in [f32::NAN, f32::INFINITY, -1.0, 256.0] {
        let mut net = network(4, 2);
        net.regions[1].intensity = bad;
        let bytes = encode_to_vec(&net, 0).unwrap();
        assert!(
            matches!(decode::<RegionNetwork>(&bytes), Err(DecodeError::Invalid(e)) if e.contains("intensity")),
            "{bad}"
        );
        let mut net = network(4, 2);
        net.regions[0].shade_vector.0[2].intensity = bad;
        let bytes = encode_to_vec(&net, 0).unwrap();
        assert!(
            matches!(
                decode::<RegionNetwork>(&bytes),
                Err(DecodeError::Invalid(_))
            ),
            "{bad}"
        );
    }
}

#[test]
fn encode_into_a_short_buffer_says_how_much_is_needed() {
    let net = network(1, 2);
    let needed = encoded_len(&net).unwrap();
    let mut small = vec![0u8; needed - 1];
    assert_eq!(
        encode_into(&net, 0, &mut small).unwrap_err(),
        EncodeError::BufferTooSmall {
            needed,
            actual: needed - 1
        }
    );
}

proptest! {
    #[test]
    fn random_bytes_never_panic(bytes in proptest::collection::vec(any::<u8>(), 0..400)) {
        let _ = decode::<RegionNetwork>(&bytes);
    }

    #[test]
    fn corrupted_messages_never_panic(frame in any::<u64>(), regions in 0usize..6,
                                      flips in proptest::collection::vec((any::<usize>(), any::<u8>()), 1..8)) {
        let mut bytes = encode_to_vec(&network(frame, regions), 9).unwrap();
        let (_, back): (Header, RegionNetwork) = decode(&bytes).unwrap();
        prop_assert_eq!(back, network(frame, regions));
        for (at, value) in flips {
            let at = at % bytes.len();
            bytes[at] ^= value | 1;
        }
        let _ = decode::<RegionNetwork>(&bytes);
    }
}
