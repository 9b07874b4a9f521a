//! 3-BUILD on the Cones and Teddy fusions (issue 4: under 10 ms on one core, rendering
//! excluded): the model alone, the model with its disparity map and file encodings, and
//! the three views separately; and the per-pixel step at the images' own size (issue 14), and
//! on windows of Cones for its growth with area.

use build3d::{build, disparity, export, views, BuildParams, Rig};
use criterion::{criterion_group, criterion_main, Criterion};

fn fusion(name: &str) -> protocol::Fusion {
    let path = format!(
        "{}/../data/fusions/{name}_block4.fusion",
        env!("CARGO_MANIFEST_DIR")
    );
    let bytes = std::fs::read(&path).unwrap_or_else(|e| panic!("{path}: {e}"));
    protocol::decode::<protocol::Fusion>(&bytes)
        .expect("a valid fusion")
        .1
}

fn bench(c: &mut Criterion) {
    let params = BuildParams::at_block(4);
    for name in ["cones", "teddy"] {
        let f = fusion(name);
        let camera = Rig::nominal(f.width).camera(f.width, f.height);
        c.bench_function(&format!("build3d/{name}/model"), |b| {
            b.iter(|| build(&f, &camera, &params))
        });
        c.bench_function(&format!("build3d/{name}/model+outputs"), |b| {
            b.iter(|| {
                let model = build(&f, &camera, &params);
                let map = disparity::disparity_map(&model, &camera);
                (
                    export::ply(&model).len(),
                    export::obj(&model).len(),
                    export::pfm(&map).len(),
                    model.to_message(camera.to_message(map.width, map.height), Some((map, 0))),
                )
            })
        });
        let model = build(&f, &camera, &params);
        // Issue 14: the per-pixel step at the images' own size (450×375) on the block-4 mold.
        let image = |file: &str| {
            let path = format!(
                "{}/../data/middlebury2003/{name}/{file}",
                env!("CARGO_MANIFEST_DIR")
            );
            let grey = image::open(&path).expect("an image").into_luma8();
            protocol::GreyImage {
                width: grey.width(),
                height: grey.height(),
                pixels: grey.into_raw(),
            }
        };
        let (left, right) = (image("im2.png"), image("im6.png"));
        let mold = disparity::disparity_map(&model, &camera);
        // One refiner for all the frames, as the stage keeps.
        let mut refiner = build3d::refine::Refiner::default();
        c.bench_function(&format!("build3d/{name}/refine (full size)"), |b| {
            b.iter(|| {
                refiner.refine(
                    &mold,
                    4,
                    (&left, &right),
                    4 * f.max_disparity,
                    &Default::default(),
                )
            })
        });
        // The band about each pixel's own surface alone (session 16's step).
        c.bench_function(
            &format!("build3d/{name}/refine (full size, reach 0)"),
            |b| {
                let params = build3d::refine::RefineParams {
                    reach: Some(0),
                    ..Default::default()
                };
                b.iter(|| refiner.refine(&mold, 4, (&left, &right), 4 * f.max_disparity, &params))
            },
        );
        c.bench_function(
            &format!("build3d/{name}/refine (full size, 2 threads)"),
            |b| {
                let params = build3d::refine::RefineParams {
                    threads: 2,
                    ..Default::default()
                };
                b.iter(|| refiner.refine(&mold, 4, (&left, &right), 4 * f.max_disparity, &params))
            },
        );
        // Its growth with area: windows of the pair from the top left corner, the mold cut
        // to the same window (block 4).
        if name == "cones" {
            for (cw, ch) in [(112, 92), (224, 188), (336, 280), (448, 372)] {
                let crop = |image: &protocol::GreyImage| protocol::GreyImage {
                    width: cw,
                    height: ch,
                    pixels: (0..ch)
                        .flat_map(|y| (0..cw).map(move |x| (x, y)))
                        .map(|(x, y)| image.pixels[(y * image.width + x) as usize])
                        .collect(),
                };
                let (l, r) = (crop(&left), crop(&right));
                let (mw, mh) = (cw / 4, ch / 4);
                let window = protocol::pfm::DisparityMap {
                    width: mw,
                    height: mh,
                    values: (0..mh)
                        .flat_map(|y| (0..mw).map(move |x| (x, y)))
                        .map(|(x, y)| mold.get(x, y))
                        .collect(),
                };
                c.bench_function(&format!("build3d/{name}/refine window/{cw}x{ch}"), |b| {
                    b.iter(|| {
                        refiner.refine(
                            &window,
                            4,
                            (&l, &r),
                            4 * f.max_disparity,
                            &Default::default(),
                        )
                    })
                });
            }
        }
        c.bench_function(&format!("build3d/{name}/views"), |b| {
            b.iter(|| {
                [0.0, 23.0, 90.0].map(|yaw| {
                    views::view(&model, &camera, f.max_disparity, yaw, &Default::default())
                })
            })
        });
    }
}

criterion_group! {
    name = benches;
    config = Criterion::default().sample_size(20);
    targets = bench
}
criterion_main!(benches);
