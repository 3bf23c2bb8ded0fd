//! The velocity-scale study: task time and ergonomics against the translational velocity scale
//! `s_p` of the proposed controller (the thesis names slow reindexing as its main limitation).
//!
//! Runs a reindexing task (translate to the thesis's target A, interact) once per scale on a
//! coarse EW, prints a table and writes `velocity_scale_study.{svg,png}` into the folder given
//! as the first argument (default `teleop-sim-study`).
//!
//! `cargo run --release -p teleop-sim --example velocity_scale_study -- <out-dir>`
#![allow(clippy::print_stdout, reason = "an example that prints its table")]

use std::path::PathBuf;

use teleop_sim::plots::StudyFigure;
use teleop_sim::scenario::Scenario;
use teleop_sim::sim::OperatorEw;
use teleop_sim::study::velocity_scale_study;

const TASK: &str = r#"
name = "reindex_to_a"
description = "Translate to the thesis task's target A (outside the EW), interact for 5 s"
[simulation]
max_duration_s = 120.0
[[steps]]
kind = "pause"
duration_s = 1.0
[[steps]]
kind = "translate"
target_m = [0.0, 0.065, 0.0]
dwell_s = 5.0
timeout_s = 100.0
"#;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let out = std::env::args()
        .nth(1)
        .map_or_else(|| PathBuf::from("teleop-sim-study"), PathBuf::from);
    std::fs::create_dir_all(&out)?;
    let scenario = Scenario::from_toml_str(TASK, std::path::Path::new("<velocity_scale_study>"))?;
    let operator = OperatorEw::build_coarse(0.01)?;
    let scales = [0.002, 0.005, 0.01, 0.02, 0.04, 0.08];
    let points = velocity_scale_study(&scenario, &operator, &scales)?;
    println!(
        "| s_p (m/s per N) | completed | task time (s) | reindexing (s) | interaction RULA mean | whole-task RULA mean |"
    );
    println!("|---:|---|---:|---:|---:|---:|");
    for p in &points {
        println!(
            "| {} | {} | {:.2} | {:.2} | {:.2} | {:.2} |",
            p.velocity_scale_m_per_s_per_n,
            p.completed,
            p.task_duration_s,
            p.reindexing_s,
            p.interaction_rula_mean,
            p.whole_task_rula_mean
        );
    }
    let mut outputs = output_set::OutputSet::new();
    figures::add_svg_and_png(
        &mut outputs,
        &StudyFigure { points },
        &out.join("velocity_scale_study"),
        (1200, 500),
    )?;
    outputs.commit()?;
    Ok(())
}
