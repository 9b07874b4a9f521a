//! Issue 5: `launch up` supervises the pipeline of a launch file — a stage killed mid-stream
//! is restarted and no frame is lost; a stage stopped by hand and replaced by the user's own
//! build carries on the stream without the others restarting; SIGTERM stops everything.

use std::path::Path;
use std::process::{Command, Stdio};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};
use tests::rds::Stereogram;
use tests::{binary, scratch};

const STAGES: [&str; 4] = ["l_eye", "r_eye", "eyes", "build3d"];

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

/// A `launch up` of a launch file over a movie, its standard error collected line by line.
struct Up {
    dir: std::path::PathBuf,
    out: std::path::PathBuf,
    prefix: String,
    launch: std::process::Child,
    lines: Arc<Mutex<Vec<String>>>,
}

impl Up {
    /// Over `frames` random-dot frames of `size`², each a new scene.
    fn start(name: &str, frames: u64, size: u32, eyes_extra: &str) -> Up {
        let images = (0..frames)
            .map(|k| {
                let sg = Stereogram::new(size, 50, 20 + k);
                (sg.left, sg.right)
            })
            .collect();
        Up::start_with(name, images, &["--max-disparity", "10"], eyes_extra)
    }

    /// Over the pairs `images`, EYES given `eyes_args` and the rest `eyes_extra` of its table.
    fn start_with(
        name: &str,
        images: Vec<(image::GrayImage, image::GrayImage)>,
        eyes_args: &[&str],
        eyes_extra: &str,
    ) -> Up {
        let dir = scratch(name);
        let mut left = Vec::new();
        let mut right = Vec::new();
        for (k, (l_image, r_image)) in images.iter().enumerate() {
            let (l, r) = (dir.join(format!("l{k}.png")), dir.join(format!("r{k}.png")));
            l_image.save(&l).unwrap();
            r_image.save(&r).unwrap();
            left.push(format!("{:?}", l.display().to_string()));
            right.push(format!("{:?}", r.display().to_string()));
        }
        let out = dir.join("out");
        let prefix = format!("{name}{}/", std::process::id());
        let file = dir.join("pipeline.toml");
        std::fs::write(
            &file,
            format!(
                "prefix = {prefix:?}\nlogs = {:?}\n\
                 [[stage]]\nname = \"build3d\"\nargs = [\"--out\", {:?}, \"--per-frame\", \"--no-views\"]\n\
                 [[stage]]\nname = \"eyes\"\nargs = {eyes_args:?}\n{eyes_extra}\n\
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
        let (lines, _reader) = tests::lines_of(launch.stderr.take().unwrap());
        Up {
            dir,
            out,
            prefix,
            launch,
            lines,
        }
    }

    /// The pid of the stage's current process, from the launcher's log.
    fn pid_of(&self, stage: &str) -> Option<u32> {
        let start = format!("launch: {stage} started (pid ");
        self.lines
            .lock()
            .unwrap()
            .iter()
            .rev()
            .find_map(|l| l.strip_prefix(&start)?.strip_suffix(')')?.parse().ok())
    }

    fn built(&self, k: usize) -> bool {
        self.out
            .join(format!("{k:06}"))
            .join("disparity.pfm")
            .is_file()
    }

    fn log(&self) -> String {
        self.lines.lock().unwrap().join("\n")
    }

    /// SIGTERM to the launcher: it must exit cleanly and leave none of `children` running.
    fn stop(mut self, children: &[u32]) {
        signal(self.launch.id(), "-TERM");
        assert!(self.launch.wait().unwrap().success());
        for &pid in children {
            assert!(!alive(pid), "stage {pid} left running");
        }
    }
}

#[test]
fn a_killed_stage_is_restarted_and_a_swapped_one_carries_on_with_no_frame_lost() {
    let frames = 8;
    let up = Up::start("launch_up", frames, 96, "");
    until(60, "frame 0", || up.built(0));
    // A crash mid-stream.
    let eyes = up.pid_of("eyes").unwrap();
    signal(eyes, "-KILL");
    until(30, "eyes restarted", || {
        up.pid_of("eyes").is_some_and(|p| p != eyes)
    });
    // A hand swap: stop the stage cleanly, start "their own build" of it by hand.
    until(60, "frame 2", || up.built(2));
    let restarted = up.pid_of("eyes").unwrap();
    signal(restarted, "-TERM");
    until(30, "eyes stopped", || {
        up.log().contains(&format!("(pid {restarted}) exited"))
    });
    let own = up.dir.join("my_eyes");
    std::fs::copy(binary("eyes"), &own).unwrap();
    let mut mine = Command::new(&own)
        .args(["--max-disparity", "10", "--prefix", &up.prefix])
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    until(120, "every frame", || {
        (0..frames as usize).all(|k| up.built(k))
    });
    assert!(
        up.pid_of("eyes") == Some(restarted),
        "launch restarted a stage the user stopped"
    );
    // The others never restarted.
    let text = up.log();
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
        .map(|s| up.pid_of(s).unwrap())
        .collect();
    up.stop(&children);
    mine.kill().unwrap();
    mine.wait().unwrap();
}

#[test]
fn a_hung_stage_is_detected_killed_and_restarted() {
    let frames = 5;
    let up = Up::start("launch_hang", frames, 80, "hang_after_s = 2.0");
    until(60, "frame 0", || up.built(0));
    // A hang: the process stops answering (SIGSTOP) but does not exit.
    let eyes = up.pid_of("eyes").unwrap();
    signal(eyes, "-STOP");
    until(60, "every frame", || {
        (0..frames as usize).all(|k| up.built(k))
    });
    let text = up.log();
    assert!(
        text.contains(&format!("eyes (pid {eyes}) is hung")),
        "{text}"
    );
    assert!(up.pid_of("eyes").is_some_and(|p| p != eyes), "{text}");
    let children: Vec<u32> = STAGES.iter().map(|s| up.pid_of(s).unwrap()).collect();
    up.stop(&children);
}

/// Issue 17, no frame lost: each of the other three stages killed in turn (kill -9) in the
/// middle of a movie; every frame is built, and the launcher's closing account says so. The
/// movie is long enough that a restarted eye must learn from EYES's history how far the fusion
/// has come before it may go on (an idle EYES still serves that history).
#[test]
fn every_stage_killed_in_turn_loses_no_frame() {
    let frames = 18;
    let up = Up::start("launch_kill_each", frames, 96, "");
    for (stage, after) in [("l_eye", 1), ("build3d", 3), ("r_eye", 5)] {
        until(60, &format!("frame {after}"), || up.built(after));
        let pid = up.pid_of(stage).unwrap();
        signal(pid, "-KILL");
        until(30, &format!("{stage} restarted"), || {
            up.pid_of(stage).is_some_and(|p| p != pid)
        });
    }
    // Built, and the launcher has heard so (a frame's files come before its report).
    until(120, "every frame", || {
        let text = up.log();
        (0..frames as usize)
            .all(|k| up.built(k) && text.contains(&format!("launch: frame {k} built")))
    });
    let children: Vec<u32> = ["l_eye", "r_eye", "eyes", "build3d"]
        .iter()
        .map(|s| up.pid_of(s).unwrap())
        .collect();
    let lines = Arc::clone(&up.lines);
    up.stop(&children);
    // (The launcher's last lines reach the reader thread after it exits.)
    until(10, "the closing account", || {
        lines
            .lock()
            .unwrap()
            .iter()
            .any(|l| l.contains("frame(s) built;"))
    });
    let text = lines.lock().unwrap().join("\n");
    assert!(text.contains("extracted but not built: none"), "{text}");
    assert!(!text.contains("was dropped"), "{text}");
}

/// Issue 15, a hot start after a crash: EYES killed (kill -9) in the middle of a movie whose
/// frames follow one another. Every frame is built; the restarted EYES, which inherits nothing,
/// fuses the first frame of each of its two chains (frame k inherits frame k − 2) from nothing
/// and the frames after them hot again.
#[test]
fn a_killed_eyes_rebuilds_its_hot_start_from_a_full_fusion() {
    let movie = tests::movie::synthetic(96, 80, 12, 0.05, 1);
    let frames = movie.len();
    let images = movie.into_iter().map(|f| (f.left, f.right)).collect();
    let max = tests::movie::SYNTHETIC_MAX_DISPARITY.to_string();
    // No refresh within the movie: its only full fusions are the first two frames' (one per
    // chain) and the restart's two.
    let args = ["--max-disparity", &max, "--refresh", "1000"];
    let up = Up::start_with(
        "launch_kill_hot",
        images,
        &args,
        "env = { RUST_LOG = \"info\" }",
    );
    until(60, "frame 3", || up.built(3));
    let eyes = up.pid_of("eyes").unwrap();
    signal(eyes, "-KILL");
    until(30, "eyes restarted", || {
        up.pid_of("eyes").is_some_and(|p| p != eyes)
    });
    until(120, "every frame", || (0..frames).all(|k| up.built(k)));
    let children: Vec<u32> = STAGES.iter().map(|s| up.pid_of(s).unwrap()).collect();
    let log = std::fs::read_to_string(up.dir.join("logs/eyes.log")).unwrap();
    up.stop(&children);
    // Each fused frame's start, in the order fused, across both processes.
    let starts: Vec<(u64, String)> = log
        .lines()
        .filter(|l| l.contains(" fused "))
        .filter_map(|l| {
            let field = |name: &str| {
                let rest = &l[l.find(&format!(" {name}="))? + name.len() + 2..];
                Some(rest.split(' ').next()?.trim_matches('"').to_string())
            };
            Some((field("frame")?.parse().ok()?, field("start")?))
        })
        .collect();
    let full: Vec<usize> = (0..starts.len())
        .filter(|&k| starts[k].1 == "full")
        .collect();
    // Two chains: two full fusions per process.
    assert_eq!(full.len(), 4, "two full fusions per process: {starts:?}");
    assert_eq!(full[..2], [0, 1], "{starts:?}");
    assert_eq!((starts[0].0, starts[1].0), (0, 1), "{starts:?}");
    let restart = full[2];
    assert!(
        starts[2..restart].iter().all(|s| s.1 == "hot"),
        "{starts:?}"
    );
    assert_eq!(full[3], restart + 1, "{starts:?}");
    assert!(
        restart + 2 < starts.len() && starts[restart + 2..].iter().all(|s| s.1 == "hot"),
        "hot again after the restart's full fusions: {starts:?}"
    );
    let last = starts.last().unwrap().0;
    assert_eq!(last as usize, frames - 1, "{starts:?}");
}
