//! Datagrams to messages: split datagrams put back together, everything counted.

use crate::StreamError;
use crate::datagram::{
    DatagramHeader, JOINT_ITEM_BYTES, POSE_ITEM_BYTES, Payload, check_item_bytes, message_type,
};

/// Partly received split messages kept at once (one per character and type); the oldest is
/// dropped (and counted incomplete) when another starts.
pub const MAX_PARTIALS: usize = 32;
/// Largest reassembled payload of one message, bytes (a 67-segment pose is 2,144).
pub const MAX_MESSAGE_BYTES: usize = 65_536;

/// What the receiver has seen so far.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct StreamStats {
    /// Datagrams given to [`Reassembler::push`].
    pub datagrams: u64,
    /// Complete messages decoded.
    pub messages: u64,
    /// Datagrams of a type this crate does not decode, skipped by their payload size.
    pub unknown_type: u64,
    /// The same, per message type 0..=99.
    pub unknown_by_type: [u64; 100],
    /// Datagrams dropped as truncated (shorter than their header or counts say).
    pub truncated: u64,
    /// Datagrams dropped as corrupt (a field out of range).
    pub corrupt: u64,
    /// Split messages abandoned before all their datagrams came.
    pub incomplete: u64,
    /// Datagrams that repeat a part already received.
    pub duplicate: u64,
    /// Datagrams of a sample older than one being reassembled.
    pub stale: u64,
}

impl Default for StreamStats {
    fn default() -> Self {
        Self {
            datagrams: 0,
            messages: 0,
            unknown_type: 0,
            unknown_by_type: [0; 100],
            truncated: 0,
            corrupt: 0,
            incomplete: 0,
            duplicate: 0,
            stale: 0,
        }
    }
}

impl StreamStats {
    /// Datagrams dropped for any reason (truncated, corrupt, duplicate, stale).
    #[must_use]
    pub fn dropped(&self) -> u64 {
        self.truncated + self.corrupt + self.duplicate + self.stale
    }
}

/// One complete message: the header of its first datagram and the decoded payload.
#[derive(Debug, Clone, PartialEq)]
pub struct Message {
    /// The first datagram's header (`item_count` is that datagram's own).
    pub header: DatagramHeader,
    /// Items over all its datagrams.
    pub item_count: usize,
    /// Datagrams it came in.
    pub datagrams: usize,
    /// The payload.
    pub payload: Payload,
}

#[derive(Debug)]
struct Partial {
    header: DatagramHeader,
    parts: Vec<Option<(u8, Vec<u8>)>>,
    last_index: Option<u8>,
    bytes: usize,
}

/// Turns datagrams into messages: validates each one, reassembles split samples (spec
/// 2.4.1.3), decodes the types a REBA needs and skips the others.
#[derive(Debug, Default)]
pub struct Reassembler {
    partials: Vec<Partial>,
    stats: StreamStats,
}

/// Whether sample counter `a` comes after `b` (serial-number arithmetic: the counter wraps).
#[must_use]
pub fn newer(a: u32, b: u32) -> bool {
    let d = a.wrapping_sub(b);
    d != 0 && d < 0x8000_0000
}

impl Reassembler {
    /// An empty reassembler.
    #[must_use]
    pub fn new() -> Self {
        Self::default()
    }

    /// The counts so far.
    #[must_use]
    pub fn stats(&self) -> &StreamStats {
        &self.stats
    }

    /// Takes one datagram. Returns the message it completes, `None` when it is one part of a
    /// split message still waiting for others, or of a type that is skipped.
    ///
    /// # Errors
    /// The datagram's defect ([`StreamError::Truncated`], [`StreamError::InvalidField`]); it is
    /// counted and dropped, and nothing else changes.
    pub fn push(&mut self, datagram: &[u8]) -> Result<Option<Message>, StreamError> {
        self.stats.datagrams += 1;
        let result = self.push_inner(datagram);
        match &result {
            Ok(Some(_)) => self.stats.messages += 1,
            Err(StreamError::Truncated { .. }) => self.stats.truncated += 1,
            Err(_) => self.stats.corrupt += 1,
            Ok(None) => {}
        }
        result
    }

    fn push_inner(&mut self, datagram: &[u8]) -> Result<Option<Message>, StreamError> {
        let (header, payload) = DatagramHeader::parse(datagram)?;
        if !message_type::DECODED.contains(&header.message_type) {
            self.stats.unknown_type += 1;
            self.stats.unknown_by_type[usize::from(header.message_type)] += 1;
            return Ok(None);
        }
        let item_bytes = match header.message_type {
            message_type::POSE_QUATERNION => Some(POSE_ITEM_BYTES),
            message_type::JOINT_ANGLES => Some(JOINT_ITEM_BYTES),
            _ => None,
        };
        if let Some(size) = item_bytes {
            check_item_bytes(
                "datagram items",
                usize::from(header.item_count),
                size,
                payload.len(),
            )?;
        }
        if header.last && header.datagram_index == 0 {
            return decode(header, usize::from(header.item_count), 1, payload).map(Some);
        }
        self.push_part(header, payload)
    }

    fn push_part(
        &mut self,
        header: DatagramHeader,
        payload: &[u8],
    ) -> Result<Option<Message>, StreamError> {
        let key = |p: &Partial| {
            p.header.character_id == header.character_id
                && p.header.message_type == header.message_type
        };
        let slot = match self.partials.iter().position(key) {
            Some(i) if self.partials[i].header.sample_counter == header.sample_counter => i,
            Some(i) => {
                if !newer(
                    header.sample_counter,
                    self.partials[i].header.sample_counter,
                ) {
                    self.stats.stale += 1;
                    return Ok(None);
                }
                self.stats.incomplete += 1;
                self.partials[i] = Partial::new(header);
                i
            }
            None => {
                if self.partials.len() >= MAX_PARTIALS {
                    self.partials.remove(0);
                    self.stats.incomplete += 1;
                }
                self.partials.push(Partial::new(header));
                self.partials.len() - 1
            }
        };
        let p = &mut self.partials[slot];
        let first = p.header;
        if (
            first.time_code_ms,
            first.body_segment_count,
            first.prop_count,
            first.finger_segment_count,
        ) != (
            header.time_code_ms,
            header.body_segment_count,
            header.prop_count,
            header.finger_segment_count,
        ) {
            return Err(StreamError::invalid(
                format!(
                    "header of datagram {} of sample {}",
                    header.datagram_index, header.sample_counter
                ),
                "time code or segment counts differ",
                "the same values in every datagram of a sample",
            ));
        }
        let index = usize::from(header.datagram_index);
        if header.last {
            let beyond = p.parts.iter().skip(index + 1).any(Option::is_some);
            if beyond || p.last_index.is_some_and(|l| l != header.datagram_index) {
                return Err(StreamError::invalid(
                    "datagram counter",
                    format!("{:#04x}", header.datagram_counter()),
                    "one last datagram per sample, after every other index",
                ));
            }
        } else if p.last_index.is_some_and(|l| header.datagram_index > l) {
            return Err(StreamError::invalid(
                "datagram counter",
                format!("{:#04x}", header.datagram_counter()),
                "an index below the sample's last datagram",
            ));
        }
        if p.parts.len() <= index {
            p.parts.resize_with(index + 1, || None);
        }
        if p.parts[index].is_some() {
            self.stats.duplicate += 1;
            return Ok(None);
        }
        if p.bytes + payload.len() > MAX_MESSAGE_BYTES {
            let e = StreamError::invalid(
                "size of reassembled payload",
                p.bytes + payload.len(),
                format!("at most {MAX_MESSAGE_BYTES} bytes"),
            );
            self.partials.remove(slot);
            self.stats.incomplete += 1;
            return Err(e);
        }
        p.bytes += payload.len();
        p.parts[index] = Some((header.item_count, payload.to_vec()));
        if header.last {
            p.last_index = Some(header.datagram_index);
        }
        let complete = p.last_index.is_some() && p.parts.iter().all(Option::is_some);
        if !complete {
            return Ok(None);
        }
        let p = self.partials.remove(slot);
        let mut items = 0;
        let mut bytes = Vec::with_capacity(p.bytes);
        let datagrams = p.parts.len();
        for (n, b) in p.parts.into_iter().flatten() {
            items += usize::from(n);
            bytes.extend_from_slice(&b);
        }
        decode(p.header, items, datagrams, &bytes).map(Some)
    }
}

impl Partial {
    fn new(header: DatagramHeader) -> Self {
        Self {
            header,
            parts: Vec::new(),
            last_index: None,
            bytes: 0,
        }
    }
}

fn decode(
    header: DatagramHeader,
    items: usize,
    datagrams: usize,
    payload: &[u8],
) -> Result<Message, StreamError> {
    if header.message_type == message_type::POSE_QUATERNION && header.body_segment_count != 0 {
        let expected = usize::from(header.body_segment_count)
            + usize::from(header.prop_count)
            + usize::from(header.finger_segment_count);
        if items != expected {
            return Err(StreamError::invalid(
                "number of items (pose)",
                items,
                format!("body segments + props + finger segments = {expected}, from the header"),
            ));
        }
    }
    let payload = Payload::decode(header.message_type, items, payload).unwrap_or_else(|| {
        Err(StreamError::invalid(
            "message type",
            header.message_type,
            "a decoded type",
        ))
    })?;
    Ok(Message {
        header,
        item_count: items,
        datagrams,
        payload,
    })
}
