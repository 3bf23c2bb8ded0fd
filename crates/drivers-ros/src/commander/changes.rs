//! Run-time parameter changes: which parameters the poller watches and what a change becomes.

use nalgebra::Isometry3;
use teleop_runtime::ParameterChange;

use crate::params::{self, ParamSource};

use super::CommanderParams;
use super::parameters::MOVED_TO_SETTINGS;

/// A run-time change the loop can take at a cycle boundary.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum RuntimeChange {
    /// A change of the loop's settings.
    Loop(ParameterChange),
    /// A new `device_from_shoulder` (`~shoulder_in_device_*`).
    Shoulder(Isometry3<f64>),
}

/// What to do with parameters that changed on the parameter server.
#[derive(Debug, Clone, PartialEq)]
pub enum PlannedChange {
    /// Apply `change` at the next cycle boundary; `parameters` names what changed.
    Apply {
        /// The changed parameters, `~a, ~b`.
        parameters: String,
        /// The change (boxed: the controller's settings are large, a refusal is not).
        change: Box<RuntimeChange>,
    },
    /// Refused now: the parameter and why.
    Refuse {
        /// The parameter(s).
        parameters: String,
        /// Why.
        reason: String,
    },
}

/// Whether a parameter can change while the commander runs, and in which group.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Group {
    /// Only at start-up.
    Restart,
    Controller,
    SafetyBox,
    Orientation,
    Stale,
    Rotational,
    Shoulder,
}

/// Every parameter the commander reads, with its group: what the run-time poller watches.
const WATCHED: [(&str, Group); 24] = [
    ("~ew_file", Group::Restart),
    ("~ew_acceleration", Group::Restart),
    ("~rate_hz", Group::Restart),
    ("~sync", Group::Restart),
    ("~controller", Group::Restart),
    ("~leader_frame", Group::Restart),
    ("~follower_frame", Group::Restart),
    ("~stamp_source", Group::Restart),
    ("~quaternion_tolerance", Group::Restart),
    ("~arming", Group::Restart),
    ("~diagnostics_rate_hz", Group::Restart),
    ("~spin_us", Group::Restart),
    ("~initial_reference_xyz", Group::Restart),
    ("~initial_reference_rpy_deg", Group::Restart),
    ("~stale_after_s", Group::Restart),
    ("~settings", Group::Controller),
    ("~safety_box_min_xyz", Group::SafetyBox),
    ("~safety_box_max_xyz", Group::SafetyBox),
    ("~max_orientation_deg", Group::Orientation),
    ("~stale_intervals", Group::Stale),
    ("~min_stale_after_s", Group::Stale),
    ("~max_stale_after_s", Group::Stale),
    ("~rotational_half_width_deg", Group::Rotational),
    ("~shoulder_in_device_xyz", Group::Shoulder),
];

/// A snapshot of every watched parameter's raw value (unset: `None`), for [`plan_changes`].
/// Parameters that cannot be read count as unset.
#[must_use]
pub fn snapshot(p: &dyn ParamSource) -> Vec<Option<params::ParamValue>> {
    WATCHED
        .iter()
        .map(|(name, _)| *name)
        .chain(MOVED_TO_SETTINGS.iter().map(|(name, _)| *name))
        .chain(std::iter::once("~shoulder_in_device_rpy_deg"))
        .map(|name| p.get(name).ok().flatten())
        .collect()
}

/// Compares two [`snapshot`]s of the parameter server and says what to do with each change:
/// parameters that only count at start-up are refused (restart the node), a set of values that does
/// not parse is refused with the parser's message, the others become [`RuntimeChange`]s (one per
/// group that changed), which the loop may still refuse
/// ([`CommanderCore::apply`](super::CommanderCore::apply)). `now` is where the new values are read.
#[must_use]
pub fn plan_changes(
    before: &[Option<params::ParamValue>],
    after: &[Option<params::ParamValue>],
    now: &dyn ParamSource,
) -> Vec<PlannedChange> {
    let mut changed: Vec<(&str, Group)> = WATCHED
        .iter()
        .zip(before.iter().zip(after))
        .filter(|(_, (b, a))| b != a)
        .map(|(w, _)| *w)
        .collect();
    if before.last() != after.last() {
        changed.push(("~shoulder_in_device_rpy_deg", Group::Shoulder));
    }
    let mut plan = Vec::new();
    // A parameter of an earlier release set at run time: refused with where it went.
    for ((name, field), (b, a)) in MOVED_TO_SETTINGS
        .iter()
        .zip(before.iter().zip(after).skip(WATCHED.len()))
    {
        if b != a {
            plan.push(PlannedChange::Refuse {
                parameters: (*name).to_owned(),
                reason: format!("no longer read: moved to ~settings/{field}"),
            });
        }
    }
    if changed.is_empty() {
        return plan;
    }
    let names = |group: Option<Group>| {
        changed
            .iter()
            .filter(|(_, g)| group.is_none_or(|want| *g == want))
            .map(|(n, _)| *n)
            .collect::<Vec<_>>()
            .join(", ")
    };
    let restart = names(Some(Group::Restart));
    if !restart.is_empty() {
        plan.push(PlannedChange::Refuse {
            parameters: restart,
            reason:
                "read only at start-up: restart the node to change it (the running value stays)"
                    .into(),
        });
    }
    if changed.iter().all(|(_, g)| *g == Group::Restart) {
        return plan;
    }
    let parsed = match CommanderParams::from_source(now) {
        Ok(p) => p,
        Err(e) => {
            let all = changed
                .iter()
                .filter(|(_, g)| *g != Group::Restart)
                .map(|(n, _)| *n)
                .collect::<Vec<_>>()
                .join(", ");
            plan.push(PlannedChange::Refuse {
                parameters: all,
                reason: format!("{e} (the running values stay)"),
            });
            return plan;
        }
    };
    for group in [
        Group::Controller,
        Group::SafetyBox,
        Group::Orientation,
        Group::Stale,
        Group::Rotational,
        Group::Shoulder,
    ] {
        let parameters = names(Some(group));
        if parameters.is_empty() {
            continue;
        }
        let change = match group {
            Group::Controller => RuntimeChange::Loop(ParameterChange::Controller(parsed.settings)),
            Group::SafetyBox => RuntimeChange::Loop(ParameterChange::SafetyBox(parsed.safety_box)),
            Group::Orientation => RuntimeChange::Loop(ParameterChange::OrientationLimit(Some(
                parsed.orientation_limit(),
            ))),
            Group::Stale => RuntimeChange::Loop(ParameterChange::Stale(parsed.stale)),
            Group::Rotational => match parsed.rotational() {
                Ok(r) => RuntimeChange::Loop(ParameterChange::RotationalWorkspace(r)),
                Err(e) => {
                    plan.push(PlannedChange::Refuse {
                        parameters,
                        reason: e.to_string(),
                    });
                    continue;
                }
            },
            Group::Shoulder => RuntimeChange::Shoulder(parsed.device_from_shoulder),
            Group::Restart => continue,
        };
        plan.push(PlannedChange::Apply {
            parameters,
            change: Box::new(change),
        });
    }
    plan
}
