//! `pitchvision dataset check`, `dataset s-planes` and `dataset inputs` on
//! a small dataset made as a team would make one: two fixture frames of two
//! cameras with their YOLO labels, and sidecars rewritten by hand with the
//! camera in `camera_info` form and the pose as a 4×4 `camera_to_ground`
//! matrix. The S planes, letterboxed to 416×320, are held to the core's
//! exact S at each network pixel's camera pixel; the letterboxed frames to
//! a float bilinear interpolation and their padding, the moved labels to
//! the letterbox's arithmetic; a frame without a pose and bad labels are
//! reported by name.
use std::path::Path;

use pitchvision_core::tensor::{Letterbox, S_CHANNEL_PX_PER_M};
use pitchvision_core::{CameraGeometry, CameraPose, Point2};
use pitchvision_host::camera_info::{load_camera, CameraInfo};
use pitchvision_host::cli::run_with_args;
use pitchvision_host::detector::{S_CHANNEL_FLOOR_PX_PER_M, S_CHANNEL_TOLERANCE};
use pitchvision_host::image_file::{load_rgb, RgbImage};
use pitchvision_host::pose_file::load_pose;
use pitchvision_testkit::{fixture, read_npy_f32};

const FRAMES: [&str; 2] = ["ball_near_1440x1088", "robots_near_640x480"];

/// Copies a fixture frame and its labels into `dir`, with a sidecar of the
/// camera and a 4×4 pose (`pose: false` leaves the pose out).
fn add_frame(dir: &Path, name: &str, as_name: &str, pose: bool) {
    let from = fixture(&format!("frames/{name}.json"));
    std::fs::copy(
        fixture(&format!("frames/{name}.png")),
        dir.join(format!("{as_name}.png")),
    )
    .unwrap();
    std::fs::copy(
        fixture(&format!("frames/{name}.txt")),
        dir.join(format!("{as_name}.txt")),
    )
    .unwrap();
    let camera = CameraInfo::from_model(&load_camera(&from).unwrap(), "team");
    let mut sidecar = serde_json::json!({ "camera": camera });
    if pose {
        let matrix = load_pose(&from).unwrap().to_row_major();
        sidecar["pose"] = serde_json::json!({ "camera_to_ground": matrix });
    }
    std::fs::write(dir.join(format!("{as_name}.json")), sidecar.to_string()).unwrap();
}

fn dataset(args: &[&str]) -> anyhow::Result<String> {
    let mut out = Vec::new();
    let mut full = vec!["pitchvision", "dataset"];
    full.extend_from_slice(args);
    run_with_args(full, &mut out)?;
    Ok(String::from_utf8(out).unwrap())
}

#[test]
fn a_team_dataset_is_checked_and_gets_the_detectors_s_planes() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    for name in FRAMES {
        add_frame(d, name, name, true);
    }
    let path = d.display().to_string();
    let report = dataset(&["check", &path]).unwrap();
    assert!(report.contains("2 frames"), "{report}");
    assert!(report.contains("camera 640×480: 1 frames"), "{report}");
    assert!(report.contains("camera 1440×1088: 1 frames"), "{report}");

    let written = dataset(&["s-planes", &path, "--size", "416x320"]).unwrap();
    assert!(written.contains("2 S planes"), "{written}");
    let mut errors = Vec::new();
    for name in FRAMES {
        let sidecar = d.join(format!("{name}.json"));
        let geometry =
            CameraGeometry::new(load_camera(&sidecar).unwrap(), load_pose(&sidecar).unwrap());
        let i = geometry.model().intrinsics();
        let letterbox = Letterbox::new(i.width, i.height, 416, 320).unwrap();
        let (rows, columns, values) = read_npy_f32(&d.join(format!("{name}.s.npy")));
        assert_eq!((rows, columns), (320, 416));
        for y in (letterbox.pad_y..letterbox.pad_y + letterbox.inner_height).step_by(3) {
            for x in (letterbox.pad_x..letterbox.pad_x + letterbox.inner_width).step_by(3) {
                let (cx, cy) = letterbox.to_camera(x as f32, y as f32);
                let Ok(exact) = geometry.local_scale(Point2::new(cx, cy)) else {
                    continue;
                };
                // S in network pixels per metre.
                let exact = exact.scale_px_per_m * letterbox.scale;
                if !(exact.is_finite() && exact < 20_000.0) {
                    continue;
                }
                let value = values[y as usize * 416 + x as usize] * S_CHANNEL_PX_PER_M;
                let bound = S_CHANNEL_TOLERANCE * exact + S_CHANNEL_FLOOR_PX_PER_M;
                errors.push((value - exact).abs() / bound);
            }
        }
    }
    assert!(errors.len() > 5_000, "{} pixels checked", errors.len());
    errors.sort_by(f32::total_cmp);
    let (p99, max) = (errors[errors.len() * 99 / 100], *errors.last().unwrap());
    assert!(
        p99 < 1.0 && max < 2.0,
        "p99 {p99}, max {max} (of 3 % + 0.25 px/m)"
    );

    // A frame without a pose, a class the model lacks, a box off the image.
    add_frame(d, FRAMES[1], "no_pose", false);
    std::fs::write(
        d.join("robots_near_640x480.txt"),
        "5 0.5 0.5 0.1 0.1\n0 0.98 0.5 0.1 0.1\n",
    )
    .unwrap();
    let error = format!("{:#}", dataset(&["check", &path]).unwrap_err());
    assert!(error.contains("3 problems"), "{error}");
    let mut out = Vec::new();
    let _ = run_with_args(["pitchvision", "dataset", "check", &path], &mut out);
    let report = String::from_utf8(out).unwrap();
    assert!(report.contains("no_pose.png: no pose"), "{report}");
    assert!(
        report.contains("robots_near_640x480.txt:1: class 5"),
        "{report}"
    );
    assert!(
        report.contains("robots_near_640x480.txt:2: box"),
        "{report}"
    );
    let error = format!("{:#}", dataset(&["s-planes", &path]).unwrap_err());
    assert!(error.contains("no_pose.png: no pose"), "{error}");
    let written = dataset(&["s-planes", &path, "--skip-missing-pose"]).unwrap();
    assert!(
        written.contains("2 S planes") && written.contains("1 frames without a pose"),
        "{written}"
    );
}

#[test]
fn pose_error_copies_are_the_s_planes_of_the_shifted_poses() {
    // A pitch error of 3°: each copy equals the exact S plane of a dataset
    // whose sidecars carry the shifted pose, written as a team would write it.
    let dir = tempfile::tempdir().unwrap();
    let (d, shifted) = (dir.path().join("team"), dir.path().join("shifted"));
    std::fs::create_dir_all(&d).unwrap();
    std::fs::create_dir_all(&shifted).unwrap();
    for name in FRAMES {
        add_frame(&d, name, name, true);
        add_frame(&shifted, name, name, true);
        let sidecar = shifted.join(format!("{name}.json"));
        let pose = load_pose(&sidecar).unwrap();
        let (yaw, pitch, roll) = pose.angles();
        let turned = CameraPose::from_height_and_angles(
            pose.height_m(),
            yaw,
            pitch + 3f32.to_radians(),
            roll,
        )
        .unwrap();
        let moved = CameraPose::from_transform(
            turned.camera_to_ground().rotation(),
            pose.camera_to_ground().translation(),
        )
        .unwrap();
        let mut json: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(&sidecar).unwrap()).unwrap();
        json["pose"] = serde_json::json!({ "camera_to_ground": moved.to_row_major() });
        std::fs::write(&sidecar, json.to_string()).unwrap();
    }
    let (path, shifted_path) = (d.display().to_string(), shifted.display().to_string());
    let written = dataset(&[
        "s-planes",
        &path,
        "--pitch-error-deg",
        "3",
        "--pose-copies",
        "1",
    ])
    .unwrap();
    assert!(
        written.contains("2 S planes") && written.contains("NAME.s.poseK.npy"),
        "{written}"
    );
    dataset(&["s-planes", &shifted_path]).unwrap();
    for name in FRAMES {
        let copy = read_npy_f32(&d.join(format!("{name}.s.pose0.npy")));
        let reference = read_npy_f32(&shifted.join(format!("{name}.s.npy")));
        assert_eq!((copy.0, copy.1), (reference.0, reference.1));
        let worst = copy
            .2
            .iter()
            .zip(&reference.2)
            .map(|(a, b)| (a - b).abs())
            .fold(0.0f32, f32::max);
        assert!(worst < 1e-4, "{name}: {worst}");
        // The exact plane is not written beside the copies.
        assert!(!d.join(format!("{name}.s.npy")).exists());
    }

    // Noise: each copy its own draw, the same on a second run.
    let noisy = [
        "--pose-noise-seed",
        "5",
        "--pitch-sigma-deg",
        "2",
        "--height-sigma-rel",
        "0.05",
    ];
    let args = |copies: &'static str| {
        let mut a = vec!["s-planes", path.as_str()];
        a.extend_from_slice(&noisy);
        a.extend_from_slice(&["--pose-copies", copies]);
        a
    };
    dataset(&args("2")).unwrap();
    let read = |k: usize| std::fs::read(d.join(format!("{}.s.pose{k}.npy", FRAMES[1]))).unwrap();
    let (first, second) = (read(0), read(1));
    assert_ne!(first, second);
    dataset(&args("2")).unwrap();
    assert_eq!((read(0), read(1)), (first, second));

    let error = format!(
        "{:#}",
        dataset(&["s-planes", &path, "--pose-copies", "2"]).unwrap_err()
    );
    assert!(error.contains("needs a pose error"), "{error}");
    let error = format!(
        "{:#}",
        dataset(&["s-planes", &path, "--pitch-error-deg", "2"]).unwrap_err()
    );
    assert!(error.contains("--pose-copies"), "{error}");
}

/// The value of channel `c` at network pixel `(x, y)` by bilinear
/// interpolation in floats, straight from the letterbox's definition.
fn bilinear(frame: &RgbImage, letterbox: &Letterbox, x: u32, y: u32, c: usize) -> f32 {
    let (cx, cy) = letterbox.to_camera(x as f32, y as f32);
    let (w, h) = (frame.width() as f32 - 1.0, frame.height() as f32 - 1.0);
    let (cx, cy) = (cx.clamp(0.0, w), cy.clamp(0.0, h));
    let (x0, y0) = (cx.floor(), cy.floor());
    let (fx, fy) = (cx - x0, cy - y0);
    let at = |x: f32, y: f32| frame.row(y.min(h) as u32)[3 * x.min(w) as usize + c] as f32;
    let top = at(x0, y0) * (1.0 - fx) + at(x0 + 1.0, y0) * fx;
    let bottom = at(x0, y0 + 1.0) * (1.0 - fx) + at(x0 + 1.0, y0 + 1.0) * fx;
    top * (1.0 - fy) + bottom * fy
}

#[test]
fn a_team_dataset_gets_its_network_inputs() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    for name in FRAMES {
        add_frame(d, name, name, true);
    }
    add_frame(d, FRAMES[1], "no_pose", false);
    let path = d.display().to_string();
    let written = dataset(&["inputs", &path]).unwrap();
    assert!(
        written.contains("3 frames") && written.contains("2 with an S plane"),
        "{written}"
    );
    assert!(d.join("robots_near_640x480.s.npy").exists());
    assert!(!d.join("no_pose.s.npy").exists());
    // A second run reads the frames, not the inputs it wrote.
    let again = dataset(&["inputs", &path]).unwrap();
    assert!(again.contains("3 frames"), "{again}");
    for name in FRAMES {
        let frame = load_rgb(&d.join(format!("{name}.png"))).unwrap();
        let net = load_rgb(&d.join(format!("{name}.net.png"))).unwrap();
        assert_eq!((net.width(), net.height()), (416, 320));
        let pixel = |x: u32, y: u32| &net.row(y)[3 * x as usize..3 * x as usize + 3];
        let letterbox = Letterbox::new(frame.width(), frame.height(), 416, 320).unwrap();
        // 640×480: scale 0.65, 416×312 inside, 4 rows of padding above and
        // below; 1440×1088: scale 416/1440, 416×314 inside, 3 rows.
        let (pad, inner) = match frame.width() {
            640 => (4, 312),
            _ => (3, 314),
        };
        assert_eq!((letterbox.pad_y, letterbox.inner_height), (pad, inner));
        for x in 0..416 {
            for y in (0..pad).chain(pad + inner..320) {
                assert_eq!(pixel(x, y), [114; 3], "padding at ({x}, {y})");
            }
        }
        for y in (pad..pad + inner).step_by(7) {
            for x in (0..416).step_by(5) {
                for c in 0..3 {
                    let expected = bilinear(&frame, &letterbox, x, y, c);
                    let got = pixel(x, y)[c] as f32;
                    assert!(
                        (got - expected).abs() <= 1.5,
                        "{name} ({x}, {y}): {got} vs {expected}"
                    );
                }
            }
        }
        // Labels: x unchanged (the width fills the input), y squeezed into
        // the inner rows below the padding.
        let original = std::fs::read_to_string(d.join(format!("{name}.txt"))).unwrap();
        let moved = std::fs::read_to_string(d.join(format!("{name}.net.txt"))).unwrap();
        assert_eq!(original.lines().count(), moved.lines().count());
        assert!(moved.lines().count() > 0);
        let numbers = |line: &str| -> Vec<f64> {
            line.split_whitespace()
                .map(|v| v.parse().unwrap())
                .collect()
        };
        for (a, b) in original.lines().zip(moved.lines()) {
            let (a, b) = (numbers(a), numbers(b));
            let squeeze = inner as f64 / 320.0;
            assert_eq!(a[0], b[0]);
            for (got, want) in [
                (b[1], a[1]),
                (b[2], a[2] * squeeze + pad as f64 / 320.0),
                (b[3], a[3]),
                (b[4], a[4] * squeeze),
            ] {
                // The inner height is rounded to whole rows: within 1/2 px.
                assert!((got - want).abs() < 0.6 / 320.0, "{got} vs {want}");
            }
        }
    }
    // A label line the model cannot take is an error naming it.
    std::fs::write(d.join("no_pose.txt"), "7 0.5 0.5 0.1 0.1\n").unwrap();
    let error = format!("{:#}", dataset(&["inputs", &path]).unwrap_err());
    assert!(error.contains("no_pose.txt:1: class 7"), "{error}");
}

#[test]
fn coco_labels_give_what_the_yolo_files_give() {
    // The renderer writes both forms of the same boxes.
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let path = d.display().to_string();
    let mut out = Vec::new();
    run_with_args(
        [
            "pitchvision",
            "synth",
            "--out",
            &path,
            "--count",
            "4",
            "--seed",
            "5",
            "--split",
            "train",
            "--size",
            "200x150",
            "--supersample",
            "1",
        ],
        &mut out,
    )
    .unwrap();
    let coco = d.join("coco_train.json").display().to_string();
    let report = dataset(&["check", &path, "--coco", &coco]).unwrap();
    assert!(report.contains("4 frames"), "{report}");
    // The files of the split whose names end in `suffix`, sorted.
    let files_ending = |suffix: &str| -> Vec<std::path::PathBuf> {
        let mut files: Vec<_> = std::fs::read_dir(d.join("images/train"))
            .unwrap()
            .map(|e| e.unwrap().path())
            .filter(|p| p.to_string_lossy().ends_with(suffix))
            .collect();
        files.sort();
        files
    };
    let net_labels = || -> Vec<Vec<f64>> {
        let files = files_ending(".net.txt");
        assert_eq!(files.len(), 4);
        files
            .iter()
            .flat_map(|f| {
                let text = std::fs::read_to_string(f).unwrap();
                let mut lines: Vec<Vec<f64>> = text
                    .lines()
                    .map(|l| l.split_whitespace().map(|v| v.parse().unwrap()).collect())
                    .collect();
                lines.sort_by(|a, b| a.partial_cmp(b).unwrap());
                lines
            })
            .collect()
    };
    dataset(&["inputs", &path, "--size", "160x128"]).unwrap();
    let from_yolo = net_labels();
    dataset(&["inputs", &path, "--size", "160x128", "--coco", &coco]).unwrap();
    let from_coco = net_labels();
    assert!(!from_yolo.is_empty());
    assert_eq!(from_yolo.len(), from_coco.len());
    for (a, b) in from_yolo.iter().zip(&from_coco) {
        assert_eq!(a[0], b[0]);
        for k in 1..5 {
            assert!((a[k] - b[k]).abs() < 1e-5, "{a:?} vs {b:?}");
        }
    }
    // Robots as an ignored region: out of the labels, into
    // NAME.net.ignore.txt at the same place, class 0 (the first region).
    let report = dataset(&[
        "inputs",
        &path,
        "--size",
        "160x128",
        "--coco",
        &coco,
        "--classes",
        "ball,goalpost",
        "--ignore",
        "robot",
    ])
    .unwrap();
    let robots: Vec<&Vec<f64>> = from_yolo.iter().filter(|l| l[0] == 2.0).collect();
    assert!(!robots.is_empty());
    assert!(
        report.contains(&format!("{} boxes of ignored regions", robots.len())),
        "{report}"
    );
    assert!(net_labels().iter().all(|l| l[0] != 2.0));
    let region_files = || files_ending(".net.ignore.txt");
    let mut regions: Vec<Vec<f64>> = region_files()
        .iter()
        .flat_map(|f| {
            let text = std::fs::read_to_string(f).unwrap();
            text.lines()
                .map(|l| l.split_whitespace().map(|v| v.parse().unwrap()).collect())
                .collect::<Vec<Vec<f64>>>()
        })
        .collect();
    assert_eq!(region_files().len(), 4);
    regions.sort_by(|a, b| a[1].partial_cmp(&b[1]).unwrap());
    let mut robots: Vec<Vec<f64>> = robots.into_iter().cloned().collect();
    robots.sort_by(|a, b| a[1].partial_cmp(&b[1]).unwrap());
    assert_eq!(regions.len(), robots.len());
    for (region, robot) in regions.iter().zip(&robots) {
        assert_eq!(region[0], 0.0);
        for k in 1..5 {
            assert!(
                (region[k] - robot[k]).abs() < 1e-5,
                "{region:?} vs {robot:?}"
            );
        }
    }
    // Without --ignore, no regions of that run stay behind.
    dataset(&["inputs", &path, "--size", "160x128", "--coco", &coco]).unwrap();
    assert!(region_files().is_empty());
    // Regions need COCO categories.
    assert!(dataset(&["inputs", &path, "--ignore", "robot"]).is_err());
}
