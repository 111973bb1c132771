//! The ROS `camera_info` reader (YAML, JSON, frame sidecars) on arbitrary
//! text.
//!
//! Oracles:
//! - an error says each cause once;
//! - a camera it accepts, written back as `camera_info` YAML and read
//!   again, is the same camera.

use pitchvision_host::camera_info::CameraInfo;

use crate::clauses::said_once;
use crate::{check, Violation};

/// Runs one target input.
pub fn run(data: &[u8]) -> Result<(), Violation> {
    let text = String::from_utf8_lossy(data);
    let model = match CameraInfo::from_yaml(&text).and_then(|info| info.to_model()) {
        Ok(model) => model,
        Err(error) => return said_once(&error.into()),
    };
    let yaml = CameraInfo::from_model(&model, "fuzz").to_yaml();
    let again = CameraInfo::from_yaml(&yaml).and_then(|info| info.to_model());
    check(again.as_ref().ok() == Some(&model), || {
        format!("{model:?} written as\n{yaml}\nreads back as {again:?}")
    })
}
