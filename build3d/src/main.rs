//! 3-BUILD (thesis I D, chapter IV): subscribes to `stereopsis/fusion`, builds the mold of each
//! frame, publishes its `Mesh` on `stereopsis/mesh` and writes the frame's files atomically.

mod files;

use anyhow::{Context, Result};
use build3d::{BuildParams, OrderRule, Rig, ScopeParams};
use clap::Parser;
use protocol::{ipc, report, services, Fusion};
use std::path::PathBuf;
use std::time::{Duration, Instant};

/// Build the polygonal model of each fused frame (thesis chapter IV).
#[derive(Debug, Parser)]
#[command(version)]
struct Args {
    /// Rig file (TOML: focal_px, baseline_m, optional cx, cy, max_disparity, [pose]) [default:
    /// the nominal rig: focal length = image width, baseline 0.1 m].
    #[arg(long, conflicts_with = "left_camera")]
    rig: Option<PathBuf>,
    /// The left camera's calibration (ROS camera_info YAML or an OpenCV stereo file), as the
    /// eyes were given it: the rig is the rectified pair's, the model in the original left
    /// camera's frame (issue 16). Needs --right-camera.
    #[arg(long, requires = "right_camera", value_name = "YAML")]
    left_camera: Option<PathBuf>,
    /// The right camera's calibration.
    #[arg(long, requires = "left_camera", value_name = "YAML")]
    right_camera: Option<PathBuf>,
    /// The block averaging the eyes applied (their `--block`): the rig file describes the
    /// full-size camera.
    #[arg(long, default_value_t = 1, value_parser = clap::value_parser!(u32).range(1..))]
    block: u32,
    /// Output directory.
    #[arg(long, default_value = "out")]
    out: PathBuf,
    /// Write each frame into its own subdirectory OUT/NNNNNN.
    #[arg(long)]
    per_frame: bool,
    /// Impose order on whole matches (the thesis's filter) instead of boundaries line by line.
    #[arg(long)]
    whole_matches: bool,
    /// Widest gap a match reaches across to a cohesive neighbour, in pixels of the input
    /// images (the fused images' are `--block` times fewer); 0 turns it off.
    #[arg(long, default_value_t = build3d::scope::REACH_INPUT_PX)]
    reach: u32,
    /// The "point is in current plane" tolerance, pixels of disparity.
    #[arg(long, default_value_t = BuildParams::default().plane_tolerance_px)]
    plane_tolerance: f64,
    /// The disparity gradient limit beyond which an outline is cut rather than covered; 0
    /// covers every jump, as the thesis did.
    #[arg(long, default_value_t = BuildParams::default().gradient_limit.unwrap_or(0.0))]
    gradient_limit: f64,
    /// The per-pixel step (issue 14): each pixel's disparity searched again on the input
    /// images at their own size, within a band around its steregion's surface, kept where the
    /// left-right check agrees: on or off (the thesis's mold alone). Needs the images in the
    /// fusion (the eyes send them unless told not to).
    #[arg(long, value_enum, default_value_t = Switch::On)]
    refine: Switch,
    /// How far from a pixel, in pixels of the input images, the surfaces its band may reach
    /// (half the side of a square; 0: its own surface alone, as before session 17), at most
    /// 1024 [default: 16, or a 28th of the images' width where that is more]
    #[arg(long, value_parser = clap::value_parser!(u32).range(0..=1024))]
    band_reach: Option<u32>,
    /// The radius of the box a disparity's cost sums over, in pixels of the input images, at
    /// most 16 [default: 2 (5×5), or a 225th of the images' width where that is more, at most
    /// 16]
    #[arg(long, value_parser = clap::value_parser!(u32).range(0..=16))]
    box_radius: Option<u32>,
    /// The steepest slant of the boxes searched, in pixels of disparity a line, at most 4: each
    /// disparity costs the least of its boxes of slants 0 (square) to this, so that the ground
    /// and floors, whose disparity grows line by line towards the camera, have boxes lying on
    /// them (0: the square box alone)
    #[arg(long, default_value_t = build3d::refine::DEFAULT_SLANT,
          value_parser = clap::value_parser!(u32).range(0..=4))]
    slant: u32,
    /// The spacing of the census window's 7×7 samples, in pixels of the input images, 1 to 32
    /// [default: 1, or the images' width over 450 where that is more]
    #[arg(long, value_parser = clap::value_parser!(u32).range(1..=32))]
    census_stride: Option<u32>,
    /// After the fill, a pixel within this radius of a depth edge whose own surface holds less
    /// than half of its square's weight takes the square's median, weighted by nearness and
    /// likeness of intensity, so that depth edges lie on intensity edges; 0: none; at most 32
    /// [default: 5, or a 90th of the images' width where that is more]
    #[arg(long, value_parser = clap::value_parser!(u32).range(0..=32))]
    median_radius: Option<u32>,
    /// Pixels the per-pixel step leaves without a disparity: none (unknown) or background
    /// (the lower median of the nearest checked pixels west, east, north and south: of a west
    /// and an east one, the farther).
    #[arg(long, value_enum, default_value_t = FillArg::Background)]
    fill: FillArg,
    /// The centre of the per-pixel step's band in each steregion: planes (a robust plane of its
    /// boundary points where one holds, else its polygons) or polygons (the mold's, always).
    #[arg(long, value_enum, default_value_t = SurfaceArg::Planes)]
    surface: SurfaceArg,
    /// Do not render the views of the apparent scene.
    #[arg(long)]
    no_views: bool,
    /// Do not write cloud.ply (a point per pixel with a checked disparity, metres, robot frame,
    /// coloured from the left image).
    #[arg(long)]
    no_cloud: bool,
    /// Stop after this many frames (default: run until SIGINT or SIGTERM).
    #[arg(long)]
    frames: Option<u64>,
    /// Only check the rig file: print what it holds (JSON) and exit.
    #[arg(long, requires = "rig")]
    check_rig: bool,
    /// Prefix of the service names, to run pipelines side by side.
    #[arg(long, default_value = "")]
    prefix: String,
    /// Threads for the per-pixel step [default: the machine's cores]; the output is the same
    /// with any number.
    #[arg(long)]
    threads: Option<usize>,
    /// Print the protocol version this build speaks and exit (the launcher asks each stage
    /// before it starts one).
    #[arg(long, exclusive = true)]
    protocol_version: bool,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
enum SurfaceArg {
    Planes,
    Polygons,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
enum Switch {
    On,
    Off,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
enum FillArg {
    None,
    Background,
}

fn main() -> std::process::ExitCode {
    protocol::process::init_logging();
    protocol::process::exit_code("build3d", run(&Args::parse()))
}

fn run(args: &Args) -> Result<()> {
    if args.protocol_version {
        println!("{}", protocol::PROTOCOL_VERSION);
        return Ok(());
    }
    let rig_file = match &args.rig {
        None => match (&args.left_camera, &args.right_camera) {
            (Some(l), Some(r)) => Some(Rig::from_calibration(
                &protocol::camera::StereoCalibration::read(l, r)?,
            )),
            _ => None,
        },
        Some(path) => {
            let text = std::fs::read_to_string(path)
                .with_context(|| format!("{}: cannot read the rig file", path.display()))?;
            Some(
                Rig::from_toml(&text)
                    .with_context(|| format!("{}: bad rig file", path.display()))?,
            )
        }
    };
    if let (true, Some(rig)) = (args.check_rig, &rig_file) {
        let optional = |v: Option<f64>| v.map_or("null".to_string(), |v| v.to_string());
        println!(
            "{{\"focal_px\":{},\"baseline_m\":{},\"cx\":{},\"cy\":{},\"max_disparity\":{}}}",
            rig.focal_px,
            rig.baseline_m,
            optional(rig.cx),
            optional(rig.cy),
            rig.max_disparity
                .map_or("null".to_string(), |d| d.to_string())
        );
        return Ok(());
    }
    files::check_writable(&args.out)?;
    let threads = protocol::process::threads(args.threads).map_err(anyhow::Error::msg)?;
    let defaults = BuildParams::at_block(args.block);
    let params = BuildParams {
        order: if args.whole_matches {
            OrderRule::WholeMatches
        } else {
            OrderRule::Boundaries
        },
        scope: ScopeParams {
            reach_px: build3d::scope::reach_at_block(args.reach, args.block),
            ..defaults.scope
        },
        plane_tolerance_px: args.plane_tolerance,
        gradient_limit: (args.gradient_limit > 0.0).then_some(args.gradient_limit),
    };
    let node = ipc::node("build3d").context("starting iceoryx2")?;
    let name = services::fusion(&args.prefix);
    let subscriber =
        ipc::Subscriber::new(&node, &name).with_context(|| format!("subscribing to {name}"))?;
    let publisher = ipc::Publisher::new(&node, &services::mesh(&args.prefix))
        .context("opening the mesh service")?;
    let mut built = 0u64;
    let mut last_built: Option<u64> = None;
    // Frames whose fusion arrived malformed (and not since built), and why.
    let mut unbuilt: Vec<(u64, String)> = Vec::new();
    // The per-pixel step's working arrays, kept from frame to frame.
    let mut refiner = build3d::refine::Refiner::default();
    while ipc::wait_for_any(&[&subscriber], Duration::from_millis(200))? {
        // EYES, pacing itself by the meshes, learns how far this stage has come from the
        // history, which only a publisher delivers: idle, it still does.
        publisher
            .update_connections()
            .context("serving late subscribers")?;
        while let Some(bytes) = subscriber.receive_bytes()? {
            let (header, fusion) = match protocol::decode::<Fusion>(&bytes) {
                Ok(received) => received,
                Err(error) => {
                    tracing::warn!(%error, "malformed fusion skipped");
                    // Whose envelope is intact, a frame came that cannot be built: it counts
                    // toward --frames (a bounded run still ends) and fails the run at the end.
                    if let Ok(header) = protocol::decode_header(&bytes) {
                        if unbuilt.iter().all(|&(frame, _)| frame != header.frame) {
                            unbuilt.push((header.frame, error.to_string()));
                        }
                    }
                    continue;
                }
            };
            // A restarted eyes re-sends the frames its publisher history holds.
            if last_built.is_some_and(|last| fusion.frame <= last) {
                tracing::info!(frame = fusion.frame, "already built; skipped");
                continue;
            }
            let (wall, cpu) = (Instant::now(), report::cpu_ms());
            let rig = match &rig_file {
                Some(rig) => rig.block_averaged(args.block),
                None => Rig::nominal(fusion.width),
            };
            if let Err(error) = rig.check_against(fusion.width) {
                let path = args.rig.as_deref().unwrap_or(std::path::Path::new("-"));
                anyhow::bail!("{}: {error}", path.display());
            }
            let camera = rig.camera(fusion.width, fusion.height);
            let model = build3d::build(&fusion, &camera, &params);
            let dir = if args.per_frame {
                args.out.join(format!("{:06}", fusion.frame))
            } else {
                args.out.clone()
            };
            let max_disparity = rig.max_disparity.unwrap_or(fusion.max_disparity);
            // The views of the per-pixel step's surfaces, in the images' own camera.
            let mut surfaces = None;
            let export_cloud = |map: &_, camera: &_, left| {
                (!args.no_cloud).then(|| build3d::export::cloud(map, camera, left))
            };
            let cloud;
            // The camera of the input images, for a map at their size.
            let full_camera = |left: &protocol::GreyImage| {
                let full_rig = match &rig_file {
                    Some(rig) => rig.clone(),
                    None => Rig::nominal(left.width),
                };
                full_rig.camera(left.width, left.height)
            };
            let mut carried_camera = None;
            let (map, map_max) = match (&fusion.images, args.refine) {
                (Some((left, right)), Switch::On) => {
                    let full = max_disparity * fusion.block;
                    let params = build3d::refine::RefineParams {
                        fill: build3d::refine::Fill::None,
                        reach: args.band_reach,
                        box_radius: args.box_radius,
                        census_stride: args.census_stride,
                        slant: args.slant,
                        median_radius: args.median_radius,
                        threads,
                        ..Default::default()
                    };
                    let surface = build3d::surfaces::SurfaceParams {
                        planes: args.surface == SurfaceArg::Planes,
                        ..Default::default()
                    };
                    let centre =
                        build3d::surfaces::band_centre(&model, &camera, fusion.block, &surface);
                    let checked =
                        refiner.refine(&centre, fusion.block, (left, right), full, &params);
                    let full_camera = full_camera(left);
                    // The cloud holds the checked pixels only: a point is evidence, never fill.
                    cloud = export_cloud(&checked, &full_camera, Some(left));
                    surfaces = Some((
                        build3d::refine::surface_model(&checked, &full_camera, 2, fusion.frame),
                        full_camera,
                    ));
                    let refined = match args.fill {
                        FillArg::None => checked,
                        FillArg::Background => {
                            refiner.filled_to_intensity_edges(&checked, left, &params)
                        }
                    };
                    (refined, full)
                }
                _ => {
                    let mold = build3d::disparity::disparity_map(&model, &camera);
                    cloud = export_cloud(&mold, &camera, None);
                    match &fusion.images {
                        // The mold carried to the input images' size, whatever block the
                        // fusion used (issue 14, item 4).
                        Some((left, _)) if fusion.block > 1 => {
                            carried_camera = Some(full_camera(left));
                            let map = build3d::refine::carried(
                                &mold,
                                fusion.block,
                                left.width,
                                left.height,
                            );
                            (map, max_disparity * fusion.block)
                        }
                        _ => (mold, max_disparity),
                    }
                }
            };
            // The camera of the map's pixels: the input images' where the map has their size,
            // else the fused images'.
            let map_camera = match (&surfaces, &carried_camera) {
                (Some((_, c)), _) | (None, Some(c)) => c.to_message(map.width, map.height),
                (None, None) => camera.to_message(map.width, map.height),
            };
            let bytes = publisher
                .publish(
                    &model.to_message(map_camera, Some((map.clone(), map_max))),
                    header.timestamp_ns,
                )
                .context("publishing the mesh")?;
            let (view_model, view_camera, view_max) = match &surfaces {
                Some((m, c)) => (m, c, map_max),
                None => (&model, &camera, max_disparity),
            };
            files::write_frame(
                &dir,
                &model,
                &map,
                (map_max, view_max),
                (!args.no_views).then_some((view_model, view_camera)),
                cloud.as_deref(),
            )?;
            let s = model.stats;
            // From the capture of the frame (the later eye's reading of its image) to its
            // outputs written: the frame's latency through the whole pipeline.
            let now = std::time::SystemTime::now()
                .duration_since(std::time::UNIX_EPOCH)
                .map_or(0, |d| d.as_nanos() as u64);
            // (A message without a capture time has no latency.)
            let latency_ms = match header.timestamp_ns {
                0 => f64::NAN,
                t => now.saturating_sub(t) as f64 / 1e6,
            };
            let mut line = report::StageReport::of_frame(
                "build3d",
                fusion.frame,
                wall,
                cpu,
                bytes,
                &[
                    ("polygons", model.polygons.len() as f64),
                    ("vertices", model.positions.len() as f64),
                    ("matches_kept", s.matches_kept as f64),
                    ("points_in", s.points_in as f64),
                    ("points_kept", s.points_kept as f64),
                    ("welds", s.scope.welds as f64),
                    ("reaches", s.scope.reaches as f64),
                    ("dissolved", s.scope.dissolved as f64),
                ],
            );
            if latency_ms.is_finite() {
                line.counts.insert("latency_ms".into(), latency_ms);
            }
            println!("{}", line.line());
            tracing::info!(frame = fusion.frame, polygons = model.polygons.len(), bytes, dir = %dir.display(), "built");
            built += 1;
            last_built = Some(fusion.frame);
            unbuilt.retain(|&(frame, _)| frame != fusion.frame);
        }
        if args
            .frames
            .is_some_and(|n| built + unbuilt.len() as u64 >= n)
        {
            // Serve the last meshes to a late subscriber before leaving.
            std::thread::sleep(Duration::from_millis(300));
            publisher.update_connections()?;
            break;
        }
    }
    if !unbuilt.is_empty() {
        let why: Vec<String> = unbuilt
            .iter()
            .map(|(frame, error)| format!("frame {frame}: {error}"))
            .collect();
        anyhow::bail!(
            "{} frame(s) not built, their fusion malformed: {}",
            unbuilt.len(),
            why.join("; ")
        );
    }
    Ok(())
}
