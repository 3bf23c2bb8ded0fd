//! The crate's error type.

use std::path::PathBuf;

/// Everything that can go wrong while setting up, running or writing a simulation.
///
/// Messages are lowercase without a trailing period; each names the input, the place and, where
/// one exists, the allowed range.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum SimError {
    /// A setting is out of its allowed range.
    #[error("invalid setting {field} = {value} (allowed {allowed})")]
    InvalidSetting {
        /// The setting, as `struct.field`.
        field: String,
        /// The rejected value.
        value: String,
        /// The allowed range.
        allowed: String,
    },
    /// A scenario file could not be read.
    #[error("cannot read scenario {path}: {cause}")]
    ReadScenario {
        /// The scenario file.
        path: PathBuf,
        /// The underlying I/O error.
        cause: std::io::Error,
    },
    /// A scenario file is not valid TOML for the schema.
    #[error("cannot parse scenario {path} at line {line}, column {column}: {message}")]
    ParseScenario {
        /// The scenario file (`<string>` when parsed from memory).
        path: PathBuf,
        /// One-based line of the error (0 when unknown).
        line: usize,
        /// One-based column of the error (0 when unknown).
        column: usize,
        /// What the parser said.
        message: String,
    },
    /// A scenario field parsed but is out of range.
    #[error("invalid scenario {path}, field {field} = {value} (allowed {allowed})")]
    ScenarioField {
        /// The scenario file (`<string>` when parsed from memory).
        path: PathBuf,
        /// The field, as a TOML path (`steps[2].dwell_s`).
        field: String,
        /// The rejected value.
        value: String,
        /// The allowed range.
        allowed: String,
    },
    /// The ergonomic workspace could not be built, read or queried.
    #[error("ergonomic workspace: {message}")]
    Workspace {
        /// What went wrong.
        message: String,
    },
    /// A scenario's `[controller.settings]` names a setting that does not exist, gives it the
    /// wrong type, or a value the controller rejects.
    #[error("{message}")]
    Settings {
        /// What is wrong, with the setting's dotted path (`controller.settings.guidance...`).
        message: String,
    },
    /// A controller rejected its settings.
    #[error("controller {controller}: {message}")]
    Controller {
        /// Which controller.
        controller: String,
        /// What went wrong.
        message: String,
    },
    /// The follower robot could not be set up (its model or tracker rejected the settings).
    #[error("follower: {message}")]
    Follower {
        /// What went wrong.
        message: String,
    },
    /// The operator's arm posture could not be scored.
    #[error("operator arm at t = {time_s} s: {message}")]
    Posture {
        /// Simulation time of the failing cycle.
        time_s: f64,
        /// What went wrong.
        message: String,
    },
    /// An output file could not be written.
    #[error("cannot write {path}: {message}")]
    Write {
        /// The output file.
        path: PathBuf,
        /// What went wrong.
        message: String,
    },
    /// A figure could not be drawn or written.
    #[error(transparent)]
    Figure(#[from] figures::FigureError),
    /// An output file could not be written.
    #[error(transparent)]
    Output(#[from] output_set::OutputError),
}

/// Shorthand for an [`SimError::InvalidSetting`].
pub(crate) fn invalid(field: &str, value: impl std::fmt::Display, allowed: &str) -> SimError {
    SimError::InvalidSetting {
        field: field.to_owned(),
        value: value.to_string(),
        allowed: allowed.to_owned(),
    }
}

/// Checks that `value` is finite and inside `[min, max]`.
pub(crate) fn check_range(field: &str, value: f64, min: f64, max: f64) -> Result<(), SimError> {
    if value.is_finite() && value >= min && value <= max {
        Ok(())
    } else {
        Err(invalid(field, value, &format!("[{min}, {max}]")))
    }
}

/// Checks that `value` is finite and strictly positive (and at most `max`).
pub(crate) fn check_positive(field: &str, value: f64, max: f64) -> Result<(), SimError> {
    if value.is_finite() && value > 0.0 && value <= max {
        Ok(())
    } else {
        Err(invalid(field, value, &format!("(0, {max}]")))
    }
}
