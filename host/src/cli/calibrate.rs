//! `calibrate`: a venue's green thresholds from sample frames, for the
//! field model or fixed.

use std::io::Write;
use std::path::{Path, PathBuf};

use clap::Args;
use pitchvision_core::obstacle::stages::colour::GreenThresholds;
use pitchvision_core::obstacle::stages::field_colour::GreenSource;
use pitchvision_core::obstacle::GreenMode;
use pitchvision_core::ChannelOrder;

use super::load_geometry;
use crate::calibrate;
use crate::image_file::load_rgb;

#[derive(Debug, Args)]
pub(super) struct CalibrateArgs {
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
    /// The green mode written: `auto` (the field model, the venue's
    /// thresholds seeding frames that show no field colour) or `fixed`
    /// (the venue's thresholds on every frame).
    #[arg(long, default_value = "auto")]
    mode: String,
}

pub(super) fn run_calibrate(args: &CalibrateArgs, out: &mut dyn Write) -> anyhow::Result<()> {
    let order = match args.channel_order.as_str() {
        "rgb" => ChannelOrder::Rgb,
        "bgr" => ChannelOrder::Bgr,
        other => anyhow::bail!("--channel-order must be rgb or bgr, not {other:?}"),
    };
    let mode = match args.mode.as_str() {
        "auto" => GreenMode::Auto,
        "fixed" => GreenMode::Fixed,
        other => anyhow::bail!("--mode must be auto or fixed, not {other:?}"),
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
    calibrate::write_config(&args.out, &venue, mode, samples.len())?;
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
        "[green] mode {}, H {}..{}, S {}..{}, V {}..{} → {}",
        args.mode,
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
