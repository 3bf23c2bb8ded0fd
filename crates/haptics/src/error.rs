//! The crate's single error type.

/// A setting of the guidance renderer is outside its allowed range.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum HapticsError {
    /// A numeric setting is NaN, infinite or out of range.
    #[error("setting `{field}` is {value}, allowed {allowed}")]
    InvalidSetting {
        /// The settings field, as written in the struct (`stiffness_n_per_m`, `passivity.max_damping_n_s_per_m`, ...).
        field: &'static str,
        /// The value given.
        value: f64,
        /// The allowed range in words.
        allowed: &'static str,
    },
}

/// Checks that `value` is finite and `>= 0`.
pub(crate) fn non_negative(field: &'static str, value: f64) -> Result<(), HapticsError> {
    if value.is_finite() && value >= 0.0 {
        Ok(())
    } else {
        Err(HapticsError::InvalidSetting {
            field,
            value,
            allowed: "a finite number >= 0",
        })
    }
}

/// Checks that `value` is finite and `> 0`.
pub(crate) fn positive(field: &'static str, value: f64) -> Result<(), HapticsError> {
    if value.is_finite() && value > 0.0 {
        Ok(())
    } else {
        Err(HapticsError::InvalidSetting {
            field,
            value,
            allowed: "a finite number > 0",
        })
    }
}
