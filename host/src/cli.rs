//! The `pitchvision` command line. Each subcommand parses its inputs, calls the
//! core, and writes results; errors name the file or field at fault.

use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

use anyhow::Context;
use clap::{Args, Parser, Subcommand};
use pitchvision_core::{CameraGeometry, CameraModel, CameraPose, HorizonCrossing, ScaleGridConfig};

use crate::camera_info::load_camera;
use crate::maps::ScaleMaps;
use crate::npy;
use crate::pose_file::load_pose;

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
    ScaleMap(ScaleMapArgs),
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
    let (width, height) = (maps.width as usize, maps.height as usize);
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
