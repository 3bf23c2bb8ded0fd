//! The commander's ROS-free core: parameters, the leader input gate, teleop-runtime's
//! [`TeleopLoop`] (the controller with its EW under the safety supervisor) behind in-memory
//! ports, the log lines, the run-time parameter changes and the output conversions.
//!
//! The ROS adapter (`ros::commander`, feature `ros`) only moves messages in and out: the
//! subscriber callbacks feed [`LeaderInput`] and the follower's measured flange pose, the loop
//! thread calls [`CommanderCore::step`] at the rate of [`CommanderParams::rate_hz`] and
//! publishes what it returns; a poller reads the parameter server once a second and hands
//! [`plan_changes`]'s result to the loop, which applies it at a cycle boundary
//! ([`CommanderCore::apply`]) or refuses it with the reason.

use std::path::PathBuf;

use ew_query::{Acceleration, ErgonomicWorkspace, EwFile, RotationalWorkspace};
pub use modal_controller::ControllerKind;
use modal_controller::{LeaderSample, Mode, MultimodalSettings};
use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};

use teleop_runtime::startup::{StartupProgress, build_workspace};
use teleop_runtime::{
    Arming, BodyTracker, CycleReport, FollowerReference, FollowerRobot, FollowerState,
    LeaderDevice, LoopFault, LoopSettings, MonotonicClock, OrientationLimit, ParameterChange,
    Phase, Ports, SafetyBox, StaleSettings, TeleopLoop,
};

use crate::Error;
use crate::gate::{PoseGate, PoseGateSettings, PoseInput, Rejection, Stamp, StampSource};
use crate::params::{self, ParamSource};

/// When the loop steps the controller.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SyncMode {
    /// On a fixed timer at `rate_hz`; each step takes the newest sample; `dt` is the nominal
    /// period. The default. Latency from a leader message to its reference is up to one period
    /// plus transport.
    Timer,
    /// On each fresh leader sample (the loop locks onto the leader's phase), and on the timer
    /// when no sample came for 1.5 periods after the last one (then every period), so the
    /// watchdog still runs; `dt` is the time between the samples' stamps, at most the current
    /// stale limit (the nominal period on timer steps; [`TeleopLoop::step_with_dt`]). Latency
    /// is the transport alone.
    Leader,
}

/// Everything the commander reads from the parameter server (private `~` parameters).
#[derive(Debug, Clone, PartialEq)]
pub struct CommanderParams {
    /// `~ew_file`: the EW file (ew-query's format). Required: without it the node refuses to
    /// start.
    pub ew_file: PathBuf,
    /// `~ew_acceleration`: `surface_grid` (default; exact candidate lists near the surface, the
    /// fastest queries there, seconds to build at start-up) or `bvh` (milliseconds to build).
    /// Both give the same answers bit for bit.
    pub ew_acceleration: Acceleration,
    /// `~rate_hz`: control rate. Default 1000 Hz; allowed 1 to 10000.
    pub rate_hz: f64,
    /// `~sync`: `timer` (default) or `leader`, see [`SyncMode`].
    pub sync: SyncMode,
    /// `~controller`: `proposed` (default), `proposed-thesis` (Fig. 4 as published),
    /// `conventional` or `clutch` ([`ControllerKind`]'s names).
    pub controller: ControllerKind,
    /// `~leader_frame`: the only accepted `frame_id` of leader poses. Default `"leader_base"`.
    pub leader_frame: String,
    /// `~follower_frame`: the `frame_id` of the published reference. Default `"iiwa_link_0"`.
    pub follower_frame: String,
    /// `~stamp_source`: `header` (default) or `receive`, see [`StampSource`].
    pub stamp_source: StampSource,
    /// `~quaternion_tolerance`: accepted deviation of a leader quaternion's norm from 1.
    /// Default 1e-3; allowed 0 to 0.1.
    pub quaternion_tolerance: f64,
    /// `~settings`: the controller's settings, [`ControllerKind`]'s base with this table merged
    /// over it (teleop-runtime's `overlay`): any field of [`MultimodalSettings`] under its own
    /// name, nested as it is, e.g. `~settings/velocity_scale_m_per_s_per_n`,
    /// `~settings/guidance/max_force_n`, `~settings/limits/max_linear_velocity_m_per_s`,
    /// `~settings/boundary/hysteresis/{band_m, band_rad}`, `~settings/rotation_law`
    /// (`so3` / `thesis_euler`). A key that is not a field is refused with the keys allowed
    /// there. The follower limits cannot be switched off from ROS (a real robot keeps them);
    /// the watchdog's stale limit is the loop's (`~stale_intervals` and friends).
    pub settings: MultimodalSettings,
    /// `~rotational_half_width_deg`: the rotational EW box, `±` this on each axis. Default 15°
    /// (the thesis); allowed 0.1 to 90.
    pub rotational_half_width_deg: f64,
    /// `~shoulder_in_device_xyz` (m) and `~shoulder_in_device_rpy_deg` (roll about x, pitch
    /// about y, yaw about z, degrees): where the operator's shoulder frame is in the leader
    /// device's frame. Default the identity; set it for your seat and device.
    pub device_from_shoulder: Isometry3<f64>,
    /// `~safety_box_min_xyz` and `~safety_box_max_xyz` (m, in the follower's base frame): the
    /// box the reference never leaves ([`SafetyBox`]). Default the iiwa 14's front work cell,
    /// `[0.2, -0.6, 0.1]` to `[0.9, 0.6, 1.1]`, around its start flange (0.673, 0, 0.576).
    pub safety_box: SafetyBox,
    /// `~max_orientation_deg`: the reference's largest rotation from the follower's measured
    /// start orientation, degrees ([`OrientationLimit`]). Default 60; allowed 0.1 to 180.
    pub max_orientation_deg: f64,
    /// `~stale_intervals`, `~min_stale_after_s`, `~max_stale_after_s`: the watchdog's stale
    /// limit is `stale_intervals` × the leader's measured sample interval, within
    /// `[min_stale_after_s, max_stale_after_s]` ([`StaleSettings`]; defaults 2.5, 0.02 s,
    /// 0.3 s). A leader too slow for the ceiling (below 8.3 Hz by default) is reported.
    pub stale: StaleSettings,
    /// `~arming`: `when_inside_ew` (default: the loop arms once the handle is inside the EW, or
    /// on a message on `~arm`) or `explicit` (only on a `std_msgs/Empty` on `~arm`: an
    /// operator's button or a GUI), see [`Arming`].
    pub arming: Arming,
    /// `~diagnostics_rate_hz`: rate of the `diagnostics` topic. Default 10 Hz; allowed 0.1 to 100.
    pub diagnostics_rate_hz: f64,
    /// `~spin_us`: the last part of each period the loop busy-waits instead of sleeping, µs.
    /// Default 100 µs (sleep alone overshoots by up to ~100 µs on Linux); allowed 0 to the period.
    pub spin_us: f64,
}

impl CommanderParams {
    /// Reads and validates every parameter.
    ///
    /// # Errors
    ///
    /// [`Error::MissingParameter`] for `~ew_file`, [`Error::InvalidParameter`] naming the first
    /// parameter with a wrong type or out of range.
    pub fn from_source(p: &dyn ParamSource) -> Result<Self, Error> {
        let ew_file = PathBuf::from(params::required_string(
            p,
            "~ew_file",
            "the path of the operator's EW file (ew-builder's output)",
        )?);
        let ew_acceleration = match params::choice(p, "~ew_acceleration", &["surface_grid", "bvh"])?
        {
            "bvh" => Acceleration::Bvh,
            _ => Acceleration::BvhAndSurfaceGrid,
        };
        let rate_hz = params::f64_in(p, "~rate_hz", 1000.0, 1.0, 10_000.0)?;
        let sync = match params::choice(p, "~sync", &["timer", "leader"])? {
            "leader" => SyncMode::Leader,
            _ => SyncMode::Timer,
        };
        const KINDS: [&str; 4] = [
            ControllerKind::Proposed.name(),
            ControllerKind::ProposedThesis.name(),
            ControllerKind::Conventional.name(),
            ControllerKind::Clutch.name(),
        ];
        let controller = ControllerKind::from_name(params::choice(p, "~controller", &KINDS)?)?;
        let arming = match params::choice(p, "~arming", &["when_inside_ew", "explicit"])? {
            "explicit" => Arming::Explicit,
            _ => Arming::WhenInsideEw,
        };
        let stamp_source = match params::choice(p, "~stamp_source", &["header", "receive"])? {
            "receive" => StampSource::Receive,
            _ => StampSource::Header,
        };
        for (removed, why) in REMOVED {
            if p.get(removed)?.is_some() {
                return Err(Error::invalid(removed, "set", format!("unset ({why})")));
            }
        }
        for (moved, field) in MOVED_TO_SETTINGS {
            if p.get(moved)?.is_some() {
                return Err(Error::invalid(
                    moved,
                    "set",
                    format!("unset (moved to ~settings/{field})"),
                ));
            }
        }
        let settings = settings_from(p, controller.default_settings())?;
        let period_us = 1e6 / rate_hz;
        let safety_box = SafetyBox::new(
            params::f64_array(p, "~safety_box_min_xyz", [0.2, -0.6, 0.1])?.into(),
            params::f64_array(p, "~safety_box_max_xyz", [0.9, 0.6, 1.1])?.into(),
        );
        safety_box.validate().map_err(|e| {
            Error::invalid(
                "~safety_box_min_xyz / ~safety_box_max_xyz",
                format!(
                    "{:?} / {:?}",
                    safety_box.min_in_base_m, safety_box.max_in_base_m
                ),
                e.to_string(),
            )
        })?;
        let stale = StaleSettings {
            intervals: params::f64_in(p, "~stale_intervals", 2.5, 1.0, 100.0)?,
            min_stale_after_s: params::f64_in(p, "~min_stale_after_s", 0.02, 1e-4, 10.0)?,
            max_stale_after_s: params::f64_in(p, "~max_stale_after_s", 0.3, 1e-4, 10.0)?,
        };
        if stale.max_stale_after_s < stale.min_stale_after_s {
            return Err(Error::invalid(
                "~max_stale_after_s",
                stale.max_stale_after_s,
                "at least ~min_stale_after_s",
            ));
        }
        if stale.min_stale_after_s < 1.0 / rate_hz {
            return Err(Error::invalid(
                "~min_stale_after_s",
                stale.min_stale_after_s,
                "at least one control period (1 / ~rate_hz)",
            ));
        }
        Ok(Self {
            ew_file,
            ew_acceleration,
            rate_hz,
            sync,
            controller,
            leader_frame: params::string(p, "~leader_frame", "leader_base")?,
            follower_frame: params::string(p, "~follower_frame", "iiwa_link_0")?,
            stamp_source,
            quaternion_tolerance: params::f64_in(p, "~quaternion_tolerance", 1e-3, 0.0, 0.1)?,
            settings,
            rotational_half_width_deg: params::f64_in(
                p,
                "~rotational_half_width_deg",
                15.0,
                0.1,
                90.0,
            )?,
            device_from_shoulder: pose_param(p, "~shoulder_in_device", [0.0; 3], [0.0; 3])?,
            safety_box,
            max_orientation_deg: params::f64_in(p, "~max_orientation_deg", 60.0, 0.1, 180.0)?,
            stale,
            arming,
            diagnostics_rate_hz: params::f64_in(p, "~diagnostics_rate_hz", 10.0, 0.1, 100.0)?,
            spin_us: params::f64_in(p, "~spin_us", 100.0_f64.min(period_us), 0.0, period_us)?,
        })
    }

    /// The control period, ns.
    #[must_use]
    pub fn period_ns(&self) -> u64 {
        #[allow(
            clippy::cast_possible_truncation,
            clippy::cast_sign_loss,
            reason = "rate in [1, 1e4] Hz"
        )]
        let ns = (1e9 / self.rate_hz).round() as u64;
        ns
    }

    /// The settings of [`TeleopLoop`] these parameters give.
    ///
    /// # Errors
    ///
    /// [`Error::InvalidParameter`] for `~rotational_half_width_deg` out of ew-query's range,
    /// [`Error::Runtime`] for a combination the loop refuses.
    pub fn loop_settings(&self) -> Result<LoopSettings, Error> {
        let mut s = LoopSettings::new(self.controller);
        s.rate_hz = self.rate_hz;
        s.controller = self.settings;
        s.rotational = self.rotational()?;
        s.device_from_shoulder = self.device_from_shoulder;
        s.safety_box = self.safety_box;
        s.orientation_limit = Some(self.orientation_limit());
        s.stale = self.stale;
        s.arming = self.arming;
        #[allow(
            clippy::cast_possible_truncation,
            clippy::cast_sign_loss,
            reason = "spin within the period"
        )]
        let spin_ns = (self.spin_us * 1e3) as u64;
        s.spin_ns = spin_ns;
        s.validate()?;
        Ok(s)
    }

    /// The rotational EW of `~rotational_half_width_deg`.
    ///
    /// # Errors
    ///
    /// [`Error::InvalidParameter`] when ew-query refuses the width.
    pub fn rotational(&self) -> Result<RotationalWorkspace, Error> {
        RotationalWorkspace::symmetric_deg(self.rotational_half_width_deg).map_err(|e| {
            Error::invalid(
                "~rotational_half_width_deg",
                self.rotational_half_width_deg,
                e.to_string(),
            )
        })
    }

    /// The orientation limit of `~max_orientation_deg` around the measured start orientation.
    #[must_use]
    pub fn orientation_limit(&self) -> OrientationLimit {
        OrientationLimit {
            nominal: None,
            max_angle_rad: self.max_orientation_deg.to_radians(),
        }
    }

    /// The settings of the leader input gate.
    #[must_use]
    pub fn gate_settings(&self) -> PoseGateSettings {
        PoseGateSettings {
            frame_id: self.leader_frame.clone(),
            quaternion_tolerance: self.quaternion_tolerance,
            stamp_source: self.stamp_source,
        }
    }
}

/// Parameters that no longer exist: setting one refuses start-up with the reason.
const REMOVED: [(&str, &str); 3] = [
    (
        "~initial_reference_xyz",
        "removed: the reference starts at the follower's measured flange pose (follower/flange_pose), never at a constant",
    ),
    (
        "~initial_reference_rpy_deg",
        "removed: the reference starts at the follower's measured flange pose (follower/flange_pose), never at a constant",
    ),
    (
        "~stale_after_s",
        "replaced: the stale limit follows the leader's measured rate; set ~min_stale_after_s (floor), ~max_stale_after_s (ceiling), ~stale_intervals",
    ),
];

/// The flat controller parameters of earlier releases, each now a field of `~settings`.
const MOVED_TO_SETTINGS: [(&str, &str); 11] = [
    (
        "~velocity_scale_m_per_s_per_n",
        "velocity_scale_m_per_s_per_n",
    ),
    (
        "~rotation_scale_rad_per_s_per_n_m",
        "rotation_scale_rad_per_s_per_n_m",
    ),
    ("~rotation_law", "rotation_law"),
    ("~hysteresis_band_m", "boundary/hysteresis/band_m"),
    (
        "~hysteresis_band_deg",
        "boundary/hysteresis/band_rad (radians)",
    ),
    ("~stiffness_n_per_m", "guidance/stiffness_n_per_m"),
    ("~max_force_n", "guidance/max_force_n"),
    (
        "~max_linear_velocity_m_per_s",
        "limits/max_linear_velocity_m_per_s",
    ),
    (
        "~max_linear_acceleration_m_per_s2",
        "limits/max_linear_acceleration_m_per_s2",
    ),
    (
        "~max_angular_velocity_rad_per_s",
        "limits/max_angular_velocity_rad_per_s",
    ),
    (
        "~max_angular_acceleration_rad_per_s2",
        "limits/max_angular_acceleration_rad_per_s2",
    ),
];

/// A dotted settings path (`~settings.guidance.max_force_n`, as teleop-runtime's overlay and
/// modal-controller name it) in ROS's spelling (`~settings/guidance/max_force_n`).
fn ros_path(dotted: &str) -> String {
    match dotted.strip_prefix("~settings") {
        Some(rest) => format!("~settings{}", rest.replace('.', "/")),
        None => format!("~settings/{}", dotted.replace('.', "/")),
    }
}

/// The controller's settings: `base` (the controller kind's) with the `~settings` table merged
/// over it by teleop-runtime's overlay, the same mechanism as teleop-sim's scenario files:
/// every field of `MultimodalSettings` under its own name, nested as it is
/// (`~settings/guidance/max_force_n`), a typo or a wrong type named by its path, then the
/// controller's own range checks.
fn settings_from(
    p: &dyn ParamSource,
    base: MultimodalSettings,
) -> Result<MultimodalSettings, Error> {
    let settings = match p.get("~settings")? {
        None => base,
        Some(table @ params::ParamValue::Struct(_)) => {
            if let params::ParamValue::Struct(fields) = &table
                && fields.contains_key("watchdog")
            {
                return Err(Error::invalid(
                    "~settings/watchdog",
                    "set",
                    "unset: the stale limit follows the leader's measured rate (~stale_intervals, \
                     ~min_stale_after_s, ~max_stale_after_s)",
                ));
            }
            teleop_runtime::overlay::overlay(&base, &table.to_json(), "~settings").map_err(|e| {
                match e {
                    teleop_runtime::RuntimeError::UnknownSetting { path, known } => {
                        Error::invalid(&ros_path(&path), "set", format!("one of: {known}"))
                    }
                    teleop_runtime::RuntimeError::BadSetting { path, message } => {
                        Error::invalid(&ros_path(&path), "unreadable", message)
                    }
                    other => Error::Runtime(other),
                }
            })?
        }
        Some(other) => {
            return Err(Error::invalid(
                "~settings",
                other,
                "a table of the controller's settings (MultimodalSettings' fields, e.g. \
                 {guidance: {max_force_n: 5.0}})",
            ));
        }
    };
    settings.validate().map_err(|e| match e {
        modal_controller::ControllerError::InvalidSetting {
            field,
            value,
            allowed,
        } => Error::invalid(&ros_path(field), value, allowed),
        modal_controller::ControllerError::Guidance(
            modal_controller::haptics::HapticsError::InvalidSetting {
                field,
                value,
                allowed,
            },
        ) => Error::invalid(&ros_path(&format!("guidance.{field}")), value, allowed),
        other => Error::Controller(other),
    })?;
    Ok(settings)
}

/// A pose from `<prefix>_xyz` (m) and `<prefix>_rpy_deg` (roll x, pitch y, yaw z in degrees,
/// `R = Rz(yaw) Ry(pitch) Rx(roll)`).
///
/// # Errors
///
/// [`Error::InvalidParameter`] for a list of the wrong length or a non-finite element.
pub fn pose_param(
    p: &dyn ParamSource,
    prefix: &str,
    default_xyz: [f64; 3],
    default_rpy_deg: [f64; 3],
) -> Result<Isometry3<f64>, Error> {
    let xyz = params::f64_array(p, &format!("{prefix}_xyz"), default_xyz)?;
    let rpy = params::f64_array(p, &format!("{prefix}_rpy_deg"), default_rpy_deg)?;
    Ok(Isometry3::from_parts(
        Translation3::new(xyz[0], xyz[1], xyz[2]),
        UnitQuaternion::from_euler_angles(
            rpy[0].to_radians(),
            rpy[1].to_radians(),
            rpy[2].to_radians(),
        ),
    ))
}

/// The leader input: validates `PoseStamped` messages ([`PoseGate`]) and turns accepted ones
/// into [`LeaderSample`]s on a clock that starts at the first accepted stamp (so that `f64`
/// seconds keep nanosecond resolution).
#[derive(Debug, Clone)]
pub struct LeaderInput {
    gate: PoseGate,
    epoch: Option<Stamp>,
}

impl LeaderInput {
    /// A leader input with the commander's gate settings.
    #[must_use]
    pub fn new(settings: PoseGateSettings) -> Self {
        Self {
            gate: PoseGate::new(settings),
            epoch: None,
        }
    }

    /// Validates one message received at `received`.
    ///
    /// # Errors
    ///
    /// The [`Rejection`]: the message is not forwarded and changes nothing.
    pub fn accept(
        &mut self,
        msg: &PoseInput<'_>,
        received: Stamp,
    ) -> Result<(Stamp, LeaderSample), Rejection> {
        let accepted = self.gate.accept(msg, received)?;
        let epoch = *self.epoch.get_or_insert(accepted.stamp);
        #[allow(
            clippy::cast_precision_loss,
            reason = "ns since the first sample, exact below 2^53 ns (104 days)"
        )]
        let timestamp_s = (accepted.stamp.as_nanos() - epoch.as_nanos()) as f64 * 1e-9;
        let sample = LeaderSample::new(
            timestamp_s,
            accepted.pose.translation.vector.into(),
            accepted.pose.rotation,
        );
        Ok((accepted.stamp, sample))
    }
}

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
        /// How the loop arms ([`CommanderParams::arming`]), for the line while it has not.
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
    /// The arming step on `~arm` ([`CommanderCore::arm`]).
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

/// One cycle's result.
#[derive(Debug, Clone, Copy)]
pub struct Step {
    /// What the loop did (the reference sent, if any, the wrench, the modes, the fault).
    pub report: CycleReport,
    /// A state change to log, if any.
    pub event: Option<CommanderEvent>,
}

/// The leader port: the newest accepted sample (the same again until a newer one is offered)
/// and the wrench of the last cycle.
#[derive(Debug, Clone, Copy, Default)]
pub struct LeaderSlot {
    latest: Option<LeaderSample>,
    wrench: modal_controller::haptics::Wrench,
}

impl LeaderDevice for LeaderSlot {
    fn latest_sample(&mut self) -> Option<LeaderSample> {
        self.latest
    }

    fn render_wrench(&mut self, wrench: &modal_controller::haptics::Wrench) {
        self.wrench = *wrench;
    }
}

/// The follower port: the newest measured flange pose and the last reference.
#[derive(Debug, Clone, Copy, Default)]
pub struct FollowerSlot {
    measured: Option<Isometry3<f64>>,
    reference: Option<Isometry3<f64>>,
}

impl FollowerRobot for FollowerSlot {
    fn measured_state(&mut self) -> Option<FollowerState> {
        self.measured.map(|base_from_tool| FollowerState {
            base_from_tool,
            joints: None,
        })
    }

    fn send_reference(&mut self, reference: &FollowerReference) {
        if let FollowerReference::Cartesian { base_from_tool } = reference {
            self.reference = Some(*base_from_tool);
        }
    }
}

/// The body-tracker port: the shoulder pose offered since the last cycle.
#[derive(Debug, Clone, Copy, Default)]
pub struct ShoulderSlot {
    pending: Option<Isometry3<f64>>,
}

impl BodyTracker for ShoulderSlot {
    fn device_from_shoulder(&mut self) -> Option<Isometry3<f64>> {
        self.pending.take()
    }
}

/// The commander's loop: teleop-runtime's [`TeleopLoop`] over the in-memory ports.
pub type CommanderLoop =
    TeleopLoop<ErgonomicWorkspace, LeaderSlot, FollowerSlot, ShoulderSlot, MonotonicClock>;

/// The commander: [`TeleopLoop`] (the controller with its EW under the safety supervisor)
/// behind ports that the adapter fills between cycles, and what to log.
pub struct CommanderCore {
    lp: CommanderLoop,
    phase: Phase,
    logged_fault: Option<LoopFault>,
    /// [`CommanderCore::arm`] was called and the loop has not armed since.
    arm_requested: bool,
    ew_checksum: String,
    ew_triangles: usize,
}

impl std::fmt::Debug for CommanderCore {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("CommanderCore")
            .field("ew_checksum", &self.ew_checksum)
            .field("ew_triangles", &self.ew_triangles)
            .field("phase", &self.phase)
            .finish_non_exhaustive()
    }
}

impl CommanderCore {
    /// Reads the EW file named by `params.ew_file` and builds the loop.
    ///
    /// # Errors
    ///
    /// [`Error::EwFile`] when the file is missing, unreadable or invalid (ew-query's message
    /// says which check failed), [`Error::Controller`] / [`Error::InvalidParameter`] /
    /// [`Error::Runtime`] for bad settings.
    pub fn load(params: &CommanderParams) -> Result<Self, Error> {
        Self::load_with_progress(params, &mut |_| {})
    }

    /// As [`CommanderCore::load`], reporting when the EW's query structure starts building
    /// and how long it took (the surface grid takes seconds to minutes on a fine EW).
    ///
    /// # Errors
    ///
    /// As [`CommanderCore::load`].
    pub fn load_with_progress(
        params: &CommanderParams,
        progress: &mut dyn FnMut(StartupProgress),
    ) -> Result<Self, Error> {
        let ew_error = |cause| Error::EwFile {
            path: params.ew_file.clone(),
            cause,
        };
        let file = EwFile::read(&params.ew_file).map_err(ew_error)?;
        let checksum = file.checksum();
        let ew = build_workspace(
            &file,
            params.ew_acceleration,
            &MonotonicClock::start(),
            progress,
        )
        .map_err(ew_error)?;
        let mut core = Self::with_workspace(params, ew)?;
        core.ew_checksum = checksum;
        Ok(core)
    }

    /// Builds the loop around an EW already in memory.
    ///
    /// # Errors
    ///
    /// [`Error::Controller`] / [`Error::InvalidParameter`] / [`Error::Runtime`] for bad
    /// settings.
    pub fn with_workspace(params: &CommanderParams, ew: ErgonomicWorkspace) -> Result<Self, Error> {
        let settings = params.loop_settings()?;
        let ew_triangles = ew.triangles().len();
        let ew_checksum = ew_query::checksum_string(ew.vertices(), ew.triangles());
        let ports = Ports {
            leader: LeaderSlot::default(),
            follower: FollowerSlot::default(),
            body: ShoulderSlot::default(),
            clock: MonotonicClock::start(),
        };
        let lp = TeleopLoop::new(settings, ew, ports)?;
        Ok(Self {
            lp,
            phase: Phase::WaitingForFollower,
            logged_fault: None,
            arm_requested: false,
            ew_checksum,
            ew_triangles,
        })
    }

    /// The EW mesh's checksum (`fnv1a64:…`).
    #[must_use]
    pub fn ew_checksum(&self) -> &str {
        &self.ew_checksum
    }

    /// Number of triangles of the EW mesh.
    #[must_use]
    pub fn ew_triangles(&self) -> usize {
        self.ew_triangles
    }

    /// The loop (its settings, phase, timing).
    #[must_use]
    pub fn teleop_loop(&self) -> &CommanderLoop {
        &self.lp
    }

    /// Moves the EW with the operator's shoulder (Appendix E), from the next cycle.
    pub fn set_device_from_shoulder(&mut self, device_from_shoulder: Isometry3<f64>) {
        self.lp.ports_mut().body.pending = Some(device_from_shoulder);
    }

    /// The documented arming step (`~arm`): the loop arms at its next cycle with a valid
    /// sample once the follower is measured, even with the handle outside the EW
    /// ([`TeleopLoop::arm`]). Returns whether it was still arming (a request while running
    /// does nothing).
    pub fn arm(&mut self) -> bool {
        let arming = matches!(self.lp.phase(), Phase::Arming | Phase::WaitingForFollower);
        if arming {
            self.lp.arm();
            self.arm_requested = true;
        }
        arming
    }

    /// What armed the loop in the cycle that just ran.
    fn armed_by(&mut self) -> ArmedBy {
        if std::mem::take(&mut self.arm_requested) {
            ArmedBy::Request
        } else {
            ArmedBy::HandleInsideEw
        }
    }

    /// The follower's newest measured flange pose (the reference starts at the first one).
    pub fn set_follower_pose(&mut self, base_from_flange: Isometry3<f64>) {
        self.lp.ports_mut().follower.measured = Some(base_from_flange);
    }

    /// One control cycle with a fresh leader sample, or without one (the last sample again:
    /// the controller counts a repeat, its watchdog runs), integrating the nominal period.
    pub fn step(&mut self, sample: Option<&LeaderSample>) -> Step {
        self.step_with_dt(sample, self.lp.settings().period_s())
    }

    /// As [`CommanderCore::step`], integrating `dt_s` (`~sync:=leader`).
    pub fn step_with_dt(&mut self, sample: Option<&LeaderSample>, dt_s: f64) -> Step {
        if let Some(s) = sample {
            self.lp.ports_mut().leader.latest = Some(*s);
        }
        let report = self.lp.step_with_dt(dt_s);
        let event = if self.phase == Phase::WaitingForFollower && report.phase != self.phase {
            Some(CommanderEvent::Started {
                at: self.lp.start_reference(),
                armed: report.armed.then_some(self.armed_by()),
                arming: self.lp.settings().arming,
            })
        } else if report.armed {
            Some(CommanderEvent::Armed(self.armed_by()))
        } else if report.fault_changed {
            match (report.fault, self.logged_fault) {
                (Some(now), _) => Some(CommanderEvent::Holding(now)),
                (None, Some(before)) => Some(CommanderEvent::Cleared(before)),
                (None, None) => None,
            }
        } else {
            None
        };
        if report.fault_changed {
            self.logged_fault = report.fault;
        }
        self.phase = report.phase;
        Step { report, event }
    }

    /// Applies a run-time change now (between two cycles), or refuses it with the reason.
    ///
    /// # Errors
    ///
    /// The reason, for the log line: teleop-runtime's refusal.
    pub fn apply(&mut self, change: &RuntimeChange) -> Result<(), String> {
        match change {
            RuntimeChange::Loop(c) => self.lp.request_change(*c).map_err(|e| e.to_string()),
            RuntimeChange::Shoulder(p) => {
                self.set_device_from_shoulder(*p);
                Ok(())
            }
        }
    }

    /// The last reference sent to the follower (the measured start before the first cycle
    /// that ran).
    #[must_use]
    pub fn follower_reference(&self) -> Isometry3<f64> {
        self.lp.last_reference_sent()
    }
}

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
/// parameters that only count at start-up are refused (restart the node), a set of values
/// that does not parse is refused with the parser's message, the others become
/// [`RuntimeChange`]s (one per group that changed), which the loop may still refuse
/// ([`CommanderCore::apply`]). `now` is where the new values are read.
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

/// An `Isometry3` as `geometry_msgs/Pose` fields: position (x, y, z) and orientation (x, y, z, w).
#[must_use]
pub fn pose_fields(pose: &Isometry3<f64>) -> ([f64; 3], [f64; 4]) {
    let t = pose.translation.vector;
    let q = pose.rotation.quaternion();
    ([t.x, t.y, t.z], [q.i, q.j, q.k, q.w])
}

/// A wrench as `geometry_msgs/Wrench` fields: force (N) and torque (N·m).
#[must_use]
pub fn wrench_fields(force_n: &Vector3<f64>, torque_n_m: &Vector3<f64>) -> ([f64; 3], [f64; 3]) {
    (
        [force_n.x, force_n.y, force_n.z],
        [torque_n_m.x, torque_n_m.y, torque_n_m.z],
    )
}

#[cfg(test)]
mod tests {
    use ew_query::shapes;
    use modal_controller::Fault;
    use nalgebra::Point3;

    use super::*;
    use crate::params::{MapParams, ParamValue};

    fn params() -> MapParams {
        MapParams::new().with(
            "~ew_file",
            ParamValue::String("/nonexistent/ew.json".into()),
        )
    }

    /// The follower's measured start in the tests: inside the default safety box.
    fn start() -> Isometry3<f64> {
        Isometry3::translation(0.6, 0.0, 0.5)
    }

    fn cube() -> ErgonomicWorkspace {
        let (v, t) = shapes::axis_aligned_box(
            Point3::new(-0.05, -0.05, -0.05),
            Point3::new(0.05, 0.05, 0.05),
        );
        ErgonomicWorkspace::from_mesh(v, t).unwrap()
    }

    fn core_with(p: &MapParams) -> CommanderCore {
        let p = CommanderParams::from_source(p).unwrap();
        let mut core = CommanderCore::with_workspace(&p, cube()).unwrap();
        core.set_follower_pose(start());
        core
    }

    fn list(v: [f64; 3]) -> ParamValue {
        ParamValue::List(v.iter().map(|x| ParamValue::Double(*x)).collect())
    }

    /// The `k`-th leader message of a stream of `interval_ns`, at `x` on the x axis.
    fn accepted_every(input: &mut LeaderInput, k: u64, interval_ns: u64, x: f64) -> LeaderSample {
        let stamp = Stamp::from_nanos(1_000_000_000 + k * interval_ns);
        let m = PoseInput {
            stamp,
            frame_id: "leader_base",
            position_m: [x, 0.0, 0.0],
            orientation_xyzw: [0.0, 0.0, 0.0, 1.0],
        };
        input.accept(&m, stamp).unwrap().1
    }

    /// The `k`-th leader message of a 1 kHz stream, at `x` on the x axis, through the gate.
    fn accepted(input: &mut LeaderInput, k: u64, x: f64) -> LeaderSample {
        accepted_every(input, k, 1_000_000, x)
    }

    fn x_of(step: &Step) -> f64 {
        step.report.reference_sent.unwrap().translation.vector.x - start().translation.vector.x
    }

    #[test]
    fn ew_acceleration_is_chosen_by_name() {
        let with = |value: &str| {
            CommanderParams::from_source(
                &MapParams::new()
                    .with("~ew_file", ParamValue::String("ew.json".into()))
                    .with("~ew_acceleration", ParamValue::String(value.into())),
            )
        };
        assert_eq!(with("bvh").unwrap().ew_acceleration, Acceleration::Bvh);
        assert_eq!(
            with("surface_grid").unwrap().ew_acceleration,
            Acceleration::BvhAndSurfaceGrid
        );
        let message = with("octree").unwrap_err().to_string();
        assert!(
            message.contains("~ew_acceleration") && message.contains("surface_grid"),
            "{message}"
        );
    }

    #[test]
    fn defaults_are_the_documented_ones() {
        let p = CommanderParams::from_source(
            &MapParams::new().with("~ew_file", ParamValue::String("ew.json".into())),
        )
        .unwrap();
        assert_eq!(p.ew_acceleration, Acceleration::BvhAndSurfaceGrid);
        assert_eq!(p.rate_hz, 1000.0);
        assert_eq!(p.period_ns(), 1_000_000);
        assert_eq!(p.sync, SyncMode::Timer);
        assert_eq!(p.controller, ControllerKind::Proposed);
        assert_eq!(p.leader_frame, "leader_base");
        assert_eq!(p.settings, MultimodalSettings::default());
        assert_eq!(p.rotational_half_width_deg, 15.0);
        assert_eq!(p.safety_box, SafetyBox::iiwa14_front_cell());
        // The iiwa's start flange (follower_node's default posture) is inside the box.
        assert!(p.safety_box.contains(&Point3::new(0.673, 0.0, 0.576)));
        assert_eq!(p.max_orientation_deg, 60.0);
        assert_eq!(p.stale, StaleSettings::default());
        let s = p.loop_settings().unwrap();
        assert_eq!(s.arming, teleop_runtime::Arming::WhenInsideEw);
        assert_eq!(s.spin_ns, 100_000);
    }

    #[test]
    fn removed_parameters_refuse_to_start_with_the_reason() {
        for name in [
            "~initial_reference_xyz",
            "~initial_reference_rpy_deg",
            "~stale_after_s",
        ] {
            let e = CommanderParams::from_source(&params().with(name, list([0.0; 3])))
                .unwrap_err()
                .to_string();
            assert!(e.contains(name), "{e}");
            assert!(e.contains("removed") || e.contains("replaced"), "{e}");
        }
        let e = CommanderParams::from_source(
            &params().with("~safety_box_max_xyz", list([0.1, 0.6, 1.1])),
        )
        .unwrap_err()
        .to_string();
        assert!(e.contains("~safety_box"), "{e}");
    }

    #[test]
    fn a_missing_ew_file_parameter_or_file_refuses_to_start() {
        let e = CommanderParams::from_source(&MapParams::new()).unwrap_err();
        assert!(
            e.to_string()
                .starts_with("parameter `~ew_file` is required"),
            "{e}"
        );
        let p = CommanderParams::from_source(&params()).unwrap();
        let e = CommanderCore::load(&p).unwrap_err().to_string();
        assert!(e.starts_with("ew file /nonexistent/ew.json: "), "{e}");
    }

    #[test]
    fn loading_reports_the_ew_build_and_its_time() {
        let path =
            std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures/ew_box.json");
        let p = CommanderParams::from_source(
            &params().with("~ew_file", ParamValue::String(path.display().to_string())),
        )
        .unwrap();
        let mut lines = Vec::new();
        let core =
            CommanderCore::load_with_progress(&p, &mut |e| lines.push(e.to_string())).unwrap();
        assert_eq!(lines.len(), 2, "{lines:?}");
        assert_eq!(
            lines[0],
            format!(
                "ew query structure (bvh and surface grid): started ({} triangles)",
                core.ew_triangles()
            )
        );
        assert!(
            lines[1].starts_with("ew query structure (bvh and surface grid): done in "),
            "{}",
            lines[1]
        );
    }

    #[test]
    fn an_invalid_ew_file_refuses_to_start_and_says_why() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("ew.json");
        std::fs::write(&path, b"{\"format\": \"ergonomic-workspace\"").unwrap();
        let p = CommanderParams::from_source(
            &params().with("~ew_file", ParamValue::String(path.display().to_string())),
        )
        .unwrap();
        let e = CommanderCore::load(&p).unwrap_err().to_string();
        assert!(e.contains("invalid ew json"), "{e}");
    }

    /// A parameter-server value from JSON (objects become structs, as `rosparam` loads YAML).
    fn value(json: &serde_json::Value) -> ParamValue {
        match json {
            serde_json::Value::Bool(b) => ParamValue::Bool(*b),
            serde_json::Value::Number(n) => n
                .as_i64()
                .map_or_else(|| ParamValue::Double(n.as_f64().unwrap()), ParamValue::Int),
            serde_json::Value::String(s) => ParamValue::String(s.clone()),
            serde_json::Value::Array(items) => ParamValue::List(items.iter().map(value).collect()),
            serde_json::Value::Object(fields) => {
                ParamValue::Struct(fields.iter().map(|(k, v)| (k.clone(), value(v))).collect())
            }
            serde_json::Value::Null => unreachable!("the parameter server has no null"),
        }
    }

    #[test]
    fn the_settings_table_reaches_the_controller_settings_field_by_field() {
        let p = CommanderParams::from_source(
            &params()
                .with("~controller", ParamValue::String("proposed-thesis".into()))
                .with(
                    "~settings",
                    value(&serde_json::json!({
                        "velocity_scale_m_per_s_per_n": 0.05,
                        "boundary": { "hysteresis": { "band_m": 0.003, "band_rad": 0 } },
                        "limits": { "max_linear_velocity_m_per_s": 0.1 },
                        "guidance": { "max_force_n": 5 },
                    })),
                )
                .with("~min_stale_after_s", ParamValue::Double(0.05)),
        )
        .unwrap();
        // Everything not in the table is the kind's preset (Fig. 4 as published).
        let mut want = ControllerKind::ProposedThesis.default_settings();
        want.velocity_scale_m_per_s_per_n = 0.05;
        want.boundary = modal_controller::Boundary::Hysteresis {
            band_m: 0.003,
            band_rad: 0.0,
        };
        want.limits.max_linear_velocity_m_per_s = Some(0.1);
        want.guidance.max_force_n = 5.0;
        assert_eq!(p.settings, want);
        assert_eq!(
            p.settings.rotation_law,
            modal_controller::RotationLaw::ThesisEuler
        );
        assert_eq!(p.stale.min_stale_after_s, 0.05);
    }

    #[test]
    fn a_bad_settings_table_is_refused_by_its_ros_path() {
        let refused = |table: serde_json::Value| {
            CommanderParams::from_source(&params().with("~settings", value(&table)))
                .unwrap_err()
                .to_string()
        };
        let e = refused(serde_json::json!({ "guidance": { "stifness_n_per_m": 1.0 } }));
        assert!(
            e.contains("~settings/guidance/stifness_n_per_m") && e.contains("stiffness_n_per_m"),
            "{e}"
        );
        let e = refused(serde_json::json!({ "rotation_law": "quat" }));
        assert!(
            e.contains("~settings/rotation_law") && e.contains("quat"),
            "{e}"
        );
        // The controller's own range check, named in ROS's spelling.
        let e = refused(serde_json::json!({ "limits": { "max_linear_velocity_m_per_s": -1.0 } }));
        assert!(
            e.contains("~settings/limits/max_linear_velocity_m_per_s"),
            "{e}"
        );
        let e = refused(serde_json::json!({ "watchdog": { "stale_after_s": 0.1 } }));
        assert!(
            e.contains("~settings/watchdog") && e.contains("~min_stale_after_s"),
            "{e}"
        );
        let e = CommanderParams::from_source(&params().with("~settings", ParamValue::Double(1.0)))
            .unwrap_err()
            .to_string();
        assert!(e.contains("~settings") && e.contains("table"), "{e}");
        // A flat parameter of an earlier release says where it went.
        let e =
            CommanderParams::from_source(&params().with("~max_force_n", ParamValue::Double(5.0)))
                .unwrap_err()
                .to_string();
        assert!(
            e.contains("~max_force_n") && e.contains("~settings/guidance/max_force_n"),
            "{e}"
        );
    }

    #[test]
    fn explicit_arming_waits_for_the_arm_step_with_the_handle_outside_the_ew() {
        let server = params().with("~arming", ParamValue::String("explicit".into()));
        let p = CommanderParams::from_source(&server).unwrap();
        assert_eq!(p.arming, Arming::Explicit);
        let mut core = CommanderCore::with_workspace(&p, cube()).unwrap();
        let mut input = LeaderInput::new(p.gate_settings());
        core.set_follower_pose(start());
        // Inside the cube: with explicit arming the loop still waits, wrench zero.
        for k in 0..5 {
            let s = core.step(Some(&accepted(&mut input, k, 0.0)));
            assert_eq!(s.report.phase, Phase::Arming);
        }
        assert!(core.arm());
        let s = core.step(Some(&accepted(&mut input, 5, 0.0)));
        assert_eq!(s.report.phase, Phase::Running);
        assert_eq!(s.event, Some(CommanderEvent::Armed(ArmedBy::Request)));
        assert!(
            s.event
                .unwrap()
                .to_string()
                .contains("the arming step on ~arm"),
            "{:?}",
            s.event
        );
        // Once running, another request does nothing.
        assert!(!core.arm());
    }

    #[test]
    fn the_reference_starts_at_the_measured_flange_and_nothing_moves_without_it() {
        let p = CommanderParams::from_source(&params()).unwrap();
        let mut core = CommanderCore::with_workspace(&p, cube()).unwrap();
        let mut input = LeaderInput::new(p.gate_settings());
        // No follower state: nothing sent, zero wrench, said once.
        let first = core.step(Some(&accepted(&mut input, 0, 0.0)));
        assert_eq!(first.report.reference_sent, None);
        assert_eq!(first.report.wrench_sent.force_n.norm(), 0.0);
        assert_eq!(
            first.event,
            Some(CommanderEvent::Holding(LoopFault::FollowerNotMeasured))
        );
        assert!(
            first
                .event
                .unwrap()
                .to_string()
                .contains("waiting for the follower's measured pose on follower/flange_pose")
        );
        for k in 1..50 {
            let s = core.step(Some(&accepted(&mut input, k, 0.0)));
            assert_eq!(s.report.reference_sent, None);
            assert!(s.event.is_none());
        }
        // An arbitrary measured flange: the first reference is exactly there.
        let flange = Isometry3::from_parts(
            Translation3::new(0.55, 0.12, 0.43),
            UnitQuaternion::from_euler_angles(3.0, 0.1, -0.4),
        );
        core.set_follower_pose(flange);
        let s = core.step(Some(&accepted(&mut input, 50, 0.0)));
        let sent = s.report.reference_sent.unwrap();
        assert_eq!(sent.translation, flange.translation);
        assert!(sent.rotation.angle_to(&flange.rotation) < 1e-12);
        assert_eq!(s.report.phase, Phase::Running, "armed inside the EW");
        assert!(
            matches!(s.event, Some(CommanderEvent::Started { at, armed: Some(ArmedBy::HandleInsideEw), .. }) if at == flange)
        );
    }

    #[test]
    fn pose_mode_follows_the_leader_and_the_watchdog_holds_then_resumes() {
        let mut core = core_with(&params());
        let mut input = LeaderInput::new(
            CommanderParams::from_source(&params())
                .unwrap()
                .gate_settings(),
        );
        let first = core.step(Some(&accepted(&mut input, 0, 0.0)));
        assert_eq!(first.report.reference_sent, Some(start()));
        let mut last = first;
        for k in 1..=300_u64 {
            let x = if k <= 10 { k as f64 * 1e-4 } else { 1e-3 };
            last = core.step(Some(&accepted(&mut input, k, x)));
        }
        assert_eq!(last.report.translation_mode, Mode::Pose);
        assert!((x_of(&last) - 1e-3).abs() < 1e-9, "{}", x_of(&last));
        assert_eq!(last.report.wrench_sent.force_n.norm(), 0.0);
        assert_eq!(modes_line(&last.report), "translation=pose rotation=pose");
        // The leader goes silent: held after the stale limit (20 ms), wrench zero, said once.
        let held_at = core.follower_reference();
        let mut events = Vec::new();
        for _ in 0..40 {
            let s = core.step(None);
            events.extend(s.event);
            if s.report.fault.is_some() {
                assert_eq!(s.report.wrench_sent.force_n.norm(), 0.0);
                assert_eq!(s.report.reference_sent, Some(held_at));
                assert_eq!(
                    modes_line(&s.report),
                    "translation=held rotation=held fault=stale"
                );
            }
        }
        assert_eq!(events.len(), 1, "{events:?}");
        assert!(matches!(
            events[0],
            CommanderEvent::Holding(LoopFault::Controller(Fault::Stale { .. }))
        ));
        assert!(
            events[0]
                .to_string()
                .starts_with("watchdog: no fresh leader sample for 2"),
            "{}",
            events[0]
        );
        // It comes back somewhere else: re-anchored, no jump; the clear is said once.
        let mut events = Vec::new();
        for k in 0..200 {
            let s = core.step(Some(&accepted(&mut input, 2000 + k, 0.02)));
            assert_eq!(s.report.reference_sent, Some(held_at), "step {k}");
            events.extend(s.event);
        }
        assert_eq!(events.len(), 1, "{events:?}");
        assert_eq!(
            events[0].to_string(),
            "watchdog: fresh leader samples again: re-anchored, control resumed"
        );
    }

    #[test]
    fn each_reference_reflects_the_sample_of_its_own_step() {
        // The latency probe's premise: in pose mode the k-th step's reference holds the k-th
        // sample. At a steady 1 mm/s ramp (within every default limit once moving).
        let mut core = core_with(&params());
        let mut input = LeaderInput::new(
            CommanderParams::from_source(&params())
                .unwrap()
                .gate_settings(),
        );
        let mut lag_free_steps = 0;
        for k in 0..1000_u64 {
            let x = if k < 100 {
                0.0
            } else {
                (k - 100) as f64 * 1e-6
            };
            let out = x_of(&core.step(Some(&accepted(&mut input, k, x))));
            if k > 500 {
                assert!(
                    (out - x).abs() < 1e-9,
                    "step {k}: reference {out}, sample {x}"
                );
                lag_free_steps += 1;
            }
        }
        assert_eq!(lag_free_steps, 499);
    }

    #[test]
    fn moving_the_shoulder_moves_the_ew() {
        // Appendix E: the same handle position, inside the cube, is 6 cm outside it once the
        // shoulder (the cube's centre) moves 11 cm along -x.
        let mut core = core_with(&params());
        let mut input = LeaderInput::new(
            CommanderParams::from_source(&params())
                .unwrap()
                .gate_settings(),
        );
        let s = core.step(Some(&accepted(&mut input, 0, 0.0)));
        assert_eq!(s.report.translation_mode, Mode::Pose);
        core.set_device_from_shoulder(Isometry3::translation(-0.11, 0.0, 0.0));
        let mut r = s.report;
        for k in 1..200 {
            r = core.step(Some(&accepted(&mut input, k, 0.0))).report;
        }
        assert_eq!(r.translation_mode, Mode::Velocity);
        assert!(
            (r.wrench_sent.force_n.x + 6.0).abs() < 1e-6,
            "{:?}",
            r.wrench_sent
        );
    }

    #[test]
    fn the_reference_never_leaves_the_safety_box_with_the_default_placement() {
        // The run: the handle far outside the EW (12 N, velocity mode) for 10 s. With
        // nothing bounding it the reference ran to metres; the box holds it.
        let mut core = core_with(&params());
        let mut input = LeaderInput::new(
            CommanderParams::from_source(&params())
                .unwrap()
                .gate_settings(),
        );
        let b = SafetyBox::iiwa14_front_cell();
        let mut faults = Vec::new();
        let mut velocity = 0;
        for k in 0..10_000_u64 {
            let x = if k < 10 { 0.0 } else { 0.4 };
            let s = core.step(Some(&accepted(&mut input, k, x)));
            let r = s.report.reference_sent.unwrap();
            assert!(b.contains(&r.translation.vector.into()), "step {k}: {r:?}");
            velocity += usize::from(s.report.translation_mode == Mode::Velocity);
            if let Some(CommanderEvent::Holding(f)) = s.event {
                faults.push(f.name());
            }
        }
        assert!(velocity > 1000, "{velocity} velocity steps");
        assert!(faults.contains(&"safety_box"), "{faults:?}");
        let x = core.follower_reference().translation.vector.x;
        assert!(
            x > 0.85,
            "the reference stopped at {x}, short of the box's face"
        );
    }

    #[test]
    fn a_ten_hertz_leader_is_followed_and_a_slower_one_is_reported() {
        let p = CommanderParams::from_source(&params()).unwrap();
        for (interval_ms, reported) in [(100, false), (250, true)] {
            let mut core = core_with(&params());
            let mut input = LeaderInput::new(p.gate_settings());
            let mut faults = Vec::new();
            let mut last = None;
            // Three samples at rest (until two samples measured the rate, the floor of 20 ms
            // holds: not counted), a 1 cm ramp over 20 samples, 10 at its end; 1 kHz steps.
            for k in 0..33_u64 {
                let x = 0.01 * (k.saturating_sub(3).min(20) as f64) / 20.0;
                let sample = accepted_every(&mut input, k, interval_ms * 1_000_000, x);
                for j in 0..interval_ms {
                    let s = core.step((j == 0).then_some(&sample));
                    if s.report.fault_changed && (reported || k >= 2) {
                        faults.extend(s.report.fault.map(|f| f.name()));
                    }
                    last = Some(s);
                }
            }
            let last = last.unwrap();
            if reported {
                assert!(faults.contains(&"leader_too_slow"), "{faults:?}");
            } else {
                assert!(faults.is_empty(), "{faults:?}");
                assert!((last.report.stale_after_s - 0.25).abs() < 1e-9);
                assert!((x_of(&last) - 0.01).abs() < 1e-9, "{}", x_of(&last));
            }
        }
    }

    #[test]
    fn run_time_changes_are_applied_or_refused_with_the_parameter_and_reason() {
        let mut server = params();
        let mut core = core_with(&server);
        let mut input = LeaderInput::new(
            CommanderParams::from_source(&server)
                .unwrap()
                .gate_settings(),
        );
        core.step(Some(&accepted(&mut input, 0, 0.0)));
        let before = snapshot(&server);
        assert!(plan_changes(&before, &snapshot(&server), &server).is_empty());
        // A controller setting: applied.
        let force = |n: f64| value(&serde_json::json!({ "guidance": { "max_force_n": n } }));
        server.set("~settings", force(5.0));
        let plan = plan_changes(&before, &snapshot(&server), &server);
        assert_eq!(plan.len(), 1, "{plan:?}");
        let PlannedChange::Apply { parameters, change } = &plan[0] else {
            panic!("{plan:?}")
        };
        assert_eq!(parameters, "~settings");
        core.apply(change).unwrap();
        assert_eq!(
            core.teleop_loop()
                .settings()
                .controller
                .guidance
                .max_force_n,
            5.0
        );
        // A start-up parameter: refused, named, with the reason.
        let before = snapshot(&server);
        server.set("~rate_hz", ParamValue::Double(500.0));
        let plan = plan_changes(&before, &snapshot(&server), &server);
        assert!(
            matches!(&plan[..], [PlannedChange::Refuse { parameters, reason }]
                if parameters == "~rate_hz" && reason.contains("restart")),
            "{plan:?}"
        );
        // A value out of range: refused with the parser's message.
        let before = snapshot(&server);
        server.set("~settings", force(-1.0));
        let plan = plan_changes(&before, &snapshot(&server), &server);
        assert!(
            matches!(&plan[..], [PlannedChange::Refuse { parameters, reason }]
                if parameters == "~settings" && reason.contains("~settings/guidance/max_force_n")),
            "{plan:?}"
        );
        server.set("~settings", force(5.0));
        // A flat parameter of an earlier release set at run time: refused with where it went.
        let before = snapshot(&server);
        server.set("~max_force_n", ParamValue::Double(5.0));
        let plan = plan_changes(&before, &snapshot(&server), &server);
        assert!(
            matches!(&plan[..], [PlannedChange::Refuse { parameters, reason }]
                if parameters == "~max_force_n" && reason.contains("~settings/guidance/max_force_n")),
            "{plan:?}"
        );
        let mut server = {
            let mut s = params();
            s.set("~settings", force(5.0));
            s
        };
        // A box the reference is outside: the loop refuses it.
        let before = snapshot(&server);
        server.set("~safety_box_min_xyz", list([0.7, -0.6, 0.1]));
        let plan = plan_changes(&before, &snapshot(&server), &server);
        let PlannedChange::Apply { parameters, change } = &plan[0] else {
            panic!("{plan:?}")
        };
        assert_eq!(parameters, "~safety_box_min_xyz");
        let reason = core.apply(change).unwrap_err();
        assert!(reason.contains("outside the new box"), "{reason}");
        assert_eq!(
            core.teleop_loop().settings().safety_box,
            SafetyBox::iiwa14_front_cell()
        );
    }

    #[test]
    fn leader_timestamps_start_at_zero_with_nanosecond_resolution() {
        let mut input = LeaderInput::new(PoseGateSettings {
            frame_id: "f".into(),
            quaternion_tolerance: 1e-3,
            stamp_source: StampSource::Header,
        });
        let m = |nanos| PoseInput {
            stamp: Stamp::from_nanos(nanos),
            frame_id: "f",
            position_m: [0.0; 3],
            orientation_xyzw: [0.0, 0.0, 0.0, 1.0],
        };
        let now = Stamp::from_nanos(0);
        assert_eq!(
            input
                .accept(&m(1_765_000_000_000_000_000), now)
                .unwrap()
                .1
                .timestamp_s,
            0.0
        );
        let t = input
            .accept(&m(1_765_000_000_000_000_001), now)
            .unwrap()
            .1
            .timestamp_s;
        assert!((t - 1e-9).abs() < 1e-18);
    }
}
