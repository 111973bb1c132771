//! `pitchvision synth`: rendered RoboCup frames with exact ground truth, for
//! the fixed-frame tests, obstacle localisation in centimetres, and training
//! the RGB and RGB-S detectors.
//!
//! Each frame: a robot somewhere on the field, its head camera in a pose
//! sampled like a walking humanoid's (height 0.35–0.9 m, pitch 0–75°, yaw
//! ±90°, roll ±8°), a scene from [`scene::sample_scene`], rendered through the
//! core camera model ([`render::render`]), so renderer, tests and detector
//! agree on geometry by construction.
//!
//! Layout of `--out DIR` for split `SPLIT`:
//! - `images/SPLIT/NAME.png`: the frame;
//! - `labels/SPLIT/NAME.txt`: YOLO labels (`class cx cy w h`, normalised);
//! - `meta/SPLIT/NAME.json`: camera (`camera_info` form), pose (`POSE.json`
//!   form), the robot's place on the field, every object (class, kind, 3D
//!   position and size, visible box, visible fraction) and the obstacle
//!   footprints in the robot frame;
//! - `meta/SPLIT/NAME.labels.png`: per-pixel [`scene::Semantic`] classes;
//! - `coco_SPLIT.json`: COCO detection annotations of the split;
//! - `dataset.yaml`: class names for YOLO trainers.
//!
//! The same seed and version give byte-identical files. S for any frame comes
//! from `pitchvision scale-map` on its camera and pose (the core's one
//! implementation).

pub mod render;
pub mod rng;
pub mod scene;
pub mod shapes;

use std::io::Write;
use std::path::PathBuf;

use anyhow::Context;
use glam::{Mat3, Vec3};
use pitchvision_core::{CameraGeometry, CameraModel, CameraPose, Point2};
use serde::Serialize;

use crate::camera_info::CameraInfo;
use crate::image_file::{save_grey, save_rgb};
use render::{render, RenderSetup};
use rng::Rng;
use scene::{sample_scene, Class, Object, Scene};

/// The random stream of a frame's look randomisation (`--randomise`).
const RANDOMISE_STREAM: u64 = 0x6c6f_6f6b;

/// The default camera: the Blackfly 1440×1088 with its wide-angle lens.
pub const DEFAULT_CAMERA_YAML: &str = include_str!("../../../fixtures/cameras/blackfly_wide.yaml");

/// The SPL default camera: a NAO head camera's 640×480 frame (f 600 px) as
/// the detector's letterbox puts it into the 416×320 input (f 390 px, 4 more
/// rows above and below).
pub const NAO_CAMERA_YAML: &str = include_str!("../../../fixtures/cameras/nao_416x320.yaml");

/// Options of one run.
#[derive(Clone, Debug)]
pub struct SynthOptions {
    /// Output directory.
    pub out: PathBuf,
    /// Frames to render.
    pub count: u32,
    /// Seed of the run.
    pub seed: u64,
    /// The camera (before `size`).
    pub camera: CameraModel,
    /// Output size; the camera's intrinsics are scaled to it.
    pub size: Option<(u32, u32)>,
    /// `train`, `val` or `test`.
    pub split: String,
    /// Samples per pixel along each axis (anti-aliasing).
    pub supersample: u32,
    /// Render threads.
    pub threads: usize,
    /// Show a progress bar.
    pub progress: bool,
    /// Also write each frame's S channel (`images/SPLIT/NAME.s.npy`).
    pub s_channel: bool,
    /// Distractor balls a frame keeps at most (0 to
    /// [`scene::MAX_DISTRACTORS`]); the other objects do not depend on it.
    pub distractors: u32,
    /// Domain randomisation of the look ([`scene::Look::randomise`]); the
    /// scenes and poses do not depend on it.
    pub randomise: bool,
    /// The league's ball, goals, markings, robots and head cameras.
    pub league: scene::League,
}

#[derive(Serialize)]
struct PoseJson {
    height_m: f32,
    pitch_deg: f32,
    roll_deg: f32,
    yaw_deg: f32,
}

#[derive(Serialize)]
struct RobotJson {
    x_m: f32,
    y_m: f32,
    heading_deg: f32,
}

#[derive(Serialize)]
struct ObjectJson {
    class: Option<&'static str>,
    kind: String,
    position_field_m: [f32; 3],
    position_robot_m: [f32; 3],
    size_m: [f32; 3],
    /// COCO `[x, y, width, height]` of the visible part, pixels, or null.
    bbox: Option<[f32; 4]>,
    visible_fraction: f32,
    obstacle: bool,
}

#[derive(Serialize)]
struct FootprintJson {
    kind: String,
    /// The object's visible fraction and COCO box (null when not in view).
    visible_fraction: f32,
    bbox: Option<[f32; 4]>,
    /// Axis-aligned extent in the robot's ground frame, metres.
    x_min_m: f32,
    x_max_m: f32,
    y_min_m: f32,
    y_max_m: f32,
}

#[derive(Serialize)]
struct FrameJson {
    image: String,
    width: u32,
    height: u32,
    camera: CameraInfo,
    pose: PoseJson,
    robot_on_field: RobotJson,
    objects: Vec<ObjectJson>,
    obstacle_footprints: Vec<FootprintJson>,
    label_image: String,
    /// Distractor balls the frame could hold at most (sampled frames only).
    #[serde(skip_serializing_if = "Option::is_none")]
    distractors_max: Option<u32>,
    /// Whether the look was randomised (`--randomise`; written when it was).
    #[serde(skip_serializing_if = "std::ops::Not::not")]
    randomised: bool,
    /// The league and its ball radius (written for SPL; KidSize otherwise).
    #[serde(skip_serializing_if = "Option::is_none")]
    league: Option<&'static str>,
    #[serde(skip_serializing_if = "Option::is_none")]
    ball_radius_m: Option<f32>,
}

/// One rendered frame with its annotations.
pub struct SynthFrame {
    /// File stem.
    pub name: String,
    /// The camera geometry (robot ground frame).
    pub geometry: CameraGeometry,
    /// Rendered output.
    pub rendered: render::Rendered,
    /// The scene.
    pub scene: Scene,
    /// Where the robot stands: field x, y, heading.
    pub robot: (f32, f32, f32),
    /// For a sampled frame, the distractor balls it could hold at most.
    pub distractors_max: Option<u32>,
    /// Whether its look was randomised.
    pub randomised: bool,
    /// Its league.
    pub league: scene::League,
}

fn field_to_robot(robot: (f32, f32, f32), point: Vec3) -> Vec3 {
    Mat3::from_rotation_z(-robot.2) * (point - Vec3::new(robot.0, robot.1, 0.0))
}

/// Renders a given scene (the fixtures' hand-placed ones).
pub fn render_scene(
    name: &str,
    geometry: CameraGeometry,
    robot: (f32, f32, f32),
    scene: Scene,
    setup: &RenderSetup,
    threads: usize,
) -> SynthFrame {
    let rendered = render(&scene, &geometry, robot, setup, 1, threads);
    SynthFrame {
        name: name.to_owned(),
        geometry,
        rendered,
        scene,
        robot,
        distractors_max: None,
        randomised: false,
        league: scene::League::KidSize,
    }
}

/// Writes a frame flat into `dir`: `NAME.png`, `NAME.json` (sidecar),
/// `NAME.labels.png` and `NAME.txt` (YOLO).
pub fn write_flat(dir: &std::path::Path, frame: &SynthFrame) -> anyhow::Result<()> {
    let r = &frame.rendered;
    let name = &frame.name;
    save_rgb(
        &dir.join(format!("{name}.png")),
        r.width,
        r.height,
        encode_look(frame)?,
    )?;
    save_grey(
        &dir.join(format!("{name}.labels.png")),
        r.width,
        r.height,
        r.semantic.clone(),
    )?;
    std::fs::write(dir.join(format!("{name}.txt")), yolo_lines(frame))?;
    let sidecar = frame.json(format!("{name}.png"), format!("{name}.labels.png"));
    std::fs::write(
        dir.join(format!("{name}.json")),
        serde_json::to_string_pretty(&sidecar)? + "\n",
    )?;
    Ok(())
}

/// What a sampled frame holds beyond its seed.
#[derive(Clone, Copy, Debug, Default)]
pub struct SceneChoices {
    /// Distractor balls it keeps at most.
    pub distractors: u32,
    /// Whether its look is randomised.
    pub randomise: bool,
    /// Its league.
    pub league: scene::League,
}

/// Samples the pose and scene of frame `index` and renders it.
pub fn synth_frame(
    camera: &CameraModel,
    table: &RenderSetup,
    seed: u64,
    index: u32,
    threads: usize,
    choices: SceneChoices,
) -> anyhow::Result<SynthFrame> {
    let SceneChoices {
        distractors,
        randomise,
        league,
    } = choices;
    let spec = league.spec();
    let frame_rng = Rng::new(seed).derive(index as u64);
    let mut rng = frame_rng.clone();
    let (hx, hy) = (scene::FIELD_LENGTH_M / 2.0, scene::FIELD_WIDTH_M / 2.0);
    let robot = (
        rng.range(-hx, hx),
        rng.range(-hy, hy),
        rng.range(-core::f32::consts::PI, core::f32::consts::PI),
    );
    let deg = |d: f32| d.to_radians();
    let pose = CameraPose::from_height_and_angles(
        rng.range(spec.camera_height_m.0, spec.camera_height_m.1),
        deg(rng.range(-90.0, 90.0)),
        deg(rng.range(spec.camera_pitch_deg.0, spec.camera_pitch_deg.1)),
        deg(rng.range(-8.0, 8.0)),
    )?;
    let geometry = CameraGeometry::new(*camera, pose);
    let i = camera.intrinsics();
    let look_at = geometry
        .pixel_to_ground(Point2::new(i.cx, i.cy))
        .ok()
        .filter(|g| g.coords.truncate().length() < 8.0)
        .map(|g| {
            let field =
                Mat3::from_rotation_z(robot.2) * g.coords + Vec3::new(robot.0, robot.1, 0.0);
            scene::LookAt {
                x: field.x,
                y: field.y,
                distance_m: g.coords.truncate().length(),
            }
        });
    let mut scene = sample_scene(&mut rng, look_at, distractors, league);
    if randomise {
        // A stream of its own: the scene and the render's seed stay the same.
        scene
            .look
            .randomise(&mut frame_rng.derive(RANDOMISE_STREAM));
    }
    let rendered = render(
        &scene,
        &geometry,
        robot,
        table,
        rng.next_u64() as u32,
        threads,
    );
    Ok(SynthFrame {
        name: format!("{seed:08x}_{index:06}"),
        geometry,
        rendered,
        scene,
        robot,
        distractors_max: Some(distractors),
        randomised: randomise,
        league,
    })
}

impl SynthFrame {
    /// COCO boxes `[x, y, w, h]` per object (visible part, clipped to the image).
    pub fn boxes(&self) -> Vec<Option<[f32; 4]>> {
        let (w, h) = (self.rendered.width as f32, self.rendered.height as f32);
        self.rendered
            .visible_extent
            .iter()
            .map(|extent| {
                extent.map(|[x0, y0, x1, y1]| {
                    let (x0, y0, x1, y1) = (x0.max(0.0), y0.max(0.0), x1.min(w), y1.min(h));
                    [x0, y0, x1 - x0, y1 - y0]
                })
            })
            .collect()
    }

    /// Visible fraction per object: visible samples over silhouette samples
    /// within the image (0 when not in view).
    pub fn visible_fractions(&self) -> Vec<f32> {
        self.rendered
            .visible_samples
            .iter()
            .zip(&self.rendered.silhouette_samples)
            .map(|(v, s)| if *s == 0 { 0.0 } else { *v as f32 / *s as f32 })
            .collect()
    }

    fn json(&self, image: String, label_image: String) -> FrameJson {
        let pose = self.geometry.pose();
        let (yaw, pitch, roll) = pose.angles();
        let boxes = self.boxes();
        let fractions = self.visible_fractions();
        let objects = self
            .scene
            .objects
            .iter()
            .enumerate()
            .filter(|(_, o)| o.semantic != scene::Semantic::Background)
            .map(|(k, o)| ObjectJson {
                class: o.class.map(Class::name),
                kind: o.kind.clone(),
                position_field_m: o.position.to_array(),
                position_robot_m: field_to_robot(self.robot, o.position).to_array(),
                size_m: o.size.to_array(),
                bbox: boxes[k],
                visible_fraction: fractions[k],
                obstacle: o.obstacle,
            })
            .collect();
        FrameJson {
            image,
            width: self.rendered.width,
            height: self.rendered.height,
            camera: CameraInfo::from_model(self.geometry.model(), "synth"),
            pose: PoseJson {
                height_m: pose.height_m(),
                pitch_deg: pitch.to_degrees(),
                roll_deg: roll.to_degrees(),
                yaw_deg: yaw.to_degrees(),
            },
            robot_on_field: RobotJson {
                x_m: self.robot.0,
                y_m: self.robot.1,
                heading_deg: self.robot.2.to_degrees(),
            },
            objects,
            obstacle_footprints: self
                .scene
                .objects
                .iter()
                .enumerate()
                .filter(|(_, o)| o.obstacle)
                .map(|(k, o)| footprint(self.robot, o, fractions[k], boxes[k]))
                .collect(),
            label_image,
            distractors_max: self.distractors_max,
            randomised: self.randomised,
            league: (self.league != scene::League::KidSize).then(|| self.league.spec().name),
            ball_radius_m: (self.league != scene::League::KidSize)
                .then(|| self.league.spec().ball_radius_m),
        }
    }
}

fn footprint(
    robot: (f32, f32, f32),
    object: &Object,
    visible_fraction: f32,
    bbox: Option<[f32; 4]>,
) -> FootprintJson {
    let (mut x_min, mut x_max, mut y_min, mut y_max) = (
        f32::INFINITY,
        f32::NEG_INFINITY,
        f32::INFINITY,
        f32::NEG_INFINITY,
    );
    for part in &object.parts {
        for k in 0..16 {
            let angle = k as f32 * core::f32::consts::TAU / 16.0;
            let direction = Vec3::new(libm::cosf(angle), libm::sinf(angle), 0.0);
            let p = field_to_robot(
                robot,
                part.shape
                    .support(Mat3::from_rotation_z(robot.2) * direction),
            );
            (x_min, x_max, y_min, y_max) = (
                x_min.min(p.x),
                x_max.max(p.x),
                y_min.min(p.y),
                y_max.max(p.y),
            );
        }
    }
    FootprintJson {
        kind: object.kind.clone(),
        visible_fraction,
        bbox,
        x_min_m: x_min,
        x_max_m: x_max,
        y_min_m: y_min,
        y_max_m: y_max,
    }
}

/// YOLO lines of a frame: `class cx cy w h`, normalised, labelled classes only.
pub fn yolo_lines(frame: &SynthFrame) -> String {
    let (w, h) = (frame.rendered.width as f32, frame.rendered.height as f32);
    let mut text = String::new();
    for (object, bbox) in frame.scene.objects.iter().zip(frame.boxes()) {
        let (Some(class), Some([x, y, bw, bh])) = (object.class, bbox) else {
            continue;
        };
        if bw <= 0.0 || bh <= 0.0 {
            continue;
        }
        text.push_str(&format!(
            "{} {:.6} {:.6} {:.6} {:.6}\n",
            class.id(),
            (x + bw / 2.0) / w,
            (y + bh / 2.0) / h,
            bw / w,
            bh / h
        ));
    }
    text
}

/// Runs `pitchvision synth`; returns frames per second of rendering.
pub fn run_synth(options: &SynthOptions, log: &mut dyn Write) -> anyhow::Result<f64> {
    anyhow::ensure!(
        matches!(options.split.as_str(), "train" | "val" | "test"),
        "--split must be train, val or test, not {:?}",
        options.split
    );
    anyhow::ensure!(options.count >= 1, "--count must be at least 1");
    anyhow::ensure!(
        (1..=4).contains(&options.supersample),
        "--supersample must be 1 to 4"
    );
    let camera = match options.size {
        Some((w, h)) => options.camera.resized(w, h)?,
        None => options.camera,
    };
    let split = options.split.as_str();
    let dirs = [
        options.out.join("images").join(split),
        options.out.join("labels").join(split),
        options.out.join("meta").join(split),
    ];
    for dir in &dirs {
        std::fs::create_dir_all(dir).with_context(|| format!("cannot create {}", dir.display()))?;
    }
    let any_pose = CameraPose::from_height_and_angles(0.5, 0.0, 0.5, 0.0)?;
    let table = RenderSetup::new(
        &CameraGeometry::new(camera, any_pose),
        options.supersample,
        &scene::field_markings_for(options.league),
    );
    let progress = if options.progress {
        indicatif::ProgressBar::new(options.count as u64)
    } else {
        indicatif::ProgressBar::hidden()
    };
    let mut coco_images = Vec::new();
    let mut coco_annotations = Vec::new();
    let mut s_builder = crate::detector::SChannelBuilder::default();
    let mut s_plane = Vec::new();
    let start = std::time::Instant::now();
    let mut render_seconds = 0.0;
    for index in 0..options.count {
        let render_start = std::time::Instant::now();
        let frame = synth_frame(
            &camera,
            &table,
            options.seed,
            index,
            options.threads,
            SceneChoices {
                distractors: options.distractors,
                randomise: options.randomise,
                league: options.league,
            },
        )?;
        render_seconds += render_start.elapsed().as_secs_f64();
        let r = &frame.rendered;
        save_rgb(
            &dirs[0].join(format!("{}.png", frame.name)),
            r.width,
            r.height,
            encode_look(&frame)?,
        )?;
        std::fs::write(
            dirs[1].join(format!("{}.txt", frame.name)),
            yolo_lines(&frame),
        )?;
        if options.s_channel {
            // The detector's own S for a network input of the frame's size.
            let letterbox =
                pitchvision_core::tensor::Letterbox::new(r.width, r.height, r.width, r.height)?;
            s_plane.resize((r.width * r.height) as usize, 0.0);
            s_builder.fill(&frame.geometry, &letterbox, &mut s_plane)?;
            crate::npy::write_f32(
                &dirs[0].join(format!("{}.s.npy", frame.name)),
                r.width as usize,
                r.height as usize,
                &s_plane,
            )?;
        }
        save_grey(
            &dirs[2].join(format!("{}.labels.png", frame.name)),
            r.width,
            r.height,
            r.semantic.clone(),
        )?;
        let sidecar = frame.json(
            format!("images/{split}/{}.png", frame.name),
            format!("meta/{split}/{}.labels.png", frame.name),
        );
        let json = serde_json::to_string_pretty(&sidecar)? + "\n";
        std::fs::write(dirs[2].join(format!("{}.json", frame.name)), json)?;
        let image_id = index as u64 + 1;
        coco_images.push(serde_json::json!({
            "id": image_id, "file_name": format!("images/{split}/{}.png", frame.name), "width": r.width, "height": r.height,
        }));
        for ((object, bbox), fraction) in frame
            .scene
            .objects
            .iter()
            .zip(frame.boxes())
            .zip(frame.visible_fractions())
        {
            if let (Some(class), Some(b)) = (object.class, bbox) {
                if b[2] > 0.0 && b[3] > 0.0 {
                    coco_annotations.push(serde_json::json!({
                        "id": coco_annotations.len() + 1, "image_id": image_id, "category_id": class.id() + 1,
                        "bbox": b, "area": b[2] * b[3], "iscrowd": 0, "visible_fraction": fraction,
                    }));
                }
            }
        }
        progress.inc(1);
    }
    progress.finish_and_clear();
    let categories: Vec<_> = Class::ALL
        .iter()
        .map(|c| serde_json::json!({"id": c.id() + 1, "name": c.name()}))
        .collect();
    let coco = serde_json::json!({"images": coco_images, "annotations": coco_annotations, "categories": categories});
    std::fs::write(
        options.out.join(format!("coco_{split}.json")),
        serde_json::to_string(&coco)? + "\n",
    )?;
    let names: Vec<String> = Class::ALL
        .iter()
        .map(|c| format!("  {}: {}", c.id(), c.name()))
        .collect();
    std::fs::write(
        options.out.join("dataset.yaml"),
        format!(
            "path: .\ntrain: images/train\nval: images/val\ntest: images/test\nnames:\n{}\n\
             # How pitchvision synth rendered the set.\npitchvision:\n  league: {}\n  distractors_max: {}\n  randomised: {}\n  ball_radius_m: {}\n",
            names.join("\n"),
            options.league.spec().name,
            options.distractors,
            options.randomise,
            options.league.spec().ball_radius_m
        ),
    )?;
    let fps = options.count as f64 / render_seconds.max(1e-9);
    writeln!(
        log,
        "{} frames of {}×{} → {} ({:.1} frames/s rendering, {:.1} s in all)",
        options.count,
        camera.intrinsics().width,
        camera.intrinsics().height,
        options.out.display(),
        fps,
        start.elapsed().as_secs_f64()
    )?;
    Ok(fps)
}

/// The frame's pixels after the optional JPEG round trip of its look.
fn encode_look(frame: &SynthFrame) -> anyhow::Result<Vec<u8>> {
    let r = &frame.rendered;
    let Some(quality) = frame.scene.look.jpeg_quality else {
        return Ok(r.rgb.clone());
    };
    let mut bytes = Vec::new();
    image::codecs::jpeg::JpegEncoder::new_with_quality(&mut bytes, quality).encode(
        &r.rgb,
        r.width,
        r.height,
        image::ExtendedColorType::Rgb8,
    )?;
    Ok(
        image::load_from_memory_with_format(&bytes, image::ImageFormat::Jpeg)?
            .into_rgb8()
            .into_raw(),
    )
}

/// The default camera model (KidSize's).
pub fn default_camera() -> anyhow::Result<CameraModel> {
    default_camera_for(scene::League::KidSize)
}

/// A league's default camera model: KidSize the Blackfly wide-angle camera
/// ([`DEFAULT_CAMERA_YAML`]), SPL a NAO head camera ([`NAO_CAMERA_YAML`]).
pub fn default_camera_for(league: scene::League) -> anyhow::Result<CameraModel> {
    let yaml = match league {
        scene::League::KidSize => DEFAULT_CAMERA_YAML,
        scene::League::Spl => NAO_CAMERA_YAML,
    };
    Ok(CameraInfo::from_yaml(yaml)?.to_model()?)
}
