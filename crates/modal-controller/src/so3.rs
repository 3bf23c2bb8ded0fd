//! The rotation conversions of one controller step, without the transcendental calls that a
//! haptic-rate step does not need.
//!
//! Per cycle the rotations involved are tiny (at 4 kHz, 80 rad/s turns 0.02 rad), and for
//! such angles the exponential and logarithm maps of SO(3) are short power series that are
//! exact to double precision, as in Sophus and manif. Larger angles, and anything not finite,
//! take nalgebra's general path, so the results are nalgebra's (`from_scaled_axis`,
//! `scaled_axis`, `euler_angles`) to within a few units in the last place everywhere.

use nalgebra::{Quaternion, UnitQuaternion, Vector3};

/// Below this squared half-angle (`(θ/2)² < 4e-3`, `θ < 0.126 rad`) [`exp`] uses its series
/// to the 8th power; the first term left out is below `(θ/2)^10 / 10! < 3e-19`, and the last
/// one kept reaches `6e-15` (a unit test checks that it is needed).
const EXP_SERIES_MAX_HALF_ANGLE_SQ: f64 = 4e-3;

/// Below this `(|v| / w)²` (`tan(θ/2) < 0.02`, `θ < 0.04 rad`) [`log`] uses its series to the
/// 8th power; the first term left out is below `(|v| / w)^10 / 11 < 1e-18` relative, and the
/// last one kept reaches `3e-15`.
const LOG_SERIES_MAX_TAN_HALF_SQ: f64 = 4e-4;

/// The rotation by the rotation vector `omega_rad` (axis times angle), as
/// `UnitQuaternion::from_scaled_axis`.
#[inline]
pub(crate) fn exp(omega_rad: &Vector3<f64>) -> UnitQuaternion<f64> {
    let h2 = 0.25 * omega_rad.norm_squared();
    if h2 < EXP_SERIES_MAX_HALF_ANGLE_SQ {
        // q = (cos h, (sin h / h) (ω / 2)) with h = θ / 2, both by their Taylor series.
        let cos_h = 1.0 - h2 / 2.0 * (1.0 - h2 / 12.0 * (1.0 - h2 / 30.0 * (1.0 - h2 / 56.0)));
        let sinc_h = 1.0 - h2 / 6.0 * (1.0 - h2 / 20.0 * (1.0 - h2 / 42.0 * (1.0 - h2 / 72.0)));
        let v = omega_rad * (0.5 * sinc_h);
        UnitQuaternion::new_unchecked(Quaternion::new(cos_h, v.x, v.y, v.z))
    } else {
        UnitQuaternion::from_scaled_axis(*omega_rad)
    }
}

/// The rotation vector of `rotation` (axis times angle, the angle in `[0, π]`), as
/// `UnitQuaternion::scaled_axis`.
#[inline]
pub(crate) fn log(rotation: &UnitQuaternion<f64>) -> Vector3<f64> {
    let q = rotation.quaternion();
    let w = q.w.abs();
    let v = if q.w >= 0.0 { q.imag() } else { -q.imag() };
    // NaN fails the test too, and goes to the general path.
    let inverse_w = 1.0 / w;
    let t2 = v.norm_squared() * inverse_w * inverse_w;
    if t2 < LOG_SERIES_MAX_TAN_HALF_SQ {
        // θ = 2 atan(t) with t = |v| / w, and θ v / |v| = v (2 / w) atan(t) / t.
        let atan_over_t =
            1.0 - t2 / 3.0 + t2 * t2 / 5.0 - t2 * t2 * t2 / 7.0 + t2 * t2 * t2 * t2 / 9.0;
        v * (2.0 * inverse_w * atan_over_t)
    } else {
        rotation.scaled_axis()
    }
}

/// The Euler angles `(x, y, z)` of `rotation = Rz(z) Ry(y) Rx(x)`, as
/// `UnitQuaternion::euler_angles` (Slabaugh's method on the five matrix entries it reads,
/// without dividing both arguments of each `atan2` by the same positive `cos y`).
#[inline]
pub(crate) fn euler_angles(rotation: &UnitQuaternion<f64>) -> Vector3<f64> {
    let q = rotation.quaternion();
    let (i, j, k, w) = (q.i, q.j, q.k, q.w);
    let (ww, ii, jj, kk) = (w * w, i * i, j * j, k * k);
    let r00 = ww + ii - jj - kk;
    let r10 = w * k * 2.0 + i * j * 2.0;
    let r20 = i * k * 2.0 - w * j * 2.0;
    let r21 = w * i * 2.0 + j * k * 2.0;
    let r22 = ww - ii - jj + kk;
    if r20.abs() < 1.0 {
        Vector3::new(r21.atan2(r22), -r20.asin(), r10.atan2(r00))
    } else {
        // Gimbal lock (or a non-finite rotation): nalgebra's own branches.
        let (x, y, z) = rotation.euler_angles();
        Vector3::new(x, y, z)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Rotations of every size: random axes, angles from 1e-12 rad to π, and the thresholds.
    fn rotations() -> Vec<UnitQuaternion<f64>> {
        let mut seed = 0x9e37_79b9_7f4a_7c15_u64;
        let mut next = move || {
            seed ^= seed << 13;
            seed ^= seed >> 7;
            seed ^= seed << 17;
            (seed >> 11) as f64 / (1u64 << 53) as f64
        };
        let mut out = Vec::new();
        for n in 0..20_000 {
            let axis = Vector3::new(next() - 0.5, next() - 0.5, next() - 0.5)
                .try_normalize(1e-9)
                .unwrap_or_else(Vector3::x);
            let angle = match n % 4 {
                0 => 10f64.powf(-12.0 + 10.0 * next()),
                // Around the thresholds of log (0.040 rad) and exp (0.126 rad).
                1 => 0.03 + 0.02 * next(),
                2 => 0.12 + 0.01 * next(),
                _ => std::f64::consts::PI * next(),
            };
            let sign = if n % 3 == 0 { -1.0 } else { 1.0 };
            let q = UnitQuaternion::from_scaled_axis(axis * angle);
            out.push(UnitQuaternion::new_unchecked(q.into_inner() * sign));
        }
        out.push(UnitQuaternion::identity());
        out
    }

    #[test]
    fn exp_is_nalgebras_from_scaled_axis() {
        for r in rotations() {
            let omega = r.scaled_axis();
            let ours = exp(&omega);
            let theirs = UnitQuaternion::from_scaled_axis(omega);
            let error = (ours.into_inner() - theirs.into_inner()).norm();
            assert!(error <= 4.0 * f64::EPSILON, "ω {omega:?}: {error:e}");
            assert!((ours.norm() - 1.0).abs() <= 4.0 * f64::EPSILON);
        }
    }

    #[test]
    fn log_is_nalgebras_scaled_axis() {
        for r in rotations() {
            let ours = log(&r);
            let theirs = r.scaled_axis();
            let error = (ours - theirs).norm();
            assert!(
                error <= 4.0 * f64::EPSILON * theirs.norm().max(f64::MIN_POSITIVE),
                "{r:?}: {ours:?} against {theirs:?}"
            );
        }
    }

    #[test]
    fn the_last_terms_kept_are_needed_at_the_thresholds() {
        // Without its last term each series is off by more than the tests' tolerance just
        // below its threshold, so those tests catch a wrong coefficient.
        let h2 = EXP_SERIES_MAX_HALF_ANGLE_SQ * 0.999;
        let h = h2.sqrt();
        let short_cos = 1.0 - h2 / 2.0 * (1.0 - h2 / 12.0 * (1.0 - h2 / 30.0));
        assert!((short_cos - h.cos()).abs() > 4.0 * f64::EPSILON);
        let q = exp(&Vector3::new(2.0 * h, 0.0, 0.0));
        assert!((q.w - h.cos()).abs() <= f64::EPSILON);
        assert!((q.i - h.sin()).abs() <= f64::EPSILON * h);

        let t = (LOG_SERIES_MAX_TAN_HALF_SQ * 0.999).sqrt();
        let t2 = t * t;
        let short_atan = t * (1.0 - t2 / 3.0 + t2 * t2 / 5.0 - t2 * t2 * t2 / 7.0);
        assert!((short_atan - t.atan()).abs() > 4.0 * f64::EPSILON * t);
        let half = t.atan();
        let r = UnitQuaternion::new_unchecked(Quaternion::new(half.cos(), half.sin(), 0.0, 0.0));
        assert!((log(&r).x - 2.0 * half).abs() <= 4.0 * f64::EPSILON * half);
    }

    #[test]
    fn euler_angles_are_nalgebras() {
        for r in rotations() {
            let ours = euler_angles(&r);
            let (x, y, z) = r.euler_angles();
            let error = (ours - Vector3::new(x, y, z)).amax();
            assert!(
                error <= 8.0 * f64::EPSILON,
                "{r:?}: {ours:?} against {x} {y} {z}"
            );
        }
        // Gimbal lock goes to nalgebra's branch.
        let lock = UnitQuaternion::from_euler_angles(0.3, std::f64::consts::FRAC_PI_2, 0.0);
        let (x, y, z) = lock.euler_angles();
        assert_eq!(euler_angles(&lock), Vector3::new(x, y, z));
    }

    #[test]
    fn non_finite_rotations_take_the_general_path() {
        // A NaN takes nalgebra's general path, and gives what it gives.
        let nan = UnitQuaternion::new_unchecked(Quaternion::new(f64::NAN, 0.1, 0.0, 0.0));
        assert_eq!(
            format!("{:?}", log(&nan)),
            format!("{:?}", nan.scaled_axis())
        );
        assert!(
            exp(&Vector3::new(f64::NAN, 0.0, 0.0))
                .coords
                .iter()
                .any(|x| x.is_nan())
        );
        assert!(euler_angles(&nan).iter().any(|x| x.is_nan()));
    }
}
