//! The controllers' other input: this cycle's Ergonomic Workspaces and where they are placed.

use ew_query::{ErgonomicWorkspace, RotationalWorkspace};
use nalgebra::Isometry3;

/// The Ergonomic Workspaces for this cycle: the translational EW (a rigid body in the shoulder
/// frame), where the shoulder is now in the device frame (it may change every cycle, Appendix
/// E), and the rotational box.
#[derive(Debug, Clone, Copy)]
pub struct Workspaces<'a> {
    /// The translational EW, built once (ew-query).
    pub translational: &'a ErgonomicWorkspace,
    /// The operator's shoulder frame in the leader device's frame.
    pub device_from_shoulder: Isometry3<f64>,
    /// The rotational EW (default ±15° on each axis).
    pub rotational: RotationalWorkspace,
}
