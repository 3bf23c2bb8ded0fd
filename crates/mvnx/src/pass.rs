//! The recording pass: one walk over a recording that scores, filters, summarises and finds
//! the optimal frame, the same for every caller (`mvnx score`, `mvnx optimal`, `handover`, the
//! Python package).
//!
//! For every `<frame>` the pass:
//! 1. counts special frames (calibration poses, negative indices) and frames of an unknown
//!    `type`, and scores only normal ones ([`Frame::is_normal`]);
//! 2. keeps the normal frames inside the [`TimeWindow`] (seconds since the recording's start,
//!    both ends included);
//! 3. scores them with [`FrameScorer`]; a frame with an error of its own (a wrong value count,
//!    a bad number, an angle rula-core rejects, a pelvis orientation that is no rotation, a
//!    missing channel) is skipped and counted, its reason kept for the first
//!    [`FIRST_ERRORS_KEPT`] of them;
//! 4. drops idle standing ([`IdleFilter`], when [`PassSettings::idle`] is set);
//! 5. hands every frame it keeps to the [`PassObserver`] (the per-frame rows:
//!    [`crate::frames_csv`]), to the [`SummaryBuilder`] and to the [`OptimalSearch`].
//!
//! [`PassReport`] holds the counts, the [`Summary`] and the [`OptimalFrame`].
//! A stream error (malformed or truncated XML) ends the pass with that error, or, with
//! [`StreamErrors::KeepFramesRead`], ends it there keeping what was read.
//!
//! ```
//! use mvnx::idle::IdleSettings;
//! use mvnx::pass::{PassSettings, RecordingPass, TimeWindow};
//! use mvnx::rula_core::reba::profile::TaskInputs;
//! use mvnx::synthetic::{self, SyntheticPose};
//! use mvnx::{Configuration, Handedness, Reader, ScoringSettings, Writer, WriterSettings};
//!
//! // Ten frames at 10 Hz; the trunk is upright in frames 5 to 9 only.
//! let header = synthetic::header(Configuration::FullBody, 10.0, 4);
//! let mut writer = Writer::new(Vec::new(), &header, WriterSettings::default())?;
//! for i in 0..10u32 {
//!     let mut pose = SyntheticPose::default();
//!     pose.measured.trunk_flexion_deg = if i < 5 { 40.0 } else { 0.0 };
//!     writer.write_frame(&synthetic::frame(&header, &pose, u64::from(i), f64::from(i) * 100.0))?;
//! }
//! let bytes = writer.finish()?;
//!
//! let mut settings = PassSettings::new(
//!     ScoringSettings::standard(TaskInputs::default()),
//!     mvnx::OptimalSettings::thesis(Handedness::Right),
//! );
//! // Only the first 0.5 s: the upright frames are outside the window.
//! settings.window = TimeWindow::new(None, Some(0.45))?;
//! settings.idle = Some(IdleSettings::default());
//! let mut reader = Reader::new(bytes.as_slice())?;
//! let mut rows = 0;
//! let report = RecordingPass::run(&mut reader, &settings, &mut |_: &mvnx::FrameScore| {
//!     rows += 1;
//!     Ok(())
//! })?;
//! assert_eq!((report.frames_read, report.frames_in_window, rows), (10, 5, 5));
//! let best = report.optimal.expect("five frames kept");
//! assert!(best.time_s <= 0.45);
//! assert_eq!(best.score.trunk.base, 3); // (20°, 60°] flexion: the upright frames were not searched
//! # Ok::<(), mvnx::MvnxError>(())
//! ```

use std::io::BufRead;
use std::path::Path;

use crate::idle::{IdleFilter, IdleSettings};
use crate::optimal::{OptimalFrame, OptimalSearch, OptimalSettings};
use crate::reader::{Reader, ReaderSettings};
use crate::scoring::{FrameScore, FrameScorer, ScoringSettings};
use crate::summary::{Summary, SummaryBuilder};
use crate::{Frame, Header, MvnxError};

/// How many frames' errors a [`PassReport`] keeps the text of (all are counted).
pub const FIRST_ERRORS_KEPT: usize = 10;

/// The frames that count, by time since the recording's start, both ends included.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
#[cfg_attr(feature = "serde", derive(serde::Serialize))]
pub struct TimeWindow {
    from_s: Option<f64>,
    to_s: Option<f64>,
}

impl TimeWindow {
    /// The whole recording.
    pub const WHOLE: Self = Self {
        from_s: None,
        to_s: None,
    };

    /// Frames from `from_s` (none: the start) to `to_s` (none: the end), seconds.
    ///
    /// # Errors
    /// [`MvnxError::InvalidSetting`] for a NaN bound or `from_s > to_s`.
    pub fn new(from_s: Option<f64>, to_s: Option<f64>) -> Result<Self, MvnxError> {
        let (from, to) = (
            from_s.unwrap_or(f64::NEG_INFINITY),
            to_s.unwrap_or(f64::INFINITY),
        );
        if from.is_nan() || to.is_nan() || from > to {
            return Err(MvnxError::InvalidSetting {
                name: "from_s/to_s",
                value: format!("[{from}, {to}]"),
                expected: "a time window with from_s <= to_s, seconds",
            });
        }
        Ok(Self { from_s, to_s })
    }

    /// The first time that counts, seconds (none: the start).
    #[must_use]
    pub fn from_s(&self) -> Option<f64> {
        self.from_s
    }

    /// The last time that counts, seconds (none: the end).
    #[must_use]
    pub fn to_s(&self) -> Option<f64> {
        self.to_s
    }

    /// Whether a frame at `time_s` counts.
    #[must_use]
    pub fn contains(&self, time_s: f64) -> bool {
        self.from_s.is_none_or(|f| time_s >= f) && self.to_s.is_none_or(|t| time_s <= t)
    }
}

/// What a stream error (malformed or truncated XML) does to the pass.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum StreamErrors {
    /// The pass fails with the error.
    #[default]
    Fail,
    /// The pass ends there and reports on the frames read before it
    /// ([`PassReport::truncated`]).
    KeepFramesRead,
}

/// What a recording pass does.
#[derive(Debug, Clone, PartialEq)]
pub struct PassSettings {
    /// Profile and task inputs.
    pub scoring: ScoringSettings,
    /// The optimal-frame rule, hand, axis and `d` clamp.
    pub optimal: OptimalSettings,
    /// The frames that count. Default: the whole recording.
    pub window: TimeWindow,
    /// The idle-standing filter, or none to keep every scored frame. Default: none;
    /// [`IdleSettings::default`] holds the filter's defaults.
    pub idle: Option<IdleSettings>,
    /// What a stream error does. Default: [`StreamErrors::Fail`].
    pub stream_errors: StreamErrors,
}

impl PassSettings {
    /// A pass over the whole recording without the idle filter, failing on stream errors.
    #[must_use]
    pub fn new(scoring: ScoringSettings, optimal: OptimalSettings) -> Self {
        Self {
            scoring,
            optimal,
            window: TimeWindow::WHOLE,
            idle: None,
            stream_errors: StreamErrors::Fail,
        }
    }

    /// The reader settings the pass needs: the channels scoring reads.
    #[must_use]
    pub fn reader_settings(&self) -> ReaderSettings {
        ReaderSettings {
            channels: FrameScorer::channels_for(&self.scoring),
            ..ReaderSettings::default()
        }
    }

    /// Checks the optimal and idle settings (the window is checked when it is made).
    ///
    /// # Errors
    /// [`MvnxError::InvalidSetting`] naming the field.
    pub fn validate(&self) -> Result<(), MvnxError> {
        self.optimal.validate()?;
        if let Some(idle) = &self.idle {
            idle.validate()?;
        }
        Ok(())
    }
}

/// Where a pass's kept frames go, in recording order: the per-frame rows, a figure's trace.
///
/// Any `FnMut(&FrameScore) -> std::io::Result<()>` is one.
pub trait PassObserver {
    /// A frame the pass keeps (normal, in the window, scored, not idle). An error ends the
    /// pass with [`MvnxError::Rows`].
    ///
    /// # Errors
    /// The observer's own (a write that failed).
    fn kept(&mut self, score: &FrameScore) -> std::io::Result<()>;

    /// Every `<frame>` element read, before anything else is done with it (for progress).
    fn read(&mut self, _frame: &Frame) {}
}

impl<F: FnMut(&FrameScore) -> std::io::Result<()>> PassObserver for F {
    fn kept(&mut self, score: &FrameScore) -> std::io::Result<()> {
        self(score)
    }
}

/// Why a pass kept no frame, from its counts ([`PassReport::nothing_kept`]).
#[derive(Debug, Clone, PartialEq)]
pub enum NothingKept {
    /// The recording has no normal frame.
    NoNormalFrame {
        /// Frames of an unknown `type` (not scored).
        unknown_type_frames: u64,
    },
    /// No normal frame lies in the window.
    NoneInWindow {
        /// Normal frames read.
        frames_read: u64,
        /// Their first and last time, seconds.
        span_s: (f64, f64),
    },
    /// Every frame in the window was skipped.
    NoneScored {
        /// Frames in the window.
        frames_in_window: u64,
        /// Frames skipped.
        skipped: u64,
        /// The first one's reason.
        first: String,
    },
    /// Every scored frame was idle standing.
    AllIdle {
        /// Frames scored (and dropped).
        frames_scored: u64,
    },
}

impl std::fmt::Display for NothingKept {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Self::NoNormalFrame {
                unknown_type_frames: 0,
            } => write!(f, "the recording has no normal frame"),
            Self::NoNormalFrame {
                unknown_type_frames,
            } => write!(
                f,
                "the recording has no normal frame ({unknown_type_frames} frames of an unknown type were not scored)"
            ),
            Self::NoneInWindow {
                frames_read,
                span_s: (first, last),
            } => write!(
                f,
                "no normal frame lies in the time window (the {frames_read} normal frames span {first:.3}..={last:.3} s)"
            ),
            Self::NoneScored { skipped, first, .. } => {
                write!(f, "{skipped} frames were skipped, the first: {first}")
            }
            Self::AllIdle { frames_scored } => write!(
                f,
                "all {frames_scored} scored frames were dropped as idle standing"
            ),
        }
    }
}

/// What a recording pass found.
#[derive(Debug, Clone, PartialEq, Default)]
#[cfg_attr(feature = "serde", derive(serde::Serialize))]
pub struct PassReport {
    /// Normal frames read (`type="normal"`, no negative index).
    pub frames_read: u64,
    /// Special frames (calibration poses, or a negative index), never scored.
    pub special_frames: u64,
    /// Frames of a `type` nobody knows (no negative index), not scored.
    pub unknown_type_frames: u64,
    /// The first of those: its index, type and place.
    pub first_unknown_type: Option<String>,
    /// Normal frames scored (in the window, without an error).
    pub frames_scored: u64,
    /// Normal frames in the window.
    pub frames_in_window: u64,
    /// Scored frames the idle filter dropped.
    pub idle_frames_dropped: u64,
    /// Frames skipped for an error of their own.
    pub frames_with_errors: u64,
    /// The first [`FIRST_ERRORS_KEPT`] of their reasons.
    pub first_errors: Vec<String>,
    /// The stream error that ended the pass early ([`StreamErrors::KeepFramesRead`]).
    pub truncated: Option<String>,
    /// Whether the recording's legs are assumed (an upper-body configuration).
    pub legs_assumed: bool,
    /// Statistics of the frames kept; none when none was kept (no mean of nothing).
    pub summary: Option<Summary>,
    /// The optimal frame of the frames kept; none when none was kept.
    pub optimal: Option<OptimalFrame>,
    /// Normal frames' first and last time, seconds (for a window that missed them all).
    #[cfg_attr(feature = "serde", serde(skip))]
    pub span_s: Option<(f64, f64)>,
}

impl PassReport {
    /// Why no frame was kept, or none when some were.
    #[must_use]
    pub fn nothing_kept(&self) -> Option<NothingKept> {
        if self.summary.is_some() {
            return None;
        }
        Some(if self.frames_read == 0 {
            NothingKept::NoNormalFrame {
                unknown_type_frames: self.unknown_type_frames,
            }
        } else if self.frames_in_window == 0 {
            NothingKept::NoneInWindow {
                frames_read: self.frames_read,
                span_s: self.span_s.unwrap_or_default(),
            }
        } else if self.frames_scored == 0 {
            NothingKept::NoneScored {
                frames_in_window: self.frames_in_window,
                skipped: self.frames_with_errors,
                first: self.first_errors.first().cloned().unwrap_or_default(),
            }
        } else {
            NothingKept::AllIdle {
                frames_scored: self.frames_scored,
            }
        })
    }

    /// The optimal frame, or [`MvnxError::NoFrames`] saying why there is none.
    ///
    /// # Errors
    /// [`MvnxError::NoFrames`] with [`PassReport::nothing_kept`]'s reason.
    pub fn optimal_frame(&self) -> Result<OptimalFrame, MvnxError> {
        match (self.optimal, self.nothing_kept()) {
            (Some(optimal), _) => Ok(optimal),
            (None, why) => Err(MvnxError::NoFrames {
                context: why.map_or_else(String::new, |why| format!(": {why}")),
            }),
        }
    }
}

/// A recording pass in progress: [`RecordingPass::advance`] through the frames, then
/// [`RecordingPass::finish`]; [`RecordingPass::run`] does both.
#[derive(Debug)]
pub struct RecordingPass {
    window: TimeWindow,
    stream_errors: StreamErrors,
    scorer: FrameScorer,
    idle: Option<IdleFilter>,
    summary: SummaryBuilder,
    search: OptimalSearch,
    frame: Frame,
    report: PassReport,
    /// The observer's first failure: the pass stops there.
    row_error: Option<(i64, std::io::Error)>,
    ended: bool,
}

impl RecordingPass {
    /// A pass over the frames of a recording with this header.
    ///
    /// # Errors
    /// [`FrameScorer::new`]'s header look-ups; invalid optimal or idle settings.
    pub fn new(header: &Header, settings: &PassSettings) -> Result<Self, MvnxError> {
        settings.validate()?;
        Ok(Self {
            window: settings.window,
            stream_errors: settings.stream_errors,
            scorer: FrameScorer::new(header, settings.scoring.clone())?,
            idle: settings.idle.map(IdleFilter::new).transpose()?,
            summary: SummaryBuilder::new(),
            search: OptimalSearch::new(settings.optimal)?,
            frame: Frame::default(),
            report: PassReport {
                legs_assumed: !header.subject.configuration.legs_measured(),
                ..PassReport::default()
            },
            row_error: None,
            ended: false,
        })
    }

    /// Reads `reader` (opened with [`PassSettings::reader_settings`] or more channels) to its
    /// end and reports.
    ///
    /// # Errors
    /// As [`RecordingPass::new`], [`RecordingPass::advance`] and [`RecordingPass::finish`].
    pub fn run<R: BufRead>(
        reader: &mut Reader<R>,
        settings: &PassSettings,
        observer: &mut impl PassObserver,
    ) -> Result<PassReport, MvnxError> {
        let mut pass = Self::new(reader.header(), settings)?;
        while pass.advance(reader, usize::MAX, observer)? > 0 {}
        pass.finish(observer)
    }

    /// Reads on until `max_scored` more frames were scored or the recording ends; returns how
    /// many were scored (0: the end). Kept frames go to `observer` (the idle filter may hold
    /// some back until later).
    ///
    /// # Errors
    /// A stream error under [`StreamErrors::Fail`]; [`MvnxError::Rows`] when the observer fails.
    pub fn advance<R: BufRead>(
        &mut self,
        reader: &mut Reader<R>,
        max_scored: usize,
        observer: &mut impl PassObserver,
    ) -> Result<usize, MvnxError> {
        let mut scored = 0;
        while scored < max_scored && !self.ended {
            // A frame-local error spoils the frame's arrays, not its attributes: the frame
            // still counts where it belongs (normal, in the window) before it is skipped.
            let read_error = match reader.read_frame(&mut self.frame) {
                Ok(true) => None,
                Ok(false) => {
                    self.ended = true;
                    break;
                }
                Err(e) if e.is_frame_local() => Some(e),
                Err(e) => {
                    self.ended = true;
                    match self.stream_errors {
                        StreamErrors::KeepFramesRead => {
                            self.report.truncated = Some(e.to_string());
                            break;
                        }
                        StreamErrors::Fail => return Err(e),
                    }
                }
            };
            observer.read(&self.frame);
            if let Some(score) = self.step(read_error.as_ref()) {
                scored += 1;
                self.keep(score, observer);
            }
            self.check_rows()?;
        }
        Ok(scored)
    }

    /// Counts the frame just read; its score when it is normal, in the window and scorable.
    fn step(&mut self, read_error: Option<&MvnxError>) -> Option<FrameScore> {
        let frame = &self.frame;
        let report = &mut self.report;
        if !frame.is_normal() {
            if let Some(e) = read_error {
                Self::skip(report, e);
            } else if frame.is_special() {
                report.special_frames += 1;
            } else {
                report.unknown_type_frames += 1;
                report.first_unknown_type.get_or_insert_with(|| {
                    format!(
                        "frame {} at {}: type {:?}",
                        frame.id(),
                        frame.location,
                        frame.kind.as_str()
                    )
                });
            }
            return None;
        }
        report.frames_read += 1;
        let t = frame.time_s();
        report.span_s = Some(report.span_s.map_or((t, t), |(a, b)| (a.min(t), b.max(t))));
        if !self.window.contains(t) {
            return None;
        }
        report.frames_in_window += 1;
        if let Some(e) = read_error {
            Self::skip(report, e);
            return None;
        }
        match self.scorer.score(frame) {
            Ok(s) => {
                report.frames_scored += 1;
                Some(s)
            }
            Err(e) => {
                Self::skip(report, &e);
                None
            }
        }
    }

    fn skip(report: &mut PassReport, e: &MvnxError) {
        report.frames_with_errors += 1;
        if report.first_errors.len() < FIRST_ERRORS_KEPT {
            report.first_errors.push(e.to_string());
        }
    }

    /// Passes a scored frame through the idle filter to the summary, search and observer.
    fn keep(&mut self, score: FrameScore, observer: &mut impl PassObserver) {
        let mut kept = Kept {
            summary: &mut self.summary,
            search: &mut self.search,
            row_error: &mut self.row_error,
            observer,
        };
        match self.idle.as_mut() {
            Some(filter) => filter.push(score, &mut |s| kept.push(s)),
            None => kept.push(score),
        }
    }

    fn check_rows(&mut self) -> Result<(), MvnxError> {
        match self.row_error.take() {
            Some((frame, cause)) => {
                self.ended = true;
                Err(MvnxError::Rows { frame, cause })
            }
            None => Ok(()),
        }
    }

    /// The counts so far.
    #[must_use]
    pub fn report(&self) -> &PassReport {
        &self.report
    }

    /// Ends the pass: the frames the idle filter still holds go to `observer`, then the
    /// summary and the optimal frame.
    ///
    /// # Errors
    /// [`MvnxError::Rows`] when the observer fails; the optimal search's own
    /// ([`OptimalSearch::finish`]: no pelvis heading where `d` needs one).
    pub fn finish(mut self, observer: &mut impl PassObserver) -> Result<PassReport, MvnxError> {
        if let Some(mut filter) = self.idle.take() {
            let mut kept = Kept {
                summary: &mut self.summary,
                search: &mut self.search,
                row_error: &mut self.row_error,
                observer,
            };
            filter.finish(&mut |s| kept.push(s));
            self.report.idle_frames_dropped = filter.idle_frames();
        }
        self.check_rows()?;
        let mut report = self.report;
        report.summary = self.summary.summary();
        report.optimal = if self.search.frames() > 0 {
            Some(self.search.finish()?)
        } else {
            None
        };
        Ok(report)
    }
}

/// Where a kept frame goes: the summary, the optimal search and the observer.
struct Kept<'a, O> {
    summary: &'a mut SummaryBuilder,
    search: &'a mut OptimalSearch,
    row_error: &'a mut Option<(i64, std::io::Error)>,
    observer: &'a mut O,
}

impl<O: PassObserver> Kept<'_, O> {
    fn push(&mut self, s: FrameScore) {
        self.summary.push(&s);
        self.search.push(&s);
        if self.row_error.is_none()
            && let Err(e) = self.observer.kept(&s)
        {
            *self.row_error = Some((s.frame_index, e));
        }
    }
}

/// [`RecordingPass::run`] over a recording file (`.mvnx` or `.mvnx.gz`).
///
/// # Errors
/// [`MvnxError::Open`] when the file cannot be read; as [`RecordingPass::run`].
pub fn run_file(
    path: &Path,
    settings: &PassSettings,
    observer: &mut impl PassObserver,
) -> Result<PassReport, MvnxError> {
    let mut reader = Reader::open_with(path, settings.reader_settings())?;
    RecordingPass::run(&mut reader, settings, observer)
}

/// A [`PassObserver`] that keeps nothing (a pass for its report alone).
#[derive(Debug, Clone, Copy, Default)]
pub struct NoRows;

impl PassObserver for NoRows {
    fn kept(&mut self, _score: &FrameScore) -> std::io::Result<()> {
        Ok(())
    }
}
