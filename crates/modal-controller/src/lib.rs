#![doc = include_str!("../README.md")]
//!
//! ## API
//!
//! The ergonomics-based multimodal teleoperation controller (Fig. 4 of the teleoperation
//! thesis) and the baselines it is compared with, behind one [`Controller`] trait.
//!
//! Each cycle, [`Controller::step`] takes a timestamped [`LeaderSample`] (the handle's pose),
//! the Ergonomic Workspaces ([`Workspaces`]: the translational EW from `ew-query`, placed by
//! `device_from_shoulder`, and the rotational box) and the period `dt_s`, and returns a
//! [`Command`]: the follower reference pose, the leader wrench, the mode of each channel and
//! diagnostics. It is a pure state machine: no I/O, no threads, no locks, no allocation.
//!
//! - [`MultimodalController`]: translation and rotation each in pose mode inside the EW and in
//!   force–velocity mode outside it; rotations on SO(3) ([`RotationLaw::So3`], the default) or
//!   added as Euler vectors exactly as the thesis ([`RotationLaw::ThesisEuler`]).
//! - [`ConventionalController`]: pose–pose 1:1, the thesis's baseline.
//! - [`ClutchController`]: pose–pose 1:1 with clutch indexing.
//!
//! Safety shared by all three: follower velocity and acceleration limits ([`MotionLimits`]), a
//! watchdog on missing, stale or out-of-order samples and a NaN guard (hold the reference,
//! zero the wrench, report a [`Fault`]), and re-anchoring (bumpless transfer) on every mode
//! change and recovery. `docs/controller.md` gives the laws and the reasons for each default.
//!
//! # Examples
//!
//! ```
//! use modal_controller::ew_query::{ErgonomicWorkspace, RotationalWorkspace, shapes};
//! use modal_controller::nalgebra::{Isometry3, Point3, UnitQuaternion};
//! use modal_controller::{Controller, LeaderSample, Mode, MultimodalController, MultimodalSettings, Workspaces};
//!
//! // A 10 cm cube around the device's centre stands in for a real EW.
//! let (vertices, triangles) = shapes::axis_aligned_box(Point3::new(-0.05, -0.05, -0.05), Point3::new(0.05, 0.05, 0.05));
//! let ew = ErgonomicWorkspace::from_mesh(vertices, triangles)?;
//! let workspaces = Workspaces {
//!     translational: &ew,
//!     device_from_shoulder: Isometry3::identity(),
//!     rotational: RotationalWorkspace::default(),
//! };
//! let mut controller = MultimodalController::new(MultimodalSettings::thesis(), &Isometry3::identity())?;
//! let dt_s = 1e-3;
//!
//! // Inside the EW: pose mode, no force, the follower follows the handle 1:1.
//! let _ = controller.step(&LeaderSample::new(0.000, Point3::origin(), UnitQuaternion::identity()), &workspaces, dt_s);
//! let c = controller.step(&LeaderSample::new(0.001, Point3::new(0.01, 0.0, 0.0), UnitQuaternion::identity()), &workspaces, dt_s);
//! assert_eq!(c.translation_mode, Mode::Pose);
//! assert!((c.follower_reference.translation.vector.x - 0.01).abs() < 1e-12);
//! assert_eq!(c.leader_wrench.force_n.norm(), 0.0);
//!
//! // 3 cm past the +x face: velocity mode, 3 N back toward the EW, follower moving along +x
//! // at s_p · 3 N = 0.06 m/s.
//! let c = controller.step(&LeaderSample::new(0.002, Point3::new(0.08, 0.0, 0.0), UnitQuaternion::identity()), &workspaces, dt_s);
//! assert_eq!(c.translation_mode, Mode::Velocity);
//! assert!((c.leader_wrench.force_n.x + 3.0).abs() < 1e-9);
//! assert!((c.diagnostics.commanded_velocity_m_per_s.x - 0.06).abs() < 1e-9);
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

// The README's sketch is compiled and run with the doctests.
#[cfg(doctest)]
#[doc = include_str!("../README.md")]
struct ReadmeDoctests;

pub use ew_query;
pub use haptics;
pub use nalgebra;

mod baselines;
mod command;
mod error;
mod fault;
mod kind;
mod mode;
mod multimodal;
mod safety;
mod sample;
mod settings;
mod so3;
mod warm;
mod workspaces;

pub use baselines::{ClutchController, ConventionalController};
pub use command::{Command, Diagnostics, LimitFlags};
pub use error::ControllerError;
pub use fault::Fault;
pub use kind::ControllerKind;
pub use mode::Mode;
pub use multimodal::MultimodalController;
pub use sample::{ClutchPedal, LeaderSample};
pub use settings::{
    BaselineSettings, Boundary, EwQueryPolicy, ModeSwitch, MotionLimits, MultimodalSettings,
    RotationLaw, WatchdogSettings,
};
pub use workspaces::Workspaces;

use nalgebra::Isometry3;

/// One teleoperation controller: leader samples in, follower reference and leader wrench out.
///
/// Call exactly one of [`Controller::step`] or [`Controller::step_without_sample`] per cycle.
pub trait Controller {
    /// One cycle of period `dt_s` with a leader sample. A sample with the previous timestamp
    /// counts as a repeat (no new data) and is accepted within `watchdog.stale_after_s`.
    fn step(&mut self, sample: &LeaderSample, workspaces: &Workspaces<'_>, dt_s: f64) -> Command;

    /// One cycle with no sample: the last one is repeated within `watchdog.stale_after_s`,
    /// after which the controller holds ([`Fault::Stale`]).
    fn step_without_sample(&mut self, workspaces: &Workspaces<'_>, dt_s: f64) -> Command;

    /// Optional, in the idle part of a cycle, after the command has been sent: runs the EW
    /// query where the handle is expected at the next step (its last position plus its last
    /// increment), so that the memory the next step's query reads (the grid cell's list and
    /// the triangle records) is already in the cache; it lowers the step's p99 on a haptic-like
    /// path (docs/BENCHMARKS.md#haptics-and-modal-controller). It
    /// changes nothing that a step computes (it has its own query cache); it costs one EW query
    /// of the cycle's idle time. The default does nothing.
    fn prepare_next(&mut self, workspaces: &Workspaces<'_>) {
        let _ = workspaces;
    }

    /// Takes new settings at a cycle boundary (between two steps), keeping the state, so the
    /// reference and the wrench stay continuous. The pose–pose baselines read only `limits` and
    /// `watchdog`.
    ///
    /// # Errors
    ///
    /// [`ControllerError::InvalidSetting`] / [`ControllerError::Guidance`] for a setting out of
    /// range, [`ControllerError::NotChangeableWhileRunning`] for `rotation_law` (the rotation
    /// state has another form); the controller is then unchanged.
    fn update_settings(&mut self, settings: &MultimodalSettings) -> Result<(), ControllerError>;

    /// The current follower reference.
    fn follower_reference(&self) -> Isometry3<f64>;

    /// Restarts from `follower_reference` (e.g. the follower's measured pose), at rest; the
    /// next fresh sample anchors the handle to it.
    ///
    /// # Errors
    ///
    /// [`ControllerError::NonFiniteReference`] for a non-finite pose (the state is unchanged).
    fn reset(&mut self, follower_reference: &Isometry3<f64>) -> Result<(), ControllerError>;
}
