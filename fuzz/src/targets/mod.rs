//! The targets, one module each, and what several of them read: a camera
//! and a pose.

pub mod camera_info;
pub mod config;
pub mod detections;
pub mod obstacles;
pub mod pixels;
pub mod pose_packet;
pub mod replay;
pub mod scale_map;

use core::f32::consts::PI;

use pitchvision_core::{CameraGeometry, CameraModel, CameraPose, Distortion, Intrinsics};

use crate::bytes::{encode_value, Bytes};

/// The ranges the geometry's numbers are spread over: focal lengths, the
/// principal point as a share of the size (beyond the frame on both
/// sides), distortion coefficients, camera height and angles.
const FOCAL: (f32, f32) = (0.5, 2000.0);
const CENTRE: (f32, f32) = (-1.0, 2.0);
const COEFFICIENT: (f32, f32) = (-1.0, 1.0);
const HEIGHT: (f32, f32) = (-0.5, 3.0);
const ANGLE: (f32, f32) = (-PI, PI);

/// A camera of `width × height` and a pose: a distortion kind byte, then
/// fx, fy, cx, cy, five coefficients, height, yaw, pitch and roll (15
/// values). `None` where the core refuses them (its errors are the
/// behaviour under test, checked to be errors, not panics).
pub fn read_geometry(bytes: &mut Bytes<'_>, width: u32, height: u32) -> Option<CameraGeometry> {
    let kind = bytes.byte() % 3;
    let (w, h) = (width as f32, height as f32);
    let fx = bytes.value(FOCAL.0, FOCAL.1);
    let fy = bytes.value(FOCAL.0, FOCAL.1);
    let cx = bytes.value(CENTRE.0, CENTRE.1) * w;
    let cy = bytes.value(CENTRE.0, CENTRE.1) * h;
    let k: [f32; 5] = core::array::from_fn(|_| bytes.value(COEFFICIENT.0, COEFFICIENT.1));
    let distortion = match kind {
        0 => Distortion::None,
        1 => Distortion::PlumbBob {
            k1: k[0],
            k2: k[1],
            p1: k[2] * 0.01,
            p2: k[3] * 0.01,
            k3: k[4],
        },
        _ => Distortion::Equidistant {
            k1: k[0],
            k2: k[1],
            k3: k[2],
            k4: k[3],
        },
    };
    let intrinsics = Intrinsics {
        fx,
        fy,
        cx,
        cy,
        width,
        height,
    };
    let camera_height = bytes.value(HEIGHT.0, HEIGHT.1);
    let [yaw, pitch, roll] = core::array::from_fn(|_| bytes.value(ANGLE.0, ANGLE.1));
    let model = CameraModel::new(intrinsics, distortion).ok()?;
    let pose = CameraPose::from_height_and_angles(camera_height, yaw, pitch, roll).ok()?;
    Some(CameraGeometry::new(model, pose))
}

/// The bytes [`read_geometry`] reads back as a pinhole camera of focal
/// length `focal` (principal point at the centre) at `height_m`, pitched
/// down by `pitch_rad`: for the seeds.
pub fn encode_geometry(
    width: u32,
    height: u32,
    focal: f32,
    height_m: f32,
    pitch_rad: f32,
) -> Vec<u8> {
    let mut out = vec![0u8];
    let centre = |size: u32| ((size as f32 - 1.0) / 2.0) / size as f32;
    let values = [
        (focal, FOCAL),
        (focal, FOCAL),
        (centre(width), CENTRE),
        (centre(height), CENTRE),
        (0.0, COEFFICIENT),
        (0.0, COEFFICIENT),
        (0.0, COEFFICIENT),
        (0.0, COEFFICIENT),
        (0.0, COEFFICIENT),
        (height_m, HEIGHT),
        (0.0, ANGLE),
        (pitch_rad, ANGLE),
        (0.0, ANGLE),
    ];
    for (v, (lo, hi)) in values {
        out.extend_from_slice(&encode_value(v, lo, hi));
    }
    out
}
