//! Issue 16: calibrated, unrectified input. Cones taken by two made real cameras (lens
//! distortion, intrinsics off the rectified ones, the right camera turned: `tests::calibrated`)
//! and rectified by `launch run --left-camera --right-camera` gives the disparity of the
//! original pair (median within 0.5 px); the OpenCV stereo file gives the same bytes as the ROS
//! camera_info files; a recording replays with its calibration; a bad file is exit 2 naming the
//! file and the field.

use protocol::pfm::DisparityMap;
use protocol::Side;
use std::path::Path;
use std::process::Command;
use tests::calibrated::MadeRig;
use tests::{binary, data, scratch};

fn cones() -> (image::GrayImage, image::GrayImage) {
    let open = |name: &str| {
        image::open(data(&format!("middlebury2003/cones/{name}")))
            .unwrap()
            .into_luma8()
    };
    (open("im2.png"), open("im6.png"))
}

#[test]
fn rectifying_the_made_pair_gives_the_original_back() {
    let dir = scratch("rectify-images");
    let (left, right) = cones();
    let rig = MadeRig::typical(left.width(), left.height());
    let paths = rig.write(&left, &right, &dir);
    let calibration = protocol::camera::StereoCalibration::read(&paths[2], &paths[3]).unwrap();
    assert!((calibration.baseline_m - rig.baseline_m).abs() < 1e-12);
    let (w, h) = left.dimensions();
    for (side, made, original) in [
        (Side::Left, &paths[0], &left),
        (Side::Right, &paths[1], &right),
    ] {
        let made = image::open(made).unwrap().into_luma8();
        assert_ne!(
            made.as_raw(),
            original.as_raw(),
            "the made image is not the original"
        );
        let map = calibration.rectification_map(side, w, h);
        let back = features::rectify::rectify(&made, &map);
        // Away from the borders, where the made camera saw the whole scene: resampled twice
        // (made, then rectified), bilinear, the original to within about 4 grey levels on
        // average, as two bilinear resamplings of a texture this fine blur it. Unrectified, the
        // made image is several times as far from it.
        let mean_difference = |image: &image::GrayImage| {
            let (mut sum, mut n) = (0u64, 0u64);
            for y in 20..h - 20 {
                for x in 20..w - 20 {
                    let d = image.get_pixel(x, y).0[0].abs_diff(original.get_pixel(x, y).0[0]);
                    sum += d as u64;
                    n += 1;
                }
            }
            sum as f64 / n as f64
        };
        let (rectified, unrectified) = (mean_difference(&back), mean_difference(&made));
        eprintln!(
            "{side:?}: mean difference {rectified:.2} grey levels rectified, {unrectified:.2} not"
        );
        assert!(
            rectified < 5.0 && 3.0 * rectified < unrectified,
            "{side:?}: {rectified} rectified, {unrectified} not"
        );
    }
}

fn launch(args: &[&str]) -> std::process::Output {
    Command::new(binary("launch"))
        .arg("run")
        .args(args)
        .args(["--plots", "none"])
        .output()
        .unwrap()
}

fn disparity(out: &Path) -> DisparityMap {
    DisparityMap::from_pfm(&std::fs::read(out.join("disparity.pfm")).unwrap()).unwrap()
}

#[test]
fn a_calibrated_pair_is_rectified_before_the_eyes_see_it() {
    for stage in ["l_eye", "r_eye", "eyes", "build3d"] {
        binary(stage);
    }
    let dir = scratch("calibrated-run");
    let (left, right) = cones();
    let original = [dir.join("im2.png"), dir.join("im6.png")];
    left.save(&original[0]).unwrap();
    right.save(&original[1]).unwrap();
    let rig = MadeRig::typical(left.width(), left.height());
    let [made_l, made_r, ros_l, ros_r, opencv] = rig.write(&left, &right, &dir);
    let s = |p: &Path| p.display().to_string();
    let run = |name: &str, extra: &[String]| {
        let out = dir.join(name);
        let mut args = vec!["--out".to_string(), s(&out)];
        args.extend(extra.iter().cloned());
        let a: Vec<&str> = args.iter().map(String::as_str).collect();
        let o = launch(&a);
        assert!(
            o.status.success(),
            "{name}: {}",
            String::from_utf8_lossy(&o.stderr)
        );
        out
    };
    let plain = run(
        "plain",
        &[
            "--left".into(),
            s(&original[0]),
            "--right".into(),
            s(&original[1]),
        ],
    );
    let made = |cameras: [&Path; 2]| {
        vec![
            "--left".into(),
            s(&made_l),
            "--right".into(),
            s(&made_r),
            "--left-camera".into(),
            s(cameras[0]),
            "--right-camera".into(),
            s(cameras[1]),
        ]
    };
    let recording = dir.join("ros.mcap");
    let mut recorded = made([&ros_l, &ros_r]);
    recorded.extend(["--record".into(), s(&recording)]);
    let ros = run("ros", &recorded);
    let cv = run("opencv", &made([&opencv, &opencv]));

    let (a, b) = (disparity(&plain), disparity(&ros));
    assert_eq!((a.width, a.height), (b.width, b.height));
    let mut differences: Vec<f32> = a
        .values
        .iter()
        .zip(&b.values)
        .filter(|(x, y)| x.is_finite() && y.is_finite())
        .map(|(x, y)| (x - y).abs())
        .collect();
    assert!(
        differences.len() > a.values.len() / 2,
        "too few pixels in both"
    );
    differences.sort_by(f32::total_cmp);
    let median = differences[differences.len() / 2];
    let within_1 =
        differences.iter().filter(|&&d| d <= 1.0).count() as f64 / differences.len() as f64;
    eprintln!(
        "rectified against original: median |Δd| {median:.3} px, {:.1} % within 1 px",
        100.0 * within_1
    );
    assert!(median <= 0.5, "median {median}");
    assert_eq!(
        std::fs::read(ros.join("disparity.pfm")).unwrap(),
        std::fs::read(cv.join("disparity.pfm")).unwrap(),
        "the OpenCV file gives what the ROS files give"
    );
    // A replay from 3-BUILD rebuilds with the recorded calibration: the same model.
    let replayed = dir.join("replayed");
    let o = Command::new(binary("launch"))
        .args([
            "replay",
            &s(&recording),
            "--from",
            "build3d",
            "--fast",
            "--out",
        ])
        .arg(&replayed)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    for f in ["mesh.ply", "disparity.pfm"] {
        assert!(
            std::fs::read(ros.join(f)).unwrap() == std::fs::read(replayed.join(f)).unwrap(),
            "replay: {f} differs"
        );
    }
    let report: serde_json::Value =
        serde_json::from_slice(&std::fs::read(ros.join("report.json")).unwrap()).unwrap();
    assert_eq!(report["rig"]["rectified"], true, "{report}");
    assert_eq!(report["rig"]["baseline_m"], 0.1);

    // A file that is not a calibration, and one whose matrix has the wrong shape: exit 2,
    // naming the file and the field, before anything runs.
    let bad = dir.join("bad.yaml");
    std::fs::write(
        &bad,
        std::fs::read_to_string(&ros_r)
            .unwrap()
            .replacen("cols: 4", "cols: 3", 1),
    )
    .unwrap();
    for (file, says) in [
        (
            &bad,
            "bad.yaml: projection_matrix: cols is 3, expected 4".to_string(),
        ),
        (&made_l, format!("{}: not YAML", made_l.display())),
    ] {
        let out = dir.join("refused");
        let mut args = made([&ros_l, file]);
        args.extend(["--out".into(), s(&out)]);
        let a: Vec<&str> = args.iter().map(String::as_str).collect();
        let o = launch(&a);
        let stderr = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{stderr}");
        assert!(stderr.contains(&says), "{stderr}");
        assert!(!out.exists(), "nothing is started for a bad calibration");
    }
}
