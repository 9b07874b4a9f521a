//! The eye processes, started as real binaries (issue 2, item 7).

use protocol::{ipc, services, RegionNetwork, Side};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};
use tests::{binary, data, receive_within, scratch};

#[test]
fn l_eye_publishes_its_network_over_shared_memory() {
    let dir = scratch("publish");
    let prefix = format!("test{}/", std::process::id());
    let out = dir.join("left.net");
    // A subscriber first, so the test does not depend on history; history is tested by `hold`.
    let node = ipc::node("eyes_test").unwrap();
    let subscriber = ipc::Subscriber::new(&node, &services::network(&prefix, Side::Left)).unwrap();
    let mut child = Command::new(binary("l_eye"))
        .arg(data("middlebury2003/teddy/im2.png"))
        .args([
            "--window",
            "100,100,120,90",
            "--prefix",
            &prefix,
            "--hold",
            "--out",
        ])
        .arg(&out)
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let (header, network, bytes) = receive_within::<RegionNetwork>(&subscriber, 30);
    let deadline = Instant::now() + Duration::from_secs(30);
    assert_eq!(header.frame, 0);
    assert_eq!((network.width, network.height), (120, 90));
    assert_eq!(network.side, Side::Left);
    assert!(network.intensity_image.is_some());
    // The same network went to the file.
    while !out.exists() {
        assert!(Instant::now() < deadline, "no file written");
        std::thread::sleep(Duration::from_millis(20));
    }
    let file = std::fs::read(&out).unwrap();
    assert_eq!(file.len(), bytes);
    let (_, from_file): (_, RegionNetwork) = protocol::decode(&file).unwrap();
    assert_eq!(from_file, network);
    // SIGTERM ends the hold cleanly.
    Command::new("kill")
        .arg("-TERM")
        .arg(child.id().to_string())
        .status()
        .unwrap();
    let status = child.wait().unwrap();
    assert!(status.success(), "{status:?}");
}

#[test]
fn bad_input_is_a_clear_error_with_exit_code_2() {
    let dir = scratch("bad-input");
    let garbage = dir.join("garbage.png");
    std::fs::write(&garbage, b"not an image").unwrap();
    let image = data("middlebury2003/cones/im2.png");
    let cases: Vec<(Vec<std::ffi::OsString>, &str)> = vec![
        (
            vec![dir.join("missing.png").into()],
            "missing.png: cannot open",
        ),
        (
            vec![garbage.clone().into()],
            "garbage.png: cannot use as input: not a supported image",
        ),
        (
            vec![
                image.clone().into(),
                "--window".into(),
                "400,300,100,100".into(),
            ],
            "does not lie inside",
        ),
        (
            vec![image.clone().into(), "--block".into(), "0".into()],
            "block averaging factor 0",
        ),
        (
            vec![image.clone().into(), "--block".into(), "300".into()],
            "too small",
        ),
    ];
    for (args, expected) in cases {
        let output = Command::new(binary("r_eye"))
            .args(&args)
            .arg("--no-publish")
            .output()
            .unwrap();
        let stderr = String::from_utf8_lossy(&output.stderr);
        assert_eq!(output.status.code(), Some(2), "{args:?}: {stderr}");
        assert!(stderr.contains(expected), "{args:?}: {stderr}");
        assert!(!stderr.contains("panicked"), "{args:?}: {stderr}");
    }
}

/// Issue 15: the pyramid's levels extracted beside the finest (`--threads 2`) give the network
/// of one thread, byte for byte (the capture time in the envelope's header aside).
#[test]
fn the_network_is_the_same_on_one_thread_and_two() {
    let dir = scratch("eye-threads");
    let body = |threads: &str| {
        let out = dir.join(format!("left{threads}.net"));
        let status = Command::new(binary("l_eye"))
            .arg(data("middlebury2003/teddy/im2.png"))
            .args(["--block", "2", "--levels", "8,4", "--threads", threads])
            .args([
                "--prefix",
                &format!("eyethreads{}{threads}/", std::process::id()),
            ])
            .arg("--out")
            .arg(&out)
            .stderr(Stdio::null())
            .stdout(Stdio::null())
            .status()
            .unwrap();
        assert!(status.success(), "{status:?}");
        let file = std::fs::read(&out).unwrap();
        let (_, network): (_, RegionNetwork) = protocol::decode(&file).unwrap();
        assert_eq!(network.pyramid.len(), 2);
        file[protocol::HEADER_LEN..].to_vec()
    };
    assert!(body("1") == body("2"));
}
