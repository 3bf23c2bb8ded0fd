//! Run the thesis's teleoperation validation task in simulation.
//!
//! `teleop-sim demo` builds the default EW, runs the thesis task with the proposed, the
//! conventional and the clutch controller, and writes logs (CSV, MCAP), figures (thesis Figs. 7,
//! 9, 10) and the summary table into one folder; `teleop-sim run` does the same for any
//! scenario file.
#![allow(clippy::print_stdout, reason = "the CLI prints the summary table")]
#![allow(clippy::print_stderr, reason = "the CLI reports progress and errors")]

use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use anyhow::{Context, Result};
use clap::{Parser, Subcommand};
use indicatif::{ProgressBar, ProgressStyle};
use output_set::OutputSet;
use teleop_sim::output::{LogOptions, write_comparison_with, write_lean_figure};
use teleop_sim::perceptual::Senses;
use teleop_sim::reproduction::{
    EwChoice, Progress, Reproduction, ReproductionSettings, RunSpec, Scope, reproduce,
};
use teleop_sim::scenario::Scenario;
use teleop_sim::sim::{OperatorEw, Run, operator_model, parse_run, run_label, run_with};

#[derive(Debug, Parser)]
#[command(
    name = "teleop-sim",
    version,
    about = "Simulate the ergonomics-based multimodal teleoperation task"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Debug, Subcommand)]
enum Command {
    /// Build the default EW, run the thesis task with every controller, write logs, figures and
    /// the summary table into one folder, and print the table.
    Demo {
        /// Output folder (created if missing).
        #[arg(long, default_value = "teleop-sim-demo")]
        out: PathBuf,
        /// Use a coarse EW (1 cm grid) instead of ew-builder's default: faster, less exact.
        #[arg(long)]
        coarse: bool,
        /// Also run the beyond-reach and the leaning-forward (Appendix E) scenarios.
        #[arg(long)]
        all: bool,
        /// Keep every N-th cycle in the CSV logs (1 to 10000; the MCAP keeps every cycle).
        #[arg(long, default_value_t = 1)]
        csv_every: usize,
    },
    /// Run one scenario (a TOML file or a shipped name) with the chosen controllers.
    Run {
        /// Scenario file, or one of: thesis_task, leaning_forward, beyond_reach.
        scenario: String,
        /// Output folder (created if missing).
        #[arg(long, default_value = "teleop-sim-out")]
        out: PathBuf,
        /// Controllers to run, comma-separated: proposed, proposed-thesis, conventional, clutch;
        /// `-scripted` or `-perceptual` after a name picks the operator (`proposed-scripted`).
        #[arg(
            long,
            value_delimiter = ',',
            default_value = "proposed,conventional,clutch"
        )]
        controllers: Vec<String>,
        /// Use a coarse EW (1 cm grid) instead of ew-builder's default.
        #[arg(long)]
        coarse: bool,
        /// Keep every N-th cycle in the CSV logs (1 to 10000; the MCAP keeps every cycle).
        #[arg(long, default_value_t = 1)]
        csv_every: usize,
    },
}

fn spinner(message: &str) -> ProgressBar {
    let bar = ProgressBar::new_spinner();
    bar.set_style(
        ProgressStyle::with_template("{spinner} {msg} ({elapsed})")
            .unwrap_or_else(|_| ProgressStyle::default_spinner()),
    );
    bar.set_message(message.to_owned());
    bar.enable_steady_tick(Duration::from_millis(120));
    bar
}

fn build_ew(coarse: bool) -> Result<OperatorEw> {
    let bar = spinner(if coarse {
        "building the coarse EW"
    } else {
        "building the default EW (ew-builder)"
    });
    let ew = if coarse {
        OperatorEw::build_coarse(0.01)
    } else {
        OperatorEw::build_default()
    };
    bar.finish_and_clear();
    ew.context("cannot build the ergonomic workspace")
}

fn load_scenario(name_or_path: &str) -> Result<Scenario> {
    let path = Path::new(name_or_path);
    // A name with a directory or an extension is a file, found or not: its error is the
    // library's (the file and the system's reason), never "no shipped scenario".
    let a_file = path.exists() || path.extension().is_some() || path.components().count() > 1;
    if a_file {
        Ok(Scenario::load(path)?)
    } else {
        Scenario::builtin(name_or_path)
            .with_context(|| format!("no scenario file or shipped scenario named {name_or_path}"))
    }
}

fn run_all(scenario: &Scenario, operator: &OperatorEw, specs: &[RunSpec]) -> Result<Vec<Run>> {
    let mut runs = Vec::new();
    for &(kind, model) in specs {
        let model = model.unwrap_or_else(|| operator_model(scenario, kind));
        let label = run_label(kind, model, Senses::default());
        let bar = spinner(&format!("{}: {label}", scenario.name));
        let start = Instant::now();
        let result = run_with(scenario, operator, kind, model, Senses::default());
        bar.finish_and_clear();
        let r = result.with_context(|| format!("run {} with {label} failed", scenario.name))?;
        eprintln!(
            "{}: {label}, {:.1} s simulated in {:.1} s{}",
            scenario.name,
            r.records.last().map_or(0.0, |x| x.time_s),
            start.elapsed().as_secs_f64(),
            box_note(&r)
        );
        runs.push(r);
    }
    Ok(runs)
}

/// A note when the supervisor held the reference at the scenario's work cell.
fn box_note(run: &Run) -> String {
    if run.safety_box_holds == 0 {
        return String::new();
    }
    let (lo, hi) = (run.safety_box.min_in_base_m, run.safety_box.max_in_base_m);
    format!(
        " (the reference was held at the safety box's wall in {} cycles; box [{:.3}, {:.3}, {:.3}] to [{:.3}, {:.3}, {:.3}] m)",
        run.safety_box_holds, lo.x, lo.y, lo.z, hi.x, hi.y, hi.z
    )
}

/// The thesis reproduction (`demo`), with a spinner per stage and a line per finished run.
fn reproduce_with_progress(settings: &ReproductionSettings) -> Result<Reproduction> {
    let mut bar: Option<ProgressBar> = None;
    let mut started = Instant::now();
    let result = reproduce(settings, &mut |stage| match stage {
        Progress::BuildingEw(ew) => {
            bar = Some(spinner(match ew {
                EwChoice::Coarse { .. } => "building the coarse EW",
                EwChoice::Default => "building the default EW (ew-builder)",
            }));
        }
        Progress::RunStarted { scenario, label } => {
            if let Some(b) = bar.take() {
                b.finish_and_clear();
            }
            bar = Some(spinner(&format!("{scenario}: {label}")));
            started = Instant::now();
        }
        Progress::RunFinished {
            scenario,
            label,
            run,
        } => {
            if let Some(b) = bar.take() {
                b.finish_and_clear();
            }
            eprintln!(
                "{scenario}: {label}, {:.1} s simulated in {:.1} s",
                run.records.last().map_or(0.0, |x| x.time_s),
                started.elapsed().as_secs_f64()
            );
        }
    });
    if let Some(b) = bar.take() {
        b.finish_and_clear();
    }
    result.context("the thesis reproduction failed")
}

/// Adds one scenario's comparison to the run's outputs; returns its summary table.
fn write(
    outputs: &mut OutputSet,
    out: &Path,
    scenario: &Scenario,
    operator: &OperatorEw,
    runs: &[Run],
    options: LogOptions,
) -> Result<String> {
    let (table, _) = write_comparison_with(outputs, out, scenario, operator, runs, options)
        .with_context(|| format!("cannot write the outputs into {}", out.display()))?;
    Ok(table)
}

/// Puts the run's outputs in place, all together, and says how many.
fn commit(outputs: OutputSet, out: &Path) -> Result<()> {
    let written = outputs.commit()?;
    eprintln!("wrote {} files into {}", written.len(), out.display());
    Ok(())
}

/// Runs the command. An error is printed on one line, `error: ` and then its chain joined by
/// `: ` (as mvnx and handover print theirs), and the exit code is 1.
/// A closed stdout (`teleop-sim demo | head`) ends quietly with status 141.
fn main() -> std::process::ExitCode {
    let result = output_set::remove_temporaries_on_signal()
        .map_err(anyhow::Error::from)
        .and_then(|()| run_command());
    match result {
        Ok(()) => std::process::ExitCode::SUCCESS,
        Err(error) if error.chain().any(output_set::is_broken_pipe) => {
            std::process::ExitCode::from(output_set::BROKEN_PIPE_EXIT_STATUS)
        }
        Err(error) => {
            eprintln!("error: {error:#}");
            std::process::ExitCode::FAILURE
        }
    }
}

/// Checks `--csv-every` before any work is done.
fn log_options(csv_every: usize) -> Result<LogOptions> {
    let max = teleop_sim::record::MAX_CSV_EVERY;
    anyhow::ensure!(
        (1..=max).contains(&csv_every),
        "--csv-every {csv_every} is out of range: allowed 1 to {max}"
    );
    Ok(LogOptions { csv_every })
}

fn run_command() -> Result<()> {
    let cli = Cli::parse();
    match cli.command {
        Command::Demo {
            out,
            coarse,
            all,
            csv_every,
        } => {
            let options = log_options(csv_every)?;
            let settings = ReproductionSettings {
                ew: if coarse {
                    EwChoice::Coarse { resolution_m: 0.01 }
                } else {
                    EwChoice::Default
                },
                scope: if all {
                    Scope::WithAppendices
                } else {
                    Scope::ThesisTask
                },
            };
            let reproduction = reproduce_with_progress(&settings)?;
            // Every file of the demo is one set: in place together when all are written.
            let mut outputs = OutputSet::new();
            let written = reproduction
                .write_into(&mut outputs, &out, options)
                .with_context(|| format!("cannot write the outputs into {}", out.display()))?;
            commit(outputs, &out)?;
            output_set::println(written.tables)?;
        }
        Command::Run {
            scenario,
            out,
            controllers,
            coarse,
            csv_every,
        } => {
            let options = log_options(csv_every)?;
            let scenario = load_scenario(&scenario)?;
            let kinds = controllers
                .iter()
                .map(|c| parse_run(c.trim()))
                .collect::<Result<Vec<_>, _>>()
                .context("bad --controllers")?;
            let operator = build_ew(coarse)?;
            let runs = run_all(&scenario, &operator, &kinds)?;
            let mut outputs = OutputSet::new();
            let table = write(&mut outputs, &out, &scenario, &operator, &runs, options)?;
            if scenario
                .steps
                .iter()
                .any(|s| matches!(s, teleop_sim::policy::TaskStep::Lean { .. }))
            {
                for r in &runs {
                    write_lean_figure(
                        &mut outputs,
                        &out,
                        &format!("{}_{}", scenario.name, r.label),
                        &scenario,
                        &operator,
                        r,
                    )?;
                }
            }
            commit(outputs, &out)?;
            output_set::println(table)?;
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::load_scenario;

    #[test]
    fn a_scenario_is_a_shipped_name_or_a_file_and_a_missing_file_says_why_once() {
        assert!(load_scenario("thesis_task").is_ok());
        let unknown = format!("{:#}", load_scenario("nonsense").unwrap_err());
        assert!(unknown.contains("beyond_reach"), "{unknown}");
        let dir = tempfile::tempdir().unwrap();
        for missing in [
            dir.path().join("missing.toml"),
            dir.path().join("sub/missing"),
        ] {
            let name = missing.to_str().unwrap();
            let error = format!("{:#}", load_scenario(name).unwrap_err());
            let reason = std::fs::read(&missing).unwrap_err().to_string();
            assert!(error.contains(name), "{error}");
            assert_eq!(error.matches(reason.as_str()).count(), 1, "{error}");
            assert!(!error.contains("shipped"), "{error}");
        }
    }
}
