//! `mvnx live`: REBA from MVN's network stream, a table in the terminal, the per-frame CSV and
//! the summary, ended by Ctrl-C (or a sample count, or silence) with everything written.

use std::io::Write;
use std::net::{IpAddr, UdpSocket};
use std::path::PathBuf;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use anyhow::{Context, Result, bail};
use clap::Args;
use mvn_stream::{
    LiveReba, LiveSettings, Reassembler, SampleAssembler, StreamStats, WindowSummary,
};
use mvnx::frames_csv::{CSV_HEADER, write_csv_row};
use mvnx::summary::{RISK_BANDS, Summary, SummaryBuilder, risk_name};
use mvnx::{Configuration, OptimalFrame};
use output_set::OutputSet;

use super::{ConfigurationArg, OptimalChoice, TaskArgs};

/// Most samples `--max-samples` may ask for (a day at 240 Hz).
const MAX_SAMPLES: u64 = 20_736_000;
/// Errors printed one per line before they are only counted.
const ERRORS_PRINTED: u64 = 10;

#[derive(Debug, Args)]
pub(crate) struct LiveArgs {
    /// UDP port to listen on (MVN's default: 9763; 0: any free port, printed at start).
    #[arg(long)]
    port: u16,
    /// Address to listen on (0.0.0.0: every interface; 127.0.0.1: this machine only).
    #[arg(long, default_value = "0.0.0.0")]
    bind: IpAddr,
    /// The character to score (the stream's character ID).
    #[arg(long, default_value_t = 0)]
    character: u8,
    /// Whether the suit tracks the legs (the stream does not say).
    #[arg(long, value_enum, default_value_t = ConfigurationArg::FullBody)]
    configuration: ConfigurationArg,
    #[command(flatten)]
    task: TaskArgs,
    #[command(flatten)]
    optimal: OptimalChoice,
    /// Sliding window of the summary, seconds, in (0, 3600].
    #[arg(long, default_value_t = 10.0)]
    window_s: f64,
    /// Window of the live optimal frame, seconds, in (0, 3600].
    #[arg(long, default_value_t = 60.0)]
    optimal_window_s: f64,
    /// Seconds between table rows, in [0.05, 60].
    #[arg(long, default_value_t = 0.5)]
    table_interval_s: f64,
    /// Folder for live.frames.csv and live.summary.json.
    #[arg(long, short, default_value = ".")]
    output_dir: PathBuf,
    /// Stop after this many scored frames (1..=20736000).
    #[arg(long)]
    max_samples: Option<u64>,
    /// Stop after this many seconds without a datagram, in (0, 86400].
    #[arg(long)]
    idle_timeout_s: Option<f64>,
}

#[derive(Debug, serde::Serialize)]
struct LiveReport {
    listen: String,
    character: u8,
    profile: String,
    configuration: String,
    frames_scored: u64,
    frames_rejected: u64,
    first_errors: Vec<String>,
    stream: StreamCounts,
    /// Every frame scored, as `mvnx score` summarises a recording.
    summary: Option<Summary>,
    /// The last sliding window.
    window: Option<WindowReport>,
    /// The optimal frame of the last optimal window.
    optimal: Option<OptimalFrame>,
    ended_by: String,
    outputs: Vec<PathBuf>,
}

#[derive(Debug, serde::Serialize)]
struct StreamCounts {
    datagrams: u64,
    messages: u64,
    unknown_type: u64,
    truncated: u64,
    corrupt: u64,
    incomplete_split: u64,
    duplicate: u64,
    stale: u64,
    samples: u64,
    samples_incomplete: u64,
    samples_stale: u64,
    samples_rejected: u64,
    other_characters: u64,
}

#[derive(Debug, serde::Serialize)]
struct WindowReport {
    window_s: f64,
    frames: usize,
    span_s: f64,
    band_share: Vec<(String, f64)>,
    current: u8,
    current_risk: String,
    worst: u8,
    worst_time_s: f64,
    mean: f64,
}

fn window_report(w: &WindowSummary, window_s: f64) -> WindowReport {
    WindowReport {
        window_s,
        frames: w.frames,
        span_s: w.span_s,
        band_share: RISK_BANDS
            .iter()
            .zip(w.band_share)
            .map(|(r, s)| (risk_name(*r).to_owned(), s))
            .collect(),
        current: w.current,
        current_risk: risk_name(w.current_risk).to_owned(),
        worst: w.worst,
        worst_time_s: w.worst_time_s,
        mean: w.mean,
    }
}

pub(crate) fn live(args: &LiveArgs) -> Result<()> {
    if let Some(n) = args.max_samples
        && !(1..=MAX_SAMPLES).contains(&n)
    {
        bail!("--max-samples {n} is out of range: expected 1..={MAX_SAMPLES}");
    }
    if let Some(t) = args.idle_timeout_s
        && !(t > 0.0 && t <= 86_400.0)
    {
        bail!("--idle-timeout-s {t} is out of range: expected above 0 and at most 86400");
    }
    if !(args.table_interval_s >= 0.05 && args.table_interval_s <= 60.0) {
        bail!(
            "--table-interval-s {} is out of range: expected 0.05..=60",
            args.table_interval_s
        );
    }
    let configuration = match args.configuration {
        ConfigurationArg::FullBody => Configuration::FullBody,
        ConfigurationArg::UpperBody => Configuration::UpperBody,
    };
    let settings = LiveSettings {
        scoring: args.task.scoring()?,
        optimal: args.optimal.settings(),
        configuration: configuration.clone(),
        summary_window_s: args.window_s,
        optimal_window_s: args.optimal_window_s,
    };
    let mut live = LiveReba::new(settings).context("--window-s / --optimal-window-s")?;
    let stop = Arc::new(AtomicBool::new(false));
    for signal in [signal_hook::consts::SIGINT, signal_hook::consts::SIGTERM] {
        signal_hook::flag::register(signal, Arc::clone(&stop))
            .context("installing the Ctrl-C handler")?;
    }
    let socket = UdpSocket::bind((args.bind, args.port))
        .with_context(|| format!("listening on {}:{}", args.bind, args.port))?;
    socket
        .set_read_timeout(Some(Duration::from_millis(100)))
        .context("setting the socket's read timeout")?;
    let listen = socket.local_addr().context("the socket's address")?;
    eprintln!("mvnx live: listening on {listen} (Ctrl-C ends and writes the summary)");

    let mut outputs = OutputSet::new();
    let csv_path = args.output_dir.join("live.frames.csv");
    let mut csv = outputs.create(&csv_path)?;
    writeln!(csv, "{CSV_HEADER}").map_err(|e| csv.error(e))?;

    let mut reassembler = Reassembler::new();
    let mut samples = SampleAssembler::new();
    let mut overall = SummaryBuilder::new();
    let mut errors_seen = 0u64;
    let mut first_errors = Vec::new();
    let mut other_characters = 0u64;
    let mut scored = 0u64;
    let mut last_datagram = Instant::now();
    let mut last_row: Option<Instant> = None;
    let mut buf = vec![0u8; 65_536];
    let mut note = |e: &dyn std::fmt::Display, first_errors: &mut Vec<String>| {
        errors_seen += 1;
        if errors_seen <= ERRORS_PRINTED {
            eprintln!("mvnx live: dropped: {e}");
            first_errors.push(e.to_string());
        }
    };
    outln_table_header()?;
    let ended_by = loop {
        if stop.load(Ordering::SeqCst) {
            break "signal (Ctrl-C)".to_owned();
        }
        if args.max_samples.is_some_and(|n| scored >= n) {
            break format!("--max-samples {scored}");
        }
        if let Some(t) = args.idle_timeout_s
            && last_datagram.elapsed().as_secs_f64() > t
        {
            break format!("--idle-timeout-s {t}: no datagram for that long");
        }
        let n = match socket.recv(&mut buf) {
            Ok(n) => n,
            Err(e)
                if matches!(
                    e.kind(),
                    std::io::ErrorKind::WouldBlock
                        | std::io::ErrorKind::TimedOut
                        | std::io::ErrorKind::Interrupted
                ) =>
            {
                continue;
            }
            Err(e) => return Err(e).context(format!("receiving on {listen}")),
        };
        last_datagram = Instant::now();
        let message = match reassembler.push(&buf[..n]) {
            Ok(Some(m)) => m,
            Ok(None) => continue,
            Err(e) => {
                note(&e, &mut first_errors);
                continue;
            }
        };
        if message.header.character_id != args.character {
            other_characters += 1;
            continue;
        }
        let sample = match samples.push(&message) {
            Ok(Some(s)) => s,
            Ok(None) => continue,
            Err(e) => {
                note(&e, &mut first_errors);
                continue;
            }
        };
        let score = match live.push(&sample.frame) {
            Ok(s) => s,
            Err(e) => {
                note(&e, &mut first_errors);
                continue;
            }
        };
        scored += 1;
        overall.push(&score);
        write_csv_row(&mut csv, &score).map_err(|e| csv.error(e))?;
        if last_row.is_none_or(|t| t.elapsed().as_secs_f64() >= args.table_interval_s) {
            last_row = Some(Instant::now());
            table_row(&live, &score)?;
        }
    };
    csv.finish()?;
    let stats: StreamStats = reassembler.stats().clone();
    let sample_stats = samples.stats();
    let window = live.summary();
    let optimal = live.optimal().ok();
    let summary_path = args.output_dir.join("live.summary.json");
    let mut report = LiveReport {
        listen: listen.to_string(),
        character: args.character,
        profile: live.settings().scoring.profile.name.clone(),
        configuration: configuration.as_str().to_owned(),
        frames_scored: scored,
        frames_rejected: live.rejected(),
        first_errors,
        stream: StreamCounts {
            datagrams: stats.datagrams,
            messages: stats.messages,
            unknown_type: stats.unknown_type,
            truncated: stats.truncated,
            corrupt: stats.corrupt,
            incomplete_split: stats.incomplete,
            duplicate: stats.duplicate,
            stale: stats.stale,
            samples: sample_stats.samples,
            samples_incomplete: sample_stats.incomplete,
            samples_stale: sample_stats.stale,
            samples_rejected: sample_stats.rejected,
            other_characters,
        },
        summary: overall.summary(),
        window: window.as_ref().map(|w| window_report(w, args.window_s)),
        optimal,
        ended_by: ended_by.clone(),
        outputs: vec![csv_path, summary_path.clone()],
    };
    report.outputs.sort();
    let json = serde_json::to_vec_pretty(&report).context("the summary as JSON")?;
    outputs.write(&summary_path, &json)?;
    outputs.commit()?;
    output_set::println(format_args!(
        "mvnx live: ended by {ended_by}; {scored} frames scored, {} datagrams ({} dropped, {} of unknown types); wrote {} and {}",
        stats.datagrams,
        stats.dropped(),
        stats.unknown_type,
        report.outputs[0].display(),
        report.outputs[1].display()
    ))?;
    // The exit status says whether anything was done: the outputs record the empty run, but a
    // run that scored no frame failed (a wrong port, character or firewall).
    if scored == 0 {
        bail!(
            "nothing scored: no frame of character {} arrived on {}",
            args.character,
            report.listen
        );
    }
    Ok(())
}

fn outln_table_header() -> Result<()> {
    output_set::println(
        "    time_s    frame reba risk       | window: negl  low   med   high  v.high worst |   h_m    d_m",
    )?;
    Ok(())
}

fn table_row(live: &LiveReba, score: &mvnx::FrameScore) -> Result<()> {
    let Some(w) = live.summary() else {
        return Ok(());
    };
    let shares: String = w
        .band_share
        .iter()
        .map(|s| format!("{:5.1} ", 100.0 * s))
        .collect();
    let hd = live.optimal().map_or_else(
        |_| "     -      -".to_owned(),
        |o| format!("{:6.3} {:6.3}", o.h_m, o.d_m),
    );
    output_set::println(format_args!(
        "{:10.3} {:8} {:4} {:10} |         {shares}{:5} | {hd}",
        score.time_s,
        score.frame_index,
        score.reba.score,
        risk_name(score.reba.risk),
        w.worst
    ))?;
    Ok(())
}
