//! The safety layer shared by every controller: the sample watchdog and NaN guard, and the
//! follower-reference limiter.

use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};

use crate::settings::{MotionLimits, WatchdogSettings};
use crate::so3;
use crate::{Fault, LeaderSample, LimitFlags};

/// What the watchdog made of this cycle's input.
#[derive(Debug, Clone, Copy)]
pub(crate) enum Admission {
    /// A sample with a later timestamp than any before.
    Fresh(LeaderSample),
    /// The previous sample again (same timestamp, or no sample), within the staleness window.
    Repeat(LeaderSample),
    /// Hold: the reason.
    Rejected(Fault),
}

/// The watchdog: freshness, timestamp order, finiteness, unit rotation, time step.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Watchdog {
    settings: WatchdogSettings,
    /// Controller time: the sum of accepted `dt_s`.
    clock_s: f64,
    /// Controller time of the last fresh sample.
    fresh_at_s: Option<f64>,
    /// The latest finite timestamp seen (accepted or not).
    last_timestamp_s: Option<f64>,
    /// The last accepted sample.
    last: Option<LeaderSample>,
}

impl Watchdog {
    pub(crate) fn new(settings: WatchdogSettings) -> Self {
        Self {
            settings,
            clock_s: 0.0,
            fresh_at_s: None,
            last_timestamp_s: None,
            last: None,
        }
    }

    /// Takes new settings at a cycle boundary; the state (the last sample, its age) is kept.
    pub(crate) fn set_settings(&mut self, settings: WatchdogSettings) {
        self.settings = settings;
    }

    /// Time since the last fresh sample (0 before any).
    pub(crate) fn age_s(&self) -> f64 {
        self.fresh_at_s.map_or(0.0, |t| self.clock_s - t)
    }

    /// Forgets everything about past samples (an explicit reset): any timestamp is accepted next.
    pub(crate) fn restart(&mut self) {
        self.fresh_at_s = None;
        self.last_timestamp_s = None;
        self.last = None;
    }

    /// Forgets the last accepted sample, so that only a fresh sample is accepted next.
    pub(crate) fn forget_sample(&mut self) {
        self.last = None;
    }

    pub(crate) fn admit(&mut self, sample: Option<&LeaderSample>, dt_s: f64) -> Admission {
        if !dt_s.is_finite() || dt_s <= 0.0 || dt_s > self.settings.stale_after_s {
            return Admission::Rejected(Fault::InvalidTimeStep { dt_s });
        }
        self.clock_s += dt_s;
        let Some(sample) = sample else {
            return self.repeat_or_stale();
        };
        let p = &sample.position_in_device_m;
        let q = sample.rotation.quaternion();
        let finite = sample.timestamp_s.is_finite()
            && p.iter().all(|x| x.is_finite())
            && q.coords.iter().all(|x| x.is_finite());
        if !finite {
            return Admission::Rejected(Fault::NonFiniteSample);
        }
        let norm = q.norm();
        if (norm - 1.0).abs() > 1e-6 {
            return Admission::Rejected(Fault::NonUnitRotation { norm });
        }
        match self.last_timestamp_s {
            Some(previous_s) if sample.timestamp_s < previous_s => {
                // Accept the new time line from here on: the next later sample re-anchors.
                self.last_timestamp_s = Some(sample.timestamp_s);
                self.last = None;
                Admission::Rejected(Fault::TimestampBackwards {
                    previous_s,
                    received_s: sample.timestamp_s,
                })
            }
            Some(previous_s) if sample.timestamp_s == previous_s => self.repeat_or_stale(),
            _ => {
                self.last_timestamp_s = Some(sample.timestamp_s);
                self.fresh_at_s = Some(self.clock_s);
                let mut clean = *sample;
                clean.rotation = UnitQuaternion::new_normalize(*q);
                self.last = Some(clean);
                Admission::Fresh(clean)
            }
        }
    }

    fn repeat_or_stale(&mut self) -> Admission {
        match (self.last, self.fresh_at_s) {
            (Some(last), Some(_)) => {
                let age_s = self.age_s();
                if age_s > self.settings.stale_after_s {
                    self.last = None;
                    Admission::Rejected(Fault::Stale { age_s })
                } else {
                    Admission::Repeat(last)
                }
            }
            (None, Some(_)) => {
                let age_s = self.age_s();
                if age_s > self.settings.stale_after_s {
                    Admission::Rejected(Fault::Stale { age_s })
                } else {
                    Admission::Rejected(Fault::AwaitingFreshSample)
                }
            }
            _ => Admission::Rejected(Fault::NoSample),
        }
    }
}

/// Tracks the mode law's desired reference within velocity and acceleration limits.
///
/// Each axis of motion (translation, rotation as a rotation vector) runs the same law: the
/// output moves at the desired reference's own velocity `u` plus a catch-up velocity toward
/// the lag `e` (the previous desired minus the previous output), `|e|/Δt` or, with an
/// acceleration limit, at most the discrete braking speed `√((a Δt / 2)² + 2 a |e|) − a Δt / 2`
/// from which it can stop at the target without overshooting; the sum is clamped to the
/// velocity limit and its change to `a Δt`. Without limits the output equals
/// the desired reference exactly; with limits it lags and then catches up, so pose mode stays
/// 1:1 over time and no step is ever larger than `v_max Δt`.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Limiter {
    limits: MotionLimits,
    position: Vector3<f64>,
    rotation: UnitQuaternion<f64>,
    velocity: Vector3<f64>,
    angular_velocity: Vector3<f64>,
    target_position: Vector3<f64>,
    target_rotation: UnitQuaternion<f64>,
}

impl Limiter {
    pub(crate) fn new(limits: MotionLimits, reference: &Isometry3<f64>) -> Self {
        Self {
            limits,
            position: reference.translation.vector,
            rotation: reference.rotation,
            velocity: Vector3::zeros(),
            angular_velocity: Vector3::zeros(),
            target_position: reference.translation.vector,
            target_rotation: reference.rotation,
        }
    }

    /// Jumps to `reference` at rest (an explicit reset, never used inside a run).
    pub(crate) fn reset(&mut self, reference: &Isometry3<f64>) {
        *self = Self::new(self.limits, reference);
    }

    /// Takes new limits at a cycle boundary. Without limits the output equals the desired
    /// reference, so the lag starts from zero when limits are switched on.
    pub(crate) fn set_limits(&mut self, limits: MotionLimits) {
        if self.limits.is_none() {
            self.target_position = self.position;
            self.target_rotation = self.rotation;
        }
        self.limits = limits;
    }

    pub(crate) fn reference(&self) -> Isometry3<f64> {
        Isometry3::from_parts(Translation3::from(self.position), self.rotation)
    }

    pub(crate) fn velocity(&self) -> Vector3<f64> {
        self.velocity
    }

    pub(crate) fn angular_velocity(&self) -> Vector3<f64> {
        self.angular_velocity
    }

    /// Moves the output toward the new desired reference.
    pub(crate) fn track(
        &mut self,
        desired_position: &Vector3<f64>,
        desired_rotation: &UnitQuaternion<f64>,
        dt_s: f64,
    ) -> LimitFlags {
        let mut flags = LimitFlags::default();
        if self.limits.is_none() {
            self.velocity = (desired_position - self.position) / dt_s;
            self.angular_velocity = so3::log(&(desired_rotation * self.rotation.inverse())) / dt_s;
            self.position = *desired_position;
            self.rotation = *desired_rotation;
        } else {
            let u = (desired_position - self.target_position) / dt_s;
            let e = self.target_position - self.position;
            let (v, lv, la) = limited_velocity(
                &u,
                &e,
                &self.velocity,
                self.limits.max_linear_velocity_m_per_s,
                self.limits.max_linear_acceleration_m_per_s2,
                dt_s,
            );
            flags.linear_velocity = lv;
            flags.linear_acceleration = la;
            self.velocity = v;
            self.position += v * dt_s;

            let u = so3::log(&(desired_rotation * self.target_rotation.inverse())) / dt_s;
            let e = so3::log(&(self.target_rotation * self.rotation.inverse()));
            let (w, av, aa) = limited_velocity(
                &u,
                &e,
                &self.angular_velocity,
                self.limits.max_angular_velocity_rad_per_s,
                self.limits.max_angular_acceleration_rad_per_s2,
                dt_s,
            );
            flags.angular_velocity = av;
            flags.angular_acceleration = aa;
            self.angular_velocity = w;
            self.rotation = so3::exp(&(w * dt_s)) * self.rotation;
            self.rotation.renormalize_fast();
        }
        self.target_position = *desired_position;
        self.target_rotation = *desired_rotation;
        flags
    }

    /// Brakes to rest within the acceleration limits (at once without them) and holds there:
    /// the safe state of a fault. The desired reference is set to the output.
    pub(crate) fn brake(&mut self, dt_s: f64) {
        let dt_s = if dt_s.is_finite() && dt_s > 0.0 {
            dt_s
        } else {
            0.0
        };
        self.velocity = brake(
            &self.velocity,
            self.limits.max_linear_acceleration_m_per_s2,
            dt_s,
        );
        self.angular_velocity = brake(
            &self.angular_velocity,
            self.limits.max_angular_acceleration_rad_per_s2,
            dt_s,
        );
        self.position += self.velocity * dt_s;
        self.rotation = so3::exp(&(self.angular_velocity * dt_s)) * self.rotation;
        self.rotation.renormalize_fast();
        self.target_position = self.position;
        self.target_rotation = self.rotation;
    }
}

/// The limited velocity for desired velocity `u`, lag `e` and previous velocity `v_prev`;
/// returns it with the velocity-limit and acceleration-limit flags.
///
/// The tests compare squared norms, so that a step within its limits (the common case) takes
/// no square root or division beyond the catch-up's `1 / Δt`.
fn limited_velocity(
    u: &Vector3<f64>,
    e: &Vector3<f64>,
    v_prev: &Vector3<f64>,
    v_max: Option<f64>,
    a_max: Option<f64>,
    dt_s: f64,
) -> (Vector3<f64>, bool, bool) {
    let lag_sq = e.norm_squared();
    let mut want = *u;
    if lag_sq > 0.0 {
        // The catch-up speed is `|e| / Δt`, or, when that is faster (`|e| > a Δt²`), the
        // fastest speed from which the output can still stop at the target with one velocity
        // change of `a Δt` per cycle: the `b` that covers `|e| = b Δt + (b − a Δt) Δt + … =
        // b² / (2a) + b Δt / 2`, so `b = √((a Δt / 2)² + 2 a |e|) − a Δt / 2`, written without
        // the cancellation. (The continuous-time curve `√(2 a |e|)` is faster than this by
        // about `a Δt / 2` and overshoots the target.)
        let per_metre = match a_max {
            Some(a) if lag_sq > (a * dt_s * dt_s).powi(2) => {
                let lag = lag_sq.sqrt();
                let half_step = 0.5 * a * dt_s;
                2.0 * a / ((half_step * half_step + 2.0 * a * lag).sqrt() + half_step)
            }
            _ => 1.0 / dt_s,
        };
        want += e * per_metre;
    }
    let mut velocity_limited = false;
    if let Some(v_max) = v_max {
        let speed_sq = want.norm_squared();
        if speed_sq > v_max * v_max {
            want *= v_max / speed_sq.sqrt();
            velocity_limited = true;
        }
    }
    let mut acceleration_limited = false;
    if let Some(a) = a_max {
        let change = want - v_prev;
        let max_change = a * dt_s;
        let change_sq = change.norm_squared();
        if change_sq > max_change * max_change {
            want = v_prev + change * (max_change / change_sq.sqrt());
            acceleration_limited = true;
        }
    }
    (want, velocity_limited, acceleration_limited)
}

/// Reduces the speed by `a Δt` (to zero without a limit).
fn brake(v: &Vector3<f64>, a_max: Option<f64>, dt_s: f64) -> Vector3<f64> {
    match a_max {
        Some(a) => {
            let speed = v.norm();
            let reduced = (speed - a * dt_s).max(0.0);
            if speed > 0.0 {
                v * (reduced / speed)
            } else {
                Vector3::zeros()
            }
        }
        None => Vector3::zeros(),
    }
}

/// A first-order low-pass on finite-difference velocities.
#[derive(Debug, Clone, Copy)]
pub(crate) struct VelocityFilter {
    cutoff_hz: f64,
    linear: Vector3<f64>,
    angular: Vector3<f64>,
    /// The last sample interval and its smoothing factor (the `exp` is skipped while the
    /// interval repeats, which it does at a fixed device rate).
    last_interval_s: f64,
    last_beta: f64,
}

impl VelocityFilter {
    pub(crate) fn new(cutoff_hz: f64) -> Self {
        Self {
            cutoff_hz,
            linear: Vector3::zeros(),
            angular: Vector3::zeros(),
            last_interval_s: 0.0,
            last_beta: 0.0,
        }
    }

    /// A new cut-off at a cycle boundary (the filtered velocity is kept).
    pub(crate) fn set_cutoff_hz(&mut self, cutoff_hz: f64) {
        self.cutoff_hz = cutoff_hz;
        // Forces the smoothing factor to be recomputed at the next update.
        self.last_interval_s = 0.0;
    }

    pub(crate) fn reset(&mut self) {
        self.linear = Vector3::zeros();
        self.angular = Vector3::zeros();
    }

    /// Updates with displacements `dp` and `dr` over `interval_s` (the samples' timestamps).
    pub(crate) fn update(&mut self, dp: &Vector3<f64>, dr: &Vector3<f64>, interval_s: f64) {
        if !(interval_s.is_finite() && interval_s > 0.0) {
            return;
        }
        #[allow(
            clippy::float_cmp,
            reason = "an exact repeat of the interval is what the cache is for"
        )]
        if interval_s != self.last_interval_s {
            self.last_interval_s = interval_s;
            self.last_beta =
                1.0 - (-2.0 * std::f64::consts::PI * self.cutoff_hz * interval_s).exp();
        }
        let beta = self.last_beta;
        self.linear += (dp / interval_s - self.linear) * beta;
        self.angular += (dr / interval_s - self.angular) * beta;
    }

    pub(crate) fn linear(&self) -> Vector3<f64> {
        self.linear
    }

    pub(crate) fn angular(&self) -> Vector3<f64> {
        self.angular
    }
}

/// Angle difference `a − b` wrapped to `(−π, π]` per axis. Between two cycles' Euler angles
/// the difference is almost always in range already, and then no `fmod` is called.
pub(crate) fn wrapped_difference(a: &Vector3<f64>, b: &Vector3<f64>) -> Vector3<f64> {
    use std::f64::consts::{PI, TAU};
    Vector3::from_fn(|i, _| {
        let d = a[i] - b[i];
        if d > -PI && d <= PI {
            d
        } else {
            let d = d.rem_euclid(TAU);
            if d > PI { d - TAU } else { d }
        }
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    const DT_S: f64 = 2.5e-4;

    /// Steps the limiter toward a fixed desired pose from rest; returns the time at which the
    /// output has arrived (within 1e-12) and stays, the largest overshoot along the way, and
    /// the largest change per step of the linear and of the angular velocity.
    fn rest_to_rest(
        limits: MotionLimits,
        desired: &Isometry3<f64>,
        progress: impl Fn(&Limiter) -> f64,
        goal: f64,
    ) -> (f64, f64, [f64; 2]) {
        let mut limiter = Limiter::new(limits, &Isometry3::identity());
        let (mut overshoot, mut largest_change, mut arrived_s) = (0.0_f64, [0.0_f64; 2], None);
        let mut previous = (Vector3::zeros(), Vector3::zeros());
        for step in 1..=40_000 {
            limiter.track(&desired.translation.vector, &desired.rotation, DT_S);
            let (v, w) = (limiter.velocity(), limiter.angular_velocity());
            largest_change[0] = largest_change[0].max((v - previous.0).norm());
            largest_change[1] = largest_change[1].max((w - previous.1).norm());
            previous = (v, w);
            let done = progress(&limiter);
            overshoot = overshoot.max(done - goal);
            if (done - goal).abs() < 1e-12 {
                arrived_s.get_or_insert(step as f64 * DT_S);
            } else {
                arrived_s = None;
            }
        }
        (
            arrived_s.unwrap_or(f64::INFINITY),
            overshoot,
            largest_change,
        )
    }

    /// Rest to rest over a distance `L` with `|acceleration| <= a` takes at least `2 √(L / a)`
    /// (accelerate for half the way, brake for the other half), and with `|velocity| <= v` too
    /// at least `L / v + v / a` when the speed limit is reached. The limiter's catch-up is the
    /// discrete form of that braking curve, so it arrives within a few cycles of the optimum,
    /// does not overshoot (the continuous curve `√(2 a |e|)` overshot a 1 cm step by 20 µm and
    /// arrived 6 % late), and never changes its velocity by more than `a Δt`.
    #[test]
    fn a_step_of_the_desired_pose_is_reached_in_near_the_minimum_time() {
        let (a, alpha) = (2.5, 10.0);
        let only_acceleration = MotionLimits {
            max_linear_velocity_m_per_s: None,
            max_linear_acceleration_m_per_s2: Some(a),
            max_angular_velocity_rad_per_s: None,
            max_angular_acceleration_rad_per_s2: Some(alpha),
        };
        let cases = [
            // (limits, distance, angle, the minimum time)
            (only_acceleration, 0.01, 0.0, 2.0 * (0.01_f64 / a).sqrt()),
            (only_acceleration, 0.0, 0.3, 2.0 * (0.3_f64 / alpha).sqrt()),
            (MotionLimits::default(), 0.1, 0.0, 0.1 / 0.25 + 0.25 / a),
            (MotionLimits::default(), 0.0, 1.0, 1.0 / 1.0 + 1.0 / alpha),
        ];
        for (limits, distance_m, angle_rad, minimum_s) in cases {
            let desired = Isometry3::new(Vector3::x() * distance_m, Vector3::z() * angle_rad);
            let (arrived_s, overshoot, largest_change) = if angle_rad == 0.0 {
                rest_to_rest(
                    limits,
                    &desired,
                    |l| l.reference().translation.x,
                    distance_m,
                )
            } else {
                let progress = |l: &Limiter| l.reference().rotation.scaled_axis().z;
                rest_to_rest(limits, &desired, progress, angle_rad)
            };
            #[allow(
                clippy::print_stdout,
                reason = "the figures docs/controller.md quotes (`-- --nocapture`)"
            )]
            {
                println!(
                    "step of {distance_m} m / {angle_rad} rad: arrived after {:.2} ms \
                     (minimum {:.2} ms), overshoot {overshoot:.2e}",
                    arrived_s * 1e3,
                    minimum_s * 1e3
                );
            }
            let max_change = [a * DT_S, alpha * DT_S].map(|m| m * (1.0 + 1e-9));
            assert!(
                arrived_s >= minimum_s - DT_S && arrived_s <= minimum_s + 4.0 * DT_S,
                "{distance_m} m / {angle_rad} rad: arrived at {arrived_s} s, minimum {minimum_s} s"
            );
            let travel = distance_m + angle_rad;
            assert!(
                overshoot <= 1e-6 * travel,
                "{travel}: overshoot {overshoot}"
            );
            assert!(
                largest_change[0] <= max_change[0] && largest_change[1] <= max_change[1],
                "velocity changes {largest_change:?}, allowed {max_change:?}"
            );
        }
    }

    #[test]
    fn wrapped_differences_lie_in_minus_pi_to_pi_and_differ_by_whole_turns() {
        use std::f64::consts::{PI, TAU};
        let angles = [-PI, -3.0, -1.0, -1e-9, 0.0, 1e-9, 1.0, 3.0, PI, 7.0, -20.0];
        for &a in &angles {
            for &b in &angles {
                let d = wrapped_difference(&Vector3::repeat(a), &Vector3::repeat(b)).x;
                assert!(d > -PI && d <= PI, "{a} − {b}: {d}");
                let turns = (a - b - d) / TAU;
                assert!((turns - turns.round()).abs() < 1e-12, "{a} − {b}: {d}");
            }
        }
    }
}
