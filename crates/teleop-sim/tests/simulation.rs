//! The thesis's qualitative results, asserted from the simulation (never from fixed numbers):
//! the proposed controller keeps RULA at 1 in every interaction period and needs no clutch,
//! the conventional one scores at least 3 there, targets beyond the leader's reach are reached
//! by reindexing or clutching but not 1:1, and the EW moves with the shoulder when the operator
//! leans forward (Appendix E). A coarse EW (1 cm grid) keeps the tests fast.

use std::sync::OnceLock;

use ew_builder::ExactSet;
use modal_controller::Mode;
use nalgebra::Point3;
use teleop_sim::operator::{ArmModel, ArmSettings};
use teleop_sim::record::OperatorPhase;
use teleop_sim::scenario::Scenario;
use teleop_sim::sim::{COMPARED, ControllerKind, OperatorEw, Run, run};

fn operator() -> &'static OperatorEw {
    static EW: OnceLock<OperatorEw> = OnceLock::new();
    EW.get_or_init(|| OperatorEw::build_coarse(0.01).expect("coarse EW builds"))
}

fn thesis_run(kind: ControllerKind) -> &'static Run {
    static RUNS: OnceLock<[Run; 3]> = OnceLock::new();
    let runs = RUNS.get_or_init(|| {
        let s = Scenario::builtin("thesis_task").expect("shipped scenario parses");
        COMPARED.map(|k| run(&s, operator(), k).expect("thesis task runs"))
    });
    &runs[COMPARED
        .iter()
        .position(|k| *k == kind)
        .expect("a known controller")]
}

#[test]
fn proposed_controller_keeps_rula_1_in_every_interaction_period() {
    let r = thesis_run(ControllerKind::Proposed);
    assert!(r.summary.completed, "{:?}", r.outcomes);
    let interaction_steps = r.outcomes.iter().filter(|o| o.reached_s.is_some()).count();
    assert_eq!(
        r.summary.periods.len(),
        interaction_steps,
        "{:?}",
        r.summary.periods
    );
    assert!(r.summary.periods.len() >= 3);
    for p in &r.summary.periods {
        assert_eq!((p.rula.min, p.rula.max), (1, 1), "period {p:?}");
    }
    // Reindexing happened, and only through the physics: velocity mode while the operator pushes.
    assert!(r.summary.reindexing_s > 1.0, "{}", r.summary.reindexing_s);
    assert!(r.records.iter().any(|c| c.rotation_mode == Mode::Velocity));
    assert!(
        r.records
            .iter()
            .any(|c| c.translation_mode == Mode::Velocity)
    );
    // Outside the interaction periods the arm leaves RULA 1 at some point (it pushes outside the EW).
    assert!(r.summary.whole_task.max > 1);
}

#[test]
fn proposed_controller_completes_without_clutching() {
    let r = thesis_run(ControllerKind::Proposed);
    assert!(r.summary.completed);
    assert_eq!(r.summary.clutch_presses, 0);
    assert!(r.records.iter().all(|c| !c.clutch_pressed));
    assert!(
        r.records
            .iter()
            .all(|c| c.translation_mode != Mode::Clutched)
    );
}

#[test]
fn conventional_controller_scores_at_least_3_in_every_interaction_period() {
    let r = thesis_run(ControllerKind::Conventional);
    assert!(
        r.summary.completed,
        "targets lie within the leader's reach: {:?}",
        r.outcomes
    );
    assert!(r.summary.periods.len() >= 3);
    for p in &r.summary.periods {
        assert!(p.rula.min >= 3, "period {p:?}");
    }
    assert!(r.records.iter().all(|c| c.translation_mode == Mode::Pose));
    // The proposed controller is better where it matters.
    let proposed = thesis_run(ControllerKind::Proposed);
    assert!(proposed.summary.interaction.mean < r.summary.interaction.mean);
}

/// The thesis's conventional RULA (section III-C): 4 at target A (arm extended out to the
/// side), 5 with the rotation to A's frame (the wrist turned), 4 at B (the arm moved toward
/// the midline), read from the run's per-cycle records of each interaction period, with the
/// components that make each score; and the proposed controller at RULA 1 in the same periods.
#[test]
fn conventional_rula_goes_4_then_5_then_4_as_in_the_thesis_while_proposed_stays_1() {
    let r = thesis_run(ControllerKind::Conventional);
    assert!(r.summary.completed, "{:?}", r.outcomes);
    // Steps: 0 pause, 1 translate to A, 2 rotate to A's frame, 3 translate to B.
    fn period(run: &Run, step: usize) -> Vec<&teleop_sim::record::CycleRecord> {
        run.records
            .iter()
            .filter(|c| c.interaction && c.step == step)
            .collect()
    }
    for (step, want, upper, lower, wrist) in [(1, 4, 4, 3, 1), (2, 5, 4, 3, 3), (3, 4, 3, 2, 3)] {
        let cycles = period(r, step);
        assert!(cycles.len() > 1000, "step {step}: {} cycles", cycles.len());
        // The score most cycles of the period have, and its components.
        let mut counts = [0usize; 10];
        for c in &cycles {
            counts[usize::from(c.rula)] += 1;
        }
        let (score, n) = counts
            .iter()
            .enumerate()
            .max_by_key(|(_, n)| **n)
            .expect("ten scores");
        assert_eq!(score, want, "step {step}: {counts:?}");
        assert!(n * 10 >= cycles.len() * 9, "step {step}: {counts:?}");
        let typical = cycles
            .iter()
            .find(|c| usize::from(c.rula) == want)
            .expect("a cycle of the period's score");
        assert_eq!(
            (
                typical.rula_upper_arm,
                typical.rula_lower_arm,
                typical.rula_wrist
            ),
            (upper, lower, wrist),
            "step {step}"
        );
    }
    let proposed = thesis_run(ControllerKind::Proposed);
    for step in 1..=3 {
        let cycles = period(proposed, step);
        assert!(cycles.len() > 1000, "step {step}");
        assert!(cycles.iter().all(|c| c.rula == 1), "step {step}");
    }
}

/// The clutch baseline's operator is trained: it re-centres (clutch pressed, hand moved, clutch
/// released) so that every interaction is done from a comfortable posture, and ratchets the
/// handle's yaw within the device's range. In the thesis task that takes clutch presses (the
/// earlier operator clutched only at the device's edge and never did here: its log equalled the
/// conventional one); in both scenarios every interaction cycle scores arm-only RULA 1, with
/// the clutch released.
#[test]
fn the_clutch_baseline_recentres_before_every_interaction() {
    let device = teleop_sim::device::DeviceSettings::default();
    for (name, r) in [
        ("thesis_task", thesis_run(ControllerKind::Clutch)),
        ("beyond_reach", beyond_reach_run(ControllerKind::Clutch)),
    ] {
        assert!(r.summary.completed, "{name}: {:?}", r.outcomes);
        assert!(r.summary.clutch_presses >= 2, "{name}: {:?}", r.summary);
        let interaction: Vec<_> = r.records.iter().filter(|c| c.interaction).collect();
        assert!(interaction.len() > 1000, "{name}");
        for c in &interaction {
            assert_eq!(c.rula, 1, "{name} at {} s", c.time_s);
            assert!(!c.clutch_pressed, "{name} at {} s", c.time_s);
        }
        // The rotation (step 2) is done in clutch strokes within the handle's yaw range.
        assert!(
            r.records.iter().any(|c| c.step == 2 && c.clutch_pressed),
            "{name}: no clutch stroke in the rotation"
        );
        for c in &r.records {
            assert!(c.leader_yaw_rad >= device.rotation_lower_rad.z - 1e-9);
            assert!(c.leader_yaw_rad <= device.rotation_upper_rad.z + 1e-9);
        }
    }
}

fn beyond_reach_run(kind: ControllerKind) -> &'static Run {
    static RUNS: OnceLock<[Run; 3]> = OnceLock::new();
    let runs = RUNS.get_or_init(|| {
        let s = Scenario::builtin("beyond_reach").expect("shipped scenario parses");
        COMPARED.map(|k| run(&s, operator(), k).expect("beyond-reach task runs"))
    });
    &runs[COMPARED
        .iter()
        .position(|k| *k == kind)
        .expect("a known controller")]
}

#[test]
fn beyond_reach_proposed_reindexes_conventional_cannot_clutch_clutches() {
    let proposed = beyond_reach_run(ControllerKind::Proposed);
    // The scenario's default operator is the perceptual one (the run named `proposed`).
    assert_eq!(proposed.label, "proposed");
    assert!(proposed.summary.completed, "{:?}", proposed.outcomes);
    assert_eq!(proposed.summary.clutch_presses, 0);
    let interaction_steps = proposed
        .outcomes
        .iter()
        .filter(|o| o.reached_s.is_some())
        .count();
    assert_eq!(proposed.summary.periods.len(), interaction_steps);
    // RULA 1 in every interaction cycle, from the records, and reindexing by velocity mode.
    let interaction: Vec<_> = proposed.records.iter().filter(|c| c.interaction).collect();
    assert!(interaction.len() > 3000, "{}", interaction.len());
    assert!(interaction.iter().all(|c| c.rula == 1));
    assert!(
        proposed
            .records
            .iter()
            .any(|c| c.translation_mode == Mode::Velocity)
    );
    let conventional = beyond_reach_run(ControllerKind::Conventional);
    assert!(!conventional.summary.completed);
    // The first target is never reached 1:1: the handle sits on the device's stop.
    assert!(!conventional.outcomes[1].reached);
    let clutch = beyond_reach_run(ControllerKind::Clutch);
    assert!(clutch.summary.completed, "{:?}", clutch.outcomes);
    assert!(
        clutch.summary.clutch_presses >= 2,
        "{}",
        clutch.summary.clutch_presses
    );
}

#[test]
fn the_work_cell_never_acts_in_the_shipped_tasks() {
    // The default work cell (the start and the targets grown by 0.15 m) holds every reference
    // of the thesis task's and beyond_reach's runs, so the supervisor never held one and the
    // runs are those of a loop without the box.
    for (scenario, runs) in [
        ("thesis_task", COMPARED.map(thesis_run)),
        ("beyond_reach", COMPARED.map(beyond_reach_run)),
    ] {
        let s = Scenario::builtin(scenario).unwrap();
        let (mut lo, mut hi) = (Point3::origin(), Point3::origin());
        for step in &s.steps {
            if let teleop_sim::policy::TaskStep::Translate { target_m, .. } = step {
                lo = lo.inf(target_m);
                hi = hi.sup(target_m);
            }
        }
        for r in runs {
            assert_eq!(r.safety_box_holds, 0, "{scenario} {}", r.label);
            for c in &r.records {
                let p = Point3::new(c.reference_x_m, c.reference_y_m, c.reference_z_m);
                let beyond = (lo - p).sup(&(p - hi)).max();
                assert!(
                    beyond < 0.15,
                    "{scenario} {} at {} s: {beyond} m beyond the task's box",
                    r.label,
                    c.time_s
                );
            }
        }
    }
}

#[test]
fn the_scripted_operator_completes_beyond_reach_on_the_cylinder() {
    // Its push used to turn around once the follower passed the first target (the error's
    // vertical part re-read the direction before the overshoot along it was seen), and the
    // fallback push along the EW's outward normal drove the follower away without end.
    let text = teleop_sim::scenario::BEYOND_REACH_TOML.replace(
        "[simulation]",
        "[operator]\nmodel = \"scripted\"\n\n[simulation]",
    );
    let s = Scenario::from_toml_str(&text, "scripted.toml".as_ref()).expect("parses");
    let r = run(&s, operator(), ControllerKind::Proposed).expect("runs");
    assert_eq!(r.label, "proposed-scripted");
    assert!(r.summary.completed, "{:?}", r.outcomes);
    assert_eq!(r.summary.interaction.max, 1, "{:?}", r.summary);
    assert_eq!(r.safety_box_holds, 0);
    // Every push moves the follower toward its target: never more than 0.1 m past the box of
    // the start and the targets, (0, 0, 0) to (0.25, 0.25, 0) m.
    for c in &r.records {
        let p = Point3::new(c.reference_x_m, c.reference_y_m, c.reference_z_m);
        let beyond = (Point3::origin() - p)
            .sup(&(p - Point3::new(0.25, 0.25, 0.0)))
            .max();
        assert!(beyond < 0.1, "{beyond} m at {} s", c.time_s);
    }
}

#[test]
fn leaning_forward_moves_the_ew_with_the_shoulder() {
    let s = Scenario::builtin("leaning_forward").unwrap();
    let r = run(&s, operator(), ControllerKind::Proposed).unwrap();
    assert!(r.summary.completed);
    let holds: Vec<_> = r.summary.periods.iter().collect();
    assert_eq!(holds.len(), 2, "{holds:?}");
    let at = |t: f64| r.records.iter().find(|c| c.time_s >= t).unwrap();
    let before = at(holds[0].end_s - 0.2);
    let after = at(holds[1].end_s - 0.2);
    // The hand is (nearly) where it was.
    let moved = ((after.leader_x_m - before.leader_x_m).powi(2)
        + (after.leader_y_m - before.leader_y_m).powi(2)
        + (after.leader_z_m - before.leader_z_m).powi(2))
    .sqrt();
    assert!(moved < 0.01, "hand moved {moved} m");
    // Upright it lies outside the EW (guidance felt, arm above RULA 1); leaning, inside.
    let error = |c: &teleop_sim::record::CycleRecord| {
        (c.ew_error_x_m.powi(2) + c.ew_error_y_m.powi(2) + c.ew_error_z_m.powi(2)).sqrt()
    };
    assert!(error(before) > 0.005 && before.rula > 1, "{before:?}");
    assert!(error(after) < 1e-12 && after.rula == 1, "{after:?}");
    assert!(before.translation_mode == Mode::Velocity);
    assert_eq!(after.translation_mode, Mode::Pose);
    // The shoulder moved as a trunk rotating about the hips: independent geometry.
    let lean = after.lean_forward_rad;
    let h = s.seating.shoulder_above_hip_m;
    assert!((after.shoulder_y_m - before.shoulder_y_m - h * lean.sin()).abs() < 1e-9);
    assert!((after.shoulder_z_m - before.shoulder_z_m + h * (1.0 - lean.cos())).abs() < 1e-9);
    assert_eq!(after.phase, OperatorPhase::HoldHand);
}

#[test]
fn arm_ik_agrees_with_ew_builders_exact_rula1_set() {
    let op = operator();
    let arm = ArmModel::new(ArmSettings::from_profile(&op.profile), op.profile.rula).unwrap();
    let exact = ExactSet::new(&op.profile);
    let (mut agree, mut total) = (0usize, 0usize);
    for ix in 0..14 {
        for iy in 0..14 {
            for iz in 0..10 {
                let w = Point3::new(
                    -0.20 + 0.025 * f64::from(ix),
                    0.05 + 0.03 * f64::from(iy),
                    -0.55 + 0.04 * f64::from(iz),
                );
                let pose = arm.solve(&w, 0.0, 0.0).unwrap();
                if !pose.within_reach {
                    continue;
                }
                // The solved elbow is a real elbow: upper arm and forearm keep their lengths.
                assert!((pose.elbow_in_shoulder_m.coords.norm() - 0.30).abs() < 1e-9);
                assert!(((w - pose.elbow_in_shoulder_m).norm() - 0.29).abs() < 1e-9);
                total += 1;
                if (pose.rula.score == 1) == exact.contains(&w) {
                    agree += 1;
                }
            }
        }
    }
    let rate = agree as f64 / total as f64;
    assert!(total > 500 && rate > 0.98, "{agree}/{total}");
}

#[test]
fn logs_are_written_and_read_back() {
    let r = thesis_run(ControllerKind::Proposed);
    let s = Scenario::builtin("thesis_task").unwrap();
    let dir = tempfile::tempdir().unwrap();
    let short = &r.records[..2000];
    let mut outputs = output_set::OutputSet::new();
    teleop_sim::record::write_csv(&mut outputs, &dir.path().join("a.csv"), short).unwrap();
    let path = dir.path().join("a.mcap");
    let targets = teleop_sim::output::scene_targets(&s);
    let ew = operator();
    let scene = teleop_sim::record::McapScene {
        start_unix_ns: r.start_unix_ns,
        base_from_follower_origin: r.base_from_follower_origin,
        joint_names: &teleop_sim::sim::IIWA_JOINT_NAMES,
        ew_vertices: ew.workspace.vertices(),
        ew_triangles: ew.workspace.triangles(),
        targets: &targets,
    };
    teleop_sim::record::write_mcap(&mut outputs, &path, short, &r.metadata(&s), &scene).unwrap();
    teleop_sim::record::write_csv_every(&mut outputs, &dir.path().join("d.csv"), short, 7).unwrap();
    assert!(
        teleop_sim::record::write_csv_every(&mut outputs, &dir.path().join("e.csv"), short, 0)
            .unwrap_err()
            .to_string()
            .contains("csv_every")
    );
    outputs.commit().unwrap();
    let cols = teleop_sim::record::read_csv_columns(&dir.path().join("a.csv")).unwrap();
    assert_eq!(cols["time_s"].len(), 2000);
    assert_eq!(cols["translation_mode"][0], "pose");
    // The follower's joints and tracking error are columns too (the iiwa is the default).
    for i in 1..=7 {
        let q: f64 = cols[&format!("follower_joint_{i}_rad")][0].parse().unwrap();
        assert!(q.is_finite());
        assert!(cols.contains_key(&format!("follower_joint_{i}_rad_per_s")));
    }
    for c in [
        "tracking_error_m",
        "tracking_error_rad",
        "follower_at_joint_limit",
        "follower_off_track",
        "follower_holding",
    ] {
        assert_eq!(cols[c].len(), 2000, "{c}");
    }
    // Decimated: rows 0, 7, 14, ... of the full log.
    let decimated = teleop_sim::record::read_csv_columns(&dir.path().join("d.csv")).unwrap();
    assert_eq!(decimated["time_s"].len(), 2000usize.div_ceil(7));
    assert_eq!(decimated["time_s"][3], cols["time_s"][21]);
    // Quaternions: unit, and the yaw column is their yaw (an independent formula).
    for prefix in ["leader", "reference", "follower"] {
        for k in (0..2000).step_by(97) {
            let q: Vec<f64> = ["w", "x", "y", "z"]
                .iter()
                .map(|c| cols[&format!("{prefix}_quat_{c}")][k].parse().unwrap())
                .collect();
            assert!((q.iter().map(|v| v * v).sum::<f64>() - 1.0).abs() < 1e-9);
            let yaw =
                (2.0 * (q[0] * q[3] + q[1] * q[2])).atan2(1.0 - 2.0 * (q[2] * q[2] + q[3] * q[3]));
            let logged: f64 = cols[&format!("{prefix}_yaw_rad")][k].parse().unwrap();
            assert!(
                (yaw - logged).abs() < 1e-9,
                "{prefix} {k}: {yaw} vs {logged}"
            );
        }
    }
    let bytes = std::fs::read(&path).unwrap();
    let mut per_topic = std::collections::BTreeMap::<String, usize>::new();
    let mut first_log_time = None;
    for message in mcap::MessageStream::new(&bytes).unwrap() {
        let message = message.unwrap();
        let value: serde_json::Value = serde_json::from_slice(&message.data).unwrap();
        first_log_time.get_or_insert(message.log_time);
        *per_topic.entry(message.channel.topic.clone()).or_default() += 1;
        if !teleop_sim::record::mcap_topics().contains(&message.channel.topic.as_str()) {
            continue;
        }
        assert!(value.get("timestamp").is_some());
        assert_eq!(message.channel.message_encoding, "json");
        assert_eq!(
            message.channel.schema.as_ref().unwrap().encoding,
            "jsonschema"
        );
        if message.channel.topic == "/follower/joints" {
            let q = value["positions_rad"].as_array().unwrap();
            assert_eq!(q.len(), 7);
            assert!(q.iter().all(|q| q.as_f64().is_some_and(f64::is_finite)));
        }
    }
    // Log times count from the run's real start (the wall clock when it began).
    assert_eq!(first_log_time, Some(r.start_unix_ns));
    assert!(r.start_unix_ns > 1_600_000_000_000_000_000);
    let own = teleop_sim::record::mcap_topics();
    for topic in own.iter().chain(&teleop_sim::record::FOXGLOVE_TOPICS) {
        let expected = match *topic {
            "/scene" => 1,
            "/tf" => 6 * 2000,
            _ => 2000,
        };
        assert_eq!(
            per_topic.get(*topic),
            Some(&expected),
            "{topic}: {per_topic:?}"
        );
    }
}

// --- The iiwa 14 follower -------------------------------------------------------------------

/// The KUKA LBR iiwa 14 R820's published joint limits (KUKA's data sheet, as in the Drake and
/// iiwa_stack URDFs): position ±170, ±120, ±170, ±120, ±170, ±120, ±175°; velocity 85, 85, 100,
/// 75, 130, 135, 135 °/s. Written out here, not read from the crate under test.
const IIWA_POSITION_LIMIT_DEG: [f64; 7] = [170.0, 120.0, 170.0, 120.0, 170.0, 120.0, 175.0];
const IIWA_VELOCITY_LIMIT_DEG_PER_S: [f64; 7] = [85.0, 85.0, 100.0, 75.0, 130.0, 135.0, 135.0];

/// The documented default start posture (docs/teleop-sim.md) and frame yaw.
const START_DEG: [f64; 7] = [20.0, 35.0, 0.0, -100.0, 0.0, 45.0, 0.0];
const FRAME_YAW_DEG: f64 = -90.0;

fn all_iiwa_runs() -> Vec<&'static Run> {
    COMPARED
        .iter()
        .flat_map(|&k| [thesis_run(k), beyond_reach_run(k)])
        .collect()
}

#[test]
fn iiwa_joints_stay_within_the_published_position_and_velocity_limits() {
    for r in all_iiwa_runs() {
        let mut previous: Option<[f64; 7]> = None;
        for c in &r.records {
            let q = c.follower_joint_positions_rad();
            let v = c.follower_joint_velocities_rad_per_s();
            for i in 0..7 {
                assert!(
                    q[i].abs() <= IIWA_POSITION_LIMIT_DEG[i].to_radians() + 1e-12,
                    "{:?} t = {}: joint {} at {}°",
                    r.controller,
                    c.time_s,
                    i + 1,
                    q[i].to_degrees()
                );
                assert!(
                    v[i].abs() <= IIWA_VELOCITY_LIMIT_DEG_PER_S[i].to_radians() * (1.0 + 1e-9),
                    "{:?} t = {}: joint {} at {}°/s",
                    r.controller,
                    c.time_s,
                    i + 1,
                    v[i].to_degrees()
                );
            }
            // The recorded velocities are the ones that moved the joints (so the velocity check
            // above is a check of the motion): q_k − q_{k−1} = v_k dt.
            if let Some(p) = previous {
                for i in 0..7 {
                    assert!(
                        ((q[i] - p[i]) / r.dt_s - v[i]).abs() < 1e-6,
                        "{:?} t = {}: joint {}",
                        r.controller,
                        c.time_s,
                        i + 1
                    );
                }
            }
            previous = Some(q);
        }
        assert_eq!(r.summary.holding_cycles, 0, "{:?}", r.controller);
    }
}

/// `k`'s forward kinematics of the shipped URDF (an independent implementation), as a nalgebra
/// 0.35 isometry.
struct IndependentFk(k::SerialChain<f64>);

impl IndependentFk {
    fn new() -> Self {
        let path = concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/../kinematics/urdf/iiwa14.urdf"
        );
        Self(k::SerialChain::new_unchecked(
            k::Chain::<f64>::from_urdf_file(path).expect("the shipped URDF loads"),
        ))
    }

    fn base_from_flange(&self, q: &[f64]) -> nalgebra::Isometry3<f64> {
        self.0
            .set_joint_positions(q)
            .expect("7 joints within limits");
        let t = self.0.end_transform();
        let (v, r) = (t.translation.vector, t.rotation.quaternion().coords);
        nalgebra::Isometry3::from_parts(
            nalgebra::Translation3::new(v[0], v[1], v[2]),
            nalgebra::UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(
                r[3], r[0], r[1], r[2],
            )),
        )
    }
}

#[test]
fn achieved_tool_pose_agrees_with_an_independent_forward_kinematics() {
    use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};
    let fk = IndependentFk::new();
    // The placement as documented: G's origin at the flange for the start joints, G's axes the
    // base's turned by the frame yaw about the vertical; the reference is the flange's motion
    // relative to its start orientation.
    let start = START_DEG.map(f64::to_radians);
    let base_from_start = fk.base_from_flange(&start);
    let base_from_origin = Isometry3::from_parts(
        Translation3::from(base_from_start.translation.vector),
        UnitQuaternion::from_axis_angle(&Vector3::z_axis(), FRAME_YAW_DEG.to_radians()),
    );
    let origin_from_start = base_from_origin.rotation.inverse() * base_from_start.rotation;
    for r in [
        thesis_run(ControllerKind::Proposed),
        beyond_reach_run(ControllerKind::Clutch),
    ] {
        let placed = r.base_from_follower_origin.expect("the iiwa has a base");
        assert!((placed.translation.vector - base_from_origin.translation.vector).norm() < 1e-12);
        assert!(placed.rotation.angle_to(&base_from_origin.rotation) < 1e-12);
        let mut worst = 0.0f64;
        for c in &r.records {
            let tool = fk.base_from_flange(&c.follower_joint_positions_rad());
            let follower = base_from_origin.inverse()
                * tool
                * Isometry3::from_parts(Translation3::identity(), origin_from_start.inverse());
            let p = follower.translation.vector;
            let recorded = Vector3::new(c.follower_x_m, c.follower_y_m, c.follower_z_m);
            worst = worst.max((p - recorded).norm());
            let yaw = follower.rotation.euler_angles().2;
            let dyaw = teleop_sim::policy::wrap_angle_pub(yaw - c.follower_yaw_rad);
            worst = worst.max(dyaw.abs());
        }
        assert!(worst < 1e-9, "{:?}: {worst}", r.controller);
    }
}

#[test]
fn iiwa_tracking_error_stays_below_the_bound_set_by_the_reference_limits() {
    // The controller limits the reference to v = 0.25 m/s and ω = 1 rad/s (its default motion
    // limits, which the shipped scenarios use), so one cycle moves it by at most Δ = v·dt. The
    // tracker commands the reference's step Δ/dt plus g·e' (g = 100/s, g·dt ≤ 1, e' the error
    // to the new reference): while no joint limit and no speed cap binds, the error obeys
    // e_{k+1} = (1 − g dt) e_k − g dt Δ_k to first order, a convex combination, so
    // |e| ≤ max |Δ| = v·dt (0.25 mm, 1 mrad at 1 kHz); 10 % covers the second-order terms of the
    // kinematics over one step. A wrong frame, a dropped feed-forward (lag v/g = 2.5 mm) or a
    // binding limit breaks the bound.
    let limits = modal_controller::MotionLimits::default();
    let s = Scenario::builtin("thesis_task").unwrap();
    assert!(s.follower.error_gain_per_s / s.rate_hz <= 1.0);
    let dt = 1.0 / s.rate_hz;
    let bound_m = 1.1 * limits.max_linear_velocity_m_per_s.unwrap() * dt;
    let bound_rad = 1.1 * limits.max_angular_velocity_rad_per_s.unwrap() * dt;
    for k in COMPARED {
        let r = thesis_run(k);
        assert!(
            r.records
                .iter()
                .all(|c| !c.follower_at_rate_limit && !c.follower_at_joint_limit),
            "{k:?}: no limit binds in the thesis task's workspace"
        );
        let worst = r
            .records
            .iter()
            .map(|c| c.tracking_error_m)
            .fold(0.0, f64::max);
        let worst_rad = r
            .records
            .iter()
            .map(|c| c.tracking_error_rad)
            .fold(0.0, f64::max);
        assert!(worst < bound_m, "{k:?}: {worst} m");
        assert!(worst_rad < bound_rad, "{k:?}: {worst_rad} rad");
        assert!((r.summary.max_tracking_error_m - worst).abs() < 1e-15);
        assert_eq!(
            (r.summary.off_track_events, r.summary.joint_limit_events),
            (0, 0)
        );
    }
    // Beyond reach the follower works near the arm's stretched posture, where the reference's
    // 2.5 m/s² asks for more than the iiwa's joint accelerations: the error may grow then, but
    // only while (or just after: the error decays by (1 − g dt) per cycle, below the bound within
    // 0.1 s) a limit binds, and above the off-track threshold it is reported.
    for k in COMPARED {
        let r = beyond_reach_run(k);
        let window = (0.1 / r.dt_s) as usize;
        let mut last_limited: Option<usize> = None;
        for (i, c) in r.records.iter().enumerate() {
            if c.follower_at_rate_limit || c.follower_at_joint_limit {
                last_limited = Some(i);
            }
            if c.tracking_error_m > bound_m || c.tracking_error_rad > bound_rad {
                assert!(
                    last_limited.is_some_and(|l| i - l <= window),
                    "{k:?} t = {}: error {} m with no limit binding",
                    c.time_s,
                    c.tracking_error_m
                );
            }
            assert_eq!(
                c.follower_off_track,
                c.tracking_error_m > s.follower.off_track_position_m
                    || c.tracking_error_rad > s.follower.off_track_rotation_rad
            );
        }
        assert!(r.summary.max_tracking_error_m < 0.05, "{k:?}");
    }
}

#[test]
fn the_kinematic_lag_follower_remains_selectable() {
    let mut s = Scenario::builtin("thesis_task").unwrap();
    s.follower.model = teleop_sim::follower::FollowerModel::Kinematic;
    // Target A only: enough to see the model in the loop.
    s.steps.truncate(2);
    let r = run(&s, operator(), ControllerKind::Proposed).unwrap();
    assert!(r.summary.completed, "{:?}", r.outcomes);
    assert!(r.base_from_follower_origin.is_none());
    assert!(r.records.iter().all(|c| c.follower_joint_1_rad.is_nan()));
    // A lag: the follower trails the reference while it moves, by at most v·τ.
    let tau = s.follower.time_constant_s;
    let v_max = modal_controller::MotionLimits::default()
        .max_linear_velocity_m_per_s
        .unwrap();
    assert!(r.summary.max_tracking_error_m > 1e-4);
    assert!(
        r.summary.max_tracking_error_m <= v_max * tau * 1.05,
        "{}",
        r.summary.max_tracking_error_m
    );
}

// --- The Fig. 4 preset (thesis-exact Euler rotation law) ---------------------------------------

/// In rotational velocity mode the reference keeps its pitch and roll while the handle may
/// drift; an operator who reads the yaw error through
/// `R_f R_h⁻¹` turns that drift into a pitch and roll goal that grows with the remaining yaw
/// error (the earlier model did: 3 of 4 steps, handle pitch and roll at the 19.6° stop, 113
/// joint-limit events). The task never asks for pitch or roll, so the handle must stay within
/// the wrist's neutral band (±5°, rula-core's `wrist_yaw_neutral_deg` and well inside the ±15°
/// rotational box) on those axes, the reference's tilt from vertical must stay as small, and
/// the task must complete as with the SO(3) law.
#[test]
fn the_fig4_preset_completes_the_thesis_task_without_unrequested_tilt() {
    let s = Scenario::builtin("thesis_task").unwrap();
    let r = run(&s, operator(), ControllerKind::ProposedThesis).unwrap();
    assert!(r.summary.completed, "{:?}", r.summary);
    let mut worst_handle_deg = 0.0f64;
    let mut worst_tilt_deg = 0.0f64;
    for c in &r.records {
        worst_handle_deg = worst_handle_deg
            .max(c.leader_pitch_rad.to_degrees().abs())
            .max(c.leader_roll_rad.to_degrees().abs());
        // The tool's z axis against the global z axis, from the logged quaternion.
        let (x, y) = (c.reference_quat_x, c.reference_quat_y);
        let z_of_z = 1.0 - 2.0 * (x * x + y * y);
        worst_tilt_deg = worst_tilt_deg.max(z_of_z.clamp(-1.0, 1.0).acos().to_degrees());
    }
    assert!(
        worst_handle_deg < 5.0,
        "handle pitch/roll reached {worst_handle_deg:.2} deg"
    );
    assert!(
        worst_tilt_deg < 5.0,
        "reference tilted {worst_tilt_deg:.2} deg"
    );
    assert_eq!(r.summary.joint_limit_events, 0, "{:?}", r.summary);
}

/// On the same scripted yaw push (the handle beyond the box in yaw, with a small unintended
/// pitch) the thesis's Euler law and the SO(3) law give the same reference: the law is not
/// what tilted the Fig. 4 preset's follower. The SO(3) law is the independent formulation.
#[test]
fn both_rotation_laws_give_one_reference_on_a_yaw_push() {
    use teleop_sim::study::rotation_law_push;
    let placed = teleop_sim::operator::Seating::default().device_from_shoulder(0.0);
    let push = |settings: &modal_controller::MultimodalSettings| {
        rotation_law_push(
            settings,
            operator(),
            &placed,
            Point3::origin(),
            20f64.to_radians(),
            3f64.to_radians(),
            3.0,
        )
        .unwrap()
    };
    let so3 = push(&modal_controller::MultimodalSettings::default());
    let euler = push(&modal_controller::MultimodalSettings::thesis());
    assert_eq!(so3.len(), euler.len());
    let last = so3.last().unwrap();
    // The push turned the reference well past the handle's −20°.
    assert!(last.reference_yaw_rad.to_degrees() < -30.0, "{last:?}");
    // At the end of the push, within 1 mrad (0.06°): the presets' mode switches enter velocity
    // mode a few cycles apart (the thesis's without hysteresis, the default's reference rate
    // limits), which shifts the reference by about 1 mrad for a moment.
    let end = euler.last().unwrap();
    assert!(
        (last.reference_yaw_rad - end.reference_yaw_rad).abs() < 1e-3,
        "{last:?} {end:?}"
    );
    assert!(
        (last.reference_tilt_rad - end.reference_tilt_rad).abs() < 1e-3,
        "{last:?} {end:?}"
    );
    assert!(
        (last.map_tilt_rad - end.map_tilt_rad).abs() < 1e-3,
        "{last:?} {end:?}"
    );
    // Neither follows the handle's tilt in velocity mode: the map R_ref R_h⁻¹ tilts by the
    // pitch gained after the handle crossed the box (less than the 3° of the handle).
    assert!(last.map_tilt_rad > 0.1f64.to_radians() && last.map_tilt_rad < 3f64.to_radians());
}

/// The thesis task under the proposed controller with the perceptual operator given `senses`.
fn perceptual_run(senses: teleop_sim::perceptual::Senses) -> Run {
    let s = Scenario::builtin("thesis_task").expect("shipped scenario parses");
    teleop_sim::sim::run_with(
        &s,
        operator(),
        ControllerKind::Proposed,
        teleop_sim::policy::OperatorModel::Perceptual,
        senses,
    )
    .expect("thesis task runs")
}

#[test]
fn the_perceptual_operator_is_built_without_the_ew() {
    // Structural: the module that holds the operator names no EW type, crate or query (code
    // lines only; its docs say what it does not use). The compile_fail doctest in the module
    // checks that a sensation has no `ew` field.
    let source = include_str!("../src/perceptual.rs");
    for (n, line) in source.lines().enumerate() {
        let code = line.split("//").next().unwrap_or("");
        for word in [
            "ew_query",
            "ErgonomicWorkspace",
            "OperatorEw",
            "query_placed",
            "ew_builder",
            "RotationalWorkspace",
        ] {
            assert!(!code.contains(word), "perceptual.rs:{}: {line}", n + 1);
        }
    }
    // And the thesis task's default proposed run is the perceptual one.
    assert_eq!(
        thesis_run(ControllerKind::Proposed).operator_model,
        teleop_sim::policy::OperatorModel::Perceptual
    );
}

#[test]
fn the_perceptual_operator_needs_touch_and_proprioception_to_interact_at_rula_1() {
    use teleop_sim::perceptual::Senses;
    let full = thesis_run(ControllerKind::Proposed);
    assert!(full.summary.completed, "{:?}", full.summary);
    assert_eq!(full.summary.interaction.max, 1, "{:?}", full.summary);
    assert!(full.summary.reindexing_s > 1.0, "{:?}", full.summary);
    // Without feeling the guidance it never keeps pushing, so it never overshoots for the way
    // back; without proprioception it never returns to comfort: either interacts above 1.
    for senses in [
        Senses {
            touch: false,
            proprioception: true,
        },
        Senses {
            touch: true,
            proprioception: false,
        },
    ] {
        let r = perceptual_run(senses);
        assert!(
            r.summary.interaction.max > 1,
            "{}: {:?}",
            r.label,
            r.summary
        );
        assert!(
            !r.records.iter().any(|c| c.phase == OperatorPhase::Relax),
            "{}",
            r.label
        );
    }
}

#[test]
fn perceptual_pushes_follow_the_felt_force_and_modes_switch_at_the_ew_boundary() {
    let r = thesis_run(ControllerKind::Proposed);
    let settings = teleop_sim::policy::PolicySettings::default();
    let (mut translation_pushes, mut rotation_pushes) = (0, 0);
    for w in r.records.windows(2) {
        let (before, now) = (&w[0], &w[1]);
        // A push starts only in a cycle where the hand feels the guidance against it.
        if now.phase == OperatorPhase::Push && before.phase != OperatorPhase::Push {
            let force =
                (now.force_x_n.powi(2) + now.force_y_n.powi(2) + now.force_z_n.powi(2)).sqrt();
            let felt_force = force >= settings.pushback_force_n;
            let felt_torque = now.torque_z_n_m.abs() >= settings.pushback_torque_n_m;
            assert!(
                felt_force || felt_torque,
                "push without a felt push-back at {now:?}"
            );
            if felt_force {
                translation_pushes += 1;
            } else {
                rotation_pushes += 1;
            }
        }
        // Translation switches to velocity mode where the handle crosses the EW's boundary
        // (the controller's reaction, whatever the operator is doing).
        if now.translation_mode == Mode::Velocity && before.translation_mode == Mode::Pose {
            assert!(now.ew_distance_m < 0.002, "switch inside the EW at {now:?}");
        }
        // Rotation switches at the rotational EW's ±15° box.
        if now.rotation_mode == Mode::Velocity && before.rotation_mode == Mode::Pose {
            assert!(
                (now.leader_yaw_rad.abs() - 15f64.to_radians()).abs() < 1f64.to_radians(),
                "rotation switch at yaw {} deg",
                now.leader_yaw_rad.to_degrees()
            );
        }
    }
    assert!(translation_pushes >= 1 && rotation_pushes >= 1);
    // Each push is followed by a return to comfort before the interaction.
    assert!(r.records.iter().any(|c| c.phase == OperatorPhase::Relax));
}

#[test]
fn the_scripted_operator_remains_selectable_by_name() {
    let text = teleop_sim::scenario::THESIS_TASK_TOML.replace(
        "[simulation]",
        "[operator]\nmodel = \"scripted\"\n\n[simulation]",
    );
    let s = Scenario::from_toml_str(&text, "scripted.toml".as_ref()).expect("parses");
    assert_eq!(
        s.operator_model,
        teleop_sim::policy::OperatorModel::Scripted
    );
    let bad = teleop_sim::scenario::THESIS_TASK_TOML.replace(
        "[simulation]",
        "[operator]\nmodel = \"telepathic\"\n\n[simulation]",
    );
    let e = Scenario::from_toml_str(&bad, "bad.toml".as_ref()).expect_err("an unknown model");
    assert!(e.to_string().contains("telepathic"), "{e}");
    let r = run(&s, operator(), ControllerKind::Proposed).expect("runs");
    assert_eq!(r.label, "proposed-scripted");
    assert!(
        r.summary.completed && r.summary.interaction.max == 1,
        "{:?}",
        r.summary
    );
}

#[test]
fn a_natural_elbow_keeps_its_swivel_and_never_scores_below_the_rula_minimising_one() {
    let rula = teleop_sim::rula_core::arm::ArmRulaSettings::default();
    let minimising = ArmModel::new(ArmSettings::default(), rula).unwrap();
    let preferred = 35f64.to_radians();
    let natural = ArmModel::new(
        ArmSettings {
            preferred_swivel_rad: preferred,
            minimise_rula: false,
            elbow_filter_y_min_m: None,
            ..ArmSettings::default()
        },
        rula,
    )
    .unwrap();
    let sample = std::f64::consts::TAU / 72.0;
    let mut higher = 0;
    for i in -3..=3 {
        for j in -3..=3 {
            for k in -3..=3 {
                let wrist = Point3::new(0.0, 0.34, -0.34)
                    + nalgebra::Vector3::new(f64::from(i), f64::from(j), f64::from(k)) * 0.02;
                for yaw in [0.0, 90.0] {
                    let n = natural.solve(&wrist, yaw, 0.0).unwrap();
                    let m = minimising.solve(&wrist, yaw, 0.0).unwrap();
                    // The elbow stays at the sample nearest the preferred swivel.
                    assert!((n.swivel_rad - preferred).abs() <= sample / 2.0 + 1e-12);
                    assert!(n.rula.score >= m.rula.score, "{wrist:?} yaw {yaw}");
                    higher += usize::from(n.rula.score > m.rula.score);
                }
            }
        }
    }
    // The natural elbow costs RULA somewhere in this block, or the two would be one model.
    assert!(higher > 0);
}

/// A scenario in which the hand is held 8 cm ahead of the device's centre (outside the EW's
/// front, 3 cm ahead of it with the default seating) for `hold_s`: the proposed controller's
/// velocity mode pushes the follower straight ahead as long as the hand stays there, whatever
/// the operator model. `cell` is the scenario's `[safety_box]` section.
fn held_push(cell: &str, hold_s: f64) -> Run {
    let text = format!(
        "name = \"held_push\"\n[simulation]\nmax_duration_s = 30.0\n[operator]\nmodel = \"scripted\"\n\
         {cell}\n[[steps]]\nkind = \"pause\"\nduration_s = 0.5\n\
         [[steps]]\nkind = \"hold_hand\"\nhand_in_device_m = [0.0, 0.08, 0.0]\nduration_s = {hold_s}\n\
         [[steps]]\nkind = \"hold_hand\"\nhand_in_device_m = [0.0, 0.0, 0.0]\nduration_s = 1.0\n"
    );
    let s = Scenario::from_toml_str(&text, "held_push.toml".as_ref()).expect("parses");
    run(&s, operator(), ControllerKind::Proposed).expect("runs")
}

#[test]
fn a_push_that_runs_away_stops_at_the_work_cells_wall() {
    // Without a work cell to speak of (2 m on every side) the held push carries the reference
    // well beyond 0.15 m of the start: this is the runaway the box must stop.
    let unbounded = held_push("[safety_box]\nmargin_m = 2.0", 8.0);
    let farthest = |r: &Run| {
        r.records
            .iter()
            .map(|c| c.reference_y_m)
            .fold(f64::NEG_INFINITY, f64::max)
    };
    assert!(farthest(&unbounded) > 0.3, "{}", farthest(&unbounded));
    assert_eq!(unbounded.safety_box_holds, 0);

    // The default cell: no translation step, so the start grown by the documented 0.15 m.
    let held = held_push("", 8.0);
    let (lo, hi) = (-0.15, 0.15);
    for c in &held.records {
        for (axis, v) in [
            ("x", c.reference_x_m),
            ("y", c.reference_y_m),
            ("z", c.reference_z_m),
        ] {
            assert!(
                (lo..=hi).contains(&v),
                "reference {axis} = {v} m at {} s, outside [{lo}, {hi}]",
                c.time_s
            );
        }
    }
    assert!(held.safety_box_holds > 0);
    // The reference reaches the wall and stays at it while the push lasts (within one cycle's
    // step at the 0.25 m/s reference limit), and the follower with it (within its tracking).
    let pushing: Vec<_> = held
        .records
        .iter()
        .filter(|c| c.time_s > 5.0 && c.time_s < 8.5)
        .collect();
    assert!(!pushing.is_empty());
    for c in &pushing {
        assert!(
            c.reference_y_m > hi - 0.25e-3 - 1e-9,
            "{} at {} s",
            c.reference_y_m,
            c.time_s
        );
        assert!(
            c.follower_y_m > hi - 0.005 && c.follower_y_m <= hi + 0.005,
            "{}",
            c.follower_y_m
        );
    }
    // The held cycles send no wrench and report the held mode (the supervisor's, not the
    // operator's).
    assert!(
        held.records
            .iter()
            .any(|c| c.translation_mode == Mode::Held && c.force_y_n == 0.0)
    );
}
