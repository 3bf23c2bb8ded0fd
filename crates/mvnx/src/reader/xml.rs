//! The XML event layer: quick-xml errors as `MvnxError`s with their place, MVNX namespace
//! checks, owned header events, skipping and text of elements.

use std::io::BufRead;

use quick_xml::NsReader;
use quick_xml::errors::{Error as XmlError, SyntaxError};
use quick_xml::events::{BytesStart, Event};
use quick_xml::name::ResolveResult;

use super::input::{TooLargeMarker, Tracked};
use super::{MVNX_NAMESPACE, Reader};
use crate::{Location, MvnxError};

/// An owned, simplified event for the header (allocation is fine there).
#[derive(Debug)]
pub(super) enum HeaderEvent {
    Start(String, Vec<(String, String)>, Location),
    Empty(String, Vec<(String, String)>, Location),
    End,
    Text(String),
    Eof,
}

impl<R: BufRead> Reader<R> {
    pub(super) fn location(&self) -> Location {
        location_of(&self.xml)
    }

    pub(super) fn innermost(&self) -> String {
        self.stack.last().cloned().unwrap_or_default()
    }

    pub(super) fn map_xml_error(&self, error: XmlError) -> MvnxError {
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
    pub(super) fn mvnx_ns(ns: &ResolveResult<'_>) -> bool {
        match ns {
            ResolveResult::Unbound => true,
            ResolveResult::Bound(n) => n.0 == MVNX_NAMESPACE,
            ResolveResult::Unknown(_) => false,
        }
    }

    pub(super) fn owned_attributes(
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
    pub(super) fn header_event(&mut self) -> Result<HeaderEvent, MvnxError> {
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
    pub(super) fn skip_element(&mut self, start: &BytesStart<'_>) -> Result<(), MvnxError> {
        let name = start.name();
        let mut scratch = Vec::new();
        let result = self
            .xml
            .read_to_end_into(quick_xml::name::QName(name.as_ref()), &mut scratch);
        result.map(|_| ()).map_err(|e| self.map_xml_error(e))
    }

    /// The text content of the element just opened, up to its end (children skipped).
    pub(super) fn header_text(&mut self) -> Result<String, MvnxError> {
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

    pub(super) fn truncated(&self) -> MvnxError {
        MvnxError::Truncated {
            location: self.location(),
            element: self.innermost(),
        }
    }

    /// Skips the element just opened (already on the stack).
    pub(super) fn skip_open(&mut self) -> Result<(), MvnxError> {
        self.header_text().map(|_| ())
    }
}

pub(super) fn location_of<R>(xml: &NsReader<Tracked<R>>) -> Location {
    Location {
        offset: xml.buffer_position(),
        line: xml.get_ref().newlines + 1,
    }
}

pub(super) fn namespace_text(ns: &ResolveResult<'_>) -> String {
    match ns {
        ResolveResult::Unbound => String::new(),
        ResolveResult::Bound(n) => n.0.to_owned(),
        ResolveResult::Unknown(prefix) => format!("unknown prefix {prefix}"),
    }
}

/// Resolves the predefined entities and character references.
pub(super) fn resolve_reference(name: &str) -> Option<char> {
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
