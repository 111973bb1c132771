//! `pitchvision calibrate` on the real NAO frames of `fixtures/real/hulks/`:
//! the DETECTOR.toml it writes is one the detector reads, in the mode asked
//! for (the field model by default), its thresholds call the venue's carpet
//! green and its robots not, and frames that show no field are refused.

use std::path::Path;

use pitchvision_core::obstacle::GreenMode;
use pitchvision_host::cli::run_with_args;
use pitchvision_host::image_file::save_rgb;
use pitchvision_host::obstacle_config::parse_detector_config;
use pitchvision_testkit::fixture;

/// A NAO-like camera and a pose pitched 21° down, as files.
fn camera_and_pose(dir: &Path) -> (String, String) {
    let camera = dir.join("camera.yaml");
    std::fs::write(
        &camera,
        "image_width: 640\nimage_height: 480\ncamera_name: nao\n\
         camera_matrix: {rows: 3, cols: 3, data: [560.0, 0.0, 319.5, 0.0, 560.0, 239.5, 0.0, 0.0, 1.0]}\n\
         distortion_model: none\ndistortion_coefficients: {rows: 1, cols: 0, data: []}\n",
    )
    .unwrap();
    let pose = dir.join("pose.json");
    std::fs::write(
        &pose,
        r#"{"height_m": 0.5, "pitch_deg": 21, "roll_deg": 0, "yaw_deg": 0}"#,
    )
    .unwrap();
    (camera.display().to_string(), pose.display().to_string())
}

fn calibrate(frames: &[String], dir: &Path) -> anyhow::Result<(String, String)> {
    calibrate_with(frames, dir, &[])
}

fn calibrate_with(
    frames: &[String],
    dir: &Path,
    extra: &[&str],
) -> anyhow::Result<(String, String)> {
    let (camera, pose) = camera_and_pose(dir);
    let out = dir.join("DETECTOR.toml");
    let mut args = vec!["pitchvision".to_owned(), "calibrate".to_owned()];
    args.extend(frames.iter().cloned());
    args.extend([
        "--camera".into(),
        camera,
        "--pose".into(),
        pose,
        "--out".into(),
        out.display().to_string(),
    ]);
    args.extend(extra.iter().map(|a| a.to_string()));
    let mut printed = Vec::new();
    run_with_args(args, &mut printed)?;
    Ok((
        String::from_utf8(printed).unwrap(),
        std::fs::read_to_string(out).unwrap(),
    ))
}

/// The share of green ground printed for each frame, in order.
fn shares(printed: &str, frames: usize) -> Vec<f64> {
    assert_eq!(printed.lines().count(), frames + 1, "{printed}");
    printed
        .lines()
        .take(frames)
        .map(|line| {
            line.rsplit_once(".png: ")
                .and_then(|(_, rest)| rest.split(' ').next())
                .and_then(|v| v.parse().ok())
                .unwrap_or_else(|| panic!("{line}"))
        })
        .collect()
}

fn hulks(names: &[&str]) -> Vec<String> {
    names
        .iter()
        .map(|n| {
            fixture(&format!("real/hulks/images/{n}.png"))
                .display()
                .to_string()
        })
        .collect()
}

#[test]
fn a_venue_config_the_detector_reads() {
    // The green-cast hall (00136): its carpet has hue 48–61 (OpenCV units,
    // 5 %–95 % of the mask's field pixels) and its white robots 54–108.
    let dir = tempfile::tempdir().unwrap();
    let (printed, toml) = calibrate(&hulks(&["00136"]), dir.path()).unwrap();
    let config = parse_detector_config(&toml).unwrap();
    // The field model, seeded by the venue's thresholds where a frame
    // shows no field colour.
    assert_eq!(config.green_mode, GreenMode::Auto, "{toml}");
    let t = config.thresholds;
    assert!(t.h_min <= 48 && t.h_max >= 61 && t.h_max < 85, "{t:?}");
    assert!(t.s_min > 60, "saturation relative to this carpet: {t:?}");
    assert!(shares(&printed, 1)[0] >= 70.0, "{printed}");
}

#[test]
fn fixed_mode_writes_the_same_thresholds_for_every_frame() {
    let dir = tempfile::tempdir().unwrap();
    let frames = hulks(&["00136"]);
    let (_, auto) = calibrate(&frames, dir.path()).unwrap();
    let (printed, fixed) = calibrate_with(&frames, dir.path(), &["--mode", "fixed"]).unwrap();
    let (auto, fixed) = (
        parse_detector_config(&auto).unwrap(),
        parse_detector_config(&fixed).unwrap(),
    );
    assert_eq!(fixed.green_mode, GreenMode::Fixed, "{printed}");
    assert_eq!(fixed.thresholds, auto.thresholds);
    assert!(printed.contains("mode fixed"), "{printed}");
    let error = calibrate_with(&frames, dir.path(), &["--mode", "adaptive"]).unwrap_err();
    assert_eq!(
        format!("{error:#}"),
        "--mode must be auto or fixed, not \"adaptive\""
    );
}

#[test]
fn a_frame_from_another_venue_stands_out() {
    // 00104's carpet is far less saturated (median S 79 against 167 and
    // 170): the median bounds of the three frames call little of it green,
    // which the report shows.
    let dir = tempfile::tempdir().unwrap();
    let (printed, _) = calibrate(&hulks(&["00136", "00123", "00104"]), dir.path()).unwrap();
    let shares = shares(&printed, 3);
    assert!(shares[0] >= 50.0 && shares[1] >= 50.0, "{printed}");
    assert!(shares[2] < 20.0, "{printed}");
}

#[test]
fn frames_without_a_field_are_refused() {
    let dir = tempfile::tempdir().unwrap();
    let grey = dir.path().join("grey.png");
    save_rgb(&grey, 640, 480, vec![128; 640 * 480 * 3]).unwrap();
    let error = calibrate(&[grey.display().to_string()], dir.path()).unwrap_err();
    assert!(
        format!("{error:#}").contains("no frame shows a field colour"),
        "{error:#}"
    );
}
