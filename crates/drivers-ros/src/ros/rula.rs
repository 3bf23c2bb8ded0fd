//! The RULA node: `operator/arm_keypoints` (`geometry_msgs/PoseArray`: shoulder, elbow, wrist)
//! and `leader/pose` in; `operator/rula` (`diagnostic_msgs/DiagnosticArray` with every
//! component) and `operator/rula_score` (`std_msgs/UInt8`) out, one per keypoints message.

use std::sync::{Arc, Mutex};
use std::time::Duration;

use super::msg::geometry_msgs::{PoseArray, PoseStamped};
use super::msg::std_msgs::UInt8;
use super::{
    Level, MasterWatch, Monotonic, Rejections, RosParams, diagnostic_array, now_stamp, pose_input,
};
use crate::gate::{LogThrottle, Stamp};
use crate::rula_node::{KeypointsInput, RulaCore, RulaOutcome, RulaParams, components};

const KEYPOINTS: &str = "operator/arm_keypoints";
const LEADER_POSE: &str = "leader/pose";
const RULA: &str = "operator/rula";
const SCORE: &str = "operator/rula_score";

/// Runs the RULA node; returns the exit code (2 when it refuses to start).
#[must_use]
pub fn run() -> i32 {
    super::init_node("rula");
    // `~pipeline:=depth_pose` scores the camera's depth and keypoints with depth-pose (the full
    // RULA and the shoulder pose); the default, `arm_keypoints`, the arm-only RULA below.
    match crate::params::choice(&RosParams, "~pipeline", &["arm_keypoints", "depth_pose"]) {
        Ok("depth_pose") => return super::rula_depth::run(),
        Ok(_) => {}
        Err(e) => {
            rosrust::ros_fatal!("rula refuses to start: {e}");
            return 2;
        }
    }
    let core = match RulaParams::from_source(&RosParams).and_then(|p| RulaCore::new(&p)) {
        Ok(c) => c,
        Err(e) => {
            rosrust::ros_fatal!("rula refuses to start: {e}");
            return 2;
        }
    };
    let (rula_pub, score_pub) = match (
        rosrust::publish::<super::msg::diagnostic_msgs::DiagnosticArray>(RULA, 100),
        rosrust::publish::<UInt8>(SCORE, 100),
    ) {
        (Ok(r), Ok(s)) => (r, s),
        (Err(e), _) | (_, Err(e)) => {
            rosrust::ros_fatal!("rula cannot advertise its topics: {e}");
            return 1;
        }
    };
    let core = Arc::new(Mutex::new(core));
    let clock = Monotonic::start();
    let handle_sub = {
        let core = Arc::clone(&core);
        let rejections = Rejections::default();
        let throttle = Mutex::new(LogThrottle::default());
        rosrust::subscribe(LEADER_POSE, 10, move |m: PoseStamped| {
            let now = clock.ns();
            let Ok(mut core) = core.lock() else { return };
            if let Err(r) = core.handle(&pose_input(&m), now_stamp(), now)
                && let Ok(mut t) = throttle.lock()
            {
                rejections.rejected(LEADER_POSE, &r, &mut t, now);
            }
        })
    };
    let keypoints_sub = {
        let core = Arc::clone(&core);
        let rejections = Rejections::default();
        let throttle = Mutex::new(LogThrottle::default());
        let unknown_said = std::sync::atomic::AtomicBool::new(false);
        rosrust::subscribe(KEYPOINTS, 10, move |m: PoseArray| {
            let now = clock.ns();
            let points: Vec<[f64; 3]> = m
                .poses
                .iter()
                .map(|p| [p.position.x, p.position.y, p.position.z])
                .collect();
            let input = KeypointsInput {
                stamp: Stamp {
                    sec: m.header.stamp.sec,
                    nsec: m.header.stamp.nsec,
                },
                frame_id: &m.header.frame_id,
                points_m: &points,
            };
            let outcome = match core.lock() {
                Ok(mut core) => core.keypoints(&input, now),
                Err(_) => return,
            };
            match outcome {
                Ok(RulaOutcome::Scored(r)) => {
                    unknown_said.store(false, std::sync::atomic::Ordering::Relaxed);
                    let level = match r.score {
                        0..=2 => Level::Ok,
                        3..=4 => Level::Warn,
                        _ => Level::Error,
                    };
                    let mut array = diagnostic_array(
                        "rula_arm",
                        level,
                        format!("arm-only RULA {}", r.score),
                        components(&r),
                    );
                    array.header.stamp = m.header.stamp;
                    array.header.frame_id = m.header.frame_id.clone();
                    let _ = rula_pub.send(array);
                    let _ = score_pub.send(UInt8 { data: r.score });
                }
                Ok(RulaOutcome::HandleUnknown { age_s }) => {
                    let why = age_s.map_or_else(
                        || "no leader pose received yet".to_owned(),
                        |a| format!("newest leader pose is {a:.3} s old"),
                    );
                    if !unknown_said.swap(true, std::sync::atomic::Ordering::Relaxed) {
                        rosrust::ros_warn!(
                            "rula: wrist scores unknown ({why}): no score published"
                        );
                    }
                    let mut array = diagnostic_array(
                        "rula_arm",
                        Level::Warn,
                        format!("score unknown: {why}"),
                        Vec::new(),
                    );
                    array.header.stamp = m.header.stamp;
                    let _ = rula_pub.send(array);
                }
                Err(r) => {
                    if let Ok(mut t) = throttle.lock() {
                        rejections.rejected(KEYPOINTS, &r, &mut t, now);
                    }
                }
            }
        })
    };
    let (Ok(handle_sub), Ok(keypoints_sub)) = (handle_sub, keypoints_sub) else {
        rosrust::ros_fatal!("rula cannot subscribe to {KEYPOINTS} and {LEADER_POSE}");
        return 1;
    };
    rosrust::ros_info!("rula: scoring {KEYPOINTS} with the handle rotation from {LEADER_POSE}");
    MasterWatch::new().run(
        Duration::from_millis(500),
        || {
            let r = rosrust::publish::<super::msg::diagnostic_msgs::DiagnosticArray>(RULA, 100)?;
            let s = rosrust::publish::<UInt8>(SCORE, 100)?;
            let a = rosrust::subscribe(KEYPOINTS, 1, |_: PoseArray| {})?;
            let b = rosrust::subscribe(LEADER_POSE, 1, |_: PoseStamped| {})?;
            Ok(vec![Box::new(r), Box::new(s), Box::new(a), Box::new(b)])
        },
        || true,
    );
    drop((handle_sub, keypoints_sub));
    0
}
