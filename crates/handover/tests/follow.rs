//! The moving handover target: a deadband against sway, a speed limit checked on the targets'
//! own positions, the safety box, holds on stale or invalid input, and a replayed recording
//! (through MVN network-stream datagrams and live REBA) in which the worker changes height and
//! distance moving the target.

#![allow(clippy::unwrap_used, reason = "tests")]

use handover::{
    FollowSettings, FollowState, FollowUpdate, HandoverPlanner, TargetFollower, TaskDescription,
    WorkerPoint, worker_point_of,
};
use mvn_stream::{Encoder, EncoderSettings, LiveReba, LiveSettings, Reassembler, SampleAssembler};
use mvnx::nalgebra::Point3;
use mvnx::rula_core::reba::profile::TaskInputs;
use mvnx::synthetic::{self, SyntheticPose};
use mvnx::{Configuration, Handedness, OptimalSettings, ScoringSettings};

fn follower(settings: FollowSettings) -> TargetFollower {
    let task = TaskDescription::thesis_trial_type_3().unwrap();
    TargetFollower::new(HandoverPlanner::sawyer(task).unwrap(), settings).unwrap()
}

/// Every commanded target within the task's safety box, and no target faster than the limit
/// between consecutive updates (from the targets' positions, not the follower's bookkeeping).
fn check_box_and_speed(updates: &[FollowUpdate], task: &TaskDescription, v_max: f64) -> f64 {
    let s = &task.safety;
    let mut fastest: f64 = 0.0;
    for u in updates {
        for t in u.targets.iter().flat_map(|set| &set.targets) {
            let [x, y, z] = t.position_m;
            assert!(x >= s.workspace_x_m[0] && x <= s.workspace_x_m[1].min(s.x_max_m) + 1e-12);
            assert!(y >= s.workspace_y_m[0] && y <= s.workspace_y_m[1]);
            assert!(z >= s.workspace_z_m[0] && z <= s.workspace_z_m[1]);
        }
        if u.targets.is_some() {
            assert!(u.solutions.iter().all(|s| s.reachable));
        }
    }
    for pair in updates.windows(2) {
        let (Some(a), Some(b)) = (&pair[0].targets, &pair[1].targets) else {
            continue;
        };
        let dt = pair[1].time_s - pair[0].time_s;
        for (p, q) in a.targets.iter().zip(&b.targets) {
            let d = (0..3)
                .map(|k| (q.position_m[k] - p.position_m[k]).powi(2))
                .sum::<f64>()
                .sqrt();
            assert!(d <= v_max * dt + 1e-9, "{} moved {d} m in {dt} s", p.name);
            fastest = fastest.max(d / dt);
        }
    }
    fastest
}

#[test]
fn sway_inside_the_deadband_does_not_move_the_target_and_a_step_moves_it_at_the_limit() {
    let settings = FollowSettings::default();
    let mut f = follower(settings);
    let task = TaskDescription::thesis_trial_type_3().unwrap();
    let mut updates = Vec::new();
    // 3 s of sway of ±2 cm around (1.05, 0.6) at 10 Hz (inside the 3 cm deadband), then a
    // step to (1.15, 0.7).
    for i in 0..80u32 {
        let t = f64::from(i) * 0.1;
        let sway = 0.02 * (t * 7.0).sin();
        let p = if t < 3.0 {
            WorkerPoint {
                h_m: 1.05 + sway,
                d_m: 0.6 - sway * 0.5,
            }
        } else {
            WorkerPoint {
                h_m: 1.15,
                d_m: 0.7,
            }
        };
        updates.push(f.update(t, Some(p)).unwrap());
    }
    // During the sway the targets never moved after the first placement.
    let first = updates[0].targets.clone().unwrap();
    for u in &updates[..30] {
        assert_eq!(u.targets.as_ref().unwrap().targets, first.targets);
        assert_eq!(u.step_m, 0.0);
    }
    let fastest = check_box_and_speed(&updates, &task, settings.max_speed_m_per_s);
    // The step is 0.1 m in h and 0.1 m in d: about 0.14 m at 0.05 m/s, so ~2.8 s of motion at
    // the limit, and settled before the end.
    assert!(
        (fastest - settings.max_speed_m_per_s).abs() < 1e-9,
        "{fastest}"
    );
    let moving = updates.iter().filter(|u| u.rate_limited).count();
    assert!((27..=30).contains(&moving), "{moving}");
    let last = updates.last().unwrap();
    assert_eq!(last.state, FollowState::Settled);
    let goal = last.goal.unwrap();
    assert_eq!((goal.h_m, goal.d_m), (1.15, 0.7));
    // z_center = h − 0.92 and x = 1.2 − d (the task's conversion).
    let center = &last.targets.as_ref().unwrap().targets[1];
    assert!((center.position_m[2] - (goal.h_m - 0.92)).abs() < 1e-12);
    assert!((center.position_m[0] - (1.2 - 0.7)).abs() < 1e-12);
}

#[test]
fn stale_or_invalid_input_holds_the_target() {
    let mut f = follower(FollowSettings::default());
    let start = f.update(0.0, None).unwrap();
    assert_eq!(start.state, FollowState::Waiting);
    assert!(start.targets.is_none());
    let placed = f
        .update(
            0.1,
            Some(WorkerPoint {
                h_m: 1.05,
                d_m: 0.6,
            }),
        )
        .unwrap();
    assert_eq!(placed.state, FollowState::Settled);
    let nan = f
        .update(
            0.2,
            Some(WorkerPoint {
                h_m: f64::NAN,
                d_m: 0.6,
            }),
        )
        .unwrap();
    assert_eq!(nan.targets, placed.targets);
    assert!(nan.reason.unwrap().contains("not finite"));
    // No input for longer than stale_after_s: hold, and a far point after it moves only at the
    // limit again (the commanded point did not run ahead while stale).
    let stale = f.update(1.0, None).unwrap();
    assert_eq!(stale.state, FollowState::Holding);
    assert!(stale.reason.unwrap().contains("stale"));
    let back = f.update(0.5, None).unwrap();
    assert!(back.reason.unwrap().contains("backwards"));
    let resumed = f
        .update(
            1.1,
            Some(WorkerPoint {
                h_m: 1.25,
                d_m: 0.6,
            }),
        )
        .unwrap();
    assert!(resumed.rate_limited);
    assert!((resumed.step_m - 0.05 * 0.1).abs() < 1e-12);
}

#[test]
fn settings_out_of_range_are_named() {
    let task = TaskDescription::thesis_trial_type_3().unwrap();
    let e = TargetFollower::new(
        HandoverPlanner::sawyer(task).unwrap(),
        FollowSettings {
            max_speed_m_per_s: 0.0,
            ..FollowSettings::default()
        },
    )
    .unwrap_err();
    assert!(e.to_string().contains("follow.max_speed_m_per_s"), "{e}");
}

/// A recording in two phases: 3 s with the right hand high and far (shoulder flexed 60°,
/// REBA higher), then 3 s with it lower and nearer (shoulder 10°, REBA lower).
fn two_phase_frames() -> (mvnx::Header, Vec<mvnx::Frame>) {
    let header = synthetic::header(Configuration::FullBody, 60.0, 4);
    let frames = (0..360u32)
        .map(|i| {
            let mut pose = SyntheticPose::default();
            let (shoulder, hand) = if i < 180 {
                (60.0, Point3::new(0.70, -0.2, 1.20))
            } else {
                (10.0, Point3::new(0.55, -0.2, 1.05))
            };
            pose.measured.right_arm.shoulder_flexion_deg = shoulder;
            pose.right_hand_m = Some(hand);
            synthetic::frame(&header, &pose, u64::from(i), f64::from(i) * 1000.0 / 60.0)
        })
        .collect();
    (header, frames)
}

#[test]
fn a_replayed_recording_where_the_worker_changes_height_and_distance_moves_the_target() {
    let (header, frames) = two_phase_frames();
    let encoder = Encoder::new(&header, EncoderSettings::default()).unwrap();
    let mut live = LiveReba::new(LiveSettings {
        scoring: ScoringSettings::standard(TaskInputs::default()),
        optimal: OptimalSettings::new(Handedness::Right),
        configuration: Configuration::FullBody,
        summary_window_s: 10.0,
        optimal_window_s: 1.0,
    })
    .unwrap();
    let task = TaskDescription::thesis_trial_type_3().unwrap();
    let settings = FollowSettings::default();
    let mut f = follower(settings);
    let (mut reassembler, mut samples) = (Reassembler::new(), SampleAssembler::new());
    let mut updates = Vec::new();
    let mut datagrams = Vec::new();
    for (i, frame) in frames.iter().enumerate() {
        datagrams.clear();
        encoder
            .frame_datagrams(frame, u32::try_from(i).unwrap(), &mut datagrams)
            .unwrap();
        for d in &datagrams {
            if let Some(m) = reassembler.push(d).unwrap()
                && let Some(s) = samples.push(&m).unwrap()
            {
                live.push(&s.frame).unwrap();
            }
        }
        // The follower runs at 10 Hz of stream time.
        if i % 6 == 5 {
            let optimal = live.optimal().unwrap();
            let point = worker_point_of(&optimal, &task);
            updates.push(f.update(frame.time_s(), Some(point)).unwrap());
        }
    }
    let first = updates[0].commanded.unwrap();
    let last = updates.last().unwrap().goal.unwrap();
    let commanded = updates.last().unwrap().commanded.unwrap();
    // The phases' hands are 0.15 m apart in height and 0.15 m in distance.
    assert!(
        (first.h_m - last.h_m - 0.15).abs() < 0.01,
        "{first:?} {last:?}"
    );
    assert!(
        (first.d_m - last.d_m - 0.15).abs() < 0.01,
        "{first:?} {last:?}"
    );
    let fastest = check_box_and_speed(&updates, &task, settings.max_speed_m_per_s);
    assert!(fastest > 0.9 * settings.max_speed_m_per_s, "{fastest}");
    // 0.21 m at 0.05 m/s takes about 4.2 s: the target is still on its way when the recording
    // ends 3 s after the change, which is the rate limit doing its job.
    assert_eq!(updates.last().unwrap().state, FollowState::Moving);
    let moved = (first.h_m - commanded.h_m).hypot(first.d_m - commanded.d_m);
    assert!(moved > 0.1, "{moved}");
}
