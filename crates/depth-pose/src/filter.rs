//! The One Euro filter (Casiez, Roussel & Vogel, CHI 2012) for 3D keypoints.
//!
//! A first-order low-pass filter whose cutoff rises with speed:
//! `f_c = min_cutoff_hz + beta_per_m * |v̂|`, with `v̂` the speed, itself low-passed at
//! `derivative_cutoff_hz`. The smoothing factor for a step of `Δt` is
//! `α = 1 / (1 + τ/Δt)`, `τ = 1 / (2π f_c)`.
//!
//! **Lag.** For a point moving at a constant speed `v`, the filtered point trails the true one
//! by exactly `τ = 1 / (2π (min_cutoff_hz + beta_per_m · v))` seconds once the derivative
//! filter has settled ([`OneEuroSettings::steady_lag_s`]; tested by simulation). With the
//! defaults: 106 ms at rest, 71 ms at 0.3 m/s, 40 ms at 1 m/s.
//!
//! This module filters 3D points (metres): the speed is the norm of the velocity vector,
//! and one smoothing factor applies to all three coordinates, so a straight motion stays
//! straight.
//!
//! **Outlier gate.** Before a sample reaches the filter, its distance from the camera (the
//! norm of the point, camera frame) is compared with the last accepted sample's: a sample that
//! comes nearer by more than `gate_approach_m + gate_speed_m_per_s · Δt` (`Δt` since the last
//! accepted sample) is held out, and the filter's last output is returned instead. A hand or
//! forearm passing before a hip's or the head's depth patch brings the keypoint 0.2–0.4 m
//! nearer in one frame (the placement sweep's gross errors), which the One Euro filter's cutoff,
//! rising with the jump's speed, would pass through; the body's own joints do not come nearer
//! that fast (with the defaults, 0.1 m + 1.5 m/s: 0.15 m in one frame at 30 frames/s, 4.5 m/s).
//! Only jumps toward the camera are gated (an occluder is always in front). A sample held out
//! for longer than `gate_hold_s` is taken as the new position: the filter restarts from it, so
//! a real fast approach (a hand thrust at the camera) is followed after at most that delay, and
//! a keypoint is never held on stale data longer than that.

use nalgebra::{Point3, Vector3};
use serde::{Deserialize, Serialize};

use crate::error::{DepthPoseError, check_setting};

/// One Euro settings for points in metres.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct OneEuroSettings {
    /// Cutoff at rest, Hz. Default 1.5 (jitter of a resting keypoint falls by about 2.7× at 30 frames/s).
    pub min_cutoff_hz: f64,
    /// Cutoff increase per metre per second of speed, Hz·s/m. Default 2.5.
    pub beta_per_m: f64,
    /// Cutoff of the speed estimate, Hz. Default 1.0 (the paper's value).
    pub derivative_cutoff_hz: f64,
    /// A gap longer than this between two samples restarts the filter from the new sample
    /// (no stale state is blended in), seconds. Default 0.5.
    pub max_gap_s: f64,
    /// Outlier gate: a sample nearer the camera than the last accepted one by more than
    /// `gate_approach_m + gate_speed_m_per_s · Δt` is held out, metres. Default 0.1;
    /// `f64::INFINITY` is not allowed, 10 m disables the gate in effect.
    pub gate_approach_m: f64,
    /// Outlier gate: the fastest approach toward the camera followed without delay, m/s.
    /// Default 1.5.
    pub gate_speed_m_per_s: f64,
    /// Outlier gate: a sample held out this long after the last accepted one is taken as the
    /// new position (the filter restarts from it), seconds. Default 0.25.
    pub gate_hold_s: f64,
}

impl Default for OneEuroSettings {
    fn default() -> Self {
        Self {
            min_cutoff_hz: 1.5,
            beta_per_m: 2.5,
            derivative_cutoff_hz: 1.0,
            max_gap_s: 0.5,
            gate_approach_m: 0.1,
            gate_speed_m_per_s: 1.5,
            gate_hold_s: 0.25,
        }
    }
}

impl OneEuroSettings {
    /// Checks the settings.
    ///
    /// # Errors
    /// [`DepthPoseError::InvalidSetting`] naming the field.
    pub fn validate(&self) -> Result<(), DepthPoseError> {
        check_setting(
            "filter.min_cutoff_hz",
            self.min_cutoff_hz,
            1e-3,
            1e3,
            "[0.001, 1000] Hz",
        )?;
        check_setting(
            "filter.beta_per_m",
            self.beta_per_m,
            0.0,
            1e4,
            "[0, 10000] Hz s/m",
        )?;
        check_setting(
            "filter.derivative_cutoff_hz",
            self.derivative_cutoff_hz,
            1e-3,
            1e3,
            "[0.001, 1000] Hz",
        )?;
        check_setting(
            "filter.max_gap_s",
            self.max_gap_s,
            1e-4,
            60.0,
            "[0.0001, 60] s",
        )?;
        check_setting(
            "filter.gate_approach_m",
            self.gate_approach_m,
            0.0,
            10.0,
            "[0, 10] m",
        )?;
        check_setting(
            "filter.gate_speed_m_per_s",
            self.gate_speed_m_per_s,
            0.0,
            100.0,
            "[0, 100] m/s",
        )?;
        check_setting(
            "filter.gate_hold_s",
            self.gate_hold_s,
            0.0,
            60.0,
            "[0, 60] s",
        )?;
        Ok(())
    }

    /// The steady-state lag (seconds) for a point moving at a constant `speed_m_per_s`.
    #[must_use]
    pub fn steady_lag_s(&self, speed_m_per_s: f64) -> f64 {
        1.0 / (2.0
            * std::f64::consts::PI
            * (self.min_cutoff_hz + self.beta_per_m * speed_m_per_s.abs()))
    }
}

fn alpha(dt_s: f64, cutoff_hz: f64) -> f64 {
    let tau = 1.0 / (2.0 * std::f64::consts::PI * cutoff_hz);
    1.0 / (1.0 + tau / dt_s)
}

#[derive(Debug, Clone, Copy, PartialEq)]
struct State {
    t_s: f64,
    raw: Point3<f64>,
    filtered: Point3<f64>,
    velocity: Vector3<f64>,
}

/// A One Euro filter for one 3D point. No allocation.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PointFilter {
    settings: OneEuroSettings,
    state: Option<State>,
}

impl PointFilter {
    /// A filter with no history.
    #[must_use]
    pub fn new(settings: OneEuroSettings) -> Self {
        Self {
            settings,
            state: None,
        }
    }

    /// Forgets the history (the next sample passes through unchanged).
    pub fn reset(&mut self) {
        self.state = None;
    }

    /// Whether the outlier gate holds `x` out: nearer the camera than the last accepted
    /// sample by more than the body allows in the time since, within `gate_hold_s` of it.
    fn gated(&self, t_s: f64, x: &Point3<f64>) -> bool {
        let g = &self.settings;
        match self.state {
            Some(s) if t_s > s.t_s && t_s - s.t_s <= g.gate_hold_s.min(g.max_gap_s) => {
                let dt = t_s - s.t_s;
                s.raw.coords.norm() - x.coords.norm()
                    > g.gate_approach_m + g.gate_speed_m_per_s * dt
            }
            _ => false,
        }
    }

    /// Filters a sample taken at `t_s`. The first sample, a sample after a gap longer than
    /// `max_gap_s`, and a sample whose time does not advance restart the filter and pass
    /// through unchanged. A sample the outlier gate holds out (see the module's doc) returns
    /// the last output and leaves the filter as it was; one held out past `gate_hold_s`
    /// restarts the filter.
    pub fn filter(&mut self, t_s: f64, x: Point3<f64>) -> Point3<f64> {
        if self.gated(t_s, &x) {
            if let Some(s) = self.state {
                return s.filtered;
            }
        }
        let restart = self.state.is_some_and(|s| {
            s.raw.coords.norm() - x.coords.norm()
                > self.settings.gate_approach_m + self.settings.gate_speed_m_per_s * (t_s - s.t_s)
        });
        let next = match self.state {
            Some(_) if restart => State {
                t_s,
                raw: x,
                filtered: x,
                velocity: Vector3::zeros(),
            },
            Some(s) if t_s > s.t_s && t_s - s.t_s <= self.settings.max_gap_s => {
                let dt = t_s - s.t_s;
                let raw_velocity = (x - s.raw) / dt;
                let a_d = alpha(dt, self.settings.derivative_cutoff_hz);
                let velocity = s.velocity + a_d * (raw_velocity - s.velocity);
                let cutoff =
                    self.settings.min_cutoff_hz + self.settings.beta_per_m * velocity.norm();
                let a = alpha(dt, cutoff);
                let filtered = s.filtered + a * (x - s.filtered);
                State {
                    t_s,
                    raw: x,
                    filtered,
                    velocity,
                }
            }
            _ => State {
                t_s,
                raw: x,
                filtered: x,
                velocity: Vector3::zeros(),
            },
        };
        self.state = Some(next);
        next.filtered
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn steady_lag_matches_the_formula_in_simulation() {
        let settings = OneEuroSettings::default();
        for speed in [0.0_f64, 0.1, 0.3, 1.0] {
            // The lag at rest is measured on a very slow ramp.
            let v = speed.max(1e-3);
            let mut f = PointFilter::new(settings);
            let dt = 1.0 / 30.0;
            let mut last = (0.0, 0.0);
            for i in 0..300 {
                let t = f64::from(i) * dt;
                let y = f.filter(t, Point3::new(v * t, 0.0, 0.0));
                last = (t, y.x);
            }
            let measured_lag = last.0 - last.1 / v;
            let predicted = settings.steady_lag_s(v);
            assert!(
                (measured_lag - predicted).abs() < 0.01 * predicted,
                "v {v}: {measured_lag} vs {predicted}"
            );
        }
        assert!((settings.steady_lag_s(0.0) - 0.1061).abs() < 1e-3);
        assert!((settings.steady_lag_s(0.3) - 0.0707).abs() < 1e-3);
        assert!((settings.steady_lag_s(1.0) - 0.0398).abs() < 1e-3);
    }

    #[test]
    fn jitter_at_rest_is_reduced() {
        let mut f = PointFilter::new(OneEuroSettings::default());
        let mut raw_sq = 0.0;
        let mut out_sq = 0.0;
        for i in 0..3000_u32 {
            // Deterministic zero-mean jitter of +-3 mm.
            let e = 0.003
                * if (i * 7919) % 3 == 0 {
                    1.0
                } else if (i * 7919) % 3 == 1 {
                    -1.0
                } else {
                    0.0
                };
            let y = f.filter(f64::from(i) / 30.0, Point3::new(1.0 + e, 0.0, 0.0));
            if i > 100 {
                raw_sq += e * e;
                out_sq += (y.x - 1.0).powi(2);
            }
        }
        assert!(out_sq < raw_sq / 4.0, "{out_sq} vs {raw_sq}");
    }

    #[test]
    fn gaps_and_time_going_back_restart_the_filter() {
        let mut f = PointFilter::new(OneEuroSettings::default());
        f.filter(0.0, Point3::new(0.0, 0.0, 0.0));
        f.filter(0.033, Point3::new(0.0, 0.0, 0.0));
        let after_gap = f.filter(2.0, Point3::new(1.0, 2.0, 3.0));
        assert_eq!(after_gap, Point3::new(1.0, 2.0, 3.0));
        let back = f.filter(1.0, Point3::new(5.0, 5.0, 5.0));
        assert_eq!(back, Point3::new(5.0, 5.0, 5.0));
        let nan_time = f.filter(f64::NAN, Point3::new(6.0, 5.0, 5.0));
        assert_eq!(nan_time, Point3::new(6.0, 5.0, 5.0));
    }

    fn unit(x: f64, y: f64, z: f64) -> Vector3<f64> {
        let v = Vector3::new(x, y, z);
        v / v.norm()
    }

    /// The gate disabled in effect (10 m of approach in any frame passes).
    fn ungated() -> OneEuroSettings {
        OneEuroSettings {
            gate_approach_m: 10.0,
            ..OneEuroSettings::default()
        }
    }

    /// A hip 2 m along a ray with 2 mm of zero-mean jitter; in frames 4, 5 and 9 of 15 a
    /// hand before its depth patch brings it 0.3 m nearer along the same ray.
    fn hip_with_a_hand(i: u32) -> Point3<f64> {
        let dir = unit(0.2, -0.1, 1.0);
        let jitter = 0.002 * [1.0, -1.0, 0.0][(i * 7919 % 3) as usize];
        let range = if [4, 5, 9].contains(&i) { 1.7 } else { 2.0 } + jitter;
        Point3::from(dir * range)
    }

    #[test]
    fn a_hand_passing_before_the_patch_is_held_out() {
        let truth = Point3::from(unit(0.2, -0.1, 1.0) * 2.0);
        let run = |settings: OneEuroSettings| {
            let mut f = PointFilter::new(settings);
            (0..15_u32)
                .map(|i| (f.filter(f64::from(i) / 30.0, hip_with_a_hand(i)) - truth).norm())
                .fold(0.0_f64, f64::max)
        };
        let gated = run(OneEuroSettings::default());
        let ungated = run(ungated());
        assert!(gated < 0.003, "gated worst error {gated} m");
        // Without the gate the filter passes much of the jump (its cutoff rises with it).
        assert!(ungated > 0.05, "ungated worst error {ungated} m");
    }

    #[test]
    fn a_fast_real_approach_and_any_retreat_pass_the_gate_unchanged() {
        // 1.4 m/s toward the camera, then 3 m/s away: the gate never acts.
        let dir = unit(-0.1, 0.3, 1.0);
        let path = |i: u32| {
            let t = f64::from(i) / 30.0;
            let range = if i < 20 {
                3.0 - 1.4 * t
            } else {
                3.0 - 1.4 * 20.0 / 30.0 + 3.0 * (t - 20.0 / 30.0)
            };
            Point3::from(dir * range)
        };
        let mut a = PointFilter::new(OneEuroSettings::default());
        let mut b = PointFilter::new(ungated());
        for i in 0..40_u32 {
            let t = f64::from(i) / 30.0;
            assert_eq!(a.filter(t, path(i)), b.filter(t, path(i)), "frame {i}");
        }
        // A retreat of 1 m in one frame (a hand leaving the patch) is not held out.
        let mut f = PointFilter::new(OneEuroSettings::default());
        f.filter(0.0, Point3::new(0.0, 0.0, 1.0));
        let y = f.filter(1.0 / 30.0, Point3::new(0.0, 0.0, 2.0));
        assert!(y.z > 1.1, "{y}");
    }

    #[test]
    fn a_jump_held_out_past_the_hold_time_becomes_the_new_position() {
        let s = OneEuroSettings::default();
        let mut f = PointFilter::new(s);
        let far = Point3::new(0.0, 0.0, 2.0);
        let near = Point3::new(0.0, 0.0, 1.4);
        f.filter(0.0, far);
        let mut first_new = None;
        for i in 1..30_u32 {
            let t = f64::from(i) / 30.0;
            let y = f.filter(t, near);
            if y == near && first_new.is_none() {
                first_new = Some(t);
            }
            if t <= s.gate_hold_s {
                assert_eq!(y, far, "held at {t} s");
            }
        }
        let t = first_new.expect("the jump is never taken");
        // The first frame after the hold time (0.25 s) restarts the filter from the sample.
        assert!((t - 8.0 / 30.0).abs() < 1e-9, "taken at {t} s");
    }

    #[test]
    fn the_gate_settings_are_checked() {
        for bad in [
            OneEuroSettings {
                gate_approach_m: -0.1,
                ..OneEuroSettings::default()
            },
            OneEuroSettings {
                gate_speed_m_per_s: f64::NAN,
                ..OneEuroSettings::default()
            },
            OneEuroSettings {
                gate_hold_s: 61.0,
                ..OneEuroSettings::default()
            },
        ] {
            let err = bad.validate().unwrap_err().to_string();
            assert!(err.contains("filter.gate_"), "{err}");
        }
        OneEuroSettings::default().validate().unwrap();
    }
}
