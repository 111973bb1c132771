//! `run`: the pipeline on a frame source (replay, V4L2, Aravis), with the
//! pose from sidecars, a file or the UDP stream.

use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::atomic::Ordering;

use anyhow::Context;
use clap::Args;

use crate::camera_info::load_camera;
use crate::capture::{open_source, CaptureSettings, FrameSource, ReplaySource};
use crate::detector::{Detector, DetectorConfig};
use crate::obstacle_config::load_detector_config;
use crate::pose_file::load_pose;
use crate::run::udp_pose::PoseStream;
use crate::run::{self, Emit, PoseSource, RunOptions};
use crate::view::{self, ViewServer};

#[derive(Debug, Args)]
pub(super) struct RunArgs {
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
    /// Serve the live view (a page with every stage, the detections and
    /// the field-colour settings) on ADDR, `127.0.0.1:8080` without one;
    /// after a replay it serves the last frame until Ctrl-C.
    #[arg(long, value_name = "ADDR", num_args = 0..=1, default_missing_value = view::DEFAULT_ADDRESS)]
    view: Option<String>,
    /// Replay the directory again and again (until Ctrl-C or --max-frames).
    #[arg(long = "loop")]
    replay_loop: bool,
}

pub(super) fn run_pipeline(args: &RunArgs, out: &mut dyn Write) -> anyhow::Result<()> {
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
    let mut source: Box<dyn FrameSource> = if args.replay_loop {
        anyhow::ensure!(
            !live,
            "--loop replays a directory, and {} is a camera",
            args.source
        );
        let dir = args.source.strip_prefix("dir:").unwrap_or(&args.source);
        Box::new(ReplaySource::open(Path::new(dir))?.looping())
    } else {
        open_source(&args.source, &capture, stop.clone())?
    };
    let mut detector = match &args.model {
        Some(model) => Some(Detector::load(model, DetectorConfig::default())?),
        None => None,
    };
    let obstacles = load_detector_config(args.config.as_deref())?;
    let view = match &args.view {
        Some(address) => {
            let server = ViewServer::start(address, obstacles)?;
            // On stderr, which the JSON lines do not use: a test or a
            // script reads the port chosen for `:0` here.
            eprintln!("view: http://{}/", server.address());
            Some(server)
        }
        None => None,
    };
    let options = RunOptions {
        camera,
        poses,
        obstacles,
        out: args.out.clone(),
        emit,
        overlay_every: args.overlay_every,
        max_frames: args.max_frames,
        threads: args.threads,
        view: view.as_ref().map(ViewServer::state),
    };
    let summary = run::run(&options, source.as_mut(), detector.as_mut(), &stop, out)?;
    let text = serde_json::to_string_pretty(&summary)?;
    if let Some(dir) = &args.out {
        std::fs::write(dir.join("summary.json"), format!("{text}\n"))?;
        writeln!(out, "{text}")?;
    } else {
        eprintln!("{text}");
    }
    if view.is_some() && !stop.load(Ordering::SeqCst) {
        eprintln!("view: the run has ended; serving its last frame until Ctrl-C");
        while !stop.load(Ordering::SeqCst) {
            std::thread::sleep(std::time::Duration::from_millis(100));
        }
    }
    Ok(())
}
