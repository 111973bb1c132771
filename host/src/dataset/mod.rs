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

pub mod labels;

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

/// What `check` found.
#[derive(Debug, Default)]
pub struct CheckReport {
    /// Frames read.
    pub frames: usize,
    /// Boxes read.
    pub boxes: usize,
    /// Frames per camera size `(width, height)`.
    pub sizes: BTreeMap<(u32, u32), usize>,
    /// One line per problem, naming the file.
    pub problems: Vec<String>,
    /// Frames without a label file.
    pub missing_labels: usize,
    /// Frames without a usable pose.
    pub missing_pose: usize,
    /// COCO boxes of categories outside the model's list, left out.
    pub ignored_boxes: usize,
}

/// Checks every frame of `dir` and its labels from `labels` against the
/// class list.
pub fn check(dir: &Path, labels: &LabelSource, classes: &[String]) -> anyhow::Result<CheckReport> {
    let mut report = CheckReport::default();
    for entry in entries(dir)? {
        report.frames += 1;
        let name = entry.image.display().to_string();
        let (width, height) = match image::image_dimensions(&entry.image) {
            Ok(size) => size,
            Err(error) => {
                report
                    .problems
                    .push(format!("{name}: unreadable image: {error}"));
                continue;
            }
        };
        *report.sizes.entry((width, height)).or_default() += 1;
        match load_camera(&entry.sidecar) {
            Ok(camera) => {
                let i = camera.intrinsics();
                if (i.width, i.height) != (width, height) {
                    report.problems.push(format!(
                        "{name}: the image is {width}×{height}, its camera {}×{}",
                        i.width, i.height
                    ));
                }
            }
            Err(error) => report.problems.push(format!(
                "{name}: no camera ({}): {:#}",
                entry.sidecar.display(),
                anyhow::Error::from(error)
            )),
        }
        if let Err(error) = load_pose(&entry.sidecar) {
            report.missing_pose += 1;
            report.problems.push(format!(
                "{name}: no pose ({}): {:#}",
                entry.sidecar.display(),
                anyhow::Error::from(error)
            ));
        }
        let found = match labels.frame(dir, &entry.image, &entry.labels, (width, height), classes) {
            Ok(found) => found,
            Err(problem) => {
                report.missing_labels += 1;
                report.problems.push(format!("{name}: {problem}"));
                continue;
            }
        };
        report.ignored_boxes += found.ignored;
        for (at, line) in &found.lines {
            report.boxes += 1;
            if let Some(problem) = check_label(line, classes) {
                report.problems.push(format!("{at}: {problem}"));
            }
        }
    }
    Ok(report)
}

/// What is wrong with one YOLO label line, if anything. A box may touch the
/// image edge; it may not reach past it by more than half a pixel of a
/// 4000-pixel image.
fn check_label(line: &str, classes: &[String]) -> Option<String> {
    let fields: Vec<&str> = line.split_whitespace().collect();
    if fields.len() != 5 {
        return Some(format!(
            "{} fields, expected `class cx cy w h`",
            fields.len()
        ));
    }
    let Ok(class) = fields[0].parse::<usize>() else {
        return Some(format!("class {:?} is not a number", fields[0]));
    };
    let numbers: Result<Vec<f64>, _> = fields[1..].iter().map(|f| f.parse::<f64>()).collect();
    let Ok(numbers) = numbers else {
        return Some("a coordinate is not a number".into());
    };
    if class >= classes.len() {
        return Some(format!(
            "class {class} is not in the model's list ({} classes: {})",
            classes.len(),
            classes.join(", ")
        ));
    }
    let [cx, cy, w, h] = [numbers[0], numbers[1], numbers[2], numbers[3]];
    if !(w > 0.0 && h > 0.0) {
        return Some(format!("box of size {w} × {h}"));
    }
    let slack = 1.25e-4;
    let outside = cx - w / 2.0 < -slack
        || cy - h / 2.0 < -slack
        || cx + w / 2.0 > 1.0 + slack
        || cy + h / 2.0 > 1.0 + slack;
    if outside || ![cx, cy, w, h].iter().all(|v| v.is_finite()) {
        return Some(format!(
            "box ({cx}, {cy}, {w}, {h}) reaches outside the image ({} class)",
            classes[class]
        ));
    }
    None
}

fn check_command(args: &CheckArgs, out: &mut dyn Write) -> anyhow::Result<()> {
    let labels = LabelSource::new(args.coco.as_deref())?;
    let report = check(&args.dir, &labels, &args.classes)?;
    writeln!(
        out,
        "{}: {} frames, {} boxes",
        args.dir.display(),
        report.frames,
        report.boxes
    )?;
    for ((width, height), count) in &report.sizes {
        writeln!(out, "  camera {width}×{height}: {count} frames")?;
    }
    writeln!(
        out,
        "  without labels: {}, without a pose: {} (RGB only)",
        report.missing_labels, report.missing_pose
    )?;
    if report.ignored_boxes > 0 {
        writeln!(
            out,
            "  {} COCO boxes of other categories left out",
            report.ignored_boxes
        )?;
    }
    for problem in &report.problems {
        writeln!(out, "  {problem}")?;
    }
    anyhow::ensure!(report.frames > 0, "{}: no frames", args.dir.display());
    anyhow::ensure!(
        report.problems.is_empty(),
        "{} problems in {}",
        report.problems.len(),
        args.dir.display()
    );
    Ok(())
}

/// The S plane of one frame at the network input size, letterboxed.
pub fn s_plane(
    builder: &mut SChannelBuilder,
    camera: CameraModel,
    pose: CameraPose,
    size: (u32, u32),
) -> anyhow::Result<Vec<f32>> {
    let i = camera.intrinsics();
    let letterbox = Letterbox::new(i.width, i.height, size.0, size.1)?;
    let mut plane = vec![0.0; (size.0 * size.1) as usize];
    builder.fill(&CameraGeometry::new(camera, pose), &letterbox, &mut plane)?;
    Ok(plane)
}

fn s_planes_command(args: &SPlanesArgs, out: &mut dyn Write) -> anyhow::Result<()> {
    let error = args.pose_error.pose_error();
    error.check()?;
    let copies: Vec<Option<PoseError>> = match (args.pose_copies, error.is_none()) {
        (None, true) => vec![None],
        (Some(copies), false) if copies > 0 => (0..copies)
            .map(|k| {
                Some(PoseError {
                    noise: error.noise.map(|n| PoseNoise {
                        seed: n.seed.wrapping_add(u64::from(k)),
                        ..n
                    }),
                    ..error
                })
            })
            .collect(),
        (Some(_), false) => anyhow::bail!("--pose-copies must be at least 1"),
        (Some(_), true) => anyhow::bail!("--pose-copies needs a pose error (--pitch-error-deg, --pose-noise-seed …)"),
        (None, false) => anyhow::bail!(
            "a pose error needs --pose-copies K: the perturbed planes go to NAME.s.pose0.npy …, the exact NAME.s.npy stays"
        ),
    };
    let split = args.split.as_ref().map(|s| args.dir.join("images").join(s));
    if let Some(folder) = &split {
        anyhow::ensure!(folder.is_dir(), "no split folder {}", folder.display());
    }
    let mut builder = SChannelBuilder::default();
    let (mut written, mut skipped) = (0, 0);
    let chosen = entries(&args.dir)?.into_iter().filter(|e| {
        split
            .as_ref()
            .is_none_or(|folder| e.image.starts_with(folder))
    });
    for (index, entry) in chosen.enumerate() {
        let name = entry.image.display().to_string();
        let camera = load_camera(&entry.sidecar)
            .with_context(|| format!("{name}: camera ({})", entry.sidecar.display()))?;
        let pose = match load_pose(&entry.sidecar) {
            Ok(pose) => pose,
            Err(_) if args.skip_missing_pose => {
                skipped += 1;
                continue;
            }
            Err(error) => {
                return Err(anyhow::Error::from(error).context(format!(
                    "{name}: no pose in {}, so no S (--skip-missing-pose leaves such frames out)",
                    entry.sidecar.display()
                )))
            }
        };
        for (k, error) in copies.iter().enumerate() {
            let (pose, path) = match error {
                None => (pose, s_plane_path(&entry.image)),
                Some(error) => (
                    error
                        .apply(&pose, index)
                        .with_context(|| format!("{name}: pose with the error, copy {k}"))?,
                    s_pose_plane_path(&entry.image, k),
                ),
            };
            let plane = s_plane(&mut builder, camera, pose, args.size)
                .with_context(|| format!("{name}: S plane"))?;
            crate::npy::write_f32(&path, args.size.0 as usize, args.size.1 as usize, &plane)?;
            written += 1;
        }
    }
    let names = if args.pose_copies.is_some() {
        "NAME.s.poseK.npy"
    } else {
        "NAME.s.npy"
    };
    writeln!(
        out,
        "{}: {written} S planes at {}×{} ({names}), {skipped} frames without a pose left out",
        args.dir.display(),
        args.size.0,
        args.size.1
    )?;
    Ok(())
}

/// `NAME.png` → `NAME.s.poseK.npy`: the S plane of pose-error copy `k`.
pub fn s_pose_plane_path(image: &Path, k: usize) -> PathBuf {
    image.with_extension(format!("s.pose{k}.npy"))
}

/// `NAME.png` → `NAME.s.npy`.
pub fn s_plane_path(image: &Path) -> PathBuf {
    image.with_extension("s.npy")
}

/// `NAME.png` → `NAME.net.png` (the letterboxed frame) and `NAME.net.txt`
/// (its labels).
pub fn input_paths(image: &Path) -> (PathBuf, PathBuf) {
    (
        image.with_extension("net.png"),
        image.with_extension("net.txt"),
    )
}

/// The frame letterboxed into the network input as the detector does it
/// ([`letterbox_rgb`]), as 8-bit RGB: the core's resampling yields whole
/// values before its final division by 255, so they come back exactly.
pub fn letterboxed_rgb(frame: &RgbImage, letterbox: &Letterbox) -> anyhow::Result<Vec<u8>> {
    let (width, height) = (letterbox.width as usize, letterbox.height as usize);
    let mut planes = vec![0.0f32; 3 * width * height];
    let scratch = LetterboxScratch {
        columns: &mut vec![0; width],
        column_weights: &mut vec![0; width],
        rows: &mut vec![0; height],
        row_weights: &mut vec![0; height],
        blended: &mut vec![0; 3 * frame.width() as usize],
    };
    letterbox_rgb(
        &frame.view(),
        ChannelOrder::Rgb,
        letterbox,
        scratch,
        &mut planes,
    )?;
    let plane = width * height;
    Ok((0..plane)
        .flat_map(|i| [0, 1, 2].map(|c| (planes[c * plane + i] * 255.0).round() as u8))
        .collect())
}

/// One YOLO label line of a `camera_width × camera_height` frame, in the
/// letterboxed input's normalised coordinates (box edges map as pixel
/// edges: `net = camera · scale + pad`); `None` for a line that is not five
/// numbers.
pub fn letterboxed_label(line: &str, letterbox: &Letterbox, camera: (u32, u32)) -> Option<String> {
    let fields: Vec<f64> = line
        .split_whitespace()
        .map(|f| f.parse::<f64>().ok())
        .collect::<Option<_>>()?;
    let [class, cx, cy, w, h] = fields[..] else {
        return None;
    };
    let (camera_w, camera_h) = (camera.0 as f64, camera.1 as f64);
    let corners = [cx - w / 2.0, cy - h / 2.0, cx + w / 2.0, cy + h / 2.0];
    let [x0, y0, x1, y1] = letterbox.box_to_network([
        (corners[0] * camera_w) as f32,
        (corners[1] * camera_h) as f32,
        (corners[2] * camera_w) as f32,
        (corners[3] * camera_h) as f32,
    ]);
    let (net_w, net_h) = (letterbox.width as f32, letterbox.height as f32);
    Some(format!(
        "{} {:.6} {:.6} {:.6} {:.6}",
        class as u32,
        (x0 + x1) / 2.0 / net_w,
        (y0 + y1) / 2.0 / net_h,
        (x1 - x0) / net_w,
        (y1 - y0) / net_h
    ))
}

fn inputs_command(args: &InputsArgs, out: &mut dyn Write) -> anyhow::Result<()> {
    let mut builder = SChannelBuilder::default();
    let source = LabelSource::new(args.coco.as_deref())?;
    let (mut frames, mut with_s, mut ignored) = (0, 0, 0);
    for entry in entries(&args.dir)? {
        let name = entry.image.display().to_string();
        let frame = load_rgb(&entry.image)?;
        let camera_size = (frame.width(), frame.height());
        let camera = load_camera(&entry.sidecar)
            .with_context(|| format!("{name}: camera ({})", entry.sidecar.display()))?;
        let i = camera.intrinsics();
        anyhow::ensure!(
            (i.width, i.height) == camera_size,
            "{name}: the image is {}×{}, its camera {}×{}",
            camera_size.0,
            camera_size.1,
            i.width,
            i.height
        );
        let letterbox = Letterbox::new(camera_size.0, camera_size.1, args.size.0, args.size.1)?;
        let found = source
            .frame(
                &args.dir,
                &entry.image,
                &entry.labels,
                camera_size,
                &args.classes,
            )
            .map_err(|problem| anyhow::anyhow!("{name}: {problem}"))?;
        ignored += found.ignored;
        let mut labels = String::new();
        for (at, line) in &found.lines {
            if let Some(problem) = check_label(line, &args.classes) {
                anyhow::bail!("{at}: {problem} (`pitchvision dataset check` lists every problem)");
            }
            let moved = letterboxed_label(line, &letterbox, camera_size)
                .with_context(|| format!("{at}: not a label line"))?;
            labels.push_str(&moved);
            labels.push('\n');
        }
        let (image_path, labels_path) = input_paths(&entry.image);
        save_rgb(
            &image_path,
            args.size.0,
            args.size.1,
            letterboxed_rgb(&frame, &letterbox)?,
        )?;
        std::fs::write(&labels_path, labels)
            .with_context(|| format!("cannot write {}", labels_path.display()))?;
        frames += 1;
        // Without a pose the frame has no S: it trains RGB models only.
        if let Ok(pose) = load_pose(&entry.sidecar) {
            let plane = s_plane(&mut builder, camera, pose, args.size)
                .with_context(|| format!("{name}: S plane"))?;
            let path = s_plane_path(&entry.image);
            crate::npy::write_f32(&path, args.size.0 as usize, args.size.1 as usize, &plane)?;
            with_s += 1;
        }
    }
    anyhow::ensure!(frames > 0, "{}: no frames", args.dir.display());
    writeln!(
        out,
        "{}: {frames} frames at {}×{} (NAME.net.png, NAME.net.txt), {with_s} with an S plane (NAME.s.npy), {} without a pose (RGB only), {ignored} COCO boxes of other categories left out",
        args.dir.display(),
        args.size.0,
        args.size.1,
        frames - with_s
    )?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn label_lines_are_checked() {
        let classes: Vec<String> = ["ball", "goalpost", "robot"].map(String::from).to_vec();
        assert_eq!(check_label("0 0.5 0.5 0.1 0.1", &classes), None);
        assert_eq!(check_label("2 0.05 0.95 0.1 0.1", &classes), None);
        assert!(check_label("3 0.5 0.5 0.1 0.1", &classes)
            .unwrap()
            .contains("class 3"));
        assert!(check_label("0 0.97 0.5 0.1 0.1", &classes)
            .unwrap()
            .contains("outside"));
        assert!(check_label("0 0.5 0.5 0.1", &classes)
            .unwrap()
            .contains("4 fields"));
        assert!(check_label("0 0.5 0.5 0 0.1", &classes)
            .unwrap()
            .contains("size"));
        assert!(check_label("x 0.5 0.5 0.1 0.1", &classes)
            .unwrap()
            .contains("not a number"));
    }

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
