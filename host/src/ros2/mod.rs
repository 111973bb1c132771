//! ROS 2 output and pose input, in pure Rust over DDS (RustDDS through
//! `ros2-client`; no ROS installation needed). Feature `ros2`.
//!
//! - `pitchvision run --ros2` publishes every processed frame in the
//!   humanoid league's messages ([`msgs`], from ros-sports'
//!   `soccer_interfaces`): the obstacles every frame, empty or not, and the
//!   detector's balls, goal posts and robots on the ground and in the image
//!   ([`convert`] says what goes where). Topics and QoS: [`output`].
//! - `--pose-source ros2:TOPIC` (a `geometry_msgs/TransformStamped` topic)
//!   or `ros2-tf` (`/tf`) takes the camera pose from ROS 2 ([`pose`]).
//! - The node ([`node`]) joins the DDS domain of `ROS_DOMAIN_ID` and names
//!   topics and types the way ROS 2 maps them to DDS (`rt/` topics,
//!   `pkg::msg::dds_::Type_` types), so any ROS 2 node can subscribe.
//!
//! docs/ros2.md is the user's page: launch, topic table, domains and QoS.

pub mod convert;
pub mod msgs;
pub mod node;
pub mod output;
pub mod pose;

pub use convert::FrameIds;
pub use node::Ros2Node;
pub use output::{OutputSettings, Qos, Ros2Output};
