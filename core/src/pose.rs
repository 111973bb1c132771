//! The camera pose: the rigid transform from the camera's optical frame into
//! the robot's ground frame.
//!
//! Two ways in:
//!
//! - a full transform from the kinematic chain ([`CameraPose::from_transform`],
//!   [`CameraPose::from_row_major`]), checked to be rigid;
//! - height and head angles ([`CameraPose::from_height_and_angles`]), with
//!   exactly this meaning:
//!
//!   `camera_to_ground = T(0, 0, h) · Rz(yaw) · Ry(pitch) · Rx(roll) · R_opt`
//!
//!   where `R_opt` maps the optical axes (x right, y down, z forward) to
//!   (forward, left, up). So at zero angles the camera looks straight ahead
//!   and level; positive yaw turns it left, positive pitch tilts it down, and
//!   positive roll lowers its right side.

use glam::{Mat3, Vec3};

use crate::coords::{Camera, Ground, Isometry};

/// Largest element of `RᵀR - I` accepted for a rigid rotation.
pub const RIGIDITY_TOLERANCE: f32 = 1e-3;

/// Why a pose was refused.
#[derive(Clone, Copy, Debug, PartialEq)]
#[non_exhaustive]
pub enum PoseError {
    /// A number in the pose is NaN or infinite.
    NonFinite,
    /// The rotation is not orthonormal with determinant +1.
    NotRigid {
        /// Largest element of `RᵀR - I`, or `-1` for a reflection.
        error: f32,
    },
    /// The last row of a homogeneous 4×4 matrix is not `[0, 0, 0, 1]`.
    NotHomogeneous,
    /// The camera is not above the field plane.
    CameraNotAboveField {
        /// The camera's height, metres.
        height_m: f32,
    },
}

impl core::fmt::Display for PoseError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            Self::NonFinite => write!(f, "the pose contains a number that is not finite"),
            Self::NotRigid { error } => write!(
                f,
                "the rotation is not rigid (largest error of RᵀR - I: {error}; -1 means a reflection)"
            ),
            Self::NotHomogeneous => write!(f, "the last row of the 4×4 transform must be [0, 0, 0, 1]"),
            Self::CameraNotAboveField { height_m } => {
                write!(f, "the camera must be above the field plane (height {height_m} m)")
            }
        }
    }
}

impl core::error::Error for PoseError {}

/// `R_opt`: optical x (right) → −left, optical y (down) → −up, optical z → forward.
const OPTICAL_TO_BODY: Mat3 = Mat3::from_cols(
    Vec3::new(0.0, -1.0, 0.0),
    Vec3::new(0.0, 0.0, -1.0),
    Vec3::new(1.0, 0.0, 0.0),
);

/// A validated camera pose.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CameraPose {
    camera_to_ground: Isometry<Camera, Ground>,
}

impl CameraPose {
    /// The pose of a camera `height_m` above the field under the robot's
    /// origin, turned by head angles in radians (see the module docs).
    ///
    /// ```
    /// use pitchvision_core::CameraPose;
    /// // Pitched down 90°: the optical axis points straight down.
    /// let pose = CameraPose::from_height_and_angles(0.5, 0.0, core::f32::consts::FRAC_PI_2, 0.0).unwrap();
    /// let axis = pose.camera_to_ground().rotate(glam::Vec3::Z);
    /// assert!((axis - glam::Vec3::NEG_Z).length() < 1e-6);
    /// ```
    pub fn from_height_and_angles(
        height_m: f32,
        yaw_rad: f32,
        pitch_rad: f32,
        roll_rad: f32,
    ) -> Result<Self, PoseError> {
        if ![height_m, yaw_rad, pitch_rad, roll_rad]
            .iter()
            .all(|v| v.is_finite())
        {
            return Err(PoseError::NonFinite);
        }
        let rotation = Mat3::from_rotation_z(yaw_rad)
            * Mat3::from_rotation_y(pitch_rad)
            * Mat3::from_rotation_x(roll_rad)
            * OPTICAL_TO_BODY;
        Self::from_transform(rotation, Vec3::new(0.0, 0.0, height_m))
    }

    /// A pose from the kinematic chain's rotation and translation of the camera
    /// in the ground frame.
    pub fn from_transform(rotation: Mat3, translation: Vec3) -> Result<Self, PoseError> {
        if !rotation.is_finite() || !translation.is_finite() {
            return Err(PoseError::NonFinite);
        }
        let gram = rotation.transpose() * rotation - Mat3::IDENTITY;
        let error = gram
            .abs()
            .to_cols_array()
            .iter()
            .fold(0.0f32, |a, b| a.max(*b));
        if error > RIGIDITY_TOLERANCE {
            return Err(PoseError::NotRigid { error });
        }
        if rotation.determinant() <= 0.0 {
            return Err(PoseError::NotRigid { error: -1.0 });
        }
        if translation.z <= 0.0 {
            return Err(PoseError::CameraNotAboveField {
                height_m: translation.z,
            });
        }
        Ok(Self {
            camera_to_ground: Isometry::from_parts(rotation, translation),
        })
    }

    /// A pose from a homogeneous 4×4 `camera_to_ground` matrix, row-major.
    pub fn from_row_major(matrix: [[f32; 4]; 4]) -> Result<Self, PoseError> {
        if !matrix.iter().flatten().all(|v| v.is_finite()) {
            return Err(PoseError::NonFinite);
        }
        if matrix[3] != [0.0, 0.0, 0.0, 1.0] {
            return Err(PoseError::NotHomogeneous);
        }
        let column = |c: usize| Vec3::new(matrix[0][c], matrix[1][c], matrix[2][c]);
        Self::from_transform(Mat3::from_cols(column(0), column(1), column(2)), column(3))
    }

    /// The camera-to-ground transform.
    pub fn camera_to_ground(&self) -> Isometry<Camera, Ground> {
        self.camera_to_ground
    }

    /// The camera's height above the field, metres.
    pub fn height_m(&self) -> f32 {
        self.camera_to_ground.translation().z
    }

    /// `(yaw, pitch, roll)`, radians: the inverse of
    /// [`CameraPose::from_height_and_angles`] for pitch within ±90° (the
    /// optical axis gives yaw and pitch, the image's down axis roll). For a
    /// pose from a kinematic chain, the angles of its rotation.
    pub fn angles(&self) -> (f32, f32, f32) {
        let r = self.camera_to_ground.rotation();
        let forward = r * Vec3::Z;
        let down = r * Vec3::Y;
        let pitch = libm::asinf((-forward.z).clamp(-1.0, 1.0));
        let yaw = libm::atan2f(forward.y, forward.x);
        // Undo yaw and pitch: down = Rz Ry Rx (0, 0, -1) → Rx's (0, sin r, -cos r).
        let undone = Mat3::from_rotation_y(-pitch) * Mat3::from_rotation_z(-yaw) * down;
        let roll = libm::atan2f(undone.y, -undone.z);
        (yaw, pitch, roll)
    }

    /// The homogeneous `camera_to_ground` matrix, row-major (the `POSE.json` form).
    pub fn to_row_major(&self) -> [[f32; 4]; 4] {
        let r = self.camera_to_ground.rotation();
        let t = self.camera_to_ground.translation();
        [
            [r.x_axis.x, r.y_axis.x, r.z_axis.x, t.x],
            [r.x_axis.y, r.y_axis.y, r.z_axis.y, t.y],
            [r.x_axis.z, r.y_axis.z, r.z_axis.z, t.z],
            [0.0, 0.0, 0.0, 1.0],
        ]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn deg(d: f32) -> f32 {
        d.to_radians()
    }

    #[test]
    fn angles_invert_the_pose_formula() {
        for yaw_step in -8..=8 {
            for pitch_step in -6..=6 {
                for roll_step in -2..=2 {
                    let (yaw, pitch, roll) = (
                        yaw_step as f32 * 0.2,
                        pitch_step as f32 * 0.215,
                        roll_step as f32 * 0.25,
                    );
                    let pose = CameraPose::from_height_and_angles(0.5, yaw, pitch, roll).unwrap();
                    let (y, p, r) = pose.angles();
                    assert!(
                        (y - yaw).abs() < 1e-4
                            && (p - pitch).abs() < 1e-4
                            && (r - roll).abs() < 1e-4,
                        "{yaw} {pitch} {roll} -> {y} {p} {r}"
                    );
                }
            }
        }
    }

    #[test]
    fn angles_have_the_documented_meaning() {
        let axis = |pose: CameraPose| pose.camera_to_ground().rotate(Vec3::Z);
        let right = |pose: CameraPose| pose.camera_to_ground().rotate(Vec3::X);
        let level = CameraPose::from_height_and_angles(0.5, 0.0, 0.0, 0.0).unwrap();
        assert!((axis(level) - Vec3::X).length() < 1e-6);
        assert!((right(level) - Vec3::NEG_Y).length() < 1e-6);
        let down = CameraPose::from_height_and_angles(0.5, 0.0, deg(30.0), 0.0).unwrap();
        assert!(axis(down).z < -0.49 && axis(down).x > 0.86);
        let left = CameraPose::from_height_and_angles(0.5, deg(90.0), 0.0, 0.0).unwrap();
        assert!((axis(left) - Vec3::Y).length() < 1e-6);
        let rolled = CameraPose::from_height_and_angles(0.5, 0.0, 0.0, deg(10.0)).unwrap();
        assert!(
            right(rolled).z < -0.17,
            "positive roll lowers the right side"
        );
        assert_eq!(level.height_m(), 0.5);
    }

    #[test]
    fn row_major_round_trip() {
        let pose =
            CameraPose::from_height_and_angles(0.62, deg(12.0), deg(41.0), deg(-3.0)).unwrap();
        let again = CameraPose::from_row_major(pose.to_row_major()).unwrap();
        assert_eq!(pose, again);
    }

    #[test]
    fn bad_poses_are_refused() {
        assert_eq!(
            CameraPose::from_height_and_angles(f32::NAN, 0.0, 0.0, 0.0),
            Err(PoseError::NonFinite)
        );
        assert_eq!(
            CameraPose::from_height_and_angles(-0.1, 0.0, 0.0, 0.0),
            Err(PoseError::CameraNotAboveField { height_m: -0.1 })
        );
        let mut skewed = CameraPose::from_height_and_angles(0.5, 0.0, 0.3, 0.0)
            .unwrap()
            .to_row_major();
        skewed[0][2] *= 1.1;
        assert!(matches!(
            CameraPose::from_row_major(skewed),
            Err(PoseError::NotRigid { .. })
        ));
        let mut mirrored = CameraPose::from_height_and_angles(0.5, 0.0, 0.3, 0.0)
            .unwrap()
            .to_row_major();
        for row in mirrored.iter_mut().take(3) {
            row[0] = -row[0];
        }
        assert_eq!(
            CameraPose::from_row_major(mirrored),
            Err(PoseError::NotRigid { error: -1.0 })
        );
        let mut projective = mirrored;
        projective[3][2] = 0.5;
        assert_eq!(
            CameraPose::from_row_major(projective),
            Err(PoseError::NotHomogeneous)
        );
    }
}
