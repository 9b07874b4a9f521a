//! Times each phase of extraction on one image, to see where the time goes.
//! `cargo run --release -p features --example phases -- IMAGE`
use features::input::{load, InputOptions};
use std::time::Instant;

fn main() {
    let path = std::env::args().nth(1).expect("an image path");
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
    for _ in 0..3 {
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
        let adj = features::network::Adjacency::build(
            &grouping.labels,
            grouping.width,
            grouping.height,
            &ch.intervals,
            &ch.interval_spans,
        );
        let t4 = t.elapsed();
        let enc = features::network::enclosers(&adj);
        let t5 = t.elapsed();
        let _n = features::nearest::nearest(
            &grouping.labels,
            grouping.width,
            grouping.height,
            &ch.positions,
            &ch.position_spans,
            &enc,
            &adj,
            params.nearest_reach,
        );
        let t6 = t.elapsed();
        let _ = features::extract(&image, protocol::Side::Left, 0, &params);
        let t7 = t.elapsed();
        println!("arrows {:?} group {:?} characterize {:?} adjacency {:?} enclosers {:?} nearest {:?} | extract {:?}", t1, t2 - t1, t3 - t2, t4 - t3, t5 - t4, t6 - t5, t7 - t6);
    }
}
