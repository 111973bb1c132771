//! Frame sources behind one trait. [`ReplaySource`] replays a directory of
//! PNG/JPEG frames in name order with their sidecars (`NAME.json`, as
//! `pitchvision synth` writes them: the `pose` member, and `timestamp_s` when
//! present; otherwise frames are 1/30 s apart). Live cameras
//! ([`super`]) implement the same trait and run behind
//! [`super::live::LiveSource`] (latest-frame policy, reconnection).
//!
//! A source's error says whether only this frame is bad (the run skips and
//! counts it) or the device is gone (a live source reopens it).

use std::path::{Path, PathBuf};

use anyhow::Context;
use pitchvision_core::{CameraModel, CameraPose};

use crate::camera_info::CameraInfo;

use crate::image_file::{decode_rgb, ImageFileError, RgbImage};
use crate::pose_file::parse_pose;

/// One captured frame.
pub struct Frame {
    /// A name for logs and outputs (the file stem on replay).
    pub name: String,
    /// Capture time, seconds.
    pub timestamp_s: f64,
    /// The RGB pixels.
    pub rgb: RgbImage,
    /// The pose that came with the frame, if any.
    pub pose: Option<CameraPose>,
    /// The camera that came with the frame (its sidecar), if any.
    pub camera: Option<CameraModel>,
    /// The sidecar file its pose and camera were looked for in (replay).
    pub sidecar: Option<std::path::PathBuf>,
}

/// Why a source gave no frame.
#[derive(Debug, thiserror::Error)]
pub enum SourceError {
    /// This frame is unusable (corrupt, truncated, wrong size); the next may be fine.
    #[error("bad frame: {0:#}")]
    BadFrame(anyhow::Error),
    /// The device is gone (unplugged, no frames for too long); it must be reopened.
    #[error("camera lost: {0:#}")]
    Lost(anyhow::Error),
}

/// Counters a source keeps beyond the frames it delivers.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct SourceStats {
    /// Frames captured but replaced by a newer one before they were processed.
    pub dropped_stale: u64,
    /// Times the camera was lost and reopened.
    pub reconnects: u64,
}

/// Where frames come from.
pub trait FrameSource {
    /// The next frame; `Ok(None)` at the end of the source.
    fn next_frame(&mut self) -> Result<Option<Frame>, SourceError>;
    /// A name for logs.
    fn name(&self) -> String;
    /// Drop and reconnect counts (none for a source that never drops).
    fn stats(&self) -> SourceStats {
        SourceStats::default()
    }
}

/// Replay of a directory of frames.
pub struct ReplaySource {
    dir: PathBuf,
    files: Vec<PathBuf>,
    next: usize,
    /// Whether the replay starts again after its last frame.
    looping: bool,
    /// Frames delivered before this pass (looping).
    before: usize,
}

impl ReplaySource {
    /// The frames of `dir` (`*.png`, `*.jpg`, `*.jpeg`, but not `*.labels.png`).
    pub fn open(dir: &Path) -> anyhow::Result<Self> {
        let mut files: Vec<PathBuf> = std::fs::read_dir(dir)
            .with_context(|| format!("cannot read frame directory {}", dir.display()))?
            .filter_map(|e| e.ok().map(|e| e.path()))
            .filter(|p| {
                let name = p.file_name().and_then(|n| n.to_str()).unwrap_or("");
                let lower = name.to_ascii_lowercase();
                (lower.ends_with(".png") || lower.ends_with(".jpg") || lower.ends_with(".jpeg"))
                    && !lower.ends_with(".labels.png")
            })
            .collect();
        files.sort();
        anyhow::ensure!(
            !files.is_empty(),
            "no PNG or JPEG frames in {}",
            dir.display()
        );
        Ok(Self {
            dir: dir.to_owned(),
            files,
            next: 0,
            looping: false,
            before: 0,
        })
    }

    /// The same replay, started again after its last frame, without end
    /// (`run --loop`); a frame without a sidecar time keeps counting on at
    /// 30 frames a second.
    pub fn looping(mut self) -> Self {
        self.looping = true;
        self
    }
}

impl FrameSource for ReplaySource {
    fn next_frame(&mut self) -> Result<Option<Frame>, SourceError> {
        self.read_next().map_err(SourceError::BadFrame)
    }

    fn name(&self) -> String {
        format!("dir:{}", self.dir.display())
    }
}

impl ReplaySource {
    fn read_next(&mut self) -> anyhow::Result<Option<Frame>> {
        if self.looping && self.next == self.files.len() {
            self.before += self.files.len();
            self.next = 0;
        }
        let Some(path) = self.files.get(self.next).cloned() else {
            return Ok(None);
        };
        let index = self.before + self.next;
        self.next += 1;
        let image = std::fs::read(&path).map_err(|source| ImageFileError::Read {
            path: path.clone(),
            source,
        })?;
        let sidecar = path.with_extension("json");
        let text = if sidecar.is_file() {
            Some(
                std::fs::read_to_string(&sidecar)
                    .with_context(|| format!("cannot read {}", sidecar.display()))?,
            )
        } else {
            None
        };
        replay_frame(&path, index, &image, text.as_deref()).map(Some)
    }
}

/// The frame a replay delivers for the image file `path`, from the file's
/// bytes and its sidecar's text (`None`: no sidecar), the `index`-th of the
/// replay. A sidecar's pose or camera that is refused is logged and left
/// out (the frame then runs without it); a sidecar that is not JSON, or an
/// image that does not decode, is an error naming its file.
pub fn replay_frame(
    path: &Path,
    index: usize,
    image: &[u8],
    sidecar_text: Option<&str>,
) -> anyhow::Result<Frame> {
    let name = path
        .file_stem()
        .and_then(|s| s.to_str())
        .unwrap_or("frame")
        .to_owned();
    let rgb = decode_rgb(path, image)?;
    let sidecar = path.with_extension("json");
    let (pose, timestamp, camera) = match sidecar_text {
        Some(text) => {
            let value: serde_json::Value = serde_json::from_str(text)
                .with_context(|| format!("sidecar {}", sidecar.display()))?;
            let pose = match parse_pose(text) {
                Ok(pose) => Some(pose),
                Err(error) => {
                    log::warn!("{}: {:#}", sidecar.display(), anyhow::Error::from(error));
                    None
                }
            };
            let camera = value
                .get("camera")
                .map(|_| CameraInfo::from_yaml(text).and_then(|c| c.to_model()));
            let camera = match camera {
                Some(Ok(camera)) => Some(camera),
                Some(Err(error)) => {
                    log::warn!(
                        "{}: camera: {:#}",
                        sidecar.display(),
                        anyhow::Error::from(error)
                    );
                    None
                }
                None => None,
            };
            (
                pose,
                value.get("timestamp_s").and_then(|t| t.as_f64()),
                camera,
            )
        }
        None => (None, None, None),
    };
    Ok(Frame {
        name,
        timestamp_s: timestamp.unwrap_or(index as f64 / 30.0),
        rgb,
        pose,
        camera,
        sidecar: Some(sidecar),
    })
}
