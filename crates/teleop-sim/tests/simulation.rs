//! The thesis's qualitative results, asserted from the simulation (never from fixed numbers):
//! the proposed controller keeps RULA at 1 in every interaction period and needs no clutch,
//! the conventional one scores at least 3 there, targets beyond the leader's reach are reached
//! by reindexing or clutching but not 1:1, and the EW moves with the shoulder when the operator
//! leans forward (Appendix E). A coarse EW (1 cm grid) keeps the tests fast.

use std::sync::OnceLock;

use ew_builder::ExactSet;
use nalgebra::Point3;
use teleop_sim::operator::{ArmModel, ArmSettings};
use teleop_sim::record::{ChannelMode, OperatorPhase};
use teleop_sim::scenario::Scenario;
use teleop_sim::sim::{ControllerKind, OperatorEw, Run, run};

fn operator() -> &'static OperatorEw {
    static EW: OnceLock<OperatorEw> = OnceLock::new();
    EW.get_or_init(|| OperatorEw::build_coarse(0.01).expect("coarse EW builds"))
}

fn thesis_run(kind: ControllerKind) -> &'static Run {
    static RUNS: OnceLock<[Run; 3]> = OnceLock::new();
    let runs = RUNS.get_or_init(|| {
        let s = Scenario::builtin("thesis_task").expect("shipped scenario parses");
        ControllerKind::ALL.map(|k| run(&s, operator(), k).expect("thesis task runs"))
    });
    &runs[ControllerKind::ALL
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
    assert!(
        r.records
            .iter()
            .any(|c| c.rotation_mode == ChannelMode::Velocity)
    );
    assert!(
        r.records
            .iter()
            .any(|c| c.translation_mode == ChannelMode::Velocity)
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
            .all(|c| c.translation_mode != ChannelMode::Clutched)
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
    assert!(
        r.records
            .iter()
            .all(|c| c.translation_mode == ChannelMode::Pose)
    );
    // The proposed controller is better where it matters.
    let proposed = thesis_run(ControllerKind::Proposed);
    assert!(proposed.summary.interaction.mean < r.summary.interaction.mean);
}

#[test]
fn the_clutch_baseline_needs_no_clutch_within_reach() {
    let r = thesis_run(ControllerKind::Clutch);
    assert!(r.summary.completed);
    assert_eq!(r.summary.clutch_presses, 0);
}

#[test]
fn beyond_reach_proposed_reindexes_conventional_cannot_clutch_clutches() {
    let s = Scenario::builtin("beyond_reach").unwrap();
    let proposed = run(&s, operator(), ControllerKind::Proposed).unwrap();
    assert!(proposed.summary.completed, "{:?}", proposed.outcomes);
    assert_eq!(proposed.summary.clutch_presses, 0);
    for p in &proposed.summary.periods {
        assert_eq!(p.rula.max, 1, "{p:?}");
    }
    let conventional = run(&s, operator(), ControllerKind::Conventional).unwrap();
    assert!(!conventional.summary.completed);
    // The first target is never reached 1:1: the handle sits on the device's stop.
    assert!(!conventional.outcomes[1].reached);
    let clutch = run(&s, operator(), ControllerKind::Clutch).unwrap();
    assert!(clutch.summary.completed, "{:?}", clutch.outcomes);
    assert!(
        clutch.summary.clutch_presses >= 2,
        "{}",
        clutch.summary.clutch_presses
    );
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
    assert!(before.translation_mode == ChannelMode::Velocity);
    assert_eq!(after.translation_mode, ChannelMode::Pose);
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
    teleop_sim::record::write_csv(&dir.path().join("a.csv"), short).unwrap();
    let cols = teleop_sim::record::read_csv_columns(&dir.path().join("a.csv")).unwrap();
    assert_eq!(cols["time_s"].len(), 2000);
    assert_eq!(cols["translation_mode"][0], "pose");
    let path = dir.path().join("a.mcap");
    teleop_sim::record::write_mcap(&path, short, &r.metadata(&s)).unwrap();
    let bytes = std::fs::read(&path).unwrap();
    let mut per_topic = std::collections::BTreeMap::<String, usize>::new();
    for message in mcap::MessageStream::new(&bytes).unwrap() {
        let message = message.unwrap();
        let value: serde_json::Value = serde_json::from_slice(&message.data).unwrap();
        assert!(value.get("timestamp").is_some());
        assert_eq!(message.channel.message_encoding, "json");
        assert_eq!(
            message.channel.schema.as_ref().unwrap().encoding,
            "jsonschema"
        );
        *per_topic.entry(message.channel.topic.clone()).or_default() += 1;
    }
    assert_eq!(per_topic.len(), teleop_sim::record::mcap_topics().len());
    assert!(per_topic.values().all(|n| *n == 2000), "{per_topic:?}");
}
