//! A handover target that follows the worker: live `(h, d)` in, the task's targets out, with a
//! deadband (hysteresis) and a rate limit so that the robot does not chase every sway, and
//! every commanded target checked against the safety workspace and the Sawyer IK.

use mvnx::OptimalFrame;
use serde::Serialize;

use crate::HandoverError;
use crate::planning::{HandoverPlanner, TargetSet, TargetSolution, WorkerPoint, targets};
use crate::task::{BoundPolicy, TaskDescription};

/// How the target follows.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct FollowSettings {
    /// A new `(h, d)` becomes the goal only when it is farther than this from the current goal
    /// (m, in the `(h, d)` plane), in [0, 0.5]. Default 0.03.
    pub hysteresis_m: f64,
    /// Fastest motion of the commanded worker point, hence of every board target (m/s), in
    /// (0, 1]. Default 0.05.
    pub max_speed_m_per_s: f64,
    /// Input older than this holds the target where it is (s), in (0, 60]. Default 0.5.
    pub stale_after_s: f64,
}

impl Default for FollowSettings {
    fn default() -> Self {
        Self {
            hysteresis_m: 0.03,
            max_speed_m_per_s: 0.05,
            stale_after_s: 0.5,
        }
    }
}

impl FollowSettings {
    /// Checks every field's range.
    ///
    /// # Errors
    /// [`HandoverError::InvalidTask`] naming the field (`follow.<name>`).
    pub fn validate(&self) -> Result<(), HandoverError> {
        for (field, value, ok, allowed) in [
            (
                "follow.hysteresis_m",
                self.hysteresis_m,
                (0.0..=0.5).contains(&self.hysteresis_m),
                "[0, 0.5] m",
            ),
            (
                "follow.max_speed_m_per_s",
                self.max_speed_m_per_s,
                self.max_speed_m_per_s > 0.0 && self.max_speed_m_per_s <= 1.0,
                "(0, 1] m/s",
            ),
            (
                "follow.stale_after_s",
                self.stale_after_s,
                self.stale_after_s > 0.0 && self.stale_after_s <= 60.0,
                "(0, 60] s",
            ),
        ] {
            if !ok {
                return Err(HandoverError::InvalidTask {
                    field: field.to_owned(),
                    value: value.to_string(),
                    allowed: allowed.to_owned(),
                });
            }
        }
        Ok(())
    }
}

/// What the follower did at one update.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum FollowState {
    /// No valid input yet: no target.
    Waiting,
    /// The commanded point moved toward the goal.
    Moving,
    /// The commanded point is the goal.
    Settled,
    /// The target stays where it was (stale or invalid input, a target outside the safety
    /// workspace or out of reach): `reason` says which.
    Holding,
}

/// One update's output (one JSON line of `handover follow`).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct FollowUpdate {
    /// The caller's time (s).
    pub time_s: f64,
    /// What happened.
    pub state: FollowState,
    /// Why it holds, when it does.
    pub reason: Option<String>,
    /// The input of this update, `d` clamped to the task's range (`None`: none given).
    pub input: Option<WorkerPoint>,
    /// The goal after the hysteresis.
    pub goal: Option<WorkerPoint>,
    /// The commanded point (rate limited toward the goal).
    pub commanded: Option<WorkerPoint>,
    /// Whether the rate limit shortened this update's step.
    pub rate_limited: bool,
    /// How far the commanded point moved in this update (m).
    pub step_m: f64,
    /// The commanded targets.
    pub targets: Option<TargetSet>,
    /// Their IK solutions on the robot (all reachable: an unreachable set is never commanded).
    pub solutions: Vec<TargetSolution>,
}

/// The live `(h, d)` of an optimal frame, as [`crate::optimal_worker_point`] takes it from a
/// recording: `h` from the task's `hand_height_m` when the frame's legs were not tracked.
#[must_use]
pub fn worker_point_of(frame: &OptimalFrame, task: &TaskDescription) -> WorkerPoint {
    let h_m = match task.worker_to_robot.hand_height_m {
        Some(h) if !frame.h_measured => h,
        _ => frame.h_m,
    };
    WorkerPoint {
        h_m,
        d_m: frame.d_unclamped_m,
    }
}

/// Follows the worker's live point with the task's targets.
#[derive(Debug)]
pub struct TargetFollower {
    planner: HandoverPlanner,
    settings: FollowSettings,
    goal: Option<WorkerPoint>,
    commanded: Option<(WorkerPoint, TargetSet, Vec<TargetSolution>)>,
    last_input_s: Option<f64>,
    last_time_s: Option<f64>,
}

fn distance(a: WorkerPoint, b: WorkerPoint) -> f64 {
    (a.h_m - b.h_m).hypot(a.d_m - b.d_m)
}

impl TargetFollower {
    /// A follower for the planner's task.
    ///
    /// # Errors
    /// [`FollowSettings::validate`]'s.
    pub fn new(planner: HandoverPlanner, settings: FollowSettings) -> Result<Self, HandoverError> {
        settings.validate()?;
        Ok(Self {
            planner,
            settings,
            goal: None,
            commanded: None,
            last_input_s: None,
            last_time_s: None,
        })
    }

    /// The settings.
    #[must_use]
    pub fn settings(&self) -> &FollowSettings {
        &self.settings
    }

    /// The commanded targets, if any.
    #[must_use]
    pub fn commanded(&self) -> Option<&TargetSet> {
        self.commanded.as_ref().map(|(_, t, _)| t)
    }

    /// One update at `time_s` with the worker's latest point (`None` when there is none).
    ///
    /// The first valid point places the targets directly (the robot's plan starts there); each
    /// later one moves the commanded point toward the goal by at most `max_speed_m_per_s` times
    /// the time since the previous update. A non-finite point, a `d` the task rejects, input
    /// older than `stale_after_s`, a time that runs backwards, a target outside the safety
    /// workspace or one the IK cannot reach: the targets stay where they were.
    ///
    /// # Errors
    /// [`HandoverError::Kinematics`] for a solver failure (unreachability is a hold, not an
    /// error).
    pub fn update(
        &mut self,
        time_s: f64,
        input: Option<WorkerPoint>,
    ) -> Result<FollowUpdate, HandoverError> {
        let mut out = FollowUpdate {
            time_s,
            state: FollowState::Holding,
            reason: None,
            input: None,
            goal: self.goal,
            commanded: self.commanded.as_ref().map(|c| c.0),
            rate_limited: false,
            step_m: 0.0,
            targets: self.commanded.as_ref().map(|c| c.1.clone()),
            solutions: self
                .commanded
                .as_ref()
                .map_or_else(Vec::new, |c| c.2.clone()),
        };
        let hold = |mut out: FollowUpdate, reason: String| {
            out.state = if out.commanded.is_some() {
                FollowState::Holding
            } else {
                FollowState::Waiting
            };
            out.reason = Some(reason);
            Ok(out)
        };
        if !time_s.is_finite() || self.last_time_s.is_some_and(|t| time_s < t) {
            return hold(
                out,
                format!(
                    "time {time_s} s is not finite or runs backwards (last {:?} s)",
                    self.last_time_s
                ),
            );
        }
        let dt = self.last_time_s.map_or(0.0, |t| time_s - t);
        self.last_time_s = Some(time_s);
        let task = self.planner.task();
        let [d_min, d_max] = task.safety.d_range_m;
        let mut input_reason = None;
        match input {
            Some(p) if p.h_m.is_finite() && p.d_m.is_finite() => {
                let d = p.d_m.clamp(d_min, d_max);
                if d != p.d_m && task.safety.d_outside == BoundPolicy::Reject {
                    input_reason = Some(format!(
                        "d = {} m is outside the safety range [{d_min}, {d_max}] m (reject)",
                        p.d_m
                    ));
                } else {
                    let p = WorkerPoint { h_m: p.h_m, d_m: d };
                    out.input = Some(p);
                    self.last_input_s = Some(time_s);
                    if self
                        .goal
                        .is_none_or(|g| distance(g, p) > self.settings.hysteresis_m)
                    {
                        self.goal = Some(p);
                    }
                }
            }
            Some(p) => {
                input_reason = Some(format!("input h = {}, d = {} is not finite", p.h_m, p.d_m));
            }
            None => {}
        }
        out.goal = self.goal;
        let Some(last_input) = self.last_input_s else {
            return hold(
                out,
                input_reason.unwrap_or_else(|| "no worker point yet".to_owned()),
            );
        };
        if time_s - last_input > self.settings.stale_after_s {
            return hold(
                out,
                format!(
                    "the worker point is {:.3} s old (stale after {} s)",
                    time_s - last_input,
                    self.settings.stale_after_s
                ),
            );
        }
        let Some(goal) = self.goal else {
            return hold(out, "no goal".to_owned());
        };
        let candidate = match self.commanded.as_ref().map(|c| c.0) {
            None => goal,
            Some(c) => {
                let gap = distance(c, goal);
                let max_step = self.settings.max_speed_m_per_s * dt;
                if gap <= max_step {
                    goal
                } else {
                    out.rate_limited = true;
                    let s = max_step / gap;
                    WorkerPoint {
                        h_m: c.h_m + s * (goal.h_m - c.h_m),
                        d_m: c.d_m + s * (goal.d_m - c.d_m),
                    }
                }
            }
        };
        let previous = self.commanded.as_ref().map(|c| c.0);
        if previous != Some(candidate) {
            let set = match targets(self.planner.task(), candidate) {
                Ok(set) => set,
                Err(e) => return hold(out, format!("not moved: {e}")),
            };
            let solutions = self.planner.solve(&set)?;
            if let Some(bad) = solutions.iter().find(|s| !s.reachable) {
                return hold(
                    out,
                    format!(
                        "not moved: target {} is unreachable ({})",
                        bad.target,
                        bad.reason.as_deref().unwrap_or("IK")
                    ),
                );
            }
            out.step_m = previous.map_or(0.0, |p| distance(p, candidate));
            out.targets = Some(set.clone());
            out.solutions.clone_from(&solutions);
            self.commanded = Some((candidate, set, solutions));
        }
        out.commanded = Some(candidate);
        out.state = if candidate == goal {
            FollowState::Settled
        } else {
            FollowState::Moving
        };
        out.reason = input_reason;
        Ok(out)
    }
}
