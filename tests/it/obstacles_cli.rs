//! `pitchvision obstacles` on the fixture frames: ground truth, golden JSON
//! (determinism), stage dumps, and clear errors on bad input.
//!
//! Golden files are rewritten only on purpose: `REGENERATE=1 cargo test
//! --test it obstacles_cli::`, then read the diff before committing.

use std::path::{Path, PathBuf};

use pitchvision_core::obstacle::stages::colour::{GreenThresholds, GREEN};
use pitchvision_core::obstacle::stages::opening::{open, Element, MorphologyScratch};
use pitchvision_core::Image;
use pitchvision_host::cli::run_with_args;
use pitchvision_host::image_file::load_rgb;
use pitchvision_testkit::fixture;
use serde::Deserialize;

/// The fixture frames: every `fixtures/frames/NAME.json` sidecar with its PNG.
fn frames() -> Vec<String> {
    let mut names: Vec<String> = std::fs::read_dir(fixture("frames"))
        .unwrap()
        .filter_map(|e| {
            let name = e.unwrap().file_name().into_string().unwrap();
            name.strip_suffix(".json").map(str::to_owned)
        })
        .collect();
    names.sort();
    assert!(names.len() >= 12, "{names:?}");
    names
}

fn obstacles(frame: &str, extra: &[&str]) -> anyhow::Result<String> {
    let frame_path = fixture(&format!("frames/{frame}.png"));
    let sidecar = fixture(&format!("frames/{frame}.json"));
    let mut args: Vec<PathBuf> = ["pitchvision", "obstacles"]
        .iter()
        .map(PathBuf::from)
        .collect();
    args.push(frame_path);
    for flag in ["--camera", "--pose"] {
        args.push(flag.into());
        args.push(sidecar.clone());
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
struct Sidecar {
    height: u32,
    obstacle_footprints: Vec<Footprint>,
}

#[derive(Deserialize)]
struct Footprint {
    kind: String,
    visible_fraction: f32,
    bbox: Option<[f32; 4]>,
    x_min_m: f32,
    x_max_m: f32,
    y_min_m: f32,
    y_max_m: f32,
}

impl Footprint {
    /// Distance from a ground point to the footprint's box (0 inside).
    fn distance(&self, x: f32, y: f32) -> f32 {
        let dx = (self.x_min_m - x).max(x - self.x_max_m).max(0.0);
        let dy = (self.y_min_m - y).max(y - self.y_max_m).max(0.0);
        dx.hypot(dy)
    }

    /// Bearings (radians) spanned by the footprint's corners, seen from the robot.
    fn bearings(&self) -> (f32, f32) {
        let corners = [
            (self.x_min_m, self.y_min_m),
            (self.x_min_m, self.y_max_m),
            (self.x_max_m, self.y_min_m),
            (self.x_max_m, self.y_max_m),
        ];
        let angles = corners.map(|(x, y)| y.atan2(x));
        (
            angles.iter().copied().fold(f32::INFINITY, f32::min),
            angles.iter().copied().fold(f32::NEG_INFINITY, f32::max),
        )
    }

    /// Distance from the robot to the nearest point of the footprint.
    fn range(&self) -> f32 {
        self.distance(0.0, 0.0)
    }
}

#[test]
fn golden_outputs_are_reproduced() {
    for frame in frames() {
        let json = obstacles(&frame, &["--json"]).unwrap();
        // The frame path differs between checkouts; everything else must not.
        let value: serde_json::Value = serde_json::from_str(&json).unwrap();
        let stable = serde_json::to_string_pretty(&value["obstacles"]).unwrap() + "\n";
        let golden = fixture(&format!("golden/{frame}.obstacles.json"));
        check_golden(&golden, stable.as_bytes(), &frame);
    }
}

/// Holds `written` to the golden file, byte for byte; with `REGENERATE`
/// set, writes it there instead.
fn check_golden(golden: &Path, written: &[u8], what: &str) {
    if std::env::var_os("REGENERATE").is_some() {
        std::fs::create_dir_all(golden.parent().unwrap()).unwrap();
        std::fs::write(golden, written).unwrap();
        return;
    }
    let expected = std::fs::read(golden)
        .unwrap_or_else(|e| panic!("{}: {e} (REGENERATE=1 writes it)", golden.display()));
    assert!(
        written == expected,
        "{what}: output differs from {}",
        golden.display()
    );
}

#[test]
fn fixture_frames_match_their_ground_truth() {
    for frame in frames() {
        let report: Report =
            serde_json::from_str(&obstacles(&frame, &["--json"]).unwrap()).unwrap();
        let sidecar: Sidecar = serde_json::from_str(
            &std::fs::read_to_string(fixture(&format!("frames/{frame}.json"))).unwrap(),
        )
        .unwrap();
        let points = &report.obstacles.points;
        assert_eq!(report.obstacles.dropped_points, 0, "{frame}");
        // No point on bare markings: each lies on the bearing of a real
        // obstacle, at or behind it (overhangs and the side silhouettes of
        // tall bodies project behind them), never in front.
        for p in points {
            let bearing = p.y_m.atan2(p.x_m);
            let behind_one = sidecar.obstacle_footprints.iter().any(|f| {
                let (low, high) = f.bearings();
                bearing >= low - 0.09 && bearing <= high + 0.09 && p.distance_m > f.range() - 0.1
            });
            assert!(
                behind_one,
                "{frame}: point ({:.2}, {:.2}) is not behind any obstacle",
                p.x_m, p.y_m
            );
        }
        // Every obstacle within range whose foot is in view is found.
        for footprint in &sidecar.obstacle_footprints {
            let Some([_, y, _, h]) = footprint.bbox else {
                continue;
            };
            let feet_in_view = y + h < sidecar.height as f32 - 2.0;
            if footprint.range() > 2.5 || footprint.visible_fraction < 0.3 || !feet_in_view {
                continue;
            }
            let hits = points
                .iter()
                .filter(|p| footprint.distance(p.x_m, p.y_m) < 0.15)
                .count();
            assert!(
                hits >= 1,
                "{frame}: {} at {:.2} m not found",
                footprint.kind,
                footprint.range()
            );
        }
        let bare = ["lines_only", "centre_circle_close", "pitched_up"];
        if bare.iter().any(|b| frame.starts_with(b)) {
            assert!(
                points.is_empty(),
                "{frame}: {} points on bare markings",
                points.len()
            );
        }
    }
}

/// Every stage's image of two fixture frames, byte for byte, against
/// `fixtures/golden/stages/FRAME/`: a change to any stage shows up as a
/// picture diff (`REGENERATE=1` rewrites them; look at both before
/// committing).
#[test]
fn stage_images_are_reproduced() {
    for frame in ["robots_near_320x240", "robots_near_640x480"] {
        let dir = tempfile::tempdir().unwrap();
        let dir_arg = dir.path().to_str().unwrap().to_owned();
        obstacles(frame, &["--dump-stages", &dir_arg]).unwrap();
        let (width, height) = if frame.ends_with("320x240") {
            (320, 240)
        } else {
            (640, 480)
        };
        let npy = std::fs::read(dir.path().join("distance.npy")).unwrap();
        assert_eq!(npy.len(), 128 + width * height * 4, "{frame}");
        for name in [
            "green.png",
            "opened.png",
            "distance.png",
            "survivors.png",
            "overlay.png",
        ] {
            let written = std::fs::read(dir.path().join(name))
                .unwrap_or_else(|e| panic!("{frame}: {name} not written: {e}"));
            let golden = fixture(&format!("golden/stages/{frame}/{name}"));
            check_golden(&golden, &written, &format!("{frame}: {name}"));
        }
    }
}

/// `green.png` is the mask the detector's green filter made: in the
/// default `[green] mode = "auto"` the estimated thresholds and the field
/// model, not the configured thresholds. Opened with the config's opening
/// it equals the detector's own `opened.png` pixel for pixel (on a frame
/// whose band starts at the top row, so both open the same rows), and it
/// differs from the configured thresholds' mask.
#[test]
fn the_dumped_green_mask_is_the_one_the_detector_opened() {
    let dir = tempfile::tempdir().unwrap();
    let stages = dir.path().join("stages");
    let frame = "ball_near_640x480";
    let json = obstacles(
        frame,
        &["--json", "--dump-stages", stages.to_str().unwrap()],
    )
    .unwrap();
    let value: serde_json::Value = serde_json::from_str(&json).unwrap();
    assert_eq!(value["green"]["source"], "estimated", "{}", value["green"]);
    assert!(
        value["green"]["field_model"].is_object(),
        "{}",
        value["green"]
    );
    let grey = |name: &str| -> Vec<u8> {
        let image = load_rgb(&stages.join(name)).unwrap();
        image.as_slice().chunks(3).map(|p| p[0]).collect()
    };
    let (width, height) = (640u32, 480u32);
    let mut green = grey("green.png");
    let mut temp = vec![0u8; green.len()];
    let (mut counts, mut row) = (vec![0u16; width as usize], vec![0u8; width as usize]);
    open(
        &mut Image::new(&mut green[..], width, height).unwrap(),
        &mut Image::new(&mut temp[..], width, height).unwrap(),
        Element::Square,
        1,
        GREEN,
        MorphologyScratch {
            counts: &mut counts,
            row: &mut row,
        },
    )
    .unwrap();
    let opened = grey("opened.png");
    let differ = green.iter().zip(&opened).filter(|(a, b)| a != b).count();
    assert_eq!(differ, 0, "{differ} pixels of the opened green.png differ");
    // And it is not the configured thresholds' mask.
    let rgb = load_rgb(&fixture(&format!("frames/{frame}.png"))).unwrap();
    let fixed = GreenThresholds::default();
    let configured = rgb
        .as_slice()
        .chunks(3)
        .zip(grey("green.png"))
        .filter(|(pixel, green)| fixed.is_green(pixel[0], pixel[1], pixel[2]) != (*green == GREEN))
        .count();
    assert!(
        configured > 1000,
        "{configured} pixels differ from the configured thresholds"
    );
}

fn write(dir: &Path, name: &str, text: &str) -> String {
    let path = dir.join(name);
    std::fs::write(&path, text).unwrap();
    path.to_str().unwrap().to_owned()
}

fn run_plain(frame: &Path, camera: &Path, pose: &Path) -> anyhow::Result<()> {
    let mut out = Vec::new();
    let args = [
        "pitchvision".as_ref(),
        "obstacles".as_ref(),
        frame.as_os_str(),
        "--camera".as_ref(),
        camera.as_os_str(),
        "--pose".as_ref(),
        pose.as_os_str(),
    ];
    run_with_args(args, &mut out)
}

#[test]
fn bad_input_is_a_clear_error() {
    let dir = tempfile::tempdir().unwrap();
    let message = |r: anyhow::Result<String>| format!("{:#}", r.unwrap_err());
    let frame = fixture("frames/robots_near_640x480.png");
    let sidecar = fixture("frames/robots_near_640x480.json");
    // A frame of the wrong size for the camera file.
    let wrong = run_plain(&frame, &fixture("cameras/blackfly_wide.yaml"), &sidecar);
    let text = format!("{:#}", wrong.unwrap_err());
    assert!(
        text.contains("640×480") && text.contains("1440×1088"),
        "{text}"
    );
    // Nonsense thresholds, and a typo.
    let config = write(dir.path(), "bad.toml", "[green]\nh_min = 120\nh_max = 20\n");
    let text = message(obstacles("robots_near_640x480", &["--config", &config]));
    assert!(
        text.contains("bad.toml") && text.contains("min ≤ max"),
        "{text}"
    );
    let config = write(dir.path(), "typo.toml", "max_rang_m = 2.0\n");
    let text = message(obstacles("robots_near_640x480", &["--config", &config]));
    assert!(text.contains("max_rang_m"), "{text}");
    // An unreadable image.
    let broken = PathBuf::from(write(dir.path(), "broken.png", "not a png"));
    let text = format!("{:#}", run_plain(&broken, &sidecar, &sidecar).unwrap_err());
    assert!(text.contains("broken.png"), "{text}");
}
