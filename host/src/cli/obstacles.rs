//! `scale-map` and `obstacles`: the geometry and the classical obstacle
//! pipeline on one frame, with every stage written out on request.

use std::io::Write;
use std::path::{Path, PathBuf};

use anyhow::Context;
use clap::Args;
use pitchvision_core::obstacle::ObstacleConfig;
use pitchvision_core::{CameraGeometry, HorizonCrossing, ScaleGridConfig};

use super::load_geometry;
use crate::image_file::{load_rgb, save_grey, save_rgb_image, RgbImage};
use crate::maps::ScaleMaps;
use crate::obstacle_config::load_detector_config;
use crate::obstacles::{HostObstacles, ObstacleRunner};
use crate::report::{GreenJson, ObstaclesJson};
use crate::{npy, overlay, stage_images};

#[derive(Debug, Args)]
pub(super) struct ScaleMapArgs {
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

#[derive(Debug, Args)]
pub(super) struct FrameArgs {
    /// The frame, PNG or JPEG, of the camera's size.
    pub(super) frame: PathBuf,
    /// ROS camera_info YAML file.
    #[arg(long)]
    pub(super) camera: PathBuf,
    /// POSE.json of the frame.
    #[arg(long)]
    pub(super) pose: PathBuf,
    /// DETECTOR.toml (defaults when absent).
    #[arg(long)]
    pub(super) config: Option<PathBuf>,
}

#[derive(Debug, Args)]
pub(super) struct ObstaclesArgs {
    #[command(flatten)]
    input: FrameArgs,
    /// Print one JSON object instead of text.
    #[arg(long)]
    json: bool,
    /// Write every stage into DIR: green.png (whole frame), field_model.png
    /// (its cells, white where field, in [green] mode = "auto"), opened.png,
    /// distance.npy, survivors.png, overlay.png. Above the processed band
    /// (a few rows over the horizon) opened.png is black and distance.npy NaN.
    #[arg(long, value_name = "DIR")]
    dump_stages: Option<PathBuf>,
    /// Threads of the obstacle detector's pixel stages (strips of rows;
    /// the same result on any number).
    #[arg(long, default_value_t = 1)]
    threads: usize,
}

pub(super) fn scale_map(args: &ScaleMapArgs, out: &mut dyn Write) -> anyhow::Result<()> {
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
pub(super) struct LoadedFrame {
    pub(super) frame: RgbImage,
    pub(super) geometry: CameraGeometry,
    pub(super) config: ObstacleConfig,
}

pub(super) fn load_frame(args: &FrameArgs) -> anyhow::Result<LoadedFrame> {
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

pub(super) fn obstacles(args: &ObstaclesArgs, out: &mut dyn Write) -> anyhow::Result<()> {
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
            "green": GreenJson::from_core(&found.green, found.field_model.as_ref()),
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

pub(super) fn dump_stages(
    dir: &Path,
    frame: &RgbImage,
    geometry: &CameraGeometry,
    config: &ObstacleConfig,
    runner: &ObstacleRunner,
    found: &HostObstacles,
) -> anyhow::Result<()> {
    std::fs::create_dir_all(dir).with_context(|| format!("cannot create {}", dir.display()))?;
    let (width, height) = (frame.width(), frame.height());
    let model = runner.field_model();
    let green = stage_images::green(frame, found, model.as_ref(), config)?;
    save_grey(&dir.join("green.png"), width, height, green)?;
    if let Some(model) = model.filter(|_| found.field_model.is_some()) {
        let cells = stage_images::field_cells(&model, width, height)?;
        save_grey(&dir.join("field_model.png"), width, height, cells)?;
    }
    let workspace = runner.workspace();
    save_grey(
        &dir.join("opened.png"),
        width,
        height,
        workspace.mask().to_vec(),
    )?;
    let distance = stage_images::distance_px(workspace.distance(), width, found.band_start_row);
    npy::write_f32(
        &dir.join("distance.npy"),
        width as usize,
        height as usize,
        &distance,
    )?;
    let distance_grey = stage_images::distance_grey(&distance);
    save_grey(&dir.join("distance.png"), width, height, distance_grey)?;
    let survivors = stage_images::survivors(workspace.labels());
    save_grey(&dir.join("survivors.png"), width, height, survivors)?;
    let overlay = overlay::draw(frame, geometry, runner.workspace().labels(), found);
    save_rgb_image(&dir.join("overlay.png"), &overlay)?;
    log::info!("stages written to {}", dir.display());
    Ok(())
}
