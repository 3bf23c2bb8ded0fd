//! The rotational EW: a per-axis box on the handle's rotation.

use nalgebra::Vector3;

use crate::EwError;

/// The rotational Ergonomic Workspace: a box on the handle's rotation angles against its
/// neutral orientation, `(pitch about x, roll about y, yaw about z)` in radians.
///
/// The thesis uses `[−15°, 15°]` on every axis ([`RotationalWorkspace::symmetric_deg`]`(15.0)`).
/// The fields are public for reading; build one through [`RotationalWorkspace::new`] or
/// [`RotationalWorkspace::symmetric_deg`], which validate the bounds.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RotationalWorkspace {
    /// Lower bound per axis in radians.
    pub lower_rad: Vector3<f64>,
    /// Upper bound per axis in radians.
    pub upper_rad: Vector3<f64>,
}

/// The answer of [`RotationalWorkspace::check`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RotationalQuery {
    /// Whether every axis is within its bounds (bounds included).
    pub inside: bool,
    /// Per axis, `r − bound` for the nearest violated bound (positive above the upper bound,
    /// negative below the lower bound), 0 where the axis is within its bounds, NaN where the
    /// input angle is NaN. The torque law is `t = −k_t · violation_rad`, i.e.
    /// `k_t (r_bound − r)` with the nearest violated bound (the spec's correction of the
    /// thesis's eq. B.3–B.5, which used `r_min` on both sides).
    pub violation_rad: Vector3<f64>,
}

impl RotationalWorkspace {
    /// The thesis's default: `±15°` on every axis.
    pub const DEFAULT_HALF_WIDTH_DEG: f64 = 15.0;

    /// A box with the given bounds.
    ///
    /// # Errors
    ///
    /// [`EwError::RotationalBound`] unless every bound is finite, within `[−π, π]`, and
    /// `lower <= upper`.
    pub fn new(lower_rad: Vector3<f64>, upper_rad: Vector3<f64>) -> Result<Self, EwError> {
        for axis in 0..3 {
            let (lower, upper) = (lower_rad[axis], upper_rad[axis]);
            let pi = std::f64::consts::PI;
            let valid = lower.is_finite()
                && upper.is_finite()
                && lower <= upper
                && lower >= -pi
                && upper <= pi;
            if !valid {
                return Err(EwError::RotationalBound {
                    axis,
                    lower_rad: lower,
                    upper_rad: upper,
                });
            }
        }
        Ok(RotationalWorkspace {
            lower_rad,
            upper_rad,
        })
    }

    /// The box `[−h, h]` on every axis, `h` in degrees.
    ///
    /// # Errors
    ///
    /// [`EwError::RotationalHalfWidth`] unless `h` is finite and in `[0, 180]`.
    pub fn symmetric_deg(half_width_deg: f64) -> Result<Self, EwError> {
        if !(half_width_deg.is_finite() && (0.0..=180.0).contains(&half_width_deg)) {
            return Err(EwError::RotationalHalfWidth { half_width_deg });
        }
        let h = half_width_deg.to_radians();
        RotationalWorkspace::new(Vector3::repeat(-h), Vector3::repeat(h))
    }

    /// Checks a rotation `(pitch about x, roll about y, yaw about z)` in radians.
    ///
    /// A NaN angle is never inside and gives a NaN violation on its axis.
    #[must_use]
    pub fn check(&self, rotation_rad: &Vector3<f64>) -> RotationalQuery {
        let mut violation_rad = Vector3::zeros();
        let mut inside = true;
        for axis in 0..3 {
            let r = rotation_rad[axis];
            if r.is_nan() {
                violation_rad[axis] = f64::NAN;
                inside = false;
            } else if r > self.upper_rad[axis] {
                violation_rad[axis] = r - self.upper_rad[axis];
                inside = false;
            } else if r < self.lower_rad[axis] {
                violation_rad[axis] = r - self.lower_rad[axis];
                inside = false;
            }
        }
        RotationalQuery {
            inside,
            violation_rad,
        }
    }
}

impl Default for RotationalWorkspace {
    /// `±15°` on every axis, the thesis's rotational EW.
    fn default() -> Self {
        let h = RotationalWorkspace::DEFAULT_HALF_WIDTH_DEG.to_radians();
        RotationalWorkspace {
            lower_rad: Vector3::repeat(-h),
            upper_rad: Vector3::repeat(h),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn default_is_fifteen_degrees() {
        let box_ = RotationalWorkspace::default();
        assert_eq!(box_, RotationalWorkspace::symmetric_deg(15.0).unwrap());
        assert!((box_.upper_rad.x - 15.0_f64.to_radians()).abs() < 1e-15);
    }

    #[test]
    fn nearest_violated_bound_on_each_side() {
        let box_ = RotationalWorkspace::symmetric_deg(15.0).unwrap();
        let h = 15.0_f64.to_radians();
        let q = box_.check(&Vector3::new(0.3, -0.3, 0.1));
        assert!(!q.inside);
        assert!((q.violation_rad.x - (0.3 - h)).abs() < 1e-15);
        assert!((q.violation_rad.y - (-0.3 + h)).abs() < 1e-15);
        assert_eq!(q.violation_rad.z, 0.0);
        let q = box_.check(&Vector3::new(h, -h, 0.0));
        assert!(q.inside, "bounds are part of the box");
        assert_eq!(q.violation_rad, Vector3::zeros());
    }

    #[test]
    fn nan_is_never_inside() {
        let q = RotationalWorkspace::default().check(&Vector3::new(f64::NAN, 0.0, 0.0));
        assert!(!q.inside);
        assert!(q.violation_rad.x.is_nan());
        assert_eq!(q.violation_rad.y, 0.0);
    }

    #[test]
    fn bad_bounds_are_rejected() {
        assert!(RotationalWorkspace::symmetric_deg(-1.0).is_err());
        assert!(RotationalWorkspace::symmetric_deg(f64::NAN).is_err());
        assert!(RotationalWorkspace::symmetric_deg(181.0).is_err());
        let err =
            RotationalWorkspace::new(Vector3::new(0.1, 0.0, 0.0), Vector3::zeros()).unwrap_err();
        assert!(matches!(err, EwError::RotationalBound { axis: 0, .. }));
        assert!(
            RotationalWorkspace::new(Vector3::repeat(-1.0), Vector3::new(1.0, 1.0, 4.0)).is_err()
        );
    }

    #[test]
    fn asymmetric_box() {
        let box_ =
            RotationalWorkspace::new(Vector3::new(-0.1, -0.2, -0.3), Vector3::new(0.5, 0.2, 0.0))
                .unwrap();
        let q = box_.check(&Vector3::new(0.4, -0.25, 0.1));
        assert!(!q.inside);
        assert_eq!(q.violation_rad.x, 0.0);
        assert!((q.violation_rad.y + 0.05).abs() < 1e-15);
        assert!((q.violation_rad.z - 0.1).abs() < 1e-15);
    }
}
