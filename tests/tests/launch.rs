//! Issue 5: `launch run` starts the four real binaries over real iceoryx2 — a full run on a
//! small pair, a stereo movie, a stage swapped with `--stage`, two pipelines side by side — and
//! refuses bad input with exit code 2 and the file named.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use tests::rds::Stereogram;
use tests::{binary, scratch};

/// Every stage binary built, then the launcher's path (it finds them beside itself).
fn launcher() -> PathBuf {
    for stage in ["l_eye", "r_eye", "eyes", "build3d"] {
        binary(stage);
    }
    binary("launch")
}

fn write_pair(dir: &Path, name: &str, sg: &Stereogram) -> (PathBuf, PathBuf) {
    let (l, r) = (
        dir.join(format!("{name}_left.png")),
        dir.join(format!("{name}_right.png")),
    );
    sg.left.save(&l).unwrap();
    sg.right.save(&r).unwrap();
    (l, r)
}

/// `launch run` on a pair (`--left`/`--right`) or a movie (`--left-dir`/`--right-dir`),
/// at full size, maximum disparity 10, with a time limit.
fn run_args<'a>(inputs: [(&'a str, &'a Path); 2], out: &'a Path) -> Vec<&'a str> {
    let mut args = vec!["run"];
    for (flag, path) in inputs {
        args.extend([flag, path.to_str().unwrap()]);
    }
    args.extend([
        "--out",
        out.to_str().unwrap(),
        "--block",
        "1",
        "--max-disparity",
        "10",
        "--timeout",
        "120",
    ]);
    args
}

fn launch(args: &[&str]) -> Output {
    Command::new(launcher())
        .args(args)
        .output()
        .expect("launch runs")
}

fn report(out: &Path) -> serde_json::Value {
    serde_json::from_slice(&std::fs::read(out.join("report.json")).unwrap()).unwrap()
}

/// The share of non-occluded pixels of `sg` whose disparity in `out/disparity.pfm` is within
/// 1 px of the truth.
fn good_share(out: &Path, sg: &Stereogram) -> f64 {
    let map = read_pfm(&out.join("disparity.pfm"));
    let values: Vec<Option<f32>> = map.iter().map(|v| v.is_finite().then_some(*v)).collect();
    sg.score(&values).1
}

/// A minimal PFM reader (little-endian, grey), top line first.
fn read_pfm(path: &Path) -> Vec<f32> {
    let bytes = std::fs::read(path).unwrap();
    let text = String::from_utf8_lossy(&bytes[..32.min(bytes.len())]).to_string();
    let mut header = text.split_ascii_whitespace();
    assert_eq!(header.next(), Some("Pf"));
    let w: usize = header.next().unwrap().parse().unwrap();
    let h: usize = header.next().unwrap().parse().unwrap();
    let data = &bytes[bytes.len() - 4 * w * h..];
    let mut out = vec![0.0; w * h];
    for (k, c) in data.chunks_exact(4).enumerate() {
        out[(h - 1 - k / w) * w + k % w] = f32::from_le_bytes([c[0], c[1], c[2], c[3]]);
    }
    out
}

#[test]
fn a_full_run_writes_every_output_and_reports_four_processes() {
    let dir = scratch("launch_full");
    let sg = Stereogram::new(64, 50, 1);
    let (l, r) = write_pair(&dir, "rds", &sg);
    let out = dir.join("out");
    let o = launch(&run_args([("--left", &l), ("--right", &r)], &out));
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    for file in [
        "disparity.pfm",
        "disparity.png",
        "mesh.ply",
        "cloud.ply",
        "mesh.obj",
        "report.json",
        "plots/view_0.png",
        "plots/view_23.png",
        "plots/view_90.png",
        "plots/l_eye_0_arrows.png",
        "plots/l_eye_0_regions.png",
        "plots/r_eye_0_arrows.png",
        "plots/r_eye_0_regions.png",
        "plots/fusion_0.png",
    ] {
        assert!(out.join(file).is_file(), "{file} missing");
    }
    let report = report(&out);
    let mut pids = Vec::new();
    for stage in ["l_eye", "r_eye", "eyes", "build3d"] {
        let s = &report["stages"][stage];
        assert!(
            s["wall_ms"].as_f64().unwrap() > 0.0 && s["cpu_ms"].as_f64().is_some(),
            "{stage}: {s}"
        );
        assert!(s["bytes"].as_u64().unwrap() > 0, "{stage}: {s}");
        assert!(s["peak_rss_kib"].as_u64().unwrap() > 0, "{stage}: {s}");
        pids.push(s["pid"].as_u64().unwrap());
    }
    pids.dedup();
    assert_eq!(pids.len(), 4, "four processes");
    assert_eq!(report["rig"]["nominal"], true);
    assert!(
        report["stages"]["eyes"]["counts"]["matches"]
            .as_f64()
            .unwrap()
            > 10.0
    );
    let good = good_share(&out, &sg);
    assert!(good >= 0.8, "{:.1} % within 1 px", 100.0 * good);
}

/// Issue 14, item 4: the disparity map has the input's size and its pixels as units, whatever
/// block the fusion used, the thesis's 3-BUILD output (no per-pixel step) included.
#[test]
fn the_map_has_the_input_size_at_any_block_and_without_the_per_pixel_step() {
    let dir = scratch("launch_sizes");
    let sg = Stereogram::new(96, 50, 3);
    let (l, r) = write_pair(&dir, "rds", &sg);
    let (w, h) = (sg.left.width() as usize, sg.left.height() as usize);
    for (name, extra) in [("block2", &[][..]), ("thesis", &["--thesis"][..])] {
        let out = dir.join(name);
        let mut args = run_args([("--left", &l), ("--right", &r)], &out);
        let block = args.iter().position(|&a| a == "--block").expect("--block") + 1;
        args[block] = "2";
        args.extend(extra);
        let o = launch(&args);
        assert!(
            o.status.success(),
            "{name}: {}",
            String::from_utf8_lossy(&o.stderr)
        );
        let bytes = std::fs::read(out.join("disparity.pfm")).unwrap();
        let text = String::from_utf8_lossy(&bytes[..16]).to_string();
        let size: Vec<usize> = text
            .split_ascii_whitespace()
            .skip(1)
            .take(2)
            .map(|v| v.parse().unwrap())
            .collect();
        assert_eq!(size, [w, h], "{name}");
        // Disparities in the input's pixels: the stereogram's lie in 0..=10.
        let map = read_pfm(&out.join("disparity.pfm"));
        let known: Vec<f32> = map.into_iter().filter(|v| v.is_finite()).collect();
        assert!(!known.is_empty(), "{name}: nothing fused");
        assert!(
            known.iter().all(|&d| (0.0..=12.0).contains(&d)),
            "{name}: {:?}",
            known.iter().copied().fold(f32::MIN, f32::max)
        );
    }
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_stage_can_be_swapped_and_two_pipelines_run_side_by_side() {
    let dir = scratch("launch_swap");
    // "Their own build" of eyes: a copy of the binary elsewhere.
    let own = dir.join("my_eyes");
    std::fs::copy(binary("eyes"), &own).unwrap();
    let scenes = [Stereogram::new(64, 50, 2), Stereogram::new(64, 35, 5)];
    let runs: Vec<_> = scenes
        .iter()
        .enumerate()
        .map(|(k, sg)| {
            let (l, r) = write_pair(&dir, &format!("scene{k}"), sg);
            let out = dir.join(format!("out{k}"));
            let mut command = Command::new(launcher());
            command.args(run_args([("--left", &l), ("--right", &r)], &out));
            if k == 0 {
                command.args(["--stage", &format!("eyes={}", own.display())]);
            }
            (command.spawn().unwrap(), out)
        })
        .collect();
    for (k, (mut child, out)) in runs.into_iter().enumerate() {
        assert!(child.wait().unwrap().success(), "run {k}");
        let report = report(&out);
        let eyes = report["stages"]["eyes"]["binary"]
            .as_str()
            .unwrap()
            .to_string();
        assert_eq!(
            eyes == own.display().to_string(),
            k == 0,
            "run {k} used {eyes}"
        );
        // Each pipeline built its own scene, not the other's.
        let good = good_share(&out, &scenes[k]);
        assert!(good >= 0.8, "run {k}: {:.1} % within 1 px", 100.0 * good);
    }
}

#[test]
fn a_stereo_movie_writes_one_directory_per_frame() {
    let dir = scratch("launch_movie");
    let (ld, rd) = (dir.join("left"), dir.join("right"));
    std::fs::create_dir_all(&ld).unwrap();
    std::fs::create_dir_all(&rd).unwrap();
    for k in 0..3 {
        let sg = Stereogram::new(48, 50, 10 + k);
        sg.left.save(ld.join(format!("f{k}.png"))).unwrap();
        sg.right.save(rd.join(format!("f{k}.png"))).unwrap();
    }
    let out = dir.join("out");
    let o = launch(&run_args([("--left-dir", &ld), ("--right-dir", &rd)], &out));
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let summary = report(&out);
    assert_eq!(summary["frames"], 3);
    for k in 0..3 {
        let frame = out.join(format!("{k:06}"));
        assert!(
            frame.join("disparity.pfm").is_file() && frame.join("mesh.ply").is_file(),
            "frame {k}"
        );
        assert_eq!(report(&frame)["frame"], k);
    }
}

/// Issue 15: a movie whose frames follow one another starts hot, two frames fused at a time
/// (each from the frame two before), and gives the same frames on one thread as on two.
#[test]
fn a_hot_started_movie_is_the_same_on_one_thread_and_two() {
    let dir = scratch("launch_hot_movie");
    let (ld, rd) = (dir.join("left"), dir.join("right"));
    std::fs::create_dir_all(&ld).unwrap();
    std::fs::create_dir_all(&rd).unwrap();
    let frames = tests::movie::synthetic(96, 80, 8, 0.05, 3);
    for (k, f) in frames.iter().enumerate() {
        f.left.save(ld.join(format!("f{k}.png"))).unwrap();
        f.right.save(rd.join(format!("f{k}.png"))).unwrap();
    }
    let max = tests::movie::SYNTHETIC_MAX_DISPARITY.to_string();
    let run = |threads: &str| {
        let out = dir.join(format!("out{threads}"));
        let mut args = run_args([("--left-dir", &ld), ("--right-dir", &rd)], &out);
        let at = args.iter().position(|a| *a == "--max-disparity").unwrap();
        args[at + 1] = &max;
        args.extend(["--threads", threads, "--plots", "none"]);
        let o = launch(&args);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        let summary = report(&out);
        let hot: Vec<f64> = (0..frames.len())
            .map(|k| {
                summary["per_frame"][k]["stages"]["eyes"]["counts"]["hot_start"]
                    .as_f64()
                    .unwrap()
            })
            .collect();
        let maps: Vec<Vec<u8>> = (0..frames.len())
            .map(|k| std::fs::read(out.join(format!("{k:06}/disparity.pfm"))).unwrap())
            .collect();
        (hot, maps)
    };
    let (hot, one) = run("1");
    // Frames 0 and 1 start their chains from nothing; the others inherit.
    assert_eq!(hot[..2], [0.0, 0.0], "{hot:?}");
    assert!(hot[2..].iter().all(|&h| h == 1.0), "{hot:?}");
    let (_, two) = run("2");
    for (k, (a, b)) in one.iter().zip(&two).enumerate() {
        assert!(a == b, "frame {k} differs between one thread and two");
    }
}

#[test]
fn bad_input_is_an_error_naming_the_file() {
    let dir = scratch("launch_bad");
    let sg = Stereogram::new(32, 50, 1);
    let (l, r) = write_pair(&dir, "ok", &sg);
    let small = dir.join("small.png");
    image::GrayImage::new(20, 20).save(&small).unwrap();
    let truncated = dir.join("truncated.png");
    std::fs::write(&truncated, &std::fs::read(&l).unwrap()[..40]).unwrap();
    let one = dir.join("one.png");
    image::GrayImage::new(1, 1).save(&one).unwrap();
    let bad_rig = dir.join("rig.toml");
    std::fs::write(&bad_rig, "focal_px = 500.0\nbaseline_m = -0.1\n").unwrap();
    let unparsable_rig = dir.join("broken.toml");
    std::fs::write(&unparsable_rig, "focal_px = [\n").unwrap();
    let blocked = dir.join("a_file");
    std::fs::write(&blocked, b"").unwrap();
    let (l, r) = (l.to_str().unwrap(), r.to_str().unwrap());
    let out = dir.join("out");
    let out = out.to_str().unwrap();
    let cases: Vec<(Vec<&str>, String)> = vec![
        (
            vec!["--left", "/nonexistent/left.png", "--right", r],
            "/nonexistent/left.png".into(),
        ),
        (
            vec!["--left", l, "--right", small.to_str().unwrap()],
            "small.png".into(),
        ),
        (
            vec!["--left", truncated.to_str().unwrap(), "--right", r],
            "truncated.png".into(),
        ),
        (
            vec![
                "--left",
                one.to_str().unwrap(),
                "--right",
                one.to_str().unwrap(),
            ],
            "too small".into(),
        ),
        (
            vec![
                "--left",
                l,
                "--right",
                r,
                "--rig",
                bad_rig.to_str().unwrap(),
            ],
            "baseline_m".into(),
        ),
        (
            vec![
                "--left",
                l,
                "--right",
                r,
                "--rig",
                unparsable_rig.to_str().unwrap(),
            ],
            "broken.toml".into(),
        ),
        (
            vec!["--left", l, "--right", r, "--max-disparity", "40"],
            "maximum disparity".into(),
        ),
        (
            vec![
                "--left",
                l,
                "--right",
                r,
                "--out",
                blocked.join("sub").to_str().unwrap().to_string().leak(),
            ],
            "a_file".into(),
        ),
    ];
    for (args, expected) in cases {
        let mut all = vec!["run", "--block", "1"];
        if !args.contains(&"--out") {
            all.extend(["--out", out]);
        }
        all.extend(&args);
        let o = launch(&all);
        let stderr = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {stderr}");
        assert!(stderr.contains(&expected), "{args:?}: {stderr}");
        assert!(!stderr.contains("panicked"), "{args:?}: {stderr}");
    }
}

#[test]
fn stages_and_parameters_that_cannot_work_are_refused_by_name() {
    let dir = scratch("launch_refused");
    let sg = Stereogram::new(32, 50, 1);
    let (l, r) = write_pair(&dir, "rds", &sg);
    let out = dir.join("out");
    // A stage of another protocol version (issue 17): refused before anything runs, by name.
    let old = dir.join("old_eyes.sh");
    std::fs::write(&old, "#!/bin/sh\necho 1\n").unwrap();
    std::fs::set_permissions(&old, std::os::unix::fs::PermissionsExt::from_mode(0o755)).unwrap();
    let mut args = run_args([("--left", &l), ("--right", &r)], &out);
    let stage = format!("eyes={}", old.display());
    args.extend(["--stage", &stage]);
    let o = launch(&args);
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{stderr}");
    assert!(
        stderr.contains("eyes stage speaks protocol version 1") && stderr.contains("old_eyes.sh"),
        "{stderr}"
    );
    // A relative --stage path is the file in the working directory, not one on PATH.
    std::fs::copy(binary("eyes"), dir.join("my_eyes")).unwrap();
    let o = Command::new(launcher())
        .current_dir(&dir)
        .args(run_args([("--left", &l), ("--right", &r)], &out))
        .args(["--stage", "eyes=my_eyes"])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert_eq!(
        report(&out)["stages"]["eyes"]["binary"],
        dir.join("my_eyes").display().to_string()
    );
    // Degenerate parameters exit 2 naming the flag.
    for bad in [["--max-disparity", "0"], ["--timeout", "0"]] {
        let o = launch(&[
            "run",
            "--left",
            l.to_str().unwrap(),
            "--right",
            r.to_str().unwrap(),
            bad[0],
            bad[1],
        ]);
        let stderr = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{stderr}");
        assert!(stderr.contains(bad[0]), "{stderr}");
    }
    // The stage logs are plain text, tagged by no other stage's name.
    let log = std::fs::read_to_string(out.join("logs/r_eye.log")).unwrap();
    assert!(!log.contains('\u{1b}') && !log.contains("l_eye"), "{log}");
}

#[test]
fn inspect_ends_quietly_when_its_reader_goes() {
    use std::io::Read as _;
    let recording = tests::data("../tests/data/replay/rds64.mcap");
    let mut child = Command::new(launcher())
        .args(["inspect", recording.to_str().unwrap(), "--json"])
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    // The reader goes at once (as `| head -c 0` would): the launcher's first line meets a
    // closed pipe (it reads the recording first).
    drop(child.stdout.take());
    let mut stderr = String::new();
    child
        .stderr
        .take()
        .unwrap()
        .read_to_string(&mut stderr)
        .unwrap();
    let status = child.wait().unwrap();
    assert!(status.success() && !stderr.contains("panicked"), "{stderr}");
}
