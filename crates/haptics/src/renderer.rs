//! The guidance renderer: spring and box torque, damping, passivity, saturation, slew limit.

use nalgebra::Vector3;

use crate::error::{HapticsError, non_negative, positive};
use crate::laws::{saturate, saturated_spring_energy_j, slew_limit};
use crate::passivity::{PassivityPort, PassivitySettings};
use crate::wrench::Wrench;

/// Every gain and limit of the guidance renderer.
///
/// [`Default`] is the sigma.7 configuration documented at each field; [`GuidanceSettings::thesis`]
/// is the thesis's bare spring (no damping, no slew limit, no passivity layer), still saturated
/// to the device limits.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(
    feature = "serde",
    derive(serde::Serialize, serde::Deserialize),
    serde(default, deny_unknown_fields)
)]
pub struct GuidanceSettings {
    /// Translational spring stiffness `k` of eq. B.2. Default 100 N/m, the thesis's value
    /// ("just felt at the boundary"); 2.5 % of the sigma.7's 4000 N/m.
    pub stiffness_n_per_m: f64,
    /// Rotational box stiffness `k_t` of eqs. B.3–B.5 (the thesis gives no value). Default
    /// 0.5 N·m/rad: half the sigma.7's maximum angular stiffness in CHAI3D's table (1 N·m/rad),
    /// Sai2's convention of half the device maximum; the 0.2 N·m torque limit is then reached
    /// 23° beyond the ±15° box, near the end of the handle's comfortable range.
    pub rotational_stiffness_n_m_per_rad: f64,
    /// Damping along the spring direction while outside the EW, `f_d = −b (v·n̂) n̂`
    /// (motion along the boundary is not resisted). Default 0 N·s/m (the thesis has none).
    pub damping_n_s_per_m: f64,
    /// Damping of the rotation rate on the axes outside the box. Default 0 N·m·s/rad.
    pub rotational_damping_n_m_s_per_rad: f64,
    /// Saturation of the force's norm. Default 12 N: CHAI3D's `m_maxLinearForce` for the sigma.7
    /// (the maker's continuous 20 N is not what CHAI3D applications are allowed to send).
    pub max_force_n: f64,
    /// Saturation of the torque's norm. Default 0.2 N·m: CHAI3D's `m_maxAngularTorque`.
    pub max_torque_n_m: f64,
    /// Force-rate (slew) limit on the rendered force's change. Default `Some(200)` N/s: a
    /// 100 N/m spring under a hand moving at 1 m/s changes by 100 N/s and passes untouched; a
    /// step (the EW moved by a camera jump, a fault cleared) is spread over tens of milliseconds.
    /// `None` disables it.
    pub max_force_rate_n_per_s: Option<f64>,
    /// Torque-rate limit. Default `Some(5)` N·m/s (0.2 N·m in 40 ms). `None` disables it.
    pub max_torque_rate_n_m_per_s: Option<f64>,
    /// The time-domain passivity observer/controller. Default `None` (off): the thesis's 100 N/m
    /// spring sampled at 1 kHz needs `b > kT/2 = 0.05 N·s/m`, which any device's friction gives;
    /// switch it on when the EW anchor moves (live shoulder tracking) or stiffness is raised.
    pub passivity: Option<PassivitySettings>,
}

impl Default for GuidanceSettings {
    fn default() -> Self {
        Self {
            stiffness_n_per_m: 100.0,
            rotational_stiffness_n_m_per_rad: 0.5,
            damping_n_s_per_m: 0.0,
            rotational_damping_n_m_s_per_rad: 0.0,
            max_force_n: 12.0,
            max_torque_n_m: 0.2,
            max_force_rate_n_per_s: Some(200.0),
            max_torque_rate_n_m_per_s: Some(5.0),
            passivity: None,
        }
    }
}

impl GuidanceSettings {
    /// The thesis's guidance: `k = 100 N/m`, `k_t = 0.5 N·m/rad` (our choice, the thesis gives
    /// none), no damping, no slew limit, no passivity layer; saturated to the sigma.7 limits,
    /// which the 100 N/m spring never reaches inside the device's 75 mm workspace radius.
    #[must_use]
    pub fn thesis() -> Self {
        Self {
            max_force_rate_n_per_s: None,
            max_torque_rate_n_m_per_s: None,
            ..Self::default()
        }
    }

    /// Checks every field.
    ///
    /// # Errors
    ///
    /// [`HapticsError::InvalidSetting`] naming the first field out of range: gains must be
    /// finite and `>= 0`, limits and rates finite and `> 0`.
    pub fn validate(&self) -> Result<(), HapticsError> {
        non_negative("stiffness_n_per_m", self.stiffness_n_per_m)?;
        non_negative(
            "rotational_stiffness_n_m_per_rad",
            self.rotational_stiffness_n_m_per_rad,
        )?;
        non_negative("damping_n_s_per_m", self.damping_n_s_per_m)?;
        non_negative(
            "rotational_damping_n_m_s_per_rad",
            self.rotational_damping_n_m_s_per_rad,
        )?;
        positive("max_force_n", self.max_force_n)?;
        positive("max_torque_n_m", self.max_torque_n_m)?;
        if let Some(rate) = self.max_force_rate_n_per_s {
            positive("max_force_rate_n_per_s", rate)?;
        }
        if let Some(rate) = self.max_torque_rate_n_m_per_s {
            positive("max_torque_rate_n_m_per_s", rate)?;
        }
        if let Some(passivity) = &self.passivity {
            passivity.validate()?;
        }
        Ok(())
    }
}

/// What the renderer needs each cycle, all in the leader device's frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GuidanceInput {
    /// `d = p_closest − p`: from the handle to the closest point of the EW surface; zero inside.
    pub position_error_m: Vector3<f64>,
    /// `r_bound − r` per axis (pitch about x, roll about y, yaw about z), with `r_bound` the
    /// nearest violated bound; zero on the axes inside the box.
    pub rotation_error_rad: Vector3<f64>,
    /// The handle's linear velocity (for damping and passivity).
    pub velocity_m_per_s: Vector3<f64>,
    /// The rate of the handle's rotation angles (for damping and passivity).
    pub rotation_rate_rad_per_s: Vector3<f64>,
}

impl GuidanceInput {
    /// Zero errors and velocities: the handle inside the EW, at rest.
    #[must_use]
    pub fn inside() -> Self {
        Self {
            position_error_m: Vector3::zeros(),
            rotation_error_rad: Vector3::zeros(),
            velocity_m_per_s: Vector3::zeros(),
            rotation_rate_rad_per_s: Vector3::zeros(),
        }
    }

    fn is_finite(&self) -> bool {
        self.position_error_m.iter().all(|x| x.is_finite())
            && self.rotation_error_rad.iter().all(|x| x.is_finite())
            && self.velocity_m_per_s.iter().all(|x| x.is_finite())
            && self.rotation_rate_rad_per_s.iter().all(|x| x.is_finite())
    }
}

/// Which limits acted this cycle.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct LimitsActive {
    /// The force was scaled down to `max_force_n`.
    pub force_saturated: bool,
    /// The torque was scaled down to `max_torque_n_m`.
    pub torque_saturated: bool,
    /// The force's change was limited by `max_force_rate_n_per_s`.
    pub force_slew_limited: bool,
    /// The torque's change was limited by `max_torque_rate_n_m_per_s`.
    pub torque_slew_limited: bool,
    /// The input (or the time step) was not finite or not positive: zero was rendered.
    pub input_rejected: bool,
}

/// The passivity layer's state after this cycle (all zero when it is off).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct PassivityReport {
    /// Observed energy `W − U` of the translational port, J (negative: active).
    pub observed_energy_j: f64,
    /// Damping injected on the translational port this cycle, N·s/m.
    pub damping_n_s_per_m: f64,
    /// Observed energy of the rotational port, J.
    pub observed_rotational_energy_j: f64,
    /// Damping injected on the rotational port this cycle, N·m·s/rad.
    pub rotational_damping_n_m_s_per_rad: f64,
}

/// One cycle's output.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Rendered {
    /// What to send to the leader device: finite, within the saturation limits, slew-limited.
    pub wrench: Wrench,
    /// The spring force alone, `k d` saturated to `max_force_n` (no damping, passivity or slew):
    /// the force the operator holds against, which the velocity law scales.
    pub spring_force_n: Vector3<f64>,
    /// The box torque alone, `k_t (r_bound − r)` saturated to `max_torque_n_m`.
    pub box_torque_n_m: Vector3<f64>,
    /// Which limits acted.
    pub limits: LimitsActive,
    /// The passivity layer's state.
    pub passivity: PassivityReport,
}

/// The stateful guidance renderer (previous wrench for the slew limit, passivity observers).
///
/// # Examples
///
/// ```
/// use haptics::{GuidanceInput, GuidanceSettings, Renderer, nalgebra::Vector3};
/// let mut renderer = Renderer::new(GuidanceSettings::thesis())?;
/// let input = GuidanceInput { position_error_m: Vector3::new(0.0, 0.0, -0.03), ..GuidanceInput::inside() };
/// let out = renderer.render(&input, 1e-3);
/// assert!((out.wrench.force_n - Vector3::new(0.0, 0.0, -3.0)).norm() < 1e-12);
/// # Ok::<(), haptics::HapticsError>(())
/// ```
#[derive(Debug, Clone)]
pub struct Renderer {
    settings: GuidanceSettings,
    previous: Wrench,
    translation_port: PassivityPort,
    rotation_port: PassivityPort,
}

impl Renderer {
    /// A renderer at rest (previous wrench zero).
    ///
    /// # Errors
    ///
    /// [`HapticsError::InvalidSetting`] if a setting is out of range ([`GuidanceSettings::validate`]).
    pub fn new(settings: GuidanceSettings) -> Result<Self, HapticsError> {
        settings.validate()?;
        Ok(Self {
            settings,
            previous: Wrench::zero(),
            translation_port: PassivityPort::new(),
            rotation_port: PassivityPort::new(),
        })
    }

    /// The settings in use.
    #[must_use]
    pub fn settings(&self) -> &GuidanceSettings {
        &self.settings
    }

    /// Takes new settings at a cycle boundary, keeping the state (the previous wrench the slew
    /// limit starts from, the passivity observers), so the wrench stays continuous.
    ///
    /// # Errors
    ///
    /// [`HapticsError::InvalidSetting`] if a setting is out of range (the renderer is unchanged).
    pub fn set_settings(&mut self, settings: GuidanceSettings) -> Result<(), HapticsError> {
        settings.validate()?;
        self.settings = settings;
        Ok(())
    }

    /// The wrench rendered last cycle.
    #[must_use]
    pub fn previous(&self) -> Wrench {
        self.previous
    }

    /// Forgets the state: the next cycle slews from zero and the passivity observers restart.
    /// Call it when the device output was zeroed (a fault) so no step follows the recovery.
    pub fn reset(&mut self) {
        self.previous = Wrench::zero();
        self.translation_port.reset();
        self.rotation_port.reset();
    }

    /// Renders one cycle of period `dt_s`.
    ///
    /// Order: spring + damping → passivity controller → saturation → slew limit; the passivity
    /// observer books the wrench actually sent. A non-finite input or a `dt_s` that is not
    /// finite and positive renders zero and resets the renderer ([`LimitsActive::input_rejected`]).
    pub fn render(&mut self, input: &GuidanceInput, dt_s: f64) -> Rendered {
        if !input.is_finite() || !dt_s.is_finite() || dt_s <= 0.0 {
            self.reset();
            return Rendered {
                wrench: Wrench::zero(),
                spring_force_n: Vector3::zeros(),
                box_torque_n_m: Vector3::zeros(),
                limits: LimitsActive {
                    input_rejected: true,
                    ..LimitsActive::default()
                },
                passivity: PassivityReport::default(),
            };
        }
        let s = &self.settings;
        let mut limits = LimitsActive::default();

        // Springs (eq. B.2 and the corrected eqs. B.3–B.5).
        let spring_raw = input.position_error_m * s.stiffness_n_per_m;
        let torque_raw = input.rotation_error_rad * s.rotational_stiffness_n_m_per_rad;
        let (spring_force_n, _) = saturate(&spring_raw, s.max_force_n);
        let (box_torque_n_m, _) = saturate(&torque_raw, s.max_torque_n_m);

        // Damping along the spring direction, on the violated rotation axes.
        let mut force = spring_raw;
        if s.damping_n_s_per_m > 0.0 {
            if let Some(n) = input.position_error_m.try_normalize(1e-12) {
                force -= n * (s.damping_n_s_per_m * input.velocity_m_per_s.dot(&n));
            }
        }
        let mut torque = torque_raw;
        if s.rotational_damping_n_m_s_per_rad > 0.0 {
            for i in 0..3 {
                if input.rotation_error_rad[i] != 0.0 {
                    torque[i] -=
                        s.rotational_damping_n_m_s_per_rad * input.rotation_rate_rad_per_s[i];
                }
            }
        }

        // Passivity controller (on the nominal wrench).
        let mut passivity = PassivityReport::default();
        let stored_t = saturated_spring_energy_j(
            input.position_error_m.norm(),
            s.stiffness_n_per_m,
            s.max_force_n,
        );
        let stored_r = saturated_spring_energy_j(
            input.rotation_error_rad.norm(),
            s.rotational_stiffness_n_m_per_rad,
            s.max_torque_n_m,
        );
        if let Some(p) = &s.passivity {
            let (nominal_force, _) = saturate(&force, s.max_force_n);
            passivity.damping_n_s_per_m = self.translation_port.damping(
                &nominal_force,
                &input.velocity_m_per_s,
                stored_t,
                dt_s,
                p.max_damping_n_s_per_m,
                p.min_speed_m_per_s,
            );
            force -= input.velocity_m_per_s * passivity.damping_n_s_per_m;
            let (nominal_torque, _) = saturate(&torque, s.max_torque_n_m);
            passivity.rotational_damping_n_m_s_per_rad = self.rotation_port.damping(
                &nominal_torque,
                &input.rotation_rate_rad_per_s,
                stored_r,
                dt_s,
                p.max_rotational_damping_n_m_s_per_rad,
                p.min_rotation_rate_rad_per_s,
            );
            torque -= input.rotation_rate_rad_per_s * passivity.rotational_damping_n_m_s_per_rad;
        }

        // Saturation, then slew limit (the slewed value lies between two saturated ones).
        let (force, sat_f) = saturate(&force, s.max_force_n);
        let (torque, sat_t) = saturate(&torque, s.max_torque_n_m);
        limits.force_saturated = sat_f;
        limits.torque_saturated = sat_t;
        let force = match s.max_force_rate_n_per_s {
            Some(rate) => {
                let (f, limited) = slew_limit(&self.previous.force_n, &force, rate * dt_s);
                limits.force_slew_limited = limited;
                f
            }
            None => force,
        };
        let torque = match s.max_torque_rate_n_m_per_s {
            Some(rate) => {
                let (t, limited) = slew_limit(&self.previous.torque_n_m, &torque, rate * dt_s);
                limits.torque_slew_limited = limited;
                t
            }
            None => torque,
        };
        let wrench = Wrench {
            force_n: force,
            torque_n_m: torque,
        };

        if s.passivity.is_some() {
            self.translation_port
                .commit(&wrench.force_n, &input.velocity_m_per_s, dt_s);
            self.rotation_port
                .commit(&wrench.torque_n_m, &input.rotation_rate_rad_per_s, dt_s);
            passivity.observed_energy_j = self.translation_port.observed_energy_j(stored_t);
            passivity.observed_rotational_energy_j = self.rotation_port.observed_energy_j(stored_r);
        }
        self.previous = wrench;
        Rendered {
            wrench,
            spring_force_n,
            box_torque_n_m,
            limits,
            passivity,
        }
    }
}
