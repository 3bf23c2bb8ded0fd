//! The crate's single error type.

/// A controller could not be built or reset.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum ControllerError {
    /// A numeric setting is NaN, infinite or out of range.
    #[error("setting `{field}` is {value}, allowed {allowed}")]
    InvalidSetting {
        /// The settings field (`velocity_scale_m_per_s_per_n`, `limits.max_linear_velocity_m_per_s`, ...).
        field: &'static str,
        /// The value given.
        value: f64,
        /// The allowed range in words.
        allowed: &'static str,
    },
    /// A guidance (haptics) setting is out of range.
    #[error("guidance settings: {0}")]
    Guidance(haptics::HapticsError),
    /// A setting that a running controller cannot take (it would change the meaning of its
    /// state); build a new controller instead.
    #[error(
        "setting `{field}` cannot change while the controller runs: build a new controller with it"
    )]
    NotChangeableWhileRunning {
        /// The settings field.
        field: &'static str,
    },
    /// A controller name that is none of [`crate::ControllerKind::name`]'s.
    #[error(
        "controller `{name}` is unknown, allowed proposed, proposed-thesis, conventional or clutch"
    )]
    UnknownKind {
        /// The name given.
        name: String,
    },
    /// The follower reference given to `new` or `reset` has a NaN or infinite component.
    #[error("follower reference is not finite: {what}")]
    NonFiniteReference {
        /// Which part (`translation` or `rotation`).
        what: &'static str,
    },
}

/// Checks that `value` is finite and `> 0`.
pub(crate) fn positive(field: &'static str, value: f64) -> Result<(), ControllerError> {
    if value.is_finite() && value > 0.0 {
        Ok(())
    } else {
        Err(ControllerError::InvalidSetting {
            field,
            value,
            allowed: "a finite number > 0",
        })
    }
}

/// Checks that `value` is finite and `>= 0`.
pub(crate) fn non_negative(field: &'static str, value: f64) -> Result<(), ControllerError> {
    if value.is_finite() && value >= 0.0 {
        Ok(())
    } else {
        Err(ControllerError::InvalidSetting {
            field,
            value,
            allowed: "a finite number >= 0",
        })
    }
}

/// Checks an optional limit: absent, or finite and `> 0`.
pub(crate) fn optional_positive(
    field: &'static str,
    value: Option<f64>,
) -> Result<(), ControllerError> {
    value.map_or(Ok(()), |v| positive(field, v))
}

// By hand: `#[from]` would also return the error from `source()`, and its message is already
// in this one's (docs/ARCHITECTURE.md, "Errors").
impl From<haptics::HapticsError> for ControllerError {
    fn from(error: haptics::HapticsError) -> Self {
        Self::Guidance(error)
    }
}
