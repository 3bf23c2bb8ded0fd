//! The RULA node's messages without ROS 2: drivers-ros's `RulaCore` (the arm-only RULA of
//! rula-core, the thesis's Appendix A) between ROS 2 messages, as the ROS 1 node runs it.
//!
//! In: `operator/arm_keypoints` (`geometry_msgs/PoseArray`: shoulder, elbow, wrist positions
//! in `keypoints_frame`) and `leader/pose` (`PoseStamped`: the handle's yaw and roll give the
//! wrist scores). Out, one per accepted keypoints message: `operator/rula`
//! (`diagnostic_msgs/DiagnosticArray`, status `rula_arm` with every component, or "score
//! unknown" without a recent handle pose) and `operator/rula_score` (`std_msgs/UInt8`, only
//! when scored). Rejected messages are counted and reported on `/diagnostics`.

use drivers_ros::gate::{Rejection, Stamp};
use drivers_ros::params::ParamSource;
use drivers_ros::rula_node::{KeypointsInput, RulaCore, RulaOutcome, RulaParams, components};

use crate::Error;
use crate::msg;
use crate::node::{
    GateRejections, counter_values, diagnostics_header, gate_stamp, pose_input, status_array,
};
use crate::qos::TopicQos;

/// The name of the node's status in its `DiagnosticArray`s.
const STATUS_NAME: &str = "rula_arm";

/// The RULA node's QoS (`qos.<key>.*`, [`TopicQos::from_params`]): `keypoints` and `leader`
/// sensor data (best effort), `rula`, `rula_score` and `diagnostics` reliable.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct RulaQos {
    /// `operator/arm_keypoints`.
    pub keypoints: TopicQos,
    /// `leader/pose`.
    pub leader: TopicQos,
    /// `operator/rula`.
    pub rula: TopicQos,
    /// `operator/rula_score`.
    pub rula_score: TopicQos,
    /// `/diagnostics`.
    pub diagnostics: TopicQos,
}

impl RulaQos {
    /// Reads and validates the QoS parameters.
    ///
    /// # Errors
    ///
    /// [`Error::Core`] naming the first bad parameter.
    pub fn from_source(p: &dyn ParamSource) -> Result<Self, Error> {
        Ok(Self {
            keypoints: TopicQos::from_params(p, "keypoints", TopicQos::SENSOR)?,
            leader: TopicQos::from_params(p, "leader", TopicQos::SENSOR)?,
            rula: TopicQos::from_params(p, "rula", TopicQos::COMMAND)?,
            rula_score: TopicQos::from_params(p, "rula_score", TopicQos::COMMAND)?,
            diagnostics: TopicQos::from_params(p, "diagnostics", TopicQos::COMMAND)?,
        })
    }
}

/// Counters, reported on `/diagnostics`.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct RulaCounts {
    /// Keypoints scored.
    pub scored: u64,
    /// Keypoints accepted without a recent handle pose (score unknown).
    pub unknown: u64,
    /// Keypoints rejected by the gate, by kind (a frame other than `keypoints_frame`, not
    /// three poses, a bad stamp or an implausible posture count as malformed).
    pub rejected: GateRejections,
    /// Leader poses rejected (any reason).
    pub leader_rejected: u64,
}

/// What one accepted keypoints message gives.
#[derive(Debug, Clone, PartialEq)]
pub struct RulaMessages {
    /// For `operator/rula`.
    pub rula: msg::DiagnosticArray,
    /// For `operator/rula_score` (`None`: the score is unknown).
    pub score: Option<msg::UInt8>,
}

/// The RULA node between messages.
#[derive(Debug)]
pub struct RulaRun {
    core: RulaCore,
    hardware_id: String,
    counts: RulaCounts,
}

impl RulaRun {
    /// A node named `hardware_id` (its full name, in each status's `hardware_id`).
    ///
    /// # Errors
    ///
    /// [`Error::Core`] when the RULA thresholds are inconsistent.
    pub fn new(params: &RulaParams, hardware_id: &str) -> Result<Self, Error> {
        Ok(Self {
            core: RulaCore::new(params)?,
            hardware_id: hardware_id.to_owned(),
            counts: RulaCounts::default(),
        })
    }

    /// The counters so far.
    #[must_use]
    pub fn counts(&self) -> RulaCounts {
        self.counts
    }

    /// Takes a `leader/pose` that arrived at `received` (wall) and `arrived_ns` (monotonic).
    ///
    /// # Errors
    ///
    /// The [`Rejection`] (counted); the message is ignored.
    pub fn leader(
        &mut self,
        m: &msg::PoseStamped,
        received: Stamp,
        arrived_ns: u64,
    ) -> Result<(), Rejection> {
        let input = pose_input(m, &m.header.frame_id);
        self.core
            .handle(&input, received, arrived_ns)
            .inspect_err(|_| self.counts.leader_rejected += 1)
    }

    /// Scores one `operator/arm_keypoints` message at `now_ns` (monotonic).
    ///
    /// # Errors
    ///
    /// The [`Rejection`] (counted); nothing is published for it.
    pub fn keypoints(
        &mut self,
        m: &msg::PoseArray,
        now_ns: u64,
    ) -> Result<RulaMessages, Rejection> {
        let points: Vec<[f64; 3]> = m
            .poses
            .iter()
            .map(|p| [p.position.x, p.position.y, p.position.z])
            .collect();
        let input = KeypointsInput {
            stamp: gate_stamp(m.header.stamp),
            frame_id: &m.header.frame_id,
            points_m: &points,
        };
        let outcome = self
            .core
            .keypoints(&input, now_ns)
            .inspect_err(|r| self.counts.rejected.count(r))?;
        let header = m.header.clone();
        Ok(match outcome {
            RulaOutcome::Scored(r) => {
                self.counts.scored += 1;
                // RULA's action levels: 1–2 acceptable, 3–4 investigate, 5 and above change.
                let level = match r.score {
                    0..=2 => 0,
                    3..=4 => 1,
                    _ => 2,
                };
                RulaMessages {
                    rula: status_array(
                        STATUS_NAME,
                        &self.hardware_id,
                        header,
                        level,
                        format!("arm-only RULA {}", r.score),
                        components(&r),
                    ),
                    score: Some(msg::UInt8 { data: r.score }),
                }
            }
            RulaOutcome::HandleUnknown { age_s } => {
                self.counts.unknown += 1;
                let why = age_s.map_or_else(
                    || "no leader pose received yet".to_owned(),
                    |a| format!("newest leader pose is {a:.3} s old"),
                );
                RulaMessages {
                    rula: status_array(
                        STATUS_NAME,
                        &self.hardware_id,
                        header,
                        1,
                        format!("score unknown: {why}"),
                        Vec::new(),
                    ),
                    score: None,
                }
            }
        })
    }

    /// The node's `/diagnostics`: the counters.
    #[must_use]
    pub fn diagnostics(&self, stamp: msg::Time) -> msg::DiagnosticArray {
        let c = self.counts;
        let rejected = c.rejected.total();
        let values = [
            ("scored", c.scored),
            ("score_unknown", c.unknown),
            ("rejected_non_finite", c.rejected.non_finite),
            ("rejected_wrong_frame", c.rejected.wrong_frame),
            ("rejected_malformed", c.rejected.malformed),
            ("rejected_out_of_order", c.rejected.out_of_order),
            ("rejected_leader_poses", c.leader_rejected),
        ];
        status_array(
            STATUS_NAME,
            &self.hardware_id,
            diagnostics_header(stamp),
            u8::from(rejected > 0),
            format!("{} scored, {rejected} keypoints rejected", c.scored),
            counter_values(&values),
        )
    }
}

#[cfg(test)]
mod tests {
    use drivers_ros::params::{MapParams, ParamValue};

    use super::*;
    use crate::qos::Reliability;

    fn run() -> RulaRun {
        RulaRun::new(
            &RulaParams::from_source(&MapParams::new()).unwrap(),
            "/rula",
        )
        .unwrap()
    }

    fn time(ns: u64) -> msg::Time {
        msg::Time::from_nanos(ns)
    }

    fn keypoints(ns: u64, points: [[f64; 3]; 3]) -> msg::PoseArray {
        msg::PoseArray {
            header: msg::Header {
                stamp: time(ns),
                frame_id: "operator_body".into(),
            },
            poses: points
                .iter()
                .map(|p| msg::Pose {
                    position: msg::Point {
                        x: p[0],
                        y: p[1],
                        z: p[2],
                    },
                    orientation: msg::Quaternion::default(),
                })
                .collect(),
        }
    }

    fn handle(yaw_deg: f64, ns: u64) -> msg::PoseStamped {
        let half = yaw_deg.to_radians() / 2.0;
        msg::PoseStamped {
            header: msg::Header {
                stamp: time(ns),
                frame_id: "leader_base".into(),
            },
            pose: msg::Pose {
                position: msg::Point::default(),
                orientation: msg::Quaternion {
                    x: 0.0,
                    y: 0.0,
                    z: half.sin(),
                    w: half.cos(),
                },
            },
        }
    }

    fn values(a: &msg::DiagnosticArray) -> Vec<(&str, &str)> {
        a.status[0]
            .values
            .iter()
            .map(|kv| (kv.key.as_str(), kv.value.as_str()))
            .collect()
    }

    #[test]
    fn default_qos_streams_in_best_effort_and_outputs_reliable() {
        let q = RulaQos::from_source(&MapParams::new()).unwrap();
        assert_eq!(q.keypoints.reliability, Reliability::BestEffort);
        assert_eq!(q.leader.reliability, Reliability::BestEffort);
        assert_eq!(q.rula.reliability, Reliability::Reliable);
        assert_eq!(q.rula_score.reliability, Reliability::Reliable);
        let set = MapParams::new().with(
            "qos.keypoints.reliability",
            ParamValue::String("reliable".into()),
        );
        assert_eq!(
            RulaQos::from_source(&set).unwrap().keypoints.reliability,
            Reliability::Reliable
        );
    }

    #[test]
    fn a_raised_arm_scores_as_the_worksheet_and_every_component_is_sent() {
        let mut r = run();
        // Handle yawed 20°: past ±15°, wrist 3 (RULA worksheet step 3).
        r.leader(&handle(20.0, 1), Stamp::from_nanos(1), 1).unwrap();
        // Upper arm 60° forward (45–90° flexion: 3), elbow straight (bend 0°: 2).
        let (s, c) = (60f64.to_radians().sin(), 60f64.to_radians().cos());
        let m = keypoints(
            2,
            [
                [0.0, 0.0, 0.0],
                [0.0, 0.3 * s, -0.3 * c],
                [0.0, 0.59 * s, -0.59 * c],
            ],
        );
        let out = r.keypoints(&m, 2).unwrap();
        // Table A: upper arm 3, lower arm 2, wrist 3, twist 1 → 4 (investigate: WARN).
        assert_eq!(out.score, Some(msg::UInt8 { data: 4 }));
        assert_eq!(out.rula.header, m.header);
        assert_eq!(out.rula.status[0].level, 1);
        assert_eq!(out.rula.status[0].message, "arm-only RULA 4");
        let v = values(&out.rula);
        assert_eq!(v.len(), 12);
        assert_eq!(&v[..2], &[("score", "4"), ("upper_arm", "3")]);
        assert!(v.contains(&("wrist", "3")));
        assert!(v.contains(&("shoulder_pitch_deg", "60.000")));
        assert!(v.contains(&("elbow_bend_deg", "0.000")));
    }

    #[test]
    fn no_handle_pose_gives_an_unknown_score_and_no_uint8() {
        let mut r = run();
        let m = keypoints(2, [[0.0; 3], [0.0, 0.0, -0.3], [0.0, 0.29, -0.3]]);
        let out = r.keypoints(&m, 2).unwrap();
        assert_eq!(out.score, None);
        assert_eq!(
            out.rula.status[0].message,
            "score unknown: no leader pose received yet"
        );
        assert_eq!(r.counts().unknown, 1);
    }

    #[test]
    fn bad_messages_are_counted_by_reason_and_reported() {
        let mut r = run();
        r.leader(&handle(0.0, 1), Stamp::from_nanos(1), 1).unwrap();
        let mut nan = keypoints(2, [[0.0; 3], [0.0, 0.0, -0.3], [0.0, 0.29, -0.3]]);
        nan.poses[2].position.z = f64::NAN;
        assert_eq!(
            r.keypoints(&nan, 2).unwrap_err().to_string(),
            "poses[2].position.z is not finite"
        );
        let mut world = keypoints(3, [[0.0; 3], [0.0, 0.0, -0.3], [0.0, 0.29, -0.3]]);
        world.header.frame_id = "world".into();
        assert!(r.keypoints(&world, 3).is_err());
        let mut two = keypoints(4, [[0.0; 3], [0.0, 0.0, -0.3], [0.0, 0.29, -0.3]]);
        two.poses.pop();
        assert!(r.keypoints(&two, 4).is_err());
        let good = keypoints(5, [[0.0; 3], [0.0, 0.0, -0.3], [0.0, 0.29, -0.3]]);
        assert_eq!(r.keypoints(&good, 5).unwrap().score.unwrap().data, 1);
        assert!(r.keypoints(&good, 5).is_err(), "the same stamp again");
        let mut bad_handle = handle(0.0, 6);
        bad_handle.header.frame_id = "world".into();
        assert!(r.leader(&bad_handle, Stamp::from_nanos(6), 6).is_err());
        assert_eq!(
            r.counts(),
            RulaCounts {
                scored: 1,
                unknown: 0,
                rejected: GateRejections {
                    non_finite: 1,
                    wrong_frame: 1,
                    malformed: 1,
                    out_of_order: 1,
                },
                leader_rejected: 1,
            }
        );
        let d = r.diagnostics(time(7));
        assert_eq!(d.status[0].level, 1);
        assert_eq!(d.status[0].hardware_id, "/rula");
        assert!(values(&d).contains(&("rejected_non_finite", "1")));
        assert!(values(&d).contains(&("rejected_leader_poses", "1")));
    }
}
