//! The RULA node's depth-pose pipeline (`pipeline: depth_pose`) without ROS 2: drivers-ros's
//! `DepthRulaCore` between ROS 2 messages, as the ROS 1 node runs it.
//!
//! In: `camera/color/camera_info` (`sensor_msgs/CameraInfo`, `k`/`d`),
//! `camera/aligned_depth_to_color/image_raw` (`sensor_msgs/Image`: `16UC1`/`mono16` in
//! millimetres, `32FC1` in metres), `operator/keypoints` (`std_msgs/String`: MMPose JSON of
//! one image, or `{"stamp": s, "instances": [...]}`) and `leader/pose` (the handle's yaw and
//! roll give the wrist terms). Out, one per accepted keypoints message: `operator/rula`
//! (`diagnostic_msgs/DiagnosticArray`, status `rula_full`: the full RULA with every part, or
//! `unknown` with depth-pose's reason), `operator/rula_score` (`std_msgs/UInt8`, when known)
//! and `operator/shoulder_pose` (`geometry_msgs/PoseStamped`, `camera_from_shoulder` in the
//! camera's frame, when known: what places the EW). Rejected messages are counted and
//! reported on `/diagnostics`.

use drivers_ros::gate::{Rejection, Stamp};
use drivers_ros::params::ParamSource;
use drivers_ros::rula_depth::{
    CameraInfoInput, DepthImageInput, DepthRulaCore, DepthRulaParams, components, handle_rotation,
    stamped_keypoints, summary,
};

use crate::Error;
use crate::msg;
use crate::node::{counter_values, diagnostics_header, gate_stamp, status_array};
use crate::qos::TopicQos;
use crate::rula::RulaQos;

/// The name of the node's status in its `DiagnosticArray`s.
const STATUS_NAME: &str = "rula_full";

/// The depth pipeline's QoS (`qos.<key>.*`): the arm-only node's topics with their keys and
/// defaults ([`RulaQos`]: `keypoints` and `leader` sensor data, `rula`, `rula_score` and
/// `diagnostics` reliable), and `camera_info` and `depth` sensor data (best effort, as
/// realsense-ros publishes its streams), `shoulder_pose` reliable.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct DepthRulaQos {
    /// `camera/color/camera_info`.
    pub camera_info: TopicQos,
    /// `camera/aligned_depth_to_color/image_raw`.
    pub depth: TopicQos,
    /// `operator/keypoints` (key `keypoints`), `leader/pose`, `operator/rula`,
    /// `operator/rula_score` and `/diagnostics`: the arm-only node's table.
    pub node: RulaQos,
    /// `operator/shoulder_pose`.
    pub shoulder_pose: TopicQos,
}

impl DepthRulaQos {
    /// Reads and validates the QoS parameters (`camera_info`, `depth`, then the arm-only
    /// node's, then `shoulder_pose`).
    ///
    /// # Errors
    ///
    /// [`Error::Core`] naming the first bad parameter.
    pub fn from_source(p: &dyn ParamSource) -> Result<Self, Error> {
        Ok(Self {
            camera_info: TopicQos::from_params(p, "camera_info", TopicQos::SENSOR)?,
            depth: TopicQos::from_params(p, "depth", TopicQos::SENSOR)?,
            node: RulaQos::from_source(p)?,
            shoulder_pose: TopicQos::from_params(p, "shoulder_pose", TopicQos::COMMAND)?,
        })
    }
}

/// Counters, reported on `/diagnostics`.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct DepthRulaCounts {
    /// Keypoints messages whose full RULA is known.
    pub scored: u64,
    /// Keypoints messages answered with an unknown full RULA (its reason on `operator/rula`).
    pub unknown: u64,
    /// Keypoints messages refused (no intrinsics or depth yet, a stale depth image, not
    /// MMPose JSON).
    pub keypoints_rejected: u64,
    /// `CameraInfo` messages refused.
    pub camera_info_rejected: u64,
    /// Depth images refused.
    pub depth_rejected: u64,
    /// Leader poses whose orientation is not a unit quaternion.
    pub leader_rejected: u64,
}

/// What one accepted keypoints message gives.
#[derive(Debug, Clone, PartialEq)]
pub struct DepthRulaMessages {
    /// For `operator/rula`.
    pub rula: msg::DiagnosticArray,
    /// For `operator/rula_score` (`None`: the full RULA is unknown).
    pub score: Option<msg::UInt8>,
    /// For `operator/shoulder_pose` (`None`: the shoulder pose is unknown).
    pub shoulder_pose: Option<msg::PoseStamped>,
}

/// The depth pipeline between messages.
#[derive(Debug)]
pub struct DepthRulaRun {
    core: DepthRulaCore,
    hardware_id: String,
    camera_frame: String,
    counts: DepthRulaCounts,
}

impl DepthRulaRun {
    /// A pipeline named `hardware_id` (the node's full name).
    #[must_use]
    pub fn new(params: DepthRulaParams, hardware_id: &str) -> Self {
        Self {
            core: DepthRulaCore::new(params),
            hardware_id: hardware_id.to_owned(),
            camera_frame: String::new(),
            counts: DepthRulaCounts::default(),
        }
    }

    /// The counters so far.
    #[must_use]
    pub fn counts(&self) -> DepthRulaCounts {
        self.counts
    }

    /// Takes a `CameraInfo`.
    ///
    /// # Errors
    ///
    /// The [`Rejection`] (counted); the message is ignored.
    pub fn camera_info(&mut self, m: &msg::CameraInfo) -> Result<(), Rejection> {
        let input = CameraInfoInput {
            width: m.width,
            height: m.height,
            distortion_model: &m.distortion_model,
            d: &m.d,
            k: m.k,
        };
        self.core
            .camera_info(&input)
            .inspect_err(|_| self.counts.camera_info_rejected += 1)?;
        self.camera_frame.clone_from(&m.header.frame_id);
        Ok(())
    }

    /// Takes a depth image.
    ///
    /// # Errors
    ///
    /// The [`Rejection`] (counted); the previous image is kept.
    pub fn depth(&mut self, m: &msg::Image) -> Result<(), Rejection> {
        let input = DepthImageInput {
            stamp: gate_stamp(m.header.stamp),
            width: m.width,
            height: m.height,
            encoding: &m.encoding,
            is_bigendian: m.is_bigendian != 0,
            step: m.step,
            data: &m.data,
        };
        self.core
            .depth(&input)
            .inspect_err(|_| self.counts.depth_rejected += 1)
    }

    /// Takes a `leader/pose` that arrived at `arrived_ns` (monotonic).
    ///
    /// # Errors
    ///
    /// [`Rejection::Implausible`] (counted) for an orientation that is not a unit quaternion.
    pub fn leader(&mut self, m: &msg::PoseStamped, arrived_ns: u64) -> Result<(), Rejection> {
        let q = m.pose.orientation;
        match handle_rotation([q.x, q.y, q.z, q.w]) {
            Some(r) => {
                self.core.handle(r, arrived_ns);
                Ok(())
            }
            None => {
                self.counts.leader_rejected += 1;
                Err(Rejection::Implausible {
                    reason: format!(
                        "orientation ({}, {}, {}, {}) is not a unit quaternion",
                        q.x, q.y, q.z, q.w
                    ),
                })
            }
        }
    }

    /// Scores one `operator/keypoints` message that arrived at `received` (wall clock, the
    /// stamp of plain MMPose JSON) and `now_ns` (monotonic).
    ///
    /// # Errors
    ///
    /// The [`Rejection`] (counted); nothing is published for it.
    pub fn keypoints(
        &mut self,
        m: &msg::StringMsg,
        received: Stamp,
        now_ns: u64,
    ) -> Result<DepthRulaMessages, Rejection> {
        let (at, outcome) = stamped_keypoints(&m.data, received)
            .and_then(|(at, json)| self.core.keypoints(at, &json, now_ns).map(|o| (at, o)))
            .inspect_err(|_| self.counts.keypoints_rejected += 1)?;
        let header = msg::Header {
            stamp: msg::Time {
                sec: i32::try_from(at.sec).unwrap_or(i32::MAX),
                nanosec: at.nsec,
            },
            frame_id: self.camera_frame.clone(),
        };
        let (level, message) = summary(&outcome);
        let score = outcome
            .full_rula
            .known()
            .map(|r| msg::UInt8 { data: r.score });
        if score.is_some() {
            self.counts.scored += 1;
        } else {
            self.counts.unknown += 1;
        }
        let shoulder_pose = outcome
            .camera_from_shoulder
            .known()
            .map(|p| msg::PoseStamped {
                header: header.clone(),
                pose: msg::Pose::from_isometry(p),
            });
        Ok(DepthRulaMessages {
            rula: status_array(
                STATUS_NAME,
                &self.hardware_id,
                header,
                level,
                message,
                components(&outcome),
            ),
            score,
            shoulder_pose,
        })
    }

    /// The node's `/diagnostics`: the counters.
    #[must_use]
    pub fn diagnostics(&self, stamp: msg::Time) -> msg::DiagnosticArray {
        let c = self.counts;
        let rejected =
            c.keypoints_rejected + c.camera_info_rejected + c.depth_rejected + c.leader_rejected;
        let values = [
            ("scored", c.scored),
            ("score_unknown", c.unknown),
            ("rejected_keypoints", c.keypoints_rejected),
            ("rejected_camera_info", c.camera_info_rejected),
            ("rejected_depth", c.depth_rejected),
            ("rejected_leader_poses", c.leader_rejected),
        ];
        status_array(
            STATUS_NAME,
            &self.hardware_id,
            diagnostics_header(stamp),
            u8::from(rejected > 0),
            format!(
                "{} scored, {} unknown, {rejected} messages rejected",
                c.scored, c.unknown
            ),
            counter_values(&values),
        )
    }
}

#[cfg(test)]
mod tests {
    use depth_pose::synthetic::{Operator, RenderSettings, Scene, Stance};
    use depth_pose::{LiveSettings, Side};
    use drivers_ros::params::MapParams;

    use super::*;

    fn time(sec: i32, nanosec: u32) -> msg::Time {
        msg::Time { sec, nanosec }
    }

    /// A rendered frame as the ROS 2 messages a node receives: the full RULA and the shoulder
    /// pose come out, stamped with the keypoints' stamp and the camera's frame; a stale depth
    /// image and a bad quaternion are refused and counted.
    #[test]
    fn ros2_messages_give_the_full_rula_and_the_shoulder_pose() {
        let scene = Scene::d435_placed(1.6, 30.0, 10.0);
        let op = Operator {
            stance: Stance::Standing,
            ..Operator::default()
        };
        let frame = scene
            .render(&op, &RenderSettings::noiseless(), 3)
            .expect("render");
        let mut params = DepthRulaParams::from_source(&MapParams::new()).expect("defaults");
        params.settings = LiveSettings {
            filter: None,
            ..scene.settings()
        };
        assert_eq!(params.side, Side::Right);
        let mut run = DepthRulaRun::new(params, "/rula");
        let k = scene.intrinsics;
        run.camera_info(&msg::CameraInfo {
            header: msg::Header {
                stamp: time(5, 0),
                frame_id: "camera_color_optical_frame".into(),
            },
            width: k.width,
            height: k.height,
            distortion_model: "plumb_bob".into(),
            d: vec![0.0; 5],
            k: [k.fx, 0.0, k.ppx, 0.0, k.fy, k.ppy, 0.0, 0.0, 1.0],
            ..msg::CameraInfo::default()
        })
        .expect("camera_info");
        let view = frame.depth.view();
        let mut data = Vec::new();
        for y in 0..k.height {
            for x in 0..k.width {
                data.extend_from_slice(&view.raw(x, y).expect("pixel").to_le_bytes());
            }
        }
        run.depth(&msg::Image {
            header: msg::Header {
                stamp: time(5, 0),
                frame_id: "camera_color_optical_frame".into(),
            },
            height: k.height,
            width: k.width,
            encoding: "16UC1".into(),
            is_bigendian: 0,
            step: 2 * k.width,
            data,
        })
        .expect("depth");
        let instances = depth_pose::mmpose::to_inferencer_json(&[depth_pose::Instance {
            keypoints: frame.keypoints,
            bbox: None,
            bbox_score: Some(0.9),
        }]);
        let kp = msg::StringMsg {
            data: format!(r#"{{"stamp": 5.03125, "instances": {instances}}}"#),
        };
        let received = Stamp { sec: 9, nsec: 0 };
        // No handle: unknown, said, no score; the shoulder pose is still known.
        let out = run.keypoints(&kp, received, 0).expect("answered");
        assert!(out.score.is_none());
        let v = &out.rula.status[0].values;
        assert_eq!(v[0].key, "unknown");
        assert_eq!(v[0].value, "handle rotation not supplied");
        assert!(out.shoulder_pose.is_some());
        // A bad quaternion is refused; a good one gives the score.
        assert!(
            run.leader(
                &msg::PoseStamped {
                    pose: msg::Pose {
                        orientation: msg::Quaternion {
                            x: 0.0,
                            y: 0.0,
                            z: 0.0,
                            w: 3.0
                        },
                        ..msg::Pose::default()
                    },
                    ..msg::PoseStamped::default()
                },
                0
            )
            .is_err()
        );
        run.leader(&msg::PoseStamped::default(), 0)
            .expect("identity");
        let out = run.keypoints(&kp, received, 1_000).expect("answered");
        let score = out.score.expect("known").data;
        assert!((1..=7).contains(&score));
        assert_eq!(out.rula.header.stamp, time(5, 31_250_000));
        assert_eq!(out.rula.header.frame_id, "camera_color_optical_frame");
        assert_eq!(out.rula.status[0].name, "rula_full");
        let v = &out.rula.status[0].values;
        assert_eq!(
            (v[0].key.as_str(), v[0].value.clone()),
            ("score", score.to_string())
        );
        let pose = out.shoulder_pose.expect("pose");
        let truth = frame.truth_in_camera[depth_pose::Joint::RightShoulder.index()];
        let p = pose.pose.position;
        let d =
            ((p.x - truth.x).powi(2) + (p.y - truth.y).powi(2) + (p.z - truth.z).powi(2)).sqrt();
        assert!(d < 0.03, "shoulder {p:?} vs {truth}");
        // Keypoints 0.5 s after the depth image: refused and counted.
        let stale = msg::StringMsg {
            data: format!(r#"{{"stamp": 5.5, "instances": {instances}}}"#),
        };
        assert!(run.keypoints(&stale, received, 2_000).is_err());
        let c = run.counts();
        assert_eq!(
            (c.scored, c.unknown, c.keypoints_rejected, c.leader_rejected),
            (1, 1, 1, 1)
        );
        let diag = run.diagnostics(time(6, 0));
        let values: Vec<_> = diag.status[0]
            .values
            .iter()
            .map(|kv| (kv.key.as_str(), kv.value.as_str()))
            .collect();
        assert!(values.contains(&("rejected_keypoints", "1")), "{values:?}");
    }

    #[test]
    fn the_qos_defaults_are_sensor_data_in_and_reliable_out() {
        let q = DepthRulaQos::from_source(&MapParams::new()).expect("defaults");
        assert_eq!(q.depth, TopicQos::SENSOR);
        assert_eq!(q.camera_info, TopicQos::SENSOR);
        assert_eq!(q.shoulder_pose, TopicQos::COMMAND);
    }
}
