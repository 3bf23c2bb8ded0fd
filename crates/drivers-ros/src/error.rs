//! The crate's single error type.

use std::path::PathBuf;

/// Why a node could not be configured or started.
///
/// Every message names the input (parameter, file, line, field) and the allowed range, so that
/// a node that refuses to start says why in one line.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum Error {
    /// A required parameter is not set.
    #[error("parameter `{name}` is required: {hint}")]
    MissingParameter {
        /// The parameter's name (private parameters with their `~`).
        name: String,
        /// What to set it to.
        hint: &'static str,
    },
    /// A parameter has the wrong type or is out of range.
    #[error("parameter `{name}` is {value}, allowed {allowed}")]
    InvalidParameter {
        /// The parameter's name (private parameters with their `~`).
        name: String,
        /// The value found, as text.
        value: String,
        /// The allowed values in words.
        allowed: String,
    },
    /// The EW file could not be read or failed validation.
    #[error("ew file {}: {cause}", path.display())]
    EwFile {
        /// The file named by `~ew_file`.
        path: PathBuf,
        /// What ew-query reported.
        cause: ew_query::EwError,
    },
    /// The controller rejected its settings.
    #[error("controller settings: {0}")]
    Controller(modal_controller::ControllerError),
    /// teleop-runtime refused the loop's settings (a combination of parameters).
    #[error("loop settings: {0}")]
    Runtime(teleop_runtime::RuntimeError),
    /// A recorded leader log could not be read.
    #[error("leader log {}: line {line}: {reason}", path.display())]
    LeaderLog {
        /// The log file.
        path: PathBuf,
        /// One-based line (0 for the file as a whole).
        line: usize,
        /// What is wrong with it.
        reason: String,
    },
    /// The follower's kinematic model could not be built.
    #[error("follower kinematics: {reason}")]
    Kinematics {
        /// What the kinematics crate reported.
        reason: String,
    },
}

impl Error {
    /// An [`Error::InvalidParameter`].
    pub(crate) fn invalid(
        name: &str,
        value: impl std::fmt::Display,
        allowed: impl Into<String>,
    ) -> Self {
        Self::InvalidParameter {
            name: name.to_owned(),
            value: value.to_string(),
            allowed: allowed.into(),
        }
    }
}

// By hand: `#[from]` would also return the error from `source()`, and its message is already
// in this one's (docs/ARCHITECTURE.md, "Errors").
impl From<modal_controller::ControllerError> for Error {
    fn from(error: modal_controller::ControllerError) -> Self {
        Self::Controller(error)
    }
}

impl From<teleop_runtime::RuntimeError> for Error {
    fn from(error: teleop_runtime::RuntimeError) -> Self {
        Self::Runtime(error)
    }
}
