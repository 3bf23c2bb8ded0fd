//! Scenario files (TOML): the task, the seating, the operator, the device and controller settings.
//!
//! Every section and field but `name` and `steps` is optional; a missing field takes the default
//! documented at the matching settings struct. Angles are in degrees in the file and radians
//! inside. See `crates/teleop-sim/scenarios/*.toml` and the crate README for the schema.

use std::path::{Path, PathBuf};

use modal_controller::ControllerKind;
use nalgebra::{Point3, Vector3};
use serde::Deserialize;
use teleop_runtime::SafetyBox;

use crate::device::{DeviceSettings, VENDOR_HEIGHT_M, VENDOR_RADIUS_M, Workspace};
use crate::error::SimError;
use crate::follower::{FollowerModel, FollowerSettings};
use crate::operator::{ArmSettings, HandSettings, Seating};
use crate::policy::{OperatorModel, PolicySettings, TaskStep};

/// The thesis's validation task (section II-C), as shipped in `scenarios/thesis_task.toml`.
pub const THESIS_TASK_TOML: &str = include_str!("../scenarios/thesis_task.toml");
/// The Appendix E scenario: the operator leans forward and the EW moves with the shoulder.
pub const LEANING_FORWARD_TOML: &str = include_str!("../scenarios/leaning_forward.toml");
/// Targets beyond the leader's 1:1 reach.
pub const BEYOND_REACH_TOML: &str = include_str!("../scenarios/beyond_reach.toml");

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct File {
    name: String,
    #[serde(default)]
    description: String,
    #[serde(default)]
    simulation: SimulationSection,
    #[serde(default)]
    seating: SeatingSection,
    #[serde(default)]
    arm: ArmSection,
    #[serde(default)]
    hand: HandSection,
    #[serde(default)]
    operator: OperatorSection,
    #[serde(default)]
    device: DeviceSection,
    #[serde(default)]
    follower: FollowerSection,
    #[serde(default)]
    controller: ControllerSettings,
    #[serde(default)]
    safety_box: SafetyBoxSection,
    steps: Vec<StepSection>,
}

#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
struct SafetyBoxSection {
    margin_m: Option<f64>,
    min_m: Option<[f64; 3]>,
    max_m: Option<[f64; 3]>,
}

#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
struct SimulationSection {
    rate_hz: Option<f64>,
    max_duration_s: Option<f64>,
}

#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
struct SeatingSection {
    shoulder_in_device_m: Option<[f64; 3]>,
    shoulder_above_hip_m: Option<f64>,
}

#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
struct ArmSection {
    swivel_samples: Option<usize>,
    preferred_swivel_deg: Option<f64>,
}

#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
struct HandSection {
    stiffness_n_per_m: Option<f64>,
    damping_n_s_per_m: Option<f64>,
    mass_kg: Option<f64>,
    rotational_stiffness_n_m_per_rad: Option<f64>,
    rotational_damping_n_m_s_per_rad: Option<f64>,
    inertia_kg_m2: Option<f64>,
}

#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
struct OperatorSection {
    model: Option<OperatorModel>,
    reaction_delay_s: Option<f64>,
    reach_gain_per_s: Option<f64>,
    max_hand_speed_m_per_s: Option<f64>,
    turn_gain_per_s: Option<f64>,
    max_turn_rate_deg_per_s: Option<f64>,
    push_force_n: Option<f64>,
    push_torque_n_m: Option<f64>,
    push_gain_m_per_n_s: Option<f64>,
    push_gain_rad_per_n_m_s: Option<f64>,
    comfort_margin_m: Option<f64>,
    comfort_rotation_deg: Option<f64>,
    device_margin_m: Option<f64>,
    settle_speed_m_per_s: Option<f64>,
    pushback_force_n: Option<f64>,
    pushback_torque_n_m: Option<f64>,
}

#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
struct DeviceSection {
    workspace: Option<WorkspaceShape>,
    workspace_radius_m: Option<f64>,
    workspace_height_m: Option<f64>,
    start_position_m: Option<[f64; 3]>,
    max_force_n: Option<f64>,
    max_torque_n_m: Option<f64>,
    rotation_lower_deg: Option<[f64; 3]>,
    rotation_upper_deg: Option<[f64; 3]>,
    handle_mass_kg: Option<f64>,
    handle_inertia_kg_m2: Option<f64>,
}

#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
struct FollowerSection {
    model: Option<FollowerModel>,
    time_constant_s: Option<f64>,
    max_speed_m_per_s: Option<f64>,
    max_angular_speed_deg_per_s: Option<f64>,
    start_joints_deg: Option<[f64; 7]>,
    frame_yaw_deg: Option<f64>,
    error_gain_per_s: Option<f64>,
    joint_velocity_scale: Option<f64>,
    off_track_position_m: Option<f64>,
    off_track_rotation_deg: Option<f64>,
}

/// The shape of the device's workspace in a scenario file (`[device] workspace`).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "snake_case")]
enum WorkspaceShape {
    /// The maker's ∅190 × 130 mm cylinder (the default).
    #[default]
    Cylinder,
    /// CHAI3D's 75 mm sphere.
    Sphere,
}

impl FollowerSection {
    /// The first field set that the chosen model does not use.
    fn foreign_field(&self, model: FollowerModel) -> Option<&'static str> {
        match model {
            FollowerModel::Iiwa14 => self.time_constant_s.map(|_| "time_constant_s"),
            FollowerModel::Kinematic => [
                ("start_joints_deg", self.start_joints_deg.is_some()),
                ("frame_yaw_deg", self.frame_yaw_deg.is_some()),
                ("error_gain_per_s", self.error_gain_per_s.is_some()),
                ("joint_velocity_scale", self.joint_velocity_scale.is_some()),
            ]
            .into_iter()
            .find_map(|(name, set)| set.then_some(name)),
        }
    }
}

/// The default margin of the derived work cell ([`WorkCell::AroundTask`]), m: the box of the
/// follower's start and every translation target, grown by 0.15 m on every side. The largest
/// excursion of the reference beyond that box in the shipped scenarios' runs that complete is
/// measured in `docs/teleop-sim.md` ("The work cell"); 0.15 m holds it with room to spare.
pub const DEFAULT_WORK_CELL_MARGIN_M: f64 = 0.15;

/// The largest work-cell margin a scenario may give, m.
pub const MAX_WORK_CELL_MARGIN_M: f64 = 2.0;

/// The largest coordinate of a work cell's corner, m (a real cell is a few metres at most).
pub const MAX_WORK_CELL_COORDINATE_M: f64 = 10.0;

/// The follower's work cell (`[safety_box]`): the axis-aligned box in the follower's global
/// frame `G` (the task frame, origin at the follower's start) that teleop-runtime's
/// `SafetyBox` keeps the reference in. A reference that would leave it is not sent: the loop
/// holds the last reference inside, renders no wrench that cycle and re-anchors the
/// controller there (`teleop_runtime::LoopFault::SafetyBox`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum WorkCell {
    /// The box of the follower's start and every translation step's target, grown by
    /// `margin_m` on every side (`[safety_box] margin_m`, default
    /// [`DEFAULT_WORK_CELL_MARGIN_M`], allowed [0.01, [`MAX_WORK_CELL_MARGIN_M`]]).
    AroundTask {
        /// The growth on every side, m.
        margin_m: f64,
    },
    /// Corners given in the scenario (`[safety_box] min_m`, `max_m`): finite, within
    /// ±[`MAX_WORK_CELL_COORDINATE_M`], `min < max` on every axis, holding the follower's start
    /// and every translation target.
    Corners {
        /// The lower corner in `G`, m.
        min_m: Point3<f64>,
        /// The upper corner in `G`, m.
        max_m: Point3<f64>,
    },
}

impl Default for WorkCell {
    fn default() -> Self {
        Self::AroundTask {
            margin_m: DEFAULT_WORK_CELL_MARGIN_M,
        }
    }
}

/// Which controller settings a scenario starts from.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ControllerPreset {
    /// The controller crate's recommended settings (SO(3) rotations, bumpless switching,
    /// follower limits, slew-limited guidance).
    #[default]
    Default,
    /// Fig. 4 exactly as published (Euler-vector rotations, the thesis's switching, bare spring,
    /// no follower limits).
    Thesis,
}

/// Controller settings a scenario may override; `None` keeps the controller crate's default.
#[derive(Debug, Clone, Default, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ControllerSettings {
    /// The settings the overrides start from. Default [`ControllerPreset::Default`].
    #[serde(default)]
    pub preset: ControllerPreset,
    /// Any of modal-controller's `MultimodalSettings` fields, nested as they are
    /// (`velocity_scale_m_per_s_per_n`, `[controller.settings.guidance] stiffness_n_per_m`, ...),
    /// merged over the preset by `teleop_runtime::overlay` (a key the settings do not have is
    /// an error naming its path). Empty: the preset as it is.
    #[serde(default)]
    pub settings: serde_json::Value,
    /// Half width of the rotational EW box.
    pub rotational_half_width_deg: Option<f64>,
}

#[derive(Debug, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
enum StepSection {
    Translate {
        target_m: [f64; 3],
        #[serde(default = "default_tolerance_m")]
        tolerance_m: f64,
        #[serde(default)]
        dwell_s: f64,
        #[serde(default = "default_timeout_s")]
        timeout_s: f64,
    },
    Rotate {
        target_yaw_deg: f64,
        #[serde(default = "default_tolerance_deg")]
        tolerance_deg: f64,
        #[serde(default)]
        dwell_s: f64,
        #[serde(default = "default_timeout_s")]
        timeout_s: f64,
    },
    HoldHand {
        hand_in_device_m: [f64; 3],
        duration_s: f64,
    },
    Lean {
        lean_forward_deg: f64,
        duration_s: f64,
    },
    Pause {
        duration_s: f64,
    },
}

fn default_tolerance_m() -> f64 {
    0.005
}
fn default_tolerance_deg() -> f64 {
    1.0
}
fn default_timeout_s() -> f64 {
    60.0
}

/// A validated scenario.
#[derive(Debug, Clone, PartialEq)]
pub struct Scenario {
    /// Short name, the start of its output files' names (`NAME_proposed.csv`): non-empty,
    /// without `/`, `\`, `..` or control characters (see [`check_name`]).
    pub name: String,
    /// Free text.
    pub description: String,
    /// Control rate. Default 1000 Hz.
    pub rate_hz: f64,
    /// The run stops after this long even if steps remain. Default 300 s.
    pub max_duration_s: f64,
    /// Where the operator sits.
    pub seating: Seating,
    /// The operator's arm: the swivel choice from the scenario; lengths, palm offset, side and
    /// elbow filter are replaced by the EW's operator profile when the run starts.
    pub arm: ArmSettings,
    /// The operator's hand.
    pub hand: HandSettings,
    /// How the operator moves.
    pub policy: PolicySettings,
    /// Which operator drives the proposed controller (`[operator] model`, default
    /// [`OperatorModel::Perceptual`]; the baselines always use their scripted strategies).
    pub operator_model: OperatorModel,
    /// The leader device.
    pub device: DeviceSettings,
    /// The follower.
    pub follower: FollowerSettings,
    /// Controller overrides.
    pub controller: ControllerSettings,
    /// The follower's work cell, the safety box of every run (`[safety_box]`; default the
    /// task's box grown by [`DEFAULT_WORK_CELL_MARGIN_M`]).
    pub work_cell: WorkCell,
    /// The task.
    pub steps: Vec<TaskStep>,
}

/// What a scenario's name may be, in words.
pub const NAME_ALLOWED: &str = "a non-empty name without '/', '\\', '..' or control characters (it starts the output files' names)";

/// Checks a scenario's name: it is joined to the output folder as the start of file names, so
/// a name with a path separator or `..` would write outside the folder
/// (`../../escape_proposed.csv`), and an empty one gives files named `_proposed.csv`.
///
/// # Errors
/// [`SimError::InvalidSetting`] for field `name`, the value quoted.
pub fn check_name(name: &str) -> Result<(), SimError> {
    let bad = name.trim().is_empty()
        || name.contains(['/', '\\'])
        || name.contains("..")
        || name.chars().any(char::is_control);
    if bad {
        return Err(crate::error::invalid(
            "name",
            format!("{name:?}"),
            NAME_ALLOWED,
        ));
    }
    Ok(())
}

fn set<T: Copy>(target: &mut T, value: Option<T>) {
    if let Some(v) = value {
        *target = v;
    }
}

impl Scenario {
    /// Parses and validates a scenario; `origin` names the file in errors.
    ///
    /// # Errors
    /// [`SimError::ParseScenario`] with line and column for TOML or schema errors (unknown
    /// fields included), [`SimError::ScenarioField`] for a value out of range.
    pub fn from_toml_str(text: &str, origin: &Path) -> Result<Self, SimError> {
        let file: File = toml::from_str(text).map_err(|e| {
            let (line, column) = e
                .span()
                .map(|span| line_column(text, span.start))
                .unwrap_or((0, 0));
            SimError::ParseScenario {
                path: origin.to_owned(),
                line,
                column,
                message: e.message().to_owned(),
            }
        })?;
        if file.device.workspace == Some(WorkspaceShape::Sphere)
            && file.device.workspace_height_m.is_some()
        {
            return Err(SimError::ScenarioField {
                path: origin.to_owned(),
                field: "device.workspace_height_m".to_owned(),
                value: "set".to_owned(),
                allowed: "not with device.workspace = \"sphere\"".to_owned(),
            });
        }
        let model = file.follower.model.unwrap_or_default();
        if let Some(field) = file.follower.foreign_field(model) {
            return Err(SimError::ScenarioField {
                path: origin.to_owned(),
                field: format!("follower.{field}"),
                value: "set".to_owned(),
                allowed: format!("not with follower.model = \"{}\"", model.as_str()),
            });
        }
        let b = &file.safety_box;
        let corners_error = match (b.margin_m, b.min_m, b.max_m) {
            (Some(_), Some(_), _) | (Some(_), _, Some(_)) => Some((
                "safety_box.margin_m",
                "not with safety_box.min_m and max_m (a margin grows the task's box; corners give the box)",
            )),
            (None, Some(_), None) => Some(("safety_box.min_m", "only with safety_box.max_m")),
            (None, None, Some(_)) => Some(("safety_box.max_m", "only with safety_box.min_m")),
            _ => None,
        };
        if let Some((field, allowed)) = corners_error {
            return Err(SimError::ScenarioField {
                path: origin.to_owned(),
                field: field.to_owned(),
                value: "set".to_owned(),
                allowed: allowed.to_owned(),
            });
        }
        let scenario = Self::from_file(file);
        scenario.validate().map_err(|e| match e {
            SimError::InvalidSetting {
                field,
                value,
                allowed,
            } => SimError::ScenarioField {
                path: origin.to_owned(),
                field,
                value,
                allowed,
            },
            other => other,
        })?;
        Ok(scenario)
    }

    /// Reads, parses and validates a scenario file.
    ///
    /// # Errors
    /// [`SimError::ReadScenario`] when the file cannot be read, else as [`Scenario::from_toml_str`].
    pub fn load(path: &Path) -> Result<Self, SimError> {
        let text = std::fs::read_to_string(path).map_err(|cause| SimError::ReadScenario {
            path: path.to_owned(),
            cause,
        })?;
        Self::from_toml_str(&text, path)
    }

    /// One of the shipped scenarios by name: `thesis_task`, `leaning_forward`, `beyond_reach`.
    ///
    /// # Errors
    /// [`SimError::InvalidSetting`] for an unknown name.
    pub fn builtin(name: &str) -> Result<Self, SimError> {
        let text = match name {
            "thesis_task" => THESIS_TASK_TOML,
            "leaning_forward" => LEANING_FORWARD_TOML,
            "beyond_reach" => BEYOND_REACH_TOML,
            other => {
                return Err(crate::error::invalid(
                    "scenario",
                    other,
                    "one of thesis_task, leaning_forward, beyond_reach",
                ));
            }
        };
        Self::from_toml_str(text, &PathBuf::from(format!("<builtin {name}>")))
    }

    /// Checks every setting and step.
    ///
    /// # Errors
    /// [`SimError::InvalidSetting`] naming the field.
    pub fn validate(&self) -> Result<(), SimError> {
        check_name(&self.name)?;
        crate::error::check_range("simulation.rate_hz", self.rate_hz, 50.0, 20_000.0)?;
        crate::error::check_positive("simulation.max_duration_s", self.max_duration_s, 36_000.0)?;
        self.seating.validate()?;
        self.arm.validate()?;
        self.hand.validate()?;
        self.policy.validate()?;
        self.device.validate()?;
        self.follower.validate()?;
        let c = &self.controller;
        // The merged settings are checked as the controller checks them (typos, types, ranges).
        for kind in [ControllerKind::Proposed, ControllerKind::ProposedThesis] {
            crate::sim::controller_settings(self, kind)?
                .validate()
                .map_err(|e| SimError::Settings {
                    message: format!("controller.settings: {e}"),
                })?;
        }
        if let Some(v) = c.rotational_half_width_deg {
            crate::error::check_positive("controller.rotational_half_width_deg", v, 90.0)?;
        }
        if self.steps.is_empty() {
            return Err(crate::error::invalid("steps", "[]", "at least one step"));
        }
        for (i, s) in self.steps.iter().enumerate() {
            s.validate(i)?;
        }
        self.validate_work_cell()
    }

    /// The safety box every run of this scenario gives teleop-runtime's loop, in the follower's
    /// global frame `G`: [`Scenario::work_cell`] resolved (for [`WorkCell::AroundTask`] the box
    /// of the origin, where the follower starts, and every translation target, grown by the
    /// margin on every side).
    #[must_use]
    pub fn safety_box(&self) -> SafetyBox {
        match self.work_cell {
            WorkCell::AroundTask { margin_m } => {
                let mut lo = Point3::origin();
                let mut hi = Point3::origin();
                for step in &self.steps {
                    if let TaskStep::Translate { target_m, .. } = step {
                        lo = lo.inf(target_m);
                        hi = hi.sup(target_m);
                    }
                }
                let grow = Vector3::repeat(margin_m);
                SafetyBox::new(lo - grow, hi + grow)
            }
            WorkCell::Corners { min_m, max_m } => SafetyBox::new(min_m, max_m),
        }
    }

    /// Checks the work cell: the margin's range, or corners that are finite, ordered and hold
    /// the follower's start and every translation target.
    fn validate_work_cell(&self) -> Result<(), SimError> {
        let (min_m, max_m) = match self.work_cell {
            WorkCell::AroundTask { margin_m } => {
                return crate::error::check_range(
                    "safety_box.margin_m",
                    margin_m,
                    0.01,
                    MAX_WORK_CELL_MARGIN_M,
                );
            }
            WorkCell::Corners { min_m, max_m } => (min_m, max_m),
        };
        let c = MAX_WORK_CELL_COORDINATE_M;
        for axis in 0..3 {
            crate::error::check_range(&format!("safety_box.min_m[{axis}]"), min_m[axis], -c, c)?;
            crate::error::check_range(&format!("safety_box.max_m[{axis}]"), max_m[axis], -c, c)?;
            if max_m[axis] <= min_m[axis] {
                return Err(crate::error::invalid(
                    &format!("safety_box.max_m[{axis}]"),
                    max_m[axis],
                    &format!("above safety_box.min_m[{axis}] = {}", min_m[axis]),
                ));
            }
        }
        let cell = self.safety_box();
        let inside = format!(
            "inside the safety box, min_m {} to max_m {}",
            point_text(&min_m),
            point_text(&max_m)
        );
        if !cell.contains(&Point3::origin()) {
            return Err(crate::error::invalid(
                "safety_box",
                "a box without the follower's start [0, 0, 0]",
                &format!("the follower's start {inside}"),
            ));
        }
        for (i, step) in self.steps.iter().enumerate() {
            if let TaskStep::Translate { target_m, .. } = step {
                if !cell.contains(target_m) {
                    return Err(crate::error::invalid(
                        &format!("steps[{i}].target_m"),
                        point_text(target_m),
                        &inside,
                    ));
                }
            }
        }
        Ok(())
    }

    fn from_file(f: File) -> Self {
        let mut seating = Seating::default();
        if let Some(p) = f.seating.shoulder_in_device_m {
            seating.shoulder_in_device_m = Point3::from(p);
        }
        set(
            &mut seating.shoulder_above_hip_m,
            f.seating.shoulder_above_hip_m,
        );
        let mut arm = ArmSettings::default();
        set(&mut arm.swivel_samples, f.arm.swivel_samples);
        set(
            &mut arm.preferred_swivel_rad,
            f.arm.preferred_swivel_deg.map(f64::to_radians),
        );
        let mut hand = HandSettings::default();
        set(&mut hand.stiffness_n_per_m, f.hand.stiffness_n_per_m);
        set(&mut hand.damping_n_s_per_m, f.hand.damping_n_s_per_m);
        set(&mut hand.mass_kg, f.hand.mass_kg);
        set(
            &mut hand.rotational_stiffness_n_m_per_rad,
            f.hand.rotational_stiffness_n_m_per_rad,
        );
        set(
            &mut hand.rotational_damping_n_m_s_per_rad,
            f.hand.rotational_damping_n_m_s_per_rad,
        );
        set(&mut hand.inertia_kg_m2, f.hand.inertia_kg_m2);
        let o = f.operator;
        let mut policy = PolicySettings::default();
        set(&mut policy.reaction_delay_s, o.reaction_delay_s);
        set(&mut policy.reach_gain_per_s, o.reach_gain_per_s);
        set(&mut policy.max_hand_speed_m_per_s, o.max_hand_speed_m_per_s);
        set(&mut policy.turn_gain_per_s, o.turn_gain_per_s);
        set(
            &mut policy.max_turn_rate_rad_per_s,
            o.max_turn_rate_deg_per_s.map(f64::to_radians),
        );
        set(&mut policy.push_force_n, o.push_force_n);
        set(&mut policy.push_torque_n_m, o.push_torque_n_m);
        set(&mut policy.push_gain_m_per_n_s, o.push_gain_m_per_n_s);
        set(
            &mut policy.push_gain_rad_per_n_m_s,
            o.push_gain_rad_per_n_m_s,
        );
        set(&mut policy.comfort_margin_m, o.comfort_margin_m);
        set(
            &mut policy.comfort_rotation_rad,
            o.comfort_rotation_deg.map(f64::to_radians),
        );
        set(&mut policy.device_margin_m, o.device_margin_m);
        set(&mut policy.settle_speed_m_per_s, o.settle_speed_m_per_s);
        set(&mut policy.pushback_force_n, o.pushback_force_n);
        set(&mut policy.pushback_torque_n_m, o.pushback_torque_n_m);
        let operator_model = o.model.unwrap_or_default();
        let mut device = DeviceSettings::default();
        device.workspace = match f.device.workspace.unwrap_or_default() {
            WorkspaceShape::Cylinder => Workspace::Cylinder {
                radius_m: f.device.workspace_radius_m.unwrap_or(VENDOR_RADIUS_M),
                height_m: f.device.workspace_height_m.unwrap_or(VENDOR_HEIGHT_M),
            },
            WorkspaceShape::Sphere => Workspace::Sphere {
                radius_m: f
                    .device
                    .workspace_radius_m
                    .unwrap_or(Workspace::CHAI3D_SPHERE.radius_m()),
            },
        };
        if let Some(p) = f.device.start_position_m {
            device.start_position_m = Point3::from(p);
        }
        set(&mut device.max_force_n, f.device.max_force_n);
        set(&mut device.max_torque_n_m, f.device.max_torque_n_m);
        if let Some(v) = f.device.rotation_lower_deg {
            device.rotation_lower_rad = Vector3::from(v).map(f64::to_radians);
        }
        if let Some(v) = f.device.rotation_upper_deg {
            device.rotation_upper_rad = Vector3::from(v).map(f64::to_radians);
        }
        set(&mut device.handle_mass_kg, f.device.handle_mass_kg);
        set(
            &mut device.handle_inertia_kg_m2,
            f.device.handle_inertia_kg_m2,
        );
        let mut follower = FollowerSettings::default();
        set(&mut follower.model, f.follower.model);
        set(&mut follower.time_constant_s, f.follower.time_constant_s);
        if let Some(q) = f.follower.start_joints_deg {
            follower.start_joints_rad = q.map(f64::to_radians);
        }
        set(
            &mut follower.frame_yaw_rad,
            f.follower.frame_yaw_deg.map(f64::to_radians),
        );
        set(&mut follower.error_gain_per_s, f.follower.error_gain_per_s);
        set(
            &mut follower.joint_velocity_scale,
            f.follower.joint_velocity_scale,
        );
        set(
            &mut follower.off_track_position_m,
            f.follower.off_track_position_m,
        );
        set(
            &mut follower.off_track_rotation_rad,
            f.follower.off_track_rotation_deg.map(f64::to_radians),
        );
        set(
            &mut follower.max_speed_m_per_s,
            f.follower.max_speed_m_per_s,
        );
        set(
            &mut follower.max_angular_speed_rad_per_s,
            f.follower.max_angular_speed_deg_per_s.map(f64::to_radians),
        );
        let steps = f
            .steps
            .into_iter()
            .map(|s| match s {
                StepSection::Translate {
                    target_m,
                    tolerance_m,
                    dwell_s,
                    timeout_s,
                } => TaskStep::Translate {
                    target_m: Point3::from(target_m),
                    tolerance_m,
                    dwell_s,
                    timeout_s,
                },
                StepSection::Rotate {
                    target_yaw_deg,
                    tolerance_deg,
                    dwell_s,
                    timeout_s,
                } => TaskStep::Rotate {
                    target_yaw_rad: target_yaw_deg.to_radians(),
                    tolerance_rad: tolerance_deg.to_radians(),
                    dwell_s,
                    timeout_s,
                },
                StepSection::HoldHand {
                    hand_in_device_m,
                    duration_s,
                } => TaskStep::HoldHand {
                    hand_in_device_m: Point3::from(hand_in_device_m),
                    duration_s,
                },
                StepSection::Lean {
                    lean_forward_deg,
                    duration_s,
                } => TaskStep::Lean {
                    lean_forward_rad: lean_forward_deg.to_radians(),
                    duration_s,
                },
                StepSection::Pause { duration_s } => TaskStep::Pause { duration_s },
            })
            .collect();
        Self {
            name: f.name,
            description: f.description,
            rate_hz: f.simulation.rate_hz.unwrap_or(1000.0),
            max_duration_s: f.simulation.max_duration_s.unwrap_or(300.0),
            seating,
            arm,
            hand,
            policy,
            operator_model,
            device,
            follower,
            controller: f.controller,
            work_cell: match (f.safety_box.min_m, f.safety_box.max_m) {
                (Some(min_m), Some(max_m)) => WorkCell::Corners {
                    min_m: Point3::from(min_m),
                    max_m: Point3::from(max_m),
                },
                _ => WorkCell::AroundTask {
                    margin_m: f.safety_box.margin_m.unwrap_or(DEFAULT_WORK_CELL_MARGIN_M),
                },
            },
            steps,
        }
    }
}

/// A point as `[x, y, z]`.
fn point_text(p: &Point3<f64>) -> String {
    format!("[{}, {}, {}]", p.x, p.y, p.z)
}

/// One-based line and column of byte offset `at` in `text`.
fn line_column(text: &str, at: usize) -> (usize, usize) {
    let before = &text[..at.min(text.len())];
    let line = before.matches('\n').count() + 1;
    let column = before
        .rfind('\n')
        .map_or(before.len(), |i| before.len() - i - 1)
        + 1;
    (line, column)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shipped_scenarios_parse() {
        for name in ["thesis_task", "leaning_forward", "beyond_reach"] {
            let s = Scenario::builtin(name).unwrap();
            assert!(!s.steps.is_empty(), "{name}");
        }
    }

    #[test]
    fn controller_settings_are_the_preset_with_the_tables_fields_and_a_typo_is_named() {
        use modal_controller::MultimodalSettings;
        let steps = "[[steps]]\nkind = \"pause\"\nduration_s = 1.0\n";
        let text = format!(
            "name = \"x\"\n[controller]\npreset = \"thesis\"\n[controller.settings]\n\
             velocity_scale_m_per_s_per_n = 0.03\n[controller.settings.guidance]\n\
             stiffness_n_per_m = 150.0\n{steps}"
        );
        let s = Scenario::from_toml_str(&text, Path::new("ok.toml")).unwrap();
        let got = crate::sim::controller_settings(&s, ControllerKind::Proposed).unwrap();
        let mut want = MultimodalSettings::thesis();
        want.velocity_scale_m_per_s_per_n = 0.03;
        want.guidance.stiffness_n_per_m = 150.0;
        assert_eq!(got, want);

        let typo = text.replace(
            "[controller.settings.guidance]\nstiffness",
            "[controller.settings.guidance]\nstifness",
        );
        let m = Scenario::from_toml_str(&typo, Path::new("typo.toml"))
            .unwrap_err()
            .to_string();
        assert!(
            m.contains("unknown setting controller.settings.guidance.stifness_n_per_m")
                && m.contains("stiffness_n_per_m"),
            "{m}"
        );
        let negative = text.replace("stiffness_n_per_m = 150.0", "stiffness_n_per_m = -150.0");
        let m = Scenario::from_toml_str(&negative, Path::new("neg.toml"))
            .unwrap_err()
            .to_string();
        assert!(
            m.contains("controller.settings") && m.contains("stiffness"),
            "{m}"
        );
    }

    #[test]
    fn unknown_field_is_reported_with_line() {
        let text = "name = \"x\"\n[operator]\npush_forse_n = 3.0\n[[steps]]\nkind = \"pause\"\nduration_s = 1.0\n";
        let e = Scenario::from_toml_str(text, Path::new("bad.toml")).unwrap_err();
        let m = e.to_string();
        assert!(
            m.contains("bad.toml") && m.contains("line 3") && m.contains("push_forse_n"),
            "{m}"
        );
    }

    #[test]
    fn a_name_that_is_not_a_plain_file_name_part_is_refused() {
        let steps = "[[steps]]\nkind = \"pause\"\nduration_s = 1.0\n";
        for bad in [
            "../../escape",
            "a/b",
            "..",
            "a..b",
            "",
            "  ",
            "a\\\\b",
            "tab\\there",
        ] {
            let text = format!("name = \"{bad}\"\n{steps}");
            let e = Scenario::from_toml_str(&text, Path::new("bad.toml")).unwrap_err();
            let m = e.to_string();
            assert!(
                m.starts_with("invalid scenario bad.toml, field name = \"")
                    && m.contains(NAME_ALLOWED),
                "{bad:?}: {m}"
            );
        }
        for good in ["thesis_task", "run-2.b", "Ü x"] {
            let text = format!("name = \"{good}\"\n{steps}");
            assert!(
                Scenario::from_toml_str(&text, Path::new("ok.toml")).is_ok(),
                "{good}"
            );
        }
        // A scenario built in code is checked by validate (which `sim::run` calls) too.
        let mut s = Scenario::builtin("thesis_task").unwrap();
        s.name = "../up".to_owned();
        assert!(s.validate().unwrap_err().to_string().contains("name"));
    }

    #[test]
    fn out_of_range_value_names_the_field() {
        let text = "name = \"x\"\n[[steps]]\nkind = \"translate\"\ntarget_m = [0.0, 0.1, 0.0]\ndwell_s = -1.0\n";
        let e = Scenario::from_toml_str(text, Path::new("bad.toml")).unwrap_err();
        let m = e.to_string();
        assert!(m.contains("steps[0].dwell_s") && m.contains("-1"), "{m}");
    }

    #[test]
    fn device_section_selects_the_workspace_and_rejects_a_sphere_with_a_height() {
        let steps = "[[steps]]\nkind = \"pause\"\nduration_s = 1.0\n";
        let parse = |device: &str| {
            Scenario::from_toml_str(
                &format!("name = \"x\"\n[device]\n{device}\n{steps}"),
                Path::new("a.toml"),
            )
        };
        let s = Scenario::from_toml_str(&format!("name = \"x\"\n{steps}"), Path::new("a.toml"))
            .unwrap();
        assert_eq!(s.device.workspace, Workspace::VENDOR_CYLINDER);
        assert_eq!(s.device.start_position_m, Point3::origin());
        let s = parse("workspace = \"sphere\"").unwrap();
        assert_eq!(s.device.workspace, Workspace::CHAI3D_SPHERE);
        let s = parse("workspace_height_m = 0.1\nstart_position_m = [0.0, -0.05, 0.04]").unwrap();
        assert_eq!(
            s.device.workspace,
            Workspace::Cylinder {
                radius_m: 0.095,
                height_m: 0.1
            }
        );
        let e = parse("workspace = \"sphere\"\nworkspace_height_m = 0.1")
            .unwrap_err()
            .to_string();
        assert!(e.contains("device.workspace_height_m"), "{e}");
        // A start beyond the 50 mm half-height is named with its field.
        let e = parse("workspace_height_m = 0.1\nstart_position_m = [0.0, 0.0, 0.06]")
            .unwrap_err()
            .to_string();
        assert!(e.contains("start_position_m"), "{e}");
        let e = parse("workspace = \"cube\"").unwrap_err().to_string();
        assert!(e.contains("cube"), "{e}");
    }

    #[test]
    fn follower_section_selects_the_model_and_rejects_foreign_fields() {
        let steps = "[[steps]]\nkind = \"pause\"\nduration_s = 1.0\n";
        let s = Scenario::from_toml_str(&format!("name = \"x\"\n{steps}"), Path::new("a.toml"))
            .unwrap();
        assert_eq!(s.follower.model, FollowerModel::Iiwa14);
        let text = format!(
            "name = \"x\"\n[follower]\nmodel = \"kinematic\"\ntime_constant_s = 0.1\n{steps}"
        );
        let s = Scenario::from_toml_str(&text, Path::new("a.toml")).unwrap();
        assert_eq!(s.follower.model, FollowerModel::Kinematic);
        assert!((s.follower.time_constant_s - 0.1).abs() < 1e-15);
        let text = format!(
            "name = \"x\"\n[follower]\nmodel = \"kinematic\"\nstart_joints_deg = [0, 30, 0, -90, 0, 60, 0]\n{steps}"
        );
        let m = Scenario::from_toml_str(&text, Path::new("b.toml"))
            .unwrap_err()
            .to_string();
        assert!(
            m.contains("b.toml") && m.contains("follower.start_joints_deg"),
            "{m}"
        );
        let text = format!(
            "name = \"x\"\n[follower]\nstart_joints_deg = [0, 30, 0, -125, 0, 60, 0]\n{steps}"
        );
        let m = Scenario::from_toml_str(&text, Path::new("c.toml"))
            .unwrap_err()
            .to_string();
        assert!(
            m.contains("follower.start_joints_deg[3]") && m.contains("-125"),
            "{m}"
        );
        let text = format!("name = \"x\"\n[follower]\nmodel = \"ur5\"\n{steps}");
        let e = Scenario::from_toml_str(&text, Path::new("d.toml")).unwrap_err();
        assert!(matches!(e, SimError::ParseScenario { line: 3, .. }), "{e}");
    }

    #[test]
    fn the_default_work_cell_is_the_tasks_box_grown_by_the_margin() {
        // beyond_reach's targets are (0, 0.25, 0) and (0.25, 0.25, 0) m, the start the origin:
        // the box [0, 0.25] x [0, 0.25] x [0, 0] grown by the documented 0.15 m.
        let s = Scenario::builtin("beyond_reach").unwrap();
        assert_eq!(s.work_cell, WorkCell::AroundTask { margin_m: 0.15 });
        let b = s.safety_box();
        let close = |a: Point3<f64>, b: [f64; 3]| (a - Point3::from(b)).amax() < 1e-12;
        assert!(close(b.min_in_base_m, [-0.15, -0.15, -0.15]), "{b:?}");
        assert!(close(b.max_in_base_m, [0.4, 0.4, 0.15]), "{b:?}");
        // A scenario without a translation step: the start grown by the margin.
        let text = "name = \"x\"\n[safety_box]\nmargin_m = 0.2\n[[steps]]\nkind = \"pause\"\nduration_s = 1.0\n";
        let b = Scenario::from_toml_str(text, Path::new("a.toml"))
            .unwrap()
            .safety_box();
        assert!(close(b.min_in_base_m, [-0.2; 3]) && close(b.max_in_base_m, [0.2; 3]));
    }

    #[test]
    fn work_cell_corners_are_checked_with_the_field_and_the_allowed_range() {
        let steps = "[[steps]]\nkind = \"translate\"\ntarget_m = [0.1, 0.2, 0.0]\n";
        let parse = |cell: &str| {
            Scenario::from_toml_str(
                &format!("name = \"x\"\n[safety_box]\n{cell}\n{steps}"),
                Path::new("cell.toml"),
            )
        };
        let s = parse("min_m = [-0.3, -0.1, -0.2]\nmax_m = [0.3, 0.4, 0.2]").unwrap();
        assert_eq!(
            s.safety_box(),
            SafetyBox::new(Point3::new(-0.3, -0.1, -0.2), Point3::new(0.3, 0.4, 0.2))
        );
        let error = |cell: &str| parse(cell).unwrap_err().to_string();
        for (cell, wanted) in [
            (
                "margin_m = 0.0",
                "field safety_box.margin_m = 0 (allowed [0.01, 2])",
            ),
            (
                "margin_m = 3.5",
                "field safety_box.margin_m = 3.5 (allowed [0.01, 2])",
            ),
            (
                "min_m = [-0.3, 0.5, -0.2]\nmax_m = [0.3, 0.4, 0.2]",
                "field safety_box.max_m[1] = 0.4 (allowed above safety_box.min_m[1] = 0.5)",
            ),
            (
                "min_m = [-0.3, -0.1, -0.2]\nmax_m = [0.3, 0.4, 20.0]",
                "field safety_box.max_m[2] = 20 (allowed [-10, 10])",
            ),
            (
                "min_m = [-0.3, -0.1, -0.2]\nmax_m = [0.3, 0.15, 0.2]",
                "field steps[0].target_m = [0.1, 0.2, 0] (allowed inside the safety box, min_m [-0.3, -0.1, -0.2] to max_m [0.3, 0.15, 0.2])",
            ),
            (
                "min_m = [0.05, -0.1, -0.2]\nmax_m = [0.3, 0.4, 0.2]",
                "field safety_box = a box without the follower's start",
            ),
            (
                "min_m = [-0.3, -0.1, -0.2]",
                "field safety_box.min_m = set (allowed only with safety_box.max_m)",
            ),
            (
                "margin_m = 0.1\nmax_m = [0.3, 0.4, 0.2]\nmin_m = [-0.3, -0.1, -0.2]",
                "field safety_box.margin_m = set (allowed not with safety_box.min_m and max_m",
            ),
        ] {
            let m = error(cell);
            assert!(
                m.starts_with("invalid scenario cell.toml, ") && m.contains(wanted),
                "{cell}: {m}"
            );
        }
        // An unknown key is a parse error on its line.
        let e = parse("marign_m = 0.1").unwrap_err();
        assert!(matches!(e, SimError::ParseScenario { line: 3, .. }), "{e}");
    }

    #[test]
    fn unknown_step_kind_is_a_parse_error() {
        let text = "name = \"x\"\n[[steps]]\nkind = \"jump\"\nduration_s = 1.0\n";
        let e = Scenario::from_toml_str(text, Path::new("bad.toml")).unwrap_err();
        assert!(
            matches!(e, SimError::ParseScenario { line: 2.., .. }),
            "{e}"
        );
    }
}
