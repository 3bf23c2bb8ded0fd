#![doc = include_str!("../README.md")]
//!
//! ## API
//!
//! Simulation of the teleoperation thesis's validation task: a sigma.7-like leader device, a
//! virtual seated operator, the proposed multimodal controller and its baselines
//! (`modal-controller`), the follower robot (a KUKA LBR iiwa 14 driven through
//! `kinematics::FollowerTracker` by default, or a first-order lag model: [`follower`]),
//! per-cycle recording (CSV, MCAP), the thesis's figures (Figs. 7, 9, 10) and a summary table.
//!
//! The operator is physics, not a script: the hand is a spring–damper pulling the handle toward
//! where the operator intends it ([`operator::HandSettings`]), the device renders the
//! controller's guidance force against it ([`device`]), and the controller switches modes from
//! where the handle ends up. The operator only moves the hand's intention: by default the
//! [`perceptual`] operator, which senses the follower through a reaction delay, the force and
//! torque in the hand and its own arm's RULA, and never the EW; the scripted [`policy`] (which
//! plans with EW queries) is the named alternative (`[operator] model = "scripted"`). The arm's posture follows the handle by analytic inverse kinematics of the 4-DoF arm
//! with the RULA-minimising swivel angle, scored by `rula-core` ([`operator::ArmModel`]).
//!
//! Entry points: [`reproduction::reproduce`] (the thesis reproduction, what `teleop-sim demo`
//! runs), [`scenario::Scenario`] (TOML files, three shipped), [`sim::OperatorEw`] (the
//! operator's EW from `ew-builder`), [`sim::run`], [`output::write_comparison`].
//!
//! ```
//! use teleop_sim::nalgebra::Point3;
//! use teleop_sim::operator::{ArmModel, ArmSettings, Seating};
//!
//! let arm = ArmModel::new(ArmSettings::default(), teleop_sim::rula_core::arm::ArmRulaSettings::default())?;
//! // Upper arm hanging, forearm forward and level: the thesis's ideal posture, RULA 1.
//! let pose = arm.solve(&Point3::new(0.0, 0.29, -0.30), 0.0, 0.0)?;
//! assert_eq!(pose.rula.score, 1);
//! assert!((pose.elbow_in_shoulder_m.coords.norm() - 0.30).abs() < 1e-9);
//! // The same hand with the handle turned 30° in yaw: the wrist score rises.
//! assert!(arm.solve(&Point3::new(0.0, 0.29, -0.30), 30.0, 0.0)?.rula.score > 1);
//! // Leaning forward 15° about the hips carries the shoulder forward and down.
//! let seating = Seating::default();
//! let upright = seating.device_from_shoulder(0.0).translation.vector;
//! let leaning = seating.device_from_shoulder(15f64.to_radians()).translation.vector;
//! assert!(leaning.y > upright.y + 0.1 && leaning.z < upright.z);
//!
//! // The follower starts at the origin of its global frame, the iiwa's flange at the start
//! // joints; a step of the reference 1 cm along the global y axis is followed within 0.6 s.
//! use teleop_sim::follower::{Follower, FollowerSettings};
//! let settings = FollowerSettings::default();
//! let mut follower = Follower::new(&settings)?;
//! let reference = teleop_sim::nalgebra::Isometry3::translation(0.0, 0.01, 0.0);
//! for _ in 0..600 {
//!     follower.track(&reference, 1e-3);
//! }
//! let status = follower.track(&reference, 1e-3);
//! assert!(status.position_error_m.norm() < 1e-6 && !status.off_track);
//! assert_eq!(follower.joints().map(|(q, _)| q.len()), Some(7));
//! # Ok::<(), teleop_sim::SimError>(())
//! ```

pub use nalgebra;
pub use rula_core;

pub mod device;
pub mod error;
pub mod follower;
pub mod operator;
pub mod output;
pub mod perceptual;
pub mod plots;
pub mod policy;
pub mod record;
pub mod reproduction;
pub mod scenario;
pub mod sim;
pub mod smoothing;
pub mod study;
pub mod summary;

pub use error::SimError;
