//! REBA from MVNX frames: joint angles and segment positions to rula-core's inputs.
//!
//! The mapping is the IMU thesis's (spec `ergonomic-scoring.md`), with every
//! joint and segment looked up by the name the file defines:
//!
//! | REBA input | MVNX source |
//! |---|---|
//! | neck flexion / lateral bend / twist | `jC1Head` Z / X / Y |
//! | trunk flexion | the `Pelvis`→`Neck` segment-position vector against the vertical ([`TrunkFlexion`]) |
//! | trunk lateral bend / twist | `jL1T12` X / Y |
//! | knee flexion | `jRightKnee` Z, `jLeftKnee` Z |
//! | shoulder flexion / abduction | `jRightShoulder`/`jLeftShoulder` Z / X |
//! | elbow flexion | `jRightElbow`/`jLeftElbow` Z |
//! | wrist flexion / deviation / twist | `jRightWrist`/`jLeftWrist` Z / X / Y |
//!
//! The thresholds (which angle counts as "twisted") belong to the
//! [`RebaProfile`]: [`RebaProfile::imu_thesis`] or [`RebaProfile::standard`].
//!
//! Upper-body recordings (`configuration="UpperBody"`) carry zero leg
//! angles: their legs score as standing straight, and every score says so
//! ([`LegsSource::AssumedUpperBody`]).

use nalgebra::{Point3, Vector3};
use rula_core::reba::RebaScore;
use rula_core::reba::profile::{MeasuredArm, MeasuredPosture, RebaProfile, TaskInputs};

use crate::MvnxError;
use crate::frame::{Channel, Frame};
use crate::header::{Header, JointId, SegmentId};

/// How the trunk flexion angle comes from the pelvis→neck vector `u`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub enum TrunkFlexion {
    /// The thesis's angle between `u` and the vertical, `atan2(|u_xy|, u_z)`:
    /// never negative, so extension scores as flexion, and lateral lean counts too.
    AngleFromVertical,
    /// The angle of `u` in the body's sagittal plane, `atan2(u · f, u_z)`, with
    /// `f` the pelvis segment's forward (x) axis made horizontal: flexion
    /// positive, extension negative, lateral lean left to `jL1T12` X.
    /// Needs the `orientation` channel.
    Sagittal,
}

/// Where the legs score comes from.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(rename_all = "snake_case"))]
pub enum LegsSource {
    /// Knee angles measured by the suit.
    Measured,
    /// Upper-body recording: legs not tracked, scored as standing straight (assumed).
    AssumedUpperBody,
    /// Every leg joint angle of the frame is exactly zero (legs not tracked):
    /// scored as standing straight (assumed).
    AssumedZeroAngles,
}

impl LegsSource {
    /// Whether the legs score is an assumption rather than a measurement.
    #[must_use]
    pub fn assumed(self) -> bool {
        !matches!(self, Self::Measured)
    }

    /// A short lowercase name for tables.
    #[must_use]
    pub fn as_str(self) -> &'static str {
        match self {
            Self::Measured => "measured",
            Self::AssumedUpperBody => "assumed_upper_body",
            Self::AssumedZeroAngles => "assumed_zero_angles",
        }
    }
}

/// Which REBA profile, task and trunk rule to score with.
#[derive(Debug, Clone, PartialEq)]
pub struct ScoringSettings {
    /// Thresholds that turn angles into worksheet answers.
    pub profile: RebaProfile,
    /// Load, coupling, activity, weight bearing: the user's inputs.
    pub task: TaskInputs,
    /// How the trunk flexion is measured.
    pub trunk_flexion: TrunkFlexion,
}

impl ScoringSettings {
    /// The IMU thesis's method: [`RebaProfile::imu_thesis`] and
    /// [`TrunkFlexion::AngleFromVertical`].
    #[must_use]
    pub fn imu_thesis(task: TaskInputs) -> Self {
        Self {
            profile: RebaProfile::imu_thesis(),
            task,
            trunk_flexion: TrunkFlexion::AngleFromVertical,
        }
    }

    /// The published method for measured data: [`RebaProfile::standard`] and
    /// [`TrunkFlexion::Sagittal`].
    #[must_use]
    pub fn standard(task: TaskInputs) -> Self {
        Self {
            profile: RebaProfile::standard(),
            task,
            trunk_flexion: TrunkFlexion::Sagittal,
        }
    }
}

/// Segment positions of one frame that the optimal-frame rule uses, metres, global frame.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct BodyPoints {
    /// `Pelvis`.
    pub pelvis_m: Point3<f64>,
    /// `Neck`.
    pub neck_m: Point3<f64>,
    /// `RightHand`.
    pub right_hand_m: Point3<f64>,
    /// `LeftHand`.
    pub left_hand_m: Point3<f64>,
    /// `RightToe`.
    pub right_toe_m: Point3<f64>,
    /// `LeftToe`.
    pub left_toe_m: Point3<f64>,
    /// The pelvis's forward axis made horizontal (unit), when the frame has orientations.
    pub pelvis_forward: Option<Vector3<f64>>,
}

/// The REBA score of one frame with its inputs.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize))]
pub struct FrameScore {
    /// The frame's `index` (its ordinal when it has none).
    pub frame_index: i64,
    /// Position among all `<frame>` elements, 0-based.
    pub ordinal: u64,
    /// Time since the start of the recording, seconds.
    pub time_s: f64,
    /// The angles read from the frame.
    pub measured: MeasuredPosture,
    /// The full REBA breakdown.
    pub reba: RebaScore,
    /// Whether the legs were measured or assumed.
    pub legs: LegsSource,
    /// The positions the optimal frame needs.
    pub points: BodyPoints,
}

#[derive(Debug, Clone, Copy)]
struct ArmJoints {
    shoulder: JointId,
    elbow: JointId,
    wrist: JointId,
}

/// Scores frames of one recording; built once per header.
#[derive(Debug, Clone)]
pub struct FrameScorer {
    settings: ScoringSettings,
    neck: JointId,
    trunk: JointId,
    right_knee: JointId,
    left_knee: JointId,
    right: ArmJoints,
    left: ArmJoints,
    leg_joints: Vec<JointId>,
    pelvis: SegmentId,
    pelvis_label: String,
    neck_segment: SegmentId,
    right_hand: SegmentId,
    left_hand: SegmentId,
    right_toe: SegmentId,
    left_toe: SegmentId,
    upper_body: bool,
}

/// The leg joints whose angles are all zero when the legs are not tracked.
const LEG_JOINTS: [&str; 8] = [
    "jRightHip",
    "jRightKnee",
    "jRightAnkle",
    "jRightBallFoot",
    "jLeftHip",
    "jLeftKnee",
    "jLeftAnkle",
    "jLeftBallFoot",
];

impl FrameScorer {
    /// Resolves every joint and segment the mapping needs from the header's own names.
    ///
    /// # Errors
    /// [`MvnxError::UnknownJoint`] / [`MvnxError::UnknownSegment`] naming what is missing.
    pub fn new(header: &Header, settings: ScoringSettings) -> Result<Self, MvnxError> {
        let arm = |side: &str| -> Result<ArmJoints, MvnxError> {
            Ok(ArmJoints {
                shoulder: header.joint(&format!("j{side}Shoulder"))?,
                elbow: header.joint(&format!("j{side}Elbow"))?,
                wrist: header.joint(&format!("j{side}Wrist"))?,
            })
        };
        Ok(Self {
            settings,
            neck: header.joint("jC1Head")?,
            trunk: header.joint("jL1T12")?,
            right_knee: header.joint("jRightKnee")?,
            left_knee: header.joint("jLeftKnee")?,
            right: arm("Right")?,
            left: arm("Left")?,
            leg_joints: LEG_JOINTS
                .iter()
                .filter_map(|name| header.joint(name).ok())
                .collect(),
            pelvis: header.segment("Pelvis")?,
            pelvis_label: "Pelvis".to_owned(),
            neck_segment: header.segment("Neck")?,
            right_hand: header.segment("RightHand")?,
            left_hand: header.segment("LeftHand")?,
            right_toe: header.segment("RightToe")?,
            left_toe: header.segment("LeftToe")?,
            upper_body: !header.subject.configuration.legs_measured(),
        })
    }

    /// The settings in use.
    #[must_use]
    pub fn settings(&self) -> &ScoringSettings {
        &self.settings
    }

    /// The channels scoring and the optimal frame read: `jointAngle`,
    /// `position` and `orientation` (pass them to `ReaderSettings::channels`
    /// to skip parsing the rest).
    #[must_use]
    pub fn channels(&self) -> crate::ChannelSet {
        Self::channels_for(&self.settings)
    }

    /// [`FrameScorer::channels`] before a scorer exists.
    #[must_use]
    pub fn channels_for(_settings: &ScoringSettings) -> crate::ChannelSet {
        crate::ChannelSet::NONE
            .with(Channel::JointAngle)
            .with(Channel::Position)
            .with(Channel::Orientation)
    }

    /// The body points of a frame.
    ///
    /// # Errors
    /// [`MvnxError::MissingChannel`] when the frame has no `position`;
    /// [`MvnxError::NotARotation`] when the pelvis orientation (which gives the heading) is a
    /// quaternion of zero or non-finite norm.
    pub fn points(&self, frame: &Frame) -> Result<BodyPoints, MvnxError> {
        let missing = || MvnxError::MissingChannel {
            frame: frame.id(),
            channel: "position",
        };
        let p = |s: SegmentId| frame.position(s).ok_or_else(missing);
        let pelvis_forward = match frame.orientation(self.pelvis) {
            None => None,
            Some(q) => {
                let (w, x, y, z) = (q.w, q.i, q.j, q.k);
                let n2 = w * w + x * x + y * y + z * z;
                // A zero quaternion is no rotation at all: dividing by its norm would give NaN
                // (a NaN heading, a NaN d that the clamp would hide). Subnormal norms count as zero.
                if !(n2.is_finite() && n2 >= f64::MIN_POSITIVE) {
                    return Err(MvnxError::NotARotation {
                        frame: frame.id(),
                        segment: self.pelvis_label.clone(),
                        w,
                        x,
                        y,
                        z,
                        norm: n2.sqrt(),
                        location: frame.location,
                    });
                }
                // The rotated x axis, made horizontal; valid for any non-zero quaternion scale.
                let fx = (w * w + x * x - y * y - z * z) / n2;
                let fy = 2.0 * (x * y + w * z) / n2;
                Vector3::new(fx, fy, 0.0).try_normalize(1e-9)
            }
        };
        Ok(BodyPoints {
            pelvis_m: p(self.pelvis)?,
            neck_m: p(self.neck_segment)?,
            right_hand_m: p(self.right_hand)?,
            left_hand_m: p(self.left_hand)?,
            right_toe_m: p(self.right_toe)?,
            left_toe_m: p(self.left_toe)?,
            pelvis_forward,
        })
    }

    /// The measured angles of a frame and where its legs score comes from.
    ///
    /// # Errors
    /// [`MvnxError::MissingChannel`] without `jointAngle` or `position` (or
    /// `orientation` for [`TrunkFlexion::Sagittal`]); [`MvnxError::Degenerate`]
    /// when the trunk vector or the pelvis heading cannot be computed.
    pub fn measure(
        &self,
        frame: &Frame,
        points: &BodyPoints,
    ) -> Result<(MeasuredPosture, LegsSource), MvnxError> {
        let id = frame.id();
        let angle = |j: JointId| {
            frame.joint_angle(j).ok_or(MvnxError::MissingChannel {
                frame: id,
                channel: "jointAngle",
            })
        };
        let neck = angle(self.neck)?;
        let trunk = angle(self.trunk)?;
        let arm = |a: &ArmJoints| -> Result<MeasuredArm, MvnxError> {
            let shoulder = angle(a.shoulder)?;
            let elbow = angle(a.elbow)?;
            let wrist = angle(a.wrist)?;
            Ok(MeasuredArm {
                shoulder_flexion_deg: shoulder.z,
                shoulder_abduction_deg: shoulder.x,
                elbow_flexion_deg: elbow.z,
                wrist_flexion_deg: wrist.z,
                wrist_deviation_deg: wrist.x,
                wrist_twist_deg: wrist.y,
            })
        };
        let u = points.neck_m - points.pelvis_m;
        let horizontal = u.xy().norm();
        if u.norm() < 1e-6 || !u.iter().all(|v| v.is_finite()) {
            return Err(MvnxError::Degenerate {
                frame: id,
                what: "the pelvis and neck positions coincide".to_owned(),
            });
        }
        let trunk_flexion_deg = match self.settings.trunk_flexion {
            TrunkFlexion::AngleFromVertical => horizontal.atan2(u.z).to_degrees(),
            TrunkFlexion::Sagittal => {
                if frame.channel(Channel::Orientation).is_none() {
                    return Err(MvnxError::MissingChannel {
                        frame: id,
                        channel: "orientation",
                    });
                }
                let f = points.pelvis_forward.ok_or_else(|| MvnxError::Degenerate {
                    frame: id,
                    what: "the pelvis forward axis is vertical or undefined".to_owned(),
                })?;
                u.dot(&f).atan2(u.z).to_degrees()
            }
        };
        let legs_zero = !self.leg_joints.is_empty()
            && self
                .leg_joints
                .iter()
                .all(|&j| frame.joint_angle(j).is_some_and(|v| v == Vector3::zeros()));
        let legs = if self.upper_body {
            LegsSource::AssumedUpperBody
        } else if legs_zero {
            LegsSource::AssumedZeroAngles
        } else {
            LegsSource::Measured
        };
        let (right_knee, left_knee) = if legs.assumed() {
            (0.0, 0.0)
        } else {
            (angle(self.right_knee)?.z, angle(self.left_knee)?.z)
        };
        Ok((
            MeasuredPosture {
                neck_flexion_deg: neck.z,
                neck_lateral_bend_deg: neck.x,
                neck_twist_deg: neck.y,
                trunk_flexion_deg,
                trunk_lateral_bend_deg: trunk.x,
                trunk_twist_deg: trunk.y,
                left_knee_flexion_deg: left_knee,
                right_knee_flexion_deg: right_knee,
                left_arm: arm(&self.left)?,
                right_arm: arm(&self.right)?,
            },
            legs,
        ))
    }

    /// Scores one frame.
    ///
    /// # Errors
    /// As [`FrameScorer::points`] and [`FrameScorer::measure`], and [`MvnxError::Scoring`] when rula-core
    /// rejects an angle (non-finite or outside −180°..=180°).
    pub fn score(&self, frame: &Frame) -> Result<FrameScore, MvnxError> {
        let points = self.points(frame)?;
        let (measured, legs) = self.measure(frame, &points)?;
        let reba = self
            .settings
            .profile
            .score(&measured, &self.settings.task)
            .map_err(|cause| MvnxError::Scoring {
                frame: frame.id(),
                cause,
            })?;
        Ok(FrameScore {
            frame_index: frame.id(),
            ordinal: frame.ordinal,
            time_s: frame.time_s(),
            measured,
            reba,
            legs,
            points,
        })
    }
}
