//! Reading the header: the root, `<subject>` and its lists (segments and their points, sensors,
//! joints, ergonomic joint angles, foot contacts), checked against their declared counts.

use std::io::BufRead;

use nalgebra::Point3;

use super::Reader;
use super::attributes::{optional, parse_attr, required};
use super::xml::HeaderEvent;
use crate::header::{
    Configuration, ContactDefinition, ErgonomicJointAngle, Joint, MvnInfo, Segment, SegmentPoint,
    Subject,
};
use crate::numbers;
use crate::{Location, MvnxError};

impl<R: BufRead> Reader<R> {
    pub(super) fn read_header(&mut self) -> Result<(), MvnxError> {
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

    pub(super) fn read_subject(&mut self) -> Result<(), MvnxError> {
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

    pub(super) fn check_header(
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

    pub(super) fn read_segments(&mut self) -> Result<Vec<Segment>, MvnxError> {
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
    pub(super) fn read_points(&mut self) -> Result<Vec<SegmentPoint>, MvnxError> {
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
    pub(super) fn read_flat_list<T>(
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

    pub(super) fn read_sensors(&mut self) -> Result<Vec<String>, MvnxError> {
        self.read_flat_list("sensor", |attributes, location, _| {
            Ok(required(attributes, "sensor", "label", location)?.to_owned())
        })
    }

    pub(super) fn read_joints(&mut self) -> Result<Vec<Joint>, MvnxError> {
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

    pub(super) fn read_ergonomic(&mut self) -> Result<Vec<ErgonomicJointAngle>, MvnxError> {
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

    pub(super) fn read_contacts(&mut self) -> Result<Vec<ContactDefinition>, MvnxError> {
        let e = "contactDefinition";
        self.read_flat_list(e, |attributes, location, position| {
            Ok(ContactDefinition {
                label: required(attributes, e, "label", location)?.to_owned(),
                index: list_index(attributes, e, location, position)?,
            })
        })
    }
}

/// The entry's `index` attribute, or its position in the list when the file has none.
pub(super) fn list_index(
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

pub(super) fn static_name(name: &str) -> &'static str {
    match name {
        "segmentCount" => "segmentCount",
        "sensorCount" => "sensorCount",
        _ => "jointCount",
    }
}

pub(super) fn mvn_info(
    attributes: &[(String, String)],
    _location: Location,
) -> Result<MvnInfo, MvnxError> {
    Ok(MvnInfo {
        version: optional(attributes, "version")
            .unwrap_or_default()
            .to_owned(),
        build: optional(attributes, "build").unwrap_or_default().to_owned(),
    })
}

pub(super) fn subject(
    attributes: &[(String, String)],
    location: Location,
) -> Result<Subject, MvnxError> {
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
