//! `pitchvision synth`: determinism, boxes against the core projection,
//! occlusion, and label files that parse.

use glam::{Mat3, Vec3};
use pitchvision_core::{CameraGeometry, Ground, Point3};
use pitchvision_host::detector::{S_CHANNEL_FLOOR_PX_PER_M, S_CHANNEL_TOLERANCE};
use pitchvision_host::synth::render::{render, RenderSetup};
use pitchvision_host::synth::scene::{
    field_markings, Class, Look, Material, Object, Part, Scene, Semantic,
};
use pitchvision_host::synth::shapes::Shape;
use pitchvision_host::synth::{default_camera, run_synth, SynthOptions};
use pitchvision_testkit::pose_deg;

fn options(out: &std::path::Path, seed: u64) -> SynthOptions {
    SynthOptions {
        out: out.to_owned(),
        count: 3,
        seed,
        camera: default_camera().unwrap(),
        size: Some((160, 120)),
        split: "val".into(),
        supersample: 1,
        threads: 2,
        progress: false,
        s_channel: false,
        distractors: 2,
        randomise: false,
        league: Default::default(),
    }
}

#[test]
fn s_channel_files_hold_the_scale_map() {
    // The training S (written by the detector's own code path) against the
    // exact per-pixel S = sqrt|det J| of the core's projection, at the
    // network size, in units of the grid's promise at a cell centre (3 % of
    // S plus 0.25 px/m): measured p99 0.87, max 1.25 (4 frames, every 5th
    // pixel below the horizon; before the 0.25 px/m floor the relative error
    // was p99 2.6 %, max 5.0 %).
    let dir = tempfile::tempdir().unwrap();
    let mut opts = options(dir.path(), 5);
    opts.count = 4;
    opts.size = Some((416, 320));
    opts.s_channel = true;
    run_synth(&opts, &mut Vec::new()).unwrap();
    let mut errors = Vec::new();
    for entry in std::fs::read_dir(dir.path().join("images/val")).unwrap() {
        let path = entry.unwrap().path();
        let Some(stem) = path.to_str().unwrap().strip_suffix(".s.npy") else {
            continue;
        };
        let name = std::path::Path::new(stem)
            .file_name()
            .unwrap()
            .to_str()
            .unwrap();
        let sidecar = dir.path().join(format!("meta/val/{name}.json"));
        let geometry = CameraGeometry::new(
            pitchvision_host::camera_info::load_camera(&sidecar).unwrap(),
            pitchvision_host::pose_file::load_pose(&sidecar).unwrap(),
        );
        let (rows, columns, values) = pitchvision_testkit::read_npy_f32(&path);
        assert_eq!((rows, columns), (320, 416));
        for y in (0..320).step_by(5) {
            for x in (0..416).step_by(5) {
                let value = values[y * 416 + x] * 512.0;
                let pixel = pitchvision_core::Point2::new(x as f32, y as f32);
                match geometry.local_scale(pixel) {
                    Ok(exact)
                        if exact.scale_px_per_m.is_finite() && exact.scale_px_per_m < 20_000.0 =>
                    {
                        // In units of the grid's promise at a cell centre:
                        // 3 % of S plus the 0.25 px/m floor.
                        let bound =
                            S_CHANNEL_TOLERANCE * exact.scale_px_per_m + S_CHANNEL_FLOOR_PX_PER_M;
                        errors.push((value - exact.scale_px_per_m).abs() / bound);
                    }
                    _ => {}
                }
            }
        }
    }
    assert!(errors.len() > 10_000, "{} pixels checked", errors.len());
    errors.sort_by(f32::total_cmp);
    let p99 = errors[errors.len() * 99 / 100];
    let max = *errors.last().unwrap();
    assert!(
        p99 < 1.0 && max < 2.0,
        "p99 {p99}, max {max} (of 3 % + 0.25 px/m)"
    );
}

fn files(dir: &std::path::Path) -> Vec<(String, Vec<u8>)> {
    let mut out = Vec::new();
    let mut stack = vec![dir.to_owned()];
    while let Some(path) = stack.pop() {
        for entry in std::fs::read_dir(&path).unwrap() {
            let entry = entry.unwrap().path();
            if entry.is_dir() {
                stack.push(entry);
            } else {
                let name = entry.strip_prefix(dir).unwrap().display().to_string();
                out.push((name, std::fs::read(&entry).unwrap()));
            }
        }
    }
    out.sort();
    out
}

#[test]
fn same_seed_same_bytes() {
    let (a, b, c) = (
        tempfile::tempdir().unwrap(),
        tempfile::tempdir().unwrap(),
        tempfile::tempdir().unwrap(),
    );
    run_synth(&options(a.path(), 42), &mut Vec::new()).unwrap();
    let mut other_threads = options(b.path(), 42);
    other_threads.threads = 1;
    run_synth(&other_threads, &mut Vec::new()).unwrap();
    run_synth(&options(c.path(), 43), &mut Vec::new()).unwrap();
    let (fa, fb, fc) = (files(a.path()), files(b.path()), files(c.path()));
    assert_eq!(
        fa.len(),
        3 * 4 + 2,
        "{:?}",
        fa.iter().map(|f| &f.0).collect::<Vec<_>>()
    );
    assert!(fa == fb, "same seed, different bytes");
    assert!(fa != fc, "different seeds, same bytes");
}

fn quiet_look() -> Look {
    Look {
        exposure: 1.0,
        white_balance: [1.0; 3],
        light_direction: Vec3::Z,
        ambient: 0.5,
        noise_sigma: 0.0,
        vignetting: 0.0,
        motion_blur_px: 0,
        jpeg_quality: None,
        carpet_tint: [1.0; 3],
        texture_seed: 1,
        ..Look::plain()
    }
}

fn ball(x: f32, y: f32, radius: f32) -> Object {
    let part = Part {
        shape: Shape::Sphere {
            centre: Vec3::new(x, y, radius),
            radius,
        },
        material: Material::Football,
    };
    Object::new(Some(Class::Ball), Semantic::Ball, "ball", vec![part], true)
}

/// Sphere surface points projected with the core camera model: the box the
/// renderer must find for an unoccluded sphere.
fn projected_box(geometry: &CameraGeometry, centre: Vec3, radius: f32) -> [f32; 4] {
    let mut b = [
        f32::INFINITY,
        f32::INFINITY,
        f32::NEG_INFINITY,
        f32::NEG_INFINITY,
    ];
    for i in 0..200 {
        for j in 0..100 {
            let (azimuth, polar) = (
                i as f32 / 200.0 * std::f32::consts::TAU,
                j as f32 / 99.0 * std::f32::consts::PI,
            );
            let p = centre
                + radius
                    * Vec3::new(
                        polar.sin() * azimuth.cos(),
                        polar.sin() * azimuth.sin(),
                        polar.cos(),
                    );
            let point: Point3<Ground> = Point3::from_vec(p);
            let pixel = geometry.ground_to_pixel(point).unwrap();
            // COCO edges are centre coordinates + 0.5.
            let (x, y) = (pixel.x() + 0.5, pixel.y() + 0.5);
            b = [b[0].min(x), b[1].min(y), b[2].max(x), b[3].max(y)];
        }
    }
    b
}

#[test]
fn boxes_agree_with_the_core_projection() {
    let camera = default_camera().unwrap().resized(480, 360).unwrap();
    let geometry = CameraGeometry::new(camera, pose_deg(0.6, 10.0, 30.0, 4.0));
    let setup = RenderSetup::new(&geometry, 4, &field_markings());
    for (x, y, radius) in [(1.2, 0.3, 0.11), (2.5, -0.4, 0.2), (0.8, 0.6, 0.07)] {
        let scene = Scene {
            markings: field_markings(),
            objects: vec![ball(x, y, radius)],
            look: quiet_look(),
        };
        let rendered = render(&scene, &geometry, (0.0, 0.0, 0.0), &setup, 1, 2);
        let found = rendered.visible_extent[0].expect("ball in view");
        let expected = projected_box(&geometry, Vec3::new(x, y, radius), radius);
        for k in 0..4 {
            // One sample (a quarter pixel at 4×4) plus the surface sampling.
            assert!(
                (found[k] - expected[k]).abs() < 0.3,
                "ball at ({x}, {y}): {found:?} vs {expected:?}"
            );
        }
        assert_eq!(rendered.visible_samples[0], rendered.silhouette_samples[0]);
    }
}

#[test]
fn a_fully_occluded_ball_gets_no_box() {
    let camera = default_camera().unwrap().resized(320, 240).unwrap();
    let geometry = CameraGeometry::new(camera, pose_deg(0.6, 0.0, 25.0, 0.0));
    let setup = RenderSetup::new(&geometry, 2, &field_markings());
    let wall = Part {
        shape: Shape::Cuboid {
            centre: Vec3::new(1.0, 0.0, 0.5),
            axes: Mat3::IDENTITY,
            half: Vec3::new(0.05, 1.0, 0.5),
        },
        material: Material::Solid([0.2, 0.2, 0.2]),
    };
    let scene = Scene {
        markings: field_markings(),
        objects: vec![
            ball(2.0, 0.0, 0.11),
            Object::new(None, Semantic::OtherObstacle, "wall", vec![wall], true),
        ],
        look: quiet_look(),
    };
    let rendered = render(&scene, &geometry, (0.0, 0.0, 0.0), &setup, 1, 2);
    assert!(
        rendered.silhouette_samples[0] > 0,
        "the ball is in the view cone"
    );
    assert_eq!(rendered.visible_samples[0], 0);
    assert!(rendered.visible_extent[0].is_none());
    assert!(rendered.semantic.iter().all(|s| *s != Semantic::Ball as u8));
}

#[test]
fn label_files_parse() {
    let dir = tempfile::tempdir().unwrap();
    let mut o = options(dir.path(), 7);
    o.count = 6;
    o.size = Some((320, 240));
    run_synth(&o, &mut Vec::new()).unwrap();
    let mut boxes = 0;
    for entry in std::fs::read_dir(dir.path().join("labels/val")).unwrap() {
        let text = std::fs::read_to_string(entry.unwrap().path()).unwrap();
        for line in text.lines() {
            let fields: Vec<f32> = line
                .split_whitespace()
                .map(|v| v.parse().unwrap())
                .collect();
            assert_eq!(fields.len(), 5, "{line}");
            assert!(fields[0] == fields[0].trunc() && (0.0..3.0).contains(&fields[0]));
            assert!(
                fields[1..].iter().all(|v| (0.0..=1.0).contains(v)),
                "{line}"
            );
            boxes += 1;
        }
    }
    let coco: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.path().join("coco_val.json")).unwrap())
            .unwrap();
    assert_eq!(coco["categories"].as_array().unwrap().len(), 3);
    assert_eq!(coco["images"].as_array().unwrap().len(), 6);
    let annotations = coco["annotations"].as_array().unwrap();
    assert_eq!(annotations.len(), boxes, "COCO and YOLO disagree");
    for a in annotations {
        let b: Vec<f64> = a["bbox"]
            .as_array()
            .unwrap()
            .iter()
            .map(|v| v.as_f64().unwrap())
            .collect();
        assert!(
            b[0] >= 0.0
                && b[1] >= 0.0
                && b[0] + b[2] <= 320.0 + 1e-3
                && b[1] + b[3] <= 240.0 + 1e-3,
            "{b:?}"
        );
    }
    for entry in std::fs::read_dir(dir.path().join("meta/val")).unwrap() {
        let path = entry.unwrap().path();
        if path.extension().is_some_and(|e| e == "json") {
            let meta: serde_json::Value =
                serde_json::from_str(&std::fs::read_to_string(&path).unwrap()).unwrap();
            // The pose is in the POSE.json form and the camera in camera_info form.
            assert!(meta["pose"]["height_m"].as_f64().unwrap() > 0.3);
            assert_eq!(meta["camera"]["image_width"], 320);
        }
    }
}

#[test]
fn without_distractors_the_scenes_are_the_same_less_the_distractor_balls() {
    let (with, without) = (tempfile::tempdir().unwrap(), tempfile::tempdir().unwrap());
    let mut opts = options(with.path(), 77);
    opts.count = 12;
    run_synth(&opts, &mut std::io::sink()).unwrap();
    opts.out = without.path().to_owned();
    opts.distractors = 0;
    run_synth(&opts, &mut std::io::sink()).unwrap();
    let objects =
        |dir: &std::path::Path, name: &str| -> (Vec<(String, [f64; 3])>, serde_json::Value) {
            let text = std::fs::read_to_string(dir.join("meta/val").join(name)).unwrap();
            let json: serde_json::Value = serde_json::from_str(&text).unwrap();
            let list = json["objects"]
                .as_array()
                .unwrap()
                .iter()
                .map(|o| {
                    let p = &o["position_field_m"];
                    let at = |i: usize| p[i].as_f64().unwrap();
                    (
                        o["kind"].as_str().unwrap().to_owned(),
                        [at(0), at(1), at(2)],
                    )
                })
                .collect();
            (list, json["distractors_max"].clone())
        };
    let mut names: Vec<_> = std::fs::read_dir(with.path().join("meta/val"))
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|n| n.ends_with(".json"))
        .collect();
    names.sort();
    assert_eq!(names.len(), 12);
    let mut removed = 0;
    for name in &names {
        let (with_list, with_max) = objects(with.path(), name);
        let (without_list, without_max) = objects(without.path(), name);
        assert_eq!((with_max, without_max), (2.into(), 0.into()));
        let kept: Vec<_> = with_list
            .iter()
            .filter(|(kind, _)| kind != "distractor ball")
            .cloned()
            .collect();
        removed += with_list.len() - kept.len();
        assert_eq!(kept, without_list, "{name}");
    }
    assert!(removed > 0, "no frame had a distractor to remove");
    let yaml = std::fs::read_to_string(without.path().join("dataset.yaml")).unwrap();
    assert!(yaml.contains("distractors_max: 0"), "{yaml}");
}

#[test]
fn randomised_looks_keep_the_scenes_and_their_labels() {
    // The same scenes, poses and boxes; other pixels in most frames; the
    // same bytes on any thread count.
    let (plain, randomised, again) = (
        tempfile::tempdir().unwrap(),
        tempfile::tempdir().unwrap(),
        tempfile::tempdir().unwrap(),
    );
    let mut opts = options(plain.path(), 91);
    opts.count = 10;
    run_synth(&opts, &mut std::io::sink()).unwrap();
    opts.randomise = true;
    opts.out = randomised.path().to_owned();
    run_synth(&opts, &mut std::io::sink()).unwrap();
    opts.out = again.path().to_owned();
    opts.threads = 1;
    run_synth(&opts, &mut std::io::sink()).unwrap();
    assert!(
        files(randomised.path()) == files(again.path()),
        "randomised: other bytes on one thread"
    );
    let (a, b) = (files(plain.path()), files(randomised.path()));
    assert_eq!(a.len(), b.len());
    let mut changed_images = 0;
    for ((name, bytes), (other_name, other_bytes)) in a.iter().zip(&b) {
        assert_eq!(name, other_name);
        if name.starts_with("labels/") {
            assert!(bytes == other_bytes, "{name}: labels differ");
        } else if name.starts_with("images/") {
            changed_images += usize::from(bytes != other_bytes);
        } else if name.starts_with("meta/") && name.ends_with(".json") {
            let parse = |b: &[u8]| -> serde_json::Value { serde_json::from_slice(b).unwrap() };
            let (p, r) = (parse(bytes), parse(other_bytes));
            assert_eq!(p["objects"], r["objects"], "{name}");
            assert_eq!(p["pose"], r["pose"], "{name}");
            assert_eq!(r["randomised"], true);
            assert!(p.get("randomised").is_none());
        }
    }
    assert!(changed_images >= 5, "{changed_images} of 10 images changed");
    let yaml = std::fs::read_to_string(randomised.path().join("dataset.yaml")).unwrap();
    assert!(yaml.contains("randomised: true"), "{yaml}");
}

#[test]
fn the_spl_preset_draws_its_ball_goals_and_robots() {
    use pitchvision_host::synth::scene::League;
    let dir = tempfile::tempdir().unwrap();
    let mut opts = options(dir.path(), 12);
    opts.count = 12;
    opts.league = League::Spl;
    run_synth(&opts, &mut std::io::sink()).unwrap();
    let yaml = std::fs::read_to_string(dir.path().join("dataset.yaml")).unwrap();
    assert!(
        yaml.contains("league: spl") && yaml.contains("ball_radius_m: 0.05"),
        "{yaml}"
    );
    let (mut balls, mut posts, mut robots) = (0, 0, 0);
    for entry in std::fs::read_dir(dir.path().join("meta/val")).unwrap() {
        let path = entry.unwrap().path();
        if path.extension().is_none_or(|e| e != "json") {
            continue;
        }
        let json: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(&path).unwrap()).unwrap();
        assert_eq!(json["league"], "spl");
        let height = json["pose"]["height_m"].as_f64().unwrap();
        assert!((0.42..0.56).contains(&height), "camera at {height} m");
        for object in json["objects"].as_array().unwrap() {
            let size = |i: usize| object["size_m"][i].as_f64().unwrap();
            let at = |i: usize| object["position_field_m"][i].as_f64().unwrap();
            match object["kind"].as_str().unwrap() {
                "ball" => {
                    balls += 1;
                    assert!((size(0) - 0.10).abs() < 1e-4, "ball {}", size(0));
                    assert!((at(2) - 0.05).abs() < 1e-4);
                }
                "goal post" => {
                    posts += 1;
                    assert!((at(1).abs() - 0.8).abs() < 1e-4, "post at y {}", at(1));
                    // 0.8 m to the crossbar, plus the capsule's round cap.
                    assert!(size(2) <= 0.86, "post {} high", size(2));
                }
                // NAO-like: 0.55–0.6 m standing, a little lower walking.
                "robot standing" | "robot walking" => {
                    robots += 1;
                    assert!((0.45..0.61).contains(&size(2)), "robot {} high", size(2));
                }
                _ => {}
            }
        }
    }
    assert!(
        balls > 5 && posts == 4 * 12 && robots > 5,
        "{balls} {posts} {robots}"
    );
}

#[test]
fn the_spl_camera_sees_a_nao_frame_as_the_letterbox_does() {
    use pitchvision_core::tensor::Letterbox;
    use pitchvision_core::{Camera, Point3};
    use pitchvision_host::camera_info::load_camera;
    use pitchvision_host::synth::default_camera_for;
    use pitchvision_host::synth::scene::League;
    let nao = load_camera(&pitchvision_testkit::fixture("cameras/nao_640x480.yaml")).unwrap();
    let spl = default_camera_for(League::Spl).unwrap();
    assert_eq!(
        default_camera_for(League::KidSize).unwrap(),
        default_camera().unwrap()
    );
    let (w, h) = (spl.intrinsics().width, spl.intrinsics().height);
    assert_eq!((w, h), (416, 320));
    let letterbox = Letterbox::new(640, 480, w, h).unwrap();
    // Points across the NAO frame and beyond its top and bottom edges: the
    // letterbox maps each one's pixel in the SPL camera back onto its pixel
    // in the NAO camera (to 1e-3 network px).
    let tolerance = 1e-3 / letterbox.scale;
    for (x, y) in [
        (0.0, 0.0),
        (-0.5, 0.3),
        (0.5, -0.37),
        (0.53, 0.4),
        (0.1, -0.41),
    ] {
        let point: Point3<Camera> = Point3::new(x, y, 1.0);
        let (a, b) = (nao.project(point).unwrap(), spl.project(point).unwrap());
        let (camera_x, camera_y) = letterbox.to_camera(b.x(), b.y());
        assert!(
            (camera_x - a.x()).abs() < tolerance && (camera_y - a.y()).abs() < tolerance,
            "{a:?} {b:?}"
        );
    }
    // The NAO camera's horizontal field of view: 2 atan(320 / 600).
    let half = (spl.intrinsics().width as f32 / 2.0) / spl.intrinsics().fx;
    assert!((2.0 * half.atan().to_degrees() - 56.145).abs() < 0.01);
}

#[test]
fn spl_frames_through_the_nao_camera_keep_the_ball_in_view() {
    use pitchvision_host::synth::default_camera_for;
    use pitchvision_host::synth::scene::League;
    // The NAO head camera sees 56° across: objects scattered as for the
    // wide-angle camera (σ 1.2 m around the look-at point) leave the ball in
    // 11 of these 60 frames; scattered by the SPL preset, in 21.
    let dir = tempfile::tempdir().unwrap();
    let mut opts = options(dir.path(), 21);
    opts.count = 60;
    opts.league = League::Spl;
    opts.camera = default_camera_for(League::Spl).unwrap();
    opts.size = Some((208, 160));
    opts.distractors = 0;
    run_synth(&opts, &mut std::io::sink()).unwrap();
    let with_ball = std::fs::read_dir(dir.path().join("labels/val"))
        .unwrap()
        .filter(|entry| {
            let text = std::fs::read_to_string(entry.as_ref().unwrap().path()).unwrap();
            text.lines().any(|line| line.starts_with("0 "))
        })
        .count();
    assert!(with_ball >= 18, "{with_ball} of 60 frames hold a ball");
}
