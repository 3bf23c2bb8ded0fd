//! The RULA node with depth-pose's pipeline (`~pipeline:=depth_pose`):
//! `camera/color/camera_info` (`sensor_msgs/CameraInfo`),
//! `camera/aligned_depth_to_color/image_raw` (`sensor_msgs/Image`, realsense-ros's names),
//! `operator/keypoints` (`std_msgs/String`: MMPose JSON, optionally
//! `{"stamp": s, "instances": [...]}`) and `leader/pose` in; `operator/rula`
//! (`diagnostic_msgs/DiagnosticArray`: the full RULA's parts or the reason it is unknown),
//! `operator/rula_score` (`std_msgs/UInt8`, only when known) and `operator/shoulder_pose`
//! (`geometry_msgs/PoseStamped`, `camera_from_shoulder` in the camera's frame, only when
//! known) out, one per keypoints message.

use std::sync::{Arc, Mutex};
use std::time::Duration;

use super::msg::geometry_msgs::PoseStamped;
use super::msg::sensor_msgs::{CameraInfo, Image};
use super::msg::std_msgs::{String as RosString, UInt8};
use super::{
    Level, MasterWatch, Monotonic, Rejections, RosParams, diagnostic_array, now_stamp, pose_input,
    pose_stamped,
};
use crate::gate::{LogThrottle, Stamp};
use crate::rula_depth::{
    CameraInfoInput, DepthImageInput, DepthRulaCore, DepthRulaParams, components, handle_rotation,
    stamped_keypoints, summary,
};

const CAMERA_INFO: &str = "camera/color/camera_info";
const DEPTH: &str = "camera/aligned_depth_to_color/image_raw";
const KEYPOINTS: &str = "operator/keypoints";
const LEADER_POSE: &str = "leader/pose";
const RULA: &str = "operator/rula";
const SCORE: &str = "operator/rula_score";
const SHOULDER: &str = "operator/shoulder_pose";

/// Runs the node; returns the exit code (2 when it refuses to start).
#[must_use]
#[allow(
    clippy::too_many_lines,
    reason = "one subscription per topic, side by side"
)]
pub fn run() -> i32 {
    let params = match DepthRulaParams::from_source(&RosParams) {
        Ok(p) => p,
        Err(e) => {
            rosrust::ros_fatal!("rula (depth_pose) refuses to start: {e}");
            return 2;
        }
    };
    let (rula_pub, score_pub, shoulder_pub) = match (
        rosrust::publish::<super::msg::diagnostic_msgs::DiagnosticArray>(RULA, 100),
        rosrust::publish::<UInt8>(SCORE, 100),
        rosrust::publish::<PoseStamped>(SHOULDER, 100),
    ) {
        (Ok(r), Ok(s), Ok(p)) => (r, s, p),
        (Err(e), _, _) | (_, Err(e), _) | (_, _, Err(e)) => {
            rosrust::ros_fatal!("rula cannot advertise its topics: {e}");
            return 1;
        }
    };
    let core = Arc::new(Mutex::new(DepthRulaCore::new(params)));
    let camera_frame = Arc::new(Mutex::new(String::new()));
    let clock = Monotonic::start();
    let info_sub = {
        let core = Arc::clone(&core);
        let frame = Arc::clone(&camera_frame);
        let rejections = Rejections::default();
        let throttle = Mutex::new(LogThrottle::default());
        rosrust::subscribe(CAMERA_INFO, 2, move |m: CameraInfo| {
            let now = clock.ns();
            let input = CameraInfoInput {
                width: m.width,
                height: m.height,
                distortion_model: &m.distortion_model,
                d: &m.D,
                k: m.K,
            };
            let Ok(mut core) = core.lock() else { return };
            match core.camera_info(&input) {
                Ok(()) => {
                    if let Ok(mut f) = frame.lock() {
                        f.clone_from(&m.header.frame_id);
                    }
                }
                Err(r) => {
                    if let Ok(mut t) = throttle.lock() {
                        rejections.rejected(CAMERA_INFO, &r, &mut t, now);
                    }
                }
            }
        })
    };
    let depth_sub = {
        let core = Arc::clone(&core);
        let rejections = Rejections::default();
        let throttle = Mutex::new(LogThrottle::default());
        rosrust::subscribe(DEPTH, 2, move |m: Image| {
            let now = clock.ns();
            let input = DepthImageInput {
                stamp: Stamp {
                    sec: m.header.stamp.sec,
                    nsec: m.header.stamp.nsec,
                },
                width: m.width,
                height: m.height,
                encoding: &m.encoding,
                is_bigendian: m.is_bigendian != 0,
                step: m.step,
                data: &m.data,
            };
            let Ok(mut core) = core.lock() else { return };
            if let Err(r) = core.depth(&input)
                && let Ok(mut t) = throttle.lock()
            {
                rejections.rejected(DEPTH, &r, &mut t, now);
            }
        })
    };
    let handle_sub = {
        let core = Arc::clone(&core);
        rosrust::subscribe(LEADER_POSE, 10, move |m: PoseStamped| {
            let now = clock.ns();
            let pose = pose_input(&m);
            if let Some(rotation) = handle_rotation(pose.orientation_xyzw)
                && let Ok(mut core) = core.lock()
            {
                core.handle(rotation, now);
            }
        })
    };
    let keypoints_sub = {
        let core = Arc::clone(&core);
        let frame = Arc::clone(&camera_frame);
        let rejections = Rejections::default();
        let throttle = Mutex::new(LogThrottle::default());
        rosrust::subscribe(KEYPOINTS, 10, move |m: RosString| {
            let now = clock.ns();
            let outcome = stamped_keypoints(&m.data, now_stamp()).and_then(|(stamp, json)| {
                let mut core = core
                    .lock()
                    .map_err(|_| crate::gate::Rejection::Implausible {
                        reason: "state lock poisoned".to_owned(),
                    })?;
                core.keypoints(stamp, &json, now).map(|o| (stamp, o))
            });
            let (stamp, outcome) = match outcome {
                Ok(o) => o,
                Err(r) => {
                    if let Ok(mut t) = throttle.lock() {
                        rejections.rejected(KEYPOINTS, &r, &mut t, now);
                    }
                    return;
                }
            };
            let frame_id = frame.lock().map(|f| f.clone()).unwrap_or_default();
            let (level, message) = summary(&outcome);
            let level = match level {
                0 => Level::Ok,
                1 => Level::Warn,
                _ => Level::Error,
            };
            let mut array = diagnostic_array("rula_full", level, message, components(&outcome));
            array.header.stamp = super::to_time(stamp);
            array.header.frame_id.clone_from(&frame_id);
            let _ = rula_pub.send(array);
            if let Some(r) = outcome.full_rula.known() {
                let _ = score_pub.send(UInt8 { data: r.score });
            }
            if let Some(pose) = outcome.camera_from_shoulder.known() {
                let _ = shoulder_pub.send(pose_stamped(pose, &frame_id, stamp));
            }
        })
    };
    let (Ok(a), Ok(b), Ok(c), Ok(d)) = (info_sub, depth_sub, handle_sub, keypoints_sub) else {
        rosrust::ros_fatal!("rula cannot subscribe to its inputs");
        return 1;
    };
    rosrust::ros_info!(
        "rula (depth_pose): scoring {KEYPOINTS} with {DEPTH}, {CAMERA_INFO} and {LEADER_POSE}"
    );
    MasterWatch::new().run(
        Duration::from_millis(500),
        || {
            let r = rosrust::publish::<super::msg::diagnostic_msgs::DiagnosticArray>(RULA, 100)?;
            let s = rosrust::publish::<UInt8>(SCORE, 100)?;
            let p = rosrust::publish::<PoseStamped>(SHOULDER, 100)?;
            Ok(vec![Box::new(r), Box::new(s), Box::new(p)])
        },
        || true,
    );
    drop((a, b, c, d));
    0
}
