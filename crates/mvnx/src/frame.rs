//! One sample of a recording: the per-frame arrays, looked up by name.

use nalgebra::{Point3, Quaternion, Vector3};

use crate::Location;
use crate::header::{JointId, SegmentId};

/// A per-frame array of an MVNX `<frame>` (its element name in the file).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[non_exhaustive]
pub enum Channel {
    /// `orientation`: per segment a quaternion (w, x, y, z), global frame.
    Orientation,
    /// `position`: per segment (x, y, z) in metres, global frame (z up).
    Position,
    /// `velocity`: per segment, m/s.
    Velocity,
    /// `acceleration`: per segment, m/s².
    Acceleration,
    /// `angularVelocity`: per segment, rad/s.
    AngularVelocity,
    /// `angularAcceleration`: per segment, rad/s².
    AngularAcceleration,
    /// `footContacts`: per contact definition 1 (contact) or 0.
    FootContacts,
    /// `sensorFreeAcceleration`: per sensor, m/s² without gravity.
    SensorFreeAcceleration,
    /// `sensorAcceleration`: per sensor, m/s².
    SensorAcceleration,
    /// `sensorAngularVelocity`: per sensor, rad/s.
    SensorAngularVelocity,
    /// `sensorMagneticField`: per sensor, arbitrary units.
    SensorMagneticField,
    /// `sensorOrientation`: per sensor a quaternion (w, x, y, z).
    SensorOrientation,
    /// `jointAngle`: per joint (x, y, z) degrees, Euler ZXY (ISB).
    JointAngle,
    /// `jointAngleXZY`: per joint (x, y, z) degrees, Euler XZY.
    JointAngleXzy,
    /// `jointAngleErgo`: per ergonomic joint angle (x, y, z) degrees, ZXY.
    JointAngleErgo,
    /// `jointAngleErgoXZY`: per ergonomic joint angle, XZY.
    JointAngleErgoXzy,
    /// `centerOfMass`: position (3 values) or position, velocity, acceleration (9).
    CenterOfMass,
    /// `orientationFingersLeft`: per left finger segment a quaternion.
    OrientationFingersLeft,
    /// `positionFingersLeft`: per left finger segment, metres.
    PositionFingersLeft,
    /// `jointAngleFingersLeft`: per left finger joint, degrees ZXY.
    JointAngleFingersLeft,
    /// `jointAngleFingersLeftXZY`: per left finger joint, degrees XZY.
    JointAngleFingersLeftXzy,
    /// `orientationFingersRight`: per right finger segment a quaternion.
    OrientationFingersRight,
    /// `positionFingersRight`: per right finger segment, metres.
    PositionFingersRight,
    /// `jointAngleFingersRight`: per right finger joint, degrees ZXY.
    JointAngleFingersRight,
    /// `jointAngleFingersRightXZY`: per right finger joint, degrees XZY.
    JointAngleFingersRightXzy,
}

impl Channel {
    /// Every channel, in the order the writer emits them (the schema's order).
    pub const ALL: [Self; 25] = [
        Self::Orientation,
        Self::Position,
        Self::Velocity,
        Self::Acceleration,
        Self::AngularVelocity,
        Self::AngularAcceleration,
        Self::FootContacts,
        Self::SensorFreeAcceleration,
        Self::SensorAcceleration,
        Self::SensorAngularVelocity,
        Self::SensorMagneticField,
        Self::SensorOrientation,
        Self::JointAngle,
        Self::JointAngleXzy,
        Self::JointAngleErgo,
        Self::JointAngleErgoXzy,
        Self::CenterOfMass,
        Self::OrientationFingersLeft,
        Self::PositionFingersLeft,
        Self::JointAngleFingersLeft,
        Self::JointAngleFingersLeftXzy,
        Self::OrientationFingersRight,
        Self::PositionFingersRight,
        Self::JointAngleFingersRight,
        Self::JointAngleFingersRightXzy,
    ];

    /// The element name in the file.
    #[must_use]
    pub const fn element(self) -> &'static str {
        match self {
            Self::Orientation => "orientation",
            Self::Position => "position",
            Self::Velocity => "velocity",
            Self::Acceleration => "acceleration",
            Self::AngularVelocity => "angularVelocity",
            Self::AngularAcceleration => "angularAcceleration",
            Self::FootContacts => "footContacts",
            Self::SensorFreeAcceleration => "sensorFreeAcceleration",
            Self::SensorAcceleration => "sensorAcceleration",
            Self::SensorAngularVelocity => "sensorAngularVelocity",
            Self::SensorMagneticField => "sensorMagneticField",
            Self::SensorOrientation => "sensorOrientation",
            Self::JointAngle => "jointAngle",
            Self::JointAngleXzy => "jointAngleXZY",
            Self::JointAngleErgo => "jointAngleErgo",
            Self::JointAngleErgoXzy => "jointAngleErgoXZY",
            Self::CenterOfMass => "centerOfMass",
            Self::OrientationFingersLeft => "orientationFingersLeft",
            Self::PositionFingersLeft => "positionFingersLeft",
            Self::JointAngleFingersLeft => "jointAngleFingersLeft",
            Self::JointAngleFingersLeftXzy => "jointAngleFingersLeftXZY",
            Self::OrientationFingersRight => "orientationFingersRight",
            Self::PositionFingersRight => "positionFingersRight",
            Self::JointAngleFingersRight => "jointAngleFingersRight",
            Self::JointAngleFingersRightXzy => "jointAngleFingersRightXZY",
        }
    }

    /// The channel of an element name, if it is one.
    #[must_use]
    pub fn from_element(name: &[u8]) -> Option<Self> {
        Self::ALL
            .into_iter()
            .find(|c| c.element().as_bytes() == name)
    }

    /// Position in [`Channel::ALL`].
    #[must_use]
    pub const fn index(self) -> usize {
        self as usize
    }
}

/// A set of channels (which ones the reader parses into numbers).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct ChannelSet(u32);

impl ChannelSet {
    /// Every channel.
    pub const ALL: Self = Self((1 << Channel::ALL.len()) - 1);
    /// No channel.
    pub const NONE: Self = Self(0);

    /// This set plus `channel`.
    #[must_use]
    pub const fn with(self, channel: Channel) -> Self {
        Self(self.0 | (1 << channel as u32))
    }

    /// Whether `channel` is in the set.
    #[must_use]
    pub const fn contains(self, channel: Channel) -> bool {
        self.0 & (1 << channel as u32) != 0
    }
}

impl FromIterator<Channel> for ChannelSet {
    fn from_iter<I: IntoIterator<Item = Channel>>(iter: I) -> Self {
        iter.into_iter().fold(Self::NONE, Self::with)
    }
}

/// The `type` attribute of a `<frame>`.
#[derive(Debug, Clone, PartialEq, Eq, Default)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub enum FrameKind {
    /// A recorded sample (`normal`).
    #[default]
    Normal,
    /// The identity pose (`identity`): all segments unrotated.
    Identity,
    /// The calibration T-pose (`tpose`).
    TPose,
    /// The T-pose in ISB convention (`tpose-isb`).
    TPoseIsb,
    /// The calibration N-pose (`npose`; MVN 4.x writes it with `index="-3"`).
    NPose,
    /// Any other value, verbatim.
    Other(String),
}

impl FrameKind {
    /// Parses the attribute value.
    #[must_use]
    pub fn parse(value: &str) -> Self {
        match value {
            "normal" => Self::Normal,
            "identity" => Self::Identity,
            "tpose" => Self::TPose,
            "tpose-isb" => Self::TPoseIsb,
            "npose" => Self::NPose,
            other => Self::Other(other.to_owned()),
        }
    }

    /// The attribute value to write.
    #[must_use]
    pub fn as_str(&self) -> &str {
        match self {
            Self::Normal => "normal",
            Self::Identity => "identity",
            Self::TPose => "tpose",
            Self::TPoseIsb => "tpose-isb",
            Self::NPose => "npose",
            Self::Other(v) => v,
        }
    }

    /// Whether this is one of MVN's calibration frames (`identity`, `tpose`, `tpose-isb`, `npose`).
    #[must_use]
    pub fn is_calibration(&self) -> bool {
        matches!(
            self,
            Self::Identity | Self::TPose | Self::TPoseIsb | Self::NPose
        )
    }
}

/// One `<frame>`: its attributes and the arrays the file carries.
///
/// Values are stored as the file has them (quaternions w, x, y, z; angles in
/// degrees; positions in metres); the accessors look them up by the
/// [`SegmentId`]/[`JointId`] that [`crate::Header`] resolves from the file's own names.
#[derive(Debug, Clone, PartialEq, Default)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct Frame {
    /// `type`.
    pub kind: FrameKind,
    /// `index`: 0, 1, … for normal frames; special frames have none (MVN 2019+) or a negative
    /// one (MVN 4.x: `npose` -3, `tpose` -2).
    pub index: Option<i64>,
    /// `time`: milliseconds since the start of the recording.
    pub time_ms: f64,
    /// `tc`: timecode "hh:mm:ss:ff", when present.
    pub timecode: Option<String>,
    /// `ms`: milliseconds since the Unix epoch, when present.
    pub ms_since_epoch: Option<i64>,
    /// The position of this frame among all `<frame>` elements, 0-based.
    pub ordinal: u64,
    /// Where the `<frame>` element starts in the (decompressed) XML (zero for frames not read
    /// from a file).
    pub location: Location,
    /// Parsed arrays, indexed by [`Channel::index`]; empty when the file has none.
    values: Vec<Vec<f64>>,
    /// Which entries of `values` the file carried (an array can be present and empty).
    present: u32,
    /// Elements the reader does not know, with their raw text.
    pub other: Vec<(String, String)>,
}

impl Frame {
    /// A frame with no arrays.
    #[must_use]
    pub fn new(kind: FrameKind, index: Option<i64>, time_ms: f64) -> Self {
        Self {
            kind,
            index,
            time_ms,
            ..Self::default()
        }
    }

    /// The frame's `index`, or its ordinal when it has none (special frames).
    #[must_use]
    pub fn id(&self) -> i64 {
        self.index
            .unwrap_or_else(|| i64::try_from(self.ordinal).unwrap_or(i64::MAX))
    }

    /// Whether this is a recorded sample: `type="normal"` and no negative `index`.
    ///
    /// MVN numbers its special frames below zero (MVN 4.x: `npose` -3, `tpose` -2), so a
    /// negative index marks a special frame whatever its `type`. Frames that are neither
    /// normal nor calibration frames ([`FrameKind::Other`] with no negative index) are neither:
    /// see [`Frame::is_unknown_kind`].
    #[must_use]
    pub fn is_normal(&self) -> bool {
        self.kind == FrameKind::Normal && self.index.is_none_or(|i| i >= 0)
    }

    /// Whether this is a special frame: a calibration pose ([`FrameKind::is_calibration`]) or
    /// any frame with a negative `index`.
    #[must_use]
    pub fn is_special(&self) -> bool {
        self.kind.is_calibration() || self.index.is_some_and(|i| i < 0)
    }

    /// Whether the frame's `type` is one the reader does not know and it is not numbered as a
    /// special frame: neither scored nor a calibration pose (a tool should say so).
    #[must_use]
    pub fn is_unknown_kind(&self) -> bool {
        !self.is_normal() && !self.is_special()
    }

    /// Time since the start of the recording, seconds.
    #[must_use]
    pub fn time_s(&self) -> f64 {
        self.time_ms / 1000.0
    }

    /// The values of `channel`, if the file carries it (and the reader parsed it).
    #[must_use]
    pub fn channel(&self, channel: Channel) -> Option<&[f64]> {
        if self.present & (1 << channel.index()) == 0 {
            return None;
        }
        self.values.get(channel.index()).map(Vec::as_slice)
    }

    /// Sets the values of `channel` (used by writers and tests).
    pub fn set_channel(&mut self, channel: Channel, values: Vec<f64>) {
        *self.slot(channel) = values;
    }

    /// Removes `channel`.
    pub fn clear_channel(&mut self, channel: Channel) {
        self.present &= !(1 << channel.index());
        if let Some(v) = self.values.get_mut(channel.index()) {
            v.clear();
        }
    }

    /// The channels present, in [`Channel::ALL`] order.
    pub fn channels(&self) -> impl Iterator<Item = Channel> + '_ {
        Channel::ALL
            .into_iter()
            .filter(|c| self.present & (1 << c.index()) != 0)
    }

    /// A cleared buffer for `channel`, marked present (the reader fills it in place).
    pub(crate) fn slot(&mut self, channel: Channel) -> &mut Vec<f64> {
        if self.values.len() < Channel::ALL.len() {
            self.values.resize_with(Channel::ALL.len(), Vec::new);
        }
        self.present |= 1 << channel.index();
        let v = &mut self.values[channel.index()];
        v.clear();
        v
    }

    /// Resets attributes and marks every channel absent, keeping the buffers for reuse.
    pub(crate) fn reset(&mut self) {
        self.kind = FrameKind::Normal;
        self.index = None;
        self.location = Location::default();
        self.time_ms = 0.0;
        self.timecode = None;
        self.ms_since_epoch = None;
        self.present = 0;
        self.other.clear();
    }

    fn triple(&self, channel: Channel, i: usize) -> Option<[f64; 3]> {
        let v = self.channel(channel)?;
        let s = v.get(3 * i..3 * i + 3)?;
        Some([s[0], s[1], s[2]])
    }

    /// A segment's position (`position`), metres, global frame.
    #[must_use]
    pub fn position(&self, segment: SegmentId) -> Option<Point3<f64>> {
        self.triple(Channel::Position, segment.0).map(Point3::from)
    }

    /// A segment's orientation (`orientation`) as stored: w, x, y, z (not renormalised).
    #[must_use]
    pub fn orientation(&self, segment: SegmentId) -> Option<Quaternion<f64>> {
        let v = self.channel(Channel::Orientation)?;
        let s = v.get(4 * segment.0..4 * segment.0 + 4)?;
        Some(Quaternion::new(s[0], s[1], s[2], s[3]))
    }

    /// A segment's 3-vector from a per-segment channel (velocity, acceleration, ...).
    #[must_use]
    pub fn segment_vector(&self, channel: Channel, segment: SegmentId) -> Option<Vector3<f64>> {
        self.triple(channel, segment.0).map(Vector3::from)
    }

    /// A joint's angles from `jointAngle`: (x, y, z) in degrees.
    ///
    /// For most joints z is flexion/extension, x abduction/adduction or
    /// lateral bending and y axial rotation.
    #[must_use]
    pub fn joint_angle(&self, joint: JointId) -> Option<Vector3<f64>> {
        self.triple(Channel::JointAngle, joint.0).map(Vector3::from)
    }

    /// A joint's angles from `jointAngleXZY`: (x, y, z) in degrees.
    #[must_use]
    pub fn joint_angle_xzy(&self, joint: JointId) -> Option<Vector3<f64>> {
        self.triple(Channel::JointAngleXzy, joint.0)
            .map(Vector3::from)
    }

    /// An ergonomic joint angle (position in the header's list): (x, y, z) degrees.
    #[must_use]
    pub fn ergonomic_joint_angle(&self, position: usize) -> Option<Vector3<f64>> {
        self.triple(Channel::JointAngleErgo, position)
            .map(Vector3::from)
    }

    /// The centre of mass position, metres.
    #[must_use]
    pub fn center_of_mass(&self) -> Option<Point3<f64>> {
        self.triple(Channel::CenterOfMass, 0).map(Point3::from)
    }

    /// Whether foot contact `position` (in the header's list) is in contact.
    #[must_use]
    pub fn foot_contact(&self, position: usize) -> Option<bool> {
        self.channel(Channel::FootContacts)?
            .get(position)
            .map(|&v| v != 0.0)
    }
}
