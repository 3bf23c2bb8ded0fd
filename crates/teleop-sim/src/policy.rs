//! The scripted virtual operator's policy: what the hand intends each cycle to perform the task.
//! It reads the EW (its comfort zone, its push points); [`crate::perceptual`] is the operator that
//! does not, and the default for the proposed controller ([`OperatorModel`]).
//!
//! The policy sees what a person at the device sees and feels: the follower's pose (through a
//! reaction delay), the handle's pose and the guidance wrench in the hand, and it knows its own
//! comfort zone (the EW placed at its shoulder). It never sets a controller mode: it moves the
//! hand's *intended* pose, and the hand's spring–damper ([`crate::operator::HandSettings`]) moves
//! the handle. With the proposed controller the operator reindexes by pushing the handle out of
//! the EW and holding a felt force there; the mode switch is the controller's reaction to where
//! the handle is.
//!
//! A translation step works on `q = p_h + R⁻¹ (T − p_f)`, the handle position that would put the
//! follower on the target `T` in pose control (`R` the leader-to-follower rotation the operator
//! perceives, `p_f` the follower). Strategies:
//!
//! * [`Strategy::Direct`] (conventional controller): move the hand to `q`, as far as the device's
//!   workspace allows.
//! * [`Strategy::Reindex`] (proposed controller): while `q` lies inside the comfort zone (the EW
//!   shrunk by a margin), move the hand to `q`; otherwise push: with `e = R⁻¹ (T − p_f)` the
//!   remaining error in the device frame, `d = e/|e|` and `c` the EW point nearest the handle,
//!   aim the hand at `c + d·F/k` (clamped inside the device; along the outward normal at `c`
//!   when that point would not leave the EW), so the felt guidance opposes `d` and velocity mode
//!   moves the follower along `d`. The push ends once `c + e`, the pose goal after re-entering
//!   the EW at `c`, lies in the comfort zone; the hand then returns to its rest point inside the
//!   EW and approaches in pose mode.
//! * [`Strategy::Clutch`] (clutch baseline, a trained operator): when `q` lies outside the
//!   comfort zone, hold the clutch and bring the hand to where the remaining error ends at the
//!   rest point, release, reach (more strokes for a larger error); rotations ratchet the
//!   handle's yaw the same way within the device's range.
//!
//! Rotation steps work the same way on the handle angles, with the rotational EW (the box) and a
//! comfort range well inside the RULA wrist's neutral band.

use std::collections::VecDeque;

use ew_query::ErgonomicWorkspace;
use nalgebra::{Isometry3, Point3, UnitQuaternion, Vector3};

use crate::device::{HandleState, Workspace};
use crate::error::{SimError, check_positive, check_range};
use crate::record::OperatorPhase;

/// How the operator goes about the task; chosen by the controller being used.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Strategy {
    /// Move the hand where the follower should go (pose–pose teleoperation).
    Direct,
    /// Reindex by pushing out of the EW, interact from inside it (the proposed controller).
    Reindex,
    /// Re-centre with the clutch before interacting, ratchet rotations (clutch baseline).
    Clutch,
}

/// Which virtual operator drives the proposed controller (scenario `[operator] model`).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum OperatorModel {
    /// The perceptual operator ([`crate::perceptual`]): target, force on the hand and its own
    /// posture's comfort, never the EW. The default.
    #[default]
    Perceptual,
    /// The scripted policy ([`OperatorPolicy`] with [`Strategy::Reindex`]): reads the EW to
    /// plan its pushes and its comfort zone.
    Scripted,
}

impl OperatorModel {
    /// The model's name as written in scenario files and run names.
    #[must_use]
    pub fn as_str(self) -> &'static str {
        match self {
            Self::Perceptual => "perceptual",
            Self::Scripted => "scripted",
        }
    }
}

/// One step of a task.
#[derive(Debug, Clone, PartialEq)]
pub enum TaskStep {
    /// Bring the follower's position to `target_m` (global frame) without rotating it, then
    /// interact for `dwell_s`.
    Translate {
        /// Target position of the follower.
        target_m: Point3<f64>,
        /// Distance at which the target counts as reached.
        tolerance_m: f64,
        /// Interaction period once reached.
        dwell_s: f64,
        /// Give up after this long.
        timeout_s: f64,
    },
    /// Turn the follower about the global z axis to `target_yaw_rad`, then interact for `dwell_s`.
    Rotate {
        /// Target yaw of the follower.
        target_yaw_rad: f64,
        /// Angle at which the target counts as reached.
        tolerance_rad: f64,
        /// Interaction period once reached.
        dwell_s: f64,
        /// Give up after this long.
        timeout_s: f64,
    },
    /// Hold the hand at a fixed point of the device frame for `duration_s` (an interaction at a
    /// fixed spot, as in the thesis's Appendix E).
    HoldHand {
        /// Where the hand goes.
        hand_in_device_m: Point3<f64>,
        /// How long it stays.
        duration_s: f64,
    },
    /// Lean the trunk to `lean_forward_rad` (absolute, from upright) over `duration_s`, the hand
    /// holding its place.
    Lean {
        /// Final lean.
        lean_forward_rad: f64,
        /// Time the lean takes.
        duration_s: f64,
    },
    /// Rest for `duration_s`: the hand holds where it is.
    Pause {
        /// How long.
        duration_s: f64,
    },
}

impl TaskStep {
    /// Checks the step's fields; `index` names it in the error.
    ///
    /// # Errors
    /// [`SimError::InvalidSetting`] naming `steps[index].field`.
    pub fn validate(&self, index: usize) -> Result<(), SimError> {
        let f = |name: &str| format!("steps[{index}].{name}");
        match self {
            Self::Translate {
                target_m,
                tolerance_m,
                dwell_s,
                timeout_s,
            } => {
                for (axis, v) in target_m.iter().enumerate() {
                    check_range(&f(&format!("target_m[{axis}]")), *v, -10.0, 10.0)?;
                }
                check_positive(&f("tolerance_m"), *tolerance_m, 0.5)?;
                check_range(&f("dwell_s"), *dwell_s, 0.0, 3600.0)?;
                check_positive(&f("timeout_s"), *timeout_s, 36_000.0)
            }
            Self::Rotate {
                target_yaw_rad,
                tolerance_rad,
                dwell_s,
                timeout_s,
            } => {
                check_range(
                    &f("target_yaw_deg"),
                    target_yaw_rad.to_degrees(),
                    -180.0,
                    180.0,
                )?;
                check_positive(&f("tolerance_deg"), tolerance_rad.to_degrees(), 45.0)?;
                check_range(&f("dwell_s"), *dwell_s, 0.0, 3600.0)?;
                check_positive(&f("timeout_s"), *timeout_s, 36_000.0)
            }
            Self::HoldHand {
                hand_in_device_m,
                duration_s,
            } => {
                for (axis, v) in hand_in_device_m.iter().enumerate() {
                    check_range(&f(&format!("hand_in_device_m[{axis}]")), *v, -1.0, 1.0)?;
                }
                check_positive(&f("duration_s"), *duration_s, 3600.0)
            }
            Self::Lean {
                lean_forward_rad,
                duration_s,
            } => {
                check_range(
                    &f("lean_forward_deg"),
                    lean_forward_rad.to_degrees(),
                    -30.0,
                    60.0,
                )?;
                check_positive(&f("duration_s"), *duration_s, 3600.0)
            }
            Self::Pause { duration_s } => check_positive(&f("duration_s"), *duration_s, 3600.0),
        }
    }
}

/// How the virtual operator moves; every default is documented at its field.
#[derive(Debug, Clone, PartialEq)]
pub struct PolicySettings {
    /// Delay between the follower's motion and the operator's reaction to it. Default 0.15 s
    /// (visual reaction to a moving target).
    pub reaction_delay_s: f64,
    /// Gain of the hand's reaching motion toward its goal. Default 4 1/s.
    pub reach_gain_per_s: f64,
    /// Highest speed of the intended hand motion. Default 0.15 m/s (unhurried reaching).
    pub max_hand_speed_m_per_s: f64,
    /// Gain of the handle-turning motion. Default 4 1/s.
    pub turn_gain_per_s: f64,
    /// Highest turning rate of the intended handle angles. Default 0.5 rad/s.
    pub max_turn_rate_rad_per_s: f64,
    /// Guidance force the operator holds while reindexing. Default 3 N (30 mm beyond the EW with
    /// the thesis's 100 N/m spring; a light, sustainable push).
    pub push_force_n: f64,
    /// Guidance torque the operator holds while reindexing rotation. Default 0.04 N·m (about 4.6°
    /// beyond the ±15° box with a 0.5 N·m/rad box spring).
    pub push_torque_n_m: f64,
    /// Gain of a force-feedback push-point search, `ṗ = g (f_felt − f_desired)`. Default
    /// 0.05 m/(N·s). Validated and kept for scenario files; translation pushes now aim at a
    /// planned push point (see [`Strategy::Reindex`]) and do not use it.
    pub push_gain_m_per_n_s: f64,
    /// The guidance stiffness the operator has learnt (to judge the push depth from the push
    /// force). Default 100 N/m, the thesis's spring.
    pub guidance_stiffness_n_per_m: f64,
    /// Gain of the torque feedback that finds the rotational push angle. Default 8 rad/(N·m·s).
    pub push_gain_rad_per_n_m_s: f64,
    /// Depth inside the EW the operator wants the hand at to interact. Default 0.015 m.
    pub comfort_margin_m: f64,
    /// Handle angle the operator accepts while interacting, per axis. Default 4° (inside the
    /// RULA wrist's ±5° neutral band); the operator starts a rotational push only beyond 2.5
    /// times this.
    pub comfort_rotation_rad: f64,
    /// Distance kept from the device's workspace boundary when aiming. Default 0.005 m.
    pub device_margin_m: f64,
    /// Handle speed below which the operator considers the hand settled. Default 0.01 m/s.
    pub settle_speed_m_per_s: f64,
    /// Force against the wanted motion at which the perceptual operator feels the handle push
    /// back ([`crate::perceptual`]). Default 0.5 N (about the smallest force a person notices
    /// on a handle held in a relaxed grip).
    pub pushback_force_n: f64,
    /// Torque against the wanted turn at which the perceptual operator feels the handle push
    /// back. Default 0.01 N·m.
    pub pushback_torque_n_m: f64,
}

impl Default for PolicySettings {
    fn default() -> Self {
        Self {
            reaction_delay_s: 0.15,
            reach_gain_per_s: 4.0,
            max_hand_speed_m_per_s: 0.15,
            turn_gain_per_s: 4.0,
            max_turn_rate_rad_per_s: 0.5,
            push_force_n: 3.0,
            push_torque_n_m: 0.04,
            push_gain_m_per_n_s: 0.05,
            guidance_stiffness_n_per_m: 100.0,
            push_gain_rad_per_n_m_s: 8.0,
            comfort_margin_m: 0.015,
            comfort_rotation_rad: 4f64.to_radians(),
            device_margin_m: 0.005,
            settle_speed_m_per_s: 0.01,
            pushback_force_n: 0.5,
            pushback_torque_n_m: 0.01,
        }
    }
}

impl PolicySettings {
    /// Checks every field.
    ///
    /// # Errors
    /// [`SimError::InvalidSetting`] naming the bad field.
    pub fn validate(&self) -> Result<(), SimError> {
        check_range("operator.reaction_delay_s", self.reaction_delay_s, 0.0, 2.0)?;
        check_positive("operator.reach_gain_per_s", self.reach_gain_per_s, 100.0)?;
        check_positive(
            "operator.max_hand_speed_m_per_s",
            self.max_hand_speed_m_per_s,
            5.0,
        )?;
        check_positive("operator.turn_gain_per_s", self.turn_gain_per_s, 100.0)?;
        check_positive(
            "operator.max_turn_rate_rad_per_s",
            self.max_turn_rate_rad_per_s,
            20.0,
        )?;
        check_positive("operator.push_force_n", self.push_force_n, 50.0)?;
        check_positive("operator.push_torque_n_m", self.push_torque_n_m, 5.0)?;
        check_positive(
            "operator.push_gain_m_per_n_s",
            self.push_gain_m_per_n_s,
            10.0,
        )?;
        check_positive(
            "operator.guidance_stiffness_n_per_m",
            self.guidance_stiffness_n_per_m,
            1e5,
        )?;
        check_positive(
            "operator.push_gain_rad_per_n_m_s",
            self.push_gain_rad_per_n_m_s,
            1000.0,
        )?;
        check_range("operator.comfort_margin_m", self.comfort_margin_m, 0.0, 0.1)?;
        check_positive(
            "operator.comfort_rotation_deg",
            self.comfort_rotation_rad.to_degrees(),
            45.0,
        )?;
        check_range("operator.device_margin_m", self.device_margin_m, 0.0, 0.05)?;
        check_positive(
            "operator.settle_speed_m_per_s",
            self.settle_speed_m_per_s,
            1.0,
        )?;
        check_positive("operator.pushback_force_n", self.pushback_force_n, 20.0)?;
        check_positive(
            "operator.pushback_torque_n_m",
            self.pushback_torque_n_m,
            1.0,
        )
    }
}

/// What the operator perceives in a cycle.
#[derive(Debug, Clone, Copy)]
pub struct Perception<'a> {
    /// Simulation time.
    pub time_s: f64,
    /// The handle, felt without delay.
    pub handle: &'a HandleState,
    /// The guidance force felt in the hand (device frame).
    pub felt_force_n: Vector3<f64>,
    /// The guidance torque felt in the hand (per handle axis).
    pub felt_torque_n_m: Vector3<f64>,
    /// The follower's pose as seen, `reaction_delay_s` ago.
    pub follower_seen: Isometry3<f64>,
    /// The handle at the same past instant: the operator judges where the hand must go from
    /// a consistent snapshot (the hand then, the follower then), which keeps the reaction
    /// delay from driving pose-mode reaching into oscillation.
    pub handle_then: HandleState,
    /// The operator's EW (in the shoulder frame).
    pub ew: &'a ErgonomicWorkspace,
    /// Where the shoulder is now.
    pub device_from_shoulder: Isometry3<f64>,
    /// The device's translational workspace (its stops).
    pub device_workspace: Workspace,
    /// The device's rotation ranges.
    pub rotation_lower_rad: Vector3<f64>,
    /// The device's rotation ranges.
    pub rotation_upper_rad: Vector3<f64>,
}

/// What the operator does in a cycle.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Intent {
    /// Where the hand is headed (device frame).
    pub position_m: Point3<f64>,
    /// The handle angles the hand is turning to.
    pub rotation_rad: Vector3<f64>,
    /// Whether the clutch button is held.
    pub clutch: bool,
    /// The trunk's lean forward.
    pub lean_forward_rad: f64,
    /// What the operator is doing.
    pub phase: OperatorPhase,
    /// The current step (the step count once done).
    pub step: usize,
    /// Whether this is an interaction period.
    pub interaction: bool,
}

/// The outcome of one task step.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StepOutcome {
    /// Step index.
    pub step: usize,
    /// Whether the target was reached (always true for hold, lean and pause steps).
    pub reached: bool,
    /// When the step began.
    pub start_s: f64,
    /// When the target was reached (the dwell began), if it was.
    pub reached_s: Option<f64>,
    /// When the step ended.
    pub end_s: f64,
}

/// The operator policy's state.
#[derive(Debug, Clone)]
pub struct OperatorPolicy {
    task: TaskSteps,
    strategy: Strategy,
    clutch: bool,
    recentre_goal: Point3<f64>,
    recentre_rotation: Vector3<f64>,
    home_position: Point3<f64>,
    push_direction: Vector3<f64>,
    /// The push's direction is frozen for the rest of the push (the error came within
    /// `2 × comfort_margin_m` of zero once).
    push_frozen: bool,
    returning: bool,
}

fn clamp_norm(v: Vector3<f64>, max: f64) -> Vector3<f64> {
    let n = v.norm();
    if n > max && n > 0.0 { v * (max / n) } else { v }
}

fn wrap_angle(a: f64) -> f64 {
    wrap_angle_pub(a)
}

/// Wraps an angle to `[−π, π)`.
#[must_use]
pub fn wrap_angle_pub(a: f64) -> f64 {
    (a + std::f64::consts::PI).rem_euclid(std::f64::consts::TAU) - std::f64::consts::PI
}

/// Yaw (about global z) of a rotation, `Rz(yaw) Ry Rx` convention.
#[must_use]
pub fn yaw_of(rotation: &UnitQuaternion<f64>) -> f64 {
    rotation.euler_angles().2
}

/// What the scripted and the perceptual operator share: the task's steps and which one is under
/// way, its dwell, the hand's intended pose and lean within the person's motor limits
/// ([`PolicySettings`]), and the steps that only hold, lean or pause the hand. Each operator
/// model decides how to translate and rotate; the rest of a step is this one mechanism.
#[derive(Debug, Clone)]
pub(crate) struct TaskSteps {
    pub(crate) settings: PolicySettings,
    pub(crate) steps: Vec<TaskStep>,
    pub(crate) index: usize,
    pub(crate) step_start_s: f64,
    pub(crate) dwell_start_s: Option<f64>,
    pub(crate) phase: OperatorPhase,
    pub(crate) intent_position: Point3<f64>,
    pub(crate) intent_rotation: Vector3<f64>,
    pub(crate) lean_rad: f64,
    pub(crate) lean_from_rad: f64,
    pub(crate) hold_position: Point3<f64>,
    pub(crate) outcomes: Vec<StepOutcome>,
}

impl TaskSteps {
    /// Validates the settings and the steps; the hand starts at `start`.
    pub(crate) fn new(
        settings: PolicySettings,
        steps: Vec<TaskStep>,
        start: &HandleState,
    ) -> Result<Self, SimError> {
        settings.validate()?;
        for (i, s) in steps.iter().enumerate() {
            s.validate(i)?;
        }
        Ok(Self {
            settings,
            steps,
            index: 0,
            step_start_s: 0.0,
            dwell_start_s: None,
            phase: OperatorPhase::Reach,
            intent_position: start.position_m,
            intent_rotation: start.rotation_rad,
            lean_rad: 0.0,
            lean_from_rad: 0.0,
            hold_position: start.position_m,
            outcomes: Vec::new(),
        })
    }

    pub(crate) fn done(&self) -> bool {
        self.index >= self.steps.len()
    }

    /// The step under way; once every step is over, `None`, and the hand holds where it is.
    pub(crate) fn current(&mut self, dt_s: f64) -> Option<TaskStep> {
        let step = self.steps.get(self.index).cloned();
        if step.is_none() {
            self.phase = OperatorPhase::Done;
            let hold = self.hold_position;
            self.reach_toward(hold, dt_s);
        }
        step
    }

    pub(crate) fn finish_step(&mut self, time_s: f64, reached: bool, handle: &HandleState) {
        self.outcomes.push(StepOutcome {
            step: self.index,
            reached,
            start_s: self.step_start_s,
            reached_s: self.dwell_start_s,
            end_s: time_s,
        });
        self.index += 1;
        self.step_start_s = time_s;
        self.dwell_start_s = None;
        self.phase = OperatorPhase::Reach;
        self.hold_position = handle.position_m;
        self.lean_from_rad = self.lean_rad;
    }

    pub(crate) fn reach_toward(&mut self, goal: Point3<f64>, dt_s: f64) {
        let s = &self.settings;
        let v = clamp_norm(
            (goal - self.intent_position) * s.reach_gain_per_s,
            s.max_hand_speed_m_per_s,
        );
        self.intent_position += v * dt_s;
    }

    pub(crate) fn turn_toward(&mut self, goal: Vector3<f64>, axes: [bool; 3], dt_s: f64) {
        let s = &self.settings;
        for axis in 0..3 {
            if axes[axis] {
                let rate = ((goal[axis] - self.intent_rotation[axis]) * s.turn_gain_per_s)
                    .clamp(-s.max_turn_rate_rad_per_s, s.max_turn_rate_rad_per_s);
                self.intent_rotation[axis] += rate * dt_s;
            }
        }
    }

    /// A translation or rotation step once its goal is `reached` (or not): the dwell, then the
    /// next step; the step ends unreached after `timeout_s`. Returns whether the cycle is an
    /// interaction period.
    pub(crate) fn dwell_or_timeout(
        &mut self,
        t: f64,
        reached: bool,
        dwell_s: f64,
        timeout_s: f64,
        h: &HandleState,
    ) -> bool {
        if let Some(start) = self.dwell_start_s {
            self.phase = OperatorPhase::Interact;
            if t - start >= dwell_s {
                self.finish_step(t, true, h);
                return false;
            }
            return true;
        }
        if reached {
            self.dwell_start_s = Some(t);
            self.phase = OperatorPhase::Interact;
            if dwell_s <= 0.0 {
                self.finish_step(t, true, h);
                return false;
            }
            return true;
        }
        if t - self.step_start_s >= timeout_s {
            self.finish_step(t, false, h);
        }
        false
    }

    /// A `HoldHand` step: the hand at `hand_in_device_m`, the handle turned back to rest, an
    /// interaction period for `duration_s`. Returns whether the cycle is an interaction period.
    pub(crate) fn hold_hand(
        &mut self,
        hand_in_device_m: Point3<f64>,
        duration_s: f64,
        t: f64,
        h: &HandleState,
        dt_s: f64,
    ) -> bool {
        self.phase = OperatorPhase::HoldHand;
        self.reach_toward(hand_in_device_m, dt_s);
        self.turn_toward(Vector3::zeros(), [true; 3], dt_s);
        if t - self.step_start_s >= duration_s {
            self.dwell_start_s = Some(self.step_start_s);
            self.finish_step(t, true, h);
            return false;
        }
        true
    }

    /// A `Lean` step: the trunk to `lean_forward_rad` on a cosine blend over `duration_s`, the
    /// hand held.
    pub(crate) fn lean(
        &mut self,
        lean_forward_rad: f64,
        duration_s: f64,
        t: f64,
        h: &HandleState,
        dt_s: f64,
    ) {
        let elapsed = t - self.step_start_s;
        self.phase = OperatorPhase::Lean;
        let u = (elapsed / duration_s).clamp(0.0, 1.0);
        let blend = 0.5 - 0.5 * (std::f64::consts::PI * u).cos();
        self.lean_rad = self.lean_from_rad + (lean_forward_rad - self.lean_from_rad) * blend;
        let hold = self.hold_position;
        self.reach_toward(hold, dt_s);
        if elapsed >= duration_s {
            self.lean_rad = lean_forward_rad;
            self.finish_step(t, true, h);
        }
    }

    /// A `Pause` step: the hand held for `duration_s`.
    pub(crate) fn pause(&mut self, duration_s: f64, t: f64, h: &HandleState, dt_s: f64) {
        self.phase = OperatorPhase::Reach;
        let hold = self.hold_position;
        self.reach_toward(hold, dt_s);
        if t - self.step_start_s >= duration_s {
            self.finish_step(t, true, h);
        }
    }

    /// Keeps the intended pose within the device (its workspace less the settings' margin, the
    /// rotation stops) and says it as the cycle's [`Intent`], the clutch released.
    pub(crate) fn intent(
        &mut self,
        device_workspace: &Workspace,
        rotation_lower_rad: Vector3<f64>,
        rotation_upper_rad: Vector3<f64>,
        interaction: bool,
    ) -> Intent {
        let inner = device_workspace.shrunk(self.settings.device_margin_m);
        self.intent_position = inner.clamp(&self.intent_position);
        for axis in 0..3 {
            self.intent_rotation[axis] = self.intent_rotation[axis]
                .clamp(rotation_lower_rad[axis], rotation_upper_rad[axis]);
        }
        Intent {
            position_m: self.intent_position,
            rotation_rad: self.intent_rotation,
            clutch: false,
            lean_forward_rad: self.lean_rad,
            phase: if self.done() {
                OperatorPhase::Done
            } else {
                self.phase
            },
            step: self.index,
            interaction,
        }
    }
}

impl OperatorPolicy {
    /// A policy that will perform `steps` with `strategy`, the hand starting at `start`.
    ///
    /// # Errors
    /// [`SimError::InvalidSetting`] when the settings or a step do not validate.
    pub fn new(
        settings: PolicySettings,
        strategy: Strategy,
        steps: Vec<TaskStep>,
        start: &HandleState,
    ) -> Result<Self, SimError> {
        Ok(Self {
            task: TaskSteps::new(settings, steps, start)?,
            strategy,
            clutch: false,
            recentre_goal: start.position_m,
            recentre_rotation: start.rotation_rad,
            home_position: start.position_m,
            push_direction: Vector3::zeros(),
            push_frozen: false,
            returning: false,
        })
    }

    /// The settings.
    #[must_use]
    pub fn settings(&self) -> &PolicySettings {
        &self.task.settings
    }

    /// Whether every step is over.
    #[must_use]
    pub fn done(&self) -> bool {
        self.task.index >= self.task.steps.len()
    }

    /// The outcome of each finished step.
    #[must_use]
    pub fn outcomes(&self) -> &[StepOutcome] {
        &self.task.outcomes
    }

    /// Advances the policy by one cycle and returns the intent.
    pub fn step(&mut self, view: &Perception<'_>, dt_s: f64) -> Intent {
        let step_before = self.task.index;
        let interaction = self.advance(view, dt_s);
        if self.task.index != step_before {
            // A new step starts with the clutch released and no return stroke.
            self.clutch = false;
            self.returning = false;
        }
        Intent {
            clutch: self.clutch,
            ..self.task.intent(
                &view.device_workspace,
                view.rotation_lower_rad,
                view.rotation_upper_rad,
                interaction,
            )
        }
    }

    /// The step logic; returns whether the cycle is an interaction period.
    fn advance(&mut self, view: &Perception<'_>, dt_s: f64) -> bool {
        let t = view.time_s;
        let h = *view.handle;
        let Some(step) = self.task.current(dt_s) else {
            return false;
        };
        // The leader-to-follower rotation as the operator judges it.
        let then = view.handle_then;
        // The clutch baseline's translation is never rotated (its pose–pose core adds the
        // handle's displacement as it is), whatever a rotation stroke left between the handle
        // and the follower; the operator knows this.
        let mapping = if self.strategy == Strategy::Clutch {
            UnitQuaternion::identity()
        } else {
            view.follower_seen.rotation * then.orientation().inverse()
        };
        match step {
            TaskStep::Translate {
                target_m,
                tolerance_m,
                dwell_s,
                timeout_s,
            } => {
                let follower = Point3::from(view.follower_seen.translation.vector);
                let error_global = target_m - follower;
                let error_leader = mapping.inverse() * error_global;
                let q = then.position_m + error_leader;
                let hold_rotation = self.task.intent_rotation;
                self.task.turn_toward(hold_rotation, [true; 3], dt_s);
                self.translate(q, view, dt_s);
                let reached = error_global.norm() <= tolerance_m
                    && h.velocity_m_per_s.norm() <= self.task.settings.settle_speed_m_per_s
                    && !self.clutch
                    && !self.returning
                    && (self.strategy != Strategy::Reindex
                        || self.task.phase != OperatorPhase::Push);
                self.task
                    .dwell_or_timeout(t, reached, dwell_s, timeout_s, &h)
            }
            TaskStep::Rotate {
                target_yaw_rad,
                tolerance_rad,
                dwell_s,
                timeout_s,
            } => {
                let follower_yaw = yaw_of(&view.follower_seen.rotation);
                let error_global =
                    Vector3::new(0.0, 0.0, wrap_angle(target_yaw_rad - follower_yaw));
                // The operator sees a yaw error and turns the handle about its own yaw axis,
                // the wrist's other axes back to neutral. (Mapping the error through the
                // perceived leader-to-follower rotation `R_f R_h⁻¹` instead, as translation
                // does, reads the handle's own tilt into the goal whenever the reference does
                // not carry it: in rotational velocity mode the reference keeps its pitch and
                // roll while the handle's drift, so the goal's pitch and roll grew with the
                // remaining yaw error and fed back through the hand, with the Fig. 4 preset up
                // to the stops; docs/teleop-sim.md, "The Fig. 4 preset".)
                let q = Vector3::new(0.0, 0.0, then.rotation_rad.z + error_global.z);
                let hold = self.task.hold_position;
                self.task.reach_toward(hold, dt_s);
                self.rotate(q, view, dt_s);
                let reached = error_global.z.abs() <= tolerance_rad
                    && h.rotation_rate_rad_per_s.norm() <= 0.05
                    && !self.clutch
                    && (self.strategy != Strategy::Reindex
                        || self.task.phase != OperatorPhase::Push);
                self.task
                    .dwell_or_timeout(t, reached, dwell_s, timeout_s, &h)
            }
            TaskStep::HoldHand {
                hand_in_device_m,
                duration_s,
            } => self
                .task
                .hold_hand(hand_in_device_m, duration_s, t, &h, dt_s),
            TaskStep::Lean {
                lean_forward_rad,
                duration_s,
            } => {
                self.task.lean(lean_forward_rad, duration_s, t, &h, dt_s);
                false
            }
            TaskStep::Pause { duration_s } => {
                self.task.pause(duration_s, t, &h, dt_s);
                false
            }
        }
    }

    fn translate(&mut self, q: Point3<f64>, view: &Perception<'_>, dt_s: f64) {
        let inner = view
            .device_workspace
            .shrunk(self.task.settings.device_margin_m);
        if self.task.phase == OperatorPhase::Interact {
            // Interacting: keep the follower on the target with small pose-mode corrections.
            self.task.reach_toward(inner.clamp(&q), dt_s);
            return;
        }
        match self.strategy {
            Strategy::Direct => {
                self.task.phase = OperatorPhase::Reach;
                self.task.reach_toward(inner.clamp(&q), dt_s);
            }
            Strategy::Reindex => self.reindex(q, view, dt_s),
            Strategy::Clutch => self.clutch_translate(q, view, dt_s),
        }
    }

    /// The clutch baseline as a trained operator uses it: never interact from an uncomfortable
    /// posture. When the pose-mode goal `q` lies outside the comfort zone (the EW shrunk by
    /// the comfort margin, inside the device), press the clutch and bring the hand to where
    /// the remaining error `e` ends at the rest point (`home − e`, as far as the device allows),
    /// release, and reach; if `e` is larger than one stroke, reach to the device's edge toward
    /// `q`, settle, and clutch again (`returning` marks that stroke).
    fn clutch_translate(&mut self, q: Point3<f64>, view: &Perception<'_>, dt_s: f64) {
        let inner = view
            .device_workspace
            .shrunk(self.task.settings.device_margin_m);
        let margin = self.task.settings.comfort_margin_m;
        let h = view.handle.position_m;
        let speed = view.handle.velocity_m_per_s.norm();
        if self.clutch {
            self.task.phase = OperatorPhase::Recentre;
            let goal = self.recentre_goal;
            self.task.reach_toward(goal, dt_s);
            if (h - goal).norm() < 0.005 && speed < 0.02 {
                self.clutch = false;
                self.returning = true;
                self.task.phase = OperatorPhase::Reach;
            }
            return;
        }
        let placed = &view.device_from_shoulder;
        let comfortable =
            view.ew.query_placed(placed, &q).signed_distance_m < -margin && inner.contains(&q);
        let stroke_goal = inner.clamp(&q);
        self.task.phase = OperatorPhase::Reach;
        if comfortable {
            self.returning = false;
            self.task.reach_toward(stroke_goal, dt_s);
            return;
        }
        if self.returning {
            // One stroke toward the goal before clutching again: to the device's edge, or only
            // until the rest of the error fits one re-centring (`home − e` inside the device),
            // so that the last stroke ends at the rest point.
            self.task.reach_toward(stroke_goal, dt_s);
            let rest_fits = inner.contains(&(self.home_position - (q - h)));
            let settled =
                (h - stroke_goal).norm() < 0.005 && speed < self.task.settings.settle_speed_m_per_s;
            if rest_fits || settled {
                self.returning = false;
            }
            return;
        }
        let error = q - view.handle_then.position_m;
        let goal = inner.clamp(&(self.home_position - error));
        self.recentre_goal = goal;
        self.clutch = true;
        self.task.phase = OperatorPhase::Recentre;
        self.task.reach_toward(goal, dt_s);
    }

    /// The clutch baseline's rotation: the handle's yaw ratchets within the device's range.
    /// When the goal angle lies outside the comfort band, press the clutch, turn the handle to
    /// where the remaining yaw error ends at neutral (within 95 % of the range), release and
    /// turn; a larger error takes further strokes.
    fn clutch_rotate(&mut self, q: Vector3<f64>, view: &Perception<'_>, dt_s: f64) {
        let s = self.task.settings.clone();
        let lo = view.rotation_lower_rad * 0.95;
        let hi = view.rotation_upper_rad * 0.95;
        let clamp = |v: Vector3<f64>| Vector3::from_fn(|i, _| v[i].clamp(lo[i], hi[i]));
        let r = view.handle.rotation_rad;
        let rate = view.handle.rotation_rate_rad_per_s.norm();
        self.task.phase = OperatorPhase::Reach;
        if self.clutch {
            self.task.phase = OperatorPhase::Recentre;
            let goal = self.recentre_rotation;
            self.task.turn_toward(goal, [true; 3], dt_s);
            if (r - goal).amax() < 1f64.to_radians() && rate < 0.05 {
                self.clutch = false;
                self.returning = true;
                self.task.phase = OperatorPhase::Reach;
            }
            return;
        }
        let comfortable = q.iter().all(|a| a.abs() <= s.comfort_rotation_rad);
        if comfortable {
            self.returning = false;
            self.task.turn_toward(q, [true; 3], dt_s);
            return;
        }
        if self.returning {
            let stroke = clamp(q);
            self.task.turn_toward(stroke, [true; 3], dt_s);
            let rest = r - q;
            let rest_fits = (clamp(rest) - rest).amax() < 1e-9;
            if rest_fits || ((r - stroke).amax() < 1f64.to_radians() && rate < 0.05) {
                self.returning = false;
            }
            return;
        }
        let error = q - view.handle_then.rotation_rad;
        self.recentre_rotation = clamp(-error);
        self.clutch = true;
        self.task.phase = OperatorPhase::Recentre;
        let goal = self.recentre_rotation;
        self.task.turn_toward(goal, [true; 3], dt_s);
    }

    /// The proposed controller's translation: interact from inside the EW, reindex by pushing.
    ///
    /// A push holds the hand a fixed depth outside the EW along the wanted follower direction
    /// `d` (the remaining error in the device frame, frozen once it gets small): the push point
    /// is `c + d·depth`, `c` the EW point closest to the handle, so the felt guidance
    /// `k (c − p)` opposes `d` and velocity mode moves the follower along `d`. The push ends once
    /// the pose-mode goal after re-entering the EW at `c`, `c + e`, lies in the comfort zone (the
    /// follower has moved far enough that the rest can be done in pose mode); the hand then
    /// returns to its rest point inside the EW and reaches in pose mode.
    fn reindex(&mut self, q: Point3<f64>, view: &Perception<'_>, dt_s: f64) {
        let s = &self.task.settings;
        let inner = view.device_workspace.shrunk(s.device_margin_m);
        let margin = s.comfort_margin_m;
        let placed = &view.device_from_shoulder;
        let h = view.handle.position_m;
        let error = q - view.handle_then.position_m;
        if self.returning {
            // Back into the EW interior, to the rest point, before judging the error afresh.
            self.task.phase = OperatorPhase::Reach;
            let home = self.home_position;
            self.task.reach_toward(home, dt_s);
            let here = view.ew.query_placed(placed, &h);
            if here.signed_distance_m < -margin / 2.0 || (h - home).norm() < 0.005 {
                self.returning = false;
            }
            return;
        }
        let goal = view.ew.query_placed(placed, &q);
        let must_push = goal.signed_distance_m > -margin / 3.0 || !inner.contains(&q);
        if self.task.phase != OperatorPhase::Push {
            if must_push {
                self.task.phase = OperatorPhase::Push;
                self.push_frozen = false;
                self.push_direction = error
                    .try_normalize(1e-9)
                    .unwrap_or_else(|| goal.outward_normal.into_inner());
            } else {
                self.task.phase = OperatorPhase::Reach;
                self.task.reach_toward(inner.clamp(&q), dt_s);
                return;
            }
        }
        let here = view.ew.query_placed(placed, &h);
        // The EW point nearest the handle: where the hand leaves and re-enters the EW.
        let entry = here.closest_point;
        // Where pose control would have to take the hand after re-entering at `entry`.
        let after = entry + error;
        let after_query = view.ew.query_placed(placed, &after);
        let done =
            !here.inside && after_query.signed_distance_m < -margin && inner.contains(&after);
        let overshot = error.dot(&self.push_direction) < -2.0 * margin;
        if done || overshot {
            self.task.phase = OperatorPhase::Reach;
            self.returning = true;
            let home = self.home_position;
            self.task.reach_toward(home, dt_s);
            return;
        }
        // The push's direction follows the error until the follower comes close to the target,
        // then stays frozen until the push ends: once the follower has passed the target the
        // error points back, and a direction re-read from it (as soon as the error, with its
        // part across `d`, exceeded 2 × margin again, before its part along `d` told the
        // overshoot) turned the push around, the wanted point fell inside the EW and the hand
        // pushed along the outward normal, forward, without end (docs/teleop-sim.md, "The work
        // cell").
        if error.norm() <= 2.0 * margin {
            self.push_frozen = true;
        }
        if !self.push_frozen {
            if let Some(d) = error.try_normalize(1e-9) {
                self.push_direction = d;
            }
        }
        let depth = s.push_force_n / s.guidance_stiffness_n_per_m;
        if here.inside {
            // Still inside the EW: move along the wanted direction until the hand leaves it
            // (the EW point nearest the handle may lie to the side, away from that direction).
            self.task.reach_toward(
                inner.clamp(&(h + self.push_direction * (2.0 * depth))),
                dt_s,
            );
            return;
        }
        let along = entry + self.push_direction * depth;
        let mut target = inner.clamp(&along);
        if view.ew.query_placed(placed, &target).signed_distance_m < depth / 3.0 {
            // The wanted direction leaves the device first: push straight out of the EW.
            target = inner.clamp(&(entry + here.outward_normal.into_inner() * depth));
        }
        self.task.reach_toward(target, dt_s);
    }

    fn rotate(&mut self, q: Vector3<f64>, view: &Perception<'_>, dt_s: f64) {
        let s = self.task.settings.clone();
        if self.task.phase == OperatorPhase::Interact {
            self.task.turn_toward(q, [true; 3], dt_s);
            return;
        }
        let lo = view.rotation_lower_rad;
        let hi = view.rotation_upper_rad;
        let clamp =
            |v: Vector3<f64>| Vector3::from_fn(|i, _| v[i].clamp(lo[i] * 0.95, hi[i] * 0.95));
        match self.strategy {
            Strategy::Direct => {
                self.task.phase = OperatorPhase::Reach;
                self.task.turn_toward(clamp(q), [true; 3], dt_s);
            }
            Strategy::Clutch => self.clutch_rotate(q, view, dt_s),
            Strategy::Reindex => {
                let comfortable = q.iter().all(|a| a.abs() <= s.comfort_rotation_rad);
                let must_push = q.iter().any(|a| a.abs() > s.comfort_rotation_rad * 2.5);
                if self.task.phase == OperatorPhase::Push && comfortable {
                    self.task.phase = OperatorPhase::Reach;
                } else if self.task.phase != OperatorPhase::Push && must_push {
                    self.task.phase = OperatorPhase::Push;
                }
                if self.task.phase == OperatorPhase::Push {
                    for axis in 0..3 {
                        if q[axis].abs() > s.comfort_rotation_rad {
                            let desired = -q[axis].signum() * s.push_torque_n_m;
                            let rate = ((view.felt_torque_n_m[axis] - desired)
                                * s.push_gain_rad_per_n_m_s)
                                .clamp(-s.max_turn_rate_rad_per_s, s.max_turn_rate_rad_per_s);
                            self.task.intent_rotation[axis] += rate * dt_s;
                        } else {
                            self.task
                                .turn_toward(q, [axis == 0, axis == 1, axis == 2], dt_s);
                        }
                    }
                } else {
                    self.task.turn_toward(q, [true; 3], dt_s);
                }
            }
        }
    }
}

/// A fixed-delay line for what the operator sees (allocated once).
#[derive(Debug, Clone)]
pub struct DelayLine<T: Copy> {
    buffer: VecDeque<T>,
    delay_cycles: usize,
}

impl<T: Copy> DelayLine<T> {
    /// A delay of `delay_cycles` cycles, filled with `initial`.
    #[must_use]
    pub fn new(delay_cycles: usize, initial: T) -> Self {
        let mut buffer = VecDeque::with_capacity(delay_cycles + 1);
        for _ in 0..=delay_cycles {
            buffer.push_back(initial);
        }
        Self {
            buffer,
            delay_cycles,
        }
    }

    /// Pushes the newest value and returns the one `delay_cycles` old.
    pub fn push(&mut self, value: T) -> T {
        self.buffer.push_back(value);
        while self.buffer.len() > self.delay_cycles + 1 {
            self.buffer.pop_front();
        }
        self.buffer.front().copied().unwrap_or(value)
    }
}
