//! l_eye, r_eye and eyes as three real processes over iceoryx2 shared memory.

use protocol::{ipc, services, Fusion};
use std::process::{Command, Stdio};
use tests::{binary, data, receive_within};

#[test]
fn the_eyes_fuse_what_l_eye_and_r_eye_publish() {
    let prefix = format!("pipeline{}/", std::process::id());
    let node = ipc::node("pipeline_test").unwrap();
    let fusion = ipc::Subscriber::new(&node, &services::fusion(&prefix)).unwrap();
    let window = ["--window", "150,120,64,48"];
    let eye = |name: &str, image: &str| {
        Command::new(binary(name))
            .arg(data(image))
            .args(window)
            .args(["--prefix", &prefix, "--hold"])
            .stderr(Stdio::null())
            .spawn()
            .unwrap()
    };
    let mut eyes = Command::new(binary("eyes"))
        .args([
            "--prefix",
            &prefix,
            "--frames",
            "1",
            "--max-disparity",
            "16",
        ])
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let mut left = eye("l_eye", "middlebury2003/teddy/im2.png");
    let mut right = eye("r_eye", "middlebury2003/teddy/im6.png");
    let (header, message, _) = receive_within::<Fusion>(&fusion, 60);
    assert_eq!(header.frame, 0);
    assert_eq!((message.width, message.height), (64, 48));
    assert!(!message.steregions.is_empty());
    assert!(message
        .points
        .iter()
        .all(|p| p.column_left >= p.column_right));
    assert!(eyes.wait().unwrap().success());
    for child in [&mut left, &mut right] {
        Command::new("kill")
            .arg("-TERM")
            .arg(child.id().to_string())
            .status()
            .unwrap();
        assert!(child.wait().unwrap().success());
    }
}
