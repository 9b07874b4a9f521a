//! The operator at the PDP-10, as a program: starts the four stages of the thesis (I D) as
//! processes over iceoryx2 and feeds them a stereo pair or a stereo movie.

mod child;
mod evaluation;
mod foxglove;
mod inputs;
mod inspect;
mod record;
mod replay;
mod run;
mod sample;
mod signals;
mod stages;
mod up;

use anyhow::{bail, Result};
use clap::{Args, Parser, Subcommand};
use std::path::PathBuf;

#[derive(Debug, Parser)]
#[command(
    version,
    about = "Stereo 3-D perception for a robot: the four-process pipeline"
)]
struct Cli {
    #[command(subcommand)]
    command: Option<Command>,
}

#[derive(Debug, Subcommand)]
enum Command {
    /// Run one stereo pair (or a stereo movie) through the four stages and write the outputs.
    Run(RunArgs),
    /// Start the stages of a launch file and supervise them until SIGINT or SIGTERM.
    Up {
        /// The launch file (TOML).
        file: PathBuf,
        /// Run another binary for one stage: NAME=PATH.
        #[arg(long, value_name = "NAME=PATH")]
        stage: Vec<String>,
        /// Record every message between stages into this MCAP file (our channels, for replay,
        /// and Foxglove's).
        #[arg(long)]
        record: Option<PathBuf>,
        /// Serve Foxglove's channels live on this WebSocket address.
        #[arg(long, value_name = "ADDR", num_args = 0..=1, default_missing_value = record::FOXGLOVE_ADDR)]
        foxglove: Option<std::net::SocketAddr>,
    },
    /// Publish the messages of a recording into the downstream stages and write their outputs.
    Replay {
        /// The recording (MCAP).
        file: PathBuf,
        /// Output directory.
        #[arg(long, default_value = "out")]
        out: PathBuf,
        /// The first stage to run again.
        #[arg(long, value_enum, default_value = "eyes")]
        from: replay::From,
        /// Keep the recorded timing, this many times faster.
        #[arg(long, conflicts_with = "fast", default_value_t = 1.0)]
        rate: f64,
        /// Publish as fast as the stages take the messages.
        #[arg(long)]
        fast: bool,
        /// Run another binary for one stage: NAME=PATH.
        #[arg(long, value_name = "NAME=PATH")]
        stage: Vec<String>,
        /// Give up after this many seconds.
        #[arg(long, value_parser = clap::value_parser!(u64).range(1..))]
        timeout: Option<u64>,
    },
    /// Run scenes with ground truth through the pipeline and score their disparity maps.
    Eval {
        /// Left image of one scene.
        #[arg(long, requires_all = ["right", "gt"], conflicts_with = "scenes")]
        left: Option<PathBuf>,
        /// Right image of that scene.
        #[arg(long)]
        right: Option<PathBuf>,
        /// Left ground-truth disparity (grey image, `gt_scale` levels per pixel, 0 unknown).
        #[arg(long)]
        gt: Option<PathBuf>,
        /// Right ground truth: pixels failing the left-right check are occluded.
        #[arg(long)]
        gt_right: Option<PathBuf>,
        /// A directory of scenes in Middlebury's layout (im2, im6, disp2, disp6 .png).
        #[arg(long)]
        scenes: Option<PathBuf>,
        /// Grey levels per pixel of disparity in the ground truth.
        #[arg(long, default_value_t = 4.0)]
        gt_scale: f32,
        /// Output directory: each scene's run in its own subdirectory, eval.md and eval.json.
        #[arg(long, default_value = "out/eval")]
        out: PathBuf,
        /// Block averaging k×k of the finest level, or `auto` (see `launch run --help`).
        #[arg(long, default_value = "auto")]
        block: String,
        /// The thesis's own process (see `launch run --help`).
        #[arg(long)]
        thesis: bool,
        /// Coarse-to-fine levels: `auto`, `none` or block factors (see `launch run --help`).
        #[arg(long, default_value = "auto")]
        levels: String,
        /// 3-BUILD's per-pixel step: `off`, the thesis's mold (see `launch run --help`).
        #[arg(long, value_enum, default_value_t = OnOff::On)]
        refine: OnOff,
        /// Largest disparity searched, in pixels of the input images [default: the rig file's,
        /// else a quarter of the image width].
        #[arg(long, value_parser = clap::value_parser!(u32).range(1..))]
        max_disparity: Option<u32>,
        /// Rig file (see `launch run --help`).
        #[arg(long)]
        rig: Option<PathBuf>,
        /// Run another binary for one stage: NAME=PATH (l_eye, r_eye, eyes, build3d).
        #[arg(long, value_name = "NAME=PATH")]
        stage: Vec<String>,
        /// Give up on a scene after this many seconds, naming the stage still working.
        #[arg(long, value_parser = clap::value_parser!(u64).range(1..))]
        timeout: Option<u64>,
    },
    /// Summarise a recording; with --json, print its messages.
    Inspect {
        /// The recording (MCAP, from `launch run --record` or `launch up --record`).
        file: PathBuf,
        /// One JSON object per message (topic, kind, frame, sizes, a summary of the body).
        #[arg(long)]
        json: bool,
    },
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, clap::ValueEnum)]
enum OnOff {
    #[default]
    On,
    Off,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, clap::ValueEnum)]
enum Plots {
    #[default]
    All,
    None,
}

#[derive(Debug, Args, Default)]
struct RunArgs {
    /// Left image [default: the embedded sample pair].
    #[arg(long, requires = "right", conflicts_with_all = ["left_dir", "right_dir"])]
    left: Option<PathBuf>,
    /// Right image.
    #[arg(long, requires = "left")]
    right: Option<PathBuf>,
    /// Directory of left frames of a stereo movie (paired with --right-dir by sorted name).
    #[arg(long, requires = "right_dir")]
    left_dir: Option<PathBuf>,
    /// Directory of right frames of a stereo movie.
    #[arg(long, requires = "left_dir")]
    right_dir: Option<PathBuf>,
    /// Rig file (TOML: focal_px, baseline_m, optional cx, cy, max_disparity, [pose]).
    #[arg(long, conflicts_with = "left_camera")]
    rig: Option<PathBuf>,
    /// The left camera's calibration: a ROS camera_info YAML file, or an OpenCV stereo
    /// calibration (cv::FileStorage YAML: K1, D1, K2, D2 with R1, P1, R2, P2 or R, T), which
    /// may be given for both cameras. The images are undistorted and rectified before the eyes
    /// see them, the rig comes from the projection matrices, and the model is in the frame of
    /// the original left camera. Needs --right-camera.
    #[arg(long, requires = "right_camera", value_name = "YAML")]
    left_camera: Option<PathBuf>,
    /// The right camera's calibration (see --left-camera).
    #[arg(long, requires = "left_camera", value_name = "YAML")]
    right_camera: Option<PathBuf>,
    /// Output directory.
    #[arg(long, default_value = "out")]
    out: PathBuf,
    /// Largest disparity, in pixels of the full-size images [default: the rig's, else a
    /// quarter of the width]; at least 1.
    #[arg(long, value_parser = clap::value_parser!(u32).range(1..))]
    max_disparity: Option<u32>,
    /// Block averaging k×k before extraction (the finest level of the fusion), or `auto`:
    /// a pair's longer side at most 256 pixels (block 2 for 450×375: as accurate as fusing at
    /// full size, an eighth of its time); a movie's, and with --thesis, at most 128 pixels, the
    /// thesis's working size. 3-BUILD's per-pixel step works at the images' own size.
    #[arg(long, default_value = "auto")]
    block: String,
    /// The thesis's own process, to study and compare it: no photometric evidence, no
    /// sub-pixel points, no carried growth, no hysteresis of breaking, no limit on a match's
    /// occluded share, no coarse-to-fine fusion, no per-pixel step (the mold's disparity map,
    /// carried to the input's size).
    #[arg(long)]
    thesis: bool,
    /// Coarse-to-fine fusion (issue 13): `auto` (block factors doubling from --block while
    /// the longer side keeps 48 pixels; none with --thesis), `none`, or a list such as 8,4.
    #[arg(long, default_value = "auto")]
    levels: String,
    /// Run another binary for one stage: NAME=PATH (l_eye, r_eye, eyes, build3d).
    #[arg(long, value_name = "NAME=PATH")]
    stage: Vec<String>,
    /// Prefix of the service names [default: one of this run's own].
    #[arg(long)]
    prefix: Option<String>,
    /// Threads of every stage (the eyes' pyramid levels side by side; EYES's frames of a movie
    /// two at a time, or a pair's evaluations; 3-BUILD's per-pixel step) [default: the
    /// machine's cores]; the outputs are the same with any number.
    #[arg(long, value_parser = clap::value_parser!(u64).range(1..))]
    threads: Option<u64>,
    /// A stereo movie's frames fused each from the fusion of the frame two before (issue 15;
    /// two at a time; the thesis fused every frame from nothing, so `--thesis` turns it off),
    /// with a full fusion every 10 frames and after a scene cut.
    #[arg(long, value_enum, default_value_t = OnOff::On)]
    hot_start: OnOff,
    /// The thesis's pictures in OUT/plots beside the views: `all` (each eye's gradient arrows
    /// and region boundaries, the fusion's match links) or `none` (faster).
    #[arg(long, value_enum, default_value_t = Plots::All)]
    plots: Plots,
    /// 3-BUILD's per-pixel step on the full-size images (issue 14): `off` writes the thesis's
    /// mold, the polygons' disparities carried to the input's size (`--thesis` implies it).
    #[arg(long, value_enum, default_value_t = OnOff::On)]
    refine: OnOff,
    /// Give up after this many seconds.
    #[arg(long, value_parser = clap::value_parser!(u64).range(1..))]
    timeout: Option<u64>,
    /// Record every message between stages into this MCAP file: our channels (for replay) and
    /// Foxglove's (images, region boundaries, disparity, mesh, points, camera frames).
    #[arg(long)]
    record: Option<PathBuf>,
    /// Serve Foxglove's channels live over Foxglove's WebSocket protocol on ADDR [default
    /// 127.0.0.1:8765] while the run (or movie) lasts.
    #[arg(long, value_name = "ADDR", num_args = 0..=1, default_missing_value = record::FOXGLOVE_ADDR)]
    foxglove: Option<std::net::SocketAddr>,
}

fn main() -> std::process::ExitCode {
    let cli = Cli::parse();
    let result = match cli.command {
        Some(Command::Run(args)) => run(args),
        Some(Command::Up {
            file,
            stage,
            record,
            foxglove,
        }) => up::up(
            &file,
            &stage,
            &record::Taps {
                record,
                live: foxglove,
            },
        ),
        Some(Command::Replay {
            file,
            out,
            from,
            rate,
            fast,
            stage,
            timeout,
        }) => {
            if !(rate > 0.0 && rate.is_finite()) {
                Err(anyhow::anyhow!("--rate {rate}: expected a positive number"))
            } else {
                replay::replay(&replay::ReplayArgs {
                    file: &file,
                    out: &out,
                    from,
                    rate: (!fast).then_some(rate),
                    stages: &stage,
                    timeout,
                })
            }
        }
        Some(Command::Inspect { file, json }) => inspect::inspect(&file, json),
        Some(Command::Eval {
            left,
            right,
            gt,
            gt_right,
            scenes,
            gt_scale,
            out,
            block,
            thesis,
            levels,
            refine,
            max_disparity,
            rig,
            stage,
            timeout,
        }) => (|| {
            let scenes = match (scenes, left, right, gt) {
                (Some(dir), None, None, None) => evaluation::scenes_in(&dir)?,
                (None, Some(left), Some(right), Some(truth)) => vec![evaluation::Scene {
                    name: left
                        .file_stem()
                        .map(|s| s.to_string_lossy().into_owned())
                        .unwrap_or_default(),
                    left,
                    right,
                    truth,
                    truth_right: gt_right,
                }],
                _ => bail!("give --left, --right and --gt, or --scenes"),
            };
            if !(gt_scale > 0.0 && gt_scale.is_finite()) {
                bail!("--gt-scale {gt_scale}: expected a positive number");
            }
            evaluation::evaluate(
                &scenes,
                &evaluation::Settings {
                    out: &out,
                    scale: gt_scale,
                    block: &block,
                    thesis,
                    levels: &levels,
                    refine: refine == OnOff::On,
                    max_disparity,
                    rig,
                    stages: &stage,
                    timeout,
                },
            )
        })(),
        None => run(RunArgs {
            out: "out".into(),
            block: "auto".into(),
            levels: "auto".into(),
            ..RunArgs::default()
        }),
    };
    match result {
        Ok(()) => std::process::ExitCode::SUCCESS,
        Err(error) => {
            eprintln!("launch: error: {error:#}");
            std::process::ExitCode::from(2)
        }
    }
}

fn run(args: RunArgs) -> Result<()> {
    let (pairs, sample) = match (&args.left, &args.right, &args.left_dir, &args.right_dir) {
        (Some(l), Some(r), None, None) => (vec![(l.clone(), r.clone())], false),
        (None, None, Some(l), Some(r)) => (inputs::pairs(l, r)?, false),
        (None, None, None, None) => {
            eprintln!(
                "launch: no input given; running the embedded sample, {}",
                sample::CITATION
            );
            (vec![sample::write()?], true)
        }
        _ => bail!("give --left and --right, or --left-dir and --right-dir"),
    };
    // A calibration is checked, against the images' size too, before anything starts.
    let cameras = match (&args.left_camera, &args.right_camera) {
        (Some(l), Some(r)) => {
            let calibration = protocol::camera::StereoCalibration::read(l, r)?;
            // One image's header: the plan checks that every frame has its size.
            let (width, height) = inputs::size_of(&pairs[0].0)?;
            calibration.check_size(width, height, l)?;
            let absolute = |p: &PathBuf| std::path::absolute(p).unwrap_or_else(|_| p.clone());
            Some(run::Cameras {
                left: absolute(l),
                right: absolute(r),
                calibration,
            })
        }
        _ => None,
    };
    let mut plan = run::plan(
        pairs,
        sample,
        args.out,
        args.rig,
        (&args.block, args.thesis, &args.levels),
        args.max_disparity,
        args.prefix,
        &args.stage,
        args.timeout,
    )?;
    plan.taps = record::Taps {
        record: args.record,
        live: args.foxglove,
    };
    plan.plots = args.plots == Plots::All;
    plan.threads = args.threads.map(|n| n as usize);
    plan.hot_start = args.hot_start == OnOff::On && !args.thesis;
    plan.refine &= args.refine == OnOff::On;
    plan.cameras = cameras;
    run::run(&plan)?;
    eprintln!(
        "launch: {} frame(s) written to {}",
        plan.pairs.len(),
        plan.out.display()
    );
    if sample {
        if let Some(dir) = plan.pairs[0].0.parent() {
            let _ = std::fs::remove_dir_all(dir);
        }
    }
    Ok(())
}
