//! ros2-client adapters and node mains (feature `ros2`).
//!
//! Each node's `run` reads its command line ([`crate::args`]) and parameters
//! ([`crate::params`]), builds its ROS-free core, creates its topics with the resolved names
//! and the configured QoS, and runs its loop; it returns the process's exit code. The only
//! logic here is moving data between DDS samples and the cores.
//!
//! The middleware follows ROS 2's environment: `ROS_DOMAIN_ID` (0 to 232, default 0) and
//! `ROS_LOCALHOST_ONLY=1` or `ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST` (only the loopback
//! interface is used and advertised).

pub mod commander;
pub mod follower;
pub mod handover;
pub mod leader_sim;
pub mod rula;

use std::net::{IpAddr, Ipv4Addr};
use std::sync::Arc;
use std::sync::atomic::AtomicBool;
use std::time::{Duration, SystemTime, UNIX_EPOCH};

use ros2_client::dds::rustdds::DomainParticipantBuilder;
use ros2_client::{
    Context, Message, MessageTypeName, Name, Node, NodeName, NodeOptions, Publisher, QosProfile,
    Subscription,
};
use serde::Serialize;
use serde::de::DeserializeOwned;

use crate::args::RosArgs;
use crate::msg;
use crate::names;
use crate::params::ParamSet;
use crate::qos::{Durability, Reliability, TopicQos};

macro_rules! message {
    ($($t:ty),*) => { $(impl Message for $t {})* };
}
message!(
    msg::PoseStamped,
    msg::PoseArray,
    msg::UInt8,
    msg::Point,
    msg::WrenchStamped,
    msg::TwistStamped,
    msg::JointState,
    msg::Float64MultiArray,
    msg::StringMsg,
    msg::TfMessage,
    msg::DiagnosticArray
);

/// A log line on stderr, as `[LEVEL] [node]: text` (rcutils' console format).
#[allow(
    clippy::print_stderr,
    reason = "the nodes log to stderr, as ROS 2 nodes do"
)]
pub(crate) fn log(level: &str, node: &str, text: &str) {
    eprintln!("[{level}] [{node}]: {text}");
}

/// The wall-clock time (ROS time without simulation).
pub(crate) fn now() -> msg::Time {
    let ns = SystemTime::now()
        .duration_since(UNIX_EPOCH)
        .map_or(0, |d| u64::try_from(d.as_nanos()).unwrap_or(u64::MAX));
    msg::Time::from_nanos(ns)
}

/// A started node: its name, namespace, parameters and remaps, and the ros2-client node.
pub(crate) struct Setup {
    pub(crate) name: String,
    pub(crate) ns: String,
    pub(crate) args: RosArgs,
    pub(crate) params: ParamSet,
    pub(crate) node: Node,
    stop: Arc<AtomicBool>,
}

impl std::fmt::Debug for Setup {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Setup")
            .field("name", &self.name)
            .field("ns", &self.ns)
            .finish_non_exhaustive()
    }
}

/// Why a node could not start.
pub(crate) type StartError = String;

/// Starts the node `default_name` ([`Setup::start`]) and runs `body` on it: the process's exit
/// code, 0 after a clean shutdown, 2 when it refuses to start (one FATAL line saying why).
pub(crate) fn run_node(
    default_name: &str,
    body: impl FnOnce(&mut Setup) -> Result<(), StartError>,
) -> i32 {
    let mut setup = match Setup::start(default_name) {
        Ok(s) => s,
        Err(e) => {
            log("FATAL", default_name, &format!("refuses to start: {e}"));
            return 2;
        }
    };
    match body(&mut setup) {
        Ok(()) => 0,
        Err(e) => {
            log("FATAL", &setup.name, &format!("refuses to start: {e}"));
            2
        }
    }
}

impl Setup {
    /// Parses the process's arguments, reads the parameters, joins the DDS domain.
    pub(crate) fn start(default_name: &str) -> Result<Self, StartError> {
        let args = RosArgs::parse(std::env::args().skip(1)).map_err(|e| e.to_string())?;
        let name = args.node_name_or(default_name).to_owned();
        let ns = args.namespace().to_owned();
        let params = ParamSet::load(&args, &ns, &name).map_err(|e| e.to_string())?;
        let domain = match std::env::var("ROS_DOMAIN_ID") {
            Ok(v) if !v.trim().is_empty() => v
                .trim()
                .parse::<u16>()
                .ok()
                .filter(|d| *d <= 232)
                .ok_or_else(|| format!("ROS_DOMAIN_ID is {v:?}, allowed 0 to 232"))?,
            _ => 0,
        };
        let localhost = std::env::var("ROS_LOCALHOST_ONLY").is_ok_and(|v| v.trim() == "1")
            || std::env::var("ROS_AUTOMATIC_DISCOVERY_RANGE")
                .is_ok_and(|v| v.trim().eq_ignore_ascii_case("localhost"));
        let mut builder = DomainParticipantBuilder::new(domain);
        if localhost {
            builder = builder.with_only_networks([IpAddr::V4(Ipv4Addr::LOCALHOST)]);
        }
        let participant = builder
            .build()
            .map_err(|e| format!("cannot join DDS domain {domain}: {e:?}"))?;
        let context = Context::from_domain_participant(participant)
            .map_err(|e| format!("cannot create the ROS 2 context: {e:?}"))?;
        let node_name =
            NodeName::new(&ns, &name).map_err(|e| format!("node name {ns}/{name}: {e:?}"))?;
        let node = context
            .new_node(node_name, NodeOptions::new().enable_rosout(false))
            .map_err(|e| format!("cannot create node {name}: {e:?}"))?;
        let stop = Arc::new(AtomicBool::new(false));
        for signal in [signal_hook::consts::SIGINT, signal_hook::consts::SIGTERM] {
            // A signal sets the flag: the loop ends and the node exits cleanly.
            signal_hook::flag::register(signal, Arc::clone(&stop))
                .map_err(|e| format!("cannot handle signal {signal}: {e}"))?;
        }
        log(
            "INFO",
            &name,
            &format!(
                "node {} in namespace {ns}, DDS domain {domain}{}",
                name,
                if localhost { ", loopback only" } else { "" }
            ),
        );
        Ok(Self {
            name,
            ns,
            args,
            params,
            node,
            stop,
        })
    }

    /// Whether no signal asked the node to stop.
    pub(crate) fn is_running(&self) -> bool {
        !self.stop.load(std::sync::atomic::Ordering::Relaxed)
    }

    /// The resolved name of topic `name` (namespace, `~/`, remaps).
    pub(crate) fn topic_name(&self, name: &str) -> Result<String, StartError> {
        names::resolve(name, &self.ns, &self.name, &self.args.remaps).map_err(|e| e.to_string())
    }

    fn topic(
        &mut self,
        name: &str,
        ty: (&str, &str),
        qos: &QosProfile,
    ) -> Result<(ros2_client::dds::rustdds::Topic, String), StartError> {
        let full = self.topic_name(name)?;
        let ros_name = Name::parse(&full).map_err(|e| format!("topic {full}: {e:?}"))?;
        let topic = self
            .node
            .create_topic(&ros_name, MessageTypeName::new(ty.0, ty.1), qos)
            .map_err(|e| format!("topic {full}: {e:?}"))?;
        Ok((topic, full))
    }

    /// A publisher on topic `name` of type `ty`.
    pub(crate) fn publisher<M: Serialize>(
        &mut self,
        name: &str,
        ty: (&str, &str),
        qos: TopicQos,
    ) -> Result<Publisher<M>, StartError> {
        let q = profile(qos);
        let (topic, full) = self.topic(name, ty, &q)?;
        let p = self
            .node
            .create_publisher(&topic, Some(q))
            .map_err(|e| format!("publisher on {full}: {e:?}"))?;
        log(
            "INFO",
            &self.name,
            &format!(
                "publishes {full} ({}/msg/{}, {})",
                ty.0,
                ty.1,
                describe(qos)
            ),
        );
        Ok(p)
    }

    /// A subscription to topic `name` of type `ty`.
    pub(crate) fn subscription<M: DeserializeOwned + 'static>(
        &mut self,
        name: &str,
        ty: (&str, &str),
        qos: TopicQos,
    ) -> Result<Subscription<M>, StartError> {
        let q = profile(qos);
        let (topic, full) = self.topic(name, ty, &q)?;
        let s = self
            .node
            .create_subscription(&topic, Some(q))
            .map_err(|e| format!("subscription to {full}: {e:?}"))?;
        log(
            "INFO",
            &self.name,
            &format!(
                "subscribes to {full} ({}/msg/{}, {})",
                ty.0,
                ty.1,
                describe(qos)
            ),
        );
        Ok(s)
    }
}

fn describe(q: TopicQos) -> String {
    format!(
        "{}, {}, depth {}",
        match q.reliability {
            Reliability::BestEffort => "best effort",
            Reliability::Reliable => "reliable",
        },
        match q.durability {
            Durability::Volatile => "volatile",
            Durability::TransientLocal => "transient local",
        },
        q.depth
    )
}

/// The ros2-client profile of a [`TopicQos`]. A reliable writer never blocks the loop: a full
/// send window drops the sample (the publish call returns an error, counted by the node).
fn profile(q: TopicQos) -> QosProfile {
    use ros2_client::qos::{Durability as D, History, Reliability as R, WhenFull};
    QosProfile::publisher_default()
        .reliability(match q.reliability {
            Reliability::BestEffort => R::BestEffort,
            Reliability::Reliable => R::Reliable {
                when_full: WhenFull::Fail,
            },
        })
        .durability(match q.durability {
            Durability::Volatile => D::Volatile,
            Durability::TransientLocal => D::TransientLocal,
        })
        .history(History::KeepLast { depth: q.depth })
}

/// Takes every sample waiting on `sub` (bounded), in arrival order.
pub(crate) fn drain<M: DeserializeOwned + 'static>(
    sub: &Subscription<M>,
    max: usize,
    mut f: impl FnMut(M),
) {
    for _ in 0..max {
        match sub.take() {
            Ok(Some((m, _info))) => f(m),
            Ok(None) | Err(_) => break,
        }
    }
}

/// A diagnostics entry.
pub(crate) fn kv(key: &str, value: impl std::fmt::Display) -> msg::KeyValue {
    msg::KeyValue {
        key: key.to_owned(),
        value: value.to_string(),
    }
}

/// Sleeps until the wall time `deadline`, busy-waiting the last `spin`.
pub(crate) fn sleep_until(deadline: std::time::Instant, spin: Duration) {
    teleop_runtime::timing::sleep_until(deadline, spin);
}

/// The pose as a `geometry_msgs/Pose`.
pub(crate) fn pose_msg(p: &nalgebra::Isometry3<f64>) -> msg::Pose {
    msg::Pose::from_isometry(p)
}
