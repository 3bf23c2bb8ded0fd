//! The device-to-robot-base rotation, and the twist a MoveIt Servo input takes.
//!
//! The controller maps the handle's motion onto the follower axis for axis (a leader's +x is
//! the follower's +x). When the device is mounted turned against the robot's base (a sigma.7
//! facing the operator, the robot facing the table), `device_in_base_rpy_deg` says how; the
//! commander then runs teleop-runtime's loop in the *device-aligned* frame: the measured
//! follower pose goes in through [`AxisAlignment::to_aligned`], the references come out through
//! [`AxisAlignment::to_base`], and the safety box, given in the base frame, is handed to the
//! loop as [`AxisAlignment::aligned_box`]. The rotation is restricted to multiples of 90° per
//! axis, so that the box stays axis-aligned and is the same set of points (exactly, not a
//! bounding box of a turned box).

use nalgebra::{Isometry3, Matrix3, Point3, Rotation3, UnitQuaternion, Vector3};
use teleop_runtime::SafetyBox;

use crate::Error;

/// A rotation of the device frame in the robot base frame by multiples of 90°.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AxisAlignment {
    /// `base_from_device`'s rotation.
    pub base_from_device: UnitQuaternion<f64>,
}

impl AxisAlignment {
    /// From roll (x), pitch (y), yaw (z) in degrees (`R = Rz(yaw) Ry(pitch) Rx(roll)`), each
    /// a multiple of 90.
    ///
    /// # Errors
    ///
    /// [`Error::Core`] naming `param` when an angle is not finite or not a multiple of 90°.
    pub fn from_rpy_deg(param: &str, rpy_deg: [f64; 3]) -> Result<Self, Error> {
        for a in rpy_deg {
            if !a.is_finite() || (a / 90.0 - (a / 90.0).round()).abs() > 1e-9 {
                return Err(Error::invalid(
                    param,
                    format!("{rpy_deg:?}"),
                    "three angles in degrees, each a multiple of 90 (0, 90, 180, -90, ...)",
                ));
            }
        }
        let r = Rotation3::from_euler_angles(
            rpy_deg[0].to_radians(),
            rpy_deg[1].to_radians(),
            rpy_deg[2].to_radians(),
        );
        // Exact signed permutation: the entries are -1, 0 or 1.
        let m: Matrix3<f64> = r.matrix().map(f64::round);
        Ok(Self {
            base_from_device: UnitQuaternion::from_rotation_matrix(
                &Rotation3::from_matrix_unchecked(m),
            ),
        })
    }

    /// The identity (device axes are the base's).
    #[must_use]
    pub fn identity() -> Self {
        Self {
            base_from_device: UnitQuaternion::identity(),
        }
    }

    /// A pose in the base frame, in the device-aligned frame.
    #[must_use]
    pub fn to_aligned(&self, base_from_x: &Isometry3<f64>) -> Isometry3<f64> {
        Isometry3::from_parts(
            nalgebra::Translation3::identity(),
            self.base_from_device.inverse(),
        ) * base_from_x
    }

    /// A pose in the device-aligned frame, in the base frame.
    #[must_use]
    pub fn to_base(&self, aligned_from_x: &Isometry3<f64>) -> Isometry3<f64> {
        Isometry3::from_parts(nalgebra::Translation3::identity(), self.base_from_device)
            * aligned_from_x
    }

    /// The safety box `base_box` (base frame) as the same set of points in the aligned frame.
    #[must_use]
    pub fn aligned_box(&self, base_box: &SafetyBox) -> SafetyBox {
        let inv = self.base_from_device.inverse();
        let a = inv * base_box.min_in_base_m.coords;
        let b = inv * base_box.max_in_base_m.coords;
        // Round away the quaternion's last-bit error: the rotation is a signed permutation.
        let tidy = |v: f64| if v.abs() < 1e-15 { 0.0 } else { v };
        SafetyBox::new(
            Point3::from(a.zip_map(&b, |x, y| tidy(x.min(y)))),
            Point3::from(a.zip_map(&b, |x, y| tidy(x.max(y)))),
        )
    }
}

/// The twist that moves `from` to `to` in `dt_s` (linear velocity of the origin and angular
/// velocity, both in the base frame): what MoveIt Servo's `TwistStamped` input takes.
#[must_use]
pub fn twist_between(
    from: &Isometry3<f64>,
    to: &Isometry3<f64>,
    dt_s: f64,
) -> (Vector3<f64>, Vector3<f64>) {
    let linear = (to.translation.vector - from.translation.vector) / dt_s;
    let delta = to.rotation * from.rotation.inverse();
    (linear, delta.scaled_axis() / dt_s)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_quarter_turn_maps_the_box_onto_the_same_points() {
        let base_box = SafetyBox::new(Point3::new(0.2, -0.6, 0.1), Point3::new(0.9, 0.5, 1.1));
        for rpy in [
            [0.0, 0.0, 90.0],
            [0.0, 0.0, 180.0],
            [90.0, 0.0, -90.0],
            [0.0, 270.0, 0.0],
        ] {
            let al = AxisAlignment::from_rpy_deg("device_in_base_rpy_deg", rpy).unwrap();
            let aligned = al.aligned_box(&base_box);
            // Brute force over a grid through and around the box: a point is in the base box
            // exactly when its aligned coordinates are in the aligned box.
            let steps = 23;
            for i in 0..=steps {
                for j in 0..=steps {
                    for k in 0..=steps {
                        let f = |n: usize, lo: f64, hi: f64| {
                            lo - 0.2 + (hi - lo + 0.4) * n as f64 / steps as f64
                        };
                        let p = Point3::new(f(i, 0.2, 0.9), f(j, -0.6, 0.5), f(k, 0.1, 1.1));
                        let q = al.to_aligned(&Isometry3::translation(p.x, p.y, p.z));
                        assert_eq!(
                            base_box.contains(&p),
                            aligned.contains(&Point3::from(q.translation.vector)),
                            "{rpy:?} {p:?}"
                        );
                    }
                }
            }
        }
    }

    #[test]
    fn yaw_180_turns_x_and_y_and_round_trips() {
        let al = AxisAlignment::from_rpy_deg("p", [0.0, 0.0, 180.0]).unwrap();
        let m = al.base_from_device.to_rotation_matrix();
        let expected = Matrix3::new(-1.0, 0.0, 0.0, 0.0, -1.0, 0.0, 0.0, 0.0, 1.0);
        assert!((m.matrix() - expected).abs().max() < 1e-15);
        let pose = Isometry3::from_parts(
            nalgebra::Translation3::new(0.6, 0.1, 0.5),
            UnitQuaternion::from_euler_angles(0.3, -0.2, 1.0),
        );
        let back = al.to_base(&al.to_aligned(&pose));
        assert!((back.translation.vector - pose.translation.vector).norm() < 1e-15);
        assert!(back.rotation.angle_to(&pose.rotation) < 1e-12);
        let e =
            AxisAlignment::from_rpy_deg("device_in_base_rpy_deg", [0.0, 45.0, 0.0]).unwrap_err();
        assert!(e.to_string().contains("device_in_base_rpy_deg"), "{e}");
        assert!(e.to_string().contains("multiple of 90"), "{e}");
        assert!(AxisAlignment::from_rpy_deg("p", [f64::NAN, 0.0, 0.0]).is_err());
    }

    #[test]
    fn the_twist_integrates_back_to_the_target() {
        let from = Isometry3::from_parts(
            nalgebra::Translation3::new(0.6, 0.0, 0.5),
            UnitQuaternion::from_euler_angles(0.1, 0.2, 0.3),
        );
        let to = Isometry3::from_parts(
            nalgebra::Translation3::new(0.601, -0.002, 0.5005),
            UnitQuaternion::from_euler_angles(0.105, 0.19, 0.31),
        );
        let dt = 1e-3;
        let (v, w) = twist_between(&from, &to, dt);
        // Integrate with the exponential map, an independent formulation of the same motion.
        let t = from.translation.vector + v * dt;
        let r = UnitQuaternion::from_scaled_axis(w * dt) * from.rotation;
        assert!((t - to.translation.vector).norm() < 1e-12);
        assert!(r.angle_to(&to.rotation) < 1e-12);
    }
}
