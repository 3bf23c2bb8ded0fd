//! From the worker's optimal point to robot targets, their IK solutions and a plan.

use std::path::Path;

use kinematics::{Chain, KinematicsError, PositionIk, PositionIkSettings};
use mvnx::pass::{NoRows, PassSettings};
use mvnx::{OptimalFrame, OptimalSettings};
use nalgebra::{Isometry3, Quaternion, Translation3, UnitQuaternion};
use serde::Serialize;

use crate::HandoverError;
use crate::task::{Advance, BoundPolicy, DEFAULT_EVENT, TaskDescription};

/// The worker's ergonomically optimal hand point, as the thesis measures it.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct WorkerPoint {
    /// Vertical distance between the dominant hand and the same side's toe (m).
    pub h_m: f64,
    /// Forward distance between the dominant hand and the pelvis (m), before any safety bound.
    pub d_m: f64,
}

/// The optimal point of a practice recording: the mvnx crate's recording pass (`pass`: REBA
/// scoring, the time window, the idle filter, the optimal-frame rule, hand and axis; its `d`
/// bounds are replaced by the task's) finds the optimal frame, the same one `mvnx optimal`
/// prints for the same settings, and this returns it with its `(h, d)`. `d` is returned
/// unclamped: the task's safety policy applies it in [`targets`]. When the frame's `h` is no
/// measurement (its legs were not tracked: `frame.h_measured` is false) and the task gives the
/// worker's `worker_to_robot.hand_height_m`, that is `h`; otherwise `h` is the frame's.
///
/// # Errors
/// [`HandoverError::Mvnx`] when the recording cannot be read or keeps no scorable frame (the
/// cause says why: none in the window, all skipped, all idle).
pub fn optimal_worker_point(
    recording: &Path,
    pass: &PassSettings,
    task: &TaskDescription,
) -> Result<(OptimalFrame, WorkerPoint), HandoverError> {
    let settings = PassSettings {
        optimal: OptimalSettings {
            d_min_m: task.safety.d_range_m[0],
            d_max_m: task.safety.d_range_m[1],
            ..pass.optimal
        },
        ..pass.clone()
    };
    let in_recording = |cause| HandoverError::Mvnx {
        path: recording.to_owned(),
        cause,
    };
    let frame = mvnx::pass::run_file(recording, &settings, &mut NoRows)
        .and_then(|report| report.optimal_frame())
        .map_err(in_recording)?;
    let point = crate::follow::worker_point_of(&frame, task);
    Ok((frame, point))
}

/// Whether a target moves with the worker's point or is fixed in the robot base frame.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum TargetKind {
    /// Placed relative to the worker's point.
    Board,
    /// Fixed in the robot base frame.
    Fixed,
}

/// One robot target: the pose of the robot's hand in its base frame.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Target {
    /// The target's name.
    pub name: String,
    /// Board or fixed.
    pub kind: TargetKind,
    /// Position in the robot base frame (m).
    pub position_m: [f64; 3],
    /// Orientation, unit quaternion (x, y, z, w).
    pub orientation_xyzw: [f64; 4],
    /// Whether the safety lock `x_max_m` moved this target (clamp policy).
    pub x_locked: bool,
    /// Dwell time when advancing on a timer (s).
    pub dwell_s: f64,
    /// Event that ends the stay when advancing on events.
    pub event: String,
}

impl Target {
    /// The target as `base_from_hand`.
    #[must_use]
    pub fn base_from_hand(&self) -> Isometry3<f64> {
        let [x, y, z, w] = self.orientation_xyzw;
        let [px, py, pz] = self.position_m;
        Isometry3::from_parts(
            Translation3::new(px, py, pz),
            UnitQuaternion::new_unchecked(Quaternion::new(w, x, y, z)),
        )
    }
}

/// The targets of a task for one worker, with the intermediate quantities of the conversion.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct TargetSet {
    /// The worker's point as given.
    pub worker: WorkerPoint,
    /// `d` after the safety range (m).
    pub d_used_m: f64,
    /// Whether the safety range clamped `d`.
    pub d_clamped: bool,
    /// `z_center = h − base_height_above_floor_m` (m).
    pub z_center_m: f64,
    /// `x = pelvis_distance_from_base_m − d_used` before the safety lock (m).
    pub x_unlocked_m: f64,
    /// The targets, in plan order.
    pub targets: Vec<Target>,
}

/// Converts the worker's point into the task's targets (spec `cobot-handover.md`, step 5).
///
/// # Errors
/// [`HandoverError::InvalidWorker`] for non-finite input, [`HandoverError::DOutsideSafetyRange`]
/// and [`HandoverError::BeyondSafetyLock`] under the `reject` policy,
/// [`HandoverError::OutsideWorkspace`] for a target outside the safety workspace.
pub fn targets(task: &TaskDescription, worker: WorkerPoint) -> Result<TargetSet, HandoverError> {
    for (field, value) in [("h", worker.h_m), ("d", worker.d_m)] {
        if !value.is_finite() {
            return Err(HandoverError::InvalidWorker { field, value });
        }
    }
    let safety = &task.safety;
    let [d_min, d_max] = safety.d_range_m;
    let d_used_m = worker.d_m.clamp(d_min, d_max);
    let d_clamped = d_used_m != worker.d_m;
    if d_clamped && safety.d_outside == BoundPolicy::Reject {
        return Err(HandoverError::DOutsideSafetyRange {
            d_m: worker.d_m,
            min_m: d_min,
            max_m: d_max,
        });
    }
    let frame = &task.worker_to_robot;
    let z_center_m = worker.h_m - frame.base_height_above_floor_m;
    let x_unlocked_m = frame.pelvis_distance_from_base_m - d_used_m;
    let mut targets = Vec::with_capacity(task.targets.len());
    for spec in &task.targets {
        let (kind, position_m, x_locked) = match (spec.z_offset_m, spec.position_m) {
            (Some(z_offset), _) => {
                let x_locked = x_unlocked_m > safety.x_max_m;
                if x_locked && safety.x_beyond == BoundPolicy::Reject {
                    return Err(HandoverError::BeyondSafetyLock {
                        target: spec.name.clone(),
                        x_m: x_unlocked_m,
                        max_m: safety.x_max_m,
                    });
                }
                let position = [
                    x_unlocked_m.min(safety.x_max_m),
                    frame.lateral_offset_m + spec.y_m.unwrap_or(0.0),
                    z_center_m + z_offset,
                ];
                (TargetKind::Board, position, x_locked)
            }
            (None, Some(position)) => (TargetKind::Fixed, position, false),
            // Excluded by TaskDescription::validate.
            (None, None) => {
                return Err(HandoverError::InvalidTask {
                    field: format!("targets.{}", spec.name),
                    value: "neither z_offset_m nor position_m".to_owned(),
                    allowed: "exactly one of them".to_owned(),
                });
            }
        };
        for (axis, value_m, [min_m, max_m]) in [
            ("x", position_m[0], safety.workspace_x_m),
            ("y", position_m[1], safety.workspace_y_m),
            ("z", position_m[2], safety.workspace_z_m),
        ] {
            if !(min_m..=max_m).contains(&value_m) {
                return Err(HandoverError::OutsideWorkspace {
                    target: spec.name.clone(),
                    axis,
                    value_m,
                    min_m,
                    max_m,
                });
            }
        }
        targets.push(Target {
            name: spec.name.clone(),
            kind,
            position_m,
            orientation_xyzw: spec.orientation_xyzw,
            x_locked,
            dwell_s: spec.dwell_s,
            event: spec
                .event
                .clone()
                .unwrap_or_else(|| DEFAULT_EVENT.to_owned()),
        });
    }
    Ok(TargetSet {
        worker,
        d_used_m,
        d_clamped,
        z_center_m,
        x_unlocked_m,
        targets,
    })
}

/// The IK outcome for one target.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct TargetSolution {
    /// The target's name.
    pub target: String,
    /// Whether IK found joint positions within the tolerances and the joint limits.
    pub reachable: bool,
    /// The joint positions (rad): the solution, or for an unreachable target the best found.
    pub joint_positions_rad: Vec<f64>,
    /// Position error of those positions (m).
    pub position_error_m: f64,
    /// Rotation error of those positions (rad).
    pub rotation_error_rad: f64,
    /// Smallest distance of any joint to one of its limits (rad).
    pub min_limit_margin_rad: f64,
    /// Why the target is unreachable (`None` when reachable).
    pub reason: Option<String>,
    #[serde(skip)]
    error: Option<KinematicsError>,
}

/// Solves IK for every target on a robot and builds plans.
#[derive(Debug)]
pub struct HandoverPlanner {
    task: TaskDescription,
    ik: PositionIk,
}

impl HandoverPlanner {
    /// A planner for `task` on `chain` (the Sawyer: [`HandoverPlanner::sawyer`]). The task is
    /// validated ([`TaskDescription::validate`]) whether or not it came from a file, so a task
    /// built in code is held to the same ranges (`plan.cycles` within 1..=[`MAX_CYCLES`]
    /// among them).
    ///
    /// # Errors
    /// [`HandoverError::InvalidTask`] for a field out of range or when the seed or posture
    /// does not fit the chain, [`HandoverError::Kinematics`] when the IK cannot be set up.
    ///
    /// [`MAX_CYCLES`]: crate::MAX_CYCLES
    pub fn new(chain: Chain, task: TaskDescription) -> Result<Self, HandoverError> {
        task.validate()?;
        if task.ik.seed_rad.len() != chain.dof() {
            return Err(HandoverError::InvalidTask {
                field: "ik.seed_rad".to_owned(),
                value: format!("{} values", task.ik.seed_rad.len()),
                allowed: format!(
                    "{} values, one per joint of {}",
                    chain.dof(),
                    chain.robot_name()
                ),
            });
        }
        chain
            .check_within_limits(&task.ik.seed_rad, 0.0)
            .map_err(|e| HandoverError::InvalidTask {
                field: "ik.seed_rad".to_owned(),
                value: format!("{:?}", task.ik.seed_rad),
                allowed: format!("positions within the joint limits ({e})"),
            })?;
        let mut settings = PositionIkSettings {
            position_tolerance_m: task.ik.position_tolerance_m,
            rotation_tolerance_rad: task.ik.rotation_tolerance_rad,
            restarts: task.ik.restarts,
            ..PositionIkSettings::default()
        };
        settings.task.posture = Some(
            task.ik
                .posture_rad
                .clone()
                .unwrap_or_else(|| task.ik.seed_rad.clone()),
        );
        let ik = PositionIk::new(chain, settings)?;
        Ok(Self { task, ik })
    }

    /// A planner on the shipped Sawyer model (`base` → `right_hand`).
    ///
    /// # Errors
    /// As [`HandoverPlanner::new`].
    pub fn sawyer(task: TaskDescription) -> Result<Self, HandoverError> {
        Self::new(kinematics::robots::sawyer()?, task)
    }

    /// The task.
    #[must_use]
    pub fn task(&self) -> &TaskDescription {
        &self.task
    }

    /// The robot chain.
    #[must_use]
    pub fn chain(&self) -> &Chain {
        self.ik.chain()
    }

    /// IK for every target, in order: the first from the task's seed, each next one from the
    /// previous solution (so consecutive targets get nearby joint positions). Unreachable targets
    /// are reported, not skipped.
    ///
    /// # Errors
    /// [`HandoverError::Kinematics`] only for solver failures; unreachability is data.
    pub fn solve(&mut self, targets: &TargetSet) -> Result<Vec<TargetSolution>, HandoverError> {
        let mut seed = self.task.ik.seed_rad.clone();
        let mut solutions = Vec::with_capacity(targets.targets.len());
        for target in &targets.targets {
            let pose = target.base_from_hand();
            let solution = match self.ik.solve(&pose, &seed) {
                Ok(solution) => {
                    let q = solution.positions.as_slice().to_vec();
                    seed.clone_from(&q);
                    self.solution(target, q, None)
                }
                Err(
                    e @ (KinematicsError::Unreachable { .. }
                    | KinematicsError::BeyondJointLimits { .. }),
                ) => {
                    let best = match &e {
                        KinematicsError::Unreachable { best_positions, .. }
                        | KinematicsError::BeyondJointLimits { best_positions, .. } => {
                            best_positions.clone()
                        }
                        _ => seed.clone(),
                    };
                    self.solution(target, best, Some(e))
                }
                Err(e) => return Err(e.into()),
            };
            solutions.push(solution);
        }
        Ok(solutions)
    }

    fn solution(
        &self,
        target: &Target,
        positions: Vec<f64>,
        error: Option<KinematicsError>,
    ) -> TargetSolution {
        let chain = self.ik.chain();
        let reached = chain
            .tip_pose(&positions)
            .unwrap_or_else(|_| Isometry3::identity());
        let pose_error = kinematics::PoseError::between(&reached, &target.base_from_hand());
        let min_limit_margin_rad = chain
            .joints()
            .iter()
            .zip(&positions)
            .map(|(j, q)| (q - j.limits.lower).min(j.limits.upper - q))
            .fold(f64::INFINITY, f64::min);
        TargetSolution {
            target: target.name.clone(),
            reachable: error.is_none(),
            joint_positions_rad: positions,
            position_error_m: pose_error.position_m(),
            rotation_error_rad: pose_error.rotation_rad(),
            min_limit_margin_rad,
            reason: error.as_ref().map(ToString::to_string),
            error,
        }
    }

    /// The plan through the targets: `cycles` passes, each target's move followed by its dwell
    /// (timer) or its event.
    ///
    /// # Errors
    /// [`HandoverError::Unreachable`] for the first unreachable target: no plan is made.
    pub fn plan(
        &self,
        targets: &TargetSet,
        solutions: &[TargetSolution],
    ) -> Result<Plan, HandoverError> {
        if let Some(bad) = solutions.iter().find(|s| !s.reachable) {
            return Err(HandoverError::Unreachable {
                target: bad.target.clone(),
                cause: bad.error.clone().unwrap_or(KinematicsError::Solver {
                    status: "unreachable".to_owned(),
                }),
            });
        }
        let chain = self.ik.chain();
        let spec = &self.task.plan;
        let mut steps = Vec::new();
        let mut from = self.task.ik.seed_rad.clone();
        let (mut moving, mut dwelling) = (0.0, 0.0);
        for cycle in 1..=spec.cycles {
            for (target, solution) in targets.targets.iter().zip(solutions) {
                let duration = min_move_duration_s(
                    chain,
                    &from,
                    &solution.joint_positions_rad,
                    spec.max_joint_speed_ratio,
                    spec.max_joint_accel_ratio,
                );
                moving += duration;
                let then = match spec.advance {
                    Advance::Timer => {
                        dwelling += target.dwell_s;
                        StepEnd::Dwell {
                            seconds: target.dwell_s,
                        }
                    }
                    Advance::Event => StepEnd::Event {
                        name: target.event.clone(),
                    },
                };
                steps.push(PlanStep {
                    cycle,
                    target: target.name.clone(),
                    joint_positions_rad: solution.joint_positions_rad.clone(),
                    max_joint_speed_ratio: spec.max_joint_speed_ratio,
                    max_joint_accel_ratio: spec.max_joint_accel_ratio,
                    min_move_duration_s: duration,
                    then,
                });
                from.clone_from(&solution.joint_positions_rad);
            }
        }
        Ok(Plan {
            task: self.task.name.clone(),
            robot: chain.robot_name().to_owned(),
            joint_names: chain.joints().iter().map(|j| j.name.clone()).collect(),
            start_rad: self.task.ik.seed_rad.clone(),
            advance: spec.advance,
            cycles: spec.cycles,
            steps,
            min_moving_time_s: moving,
            dwell_time_s: dwelling,
        })
    }
}

/// Shortest time for a joint-space move at the given fractions of the joint limits: per joint a
/// trapezoidal (or triangular) profile where the acceleration limit is known, the velocity limit
/// alone otherwise; the slowest joint sets the time.
fn min_move_duration_s(chain: &Chain, from: &[f64], to: &[f64], speed: f64, accel: f64) -> f64 {
    chain
        .joints()
        .iter()
        .zip(from.iter().zip(to))
        .map(|(joint, (a, b))| {
            let distance = (b - a).abs();
            let v = joint.limits.velocity * speed;
            let acc = joint.limits.acceleration * accel;
            if distance == 0.0 || v <= 0.0 {
                0.0
            } else if !acc.is_finite() {
                distance / v
            } else if distance >= v * v / acc {
                distance / v + v / acc
            } else {
                2.0 * (distance / acc).sqrt()
            }
        })
        .fold(0.0, f64::max)
}

/// How a plan step ends.
#[derive(Debug, Clone, PartialEq, Serialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum StepEnd {
    /// Stay for a fixed time.
    Dwell {
        /// Seconds at the target.
        seconds: f64,
    },
    /// Stay until the named event arrives.
    Event {
        /// The event's name.
        name: String,
    },
}

/// One move of the plan and what ends the stay at its target.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct PlanStep {
    /// Pass through the targets, from 1.
    pub cycle: u32,
    /// The target's name.
    pub target: String,
    /// Joint positions to move to (rad).
    pub joint_positions_rad: Vec<f64>,
    /// Fraction of the maximum joint speeds for the move.
    pub max_joint_speed_ratio: f64,
    /// Fraction of the maximum joint accelerations for the move.
    pub max_joint_accel_ratio: f64,
    /// Lower bound of the move's duration (s) at those fractions (velocity limits only where
    /// the robot model has no acceleration limits, as the Sawyer's URDF).
    pub min_move_duration_s: f64,
    /// What ends the stay.
    pub then: StepEnd,
}

/// A handover plan.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Plan {
    /// The task's name.
    pub task: String,
    /// The robot model's name.
    pub robot: String,
    /// Joint names, in the order of every joint vector.
    pub joint_names: Vec<String>,
    /// Where the first move starts (the IK seed, rad).
    pub start_rad: Vec<f64>,
    /// Timer or event.
    pub advance: Advance,
    /// Passes through the targets.
    pub cycles: u32,
    /// The moves, in order.
    pub steps: Vec<PlanStep>,
    /// Sum of the moves' minimum durations (s).
    pub min_moving_time_s: f64,
    /// Sum of the dwell times (s; 0 when advancing on events).
    pub dwell_time_s: f64,
}
