#![doc = include_str!("../README.md")]
//!
//! ## API
//!
//! Haptic guidance laws for the Ergonomic Workspace (EW): the translational spring, the
//! rotational box torque, damping, saturation to the device's limits, a force-rate (slew) limit
//! and an optional time-domain passivity observer/controller.
//!
//! The laws restate Appendix B of the teleoperation thesis with the specification's correction:
//! the box torque uses the *nearest violated* bound on each axis (eqs. B.3–B.5 print `r_min`
//! for both sides). Everything the thesis left out and a real sigma.7 needs is a setting of
//! [`GuidanceSettings`] with its unit in its name; [`GuidanceSettings::default`] holds the
//! sigma.7 limits from CHAI3D's device table (12 N, 0.2 N·m).
//!
//! Real-time rules: no I/O, no threads, no locks, no allocation in [`Renderer::render`]; a
//! non-finite input renders zero, never NaN.
//!
//! # Examples
//!
//! ```
//! use haptics::{GuidanceInput, GuidanceSettings, Renderer, nalgebra::Vector3};
//!
//! let mut renderer = Renderer::new(GuidanceSettings::default())?;
//! // The handle is 5 cm above the EW and yawed 20° (5° past the +15° bound).
//! let input = GuidanceInput {
//!     position_error_m: Vector3::new(0.0, 0.0, -0.05),
//!     rotation_error_rad: Vector3::new(0.0, 0.0, -(5f64.to_radians())),
//!     ..GuidanceInput::inside()
//! };
//! // The slew limit (200 N/s) spreads the 5 N step over 25 ms at 1 kHz.
//! let first = renderer.render(&input, 1e-3);
//! assert!((first.wrench.force_n.z + 0.2).abs() < 1e-12);
//! let mut out = first;
//! for _ in 0..100 {
//!     out = renderer.render(&input, 1e-3);
//! }
//! assert!((out.wrench.force_n.z + 5.0).abs() < 1e-9);
//! assert!(out.wrench.torque_n_m.z < 0.0, "turns the handle back toward the box");
//! # Ok::<(), haptics::HapticsError>(())
//! ```

pub use nalgebra;

mod error;
pub mod laws;
pub mod passivity;
mod renderer;
mod wrench;

pub use error::HapticsError;
pub use passivity::{PassivityPort, PassivitySettings};
pub use renderer::{
    GuidanceInput, GuidanceSettings, LimitsActive, PassivityReport, Rendered, Renderer,
};
pub use wrench::Wrench;
