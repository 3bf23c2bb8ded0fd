//! The crate's one error type.

/// Why an input could not be scored.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum RulaError {
    /// A number is NaN or infinite.
    #[error("{field} must be a finite number, got {value}")]
    NotFinite {
        /// The input field, as a dotted path (`left.elbow_flexion_deg`).
        field: &'static str,
        /// The value given.
        value: f64,
    },
    /// A number lies outside the physically possible range.
    #[error("{field} = {value} is outside the allowed range [{min}, {max}]")]
    OutOfRange {
        /// The input field, as a dotted path.
        field: &'static str,
        /// The value given.
        value: f64,
        /// Smallest allowed value.
        min: f64,
        /// Largest allowed value.
        max: f64,
    },
    /// A setting's thresholds are not in increasing order.
    #[error("setting {field} = {value} must be greater than {other_field} = {other_value}")]
    Unordered {
        /// The setting that must be larger.
        field: &'static str,
        /// Its value.
        value: f64,
        /// The setting it must exceed.
        other_field: &'static str,
        /// That setting's value.
        other_value: f64,
    },
    /// Two points that must differ coincide (a zero-length limb).
    #[error("{field} has zero length: {first} and {second} coincide")]
    Degenerate {
        /// The limb segment.
        field: &'static str,
        /// Name of the first point.
        first: &'static str,
        /// Name of the second point.
        second: &'static str,
    },
}

/// Checks that `value` is finite and within `[min, max]` (finite bounds).
///
/// One comparison pair on the hot path: NaN fails both comparisons and infinities lie
/// outside any finite range, so only the cold path tells them apart.
#[inline(always)]
pub(crate) fn check(field: &'static str, value: f64, min: f64, max: f64) -> Result<f64, RulaError> {
    if value >= min && value <= max {
        Ok(value)
    } else {
        Err(range_error(field, value, min, max))
    }
}

#[cold]
#[inline(never)]
fn range_error(field: &'static str, value: f64, min: f64, max: f64) -> RulaError {
    if value.is_finite() {
        RulaError::OutOfRange {
            field,
            value,
            min,
            max,
        }
    } else {
        RulaError::NotFinite { field, value }
    }
}

/// Checks that `value` is finite and strictly greater than `other`.
pub(crate) fn check_order(
    field: &'static str,
    value: f64,
    other_field: &'static str,
    other_value: f64,
) -> Result<(), RulaError> {
    if !value.is_finite() {
        return Err(RulaError::NotFinite { field, value });
    }
    if value <= other_value {
        return Err(RulaError::Unordered {
            field,
            value,
            other_field,
            other_value,
        });
    }
    Ok(())
}
