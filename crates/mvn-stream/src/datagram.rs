//! One MXTP datagram: the 24-byte header and the payloads a REBA needs, decoded and encoded.
//!
//! Layout from Xsens's "MVN real-time network streaming protocol specification", revision N
//! (September 2018), sections 2.4–2.7: every number big-endian ("network byte order"), floats
//! IEEE-754 single precision, positions in cm, quaternions (re, i, j, k), joint angles in
//! degrees. `docs/mvn-stream.md` lists every rule checked here.

use crate::StreamError;

/// Bytes of the datagram header (spec 2.4.1).
pub const HEADER_LEN: usize = 24;
/// The first four bytes of the ID string.
pub const ID_PREFIX: [u8; 4] = *b"MXTP";
/// The largest UDP payload over IPv4 (65,535 − 8 − 20): no datagram is longer.
pub const MAX_DATAGRAM_BYTES: usize = 65_507;
/// Regular body segments of a character (spec 2.4.1.7: "in practice always 23").
pub const MAX_BODY_SEGMENTS: u8 = 23;
/// Props streamed with a character (spec 2.4.1.8: 0–4).
pub const MAX_PROPS: u8 = 4;
/// Finger tracking segments, both hands together (spec 2.4.1.9: 0 or 40).
pub const FINGER_SEGMENTS: u8 = 40;
/// Bytes per item of a pose (type 02): segment id, position, quaternion.
pub const POSE_ITEM_BYTES: usize = 32;
/// Bytes per item of joint angles (type 20): two point ids and three angles.
pub const JOINT_ITEM_BYTES: usize = 20;
/// Largest absolute position coordinate accepted, cm (1 km: anything beyond is corruption).
pub const MAX_POSITION_CM: f32 = 100_000.0;
/// Largest absolute joint angle accepted, degrees.
pub const MAX_ANGLE_DEG: f32 = 360.0;
/// How far a quaternion's norm may be from 1 (spec 2.5.8: "always normalized").
pub const QUATERNION_NORM_TOLERANCE: f32 = 0.01;
/// Longest string accepted in a meta-data or scale-information payload, bytes.
pub const MAX_STRING_BYTES: usize = 1024;

/// The two-digit message type of the ID string (`MXTP02` is 2).
pub mod message_type {
    /// Pose, Euler angles (not decoded: skipped and counted).
    pub const POSE_EULER: u8 = 1;
    /// Pose, quaternions.
    pub const POSE_QUATERNION: u8 = 2;
    /// Character meta data.
    pub const META_DATA: u8 = 12;
    /// Character scale information.
    pub const SCALE_INFO: u8 = 13;
    /// Joint angles.
    pub const JOINT_ANGLES: u8 = 20;
    /// Center of mass.
    pub const CENTER_OF_MASS: u8 = 24;
    /// Time code.
    pub const TIME_CODE: u8 = 25;
    /// The types this crate decodes; every other is skipped and counted.
    pub const DECODED: [u8; 6] = [
        POSE_QUATERNION,
        META_DATA,
        SCALE_INFO,
        JOINT_ANGLES,
        CENTER_OF_MASS,
        TIME_CODE,
    ];
}

/// The datagram header (spec 2.4.1).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct DatagramHeader {
    /// The message type, 0..=99 (the two ASCII digits after `MXTP`).
    pub message_type: u8,
    /// Incremented per sample sent; all datagrams of one sample share it.
    pub sample_counter: u32,
    /// This datagram's index within its sample, 0..=127 (the counter's low 7 bits).
    pub datagram_index: u8,
    /// Whether this is the sample's last datagram (the counter's high bit).
    pub last: bool,
    /// Items (segments, joints, points) in this datagram.
    pub item_count: u8,
    /// Milliseconds since the start of the recording.
    pub time_code_ms: u32,
    /// The character this datagram belongs to.
    pub character_id: u8,
    /// Regular body segments of the character, 0..=23 (0: a sender before MVN 2019).
    pub body_segment_count: u8,
    /// Props, 0..=4.
    pub prop_count: u8,
    /// Finger tracking segments, 0 or 40.
    pub finger_segment_count: u8,
    /// The two reserved bytes, as received.
    pub reserved: u16,
    /// Bytes after the header.
    pub payload_len: u16,
}

impl DatagramHeader {
    /// The datagram counter byte as sent: the index with the high bit set on the last one.
    #[must_use]
    pub fn datagram_counter(&self) -> u8 {
        self.datagram_index | if self.last { 0x80 } else { 0 }
    }

    /// Writes the 24 bytes.
    pub fn encode(&self, out: &mut Vec<u8>) {
        out.extend_from_slice(&ID_PREFIX);
        out.push(b'0' + self.message_type / 10 % 10);
        out.push(b'0' + self.message_type % 10);
        out.extend_from_slice(&self.sample_counter.to_be_bytes());
        out.push(self.datagram_counter());
        out.push(self.item_count);
        out.extend_from_slice(&self.time_code_ms.to_be_bytes());
        out.push(self.character_id);
        out.push(self.body_segment_count);
        out.push(self.prop_count);
        out.push(self.finger_segment_count);
        out.extend_from_slice(&self.reserved.to_be_bytes());
        out.extend_from_slice(&self.payload_len.to_be_bytes());
    }

    /// Parses and checks the header of `datagram`; returns it and the payload.
    ///
    /// # Errors
    /// [`StreamError::Truncated`] for fewer than 24 bytes or a payload shorter than its size
    /// field; [`StreamError::InvalidField`] for a wrong ID string, a payload size that does not
    /// match the datagram, or a segment count out of range.
    pub fn parse(datagram: &[u8]) -> Result<(Self, &[u8]), StreamError> {
        if datagram.len() > MAX_DATAGRAM_BYTES {
            return Err(StreamError::invalid(
                "datagram length",
                datagram.len(),
                format!("at most {MAX_DATAGRAM_BYTES} bytes"),
            ));
        }
        let mut r = Cursor::new(datagram);
        let id = r.bytes("ID string", 6)?;
        if id[..4] != ID_PREFIX {
            return Err(StreamError::invalid(
                "ID string",
                String::from_utf8_lossy(id).escape_debug(),
                "\"MXTP\" and two ASCII digits",
            ));
        }
        let digit = |b: u8| b.is_ascii_digit().then(|| b - b'0');
        let message_type = match (digit(id[4]), digit(id[5])) {
            (Some(a), Some(b)) => a * 10 + b,
            _ => {
                return Err(StreamError::invalid(
                    "ID string (message type)",
                    String::from_utf8_lossy(&id[4..]).escape_debug(),
                    "two ASCII digits",
                ));
            }
        };
        let sample_counter = r.u32("sample counter")?;
        let counter = r.u8("datagram counter")?;
        let item_count = r.u8("number of items")?;
        let time_code_ms = r.u32("time code")?;
        let character_id = r.u8("character ID")?;
        let body_segment_count = r.u8("number of body segments")?;
        let prop_count = r.u8("number of props")?;
        let finger_segment_count = r.u8("number of finger tracking data segments")?;
        let reserved = r.u16("reserved")?;
        let payload_len = r.u16("size of payload")?;
        if body_segment_count > MAX_BODY_SEGMENTS {
            return Err(StreamError::invalid(
                "number of body segments",
                body_segment_count,
                format!("0..={MAX_BODY_SEGMENTS}"),
            ));
        }
        if prop_count > MAX_PROPS {
            return Err(StreamError::invalid(
                "number of props",
                prop_count,
                format!("0..={MAX_PROPS}"),
            ));
        }
        if finger_segment_count != 0 && finger_segment_count != FINGER_SEGMENTS {
            return Err(StreamError::invalid(
                "number of finger tracking data segments",
                finger_segment_count,
                format!("0 or {FINGER_SEGMENTS}"),
            ));
        }
        let payload = r.rest();
        let declared = usize::from(payload_len);
        if payload.len() < declared {
            return Err(StreamError::Truncated {
                field: "payload",
                needed: declared,
                available: payload.len(),
            });
        }
        if payload.len() > declared {
            return Err(StreamError::invalid(
                "size of payload",
                declared,
                format!("the bytes after the header: {}", payload.len()),
            ));
        }
        Ok((
            Self {
                message_type,
                sample_counter,
                datagram_index: counter & 0x7f,
                last: counter & 0x80 != 0,
                item_count,
                time_code_ms,
                character_id,
                body_segment_count,
                prop_count,
                finger_segment_count,
                reserved,
                payload_len,
            },
            payload,
        ))
    }
}

/// One segment of a pose (type 02).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SegmentPose {
    /// Segment ID (spec 3.1: the 0-based index + 1; body segments 1..=23).
    pub segment_id: u32,
    /// Position, cm, Z-up global frame.
    pub position_cm: [f32; 3],
    /// Orientation quaternion (re, i, j, k), unit norm.
    pub orientation: [f32; 4],
}

/// One joint of a joint-angle message (type 20).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct JointAngle {
    /// Point ID of the parent segment's connection: 256 × segment ID + local point ID.
    pub parent_point_id: u32,
    /// Point ID of the child segment's connection.
    pub child_point_id: u32,
    /// Rotations around the segment's x, y, z axes, degrees.
    pub angles_deg: [f32; 3],
}

impl JointAngle {
    /// The parent segment's ID (the point ID divided by 256).
    #[must_use]
    pub fn parent_segment_id(&self) -> u32 {
        self.parent_point_id >> 8
    }

    /// The child segment's ID.
    #[must_use]
    pub fn child_segment_id(&self) -> u32 {
        self.child_point_id >> 8
    }
}

/// A time code (type 25), `HH:MM:SS.mmm`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct TimeCode {
    /// Hours, 0..=99.
    pub hours: u8,
    /// Minutes, 0..=59.
    pub minutes: u8,
    /// Seconds, 0..=59.
    pub seconds: u8,
    /// Milliseconds, 0..=999.
    pub millis: u16,
}

impl TimeCode {
    /// The time code of `ms` milliseconds (hours wrap at 100).
    #[must_use]
    pub fn from_ms(ms: u64) -> Self {
        let total_s = ms / 1000;
        Self {
            hours: u8::try_from(total_s / 3600 % 100).unwrap_or(0),
            minutes: u8::try_from(total_s / 60 % 60).unwrap_or(0),
            seconds: u8::try_from(total_s % 60).unwrap_or(0),
            millis: u16::try_from(ms % 1000).unwrap_or(0),
        }
    }

    /// Milliseconds since 00:00:00.000.
    #[must_use]
    pub fn to_ms(self) -> u64 {
        ((u64::from(self.hours) * 60 + u64::from(self.minutes)) * 60 + u64::from(self.seconds))
            * 1000
            + u64::from(self.millis)
    }
}

impl std::fmt::Display for TimeCode {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "{:02}:{:02}:{:02}.{:03}",
            self.hours, self.minutes, self.seconds, self.millis
        )
    }
}

/// Character meta data (type 12): the tags the specification defines.
#[derive(Debug, Clone, PartialEq, Eq, Default)]
pub struct MetaData {
    /// `name:` as displayed in MVN.
    pub name: Option<String>,
    /// `xmid:` the BodyPack / Awinda-station ID.
    pub xmid: Option<String>,
    /// `color:` hex `RRGGBB`.
    pub color: Option<String>,
    /// Tag lines of other names (skipped, as the specification asks).
    pub unknown_tags: usize,
}

/// A segment of a scale-information message (type 13).
#[derive(Debug, Clone, PartialEq)]
pub struct ScaleSegment {
    /// Segment name.
    pub name: String,
    /// Origin in the T-pose, global frame (cm, as pose positions).
    pub origin: [f32; 3],
}

/// A point of a scale-information message (type 13).
#[derive(Debug, Clone, PartialEq)]
pub struct ScalePoint {
    /// Segment ID of the point.
    pub segment_id: u16,
    /// Point ID within the segment.
    pub point_id: u16,
    /// Point name.
    pub name: String,
    /// Characteristics flags.
    pub flags: u32,
    /// Position relative to the segment origin in the null pose (cm).
    pub position: [f32; 3],
}

/// Scale information (type 13): segments, or points, or both.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct ScaleInfo {
    /// Segments with their T-pose origin.
    pub segments: Vec<ScaleSegment>,
    /// Points.
    pub points: Vec<ScalePoint>,
}

/// A decoded payload.
#[derive(Debug, Clone, PartialEq)]
pub enum Payload {
    /// Type 02: body segments, then props, then finger segments (spec 2.5.1).
    Pose(Vec<SegmentPose>),
    /// Type 20.
    JointAngles(Vec<JointAngle>),
    /// Type 24: position, cm.
    CenterOfMass([f32; 3]),
    /// Type 25.
    TimeCode(TimeCode),
    /// Type 12.
    MetaData(MetaData),
    /// Type 13.
    ScaleInfo(ScaleInfo),
}

impl Payload {
    /// The message type this payload is sent as.
    #[must_use]
    pub fn message_type(&self) -> u8 {
        match self {
            Self::Pose(_) => message_type::POSE_QUATERNION,
            Self::JointAngles(_) => message_type::JOINT_ANGLES,
            Self::CenterOfMass(_) => message_type::CENTER_OF_MASS,
            Self::TimeCode(_) => message_type::TIME_CODE,
            Self::MetaData(_) => message_type::META_DATA,
            Self::ScaleInfo(_) => message_type::SCALE_INFO,
        }
    }

    /// Items as the header counts them (segments, joints; 1 for the single-record types).
    #[must_use]
    pub fn item_count(&self) -> usize {
        match self {
            Self::Pose(v) => v.len(),
            Self::JointAngles(v) => v.len(),
            Self::ScaleInfo(s) => s.segments.len() + s.points.len(),
            Self::CenterOfMass(_) | Self::TimeCode(_) | Self::MetaData(_) => 1,
        }
    }

    /// Appends the payload bytes (no header).
    pub fn encode(&self, out: &mut Vec<u8>) {
        let f3 = |out: &mut Vec<u8>, v: &[f32]| {
            for x in v {
                out.extend_from_slice(&x.to_be_bytes());
            }
        };
        match self {
            Self::Pose(segments) => {
                for s in segments {
                    out.extend_from_slice(&s.segment_id.to_be_bytes());
                    f3(out, &s.position_cm);
                    f3(out, &s.orientation);
                }
            }
            Self::JointAngles(joints) => {
                for j in joints {
                    out.extend_from_slice(&j.parent_point_id.to_be_bytes());
                    out.extend_from_slice(&j.child_point_id.to_be_bytes());
                    f3(out, &j.angles_deg);
                }
            }
            Self::CenterOfMass(p) => f3(out, p),
            Self::TimeCode(t) => out.extend_from_slice(t.to_string().as_bytes()),
            Self::MetaData(m) => {
                for (tag, value) in [("name", &m.name), ("xmid", &m.xmid), ("color", &m.color)] {
                    if let Some(v) = value {
                        out.extend_from_slice(format!("{tag}:{v}\n").as_bytes());
                    }
                }
            }
            Self::ScaleInfo(s) => {
                let string = |out: &mut Vec<u8>, v: &str| {
                    let n = i32::try_from(v.len()).unwrap_or(i32::MAX);
                    out.extend_from_slice(&n.to_be_bytes());
                    out.extend_from_slice(v.as_bytes());
                };
                let n = u32::try_from(s.segments.len()).unwrap_or(u32::MAX);
                out.extend_from_slice(&n.to_be_bytes());
                for seg in &s.segments {
                    string(out, &seg.name);
                    f3(out, &seg.origin);
                }
                let n = u32::try_from(s.points.len()).unwrap_or(u32::MAX);
                out.extend_from_slice(&n.to_be_bytes());
                for p in &s.points {
                    out.extend_from_slice(&p.segment_id.to_be_bytes());
                    out.extend_from_slice(&p.point_id.to_be_bytes());
                    string(out, &p.name);
                    out.extend_from_slice(&p.flags.to_be_bytes());
                    f3(out, &p.position);
                }
            }
        }
    }

    /// Decodes a (reassembled) payload of a decoded type with `items` items.
    ///
    /// Returns `None` for a type this crate does not decode.
    ///
    /// # Errors
    /// [`StreamError::Truncated`] / [`StreamError::InvalidField`] naming the field and item.
    pub fn decode(
        message_type: u8,
        items: usize,
        payload: &[u8],
    ) -> Option<Result<Self, StreamError>> {
        use self::message_type as t;
        Some(match message_type {
            t::POSE_QUATERNION => decode_pose(items, payload),
            t::JOINT_ANGLES => decode_joints(items, payload),
            t::CENTER_OF_MASS => decode_com(payload),
            t::TIME_CODE => decode_time_code(payload),
            t::META_DATA => decode_meta(payload),
            t::SCALE_INFO => decode_scale(payload),
            _ => return None,
        })
    }
}

/// Checks that a fixed-size-item payload holds exactly `items` items of `size` bytes.
pub(crate) fn check_item_bytes(
    what: &'static str,
    items: usize,
    size: usize,
    payload_len: usize,
) -> Result<(), StreamError> {
    let needed = items * size;
    if payload_len < needed {
        return Err(StreamError::Truncated {
            field: what,
            needed,
            available: payload_len,
        });
    }
    if payload_len > needed {
        return Err(StreamError::invalid(
            format!("size of payload ({what})"),
            payload_len,
            format!("number of items × {size} = {needed}"),
        ));
    }
    Ok(())
}

fn finite(field: impl Fn() -> String, v: f32, bound: f32) -> Result<f32, StreamError> {
    if v.is_finite() && v.abs() <= bound {
        Ok(v)
    } else {
        Err(StreamError::invalid(
            field(),
            v,
            format!("finite, |x| <= {bound}"),
        ))
    }
}

fn decode_pose(items: usize, payload: &[u8]) -> Result<Payload, StreamError> {
    check_item_bytes("segment data", items, POSE_ITEM_BYTES, payload.len())?;
    let mut r = Cursor::new(payload);
    let mut out = Vec::with_capacity(items);
    for i in 0..items {
        let segment_id = r.u32("segment ID")?;
        if segment_id == 0 || segment_id > 255 {
            return Err(StreamError::invalid(
                format!("segment ID (item {i})"),
                segment_id,
                "1..=255",
            ));
        }
        let mut position_cm = [0.0; 3];
        for (k, p) in position_cm.iter_mut().enumerate() {
            let v = r.f32("segment position")?;
            *p = finite(
                || format!("segment position {} (item {i})", ["x", "y", "z"][k]),
                v,
                MAX_POSITION_CM,
            )?;
        }
        let mut orientation = [0.0; 4];
        for (k, q) in orientation.iter_mut().enumerate() {
            let v = r.f32("segment rotation")?;
            *q = finite(|| format!("segment rotation q{} (item {i})", k + 1), v, 1.5)?;
        }
        let norm = orientation.iter().map(|q| q * q).sum::<f32>().sqrt();
        if (norm - 1.0).abs() > QUATERNION_NORM_TOLERANCE {
            return Err(StreamError::invalid(
                format!("segment rotation norm (item {i})"),
                norm,
                format!("1 ± {QUATERNION_NORM_TOLERANCE}"),
            ));
        }
        out.push(SegmentPose {
            segment_id,
            position_cm,
            orientation,
        });
    }
    Ok(Payload::Pose(out))
}

fn decode_joints(items: usize, payload: &[u8]) -> Result<Payload, StreamError> {
    check_item_bytes("joint angles", items, JOINT_ITEM_BYTES, payload.len())?;
    let mut r = Cursor::new(payload);
    let mut out = Vec::with_capacity(items);
    for i in 0..items {
        let parent_point_id = r.u32("parent point ID")?;
        let child_point_id = r.u32("child point ID")?;
        for (name, id) in [("parent", parent_point_id), ("child", child_point_id)] {
            let seg = id >> 8;
            if seg == 0 || seg > 255 {
                return Err(StreamError::invalid(
                    format!("{name} point ID (item {i})"),
                    id,
                    "256 × segment ID (1..=255) + local point ID (0..=255)",
                ));
            }
        }
        let mut angles_deg = [0.0; 3];
        for (k, a) in angles_deg.iter_mut().enumerate() {
            let v = r.f32("joint angle")?;
            *a = finite(
                || format!("joint angle {} (item {i})", ["x", "y", "z"][k]),
                v,
                MAX_ANGLE_DEG,
            )?;
        }
        out.push(JointAngle {
            parent_point_id,
            child_point_id,
            angles_deg,
        });
    }
    Ok(Payload::JointAngles(out))
}

fn decode_com(payload: &[u8]) -> Result<Payload, StreamError> {
    check_item_bytes("center of mass", 1, 12, payload.len())?;
    let mut r = Cursor::new(payload);
    let mut p = [0.0; 3];
    for (k, v) in p.iter_mut().enumerate() {
        let x = r.f32("center of mass")?;
        *v = finite(
            || format!("center of mass {}", ["x", "y", "z"][k]),
            x,
            MAX_POSITION_CM,
        )?;
    }
    Ok(Payload::CenterOfMass(p))
}

fn decode_time_code(payload: &[u8]) -> Result<Payload, StreamError> {
    check_item_bytes("time code", 1, 12, payload.len())?;
    let bad = || {
        StreamError::invalid(
            "time code",
            String::from_utf8_lossy(payload).escape_debug(),
            "HH:MM:SS.mmm (minutes and seconds below 60)",
        )
    };
    let digits = |range: std::ops::Range<usize>| -> Result<u16, StreamError> {
        let s = &payload[range];
        if !s.iter().all(u8::is_ascii_digit) {
            return Err(bad());
        }
        Ok(s.iter().fold(0u16, |a, &b| a * 10 + u16::from(b - b'0')))
    };
    if payload[2] != b':' || payload[5] != b':' || payload[8] != b'.' {
        return Err(bad());
    }
    let (h, m, s, ms) = (digits(0..2)?, digits(3..5)?, digits(6..8)?, digits(9..12)?);
    if m >= 60 || s >= 60 {
        return Err(bad());
    }
    Ok(Payload::TimeCode(TimeCode {
        hours: u8::try_from(h).map_err(|_| bad())?,
        minutes: u8::try_from(m).map_err(|_| bad())?,
        seconds: u8::try_from(s).map_err(|_| bad())?,
        millis: ms,
    }))
}

fn decode_meta(payload: &[u8]) -> Result<Payload, StreamError> {
    let text = std::str::from_utf8(payload).map_err(|e| {
        StreamError::invalid(
            "meta data",
            format!("invalid UTF-8 at byte {}", e.valid_up_to()),
            "UTF-8 tag lines \"tag:value\\n\"",
        )
    })?;
    let mut meta = MetaData::default();
    for (n, line) in text.split('\n').enumerate() {
        let line = line.strip_suffix('\r').unwrap_or(line);
        if line.is_empty() {
            continue;
        }
        let Some((tag, value)) = line.split_once(':') else {
            return Err(StreamError::invalid(
                format!("meta data (line {})", n + 1),
                line.escape_debug(),
                "\"tag:value\"",
            ));
        };
        if value.len() > MAX_STRING_BYTES {
            return Err(StreamError::invalid(
                format!("meta data tag {tag} (line {})", n + 1),
                format!("{} bytes", value.len()),
                format!("at most {MAX_STRING_BYTES} bytes"),
            ));
        }
        let slot = match tag {
            "name" => &mut meta.name,
            "xmid" => &mut meta.xmid,
            "color" => &mut meta.color,
            _ => {
                meta.unknown_tags += 1;
                continue;
            }
        };
        *slot = Some(value.to_owned());
    }
    Ok(Payload::MetaData(meta))
}

fn decode_scale(payload: &[u8]) -> Result<Payload, StreamError> {
    let mut r = Cursor::new(payload);
    let mut info = ScaleInfo::default();
    let segments = r.u32("segment count")?;
    // Each segment takes at least 16 bytes: a count beyond what is left is corruption,
    // checked before anything is allocated.
    if usize::try_from(segments).unwrap_or(usize::MAX) > r.remaining() / 16 {
        return Err(StreamError::invalid(
            "segment count",
            segments,
            format!("at most {} for the bytes left", r.remaining() / 16),
        ));
    }
    for i in 0..segments {
        let name = r.string(|| format!("segment name (segment {i})"))?;
        let mut origin = [0.0; 3];
        for (k, v) in origin.iter_mut().enumerate() {
            let x = r.f32("segment origin")?;
            *v = finite(
                || format!("segment origin {} (segment {i})", ["x", "y", "z"][k]),
                x,
                MAX_POSITION_CM,
            )?;
        }
        info.segments.push(ScaleSegment { name, origin });
    }
    let points = r.u32("point count")?;
    if usize::try_from(points).unwrap_or(usize::MAX) > r.remaining() / 24 {
        return Err(StreamError::invalid(
            "point count",
            points,
            format!("at most {} for the bytes left", r.remaining() / 24),
        ));
    }
    for i in 0..points {
        let segment_id = r.u16("point segment ID")?;
        let point_id = r.u16("point ID")?;
        let name = r.string(|| format!("point name (point {i})"))?;
        let flags = r.u32("point flags")?;
        let mut position = [0.0; 3];
        for (k, v) in position.iter_mut().enumerate() {
            let x = r.f32("point position")?;
            *v = finite(
                || format!("point position {} (point {i})", ["x", "y", "z"][k]),
                x,
                MAX_POSITION_CM,
            )?;
        }
        info.points.push(ScalePoint {
            segment_id,
            point_id,
            name,
            flags,
            position,
        });
    }
    if r.remaining() != 0 {
        return Err(StreamError::invalid(
            "size of payload (scale information)",
            payload.len(),
            format!(
                "the bytes its counts describe: {}",
                payload.len() - r.remaining()
            ),
        ));
    }
    Ok(Payload::ScaleInfo(info))
}

/// A bounds-checked big-endian reader.
pub(crate) struct Cursor<'a> {
    data: &'a [u8],
}

impl<'a> Cursor<'a> {
    pub(crate) fn new(data: &'a [u8]) -> Self {
        Self { data }
    }

    fn remaining(&self) -> usize {
        self.data.len()
    }

    fn rest(&mut self) -> &'a [u8] {
        std::mem::take(&mut self.data)
    }

    fn bytes(&mut self, field: &'static str, n: usize) -> Result<&'a [u8], StreamError> {
        if self.data.len() < n {
            return Err(StreamError::Truncated {
                field,
                needed: n,
                available: self.data.len(),
            });
        }
        let (head, tail) = self.data.split_at(n);
        self.data = tail;
        Ok(head)
    }

    fn array<const N: usize>(&mut self, field: &'static str) -> Result<[u8; N], StreamError> {
        let b = self.bytes(field, N)?;
        let mut a = [0; N];
        a.copy_from_slice(b);
        Ok(a)
    }

    fn u8(&mut self, field: &'static str) -> Result<u8, StreamError> {
        Ok(self.array::<1>(field)?[0])
    }

    fn u16(&mut self, field: &'static str) -> Result<u16, StreamError> {
        Ok(u16::from_be_bytes(self.array(field)?))
    }

    fn u32(&mut self, field: &'static str) -> Result<u32, StreamError> {
        Ok(u32::from_be_bytes(self.array(field)?))
    }

    fn f32(&mut self, field: &'static str) -> Result<f32, StreamError> {
        Ok(f32::from_be_bytes(self.array(field)?))
    }

    /// A string as spec 2.5.12 sends it: a signed 32-bit length, then UTF-8 bytes.
    fn string(&mut self, field: impl Fn() -> String) -> Result<String, StreamError> {
        let n = i32::from_be_bytes(self.array("string length")?);
        let len = usize::try_from(n)
            .ok()
            .filter(|&n| n <= MAX_STRING_BYTES)
            .ok_or_else(|| {
                StreamError::invalid(
                    format!("{} length", field()),
                    n,
                    format!("0..={MAX_STRING_BYTES}"),
                )
            })?;
        let b = self.bytes("string", len)?;
        std::str::from_utf8(b).map(str::to_owned).map_err(|e| {
            StreamError::invalid(
                field(),
                format!("invalid UTF-8 at byte {}", e.valid_up_to()),
                "UTF-8",
            )
        })
    }
}
