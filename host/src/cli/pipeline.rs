//! `run`: the pipeline on a frame source (replay, V4L2, Aravis), with the
//! pose from sidecars, a file, the UDP stream or ROS 2, and the results as
//! JSON lines and, with `--ros2`, ROS 2 topics.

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
use crate::run::pose_stream::PoseStream;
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
    /// `ros2:TOPIC` (a geometry_msgs/TransformStamped topic), `ros2-tf`
    /// (/tf; both feature `ros2`, frames from --ros2-frame and
    /// --ros2-camera-frame), or a POSE.json used for every frame.
    #[arg(long, default_value = "sidecar")]
    pose_source: String,
    /// With a live pose stream: largest frame–pose time difference, ms.
    #[arg(long, default_value_t = 20.0)]
    max_pose_skew_ms: f64,
    /// With a live pose stream: how long a frame may wait for a pose
    /// stamped at or after its capture time (poses that lag), ms.
    #[arg(long, default_value_t = 0.0)]
    max_pose_wait_ms: f64,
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
    #[command(flatten)]
    ros2: Ros2Args,
}

/// The ROS 2 options (feature `ros2`; docs/ros2.md).
#[derive(Debug, Args)]
struct Ros2Args {
    /// Publish every frame on ROS 2 (soccer_vision_3d_msgs and
    /// soccer_vision_2d_msgs) on the domain of ROS_DOMAIN_ID.
    #[arg(long)]
    ros2: bool,
    /// The ROS 2 node's name.
    #[arg(long, default_value = "pitchvision")]
    ros2_node: String,
    /// The node's namespace, which relative topic names are in.
    #[arg(long, default_value = "/")]
    ros2_namespace: String,
    /// Frame id of the 3-D messages: the robot's ground frame, which poses
    /// over ROS 2 are given in.
    #[arg(long, default_value = "base_footprint")]
    ros2_frame: String,
    /// Frame id of the 2-D messages: the camera's optical frame, the child
    /// frame of poses over ROS 2.
    #[arg(long, default_value = "camera_optical_frame")]
    ros2_camera_frame: String,
    /// Publisher QoS: `reliable` (ROS 2's default; any subscriber matches)
    /// or `sensor-data` (best effort; only best-effort subscribers match).
    #[arg(long, default_value = "reliable")]
    ros2_qos: String,
    /// Before the first frame, wait up to this many seconds until every
    /// topic has a subscriber (for replays into a ROS graph).
    #[arg(long, default_value_t = 0.0)]
    ros2_wait_subscribers: f64,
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
    anyhow::ensure!(
        args.max_pose_wait_ms.is_finite() && (0.0..=60_000.0).contains(&args.max_pose_wait_ms),
        "--max-pose-wait-ms must be a number of milliseconds from 0 to 60000"
    );
    let wait = std::time::Duration::from_secs_f64(args.max_pose_wait_ms / 1e3);
    let mut ros2 = ros2_node(args)?;
    let poses = match args.pose_source.as_str() {
        "sidecar" => PoseSource::Sidecar,
        ros if ros == "ros2-tf" || ros.starts_with("ros2:") => PoseSource::Stream {
            stream: ros2_poses(&mut ros2, args)?,
            max_skew_s: args.max_pose_skew_ms / 1e3,
            wait,
        },
        udp if udp.starts_with("udp:") => PoseSource::Stream {
            stream: PoseStream::bind(&udp["udp:".len()..])?,
            max_skew_s: args.max_pose_skew_ms / 1e3,
            wait,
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
    // A node that only serves the pose subscription lives as long as the run.
    let (publisher, _pose_node) = ros2_output(ros2, args, detector.as_ref())?;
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
        publisher,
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

#[cfg(feature = "ros2")]
type NodeSlot = Option<crate::ros2::Ros2Node>;
/// Without ROS 2 there is never a node.
#[cfg(not(feature = "ros2"))]
type NodeSlot = Option<std::convert::Infallible>;

#[cfg(not(feature = "ros2"))]
const NO_ROS2: &str =
    "this pitchvision was built without ROS 2: build it with `--features pitchvision-host/ros2`";

/// The ROS 2 node, when `--ros2` or a ROS 2 pose source asks for one.
#[cfg(feature = "ros2")]
fn ros2_node(args: &RunArgs) -> anyhow::Result<NodeSlot> {
    // The options are checked before DDS starts.
    crate::ros2::Qos::parse(&args.ros2.ros2_qos)?;
    let wait = args.ros2.ros2_wait_subscribers;
    anyhow::ensure!(
        wait.is_finite() && wait >= 0.0,
        "--ros2-wait-subscribers must be a non-negative number of seconds"
    );
    let wanted = args.ros2.ros2 || args.pose_source.starts_with("ros2");
    wanted
        .then(|| crate::ros2::Ros2Node::new(&args.ros2.ros2_node, &args.ros2.ros2_namespace))
        .transpose()
}

#[cfg(not(feature = "ros2"))]
fn ros2_node(args: &RunArgs) -> anyhow::Result<NodeSlot> {
    anyhow::ensure!(
        !args.ros2.ros2 && !args.pose_source.starts_with("ros2"),
        NO_ROS2
    );
    Ok(None)
}

#[cfg(feature = "ros2")]
fn frame_ids(args: &RunArgs) -> crate::ros2::FrameIds {
    crate::ros2::FrameIds {
        ground: args.ros2.ros2_frame.clone(),
        camera: args.ros2.ros2_camera_frame.clone(),
    }
}

/// The pose stream of `--pose-source ros2:TOPIC` or `ros2-tf`.
#[cfg(feature = "ros2")]
fn ros2_poses(node: &mut NodeSlot, args: &RunArgs) -> anyhow::Result<PoseStream> {
    use crate::ros2::pose::{subscribe, PoseTopic};
    let topic = match args.pose_source.strip_prefix("ros2:") {
        Some(topic) => PoseTopic::Transform(topic.to_owned()),
        None => PoseTopic::Tf,
    };
    let node = node.as_mut().context("no ROS 2 node")?;
    subscribe(node, &topic, frame_ids(args))
}

#[cfg(not(feature = "ros2"))]
fn ros2_poses(_: &mut NodeSlot, _: &RunArgs) -> anyhow::Result<PoseStream> {
    anyhow::bail!(NO_ROS2)
}

/// The publisher of `--ros2`; or, without it, the started node of a ROS 2
/// pose source.
#[cfg(feature = "ros2")]
fn ros2_output(
    node: NodeSlot,
    args: &RunArgs,
    detector: Option<&Detector>,
) -> anyhow::Result<(Option<Box<dyn run::FramePublisher>>, NodeSlot)> {
    use crate::ros2::{OutputSettings, Qos, Ros2Output};
    let Some(mut node) = node else {
        return Ok((None, None));
    };
    if !args.ros2.ros2 {
        node.start()?;
        return Ok((None, Some(node)));
    }
    let wait = args.ros2.ros2_wait_subscribers;
    let output = Ros2Output::new(
        node,
        OutputSettings {
            frames: frame_ids(args),
            qos: Qos::parse(&args.ros2.ros2_qos)?,
            detector: detector.is_some(),
            ball_radius_m: detector.map_or(
                crate::detector::KIDSIZE_BALL_RADIUS_M,
                Detector::ball_radius_m,
            ),
        },
    )?;
    if wait > 0.0 {
        output.wait_for_subscribers(std::time::Duration::from_secs_f64(wait));
    }
    Ok((Some(Box::new(output)), None))
}

#[cfg(not(feature = "ros2"))]
fn ros2_output(
    _: NodeSlot,
    _: &RunArgs,
    _: Option<&Detector>,
) -> anyhow::Result<(Option<Box<dyn run::FramePublisher>>, NodeSlot)> {
    Ok((None, None))
}
