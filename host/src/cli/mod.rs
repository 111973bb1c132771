//! The `pitchvision` command line. Each subcommand parses its inputs, calls the
//! core, and writes results; errors name the file or field at fault. One
//! module per command (or pair of commands on one frame): its arguments and
//! what it does.

mod bench;
mod calibrate;
mod detect;
mod eval;
mod obstacles;
mod pipeline;
mod synth;

use std::io::Write;
use std::path::Path;
use std::process::ExitCode;

use anyhow::Context;
use clap::{Parser, Subcommand};
use pitchvision_core::{CameraGeometry, CameraModel, CameraPose};

use crate::camera_info::load_camera;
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
    #[command(allow_negative_numbers = true)]
    ScaleMap(obstacles::ScaleMapArgs),
    /// Detect obstacles in one frame with the classical pipeline and print the
    /// obstacle points and the free-space summary.
    #[command(allow_negative_numbers = true)]
    Obstacles(obstacles::ObstaclesArgs),
    /// Time the obstacle pipeline per stage on one frame (median, single thread).
    #[command(allow_negative_numbers = true)]
    Bench(bench::BenchArgs),
    /// Render synthetic RoboCup frames with exact ground truth (PNG, JSON
    /// sidecars, YOLO labels, COCO annotations, per-pixel class images).
    #[command(allow_negative_numbers = true)]
    Synth(synth::SynthArgs),
    /// Detect balls, goal posts and robots with an ONNX model (RGB or RGB-S)
    /// and place them on the field.
    #[command(allow_negative_numbers = true)]
    Detect(detect::DetectArgs),
    /// Run the pipeline on a frame source: one JSON line per frame, overlays
    /// every Nth frame, a summary on exit (also on SIGINT/SIGTERM).
    #[command(allow_negative_numbers = true)]
    Run(pipeline::RunArgs),
    /// Score a detector on a labelled dataset (`pitchvision synth` layout):
    /// darknet AP at IoU 0.5…0.9 and COCO mAP@[.5:.95].
    #[command(allow_negative_numbers = true)]
    Eval(eval::EvalArgs),
    /// Write fixed green thresholds for a venue from sample frames (the
    /// median of each frame's estimated field colour) and print how much of
    /// each frame's ground they call green.
    #[command(allow_negative_numbers = true)]
    Calibrate(calibrate::CalibrateArgs),
    /// A team's own labelled frames: check them, write their S planes.
    Dataset(crate::dataset::DatasetArgs),
}

/// Installs the logger (`RUST_LOG`, default `info`) once. DDS's own log
/// (RustDDS, ros2-client) is off unless `RUST_LOG` names it: their errors
/// reach pitchvision as results, and their shutdown is noisy.
pub fn init_logging() {
    let env = env_logger::Env::default().default_filter_or("info,rustdds=off,ros2_client=off");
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
        Command::ScaleMap(args) => obstacles::scale_map(&args, out),
        Command::Obstacles(args) => obstacles::obstacles(&args, out),
        Command::Bench(args) => bench::bench(&args, out),
        Command::Synth(args) => synth::synth(&args, out),
        Command::Detect(args) => detect::detect(&args, out),
        Command::Run(args) => pipeline::run_pipeline(&args, out),
        Command::Eval(args) => eval::run_eval(&args, out),
        Command::Calibrate(args) => calibrate::run_calibrate(&args, out),
        Command::Dataset(args) => crate::dataset::run(&args, out),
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

/// `--containment` must be above 0.
fn ensure_containment(containment: f32) -> anyhow::Result<()> {
    anyhow::ensure!(
        containment.is_finite() && containment > 0.0,
        "--containment must be above 0 (1 turns the rule off), not {containment}"
    );
    Ok(())
}
