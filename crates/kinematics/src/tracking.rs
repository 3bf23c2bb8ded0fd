//! Follower tracking: a stream of reference tip poses (e.g. the modal controller's follower
//! reference at 1 kHz) turned into joint commands that respect the joint limits.

use nalgebra::{DVector, Isometry3, Vector3};

use crate::chain::check_finite;
use crate::diff_ik::check_time_step;
use crate::{
    ActiveLimits, Chain, DiffIkSettings, DifferentialIk, KinematicsError, PoseError, Twist,
};

/// Settings of [`FollowerTracker`].
#[derive(Debug, Clone, PartialEq)]
pub struct TrackerSettings {
    /// The differential IK (weights, damping, posture, velocity and acceleration scales).
    /// Default: [`DiffIkSettings::default`].
    pub ik: DiffIkSettings,
    /// Feedback gain on the pose error (1/s): the commanded twist is the reference's own
    /// velocity plus `gain · error`. Capped at `1/dt` per step. Default 100 (a 10 ms time
    /// constant at 1 kHz).
    pub error_gain_per_s: f64,
    /// Largest commanded linear tip speed (m/s); a faster twist is scaled down, direction kept,
    /// and the step flagged. Default 0.5 (a conservative cap; set it to the controller's own
    /// velocity limit). Infinity: no cap.
    pub max_linear_speed_m_per_s: f64,
    /// Largest commanded angular tip speed (rad/s), handled like the linear one. Default 1.0.
    pub max_angular_speed_rad_per_s: f64,
    /// Longest accepted time step (s); a longer one means stale data and is rejected.
    /// Default 0.02 (20 missed ticks at 1 kHz).
    pub max_dt_s: f64,
}

impl Default for TrackerSettings {
    fn default() -> Self {
        Self {
            ik: DiffIkSettings::default(),
            error_gain_per_s: 100.0,
            max_linear_speed_m_per_s: 0.5,
            max_angular_speed_rad_per_s: 1.0,
            max_dt_s: 0.02,
        }
    }
}

/// One joint command of the follower.
#[derive(Debug, Clone, PartialEq)]
pub struct JointCommand {
    /// Commanded joint positions (rad or m), within the joint limits.
    pub positions: DVector<f64>,
    /// Commanded joint velocities (rad/s or m/s), within the velocity limits (and, unless
    /// `limits.acceleration_relaxed`, consistent with the acceleration limits).
    pub velocities: DVector<f64>,
    /// Position error between the reference and the commanded tip pose after this step (m);
    /// 0 for [`FollowerTracker::brake`] commands, which have no reference.
    pub position_error_m: f64,
    /// Rotation error between the reference and the commanded tip pose after this step (rad);
    /// 0 for brake commands.
    pub rotation_error_rad: f64,
    /// Which joint limits shaped this step.
    pub limits: ActiveLimits,
    /// Whether the Cartesian speed caps scaled the commanded twist down.
    pub speed_capped: bool,
    /// Damping used near a singularity (0 away from singularities).
    pub damping: f64,
}

/// Turns reference tip poses into joint commands, one differential IK step per call.
///
/// The tracker integrates its own commanded joint state (positions and velocities), so that the
/// acceleration limits hold between successive commands; [`FollowerTracker::reset`] re-aligns it
/// with the measured robot. An error leaves the state untouched: the caller keeps sending the
/// last command (or calls [`FollowerTracker::brake`]).
#[derive(Debug)]
pub struct FollowerTracker {
    ik: DifferentialIk,
    settings: TrackerSettings,
    positions: DVector<f64>,
    velocities: DVector<f64>,
    previous_reference: Option<Isometry3<f64>>,
}

impl FollowerTracker {
    /// A tracker for `chain` starting at rest at `initial_positions` (within the limits).
    ///
    /// # Errors
    /// [`KinematicsError::InvalidSetting`] for settings out of range,
    /// [`KinematicsError::MissingLimit`] for a joint without velocity or acceleration limits
    /// (tracking needs both: use [`Chain::set_acceleration_limits`]), and the errors of
    /// [`Chain::check_within_limits`] for the initial positions.
    pub fn new(
        chain: Chain,
        settings: TrackerSettings,
        initial_positions: &[f64],
    ) -> Result<Self, KinematicsError> {
        for (field, value) in [
            ("error_gain_per_s", settings.error_gain_per_s),
            ("max_dt_s", settings.max_dt_s),
        ] {
            if !(value.is_finite() && value > 0.0) {
                return Err(KinematicsError::InvalidSetting {
                    field,
                    value,
                    allowed: "a finite number > 0",
                });
            }
        }
        for (field, value) in [
            (
                "max_linear_speed_m_per_s",
                settings.max_linear_speed_m_per_s,
            ),
            (
                "max_angular_speed_rad_per_s",
                settings.max_angular_speed_rad_per_s,
            ),
        ] {
            if value.is_nan() || value <= 0.0 {
                return Err(KinematicsError::InvalidSetting {
                    field,
                    value,
                    allowed: "> 0 (infinity: no cap)",
                });
            }
        }
        if let Some(joint) = chain
            .joints()
            .iter()
            .find(|j| !j.limits.acceleration.is_finite())
        {
            return Err(KinematicsError::MissingLimit {
                joint: joint.name.clone(),
                field: "acceleration",
                operation: "follower tracking",
            });
        }
        chain.check_within_limits(initial_positions, 0.0)?;
        let n = chain.dof();
        let ik = DifferentialIk::new(chain, &settings.ik)?;
        Ok(Self {
            ik,
            settings,
            positions: DVector::from_column_slice(initial_positions),
            velocities: DVector::zeros(n),
            previous_reference: None,
        })
    }

    /// The chain being tracked.
    #[must_use]
    pub fn chain(&self) -> &Chain {
        self.ik.chain()
    }

    /// The settings in force.
    #[must_use]
    pub fn settings(&self) -> &TrackerSettings {
        &self.settings
    }

    /// The last commanded joint positions.
    #[must_use]
    pub fn positions(&self) -> &DVector<f64> {
        &self.positions
    }

    /// The last commanded joint velocities.
    #[must_use]
    pub fn velocities(&self) -> &DVector<f64> {
        &self.velocities
    }

    /// The tip pose of the last commanded positions (`base_from_tip`).
    #[must_use]
    pub fn tip_pose(&self) -> Isometry3<f64> {
        self.ik
            .chain()
            .tip_pose_unchecked(self.positions.as_slice())
    }

    /// Re-aligns the tracker with measured joint positions, at rest, forgetting the reference
    /// history (the next reference gets no feed-forward).
    ///
    /// # Errors
    /// The errors of [`Chain::check_within_limits`]; the state is unchanged then.
    pub fn reset(&mut self, positions: &[f64]) -> Result<(), KinematicsError> {
        self.ik.chain().check_within_limits(positions, 0.0)?;
        self.positions.copy_from_slice(positions);
        self.velocities.fill(0.0);
        self.previous_reference = None;
        Ok(())
    }

    /// One control step: the joint command that moves the tip towards `base_from_reference`
    /// (the reference tip pose in the chain's base frame) over `dt_s` seconds.
    ///
    /// The commanded twist is the reference's velocity (from the previous reference) plus
    /// `error_gain_per_s` times the pose error against the previous reference (the one the
    /// feed-forward starts from), capped at the Cartesian speed limits; the QP
    /// turns it into joint velocities within the position, velocity and acceleration limits.
    ///
    /// # Errors
    /// [`KinematicsError::NonFinite`] for a reference with NaN or infinities,
    /// [`KinematicsError::InvalidTimeStep`] for a time step outside `(0, max_dt_s]`, and
    /// [`KinematicsError::Solver`] if the QP fails. The state is unchanged on error.
    pub fn track(
        &mut self,
        base_from_reference: &Isometry3<f64>,
        dt_s: f64,
    ) -> Result<JointCommand, KinematicsError> {
        check_finite(
            "reference pose",
            base_from_reference.to_homogeneous().as_slice(),
        )?;
        check_time_step(dt_s, self.settings.max_dt_s)?;
        let current = self.tip_pose();
        // The feed-forward carries the tool from the previous reference to this one, so the
        // feedback corrects against the previous reference (both terms at the start of the
        // step). Correcting against the new one would count the step twice and make the tool
        // lead the reference by one step in steady state.
        let error = PoseError::between(
            &current,
            self.previous_reference
                .as_ref()
                .unwrap_or(base_from_reference),
        );
        let feed_forward = match &self.previous_reference {
            Some(previous) => {
                let delta = PoseError::between(previous, base_from_reference);
                (delta.linear_m / dt_s, delta.angular_rad / dt_s)
            }
            None => (Vector3::zeros(), Vector3::zeros()),
        };
        let gain = self.settings.error_gain_per_s.min(1.0 / dt_s);
        let mut linear = feed_forward.0 + error.linear_m * gain;
        let mut angular = feed_forward.1 + error.angular_rad * gain;
        let mut speed_capped = false;
        let linear_speed = linear.norm();
        if linear_speed > self.settings.max_linear_speed_m_per_s {
            linear *= self.settings.max_linear_speed_m_per_s / linear_speed;
            speed_capped = true;
        }
        let angular_speed = angular.norm();
        if angular_speed > self.settings.max_angular_speed_rad_per_s {
            angular *= self.settings.max_angular_speed_rad_per_s / angular_speed;
            speed_capped = true;
        }
        let twist = Twist {
            linear_m_per_s: linear,
            angular_rad_per_s: angular,
        };
        let step = self.ik.step(
            self.positions.as_slice(),
            self.velocities.as_slice(),
            &twist,
            dt_s,
        )?;
        self.positions.copy_from(&step.positions);
        self.velocities.copy_from(&step.velocities);
        self.previous_reference = Some(*base_from_reference);
        let after = PoseError::between(&self.tip_pose(), base_from_reference);
        Ok(JointCommand {
            positions: step.positions,
            velocities: step.velocities,
            position_error_m: after.position_m(),
            rotation_error_rad: after.rotation_rad(),
            limits: step.active_limits,
            speed_capped,
            damping: step.damping,
        })
    }

    /// One step of braking: every joint slows towards rest at its acceleration limit, for use
    /// when the reference stream stops or goes bad. Forgets the reference history.
    ///
    /// # Errors
    /// [`KinematicsError::InvalidTimeStep`] for a time step outside `(0, max_dt_s]`.
    pub fn brake(&mut self, dt_s: f64) -> Result<JointCommand, KinematicsError> {
        check_time_step(dt_s, self.settings.max_dt_s)?;
        let chain = self.ik.chain();
        let accelerations = self.ik.acceleration_limits();
        for (i, joint) in chain.joints().iter().enumerate() {
            let v = self.velocities[i];
            let dv = accelerations[i] * dt_s;
            let slowed = if v > 0.0 {
                (v - dv).max(0.0)
            } else {
                (v + dv).min(0.0)
            };
            let q =
                (self.positions[i] + slowed * dt_s).clamp(joint.limits.lower, joint.limits.upper);
            self.velocities[i] = (q - self.positions[i]) / dt_s;
            self.positions[i] = q;
        }
        self.previous_reference = None;
        Ok(JointCommand {
            positions: self.positions.clone(),
            velocities: self.velocities.clone(),
            position_error_m: 0.0,
            rotation_error_rad: 0.0,
            limits: ActiveLimits {
                acceleration: self.velocities.iter().any(|v| *v != 0.0),
                ..ActiveLimits::default()
            },
            speed_capped: false,
            damping: 0.0,
        })
    }
}
