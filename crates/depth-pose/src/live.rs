//! The per-frame streaming API: keypoints + depth + intrinsics → 3D stick model → RULA.
//!
//! [`LiveRula::process`] takes one [`Frame`] and returns a [`FrameResult`]; it never fails
//! and never panics: whatever a frame lacks makes the affected values [`Estimate::Unknown`]
//! with the reason. It allocates nothing per frame.

use nalgebra::{Isometry3, Point2, Point3};
use rula_core::arm::{self, ArmPosture, ArmRula, ArmRulaSettings, LowerArmScore, UpperArmScore};
use rula_core::rula::{
    RulaLegs, RulaLoad, RulaLowerArm, RulaNeck, RulaPosture, RulaScore, RulaSettings, RulaTrunk,
    RulaUpperArm, RulaWrist, WristTwist, score_rula,
};
use serde::{Deserialize, Serialize};

use crate::body::{self, BodySettings, NeckAngles, Side, Skeleton3d, TrunkAngles};
use crate::camera::{DeprojectionVariant, Intrinsics};
use crate::coco::{Joint, Keypoints2d};
use crate::depth::{DepthMiss, DepthView, PatchDepthSettings, patch_depth_m};
use crate::error::{DepthPoseError, check_setting};
use crate::estimate::{Estimate, KeypointMiss, Unknown};
use crate::filter::{OneEuroSettings, PointFilter};
use crate::occlusion::{TORSO, TorsoCalibration, hidden_torso_joints, torso_for_check};

/// How far behind the visible surface each joint's centre lies, metres.
///
/// The depth camera sees skin and clothes; the joint centre is inside the limb. Each 3D
/// keypoint is moved this far along its viewing ray. Defaults are half the limb's thickness
/// for an adult (and what the synthetic renderer uses); 0 everywhere turns the correction off.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct JointDepthOffsets {
    /// Nose and eyes (on the surface). Default 0.
    pub face_m: f64,
    /// Ears (the head's side). Default 0.05.
    pub ear_m: f64,
    /// Shoulders. Default 0.05.
    pub shoulder_m: f64,
    /// Elbows. Default 0.04.
    pub elbow_m: f64,
    /// Wrists. Default 0.03.
    pub wrist_m: f64,
    /// Hips. Default 0.10.
    pub hip_m: f64,
    /// Knees. Default 0.05.
    pub knee_m: f64,
    /// Ankles. Default 0.04.
    pub ankle_m: f64,
    /// Also the limbs' cylinders (`crate::limbs`): a hip, elbow or wrist whose ray meets
    /// its limb's side before the joint's round end is moved `r / sin θ` behind the surface,
    /// not `r` (the pelvis has the hips' radius, the upper arm the elbow's, the forearm the
    /// wrist's). Default true.
    pub limb_cylinders: bool,
}

impl Default for JointDepthOffsets {
    fn default() -> Self {
        Self {
            face_m: 0.0,
            ear_m: 0.05,
            shoulder_m: 0.05,
            elbow_m: 0.04,
            wrist_m: 0.03,
            hip_m: 0.10,
            knee_m: 0.05,
            ankle_m: 0.04,
            limb_cylinders: true,
        }
    }
}

impl JointDepthOffsets {
    /// No correction: keypoints stay on the visible surface.
    #[must_use]
    pub fn none() -> Self {
        Self {
            face_m: 0.0,
            ear_m: 0.0,
            shoulder_m: 0.0,
            elbow_m: 0.0,
            wrist_m: 0.0,
            hip_m: 0.0,
            knee_m: 0.0,
            ankle_m: 0.0,
            limb_cylinders: false,
        }
    }

    /// The offset of one joint.
    #[must_use]
    pub fn of(&self, joint: Joint) -> f64 {
        match joint {
            Joint::Nose | Joint::LeftEye | Joint::RightEye => self.face_m,
            Joint::LeftEar | Joint::RightEar => self.ear_m,
            Joint::LeftShoulder | Joint::RightShoulder => self.shoulder_m,
            Joint::LeftElbow | Joint::RightElbow => self.elbow_m,
            Joint::LeftWrist | Joint::RightWrist => self.wrist_m,
            Joint::LeftHip | Joint::RightHip => self.hip_m,
            Joint::LeftKnee | Joint::RightKnee => self.knee_m,
            Joint::LeftAnkle | Joint::RightAnkle => self.ankle_m,
        }
    }

    fn validate(&self) -> Result<(), DepthPoseError> {
        for (field, v) in [
            ("offsets.face_m", self.face_m),
            ("offsets.ear_m", self.ear_m),
            ("offsets.shoulder_m", self.shoulder_m),
            ("offsets.elbow_m", self.elbow_m),
            ("offsets.wrist_m", self.wrist_m),
            ("offsets.hip_m", self.hip_m),
            ("offsets.knee_m", self.knee_m),
            ("offsets.ankle_m", self.ankle_m),
        ] {
            check_setting(field, v, 0.0, 0.3, "[0, 0.3] m")?;
        }
        Ok(())
    }
}

/// The head model that places the ears (and so the neck angles) without a fixed ear depth.
///
/// The head is a sphere: the ray through the ears' pixel midpoint meets its visible surface
/// (robust patch depth there), and its centre lies `head_radius_m` farther along that ray (exact
/// for a sphere from any direction). Each ear is where its own pixel ray meets the sphere of
/// radius `ear_half_width_m` about that centre; of the near and far meeting points, the pair
/// that puts the ears on opposite sides of the centre is taken (the far ear of an oblique view
/// is on the far side: its patch depth, which belongs to the face or the near side of the head,
/// is not used). An ear ray that misses that sphere (noise) takes its closest point to the
/// centre.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct HeadModel {
    /// Head radius, metres. Default 0.09 (an adult head's half breadth and depth, about).
    pub head_radius_m: f64,
    /// Head centre to each ear keypoint, metres. Default 0.075.
    pub ear_half_width_m: f64,
    /// Head centre to the nose keypoint, metres; 0 leaves the nose out. Default 0.092.
    pub nose_from_centre_m: f64,
    /// Refine the head's pose by a rigid fit to all five face keypoints (nose, eyes, ears;
    /// `crate::head`). Default true; false keeps the ears and nose estimate above.
    pub face_fit: bool,
    /// The nose keypoint in the head frame (`x` right, `y` forward, `z` up, origin at the
    /// ears' midpoint), metres. Default `[0, 0.09, -0.02]`.
    pub nose_in_head_m: [f64; 3],
    /// The right eye keypoint in the head frame (the left one mirrored, `x` negated), metres.
    /// Default `[0.03, 0.075, 0.02]`: half an adult's interpupillary distance (about 63 mm),
    /// the eyes about 7.5 cm in front of the ear line.
    pub eye_in_head_m: [f64; 3],
    /// The detector's keypoint noise per coordinate, pixels: the fit's weight of each pixel
    /// against the centre's depth. Default 1.5.
    pub keypoint_sigma_px: f64,
    /// The head centre's uncertainty along its viewing ray (patch depth plus the sphere's
    /// radius), metres. Default 0.005.
    pub centre_depth_sigma_m: f64,
}

impl Default for HeadModel {
    fn default() -> Self {
        Self {
            head_radius_m: 0.09,
            ear_half_width_m: 0.075,
            nose_from_centre_m: 0.092,
            face_fit: true,
            nose_in_head_m: [0.0, 0.09, -0.02],
            eye_in_head_m: [0.03, 0.075, 0.02],
            keypoint_sigma_px: 1.5,
            centre_depth_sigma_m: 0.005,
        }
    }
}

impl HeadModel {
    fn validate(&self) -> Result<(), DepthPoseError> {
        check_setting(
            "head.head_radius_m",
            self.head_radius_m,
            0.03,
            0.2,
            "[0.03, 0.2] m",
        )?;
        check_setting(
            "head.ear_half_width_m",
            self.ear_half_width_m,
            0.03,
            0.15,
            "[0.03, 0.15] m",
        )?;
        for (field, v) in [
            ("head.nose_in_head_m", self.nose_in_head_m),
            ("head.eye_in_head_m", self.eye_in_head_m),
        ] {
            for c in v {
                check_setting(field, c, -0.2, 0.2, "each coordinate in [-0.2, 0.2] m")?;
            }
        }
        check_setting(
            "head.keypoint_sigma_px",
            self.keypoint_sigma_px,
            0.01,
            100.0,
            "[0.01, 100] px",
        )?;
        check_setting(
            "head.centre_depth_sigma_m",
            self.centre_depth_sigma_m,
            1e-4,
            1.0,
            "[0.0001, 1] m",
        )?;
        if self.nose_from_centre_m != 0.0 {
            check_setting(
                "head.nose_from_centre_m",
                self.nose_from_centre_m,
                0.03,
                0.2,
                "0 (unused) or [0.03, 0.2] m",
            )?;
        }
        Ok(())
    }
}

/// Self-occlusion detection from calibrated limb lengths.
///
/// The first `calibration_frames` plausible lengths of each upper arm and forearm (shoulder to
/// elbow, elbow to wrist; plausible: inside [`BodySettings`]' ranges) give its length (their
/// median). Afterwards an elbow (wrist) whose lifted joint centre lies more than `tolerance_m`
/// nearer the camera than the nearest point of its pixel ray at that length from the shoulder
/// (elbow) is [`KeypointMiss::Occluded`]: its depth belongs to something in front of it.
///
/// The head is checked in the same way with `body_tolerance_m`: the neck (the shoulders'
/// midpoint to the head model's centre, the ears' midpoint) calibrates from the same frames,
/// and both ears are occluded when that centre lies in front of where the neck allows (the
/// head model took its depth from something in front of the head: a raised hand).
///
/// Shoulders and hips are checked against the calibrated torso (`crate::occlusion`): its
/// six distances from the first `calibration_frames` frames whose four torso joints are
/// coplanar and symmetric, or whose one hidden joint the other three place; afterwards a shoulder or hip is occluded when the frame's torso is best explained
/// with that joint moved back along its ray by at least `torso_tolerance_m` (`torso_check`,
/// default on: docs/depth-pose.md, "Self-occlusion", gives where it holds).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct OcclusionSettings {
    /// Frames whose lengths calibrate each segment, in [1, 64]. Default 15.
    pub calibration_frames: u32,
    /// Depth in front of the allowed place that counts as occlusion for elbows and wrists,
    /// metres. Default 0.04.
    pub tolerance_m: f64,
    /// The same for the head, metres, in [0.005, 0.5]. Default 0.08: the head model's centre
    /// comes from one patch depth on a broad surface.
    pub body_tolerance_m: f64,
    /// The least move back along its ray that makes a shoulder or hip occluded, metres, in
    /// [0.02, 0.5]. Default 0.06.
    pub torso_tolerance_m: f64,
    /// Check shoulders and hips against the calibrated torso. Default true: standing and
    /// seated, from 0–60°, it flags under 1 % of visible shoulders and hips and finds at least
    /// 90 % of hidden hips on two seeds, and of hidden shoulders on one (86 % seated on the
    /// other; docs/depth-pose.md, "Self-occlusion").
    pub torso_check: bool,
}

impl Default for OcclusionSettings {
    fn default() -> Self {
        Self {
            calibration_frames: 15,
            tolerance_m: 0.04,
            body_tolerance_m: 0.08,
            torso_tolerance_m: 0.06,
            torso_check: true,
        }
    }
}

/// The torso's segment, as [`KeypointMiss::Occluded`] names it.
const TORSO_SEGMENT: &str = "torso";

/// The head's segment, as [`KeypointMiss::Occluded`] names it.
const NECK: &str = "neck";

/// Shoulders' midpoint to the head model's centre accepted for calibration, metres.
const NECK_M: [f64; 2] = [0.08, 0.35];

/// A lifted joint centre, or why there is none.
type Lifted = Result<Point3<f64>, KeypointMiss>;

/// How far `b` lies in front of the nearest point of its own viewing ray (from the camera's
/// origin) that is `length_m` from `a`. A ray that misses that sphere by at most `slack_m`
/// (noise, with the segment across the line of sight) is met with the sphere of radius
/// `length_m + slack_m` instead, whose near side lies in front of any place a segment
/// stretched by noise allows (so noise alone is never taken for occlusion); `None` when the
/// ray misses that one too (the segment check then says more) or `b` is at the origin.
fn in_front_of_allowed(
    a: &Point3<f64>,
    b: &Point3<f64>,
    length_m: f64,
    slack_m: f64,
) -> Option<f64> {
    let d = b.coords.try_normalize(1e-9)?;
    let proj = d.dot(&a.coords);
    let miss_sq = (a.coords.norm_squared() - proj * proj).max(0.0);
    let mut disc = length_m * length_m - miss_sq;
    if disc < 0.0 {
        disc = (length_m + slack_m).powi(2) - miss_sq;
        if disc < 0.0 {
            return None;
        }
    }
    Some(proj - disc.sqrt() - b.coords.norm())
}

/// The most calibration samples kept per segment.
const MAX_CALIBRATION: usize = 64;

/// Lengths of one segment gathered for calibration (fixed memory).
#[derive(Debug, Clone, Copy)]
struct SegmentCalibration {
    samples: [f64; MAX_CALIBRATION],
    count: usize,
    length_m: Option<f64>,
}

impl SegmentCalibration {
    const EMPTY: Self = Self {
        samples: [0.0; MAX_CALIBRATION],
        count: 0,
        length_m: None,
    };

    fn add(&mut self, length_m: f64, wanted: usize) {
        if self.length_m.is_some() || self.count >= wanted.min(MAX_CALIBRATION) {
            return;
        }
        self.samples[self.count] = length_m;
        self.count += 1;
        if self.count == wanted.min(MAX_CALIBRATION) {
            let s = &mut self.samples[..self.count];
            s.sort_by(f64::total_cmp);
            self.length_m = Some(s[s.len() / 2]);
        }
    }
}

/// Thresholds for the neck and trunk adjustments, degrees. RULA gives no numbers for
/// "twisted" and "side-bent"; these are ours, and each is a parameter.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct PostureSettings {
    /// Neck flexion in `[-tol, 0)` is scored as neutral (0°) rather than as extension (score 4):
    /// the ear-based neck proxy is noisy by a few degrees. Default 5.
    pub neck_neutral_tolerance_deg: f64,
    /// `|neck side bend|` above this is "side-bent" (+1). Default 10.
    pub neck_side_bend_deg: f64,
    /// `|neck twist|` above this is "twisted" (+1). Default 15.
    pub neck_twist_deg: f64,
    /// `|trunk side bend|` above this is "side-bent" (+1). Default 10.
    pub trunk_side_bend_deg: f64,
    /// `|trunk twist|` above this is "twisted" (+1). Default 10.
    pub trunk_twist_deg: f64,
}

impl Default for PostureSettings {
    fn default() -> Self {
        Self {
            neck_neutral_tolerance_deg: 5.0,
            neck_side_bend_deg: 10.0,
            neck_twist_deg: 15.0,
            trunk_side_bend_deg: 10.0,
            trunk_twist_deg: 10.0,
        }
    }
}

impl PostureSettings {
    fn validate(&self) -> Result<(), DepthPoseError> {
        check_setting(
            "posture.neck_neutral_tolerance_deg",
            self.neck_neutral_tolerance_deg,
            0.0,
            10.0,
            "[0, 10] deg",
        )?;
        for (field, v) in [
            ("posture.neck_side_bend_deg", self.neck_side_bend_deg),
            ("posture.neck_twist_deg", self.neck_twist_deg),
            ("posture.trunk_side_bend_deg", self.trunk_side_bend_deg),
            ("posture.trunk_twist_deg", self.trunk_twist_deg),
        ] {
            check_setting(field, v, 0.0, 90.0, "[0, 90] deg")?;
        }
        Ok(())
    }
}

/// The worksheet answers a camera cannot see, given by the observer. Defaults describe a
/// seated teleoperator holding a light handle: nothing raised, supported or deviated, legs
/// supported, loads light and intermittent.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct WorksheetInputs {
    /// Shoulder raised (+1 upper arm). Default false.
    pub shoulder_raised: bool,
    /// Arm supported or person leaning (−1 upper arm). Default false.
    pub arm_supported_or_leaning: bool,
    /// Wrist deviated (+1 wrist). Default false.
    pub wrist_deviated: bool,
    /// Sitting with the trunk well supported (trunk 1). Default false.
    pub trunk_well_supported_sitting: bool,
    /// Legs. Default supported.
    pub legs: RulaLegs,
    /// Muscle use and force of the arm group. Default none.
    pub arm_load: RulaLoad,
    /// Muscle use and force of the body group. Default none.
    pub body_load: RulaLoad,
}

impl Default for WorksheetInputs {
    fn default() -> Self {
        Self {
            shoulder_raised: false,
            arm_supported_or_leaning: false,
            wrist_deviated: false,
            trunk_well_supported_sitting: false,
            legs: RulaLegs::Supported,
            arm_load: RulaLoad::default(),
            body_load: RulaLoad::default(),
        }
    }
}

/// Everything [`LiveRula`] needs besides the intrinsics.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct LiveSettings {
    /// Keypoints with a lower detector score are missing. Default 0.3 (MMPose's demo `kpt_thr`).
    pub confidence_threshold: f64,
    /// The librealsense deprojection to mirror. Default [`DeprojectionVariant::Iterative`].
    pub deprojection: DeprojectionVariant,
    /// Robust patch depth.
    pub depth: PatchDepthSettings,
    /// Surface-to-joint-centre offsets.
    pub offsets: JointDepthOffsets,
    /// The head model placing the ears. Default on; `None` moves each ear's own patch depth
    /// by `offsets.ear_m` instead (biased in oblique views: the far ear's depth is the face's).
    pub head: Option<HeadModel>,
    /// Self-occlusion detection from calibrated limb lengths. Default on; `None` turns it off.
    pub occlusion: Option<OcclusionSettings>,
    /// One Euro filter of the 3D keypoints; `None` scores each frame on its own. Default on.
    pub filter: Option<OneEuroSettings>,
    /// Stick model.
    pub body: BodySettings,
    /// Neck and trunk thresholds.
    pub posture: PostureSettings,
    /// The arm-only RULA (thesis defaults).
    pub arm: ArmRulaSettings,
    /// The full RULA. Default: 5° wrist-neutral tolerance (the thesis's ±5° handle yaw) and
    /// 5° trunk-upright tolerance (measured data never reads exactly 0°).
    pub rula: RulaSettings,
    /// The observer's worksheet answers for the full RULA.
    pub worksheet: WorksheetInputs,
}

impl Default for LiveSettings {
    fn default() -> Self {
        Self {
            confidence_threshold: 0.3,
            deprojection: DeprojectionVariant::Iterative,
            depth: PatchDepthSettings::default(),
            offsets: JointDepthOffsets::default(),
            head: Some(HeadModel::default()),
            occlusion: Some(OcclusionSettings::default()),
            filter: Some(OneEuroSettings::default()),
            body: BodySettings::default(),
            posture: PostureSettings::default(),
            arm: ArmRulaSettings::default(),
            rula: RulaSettings {
                wrist_neutral_tolerance_deg: 5.0,
                trunk_upright_tolerance_deg: 5.0,
            },
            worksheet: WorksheetInputs::default(),
        }
    }
}

impl LiveSettings {
    /// Checks every setting.
    ///
    /// # Errors
    /// [`DepthPoseError::InvalidSetting`] naming the first bad field, or
    /// [`DepthPoseError::InvalidRulaSetting`] for rula-core's settings.
    pub fn validate(&self) -> Result<(), DepthPoseError> {
        check_setting(
            "confidence_threshold",
            self.confidence_threshold,
            0.0,
            1e3,
            "[0, 1000]",
        )?;
        self.depth.validate()?;
        self.offsets.validate()?;
        if let Some(h) = &self.head {
            h.validate()?;
        }
        if let Some(o) = &self.occlusion {
            check_setting(
                "occlusion.calibration_frames",
                f64::from(o.calibration_frames),
                1.0,
                64.0,
                "[1, 64]",
            )?;
            check_setting(
                "occlusion.tolerance_m",
                o.tolerance_m,
                0.005,
                0.5,
                "[0.005, 0.5] m",
            )?;
            check_setting(
                "occlusion.body_tolerance_m",
                o.body_tolerance_m,
                0.005,
                0.5,
                "[0.005, 0.5] m",
            )?;
            check_setting(
                "occlusion.torso_tolerance_m",
                o.torso_tolerance_m,
                0.02,
                0.5,
                "[0.02, 0.5] m",
            )?;
        }
        if let Some(f) = &self.filter {
            f.validate()?;
        }
        self.body.validate()?;
        self.posture.validate()?;
        self.arm
            .validate()
            .map_err(|cause| DepthPoseError::InvalidRulaSetting {
                group: "arm",
                cause,
            })?;
        self.rula
            .validate()
            .map_err(|cause| DepthPoseError::InvalidRulaSetting {
                group: "rula",
                cause,
            })?;
        Ok(())
    }
}

/// The leader handle's rotation against its neutral, degrees (the thesis's wrist input).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct HandleRotation {
    /// Yaw: the wrist flexion/extension proxy.
    pub yaw_deg: f64,
    /// Roll: the wrist twist proxy.
    pub roll_deg: f64,
}

/// One frame of input.
#[derive(Debug, Clone, Copy)]
pub struct Frame<'a> {
    /// Capture time, seconds (any epoch; must increase for the filter).
    pub time_s: f64,
    /// The operator's keypoints (`None`: nobody detected).
    pub keypoints: Option<&'a Keypoints2d>,
    /// The depth image aligned to the keypoints' image.
    pub depth: DepthView<'a>,
    /// The handle's rotation, for the wrist terms (`None`: the RULA scores are unknown, the
    /// arm angles and upper/lower-arm scores are still given).
    pub handle: Option<HandleRotation>,
}

/// The arm angles the arm-only RULA uses.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ArmAngles {
    /// Shoulder pitch `atan2(y, -z)` of the elbow, degrees.
    pub pitch_deg: f64,
    /// Shoulder abduction: the upper arm's angle out of the sagittal plane,
    /// `asin(x / |e|)` of the elbow `e` in the shoulder frame, degrees, positive away from the
    /// body. Continuous through and above 90° of flexion (the thesis's `atan2(x, -z)` flips to
    /// ±180° there); equal to it for an arm in the frontal plane.
    pub abduction_deg: f64,
    /// ISB's shoulder convention (Wu et al. 2005, Y-X-Y): the angle of the plane of elevation,
    /// `atan2(x, y)`, 0° forward (flexion), 90° sideways (abduction); undefined, and reported
    /// as 0, for a hanging arm.
    pub elevation_plane_deg: f64,
    /// ISB's elevation: the upper arm's angle from hanging, `acos(-z / |e|)`, degrees.
    pub elevation_deg: f64,
    /// Elbow bend (0 = straight), degrees.
    pub elbow_bend_deg: f64,
    /// The wrist's lateral coordinate in the shoulder frame, metres.
    pub wrist_x_m: f64,
}

/// The result for one arm.
#[derive(Debug, Clone, PartialEq)]
pub struct ArmResult {
    /// Which arm.
    pub side: Side,
    /// The shoulder's pose in the camera frame: the EW's placement before the camera-to-device
    /// calibration (`device_from_shoulder = device_from_camera * camera_from_shoulder`).
    pub camera_from_shoulder: Estimate<Isometry3<f64>>,
    /// The elbow in the arm-only RULA frame.
    pub elbow_in_shoulder_m: Estimate<Point3<f64>>,
    /// The wrist in the arm-only RULA frame.
    pub wrist_in_shoulder_m: Estimate<Point3<f64>>,
    /// The angles.
    pub angles: Estimate<ArmAngles>,
    /// Upper-arm score (needs no handle and no wrist).
    pub upper_arm: Estimate<UpperArmScore>,
    /// Lower-arm score (needs no handle).
    pub lower_arm: Estimate<LowerArmScore>,
    /// The thesis's arm-only RULA (Table A, 1..9).
    pub arm_rula: Estimate<ArmRula>,
    /// The full RULA (1..7) with this arm as group A.
    pub full_rula: Estimate<RulaScore>,
}

/// Everything computed for one frame.
#[derive(Debug, Clone, PartialEq)]
pub struct FrameResult {
    /// The frame's time, seconds.
    pub time_s: f64,
    /// Joint centres in the camera frame (filtered when the filter is on), metres.
    pub joints: [Estimate<Point3<f64>>; 17],
    /// The torso frame, `camera_from_torso`.
    pub camera_from_torso: Estimate<Isometry3<f64>>,
    /// The right arm.
    pub right: ArmResult,
    /// The left arm.
    pub left: ArmResult,
    /// Trunk angles.
    pub trunk: Estimate<TrunkAngles>,
    /// Neck angles.
    pub neck: Estimate<NeckAngles>,
}

impl FrameResult {
    /// The arm of a side.
    #[must_use]
    pub fn arm(&self, side: Side) -> &ArmResult {
        match side {
            Side::Left => &self.left,
            Side::Right => &self.right,
        }
    }

    /// A result where everything is unknown for one reason (for example a frame whose input
    /// files could not be read).
    #[must_use]
    pub fn all_unknown(time_s: f64, reason: &Unknown) -> Self {
        fn u<T>(reason: &Unknown) -> Estimate<T> {
            Estimate::Unknown(reason.clone())
        }
        let arm = |side| ArmResult {
            side,
            camera_from_shoulder: u(reason),
            elbow_in_shoulder_m: u(reason),
            wrist_in_shoulder_m: u(reason),
            angles: u(reason),
            upper_arm: u(reason),
            lower_arm: u(reason),
            arm_rula: u(reason),
            full_rula: u(reason),
        };
        Self {
            time_s,
            joints: std::array::from_fn(|_| u(reason)),
            camera_from_torso: u(reason),
            right: arm(Side::Right),
            left: arm(Side::Left),
            trunk: u(reason),
            neck: u(reason),
        }
    }
}

/// Live RULA from RGB-D keypoints: holds the intrinsics, the settings and the filters.
#[derive(Debug, Clone)]
pub struct LiveRula {
    intrinsics: Intrinsics,
    settings: LiveSettings,
    filters: [PointFilter; 17],
    /// Right upper arm, right forearm, left upper arm, left forearm, neck (the shoulders'
    /// midpoint to the head model's centre).
    segments: [SegmentCalibration; 5],
    torso: TorsoCalibration,
}

impl LiveRula {
    /// A processor for one camera stream.
    ///
    /// # Errors
    /// [`DepthPoseError::InvalidSetting`] when a setting is out of range.
    pub fn new(intrinsics: Intrinsics, settings: LiveSettings) -> Result<Self, DepthPoseError> {
        settings.validate()?;
        let filter = PointFilter::new(settings.filter.unwrap_or_default());
        Ok(Self {
            intrinsics,
            settings,
            filters: [filter; 17],
            segments: [SegmentCalibration::EMPTY; 5],
            torso: TorsoCalibration::EMPTY,
        })
    }

    /// The intrinsics.
    #[must_use]
    pub fn intrinsics(&self) -> &Intrinsics {
        &self.intrinsics
    }

    /// The settings.
    #[must_use]
    pub fn settings(&self) -> &LiveSettings {
        &self.settings
    }

    /// Forgets the filters' history (call after a pause or a change of operator).
    pub fn reset(&mut self) {
        for f in &mut self.filters {
            f.reset();
        }
    }

    /// Forgets the calibrated limb lengths too (a change of operator).
    pub fn reset_calibration(&mut self) {
        self.reset();
        self.segments = [SegmentCalibration::EMPTY; 5];
        self.torso = TorsoCalibration::EMPTY;
    }

    /// The calibrated lengths, metres: right upper arm, right forearm, left upper arm, left
    /// forearm (`None` while still calibrating).
    #[must_use]
    pub fn calibrated_lengths_m(&self) -> [Option<f64>; 4] {
        [0, 1, 2, 3].map(|i| self.segments[i].length_m)
    }

    /// The calibrated neck, metres: the shoulders' midpoint to the head model's centre (the
    /// ears' midpoint); `None` while still calibrating.
    #[must_use]
    pub fn calibrated_neck_m(&self) -> Option<f64> {
        self.segments[4].length_m
    }

    /// The calibrated torso, metres: shoulder line, hip line, left side (shoulder to hip),
    /// right side, left shoulder to right hip, right shoulder to left hip; `None` while still
    /// calibrating.
    #[must_use]
    pub fn calibrated_torso_m(&self) -> Option<[f64; 6]> {
        self.torso.lengths_m()
    }

    /// Marks shoulders and hips that the calibrated torso finds hidden, or gathers the torso's
    /// calibration from this frame.
    fn check_torso_occlusion(
        &mut self,
        points: &mut [Result<Point3<f64>, KeypointMiss>; 17],
        occlusion: &OcclusionSettings,
    ) {
        let lifted = *points;
        let offsets = self.settings.offsets;
        let place = |hidden| torso_for_check(&lifted, &offsets, hidden);
        match self.torso.lengths_m() {
            None => self.torso.add(
                place,
                occlusion.calibration_frames as usize,
                occlusion.torso_tolerance_m,
            ),
            Some(lengths) => {
                let hidden = hidden_torso_joints(place, &lengths, occlusion.torso_tolerance_m);
                for (moved, i) in hidden.into_iter().zip(TORSO) {
                    if let Some(in_front_m) = moved {
                        points[i] = Err(KeypointMiss::Occluded {
                            in_front_m,
                            segment: TORSO_SEGMENT,
                        });
                    }
                }
            }
        }
    }

    /// Marks elbows and wrists whose depth is in front of where the calibrated lengths allow,
    /// and gathers calibration lengths from the others.
    fn check_occlusion(
        &mut self,
        points: &mut [Result<Point3<f64>, KeypointMiss>; 17],
        occlusion: &OcclusionSettings,
    ) {
        let chains = [
            (
                0,
                Joint::RightShoulder,
                Joint::RightElbow,
                "right upper arm",
                self.settings.body.upper_arm_m,
            ),
            (
                1,
                Joint::RightElbow,
                Joint::RightWrist,
                "right forearm",
                self.settings.body.forearm_m,
            ),
            (
                2,
                Joint::LeftShoulder,
                Joint::LeftElbow,
                "left upper arm",
                self.settings.body.upper_arm_m,
            ),
            (
                3,
                Joint::LeftElbow,
                Joint::LeftWrist,
                "left forearm",
                self.settings.body.forearm_m,
            ),
        ];
        for (i, from, to, segment, [min_m, max_m]) in chains {
            let (Ok(a), Ok(b)) = (points[from.index()], points[to.index()]) else {
                continue;
            };
            match self.segments[i].length_m {
                None => {
                    let l = (b - a).norm();
                    if (min_m..=max_m).contains(&l) {
                        self.segments[i].add(l, occlusion.calibration_frames as usize);
                    }
                }
                Some(length) => {
                    if let Some(in_front_m) =
                        in_front_of_allowed(&a, &b, length, occlusion.tolerance_m)
                        && in_front_m > occlusion.tolerance_m
                    {
                        points[to.index()] = Err(KeypointMiss::Occluded {
                            in_front_m,
                            segment,
                        });
                    }
                }
            }
        }
    }

    /// Marks both ears occluded when the head model's centre (the ears' midpoint) lies in
    /// front of where the calibrated neck (shoulders' midpoint to that centre) allows: the
    /// head model took its depth from something in front of the head (a raised hand).
    fn check_head_occlusion(
        &mut self,
        shoulders_mid: Option<Point3<f64>>,
        ears: &mut (Lifted, Lifted),
        occlusion: &OcclusionSettings,
    ) {
        let (Some(s), Ok(l), Ok(r)) = (shoulders_mid, &ears.0, &ears.1) else {
            return;
        };
        let centre = Point3::from((l.coords + r.coords) / 2.0);
        match self.segments[4].length_m {
            None => {
                let length = (centre - s).norm();
                if (NECK_M[0]..=NECK_M[1]).contains(&length) {
                    self.segments[4].add(length, occlusion.calibration_frames as usize);
                }
            }
            Some(length) => {
                if let Some(in_front_m) =
                    in_front_of_allowed(&s, &centre, length, occlusion.body_tolerance_m)
                    && in_front_m > occlusion.body_tolerance_m
                {
                    let miss = KeypointMiss::Occluded {
                        in_front_m,
                        segment: NECK,
                    };
                    *ears = (Err(miss), Err(miss));
                }
            }
        }
    }

    /// Lifts the keypoints to 3D without filtering (joint centres in the camera frame).
    #[must_use]
    pub fn lift(&self, keypoints: &Keypoints2d, depth: &DepthView<'_>) -> Skeleton3d {
        Skeleton3d::new(Joint::ALL.map(|joint| self.lift_joint(keypoints, depth, joint)))
    }

    fn lift_joint(
        &self,
        keypoints: &Keypoints2d,
        depth: &DepthView<'_>,
        joint: Joint,
    ) -> Result<Point3<f64>, KeypointMiss> {
        let s = &self.settings;
        let k = keypoints.get(joint).ok_or(KeypointMiss::NotDetected)?;
        if k.score.is_nan() || k.score < s.confidence_threshold {
            return Err(KeypointMiss::LowConfidence {
                score: k.score,
                threshold: s.confidence_threshold,
            });
        }
        let pixel: Point2<f64> = k.pixel;
        if !(pixel.x.is_finite() && pixel.y.is_finite() && self.intrinsics.contains(pixel)) {
            return Err(KeypointMiss::OutsideImage);
        }
        let z = patch_depth_m(depth, pixel, &s.depth).map_err(|m| match m {
            DepthMiss::OutsideImage => KeypointMiss::OutsideImage,
            DepthMiss::TooFewValid { inliers, required } => {
                KeypointMiss::NoDepth { inliers, required }
            }
        })?;
        let surface = self.intrinsics.deproject(pixel, z, s.deprojection);
        let offset = s.offsets.of(joint);
        let range = surface.coords.norm();
        Ok(if offset > 0.0 && range > 0.0 {
            Point3::from(surface.coords * ((range + offset) / range))
        } else {
            surface
        })
    }

    /// Processes one frame. Never fails: what the frame lacks is [`Estimate::Unknown`].
    pub fn process(&mut self, frame: &Frame<'_>) -> FrameResult {
        if !frame.time_s.is_finite() {
            return FrameResult::all_unknown(
                frame.time_s,
                &Unknown::InvalidFrame {
                    what: "time is not finite",
                },
            );
        }
        if frame.depth.width() != self.intrinsics.width
            || frame.depth.height() != self.intrinsics.height
        {
            return FrameResult::all_unknown(
                frame.time_s,
                &Unknown::DepthSizeMismatch {
                    depth_width: frame.depth.width(),
                    depth_height: frame.depth.height(),
                    width: self.intrinsics.width,
                    height: self.intrinsics.height,
                },
            );
        }
        let Some(keypoints) = frame.keypoints else {
            return FrameResult::all_unknown(
                frame.time_s,
                &Unknown::InvalidFrame {
                    what: "no person detected",
                },
            );
        };
        let mut points = [Err(KeypointMiss::NotDetected); 17];
        for joint in Joint::ALL {
            points[joint.index()] = self.lift_joint(keypoints, &frame.depth, joint);
        }
        if let Some(occlusion) = self.settings.occlusion {
            if occlusion.torso_check {
                self.check_torso_occlusion(&mut points, &occlusion);
            }
            self.check_occlusion(&mut points, &occlusion);
        }
        // After the occlusion check, which calibrates and checks with the fixed offsets.
        crate::limbs::apply_limb_offsets(&mut points, &self.settings.offsets);
        // The head is checked against the shoulders as measured, before the filter.
        let raw_shoulders = match (
            points[Joint::LeftShoulder.index()],
            points[Joint::RightShoulder.index()],
        ) {
            (Ok(l), Ok(r)) => Some(Point3::from((l.coords + r.coords) / 2.0)),
            _ => None,
        };
        if self.settings.filter.is_some() {
            for joint in Joint::ALL {
                let i = joint.index();
                if matches!(joint, Joint::LeftEar | Joint::RightEar) && self.settings.head.is_some()
                {
                    continue;
                }
                if let Ok(p) = points[i] {
                    points[i] = Ok(self.filters[i].filter(frame.time_s, p));
                }
            }
        }
        if let Some(head) = self.settings.head {
            let mut ears = self.head_model_ears(keypoints, &frame.depth, &head, raw_shoulders);
            if let Some(occlusion) = self.settings.occlusion {
                self.check_head_occlusion(raw_shoulders, &mut ears, &occlusion);
            }
            if head.face_fit {
                ears = self.face_fitted_ears(keypoints, &head, ears, raw_shoulders);
            }
            for (joint, ear) in [(Joint::LeftEar, ears.0), (Joint::RightEar, ears.1)] {
                let i = joint.index();
                points[i] = match (ear, self.settings.filter.is_some()) {
                    (Ok(p), true) => Ok(self.filters[i].filter(frame.time_s, p)),
                    (other, _) => other,
                };
            }
        }
        let skeleton = Skeleton3d::new(points);
        evaluate(&skeleton, frame.time_s, frame.handle, &self.settings)
    }

    /// The ears from [`HeadModel`]: (left, right).
    fn head_model_ears(
        &self,
        keypoints: &Keypoints2d,
        depth: &DepthView<'_>,
        head: &HeadModel,
        shoulders_mid: Option<Point3<f64>>,
    ) -> (
        Result<Point3<f64>, KeypointMiss>,
        Result<Point3<f64>, KeypointMiss>,
    ) {
        let s = &self.settings;
        let pixel = |joint| -> Result<Point2<f64>, KeypointMiss> {
            let k = keypoints.get(joint).ok_or(KeypointMiss::NotDetected)?;
            if k.score.is_nan() || k.score < s.confidence_threshold {
                return Err(KeypointMiss::LowConfidence {
                    score: k.score,
                    threshold: s.confidence_threshold,
                });
            }
            if !(k.pixel.x.is_finite()
                && k.pixel.y.is_finite()
                && self.intrinsics.contains(k.pixel))
            {
                return Err(KeypointMiss::OutsideImage);
            }
            Ok(k.pixel)
        };
        let (left, right) = match (pixel(Joint::LeftEar), pixel(Joint::RightEar)) {
            (Ok(l), Ok(r)) => (l, r),
            (l, r) => {
                // One ear alone cannot place the head: both are unknown.
                let miss = l.err().or(r.err()).unwrap_or(KeypointMiss::NotDetected);
                return (Err(miss), Err(miss));
            }
        };
        let mid = Point2::new((left.x + right.x) / 2.0, (left.y + right.y) / 2.0);
        let z = match patch_depth_m(depth, mid, &s.depth) {
            Ok(z) => z,
            Err(m) => {
                let miss = match m {
                    DepthMiss::OutsideImage => KeypointMiss::OutsideImage,
                    DepthMiss::TooFewValid { inliers, required } => {
                        KeypointMiss::NoDepth { inliers, required }
                    }
                };
                return (Err(miss), Err(miss));
            }
        };
        let surface = self.intrinsics.deproject(mid, z, s.deprojection).coords;
        let Some(toward) = surface.try_normalize(1e-9) else {
            return (
                Err(KeypointMiss::OutsideImage),
                Err(KeypointMiss::OutsideImage),
            );
        };
        let centre = surface + head.head_radius_m * toward;
        let h = head.ear_half_width_m;
        // Near and far points of a ray on the sphere of radius `radius` about the centre, and
        // how well the depth along the ray is conditioned there (the cosine between the ray
        // and the sphere's normal: 0 where the ray grazes the sphere).
        let candidates = |p: Point2<f64>, radius: f64| {
            let d = self
                .intrinsics
                .deproject(p, 1.0, s.deprojection)
                .coords
                .try_normalize(1e-12)
                .unwrap_or_else(nalgebra::Vector3::z);
            let b = d.dot(&centre);
            let disc = b * b - centre.norm_squared() + radius * radius;
            let root = disc.max(0.0).sqrt();
            ([(b - root) * d, (b + root) * d], root / radius)
        };
        let ((cl, wl), (cr, wr)) = (candidates(left, h), candidates(right, h));
        // Two pairs put the ears on opposite sides of the centre: the true one and its mirror
        // image in the plane across the line of sight (the head turned the other way). The
        // nose, in front of the face, tells them apart: the head's forward (up x ear line)
        // points toward it.
        // The head's up: along the neck (the shoulders' midpoint to the head's centre, the
        // neck proxy the neck angles use), not gravity's: with the trunk and the neck bent
        // forward, the nose's horizontal direction overstates the head's turn by
        // 1 / cos(bend) (39° read for 28° at 50° of bend). Gravity's when the shoulders are
        // unknown or the neck implausible.
        let up = self.head_up(&centre, shoulders_mid);
        let nose = pixel(Joint::Nose)
            .ok()
            .map(|p| candidates(p, head.nose_from_centre_m));
        let mut pairs = [
            (0.0, cl[0], cr[0]),
            (0.0, cl[0], cr[1]),
            (0.0, cl[1], cr[0]),
            (0.0, cl[1], cr[1]),
        ];
        for pair in &mut pairs {
            pair.0 = ((pair.1 - centre) + (pair.2 - centre)).norm();
        }
        pairs.sort_by(|a, b| a.0.total_cmp(&b.0));
        let best = match nose {
            Some((points, _)) if head.nose_from_centre_m > 0.0 => {
                let toward_nose = points[0] - centre;
                let facing = |p: &(f64, nalgebra::Vector3<f64>, nalgebra::Vector3<f64>)| {
                    up.cross(&(p.2 - p.1)).dot(&toward_nose)
                };
                if facing(&pairs[1]) > facing(&pairs[0]) {
                    pairs[1]
                } else {
                    pairs[0]
                }
            }
            _ => pairs[0],
        };
        let ear_line = best.2 - best.1;
        // In a frontal view both ear rays graze the sphere and the ear line's depth is poorly
        // conditioned, while the nose faces the camera: the nose (on the sphere of
        // `nose_from_centre_m`, near point) then gives the head's right axis as
        // forward x up. The two estimates are blended by their conditioning.
        let fused = match nose {
            Some((points, w_nose)) if head.nose_from_centre_m > 0.0 => {
                let forward = points[0] - centre;
                let forward = forward - forward.dot(&up) * up;
                match forward.cross(&up).try_normalize(1e-9) {
                    Some(right) => {
                        let w_ears = wl.min(wr);
                        let from_ears = ear_line.try_normalize(1e-9).unwrap_or(right);
                        let blend =
                            (w_ears * from_ears + w_nose * right) / (w_ears + w_nose).max(1e-9);
                        blend.try_normalize(1e-9).unwrap_or(from_ears) * (2.0 * h)
                    }
                    None => ear_line,
                }
            }
            _ => ear_line,
        };
        (
            Ok(Point3::from(centre - fused / 2.0)),
            Ok(Point3::from(centre + fused / 2.0)),
        )
    }

    /// The head's up for the face fit, as [`Self::head_model_ears`] takes it: along the neck
    /// (shoulders' midpoint to the head's centre), gravity's when that is unknown or
    /// implausible.
    fn head_up(
        &self,
        centre: &nalgebra::Vector3<f64>,
        shoulders_mid: Option<Point3<f64>>,
    ) -> nalgebra::Vector3<f64> {
        shoulders_mid
            .map(|s| centre - s.coords)
            .filter(|n| (NECK_M[0]..=NECK_M[1]).contains(&n.norm()))
            .and_then(|n| n.try_normalize(1e-9))
            .unwrap_or(self.settings.body.up_in_camera)
    }

    /// The ears of [`Self::head_model_ears`] refined by the face fit (after the head's
    /// occlusion check, which keeps judging the depth's own centre).
    fn face_fitted_ears(
        &self,
        keypoints: &Keypoints2d,
        head: &HeadModel,
        ears: (Lifted, Lifted),
        shoulders_mid: Option<Point3<f64>>,
    ) -> (Lifted, Lifted) {
        let (Ok(l), Ok(r)) = ears else {
            return ears;
        };
        let centre = (l.coords + r.coords) / 2.0;
        let Some(ray) = centre.try_normalize(1e-9) else {
            return ears;
        };
        let up = self.head_up(&centre, shoulders_mid);
        let (centre, line) = self.fit_face(keypoints, head, &ray, centre, r - l, up);
        (
            Ok(Point3::from(centre - line / 2.0)),
            Ok(Point3::from(centre + line / 2.0)),
        )
    }

    /// The head's centre and ear line (left to right ear) refined by the rigid fit to the five
    /// face keypoints (`crate::head`), from the model's `centre`, `ear_line` and `up`; these
    /// unchanged when the fit cannot run (fewer than three face keypoints, a degenerate start).
    fn fit_face(
        &self,
        keypoints: &Keypoints2d,
        head: &HeadModel,
        ray: &nalgebra::Vector3<f64>,
        centre: nalgebra::Vector3<f64>,
        ear_line: nalgebra::Vector3<f64>,
        up: nalgebra::Vector3<f64>,
    ) -> (nalgebra::Vector3<f64>, nalgebra::Vector3<f64>) {
        use nalgebra::Vector3;
        let s = &self.settings;
        let Some(right) = ear_line.try_normalize(1e-9) else {
            return (centre, ear_line);
        };
        let Some(up) = (up - up.dot(&right) * right).try_normalize(1e-9) else {
            return (centre, ear_line);
        };
        let start = crate::head::HeadPose {
            centre,
            rotation: nalgebra::Matrix3::from_columns(&[right, up.cross(&right), up]),
        };
        let pixels = [
            Joint::Nose,
            Joint::LeftEye,
            Joint::RightEye,
            Joint::LeftEar,
            Joint::RightEar,
        ]
        .map(|joint| {
            keypoints
                .get(joint)
                .filter(|k| {
                    k.score >= s.confidence_threshold
                        && k.pixel.x.is_finite()
                        && k.pixel.y.is_finite()
                        && self.intrinsics.contains(k.pixel)
                })
                .map(|k| k.pixel)
        });
        let [ex, ey, ez] = head.eye_in_head_m;
        let h = head.ear_half_width_m;
        let fit = crate::head::FaceFit {
            template_m: [
                Vector3::from(head.nose_in_head_m),
                Vector3::new(-ex, ey, ez),
                Vector3::new(ex, ey, ez),
                Vector3::new(-h, 0.0, 0.0),
                Vector3::new(h, 0.0, 0.0),
            ],
            keypoint_sigma_px: head.keypoint_sigma_px,
            centre_depth_sigma_m: head.centre_depth_sigma_m,
        };
        match crate::head::fit_face(&self.intrinsics, &fit, &pixels, ray, &start) {
            Some(pose) => (pose.centre, pose.rotation.column(0) * (2.0 * h)),
            None => (centre, ear_line),
        }
    }
}

/// Scores a 3D skeleton (camera frame): stick model, angles, arm-only and full RULA.
#[must_use]
pub fn evaluate(
    skeleton: &Skeleton3d,
    time_s: f64,
    handle: Option<HandleRotation>,
    settings: &LiveSettings,
) -> FrameResult {
    let joints = Joint::ALL.map(|j| Estimate::from(skeleton.get(j)));
    let torso = body::torso_frame(skeleton, &settings.body);
    let trunk = body::trunk_angles(skeleton, &settings.body);
    let neck = torso
        .as_ref()
        .map_err(Clone::clone)
        .and_then(|t| body::neck_angles(skeleton, t));
    let body_group = body_group(trunk.as_ref(), neck.as_ref(), settings);
    let arm = |side| {
        arm_result(
            skeleton,
            torso.as_ref(),
            side,
            handle,
            body_group.as_ref(),
            settings,
        )
    };
    FrameResult {
        time_s,
        joints,
        camera_from_torso: torso.clone().into(),
        right: arm(Side::Right),
        left: arm(Side::Left),
        trunk: trunk.into(),
        neck: neck.into(),
    }
}

/// The neck and trunk inputs of the full RULA.
fn body_group(
    trunk: Result<&TrunkAngles, &Unknown>,
    neck: Result<&NeckAngles, &Unknown>,
    settings: &LiveSettings,
) -> Result<(RulaNeck, RulaTrunk), Unknown> {
    let p = &settings.posture;
    let neck = neck.map_err(Clone::clone)?;
    let supported = settings.worksheet.trunk_well_supported_sitting;
    let trunk = match trunk {
        Ok(t) => *t,
        // A seated operator whose trunk the observer says is well supported scores trunk 1
        // whatever its flexion; hips out of frame (under the desk) then do not make the full
        // RULA unknown. Twist and side bend cannot be measured without the hips and are taken
        // as absent: that is the worksheet's statement, not a measurement.
        Err(Unknown::Keypoint { .. }) if supported => TrunkAngles {
            flexion_deg: 0.0,
            side_bend_deg: 0.0,
            twist_deg: 0.0,
        },
        Err(u) => return Err(u.clone()),
    };
    let neck_flexion =
        if neck.flexion_deg < 0.0 && neck.flexion_deg >= -p.neck_neutral_tolerance_deg {
            0.0
        } else {
            neck.flexion_deg
        };
    Ok((
        RulaNeck {
            flexion_deg: neck_flexion,
            twisted: neck.twist_deg.abs() > p.neck_twist_deg,
            side_bent: neck.side_bend_deg.abs() > p.neck_side_bend_deg,
        },
        RulaTrunk {
            flexion_deg: trunk.flexion_deg,
            twisted: trunk.twist_deg.abs() > p.trunk_twist_deg,
            side_bent: trunk.side_bend_deg.abs() > p.trunk_side_bend_deg,
            well_supported_sitting: supported,
        },
    ))
}

fn arm_result(
    skeleton: &Skeleton3d,
    torso: Result<&Isometry3<f64>, &Unknown>,
    side: Side,
    handle: Option<HandleRotation>,
    body_group: Result<&(RulaNeck, RulaTrunk), &Unknown>,
    settings: &LiveSettings,
) -> ArmResult {
    let pose = torso
        .map_err(Clone::clone)
        .and_then(|t| body::camera_from_shoulder(skeleton, t, side));
    let geometry = torso
        .map_err(Clone::clone)
        .and_then(|t| body::arm_geometry(skeleton, t, side, &settings.body));
    let angles = geometry.as_ref().map_err(Clone::clone).map(|g| {
        let a = arm::shoulder_angles(&g.elbow_in_shoulder_m);
        let e = g.elbow_in_shoulder_m.coords;
        let r = e.norm().max(f64::MIN_POSITIVE);
        let hanging = e.x.hypot(e.y) < 1e-9;
        ArmAngles {
            pitch_deg: a.pitch_deg,
            abduction_deg: (e.x / r).clamp(-1.0, 1.0).asin().to_degrees(),
            elevation_plane_deg: if hanging {
                0.0
            } else {
                e.x.atan2(e.y).to_degrees()
            },
            elevation_deg: (-e.z / r).clamp(-1.0, 1.0).acos().to_degrees(),
            elbow_bend_deg: arm::elbow_bend_deg(&g.elbow_in_shoulder_m, &g.wrist_in_shoulder_m),
            wrist_x_m: g.wrist_in_shoulder_m.x,
        }
    });
    let s = &settings.arm;
    let elbow = torso
        .map_err(Clone::clone)
        .and_then(|t| body::elbow_in_shoulder(skeleton, t, side, &settings.body));
    let upper = elbow
        .as_ref()
        .map_err(Clone::clone)
        .map(|e| s.upper_arm(arm::shoulder_angles(e)));
    let lower = angles
        .as_ref()
        .map_err(Clone::clone)
        .map(|a| s.lower_arm(a.elbow_bend_deg, a.wrist_x_m));
    let handle = handle.ok_or(Unknown::HandleRotationNotSupplied);
    let arm_rula = geometry.as_ref().map_err(Clone::clone).and_then(|g| {
        let h = handle.clone()?;
        let posture = ArmPosture::try_new(
            g.elbow_in_shoulder_m,
            g.wrist_in_shoulder_m,
            h.yaw_deg,
            h.roll_deg,
        )
        .map_err(Unknown::Rejected)?;
        Ok(arm::score_arm(&posture, s))
    });
    let full_rula = angles.as_ref().map_err(Clone::clone).and_then(|a| {
        let h = handle.clone()?;
        let (neck, trunk) = *body_group.map_err(Clone::clone)?;
        let w = &settings.worksheet;
        let posture = RulaPosture {
            upper_arm: RulaUpperArm {
                flexion_deg: a.pitch_deg,
                shoulder_raised: w.shoulder_raised,
                abducted: a.abduction_deg >= s.abduction_deg,
                supported_or_leaning: w.arm_supported_or_leaning,
            },
            lower_arm: RulaLowerArm {
                flexion_deg: a.elbow_bend_deg,
                across_midline_or_out_to_side: a.wrist_x_m < s.wrist_x_min_m
                    || a.wrist_x_m > s.wrist_x_max_m,
            },
            wrist: RulaWrist {
                flexion_deg: h.yaw_deg,
                deviated: w.wrist_deviated,
                twist: if h.roll_deg.abs() <= s.wrist_roll_limit_deg {
                    WristTwist::MidRange
                } else {
                    WristTwist::EndOfRange
                },
            },
            neck,
            trunk,
            legs: w.legs,
            arm_load: w.arm_load,
            body_load: w.body_load,
        };
        score_rula(&posture, &settings.rula).map_err(Unknown::Rejected)
    });
    ArmResult {
        side,
        camera_from_shoulder: pose.into(),
        elbow_in_shoulder_m: elbow.into(),
        wrist_in_shoulder_m: geometry
            .as_ref()
            .map(|g| g.wrist_in_shoulder_m)
            .map_err(Clone::clone)
            .into(),
        angles: angles.into(),
        upper_arm: upper.into(),
        lower_arm: lower.into(),
        arm_rula: arm_rula.into(),
        full_rula: full_rula.into(),
    }
}

/// `device_from_shoulder = device_from_camera * camera_from_shoulder`: the EW's placement in
/// the leader device's frame, given the camera-to-device calibration.
#[must_use]
pub fn device_from_shoulder(
    device_from_camera: &Isometry3<f64>,
    camera_from_shoulder: &Isometry3<f64>,
) -> Isometry3<f64> {
    device_from_camera * camera_from_shoulder
}
