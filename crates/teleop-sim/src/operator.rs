//! The virtual seated operator: where the shoulder sits, how the arm holds the handle, how the hand
//! pushes.
//!
//! * [`Seating`] places the right shoulder in the device frame and lets the trunk lean forward
//!   about the hips (the thesis's Appendix E): the shoulder frame, and with it the EW, is a rigid
//!   body carried by the trunk.
//! * [`ArmModel`] solves the 4-DoF arm (3-DoF shoulder, 1-DoF elbow) analytically for a wrist
//!   position: the elbow angle follows from the shoulder–wrist distance (law of cosines) and the
//!   elbow lies on a circle about the shoulder–wrist axis. The free swivel angle on that circle is
//!   chosen as the operator would: the posture with the lowest arm-only RULA score (scored by
//!   `rula-core`), and among equally scored postures the one closest to the preferred swivel
//!   (default: elbow as low as it goes, the relaxed arm). The wrist's yaw and twist follow the
//!   handle's yaw and roll, as in the thesis (Appendix A.1).
//! * [`HandSettings`] model the hand as a spring–damper between the operator's intended hand
//!   pose and the handle: the hand pushes against the guidance force with the force of that
//!   spring, so a handle held outside the EW is the equilibrium of the two forces, and velocity
//!   mode arises from these physics.

use nalgebra::{Isometry3, Point3, Translation3, UnitQuaternion, Vector3};
use rula_core::arm::{ArmPosture, ArmRula, ArmRulaSettings, score_arm};

use crate::error::{SimError, check_positive, check_range};

/// Where the operator sits relative to the device (right arm on the handle).
#[derive(Debug, Clone, PartialEq)]
pub struct Seating {
    /// The right shoulder's position in the device frame with the trunk upright.
    ///
    /// Default (0, −0.34, 0.34) m: see [`Seating::default`].
    pub shoulder_in_device_m: Point3<f64>,
    /// Height of the shoulder above the hip joint the trunk leans about. Default 0.50 m.
    pub shoulder_above_hip_m: f64,
}

impl Default for Seating {
    /// The default seating: the shoulder 0.34 m behind and 0.34 m above the device's workspace
    /// centre, laterally in line with it.
    ///
    /// With the thesis's arm (0.30 m upper arm, 0.29 m forearm, EW of the wrist as ew-builder's
    /// default profile builds it) this puts the handle's rest position (the workspace centre)
    /// about 3 cm inside the front of the EW, so the
    /// 75 mm device workspace holds both EW interior (its rear part) and exterior (its front
    /// part), as in the thesis, and the operator can leave the EW forward and sideways without
    /// hitting the device's stops.
    fn default() -> Self {
        Self {
            shoulder_in_device_m: Point3::new(0.0, -0.34, 0.34),
            shoulder_above_hip_m: 0.50,
        }
    }
}

impl Seating {
    /// Checks every field.
    ///
    /// # Errors
    /// [`SimError::InvalidSetting`] naming the bad field.
    pub fn validate(&self) -> Result<(), SimError> {
        for (axis, v) in self.shoulder_in_device_m.iter().enumerate() {
            check_range(
                &format!("seating.shoulder_in_device_m[{axis}]"),
                *v,
                -2.0,
                2.0,
            )?;
        }
        check_positive(
            "seating.shoulder_above_hip_m",
            self.shoulder_above_hip_m,
            1.5,
        )
    }

    /// The shoulder frame's pose in the device frame with the trunk leaning forward by
    /// `lean_forward_rad` about the hips (0 = upright).
    ///
    /// The trunk rotates about the lateral axis through the hip; the shoulder frame turns with it
    /// (`Rx(−lean)`: its z axis tips forward).
    #[must_use]
    pub fn device_from_shoulder(&self, lean_forward_rad: f64) -> Isometry3<f64> {
        let h = self.shoulder_above_hip_m;
        let hip = self.shoulder_in_device_m - Vector3::new(0.0, 0.0, h);
        let rotation = UnitQuaternion::from_axis_angle(&Vector3::x_axis(), -lean_forward_rad);
        let shoulder = hip + rotation * Vector3::new(0.0, 0.0, h);
        Isometry3::from_parts(Translation3::from(shoulder.coords), rotation)
    }
}

/// The operator's arm.
#[derive(Debug, Clone, PartialEq)]
pub struct ArmSettings {
    /// Shoulder to elbow. Default 0.30 m (the thesis author's arm).
    pub upper_arm_m: f64,
    /// Elbow to wrist. Default 0.29 m.
    pub forearm_m: f64,
    /// Handle (palm) position minus wrist position, in the shoulder frame: the hand holds the
    /// handle with the palm; the EW builder adds the same offset to the whole EW mesh. Default
    /// zero, ew-builder's default (the EW of the wrist, as the thesis's Appendix A computes it).
    pub palm_from_wrist_in_shoulder_m: Vector3<f64>,
    /// The `y >= y_min` term of the thesis's elbow filter (eq. A.1, ew-builder's
    /// `thesis_elbow_filter`): swivel angles whose elbow the filter rejects are not used (when
    /// every angle is rejected, all are tried). `None` disables the filter. Default `Some(−0.2)`.
    pub elbow_filter_y_min_m: Option<f64>,
    /// Whether the handle is held with the left arm (the EW is then mirrored in x, and the arm is
    /// solved in its own frame with x lateral). Default false.
    pub left_arm: bool,
    /// Number of swivel angles tried on the elbow circle. Default 72 (5° apart).
    pub swivel_samples: usize,
    /// The swivel the operator prefers among equally scored postures. Default 0 rad (the elbow
    /// as low as the circle allows); positive turns the elbow outward.
    pub preferred_swivel_rad: f64,
    /// Whether the swivel is the RULA-minimising one (default true). False: a person's natural
    /// elbow, always the (filter-allowed) sample nearest `preferred_swivel_rad`, whatever it
    /// scores.
    pub minimise_rula: bool,
}

impl Default for ArmSettings {
    fn default() -> Self {
        Self {
            upper_arm_m: 0.30,
            forearm_m: 0.29,
            palm_from_wrist_in_shoulder_m: Vector3::zeros(),
            elbow_filter_y_min_m: Some(-0.2),
            left_arm: false,
            swivel_samples: 72,
            preferred_swivel_rad: 0.0,
            minimise_rula: true,
        }
    }
}

impl ArmSettings {
    /// The arm of an ew-builder operator profile (lengths, palm offset, side, elbow filter),
    /// with the default swivel sampling.
    #[must_use]
    pub fn from_profile(profile: &ew_builder::OperatorProfile) -> Self {
        Self {
            upper_arm_m: profile.upper_arm_m,
            forearm_m: profile.forearm_m,
            palm_from_wrist_in_shoulder_m: Vector3::from(profile.palm_offset_m),
            elbow_filter_y_min_m: Some(profile.sweep.elbow_filter_y_min_m),
            left_arm: profile.arm == ew_builder::Arm::Left,
            ..Self::default()
        }
    }

    /// Checks every field.
    ///
    /// # Errors
    /// [`SimError::InvalidSetting`] naming the bad field.
    pub fn validate(&self) -> Result<(), SimError> {
        check_positive("arm.upper_arm_m", self.upper_arm_m, 1.0)?;
        check_positive("arm.forearm_m", self.forearm_m, 1.0)?;
        for (axis, v) in self.palm_from_wrist_in_shoulder_m.iter().enumerate() {
            check_range(
                &format!("arm.palm_from_wrist_in_shoulder_m[{axis}]"),
                *v,
                -0.3,
                0.3,
            )?;
        }
        if !(8..=3600).contains(&self.swivel_samples) {
            return Err(crate::error::invalid(
                "arm.swivel_samples",
                self.swivel_samples,
                "[8, 3600]",
            ));
        }
        check_range(
            "arm.preferred_swivel_rad",
            self.preferred_swivel_rad,
            -std::f64::consts::PI,
            std::f64::consts::PI,
        )
    }
}

/// One solved arm posture.
#[derive(Debug, Clone, Copy)]
pub struct ArmPose {
    /// Elbow position in the shoulder frame.
    pub elbow_in_shoulder_m: Point3<f64>,
    /// Wrist position in the shoulder frame (clamped to the arm's reach).
    pub wrist_in_shoulder_m: Point3<f64>,
    /// The chosen swivel angle about the shoulder–wrist axis (0 = elbow lowest, positive outward).
    pub swivel_rad: f64,
    /// False when the wrist target lay beyond (or inside) the arm's reach and was clamped.
    pub within_reach: bool,
    /// The arm-only RULA score and its components for this posture.
    pub rula: ArmRula,
}

/// The analytic 4-DoF arm with the RULA-minimising swivel choice.
#[derive(Debug, Clone)]
pub struct ArmModel {
    settings: ArmSettings,
    rula: ArmRulaSettings,
    /// Swivel candidates ordered by closeness to the preferred swivel: (angle, cos, sin).
    candidates: Vec<(f64, f64, f64)>,
}

impl ArmModel {
    /// Builds the model.
    ///
    /// # Errors
    /// [`SimError::InvalidSetting`] when a setting is out of range or the RULA settings do not validate.
    pub fn new(settings: ArmSettings, rula: ArmRulaSettings) -> Result<Self, SimError> {
        settings.validate()?;
        rula.validate()
            .map_err(|e| crate::error::invalid("arm.rula", e, "valid arm-only RULA settings"))?;
        let n = settings.swivel_samples;
        let mut candidates: Vec<(f64, f64, f64)> = (0..n)
            .map(|k| {
                let psi = -std::f64::consts::PI + std::f64::consts::TAU * (k as f64) / (n as f64);
                (psi, psi.cos(), psi.sin())
            })
            .collect();
        let pref = settings.preferred_swivel_rad;
        let wrapped = |a: f64| {
            (a - pref + std::f64::consts::PI).rem_euclid(std::f64::consts::TAU)
                - std::f64::consts::PI
        };
        candidates.sort_by(|a, b| wrapped(a.0).abs().total_cmp(&wrapped(b.0).abs()));
        Ok(Self {
            settings,
            rula,
            candidates,
        })
    }

    /// The arm settings.
    #[must_use]
    pub fn settings(&self) -> &ArmSettings {
        &self.settings
    }

    /// The wrist position for a handle (palm) position, both in the shoulder frame.
    #[must_use]
    pub fn wrist_for_handle(&self, handle_in_shoulder_m: &Point3<f64>) -> Point3<f64> {
        let w = handle_in_shoulder_m - self.settings.palm_from_wrist_in_shoulder_m;
        if self.settings.left_arm {
            Point3::new(-w.x, w.y, w.z)
        } else {
            w
        }
    }

    /// Solves the arm for a wrist position (in the arm's own frame: the shoulder frame, mirrored
    /// in x for the left arm, as [`ArmModel::wrist_for_handle`] returns it) with the wrist's yaw and twist taken
    /// from the handle's yaw and roll (degrees).
    ///
    /// # Errors
    /// [`SimError::Posture`] (with `time_s` = NaN; the simulation fills in the time) when an input
    /// is not finite.
    pub fn solve(
        &self,
        wrist_in_shoulder_m: &Point3<f64>,
        handle_yaw_deg: f64,
        handle_roll_deg: f64,
    ) -> Result<ArmPose, SimError> {
        let (l1, l2) = (self.settings.upper_arm_m, self.settings.forearm_m);
        let w = wrist_in_shoulder_m.coords;
        let posture_error = |message: String| SimError::Posture {
            time_s: f64::NAN,
            message,
        };
        if !w.iter().all(|c| c.is_finite())
            || !handle_yaw_deg.is_finite()
            || !handle_roll_deg.is_finite()
        {
            return Err(posture_error(format!(
                "non-finite input: wrist {w:?}, yaw {handle_yaw_deg} deg, roll {handle_roll_deg} deg"
            )));
        }
        let axis = w
            .try_normalize(1e-9)
            .unwrap_or_else(|| Vector3::new(0.0, 1.0, 0.0));
        let d_max = (l1 + l2) * (1.0 - 1e-9);
        let d_min = (l1 - l2).abs() + 1e-6;
        let d_raw = w.norm();
        let d = d_raw.clamp(d_min, d_max);
        let within_reach = (d - d_raw).abs() < 1e-12;
        let wrist = Point3::from(axis * d);
        // Elbow circle: centre along the axis at a, radius rho.
        let a = (l1 * l1 - l2 * l2 + d * d) / (2.0 * d);
        let rho = (l1 * l1 - a * a).max(0.0).sqrt();
        let down = Vector3::new(0.0, 0.0, -1.0);
        let e1 = (down - axis * down.dot(&axis))
            .try_normalize(1e-9)
            .or_else(|| {
                let fwd = Vector3::new(0.0, 1.0, 0.0);
                (fwd - axis * fwd.dot(&axis)).try_normalize(1e-9)
            })
            .unwrap_or_else(|| Vector3::new(1.0, 0.0, 0.0));
        let e2 = e1.cross(&axis);
        let centre = axis * a;
        let filter = self.settings.elbow_filter_y_min_m;
        let allowed = |elbow: &Point3<f64>| {
            filter.is_none_or(|y_min| ew_builder::arm_model::thesis_elbow_filter(elbow, y_min))
        };
        let any_allowed = self
            .candidates
            .iter()
            .any(|&(_, c, s)| allowed(&Point3::from(centre + (e1 * c + e2 * s) * rho)));
        let mut best: Option<(u8, ArmPose)> = None;
        for &(psi, c, s) in &self.candidates {
            let elbow = Point3::from(centre + (e1 * c + e2 * s) * rho);
            if any_allowed && !allowed(&elbow) {
                continue;
            }
            let posture = ArmPosture::try_new(elbow, wrist, handle_yaw_deg, handle_roll_deg)
                .map_err(|e| posture_error(e.to_string()))?;
            let rula = score_arm(&posture, &self.rula);
            // Candidates are ordered by closeness to the preferred swivel, so the first of the
            // lowest score wins ties.
            if best.as_ref().is_none_or(|(score, _)| rula.score < *score) {
                best = Some((
                    rula.score,
                    ArmPose {
                        elbow_in_shoulder_m: elbow,
                        wrist_in_shoulder_m: wrist,
                        swivel_rad: psi,
                        within_reach,
                        rula,
                    },
                ));
                if rula.score == 1 || !self.settings.minimise_rula {
                    break;
                }
            }
        }
        best.map(|(_, pose)| pose)
            .ok_or_else(|| posture_error("no swivel candidate".to_owned()))
    }
}

/// The hand as a spring–damper between the intended and the actual handle pose, and how the
/// operator moves the intention.
#[derive(Debug, Clone, PartialEq)]
pub struct HandSettings {
    /// Stiffness of the hand's grip on its intended position. Default 400 N/m (a relaxed human
    /// arm holding a light handle lies between 200 and 1000 N/m).
    pub stiffness_n_per_m: f64,
    /// Damping of the hand. Default 25 N·s/m (close to critical with the default masses).
    pub damping_n_s_per_m: f64,
    /// Hand and forearm mass moving with the handle. Default 0.3 kg.
    pub mass_kg: f64,
    /// Rotational stiffness of the grip, per handle axis. Default 1.5 N·m/rad.
    pub rotational_stiffness_n_m_per_rad: f64,
    /// Rotational damping of the grip, per axis. Default 0.06 N·m·s/rad.
    pub rotational_damping_n_m_s_per_rad: f64,
    /// Rotational inertia of the hand about the handle axes. Default 6·10⁻⁴ kg·m².
    pub inertia_kg_m2: f64,
}

impl Default for HandSettings {
    fn default() -> Self {
        Self {
            stiffness_n_per_m: 400.0,
            damping_n_s_per_m: 25.0,
            mass_kg: 0.3,
            rotational_stiffness_n_m_per_rad: 1.5,
            rotational_damping_n_m_s_per_rad: 0.06,
            inertia_kg_m2: 6e-4,
        }
    }
}

impl HandSettings {
    /// Checks every field.
    ///
    /// # Errors
    /// [`SimError::InvalidSetting`] naming the bad field.
    pub fn validate(&self) -> Result<(), SimError> {
        check_positive("hand.stiffness_n_per_m", self.stiffness_n_per_m, 1e5)?;
        check_range("hand.damping_n_s_per_m", self.damping_n_s_per_m, 0.0, 1e4)?;
        check_positive("hand.mass_kg", self.mass_kg, 50.0)?;
        check_positive(
            "hand.rotational_stiffness_n_m_per_rad",
            self.rotational_stiffness_n_m_per_rad,
            1e3,
        )?;
        check_range(
            "hand.rotational_damping_n_m_s_per_rad",
            self.rotational_damping_n_m_s_per_rad,
            0.0,
            1e2,
        )?;
        check_positive("hand.inertia_kg_m2", self.inertia_kg_m2, 1.0)
    }

    /// The wrench the hand applies to the handle: springs toward the intended position and
    /// angles, dampers against the handle's rates.
    #[must_use]
    pub fn wrench(
        &self,
        intended_position_m: &Point3<f64>,
        intended_rotation_rad: &Vector3<f64>,
        handle: &crate::device::HandleState,
    ) -> (Vector3<f64>, Vector3<f64>) {
        let force = (intended_position_m - handle.position_m) * self.stiffness_n_per_m
            - handle.velocity_m_per_s * self.damping_n_s_per_m;
        let torque = (intended_rotation_rad - handle.rotation_rad)
            * self.rotational_stiffness_n_m_per_rad
            - handle.rotation_rate_rad_per_s * self.rotational_damping_n_m_s_per_rad;
        (force, torque)
    }
}
