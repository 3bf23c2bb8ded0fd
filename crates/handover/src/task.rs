//! The task description: how the worker's optimal point becomes robot targets, the safety bounds,
//! the IK seed and the plan's pacing. Read from TOML; the thesis's trial is the shipped example.

use std::path::Path;

use mvnx::rula_core::RulaError;
use mvnx::rula_core::reba::profile::TaskInputs;
use serde::{Deserialize, Serialize};

use crate::HandoverError;

/// The thesis's collaborative trial (trial type 3) as a task file.
pub const THESIS_TRIAL_TYPE_3_TOML: &str = include_str!("../tasks/thesis_trial_type_3.toml");

/// The thesis's control trial (trial type 2, fixed poses) as a task file.
pub const THESIS_TRIAL_TYPE_2_TOML: &str = include_str!("../tasks/thesis_trial_type_2.toml");

/// A handover task.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TaskDescription {
    /// Name shown in reports.
    pub name: String,
    /// REBA inputs (load, coupling, activity) for scoring the practice recording.
    /// Default: no load, good coupling, no activity adjustments.
    #[serde(default)]
    pub reba: TaskInputs,
    /// Placement of the worker relative to the robot base.
    pub worker_to_robot: WorkerToRobot,
    /// Safety bounds.
    pub safety: Safety,
    /// The targets, in the order the plan visits them.
    pub targets: Vec<TargetSpec>,
    /// The IK seed and posture.
    pub ik: IkSpec,
    /// How the plan moves through the targets.
    pub plan: PlanSpec,
}

/// Where the worker stands relative to the robot base (the thesis's fixed, taped position).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct WorkerToRobot {
    /// Height of the robot base above the worker's floor (m): `z_center = h − this`.
    /// The thesis: 0.92.
    pub base_height_above_floor_m: f64,
    /// Distance from the base to the worker's pelvis along the base's x axis (m):
    /// `x = this − d`. The thesis: 1.2.
    pub pelvis_distance_from_base_m: f64,
    /// The worker's lateral position along the base's y axis (m), added to board targets'
    /// `y_m`. Default 0 (the thesis).
    #[serde(default)]
    pub lateral_offset_m: f64,
    /// The worker's dominant-hand height above their floor at the ergonomic working height
    /// (m), measured: `h` when the recording cannot give it, i.e. when the optimal frame's
    /// legs were not tracked (an upper-body recording, whose toe is not on the floor:
    /// `mvnx::OptimalFrame::h_measured` is false). A recording that measures `h` wins.
    /// Allowed (0, 3] m. Default: none.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub hand_height_m: Option<f64>,
}

/// What happens to a value outside its bound.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum BoundPolicy {
    /// Clamp it to the bound and report that it was clamped (the thesis).
    Clamp,
    /// Refuse: the task cannot be planned.
    Reject,
}

/// Safety bounds of the task.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Safety {
    /// Allowed range of `d` (m). The thesis: [0.5, 0.8].
    pub d_range_m: [f64; 2],
    /// What a `d` outside the range does.
    pub d_outside: BoundPolicy,
    /// Largest x of a board target (m), keeping the arm away from the worker. The thesis: 0.85.
    pub x_max_m: f64,
    /// What a board target beyond `x_max_m` does.
    pub x_beyond: BoundPolicy,
    /// Every target's x must lie in this range of the robot base frame (m).
    pub workspace_x_m: [f64; 2],
    /// Every target's y must lie in this range (m).
    pub workspace_y_m: [f64; 2],
    /// Every target's z must lie in this range (m).
    pub workspace_z_m: [f64; 2],
}

/// One target: a board target placed relative to the worker's point (`z_offset_m`), or a fixed
/// pose in the robot base frame (`position_m`). Exactly one of the two is given.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TargetSpec {
    /// Name (e.g. `bottom`, `center`, `top`, `exchange`).
    pub name: String,
    /// Board target: offset from `z_center` (m); the target is
    /// `(x, lateral_offset_m + y_m, z_center + z_offset_m)`.
    #[serde(default)]
    pub z_offset_m: Option<f64>,
    /// Board target: lateral offset (m). Default 0.
    #[serde(default)]
    pub y_m: Option<f64>,
    /// Fixed target: position in the robot base frame (m).
    #[serde(default)]
    pub position_m: Option<[f64; 3]>,
    /// Orientation of the robot's hand, quaternion (x, y, z, w); normalised on reading.
    pub orientation_xyzw: [f64; 4],
    /// Time at the target when the plan advances on a timer (s).
    pub dwell_s: f64,
    /// Event that ends the stay when the plan advances on events. Default `operator_ready`.
    #[serde(default)]
    pub event: Option<String>,
}

/// The IK seed and the null-space posture.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct IkSpec {
    /// Joint positions the first target's IK starts from (rad); later targets start from the
    /// previous target's solution. The plan's first move starts here too.
    pub seed_rad: Vec<f64>,
    /// Posture the null-space task pulls towards (rad). Default: the seed.
    #[serde(default)]
    pub posture_rad: Option<Vec<f64>>,
    /// Largest accepted position error (m). Default 1e-5.
    #[serde(default = "default_position_tolerance")]
    pub position_tolerance_m: f64,
    /// Largest accepted rotation error (rad). Default 1e-4.
    #[serde(default = "default_rotation_tolerance")]
    pub rotation_tolerance_rad: f64,
    /// Random restarts when a seed does not converge. Default 16.
    #[serde(default = "default_restarts")]
    pub restarts: usize,
}

fn default_position_tolerance() -> f64 {
    1e-5
}
fn default_rotation_tolerance() -> f64 {
    1e-4
}
fn default_restarts() -> usize {
    16
}

/// How the plan advances from one target to the next.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Advance {
    /// After the target's `dwell_s` (the thesis).
    Timer,
    /// When the target's event arrives (a button, the hand leaving the board).
    Event,
}

/// Pacing of the plan.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PlanSpec {
    /// Passes through all targets, 1..=[`MAX_CYCLES`]. The thesis: 5.
    pub cycles: u32,
    /// Timer or event.
    pub advance: Advance,
    /// Fraction of each joint's maximum speed for the moves, in (0, 1]. The thesis: 0.1.
    pub max_joint_speed_ratio: f64,
    /// Fraction of each joint's maximum acceleration for the moves, in (0, 1]. The thesis: 0.1.
    pub max_joint_accel_ratio: f64,
}

/// The most passes a plan may make through its targets ([`PlanSpec::cycles`]).
///
/// A plan holds one step per target and cycle, so its size grows with `cycles` (1,000,000
/// cycles of four targets took 4.8 GB and wrote a 2 GB plan). 10,000 passes is about nine days
/// of the thesis's 76-s cycle without a break, far beyond a shift or an assembly study
/// (the thesis ran 5); a longer session is several plans.
pub const MAX_CYCLES: u32 = 10_000;

/// The default event name of a target without one.
pub const DEFAULT_EVENT: &str = "operator_ready";

impl TaskDescription {
    /// The thesis's collaborative trial ([`THESIS_TRIAL_TYPE_3_TOML`]).
    ///
    /// # Errors
    /// None in practice (the shipped file is tested).
    pub fn thesis_trial_type_3() -> Result<Self, HandoverError> {
        Self::from_toml_str(THESIS_TRIAL_TYPE_3_TOML, "thesis_trial_type_3.toml")
    }

    /// Reads and validates a task file.
    ///
    /// # Errors
    /// [`HandoverError::ReadTask`], and those of [`TaskDescription::from_toml_str`].
    pub fn read(path: &Path) -> Result<Self, HandoverError> {
        let text = std::fs::read_to_string(path).map_err(|e| HandoverError::ReadTask {
            path: path.to_owned(),
            message: e.to_string(),
        })?;
        Self::from_toml_str(&text, &path.display().to_string())
    }

    /// Parses and validates a task description; `source_name` names it in errors.
    ///
    /// # Errors
    /// [`HandoverError::ParseTask`] (with line and column) for invalid TOML or unknown fields,
    /// [`HandoverError::InTaskFile`] holding the [`HandoverError::InvalidTask`] that names the
    /// field for values out of range.
    pub fn from_toml_str(text: &str, source_name: &str) -> Result<Self, HandoverError> {
        let mut task: Self = toml::from_str(text).map_err(|e| HandoverError::ParseTask {
            source_name: source_name.to_owned(),
            message: e.to_string(),
        })?;
        task.validate().map_err(|cause| HandoverError::InTaskFile {
            source_name: source_name.to_owned(),
            cause: Box::new(cause),
        })?;
        for target in &mut task.targets {
            let q = target.orientation_xyzw;
            let norm = q.iter().map(|v| v * v).sum::<f64>().sqrt();
            target.orientation_xyzw = q.map(|v| v / norm);
        }
        Ok(task)
    }

    /// Checks every field's range.
    ///
    /// # Errors
    /// [`HandoverError::InvalidTask`] naming the first bad field.
    pub fn validate(&self) -> Result<(), HandoverError> {
        // The REBA inputs are rula-core's; a bad one would fail every frame of the recording.
        self.reba.validate().map_err(|cause| match cause {
            RulaError::OutOfRange {
                field,
                value,
                min,
                max,
            } => invalid(
                &format!("reba.{field}"),
                &value.to_string(),
                &format!("[{min}, {max}]"),
            ),
            RulaError::NotFinite { field, value } => invalid(
                &format!("reba.{field}"),
                &value.to_string(),
                "a finite number",
            ),
            other => invalid("reba", &other.to_string(), "valid REBA task inputs"),
        })?;
        let w = &self.worker_to_robot;
        finite(
            "worker_to_robot.base_height_above_floor_m",
            w.base_height_above_floor_m,
        )?;
        finite(
            "worker_to_robot.pelvis_distance_from_base_m",
            w.pelvis_distance_from_base_m,
        )?;
        finite("worker_to_robot.lateral_offset_m", w.lateral_offset_m)?;
        if let Some(h) = w.hand_height_m
            && !(h.is_finite() && h > 0.0 && h <= 3.0)
        {
            return Err(invalid(
                "worker_to_robot.hand_height_m",
                &h.to_string(),
                "(0, 3] m, a hand above the worker's floor",
            ));
        }
        let s = &self.safety;
        range("safety.d_range_m", s.d_range_m)?;
        finite("safety.x_max_m", s.x_max_m)?;
        range("safety.workspace_x_m", s.workspace_x_m)?;
        range("safety.workspace_y_m", s.workspace_y_m)?;
        range("safety.workspace_z_m", s.workspace_z_m)?;
        if self.targets.is_empty() {
            return Err(invalid("targets", "an empty list", "at least one target"));
        }
        for (i, t) in self.targets.iter().enumerate() {
            let field = |name: &str| format!("targets[{i}].{name}");
            if t.name.trim().is_empty() {
                return Err(invalid(&field("name"), "empty", "a non-empty name"));
            }
            if self.targets[..i].iter().any(|o| o.name == t.name) {
                return Err(invalid(
                    &field("name"),
                    &t.name,
                    "a name not used by another target",
                ));
            }
            match (t.z_offset_m, t.position_m) {
                (Some(z), None) => {
                    finite(&field("z_offset_m"), z)?;
                    finite(&field("y_m"), t.y_m.unwrap_or(0.0))?;
                }
                (None, Some(p)) => {
                    for (k, v) in p.iter().enumerate() {
                        finite(&field(&format!("position_m[{k}]")), *v)?;
                    }
                    if t.y_m.is_some() {
                        return Err(invalid(
                            &field("y_m"),
                            "given",
                            "only on board targets (with z_offset_m)",
                        ));
                    }
                }
                _ => {
                    return Err(invalid(
                        &field("z_offset_m/position_m"),
                        "both or neither",
                        "exactly one: z_offset_m (board target) or position_m (fixed target)",
                    ));
                }
            }
            let q = t.orientation_xyzw;
            let norm = q.iter().map(|v| v * v).sum::<f64>().sqrt();
            if !norm.is_finite() || norm < 1e-9 {
                return Err(invalid(
                    &field("orientation_xyzw"),
                    &format!("{q:?}"),
                    "a finite, non-zero quaternion (x, y, z, w)",
                ));
            }
            if !(t.dwell_s.is_finite() && t.dwell_s >= 0.0) {
                return Err(invalid(
                    &field("dwell_s"),
                    &t.dwell_s.to_string(),
                    "a finite number >= 0",
                ));
            }
            if t.event.as_deref().is_some_and(|e| e.trim().is_empty()) {
                return Err(invalid(&field("event"), "empty", "a non-empty event name"));
            }
        }
        if self.ik.seed_rad.iter().any(|v| !v.is_finite()) {
            return Err(invalid(
                "ik.seed_rad",
                &format!("{:?}", self.ik.seed_rad),
                "finite numbers",
            ));
        }
        if let Some(p) = &self.ik.posture_rad
            && (p.len() != self.ik.seed_rad.len() || p.iter().any(|v| !v.is_finite()))
        {
            return Err(invalid(
                "ik.posture_rad",
                &format!("{p:?}"),
                "finite numbers, as many as ik.seed_rad",
            ));
        }
        for (name, value) in [
            ("ik.position_tolerance_m", self.ik.position_tolerance_m),
            ("ik.rotation_tolerance_rad", self.ik.rotation_tolerance_rad),
        ] {
            if !(value.is_finite() && value > 0.0) {
                return Err(invalid(name, &value.to_string(), "a finite number > 0"));
            }
        }
        if !(1..=MAX_CYCLES).contains(&self.plan.cycles) {
            return Err(invalid(
                "plan.cycles",
                &self.plan.cycles.to_string(),
                &format!("[1, {MAX_CYCLES}]"),
            ));
        }
        for (name, value) in [
            (
                "plan.max_joint_speed_ratio",
                self.plan.max_joint_speed_ratio,
            ),
            (
                "plan.max_joint_accel_ratio",
                self.plan.max_joint_accel_ratio,
            ),
        ] {
            if !(value > 0.0 && value <= 1.0) {
                return Err(invalid(name, &value.to_string(), "(0, 1]"));
            }
        }
        Ok(())
    }
}

fn invalid(field: &str, value: &str, allowed: &str) -> HandoverError {
    HandoverError::InvalidTask {
        field: field.to_owned(),
        value: value.to_owned(),
        allowed: allowed.to_owned(),
    }
}

fn finite(field: &str, value: f64) -> Result<(), HandoverError> {
    if value.is_finite() {
        Ok(())
    } else {
        Err(invalid(field, &value.to_string(), "a finite number"))
    }
}

fn range(field: &str, value: [f64; 2]) -> Result<(), HandoverError> {
    if value[0].is_finite() && value[1].is_finite() && value[0] <= value[1] {
        Ok(())
    } else {
        Err(invalid(
            field,
            &format!("{value:?}"),
            "[min, max] with finite min <= max",
        ))
    }
}
