//! The live view of `pitchvision run --view ADDR`: a page in the browser
//! with the latest frame's overlay, every stage image, the timings, and the
//! field-colour settings to tune at the venue.
//!
//! | request | answer |
//! |---|---|
//! | `GET /` | the page ([`PAGE`]) |
//! | `GET /events` | server-sent events: `data: N` when frame N is ready |
//! | `GET /frame.jpg` | the latest overlay (obstacles, objects, detections), JPEG |
//! | `GET /stage/NAME.png` | a stage image of the latest frame ([`stage_images::STAGES`]), or `frame`, the camera's |
//! | `GET /api/stats` | counts, latencies, frame rate and the latest JSON line; `?after=N` waits for frame N + 1 (a long poll) |
//! | `GET /api/config` | the config the next frame runs with, as DETECTOR.toml |
//! | `PUT /api/config` | a DETECTOR.toml: checked, then used from the next frame; `400` with the one-line error otherwise, and nothing changes |
//!
//! **Refresh**: server-sent events. The page needs one way only (the
//! server says a frame is ready); SSE is plain HTTP, the browser reconnects
//! by itself, and the images are then ordinary requests, so a page fetches
//! only the frames it shows and a slow page simply shows fewer.
//!
//! **Cost**: the pipeline copies a frame's stage buffers into a
//! [`Snapshot`] only while a page is open (an event stream, or a request in
//! the last [`VIEWER_TIMEOUT`]), at most every [`SNAPSHOT_INTERVAL`]. The
//! JPEG and PNG encodes run on the connection's thread, one per image a
//! page asks for. Publishing is a lock and a pointer swap: the pipeline
//! never waits on a client.
//!
//! **Safety**: it binds to loopback unless given an address; it never reads
//! a file named by a request (the page is compiled in, the images are made
//! from memory); heads and bodies are bounded ([`http::MAX_HEAD`],
//! [`http::MAX_BODY`]); connections time out and are at most
//! [`MAX_CONNECTIONS`] at a time.

pub mod http;

use std::io::{Read, Write};
use std::net::{SocketAddr, TcpListener, TcpStream};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::{Arc, Condvar, Mutex, MutexGuard};
use std::time::{Duration, Instant};

use anyhow::Context;
use image::ImageEncoder;
use pitchvision_core::obstacle::stages::field_model::{FieldModelStorage, HOST_CELLS};
use pitchvision_core::obstacle::ObstacleConfig;
use pitchvision_core::CameraGeometry;

use crate::detector::Detection;
use crate::image_file::RgbImage;
use crate::obstacle_config::{config_text, parse_detector_config};
use crate::obstacles::{HostObstacles, ObstacleRunner};
use crate::{overlay, stage_images};

/// The address `--view` takes without one: loopback only.
pub const DEFAULT_ADDRESS: &str = "127.0.0.1:8080";
/// The page.
pub const PAGE: &str = include_str!("page.html");
/// Connections served at once; more get `503`.
pub const MAX_CONNECTIONS: usize = 16;
/// A page counts as open this long after its last request.
pub const VIEWER_TIMEOUT: Duration = Duration::from_secs(3);
/// Shortest time between two snapshots.
pub const SNAPSHOT_INTERVAL: Duration = Duration::from_millis(50);
/// How long a connection may take to send its request or read the answer.
const IO_TIMEOUT: Duration = Duration::from_secs(5);
/// An event stream sends a comment this often when no frame comes, so a
/// closed page is noticed.
const KEEP_ALIVE: Duration = Duration::from_secs(5);
/// Most bytes read and dropped after refusing a request, so that the
/// client receives the refusal.
const DRAIN_LIMIT: u64 = 1 << 20;
/// JPEG quality of `/frame.jpg`.
const JPEG_QUALITY: u8 = 85;

/// One processed frame, as the view shows it: the frame, its results and
/// copies of the stage buffers the images are made from.
pub struct Snapshot {
    /// The frame's name.
    pub name: String,
    /// The frame.
    pub frame: RgbImage,
    /// Its camera and pose.
    pub geometry: CameraGeometry,
    /// The obstacle detector's result.
    pub found: HostObstacles,
    /// The detector's boxes, if one ran.
    pub detections: Option<Vec<Detection>>,
    /// The config the frame ran with.
    pub config: ObstacleConfig,
    /// The opened green mask.
    pub opened: Vec<u8>,
    /// The distance to green, 1/5 px.
    pub distance: Vec<u16>,
    /// Cluster labels of the survivors.
    pub labels: Vec<u16>,
    /// The field model the frame was filtered with, if any.
    pub field_model: Option<Box<FieldModelStorage<HOST_CELLS>>>,
}

impl Snapshot {
    /// Copies what the images need from the runner that just processed
    /// `frame`.
    pub fn capture(
        name: &str,
        frame: &RgbImage,
        geometry: &CameraGeometry,
        found: &HostObstacles,
        detections: Option<&[Detection]>,
        config: &ObstacleConfig,
        runner: &ObstacleRunner,
    ) -> Self {
        let workspace = runner.workspace();
        Self {
            name: name.to_owned(),
            frame: frame.clone(),
            geometry: *geometry,
            found: found.clone(),
            detections: detections.map(<[Detection]>::to_vec),
            config: *config,
            opened: workspace.mask().to_vec(),
            distance: workspace.distance().to_vec(),
            labels: workspace.labels().to_vec(),
            field_model: found
                .field_model
                .is_some()
                .then(|| runner.field_model_copy())
                .flatten(),
        }
    }

    /// The overlay: obstacle points, objects and detections on the frame.
    pub fn overlay(&self) -> RgbImage {
        let mut image = overlay::draw(&self.frame, &self.geometry, &self.labels, &self.found);
        if let Some(detections) = &self.detections {
            overlay::draw_detections(&mut image, detections);
        }
        image
    }

    /// A stage image as PNG, by its name in [`stage_images::STAGES`], or
    /// `frame` (the camera's image); `None` for another name, or the field
    /// model's where the frame had none.
    pub fn stage_png(&self, name: &str) -> anyhow::Result<Option<Vec<u8>>> {
        let (width, height) = (self.frame.width(), self.frame.height());
        let model = self
            .field_model
            .as_ref()
            .and_then(|storage| storage.model());
        let grey = match name {
            "green" => stage_images::green(&self.frame, &self.found, model.as_ref(), &self.config)?,
            "field_model" => match &model {
                Some(model) => stage_images::field_cells(model, width, height)?,
                None => return Ok(None),
            },
            "opened" => self.opened.clone(),
            "distance" => stage_images::distance_grey(&stage_images::distance_px(
                &self.distance,
                width,
                self.found.band_start_row,
            )),
            "survivors" => stage_images::survivors(&self.labels),
            "frame" => {
                let frame = self.frame.as_slice();
                return Ok(Some(encode_png(frame, width, height, true)?));
            }
            "clusters" => {
                let image = stage_images::clusters(&self.labels, width, height)?;
                return Ok(Some(encode_png(image.as_slice(), width, height, true)?));
            }
            _ => return Ok(None),
        };
        Ok(Some(encode_png(&grey, width, height, false)?))
    }
}

fn encode_png(data: &[u8], width: u32, height: u32, rgb: bool) -> anyhow::Result<Vec<u8>> {
    let mut out = Vec::new();
    let colour = if rgb {
        image::ExtendedColorType::Rgb8
    } else {
        image::ExtendedColorType::L8
    };
    image::codecs::png::PngEncoder::new(&mut out).write_image(data, width, height, colour)?;
    Ok(out)
}

fn encode_jpeg(image: &RgbImage) -> anyhow::Result<Vec<u8>> {
    let mut out = Vec::new();
    image::codecs::jpeg::JpegEncoder::new_with_quality(&mut out, JPEG_QUALITY).encode(
        image.as_slice(),
        image.width(),
        image.height(),
        image::ExtendedColorType::Rgb8,
    )?;
    Ok(out)
}

/// What the pipeline tells the view about the run, besides snapshots.
#[derive(Clone, Debug, Default)]
pub struct RunStats {
    /// Frames the source delivered.
    pub frames: u64,
    /// Frames processed.
    pub processed: u64,
    /// Frames skipped (no pose, bad frame).
    pub skipped: u64,
    /// Median and 95th percentile latency, ms.
    pub latency_ms: [f64; 2],
    /// The latest frame's JSON line (`pitchvision run`'s output).
    pub last_line: Option<String>,
}

struct Latest {
    snapshot: Option<Arc<Snapshot>>,
    seq: u64,
    at: Option<Instant>,
    /// Config changes the pipeline had taken when it ran the snapshot's
    /// frame.
    changes: usize,
}

/// What the pipeline and the connections share.
pub struct ViewState {
    latest: Mutex<Latest>,
    ready: Condvar,
    /// The config the next frame runs with, and whether the pipeline has
    /// yet to take it.
    config: Mutex<(ObstacleConfig, bool)>,
    stats: Mutex<RunStats>,
    /// Frame times of the last processed frames, for the rate.
    times: Mutex<std::collections::VecDeque<Instant>>,
    last_request: Mutex<Option<Instant>>,
    streams: AtomicUsize,
    connections: AtomicUsize,
    config_changes: AtomicUsize,
    /// Config changes the pipeline has taken.
    taken: AtomicUsize,
}

fn lock<T>(mutex: &Mutex<T>) -> MutexGuard<'_, T> {
    // A connection thread that panicked left its data whole: go on.
    mutex
        .lock()
        .unwrap_or_else(|poisoned| poisoned.into_inner())
}

impl ViewState {
    /// A view whose first frames run with `config`.
    pub fn new(config: ObstacleConfig) -> Self {
        Self {
            latest: Mutex::new(Latest {
                snapshot: None,
                seq: 0,
                at: None,
                changes: 0,
            }),
            ready: Condvar::new(),
            config: Mutex::new((config, false)),
            stats: Mutex::new(RunStats::default()),
            times: Mutex::new(std::collections::VecDeque::new()),
            last_request: Mutex::new(None),
            streams: AtomicUsize::new(0),
            connections: AtomicUsize::new(0),
            config_changes: AtomicUsize::new(0),
            taken: AtomicUsize::new(0),
        }
    }

    /// Whether a page is open and a snapshot is due: the pipeline calls
    /// this after each frame and captures only then.
    pub fn wants_snapshot(&self) -> bool {
        let open = self.streams.load(Ordering::Relaxed) > 0
            || lock(&self.last_request).is_some_and(|at| at.elapsed() < VIEWER_TIMEOUT);
        open && lock(&self.latest)
            .at
            .is_none_or(|at| at.elapsed() >= SNAPSHOT_INTERVAL)
    }

    /// Makes `snapshot` the latest frame and wakes the event streams. The
    /// pipeline's thread calls this after the frame it took its config
    /// for, so the frame ran with the changes taken so far.
    pub fn publish(&self, snapshot: Snapshot) {
        let mut latest = lock(&self.latest);
        latest.snapshot = Some(Arc::new(snapshot));
        latest.seq += 1;
        latest.at = Some(Instant::now());
        latest.changes = self.taken.load(Ordering::SeqCst);
        drop(latest);
        self.ready.notify_all();
    }

    /// Whether any frame was published.
    pub fn has_frame(&self) -> bool {
        lock(&self.latest).snapshot.is_some()
    }

    /// The counts after a frame; `processed` marks a processed one (for the
    /// frame rate).
    pub fn record(&self, stats: RunStats, processed: bool) {
        *lock(&self.stats) = stats;
        if processed {
            let mut times = lock(&self.times);
            times.push_back(Instant::now());
            while times.len() > 30 {
                times.pop_front();
            }
        }
    }

    /// A config sent since the last call, to run from this frame on.
    pub fn take_config(&self) -> Option<ObstacleConfig> {
        let mut config = lock(&self.config);
        let taken = std::mem::take(&mut config.1).then_some(config.0);
        if taken.is_some() {
            self.taken.fetch_add(1, Ordering::SeqCst);
        }
        taken
    }

    /// The latest snapshot; before the first, the first within a second
    /// (a request makes snapshots wanted).
    fn latest(&self) -> Option<Arc<Snapshot>> {
        if !self.has_frame() {
            self.wait_after(0, Duration::from_secs(1));
        }
        lock(&self.latest).snapshot.clone()
    }

    /// Waits up to `timeout` for a frame after `seen`; the latest number.
    fn wait_after(&self, seen: u64, timeout: Duration) -> u64 {
        let latest = lock(&self.latest);
        let (latest, _) = self
            .ready
            .wait_timeout_while(latest, timeout, |latest| latest.seq <= seen)
            .unwrap_or_else(|poisoned| poisoned.into_inner());
        latest.seq
    }

    fn stats_json(&self) -> String {
        let stats = lock(&self.stats).clone();
        let times = lock(&self.times);
        let rate = match (times.front(), times.back()) {
            (Some(first), Some(last)) if times.len() > 1 && last > first => {
                (times.len() - 1) as f64 / (*last - *first).as_secs_f64()
            }
            _ => 0.0,
        };
        drop(times);
        let config = lock(&self.config).0;
        let (frame_seq, frame_changes) = {
            let latest = lock(&self.latest);
            (latest.seq, latest.changes)
        };
        let last_line: serde_json::Value = stats
            .last_line
            .as_deref()
            .and_then(|line| serde_json::from_str(line).ok())
            .unwrap_or(serde_json::Value::Null);
        serde_json::json!({
            "frames": stats.frames,
            "processed": stats.processed,
            "skipped": stats.skipped,
            "latency_ms_p50": stats.latency_ms[0],
            "latency_ms_p95": stats.latency_ms[1],
            "frame_rate_hz": rate,
            "frame_seq": frame_seq,
            "config_changes": self.config_changes.load(Ordering::SeqCst),
            "frame_config_changes": frame_changes,
            "green_mode": match config.green_mode {
                pitchvision_core::obstacle::GreenMode::Auto => "auto",
                pitchvision_core::obstacle::GreenMode::Fixed => "fixed",
            },
            "last": last_line,
        })
        .to_string()
    }
}

/// A running view: its address and the shared state.
pub struct ViewServer {
    address: SocketAddr,
    state: Arc<ViewState>,
}

impl ViewServer {
    /// Binds `address` (`HOST:PORT`; port 0 picks one) and serves from a
    /// thread of its own, the first frames running with `config`.
    pub fn start(address: &str, config: ObstacleConfig) -> anyhow::Result<Self> {
        let listener = TcpListener::bind(address)
            .with_context(|| format!("--view: cannot listen on {address}"))?;
        let address = listener.local_addr()?;
        let state = Arc::new(ViewState::new(config));
        let shared = state.clone();
        std::thread::Builder::new()
            .name("view".into())
            .spawn(move || accept(listener, shared))
            .context("cannot start the view's thread")?;
        Ok(Self { address, state })
    }

    /// The address it listens on.
    pub fn address(&self) -> SocketAddr {
        self.address
    }

    /// The state the pipeline publishes to.
    pub fn state(&self) -> Arc<ViewState> {
        self.state.clone()
    }
}

fn accept(listener: TcpListener, state: Arc<ViewState>) {
    for stream in listener.incoming() {
        let Ok(mut stream) = stream else {
            continue;
        };
        if state.connections.fetch_add(1, Ordering::SeqCst) >= MAX_CONNECTIONS {
            state.connections.fetch_sub(1, Ordering::SeqCst);
            let _ = stream.set_write_timeout(Some(IO_TIMEOUT));
            let _ = http::respond(&mut stream, 503, "text/plain", b"too many connections\n");
            continue;
        }
        let state = state.clone();
        let spawned = std::thread::Builder::new()
            .name("view connection".into())
            .spawn(move || {
                serve(&mut stream, &state);
                state.connections.fetch_sub(1, Ordering::SeqCst);
            });
        if let Err(error) = spawned {
            log::warn!("view: no thread for a connection: {error}");
        }
    }
}

fn serve(stream: &mut TcpStream, state: &ViewState) {
    let _ = stream.set_read_timeout(Some(IO_TIMEOUT));
    let _ = stream.set_write_timeout(Some(IO_TIMEOUT));
    let request = match http::read_request(stream) {
        Ok(request) => request,
        Err(error) => {
            if let Some((status, text)) = error.response() {
                let _ = http::respond(stream, status, "text/plain", format!("{text}\n").as_bytes());
                // Closing with unread input would reset the connection
                // before the client reads the answer: read a bounded rest.
                let _ = stream.shutdown(std::net::Shutdown::Write);
                let _ = stream.set_read_timeout(Some(Duration::from_millis(500)));
                let _ = std::io::copy(&mut (&*stream).take(DRAIN_LIMIT), &mut std::io::sink());
            }
            return;
        }
    };
    *lock(&state.last_request) = Some(Instant::now());
    if (request.method.as_str(), request.path.as_str()) == ("GET", "/events") {
        events(stream, state);
        return;
    }
    let (status, content_type, body) = match answer(&request, state) {
        Ok(answer) => answer,
        Err(error) => (500, "text/plain", format!("{error:#}\n").into_bytes()),
    };
    let _ = http::respond(stream, status, content_type, &body);
}

type Answer = (u16, &'static str, Vec<u8>);

fn text(status: u16, text: &str) -> Answer {
    (
        status,
        "text/plain; charset=utf-8",
        format!("{text}\n").into_bytes(),
    )
}

fn answer(request: &http::Request, state: &ViewState) -> anyhow::Result<Answer> {
    let path = request.path.as_str();
    let method = request.method.as_str();
    let known = path == "/"
        || path == "/frame.jpg"
        || path == "/api/stats"
        || path == "/api/config"
        || path.starts_with("/stage/");
    if !known {
        return Ok(text(404, "not found"));
    }
    match (method, path) {
        ("GET", "/") => Ok((200, "text/html; charset=utf-8", PAGE.as_bytes().to_vec())),
        ("GET", "/api/stats") => {
            // `?after=N`: a long poll, answered once frame N + 1 is ready
            // (or after the keep-alive time).
            let after = request
                .query
                .split('&')
                .find_map(|pair| pair.strip_prefix("after="))
                .and_then(|n| n.parse().ok());
            if let Some(after) = after {
                let _waiting = Watching::new(&state.streams);
                state.wait_after(after, KEEP_ALIVE);
            }
            Ok((200, "application/json", state.stats_json().into_bytes()))
        }
        ("GET", "/api/config") => {
            let config = lock(&state.config).0;
            Ok((
                200,
                "text/plain; charset=utf-8",
                config_text(&config).into_bytes(),
            ))
        }
        ("PUT", "/api/config") => {
            let Ok(body) = std::str::from_utf8(&request.body) else {
                return Ok(text(400, "the config is not UTF-8"));
            };
            match parse_detector_config(body) {
                Ok(config) => {
                    // Under the config's lock, so the count and the config
                    // change together.
                    let mut running = lock(&state.config);
                    *running = (config, true);
                    state.config_changes.fetch_add(1, Ordering::SeqCst);
                    drop(running);
                    Ok(text(200, "applied from the next frame"))
                }
                Err(error) => Ok(text(400, &error.to_string())),
            }
        }
        ("GET", "/frame.jpg") => match state.latest() {
            Some(snapshot) => Ok((200, "image/jpeg", encode_jpeg(&snapshot.overlay())?)),
            None => Ok(text(404, "no frame yet")),
        },
        ("GET", stage) => {
            let name = stage
                .strip_prefix("/stage/")
                .and_then(|rest| rest.strip_suffix(".png"))
                .unwrap_or_default();
            let Some(snapshot) = state.latest() else {
                return Ok(text(404, "no frame yet"));
            };
            match snapshot.stage_png(name)? {
                Some(png) => Ok((200, "image/png", png)),
                None => Ok(text(404, "no such stage in this frame")),
            }
        }
        _ => Ok(text(405, "method not allowed")),
    }
}

/// A page waiting for frames (an event stream, a long poll), counted while
/// it lives: snapshots are wanted meanwhile.
struct Watching<'a>(&'a AtomicUsize);

impl<'a> Watching<'a> {
    fn new(count: &'a AtomicUsize) -> Self {
        count.fetch_add(1, Ordering::SeqCst);
        Self(count)
    }
}

impl Drop for Watching<'_> {
    fn drop(&mut self) {
        self.0.fetch_sub(1, Ordering::SeqCst);
    }
}

fn events(stream: &mut TcpStream, state: &ViewState) {
    let _open = Watching::new(&state.streams);
    let head = "HTTP/1.1 200 OK\r\nContent-Type: text/event-stream\r\nCache-Control: no-store\r\n\
                Connection: close\r\n\r\n";
    if stream.write_all(head.as_bytes()).is_err() {
        return;
    }
    let mut seen = 0;
    loop {
        let seq = state.wait_after(seen, KEEP_ALIVE);
        let message = if seq > seen {
            seen = seq;
            format!("data: {seq}\n\n")
        } else {
            ": waiting\n\n".to_owned()
        };
        if stream
            .write_all(message.as_bytes())
            .and_then(|()| stream.flush())
            .is_err()
        {
            return;
        }
    }
}

#[cfg(test)]
mod tests;
