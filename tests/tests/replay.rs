//! Issue 5: a recording committed under `tests/data/replay/` (the networks, fusion and mesh of
//! one run on a random-dot stereogram, and Foxglove's channels of the same run) replayed into the real eyes and build3d over iceoryx2 —
//! from eyes, and from build3d — gives outputs byte-identical to the committed expected ones.
//!
//! The golden files change whenever EYES or 3-BUILD change their results on purpose:
//! regenerate them with `REGENERATE=1 cargo test --release -p tests --test replay` (it records a
//! fresh run of the same stereogram) and look at what changed.

use std::path::{Path, PathBuf};
use std::process::Command;
use tests::rds::Stereogram;
use tests::{binary, scratch};

const OUTPUTS: [&str; 3] = ["disparity.pfm", "mesh.ply", "mesh.obj"];

fn golden() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("data/replay")
}

fn launcher() -> PathBuf {
    for stage in ["l_eye", "r_eye", "eyes", "build3d"] {
        binary(stage);
    }
    binary("launch")
}

fn launch(args: &[&str]) {
    let o = Command::new(launcher()).args(args).output().unwrap();
    assert!(
        o.status.success(),
        "launch {args:?}: {}",
        String::from_utf8_lossy(&o.stderr)
    );
}

fn regenerate(dir: &Path) {
    let sg = Stereogram::new(64, 50, 7);
    let (l, r) = (dir.join("left.png"), dir.join("right.png"));
    sg.left.save(&l).unwrap();
    sg.right.save(&r).unwrap();
    let expected = golden().join("expected");
    std::fs::create_dir_all(&expected).unwrap();
    let run = dir.join("run");
    let recording = golden().join("rds64.mcap");
    launch(&[
        "run",
        "--left",
        l.to_str().unwrap(),
        "--right",
        r.to_str().unwrap(),
        "--block",
        "1",
        "--max-disparity",
        "10",
        "--out",
        run.to_str().unwrap(),
        "--record",
        recording.to_str().unwrap(),
    ]);
    for f in OUTPUTS {
        std::fs::copy(run.join(f), expected.join(f)).unwrap();
    }
}

#[test]
fn a_recorded_run_replays_to_the_same_outputs() {
    let dir = scratch("replay");
    if std::env::var_os("REGENERATE").is_some() {
        regenerate(&dir);
    }
    let recording = golden().join("rds64.mcap");
    for from in ["eyes", "build3d"] {
        let out = dir.join(format!("from_{from}"));
        launch(&[
            "replay",
            recording.to_str().unwrap(),
            "--from",
            from,
            "--fast",
            "--out",
            out.to_str().unwrap(),
            "--timeout",
            "120",
        ]);
        for f in OUTPUTS {
            let (got, want) = (
                std::fs::read(out.join(f)).unwrap(),
                std::fs::read(golden().join("expected").join(f)).unwrap(),
            );
            assert!(
                got == want,
                "replay from {from}: {f} differs from the golden file"
            );
        }
    }
    // And the recording is what `inspect` says it is.
    let o = Command::new(launcher())
        .args(["inspect", recording.to_str().unwrap()])
        .output()
        .unwrap();
    let text = String::from_utf8_lossy(&o.stdout);
    for topic in [
        "stereopsis/left/network",
        "stereopsis/right/network",
        "stereopsis/fusion",
        "stereopsis/mesh",
    ] {
        assert!(text.contains(&format!("{topic}: 1 messages")), "{text}");
    }
    // Beside them, Foxglove's channels (issue 16), one message each for the one frame; the
    // replays above read past them.
    for (topic, schema) in [
        ("/left/image", "foxglove.RawImage"),
        ("/right/image", "foxglove.RawImage"),
        ("/left/regions", "foxglove.ImageAnnotations"),
        ("/right/regions", "foxglove.ImageAnnotations"),
        ("/left/calibration", "foxglove.CameraCalibration"),
        ("/right/calibration", "foxglove.CameraCalibration"),
        ("/disparity", "foxglove.RawImage"),
        ("/disparity/colour", "foxglove.RawImage"),
        ("/scene/mesh", "foxglove.SceneUpdate"),
        ("/scene/points", "foxglove.PointCloud"),
        ("/tf", "foxglove.FrameTransforms"),
    ] {
        assert!(
            text.contains(&format!("{topic} ({schema}): 1 messages")),
            "{topic}: {text}"
        );
    }
}
