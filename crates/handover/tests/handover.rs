//! Handover: the thesis's conversion from (h, d) to targets (values worked by hand from
//! Appendix L), the safety bounds, IK on the Sawyer, plans, and an MVNX recording end to end.

use approx::assert_relative_eq;
use handover::mvnx::pass::PassSettings;
use handover::mvnx::synthetic::{self, SyntheticPose};
use handover::mvnx::{
    Configuration, Handedness, OptimalSettings, ScoringSettings, Writer, WriterSettings,
};
use handover::{
    Advance, BoundPolicy, HandoverError, HandoverPlanner, StepEnd, TargetKind, TaskDescription,
    WorkerPoint, targets,
};
use kinematics::nalgebra::Point3;

fn thesis() -> TaskDescription {
    TaskDescription::thesis_trial_type_3().expect("the shipped task parses")
}

#[test]
fn the_shipped_task_carries_the_thesis_constants() {
    let task = thesis();
    assert_eq!(task.worker_to_robot.base_height_above_floor_m, 0.92);
    assert_eq!(task.worker_to_robot.pelvis_distance_from_base_m, 1.2);
    assert_eq!(task.safety.d_range_m, [0.5, 0.8]);
    assert_eq!(task.safety.x_max_m, 0.85);
    let names: Vec<&str> = task.targets.iter().map(|t| t.name.as_str()).collect();
    assert_eq!(names, ["bottom", "center", "top", "exchange"]);
    let dwell: Vec<f64> = task.targets.iter().map(|t| t.dwell_s).collect();
    assert_eq!(dwell, [22.0, 18.0, 16.0, 20.0]);
    let offsets: Vec<Option<f64>> = task.targets.iter().map(|t| t.z_offset_m).collect();
    assert_eq!(offsets, [Some(0.475), Some(0.0), Some(-0.475), None]);
    assert_eq!(task.targets[3].position_m, Some([0.198, -0.419, 0.275]));
    // (1, 0, 1, 0) as printed, normalised.
    let s = 0.5f64.sqrt();
    assert_relative_eq!(
        task.targets[0].orientation_xyzw.as_slice(),
        [s, 0.0, s, 0.0].as_slice(),
        epsilon = 1e-15
    );
    let q = [0.484, -0.476, 0.5088, 0.528];
    let norm = q.iter().map(|v: &f64| v * v).sum::<f64>().sqrt();
    assert_relative_eq!(
        task.targets[3].orientation_xyzw.as_slice(),
        q.map(|v| v / norm).as_slice(),
        epsilon = 1e-15
    );
    assert_eq!(task.ik.seed_rad, [0.7, 0.4, -1.7, 1.4, -1.1, -1.6, -0.4]);
    assert_eq!((task.plan.cycles, task.plan.advance), (5, Advance::Timer));
    assert_eq!(
        (
            task.plan.max_joint_speed_ratio,
            task.plan.max_joint_accel_ratio
        ),
        (0.1, 0.1)
    );
    let fixed =
        TaskDescription::from_toml_str(handover::THESIS_TRIAL_TYPE_2_TOML, "trial 2").unwrap();
    assert_eq!(fixed.targets[0].position_m, Some([0.4, 0.0, 0.3011]));
    assert_eq!(
        fixed.targets.iter().map(|t| t.dwell_s).collect::<Vec<_>>(),
        [45.0, 22.0]
    );
}

#[test]
fn targets_follow_appendix_l() {
    let set = targets(
        &thesis(),
        WorkerPoint {
            h_m: 1.05,
            d_m: 0.6,
        },
    )
    .unwrap();
    // z_cen = h - 0.92 = 0.13; z_bot = 0.605; z_top = -0.345; x = 1.2 - 0.6 = 0.6.
    assert_relative_eq!(set.z_center_m, 0.13, epsilon = 1e-12);
    let expected = [
        [0.6, 0.0, 0.605],
        [0.6, 0.0, 0.13],
        [0.6, 0.0, -0.345],
        [0.198, -0.419, 0.275],
    ];
    for (target, position) in set.targets.iter().zip(expected) {
        assert_relative_eq!(
            target.position_m.as_slice(),
            position.as_slice(),
            epsilon = 1e-12
        );
        assert!(!target.x_locked);
    }
    assert_eq!(set.targets[3].kind, TargetKind::Fixed);
    assert!(!set.d_clamped);
}

#[test]
fn d_outside_its_range_is_clamped_or_rejected_as_the_task_says() {
    let mut task = thesis();
    let set = targets(&task, WorkerPoint { h_m: 1.0, d_m: 0.3 }).unwrap();
    assert!(set.d_clamped);
    assert_relative_eq!(set.d_used_m, 0.5);
    assert_relative_eq!(set.targets[0].position_m[0], 0.7, epsilon = 1e-12);
    task.safety.d_outside = BoundPolicy::Reject;
    let error = targets(&task, WorkerPoint { h_m: 1.0, d_m: 0.3 }).unwrap_err();
    assert!(matches!(error, HandoverError::DOutsideSafetyRange { d_m, .. } if d_m == 0.3));
    assert!(error.to_string().contains("[0.5, 0.8]"));
}

#[test]
fn the_safety_lock_on_x_is_reported_or_rejected() {
    let mut task = thesis();
    task.worker_to_robot.pelvis_distance_from_base_m = 1.5;
    // x = 1.5 - 0.55 = 0.95 > 0.85.
    let set = targets(
        &task,
        WorkerPoint {
            h_m: 1.0,
            d_m: 0.55,
        },
    )
    .unwrap();
    assert!(set.targets[0].x_locked);
    assert_relative_eq!(set.targets[0].position_m[0], 0.85);
    assert_relative_eq!(set.x_unlocked_m, 0.95, epsilon = 1e-12);
    task.safety.x_beyond = BoundPolicy::Reject;
    assert!(matches!(
        targets(&task, WorkerPoint { h_m: 1.0, d_m: 0.55 }),
        Err(HandoverError::BeyondSafetyLock { target, .. }) if target == "bottom"
    ));
}

#[test]
fn a_target_outside_the_safety_workspace_is_an_error() {
    // A very tall reach: z_bottom = 2.5 - 0.92 + 0.475 = 2.055 m, above the 1.0 m bound.
    let error = targets(&thesis(), WorkerPoint { h_m: 2.5, d_m: 0.6 }).unwrap_err();
    assert!(
        matches!(&error, HandoverError::OutsideWorkspace { target, axis: "z", .. } if target == "bottom"),
        "{error}"
    );
    assert!(matches!(
        targets(
            &thesis(),
            WorkerPoint {
                h_m: f64::NAN,
                d_m: 0.6
            }
        ),
        Err(HandoverError::InvalidWorker { field: "h", .. })
    ));
}

#[test]
fn the_thesis_targets_are_reachable_on_the_sawyer_and_planned() {
    let task = thesis();
    let set = targets(
        &task,
        WorkerPoint {
            h_m: 1.05,
            d_m: 0.6,
        },
    )
    .unwrap();
    let mut planner = HandoverPlanner::sawyer(task.clone()).unwrap();
    let solutions = planner.solve(&set).unwrap();
    let chain = kinematics::robots::sawyer().unwrap();
    for (solution, target) in solutions.iter().zip(&set.targets) {
        assert!(solution.reachable, "{}: {:?}", target.name, solution.reason);
        assert!(solution.min_limit_margin_rad >= 0.0);
        chain
            .check_within_limits(&solution.joint_positions_rad, 0.0)
            .unwrap();
        let reached = chain.tip_pose(&solution.joint_positions_rad).unwrap();
        let error = kinematics::PoseError::between(&reached, &target.base_from_hand());
        assert!(error.position_m() < 1e-5 && error.rotation_rad() < 1e-4);
    }
    let plan = planner.plan(&set, &solutions).unwrap();
    assert_eq!(plan.steps.len(), 20);
    assert_eq!(plan.joint_names.len(), 7);
    assert_relative_eq!(plan.dwell_time_s, 5.0 * (22.0 + 18.0 + 16.0 + 20.0));
    let order: Vec<&str> = plan
        .steps
        .iter()
        .take(5)
        .map(|s| s.target.as_str())
        .collect();
    assert_eq!(order, ["bottom", "center", "top", "exchange", "bottom"]);
    assert_eq!(plan.steps[0].then, StepEnd::Dwell { seconds: 22.0 });
    assert!(plan.steps.iter().all(|s| s.min_move_duration_s >= 0.0));
    // Moving from the seed to "bottom" at 10 % of the joint speeds takes the slowest joint's
    // distance over its scaled speed.
    let slowest = chain
        .joints()
        .iter()
        .zip(
            task.ik
                .seed_rad
                .iter()
                .zip(&solutions[0].joint_positions_rad),
        )
        .map(|(j, (a, b))| (b - a).abs() / (0.1 * j.limits.velocity))
        .fold(0.0, f64::max);
    assert_relative_eq!(plan.steps[0].min_move_duration_s, slowest, epsilon = 1e-12);

    // The same task advancing on events.
    let mut by_event = task;
    by_event.plan.advance = Advance::Event;
    by_event.targets[1].event = Some("hand_left_board".to_owned());
    let set = targets(
        &by_event,
        WorkerPoint {
            h_m: 1.05,
            d_m: 0.6,
        },
    )
    .unwrap();
    let mut planner = HandoverPlanner::sawyer(by_event).unwrap();
    let solutions = planner.solve(&set).unwrap();
    let plan = planner.plan(&set, &solutions).unwrap();
    assert_eq!(plan.dwell_time_s, 0.0);
    assert_eq!(
        plan.steps[0].then,
        StepEnd::Event {
            name: "operator_ready".to_owned()
        }
    );
    assert_eq!(
        plan.steps[1].then,
        StepEnd::Event {
            name: "hand_left_board".to_owned()
        }
    );
}

#[test]
fn an_unreachable_target_gives_no_plan() {
    let mut task = thesis();
    task.safety.workspace_x_m = [0.0, 3.0];
    task.targets[3].position_m = Some([2.0, 0.0, 0.3]);
    task.ik.restarts = 2;
    let set = targets(
        &task,
        WorkerPoint {
            h_m: 1.05,
            d_m: 0.6,
        },
    )
    .unwrap();
    let mut planner = HandoverPlanner::sawyer(task).unwrap();
    let solutions = planner.solve(&set).unwrap();
    assert!(solutions[..3].iter().all(|s| s.reachable));
    let exchange = &solutions[3];
    assert!(!exchange.reachable);
    // The Sawyer reaches about 1.26 m: at least 0.7 m short of a target 2 m out.
    assert!(
        exchange.position_error_m > 0.7,
        "{}",
        exchange.position_error_m
    );
    assert!(
        exchange
            .reason
            .as_deref()
            .unwrap_or("")
            .contains("residual")
    );
    match planner.plan(&set, &solutions) {
        Err(HandoverError::Unreachable { target, .. }) => assert_eq!(target, "exchange"),
        other => panic!("expected an unreachable target, got {other:?}"),
    }
}

/// The field and allowed range of a task string's validation error, which names the string's
/// source (`t.toml`) around it; `None` for any other error.
fn invalid_field_in_t_toml(text: &str) -> Option<(String, String)> {
    match TaskDescription::from_toml_str(text, "t.toml") {
        Err(HandoverError::InTaskFile { source_name, cause }) if source_name == "t.toml" => {
            match *cause {
                HandoverError::InvalidTask { field, allowed, .. } => Some((field, allowed)),
                _ => None,
            }
        }
        _ => None,
    }
}

#[test]
fn bad_task_files_name_the_field() {
    let broken = handover::THESIS_TRIAL_TYPE_3_TOML.replace("dwell_s = 18.0", "dwell_s = -1.0");
    let error = TaskDescription::from_toml_str(&broken, "t.toml").unwrap_err();
    assert!(
        error
            .to_string()
            .starts_with("t.toml: task field targets[1].dwell_s is -1"),
        "{error}"
    );
    assert_eq!(
        invalid_field_in_t_toml(&broken).map(|(field, _)| field),
        Some("targets[1].dwell_s".to_owned())
    );
    // The REBA inputs too: a negative load would fail every frame of the recording later, and
    // the search would report only that no frame was left.
    for (load, allowed) in [("-3.0", "[0, 1000]"), ("nan", "a finite number")] {
        let heavy = handover::THESIS_TRIAL_TYPE_3_TOML
            .replace("load_kg = 0.0", &format!("load_kg = {load}"));
        assert_ne!(heavy, handover::THESIS_TRIAL_TYPE_3_TOML);
        assert_eq!(
            invalid_field_in_t_toml(&heavy),
            Some(("reba.load.load_kg".to_owned(), allowed.to_owned())),
            "{load}"
        );
    }
    let unknown = handover::THESIS_TRIAL_TYPE_3_TOML.replace("cycles = 5", "cycles = 5\nspeed = 1");
    let error = TaskDescription::from_toml_str(&unknown, "t.toml").unwrap_err();
    assert!(
        matches!(&error, HandoverError::ParseTask { message, .. } if message.contains("speed")),
        "{error}"
    );
    let both = handover::THESIS_TRIAL_TYPE_3_TOML.replace(
        "z_offset_m = 0.0\n",
        "z_offset_m = 0.0\nposition_m = [0.1, 0.0, 0.2]\n",
    );
    assert_eq!(
        invalid_field_in_t_toml(&both).map(|(field, _)| field),
        Some("targets[1].z_offset_m/position_m".to_owned())
    );
    let short_seed = handover::THESIS_TRIAL_TYPE_3_TOML.replace("-1.1, -1.6, -0.4]", "-1.1]");
    let task = TaskDescription::from_toml_str(&short_seed, "t.toml").unwrap();
    assert!(matches!(
        HandoverPlanner::sawyer(task),
        Err(HandoverError::InvalidTask { field, .. }) if field == "ik.seed_rad"
    ));
}

#[test]
fn cycles_are_bounded_in_the_file_and_in_code() {
    // The bound holds at the file's validation ...
    for (cycles, ok) in [
        ("1", true),
        ("10000", true),
        ("10001", false),
        ("1000000", false),
        ("0", false),
    ] {
        let text =
            handover::THESIS_TRIAL_TYPE_3_TOML.replace("cycles = 5", &format!("cycles = {cycles}"));
        let result = invalid_field_in_t_toml(&text);
        if ok {
            assert_eq!(result, None, "{cycles}");
            assert!(
                TaskDescription::from_toml_str(&text, "t.toml").is_ok(),
                "{cycles}"
            );
        } else {
            assert_eq!(
                result,
                Some((
                    "plan.cycles".to_owned(),
                    format!("[1, {}]", handover::MAX_CYCLES)
                )),
                "{cycles}"
            );
        }
    }
    assert_eq!(handover::MAX_CYCLES, 10_000);
    // ... and for a task built in code, which the planner validates before it plans.
    let mut task = thesis();
    task.plan.cycles = 1_000_000;
    let Err(error) = HandoverPlanner::sawyer(task) else {
        panic!("a task of 1,000,000 cycles was accepted")
    };
    assert_eq!(
        error.to_string(),
        "task field plan.cycles is 1000000, allowed [1, 10000]"
    );
}

/// A practice recording: 1 s bent over (trunk flexed 50°), 1 s upright with the right hand at a
/// known point, 1 s bent over again. The upright second has the lowest REBA.
fn write_recording(path: &std::path::Path, hand: Point3<f64>) {
    let header = synthetic::header(Configuration::FullBody, 60.0, 4);
    let file = std::fs::File::create(path).expect("temporary file");
    let mut writer = Writer::new(
        std::io::BufWriter::new(file),
        &header,
        WriterSettings::default(),
    )
    .expect("writer");
    for index in 0..180u64 {
        let mut pose = SyntheticPose::default();
        if (60..120).contains(&index) {
            pose.right_hand_m = Some(hand);
        } else {
            pose.measured.trunk_flexion_deg = 50.0;
        }
        let frame = synthetic::frame(&header, &pose, index, index as f64 * 1000.0 / 60.0);
        writer.write_frame(&frame).expect("frame written");
    }
    writer.finish().expect("recording finished");
}

#[test]
fn an_mvnx_recording_gives_h_and_d_then_a_plan() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("practice.mvnx");
    // Pelvis at (0, 0, 0.95) facing +x; toes at z = 0.03 (the synthetic stick model).
    write_recording(&path, Point3::new(0.62, -0.2, 1.08));
    let task = thesis();
    let (frame, point) = handover::optimal_worker_point(
        &path,
        &PassSettings::new(
            ScoringSettings::imu_thesis(task.reba),
            OptimalSettings::new(Handedness::Right),
        ),
        &task,
    )
    .unwrap();
    assert!(
        (60..120).contains(&frame.frame_index),
        "{}",
        frame.frame_index
    );
    assert_relative_eq!(point.h_m, 1.08 - 0.03, epsilon = 1e-9);
    assert_relative_eq!(point.d_m, 0.62, epsilon = 1e-9);
    let set = targets(&task, point).unwrap();
    assert_relative_eq!(
        set.targets[1].position_m.as_slice(),
        [1.2 - 0.62, 0.0, 1.05 - 0.92].as_slice(),
        epsilon = 1e-9
    );
    let mut planner = HandoverPlanner::sawyer(task).unwrap();
    let solutions = planner.solve(&set).unwrap();
    assert!(planner.plan(&set, &solutions).is_ok());
    // A missing recording is an error naming it.
    let missing = dir.path().join("missing.mvnx");
    let error = handover::optimal_worker_point(
        &missing,
        &PassSettings::new(
            ScoringSettings::imu_thesis(thesis().reba),
            OptimalSettings::new(Handedness::Right),
        ),
        &thesis(),
    )
    .unwrap_err();
    assert!(error.to_string().contains("missing.mvnx"), "{error}");
}

/// The real MVNX exports the mvnx crate keeps as test data (not written by this project).
fn real(name: &str) -> std::path::PathBuf {
    std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../mvnx/tests/data")
        .join(name)
}

#[test]
fn h_comes_from_the_task_only_where_the_recording_cannot_measure_it() {
    let point = |name: &str, hand_height_m: Option<f64>| {
        let mut task = thesis();
        task.worker_to_robot.hand_height_m = hand_height_m;
        handover::optimal_worker_point(
            &real(name),
            &PassSettings::new(
                ScoringSettings::imu_thesis(task.reba),
                OptimalSettings::new(Handedness::Right),
            ),
            &task,
        )
        .unwrap()
    };
    // Upper body (test_mocap.mvnx): the toe is not tracked, so the task's h is used...
    let (frame, measured) = point("test_mocap.mvnx", Some(1.05));
    assert!(!frame.h_measured);
    assert_eq!(measured.h_m, 1.05);
    // ... and without one, the frame's h, flagged as not measured.
    let (frame, unmeasured) = point("test_mocap.mvnx", None);
    assert!(!frame.h_measured);
    assert_eq!(unmeasured.h_m, frame.h_m);
    assert_eq!(unmeasured.d_m, measured.d_m);
    // Full body (Meri-020.mvnx): the recording's h wins over the task's.
    let (frame, full) = point("Meri-020.mvnx", Some(1.05));
    assert!(frame.h_measured);
    assert_eq!(full.h_m, frame.h_m);
    assert_ne!(full.h_m, 1.05);
    // Out of range in the task: refused when the task is checked.
    let mut task = thesis();
    for bad in [0.0, -1.0, 3.5, f64::NAN] {
        task.worker_to_robot.hand_height_m = Some(bad);
        let error = task.validate().unwrap_err().to_string();
        assert!(error.contains("worker_to_robot.hand_height_m"), "{error}");
    }
}

#[test]
fn handover_takes_the_optimal_frame_of_mvnxs_pass_with_its_window_and_idle_filter() {
    use handover::mvnx::idle::IdleSettings;
    use handover::mvnx::pass::{self, TimeWindow};
    let task = thesis();
    let whole = PassSettings::new(
        ScoringSettings::standard(task.reba),
        OptimalSettings::new(Handedness::Right),
    );
    let (global, _) =
        handover::optimal_worker_point(&real("test_mocap.mvnx"), &whole, &task).unwrap();
    // A window that leaves the whole-recording optimum (t = 0.6 s) out, and the idle filter.
    let window = TimeWindow::new(Some(0.65), Some(1.9)).unwrap();
    assert!(!window.contains(global.time_s), "{}", global.time_s);
    let settings = PassSettings {
        window,
        idle: Some(IdleSettings {
            min_duration_s: 0.3,
            ..IdleSettings::default()
        }),
        ..whole.clone()
    };
    let (frame, point) =
        handover::optimal_worker_point(&real("test_mocap.mvnx"), &settings, &task).unwrap();
    // mvnx's own pass with the same settings (the task's d range is the thesis's [0.5, 0.8]).
    let report = pass::run_file(&real("test_mocap.mvnx"), &settings, &mut pass::NoRows).unwrap();
    assert!(report.idle_frames_dropped > 0);
    let mvnx_frame = report.optimal.unwrap();
    assert_eq!(task.safety.d_range_m, [0.5, 0.8]);
    assert_eq!(frame, mvnx_frame);
    assert_eq!(point.d_m, mvnx_frame.d_unclamped_m);
    assert!(settings.window.contains(frame.time_s));
    assert_ne!(frame.frame_index, global.frame_index);
    // A window without frames is an error naming the recording and why.
    let empty = PassSettings {
        window: TimeWindow::new(Some(100.0), None).unwrap(),
        ..whole
    };
    let error = handover::optimal_worker_point(&real("test_mocap.mvnx"), &empty, &task)
        .unwrap_err()
        .to_string();
    assert!(error.contains("test_mocap.mvnx"), "{error}");
    assert!(
        error.contains("no normal frame lies in the time window"),
        "{error}"
    );
}
