//! Runs the three libraries on a stereo pair (no IPC) and scores the disparity map of the
//! mold against ground truth, the Middlebury way, for each ordering rule and with or without
//! the surface-scope refinement (issue 4).
//!
//! `cargo run --release -p tests --example build_pair -- LEFT RIGHT GT_LEFT GT_RIGHT [SCALE] [BLOCK] [OUT_DIR]`
//! With OUT_DIR, writes there the encoded Fusion message (fusion.bin), disparity.png and the views.
//! (Middlebury 2003: GT_LEFT = disp2.png, GT_RIGHT = disp6.png, SCALE = 4).

use build3d::{build, BuildParams, OrderRule, Rig, ScopeParams};
use features::input::{load, prepare, InputOptions};
use launch::eval::{non_occluded, score};
use std::time::Instant;

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let scale: f32 = args.get(4).map_or(4.0, |s| s.parse().unwrap());
    let block: u32 = args.get(5).map_or(1, |s| s.parse().unwrap());
    let options = InputOptions {
        window: None,
        block,
    };
    let open = |p: &str| {
        load(
            std::io::BufReader::new(std::fs::File::open(p).unwrap()),
            options,
        )
        .unwrap()
    };
    let (left, right) = (open(&args[0]), open(&args[1]));
    let truth_image = |p: &str| prepare(&image::open(p).unwrap().into_luma8(), options).unwrap();
    let truth = non_occluded(
        &truth_image(&args[2]),
        Some(&truth_image(&args[3])),
        scale * block as f32,
    );
    let max_disparity = left.width() / 4;
    let t = Instant::now();
    let (_, fusion) = tests::fuse_images(&left, &right, max_disparity);
    println!(
        "fused in {:.0} ms: {} steregions",
        t.elapsed().as_secs_f64() * 1e3,
        fusion.steregions.len()
    );
    let message = fusion.to_message(0, left.width(), left.height(), max_disparity);
    if let Some(dir) = args.get(6) {
        std::fs::create_dir_all(dir).unwrap();
        std::fs::write(
            format!("{dir}/fusion.bin"),
            protocol::encode_to_vec(&message, 0).unwrap(),
        )
        .unwrap();
    }
    let camera = Rig::nominal(left.width()).camera(left.width(), left.height());
    println!("| order | scope | density | bad-1 | bad-2 | bad-1 est. | bad-2 est. | polygons | build ms |");
    println!("|---|---|---|---|---|---|---|---|---|");
    let defaults = BuildParams::at_block(block);
    let full_reach = defaults.scope.reach_px;
    for order in [OrderRule::WholeMatches, OrderRule::Boundaries] {
        for (reach, gradient_limit) in [
            (0, None),
            (full_reach, None),
            (0, Some(1.0)),
            (full_reach, Some(1.0)),
        ] {
            let params = BuildParams {
                order,
                scope: ScopeParams {
                    reach_px: reach,
                    ..defaults.scope
                },
                gradient_limit,
                ..defaults
            };
            let t = Instant::now();
            let model = build(&message, &camera, &params);
            let ms = t.elapsed().as_secs_f64() * 1e3;
            let map = build3d::disparity::disparity_map(&model, &camera);
            let s = score(&map.values, &truth);
            println!(
                "| {order:?} | reach {reach}, gradient limit {gradient_limit:?} | {:.1} % | {:.1} % | {:.1} % | {:.1} % | {:.1} % | {} | {ms:.1} |",
                100.0 * s.density,
                100.0 * s.bad1,
                100.0 * s.bad2,
                100.0 * s.bad1_estimated,
                100.0 * s.bad2_estimated,
                model.polygons.len()
            );
            if let Some(dir) = args.get(6) {
                if params == defaults {
                    std::fs::create_dir_all(dir).unwrap();
                    build3d::disparity::disparity_picture(&map, max_disparity)
                        .save(format!("{dir}/disparity.png"))
                        .unwrap();
                    for yaw in [0.0, 23.0, 90.0] {
                        let view = build3d::views::view(
                            &model,
                            &camera,
                            max_disparity,
                            yaw,
                            &Default::default(),
                        );
                        view.save(format!("{dir}/view_{yaw}.png")).unwrap();
                    }
                    println!("{:?}", model.stats);
                }
            }
        }
    }
}
