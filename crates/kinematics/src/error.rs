//! The crate's one error type.

use std::path::PathBuf;

/// Everything that can go wrong in this crate: bad URDF content, bad inputs and targets the
/// robot cannot reach.
///
/// Input problems name the element or field and the allowed range; numerical outcomes that are
/// not failures (an active limit, a damped step) are reported as data in the step results instead.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum KinematicsError {
    /// The URDF file could not be read.
    #[error("cannot read urdf file {path}: {message}")]
    ReadUrdf {
        /// The file.
        path: PathBuf,
        /// The operating system's message.
        message: String,
    },
    /// The URDF text is not valid URDF XML.
    #[error("cannot parse urdf: {message}")]
    ParseUrdf {
        /// The parser's message.
        message: String,
    },
    /// Two links share a name.
    #[error("urdf link {link} is declared twice")]
    DuplicateLink {
        /// The link's name.
        link: String,
    },
    /// A joint refers to a link that the file does not declare.
    #[error("urdf joint {joint}: its {role} link {link} is not declared")]
    MissingLink {
        /// The joint's name.
        joint: String,
        /// `"parent"` or `"child"`.
        role: &'static str,
        /// The undeclared link.
        link: String,
    },
    /// The requested base or tip link is not in the file.
    #[error("urdf link {link} (the chain's {role} link) is not declared")]
    UnknownLink {
        /// `"base"` or `"tip"`.
        role: &'static str,
        /// The requested link.
        link: String,
    },
    /// The joints form a loop: a link with two parent joints, or a cycle.
    #[error(
        "urdf joints close a loop at link {link} (joints {joints:?}): only trees are supported"
    )]
    ClosedLoop {
        /// The link where the loop closes.
        link: String,
        /// The joints involved.
        joints: Vec<String>,
    },
    /// The tip link is not below the base link.
    #[error("urdf link {tip} is not below link {base}: no serial chain joins them")]
    NoPath {
        /// The requested base link.
        base: String,
        /// The requested tip link.
        tip: String,
    },
    /// A joint on the chain has a type or feature a serial chain cannot hold.
    #[error(
        "urdf joint {joint}: {reason} (allowed on a chain: revolute, continuous, prismatic, fixed)"
    )]
    UnsupportedJoint {
        /// The joint's name.
        joint: String,
        /// What is unsupported, e.g. `"type floating"`.
        reason: String,
    },
    /// A movable joint's axis has zero length or is not finite.
    #[error("urdf joint {joint}: axis {axis:?} is not a finite non-zero vector")]
    InvalidAxis {
        /// The joint's name.
        joint: String,
        /// The axis as written.
        axis: [f64; 3],
    },
    /// A joint limit is out of its allowed range.
    #[error("joint {joint}: limit {field} is {value}, allowed {allowed}")]
    InvalidLimit {
        /// The joint's name.
        joint: String,
        /// The limit field (`lower`, `upper`, `velocity`, `acceleration`, `effort`).
        field: &'static str,
        /// The value found.
        value: f64,
        /// The allowed range, in words.
        allowed: String,
    },
    /// A vector has the wrong number of entries for the chain.
    #[error("{what} has {actual} values, the chain has {expected} joints")]
    DimensionMismatch {
        /// The input, e.g. `"joint positions"`.
        what: &'static str,
        /// The chain's number of movable joints.
        expected: usize,
        /// The number given.
        actual: usize,
    },
    /// An input contains NaN or an infinity.
    #[error("{what} is not finite at index {index} ({value})")]
    NonFinite {
        /// The input, e.g. `"joint positions"` or `"reference pose"`.
        what: &'static str,
        /// The offending entry.
        index: usize,
        /// Its value.
        value: f64,
    },
    /// A joint position is outside the joint's limits.
    #[error("joint {joint}: position {value} outside its limits [{lower}, {upper}]")]
    OutsideLimits {
        /// The joint's name.
        joint: String,
        /// The position given (rad or m).
        value: f64,
        /// The lower limit.
        lower: f64,
        /// The upper limit.
        upper: f64,
    },
    /// A settings field is out of its allowed range.
    #[error("setting {field} is {value}, allowed {allowed}")]
    InvalidSetting {
        /// The field's name.
        field: &'static str,
        /// The value given.
        value: f64,
        /// The allowed range, in words.
        allowed: &'static str,
    },
    /// A joint lacks a limit that the operation needs (e.g. velocity for differential IK).
    #[error(
        "joint {joint}: no {field} limit, which {operation} needs (set it in the urdf or the chain)"
    )]
    MissingLimit {
        /// The joint's name.
        joint: String,
        /// The missing limit.
        field: &'static str,
        /// The operation that needs it.
        operation: &'static str,
    },
    /// The time step is not positive, not finite, or longer than the allowed maximum (stale data).
    #[error("time step {dt_s} s outside (0, {max_dt_s}] s")]
    InvalidTimeStep {
        /// The step given.
        dt_s: f64,
        /// The longest step allowed.
        max_dt_s: f64,
    },
    /// The QP solver did not return a solution.
    #[error("the qp solver stopped with status {status}")]
    Solver {
        /// The solver's status, in words.
        status: String,
    },
    /// Positional IK found no joint positions within the tolerances, and no joint is at a limit:
    /// the target is out of reach (or the solver is stuck in a local minimum).
    #[error(
        "target unreachable: best residual {position_residual_m:.3e} m and {rotation_residual_rad:.3e} rad after {iterations} iterations from {seeds} seeds"
    )]
    Unreachable {
        /// Position error of the best solution found (m).
        position_residual_m: f64,
        /// Rotation error of the best solution found (rad).
        rotation_residual_rad: f64,
        /// Iterations spent over all seeds.
        iterations: usize,
        /// Seeds tried.
        seeds: usize,
        /// The best joint positions found (within limits).
        best_positions: Vec<f64>,
    },
    /// Positional IK found no joint positions within the tolerances, and the best solution presses
    /// against joint limits: the target needs positions beyond them.
    #[error(
        "target needs joints beyond their limits ({joints_at_limits:?}): best residual {position_residual_m:.3e} m and {rotation_residual_rad:.3e} rad after {iterations} iterations from {seeds} seeds"
    )]
    BeyondJointLimits {
        /// The joints at a limit in the best solution.
        joints_at_limits: Vec<String>,
        /// Position error of the best solution found (m).
        position_residual_m: f64,
        /// Rotation error of the best solution found (rad).
        rotation_residual_rad: f64,
        /// Iterations spent over all seeds.
        iterations: usize,
        /// Seeds tried.
        seeds: usize,
        /// The best joint positions found (within limits).
        best_positions: Vec<f64>,
    },
}
