//! The loop through its public API, against the fakes. Reference values are the settings'
//! own limits and the handle's displacement (pose mode is 1:1), never the loop's output.

use std::ops::ControlFlow;
use std::sync::OnceLock;

use modal_controller::ew_query::{Acceleration, ErgonomicWorkspace, EwFile, EwMetadata, shapes};
use modal_controller::nalgebra::{Isometry3, Point3, Translation3, UnitQuaternion, Vector3};
use modal_controller::{ControllerKind, Fault, LeaderSample, Mode, RotationLaw};
use proptest::prelude::*;
use teleop_runtime::fakes::{FakeBodyTracker, FakeClock, FakeFollower, FakeLeader};
use teleop_runtime::startup::{StartupProgress, build_workspace};
use teleop_runtime::{
    Arming, CycleReport, IdleWork, LoopFault, LoopSettings, OrientationLimit, ParameterChange,
    Phase, Ports, SafetyBox, StaleSettings, TeleopLoop,
};

type Loop =
    TeleopLoop<&'static ErgonomicWorkspace, FakeLeader, FakeFollower, FakeBodyTracker, FakeClock>;

const DT_NS: u64 = 1_000_000;
const DT_S: f64 = 1e-3;

/// A 10 cm cube around the device's centre (the shoulder at the identity).
fn cube() -> &'static ErgonomicWorkspace {
    static EW: OnceLock<ErgonomicWorkspace> = OnceLock::new();
    EW.get_or_init(|| {
        let (v, t) = shapes::axis_aligned_box(
            Point3::new(-0.05, -0.05, -0.05),
            Point3::new(0.05, 0.05, 0.05),
        );
        ErgonomicWorkspace::from_mesh(v, t).expect("a closed box mesh")
    })
}

fn new_loop(settings: LoopSettings, measured: Isometry3<f64>) -> Loop {
    let ports = Ports {
        leader: FakeLeader::new(),
        follower: FakeFollower::at(measured),
        body: FakeBodyTracker::default(),
        clock: FakeClock::default(),
    };
    TeleopLoop::new(settings, cube(), ports).expect("valid settings")
}

fn sample(t_s: f64, x: f64, y: f64, z: f64) -> LeaderSample {
    LeaderSample::new(t_s, Point3::new(x, y, z), UnitQuaternion::identity())
}

/// One cycle with `leader` as the device's newest sample, then one period on the clock.
fn cycle(lp: &mut Loop, leader: Option<LeaderSample>) -> CycleReport {
    lp.ports_mut().leader.sample = leader;
    let report = lp.step();
    lp.ports_mut().clock.advance_ns(DT_NS);
    report
}

/// Runs cycles `from..to` of a 1 kHz leader at `position(k)`, returning the reports.
fn run(
    lp: &mut Loop,
    from: u32,
    to: u32,
    position: impl Fn(u32) -> Vector3<f64>,
) -> Vec<CycleReport> {
    (from..to)
        .map(|k| {
            let p = position(k);
            cycle(lp, Some(sample(f64::from(k) * DT_S, p.x, p.y, p.z)))
        })
        .collect()
}

fn start_pose() -> Isometry3<f64> {
    Isometry3::from_parts(
        Translation3::new(0.6, 0.0, 0.5),
        UnitQuaternion::from_euler_angles(std::f64::consts::PI, 0.0, 0.0),
    )
}

fn x_of(pose: &Isometry3<f64>) -> f64 {
    pose.translation.vector.x
}

#[test]
fn start_up_waits_for_a_measured_follower_and_refuses_one_outside_the_box() {
    let mut lp = new_loop(LoopSettings::new(ControllerKind::Proposed), start_pose());
    lp.ports_mut().follower.measured = None;
    let r = cycle(&mut lp, Some(sample(0.0, 0.0, 0.0, 0.0)));
    assert_eq!(r.phase, Phase::WaitingForFollower);
    assert_eq!(r.fault, Some(LoopFault::FollowerNotMeasured));
    assert_eq!(r.reference_sent, None);
    assert_eq!(lp.ports().follower.references_sent, 0);
    assert_eq!(r.wrench_sent.force_n.norm(), 0.0);

    // The issue's default: a constant initial reference far from the flange. Outside the box
    // here: never started, never sent.
    lp.ports_mut().follower = FakeFollower::at(Isometry3::translation(2.4, 3.7, 4.0));
    let r = cycle(&mut lp, Some(sample(0.001, 0.0, 0.0, 0.0)));
    assert!(matches!(r.fault, Some(LoopFault::StartOutsideSafetyBox(v)) if v.axis == "x"));
    assert_eq!(lp.ports().follower.references_sent, 0);
    assert!(
        r.fault.unwrap().to_string().contains("not starting"),
        "{}",
        r.fault.unwrap()
    );

    // A measured pose inside: the first reference is that pose, exactly; the handle is inside
    // the EW, so the loop arms and the controller's anchoring step runs in the same cycle.
    let measured = Isometry3::translation(0.673, 0.0, 0.576);
    lp.ports_mut().follower = FakeFollower::at(measured);
    let r = cycle(&mut lp, Some(sample(0.002, 0.0, 0.0, 0.0)));
    assert_eq!(r.reference_sent, Some(measured));
    assert!(r.armed);
    assert_eq!(lp.phase(), Phase::Running);
    assert_eq!(r.translation_mode, Mode::Pose);
}

#[test]
fn arming_holds_with_zero_wrench_until_the_handle_is_inside_the_ew() {
    let mut lp = new_loop(LoopSettings::new(ControllerKind::Proposed), start_pose());
    // The handle starts 10 cm outside the cube (the issue's identity shoulder placement).
    let reports = run(&mut lp, 0, 200, |_| Vector3::new(0.15, 0.0, 0.0));
    for r in &reports {
        assert_ne!(r.phase, Phase::Running);
        assert_eq!(r.wrench_sent.force_n.norm(), 0.0);
        assert_eq!(r.wrench_sent.torque_n_m.norm(), 0.0);
        assert_eq!(r.reference_sent, Some(start_pose()));
        assert_eq!(r.translation_mode, Mode::Held);
    }
    // The operator brings the handle in over 100 ms: armed once inside, without a jump.
    let path = |k: u32| {
        let s = (f64::from(k - 200) / 100.0).min(1.0);
        Vector3::new(0.15 - 0.15 * s, 0.0, 0.0)
    };
    let reports = run(&mut lp, 200, 900, path);
    let armed: Vec<_> = reports.iter().filter(|r| r.armed).collect();
    assert_eq!(armed.len(), 1);
    assert!(armed[0].reference_sent == Some(start_pose()));
    assert_eq!(lp.phase(), Phase::Running);
    let last = reports.last().unwrap();
    assert_eq!(last.translation_mode, Mode::Pose);
    // The arming cycle's sample anchors: from there the reference moved as the handle (1:1).
    let anchor = path(u32::try_from(armed[0].cycle).unwrap());
    assert!(anchor.x <= 0.05, "{anchor}");
    let moved = last.reference_sent.unwrap().translation.vector - start_pose().translation.vector;
    assert!((moved - (path(899) - anchor)).norm() < 1e-9, "{moved}");
}

#[test]
fn the_explicit_arming_step_arms_outside_the_ew() {
    let mut settings = LoopSettings::new(ControllerKind::Proposed);
    settings.arming = Arming::Explicit;
    let mut lp = new_loop(settings, start_pose());
    let reports = run(&mut lp, 0, 50, |_| Vector3::zeros());
    assert!(
        reports.iter().all(|r| r.phase != Phase::Running),
        "inside, but not armed"
    );
    lp.arm();
    let reports = run(&mut lp, 50, 400, |_| Vector3::new(0.08, 0.0, 0.0));
    assert_eq!(reports.iter().filter(|r| r.armed).count(), 1);
    let last = reports.last().unwrap();
    assert_eq!(last.translation_mode, Mode::Velocity);
    assert!(last.wrench_sent.force_n.x < -2.9, "{:?}", last.wrench_sent);
}

/// The largest step between consecutive references (position m, angle rad).
fn largest_steps(references: &[Isometry3<f64>]) -> (f64, f64) {
    references.windows(2).fold((0.0, 0.0), |(dp, da), w| {
        let step = (w[1].translation.vector - w[0].translation.vector).norm();
        (dp.max(step), da.max(w[0].rotation.angle_to(&w[1].rotation)))
    })
}

fn handle_path() -> impl Strategy<Value = Vec<[f64; 3]>> {
    // Handle positions every 10 ms, anywhere within 20 cm of the device's centre (inside and
    // outside the EW), interpolated at 1 kHz by the test; some jumps.
    prop::collection::vec(prop::array::uniform3(-0.2..0.2_f64), 5..40)
}

fn interpolate(path: &[[f64; 3]], k: u32) -> Vector3<f64> {
    let knots = path.len() - 1;
    let u = f64::from(k) / 10.0;
    #[allow(clippy::cast_possible_truncation, clippy::cast_sign_loss)]
    let i = (u.floor() as usize).min(knots - 1);
    let s = (u - i as f64).min(1.0);
    let (a, b) = (Vector3::from(path[i]), Vector3::from(path[i + 1]));
    a + (b - a) * s
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 48, ..ProptestConfig::default() })]

    #[test]
    fn start_up_from_any_measured_pose_never_commands_a_jump(
        position in prop::array::uniform3(0.0..1.0_f64),
        angles in prop::array::uniform3(-3.1..3.1_f64),
        path in handle_path(),
    ) {
        let settings = LoopSettings::new(ControllerKind::Proposed);
        let b = settings.safety_box;
        let p = b.min_in_base_m + (b.max_in_base_m - b.min_in_base_m).component_mul(&Vector3::from(position));
        let measured = Isometry3::from_parts(
            Translation3::from(p.coords),
            UnitQuaternion::from_euler_angles(angles[0], angles[1], angles[2]),
        );
        let mut lp = new_loop(settings, measured);
        let cycles = u32::try_from((path.len() - 1) * 10).unwrap();
        // The handle starts at the path's first point, possibly outside the EW.
        let reports = run(&mut lp, 0, cycles, |k| interpolate(&path, k));
        let sent: Vec<Isometry3<f64>> = reports.iter().filter_map(|r| r.reference_sent).collect();
        // The first reference is the measured pose (to rounding: the controller's first step
        // renormalises the quaternion).
        prop_assert!((sent[0].translation.vector - measured.translation.vector).norm() < 1e-12, "{:?}", sent[0]);
        prop_assert!(sent[0].rotation.angle_to(&measured.rotation) < 1e-9, "{:?}", sent[0]);
        let limits = settings.controller.limits;
        let (dp, da) = largest_steps(&sent);
        let v_max = limits.max_linear_velocity_m_per_s.unwrap();
        let w_max = limits.max_angular_velocity_rad_per_s.unwrap();
        prop_assert!(dp <= v_max * DT_S * (1.0 + 1e-9) + 1e-12, "step {dp} m");
        prop_assert!(da <= w_max * DT_S * (1.0 + 1e-6) + 1e-9, "step {da} rad");
    }

    #[test]
    fn the_reference_never_leaves_the_safety_box_whatever_the_handle_does(
        path in handle_path(),
        thesis in any::<bool>(),
        nan_at in prop::option::of(0..200_u32),
    ) {
        // The thesis's controller has no speed limit: the box alone keeps the reference in.
        let kind = if thesis { ControllerKind::ProposedThesis } else { ControllerKind::Proposed };
        let mut settings = LoopSettings::new(kind);
        let c = start_pose().translation.vector;
        settings.safety_box = SafetyBox::new(
            Point3::from(c - Vector3::new(0.03, 0.02, 0.01)),
            Point3::from(c + Vector3::new(0.01, 0.02, 0.03)),
        );
        settings.arming = Arming::Explicit;
        let mut lp = new_loop(settings, start_pose());
        lp.arm();
        let cycles = u32::try_from((path.len() - 1) * 10).unwrap();
        let mut reached = false;
        for k in 0..cycles {
            let p = interpolate(&path, k);
            let x = if nan_at == Some(k) { f64::NAN } else { p.x };
            let r = cycle(&mut lp, Some(sample(f64::from(k) * DT_S, x, p.y, p.z)));
            let sent = r.reference_sent.unwrap();
            prop_assert!(settings.safety_box.contains(&Point3::from(sent.translation.vector)), "cycle {k}: {sent:?}");
            if let Some(command) = r.command {
                let raw = Point3::from(command.follower_reference.translation.vector);
                if !settings.safety_box.contains(&raw) {
                    reached = true;
                    prop_assert!(matches!(r.fault, Some(LoopFault::SafetyBox(_))), "{:?}", r.fault);
                    prop_assert_eq!(r.wrench_sent.force_n.norm(), 0.0);
                }
            }
        }
        let _ = reached;
    }
}

#[test]
fn pushing_against_the_box_is_reported_and_coming_back_does_not_jump() {
    let mut settings = LoopSettings::new(ControllerKind::Proposed);
    let c = start_pose().translation.vector;
    settings.safety_box = SafetyBox::new(
        Point3::from(c - Vector3::repeat(0.1)),
        Point3::from(c + Vector3::new(0.01, 0.1, 0.1)),
    );
    let mut lp = new_loop(settings, start_pose());
    run(&mut lp, 0, 20, |_| Vector3::zeros());
    assert_eq!(lp.phase(), Phase::Running);
    // 8 cm along +x in 80 ms, then held there 1 s (3 cm outside the cube: velocity mode).
    let out = run(&mut lp, 20, 1100, |k| {
        Vector3::new((f64::from(k - 20) * 1e-3).min(0.08), 0.0, 0.0)
    });
    let first_fault = out
        .iter()
        .position(|r| matches!(r.fault, Some(LoopFault::SafetyBox(_))))
        .unwrap();
    assert!(out[first_fault].fault_changed);
    let text = out[first_fault].fault.unwrap().to_string();
    assert!(
        text.starts_with("reference reached the safety box (x = "),
        "{text}"
    );
    let held = lp.last_reference_sent();
    assert!(
        x_of(&held) <= c.x + 0.01 && x_of(&held) > c.x + 0.009,
        "{held:?}"
    );
    // Back to the centre: the reference moves by the handle's increments, from where it was.
    let back = run(&mut lp, 1100, 1500, |k| {
        Vector3::new((0.08 - f64::from(k - 1100) * 1e-3).max(0.0), 0.0, 0.0)
    });
    let sent: Vec<_> = back.iter().filter_map(|r| r.reference_sent).collect();
    let (dp, _) = largest_steps(&sent);
    assert!(dp <= 0.25e-3 * (1.0 + 1e-9), "{dp}");
    assert!(back.last().unwrap().fault.is_none());
}

/// A 10 Hz leader: its sample changes every 100 cycles; a 1 cm ramp from 0.5 s to 1.5 s.
fn ten_hz(k: u32) -> LeaderSample {
    let t = f64::from(k / 100) * 0.1;
    let x = ((t - 0.5) / 1.0).clamp(0.0, 1.0) * 0.01;
    sample(t, x, 0.0, 0.0)
}

#[test]
fn a_10_hz_leader_moves_the_reference_by_the_commanded_amount() {
    let mut lp = new_loop(LoopSettings::new(ControllerKind::Proposed), start_pose());
    let reports: Vec<_> = (0..2500).map(|k| cycle(&mut lp, Some(ten_hz(k)))).collect();
    let moved = x_of(&lp.last_reference_sent()) - x_of(&start_pose());
    // Pose mode is 1:1: the handle moved 1 cm, so must the reference.
    assert!((moved - 0.01).abs() < 1e-9, "moved {moved} m");
    let last = reports.last().unwrap();
    assert!((last.leader_interval_s.unwrap() - 0.1).abs() < 1e-9);
    assert!(
        (last.stale_after_s - 0.25).abs() < 1e-9,
        "{}",
        last.stale_after_s
    );
    let faults: Vec<_> = reports
        .iter()
        .filter(|r| r.fault.is_some())
        .map(|r| (r.cycle, r.fault))
        .take(5)
        .collect();
    assert!(
        reports.iter().skip(200).all(|r| r.fault.is_none()),
        "{faults:?}"
    );
}

#[test]
fn a_leader_too_slow_for_the_stale_ceiling_is_reported_not_silently_frozen() {
    // The old fixed 20 ms watchdog: the 10 Hz leader's motion cannot be followed.
    let mut settings = LoopSettings::new(ControllerKind::Proposed);
    settings.stale = StaleSettings {
        intervals: 2.5,
        min_stale_after_s: 0.02,
        max_stale_after_s: 0.02,
    };
    settings.arming = Arming::Explicit;
    let mut lp = new_loop(settings, start_pose());
    lp.arm();
    let reports: Vec<_> = (0..2500).map(|k| cycle(&mut lp, Some(ten_hz(k)))).collect();
    let moved = x_of(&lp.last_reference_sent()) - x_of(&start_pose());
    let slow: Vec<_> = reports
        .iter()
        .filter(|r| matches!(r.fault, Some(LoopFault::LeaderTooSlow { .. })))
        .collect();
    if (moved - 0.01).abs() > 1e-9 {
        assert!(!slow.is_empty(), "moved {moved} m of 1 cm without a fault");
    }
    assert!(slow.len() > 2000, "{} of 2500 cycles reported", slow.len());
    let text = slow[0].fault.unwrap().to_string();
    assert!(
        text.starts_with("the leader sends every 100.0 ms, too slow"),
        "{text}"
    );
    assert_eq!(
        reports
            .iter()
            .filter(|r| r.fault_changed && matches!(r.fault, Some(LoopFault::LeaderTooSlow { .. })))
            .count(),
        1,
        "said once"
    );
}

#[test]
fn a_stalled_leader_holds_within_one_stale_period() {
    let settings = LoopSettings::new(ControllerKind::Proposed);
    let mut lp = new_loop(settings, start_pose());
    run(&mut lp, 0, 20, |_| Vector3::zeros());
    assert_eq!(lp.phase(), Phase::Running);
    // Out of the cube to 3 cm past its face, held there: velocity mode, the reference moves.
    let moving = run(&mut lp, 20, 800, |k| {
        Vector3::new((f64::from(k - 20) * 1e-3).min(0.08), 0.0, 0.0)
    });
    let last = moving.last().unwrap();
    assert_eq!(last.translation_mode, Mode::Velocity);
    let stale_s = last.stale_after_s;
    assert!(
        (stale_s - 0.02).abs() < 1e-12,
        "1 kHz leader: the floor, {stale_s}"
    );
    // The leader stalls: the same sample (stamp) from cycle 800 on.
    let frozen = sample(0.799, 0.08, 0.0, 0.0);
    let at_stall = lp.last_reference_sent();
    let stalled: Vec<_> = (0..100).map(|_| cycle(&mut lp, Some(frozen))).collect();
    let first_hold = stalled.iter().position(|r| r.fault.is_some()).unwrap();
    #[allow(clippy::cast_possible_truncation, clippy::cast_sign_loss)]
    let window = (stale_s / DT_S).ceil() as usize;
    assert!(
        first_hold <= window + 1,
        "held after {first_hold} cycles, stale period {window}"
    );
    assert!(matches!(
        stalled[first_hold].fault,
        Some(LoopFault::Controller(Fault::Stale { .. }))
    ));
    assert!(stalled[first_hold].fault_changed);
    // Held: the wrench is zero, and the reference brakes to rest within the acceleration
    // limit (2.5 m/s²) from the speed it had, then stays.
    let limits = LoopSettings::new(ControllerKind::Proposed)
        .controller
        .limits;
    let (v_max, a_max) = (
        limits.max_linear_velocity_m_per_s.unwrap(),
        limits.max_linear_acceleration_m_per_s2.unwrap(),
    );
    let v = last
        .command
        .unwrap()
        .diagnostics
        .reference_velocity_m_per_s
        .norm();
    assert!(
        v > 0.01 && v <= v_max,
        "moving at {v} m/s when the leader stalled"
    );
    #[allow(clippy::cast_possible_truncation, clippy::cast_sign_loss)]
    let braking = (v / a_max / DT_S).ceil() as usize + 1;
    let at_hold = stalled[first_hold].reference_sent.unwrap();
    let rest = stalled[first_hold + braking].reference_sent.unwrap();
    for r in &stalled[first_hold..] {
        assert_eq!(r.wrench_sent.force_n.norm(), 0.0);
        assert!(r.fault.is_some());
    }
    for r in &stalled[first_hold + braking..] {
        assert_eq!(r.reference_sent, Some(rest));
    }
    let braked = (rest.translation.vector - at_hold.translation.vector).norm();
    assert!(braked <= v * v / (2.0 * a_max) + v * DT_S, "{braked} m");
    // Within the stale period the follower moved at most at its speed limit.
    let drift = (at_hold.translation.vector - at_stall.translation.vector).norm();
    assert!(drift <= v_max * (window + 1) as f64 * DT_S, "{drift}");
}

#[test]
fn a_parameter_change_is_applied_or_refused_with_a_reason() {
    let mut lp = new_loop(LoopSettings::new(ControllerKind::Proposed), start_pose());
    run(&mut lp, 0, 20, |_| Vector3::zeros());
    let outside = |k: u32| Vector3::new((f64::from(k - 20) * 1e-3).min(0.07), 0.0, 0.0);
    let r = run(&mut lp, 20, 600, outside).pop().unwrap();
    let gain = |r: &CycleReport| {
        let c = r.command.unwrap();
        c.diagnostics.commanded_velocity_m_per_s.norm() / c.leader_wrench.force_n.norm()
    };
    assert!((gain(&r) - 0.02).abs() < 1e-9, "{}", gain(&r));

    // Applied: twice the velocity gain, from the next cycle on.
    let mut faster = lp.settings().controller;
    faster.velocity_scale_m_per_s_per_n = 0.04;
    lp.request_change(ParameterChange::Controller(faster))
        .unwrap();
    let r = run(&mut lp, 600, 601, outside).pop().unwrap();
    assert!((gain(&r) - 0.04).abs() < 1e-9, "{}", gain(&r));
    assert_eq!(lp.settings().controller.velocity_scale_m_per_s_per_n, 0.04);

    // Refused, each with its reason, and nothing changed.
    let refused = |lp: &mut Loop, change| lp.request_change(change).unwrap_err().to_string();
    let mut bad = faster;
    bad.velocity_scale_m_per_s_per_n = -1.0;
    assert_eq!(
        refused(&mut lp, ParameterChange::Controller(bad)),
        "change of `controller` refused: setting `velocity_scale_m_per_s_per_n` is -1, allowed a finite number >= 0"
    );
    let mut other_law = faster;
    other_law.rotation_law = RotationLaw::ThesisEuler;
    assert!(
        refused(&mut lp, ParameterChange::Controller(other_law))
            .contains("`rotation_law` cannot change while the controller runs")
    );
    assert!(
        refused(
            &mut lp,
            ParameterChange::ControllerKind(ControllerKind::Clutch)
        )
        .ends_with("build a new loop")
    );
    let elsewhere = SafetyBox::new(Point3::new(0.0, 0.0, 0.0), Point3::new(0.3, 0.3, 0.3));
    assert!(
        refused(&mut lp, ParameterChange::SafetyBox(elsewhere)).starts_with(
            "change of `safety_box` refused: the current reference is outside the new box (x = "
        )
    );
    let too_short = StaleSettings {
        min_stale_after_s: 1e-4,
        ..StaleSettings::default()
    };
    assert!(
        refused(&mut lp, ParameterChange::Stale(too_short))
            .contains("shorter than the control period")
    );
    assert_eq!(lp.settings().controller, faster);
    assert_eq!(lp.settings().stale, StaleSettings::default());
    let r = run(&mut lp, 601, 602, outside).pop().unwrap();
    assert!((gain(&r) - 0.04).abs() < 1e-9);

    // A box that contains the reference is applied, and enforced at once.
    let x = x_of(&lp.last_reference_sent());
    let tight = SafetyBox::new(Point3::new(0.2, -0.6, 0.1), Point3::new(x + 1e-4, 0.6, 1.1));
    lp.request_change(ParameterChange::SafetyBox(tight))
        .unwrap();
    let out = run(&mut lp, 602, 700, outside);
    assert!(
        out.iter()
            .any(|r| matches!(r.fault, Some(LoopFault::SafetyBox(_))))
    );
    assert!(x_of(&lp.last_reference_sent()) <= x + 1e-4);
}

#[test]
fn paced_cycles_keep_their_deadlines_and_count_overruns() {
    let mut lp = new_loop(LoopSettings::new(ControllerKind::Proposed), start_pose());
    lp.ports_mut().leader.sample = Some(sample(0.0, 0.0, 0.0, 0.0));
    let mut starts = Vec::new();
    lp.run_paced(|lp, r| {
        starts.push(lp.ports().clock.now_ns);
        if r.cycle == 50 {
            // This cycle ran 3.5 periods long.
            lp.ports_mut().clock.advance_ns(3_500_000);
        }
        if r.cycle == 99 {
            ControlFlow::Break(())
        } else {
            ControlFlow::Continue(())
        }
    });
    assert_eq!(starts.len(), 100);
    // Each cycle ran at its deadline, k periods after the start, until the long one.
    for (k, t) in starts.iter().take(50).enumerate() {
        assert_eq!(*t, (k as u64 + 1) * DT_NS);
    }
    // The cycle due at 52 ms ran at 54.5 ms; the deadlines of 53 and 54 ms were skipped.
    assert_eq!(lp.timing().overruns, 2);
    assert_eq!(starts[51], 54_500_000);
    assert_eq!(starts[52], 55_000_000);
    assert_eq!(lp.timing().step_time.count(), 100);
    let rate = lp.timing().period.rate_hz().unwrap();
    assert!(rate < 1000.0 && rate > 900.0, "{rate}");
}

#[test]
fn building_the_ew_reports_its_start_and_its_time() {
    let (vertices, triangles) = shapes::axis_aligned_box(
        Point3::new(-0.05, -0.05, -0.05),
        Point3::new(0.05, 0.05, 0.05),
    );
    let file = EwFile {
        metadata: EwMetadata {
            builder: "teleop-runtime tests".to_owned(),
            created_by: "runtime.rs".to_owned(),
            resolution_m: 0.01,
            profile: serde_json::Value::Null,
            fidelity: None,
        },
        vertices,
        triangles,
    };
    let mut events = Vec::new();
    let clock = FakeClock::at(7);
    let ew = build_workspace(&file, Acceleration::BvhAndSurfaceGrid, &clock, &mut |e| {
        events.push(e);
    })
    .expect("a closed box");
    assert_eq!(ew.triangles().len(), 12);
    assert_eq!(
        events,
        [
            StartupProgress::Started {
                step: "ew query structure (bvh and surface grid)",
                size: 12
            },
            StartupProgress::Finished {
                step: "ew query structure (bvh and surface grid)",
                elapsed_s: 0.0
            }
        ]
    );
    assert_eq!(
        events[1].to_string(),
        "ew query structure (bvh and surface grid): done in 0.00 s"
    );
    let mut open = file;
    open.triangles.pop();
    let mut events = Vec::new();
    assert!(build_workspace(&open, Acceleration::Bvh, &clock, &mut |e| events.push(e)).is_err());
    assert_eq!(events.len(), 1, "started, never finished: {events:?}");
}

#[test]
fn the_reference_never_turns_beyond_the_orientation_limit() {
    let mut settings = LoopSettings::new(ControllerKind::Proposed);
    settings.orientation_limit = Some(OrientationLimit {
        nominal: None,
        max_angle_rad: 20_f64.to_radians(),
    });
    let mut lp = new_loop(settings, start_pose());
    // The handle turns 30 degrees in yaw over 0.3 s and holds there, 15 degrees past the
    // rotational box: velocity mode turns the reference on and on.
    let mut reached = None;
    for k in 0..3000_u32 {
        let yaw = (f64::from(k) / 300.0).min(1.0) * 30_f64.to_radians();
        let mut s = sample(f64::from(k) * DT_S, 0.0, 0.0, 0.0);
        s.rotation = UnitQuaternion::from_euler_angles(0.0, 0.0, yaw);
        let r = cycle(&mut lp, Some(s));
        let sent = r.reference_sent.unwrap();
        let angle = start_pose().rotation.angle_to(&sent.rotation);
        assert!(
            angle <= 20_f64.to_radians() + 1e-12,
            "cycle {k}: {} deg",
            angle.to_degrees()
        );
        if reached.is_none() && matches!(r.fault, Some(LoopFault::OrientationLimit { .. })) {
            reached = Some((k, r.fault.unwrap()));
        }
    }
    let (k, fault) = reached.expect("the limit was reached");
    assert!(k > 300, "{k}");
    assert!(
        fault
            .to_string()
            .starts_with("reference orientation reached the limit ("),
        "{fault}"
    );
    // The reference ends at the limit, not short of it.
    let angle = start_pose()
        .rotation
        .angle_to(&lp.last_reference_sent().rotation);
    assert!(angle > 19.9_f64.to_radians(), "{}", angle.to_degrees());
}

#[test]
fn the_body_tracker_moves_the_ew_with_the_shoulder() {
    // Appendix E: the handle at the device's centre is inside the cube, and 6 cm outside its
    // +x face once the shoulder (the cube's centre) is 11 cm along -x.
    let mut lp = new_loop(LoopSettings::new(ControllerKind::Proposed), start_pose());
    let r = run(&mut lp, 0, 100, |_| Vector3::zeros()).pop().unwrap();
    assert_eq!(r.translation_mode, Mode::Pose);
    lp.ports_mut().body.device_from_shoulder = Some(Isometry3::translation(-0.11, 0.0, 0.0));
    let r = run(&mut lp, 100, 300, |_| Vector3::zeros()).pop().unwrap();
    assert_eq!(r.translation_mode, Mode::Velocity);
    assert!(
        (r.wrench_sent.force_n.x + 6.0).abs() < 1e-6,
        "{:?}",
        r.wrench_sent
    );
    // A non-finite estimate is ignored: the last one stays.
    lp.ports_mut().body.device_from_shoulder = Some(Isometry3::translation(f64::NAN, 0.0, 0.0));
    let r = run(&mut lp, 300, 301, |_| Vector3::zeros()).pop().unwrap();
    assert_eq!(r.translation_mode, Mode::Velocity);
    assert!(r.fault.is_none());
}

#[test]
fn the_idle_time_warm_up_changes_no_output() {
    let mut plain_settings = LoopSettings::new(ControllerKind::Proposed);
    plain_settings.idle = IdleWork::Nothing;
    let mut plain = new_loop(plain_settings, start_pose());
    let mut warmed = new_loop(LoopSettings::new(ControllerKind::Proposed), start_pose());
    let path = |k: u32| {
        Vector3::new(
            0.09 * (f64::from(k) * 0.004).sin(),
            0.02 * (f64::from(k) * 0.003).cos(),
            0.0,
        )
    };
    let a = run(&mut plain, 0, 3000, path);
    let b = run(&mut warmed, 0, 3000, path);
    assert!(a.iter().any(|r| r.translation_mode == Mode::Velocity));
    for (x, y) in a.iter().zip(&b) {
        assert_eq!(x, y, "cycle {}", x.cycle);
    }
}

#[cfg(feature = "serde")]
#[test]
fn the_supervisor_settings_read_from_json() {
    let b: SafetyBox = serde_json::from_str(
        r#"{"min_in_base_m": [0.2, -0.6, 0.1], "max_in_base_m": [0.9, 0.6, 1.1]}"#,
    )
    .expect("a box");
    assert_eq!(b, SafetyBox::iiwa14_front_cell());
    let s: StaleSettings = serde_json::from_str(r#"{"max_stale_after_s": 0.5}"#).expect("stale");
    assert_eq!(
        s,
        StaleSettings {
            max_stale_after_s: 0.5,
            ..StaleSettings::default()
        }
    );
    assert!(serde_json::from_str::<StaleSettings>(r#"{"stale_s": 1}"#).is_err());
}

#[test]
fn step_with_dt_integrates_the_given_time_step() {
    // The handle held 3 cm past the cube's +x face (velocity mode) for 0.4 s of controller time:
    // 400 steps of 1 ms, or 200 steps of 2 ms with `step_with_dt`, travel the same; 200 plain
    // steps (1 ms each) travel about half as far.
    let handle = |k: u32| if k < 10 { 0.0 } else { 0.08 };
    let travel = |steps: u32, dt_ms: u32, with_dt: bool| {
        let mut lp = new_loop(LoopSettings::new(ControllerKind::Proposed), start_pose());
        for k in 0..steps {
            let t_s = f64::from(k * dt_ms) * 1e-3;
            lp.ports_mut().leader.sample = Some(sample(t_s, handle(k), 0.0, 0.0));
            if with_dt {
                lp.step_with_dt(f64::from(dt_ms) * 1e-3);
            } else {
                lp.step();
            }
            lp.ports_mut().clock.advance_ns(u64::from(dt_ms) * DT_NS);
        }
        x_of(&lp.last_reference_sent()) - x_of(&start_pose())
    };
    let fine = travel(400, 1, false);
    let coarse = travel(200, 2, true);
    let plain = travel(200, 2, false);
    assert!(fine > 0.02, "velocity mode travelled only {fine} m");
    assert!((fine - coarse).abs() < 0.05 * fine, "{fine} vs {coarse}");
    assert!(coarse > 1.8 * plain, "{coarse} vs {plain}");
    // A time step that is not finite and positive is the nominal period.
    let mut a = new_loop(LoopSettings::new(ControllerKind::Proposed), start_pose());
    let mut b = new_loop(LoopSettings::new(ControllerKind::Proposed), start_pose());
    for k in 0..100 {
        let s = Some(sample(f64::from(k) * DT_S, handle(k), 0.0, 0.0));
        a.ports_mut().leader.sample = s;
        b.ports_mut().leader.sample = s;
        let (ra, rb) = (a.step(), b.step_with_dt(f64::NAN));
        assert_eq!(ra.reference_sent, rb.reference_sent, "cycle {k}");
        a.ports_mut().clock.advance_ns(DT_NS);
        b.ports_mut().clock.advance_ns(DT_NS);
    }
}
