//! The crate's single error type.

use modal_controller::ControllerError;

/// A loop could not be built, or a change was refused.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum RuntimeError {
    /// A numeric setting is NaN, infinite or out of range.
    #[error("setting `{field}` is {value}, allowed {allowed}")]
    InvalidSetting {
        /// The settings field (`rate_hz`, `stale.max_stale_after_s`, ...).
        field: &'static str,
        /// The value given.
        value: f64,
        /// The allowed range in words.
        allowed: &'static str,
    },
    /// The controller rejected its settings or its start.
    #[error("controller: {cause}")]
    Controller {
        /// modal-controller's error.
        cause: ControllerError,
    },
    /// A partial settings table names a key the settings do not have ([`crate::overlay`]).
    #[error("unknown setting {path}; allowed there: {known}")]
    UnknownSetting {
        /// The key's dotted path (`controller.settings.guidance.stifness_n_per_m`).
        path: String,
        /// The keys allowed at that level, comma-separated.
        known: String,
    },
    /// A partial settings table gives a value of the wrong type or shape.
    #[error("setting {path}: {message}")]
    BadSetting {
        /// The value's dotted path.
        path: String,
        /// What was expected and found.
        message: String,
    },
    /// A change of parameters at run time was refused; nothing changed.
    #[error("change of `{parameter}` refused: {reason}")]
    ChangeRefused {
        /// The parameter (`controller`, `safety_box`, ...).
        parameter: &'static str,
        /// Why, in words.
        reason: String,
    },
}

// By hand: `#[from]` would also return the error from `source()`, and its message is already
// in this one's (docs/ARCHITECTURE.md, "Errors").
impl From<ControllerError> for RuntimeError {
    fn from(cause: ControllerError) -> Self {
        Self::Controller { cause }
    }
}

pub(crate) fn invalid(field: &'static str, value: f64, allowed: &'static str) -> RuntimeError {
    RuntimeError::InvalidSetting {
        field,
        value,
        allowed,
    }
}
