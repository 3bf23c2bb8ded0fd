//! Synthetic recordings with known angles and positions, for tests, fixtures and benchmarks.
//!
//! The header follows MVN's 23-segment, 22-joint body model (names and order
//! as in the spec `ergonomic-scoring.md`); each frame is built from a
//! [`SyntheticPose`] whose every number is the ground truth: joint angles go
//! verbatim into `jointAngle`, and the segment positions come from a small,
//! documented stick model, so the trunk angle and the hand, toe and pelvis
//! positions are known exactly.
//!
//! The stick model (metres, global frame, z up, heading ψ about z):
//! forward `f = (cos ψ, sin ψ, 0)`, left `l = (−sin ψ, cos ψ, 0)`. The pelvis
//! is at `pelvis_m`; the neck is at `pelvis + 0.5 (sin θ f + cos θ z)` for
//! trunk flexion θ (the spine segments L5, L3, T12, T8 lie on that line at
//! 0.2, 0.4, 0.6, 0.8); the head 0.1 above the neck; the shoulders 0.18 to
//! each side of T8; hands at `hand_m` when given, else hanging 0.6 below
//! the shoulders; feet and toes on the floor 0.1 to each side, toes 0.15
//! forward.

use nalgebra::{Point3, Quaternion, Vector3};
use rula_core::reba::profile::{MeasuredArm, MeasuredPosture};

use crate::frame::{Channel, Frame, FrameKind};
use crate::header::{
    Configuration, ContactDefinition, ErgonomicJointAngle, Header, Joint, MvnInfo, Segment,
    SegmentPoint, Subject,
};

/// MVN's body segments in file order.
pub const SEGMENTS: [&str; 23] = [
    "Pelvis",
    "L5",
    "L3",
    "T12",
    "T8",
    "Neck",
    "Head",
    "RightShoulder",
    "RightUpperArm",
    "RightForeArm",
    "RightHand",
    "LeftShoulder",
    "LeftUpperArm",
    "LeftForeArm",
    "LeftHand",
    "RightUpperLeg",
    "RightLowerLeg",
    "RightFoot",
    "RightToe",
    "LeftUpperLeg",
    "LeftLowerLeg",
    "LeftFoot",
    "LeftToe",
];

/// MVN's joints in file order, with the segments they connect.
pub const JOINTS: [(&str, &str, &str); 22] = [
    ("jL5S1", "Pelvis", "L5"),
    ("jL4L3", "L5", "L3"),
    ("jL1T12", "L3", "T12"),
    ("jT9T8", "T12", "T8"),
    ("jT1C7", "T8", "Neck"),
    ("jC1Head", "Neck", "Head"),
    ("jRightT4Shoulder", "T8", "RightShoulder"),
    ("jRightShoulder", "RightShoulder", "RightUpperArm"),
    ("jRightElbow", "RightUpperArm", "RightForeArm"),
    ("jRightWrist", "RightForeArm", "RightHand"),
    ("jLeftT4Shoulder", "T8", "LeftShoulder"),
    ("jLeftShoulder", "LeftShoulder", "LeftUpperArm"),
    ("jLeftElbow", "LeftUpperArm", "LeftForeArm"),
    ("jLeftWrist", "LeftForeArm", "LeftHand"),
    ("jRightHip", "Pelvis", "RightUpperLeg"),
    ("jRightKnee", "RightUpperLeg", "RightLowerLeg"),
    ("jRightAnkle", "RightLowerLeg", "RightFoot"),
    ("jRightBallFoot", "RightFoot", "RightToe"),
    ("jLeftHip", "Pelvis", "LeftUpperLeg"),
    ("jLeftKnee", "LeftUpperLeg", "LeftLowerLeg"),
    ("jLeftAnkle", "LeftLowerLeg", "LeftFoot"),
    ("jLeftBallFoot", "LeftFoot", "LeftToe"),
];

/// The 17 sensors of a full-body suit.
const SENSORS_FULL: [&str; 17] = [
    "Pelvis",
    "T8",
    "Head",
    "RightShoulder",
    "RightUpperArm",
    "RightForeArm",
    "RightHand",
    "LeftShoulder",
    "LeftUpperArm",
    "LeftForeArm",
    "LeftHand",
    "RightUpperLeg",
    "RightLowerLeg",
    "RightFoot",
    "LeftUpperLeg",
    "LeftLowerLeg",
    "LeftFoot",
];

/// MVN's ergonomic joint angles.
const ERGONOMIC: [(&str, &str, &str); 6] = [
    ("T8_Head", "T8", "Head"),
    ("T8_LeftUpperArm", "T8", "LeftUpperArm"),
    ("T8_RightUpperArm", "T8", "RightUpperArm"),
    ("Pelvis_T8", "Pelvis", "T8"),
    ("Vertical_Pelvis", "Pelvis", "Pelvis"),
    ("Vertical_T8", "T8", "T8"),
];

/// A header for a synthetic recording.
///
/// `configuration` decides the sensors (17 for full body, 11 for upper body)
/// and is written to the subject; segments and joints are always MVN's 23 and 22.
///
/// The layout follows a real export of the version asked for (the recordings in
/// `tests/data/`): version 4 as MVN 2019+ writes it (`recDateMSecsSinceEpoch`,
/// `userScenario`, `processingQuality`, ergonomic joint angles, foot contacts); version 3 as
/// MVN 4.x writes it (`Meri-020.mvnx`): none of those, an `mvn` version of 4.x, and a
/// `recDate` without milliseconds.
#[must_use]
pub fn header(configuration: Configuration, frame_rate_hz: f64, mvnx_version: u32) -> Header {
    let mvn3 = mvnx_version == 3;
    let mut children: std::collections::HashMap<&str, Vec<&str>> = std::collections::HashMap::new();
    let mut parents: std::collections::HashMap<&str, &str> = std::collections::HashMap::new();
    for (joint, parent, child) in JOINTS {
        children.entry(parent).or_default().push(joint);
        parents.insert(child, joint);
    }
    let segments = SEGMENTS
        .iter()
        .zip(1u32..)
        .map(|(&label, id)| {
            let mut points = Vec::new();
            if let Some(joint) = parents.get(label) {
                points.push(SegmentPoint {
                    label: (*joint).to_owned(),
                    position_in_segment_m: Point3::origin(),
                });
            } else {
                points.push(SegmentPoint {
                    label: "pHipOrigin".to_owned(),
                    position_in_segment_m: Point3::origin(),
                });
            }
            for (k, joint) in children.get(label).into_iter().flatten().enumerate() {
                let offset = 0.1 * f64::from(u32::try_from(k).unwrap_or(0) + 1);
                points.push(SegmentPoint {
                    label: (*joint).to_owned(),
                    position_in_segment_m: Point3::new(0.0, 0.0, offset),
                });
            }
            Segment {
                label: label.to_owned(),
                id,
                points,
            }
        })
        .collect();
    let sensors = match configuration {
        Configuration::UpperBody => SENSORS_FULL[..11].iter().map(|s| (*s).to_owned()).collect(),
        _ => SENSORS_FULL.iter().map(|s| (*s).to_owned()).collect(),
    };
    let joints = JOINTS
        .iter()
        .map(|(label, parent, child)| Joint {
            label: (*label).to_owned(),
            connector1: format!("{parent}/{label}"),
            connector2: format!("{child}/{label}"),
        })
        .collect();
    let ergonomic_joint_angles = ERGONOMIC
        .iter()
        .zip(0u32..)
        .map(|((label, parent, child), index)| ErgonomicJointAngle {
            label: (*label).to_owned(),
            index,
            parent_segment: (*parent).to_owned(),
            child_segment: (*child).to_owned(),
        })
        .collect();
    let foot_contacts = [
        "LeftFoot_Heel",
        "LeftFoot_Toe",
        "RightFoot_Heel",
        "RightFoot_Toe",
    ]
    .iter()
    .zip(0u32..)
    .map(|(label, index)| ContactDefinition {
        label: (*label).to_owned(),
        index,
    })
    .collect();
    let (ergonomic_joint_angles, foot_contacts) = if mvn3 {
        (Vec::new(), Vec::new())
    } else {
        (ergonomic_joint_angles, foot_contacts)
    };
    Header {
        mvnx_version,
        mvn: Some(MvnInfo {
            version: if mvn3 { "4.2.4" } else { "2022.0.0" }.to_owned(),
            build: "mvnx crate synthetic writer".to_owned(),
        }),
        comment: "synthetic recording with known joint angles".to_owned(),
        subject: Subject {
            label: "synthetic".to_owned(),
            frame_rate_hz,
            segment_count: SEGMENTS.len(),
            rec_date: if mvn3 {
                "Mon Dec 14 00:00:00 2026"
            } else {
                "Mon Dec 14 00:00:00.000 2026"
            }
            .to_owned(),
            rec_date_ms_since_epoch: (!mvn3).then_some(1_797_120_000_000),
            original_filename: "synthetic.mvn".to_owned(),
            configuration,
            user_scenario: if mvn3 { "" } else { "singleLevel" }.to_owned(),
            processing_quality: (!mvn3).then(|| "HD".to_owned()),
            torso_color: Some("#ea6852".to_owned()),
            comment: String::new(),
        },
        segments,
        sensors,
        joints,
        ergonomic_joint_angles,
        foot_contacts,
        finger_segments_left: Vec::new(),
        finger_segments_right: Vec::new(),
        finger_joints_left: Vec::new(),
        finger_joints_right: Vec::new(),
        security_code: Some("synthetic".to_owned()),
    }
}

/// The ground truth of one synthetic frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SyntheticPose {
    /// Joint angles; go verbatim into `jointAngle` (see [`frame`] for the mapping).
    /// `trunk_flexion_deg` tilts the stick model's pelvis→neck line forward.
    pub measured: MeasuredPosture,
    /// Pelvis position, metres.
    pub pelvis_m: Point3<f64>,
    /// Heading ψ of the body about the vertical, degrees (0: facing +x).
    pub heading_deg: f64,
    /// Right hand position; `None` places it by the stick model.
    pub right_hand_m: Option<Point3<f64>>,
    /// Left hand position; `None` places it by the stick model.
    pub left_hand_m: Option<Point3<f64>>,
}

impl Default for SyntheticPose {
    fn default() -> Self {
        Self {
            measured: MeasuredPosture::neutral(),
            pelvis_m: Point3::new(0.0, 0.0, 0.95),
            heading_deg: 0.0,
            right_hand_m: None,
            left_hand_m: None,
        }
    }
}

/// Quaternion (w, x, y, z) of a rotation by `angle_deg` about `axis` (unit).
fn quaternion(axis: Vector3<f64>, angle_deg: f64) -> Quaternion<f64> {
    let half = angle_deg.to_radians() / 2.0;
    let (s, c) = half.sin_cos();
    Quaternion::new(c, axis.x * s, axis.y * s, axis.z * s)
}

/// The stick model's segment positions, in [`SEGMENTS`] order.
#[must_use]
pub fn positions(pose: &SyntheticPose) -> [Point3<f64>; 23] {
    let psi = pose.heading_deg.to_radians();
    let f = Vector3::new(psi.cos(), psi.sin(), 0.0);
    let l = Vector3::new(-psi.sin(), psi.cos(), 0.0);
    let z = Vector3::z();
    let theta = pose.measured.trunk_flexion_deg.to_radians();
    let spine = 0.5 * (theta.sin() * f + theta.cos() * z);
    let p = pose.pelvis_m;
    let at = |k: f64| p + k * spine;
    let neck = at(1.0);
    let t8 = at(0.8);
    let shoulder_r = t8 - 0.18 * l;
    let shoulder_l = t8 + 0.18 * l;
    let hand_r = pose.right_hand_m.unwrap_or(shoulder_r - 0.6 * z);
    let hand_l = pose.left_hand_m.unwrap_or(shoulder_l - 0.6 * z);
    let floor = Point3::new(p.x, p.y, 0.0);
    let foot_r = floor - 0.1 * l + 0.08 * z;
    let foot_l = floor + 0.1 * l + 0.08 * z;
    let toe_r = floor - 0.1 * l + 0.15 * f + 0.03 * z;
    let toe_l = floor + 0.1 * l + 0.15 * f + 0.03 * z;
    let mid = |a: Point3<f64>, b: Point3<f64>, t: f64| a + t * (b - a);
    let hip_r = p - 0.09 * l;
    let hip_l = p + 0.09 * l;
    [
        p,
        at(0.2),
        at(0.4),
        at(0.6),
        t8,
        neck,
        neck + 0.1 * z,
        t8 - 0.03 * l,
        shoulder_r,
        mid(shoulder_r, hand_r, 0.5),
        hand_r,
        t8 + 0.03 * l,
        shoulder_l,
        mid(shoulder_l, hand_l, 0.5),
        hand_l,
        hip_r,
        mid(hip_r, foot_r, 0.5),
        foot_r,
        toe_r,
        hip_l,
        mid(hip_l, foot_l, 0.5),
        foot_l,
        toe_l,
    ]
}

fn arm_angles(values: &mut [f64], joint: usize, arm: &MeasuredArm) {
    // jShoulder: x abduction, z flexion; jElbow: z flexion; jWrist: x deviation, y twist, z flexion.
    let set = |v: &mut [f64], j: usize, xyz: [f64; 3]| v[3 * j..3 * j + 3].copy_from_slice(&xyz);
    set(
        values,
        joint,
        [arm.shoulder_abduction_deg, 0.0, arm.shoulder_flexion_deg],
    );
    set(values, joint + 1, [0.0, 0.0, arm.elbow_flexion_deg]);
    set(
        values,
        joint + 2,
        [
            arm.wrist_deviation_deg,
            arm.wrist_twist_deg,
            arm.wrist_flexion_deg,
        ],
    );
}

/// The `jointAngle` array of a pose (22 joints × 3, MVN order).
///
/// jC1Head = (neck lateral bend, neck twist, neck flexion); jL1T12 = (trunk
/// lateral bend, trunk twist, trunk flexion / 4); jT9T8 and jL4L3 carry the
/// other quarters of the trunk flexion; shoulders, elbows and wrists as
/// [`MeasuredArm`] documents; knees (0, 0, flexion); everything else 0.
#[must_use]
pub fn joint_angles(pose: &SyntheticPose) -> Vec<f64> {
    let m = &pose.measured;
    let mut v = vec![0.0; 66];
    let quarter = m.trunk_flexion_deg / 4.0;
    v[3 + 2] = quarter; // jL4L3 Z
    v[3 * 2..3 * 2 + 3].copy_from_slice(&[m.trunk_lateral_bend_deg, m.trunk_twist_deg, quarter]);
    v[3 * 3 + 2] = quarter;
    v[3 * 5..3 * 5 + 3].copy_from_slice(&[
        m.neck_lateral_bend_deg,
        m.neck_twist_deg,
        m.neck_flexion_deg,
    ]);
    arm_angles(&mut v, 7, &m.right_arm);
    arm_angles(&mut v, 11, &m.left_arm);
    v[3 * 15 + 2] = m.right_knee_flexion_deg;
    v[3 * 19 + 2] = m.left_knee_flexion_deg;
    v
}

/// A normal frame of `header` (from [`header`]) for `pose`, with every channel filled.
///
/// Orientations are the heading rotation (the trunk segments also pitched by
/// the trunk flexion); velocities and accelerations are zero; sensor channels
/// repeat the orientation of their segment; `jointAngleXZY` repeats
/// `jointAngle`; ergonomic angles repeat the matching joint angles;
/// `footContacts` are all 1; the centre of mass is 0.1 above the pelvis.
///
/// Version 3 frames carry the channels MVN 4.x writes (`Meri-020.mvnx`): no `footContacts`,
/// `sensorFreeAcceleration` or ergonomic angles, but `sensorAcceleration` and
/// `sensorAngularVelocity` (both zero).
#[must_use]
pub fn frame(header: &Header, pose: &SyntheticPose, index: u64, time_ms: f64) -> Frame {
    let signed = i64::try_from(index).unwrap_or(i64::MAX);
    let mut frame = Frame::new(FrameKind::Normal, Some(signed), time_ms);
    frame.timecode = Some(timecode(time_ms, header.subject.frame_rate_hz));
    // Milliseconds since the epoch: MVN counts from the recording's start.
    #[allow(
        clippy::cast_possible_truncation,
        reason = "times of a recording are far below 2^63 ms"
    )]
    let elapsed_ms = time_ms.round() as i64;
    frame.ms_since_epoch = Some(
        header
            .subject
            .rec_date_ms_since_epoch
            .unwrap_or(1_797_120_000_000)
            .saturating_add(elapsed_ms),
    );
    fill(&mut frame, header, pose);
    if header.mvnx_version == 3 {
        for channel in [
            Channel::FootContacts,
            Channel::SensorFreeAcceleration,
            Channel::JointAngleErgo,
            Channel::JointAngleErgoXzy,
        ] {
            frame.clear_channel(channel);
        }
        let n_sen = header.sensors.len();
        frame.set_channel(Channel::SensorAcceleration, vec![0.0; 3 * n_sen]);
        frame.set_channel(Channel::SensorAngularVelocity, vec![0.0; 3 * n_sen]);
    }
    frame
}

/// MVN's timecode "hh:mm:ss:ff" of a time since the start (three frame digits above 100 Hz,
/// as MVN writes at 240 Hz: "15:59:46:065").
fn timecode(time_ms: f64, frame_rate_hz: f64) -> String {
    #[allow(
        clippy::cast_possible_truncation,
        clippy::cast_sign_loss,
        reason = "times of a recording are small and non-negative"
    )]
    let total_frames = (time_ms / 1000.0 * frame_rate_hz).round().max(0.0) as u64;
    #[allow(
        clippy::cast_possible_truncation,
        clippy::cast_sign_loss,
        reason = "frame rates are small and positive"
    )]
    let rate = frame_rate_hz.round().max(1.0) as u64;
    let seconds = total_frames / rate;
    let digits = if rate > 100 { 3 } else { 2 };
    format!(
        "{:02}:{:02}:{:02}:{:0digits$}",
        seconds / 3600,
        seconds / 60 % 60,
        seconds % 60,
        total_frames % rate
    )
}

/// The special frames a real export of `header`'s version starts with:
/// version 4 (MVN 2019+, `test_mocap.mvnx`): `identity`, `tpose`, `tpose-isb`, without `index`;
/// version 3 (MVN 4.x, `Meri-020.mvnx`): `npose` with `index="-3"`, `tpose` with `index="-2"`.
#[must_use]
pub fn special_frames(header: &Header) -> Vec<Frame> {
    let kinds: &[FrameKind] = if header.mvnx_version == 3 {
        &[FrameKind::NPose, FrameKind::TPose]
    } else {
        &[FrameKind::Identity, FrameKind::TPose, FrameKind::TPoseIsb]
    };
    kinds
        .iter()
        .map(|kind| special_frame(header, kind.clone()))
        .collect()
}

/// One of the special frames (identity, T-pose, N-pose) for `header`, standing neutral, with
/// the attributes MVN gives it: time 0, timecode 0, `ms="0"`, and in version 3 MVN 4.x's
/// negative `index` (`npose` -3, `tpose` -2, `tpose-isb` -1, `identity` -4).
#[must_use]
pub fn special_frame(header: &Header, kind: FrameKind) -> Frame {
    let mvn4_index = match kind {
        FrameKind::TPose => -2,
        FrameKind::TPoseIsb => -1,
        FrameKind::Identity => -4,
        _ => -3,
    };
    let index = (header.mvnx_version == 3).then_some(mvn4_index);
    let mut frame = Frame::new(kind, index, 0.0);
    frame.timecode = Some(timecode(0.0, header.subject.frame_rate_hz));
    frame.ms_since_epoch = Some(0);
    let pose = SyntheticPose::default();
    let positions = positions(&pose);
    frame.set_channel(
        Channel::Orientation,
        std::iter::repeat_n([1.0, 0.0, 0.0, 0.0], header.segments.len())
            .flatten()
            .collect(),
    );
    frame.set_channel(
        Channel::Position,
        header
            .segments
            .iter()
            .map(|segment| {
                SEGMENTS
                    .iter()
                    .position(|s| *s == segment.label)
                    .map_or(pose.pelvis_m, |i| positions[i])
            })
            .flat_map(|p| [p.x, p.y, p.z])
            .collect(),
    );
    frame
}

fn fill(frame: &mut Frame, header: &Header, pose: &SyntheticPose) {
    let n_seg = header.segments.len();
    let n_sen = header.sensors.len();
    let positions = positions(pose);
    let yaw = quaternion(Vector3::z(), pose.heading_deg);
    let psi = pose.heading_deg.to_radians();
    let left = Vector3::new(-psi.sin(), psi.cos(), 0.0);
    // Pitching forward: a rotation about the body's left axis takes z towards forward.
    let pitch = quaternion(left, pose.measured.trunk_flexion_deg) * yaw;
    let orientation_of = |label: &str| match label {
        "L5" | "L3" | "T12" | "T8" | "Neck" | "Head" => pitch,
        _ => yaw,
    };
    let mut orientation = Vec::with_capacity(4 * n_seg);
    let mut position = Vec::with_capacity(3 * n_seg);
    for segment in &header.segments {
        let q = orientation_of(&segment.label);
        orientation.extend_from_slice(&[q.w, q.i, q.j, q.k]);
        let p = SEGMENTS
            .iter()
            .position(|s| *s == segment.label)
            .map_or(pose.pelvis_m, |i| positions[i]);
        position.extend_from_slice(&[p.x, p.y, p.z]);
    }
    frame.set_channel(Channel::Orientation, orientation);
    frame.set_channel(Channel::Position, position);
    for channel in [
        Channel::Velocity,
        Channel::Acceleration,
        Channel::AngularVelocity,
        Channel::AngularAcceleration,
    ] {
        frame.set_channel(channel, vec![0.0; 3 * n_seg]);
    }
    frame.set_channel(Channel::FootContacts, vec![1.0; header.foot_contacts.len()]);
    frame.set_channel(Channel::SensorFreeAcceleration, vec![0.0; 3 * n_sen]);
    frame.set_channel(
        Channel::SensorMagneticField,
        std::iter::repeat_n([0.2, 0.0, -0.5], n_sen)
            .flatten()
            .collect(),
    );
    let mut sensor_orientation = Vec::with_capacity(4 * n_sen);
    for sensor in &header.sensors {
        let q = orientation_of(sensor);
        sensor_orientation.extend_from_slice(&[q.w, q.i, q.j, q.k]);
    }
    frame.set_channel(Channel::SensorOrientation, sensor_orientation);
    let mut model = joint_angles(pose);
    if !header.subject.configuration.legs_measured() {
        // MVN writes zero leg angles for upper-body recordings.
        for v in &mut model[3 * 14..] {
            *v = 0.0;
        }
    }
    // In the header's joint order, by name (unknown joints get zeros).
    let mut angles = Vec::with_capacity(3 * header.joints.len());
    for joint in &header.joints {
        match JOINTS.iter().position(|(label, ..)| *label == joint.label) {
            Some(j) => angles.extend_from_slice(&model[3 * j..3 * j + 3]),
            None => angles.extend_from_slice(&[0.0; 3]),
        }
    }
    frame.set_channel(Channel::JointAngleXzy, angles.clone());
    let m = &pose.measured;
    let mut ergo = Vec::with_capacity(3 * header.ergonomic_joint_angles.len());
    for e in &header.ergonomic_joint_angles {
        let xyz = match e.label.as_str() {
            "T8_Head" => [
                m.neck_lateral_bend_deg,
                m.neck_twist_deg,
                m.neck_flexion_deg,
            ],
            "T8_LeftUpperArm" => [
                m.left_arm.shoulder_abduction_deg,
                0.0,
                m.left_arm.shoulder_flexion_deg,
            ],
            "T8_RightUpperArm" => [
                m.right_arm.shoulder_abduction_deg,
                0.0,
                m.right_arm.shoulder_flexion_deg,
            ],
            "Pelvis_T8" | "Vertical_T8" => [
                m.trunk_lateral_bend_deg,
                m.trunk_twist_deg,
                m.trunk_flexion_deg,
            ],
            _ => [0.0; 3],
        };
        ergo.extend_from_slice(&xyz);
    }
    frame.set_channel(Channel::JointAngle, angles);
    frame.set_channel(Channel::JointAngleErgo, ergo.clone());
    frame.set_channel(Channel::JointAngleErgoXzy, ergo);
    let com: Point3<f64> = pose.pelvis_m + 0.1 * Vector3::<f64>::z();
    frame.set_channel(Channel::CenterOfMass, vec![com.x, com.y, com.z]);
}

/// Smooth step from 0 to 1 over `[a, b]`.
fn ramp(t: f64, a: f64, b: f64) -> f64 {
    let x = ((t - a) / (b - a)).clamp(0.0, 1.0);
    x * x * (3.0 - 2.0 * x)
}

/// A pick-and-place task cycle of 8 s, for demos and benchmarks.
///
/// 0–2 s standing still (idle; a 2 mm sway), 2–4 s bending to pick up
/// (trunk 45°, right shoulder 70°, elbow 100°, knees 40°), 4–6 s placing
/// overhead (shoulder 110° and 25° abducted, neck −15°, trunk twisted 12°),
/// 6–8 s back to standing. The right hand follows the stick model.
#[must_use]
pub fn task_cycle_pose(time_s: f64) -> SyntheticPose {
    let t = time_s.rem_euclid(8.0);
    let pick = ramp(t, 2.0, 3.0) - ramp(t, 4.0, 4.5);
    let place = ramp(t, 4.0, 5.0) - ramp(t, 6.0, 7.0);
    let mut pose = SyntheticPose::default();
    let m = &mut pose.measured;
    m.trunk_flexion_deg = 45.0 * pick;
    m.left_knee_flexion_deg = 3.0 + 37.0 * pick;
    m.right_knee_flexion_deg = 3.0 + 37.0 * pick;
    m.neck_flexion_deg = 10.0 * pick - 15.0 * place;
    m.trunk_twist_deg = 12.0 * place;
    m.right_arm.shoulder_flexion_deg = 70.0 * pick + 110.0 * place;
    m.right_arm.shoulder_abduction_deg = 25.0 * place;
    m.right_arm.elbow_flexion_deg = 80.0 + 20.0 * pick - 40.0 * place;
    m.right_arm.wrist_flexion_deg = 10.0 * pick;
    m.left_arm.shoulder_flexion_deg = 30.0 * pick;
    let sway = 0.002 * (2.0 * std::f64::consts::PI * 0.5 * time_s).sin();
    pose.pelvis_m = Point3::new(sway, 0.0, 0.95 - 0.15 * pick);
    // The right hand reaches forward and down, then up.
    let reach = Point3::new(0.45 * pick + 0.35 * place, -0.25, 0.0);
    let height = 0.75 - 0.35 * pick + 0.85 * place;
    pose.right_hand_m = Some(Point3::new(reach.x + sway, reach.y, height));
    pose
}
