//! The commander's ROS-free core: parameters, the leader input gate, the controller with its
//! EW, the watchdog's messages and the output conversions.
//!
//! The ROS adapter (`ros::commander`, feature `ros`) only moves messages in and out: the
//! subscriber callback feeds [`LeaderInput`], the loop thread calls [`CommanderCore::step`] at
//! the rate of [`CommanderParams::rate_hz`] and publishes what it returns.

use std::path::PathBuf;

use ew_query::{Acceleration, ErgonomicWorkspace, EwFile, RotationalWorkspace};
pub use modal_controller::ControllerKind;
use modal_controller::{
    Boundary, Command, Controller, Fault, LeaderSample, Mode, MotionLimits, MultimodalSettings,
    RotationLaw, WatchdogSettings, Workspaces,
};
use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};

use teleop_runtime::MonotonicClock;
use teleop_runtime::startup::{StartupProgress, build_workspace};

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
    /// watchdog still runs; `dt` is the time between the samples' stamps (the nominal period on
    /// timer steps). Latency is the transport alone.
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
    /// The controller's settings: [`ControllerKind`]'s base with these overrides (each unset
    /// parameter keeps the base's value):
    /// `~velocity_scale_m_per_s_per_n`, `~rotation_scale_rad_per_s_per_n_m`, `~rotation_law`
    /// (`so3` / `thesis_euler`), `~hysteresis_band_m` and `~hysteresis_band_deg` (both 0: sharp
    /// boundary), `~stiffness_n_per_m`, `~max_force_n`, `~stale_after_s`, and the follower limits
    /// `~max_linear_velocity_m_per_s`, `~max_linear_acceleration_m_per_s2`,
    /// `~max_angular_velocity_rad_per_s`, `~max_angular_acceleration_rad_per_s2` (0 switches a
    /// limit off).
    pub settings: MultimodalSettings,
    /// `~rotational_half_width_deg`: the rotational EW box, `±` this on each axis. Default 15°
    /// (the thesis); allowed 0.1 to 90.
    pub rotational_half_width_deg: f64,
    /// `~shoulder_in_device_xyz` (m) and `~shoulder_in_device_rpy_deg` (roll about x, pitch
    /// about y, yaw about z, degrees): where the operator's shoulder frame is in the leader
    /// device's frame. Default the identity; set it for your seat and device.
    pub device_from_shoulder: Isometry3<f64>,
    /// `~initial_reference_xyz` (m) and `~initial_reference_rpy_deg`: the follower reference
    /// before the first sample (the follower's pose at start). Default 0.5 m ahead and 0.5 m
    /// above the iiwa's base, tool pointing down (`[0.5, 0, 0.5]`, `[180, 0, 0]`).
    pub initial_reference: Isometry3<f64>,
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
        let stamp_source = match params::choice(p, "~stamp_source", &["header", "receive"])? {
            "receive" => StampSource::Receive,
            _ => StampSource::Header,
        };
        let settings = settings_from(p, controller.default_settings())?;
        let period_us = 1e6 / rate_hz;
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
            initial_reference: pose_param(
                p,
                "~initial_reference",
                [0.5, 0.0, 0.5],
                [180.0, 0.0, 0.0],
            )?,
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

fn settings_from(
    p: &dyn ParamSource,
    base: MultimodalSettings,
) -> Result<MultimodalSettings, Error> {
    let mut s = base;
    s.velocity_scale_m_per_s_per_n = params::f64_in(
        p,
        "~velocity_scale_m_per_s_per_n",
        s.velocity_scale_m_per_s_per_n,
        0.0,
        10.0,
    )?;
    s.rotation_scale_rad_per_s_per_n_m = params::f64_in(
        p,
        "~rotation_scale_rad_per_s_per_n_m",
        s.rotation_scale_rad_per_s_per_n_m,
        0.0,
        1000.0,
    )?;
    let law_default = match s.rotation_law {
        RotationLaw::ThesisEuler => "thesis_euler",
        RotationLaw::So3 => "so3",
    };
    let law = params::string(p, "~rotation_law", law_default)?;
    s.rotation_law = match law.as_str() {
        "so3" => RotationLaw::So3,
        "thesis_euler" => RotationLaw::ThesisEuler,
        other => {
            return Err(Error::invalid(
                "~rotation_law",
                format!("{other:?}"),
                "one of [\"so3\", \"thesis_euler\"]",
            ));
        }
    };
    let band_m = params::f64_in(p, "~hysteresis_band_m", 0.0, 0.0, 0.1)?;
    let band_deg = params::f64_in(p, "~hysteresis_band_deg", 0.0, 0.0, 30.0)?;
    if band_m > 0.0 || band_deg > 0.0 {
        s.boundary = Boundary::Hysteresis {
            band_m,
            band_rad: band_deg.to_radians(),
        };
    }
    s.guidance.stiffness_n_per_m = params::f64_in(
        p,
        "~stiffness_n_per_m",
        s.guidance.stiffness_n_per_m,
        0.0,
        10_000.0,
    )?;
    s.guidance.max_force_n = params::f64_in(p, "~max_force_n", s.guidance.max_force_n, 0.0, 100.0)?;
    s.watchdog = WatchdogSettings {
        stale_after_s: params::f64_in(p, "~stale_after_s", s.watchdog.stale_after_s, 1e-4, 10.0)?,
    };
    let l = s.limits;
    s.limits = MotionLimits {
        max_linear_velocity_m_per_s: params::optional_limit(
            p,
            "~max_linear_velocity_m_per_s",
            l.max_linear_velocity_m_per_s,
            10.0,
        )?,
        max_linear_acceleration_m_per_s2: params::optional_limit(
            p,
            "~max_linear_acceleration_m_per_s2",
            l.max_linear_acceleration_m_per_s2,
            1000.0,
        )?,
        max_angular_velocity_rad_per_s: params::optional_limit(
            p,
            "~max_angular_velocity_rad_per_s",
            l.max_angular_velocity_rad_per_s,
            100.0,
        )?,
        max_angular_acceleration_rad_per_s2: params::optional_limit(
            p,
            "~max_angular_acceleration_rad_per_s2",
            l.max_angular_acceleration_rad_per_s2,
            10_000.0,
        )?,
    };
    s.validate()?;
    Ok(s)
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

/// A change of the watchdog's state, to be logged once.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum WatchdogEvent {
    /// The controller started holding the follower and zeroing the wrench.
    Holding(Fault),
    /// Fresh, valid samples are flowing again: the controller re-anchored and resumed.
    Resumed,
}

impl std::fmt::Display for WatchdogEvent {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Self::Holding(fault) => write!(
                f,
                "watchdog: {fault}: holding the follower reference and zeroing the leader wrench"
            ),
            Self::Resumed => {
                f.write_str("watchdog: fresh leader samples again: re-anchored, control resumed")
            }
        }
    }
}

/// What the modes line says of a command: the translation and rotation modes and the fault's
/// name. Equal keys make equal lines, so a loop compares keys each cycle (no allocation) and
/// formats the line only when the key changes.
pub type ModesKey = (Mode, Mode, Option<&'static str>);

/// The [`ModesKey`] of a command.
#[must_use]
pub fn modes_key(command: &Command) -> ModesKey {
    (
        command.translation_mode,
        command.rotation_mode,
        command.diagnostics.fault.as_ref().map(Fault::name),
    )
}

/// The modes line, published when it changes: `translation=<mode> rotation=<mode>`, followed
/// by ` fault=<name>` while the controller holds.
#[must_use]
pub fn modes_line(command: &Command) -> String {
    let (translation, rotation, fault) = modes_key(command);
    let mut line = format!("translation={translation} rotation={rotation}");
    if let Some(fault) = fault {
        line.push_str(" fault=");
        line.push_str(fault);
    }
    line
}

/// One step's result.
#[derive(Debug, Clone, Copy)]
pub struct Step {
    /// The controller's output.
    pub command: Command,
    /// A watchdog state change to log, if any.
    pub event: Option<WatchdogEvent>,
}

/// The controller with its EW and placement, and the watchdog's state for logging.
pub struct CommanderCore {
    controller: Box<dyn Controller + Send>,
    ew: ErgonomicWorkspace,
    rotational: RotationalWorkspace,
    device_from_shoulder: Isometry3<f64>,
    holding: Option<&'static str>,
    started: bool,
    ew_checksum: String,
    ew_triangles: usize,
}

impl std::fmt::Debug for CommanderCore {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("CommanderCore")
            .field("ew_checksum", &self.ew_checksum)
            .field("ew_triangles", &self.ew_triangles)
            .field("rotational", &self.rotational)
            .field("device_from_shoulder", &self.device_from_shoulder)
            .field("holding", &self.holding)
            .finish_non_exhaustive()
    }
}

impl CommanderCore {
    /// Reads the EW file named by `params.ew_file` and builds the controller.
    ///
    /// # Errors
    ///
    /// [`Error::EwFile`] when the file is missing, unreadable or invalid (ew-query's message
    /// says which check failed), [`Error::Controller`] / [`Error::InvalidParameter`] for bad
    /// settings.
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

    /// Builds the controller around an EW already in memory.
    ///
    /// # Errors
    ///
    /// [`Error::Controller`] / [`Error::InvalidParameter`] for bad settings.
    pub fn with_workspace(params: &CommanderParams, ew: ErgonomicWorkspace) -> Result<Self, Error> {
        let controller = params
            .controller
            .build(&params.settings, &params.initial_reference)?;
        let rotational = RotationalWorkspace::symmetric_deg(params.rotational_half_width_deg)
            .map_err(|e| {
                Error::invalid(
                    "~rotational_half_width_deg",
                    params.rotational_half_width_deg,
                    e.to_string(),
                )
            })?;
        let ew_triangles = ew.triangles().len();
        let ew_checksum = ew_query::checksum_string(ew.vertices(), ew.triangles());
        Ok(Self {
            controller,
            ew,
            rotational,
            device_from_shoulder: params.device_from_shoulder,
            holding: None,
            started: false,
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

    /// Moves the EW with the operator's shoulder (Appendix E).
    pub fn set_device_from_shoulder(&mut self, device_from_shoulder: Isometry3<f64>) {
        self.device_from_shoulder = device_from_shoulder;
    }

    /// One control cycle of `dt_s` with a fresh sample, or without one (the watchdog counts).
    pub fn step(&mut self, sample: Option<&LeaderSample>, dt_s: f64) -> Step {
        let workspaces = Workspaces {
            translational: &self.ew,
            device_from_shoulder: self.device_from_shoulder,
            rotational: self.rotational,
        };
        let command = match sample {
            Some(s) => self.controller.step(s, &workspaces, dt_s),
            None => self.controller.step_without_sample(&workspaces, dt_s),
        };
        let now_holding = command.diagnostics.fault.as_ref().map(Fault::name);
        let event = match (self.holding, now_holding) {
            (None, Some(_)) => command.diagnostics.fault.map(WatchdogEvent::Holding),
            (Some(before), Some(now)) if before != now => {
                command.diagnostics.fault.map(WatchdogEvent::Holding)
            }
            (Some(_), None) => Some(WatchdogEvent::Resumed),
            (None, None) if !self.started => None,
            _ => None,
        };
        self.started = true;
        self.holding = now_holding;
        Step { command, event }
    }

    /// For the idle part of the cycle, after the command is published: warms the caches for the
    /// next step's EW query ([`Controller::prepare_next`]); changes no output.
    pub fn prepare_next(&mut self) {
        let workspaces = Workspaces {
            translational: &self.ew,
            device_from_shoulder: self.device_from_shoulder,
            rotational: self.rotational,
        };
        self.controller.prepare_next(&workspaces);
    }

    /// The current follower reference.
    #[must_use]
    pub fn follower_reference(&self) -> Isometry3<f64> {
        self.controller.follower_reference()
    }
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
    use nalgebra::Point3;

    use super::*;
    use crate::params::{MapParams, ParamValue};

    fn params() -> MapParams {
        MapParams::new()
            .with(
                "~ew_file",
                ParamValue::String("/nonexistent/ew.json".into()),
            )
            // Identity start so that positions compare directly.
            .with(
                "~initial_reference_xyz",
                ParamValue::List(vec![ParamValue::Double(0.0); 3]),
            )
            .with(
                "~initial_reference_rpy_deg",
                ParamValue::List(vec![ParamValue::Double(0.0); 3]),
            )
    }

    fn cube() -> ErgonomicWorkspace {
        let (v, t) = shapes::axis_aligned_box(
            Point3::new(-0.05, -0.05, -0.05),
            Point3::new(0.05, 0.05, 0.05),
        );
        ErgonomicWorkspace::from_mesh(v, t).unwrap()
    }

    fn msg(nanos: u64, x: f64) -> ([f64; 3], Stamp) {
        ([x, 0.0, 0.0], Stamp::from_nanos(nanos))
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
        let (xyz, q) = pose_fields(&p.initial_reference);
        assert_eq!(xyz, [0.5, 0.0, 0.5]);
        assert!((q[0].abs() - 1.0).abs() < 1e-12, "180° about x: {q:?}");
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

    #[test]
    fn overrides_reach_the_controller_settings() {
        let p = CommanderParams::from_source(
            &params()
                .with("~controller", ParamValue::String("proposed-thesis".into()))
                .with("~velocity_scale_m_per_s_per_n", ParamValue::Double(0.05))
                .with("~hysteresis_band_m", ParamValue::Double(0.003))
                .with("~max_linear_velocity_m_per_s", ParamValue::Double(0.1))
                .with("~stale_after_s", ParamValue::Double(0.05)),
        )
        .unwrap();
        assert_eq!(p.settings.rotation_law, RotationLaw::ThesisEuler);
        assert_eq!(p.settings.velocity_scale_m_per_s_per_n, 0.05);
        assert_eq!(
            p.settings.boundary,
            Boundary::Hysteresis {
                band_m: 0.003,
                band_rad: 0.0
            }
        );
        assert_eq!(p.settings.limits.max_linear_velocity_m_per_s, Some(0.1));
        assert_eq!(p.settings.watchdog.stale_after_s, 0.05);
        let e = CommanderParams::from_source(
            &params().with("~rotation_law", ParamValue::String("quat".into())),
        )
        .unwrap_err();
        assert!(e.to_string().contains("~rotation_law"), "{e}");
    }

    /// The `k`-th leader message of a 1 kHz stream, at `x` on the x axis, through the gate.
    fn accepted(input: &mut LeaderInput, k: u64, x: f64) -> LeaderSample {
        let stamp = Stamp::from_nanos(1_000_000_000 + k * 1_000_000);
        let m = PoseInput {
            stamp,
            frame_id: "leader_base",
            position_m: [x, 0.0, 0.0],
            orientation_xyzw: [0.0, 0.0, 0.0, 1.0],
        };
        input.accept(&m, stamp).unwrap().1
    }

    #[test]
    fn pose_mode_follows_the_leader_and_the_watchdog_holds_then_resumes() {
        let p = CommanderParams::from_source(&params()).unwrap();
        let mut core = CommanderCore::with_workspace(&p, cube()).unwrap();
        let mut input = LeaderInput::new(p.gate_settings());
        let dt = 1e-3;
        let mut sample = |nanos, x| {
            let (position_m, stamp) = msg(nanos, x);
            let m = PoseInput {
                stamp,
                frame_id: "leader_base",
                position_m,
                orientation_xyzw: [0.0, 0.0, 0.0, 1.0],
            };
            input.accept(&m, stamp).unwrap().1
        };
        // Before any sample: held, and that is said once.
        let s = core.step(None, dt);
        assert_eq!(s.command.translation_mode, Mode::Held);
        assert!(matches!(
            s.event,
            Some(WatchdogEvent::Holding(Fault::NoSample))
        ));
        assert_eq!(
            modes_line(&s.command),
            "translation=held rotation=held fault=no_sample"
        );
        assert!(core.step(None, dt).event.is_none(), "said once");
        // Samples 1 ms apart, moving 0.1 mm each: 1:1 after the anchoring sample.
        let first = core.step(Some(&sample(1_000_000_000, 0.0)), dt);
        assert_eq!(first.event, Some(WatchdogEvent::Resumed));
        let mut last = first;
        for i in 1..=10 {
            last = core.step(
                Some(&sample(1_000_000_000 + i * 1_000_000, i as f64 * 1e-4)),
                dt,
            );
            // The mode law is 1:1 at once; the output follows within the acceleration limit.
            assert!(
                (last
                    .command
                    .diagnostics
                    .desired_reference
                    .translation
                    .vector
                    .x
                    - i as f64 * 1e-4)
                    .abs()
                    < 1e-12
            );
        }
        for i in 11..=300 {
            last = core.step(Some(&sample(1_000_000_000 + i * 1_000_000, 1e-3)), dt);
        }
        assert_eq!(last.command.translation_mode, Mode::Pose);
        assert!((last.command.follower_reference.translation.vector.x - 1e-3).abs() < 1e-9);
        assert_eq!(last.command.leader_wrench.force_n.norm(), 0.0);
        // The leader goes silent: held after stale_after_s (20 ms), wrench zero, said once.
        let held_at = core.follower_reference();
        let mut events = Vec::new();
        for _ in 0..40 {
            let s = core.step(None, dt);
            events.extend(s.event);
            if s.command.diagnostics.fault.is_some() {
                assert_eq!(s.command.leader_wrench.force_n.norm(), 0.0);
                assert_eq!(s.command.follower_reference, held_at);
            }
        }
        assert_eq!(events.len(), 1, "{events:?}");
        assert!(
            events[0]
                .to_string()
                .starts_with("watchdog: no fresh leader sample for 2"),
            "{}",
            events[0]
        );
        // It comes back somewhere else: re-anchored, no jump.
        let back = core.step(Some(&sample(2_000_000_000, 0.02)), dt);
        assert_eq!(back.event, Some(WatchdogEvent::Resumed));
        assert_eq!(back.command.follower_reference, held_at);
    }

    #[test]
    fn each_reference_reflects_the_sample_of_its_own_step() {
        // The latency probe's premise: in pose mode the k-th step's reference holds the k-th
        // sample. At a steady 1 mm/s ramp (within every default limit once moving).
        let p = CommanderParams::from_source(&params()).unwrap();
        let mut core = CommanderCore::with_workspace(&p, cube()).unwrap();
        let mut input = LeaderInput::new(p.gate_settings());
        let mut lag_free_steps = 0;
        for k in 0..1000_u64 {
            let x = if k < 100 {
                0.0
            } else {
                (k - 100) as f64 * 1e-6
            };
            let sample = accepted(&mut input, k, x);
            let out = core
                .step(Some(&sample), 1e-3)
                .command
                .follower_reference
                .translation
                .vector
                .x;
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
    fn the_idle_time_warm_up_changes_no_output() {
        // Two cores on the same samples, one warming the caches after every step: a path out of
        // the cube and back, with a gap the watchdog reports.
        let p = CommanderParams::from_source(&params()).unwrap();
        let mut plain = CommanderCore::with_workspace(&p, cube()).unwrap();
        let mut warmed = CommanderCore::with_workspace(&p, cube()).unwrap();
        let mut input = LeaderInput::new(p.gate_settings());
        let mut outside = 0;
        for k in 0..600_u64 {
            let x = 0.3 * (k as f64 * 0.01).sin();
            let sample = accepted(&mut input, k, x);
            let sample = (!(300..340).contains(&k)).then_some(sample);
            let a = plain.step(sample.as_ref(), 1e-3);
            let b = warmed.step(sample.as_ref(), 1e-3);
            assert_eq!(a.command, b.command, "step {k}");
            assert_eq!(a.event, b.event, "step {k}");
            outside += usize::from(a.command.translation_mode == Mode::Velocity);
            warmed.prepare_next();
        }
        assert!(outside > 100, "{outside} steps outside");
    }

    #[test]
    fn moving_the_shoulder_moves_the_ew() {
        // Appendix E: the same handle position, inside the cube, is 6 cm outside it once the
        // shoulder (the cube's centre) moves 11 cm along -x.
        let p = CommanderParams::from_source(&params()).unwrap();
        let mut core = CommanderCore::with_workspace(&p, cube()).unwrap();
        let mut input = LeaderInput::new(p.gate_settings());
        let mut step = |core: &mut CommanderCore, k: u64| {
            let s = accepted(&mut input, k, 0.0);
            core.step(Some(&s), 1e-3).command
        };
        assert_eq!(step(&mut core, 0).translation_mode, Mode::Pose);
        core.set_device_from_shoulder(Isometry3::translation(-0.11, 0.0, 0.0));
        let mut c = step(&mut core, 1);
        for k in 2..200 {
            c = step(&mut core, k);
        }
        assert_eq!(c.translation_mode, Mode::Velocity);
        assert!(
            (c.leader_wrench.force_n.x + 6.0).abs() < 1e-6,
            "{:?}",
            c.leader_wrench
        );
    }

    #[test]
    fn outside_the_ew_the_wrench_pulls_back() {
        let p = CommanderParams::from_source(&params()).unwrap();
        let mut core = CommanderCore::with_workspace(&p, cube()).unwrap();
        let mut input = LeaderInput::new(p.gate_settings());
        let mut last = None;
        for i in 0..200_u64 {
            let x = if i < 10 { 0.0 } else { 0.08 };
            let s = accepted(&mut input, i, x);
            last = Some(core.step(Some(&s), 1e-3));
        }
        let c = last.unwrap().command;
        assert_eq!(c.translation_mode, Mode::Velocity);
        // 3 cm past the +x face at 100 N/m: 3 N back along −x once the slew limit has settled.
        assert!(
            (c.leader_wrench.force_n.x + 3.0).abs() < 1e-6,
            "{:?}",
            c.leader_wrench
        );
        assert!(c.diagnostics.commanded_velocity_m_per_s.x > 0.0);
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
