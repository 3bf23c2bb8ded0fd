//! The safety supervisor's parts: the Cartesian safety box and the orientation limit on the
//! reference, the stale limit derived from the leader's measured rate, and the faults the loop
//! reports.

use modal_controller::Fault;
use nalgebra::{Isometry3, Point3, UnitQuaternion};

use crate::error::{RuntimeError, invalid};

/// An axis-aligned box in the follower's base frame that the reference position never leaves
/// (MoveIt Servo and FRI refuse references outside their limits too).
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(
    feature = "serde",
    derive(serde::Serialize, serde::Deserialize),
    serde(deny_unknown_fields)
)]
pub struct SafetyBox {
    /// The lower corner in the base frame, m.
    pub min_in_base_m: Point3<f64>,
    /// The upper corner in the base frame, m.
    pub max_in_base_m: Point3<f64>,
}

impl SafetyBox {
    /// A box from its corners (checked by [`SafetyBox::validate`] when the loop takes it).
    #[must_use]
    pub fn new(min_in_base_m: Point3<f64>, max_in_base_m: Point3<f64>) -> Self {
        Self {
            min_in_base_m,
            max_in_base_m,
        }
    }

    /// The iiwa 14's front work cell: x 0.2 to 0.9 m, y ±0.6 m, z 0.1 to 1.1 m in its base
    /// frame (inside its 0.82 m reach around the shoulder at 0.36 m, clear of the base and the
    /// table). A lab sets its own; this is the default of [`crate::LoopSettings::new`].
    #[must_use]
    pub fn iiwa14_front_cell() -> Self {
        Self::new(Point3::new(0.2, -0.6, 0.1), Point3::new(0.9, 0.6, 1.1))
    }

    /// Checks that the corners are finite and `min < max` on every axis.
    ///
    /// # Errors
    ///
    /// [`RuntimeError::InvalidSetting`] naming the first bad coordinate.
    pub fn validate(&self) -> Result<(), RuntimeError> {
        for axis in 0..3 {
            let (lo, hi) = (self.min_in_base_m[axis], self.max_in_base_m[axis]);
            if !lo.is_finite() {
                return Err(invalid(MIN_FIELDS[axis], lo, "a finite number"));
            }
            if !(hi.is_finite() && hi > lo) {
                return Err(invalid(
                    MAX_FIELDS[axis],
                    hi,
                    "a finite number above the box's minimum on that axis",
                ));
            }
        }
        Ok(())
    }

    /// The first axis on which `p` is outside, with its bounds.
    #[must_use]
    pub fn violation(&self, p: &Point3<f64>) -> Option<BoxViolation> {
        (0..3).find_map(|axis| {
            let (lo, hi) = (self.min_in_base_m[axis], self.max_in_base_m[axis]);
            let v = p[axis];
            // `!(lo..=hi).contains` so that a NaN counts as outside.
            (!(lo..=hi).contains(&v)).then_some(BoxViolation {
                axis: AXES[axis],
                value_m: v,
                min_m: lo,
                max_m: hi,
            })
        })
    }

    /// Whether `p` is inside (bounds included).
    #[must_use]
    pub fn contains(&self, p: &Point3<f64>) -> bool {
        self.violation(p).is_none()
    }
}

const AXES: [&str; 3] = ["x", "y", "z"];
const MIN_FIELDS: [&str; 3] = [
    "safety_box.min_in_base_m.x",
    "safety_box.min_in_base_m.y",
    "safety_box.min_in_base_m.z",
];
const MAX_FIELDS: [&str; 3] = [
    "safety_box.max_in_base_m.x",
    "safety_box.max_in_base_m.y",
    "safety_box.max_in_base_m.z",
];

/// Where a reference left the safety box.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BoxViolation {
    /// The axis (`x`, `y` or `z`).
    pub axis: &'static str,
    /// The reference's coordinate, m.
    pub value_m: f64,
    /// The box's lower bound on that axis, m.
    pub min_m: f64,
    /// The box's upper bound, m.
    pub max_m: f64,
}

/// A cone on the reference orientation: at most `max_angle_rad` of rotation away from a
/// nominal tool orientation.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(
    feature = "serde",
    derive(serde::Serialize, serde::Deserialize),
    serde(deny_unknown_fields)
)]
pub struct OrientationLimit {
    /// The nominal `base_from_tool` rotation; `None`: the follower's measured orientation at
    /// start-up.
    pub nominal: Option<UnitQuaternion<f64>>,
    /// The largest rotation angle from the nominal, rad, in `(0, π]`. Default 60° (the
    /// iiwa's wrist reaches ±120° on A6, a tool-down task rarely needs more than 45°).
    pub max_angle_rad: f64,
}

impl Default for OrientationLimit {
    fn default() -> Self {
        Self {
            nominal: None,
            max_angle_rad: 60_f64.to_radians(),
        }
    }
}

impl OrientationLimit {
    /// Checks the fields.
    ///
    /// # Errors
    ///
    /// [`RuntimeError::InvalidSetting`] for an angle outside `(0, π]` or a non-finite nominal.
    pub fn validate(&self) -> Result<(), RuntimeError> {
        if !(self.max_angle_rad.is_finite()
            && self.max_angle_rad > 0.0
            && self.max_angle_rad <= std::f64::consts::PI)
        {
            return Err(invalid(
                "orientation_limit.max_angle_rad",
                self.max_angle_rad,
                "(0, pi]",
            ));
        }
        if let Some(q) = self.nominal {
            if !q.coords.iter().all(|c| c.is_finite()) {
                return Err(invalid(
                    "orientation_limit.nominal",
                    f64::NAN,
                    "a finite unit quaternion",
                ));
            }
        }
        Ok(())
    }
}

/// How the watchdog's stale limit follows the leader's measured sample rate.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(
    feature = "serde",
    derive(serde::Serialize, serde::Deserialize),
    serde(default, deny_unknown_fields)
)]
pub struct StaleSettings {
    /// The stale limit is this many of the leader's measured sample intervals (the median of
    /// the last [`RATE_WINDOW`] intervals). Default 2.5: one lost sample is bridged, two are not.
    pub intervals: f64,
    /// The stale limit's floor, s. Default 0.02 s (modal-controller's default watchdog: 20
    /// periods at 1 kHz); used until the leader's rate is measured.
    pub min_stale_after_s: f64,
    /// The stale limit's ceiling, s. Default 0.3 s: a 10 Hz leader (0.1 s, limit 0.25 s) is
    /// followed with 20 % to spare for its jitter; a leader slower than 8.3 Hz is reported
    /// ([`LoopFault::LeaderTooSlow`]) and held between its samples. In velocity mode the
    /// follower goes on for at most this long after the last sample: 7.5 cm at the 0.25 m/s
    /// default speed limit.
    pub max_stale_after_s: f64,
}

impl Default for StaleSettings {
    fn default() -> Self {
        Self {
            intervals: 2.5,
            min_stale_after_s: 0.02,
            max_stale_after_s: 0.3,
        }
    }
}

impl StaleSettings {
    /// Checks the fields.
    ///
    /// # Errors
    ///
    /// [`RuntimeError::InvalidSetting`] naming the first field out of range.
    pub fn validate(&self) -> Result<(), RuntimeError> {
        if !(self.intervals.is_finite() && self.intervals >= 1.0) {
            return Err(invalid(
                "stale.intervals",
                self.intervals,
                "a finite number >= 1",
            ));
        }
        if !(self.min_stale_after_s.is_finite() && self.min_stale_after_s > 0.0) {
            return Err(invalid(
                "stale.min_stale_after_s",
                self.min_stale_after_s,
                "a finite number > 0",
            ));
        }
        if !(self.max_stale_after_s.is_finite()
            && self.max_stale_after_s >= self.min_stale_after_s
            && self.max_stale_after_s <= 10.0)
        {
            return Err(invalid(
                "stale.max_stale_after_s",
                self.max_stale_after_s,
                "[stale.min_stale_after_s, 10]",
            ));
        }
        Ok(())
    }
}

/// How many leader sample intervals the rate estimate looks at.
pub const RATE_WINDOW: usize = 8;

/// The leader's sample interval, measured from the stamps of its fresh samples: the median of
/// the last [`RATE_WINDOW`] intervals (one stall or one burst does not move it).
#[derive(Debug, Clone, Copy, Default)]
pub(crate) struct LeaderRate {
    last_stamp_s: Option<f64>,
    intervals_s: [f64; RATE_WINDOW],
    count: usize,
    next: usize,
}

impl LeaderRate {
    /// Records a sample; returns whether it was fresh (a later stamp than any before).
    pub(crate) fn observe(&mut self, stamp_s: f64) -> bool {
        if !stamp_s.is_finite() {
            return false;
        }
        match self.last_stamp_s {
            Some(last) if stamp_s <= last => {
                if stamp_s < last {
                    // A new time line (the watchdog reports it): measure from here.
                    self.last_stamp_s = Some(stamp_s);
                }
                false
            }
            Some(last) => {
                self.intervals_s[self.next] = stamp_s - last;
                self.next = (self.next + 1) % RATE_WINDOW;
                self.count = (self.count + 1).min(RATE_WINDOW);
                self.last_stamp_s = Some(stamp_s);
                true
            }
            None => {
                self.last_stamp_s = Some(stamp_s);
                true
            }
        }
    }

    /// The median interval, s (`None` before two fresh samples).
    pub(crate) fn interval_s(&self) -> Option<f64> {
        if self.count == 0 {
            return None;
        }
        let mut sorted = self.intervals_s;
        let window = &mut sorted[..self.count];
        window.sort_unstable_by(f64::total_cmp);
        Some(window[(self.count - 1) / 2])
    }
}

/// Why the loop held the follower (or did not start), in the loop's words.
#[derive(Debug, Clone, Copy, PartialEq)]
#[non_exhaustive]
pub enum LoopFault {
    /// The follower has not reported a measured pose yet: nothing is sent to it.
    FollowerNotMeasured,
    /// The follower's measured pose (or joints) is not finite: nothing is sent to it.
    FollowerMeasurementNotFinite,
    /// The follower's measured pose at start-up is outside the safety box: the loop does not
    /// start (move the robot into the box, or change the box).
    StartOutsideSafetyBox(BoxViolation),
    /// The follower's measured orientation at start-up is beyond the orientation limit.
    StartBeyondOrientationLimit {
        /// The angle from the nominal orientation, rad.
        angle_rad: f64,
        /// The limit, rad.
        max_angle_rad: f64,
    },
    /// The controller's reference would leave the safety box: the last reference inside is
    /// held, the wrench is zero, and the controller restarts from it (it re-anchors).
    SafetyBox(BoxViolation),
    /// The controller's reference would turn beyond the orientation limit: held as for
    /// [`LoopFault::SafetyBox`].
    OrientationLimit {
        /// The angle from the nominal orientation, rad.
        angle_rad: f64,
        /// The limit, rad.
        max_angle_rad: f64,
    },
    /// The leader's measured sample interval times [`StaleSettings::intervals`] is beyond
    /// [`StaleSettings::max_stale_after_s`]: the stale limit stays at the ceiling, so the
    /// controller holds between the leader's samples (its motion is lost, and said so).
    LeaderTooSlow {
        /// The leader's measured sample interval, s.
        interval_s: f64,
        /// The stale limit's ceiling, s.
        max_stale_after_s: f64,
    },
    /// The controller held this cycle (its watchdog or NaN guard).
    Controller(Fault),
}

impl LoopFault {
    /// The fault's one short name (`safety_box`, `leader_too_slow`, `controller.stale`, ...).
    #[must_use]
    pub fn name(&self) -> &'static str {
        match self {
            Self::FollowerNotMeasured => "follower_not_measured",
            Self::FollowerMeasurementNotFinite => "follower_measurement_not_finite",
            Self::StartOutsideSafetyBox(_) => "start_outside_safety_box",
            Self::StartBeyondOrientationLimit { .. } => "start_beyond_orientation_limit",
            Self::SafetyBox(_) => "safety_box",
            Self::OrientationLimit { .. } => "orientation_limit",
            Self::LeaderTooSlow { .. } => "leader_too_slow",
            Self::Controller(fault) => fault.name(),
        }
    }
}

impl std::fmt::Display for LoopFault {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Self::FollowerNotMeasured => {
                f.write_str("no measured follower pose yet: nothing sent to the follower")
            }
            Self::FollowerMeasurementNotFinite => {
                f.write_str("the follower's measured state is not finite: nothing sent to it")
            }
            Self::StartOutsideSafetyBox(v) => write!(
                f,
                "the follower's measured pose is outside the safety box ({} = {:.4} m, allowed [{}, {}]): not starting",
                v.axis, v.value_m, v.min_m, v.max_m
            ),
            Self::StartBeyondOrientationLimit {
                angle_rad,
                max_angle_rad,
            } => write!(
                f,
                "the follower's measured orientation is {:.1} deg from the nominal, allowed {:.1}: not starting",
                angle_rad.to_degrees(),
                max_angle_rad.to_degrees()
            ),
            Self::SafetyBox(v) => write!(
                f,
                "reference reached the safety box ({} = {:.4} m, allowed [{}, {}]): holding the last reference inside",
                v.axis, v.value_m, v.min_m, v.max_m
            ),
            Self::OrientationLimit {
                angle_rad,
                max_angle_rad,
            } => write!(
                f,
                "reference orientation reached the limit ({:.1} deg from the nominal, allowed {:.1}): holding",
                angle_rad.to_degrees(),
                max_angle_rad.to_degrees()
            ),
            Self::LeaderTooSlow {
                interval_s,
                max_stale_after_s,
            } => write!(
                f,
                "the leader sends every {:.1} ms, too slow for the stale limit's ceiling of {:.1} ms: \
                 holding between its samples (raise stale.max_stale_after_s or the leader's rate)",
                interval_s * 1e3,
                max_stale_after_s * 1e3
            ),
            Self::Controller(fault) => write!(f, "controller holding: {fault}"),
        }
    }
}

/// The rotation angle of `rotation` away from `nominal`, rad in `[0, π]`.
pub(crate) fn angle_from(nominal: &UnitQuaternion<f64>, rotation: &UnitQuaternion<f64>) -> f64 {
    nominal.angle_to(rotation)
}

/// Whether a pose is finite.
pub(crate) fn pose_is_finite(pose: &Isometry3<f64>) -> bool {
    pose.translation.vector.iter().all(|x| x.is_finite())
        && pose.rotation.coords.iter().all(|x| x.is_finite())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_rate_is_the_median_interval_and_a_stall_does_not_move_it() {
        let mut r = LeaderRate::default();
        assert!(r.observe(0.0));
        assert_eq!(r.interval_s(), None);
        assert!(!r.observe(0.0), "a repeat is not fresh");
        for k in 1..=6 {
            assert!(r.observe(f64::from(k) * 0.1));
        }
        // One stall of 2 s among 0.1 s intervals.
        assert!(r.observe(2.6));
        assert!(r.observe(2.7));
        let median = r.interval_s().unwrap();
        assert!((median - 0.1).abs() < 1e-9, "{median}");
    }

    #[test]
    fn the_box_reports_the_first_axis_outside_and_a_nan_is_outside() {
        let b = SafetyBox::new(Point3::new(0.0, -1.0, 0.0), Point3::new(1.0, 1.0, 1.0));
        assert!(b.contains(&Point3::new(1.0, -1.0, 0.5)));
        let v = b.violation(&Point3::new(0.5, 0.5, 1.2)).unwrap();
        assert_eq!((v.axis, v.max_m), ("z", 1.0));
        assert!(!b.contains(&Point3::new(f64::NAN, 0.0, 0.5)));
        let e = SafetyBox::new(Point3::new(0.0, 0.0, 0.0), Point3::new(1.0, 0.0, 1.0))
            .validate()
            .unwrap_err()
            .to_string();
        assert_eq!(
            e,
            "setting `safety_box.max_in_base_m.y` is 0, allowed a finite number above the box's minimum on that axis"
        );
    }
}
