//! The thesis reproduction, as one call: what `teleop-sim demo` runs.
//!
//! [`reproduce`] builds the operator's EW, runs the thesis's validation task (the shipped
//! `thesis_task` scenario) with every controller of [`COMPARED`] and the proposed controller
//! once more with the other operator model ([`demo_runs`]: the perceptual and the scripted
//! operator side by side) and, with [`Scope::WithAppendices`], the `beyond_reach` scenario
//! with the same four and `leaning_forward` (Appendix E) with the proposed controller. [`Reproduction::write_into`]
//! adds the logs, the thesis's figures (Figs. 7, 9, 10; Fig. E.1 for the lean) and the summary
//! tables to an [`OutputSet`]; the caller commits it.
//!
//! ```no_run
//! use teleop_sim::reproduction::{EwChoice, ReproductionSettings, Scope, reproduce};
//!
//! let settings = ReproductionSettings { ew: EwChoice::Coarse { resolution_m: 0.01 }, scope: Scope::ThesisTask };
//! let reproduction = reproduce(&settings, &mut |_| {})?;
//! let mut outputs = output_set::OutputSet::new();
//! let written = reproduction.write_into(&mut outputs, "teleop-sim-demo".as_ref(), Default::default())?;
//! outputs.commit()?;
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

use std::path::{Path, PathBuf};

use output_set::OutputSet;

use crate::error::SimError;
use crate::output::{LogOptions, write_comparison_with, write_lean_figure};
use crate::perceptual::Senses;
use crate::policy::OperatorModel;
use crate::scenario::Scenario;
use crate::sim::{COMPARED, ControllerKind, OperatorEw, Run, operator_model, run_label, run_with};

/// One run of a comparison: the controller and the operator model (`None`: the scenario's
/// model for that controller, [`operator_model`]).
pub type RunSpec = (ControllerKind, Option<OperatorModel>);

/// The runs `teleop-sim demo` compares in `scenario`: every controller of [`COMPARED`] with
/// the scenario's operator, then the proposed controller with the other operator model.
#[must_use]
pub fn demo_runs(scenario: &Scenario) -> Vec<RunSpec> {
    let mut runs: Vec<RunSpec> = COMPARED.iter().map(|&k| (k, None)).collect();
    let other = match operator_model(scenario, ControllerKind::Proposed) {
        OperatorModel::Perceptual => OperatorModel::Scripted,
        OperatorModel::Scripted => OperatorModel::Perceptual,
    };
    runs.push((ControllerKind::Proposed, Some(other)));
    runs
}

/// Which EW the reproduction builds for the thesis's operator.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum EwChoice {
    /// ew-builder's default build (7.5 mm, fidelity targets checked): tens of seconds.
    Default,
    /// [`OperatorEw::build_coarse`] at `resolution_m` (1 cm: seconds, less exact).
    Coarse {
        /// The reconstruction grid's cell (0.005..=0.05 m).
        resolution_m: f64,
    },
}

/// The allowed range of [`EwChoice::Coarse`]'s `resolution_m`.
pub const COARSE_RESOLUTION_M: std::ops::RangeInclusive<f64> = 0.005..=0.05;

/// Which scenarios the reproduction runs.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Scope {
    /// The thesis's validation task alone, with every controller of [`COMPARED`].
    ThesisTask,
    /// The thesis task, then `beyond_reach` (the same controllers) and `leaning_forward`
    /// (Appendix E, the proposed controller): `teleop-sim demo --all`.
    WithAppendices,
}

/// What [`reproduce`] runs.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ReproductionSettings {
    /// The EW.
    pub ew: EwChoice,
    /// The scenarios.
    pub scope: Scope,
}

/// What [`reproduce`] is doing, reported as each stage starts or ends (for a progress display;
/// the library prints nothing).
#[derive(Debug, Clone, Copy)]
pub enum Progress<'a> {
    /// The EW build starts.
    BuildingEw(EwChoice),
    /// A run starts.
    RunStarted {
        /// The scenario's name.
        scenario: &'a str,
        /// The run's name (the controller, and the operator model when it is not the
        /// controller's default: `proposed-scripted`).
        label: &'a str,
    },
    /// A run ended.
    RunFinished {
        /// The scenario's name.
        scenario: &'a str,
        /// The run's name, as in [`Progress::RunStarted`].
        label: &'a str,
        /// The finished run.
        run: &'a Run,
    },
}

/// One scenario's runs.
#[derive(Debug, Clone)]
pub struct Comparison {
    /// The scenario.
    pub scenario: Scenario,
    /// One run per controller, in the order they ran.
    pub runs: Vec<Run>,
    /// The folder below the output folder its files go in (`None`: the output folder itself).
    pub subfolder: Option<&'static str>,
}

/// The reproduction's results, not yet written.
#[derive(Debug, Clone)]
pub struct Reproduction {
    /// The operator's EW.
    pub operator: OperatorEw,
    /// The thesis task first, then the appendices' scenarios when asked for.
    pub comparisons: Vec<Comparison>,
}

/// What [`Reproduction::write_into`] added to the output set.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Written {
    /// The summary tables (Markdown), the thesis task's first, each further one after its
    /// scenario's name: what `teleop-sim demo` prints.
    pub tables: String,
    /// Every file added, in place once the set is committed.
    pub paths: Vec<PathBuf>,
}

fn runs_of(
    scenario: &Scenario,
    operator: &OperatorEw,
    specs: &[RunSpec],
    progress: &mut dyn FnMut(Progress<'_>),
) -> Result<Vec<Run>, SimError> {
    let mut runs = Vec::with_capacity(specs.len());
    for &(controller, model) in specs {
        let model = model.unwrap_or_else(|| operator_model(scenario, controller));
        let label = run_label(controller, model, Senses::default());
        progress(Progress::RunStarted {
            scenario: &scenario.name,
            label: &label,
        });
        let r = run_with(scenario, operator, controller, model, Senses::default())?;
        progress(Progress::RunFinished {
            scenario: &scenario.name,
            label: &label,
            run: &r,
        });
        runs.push(r);
    }
    Ok(runs)
}

/// Builds the EW and runs the scenarios of `settings.scope`, calling `progress` as each stage
/// starts and each run ends.
///
/// # Errors
/// [`SimError::InvalidSetting`] for a coarse resolution outside [`COARSE_RESOLUTION_M`];
/// [`SimError::Workspace`] when the EW build fails; as [`crate::sim::run`] for a failed run.
pub fn reproduce(
    settings: &ReproductionSettings,
    progress: &mut dyn FnMut(Progress<'_>),
) -> Result<Reproduction, SimError> {
    if let EwChoice::Coarse { resolution_m } = settings.ew {
        crate::error::check_range(
            "ReproductionSettings.ew.resolution_m",
            resolution_m,
            *COARSE_RESOLUTION_M.start(),
            *COARSE_RESOLUTION_M.end(),
        )?;
    }
    progress(Progress::BuildingEw(settings.ew));
    let operator = match settings.ew {
        EwChoice::Default => OperatorEw::build_default()?,
        EwChoice::Coarse { resolution_m } => OperatorEw::build_coarse(resolution_m)?,
    };
    let mut comparisons = Vec::new();
    let scenario = Scenario::builtin("thesis_task")?;
    let runs = runs_of(&scenario, &operator, &demo_runs(&scenario), progress)?;
    comparisons.push(Comparison {
        scenario,
        runs,
        subfolder: None,
    });
    if settings.scope == Scope::WithAppendices {
        for name in ["beyond_reach", "leaning_forward"] {
            let scenario = Scenario::builtin(name)?;
            let specs = if name == "leaning_forward" {
                vec![(ControllerKind::Proposed, None)]
            } else {
                demo_runs(&scenario)
            };
            let runs = runs_of(&scenario, &operator, &specs, progress)?;
            comparisons.push(Comparison {
                scenario,
                runs,
                subfolder: Some(name),
            });
        }
    }
    Ok(Reproduction {
        operator,
        comparisons,
    })
}

impl Reproduction {
    /// Adds every comparison's logs, figures and summary to `outputs` under `out` (creating the
    /// folders), and for `leaning_forward` the Appendix E figure of its first run.
    ///
    /// # Errors
    /// [`SimError::Write`] / [`SimError::Figure`] naming the file that failed;
    /// [`SimError::InvalidSetting`] for a CSV decimation out of range.
    pub fn write_into(
        &self,
        outputs: &mut OutputSet,
        out: &Path,
        options: LogOptions,
    ) -> Result<Written, SimError> {
        let mut tables = Vec::new();
        let mut paths = Vec::new();
        for c in &self.comparisons {
            let dir = c.subfolder.map_or_else(|| out.to_owned(), |s| out.join(s));
            let (table, more) = write_comparison_with(
                outputs,
                &dir,
                &c.scenario,
                &self.operator,
                &c.runs,
                options,
            )?;
            paths.extend(more);
            if c.scenario.name == "leaning_forward" {
                if let Some(r) = c.runs.first() {
                    paths.extend(write_lean_figure(
                        outputs,
                        &dir,
                        "leaning_forward",
                        &c.scenario,
                        &self.operator,
                        r,
                    )?);
                }
            }
            tables.push(match c.subfolder {
                None => table,
                Some(name) => format!("{name}:\n{table}"),
            });
        }
        Ok(Written {
            tables: tables.join("\n"),
            paths,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_coarse_resolution_out_of_range_is_refused_before_any_work() {
        for resolution_m in [0.001, 0.2, f64::NAN] {
            let settings = ReproductionSettings {
                ew: EwChoice::Coarse { resolution_m },
                scope: Scope::ThesisTask,
            };
            let mut stages = 0;
            let error = reproduce(&settings, &mut |_| stages += 1).unwrap_err();
            let message = error.to_string();
            assert!(
                message.contains("ReproductionSettings.ew.resolution_m"),
                "{message}"
            );
            assert!(message.contains("0.005"), "{message}");
            assert_eq!(stages, 0, "nothing started");
        }
    }
}
