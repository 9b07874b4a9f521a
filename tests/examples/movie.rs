//! Stereo movies to measure on (issue 15, item 4): writes one, and scores a run of it.
//!
//! ```text
//! cargo run --release -p tests --example movie -- synthetic DIR [WIDTH HEIGHT FRAMES STEP SEED]
//! cargo run --release -p tests --example movie -- sliding DIR LEFT RIGHT GT [SCALE WIDTH HEIGHT FRAMES STEP]
//! target/release/launch run --left-dir DIR/left --right-dir DIR/right --out OUT …
//! cargo run --release -p tests --example movie -- score DIR OUT
//! ```
//!
//! A movie is `DIR/left/NNNN.png`, `DIR/right/NNNN.png` and `DIR/truth/NNNN.pfm` (the left-
//! referenced truth, +inf unknown). `synthetic` defaults to 30 frames of 400×340, the rig moving
//! a fifth of a baseline per frame (seed 1); `sliding` to 30 windows of 400×340 moving 1 px per
//! frame (Middlebury 2003's scale 4). `score` reads each frame's `OUT/NNNNNN/disparity.pfm` and
//! prints, per frame, bad-1 and bad-2 over the pixels with truth (missing counted as bad) and
//! the density, then their means and the run's throughput and latency from
//! `OUT/report.json`.

use protocol::pfm::DisparityMap;
use std::path::{Path, PathBuf};
use tests::movie::{self, Frame};

fn arg<T: std::str::FromStr>(args: &[String], k: usize, default: T) -> T {
    args.get(k).map_or(default, |s| {
        s.parse()
            .unwrap_or_else(|_| panic!("argument {}: {s:?} is not a number", k + 1))
    })
}

fn write(dir: &Path, frames: &[Frame]) {
    for sub in ["left", "right", "truth"] {
        std::fs::create_dir_all(dir.join(sub)).unwrap();
    }
    for (k, f) in frames.iter().enumerate() {
        f.left.save(dir.join(format!("left/{k:04}.png"))).unwrap();
        f.right.save(dir.join(format!("right/{k:04}.png"))).unwrap();
        let map = DisparityMap {
            width: f.left.width(),
            height: f.left.height(),
            values: f.truth.iter().map(|t| t.unwrap_or(f32::INFINITY)).collect(),
        };
        std::fs::write(dir.join(format!("truth/{k:04}.pfm")), map.to_pfm()).unwrap();
    }
    println!("{}: {} frames", dir.display(), frames.len());
}

fn read_pfm(path: &Path) -> DisparityMap {
    let bytes = std::fs::read(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    DisparityMap::from_pfm(&bytes).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

fn score(dir: &Path, out: &Path) {
    let mut truths: Vec<PathBuf> = std::fs::read_dir(dir.join("truth"))
        .unwrap()
        .map(|e| e.unwrap().path())
        .collect();
    truths.sort();
    println!("frame  bad-1 %  bad-2 %  density %");
    let (mut sum1, mut sum2, mut n) = (0.0, 0.0, 0);
    for (k, t) in truths.iter().enumerate() {
        let truth = read_pfm(t);
        let got = read_pfm(&out.join(format!("{k:06}/disparity.pfm")));
        assert_eq!(
            (got.width, got.height),
            (truth.width, truth.height),
            "frame {k}"
        );
        // The truth file's +inf is unknown.
        let truth: Vec<Option<f32>> = truth
            .values
            .iter()
            .map(|&t| t.is_finite().then_some(t))
            .collect();
        let score = launch::eval::score(&got.values, &truth);
        println!(
            "{k:5}  {:7.1}  {:7.1}  {:9.1}",
            100.0 * score.bad1,
            100.0 * score.bad2,
            100.0 * score.density
        );
        sum1 += 100.0 * score.bad1;
        sum2 += 100.0 * score.bad2;
        n += 1;
    }
    println!(
        "mean   {:7.1}  {:7.1}",
        sum1 / n.max(1) as f64,
        sum2 / n.max(1) as f64
    );
    if let Ok(text) = std::fs::read_to_string(out.join("report.json")) {
        let report: serde_json::Value = serde_json::from_str(&text).unwrap();
        println!(
            "{} frames in {:.2} s: {:.2} frames per second",
            report["frames"],
            report["seconds"].as_f64().unwrap_or(f64::NAN),
            report["frames_per_second"].as_f64().unwrap_or(f64::NAN)
        );
        let latency = &report["latency"];
        println!(
            "latency (capture to outputs): mean {:.0} ms, min {:.0} ms, max {:.0} ms",
            latency["mean_ms"].as_f64().unwrap_or(f64::NAN),
            latency["min_ms"].as_f64().unwrap_or(f64::NAN),
            latency["max_ms"].as_f64().unwrap_or(f64::NAN)
        );
    }
}

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let usage = "movie synthetic DIR [W H FRAMES STEP SEED] | sliding DIR LEFT RIGHT GT [SCALE W H FRAMES STEP] | score DIR OUT";
    match args.first().map(String::as_str) {
        Some("synthetic") if args.len() >= 2 => {
            let frames = movie::synthetic(
                arg(&args, 2, 400),
                arg(&args, 3, 340),
                arg(&args, 4, 30),
                arg(&args, 5, 0.2),
                arg(&args, 6, 1),
            );
            write(Path::new(&args[1]), &frames);
        }
        Some("sliding") if args.len() >= 5 => {
            let open = |p: &str| {
                image::open(p)
                    .unwrap_or_else(|e| panic!("{p}: {e}"))
                    .into_luma8()
            };
            let (l, r, g) = (open(&args[2]), open(&args[3]), open(&args[4]));
            let frames = movie::sliding(
                (&l, &r, &g),
                arg(&args, 5, 4.0),
                (arg(&args, 6, 400), arg(&args, 7, 340)),
                arg(&args, 8, 30),
                arg(&args, 9, 1),
            )
            .unwrap_or_else(|e| panic!("{e}"));
            write(Path::new(&args[1]), &frames);
        }
        Some("score") if args.len() >= 3 => score(Path::new(&args[1]), Path::new(&args[2])),
        _ => {
            eprintln!("usage: {usage}");
            std::process::exit(2);
        }
    }
}
