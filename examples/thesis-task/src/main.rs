//! Reproduce the teleoperation thesis's validation task and its figures with teleop-sim:
//! `cargo run --release -p thesis-task [-- OUT_DIR]`.
//!
//! This is `teleop-sim demo --coarse` as a library call ([`teleop_sim::reproduction`]): the
//! thesis operator's EW is built at 1 cm, the seated virtual operator does the thesis's task
//! (reach, rotate, reach, place) with the proposed multimodal controller, the conventional
//! pose–pose one and a clutch baseline, each cycle driving the simulated iiwa 14, and the logs
//! (CSV every 10th cycle, MCAP), the thesis's Figs. 7, 9 and 10 (SVG and PNG) and the summary
//! table go into `OUT_DIR` (default `thesis-task-out`), committed as one set.
#![allow(clippy::print_stdout, reason = "an example prints its report")]

use std::path::PathBuf;

use output_set::OutputSet;
use teleop_sim::output::LogOptions;
use teleop_sim::reproduction::{
    EwChoice, Reproduction, ReproductionSettings, Scope, Written, reproduce,
};

/// The example's settings: the coarse EW (seconds instead of tens of seconds), the thesis task.
const SETTINGS: ReproductionSettings = ReproductionSettings {
    ew: EwChoice::Coarse { resolution_m: 0.01 },
    scope: Scope::ThesisTask,
};

/// Runs the reproduction and writes its files into `out`.
fn reproduce_into(out: &std::path::Path) -> Result<(Reproduction, Written), teleop_sim::SimError> {
    let reproduction = reproduce(&SETTINGS, &mut |_| {})?;
    let mut outputs = OutputSet::new();
    let written = reproduction.write_into(&mut outputs, out, LogOptions { csv_every: 10 })?;
    outputs.commit().map_err(|e| teleop_sim::SimError::Write {
        path: out.to_owned(),
        message: e.to_string(),
    })?;
    Ok((reproduction, written))
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let out = std::env::args_os()
        .nth(1)
        .map_or_else(|| PathBuf::from("thesis-task-out"), PathBuf::from);
    let (_, written) = reproduce_into(&out)?;
    println!("{}", written.tables);
    println!("wrote {} files into {}", written.paths.len(), out.display());
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use teleop_sim::sim::ControllerKind;

    /// The thesis's result (section II-C, Figs. 9–10): with the proposed controller every
    /// interaction is done at arm-only RULA 1 without clutching, with the conventional one at
    /// RULA 3 or worse; and every figure the thesis shows is written, as a PNG of its size.
    #[test]
    fn the_reproduction_gives_the_thesis_result_and_writes_its_figures() {
        let dir = tempfile::tempdir().unwrap();
        let (reproduction, written) = reproduce_into(dir.path()).unwrap();
        let task = &reproduction.comparisons[0];
        assert_eq!(task.scenario.name, "thesis_task");
        let run_of = |kind| task.runs.iter().find(|r| r.controller == kind).unwrap();
        let proposed = run_of(ControllerKind::Proposed);
        assert!(proposed.summary.completed, "{:?}", proposed.outcomes);
        assert_eq!(proposed.summary.clutch_presses, 0);
        assert!(proposed.summary.periods.len() >= 3);
        // Recomputed from the per-cycle records, not taken from the summary.
        let interaction: Vec<u8> = proposed
            .records
            .iter()
            .filter(|c| c.interaction)
            .map(|c| c.rula)
            .collect();
        assert!(!interaction.is_empty());
        assert!(interaction.iter().all(|&r| r == 1));
        let conventional = run_of(ControllerKind::Conventional);
        assert!(conventional.summary.completed);
        assert!(
            conventional
                .records
                .iter()
                .filter(|c| c.interaction)
                .all(|c| c.rula >= 3)
        );
        for name in [
            "fig10_rula.png",
            "fig7_thesis_task_proposed.png",
            "fig9_thesis_task_proposed.png",
            "fig7_thesis_task_conventional.png",
            "fig9_thesis_task_conventional.png",
        ] {
            let path = dir.path().join(name);
            assert!(written.paths.contains(&path), "{name} not listed");
            let bytes = std::fs::read(&path).unwrap();
            // PNG signature, then the IHDR chunk with the width and height (big-endian).
            assert_eq!(&bytes[..8], b"\x89PNG\r\n\x1a\n", "{name}");
            assert_eq!(&bytes[12..16], b"IHDR", "{name}");
            let width = u32::from_be_bytes([bytes[16], bytes[17], bytes[18], bytes[19]]);
            assert!(width >= 1000, "{name}: {width}");
            assert!(
                std::fs::read_to_string(path.with_extension("svg"))
                    .unwrap()
                    .contains("<svg")
            );
        }
        // The printed table is the one written, and it has a row per controller.
        let summary = std::fs::read_to_string(dir.path().join("summary.md")).unwrap();
        assert!(summary.contains(&written.tables));
        for kind in [
            ControllerKind::Proposed,
            ControllerKind::Conventional,
            ControllerKind::Clutch,
        ] {
            assert!(
                written.tables.contains(&format!("| {} |", kind.name())),
                "{}",
                written.tables
            );
        }
    }
}
