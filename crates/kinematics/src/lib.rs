#![doc = include_str!("../README.md")]
//!
//! ## API
//!
//! URDF serial chains: forward kinematics, geometric Jacobian and QP differential IK (clarabel).
//!
//! - [`Chain`]: a serial chain loaded from URDF (revolute, continuous, prismatic and fixed
//!   joints), the pose of every link, the geometric Jacobian.
//! - [`DifferentialIk`]: one QP per control step from a Cartesian twist to joint velocities, with
//!   joint position, velocity and acceleration limits as constraints, damping near singularities
//!   and a null-space posture task.
//! - [`PositionIk`]: positional IK by iterating the QP from a seed, with restarts; an unreachable
//!   target is an error carrying its residual.
//! - [`FollowerTracker`]: reference tip poses at 1 kHz to joint commands.
//! - [`robots`]: the shipped KUKA LBR iiwa 14 and Rethink Sawyer models.
//!
//! # Examples
//!
//! ```
//! use kinematics::{robots, FollowerTracker, PositionIk, PositionIkSettings, TrackerSettings};
//! use kinematics::nalgebra::{Isometry3, Vector3};
//!
//! let chain = robots::iiwa14()?;
//! // At zero the flange is 1.306 m above the base.
//! let home = [0.0; 7];
//! let flange = chain.tip_pose(&home)?;
//! assert!((flange.translation.z - 1.306).abs() < 1e-12);
//!
//! // Positional IK back to a pose reached by known joint positions.
//! let known = [0.3, 0.5, -0.2, -1.2, 0.4, 0.8, 0.1];
//! let target = chain.tip_pose(&known)?;
//! let mut ik = PositionIk::new(chain.clone(), PositionIkSettings::default())?;
//! let solution = ik.solve(&target, &[0.0, 0.3, 0.0, -1.0, 0.0, 0.5, 0.0])?;
//! assert!(solution.position_error_m < 1e-6);
//!
//! // Follower tracking: a reference 1 mm above the current flange pose.
//! let start = [0.0, 0.5, 0.0, -1.2, 0.0, 0.8, 0.0];
//! let mut tracker = FollowerTracker::new(chain, TrackerSettings::default(), &start)?;
//! let reference = Isometry3::from_parts(
//!     (tracker.tip_pose().translation.vector + Vector3::new(0.0, 0.0, 0.001)).into(),
//!     tracker.tip_pose().rotation,
//! );
//! let mut command = tracker.track(&reference, 0.001)?;
//! for _ in 0..200 {
//!     command = tracker.track(&reference, 0.001)?;
//! }
//! assert!(command.position_error_m < 1e-5);
//! # Ok::<(), kinematics::KinematicsError>(())
//! ```

pub use nalgebra;
pub use urdf_rs;

mod chain;
mod diff_ik;
mod error;
mod position_ik;
mod qp;
pub mod robots;
mod tracking;

pub use chain::{Chain, Joint, JointKind, JointLimits, Link};
pub use diff_ik::{ActiveLimits, DiffIkSettings, DiffIkStep, DifferentialIk, PoseError, Twist};
pub use error::KinematicsError;
pub use position_ik::{IkSolution, PositionIk, PositionIkSettings};
pub use tracking::{FollowerTracker, JointCommand, TrackerSettings};
