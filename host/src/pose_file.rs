//! `POSE.json`: the camera pose, in one of two forms.
//!
//! ```json
//! {"height_m": 0.55, "pitch_deg": 35, "roll_deg": 0, "yaw_deg": 0}
//! {"camera_to_ground": [[r00, r01, r02, tx], [r10, r11, r12, ty], [r20, r21, r22, tz], [0, 0, 0, 1]]}
//! ```
//!
//! The angles mean exactly what [`pitchvision_core::pose`] documents. All four
//! angle fields are required, so that a typo cannot silently become zero.

use std::path::Path;

use pitchvision_core::{CameraPose, PoseError};
use serde::{Deserialize, Serialize};

/// Why a pose file was refused.
#[derive(Debug, thiserror::Error)]
pub enum PoseFileError {
    /// The file could not be read.
    #[error("cannot read {path}")]
    Io {
        /// The file.
        path: String,
        /// The cause.
        source: std::io::Error,
    },
    /// Malformed JSON or missing fields.
    #[error("not a valid pose (expected {{\"height_m\", \"pitch_deg\", \"roll_deg\", \"yaw_deg\"}} or {{\"camera_to_ground\": 4×4 rows}})")]
    Json(#[from] serde_json::Error),
    /// The numbers do not make a valid pose.
    #[error("invalid pose")]
    Pose(#[from] PoseError),
}

/// Height and head angles in degrees.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct AnglesSpec {
    /// Camera height above the field, metres.
    pub height_m: f32,
    /// Tilt down, degrees.
    pub pitch_deg: f32,
    /// Right side down, degrees.
    pub roll_deg: f32,
    /// Turn left, degrees.
    pub yaw_deg: f32,
}

/// A full homogeneous transform.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct MatrixSpec {
    /// `camera_to_ground`, 4×4, row-major.
    pub camera_to_ground: [[f32; 4]; 4],
}

/// The two accepted forms of `POSE.json`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
#[serde(untagged)]
pub enum PoseSpec {
    /// Height and head angles.
    Angles(AnglesSpec),
    /// A full transform.
    Matrix(MatrixSpec),
}

impl PoseSpec {
    /// Parses either form; the presence of `camera_to_ground` selects the
    /// matrix form, so error messages name the fields of the intended form.
    /// A frame sidecar (an object with a `pose` member, as `pitchvision
    /// synth` writes) is read through that member.
    pub fn from_value(value: serde_json::Value) -> Result<Self, serde_json::Error> {
        if let Some(pose) = value.get("pose").filter(|p| p.is_object()) {
            return Self::from_value(pose.clone());
        }
        if value.get("camera_to_ground").is_some() {
            Ok(Self::Matrix(serde_json::from_value(value)?))
        } else {
            Ok(Self::Angles(serde_json::from_value(value)?))
        }
    }

    /// The validated pose.
    pub fn to_pose(&self) -> Result<CameraPose, PoseError> {
        match *self {
            Self::Angles(AnglesSpec {
                height_m,
                pitch_deg,
                roll_deg,
                yaw_deg,
            }) => CameraPose::from_height_and_angles(
                height_m,
                yaw_deg.to_radians(),
                pitch_deg.to_radians(),
                roll_deg.to_radians(),
            ),
            Self::Matrix(MatrixSpec { camera_to_ground }) => {
                CameraPose::from_row_major(camera_to_ground)
            }
        }
    }
}

/// Parses pose JSON text.
pub fn parse_pose(text: &str) -> Result<CameraPose, PoseFileError> {
    // serde_json refuses NaN and infinities as numbers, so non-finite values
    // arrive here only through f32 overflow (1e39), which the core rejects.
    let spec = PoseSpec::from_value(serde_json::from_str(text)?)?;
    Ok(spec.to_pose()?)
}

/// Reads and validates a pose file.
pub fn load_pose(path: &Path) -> Result<CameraPose, PoseFileError> {
    let text = std::fs::read_to_string(path).map_err(|source| PoseFileError::Io {
        path: path.display().to_string(),
        source,
    })?;
    parse_pose(&text)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn both_forms_give_the_same_pose() {
        let angles =
            parse_pose(r#"{"height_m": 0.55, "pitch_deg": 35, "roll_deg": 2, "yaw_deg": -10}"#)
                .unwrap();
        let rows = serde_json::to_string(&PoseSpec::Matrix(MatrixSpec {
            camera_to_ground: angles.to_row_major(),
        }))
        .unwrap();
        assert_eq!(parse_pose(&rows).unwrap(), angles);
    }

    #[test]
    fn a_sidecar_is_read_through_its_pose() {
        let sidecar = r#"{"image": "a.png", "pose": {"height_m": 0.5, "pitch_deg": 30, "roll_deg": 1, "yaw_deg": 2}}"#;
        let direct = r#"{"height_m": 0.5, "pitch_deg": 30, "roll_deg": 1, "yaw_deg": 2}"#;
        assert_eq!(parse_pose(sidecar).unwrap(), parse_pose(direct).unwrap());
    }

    #[test]
    fn bad_poses_are_clear_errors() {
        let missing =
            parse_pose(r#"{"height_m": 0.55, "pitch_deg": 35, "roll_deg": 0}"#).unwrap_err();
        // The cause is the error's source, as the CLI prints the chain.
        let missing = format!("{:#}", anyhow::Error::from(missing));
        assert!(missing.contains("yaw_deg"), "{missing}");
        let typo = parse_pose(
            r#"{"height_m": 0.5, "pitch": 35, "pitch_deg": 1, "roll_deg": 0, "yaw_deg": 0}"#,
        );
        assert!(typo.is_err());
        let overflow =
            parse_pose(r#"{"height_m": 1e39, "pitch_deg": 35, "roll_deg": 0, "yaw_deg": 0}"#);
        assert!(matches!(
            overflow,
            Err(PoseFileError::Pose(PoseError::NonFinite))
        ));
        let below =
            parse_pose(r#"{"height_m": -0.2, "pitch_deg": 35, "roll_deg": 0, "yaw_deg": 0}"#);
        assert!(matches!(
            below,
            Err(PoseFileError::Pose(PoseError::CameraNotAboveField { .. }))
        ));
        let not_json = parse_pose("height 0.5").unwrap_err();
        assert!(matches!(not_json, PoseFileError::Json(_)));
    }
}
