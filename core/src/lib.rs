//! # pitchvision-core
//!
//! The `no_std`, allocation-free core of pitchvision: everything that computes
//! something about pixels or field geometry. It runs unchanged on the robot's
//! Intel NUC, on a laptop replaying logs, and on a Cortex-M co-processor.
//!
//! The field is a plane and the robot knows its camera pose from its
//! kinematics, so every pixel below the horizon has a known ground point and a
//! known scale. The modules build on that fact:
//!
//! - [`coords`]: coordinate frames as types (`Point2<Pixel>`, `Point3<Ground>`, …);
//! - [`camera`]: intrinsics, lens distortion (`plumb_bob`, `equidistant`),
//!   projection and iterative undistortion;
//! - [`pose`]: the camera's rigid transform into the robot's ground frame;
//! - [`projection`]: pixel ↔ ground point, the horizon, the local scale
//!   (Jacobian) at a pixel;
//! - [`scale_map`]: the scale map S and line-width map L, computed exactly on a
//!   stride-32 grid and expanded in fixed point into caller buffers;
//! - [`image`]: the one image view type, generic over its container;
//! - [`pixel_format`]: camera pixel formats (Bayer, YUYV, mono) to RGB8;
//! - [`tensor`]: network input tensors (letterboxed RGB and the S channel);
//! - [`obstacle`]: the classical obstacle detector (green filter, opening,
//!   distance transform, line removal, boundary scan).
//!
//! Conventions (the full table is in the README and `docs/design.md`): pixel
//! centres sit at integer coordinates (OpenCV's convention), angles are
//! radians, lengths are metres, and every fixed-point format is named next
//! to its type.
#![no_std]
#![forbid(unsafe_code)]
#![deny(missing_docs)]

#[cfg(test)]
extern crate std;

pub mod camera;
pub mod coords;
pub mod image;
pub mod obstacle;
pub mod pixel_format;
pub mod pose;
pub mod projection;
pub mod scale_map;
pub mod tensor;
#[cfg(test)]
mod testing;

pub use camera::{CameraError, CameraModel, Distortion, Intrinsics};
pub use coords::{Camera, Ground, Isometry, Pixel, Point2, Point3, Polar};
pub use image::{ChannelOrder, Image, ImageError};
pub use pose::{CameraPose, PoseError};
pub use projection::{CameraGeometry, HorizonCrossing, LocalScale, ProjectionError};
pub use scale_map::{
    Evaluation, GridMaps, LineWidthRow, LinearRow, MapOutput, MapTransform, RayTable, ScaleGrid,
    ScaleGridConfig, ScaleMapError,
};
