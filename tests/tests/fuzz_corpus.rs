//! Issue 6, fuzzing in CI: the CI machine has one (stable) toolchain, and cargo-fuzz needs
//! nightly, so the fuzzers' properties (`protocol::fuzzing`, `features::fuzzing`, the very
//! functions the fuzz targets call) run here on the committed corpus and on a seeded mutation
//! of it: bit flips, interesting values, truncations, duplications and splices, as libFuzzer
//! mutates. Deterministic (SplitMix64 seeds); a failing input is written out for the fuzzer.

use std::path::{Path, PathBuf};

/// The seeded generator of EYES's random choice (SplitMix64), with a bounded draw.
struct Rng(eyes::control::SplitMix64);

impl Rng {
    fn next(&mut self) -> u64 {
        self.0.next_u64()
    }
    fn below(&mut self, n: usize) -> usize {
        (self.next() % n.max(1) as u64) as usize
    }
}

/// One to four mutations of `input`, with bytes spliced from `other`.
fn mutate(rng: &mut Rng, input: &[u8], other: &[u8]) -> Vec<u8> {
    const INTERESTING: [u32; 8] = [0, 1, 0x7F, 0x80, 0xFF, 0xFFFF, 0x7FFF_FFFF, u32::MAX];
    let mut bytes = input.to_vec();
    for _ in 0..1 + rng.below(4) {
        let at = rng.below(bytes.len());
        match rng.below(6) {
            0 if !bytes.is_empty() => bytes[at] ^= 1 << rng.below(8),
            1 if !bytes.is_empty() => bytes[at] = rng.next() as u8,
            2 if bytes.len() >= 4 => {
                let at = at.min(bytes.len() - 4);
                let value = INTERESTING[rng.below(INTERESTING.len())].to_le_bytes();
                bytes[at..at + 4].copy_from_slice(&value);
            }
            3 => bytes.truncate(at),
            4 if !bytes.is_empty() => {
                let len = rng.below(64.min(bytes.len() - at)) + 1;
                let copy = bytes[at..at + len].to_vec();
                let to = rng.below(bytes.len());
                bytes.splice(to..to, copy);
            }
            _ if !other.is_empty() => {
                let from = rng.below(other.len());
                let len = rng.below(256.min(other.len() - from)) + 1;
                let to = at.min(bytes.len());
                let end = (to + len).min(bytes.len());
                bytes.splice(to..end, other[from..from + len].iter().copied());
            }
            _ => {}
        }
    }
    bytes
}

fn corpus(target: &str) -> Vec<(PathBuf, Vec<u8>)> {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../fuzz/corpus")
        .join(target);
    let mut files: Vec<PathBuf> = std::fs::read_dir(&dir)
        .unwrap_or_else(|e| panic!("{}: {e}", dir.display()))
        .map(|e| e.unwrap().path())
        .collect();
    files.sort();
    assert!(!files.is_empty(), "{}: no seeds", dir.display());
    files
        .into_iter()
        .map(|p| {
            let bytes = std::fs::read(&p).unwrap();
            (p, bytes)
        })
        .collect()
}

/// Runs `property` on every seed and on `mutations` mutated inputs; a panicking input is
/// written to the scratch directory and the test fails naming it.
fn replay(target: &str, mutations: usize, seed: u64, property: fn(&[u8])) {
    let seeds = corpus(target);
    let check = |name: &str, bytes: &[u8]| {
        if std::panic::catch_unwind(|| property(bytes)).is_err() {
            let path = tests::scratch(&format!("fuzz-{target}")).join("crash");
            std::fs::write(&path, bytes).unwrap();
            panic!(
                "{target}: the property fails on {name}; the input is {} \
                 (`cargo +nightly fuzz run {target} {}` in fuzz/)",
                path.display(),
                path.display()
            );
        }
    };
    for (path, bytes) in &seeds {
        check(&path.display().to_string(), bytes);
    }
    let mut rng = Rng(eyes::control::SplitMix64(seed));
    for k in 0..mutations {
        let (_, input) = &seeds[rng.below(seeds.len())];
        let (_, other) = &seeds[rng.below(seeds.len())];
        let bytes = mutate(&mut rng, input, other);
        check(&format!("mutation {k} (seed {seed})"), &bytes);
    }
}

#[test]
fn the_decoder_survives_its_corpus_and_its_mutations() {
    replay("decode", 20_000, 1, protocol::fuzzing::decode_anything);
}

#[test]
fn the_image_path_survives_its_corpus_and_its_mutations() {
    replay(
        "image_to_network",
        6_000,
        2,
        features::fuzzing::image_to_network,
    );
}

/// The decoder's message seeds (`.bin`; the others are PFM files) speak this build's protocol:
/// a version bump that left them behind would have every seed stop at the header, and the
/// fuzzer never reach a body (seeds of version 2 did so from version 3 to 5).
#[test]
fn the_decoders_seeds_are_of_this_protocol_version() {
    let messages = corpus("decode")
        .into_iter()
        .filter(|(path, _)| path.extension().is_some_and(|e| e == "bin"));
    for (path, bytes) in messages {
        if let Err(e) = protocol::decode_header(&bytes) {
            panic!(
                "{}: {e} (re-make the seeds at version {})",
                path.display(),
                protocol::PROTOCOL_VERSION
            );
        }
    }
}
