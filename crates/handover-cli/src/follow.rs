//! `handover follow`: targets that follow the worker, from MVN's network stream, as JSON Lines.

use std::io::Write;
use std::net::{IpAddr, UdpSocket};
use std::path::PathBuf;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use anyhow::{Context, Result, bail};
use handover::mvnx::{Configuration, Handedness, OptimalSettings, ScoringSettings};
use handover::{FollowSettings, HandoverPlanner, TargetFollower, TaskDescription, worker_point_of};
use mvn_stream::{LiveReba, LiveSettings, Reassembler, SampleAssembler};
use output_set::OutputSet;

use super::{Hand, Scoring};

/// Most updates `--max-updates` may ask for.
const MAX_UPDATES: u64 = 10_000_000;

#[derive(Debug, Clone, Copy, clap::ValueEnum)]
pub(crate) enum Suit {
    /// Legs tracked.
    FullBody,
    /// Legs not tracked: h comes from the task's `worker_to_robot.hand_height_m`.
    UpperBody,
}

#[derive(Debug, clap::Args)]
pub(crate) struct FollowArgs {
    /// Task description (TOML); see `handover example-task`.
    #[arg(long)]
    task: PathBuf,
    /// UDP port of MVN's network stream (MVN's default: 9763; 0: any, printed at start).
    #[arg(long)]
    port: u16,
    /// Address to listen on.
    #[arg(long, default_value = "0.0.0.0")]
    bind: IpAddr,
    /// The stream's character ID of the worker.
    #[arg(long, default_value_t = 0)]
    character: u8,
    /// Whether the suit tracks the legs.
    #[arg(long, value_enum, default_value_t = Suit::FullBody)]
    configuration: Suit,
    /// The worker's dominant hand.
    #[arg(long, value_enum, default_value_t = Hand::Right)]
    hand: Hand,
    /// REBA method.
    #[arg(long, value_enum, default_value_t = Scoring::ImuThesis)]
    scoring: Scoring,
    /// Window of the live optimal frame, seconds, in (0, 3600].
    #[arg(long, default_value_t = 10.0)]
    optimal_window_s: f64,
    /// Seconds between updates (one JSON line each), in [0.01, 10].
    #[arg(long, default_value_t = 0.1)]
    update_interval_s: f64,
    /// Deadband of the worker point, m, in [0, 0.5].
    #[arg(long, default_value_t = 0.03)]
    hysteresis_m: f64,
    /// Fastest target motion, m/s, in (0, 1].
    #[arg(long, default_value_t = 0.05)]
    max_speed_m_per_s: f64,
    /// A worker point older than this holds the targets, s, in (0, 60].
    #[arg(long, default_value_t = 0.5)]
    stale_after_s: f64,
    /// Stop after this many updates (1..=10000000).
    #[arg(long)]
    max_updates: Option<u64>,
    /// Stop after this many seconds without a datagram, in (0, 86400].
    #[arg(long)]
    idle_timeout_s: Option<f64>,
    /// Also write the JSON Lines to this file (complete when the run ends).
    #[arg(short, long)]
    output: Option<PathBuf>,
}

pub(crate) fn run_follow(args: &FollowArgs) -> Result<()> {
    if let Some(n) = args.max_updates
        && !(1..=MAX_UPDATES).contains(&n)
    {
        bail!("--max-updates {n} is out of range: expected 1..={MAX_UPDATES}");
    }
    if let Some(t) = args.idle_timeout_s
        && !(t > 0.0 && t <= 86_400.0)
    {
        bail!("--idle-timeout-s {t} is out of range: expected above 0 and at most 86400");
    }
    if !(0.01..=10.0).contains(&args.update_interval_s) {
        bail!(
            "--update-interval-s {} is out of range: expected 0.01..=10",
            args.update_interval_s
        );
    }
    let task = TaskDescription::read(&args.task)?;
    let scoring = match args.scoring {
        Scoring::ImuThesis => ScoringSettings::imu_thesis(task.reba),
        Scoring::Standard => ScoringSettings::standard(task.reba),
    };
    let handedness = match args.hand {
        Hand::Left => Handedness::Left,
        Hand::Right => Handedness::Right,
    };
    let optimal = OptimalSettings {
        d_min_m: task.safety.d_range_m[0],
        d_max_m: task.safety.d_range_m[1],
        ..OptimalSettings::new(handedness)
    };
    let mut live = LiveReba::new(LiveSettings {
        scoring,
        optimal,
        configuration: match args.configuration {
            Suit::FullBody => Configuration::FullBody,
            Suit::UpperBody => Configuration::UpperBody,
        },
        summary_window_s: args.optimal_window_s,
        optimal_window_s: args.optimal_window_s,
    })
    .context("--optimal-window-s")?;
    let mut follower = TargetFollower::new(
        HandoverPlanner::sawyer(task.clone())?,
        FollowSettings {
            hysteresis_m: args.hysteresis_m,
            max_speed_m_per_s: args.max_speed_m_per_s,
            stale_after_s: args.stale_after_s,
        },
    )?;
    let stop = Arc::new(AtomicBool::new(false));
    for signal in [signal_hook::consts::SIGINT, signal_hook::consts::SIGTERM] {
        signal_hook::flag::register(signal, Arc::clone(&stop))
            .context("installing the Ctrl-C handler")?;
    }
    let socket = UdpSocket::bind((args.bind, args.port))
        .with_context(|| format!("listening on {}:{}", args.bind, args.port))?;
    let period = Duration::from_secs_f64(args.update_interval_s);
    socket
        .set_read_timeout(Some(period.min(Duration::from_millis(50))))
        .context("setting the socket's read timeout")?;
    let listen = socket.local_addr().context("the socket's address")?;
    let mut stderr = std::io::stderr().lock();
    let _ = writeln!(
        stderr,
        "handover follow: listening on {listen} (Ctrl-C ends)"
    );
    drop(stderr);

    let mut outputs = OutputSet::new();
    let mut file = match &args.output {
        Some(path) => Some(outputs.create(path)?),
        None => None,
    };
    let (mut reassembler, mut samples) = (Reassembler::new(), SampleAssembler::new());
    let start = Instant::now();
    let mut last_datagram = Instant::now();
    let mut next_update = start + period;
    let mut fresh = false;
    let mut updates = 0u64;
    // Updates that had a new sample of the worker: none means nothing was followed.
    let mut followed_samples = 0u64;
    let mut buf = vec![0u8; 65_536];
    loop {
        if stop.load(Ordering::SeqCst)
            || args.max_updates.is_some_and(|n| updates >= n)
            || args
                .idle_timeout_s
                .is_some_and(|t| last_datagram.elapsed().as_secs_f64() > t)
        {
            break;
        }
        match socket.recv(&mut buf) {
            Ok(n) => {
                last_datagram = Instant::now();
                // Defective datagrams and samples are counted by the stream's types; a frame
                // the scorer rejects is left out. Neither moves the target.
                if let Ok(Some(m)) = reassembler.push(&buf[..n])
                    && m.header.character_id == args.character
                    && let Ok(Some(s)) = samples.push(&m)
                    && live.push(&s.frame).is_ok()
                {
                    fresh = true;
                }
            }
            Err(e)
                if matches!(
                    e.kind(),
                    std::io::ErrorKind::WouldBlock
                        | std::io::ErrorKind::TimedOut
                        | std::io::ErrorKind::Interrupted
                ) => {}
            Err(e) => return Err(e).context(format!("receiving on {listen}")),
        }
        if Instant::now() < next_update {
            continue;
        }
        next_update += period;
        // Only a new sample gives a new point: without one the follower ages the last one
        // and holds once it is stale.
        let point = if std::mem::take(&mut fresh) {
            followed_samples += 1;
            live.optimal().ok().map(|o| worker_point_of(&o, &task))
        } else {
            None
        };
        let update = follower.update(start.elapsed().as_secs_f64(), point)?;
        let line = serde_json::to_string(&update).context("an update as JSON")?;
        output_set::println(&line)?;
        if let Some(f) = file.as_mut() {
            writeln!(f, "{line}").map_err(|e| f.error(e))?;
        }
        updates += 1;
    }
    if let Some(f) = file {
        f.finish()?;
        outputs.commit()?;
    }
    // The exit status says whether anything was done: updates without a sample only held.
    if followed_samples == 0 {
        bail!(
            "nothing followed: no scored frame of character {} arrived on {listen}",
            args.character
        );
    }
    Ok(())
}
