//! Issue 5: `launch up` supervises the pipeline of a launch file — a stage killed mid-stream
//! is restarted and no frame is lost; a stage stopped by hand and replaced by the user's own
//! build carries on the stream without the others restarting; SIGTERM stops everything.

use std::io::BufRead;
use std::path::Path;
use std::process::{Command, Stdio};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};
use tests::rds::Stereogram;
use tests::{binary, scratch};

fn signal(pid: u32, signal: &str) {
    assert!(Command::new("kill")
        .args([signal, &pid.to_string()])
        .status()
        .unwrap()
        .success());
}

fn alive(pid: u32) -> bool {
    Path::new(&format!("/proc/{pid}")).exists()
        && !std::fs::read_to_string(format!("/proc/{pid}/stat"))
            .unwrap_or_default()
            .contains(") Z ")
}

/// Waits until `condition` holds, up to `seconds`.
fn until(seconds: u64, what: &str, mut condition: impl FnMut() -> bool) {
    let deadline = Instant::now() + Duration::from_secs(seconds);
    while !condition() {
        assert!(Instant::now() < deadline, "timed out waiting for {what}");
        std::thread::sleep(Duration::from_millis(50));
    }
}

#[test]
fn a_killed_stage_is_restarted_and_a_swapped_one_carries_on_with_no_frame_lost() {
    let dir = scratch("launch_up");
    let frames = 8;
    let mut left = Vec::new();
    let mut right = Vec::new();
    for k in 0..frames {
        let sg = Stereogram::new(96, 50, 20 + k);
        let (l, r) = (dir.join(format!("l{k}.png")), dir.join(format!("r{k}.png")));
        sg.left.save(&l).unwrap();
        sg.right.save(&r).unwrap();
        left.push(format!("{:?}", l.display().to_string()));
        right.push(format!("{:?}", r.display().to_string()));
    }
    let out = dir.join("out");
    let prefix = format!("up{}/", std::process::id());
    let file = dir.join("pipeline.toml");
    std::fs::write(
        &file,
        format!(
            "prefix = {prefix:?}\nlogs = {:?}\n\
             [[stage]]\nname = \"build3d\"\nargs = [\"--out\", {:?}, \"--per-frame\", \"--no-views\"]\n\
             [[stage]]\nname = \"eyes\"\nargs = [\"--max-disparity\", \"10\"]\n\
             [[stage]]\nname = \"l_eye\"\nargs = [{}, \"--hold\"]\n\
             [[stage]]\nname = \"r_eye\"\nargs = [{}, \"--hold\"]\n",
            dir.join("logs").display().to_string(),
            out.display().to_string(),
            left.join(", "),
            right.join(", ")
        ),
    )
    .unwrap();
    for stage in ["l_eye", "r_eye", "eyes", "build3d"] {
        binary(stage);
    }
    let mut launch = Command::new(binary("launch"))
        .arg("up")
        .arg(&file)
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let lines = Arc::new(Mutex::new(Vec::<String>::new()));
    let sink = Arc::clone(&lines);
    let stderr = launch.stderr.take().unwrap();
    std::thread::spawn(move || {
        for line in std::io::BufReader::new(stderr)
            .lines()
            .map_while(Result::ok)
        {
            sink.lock().unwrap().push(line);
        }
    });
    let pid_of = |stage: &str| -> Option<u32> {
        let start = format!("launch: {stage} started (pid ");
        lines
            .lock()
            .unwrap()
            .iter()
            .rev()
            .find_map(|l| l.strip_prefix(&start)?.strip_suffix(')')?.parse().ok())
    };
    let built = |k: usize| out.join(format!("{k:06}")).join("disparity.pfm").is_file();
    until(60, "frame 0", || built(0));
    // A crash mid-stream.
    let eyes = pid_of("eyes").unwrap();
    signal(eyes, "-KILL");
    until(30, "eyes restarted", || {
        pid_of("eyes").is_some_and(|p| p != eyes)
    });
    // A hand swap: stop the stage cleanly, start "their own build" of it by hand.
    until(60, "frame 2", || built(2));
    let restarted = pid_of("eyes").unwrap();
    signal(restarted, "-TERM");
    until(30, "eyes stopped", || {
        lines
            .lock()
            .unwrap()
            .iter()
            .any(|l| l.contains(&format!("(pid {restarted}) exited")))
    });
    let own = dir.join("my_eyes");
    std::fs::copy(binary("eyes"), &own).unwrap();
    let mut mine = Command::new(&own)
        .args(["--max-disparity", "10", "--prefix", &prefix])
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    until(120, "every frame", || (0..frames as usize).all(built));
    assert!(
        pid_of("eyes") == Some(restarted),
        "launch restarted a stage the user stopped"
    );
    // The others never restarted.
    let text = lines.lock().unwrap().join("\n");
    for stage in ["l_eye", "r_eye", "build3d"] {
        assert_eq!(
            text.matches(&format!("launch: {stage} started")).count(),
            1,
            "{stage}:\n{text}"
        );
    }
    assert!(text.contains("restarting"), "{text}");
    let children: Vec<u32> = ["l_eye", "r_eye", "build3d"]
        .iter()
        .map(|s| pid_of(s).unwrap())
        .collect();
    signal(launch.id(), "-TERM");
    assert!(launch.wait().unwrap().success());
    for pid in children {
        assert!(!alive(pid), "stage {pid} left running");
    }
    mine.kill().unwrap();
    mine.wait().unwrap();
}
