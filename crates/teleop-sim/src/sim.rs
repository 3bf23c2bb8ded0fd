//! The simulation loop: device, operator, controller, follower, one control cycle at a time.
//!
//! Each cycle: the shoulder is placed (the trunk may lean), the controller steps on the leader
//! sample, the device renders the saturated guidance wrench, the follower tracks the reference
//! (the iiwa 14 through `kinematics::FollowerTracker`, or the lag model; see [`crate::follower`]),
//! the operator's arm is solved and scored, everything is recorded, the operator perceives and
//! decides, and the handle is integrated under the hand's spring–damper and the guidance.

use std::collections::BTreeMap;

use ew_builder::{BuildSettings, OperatorProfile};
use ew_query::{ErgonomicWorkspace, RotationalWorkspace};
use modal_controller::haptics::Wrench;
use modal_controller::{BaselineSettings, ClutchPedal, Command, LeaderSample, MultimodalSettings};
use nalgebra::{Isometry3, Vector3};
use rula_core::arm::ArmRulaSettings;
use teleop_runtime::fakes::FakeClock;
use teleop_runtime::{
    Arming, FixedPlacement, IdleWork, LoopFault, LoopSettings, Ports, SafetyBox, StaleSettings,
    TeleopLoop,
};

use crate::device::{HandleState, LeaderDevice};
use crate::error::SimError;
use crate::follower::{Follower, TrackStatus};
use crate::operator::{ArmModel, ArmSettings};
use crate::perceptual::{PerceptualOperator, Sensation, Senses};
use crate::policy::{
    DelayLine, Intent, OperatorModel, OperatorPolicy, Perception, StepOutcome, Strategy, yaw_of,
};
use crate::record::CycleRecord;
use crate::scenario::{ControllerPreset, Scenario};
use crate::summary::{RunSummary, summarize};

/// Which controller a run uses: modal-controller's one [`ControllerKind`] (its names are the
/// ones written in files and tables).
pub use modal_controller::ControllerKind;

/// The controllers the demo compares, in the order it runs them.
pub const COMPARED: [ControllerKind; 3] = [
    ControllerKind::Proposed,
    ControllerKind::Conventional,
    ControllerKind::Clutch,
];

/// The operator's strategy for a controller.
#[must_use]
pub fn strategy(kind: ControllerKind) -> Strategy {
    match kind {
        ControllerKind::Proposed | ControllerKind::ProposedThesis => Strategy::Reindex,
        ControllerKind::Conventional => Strategy::Direct,
        ControllerKind::Clutch => Strategy::Clutch,
    }
}

/// Parses a controller's name ([`ControllerKind::name`]).
///
/// # Errors
/// [`SimError::InvalidSetting`] for an unknown name.
pub fn parse_controller(name: &str) -> Result<ControllerKind, SimError> {
    ControllerKind::from_name(name).map_err(|_| {
        crate::error::invalid(
            "controller",
            name,
            "proposed, proposed-thesis, conventional or clutch",
        )
    })
}

/// Parses a run's name: a controller's name, optionally followed by `-scripted` or
/// `-perceptual` for the operator model (`proposed-scripted`); without it the controller's
/// default operator ([`operator_model`]).
///
/// # Errors
/// [`SimError::InvalidSetting`] for an unknown name.
pub fn parse_run(name: &str) -> Result<(ControllerKind, Option<OperatorModel>), SimError> {
    for model in [OperatorModel::Scripted, OperatorModel::Perceptual] {
        if let Some(kind) = name.strip_suffix(&format!("-{}", model.as_str())) {
            if let Ok(kind) = ControllerKind::from_name(kind) {
                return Ok((kind, Some(model)));
            }
        }
    }
    ControllerKind::from_name(name)
        .map(|kind| (kind, None))
        .map_err(|_| {
            crate::error::invalid(
                "controller",
                name,
                "proposed, proposed-thesis, conventional or clutch, optionally followed by -scripted or -perceptual",
            )
        })
}

/// The multimodal controller's settings for a scenario: the preset with the scenario's overrides.
///
/// # Errors
/// As [`controller_settings`].
pub fn multimodal_settings(scenario: &Scenario) -> Result<MultimodalSettings, SimError> {
    controller_settings(scenario, ControllerKind::Proposed)
}

/// The settings a run of `kind` gives [`ControllerKind::build`]: the scenario's preset
/// ([`ControllerKind::ProposedThesis`] is the thesis preset whatever the scenario says) with its
/// overrides. The baselines read only `limits` and `watchdog`, which are the preset's
/// ([`baseline_settings`]).
///
/// # Errors
/// [`SimError::Settings`] naming the key of `[controller.settings]` that the settings do not
/// have, or whose value has the wrong type.
pub fn controller_settings(
    scenario: &Scenario,
    kind: ControllerKind,
) -> Result<MultimodalSettings, SimError> {
    let c = &scenario.controller;
    let preset = match (c.preset, kind) {
        (ControllerPreset::Thesis, _) | (_, ControllerKind::ProposedThesis) => {
            MultimodalSettings::thesis()
        }
        (ControllerPreset::Default, _) => MultimodalSettings::default(),
    };
    if c.settings.is_null() {
        return Ok(preset);
    }
    teleop_runtime::overlay::overlay(&preset, &c.settings, "controller.settings").map_err(|e| {
        SimError::Settings {
            message: e.to_string(),
        }
    })
}

/// The baselines' settings for a scenario.
#[must_use]
pub fn baseline_settings(scenario: &Scenario) -> BaselineSettings {
    match scenario.controller.preset {
        ControllerPreset::Default => BaselineSettings::default(),
        ControllerPreset::Thesis => BaselineSettings::thesis(),
    }
}

/// The rotational EW for a scenario.
///
/// # Errors
/// [`SimError::InvalidSetting`] when the half width is rejected by ew-query.
pub fn rotational_workspace(scenario: &Scenario) -> Result<RotationalWorkspace, SimError> {
    match scenario.controller.rotational_half_width_deg {
        None => Ok(RotationalWorkspace::default()),
        Some(h) => RotationalWorkspace::symmetric_deg(h).map_err(|e| {
            crate::error::invalid("controller.rotational_half_width_deg", h, &e.to_string())
        }),
    }
}

/// An operator's EW with the profile it was built from (the simulated arm must be the arm the
/// EW was built for).
#[derive(Debug, Clone)]
pub struct OperatorEw {
    /// The ew-builder profile (arm lengths, side, palm offset, RULA thresholds).
    pub profile: OperatorProfile,
    /// The query structure of its EW (shoulder frame).
    pub workspace: ErgonomicWorkspace,
}

fn ew_error(e: &ew_builder::EwBuilderError) -> SimError {
    SimError::Workspace {
        message: e.to_string(),
    }
}

impl OperatorEw {
    /// Builds the EW of `profile` with ew-builder.
    ///
    /// # Errors
    /// [`SimError::Workspace`] when the build fails.
    pub fn build(profile: &OperatorProfile, settings: &BuildSettings) -> Result<Self, SimError> {
        let built = ew_builder::build(profile, settings).map_err(|e| ew_error(&e))?;
        let workspace = built.workspace().map_err(|e| ew_error(&e))?;
        Ok(Self {
            profile: built.profile,
            workspace,
        })
    }

    /// ew-builder's default EW of the thesis's operator (full resolution, fidelity checked).
    ///
    /// # Errors
    /// [`SimError::Workspace`] when the build fails.
    pub fn build_default() -> Result<Self, SimError> {
        let built = ew_builder::build_default().map_err(|e| ew_error(&e))?;
        let workspace = built.workspace().map_err(|e| ew_error(&e))?;
        Ok(Self {
            profile: built.profile,
            workspace,
        })
    }

    /// The thesis operator's EW at a coarse resolution (`resolution_m`, 1500 elbow points, no
    /// fidelity targets): seconds instead of tens of seconds, for tests and parameter studies.
    ///
    /// # Errors
    /// [`SimError::Workspace`] when the build fails.
    pub fn build_coarse(resolution_m: f64) -> Result<Self, SimError> {
        let default = OperatorProfile::default();
        let profile = OperatorProfile {
            resolution_m,
            sweep: ew_builder::SweepSettings {
                elbow_points: 1500,
                ..default.sweep
            },
            ..default
        };
        Self::build(
            &profile,
            &BuildSettings {
                targets: None,
                ..BuildSettings::default()
            },
        )
    }

    /// Wraps an EW built elsewhere (e.g. read from an EW file) with its profile.
    #[must_use]
    pub fn from_parts(profile: OperatorProfile, workspace: ErgonomicWorkspace) -> Self {
        Self { profile, workspace }
    }
}

/// A finished run.
#[derive(Debug, Clone)]
pub struct Run {
    /// The controller used.
    pub controller: ControllerKind,
    /// The run's name in files and tables: the controller's name, with the operator model
    /// appended when it is not that controller's default (`proposed-scripted`) and the senses
    /// taken away, if any (`proposed-no-touch`).
    pub label: String,
    /// The operator model that drove the run (the baselines' is always `Scripted`).
    pub operator_model: OperatorModel,
    /// One record per control cycle.
    pub records: Vec<CycleRecord>,
    /// The outcome of each task step.
    pub outcomes: Vec<StepOutcome>,
    /// The summary table row.
    pub summary: RunSummary,
    /// The control period.
    pub dt_s: f64,
    /// Where the follower's global frame sits in the robot's base frame (`None` for the
    /// kinematic lag model, which has no base).
    pub base_from_follower_origin: Option<Isometry3<f64>>,
    /// The safety box the loop kept the reference in (the scenario's work cell in `G`,
    /// [`Scenario::safety_box`]).
    pub safety_box: SafetyBox,
    /// Cycles in which the loop's supervisor held the reference at the safety box's wall
    /// (the controller's reference would have left it; `LoopFault::SafetyBox`).
    pub safety_box_holds: usize,
    /// Wall-clock time at which the run started, nanoseconds since the UNIX epoch (the MCAP's
    /// log times count from it; 0 if the system clock reads before the epoch).
    pub start_unix_ns: u64,
}

/// The iiwa 14's joint names, in the order of the records' joint columns (the URDF's).
pub const IIWA_JOINT_NAMES: [&str; 7] = [
    "iiwa_joint_1",
    "iiwa_joint_2",
    "iiwa_joint_3",
    "iiwa_joint_4",
    "iiwa_joint_5",
    "iiwa_joint_6",
    "iiwa_joint_7",
];

impl Run {
    /// Metadata for the MCAP file.
    #[must_use]
    pub fn metadata(&self, scenario: &Scenario) -> BTreeMap<String, String> {
        let mut m = BTreeMap::new();
        m.insert("scenario".to_owned(), scenario.name.clone());
        m.insert("controller".to_owned(), self.controller.name().to_owned());
        m.insert("run".to_owned(), self.label.clone());
        m.insert(
            "operator_model".to_owned(),
            self.operator_model.as_str().to_owned(),
        );
        m.insert("rate_hz".to_owned(), scenario.rate_hz.to_string());
        m.insert("completed".to_owned(), self.summary.completed.to_string());
        let follower = &scenario.follower;
        m.insert(
            "follower_model".to_owned(),
            follower.model.as_str().to_owned(),
        );
        if let Some(placement) = &self.base_from_follower_origin {
            let joints: Vec<String> = follower
                .start_joints_rad
                .iter()
                .map(|q| format!("{:.6}", q.to_degrees()))
                .collect();
            m.insert(
                "follower_start_joints_deg".to_owned(),
                format!("[{}]", joints.join(", ")),
            );
            let t = placement.translation.vector;
            let q = placement.rotation.coords;
            m.insert(
                "base_from_follower_origin".to_owned(),
                format!(
                    "translation_m [{:.9}, {:.9}, {:.9}], rotation_xyzw [{:.9}, {:.9}, {:.9}, {:.9}]",
                    t.x, t.y, t.z, q.x, q.y, q.z, q.w
                ),
            );
        }
        let (lo, hi) = (self.safety_box.min_in_base_m, self.safety_box.max_in_base_m);
        m.insert(
            "safety_box_in_follower_origin_m".to_owned(),
            format!(
                "min [{:.6}, {:.6}, {:.6}], max [{:.6}, {:.6}, {:.6}]",
                lo.x, lo.y, lo.z, hi.x, hi.y, hi.z
            ),
        );
        m.insert(
            "safety_box_holds".to_owned(),
            self.safety_box_holds.to_string(),
        );
        m.insert(
            "generator".to_owned(),
            format!("teleop-sim {}", env!("CARGO_PKG_VERSION")),
        );
        m
    }
}

/// The simulated leader device as teleop-runtime's port: the cycle sets the handle's sample,
/// the loop renders the wrench here (the device saturates it).
#[derive(Debug, Clone, Copy)]
struct LeaderPort {
    sample: LeaderSample,
    wrench: Wrench,
}

impl teleop_runtime::LeaderDevice for LeaderPort {
    fn latest_sample(&mut self) -> Option<LeaderSample> {
        Some(self.sample)
    }

    fn render_wrench(&mut self, wrench: &Wrench) {
        self.wrench = *wrench;
    }
}

/// The simulated follower as teleop-runtime's port: the cycle sets its achieved pose, the loop
/// leaves the reference here (the follower tracks it after the step).
#[derive(Debug, Clone, Copy)]
struct FollowerPort {
    measured: Isometry3<f64>,
    reference: Option<Isometry3<f64>>,
}

impl teleop_runtime::FollowerRobot for FollowerPort {
    fn measured_state(&mut self) -> Option<teleop_runtime::FollowerState> {
        Some(teleop_runtime::FollowerState {
            base_from_tool: self.measured,
            joints: None,
        })
    }

    fn send_reference(&mut self, reference: &teleop_runtime::FollowerReference) {
        if let teleop_runtime::FollowerReference::Cartesian { base_from_tool } = reference {
            self.reference = Some(*base_from_tool);
        }
    }
}

type SimLoop<'a> =
    TeleopLoop<&'a ErgonomicWorkspace, LeaderPort, FollowerPort, FixedPlacement, FakeClock>;

/// teleop-runtime's loop over the simulation, stepped by the caller: the controller from the
/// factory, started at the follower's pose, armed at the first cycle (the simulated operator is
/// ready: the documented arming step), no idle-time warm-up (a simulation has no idle time).
/// The safety box is the scenario's work cell in the follower's frame `G`
/// ([`Scenario::safety_box`]: by default the box of the start and the targets grown by
/// 0.15 m), so a reference that would leave it is held at its wall as on a real robot; there
/// is no orientation limit; the stale limit is the controller's watchdog.
fn sim_loop<'a>(
    scenario: &Scenario,
    kind: ControllerKind,
    ew: &'a ErgonomicWorkspace,
    rotational: RotationalWorkspace,
    start: &LeaderSample,
    follower_pose: &Isometry3<f64>,
) -> Result<SimLoop<'a>, SimError> {
    let controller = controller_settings(scenario, kind)?;
    let mut settings = LoopSettings::new(kind);
    settings.rate_hz = scenario.rate_hz;
    settings.controller = controller;
    settings.rotational = rotational;
    settings.device_from_shoulder = scenario.seating.device_from_shoulder(0.0);
    settings.safety_box = scenario.safety_box();
    settings.orientation_limit = None;
    settings.stale = StaleSettings {
        min_stale_after_s: controller
            .watchdog
            .stale_after_s
            .max(1.0 / scenario.rate_hz),
        ..StaleSettings::default()
    };
    settings.arming = Arming::Explicit;
    settings.idle = IdleWork::Nothing;
    let ports = Ports {
        leader: LeaderPort {
            sample: *start,
            wrench: Wrench::zero(),
        },
        follower: FollowerPort {
            measured: *follower_pose,
            reference: None,
        },
        body: FixedPlacement(settings.device_from_shoulder),
        clock: FakeClock::default(),
    };
    let mut lp = TeleopLoop::new(settings, ew, ports).map_err(|e| SimError::Controller {
        controller: kind.name().to_owned(),
        message: e.to_string(),
    })?;
    lp.arm();
    Ok(lp)
}

/// Runs `scenario` with controller `kind` for the operator `operator` (their EW and the arm it
/// was built for; the arm is scored with the profile's RULA thresholds). The proposed
/// controllers are driven by the scenario's operator model (default the perceptual operator),
/// the baselines by their scripted strategies.
///
/// # Errors
/// [`SimError::InvalidSetting`] / [`SimError::Controller`] for settings the parts reject,
/// [`SimError::Posture`] if the arm cannot be scored in some cycle.
pub fn run(
    scenario: &Scenario,
    operator: &OperatorEw,
    kind: ControllerKind,
) -> Result<Run, SimError> {
    run_with(
        scenario,
        operator,
        kind,
        operator_model(scenario, kind),
        Senses::default(),
    )
}

/// The operator model a run of `kind` uses for `scenario`: the scenario's for the proposed
/// controllers, [`OperatorModel::Scripted`] for the baselines.
#[must_use]
pub fn operator_model(scenario: &Scenario, kind: ControllerKind) -> OperatorModel {
    match kind {
        ControllerKind::Proposed | ControllerKind::ProposedThesis => scenario.operator_model,
        ControllerKind::Conventional | ControllerKind::Clutch => OperatorModel::Scripted,
    }
}

/// The name of a run in files and tables (see [`Run::label`]).
#[must_use]
pub fn run_label(kind: ControllerKind, model: OperatorModel, senses: Senses) -> String {
    let default = match kind {
        ControllerKind::Proposed | ControllerKind::ProposedThesis => OperatorModel::Perceptual,
        ControllerKind::Conventional | ControllerKind::Clutch => OperatorModel::Scripted,
    };
    let mut label = kind.name().to_owned();
    if model != default {
        label.push('-');
        label.push_str(model.as_str());
    }
    if model == OperatorModel::Perceptual {
        if !senses.touch {
            label.push_str("-no-touch");
        }
        if !senses.proprioception {
            label.push_str("-no-proprioception");
        }
    }
    label
}

/// The operator of a run: the scripted policy (which reads the EW) or the perceptual operator
/// (which never receives it).
enum Operator {
    Scripted(OperatorPolicy),
    Perceptual(PerceptualOperator),
}

impl Operator {
    fn done(&self) -> bool {
        match self {
            Self::Scripted(p) => p.done(),
            Self::Perceptual(p) => p.done(),
        }
    }

    fn outcomes(&self) -> &[StepOutcome] {
        match self {
            Self::Scripted(p) => p.outcomes(),
            Self::Perceptual(p) => p.outcomes(),
        }
    }
}

/// [`run`] with a chosen operator model and, for the perceptual operator, chosen senses (an
/// operator without touch never feels the guidance; without proprioception it never relaxes
/// toward comfort). The perceptual model drives the baselines too when asked: it then does what
/// a person does with them (it never feels a push with the conventional controller and never
/// presses the clutch).
///
/// # Errors
/// As [`run`].
pub fn run_with(
    scenario: &Scenario,
    operator: &OperatorEw,
    kind: ControllerKind,
    model: OperatorModel,
    senses: Senses,
) -> Result<Run, SimError> {
    scenario.validate()?;
    let start_unix_ns = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| u64::try_from(d.as_nanos()).unwrap_or(u64::MAX));
    let ew = &operator.workspace;
    let rula: ArmRulaSettings = operator.profile.rula;
    let arm_settings = ArmSettings {
        swivel_samples: scenario.arm.swivel_samples,
        preferred_swivel_rad: scenario.arm.preferred_swivel_rad,
        ..ArmSettings::from_profile(&operator.profile)
    };
    let dt_s = 1.0 / scenario.rate_hz;
    let rotational = rotational_workspace(scenario)?;
    let mut device = LeaderDevice::new(scenario.device.clone())?;
    let rest = HandleState::at_rest(scenario.device.start_position_m);
    device.reset(rest);
    let mut follower = Follower::new(&scenario.follower)?;
    let base_from_follower_origin = follower.base_from_origin().copied();
    // The reference starts at the follower's pose (the origin of `G`, the identity).
    let start = *follower.pose();
    let first = LeaderSample::new(0.0, rest.position_m, rest.orientation());
    let mut lp = sim_loop(scenario, kind, ew, rotational, &first, &start)?;
    #[allow(
        clippy::cast_possible_truncation,
        clippy::cast_sign_loss,
        reason = "a period of at most 1 s"
    )]
    let period_ns = (1e9 / scenario.rate_hz).round() as u64;
    let arm = ArmModel::new(arm_settings, rula)?;
    scenario.hand.validate()?;
    let mut policy_settings = scenario.policy.clone();
    policy_settings.guidance_stiffness_n_per_m =
        multimodal_settings(scenario)?.guidance.stiffness_n_per_m;
    let mut policy = match model {
        OperatorModel::Scripted => Operator::Scripted(OperatorPolicy::new(
            policy_settings,
            strategy(kind),
            scenario.steps.clone(),
            &rest,
        )?),
        OperatorModel::Perceptual => Operator::Perceptual(PerceptualOperator::with_senses(
            policy_settings,
            scenario.steps.clone(),
            &rest,
            senses,
        )?),
    };
    let delay_cycles = (scenario.policy.reaction_delay_s / dt_s).round() as usize;
    let mut seen: DelayLine<(Isometry3<f64>, HandleState)> =
        DelayLine::new(delay_cycles, (Isometry3::identity(), rest));
    let max_cycles = (scenario.max_duration_s / dt_s).ceil() as usize;
    let mut records = Vec::with_capacity(max_cycles.min(2_000_000));
    let mut lean_rad = 0.0;
    let mut clutch = ClutchPedal::Released;
    let mut finished_at: Option<f64> = None;
    let mut previous_reference = start;
    let mut extra_cycles = 0usize;
    let mut safety_box_holds = 0usize;
    for k in 0..max_cycles {
        let t = k as f64 * dt_s;
        let device_from_shoulder = scenario.seating.device_from_shoulder(lean_rad);
        let handle = *device.state();
        let mut sample = LeaderSample::new(t, handle.position_m, handle.orientation());
        sample.clutch = clutch;
        let ports = lp.ports_mut();
        ports.leader.sample = sample;
        ports.body = FixedPlacement(device_from_shoulder);
        ports.follower.measured = *follower.pose();
        let report = lp.step();
        lp.ports_mut().clock.advance_ns(period_ns);
        let Some(mut command) = report.command else {
            return Err(SimError::Controller {
                controller: kind.name().to_owned(),
                message: format!(
                    "the loop did not run the controller at {t} s: {}",
                    report
                        .fault
                        .map_or_else(|| report.phase.to_string(), |f| f.to_string())
                ),
            });
        };
        if matches!(report.fault, Some(LoopFault::SafetyBox(_))) {
            safety_box_holds += 1;
        }
        // What the loop sent: on a safety-box hold the last reference inside and no wrench.
        command.follower_reference = report.reference_sent.unwrap_or(command.follower_reference);
        command.leader_wrench = report.wrench_sent;
        command.translation_mode = report.translation_mode;
        command.rotation_mode = report.rotation_mode;
        let (force, torque) = device.settings().saturate(
            command.leader_wrench.force_n,
            command.leader_wrench.torque_n_m,
        );
        let tracked = follower.track(&command.follower_reference, dt_s);

        // The operator's arm for this cycle's handle pose.
        let handle_in_shoulder = device_from_shoulder.inverse_transform_point(&handle.position_m);
        let wrist = arm.wrist_for_handle(&handle_in_shoulder);
        let yaw_deg = handle.rotation_rad.z.to_degrees();
        let roll_deg = handle.rotation_rad.y.to_degrees();
        let pose = arm.solve(&wrist, yaw_deg, roll_deg).map_err(|e| match e {
            SimError::Posture { message, .. } => SimError::Posture { time_s: t, message },
            other => other,
        })?;

        // Perception and decision.
        let follower_seen = seen.push((*follower.pose(), handle));
        let intent: Intent = match &mut policy {
            Operator::Scripted(p) => p.step(
                &Perception {
                    time_s: t,
                    handle: &handle,
                    felt_force_n: force,
                    felt_torque_n_m: torque,
                    follower_seen: follower_seen.0,
                    handle_then: follower_seen.1,
                    ew,
                    device_from_shoulder,
                    device_workspace: device.settings().workspace,
                    rotation_lower_rad: device.settings().rotation_lower_rad,
                    rotation_upper_rad: device.settings().rotation_upper_rad,
                },
                dt_s,
            ),
            // The perceptual operator senses no EW: only what a person sees and feels.
            Operator::Perceptual(p) => p.step(
                &Sensation {
                    time_s: t,
                    handle: &handle,
                    felt_force_n: force,
                    felt_torque_n_m: torque,
                    follower_seen: follower_seen.0,
                    handle_then: follower_seen.1,
                    felt_rula: pose.rula.score,
                    device_workspace: device.settings().workspace,
                    rotation_lower_rad: device.settings().rotation_lower_rad,
                    rotation_upper_rad: device.settings().rotation_upper_rad,
                },
                dt_s,
            ),
        };

        let mut cycle = record(
            t,
            &handle,
            &command,
            force,
            torque,
            &previous_reference,
            follower.pose(),
            &pose,
            &device_from_shoulder,
            lean_rad,
            clutch,
            &intent,
            dt_s,
        );
        add_follower(&mut cycle, &follower, &tracked);
        records.push(cycle);
        previous_reference = command.follower_reference;

        // Act: the hand's spring–damper plus the rendered guidance move the handle.
        let (hand_force, hand_torque) =
            scenario
                .hand
                .wrench(&intent.position_m, &intent.rotation_rad, &handle);
        device.step(
            hand_force + force,
            hand_torque + torque,
            scenario.hand.mass_kg,
            scenario.hand.inertia_kg_m2,
            dt_s,
        );
        lean_rad = intent.lean_forward_rad;
        clutch = if intent.clutch {
            ClutchPedal::Pressed
        } else {
            ClutchPedal::Released
        };
        if policy.done() && finished_at.is_none() {
            finished_at = Some(t);
        }
        if finished_at.is_some() {
            extra_cycles += 1;
            // Record half a second after the task so the last transients show.
            if extra_cycles as f64 * dt_s >= 0.5 {
                break;
            }
        }
    }
    let outcomes = policy.outcomes().to_vec();
    let reached = outcomes.iter().filter(|o| o.reached).count();
    let task_duration_s = finished_at.unwrap_or_else(|| records.last().map_or(0.0, |r| r.time_s));
    let label = run_label(kind, model, senses);
    let summary = summarize(
        &label,
        &records,
        dt_s,
        reached,
        scenario.steps.len(),
        task_duration_s,
    );
    Ok(Run {
        controller: kind,
        label,
        operator_model: model,
        records,
        outcomes,
        summary,
        dt_s,
        base_from_follower_origin,
        safety_box: scenario.safety_box(),
        safety_box_holds,
        start_unix_ns,
    })
}

/// Fills the follower's joints, tracking error and limit flags into a cycle's record.
fn add_follower(cycle: &mut CycleRecord, follower: &Follower, tracked: &TrackStatus) {
    let mut positions = [f64::NAN; 7];
    let mut velocities = [f64::NAN; 7];
    if let Some((q, v)) = follower.joints() {
        for (target, value) in positions.iter_mut().zip(q) {
            *target = *value;
        }
        for (target, value) in velocities.iter_mut().zip(v) {
            *target = *value;
        }
    }
    cycle.set_follower_joints(&positions, &velocities);
    let e = tracked.position_error_m;
    cycle.tracking_error_x_m = e.x;
    cycle.tracking_error_y_m = e.y;
    cycle.tracking_error_z_m = e.z;
    cycle.tracking_error_m = e.norm();
    cycle.tracking_error_rad = tracked.rotation_error_rad;
    cycle.follower_at_joint_limit = tracked.at_joint_limit;
    cycle.follower_at_rate_limit = tracked.at_rate_limit;
    cycle.follower_off_track = tracked.off_track;
    cycle.follower_holding = tracked.holding;
}

#[allow(
    clippy::too_many_arguments,
    reason = "assembles one flat record from every part of the cycle"
)]
fn record(
    t: f64,
    handle: &HandleState,
    command: &Command,
    force: Vector3<f64>,
    torque: Vector3<f64>,
    previous_reference: &Isometry3<f64>,
    follower: &Isometry3<f64>,
    pose: &crate::operator::ArmPose,
    device_from_shoulder: &Isometry3<f64>,
    lean_rad: f64,
    clutch: ClutchPedal,
    intent: &crate::policy::Intent,
    dt_s: f64,
) -> CycleRecord {
    let d = &command.diagnostics;
    let ew_error = d
        .ew_query
        .filter(|q| q.is_valid() && !q.inside)
        .map_or(Vector3::zeros(), |q| q.closest_point - handle.position_m);
    let ew_distance = d
        .ew_query
        .filter(|q| q.is_valid())
        .map_or(f64::NAN, |q| q.distance_m);
    let rot_violation = d
        .rotation_query
        .map_or(Vector3::zeros(), |q| q.violation_rad);
    let reference = &command.follower_reference;
    let reference_yaw = yaw_of(&reference.rotation);
    let yaw_rate =
        crate::policy::wrap_angle_pub(reference_yaw - yaw_of(&previous_reference.rotation)) / dt_s;
    let v = d.reference_velocity_m_per_s;
    let p = reference.translation.vector;
    let f = follower.translation.vector;
    let s = device_from_shoulder.translation.vector;
    let r = handle.rotation_rad;
    let lq = handle.orientation().into_inner();
    let rq = reference.rotation.into_inner();
    let fq = follower.rotation.into_inner();
    CycleRecord {
        time_s: t,
        step: intent.step,
        phase: intent.phase,
        interaction: intent.interaction,
        leader_x_m: handle.position_m.x,
        leader_y_m: handle.position_m.y,
        leader_z_m: handle.position_m.z,
        leader_pitch_rad: r.x,
        leader_roll_rad: r.y,
        leader_yaw_rad: r.z,
        leader_quat_w: lq.w,
        leader_quat_x: lq.i,
        leader_quat_y: lq.j,
        leader_quat_z: lq.k,
        ew_distance_m: ew_distance,
        ew_error_x_m: ew_error.x,
        ew_error_y_m: ew_error.y,
        ew_error_z_m: ew_error.z,
        rot_error_pitch_rad: rot_violation.x,
        rot_error_roll_rad: rot_violation.y,
        rot_error_yaw_rad: rot_violation.z,
        force_x_n: force.x,
        force_y_n: force.y,
        force_z_n: force.z,
        torque_x_n_m: torque.x,
        torque_y_n_m: torque.y,
        torque_z_n_m: torque.z,
        reference_x_m: p.x,
        reference_y_m: p.y,
        reference_z_m: p.z,
        reference_yaw_rad: reference_yaw,
        reference_quat_w: rq.w,
        reference_quat_x: rq.i,
        reference_quat_y: rq.j,
        reference_quat_z: rq.k,
        reference_vx_m_per_s: v.x,
        reference_vy_m_per_s: v.y,
        reference_vz_m_per_s: v.z,
        reference_wz_rad_per_s: yaw_rate,
        follower_x_m: f.x,
        follower_y_m: f.y,
        follower_z_m: f.z,
        follower_yaw_rad: yaw_of(&follower.rotation),
        follower_quat_w: fq.w,
        follower_quat_x: fq.i,
        follower_quat_y: fq.j,
        follower_quat_z: fq.k,
        translation_mode: command.translation_mode,
        rotation_mode: command.rotation_mode,
        clutch_pressed: clutch == ClutchPedal::Pressed,
        rula: pose.rula.score,
        rula_upper_arm: pose.rula.upper_arm.total,
        rula_lower_arm: pose.rula.lower_arm.total,
        rula_wrist: pose.rula.wrist,
        rula_wrist_twist: pose.rula.wrist_twist,
        shoulder_pitch_deg: pose.rula.angles.pitch_deg,
        shoulder_abduction_deg: pose.rula.angles.abduction_deg,
        elbow_bend_deg: pose.rula.elbow_bend_deg,
        elbow_x_m: pose.elbow_in_shoulder_m.x,
        elbow_y_m: pose.elbow_in_shoulder_m.y,
        elbow_z_m: pose.elbow_in_shoulder_m.z,
        wrist_x_m: pose.wrist_in_shoulder_m.x,
        wrist_y_m: pose.wrist_in_shoulder_m.y,
        wrist_z_m: pose.wrist_in_shoulder_m.z,
        within_reach: pose.within_reach,
        shoulder_x_m: s.x,
        shoulder_y_m: s.y,
        shoulder_z_m: s.z,
        lean_forward_rad: lean_rad,
        follower_joint_1_rad: f64::NAN,
        follower_joint_2_rad: f64::NAN,
        follower_joint_3_rad: f64::NAN,
        follower_joint_4_rad: f64::NAN,
        follower_joint_5_rad: f64::NAN,
        follower_joint_6_rad: f64::NAN,
        follower_joint_7_rad: f64::NAN,
        follower_joint_1_rad_per_s: f64::NAN,
        follower_joint_2_rad_per_s: f64::NAN,
        follower_joint_3_rad_per_s: f64::NAN,
        follower_joint_4_rad_per_s: f64::NAN,
        follower_joint_5_rad_per_s: f64::NAN,
        follower_joint_6_rad_per_s: f64::NAN,
        follower_joint_7_rad_per_s: f64::NAN,
        tracking_error_x_m: f64::NAN,
        tracking_error_y_m: f64::NAN,
        tracking_error_z_m: f64::NAN,
        tracking_error_m: f64::NAN,
        tracking_error_rad: f64::NAN,
        follower_at_joint_limit: false,
        follower_at_rate_limit: false,
        follower_off_track: false,
        follower_holding: false,
    }
}
