//! The crate's one error type.

use std::path::PathBuf;

/// Everything that stops a handover plan. A plan is only produced when every target is inside
/// the safety bounds and reachable.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum HandoverError {
    /// The task file could not be read.
    #[error("cannot read task file {path}: {message}")]
    ReadTask {
        /// The file.
        path: PathBuf,
        /// The operating system's message.
        message: String,
    },
    /// The task file is not valid TOML for a task description (the message names line and
    /// column).
    #[error("task file {source_name}: {message}")]
    ParseTask {
        /// The file (or `"<string>"`).
        source_name: String,
        /// The parser's message.
        message: String,
    },
    /// A task file (or string) failed validation: its name, then the reason.
    #[error("{source_name}: {cause}")]
    InTaskFile {
        /// The file (or `"<string>"`).
        source_name: String,
        /// What validation said ([`HandoverError::InvalidTask`]).
        cause: Box<HandoverError>,
    },
    /// A task field is out of its allowed range.
    #[error("task field {field} is {value}, allowed {allowed}")]
    InvalidTask {
        /// The field, e.g. `targets[2].dwell_s`.
        field: String,
        /// The value found.
        value: String,
        /// The allowed range, in words.
        allowed: String,
    },
    /// The worker's `h` or `d` is not a finite number.
    #[error("worker {field} is {value} m, allowed a finite number")]
    InvalidWorker {
        /// `"h"` or `"d"`.
        field: &'static str,
        /// The value given.
        value: f64,
    },
    /// The MVNX recording could not give an optimal frame.
    #[error("recording {path}: {cause}")]
    Mvnx {
        /// The recording.
        path: PathBuf,
        /// What went wrong.
        cause: mvnx::MvnxError,
    },
    /// `d` lies outside its safety range and the task says to reject it.
    #[error(
        "d = {d_m:.4} m lies outside the safety range [{min_m}, {max_m}] m (safety.d_outside = \"reject\")"
    )]
    DOutsideSafetyRange {
        /// The worker's `d`.
        d_m: f64,
        /// Lower bound.
        min_m: f64,
        /// Upper bound.
        max_m: f64,
    },
    /// A board target's x would come closer to the worker than the safety lock allows and the
    /// task says to reject it.
    #[error(
        "target {target}: x = {x_m:.4} m is beyond the safety lock x_max_m = {max_m} m (safety.x_beyond = \"reject\")"
    )]
    BeyondSafetyLock {
        /// The target's name.
        target: String,
        /// Its x before the lock.
        x_m: f64,
        /// The lock.
        max_m: f64,
    },
    /// A target lies outside the workspace box of the task's safety section.
    #[error(
        "target {target}: {axis} = {value_m:.4} m lies outside the safety workspace [{min_m}, {max_m}] m"
    )]
    OutsideWorkspace {
        /// The target's name.
        target: String,
        /// `"x"`, `"y"` or `"z"`.
        axis: &'static str,
        /// The target's coordinate.
        value_m: f64,
        /// Lower bound of the box.
        min_m: f64,
        /// Upper bound of the box.
        max_m: f64,
    },
    /// Inverse kinematics found no joint positions for a target.
    #[error("target {target} is unreachable: {cause}")]
    Unreachable {
        /// The target's name.
        target: String,
        /// The IK outcome, with its residual.
        cause: kinematics::KinematicsError,
    },
    /// The robot model or the IK settings are unusable.
    #[error("robot model: {0}")]
    Kinematics(kinematics::KinematicsError),
}

// By hand: `#[from]` would also return the error from `source()`, and its message is already
// in this one's (docs/ARCHITECTURE.md, "Errors").
impl From<kinematics::KinematicsError> for HandoverError {
    fn from(error: kinematics::KinematicsError) -> Self {
        Self::Kinematics(error)
    }
}
