//! Extraction time of one image (issue 2): the Cones left image at full size (450×375) and
//! at four sizes (windows of it), to show the growth with image area.
//!
//! `cargo bench -p features --bench extract`

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion, Throughput};
use features::input::{load, prepare, InputOptions};
use protocol::{Side, Window};
use std::io::Cursor;

const CONES: &[u8] = include_bytes!("../../data/middlebury2003/cones/im2.png");

fn extraction(c: &mut Criterion) {
    // As l_eye does: a frame's buffers are kept for the next (see `keep_freed_memory`).
    protocol::process::keep_freed_memory();
    let image = load(
        Cursor::new(CONES),
        InputOptions {
            window: None,
            block: 1,
        },
    )
    .unwrap();
    let params = features::default_params();
    let mut group = c.benchmark_group("extract");
    for (w, h) in [(112, 94), (225, 188), (318, 265), (450, 375)] {
        let window = Window {
            x: (450 - w) / 2,
            y: (375 - h) / 2,
            width: w,
            height: h,
        };
        let part = prepare(
            &image,
            InputOptions {
                window: Some(window),
                block: 1,
            },
        )
        .unwrap();
        group.throughput(Throughput::Elements((w * h) as u64));
        group.bench_with_input(
            BenchmarkId::new("cones", format!("{w}x{h}")),
            &part,
            |b, part| b.iter(|| features::extract(part, Side::Left, 0, &params)),
        );
    }
    group.finish();
}

criterion_group!(benches, extraction);
criterion_main!(benches);
