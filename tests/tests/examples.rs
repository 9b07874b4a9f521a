//! Issue 17: the launch file and the rig file in `examples/` work as shipped — the rig file
//! checks, and `launch up examples/robot.launch.toml`, run from the repository's root as its
//! comments say, builds the Teddy frame into its output directory and stops cleanly on SIGTERM.

use std::process::{Command, Stdio};
use std::time::{Duration, Instant};
use tests::binary;

fn root() -> std::path::PathBuf {
    std::path::PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("..")
}

#[test]
fn the_example_rig_file_checks() {
    let o = Command::new(binary("build3d"))
        .current_dir(root())
        .args(["--rig", "examples/rig.toml", "--check-rig"])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let rig: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(rig["focal_px"], 390.0);
    assert_eq!(rig["max_disparity"], 64);
}

#[test]
fn the_example_launch_file_builds_its_frame() {
    for stage in ["l_eye", "r_eye", "eyes", "build3d"] {
        binary(stage);
    }
    let out = root().join("target/example/out");
    let _ = std::fs::remove_dir_all(root().join("target/example"));
    let mut launch = Command::new(binary("launch"))
        .current_dir(root())
        .args(["up", "examples/robot.launch.toml"])
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let (lines, reader) = tests::lines_of(launch.stderr.take().unwrap());
    let began = Instant::now();
    let text = || lines.lock().unwrap().join("\n");
    while !text().contains("launch: frame 0 built") {
        assert!(
            began.elapsed() < Duration::from_secs(120),
            "no frame built in 120 s:\n{}",
            text()
        );
        std::thread::sleep(Duration::from_millis(100));
    }
    let term = Command::new("kill")
        .args(["-TERM", &launch.id().to_string()])
        .status()
        .unwrap();
    assert!(term.success());
    let status = launch.wait().unwrap();
    reader.join().unwrap();
    assert!(status.success(), "{}", text());
    assert!(
        text().contains("1 frame(s) built; extracted but not built: none"),
        "{}",
        text()
    );
    for file in ["disparity.pfm", "cloud.ply", "mesh.ply", "mesh.obj"] {
        assert!(out.join(file).is_file(), "{file}");
    }
}
