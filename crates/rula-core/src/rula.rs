//! Full RULA (McAtamney & Corlett 1993): group A (arm and wrist), group B (neck,
//! trunk, legs), Tables A, B and C, and the action levels.
//!
//! ```
//! use rula_core::rula::*;
//!
//! let mut posture = RulaPosture::neutral();
//! posture.upper_arm.flexion_deg = 50.0; // (45, 90] → 3
//! posture.neck.flexion_deg = 15.0;      // (10, 20] → 2
//! let score = score_rula(&posture, &RulaSettings::default())?;
//! assert_eq!(score.upper_arm.total, 3);
//! assert_eq!(score.table_a, 3);          // UA 3, LA 1, W1 T1
//! assert_eq!(score.table_b, 2);          // N2, T1, L1
//! assert_eq!(score.score, 3);            // Table C (3, 2)
//! assert_eq!(score.action, RulaAction::InvestigateFurther);
//! # Ok::<(), rula_core::RulaError>(())
//! ```

use crate::bands::{above, within};
use crate::error::{RulaError, check};
use crate::tables::{rula_table_a, rula_table_b, rula_table_c};

/// Settings of the full RULA. `Default` is the worksheet as printed.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(default, deny_unknown_fields))]
pub struct RulaSettings {
    /// Wrist flexion within `±wrist_neutral_tolerance_deg` is "neutral" (score 1). Default 0, as printed.
    pub wrist_neutral_tolerance_deg: f64,
    /// Trunk flexion within `±trunk_upright_tolerance_deg` is "upright" (score 1). Default 0, as printed.
    pub trunk_upright_tolerance_deg: f64,
}

impl Default for RulaSettings {
    fn default() -> Self {
        Self {
            wrist_neutral_tolerance_deg: 0.0,
            trunk_upright_tolerance_deg: 0.0,
        }
    }
}

impl RulaSettings {
    /// Checks the tolerances.
    ///
    /// # Errors
    /// [`RulaError`] when a tolerance is negative, non-finite or wider than the next band.
    pub fn validate(&self) -> Result<(), RulaError> {
        check(
            "wrist_neutral_tolerance_deg",
            self.wrist_neutral_tolerance_deg,
            0.0,
            15.0,
        )?;
        check(
            "trunk_upright_tolerance_deg",
            self.trunk_upright_tolerance_deg,
            0.0,
            20.0,
        )?;
        Ok(())
    }
}

/// Upper-arm inputs (RULA step 1).
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(deny_unknown_fields))]
pub struct RulaUpperArm {
    /// Flexion (positive) or extension (negative), degrees.
    pub flexion_deg: f64,
    /// Shoulder raised: +1.
    #[cfg_attr(feature = "serde", serde(default))]
    pub shoulder_raised: bool,
    /// Upper arm abducted: +1.
    #[cfg_attr(feature = "serde", serde(default))]
    pub abducted: bool,
    /// Arm supported or person leaning: −1 (never below 1).
    #[cfg_attr(feature = "serde", serde(default))]
    pub supported_or_leaning: bool,
}

/// Lower-arm inputs (RULA step 2).
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(deny_unknown_fields))]
pub struct RulaLowerArm {
    /// Elbow flexion, degrees (0 = straight).
    pub flexion_deg: f64,
    /// Working across the midline of the body or out to the side: +1.
    #[cfg_attr(feature = "serde", serde(default))]
    pub across_midline_or_out_to_side: bool,
}

/// Wrist twist (RULA step 4).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(rename_all = "snake_case"))]
pub enum WristTwist {
    /// Mainly in mid-range of twist: 1.
    #[default]
    MidRange,
    /// At or near the end of the twisting range: 2.
    EndOfRange,
}

/// Wrist inputs (RULA steps 3 and 4).
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(deny_unknown_fields))]
pub struct RulaWrist {
    /// Flexion (positive) or extension (negative), degrees.
    pub flexion_deg: f64,
    /// Radial or ulnar deviation: +1.
    #[cfg_attr(feature = "serde", serde(default))]
    pub deviated: bool,
    /// Twist range.
    #[cfg_attr(feature = "serde", serde(default))]
    pub twist: WristTwist,
}

/// Neck inputs (RULA step 9).
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(deny_unknown_fields))]
pub struct RulaNeck {
    /// Flexion (positive) or extension (negative), degrees.
    pub flexion_deg: f64,
    /// Neck twisted: +1.
    #[cfg_attr(feature = "serde", serde(default))]
    pub twisted: bool,
    /// Neck side-bent: +1.
    #[cfg_attr(feature = "serde", serde(default))]
    pub side_bent: bool,
}

/// Trunk inputs (RULA step 10).
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(deny_unknown_fields))]
pub struct RulaTrunk {
    /// Flexion (positive) or extension (negative), degrees.
    pub flexion_deg: f64,
    /// Trunk twisted: +1.
    #[cfg_attr(feature = "serde", serde(default))]
    pub twisted: bool,
    /// Trunk side-bent: +1.
    #[cfg_attr(feature = "serde", serde(default))]
    pub side_bent: bool,
    /// Sitting and well supported with a hip-trunk angle of 90° or more: score 1.
    #[cfg_attr(feature = "serde", serde(default))]
    pub well_supported_sitting: bool,
}

/// Legs (RULA step 11).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(rename_all = "snake_case"))]
pub enum RulaLegs {
    /// Legs and feet supported and balanced: 1.
    #[default]
    Supported,
    /// Not: 2.
    NotSupported,
}

/// Force or load (RULA steps 7 and 13).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(rename_all = "snake_case"))]
pub enum RulaForce {
    /// Less than 2 kg intermittent: 0.
    #[default]
    Light,
    /// 2–10 kg intermittent: 1.
    Intermittent2To10Kg,
    /// 2–10 kg static or repeated, or 10 kg or more intermittent: 2.
    Static2To10Kg,
    /// More than 10 kg static or repeated, or shocks or forces with a rapid build-up: 3.
    Heavy,
}

/// How a load is held (the worksheet's words for RULA steps 7 and 13).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(rename_all = "snake_case"))]
pub enum LoadPattern {
    /// Held now and then.
    #[default]
    Intermittent,
    /// Held static, or repeated.
    StaticOrRepeated,
    /// Shocks or forces with a rapid build-up (3 whatever the load).
    Shock,
}

impl RulaForce {
    /// The worksheet's band from a load in kg (`[0, 2] → Light`, `(2, 10]`, `> 10`) and how
    /// it is held.
    ///
    /// # Errors
    /// [`RulaError`] when `load_kg` is negative, non-finite or above 1000 kg.
    pub fn from_load(load_kg: f64, pattern: LoadPattern) -> Result<Self, RulaError> {
        check("load_kg", load_kg, 0.0, 1000.0)?;
        Ok(match pattern {
            LoadPattern::Shock => Self::Heavy,
            _ if load_kg <= 2.0 => Self::Light,
            LoadPattern::Intermittent if load_kg <= 10.0 => Self::Intermittent2To10Kg,
            LoadPattern::Intermittent => Self::Static2To10Kg,
            LoadPattern::StaticOrRepeated if load_kg <= 10.0 => Self::Static2To10Kg,
            LoadPattern::StaticOrRepeated => Self::Heavy,
        })
    }

    /// The worksheet score, 0..=3.
    #[must_use]
    pub fn score(self) -> u8 {
        match self {
            Self::Light => 0,
            Self::Intermittent2To10Kg => 1,
            Self::Static2To10Kg => 2,
            Self::Heavy => 3,
        }
    }
}

/// Muscle use and force of one group.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(deny_unknown_fields))]
pub struct RulaLoad {
    /// Posture mainly static (held more than 1 min) or repeated more than 4 times/min: +1.
    #[cfg_attr(feature = "serde", serde(default))]
    pub static_or_repeated: bool,
    /// Force or load band.
    #[cfg_attr(feature = "serde", serde(default))]
    pub force: RulaForce,
}

/// A whole-body posture for the full RULA.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(deny_unknown_fields))]
pub struct RulaPosture {
    /// Upper arm.
    pub upper_arm: RulaUpperArm,
    /// Lower arm.
    pub lower_arm: RulaLowerArm,
    /// Wrist.
    pub wrist: RulaWrist,
    /// Neck.
    pub neck: RulaNeck,
    /// Trunk.
    pub trunk: RulaTrunk,
    /// Legs.
    #[cfg_attr(feature = "serde", serde(default))]
    pub legs: RulaLegs,
    /// Muscle use and force of the arm and wrist (group A).
    #[cfg_attr(feature = "serde", serde(default))]
    pub arm_load: RulaLoad,
    /// Muscle use and force of the neck, trunk and legs (group B).
    #[cfg_attr(feature = "serde", serde(default))]
    pub body_load: RulaLoad,
}

impl RulaPosture {
    /// A neutral posture: arm hanging with the elbow at 80°, everything else at 0°, no load.
    #[must_use]
    pub fn neutral() -> Self {
        Self {
            upper_arm: RulaUpperArm {
                flexion_deg: 0.0,
                shoulder_raised: false,
                abducted: false,
                supported_or_leaning: false,
            },
            lower_arm: RulaLowerArm {
                flexion_deg: 80.0,
                across_midline_or_out_to_side: false,
            },
            wrist: RulaWrist {
                flexion_deg: 0.0,
                deviated: false,
                twist: WristTwist::MidRange,
            },
            neck: RulaNeck {
                flexion_deg: 0.0,
                twisted: false,
                side_bent: false,
            },
            trunk: RulaTrunk {
                flexion_deg: 0.0,
                twisted: false,
                side_bent: false,
                well_supported_sitting: false,
            },
            legs: RulaLegs::Supported,
            arm_load: RulaLoad::default(),
            body_load: RulaLoad::default(),
        }
    }

    /// Checks every angle: finite and within its allowed range.
    ///
    /// Ranges: every angle (upper arm, lower arm, wrist, neck, trunk) −180°..=180°, the range
    /// of a rotation about one axis. No anatomical limit is imposed inside it: a value beyond
    /// a band's last edge scores in that end band (a hyperextended elbow, flexion < 60°, scores
    /// lower arm 2), as the worksheet's open-ended bands do.
    ///
    /// # Errors
    /// [`RulaError`] naming the first offending field.
    pub fn validate(&self) -> Result<(), RulaError> {
        check(
            "upper_arm.flexion_deg",
            self.upper_arm.flexion_deg,
            -180.0,
            180.0,
        )?;
        check(
            "lower_arm.flexion_deg",
            self.lower_arm.flexion_deg,
            -180.0,
            180.0,
        )?;
        check("wrist.flexion_deg", self.wrist.flexion_deg, -180.0, 180.0)?;
        check("neck.flexion_deg", self.neck.flexion_deg, -180.0, 180.0)?;
        check("trunk.flexion_deg", self.trunk.flexion_deg, -180.0, 180.0)?;
        Ok(())
    }
}

/// One body part's score and its adjustments.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct PartScore {
    /// The band score from the angle alone.
    pub base: u8,
    /// The sum of the adjustments (can be negative: the upper arm's "supported" −1).
    pub adjustment: i8,
    /// The part's score, `max(base + adjustment, 1)`.
    pub total: u8,
}

impl PartScore {
    #[inline(always)]
    pub(crate) fn new(base: u8, adjustment: i8) -> Self {
        let total = (i16::from(base) + i16::from(adjustment)).max(1);
        Self {
            base,
            adjustment,
            total: u8::try_from(total).unwrap_or(u8::MAX),
        }
    }
}

/// RULA action levels.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(rename_all = "snake_case"))]
pub enum RulaAction {
    /// Grand score 1–2: acceptable.
    Acceptable,
    /// 3–4: investigate further.
    InvestigateFurther,
    /// 5–6: investigate further and change soon.
    InvestigateAndChangeSoon,
    /// 7: investigate and change immediately.
    InvestigateAndChangeImmediately,
}

impl RulaAction {
    /// The action level of a grand score.
    #[must_use]
    pub fn of(score: u8) -> Self {
        match score {
            0..=2 => Self::Acceptable,
            3..=4 => Self::InvestigateFurther,
            5..=6 => Self::InvestigateAndChangeSoon,
            _ => Self::InvestigateAndChangeImmediately,
        }
    }
}

/// The full RULA with every sub-score.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct RulaScore {
    /// Upper arm (1..=6).
    pub upper_arm: PartScore,
    /// Lower arm (1..=3).
    pub lower_arm: PartScore,
    /// Wrist (1..=4).
    pub wrist: PartScore,
    /// Wrist twist (1..=2).
    pub wrist_twist: u8,
    /// Table A value.
    pub table_a: u8,
    /// Group A muscle-use score (0 or 1).
    pub arm_muscle: u8,
    /// Group A force score (0..=3).
    pub arm_force: u8,
    /// Score C = Table A + muscle + force.
    pub score_c: u8,
    /// Neck (1..=6).
    pub neck: PartScore,
    /// Trunk (1..=6).
    pub trunk: PartScore,
    /// Legs (1..=2).
    pub legs: u8,
    /// Table B value.
    pub table_b: u8,
    /// Group B muscle-use score (0 or 1).
    pub body_muscle: u8,
    /// Group B force score (0..=3).
    pub body_force: u8,
    /// Score D = Table B + muscle + force.
    pub score_d: u8,
    /// The grand score from Table C, 1..=7.
    pub score: u8,
    /// The action level of the grand score.
    pub action: RulaAction,
}

/// Scores a posture with the full RULA.
///
/// # Errors
/// [`RulaError`] when the posture or the settings are invalid (see their `validate`).
pub fn score_rula(posture: &RulaPosture, settings: &RulaSettings) -> Result<RulaScore, RulaError> {
    posture.validate()?;
    settings.validate()?;
    let p = posture;

    let ua = &p.upper_arm;
    let ua_base = if ua.flexion_deg < -20.0 {
        2
    } else {
        above(ua.flexion_deg, &[20.0, 45.0, 90.0], 1)
    };
    let ua_adj =
        i8::from(ua.shoulder_raised) + i8::from(ua.abducted) - i8::from(ua.supported_or_leaning);
    let upper_arm = PartScore::new(ua_base, ua_adj);

    let la_base = if within(p.lower_arm.flexion_deg, 60.0, 100.0) {
        1
    } else {
        2
    };
    let lower_arm = PartScore::new(la_base, i8::from(p.lower_arm.across_midline_or_out_to_side));

    let wrist_base = above(
        p.wrist.flexion_deg.abs(),
        &[settings.wrist_neutral_tolerance_deg, 15.0],
        1,
    );
    let wrist = PartScore::new(wrist_base, i8::from(p.wrist.deviated));
    let wrist_twist = match p.wrist.twist {
        WristTwist::MidRange => 1,
        WristTwist::EndOfRange => 2,
    };
    let table_a =
        rula_table_a(upper_arm.total, lower_arm.total, wrist.total, wrist_twist).unwrap_or(9);
    let arm_muscle = u8::from(p.arm_load.static_or_repeated);
    let arm_force = p.arm_load.force.score();
    let score_c = table_a + arm_muscle + arm_force;

    // Neck: [0, 10] → 1, (10, 20] → 2, > 20 → 3, extension → 4.
    let neck_base = if p.neck.flexion_deg < 0.0 {
        4
    } else {
        above(p.neck.flexion_deg, &[10.0, 20.0], 1)
    };
    let neck = PartScore::new(
        neck_base,
        i8::from(p.neck.twisted) + i8::from(p.neck.side_bent),
    );

    // Trunk: upright → 1, (tol, 20] → 2, (20, 60] → 3, > 60 → 4. The worksheet has no
    // band for extension; we score extension beyond the tolerance as 2 (as the first
    // band away from upright), a documented choice.
    let tol = settings.trunk_upright_tolerance_deg;
    let trunk_base = if p.trunk.well_supported_sitting || within(p.trunk.flexion_deg, -tol, tol) {
        1
    } else if p.trunk.flexion_deg < -tol {
        2
    } else {
        above(p.trunk.flexion_deg, &[20.0, 60.0], 2)
    };
    let trunk = PartScore::new(
        trunk_base,
        i8::from(p.trunk.twisted) + i8::from(p.trunk.side_bent),
    );
    let legs = match p.legs {
        RulaLegs::Supported => 1,
        RulaLegs::NotSupported => 2,
    };
    let table_b = rula_table_b(neck.total, trunk.total, legs).unwrap_or(9);
    let body_muscle = u8::from(p.body_load.static_or_repeated);
    let body_force = p.body_load.force.score();
    let score_d = table_b + body_muscle + body_force;

    let score = rula_table_c(score_c, score_d).unwrap_or(7);
    Ok(RulaScore {
        upper_arm,
        lower_arm,
        wrist,
        wrist_twist,
        table_a,
        arm_muscle,
        arm_force,
        score_c,
        neck,
        trunk,
        legs,
        table_b,
        body_muscle,
        body_force,
        score_d,
        score,
        action: RulaAction::of(score),
    })
}
