//! Summaries of a REBA trace: mean, median, maximum, time share per risk band, per side.

use rula_core::reba::{RebaRisk, RebaScore, WorseSide};
use rula_core::tables::reba_table_c;

use crate::scoring::FrameScore;

/// The risk bands in order, for tables.
pub const RISK_BANDS: [RebaRisk; 5] = [
    RebaRisk::Negligible,
    RebaRisk::Low,
    RebaRisk::Medium,
    RebaRisk::High,
    RebaRisk::VeryHigh,
];

/// A short lowercase name of a risk band.
#[must_use]
pub fn risk_name(risk: RebaRisk) -> &'static str {
    match risk {
        RebaRisk::Negligible => "negligible",
        RebaRisk::Low => "low",
        RebaRisk::Medium => "medium",
        RebaRisk::High => "high",
        RebaRisk::VeryHigh => "very_high",
    }
}

fn band_index(risk: RebaRisk) -> usize {
    RISK_BANDS.iter().position(|r| *r == risk).unwrap_or(4)
}

/// Statistics of a score series (scores 1..=15).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
#[cfg_attr(feature = "serde", derive(serde::Serialize))]
pub struct ScoreStats {
    /// Frames counted.
    pub frames: u64,
    /// Mean score.
    pub mean: f64,
    /// Median score (the lower median for an even count).
    pub median: u8,
    /// Highest score.
    pub max: u8,
    /// Lowest score.
    pub min: u8,
    /// Fraction of frames in each risk band, in [`RISK_BANDS`] order.
    pub band_share: [f64; 5],
}

/// A streaming accumulator of scores: a histogram, so memory is constant.
#[derive(Debug, Clone, Copy, Default)]
struct Histogram {
    counts: [u64; 16],
}

impl Histogram {
    fn push(&mut self, score: u8) {
        self.counts[usize::from(score.min(15))] += 1;
    }

    /// The statistics, or `None` for no frame: a mean of nothing is not 0.
    fn stats(&self) -> Option<ScoreStats> {
        let frames: u64 = self.counts.iter().sum();
        if frames == 0 {
            return None;
        }
        let mut weighted = 0u64;
        let mut band = [0u64; 5];
        for (score, &n) in self.counts.iter().enumerate() {
            let s = u8::try_from(score).unwrap_or(15);
            weighted += u64::from(s) * n;
            band[band_index(RebaRisk::of(s))] += n;
        }
        let median_rank = (frames - 1) / 2;
        let mut seen = 0;
        let mut median = 0;
        for (score, &n) in self.counts.iter().enumerate() {
            if seen + n > median_rank {
                median = u8::try_from(score).unwrap_or(15);
                break;
            }
            seen += n;
        }
        let present = |score: &usize| self.counts[*score] > 0;
        let max = (0..16).rev().find(present).unwrap_or(0);
        let min = (0..16).find(present).unwrap_or(0);
        #[allow(
            clippy::cast_precision_loss,
            reason = "frame counts are far below 2^52"
        )]
        let share = band.map(|b| b as f64 / frames as f64);
        #[allow(
            clippy::cast_precision_loss,
            reason = "frame counts are far below 2^52"
        )]
        let mean = weighted as f64 / frames as f64;
        Some(ScoreStats {
            frames,
            mean,
            median,
            max: u8::try_from(max).unwrap_or(15),
            min: u8::try_from(min).unwrap_or(15),
            band_share: share,
        })
    }
}

/// The REBA a side would get alone: Table C of score A and that side's score B, plus activity.
#[must_use]
pub fn side_score(reba: &RebaScore, side: WorseSide) -> u8 {
    let arm = match side {
        WorseSide::Left => &reba.left,
        WorseSide::Right | WorseSide::Equal => &reba.right,
    };
    let c = reba_table_c(reba.score_a.clamp(1, 12), arm.score_b.clamp(1, 12)).unwrap_or(12);
    c + reba.activity
}

/// The summary of a scored recording.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
#[cfg_attr(feature = "serde", derive(serde::Serialize))]
pub struct Summary {
    /// The reported REBA (worse side).
    pub reba: ScoreStats,
    /// The REBA with the left arm's group B.
    pub left: ScoreStats,
    /// The REBA with the right arm's group B.
    pub right: ScoreStats,
    /// Frames where the left arm was the worse side.
    pub left_worse_frames: u64,
    /// Frames where the right arm was the worse side.
    pub right_worse_frames: u64,
    /// Frames where both sides scored the same.
    pub equal_frames: u64,
    /// Frames whose legs score was assumed (upper-body recording or zero leg angles).
    pub legs_assumed_frames: u64,
    /// Time of the first frame counted, seconds.
    pub start_s: f64,
    /// Time of the last frame counted, seconds.
    pub end_s: f64,
}

/// Accumulates a [`Summary`] frame by frame in constant memory.
#[derive(Debug, Clone, Default)]
pub struct SummaryBuilder {
    reba: Histogram,
    left: Histogram,
    right: Histogram,
    summary: Summary,
    any: bool,
}

impl SummaryBuilder {
    /// An empty summary.
    #[must_use]
    pub fn new() -> Self {
        Self::default()
    }

    /// Counts one frame.
    pub fn push(&mut self, frame: &FrameScore) {
        let r = &frame.reba;
        self.reba.push(r.score);
        self.left.push(side_score(r, WorseSide::Left));
        self.right.push(side_score(r, WorseSide::Right));
        match r.worse_side {
            WorseSide::Left => self.summary.left_worse_frames += 1,
            WorseSide::Right => self.summary.right_worse_frames += 1,
            WorseSide::Equal => self.summary.equal_frames += 1,
        }
        if frame.legs.assumed() {
            self.summary.legs_assumed_frames += 1;
        }
        if !self.any {
            self.summary.start_s = frame.time_s;
            self.any = true;
        }
        self.summary.end_s = frame.time_s;
    }

    /// Frames counted so far.
    #[must_use]
    pub fn frames(&self) -> u64 {
        self.reba.counts.iter().sum()
    }

    /// The summary so far, or `None` when no frame was counted: there are no statistics of
    /// nothing (not a mean, median, maximum and minimum of 0, which REBA's 1..=15 never takes).
    #[must_use]
    pub fn summary(&self) -> Option<Summary> {
        Some(Summary {
            reba: self.reba.stats()?,
            left: self.left.stats()?,
            right: self.right.stats()?,
            ..self.summary
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn histogram_statistics_match_a_direct_computation() {
        let scores = [1u8, 3, 3, 4, 7, 8, 11, 2, 2, 5];
        let mut h = Histogram::default();
        for &s in &scores {
            h.push(s);
        }
        let stats = h.stats().unwrap();
        let mut sorted = scores.to_vec();
        sorted.sort_unstable();
        assert_eq!(stats.median, sorted[(sorted.len() - 1) / 2]);
        let mean = scores.iter().map(|&s| f64::from(s)).sum::<f64>() / 10.0;
        assert!((stats.mean - mean).abs() < 1e-12);
        assert_eq!((stats.min, stats.max), (1, 11));
        // 1 → negligible; 2, 2, 3, 3 → low; 4, 5, 7 → medium; 8 → high; 11 → very high.
        assert_eq!(stats.band_share, [0.1, 0.4, 0.3, 0.1, 0.1]);
        assert_eq!(Histogram::default().stats(), None);
        assert_eq!(SummaryBuilder::new().summary(), None);
    }
}
