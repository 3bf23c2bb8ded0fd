//! Differential inverse kinematics as a QP: joint velocities that best produce a Cartesian twist,
//! with joint position, velocity and acceleration limits as hard constraints, damping near
//! singularities and a posture task in the null space.

use nalgebra::{DMatrix, DVector, Isometry3, Matrix6, Matrix6xX, Vector3, Vector6};

use crate::chain::check_finite;
use crate::qp::BoxQp;
use crate::{Chain, KinematicsError};

/// A Cartesian velocity of the tip in the base frame (at the tip's origin).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Twist {
    /// Linear velocity (m/s).
    pub linear_m_per_s: Vector3<f64>,
    /// Angular velocity (rad/s).
    pub angular_rad_per_s: Vector3<f64>,
}

impl Twist {
    /// The twist as `[linear; angular]`.
    #[must_use]
    pub fn to_vector(&self) -> Vector6<f64> {
        Vector6::new(
            self.linear_m_per_s.x,
            self.linear_m_per_s.y,
            self.linear_m_per_s.z,
            self.angular_rad_per_s.x,
            self.angular_rad_per_s.y,
            self.angular_rad_per_s.z,
        )
    }

    fn check_finite(&self, what: &'static str) -> Result<(), KinematicsError> {
        check_finite(what, self.to_vector().as_slice())
    }
}

/// The error from a current pose to a target pose, both in the base frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PoseError {
    /// Target position minus current position (m, base frame).
    pub linear_m: Vector3<f64>,
    /// Rotation vector of `target_rotation · current_rotation⁻¹` (rad, base frame): the rotation
    /// that takes the current orientation onto the target's.
    pub angular_rad: Vector3<f64>,
}

impl PoseError {
    /// The error from `base_from_current` to `base_from_target`.
    #[must_use]
    pub fn between(base_from_current: &Isometry3<f64>, base_from_target: &Isometry3<f64>) -> Self {
        Self {
            linear_m: base_from_target.translation.vector - base_from_current.translation.vector,
            angular_rad: (base_from_target.rotation * base_from_current.rotation.inverse())
                .scaled_axis(),
        }
    }

    /// Norm of the position error (m).
    #[must_use]
    pub fn position_m(&self) -> f64 {
        self.linear_m.norm()
    }

    /// Angle of the rotation error (rad).
    #[must_use]
    pub fn rotation_rad(&self) -> f64 {
        self.angular_rad.norm()
    }
}

/// Settings of [`DifferentialIk`].
#[derive(Debug, Clone, PartialEq)]
pub struct DiffIkSettings {
    /// Weight of the linear part of the task, per (m/s)². Default 1.
    pub linear_weight: f64,
    /// Weight of the angular part of the task, per (rad/s)². Default 0.25 (an angular error of
    /// 1 rad counts like a linear error of 0.5 m).
    pub angular_weight: f64,
    /// Smallest singular value of the weighted Jacobian below which damping ramps in (m or rad
    /// per rad). Default 0.05.
    pub singular_value_threshold: f64,
    /// Damping at a singularity (λ of the damped least squares, same unit as the threshold).
    /// Default 0.05. The damping is `λ² = (1 − (σ_min/threshold)²) · max_damping²` below the
    /// threshold and 0 above it (Chiaverini 1997).
    pub max_damping: f64,
    /// Posture the null-space task pulls towards (one value per joint). `None` (the default):
    /// the middle of each joint's range, 0 for continuous joints.
    pub posture: Option<Vec<f64>>,
    /// Gain of the posture task (1/s): the desired joint velocity is `gain · (posture − q)`
    /// before projection into the null space. Default 1.
    pub posture_gain_per_s: f64,
    /// Weight of the posture task (measured in the Jacobian's null space, so it cannot disturb
    /// the Cartesian task). Default 1e-3.
    pub posture_weight: f64,
    /// Fraction of each joint's URDF velocity limit that is allowed, in (0, 1]. Default 1.
    pub velocity_scale: f64,
    /// Fraction of each joint's acceleration limit that is allowed, in (0, 1]. Default 1.
    /// Joints without an acceleration limit get no acceleration constraint.
    pub acceleration_scale: f64,
}

impl Default for DiffIkSettings {
    fn default() -> Self {
        Self {
            linear_weight: 1.0,
            angular_weight: 0.25,
            singular_value_threshold: 0.05,
            max_damping: 0.05,
            posture: None,
            posture_gain_per_s: 1.0,
            posture_weight: 1e-3,
            velocity_scale: 1.0,
            acceleration_scale: 1.0,
        }
    }
}

/// Which kinds of limit bound the solution of one step (at least one joint at that bound).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct ActiveLimits {
    /// A joint would reach a position limit within this step, or must start braking for it.
    pub position: bool,
    /// A joint is at its velocity limit.
    pub velocity: bool,
    /// A joint is at its acceleration limit.
    pub acceleration: bool,
    /// The acceleration limit of some joint had to be dropped this step because it contradicted
    /// the position and velocity limits (e.g. a previous velocity above the current limit).
    pub acceleration_relaxed: bool,
}

impl ActiveLimits {
    /// Whether any limit shaped the step.
    #[must_use]
    pub fn any(&self) -> bool {
        self.position || self.velocity || self.acceleration || self.acceleration_relaxed
    }
}

/// The result of one differential IK step.
#[derive(Debug, Clone, PartialEq)]
pub struct DiffIkStep {
    /// Joint velocities (rad/s or m/s), within every limit.
    pub velocities: DVector<f64>,
    /// Joint positions after the step, `q + velocities · dt` (rad or m), within the limits.
    pub positions: DVector<f64>,
    /// `|J q̇ − v|` of the linear part (m/s): what the limits and damping left undone.
    pub linear_residual_m_per_s: f64,
    /// `|J q̇ − ω|` of the angular part (rad/s).
    pub angular_residual_rad_per_s: f64,
    /// Smallest singular value of the weighted Jacobian (manipulability measure).
    pub min_singular_value: f64,
    /// The damping λ used (0 away from singularities).
    pub damping: f64,
    /// Which limits bound the step.
    pub active_limits: ActiveLimits,
    /// Interior-point iterations the QP took.
    pub qp_iterations: u32,
}

/// Where a per-joint bound came from.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum BoundKind {
    Position,
    Velocity,
    Acceleration,
}

/// The weighted least-squares task shared by differential and positional IK.
#[derive(Debug)]
pub(crate) struct TaskBuilder {
    n: usize,
    sqrt_weights: Vector6<f64>,
    singular_value_threshold: f64,
    max_damping: f64,
    posture: DVector<f64>,
    posture_gain_per_s: f64,
    posture_weight: f64,
    pub(crate) jacobian: Matrix6xX<f64>,
    weighted: Matrix6xX<f64>,
    pub(crate) p: DMatrix<f64>,
    pub(crate) q: DVector<f64>,
    /// Scratch for `H + μI` and its Cholesky factor (reused: no allocation per step).
    shifted: DMatrix<f64>,
    /// Scratch for the null-space metric `N`.
    null_space: DMatrix<f64>,
    /// Scratch for the posture rate `r`.
    posture_rate: DVector<f64>,
    pub(crate) min_singular_value: f64,
    pub(crate) damping: f64,
}

impl TaskBuilder {
    pub(crate) fn new(chain: &Chain, settings: &DiffIkSettings) -> Result<Self, KinematicsError> {
        let n = chain.dof();
        if n == 0 {
            return Err(KinematicsError::DimensionMismatch {
                what: "movable joints for inverse kinematics",
                expected: 1,
                actual: 0,
            });
        }
        positive("linear_weight", settings.linear_weight)?;
        positive("angular_weight", settings.angular_weight)?;
        non_negative(
            "singular_value_threshold",
            settings.singular_value_threshold,
        )?;
        non_negative("max_damping", settings.max_damping)?;
        non_negative("posture_gain_per_s", settings.posture_gain_per_s)?;
        positive("posture_weight", settings.posture_weight)?;
        fraction("velocity_scale", settings.velocity_scale)?;
        fraction("acceleration_scale", settings.acceleration_scale)?;
        let posture = match &settings.posture {
            Some(p) => {
                chain.check_len("posture", p.len())?;
                check_finite("posture", p)?;
                DVector::from_column_slice(p)
            }
            None => DVector::from_iterator(
                n,
                chain.joints().iter().map(|j| {
                    let (l, u) = (j.limits.lower, j.limits.upper);
                    if l.is_finite() && u.is_finite() {
                        0.5 * (l + u)
                    } else {
                        0.0
                    }
                }),
            ),
        };
        let (w_lin, w_ang) = (
            settings.linear_weight.sqrt(),
            settings.angular_weight.sqrt(),
        );
        Ok(Self {
            n,
            sqrt_weights: Vector6::new(w_lin, w_lin, w_lin, w_ang, w_ang, w_ang),
            singular_value_threshold: settings.singular_value_threshold,
            max_damping: settings.max_damping,
            posture,
            posture_gain_per_s: settings.posture_gain_per_s,
            posture_weight: settings.posture_weight,
            jacobian: Matrix6xX::zeros(n),
            weighted: Matrix6xX::zeros(n),
            p: DMatrix::zeros(n, n),
            q: DVector::zeros(n),
            shifted: DMatrix::zeros(n, n),
            null_space: DMatrix::zeros(n, n),
            posture_rate: DVector::zeros(n),
            min_singular_value: 0.0,
            damping: 0.0,
        })
    }

    /// Fills `p` and `q` for `min ½|W½(J x − task)|² + ½λ²|x|² + ½w (x − r)ᵀ N (x − r)` (`r` the
    /// posture rate, `N` the null-space metric, `λ²` the singularity damping times
    /// `damping_scale`) where
    /// `self.jacobian` is already set for `positions`. `posture_scale` turns the posture rate
    /// (1/s) into the unit of `x` (1 for velocities, `dt` for position steps).
    pub(crate) fn build(
        &mut self,
        positions: &[f64],
        task: &Vector6<f64>,
        posture_scale: f64,
        damping_scale: f64,
    ) {
        let n = self.n;
        for c in 0..n {
            for r in 0..6 {
                self.weighted[(r, c)] = self.jacobian[(r, c)] * self.sqrt_weights[r];
            }
        }
        let weighted_task = task.component_mul(&self.sqrt_weights);
        // Hessian of the task.
        self.p.gemm_tr(1.0, &self.weighted, &self.weighted, 0.0);
        // Smallest singular value of the weighted Jacobian.
        let sigma_sq_min = if n >= 6 {
            let jjt: Matrix6<f64> = &self.weighted * self.weighted.transpose();
            jjt.symmetric_eigenvalues().min()
        } else {
            self.p.clone().symmetric_eigenvalues().min()
        };
        self.min_singular_value = sigma_sq_min.max(0.0).sqrt();
        let damping_sq = if self.min_singular_value < self.singular_value_threshold {
            let ratio = self.min_singular_value / self.singular_value_threshold;
            (1.0 - ratio * ratio) * self.max_damping * self.max_damping * damping_scale
        } else {
            0.0
        };
        self.damping = damping_sq.sqrt();
        // Null-space metric N = μ (H + μI)⁻¹: eigenvalue ≈ 1 on the Jacobian's null space and
        // ≈ μ/σ² ≪ 1 on the task space. The posture term ½w (x − r)ᵀ N (x − r) thus pulls only
        // within the null space and adds (almost) no damping to the main task.
        let mu = damping_sq + 1e-9;
        self.shifted.copy_from(&self.p);
        for (i, position) in positions.iter().enumerate().take(n) {
            self.shifted[(i, i)] += mu;
            self.posture_rate[i] =
                self.posture_gain_per_s * (self.posture[i] - position) * posture_scale;
        }
        // Linear term of the task: −Jᵀ W task.
        self.q.gemv_tr(-1.0, &self.weighted, &weighted_task, 0.0);
        // Factor in place: the scratch matrix moves into the factor and back (no allocation).
        let shifted = std::mem::replace(&mut self.shifted, DMatrix::zeros(0, 0));
        match shifted.cholesky() {
            Some(chol) => {
                self.null_space.fill_with_identity();
                self.null_space *= mu;
                chol.solve_mut(&mut self.null_space);
                self.shifted = chol.unpack_dirty();
                self.q.gemv(
                    -self.posture_weight,
                    &self.null_space,
                    &self.posture_rate,
                    1.0,
                );
                let weight = self.posture_weight;
                self.p.zip_apply(&self.null_space, |p, n| *p += weight * n);
            }
            // Not positive definite (cannot happen for μ > 0 unless the data are non-finite):
            // no posture term this step.
            None => self.shifted = DMatrix::zeros(n, n),
        }
        for i in 0..n {
            self.p[(i, i)] += damping_sq;
        }
    }
}

fn positive(field: &'static str, value: f64) -> Result<(), KinematicsError> {
    if value.is_finite() && value > 0.0 {
        Ok(())
    } else {
        Err(KinematicsError::InvalidSetting {
            field,
            value,
            allowed: "a finite number > 0",
        })
    }
}

fn non_negative(field: &'static str, value: f64) -> Result<(), KinematicsError> {
    if value.is_finite() && value >= 0.0 {
        Ok(())
    } else {
        Err(KinematicsError::InvalidSetting {
            field,
            value,
            allowed: "a finite number >= 0",
        })
    }
}

fn fraction(field: &'static str, value: f64) -> Result<(), KinematicsError> {
    if value > 0.0 && value <= 1.0 {
        Ok(())
    } else {
        Err(KinematicsError::InvalidSetting {
            field,
            value,
            allowed: "(0, 1]",
        })
    }
}

pub(crate) fn check_time_step(dt_s: f64, max_dt_s: f64) -> Result<(), KinematicsError> {
    if dt_s.is_finite() && dt_s > 0.0 && dt_s <= max_dt_s {
        Ok(())
    } else {
        Err(KinematicsError::InvalidTimeStep { dt_s, max_dt_s })
    }
}

/// Differential IK: one QP per control step, the solver reused between steps.
///
/// Each step finds joint velocities `q̇` minimising
/// `½|W½(J q̇ − v)|² + ½λ²|q̇|² + ½w (q̇ − r)ᵀ N (q̇ − r)` with `r = k (q_posture − q)` and
/// `N = μ (JᵀWJ + μI)⁻¹` (≈ the projector onto the null space) subject to, per joint,
/// the velocity limit, the position limits reached within the step, a braking bound that keeps
/// every joint able to stop before its position limit, and the acceleration limit from the
/// previous velocity. Limits are constraints, never clamps after the fact: what they leave
/// undone is reported as the step's residual.
#[derive(Debug)]
pub struct DifferentialIk {
    chain: Chain,
    task: TaskBuilder,
    qp: BoxQp,
    max_velocity: Vec<f64>,
    max_acceleration: Vec<f64>,
    lower: Vec<f64>,
    upper: Vec<f64>,
    lower_kind: Vec<BoundKind>,
    upper_kind: Vec<BoundKind>,
}

impl DifferentialIk {
    /// Prepares the solver for `chain`.
    ///
    /// # Errors
    /// [`KinematicsError::InvalidSetting`] for settings out of range,
    /// [`KinematicsError::MissingLimit`] for a joint without a velocity limit, and
    /// [`KinematicsError::Solver`] if the QP cannot be set up.
    pub fn new(chain: Chain, settings: &DiffIkSettings) -> Result<Self, KinematicsError> {
        let task = TaskBuilder::new(&chain, settings)?;
        let n = chain.dof();
        let mut max_velocity = Vec::with_capacity(n);
        let mut max_acceleration = Vec::with_capacity(n);
        for joint in chain.joints() {
            if joint.limits.velocity.is_nan() || joint.limits.velocity <= 0.0 {
                return Err(KinematicsError::MissingLimit {
                    joint: joint.name.clone(),
                    field: "velocity",
                    operation: "differential inverse kinematics",
                });
            }
            max_velocity.push(joint.limits.velocity * settings.velocity_scale);
            max_acceleration.push(joint.limits.acceleration * settings.acceleration_scale);
        }
        Ok(Self {
            qp: BoxQp::new(n)?,
            chain,
            task,
            max_velocity,
            max_acceleration,
            lower: vec![0.0; n],
            upper: vec![0.0; n],
            lower_kind: vec![BoundKind::Velocity; n],
            upper_kind: vec![BoundKind::Velocity; n],
        })
    }

    /// The chain this solver works on.
    #[must_use]
    pub fn chain(&self) -> &Chain {
        &self.chain
    }

    /// The velocity limits in force (URDF limits times the velocity scale).
    #[must_use]
    pub fn velocity_limits(&self) -> &[f64] {
        &self.max_velocity
    }

    /// The acceleration limits in force (infinite: none).
    #[must_use]
    pub fn acceleration_limits(&self) -> &[f64] {
        &self.max_acceleration
    }

    /// One step towards the tip twist `twist` from positions `positions` (within limits) and the
    /// previous joint velocities `previous_velocities`, over `dt_s` seconds.
    ///
    /// # Errors
    /// [`KinematicsError::DimensionMismatch`], [`KinematicsError::NonFinite`] or
    /// [`KinematicsError::OutsideLimits`] for bad inputs, [`KinematicsError::InvalidTimeStep`]
    /// for a step that is not positive and finite, [`KinematicsError::Solver`] if the QP fails.
    pub fn step(
        &mut self,
        positions: &[f64],
        previous_velocities: &[f64],
        twist: &Twist,
        dt_s: f64,
    ) -> Result<DiffIkStep, KinematicsError> {
        self.chain.check_within_limits(positions, 1e-9)?;
        self.chain
            .check_len("previous velocities", previous_velocities.len())?;
        check_finite("previous velocities", previous_velocities)?;
        twist.check_finite("twist")?;
        check_time_step(dt_s, f64::MAX)?;
        self.chain
            .tip_pose_and_jacobian_unchecked(positions, &mut self.task.jacobian);
        let task = twist.to_vector();
        self.task.build(positions, &task, 1.0, 1.0);
        let relaxed = self.fill_bounds(positions, previous_velocities, dt_s);
        let velocities = self
            .qp
            .solve(&self.task.p, &self.task.q, &self.lower, &self.upper)?
            .clone();
        let mut active = ActiveLimits {
            acceleration_relaxed: relaxed,
            ..ActiveLimits::default()
        };
        for i in 0..velocities.len() {
            let tolerance = 1e-6 * (1.0 + self.max_velocity[i]);
            for (bound, kind) in [
                (self.lower[i], self.lower_kind[i]),
                (self.upper[i], self.upper_kind[i]),
            ] {
                if (velocities[i] - bound).abs() <= tolerance {
                    match kind {
                        BoundKind::Position => active.position = true,
                        BoundKind::Velocity => active.velocity = true,
                        BoundKind::Acceleration => active.acceleration = true,
                    }
                }
            }
        }
        let residual = &self.task.jacobian * &velocities - task;
        let mut next = DVector::from_column_slice(positions);
        next.axpy(dt_s, &velocities, 1.0);
        // Round-off must not carry a joint past its limit.
        for (q, joint) in next.iter_mut().zip(self.chain.joints()) {
            *q = q.clamp(joint.limits.lower, joint.limits.upper);
        }
        Ok(DiffIkStep {
            velocities,
            positions: next,
            linear_residual_m_per_s: residual.fixed_rows::<3>(0).norm(),
            angular_residual_rad_per_s: residual.fixed_rows::<3>(3).norm(),
            min_singular_value: self.task.min_singular_value,
            damping: self.task.damping,
            active_limits: active,
            qp_iterations: self.qp.iterations(),
        })
    }

    /// Per-joint velocity bounds for this step; returns whether an acceleration bound was dropped.
    fn fill_bounds(&mut self, positions: &[f64], previous: &[f64], dt_s: f64) -> bool {
        let mut relaxed = false;
        for (i, joint) in self.chain.joints().iter().enumerate() {
            let q = positions[i];
            let v_max = self.max_velocity[i];
            let a_max = self.max_acceleration[i];
            let (lower, upper) = (joint.limits.lower, joint.limits.upper);
            let mut lo = (-v_max, BoundKind::Velocity);
            let mut hi = (v_max, BoundKind::Velocity);
            let tighten_lo = |lo: &mut (f64, BoundKind), value: f64, kind| {
                if value > lo.0 {
                    *lo = (value, kind);
                }
            };
            let tighten_hi = |hi: &mut (f64, BoundKind), value: f64, kind| {
                if value < hi.0 {
                    *hi = (value, kind);
                }
            };
            if upper.is_finite() {
                tighten_hi(&mut hi, (upper - q) / dt_s, BoundKind::Position);
            }
            if lower.is_finite() {
                tighten_lo(&mut lo, (lower - q) / dt_s, BoundKind::Position);
            }
            if a_max.is_finite() {
                // Braking: after this step the joint can still stop before its limit.
                let a_dt = a_max * dt_s;
                if upper.is_finite() {
                    let room = (upper - q).max(0.0);
                    let v = -a_dt + (a_dt * a_dt + 2.0 * a_max * room).sqrt();
                    tighten_hi(&mut hi, v, BoundKind::Position);
                }
                if lower.is_finite() {
                    let room = (q - lower).max(0.0);
                    let v = -a_dt + (a_dt * a_dt + 2.0 * a_max * room).sqrt();
                    tighten_lo(&mut lo, -v, BoundKind::Position);
                }
                let mut lo_a = lo;
                let mut hi_a = hi;
                tighten_lo(&mut lo_a, previous[i] - a_dt, BoundKind::Acceleration);
                tighten_hi(&mut hi_a, previous[i] + a_dt, BoundKind::Acceleration);
                if lo_a.0 <= hi_a.0 {
                    lo = lo_a;
                    hi = hi_a;
                } else {
                    // The acceleration window lies outside the position and velocity bounds:
                    // keep the bound nearest to it, i.e. break the acceleration limit as little
                    // as possible (a thin interval keeps the QP's interior non-empty).
                    relaxed = true;
                    let width = 1e-9 * (1.0 + v_max);
                    if previous[i] - a_dt > hi.0 {
                        lo = (hi.0 - width, BoundKind::Acceleration);
                    } else {
                        hi = (lo.0 + width, BoundKind::Acceleration);
                    }
                }
            }
            // Position and velocity bounds always contain 0 for positions within limits.
            self.lower[i] = lo.0.min(hi.0);
            self.upper[i] = hi.0;
            self.lower_kind[i] = lo.1;
            self.upper_kind[i] = hi.1;
        }
        relaxed
    }
}
