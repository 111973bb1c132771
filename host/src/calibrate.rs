//! `pitchvision calibrate`: a venue's green thresholds from sample frames.
//! By default they are written for the field model (`[green] mode =
//! "auto"`), which estimates each frame's field colour itself and takes the
//! venue's thresholds where a frame shows none; `--mode fixed` writes them
//! as the fixed thresholds of every frame, for a team that wants the
//! paper's filter at set-up.
//!
//! Each frame's field colour is estimated by the core
//! ([`field_colour::estimate`], from the scale grid's first ground row
//! down); the venue's thresholds are the median of each bound over the
//! frames whose estimate was accepted, so one odd frame does not move them.
//! Frames whose estimate fell back are reported and left out; with none
//! left it is an error.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use anyhow::Context;
use pitchvision_core::obstacle::stages::colour::{green_share, GreenThresholds};
use pitchvision_core::obstacle::stages::field_colour::{self, FieldColour, GreenSource};
use pitchvision_core::obstacle::{GreenMode, ObstacleConfig};
use pitchvision_core::{CameraGeometry, ChannelOrder, MapTransform};

use crate::image_file::RgbImage;
use crate::maps::HostScaleGrid;

/// One sample frame with its geometry.
pub struct Sample {
    /// The frame's file, for the report.
    pub path: PathBuf,
    /// The frame.
    pub frame: RgbImage,
    /// Its camera and pose.
    pub geometry: CameraGeometry,
}

/// What the calibration found on one frame.
pub struct FrameReport {
    /// The frame's file.
    pub path: PathBuf,
    /// Its own estimate.
    pub estimate: FieldColour,
    /// Share of the pixels below its first ground row that the venue's
    /// thresholds call green.
    pub green_share: f64,
}

/// The venue's thresholds from `samples`, and a report per frame.
pub fn calibrate(
    samples: &[Sample],
    order: ChannelOrder,
    configured: &GreenThresholds,
) -> anyhow::Result<(GreenThresholds, Vec<FrameReport>)> {
    let mut grid: Box<HostScaleGrid> = Box::default();
    let mut estimates = Vec::new();
    for sample in samples {
        let i = sample.geometry.model().intrinsics();
        anyhow::ensure!(
            (sample.frame.width(), sample.frame.height()) == (i.width, i.height),
            "frame {} is {}×{} but its camera is {}×{}",
            sample.path.display(),
            sample.frame.width(),
            sample.frame.height(),
            i.width,
            i.height
        );
        grid.compute(
            &sample.geometry,
            i.width,
            i.height,
            MapTransform::IDENTITY,
            ObstacleConfig::default().grid_config(),
        )
        .with_context(|| format!("scale grid of {}", sample.path.display()))?;
        let first_row = grid.first_ground_row().unwrap_or(i.height);
        let estimate = field_colour::estimate(&sample.frame, order, first_row, configured);
        estimates.push((first_row, estimate));
    }
    let accepted: Vec<GreenThresholds> = estimates
        .iter()
        .filter(|(_, e)| matches!(e.source, GreenSource::Estimated { .. }))
        .map(|(_, e)| e.thresholds)
        .collect();
    anyhow::ensure!(
        !accepted.is_empty(),
        "no frame shows a field colour (every estimate fell back): take frames that look at the field"
    );
    let bounds: Vec<[u8; 6]> = accepted.iter().map(GreenThresholds::to_array).collect();
    let venue = GreenThresholds::from_array(core::array::from_fn(|i| {
        let mut values: Vec<u8> = bounds.iter().map(|b| b[i]).collect();
        values.sort_unstable();
        values[values.len() / 2]
    }));
    // Medians of ordered bounds taken separately can cross only if the
    // frames disagree wildly; refuse rather than write nonsense.
    anyhow::ensure!(
        venue.is_valid(),
        "the frames disagree on the field colour ({venue:?}): calibrate each venue on its own"
    );
    let reports = samples
        .iter()
        .zip(estimates)
        .map(|(sample, (first_row, estimate))| {
            let (green, pixels) = green_share(&sample.frame, &venue, order, first_row);
            FrameReport {
                path: sample.path.clone(),
                estimate,
                green_share: green as f64 / pixels.max(1) as f64,
            }
        })
        .collect();
    Ok((venue, reports))
}

/// The `[green]` table of a DETECTOR.toml with the venue's thresholds, in
/// `mode`: the field model's fallback seed (auto) or every frame's
/// thresholds (fixed).
pub fn config_text(thresholds: &GreenThresholds, mode: GreenMode, frames: usize) -> String {
    let mut text = String::new();
    let _ = writeln!(
        text,
        "# Written by `pitchvision calibrate` from {frames} frames: the median of each\n\
         # bound of the frames' estimated field colour (OpenCV HSV units)."
    );
    let mode = match mode {
        GreenMode::Auto => {
            let _ = writeln!(
                text,
                "# The field model estimates each frame's field colour; these bounds\n\
                 # seed a frame that shows none."
            );
            "auto"
        }
        GreenMode::Fixed => "fixed",
    };
    let _ = writeln!(text, "[green]\nmode = \"{mode}\"");
    let keys = ["h_min", "h_max", "s_min", "s_max", "v_min", "v_max"];
    for (key, value) in keys.iter().zip(thresholds.to_array()) {
        let _ = writeln!(text, "{key} = {value}");
    }
    text
}

/// Writes [`config_text`] to `path`.
pub fn write_config(
    path: &Path,
    thresholds: &GreenThresholds,
    mode: GreenMode,
    frames: usize,
) -> anyhow::Result<()> {
    std::fs::write(path, config_text(thresholds, mode, frames))
        .with_context(|| format!("cannot write {}", path.display()))
}
