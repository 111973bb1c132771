//! `pitchvision scale-map` end to end: files in, `.npy` out, clear errors.

use std::path::Path;

use pitchvision_core::{Pixel, Point2};
use pitchvision_host::cli::run_with_args;
use pitchvision_testkit::{fixture, geometry, read_npy_f32 as read_npy};

fn scale_map(camera: &str, pose: &Path, dir: &Path) -> anyhow::Result<String> {
    let mut report = Vec::new();
    let camera = fixture(&format!("cameras/{camera}"));
    run_with_args(
        [
            "pitchvision".as_ref(),
            "scale-map".as_ref(),
            "--camera".as_ref(),
            camera.as_os_str(),
            "--pose".as_ref(),
            pose.as_os_str(),
            "--out".as_ref(),
            dir.join("S.npy").as_os_str(),
            "--line-width-out".as_ref(),
            dir.join("L.npy").as_os_str(),
        ],
        &mut report,
    )?;
    Ok(String::from_utf8(report).unwrap())
}

#[test]
fn straight_down_pinhole_gives_f_over_h() {
    let dir = tempfile::tempdir().unwrap();
    let pose = dir.path().join("down.json");
    std::fs::write(
        &pose,
        r#"{"height_m": 0.5, "pitch_deg": 90, "roll_deg": 0, "yaw_deg": 0}"#,
    )
    .unwrap();
    scale_map("nao_640x480.yaml", &pose, dir.path()).unwrap();
    let (height, width, scale) = read_npy(&dir.path().join("S.npy"));
    assert_eq!((height, width), (480, 640));
    // Analytic: S = f / h = 600 / 0.5, and L = 0.05 m · 1200 px/m.
    assert!(scale.iter().all(|s| (s - 1200.0).abs() < 1200.0 * 1e-5));
    let (_, _, line) = read_npy(&dir.path().join("L.npy"));
    assert!(line.iter().all(|l| (l - 60.0).abs() <= 1.0 / 128.0));
}

#[test]
fn wide_lens_map_matches_the_exact_scale_and_marks_the_sky() {
    let dir = tempfile::tempdir().unwrap();
    let report = scale_map(
        "blackfly_wide.yaml",
        &fixture("poses/horizon_in_view.json"),
        dir.path(),
    )
    .unwrap();
    assert!(
        report.contains("horizon at the principal column: row"),
        "{report}"
    );
    let (height, width, scale) = read_npy(&dir.path().join("S.npy"));
    assert_eq!((height, width), (1088, 1440));
    let exact = geometry("blackfly_wide.yaml", 0.8, -45.0, 8.0, -6.0);
    let mut ground = 0;
    for v in (0..1088).step_by(13) {
        for u in (0..1440).step_by(17) {
            let value = scale[v * width + u];
            let pixel: Point2<Pixel> = Point2::new(u as f32, v as f32);
            match exact.local_scale(pixel) {
                Ok(local) => {
                    let relative = (value - local.scale_px_per_m).abs() / local.scale_px_per_m;
                    // The README's accuracy table: p99 well below 1 %, max a few %.
                    assert!(
                        relative < 0.05,
                        "({u}, {v}): {value} vs {}",
                        local.scale_px_per_m
                    );
                    ground += 1;
                }
                Err(_) => assert!(value.is_nan(), "({u}, {v}) is sky but got {value}"),
            }
        }
    }
    assert!(ground > 1000 && ground < 85 * 111, "{ground}");
}

#[test]
fn both_pose_forms_and_fisheye_work() {
    let dir = tempfile::tempdir().unwrap();
    scale_map(
        "blackfly_fisheye.yaml",
        &fixture("poses/kinematic_chain.json"),
        dir.path(),
    )
    .unwrap();
    let (_, width, scale) = read_npy(&dir.path().join("S.npy"));
    // The kinematic-chain fixture is a camera 0.52 m up pitched 30° down.
    let exact = geometry("blackfly_fisheye.yaml", 0.52, 0.0, 30.0, 0.0);
    let centre = exact.local_scale(Point2::new(720.0, 1000.0)).unwrap();
    let value = scale[1000 * width + 720];
    assert!((value - centre.scale_px_per_m).abs() < 0.01 * centre.scale_px_per_m);
}

#[test]
fn bad_input_is_a_clear_error() {
    let dir = tempfile::tempdir().unwrap();
    let message = |result: anyhow::Result<String>| format!("{:#}", result.unwrap_err());

    let sky = message(scale_map(
        "blackfly_wide.yaml",
        &fixture("poses/sky_only.json"),
        dir.path(),
    ));
    assert!(sky.contains("sees no ground"), "{sky}");

    let missing = message(scale_map(
        "blackfly_wide.yaml",
        &dir.path().join("nope.json"),
        dir.path(),
    ));
    assert!(missing.contains("nope.json"), "{missing}");

    let incomplete = dir.path().join("incomplete.json");
    std::fs::write(
        &incomplete,
        r#"{"height_m": 0.5, "pitch_deg": 30, "roll_deg": 0}"#,
    )
    .unwrap();
    let text = message(scale_map("blackfly_wide.yaml", &incomplete, dir.path()));
    assert!(
        text.contains("incomplete.json") && text.contains("yaw_deg"),
        "{text}"
    );

    let nan = dir.path().join("nan.json");
    std::fs::write(
        &nan,
        r#"{"height_m": NaN, "pitch_deg": 30, "roll_deg": 0, "yaw_deg": 0}"#,
    )
    .unwrap();
    assert!(message(scale_map("blackfly_wide.yaml", &nan, dir.path())).contains("nan.json"));

    let underground = dir.path().join("under.json");
    std::fs::write(
        &underground,
        r#"{"height_m": -0.5, "pitch_deg": 30, "roll_deg": 0, "yaw_deg": 0}"#,
    )
    .unwrap();
    let text = message(scale_map("blackfly_wide.yaml", &underground, dir.path()));
    assert!(text.contains("above the field"), "{text}");

    let bad_camera = message(scale_map(
        "does_not_exist.yaml",
        &fixture("poses/walking.json"),
        dir.path(),
    ));
    assert!(bad_camera.contains("does_not_exist.yaml"), "{bad_camera}");
}
