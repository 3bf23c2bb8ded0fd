//! The RULA node's depth-pose pipeline, ROS-free: a `sensor_msgs/CameraInfo`, a depth
//! `sensor_msgs/Image` aligned to the keypoints' image (`16UC1`/`mono16` in millimetres, or
//! `32FC1` in metres) and the operator's keypoints (MMPose JSON, as a `std_msgs/String`) in;
//! the full RULA with every sub-score or the reason it is unknown, and the shoulder pose that
//! places the EW (teleop-runtime's `BodyTracker`), out.
//!
//! Keypoints are paired with the newest depth image when their stamps differ by at most
//! `~depth_max_skew_s`; otherwise the frame is not scored (a stale depth image would give a
//! wrong posture, not an unknown one). The wrist terms come from the leader handle's yaw and
//! roll, as in [`crate::rula_node`].

use depth_pose::intrinsics_io::{IntrinsicsOptions, from_camera_info};
use depth_pose::mmpose::parse_mmpose;
use depth_pose::nalgebra::Isometry3;
use depth_pose::rula_core::rula::RulaScore;
use depth_pose::{
    DepthView, DistortionModel, Estimate, Frame, HandleRotation, Intrinsics, LiveRula,
    LiveSettings, OperatorSelection, Side, Unknown,
};

use crate::Error;
use crate::gate::{Rejection, Stamp};
use crate::params::{self, ParamSource};

/// The most depth pixels accepted (4096 × 4096), so that a malformed header cannot make the
/// node allocate without bound.
pub const MAX_DEPTH_PIXELS: usize = 4096 * 4096;

/// Parameters of the depth-pose pipeline.
#[derive(Debug, Clone, PartialEq)]
pub struct DepthRulaParams {
    /// `~arm`: `right` (default) or `left`: the arm whose RULA is published.
    pub side: Side,
    /// `~depth_max_skew_s`: keypoints and depth stamps may differ by this much. Default 0.05 s;
    /// allowed 0.001 to 1.
    pub max_skew_s: f64,
    /// `~handle_timeout_s`: a handle rotation older than this is not used. Default 0.5 s.
    pub handle_timeout_s: f64,
    /// `~plumb_bob_as`: `brown_conrady` (default, ROS's meaning) or `inverse_brown_conrady`
    /// (a D400 colour stream from realsense-ros, which labels its inverse coefficients
    /// `plumb_bob`).
    pub plumb_bob_as: DistortionModel,
    /// `~settings_file`: depth-pose's settings as JSON (unset: the defaults), as
    /// `depth-pose score --settings` reads them.
    pub settings: LiveSettings,
}

impl DepthRulaParams {
    /// Reads and validates the parameters.
    ///
    /// # Errors
    /// [`Error::InvalidParameter`] naming the first bad parameter.
    pub fn from_source(p: &dyn ParamSource) -> Result<Self, Error> {
        let path = params::string(p, "~settings_file", "")?;
        let settings = if path.trim().is_empty() {
            LiveSettings::default()
        } else {
            read_settings_file(std::path::Path::new(&path))?
        };
        settings
            .validate()
            .map_err(|e| Error::invalid("~settings_file", &path, e.to_string()))?;
        Ok(Self {
            side: match params::choice(p, "~arm", &["right", "left"])? {
                "left" => Side::Left,
                _ => Side::Right,
            },
            max_skew_s: params::f64_in(p, "~depth_max_skew_s", 0.05, 0.001, 1.0)?,
            handle_timeout_s: params::f64_in(p, "~handle_timeout_s", 0.5, 0.001, 60.0)?,
            plumb_bob_as: match params::choice(
                p,
                "~plumb_bob_as",
                &["brown_conrady", "inverse_brown_conrady"],
            )? {
                "inverse_brown_conrady" => DistortionModel::InverseBrownConrady,
                _ => DistortionModel::BrownConrady,
            },
            settings,
        })
    }
}

/// Reads `~settings_file`: depth-pose's `LiveSettings` as JSON, the file `depth-pose score
/// --settings` reads (missing fields keep their defaults; `depth-pose synth` writes one).
///
/// # Errors
/// [`Error::InvalidParameter`] naming `~settings_file`, the path and why (unreadable, not
/// the settings' JSON with serde's line and column).
pub fn read_settings_file(path: &std::path::Path) -> Result<LiveSettings, Error> {
    let shown = path.display().to_string();
    let text = std::fs::read_to_string(path)
        .map_err(|e| Error::invalid("~settings_file", &shown, format!("a readable file ({e})")))?;
    serde_json::from_str::<LiveSettings>(&text).map_err(|e| {
        Error::invalid(
            "~settings_file",
            &shown,
            format!("depth-pose's settings as JSON ({e})"),
        )
    })
}

/// A `sensor_msgs/CameraInfo` as plain data.
#[derive(Debug, Clone, Copy)]
pub struct CameraInfoInput<'a> {
    /// `width`, pixels.
    pub width: u32,
    /// `height`, pixels.
    pub height: u32,
    /// `distortion_model`.
    pub distortion_model: &'a str,
    /// `D` (ROS 1) / `d` (ROS 2).
    pub d: &'a [f64],
    /// `K` / `k`, row-major.
    pub k: [f64; 9],
}

/// A depth `sensor_msgs/Image` as plain data.
#[derive(Debug, Clone, Copy)]
pub struct DepthImageInput<'a> {
    /// `header.stamp`.
    pub stamp: Stamp,
    /// `width`, pixels.
    pub width: u32,
    /// `height`, pixels.
    pub height: u32,
    /// `encoding`: `16UC1`, `mono16` (millimetres) or `32FC1` (metres).
    pub encoding: &'a str,
    /// `is_bigendian`.
    pub is_bigendian: bool,
    /// `step`, bytes per row.
    pub step: u32,
    /// `data`.
    pub data: &'a [u8],
}

/// What one keypoints message gave.
#[derive(Debug, Clone, PartialEq)]
pub struct DepthRulaOutcome {
    /// The full RULA (rula-core's score with every part), or why it is unknown.
    pub full_rula: Estimate<RulaScore>,
    /// `camera_from_shoulder` of the published arm: the EW's placement before the
    /// camera-to-device calibration.
    pub camera_from_shoulder: Estimate<Isometry3<f64>>,
    /// Keypoints found self-occluded in this frame (their names).
    pub occluded: Vec<&'static str>,
}

/// The pipeline's state: intrinsics, the newest depth image, the handle, depth-pose's filters.
#[derive(Debug)]
pub struct DepthRulaCore {
    params: DepthRulaParams,
    intrinsics: Option<Intrinsics>,
    live: Option<LiveRula>,
    depth: Vec<u16>,
    depth_size: (u32, u32),
    depth_stamp_s: Option<f64>,
    handle: Option<(HandleRotation, u64)>,
}

fn seconds(stamp: Stamp) -> f64 {
    f64::from(stamp.sec) + f64::from(stamp.nsec) * 1e-9
}

fn implausible(reason: impl Into<String>) -> Rejection {
    Rejection::Implausible {
        reason: reason.into(),
    }
}

impl DepthRulaCore {
    /// A core waiting for its first `CameraInfo`.
    #[must_use]
    pub fn new(params: DepthRulaParams) -> Self {
        Self {
            params,
            intrinsics: None,
            live: None,
            depth: Vec::new(),
            depth_size: (0, 0),
            depth_stamp_s: None,
            handle: None,
        }
    }

    /// Takes a `CameraInfo`; a change of intrinsics restarts depth-pose (its filters and its
    /// limb-length calibration).
    ///
    /// # Errors
    /// [`Rejection::Implausible`] with depth-pose's reason (an uncalibrated `K` of zeros, an
    /// unknown distortion model, ...); the message is ignored.
    pub fn camera_info(&mut self, msg: &CameraInfoInput<'_>) -> Result<(), Rejection> {
        let options = IntrinsicsOptions {
            plumb_bob_as: self.params.plumb_bob_as,
            ..IntrinsicsOptions::default()
        };
        let intrinsics = from_camera_info(
            msg.width,
            msg.height,
            msg.distortion_model,
            msg.d,
            &msg.k,
            &options,
        )
        .map_err(|e| implausible(e.to_string()))?;
        if self.intrinsics != Some(intrinsics) {
            let live = LiveRula::new(intrinsics, self.params.settings)
                .map_err(|e| implausible(e.to_string()))?;
            self.intrinsics = Some(intrinsics);
            self.live = Some(live);
        }
        Ok(())
    }

    /// Takes a depth image (copied into the core's buffer, which keeps its capacity).
    ///
    /// # Errors
    /// [`Rejection`]: an unsupported encoding, a size over [`MAX_DEPTH_PIXELS`], a `step` or
    /// `data` too short for the size; the previous image is kept.
    pub fn depth(&mut self, msg: &DepthImageInput<'_>) -> Result<(), Rejection> {
        let bytes_per_pixel = match msg.encoding {
            "16UC1" | "mono16" => 2,
            "32FC1" => 4,
            other => {
                return Err(implausible(format!(
                    "depth encoding {other:?}; accepted 16UC1, mono16 (millimetres), 32FC1 (metres)"
                )));
            }
        };
        let (w, h) = (msg.width as usize, msg.height as usize);
        if w == 0 || h == 0 || w.saturating_mul(h) > MAX_DEPTH_PIXELS {
            return Err(implausible(format!(
                "depth image {}x{}: allowed 1x1 to {MAX_DEPTH_PIXELS} pixels",
                msg.width, msg.height
            )));
        }
        let row = w * bytes_per_pixel;
        let step = msg.step as usize;
        if step < row {
            return Err(implausible(format!(
                "depth step {step} bytes is less than a row of {row}"
            )));
        }
        let needed = step * (h - 1) + row;
        if msg.data.len() < needed {
            return Err(Rejection::WrongLength {
                field: "data",
                found: msg.data.len(),
                expected: needed,
            });
        }
        self.depth.clear();
        for y in 0..h {
            let line = &msg.data[y * step..y * step + row];
            for px in line.chunks_exact(bytes_per_pixel) {
                let raw = if bytes_per_pixel == 2 {
                    let b = [px[0], px[1]];
                    if msg.is_bigendian {
                        u16::from_be_bytes(b)
                    } else {
                        u16::from_le_bytes(b)
                    }
                } else {
                    let b = [px[0], px[1], px[2], px[3]];
                    let m = if msg.is_bigendian {
                        f32::from_be_bytes(b)
                    } else {
                        f32::from_le_bytes(b)
                    };
                    // Metres to millimetres; NaN, non-positive and out-of-range are "no depth".
                    let mm = f64::from(m) * 1000.0;
                    if mm.is_finite() && mm > 0.0 && mm < f64::from(u16::MAX) {
                        #[allow(
                            clippy::cast_possible_truncation,
                            clippy::cast_sign_loss,
                            reason = "checked to be in (0, 65535)"
                        )]
                        let v = mm.round() as u16;
                        v
                    } else {
                        0
                    }
                };
                self.depth.push(raw);
            }
        }
        self.depth_size = (msg.width, msg.height);
        self.depth_stamp_s = Some(seconds(msg.stamp));
        Ok(())
    }

    /// Takes the leader handle's rotation that arrived at `arrived_ns` (monotonic).
    pub fn handle(&mut self, rotation: HandleRotation, arrived_ns: u64) {
        self.handle = Some((rotation, arrived_ns));
    }

    /// Scores one keypoints message (MMPose JSON of one image) stamped `stamp`, at `now_ns`.
    ///
    /// # Errors
    /// [`Rejection`]: no `CameraInfo` or no depth image yet, a depth image further than
    /// `~depth_max_skew_s` from the keypoints, keypoints that are not MMPose JSON of one image.
    pub fn keypoints(
        &mut self,
        stamp: Stamp,
        json: &str,
        now_ns: u64,
    ) -> Result<DepthRulaOutcome, Rejection> {
        let t = seconds(stamp);
        let Some(live) = self.live.as_mut() else {
            return Err(implausible("no camera_info received yet"));
        };
        let Some(depth_t) = self.depth_stamp_s else {
            return Err(implausible("no depth image received yet"));
        };
        let skew = (t - depth_t).abs();
        if skew > self.params.max_skew_s {
            return Err(implausible(format!(
                "the newest depth image is {skew:.3} s from the keypoints (at most {} s)",
                self.params.max_skew_s
            )));
        }
        let frames = parse_mmpose(json).map_err(|e| implausible(e.to_string()))?;
        if frames.len() != 1 {
            return Err(Rejection::WrongLength {
                field: "keypoint frames",
                found: frames.len(),
                expected: 1,
            });
        }
        let person = OperatorSelection::HighestMeanScore.select(&frames[0].instances);
        let (w, h) = self.depth_size;
        let depth =
            DepthView::try_new(w, h, &self.depth, 0.001).map_err(|e| implausible(e.to_string()))?;
        #[allow(clippy::cast_precision_loss, reason = "ages below days")]
        let handle = self.handle.and_then(|(r, at)| {
            let age_s = now_ns.saturating_sub(at) as f64 * 1e-9;
            (age_s <= self.params.handle_timeout_s).then_some(r)
        });
        let result = live.process(&Frame {
            time_s: t,
            keypoints: person.map(|p| &p.keypoints),
            depth,
            handle,
        });
        let arm = result.arm(self.params.side);
        Ok(DepthRulaOutcome {
            full_rula: arm.full_rula.clone(),
            camera_from_shoulder: arm.camera_from_shoulder.clone(),
            occluded: depth_pose::report::occluded_joints(&result)
                .iter()
                .map(|j| j.name())
                .collect(),
        })
    }
}

/// The capture time a keypoints message names, and its MMPose JSON: a `std_msgs/String` has no
/// header, so a detector node may wrap the image's instances as
/// `{"stamp": 1702903456.512, "instances": [...]}` (the colour image's stamp, seconds); plain
/// MMPose JSON takes `received` (its arrival), which includes the detector's latency.
///
/// # Errors
/// [`Rejection::Implausible`] for text that is not JSON or a stamp that is not a finite,
/// non-negative number.
pub fn stamped_keypoints(json: &str, received: Stamp) -> Result<(Stamp, String), Rejection> {
    let value: serde_json::Value =
        serde_json::from_str(&depth_pose_json(json)).map_err(|e| implausible(e.to_string()))?;
    match (value.get("stamp"), value.get("instances")) {
        (Some(stamp), Some(instances)) => {
            let t = stamp
                .as_f64()
                .filter(|t| t.is_finite() && *t >= 0.0 && *t < 4.0e9)
                .ok_or_else(|| implausible(format!("stamp {stamp} is not a time in seconds")))?;
            #[allow(
                clippy::cast_possible_truncation,
                clippy::cast_sign_loss,
                reason = "checked: 0 <= t < 4e9"
            )]
            let stamp = Stamp {
                sec: t.floor() as u32,
                nsec: (((t - t.floor()) * 1e9) as u32).min(999_999_999),
            };
            Ok((stamp, instances.to_string()))
        }
        _ => Ok((received, json.to_owned())),
    }
}

/// MMPose's Python writer spells non-finite numbers `NaN`; serde_json refuses them, so they are
/// read as `null` here as depth-pose's reader does.
fn depth_pose_json(json: &str) -> String {
    json.replace("-Infinity", "null")
        .replace("Infinity", "null")
        .replace("NaN", "null")
}

/// The outcome as diagnostic key-value pairs: the score and every sub-score, or the reason.
#[must_use]
pub fn components(outcome: &DepthRulaOutcome) -> Vec<(String, String)> {
    let mut kv = Vec::new();
    match &outcome.full_rula {
        Estimate::Known(r) => {
            for (k, v) in [
                ("score", r.score),
                ("upper_arm", r.upper_arm.total),
                ("lower_arm", r.lower_arm.total),
                ("wrist", r.wrist.total),
                ("wrist_twist", r.wrist_twist),
                ("table_a", r.table_a),
                ("neck", r.neck.total),
                ("trunk", r.trunk.total),
                ("legs", r.legs),
                ("table_b", r.table_b),
            ] {
                kv.push((k.to_owned(), v.to_string()));
            }
        }
        Estimate::Unknown(why) => kv.push(("unknown".to_owned(), why.to_string())),
    }
    if let Estimate::Unknown(why) = &outcome.camera_from_shoulder {
        kv.push(("shoulder_pose_unknown".to_owned(), why.to_string()));
    }
    if !outcome.occluded.is_empty() {
        kv.push(("occluded".to_owned(), outcome.occluded.join(";")));
    }
    kv
}

/// The outcome's status in words, for a diagnostic status: its level (0 OK for a full RULA of
/// 1–2, 1 WARN for 3–4 or an unknown score, 2 ERROR for 5 and above: RULA's action levels) and
/// its message (`full RULA 3`, `full RULA unknown: <reason>`).
#[must_use]
pub fn summary(outcome: &DepthRulaOutcome) -> (u8, String) {
    match &outcome.full_rula {
        Estimate::Known(r) => (
            match r.score {
                0..=2 => 0,
                3..=4 => 1,
                _ => 2,
            },
            format!("full RULA {}", r.score),
        ),
        Estimate::Unknown(why) => (1, format!("full RULA unknown: {why}")),
    }
}

/// The leader handle's rotation as the wrist terms read it, from a pose's orientation
/// (`x, y, z, w`): yaw about `z` and roll about `y`, the Euler angles of
/// `R = Rz(yaw) Ry(roll) Rx(·)`, as the arm-only RULA node reads the handle. `None` for a
/// quaternion that is not of unit length (within 1e-3) or not finite.
#[must_use]
pub fn handle_rotation(orientation_xyzw: [f64; 4]) -> Option<HandleRotation> {
    let q = orientation_xyzw;
    let norm = q.iter().map(|v| v * v).sum::<f64>().sqrt();
    if !(norm.is_finite() && (norm - 1.0).abs() < 1e-3) {
        return None;
    }
    let rotation = depth_pose::nalgebra::UnitQuaternion::from_quaternion(
        depth_pose::nalgebra::Quaternion::new(q[3], q[0], q[1], q[2]),
    );
    let (_, roll, yaw) = rotation.euler_angles();
    Some(HandleRotation {
        yaw_deg: yaw.to_degrees(),
        roll_deg: roll.to_degrees(),
    })
}

/// Whether an unknown value is unknown for a reason the operator can act on (a keypoint not
/// seen) rather than a broken frame: for the log's wording.
#[must_use]
pub fn is_missing_keypoint(why: &Unknown) -> bool {
    matches!(why, Unknown::Keypoint { .. })
}

#[cfg(test)]
mod tests {
    use super::*;
    use depth_pose::synthetic::{Operator, RenderSettings, Scene, Stance};

    fn params() -> DepthRulaParams {
        DepthRulaParams {
            side: Side::Right,
            max_skew_s: 0.05,
            handle_timeout_s: 0.5,
            plumb_bob_as: DistortionModel::BrownConrady,
            settings: LiveSettings {
                filter: None,
                ..LiveSettings::default()
            },
        }
    }

    fn stamp(t: f64) -> Stamp {
        #[allow(
            clippy::cast_possible_truncation,
            clippy::cast_sign_loss,
            reason = "test times are small and positive"
        )]
        Stamp {
            sec: t.floor() as u32,
            nsec: ((t - t.floor()) * 1e9) as u32,
        }
    }

    /// The synthetic camera as a realsense-ros `CameraInfo`, and a rendered frame as the
    /// messages a node receives.
    #[test]
    fn camera_info_depth_image_and_keypoints_give_the_full_rula_and_the_shoulder_pose() {
        let scene = Scene::d435_placed(1.6, 30.0, 10.0);
        let op = Operator {
            stance: Stance::Standing,
            ..Operator::default()
        };
        let frame = scene
            .render(&op, &RenderSettings::noiseless(), 3)
            .expect("render");
        let mut p = params();
        p.settings.body.up_in_camera = scene.settings().body.up_in_camera;
        let mut core = DepthRulaCore::new(p);
        let k = scene.intrinsics;
        // Before any CameraInfo: refused, said.
        assert!(core.keypoints(stamp(1.0), "[]", 0).is_err());
        core.camera_info(&CameraInfoInput {
            width: k.width,
            height: k.height,
            distortion_model: "plumb_bob",
            d: &[0.0; 5],
            k: [k.fx, 0.0, k.ppx, 0.0, k.fy, k.ppy, 0.0, 0.0, 1.0],
        })
        .expect("camera_info");
        // 16UC1, little-endian, rows padded to 1300 bytes.
        let view = frame.depth.view();
        let step = 1300_usize;
        let mut data = vec![0_u8; step * k.height as usize];
        for y in 0..k.height {
            for x in 0..k.width {
                let v = view.raw(x, y).expect("pixel").to_le_bytes();
                let at = y as usize * step + 2 * x as usize;
                data[at..at + 2].copy_from_slice(&v);
            }
        }
        let image = DepthImageInput {
            stamp: stamp(1.0),
            width: k.width,
            height: k.height,
            encoding: "16UC1",
            is_bigendian: false,
            step: u32::try_from(step).expect("small"),
            data: &data,
        };
        core.depth(&image).expect("depth");
        let json = depth_pose::mmpose::to_inferencer_json(&[depth_pose::Instance {
            keypoints: frame.keypoints,
            bbox: None,
            bbox_score: Some(0.9),
        }]);
        // No handle yet: the full RULA is unknown, with the reason.
        let out = core.keypoints(stamp(1.01), &json, 0).expect("scored");
        assert_eq!(
            out.full_rula.reason(),
            Some(&Unknown::HandleRotationNotSupplied)
        );
        let kv = components(&out);
        assert_eq!(kv[0].0, "unknown");
        // With the handle: known, and the shoulder pose is the true right shoulder's.
        core.handle(
            HandleRotation {
                yaw_deg: 0.0,
                roll_deg: 0.0,
            },
            0,
        );
        let out = core.keypoints(stamp(1.02), &json, 1_000).expect("scored");
        let score = out.full_rula.known().expect("every keypoint seen");
        assert!((1..=7).contains(&score.score));
        let kv = components(&out);
        assert_eq!(kv[0], ("score".to_owned(), score.score.to_string()));
        let shoulder = out.camera_from_shoulder.known().expect("pose");
        let truth = frame.truth_in_camera[depth_pose::Joint::RightShoulder.index()];
        assert!(
            (shoulder.translation.vector - truth.coords).norm() < 0.03,
            "{shoulder} vs {truth}"
        );
        // A stale depth image is refused, not scored.
        let stale = core.keypoints(stamp(1.5), &json, 2_000);
        assert!(
            matches!(&stale, Err(Rejection::Implausible { reason }) if reason.contains("0.500 s")),
            "{stale:?}"
        );
        // A short data buffer and an unknown encoding are refused; the old image is kept.
        let short = DepthImageInput {
            data: &data[..1000],
            ..image
        };
        assert!(matches!(
            core.depth(&short),
            Err(Rejection::WrongLength { field: "data", .. })
        ));
        let rgb = DepthImageInput {
            encoding: "rgb8",
            ..image
        };
        assert!(core.depth(&rgb).is_err());
        assert!(core.keypoints(stamp(1.03), &json, 3_000).is_ok());
    }

    #[test]
    fn a_wrapped_message_names_its_stamp_and_plain_json_takes_the_arrival() {
        let arrival = stamp(9.0);
        let (s, json) =
            stamped_keypoints(r#"{"stamp": 12.25, "instances": []}"#, arrival).expect("ok");
        assert_eq!((s.sec, s.nsec), (12, 250_000_000));
        assert_eq!(json, "[]");
        let (s, json) = stamped_keypoints("[]", arrival).expect("ok");
        assert_eq!((s.sec, json.as_str()), (9, "[]"));
        assert!(stamped_keypoints(r#"{"stamp": -1, "instances": []}"#, arrival).is_err());
    }

    #[test]
    fn the_settings_file_is_read_as_depth_pose_score_reads_it_and_a_bad_one_is_named() {
        use crate::params::{MapParams, ParamValue};
        let dir = tempfile::tempdir().expect("tempdir");
        let path = dir.path().join("settings.json");
        std::fs::write(
            &path,
            r#"{"confidence_threshold": 0.6, "body": {"up_axis": "gravity"}}"#,
        )
        .expect("write");
        let p = MapParams::new().with(
            "~settings_file",
            ParamValue::String(path.display().to_string()),
        );
        let read = DepthRulaParams::from_source(&p).expect("read");
        assert!((read.settings.confidence_threshold - 0.6).abs() < 1e-12);
        assert_eq!(read.settings.body.up_axis, depth_pose::UpAxis::Gravity);
        // The other fields keep their defaults.
        assert_eq!(read.settings.filter, LiveSettings::default().filter);
        // Unset: the defaults.
        let default = DepthRulaParams::from_source(&MapParams::new()).expect("defaults");
        assert_eq!(default.settings, LiveSettings::default());
        // A missing file and a file that is not the settings name the parameter and the path.
        for (name, text) in [
            ("missing.json", None),
            ("bad.json", Some(r#"{"filter": 3}"#)),
        ] {
            let bad = dir.path().join(name);
            if let Some(text) = text {
                std::fs::write(&bad, text).expect("write");
            }
            let p = MapParams::new().with(
                "~settings_file",
                ParamValue::String(bad.display().to_string()),
            );
            let e = DepthRulaParams::from_source(&p)
                .expect_err("refused")
                .to_string();
            assert!(e.contains("~settings_file") && e.contains(name), "{e}");
        }
    }

    #[test]
    fn the_handle_rotation_is_yaw_about_z_then_roll_about_y() {
        // Rz(20 deg) Ry(-12 deg) as a quaternion product written out: qz(yaw) * qy(roll).
        let (yaw, roll) = (20.0_f64.to_radians(), (-12.0_f64).to_radians());
        let (cy, sy) = ((yaw / 2.0).cos(), (yaw / 2.0).sin());
        let (cr, sr) = ((roll / 2.0).cos(), (roll / 2.0).sin());
        let r = handle_rotation([-sy * sr, cy * sr, sy * cr, cy * cr]).expect("unit");
        assert!((r.yaw_deg - 20.0).abs() < 1e-9, "{r:?}");
        assert!((r.roll_deg + 12.0).abs() < 1e-9, "{r:?}");
        assert!(handle_rotation([0.0, 0.0, 0.0, 2.0]).is_none());
        assert!(handle_rotation([f64::NAN, 0.0, 0.0, 1.0]).is_none());
    }

    #[test]
    fn a_32fc1_image_in_metres_reads_as_millimetres() {
        let mut core = DepthRulaCore::new(params());
        let data: Vec<u8> = [1.234_f32, f32::NAN, -1.0, 0.5]
            .iter()
            .flat_map(|v| v.to_le_bytes())
            .collect();
        core.depth(&DepthImageInput {
            stamp: stamp(0.0),
            width: 2,
            height: 2,
            encoding: "32FC1",
            is_bigendian: false,
            step: 8,
            data: &data,
        })
        .expect("depth");
        assert_eq!(core.depth, vec![1234, 0, 0, 500]);
    }
}
