//! The camera pose over ROS 2: a `geometry_msgs/TransformStamped` topic, or
//! `/tf` for one pair of frames, into a [`PoseStream`] (the same time
//! matching and skew guard as the UDP stream).
//!
//! The transform must be the camera's optical frame (`child_frame_id`, x
//! right, y down, z forward) in the robot's ground frame (`header.frame_id`,
//! x forward, y left, z up, on the field): that is `camera_to_ground`
//! itself. On `/tf` only the direct transform between the two frames is
//! used (no chain is composed); other pairs there are ignored. On the
//! dedicated topic a transform of other frames is refused. Frame ids match
//! with a leading `/` ignored, as tf2 does.
//!
//! Refused, counted and logged, never used: a message that does not
//! decode, a number that is not finite, a rotation that is not a unit
//! quaternion (|q| off 1 by more than [`QUATERNION_TOLERANCE`]), a pose the
//! core refuses (the camera below the field), and stale stamps (see
//! [`crate::run::pose_stream::STALE_S`]).

use std::collections::VecDeque;

use glam::{Mat3, Quat, Vec3};
use pitchvision_core::{CameraPose, PoseError};
use ros2_client::Subscription;

use super::convert::FrameIds;
use super::msgs::{TfMessage, TransformStamped};
use super::node::Ros2Node;
use super::output::sensor_data;
use crate::run::pose_stream::{PoseReceiver, PoseStream, Received};

/// Largest accepted `| |q| - 1 |` of a transform's rotation.
pub const QUATERNION_TOLERANCE: f64 = 1e-3;

/// Where the poses come from.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum PoseTopic {
    /// A `geometry_msgs/TransformStamped` topic.
    Transform(String),
    /// `/tf`, for the pair of frames.
    Tf,
}

/// Why a transform was refused.
#[derive(Debug, thiserror::Error, PartialEq)]
#[non_exhaustive]
pub enum TransformError {
    /// Not the ground and camera frames.
    #[error("the transform is {parent:?} → {child:?}, not {ground:?} → {camera:?}")]
    WrongFrames {
        /// `header.frame_id`.
        parent: String,
        /// `child_frame_id`.
        child: String,
        /// The ground frame expected.
        ground: String,
        /// The camera frame expected.
        camera: String,
    },
    /// A NaN or an infinity.
    #[error("the transform holds a number that is not finite")]
    NotFinite,
    /// The rotation's norm is off 1.
    #[error("the rotation is not a unit quaternion (|q| = {0})")]
    NotUnit(f64),
    /// The core refused the pose.
    #[error(transparent)]
    Pose(#[from] PoseError),
}

fn same_frame(a: &str, b: &str) -> bool {
    a.trim_start_matches('/') == b.trim_start_matches('/')
}

/// Whether `transform` is of the camera in the ground frame.
pub fn is_camera_transform(transform: &TransformStamped, frames: &FrameIds) -> bool {
    same_frame(&transform.header.frame_id, &frames.ground)
        && same_frame(&transform.child_frame_id, &frames.camera)
}

/// The time (seconds) and camera pose of `transform`.
pub fn transform_to_pose(
    transform: &TransformStamped,
    frames: &FrameIds,
) -> Result<(f64, CameraPose), TransformError> {
    if !is_camera_transform(transform, frames) {
        return Err(TransformError::WrongFrames {
            parent: transform.header.frame_id.clone(),
            child: transform.child_frame_id.clone(),
            ground: frames.ground.clone(),
            camera: frames.camera.clone(),
        });
    }
    let t = transform.transform.translation;
    let q = transform.transform.rotation;
    if ![t.x, t.y, t.z, q.x, q.y, q.z, q.w]
        .iter()
        .all(|v| v.is_finite())
    {
        return Err(TransformError::NotFinite);
    }
    let norm = (q.x * q.x + q.y * q.y + q.z * q.z + q.w * q.w).sqrt();
    if (norm - 1.0).abs() > QUATERNION_TOLERANCE {
        return Err(TransformError::NotUnit(norm));
    }
    let rotation = Mat3::from_quat(
        Quat::from_xyzw(q.x as f32, q.y as f32, q.z as f32, q.w as f32).normalize(),
    );
    let translation = Vec3::new(t.x as f32, t.y as f32, t.z as f32);
    let pose = CameraPose::from_transform(rotation, translation)?;
    Ok((transform.header.stamp.seconds(), pose))
}

enum Source {
    Transform(Subscription<TransformStamped>),
    Tf(Subscription<TfMessage>),
}

/// The ROS 2 transport of a [`PoseStream`].
struct Ros2PoseReceiver {
    source: Source,
    topic: String,
    frames: FrameIds,
    /// Camera transforms of a `/tf` message not yet handed out.
    pending: VecDeque<TransformStamped>,
}

impl Ros2PoseReceiver {
    fn judge(&self, transform: &TransformStamped) -> Received {
        match transform_to_pose(transform, &self.frames) {
            Ok((timestamp, pose)) => Received::Pose(timestamp, pose),
            Err(error) => Received::Refused(format!(
                "pose on ROS 2 topic {} refused (stamp {:.3} s): {error}",
                self.topic,
                transform.header.stamp.seconds()
            )),
        }
    }
}

impl PoseReceiver for Ros2PoseReceiver {
    fn receive(&mut self) -> Received {
        if let Some(transform) = self.pending.pop_front() {
            return self.judge(&transform);
        }
        let taken = match &self.source {
            Source::Transform(subscription) => subscription
                .take()
                .map(|message| message.map(|(transform, _)| vec![transform])),
            Source::Tf(subscription) => subscription.take().map(|message| {
                message.map(|(tf, _)| {
                    tf.transforms
                        .into_iter()
                        .filter(|t| is_camera_transform(t, &self.frames))
                        .collect()
                })
            }),
        };
        match taken {
            Ok(Some(transforms)) => {
                self.pending.extend(transforms);
                match self.pending.pop_front() {
                    Some(transform) => self.judge(&transform),
                    None => Received::Nothing,
                }
            }
            Ok(None) => {
                // Nothing waiting: poll again shortly.
                std::thread::sleep(std::time::Duration::from_millis(2));
                Received::Nothing
            }
            Err(error) => Received::Refused(format!(
                "message on ROS 2 topic {} does not decode: {error:?}",
                self.topic
            )),
        }
    }
}

/// Subscribes on `node` (before its spinner starts) and starts the stream.
pub fn subscribe(
    node: &mut Ros2Node,
    topic: &PoseTopic,
    frames: FrameIds,
) -> anyhow::Result<PoseStream> {
    let qos = sensor_data();
    let (source, name) = match topic {
        PoseTopic::Transform(name) => (
            Source::Transform(node.subscription(name, &qos)?),
            name.clone(),
        ),
        PoseTopic::Tf => (
            Source::Tf(node.subscription("/tf", &qos)?),
            "/tf".to_owned(),
        ),
    };
    log::info!(
        "ROS 2: poses of {} in {} from {name}",
        frames.camera,
        frames.ground
    );
    let receiver = Ros2PoseReceiver {
        source,
        topic: name,
        frames,
        pending: VecDeque::new(),
    };
    Ok(PoseStream::spawn(receiver, None))
}

#[cfg(test)]
mod tests {
    use super::super::msgs::{Header, Quaternion, Time, Transform, Vector3};
    use super::*;

    /// The camera 0.5 m up, pitched down 30°, as ROS would send it.
    fn transform(pitch_deg: f64) -> (TransformStamped, CameraPose) {
        let pose =
            CameraPose::from_height_and_angles(0.5, 0.0, (pitch_deg as f32).to_radians(), 0.0)
                .unwrap();
        let m = pose.to_row_major();
        let rotation = Mat3::from_cols_array_2d(&[
            [m[0][0], m[1][0], m[2][0]],
            [m[0][1], m[1][1], m[2][1]],
            [m[0][2], m[1][2], m[2][2]],
        ]);
        let q = Quat::from_mat3(&rotation);
        let message = TransformStamped {
            header: Header {
                stamp: Time {
                    sec: 2,
                    nanosec: 500_000_000,
                },
                frame_id: "base_footprint".into(),
            },
            child_frame_id: "camera_optical_frame".into(),
            transform: Transform {
                translation: Vector3 {
                    x: m[0][3] as f64,
                    y: m[1][3] as f64,
                    z: m[2][3] as f64,
                },
                rotation: Quaternion {
                    x: q.x as f64,
                    y: q.y as f64,
                    z: q.z as f64,
                    w: q.w as f64,
                },
            },
        };
        (message, pose)
    }

    #[test]
    fn a_camera_transform_is_its_pose() {
        let (message, pose) = transform(30.0);
        let (t, got) = transform_to_pose(&message, &FrameIds::default()).unwrap();
        assert_eq!(t, 2.5);
        let (a, b) = (got.to_row_major(), pose.to_row_major());
        for (ra, rb) in a.iter().zip(&b) {
            for (x, y) in ra.iter().zip(rb) {
                assert!((x - y).abs() < 1e-5, "{a:?} vs {b:?}");
            }
        }
        // tf2's leading slash is the same frame.
        let mut slashed = message.clone();
        slashed.header.frame_id = "/base_footprint".into();
        assert!(transform_to_pose(&slashed, &FrameIds::default()).is_ok());
    }

    #[test]
    fn bad_transforms_say_why() {
        let frames = FrameIds::default();
        let (good, _) = transform(30.0);
        let mut wrong = good.clone();
        wrong.child_frame_id = "head".into();
        assert!(matches!(
            transform_to_pose(&wrong, &frames),
            Err(TransformError::WrongFrames { .. })
        ));
        let mut nan = good.clone();
        nan.transform.translation.x = f64::NAN;
        assert_eq!(
            transform_to_pose(&nan, &frames),
            Err(TransformError::NotFinite)
        );
        let mut long = good.clone();
        long.transform.rotation.w *= 1.1;
        assert!(matches!(
            transform_to_pose(&long, &frames),
            Err(TransformError::NotUnit(_))
        ));
        let mut below = good;
        below.transform.translation.z = -0.2;
        assert!(matches!(
            transform_to_pose(&below, &frames),
            Err(TransformError::Pose(_))
        ));
    }
}
