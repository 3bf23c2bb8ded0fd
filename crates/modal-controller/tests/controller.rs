//! Integration tests of the controllers through their public API.
//!
//! The EW here is an axis-aligned cube, whose closest point is known in closed form
//! (`clamp(p, min, max)`): an independent reference for the guidance force.

use modal_controller::ew_query::{ErgonomicWorkspace, RotationalWorkspace, shapes};
use modal_controller::nalgebra::{Isometry3, Point3, Translation3, UnitQuaternion, Vector3};
use modal_controller::{
    BaselineSettings, Boundary, ClutchController, ClutchPedal, Command, Controller,
    ControllerError, ConventionalController, EwQueryPolicy, Fault, LeaderSample, Mode, ModeSwitch,
    MotionLimits, MultimodalController, MultimodalSettings, RotationLaw, Workspaces,
};
use proptest::prelude::*;

const DT: f64 = 1e-3;
const HALF: f64 = 0.05;
const K: f64 = 100.0;
const S_P: f64 = 0.02;

fn cube(half: f64) -> ErgonomicWorkspace {
    let (v, t) = shapes::axis_aligned_box(
        Point3::new(-half, -half, -half),
        Point3::new(half, half, half),
    );
    ErgonomicWorkspace::from_mesh(v, t).expect("a cube is a closed mesh")
}

fn workspaces(ew: &ErgonomicWorkspace) -> Workspaces<'_> {
    Workspaces {
        translational: ew,
        device_from_shoulder: Isometry3::identity(),
        rotational: RotationalWorkspace::default(),
    }
}

fn sample(k: usize, p: Vector3<f64>, angles: Vector3<f64>) -> LeaderSample {
    #[allow(clippy::cast_precision_loss, reason = "step counts are small")]
    let t = k as f64 * DT;
    LeaderSample::new(
        t,
        Point3::from(p),
        UnitQuaternion::from_euler_angles(angles.x, angles.y, angles.z),
    )
}

fn yaw(angle: f64) -> Vector3<f64> {
    Vector3::new(0.0, 0.0, angle)
}

/// The law alone: no follower limits, no slew (so steps are instantaneous and exact).
fn law_only(law: RotationLaw, mode_switch: ModeSwitch) -> MultimodalSettings {
    MultimodalSettings {
        rotation_law: law,
        mode_switch,
        limits: MotionLimits::none(),
        ..MultimodalSettings::thesis()
    }
}

fn rotation_angle(a: &UnitQuaternion<f64>, b: &UnitQuaternion<f64>) -> f64 {
    (a * b.inverse()).angle()
}

/// Handle trajectories: a random walk of positions (which crosses the EW boundary) and yaw.
fn walk() -> impl Strategy<Value = Vec<(Vector3<f64>, f64)>> {
    proptest::collection::vec(
        (
            (-0.004f64..0.004, -0.004f64..0.004, -0.004f64..0.004),
            -0.02f64..0.02,
        ),
        20..300,
    )
    .prop_map(|steps| {
        let mut p = Vector3::zeros();
        let mut yaw = 0.0;
        steps
            .into_iter()
            .map(|((dx, dy, dz), dyaw)| {
                p = (p + Vector3::new(dx, dy, dz)).map(|c: f64| c.clamp(-0.09, 0.09));
                yaw = (yaw + dyaw).clamp(-0.6, 0.6);
                (p, yaw)
            })
            .collect()
    })
}

fn run(
    controller: &mut dyn Controller,
    ew: &ErgonomicWorkspace,
    path: &[(Vector3<f64>, Vector3<f64>)],
) -> Vec<Command> {
    let ws = workspaces(ew);
    path.iter()
        .enumerate()
        .map(|(k, (p, r))| controller.step(&sample(k, *p, *r), &ws, DT))
        .collect()
}

#[test]
fn conventional_controller_is_exactly_one_to_one() {
    let ew = cube(HALF);
    let start = Isometry3::from_parts(
        Translation3::new(0.5, -0.2, 0.4),
        UnitQuaternion::from_euler_angles(3.0, 0.1, -0.4),
    );
    let mut c = ConventionalController::new(BaselineSettings::thesis(), &start).unwrap();
    let path: Vec<_> = (0..400)
        .map(|k| {
            let t = f64::from(k) * DT;
            (
                Vector3::new(0.2 * (3.0 * t).sin(), 0.15 * t, -0.1 * (5.0 * t).cos()),
                Vector3::new(0.5 * t, -0.3 * (2.0 * t).sin(), 0.8 * t),
            )
        })
        .collect();
    let out = run(&mut c, &ew, &path);
    let h0 = sample(0, path[0].0, path[0].1);
    for (k, cmd) in out.iter().enumerate() {
        let h = sample(k, path[k].0, path[k].1);
        let dp_ref = cmd.follower_reference.translation.vector - start.translation.vector;
        let dp_h = h.position_in_device_m - h0.position_in_device_m;
        assert!((dp_ref - dp_h).norm() < 1e-12, "step {k}");
        let dr_ref = cmd.follower_reference.rotation * start.rotation.inverse();
        let dr_h = h.rotation * h0.rotation.inverse();
        assert!(rotation_angle(&dr_ref, &dr_h) < 1e-9, "step {k}");
        assert_eq!(cmd.leader_wrench.force_n, Vector3::zeros());
        assert_eq!(cmd.translation_mode, Mode::Pose);
    }
}

#[test]
fn clutch_controller_reindexes_while_the_pedal_is_pressed() {
    let ew = cube(HALF);
    let ws = workspaces(&ew);
    let mut c = ClutchController::new(BaselineSettings::thesis(), &Isometry3::identity()).unwrap();
    let mut k = 0;
    let mut step = |x: f64, pedal: ClutchPedal| {
        let mut s = sample(k, Vector3::new(x, 0.0, 0.0), Vector3::zeros());
        s.clutch = pedal;
        k += 1;
        c.step(&s, &ws, DT)
    };
    let _ = step(0.0, ClutchPedal::Released);
    let a = step(0.03, ClutchPedal::Released);
    assert!((a.follower_reference.translation.vector.x - 0.03).abs() < 1e-12);
    let b = step(0.0, ClutchPedal::Pressed);
    assert_eq!(b.translation_mode, Mode::Clutched);
    assert!(
        (b.follower_reference.translation.vector.x - 0.03).abs() < 1e-12,
        "held while clutched"
    );
    let c1 = step(0.0, ClutchPedal::Released);
    assert!(c1.diagnostics.reanchored);
    assert!(
        (c1.follower_reference.translation.vector.x - 0.03).abs() < 1e-12,
        "no jump on release"
    );
    let c2 = step(0.03, ClutchPedal::Released);
    assert!(
        (c2.follower_reference.translation.vector.x - 0.06).abs() < 1e-12,
        "indexed by the clutch"
    );
}

#[test]
fn velocity_follows_the_force_through_the_accumulated_rotation_offset() {
    let ew = cube(HALF);
    let ws = workspaces(&ew);
    for law in [RotationLaw::So3, RotationLaw::ThesisEuler] {
        let settings = law_only(law, ModeSwitch::Bumpless);
        let mut c = MultimodalController::new(settings, &Isometry3::identity()).unwrap();
        let mut k = 0;
        let mut step = |p: Vector3<f64>, r: Vector3<f64>| {
            let cmd = c.step(&sample(k, p, r), &ws, DT);
            k += 1;
            cmd
        };
        let _ = step(Vector3::zeros(), Vector3::zeros());
        // Yaw 25° (10° past the box) for 400 cycles: rotational velocity mode re-indexes yaw.
        let excess = 10f64.to_radians();
        let n = 400;
        for _ in 0..n {
            let cmd = step(Vector3::zeros(), yaw(25f64.to_radians()));
            assert_eq!(cmd.rotation_mode, Mode::Velocity);
            assert_eq!(cmd.translation_mode, Mode::Pose);
        }
        // Back inside: pose mode, the offset is what the torque integrated to.
        let back = step(Vector3::zeros(), Vector3::zeros());
        assert_eq!(back.rotation_mode, Mode::Pose);
        let theta = f64::from(n) * DT * 2.5 * 0.5 * excess; // Σ s_r k_t (r − r_max) Δt
        let offset = back.diagnostics.workspace_rotation;
        assert!(
            rotation_angle(&offset, &UnitQuaternion::from_euler_angles(0.0, 0.0, theta)) < 1e-9,
            "{law:?}"
        );
        let yaw_now = back.follower_reference.rotation.euler_angles().2;
        assert!(
            (yaw_now - theta).abs() < 1e-9,
            "{law:?}: the follower turned by the offset"
        );

        // Pose-mode increments are rotated by R_t.
        let before = back.follower_reference.translation.vector;
        let moved = step(Vector3::new(0.01, 0.0, 0.0), Vector3::zeros());
        let dp = moved.follower_reference.translation.vector - before;
        assert!((dp - Vector3::new(0.01 * theta.cos(), 0.01 * theta.sin(), 0.0)).norm() < 1e-9);

        // Push 3 cm past the +x face: velocity s_p k d along R_t x̂ (the push direction, rotated).
        for depth in [0.01, 0.03] {
            let cmd = step(Vector3::new(HALF + depth, 0.0, 0.0), Vector3::zeros());
            assert_eq!(cmd.translation_mode, Mode::Velocity);
            let v = cmd.diagnostics.commanded_velocity_m_per_s;
            let expected = Vector3::new(theta.cos(), theta.sin(), 0.0) * (S_P * K * depth);
            assert!(
                (v - expected).norm() < 1e-9,
                "{law:?} depth {depth}: {v:?} vs {expected:?}"
            );
            assert!((cmd.diagnostics.reference_velocity_m_per_s - expected).norm() < 1e-9);
        }
    }
}

#[test]
fn guidance_force_is_the_spring_to_the_closest_point() {
    let ew = cube(HALF);
    let ws = workspaces(&ew);
    let mut c =
        MultimodalController::new(MultimodalSettings::thesis(), &Isometry3::identity()).unwrap();
    let _ = c.step(&sample(0, Vector3::zeros(), Vector3::zeros()), &ws, DT);
    let p = Vector3::new(0.07, -0.06, 0.01);
    let cmd = c.step(&sample(1, p, Vector3::zeros()), &ws, DT);
    let closest = p.map(|x| x.clamp(-HALF, HALF));
    assert!((cmd.leader_wrench.force_n - (closest - p) * K).norm() < 1e-9);
    // The rotational box torque uses the nearest violated bound on each side.
    let r = Vector3::new(-20f64.to_radians(), 18f64.to_radians(), 0.0);
    let cmd = c.step(&sample(2, Vector3::zeros(), r), &ws, DT);
    let t = cmd.leader_wrench.torque_n_m;
    assert!((t.x - 0.5 * 5f64.to_radians()).abs() < 1e-9);
    assert!((t.y + 0.5 * 3f64.to_radians()).abs() < 1e-9);
    assert!(t.z.abs() < 1e-12);
}

#[test]
fn the_ew_moves_with_the_shoulder() {
    let ew = cube(HALF);
    let mut ws = workspaces(&ew);
    let mut c =
        MultimodalController::new(MultimodalSettings::thesis(), &Isometry3::identity()).unwrap();
    let p = Vector3::new(0.04, 0.0, 0.0);
    assert_eq!(
        c.step(&sample(0, p, Vector3::zeros()), &ws, DT)
            .translation_mode,
        Mode::Pose
    );
    // The operator leans: the shoulder (and the EW) shifts 3 cm toward −x in the device frame.
    ws.device_from_shoulder = Isometry3::translation(-0.03, 0.0, 0.0);
    let cmd = c.step(&sample(1, p, Vector3::zeros()), &ws, DT);
    assert_eq!(cmd.translation_mode, Mode::Velocity);
    assert!((cmd.leader_wrench.force_n - Vector3::new(-K * 0.02, 0.0, 0.0)).norm() < 1e-9);
    // Moving the EW while the hand is inside it does not move the follower (dVRK#124's bug
    // class: a frame change must not drive the follower).
    let mut c =
        MultimodalController::new(MultimodalSettings::thesis(), &Isometry3::identity()).unwrap();
    let p = Vector3::new(0.01, 0.0, 0.0);
    let ws_a = workspaces(&ew);
    let before = c
        .step(&sample(0, p, Vector3::zeros()), &ws_a, DT)
        .follower_reference;
    let mut ws_b = ws_a;
    ws_b.device_from_shoulder = Isometry3::translation(0.02, 0.01, -0.01);
    let after = c.step(&sample(1, p, Vector3::zeros()), &ws_b, DT);
    assert_eq!(after.translation_mode, Mode::Pose);
    assert!(
        (after.follower_reference.translation.vector - before.translation.vector).norm() < 1e-15
    );
}

#[test]
fn so3_and_euler_differ_for_rotation_about_two_axes() {
    // The thesis's Euler addition is exact only about one axis: a check that the agreement
    // property below can fail.
    let ew = cube(HALF);
    // Pitch past the box, back, then yaw past the box, back: the offsets compose.
    let out = 25f64.to_radians();
    let path: Vec<_> = (0..800)
        .map(|k| match k {
            0..200 => (Vector3::zeros(), Vector3::new(out, 0.0, 0.0)),
            400..600 => (Vector3::zeros(), yaw(out)),
            _ => (Vector3::zeros(), Vector3::zeros()),
        })
        .collect();
    let mut a = MultimodalController::new(
        law_only(RotationLaw::So3, ModeSwitch::Thesis),
        &Isometry3::identity(),
    )
    .unwrap();
    let mut b = MultimodalController::new(
        law_only(RotationLaw::ThesisEuler, ModeSwitch::Thesis),
        &Isometry3::identity(),
    )
    .unwrap();
    let ra = run(&mut a, &ew, &path);
    let rb = run(&mut b, &ew, &path);
    let last = path.len() - 1;
    let diff = rotation_angle(
        &ra[last].follower_reference.rotation,
        &rb[last].follower_reference.rotation,
    );
    assert!(diff > 1e-3, "two-axis rotations must disagree: {diff}");
}

#[test]
fn mode_switch_thesis_passes_one_increment_bumpless_does_not() {
    let ew = cube(HALF);
    let ws = workspaces(&ew);
    for (mode_switch, expect_jump) in [(ModeSwitch::Thesis, true), (ModeSwitch::Bumpless, false)] {
        let mut c = MultimodalController::new(
            law_only(RotationLaw::So3, mode_switch),
            &Isometry3::identity(),
        )
        .unwrap();
        let _ = c.step(&sample(0, Vector3::zeros(), Vector3::zeros()), &ws, DT);
        let out = c.step(
            &sample(1, Vector3::new(0.06, 0.0, 0.0), Vector3::zeros()),
            &ws,
            DT,
        );
        assert_eq!(out.translation_mode, Mode::Velocity);
        let before = out.follower_reference.translation.vector;
        let back = c.step(
            &sample(2, Vector3::new(0.02, 0.0, 0.0), Vector3::zeros()),
            &ws,
            DT,
        );
        assert_eq!(back.translation_mode, Mode::Pose);
        let jump = (back.follower_reference.translation.vector - before).norm();
        if expect_jump {
            assert!(
                (jump - 0.04).abs() < 1e-12,
                "Fig. 4 passes p_h,t − p_h,t−1 = 4 cm: {jump}"
            );
        } else {
            assert!(jump < 1e-15, "bumpless: {jump}");
        }
    }
}

#[test]
fn hysteresis_band_stops_the_flicker_at_the_boundary() {
    let ew = cube(HALF);
    let count_switches = |boundary: Boundary| {
        let settings = MultimodalSettings {
            boundary,
            ..MultimodalSettings::default()
        };
        let mut c = MultimodalController::new(settings, &Isometry3::identity()).unwrap();
        // The hand rests on the +x face with ±0.5 mm tremor (deterministic pseudo-noise).
        let path: Vec<_> = (0..2000)
            .map(|k| {
                let noise = 0.0005 * (f64::from(k) * 1.7).sin() * (f64::from(k) * 0.31).cos();
                (Vector3::new(HALF + noise, 0.0, 0.0), Vector3::zeros())
            })
            .collect();
        let out = run(&mut c, &ew, &path);
        out.windows(2)
            .filter(|w| w[0].translation_mode != w[1].translation_mode)
            .count()
    };
    let sharp = count_switches(Boundary::Sharp);
    let band = count_switches(Boundary::Hysteresis {
        band_m: 0.003,
        band_rad: 0.0175,
    });
    assert!(sharp > 100, "the thesis's boundary flickers: {sharp}");
    assert!(band <= 1, "hysteresis: {band}");
}

#[test]
fn limited_reference_lags_then_catches_up_to_one_to_one() {
    let ew = cube(0.3);
    let ws = workspaces(&ew);
    let mut c =
        MultimodalController::new(MultimodalSettings::default(), &Isometry3::identity()).unwrap();
    let limits = MotionLimits::default();
    let v_max = limits.max_linear_velocity_m_per_s.unwrap();
    let mut last = None;
    for k in 0..1500 {
        // A 10 cm flick in 10 ms (10 m/s), then rest: far past the 0.25 m/s limit.
        #[allow(clippy::cast_precision_loss, reason = "small")]
        let x = 0.1 * (k as f64 / 10.0).min(1.0);
        let cmd = c.step(
            &sample(k, Vector3::new(x, 0.0, 0.0), Vector3::zeros()),
            &ws,
            DT,
        );
        assert!(cmd.diagnostics.reference_velocity_m_per_s.norm() <= v_max + 1e-12);
        last = Some(cmd);
    }
    let last = last.unwrap();
    assert!(
        (last.follower_reference.translation.vector.x - 0.1).abs() < 1e-6,
        "caught up 1:1"
    );
}

#[test]
fn watchdog_holds_on_stale_samples_and_recovers_without_a_jump() {
    let ew = cube(HALF);
    let ws = workspaces(&ew);
    let mut c = MultimodalController::new(
        law_only(RotationLaw::So3, ModeSwitch::Bumpless),
        &Isometry3::identity(),
    )
    .unwrap();
    assert!(matches!(
        c.step_without_sample(&ws, DT).diagnostics.fault,
        Some(Fault::NoSample)
    ));
    let _ = c.step(&sample(0, Vector3::zeros(), Vector3::zeros()), &ws, DT);
    // Velocity mode so that the reference is moving when the samples stop.
    let pushing = sample(1, Vector3::new(0.08, 0.0, 0.0), Vector3::zeros());
    let moving = c.step(&pushing, &ws, DT);
    assert_eq!(moving.translation_mode, Mode::Velocity);
    // Within 20 ms the last sample is repeated (velocity mode continues); then the watchdog holds.
    let mut held_at = None;
    for i in 0..40 {
        let cmd = c.step(&pushing, &ws, DT);
        if i < 19 {
            assert!(cmd.diagnostics.fault.is_none(), "repeat {i}");
        } else {
            assert!(
                matches!(cmd.diagnostics.fault, Some(Fault::Stale { .. })),
                "repeat {i}"
            );
            assert_eq!(cmd.translation_mode, Mode::Held);
            assert_eq!(cmd.leader_wrench.force_n, Vector3::zeros());
            let r = cmd.follower_reference.translation.vector;
            let held = *held_at.get_or_insert(r);
            assert!((r - held).norm() < 1e-15, "held without limits");
        }
    }
    // A fresh sample re-anchors: no jump, then 1:1 increments again.
    let held = held_at.unwrap();
    let back = c.step(
        &sample(100, Vector3::new(0.01, 0.0, 0.0), Vector3::zeros()),
        &ws,
        DT,
    );
    assert!(back.diagnostics.reanchored);
    assert!((back.follower_reference.translation.vector - held).norm() < 1e-15);
    let next = c.step(
        &sample(101, Vector3::new(0.02, 0.0, 0.0), Vector3::zeros()),
        &ws,
        DT,
    );
    assert!(
        (next.follower_reference.translation.vector - held - Vector3::new(0.01, 0.0, 0.0)).norm()
            < 1e-12
    );
}

#[test]
fn watchdog_rejects_backward_time_nan_and_bad_steps() {
    let ew = cube(HALF);
    let ws = workspaces(&ew);
    let mut c =
        MultimodalController::new(MultimodalSettings::default(), &Isometry3::identity()).unwrap();
    let _ = c.step(&sample(10, Vector3::zeros(), Vector3::zeros()), &ws, DT);
    let r0 = c.follower_reference();
    let check = |cmd: Command, what: &str| {
        assert!(cmd.diagnostics.fault.is_some(), "{what}");
        assert_eq!(cmd.translation_mode, Mode::Held, "{what}");
        assert_eq!(cmd.rotation_mode, Mode::Held, "{what}");
        assert_eq!(cmd.leader_wrench.force_n, Vector3::zeros(), "{what}");
        assert_eq!(cmd.leader_wrench.torque_n_m, Vector3::zeros(), "{what}");
        assert!(
            (cmd.follower_reference.translation.vector - r0.translation.vector).norm() < 1e-12,
            "{what}"
        );
        assert!(
            cmd.follower_reference
                .translation
                .vector
                .iter()
                .all(|x| x.is_finite())
        );
    };
    let cmd = c.step(
        &sample(5, Vector3::new(0.01, 0.0, 0.0), Vector3::zeros()),
        &ws,
        DT,
    );
    assert!(matches!(
        cmd.diagnostics.fault,
        Some(Fault::TimestampBackwards { .. })
    ));
    check(cmd, "backwards");
    let mut nan = sample(11, Vector3::new(f64::NAN, 0.0, 0.0), Vector3::zeros());
    check(c.step(&nan, &ws, DT), "nan position");
    // The last timestamp seen again: held until a fresh one arrives.
    let repeat = c.step(&sample(5, Vector3::zeros(), Vector3::zeros()), &ws, DT);
    assert!(matches!(
        repeat.diagnostics.fault,
        Some(Fault::AwaitingFreshSample)
    ));
    check(repeat, "repeat after a fault");
    nan = sample(12, Vector3::zeros(), Vector3::zeros());
    nan.timestamp_s = f64::INFINITY;
    check(c.step(&nan, &ws, DT), "infinite timestamp");
    let mut bad_q = sample(13, Vector3::zeros(), Vector3::zeros());
    bad_q.rotation = UnitQuaternion::new_unchecked(modal_controller::nalgebra::Quaternion::new(
        2.0, 0.0, 0.0, 0.0,
    ));
    let cmd = c.step(&bad_q, &ws, DT);
    assert!(matches!(
        cmd.diagnostics.fault,
        Some(Fault::NonUnitRotation { .. })
    ));
    check(cmd, "non-unit quaternion");
    let mut nan_ws = ws;
    nan_ws.device_from_shoulder = Isometry3::translation(f64::NAN, 0.0, 0.0);
    check(
        c.step(&sample(14, Vector3::zeros(), Vector3::zeros()), &nan_ws, DT),
        "nan placement",
    );
    for dt in [0.0, -1e-3, f64::NAN, 1.0] {
        let cmd = c.step(&sample(15, Vector3::zeros(), Vector3::zeros()), &ws, dt);
        assert!(
            matches!(cmd.diagnostics.fault, Some(Fault::InvalidTimeStep { .. })),
            "dt {dt}"
        );
        check(cmd, "bad dt");
    }
    // Good data again: re-anchored where it was held.
    let cmd = c.step(
        &sample(16, Vector3::new(0.02, 0.0, 0.0), Vector3::zeros()),
        &ws,
        DT,
    );
    assert!(cmd.diagnostics.fault.is_none());
    assert!(cmd.diagnostics.reanchored);
    assert!((cmd.follower_reference.translation.vector - r0.translation.vector).norm() < 1e-12);
}

#[test]
fn a_fault_while_moving_brakes_within_the_acceleration_limit_then_holds() {
    let ew = cube(HALF);
    let ws = workspaces(&ew);
    let mut c =
        MultimodalController::new(MultimodalSettings::default(), &Isometry3::identity()).unwrap();
    let limits = MotionLimits::default();
    let a_max = limits.max_linear_acceleration_m_per_s2.unwrap();
    let _ = c.step(&sample(0, Vector3::zeros(), Vector3::zeros()), &ws, DT);
    let mut last = None;
    for k in 1..400 {
        last = Some(c.step(
            &sample(k, Vector3::new(0.11, 0.0, 0.0), Vector3::zeros()),
            &ws,
            DT,
        ));
    }
    let mut speed = last.unwrap().diagnostics.reference_velocity_m_per_s.norm();
    assert!(speed > 0.1, "moving in velocity mode: {speed}");
    let mut previous = c.follower_reference().translation.vector;
    let nan = sample(400, Vector3::new(f64::NAN, 0.0, 0.0), Vector3::zeros());
    for _ in 0..200 {
        let cmd = c.step(&nan, &ws, DT);
        assert_eq!(cmd.leader_wrench.force_n, Vector3::zeros());
        let v = cmd.diagnostics.reference_velocity_m_per_s.norm();
        assert!(
            v <= speed + 1e-15 && speed - v <= a_max * DT + 1e-12,
            "braking at most a_max"
        );
        let r = cmd.follower_reference.translation.vector;
        assert!((r - previous).norm() <= speed * DT + 1e-15);
        previous = r;
        speed = v;
    }
    assert!(speed < 1e-15, "at rest, holding");
}

#[test]
fn settings_and_references_are_validated() {
    let bad = MultimodalSettings {
        velocity_scale_m_per_s_per_n: -1.0,
        ..MultimodalSettings::default()
    };
    assert!(matches!(
        MultimodalController::new(bad, &Isometry3::identity()),
        Err(ControllerError::InvalidSetting {
            field: "velocity_scale_m_per_s_per_n",
            ..
        })
    ));
    let bad = MultimodalSettings {
        limits: MotionLimits {
            max_linear_velocity_m_per_s: Some(0.0),
            ..MotionLimits::default()
        },
        ..MultimodalSettings::default()
    };
    assert!(matches!(
        MultimodalController::new(bad, &Isometry3::identity()),
        Err(ControllerError::InvalidSetting {
            field: "limits.max_linear_velocity_m_per_s",
            ..
        })
    ));
    let bad = MultimodalSettings {
        guidance: modal_controller::haptics::GuidanceSettings {
            max_force_n: 0.0,
            ..Default::default()
        },
        ..MultimodalSettings::default()
    };
    assert!(matches!(
        MultimodalController::new(bad, &Isometry3::identity()),
        Err(ControllerError::Guidance(_))
    ));
    let nan = Isometry3::translation(f64::NAN, 0.0, 0.0);
    assert!(matches!(
        ConventionalController::new(BaselineSettings::default(), &nan),
        Err(ControllerError::NonFiniteReference {
            what: "translation"
        })
    ));
}

#[test]
fn controllers_are_send_and_object_safe() {
    fn assert_send<T: Send + 'static>() {}
    assert_send::<MultimodalController>();
    assert_send::<ConventionalController>();
    assert_send::<ClutchController>();
    let c: Box<dyn Controller + Send> = Box::new(
        ConventionalController::new(BaselineSettings::default(), &Isometry3::identity()).unwrap(),
    );
    assert!(c.follower_reference().translation.vector.norm() < 1e-15);
}

#[test]
fn rotational_hysteresis_stops_the_flicker_at_the_box() {
    let ew = cube(HALF);
    let count_switches = |boundary: Boundary| {
        let settings = MultimodalSettings {
            boundary,
            ..MultimodalSettings::default()
        };
        let mut c = MultimodalController::new(settings, &Isometry3::identity()).unwrap();
        // The wrist rests at +15° yaw with ±0.2° tremor.
        let path: Vec<_> = (0..2000)
            .map(|k| {
                let noise =
                    0.2f64.to_radians() * (f64::from(k) * 1.3).sin() * (f64::from(k) * 0.23).cos();
                (Vector3::zeros(), yaw(15f64.to_radians() + noise))
            })
            .collect();
        let out = run(&mut c, &ew, &path);
        out.windows(2)
            .filter(|w| w[0].rotation_mode != w[1].rotation_mode)
            .count()
    };
    let sharp = count_switches(Boundary::Sharp);
    let band = count_switches(Boundary::Hysteresis {
        band_m: 0.003,
        band_rad: 1f64.to_radians(),
    });
    assert!(sharp > 100, "the thesis's box flickers: {sharp}");
    assert!(band <= 1, "hysteresis: {band}");
}

#[test]
fn increments_are_in_the_base_frame_whatever_the_tool_orientation() {
    // The frame-convention bug class of IsaacTeleop#769: with the tool pointing down (180° about
    // x), a handle yaw must turn the tool about the base z axis and +x must stay +x.
    let ew = cube(HALF);
    let ws = workspaces(&ew);
    let start = Isometry3::from_parts(
        Translation3::new(0.4, 0.0, 0.3),
        UnitQuaternion::from_euler_angles(std::f64::consts::PI, 0.0, 0.0),
    );
    for law in [RotationLaw::So3, RotationLaw::ThesisEuler] {
        let mut c = MultimodalController::new(law_only(law, ModeSwitch::Bumpless), &start).unwrap();
        let first = c.step(&sample(0, Vector3::zeros(), Vector3::zeros()), &ws, DT);
        assert!(rotation_angle(&first.follower_reference.rotation, &start.rotation) < 1e-12);
        let cmd = c.step(
            &sample(1, Vector3::new(0.01, 0.0, 0.0), yaw(10f64.to_radians())),
            &ws,
            DT,
        );
        let expected =
            UnitQuaternion::from_euler_angles(0.0, 0.0, 10f64.to_radians()) * start.rotation;
        assert!(
            rotation_angle(&cmd.follower_reference.rotation, &expected) < 1e-9,
            "{law:?}"
        );
        let dp = cmd.follower_reference.translation.vector - start.translation.vector;
        assert!(
            (dp - Vector3::new(0.01, 0.0, 0.0)).norm() < 1e-12,
            "{law:?}: {dp:?}"
        );
    }
}

#[test]
fn velocity_mode_reaches_beyond_the_leader_workspace_without_clutching() {
    // The handle never leaves a 7.5 cm radius (the sigma.7's workspace); held 2 cm past the EW
    // for 10 s it drives the follower 2 N × 0.02 m/(N·s) × 10 s = 0.4 m.
    let ew = cube(HALF);
    let ws = workspaces(&ew);
    let mut c =
        MultimodalController::new(MultimodalSettings::default(), &Isometry3::identity()).unwrap();
    let _ = c.step(&sample(0, Vector3::zeros(), Vector3::zeros()), &ws, DT);
    let mut last = None;
    for k in 1..=10_000 {
        last = Some(c.step(
            &sample(k, Vector3::new(HALF + 0.02, 0.0, 0.0), Vector3::zeros()),
            &ws,
            DT,
        ));
    }
    let x = last.unwrap().follower_reference.translation.vector.x;
    // Less than 0.4 m by the acceleration ramp (0.04 m/s reached in 16 ms) and the force slew.
    assert!(x > 0.39 && x < 0.4, "{x}");
}

#[test]
fn quaternion_sign_flips_do_not_move_the_follower() {
    // q and −q are the same rotation; drivers hand out either.
    let ew = cube(HALF);
    let ws = workspaces(&ew);
    for settings in [MultimodalSettings::default(), MultimodalSettings::thesis()] {
        let mut c = MultimodalController::new(settings, &Isometry3::identity()).unwrap();
        let q = UnitQuaternion::from_euler_angles(0.1, -0.05, 0.2);
        let flipped = UnitQuaternion::new_unchecked(-q.into_inner());
        let mut first = None;
        for k in 0..50 {
            let mut s = sample(k, Vector3::zeros(), Vector3::zeros());
            s.rotation = if k % 2 == 0 { q } else { flipped };
            let cmd = c.step(&s, &ws, DT);
            assert!(cmd.diagnostics.fault.is_none());
            let r = *first.get_or_insert(cmd.follower_reference);
            assert!(
                rotation_angle(&cmd.follower_reference.rotation, &r.rotation) < 1e-9,
                "step {k}"
            );
            assert!(
                cmd.diagnostics.reference_angular_velocity_rad_per_s.norm() < 1e-6,
                "step {k}"
            );
        }
    }
}

#[test]
fn passivity_layer_pays_for_a_retreating_ew_in_the_full_loop() {
    // The hand oscillates outside the EW while the operator's shoulder (and the EW) drifts away:
    // the spring stretches without work by the hand, so the bare spring gives out more energy
    // than it took. Net energy from the true hand velocity, independent of the observer.
    let ew = cube(HALF);
    let run_energy = |passivity: Option<modal_controller::haptics::PassivitySettings>| {
        let settings = MultimodalSettings {
            guidance: modal_controller::haptics::GuidanceSettings {
                passivity,
                ..modal_controller::haptics::GuidanceSettings::thesis()
            },
            ..law_only(RotationLaw::So3, ModeSwitch::Bumpless)
        };
        let mut c = MultimodalController::new(settings, &Isometry3::identity()).unwrap();
        let mut ws = workspaces(&ew);
        let w = 2.0 * std::f64::consts::PI * 2.0;
        let (mut work_in, mut first_u, mut last_u, mut max_alpha) = (0.0, None, 0.0, 0.0f64);
        for k in 0..4000 {
            #[allow(clippy::cast_precision_loss, reason = "small")]
            let t = k as f64 * DT;
            ws.device_from_shoulder = Isometry3::translation(-0.005 * t, 0.0, 0.0);
            let x = HALF + 0.03 + 0.01 * (w * t).sin();
            let v = 0.01 * w * (w * t).cos();
            let cmd = c.step(
                &sample(k, Vector3::new(x, 0.0, 0.0), Vector3::zeros()),
                &ws,
                DT,
            );
            assert_eq!(cmd.translation_mode, Mode::Velocity);
            work_in += -cmd.leader_wrench.force_n.x * v * DT;
            let d = x - (HALF - 0.005 * t);
            let u = 0.5 * K * d * d;
            first_u.get_or_insert(u);
            last_u = u;
            max_alpha = max_alpha.max(cmd.diagnostics.passivity.damping_n_s_per_m);
        }
        (work_in - (last_u - first_u.unwrap()), max_alpha)
    };
    let (net_off, _) = run_energy(None);
    let (net_on, max_alpha) =
        run_energy(Some(modal_controller::haptics::PassivitySettings::default()));
    assert!(
        net_off < -1e-3,
        "the retreating EW makes the bare spring active: {net_off}"
    );
    assert!(
        net_on > 0.2 * net_off,
        "the passivity layer removes at least 80 % of the excess (92 % measured): {net_on} vs {net_off}"
    );
    assert!(max_alpha > 0.0 && max_alpha <= 30.0);
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 64, ..ProptestConfig::default() })]

    #[test]
    fn zero_force_inside_the_ew(points in proptest::collection::vec(
        ((-0.049f64..0.049, -0.049f64..0.049, -0.049f64..0.049), (-0.25f64..0.25, -0.25f64..0.25, -0.25f64..0.25)), 1..50)) {
        let ew = cube(HALF);
        let mut c = MultimodalController::new(MultimodalSettings::default(), &Isometry3::identity()).unwrap();
        let path: Vec<_> = points.iter().map(|&((x, y, z), (a, b, g))| (Vector3::new(x, y, z), Vector3::new(a, b, g))).collect();
        for cmd in run(&mut c, &ew, &path) {
            prop_assert_eq!(cmd.leader_wrench.force_n, Vector3::zeros());
            prop_assert_eq!(cmd.leader_wrench.torque_n_m, Vector3::zeros());
            prop_assert_eq!(cmd.translation_mode, Mode::Pose);
            prop_assert_eq!(cmd.rotation_mode, Mode::Pose);
        }
    }

    #[test]
    fn outside_the_force_points_to_the_ew_and_grows_with_distance(
        dir in (-1.0f64..1.0, -1.0f64..1.0, -1.0f64..1.0), depth in 0.001f64..0.05, extra in 0.001f64..0.03) {
        let dir = Vector3::new(dir.0, dir.1, dir.2);
        prop_assume!(dir.norm() > 0.1);
        let ew = cube(HALF);
        let ws = workspaces(&ew);
        // A point on the surface ray from the centre, pushed out along the same ray.
        let on_surface = dir * (HALF / dir.amax());
        let force_at = |p: Vector3<f64>| {
            let mut c = MultimodalController::new(MultimodalSettings::thesis(), &Isometry3::identity()).unwrap();
            c.step(&sample(0, p, Vector3::zeros()), &ws, DT).leader_wrench.force_n
        };
        let n = dir.try_normalize(1e-12).unwrap();
        let p1 = on_surface + n * depth;
        let p2 = on_surface + n * (depth + extra);
        let f1 = force_at(p1);
        let f2 = force_at(p2);
        let closest = p1.map(|x| x.clamp(-HALF, HALF));
        prop_assert!((f1 - (closest - p1) * K).norm() < 1e-9);
        prop_assert!(f1.dot(&(closest - p1)) > 0.0, "toward the EW");
        prop_assert!(f2.norm() > f1.norm(), "grows with distance");
    }

    #[test]
    fn follower_velocity_is_proportional_to_the_push_through_the_offset(
        n in 1usize..400, excess_deg in 1.0f64..10.0, sign in prop::bool::ANY,
        p in (-0.11f64..0.11, -0.11f64..0.11, -0.11f64..0.11)) {
        // Within 6 cm of the cube on each axis: at most 10.4 N, below the 12 N saturation.
        let p = Vector3::new(p.0, p.1, p.2);
        prop_assume!(p.amax() > HALF + 1e-3);
        let ew = cube(HALF);
        let ws = workspaces(&ew);
        for law in [RotationLaw::So3, RotationLaw::ThesisEuler] {
            let mut c = MultimodalController::new(law_only(law, ModeSwitch::Bumpless), &Isometry3::identity()).unwrap();
            let mut k = 0;
            let mut step = |p: Vector3<f64>, r: Vector3<f64>| {
                let cmd = c.step(&sample(k, p, r), &ws, DT);
                k += 1;
                cmd
            };
            let _ = step(Vector3::zeros(), Vector3::zeros());
            // Re-index yaw by pushing past the box (either side) for n cycles.
            let side = if sign { 1.0 } else { -1.0 };
            for _ in 0..n {
                let _ = step(Vector3::zeros(), yaw(side * (15.0 + excess_deg).to_radians()));
            }
            let _ = step(Vector3::zeros(), Vector3::zeros());
            #[allow(clippy::cast_precision_loss, reason = "small")]
            let theta = side * n as f64 * DT * 2.5 * 0.5 * excess_deg.to_radians();
            // Independent expectation: v = Rz(θ) s_p k (p − clamp(p)), i.e. along the push.
            let cmd = step(p, Vector3::zeros());
            prop_assert_eq!(cmd.translation_mode, Mode::Velocity);
            let push = p - p.map(|x| x.clamp(-HALF, HALF));
            let expected = UnitQuaternion::from_euler_angles(0.0, 0.0, theta) * (push * (S_P * K));
            let v = cmd.diagnostics.commanded_velocity_m_per_s;
            prop_assert!((v - expected).norm() < 1e-9, "{:?}: {:?} vs {:?}", law, v, expected);
        }
    }

    #[test]
    fn skipping_the_query_while_provably_inside_changes_nothing(path in walk(), drift in -0.02f64..0.02) {
        let ew_a = cube(HALF);
        let ew_b = cube(HALF * 0.8);
        let exact = law_only(RotationLaw::So3, ModeSwitch::Bumpless);
        let skipping = MultimodalSettings { ew_query: EwQueryPolicy::SkipWhileProvablyInside, ..exact };
        let mut a = MultimodalController::new(exact, &Isometry3::identity()).unwrap();
        let mut b = MultimodalController::new(skipping, &Isometry3::identity()).unwrap();
        let mut skipped = 0;
        for (k, (p, y)) in path.iter().enumerate() {
            // The shoulder drifts, and halfway the EW itself is replaced by a smaller one.
            let ew = if k < path.len() / 2 { &ew_a } else { &ew_b };
            #[allow(clippy::cast_precision_loss, reason = "small")]
            let shift = drift * k as f64 / path.len() as f64;
            let ws = Workspaces { device_from_shoulder: Isometry3::translation(shift, 0.0, 0.0), ..workspaces(ew) };
            let s = sample(k, *p, yaw(*y));
            let (x, z) = (a.step(&s, &ws, DT), b.step(&s, &ws, DT));
            skipped += usize::from(z.diagnostics.ew_query.is_none());
            prop_assert_eq!(x.translation_mode, z.translation_mode, "step {}", k);
            prop_assert!((x.leader_wrench.force_n - z.leader_wrench.force_n).norm() < 1e-12);
            prop_assert!((x.follower_reference.translation.vector - z.follower_reference.translation.vector).norm() < 1e-12);
            prop_assert!(rotation_angle(&x.follower_reference.rotation, &z.follower_reference.rotation) < 1e-12);
        }
        prop_assert!(skipped > 0 || path.iter().all(|(p, _)| p.amax() > 0.03), "the skip is exercised");
    }

    #[test]
    fn no_jump_of_the_reference_at_any_mode_switch(path in walk()) {
        let ew = cube(HALF);
        let settings = law_only(RotationLaw::So3, ModeSwitch::Bumpless);
        let mut c = MultimodalController::new(settings, &Isometry3::identity()).unwrap();
        let path: Vec<_> = path.into_iter().map(|(p, y)| (p, yaw(y))).collect();
        let out = run(&mut c, &ew, &path);
        let max_linear_step = S_P * 12.0 * DT;
        let max_angular_step = 2.5 * 0.2 * DT;
        for k in 1..out.len() {
            let (a, b) = (&out[k - 1], &out[k]);
            let dp = (b.follower_reference.translation.vector - a.follower_reference.translation.vector).norm();
            let dr = rotation_angle(&b.follower_reference.rotation, &a.follower_reference.rotation);
            if a.translation_mode != b.translation_mode && a.rotation_mode == b.rotation_mode && b.rotation_mode == Mode::Pose {
                let dh = (path[k].0 - path[k - 1].0).norm();
                // Entering velocity: one velocity step; entering pose: nothing.
                let bound = if b.translation_mode == Mode::Velocity { max_linear_step } else { 0.0 };
                prop_assert!(dp <= bound + 1e-12, "step {k}: {dp} (handle moved {dh})");
            }
            if a.rotation_mode != b.rotation_mode {
                let bound = if b.rotation_mode == Mode::Velocity { max_angular_step } else { 0.0 };
                prop_assert!(dr <= bound + 1e-12, "step {k}: {dr}");
            }
        }
    }

    #[test]
    fn the_rotation_offset_changes_only_in_velocity_mode(path in walk()) {
        let ew = cube(HALF);
        for law in [RotationLaw::So3, RotationLaw::ThesisEuler] {
            for mode_switch in [ModeSwitch::Bumpless, ModeSwitch::Thesis] {
                let mut c = MultimodalController::new(law_only(law, mode_switch), &Isometry3::identity()).unwrap();
                let path: Vec<_> = path.iter().map(|&(p, y)| (p, yaw(y))).collect();
                let out = run(&mut c, &ew, &path);
                for k in 1..out.len() {
                    let (a, b) = (&out[k - 1].diagnostics, &out[k].diagnostics);
                    let changed = rotation_angle(&a.workspace_rotation, &b.workspace_rotation);
                    if out[k].rotation_mode != Mode::Velocity {
                        prop_assert!(changed < 1e-12, "{law:?} {mode_switch:?} step {k}: {changed}");
                    }
                    let steady_pose = [out[k - 1].translation_mode, out[k].translation_mode, out[k - 1].rotation_mode, out[k].rotation_mode]
                        .iter().all(|m| *m == Mode::Pose);
                    if steady_pose {
                        prop_assert!((a.translation_offset_m - b.translation_offset_m).norm() < 1e-12);
                    }
                }
            }
        }
    }

    #[test]
    fn so3_and_thesis_euler_agree_for_rotation_about_one_axis(path in walk(), axis in 0usize..3) {
        let ew = cube(HALF);
        for mode_switch in [ModeSwitch::Bumpless, ModeSwitch::Thesis] {
            let mut a = MultimodalController::new(law_only(RotationLaw::So3, mode_switch), &Isometry3::identity()).unwrap();
            let mut b = MultimodalController::new(law_only(RotationLaw::ThesisEuler, mode_switch), &Isometry3::identity()).unwrap();
            let path: Vec<_> = path.iter().map(|&(p, angle)| {
                let mut r = Vector3::zeros();
                r[axis] = angle;
                (p, r)
            }).collect();
            let ra = run(&mut a, &ew, &path);
            let rb = run(&mut b, &ew, &path);
            for (k, (x, y)) in ra.iter().zip(&rb).enumerate() {
                let dp = (x.follower_reference.translation.vector - y.follower_reference.translation.vector).norm();
                let dr = rotation_angle(&x.follower_reference.rotation, &y.follower_reference.rotation);
                prop_assert!(dp < 1e-9 && dr < 1e-9, "{mode_switch:?} axis {axis} step {k}: {dp} {dr}");
                prop_assert_eq!(x.translation_mode, y.translation_mode);
                prop_assert_eq!(x.rotation_mode, y.rotation_mode);
            }
        }
    }

    #[test]
    fn limits_are_never_exceeded(path in proptest::collection::vec(
        ((-0.2f64..0.2, -0.2f64..0.2, -0.2f64..0.2), (-1.0f64..1.0, -1.0f64..1.0, -1.0f64..1.0)), 2..200)) {
        // Wild input: every sample a jump anywhere in and around the EW, any rotation.
        let ew = cube(HALF);
        let settings = MultimodalSettings::default();
        let limits = settings.limits;
        let (v_max, a_max) = (limits.max_linear_velocity_m_per_s.unwrap(), limits.max_linear_acceleration_m_per_s2.unwrap());
        let (w_max, alpha_max) = (limits.max_angular_velocity_rad_per_s.unwrap(), limits.max_angular_acceleration_rad_per_s2.unwrap());
        let mut c = MultimodalController::new(settings, &Isometry3::identity()).unwrap();
        let path: Vec<_> = path.iter().map(|&((x, y, z), (a, b, g))| (Vector3::new(x, y, z), Vector3::new(a, b, g))).collect();
        let out = run(&mut c, &ew, &path);
        let mut prev_v = Vector3::zeros();
        let mut prev_w = Vector3::zeros();
        let mut prev_ref = Isometry3::identity();
        let mut prev_f = Vector3::zeros();
        for cmd in &out {
            let d = &cmd.diagnostics;
            let (v, w) = (d.reference_velocity_m_per_s, d.reference_angular_velocity_rad_per_s);
            prop_assert!(v.norm() <= v_max + 1e-12);
            prop_assert!(w.norm() <= w_max + 1e-12);
            prop_assert!((v - prev_v).norm() <= a_max * DT + 1e-12);
            prop_assert!((w - prev_w).norm() <= alpha_max * DT + 1e-12);
            let step = (cmd.follower_reference.translation.vector - prev_ref.translation.vector).norm();
            prop_assert!(step <= v_max * DT + 1e-12);
            prop_assert!(rotation_angle(&cmd.follower_reference.rotation, &prev_ref.rotation) <= w_max * DT + 1e-9);
            prop_assert!(cmd.leader_wrench.force_n.norm() <= 12.0 + 1e-9);
            prop_assert!(cmd.leader_wrench.torque_n_m.norm() <= 0.2 + 1e-12);
            prop_assert!((cmd.leader_wrench.force_n - prev_f).norm() <= 200.0 * DT + 1e-9);
            prev_v = v;
            prev_w = w;
            prev_ref = cmd.follower_reference;
            prev_f = cmd.leader_wrench.force_n;
        }
    }
}

#[test]
fn prepare_next_changes_nothing_a_step_computes() {
    // A blob with the surface grid, a path that crosses its boundary, and faults on the way
    // (a NaN sample, a stale gap, a reset): with a warm-up after every step, every command is
    // the same as without. A coarse blob (1,728 triangles): the grid is what matters, and
    // the default blob's takes half a minute to build on a slow 2-core machine.
    let (v, t) = shapes::blob(&shapes::BlobSettings {
        subdivisions: 12,
        ..shapes::BlobSettings::default()
    });
    let ew = ErgonomicWorkspace::from_mesh_with(
        v,
        t,
        modal_controller::ew_query::Acceleration::BvhAndSurfaceGrid,
    )
    .expect("the blob is a closed mesh");
    let (min, max) = ew.aabb();
    let centre = (min.coords + max.coords) * 0.5;
    let half = (max.coords - min.coords) * 0.6;
    let ws = workspaces(&ew);
    let settings = [MultimodalSettings::default(), MultimodalSettings::thesis()];
    let pair = || -> Vec<(Box<dyn Controller>, Box<dyn Controller>)> {
        let mut pairs: Vec<(Box<dyn Controller>, Box<dyn Controller>)> = settings
            .iter()
            .map(|s| {
                let make = || MultimodalController::new(*s, &Isometry3::identity()).expect("valid");
                (
                    Box::new(make()) as Box<dyn Controller>,
                    Box::new(make()) as Box<dyn Controller>,
                )
            })
            .collect();
        let conventional =
            || ConventionalController::new(BaselineSettings::default(), &Isometry3::identity());
        pairs.push((
            Box::new(conventional().expect("valid")),
            Box::new(conventional().expect("valid")),
        ));
        let clutch = || ClutchController::new(BaselineSettings::default(), &Isometry3::identity());
        pairs.push((
            Box::new(clutch().expect("valid")),
            Box::new(clutch().expect("valid")),
        ));
        pairs
    };
    let mut velocity_steps = 0;
    for (mut plain, mut warmed) in pair() {
        for k in 0..3000 {
            #[allow(clippy::cast_precision_loss, reason = "step counts are small")]
            let t = k as f64 * DT;
            let p = centre
                + Vector3::new(
                    half.x * (1.3 * t).sin(),
                    half.y * (0.9 * t).cos(),
                    half.z * (0.7 * t).sin(),
                );
            let mut s = sample(
                k,
                p,
                Vector3::new(0.3 * t.sin(), 0.0, 0.5 * (2.0 * t).sin()),
            );
            if k == 700 {
                s.position_in_device_m.y = f64::NAN;
            }
            if k == 1500 {
                let reference = plain.follower_reference();
                plain.reset(&reference).expect("finite");
                warmed.reset(&reference).expect("finite");
            }
            let (a, b) = if (1000..1100).contains(&k) {
                (
                    plain.step_without_sample(&ws, DT),
                    warmed.step_without_sample(&ws, DT),
                )
            } else {
                (plain.step(&s, &ws, DT), warmed.step(&s, &ws, DT))
            };
            assert_eq!(a, b, "step {k}");
            velocity_steps += usize::from(a.translation_mode == Mode::Velocity);
            warmed.prepare_next(&ws);
        }
    }
    assert!(
        velocity_steps > 1000,
        "the path left the EW ({velocity_steps} velocity steps)"
    );
}

fn skipping_controller() -> MultimodalController {
    let settings = MultimodalSettings {
        ew_query: EwQueryPolicy::SkipWhileProvablyInside,
        ..law_only(RotationLaw::So3, ModeSwitch::Bumpless)
    };
    MultimodalController::new(settings, &Isometry3::identity()).expect("valid settings")
}

fn at_x(k: usize, x: f64) -> LeaderSample {
    sample(k, Vector3::new(x, 0.0, 0.0), Vector3::zeros())
}

/// The inside bound (the ball the last exact query proved inside) belongs to the EW's content:
/// an EW put in the place of another, with the same vertex and triangle counts, is queried
/// again. Keyed by address, the controller kept the first cube's 5 cm ball and called a point
/// 1 cm outside the new 1 cm cube inside (pose mode, no force).
#[test]
fn another_ew_at_the_same_address_is_queried_again() {
    let mut c = skipping_controller();
    let mut slot = cube(HALF);
    let address = std::ptr::from_ref(&slot);
    let first = c.step(&at_x(0, 0.0), &workspaces(&slot), DT);
    assert!(first.diagnostics.ew_query.is_some_and(|q| q.inside));
    let skipped = c.step(&at_x(1, 0.01), &workspaces(&slot), DT);
    assert!(
        skipped.diagnostics.ew_query.is_none(),
        "1 cm from the centre of the 5 cm cube is provably inside"
    );
    slot = cube(0.01);
    assert_eq!(
        std::ptr::from_ref(&slot),
        address,
        "the same place in memory"
    );
    let outside = c.step(&at_x(2, 0.02), &workspaces(&slot), DT);
    let q = outside.diagnostics.ew_query.expect("a new EW is queried");
    assert!(!q.inside);
    assert!((q.distance_m - 0.01).abs() < 1e-12, "{}", q.distance_m);
    assert_eq!(outside.translation_mode, Mode::Velocity);
    // The spring to the closest point (0.01, 0, 0): K · 1 cm back along −x.
    assert!((outside.leader_wrench.force_n.x + K * 0.01).abs() < 1e-9);
}

/// The same content elsewhere in memory (a clone, a moved EW) keeps the bound: the query is
/// skipped as it is for the original. Keyed by address, every clone cost a query.
#[test]
fn the_same_ew_at_another_address_keeps_the_inside_bound() {
    let mut c = skipping_controller();
    let original = cube(HALF);
    let first = c.step(&at_x(0, 0.0), &workspaces(&original), DT);
    assert!(first.diagnostics.ew_query.is_some_and(|q| q.inside));
    let moved = Box::new(original.clone());
    assert!(!std::ptr::eq(&*moved, &original), "another place in memory");
    let skipped = c.step(&at_x(1, 0.01), &workspaces(&moved), DT);
    assert!(skipped.diagnostics.ew_query.is_none(), "the bound holds");
    assert_eq!(skipped.translation_mode, Mode::Pose);
    // Past the bound (5 cm − 1e-9) the query runs again, on either copy.
    let queried = c.step(&at_x(2, 0.06), &workspaces(&moved), DT);
    assert!(queried.diagnostics.ew_query.is_some_and(|q| !q.inside));
}
