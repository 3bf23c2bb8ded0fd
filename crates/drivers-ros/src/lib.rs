#![doc = include_str!("../README.md")]
//!
//! ## API
//!
//! ROS1 nodes around the ergonomics-aware teleoperation controller: the commander (leader
//! pose in, follower reference, leader wrench, modes and diagnostics out), the RULA node, the
//! follower node (iiwa joint commands) and a leader simulator.
//!
//! Everything that decides something is plain Rust here and tested without ROS: parameters
//! with documented defaults ([`params`], [`commander::CommanderParams`]), message validation
//! with one log line per rejected message ([`gate`]), the control core ([`commander`]), loop
//! pacing and statistics ([`timing`]). The `ros` feature adds the rosrust adapters and the node
//! binaries; the default build needs neither ROS nor rosrust.
//!
//! # Examples
//!
//! ```
//! use drivers_ros::gate::{PoseGate, PoseGateSettings, PoseInput, Rejection, Stamp, StampSource};
//!
//! let mut gate = PoseGate::new(PoseGateSettings {
//!     frame_id: "leader_base".into(),
//!     quaternion_tolerance: 1e-3,
//!     stamp_source: StampSource::Header,
//! });
//! let received = Stamp { sec: 10, nsec: 0 };
//! let mut msg = PoseInput {
//!     stamp: Stamp { sec: 9, nsec: 500_000_000 },
//!     frame_id: "leader_base",
//!     position_m: [0.01, 0.0, 0.0],
//!     orientation_xyzw: [0.0, 0.0, 0.0, 1.0],
//! };
//! assert!(gate.accept(&msg, received).is_ok());
//!
//! // The same stamp again is a repeat, and a NaN is never forwarded.
//! assert!(matches!(gate.accept(&msg, received), Err(Rejection::NotNewer { .. })));
//! msg.stamp.nsec += 1;
//! msg.position_m[0] = f64::NAN;
//! assert_eq!(gate.accept(&msg, received).unwrap_err().to_string(), "pose.position.x is not finite");
//! ```

mod error;

pub mod commander;
pub mod follower;
pub mod gate;
pub mod handover_node;
pub mod leader_sim;
pub mod params;
pub mod rula_depth;
pub mod rula_node;

pub use error::Error;

/// Loop pacing and statistics: teleop-runtime's (moved there so every adapter shares them).
pub use teleop_runtime::timing;

#[cfg(feature = "ros")]
pub mod ros;
