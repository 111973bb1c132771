//! A team's own labelled frames as training data: `pitchvision dataset
//! check DIR`, `pitchvision dataset s-planes DIR` and `pitchvision dataset
//! inputs DIR`.
//!
//! A dataset is a folder of PNG or JPEG frames, each with YOLO labels
//! (`NAME.txt`: `class cx cy w h`, normalised; or one COCO file for the
//! folder, [`labels`]) and a sidecar (`NAME.json`)
//! holding the camera in `camera_info` form (a `camera` member) and the pose
//! (a `pose` member in `POSE.json` form, either the angles or the 4×4
//! `camera_to_ground`), the sidecar `pitchvision synth` writes. Two layouts
//! are read: flat (the three files side by side) and the `synth` layout
//! (`images/SPLIT/NAME.png`, `labels/SPLIT/NAME.txt`, `meta/SPLIT/NAME.json`).
//!
//! `s-planes` writes each frame's S plane (`NAME.s.npy` beside the image,
//! S / 512 at the network's input size, letterboxed as at inference) through
//! the detector's own [`SChannelBuilder`], the path `synth --s-channel` and
//! the detector take: S comes from each frame's pose, never from resizing a
//! map. A frame without a pose can train an RGB model, but has no S: it is
//! an error naming the frame, unless `--skip-missing-pose` leaves it out.
//! With a pose error (the flags of `eval`) and `--pose-copies K`, it writes
//! K planes per frame from perturbed poses instead (`NAME.s.pose0.npy` …),
//! for training that tolerates pose errors.
//!
//! `inputs` writes what training reads beside each frame: the S plane as
//! `s-planes` does, the letterboxed frame (`NAME.net.png`, through the
//! core's [`letterbox_rgb`], the pixels the detector feeds the network) and
//! the labels in its coordinates (`NAME.net.txt`), so `train/` reads a team's
//! frames as it reads a rendered set and computes no geometry itself. A
//! frame without a pose gets the first two (an RGB model can train on it).

mod check;
mod inputs;
pub mod labels;
mod planes;

use std::collections::BTreeMap;
use std::io::Write;
use std::path::{Path, PathBuf};

use anyhow::Context;
use clap::{Args, Subcommand};
use pitchvision_core::tensor::{letterbox_rgb, Letterbox, LetterboxScratch};
use pitchvision_core::{CameraGeometry, CameraModel, CameraPose, ChannelOrder};

use crate::args::parse_size;
use crate::camera_info::load_camera;
use crate::detector::SChannelBuilder;
use crate::image_file::{load_rgb, save_rgb, RgbImage};
use crate::pose_error::{PoseError, PoseNoise};
use crate::pose_file::load_pose;
use labels::LabelSource;

pub use check::{check, CheckReport};
use check::{check_command, check_label};
use inputs::inputs_command;
pub use inputs::{input_paths, letterboxed_label, letterboxed_rgb};
use planes::s_planes_command;
pub use planes::{s_plane, s_plane_path, s_pose_plane_path};

/// `pitchvision dataset`.
#[derive(Debug, Args)]
pub struct DatasetArgs {
    #[command(subcommand)]
    command: DatasetCommand,
}

#[derive(Debug, Subcommand)]
enum DatasetCommand {
    /// Report frames without labels or pose, boxes outside the image,
    /// classes outside the model's list and the camera sizes; fails when
    /// anything is wrong.
    Check(CheckArgs),
    /// Write every frame's S plane (NAME.s.npy) at the network's input size.
    SPlanes(SPlanesArgs),
    /// Write every frame's network inputs for training: the letterboxed
    /// frame (NAME.net.png), its labels (NAME.net.txt) and, with a pose, the
    /// S plane (NAME.s.npy).
    Inputs(InputsArgs),
}

#[derive(Debug, Args)]
struct InputsArgs {
    /// The dataset folder.
    dir: PathBuf,
    /// Network input size, WxH.
    #[arg(long, default_value = "416x320", value_parser = parse_size)]
    size: (u32, u32),
    /// The model's classes, in label order.
    #[arg(long, value_delimiter = ',', default_value = "ball,goalpost,robot")]
    classes: Vec<String>,
    /// Labels from this COCO file instead of YOLO files.
    #[arg(long)]
    coco: Option<PathBuf>,
    /// COCO categories that are ignored regions (people, whole goals):
    /// neither objects nor background in training; their boxes go to
    /// NAME.net.ignore.txt (YOLO lines, the class their place here).
    #[arg(long, value_delimiter = ',', requires = "coco")]
    ignore: Vec<String>,
}

#[derive(Debug, Args)]
struct CheckArgs {
    /// The dataset folder.
    dir: PathBuf,
    /// The model's classes, in label order.
    #[arg(long, value_delimiter = ',', default_value = "ball,goalpost,robot")]
    classes: Vec<String>,
    /// Labels from this COCO file instead of YOLO files (categories named as
    /// the classes; others are left out and counted).
    #[arg(long)]
    coco: Option<PathBuf>,
}

#[derive(Debug, Args)]
struct SPlanesArgs {
    /// The dataset folder.
    dir: PathBuf,
    /// Network input size, WxH.
    #[arg(long, default_value = "416x320", value_parser = parse_size)]
    size: (u32, u32),
    /// Leave out frames without a pose instead of failing on the first.
    #[arg(long)]
    skip_missing_pose: bool,
    /// Only the frames of this split (`images/SPLIT/` of the `synth` layout).
    #[arg(long)]
    split: Option<String>,
    /// With a pose error: write this many perturbed S planes per frame,
    /// `NAME.s.pose0.npy` … (copy k draws its noise from the seed + k), and
    /// leave the exact `NAME.s.npy` alone; training reads them with
    /// `--s-pose-copies`.
    #[arg(long)]
    pose_copies: Option<u32>,
    #[command(flatten)]
    pose_error: crate::pose_error::PoseErrorArgs,
}

/// Runs `pitchvision dataset`.
pub fn run(args: &DatasetArgs, out: &mut dyn Write) -> anyhow::Result<()> {
    match &args.command {
        DatasetCommand::Check(args) => check_command(args, out),
        DatasetCommand::SPlanes(args) => s_planes_command(args, out),
        DatasetCommand::Inputs(args) => inputs_command(args, out),
    }
}

/// One frame of a dataset and where its files are.
#[derive(Clone, Debug, PartialEq)]
pub struct Entry {
    /// The image.
    pub image: PathBuf,
    /// Its YOLO labels.
    pub labels: PathBuf,
    /// Its sidecar.
    pub sidecar: PathBuf,
}

/// The frames of `dir`, in name order: every PNG or JPEG below it except
/// `*.labels.png` (per-pixel classes) and `*.net.png` (network inputs),
/// with the label and sidecar paths of its layout.
pub fn entries(dir: &Path) -> anyhow::Result<Vec<Entry>> {
    let mut images = Vec::new();
    let mut stack = vec![dir.to_owned()];
    while let Some(folder) = stack.pop() {
        let listing = std::fs::read_dir(&folder)
            .with_context(|| format!("cannot read {}", folder.display()))?;
        for item in listing {
            let path = item
                .with_context(|| format!("cannot read {}", folder.display()))?
                .path();
            if path.is_dir() {
                stack.push(path);
                continue;
            }
            let name = path.file_name().and_then(|n| n.to_str()).unwrap_or("");
            let lower = name.to_ascii_lowercase();
            let image = [".png", ".jpg", ".jpeg"].iter().any(|e| lower.ends_with(e));
            if image && !lower.ends_with(".labels.png") && !lower.ends_with(".net.png") {
                images.push(path);
            }
        }
    }
    images.sort();
    Ok(images
        .into_iter()
        .map(|image| {
            let (labels, sidecar) = companions(dir, &image);
            Entry {
                image,
                labels,
                sidecar,
            }
        })
        .collect())
}

/// The label and sidecar paths of an image: `labels/…` and `meta/…` for an
/// image under `DIR/images/`, else beside it.
pub(crate) fn companions(dir: &Path, image: &Path) -> (PathBuf, PathBuf) {
    if let Ok(relative) = image.strip_prefix(dir.join("images")) {
        let beside =
            |root: &str, extension: &str| dir.join(root).join(relative).with_extension(extension);
        return (beside("labels", "txt"), beside("meta", "json"));
    }
    (image.with_extension("txt"), image.with_extension("json"))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn both_layouts_find_their_files() {
        let dir = Path::new("/d");
        assert_eq!(
            companions(dir, Path::new("/d/images/test/a.png")),
            (
                PathBuf::from("/d/labels/test/a.txt"),
                PathBuf::from("/d/meta/test/a.json")
            )
        );
        assert_eq!(
            companions(dir, Path::new("/d/x/a.jpg")),
            (PathBuf::from("/d/x/a.txt"), PathBuf::from("/d/x/a.json"))
        );
        assert_eq!(
            s_plane_path(Path::new("/d/a.png")),
            PathBuf::from("/d/a.s.npy")
        );
    }
}
