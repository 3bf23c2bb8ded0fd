//! The per-run summary table: RULA during interaction periods and over the whole task, task
//! duration, time spent reindexing and clutching.

use std::fmt::Write as _;

use serde::Serialize;

use crate::record::CycleRecord;
use modal_controller::Mode;

/// Time-weighted RULA statistics over a set of cycles.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct RulaStats {
    /// Time covered.
    pub duration_s: f64,
    /// Time-weighted mean score (NaN when no time is covered).
    pub mean: f64,
    /// Lowest score (0 when no time is covered).
    pub min: u8,
    /// Highest score (0 when no time is covered).
    pub max: u8,
}

impl RulaStats {
    fn over<'a>(records: impl Iterator<Item = &'a CycleRecord>, dt_s: f64) -> Self {
        let (mut n, mut sum, mut min, mut max) = (0usize, 0.0, u8::MAX, 0u8);
        for r in records {
            n += 1;
            sum += f64::from(r.rula);
            min = min.min(r.rula);
            max = max.max(r.rula);
        }
        if n == 0 {
            return Self {
                duration_s: 0.0,
                mean: f64::NAN,
                min: 0,
                max: 0,
            };
        }
        Self {
            duration_s: n as f64 * dt_s,
            mean: sum / n as f64,
            min,
            max,
        }
    }
}

/// One interaction (dwell) period.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct InteractionPeriod {
    /// The task step it belongs to.
    pub step: usize,
    /// Start time.
    pub start_s: f64,
    /// End time.
    pub end_s: f64,
    /// RULA over the period.
    pub rula: RulaStats,
}

/// The summary of one run.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct RunSummary {
    /// Which controller ran ("proposed", "conventional", "clutch").
    pub controller: String,
    /// Whether every task step reached its target within its time-out.
    pub completed: bool,
    /// Task steps reached / total.
    pub steps_reached: usize,
    /// Number of task steps.
    pub steps_total: usize,
    /// Time from the start to the end of the last step (or of the run, when not completed).
    pub task_duration_s: f64,
    /// RULA over all interaction periods together.
    pub interaction: RulaStats,
    /// RULA over the whole run.
    pub whole_task: RulaStats,
    /// Each interaction period.
    pub periods: Vec<InteractionPeriod>,
    /// Time with either channel in velocity mode (reindexing).
    pub reindexing_s: f64,
    /// Time with the clutch held.
    pub clutched_s: f64,
    /// Number of clutch presses.
    pub clutch_presses: usize,
    /// Largest position tracking error of the follower (reference vs achieved tool position).
    pub max_tracking_error_m: f64,
    /// Largest rotation tracking error of the follower.
    pub max_tracking_error_rad: f64,
    /// Times a joint position limit started to shape the follower's steps (rising edges).
    pub joint_limit_events: usize,
    /// Time with a joint position limit shaping the follower's steps.
    pub joint_limit_s: f64,
    /// Times the tracking error rose above the off-track thresholds (rising edges): the
    /// reference outran the follower or left its reach.
    pub off_track_events: usize,
    /// Time off track.
    pub off_track_s: f64,
    /// Cycles in which the follower rejected the reference or its tracker failed (it braked or
    /// held).
    pub holding_cycles: usize,
}

/// Rising edges of `flag` over the records (a run that starts with the flag set counts one).
fn rising_edges(records: &[CycleRecord], flag: impl Fn(&CycleRecord) -> bool) -> usize {
    records
        .windows(2)
        .filter(|w| flag(&w[1]) && !flag(&w[0]))
        .count()
        + usize::from(records.first().is_some_and(&flag))
}

/// The largest value, NaN when any value is NaN (a NaN error is never hidden by `max`).
fn max_or_nan(values: impl Iterator<Item = f64>) -> f64 {
    values.fold(0.0, |m: f64, v| {
        if v.is_nan() || m.is_nan() {
            f64::NAN
        } else {
            m.max(v)
        }
    })
}

/// Summarises a run's records (cycles `dt_s` apart).
#[must_use]
pub fn summarize(
    controller: &str,
    records: &[CycleRecord],
    dt_s: f64,
    steps_reached: usize,
    steps_total: usize,
    task_duration_s: f64,
) -> RunSummary {
    let mut periods = Vec::new();
    let mut i = 0;
    while i < records.len() {
        if records[i].interaction {
            let start = i;
            while i < records.len()
                && records[i].interaction
                && records[i].step == records[start].step
            {
                i += 1;
            }
            periods.push(InteractionPeriod {
                step: records[start].step,
                start_s: records[start].time_s,
                end_s: records[i - 1].time_s + dt_s,
                rula: RulaStats::over(records[start..i].iter(), dt_s),
            });
        } else {
            i += 1;
        }
    }
    let reindexing = records
        .iter()
        .filter(|r| r.translation_mode == Mode::Velocity || r.rotation_mode == Mode::Velocity)
        .count();
    let clutched = records.iter().filter(|r| r.clutch_pressed).count();
    let presses = rising_edges(records, |r| r.clutch_pressed);
    RunSummary {
        controller: controller.to_owned(),
        completed: steps_reached == steps_total,
        steps_reached,
        steps_total,
        task_duration_s,
        interaction: RulaStats::over(records.iter().filter(|r| r.interaction), dt_s),
        whole_task: RulaStats::over(records.iter(), dt_s),
        periods,
        reindexing_s: reindexing as f64 * dt_s,
        clutched_s: clutched as f64 * dt_s,
        clutch_presses: presses,
        // Cycles where the follower held on a rejected reference have no meaningful error.
        max_tracking_error_m: max_or_nan(
            records
                .iter()
                .filter(|r| !r.follower_holding)
                .map(|r| r.tracking_error_m),
        ),
        max_tracking_error_rad: max_or_nan(
            records
                .iter()
                .filter(|r| !r.follower_holding)
                .map(|r| r.tracking_error_rad),
        ),
        joint_limit_events: rising_edges(records, |r| r.follower_at_joint_limit),
        joint_limit_s: records.iter().filter(|r| r.follower_at_joint_limit).count() as f64 * dt_s,
        off_track_events: rising_edges(records, |r| r.follower_off_track),
        off_track_s: records.iter().filter(|r| r.follower_off_track).count() as f64 * dt_s,
        holding_cycles: records.iter().filter(|r| r.follower_holding).count(),
    }
}

/// Formats summaries as a Markdown table (one row per run).
#[must_use]
pub fn markdown_table(summaries: &[RunSummary]) -> String {
    let mut out = String::new();
    out.push_str(
        "| controller | completed | task time (s) | interaction RULA mean | interaction RULA max | whole-task RULA mean | whole-task RULA max | reindexing (s) | clutch presses | clutched (s) | max tracking error (µm) | max tracking error (µrad) | joint-limit events | off-track events | follower holds |\n",
    );
    out.push_str("|---|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|\n");
    for s in summaries {
        let _ = writeln!(
            out,
            "| {} | {} ({}/{}) | {:.2} | {:.2} | {} | {:.2} | {} | {:.2} | {} | {:.2} | {:.1} | {:.1} | {} | {} | {} |",
            s.controller,
            if s.completed { "yes" } else { "no" },
            s.steps_reached,
            s.steps_total,
            s.task_duration_s,
            s.interaction.mean,
            s.interaction.max,
            s.whole_task.mean,
            s.whole_task.max,
            s.reindexing_s,
            s.clutch_presses,
            s.clutched_s,
            s.max_tracking_error_m * 1e6,
            s.max_tracking_error_rad * 1e6,
            s.joint_limit_events,
            s.off_track_events,
            s.holding_cycles,
        );
    }
    out
}
