//! The guidance laws as pure functions (Appendix B of the teleoperation thesis, corrected).
//!
//! The renderer ([`crate::Renderer`]) composes these; they are public so that a user can render
//! a single law, and so that tests can check each one on its own.

use nalgebra::Vector3;

/// The translational guidance spring, eq. B.2: `f = k d` with `d = p_closest − p`.
///
/// `position_error_m` is `d`, the vector from the handle to the closest point of the EW surface
/// (zero inside the EW), so the force points back toward the EW and grows linearly with the
/// distance.
///
/// # Examples
///
/// ```
/// use haptics::{laws::spring_force, nalgebra::Vector3};
/// // 2 cm outside the EW, the EW lies toward −x: 2 N toward −x with the thesis's 100 N/m.
/// let f = spring_force(&Vector3::new(-0.02, 0.0, 0.0), 100.0);
/// assert!((f - Vector3::new(-2.0, 0.0, 0.0)).norm() < 1e-12);
/// ```
#[must_use]
pub fn spring_force(position_error_m: &Vector3<f64>, stiffness_n_per_m: f64) -> Vector3<f64> {
    position_error_m * stiffness_n_per_m
}

/// The per-axis violation of the rotational box: `r − r_bound` on each axis outside
/// `[lower, upper]`, with `r_bound` the *nearest violated* bound, and 0 on axes inside.
///
/// This is the correction the specification makes to eqs. B.3–B.5, which write `r_min` for
/// both sides (which makes the torque jump by `k_t (r_max − r_min)` at `r_max`).
#[must_use]
pub fn box_violation(
    rotation_rad: &Vector3<f64>,
    lower_rad: &Vector3<f64>,
    upper_rad: &Vector3<f64>,
) -> Vector3<f64> {
    Vector3::from_fn(|i, _| {
        let r = rotation_rad[i];
        if r < lower_rad[i] {
            r - lower_rad[i]
        } else if r > upper_rad[i] {
            r - upper_rad[i]
        } else {
            0.0
        }
    })
}

/// The rotational box torque, eqs. B.3–B.5 with the nearest violated bound:
/// `t_i = k_t (r_bound,i − r_i)` outside the box on axis `i`, 0 inside.
///
/// Equivalently `t = −k_t · violation` with `violation` from [`box_violation`] (or from
/// `ew_query::RotationalQuery::violation_rad`).
///
/// # Examples
///
/// ```
/// use haptics::{laws::box_torque, nalgebra::Vector3};
/// let bound = 15f64.to_radians();
/// let (lower, upper) = (Vector3::repeat(-bound), Vector3::repeat(bound));
/// // Yaw 5° above +15°: the torque turns the handle back, toward −yaw.
/// let t = box_torque(&Vector3::new(0.0, 0.0, 20f64.to_radians()), &lower, &upper, 0.5);
/// assert!((t.z - 0.5 * -(5f64.to_radians())).abs() < 1e-12);
/// assert_eq!((t.x, t.y), (0.0, 0.0));
/// ```
#[must_use]
pub fn box_torque(
    rotation_rad: &Vector3<f64>,
    lower_rad: &Vector3<f64>,
    upper_rad: &Vector3<f64>,
    rotational_stiffness_n_m_per_rad: f64,
) -> Vector3<f64> {
    torque_from_violation(
        &box_violation(rotation_rad, lower_rad, upper_rad),
        rotational_stiffness_n_m_per_rad,
    )
}

/// The box torque from a precomputed violation (`r − r_bound`, 0 inside): `t = −k_t · violation`.
#[must_use]
pub fn torque_from_violation(
    violation_rad: &Vector3<f64>,
    rotational_stiffness_n_m_per_rad: f64,
) -> Vector3<f64> {
    -violation_rad * rotational_stiffness_n_m_per_rad
}

/// Scales `v` down to `max_norm` if it is longer, keeping its direction.
///
/// Returns the result and whether it was scaled. A non-finite `v` gives the zero vector
/// (reported as scaled): a device must never be sent NaN.
#[must_use]
pub fn saturate(v: &Vector3<f64>, max_norm: f64) -> (Vector3<f64>, bool) {
    let norm = v.norm();
    if !norm.is_finite() {
        return (Vector3::zeros(), true);
    }
    if norm > max_norm {
        (v * (max_norm / norm), true)
    } else {
        (*v, false)
    }
}

/// Moves from `previous` toward `target` by at most `max_step` (Euclidean norm).
///
/// Returns the result and whether the step was limited. The result lies on the segment
/// between the two, so it stays inside any ball (any saturation limit) that holds both.
#[must_use]
pub fn slew_limit(
    previous: &Vector3<f64>,
    target: &Vector3<f64>,
    max_step: f64,
) -> (Vector3<f64>, bool) {
    let (step, limited) = saturate(&(target - previous), max_step);
    (previous + step, limited)
}

/// Potential energy (J) stored in a radial spring of stiffness `k` whose force saturates at
/// `max_force_n`, stretched by `distance_m >= 0`.
///
/// `½ k x²` up to the saturation distance `x_s = F/k`, then `F (x − x_s / 2)`: the exact
/// potential of the saturated spring field, used by the passivity observer.
#[must_use]
pub fn saturated_spring_energy_j(distance_m: f64, stiffness: f64, max_force_n: f64) -> f64 {
    if stiffness <= 0.0 {
        return 0.0;
    }
    let x_s = max_force_n / stiffness;
    if distance_m <= x_s {
        0.5 * stiffness * distance_m * distance_m
    } else {
        max_force_n * (distance_m - 0.5 * x_s)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn violation_uses_the_nearest_bound_on_both_sides() {
        let lower = Vector3::new(-0.2, -0.3, -0.4);
        let upper = Vector3::new(0.2, 0.3, 0.4);
        let v = box_violation(&Vector3::new(0.25, -0.35, 0.0), &lower, &upper);
        assert!((v.x - 0.05).abs() < 1e-12);
        assert!((v.y + 0.05).abs() < 1e-12);
        assert!(v.z.abs() < 1e-15);
    }

    #[test]
    fn thesis_formula_jumps_at_the_upper_bound() {
        // Eq. B.3 as printed: t = k (r_min − r) for r > r_max. At r = 20°, with ±15°,
        // it gives k(−35°): correct sign, but a magnitude that jumps from 0 to k·30° at the
        // boundary. Our law is continuous at the boundary and equals k(r_max − r).
        let b = 15f64.to_radians();
        let (lower, upper) = (Vector3::repeat(-b), Vector3::repeat(b));
        let just_outside = box_torque(&Vector3::new(b + 1e-9, 0.0, 0.0), &lower, &upper, 1.0);
        assert!(just_outside.x.abs() < 1e-8, "continuous at the bound");
        let printed = 1.0 * (-b - (b + 1e-9));
        assert!(
            printed.abs() > 0.5,
            "the printed law jumps by k·30° at the bound"
        );
    }

    #[test]
    fn saturation_keeps_direction_and_rejects_nan() {
        let (v, s) = saturate(&Vector3::new(30.0, 40.0, 0.0), 12.0);
        assert!(s);
        assert!((v - Vector3::new(7.2, 9.6, 0.0)).norm() < 1e-12);
        let (z, s) = saturate(&Vector3::new(f64::NAN, 0.0, 0.0), 12.0);
        assert!(s);
        assert_eq!(z, Vector3::zeros());
    }

    #[test]
    fn saturated_energy_is_the_integral_of_the_force() {
        // Independent check: integrate F(x) = min(kx, F_max) with the midpoint rule.
        let (k, f_max) = (100.0, 3.0);
        for &x in &[0.0, 0.01, 0.03, 0.05, 0.2] {
            let n = 20_000;
            let h = x / f64::from(n);
            let integral: f64 = (0..n)
                .map(|i| (k * (f64::from(i) + 0.5) * h).min(f_max) * h)
                .sum();
            assert!(
                (saturated_spring_energy_j(x, k, f_max) - integral).abs() < 1e-6,
                "x = {x}"
            );
        }
    }
}
