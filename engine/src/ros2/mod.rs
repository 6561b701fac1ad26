//! ROS 2 over DDS: skyshow as a node among a rehearsal hall's ROS 2 nodes.
//!
//! Everything goes through ros2-client on RustDDS (pure Rust: no ROS
//! installation), in ROS 2's own message types ([`msg`]) and topic names,
//! so `ros2 topic echo`, RViz, rosbag2 and ros2_control see skyshow as any
//! other node. The doors that use it are elsewhere: the camera source
//! `--camera ros2[:NAMESPACE]` and the observations from another host
//! (`camera/ros2.rs`), the joint output `--output ros2[:TOPIC]`
//! (`output/ros2.rs`), and the show's telemetry and the e-stop topic
//! ([`telemetry`]). This module holds what they share: the DDS domain and
//! network interface ([`Ros2Config`], from `ROS_DOMAIN_ID` and
//! `SKYSHOW_DDS_INTERFACE`), the node, the QoS profiles, the topic names,
//! and the watch on a peer's clock ([`stamps`]).
//!
//! Everything that arrives from the network is untrusted: the readers
//! check sizes, encodings and numbers before anything reaches perception
//! or the loop, and queues between the DDS threads and the loop are
//! bounded. What RustDDS does before skyshow sees a message (it allocates
//! a fragmented sample at the size its first fragment claims) is stated in
//! docs/ROS2.md: the DDS network is a trusted one.

pub mod msg;
pub mod observations;
pub mod outbox;
pub mod stamps;
pub mod telemetry;

use std::net::IpAddr;

use ros2_client::{
    Context, MessageTypeName, Name, Node, NodeName, NodeOptions, QosProfile,
    qos::{Durability, History, WhenFull},
};

pub use msg::RosMessage;

/// Errors from setting up DDS.
#[derive(Debug, thiserror::Error)]
pub enum Ros2Error {
    #[error("ROS_DOMAIN_ID is `{0}`: it must be a whole number from 0 to 232")]
    Domain(String),
    #[error(
        "SKYSHOW_DDS_INTERFACE is `{0}`: no network interface of this machine has that name or address"
    )]
    Interface(String),
    #[error("cannot start DDS (domain {domain}): {message}")]
    Start { domain: u16, message: String },
    #[error("the topic name `{name}` is not a ROS 2 name: {message}")]
    Name { name: String, message: String },
    #[error("cannot open the topic {topic}: {message}")]
    Topic { topic: String, message: String },
}

/// The highest domain id whose ports RTPS's default port mapping gives
/// (ROS 2 documents 0 to 232 on Linux).
pub const DOMAIN_ID_MAX: u16 = 232;

/// Which DDS domain and network skyshow joins.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Ros2Config {
    pub domain_id: u16,
    /// Only these addresses' interfaces carry DDS (all when empty).
    pub interfaces: Vec<IpAddr>,
}

impl Ros2Config {
    /// From the environment, as ROS 2 nodes read it: `ROS_DOMAIN_ID`
    /// (0 when unset) and `SKYSHOW_DDS_INTERFACE` (an interface's name or
    /// address; every interface when unset).
    pub fn from_env() -> Result<Ros2Config, Ros2Error> {
        let domain = std::env::var("ROS_DOMAIN_ID").ok();
        let interface = std::env::var("SKYSHOW_DDS_INTERFACE").ok();
        Self::from_values(domain.as_deref(), interface.as_deref())
    }

    /// From the two variables' values.
    pub fn from_values(
        domain: Option<&str>,
        interface: Option<&str>,
    ) -> Result<Ros2Config, Ros2Error> {
        let domain_id = match domain.map(str::trim).filter(|d| !d.is_empty()) {
            None => 0,
            Some(d) => d
                .parse::<u16>()
                .ok()
                .filter(|&n| n <= DOMAIN_ID_MAX)
                .ok_or_else(|| Ros2Error::Domain(crate::diag::quote_n(d, 60)))?,
        };
        let interfaces = match interface.map(str::trim).filter(|i| !i.is_empty()) {
            None => Vec::new(),
            Some(i) => interface_addresses(i)?,
        };
        Ok(Ros2Config {
            domain_id,
            interfaces,
        })
    }

    /// Joins the domain as the node `/skyshow/NAME`. Every node of the
    /// process shares one DDS participant (one set of sockets, one
    /// discovery) per configuration.
    pub fn node(&self, name: &str) -> Result<Node, Ros2Error> {
        let start = |message: String| Ros2Error::Start {
            domain: self.domain_id,
            message,
        };
        let context = self.context()?;
        let node_name = NodeName::new("/skyshow", name).map_err(|e| Ros2Error::Name {
            name: name.to_string(),
            message: format!("{e:?}"),
        })?;
        context
            .new_node(node_name, NodeOptions::new().enable_rosout(false))
            .map_err(|e| start(format!("{e:?}")))
    }

    /// The process's DDS participant for this configuration.
    fn context(&self) -> Result<Context, Ros2Error> {
        static SHARED: std::sync::Mutex<Vec<(Ros2Config, Context)>> =
            std::sync::Mutex::new(Vec::new());
        let mut shared = SHARED.lock().unwrap_or_else(|e| e.into_inner());
        if let Some((_, c)) = shared.iter().find(|(k, _)| k == self) {
            return Ok(c.clone());
        }
        let start = |message: String| Ros2Error::Start {
            domain: self.domain_id,
            message,
        };
        let mut builder = rustdds::DomainParticipantBuilder::new(self.domain_id);
        if !self.interfaces.is_empty() {
            builder = builder.with_only_networks(self.interfaces.iter().copied());
        }
        let participant = builder.build().map_err(|e| start(e.to_string()))?;
        let context =
            Context::from_domain_participant(participant).map_err(|e| start(format!("{e:?}")))?;
        shared.push((self.clone(), context.clone()));
        Ok(context)
    }
}

/// The addresses of the interface `name` (or `name` itself, an address of
/// one of this machine's interfaces).
fn interface_addresses(name: &str) -> Result<Vec<IpAddr>, Ros2Error> {
    let all = if_addrs::get_if_addrs().unwrap_or_default();
    let wanted: Vec<IpAddr> = match name.parse::<IpAddr>() {
        Ok(ip) => all
            .iter()
            .filter(|i| i.ip() == ip)
            .map(|i| i.ip())
            .collect(),
        Err(_) => all
            .iter()
            .filter(|i| i.name == name)
            .map(|i| i.ip())
            .collect(),
    };
    if wanted.is_empty() {
        return Err(Ros2Error::Interface(crate::diag::quote_n(name, 60)));
    }
    Ok(wanted)
}

/// Camera images: best effort, the newest few (ROS 2's sensor-data QoS).
pub fn sensor_qos() -> QosProfile {
    QosProfile::subscription_default()
        .reliability_best_effort()
        .durability(Durability::Volatile)
        .history(History::KeepLast { depth: 5 })
}

/// Joint states and telemetry: reliable, never waiting on a full window
/// (a slow reader loses samples rather than holding up the publisher).
pub fn state_qos() -> QosProfile {
    QosProfile::publisher_default()
        .reliability_reliable(WhenFull::Fail)
        .durability(Durability::Volatile)
        .history(History::KeepLast { depth: 10 })
}

/// A camera_info: reliable and latched, as camera drivers publish it.
pub fn info_qos() -> QosProfile {
    QosProfile::subscription_default()
        .reliability_best_effort()
        .durability(Durability::Volatile)
        .history(History::KeepLast { depth: 1 })
}

/// A topic of `M` called `name` (absolute, `/joint_states`, or below the
/// node's namespace).
pub fn topic<M: RosMessage>(
    node: &mut Node,
    name: &str,
    qos: &QosProfile,
) -> Result<rustdds::Topic, Ros2Error> {
    let topic_name = ros_name(name)?;
    let (pkg, ty) = M::TYPE;
    node.create_topic(&topic_name, MessageTypeName::new(pkg, ty), qos)
        .map_err(|e| Ros2Error::Topic {
            topic: name.to_string(),
            message: format!("{e:?}"),
        })
}

/// A publisher of `M` on `name`.
pub fn publisher<M: RosMessage>(
    node: &mut Node,
    name: &str,
    qos: QosProfile,
) -> Result<ros2_client::Publisher<M>, Ros2Error> {
    let t = topic::<M>(node, name, &qos)?;
    node.create_publisher::<M>(&t, Some(qos))
        .map_err(|e| Ros2Error::Topic {
            topic: name.to_string(),
            message: format!("{e:?}"),
        })
}

/// A subscription to `M` on `name`.
pub fn subscription<M: RosMessage>(
    node: &mut Node,
    name: &str,
    qos: QosProfile,
) -> Result<ros2_client::Subscription<M>, Ros2Error> {
    let t = topic::<M>(node, name, &qos)?;
    node.create_subscription::<M>(&t, Some(qos))
        .map_err(|e| Ros2Error::Topic {
            topic: name.to_string(),
            message: format!("{e:?}"),
        })
}

/// `name` as a ROS 2 topic name: `/a/b/c` is namespace `/a/b`, base `c`.
pub fn ros_name(name: &str) -> Result<Name, Ros2Error> {
    let bad = |message: String| Ros2Error::Name {
        name: crate::diag::quote_n(name, 120),
        message,
    };
    let ok_chars = name
        .chars()
        .all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '/');
    if name.is_empty() || name.len() > 200 || !ok_chars || name.contains("//") {
        return Err(bad(
            "a ROS 2 name is letters, digits, `_` and single `/`s (at most 200)".into(),
        ));
    }
    let trimmed = name.trim_end_matches('/');
    let (ns, base) = match trimmed.rfind('/') {
        Some(i) => (&trimmed[..i], &trimmed[i + 1..]),
        None => ("", trimmed),
    };
    let ns = if ns.is_empty() && name.starts_with('/') {
        "/"
    } else {
        ns
    };
    Name::new(ns, base).map_err(|e| bad(format!("{e:?}")))
}

/// Joins a namespace and a relative topic: `/camera/camera` and
/// `color/image_raw` give `/camera/camera/color/image_raw`.
pub fn join(namespace: &str, topic: &str) -> String {
    if topic.starts_with('/') {
        return topic.to_string();
    }
    let ns = namespace.trim_end_matches('/');
    if ns.is_empty() {
        format!("/{topic}")
    } else {
        format!("{ns}/{topic}")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_domain_is_read_as_ros_2_reads_it() {
        assert_eq!(Ros2Config::from_values(None, None).unwrap().domain_id, 0);
        assert_eq!(
            Ros2Config::from_values(Some("42"), None).unwrap().domain_id,
            42
        );
        for bad in ["233", "-1", "x", "1e3", "65536"] {
            let e = Ros2Config::from_values(Some(bad), None).unwrap_err();
            assert!(e.to_string().contains("0 to 232"), "{bad}: {e}");
        }
        let e = Ros2Config::from_values(None, Some("no-such-if0")).unwrap_err();
        assert!(e.to_string().contains("no-such-if0"), "{e}");
        let lo = Ros2Config::from_values(None, Some("127.0.0.1")).unwrap();
        assert_eq!(lo.interfaces, vec!["127.0.0.1".parse::<IpAddr>().unwrap()]);
    }

    #[test]
    fn topic_names_are_checked_and_joined() {
        assert_eq!(
            join("/camera/camera", "color/image_raw"),
            "/camera/camera/color/image_raw"
        );
        assert_eq!(join("/camera", "/abs/t"), "/abs/t");
        assert_eq!(join("", "t"), "/t");
        assert!(ros_name("/joint_states").is_ok());
        assert!(ros_name("/camera/camera/color/image_raw").is_ok());
        for bad in ["", "a b", "/a//b", "/tópic", "a;rm"] {
            assert!(ros_name(bad).is_err(), "{bad}");
        }
    }
}
