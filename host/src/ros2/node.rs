//! The ROS 2 node: a DDS participant on the domain of `ROS_DOMAIN_ID`, with
//! its spinner (discovery of the ROS graph, matching) on its own thread.

use std::time::{Duration, Instant};

use anyhow::Context as _;
use ros2_client::{
    Context, ContextOptions, MessageTypeName, Name, Node, NodeName, NodeOptions, Publisher,
    QosProfile, Subscription,
};

use super::msgs::RosType;

/// The node's name unless one is given.
pub const DEFAULT_NODE_NAME: &str = "pitchvision";

/// The domain id of the `ROS_DOMAIN_ID` value `value` (0 when unset), as
/// ROS 2 reads it: a whole number the DDS port mapping admits (0–232).
pub fn domain_id(value: Option<&str>) -> anyhow::Result<u16> {
    let Some(text) = value.map(str::trim).filter(|t| !t.is_empty()) else {
        return Ok(0);
    };
    match text.parse::<u16>() {
        Ok(id) if id <= 232 => Ok(id),
        _ => anyhow::bail!("ROS_DOMAIN_ID must be a whole number from 0 to 232, not {text:?}"),
    }
}

/// A node, before and after its spinner starts.
pub struct Ros2Node {
    namespace: String,
    node: Option<Node>,
    spinner: Option<std::thread::JoinHandle<()>>,
}

impl Ros2Node {
    /// A node `name` in `namespace` (`/` for none) on the domain of
    /// `ROS_DOMAIN_ID`.
    pub fn new(name: &str, namespace: &str) -> anyhow::Result<Self> {
        let domain = domain_id(std::env::var("ROS_DOMAIN_ID").ok().as_deref())?;
        let context = Context::with_options(ContextOptions::new().domain_id(domain))
            .map_err(|error| anyhow::anyhow!("cannot start DDS on domain {domain}: {error:?}"))?;
        let node_name = NodeName::new(namespace, name).map_err(|error| {
            anyhow::anyhow!("{name:?} in {namespace:?} is not a ROS 2 node name: {error:?}")
        })?;
        let node = context
            .new_node(node_name, NodeOptions::new().enable_rosout(false))
            .map_err(|error| anyhow::anyhow!("cannot create the ROS 2 node: {error:?}"))?;
        log::info!(
            "ROS 2: node {} on domain {domain}",
            node.fully_qualified_name()
        );
        Ok(Self {
            namespace: namespace.to_owned(),
            node: Some(node),
            spinner: None,
        })
    }

    fn node_mut(&mut self) -> anyhow::Result<&mut Node> {
        self.node.as_mut().context("the ROS 2 node has stopped")
    }

    /// Topic `topic` resolved in the node's namespace.
    pub fn resolve(&self, topic: &str) -> String {
        resolve(&self.namespace, topic)
    }

    /// A publisher of `M` on `topic` (relative names are in the node's
    /// namespace).
    pub fn publisher<M: RosType + serde::Serialize>(
        &mut self,
        topic: &str,
        qos: &QosProfile,
    ) -> anyhow::Result<Publisher<M>> {
        let (name, type_name) = topic_names::<M>(&self.namespace, topic)?;
        let node = self.node_mut()?;
        let created = node
            .create_topic(&name, type_name, qos)
            .map_err(|error| anyhow::anyhow!("cannot create the topic {topic:?}: {error:?}"))?;
        node.create_publisher::<M>(&created, None)
            .map_err(|error| anyhow::anyhow!("cannot publish on {topic:?}: {error:?}"))
    }

    /// A subscription to `M` on `topic`.
    pub fn subscription<M: RosType + 'static>(
        &mut self,
        topic: &str,
        qos: &QosProfile,
    ) -> anyhow::Result<Subscription<M>> {
        let (name, type_name) = topic_names::<M>(&self.namespace, topic)?;
        let node = self.node_mut()?;
        let created = node
            .create_topic(&name, type_name, qos)
            .map_err(|error| anyhow::anyhow!("cannot create the topic {topic:?}: {error:?}"))?;
        node.create_subscription::<M>(&created, None)
            .map_err(|error| anyhow::anyhow!("cannot subscribe to {topic:?}: {error:?}"))
    }

    /// Starts the spinner (after the publishers and subscriptions exist):
    /// it tracks which remote readers each publisher has matched.
    pub fn start(&mut self) -> anyhow::Result<()> {
        if self.spinner.is_some() {
            return Ok(());
        }
        let spinner = self
            .node_mut()?
            .spinner()
            .map_err(|error| anyhow::anyhow!("cannot start the ROS 2 spinner: {error:?}"))?;
        self.spinner = Some(std::thread::spawn(move || {
            if let Err(error) = futures::executor::block_on(spinner.spin()) {
                log::error!("ROS 2 spinner: {error:?}");
            }
        }));
        Ok(())
    }

    /// Polls `missing` (what is still awaited) until it is empty or
    /// `timeout` has passed; what is still missing then.
    pub fn wait_until<T>(&self, timeout: Duration, missing: impl Fn(&Node) -> Vec<T>) -> Vec<T> {
        let start = Instant::now();
        loop {
            let Some(node) = &self.node else {
                return Vec::new();
            };
            let left = missing(node);
            if left.is_empty() || start.elapsed() >= timeout {
                return left;
            }
            std::thread::sleep(Duration::from_millis(20));
        }
    }
}

impl Drop for Ros2Node {
    fn drop(&mut self) {
        // The spinner ends first, while the DDS participant it reads from
        // is still there.
        if let (Some(node), Some(spinner)) = (&self.node, self.spinner.take()) {
            node.stop_spinner();
            let _ = spinner.join();
        }
        self.node = None;
    }
}

/// `topic` resolved in `namespace`, as ROS 2 resolves a relative name.
pub fn resolve(namespace: &str, topic: &str) -> String {
    if topic.starts_with('/') {
        topic.to_owned()
    } else {
        format!("{}/{topic}", namespace.trim_end_matches('/'))
    }
}

/// The ROS 2 name and type name of a topic of `M`.
fn topic_names<M: RosType>(
    namespace: &str,
    topic: &str,
) -> anyhow::Result<(Name, MessageTypeName)> {
    let topic = resolve(namespace, topic);
    let name = Name::parse(&topic)
        .map_err(|error| anyhow::anyhow!("{topic:?} is not a ROS 2 topic name: {error:?}"))?;
    let (package, type_name) = M::NAME;
    Ok((name, MessageTypeName::new(package, type_name)))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn relative_names_resolve_in_the_namespace() {
        assert_eq!(resolve("/", "balls_relative"), "/balls_relative");
        assert_eq!(
            resolve("/robot1", "balls_relative"),
            "/robot1/balls_relative"
        );
        assert_eq!(resolve("/robot1", "/tf"), "/tf");
    }

    #[test]
    fn domain_ids_read_as_ros_2_reads_them() {
        assert_eq!(domain_id(None).unwrap(), 0);
        assert_eq!(domain_id(Some("")).unwrap(), 0);
        assert_eq!(domain_id(Some(" 42 ")).unwrap(), 42);
        assert_eq!(domain_id(Some("232")).unwrap(), 232);
        for bad in ["233", "-1", "one", "4.5"] {
            let error = domain_id(Some(bad)).unwrap_err().to_string();
            assert!(
                error.contains("ROS_DOMAIN_ID") && error.contains(bad),
                "{error}"
            );
        }
    }
}
