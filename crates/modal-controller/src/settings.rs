//! Settings of the controllers, each default documented where it is declared.

use haptics::GuidanceSettings;

use crate::error::{ControllerError, non_negative, optional_positive, positive};

/// How rotations are represented and composed in the multimodal controller.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
#[cfg_attr(
    feature = "serde",
    derive(serde::Serialize, serde::Deserialize),
    serde(rename_all = "snake_case")
)]
pub enum RotationLaw {
    /// Rotations composed on SO(3) (unit quaternions): `R_ref = R_t R_h C` in pose mode, with
    /// `R_t` the accumulated rotation offset and `C` the constant handle-to-tool alignment; in
    /// velocity mode `R_ref ← exp(R_t ω Δt) R_ref` and `R_t ← exp(R_t ω Δt) R_t`. Agrees with
    /// [`RotationLaw::ThesisEuler`] for rotation about one axis. The default.
    #[default]
    So3,
    /// Exactly Fig. 4: rotation vectors of Euler angles `(pitch x, roll y, yaw z)` are added
    /// (`r_ref = r_h + r_offset`, `r_offset += Δr`) and `R_t` is the matrix of `r_offset`.
    /// Exact only for rotation about one axis (the thesis's task used yaw only).
    ThesisEuler,
}

/// When a channel switches between pose and velocity mode.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
#[cfg_attr(
    feature = "serde",
    derive(serde::Serialize, serde::Deserialize),
    serde(rename_all = "snake_case")
)]
pub enum Boundary {
    /// At the EW boundary itself, as the thesis does (the mode flickers when the handle rests
    /// on the boundary). The default, so that the thesis's behaviour is reproduced.
    #[default]
    Sharp,
    /// A hysteresis band against the flicker: pose → velocity only once the handle is more than
    /// `band_m` outside the EW (more than `band_rad` past the rotational box on some axis);
    /// velocity → pose when it is back inside. Inside the band the guidance force is still
    /// rendered, so the force stays continuous. Suggested: 3 mm (the bubble technique's
    /// hysteresis) and 1° (0.0175 rad).
    Hysteresis {
        /// Translational band, m (finite, `>= 0`).
        band_m: f64,
        /// Rotational band, rad (finite, `>= 0`).
        band_rad: f64,
    },
}

/// What the pose law does in the cycle a channel enters pose mode.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
#[cfg_attr(
    feature = "serde",
    derive(serde::Serialize, serde::Deserialize),
    serde(rename_all = "snake_case")
)]
pub enum ModeSwitch {
    /// Bumpless transfer: the channel re-anchors to the current handle pose, so the reference
    /// does not move in the switching cycle (no increment from outside the EW is passed on).
    /// The default.
    #[default]
    Bumpless,
    /// No re-anchoring, as the thesis. Translation: Fig. 4's first pose-mode increment
    /// `p_h,t − p_h,t−1` is taken from the last velocity-mode sample, which moves the reference
    /// by that increment. Rotation: the pose law `r_ref = r_h + r_offset` with the accumulated
    /// offset (the specification's reading of Fig. 4), which moves the reference by the
    /// handle's rotation between leaving and re-entering the box (about one sample's rotation
    /// at a sharp boundary).
    Thesis,
}

/// How the translational EW is queried each cycle.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
#[cfg_attr(
    feature = "serde",
    derive(serde::Serialize, serde::Deserialize),
    serde(rename_all = "snake_case")
)]
pub enum EwQueryPolicy {
    /// An exact query every cycle; [`crate::Diagnostics::ew_query`] is always set. The default.
    #[default]
    EveryCycle,
    /// Skip the query while the handle is provably inside the EW. The distance to the EW
    /// surface is 1-Lipschitz, so a point (in the shoulder frame, where the EW is rigid) within
    /// `|sd|` of the last queried point, which was inside at signed distance `sd < 0`, is
    /// inside too. The mode (pose) and the force (zero) are exactly those of a query; only
    /// [`crate::Diagnostics::ew_query`] is `None` on skipped cycles. Deep inside the EW the
    /// closest-point search is the slowest (see `docs/BENCHMARKS.md`), and there it is not
    /// needed. The bound is keyed to the EW's address and size, so passing another EW
    /// re-queries.
    SkipWhileProvablyInside,
}

/// Limits on the follower reference (not on the mode law's desired reference: the output
/// tracks the desired reference within these limits and catches up, so pose mode stays 1:1).
/// `None` disables a limit.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(
    feature = "serde",
    derive(serde::Serialize, serde::Deserialize),
    serde(default, deny_unknown_fields)
)]
pub struct MotionLimits {
    /// Maximum linear speed. Default `Some(0.25)` m/s, the reduced speed of collaborative
    /// operation (ISO 10218-1).
    pub max_linear_velocity_m_per_s: Option<f64>,
    /// Maximum linear acceleration. Default `Some(2.5)` m/s² (0 to 0.25 m/s in 0.1 s): jerky
    /// starts and stops trip the iiwa's FRI limits (lbr_fri_ros2_stack#245, jog_arm#89).
    pub max_linear_acceleration_m_per_s2: Option<f64>,
    /// Maximum angular speed. Default `Some(1.0)` rad/s (MoveIt Servo's rotational scale is 0.8).
    pub max_angular_velocity_rad_per_s: Option<f64>,
    /// Maximum angular acceleration. Default `Some(10.0)` rad/s² (0 to 1 rad/s in 0.1 s).
    pub max_angular_acceleration_rad_per_s2: Option<f64>,
}

impl Default for MotionLimits {
    fn default() -> Self {
        Self {
            max_linear_velocity_m_per_s: Some(0.25),
            max_linear_acceleration_m_per_s2: Some(2.5),
            max_angular_velocity_rad_per_s: Some(1.0),
            max_angular_acceleration_rad_per_s2: Some(10.0),
        }
    }
}

impl MotionLimits {
    /// No limits (the thesis).
    #[must_use]
    pub fn none() -> Self {
        Self {
            max_linear_velocity_m_per_s: None,
            max_linear_acceleration_m_per_s2: None,
            max_angular_velocity_rad_per_s: None,
            max_angular_acceleration_rad_per_s2: None,
        }
    }

    pub(crate) fn is_none(&self) -> bool {
        *self == Self::none()
    }

    /// Checks every field.
    ///
    /// # Errors
    ///
    /// [`ControllerError::InvalidSetting`] naming the first limit that is not finite and `> 0`.
    pub fn validate(&self) -> Result<(), ControllerError> {
        optional_positive(
            "limits.max_linear_velocity_m_per_s",
            self.max_linear_velocity_m_per_s,
        )?;
        optional_positive(
            "limits.max_linear_acceleration_m_per_s2",
            self.max_linear_acceleration_m_per_s2,
        )?;
        optional_positive(
            "limits.max_angular_velocity_rad_per_s",
            self.max_angular_velocity_rad_per_s,
        )?;
        optional_positive(
            "limits.max_angular_acceleration_rad_per_s2",
            self.max_angular_acceleration_rad_per_s2,
        )
    }
}

/// The watchdog on the leader samples.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(
    feature = "serde",
    derive(serde::Serialize, serde::Deserialize),
    serde(default, deny_unknown_fields)
)]
pub struct WatchdogSettings {
    /// A sample counts as stale when no fresh one (a later timestamp) arrived for this long in
    /// controller time (the sum of `dt_s`); `dt_s` above it is rejected too. Default 0.02 s:
    /// 20 periods at 1 kHz, 80 at 4 kHz; a follower at the 0.25 m/s limit moves 5 mm in it.
    /// (MoveIt Servo's `incoming_command_timeout` is 0.1 s for a 100 Hz loop.)
    pub stale_after_s: f64,
}

impl Default for WatchdogSettings {
    fn default() -> Self {
        Self {
            stale_after_s: 0.02,
        }
    }
}

impl WatchdogSettings {
    /// Checks the field.
    ///
    /// # Errors
    ///
    /// [`ControllerError::InvalidSetting`] unless `stale_after_s` is finite and `> 0`.
    pub fn validate(&self) -> Result<(), ControllerError> {
        positive("watchdog.stale_after_s", self.stale_after_s)
    }
}

/// Settings of [`crate::MultimodalController`].
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(
    feature = "serde",
    derive(serde::Serialize, serde::Deserialize),
    serde(default, deny_unknown_fields)
)]
pub struct MultimodalSettings {
    /// `s_p` of the velocity law `ṗ_ref = −s_p f_h` (the thesis gives no value). Default
    /// 0.02 m/(N·s): the sigma.7's 12 N force limit maps to 0.24 m/s, just under the 0.25 m/s
    /// collaborative speed; 1 cm past the EW (1 N at 100 N/m) gives 2 cm/s, 5 cm gives 10 cm/s.
    pub velocity_scale_m_per_s_per_n: f64,
    /// `s_r` of `ṙ_ref = −s_r t_h` (no value in the thesis). Default 2.5 rad/(N·m·s): the
    /// 0.2 N·m torque limit maps to 0.5 rad/s (29°/s); 10° past the box (0.087 N·m at
    /// 0.5 N·m/rad) gives 0.22 rad/s.
    pub rotation_scale_rad_per_s_per_n_m: f64,
    /// How rotations are composed. Default [`RotationLaw::So3`].
    pub rotation_law: RotationLaw,
    /// Mode switching at the EW boundary. Default [`Boundary::Sharp`] (the thesis).
    pub boundary: Boundary,
    /// The pose law on entering pose mode. Default [`ModeSwitch::Bumpless`].
    pub mode_switch: ModeSwitch,
    /// The haptic guidance (spring, box torque, damping, saturation, slew, passivity).
    /// Default [`GuidanceSettings::default`] (sigma.7).
    pub guidance: GuidanceSettings,
    /// Follower reference limits. Default [`MotionLimits::default`].
    pub limits: MotionLimits,
    /// The sample watchdog. Default [`WatchdogSettings::default`].
    pub watchdog: WatchdogSettings,
    /// How the translational EW is queried. Default [`EwQueryPolicy::EveryCycle`].
    pub ew_query: EwQueryPolicy,
    /// Cut-off of the first-order low-pass on the finite-difference handle velocity that feeds
    /// damping and the passivity observer. Default 50 Hz (the sigma.7's 1.5 µm resolution
    /// differentiated at 4 kHz is 6 mm/s of quantisation noise).
    pub velocity_filter_cutoff_hz: f64,
}

impl Default for MultimodalSettings {
    fn default() -> Self {
        Self {
            velocity_scale_m_per_s_per_n: 0.02,
            rotation_scale_rad_per_s_per_n_m: 2.5,
            rotation_law: RotationLaw::So3,
            boundary: Boundary::Sharp,
            mode_switch: ModeSwitch::Bumpless,
            guidance: GuidanceSettings::default(),
            limits: MotionLimits::default(),
            watchdog: WatchdogSettings::default(),
            ew_query: EwQueryPolicy::EveryCycle,
            velocity_filter_cutoff_hz: 50.0,
        }
    }
}

impl MultimodalSettings {
    /// Fig. 4 as published: Euler-vector rotations, sharp boundary, the thesis's first
    /// pose-mode increment, the bare spring (saturated at the device limits, which its
    /// 100 N/m never reaches), no follower limits. The watchdog and the NaN guard stay on: they
    /// change nothing while the data are good.
    #[must_use]
    pub fn thesis() -> Self {
        Self {
            rotation_law: RotationLaw::ThesisEuler,
            boundary: Boundary::Sharp,
            mode_switch: ModeSwitch::Thesis,
            guidance: GuidanceSettings::thesis(),
            limits: MotionLimits::none(),
            ..Self::default()
        }
    }

    /// Checks every field.
    ///
    /// # Errors
    ///
    /// [`ControllerError::InvalidSetting`] or [`ControllerError::Guidance`] naming the first
    /// field out of range.
    pub fn validate(&self) -> Result<(), ControllerError> {
        non_negative(
            "velocity_scale_m_per_s_per_n",
            self.velocity_scale_m_per_s_per_n,
        )?;
        non_negative(
            "rotation_scale_rad_per_s_per_n_m",
            self.rotation_scale_rad_per_s_per_n_m,
        )?;
        if let Boundary::Hysteresis { band_m, band_rad } = self.boundary {
            non_negative("boundary.band_m", band_m)?;
            non_negative("boundary.band_rad", band_rad)?;
        }
        self.guidance.validate()?;
        self.limits.validate()?;
        self.watchdog.validate()?;
        positive("velocity_filter_cutoff_hz", self.velocity_filter_cutoff_hz)
    }
}

/// Settings of the pose–pose baselines ([`crate::ConventionalController`],
/// [`crate::ClutchController`]).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
#[cfg_attr(
    feature = "serde",
    derive(serde::Serialize, serde::Deserialize),
    serde(default, deny_unknown_fields)
)]
pub struct BaselineSettings {
    /// Follower reference limits. Default [`MotionLimits::default`]; the thesis's conventional
    /// controller had none ([`BaselineSettings::thesis`]).
    pub limits: MotionLimits,
    /// The sample watchdog. Default [`WatchdogSettings::default`].
    pub watchdog: WatchdogSettings,
}

impl BaselineSettings {
    /// The thesis's conventional controller: exactly 1:1, no limits.
    #[must_use]
    pub fn thesis() -> Self {
        Self {
            limits: MotionLimits::none(),
            watchdog: WatchdogSettings::default(),
        }
    }

    /// Checks every field.
    ///
    /// # Errors
    ///
    /// [`ControllerError::InvalidSetting`] naming the first field out of range.
    pub fn validate(&self) -> Result<(), ControllerError> {
        self.limits.validate()?;
        self.watchdog.validate()
    }
}

impl From<&MultimodalSettings> for BaselineSettings {
    /// The parts of the multimodal settings the baselines share: `limits` and `watchdog`.
    fn from(settings: &MultimodalSettings) -> Self {
        Self {
            limits: settings.limits,
            watchdog: settings.watchdog,
        }
    }
}
