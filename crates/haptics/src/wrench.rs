//! The wrench sent to the leader device.

use nalgebra::Vector3;

/// A force and a torque on the leader handle, in the leader device's frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Wrench {
    /// Force on the handle, N.
    pub force_n: Vector3<f64>,
    /// Torque on the handle, N·m, one component per rotation axis (x: pitch, y: roll, z: yaw).
    pub torque_n_m: Vector3<f64>,
}

impl Wrench {
    /// No force, no torque: the safe output.
    #[must_use]
    pub fn zero() -> Self {
        Self {
            force_n: Vector3::zeros(),
            torque_n_m: Vector3::zeros(),
        }
    }

    /// Whether every component is finite.
    #[must_use]
    pub fn is_finite(&self) -> bool {
        self.force_n
            .iter()
            .chain(self.torque_n_m.iter())
            .all(|x| x.is_finite())
    }
}

impl Default for Wrench {
    fn default() -> Self {
        Self::zero()
    }
}
