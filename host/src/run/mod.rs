//! `pitchvision run`: frames in, one JSON line per frame out, the way the
//! robot runs it.
//!
//! - Frames: replay of a directory (deterministic, every frame), or a live
//!   camera ([`crate::capture`]) behind [`crate::capture::LiveSource`] (newest frame
//!   only, reconnection with backoff).
//! - Poses: fixed, per-frame sidecars, or a live stream ([`pose_stream`]:
//!   UDP datagrams, [`udp_pose`], or a ROS 2 topic with feature `ros2`)
//!   matched by capture time within a maximum skew.
//! - Output: one JSON line per processed frame (timestamp, pose, obstacle
//!   points, free space, detections, per-stage timings) to stdout, a file or
//!   UDP datagrams ([`Emit`]); overlays every Nth frame; a summary at the end.
//!
//! Nothing is lost silently: a frame without a pose, of the wrong size, or
//! unreadable is skipped, logged and counted; stale frames a live camera
//! replaced, reconnections and lines that could not be sent are counted too,
//! and the summary on exit (also after SIGINT/SIGTERM) gives the counts and
//! latency percentiles. Memory stays flat over any run length: buffers are
//! made once per frame size and latencies go into a fixed histogram.

pub mod latency;
pub mod pose_stream;
pub mod udp_pose;

use std::io::Write;
use std::net::UdpSocket;
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::Instant;

use anyhow::Context;
use pitchvision_core::obstacle::ObstacleConfig;
use pitchvision_core::{CameraGeometry, CameraModel, CameraPose};
use serde::Serialize;

use crate::capture::{Frame, FrameSource, SourceError};
use crate::detector::{Detection, Detector, StageTimes};
use crate::image_file::save_rgb_image;
use crate::obstacles::ObstacleRunner;
use crate::report::{GreenJson, ObstaclesJson};
use crate::view::{RunStats, Snapshot, ViewState};
use latency::LatencyHistogram;

/// Where the JSON lines go.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Emit {
    /// `frames.jsonl` in the output directory, or stdout without one.
    Default,
    /// Standard output.
    Stdout,
    /// A file (created or truncated).
    File(PathBuf),
    /// One UDP datagram per line to `HOST:PORT`.
    Udp(String),
}

/// The largest UDP payload over IPv4.
pub const MAX_DATAGRAM: usize = 65_507;

enum LineSink<'a> {
    Writer(&'a mut dyn Write),
    File(std::io::BufWriter<std::fs::File>),
    Udp(UdpSocket),
}

impl LineSink<'_> {
    fn create(path: &std::path::Path) -> anyhow::Result<Self> {
        Ok(Self::File(std::io::BufWriter::new(
            std::fs::File::create(path)
                .with_context(|| format!("cannot create {}", path.display()))?,
        )))
    }

    fn send(&mut self, line: &str) -> anyhow::Result<()> {
        match self {
            Self::Writer(out) => Ok(writeln!(out, "{line}")?),
            Self::File(out) => Ok(writeln!(out, "{line}")?),
            Self::Udp(socket) => {
                anyhow::ensure!(
                    line.len() <= MAX_DATAGRAM,
                    "a {}-byte line does not fit in one datagram ({MAX_DATAGRAM})",
                    line.len()
                );
                socket.send(line.as_bytes())?;
                Ok(())
            }
        }
    }

    fn flush(&mut self) -> anyhow::Result<()> {
        match self {
            Self::Writer(out) => out.flush()?,
            Self::File(out) => out.flush()?,
            Self::Udp(_) => {}
        }
        Ok(())
    }
}

/// Where poses come from.
pub enum PoseSource {
    /// One pose for every frame.
    Fixed(CameraPose),
    /// Each frame's sidecar.
    Sidecar,
    /// A live stream (UDP or ROS 2); a frame takes the pose nearest its
    /// timestamp within `max_skew_s`.
    Stream {
        /// The receiver.
        stream: pose_stream::PoseStream,
        /// Largest accepted difference between frame and pose times, seconds.
        max_skew_s: f64,
        /// How long a frame may wait for a pose stamped at or after it.
        wait: std::time::Duration,
    },
}

/// Options of a run.
pub struct RunOptions {
    /// The camera, or `None` to take each frame's from its sidecar.
    pub camera: Option<CameraModel>,
    /// The poses.
    pub poses: PoseSource,
    /// Obstacle detector settings.
    pub obstacles: ObstacleConfig,
    /// Output directory (`frames.jsonl`, `overlays/`), or none.
    pub out: Option<PathBuf>,
    /// Where the JSON lines go.
    pub emit: Emit,
    /// Write an overlay every N processed frames (0: never).
    pub overlay_every: u32,
    /// Stop after this many frames (0: when the source ends).
    pub max_frames: u64,
    /// Threads of the obstacle detector's pixel stages
    /// ([`ObstacleRunner::set_threads`]).
    pub threads: usize,
    /// The live view to publish to ([`crate::view`]), which may also
    /// change the obstacle settings from one frame to the next.
    pub view: Option<Arc<ViewState>>,
    /// A second output of every processed frame (the ROS 2 topics).
    pub publisher: Option<Box<dyn FramePublisher>>,
}

/// What a [`FramePublisher`] gets of a processed frame: the contents of its
/// JSON line.
pub struct PublishedFrame<'a> {
    /// Capture time, seconds.
    pub timestamp_s: f64,
    /// The obstacle detector's result.
    pub obstacles: &'a ObstaclesJson,
    /// The network's detections, if it ran on this frame.
    pub detections: Option<&'a [Detection]>,
}

/// An output besides the JSON lines.
pub trait FramePublisher {
    /// Sends one frame's results; an error is counted and logged, and the
    /// run goes on.
    fn publish(&self, frame: &PublishedFrame<'_>) -> anyhow::Result<()>;
    /// Called once at the end of the run.
    fn finish(&self) {}
}

/// Counts and latencies of a run.
#[derive(Clone, Debug, Default, Serialize, PartialEq)]
pub struct RunSummary {
    /// Frames the source delivered.
    pub frames: u64,
    /// Frames processed.
    pub processed: u64,
    /// Frames skipped for want of a pose.
    pub skipped_no_pose: u64,
    /// Frames skipped because they were unreadable or of the wrong size.
    pub skipped_bad_frame: u64,
    /// Median, 95th and 99th percentile of the processing latency, ms.
    pub latency_ms_p50: f64,
    /// See `latency_ms_p50`.
    pub latency_ms_p95: f64,
    /// See `latency_ms_p50`.
    pub latency_ms_p99: f64,
    /// Whether the run ended on SIGINT/SIGTERM.
    pub interrupted: bool,
    /// Messages the live pose stream refused: malformed, not finite, not
    /// rigid, of the wrong frames, or stale (each also logged).
    pub refused_poses: u64,
    /// Frames a live camera captured but replaced by newer ones before
    /// processing (the latest-frame policy).
    pub dropped_stale: u64,
    /// Times a live camera was lost and reopened.
    pub reconnects: u64,
    /// JSON lines or published frames that could not be sent (UDP errors,
    /// oversized lines, ROS 2 write errors).
    pub emit_errors: u64,
    /// Frames whose detector run failed (their lines carry no detections).
    pub detector_errors: u64,
}

#[derive(Serialize)]
struct FrameLine<'a> {
    frame: &'a str,
    timestamp_s: f64,
    pose: [[f32; 4]; 4],
    green: GreenJson,
    obstacles: ObstaclesJson,
    #[serde(skip_serializing_if = "Option::is_none")]
    detections: Option<Vec<Detection>>,
    timings_ms: Timings,
}

#[derive(Serialize)]
struct Timings {
    obstacles: f64,
    /// Each obstacle stage, ms, by stage name.
    obstacle_stages: std::collections::BTreeMap<&'static str, f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    detector: Option<StageTimes>,
    total: f64,
}

/// Runs until the source ends, `max_frames`, or `stop` is set.
pub fn run(
    options: &RunOptions,
    source: &mut dyn FrameSource,
    mut detector: Option<&mut Detector>,
    stop: &AtomicBool,
    stdout: &mut dyn Write,
) -> anyhow::Result<RunSummary> {
    // Buffers follow the frame size; the green table is built once.
    let mut runners: Vec<ObstacleRunner> = Vec::new();
    if let Some(dir) = &options.out {
        std::fs::create_dir_all(dir.join("overlays"))
            .with_context(|| format!("cannot create {}", dir.display()))?;
    }
    let mut sink = match (&options.emit, &options.out) {
        (Emit::Default, Some(dir)) => LineSink::create(&dir.join("frames.jsonl"))?,
        (Emit::Default, None) | (Emit::Stdout, _) => LineSink::Writer(stdout),
        (Emit::File(path), _) => LineSink::create(path)?,
        (Emit::Udp(address), _) => {
            let socket = UdpSocket::bind("0.0.0.0:0").context("cannot open a UDP socket")?;
            socket
                .connect(address)
                .with_context(|| format!("cannot send JSON lines to udp:{address}"))?;
            LineSink::Udp(socket)
        }
    };
    let mut summary = RunSummary::default();
    let mut latencies = LatencyHistogram::default();
    // The settings, which the live view may change between frames.
    let mut obstacles = options.obstacles;
    // The last processed frame not yet shown to the view, shown (found
    // again) when the run ends.
    let mut unshown: Option<Unshown> = None;
    while !stop.load(Ordering::SeqCst)
        && (options.max_frames == 0 || summary.frames < options.max_frames)
    {
        let frame: Frame = match source.next_frame() {
            Ok(Some(frame)) => frame,
            Ok(None) => break,
            Err(SourceError::Lost(error)) => {
                // Only a source without reconnection (replay) ends here.
                log::error!("{}: {error:#}", source.name());
                break;
            }
            Err(SourceError::BadFrame(error)) => {
                summary.frames += 1;
                summary.skipped_bad_frame += 1;
                log::error!("{}: {error:#}", source.name());
                continue;
            }
        };
        summary.frames += 1;
        if let Some(config) = options.view.as_ref().and_then(|view| view.take_config()) {
            obstacles = config;
            for runner in &mut runners {
                runner.use_tables(&obstacles);
            }
            log::info!(
                "view: new obstacle settings from this frame ({})",
                frame.name
            );
        }
        let pose = match (&options.poses, frame.pose) {
            (PoseSource::Fixed(pose), _) => Some(*pose),
            (PoseSource::Sidecar, pose) => pose,
            (
                PoseSource::Stream {
                    stream,
                    max_skew_s,
                    wait,
                },
                _,
            ) => stream.pose_at_waiting(frame.timestamp_s, *max_skew_s, *wait),
        };
        let Some(pose) = pose else {
            summary.skipped_no_pose += 1;
            match (&options.poses, &frame.sidecar) {
                (PoseSource::Sidecar, Some(sidecar)) if !sidecar.is_file() => log::error!(
                    "{}: its sidecar {} is missing, so it has no pose; skipped",
                    frame.name,
                    sidecar.display()
                ),
                (PoseSource::Sidecar, Some(sidecar)) => log::error!(
                    "{}: its sidecar {} holds no valid pose; skipped",
                    frame.name,
                    sidecar.display()
                ),
                _ => log::error!(
                    "{}: no pose for t = {:.3} s, skipped",
                    frame.name,
                    frame.timestamp_s
                ),
            }
            continue;
        };
        let Some(camera) = options.camera.or(frame.camera) else {
            summary.skipped_bad_frame += 1;
            log::error!(
                "{}: no camera given and none in its sidecar, skipped",
                frame.name
            );
            continue;
        };
        let intrinsics = *camera.intrinsics();
        if (frame.rgb.width(), frame.rgb.height()) != (intrinsics.width, intrinsics.height) {
            summary.skipped_bad_frame += 1;
            log::error!(
                "{}: {}×{} but the camera is {}×{}, skipped",
                frame.name,
                frame.rgb.width(),
                frame.rgb.height(),
                intrinsics.width,
                intrinsics.height
            );
            continue;
        }
        let geometry = CameraGeometry::new(camera, pose);
        let view = frame.rgb.view();
        let runner = match runners
            .iter()
            .position(|r| r.size() == (intrinsics.width, intrinsics.height))
        {
            Some(index) => &mut runners[index],
            None => {
                let mut runner = ObstacleRunner::new(intrinsics.width, intrinsics.height);
                runner.set_threads(options.threads);
                runner.use_tables(&obstacles);
                runners.push(runner);
                runners.last_mut().expect("just pushed")
            }
        };
        // Latency from here: buffers and the green table are set-up, not per frame.
        let start = Instant::now();
        let obstacles_start = Instant::now();
        let mut obstacle_stages = std::collections::BTreeMap::new();
        let mut stage_start = obstacles_start;
        let observe = |stage: pitchvision_core::obstacle::Stage| {
            let now = Instant::now();
            // A stage reported twice (a frame run again whole) adds up.
            *obstacle_stages.entry(stage.name()).or_insert(0.0) +=
                (now - stage_start).as_secs_f64() * 1e3;
            stage_start = now;
        };
        let found = match runner.detect_observed(&view, &geometry, &obstacles, observe) {
            Ok(found) => found,
            Err(error) => {
                summary.skipped_bad_frame += 1;
                log::error!("{}: {error}", frame.name);
                continue;
            }
        };
        let obstacles_ms = obstacles_start.elapsed().as_secs_f64() * 1e3;
        let (detections, detector_times) = match detector.as_deref_mut() {
            Some(d) => match d.detect(&view, obstacles.channel_order, &geometry) {
                Ok((detections, times)) => (Some(detections), Some(times)),
                Err(error) => {
                    // The obstacles of the frame still go out; the line has
                    // no detections and the failure is counted.
                    summary.detector_errors += 1;
                    log::error!("{}: detector: {error:#}", frame.name);
                    (None, None)
                }
            },
            None => (None, None),
        };
        let total = start.elapsed().as_secs_f64() * 1e3;
        latencies.record(total);
        summary.processed += 1;
        let line = FrameLine {
            frame: &frame.name,
            timestamp_s: frame.timestamp_s,
            pose: pose.to_row_major(),
            green: GreenJson::from_core(&found.green, found.field_model.as_ref()),
            obstacles: ObstaclesJson::from_core(&found),
            detections,
            timings_ms: Timings {
                obstacles: obstacles_ms,
                obstacle_stages,
                detector: detector_times,
                total,
            },
        };
        let text = serde_json::to_string(&line)?;
        if let Err(error) = sink.send(&text) {
            summary.emit_errors += 1;
            log::error!("{}: JSON line not sent: {error:#}", frame.name);
        }
        if let Some(publisher) = &options.publisher {
            let published = PublishedFrame {
                timestamp_s: frame.timestamp_s,
                obstacles: &line.obstacles,
                detections: line.detections.as_deref(),
            };
            if let Err(error) = publisher.publish(&published) {
                summary.emit_errors += 1;
                log::error!("{}: not published: {error:#}", frame.name);
            }
        }
        if let (Some(dir), true) = (
            &options.out,
            options.overlay_every > 0
                && (summary.processed - 1) % options.overlay_every as u64 == 0,
        ) {
            let mut overlay =
                crate::overlay::draw(&frame.rgb, &geometry, runner.workspace().labels(), &found);
            if let Some(detections) = &line.detections {
                crate::overlay::draw_detections(&mut overlay, detections);
            }
            let path = dir.join("overlays").join(format!("{}.png", frame.name));
            save_rgb_image(&path, &overlay)?;
        }
        if let Some(view) = &options.view {
            view.record(run_stats(&summary, &latencies, Some(text)), true);
            let detections = line.detections;
            if view.wants_snapshot() {
                let detections = detections.as_deref();
                let shot = Snapshot::capture(
                    &frame.name,
                    &frame.rgb,
                    &geometry,
                    &found,
                    detections,
                    &obstacles,
                    runner,
                );
                view.publish(shot);
                unshown = None;
            } else {
                // Frame and boxes move; the obstacles (a large inline
                // struct) are found again at the end, should this frame be
                // the last.
                unshown = Some(Unshown {
                    frame,
                    geometry,
                    detections,
                    config: obstacles,
                });
            }
        }
    }
    if let (Some(view), Some(last)) = (&options.view, unshown) {
        let size = (last.frame.rgb.width(), last.frame.rgb.height());
        if let Some(runner) = runners.iter_mut().find(|r| r.size() == size) {
            // The last frame once more, for its stage images.
            match runner.detect(&last.frame.rgb.view(), &last.geometry, &last.config) {
                Ok(found) => view.publish(Snapshot::capture(
                    &last.frame.name,
                    &last.frame.rgb,
                    &last.geometry,
                    &found,
                    last.detections.as_deref(),
                    &last.config,
                    runner,
                )),
                Err(error) => log::error!("view: the last frame: {error}"),
            }
        }
    }
    sink.flush()?;
    if let Some(publisher) = &options.publisher {
        publisher.finish();
    }
    summary.latency_ms_p50 = latencies.quantile_ms(0.5);
    summary.latency_ms_p95 = latencies.quantile_ms(0.95);
    summary.latency_ms_p99 = latencies.quantile_ms(0.99);
    let stats = source.stats();
    summary.dropped_stale = stats.dropped_stale;
    summary.reconnects = stats.reconnects;
    summary.interrupted = stop.load(Ordering::SeqCst);
    if let PoseSource::Stream { stream, .. } = &options.poses {
        summary.refused_poses = stream.refused();
    }
    Ok(summary)
}

/// A processed frame the view has not been shown.
struct Unshown {
    frame: Frame,
    geometry: CameraGeometry,
    detections: Option<Vec<Detection>>,
    config: ObstacleConfig,
}

/// The view's counts after a frame.
fn run_stats(summary: &RunSummary, latencies: &LatencyHistogram, line: Option<String>) -> RunStats {
    RunStats {
        frames: summary.frames,
        processed: summary.processed,
        skipped: summary.skipped_no_pose + summary.skipped_bad_frame,
        latency_ms: [latencies.quantile_ms(0.5), latencies.quantile_ms(0.95)],
        last_line: line,
    }
}

/// A stop flag set by SIGINT and SIGTERM (installed once per process).
pub fn stop_on_signals() -> Arc<AtomicBool> {
    let stop = Arc::new(AtomicBool::new(false));
    let flag = stop.clone();
    if let Err(error) = ctrlc::set_handler(move || flag.store(true, Ordering::SeqCst)) {
        log::warn!("no SIGINT/SIGTERM handler: {error}");
    }
    stop
}
