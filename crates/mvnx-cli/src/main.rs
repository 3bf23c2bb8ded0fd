//! `mvnx`: score Xsens MVNX recordings with REBA frame by frame.
//!
//! A thin shell over the `mvnx` library: argument parsing, files, progress
//! bars and parallelism across files. See `crates/mvnx-cli/README.md`.
#![allow(
    clippy::print_stdout,
    clippy::print_stderr,
    reason = "a command-line tool reports on stdout and stderr"
)]

use std::io::Write;
use std::path::{Path, PathBuf};

use anyhow::{Context, Result, bail};
use clap::{Args, Parser, Subcommand, ValueEnum};
use indicatif::{MultiProgress, ProgressBar, ProgressStyle};
use mvnx::figure::RebaTrace;
use mvnx::frames_csv::{CSV_HEADER, write_csv_row};
use mvnx::idle::{IdleFilter, IdleSettings};
use mvnx::rula_core::reba::profile::TaskInputs;
use mvnx::rula_core::reba::{Activity, Coupling, LegSupport, RebaLoad};
use mvnx::summary::{RISK_BANDS, Summary, SummaryBuilder};
use mvnx::synthetic;
use mvnx::{
    AnteroposteriorAxis, Configuration, Frame, FrameScore, FrameScorer, Handedness, MvnxError,
    OptimalFrame, OptimalRule, OptimalSearch, OptimalSettings, Reader, ReaderSettings,
    ScoringSettings, Writer, WriterSettings,
};
use output_set::OutputSet;
use rayon::prelude::*;

mod live;
mod replay;

/// `println!` that reports a failed write (a closed pipe, a full disk) as an error naming
/// standard output, instead of panicking.
macro_rules! outln {
    ($($arg:tt)*) => {
        output_set::println(format_args!($($arg)*))?
    };
}

/// Files above this size get a progress bar.
const PROGRESS_MIN_BYTES: u64 = 8 << 20;

#[derive(Debug, Parser)]
#[command(
    name = "mvnx",
    version,
    about = "REBA over Xsens MVN recordings (MVNX 3 and 4, gzip)"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Debug, Subcommand)]
enum Command {
    /// Score every frame of one or many recordings (in parallel across files).
    Score(ScoreArgs),
    /// The ergonomically optimal frame of a recording: dominant-hand position, h and d.
    Optimal(OptimalArgs),
    /// Print a recording's header: subject, segments, joints, sensors.
    Info {
        /// The recording (.mvnx or .mvnx.gz).
        file: PathBuf,
    },
    /// Write a synthetic recording of a pick-and-place task (demos, benchmarks).
    Generate(GenerateArgs),
    /// Send a recording as MVN network-stream datagrams (UDP, MXTP02/20/24/25/12/13).
    Replay(replay::ReplayArgs),
    /// REBA from MVN's network stream: a table, live.frames.csv, and live.summary.json on Ctrl-C.
    Live(live::LiveArgs),
}

#[derive(Debug, Clone, Copy, ValueEnum)]
enum Profile {
    /// The published REBA with thresholds for measured data, sagittal trunk angle.
    Standard,
    /// The IMU thesis's thresholds and its trunk angle from the vertical.
    ImuThesis,
}

#[derive(Debug, Clone, Copy, ValueEnum)]
enum CouplingArg {
    Good,
    Fair,
    Poor,
    Unacceptable,
}

#[derive(Debug, Clone, Copy, ValueEnum)]
enum Hand {
    Right,
    Left,
}

#[derive(Debug, Clone, Copy, ValueEnum)]
enum Rule {
    /// Centre of the longest run at the lowest median-filtered score (robust).
    LongestRun,
    /// The thesis's rule: the first frame with the lowest score.
    FirstMinimum,
}

#[derive(Debug, Clone, Copy, ValueEnum)]
enum Axis {
    /// The pelvis's forward axis in that frame.
    Pelvis,
    /// Global x.
    X,
    /// Global y (the thesis's code).
    Y,
}

#[derive(Debug, Clone, Copy, ValueEnum, PartialEq, Eq)]
enum Format {
    /// Comma-separated values with a header row.
    Csv,
    /// One JSON object per frame with the full breakdown.
    Jsonl,
}

#[derive(Debug, Clone, Copy, ValueEnum)]
enum ConfigurationArg {
    FullBody,
    UpperBody,
}

/// The user's REBA inputs.
#[derive(Debug, Clone, Args)]
struct TaskArgs {
    /// Scoring profile.
    #[arg(long, value_enum, default_value_t = Profile::Standard)]
    profile: Profile,
    /// Load handled, kg (REBA: < 5 → 0, 5–10 → 1, > 10 → 2).
    #[arg(long, default_value_t = 0.0)]
    load_kg: f64,
    /// Shock or rapid build-up of force (+1).
    #[arg(long)]
    shock: bool,
    /// Coupling (grip) quality.
    #[arg(long, value_enum, default_value_t = CouplingArg::Good)]
    coupling: CouplingArg,
    /// A body part is held static for longer than a minute (+1).
    #[arg(long)]
    static_posture: bool,
    /// Small-range actions repeated more than 4 times a minute (+1).
    #[arg(long)]
    repeated: bool,
    /// Rapid large changes of posture or an unstable base (+1).
    #[arg(long)]
    rapid_change: bool,
    /// Unilateral or unstable weight bearing (standard profile's legs score 2).
    #[arg(long)]
    unilateral: bool,
    /// The worker sits.
    #[arg(long)]
    sitting: bool,
}

impl TaskArgs {
    fn scoring(&self) -> Result<ScoringSettings> {
        let task = TaskInputs {
            load: RebaLoad {
                load_kg: self.load_kg,
                shock: self.shock,
            },
            coupling: match self.coupling {
                CouplingArg::Good => Coupling::Good,
                CouplingArg::Fair => Coupling::Fair,
                CouplingArg::Poor => Coupling::Poor,
                CouplingArg::Unacceptable => Coupling::Unacceptable,
            },
            activity: Activity {
                static_posture: self.static_posture,
                repeated_small_range: self.repeated,
                rapid_large_change: self.rapid_change,
            },
            leg_support: if self.unilateral {
                LegSupport::Unilateral
            } else {
                LegSupport::Bilateral
            },
            sitting: self.sitting,
        };
        // rula-core's range for the load, the one every scored posture must meet.
        task.validate().context("--load-kg")?;
        Ok(match self.profile {
            Profile::Standard => ScoringSettings::standard(task),
            Profile::ImuThesis => ScoringSettings::imu_thesis(task),
        })
    }
}

/// Which frames count.
#[derive(Debug, Clone, Args)]
struct WindowArgs {
    /// Ignore frames before this time, seconds since the recording's start.
    #[arg(long, value_name = "SECONDS")]
    from: Option<f64>,
    /// Ignore frames after this time, seconds.
    #[arg(long, value_name = "SECONDS")]
    to: Option<f64>,
    /// Drop idle standing periods (trunk upright, pelvis and hands still) before summarising.
    #[arg(long)]
    drop_idle: bool,
    /// Shortest stillness that counts as idle, seconds.
    #[arg(long, default_value_t = 2.0)]
    idle_min_s: f64,
    /// How far pelvis and hands may drift while idle, metres.
    #[arg(long, default_value_t = 0.05)]
    idle_radius_m: f64,
}

impl WindowArgs {
    fn check(&self) -> Result<()> {
        let (from, to) = (
            self.from.unwrap_or(f64::NEG_INFINITY),
            self.to.unwrap_or(f64::INFINITY),
        );
        if from.is_nan() || to.is_nan() || from > to {
            bail!("--from {from} --to {to} is not a time window: expected from <= to");
        }
        Ok(())
    }

    /// The window as the user gave it: `--from 5 s --to 9 s`, `--from 100 s`, `(none)`.
    fn describe(&self) -> String {
        match (self.from, self.to) {
            (None, None) => "(the whole recording)".to_owned(),
            (Some(f), None) => format!("--from {f} s"),
            (None, Some(t)) => format!("--to {t} s"),
            (Some(f), Some(t)) => format!("--from {f} s --to {t} s"),
        }
    }

    fn contains(&self, time_s: f64) -> bool {
        self.from.is_none_or(|f| time_s >= f) && self.to.is_none_or(|t| time_s <= t)
    }

    fn idle(&self) -> Result<Option<IdleFilter>> {
        if !self.drop_idle {
            return Ok(None);
        }
        Ok(Some(IdleFilter::new(IdleSettings {
            min_duration_s: self.idle_min_s,
            radius_m: self.idle_radius_m,
            ..IdleSettings::default()
        })?))
    }
}

/// How the optimal frame is found.
#[derive(Debug, Clone, Args)]
struct OptimalChoice {
    /// The worker's dominant hand.
    #[arg(long, value_enum, default_value_t = Hand::Right)]
    handedness: Hand,
    /// How the optimal frame is chosen.
    #[arg(long, value_enum, default_value_t = Rule::LongestRun)]
    rule: Rule,
    /// Median filter window for the longest-run rule, frames (odd).
    #[arg(long, default_value_t = 5)]
    median_window: usize,
    /// Axis along which d is measured.
    #[arg(long, value_enum, default_value_t = Axis::Pelvis)]
    axis: Axis,
}

impl OptimalChoice {
    fn settings(&self) -> OptimalSettings {
        let handedness = match self.handedness {
            Hand::Right => Handedness::Right,
            Hand::Left => Handedness::Left,
        };
        let mut settings = OptimalSettings::new(handedness);
        settings.rule = match self.rule {
            Rule::LongestRun => OptimalRule::LongestRunCentre {
                median_window_frames: self.median_window,
            },
            Rule::FirstMinimum => OptimalRule::FirstMinimum,
        };
        settings.axis = match self.axis {
            Axis::Pelvis => AnteroposteriorAxis::PelvisHeading,
            Axis::X => AnteroposteriorAxis::GlobalX,
            Axis::Y => AnteroposteriorAxis::GlobalY,
        };
        settings
    }
}

#[derive(Debug, Args)]
struct ScoreArgs {
    /// Recordings (.mvnx or .mvnx.gz).
    #[arg(required = true)]
    files: Vec<PathBuf>,
    #[command(flatten)]
    task: TaskArgs,
    #[command(flatten)]
    window: WindowArgs,
    #[command(flatten)]
    optimal: OptimalChoice,
    /// Folder for the outputs: <name>.frames.csv|jsonl, <name>.summary.json, <name>.reba.svg|png.
    #[arg(long, short, default_value = ".")]
    output_dir: PathBuf,
    /// Per-frame output format.
    #[arg(long, value_enum, default_value_t = Format::Csv)]
    format: Format,
    /// Do not write the per-frame file.
    #[arg(long)]
    no_frames: bool,
    /// Draw the REBA trace (SVG and PNG).
    #[arg(long)]
    figure: bool,
    /// Keep the results of a truncated or malformed file (frames read before the error).
    #[arg(long)]
    allow_truncated: bool,
    /// Parse every array of every frame, not only those scoring reads (the others are
    /// otherwise only counted): checks that every value in the file is a number.
    #[arg(long)]
    all_channels: bool,
    /// Files processed at once (default and most: the machine's cores; a larger number is
    /// lowered to that, with a note).
    #[arg(long, short)]
    jobs: Option<usize>,
}

#[derive(Debug, Args)]
struct OptimalArgs {
    /// The practice recording.
    file: PathBuf,
    #[command(flatten)]
    task: TaskArgs,
    #[command(flatten)]
    window: WindowArgs,
    #[command(flatten)]
    optimal: OptimalChoice,
}

#[derive(Debug, Args)]
struct GenerateArgs {
    /// Output file; a name ending in .gz is gzip-compressed.
    output: PathBuf,
    /// Normal frames to write (at least 1).
    #[arg(long, default_value_t = 3600)]
    frames: u64,
    /// Frame rate, Hz (above 0, at most 1000: frame times are whole milliseconds).
    #[arg(long, default_value_t = 60.0)]
    frame_rate: f64,
    /// Suit configuration.
    #[arg(long, value_enum, default_value_t = ConfigurationArg::FullBody)]
    configuration: ConfigurationArg,
    /// MVNX version to write (3 or 4).
    #[arg(long, default_value_t = 4)]
    mvnx_version: u32,
    /// Digits after the decimal point, 3..=17 (MVN Studio writes 6; fewer than 3 moves
    /// positions by more than half a millimetre and can round a quaternion to zero).
    #[arg(long, default_value_t = 6)]
    decimals: usize,
}

fn main() -> std::process::ExitCode {
    let cli = Cli::parse();
    let result = match cli.command {
        // `live` ends on Ctrl-C by writing its outputs: it handles the signal itself.
        Command::Live(args) => live::live(&args),
        command => output_set::remove_temporaries_on_signal()
            .map_err(anyhow::Error::from)
            .and_then(|()| match command {
                Command::Score(args) => score(&args),
                Command::Optimal(args) => optimal(&args),
                Command::Info { file } => info(&file),
                Command::Generate(args) => generate(&args),
                Command::Replay(args) => replay::replay(&args),
                Command::Live(args) => live::live(&args),
            }),
    };
    match result {
        Ok(()) => std::process::ExitCode::SUCCESS,
        // `mvnx ... | head` closes the pipe early: that ends the run quietly, with the status a
        // shell reports for a program a closed pipe ended.
        Err(error) if error.chain().any(output_set::is_broken_pipe) => {
            std::process::ExitCode::from(output_set::BROKEN_PIPE_EXIT_STATUS)
        }
        Err(error) => {
            eprintln!("error: {error:#}");
            std::process::ExitCode::FAILURE
        }
    }
}

/// The file name without `.mvnx`/`.mvnx.gz`.
fn stem(path: &Path) -> String {
    let name = path.file_name().map_or_else(
        || "recording".to_owned(),
        |n| n.to_string_lossy().into_owned(),
    );
    let name = name.strip_suffix(".gz").unwrap_or(&name);
    name.strip_suffix(".mvnx").unwrap_or(name).to_owned()
}

/// What one file produced.
#[derive(Debug, serde::Serialize)]
struct FileReport {
    file: PathBuf,
    configuration: String,
    frame_rate_hz: f64,
    profile: String,
    /// Normal frames read (`type="normal"`, no negative index).
    frames_read: u64,
    /// Special frames (calibration poses, or a negative index), never scored.
    special_frames: u64,
    /// Frames of a `type` nobody knows (no negative index), not scored.
    unknown_type_frames: u64,
    /// The first of those: its index, type and place.
    first_unknown_type: Option<String>,
    frames_scored: u64,
    frames_in_window: u64,
    idle_frames_dropped: u64,
    frames_with_errors: u64,
    first_errors: Vec<String>,
    truncated: Option<String>,
    legs_assumed: bool,
    /// Statistics of the frames kept; null when none was kept (no mean of nothing).
    summary: Option<Summary>,
    optimal: Option<OptimalFrame>,
    /// What a reader of the numbers should know (legs assumed, h not measured).
    notes: Vec<String>,
    /// Normal frames' first and last time, seconds (for a window that missed them all).
    #[serde(skip)]
    span_s: Option<(f64, f64)>,
    outputs: Vec<PathBuf>,
}

/// What the output says of the optimal frame's `h` when the recording's legs were not tracked.
const H_NOT_MEASURED: &str = "h is not measured: the legs of this recording are not tracked \
(upper body), so its toe is where MVN's model draws it, not on the worker's floor; measure h \
and give it (the handover task's worker_to_robot.hand_height_m, or handover plan --h H --d D)";

impl FileReport {
    /// Why nothing could be summarised, or `None` when something was.
    fn nothing_scored(&self, window: &WindowArgs) -> Option<String> {
        if self.summary.is_some() {
            return None;
        }
        let unknown = if self.unknown_type_frames > 0 {
            format!(
                " ({} frames of an unknown type were not scored)",
                self.unknown_type_frames
            )
        } else {
            String::new()
        };
        Some(if self.frames_read == 0 {
            format!("the recording has no normal frame to score{unknown}")
        } else if self.frames_in_window == 0 {
            let (first, last) = self.span_s.unwrap_or_default();
            format!(
                "no normal frame lies in the window {} (the {} normal frames span {first:.3}..={last:.3} s)",
                window.describe(),
                self.frames_read
            )
        } else if self.frames_scored == 0 {
            format!(
                "none of the {} frames in the window could be scored ({} skipped, the first: {})",
                self.frames_in_window,
                self.frames_with_errors,
                self.first_errors.first().map_or("", String::as_str)
            )
        } else {
            format!(
                "all {} scored frames were dropped as idle standing (--drop-idle)",
                self.frames_scored
            )
        })
    }
}

/// The per-frame writer: one file of the recording's output set, in place with the others once
/// the recording is scored.
struct FrameSink {
    file: output_set::OutputFile,
    format: Format,
}

impl FrameSink {
    fn create(outputs: &mut OutputSet, path: &Path, format: Format) -> Result<Self> {
        let mut sink = Self {
            file: outputs.create(path)?,
            format,
        };
        if format == Format::Csv {
            writeln!(sink.file, "{}", CSV_HEADER).map_err(|e| sink.file.error(e))?;
        }
        Ok(sink)
    }

    fn write(&mut self, s: &FrameScore) -> Result<()> {
        let written = match self.format {
            Format::Jsonl => serde_json::to_writer(&mut self.file, s)
                .map_err(std::io::Error::from)
                .and_then(|()| self.file.write_all(b"\n")),
            Format::Csv => write_csv_row(&mut self.file, s),
        };
        written.map_err(|e| self.file.error(e))?;
        Ok(())
    }

    fn finish(self) -> Result<PathBuf> {
        let path = self.file.path().to_owned();
        self.file.finish()?;
        Ok(path)
    }
}

/// Options shared by `score` and `optimal` for one pass over a file.
struct Pass<'a> {
    scoring: &'a ScoringSettings,
    window: &'a WindowArgs,
    optimal: OptimalSettings,
    allow_truncated: bool,
    all_channels: bool,
}

/// Everything a pass over one file yields besides the per-frame rows.
struct PassResult {
    report: FileReport,
    trace: Vec<(f32, u8)>,
}

/// An error of the library about recording `path`, named by it: `path: reason`. An error that
/// could not open the file names it already.
fn in_recording(path: &Path, cause: MvnxError) -> anyhow::Error {
    if matches!(cause, MvnxError::Open { .. }) {
        anyhow::Error::new(cause)
    } else {
        anyhow::Error::new(cause).context(path.display().to_string())
    }
}

/// Reads, scores, filters and summarises one file, handing each kept frame to `row`.
fn run_pass(
    path: &Path,
    pass: &Pass<'_>,
    bar: Option<&ProgressBar>,
    mut row: impl FnMut(&FrameScore) -> Result<()>,
    keep_trace: bool,
) -> Result<PassResult> {
    let scorer_channels = if pass.all_channels {
        mvnx::ChannelSet::ALL
    } else {
        FrameScorer::channels_for(pass.scoring)
    };
    let mut reader = Reader::open_with(
        path,
        ReaderSettings {
            channels: scorer_channels,
            ..ReaderSettings::default()
        },
    )
    .map_err(|cause| in_recording(path, cause))?;
    let header = reader.header().clone();
    let scorer = FrameScorer::new(&header, pass.scoring.clone())
        .map_err(|cause| in_recording(path, cause))?;
    let progress = reader.progress();
    let mut idle = pass.window.idle()?;
    let mut summary = SummaryBuilder::new();
    let mut search = OptimalSearch::new(pass.optimal)?;
    let mut trace = Vec::new();
    let mut frame = Frame::default();
    let mut report = FileReport {
        file: path.to_owned(),
        configuration: header.subject.configuration.as_str().to_owned(),
        frame_rate_hz: header.subject.frame_rate_hz,
        profile: pass.scoring.profile.name.clone(),
        frames_read: 0,
        special_frames: 0,
        unknown_type_frames: 0,
        first_unknown_type: None,
        frames_scored: 0,
        frames_in_window: 0,
        idle_frames_dropped: 0,
        frames_with_errors: 0,
        first_errors: Vec::new(),
        truncated: None,
        legs_assumed: !header.subject.configuration.legs_measured(),
        summary: None,
        optimal: None,
        notes: Vec::new(),
        span_s: None,
        outputs: Vec::new(),
    };
    let mut row_error: Option<anyhow::Error> = None;
    let mut keep = |s: FrameScore,
                    summary: &mut SummaryBuilder,
                    search: &mut OptimalSearch,
                    trace: &mut Vec<(f32, u8)>| {
        summary.push(&s);
        search.push(&s);
        if keep_trace {
            #[allow(clippy::cast_possible_truncation, reason = "plot coordinates")]
            trace.push((s.time_s as f32, s.reba.score));
        }
        if row_error.is_none()
            && let Err(e) = row(&s)
        {
            row_error = Some(e);
        }
    };
    let skip = |report: &mut FileReport, e: &MvnxError| {
        report.frames_with_errors += 1;
        if report.first_errors.len() < 10 {
            report.first_errors.push(e.to_string());
        }
    };
    loop {
        // A frame-local error spoils the frame's arrays, not its attributes: the frame still
        // counts where it belongs (normal, in the window) before it is skipped.
        let read_error = match reader.read_frame(&mut frame) {
            Ok(true) => None,
            Ok(false) => break,
            Err(e) if e.is_frame_local() => Some(e),
            Err(e) => {
                if pass.allow_truncated {
                    report.truncated = Some(e.to_string());
                    break;
                }
                return Err(in_recording(path, e));
            }
        };
        if frame.ordinal.is_multiple_of(512)
            && let Some(bar) = bar
        {
            bar.set_position(progress.bytes_read());
        }
        if !frame.is_normal() {
            if let Some(e) = &read_error {
                skip(&mut report, e);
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
            continue;
        }
        report.frames_read += 1;
        let t = frame.time_s();
        report.span_s = Some(report.span_s.map_or((t, t), |(a, b)| (a.min(t), b.max(t))));
        if !pass.window.contains(t) {
            continue;
        }
        report.frames_in_window += 1;
        if let Some(e) = &read_error {
            skip(&mut report, e);
            continue;
        }
        let s = match scorer.score(&frame) {
            Ok(s) => s,
            Err(e) => {
                skip(&mut report, &e);
                continue;
            }
        };
        report.frames_scored += 1;
        match idle.as_mut() {
            Some(filter) => {
                filter.push(s, &mut |s| keep(s, &mut summary, &mut search, &mut trace));
            }
            None => keep(s, &mut summary, &mut search, &mut trace),
        }
    }
    if let Some(filter) = idle.as_mut() {
        filter.finish(&mut |s| keep(s, &mut summary, &mut search, &mut trace));
        report.idle_frames_dropped = filter.idle_frames();
    }
    if let Some(e) = row_error {
        return Err(e).with_context(|| format!("writing the frames of {}", path.display()));
    }
    report.summary = summary.summary();
    report.optimal = if search.frames() > 0 {
        Some(search.finish()?)
    } else {
        None
    };
    if report.legs_assumed {
        report
            .notes
            .push("legs not tracked (UpperBody): legs scored as assumed, not measured".to_owned());
    }
    if report.optimal.as_ref().is_some_and(|o| !o.h_measured) {
        report.notes.push(H_NOT_MEASURED.to_owned());
    }
    if let Some(bar) = bar {
        bar.finish_and_clear();
    }
    Ok(PassResult { report, trace })
}

fn progress_bar(bars: &MultiProgress, path: &Path) -> Option<ProgressBar> {
    let size = std::fs::metadata(path).ok()?.len();
    if size < PROGRESS_MIN_BYTES {
        return None;
    }
    let bar = bars.add(ProgressBar::new(size));
    bar.set_style(
        ProgressStyle::with_template(
            "{msg:30!} [{bar:30}] {bytes}/{total_bytes} {bytes_per_sec} {eta}",
        )
        .unwrap_or_else(|_| ProgressStyle::default_bar())
        .progress_chars("=> "),
    );
    bar.set_message(stem(path));
    Some(bar)
}

fn score_file(
    args: &ScoreArgs,
    scoring: &ScoringSettings,
    path: &Path,
    bars: &MultiProgress,
) -> Result<FileReport> {
    let name = stem(path);
    let frames_path = args.output_dir.join(format!(
        "{name}.frames.{}",
        if args.format == Format::Csv {
            "csv"
        } else {
            "jsonl"
        }
    ));
    // The recording's outputs (frames, figure, summary) are one set: all or none.
    let mut outputs = OutputSet::new();
    let mut sink = if args.no_frames {
        None
    } else {
        Some(FrameSink::create(&mut outputs, &frames_path, args.format)?)
    };
    let pass = Pass {
        scoring,
        window: &args.window,
        optimal: args.optimal.settings(),
        allow_truncated: args.allow_truncated,
        all_channels: args.all_channels,
    };
    let bar = progress_bar(bars, path);
    let PassResult { mut report, trace } = run_pass(
        path,
        &pass,
        bar.as_ref(),
        |s| match sink.as_mut() {
            Some(sink) => sink.write(s),
            None => Ok(()),
        },
        args.figure,
    )?;
    if let Some(sink) = sink {
        report.outputs.push(sink.finish()?);
    }
    if args.figure {
        let figure = RebaTrace {
            title: format!("REBA, {name} ({})", scoring.profile.name),
            points: trace,
        };
        let (svg, png) = figures::add_svg_and_png(
            &mut outputs,
            &figure,
            // `add_svg_and_png` replaces the extension: "x.reba.svg" → x.reba.svg, x.reba.png.
            &args.output_dir.join(format!("{name}.reba.svg")),
            (1200, 500),
        )?;
        report.outputs.push(svg);
        report.outputs.push(png);
    }
    let summary_path = args.output_dir.join(format!("{name}.summary.json"));
    let json = serde_json::to_vec_pretty(&report)?;
    outputs.write(&summary_path, &json)?;
    report.outputs = outputs.commit()?;
    // The summary says what was read and why nothing was kept; the run still failed.
    if let Some(why) = report.nothing_scored(&args.window) {
        bail!("{}: nothing to summarise: {why}", path.display());
    }
    Ok(report)
}

/// The number of files scored at once: `--jobs` (at least 1) lowered to the machine's cores
/// and to the number of files; without `--jobs`, the cores. Says so when it lowers `--jobs`.
fn jobs(requested: Option<usize>, files: usize) -> Result<usize> {
    let cores = std::thread::available_parallelism().map_or(1, std::num::NonZeroUsize::get);
    let jobs = match requested {
        Some(0) => bail!("--jobs 0 is invalid: expected at least 1 (at most the {cores} cores)"),
        Some(n) if n > cores => {
            eprintln!("note: --jobs {n} is more than this machine's {cores} cores: using {cores}");
            cores
        }
        Some(n) => n,
        None => cores,
    };
    Ok(jobs.min(files.max(1)))
}

fn score(args: &ScoreArgs) -> Result<()> {
    let scoring = args.task.scoring()?;
    args.window.check()?;
    args.optimal.settings().validate()?;
    std::fs::create_dir_all(&args.output_dir)
        .with_context(|| format!("cannot create {}", args.output_dir.display()))?;
    let mut stems = std::collections::HashMap::new();
    for file in &args.files {
        if let Some(other) = stems.insert(stem(file), file) {
            bail!(
                "{} and {} would write the same outputs ({}.*): rename one or score them separately",
                other.display(),
                file.display(),
                stem(file)
            );
        }
    }
    let jobs = jobs(args.jobs, args.files.len())?;
    let bars = MultiProgress::new();
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(jobs)
        .thread_name(|i| format!("mvnx-score-{i}"))
        .build()?;
    let reports: Vec<(PathBuf, Result<FileReport>)> = pool.install(|| {
        args.files
            .par_iter()
            .map(|file| (file.clone(), score_file(args, &scoring, file, &bars)))
            .collect()
    });
    print_table(&reports)?;
    let failed = reports.iter().filter(|(_, r)| r.is_err()).count();
    if failed > 0 {
        bail!("{failed} of {} files failed", reports.len());
    }
    Ok(())
}

fn print_table(reports: &[(PathBuf, Result<FileReport>)]) -> Result<()> {
    outln!(
        "{:<28} {:>8} {:>6} {:>6} {:>4}  {:>6} {:>6} {:>6} {:>6} {:>6}  {:>6} {:>6}  optimal",
        "file",
        "frames",
        "mean",
        "median",
        "max",
        "negl%",
        "low%",
        "med%",
        "high%",
        "vhigh%",
        "L mean",
        "R mean",
    );
    for (file, report) in reports {
        match report {
            Ok(r) => {
                // A report without a summary is an error (`score_file`): it never gets here.
                let Some(summary) = &r.summary else {
                    continue;
                };
                let s = &summary.reba;
                let bands: Vec<String> = (0..RISK_BANDS.len())
                    .map(|i| format!("{:>6.1}", 100.0 * s.band_share[i]))
                    .collect();
                let optimal = r.optimal.as_ref().map_or_else(
                    || "-".to_owned(),
                    |o| {
                        format!(
                            "frame {} t={:.2}s REBA {} h={:.3} m{} d={:.3} m{}",
                            o.frame_index,
                            o.time_s,
                            o.reba,
                            o.h_m,
                            if o.h_measured { "" } else { " (not measured)" },
                            o.d_m,
                            if o.d_clamped { " (clamped)" } else { "" }
                        )
                    },
                );
                outln!(
                    "{:<28} {:>8} {:>6.2} {:>6} {:>4}  {}  {:>6.2} {:>6.2}  {}",
                    stem(file),
                    s.frames,
                    s.mean,
                    s.median,
                    s.max,
                    bands.join(" "),
                    summary.left.mean,
                    summary.right.mean,
                    optimal
                );
                for note in &r.notes {
                    outln!("{:<28} {note}", "");
                }
                warn_unknown_types(file, r);
                if r.frames_with_errors > 0 {
                    eprintln!(
                        "warning: {}: {} frames skipped, first: {}",
                        file.display(),
                        r.frames_with_errors,
                        r.first_errors.first().map_or("", String::as_str)
                    );
                }
                if let Some(t) = &r.truncated {
                    eprintln!("warning: {}: read stopped early: {t}", file.display());
                }
            }
            // The error names the recording (`in_recording`) or the output it could not write.
            Err(e) => eprintln!("error: {e:#}"),
        }
    }
    Ok(())
}

/// A warning for frames of an unknown `type`: they are not scored, and the user should know.
fn warn_unknown_types(file: &Path, report: &FileReport) {
    if let Some(first) = &report.first_unknown_type {
        eprintln!(
            "warning: {}: {} frames of an unknown type were not scored (not normal, not a \
             calibration pose, no negative index), the first: {first}",
            file.display(),
            report.unknown_type_frames
        );
    }
}

fn optimal(args: &OptimalArgs) -> Result<()> {
    let scoring = args.task.scoring()?;
    args.window.check()?;
    let pass = Pass {
        scoring: &scoring,
        window: &args.window,
        optimal: args.optimal.settings(),
        allow_truncated: false,
        all_channels: false,
    };
    let bar = progress_bar(&MultiProgress::new(), &args.file);
    let result = run_pass(&args.file, &pass, bar.as_ref(), |_| Ok(()), false)?;
    warn_unknown_types(&args.file, &result.report);
    let Some(optimal) = result.report.optimal else {
        // When frames were skipped, they are why: say how many and the first one's reason.
        let skipped = match result.report.first_errors.first() {
            // The same words as the library's `MvnxError::NoFrames` from `optimal_frame`.
            Some(first) => format!(
                ": {} frames were skipped, the first: {first}",
                result.report.frames_with_errors
            ),
            None => String::new(),
        };
        bail!(
            "{}: no normal frame in the window to search{skipped}",
            args.file.display()
        );
    };
    outln!("{}", serde_json::to_string_pretty(&optimal)?);
    if optimal.legs.assumed() {
        eprintln!("note: the legs of this recording are not measured; their REBA score is assumed");
    }
    if !optimal.h_measured {
        eprintln!("note: {H_NOT_MEASURED}");
    }
    Ok(())
}

fn info(file: &Path) -> Result<()> {
    let reader = Reader::open(file).map_err(|cause| in_recording(file, cause))?;
    let h = reader.header();
    outln!("mvnx version    {}", h.mvnx_version);
    if let Some(mvn) = &h.mvn {
        outln!("mvn             {} ({})", mvn.version, mvn.build);
    }
    outln!("subject         {}", h.subject.label);
    outln!("configuration   {}", h.subject.configuration.as_str());
    outln!("frame rate      {} Hz", h.subject.frame_rate_hz);
    outln!("recorded        {}", h.subject.rec_date);
    let names = |v: Vec<&str>| v.join(", ");
    outln!(
        "segments ({})   {}",
        h.segments.len(),
        names(h.segments.iter().map(|s| s.label.as_str()).collect())
    );
    outln!(
        "joints ({})     {}",
        h.joints.len(),
        names(h.joints.iter().map(|j| j.label.as_str()).collect())
    );
    outln!(
        "sensors ({})    {}",
        h.sensors.len(),
        names(h.sensors.iter().map(String::as_str).collect())
    );
    outln!(
        "ergonomic ({})   {}",
        h.ergonomic_joint_angles.len(),
        names(
            h.ergonomic_joint_angles
                .iter()
                .map(|e| e.label.as_str())
                .collect()
        )
    );
    outln!(
        "foot contacts   {}",
        names(h.foot_contacts.iter().map(|c| c.label.as_str()).collect())
    );
    if !h.finger_segments_left.is_empty() || !h.finger_segments_right.is_empty() {
        outln!(
            "finger tracking {} left, {} right segments",
            h.finger_segments_left.len(),
            h.finger_segments_right.len()
        );
    }
    Ok(())
}

fn write_recording<W: Write>(out: W, header: &mvnx::Header, args: &GenerateArgs) -> Result<W> {
    let settings = WriterSettings {
        decimals: Some(args.decimals),
    };
    let mut writer = Writer::new(out, header, settings)?;
    // As a real export of this version starts (identity, tpose, tpose-isb; MVNX 3: npose -3, tpose -2).
    for frame in synthetic::special_frames(header) {
        writer.write_frame(&frame)?;
    }
    for i in 0..args.frames {
        #[allow(
            clippy::cast_precision_loss,
            reason = "frame counts are far below 2^52"
        )]
        let time_s = i as f64 / args.frame_rate;
        let pose = synthetic::task_cycle_pose(time_s);
        writer.write_frame(&synthetic::frame(
            header,
            &pose,
            i,
            (time_s * 1000.0).round(),
        ))?;
    }
    Ok(writer.finish()?)
}

/// Highest `--frame-rate`: frame times are whole milliseconds, so faster frames share a time.
const MAX_FRAME_RATE_HZ: f64 = 1000.0;

/// `--decimals` the scorer is safe with: 3 keeps positions within 0.5 mm and quaternions of a
/// rotation non-zero; 17 is all an f64 holds.
const DECIMALS: std::ops::RangeInclusive<usize> = 3..=17;

/// The most frames `generate` writes: 4.6 hours at 60 Hz, about 5 GB of MVNX (a full-body
/// frame is about 5 kB), so that a mistyped count cannot fill a disk.
const MAX_GENERATED_FRAMES: u64 = 1_000_000;

/// Refuses parameters whose output `mvnx score` would reject or misread, before any file exists.
fn check_generate(args: &GenerateArgs) -> Result<()> {
    if !(args.frame_rate.is_finite()
        && args.frame_rate > 0.0
        && args.frame_rate <= MAX_FRAME_RATE_HZ)
    {
        bail!(
            "--frame-rate {} is invalid: expected a number of Hz above 0 and at most {MAX_FRAME_RATE_HZ} \
             (frame times are whole milliseconds)",
            args.frame_rate
        );
    }
    if args.frames == 0 {
        bail!(
            "--frames 0 is invalid: expected at least 1 (a recording without frames scores nothing)"
        );
    }
    if args.frames > MAX_GENERATED_FRAMES {
        bail!(
            "--frames {} is invalid: expected at most {MAX_GENERATED_FRAMES}",
            args.frames
        );
    }
    if !DECIMALS.contains(&args.decimals) {
        bail!(
            "--decimals {} is invalid: expected {}..={} (fewer than {} rounds positions by more \
             than 0.5 mm and can round a quaternion to zero, which scoring rejects)",
            args.decimals,
            DECIMALS.start(),
            DECIMALS.end(),
            DECIMALS.start()
        );
    }
    if !matches!(args.mvnx_version, 3 | 4) {
        bail!(
            "--mvnx-version {} is invalid: expected 3 or 4",
            args.mvnx_version
        );
    }
    Ok(())
}

fn generate(args: &GenerateArgs) -> Result<()> {
    check_generate(args)?;
    let configuration = match args.configuration {
        ConfigurationArg::FullBody => Configuration::FullBody,
        ConfigurationArg::UpperBody => Configuration::UpperBody,
    };
    let header = synthetic::header(configuration, args.frame_rate, args.mvnx_version);
    let mut outputs = OutputSet::new();
    let file = outputs.create(&args.output)?;
    let gzip = args.output.extension().is_some_and(|e| e == "gz");
    let file = if gzip {
        let encoder = flate2::write::GzEncoder::new(file, flate2::Compression::fast());
        write_recording(encoder, &header, args)?.finish()?
    } else {
        write_recording(file, &header, args)?
    };
    file.finish()?;
    outputs.commit()?;
    let size = std::fs::metadata(&args.output)?.len();
    outln!(
        "wrote {} ({} frames, {:.1} MB)",
        args.output.display(),
        args.frames,
        size as f64 / 1e6
    );
    Ok(())
}
