//! The crate's one error type.

use std::path::PathBuf;

/// Where in the input a problem was found.
///
/// `offset` counts bytes of the (decompressed) XML text from its start; `line`
/// is 1-based and refers to the line on which the element named in the error
/// starts (or the parser stopped, for syntax errors).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct Location {
    /// Byte offset in the XML text.
    pub offset: u64,
    /// 1-based line number.
    pub line: u64,
}

impl std::fmt::Display for Location {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "line {}, byte {}", self.line, self.offset)
    }
}

/// Everything that can go wrong reading, writing or scoring an MVNX recording.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum MvnxError {
    /// The file could not be opened or read.
    #[error("cannot read {path}: {cause}")]
    Open {
        /// The file.
        path: PathBuf,
        /// The underlying error.
        cause: std::io::Error,
    },
    /// Reading or writing the stream failed.
    #[error("i/o error at {location}: {cause}")]
    Io {
        /// Where the stream stood.
        location: Location,
        /// The underlying error.
        cause: std::io::Error,
    },
    /// The XML is not well formed.
    #[error("malformed xml at {location}{}: {message}", within(element))]
    Xml {
        /// Where the parser stopped.
        location: Location,
        /// The innermost open element (empty before the root).
        element: String,
        /// What the parser said.
        message: String,
    },
    /// The input ended inside an element.
    #[error("file truncated at {location}: <{element}> is not closed")]
    Truncated {
        /// Where the input ended.
        location: Location,
        /// The innermost element left open.
        element: String,
    },
    /// The root element is not `<mvnx>`, or the file has no root.
    #[error("not an mvnx file at {location}: expected root <mvnx>, found {found}")]
    NotMvnx {
        /// Where the first element was found.
        location: Location,
        /// What was found instead.
        found: String,
    },
    /// The `version` attribute of `<mvnx>` is not a supported version.
    #[error("unsupported mvnx version {version:?} at {location}: supported versions are 3 and 4")]
    UnsupportedVersion {
        /// The version the file declares.
        version: String,
        /// Where the root element is.
        location: Location,
    },
    /// The root element is bound to another namespace than MVNX's.
    #[error(
        "unexpected namespace {namespace:?} at {location}: expected http://www.xsens.com/mvn/mvnx"
    )]
    WrongNamespace {
        /// The namespace found.
        namespace: String,
        /// Where the root element is.
        location: Location,
    },
    /// A required element is missing.
    #[error("missing <{element}> in <{parent}> at {location}")]
    MissingElement {
        /// The element that should be there.
        element: &'static str,
        /// The element that should contain it.
        parent: &'static str,
        /// Where the parent ended (or the frames began).
        location: Location,
    },
    /// A required attribute is missing.
    #[error("<{element}> at {location} has no attribute {attribute:?}")]
    MissingAttribute {
        /// The element.
        element: String,
        /// The attribute.
        attribute: &'static str,
        /// Where the element starts.
        location: Location,
    },
    /// An attribute has a value outside its allowed range or syntax.
    #[error(
        "<{element}> at {location}: attribute {attribute:?} = {value:?} is invalid: expected {expected}"
    )]
    InvalidAttribute {
        /// The element.
        element: String,
        /// The attribute.
        attribute: &'static str,
        /// The value found.
        value: String,
        /// What is allowed.
        expected: &'static str,
        /// Where the element starts.
        location: Location,
    },
    /// A value in a numeric list is not a finite number.
    #[error(
        "<{element}> at {location} (frame {frame}): value #{position} {token:?} is not a finite number"
    )]
    InvalidNumber {
        /// The element holding the list.
        element: String,
        /// The frame's `index` (or its position among all frames when it has none).
        frame: i64,
        /// 0-based position of the value in the list.
        position: usize,
        /// The text found.
        token: String,
        /// Where the element starts.
        location: Location,
    },
    /// A numeric list has the wrong number of values for what the header declares.
    #[error(
        "<{element}> at {location} (frame {frame}): expected {expected} values ({why}), found {found}"
    )]
    WrongCount {
        /// The element holding the list.
        element: String,
        /// The frame's `index` (or its position among all frames when it has none).
        frame: i64,
        /// How many values the header implies.
        expected: usize,
        /// How many values the element holds.
        found: usize,
        /// How `expected` follows from the header, e.g. "23 segments x 4".
        why: String,
        /// Where the element starts.
        location: Location,
    },
    /// A header list (segments, joints, ...) disagrees with a count attribute.
    #[error("header mismatch at {location}: {what}")]
    HeaderMismatch {
        /// What disagrees with what.
        what: String,
        /// Where the count is declared.
        location: Location,
    },
    /// A text or attribute is longer than the reader accepts.
    #[error("<{element}> at {location} is larger than the limit of {limit_bytes} bytes")]
    TooLarge {
        /// The element.
        element: String,
        /// The limit in bytes (see `ReaderSettings`).
        limit_bytes: usize,
        /// Where the element starts.
        location: Location,
    },
    /// The header has no segment with this label.
    #[error("the recording has no segment {label:?} (segments: {available})")]
    UnknownSegment {
        /// The label asked for.
        label: String,
        /// The labels the file defines, comma separated.
        available: String,
    },
    /// The header has no joint with this label.
    #[error("the recording has no joint {label:?} (joints: {available})")]
    UnknownJoint {
        /// The label asked for.
        label: String,
        /// The labels the file defines, comma separated.
        available: String,
    },
    /// A frame lacks a channel that scoring needs.
    #[error("frame {frame} has no <{channel}>: export the recording with that channel")]
    MissingChannel {
        /// The frame's index.
        frame: i64,
        /// The channel's element name.
        channel: &'static str,
    },
    /// A segment's orientation is not a rotation: its quaternion has zero (or non-finite) norm.
    #[error(
        "frame {frame} at {location}: <orientation> of segment {segment} is ({w}, {x}, {y}, {z}), of norm {norm}: expected a rotation (a quaternion of finite, non-zero norm)"
    )]
    NotARotation {
        /// The frame's index.
        frame: i64,
        /// The segment's label.
        segment: String,
        /// The quaternion as stored, w.
        w: f64,
        /// x.
        x: f64,
        /// y.
        y: f64,
        /// z.
        z: f64,
        /// Its norm.
        norm: f64,
        /// Where the frame starts.
        location: Location,
    },
    /// The file goes on after the root element closed (two recordings concatenated, say).
    #[error(
        "content after the root element at {location}: found {found}, expected the end of the file (only one <mvnx> per file; were two recordings concatenated?)"
    )]
    AfterRoot {
        /// Where the content starts.
        location: Location,
        /// What was found, e.g. `<mvnx>` or `text`.
        found: String,
    },
    /// A frame's geometry does not allow a measurement (coinciding points, a vertical axis).
    #[error("frame {frame}: {what}")]
    Degenerate {
        /// The frame's index.
        frame: i64,
        /// What could not be computed.
        what: String,
    },
    /// A setting is outside its allowed range.
    #[error("setting {name} = {value} is invalid: expected {expected}")]
    InvalidSetting {
        /// The field.
        name: &'static str,
        /// The value given, formatted.
        value: String,
        /// The allowed range.
        expected: &'static str,
    },
    /// A frame given to the writer does not match the header.
    #[error("cannot write frame {frame}: {what}")]
    FrameMismatch {
        /// The frame's index.
        frame: i64,
        /// What disagrees.
        what: String,
    },
    /// Scoring a frame failed in rula-core (a measured angle outside its range).
    #[error("cannot score frame {frame}: {cause}")]
    Scoring {
        /// The frame's index.
        frame: i64,
        /// What rula-core said.
        cause: rula_core::RulaError,
    },
    /// A recording pass could not hand a kept frame's row on (its [`crate::pass::PassObserver`]
    /// failed: a full disk, a closed pipe).
    #[error("cannot hand on the row of frame {frame}: {cause}")]
    Rows {
        /// The frame's index.
        frame: i64,
        /// What the observer said.
        cause: std::io::Error,
    },
    /// No frame was left to search (empty recording or everything filtered out).
    #[error("no normal frame to search for the optimal frame{context}")]
    NoFrames {
        /// Extra context, e.g. the time window.
        context: String,
    },
}

impl MvnxError {
    /// Whether the reader can go on with the next frame after this error.
    ///
    /// Value errors inside one frame (a wrong count, a bad number) spoil only
    /// that frame; syntax errors and truncation end the stream.
    #[must_use]
    pub fn is_frame_local(&self) -> bool {
        matches!(
            self,
            Self::InvalidNumber { .. }
                | Self::WrongCount { .. }
                | Self::InvalidAttribute { .. }
                | Self::MissingAttribute { .. }
        )
    }

    /// Where in the input the error was found, when it refers to one place.
    #[must_use]
    pub fn location(&self) -> Option<Location> {
        match self {
            Self::Io { location, .. }
            | Self::Xml { location, .. }
            | Self::Truncated { location, .. }
            | Self::NotMvnx { location, .. }
            | Self::UnsupportedVersion { location, .. }
            | Self::WrongNamespace { location, .. }
            | Self::MissingElement { location, .. }
            | Self::MissingAttribute { location, .. }
            | Self::InvalidAttribute { location, .. }
            | Self::InvalidNumber { location, .. }
            | Self::WrongCount { location, .. }
            | Self::HeaderMismatch { location, .. }
            | Self::TooLarge { location, .. }
            | Self::NotARotation { location, .. }
            | Self::AfterRoot { location, .. } => Some(*location),
            _ => None,
        }
    }
}

/// ` in <element>`, or ` before the root element` for the empty name.
fn within(element: &str) -> String {
    if element.is_empty() {
        " before the root element".to_owned()
    } else {
        format!(" in <{element}>")
    }
}
