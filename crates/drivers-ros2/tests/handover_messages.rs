//! The handover node's messages for updates of handover's follower on the thesis's task:
//! target positions by the thesis's placement (x = min(1.2 - d, 0.85), z = h - 0.92 + offset),
//! quaternions normalised, and the status levels of the ROS 1 node.

use drivers_ros2::handover::{StreamCounts, status_msg, targets_msg};
use drivers_ros2::msg::{DiagnosticArray, Time};
use handover::{FollowSettings, HandoverPlanner, TargetFollower, TaskDescription, WorkerPoint};

fn follower() -> TargetFollower {
    let task = TaskDescription::thesis_trial_type_3().expect("the thesis task");
    let settings = FollowSettings {
        hysteresis_m: 0.03,
        max_speed_m_per_s: 0.05,
        stale_after_s: 0.5,
    };
    let planner = HandoverPlanner::sawyer(task).expect("the Sawyer planner");
    TargetFollower::new(planner, settings).expect("the follower")
}

fn value<'a>(d: &'a DiagnosticArray, key: &str) -> &'a str {
    &d.status[0]
        .values
        .iter()
        .find(|kv| kv.key == key)
        .unwrap_or_else(|| panic!("no {key}"))
        .value
}

#[test]
fn targets_follow_the_thesis_placement_in_the_frame() {
    let mut f = follower();
    let stamp = Time::from_nanos(1_500_000_000);
    let update = f
        .update(
            0.0,
            Some(WorkerPoint {
                h_m: 1.05,
                d_m: 0.6,
            }),
        )
        .unwrap();
    let m = targets_msg(&update, "base", stamp).expect("targets");
    assert_eq!(m.header.frame_id, "base");
    assert_eq!(m.header.stamp, stamp);
    // bottom, center, top at the worker's point, the exchange pose fixed (the task's order).
    let z_center = 1.05 - 0.92;
    let expected = [
        [0.6, 0.0, z_center + 0.475],
        [0.6, 0.0, z_center],
        [0.6, 0.0, z_center - 0.475],
        [0.198, -0.419, 0.275],
    ];
    assert_eq!(m.poses.len(), 4);
    for (p, want) in m.poses.iter().zip(expected) {
        let got = [p.position.x, p.position.y, p.position.z];
        for (g, w) in got.iter().zip(want) {
            assert!((g - w).abs() < 1e-9, "{got:?} != {want:?}");
        }
        let q = &p.orientation;
        let norm = (q.x * q.x + q.y * q.y + q.z * q.z + q.w * q.w).sqrt();
        assert!((norm - 1.0).abs() < 1e-12);
    }
    // (1, 0, 1, 0) as printed in the task.
    let h = std::f64::consts::FRAC_1_SQRT_2;
    let q = &m.poses[0].orientation;
    assert!((q.x - h).abs() < 1e-12 && q.y.abs() < 1e-12 && (q.z - h).abs() < 1e-12);

    let counts = StreamCounts {
        datagrams: 7,
        dropped: 2,
        unknown_type: 1,
    };
    let s = status_msg(&update, counts, "/cell/handover", stamp);
    assert_eq!(s.status.len(), 1);
    assert_eq!(s.status[0].name, "handover");
    assert_eq!(s.status[0].hardware_id, "/cell/handover");
    assert_eq!(s.status[0].level, 0, "{:?}", s.status[0]);
    assert_eq!(value(&s, "input_h_d_m"), "1.0500 0.6000");
    assert_eq!(value(&s, "datagrams"), "7");
    assert_eq!(value(&s, "dropped"), "2");
    assert_eq!(value(&s, "unknown_type"), "1");

    // No sample for longer than stale_after_s: holding (WARN), the held targets republished.
    let held = f.update(1.0, None).unwrap();
    let s = status_msg(&held, counts, "/cell/handover", stamp);
    assert_eq!(value(&s, "state"), "holding");
    assert_eq!(s.status[0].level, 1);
    assert_eq!(targets_msg(&held, "base", stamp).unwrap().poses, m.poses);
}

#[test]
fn no_targets_before_the_first_sample() {
    let update = follower().update(0.0, None).unwrap();
    assert!(targets_msg(&update, "base", Time::from_nanos(0)).is_none());
    let s = status_msg(
        &update,
        StreamCounts::default(),
        "/handover",
        Time::from_nanos(0),
    );
    assert_eq!(s.status[0].level, 1);
    assert_eq!(value(&s, "input_h_d_m"), "none");
}
