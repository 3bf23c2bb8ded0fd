//! The handover node's messages without ROS 2: drivers-ros's `HandoverCore` (MVN's network
//! stream in, live REBA, the live optimal frame, handover's target follower) between ROS 2
//! messages, as the ROS 1 node runs it.
//!
//! Out, once per update: `handover/targets` (`geometry_msgs/PoseArray`, the Sawyer's targets
//! in `frame_id`, in the task's order; only while the follower has targets) and
//! `handover/status` (`diagnostic_msgs/DiagnosticArray`: state, reason, worker points, stream
//! counts), with the ROS 1 node's keys.

use drivers_ros::handover_node::target_poses;
use drivers_ros::params::ParamSource;
use handover::{FollowState, FollowUpdate, WorkerPoint};

use crate::Error;
use crate::msg;
use crate::qos::TopicQos;

/// The handover node's QoS (`qos.<key>.*`, [`TopicQos::from_params`]): both outputs reliable.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct HandoverQos {
    /// `handover/targets`.
    pub targets: TopicQos,
    /// `handover/status`.
    pub status: TopicQos,
}

impl HandoverQos {
    /// Reads and validates the QoS parameters.
    ///
    /// # Errors
    ///
    /// [`Error::Core`] naming the first bad parameter.
    pub fn from_source(p: &dyn ParamSource) -> Result<Self, Error> {
        Ok(Self {
            targets: TopicQos::from_params(p, "targets", TopicQos::COMMAND)?,
            status: TopicQos::from_params(p, "status", TopicQos::COMMAND)?,
        })
    }
}

/// The stream counts reported with each status.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct StreamCounts {
    /// Datagrams received.
    pub datagrams: u64,
    /// Datagrams, samples and frames dropped as defective.
    pub dropped: u64,
    /// Datagrams of message types the node does not read.
    pub unknown_type: u64,
}

/// `handover/targets` for `update`: its targets in `frame_id`, stamped `stamp`; `None`
/// without targets (nothing is published).
#[must_use]
pub fn targets_msg(
    update: &FollowUpdate,
    frame_id: &str,
    stamp: msg::Time,
) -> Option<msg::PoseArray> {
    let poses = target_poses(update);
    if poses.is_empty() {
        return None;
    }
    Some(msg::PoseArray {
        header: msg::Header {
            stamp,
            frame_id: frame_id.to_owned(),
        },
        poses: poses
            .into_iter()
            .map(|(p, q)| msg::Pose {
                position: msg::Point {
                    x: p[0],
                    y: p[1],
                    z: p[2],
                },
                orientation: msg::Quaternion {
                    x: q[0],
                    y: q[1],
                    z: q[2],
                    w: q[3],
                },
            })
            .collect(),
    })
}

/// `handover/status` for `update`: one status named `handover` (level OK while moving or
/// settled, WARN while waiting or holding; message the state) with the ROS 1 node's values.
#[must_use]
pub fn status_msg(
    update: &FollowUpdate,
    counts: StreamCounts,
    hardware_id: &str,
    stamp: msg::Time,
) -> msg::DiagnosticArray {
    let level = match update.state {
        FollowState::Moving | FollowState::Settled => 0,
        FollowState::Waiting | FollowState::Holding => 1,
    };
    let point = |p: Option<WorkerPoint>| {
        p.map_or_else(
            || "none".to_owned(),
            |p| format!("{:.4} {:.4}", p.h_m, p.d_m),
        )
    };
    let state = format!("{:?}", update.state).to_lowercase();
    let values = [
        ("state", state.clone()),
        ("reason", update.reason.clone().unwrap_or_default()),
        ("input_h_d_m", point(update.input)),
        ("goal_h_d_m", point(update.goal)),
        ("commanded_h_d_m", point(update.commanded)),
        ("rate_limited", update.rate_limited.to_string()),
        ("datagrams", counts.datagrams.to_string()),
        ("dropped", counts.dropped.to_string()),
        ("unknown_type", counts.unknown_type.to_string()),
    ];
    msg::DiagnosticArray {
        header: msg::Header {
            stamp,
            frame_id: String::new(),
        },
        status: vec![msg::DiagnosticStatus {
            level,
            name: "handover".to_owned(),
            message: state,
            hardware_id: hardware_id.to_owned(),
            values: values
                .into_iter()
                .map(|(k, v)| msg::KeyValue {
                    key: k.to_owned(),
                    value: v,
                })
                .collect(),
        }],
    }
}
