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

/// The fixture frames `fixtures/frames/NAME.png` (not the `NAME.labels.png`
/// class images), in name order.
pub fn fixture_frames() -> Vec<PathBuf> {
    let mut frames: Vec<PathBuf> = std::fs::read_dir(fixture("frames"))
        .expect("fixtures/frames")
        .map(|entry| entry.expect("fixtures/frames entry").path())
        .filter(|path| {
            path.extension().is_some_and(|e| e == "png")
                && !path.to_string_lossy().ends_with(".labels.png")
        })
        .collect();
    frames.sort();
    frames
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

/// Reads a 2D `.npy` file (version 1.0, C order): `(descr, rows, columns, data bytes)`.
pub fn read_npy(path: &std::path::Path) -> (String, usize, usize, Vec<u8>) {
    let bytes = std::fs::read(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    assert_eq!(
        &bytes[..8],
        b"\x93NUMPY\x01\x00",
        "{}: not .npy 1.0",
        path.display()
    );
    let header_len = u16::from_le_bytes([bytes[8], bytes[9]]) as usize;
    let header = std::str::from_utf8(&bytes[10..10 + header_len]).unwrap();
    assert!(header.contains("'fortran_order': False"), "{header}");
    let descr = header
        .split("'descr': '")
        .nth(1)
        .unwrap()
        .split('\'')
        .next()
        .unwrap()
        .to_owned();
    let shape = header
        .split("'shape': (")
        .nth(1)
        .unwrap()
        .split(')')
        .next()
        .unwrap();
    let dims: Vec<usize> = shape
        .split(',')
        .filter(|d| !d.trim().is_empty())
        .map(|d| d.trim().parse().unwrap())
        .collect();
    (descr, dims[0], dims[1], bytes[10 + header_len..].to_vec())
}

/// Reads a 2D `uint8` `.npy` file: `(rows, columns, data)`.
pub fn read_npy_u8(path: &std::path::Path) -> (usize, usize, Vec<u8>) {
    let (descr, rows, columns, data) = read_npy(path);
    assert_eq!(descr, "|u1");
    assert_eq!(data.len(), rows * columns);
    (rows, columns, data)
}

/// Reads a 2D little-endian `float32` `.npy` file: `(rows, columns, values)`.
pub fn read_npy_f32(path: &std::path::Path) -> (usize, usize, Vec<f32>) {
    let (descr, rows, columns, data) = read_npy(path);
    assert_eq!(descr, "<f4");
    let values: Vec<f32> = data
        .chunks_exact(4)
        .map(|c| f32::from_le_bytes(c.try_into().unwrap()))
        .collect();
    assert_eq!(values.len(), rows * columns);
    (rows, columns, values)
}
