//! The controllers' input from the leader: one timestamped handle sample and the clutch pedal.

use nalgebra::{Point3, UnitQuaternion, Vector3};

/// The operator's clutch pedal (or button). Only [`crate::ClutchController`] reads it; the
/// other controllers ignore it.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum ClutchPedal {
    /// Not pressed: the follower follows the handle.
    #[default]
    Released,
    /// Pressed: the follower holds while the handle moves freely (re-indexing).
    Pressed,
}

/// One timestamped sample of the leader handle.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LeaderSample {
    /// When the device measured the pose, seconds on the device's clock. Must increase from
    /// sample to sample; an equal value is a repeat of the previous sample.
    pub timestamp_s: f64,
    /// Handle position in the leader device's frame, metres.
    pub position_in_device_m: Point3<f64>,
    /// Handle orientation against its neutral orientation, `device_from_handle`. Its angles
    /// `(pitch about x, roll about y, yaw about z)` are the nalgebra Euler angles of
    /// `R = Rz(yaw) Ry(roll) Rx(pitch)`; the rotational EW is a box on them.
    pub rotation: UnitQuaternion<f64>,
    /// The clutch pedal. Default [`ClutchPedal::Released`].
    pub clutch: ClutchPedal,
}

impl LeaderSample {
    /// A sample with the clutch released.
    #[must_use]
    pub fn new(
        timestamp_s: f64,
        position_in_device_m: Point3<f64>,
        rotation: UnitQuaternion<f64>,
    ) -> Self {
        Self {
            timestamp_s,
            position_in_device_m,
            rotation,
            clutch: ClutchPedal::Released,
        }
    }

    /// The handle's rotation angles `(pitch about x, roll about y, yaw about z)`, radians.
    #[must_use]
    pub fn rotation_angles_rad(&self) -> Vector3<f64> {
        crate::so3::euler_angles(&self.rotation)
    }
}
