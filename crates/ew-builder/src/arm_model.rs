//! The human arm model, the thesis's 4-DoF arm (its Appendix A.3): elbow points on a sphere,
//! elbow bend and upper-arm rotation, in the arm's own shoulder frame (x lateral, y forward,
//! z up). The operator's arm, which the EW sweep turns through its postures; the robot's
//! kinematics are the `kinematics` crate's.
//!
//! For an elbow `e`, the thesis defines `u = e/|e|`, `n = normalize(e × ẑ)`,
//! `v = normalize(n × u)`, the wrist before rotation `w0 = e + L (cos θ u + sin θ v)`
//! and the wrist `w = R(u, φ) w0` with `R` the Rodrigues rotation about `u`. Because
//! `R` fixes `e` and `u`, and `u × v = n`, this is the closed form
//! `w = e + L (cos θ u + sin θ (cos φ v + sin φ n))`, which the sweep evaluates
//! (the tests check it against the printed rotation matrix).
//!
//! Degenerate elbow: when the elbow lies on the z axis (straight below or above the
//! shoulder), `e × ẑ` vanishes and the thesis's `n` is undefined. [`ElbowFrame::new`] then
//! uses `n = x̂` (lateral), the limit reached as the elbow approaches the axis from the
//! front; it never produces NaN.

use nalgebra::{Point3, Vector3};

/// Below this length (metres, relative to the elbow radius) `e × ẑ` counts as zero.
const DEGENERATE_CROSS: f64 = 1e-12;

/// The orthonormal frame of one elbow position: `u` along the upper arm, `v` the
/// in-plane bending direction (φ = 0), `n = u × v` the normal of the plane through the
/// shoulder, the elbow and the z axis.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ElbowFrame {
    /// The elbow, in the arm's shoulder frame, metres.
    pub elbow_m: Point3<f64>,
    /// Unit vector shoulder → elbow.
    pub u: Vector3<f64>,
    /// Unit bending direction at φ = 0.
    pub v: Vector3<f64>,
    /// Unit normal `u × v`; positive φ turns the forearm from `v` toward `n`.
    pub n: Vector3<f64>,
}

impl ElbowFrame {
    /// The frame of an elbow position; `None` only when the elbow is at the shoulder.
    #[must_use]
    pub fn new(elbow_m: Point3<f64>) -> Option<Self> {
        let radius = elbow_m.coords.norm();
        let u = elbow_m.coords.try_normalize(f64::MIN_POSITIVE)?;
        let n = elbow_m
            .coords
            .cross(&Vector3::z())
            .try_normalize(DEGENERATE_CROSS * radius.max(f64::MIN_POSITIVE))
            .unwrap_or_else(Vector3::x);
        let v = n.cross(&u).try_normalize(f64::MIN_POSITIVE)?;
        // Re-derive n so that the frame is orthonormal to rounding even near the axis.
        let n = u.cross(&v);
        Some(Self { elbow_m, u, v, n })
    }

    /// The wrist for elbow bend θ and upper-arm rotation φ, given as cosines and sines.
    #[inline]
    #[must_use]
    pub fn wrist(
        &self,
        forearm_m: f64,
        cos_bend: f64,
        sin_bend: f64,
        cos_rot: f64,
        sin_rot: f64,
    ) -> Point3<f64> {
        self.elbow_m
            + forearm_m * (cos_bend * self.u + sin_bend * (cos_rot * self.v + sin_rot * self.n))
    }

    /// The φ (degrees) at which the upper arm's anatomical axial rotation is zero: the forearm's
    /// bending direction of the neutral posture (upper arm hanging, forearm forward, `+y`),
    /// carried to this elbow by the shortest rotation taking the hanging upper arm (`−z`) to
    /// `u`. The axial rotation of a configuration with rotation φ is then `φ_ref − φ`
    /// (internal positive: from forward towards the midline, `−x`, at the hanging arm), the
    /// angle wrapped to (−180, 180] ([`ElbowFrame::internal_rotation_deg`]). For an elbow
    /// straight above the shoulder, where no shortest rotation is unique, `+y` is used as is.
    #[must_use]
    pub fn neutral_rotation_deg(&self) -> f64 {
        let down = -Vector3::z();
        let forward = Vector3::y();
        let r = match down.cross(&self.u).try_normalize(1e-12) {
            Some(k) => {
                let cos_a = down.dot(&self.u).clamp(-1.0, 1.0);
                let sin_a = (1.0 - cos_a * cos_a).max(0.0).sqrt();
                forward * cos_a + k.cross(&forward) * sin_a + k * k.dot(&forward) * (1.0 - cos_a)
            }
            None => forward,
        };
        r.dot(&self.n).atan2(r.dot(&self.v)).to_degrees()
    }

    /// The anatomical axial rotation (degrees, internal positive) of the configuration with
    /// upper-arm rotation `rotation_deg`: `neutral_rotation_deg − rotation_deg`, wrapped to
    /// (−180, 180].
    #[must_use]
    pub fn internal_rotation_deg(&self, rotation_deg: f64) -> f64 {
        let d = (self.neutral_rotation_deg() - rotation_deg).rem_euclid(360.0);
        if d > 180.0 { d - 360.0 } else { d }
    }

    /// The upper-arm rotation φ (degrees, in (−180, 180]) that puts the forearm through
    /// `wrist_m`: `atan2(f·n, f·v)` with `f` the forearm direction. 0 for a straight arm.
    #[must_use]
    pub fn rotation_deg(&self, wrist_m: &Point3<f64>) -> f64 {
        let f = wrist_m - self.elbow_m;
        f.dot(&self.n).atan2(f.dot(&self.v)).to_degrees()
    }
}

/// The thesis's elbow filter (eq. A.1), with `and` binding tighter than `or`:
/// `((y > −x) and (z < 0)) or (((x > 0) or (y > −x)) and (z > 0) and (y >= y_min))`.
#[inline]
#[must_use]
pub fn thesis_elbow_filter(elbow_m: &Point3<f64>, y_min_m: f64) -> bool {
    let (x, y, z) = (elbow_m.x, elbow_m.y, elbow_m.z);
    (y > -x && z < 0.0) || ((x > 0.0 || y > -x) && z > 0.0 && y >= y_min_m)
}

/// `count` points on the sphere of radius `radius_m` from the Fibonacci (golden-angle)
/// lattice: `z_i = 1 − 2 (i + ½)/count`, azimuth `i · π (3 − √5)`. Deterministic, nearly
/// uniform, never exactly on the poles.
#[must_use]
pub fn fibonacci_sphere(count: u32, radius_m: f64) -> Vec<Point3<f64>> {
    let golden_angle = std::f64::consts::PI * (3.0 - 5f64.sqrt());
    (0..count)
        .map(|i| {
            let i = f64::from(i);
            let z = 1.0 - 2.0 * (i + 0.5) / f64::from(count);
            let r = (1.0 - z * z).max(0.0).sqrt();
            let (s, c) = (i * golden_angle).sin_cos();
            Point3::new(radius_m * r * c, radius_m * r * s, radius_m * z)
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Matrix3;

    /// The Rodrigues matrix exactly as printed in the thesis's Appendix A.3.2.
    fn thesis_rotation(u: &Vector3<f64>, phi: f64) -> Matrix3<f64> {
        let (s, c) = phi.sin_cos();
        let (u1, u2, u3) = (u.x, u.y, u.z);
        Matrix3::new(
            c + u1 * u1 * (1.0 - c),
            u1 * u2 * (1.0 - c) - u3 * s,
            u1 * u3 * (1.0 - c) + u2 * s,
            u2 * u1 * (1.0 - c) + u3 * s,
            c + u2 * u2 * (1.0 - c),
            u2 * u3 * (1.0 - c) - u1 * s,
            u3 * u1 * (1.0 - c) - u2 * s,
            u3 * u2 * (1.0 - c) + u1 * s,
            c + u3 * u3 * (1.0 - c),
        )
    }

    /// The thesis's construction step by step: n, u, v, w0, then R (w0 − shoulder).
    fn thesis_wrist(e: Point3<f64>, forearm: f64, theta: f64, phi: f64) -> Point3<f64> {
        let v1 = e.coords;
        let v2 = Vector3::z();
        let n = v1.cross(&v2) / v1.cross(&v2).norm();
        let u = v1 / v1.norm();
        let v = n.cross(&u) / n.cross(&u).norm();
        let w0 = e + forearm * (theta.cos() * u + theta.sin() * v);
        Point3::from(thesis_rotation(&u, phi) * w0.coords)
    }

    /// The axial rotation against postures whose rotation is known by construction: the upper
    /// arm hanging with the forearm forward is neutral, forearm turned to the midline (−x) is 90°
    /// internal, to the side (+x) 90° external; the same forearm directions carried along with
    /// an upper arm tilted 15° forward or sideways (a rotation about the horizontal axis
    /// perpendicular to the tilt, which is the shortest one) keep their rotation.
    #[test]
    fn axial_rotation_of_known_postures() {
        use nalgebra::{Rotation3, Unit};
        let cases = [
            (Vector3::y(), 0.0),
            (-Vector3::x(), 90.0),
            (Vector3::x(), -90.0),
            (Vector3::new(-1.0, 1.0, 0.0) * 0.5f64.sqrt(), 45.0),
        ];
        let tilts = [
            Rotation3::identity(),
            Rotation3::from_axis_angle(&Unit::new_normalize(Vector3::x()), 15f64.to_radians()),
            Rotation3::from_axis_angle(&Unit::new_normalize(Vector3::y()), -15f64.to_radians()),
            Rotation3::from_axis_angle(
                &Unit::new_normalize(Vector3::new(1.0, 1.0, 0.0)),
                10f64.to_radians(),
            ),
        ];
        for tilt in tilts {
            // Slightly off the axis: the thesis's frame is degenerate straight below.
            let elbow = Point3::from(tilt * Vector3::new(1e-7, 0.0, -0.3));
            let frame = ElbowFrame::new(elbow).unwrap();
            for (forearm, expected_deg) in cases {
                let wrist = elbow + 0.29 * (tilt * forearm);
                let phi = frame.rotation_deg(&wrist);
                let got = frame.internal_rotation_deg(phi);
                assert!(
                    (got - expected_deg).abs() < 1e-4,
                    "tilt {tilt:?} forearm {forearm:?}: {got} vs {expected_deg}"
                );
            }
        }
    }

    #[test]
    fn closed_form_matches_the_thesis_rotation_matrix() {
        for (i, e) in fibonacci_sphere(200, 0.3).into_iter().enumerate() {
            let frame = ElbowFrame::new(e).unwrap();
            let theta = (i as f64 * 0.37).rem_euclid(2.6);
            let phi = (i as f64 * 1.13).rem_euclid(std::f64::consts::TAU) - std::f64::consts::PI;
            let w = frame.wrist(0.29, theta.cos(), theta.sin(), phi.cos(), phi.sin());
            let reference = thesis_wrist(e, 0.29, theta, phi);
            assert!(
                (w - reference).norm() < 1e-12,
                "elbow {e}: {w} vs {reference}"
            );
            // The forearm keeps its length and the bend is θ.
            assert!(((w - e).norm() - 0.29).abs() < 1e-12);
            let bend = rula_core::arm::elbow_bend_deg(&e, &w);
            assert!((bend - theta.to_degrees()).abs() < 1e-9);
            if theta > 0.05 {
                let back = frame.rotation_deg(&w);
                let diff = (back - phi.to_degrees() + 540.0).rem_euclid(360.0) - 180.0;
                assert!(diff.abs() < 1e-7, "{back} vs {}", phi.to_degrees());
            }
        }
    }

    #[test]
    fn elbow_on_the_z_axis_uses_the_lateral_fallback_and_no_nan() {
        for z in [-0.3, 0.3] {
            let frame = ElbowFrame::new(Point3::new(0.0, 0.0, z)).unwrap();
            assert!((frame.n - Vector3::x()).norm() < 1e-12);
            let w = frame.wrist(0.29, 0.5f64.cos(), 0.5f64.sin(), 1.0f64.cos(), 1.0f64.sin());
            assert!(w.coords.iter().all(|c| c.is_finite()));
        }
        // The fallback is the limit from the front: an elbow slightly forward of the axis.
        let near = ElbowFrame::new(Point3::new(0.0, 1e-6, -0.3)).unwrap();
        let on = ElbowFrame::new(Point3::new(0.0, 0.0, -0.3)).unwrap();
        assert!((near.v - on.v).norm() < 1e-4 && (near.n - on.n).norm() < 1e-4);
        // Straight down, φ = 0 bends the forearm forward.
        assert!((on.v - Vector3::y()).norm() < 1e-12);
        assert!(ElbowFrame::new(Point3::origin()).is_none());
    }

    proptest::proptest! {
        #[test]
        fn elbow_frames_are_orthonormal_and_finite_everywhere(
            x in -0.3f64..0.3, y in -0.3f64..0.3, z in -0.3f64..0.3, tiny in 0u8..3,
        ) {
            // `tiny` pushes the elbow onto or next to the z axis, where the thesis's n degenerates.
            let scale = [1.0, 1e-13, 0.0][usize::from(tiny)];
            let e = Point3::new(x * scale, y * scale, if z.abs() < 1e-3 { 0.3 } else { z });
            let frame = ElbowFrame::new(e).unwrap();
            for (a, b) in [(frame.u, frame.v), (frame.v, frame.n), (frame.n, frame.u)] {
                proptest::prop_assert!(a.dot(&b).abs() < 1e-9);
            }
            for w in [frame.u, frame.v, frame.n] {
                proptest::prop_assert!((w.norm() - 1.0).abs() < 1e-9);
            }
            let wrist = frame.wrist(0.29, 0.3f64.cos(), 0.3f64.sin(), 2.0f64.cos(), 2.0f64.sin());
            proptest::prop_assert!(wrist.coords.iter().all(|c| c.is_finite()));
            proptest::prop_assert!(((wrist - e).norm() - 0.29).abs() < 1e-9);
        }
    }

    #[test]
    fn filter_follows_the_printed_expression() {
        let y_min = -0.2;
        // Below the shoulder: kept only in front of the y = −x plane.
        assert!(thesis_elbow_filter(&Point3::new(0.0, 0.1, -0.28), y_min));
        assert!(!thesis_elbow_filter(&Point3::new(-0.1, 0.05, -0.28), y_min));
        // Above: lateral or in front, and not too far back.
        assert!(thesis_elbow_filter(&Point3::new(0.2, -0.1, 0.1), y_min));
        assert!(!thesis_elbow_filter(&Point3::new(0.1, -0.25, 0.1), y_min));
        assert!(!thesis_elbow_filter(&Point3::new(-0.2, 0.1, 0.1), y_min));
        // On z = 0 neither branch holds.
        assert!(!thesis_elbow_filter(&Point3::new(0.2, 0.1, 0.0), y_min));
    }

    #[test]
    fn fibonacci_points_lie_on_the_sphere_and_spread_evenly() {
        let points = fibonacci_sphere(2000, 0.3);
        assert!(points.iter().all(|p| (p.coords.norm() - 0.3).abs() < 1e-12));
        let mean: Vector3<f64> = points.iter().map(|p| p.coords).sum::<Vector3<f64>>() / 2000.0;
        assert!(mean.norm() < 1e-3);
        let lower = points.iter().filter(|p| p.z < 0.0).count();
        assert_eq!(lower, 1000);
    }
}
