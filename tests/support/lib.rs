//! Helpers shared by the integration tests (`tests/`), the benchmarks
//! (`benches/`) and the measurement programs (`examples/`).

pub mod scene;

use std::path::PathBuf;

use pitchvision_core::{CameraGeometry, CameraModel, CameraPose};

/// The path of a file under `fixtures/`.
pub fn fixture(relative: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("fixtures")
        .join(relative)
}

/// A camera from `fixtures/cameras/NAME`.
pub fn camera(name: &str) -> CameraModel {
    let path = fixture(&format!("cameras/{name}"));
    pitchvision_host::camera_info::load_camera(&path)
        .unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

/// A pose from height and angles in degrees.
pub fn pose_deg(height_m: f32, yaw_deg: f32, pitch_deg: f32, roll_deg: f32) -> CameraPose {
    CameraPose::from_height_and_angles(
        height_m,
        yaw_deg.to_radians(),
        pitch_deg.to_radians(),
        roll_deg.to_radians(),
    )
    .expect("valid pose")
}

/// A fixture camera in a pose given in degrees.
pub fn geometry(
    camera_name: &str,
    height_m: f32,
    yaw_deg: f32,
    pitch_deg: f32,
    roll_deg: f32,
) -> CameraGeometry {
    CameraGeometry::new(
        camera(camera_name),
        pose_deg(height_m, yaw_deg, pitch_deg, roll_deg),
    )
}
