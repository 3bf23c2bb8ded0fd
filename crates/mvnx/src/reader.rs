//! The streaming reader: the header at once, then one frame at a time.

use std::fs::File;
use std::io::{BufRead, BufReader, Read};
use std::path::Path;
use std::sync::Arc;
use std::sync::atomic::{AtomicU64, Ordering};

use nalgebra::Point3;
use quick_xml::NsReader;
use quick_xml::errors::{Error as XmlError, SyntaxError};
use quick_xml::events::{BytesStart, Event};
use quick_xml::name::ResolveResult;

use crate::frame::{Channel, ChannelSet, Frame, FrameKind};
use crate::header::{
    Configuration, ContactDefinition, ErgonomicJointAngle, Header, Joint, MvnInfo, Segment,
    SegmentPoint, Subject,
};
use crate::numbers;
use crate::{Location, MvnxError};

/// The MVNX XML namespace.
pub const MVNX_NAMESPACE: &str = "http://www.xsens.com/mvn/mvnx";

/// How the reader treats a file.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ReaderSettings {
    /// Channels parsed into numbers. The others are checked for their value
    /// count only and are absent from the frames. Default: [`ChannelSet::ALL`].
    pub channels: ChannelSet,
    /// Longest run of input (bytes) without a `>` the reader accepts; it bounds
    /// the memory of one element's text. Default: 16 MiB (a full-body frame
    /// with every channel is about 10 KiB).
    pub max_element_bytes: usize,
}

impl Default for ReaderSettings {
    fn default() -> Self {
        Self {
            channels: ChannelSet::ALL,
            max_element_bytes: 16 << 20,
        }
    }
}

/// A shared count of input bytes read (compressed bytes for gzip files), for progress bars.
#[derive(Debug, Clone, Default)]
pub struct InputProgress(Arc<AtomicU64>);

impl InputProgress {
    /// Bytes read from the input so far.
    #[must_use]
    pub fn bytes_read(&self) -> u64 {
        self.0.load(Ordering::Relaxed)
    }
}

/// A `Read` that counts the bytes it hands out into an [`InputProgress`].
#[derive(Debug)]
struct CountingRead<R> {
    inner: R,
    progress: InputProgress,
}

impl<R: Read> Read for CountingRead<R> {
    fn read(&mut self, buf: &mut [u8]) -> std::io::Result<usize> {
        let n = self.inner.read(buf)?;
        self.progress.0.fetch_add(n as u64, Ordering::Relaxed);
        Ok(n)
    }
}

/// The text layer under quick-xml: counts lines and bounds element size.
#[derive(Debug)]
struct Tracked<R> {
    inner: R,
    consumed: u64,
    newlines: u64,
    /// Bytes consumed since the last `>` that ended a consumed chunk (an upper bound).
    run: usize,
    limit: usize,
    over_limit: bool,
}

impl<R: BufRead> Read for Tracked<R> {
    fn read(&mut self, buf: &mut [u8]) -> std::io::Result<usize> {
        let available = self.fill_buf()?;
        let n = available.len().min(buf.len());
        buf[..n].copy_from_slice(&available[..n]);
        self.consume(n);
        Ok(n)
    }
}

impl<R: BufRead> BufRead for Tracked<R> {
    fn fill_buf(&mut self) -> std::io::Result<&[u8]> {
        if self.over_limit {
            return Err(std::io::Error::other(TooLargeMarker));
        }
        self.inner.fill_buf()
    }

    fn consume(&mut self, amount: usize) {
        if let Ok(available) = self.inner.fill_buf() {
            let chunk = &available[..amount.min(available.len())];
            self.newlines += chunk.iter().filter(|&&b| b == b'\n').count() as u64;
            // quick-xml consumes a tag up to and including its `>`, and text up to the next
            // `<`: a chunk ending in `>` ends a tag, so the run starts again.
            if chunk.last() == Some(&b'>') {
                self.run = 0;
            } else {
                self.run += chunk.len();
            }
            if self.run > self.limit {
                // Only now look where the last tag ended.
                self.run = match chunk.iter().rposition(|&b| b == b'>') {
                    Some(i) => chunk.len() - i - 1,
                    None => self.run,
                };
                self.over_limit = self.run > self.limit;
            }
        }
        self.consumed += amount as u64;
        self.inner.consume(amount);
    }
}

/// The io error payload that marks an over-long element.
#[derive(Debug)]
struct TooLargeMarker;

impl std::fmt::Display for TooLargeMarker {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str("element larger than the limit")
    }
}

impl std::error::Error for TooLargeMarker {}

/// Detects gzip by its magic bytes and wraps the input accordingly.
fn maybe_gunzip<R: Read + Send + 'static>(input: R) -> std::io::Result<Box<dyn BufRead + Send>> {
    let mut buffered = BufReader::with_capacity(64 << 10, input);
    let head = buffered.fill_buf()?;
    if head.len() >= 2 && head[0] == 0x1f && head[1] == 0x8b {
        let decoder = flate2::bufread::MultiGzDecoder::new(buffered);
        Ok(Box::new(BufReader::with_capacity(64 << 10, decoder)))
    } else {
        Ok(Box::new(buffered))
    }
}

/// An owned, simplified event for the header (allocation is fine there).
#[derive(Debug)]
enum HeaderEvent {
    Start(String, Vec<(String, String)>, Location),
    Empty(String, Vec<(String, String)>, Location),
    End,
    Text(String),
    Eof,
}

/// A streaming MVNX reader.
///
/// [`Reader::new`] reads everything up to the first `<frame>` into a
/// [`Header`]; [`Reader::read_frame`] (or the [`Frames`] iterator) then
/// reads one frame at a time, reusing its buffers: memory stays bounded by one
/// frame whatever the file size.
///
/// Errors inside one frame (a wrong value count, a bad number, a bad
/// attribute) are reported for that frame and reading goes on with the next
/// one ([`MvnxError::is_frame_local`]); malformed XML and truncation end the
/// stream after the frames read so far.
#[derive(Debug)]
pub struct Reader<R> {
    xml: NsReader<Tracked<R>>,
    buf: Vec<u8>,
    text: Vec<u8>,
    header: Header,
    settings: ReaderSettings,
    /// Open elements (local names), root first.
    stack: Vec<String>,
    /// Ordinal of the next `<frame>`.
    next_ordinal: u64,
    finished: bool,
    progress: InputProgress,
}

impl Reader<Box<dyn BufRead + Send>> {
    /// Opens an `.mvnx` or gzip-compressed `.mvnx.gz` file (detected by content).
    ///
    /// # Errors
    /// [`MvnxError::Open`] when the file cannot be read, or any header error.
    pub fn open(path: &Path) -> Result<Self, MvnxError> {
        Self::open_with(path, ReaderSettings::default())
    }

    /// [`Reader::open`] with explicit settings.
    ///
    /// # Errors
    /// As [`Reader::open`]; errors name the file for open failures only.
    pub fn open_with(path: &Path, settings: ReaderSettings) -> Result<Self, MvnxError> {
        let open_error = |cause| MvnxError::Open {
            path: path.to_owned(),
            cause,
        };
        let file = File::open(path).map_err(open_error)?;
        Self::from_read_with(file, settings).map_err(|e| match e {
            MvnxError::Io { cause, .. } => open_error(cause),
            other => other,
        })
    }

    /// Reads from any byte source, plain or gzip-compressed (detected by content).
    ///
    /// # Errors
    /// Any header error.
    pub fn from_read<T: Read + Send + 'static>(input: T) -> Result<Self, MvnxError> {
        Self::from_read_with(input, ReaderSettings::default())
    }

    /// [`Reader::from_read`] with explicit settings.
    ///
    /// # Errors
    /// Any header error.
    pub fn from_read_with<T: Read + Send + 'static>(
        input: T,
        settings: ReaderSettings,
    ) -> Result<Self, MvnxError> {
        let progress = InputProgress::default();
        let counted = CountingRead {
            inner: input,
            progress: progress.clone(),
        };
        let inner = maybe_gunzip(counted).map_err(|cause| MvnxError::Io {
            location: Location::default(),
            cause,
        })?;
        let mut reader = Reader::with_settings(inner, settings)?;
        reader.progress = progress;
        Ok(reader)
    }
}

impl<R: BufRead> Reader<R> {
    /// Reads the header from uncompressed XML.
    ///
    /// # Errors
    /// Malformed XML, a root other than `<mvnx>`, an unsupported version, a
    /// foreign namespace, missing required attributes, or header lists that
    /// disagree with their declared counts.
    pub fn new(input: R) -> Result<Self, MvnxError> {
        Self::with_settings(input, ReaderSettings::default())
    }

    /// [`Reader::new`] with explicit settings.
    ///
    /// # Errors
    /// As [`Reader::new`].
    pub fn with_settings(input: R, settings: ReaderSettings) -> Result<Self, MvnxError> {
        let tracked = Tracked {
            inner: input,
            consumed: 0,
            newlines: 0,
            run: 0,
            limit: settings.max_element_bytes.max(1024),
            over_limit: false,
        };
        let mut xml = NsReader::from_reader(tracked);
        let config = xml.config_mut();
        config.trim_text(false);
        config.expand_empty_elements = false;
        config.check_end_names = true;
        let mut reader = Self {
            xml,
            buf: Vec::with_capacity(16 << 10),
            text: Vec::with_capacity(16 << 10),
            header: Header::default(),
            settings,
            stack: Vec::new(),
            next_ordinal: 0,
            finished: false,
            progress: InputProgress::default(),
        };
        reader.read_header()?;
        Ok(reader)
    }

    /// The header.
    #[must_use]
    pub fn header(&self) -> &Header {
        &self.header
    }

    /// The settings in use.
    #[must_use]
    pub fn settings(&self) -> &ReaderSettings {
        &self.settings
    }

    /// A handle on the count of input bytes read (for progress bars); for
    /// readers built with [`Reader::new`] it stays at zero, use [`Reader::xml_offset`].
    #[must_use]
    pub fn progress(&self) -> InputProgress {
        self.progress.clone()
    }

    /// Bytes of XML text parsed so far.
    #[must_use]
    pub fn xml_offset(&self) -> u64 {
        self.xml.buffer_position()
    }

    fn location(&self) -> Location {
        location_of(&self.xml)
    }

    fn innermost(&self) -> String {
        self.stack.last().cloned().unwrap_or_default()
    }

    fn map_xml_error(&self, error: XmlError) -> MvnxError {
        let location = Location {
            offset: self.xml.error_position().max(self.xml.buffer_position()),
            line: self.xml.get_ref().newlines + 1,
        };
        let element = self.innermost();
        match error {
            XmlError::Io(io) => {
                if io
                    .get_ref()
                    .is_some_and(|inner| inner.downcast_ref::<TooLargeMarker>().is_some())
                {
                    return MvnxError::TooLarge {
                        element,
                        limit_bytes: self.settings.max_element_bytes,
                        location,
                    };
                }
                if io.kind() == std::io::ErrorKind::UnexpectedEof {
                    return MvnxError::Truncated { location, element };
                }
                MvnxError::Io {
                    location,
                    cause: std::io::Error::new(io.kind(), io.to_string()),
                }
            }
            XmlError::Syntax(
                SyntaxError::UnclosedTag
                | SyntaxError::UnclosedComment
                | SyntaxError::UnclosedCData
                | SyntaxError::UnclosedPI
                | SyntaxError::UnclosedXmlDecl
                | SyntaxError::UnclosedDoctype
                | SyntaxError::UnclosedSingleQuotedAttributeValue
                | SyntaxError::UnclosedDoubleQuotedAttributeValue,
            ) => MvnxError::Truncated { location, element },
            other => MvnxError::Xml {
                location,
                element,
                message: other.to_string(),
            },
        }
    }

    /// Whether a resolved element name belongs to MVNX (its namespace or none).
    fn mvnx_ns(ns: &ResolveResult<'_>) -> bool {
        match ns {
            ResolveResult::Unbound => true,
            ResolveResult::Bound(n) => n.0 == MVNX_NAMESPACE,
            ResolveResult::Unknown(_) => false,
        }
    }

    fn owned_attributes(
        start: &BytesStart<'_>,
        location: Location,
    ) -> Result<Vec<(String, String)>, MvnxError> {
        let mut out = Vec::new();
        for attribute in start.attributes() {
            let attribute = attribute.map_err(|e| MvnxError::Xml {
                location,
                element: start.local_name().as_ref().to_owned(),
                message: e.to_string(),
            })?;
            let value = attribute
                .normalized_value(quick_xml::XmlVersion::Implicit1_0)
                .map_err(|e| MvnxError::Xml {
                    location,
                    element: start.local_name().as_ref().to_owned(),
                    message: e.to_string(),
                })?;
            out.push((
                attribute.key.local_name().as_ref().to_owned(),
                value.into_owned(),
            ));
        }
        Ok(out)
    }

    /// Next event of the header, owned. Foreign-namespace elements are skipped whole.
    fn header_event(&mut self) -> Result<HeaderEvent, MvnxError> {
        loop {
            self.buf.clear();
            let result = self.xml.read_resolved_event_into(&mut self.buf);
            let (ns, event) = match result {
                Ok(pair) => pair,
                Err(e) => return Err(self.map_xml_error(e)),
            };
            let ours = Self::mvnx_ns(&ns);
            let foreign = if ours {
                String::new()
            } else {
                namespace_text(&ns)
            };
            let event = event.into_owned();
            match event {
                Event::Start(start) => {
                    let name = start.local_name().as_ref().to_owned();
                    if !ours && !self.stack.is_empty() {
                        self.skip_element(&start)?;
                        continue;
                    }
                    let location = self.location();
                    let attributes = Self::owned_attributes(&start, location)?;
                    if !ours {
                        return Err(MvnxError::WrongNamespace {
                            namespace: foreign,
                            location,
                        });
                    }
                    self.stack.push(name.clone());
                    return Ok(HeaderEvent::Start(name, attributes, location));
                }
                Event::Empty(start) => {
                    if !ours && !self.stack.is_empty() {
                        continue;
                    }
                    let name = start.local_name().as_ref().to_owned();
                    let location = self.location();
                    let attributes = Self::owned_attributes(&start, location)?;
                    if !ours {
                        return Err(MvnxError::WrongNamespace {
                            namespace: foreign,
                            location,
                        });
                    }
                    return Ok(HeaderEvent::Empty(name, attributes, location));
                }
                Event::End(_) => {
                    self.stack.pop();
                    return Ok(HeaderEvent::End);
                }
                Event::Text(text) => return Ok(HeaderEvent::Text(text.to_string())),
                Event::CData(data) => return Ok(HeaderEvent::Text(data.to_string())),
                Event::GeneralRef(reference) => {
                    let resolved =
                        resolve_reference(reference.as_ref()).ok_or_else(|| MvnxError::Xml {
                            location: self.location(),
                            element: self.innermost(),
                            message: format!("unknown entity &{};", reference.as_ref() as &str),
                        })?;
                    return Ok(HeaderEvent::Text(resolved.to_string()));
                }
                Event::Eof => return Ok(HeaderEvent::Eof),
                Event::Comment(_) | Event::Decl(_) | Event::PI(_) | Event::DocType(_) => {}
            }
        }
    }

    /// Skips the rest of an element whose start was just read.
    fn skip_element(&mut self, start: &BytesStart<'_>) -> Result<(), MvnxError> {
        let name = start.name();
        let mut scratch = Vec::new();
        let result = self
            .xml
            .read_to_end_into(quick_xml::name::QName(name.as_ref()), &mut scratch);
        result.map(|_| ()).map_err(|e| self.map_xml_error(e))
    }

    /// The text content of the element just opened, up to its end (children skipped).
    fn header_text(&mut self) -> Result<String, MvnxError> {
        let mut text = String::new();
        let depth = self.stack.len();
        loop {
            match self.header_event()? {
                HeaderEvent::Text(t) => {
                    if self.stack.len() == depth {
                        text.push_str(&t);
                    }
                }
                HeaderEvent::End => {
                    if self.stack.len() < depth {
                        return Ok(text);
                    }
                }
                HeaderEvent::Start(..) | HeaderEvent::Empty(..) => {}
                HeaderEvent::Eof => return Err(self.truncated()),
            }
        }
    }

    fn truncated(&self) -> MvnxError {
        MvnxError::Truncated {
            location: self.location(),
            element: self.innermost(),
        }
    }

    /// Skips the element just opened (already on the stack).
    fn skip_open(&mut self) -> Result<(), MvnxError> {
        self.header_text().map(|_| ())
    }

    fn read_header(&mut self) -> Result<(), MvnxError> {
        // The root.
        let (attributes, location) = loop {
            match self.header_event()? {
                HeaderEvent::Start(name, attributes, location) => {
                    if name != "mvnx" {
                        return Err(MvnxError::NotMvnx {
                            location,
                            found: format!("<{name}>"),
                        });
                    }
                    break (attributes, location);
                }
                HeaderEvent::Empty(name, _, location) => {
                    return Err(MvnxError::NotMvnx {
                        location,
                        found: format!("empty <{name}/>"),
                    });
                }
                HeaderEvent::Text(t) if t.trim().is_empty() => {}
                HeaderEvent::Text(_) => {
                    return Err(MvnxError::NotMvnx {
                        location: self.location(),
                        found: "text before the root element".to_owned(),
                    });
                }
                HeaderEvent::End | HeaderEvent::Eof => {
                    return Err(MvnxError::NotMvnx {
                        location: self.location(),
                        found: "no root element".to_owned(),
                    });
                }
            }
        };
        let version = required(&attributes, "mvnx", "version", location)?;
        let major = version.split('.').next().unwrap_or_default().trim();
        self.header.mvnx_version = match major {
            "3" => 3,
            "4" => 4,
            _ => {
                return Err(MvnxError::UnsupportedVersion {
                    version: version.to_owned(),
                    location,
                });
            }
        };
        // Children of <mvnx> up to <subject>, then the subject up to <frames>.
        loop {
            match self.header_event()? {
                HeaderEvent::Empty(name, attributes, location) if name == "mvn" => {
                    self.header.mvn = Some(mvn_info(&attributes, location)?);
                }
                HeaderEvent::Start(name, attributes, location) => match name.as_str() {
                    "mvn" => {
                        self.header.mvn = Some(mvn_info(&attributes, location)?);
                        self.skip_open()?;
                    }
                    "comment" => self.header.comment = self.header_text()?,
                    "subject" => {
                        self.header.subject = subject(&attributes, location)?;
                        return self.read_subject();
                    }
                    _ => self.skip_open()?,
                },
                HeaderEvent::Empty(name, attributes, location) if name == "subject" => {
                    self.header.subject = subject(&attributes, location)?;
                    return Err(MvnxError::MissingElement {
                        element: "frames",
                        parent: "subject",
                        location,
                    });
                }
                HeaderEvent::Empty(..) | HeaderEvent::Text(_) => {}
                HeaderEvent::End => {
                    return Err(MvnxError::MissingElement {
                        element: "subject",
                        parent: "mvnx",
                        location: self.location(),
                    });
                }
                HeaderEvent::Eof => return Err(self.truncated()),
            }
        }
    }

    fn read_subject(&mut self) -> Result<(), MvnxError> {
        loop {
            match self.header_event()? {
                HeaderEvent::Start(name, attributes, location) => match name.as_str() {
                    "comment" => self.header.subject.comment = self.header_text()?,
                    "segments" => self.header.segments = self.read_segments()?,
                    "fingerTrackingSegmentsLeft" => {
                        self.header.finger_segments_left = self.read_segments()?;
                    }
                    "fingerTrackingSegmentsRight" => {
                        self.header.finger_segments_right = self.read_segments()?;
                    }
                    "sensors" => self.header.sensors = self.read_sensors()?,
                    "joints" => self.header.joints = self.read_joints()?,
                    "fingerTrackingJointsLeft" => {
                        self.header.finger_joints_left = self.read_joints()?;
                    }
                    "fingerTrackingJointsRight" => {
                        self.header.finger_joints_right = self.read_joints()?;
                    }
                    "ergonomicJointAngles" => {
                        self.header.ergonomic_joint_angles = self.read_ergonomic()?;
                    }
                    "footContactDefinition" => {
                        self.header.foot_contacts = self.read_contacts()?;
                    }
                    "frames" => return self.check_header(&attributes, location),
                    _ => self.skip_open()?,
                },
                HeaderEvent::Empty(name, attributes, location) if name == "frames" => {
                    self.check_header(&attributes, location)?;
                    // No frames at all: the reader yields none.
                    self.stack.push("frames".to_owned());
                    self.stack.pop();
                    self.finish_after_frames()?;
                    return Ok(());
                }
                HeaderEvent::Empty(..) | HeaderEvent::Text(_) => {}
                HeaderEvent::End => {
                    return Err(MvnxError::MissingElement {
                        element: "frames",
                        parent: "subject",
                        location: self.location(),
                    });
                }
                HeaderEvent::Eof => return Err(self.truncated()),
            }
        }
    }

    fn check_header(
        &mut self,
        attributes: &[(String, String)],
        location: Location,
    ) -> Result<(), MvnxError> {
        let h = &self.header;
        if h.subject.segment_count != h.segments.len() {
            return Err(MvnxError::HeaderMismatch {
                what: format!(
                    "subject segmentCount = {} but <segments> lists {}",
                    h.subject.segment_count,
                    h.segments.len()
                ),
                location,
            });
        }
        for (attribute, actual, what) in [
            ("segmentCount", h.segments.len(), "<segments>"),
            ("sensorCount", h.sensors.len(), "<sensors>"),
            ("jointCount", h.joints.len(), "<joints>"),
        ] {
            if let Some(value) = optional(attributes, attribute) {
                let declared: usize =
                    value
                        .trim()
                        .parse()
                        .map_err(|_| MvnxError::InvalidAttribute {
                            element: "frames".to_owned(),
                            attribute: static_name(attribute),
                            value: value.to_owned(),
                            expected: "a non-negative integer",
                            location,
                        })?;
                if declared != actual {
                    return Err(MvnxError::HeaderMismatch {
                        what: format!("frames {attribute} = {declared} but {what} lists {actual}"),
                        location,
                    });
                }
            }
        }
        Ok(())
    }

    fn read_segments(&mut self) -> Result<Vec<Segment>, MvnxError> {
        let mut segments = Vec::new();
        let depth = self.stack.len();
        loop {
            match self.header_event()? {
                HeaderEvent::Start(name, attributes, location) if name == "segment" => {
                    let label = required(&attributes, "segment", "label", location)?.to_owned();
                    let id = parse_attr::<u32>(
                        &attributes,
                        "segment",
                        "id",
                        location,
                        "a non-negative integer",
                    )?
                    .unwrap_or(u32::try_from(segments.len() + 1).unwrap_or(u32::MAX));
                    let points = self.read_points()?;
                    segments.push(Segment { label, id, points });
                }
                HeaderEvent::Empty(name, attributes, location) if name == "segment" => {
                    let label = required(&attributes, "segment", "label", location)?.to_owned();
                    let id = parse_attr::<u32>(
                        &attributes,
                        "segment",
                        "id",
                        location,
                        "a non-negative integer",
                    )?
                    .unwrap_or(u32::try_from(segments.len() + 1).unwrap_or(u32::MAX));
                    segments.push(Segment {
                        label,
                        id,
                        points: Vec::new(),
                    });
                }
                HeaderEvent::Start(..) => self.skip_open()?,
                HeaderEvent::End if self.stack.len() < depth => return Ok(segments),
                HeaderEvent::Eof => return Err(self.truncated()),
                _ => {}
            }
        }
    }

    /// Reads the points of the `<segment>` just opened, up to its end.
    fn read_points(&mut self) -> Result<Vec<SegmentPoint>, MvnxError> {
        let mut points = Vec::new();
        let depth = self.stack.len();
        let mut label: Option<(String, Location)> = None;
        loop {
            match self.header_event()? {
                HeaderEvent::Start(name, attributes, location) => match name.as_str() {
                    "points" => {}
                    "point" => {
                        label = Some((
                            required(&attributes, "point", "label", location)?.to_owned(),
                            location,
                        ));
                    }
                    "pos_b" | "pos_s" => {
                        let text = self.header_text()?;
                        let (point_label, _) = label.clone().unwrap_or_default();
                        let mut values = Vec::with_capacity(3);
                        numbers::parse_list(text.as_bytes(), &mut values).map_err(|bad| {
                            MvnxError::InvalidNumber {
                                element: name.clone(),
                                frame: 0,
                                position: bad.position,
                                token: bad.token,
                                location,
                            }
                        })?;
                        if values.len() != 3 {
                            return Err(MvnxError::WrongCount {
                                element: format!("{name} of point {point_label}"),
                                frame: 0,
                                expected: 3,
                                found: values.len(),
                                why: "x, y, z".to_owned(),
                                location,
                            });
                        }
                        points.push(SegmentPoint {
                            label: point_label,
                            position_in_segment_m: Point3::new(values[0], values[1], values[2]),
                        });
                    }
                    _ => self.skip_open()?,
                },
                HeaderEvent::End if self.stack.len() < depth => return Ok(points),
                HeaderEvent::Eof => return Err(self.truncated()),
                _ => {}
            }
        }
    }

    /// Reads a list of flat `<element .../>` entries up to the parent's closing tag:
    /// `parse` turns each entry's attributes (and its position in the list) into a value;
    /// children of an entry and other elements are skipped.
    fn read_flat_list<T>(
        &mut self,
        element: &str,
        mut parse: impl FnMut(&[(String, String)], Location, usize) -> Result<T, MvnxError>,
    ) -> Result<Vec<T>, MvnxError> {
        let mut items = Vec::new();
        let depth = self.stack.len();
        loop {
            let event = self.header_event()?;
            let opened = matches!(event, HeaderEvent::Start(..));
            match event {
                HeaderEvent::Empty(name, attributes, location)
                | HeaderEvent::Start(name, attributes, location)
                    if name == element =>
                {
                    items.push(parse(&attributes, location, items.len())?);
                    if opened {
                        self.skip_open()?;
                    }
                }
                HeaderEvent::Start(..) => self.skip_open()?,
                HeaderEvent::End if self.stack.len() < depth => return Ok(items),
                HeaderEvent::Eof => return Err(self.truncated()),
                _ => {}
            }
        }
    }

    fn read_sensors(&mut self) -> Result<Vec<String>, MvnxError> {
        self.read_flat_list("sensor", |attributes, location, _| {
            Ok(required(attributes, "sensor", "label", location)?.to_owned())
        })
    }

    fn read_joints(&mut self) -> Result<Vec<Joint>, MvnxError> {
        let mut joints = Vec::new();
        let depth = self.stack.len();
        loop {
            match self.header_event()? {
                HeaderEvent::Start(name, attributes, location) if name == "joint" => {
                    let label = required(&attributes, "joint", "label", location)?.to_owned();
                    let joint_depth = self.stack.len();
                    let mut connector1 = None;
                    let mut connector2 = None;
                    loop {
                        match self.header_event()? {
                            HeaderEvent::Start(child, ..) => match child.as_str() {
                                "connector1" => connector1 = Some(self.header_text()?),
                                "connector2" => connector2 = Some(self.header_text()?),
                                _ => self.skip_open()?,
                            },
                            HeaderEvent::End if self.stack.len() < joint_depth => break,
                            HeaderEvent::Eof => return Err(self.truncated()),
                            _ => {}
                        }
                    }
                    let missing = |element| MvnxError::MissingElement {
                        element,
                        parent: "joint",
                        location,
                    };
                    joints.push(Joint {
                        label,
                        connector1: connector1
                            .ok_or_else(|| missing("connector1"))?
                            .trim()
                            .to_owned(),
                        connector2: connector2
                            .ok_or_else(|| missing("connector2"))?
                            .trim()
                            .to_owned(),
                    });
                }
                HeaderEvent::Empty(name, _, location) if name == "joint" => {
                    return Err(MvnxError::MissingElement {
                        element: "connector1",
                        parent: "joint",
                        location,
                    });
                }
                HeaderEvent::Start(..) => self.skip_open()?,
                HeaderEvent::End if self.stack.len() < depth => return Ok(joints),
                HeaderEvent::Eof => return Err(self.truncated()),
                _ => {}
            }
        }
    }

    fn read_ergonomic(&mut self) -> Result<Vec<ErgonomicJointAngle>, MvnxError> {
        let e = "ergonomicJointAngle";
        self.read_flat_list(e, |attributes, location, position| {
            Ok(ErgonomicJointAngle {
                label: required(attributes, e, "label", location)?.to_owned(),
                index: list_index(attributes, e, location, position)?,
                parent_segment: optional(attributes, "parentSegment")
                    .unwrap_or_default()
                    .to_owned(),
                child_segment: optional(attributes, "childSegment")
                    .unwrap_or_default()
                    .to_owned(),
            })
        })
    }

    fn read_contacts(&mut self) -> Result<Vec<ContactDefinition>, MvnxError> {
        let e = "contactDefinition";
        self.read_flat_list(e, |attributes, location, position| {
            Ok(ContactDefinition {
                label: required(attributes, e, "label", location)?.to_owned(),
                index: list_index(attributes, e, location, position)?,
            })
        })
    }

    /// After `</frames>`: reads `<securityCode>` and the closing tags.
    fn finish_after_frames(&mut self) -> Result<(), MvnxError> {
        self.finished = true;
        loop {
            match self.header_event()? {
                HeaderEvent::Empty(name, attributes, _)
                | HeaderEvent::Start(name, attributes, _)
                    if name == "securityCode" =>
                {
                    self.header.security_code = optional(&attributes, "code").map(str::to_owned);
                    if self.stack.last().is_some_and(|n| n == "securityCode") {
                        self.skip_open()?;
                    }
                }
                HeaderEvent::Start(..) => self.skip_open()?,
                HeaderEvent::End if self.stack.is_empty() => return self.check_after_root(),
                HeaderEvent::Eof => {
                    if self.stack.is_empty() {
                        return Ok(());
                    }
                    return Err(self.truncated());
                }
                _ => {}
            }
        }
    }

    /// After `</mvnx>`: only white space, comments and processing instructions may follow
    /// (XML's one root element); anything else, such as a second recording appended to the
    /// first, is [`MvnxError::AfterRoot`] instead of being ignored.
    fn check_after_root(&mut self) -> Result<(), MvnxError> {
        loop {
            self.buf.clear();
            let result = self.xml.read_event_into(&mut self.buf);
            let event = match result {
                Ok(event) => event,
                Err(e) => return Err(self.map_xml_error(e)),
            };
            let location = location_of(&self.xml);
            let found = match event {
                Event::Eof => return Ok(()),
                Event::Start(e) | Event::Empty(e) => {
                    format!("<{}>", e.name().as_ref() as &str)
                }
                Event::Text(t) if t.as_bytes().iter().all(u8::is_ascii_whitespace) => continue,
                Event::Text(_) | Event::CData(_) | Event::GeneralRef(_) => "text".to_owned(),
                Event::End(e) => format!("</{}>", e.name().as_ref() as &str),
                Event::Comment(_) | Event::PI(_) | Event::Decl(_) | Event::DocType(_) => continue,
            };
            return Err(MvnxError::AfterRoot { location, found });
        }
    }

    /// Reads the next frame into `frame`, reusing its buffers.
    ///
    /// Returns `Ok(false)` after the last frame (the file's tail, including
    /// `<securityCode>`, has then been read and checked).
    ///
    /// # Errors
    /// A frame-local error ([`MvnxError::is_frame_local`]) spoils only this
    /// frame: `frame` holds what could be read and the next call reads the
    /// next frame. Any other error ends the stream: later calls return `Ok(false)`.
    pub fn read_frame(&mut self, frame: &mut Frame) -> Result<bool, MvnxError> {
        if self.finished {
            return Ok(false);
        }
        let result = self.read_frame_inner(frame);
        if let Err(e) = &result
            && !e.is_frame_local()
        {
            self.finished = true;
        }
        result
    }

    fn read_frame_inner(&mut self, frame: &mut Frame) -> Result<bool, MvnxError> {
        // Find the next <frame> start inside <frames>.
        loop {
            self.buf.clear();
            let result = self.xml.read_resolved_event_into(&mut self.buf);
            let (ns, event) = match result {
                Ok(pair) => pair,
                Err(e) => return Err(self.map_xml_error(e)),
            };
            let ours = Self::mvnx_ns(&ns);
            match event {
                Event::Start(start) => {
                    if ours && start.local_name().as_ref() == "frame" {
                        let start = start.into_owned();
                        self.stack.push("frame".to_owned());
                        return self.read_frame_body(&start, frame).map(|()| true);
                    }
                    let start = start.into_owned();
                    self.skip_element(&start)?;
                }
                Event::Empty(start) if ours && start.local_name().as_ref() == "frame" => {
                    let start = start.into_owned();
                    let location = self.location();
                    frame.reset();
                    frame.location = location;
                    frame.ordinal = self.next_ordinal;
                    self.next_ordinal += 1;
                    return self
                        .frame_attributes(&start, frame, location)
                        .map(|()| true);
                }
                Event::End(_) => {
                    // </frames>: the rest of the file.
                    self.stack.pop();
                    self.finish_after_frames()?;
                    return Ok(false);
                }
                Event::Eof => return Err(self.truncated()),
                _ => {}
            }
        }
    }

    fn frame_attributes(
        &self,
        start: &BytesStart<'_>,
        frame: &mut Frame,
        location: Location,
    ) -> Result<(), MvnxError> {
        let mut first_error = None;
        for attribute in start.attributes() {
            let attribute = match attribute {
                Ok(a) => a,
                Err(e) => {
                    return Err(MvnxError::Xml {
                        location,
                        element: "frame".to_owned(),
                        message: e.to_string(),
                    });
                }
            };
            let value: &str = &attribute.value;
            let invalid =
                |name: &'static str, expected: &'static str| MvnxError::InvalidAttribute {
                    element: "frame".to_owned(),
                    attribute: name,
                    value: value.chars().take(64).collect(),
                    expected,
                    location,
                };
            let outcome = match attribute.key.local_name().as_ref() {
                "type" => {
                    frame.kind = FrameKind::parse(value);
                    Ok(())
                }
                // Negative for MVN 4.x's special frames (npose -3, tpose -2).
                "index" => value
                    .trim()
                    .parse::<i64>()
                    .map(|v| frame.index = Some(v))
                    .map_err(|_| invalid("index", "an integer")),
                "time" => match numbers::parse_token(value.trim().as_bytes()) {
                    Some(v) => {
                        frame.time_ms = v;
                        Ok(())
                    }
                    None => Err(invalid("time", "a finite number of milliseconds")),
                },
                "tc" => {
                    frame.timecode = Some(value.to_owned());
                    Ok(())
                }
                "ms" => value
                    .trim()
                    .parse::<i64>()
                    .map(|v| frame.ms_since_epoch = Some(v))
                    .map_err(|_| invalid("ms", "an integer number of milliseconds")),
                _ => Ok(()),
            };
            if let Err(e) = outcome {
                first_error.get_or_insert(e);
            }
        }
        first_error.map_or(Ok(()), Err)
    }

    /// Reads the children of the `<frame>` just opened, up to `</frame>`.
    fn read_frame_body(
        &mut self,
        start: &BytesStart<'_>,
        frame: &mut Frame,
    ) -> Result<(), MvnxError> {
        let frame_location = self.location();
        frame.reset();
        frame.location = frame_location;
        frame.ordinal = self.next_ordinal;
        self.next_ordinal += 1;
        let mut first_error = self.frame_attributes(start, frame, frame_location).err();
        loop {
            self.buf.clear();
            let result = self.xml.read_resolved_event_into(&mut self.buf);
            let (ns, event) = match result {
                Ok(pair) => pair,
                Err(e) => return Err(self.map_xml_error(e)),
            };
            let ours = Self::mvnx_ns(&ns);
            match event {
                Event::Start(child) => {
                    let channel = if ours {
                        Channel::from_element(child.local_name().as_ref().as_bytes())
                    } else {
                        None
                    };
                    let name = child.local_name().as_ref().to_owned();
                    let qname = child.name().as_ref().to_owned();
                    let location = self.location();
                    self.stack.push(name.clone());
                    self.read_child_text(&qname)?;
                    self.stack.pop();
                    match channel {
                        Some(c) => {
                            if let Err(e) = self.store_channel(c, frame, location)
                                && first_error.is_none()
                            {
                                first_error = Some(e);
                            }
                        }
                        None => {
                            let text = String::from_utf8_lossy(&self.text).into_owned();
                            frame.other.push((name, text));
                        }
                    }
                }
                Event::Empty(child) => {
                    let channel = if ours {
                        Channel::from_element(child.local_name().as_ref().as_bytes())
                    } else {
                        None
                    };
                    let location = location_of(&self.xml);
                    match channel {
                        Some(c) => {
                            self.text.clear();
                            if let Err(e) = self.store_channel(c, frame, location)
                                && first_error.is_none()
                            {
                                first_error = Some(e);
                            }
                        }
                        None => {
                            let name = child.local_name().as_ref().to_owned();
                            frame.other.push((name, String::new()));
                        }
                    }
                }
                Event::End(_) => {
                    self.stack.pop();
                    return first_error.map_or(Ok(()), Err);
                }
                Event::Eof => return Err(self.truncated()),
                Event::Text(_)
                | Event::CData(_)
                | Event::GeneralRef(_)
                | Event::Comment(_)
                | Event::Decl(_)
                | Event::PI(_)
                | Event::DocType(_) => {}
            }
        }
    }

    /// Collects the text of the element just opened into `self.text`, up to its end.
    fn read_child_text(&mut self, qname: &str) -> Result<(), MvnxError> {
        self.text.clear();
        let mut depth = 0usize;
        loop {
            self.buf.clear();
            let event = match self.xml.read_event_into(&mut self.buf) {
                Ok(event) => event,
                Err(e) => return Err(self.map_xml_error(e)),
            };
            match event {
                Event::Text(t) => {
                    if depth == 0 {
                        self.text.extend_from_slice(t.as_bytes());
                    }
                }
                Event::CData(t) => {
                    if depth == 0 {
                        self.text.extend_from_slice(t.as_bytes());
                    }
                }
                Event::GeneralRef(reference) => {
                    if depth == 0 {
                        let name: &str = &reference;
                        match resolve_reference(name) {
                            Some(c) => {
                                let mut utf8 = [0u8; 4];
                                self.text
                                    .extend_from_slice(c.encode_utf8(&mut utf8).as_bytes());
                            }
                            None => {
                                let message = format!("unknown entity &{name};");
                                return Err(MvnxError::Xml {
                                    location: self.location(),
                                    element: self.innermost(),
                                    message,
                                });
                            }
                        }
                    }
                }
                Event::Start(_) => depth += 1,
                Event::End(end) => {
                    if depth == 0 {
                        debug_assert_eq!(end.name().as_ref(), qname);
                        return Ok(());
                    }
                    depth -= 1;
                }
                Event::Eof => return Err(self.truncated()),
                Event::Empty(_)
                | Event::Comment(_)
                | Event::Decl(_)
                | Event::PI(_)
                | Event::DocType(_) => {}
            }
        }
    }

    /// Parses (or only counts) `self.text` into `channel` and checks the count.
    fn store_channel(
        &mut self,
        channel: Channel,
        frame: &mut Frame,
        location: Location,
    ) -> Result<(), MvnxError> {
        let frame_id = frame.id();
        let found = if self.settings.channels.contains(channel) {
            let values = frame.slot(channel);
            if let Err(bad) = numbers::parse_list(&self.text, values) {
                values.clear();
                frame.clear_channel(channel);
                return Err(MvnxError::InvalidNumber {
                    element: channel.element().to_owned(),
                    frame: frame_id,
                    position: bad.position,
                    token: bad.token,
                    location,
                });
            }
            values.len()
        } else {
            numbers::count_tokens(&self.text)
        };
        if !self.header.count_ok(channel, found) {
            frame.clear_channel(channel);
            let (expected, why) = self.header.expected_len(channel);
            return Err(MvnxError::WrongCount {
                element: channel.element().to_owned(),
                frame: frame_id,
                expected,
                found,
                why,
                location,
            });
        }
        Ok(())
    }

    /// The frames as an iterator (owned frames; see [`Reader::read_frame`] to reuse buffers).
    #[must_use]
    pub fn frames(self) -> Frames<R> {
        Frames { reader: self }
    }
}

/// Iterator over the frames of a [`Reader`], every `<frame>` (special ones included).
#[derive(Debug)]
pub struct Frames<R> {
    reader: Reader<R>,
}

impl<R> Frames<R> {
    /// The header of the recording.
    #[must_use]
    pub fn header(&self) -> &Header {
        &self.reader.header
    }

    /// The reader underneath.
    #[must_use]
    pub fn reader(&self) -> &Reader<R> {
        &self.reader
    }
}

impl<R: BufRead> Iterator for Frames<R> {
    type Item = Result<Frame, MvnxError>;

    fn next(&mut self) -> Option<Self::Item> {
        let mut frame = Frame::default();
        match self.reader.read_frame(&mut frame) {
            Ok(true) => Some(Ok(frame)),
            Ok(false) => None,
            Err(e) => Some(Err(e)),
        }
    }
}

fn location_of<R>(xml: &NsReader<Tracked<R>>) -> Location {
    Location {
        offset: xml.buffer_position(),
        line: xml.get_ref().newlines + 1,
    }
}

fn namespace_text(ns: &ResolveResult<'_>) -> String {
    match ns {
        ResolveResult::Unbound => String::new(),
        ResolveResult::Bound(n) => n.0.to_owned(),
        ResolveResult::Unknown(prefix) => format!("unknown prefix {prefix}"),
    }
}

/// Resolves the predefined entities and character references.
fn resolve_reference(name: &str) -> Option<char> {
    match name {
        "lt" => Some('<'),
        "gt" => Some('>'),
        "amp" => Some('&'),
        "apos" => Some('\''),
        "quot" => Some('"'),
        _ => {
            let code = if let Some(hex) = name.strip_prefix("#x") {
                u32::from_str_radix(hex, 16).ok()?
            } else {
                name.strip_prefix('#')?.parse().ok()?
            };
            char::from_u32(code)
        }
    }
}

fn optional<'a>(attributes: &'a [(String, String)], name: &str) -> Option<&'a str> {
    attributes
        .iter()
        .find(|(k, _)| k == name)
        .map(|(_, v)| v.as_str())
}

fn required<'a>(
    attributes: &'a [(String, String)],
    element: &str,
    name: &'static str,
    location: Location,
) -> Result<&'a str, MvnxError> {
    optional(attributes, name).ok_or_else(|| MvnxError::MissingAttribute {
        element: element.to_owned(),
        attribute: name,
        location,
    })
}

fn parse_attr<T: std::str::FromStr>(
    attributes: &[(String, String)],
    element: &str,
    name: &'static str,
    location: Location,
    expected: &'static str,
) -> Result<Option<T>, MvnxError> {
    optional(attributes, name)
        .map(|v| {
            v.trim()
                .parse::<T>()
                .map_err(|_| MvnxError::InvalidAttribute {
                    element: element.to_owned(),
                    attribute: name,
                    value: v.chars().take(64).collect(),
                    expected,
                    location,
                })
        })
        .transpose()
}

/// The entry's `index` attribute, or its position in the list when the file has none.
fn list_index(
    attributes: &[(String, String)],
    element: &str,
    location: Location,
    position: usize,
) -> Result<u32, MvnxError> {
    Ok(parse_attr::<u32>(
        attributes,
        element,
        "index",
        location,
        "a non-negative integer",
    )?
    .unwrap_or(u32::try_from(position).unwrap_or(u32::MAX)))
}

fn static_name(name: &str) -> &'static str {
    match name {
        "segmentCount" => "segmentCount",
        "sensorCount" => "sensorCount",
        _ => "jointCount",
    }
}

fn mvn_info(attributes: &[(String, String)], _location: Location) -> Result<MvnInfo, MvnxError> {
    Ok(MvnInfo {
        version: optional(attributes, "version")
            .unwrap_or_default()
            .to_owned(),
        build: optional(attributes, "build").unwrap_or_default().to_owned(),
    })
}

fn subject(attributes: &[(String, String)], location: Location) -> Result<Subject, MvnxError> {
    let e = "subject";
    let frame_rate_hz =
        parse_attr::<f64>(attributes, e, "frameRate", location, "a positive number")?.ok_or(
            MvnxError::MissingAttribute {
                element: e.to_owned(),
                attribute: "frameRate",
                location,
            },
        )?;
    if !(frame_rate_hz.is_finite() && frame_rate_hz > 0.0) {
        return Err(MvnxError::InvalidAttribute {
            element: e.to_owned(),
            attribute: "frameRate",
            value: frame_rate_hz.to_string(),
            expected: "a positive number",
            location,
        });
    }
    let segment_count = parse_attr::<usize>(
        attributes,
        e,
        "segmentCount",
        location,
        "a non-negative integer",
    )?
    .ok_or(MvnxError::MissingAttribute {
        element: e.to_owned(),
        attribute: "segmentCount",
        location,
    })?;
    Ok(Subject {
        label: optional(attributes, "label").unwrap_or_default().to_owned(),
        frame_rate_hz,
        segment_count,
        rec_date: optional(attributes, "recDate")
            .unwrap_or_default()
            .to_owned(),
        rec_date_ms_since_epoch: parse_attr::<i64>(
            attributes,
            e,
            "recDateMSecsSinceEpoch",
            location,
            "an integer",
        )?,
        original_filename: optional(attributes, "originalFilename")
            .unwrap_or_default()
            .to_owned(),
        configuration: Configuration::parse(
            optional(attributes, "configuration").unwrap_or("FullBody"),
        ),
        user_scenario: optional(attributes, "userScenario")
            .unwrap_or_default()
            .to_owned(),
        processing_quality: optional(attributes, "processingQuality").map(str::to_owned),
        torso_color: optional(attributes, "torsoColor").map(str::to_owned),
        comment: String::new(),
    })
}
