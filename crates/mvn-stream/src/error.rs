//! The one error type of the crate.

/// What went wrong with a datagram, a sample or a setting.
///
/// Datagram errors name the field (as the specification calls it), the value found and what is
/// allowed; the receiver counts them and drops the datagram ([`crate::StreamStats`]).
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum StreamError {
    /// The datagram is shorter than what its header or item count says it carries.
    #[error("truncated datagram: {field} needs {needed} bytes, {available} available")]
    Truncated {
        /// What was being read.
        field: &'static str,
        /// Bytes needed from that point on.
        needed: usize,
        /// Bytes left in the datagram.
        available: usize,
    },
    /// A field holds a value outside its allowed range.
    #[error("invalid {field}: {value} (allowed: {allowed})")]
    InvalidField {
        /// The field, as the specification names it (with the item number where there is one).
        field: String,
        /// The value found, as text.
        value: String,
        /// The allowed range or set.
        allowed: String,
    },
    /// A sample could not be turned into a frame (a segment or joint missing, a mismatch
    /// between the pose's and the joint angles' layout).
    #[error("incomplete sample {sample_counter} of character {character_id}: {what}")]
    IncompleteSample {
        /// The character.
        character_id: u8,
        /// The sample counter.
        sample_counter: u32,
        /// What is missing.
        what: String,
    },
    /// A setting is outside its allowed range.
    #[error("invalid setting {field} = {value} (allowed: {allowed})")]
    InvalidSetting {
        /// The setting's name.
        field: &'static str,
        /// The value given, as text.
        value: String,
        /// The allowed range.
        allowed: &'static str,
    },
    /// The MVNX side (a header without the segments or joints the stream needs, scoring).
    #[error(transparent)]
    Mvnx(#[from] mvnx::MvnxError),
}

impl StreamError {
    pub(crate) fn invalid(
        field: impl Into<String>,
        value: impl std::fmt::Display,
        allowed: impl Into<String>,
    ) -> Self {
        Self::InvalidField {
            field: field.into(),
            value: value.to_string(),
            allowed: allowed.into(),
        }
    }
}
