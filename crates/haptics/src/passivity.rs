//! Time-domain passivity observer and controller (Hannaford & Ryu 2002, IEEE T-RA 18(1), doi
//! 10.1109/70.988969) for one mechanical port of the guidance field.
//!
//! The observer sums the energy the operator puts into the virtual environment,
//! `W(n) = Σ −f(k)·v(k) T` (with `f` the effort the device applies to the hand and `v` the
//! hand's flow), and subtracts the energy the environment stores now, `U(n)` (the saturated
//! spring's potential), as Sai2's `BilateralPassivityController` does. `W − U < 0` means the
//! environment has given out more than it received: it was active (a moving EW anchor, the
//! zero-order hold of a sampled spring, the slew limiter's lag). The controller then adds a
//! variable damper `α = −(W − U) / (T |v|²)` that dissipates exactly the deficit, with two guards
//! the published implementations lack or add ad hoc:
//!
//! - `|v|²` is floored at `min_speed²`, so a resting handle never divides by zero, and
//! - `α` is capped (`max_damping`), because real hardware buzzes under large virtual damping
//!   (Sai2 caps at 30 N·s/m and 0.04 N·m·s/rad; CHAI3D's sigma.7 table allows 30 N·s/m).

use nalgebra::Vector3;

use crate::error::{HapticsError, positive};

/// Settings of the passivity observer/controller, for both ports.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(
    feature = "serde",
    derive(serde::Serialize, serde::Deserialize),
    serde(default, deny_unknown_fields)
)]
pub struct PassivitySettings {
    /// Cap on the injected translational damping α. Default 30 N·s/m: the sigma.7's maximum
    /// linear damping in CHAI3D's device table and Sai2's `_max_alpha_force`.
    pub max_damping_n_s_per_m: f64,
    /// Cap on the injected rotational damping. Default 0.04 N·m·s/rad: Sai2's
    /// `_max_alpha_moment`, below CHAI3D's 0.07 N·m·s/rad for the sigma.7.
    pub max_rotational_damping_n_m_s_per_rad: f64,
    /// Floor on the handle speed in the division `α = −E / (T |v|²)`. Default 1e-3 m/s
    /// (Sai2 floors `|v|²` at 1e-6).
    pub min_speed_m_per_s: f64,
    /// Floor on the handle's rotation rate in the rotational division. Default 1e-3 rad/s.
    pub min_rotation_rate_rad_per_s: f64,
}

impl Default for PassivitySettings {
    fn default() -> Self {
        Self {
            max_damping_n_s_per_m: 30.0,
            max_rotational_damping_n_m_s_per_rad: 0.04,
            min_speed_m_per_s: 1e-3,
            min_rotation_rate_rad_per_s: 1e-3,
        }
    }
}

impl PassivitySettings {
    /// Checks every field.
    ///
    /// # Errors
    ///
    /// [`HapticsError::InvalidSetting`] naming the first field that is not a finite number `> 0`.
    pub fn validate(&self) -> Result<(), HapticsError> {
        positive(
            "passivity.max_damping_n_s_per_m",
            self.max_damping_n_s_per_m,
        )?;
        positive(
            "passivity.max_rotational_damping_n_m_s_per_rad",
            self.max_rotational_damping_n_m_s_per_rad,
        )?;
        positive("passivity.min_speed_m_per_s", self.min_speed_m_per_s)?;
        positive(
            "passivity.min_rotation_rate_rad_per_s",
            self.min_rotation_rate_rad_per_s,
        )
    }
}

/// The observer state of one port (translation or rotation).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct PassivityPort {
    /// `W`: energy put into the environment by the operator since the last reset, J.
    work_in_j: f64,
    /// Whether `work_in_j` has been anchored to the stored energy after a reset.
    anchored: bool,
}

impl PassivityPort {
    /// A port with no history; the first call anchors it to the energy stored at that moment.
    #[must_use]
    pub fn new() -> Self {
        Self::default()
    }

    /// Forgets the history (after a fault or a reset of the controller).
    pub fn reset(&mut self) {
        *self = Self::default();
    }

    /// The damping `α` (≥ 0, ≤ `max_damping`) that would make the port passive if the nominal
    /// `effort` were applied now against `flow`, given the energy `stored_j` in the environment.
    ///
    /// Guarded: `|flow|²` is floored at `min_flow²`, so `α` is finite for any finite input.
    #[must_use]
    pub fn damping(
        &mut self,
        effort: &Vector3<f64>,
        flow: &Vector3<f64>,
        stored_j: f64,
        dt_s: f64,
        max_damping: f64,
        min_flow: f64,
    ) -> f64 {
        if !self.anchored {
            // Start from "passive so far": whatever is stored now was put there before we watched.
            self.work_in_j = stored_j;
            self.anchored = true;
        }
        let candidate = self.work_in_j - effort.dot(flow) * dt_s - stored_j;
        if candidate >= 0.0 {
            return 0.0;
        }
        let flow_sq = flow.norm_squared().max(min_flow * min_flow);
        let alpha = -candidate / (dt_s * flow_sq);
        if alpha.is_finite() {
            alpha.min(max_damping)
        } else {
            max_damping
        }
    }

    /// Books the effort actually applied this step.
    pub fn commit(&mut self, applied_effort: &Vector3<f64>, flow: &Vector3<f64>, dt_s: f64) {
        let power_in = -applied_effort.dot(flow);
        if power_in.is_finite() {
            self.work_in_j += power_in * dt_s;
        }
    }

    /// The observed energy `W − U` (J) for the stored energy `stored_j`: negative means the
    /// environment has been active.
    #[must_use]
    pub fn observed_energy_j(&self, stored_j: f64) -> f64 {
        if self.anchored {
            self.work_in_j - stored_j
        } else {
            0.0
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn resting_handle_does_not_divide_by_zero() {
        let mut port = PassivityPort::new();
        let _ = port.damping(&Vector3::zeros(), &Vector3::zeros(), 0.0, 1e-3, 30.0, 1e-3);
        // The anchor moved into the hand: 0.1 J appeared with the hand at rest.
        let alpha = port.damping(
            &Vector3::new(1.0, 0.0, 0.0),
            &Vector3::zeros(),
            0.1,
            1e-3,
            30.0,
            1e-3,
        );
        assert!(alpha.is_finite());
        assert!(
            (alpha - 30.0).abs() < 1e-12,
            "capped, not infinite: {alpha}"
        );
    }

    #[test]
    fn damping_dissipates_exactly_the_deficit_when_not_capped() {
        let mut port = PassivityPort::new();
        let dt = 1e-3;
        let _ = port.damping(&Vector3::zeros(), &Vector3::zeros(), 0.0, dt, 1e9, 1e-3);
        let v = Vector3::new(0.1, 0.0, 0.0);
        // The environment pushes along the motion (active): f·v > 0.
        let f = Vector3::new(2.0, 0.0, 0.0);
        let alpha = port.damping(&f, &v, 0.0, dt, 1e9, 1e-3);
        let applied = f - v * alpha;
        port.commit(&applied, &v, dt);
        assert!(port.observed_energy_j(0.0).abs() < 1e-15);
    }
}
