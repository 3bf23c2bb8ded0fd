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
use mvnx::idle::IdleSettings;
use mvnx::pass::{
    NothingKept, PassObserver, PassReport, PassSettings, RecordingPass, StreamErrors, TimeWindow,
};
use mvnx::rula_core::reba::profile::TaskInputs;
use mvnx::rula_core::reba::{Activity, Coupling, LegSupport, RebaLoad};
use mvnx::summary::RISK_BANDS;
use mvnx::synthetic;
use mvnx::{
    AnteroposteriorAxis, Configuration, Frame, FrameScore, Handedness, InputProgress, MvnxError,
    OptimalRule, OptimalSettings, Reader, ScoringSettings, Writer, WriterSettings,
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
    #[arg(long, default_value_t = IdleSettings::default().min_duration_s)]
    idle_min_s: f64,
    /// How far pelvis and hands may drift while idle, metres.
    #[arg(long, default_value_t = IdleSettings::default().radius_m)]
    idle_radius_m: f64,
}

impl WindowArgs {
    fn window(&self) -> Result<TimeWindow> {
        TimeWindow::new(self.from, self.to).map_err(|_| {
            anyhow::anyhow!(
                "--from {} --to {} is not a time window: expected from <= to",
                self.from.unwrap_or(f64::NEG_INFINITY),
                self.to.unwrap_or(f64::INFINITY)
            )
        })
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

    fn idle(&self) -> Option<IdleSettings> {
        self.drop_idle.then(|| IdleSettings {
            min_duration_s: self.idle_min_s,
            radius_m: self.idle_radius_m,
            ..IdleSettings::default()
        })
    }

    /// The library's pass settings for these flags.
    fn pass(
        &self,
        scoring: ScoringSettings,
        optimal: OptimalSettings,
        stream_errors: StreamErrors,
    ) -> Result<PassSettings> {
        let settings = PassSettings {
            window: self.window()?,
            idle: self.idle(),
            stream_errors,
            ..PassSettings::new(scoring, optimal)
        };
        settings.validate()?;
        Ok(settings)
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
    /// The library's counts, summary and optimal frame.
    #[serde(flatten)]
    pass: PassReport,
    /// What a reader of the numbers should know (legs assumed, h not measured).
    notes: Vec<String>,
    outputs: Vec<PathBuf>,
}

/// What the output says of the optimal frame's `h` when the recording's legs were not tracked.
const H_NOT_MEASURED: &str = "h is not measured: the legs of this recording are not tracked \
(upper body), so its toe is where MVN's model draws it, not on the worker's floor; measure h \
and give it (the handover task's worker_to_robot.hand_height_m, or handover plan --h H --d D)";

impl FileReport {
    /// Why nothing could be summarised, in the flags' words, or `None` when something was.
    fn nothing_scored(&self, window: &WindowArgs) -> Option<String> {
        Some(match self.pass.nothing_kept()? {
            NothingKept::NoNormalFrame {
                unknown_type_frames,
            } => {
                let unknown = if unknown_type_frames > 0 {
                    format!(" ({unknown_type_frames} frames of an unknown type were not scored)")
                } else {
                    String::new()
                };
                format!("the recording has no normal frame to score{unknown}")
            }
            NothingKept::NoneInWindow {
                frames_read,
                span_s: (first, last),
            } => format!(
                "no normal frame lies in the window {} (the {frames_read} normal frames span {first:.3}..={last:.3} s)",
                window.describe(),
            ),
            NothingKept::NoneScored {
                frames_in_window,
                skipped,
                first,
            } => format!(
                "none of the {frames_in_window} frames in the window could be scored ({skipped} skipped, the first: {first})",
            ),
            NothingKept::AllIdle { frames_scored } => format!(
                "all {frames_scored} scored frames were dropped as idle standing (--drop-idle)"
            ),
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

/// What the library's pass hands on: rows to the per-frame file, points to the figure's trace,
/// the bytes read to the progress bar.
struct Observer<'a, F> {
    row: F,
    /// The row writer's own error (it names the output file): the pass stops on it.
    row_error: Option<anyhow::Error>,
    trace: Option<Vec<(f32, u8)>>,
    bar: Option<(&'a ProgressBar, InputProgress)>,
}

impl<F: FnMut(&FrameScore) -> Result<()>> PassObserver for Observer<'_, F> {
    fn kept(&mut self, s: &FrameScore) -> std::io::Result<()> {
        if let Some(trace) = self.trace.as_mut() {
            #[allow(clippy::cast_possible_truncation, reason = "plot coordinates")]
            trace.push((s.time_s as f32, s.reba.score));
        }
        (self.row)(s).map_err(|e| {
            let io = std::io::Error::other(format!("{e:#}"));
            self.row_error = Some(e);
            io
        })
    }

    fn read(&mut self, frame: &Frame) {
        if frame.ordinal.is_multiple_of(512)
            && let Some((bar, progress)) = &self.bar
        {
            bar.set_position(progress.bytes_read());
        }
    }
}

/// Runs the library's recording pass over one file, handing each kept frame to `row`; reads
/// `channels` (`--all-channels`) or those scoring needs.
fn run_pass(
    path: &Path,
    settings: &PassSettings,
    channels: Option<mvnx::ChannelSet>,
    bar: Option<&ProgressBar>,
    row: impl FnMut(&FrameScore) -> Result<()>,
    keep_trace: bool,
) -> Result<PassResult> {
    let mut reader_settings = settings.reader_settings();
    if let Some(channels) = channels {
        reader_settings.channels = channels;
    }
    let mut reader =
        Reader::open_with(path, reader_settings).map_err(|cause| in_recording(path, cause))?;
    let header = reader.header().clone();
    let mut observer = Observer {
        row,
        row_error: None,
        trace: keep_trace.then(Vec::new),
        bar: bar.map(|bar| (bar, reader.progress())),
    };
    let pass = match RecordingPass::run(&mut reader, settings, &mut observer) {
        Ok(pass) => pass,
        Err(MvnxError::Rows { .. }) if observer.row_error.is_some() => {
            let e = observer
                .row_error
                .take()
                .unwrap_or_else(|| anyhow::anyhow!("rows"));
            return Err(e).with_context(|| format!("writing the frames of {}", path.display()));
        }
        Err(e) => return Err(in_recording(path, e)),
    };
    let mut notes = Vec::new();
    if pass.legs_assumed {
        notes.push("legs not tracked (UpperBody): legs scored as assumed, not measured".to_owned());
    }
    if pass.optimal.as_ref().is_some_and(|o| !o.h_measured) {
        notes.push(H_NOT_MEASURED.to_owned());
    }
    if let Some(bar) = bar {
        bar.finish_and_clear();
    }
    let report = FileReport {
        file: path.to_owned(),
        configuration: header.subject.configuration.as_str().to_owned(),
        frame_rate_hz: header.subject.frame_rate_hz,
        profile: settings.scoring.profile.name.clone(),
        pass,
        notes,
        outputs: Vec::new(),
    };
    Ok(PassResult {
        report,
        trace: observer.trace.unwrap_or_default(),
    })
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
    settings: &PassSettings,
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
    let bar = progress_bar(bars, path);
    let PassResult { mut report, trace } = run_pass(
        path,
        settings,
        args.all_channels.then_some(mvnx::ChannelSet::ALL),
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
            title: format!("REBA, {name} ({})", settings.scoring.profile.name),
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
    let stream_errors = if args.allow_truncated {
        StreamErrors::KeepFramesRead
    } else {
        StreamErrors::Fail
    };
    let settings =
        args.window
            .pass(args.task.scoring()?, args.optimal.settings(), stream_errors)?;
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
            .map(|file| (file.clone(), score_file(args, &settings, file, &bars)))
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
                let Some(summary) = &r.pass.summary else {
                    continue;
                };
                let s = &summary.reba;
                let bands: Vec<String> = (0..RISK_BANDS.len())
                    .map(|i| format!("{:>6.1}", 100.0 * s.band_share[i]))
                    .collect();
                let optimal = r.pass.optimal.as_ref().map_or_else(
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
                if r.pass.frames_with_errors > 0 {
                    eprintln!(
                        "warning: {}: {} frames skipped, first: {}",
                        file.display(),
                        r.pass.frames_with_errors,
                        r.pass.first_errors.first().map_or("", String::as_str)
                    );
                }
                if let Some(t) = &r.pass.truncated {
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
    if let Some(first) = &report.pass.first_unknown_type {
        eprintln!(
            "warning: {}: {} frames of an unknown type were not scored (not normal, not a \
             calibration pose, no negative index), the first: {first}",
            file.display(),
            report.pass.unknown_type_frames
        );
    }
}

fn optimal(args: &OptimalArgs) -> Result<()> {
    let settings = args.window.pass(
        args.task.scoring()?,
        args.optimal.settings(),
        StreamErrors::Fail,
    )?;
    let bar = progress_bar(&MultiProgress::new(), &args.file);
    let result = run_pass(&args.file, &settings, None, bar.as_ref(), |_| Ok(()), false)?;
    warn_unknown_types(&args.file, &result.report);
    let pass = &result.report.pass;
    let Some(optimal) = pass.optimal else {
        // When frames were skipped, they are why: say how many and the first one's reason.
        let skipped = match pass.first_errors.first() {
            // The same words as the library's `MvnxError::NoFrames` from `optimal_frame`.
            Some(first) => format!(
                ": {} frames were skipped, the first: {first}",
                pass.frames_with_errors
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
