//! The safety layer shared by every controller: the sample watchdog and NaN guard, and the
//! follower-reference limiter.

use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};

use crate::settings::{MotionLimits, WatchdogSettings};
use crate::types::{Fault, LeaderSample, LimitFlags};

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
/// acceleration limit, at most `√(2 a |e|)` so that it can stop at the target; the sum is
/// clamped to the velocity limit and its change to `a Δt`. Without limits the output equals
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
            self.angular_velocity =
                (desired_rotation * self.rotation.inverse()).scaled_axis() / dt_s;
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

            let u = (desired_rotation * self.target_rotation.inverse()).scaled_axis() / dt_s;
            let e = (self.target_rotation * self.rotation.inverse()).scaled_axis();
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
            self.rotation = UnitQuaternion::from_scaled_axis(w * dt_s) * self.rotation;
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
        self.rotation =
            UnitQuaternion::from_scaled_axis(self.angular_velocity * dt_s) * self.rotation;
        self.rotation.renormalize_fast();
        self.target_position = self.position;
        self.target_rotation = self.rotation;
    }
}

/// The limited velocity for desired velocity `u`, lag `e` and previous velocity `v_prev`;
/// returns it with the velocity-limit and acceleration-limit flags.
fn limited_velocity(
    u: &Vector3<f64>,
    e: &Vector3<f64>,
    v_prev: &Vector3<f64>,
    v_max: Option<f64>,
    a_max: Option<f64>,
    dt_s: f64,
) -> (Vector3<f64>, bool, bool) {
    let lag = e.norm();
    let mut want = *u;
    if lag > 0.0 {
        let mut catch_up = lag / dt_s;
        if let Some(a) = a_max {
            catch_up = catch_up.min((2.0 * a * lag).sqrt());
        }
        want += e * (catch_up / lag);
    }
    let mut velocity_limited = false;
    if let Some(v_max) = v_max {
        let speed = want.norm();
        if speed > v_max {
            want *= v_max / speed;
            velocity_limited = true;
        }
    }
    let mut acceleration_limited = false;
    if let Some(a) = a_max {
        let change = want - v_prev;
        let max_change = a * dt_s;
        let n = change.norm();
        if n > max_change {
            want = v_prev + change * (max_change / n);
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

/// Angle difference `a − b` wrapped to `(−π, π]` per axis.
pub(crate) fn wrapped_difference(a: &Vector3<f64>, b: &Vector3<f64>) -> Vector3<f64> {
    use std::f64::consts::{PI, TAU};
    Vector3::from_fn(|i, _| {
        let d = (a[i] - b[i]).rem_euclid(TAU);
        if d > PI { d - TAU } else { d }
    })
}
