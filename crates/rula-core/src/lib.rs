#![doc = include_str!("../README.md")]
//!
//! ## API
//!
//! RULA, REBA and the two source theses' adaptations of them.
//!
//! - [`rula`]: full RULA (McAtamney & Corlett 1993), grand score 1..=7 and action level.
//! - [`arm`]: the teleoperation thesis's arm-only RULA (Table A alone, 1..=9) from elbow
//!   and wrist positions in the shoulder frame and the handle's yaw and roll; the Ergonomic
//!   Workspace is where it scores 1.
//! - [`reba`]: full REBA (Hignett & McAtamney 2000), both sides, the worse one reported;
//!   [`reba::profile`] turns measured joint angles into worksheet inputs, with the standard
//!   profile and the IMU thesis's profile.
//! - [`tables`]: the published tables.
//!
//! The band rule everywhere (spec `ergonomic-scoring.md`): the neutral band is closed on
//! both ends, every other band is closed at its far end (`[-20, 20] → 1`, `(20, 45] → 2`).
//! Angles are degrees, flexion positive. Inputs are validated; no input makes the crate
//! panic; scoring allocates nothing and does no I/O.
//!
//! ```
//! use rula_core::reba::{score_reba, RebaPosture, RebaSettings, RebaRisk};
//!
//! let score = score_reba(&RebaPosture::neutral(), &RebaSettings::default())?;
//! assert_eq!(score.score, 1);
//! assert_eq!(score.risk, RebaRisk::Negligible);
//! # Ok::<(), rula_core::RulaError>(())
//! ```

pub mod arm;
mod bands;
mod error;
pub mod reba;
#[cfg(feature = "serde")]
pub mod request;
pub mod rula;
pub mod tables;

pub use error::RulaError;
pub use nalgebra;
