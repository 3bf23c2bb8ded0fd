//! Messages to samples: the pose (02) and joint angles (20) of one sample counter, with the
//! time code (25) and center of mass (24) that came before them, as an [`mvnx::Frame`] of the
//! standard MVN layout, one character at a time.

use mvnx::synthetic::{self, JOINTS, SEGMENTS};
use mvnx::{Channel, Configuration, Frame, FrameKind, Header};

use crate::StreamError;
use crate::datagram::{JointAngle, MetaData, Payload, ScaleInfo, SegmentPose, TimeCode};
use crate::encode::segment_id;
use crate::reassembly::{Message, newer};

/// Scale-information points kept per character (about 123 exist, spec 2.6.2).
pub const MAX_SCALE_POINTS: usize = 1024;

/// The header of a live stream: MVN's 23 segments and 22 joints (spec 3.1, and the joints
/// MVNX files define), with `configuration` (the stream does not say whether the legs are
/// tracked).
#[must_use]
pub fn live_header(configuration: Configuration) -> Header {
    let mut header = synthetic::header(configuration, 60.0, 4);
    header.subject.label = "MVN network stream".to_owned();
    header
}

/// One sample of one character, as a frame the mvnx scorer takes.
#[derive(Debug, Clone, PartialEq)]
pub struct LiveSample {
    /// The character.
    pub character_id: u8,
    /// The sample counter (also the frame's `index` and `ordinal`).
    pub sample_counter: u32,
    /// The time code string (25), when one came with the sample.
    pub time_code: Option<TimeCode>,
    /// The frame: `position` (m), `orientation`, `jointAngle` (degrees) and, when sent,
    /// `centerOfMass` (m); `time_ms` from the header's time code.
    pub frame: Frame,
}

#[derive(Debug, Default)]
struct Character {
    building: Option<u32>,
    time_code_ms: u32,
    pose: Option<Vec<SegmentPose>>,
    joints: Option<Vec<JointAngle>>,
    com: Option<[f32; 3]>,
    time_code: Option<TimeCode>,
    last_emitted: Option<u32>,
    meta: MetaData,
    scale: ScaleInfo,
}

impl Character {
    fn reset(&mut self, counter: u32) {
        self.building = Some(counter);
        self.pose = None;
        self.joints = None;
        self.com = None;
        self.time_code = None;
    }
}

/// Counts of the sample assembler.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct SampleStats {
    /// Samples completed.
    pub samples: u64,
    /// Samples abandoned: a newer sample began before both pose and joint angles came.
    pub incomplete: u64,
    /// Messages of a sample at or before the last one completed (late or repeated).
    pub stale: u64,
    /// Samples dropped because a segment or joint was missing or repeated.
    pub rejected: u64,
}

/// Collects the messages of each character into samples.
#[derive(Debug)]
pub struct SampleAssembler {
    characters: Vec<Character>,
    /// Joint index in [`JOINTS`] for each (parent segment ID, child segment ID).
    joint_pairs: Vec<(u32, u32)>,
    stats: SampleStats,
}

impl Default for SampleAssembler {
    fn default() -> Self {
        Self::new()
    }
}

impl SampleAssembler {
    /// An assembler for the standard layout ([`live_header`]).
    #[must_use]
    pub fn new() -> Self {
        let joint_pairs = JOINTS
            .iter()
            .map(|(_, parent, child)| {
                (
                    segment_id(parent).unwrap_or(0),
                    segment_id(child).unwrap_or(0),
                )
            })
            .collect();
        Self {
            characters: (0..256).map(|_| Character::default()).collect(),
            joint_pairs,
            stats: SampleStats::default(),
        }
    }

    /// The counts so far.
    #[must_use]
    pub fn stats(&self) -> SampleStats {
        self.stats
    }

    /// The last meta data (12) of a character.
    #[must_use]
    pub fn meta(&self, character_id: u8) -> &MetaData {
        &self.characters[usize::from(character_id)].meta
    }

    /// The scale information (13) of a character gathered so far.
    #[must_use]
    pub fn scale(&self, character_id: u8) -> &ScaleInfo {
        &self.characters[usize::from(character_id)].scale
    }

    /// Takes one message; returns the sample it completes.
    ///
    /// # Errors
    /// [`StreamError::IncompleteSample`] when the completed sample lacks a segment or joint,
    /// or repeats one (counted as rejected; the next sample starts afresh).
    pub fn push(&mut self, message: &Message) -> Result<Option<LiveSample>, StreamError> {
        let h = &message.header;
        let c = &mut self.characters[usize::from(h.character_id)];
        match &message.payload {
            Payload::MetaData(m) => {
                let mut merged = m.clone();
                for (slot, old) in [
                    (&mut merged.name, &c.meta.name),
                    (&mut merged.xmid, &c.meta.xmid),
                    (&mut merged.color, &c.meta.color),
                ] {
                    if slot.is_none() {
                        slot.clone_from(old);
                    }
                }
                c.meta = merged;
                return Ok(None);
            }
            Payload::ScaleInfo(s) => {
                if !s.segments.is_empty() {
                    c.scale.segments.clone_from(&s.segments);
                }
                for p in &s.points {
                    if let Some(old) = c
                        .scale
                        .points
                        .iter_mut()
                        .find(|o| (o.segment_id, o.point_id) == (p.segment_id, p.point_id))
                    {
                        *old = p.clone();
                    } else if c.scale.points.len() < MAX_SCALE_POINTS {
                        c.scale.points.push(p.clone());
                    }
                }
                return Ok(None);
            }
            _ => {}
        }
        let counter = h.sample_counter;
        if c.last_emitted.is_some_and(|l| !newer(counter, l)) {
            self.stats.stale += 1;
            return Ok(None);
        }
        match c.building {
            Some(b) if b == counter => {}
            Some(b) if !newer(counter, b) => {
                self.stats.stale += 1;
                return Ok(None);
            }
            Some(_) => {
                self.stats.incomplete += 1;
                c.reset(counter);
            }
            None => c.reset(counter),
        }
        c.time_code_ms = h.time_code_ms;
        match &message.payload {
            Payload::Pose(p) => c.pose = Some(p.clone()),
            Payload::JointAngles(j) => c.joints = Some(j.clone()),
            Payload::CenterOfMass(p) => c.com = Some(*p),
            Payload::TimeCode(t) => c.time_code = Some(*t),
            Payload::MetaData(_) | Payload::ScaleInfo(_) => {}
        }
        if c.pose.is_none() || c.joints.is_none() {
            return Ok(None);
        }
        let (Some(pose), Some(joints)) = (c.pose.take(), c.joints.take()) else {
            return Ok(None);
        };
        let com = c.com.take();
        let time_code = c.time_code.take();
        c.building = None;
        c.last_emitted = Some(counter);
        let reject = |what: String| StreamError::IncompleteSample {
            character_id: h.character_id,
            sample_counter: counter,
            what,
        };
        let result = (|| {
            let mut position = vec![f64::NAN; 3 * SEGMENTS.len()];
            let mut orientation = vec![f64::NAN; 4 * SEGMENTS.len()];
            let mut seen = [false; 23];
            // Body segments come first (spec 2.5.1); props and fingers follow and are not used.
            let body = if h.body_segment_count == 0 {
                pose.len()
            } else {
                usize::from(h.body_segment_count)
            };
            for s in pose.iter().take(body) {
                let i = usize::try_from(s.segment_id).unwrap_or(0).wrapping_sub(1);
                if i >= SEGMENTS.len() {
                    return Err(reject(format!(
                        "body segment ID {} (allowed 1..=23)",
                        s.segment_id
                    )));
                }
                if std::mem::replace(&mut seen[i], true) {
                    return Err(reject(format!("segment {} sent twice", SEGMENTS[i])));
                }
                for k in 0..3 {
                    position[3 * i + k] = f64::from(s.position_cm[k]) / 100.0;
                }
                for k in 0..4 {
                    orientation[4 * i + k] = f64::from(s.orientation[k]);
                }
            }
            if let Some(i) = seen.iter().position(|s| !s) {
                return Err(reject(format!("no pose for segment {}", SEGMENTS[i])));
            }
            let mut angles = vec![f64::NAN; 3 * JOINTS.len()];
            let mut seen = [false; 22];
            for j in &joints {
                let pair = (j.parent_segment_id(), j.child_segment_id());
                // Joints between other segments (fingers, props) are not used.
                let Some(i) = self.joint_pairs.iter().position(|p| *p == pair) else {
                    continue;
                };
                if std::mem::replace(&mut seen[i], true) {
                    return Err(reject(format!("joint {} sent twice", JOINTS[i].0)));
                }
                for k in 0..3 {
                    angles[3 * i + k] = f64::from(j.angles_deg[k]);
                }
            }
            if let Some(i) = seen.iter().position(|s| !s) {
                return Err(reject(format!("no angles for joint {}", JOINTS[i].0)));
            }
            let mut frame = Frame::new(
                FrameKind::Normal,
                Some(i64::from(counter)),
                f64::from(h.time_code_ms),
            );
            frame.ordinal = u64::from(counter);
            frame.set_channel(Channel::Position, position);
            frame.set_channel(Channel::Orientation, orientation);
            frame.set_channel(Channel::JointAngle, angles);
            if let Some(p) = com {
                frame.set_channel(
                    Channel::CenterOfMass,
                    p.iter().map(|v| f64::from(*v) / 100.0).collect(),
                );
            }
            Ok(LiveSample {
                character_id: h.character_id,
                sample_counter: counter,
                time_code,
                frame,
            })
        })();
        match result {
            Ok(s) => {
                self.stats.samples += 1;
                Ok(Some(s))
            }
            Err(e) => {
                self.stats.rejected += 1;
                Err(e)
            }
        }
    }
}
