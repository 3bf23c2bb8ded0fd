//! The teleoperation thesis's arm-only RULA (its Appendix A), used for the Ergonomic Workspace.
//!
//! Frame: the shoulder at the origin, x lateral (positive away from the body for the
//! arm in question; mirror x for the other arm), y forward, z up, metres.
//! The score is RULA Table A alone (1..=9): muscle use and force are left out, as in
//! the thesis. Wrist angles come from the leader handle's yaw (wrist score) and roll
//! (wrist twist).
//!
//! Corrections to the source (see the spec): the thesis prints
//! `atan2(x_elbow, -z_elbow)` for the shoulder pitch while its text says "y and z";
//! pitch is the forward angle, `atan2(y_elbow, -z_elbow)`.
//!
//! ```
//! use rula_core::arm::{score_arm, ArmPosture, ArmRulaSettings};
//! use rula_core::nalgebra::Point3;
//!
//! // Upper arm hanging straight down, forearm forward and level: the textbook good posture.
//! let posture = ArmPosture::try_new(
//!     Point3::new(0.0, 0.0, -0.30),
//!     Point3::new(0.0, 0.29, -0.30),
//!     0.0,
//!     0.0,
//! )?;
//! let rula = score_arm(&posture, &ArmRulaSettings::default());
//! assert_eq!(rula.score, 1);
//! assert!((rula.elbow_bend_deg - 90.0).abs() < 1e-9);
//! # Ok::<(), rula_core::RulaError>(())
//! ```

use nalgebra::Point3;

use crate::bands::{above, within};
use crate::error::{RulaError, check, check_order};
use crate::tables::rula_table_a;

/// Thresholds of the arm-only RULA. `Default` gives the thesis's values.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(default, deny_unknown_fields))]
pub struct ArmRulaSettings {
    /// Shoulder pitch within `[-pitch_neutral_deg, pitch_neutral_deg]` scores 1; below it, 2. Default 20.
    pub pitch_neutral_deg: f64,
    /// Pitch in `(pitch_neutral_deg, pitch_moderate_deg]` scores 2. Default 45.
    pub pitch_moderate_deg: f64,
    /// Pitch in `(pitch_moderate_deg, pitch_severe_deg]` scores 3; above it, 4. Default 90.
    pub pitch_severe_deg: f64,
    /// Abduction below this adds 0, otherwise +1. Default 20.
    pub abduction_deg: f64,
    /// Elbow bend (0 = straight arm) in `[elbow_min_deg, elbow_max_deg]` scores 1, else 2. Default 60.
    pub elbow_min_deg: f64,
    /// Upper end of the good elbow band. Default 100.
    pub elbow_max_deg: f64,
    /// Wrist x below this (across the midline) adds +1 to the lower arm. Default −0.15 m.
    pub wrist_x_min_m: f64,
    /// Wrist x above this (out to the side) adds +1 to the lower arm. Default 0.10 m.
    pub wrist_x_max_m: f64,
    /// Handle yaw within `±wrist_yaw_neutral_deg` gives wrist score 1. Default 5.
    pub wrist_yaw_neutral_deg: f64,
    /// Handle yaw within `±wrist_yaw_limit_deg` gives 2, beyond it 3. Default 15.
    pub wrist_yaw_limit_deg: f64,
    /// Handle roll within `±wrist_roll_limit_deg` gives twist 1, beyond it 2. Default 15.
    pub wrist_roll_limit_deg: f64,
}

impl Default for ArmRulaSettings {
    fn default() -> Self {
        Self {
            pitch_neutral_deg: 20.0,
            pitch_moderate_deg: 45.0,
            pitch_severe_deg: 90.0,
            abduction_deg: 20.0,
            elbow_min_deg: 60.0,
            elbow_max_deg: 100.0,
            wrist_x_min_m: -0.15,
            wrist_x_max_m: 0.10,
            wrist_yaw_neutral_deg: 5.0,
            wrist_yaw_limit_deg: 15.0,
            wrist_roll_limit_deg: 15.0,
        }
    }
}

impl ArmRulaSettings {
    /// Checks that every threshold is finite, in range and ordered.
    ///
    /// # Errors
    /// [`RulaError`] naming the first offending setting and its allowed range.
    pub fn validate(&self) -> Result<(), RulaError> {
        check("pitch_neutral_deg", self.pitch_neutral_deg, 0.0, 180.0)?;
        check("pitch_moderate_deg", self.pitch_moderate_deg, 0.0, 180.0)?;
        check("pitch_severe_deg", self.pitch_severe_deg, 0.0, 180.0)?;
        check_order(
            "pitch_moderate_deg",
            self.pitch_moderate_deg,
            "pitch_neutral_deg",
            self.pitch_neutral_deg,
        )?;
        check_order(
            "pitch_severe_deg",
            self.pitch_severe_deg,
            "pitch_moderate_deg",
            self.pitch_moderate_deg,
        )?;
        check("abduction_deg", self.abduction_deg, 0.0, 180.0)?;
        check("elbow_min_deg", self.elbow_min_deg, 0.0, 180.0)?;
        check("elbow_max_deg", self.elbow_max_deg, 0.0, 180.0)?;
        check_order(
            "elbow_max_deg",
            self.elbow_max_deg,
            "elbow_min_deg",
            self.elbow_min_deg,
        )?;
        check("wrist_x_min_m", self.wrist_x_min_m, -2.0, 2.0)?;
        check("wrist_x_max_m", self.wrist_x_max_m, -2.0, 2.0)?;
        check_order(
            "wrist_x_max_m",
            self.wrist_x_max_m,
            "wrist_x_min_m",
            self.wrist_x_min_m,
        )?;
        check(
            "wrist_yaw_neutral_deg",
            self.wrist_yaw_neutral_deg,
            0.0,
            180.0,
        )?;
        check("wrist_yaw_limit_deg", self.wrist_yaw_limit_deg, 0.0, 180.0)?;
        check_order(
            "wrist_yaw_limit_deg",
            self.wrist_yaw_limit_deg,
            "wrist_yaw_neutral_deg",
            self.wrist_yaw_neutral_deg,
        )?;
        check(
            "wrist_roll_limit_deg",
            self.wrist_roll_limit_deg,
            0.0,
            180.0,
        )?;
        Ok(())
    }

    /// Upper-arm score from the shoulder angles: pitch band plus the abduction adjustment.
    ///
    /// Assumes finite angles (NaN scores as the worst band).
    #[inline]
    #[must_use]
    pub fn upper_arm(&self, angles: ShoulderAngles) -> UpperArmScore {
        let pitch = if angles.pitch_deg < -self.pitch_neutral_deg {
            2
        } else {
            above(
                angles.pitch_deg,
                &[
                    self.pitch_neutral_deg,
                    self.pitch_moderate_deg,
                    self.pitch_severe_deg,
                ],
                1,
            )
        };
        // NaN compares false, so it gets the +1 (the worse answer).
        let abduction = if angles.abduction_deg < self.abduction_deg {
            0
        } else {
            1
        };
        UpperArmScore {
            pitch,
            abduction,
            total: pitch + abduction,
        }
    }

    /// Lower-arm score: elbow-bend band plus the midline/side adjustment from the wrist's x.
    #[inline]
    #[must_use]
    pub fn lower_arm(&self, elbow_bend_deg: f64, wrist_x_m: f64) -> LowerArmScore {
        let bend = if within(elbow_bend_deg, self.elbow_min_deg, self.elbow_max_deg) {
            1
        } else {
            2
        };
        let midline = u8::from(!within(wrist_x_m, self.wrist_x_min_m, self.wrist_x_max_m));
        LowerArmScore {
            bend,
            midline,
            total: bend + midline,
        }
    }

    /// Wrist score (1..=3) from the handle's yaw.
    #[inline]
    #[must_use]
    pub fn wrist(&self, handle_yaw_deg: f64) -> u8 {
        let yaw = handle_yaw_deg.abs();
        above(
            yaw,
            &[self.wrist_yaw_neutral_deg, self.wrist_yaw_limit_deg],
            1,
        )
    }

    /// Wrist-twist score (1..=2) from the handle's roll.
    #[inline]
    #[must_use]
    pub fn wrist_twist(&self, handle_roll_deg: f64) -> u8 {
        above(handle_roll_deg.abs(), &[self.wrist_roll_limit_deg], 1)
    }
}

/// Shoulder angles derived from the elbow position.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct ShoulderAngles {
    /// Forward pitch, `atan2(y_elbow, -z_elbow)`, degrees (flexion positive).
    pub pitch_deg: f64,
    /// Abduction, `atan2(x_elbow, -z_elbow)`, degrees (away from the body positive).
    pub abduction_deg: f64,
}

/// Shoulder pitch and abduction of an elbow position in the shoulder frame.
#[inline]
#[must_use]
pub fn shoulder_angles(elbow_in_shoulder_m: &Point3<f64>) -> ShoulderAngles {
    let e = elbow_in_shoulder_m;
    // `+ 0.0` turns −0.0 into +0.0: with the elbow exactly level (z = 0) and no lateral
    // offset, atan2(0, −0) would read as 180° of abduction.
    let down = -e.z + 0.0;
    ShoulderAngles {
        pitch_deg: (e.y + 0.0).atan2(down).to_degrees(),
        abduction_deg: (e.x + 0.0).atan2(down).to_degrees(),
    }
}

/// Elbow bend in degrees: the angle between the upper-arm direction (shoulder → elbow)
/// and the forearm (elbow → wrist); 0 is a straight arm. Zero-length segments give 0.
#[inline]
#[must_use]
pub fn elbow_bend_deg(elbow_in_shoulder_m: &Point3<f64>, wrist_in_shoulder_m: &Point3<f64>) -> f64 {
    let upper = elbow_in_shoulder_m.coords;
    let fore = wrist_in_shoulder_m - elbow_in_shoulder_m;
    let norms = upper.norm() * fore.norm();
    if norms <= f64::MIN_POSITIVE {
        return 0.0;
    }
    // atan2 of |u × f| and u · f is accurate near 0° and 180°, where acos is not.
    upper
        .cross(&fore)
        .norm()
        .atan2(upper.dot(&fore))
        .to_degrees()
}

/// Upper-arm score and its parts.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct UpperArmScore {
    /// Pitch band score, 1..=4.
    pub pitch: u8,
    /// Abduction adjustment, 0 or 1.
    pub abduction: u8,
    /// Sum, 1..=5.
    pub total: u8,
}

/// Lower-arm score and its parts.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct LowerArmScore {
    /// Elbow-bend band score, 1 or 2.
    pub bend: u8,
    /// Across-the-midline or out-to-the-side adjustment, 0 or 1.
    pub midline: u8,
    /// Sum, 1..=3.
    pub total: u8,
}

/// A validated arm posture for the arm-only RULA.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(
    feature = "serde",
    serde(try_from = "ArmPostureFields", into = "ArmPostureFields")
)]
pub struct ArmPosture {
    elbow_in_shoulder_m: Point3<f64>,
    wrist_in_shoulder_m: Point3<f64>,
    handle_yaw_deg: f64,
    handle_roll_deg: f64,
}

/// The serialized form of [`ArmPosture`], validated on the way in.
#[cfg(feature = "serde")]
#[derive(serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
struct ArmPostureFields {
    elbow_in_shoulder_m: [f64; 3],
    wrist_in_shoulder_m: [f64; 3],
    #[serde(default)]
    handle_yaw_deg: f64,
    #[serde(default)]
    handle_roll_deg: f64,
}

#[cfg(feature = "serde")]
impl TryFrom<ArmPostureFields> for ArmPosture {
    type Error = RulaError;
    fn try_from(f: ArmPostureFields) -> Result<Self, RulaError> {
        ArmPosture::try_new(
            f.elbow_in_shoulder_m.into(),
            f.wrist_in_shoulder_m.into(),
            f.handle_yaw_deg,
            f.handle_roll_deg,
        )
    }
}

#[cfg(feature = "serde")]
impl From<ArmPosture> for ArmPostureFields {
    fn from(p: ArmPosture) -> Self {
        Self {
            elbow_in_shoulder_m: p.elbow_in_shoulder_m.coords.into(),
            wrist_in_shoulder_m: p.wrist_in_shoulder_m.coords.into(),
            handle_yaw_deg: p.handle_yaw_deg,
            handle_roll_deg: p.handle_roll_deg,
        }
    }
}

/// Longest limb segment accepted, metres (a generous bound on human arms).
const MAX_SEGMENT_M: f64 = 2.0;
/// Shortest limb segment accepted, metres.
const MIN_SEGMENT_M: f64 = 1e-6;

impl ArmPosture {
    /// Validates an arm posture.
    ///
    /// # Errors
    /// [`RulaError`] for non-finite values, segments longer than 2 m, coincident points,
    /// or handle angles outside ±180°.
    pub fn try_new(
        elbow_in_shoulder_m: Point3<f64>,
        wrist_in_shoulder_m: Point3<f64>,
        handle_yaw_deg: f64,
        handle_roll_deg: f64,
    ) -> Result<Self, RulaError> {
        let names_e = [
            "elbow_in_shoulder_m.x",
            "elbow_in_shoulder_m.y",
            "elbow_in_shoulder_m.z",
        ];
        let names_w = [
            "wrist_in_shoulder_m.x",
            "wrist_in_shoulder_m.y",
            "wrist_in_shoulder_m.z",
        ];
        for i in 0..3 {
            check(
                names_e[i],
                elbow_in_shoulder_m[i],
                -MAX_SEGMENT_M,
                MAX_SEGMENT_M,
            )?;
            check(
                names_w[i],
                wrist_in_shoulder_m[i],
                -2.0 * MAX_SEGMENT_M,
                2.0 * MAX_SEGMENT_M,
            )?;
        }
        check("handle_yaw_deg", handle_yaw_deg, -180.0, 180.0)?;
        check("handle_roll_deg", handle_roll_deg, -180.0, 180.0)?;
        let upper_m = elbow_in_shoulder_m.coords.norm();
        if upper_m < MIN_SEGMENT_M {
            return Err(RulaError::Degenerate {
                field: "upper_arm",
                first: "shoulder",
                second: "elbow_in_shoulder_m",
            });
        }
        check("upper_arm_length_m", upper_m, MIN_SEGMENT_M, MAX_SEGMENT_M)?;
        let fore_m = (wrist_in_shoulder_m - elbow_in_shoulder_m).norm();
        if fore_m < MIN_SEGMENT_M {
            return Err(RulaError::Degenerate {
                field: "forearm",
                first: "elbow_in_shoulder_m",
                second: "wrist_in_shoulder_m",
            });
        }
        check("forearm_length_m", fore_m, MIN_SEGMENT_M, MAX_SEGMENT_M)?;
        Ok(Self {
            elbow_in_shoulder_m,
            wrist_in_shoulder_m,
            handle_yaw_deg,
            handle_roll_deg,
        })
    }

    /// Elbow position in the shoulder frame, metres.
    #[must_use]
    pub fn elbow_in_shoulder_m(&self) -> Point3<f64> {
        self.elbow_in_shoulder_m
    }

    /// Wrist position in the shoulder frame, metres.
    #[must_use]
    pub fn wrist_in_shoulder_m(&self) -> Point3<f64> {
        self.wrist_in_shoulder_m
    }

    /// Handle yaw, degrees (drives the wrist score).
    #[must_use]
    pub fn handle_yaw_deg(&self) -> f64 {
        self.handle_yaw_deg
    }

    /// Handle roll, degrees (drives the wrist twist).
    #[must_use]
    pub fn handle_roll_deg(&self) -> f64 {
        self.handle_roll_deg
    }
}

/// The arm-only RULA with its full breakdown.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct ArmRula {
    /// Shoulder pitch and abduction.
    pub angles: ShoulderAngles,
    /// Elbow bend, degrees (0 = straight).
    pub elbow_bend_deg: f64,
    /// Upper-arm score and parts.
    pub upper_arm: UpperArmScore,
    /// Lower-arm score and parts.
    pub lower_arm: LowerArmScore,
    /// Wrist score, 1..=3.
    pub wrist: u8,
    /// Wrist-twist score, 1..=2.
    pub wrist_twist: u8,
    /// RULA Table A value, 1..=9: the arm-only score.
    pub score: u8,
}

/// Scores an arm posture with the arm-only RULA.
#[must_use]
pub fn score_arm(posture: &ArmPosture, settings: &ArmRulaSettings) -> ArmRula {
    let angles = shoulder_angles(&posture.elbow_in_shoulder_m);
    let elbow_bend_deg = elbow_bend_deg(&posture.elbow_in_shoulder_m, &posture.wrist_in_shoulder_m);
    let upper_arm = settings.upper_arm(angles);
    let lower_arm = settings.lower_arm(elbow_bend_deg, posture.wrist_in_shoulder_m.x);
    let wrist = settings.wrist(posture.handle_yaw_deg);
    let wrist_twist = settings.wrist_twist(posture.handle_roll_deg);
    // Every component is within the table by construction (upper ≤ 5, lower ≤ 3,
    // wrist ≤ 3, twist ≤ 2); 9 is the table's maximum should that ever change.
    let score = rula_table_a(upper_arm.total, lower_arm.total, wrist, wrist_twist).unwrap_or(9);
    ArmRula {
        angles,
        elbow_bend_deg,
        upper_arm,
        lower_arm,
        wrist,
        wrist_twist,
        score,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn settings() -> ArmRulaSettings {
        ArmRulaSettings::default()
    }

    #[test]
    fn pitch_bands_follow_the_thesis() {
        let s = settings();
        let up = |pitch_deg| {
            s.upper_arm(ShoulderAngles {
                pitch_deg,
                abduction_deg: 0.0,
            })
            .pitch
        };
        assert_eq!(up(-20.0), 1);
        assert_eq!(up(-20.001), 2);
        assert_eq!(up(20.0), 1);
        assert_eq!(up(20.001), 2);
        assert_eq!(up(45.0), 2);
        assert_eq!(up(45.001), 3);
        assert_eq!(up(90.0), 3);
        assert_eq!(up(90.001), 4);
        assert_eq!(up(-120.0), 2);
    }

    #[test]
    fn abduction_adds_one_from_twenty_degrees() {
        let s = settings();
        let ab = |abduction_deg| {
            s.upper_arm(ShoulderAngles {
                pitch_deg: 0.0,
                abduction_deg,
            })
            .abduction
        };
        assert_eq!(ab(19.999), 0);
        assert_eq!(ab(20.0), 1);
        assert_eq!(ab(-40.0), 0);
    }

    #[test]
    fn lower_arm_bands_and_midline() {
        let s = settings();
        assert_eq!(s.lower_arm(60.0, 0.0).total, 1);
        assert_eq!(s.lower_arm(59.999, 0.0).total, 2);
        assert_eq!(s.lower_arm(100.0, 0.0).total, 1);
        assert_eq!(s.lower_arm(100.001, 0.0).total, 2);
        assert_eq!(s.lower_arm(80.0, 0.10).total, 1);
        assert_eq!(s.lower_arm(80.0, 0.1001).total, 2);
        assert_eq!(s.lower_arm(80.0, -0.15).total, 1);
        assert_eq!(s.lower_arm(80.0, -0.1501).total, 2);
        assert_eq!(s.lower_arm(10.0, 0.3).total, 3);
    }

    #[test]
    fn wrist_scores_from_the_handle() {
        let s = settings();
        assert_eq!(s.wrist(5.0), 1);
        assert_eq!(s.wrist(-5.001), 2);
        assert_eq!(s.wrist(15.0), 2);
        assert_eq!(s.wrist(15.001), 3);
        assert_eq!(s.wrist_twist(-15.0), 1);
        assert_eq!(s.wrist_twist(15.001), 2);
    }

    #[test]
    fn pitch_is_the_forward_angle_not_the_lateral_one() {
        // Elbow forward (y) and down: pitch 45°, abduction 0 — the thesis's printed
        // formula would have given pitch 0 here.
        let a = shoulder_angles(&Point3::new(0.0, 0.2, -0.2));
        assert!((a.pitch_deg - 45.0).abs() < 1e-12);
        assert!(a.abduction_deg.abs() < 1e-12);
        let b = shoulder_angles(&Point3::new(0.2, 0.0, -0.2));
        assert!(b.pitch_deg.abs() < 1e-12);
        assert!((b.abduction_deg - 45.0).abs() < 1e-12);
    }

    #[test]
    fn elbow_bend_is_zero_for_a_straight_arm_and_accurate_near_it() {
        let e = Point3::new(0.0, 0.0, -0.3);
        assert!(elbow_bend_deg(&e, &Point3::new(0.0, 0.0, -0.59)).abs() < 1e-12);
        let w = Point3::new(0.0, 0.29 * 1e-4_f64.sin(), -0.3 - 0.29 * 1e-4_f64.cos());
        assert!((elbow_bend_deg(&e, &w) - 1e-4_f64.to_degrees()).abs() < 1e-9);
    }

    #[test]
    fn rula_one_exactly_when_both_arm_parts_score_one() {
        let s = settings();
        for (elbow, wrist, expected) in [
            ([0.0, 0.0, -0.3], [0.0, 0.29, -0.3], 1),
            ([0.0, 0.0, -0.3], [0.0, 0.0, -0.59], 2),
            ([0.0, 0.3, 0.0], [0.0, 0.59, 0.0], 3),
        ] {
            let p = ArmPosture::try_new(elbow.into(), wrist.into(), 0.0, 0.0).unwrap();
            let r = score_arm(&p, &s);
            assert_eq!(
                r.score == 1,
                r.upper_arm.total == 1 && r.lower_arm.total == 1
            );
            assert_eq!(r.score, expected, "{r:?}");
        }
    }

    #[test]
    fn invalid_postures_are_rejected_with_the_field() {
        let e = ArmPosture::try_new(
            Point3::new(f64::NAN, 0.0, -0.3),
            Point3::new(0.0, 0.3, -0.3),
            0.0,
            0.0,
        )
        .unwrap_err();
        assert!(e.to_string().contains("elbow_in_shoulder_m.x"), "{e}");
        let e = ArmPosture::try_new(Point3::origin(), Point3::new(0.0, 0.3, -0.3), 0.0, 0.0)
            .unwrap_err();
        assert!(matches!(
            e,
            RulaError::Degenerate {
                field: "upper_arm",
                ..
            }
        ));
        let e = ArmPosture::try_new(
            Point3::new(0.0, 0.0, -0.3),
            Point3::new(0.0, 0.3, -0.3),
            200.0,
            0.0,
        )
        .unwrap_err();
        assert!(e.to_string().contains("handle_yaw_deg"), "{e}");
    }

    #[test]
    fn settings_validation_names_the_field() {
        let s = ArmRulaSettings {
            elbow_max_deg: 50.0,
            ..ArmRulaSettings::default()
        };
        let e = s.validate().unwrap_err();
        assert!(e.to_string().contains("elbow_max_deg"), "{e}");
        assert!(ArmRulaSettings::default().validate().is_ok());
    }
}
