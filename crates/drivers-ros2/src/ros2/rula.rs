//! The RULA node (`pipeline: depth_pose`: depth-pose's pipeline, [`crate::rula_depth`], on
//! `camera/color/camera_info`, `camera/aligned_depth_to_color/image_raw`, `operator/keypoints`
//! and `leader/pose`; `operator/shoulder_pose` out besides the two below). Otherwise:
//! `operator/arm_keypoints` (`geometry_msgs/PoseArray`: shoulder, elbow, wrist)
//! and `leader/pose` (`PoseStamped`) in, through drivers-ros's `RulaCore` ([`crate::rula`]);
//! `operator/rula` (`diagnostic_msgs/DiagnosticArray` with every component) and
//! `operator/rula_score` (`std_msgs/UInt8`) out, one per keypoints message, as the ROS 1 node;
//! the rejection counters on `/diagnostics` every 0.5 s.

use std::time::{Duration, Instant};

use drivers_ros::gate::{LogDecision, LogThrottle, Stamp};
use drivers_ros::rula_node::RulaParams;
use ros2_client::{Publisher, Subscription};

use super::{Setup, drain, log, now};
use crate::msg::{self, type_names as ty};
use crate::rula::{RulaQos, RulaRun};
use crate::rula_depth::{DepthRulaQos, DepthRulaRun};

const KEYPOINTS: &str = "operator/arm_keypoints";
const LEADER_POSE: &str = "leader/pose";
const RULA: &str = "operator/rula";
const SCORE: &str = "operator/rula_score";
const MAX_TAKE: usize = 1000;
const CAMERA_INFO: &str = "camera/color/camera_info";
const DEPTH: &str = "camera/aligned_depth_to_color/image_raw";
const MMPOSE_KEYPOINTS: &str = "operator/keypoints";
const SHOULDER: &str = "operator/shoulder_pose";

/// Runs the RULA node; returns the exit code (0 after a clean shutdown, 2 when it refuses
/// to start).
#[must_use]
pub fn run() -> i32 {
    super::run_node("rula", run_with)
}

fn run_with(s: &mut Setup) -> Result<(), String> {
    // `pipeline: depth_pose` scores the camera's depth and MMPose keypoints with depth-pose
    // (the full RULA and the shoulder pose); the default, `arm_keypoints`, the arm-only RULA.
    if drivers_ros::params::choice(&s.params, "~pipeline", &["arm_keypoints", "depth_pose"])
        .map_err(|e| e.to_string())?
        == "depth_pose"
    {
        return run_depth(s);
    }
    let params = RulaParams::from_source(&s.params).map_err(|e| e.to_string())?;
    let qos = RulaQos::from_source(&s.params).map_err(|e| e.to_string())?;
    let full_name = format!("{}/{}", s.ns.trim_end_matches('/'), s.name);
    let mut run = RulaRun::new(&params, &full_name).map_err(|e| e.to_string())?;
    let keypoints: Subscription<msg::PoseArray> =
        s.subscription(KEYPOINTS, ty::POSE_ARRAY, qos.keypoints)?;
    let leader: Subscription<msg::PoseStamped> =
        s.subscription(LEADER_POSE, ty::POSE_STAMPED, qos.leader)?;
    let rula_pub: Publisher<msg::DiagnosticArray> =
        s.publisher(RULA, ty::DIAGNOSTIC_ARRAY, qos.rula)?;
    let score_pub: Publisher<msg::UInt8> = s.publisher(SCORE, ty::UINT8, qos.rula_score)?;
    let diagnostics: Publisher<msg::DiagnosticArray> =
        s.publisher("/diagnostics", ty::DIAGNOSTIC_ARRAY, qos.diagnostics)?;
    log(
        "INFO",
        &s.name,
        &format!(
            "scoring keypoints in {:?} ({:?} arm) with the handle rotation from {:?} poses, \
             at most {} s old",
            params.keypoints_frame, params.side, params.leader_frame, params.handle_timeout_s
        ),
    );
    let epoch = Instant::now();
    let ns_since = |t: Instant| u64::try_from(t.duration_since(epoch).as_nanos()).unwrap_or(0);
    let mut throttle = LogThrottle::default();
    let mut unknown_said = false;
    let mut next_diagnostics = Instant::now();
    while s.is_running() {
        let received = Stamp::from_nanos(now().as_nanos());
        let mut rejected = Vec::new();
        drain(&leader, MAX_TAKE, |m| {
            if let Err(r) = run.leader(&m, received, ns_since(Instant::now())) {
                rejected.push(format!("{LEADER_POSE} rejected: {r}"));
            }
        });
        drain(&keypoints, MAX_TAKE, |m| {
            match run.keypoints(&m, ns_since(Instant::now())) {
                Ok(out) => {
                    match out.score {
                        Some(score) => {
                            unknown_said = false;
                            let _ = score_pub.publish(score);
                        }
                        None if !unknown_said => {
                            unknown_said = true;
                            log(
                                "WARN",
                                &s.name,
                                &format!(
                                    "wrist scores unknown ({}): no score published",
                                    out.rula.status[0].message
                                ),
                            );
                        }
                        None => {}
                    }
                    let _ = rula_pub.publish(out.rula);
                }
                Err(r) => rejected.push(format!("{KEYPOINTS} rejected: {r}")),
            }
        });
        end_cycle(
            &mut throttle,
            &s.name,
            rejected,
            || ns_since(Instant::now()),
            &mut next_diagnostics,
            || {
                let _ = diagnostics.publish(run.diagnostics(now()));
            },
        );
    }
    log("INFO", &s.name, "shutting down");
    Ok(())
}

/// The end of a loop's cycle: its rejection lines written through the throttle (with how many
/// it suppressed before the next one it writes), `/diagnostics` published when due (every
/// 0.5 s), a 1 ms sleep.
fn end_cycle(
    throttle: &mut LogThrottle,
    name: &str,
    rejected: Vec<String>,
    now_ns: impl Fn() -> u64,
    next_diagnostics: &mut Instant,
    publish_diagnostics: impl FnOnce(),
) {
    for line in rejected {
        match throttle.decide(now_ns()) {
            LogDecision::Write => log("WARN", name, &line),
            LogDecision::WriteAfterSuppressed { suppressed } => {
                log(
                    "WARN",
                    name,
                    &format!("{suppressed} rejection lines suppressed"),
                );
                log("WARN", name, &line);
            }
            LogDecision::Suppress => {}
        }
    }
    if Instant::now() >= *next_diagnostics {
        *next_diagnostics += Duration::from_millis(500);
        publish_diagnostics();
    }
    std::thread::sleep(Duration::from_millis(1));
}

/// The depth-pose pipeline ([`crate::rula_depth`]): each loop takes the camera info, the depth
/// images and the handle poses before the keypoints, so that a keypoints message is paired with
/// the newest depth image that arrived before it.
#[allow(
    clippy::too_many_lines,
    reason = "one subscription per topic, side by side"
)]
fn run_depth(s: &mut Setup) -> Result<(), String> {
    let params = drivers_ros::rula_depth::DepthRulaParams::from_source(&s.params)
        .map_err(|e| e.to_string())?;
    let qos = DepthRulaQos::from_source(&s.params).map_err(|e| e.to_string())?;
    let full_name = format!("{}/{}", s.ns.trim_end_matches('/'), s.name);
    let side = params.side;
    let mut run = DepthRulaRun::new(params, &full_name);
    let info: Subscription<msg::CameraInfo> =
        s.subscription(CAMERA_INFO, ty::CAMERA_INFO, qos.camera_info)?;
    let depth: Subscription<msg::Image> = s.subscription(DEPTH, ty::IMAGE, qos.depth)?;
    let keypoints: Subscription<msg::StringMsg> =
        s.subscription(MMPOSE_KEYPOINTS, ty::STRING, qos.node.keypoints)?;
    let leader: Subscription<msg::PoseStamped> =
        s.subscription(LEADER_POSE, ty::POSE_STAMPED, qos.node.leader)?;
    let rula_pub: Publisher<msg::DiagnosticArray> =
        s.publisher(RULA, ty::DIAGNOSTIC_ARRAY, qos.node.rula)?;
    let score_pub: Publisher<msg::UInt8> = s.publisher(SCORE, ty::UINT8, qos.node.rula_score)?;
    let shoulder_pub: Publisher<msg::PoseStamped> =
        s.publisher(SHOULDER, ty::POSE_STAMPED, qos.shoulder_pose)?;
    let diagnostics: Publisher<msg::DiagnosticArray> =
        s.publisher("/diagnostics", ty::DIAGNOSTIC_ARRAY, qos.node.diagnostics)?;
    log(
        "INFO",
        &s.name,
        &format!(
            "depth_pose: scoring {MMPOSE_KEYPOINTS} with {DEPTH} and {CAMERA_INFO} \
             ({side:?} arm), the handle rotation from {LEADER_POSE}"
        ),
    );
    let epoch = Instant::now();
    let ns_since = |t: Instant| u64::try_from(t.duration_since(epoch).as_nanos()).unwrap_or(0);
    let mut throttle = LogThrottle::default();
    let mut next_diagnostics = Instant::now();
    while s.is_running() {
        let received = Stamp::from_nanos(now().as_nanos());
        let mut rejected = Vec::new();
        drain(&info, MAX_TAKE, |m| {
            if let Err(r) = run.camera_info(&m) {
                rejected.push(format!("{CAMERA_INFO} rejected: {r}"));
            }
        });
        drain(&depth, MAX_TAKE, |m| {
            if let Err(r) = run.depth(&m) {
                rejected.push(format!("{DEPTH} rejected: {r}"));
            }
        });
        drain(&leader, MAX_TAKE, |m| {
            if let Err(r) = run.leader(&m, ns_since(Instant::now())) {
                rejected.push(format!("{LEADER_POSE} rejected: {r}"));
            }
        });
        drain(&keypoints, MAX_TAKE, |m| {
            match run.keypoints(&m, received, ns_since(Instant::now())) {
                Ok(out) => {
                    if let Some(score) = out.score {
                        let _ = score_pub.publish(score);
                    }
                    if let Some(pose) = out.shoulder_pose {
                        let _ = shoulder_pub.publish(pose);
                    }
                    let _ = rula_pub.publish(out.rula);
                }
                Err(r) => rejected.push(format!("{MMPOSE_KEYPOINTS} rejected: {r}")),
            }
        });
        end_cycle(
            &mut throttle,
            &s.name,
            rejected,
            || ns_since(Instant::now()),
            &mut next_diagnostics,
            || {
                let _ = diagnostics.publish(run.diagnostics(now()));
            },
        );
    }
    log("INFO", &s.name, "shutting down");
    Ok(())
}
