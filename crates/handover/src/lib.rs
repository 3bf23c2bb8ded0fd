#![doc = include_str!("../README.md")]
//!
//! ## API
//!
//! REBA-driven cobot positioning: optimal frame to robot targets, IK and a handover plan.
//!
//! The pipeline of the IMU/cobot thesis (spec `cobot-handover.md`):
//!
//! 1. [`optimal_worker_point`]: score a practice recording (MVNX) with REBA and find the
//!    ergonomically optimal frame with the `mvnx` crate; its dominant-hand point gives `(h, d)`.
//! 2. [`targets`]: the task description ([`TaskDescription`], TOML; the thesis's trial is
//!    [`THESIS_TRIAL_TYPE_3_TOML`]) turns `(h, d)` into robot targets (bottom, center, top,
//!    exchange) with its safety bounds: `z_center = h − 0.92`, `x = min(1.2 − d, 0.85)`, …
//! 3. [`HandoverPlanner::solve`]: IK for every target on the Sawyer, with reachability.
//! 4. [`HandoverPlanner::plan`]: the moves through the targets, each ended by a dwell time or an
//!    event. A target beyond a safety bound or out of reach is an error: no plan is made.
//! 5. [`TargetFollower`]: live `(h, d)` (from `mvn-stream`'s live optimal frame) to targets
//!    that follow the worker, with hysteresis, a rate limit, the safety workspace and the IK
//!    checked at every move.
//!
//! # Examples
//!
//! ```
//! use handover::{HandoverPlanner, TaskDescription, WorkerPoint, targets};
//!
//! let task = TaskDescription::thesis_trial_type_3()?;
//! let worker = WorkerPoint { h_m: 1.05, d_m: 0.6 };
//! let set = targets(&task, worker)?;
//! // z_center = 1.05 − 0.92; the bottom baseplate needs the board 0.475 m higher.
//! assert!((set.targets[0].position_m[2] - (0.13 + 0.475)).abs() < 1e-12);
//! assert!((set.targets[0].position_m[0] - 0.6).abs() < 1e-12); // x = 1.2 − d
//!
//! let mut planner = HandoverPlanner::sawyer(task)?;
//! let solutions = planner.solve(&set)?;
//! assert!(solutions.iter().all(|s| s.reachable));
//! let plan = planner.plan(&set, &solutions)?;
//! assert_eq!(plan.steps.len(), 5 * 4); // five cycles through four targets
//! # Ok::<(), handover::HandoverError>(())
//! ```

mod error;
pub mod follow;
mod planning;
mod task;

pub use error::HandoverError;
pub use follow::{FollowSettings, FollowState, FollowUpdate, TargetFollower, worker_point_of};
pub use mvnx;
pub use planning::{
    HandoverPlanner, Plan, PlanStep, StepEnd, Target, TargetKind, TargetSet, TargetSolution,
    WorkerPoint, optimal_worker_point, targets,
};
pub use task::{
    Advance, BoundPolicy, DEFAULT_EVENT, IkSpec, MAX_CYCLES, PlanSpec, Safety,
    THESIS_TRIAL_TYPE_2_TOML, THESIS_TRIAL_TYPE_3_TOML, TargetSpec, TaskDescription, WorkerToRobot,
};
