//! MVNX frames to MXTP datagrams: what `mvnx replay` sends, so that everything downstream of
//! the suit can be tested without one.

use mvnx::synthetic::SEGMENTS;
use mvnx::{Channel, Frame, Header, SegmentId};

use crate::StreamError;
use crate::datagram::{
    DatagramHeader, HEADER_LEN, JOINT_ITEM_BYTES, JointAngle, MAX_DATAGRAM_BYTES, MetaData,
    POSE_ITEM_BYTES, Payload, ScaleInfo, ScalePoint, ScaleSegment, SegmentPose, TimeCode,
};

/// A UDP payload that fits a 1,500-byte Ethernet MTU (1,500 − 20 IP − 8 UDP).
pub const ETHERNET_DATAGRAM_BYTES: usize = 1472;
/// The smallest `max_datagram_bytes`: the header and one pose item.
pub const MIN_DATAGRAM_BYTES: usize = HEADER_LEN + POSE_ITEM_BYTES;
/// Most datagrams one sample may be split into (the counter's 7 bits).
pub const MAX_DATAGRAMS_PER_SAMPLE: usize = 128;

/// How datagrams are made.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct EncoderSettings {
    /// The character ID every datagram carries.
    pub character_id: u8,
    /// Largest datagram, bytes, in
    /// [`MIN_DATAGRAM_BYTES`]..=[`MAX_DATAGRAM_BYTES`]; longer samples are split.
    pub max_datagram_bytes: usize,
}

impl Default for EncoderSettings {
    fn default() -> Self {
        Self {
            character_id: 0,
            max_datagram_bytes: ETHERNET_DATAGRAM_BYTES,
        }
    }
}

/// The standard segment ID of an MVN segment label (spec 3.1: index + 1).
#[must_use]
pub fn segment_id(label: &str) -> Option<u32> {
    SEGMENTS
        .iter()
        .position(|s| *s == label)
        .and_then(|i| u32::try_from(i + 1).ok())
}

#[derive(Debug, Clone, Copy)]
struct JointMap {
    joint: usize,
    parent_point_id: u32,
    child_point_id: u32,
}

/// Encodes the frames of one recording (its header fixes the segment and joint layout).
#[derive(Debug, Clone)]
pub struct Encoder {
    settings: EncoderSettings,
    segments: Vec<SegmentId>,
    joints: Vec<JointMap>,
    scale: ScaleInfo,
    meta: MetaData,
}

fn point_id(header: &Header, connector: &str) -> Option<u32> {
    let (segment, point) = connector.split_once('/')?;
    let id = segment_id(segment)?;
    let seg = header.segments.iter().find(|s| s.label == segment)?;
    // The local point ID: the point's position in the segment's `<points>` list (MVNX
    // carries no numbers of its own; the receiver needs only the segment part).
    let local = seg
        .points
        .iter()
        .position(|p| p.label == point)
        .unwrap_or(0);
    Some(256 * id + u32::try_from(local.min(255)).unwrap_or(0))
}

impl Encoder {
    /// Maps the recording's segments (by label, to spec 3.1's IDs) and joints (their
    /// connectors' segments and points to point IDs).
    ///
    /// # Errors
    /// [`StreamError::InvalidSetting`] for `max_datagram_bytes` out of range;
    /// [`StreamError::Mvnx`] when a standard segment is missing from the header.
    pub fn new(header: &Header, settings: EncoderSettings) -> Result<Self, StreamError> {
        if !(MIN_DATAGRAM_BYTES..=MAX_DATAGRAM_BYTES).contains(&settings.max_datagram_bytes) {
            return Err(StreamError::InvalidSetting {
                field: "max_datagram_bytes",
                value: settings.max_datagram_bytes.to_string(),
                allowed: "56..=65507",
            });
        }
        let segments = SEGMENTS
            .iter()
            .map(|label| header.segment(label))
            .collect::<Result<Vec<_>, _>>()?;
        let joints = header
            .joints
            .iter()
            .enumerate()
            .filter_map(|(joint, j)| {
                Some(JointMap {
                    joint,
                    parent_point_id: point_id(header, &j.connector1)?,
                    child_point_id: point_id(header, &j.connector2)?,
                })
            })
            .collect();
        let mut scale = ScaleInfo::default();
        for seg in &header.segments {
            let Some(id) = segment_id(&seg.label) else {
                continue;
            };
            for (k, p) in seg.points.iter().enumerate().take(256) {
                let cm = p.position_in_segment_m.coords * 100.0;
                scale.points.push(ScalePoint {
                    segment_id: u16::try_from(id).unwrap_or(0),
                    point_id: u16::try_from(k).unwrap_or(0),
                    name: p.label.chars().take(256).collect(),
                    flags: 0,
                    #[allow(
                        clippy::cast_possible_truncation,
                        reason = "the stream's floats are f32"
                    )]
                    position: [cm.x as f32, cm.y as f32, cm.z as f32],
                });
            }
        }
        let meta = MetaData {
            name: Some(header.subject.label.chars().take(256).collect()),
            xmid: None,
            color: header
                .subject
                .torso_color
                .as_ref()
                .map(|c| c.trim_start_matches('#').chars().take(16).collect()),
            unknown_tags: 0,
        };
        Ok(Self {
            settings,
            segments,
            joints,
            scale,
            meta,
        })
    }

    fn header(&self, message_type: u8, sample_counter: u32, time_code_ms: u32) -> DatagramHeader {
        DatagramHeader {
            message_type,
            sample_counter,
            datagram_index: 0,
            last: true,
            item_count: 0,
            time_code_ms,
            character_id: self.settings.character_id,
            body_segment_count: 23,
            prop_count: 0,
            finger_segment_count: 0,
            reserved: 0,
            payload_len: 0,
        }
    }

    /// One datagram per chunk of `items`, split to fit `max_datagram_bytes`.
    fn split<T: Clone>(
        &self,
        header: DatagramHeader,
        items: &[T],
        item_bytes: usize,
        wrap: impl Fn(Vec<T>) -> Payload,
        out: &mut Vec<Vec<u8>>,
    ) -> Result<(), StreamError> {
        let per = ((self.settings.max_datagram_bytes - HEADER_LEN) / item_bytes).clamp(1, 255);
        let chunks: Vec<&[T]> = if items.is_empty() {
            vec![&[]]
        } else {
            items.chunks(per).collect()
        };
        if chunks.len() > MAX_DATAGRAMS_PER_SAMPLE {
            return Err(StreamError::InvalidSetting {
                field: "max_datagram_bytes",
                value: self.settings.max_datagram_bytes.to_string(),
                allowed: "large enough for a sample in at most 128 datagrams",
            });
        }
        let n = chunks.len();
        for (i, chunk) in chunks.into_iter().enumerate() {
            let mut h = header;
            h.datagram_index = u8::try_from(i).unwrap_or(0);
            h.last = i + 1 == n;
            h.item_count = u8::try_from(chunk.len()).unwrap_or(0);
            out.push(datagram(h, &wrap(chunk.to_vec())));
        }
        Ok(())
    }

    /// The datagrams of one frame, in the order sent: time code (25), center of mass (24,
    /// when the frame has one), pose (02), joint angles (20).
    ///
    /// # Errors
    /// [`StreamError::IncompleteSample`] when the frame lacks `position`, `orientation` or
    /// `jointAngle`, or has a non-finite value there.
    #[allow(
        clippy::cast_possible_truncation,
        reason = "the stream's floats are f32"
    )]
    pub fn frame_datagrams(
        &self,
        frame: &Frame,
        sample_counter: u32,
        out: &mut Vec<Vec<u8>>,
    ) -> Result<(), StreamError> {
        let missing = |what: &str| StreamError::IncompleteSample {
            character_id: self.settings.character_id,
            sample_counter,
            what: format!("frame {} has no finite {what}", frame.id()),
        };
        let time_ms = frame.time_ms.round().clamp(0.0, f64::from(u32::MAX)) as u32;
        let mut poses = Vec::with_capacity(self.segments.len());
        for (k, &seg) in self.segments.iter().enumerate() {
            let p = frame.position(seg).ok_or_else(|| missing("position"))?;
            let q = frame
                .orientation(seg)
                .ok_or_else(|| missing("orientation"))?;
            let position_cm = [
                (p.x * 100.0) as f32,
                (p.y * 100.0) as f32,
                (p.z * 100.0) as f32,
            ];
            let orientation = [q.w as f32, q.i as f32, q.j as f32, q.k as f32];
            if !position_cm
                .iter()
                .chain(&orientation)
                .all(|v| v.is_finite())
            {
                return Err(missing("position and orientation"));
            }
            poses.push(SegmentPose {
                segment_id: u32::try_from(k + 1).unwrap_or(0),
                position_cm,
                orientation,
            });
        }
        let mut joints = Vec::with_capacity(self.joints.len());
        for j in &self.joints {
            let a = frame
                .joint_angle(mvnx::JointId(j.joint))
                .ok_or_else(|| missing("jointAngle"))?;
            let angles_deg = [a.x as f32, a.y as f32, a.z as f32];
            if !angles_deg.iter().all(|v| v.is_finite()) {
                return Err(missing("jointAngle"));
            }
            joints.push(JointAngle {
                parent_point_id: j.parent_point_id,
                child_point_id: j.child_point_id,
                angles_deg,
            });
        }
        use crate::datagram::message_type as t;
        let mut h = self.header(t::TIME_CODE, sample_counter, time_ms);
        h.item_count = 1;
        out.push(datagram(
            h,
            &Payload::TimeCode(TimeCode::from_ms(u64::from(time_ms))),
        ));
        if let Some(c) = frame
            .channel(Channel::CenterOfMass)
            .filter(|c| c.len() >= 3)
        {
            let p = [
                (c[0] * 100.0) as f32,
                (c[1] * 100.0) as f32,
                (c[2] * 100.0) as f32,
            ];
            if p.iter().all(|v| v.is_finite()) {
                let mut h = self.header(t::CENTER_OF_MASS, sample_counter, time_ms);
                h.item_count = 1;
                out.push(datagram(h, &Payload::CenterOfMass(p)));
            }
        }
        self.split(
            self.header(t::POSE_QUATERNION, sample_counter, time_ms),
            &poses,
            POSE_ITEM_BYTES,
            Payload::Pose,
            out,
        )?;
        self.split(
            self.header(t::JOINT_ANGLES, sample_counter, time_ms),
            &joints,
            JOINT_ITEM_BYTES,
            Payload::JointAngles,
            out,
        )
    }

    /// The character's meta data (12): `name` from the subject's label, `color` from its torso
    /// colour.
    #[must_use]
    pub fn meta_datagram(&self, sample_counter: u32) -> Vec<u8> {
        let mut h = self.header(crate::datagram::message_type::META_DATA, sample_counter, 0);
        h.item_count = 1;
        datagram(h, &Payload::MetaData(self.meta.clone()))
    }

    /// The scale information (13) as the specification sends it: one datagram with the
    /// segments (origins from `tpose`, the recording's T-pose frame, in cm), then datagrams
    /// of points (from the header's segment points) that each fit `max_datagram_bytes`.
    /// Without a T-pose only the points are sent.
    #[allow(
        clippy::cast_possible_truncation,
        reason = "the stream's floats are f32"
    )]
    #[must_use]
    pub fn scale_datagrams(&self, tpose: Option<&Frame>) -> Vec<Vec<u8>> {
        let mut out = Vec::new();
        let t = crate::datagram::message_type::SCALE_INFO;
        if let Some(tpose) = tpose {
            let segments: Vec<ScaleSegment> = SEGMENTS
                .iter()
                .zip(&self.segments)
                .filter_map(|(label, &seg)| {
                    let p = tpose.position(seg)?;
                    let origin = [
                        (p.x * 100.0) as f32,
                        (p.y * 100.0) as f32,
                        (p.z * 100.0) as f32,
                    ];
                    origin.iter().all(|v| v.is_finite()).then(|| ScaleSegment {
                        name: (*label).to_owned(),
                        origin,
                    })
                })
                .collect();
            let mut h = self.header(t, 0, 0);
            h.item_count = u8::try_from(segments.len()).unwrap_or(u8::MAX);
            out.push(datagram(
                h,
                &Payload::ScaleInfo(ScaleInfo {
                    segments,
                    points: Vec::new(),
                }),
            ));
        }
        let room = self.settings.max_datagram_bytes - HEADER_LEN - 8;
        let mut chunk: Vec<ScalePoint> = Vec::new();
        let mut bytes = 0;
        let flush = |chunk: &mut Vec<ScalePoint>, out: &mut Vec<Vec<u8>>| {
            if chunk.is_empty() {
                return;
            }
            let mut h = self.header(t, 0, 0);
            h.item_count = u8::try_from(chunk.len()).unwrap_or(u8::MAX);
            out.push(datagram(
                h,
                &Payload::ScaleInfo(ScaleInfo {
                    segments: Vec::new(),
                    points: std::mem::take(chunk),
                }),
            ));
        };
        for p in &self.scale.points {
            let size = 4 + 4 + p.name.len() + 4 + 12;
            if bytes + size > room || chunk.len() == 255 {
                flush(&mut chunk, &mut out);
                bytes = 0;
            }
            if size > room {
                continue;
            }
            bytes += size;
            chunk.push(p.clone());
        }
        flush(&mut chunk, &mut out);
        out
    }
}

/// One datagram: `header` (its payload size set here) and `payload`.
#[must_use]
pub fn datagram(mut header: DatagramHeader, payload: &Payload) -> Vec<u8> {
    let mut body = Vec::new();
    payload.encode(&mut body);
    header.payload_len = u16::try_from(body.len()).unwrap_or(u16::MAX);
    let mut out = Vec::with_capacity(HEADER_LEN + body.len());
    header.encode(&mut out);
    out.extend_from_slice(&body);
    out
}
