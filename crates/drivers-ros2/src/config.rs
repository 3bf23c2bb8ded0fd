//! What each ROS 2 node connects to, as parameters: the message types of the leader input and
//! the follower output, the frames, the topics' QoS. A lab fits the nodes to its drivers here
//! and with remaps, never in code (README, "Fitting a lab's drivers").

use drivers_ros::gate::{PoseInput, Stamp};
use drivers_ros::params::{self, ParamSource};

use crate::Error;
use crate::frames::AxisAlignment;
use crate::msg;
use crate::qos::TopicQos;

/// The iiwa 14's joint names as lbr_fri_ros2_stack's `joint_state_broadcaster` names them.
pub const IIWA_JOINTS: [&str; 7] = ["A1", "A2", "A3", "A4", "A5", "A6", "A7"];

/// The leader's message type.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum LeaderInputKind {
    /// `geometry_msgs/PoseStamped` (sigma.7 ROS 2 drivers' pose topic).
    PoseStamped,
    /// `geometry_msgs/Point`, position only (ros_force_dimension's `feedback/position`): no
    /// header, so stamped on receipt, in `leader_frame`, with the identity orientation.
    Point,
}

/// The commander's reference output type.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ReferenceKind {
    /// `geometry_msgs/PoseStamped` (the follower node, or MoveIt Servo's pose input).
    PoseStamped,
    /// `geometry_msgs/TwistStamped` (MoveIt Servo's twist input): the velocity from the last
    /// reference to this one.
    TwistStamped,
}

/// The follower node's command output type.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FollowerOutputKind {
    /// `sensor_msgs/JointState` (positions and velocities, named).
    JointState,
    /// `std_msgs/Float64MultiArray` positions in joint order, on `/<controller>/commands`
    /// for a ros2_control `forward_command_controller` (lbr_fri_ros2_stack and most arms).
    ForwardCommand,
}

/// The commander's connections (parameters besides drivers-ros's `CommanderParams`).
#[derive(Debug, Clone, PartialEq)]
pub struct CommanderIo {
    /// `leader_input`: `pose_stamped` (default) or `point`.
    pub leader_input: LeaderInputKind,
    /// `accept_empty_frame`: take a leader pose whose `frame_id` is empty as one in
    /// `leader_frame` (several sigma.7 drivers leave it empty). Default false.
    pub accept_empty_frame: bool,
    /// `device_in_base_rpy_deg`: the device frame's rotation in the robot base frame,
    /// multiples of 90° ([`AxisAlignment`]). Default `[0, 0, 0]`.
    pub alignment: AxisAlignment,
    /// `device_in_base_xyz`: where the device frame is drawn in the base frame on `/tf`, m
    /// (display only: the controller maps motion, not position). Default `[0, 0, 0]`.
    pub device_in_base_xyz: [f64; 3],
    /// `reference_type`: `pose_stamped` (default) or `twist_stamped`.
    pub reference: ReferenceKind,
    /// `joint_names`: the follower's joints in `/joint_states`, in chain order (the measured
    /// flange pose is their forward kinematics). Default A1 to A7.
    pub joint_names: Vec<String>,
    /// `shoulder_frame`: the operator's shoulder frame on `/tf`. Default `"shoulder"`.
    pub shoulder_frame: String,
    /// `publish_tf`: broadcast base → device → shoulder on `/tf` with the diagnostics.
    /// Default true.
    pub publish_tf: bool,
    /// `leader_timeout_periods` (`sync: leader`): a step without a fresh sample runs this
    /// many periods after the last sample, so the watchdog runs. Default 1.5; allowed 1 to
    /// 1000.
    pub leader_timeout_periods: f64,
    /// QoS of `leader` (default sensor data), `joint_states` (sensor data), `reference`
    /// (command), `wrench` (command), `modes` (latched), `diagnostics` (command), `tf`
    /// (command).
    pub qos: CommanderQos,
}

/// The commander's per-topic QoS (`qos.<key>.*`, [`TopicQos::from_params`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[allow(
    missing_docs,
    reason = "one field per topic key, documented at CommanderIo::qos"
)]
pub struct CommanderQos {
    pub leader: TopicQos,
    pub joint_states: TopicQos,
    pub reference: TopicQos,
    pub wrench: TopicQos,
    pub modes: TopicQos,
    pub diagnostics: TopicQos,
    pub tf: TopicQos,
}

impl CommanderIo {
    /// Reads and validates the parameters.
    ///
    /// # Errors
    ///
    /// [`Error::Core`] naming the first bad parameter.
    pub fn from_source(p: &dyn ParamSource) -> Result<Self, Error> {
        let leader_input = match params::choice(p, "~leader_input", &["pose_stamped", "point"])? {
            "point" => LeaderInputKind::Point,
            _ => LeaderInputKind::PoseStamped,
        };
        let reference =
            match params::choice(p, "~reference_type", &["pose_stamped", "twist_stamped"])? {
                "twist_stamped" => ReferenceKind::TwistStamped,
                _ => ReferenceKind::PoseStamped,
            };
        let joint_names = params::string_list(p, "~joint_names", &IIWA_JOINTS)?;
        if joint_names.len() != IIWA_JOINTS.len() {
            return Err(Error::invalid(
                "joint_names",
                format!("{joint_names:?}"),
                "the follower's 7 joint names in chain order",
            ));
        }
        Ok(Self {
            leader_input,
            accept_empty_frame: bool_param(p, "~accept_empty_frame", false)?,
            alignment: AxisAlignment::from_rpy_deg(
                "device_in_base_rpy_deg",
                params::f64_array(p, "~device_in_base_rpy_deg", [0.0; 3])?,
            )?,
            device_in_base_xyz: params::f64_array(p, "~device_in_base_xyz", [0.0; 3])?,
            reference,
            joint_names,
            shoulder_frame: params::string(p, "~shoulder_frame", "shoulder")?,
            publish_tf: bool_param(p, "~publish_tf", true)?,
            leader_timeout_periods: params::f64_in(p, "~leader_timeout_periods", 1.5, 1.0, 1000.0)?,
            qos: CommanderQos {
                leader: TopicQos::from_params(p, "leader", TopicQos::SENSOR)?,
                joint_states: TopicQos::from_params(p, "joint_states", TopicQos::SENSOR)?,
                reference: TopicQos::from_params(p, "reference", TopicQos::COMMAND)?,
                wrench: TopicQos::from_params(p, "wrench", TopicQos::COMMAND)?,
                modes: TopicQos::from_params(p, "modes", TopicQos::LATCHED)?,
                diagnostics: TopicQos::from_params(p, "diagnostics", TopicQos::COMMAND)?,
                tf: TopicQos::from_params(p, "tf", TopicQos::COMMAND)?,
            },
        })
    }

    /// A received `PoseStamped` as the gate's input; an empty `frame_id` becomes
    /// `leader_frame` when [`CommanderIo::accept_empty_frame`] is set.
    #[must_use]
    pub fn pose_input<'a>(&self, m: &'a msg::PoseStamped, leader_frame: &'a str) -> PoseInput<'a> {
        let frame_id = if self.accept_empty_frame && m.header.frame_id.is_empty() {
            leader_frame
        } else {
            m.header.frame_id.as_str()
        };
        crate::node::pose_input(m, frame_id)
    }
}

/// A received `Point` as the gate's input: unstamped (the gate stamps it on receipt), in
/// `leader_frame`, identity orientation.
#[must_use]
pub fn point_input<'a>(p: &msg::Point, leader_frame: &'a str) -> PoseInput<'a> {
    PoseInput {
        stamp: Stamp { sec: 0, nsec: 0 },
        frame_id: leader_frame,
        position_m: [p.x, p.y, p.z],
        orientation_xyzw: [0.0, 0.0, 0.0, 1.0],
    }
}

/// The follower node's connections.
#[derive(Debug, Clone, PartialEq)]
pub struct FollowerIo {
    /// `output`: `joint_state` (default, on `joint_command`) or `forward_command` (on
    /// `/<controller>/commands`).
    pub output: FollowerOutputKind,
    /// `controller`: the ros2_control controller whose `commands` topic takes the
    /// `forward_command` output. Default `"forward_position_controller"`.
    pub controller: String,
    /// `start_from_joint_states`: wait for the measured `/joint_states` and start there
    /// (a real robot); false starts at `initial_positions` (a simulation). Default false.
    pub start_from_joint_states: bool,
    /// `publish_joint_states`: publish the commanded positions as `/joint_states` (a
    /// simulated robot; never with a real one, whose broadcaster publishes them). Default false.
    pub publish_joint_states: bool,
    /// `joint_names`: the names in `/joint_states` and the output, in chain order. Default
    /// A1 to A7.
    pub joint_names: Vec<String>,
    /// QoS of `reference` (command), `command` (command), `joint_states` (sensor data).
    pub qos_reference: TopicQos,
    /// See [`FollowerIo::qos_reference`].
    pub qos_command: TopicQos,
    /// See [`FollowerIo::qos_reference`].
    pub qos_joint_states: TopicQos,
}

impl FollowerIo {
    /// Reads and validates the parameters.
    ///
    /// # Errors
    ///
    /// [`Error::Core`] naming the first bad parameter.
    pub fn from_source(p: &dyn ParamSource) -> Result<Self, Error> {
        let output = match params::choice(p, "~output", &["joint_state", "forward_command"])? {
            "forward_command" => FollowerOutputKind::ForwardCommand,
            _ => FollowerOutputKind::JointState,
        };
        let controller = params::string(p, "~controller", "forward_position_controller")?;
        crate::names::check_name(&controller)
            .map_err(|why| Error::invalid("controller", &controller, why))?;
        let joint_names = params::string_list(p, "~joint_names", &IIWA_JOINTS)?;
        if joint_names.len() != IIWA_JOINTS.len() {
            return Err(Error::invalid(
                "joint_names",
                format!("{joint_names:?}"),
                "the follower's 7 joint names in chain order",
            ));
        }
        Ok(Self {
            output,
            controller,
            start_from_joint_states: bool_param(p, "~start_from_joint_states", false)?,
            publish_joint_states: bool_param(p, "~publish_joint_states", false)?,
            joint_names,
            qos_reference: TopicQos::from_params(p, "reference", TopicQos::COMMAND)?,
            qos_command: TopicQos::from_params(p, "command", TopicQos::COMMAND)?,
            qos_joint_states: TopicQos::from_params(p, "joint_states", TopicQos::SENSOR)?,
        })
    }

    /// The command topic, relative to the node's namespace.
    #[must_use]
    pub fn command_topic(&self) -> String {
        match self.output {
            FollowerOutputKind::JointState => "joint_command".to_owned(),
            FollowerOutputKind::ForwardCommand => format!("{}/commands", self.controller),
        }
    }
}

/// The positions of `names` in a `JointState`, in that order.
///
/// # Errors
///
/// The reason (a name missing, lengths that differ, a non-finite position), for the log.
pub fn positions_by_name(m: &msg::JointState, names: &[String]) -> Result<Vec<f64>, String> {
    if m.name.len() != m.position.len() {
        return Err(format!(
            "JointState has {} names and {} positions",
            m.name.len(),
            m.position.len()
        ));
    }
    names
        .iter()
        .map(|n| {
            let i = m
                .name
                .iter()
                .position(|x| x == n)
                .ok_or_else(|| format!("JointState has no joint `{n}`"))?;
            let q = m.position[i];
            if q.is_finite() {
                Ok(q)
            } else {
                Err(format!("JointState position of `{n}` is not finite"))
            }
        })
        .collect()
}

/// A boolean parameter, `default` when unset.
///
/// # Errors
///
/// [`Error::Core`] for a non-boolean.
pub fn bool_param(p: &dyn ParamSource, name: &str, default: bool) -> Result<bool, Error> {
    match p.get(name)? {
        None => Ok(default),
        Some(drivers_ros::params::ParamValue::Bool(b)) => Ok(b),
        Some(other) => Err(Error::invalid(
            name.trim_start_matches('~'),
            other,
            "true or false",
        )),
    }
}

#[cfg(test)]
mod tests {
    use drivers_ros::params::{MapParams, ParamValue};

    use super::*;
    use crate::qos::Reliability;

    #[test]
    fn defaults_fit_a_sigma7_pose_driver_and_the_follower_node() {
        let io = CommanderIo::from_source(&MapParams::new()).unwrap();
        assert_eq!(io.leader_input, LeaderInputKind::PoseStamped);
        assert!(!io.accept_empty_frame);
        assert_eq!(io.reference, ReferenceKind::PoseStamped);
        assert_eq!(io.qos.leader.reliability, Reliability::BestEffort);
        assert_eq!(io.qos.reference.reliability, Reliability::Reliable);
        let f = FollowerIo::from_source(&MapParams::new()).unwrap();
        assert_eq!(f.command_topic(), "joint_command");
    }

    #[test]
    fn a_forward_command_controller_gets_its_commands_topic() {
        let p = MapParams::new()
            .with("~output", ParamValue::String("forward_command".into()))
            .with(
                "~controller",
                ParamValue::String("lbr/forward_position_controller".into()),
            );
        let f = FollowerIo::from_source(&p).unwrap();
        assert_eq!(
            f.command_topic(),
            "lbr/forward_position_controller/commands"
        );
        let bad = MapParams::new().with("~output", ParamValue::String("trajectory".into()));
        let e = FollowerIo::from_source(&bad).unwrap_err();
        assert!(e.to_string().contains("~output"), "{e}");
    }

    #[test]
    fn empty_frames_are_taken_only_when_configured() {
        let mut m = msg::PoseStamped::default();
        m.pose.orientation.w = 1.0;
        let strict = CommanderIo::from_source(&MapParams::new()).unwrap();
        assert_eq!(strict.pose_input(&m, "leader_base").frame_id, "");
        let lax = CommanderIo::from_source(
            &MapParams::new().with("~accept_empty_frame", ParamValue::Bool(true)),
        )
        .unwrap();
        assert_eq!(lax.pose_input(&m, "leader_base").frame_id, "leader_base");
        m.header.frame_id = "world".into();
        assert_eq!(lax.pose_input(&m, "leader_base").frame_id, "world");
        let e = CommanderIo::from_source(
            &MapParams::new().with("~accept_empty_frame", ParamValue::Int(1)),
        )
        .unwrap_err();
        assert!(e.to_string().contains("true or false"), "{e}");
    }

    #[test]
    fn joint_positions_are_read_by_name() {
        let m = msg::JointState {
            name: vec!["A2".into(), "A1".into()],
            position: vec![0.2, 0.1],
            ..msg::JointState::default()
        };
        assert_eq!(
            positions_by_name(&m, &["A1".into(), "A2".into()]).unwrap(),
            vec![0.1, 0.2]
        );
        assert_eq!(
            positions_by_name(&m, &["A3".into()]).unwrap_err(),
            "JointState has no joint `A3`"
        );
        let nan = msg::JointState {
            name: vec!["A1".into()],
            position: vec![f64::NAN],
            ..msg::JointState::default()
        };
        assert!(
            positions_by_name(&nan, &["A1".into()])
                .unwrap_err()
                .contains("not finite")
        );
    }
}
