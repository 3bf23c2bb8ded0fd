//! Reading frames: one `<frame>` at a time into a reused [`Frame`], its attributes and
//! channels, the file's tail after `</frames>`, and the [`Frames`] iterator.

use std::io::BufRead;

use quick_xml::events::{BytesStart, Event};

use super::Reader;
use super::attributes::optional;
use super::xml::{HeaderEvent, location_of, resolve_reference};
use crate::frame::{Channel, Frame, FrameKind};
use crate::header::Header;
use crate::numbers;
use crate::{Location, MvnxError};

impl<R: BufRead> Reader<R> {
    /// After `</frames>`: reads `<securityCode>` and the closing tags.
    pub(super) fn finish_after_frames(&mut self) -> Result<(), MvnxError> {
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
    pub(super) fn check_after_root(&mut self) -> Result<(), MvnxError> {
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

    pub(super) fn read_frame_inner(&mut self, frame: &mut Frame) -> Result<bool, MvnxError> {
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

    pub(super) fn frame_attributes(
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
    pub(super) fn read_frame_body(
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
    pub(super) fn read_child_text(&mut self, qname: &str) -> Result<(), MvnxError> {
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
    pub(super) fn store_channel(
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
