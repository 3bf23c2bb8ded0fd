//! Profiles: how measured joint angles (motion capture, IMUs) become REBA worksheet inputs.
//!
//! The worksheet asks yes/no questions ("twisted?", "abducted?") that an observer
//! answers by eye; measured data needs a threshold for each. A [`RebaProfile`] holds
//! those thresholds. Two are provided:
//!
//! - [`RebaProfile::standard`]: the published method with thresholds we chose for
//!   measured data (documented at each field).
//! - [`RebaProfile::imu_thesis`]: the IMU thesis's choices (its section 2.2.2 and
//!   Appendix I), with the bugs of its code fixed as the spec says:
//!   * its trunk adds +1 for twist and +1 for side bend, which can index past Table A;
//!     the published method gives one +1 ([`RebaTrunk::twisted_or_side_bent`]);
//!   * its left-leg branch tests the right knee; here each knee is tested;
//!   * its load bands leave exactly 10 kg unscored; the published bands are used;
//!   * its "upright" is exactly 0°; here it is [`RebaProfile::upright_tolerance_deg`]
//!     (0 in this profile, to stay faithful; raise it for real data).
//!
//! ```
//! use rula_core::reba::profile::*;
//!
//! let mut m = MeasuredPosture::neutral();
//! m.trunk_twist_deg = 3.0; // beyond the thesis's ±2°, inside the standard ±10°
//! let task = TaskInputs::default();
//! let thesis = RebaProfile::imu_thesis().posture(&m, &task)?;
//! let standard = RebaProfile::standard().posture(&m, &task)?;
//! assert!(thesis.trunk.twisted_or_side_bent);
//! assert!(!standard.trunk.twisted_or_side_bent);
//! # Ok::<(), rula_core::RulaError>(())
//! ```

use super::{
    Activity, Coupling, LegSupport, RebaArm, RebaLegs, RebaLoad, RebaNeck, RebaPosture, RebaScore,
    RebaSettings, RebaTrunk, score_reba,
};
use crate::error::{RulaError, check};

/// One arm's measured angles, degrees.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(deny_unknown_fields))]
pub struct MeasuredArm {
    /// Shoulder flexion (positive) or extension (negative) (MVNX jShoulder Z).
    pub shoulder_flexion_deg: f64,
    /// Shoulder abduction (MVNX jShoulder X).
    pub shoulder_abduction_deg: f64,
    /// Elbow flexion, 0 = straight (MVNX jElbow Z).
    pub elbow_flexion_deg: f64,
    /// Wrist flexion (positive) or extension (negative) (MVNX jWrist Z).
    pub wrist_flexion_deg: f64,
    /// Wrist radial/ulnar deviation (MVNX jWrist X).
    pub wrist_deviation_deg: f64,
    /// Wrist (forearm) twist (MVNX jWrist Y).
    pub wrist_twist_deg: f64,
}

/// A posture as measured by a motion-capture system, degrees.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(deny_unknown_fields))]
pub struct MeasuredPosture {
    /// Neck flexion (MVNX jC1Head Z).
    pub neck_flexion_deg: f64,
    /// Neck lateral bend (MVNX jC1Head X).
    pub neck_lateral_bend_deg: f64,
    /// Neck axial twist (MVNX jC1Head Y).
    pub neck_twist_deg: f64,
    /// Trunk flexion from the vertical.
    pub trunk_flexion_deg: f64,
    /// Trunk lateral bend (MVNX jL1T12 X).
    pub trunk_lateral_bend_deg: f64,
    /// Trunk axial twist (MVNX jL1T12 Y).
    pub trunk_twist_deg: f64,
    /// Left knee flexion (MVNX jLeftKnee Z).
    pub left_knee_flexion_deg: f64,
    /// Right knee flexion (MVNX jRightKnee Z).
    pub right_knee_flexion_deg: f64,
    /// Left arm.
    pub left_arm: MeasuredArm,
    /// Right arm.
    pub right_arm: MeasuredArm,
}

impl MeasuredPosture {
    /// Standing straight, arms hanging with the elbows at 80°.
    #[must_use]
    pub fn neutral() -> Self {
        let arm = MeasuredArm {
            elbow_flexion_deg: 80.0,
            ..MeasuredArm::default()
        };
        Self {
            left_arm: arm,
            right_arm: arm,
            ..Self::default()
        }
    }
}

/// What the worker does, as opposed to how they stand: the user's inputs.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(default, deny_unknown_fields))]
pub struct TaskInputs {
    /// Load handled.
    pub load: RebaLoad,
    /// Coupling.
    pub coupling: Coupling,
    /// Activity.
    pub activity: Activity,
    /// Weight bearing (used by the worse-knee rule; the thesis's per-leg rule derives it).
    pub leg_support: LegSupport,
    /// Sitting.
    pub sitting: bool,
}

impl TaskInputs {
    /// Checks the numbers: the load ([`super::RebaLoad::validate`], which
    /// [`super::RebaPosture::validate`] applies to every posture scored with these inputs).
    ///
    /// # Errors
    /// [`RulaError`] naming the field (`load.load_kg`) and its range.
    pub fn validate(&self) -> Result<(), RulaError> {
        self.load.validate()
    }
}

/// How the two knees become the legs score.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(rename_all = "snake_case"))]
pub enum KneeRule {
    /// The published rule: the task's weight bearing plus the adjustment of the more flexed knee.
    WorseKnee,
    /// The IMU thesis's rule: each knee scores 0 (`≤ 30°`), 1 (`(30, 60]`) or 2 (`> 60°`);
    /// equal scores give `1 + score` (bilateral), different ones `2 + max` (unilateral).
    ImuThesisPerLeg,
}

/// Thresholds that turn measured angles into worksheet answers.
#[derive(Debug, Clone, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(deny_unknown_fields))]
pub struct RebaProfile {
    /// Profile name, reported with every score.
    pub name: String,
    /// Trunk "upright" band half-width, degrees.
    pub upright_tolerance_deg: f64,
    /// |neck lateral bend| above this counts as side-bent.
    pub neck_side_bend_deg: f64,
    /// |neck twist| above this counts as twisted; `None`: never (the thesis commented the rule out).
    pub neck_twist_deg: Option<f64>,
    /// |trunk twist| above this counts as twisted.
    pub trunk_twist_deg: f64,
    /// |trunk lateral bend| above this counts as side-bent.
    pub trunk_side_bend_deg: f64,
    /// Shoulder abduction at or above this counts as abducted.
    pub shoulder_abduction_deg: f64,
    /// |wrist deviation| above this counts as deviated; `None`: not used.
    pub wrist_deviation_deg: Option<f64>,
    /// |wrist twist| above this counts as twisted.
    pub wrist_twist_deg: f64,
    /// How the knees are combined.
    pub knee_rule: KneeRule,
}

impl RebaProfile {
    /// The published method, with thresholds chosen for measured data: 5° upright band,
    /// 10° for neck and trunk twist and side bend (the smallest angle an observer reliably
    /// calls "twisted"), 20° shoulder abduction (the RULA/REBA neutral band), 15° wrist
    /// deviation and 30° wrist twist, worse-knee rule.
    #[must_use]
    pub fn standard() -> Self {
        Self {
            name: "standard".to_owned(),
            upright_tolerance_deg: 5.0,
            neck_side_bend_deg: 10.0,
            neck_twist_deg: Some(10.0),
            trunk_twist_deg: 10.0,
            trunk_side_bend_deg: 10.0,
            shoulder_abduction_deg: 20.0,
            wrist_deviation_deg: Some(15.0),
            wrist_twist_deg: 30.0,
            knee_rule: KneeRule::WorseKnee,
        }
    }

    /// The IMU thesis's choices: neck side bend ±10° (no twist rule), trunk twist ±2°,
    /// trunk side bend ±3°, abduction ≥ 30°, wrist twist ±30° (no deviation rule),
    /// per-leg knee rule, upright only at exactly 0°.
    #[must_use]
    pub fn imu_thesis() -> Self {
        Self {
            name: "imu_thesis".to_owned(),
            upright_tolerance_deg: 0.0,
            neck_side_bend_deg: 10.0,
            neck_twist_deg: None,
            trunk_twist_deg: 2.0,
            trunk_side_bend_deg: 3.0,
            shoulder_abduction_deg: 30.0,
            wrist_deviation_deg: None,
            wrist_twist_deg: 30.0,
            knee_rule: KneeRule::ImuThesisPerLeg,
        }
    }

    /// The worksheet inputs for a measured posture and the task.
    ///
    /// # Errors
    /// [`RulaError`] when a measured angle is non-finite or outside −180°..=180° (every angle,
    /// knees and elbows included: see [`RebaPosture::validate`]).
    pub fn posture(
        &self,
        m: &MeasuredPosture,
        task: &TaskInputs,
    ) -> Result<RebaPosture, RulaError> {
        for (field, value) in [
            ("neck_lateral_bend_deg", m.neck_lateral_bend_deg),
            ("neck_twist_deg", m.neck_twist_deg),
            ("trunk_lateral_bend_deg", m.trunk_lateral_bend_deg),
            ("trunk_twist_deg", m.trunk_twist_deg),
            (
                "left_arm.shoulder_abduction_deg",
                m.left_arm.shoulder_abduction_deg,
            ),
            (
                "left_arm.wrist_deviation_deg",
                m.left_arm.wrist_deviation_deg,
            ),
            ("left_arm.wrist_twist_deg", m.left_arm.wrist_twist_deg),
            (
                "right_arm.shoulder_abduction_deg",
                m.right_arm.shoulder_abduction_deg,
            ),
            (
                "right_arm.wrist_deviation_deg",
                m.right_arm.wrist_deviation_deg,
            ),
            ("right_arm.wrist_twist_deg", m.right_arm.wrist_twist_deg),
        ] {
            check(field, value, -180.0, 180.0)?;
        }
        check(
            "left_knee_flexion_deg",
            m.left_knee_flexion_deg,
            -180.0,
            180.0,
        )?;
        check(
            "right_knee_flexion_deg",
            m.right_knee_flexion_deg,
            -180.0,
            180.0,
        )?;

        let neck_twisted = self
            .neck_twist_deg
            .is_some_and(|t| m.neck_twist_deg.abs() > t);
        let neck_side_bent = m.neck_lateral_bend_deg.abs() > self.neck_side_bend_deg;
        let trunk_twisted = m.trunk_twist_deg.abs() > self.trunk_twist_deg;
        let trunk_side_bent = m.trunk_lateral_bend_deg.abs() > self.trunk_side_bend_deg;

        let legs = match self.knee_rule {
            KneeRule::WorseKnee => RebaLegs {
                support: task.leg_support,
                knee_flexion_deg: m.left_knee_flexion_deg.max(m.right_knee_flexion_deg),
                sitting: task.sitting,
            },
            KneeRule::ImuThesisPerLeg => {
                // Express the thesis's combination through the worksheet's own inputs:
                // equal knee scores → bilateral, different → unilateral; the knee angle
                // passed on is the more flexed one, so the worksheet adds max(score).
                let (l, r) = (
                    thesis_knee(m.left_knee_flexion_deg),
                    thesis_knee(m.right_knee_flexion_deg),
                );
                RebaLegs {
                    support: if l == r {
                        LegSupport::Bilateral
                    } else {
                        LegSupport::Unilateral
                    },
                    knee_flexion_deg: m.left_knee_flexion_deg.max(m.right_knee_flexion_deg),
                    sitting: false,
                }
            }
        };
        let arm = |a: &MeasuredArm| RebaArm {
            upper_arm_flexion_deg: a.shoulder_flexion_deg,
            abducted_or_rotated: a.shoulder_abduction_deg >= self.shoulder_abduction_deg,
            shoulder_raised: false,
            supported_or_gravity_assisted: false,
            elbow_flexion_deg: a.elbow_flexion_deg,
            wrist_flexion_deg: a.wrist_flexion_deg,
            wrist_deviated_or_twisted: self
                .wrist_deviation_deg
                .is_some_and(|t| a.wrist_deviation_deg.abs() > t)
                || a.wrist_twist_deg.abs() > self.wrist_twist_deg,
        };
        let posture = RebaPosture {
            neck: RebaNeck {
                flexion_deg: m.neck_flexion_deg,
                twisted_or_side_bent: neck_twisted || neck_side_bent,
            },
            trunk: RebaTrunk {
                flexion_deg: m.trunk_flexion_deg,
                twisted_or_side_bent: trunk_twisted || trunk_side_bent,
            },
            legs,
            left: arm(&m.left_arm),
            right: arm(&m.right_arm),
            load: task.load,
            coupling: task.coupling,
            activity: task.activity,
        };
        posture.validate()?;
        Ok(posture)
    }

    /// The worksheet settings this profile implies.
    #[must_use]
    pub fn settings(&self) -> RebaSettings {
        RebaSettings {
            upright_tolerance_deg: self.upright_tolerance_deg,
        }
    }

    /// Scores a measured posture.
    ///
    /// # Errors
    /// As [`RebaProfile::posture`].
    pub fn score(&self, m: &MeasuredPosture, task: &TaskInputs) -> Result<RebaScore, RulaError> {
        score_reba(&self.posture(m, task)?, &self.settings())
    }
}

/// The thesis's per-knee score: `≤ 30° → 0`, `(30, 60] → 1`, `> 60° → 2`.
fn thesis_knee(flexion_deg: f64) -> u8 {
    if flexion_deg > 60.0 {
        2
    } else if flexion_deg > 30.0 {
        1
    } else {
        0
    }
}
