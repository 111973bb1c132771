//! `synth`: the renderer's command line.

use std::io::Write;
use std::path::PathBuf;

use anyhow::Context;
use clap::Args;

use crate::args::parse_size;
use crate::camera_info::load_camera;
use crate::synth::{self, run_synth, SynthOptions};

#[derive(Debug, Args)]
pub(super) struct SynthArgs {
    /// Output directory.
    #[arg(long)]
    out: PathBuf,
    /// Frames to render.
    #[arg(long)]
    count: u32,
    /// Seed: the same seed and version give byte-identical files.
    #[arg(long)]
    seed: u64,
    /// Output size WxH (the camera's intrinsics are scaled to it).
    #[arg(long, value_parser = parse_size)]
    size: Option<(u32, u32)>,
    /// ROS camera_info file (default: the league's head camera: for KidSize
    /// the bundled Blackfly wide-angle camera, for SPL a NAO head camera's
    /// 640x480 frame letterboxed to 416x320, fixtures/cameras/nao_416x320.yaml).
    #[arg(long)]
    camera: Option<PathBuf>,
    /// Dataset split the frames belong to.
    #[arg(long, default_value = "train")]
    split: String,
    /// Samples per pixel along each axis (anti-aliasing), 1 to 4.
    #[arg(long, default_value_t = 2)]
    supersample: u32,
    /// Render threads (default: all cores).
    #[arg(long)]
    threads: Option<usize>,
    /// Also write each frame's S channel as the detector computes it for a
    /// network input of the frame's size (`images/SPLIT/NAME.s.npy`, float32).
    #[arg(long)]
    s_channel: bool,
    /// Unlabelled distractor balls a frame holds at most, 0 to 2 (other
    /// sizes than the ball's; 0 for the paper's setting of one ball). The
    /// other objects of each frame are the same for any value.
    #[arg(long, default_value_t = 2, value_parser = clap::value_parser!(u32).range(0..=2))]
    distractors: u32,
    /// Domain randomisation of the look: colour casts, tone curves, hard
    /// sunlight, exposure, defocus, chroma noise, coarser sensors, stream
    /// compression, each on a share of frames (docs/training.md); the scenes
    /// are the same without it.
    #[arg(long)]
    randomise: bool,
    /// The league: its ball, goals, markings, robots and head cameras.
    #[arg(long, default_value = "kidsize", value_parser = parse_league)]
    league: crate::synth::scene::League,
}

pub(super) fn parse_league(text: &str) -> Result<crate::synth::scene::League, String> {
    use crate::synth::scene::League;
    match text {
        "kidsize" => Ok(League::KidSize),
        "spl" => Ok(League::Spl),
        other => Err(format!("{other:?} is not a league: kidsize or spl")),
    }
}

pub(super) fn synth(args: &SynthArgs, out: &mut dyn Write) -> anyhow::Result<()> {
    let camera = match &args.camera {
        Some(path) => {
            load_camera(path).with_context(|| format!("camera file {}", path.display()))?
        }
        None => synth::default_camera_for(args.league)?,
    };
    let threads = args
        .threads
        .unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get()));
    let options = SynthOptions {
        out: args.out.clone(),
        count: args.count,
        seed: args.seed,
        camera,
        size: args.size,
        split: args.split.clone(),
        supersample: args.supersample,
        threads: threads.max(1),
        progress: std::io::IsTerminal::is_terminal(&std::io::stderr()),
        s_channel: args.s_channel,
        distractors: args.distractors,
        randomise: args.randomise,
        league: args.league,
    };
    run_synth(&options, out)?;
    Ok(())
}
