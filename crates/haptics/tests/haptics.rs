//! Integration tests of the guidance renderer through its public API.

use haptics::laws::{box_torque, box_violation, spring_force};
use haptics::{
    GuidanceInput, GuidanceSettings, HapticsError, PassivitySettings, Renderer, nalgebra::Vector3,
};
use proptest::prelude::*;

const DT: f64 = 1e-3;

fn vec3(range: f64) -> impl Strategy<Value = Vector3<f64>> {
    (-range..range, -range..range, -range..range).prop_map(|(x, y, z)| Vector3::new(x, y, z))
}

fn input_strategy() -> impl Strategy<Value = GuidanceInput> {
    (vec3(0.5), vec3(2.0), vec3(3.0), vec3(10.0)).prop_map(|(d, r, v, w)| GuidanceInput {
        position_error_m: d,
        rotation_error_rad: r,
        velocity_m_per_s: v,
        rotation_rate_rad_per_s: w,
    })
}

fn all_layers() -> GuidanceSettings {
    GuidanceSettings {
        damping_n_s_per_m: 10.0,
        rotational_damping_n_m_s_per_rad: 0.05,
        passivity: Some(PassivitySettings::default()),
        ..GuidanceSettings::default()
    }
}

#[test]
fn defaults_are_the_documented_sigma7_values() {
    let s = GuidanceSettings::default();
    assert!(
        (s.stiffness_n_per_m - 100.0).abs() < 1e-12,
        "thesis eq. B.2"
    );
    assert!(
        (s.max_force_n - 12.0).abs() < 1e-12,
        "CHAI3D sigma.7 m_maxLinearForce"
    );
    assert!(
        (s.max_torque_n_m - 0.2).abs() < 1e-12,
        "CHAI3D sigma.7 m_maxAngularTorque"
    );
    assert!(s.passivity.is_none());
}

#[test]
fn zero_inside_and_pointing_back_outside() {
    let mut r = Renderer::new(GuidanceSettings::thesis()).unwrap();
    let inside = r.render(&GuidanceInput::inside(), DT);
    assert_eq!(inside.wrench.force_n, Vector3::zeros());
    assert_eq!(inside.wrench.torque_n_m, Vector3::zeros());
    let d = Vector3::new(0.01, -0.02, 0.005);
    let out = r.render(
        &GuidanceInput {
            position_error_m: d,
            ..GuidanceInput::inside()
        },
        DT,
    );
    // f = 100 d exactly (eq. B.2): along d, toward the EW.
    assert!((out.wrench.force_n - d * 100.0).norm() < 1e-12);
}

#[test]
fn box_torque_uses_the_nearest_bound() {
    let b = 15f64.to_radians();
    let (lo, hi) = (Vector3::repeat(-b), Vector3::repeat(b));
    // Below the lower bound: positive torque of k(r_min − r); above: k(r_max − r) < 0.
    let r = Vector3::new(-20f64.to_radians(), 25f64.to_radians(), 10f64.to_radians());
    let t = box_torque(&r, &lo, &hi, 2.0);
    assert!((t.x - 2.0 * 5f64.to_radians()).abs() < 1e-12);
    assert!((t.y + 2.0 * 10f64.to_radians()).abs() < 1e-12);
    assert!(t.z.abs() < 1e-15);
}

#[test]
fn invalid_settings_name_the_field() {
    let bad = GuidanceSettings {
        max_force_n: -1.0,
        ..GuidanceSettings::default()
    };
    match Renderer::new(bad) {
        Err(HapticsError::InvalidSetting { field, .. }) => assert_eq!(field, "max_force_n"),
        other => panic!("expected an invalid setting, got {other:?}"),
    }
    let bad = GuidanceSettings {
        max_force_rate_n_per_s: Some(f64::NAN),
        ..GuidanceSettings::default()
    };
    assert!(Renderer::new(bad).is_err());
    let bad = GuidanceSettings {
        passivity: Some(PassivitySettings {
            min_speed_m_per_s: 0.0,
            ..PassivitySettings::default()
        }),
        ..GuidanceSettings::default()
    };
    assert!(matches!(
        Renderer::new(bad),
        Err(HapticsError::InvalidSetting {
            field: "passivity.min_speed_m_per_s",
            ..
        })
    ));
}

#[test]
fn nan_input_renders_zero_and_the_recovery_slews() {
    let mut r = Renderer::new(GuidanceSettings::default()).unwrap();
    let out = GuidanceInput {
        position_error_m: Vector3::new(0.0, 0.0, -0.05),
        ..GuidanceInput::inside()
    };
    for _ in 0..100 {
        let _ = r.render(&out, DT);
    }
    let bad = GuidanceInput {
        velocity_m_per_s: Vector3::new(f64::NAN, 0.0, 0.0),
        ..out
    };
    let rejected = r.render(&bad, DT);
    assert!(rejected.limits.input_rejected);
    assert_eq!(rejected.wrench.force_n, Vector3::zeros());
    let zero_dt = r.render(&out, 0.0);
    assert!(zero_dt.limits.input_rejected);
    // Back to good data: the force ramps from zero at 200 N/s, no step.
    let resumed = r.render(&out, DT);
    assert!((resumed.wrench.force_n.norm() - 0.2).abs() < 1e-12);
}

#[test]
fn damping_acts_along_the_spring_direction_only() {
    let s = GuidanceSettings {
        damping_n_s_per_m: 10.0,
        ..GuidanceSettings::thesis()
    };
    let mut r = Renderer::new(s).unwrap();
    // EW toward −z; handle moving along the boundary (x) and outward (+z).
    let input = GuidanceInput {
        position_error_m: Vector3::new(0.0, 0.0, -0.02),
        velocity_m_per_s: Vector3::new(0.3, 0.0, 0.1),
        ..GuidanceInput::inside()
    };
    let f = r.render(&input, DT).wrench.force_n;
    assert!(f.x.abs() < 1e-12, "tangential motion is not damped");
    assert!((f.z - (-2.0 - 10.0 * 0.1)).abs() < 1e-12);
}

/// A moving EW anchor drives the spring actively: the anchor retreats from a hand that
/// moves back and forth. Without the passivity layer the port produces net energy; with it,
/// the observed energy stays (nearly) non-negative and the damping stays under its cap.
#[test]
fn passivity_controller_dissipates_what_a_moving_anchor_injects() {
    let run = |settings: GuidanceSettings| {
        let mut r = Renderer::new(settings).unwrap();
        let mut work_in = 0.0;
        let mut max_alpha: f64 = 0.0;
        let mut min_observed: f64 = 0.0;
        let mut d_prev = 0.0;
        let d_first: f64 = -0.03;
        for k in 0..4000 {
            let t = f64::from(k) * DT;
            // Hand oscillates outside the EW; the anchor (EW surface) retreats from it, which
            // stretches the spring without any work of the operator.
            let hand = 0.03 + 0.01 * (2.0 * std::f64::consts::PI * 2.0 * t).sin();
            let hand_v = 0.01
                * 2.0
                * std::f64::consts::PI
                * 2.0
                * (2.0 * std::f64::consts::PI * 2.0 * t).cos();
            let anchor = -0.005 * t;
            let d = -(hand - anchor); // error along x, EW toward −x
            let input = GuidanceInput {
                position_error_m: Vector3::new(d, 0.0, 0.0),
                velocity_m_per_s: Vector3::new(hand_v, 0.0, 0.0),
                ..GuidanceInput::inside()
            };
            let out = r.render(&input, DT);
            work_in += -out.wrench.force_n.x * hand_v * DT;
            max_alpha = max_alpha.max(out.passivity.damping_n_s_per_m);
            min_observed = min_observed.min(out.passivity.observed_energy_j);
            d_prev = d;
        }
        let stored_change = 0.5 * 100.0 * (d_prev * d_prev - d_first * d_first);
        (work_in - stored_change, max_alpha, min_observed)
    };
    let (net_off, _, _) = run(GuidanceSettings::thesis());
    assert!(
        net_off < -1e-3,
        "the moving anchor makes the bare spring active: {net_off}"
    );
    let with = GuidanceSettings {
        passivity: Some(PassivitySettings::default()),
        ..GuidanceSettings::thesis()
    };
    let (net_on, max_alpha, min_observed) = run(with);
    assert!(net_on > net_off, "{net_on} vs {net_off}");
    assert!(max_alpha <= 30.0 + 1e-12);
    assert!(
        min_observed > -2e-3,
        "observer deficit stays small: {min_observed}"
    );
}

proptest! {
    #[test]
    fn wrench_never_exceeds_limits_and_is_finite(inputs in proptest::collection::vec(input_strategy(), 1..60)) {
        let s = all_layers();
        let mut r = Renderer::new(s).unwrap();
        let mut prev = r.previous();
        for input in &inputs {
            let out = r.render(input, 2.5e-4);
            prop_assert!(out.wrench.is_finite());
            prop_assert!(out.wrench.force_n.norm() <= s.max_force_n + 1e-9);
            prop_assert!(out.wrench.torque_n_m.norm() <= s.max_torque_n_m + 1e-12);
            prop_assert!((out.wrench.force_n - prev.force_n).norm() <= 200.0 * 2.5e-4 + 1e-9);
            prop_assert!((out.wrench.torque_n_m - prev.torque_n_m).norm() <= 5.0 * 2.5e-4 + 1e-12);
            prop_assert!(out.passivity.damping_n_s_per_m <= 30.0 + 1e-12);
            prop_assert!(out.passivity.rotational_damping_n_m_s_per_rad <= 0.04 + 1e-15);
            prev = out.wrench;
        }
    }

    #[test]
    fn spring_points_to_the_ew_and_grows_with_distance(d in vec3(0.1), scale in 1.01f64..3.0) {
        prop_assume!(d.norm() > 1e-6);
        let f1 = spring_force(&d, 100.0);
        let f2 = spring_force(&(d * scale), 100.0);
        prop_assert!(f1.dot(&d) > 0.0);
        prop_assert!(f2.norm() > f1.norm());
    }

    #[test]
    fn violation_matches_brute_force_nearest_bound(r in vec3(1.0), half in 0.05f64..0.8) {
        let (lo, hi) = (Vector3::repeat(-half), Vector3::repeat(half));
        let v = box_violation(&r, &lo, &hi);
        for i in 0..3 {
            // Independent formulation: r minus its projection onto [lo, hi].
            let expected = r[i] - r[i].clamp(lo[i], hi[i]);
            prop_assert!((v[i] - expected).abs() < 1e-15);
        }
    }
}
