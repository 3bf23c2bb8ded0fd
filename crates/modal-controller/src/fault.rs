//! Why a cycle held the follower and zeroed the wrench.

/// Why a cycle held the follower and zeroed the wrench.
#[derive(Debug, Clone, Copy, PartialEq)]
#[non_exhaustive]
pub enum Fault {
    /// No leader sample has been received yet.
    NoSample,
    /// The last fresh sample is older than `watchdog.stale_after_s` (controller time).
    Stale {
        /// Time since the last fresh sample, seconds.
        age_s: f64,
    },
    /// After a fault, the controller holds until a sample with a later timestamp than any
    /// before arrives; this cycle had none (a repeat, or no sample).
    AwaitingFreshSample,
    /// The sample's timestamp is earlier than the previous one.
    TimestampBackwards {
        /// The previous timestamp, seconds.
        previous_s: f64,
        /// The timestamp received, seconds.
        received_s: f64,
    },
    /// The sample has a NaN or infinite component.
    NonFiniteSample,
    /// The sample's rotation quaternion is not of unit norm (beyond 1e-6).
    NonUnitRotation {
        /// The quaternion's norm.
        norm: f64,
    },
    /// The EW placement (`device_from_shoulder`) is not finite, or the EW query failed.
    NonFiniteWorkspace,
    /// `dt_s` is NaN, infinite, not positive, or longer than `watchdog.stale_after_s`.
    InvalidTimeStep {
        /// The time step given, seconds.
        dt_s: f64,
    },
    /// The computed reference was not finite (should not happen; kept as a last guard).
    NonFiniteOutput,
}

impl Fault {
    /// The fault's one short name in logs, topics and files (`no_sample`, `stale`, ...); its
    /// [`std::fmt::Display`] says the same in words, with the values.
    #[must_use]
    pub fn name(&self) -> &'static str {
        match self {
            Self::NoSample => "no_sample",
            Self::Stale { .. } => "stale",
            Self::AwaitingFreshSample => "awaiting_fresh_sample",
            Self::TimestampBackwards { .. } => "timestamp_backwards",
            Self::NonFiniteSample => "non_finite_sample",
            Self::NonUnitRotation { .. } => "non_unit_rotation",
            Self::NonFiniteWorkspace => "non_finite_workspace",
            Self::InvalidTimeStep { .. } => "invalid_time_step",
            Self::NonFiniteOutput => "non_finite_output",
        }
    }
}

impl std::fmt::Display for Fault {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Self::NoSample => f.write_str("no leader sample received yet"),
            Self::Stale { age_s } => {
                write!(f, "no fresh leader sample for {:.1} ms", age_s * 1e3)
            }
            Self::AwaitingFreshSample => {
                f.write_str("waiting for a leader sample newer than any before")
            }
            Self::TimestampBackwards {
                previous_s,
                received_s,
            } => write!(
                f,
                "leader timestamp went backwards ({received_s} s after {previous_s} s)"
            ),
            Self::NonFiniteSample => f.write_str("leader sample not finite"),
            Self::NonUnitRotation { norm } => {
                write!(f, "leader rotation quaternion has norm {norm}")
            }
            Self::NonFiniteWorkspace => f.write_str("EW placement not finite or EW query failed"),
            Self::InvalidTimeStep { dt_s } => write!(f, "invalid time step {dt_s} s"),
            Self::NonFiniteOutput => f.write_str("controller output not finite"),
        }
    }
}
