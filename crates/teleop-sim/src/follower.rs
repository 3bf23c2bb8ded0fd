//! The follower: a kinematic model of a robot behind an impedance controller that tracks the
//! reference pose with a first-order lag and speed limits.
//!
//! The thesis's KUKA iiwa ran an impedance controller on the reference pose; at the speeds of the
//! validation task its tracking is well described by a first-order lag. Positions are in the
//! follower's global frame, whose origin is the follower's start pose.

use nalgebra::{Isometry3, Point3, UnitQuaternion, Vector3};

use crate::error::{SimError, check_positive};

/// Tracking dynamics of the kinematic follower.
#[derive(Debug, Clone, PartialEq)]
pub struct FollowerSettings {
    /// Time constant of the position and orientation lag. Default 0.05 s.
    pub time_constant_s: f64,
    /// Largest translational speed. Default 0.5 m/s.
    pub max_speed_m_per_s: f64,
    /// Largest angular speed. Default 2 rad/s.
    pub max_angular_speed_rad_per_s: f64,
}

impl Default for FollowerSettings {
    fn default() -> Self {
        Self {
            time_constant_s: 0.05,
            max_speed_m_per_s: 0.5,
            max_angular_speed_rad_per_s: 2.0,
        }
    }
}

impl FollowerSettings {
    /// Checks every field.
    ///
    /// # Errors
    /// [`SimError::InvalidSetting`] naming the bad field.
    pub fn validate(&self) -> Result<(), SimError> {
        check_positive("follower.time_constant_s", self.time_constant_s, 10.0)?;
        check_positive("follower.max_speed_m_per_s", self.max_speed_m_per_s, 10.0)?;
        check_positive(
            "follower.max_angular_speed_rad_per_s",
            self.max_angular_speed_rad_per_s,
            50.0,
        )
    }
}

/// The kinematic follower.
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

    /// Moves toward `reference` for `dt_s`. Non-finite references are ignored (the follower holds).
    pub fn track(&mut self, reference: &Isometry3<f64>, dt_s: f64) {
        let finite = reference.translation.vector.iter().all(|c| c.is_finite())
            && reference.rotation.coords.iter().all(|c| c.is_finite());
        if !finite || !dt_s.is_finite() || dt_s <= 0.0 {
            return;
        }
        let alpha = 1.0 - (-dt_s / self.settings.time_constant_s).exp();
        let p: Point3<f64> = self.pose.translation.vector.into();
        let target: Point3<f64> = reference.translation.vector.into();
        let mut step = (target - p) * alpha;
        let max_step = self.settings.max_speed_m_per_s * dt_s;
        if step.norm() > max_step {
            step *= max_step / step.norm();
        }
        let delta: UnitQuaternion<f64> = reference.rotation * self.pose.rotation.inverse();
        let mut rot: Vector3<f64> = delta.scaled_axis() * alpha;
        let max_rot = self.settings.max_angular_speed_rad_per_s * dt_s;
        if rot.norm() > max_rot {
            rot *= max_rot / rot.norm();
        }
        self.pose.translation.vector += step;
        self.pose.rotation = UnitQuaternion::from_scaled_axis(rot) * self.pose.rotation;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn first_order_lag_reaches_63_percent_after_one_time_constant() {
        let mut f = KinematicFollower::new(FollowerSettings::default()).unwrap();
        let r = Isometry3::translation(0.01, 0.0, 0.0);
        for _ in 0..50 {
            f.track(&r, 1e-3);
        }
        let x = f.pose().translation.vector.x;
        assert!((x / 0.01 - (1.0 - (-1f64).exp())).abs() < 1e-9, "{x}");
    }

    #[test]
    fn speed_limit_binds_for_large_steps() {
        let mut f = KinematicFollower::new(FollowerSettings::default()).unwrap();
        f.track(&Isometry3::translation(1.0, 0.0, 0.0), 1e-3);
        assert!((f.pose().translation.vector.x - 0.5e-3).abs() < 1e-12);
    }
}
