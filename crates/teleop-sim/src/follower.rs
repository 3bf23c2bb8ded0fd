//! The follower: what the controller's reference pose moves. Two models, chosen by the scenario's
//! `[follower] model`:
//!
//! - [`FollowerModel::Iiwa14`] (the default): the KUKA LBR iiwa 14 R820 of `kinematics::robots`
//!   driven by `kinematics::FollowerTracker` (QP differential IK with the URDF's position,
//!   velocity and acceleration limits) once per control cycle; the tool pose is the forward
//!   kinematics of the commanded joints.
//! - [`FollowerModel::Kinematic`]: a first-order lag on the reference pose with speed limits,
//!   the description of an impedance-controlled robot at the task's speeds.
//!
//! Poses are in the follower's global frame `G` (the task frame): its origin is the tool point at
//! the start, its z axis points up. For the iiwa, `base_from_origin` places `G` in the robot's
//! base frame: the translation is the flange position for the start joints, the rotation a yaw
//! about the base's vertical axis ([`FollowerSettings::frame_yaw_rad`]). A reference pose
//! `G_from_ref` (identity at the start) is sent to the tracker as
//! `base_from_tool = base_from_origin · G_from_ref · G_from_tool₀`, `G_from_tool₀` the start tool
//! orientation in `G`, so the reference's rotations turn the tool about axes of `G` through the
//! tool point; the achieved pose is mapped back the same way. See `docs/teleop-sim.md`.

use kinematics::{FollowerTracker, JointCommand, TrackerSettings};
use nalgebra::{Isometry3, Point3, Translation3, UnitQuaternion, Vector3};
use serde::Deserialize;

use crate::error::{SimError, check_positive, check_range, invalid};

/// The iiwa's number of joints.
pub const IIWA_JOINTS: usize = 7;

/// The default start joints of the iiwa (degrees): flange pointing straight down, 0.49 m in
/// front of and 0.18 m to the left of the base axis, 0.30 m above the base; every joint at least
/// 20° from its limits, elbow bent 100°.
pub const IIWA_START_JOINTS_DEG: [f64; IIWA_JOINTS] = [20.0, 35.0, 0.0, -100.0, 0.0, 45.0, 0.0];

/// Which follower a scenario simulates.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum FollowerModel {
    /// The KUKA LBR iiwa 14 R820 through `kinematics::FollowerTracker` (the default).
    #[default]
    Iiwa14,
    /// A first-order lag on the reference pose with speed limits.
    Kinematic,
}

impl FollowerModel {
    /// The model's name as written in scenario files and logs.
    #[must_use]
    pub fn as_str(self) -> &'static str {
        match self {
            Self::Iiwa14 => "iiwa14",
            Self::Kinematic => "kinematic",
        }
    }
}

/// The follower's settings. Fields marked *(iiwa14)* or *(kinematic)* are used by that model
/// only; a scenario file that sets one for the other model is rejected.
#[derive(Debug, Clone, PartialEq)]
pub struct FollowerSettings {
    /// The model. Default [`FollowerModel::Iiwa14`].
    pub model: FollowerModel,
    /// *(kinematic)* Time constant of the position and orientation lag. Default 0.05 s.
    pub time_constant_s: f64,
    /// Largest translational tool speed: the lag model's speed limit, the iiwa tracker's cap on
    /// the commanded linear twist. Default 0.5 m/s (twice the controller's default reference
    /// limit of 0.25 m/s, so the cap binds only while the tool catches up). Allowed (0, 10].
    pub max_speed_m_per_s: f64,
    /// Largest angular tool speed, as `max_speed_m_per_s`. Default 2 rad/s (twice the
    /// controller's 1 rad/s). Allowed (0, 50].
    pub max_angular_speed_rad_per_s: f64,
    /// *(iiwa14)* Start joint positions (rad), within the URDF limits. Default
    /// [`IIWA_START_JOINTS_DEG`] in radians.
    pub start_joints_rad: [f64; IIWA_JOINTS],
    /// *(iiwa14)* Yaw of `G` about the base's vertical axis (rad). Default −90°: `G`'s y axis
    /// (the leader's "away from the operator") is the base's x axis, `G`'s x axis the base's
    /// −y, i.e. the operator looks along the robot's x axis from behind its base. Allowed
    /// [−180°, 180°].
    pub frame_yaw_rad: f64,
    /// *(iiwa14)* The tracker's gain on the pose error (1/s). Default 100 (a 10 ms time constant
    /// at 1 kHz), the tracker's own default. Allowed (0, 1000].
    pub error_gain_per_s: f64,
    /// *(iiwa14)* Fraction of the URDF joint velocity limits the tracker may command. Default
    /// 0.999: the URDF holds KUKA's published limits (Drake's values, 85–135°/s in radians);
    /// the 0.1 % margin keeps the commanded velocities strictly below them. Allowed (0, 1].
    pub joint_velocity_scale: f64,
    /// A cycle whose position tracking error exceeds this counts as off track (the reference
    /// outran the follower or lies out of reach). Default 0.005 m: twice the 2.5 mm that bounds
    /// the iiwa's error at the controller's default reference limits (see `docs/teleop-sim.md`).
    /// Allowed (0, 1].
    pub off_track_position_m: f64,
    /// A cycle whose rotation tracking error exceeds this counts as off track. Default 2°
    /// (0.0349 rad), twice the iiwa's bound of 0.01 rad. Allowed (0, π].
    pub off_track_rotation_rad: f64,
}

impl Default for FollowerSettings {
    fn default() -> Self {
        Self {
            model: FollowerModel::Iiwa14,
            time_constant_s: 0.05,
            max_speed_m_per_s: 0.5,
            max_angular_speed_rad_per_s: 2.0,
            start_joints_rad: IIWA_START_JOINTS_DEG.map(f64::to_radians),
            frame_yaw_rad: -std::f64::consts::FRAC_PI_2,
            error_gain_per_s: 100.0,
            joint_velocity_scale: 0.999,
            off_track_position_m: 0.005,
            off_track_rotation_rad: 2f64.to_radians(),
        }
    }
}

impl FollowerSettings {
    /// Checks every field (the start joints against the iiwa's URDF limits).
    ///
    /// # Errors
    /// [`SimError::InvalidSetting`] naming the bad field (`follower.start_joints_deg[3]` for a
    /// joint, with its allowed range in degrees).
    pub fn validate(&self) -> Result<(), SimError> {
        check_positive("follower.time_constant_s", self.time_constant_s, 10.0)?;
        check_positive("follower.max_speed_m_per_s", self.max_speed_m_per_s, 10.0)?;
        check_positive(
            "follower.max_angular_speed_rad_per_s",
            self.max_angular_speed_rad_per_s,
            50.0,
        )?;
        check_range(
            "follower.frame_yaw_rad",
            self.frame_yaw_rad,
            -std::f64::consts::PI,
            std::f64::consts::PI,
        )?;
        check_positive("follower.error_gain_per_s", self.error_gain_per_s, 1000.0)?;
        check_positive(
            "follower.joint_velocity_scale",
            self.joint_velocity_scale,
            1.0,
        )?;
        check_positive(
            "follower.off_track_position_m",
            self.off_track_position_m,
            1.0,
        )?;
        check_positive(
            "follower.off_track_rotation_rad",
            self.off_track_rotation_rad,
            std::f64::consts::PI,
        )?;
        let chain = iiwa_chain()?;
        for (i, (q, joint)) in self.start_joints_rad.iter().zip(chain.joints()).enumerate() {
            let (lower, upper) = (joint.limits.lower, joint.limits.upper);
            if !(q.is_finite() && *q >= lower && *q <= upper) {
                return Err(invalid(
                    &format!("follower.start_joints_deg[{i}]"),
                    q.to_degrees(),
                    &format!(
                        "[{:.3}, {:.3}] ({} limits)",
                        lower.to_degrees(),
                        upper.to_degrees(),
                        joint.name
                    ),
                ));
            }
        }
        Ok(())
    }
}

fn iiwa_chain() -> Result<kinematics::Chain, SimError> {
    kinematics::robots::iiwa14().map_err(|e| kinematics_error(&e))
}

fn kinematics_error(e: &kinematics::KinematicsError) -> SimError {
    SimError::Follower {
        message: e.to_string(),
    }
}

/// What happened to the follower in one cycle.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TrackStatus {
    /// Reference position minus achieved tool position, in `G` (m).
    pub position_error_m: Vector3<f64>,
    /// Angle between the reference and the achieved tool orientation (rad).
    pub rotation_error_rad: f64,
    /// *(iiwa14)* A joint position limit (or the braking bound that keeps a joint able to stop
    /// before it) shaped the step.
    pub at_joint_limit: bool,
    /// A rate limit shaped the step: a joint velocity or acceleration limit (iiwa14), or the
    /// tool speed limit (both models).
    pub at_rate_limit: bool,
    /// The tracking error exceeds the off-track thresholds.
    pub off_track: bool,
    /// The reference was rejected (non-finite) or the tracker failed: the iiwa braked at its
    /// acceleration limits, the lag model held its pose.
    pub holding: bool,
}

/// The kinematic (first-order lag) follower.
#[derive(Debug, Clone)]
pub struct KinematicFollower {
    settings: FollowerSettings,
    pose: Isometry3<f64>,
}

impl KinematicFollower {
    /// A follower at the global origin.
    ///
    /// # Errors
    /// [`SimError::InvalidSetting`] when `settings` do not validate.
    pub fn new(settings: FollowerSettings) -> Result<Self, SimError> {
        settings.validate()?;
        Ok(Self {
            settings,
            pose: Isometry3::identity(),
        })
    }

    /// The follower's current pose in the global frame.
    #[must_use]
    pub fn pose(&self) -> &Isometry3<f64> {
        &self.pose
    }

    /// The settings in force.
    #[must_use]
    pub fn settings(&self) -> &FollowerSettings {
        &self.settings
    }

    /// Moves toward `reference` for `dt_s`; returns whether the speed limit bound, or `None`
    /// when the reference or the step is not finite (the follower holds).
    pub fn track(&mut self, reference: &Isometry3<f64>, dt_s: f64) -> Option<bool> {
        if !is_finite(reference) || !dt_s.is_finite() || dt_s <= 0.0 {
            return None;
        }
        let alpha = 1.0 - (-dt_s / self.settings.time_constant_s).exp();
        let p: Point3<f64> = self.pose.translation.vector.into();
        let target: Point3<f64> = reference.translation.vector.into();
        let mut step = (target - p) * alpha;
        let max_step = self.settings.max_speed_m_per_s * dt_s;
        let mut limited = false;
        if step.norm() > max_step {
            step *= max_step / step.norm();
            limited = true;
        }
        let delta: UnitQuaternion<f64> = reference.rotation * self.pose.rotation.inverse();
        let mut rot: Vector3<f64> = delta.scaled_axis() * alpha;
        let max_rot = self.settings.max_angular_speed_rad_per_s * dt_s;
        if rot.norm() > max_rot {
            rot *= max_rot / rot.norm();
            limited = true;
        }
        self.pose.translation.vector += step;
        self.pose.rotation = UnitQuaternion::from_scaled_axis(rot) * self.pose.rotation;
        Some(limited)
    }
}

fn is_finite(pose: &Isometry3<f64>) -> bool {
    pose.translation.vector.iter().all(|c| c.is_finite())
        && pose.rotation.coords.iter().all(|c| c.is_finite())
}

/// The KUKA LBR iiwa 14 follower: `kinematics::FollowerTracker` on the shipped URDF, placed so
/// that `G`'s origin is the flange at the start joints.
#[derive(Debug)]
pub struct Iiwa14Follower {
    settings: FollowerSettings,
    tracker: FollowerTracker,
    base_from_origin: Isometry3<f64>,
    origin_from_start_tool: UnitQuaternion<f64>,
    pose: Isometry3<f64>,
}

impl Iiwa14Follower {
    /// The iiwa at rest at `settings.start_joints_rad`.
    ///
    /// # Errors
    /// [`SimError::InvalidSetting`] when `settings` do not validate, [`SimError::Follower`] if
    /// the tracker rejects them.
    pub fn new(settings: &FollowerSettings) -> Result<Self, SimError> {
        settings.validate()?;
        let chain = iiwa_chain()?;
        let start = &settings.start_joints_rad;
        let base_from_start_tool = chain.tip_pose(start).map_err(|e| kinematics_error(&e))?;
        let base_from_origin = Isometry3::from_parts(
            Translation3::from(base_from_start_tool.translation.vector),
            UnitQuaternion::from_axis_angle(&Vector3::z_axis(), settings.frame_yaw_rad),
        );
        let origin_from_start_tool =
            base_from_origin.rotation.inverse() * base_from_start_tool.rotation;
        let defaults = TrackerSettings::default();
        let tracker_settings = TrackerSettings {
            ik: kinematics::DiffIkSettings {
                // The redundancy (elbow swivel) is pulled toward the start posture, not the
                // middle of the joint ranges (the stretched, singular q = 0).
                posture: Some(start.to_vec()),
                velocity_scale: settings.joint_velocity_scale,
                ..defaults.ik
            },
            error_gain_per_s: settings.error_gain_per_s,
            max_linear_speed_m_per_s: settings.max_speed_m_per_s,
            max_angular_speed_rad_per_s: settings.max_angular_speed_rad_per_s,
            ..defaults
        };
        let tracker = FollowerTracker::new(chain, tracker_settings, start)
            .map_err(|e| kinematics_error(&e))?;
        Ok(Self {
            settings: settings.clone(),
            tracker,
            base_from_origin,
            origin_from_start_tool,
            pose: Isometry3::identity(),
        })
    }

    /// The settings in force.
    #[must_use]
    pub fn settings(&self) -> &FollowerSettings {
        &self.settings
    }

    /// Where `G` sits in the robot's base frame (`iiwa_link_0`).
    #[must_use]
    pub fn base_from_origin(&self) -> &Isometry3<f64> {
        &self.base_from_origin
    }

    /// The tool's start orientation in `G`.
    #[must_use]
    pub fn origin_from_start_tool(&self) -> &UnitQuaternion<f64> {
        &self.origin_from_start_tool
    }

    /// The achieved tool pose in `G` (identity at the start).
    #[must_use]
    pub fn pose(&self) -> &Isometry3<f64> {
        &self.pose
    }

    /// The commanded joint positions (rad).
    #[must_use]
    pub fn joint_positions(&self) -> &[f64] {
        self.tracker.positions().as_slice()
    }

    /// The commanded joint velocities (rad/s).
    #[must_use]
    pub fn joint_velocities(&self) -> &[f64] {
        self.tracker.velocities().as_slice()
    }

    /// The tool pose the tracker is asked for when the reference is `origin_from_reference`.
    #[must_use]
    pub fn base_from_tool_target(&self, origin_from_reference: &Isometry3<f64>) -> Isometry3<f64> {
        self.base_from_origin
            * origin_from_reference
            * Isometry3::from_parts(Translation3::identity(), self.origin_from_start_tool)
    }

    /// The tool pose `base_from_tool` expressed as a follower pose in `G`.
    #[must_use]
    pub fn origin_from_tool(&self, base_from_tool: &Isometry3<f64>) -> Isometry3<f64> {
        self.base_from_origin.inverse()
            * base_from_tool
            * Isometry3::from_parts(
                Translation3::identity(),
                self.origin_from_start_tool.inverse(),
            )
    }

    /// One tracker step toward `reference` (in `G`); on a tracker error the iiwa brakes.
    /// Returns the tracker's joint-limit and rate-limit flags and whether it braked.
    fn track(&mut self, reference: &Isometry3<f64>, dt_s: f64) -> (bool, bool, bool) {
        let target = self.base_from_tool_target(reference);
        let (command, holding) = match self.tracker.track(&target, dt_s) {
            Ok(command) => (Some(command), false),
            Err(_) => (self.tracker.brake(dt_s).ok(), true),
        };
        let flags = match command {
            Some(JointCommand {
                limits,
                speed_capped,
                ..
            }) => (
                limits.position,
                limits.velocity
                    || limits.acceleration
                    || limits.acceleration_relaxed
                    || speed_capped,
                holding,
            ),
            None => {
                // Braking fails only for an invalid time step: stop where the joints are.
                let q = self.tracker.positions().as_slice().to_vec();
                let _ = self.tracker.reset(&q);
                (false, false, true)
            }
        };
        self.pose = self.origin_from_tool(&self.tracker.tip_pose());
        flags
    }
}

/// The simulated follower, one of the [`FollowerModel`]s.
#[derive(Debug)]
#[non_exhaustive]
pub enum Follower {
    /// The first-order lag model.
    Kinematic(KinematicFollower),
    /// The KUKA LBR iiwa 14 through the kinematics crate's tracker.
    Iiwa14(Box<Iiwa14Follower>),
}

impl Follower {
    /// The follower `settings.model` names, at its start pose (the origin of `G`).
    ///
    /// # Errors
    /// [`SimError::InvalidSetting`] when `settings` do not validate, [`SimError::Follower`] if
    /// the iiwa's tracker rejects them.
    pub fn new(settings: &FollowerSettings) -> Result<Self, SimError> {
        Ok(match settings.model {
            FollowerModel::Kinematic => Self::Kinematic(KinematicFollower::new(settings.clone())?),
            FollowerModel::Iiwa14 => Self::Iiwa14(Box::new(Iiwa14Follower::new(settings)?)),
        })
    }

    /// The achieved tool pose in `G`.
    #[must_use]
    pub fn pose(&self) -> &Isometry3<f64> {
        match self {
            Self::Kinematic(f) => f.pose(),
            Self::Iiwa14(f) => f.pose(),
        }
    }

    /// The joint positions (rad) and velocities (rad/s), for a model that has joints.
    #[must_use]
    pub fn joints(&self) -> Option<(&[f64], &[f64])> {
        match self {
            Self::Kinematic(_) => None,
            Self::Iiwa14(f) => Some((f.joint_positions(), f.joint_velocities())),
        }
    }

    /// The settings in force (the model's and the off-track thresholds).
    #[must_use]
    pub fn settings(&self) -> &FollowerSettings {
        match self {
            Self::Kinematic(f) => f.settings(),
            Self::Iiwa14(f) => f.settings(),
        }
    }

    /// Where `G` sits in the robot's base frame, for a model that has a base.
    #[must_use]
    pub fn base_from_origin(&self) -> Option<&Isometry3<f64>> {
        match self {
            Self::Kinematic(_) => None,
            Self::Iiwa14(f) => Some(f.base_from_origin()),
        }
    }

    /// One control cycle toward `reference` (in `G`) over `dt_s`. Never panics: a reference the
    /// follower cannot take is reported in the status (held or braked), a reference out of
    /// reach or too fast shows as a tracking error with the limit flags.
    pub fn track(&mut self, reference: &Isometry3<f64>, dt_s: f64) -> TrackStatus {
        let (at_joint_limit, at_rate_limit, holding) = match self {
            Self::Kinematic(f) => match f.track(reference, dt_s) {
                Some(limited) => (false, limited, false),
                None => (false, false, true),
            },
            Self::Iiwa14(f) => f.track(reference, dt_s),
        };
        let pose = self.pose();
        let (position_error_m, rotation_error_rad) = if is_finite(reference) {
            (
                reference.translation.vector - pose.translation.vector,
                reference.rotation.angle_to(&pose.rotation),
            )
        } else {
            (Vector3::repeat(f64::NAN), f64::NAN)
        };
        let settings = self.settings();
        // NaN errors (a rejected reference) count as off track.
        let off_track = !(position_error_m.norm() <= settings.off_track_position_m
            && rotation_error_rad <= settings.off_track_rotation_rad);
        TrackStatus {
            position_error_m,
            rotation_error_rad,
            at_joint_limit,
            at_rate_limit,
            off_track,
            holding,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn kinematic() -> FollowerSettings {
        FollowerSettings {
            model: FollowerModel::Kinematic,
            ..FollowerSettings::default()
        }
    }

    #[test]
    fn first_order_lag_reaches_63_percent_after_one_time_constant() {
        let mut f = KinematicFollower::new(kinematic()).unwrap();
        let r = Isometry3::translation(0.01, 0.0, 0.0);
        for _ in 0..50 {
            f.track(&r, 1e-3);
        }
        let x = f.pose().translation.vector.x;
        assert!((x / 0.01 - (1.0 - (-1f64).exp())).abs() < 1e-9, "{x}");
    }

    #[test]
    fn speed_limit_binds_for_large_steps() {
        let mut f = KinematicFollower::new(kinematic()).unwrap();
        assert_eq!(
            f.track(&Isometry3::translation(1.0, 0.0, 0.0), 1e-3),
            Some(true)
        );
        assert!((f.pose().translation.vector.x - 0.5e-3).abs() < 1e-12);
    }

    #[test]
    fn iiwa_starts_at_the_origin_of_g_with_the_flange_pointing_down() {
        let s = FollowerSettings::default();
        let f = Iiwa14Follower::new(&s).unwrap();
        assert!(f.pose().translation.vector.norm() < 1e-15);
        // Independent geometry: the flange's z axis in the base frame is −z for q2 + |q4| + q6
        // = 180° with q1 = q3 = q5 = 0 (the arm's pitch joints sum to a half turn); with
        // q1 = 20° the flange lies in the vertical plane at 20° azimuth.
        let chain = kinematics::robots::iiwa14().unwrap();
        let tool = chain.tip_pose(&s.start_joints_rad).unwrap();
        assert!((tool.rotation * Vector3::z() + Vector3::z()).norm() < 1e-12);
        let p = f.base_from_origin().translation.vector;
        assert!((p.y.atan2(p.x) - 20f64.to_radians()).abs() < 1e-12);
        // G's y axis is the base's x axis (frame yaw −90°), G's z axis is up.
        let y = f.base_from_origin().rotation * Vector3::y();
        assert!((y - Vector3::x()).norm() < 1e-12);
        assert!((f.base_from_origin().rotation * Vector3::z() - Vector3::z()).norm() < 1e-12);
    }

    #[test]
    fn iiwa_reports_an_unreachable_reference_and_keeps_its_limits() {
        let s = FollowerSettings::default();
        let mut f = Follower::new(&s).unwrap();
        // 1.5 m along G's y (the base's x): beyond the 0.36 + 0.82 + 0.126 m the arm spans.
        let far = Isometry3::translation(0.0, 1.5, 0.0);
        let mut seen_off_track = false;
        let mut seen_limit = false;
        for _ in 0..3000 {
            let status = f.track(&far, 1e-3);
            seen_off_track |= status.off_track;
            seen_limit |= status.at_joint_limit || status.at_rate_limit;
            assert!(!status.holding);
        }
        assert!(seen_off_track && seen_limit);
        let chain = kinematics::robots::iiwa14().unwrap();
        let (q, _) = f.joints().unwrap();
        for (q, j) in q.iter().zip(chain.joints()) {
            assert!(
                *q >= j.limits.lower && *q <= j.limits.upper,
                "{} {q}",
                j.name
            );
        }
        // The error left is at least the distance the reference lies beyond the arm's span.
        let base = f.base_from_origin().unwrap().translation.vector;
        let reference_from_shoulder =
            (base + Vector3::new(1.5, 0.0, 0.0) - Vector3::new(0.0, 0.0, 0.36)).norm();
        let status = f.track(&far, 1e-3);
        assert!(status.position_error_m.norm() >= reference_from_shoulder - (0.82 + 0.126) - 1e-9);
    }

    #[test]
    fn a_non_finite_reference_brakes_the_iiwa_and_holds_the_lag_model() {
        for model in [FollowerModel::Iiwa14, FollowerModel::Kinematic] {
            let s = FollowerSettings {
                model,
                ..FollowerSettings::default()
            };
            let mut f = Follower::new(&s).unwrap();
            for _ in 0..100 {
                f.track(&Isometry3::translation(0.0, 0.01, 0.0), 1e-3);
            }
            let before = *f.pose();
            let bad = Isometry3::translation(f64::NAN, 0.0, 0.0);
            let status = f.track(&bad, 1e-3);
            assert!(status.holding && status.off_track, "{model:?}");
            // Braking from a few cm/s moves the tool by far less than a millimetre per cycle.
            assert!((f.pose().translation.vector - before.translation.vector).norm() < 1e-3);
            for _ in 0..500 {
                f.track(&bad, 1e-3);
            }
            if let Some((_, v)) = f.joints() {
                assert!(v.iter().all(|v| *v == 0.0), "{v:?}");
            }
        }
    }

    #[test]
    fn settings_errors_name_the_field() {
        let mut s = FollowerSettings::default();
        s.start_joints_rad[3] = 2.5;
        let m = s.validate().unwrap_err().to_string();
        assert!(
            m.contains("follower.start_joints_deg[3]") && m.contains("120"),
            "{m}"
        );
        let s = FollowerSettings {
            error_gain_per_s: 0.0,
            ..FollowerSettings::default()
        };
        assert!(
            s.validate()
                .unwrap_err()
                .to_string()
                .contains("follower.error_gain_per_s")
        );
    }
}
