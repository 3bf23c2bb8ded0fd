//! The controllers' output: one cycle's [`Command`] and its [`Diagnostics`].

use ew_query::{Query, RotationalQuery};
use haptics::{LimitsActive, PassivityReport, Wrench};
use nalgebra::{Isometry3, UnitQuaternion, Vector3};

use crate::{Fault, Mode};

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
