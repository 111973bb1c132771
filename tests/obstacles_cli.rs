//! `pitchvision obstacles` on the fixture frames: ground truth, golden JSON
//! (determinism), stage dumps, and clear errors on bad input.
//!
//! Golden files are rewritten only on purpose: `REGENERATE=1 cargo test
//! --test obstacles_cli`, then read the diff before committing.

use std::path::{Path, PathBuf};

use pitchvision_host::cli::run_with_args;
use pitchvision_testkit::fixture;
use serde::Deserialize;

const FRAMES: [(&str, &str); 3] = [
    ("lines_only_640x480", "wide_640x480.yaml"),
    ("robots_640x480", "wide_640x480.yaml"),
    ("robots_1440x1088", "blackfly_wide.yaml"),
];

fn obstacles(frame: &str, camera: &str, extra: &[&str]) -> anyhow::Result<String> {
    let frame_path = fixture(&format!("frames/{frame}.png"));
    let pose = fixture(&format!("frames/{frame}.pose.json"));
    let camera = fixture(&format!("cameras/{camera}"));
    let mut args: Vec<PathBuf> = ["pitchvision", "obstacles"]
        .iter()
        .map(PathBuf::from)
        .collect();
    args.push(frame_path);
    for (flag, value) in [("--camera", camera), ("--pose", pose)] {
        args.push(flag.into());
        args.push(value);
    }
    args.extend(extra.iter().map(PathBuf::from));
    let mut out = Vec::new();
    run_with_args(args, &mut out)?;
    Ok(String::from_utf8(out).unwrap())
}

#[derive(Deserialize)]
struct Report {
    obstacles: Obstacles,
}

#[derive(Deserialize)]
struct Obstacles {
    points: Vec<Point>,
    dropped_points: u32,
}

#[derive(Deserialize)]
struct Point {
    x_m: f32,
    y_m: f32,
    distance_m: f32,
}

#[derive(Deserialize)]
struct Truth {
    obstacles: Vec<Footprint>,
}

#[derive(Deserialize)]
struct Footprint {
    x_min: f32,
    x_max: f32,
    y_min: f32,
    y_max: f32,
}

impl Footprint {
    fn distance(&self, x: f32, y: f32) -> f32 {
        let dx = (self.x_min - x).max(x - self.x_max);
        let dy = (self.y_min - y).max(y - self.y_max);
        if dx <= 0.0 && dy <= 0.0 {
            dx.max(dy).abs()
        } else {
            dx.max(0.0).hypot(dy.max(0.0))
        }
    }
}

#[test]
fn golden_outputs_are_reproduced() {
    for (frame, camera) in FRAMES {
        let json = obstacles(frame, camera, &["--json"]).unwrap();
        // The frame path differs between checkouts; everything else must not.
        let value: serde_json::Value = serde_json::from_str(&json).unwrap();
        let stable = serde_json::to_string_pretty(&value["obstacles"]).unwrap() + "\n";
        let golden = fixture(&format!("golden/{frame}.obstacles.json"));
        if std::env::var_os("REGENERATE").is_some() {
            std::fs::write(&golden, &stable).unwrap();
            continue;
        }
        let expected = std::fs::read_to_string(&golden)
            .unwrap_or_else(|e| panic!("{}: {e} (REGENERATE=1 writes it)", golden.display()));
        assert!(
            stable == expected,
            "{frame}: output differs from {}",
            golden.display()
        );
    }
}

#[test]
fn fixture_frames_match_their_ground_truth() {
    for (frame, camera) in FRAMES {
        let report: Report =
            serde_json::from_str(&obstacles(frame, camera, &["--json"]).unwrap()).unwrap();
        let truth: Truth = serde_json::from_str(
            &std::fs::read_to_string(fixture(&format!("frames/{frame}.truth.json"))).unwrap(),
        )
        .unwrap();
        let points = &report.obstacles.points;
        assert_eq!(report.obstacles.dropped_points, 0);
        if truth.obstacles.is_empty() {
            assert!(
                points.is_empty(),
                "{frame}: {} points on bare markings",
                points.len()
            );
            continue;
        }
        for (index, footprint) in truth.obstacles.iter().enumerate() {
            let hits = points
                .iter()
                .filter(|p| footprint.distance(p.x_m, p.y_m) < 0.1)
                .count();
            assert!(
                hits >= 3,
                "{frame}: obstacle {index} found by {hits} points"
            );
        }
        let mut errors: Vec<f32> = points
            .iter()
            .filter(|p| p.distance_m <= 2.0)
            .map(|p| {
                truth
                    .obstacles
                    .iter()
                    .map(|f| f.distance(p.x_m, p.y_m))
                    .fold(f32::INFINITY, f32::min)
            })
            .collect();
        errors.sort_by(f32::total_cmp);
        let median = errors[errors.len() / 2];
        println!(
            "{frame}: median foot-point error within 2 m {:.4} m over {} points",
            median,
            errors.len()
        );
        assert!(median <= 0.05, "{frame}: {median}");
    }
}

#[test]
fn stages_are_dumped() {
    let dir = tempfile::tempdir().unwrap();
    let dir_arg = dir.path().to_str().unwrap().to_owned();
    obstacles(
        "robots_640x480",
        "wide_640x480.yaml",
        &["--dump-stages", &dir_arg],
    )
    .unwrap();
    for name in [
        "green.png",
        "opened.png",
        "distance.npy",
        "survivors.png",
        "overlay.png",
    ] {
        assert!(dir.path().join(name).is_file(), "{name}");
    }
    let npy = std::fs::read(dir.path().join("distance.npy")).unwrap();
    assert_eq!(npy.len(), 128 + 640 * 480 * 4);
}

fn write(dir: &Path, name: &str, text: &str) -> String {
    let path = dir.join(name);
    std::fs::write(&path, text).unwrap();
    path.to_str().unwrap().to_owned()
}

#[test]
fn bad_input_is_a_clear_error() {
    let dir = tempfile::tempdir().unwrap();
    let message = |r: anyhow::Result<String>| format!("{:#}", r.unwrap_err());
    // A frame of the wrong size for the camera file.
    let text = message(obstacles("robots_640x480", "blackfly_wide.yaml", &[]));
    assert!(
        text.contains("640×480") && text.contains("1440×1088"),
        "{text}"
    );
    // Nonsense thresholds.
    let config = write(dir.path(), "bad.toml", "[green]\nh_min = 120\nh_max = 20\n");
    let text = message(obstacles(
        "robots_640x480",
        "wide_640x480.yaml",
        &["--config", &config],
    ));
    assert!(
        text.contains("bad.toml") && text.contains("min ≤ max"),
        "{text}"
    );
    let config = write(dir.path(), "typo.toml", "max_rang_m = 2.0\n");
    let text = message(obstacles(
        "robots_640x480",
        "wide_640x480.yaml",
        &["--config", &config],
    ));
    assert!(text.contains("max_rang_m"), "{text}");
    // An unreadable image.
    let broken = write(dir.path(), "broken.png", "not a png");
    let mut out = Vec::new();
    let camera = fixture("cameras/wide_640x480.yaml");
    let pose = fixture("frames/robots_640x480.pose.json");
    let result = run_with_args(
        [
            "pitchvision".as_ref(),
            "obstacles".as_ref(),
            broken.as_ref(),
            "--camera".as_ref(),
            camera.as_os_str(),
            "--pose".as_ref(),
            pose.as_os_str(),
        ],
        &mut out,
    );
    let text = format!("{:#}", result.unwrap_err());
    assert!(text.contains("broken.png"), "{text}");
}
