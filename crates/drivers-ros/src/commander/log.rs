//! What the commander logs: the modes line and the loop's state changes, once each.

use modal_controller::Mode;
use nalgebra::Isometry3;
use teleop_runtime::{Arming, CycleReport, LoopFault};

use super::pose_fields;

/// What the modes line says of a cycle: the translation and rotation modes and the fault's
/// name. Equal keys make equal lines, so a loop compares keys each cycle (no allocation) and
/// formats the line only when the key changes.
pub type ModesKey = (Mode, Mode, Option<&'static str>);

/// The [`ModesKey`] of a cycle.
#[must_use]
pub fn modes_key(report: &CycleReport) -> ModesKey {
    (
        report.translation_mode,
        report.rotation_mode,
        report.fault.as_ref().map(LoopFault::name),
    )
}

/// The modes line, published when it changes: `translation=<mode> rotation=<mode>`, followed
/// by ` fault=<name>` while the loop holds (`fault=stale`, `fault=safety_box`,
/// `fault=follower_not_measured`, ...).
#[must_use]
pub fn modes_line(report: &CycleReport) -> String {
    let (translation, rotation, fault) = modes_key(report);
    let mut line = format!("translation={translation} rotation={rotation}");
    if let Some(fault) = fault {
        line.push_str(" fault=");
        line.push_str(fault);
    }
    line
}

/// How loud a log line is.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum LogLevel {
    /// Progress and recoveries.
    Info,
    /// Holding, refusals.
    Warn,
}

/// A state change of the loop, to be logged once.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum CommanderEvent {
    /// The follower's measured pose arrived: the reference starts there (`armed`: and the
    /// loop armed in the same cycle).
    Started {
        /// The measured pose, the reference's start.
        at: Isometry3<f64>,
        /// How the loop armed in the same cycle, if it did.
        armed: Option<ArmedBy>,
        /// How the loop arms ([`CommanderParams::arming`](super::CommanderParams::arming)), for the
        /// line while it has not.
        arming: Arming,
    },
    /// The loop armed: the controller runs.
    Armed(ArmedBy),
    /// The loop holds (zero wrench; the reference held, or nothing sent before the follower
    /// was measured) for this reason.
    Holding(LoopFault),
    /// The fault logged before has not recurred for
    /// [`teleop_runtime::FAULT_CLEARED_AFTER_S`].
    Cleared(LoopFault),
}

/// What armed the loop.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ArmedBy {
    /// The handle was inside the EW ([`Arming::WhenInsideEw`]).
    HandleInsideEw,
    /// The arming step on `~arm` ([`CommanderCore::arm`](super::CommanderCore::arm)).
    Request,
}

impl std::fmt::Display for ArmedBy {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            Self::HandleInsideEw => "the handle is inside the EW",
            Self::Request => "the arming step on ~arm",
        })
    }
}

impl CommanderEvent {
    /// The level to log it at.
    #[must_use]
    pub fn level(&self) -> LogLevel {
        match self {
            Self::Holding(_) => LogLevel::Warn,
            _ => LogLevel::Info,
        }
    }
}

impl std::fmt::Display for CommanderEvent {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Self::Started { at, armed, arming } => {
                let (xyz, q) = pose_fields(at);
                write!(
                    f,
                    "commander: follower measured at {xyz:?} m (quaternion xyzw {q:?}): the reference starts there; "
                )?;
                match (armed, arming) {
                    (Some(by), _) => write!(f, "armed at once: {by}, control running"),
                    (None, Arming::WhenInsideEw) => f.write_str(
                        "zero wrench until the handle is inside the EW (or the arming step on ~arm)",
                    ),
                    (None, Arming::Explicit) => {
                        f.write_str("zero wrench until the arming step on ~arm (~arming: explicit)")
                    }
                }
            }
            Self::Armed(by) => write!(f, "commander: armed: {by}, control running"),
            Self::Holding(LoopFault::FollowerNotMeasured) => f.write_str(
                "commander: waiting for the follower's measured pose on follower/flange_pose: \
                 nothing sent to the follower, zero wrench",
            ),
            Self::Holding(LoopFault::Controller(fault)) => write!(
                f,
                "watchdog: {fault}: holding the follower reference and zeroing the leader wrench"
            ),
            Self::Holding(fault) => write!(f, "commander: {fault} (zero wrench)"),
            Self::Cleared(LoopFault::Controller(_)) => {
                f.write_str("watchdog: fresh leader samples again: re-anchored, control resumed")
            }
            Self::Cleared(fault) => write!(f, "commander: {} cleared", fault.name()),
        }
    }
}
