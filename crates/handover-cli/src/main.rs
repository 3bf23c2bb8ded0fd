//! `handover`: plan REBA-driven cobot handover targets from an MVNX recording.
//!
//! `handover plan --task TASK.toml --mvnx PRACTICE.mvnx --hand right` scores the recording with
//! REBA (`--from`/`--to` and `--drop-idle` as in `mvnx optimal`: the same pass of the mvnx
//! library, so the same frame), takes the worker's optimal point `(h, d)`, turns it into the task's robot targets,
//! solves IK for each on the Sawyer and plans the moves. The report (optimal frame, targets,
//! joint solutions, reachability, plan) is printed as JSON; `--output` also writes the plan.
//! A target beyond a safety bound or out of reach is an error (exit status 1): no plan is
//! written. `handover example-task` prints the thesis's task file to start from.
//!
//! Standard output goes through `output_set::print`: a closed pipe ends quietly with status
//! 141, a full disk is a one-line error with status 1 (never a panic).

use std::io::Write;
use std::path::PathBuf;
use std::time::Duration;

use anyhow::{Context, Result, bail};
use clap::{Parser, Subcommand, ValueEnum};
use handover::mvnx::idle::IdleSettings;
use handover::mvnx::pass::{PassSettings, TimeWindow};
use handover::mvnx::{
    AnteroposteriorAxis, Handedness, OptimalFrame, OptimalRule, OptimalSettings, ScoringSettings,
};
use handover::{HandoverPlanner, Plan, TargetSet, TargetSolution, TaskDescription, WorkerPoint};
use serde::Serialize;

mod follow;

/// Plan cobot handover targets from a worker's practice recording.
#[derive(Debug, Parser)]
#[command(version, about, long_about = None)]
struct Args {
    #[command(subcommand)]
    command: Command,
}

#[derive(Debug, Subcommand)]
enum Command {
    /// Targets, IK solutions, reachability and the plan, as JSON on stdout.
    Plan(PlanArgs),
    /// Targets that follow the worker, from MVN's network stream: one JSON line per update
    /// (deadband, rate limit, safety box, IK), until Ctrl-C.
    Follow(follow::FollowArgs),
    /// Print a shipped task file (the thesis's trials) to start a new one from.
    ExampleTask {
        /// Which of the thesis's trials.
        #[arg(long, value_enum, default_value_t = Trial::Collaborative)]
        trial: Trial,
    },
}

#[derive(Debug, Clone, Copy, ValueEnum)]
enum Trial {
    /// Trial type 3: the board follows the worker's optimal point (bottom, center, top, exchange).
    Collaborative,
    /// Trial type 2: fixed board pose and exchange pose.
    Fixed,
}

#[derive(Debug, clap::Args)]
struct PlanArgs {
    /// Task description (TOML); see `handover example-task`.
    #[arg(long)]
    task: PathBuf,
    /// Practice recording (MVNX, plain or gzip).
    #[arg(long, required_unless_present = "h_m", conflicts_with_all = ["h_m", "d_m"])]
    mvnx: Option<PathBuf>,
    /// The worker's dominant hand.
    #[arg(long, value_enum, default_value_t = Hand::Right)]
    hand: Hand,
    /// How the optimal frame is chosen.
    #[arg(long, value_enum, default_value_t = Rule::LongestRun)]
    rule: Rule,
    /// Median window of the longest-run rule, frames (odd).
    #[arg(long, default_value_t = 5)]
    median_window: usize,
    /// Axis along which d is measured.
    #[arg(long, value_enum, default_value_t = Axis::PelvisHeading)]
    axis: Axis,
    /// REBA method for the recording.
    #[arg(long, value_enum, default_value_t = Scoring::ImuThesis)]
    scoring: Scoring,
    /// Ignore the recording's frames before this time, seconds since its start (as `mvnx
    /// optimal --from`).
    #[arg(long, value_name = "SECONDS", requires = "mvnx")]
    from: Option<f64>,
    /// Ignore the recording's frames after this time, seconds (as `mvnx optimal --to`).
    #[arg(long, value_name = "SECONDS", requires = "mvnx")]
    to: Option<f64>,
    /// Drop idle standing periods (trunk upright, pelvis and hands still) before the search
    /// (as `mvnx optimal --drop-idle`).
    #[arg(long, requires = "mvnx")]
    drop_idle: bool,
    /// Shortest stillness that counts as idle, seconds.
    #[arg(long, default_value_t = IdleSettings::default().min_duration_s)]
    idle_min_s: f64,
    /// How far pelvis and hands may drift while idle, metres.
    #[arg(long, default_value_t = IdleSettings::default().radius_m)]
    idle_radius_m: f64,
    /// Give h directly (m) instead of a recording.
    #[arg(long = "h", requires = "d_m")]
    h_m: Option<f64>,
    /// Give d directly (m) instead of a recording.
    #[arg(long = "d", requires = "h_m")]
    d_m: Option<f64>,
    /// Also write the plan (JSON) to this file, only when every target is reachable: whole or
    /// not at all (a device or FIFO is written into; a symlink's target is replaced).
    #[arg(short, long)]
    output: Option<PathBuf>,
}

#[derive(Debug, Clone, Copy, ValueEnum)]
enum Hand {
    Left,
    Right,
}

#[derive(Debug, Clone, Copy, ValueEnum)]
enum Rule {
    /// The centre of the longest run at the lowest median-filtered score (recommended).
    LongestRun,
    /// The first frame with the lowest score (the thesis).
    FirstMinimum,
}

#[derive(Debug, Clone, Copy, ValueEnum)]
enum Axis {
    /// The pelvis's forward axis, made horizontal (recommended).
    PelvisHeading,
    /// Global x.
    GlobalX,
    /// Global y (the thesis's code).
    GlobalY,
}

#[derive(Debug, Clone, Copy, ValueEnum)]
enum Scoring {
    /// The IMU thesis's REBA profile.
    ImuThesis,
    /// The published REBA method.
    Standard,
}

/// The JSON report.
#[derive(Debug, Serialize)]
struct Report<'a> {
    task: &'a str,
    /// The optimal frame of the recording (absent when h and d were given).
    optimal_frame: Option<OptimalFrame>,
    targets: &'a TargetSet,
    solutions: &'a [TargetSolution],
    all_reachable: bool,
    /// The plan (absent when a target is unreachable).
    plan: Option<&'a Plan>,
}

fn main() -> std::process::ExitCode {
    let args = Args::parse();
    let result = if let Command::Follow(follow) = &args.command {
        // `follow` ends on Ctrl-C by finishing its output: it handles the signal itself.
        follow::run_follow(follow)
    } else {
        output_set::remove_temporaries_on_signal()
            .map_err(anyhow::Error::from)
            .and_then(|()| run(args))
    };
    match result {
        Ok(()) => std::process::ExitCode::SUCCESS,
        // `handover ... | head`: the reader has gone; end quietly, as a shell reports it.
        Err(error) if error.chain().any(output_set::is_broken_pipe) => {
            std::process::ExitCode::from(output_set::BROKEN_PIPE_EXIT_STATUS)
        }
        Err(error) => {
            // Every cause, outermost first, on stderr.
            let mut stderr = std::io::stderr().lock();
            let _ = writeln!(stderr, "error: {error:#}");
            std::process::ExitCode::FAILURE
        }
    }
}

fn run(args: Args) -> Result<()> {
    match args.command {
        Command::ExampleTask { trial } => {
            let text = match trial {
                Trial::Collaborative => handover::THESIS_TRIAL_TYPE_3_TOML,
                Trial::Fixed => handover::THESIS_TRIAL_TYPE_2_TOML,
            };
            output_set::print(text)?;
            Ok(())
        }
        Command::Plan(plan) => run_plan(&plan),
        Command::Follow(follow) => follow::run_follow(&follow),
    }
}

fn run_plan(args: &PlanArgs) -> Result<()> {
    let task = TaskDescription::read(&args.task)?;
    let (optimal_frame, worker) = match (&args.mvnx, args.h_m, args.d_m) {
        (Some(path), _, _) => {
            let handedness = match args.hand {
                Hand::Left => Handedness::Left,
                Hand::Right => Handedness::Right,
            };
            let rule = match args.rule {
                Rule::LongestRun => OptimalRule::LongestRunCentre {
                    median_window_frames: args.median_window,
                },
                Rule::FirstMinimum => OptimalRule::FirstMinimum,
            };
            let settings = OptimalSettings {
                rule,
                axis: match args.axis {
                    Axis::PelvisHeading => AnteroposteriorAxis::PelvisHeading,
                    Axis::GlobalX => AnteroposteriorAxis::GlobalX,
                    Axis::GlobalY => AnteroposteriorAxis::GlobalY,
                },
                ..OptimalSettings::new(handedness)
            };
            let scoring = match args.scoring {
                Scoring::ImuThesis => ScoringSettings::imu_thesis(task.reba),
                Scoring::Standard => ScoringSettings::standard(task.reba),
            };
            let window = TimeWindow::new(args.from, args.to).map_err(|_| {
                anyhow::anyhow!(
                    "--from {} --to {} is not a time window: expected from <= to",
                    args.from.unwrap_or(f64::NEG_INFINITY),
                    args.to.unwrap_or(f64::INFINITY)
                )
            })?;
            let pass = PassSettings {
                window,
                idle: args.drop_idle.then(|| IdleSettings {
                    min_duration_s: args.idle_min_s,
                    radius_m: args.idle_radius_m,
                    ..IdleSettings::default()
                }),
                ..PassSettings::new(scoring, settings)
            };
            pass.validate()?;
            let spinner = indicatif::ProgressBar::new_spinner()
                .with_message(format!("scoring {}", path.display()));
            spinner.enable_steady_tick(Duration::from_millis(120));
            let result = handover::optimal_worker_point(path, &pass, &task);
            spinner.finish_and_clear();
            let (frame, point) = result?;
            if !frame.h_measured {
                // The toe of an upper-body recording is not tracked: its h is no measurement.
                let _ = if task.worker_to_robot.hand_height_m.is_some() {
                    writeln!(
                        std::io::stderr().lock(),
                        "note: {}: the legs of this recording are not tracked (upper body): \
                         h = {:.3} m is the task file's worker_to_robot.hand_height_m",
                        path.display(),
                        point.h_m
                    )
                } else {
                    writeln!(
                        std::io::stderr().lock(),
                        "note: {}: h = {:.3} m is not measured: the legs of this recording are \
                         not tracked (upper body), so the toe h is taken from is not on the \
                         worker's floor; measure h and set worker_to_robot.hand_height_m in the \
                         task file, or give h and d (--h H --d D)",
                        path.display(),
                        point.h_m
                    )
                };
            }
            (Some(frame), point)
        }
        (None, Some(h_m), Some(d_m)) => (None, WorkerPoint { h_m, d_m }),
        _ => bail!("give either --mvnx or both --h and --d"),
    };
    let targets = handover::targets(&task, worker)?;
    let mut planner = HandoverPlanner::sawyer(task)?;
    let solutions = planner.solve(&targets)?;
    let plan = planner.plan(&targets, &solutions);
    let report = Report {
        task: &planner.task().name,
        optimal_frame,
        targets: &targets,
        solutions: &solutions,
        all_reachable: plan.is_ok(),
        plan: plan.as_ref().ok(),
    };
    let json = serde_json::to_string_pretty(&report).context("cannot serialise the report")?;
    // The plan file is staged before the report is printed and put in place after it, so a
    // run that cannot print its report (a closed or full stdout) leaves no new plan either.
    let mut outputs = output_set::OutputSet::new();
    if let (Some(path), Ok(plan)) = (&args.output, &plan) {
        let bytes = serde_json::to_vec_pretty(plan).context("cannot serialise the plan")?;
        outputs
            .write(path, &bytes)
            .context("cannot write the plan")?;
    }
    output_set::println(json)?;
    plan?;
    outputs.commit().context("cannot write the plan")?;
    Ok(())
}
