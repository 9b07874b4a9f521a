//! Issue 6: a stage that receives malformed or wrong-version messages logs each and carries on
//! — eyes is fed garbage, a wrong protocol version and a truncated network on both network
//! services, then a valid pair, and publishes the fusion of the valid pair; build3d likewise
//! with a malformed fusion before a valid one.

use protocol::{ipc, services, Fusion, Mesh, Side};
use std::process::{Command, Stdio};
use tests::rds::Stereogram;
use tests::{binary, scratch};

fn networks() -> (Vec<u8>, Vec<u8>) {
    let sg = Stereogram::new(32, 50, 3);
    let params = features::default_params();
    let encode = |image, side| {
        protocol::encode_to_vec(&features::extract(image, side, 0, &params).network, 0).unwrap()
    };
    (encode(&sg.left, Side::Left), encode(&sg.right, Side::Right))
}

/// Three bad messages made from a good one.
fn bad_versions_of(good: &[u8]) -> Vec<Vec<u8>> {
    let mut wrong_version = good.to_vec();
    wrong_version[4] = 99;
    vec![
        b"not a message at all".to_vec(),
        wrong_version,
        good[..good.len() / 2].to_vec(),
    ]
}

#[test]
fn stages_skip_malformed_messages_and_carry_on() {
    let dir = scratch("malformed");
    let prefix = format!("malformed{}/", std::process::id());
    let node = ipc::node("malformed_test").unwrap();
    let left = ipc::Publisher::new(&node, &services::network(&prefix, Side::Left)).unwrap();
    let right = ipc::Publisher::new(&node, &services::network(&prefix, Side::Right)).unwrap();
    let fusion_in = ipc::Subscriber::new(&node, &services::fusion(&prefix)).unwrap();
    let mesh_in = ipc::Subscriber::new(&node, &services::mesh(&prefix)).unwrap();
    let log = std::fs::File::create(dir.join("eyes.log")).unwrap();
    let mut eyes = Command::new(binary("eyes"))
        .args([
            "--prefix",
            &prefix,
            "--frames",
            "1",
            "--max-disparity",
            "10",
        ])
        .stderr(log)
        .spawn()
        .unwrap();
    let (l, r) = networks();
    for (publisher, good) in [(&left, &l), (&right, &r)] {
        for bad in bad_versions_of(good) {
            publisher.publish_bytes(&bad).unwrap();
        }
    }
    left.publish_bytes(&l).unwrap();
    right.publish_bytes(&r).unwrap();
    // Late subscribers get the history.
    let (_, fusion, fusion_bytes) = receive_until(&fusion_in, &[&left, &right]);
    assert_eq!((fusion.width, fusion.height), (32, 32));
    assert!(!fusion.steregions.is_empty());
    assert!(eyes.wait().unwrap().success());
    let log = std::fs::read_to_string(dir.join("eyes.log")).unwrap();
    assert_eq!(log.matches("malformed network skipped").count(), 6, "{log}");
    // build3d, alone on the fusion service: a malformed fusion, then the valid one.
    let out = dir.join("out");
    let mut build3d = Command::new(binary("build3d"))
        .args(["--prefix", &prefix, "--frames", "1", "--no-views", "--out"])
        .arg(&out)
        .stderr(Stdio::null())
        .stdout(Stdio::null())
        .spawn()
        .unwrap();
    let fusion_out = ipc::Publisher::new(&node, &services::fusion(&prefix)).unwrap();
    let good = protocol::encode_to_vec(&fusion, 0).unwrap();
    assert_eq!(good.len(), fusion_bytes);
    fusion_out.publish_bytes(&good[..20]).unwrap();
    fusion_out.publish_bytes(&good).unwrap();
    let mesh = receive_mesh(&mesh_in, &fusion_out);
    assert!(!mesh.polygons.is_empty());
    assert!(build3d.wait().unwrap().success());
    assert!(out.join("disparity.pfm").is_file());
}

/// Waits for a mesh while serving the fusions' history to build3d as it connects.
fn receive_mesh(subscriber: &ipc::Subscriber, publisher: &ipc::Publisher) -> Mesh {
    let deadline = std::time::Instant::now() + std::time::Duration::from_secs(60);
    loop {
        publisher.update_connections().unwrap();
        if let Some(received) = subscriber.receive::<Mesh>().unwrap() {
            return received.expect("a valid mesh").1;
        }
        assert!(std::time::Instant::now() < deadline, "no mesh");
        std::thread::sleep(std::time::Duration::from_millis(20));
    }
}

/// Waits for a fusion while serving the publishers' history to the stages as they connect.
fn receive_until(
    subscriber: &ipc::Subscriber,
    publishers: &[&ipc::Publisher],
) -> (protocol::Header, Fusion, usize) {
    let deadline = std::time::Instant::now() + std::time::Duration::from_secs(60);
    loop {
        for p in publishers {
            p.update_connections().unwrap();
        }
        if let Some(received) = subscriber.receive::<Fusion>().unwrap() {
            return received.expect("a valid fusion");
        }
        assert!(std::time::Instant::now() < deadline, "no fusion");
        std::thread::sleep(std::time::Duration::from_millis(20));
    }
}

/// A fusion whose envelope is intact but whose body is inconsistent is a frame that came and
/// cannot be built: a bounded build3d does not wait for it forever, and fails naming it.
#[test]
fn build3d_ends_a_bounded_run_naming_a_frame_it_could_not_build() {
    let dir = scratch("malformed_frame");
    let prefix = format!("malformed_frame{}/", std::process::id());
    let node = ipc::node("malformed_frame_test").unwrap();
    let sg = Stereogram::new(32, 50, 3);
    let params = features::default_params();
    let (ln, rn) = (
        features::extract(&sg.left, Side::Left, 0, &params).network,
        features::extract(&sg.right, Side::Right, 0, &params).network,
    );
    let fusion = eyes::fuse(
        &eyes::View::new(&ln),
        &eyes::View::new(&rn),
        eyes::FusionParams::defaults(10),
    )
    .unwrap();
    let mut message = fusion.to_message(7, ln.width, ln.height, 10);
    assert!(!message.points.is_empty());
    // A sub-pixel disparity far beyond the range: the body fails its check.
    message.subpixel = vec![1e6; message.points.len()];
    let bad = protocol::encode_to_vec(&message, 0).unwrap();
    assert!(protocol::decode::<Fusion>(&bad).is_err());
    let build3d = Command::new(binary("build3d"))
        .args(["--prefix", &prefix, "--frames", "1", "--no-views", "--out"])
        .arg(dir.join("out"))
        .stderr(Stdio::piped())
        .stdout(Stdio::null())
        .spawn()
        .unwrap();
    let fusion_out = ipc::Publisher::new(&node, &services::fusion(&prefix)).unwrap();
    fusion_out.publish_bytes(&bad).unwrap();
    // Serve the history until build3d connects and leaves.
    let deadline = std::time::Instant::now() + std::time::Duration::from_secs(60);
    let id = build3d.id();
    let output = std::thread::spawn(move || build3d.wait_with_output().unwrap());
    while !output.is_finished() {
        fusion_out.update_connections().unwrap();
        assert!(
            std::time::Instant::now() < deadline,
            "build3d {id} still waiting"
        );
        std::thread::sleep(std::time::Duration::from_millis(20));
    }
    let output = output.join().unwrap();
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert!(!output.status.success(), "{stderr}");
    assert!(stderr.contains("frame 7"), "{stderr}");
    assert!(stderr.contains("not built"), "{stderr}");
}
