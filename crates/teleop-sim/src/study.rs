//! The velocity-scale study: how the translational velocity scale `s_p` trades task time
//! against ergonomics (the thesis names slow reindexing as its main limitation).

use crate::error::SimError;
use crate::plots::StudyPoint;
use crate::scenario::Scenario;
use crate::sim::{ControllerKind, OperatorEw, run};

/// Runs `scenario` with the proposed controller once per velocity scale (m/s per N) and returns
/// one point per scale, in the order given.
///
/// # Errors
/// As [`crate::sim::run`]; a scale the controller rejects is reported as an invalid setting.
pub fn velocity_scale_study(
    scenario: &Scenario,
    operator: &OperatorEw,
    scales_m_per_s_per_n: &[f64],
) -> Result<Vec<StudyPoint>, SimError> {
    let mut points = Vec::with_capacity(scales_m_per_s_per_n.len());
    for &scale in scales_m_per_s_per_n {
        let mut s = scenario.clone();
        // Rotation reindexing is scaled alike (the default pair: 0.02 m/(N·s) with 2.5 rad/(N·m·s)).
        s.controller.settings = serde_json::json!({
            "velocity_scale_m_per_s_per_n": scale,
            "rotation_scale_rad_per_s_per_n_m": scale * 125.0,
        });
        let r = run(&s, operator, ControllerKind::Proposed)?;
        points.push(StudyPoint {
            velocity_scale_m_per_s_per_n: scale,
            task_duration_s: r.summary.task_duration_s,
            reindexing_s: r.summary.reindexing_s,
            interaction_rula_mean: r.summary.interaction.mean,
            whole_task_rula_mean: r.summary.whole_task.mean,
            completed: r.summary.completed,
        });
    }
    Ok(points)
}
