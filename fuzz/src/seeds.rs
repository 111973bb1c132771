//! The seed corpora, made from `fixtures/`: the inputs each target starts
//! from, so that the fuzzer begins at the behaviour of real frames, cameras,
//! poses and configs rather than at noise. Made on demand (`make fuzz`
//! writes them with the `fuzz-seeds` binary; the regression test runs
//! them), so they follow the fixtures.

use std::path::{Path, PathBuf};

use anyhow::Context;
use pitchvision_core::obstacle::ObstacleConfig;
use pitchvision_host::camera_info::load_camera;
use pitchvision_host::image_file::load_rgb;
use pitchvision_host::obstacle_config::config_text;

use crate::bytes::encode_value;
use crate::targets::encode_geometry;
use crate::targets::obstacles::{MAX_HEIGHT, MAX_WIDTH};
use crate::Target;

/// One seed: its target, a name, its bytes.
pub struct Seed {
    /// The target it feeds.
    pub target: Target,
    /// A file name.
    pub name: String,
    /// The input.
    pub bytes: Vec<u8>,
}

/// The repository's `fixtures/`.
pub fn fixtures() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../fixtures")
}

/// A fixture frame scaled (nearest pixel) to `width × height`: RGB bytes.
fn shrink(path: &Path, width: u32, height: u32) -> anyhow::Result<Vec<u8>> {
    let rgb = load_rgb(path)?;
    let (w, h) = (rgb.width(), rgb.height());
    let mut out = Vec::with_capacity((width * height * 3) as usize);
    for y in 0..height {
        let row = rgb.row(y * h / height);
        for x in 0..width {
            let at = 3 * (x * w / width) as usize;
            out.extend_from_slice(&row[at..at + 3]);
        }
    }
    Ok(out)
}

/// The fixture frames (`fixtures/frames/*.png`, label images aside).
fn frames(fixtures: &Path) -> anyhow::Result<Vec<PathBuf>> {
    let dir = fixtures.join("frames");
    let mut frames: Vec<PathBuf> = std::fs::read_dir(&dir)
        .with_context(|| format!("cannot read {}", dir.display()))?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| {
            let name = p.to_string_lossy();
            name.ends_with(".png") && !name.ends_with(".labels.png")
        })
        .collect();
    frames.sort();
    Ok(frames)
}

/// A frame's camera focal length (at `width`) and its pose's height and
/// pitch (radians), from its sidecar.
fn sidecar_geometry(frame: &Path, width: u32) -> anyhow::Result<(f32, f32, f32)> {
    let sidecar = frame.with_extension("json");
    let camera = load_camera(&sidecar)?;
    let fx = camera.intrinsics().fx * width as f32 / camera.intrinsics().width as f32;
    let text = std::fs::read_to_string(&sidecar)?;
    let value: serde_json::Value = serde_json::from_str(&text)?;
    let pose = &value["pose"];
    let height = pose["height_m"].as_f64().context("no pose height")? as f32;
    let pitch = (pose["pitch_deg"].as_f64().context("no pose pitch")? as f32).to_radians();
    Ok((fx, height, pitch))
}

fn stem(path: &Path) -> String {
    path.file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_default()
}

/// Every target's seeds.
pub fn all(fixtures: &Path) -> anyhow::Result<Vec<Seed>> {
    let mut seeds = Vec::new();
    let mut add = |target, name: String, bytes| {
        seeds.push(Seed {
            target,
            name,
            bytes,
        })
    };
    let defaults = ObstacleConfig::default();
    let (w, h) = (MAX_WIDTH, MAX_HEIGHT);
    for (k, frame) in frames(fixtures)?.iter().enumerate() {
        let (focal, height_m, pitch) = sidecar_geometry(frame, w)?;
        let pixels = shrink(frame, w, h)?;
        // Obstacles: fixed thresholds, and the field model on every other frame.
        for flags in [0u8, 1].into_iter().take(1 + (k % 2 == 0) as usize) {
            let mut bytes = vec![flags, (w - 4) as u8, (h - 4) as u8];
            bytes.extend(encode_geometry(w, h, focal, height_m, pitch));
            bytes.push(defaults.opening_radius as u8);
            bytes.push((defaults.column_step - 1) as u8);
            for (v, lo, hi) in [
                (defaults.line_width_m, 0.0, 0.3),
                (defaults.line_margin_px, -1.0, 4.0),
                (defaults.junction_factor, 0.0, 3.0),
                (defaults.max_range_m.min(20.0), 0.0, 20.0),
            ] {
                bytes.extend(encode_value(v, lo, hi));
            }
            bytes.extend_from_slice(&pixels);
            add(Target::Obstacles, format!("{}_{flags}", stem(frame)), bytes);
        }
        // The scale map of the frame's camera and pose at 160 × 120.
        let mut bytes = vec![159, 119, (k % 3) as u8];
        bytes.extend(encode_geometry(160, 120, focal * 2.5, height_m, pitch));
        let grid = pitchvision_core::ScaleGridConfig::DEFAULT;
        bytes.extend(encode_value(grid.line_width_m, 0.0, 0.3));
        bytes.extend(encode_value(grid.refine_tolerance, 0.0, 0.1));
        add(Target::ScaleMap, stem(frame), bytes);
        // Replay: the frame as a small PNG, with and without its sidecar.
        let mut png = Vec::new();
        image::RgbImage::from_raw(w, h, pixels.clone())
            .context("frame buffer")?
            .write_to(&mut std::io::Cursor::new(&mut png), image::ImageFormat::Png)?;
        let sidecar = std::fs::read(frame.with_extension("json"))?;
        if k < 3 {
            let mut bytes = u16::try_from(sidecar.len())?.to_le_bytes().to_vec();
            bytes.extend_from_slice(&sidecar);
            bytes.extend_from_slice(&png);
            add(Target::Replay, stem(frame), bytes);
            let mut bare = u16::MAX.to_le_bytes().to_vec();
            bare.extend_from_slice(&png);
            add(Target::Replay, format!("{}_bare", stem(frame)), bare);
        }
        // Pixels: the frame's first 16 × 12 pixels in every format.
        if k == 0 {
            for format in 0..8u8 {
                let mut bytes = vec![format, 16, 12, format % 3, 0];
                bytes.extend(pixels.iter().take(16 * 12 * 3));
                add(Target::Pixels, format!("format{format}"), bytes);
            }
        }
    }
    let mut cameras: Vec<PathBuf> = std::fs::read_dir(fixtures.join("cameras"))?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .collect();
    cameras.sort();
    for camera in cameras {
        add(Target::CameraInfo, stem(&camera), std::fs::read(&camera)?);
    }
    for (name, config) in [
        ("fixed", ObstacleConfig::default()),
        ("adaptive", ObstacleConfig::adaptive()),
    ] {
        add(
            Target::Config,
            name.into(),
            config_text(&config).into_bytes(),
        );
    }
    let mut poses: Vec<PathBuf> = std::fs::read_dir(fixtures.join("poses"))?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .collect();
    poses.sort();
    for pose in poses {
        let mut value: serde_json::Value = serde_json::from_slice(&std::fs::read(&pose)?)?;
        if let Some(object) = value.as_object_mut() {
            object.insert("timestamp_s".into(), 12.5.into());
        }
        add(Target::PosePacket, stem(&pose), serde_json::to_vec(&value)?);
    }
    // Detections: one head of 4 × 3 cells, 3 classes, one confident cell;
    // and two decoded rows.
    let anchors: Vec<u8> = [10.0, 20.0, 40.0, 40.0, 100.0, 50.0]
        .iter()
        .flat_map(|&v| encode_value(v, 0.0, 400.0))
        .collect();
    let mut head = vec![0u8, 2, 3, 2, 32];
    head.extend(&anchors);
    for (v, hi) in [(0.25, 1.0), (0.45, 1.0), (0.8, 1.5)] {
        head.extend(encode_value(v, 0.0, hi));
    }
    let mut values = vec![-10.0f32; 3 * 8 * 12];
    for (k, v) in [(0, 0.0), (1, 0.0), (2, 0.7), (3, 0.0), (4, 4.0), (7, 3.0)] {
        values[(8 + k) * 12 + 6] = v;
    }
    let mut decoded = head.clone();
    decoded[0] = 1;
    head.extend(values.iter().flat_map(|v| v.to_le_bytes()));
    add(Target::Detections, "head".into(), head);
    decoded.push(2);
    let rows = [100.0f32, 80.0, 20.0, 30.0, 0.9, 0.1, 0.2, 0.8];
    decoded.extend(rows.iter().chain(&rows).flat_map(|v| v.to_le_bytes()));
    add(Target::Detections, "decoded".into(), decoded);
    Ok(seeds)
}

/// Writes every target's seeds to `out/TARGET/NAME`; the count per target.
pub fn write(fixtures: &Path, out: &Path) -> anyhow::Result<Vec<(Target, usize)>> {
    let seeds = all(fixtures)?;
    let mut counts = Vec::new();
    for target in Target::ALL {
        let dir = out.join(target.name());
        std::fs::create_dir_all(&dir)
            .with_context(|| format!("cannot create {}", dir.display()))?;
        let mine: Vec<&Seed> = seeds.iter().filter(|s| s.target == target).collect();
        for seed in &mine {
            std::fs::write(dir.join(&seed.name), &seed.bytes)?;
        }
        counts.push((target, mine.len()));
    }
    Ok(counts)
}
