//! The MVNX writer: everything the reader reads, in MVN Studio's layout.

use std::fmt::Write as _;
use std::io::Write;

use crate::frame::{Channel, Frame};
use crate::header::{Configuration, Header, Joint, Segment};
use crate::reader::MVNX_NAMESPACE;
use crate::{Location, MvnxError};

/// How numbers are written.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct WriterSettings {
    /// Digits after the decimal point, as MVN Studio writes (6). `None`
    /// (the default) writes the shortest text that reads back to the same
    /// f64, so a write–read round trip is exact.
    pub decimals: Option<usize>,
}

/// Writes an MVNX file: the header on creation, then frames, then the tail on [`Writer::finish`].
///
/// Frames are checked against the header (value counts per channel) so the
/// writer never produces a file its reader would reject.
#[derive(Debug)]
pub struct Writer<W: Write> {
    out: W,
    header: Header,
    settings: WriterSettings,
    line: String,
    frames_written: u64,
}

fn io_error(cause: std::io::Error) -> MvnxError {
    MvnxError::Io {
        location: Location::default(),
        cause,
    }
}

/// Escapes text for element content and attribute values.
fn escape(text: &str) -> std::borrow::Cow<'_, str> {
    if !text.contains(['<', '>', '&', '"', '\'']) {
        return std::borrow::Cow::Borrowed(text);
    }
    let mut out = String::with_capacity(text.len() + 8);
    for c in text.chars() {
        match c {
            '<' => out.push_str("&lt;"),
            '>' => out.push_str("&gt;"),
            '&' => out.push_str("&amp;"),
            '"' => out.push_str("&quot;"),
            '\'' => out.push_str("&apos;"),
            c => out.push(c),
        }
    }
    std::borrow::Cow::Owned(out)
}

impl<W: Write> Writer<W> {
    /// Writes the header (everything up to `<frames>`).
    ///
    /// # Errors
    /// [`MvnxError::InvalidSetting`] for a version other than 3 or 4 or a
    /// non-positive frame rate; [`MvnxError::Io`] when writing fails.
    pub fn new(out: W, header: &Header, settings: WriterSettings) -> Result<Self, MvnxError> {
        if !matches!(header.mvnx_version, 3 | 4) {
            return Err(MvnxError::InvalidSetting {
                name: "header.mvnx_version",
                value: header.mvnx_version.to_string(),
                expected: "3 or 4",
            });
        }
        let rate = header.subject.frame_rate_hz;
        if !(rate.is_finite() && rate > 0.0) {
            return Err(MvnxError::InvalidSetting {
                name: "header.subject.frame_rate_hz",
                value: rate.to_string(),
                expected: "a positive number",
            });
        }
        let mut writer = Self {
            out,
            header: header.clone(),
            settings,
            line: String::with_capacity(16 << 10),
            frames_written: 0,
        };
        writer.write_header()?;
        Ok(writer)
    }

    fn flush_line(&mut self) -> Result<(), MvnxError> {
        self.out.write_all(self.line.as_bytes()).map_err(io_error)?;
        self.line.clear();
        Ok(())
    }

    fn number(&mut self, v: f64) {
        // Writing into a String cannot fail.
        let _ = match self.settings.decimals {
            Some(d) => write!(self.line, "{v:.d$}"),
            None => write!(self.line, "{v}"),
        };
    }

    fn write_segments(&mut self, element: &str, segments: &[Segment]) -> Result<(), MvnxError> {
        // MVN 2019+ (MVNX 4) writes a point's position as <pos_b>, MVN 4.x (MVNX 3) as <pos_s>.
        let pos = if self.header.mvnx_version == 3 {
            "pos_s"
        } else {
            "pos_b"
        };
        let _ = writeln!(self.line, "\t\t<{element}>");
        for segment in segments {
            let _ = writeln!(
                self.line,
                "\t\t\t<segment label=\"{}\" id=\"{}\">\n\t\t\t\t<points>",
                escape(&segment.label),
                segment.id
            );
            for point in &segment.points {
                let _ = write!(
                    self.line,
                    "\t\t\t\t\t<point label=\"{}\">\n\t\t\t\t\t\t<{pos}>",
                    escape(&point.label)
                );
                let p = point.position_in_segment_m;
                for (i, v) in [p.x, p.y, p.z].into_iter().enumerate() {
                    if i > 0 {
                        self.line.push(' ');
                    }
                    self.number(v);
                }
                let _ = writeln!(self.line, "</{pos}>\n\t\t\t\t\t</point>");
            }
            self.line.push_str("\t\t\t\t</points>\n\t\t\t</segment>\n");
            self.flush_line()?;
        }
        let _ = writeln!(self.line, "\t\t</{element}>");
        Ok(())
    }

    fn write_joints(&mut self, element: &str, joints: &[Joint]) {
        let _ = writeln!(self.line, "\t\t<{element}>");
        for joint in joints {
            let _ = writeln!(
                self.line,
                "\t\t\t<joint label=\"{}\">\n\t\t\t\t<connector1>{}</connector1>\n\t\t\t\t<connector2>{}</connector2>\n\t\t\t</joint>",
                escape(&joint.label),
                escape(&joint.connector1),
                escape(&joint.connector2)
            );
        }
        let _ = writeln!(self.line, "\t\t</{element}>");
    }

    fn write_header(&mut self) -> Result<(), MvnxError> {
        let h = self.header.clone();
        let s = &h.subject;
        let _ = writeln!(
            self.line,
            "<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n<mvnx xmlns:xsi=\"http://www.w3.org/2001/XMLSchema-instance\" xmlns=\"{MVNX_NAMESPACE}\" xsi:schemaLocation=\"{MVNX_NAMESPACE} {MVNX_NAMESPACE}/schema.xsd\" version=\"{}\">",
            h.mvnx_version
        );
        if let Some(mvn) = &h.mvn {
            let _ = writeln!(
                self.line,
                "\t<mvn version=\"{}\" build=\"{}\"/>",
                escape(&mvn.version),
                escape(&mvn.build)
            );
        }
        let _ = writeln!(self.line, "\t<comment>{}</comment>", escape(&h.comment));
        let _ = write!(self.line, "\t<subject label=\"{}\"", escape(&s.label));
        if let Some(color) = &s.torso_color {
            let _ = write!(self.line, " torsoColor=\"{}\"", escape(color));
        }
        let _ = write!(
            self.line,
            " frameRate=\"{}\" segmentCount=\"{}\" recDate=\"{}\"",
            s.frame_rate_hz,
            h.segments.len(),
            escape(&s.rec_date)
        );
        if let Some(ms) = s.rec_date_ms_since_epoch {
            let _ = write!(self.line, " recDateMSecsSinceEpoch=\"{ms}\"");
        }
        let _ = write!(
            self.line,
            " originalFilename=\"{}\"",
            escape(&s.original_filename)
        );
        // MVN 4.x's MVNX 3 has no `configuration` for a full body (the reader's default).
        if h.mvnx_version != 3 || s.configuration != Configuration::FullBody {
            let _ = write!(
                self.line,
                " configuration=\"{}\"",
                escape(s.configuration.as_str())
            );
        }
        if !s.user_scenario.is_empty() {
            let _ = write!(self.line, " userScenario=\"{}\"", escape(&s.user_scenario));
        }
        if let Some(quality) = &s.processing_quality {
            let _ = write!(self.line, " processingQuality=\"{}\"", escape(quality));
        }
        let _ = writeln!(
            self.line,
            ">\n\t\t<comment>{}</comment>",
            escape(&s.comment)
        );
        self.write_segments("segments", &h.segments)?;
        if !h.finger_segments_left.is_empty() {
            self.write_segments("fingerTrackingSegmentsLeft", &h.finger_segments_left)?;
        }
        if !h.finger_segments_right.is_empty() {
            self.write_segments("fingerTrackingSegmentsRight", &h.finger_segments_right)?;
        }
        self.line.push_str("\t\t<sensors>\n");
        for sensor in &h.sensors {
            let _ = writeln!(self.line, "\t\t\t<sensor label=\"{}\"/>", escape(sensor));
        }
        self.line.push_str("\t\t</sensors>\n");
        self.write_joints("joints", &h.joints);
        if !h.finger_joints_left.is_empty() {
            self.write_joints("fingerTrackingJointsLeft", &h.finger_joints_left);
        }
        if !h.finger_joints_right.is_empty() {
            self.write_joints("fingerTrackingJointsRight", &h.finger_joints_right);
        }
        if !h.ergonomic_joint_angles.is_empty() {
            self.line.push_str("\t\t<ergonomicJointAngles>\n");
            for e in &h.ergonomic_joint_angles {
                let _ = writeln!(
                    self.line,
                    "\t\t\t<ergonomicJointAngle label=\"{}\" index=\"{}\" parentSegment=\"{}\" childSegment=\"{}\"/>",
                    escape(&e.label),
                    e.index,
                    escape(&e.parent_segment),
                    escape(&e.child_segment)
                );
            }
            self.line.push_str("\t\t</ergonomicJointAngles>\n");
        }
        if !h.foot_contacts.is_empty() {
            self.line.push_str("\t\t<footContactDefinition>\n");
            for c in &h.foot_contacts {
                let _ = writeln!(
                    self.line,
                    "\t\t\t<contactDefinition label=\"{}\" index=\"{}\"/>",
                    escape(&c.label),
                    c.index
                );
            }
            self.line.push_str("\t\t</footContactDefinition>\n");
        }
        let _ = writeln!(
            self.line,
            "\t\t<frames segmentCount=\"{}\" sensorCount=\"{}\" jointCount=\"{}\">",
            h.segments.len(),
            h.sensors.len(),
            h.joints.len()
        );
        self.flush_line()
    }

    /// Writes one frame.
    ///
    /// # Errors
    /// [`MvnxError::FrameMismatch`] when a channel's value count disagrees with
    /// the header or a value is not finite (nothing is written then);
    /// [`MvnxError::Io`] when writing fails.
    pub fn write_frame(&mut self, frame: &Frame) -> Result<(), MvnxError> {
        for channel in frame.channels() {
            let values = frame.channel(channel).unwrap_or_default();
            if !self.header.count_ok(channel, values.len()) {
                let (expected, why) = self.header.expected_len(channel);
                return Err(MvnxError::FrameMismatch {
                    frame: frame.id(),
                    what: format!(
                        "<{}> has {} values, the header implies {expected} ({why})",
                        channel.element(),
                        values.len()
                    ),
                });
            }
            if let Some(bad) = values.iter().find(|v| !v.is_finite()) {
                return Err(MvnxError::FrameMismatch {
                    frame: frame.id(),
                    what: format!("<{}> holds the non-finite value {bad}", channel.element()),
                });
            }
        }
        if !frame.time_ms.is_finite() {
            return Err(MvnxError::FrameMismatch {
                frame: frame.id(),
                what: format!("time {} ms is not finite", frame.time_ms),
            });
        }
        self.line.push_str("\t\t\t<frame time=\"");
        self.number(frame.time_ms);
        self.line.push('"');
        if let Some(index) = frame.index {
            let _ = write!(self.line, " index=\"{index}\"");
        }
        if let Some(tc) = &frame.timecode {
            let _ = write!(self.line, " tc=\"{}\"", escape(tc));
        }
        if let Some(ms) = frame.ms_since_epoch {
            let _ = write!(self.line, " ms=\"{ms}\"");
        }
        let _ = writeln!(self.line, " type=\"{}\">", escape(frame.kind.as_str()));
        for channel in Channel::ALL {
            let Some(values) = frame.channel(channel) else {
                continue;
            };
            let name = channel.element();
            let _ = write!(self.line, "\t\t\t\t<{name}>");
            for (i, &v) in values.iter().enumerate() {
                if i > 0 {
                    self.line.push(' ');
                }
                self.number(v);
            }
            let _ = writeln!(self.line, "</{name}>");
        }
        for (name, text) in &frame.other {
            let _ = writeln!(self.line, "\t\t\t\t<{name}>{}</{name}>", escape(text));
        }
        self.line.push_str("\t\t\t</frame>\n");
        self.flush_line()?;
        self.frames_written += 1;
        Ok(())
    }

    /// Frames written so far.
    #[must_use]
    pub fn frames_written(&self) -> u64 {
        self.frames_written
    }

    /// Writes the closing tags (and `<securityCode>` when the header has one) and returns the sink.
    ///
    /// # Errors
    /// [`MvnxError::Io`] when writing or flushing fails.
    pub fn finish(mut self) -> Result<W, MvnxError> {
        self.line.push_str("\t\t</frames>\n\t</subject>\n");
        if let Some(code) = &self.header.security_code {
            let _ = writeln!(self.line, "\t<securityCode code=\"{}\"/>", escape(code));
        }
        self.line.push_str("</mvnx>\n");
        self.flush_line()?;
        self.out.flush().map_err(io_error)?;
        Ok(self.out)
    }
}
