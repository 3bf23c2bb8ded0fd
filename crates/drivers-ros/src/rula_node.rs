//! The RULA node's ROS-free core: the operator's arm keypoints and the leader handle's rotation
//! in, the arm-only RULA (rula-core, the thesis's Appendix A) with its components out.
//!
//! Keypoints arrive as a `geometry_msgs/PoseArray` of exactly three poses, shoulder, elbow and
//! wrist, whose positions are in the operator's body frame (`~keypoints_frame`: x lateral,
//! y forward, z up, metres; orientations are ignored). The pose-detection side (depth-pose)
//! does the camera-to-body transform. The wrist and wrist-twist scores come from the handle's
//! yaw and roll (the thesis's choice), so a score needs a recent leader pose: without one the
//! node says the score is unknown instead of inventing a neutral wrist.

use nalgebra::Point3;
use rula_core::arm::{ArmPosture, ArmRula, ArmRulaSettings, score_arm};

use crate::Error;
use crate::gate::{
    PoseGate, PoseGateSettings, PoseInput, Rejection, Stamp, StampOrder, StampSource, check_stamp,
};
use crate::params::{self, ParamSource};

/// Which arm the keypoints belong to.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Side {
    /// The right arm: x is positive away from the body. The default.
    Right,
    /// The left arm: x is mirrored before scoring.
    Left,
}

/// The RULA node's parameters.
#[derive(Debug, Clone, PartialEq)]
pub struct RulaParams {
    /// `~keypoints_frame`: the only accepted `frame_id` of keypoints. Default `"operator_body"`.
    pub keypoints_frame: String,
    /// `~leader_frame`: the only accepted `frame_id` of handle poses. Default `"leader_base"`.
    pub leader_frame: String,
    /// `~arm`: `right` (default) or `left`.
    pub side: Side,
    /// `~handle_timeout_s`: a handle pose older than this is not used. Default 0.5 s; allowed
    /// 0.001 to 60.
    pub handle_timeout_s: f64,
    /// Thresholds: [`ArmRulaSettings::default`] (the thesis's values).
    pub settings: ArmRulaSettings,
}

impl RulaParams {
    /// Reads and validates the parameters.
    ///
    /// # Errors
    ///
    /// [`Error::InvalidParameter`] naming the first bad parameter.
    pub fn from_source(p: &dyn ParamSource) -> Result<Self, Error> {
        Ok(Self {
            keypoints_frame: params::string(p, "~keypoints_frame", "operator_body")?,
            leader_frame: params::string(p, "~leader_frame", "leader_base")?,
            side: match params::choice(p, "~arm", &["right", "left"])? {
                "left" => Side::Left,
                _ => Side::Right,
            },
            handle_timeout_s: params::f64_in(p, "~handle_timeout_s", 0.5, 0.001, 60.0)?,
            settings: ArmRulaSettings::default(),
        })
    }
}

/// A `geometry_msgs/PoseArray` of keypoints as plain data.
#[derive(Debug, Clone, Copy)]
pub struct KeypointsInput<'a> {
    /// `header.stamp`.
    pub stamp: Stamp,
    /// `header.frame_id`.
    pub frame_id: &'a str,
    /// The poses' positions, m.
    pub points_m: &'a [[f64; 3]],
}

/// What one keypoints message gave.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum RulaOutcome {
    /// The arm-only RULA.
    Scored(ArmRula),
    /// The wrist scores are unknown: no handle pose within the timeout.
    HandleUnknown {
        /// Age of the newest handle pose, s (`None`: none received).
        age_s: Option<f64>,
    },
}

/// Validation and scoring.
#[derive(Debug)]
pub struct RulaCore {
    params: RulaParams,
    handle_gate: PoseGate,
    keypoint_order: StampOrder,
    handle: Option<(f64, f64, u64)>,
}

impl RulaCore {
    /// A core with no handle pose yet.
    ///
    /// # Errors
    ///
    /// [`Error::InvalidParameter`] when the RULA thresholds are inconsistent.
    pub fn new(params: &RulaParams) -> Result<Self, Error> {
        params
            .settings
            .validate()
            .map_err(|e| Error::invalid("rula settings", "inconsistent", e.to_string()))?;
        Ok(Self {
            params: params.clone(),
            handle_gate: PoseGate::new(PoseGateSettings {
                frame_id: params.leader_frame.clone(),
                quaternion_tolerance: 1e-3,
                stamp_source: StampSource::Header,
            }),
            keypoint_order: StampOrder::default(),
            handle: None,
        })
    }

    /// Takes a handle pose that arrived at `arrived_ns` (monotonic).
    ///
    /// # Errors
    ///
    /// The [`Rejection`]; the message is ignored.
    pub fn handle(
        &mut self,
        msg: &PoseInput<'_>,
        received: Stamp,
        arrived_ns: u64,
    ) -> Result<(), Rejection> {
        let accepted = self.handle_gate.accept(msg, received)?;
        // The handle's angles (pitch about x, roll about y, yaw about z) as the controller reads
        // them (`LeaderSample::rotation_angles_rad`).
        let (_, roll, yaw) = accepted.pose.rotation.euler_angles();
        self.handle = Some((yaw.to_degrees(), roll.to_degrees(), arrived_ns));
        Ok(())
    }

    /// Scores one keypoints message at `now_ns` (monotonic).
    ///
    /// # Errors
    ///
    /// The [`Rejection`]: wrong frame, not three points, non-finite values, a stamp not later
    /// than the last, or a posture rula-core refuses (coincident points, segments over 2 m).
    pub fn keypoints(
        &mut self,
        msg: &KeypointsInput<'_>,
        now_ns: u64,
    ) -> Result<RulaOutcome, Rejection> {
        const FIELDS: [&str; 9] = [
            "poses[0].position.x",
            "poses[0].position.y",
            "poses[0].position.z",
            "poses[1].position.x",
            "poses[1].position.y",
            "poses[1].position.z",
            "poses[2].position.x",
            "poses[2].position.y",
            "poses[2].position.z",
        ];
        if msg.points_m.len() != 3 {
            return Err(Rejection::WrongLength {
                field: "poses",
                found: msg.points_m.len(),
                expected: 3,
            });
        }
        for (i, point) in msg.points_m.iter().enumerate() {
            for (j, v) in point.iter().enumerate() {
                if !v.is_finite() {
                    return Err(Rejection::NonFinite {
                        field: FIELDS[3 * i + j],
                    });
                }
            }
        }
        if msg.frame_id != self.params.keypoints_frame {
            return Err(Rejection::WrongFrame {
                expected: self.params.keypoints_frame.clone(),
                found: msg.frame_id.to_owned(),
            });
        }
        let stamp = check_stamp(msg.stamp)?;
        let mirror = match self.params.side {
            Side::Right => 1.0,
            Side::Left => -1.0,
        };
        let [s, e, w] = [msg.points_m[0], msg.points_m[1], msg.points_m[2]];
        let rel = |p: [f64; 3]| Point3::new(mirror * (p[0] - s[0]), p[1] - s[1], p[2] - s[2]);
        let Some((yaw_deg, roll_deg, arrived_ns)) = self.handle else {
            self.keypoint_order.accept(stamp)?;
            return Ok(RulaOutcome::HandleUnknown { age_s: None });
        };
        #[allow(clippy::cast_precision_loss, reason = "ages below days")]
        let age_s = now_ns.saturating_sub(arrived_ns) as f64 * 1e-9;
        let posture = ArmPosture::try_new(rel(e), rel(w), yaw_deg, roll_deg).map_err(|err| {
            Rejection::Implausible {
                reason: err.to_string(),
            }
        })?;
        self.keypoint_order.accept(stamp)?;
        if age_s > self.params.handle_timeout_s {
            return Ok(RulaOutcome::HandleUnknown { age_s: Some(age_s) });
        }
        Ok(RulaOutcome::Scored(score_arm(
            &posture,
            &self.params.settings,
        )))
    }
}

/// The score's components as `(key, value)` pairs, in the order of the thesis's Appendix D.
#[must_use]
pub fn components(r: &ArmRula) -> Vec<(String, String)> {
    vec![
        ("score".to_owned(), r.score.to_string()),
        ("upper_arm".to_owned(), r.upper_arm.total.to_string()),
        ("upper_arm_pitch".to_owned(), r.upper_arm.pitch.to_string()),
        (
            "upper_arm_abduction".to_owned(),
            r.upper_arm.abduction.to_string(),
        ),
        ("lower_arm".to_owned(), r.lower_arm.total.to_string()),
        ("lower_arm_bend".to_owned(), r.lower_arm.bend.to_string()),
        (
            "lower_arm_midline".to_owned(),
            r.lower_arm.midline.to_string(),
        ),
        ("wrist".to_owned(), r.wrist.to_string()),
        ("wrist_twist".to_owned(), r.wrist_twist.to_string()),
        (
            "shoulder_pitch_deg".to_owned(),
            format!("{:.3}", r.angles.pitch_deg),
        ),
        (
            "shoulder_abduction_deg".to_owned(),
            format!("{:.3}", r.angles.abduction_deg),
        ),
        (
            "elbow_bend_deg".to_owned(),
            format!("{:.3}", r.elbow_bend_deg),
        ),
    ]
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::params::MapParams;

    fn core() -> RulaCore {
        RulaCore::new(&RulaParams::from_source(&MapParams::new()).unwrap()).unwrap()
    }

    fn handle(core: &mut RulaCore, yaw_deg: f64, nanos: u64) {
        let q = nalgebra::UnitQuaternion::from_euler_angles(0.0, 0.0, yaw_deg.to_radians());
        let q = q.quaternion();
        let stamp = Stamp::from_nanos(nanos);
        let m = PoseInput {
            stamp,
            frame_id: "leader_base",
            position_m: [0.0; 3],
            orientation_xyzw: [q.i, q.j, q.k, q.w],
        };
        core.handle(&m, stamp, nanos).unwrap();
    }

    #[test]
    fn the_textbook_good_posture_scores_one() {
        let mut c = core();
        handle(&mut c, 0.0, 1);
        // Shoulder at (0.2, 0.1, 1.4) in the body frame; upper arm straight down 0.30 m,
        // forearm forward and level 0.29 m: every component 1 (RULA worksheet, step by step).
        let points = [[0.2, 0.1, 1.4], [0.2, 0.1, 1.1], [0.2, 0.39, 1.1]];
        let m = KeypointsInput {
            stamp: Stamp::from_nanos(2),
            frame_id: "operator_body",
            points_m: &points,
        };
        let RulaOutcome::Scored(r) = c.keypoints(&m, 2).unwrap() else {
            panic!("no score")
        };
        assert_eq!(
            (
                r.score,
                r.upper_arm.total,
                r.lower_arm.total,
                r.wrist,
                r.wrist_twist
            ),
            (1, 1, 1, 1, 1)
        );
        assert!((r.elbow_bend_deg - 90.0).abs() < 1e-9);
        assert_eq!(components(&r)[0], ("score".to_owned(), "1".to_owned()));
    }

    #[test]
    fn a_raised_arm_and_a_yawed_handle_score_higher() {
        let mut c = core();
        // Handle yawed 20°: past the ±15° wrist limit, wrist score 3.
        handle(&mut c, 20.0, 1);
        // Upper arm 60° forward (pitch band 45–90°: 3), elbow straight (bend 0°: 2).
        let (s60, c60) = (60f64.to_radians().sin(), 60f64.to_radians().cos());
        let points = [
            [0.0, 0.0, 0.0],
            [0.0, 0.3 * s60, -0.3 * c60],
            [0.0, 0.59 * s60, -0.59 * c60],
        ];
        let m = KeypointsInput {
            stamp: Stamp::from_nanos(2),
            frame_id: "operator_body",
            points_m: &points,
        };
        let RulaOutcome::Scored(r) = c.keypoints(&m, 2).unwrap() else {
            panic!("no score")
        };
        assert_eq!(r.upper_arm.pitch, 3);
        assert_eq!(r.lower_arm.bend, 2);
        assert_eq!(r.wrist, 3);
        // RULA Table A, upper arm 3, lower arm 2, wrist 3, twist 1: 4.
        assert_eq!(r.score, 4);
    }

    #[test]
    fn without_a_recent_handle_pose_the_score_is_unknown() {
        let mut c = core();
        let points = [[0.0, 0.0, 0.0], [0.0, 0.0, -0.3], [0.0, 0.29, -0.3]];
        let m = KeypointsInput {
            stamp: Stamp::from_nanos(2),
            frame_id: "operator_body",
            points_m: &points,
        };
        assert_eq!(
            c.keypoints(&m, 0).unwrap(),
            RulaOutcome::HandleUnknown { age_s: None }
        );
        handle(&mut c, 0.0, 1);
        let m = KeypointsInput {
            stamp: Stamp::from_nanos(3),
            ..m
        };
        assert!(matches!(
            c.keypoints(&m, 2_000_000_000).unwrap(),
            RulaOutcome::HandleUnknown { age_s: Some(_) }
        ));
    }

    #[test]
    fn bad_keypoints_are_rejected_one_reason_each() {
        let mut c = core();
        handle(&mut c, 0.0, 1);
        let two = [[0.0; 3], [0.0, 0.0, -0.3]];
        let m = KeypointsInput {
            stamp: Stamp::from_nanos(2),
            frame_id: "operator_body",
            points_m: &two,
        };
        assert_eq!(
            c.keypoints(&m, 2).unwrap_err().to_string(),
            "poses has 2 elements, expected 3"
        );
        let nan = [[0.0; 3], [0.0, f64::NAN, -0.3], [0.0, 0.29, -0.3]];
        let m = KeypointsInput {
            points_m: &nan,
            ..m
        };
        assert_eq!(
            c.keypoints(&m, 2).unwrap_err().to_string(),
            "poses[1].position.y is not finite"
        );
        let same = [[0.0; 3], [0.0; 3], [0.0, 0.29, -0.3]];
        let m = KeypointsInput {
            points_m: &same,
            ..m
        };
        assert!(matches!(
            c.keypoints(&m, 2),
            Err(Rejection::Implausible { .. })
        ));
        let good = [[0.0; 3], [0.0, 0.0, -0.3], [0.0, 0.29, -0.3]];
        let m = KeypointsInput {
            points_m: &good,
            ..m
        };
        assert!(c.keypoints(&m, 2).is_ok());
        assert!(
            matches!(c.keypoints(&m, 2), Err(Rejection::NotNewer { .. })),
            "repeat"
        );
    }

    #[test]
    fn the_left_arm_is_mirrored() {
        let params = RulaParams {
            side: Side::Left,
            ..RulaParams::from_source(&MapParams::new()).unwrap()
        };
        let mut c = RulaCore::new(&params).unwrap();
        handle(&mut c, 0.0, 1);
        // Elbow out to the left side (−x) by 30°: abduction for the left arm.
        let points = [[0.0; 3], [-0.15, 0.0, -0.26], [-0.15, 0.29, -0.26]];
        let m = KeypointsInput {
            stamp: Stamp::from_nanos(2),
            frame_id: "operator_body",
            points_m: &points,
        };
        let RulaOutcome::Scored(r) = c.keypoints(&m, 2).unwrap() else {
            panic!("no score")
        };
        assert!(r.angles.abduction_deg > 20.0, "{:?}", r.angles);
        assert_eq!(r.upper_arm.abduction, 1);
    }
}
