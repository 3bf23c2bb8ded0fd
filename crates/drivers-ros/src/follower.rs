//! The follower node's ROS-free core: reference poses (the commander's output) through the
//! kinematics crate's [`FollowerTracker`] into iiwa 14 joint commands.
//!
//! Safety, in the order the checks run each cycle:
//! - no valid reference for `reference_timeout_s`: brake (every joint decelerates at its
//!   acceleration limit), said once;
//! - a reference farther than `max_reference_jump_m` from the commanded flange pose: brake and
//!   refuse it until it comes back within reach (a jump would trip the robot's own limits, as
//!   reported for FRI: lbr_fri_ros2_stack#245), said once;
//! - a tracking error from the QP: brake, said once.

use kinematics::{FollowerTracker, JointCommand, TrackerSettings, robots};
use nalgebra::Isometry3;

use crate::Error;
use crate::gate::{PoseGate, PoseGateSettings, PoseInput, Rejection, Stamp, StampSource};
use crate::params::{self, ParamSource};

/// The follower's parameters.
#[derive(Debug, Clone, PartialEq)]
pub struct FollowerParams {
    /// `~rate_hz`: tracking rate. Default 1000 Hz (the iiwa's FRI rate); allowed 1 to 10000.
    pub rate_hz: f64,
    /// `~reference_frame`: the only accepted `frame_id` of references, the iiwa's base link.
    /// Default `"iiwa_link_0"` (the commander's default `~follower_frame`).
    pub reference_frame: String,
    /// `~initial_positions`: joint positions at start, rad (7 values within the limits).
    /// Default `[0, 0.5, 0, -1.2, 0, 0.8, 0]`, an elbow-up posture away from singularities.
    pub initial_positions: [f64; 7],
    /// `~reference_timeout_s`: brake when the newest reference is older than this. Default
    /// 0.05 s; allowed 0.001 to 10.
    pub reference_timeout_s: f64,
    /// `~max_reference_jump_m`: refuse references farther than this from the commanded flange
    /// position. Default 0.05 m; allowed 0.001 to 2.
    pub max_reference_jump_m: f64,
    /// Tracker settings: `~error_gain_per_s` (default 100), `~max_linear_speed_m_per_s`
    /// (default 0.5), `~max_angular_speed_rad_per_s` (default 1.0); the rest as
    /// [`TrackerSettings::default`].
    pub tracker: TrackerSettings,
}

impl FollowerParams {
    /// Reads and validates the parameters.
    ///
    /// # Errors
    ///
    /// [`Error::InvalidParameter`] naming the first bad parameter.
    pub fn from_source(p: &dyn ParamSource) -> Result<Self, Error> {
        let d = TrackerSettings::default();
        Ok(Self {
            rate_hz: params::f64_in(p, "~rate_hz", 1000.0, 1.0, 10_000.0)?,
            reference_frame: params::string(p, "~reference_frame", "iiwa_link_0")?,
            initial_positions: params::f64_array(
                p,
                "~initial_positions",
                [0.0, 0.5, 0.0, -1.2, 0.0, 0.8, 0.0],
            )?,
            reference_timeout_s: params::f64_in(p, "~reference_timeout_s", 0.05, 0.001, 10.0)?,
            max_reference_jump_m: params::f64_in(p, "~max_reference_jump_m", 0.05, 0.001, 2.0)?,
            tracker: TrackerSettings {
                error_gain_per_s: params::f64_in(
                    p,
                    "~error_gain_per_s",
                    d.error_gain_per_s,
                    0.1,
                    10_000.0,
                )?,
                max_linear_speed_m_per_s: params::f64_in(
                    p,
                    "~max_linear_speed_m_per_s",
                    d.max_linear_speed_m_per_s,
                    1e-3,
                    10.0,
                )?,
                max_angular_speed_rad_per_s: params::f64_in(
                    p,
                    "~max_angular_speed_rad_per_s",
                    d.max_angular_speed_rad_per_s,
                    1e-3,
                    100.0,
                )?,
                ..d
            },
        })
    }

    /// The tracking period, s.
    #[must_use]
    pub fn period_s(&self) -> f64 {
        1.0 / self.rate_hz
    }
}

/// Why the follower brakes.
#[derive(Debug, Clone, PartialEq)]
pub enum Hold {
    /// No reference yet, or the newest is older than the timeout.
    NoReference {
        /// Age of the newest reference, s (`None`: none received).
        age_s: Option<f64>,
    },
    /// The reference is too far from the flange.
    TooFar {
        /// Distance, m.
        distance_m: f64,
        /// The allowed distance, m.
        limit_m: f64,
    },
    /// The tracker reported an error.
    Tracking {
        /// Its message.
        reason: String,
    },
}

impl std::fmt::Display for Hold {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Self::NoReference { age_s: None } => f.write_str("no reference received yet"),
            Self::NoReference { age_s: Some(a) } => {
                write!(f, "no fresh reference for {:.1} ms", a * 1e3)
            }
            Self::TooFar {
                distance_m,
                limit_m,
            } => write!(
                f,
                "reference is {distance_m:.3} m from the flange, more than the allowed {limit_m} m"
            ),
            Self::Tracking { reason } => write!(f, "tracking failed: {reason}"),
        }
    }
}

/// A change of the follower's state, to be logged once.
#[derive(Debug, Clone, PartialEq)]
pub enum FollowerEvent {
    /// It started braking.
    Braking(Hold),
    /// It tracks references again.
    Tracking,
}

impl std::fmt::Display for FollowerEvent {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Self::Braking(hold) => write!(f, "follower: {hold}: braking to rest"),
            Self::Tracking => f.write_str("follower: tracking the reference"),
        }
    }
}

/// One cycle's output.
#[derive(Debug, Clone)]
pub struct FollowerStep {
    /// The joint command to send.
    pub command: JointCommand,
    /// Why it brakes, if it does.
    pub hold: Option<Hold>,
    /// A state change to log.
    pub event: Option<FollowerEvent>,
}

/// Reference validation, staleness, the jump check and the tracker.
#[derive(Debug)]
pub struct FollowerCore {
    tracker: FollowerTracker,
    gate: PoseGate,
    params: FollowerParams,
    joint_names: Vec<String>,
    latest: Option<(Isometry3<f64>, u64)>,
    holding: Option<std::mem::Discriminant<Hold>>,
    started: bool,
}

impl FollowerCore {
    /// The iiwa 14 follower.
    ///
    /// # Errors
    ///
    /// [`Error::Kinematics`] when the initial positions are outside the joint limits.
    pub fn iiwa14(params: &FollowerParams) -> Result<Self, Error> {
        let kin = |e: kinematics::KinematicsError| Error::Kinematics {
            reason: e.to_string(),
        };
        let chain = robots::iiwa14().map_err(kin)?;
        let joint_names = chain.joints().iter().map(|j| j.name.clone()).collect();
        let tracker =
            FollowerTracker::new(chain, params.tracker.clone(), &params.initial_positions)
                .map_err(kin)?;
        Ok(Self {
            tracker,
            gate: PoseGate::new(PoseGateSettings {
                frame_id: params.reference_frame.clone(),
                quaternion_tolerance: 1e-3,
                stamp_source: StampSource::Header,
            }),
            params: params.clone(),
            joint_names,
            latest: None,
            holding: None,
            started: false,
        })
    }

    /// The joint names, in command order.
    #[must_use]
    pub fn joint_names(&self) -> &[String] {
        &self.joint_names
    }

    /// The commanded flange pose.
    #[must_use]
    pub fn tip_pose(&self) -> Isometry3<f64> {
        self.tracker.tip_pose()
    }

    /// Takes a reference message that arrived at `arrived_ns` (monotonic).
    ///
    /// # Errors
    ///
    /// The [`Rejection`]; the message is ignored.
    pub fn reference(
        &mut self,
        msg: &PoseInput<'_>,
        received: Stamp,
        arrived_ns: u64,
    ) -> Result<(), Rejection> {
        let accepted = self.gate.accept(msg, received)?;
        self.latest = Some((accepted.pose, arrived_ns));
        Ok(())
    }

    /// One tracking cycle at `now_ns`.
    pub fn step(&mut self, now_ns: u64) -> FollowerStep {
        let dt_s = self.params.period_s();
        let hold = match self.latest {
            None => Some(Hold::NoReference { age_s: None }),
            Some((reference, arrived_ns)) => {
                #[allow(clippy::cast_precision_loss, reason = "ages below days")]
                let age_s = now_ns.saturating_sub(arrived_ns) as f64 * 1e-9;
                let distance_m = (reference.translation.vector
                    - self.tracker.tip_pose().translation.vector)
                    .norm();
                if age_s > self.params.reference_timeout_s {
                    Some(Hold::NoReference { age_s: Some(age_s) })
                } else if distance_m > self.params.max_reference_jump_m {
                    Some(Hold::TooFar {
                        distance_m,
                        limit_m: self.params.max_reference_jump_m,
                    })
                } else {
                    match self.tracker.track(&reference, dt_s) {
                        Ok(command) => return self.finish(command, None),
                        Err(e) => Some(Hold::Tracking {
                            reason: e.to_string(),
                        }),
                    }
                }
            }
        };
        let command = match self.tracker.brake(dt_s) {
            Ok(c) => c,
            Err(e) => {
                // Only an invalid time step fails, and the period is validated; hold still.
                let hold = Hold::Tracking {
                    reason: e.to_string(),
                };
                let n = self.joint_names.len();
                let command = JointCommand {
                    positions: self.tracker.positions().clone(),
                    velocities: nalgebra::DVector::zeros(n),
                    position_error_m: 0.0,
                    rotation_error_rad: 0.0,
                    limits: kinematics::ActiveLimits::default(),
                    speed_capped: false,
                    damping: 0.0,
                };
                return self.finish(command, Some(hold));
            }
        };
        self.finish(command, hold)
    }

    fn finish(&mut self, command: JointCommand, hold: Option<Hold>) -> FollowerStep {
        let now = hold.as_ref().map(std::mem::discriminant);
        let event = match (&self.holding, &now, &hold) {
            (before, Some(d), Some(h)) if before.as_ref() != Some(d) => {
                Some(FollowerEvent::Braking(h.clone()))
            }
            (Some(_), None, _) => Some(FollowerEvent::Tracking),
            (None, None, _) if !self.started => Some(FollowerEvent::Tracking),
            _ => None,
        };
        self.started = true;
        self.holding = now;
        FollowerStep {
            command,
            hold,
            event,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::commander::pose_fields;
    use crate::params::MapParams;

    fn msg(pose: &Isometry3<f64>, nanos: u64) -> ([f64; 3], [f64; 4], Stamp) {
        let (p, q) = pose_fields(pose);
        (p, q, Stamp::from_nanos(nanos))
    }

    #[test]
    fn it_tracks_a_reference_near_the_flange_and_brakes_when_it_stops() {
        let params = FollowerParams::from_source(&MapParams::new()).unwrap();
        let mut f = FollowerCore::iiwa14(&params).unwrap();
        assert_eq!(f.joint_names().len(), 7);
        let first = f.step(0);
        assert_eq!(first.hold, Some(Hold::NoReference { age_s: None }));
        let mut target = f.tip_pose();
        target.translation.vector.z += 0.01;
        let mut last = None;
        for i in 0..300_u64 {
            let (p, q, stamp) = msg(&target, 1_000_000_000 + i * 1_000_000);
            let m = PoseInput {
                stamp,
                frame_id: "iiwa_link_0",
                position_m: p,
                orientation_xyzw: q,
            };
            f.reference(&m, stamp, i * 1_000_000).unwrap();
            last = Some(f.step(i * 1_000_000));
        }
        let last = last.unwrap();
        assert!(last.hold.is_none());
        // Independent check: the kinematics crate's own FK of the commanded joints.
        let chain = robots::iiwa14().unwrap();
        let tip = chain.tip_pose(last.command.positions.as_slice()).unwrap();
        assert!((tip.translation.vector - target.translation.vector).norm() < 1e-4);
        // References stop: after the 50 ms timeout it brakes, and says so once.
        let mut events = Vec::new();
        for i in 300..400_u64 {
            let s = f.step(i * 1_000_000);
            events.extend(s.event);
        }
        assert_eq!(events.len(), 1, "{events:?}");
        assert!(
            events[0]
                .to_string()
                .starts_with("follower: no fresh reference for 5"),
            "{}",
            events[0]
        );
    }

    #[test]
    fn a_reference_jump_is_refused() {
        let params = FollowerParams::from_source(&MapParams::new()).unwrap();
        let mut f = FollowerCore::iiwa14(&params).unwrap();
        let before = f.tip_pose();
        let mut far = before;
        far.translation.vector.x += 0.3;
        let (p, q, stamp) = msg(&far, 5);
        f.reference(
            &PoseInput {
                stamp,
                frame_id: "iiwa_link_0",
                position_m: p,
                orientation_xyzw: q,
            },
            stamp,
            0,
        )
        .unwrap();
        let s = f.step(0);
        assert!(matches!(s.hold, Some(Hold::TooFar { .. })), "{:?}", s.hold);
        assert!((f.tip_pose().translation.vector - before.translation.vector).norm() < 1e-12);
    }

    #[test]
    fn references_in_another_frame_are_rejected() {
        let params = FollowerParams::from_source(&MapParams::new()).unwrap();
        let mut f = FollowerCore::iiwa14(&params).unwrap();
        let stamp = Stamp::from_nanos(5);
        let m = PoseInput {
            stamp,
            frame_id: "world",
            position_m: [0.0; 3],
            orientation_xyzw: [0.0, 0.0, 0.0, 1.0],
        };
        assert!(matches!(
            f.reference(&m, stamp, 0),
            Err(Rejection::WrongFrame { .. })
        ));
    }
}
