//! The 3D stick model: torso frame, shoulder frames, arm points in the shoulder frame, and
//! trunk and neck angles.
//!
//! Frames (all right-handed, metres):
//! - **camera**: librealsense's (`x` right, `y` down, `z` forward).
//! - **torso**: origin at the shoulders' midpoint; `x` toward the operator's right shoulder,
//!   `z` up along the trunk (hips' midpoint → shoulders' midpoint) or along gravity
//!   ([`UpAxis`]), `y = z × x` forward (the way the operator faces).
//! - **shoulder** (`camera_from_shoulder`): the torso axes at one shoulder joint. The arm-only
//!   RULA's frame is this one for the right arm; for the left arm its `x` is mirrored
//!   (positive away from the body, the spec's convention), which is a reflection, so the
//!   published pose stays right-handed and the mirror is applied to the arm's points only.

use nalgebra::{
    Isometry3, Matrix3, Point3, Rotation3, Translation3, Unit, UnitQuaternion, Vector3,
};
use serde::{Deserialize, Serialize};

use crate::coco::Joint;
use crate::error::{DepthPoseError, check_setting};
use crate::estimate::{KeypointMiss, Unknown};

/// 3D keypoints in the camera frame, metres, with the reason for each missing one.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Skeleton3d {
    points: [Result<Point3<f64>, KeypointMiss>; 17],
}

impl Skeleton3d {
    /// A skeleton from per-joint outcomes in COCO order.
    #[must_use]
    pub fn new(points: [Result<Point3<f64>, KeypointMiss>; 17]) -> Self {
        Self { points }
    }

    /// A skeleton where every joint is known (synthetic data, tests).
    #[must_use]
    pub fn from_points(points: [Point3<f64>; 17]) -> Self {
        Self {
            points: points.map(Ok),
        }
    }

    /// The joint's position, or why it is unknown.
    ///
    /// # Errors
    /// [`Unknown::Keypoint`] naming the joint.
    pub fn get(&self, joint: Joint) -> Result<Point3<f64>, Unknown> {
        self.points[joint.index()].map_err(|miss| Unknown::Keypoint { joint, miss })
    }

    /// All joints in COCO order.
    pub fn as_array(&self) -> &[Result<Point3<f64>, KeypointMiss>; 17] {
        &self.points
    }
}

/// Which arm.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Side {
    /// The operator's left arm.
    Left,
    /// The operator's right arm.
    Right,
}

impl Side {
    /// `left` or `right`.
    #[must_use]
    pub fn name(self) -> &'static str {
        match self {
            Self::Left => "left",
            Self::Right => "right",
        }
    }

    fn joints(self) -> (Joint, Joint, Joint) {
        match self {
            Self::Left => (Joint::LeftShoulder, Joint::LeftElbow, Joint::LeftWrist),
            Self::Right => (Joint::RightShoulder, Joint::RightElbow, Joint::RightWrist),
        }
    }
}

/// Where the torso frame's `z` (up) comes from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum UpAxis {
    /// Along the trunk, hips' midpoint → shoulders' midpoint (default). Arm angles are then
    /// relative to the trunk, as RULA measures them; needs both hips.
    #[default]
    Trunk,
    /// Along gravity ([`BodySettings::up_in_camera`]). For seated operators whose hips the
    /// desk hides: arm angles are then relative to the vertical, which equals the trunk only
    /// while the operator sits upright (a stated assumption, not a measurement).
    Gravity,
}

/// Settings of the stick model.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct BodySettings {
    /// Source of the torso's up axis. Default [`UpAxis::Trunk`].
    pub up_axis: UpAxis,
    /// Gravity's "up" expressed in the camera frame (unit vector). Default `(0, -1, 0)`: a
    /// level camera (librealsense's `y` points down). Take it from the D435i's IMU or the
    /// mounting when the camera is tilted.
    pub up_in_camera: Vector3<f64>,
    /// Accepted shoulder-to-shoulder distance, metres. Default `[0.2, 0.6]`.
    pub shoulder_width_m: [f64; 2],
    /// Accepted shoulder-to-elbow distance, metres. Default `[0.15, 0.45]`.
    pub upper_arm_m: [f64; 2],
    /// Accepted elbow-to-wrist distance, metres. Default `[0.12, 0.40]`.
    pub forearm_m: [f64; 2],
}

impl Default for BodySettings {
    fn default() -> Self {
        Self {
            up_axis: UpAxis::Trunk,
            up_in_camera: Vector3::new(0.0, -1.0, 0.0),
            shoulder_width_m: [0.2, 0.6],
            upper_arm_m: [0.15, 0.45],
            forearm_m: [0.12, 0.40],
        }
    }
}

impl BodySettings {
    /// Checks the settings.
    ///
    /// # Errors
    /// [`DepthPoseError::InvalidSetting`] naming the field.
    pub fn validate(&self) -> Result<(), DepthPoseError> {
        let n = self.up_in_camera.norm();
        check_setting("body.up_in_camera (norm)", n, 0.999, 1.001, "a unit vector")?;
        for (field, [lo, hi]) in [
            ("body.shoulder_width_m", self.shoulder_width_m),
            ("body.upper_arm_m", self.upper_arm_m),
            ("body.forearm_m", self.forearm_m),
        ] {
            check_setting(field, lo, 0.0, 3.0, "[min, max] with 0 <= min < max <= 3 m")?;
            check_setting(
                field,
                hi,
                lo + 1e-6,
                3.0,
                "[min, max] with 0 <= min < max <= 3 m",
            )?;
        }
        Ok(())
    }
}

fn midpoint(a: &Point3<f64>, b: &Point3<f64>) -> Point3<f64> {
    Point3::from((a.coords + b.coords) / 2.0)
}

fn check_length(
    segment: &'static str,
    a: &Point3<f64>,
    b: &Point3<f64>,
    [min_m, max_m]: [f64; 2],
) -> Result<(), Unknown> {
    let length_m = (a - b).norm();
    if length_m >= min_m && length_m <= max_m {
        Ok(())
    } else {
        Err(Unknown::ImplausibleSegment {
            segment,
            length_m,
            min_m,
            max_m,
        })
    }
}

/// The torso frame, `camera_from_torso`.
///
/// # Errors
/// [`Unknown`] when a shoulder (or, with [`UpAxis::Trunk`], a hip) is missing, the shoulder
/// width is implausible, or the up axis is parallel to the shoulder line.
pub fn torso_frame(
    skeleton: &Skeleton3d,
    settings: &BodySettings,
) -> Result<Isometry3<f64>, Unknown> {
    let ls = skeleton.get(Joint::LeftShoulder)?;
    let rs = skeleton.get(Joint::RightShoulder)?;
    check_length("shoulder line", &ls, &rs, settings.shoulder_width_m)?;
    let mid = midpoint(&ls, &rs);
    let up = match settings.up_axis {
        UpAxis::Trunk => {
            let lh = skeleton.get(Joint::LeftHip)?;
            let rh = skeleton.get(Joint::RightHip)?;
            mid - midpoint(&lh, &rh)
        }
        UpAxis::Gravity => settings.up_in_camera,
    };
    let z = up.try_normalize(1e-6).ok_or(Unknown::Degenerate {
        what: "hips and shoulders coincide",
    })?;
    let right = rs - ls;
    let x = (right - right.dot(&z) * z)
        .try_normalize(1e-3)
        .ok_or(Unknown::Degenerate {
            what: "shoulder line parallel to the up axis",
        })?;
    let y = z.cross(&x);
    let rotation = Rotation3::from_matrix_unchecked(Matrix3::from_columns(&[x, y, z]));
    Ok(Isometry3::from_parts(
        Translation3::from(mid.coords),
        UnitQuaternion::from_rotation_matrix(&rotation),
    ))
}

/// One arm in its shoulder frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ArmGeometry {
    /// The shoulder's pose in the camera frame (torso axes, origin at the shoulder joint).
    pub camera_from_shoulder: Isometry3<f64>,
    /// The elbow in the arm-only RULA frame (x away from the body for this arm, y forward, z up).
    pub elbow_in_shoulder_m: Point3<f64>,
    /// The wrist in the same frame.
    pub wrist_in_shoulder_m: Point3<f64>,
}

/// The shoulder pose alone (needs the torso frame and the shoulder).
///
/// # Errors
/// [`Unknown`] naming what is missing.
pub fn camera_from_shoulder(
    skeleton: &Skeleton3d,
    camera_from_torso: &Isometry3<f64>,
    side: Side,
) -> Result<Isometry3<f64>, Unknown> {
    let (shoulder, _, _) = side.joints();
    let s = skeleton.get(shoulder)?;
    Ok(Isometry3::from_parts(
        Translation3::from(s.coords),
        camera_from_torso.rotation,
    ))
}

fn to_shoulder_frame(
    camera_from_shoulder: &Isometry3<f64>,
    side: Side,
    p: &Point3<f64>,
) -> Point3<f64> {
    let q = camera_from_shoulder.inverse_transform_point(p);
    match side {
        Side::Right => q,
        Side::Left => Point3::new(-q.x, q.y, q.z),
    }
}

fn segment_names(side: Side) -> (&'static str, &'static str) {
    match side {
        Side::Left => ("left upper arm", "left forearm"),
        Side::Right => ("right upper arm", "right forearm"),
    }
}

/// The elbow in the arm's shoulder frame (needs the shoulder and the elbow, not the wrist).
///
/// # Errors
/// [`Unknown`] when a joint is missing or the upper arm's length is implausible.
pub fn elbow_in_shoulder(
    skeleton: &Skeleton3d,
    camera_from_torso: &Isometry3<f64>,
    side: Side,
    settings: &BodySettings,
) -> Result<Point3<f64>, Unknown> {
    let (_, elbow, _) = side.joints();
    let pose = camera_from_shoulder(skeleton, camera_from_torso, side)?;
    let e = skeleton.get(elbow)?;
    check_length(
        segment_names(side).0,
        &Point3::from(pose.translation.vector),
        &e,
        settings.upper_arm_m,
    )?;
    Ok(to_shoulder_frame(&pose, side, &e))
}

/// The arm's elbow and wrist in its shoulder frame.
///
/// # Errors
/// [`Unknown`] when a joint is missing or a segment's length is implausible.
pub fn arm_geometry(
    skeleton: &Skeleton3d,
    camera_from_torso: &Isometry3<f64>,
    side: Side,
    settings: &BodySettings,
) -> Result<ArmGeometry, Unknown> {
    let (_, elbow, wrist) = side.joints();
    let camera_from_shoulder = camera_from_shoulder(skeleton, camera_from_torso, side)?;
    let elbow_in_shoulder_m = elbow_in_shoulder(skeleton, camera_from_torso, side, settings)?;
    let e = skeleton.get(elbow)?;
    let w = skeleton.get(wrist)?;
    check_length(segment_names(side).1, &e, &w, settings.forearm_m)?;
    Ok(ArmGeometry {
        camera_from_shoulder,
        elbow_in_shoulder_m,
        wrist_in_shoulder_m: to_shoulder_frame(&camera_from_shoulder, side, &w),
    })
}

/// Trunk angles against gravity, degrees.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct TrunkAngles {
    /// Forward (positive) or backward lean of hips' midpoint → shoulders' midpoint from the
    /// vertical, in the pelvis's sagittal plane.
    pub flexion_deg: f64,
    /// Lean to the operator's right (positive) or left, in the pelvis's frontal plane.
    pub side_bend_deg: f64,
    /// Rotation of the shoulder line against the hip line about the vertical.
    pub twist_deg: f64,
}

/// Neck angles against the trunk, degrees (proxy: shoulders' midpoint → ears' midpoint).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct NeckAngles {
    /// Forward (positive) or backward lean of the neck proxy from the torso's up axis.
    pub flexion_deg: f64,
    /// Lean of the neck proxy to the operator's right (positive) or left.
    pub side_bend_deg: f64,
    /// Rotation of the ear line against the shoulder line about the torso's up axis.
    pub twist_deg: f64,
}

fn signed_angle_about(axis: &Unit<Vector3<f64>>, from: &Vector3<f64>, to: &Vector3<f64>) -> f64 {
    let f = from - from.dot(axis) * axis.as_ref();
    let t = to - to.dot(axis) * axis.as_ref();
    f.cross(&t).dot(axis).atan2(f.dot(&t)).to_degrees()
}

/// Trunk flexion, side bend and twist against gravity.
///
/// # Errors
/// [`Unknown`] when a shoulder or hip is missing or the hip line is vertical.
pub fn trunk_angles(
    skeleton: &Skeleton3d,
    settings: &BodySettings,
) -> Result<TrunkAngles, Unknown> {
    let ls = skeleton.get(Joint::LeftShoulder)?;
    let rs = skeleton.get(Joint::RightShoulder)?;
    let lh = skeleton.get(Joint::LeftHip)?;
    let rh = skeleton.get(Joint::RightHip)?;
    let g = Unit::try_new(settings.up_in_camera, 1e-9).ok_or(Unknown::Degenerate {
        what: "up_in_camera is zero",
    })?;
    let hip_right = rh - lh;
    let x = (hip_right - hip_right.dot(&g) * g.as_ref())
        .try_normalize(1e-3)
        .ok_or(Unknown::Degenerate {
            what: "hip line is vertical",
        })?;
    let y = g.cross(&x);
    let t = midpoint(&ls, &rs) - midpoint(&lh, &rh);
    Ok(TrunkAngles {
        flexion_deg: t.dot(&y).atan2(t.dot(&g)).to_degrees(),
        side_bend_deg: t.dot(&x).atan2(t.dot(&g)).to_degrees(),
        twist_deg: signed_angle_about(&g, &hip_right, &(rs - ls)),
    })
}

/// Neck angles against the torso frame.
///
/// # Errors
/// [`Unknown`] when an ear is missing (or the torso frame is unknown).
pub fn neck_angles(
    skeleton: &Skeleton3d,
    camera_from_torso: &Isometry3<f64>,
) -> Result<NeckAngles, Unknown> {
    let le = skeleton.get(Joint::LeftEar)?;
    let re = skeleton.get(Joint::RightEar)?;
    let torso_from_camera = camera_from_torso.inverse();
    let n = torso_from_camera * midpoint(&le, &re);
    let ear_line = torso_from_camera.rotation * (re - le);
    Ok(NeckAngles {
        flexion_deg: n.y.atan2(n.z).to_degrees(),
        side_bend_deg: n.x.atan2(n.z).to_degrees(),
        twist_deg: signed_angle_about(&Vector3::z_axis(), &Vector3::x(), &ear_line),
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    /// A skeleton seen by a level camera 1.2 m in front, operator facing it: the operator's
    /// right is the camera's -x, up is -y, forward is -z.
    fn facing_camera(f: impl Fn(Joint) -> Vector3<f64>) -> Skeleton3d {
        // body (x right, y forward, z up) -> camera
        let to_cam = |b: Vector3<f64>| Point3::new(-b.x, -b.z, 1.2 - b.y);
        Skeleton3d::from_points(Joint::ALL.map(|j| to_cam(f(j))))
    }

    fn upright(j: Joint) -> Vector3<f64> {
        match j {
            Joint::RightShoulder => Vector3::new(0.19, 0.0, 0.5),
            Joint::LeftShoulder => Vector3::new(-0.19, 0.0, 0.5),
            Joint::RightHip => Vector3::new(0.15, 0.0, 0.0),
            Joint::LeftHip => Vector3::new(-0.15, 0.0, 0.0),
            Joint::RightElbow => Vector3::new(0.19, 0.0, 0.2),
            Joint::RightWrist => Vector3::new(0.19, 0.29, 0.2),
            Joint::LeftElbow => {
                Vector3::new(-0.19 - 0.3 * 0.5_f64.sin(), 0.0, 0.5 - 0.3 * 0.5_f64.cos())
            }
            Joint::LeftWrist => Vector3::new(-0.19, 0.0, 0.5 - 0.59),
            Joint::RightEar => Vector3::new(0.07, 0.02, 0.67),
            Joint::LeftEar => Vector3::new(-0.07, 0.02, 0.67),
            _ => Vector3::new(0.0, 0.1, 0.7),
        }
    }

    #[test]
    fn torso_frame_axes_follow_the_operator() {
        let sk = facing_camera(upright);
        let t = torso_frame(&sk, &BodySettings::default()).unwrap();
        assert_relative_eq!(
            t.rotation * Vector3::x(),
            Vector3::new(-1.0, 0.0, 0.0),
            epsilon = 1e-12
        );
        assert_relative_eq!(
            t.rotation * Vector3::y(),
            Vector3::new(0.0, 0.0, -1.0),
            epsilon = 1e-12
        );
        assert_relative_eq!(
            t.rotation * Vector3::z(),
            Vector3::new(0.0, -1.0, 0.0),
            epsilon = 1e-12
        );
        assert_relative_eq!(
            t.translation.vector,
            Vector3::new(0.0, -0.5, 1.2),
            epsilon = 1e-12
        );
    }

    #[test]
    fn arm_points_in_the_shoulder_frame_mirror_the_left_arm() {
        let sk = facing_camera(upright);
        let s = BodySettings::default();
        let t = torso_frame(&sk, &s).unwrap();
        let right = arm_geometry(&sk, &t, Side::Right, &s).unwrap();
        assert_relative_eq!(
            right.elbow_in_shoulder_m,
            Point3::new(0.0, 0.0, -0.3),
            epsilon = 1e-12
        );
        assert_relative_eq!(
            right.wrist_in_shoulder_m,
            Point3::new(0.0, 0.29, -0.3),
            epsilon = 1e-12
        );
        let angles = rula_core::arm::shoulder_angles(&right.elbow_in_shoulder_m);
        assert_relative_eq!(angles.pitch_deg, 0.0, epsilon = 1e-9);
        assert_relative_eq!(
            rula_core::arm::elbow_bend_deg(&right.elbow_in_shoulder_m, &right.wrist_in_shoulder_m),
            90.0,
            epsilon = 1e-9
        );
        // The left elbow is out to the operator's left by 0.5 rad: positive x after mirroring.
        let left = arm_geometry(&sk, &t, Side::Left, &s).unwrap();
        assert!(left.elbow_in_shoulder_m.x > 0.1);
        let a = rula_core::arm::shoulder_angles(&left.elbow_in_shoulder_m);
        assert_relative_eq!(a.abduction_deg, 0.5_f64.to_degrees(), epsilon = 1e-9);
        // The published pose is a proper rotation at the left shoulder.
        assert_relative_eq!(
            left.camera_from_shoulder.translation.vector,
            Vector3::new(0.19, -0.5, 1.2),
            epsilon = 1e-12
        );
    }

    #[test]
    fn trunk_flexion_and_neck_proxy() {
        // Lean the upper body 30 degrees forward about the hip axis.
        let lean = 30_f64.to_radians();
        let sk = facing_camera(|j| {
            let b = upright(j);
            if matches!(j, Joint::LeftHip | Joint::RightHip) {
                b
            } else {
                Vector3::new(
                    b.x,
                    b.y * lean.cos() + b.z * lean.sin(),
                    -b.y * lean.sin() + b.z * lean.cos(),
                )
            }
        });
        let s = BodySettings::default();
        let trunk = trunk_angles(&sk, &s).unwrap();
        assert_relative_eq!(trunk.flexion_deg, 30.0, epsilon = 1e-9);
        assert_relative_eq!(trunk.side_bend_deg, 0.0, epsilon = 1e-9);
        assert_relative_eq!(trunk.twist_deg, 0.0, epsilon = 1e-9);
        // The neck proxy leans with the trunk, so against the trunk it is unchanged:
        // atan2(0.02, 0.17) from the upright skeleton.
        let t = torso_frame(&sk, &s).unwrap();
        let neck = neck_angles(&sk, &t).unwrap();
        assert_relative_eq!(
            neck.flexion_deg,
            0.02_f64.atan2(0.17).to_degrees(),
            epsilon = 1e-9
        );
    }

    #[test]
    fn missing_and_degenerate_inputs_are_unknown() {
        let mut points = *facing_camera(upright).as_array();
        points[Joint::LeftHip.index()] = Err(KeypointMiss::NotDetected);
        let sk = Skeleton3d::new(points);
        let s = BodySettings::default();
        assert_eq!(
            torso_frame(&sk, &s),
            Err(Unknown::Keypoint {
                joint: Joint::LeftHip,
                miss: KeypointMiss::NotDetected
            })
        );
        // With the gravity axis the hips are not needed.
        let g = BodySettings {
            up_axis: UpAxis::Gravity,
            ..s
        };
        assert!(torso_frame(&sk, &g).is_ok());
        assert!(trunk_angles(&sk, &g).is_err());
        // Shoulders 5 cm apart: implausible.
        let narrow = facing_camera(|j| match j {
            Joint::RightShoulder => Vector3::new(0.025, 0.0, 0.5),
            Joint::LeftShoulder => Vector3::new(-0.025, 0.0, 0.5),
            _ => upright(j),
        });
        assert!(matches!(
            torso_frame(&narrow, &s),
            Err(Unknown::ImplausibleSegment { .. })
        ));
        // A wrist 1 m from the elbow (background depth): implausible forearm.
        let far = facing_camera(|j| {
            if j == Joint::RightWrist {
                Vector3::new(0.19, -1.0, 0.2)
            } else {
                upright(j)
            }
        });
        let t = torso_frame(&far, &s).unwrap();
        assert!(matches!(
            arm_geometry(&far, &t, Side::Right, &s),
            Err(Unknown::ImplausibleSegment { .. })
        ));
    }
}
