//! `detect`: the ONNX detector on one frame, its boxes placed on the field.

use std::io::Write;
use std::path::PathBuf;

use anyhow::Context;
use clap::Args;
use pitchvision_core::ChannelOrder;

use super::{ensure_containment, load_geometry};
use crate::detector::{Detector, DetectorConfig, DEFAULT_CONTAINMENT};
use crate::image_file::{load_rgb, save_rgb_image};
use crate::overlay;

#[derive(Debug, Args)]
pub(super) struct DetectArgs {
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

pub(super) fn detect(args: &DetectArgs, out: &mut dyn Write) -> anyhow::Result<()> {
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
