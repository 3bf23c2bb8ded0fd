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

/// One cycle of [`rotation_law_push`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LawSample {
    /// Time since the push began.
    pub time_s: f64,
    /// The handle's (pitch about x, roll about y, yaw about z).
    pub handle_rad: nalgebra::Vector3<f64>,
    /// The reference's yaw about the global z axis.
    pub reference_yaw_rad: f64,
    /// The reference's tool axis (its z) from the vertical.
    pub reference_tilt_rad: f64,
    /// The tilt of the leader-to-follower rotation `R_ref R_h⁻¹` (its z axis from the
    /// vertical): what an operator who reads errors through that map would read into them.
    pub map_tilt_rad: f64,
}

/// Drives the proposed controller with `settings` through one scripted yaw push, without an
/// operator: the handle turns in 1 s from level to yaw `−yaw_push_rad` while pitching up by
/// `handle_pitch_rad` (a hand's small, unintended tilt), then holds there (beyond the
/// rotational box in yaw: rotational velocity mode) for `hold_s`. The handle stays at the EW's
/// inside point `handle_m` (device frame) so translation stays in pose mode.
///
/// # Errors
/// [`SimError::Controller`] when the controller rejects the settings.
pub fn rotation_law_push(
    settings: &modal_controller::MultimodalSettings,
    operator: &OperatorEw,
    device_from_shoulder: &nalgebra::Isometry3<f64>,
    handle_m: nalgebra::Point3<f64>,
    yaw_push_rad: f64,
    handle_pitch_rad: f64,
    hold_s: f64,
) -> Result<Vec<LawSample>, SimError> {
    use nalgebra::{Isometry3, UnitQuaternion, Vector3};
    let controller_error = |e: modal_controller::ControllerError| SimError::Controller {
        controller: "proposed".to_owned(),
        message: e.to_string(),
    };
    let mut controller = ControllerKind::Proposed
        .build(settings, &Isometry3::identity())
        .map_err(controller_error)?;
    let workspaces = modal_controller::Workspaces {
        translational: &operator.workspace,
        device_from_shoulder: *device_from_shoulder,
        rotational: ew_query::RotationalWorkspace::default(),
    };
    let dt_s = 1e-3;
    let turn_s = 1.0;
    #[allow(
        clippy::cast_possible_truncation,
        clippy::cast_sign_loss,
        reason = "a bounded number of cycles"
    )]
    let cycles = ((turn_s + hold_s.clamp(0.0, 600.0)) / dt_s).round() as usize;
    let mut out = Vec::with_capacity(cycles);
    for k in 0..=cycles {
        let t = k as f64 * dt_s;
        let u = (t / turn_s).clamp(0.0, 1.0);
        let blend = 0.5 - 0.5 * (std::f64::consts::PI * u).cos();
        let angles = Vector3::new(handle_pitch_rad * blend, 0.0, -yaw_push_rad * blend);
        let rotation = UnitQuaternion::from_euler_angles(angles.x, angles.y, angles.z);
        let sample = modal_controller::LeaderSample::new(t, handle_m, rotation);
        let command = controller.step(&sample, &workspaces, dt_s);
        let reference = command.follower_reference.rotation;
        let tilt = |q: &UnitQuaternion<f64>| (q * Vector3::z()).z.clamp(-1.0, 1.0).acos();
        out.push(LawSample {
            time_s: t,
            handle_rad: angles,
            reference_yaw_rad: crate::policy::yaw_of(&reference),
            reference_tilt_rad: tilt(&reference),
            map_tilt_rad: tilt(&(reference * rotation.inverse())),
        });
    }
    Ok(out)
}
