//! The ergonomically optimal frame: where the dominant hand is when REBA is lowest.
//!
//! Spec `cobot-handover.md`, step 4: from the lowest-REBA frame take the
//! dominant hand's position; `h` is its vertical distance to the same side's
//! toe segment, `|z_hand − z_toe|`; `d` is its distance to the pelvis along
//! the anteroposterior axis, clamped to `[0.5, 0.8]` m (a safety bound).
//!
//! Two rules pick the frame ([`OptimalRule`]):
//! - [`OptimalRule::FirstMinimum`], the thesis's: the first frame with the
//!   lowest score. One noisy frame decides, and of a long stretch at the
//!   minimum it takes the first (often transitional) frame.
//! - [`OptimalRule::LongestRunCentre`]: the score trace is median-filtered
//!   over a short window (so spikes shorter than half the window vanish),
//!   then the longest run of consecutive frames at the lowest filtered score
//!   is found (the first one on ties) and the frame nearest its centre whose
//!   own score equals that minimum is taken.
//!
//! The search streams: it keeps the last window of frames and the frames at
//! the lowest filtered score seen so far (about 300 bytes each).

use std::collections::VecDeque;
use std::io::Read;
use std::path::Path;

use nalgebra::{Point3, Vector3};
use rula_core::reba::RebaScore;

use crate::MvnxError;
use crate::pass::{NoRows, PassSettings, RecordingPass};
use crate::reader::{Reader, ReaderSettings};
use crate::scoring::{FrameScore, FrameScorer, LegsSource, ScoringSettings};

/// The worker's dominant hand (a user input in the thesis).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(rename_all = "snake_case"))]
pub enum Handedness {
    /// Left-handed.
    Left,
    /// Right-handed.
    Right,
}

impl Handedness {
    /// "left" or "right".
    #[must_use]
    pub fn as_str(self) -> &'static str {
        match self {
            Self::Left => "left",
            Self::Right => "right",
        }
    }
}

/// How the optimal frame is chosen among the lowest-scoring ones.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(rename_all = "snake_case"))]
pub enum OptimalRule {
    /// The thesis's rule: the first frame with the lowest REBA score.
    FirstMinimum,
    /// The centre of the longest run at the lowest median-filtered score.
    LongestRunCentre {
        /// Median filter window in frames, odd, at least 1 (1: no filter).
        /// 5 frames (83 ms at 60 Hz) removes spikes of one or two frames.
        median_window_frames: usize,
    },
}

impl OptimalRule {
    /// A short name for tables: "first_minimum" or "longest_run_centre".
    #[must_use]
    pub fn as_str(self) -> &'static str {
        match self {
            Self::FirstMinimum => "first_minimum",
            Self::LongestRunCentre { .. } => "longest_run_centre",
        }
    }
}

/// Which horizontal direction `d` is measured along.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(rename_all = "snake_case"))]
pub enum AnteroposteriorAxis {
    /// The pelvis segment's forward (x) axis made horizontal, per frame
    /// (needs the `orientation` channel).
    PelvisHeading,
    /// The global x axis (MVN's x points where the subject faced at reset).
    GlobalX,
    /// The global y axis, as the thesis's code does (`hand_y − pelvis_y`).
    GlobalY,
}

/// Settings of the optimal-frame search.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct OptimalSettings {
    /// The worker's dominant hand.
    pub handedness: Handedness,
    /// How the frame is chosen.
    pub rule: OptimalRule,
    /// The axis of `d`.
    pub axis: AnteroposteriorAxis,
    /// Lower clamp of `d`, metres. The thesis: 0.5.
    pub d_min_m: f64,
    /// Upper clamp of `d`, metres. The thesis: 0.8.
    pub d_max_m: f64,
}

impl OptimalSettings {
    /// The recommended rule: [`OptimalRule::LongestRunCentre`] with a
    /// 5-frame median, `d` along the pelvis heading, clamped to [0.5, 0.8] m.
    #[must_use]
    pub fn new(handedness: Handedness) -> Self {
        Self {
            handedness,
            rule: OptimalRule::LongestRunCentre {
                median_window_frames: 5,
            },
            axis: AnteroposteriorAxis::PelvisHeading,
            d_min_m: 0.5,
            d_max_m: 0.8,
        }
    }

    /// The thesis's choices: first minimum, `d` along global y, clamped to [0.5, 0.8] m.
    #[must_use]
    pub fn thesis(handedness: Handedness) -> Self {
        Self {
            rule: OptimalRule::FirstMinimum,
            axis: AnteroposteriorAxis::GlobalY,
            ..Self::new(handedness)
        }
    }

    /// These settings with another rule.
    #[must_use]
    pub fn with_rule(self, rule: OptimalRule) -> Self {
        Self { rule, ..self }
    }

    /// Checks the clamp bounds and the window.
    ///
    /// # Errors
    /// [`MvnxError::InvalidSetting`] naming the field.
    pub fn validate(&self) -> Result<(), MvnxError> {
        if !(self.d_min_m.is_finite() && self.d_max_m.is_finite() && self.d_min_m <= self.d_max_m) {
            return Err(MvnxError::InvalidSetting {
                name: "d_min_m/d_max_m",
                value: format!("[{}, {}]", self.d_min_m, self.d_max_m),
                expected: "finite bounds with d_min_m <= d_max_m",
            });
        }
        if let OptimalRule::LongestRunCentre {
            median_window_frames: w,
        } = self.rule
            && (w == 0 || w % 2 == 0 || w > 10_001)
        {
            return Err(MvnxError::InvalidSetting {
                name: "median_window_frames",
                value: w.to_string(),
                expected: "an odd number of frames in [1, 10001]",
            });
        }
        Ok(())
    }
}

/// The optimal frame and the quantities the cobot needs.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize))]
pub struct OptimalFrame {
    /// The rule that chose it.
    pub rule: OptimalRule,
    /// The hand used.
    pub handedness: Handedness,
    /// The frame's `index`.
    pub frame_index: i64,
    /// Its position among all `<frame>` elements.
    pub ordinal: u64,
    /// Its time since the start, seconds.
    pub time_s: f64,
    /// Its REBA score (the minimum of the trace for [`OptimalRule::FirstMinimum`],
    /// the minimum of the filtered trace for [`OptimalRule::LongestRunCentre`]).
    pub reba: u8,
    /// Its full REBA breakdown.
    pub score: RebaScore,
    /// Whether its legs were measured.
    pub legs: LegsSource,
    /// Frames in the chosen run (1 for the first minimum).
    pub run_frames: usize,
    /// Time of the run's first frame, seconds.
    pub run_start_s: f64,
    /// Time of the run's last frame, seconds.
    pub run_end_s: f64,
    /// Frames searched.
    pub frames_searched: usize,
    /// Dominant hand position, metres, global frame.
    pub hand_m: Point3<f64>,
    /// Same side's toe position, metres.
    pub toe_m: Point3<f64>,
    /// Pelvis position, metres.
    pub pelvis_m: Point3<f64>,
    /// The unit axis `d` was measured along.
    pub axis: Vector3<f64>,
    /// `h = |z_hand − z_toe|`, metres.
    pub h_m: f64,
    /// Whether `h_m` rests on a tracked toe: false when the chosen frame's legs were not
    /// measured ([`LegsSource::assumed`]: an upper-body recording, whose pelvis MVN pins and
    /// whose legs it draws in a default pose, or a frame with all leg angles exactly zero).
    /// The toe is then not on the worker's floor and `h_m` is not the hand's height above it:
    /// measure `h` instead, or take it from the task.
    pub h_measured: bool,
    /// `d` before clamping, metres (negative: hand behind the pelvis).
    pub d_unclamped_m: f64,
    /// `d` clamped to `[d_min_m, d_max_m]`, metres.
    pub d_m: f64,
    /// Whether the clamp changed `d`.
    pub d_clamped: bool,
}

/// The streaming optimal-frame search: push every scored frame, then [`OptimalSearch::finish`].
#[derive(Debug, Clone)]
pub struct OptimalSearch {
    settings: OptimalSettings,
    half: usize,
    first_min: Option<FrameScore>,
    window: VecDeque<FrameScore>,
    /// Frames of the current contiguous segment pushed, and centres emitted.
    segment_len: usize,
    emitted: usize,
    best: u8,
    /// Frames whose filtered score equals `best`, with their raw score.
    candidates: Vec<FrameScore>,
    frames: usize,
    scratch: Vec<u8>,
}

impl OptimalSearch {
    /// A new search.
    ///
    /// # Errors
    /// [`MvnxError::InvalidSetting`] from [`OptimalSettings::validate`].
    pub fn new(settings: OptimalSettings) -> Result<Self, MvnxError> {
        settings.validate()?;
        let half = match settings.rule {
            OptimalRule::FirstMinimum => 0,
            OptimalRule::LongestRunCentre {
                median_window_frames,
            } => median_window_frames / 2,
        };
        Ok(Self {
            settings,
            half,
            first_min: None,
            window: VecDeque::with_capacity(2 * half + 1),
            segment_len: 0,
            emitted: 0,
            best: u8::MAX,
            candidates: Vec::new(),
            frames: 0,
            scratch: Vec::with_capacity(2 * half + 1),
        })
    }

    /// Adds the next scored frame (frames must come in recording order; a gap
    /// in ordinals, e.g. from a time window or an idle filter, ends a run).
    pub fn push(&mut self, frame: &FrameScore) {
        self.frames += 1;
        if self
            .first_min
            .is_none_or(|best| frame.reba.score < best.reba.score)
        {
            self.first_min = Some(*frame);
        }
        if self.settings.rule == OptimalRule::FirstMinimum {
            return;
        }
        if self
            .window
            .back()
            .is_some_and(|last| frame.ordinal != last.ordinal + 1)
        {
            self.flush_segment();
        }
        self.window.push_back(*frame);
        if self.window.len() > 2 * self.half + 1 {
            self.window.pop_front();
        }
        self.segment_len += 1;
        // The centre `emitted` has its full right half-window once segment_len > emitted + half.
        while self.emitted + self.half < self.segment_len {
            self.emit(self.emitted);
            self.emitted += 1;
        }
    }

    /// Emits the filtered score of segment position `j` (its window truncated at the segment's ends).
    fn emit(&mut self, j: usize) {
        let first_in_window = self.segment_len - self.window.len();
        let lo = j.saturating_sub(self.half).max(first_in_window);
        let hi = (j + self.half).min(self.segment_len - 1);
        self.scratch.clear();
        self.scratch
            .extend((lo..=hi).map(|k| self.window[k - first_in_window].reba.score));
        self.scratch.sort_unstable();
        let filtered = self.scratch[self.scratch.len() / 2];
        let record = self.window[j - first_in_window];
        if filtered < self.best {
            self.best = filtered;
            self.candidates.clear();
        }
        if filtered == self.best {
            self.candidates.push(record);
        }
    }

    fn flush_segment(&mut self) {
        while self.emitted < self.segment_len {
            self.emit(self.emitted);
            self.emitted += 1;
        }
        self.window.clear();
        self.segment_len = 0;
        self.emitted = 0;
    }

    /// Frames pushed so far.
    #[must_use]
    pub fn frames(&self) -> usize {
        self.frames
    }

    /// The optimal frame.
    ///
    /// # Errors
    /// [`MvnxError::NoFrames`] when nothing was pushed; [`MvnxError::Degenerate`]
    /// when `d` needs the pelvis heading and the chosen frame has none.
    pub fn finish(mut self) -> Result<OptimalFrame, MvnxError> {
        let Some(first) = self.first_min else {
            return Err(MvnxError::NoFrames {
                context: String::new(),
            });
        };
        let (chosen, run_frames, run_start_s, run_end_s, reba) = match self.settings.rule {
            OptimalRule::FirstMinimum => (first, 1, first.time_s, first.time_s, first.reba.score),
            OptimalRule::LongestRunCentre { .. } => {
                self.flush_segment();
                let (start, len) = longest_run(&self.candidates);
                let run = &self.candidates[start..start + len];
                let centre = (len - 1) / 2;
                // The frame nearest the centre whose own score is the filtered minimum.
                let pick = (0..len)
                    .filter(|&k| run[k].reba.score == self.best)
                    .min_by_key(|&k| k.abs_diff(centre))
                    .unwrap_or(centre);
                (
                    run[pick],
                    len,
                    run[0].time_s,
                    run[len - 1].time_s,
                    self.best,
                )
            }
        };
        let points = chosen.points;
        let (hand_m, toe_m) = match self.settings.handedness {
            Handedness::Right => (points.right_hand_m, points.right_toe_m),
            Handedness::Left => (points.left_hand_m, points.left_toe_m),
        };
        let axis = match self.settings.axis {
            AnteroposteriorAxis::GlobalX => Vector3::x(),
            AnteroposteriorAxis::GlobalY => Vector3::y(),
            AnteroposteriorAxis::PelvisHeading => {
                points.pelvis_forward.ok_or_else(|| MvnxError::Degenerate {
                    frame: chosen.frame_index,
                    what:
                        "no pelvis heading for d (the frame has no orientation; use a global axis)"
                            .to_owned(),
                })?
            }
        };
        let h_m = (hand_m.z - toe_m.z).abs();
        let d_unclamped_m = (hand_m - points.pelvis_m).dot(&axis);
        let d_m = d_unclamped_m.clamp(self.settings.d_min_m, self.settings.d_max_m);
        Ok(OptimalFrame {
            rule: self.settings.rule,
            handedness: self.settings.handedness,
            frame_index: chosen.frame_index,
            ordinal: chosen.ordinal,
            time_s: chosen.time_s,
            reba,
            score: chosen.reba,
            legs: chosen.legs,
            run_frames,
            run_start_s,
            run_end_s,
            frames_searched: self.frames,
            hand_m,
            toe_m,
            pelvis_m: points.pelvis_m,
            axis,
            h_m,
            h_measured: !chosen.legs.assumed(),
            d_unclamped_m,
            d_m,
            d_clamped: d_m != d_unclamped_m,
        })
    }
}

/// The first longest run of consecutive ordinals: (start, length).
fn longest_run(frames: &[FrameScore]) -> (usize, usize) {
    let mut best = (0, 0);
    let mut start = 0;
    for i in 0..frames.len() {
        if i > 0 && frames[i].ordinal != frames[i - 1].ordinal + 1 {
            start = i;
        }
        let len = i + 1 - start;
        if len > best.1 {
            best = (start, len);
        }
    }
    best
}

/// Scores every normal frame of an opened reader and searches the optimal frame: a
/// [`crate::pass`] over the whole recording without the idle filter.
///
/// Only normal frames are scored ([`crate::Frame::is_normal`]: special frames, also those MVN 4.x
/// numbers below zero, and frames of an unknown `type` are passed over). Frames with errors
/// of their own (a wrong count, an angle rula-core rejects, a pelvis orientation that is no
/// rotation, a missing channel) are skipped; a stream error (malformed or truncated XML) ends
/// the search with that error.
///
/// # Errors
/// Header lookups ([`FrameScorer::new`]), stream errors, settings, or
/// [`MvnxError::NoFrames`] (saying why: e.g. how many frames were skipped and the first
/// one's reason).
pub fn optimal_frame_from_reader<R: std::io::BufRead>(
    reader: &mut Reader<R>,
    scoring: &ScoringSettings,
    settings: &OptimalSettings,
) -> Result<OptimalFrame, MvnxError> {
    let settings = PassSettings::new(scoring.clone(), *settings);
    RecordingPass::run(reader, &settings, &mut NoRows)?.optimal_frame()
}

/// The optimal frame of a recording file (`.mvnx` or `.mvnx.gz`).
///
/// This is the one call the cobot pipeline needs: REBA over every normal
/// frame with `scoring`, then the frame, hand position, `h` and `d` by `settings`.
///
/// # Errors
/// As [`optimal_frame_from_reader`]; [`MvnxError::Open`] when the file cannot be read.
pub fn optimal_frame(
    path: &Path,
    scoring: &ScoringSettings,
    settings: &OptimalSettings,
) -> Result<OptimalFrame, MvnxError> {
    let scorer_channels = FrameScorer::channels_for(scoring);
    let mut reader = Reader::open_with(
        path,
        ReaderSettings {
            channels: scorer_channels,
            ..ReaderSettings::default()
        },
    )?;
    optimal_frame_from_reader(&mut reader, scoring, settings)
}

/// [`optimal_frame`] over any byte source, plain or gzip-compressed.
///
/// # Errors
/// As [`optimal_frame_from_reader`].
pub fn optimal_frame_from_read<T: Read + Send + 'static>(
    input: T,
    scoring: &ScoringSettings,
    settings: &OptimalSettings,
) -> Result<OptimalFrame, MvnxError> {
    let mut reader = Reader::from_read_with(
        input,
        ReaderSettings {
            channels: FrameScorer::channels_for(scoring),
            ..ReaderSettings::default()
        },
    )?;
    optimal_frame_from_reader(&mut reader, scoring, settings)
}
