//! The publishers: one topic per array, the names of the humanoid league's
//! ROS 2 vision (the `*_relative` topics that `soccer_vision_3d_rviz_markers`
//! reads, the `*_in_image` topics of the image boxes; docs/ros2.md has the
//! table).

use std::time::Duration;

use ros2_client::qos::{Durability, History, WhenFull};
use ros2_client::{Node, Publisher, QosProfile};

use super::convert::{frame_messages, FrameIds};
use super::msgs::{vision_2d, vision_3d, RosType};
use super::node::Ros2Node;
use crate::run::{FramePublisher, PublishedFrame};

/// Time left for matching once every subscription is discovered.
const MATCH_GRACE: Duration = Duration::from_millis(300);

/// The publishers' QoS.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Qos {
    /// Reliable, volatile, keep last 10: ROS 2's default profile. A
    /// reliable publisher matches reliable and best-effort subscriptions
    /// alike (the rviz marker node and `ros2 topic echo` subscribe
    /// reliable).
    #[default]
    Reliable,
    /// ROS 2's sensor-data profile: best effort, volatile, keep last 5. Only
    /// best-effort subscriptions match it.
    SensorData,
}

impl Qos {
    /// From `reliable` or `sensor-data`.
    pub fn parse(text: &str) -> anyhow::Result<Self> {
        match text {
            "reliable" => Ok(Self::Reliable),
            "sensor-data" => Ok(Self::SensorData),
            _ => anyhow::bail!("--ros2-qos is reliable or sensor-data, not {text:?}"),
        }
    }

    /// The profile.
    pub fn profile(self) -> QosProfile {
        match self {
            Self::Reliable => QosProfile::publisher_default()
                .reliability_reliable(WhenFull::DEFAULT)
                .durability(Durability::Volatile)
                .history(History::KeepLast { depth: 10 }),
            Self::SensorData => sensor_data(),
        }
    }
}

/// ROS 2's sensor-data profile (best effort, volatile, keep last 5), also
/// what the pose subscriptions use: it matches reliable and best-effort
/// publishers.
pub fn sensor_data() -> QosProfile {
    QosProfile::subscription_default()
        .reliability_best_effort()
        .durability(Durability::Volatile)
        .history(History::KeepLast { depth: 5 })
}

/// How the output is set up.
#[derive(Clone, Debug)]
pub struct OutputSettings {
    /// Frame ids of the 3-D and 2-D messages.
    pub frames: FrameIds,
    /// Publisher QoS.
    pub qos: Qos,
    /// Whether a detector runs (the detector topics exist only then).
    pub detector: bool,
    /// The detector's ball radius, metres (3-D ball centres).
    pub ball_radius_m: f32,
}

/// A publisher and the topic it publishes on.
struct Outlet<M: RosType + serde::Serialize> {
    topic: &'static str,
    publisher: Publisher<M>,
}

impl<M: RosType + serde::Serialize + std::fmt::Debug> Outlet<M> {
    fn create(node: &mut Ros2Node, topic: &'static str, qos: &QosProfile) -> anyhow::Result<Self> {
        Ok(Self {
            topic,
            publisher: node.publisher(topic, qos)?,
        })
    }

    fn send(&self, message: M) -> anyhow::Result<()> {
        self.publisher
            .publish(message)
            .map_err(|error| anyhow::anyhow!("ROS 2 {}: {error:?}", self.topic))
    }
}

struct DetectorPublishers {
    balls: Outlet<vision_3d::BallArray>,
    goalposts: Outlet<vision_3d::GoalpostArray>,
    robots: Outlet<vision_3d::RobotArray>,
    balls_2d: Outlet<vision_2d::BallArray>,
    goalposts_2d: Outlet<vision_2d::GoalpostArray>,
    robots_2d: Outlet<vision_2d::RobotArray>,
}

impl DetectorPublishers {
    fn topics(&self) -> [&'static str; 6] {
        [
            self.balls.topic,
            self.goalposts.topic,
            self.robots.topic,
            self.balls_2d.topic,
            self.goalposts_2d.topic,
            self.robots_2d.topic,
        ]
    }
}

/// The ROS 2 output of `pitchvision run --ros2`.
pub struct Ros2Output {
    settings: OutputSettings,
    obstacles: Outlet<vision_3d::ObstacleArray>,
    detector: Option<DetectorPublishers>,
    // Last: dropped after the publishers.
    node: Ros2Node,
}

impl Ros2Output {
    /// Creates the publishers on `node` and starts its spinner.
    pub fn new(mut node: Ros2Node, settings: OutputSettings) -> anyhow::Result<Self> {
        let qos = settings.qos.profile();
        let obstacles = Outlet::create(&mut node, "obstacles_relative", &qos)?;
        let detector = if settings.detector {
            Some(DetectorPublishers {
                balls: Outlet::create(&mut node, "balls_relative", &qos)?,
                goalposts: Outlet::create(&mut node, "goal_posts_relative", &qos)?,
                robots: Outlet::create(&mut node, "robots_relative", &qos)?,
                balls_2d: Outlet::create(&mut node, "balls_in_image", &qos)?,
                goalposts_2d: Outlet::create(&mut node, "goal_posts_in_image", &qos)?,
                robots_2d: Outlet::create(&mut node, "robots_in_image", &qos)?,
            })
        } else {
            None
        };
        node.start()?;
        Ok(Self {
            settings,
            obstacles,
            detector,
            node,
        })
    }

    /// Waits up to `timeout` until every topic has a subscriber (so that a
    /// replay is not published before anyone listens); logs the topics
    /// still without one.
    pub fn wait_for_subscribers(&self, timeout: Duration) {
        let missing = self.node.wait_until(timeout, |node| self.unmatched(node));
        if missing.is_empty() {
            // Discovery comes first; matching the endpoints follows it.
            std::thread::sleep(MATCH_GRACE);
            log::info!("ROS 2: every topic has a subscriber");
        } else {
            log::warn!(
                "ROS 2: no subscriber after {:.1} s on {}",
                timeout.as_secs_f64(),
                missing.join(", ")
            );
        }
    }

    /// The topics on which no subscription has been discovered.
    fn unmatched(&self, node: &Node) -> Vec<&'static str> {
        let detector = self.detector.as_ref().map(DetectorPublishers::topics);
        std::iter::once(self.obstacles.topic)
            .chain(detector.into_iter().flatten())
            .filter(|topic| node.subscription_count(&self.node.resolve(topic)) == 0)
            .collect()
    }
}

impl FramePublisher for Ros2Output {
    fn publish(&self, frame: &PublishedFrame<'_>) -> anyhow::Result<()> {
        let messages = frame_messages(
            frame.timestamp_s,
            &self.settings.frames,
            frame.obstacles,
            frame.detections,
            self.settings.ball_radius_m,
        );
        self.obstacles.send(messages.obstacles)?;
        // A frame whose detector failed has no detector messages: an empty
        // array would say that nothing was seen.
        if let (Some(p), Some(m)) = (&self.detector, messages.detector) {
            p.balls.send(m.balls)?;
            p.goalposts.send(m.goalposts)?;
            p.robots.send(m.robots)?;
            p.balls_2d.send(m.balls_2d)?;
            p.goalposts_2d.send(m.goalposts_2d)?;
            p.robots_2d.send(m.robots_2d)?;
        }
        Ok(())
    }

    fn finish(&self) {
        // The last samples go out from DDS's own thread; a reliable
        // subscriber may still ask for a repeat.
        std::thread::sleep(Duration::from_millis(300));
    }
}
