//! One scoring request of any method, as the `rula` CLI and other tools exchange them.
//!
//! The JSON form is tagged by `method` (`rula`, `arm`, `reba`, `reba_measured`); see
//! `crates/rula-cli/README.md` for the schema and `examples/postures.jsonl` for examples.
//!
//! ```
//! use rula_core::request::{Outcome, Request};
//!
//! let request: Request = serde_json::from_str(
//!     r#"{"method":"arm","posture":{"elbow_in_shoulder_m":[0,0,-0.3],"wrist_in_shoulder_m":[0,0.29,-0.3]}}"#,
//! )?;
//! let outcome = request.score()?;
//! assert_eq!(outcome.score(), 1);
//! assert!(matches!(outcome, Outcome::Arm(_)));
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

use crate::RulaError;
use crate::arm::{ArmPosture, ArmRula, ArmRulaSettings, score_arm};
use crate::reba::profile::{MeasuredPosture, RebaProfile, TaskInputs};
use crate::reba::{RebaPosture, RebaScore, RebaSettings, score_reba};
use crate::rula::{RulaPosture, RulaScore, RulaSettings, score_rula};

/// Which REBA profile a measured posture is scored with.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ProfileName {
    /// [`RebaProfile::standard`].
    #[default]
    Standard,
    /// [`RebaProfile::imu_thesis`].
    ImuThesis,
}

impl ProfileName {
    /// The profile.
    #[must_use]
    pub fn profile(self) -> RebaProfile {
        match self {
            Self::Standard => RebaProfile::standard(),
            Self::ImuThesis => RebaProfile::imu_thesis(),
        }
    }
}

/// A posture to score, with the method and its settings.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(tag = "method", rename_all = "snake_case", deny_unknown_fields)]
pub enum Request {
    /// Full RULA.
    Rula {
        /// The posture.
        posture: RulaPosture,
        /// Settings (default: as printed).
        #[serde(default)]
        settings: RulaSettings,
    },
    /// The teleoperation thesis's arm-only RULA.
    Arm {
        /// The arm posture.
        posture: ArmPosture,
        /// Thresholds (default: the thesis's).
        #[serde(default)]
        settings: ArmRulaSettings,
    },
    /// Full REBA from worksheet inputs.
    Reba {
        /// The posture.
        posture: RebaPosture,
        /// Settings (default: as printed).
        #[serde(default)]
        settings: RebaSettings,
    },
    /// Full REBA from measured joint angles through a profile.
    RebaMeasured {
        /// Measured angles.
        measured: MeasuredPosture,
        /// The user's task inputs.
        #[serde(default)]
        task: TaskInputs,
        /// The profile (default: standard).
        #[serde(default)]
        profile: ProfileName,
    },
}

/// The score of a [`Request`], with its full breakdown.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(tag = "method", content = "breakdown", rename_all = "snake_case")]
pub enum Outcome {
    /// Full RULA.
    Rula(RulaScore),
    /// Arm-only RULA.
    Arm(ArmRula),
    /// REBA (from either request kind).
    Reba(RebaScore),
}

impl Outcome {
    /// The final score: RULA 1..=7, arm-only RULA 1..=9, REBA 1..=15.
    #[must_use]
    pub fn score(&self) -> u8 {
        match self {
            Self::Rula(s) => s.score,
            Self::Arm(s) => s.score,
            Self::Reba(s) => s.score,
        }
    }

    /// The action or risk level in words (`acceptable`, `medium`, ...). The arm-only RULA
    /// has no published action levels; it reports `rula_1` or `above_rula_1`.
    #[must_use]
    pub fn level(&self) -> &'static str {
        use crate::reba::RebaRisk;
        use crate::rula::RulaAction;
        match self {
            Self::Rula(s) => match s.action {
                RulaAction::Acceptable => "acceptable",
                RulaAction::InvestigateFurther => "investigate_further",
                RulaAction::InvestigateAndChangeSoon => "investigate_and_change_soon",
                RulaAction::InvestigateAndChangeImmediately => "investigate_and_change_immediately",
            },
            Self::Arm(s) => {
                if s.score == 1 {
                    "rula_1"
                } else {
                    "above_rula_1"
                }
            }
            Self::Reba(s) => match s.risk {
                RebaRisk::Negligible => "negligible",
                RebaRisk::Low => "low",
                RebaRisk::Medium => "medium",
                RebaRisk::High => "high",
                RebaRisk::VeryHigh => "very_high",
            },
        }
    }
}

impl Request {
    /// Scores the request.
    ///
    /// # Errors
    /// [`RulaError`] naming the invalid field.
    pub fn score(&self) -> Result<Outcome, RulaError> {
        Ok(match self {
            Self::Rula { posture, settings } => Outcome::Rula(score_rula(posture, settings)?),
            Self::Arm { posture, settings } => {
                settings.validate()?;
                Outcome::Arm(score_arm(posture, settings))
            }
            Self::Reba { posture, settings } => Outcome::Reba(score_reba(posture, settings)?),
            Self::RebaMeasured {
                measured,
                task,
                profile,
            } => Outcome::Reba(profile.profile().score(measured, task)?),
        })
    }
}
