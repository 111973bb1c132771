//! The `pitchvision` command line. Each subcommand parses its inputs, calls the
//! core, and writes results; errors name the file or field at fault.

use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::Instant;

use anyhow::Context;
use clap::{Args, Parser, Subcommand};
use pitchvision_core::obstacle::distance::UNITS_PER_PX;
use pitchvision_core::obstacle::field_colour::GreenSource;
use pitchvision_core::obstacle::hsv::{green_mask, GreenThresholds};
use pitchvision_core::obstacle::{ObstacleConfig, Stage};
use pitchvision_core::ChannelOrder;
use pitchvision_core::{
    CameraGeometry, CameraModel, CameraPose, HorizonCrossing, Image, ScaleGridConfig,
};

use crate::calibrate;
use crate::camera_info::load_camera;
use crate::capture::{open_source, CaptureSettings};
use crate::detector::{Detector, DetectorConfig, DEFAULT_CONTAINMENT};
use crate::image_file::{load_rgb, save_grey, save_rgb_image, RgbImage};
use crate::maps::ScaleMaps;
use crate::obstacle_config::load_detector_config;
use crate::obstacles::{HostObstacles, ObstacleRunner};
use crate::pose_file::load_pose;
use crate::report::{GreenJson, ObstaclesJson};
use crate::run::udp_pose::PoseStream;
use crate::run::{self, Emit, PoseSource, RunOptions};
use crate::synth::{self, run_synth, SynthOptions};
use crate::{npy, overlay};

/// pitchvision: geometry-aware vision for humanoid soccer robots.
#[derive(Debug, Parser)]
#[command(name = "pitchvision", version, about)]
pub struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Debug, Subcommand)]
enum Command {
    /// Compute the scale map S (px/m) and optionally the line-width map L (px)
    /// of a camera pose, as float32 .npy (NaN above the horizon).
    #[command(allow_negative_numbers = true)]
    ScaleMap(ScaleMapArgs),
    /// Detect obstacles in one frame with the classical pipeline and print the
    /// obstacle points and the free-space summary.
    #[command(allow_negative_numbers = true)]
    Obstacles(ObstaclesArgs),
    /// Time the obstacle pipeline per stage on one frame (median, single thread).
    #[command(allow_negative_numbers = true)]
    Bench(BenchArgs),
    /// Render synthetic RoboCup frames with exact ground truth (PNG, JSON
    /// sidecars, YOLO labels, COCO annotations, per-pixel class images).
    #[command(allow_negative_numbers = true)]
    Synth(SynthArgs),
    /// Detect balls, goal posts and robots with an ONNX model (RGB or RGB-S)
    /// and place them on the field.
    #[command(allow_negative_numbers = true)]
    Detect(DetectArgs),
    /// Run the pipeline on a frame source: one JSON line per frame, overlays
    /// every Nth frame, a summary on exit (also on SIGINT/SIGTERM).
    #[command(allow_negative_numbers = true)]
    Run(RunArgs),
    /// Score a detector on a labelled dataset (`pitchvision synth` layout):
    /// darknet AP at IoU 0.5…0.9 and COCO mAP@[.5:.95].
    #[command(allow_negative_numbers = true)]
    Eval(EvalArgs),
    /// Write fixed green thresholds for a venue from sample frames (the
    /// median of each frame's estimated field colour) and print how much of
    /// each frame's ground they call green.
    #[command(allow_negative_numbers = true)]
    Calibrate(CalibrateArgs),
    /// A team's own labelled frames: check them, write their S planes.
    Dataset(crate::dataset::DatasetArgs),
}

#[derive(Debug, Args)]
struct EvalArgs {
    /// The ONNX model to run over the split.
    #[arg(long, required_unless_present = "predictions")]
    model: Option<PathBuf>,
    /// Score these COCO-format results instead of running a model.
    #[arg(long, conflicts_with = "model")]
    predictions: Option<PathBuf>,
    /// Dataset directory with coco_SPLIT.json, images/ and meta/ (or the
    /// frames with their sidecars beside them, and --coco).
    #[arg(long)]
    dataset: PathBuf,
    /// Ground truth in COCO form, `file_name` relative to --dataset (default:
    /// DIR/coco_SPLIT.json). Frames without a pose evaluate RGB models only.
    #[arg(long)]
    coco: Option<PathBuf>,
    /// Split to score.
    #[arg(long, default_value = "test")]
    split: String,
    /// Lowest score kept (darknet's map uses 0.005).
    #[arg(long, default_value_t = 0.005)]
    confidence: f32,
    /// NMS: drop a box when more than this share of it lies inside a
    /// stronger box of its class. Off (1) by default, as in darknet's map;
    /// 0.8 scores the NMS of `detect` and `run`.
    #[arg(long, default_value_t = 1.0)]
    containment: f32,
    #[command(flatten)]
    pose_error: crate::eval::pose_error::PoseErrorArgs,
    /// Write the detections in COCO results format.
    #[arg(long)]
    predictions_out: Option<PathBuf>,
    /// Write precision–recall curves (pr_iou50.png … pr_iou90.png) here.
    #[arg(long)]
    plots: Option<PathBuf>,
    /// ONNX Runtime threads (default: the machine's cores).
    #[arg(long)]
    threads: Option<usize>,
    /// Print one JSON object instead of the table.
    #[arg(long)]
    json: bool,
}

#[derive(Debug, Args)]
struct RunArgs {
    /// `dir:PATH` (or a directory): replay of PNG/JPEG frames with sidecars;
    /// `v4l2:/dev/videoN` (feature `v4l2`); `aravis:CAMERA_ID` (feature `aravis`).
    #[arg(long)]
    source: String,
    /// `sidecar` (each frame's camera from its JSON), or a ROS camera_info file.
    #[arg(long, default_value = "sidecar")]
    camera: String,
    /// `sidecar` (each frame's JSON), `udp:HOST:PORT` (the live pose stream),
    /// or a POSE.json used for every frame.
    #[arg(long, default_value = "sidecar")]
    pose_source: String,
    /// With a UDP pose stream: largest frame–pose time difference, ms.
    #[arg(long, default_value_t = 20.0)]
    max_pose_skew_ms: f64,
    /// ONNX detector to run as well.
    #[arg(long)]
    model: Option<PathBuf>,
    /// Settings file: the obstacle detector's keys (DETECTOR.toml) and a
    /// `[capture]` table for live cameras.
    #[arg(long)]
    config: Option<PathBuf>,
    /// Output directory: frames.jsonl, overlays/, summary.json (default: JSON lines on stdout).
    #[arg(long)]
    out: Option<PathBuf>,
    /// Where the JSON lines go: `-` (stdout), `udp:HOST:PORT` (one datagram
    /// each) or a file (default: OUT/frames.jsonl, or stdout without --out).
    #[arg(long)]
    emit: Option<String>,
    /// Write an overlay every N processed frames (0: never).
    #[arg(long, default_value_t = 10)]
    overlay_every: u32,
    /// Threads of the obstacle detector's pixel stages (strips of rows;
    /// the same result on any number).
    #[arg(long, default_value_t = 1)]
    threads: usize,
    /// Stop after N frames (0: at the end of the source).
    #[arg(long, default_value_t = 0)]
    max_frames: u64,
}

#[derive(Debug, Args)]
struct DetectArgs {
    /// The frame, PNG or JPEG.
    frame: PathBuf,
    /// The ONNX model (pitchvision metadata contract).
    #[arg(long)]
    model: PathBuf,
    /// ROS camera_info YAML file (or a frame sidecar).
    #[arg(long)]
    camera: PathBuf,
    /// POSE.json of the frame (or a frame sidecar).
    #[arg(long)]
    pose: PathBuf,
    /// Minimum score.
    #[arg(long, default_value_t = 0.25)]
    confidence: f32,
    /// NMS: drop a box when more than this share of it lies inside a
    /// stronger box of its class (1 turns the rule off).
    #[arg(long, default_value_t = DEFAULT_CONTAINMENT)]
    containment: f32,
    /// ONNX Runtime threads (default: the machine's cores).
    #[arg(long)]
    threads: Option<usize>,
    /// Print one JSON object instead of text.
    #[arg(long)]
    json: bool,
    /// Write the frame with its detections drawn (PNG).
    #[arg(long)]
    overlay: Option<PathBuf>,
}

#[derive(Debug, Args)]
struct SynthArgs {
    /// Output directory.
    #[arg(long)]
    out: PathBuf,
    /// Frames to render.
    #[arg(long)]
    count: u32,
    /// Seed: the same seed and version give byte-identical files.
    #[arg(long)]
    seed: u64,
    /// Output size WxH (the camera's intrinsics are scaled to it).
    #[arg(long, value_parser = parse_size)]
    size: Option<(u32, u32)>,
    /// ROS camera_info file (default: the league's head camera: for KidSize
    /// the bundled Blackfly wide-angle camera, for SPL a NAO head camera's
    /// 640x480 frame letterboxed to 416x320, fixtures/cameras/nao_416x320.yaml).
    #[arg(long)]
    camera: Option<PathBuf>,
    /// Dataset split the frames belong to.
    #[arg(long, default_value = "train")]
    split: String,
    /// Samples per pixel along each axis (anti-aliasing), 1 to 4.
    #[arg(long, default_value_t = 2)]
    supersample: u32,
    /// Render threads (default: all cores).
    #[arg(long)]
    threads: Option<usize>,
    /// Also write each frame's S channel as the detector computes it for a
    /// network input of the frame's size (`images/SPLIT/NAME.s.npy`, float32).
    #[arg(long)]
    s_channel: bool,
    /// Unlabelled distractor balls a frame holds at most, 0 to 2 (other
    /// sizes than the ball's; 0 for the paper's setting of one ball). The
    /// other objects of each frame are the same for any value.
    #[arg(long, default_value_t = 2, value_parser = clap::value_parser!(u32).range(0..=2))]
    distractors: u32,
    /// Domain randomisation of the look: colour casts, tone curves, hard
    /// sunlight, exposure, defocus, chroma noise, coarser sensors, stream
    /// compression, each on a share of frames (docs/training.md); the scenes
    /// are the same without it.
    #[arg(long)]
    randomise: bool,
    /// The league: its ball, goals, markings, robots and head cameras.
    #[arg(long, default_value = "kidsize", value_parser = parse_league)]
    league: crate::synth::scene::League,
}

fn parse_league(text: &str) -> Result<crate::synth::scene::League, String> {
    use crate::synth::scene::League;
    match text {
        "kidsize" => Ok(League::KidSize),
        "spl" => Ok(League::Spl),
        other => Err(format!("{other:?} is not a league: kidsize or spl")),
    }
}

/// A `WxH` size argument, 16 to 8192 pixels each way.
pub(crate) fn parse_size(text: &str) -> Result<(u32, u32), String> {
    let (w, h) = text
        .split_once(['x', 'X', '×'])
        .ok_or_else(|| format!("size must be WxH, not {text:?}"))?;
    let parse = |v: &str| {
        v.trim()
            .parse::<u32>()
            .ok()
            .filter(|v| (16..=8192).contains(v))
    };
    match (parse(w), parse(h)) {
        (Some(w), Some(h)) => Ok((w, h)),
        _ => Err(format!(
            "size must be WxH with 16 ≤ W, H ≤ 8192, not {text:?}"
        )),
    }
}

#[derive(Debug, Args)]
struct CalibrateArgs {
    /// Sample frames of the venue, PNG or JPEG.
    #[arg(required = true)]
    frames: Vec<PathBuf>,
    /// ROS camera_info YAML file, or `sidecar` (each frame's NAME.json).
    #[arg(long)]
    camera: String,
    /// POSE.json used for every frame, or `sidecar` (each frame's NAME.json).
    #[arg(long)]
    pose: String,
    /// Byte order of the frames' pixels after decoding (`rgb`; `bgr` for
    /// frames stored swapped).
    #[arg(long, default_value = "rgb")]
    channel_order: String,
    /// The DETECTOR.toml to write (its `[green]` table).
    #[arg(long)]
    out: PathBuf,
}

#[derive(Debug, Args)]
struct FrameArgs {
    /// The frame, PNG or JPEG, of the camera's size.
    frame: PathBuf,
    /// ROS camera_info YAML file.
    #[arg(long)]
    camera: PathBuf,
    /// POSE.json of the frame.
    #[arg(long)]
    pose: PathBuf,
    /// DETECTOR.toml (defaults when absent).
    #[arg(long)]
    config: Option<PathBuf>,
}

#[derive(Debug, Args)]
struct ObstaclesArgs {
    #[command(flatten)]
    input: FrameArgs,
    /// Print one JSON object instead of text.
    #[arg(long)]
    json: bool,
    /// Write every stage into DIR: green.png (whole frame), opened.png,
    /// distance.npy, survivors.png, overlay.png. Above the processed band
    /// (a few rows over the horizon) opened.png is black and distance.npy NaN.
    #[arg(long, value_name = "DIR")]
    dump_stages: Option<PathBuf>,
    /// Threads of the obstacle detector's pixel stages (strips of rows;
    /// the same result on any number).
    #[arg(long, default_value_t = 1)]
    threads: usize,
}

#[derive(Debug, Args)]
struct BenchArgs {
    #[command(flatten)]
    input: FrameArgs,
    /// Frames to time.
    #[arg(long, default_value_t = 50)]
    iterations: u32,
    /// Print JSON instead of a table.
    #[arg(long)]
    json: bool,
    /// Classify green with the HSV conversion instead of the lookup table.
    #[arg(long)]
    no_lut: bool,
    /// Threads of the obstacle detector's pixel stages (strips of rows;
    /// the same result on any number).
    #[arg(long, default_value_t = 1)]
    threads: usize,
    /// Time this ONNX detector (per stage) instead of the obstacle pipeline.
    #[arg(long)]
    model: Option<PathBuf>,
}

#[derive(Debug, Args)]
struct ScaleMapArgs {
    /// ROS camera_info YAML file.
    #[arg(long)]
    camera: PathBuf,
    /// POSE.json: height and angles, or a 4×4 camera_to_ground transform.
    #[arg(long)]
    pose: PathBuf,
    /// Output .npy of S.
    #[arg(long)]
    out: PathBuf,
    /// Output .npy of L.
    #[arg(long)]
    line_width_out: Option<PathBuf>,
    /// Field line width w, metres (L = w · σmax).
    #[arg(long, default_value_t = 0.05)]
    line_width_m: f32,
}

/// Installs the logger (`RUST_LOG`, default `info`) once.
pub fn init_logging() {
    let env = env_logger::Env::default().default_filter_or("info");
    let _ = env_logger::Builder::from_env(env).try_init();
}

/// Entry point of the binary.
pub fn main() -> ExitCode {
    init_logging();
    let cli = Cli::parse();
    match run(cli, &mut std::io::stdout().lock()) {
        Ok(()) => ExitCode::SUCCESS,
        Err(error) => {
            eprintln!("error: {error:#}");
            ExitCode::FAILURE
        }
    }
}

/// Parses `args` (program name first) and runs the subcommand, writing the
/// human-readable report to `out`.
pub fn run_with_args<I, T>(args: I, out: &mut dyn Write) -> anyhow::Result<()>
where
    I: IntoIterator<Item = T>,
    T: Into<std::ffi::OsString> + Clone,
{
    run(Cli::try_parse_from(args)?, out)
}

/// Runs a parsed command line.
pub fn run(cli: Cli, out: &mut dyn Write) -> anyhow::Result<()> {
    match cli.command {
        Command::ScaleMap(args) => scale_map(&args, out),
        Command::Obstacles(args) => obstacles(&args, out),
        Command::Bench(args) => bench(&args, out),
        Command::Synth(args) => synth(&args, out),
        Command::Detect(args) => detect(&args, out),
        Command::Run(args) => run_pipeline(&args, out),
        Command::Eval(args) => run_eval(&args, out),
        Command::Calibrate(args) => run_calibrate(&args, out),
        Command::Dataset(args) => crate::dataset::run(&args, out),
    }
}

/// Loads a camera file and a pose file into a geometry, naming the file at fault.
pub fn load_geometry(camera: &Path, pose: &Path) -> anyhow::Result<CameraGeometry> {
    let model: CameraModel =
        load_camera(camera).with_context(|| format!("camera file {}", camera.display()))?;
    let pose: CameraPose =
        load_pose(pose).with_context(|| format!("pose file {}", pose.display()))?;
    Ok(CameraGeometry::new(model, pose))
}

fn scale_map(args: &ScaleMapArgs, out: &mut dyn Write) -> anyhow::Result<()> {
    let geometry = load_geometry(&args.camera, &args.pose)?;
    anyhow::ensure!(
        args.line_width_m.is_finite() && args.line_width_m > 0.0,
        "--line-width-m must be a positive number of metres"
    );
    let config = ScaleGridConfig {
        line_width_m: args.line_width_m,
        ..ScaleGridConfig::default()
    };
    let maps = ScaleMaps::compute(&geometry, config)?;
    let (width, height) = (maps.scale.width() as usize, maps.scale.height() as usize);
    let scale = maps.scale_f32();
    npy::write_f32(&args.out, width, height, &scale)?;
    let ground: Vec<f32> = scale.iter().copied().filter(|v| !v.is_nan()).collect();
    let (low, high) = ground.iter().fold((f32::INFINITY, 0.0f32), |(lo, hi), v| {
        (lo.min(*v), hi.max(*v))
    });
    writeln!(
        out,
        "S: {width}×{height} → {} ({:.1} % of pixels see the ground, {low:.3} … {high:.1} px/m)",
        args.out.display(),
        100.0 * ground.len() as f64 / scale.len() as f64,
    )?;
    if let Some(path) = &args.line_width_out {
        npy::write_f32(path, width, height, &maps.line_width_f32())?;
        writeln!(
            out,
            "L: {width}×{height} → {} (w = {} m)",
            path.display(),
            args.line_width_m
        )?;
    }
    let centre = geometry.model().intrinsics().cx;
    let horizon = match geometry.horizon_crossing(centre) {
        HorizonCrossing::GroundBelow(v) | HorizonCrossing::GroundAbove(v) => format!("row {v:.2}"),
        HorizonCrossing::AllGround => "above the image".to_owned(),
        HorizonCrossing::NoGround => "below the image".to_owned(),
    };
    writeln!(out, "horizon at the principal column: {horizon}")?;
    Ok(())
}

/// A frame with its geometry and detector settings, checked against each other.
struct LoadedFrame {
    frame: RgbImage,
    geometry: CameraGeometry,
    config: ObstacleConfig,
}

fn load_frame(args: &FrameArgs) -> anyhow::Result<LoadedFrame> {
    let geometry = load_geometry(&args.camera, &args.pose)?;
    let config = load_detector_config(args.config.as_deref())?;
    let frame = load_rgb(&args.frame)?;
    let i = geometry.model().intrinsics();
    anyhow::ensure!(
        (frame.width(), frame.height()) == (i.width, i.height),
        "frame {} is {}×{} but camera file {} is for {}×{}",
        args.frame.display(),
        frame.width(),
        frame.height(),
        args.camera.display(),
        i.width,
        i.height
    );
    Ok(LoadedFrame {
        frame,
        geometry,
        config,
    })
}

fn obstacles(args: &ObstaclesArgs, out: &mut dyn Write) -> anyhow::Result<()> {
    let LoadedFrame {
        frame,
        geometry,
        config,
    } = load_frame(&args.input)?;
    anyhow::ensure!(
        args.threads == 1 || args.dump_stages.is_none(),
        "--dump-stages runs on one thread (its distance.npy holds whole distances)"
    );
    anyhow::ensure!(args.threads >= 1, "--threads must be at least 1");
    // One frame: converting its pixels costs less than building a table of
    // every colour (the same mask either way).
    let mut runner = ObstacleRunner::new(frame.width(), frame.height());
    runner.set_threads(args.threads);
    let found = runner
        .detect(&frame.view(), &geometry, &config)
        .with_context(|| format!("obstacles in {}", args.input.frame.display()))?;
    if found.dropped_points > 0 {
        log::warn!(
            "{} obstacle points did not fit the output",
            found.dropped_points
        );
    }
    if let Some(dir) = &args.dump_stages {
        dump_stages(dir, &frame, &geometry, &config, &runner, &found)?;
    }
    let report = ObstaclesJson::from_core(&found);
    if args.json {
        let json = serde_json::json!({
            "frame": args.input.frame.display().to_string(),
            "width": frame.width(),
            "height": frame.height(),
            "green": GreenJson::from_core(&found.green),
            "obstacles": report,
        });
        writeln!(out, "{json}")?;
        return Ok(());
    }
    writeln!(
        out,
        "{}: {} clusters, {} obstacle points within {} m",
        args.input.frame.display(),
        report.clusters,
        report.points.len(),
        config.max_range_m
    )?;
    for p in &report.points {
        writeln!(
            out,
            "  cluster {:3}  pixel ({:6.1}, {:6.1})  ground ({:6.3}, {:6.3}) m  {:5.3} m at {:6.1}°",
            p.cluster, p.u, p.v, p.x_m, p.y_m, p.distance_m, p.bearing_deg
        )?;
    }
    writeln!(
        out,
        "free space (nearest obstacle per {}° bearing bin):",
        report.free_space.bin_deg
    )?;
    for (bin, nearest) in report.free_space.nearest_m.iter().enumerate() {
        if let Some(distance) = nearest {
            let from = -180.0 + bin as f32 * report.free_space.bin_deg;
            writeln!(
                out,
                "  {from:7.1}° … {:7.1}°: {distance:.3} m",
                from + report.free_space.bin_deg
            )?;
        }
    }
    Ok(())
}

fn dump_stages(
    dir: &Path,
    frame: &RgbImage,
    geometry: &CameraGeometry,
    config: &ObstacleConfig,
    runner: &ObstacleRunner,
    found: &HostObstacles,
) -> anyhow::Result<()> {
    std::fs::create_dir_all(dir).with_context(|| format!("cannot create {}", dir.display()))?;
    let (width, height) = (frame.width(), frame.height());
    let mut green = vec![0u8; width as usize * height as usize];
    green_mask(
        &frame.view(),
        &config.thresholds,
        config.channel_order,
        &mut Image::new(&mut green[..], width, height)?,
    )?;
    save_grey(&dir.join("green.png"), width, height, green)?;
    save_grey(
        &dir.join("opened.png"),
        width,
        height,
        runner.workspace().mask().to_vec(),
    )?;
    // Rows above the band the detector processed hold no distance: NaN.
    let band_start = found.band_start_row as usize * width as usize;
    let distance: Vec<f32> = runner
        .workspace()
        .distance()
        .iter()
        .enumerate()
        .map(|(i, d)| {
            if i < band_start {
                f32::NAN
            } else if *d == u16::MAX {
                f32::INFINITY
            } else {
                *d as f32 / UNITS_PER_PX as f32
            }
        })
        .collect();
    npy::write_f32(
        &dir.join("distance.npy"),
        width as usize,
        height as usize,
        &distance,
    )?;
    let survivors = runner
        .workspace()
        .labels()
        .iter()
        .map(|l| if *l != 0 { 255 } else { 0 })
        .collect();
    save_grey(&dir.join("survivors.png"), width, height, survivors)?;
    let overlay = overlay::draw(frame, geometry, runner.workspace().labels(), found);
    save_rgb_image(&dir.join("overlay.png"), &overlay)?;
    log::info!("stages written to {}", dir.display());
    Ok(())
}

fn detect(args: &DetectArgs, out: &mut dyn Write) -> anyhow::Result<()> {
    anyhow::ensure!(
        args.confidence.is_finite() && (0.0..=1.0).contains(&args.confidence),
        "--confidence must be between 0 and 1"
    );
    ensure_containment(args.containment)?;
    let geometry = load_geometry(&args.camera, &args.pose)?;
    let frame = load_rgb(&args.frame)?;
    let defaults = DetectorConfig::default();
    let config = DetectorConfig {
        confidence: args.confidence,
        containment: args.containment,
        threads: args.threads.unwrap_or(defaults.threads),
        ..defaults
    };
    let mut detector = Detector::load(&args.model, config)?;
    let (detections, times) = detector
        .detect(&frame.view(), ChannelOrder::Rgb, &geometry)
        .with_context(|| format!("detections in {}", args.frame.display()))?;
    if let Some(path) = &args.overlay {
        let mut drawn = frame.clone();
        overlay::draw_detections(&mut drawn, &detections);
        save_rgb_image(path, &drawn)?;
    }
    if args.json {
        let json = serde_json::json!({
            "frame": args.frame.display().to_string(),
            "model": args.model.display().to_string(),
            "detections": detections,
            "timings": times,
        });
        writeln!(out, "{json}")?;
        return Ok(());
    }
    writeln!(
        out,
        "{}: {} detections",
        args.frame.display(),
        detections.len()
    )?;
    for d in &detections {
        let place = match (d.ground_m, d.distance_m, d.bearing_deg) {
            (Some([x, y]), Some(r), Some(b)) => {
                format!("ground ({x:6.3}, {y:6.3}) m, {r:5.2} m at {b:6.1}°")
            }
            _ => "above the horizon".to_owned(),
        };
        writeln!(
            out,
            "  {:9} {:.3}  box [{:7.1}, {:7.1}, {:7.1}, {:7.1}]  {place}",
            d.class, d.score, d.bbox[0], d.bbox[1], d.bbox[2], d.bbox[3]
        )?;
    }
    Ok(())
}

fn bench_detector(args: &BenchArgs, model: &Path, out: &mut dyn Write) -> anyhow::Result<()> {
    let geometry = load_geometry(&args.input.camera, &args.input.pose)?;
    let frame = load_rgb(&args.input.frame)?;
    let view = frame.view();
    let mut detector = Detector::load(model, DetectorConfig::default())?;
    detector.detect(&view, ChannelOrder::Rgb, &geometry)?;
    let mut samples: Vec<[f64; 6]> = Vec::new();
    for _ in 0..args.iterations {
        let start = Instant::now();
        let (_, t) = detector.detect(&view, ChannelOrder::Rgb, &geometry)?;
        let total = start.elapsed().as_secs_f64() * 1e3;
        samples.push([
            t.preprocess_ms,
            t.s_channel_ms,
            t.inference_ms,
            t.decode_ms,
            t.nms_ms,
            total,
        ]);
    }
    let names = [
        "preprocess",
        "s_channel",
        "inference",
        "decode",
        "nms",
        "total",
    ];
    let rows: Vec<(&str, f64)> = names
        .iter()
        .enumerate()
        .map(|(k, name)| {
            let mut values: Vec<f64> = samples.iter().map(|s| s[k]).collect();
            values.sort_by(f64::total_cmp);
            (*name, values[values.len() / 2])
        })
        .collect();
    write_bench_rows(
        args,
        &frame,
        &rows,
        &format!("model {}", model.display()),
        out,
    )
}

fn write_bench_rows(
    args: &BenchArgs,
    frame: &RgbImage,
    rows: &[(&str, f64)],
    what: &str,
    out: &mut dyn Write,
) -> anyhow::Result<()> {
    if args.json {
        let map: serde_json::Map<String, serde_json::Value> = rows
            .iter()
            .map(|(name, ms)| (format!("{name}_ms"), serde_json::json!(ms)))
            .collect();
        writeln!(out, "{}", serde_json::Value::Object(map))?;
    } else {
        writeln!(
            out,
            "{}×{}, {what}, {} iterations, median per stage:",
            frame.width(),
            frame.height(),
            args.iterations
        )?;
        for (name, ms) in rows {
            writeln!(out, "  {name:20} {ms:9.3} ms")?;
        }
    }
    Ok(())
}

fn bench(args: &BenchArgs, out: &mut dyn Write) -> anyhow::Result<()> {
    anyhow::ensure!(args.iterations >= 1, "--iterations must be at least 1");
    if let Some(model) = &args.model {
        return bench_detector(args, model, out);
    }
    let LoadedFrame {
        frame,
        geometry,
        config,
    } = load_frame(&args.input)?;
    let view = frame.view();
    anyhow::ensure!(args.threads >= 1, "--threads must be at least 1");
    let mut runner = ObstacleRunner::new(frame.width(), frame.height());
    if !args.no_lut {
        runner.use_tables(&config);
    }
    runner.set_threads(args.threads);
    const STAGES: usize = Stage::ALL.len();
    let mut samples: Vec<[f64; STAGES + 1]> = Vec::with_capacity(args.iterations as usize);
    // One untimed frame warms the caches and the buffers.
    runner.detect(&view, &geometry, &config)?;
    for _ in 0..args.iterations {
        let start = Instant::now();
        let mut last = start;
        let mut times = [0.0f64; STAGES + 1];
        runner.detect_observed(&view, &geometry, &config, |stage| {
            let now = Instant::now();
            // A stage reported twice (a frame run again whole) adds up.
            if let Some(k) = Stage::ALL.iter().position(|s| *s == stage) {
                times[k] += (now - last).as_secs_f64() * 1e3;
            }
            last = now;
        })?;
        times[STAGES] = start.elapsed().as_secs_f64() * 1e3;
        samples.push(times);
    }
    let median = |k: usize| {
        let mut values: Vec<f64> = samples.iter().map(|s| s[k]).collect();
        values.sort_by(f64::total_cmp);
        values[values.len() / 2]
    };
    let mut rows: Vec<(&str, f64)> = Stage::ALL
        .iter()
        .enumerate()
        .map(|(k, s)| (s.name(), median(k)))
        .collect();
    rows.push(("total", median(STAGES)));
    write_bench_rows(
        args,
        &frame,
        &rows,
        "obstacle pipeline (single thread)",
        out,
    )
}

fn synth(args: &SynthArgs, out: &mut dyn Write) -> anyhow::Result<()> {
    let camera = match &args.camera {
        Some(path) => {
            load_camera(path).with_context(|| format!("camera file {}", path.display()))?
        }
        None => synth::default_camera_for(args.league)?,
    };
    let threads = args
        .threads
        .unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get()));
    let options = SynthOptions {
        out: args.out.clone(),
        count: args.count,
        seed: args.seed,
        camera,
        size: args.size,
        split: args.split.clone(),
        supersample: args.supersample,
        threads: threads.max(1),
        progress: std::io::IsTerminal::is_terminal(&std::io::stderr()),
        s_channel: args.s_channel,
        distractors: args.distractors,
        randomise: args.randomise,
        league: args.league,
    };
    run_synth(&options, out)?;
    Ok(())
}

fn run_pipeline(args: &RunArgs, out: &mut dyn Write) -> anyhow::Result<()> {
    anyhow::ensure!(args.threads >= 1, "--threads must be at least 1");
    let camera = match args.camera.as_str() {
        "sidecar" => None,
        path => Some(load_camera(Path::new(path)).with_context(|| format!("camera file {path}"))?),
    };
    anyhow::ensure!(
        args.max_pose_skew_ms.is_finite() && args.max_pose_skew_ms >= 0.0,
        "--max-pose-skew-ms must be a non-negative number"
    );
    let poses = match args.pose_source.as_str() {
        "sidecar" => PoseSource::Sidecar,
        udp if udp.starts_with("udp:") => PoseSource::Udp {
            stream: PoseStream::bind(&udp["udp:".len()..])?,
            max_skew_s: args.max_pose_skew_ms / 1e3,
        },
        path => PoseSource::Fixed(
            load_pose(Path::new(path)).with_context(|| format!("pose file {path}"))?,
        ),
    };
    let emit = match args.emit.as_deref() {
        None => Emit::Default,
        Some("-") => Emit::Stdout,
        Some(udp) if udp.starts_with("udp:") => Emit::Udp(udp["udp:".len()..].to_owned()),
        Some(path) => Emit::File(PathBuf::from(path)),
    };
    let capture = match &args.config {
        Some(path) => CaptureSettings::from_config_text(
            &std::fs::read_to_string(path)
                .with_context(|| format!("cannot read {}", path.display()))?,
        )
        .with_context(|| format!("config {}", path.display()))?,
        None => CaptureSettings::default(),
    };
    // A live camera is set to the camera file's size (or fails to open),
    // rather than delivering frames that would all be skipped.
    let live = ["aravis:", "v4l2:"]
        .iter()
        .any(|kind| args.source.starts_with(kind));
    let capture = match &camera {
        Some(camera) if live => capture
            .with_frame_size_of(camera)
            .with_context(|| format!("camera file {}", args.camera))?,
        _ => capture,
    };
    let stop = run::stop_on_signals();
    let mut source = open_source(&args.source, &capture, stop.clone())?;
    let mut detector = match &args.model {
        Some(model) => Some(Detector::load(model, DetectorConfig::default())?),
        None => None,
    };
    let options = RunOptions {
        camera,
        poses,
        obstacles: load_detector_config(args.config.as_deref())?,
        out: args.out.clone(),
        emit,
        overlay_every: args.overlay_every,
        max_frames: args.max_frames,
        threads: args.threads,
    };
    let summary = run::run(&options, source.as_mut(), detector.as_mut(), &stop, out)?;
    let text = serde_json::to_string_pretty(&summary)?;
    if let Some(dir) = &args.out {
        std::fs::write(dir.join("summary.json"), format!("{text}\n"))?;
        writeln!(out, "{text}")?;
    } else {
        eprintln!("{text}");
    }
    Ok(())
}

fn ensure_containment(containment: f32) -> anyhow::Result<()> {
    anyhow::ensure!(
        containment.is_finite() && containment > 0.0,
        "--containment must be above 0 (1 turns the rule off), not {containment}"
    );
    Ok(())
}

fn run_eval(args: &EvalArgs, out: &mut dyn Write) -> anyhow::Result<()> {
    use crate::eval::plot::{write_pr_curves, ClassCurve};
    use crate::eval::{
        load_ground_truth, metrics, predict, score_classes, CocoResult, EvalOptions,
    };
    ensure_containment(args.containment)?;

    let pose_error = args.pose_error.pose_error();
    pose_error.check()?;
    anyhow::ensure!(
        pose_error.is_none() || args.model.is_some(),
        "pose errors change the detector's input: give --model, not --predictions"
    );
    let (dataset, results, classes) = match (&args.model, &args.predictions) {
        (Some(model), _) => {
            let (dataset, results, classes) = predict(&EvalOptions {
                model: model.clone(),
                dataset: args.dataset.clone(),
                ground_truth: args.coco.clone(),
                split: args.split.clone(),
                confidence: args.confidence,
                containment: args.containment,
                threads: args.threads,
                pose_error,
                progress: std::io::IsTerminal::is_terminal(&std::io::stderr()),
            })?;
            (dataset, results, Some(classes))
        }
        (None, Some(path)) => {
            let dataset = load_ground_truth(&args.dataset, &args.split, args.coco.as_deref())?;
            let text = std::fs::read_to_string(path)
                .with_context(|| format!("cannot read {}", path.display()))?;
            let results: Vec<CocoResult> = serde_json::from_str(&text)
                .with_context(|| format!("{}: not a COCO results file", path.display()))?;
            (dataset, results, None)
        }
        (None, None) => anyhow::bail!("give --model or --predictions"),
    };
    if let Some(path) = &args.predictions_out {
        std::fs::write(path, serde_json::to_string(&results)? + "\n")
            .with_context(|| format!("cannot write {}", path.display()))?;
    }
    let report = score_classes(&dataset, &results, classes.as_deref())?;
    if let Some(dir) = &args.plots {
        std::fs::create_dir_all(dir).with_context(|| format!("cannot create {}", dir.display()))?;
        let (truths, predictions) = crate::eval::to_boxes(&dataset, &results)?;
        for threshold in crate::eval::PAPER_THRESHOLDS {
            let curves: Vec<metrics::Curve> = (0..dataset.categories.len())
                .map(|c| metrics::darknet_curve(&truths, &predictions, c, threshold))
                .collect();
            let classes: Vec<ClassCurve> = dataset
                .categories
                .iter()
                .zip(&curves)
                .map(|(category, curve)| ClassCurve {
                    name: &category.name,
                    curve,
                })
                .collect();
            let path = dir.join(format!("pr_iou{:.0}.png", threshold * 100.0));
            write_pr_curves(&classes, threshold, &path)?;
        }
    }
    if args.json {
        writeln!(out, "{}", serde_json::to_string_pretty(&report)?)?;
        return Ok(());
    }
    writeln!(
        out,
        "{} images, {} boxes, {} detections (score ≥ {})",
        report.images, report.truths, report.detections, args.confidence
    )?;
    writeln!(out, "darknet all-point AP:")?;
    for at in &report.darknet {
        let classes: Vec<String> = at
            .per_class
            .iter()
            .map(|(name, ap)| format!("{name} {ap:.3}"))
            .collect();
        writeln!(
            out,
            "  IoU {:.1}: mAP {:.3}  ({})",
            at.iou,
            at.map,
            classes.join(", ")
        )?;
    }
    writeln!(out, "COCO mAP@[.5:.95] {:.3}", report.coco_map_50_95)?;
    let unmatched = &report.unmatched;
    writeln!(
        out,
        "at score ≥ {}: {} detections, {} overlapping no labelled object ({:.2} a frame)",
        unmatched.confidence,
        unmatched.detections,
        unmatched.overlapping_nothing,
        unmatched.per_frame
    )?;
    Ok(())
}

fn run_calibrate(args: &CalibrateArgs, out: &mut dyn Write) -> anyhow::Result<()> {
    let order = match args.channel_order.as_str() {
        "rgb" => ChannelOrder::Rgb,
        "bgr" => ChannelOrder::Bgr,
        other => anyhow::bail!("--channel-order must be rgb or bgr, not {other:?}"),
    };
    let sidecar = |frame: &Path| frame.with_extension("json");
    let mut samples = Vec::new();
    for path in &args.frames {
        let camera = match args.camera.as_str() {
            "sidecar" => sidecar(path),
            file => PathBuf::from(file),
        };
        let pose = match args.pose.as_str() {
            "sidecar" => sidecar(path),
            file => PathBuf::from(file),
        };
        samples.push(calibrate::Sample {
            path: path.clone(),
            frame: load_rgb(path)?,
            geometry: load_geometry(&camera, &pose)?,
        });
    }
    let (venue, reports) = calibrate::calibrate(&samples, order, &GreenThresholds::default())?;
    calibrate::write_config(&args.out, &venue, samples.len())?;
    for report in &reports {
        let estimate = match report.estimate.source {
            GreenSource::Estimated { peak_hue, .. } => format!("carpet hue {peak_hue}"),
            _ => "no field colour, left out".to_owned(),
        };
        writeln!(
            out,
            "{}: {:.1} % of the ground green ({estimate})",
            report.path.display(),
            100.0 * report.green_share
        )?;
    }
    let t = venue;
    writeln!(
        out,
        "[green] H {}..{}, S {}..{}, V {}..{} → {}",
        t.h_min,
        t.h_max,
        t.s_min,
        t.s_max,
        t.v_min,
        t.v_max,
        args.out.display()
    )?;
    Ok(())
}
