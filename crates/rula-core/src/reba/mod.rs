//! Full REBA (Hignett & McAtamney 2000): group A (neck, trunk, legs), group B (upper
//! arm, lower arm, wrist) scored for both sides, Tables A, B and C, activity and the
//! risk level. The final score uses the worse side, and says which side that was.
//!
//! ```
//! use rula_core::reba::*;
//!
//! let mut posture = RebaPosture::neutral();
//! posture.trunk.flexion_deg = 30.0;            // (20, 60] → 3
//! posture.right.upper_arm_flexion_deg = 60.0;  // (45, 90] → 3
//! posture.load.load_kg = 6.0;                  // (5, 10] → 1
//! let score = score_reba(&posture, &RebaSettings::default())?;
//! assert_eq!(score.table_a, 2);                // T3 N1 L1
//! assert_eq!(score.score_a, 3);
//! assert_eq!(score.right.table_b, 3);          // UA3 LA1 W1
//! assert_eq!(score.worse_side, WorseSide::Right);
//! assert_eq!(score.score, 3);                  // Table C (3, 3)
//! assert_eq!(score.risk, RebaRisk::Low);
//! # Ok::<(), rula_core::RulaError>(())
//! ```

pub mod profile;

use crate::bands::{above, within};
use crate::error::{RulaError, check};
use crate::rula::PartScore;
use crate::tables::{reba_table_a, reba_table_b, reba_table_c};

/// Settings of the REBA worksheet. `Default` is the worksheet as printed.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(default, deny_unknown_fields))]
pub struct RebaSettings {
    /// Trunk flexion within `±upright_tolerance_deg` is "upright" (score 1). Default 0, as printed;
    /// profiles for measured data set it, since sensors never read exactly 0°.
    pub upright_tolerance_deg: f64,
}

impl Default for RebaSettings {
    fn default() -> Self {
        Self {
            upright_tolerance_deg: 0.0,
        }
    }
}

/// Neck inputs.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(deny_unknown_fields))]
pub struct RebaNeck {
    /// Flexion (positive) or extension (negative), degrees.
    pub flexion_deg: f64,
    /// Twisted or side-bent: one +1 even when both apply (as the paper prints it).
    #[cfg_attr(feature = "serde", serde(default))]
    pub twisted_or_side_bent: bool,
}

/// Trunk inputs.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(deny_unknown_fields))]
pub struct RebaTrunk {
    /// Flexion (positive) or extension (negative), degrees.
    pub flexion_deg: f64,
    /// Twisted or side-bent: one +1 even when both apply.
    #[cfg_attr(feature = "serde", serde(default))]
    pub twisted_or_side_bent: bool,
}

/// How the weight is borne.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(rename_all = "snake_case"))]
pub enum LegSupport {
    /// Bilateral weight bearing, walking or sitting: 1.
    #[default]
    Bilateral,
    /// Unilateral, feather weight bearing or an unstable posture: 2.
    Unilateral,
}

/// Leg inputs.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(deny_unknown_fields))]
pub struct RebaLegs {
    /// Weight bearing.
    #[cfg_attr(feature = "serde", serde(default))]
    pub support: LegSupport,
    /// Flexion of the more flexed knee, degrees (negative = hyperextended): `≤ 30 → +0`,
    /// `(30, 60] → +1`, `> 60 → +2` (not when sitting).
    pub knee_flexion_deg: f64,
    /// Sitting: the `> 60°` knee rule does not apply.
    #[cfg_attr(feature = "serde", serde(default))]
    pub sitting: bool,
}

/// One arm's inputs (group B).
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(deny_unknown_fields))]
pub struct RebaArm {
    /// Upper-arm flexion (positive) or extension (negative), degrees.
    pub upper_arm_flexion_deg: f64,
    /// Arm abducted or rotated: +1.
    #[cfg_attr(feature = "serde", serde(default))]
    pub abducted_or_rotated: bool,
    /// Shoulder raised: +1.
    #[cfg_attr(feature = "serde", serde(default))]
    pub shoulder_raised: bool,
    /// Arm supported or the person leaning, or gravity-assisted: −1 (never below 1).
    #[cfg_attr(feature = "serde", serde(default))]
    pub supported_or_gravity_assisted: bool,
    /// Elbow flexion, degrees (0 = straight, negative = hyperextended): `[60, 100] → 1`,
    /// `< 60` (hyperextension included) or `> 100 → 2`.
    pub elbow_flexion_deg: f64,
    /// Wrist flexion (positive) or extension (negative), degrees.
    pub wrist_flexion_deg: f64,
    /// Wrist deviated or twisted: +1.
    #[cfg_attr(feature = "serde", serde(default))]
    pub wrist_deviated_or_twisted: bool,
}

impl RebaArm {
    /// A neutral arm: hanging, elbow at 80°, wrist straight.
    #[must_use]
    pub fn neutral() -> Self {
        Self {
            upper_arm_flexion_deg: 0.0,
            abducted_or_rotated: false,
            shoulder_raised: false,
            supported_or_gravity_assisted: false,
            elbow_flexion_deg: 80.0,
            wrist_flexion_deg: 0.0,
            wrist_deviated_or_twisted: false,
        }
    }
}

/// Load or force.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(deny_unknown_fields))]
pub struct RebaLoad {
    /// Load handled, kg: `[0, 5] → 0`, `(5, 10] → 1`, `> 10 → 2`.
    #[cfg_attr(feature = "serde", serde(default))]
    pub load_kg: f64,
    /// Shock or rapid build-up of force: +1.
    #[cfg_attr(feature = "serde", serde(default))]
    pub shock: bool,
}

impl RebaLoad {
    /// Checks the load: finite and within 0..=1000 kg.
    ///
    /// # Errors
    /// [`RulaError`] naming `load.load_kg` and its range.
    pub fn validate(&self) -> Result<(), RulaError> {
        check("load.load_kg", self.load_kg, 0.0, 1000.0)?;
        Ok(())
    }
}

/// Coupling (handhold) quality.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(rename_all = "snake_case"))]
pub enum Coupling {
    /// Well-fitting handle and a mid-range power grip: 0.
    #[default]
    Good,
    /// Acceptable but not ideal: 1.
    Fair,
    /// Not acceptable although possible: 2.
    Poor,
    /// Awkward, unsafe grip, no handles: 3.
    Unacceptable,
}

impl Coupling {
    /// The worksheet score, 0..=3.
    #[must_use]
    pub fn score(self) -> u8 {
        match self {
            Self::Good => 0,
            Self::Fair => 1,
            Self::Poor => 2,
            Self::Unacceptable => 3,
        }
    }
}

/// Activity adjustments: +1 for each that applies.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(default, deny_unknown_fields))]
pub struct Activity {
    /// One or more body parts held static for more than 1 min.
    pub static_posture: bool,
    /// Small-range actions repeated more than 4 times per minute.
    pub repeated_small_range: bool,
    /// Rapid large changes in posture or an unstable base.
    pub rapid_large_change: bool,
}

impl Activity {
    /// The activity score, 0..=3.
    #[must_use]
    pub fn score(self) -> u8 {
        u8::from(self.static_posture)
            + u8::from(self.repeated_small_range)
            + u8::from(self.rapid_large_change)
    }
}

/// A whole-body posture for REBA.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(deny_unknown_fields))]
pub struct RebaPosture {
    /// Neck.
    pub neck: RebaNeck,
    /// Trunk.
    pub trunk: RebaTrunk,
    /// Legs.
    pub legs: RebaLegs,
    /// Left arm.
    pub left: RebaArm,
    /// Right arm.
    pub right: RebaArm,
    /// Load or force.
    #[cfg_attr(feature = "serde", serde(default))]
    pub load: RebaLoad,
    /// Coupling.
    #[cfg_attr(feature = "serde", serde(default))]
    pub coupling: Coupling,
    /// Activity.
    #[cfg_attr(feature = "serde", serde(default))]
    pub activity: Activity,
}

impl RebaPosture {
    /// A neutral standing posture with no load.
    #[must_use]
    pub fn neutral() -> Self {
        Self {
            neck: RebaNeck {
                flexion_deg: 0.0,
                twisted_or_side_bent: false,
            },
            trunk: RebaTrunk {
                flexion_deg: 0.0,
                twisted_or_side_bent: false,
            },
            legs: RebaLegs {
                support: LegSupport::Bilateral,
                knee_flexion_deg: 0.0,
                sitting: false,
            },
            left: RebaArm::neutral(),
            right: RebaArm::neutral(),
            load: RebaLoad::default(),
            coupling: Coupling::Good,
            activity: Activity::default(),
        }
    }

    /// Checks every number: finite and within its allowed range.
    ///
    /// Ranges: every angle (neck, trunk, knee, upper arm, elbow, wrist) −180°..=180°, the range
    /// of a rotation about one axis (an angle beyond a half turn is the same rotation as one
    /// within it); load 0..=1000 kg. No anatomical limit is imposed inside that range: measured
    /// joints go past textbook ranges (an elbow hyperextended to −32°), and a value beyond a
    /// band's last edge scores in that end band, as the worksheet's open-ended bands do
    /// (elbow < 60° → lower arm 2, knee ≤ 30° → +0, neck in extension → 2).
    ///
    /// # Errors
    /// [`RulaError`] naming the first offending field.
    pub fn validate(&self) -> Result<(), RulaError> {
        check("neck.flexion_deg", self.neck.flexion_deg, -180.0, 180.0)?;
        check("trunk.flexion_deg", self.trunk.flexion_deg, -180.0, 180.0)?;
        check(
            "legs.knee_flexion_deg",
            self.legs.knee_flexion_deg,
            -180.0,
            180.0,
        )?;
        self.load.validate()?;
        for (arm, names) in [
            (
                &self.left,
                [
                    "left.upper_arm_flexion_deg",
                    "left.elbow_flexion_deg",
                    "left.wrist_flexion_deg",
                ],
            ),
            (
                &self.right,
                [
                    "right.upper_arm_flexion_deg",
                    "right.elbow_flexion_deg",
                    "right.wrist_flexion_deg",
                ],
            ),
        ] {
            check(names[0], arm.upper_arm_flexion_deg, -180.0, 180.0)?;
            check(names[1], arm.elbow_flexion_deg, -180.0, 180.0)?;
            check(names[2], arm.wrist_flexion_deg, -180.0, 180.0)?;
        }
        Ok(())
    }
}

/// Group B of one side.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct RebaArmScore {
    /// Upper arm (1..=6).
    pub upper_arm: PartScore,
    /// Lower arm (1..=2).
    pub lower_arm: PartScore,
    /// Wrist (1..=3).
    pub wrist: PartScore,
    /// Table B value.
    pub table_b: u8,
    /// Coupling score (0..=3).
    pub coupling: u8,
    /// Score B = Table B + coupling.
    pub score_b: u8,
}

/// Which side scored worse in group B.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(rename_all = "snake_case"))]
pub enum WorseSide {
    /// The left arm's score B is higher.
    Left,
    /// The right arm's score B is higher.
    Right,
    /// Both sides score the same.
    Equal,
}

/// REBA risk levels.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(rename_all = "snake_case"))]
pub enum RebaRisk {
    /// 1.
    Negligible,
    /// 2–3.
    Low,
    /// 4–7.
    Medium,
    /// 8–10.
    High,
    /// 11–15.
    VeryHigh,
}

impl RebaRisk {
    /// The risk level of a REBA score.
    #[must_use]
    pub fn of(score: u8) -> Self {
        match score {
            0..=1 => Self::Negligible,
            2..=3 => Self::Low,
            4..=7 => Self::Medium,
            8..=10 => Self::High,
            _ => Self::VeryHigh,
        }
    }
}

/// The REBA score with every sub-score.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct RebaScore {
    /// Neck (1..=3).
    pub neck: PartScore,
    /// Trunk (1..=5).
    pub trunk: PartScore,
    /// Legs (1..=4).
    pub legs: PartScore,
    /// Table A value.
    pub table_a: u8,
    /// Load/force score (0..=3).
    pub load: u8,
    /// Score A = Table A + load.
    pub score_a: u8,
    /// Left arm's group B.
    pub left: RebaArmScore,
    /// Right arm's group B.
    pub right: RebaArmScore,
    /// The side whose score B is used.
    pub worse_side: WorseSide,
    /// Table C value (score A × the worse side's score B).
    pub table_c: u8,
    /// Activity score (0..=3).
    pub activity: u8,
    /// REBA = Table C + activity, 1..=15.
    pub score: u8,
    /// Risk level of the score.
    pub risk: RebaRisk,
}

#[inline(always)]
fn score_arm(arm: &RebaArm, coupling: u8) -> RebaArmScore {
    let ua_base = if arm.upper_arm_flexion_deg < -20.0 {
        2
    } else {
        above(arm.upper_arm_flexion_deg, &[20.0, 45.0, 90.0], 1)
    };
    let ua_adj = i8::from(arm.abducted_or_rotated) + i8::from(arm.shoulder_raised)
        - i8::from(arm.supported_or_gravity_assisted);
    let upper_arm = PartScore::new(ua_base, ua_adj);
    let lower_arm = PartScore::new(
        if within(arm.elbow_flexion_deg, 60.0, 100.0) {
            1
        } else {
            2
        },
        0,
    );
    let wrist = PartScore::new(
        above(arm.wrist_flexion_deg.abs(), &[15.0], 1),
        i8::from(arm.wrist_deviated_or_twisted),
    );
    let table_b = reba_table_b(upper_arm.total, lower_arm.total, wrist.total).unwrap_or(9);
    RebaArmScore {
        upper_arm,
        lower_arm,
        wrist,
        table_b,
        coupling,
        score_b: table_b + coupling,
    }
}

/// Scores a posture with REBA, both sides, reporting the worse one.
///
/// # Errors
/// [`RulaError`] when the posture or the settings are invalid.
pub fn score_reba(posture: &RebaPosture, settings: &RebaSettings) -> Result<RebaScore, RulaError> {
    posture.validate()?;
    let tol = check(
        "upright_tolerance_deg",
        settings.upright_tolerance_deg,
        0.0,
        20.0,
    )?;
    let p = posture;

    // Neck: [0, 20] → 1; > 20 or extension → 2.
    let neck_base = if within(p.neck.flexion_deg, 0.0, 20.0) {
        1
    } else {
        2
    };
    let neck = PartScore::new(neck_base, i8::from(p.neck.twisted_or_side_bent));

    // Trunk: upright → 1; flexion (tol, 20] or extension [−20, −tol) → 2;
    // flexion (20, 60] or extension beyond 20 → 3; flexion > 60 → 4.
    let f = p.trunk.flexion_deg;
    let trunk_base = if within(f, -tol, tol) {
        1
    } else if f < 0.0 {
        if f >= -20.0 { 2 } else { 3 }
    } else {
        above(f, &[20.0, 60.0], 2)
    };
    let trunk = PartScore::new(trunk_base, i8::from(p.trunk.twisted_or_side_bent));

    let legs_base = match p.legs.support {
        LegSupport::Bilateral => 1,
        LegSupport::Unilateral => 2,
    };
    let knee = p.legs.knee_flexion_deg;
    let knee_adj = if knee > 60.0 && !p.legs.sitting {
        2
    } else if knee > 30.0 && knee <= 60.0 {
        1
    } else {
        0
    };
    let legs = PartScore::new(legs_base, knee_adj);
    let table_a = reba_table_a(trunk.total, neck.total, legs.total).unwrap_or(9);
    let load_base = above(p.load.load_kg, &[5.0, 10.0], 0);
    let load = load_base + u8::from(p.load.shock);
    let score_a = table_a + load;

    let coupling = p.coupling.score();
    let left = score_arm(&p.left, coupling);
    let right = score_arm(&p.right, coupling);
    let (worse_side, score_b) = match left.score_b.cmp(&right.score_b) {
        std::cmp::Ordering::Greater => (WorseSide::Left, left.score_b),
        std::cmp::Ordering::Less => (WorseSide::Right, right.score_b),
        std::cmp::Ordering::Equal => (WorseSide::Equal, left.score_b),
    };
    let table_c = reba_table_c(score_a, score_b).unwrap_or(12);
    let activity = p.activity.score();
    let score = table_c + activity;
    Ok(RebaScore {
        neck,
        trunk,
        legs,
        table_a,
        load,
        score_a,
        left,
        right,
        worse_side,
        table_c,
        activity,
        score,
        risk: RebaRisk::of(score),
    })
}
