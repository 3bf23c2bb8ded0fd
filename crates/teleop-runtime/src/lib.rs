#![doc = include_str!("../README.md")]
//!
//! ## API
//!
//! The haptic teleoperation loop without middleware: the controller (modal-controller)
//! between a leader device and a follower robot, behind ports that any adapter implements.
//!
//! - Ports ([`ports`]): [`LeaderDevice`] (the newest handle sample with its stamp; render a
//!   wrench), [`FollowerRobot`] (the measured state; take a reference), [`BodyTracker`] (the
//!   shoulder in the device frame, Appendix E), [`Clock`]. In-memory fakes of each in
//!   [`fakes`].
//! - [`TeleopLoop`] owns the cycle: read the ports, step the controller, check the reference
//!   (the supervisor), send the wrench and the reference, record the timing
//!   ([`LoopTiming`]: period, jitter, overruns, step time), then [`modal_controller::Controller::prepare_next`]
//!   in the idle part. Stepped by the caller ([`TeleopLoop::step`], a simulation) or paced on
//!   the caller's thread at 1 to 4 kHz on absolute deadlines ([`TeleopLoop::run_paced`]).
//! - The safe start-up and supervisor, the same for every adapter: the reference starts at the
//!   follower's measured pose; the wrench stays zero and the reference holds until the handle
//!   has been inside the EW (or [`TeleopLoop::arm`]); the reference never leaves the
//!   [`SafetyBox`] nor the [`OrientationLimit`] (a [`LoopFault`] says so); the controller's
//!   stale limit follows the leader's measured rate and a leader too slow for it is reported;
//!   parameter changes are applied at a cycle boundary or refused with the reason
//!   ([`TeleopLoop::request_change`]).
//! - Pacing and statistics ([`timing`]), and start-up work with progress ([`startup`]).
//!
//! No I/O, no threads, no middleware: adapters (drivers-ros, teleop-sim, a device SDK) depend
//! on this crate, never the reverse.
//!
//! # Examples
//!
//! ```
//! use teleop_runtime::fakes::{FakeBodyTracker, FakeClock, FakeFollower, FakeLeader};
//! use teleop_runtime::{LoopSettings, Phase, Ports, TeleopLoop};
//! use modal_controller::ew_query::{ErgonomicWorkspace, shapes};
//! use modal_controller::nalgebra::{Isometry3, Point3, UnitQuaternion};
//! use modal_controller::{ControllerKind, LeaderSample, Mode};
//!
//! let (v, t) = shapes::axis_aligned_box(Point3::new(-0.05, -0.05, -0.05), Point3::new(0.05, 0.05, 0.05));
//! let ew = ErgonomicWorkspace::from_mesh(v, t)?;
//! let measured = Isometry3::translation(0.6, 0.1, 0.5);
//! let ports = Ports {
//!     leader: FakeLeader::new(),
//!     follower: FakeFollower::at(measured),
//!     body: FakeBodyTracker::default(),
//!     clock: FakeClock::default(),
//! };
//! let mut lp = TeleopLoop::new(LoopSettings::new(ControllerKind::Proposed), &ew, ports)?;
//! for k in 0..300 {
//!     let x = if k < 10 { 0.0 } else { 1e-5 * f64::from(k - 10) }; // 1 cm/s after 10 ms
//!     lp.ports_mut().leader.sample = Some(LeaderSample::new(f64::from(k) * 1e-3, Point3::new(x, 0.0, 0.0), UnitQuaternion::identity()));
//!     let report = lp.step();
//!     lp.ports_mut().clock.advance_ns(1_000_000);
//!     if k == 0 {
//!         // The reference starts at the measured pose, never at a constant; the handle is
//!         // inside the EW, so the loop armed at once.
//!         assert_eq!(report.reference_sent, Some(measured));
//!         assert!(report.armed);
//!     }
//! }
//! assert_eq!(lp.phase(), Phase::Running);
//! let sent = lp.ports().follower.last_cartesian().unwrap();
//! assert!(sent.translation.vector.x > measured.translation.vector.x);
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

// The README's example is compiled and run with the doctests.
#[cfg(doctest)]
#[doc = include_str!("../README.md")]
struct ReadmeDoctests;

pub use ew_query;
pub use modal_controller;
pub use nalgebra;

mod error;
pub mod fakes;
#[cfg(feature = "serde")]
pub mod overlay;
pub mod ports;
pub mod startup;
mod supervisor;
mod teleop_loop;
pub mod timing;

pub use error::RuntimeError;
pub use ports::{
    BodyTracker, Clock, FixedPlacement, FollowerReference, FollowerRobot, FollowerState,
    JointState, LeaderDevice, MAX_JOINTS, MonotonicClock,
};
pub use supervisor::{
    BoxViolation, LoopFault, OrientationLimit, RATE_WINDOW, SafetyBox, StaleSettings,
};
pub use teleop_loop::{
    Arming, CycleReport, FAULT_CLEARED_AFTER_S, IdleWork, LoopSettings, LoopTiming,
    ParameterChange, Phase, Ports, TeleopLoop,
};
