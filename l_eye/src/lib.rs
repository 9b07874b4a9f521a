//! The eye process of thesis chapter II, shared by both eyes ("L_EYE and R_EYE execute
//! independently"): image file(s) in, the spatial network of each frame out, published over
//! iceoryx2 on `stereopsis/{left,right}/network` and optionally written to files and pictures.
//! The algorithm is the `features` library; this crate only converts at the boundary: flags,
//! files, IPC. `r_eye` is this library with the side fixed to the right.

use anyhow::{bail, Context, Result};
use clap::Parser;
use features::input::{load, InputOptions};
use protocol::{ExtractionParams, RegionType, Side, Window};
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant, SystemTime, UNIX_EPOCH};

/// Extract the spatial network of regions from an image (thesis chapter II) and publish it.
#[derive(Debug, Parser)]
#[command(version)]
pub struct Args {
    /// Image file(s): PNG, PGM/PPM, JPEG or TIFF, 8 or 16 bit, grey or colour. Several files
    /// are the frames of a sequence, in the order given.
    #[arg(required = true)]
    pub images: Vec<PathBuf>,
    /// Frame number of the first image; the following images count up from it.
    #[arg(long, default_value_t = 0)]
    pub first_frame: u64,
    /// Window of the original image to use, as x,y,width,height (before block averaging).
    #[arg(long, value_parser = parse_window)]
    pub window: Option<Window>,
    /// The left camera's calibration (ROS camera_info YAML, or an OpenCV stereo calibration
    /// file): each image is undistorted and rectified before anything else (issue 16). Needs
    /// --right-camera: the rectified rig is the pair's.
    #[arg(long, requires = "right_camera", value_name = "YAML")]
    pub left_camera: Option<PathBuf>,
    /// The right camera's calibration (the same OpenCV stereo file may be given for both).
    #[arg(long, requires = "left_camera", value_name = "YAML")]
    pub right_camera: Option<PathBuf>,
    /// Block averaging factor k: each pixel of the window is the mean of a k×k block.
    #[arg(long, default_value_t = 1)]
    pub block: u32,
    /// Coarser block factors to extract too, for EYES's coarse-to-fine fusion (issue 13), as
    /// a comma-separated list (e.g. 8,4,2); each must be a multiple of --block. The networks
    /// travel inside the finest one's message.
    #[arg(long, value_delimiter = ',')]
    pub levels: Vec<u32>,
    /// CONTRAST: an arrow is placed where neighbouring pixels differ by more than this.
    #[arg(long, default_value_t = features::DEFAULT_CONTRAST)]
    pub contrast: u8,
    /// Consumption: point regions joined across an edge of at most this gradient
    /// [default: 2 × CONTRAST]; 0 disables consumption.
    #[arg(long)]
    pub consume: Option<u8>,
    /// How many cells the *nearest* search looks across an enclosing region.
    #[arg(long, default_value_t = features::DEFAULT_NEAREST_REACH)]
    pub nearest_reach: u32,
    /// Do not pass the intensity image in the network (it lets EYES correlate intensities and
    /// 3-BUILD refine each pixel), nor the full-size image of a block-averaged one.
    #[arg(long)]
    pub no_intensity_image: bool,
    /// Threads [default: the machine's cores]: with two or more, the coarser levels are
    /// extracted beside the finest; the networks are the same with any number.
    #[arg(long)]
    pub threads: Option<usize>,
    /// Also write each network (the wire envelope) to this file; `{frame}` in the name is
    /// replaced by the frame number.
    #[arg(long, value_name = "FILE")]
    pub out: Option<PathBuf>,
    /// Write the thesis's pictures (gradient arrows, region boundaries) into this directory.
    #[arg(long, value_name = "DIR")]
    pub plots: Option<PathBuf>,
    /// Screen pixels per image pixel in the pictures.
    #[arg(long, default_value_t = 4, value_parser = clap::value_parser!(u32).range(1..))]
    pub plot_scale: u32,
    /// Do not publish over iceoryx2 (files only).
    #[arg(long)]
    pub no_publish: bool,
    /// Prefix of the service names, to run pipelines side by side.
    #[arg(long, default_value = "")]
    pub prefix: String,
    /// After the last frame, stay alive (serving the publisher's history to late
    /// subscribers) until SIGINT or SIGTERM.
    #[arg(long)]
    pub hold: bool,
    /// Publish frame n only once EYES has published the fusion of frame n − W (issue 17: a
    /// restarted EYES then finds every frame it had not finished in this stage's history; the
    /// launcher gives 7). Default: no pacing.
    #[arg(long, value_name = "W")]
    pub pace: Option<u64>,
    /// Print the protocol version this build speaks and exit (the launcher asks each stage
    /// before it starts one).
    #[arg(long, exclusive = true)]
    pub protocol_version: bool,
}

/// An image size and, per pixel of it, where the rectified pixel lies in the original.
type RectificationMap = ((u32, u32), Vec<[f32; 2]>);

fn parse_window(text: &str) -> Result<Window, String> {
    let parts: Vec<u32> = text
        .split(',')
        .map(|p| p.trim().parse::<u32>())
        .collect::<Result<_, _>>()
        .map_err(|e| format!("window `{text}`: {e}; expected x,y,width,height"))?;
    let [x, y, width, height] = parts[..] else {
        return Err(format!(
            "window `{text}`: expected four numbers x,y,width,height"
        ));
    };
    Ok(Window {
        x,
        y,
        width,
        height,
    })
}

impl Args {
    /// The validated extraction parameters.
    pub fn params(&self) -> ExtractionParams {
        ExtractionParams {
            contrast: self.contrast,
            block: self.block,
            window: self.window,
            consume_gradient: self.consume.unwrap_or(self.contrast.saturating_mul(2)),
            nearest_reach: self.nearest_reach,
        }
    }
}

/// The process: parse, run, map an error to exit code 2.
pub fn main(side: Side) -> std::process::ExitCode {
    protocol::process::keep_freed_memory();
    protocol::process::init_logging();
    protocol::process::exit_code(program(side), run(side, &Args::parse()))
}

fn program(side: Side) -> &'static str {
    match side {
        Side::Left => "l_eye",
        Side::Right => "r_eye",
    }
}

/// Extracts and publishes every frame of `args`.
pub fn run(side: Side, args: &Args) -> Result<()> {
    if args.protocol_version {
        println!("{}", protocol::PROTOCOL_VERSION);
        return Ok(());
    }
    let params = args.params();
    let calibration = match (&args.left_camera, &args.right_camera) {
        (Some(l), Some(r)) => Some(protocol::camera::StereoCalibration::read(l, r)?),
        _ => None,
    };
    // The original image is decoded once (windowed; rectified first when calibrated); each
    // level averages it.
    let options = InputOptions {
        window: if calibration.is_some() {
            None
        } else {
            args.window
        },
        block: 1,
    };
    // The rectification map of the images' size (made for the first frame), and that size.
    let mut map: Option<RectificationMap> = None;
    let threads = protocol::process::threads(args.threads).map_err(anyhow::Error::msg)?;
    let mut levels = args.levels.clone();
    levels.sort_unstable_by(|a, b| b.cmp(a));
    levels.dedup();
    // (A block factor of 0 is refused by the input stage, naming the file.)
    if let Some(bad) = levels
        .iter()
        .find(|&&k| args.block > 0 && (k <= args.block || k % args.block != 0))
    {
        bail!(
            "--levels: {bad} is not a coarser multiple of the block factor {}",
            args.block
        );
    }
    if levels.len() > protocol::MAX_PYRAMID_LEVELS {
        bail!(
            "--levels: {} levels, at most {}",
            levels.len(),
            protocol::MAX_PYRAMID_LEVELS
        );
    }
    let publisher = if args.no_publish {
        None
    } else {
        let node = protocol::ipc::node(program(side)).context("starting iceoryx2")?;
        let service = protocol::services::network(&args.prefix, side);
        let publisher = protocol::ipc::Publisher::new(&node, &service)
            .with_context(|| format!("opening service {service}"))?;
        Some((node, publisher))
    };
    let mut progress = match (&publisher, args.pace) {
        (Some((node, _)), Some(window)) => {
            let service = protocol::services::fusion(&args.prefix);
            Some(
                protocol::ipc::Progress::new(node, &service, window)
                    .with_context(|| format!("following {service}"))?,
            )
        }
        _ => None,
    };
    for (k, path) in args.images.iter().enumerate() {
        let frame = args.first_frame + k as u64;
        // A restarted eye resumes where the fusion is: a frame EYES has fused is neither
        // extracted nor sent again (sent, it would only take room in EYES's buffer).
        if let Some(progress) = &mut progress {
            if progress.passed(frame).context("following EYES")? {
                tracing::info!(frame, "already fused: skipped");
                continue;
            }
        }
        let captured = SystemTime::now()
            .duration_since(UNIX_EPOCH)
            .map_or(0, |d| d.as_nanos() as u64);
        let file = std::fs::File::open(path)
            .with_context(|| format!("{}: cannot open", path.display()))?;
        let mut original = load(std::io::BufReader::new(file), options)
            .with_context(|| format!("{}: cannot use as input", path.display()))?;
        if let Some(calibration) = &calibration {
            let size = original.dimensions();
            let file = args.left_camera.as_deref().expect("calibrated");
            calibration
                .check_size(size.0, size.1, file)
                .with_context(|| format!("{}: cannot rectify", path.display()))?;
            if map.as_ref().is_none_or(|(s, _)| *s != size) {
                map = Some((size, calibration.rectification_map(side, size.0, size.1)));
            }
            let (_, positions) = map.as_ref().expect("made above");
            original = features::rectify::rectify(&original, positions);
            if let Some(window) = args.window {
                let windowed = InputOptions {
                    window: Some(window),
                    block: 1,
                };
                original = features::input::prepare(&original, windowed)
                    .with_context(|| format!("{}: cannot use as input", path.display()))?;
            }
        }
        let averaged = |block: u32| {
            features::input::prepare(
                &original,
                InputOptions {
                    window: None,
                    block,
                },
            )
            .with_context(|| format!("{}: cannot use as input", path.display()))
        };
        let image = if args.block == 1 {
            original.clone()
        } else {
            averaged(args.block)?
        };
        let (start, cpu) = (Instant::now(), protocol::report::cpu_ms());
        let intensity = !args.no_intensity_image;
        // The coarser levels, coarsest first (each from the original, so they need not wait
        // for the finest).
        let pyramid = || -> Result<Vec<protocol::RegionNetwork>> {
            levels
                .iter()
                .map(|&block| {
                    let coarse = averaged(block)?;
                    let level_params = ExtractionParams { block, ..params };
                    let mut level = features::extract(&coarse, side, frame, &level_params).network;
                    if intensity {
                        level.intensity_image = Some(coarse.as_raw().clone());
                    }
                    Ok(level)
                })
                .collect()
        };
        let (mut extraction, pyramid) = if threads > 1 && !levels.is_empty() {
            std::thread::scope(|scope| {
                let coarse = scope.spawn(pyramid);
                let finest = features::extract(&image, side, frame, &params);
                let coarse = coarse
                    .join()
                    .unwrap_or_else(|panic| std::panic::resume_unwind(panic));
                (finest, coarse)
            })
        } else {
            (features::extract(&image, side, frame, &params), pyramid())
        };
        if intensity {
            extraction.network.intensity_image = Some(image.as_raw().clone());
            if args.block > 1 {
                extraction.network.original = Some(protocol::GreyImage {
                    width: original.width(),
                    height: original.height(),
                    pixels: original.as_raw().clone(),
                });
            }
        }
        extraction.network.pyramid = pyramid?;
        let extract_ms = start.elapsed().as_secs_f64() * 1e3;
        let net = &extraction.network;
        // The network must fit one message (protocol::MAX_BODY_LEN): say so before anything
        // is published or written, naming the image and the way out.
        if let Err(protocol::EncodeError::Oversized { len }) = protocol::encoded_len(net) {
            bail!(
                "{}: its network of {} regions needs {len} bytes, above the message limit of \
                 {} bytes: average blocks (--block 2) or take a window (--window)",
                path.display(),
                net.regions.len(),
                protocol::MAX_BODY_LEN
            );
        }
        let points = net
            .regions
            .iter()
            .filter(|r| r.region_type == RegionType::Point)
            .count();
        let mut bytes = 0;
        if let (Some(progress), Some((_, publisher))) = (&mut progress, &publisher) {
            if !progress
                .wait_for_turn(frame, publisher)
                .context("waiting for EYES to fuse")?
            {
                tracing::info!(frame, "stopped before publishing");
                return Ok(());
            }
        }
        if let Some((_, publisher)) = &publisher {
            bytes = publisher
                .publish(net, captured)
                .context("publishing the network")?;
        }
        let report = protocol::report::StageReport::of_frame(
            program(side),
            frame,
            start,
            cpu,
            bytes,
            &[
                ("regions", net.regions.len() as f64),
                ("point_regions", points as f64),
                ("width", net.width as f64),
                ("height", net.height as f64),
            ],
        );
        println!("{}", report.line());
        tracing::info!(
            frame,
            width = net.width,
            height = net.height,
            regions = net.regions.len(),
            points,
            extract_ms = format!("{extract_ms:.2}"),
            bytes,
            "extracted"
        );
        if let Some(out) = &args.out {
            let target =
                PathBuf::from(out.to_string_lossy().replace("{frame}", &frame.to_string()));
            let encoded = protocol::encode_to_vec(net, captured).context("encoding the network")?;
            write_atomically(&target, &encoded)?;
        }
        if let Some(dir) = &args.plots {
            std::fs::create_dir_all(dir)
                .with_context(|| format!("{}: cannot create", dir.display()))?;
            let stem = format!("{}_{frame}", program(side));
            let arrows =
                features::plot::arrows_picture(&image, &extraction.arrows, args.plot_scale);
            let regions =
                features::plot::regions_picture(&extraction.grouping, net, args.plot_scale);
            for (name, picture) in [("arrows", arrows), ("regions", regions)] {
                let target = dir.join(format!("{stem}_{name}.png"));
                let mut encoded = Vec::new();
                picture
                    .write_to(
                        &mut std::io::Cursor::new(&mut encoded),
                        image::ImageFormat::Png,
                    )
                    .context("encoding a picture")?;
                write_atomically(&target, &encoded)?;
            }
        }
    }
    // Holding, this stage no longer paces itself (nor holds EYES's publisher back).
    drop(progress);
    if args.hold {
        if let Some((node, publisher)) = &publisher {
            tracing::info!("holding until SIGINT or SIGTERM");
            while node.wait(Duration::from_millis(100)).is_ok() {
                publisher
                    .update_connections()
                    .context("serving late subscribers")?;
            }
        } else {
            bail!("--hold needs publishing (it contradicts --no-publish)");
        }
    }
    Ok(())
}

/// Writes `bytes` to a temporary name beside `target`, then renames it: a crash never leaves
/// a half-written file.
pub fn write_atomically(target: &Path, bytes: &[u8]) -> Result<()> {
    protocol::process::write_atomically(target, bytes).map_err(anyhow::Error::msg)
}
