//! What an MVNX file says before its frames: subject, segments, sensors, joints.

use nalgebra::Point3;

use crate::MvnxError;

/// The MVN Studio build that wrote the file (`<mvn version=".." build=".."/>`).
#[derive(Debug, Clone, PartialEq, Default)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct MvnInfo {
    /// `version` attribute, e.g. "2019.0.0".
    pub version: String,
    /// `build` attribute (free text).
    pub build: String,
}

/// Which body parts the suit tracked (`configuration` attribute of `<subject>`).
#[derive(Debug, Clone, PartialEq, Eq, Default)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub enum Configuration {
    /// The whole body, legs included.
    #[default]
    FullBody,
    /// Upper body only: the legs are not measured and MVN writes zero leg angles.
    UpperBody,
    /// Lower body only.
    LowerBody,
    /// Any other value, kept verbatim (e.g. "FullBodyNoHands").
    Other(String),
}

impl Configuration {
    /// Parses the attribute value. `UpperBody*` variants count as upper body.
    #[must_use]
    pub fn parse(value: &str) -> Self {
        match value {
            "FullBody" => Self::FullBody,
            "UpperBody" => Self::UpperBody,
            "LowerBody" => Self::LowerBody,
            v if v.starts_with("UpperBody") => Self::UpperBody,
            v => Self::Other(v.to_owned()),
        }
    }

    /// The attribute value to write.
    #[must_use]
    pub fn as_str(&self) -> &str {
        match self {
            Self::FullBody => "FullBody",
            Self::UpperBody => "UpperBody",
            Self::LowerBody => "LowerBody",
            Self::Other(v) => v,
        }
    }

    /// Whether the legs are measured (false for upper-body recordings).
    #[must_use]
    pub fn legs_measured(&self) -> bool {
        !matches!(self, Self::UpperBody)
    }
}

/// The `<subject>` element's attributes and comment.
#[derive(Debug, Clone, PartialEq, Default)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct Subject {
    /// `label`, e.g. "MVN System 1".
    pub label: String,
    /// `frameRate` in frames per second (positive).
    pub frame_rate_hz: f64,
    /// `segmentCount`, as declared (checked against `<segments>`).
    pub segment_count: usize,
    /// `recDate`, verbatim.
    pub rec_date: String,
    /// `recDateMSecsSinceEpoch` (MVNX 4), when present.
    pub rec_date_ms_since_epoch: Option<i64>,
    /// `originalFilename`, verbatim.
    pub original_filename: String,
    /// `configuration`.
    pub configuration: Configuration,
    /// `userScenario`, verbatim (e.g. "singleLevel").
    pub user_scenario: String,
    /// `processingQuality`, when present (e.g. "HD").
    pub processing_quality: Option<String>,
    /// `torsoColor`, when present (e.g. "#e96417").
    pub torso_color: Option<String>,
    /// The subject's `<comment>` text.
    pub comment: String,
}

/// A named point on a segment, in the segment's frame (`<point><pos_b>`).
#[derive(Debug, Clone, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct SegmentPoint {
    /// `label`, e.g. "jRightWrist" or "pRightTopOfHand".
    pub label: String,
    /// Position in the segment frame, metres.
    pub position_in_segment_m: Point3<f64>,
}

/// One body (or finger) segment with its points.
#[derive(Debug, Clone, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct Segment {
    /// `label`, e.g. "RightHand".
    pub label: String,
    /// `id` (1-based in MVN files).
    pub id: u32,
    /// The segment's points in file order.
    pub points: Vec<SegmentPoint>,
}

/// A joint between two segment points (`<joint><connector1/><connector2/>`).
#[derive(Debug, Clone, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct Joint {
    /// `label`, e.g. "jRightElbow".
    pub label: String,
    /// First connector, "Segment/point".
    pub connector1: String,
    /// Second connector, "Segment/point".
    pub connector2: String,
}

/// An ergonomic joint angle definition (`<ergonomicJointAngle>`).
#[derive(Debug, Clone, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct ErgonomicJointAngle {
    /// `label`, e.g. "T8_Head".
    pub label: String,
    /// `index`.
    pub index: u32,
    /// `parentSegment`.
    pub parent_segment: String,
    /// `childSegment`.
    pub child_segment: String,
}

/// A foot contact point definition (`<contactDefinition>`).
#[derive(Debug, Clone, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct ContactDefinition {
    /// `label`, e.g. "LeftFoot_Heel".
    pub label: String,
    /// `index`.
    pub index: u32,
}

/// Everything before the first frame.
#[derive(Debug, Clone, PartialEq, Default)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct Header {
    /// The `version` of `<mvnx>`: 3 or 4.
    pub mvnx_version: u32,
    /// The `<mvn>` element, when present.
    pub mvn: Option<MvnInfo>,
    /// The file's top-level `<comment>`.
    pub comment: String,
    /// The subject.
    pub subject: Subject,
    /// Body segments in file order; per-segment frame arrays follow this order.
    pub segments: Vec<Segment>,
    /// Sensor labels in file order; per-sensor frame arrays follow this order.
    pub sensors: Vec<String>,
    /// Joints in file order; `jointAngle` and `jointAngleXZY` follow this order.
    pub joints: Vec<Joint>,
    /// Ergonomic joint angles in file order; `jointAngleErgo` follows this order.
    pub ergonomic_joint_angles: Vec<ErgonomicJointAngle>,
    /// Foot contact definitions; `footContacts` holds one value per definition.
    pub foot_contacts: Vec<ContactDefinition>,
    /// Left-hand finger segments (MVNX 4 with finger tracking), else empty.
    pub finger_segments_left: Vec<Segment>,
    /// Right-hand finger segments, else empty.
    pub finger_segments_right: Vec<Segment>,
    /// Left-hand finger joints, else empty.
    pub finger_joints_left: Vec<Joint>,
    /// Right-hand finger joints, else empty.
    pub finger_joints_right: Vec<Joint>,
    /// The `<securityCode code="..">` value, when present (written after the frames).
    pub security_code: Option<String>,
}

/// The position of a segment in the header's segment list.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct SegmentId(pub usize);

/// The position of a joint in the header's joint list.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct JointId(pub usize);

fn labels<'a>(names: impl Iterator<Item = &'a str>) -> String {
    names.collect::<Vec<_>>().join(", ")
}

impl Header {
    /// Looks a body segment up by its label.
    ///
    /// # Errors
    /// [`MvnxError::UnknownSegment`] listing the labels the file defines.
    pub fn segment(&self, label: &str) -> Result<SegmentId, MvnxError> {
        self.segments
            .iter()
            .position(|s| s.label == label)
            .map(SegmentId)
            .ok_or_else(|| MvnxError::UnknownSegment {
                label: label.to_owned(),
                available: labels(self.segments.iter().map(|s| s.label.as_str())),
            })
    }

    /// Looks a body joint up by its label.
    ///
    /// # Errors
    /// [`MvnxError::UnknownJoint`] listing the labels the file defines.
    pub fn joint(&self, label: &str) -> Result<JointId, MvnxError> {
        self.joints
            .iter()
            .position(|j| j.label == label)
            .map(JointId)
            .ok_or_else(|| MvnxError::UnknownJoint {
                label: label.to_owned(),
                available: labels(self.joints.iter().map(|j| j.label.as_str())),
            })
    }

    /// Looks a sensor up by its label.
    #[must_use]
    pub fn sensor(&self, label: &str) -> Option<usize> {
        self.sensors.iter().position(|s| s == label)
    }

    /// Looks an ergonomic joint angle up by its label; returns its position in `jointAngleErgo`.
    #[must_use]
    pub fn ergonomic_joint_angle(&self, label: &str) -> Option<usize> {
        self.ergonomic_joint_angles
            .iter()
            .position(|e| e.label == label)
    }

    /// The number of values a frame element must hold, or `None` when any
    /// count is accepted (elements the reader does not know).
    ///
    /// The second value explains the count for error messages.
    #[must_use]
    pub fn expected_len(&self, channel: crate::Channel) -> (usize, String) {
        use crate::Channel as C;
        let seg = self.segments.len();
        let sen = self.sensors.len();
        let joi = self.joints.len();
        let erg = self.ergonomic_joint_angles.len();
        let fl = self.finger_segments_left.len();
        let fr = self.finger_segments_right.len();
        let jl = self.finger_joints_left.len();
        let jr = self.finger_joints_right.len();
        let per = |n: usize, what: &str, k: usize| (n * k, format!("{n} {what} x {k}"));
        match channel {
            C::Orientation => per(seg, "segments", 4),
            C::Position
            | C::Velocity
            | C::Acceleration
            | C::AngularVelocity
            | C::AngularAcceleration => per(seg, "segments", 3),
            C::FootContacts => per(self.foot_contacts.len(), "contact definitions", 1),
            C::SensorFreeAcceleration
            | C::SensorAcceleration
            | C::SensorAngularVelocity
            | C::SensorMagneticField => per(sen, "sensors", 3),
            C::SensorOrientation => per(sen, "sensors", 4),
            C::JointAngle | C::JointAngleXzy => per(joi, "joints", 3),
            C::JointAngleErgo | C::JointAngleErgoXzy => per(erg, "ergonomic joint angles", 3),
            // Position only (3) or position, velocity and acceleration (9): see `Channel::CenterOfMass`.
            C::CenterOfMass => (3, "3 or 9 (position[, velocity, acceleration])".to_owned()),
            C::OrientationFingersLeft => per(fl, "left finger segments", 4),
            C::PositionFingersLeft => per(fl, "left finger segments", 3),
            C::OrientationFingersRight => per(fr, "right finger segments", 4),
            C::PositionFingersRight => per(fr, "right finger segments", 3),
            C::JointAngleFingersLeft | C::JointAngleFingersLeftXzy => {
                per(jl, "left finger joints", 3)
            }
            C::JointAngleFingersRight | C::JointAngleFingersRightXzy => {
                per(jr, "right finger joints", 3)
            }
        }
    }

    /// Whether `found` values are acceptable for `channel`.
    #[must_use]
    pub fn count_ok(&self, channel: crate::Channel, found: usize) -> bool {
        let (expected, _) = self.expected_len(channel);
        if channel == crate::Channel::CenterOfMass {
            found == 3 || found == 9
        } else {
            found == expected
        }
    }
}
