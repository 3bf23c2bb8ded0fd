//! The streaming reader: the header at once, then one frame at a time.
//!
//! One job per file: the reader itself, its settings and constructors here; the byte layers
//! under the XML parser in `input`; the XML event layer (errors with their place, namespaces,
//! owned header events) in `xml`; the header in `header`; attribute look-ups in `attributes`;
//! the frames and the file's tail in `frames`.

mod attributes;
mod frames;
mod header;
mod input;
mod xml;

pub use frames::Frames;
pub use input::InputProgress;
use input::{CountingRead, Tracked, maybe_gunzip};

use std::fs::File;
use std::io::{BufRead, Read};
use std::path::Path;

use quick_xml::NsReader;

use crate::frame::ChannelSet;
use crate::header::Header;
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
}
