//! The controllers' inputs and outputs.

use ew_query::{ErgonomicWorkspace, Query, RotationalQuery, RotationalWorkspace};
use haptics::{LimitsActive, PassivityReport, Wrench};
use nalgebra::{Isometry3, Point3, UnitQuaternion, Vector3};

/// The operator's clutch pedal (or button). Only [`crate::ClutchController`] reads it; the
/// other controllers ignore it.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum ClutchPedal {
    /// Not pressed: the follower follows the handle.
    #[default]
    Released,
    /// Pressed: the follower holds while the handle moves freely (re-indexing).
    Pressed,
}

/// One timestamped sample of the leader handle.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LeaderSample {
    /// When the device measured the pose, seconds on the device's clock. Must increase from
    /// sample to sample; an equal value is a repeat of the previous sample.
    pub timestamp_s: f64,
    /// Handle position in the leader device's frame, metres.
    pub position_in_device_m: Point3<f64>,
    /// Handle orientation against its neutral orientation, `device_from_handle`. Its angles
    /// `(pitch about x, roll about y, yaw about z)` are the nalgebra Euler angles of
    /// `R = Rz(yaw) Ry(roll) Rx(pitch)`; the rotational EW is a box on them.
    pub rotation: UnitQuaternion<f64>,
    /// The clutch pedal. Default [`ClutchPedal::Released`].
    pub clutch: ClutchPedal,
}

impl LeaderSample {
    /// A sample with the clutch released.
    #[must_use]
    pub fn new(
        timestamp_s: f64,
        position_in_device_m: Point3<f64>,
        rotation: UnitQuaternion<f64>,
    ) -> Self {
        Self {
            timestamp_s,
            position_in_device_m,
            rotation,
            clutch: ClutchPedal::Released,
        }
    }

    /// The handle's rotation angles `(pitch about x, roll about y, yaw about z)`, radians.
    #[must_use]
    pub fn rotation_angles_rad(&self) -> Vector3<f64> {
        crate::so3::euler_angles(&self.rotation)
    }
}

/// The Ergonomic Workspaces for this cycle: the translational EW (a rigid body in the shoulder
/// frame), where the shoulder is now in the device frame (it may change every cycle, Appendix
/// E), and the rotational box.
#[derive(Debug, Clone, Copy)]
pub struct Workspaces<'a> {
    /// The translational EW, built once (ew-query).
    pub translational: &'a ErgonomicWorkspace,
    /// The operator's shoulder frame in the leader device's frame.
    pub device_from_shoulder: Isometry3<f64>,
    /// The rotational EW (default ±15° on each axis).
    pub rotational: RotationalWorkspace,
}

/// The control mode of one channel (translation or rotation) in one cycle.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
#[cfg_attr(
    feature = "serde",
    derive(serde::Serialize, serde::Deserialize),
    serde(rename_all = "snake_case")
)]
pub enum Mode {
    /// Pose–pose: the follower follows the handle's increments (thesis control mode 1).
    Pose,
    /// Force–velocity: the follower moves at a velocity proportional to the force (or torque)
    /// the operator holds against the guidance (thesis control mode 2).
    Velocity,
    /// The clutch is pressed: the follower holds, the handle moves freely.
    Clutched,
    /// A fault (see [`Diagnostics::fault`]): the follower reference is held, the wrench is zero.
    Held,
}

impl Mode {
    /// Every mode, in declaration order.
    pub const ALL: [Self; 4] = [Self::Pose, Self::Velocity, Self::Clutched, Self::Held];

    /// The mode's one spelling in logs, topics and files: `pose`, `velocity`, `clutched` or
    /// `held` (what [`std::fmt::Display`] writes).
    #[must_use]
    pub fn as_str(self) -> &'static str {
        match self {
            Self::Pose => "pose",
            Self::Velocity => "velocity",
            Self::Clutched => "clutched",
            Self::Held => "held",
        }
    }

    /// The mode written by [`Mode::as_str`], or `None` for any other text.
    #[must_use]
    pub fn from_name(name: &str) -> Option<Self> {
        Self::ALL.into_iter().find(|m| m.as_str() == name)
    }
}

impl std::fmt::Display for Mode {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.as_str())
    }
}

/// Why a cycle held the follower and zeroed the wrench.
#[derive(Debug, Clone, Copy, PartialEq)]
#[non_exhaustive]
pub enum Fault {
    /// No leader sample has been received yet.
    NoSample,
    /// The last fresh sample is older than `watchdog.stale_after_s` (controller time).
    Stale {
        /// Time since the last fresh sample, seconds.
        age_s: f64,
    },
    /// After a fault, the controller holds until a sample with a later timestamp than any
    /// before arrives; this cycle had none (a repeat, or no sample).
    AwaitingFreshSample,
    /// The sample's timestamp is earlier than the previous one.
    TimestampBackwards {
        /// The previous timestamp, seconds.
        previous_s: f64,
        /// The timestamp received, seconds.
        received_s: f64,
    },
    /// The sample has a NaN or infinite component.
    NonFiniteSample,
    /// The sample's rotation quaternion is not of unit norm (beyond 1e-6).
    NonUnitRotation {
        /// The quaternion's norm.
        norm: f64,
    },
    /// The EW placement (`device_from_shoulder`) is not finite, or the EW query failed.
    NonFiniteWorkspace,
    /// `dt_s` is NaN, infinite, not positive, or longer than `watchdog.stale_after_s`.
    InvalidTimeStep {
        /// The time step given, seconds.
        dt_s: f64,
    },
    /// The computed reference was not finite (should not happen; kept as a last guard).
    NonFiniteOutput,
}

impl Fault {
    /// The fault's one short name in logs, topics and files (`no_sample`, `stale`, ...); its
    /// [`std::fmt::Display`] says the same in words, with the values.
    #[must_use]
    pub fn name(&self) -> &'static str {
        match self {
            Self::NoSample => "no_sample",
            Self::Stale { .. } => "stale",
            Self::AwaitingFreshSample => "awaiting_fresh_sample",
            Self::TimestampBackwards { .. } => "timestamp_backwards",
            Self::NonFiniteSample => "non_finite_sample",
            Self::NonUnitRotation { .. } => "non_unit_rotation",
            Self::NonFiniteWorkspace => "non_finite_workspace",
            Self::InvalidTimeStep { .. } => "invalid_time_step",
            Self::NonFiniteOutput => "non_finite_output",
        }
    }
}

impl std::fmt::Display for Fault {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Self::NoSample => f.write_str("no leader sample received yet"),
            Self::Stale { age_s } => {
                write!(f, "no fresh leader sample for {:.1} ms", age_s * 1e3)
            }
            Self::AwaitingFreshSample => {
                f.write_str("waiting for a leader sample newer than any before")
            }
            Self::TimestampBackwards {
                previous_s,
                received_s,
            } => write!(
                f,
                "leader timestamp went backwards ({received_s} s after {previous_s} s)"
            ),
            Self::NonFiniteSample => f.write_str("leader sample not finite"),
            Self::NonUnitRotation { norm } => {
                write!(f, "leader rotation quaternion has norm {norm}")
            }
            Self::NonFiniteWorkspace => f.write_str("EW placement not finite or EW query failed"),
            Self::InvalidTimeStep { dt_s } => write!(f, "invalid time step {dt_s} s"),
            Self::NonFiniteOutput => f.write_str("controller output not finite"),
        }
    }
}

/// Which follower-reference limits acted this cycle.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct LimitFlags {
    /// `limits.max_linear_velocity_m_per_s` bound.
    pub linear_velocity: bool,
    /// `limits.max_linear_acceleration_m_per_s2` bound.
    pub linear_acceleration: bool,
    /// `limits.max_angular_velocity_rad_per_s` bound.
    pub angular_velocity: bool,
    /// `limits.max_angular_acceleration_rad_per_s2` bound.
    pub angular_acceleration: bool,
}

/// Everything a log or a plot needs about one cycle.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Diagnostics {
    /// Why this cycle was held, if it was.
    pub fault: Option<Fault>,
    /// Controller time since the last fresh sample, seconds (0 on a fresh sample).
    pub sample_age_s: f64,
    /// The controller re-anchored this cycle (first sample, recovery from a fault, clutch
    /// release): no handle increment was passed on (in pose mode the reference did not move).
    pub reanchored: bool,
    /// The translational EW query in the device frame (`None` when held before the query, or
    /// skipped by [`crate::EwQueryPolicy::SkipWhileProvablyInside`]).
    pub ew_query: Option<Query>,
    /// The rotational EW check (`None` when held before the check).
    pub rotation_query: Option<RotationalQuery>,
    /// The handle's rotation angles `(pitch about x, roll about y, yaw about z)`, radians.
    pub handle_rotation_rad: Vector3<f64>,
    /// The mode law's reference before the follower limits (equal to the output without limits).
    pub desired_reference: Isometry3<f64>,
    /// Velocity the velocity law commands this cycle in the follower frame (zero in pose mode), m/s.
    pub commanded_velocity_m_per_s: Vector3<f64>,
    /// Angular velocity the velocity law commands in the follower frame (zero in pose mode), rad/s.
    pub commanded_angular_velocity_rad_per_s: Vector3<f64>,
    /// Velocity of the output reference, m/s.
    pub reference_velocity_m_per_s: Vector3<f64>,
    /// Angular velocity of the output reference (follower frame), rad/s.
    pub reference_angular_velocity_rad_per_s: Vector3<f64>,
    /// The accumulated rotation offset `R_t` that maps handle increments and pushes into the
    /// follower frame (the thesis's `r_offset`).
    pub workspace_rotation: UnitQuaternion<f64>,
    /// The translation offset `p_ref − R_t p_h`, m: constant in pose mode (while `R_t` is).
    pub translation_offset_m: Vector3<f64>,
    /// Which follower limits acted.
    pub limits: LimitFlags,
    /// Which haptic limits acted (saturation, slew, rejected input).
    pub haptic_limits: LimitsActive,
    /// The passivity layer's state.
    pub passivity: PassivityReport,
}

impl Diagnostics {
    /// Diagnostics of a held cycle.
    pub(crate) fn held(fault: Fault, reference: Isometry3<f64>, sample_age_s: f64) -> Self {
        Self {
            fault: Some(fault),
            sample_age_s,
            reanchored: false,
            ew_query: None,
            rotation_query: None,
            handle_rotation_rad: Vector3::zeros(),
            desired_reference: reference,
            commanded_velocity_m_per_s: Vector3::zeros(),
            commanded_angular_velocity_rad_per_s: Vector3::zeros(),
            reference_velocity_m_per_s: Vector3::zeros(),
            reference_angular_velocity_rad_per_s: Vector3::zeros(),
            workspace_rotation: UnitQuaternion::identity(),
            translation_offset_m: Vector3::zeros(),
            limits: LimitFlags::default(),
            haptic_limits: LimitsActive::default(),
            passivity: PassivityReport::default(),
        }
    }
}

/// One cycle's output.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Command {
    /// The follower's reference pose in the follower's base frame.
    pub follower_reference: Isometry3<f64>,
    /// The wrench to render on the leader handle (device frame): finite, saturated, slew-limited.
    pub leader_wrench: Wrench,
    /// Mode of the translation channel.
    pub translation_mode: Mode,
    /// Mode of the rotation channel.
    pub rotation_mode: Mode,
    /// Everything else, for logs and plots.
    pub diagnostics: Diagnostics,
}
