//! Issue 17 (no frame lost), the transport under a restart: a stage that restarts sends up to
//! two pacing windows of frames (`ipc::WINDOW`) before the stage downstream next receives
//! (it may be in the middle of a fusion). Until the subscriber's end of the new publisher's
//! connection exists, iceoryx2 cannot hold the publisher back, and a sample sent while that
//! connection's queue is full is lost without an error; so the queue holds two windows.

use protocol::{ipc, services, Side};

#[test]
fn a_subscriber_busy_while_a_publisher_restarts_receives_two_windows_of_frames() {
    let prefix = format!("ipc_restart{}/", std::process::id());
    let service = services::network(&prefix, Side::Left);
    let node = ipc::node("ipc_restart_test").unwrap();
    let subscriber = ipc::Subscriber::new(&node, &service).unwrap();
    // The publisher comes after the subscriber, which does not receive while it sends.
    let publisher = ipc::Publisher::new(&node, &service).unwrap();
    let frames = 2 * ipc::WINDOW;
    for k in 0..frames {
        publisher.publish_bytes(&k.to_le_bytes()).unwrap();
    }
    let mut received = Vec::new();
    while let Some(bytes) = subscriber.receive_bytes().unwrap() {
        received.push(u64::from_le_bytes(bytes.try_into().expect("eight bytes")));
    }
    assert_eq!(received, (0..frames).collect::<Vec<_>>());
}
