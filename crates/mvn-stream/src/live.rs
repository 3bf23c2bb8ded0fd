//! Live REBA: the recordings' scorer over streamed frames, a sliding-window summary and a live
//! optimal frame (h, d) by the same rule as `mvnx optimal`.

use std::collections::VecDeque;

use mvnx::rula_core::reba::RebaRisk;
use mvnx::summary::RISK_BANDS;
use mvnx::{
    Configuration, Frame, FrameScore, FrameScorer, OptimalFrame, OptimalSearch, OptimalSettings,
    ScoringSettings,
};

use crate::StreamError;
use crate::sample::live_header;

/// Longest window, seconds.
pub const MAX_WINDOW_S: f64 = 3600.0;
/// Most frames a window holds (the oldest go first): 10 minutes at 240 Hz.
pub const MAX_WINDOW_FRAMES: usize = 144_000;

/// What live scoring needs.
#[derive(Debug, Clone, PartialEq)]
pub struct LiveSettings {
    /// Profile, task and trunk rule: the same as for recordings.
    pub scoring: ScoringSettings,
    /// The optimal-frame rule, hand, axis and clamp.
    pub optimal: OptimalSettings,
    /// Whether the suit tracks the legs (the stream does not say).
    pub configuration: Configuration,
    /// The summary's window, seconds, in (0, [`MAX_WINDOW_S`]].
    pub summary_window_s: f64,
    /// The optimal frame's window, seconds, in (0, [`MAX_WINDOW_S`]].
    pub optimal_window_s: f64,
}

impl LiveSettings {
    /// Checks the windows and the optimal settings.
    ///
    /// # Errors
    /// [`StreamError::InvalidSetting`] naming the window; the optimal settings' own errors.
    pub fn validate(&self) -> Result<(), StreamError> {
        for (field, v) in [
            ("summary_window_s", self.summary_window_s),
            ("optimal_window_s", self.optimal_window_s),
        ] {
            if !(v > 0.0 && v <= MAX_WINDOW_S) {
                return Err(StreamError::InvalidSetting {
                    field,
                    value: v.to_string(),
                    allowed: "(0, 3600] s",
                });
            }
        }
        self.optimal.validate()?;
        Ok(())
    }
}

/// The sliding-window summary.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WindowSummary {
    /// Frames in the window.
    pub frames: usize,
    /// From the first to the last frame, seconds.
    pub span_s: f64,
    /// Share of frames per risk band, in [`RISK_BANDS`] order.
    pub band_share: [f64; 5],
    /// The latest frame's REBA score.
    pub current: u8,
    /// The latest frame's risk.
    pub current_risk: RebaRisk,
    /// The highest score in the window.
    pub worst: u8,
    /// The time of the (latest) frame with the highest score, seconds.
    pub worst_time_s: f64,
    /// Mean score.
    pub mean: f64,
}

/// Scores streamed frames of one character.
#[derive(Debug)]
pub struct LiveReba {
    settings: LiveSettings,
    scorer: FrameScorer,
    summary: VecDeque<FrameScore>,
    counts: [usize; 16],
    optimal: VecDeque<FrameScore>,
    rejected: u64,
}

fn evict(window: &mut VecDeque<FrameScore>, latest_s: f64, span_s: f64) -> Vec<FrameScore> {
    let mut gone = Vec::new();
    while let Some(front) = window.front() {
        // A time code running backwards (a new recording) empties the window too.
        let old = latest_s - front.time_s > span_s || front.time_s > latest_s;
        if !(old || window.len() > MAX_WINDOW_FRAMES) {
            break;
        }
        if let Some(f) = window.pop_front() {
            gone.push(f);
        }
    }
    gone
}

impl LiveReba {
    /// A live scorer on the standard stream layout.
    ///
    /// # Errors
    /// [`LiveSettings::validate`]'s.
    pub fn new(settings: LiveSettings) -> Result<Self, StreamError> {
        settings.validate()?;
        let scorer = FrameScorer::new(
            &live_header(settings.configuration.clone()),
            settings.scoring.clone(),
        )?;
        Ok(Self {
            settings,
            scorer,
            summary: VecDeque::new(),
            counts: [0; 16],
            optimal: VecDeque::new(),
            rejected: 0,
        })
    }

    /// The settings in use.
    #[must_use]
    pub fn settings(&self) -> &LiveSettings {
        &self.settings
    }

    /// Frames the scorer rejected (an angle out of range, a degenerate trunk).
    #[must_use]
    pub fn rejected(&self) -> u64 {
        self.rejected
    }

    /// Scores one frame and slides the windows.
    ///
    /// # Errors
    /// The scorer's ([`StreamError::Mvnx`]); the frame is counted and left out of the windows.
    pub fn push(&mut self, frame: &Frame) -> Result<FrameScore, StreamError> {
        let score = match self.scorer.score(frame) {
            Ok(s) => s,
            Err(e) => {
                self.rejected += 1;
                return Err(e.into());
            }
        };
        self.summary.push_back(score);
        self.counts[usize::from(score.reba.score.min(15))] += 1;
        for f in evict(
            &mut self.summary,
            score.time_s,
            self.settings.summary_window_s,
        ) {
            self.counts[usize::from(f.reba.score.min(15))] -= 1;
        }
        self.optimal.push_back(score);
        evict(
            &mut self.optimal,
            score.time_s,
            self.settings.optimal_window_s,
        );
        Ok(score)
    }

    /// The summary of the window, `None` before the first frame.
    #[must_use]
    pub fn summary(&self) -> Option<WindowSummary> {
        let last = self.summary.back()?;
        let frames = self.summary.len();
        let mut band_share = [0.0; 5];
        let mut total = 0usize;
        for (score, &n) in self.counts.iter().enumerate() {
            total += score * n;
            if n == 0 {
                continue;
            }
            let risk = RebaRisk::of(u8::try_from(score).unwrap_or(15));
            if let Some(b) = RISK_BANDS.iter().position(|r| *r == risk) {
                band_share[b] += n as f64 / frames as f64;
            }
        }
        let worst = self
            .summary
            .iter()
            .max_by_key(|f| f.reba.score)
            .unwrap_or(last);
        Some(WindowSummary {
            frames,
            span_s: last.time_s - self.summary.front().map_or(last.time_s, |f| f.time_s),
            band_share,
            current: last.reba.score,
            current_risk: last.reba.risk,
            worst: worst.reba.score,
            worst_time_s: worst.time_s,
            mean: total as f64 / frames as f64,
        })
    }

    /// The optimal frame of the optimal window, by the settings' rule.
    ///
    /// # Errors
    /// [`mvnx::MvnxError::NoFrames`] before the first frame; the search's own errors.
    pub fn optimal(&self) -> Result<OptimalFrame, StreamError> {
        let mut search = OptimalSearch::new(self.settings.optimal)?;
        for f in &self.optimal {
            search.push(f);
        }
        Ok(search.finish()?)
    }
}
