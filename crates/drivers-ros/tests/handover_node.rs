//! The handover node's ROS-free core: its parameters, and datagrams of a streamed worker who
//! lowers and draws in the hand moving the published targets within the speed limit.
#![allow(clippy::unwrap_used, reason = "tests")]

use drivers_ros::handover_node::{HandoverCore, HandoverParams, target_poses};
use drivers_ros::params::{MapParams, ParamValue};
use handover::TaskDescription;
use handover::mvnx::Configuration;
use handover::mvnx::nalgebra::Point3;
use handover::mvnx::synthetic::{self, SyntheticPose};
use mvn_stream::{Encoder, EncoderSettings};

fn params() -> MapParams {
    MapParams::new()
        .with("~task", ParamValue::String("thesis.toml".to_owned()))
        .with("~scoring", ParamValue::String("standard".to_owned()))
        .with("~optimal_window_s", ParamValue::Double(0.5))
}

#[test]
fn parameters_have_defaults_and_ranges() {
    let p = HandoverParams::from_source(&params()).unwrap();
    assert_eq!((p.port, p.character, p.bind.as_str()), (9763, 0, "0.0.0.0"));
    assert!(p.standard_scoring);
    let missing = HandoverParams::from_source(&MapParams::new()).unwrap_err();
    assert!(missing.to_string().contains("~task"), "{missing}");
    let bad =
        HandoverParams::from_source(&params().with("~port", ParamValue::Int(70_000))).unwrap_err();
    assert!(bad.to_string().contains("~port"), "{bad}");
    let bad =
        HandoverParams::from_source(&params().with("~max_speed_m_per_s", ParamValue::Double(2.0)))
            .unwrap_err();
    assert!(bad.to_string().contains("~max_speed_m_per_s"), "{bad}");
}

#[test]
fn a_streamed_worker_moves_the_targets_at_most_at_the_limit() {
    let p = HandoverParams::from_source(&params()).unwrap();
    let mut core = HandoverCore::new(&p, TaskDescription::thesis_trial_type_3().unwrap()).unwrap();
    let header = synthetic::header(Configuration::FullBody, 60.0, 4);
    let encoder = Encoder::new(&header, EncoderSettings::default()).unwrap();
    let mut poses = Vec::new();
    let mut datagrams = Vec::new();
    for i in 0..480u32 {
        let mut pose = SyntheticPose::default();
        let (shoulder, hand) = if i < 120 {
            (60.0, Point3::new(0.70, -0.2, 1.20))
        } else {
            (10.0, Point3::new(0.55, -0.2, 1.05))
        };
        pose.measured.right_arm.shoulder_flexion_deg = shoulder;
        pose.right_hand_m = Some(hand);
        let t_s = f64::from(i) / 60.0;
        let frame = synthetic::frame(&header, &pose, u64::from(i), t_s * 1000.0);
        datagrams.clear();
        encoder.frame_datagrams(&frame, i, &mut datagrams).unwrap();
        for d in &datagrams {
            core.datagram(d);
        }
        core.datagram(b"MXTP99 not a datagram of any decoded type");
        if i % 6 == 5 {
            poses.push((t_s, target_poses(&core.update(t_s).unwrap())));
        }
    }
    assert!(core.dropped() > 0);
    let first = &poses[0].1;
    let last = &poses.last().unwrap().1;
    assert_eq!(first.len(), 4);
    // The board's centre target went down and toward the worker's side by the hand's change
    // (0.15 m each: the 6 s after the change are enough for the 0.21 m at 0.05 m/s).
    assert!(
        (first[1].0[2] - last[1].0[2] - 0.15).abs() < 0.01,
        "{first:?} {last:?}"
    );
    assert!(
        (last[1].0[0] - first[1].0[0] - 0.15).abs() < 0.01,
        "{first:?} {last:?}"
    );
    for w in poses.windows(2) {
        let dt = w[1].0 - w[0].0;
        for (a, b) in w[0].1.iter().zip(&w[1].1) {
            let d = (0..3)
                .map(|k| (b.0[k] - a.0[k]).powi(2))
                .sum::<f64>()
                .sqrt();
            assert!(d <= 0.05 * dt + 1e-9, "{d} m in {dt} s");
            // Unit quaternions for ROS.
            let n: f64 = b.1.iter().map(|q| q * q).sum();
            assert!((n - 1.0).abs() < 1e-12);
        }
    }
}
