//! Times each phase of extraction on one image, to see where the time goes.
//! `cargo run --release -p features --example phases -- IMAGE [REPEAT]`: each phase's least time
//! over REPEAT rounds (3 by default), the least being the one this machine's drift moves least.
use features::input::{load, InputOptions};
use std::time::Instant;

fn main() {
    let mut args = std::env::args().skip(1);
    let path = args.next().expect("an image path");
    let repeat: usize = args.next().map_or(3, |s| s.parse().expect("a count"));
    let image = load(
        std::io::BufReader::new(std::fs::File::open(path).unwrap()),
        InputOptions {
            window: None,
            block: 1,
        },
    )
    .unwrap();
    // As l_eye and the bench do: a frame's buffers are kept for the next.
    protocol::process::keep_freed_memory();
    let params = features::default_params();
    let names = [
        "arrows",
        "group",
        "characterize",
        "enclosers",
        "the walk",
        "nearest",
        "extract",
    ];
    let mut least = [std::time::Duration::MAX; 7];
    for _ in 0..repeat.max(1) {
        let t = Instant::now();
        let arrows = features::arrows::GradientArrows::compute(&image, params.contrast);
        let t1 = t.elapsed();
        let grouping = features::grouping::group(
            &image,
            &arrows,
            features::grouping::GroupingParams {
                contrast: params.contrast,
                consume_gradient: params.consume_gradient,
            },
        );
        let t2 = t.elapsed();
        let ch = features::characterize::characterize(&image, &arrows, &grouping);
        let t3 = t.elapsed();
        let enc = features::network::enclosers(
            &ch.padded,
            &ch.outer,
            ch.stats
                .iter()
                .map(|s| (s.location.column, s.location.line)),
        );
        let t4 = t.elapsed();
        let walked =
            features::network::Walked::walk(&ch.padded, &ch.positions, &ch.position_spans, &enc);
        let t5 = t.elapsed();
        let _n = features::nearest::nearest(
            &grouping.labels,
            grouping.width,
            grouping.height,
            &ch.positions,
            &ch.position_spans,
            &enc,
            &walked,
            params.nearest_reach,
        );
        let t6 = t.elapsed();
        let _ = features::extract(&image, protocol::Side::Left, 0, &params);
        let t7 = t.elapsed();
        let times = [t1, t2 - t1, t3 - t2, t4 - t3, t5 - t4, t6 - t5, t7 - t6];
        for (l, t) in least.iter_mut().zip(times) {
            *l = (*l).min(t);
        }
    }
    let parts: Vec<String> = names
        .iter()
        .zip(least)
        .map(|(name, t)| format!("{name} {:.2} ms", t.as_secs_f64() * 1e3))
        .collect();
    let phases: f64 = least[..6].iter().map(|t| t.as_secs_f64() * 1e3).sum();
    println!(
        "{} | the rest of extract (the message) {:.2} ms",
        parts.join(", "),
        least[6].as_secs_f64() * 1e3 - phases
    );
}
