//! EYES (thesis I D, chapter III): subscribes to both eyes' networks, pairs them by frame,
//! fuses each pair and publishes the `Fusion` on `stereopsis/fusion`.

/// EYES allocates with mimalloc: a fusion makes many small, short-lived allocations per
/// evaluation, and takes 12 % fewer instructions with it than with the system allocator, 3 %
/// fewer again when blocks are asked aligned only where they must be ([`eyes::heap::Allocator`]).
/// (The other stages keep the system allocator: mimalloc's arenas triple their small
/// footprint.) Without transparent huge pages ([`eyes::heap`]). No output depends on it.
#[global_allocator]
static ALLOCATOR: eyes::heap::Allocator = eyes::heap::Allocator;

use anyhow::{Context, Result};
use clap::Parser;
use eyes::hot_start::{HotStart, Start};
use eyes::pairing::{Pairer, Pairing};
use eyes::{fuse, FusionParams, IntensityComparison, View};
use protocol::{ipc, services, RegionNetwork, Side};
use std::time::{Duration, Instant};

/// A count that must be positive.
fn at_least_one(text: &str) -> Result<usize, String> {
    match text.parse::<usize>() {
        Ok(0) => Err("must be at least 1".into()),
        Ok(n) => Ok(n),
        Err(e) => Err(e.to_string()),
    }
}

/// A hysteresis of breaking: a finite number, at least 0.
fn hysteresis(text: &str) -> Result<f64, String> {
    match text.parse::<f64>() {
        Ok(h) if h.is_finite() && h >= 0.0 => Ok(h),
        Ok(_) => Err("must be a finite number, at least 0".into()),
        Err(e) => Err(e.to_string()),
    }
}

/// A share of a match: above 0, at most 1.
fn share(text: &str) -> Result<f64, String> {
    match text.parse::<f64>() {
        Ok(s) if s > 0.0 && s <= 1.0 => Ok(s),
        Ok(_) => Err("must be above 0 and at most 1".into()),
        Err(e) => Err(e.to_string()),
    }
}

fn fraction(text: &str) -> Result<f64, String> {
    match text.parse::<f64>() {
        Ok(s) if (0.0..=1.0).contains(&s) => Ok(s),
        Ok(_) => Err("must be from 0 to 1".into()),
        Err(e) => Err(e.to_string()),
    }
}

/// Fuse the left and right region networks of each frame (thesis chapter III).
#[derive(Debug, Parser)]
#[command(version)]
struct Args {
    /// Largest disparity fused, at least 1 [default: a quarter of the image width].
    #[arg(long, value_parser = clap::value_parser!(u32).range(1..))]
    max_disparity: Option<u32>,
    /// How INT_DIF compares intensities: line by line over the fusible groups at the regions'
    /// mean intensities (the thesis's "best way"), area to area (its implementation), or by
    /// correlating the pixels' own intensities and west-to-east trends line by line (needs the
    /// eyes' intensity images; without them it is line by line).
    #[arg(long, value_enum, default_value_t = Intensity::LineByLine)]
    intensity: Intensity,
    /// The intermatch disparity smoothness test (III D, contextual): true or false.
    #[arg(long, default_value_t = eyes::DEFAULT_SMOOTHNESS, action = clap::ArgAction::Set)]
    smoothness: bool,
    /// Photometric evidence in local doubt (issue 13): census signatures of the fusible lines
    /// compared pixel by pixel along each line's stretch (needs the eyes' intensity images):
    /// true or false.
    #[arg(long, default_value_t = eyes::DEFAULT_PHOTOMETRIC, action = clap::ArgAction::Set)]
    photometric: bool,
    /// Sub-pixel fused points (issue 13): each point's disparity located again on the
    /// intensity images to a fraction of a pixel: true or false.
    #[arg(long, default_value_t = true, action = clap::ArgAction::Set)]
    subpixel: bool,
    /// Growth carries, from a match to the match it grows into, which expansions could not
    /// lower its local doubt (issue 13, an approximation beyond the thesis; faster, a little
    /// less accurate): true or false.
    #[arg(long, default_value_t = eyes::DEFAULT_CARRIED_GROWTH, action = clap::ArgAction::Set)]
    carried_growth: bool,
    /// Growth estimates the expansions its last step did not touch and evaluates only the
    /// touched ones and those estimated best (issue 13, an approximation beyond the thesis):
    /// true or false.
    #[arg(long, default_value_t = eyes::DEFAULT_LAZY_GROWTH, action = clap::ArgAction::Set)]
    lazy_growth: bool,
    /// Hysteresis of breaking (issue 13, beyond the thesis; 0 for its process): a change must
    /// beat a match it breaks by this much per time beyond the eighth
    /// (`eyes::control::FREE_RELEASES`) that a part of that match was freed before, so that a
    /// fusion cannot change its mind back and forth for ever.
    #[arg(long, default_value_t = eyes::DEFAULT_HYSTERESIS, value_parser = hysteresis)]
    hysteresis: f64,
    /// The largest share of a match that may be exclusively virtual, seen in one image only
    /// (issue 13, beyond the thesis; 1 for its process): a hypothesis more occluded than that
    /// is impossible. Above 0, at most 1.
    #[arg(long, default_value_t = eyes::DEFAULT_MOST_OCCLUDED, value_parser = share)]
    most_occluded: f64,
    /// The share of a change's fused boundary points that may cross (be out of west-to-east
    /// order with) alive matches without the change having to break them; 3-BUILD dissolves
    /// what disorder is left (issue 13; 1 for the thesis's process, which imposes no order
    /// during fusion). From 0 to 1.
    #[arg(long, default_value_t = eyes::DEFAULT_TOLERATED_DISORDER, value_parser = fraction)]
    tolerated_disorder: f64,
    /// After a change, the match finder goes on down the unfused list instead of starting again
    /// at its front (issue 15, beyond the thesis: `FusionParams::resume_scan`): `auto` (on for
    /// a stream of frames, that is unless `--frames 1`), `on`, or `off` (the thesis's scan).
    #[arg(long, value_enum, default_value_t = Scan::Auto)]
    resume_scan: Scan,
    /// Coarse-to-fine fusion (when the eyes send coarser levels, `l_eye --levels`): the
    /// disparity window added to each side of a region's known range, in pixels of each
    /// finer level.
    #[arg(long, default_value_t = eyes::coarse_to_fine::DEFAULT_WINDOW)]
    prior_window: u32,
    /// Stereo movies (issue 15): fuse each frame from an earlier frame's fusion (`--hot-lag`),
    /// at the finest level alone, with a full coarse-to-fine fusion every `--refresh` frames
    /// and whenever too little of the inheritance is confirmed: on or off.
    #[arg(long, value_enum, default_value_t = OnOff::On)]
    hot_start: OnOff,
    /// With the hot start, a full fusion every this many frames.
    #[arg(long, default_value_t = eyes::hot_start::DEFAULT_REFRESH, value_parser = clap::value_parser!(u32).range(1..))]
    refresh: u32,
    /// With the hot start, the least share of what a frame inherits that must fit the new
    /// pair (textured pixels whose census finds a match at an inherited disparity, over the
    /// same share on the pair the inheritance came from); below it the frame is fused from
    /// nothing (a scene cut).
    #[arg(long, default_value_t = eyes::hot_start::DEFAULT_CONFIRM)]
    confirm: f64,
    /// With the hot start, the motion between frames the inheritance allows, in pixels of the
    /// finest level: added to each side of what a region inherits, and spread over the pixels
    /// within it; at most 32.
    #[arg(long, default_value_t = eyes::coarse_to_fine::DEFAULT_WINDOW, value_parser = clap::value_parser!(u32).range(0..=32))]
    hot_window: u32,
    /// With the hot start, frame k inherits frame k − LAG's fusion: LAG chains of frames, one
    /// frame of each fused at once, each on its share of `--threads` (the result is the same
    /// however many at once).
    #[arg(long, default_value_t = eyes::hot_start::DEFAULT_LAG, value_parser = clap::value_parser!(u64).range(1..=8))]
    hot_lag: u64,
    /// Threads the fusion's evaluations are made on [default: the machine's cores]; the fusion
    /// is the same with any number.
    #[arg(long)]
    threads: Option<usize>,
    /// Seed of the random choice made when every unfused region is postponed.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Frames a network may wait for its partner before it is dropped.
    #[arg(long, default_value_t = ipc::BUFFER + 1, value_parser = at_least_one)]
    pairing_capacity: usize,
    /// Stop after fusing this many frames (default: run until SIGINT or SIGTERM).
    #[arg(long)]
    frames: Option<u64>,
    /// Write the thesis's fusion plot of each frame into this directory.
    #[arg(long, value_name = "DIR")]
    plots: Option<std::path::PathBuf>,
    /// Also plot the fusion as it stood after these numbers of changes, e.g. 10,50,200.
    #[arg(long, value_delimiter = ',')]
    plot_steps: Vec<u64>,
    /// Screen pixels per image pixel in the plots.
    #[arg(long, default_value_t = 4, value_parser = clap::value_parser!(u32).range(1..))]
    plot_scale: u32,
    /// Prefix of the service names, to run pipelines side by side.
    #[arg(long, default_value = "")]
    prefix: String,
    /// Publish the fusion of frame n only once 3-BUILD has published the mesh of frame n − W
    /// (issue 17: a restarted 3-BUILD then finds every frame it had not finished in this
    /// stage's history; the launcher gives 7). Default: no pacing.
    #[arg(long, value_name = "W")]
    pace: Option<u64>,
    /// Print the protocol version this build speaks and exit (the launcher asks each stage
    /// before it starts one).
    #[arg(long, exclusive = true)]
    protocol_version: bool,
}

/// A switch.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
enum OnOff {
    On,
    Off,
}

/// The values of `--resume-scan`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
enum Scan {
    Auto,
    On,
    Off,
}

/// The values of `--intensity`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
enum Intensity {
    LineByLine,
    AreaToArea,
    Correlation,
}

fn main() -> std::process::ExitCode {
    eyes::heap::without_huge_pages();
    protocol::process::init_logging();
    protocol::process::exit_code("eyes", run(&Args::parse()))
}

fn run(args: &Args) -> Result<()> {
    if args.protocol_version {
        println!("{}", protocol::PROTOCOL_VERSION);
        return Ok(());
    }
    let threads = protocol::process::threads(args.threads).map_err(anyhow::Error::msg)?;
    eyes::pool::set_threads(threads);
    let node = ipc::node("eyes").context("starting iceoryx2")?;
    let subscribe = |side| {
        let name = services::network(&args.prefix, side);
        ipc::Subscriber::new(&node, &name).with_context(|| format!("subscribing to {name}"))
    };
    let (left, right) = (subscribe(Side::Left)?, subscribe(Side::Right)?);
    let publisher = ipc::Publisher::new(&node, &services::fusion(&args.prefix))
        .context("opening the fusion service")?;
    let mut progress = match args.pace {
        Some(window) => {
            let name = services::mesh(&args.prefix);
            Some(
                ipc::Progress::new(&node, &name, window)
                    .with_context(|| format!("following {name}"))?,
            )
        }
        None => None,
    };
    if !(0.0..=1.0).contains(&args.confirm) {
        anyhow::bail!("--confirm {}: a share, from 0 to 1", args.confirm);
    }
    let refresh = if args.hot_start == OnOff::On {
        args.refresh
    } else {
        0
    };
    let mut hot = HotStart::new(refresh, args.confirm, args.hot_window, args.hot_lag);
    let mut pairer = Pairer::new(args.pairing_capacity);
    let mut fused = 0u64;
    // Pairs ready to fuse, in frame order; at most `--hot-lag` of them, of as many chains.
    let mut ready: Vec<Ready> = Vec::new();
    let mut captured = std::collections::BTreeMap::<u64, u64>::new();
    while ipc::wait_for_any(&[&left, &right], Duration::from_millis(200))? {
        // A stage that paces itself by this one and has just (re)started learns how far it
        // has come from the history, which only a publisher delivers: idle, it still does.
        publisher.update_connections()?;
        // One network from each side in turn, so that a side running ahead cannot push its
        // partner's frames out of the pairer.
        let mut any = true;
        while any {
            any = false;
            for subscriber in [&left, &right] {
                let Some(received) = subscriber.receive::<RegionNetwork>()? else {
                    continue;
                };
                any = true;
                let network = match received {
                    Ok((header, network, _)) => {
                        // The fusion carries the capture time of its frame (the later side's).
                        let t = captured.entry(network.frame).or_insert(0);
                        *t = (*t).max(header.timestamp_ns);
                        while captured.len() > 4 * ipc::BUFFER {
                            captured.pop_first();
                        }
                        network
                    }
                    Err(error) => {
                        tracing::warn!(%error, "malformed network skipped");
                        continue;
                    }
                };
                for event in pairer.offer(network) {
                    match event {
                        Pairing::Dropped {
                            frame,
                            side,
                            reason,
                        } => tracing::warn!(frame, ?side, reason, "network dropped"),
                        Pairing::Paired { frame, left, right } => {
                            // A restarted EYES resumes where 3-BUILD is: a frame it has
                            // built (from the fusion of the EYES before) is not fused again.
                            if let Some(progress) = &mut progress {
                                if progress.passed(frame)? {
                                    tracing::info!(frame, "already built: skipped");
                                    continue;
                                }
                            }
                            let timestamp = captured.get(&frame).copied().unwrap_or(0);
                            captured.retain(|&f, _| f > frame);
                            // (Frames of one chain are fused one after the other.)
                            let chain = |f: u64| f % hot.lag;
                            if ready.iter().any(|r| chain(r.0) == chain(frame)) {
                                let group = std::mem::take(&mut ready);
                                fused += group.len() as u64;
                                let out = (&publisher, &mut progress);
                                if !fuse_and_publish(args, out, group, &mut hot)? {
                                    return Ok(());
                                }
                            }
                            ready.push((frame, timestamp, left, right));
                        }
                    }
                }
                // A group as soon as it is full (`--hot-lag` frames, of as many chains).
                if ready.len() as u64 >= hot.lag {
                    let group = std::mem::take(&mut ready);
                    fused += group.len() as u64;
                    if !fuse_and_publish(args, (&publisher, &mut progress), group, &mut hot)? {
                        return Ok(());
                    }
                }
            }
        }
        // Nothing more to receive for now: what is ready goes as it is.
        if !ready.is_empty() {
            let group = std::mem::take(&mut ready);
            fused += group.len() as u64;
            if !fuse_and_publish(args, (&publisher, &mut progress), group, &mut hot)? {
                return Ok(());
            }
        }
        if args.frames.is_some_and(|n| fused >= n) {
            // Serve the last frames to a late subscriber before leaving.
            std::thread::sleep(Duration::from_millis(300));
            publisher.update_connections()?;
            break;
        }
    }
    Ok(())
}

/// A frame fused, to publish.
struct Fused {
    frame: u64,
    timestamp_ns: u64,
    message: protocol::Fusion,
    fusion: eyes::Fusion,
    begun: Start,
    failed: bool,
    /// What the frame leaves its chain's next frame (none when its fusion failed or the hot
    /// start is off).
    inheritance: Option<(eyes::prior::Prior, Option<f64>)>,
    start: Instant,
    cpu: f64,
    ms: f64,
}

/// Fuses the frames of `group` (each of its own chain of the hot start), at once when there
/// are several, each fusion then on its share of the threads; then publishes them in order.
/// False when stopped before publishing all.
fn fuse_and_publish(
    args: &Args,
    (publisher, progress): (&ipc::Publisher, &mut Option<ipc::Progress>),
    group: Vec<Ready>,
    hot: &mut HotStart,
) -> Result<bool> {
    let hot_now = &*hot;
    let threads = eyes::pool::threads();
    let fused: Vec<Result<Fused>> = if group.len() > 1 && threads > 1 {
        let threads = (threads / group.len()).max(1);
        std::thread::scope(|scope| {
            let workers: Vec<_> = group
                .iter()
                .map(|ready| {
                    scope.spawn(move || {
                        eyes::pool::with_threads(threads, || fuse_one(args, ready, hot_now))
                    })
                })
                .collect();
            workers
                .into_iter()
                .map(|w| {
                    w.join()
                        .unwrap_or_else(|panic| std::panic::resume_unwind(panic))
                })
                .collect()
        })
    } else {
        group
            .iter()
            .map(|ready| fuse_one(args, ready, hot_now))
            .collect()
    };
    for fused in fused {
        if !publish_one((publisher, progress), fused?, hot)? {
            return Ok(false);
        }
    }
    Ok(true)
}

/// A pair of networks ready to fuse, with its frame's capture time.
type Ready = (u64, u64, Box<RegionNetwork>, Box<RegionNetwork>);

/// Fuses one frame (reading the hot start only, so that frames of different chains may be fused
/// at once) and builds its message.
fn fuse_one(
    args: &Args,
    (frame, timestamp_ns, left, right): &Ready,
    hot: &HotStart,
) -> Result<Fused> {
    let (frame, timestamp_ns) = (*frame, *timestamp_ns);
    let (left, right) = (&**left, &**right);
    let _span = tracing::info_span!("fuse", frame).entered();
    let max_disparity = args.max_disparity.unwrap_or(left.width / 4);
    let intensity = match args.intensity {
        Intensity::LineByLine => IntensityComparison::LineByLine,
        Intensity::AreaToArea => IntensityComparison::AreaToArea,
        Intensity::Correlation => IntensityComparison::Correlation,
    };
    let (start, cpu) = (Instant::now(), protocol::report::cpu_ms());
    let (lv, rv) = (View::new(left), View::new(right));
    let params = FusionParams {
        max_disparity,
        seed: args.seed,
        intensity,
        smoothness: args.smoothness,
        photometric: args.photometric,
        carried_growth: args.carried_growth,
        lazy_growth: args.lazy_growth,
        hysteresis: args.hysteresis,
        most_occluded: args.most_occluded,
        tolerated_disorder: args.tolerated_disorder,
        resume_scan: match args.resume_scan {
            Scan::On => true,
            Scan::Off => false,
            Scan::Auto => args.frames != Some(1),
        },
        stop_after: None,
    };
    let (fusion, begun) = fuse_frame(args, frame, (&lv, &rv), params, hot);
    let (fusion, failed) = match fusion {
        Ok(fusion) => (fusion, false),
        // The progress guard tripped (a violation of the breakable condition): the frame goes
        // on with nothing fused, so that 3-BUILD still answers it ("unknown" everywhere)
        // instead of the frame vanishing; the report counts it as failed.
        Err(error) => {
            tracing::error!(frame, %error, "fusion failed; the frame goes on with nothing fused");
            let all = |n: &RegionNetwork| (0..n.regions.len() as u32).collect();
            let fusion = eyes::Fusion {
                steregions: Vec::new(),
                unfused_left: all(left),
                unfused_right: all(right),
                stats: Default::default(),
            };
            (fusion, true)
        }
    };
    let inheritance = (!failed && hot.refresh > 0).then(|| hot.inheritance(&fusion, &lv, &rv));
    let ms = start.elapsed().as_secs_f64() * 1e3;
    let mut message = fusion.to_message(frame, left.width, left.height, max_disparity);
    if args.subpixel {
        message.subpixel = eyes::subpixel::refine(&message.points, &lv, &rv, max_disparity);
    }
    // The images at their own size, for 3-BUILD's per-pixel step (issue 14).
    let full = |n: &RegionNetwork| {
        eyes::subpixel::Image::full_size_of(n).map(|i| protocol::GreyImage {
            width: i.width,
            height: i.height,
            pixels: i.pixels.to_vec(),
        })
    };
    if let (Some(l), Some(r)) = (full(left), full(right)) {
        if (l.width, l.height) == (r.width, r.height) {
            message.block = left.params.block.max(1);
            message.images = Some((l, r));
        }
    }
    if let Some(dir) = &args.plots {
        plot(args, dir, frame, (&lv, &rv), &fusion, params)?;
    }
    Ok(Fused {
        frame,
        timestamp_ns,
        message,
        fusion,
        begun,
        failed,
        inheritance,
        start,
        cpu,
        ms,
    })
}

/// The thesis's fusion plot of a frame, and part-way plots as `--plot-steps` asks.
fn plot(
    args: &Args,
    dir: &std::path::Path,
    frame: u64,
    (lv, rv): (&View, &View),
    fusion: &eyes::Fusion,
    params: FusionParams,
) -> Result<()> {
    std::fs::create_dir_all(dir).with_context(|| format!("{}: cannot create", dir.display()))?;
    let mut steps: Vec<Option<u64>> = args.plot_steps.iter().map(|&n| Some(n)).collect();
    steps.push(None);
    for step in steps {
        let name = match step {
            Some(n) => format!("fusion_{frame}_step{n}.png"),
            None => format!("fusion_{frame}.png"),
        };
        let picture = match step {
            None => eyes::plot::fusion_picture(lv, rv, fusion, args.plot_scale),
            Some(n) => {
                // Part-way, at the finest level alone.
                let params = FusionParams {
                    stop_after: Some(n),
                    ..params
                };
                let partial = fuse(lv, rv, params).context("fusing")?;
                eyes::plot::fusion_picture(lv, rv, &partial, args.plot_scale)
            }
        };
        let mut encoded = Vec::new();
        picture
            .write_to(
                &mut std::io::Cursor::new(&mut encoded),
                image::ImageFormat::Png,
            )
            .context("encoding a plot")?;
        protocol::process::write_atomically(&dir.join(&name), &encoded)
            .map_err(anyhow::Error::msg)?;
    }
    Ok(())
}

/// Hands a fused frame's inheritance to the hot start and publishes its message (once 3-BUILD
/// is far enough, when paced); false when stopped before publishing.
fn publish_one(
    (publisher, progress): (&ipc::Publisher, &mut Option<ipc::Progress>),
    fused: Fused,
    hot: &mut HotStart,
) -> Result<bool> {
    let (frame, fusion, begun) = (fused.frame, &fused.fusion, fused.begun);
    match fused.inheritance {
        Some(inheritance) => hot.remember(frame, inheritance, !matches!(begun, Start::Hot { .. })),
        None => hot.forget(frame),
    }
    if let Some(progress) = progress {
        if !progress
            .wait_for_turn(frame, publisher)
            .context("waiting for 3-BUILD to build")?
        {
            tracing::info!(frame, "stopped before publishing");
            return Ok(false);
        }
    }
    let bytes = publisher
        .publish(&fused.message, fused.timestamp_ns)
        .context("publishing the fusion")?;
    let s = fusion.stats;
    let doubts: Vec<f64> = fusion.steregions.iter().map(|m| m.total_doubt).collect();
    let mean_doubt = doubts.iter().sum::<f64>() / doubts.len().max(1) as f64;
    let mut report = protocol::report::StageReport::of_frame(
        "eyes",
        frame,
        fused.start,
        fused.cpu,
        bytes,
        &[
            ("matches", fusion.steregions.len() as f64),
            ("unfused_left", fusion.unfused_left.len() as f64),
            ("unfused_right", fusion.unfused_right.len() as f64),
            ("evaluations", s.evaluations as f64),
            ("evaluations_remembered", s.remembered as f64),
            ("made", s.made as f64),
            ("broken", s.broken as f64),
            ("grown", s.grown as f64),
            ("random_choices", s.random_choices as f64),
            ("failed", fused.failed as u8 as f64),
            ("hot_start", matches!(begun, Start::Hot { .. }) as u8 as f64),
            ("scene_cut", matches!(begun, Start::Cut { .. }) as u8 as f64),
            ("mean_total_doubt", mean_doubt),
            (
                "max_total_doubt",
                doubts.iter().copied().fold(0.0, f64::max),
            ),
        ],
    );
    // Only a frame that started hot has a share of confirmed pixels.
    if let Start::Hot { confirmed } | Start::Cut { confirmed } = begun {
        report.counts.insert("confirmed".into(), confirmed);
    }
    println!("{}", report.line());
    tracing::info!(
        frame,
        steregions = fusion.steregions.len(),
        evaluations = s.evaluations,
        made = s.made,
        broken = s.broken,
        grown = s.grown,
        start = begun.name(),
        fuse_ms = format!("{:.1}", fused.ms),
        bytes,
        "fused"
    );
    Ok(true)
}

/// Fuses one frame: hot from the previous frame's fusion where [`HotStart`] allows, else (and
/// after a scene cut) from nothing, coarse to fine (issue 13) where both eyes sent the same
/// pyramid of coarser levels.
fn fuse_frame(
    args: &Args,
    frame: u64,
    (lv, rv): (&View, &View),
    params: FusionParams,
    hot: &HotStart,
) -> (Result<eyes::Fusion, eyes::FusionError>, Start) {
    let (mut start, prior) = hot.start(frame, lv, rv);
    if let Some(prior) = prior {
        match eyes::fuse_with_prior(lv, rv, params, Some(prior)) {
            Ok(fusion) => return (Ok(fusion), start),
            Err(error) => {
                tracing::warn!(frame, %error, "hot fusion failed: fused from nothing");
                start = Start::Cut { confirmed: 0.0 };
            }
        }
    } else if let Start::Cut { confirmed } = start {
        tracing::info!(frame, confirmed, "too little confirmed: fused from nothing");
    }
    let (left, right) = (lv.network, rv.network);
    let blocks = |n: &RegionNetwork| n.pyramid.iter().map(|l| l.params.block).collect::<Vec<_>>();
    if left.pyramid.is_empty() || blocks(left) != blocks(right) {
        if blocks(left) != blocks(right) {
            tracing::warn!(
                frame,
                "the eyes' pyramids differ; fusing the finest level alone"
            );
        }
        return (fuse(lv, rv, params), start);
    }
    let views: Vec<(View, View)> = left
        .pyramid
        .iter()
        .zip(&right.pyramid)
        .map(|(l, r)| (View::new(l), View::new(r)))
        .collect();
    let mut levels: Vec<(&View, &View)> = views.iter().map(|(l, r)| (l, r)).collect();
    levels.push((lv, rv));
    let fusion = eyes::coarse_to_fine::fuse_levels(&levels, params, args.prior_window, None);
    (fusion, start)
}
