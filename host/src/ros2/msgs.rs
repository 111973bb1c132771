//! The ROS 2 messages pitchvision publishes and reads, field for field in
//! the order of their `.msg` definitions (the order is the CDR wire layout).
//!
//! - `builtin_interfaces`, `std_msgs/Header`, `geometry_msgs` (Point,
//!   Quaternion, Pose, Vector3, Transform, TransformStamped) and
//!   `tf2_msgs/TFMessage`: as in every ROS 2 distribution since Foxy.
//! - `vision_msgs` 4.x (Humble and later): `BoundingBox2D` is a
//!   `vision_msgs/Pose2D` (a `Point2D` and `theta`) and two sizes;
//!   `BoundingBox3D` a `geometry_msgs/Pose` and a `Vector3`.
//! - `soccer_vision_attribute_msgs`, `soccer_vision_2d_msgs` and
//!   `soccer_vision_3d_msgs` of ros-sports/soccer_interfaces (the humanoid
//!   league's shared interface), Humble and later.
//!
//! Each message published on its own carries its ROS 2 type name
//! ([`RosType`]), from which the DDS name `pkg::msg::dds_::Type_` follows.

use serde::{Deserialize, Serialize};

/// A message type's ROS 2 package and name.
pub trait RosType {
    /// `(package, type)`, e.g. `("soccer_vision_3d_msgs", "BallArray")`.
    const NAME: (&'static str, &'static str);
}

macro_rules! ros_type {
    ($type:ty, $package:literal, $name:expr) => {
        impl RosType for $type {
            const NAME: (&'static str, &'static str) = ($package, $name);
        }
        impl ros2_client::Message for $type {}
    };
}

/// `builtin_interfaces/Time`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Time {
    /// Seconds.
    pub sec: i32,
    /// Nanoseconds, `0..1e9`.
    pub nanosec: u32,
}

impl Time {
    /// From seconds, saturating at the `i32` range (the year 2038 of the
    /// wire format); a non-finite time gives zero.
    pub fn from_seconds(seconds: f64) -> Self {
        if !seconds.is_finite() {
            return Self::default();
        }
        let floor = seconds.floor().clamp(i32::MIN as f64, i32::MAX as f64);
        let nanosec = (((seconds - floor) * 1e9).round() as u32).min(999_999_999);
        Self {
            sec: floor as i32,
            nanosec,
        }
    }

    /// Seconds.
    pub fn seconds(&self) -> f64 {
        self.sec as f64 + self.nanosec as f64 * 1e-9
    }
}

/// An array message of `package`: a header and a list.
macro_rules! ros_array {
    ($type:ident, $package:literal, $field:ident: $element:ty, $header:literal, $list:literal) => {
        #[doc = concat!("`", $package, "/", stringify!($type), "`.")]
        #[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
        pub struct $type {
            #[doc = $header]
            pub header: Header,
            #[doc = $list]
            pub $field: Vec<$element>,
        }
        ros_type!($type, $package, stringify!($type));
    };
}

/// `std_msgs/Header`.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Header {
    /// Capture time.
    pub stamp: Time,
    /// The frame the contents are in.
    pub frame_id: String,
}

/// `geometry_msgs/Point`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Point {
    /// Metres.
    pub x: f64,
    /// Metres.
    pub y: f64,
    /// Metres.
    pub z: f64,
}

/// `geometry_msgs/Vector3`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Vector3 {
    /// x.
    pub x: f64,
    /// y.
    pub y: f64,
    /// z.
    pub z: f64,
}

/// `geometry_msgs/Quaternion`.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Quaternion {
    /// x.
    pub x: f64,
    /// y.
    pub y: f64,
    /// z.
    pub z: f64,
    /// w.
    pub w: f64,
}

impl Default for Quaternion {
    fn default() -> Self {
        Self::yaw(0.0)
    }
}

impl Quaternion {
    /// A rotation about z by `radians`.
    pub fn yaw(radians: f64) -> Self {
        let half = radians / 2.0;
        Self {
            x: 0.0,
            y: 0.0,
            z: half.sin(),
            w: half.cos(),
        }
    }
}

/// `geometry_msgs/Pose`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Pose {
    /// Position.
    pub position: Point,
    /// Orientation.
    pub orientation: Quaternion,
}

/// `geometry_msgs/Transform`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Transform {
    /// Translation, metres.
    pub translation: Vector3,
    /// Rotation.
    pub rotation: Quaternion,
}

/// `geometry_msgs/TransformStamped`: the pose of `child_frame_id` in
/// `header.frame_id`.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct TransformStamped {
    /// Stamp and parent frame.
    pub header: Header,
    /// Child frame.
    pub child_frame_id: String,
    /// Child to parent.
    pub transform: Transform,
}
ros_type!(TransformStamped, "geometry_msgs", "TransformStamped");

/// `tf2_msgs/TFMessage`, the type of `/tf`.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct TfMessage {
    /// The transforms.
    pub transforms: Vec<TransformStamped>,
}
ros_type!(TfMessage, "tf2_msgs", "TFMessage");

/// `vision_msgs/Point2D`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Point2D {
    /// Column, pixels.
    pub x: f64,
    /// Row, pixels.
    pub y: f64,
}

/// `vision_msgs/Pose2D`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Pose2D {
    /// Position.
    pub position: Point2D,
    /// Rotation, radians.
    pub theta: f64,
}

/// `vision_msgs/BoundingBox2D`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct BoundingBox2D {
    /// Centre.
    pub center: Pose2D,
    /// Width, pixels.
    pub size_x: f64,
    /// Height, pixels.
    pub size_y: f64,
}

/// `vision_msgs/BoundingBox3D`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct BoundingBox3D {
    /// Centre and orientation.
    pub center: Pose,
    /// Size along the box's own axes, metres (0 where not measured).
    pub size: Vector3,
}

/// `soccer_vision_attribute_msgs/Confidence`.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Confidence {
    /// In `[0, 1]`, or [`Confidence::UNKNOWN`].
    pub confidence: f32,
}

impl Confidence {
    /// `CONFIDENCE_UNKNOWN`.
    pub const UNKNOWN: f32 = -1.0;
}

/// `soccer_vision_attribute_msgs/Robot`: all unknown (0) from pitchvision.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct RobotAttributes {
    /// `NUMBER_UNKNOWN` = 0.
    pub player_number: u8,
    /// `TEAM_UNKNOWN` = 0.
    pub team: u8,
    /// `STATE_UNKNOWN` = 0.
    pub state: u8,
    /// `FACING_UNKNOWN` = 0.
    pub facing: u8,
}

/// `soccer_vision_attribute_msgs/Goalpost`: all unknown (0) from pitchvision.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct GoalpostAttributes {
    /// `SIDE_UNKNOWN` = 0.
    pub side: u8,
    /// `TEAM_UNKNOWN` = 0.
    pub team: u8,
}

/// The 3-D messages, on the ground, in the robot's frame.
pub mod vision_3d {
    use super::*;

    /// `soccer_vision_3d_msgs/Ball`.
    #[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
    pub struct Ball {
        /// Centre, metres.
        pub center: Point,
        /// Confidence.
        pub confidence: Confidence,
    }

    ros_array!(BallArray, "soccer_vision_3d_msgs", balls: Ball, "Stamp and frame.", "The balls.");

    /// `soccer_vision_3d_msgs/Goalpost`.
    #[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
    pub struct Goalpost {
        /// Box.
        pub bb: BoundingBox3D,
        /// Side and team.
        pub attributes: GoalpostAttributes,
        /// Confidence.
        pub confidence: Confidence,
    }

    ros_array!(GoalpostArray, "soccer_vision_3d_msgs", posts: Goalpost, "Stamp and frame.", "The posts.");

    /// `soccer_vision_3d_msgs/Obstacle`.
    #[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
    pub struct Obstacle {
        /// Box.
        pub bb: BoundingBox3D,
        /// Confidence.
        pub confidence: Confidence,
    }

    ros_array!(ObstacleArray, "soccer_vision_3d_msgs", obstacles: Obstacle, "Stamp and frame.", "The obstacles.");

    /// `soccer_vision_3d_msgs/Robot`.
    #[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
    pub struct Robot {
        /// Box.
        pub bb: BoundingBox3D,
        /// Number, team, state, facing.
        pub attributes: RobotAttributes,
        /// Confidence.
        pub confidence: Confidence,
    }

    ros_array!(RobotArray, "soccer_vision_3d_msgs", robots: Robot, "Stamp and frame.", "The robots.");
}

/// The 2-D messages, in image pixels.
pub mod vision_2d {
    use super::*;

    /// `soccer_vision_2d_msgs/Ball`.
    #[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
    pub struct Ball {
        /// Centre, pixels.
        pub center: Point2D,
        /// Confidence.
        pub confidence: Confidence,
    }

    ros_array!(BallArray, "soccer_vision_2d_msgs", balls: Ball, "Stamp and camera frame.", "The balls.");

    /// `soccer_vision_2d_msgs/Goalpost`.
    #[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
    pub struct Goalpost {
        /// Box.
        pub bb: BoundingBox2D,
        /// Side and team.
        pub attributes: GoalpostAttributes,
        /// Confidence.
        pub confidence: Confidence,
    }

    ros_array!(GoalpostArray, "soccer_vision_2d_msgs", posts: Goalpost, "Stamp and camera frame.", "The posts.");

    /// `soccer_vision_2d_msgs/Robot`.
    #[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
    pub struct Robot {
        /// Box.
        pub bb: BoundingBox2D,
        /// Number, team, state, facing.
        pub attributes: RobotAttributes,
        /// Confidence.
        pub confidence: Confidence,
    }

    ros_array!(RobotArray, "soccer_vision_2d_msgs", robots: Robot, "Stamp and camera frame.", "The robots.");
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn time_splits_seconds_and_saturates() {
        assert_eq!(
            Time::from_seconds(1.25),
            Time {
                sec: 1,
                nanosec: 250_000_000
            }
        );
        assert_eq!(
            Time::from_seconds(-0.5),
            Time {
                sec: -1,
                nanosec: 500_000_000
            }
        );
        assert_eq!(Time::from_seconds(f64::NAN), Time::default());
        assert_eq!(Time::from_seconds(1e12).sec, i32::MAX);
        // Just under a whole second rounds down to the largest nanosecond.
        assert_eq!(Time::from_seconds(2.999_999_999_9).nanosec, 999_999_999);
        assert!((Time::from_seconds(12.345).seconds() - 12.345).abs() < 1e-9);
    }

    #[test]
    fn yaw_quaternion_is_a_unit_rotation_about_z() {
        let q = Quaternion::yaw(std::f64::consts::FRAC_PI_2);
        assert!((q.z - 0.5f64.sqrt()).abs() < 1e-12 && (q.w - 0.5f64.sqrt()).abs() < 1e-12);
        assert_eq!((q.x, q.y), (0.0, 0.0));
    }
}
