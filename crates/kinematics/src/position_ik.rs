//! Positional inverse kinematics: the differential QP iterated from a seed to a target pose.

use nalgebra::{DVector, Isometry3, Vector6};

use crate::chain::check_finite;
use crate::diff_ik::TaskBuilder;
use crate::qp::BoxQp;
use crate::{Chain, DiffIkSettings, KinematicsError, PoseError};

/// Settings of [`PositionIk`].
#[derive(Debug, Clone, PartialEq)]
pub struct PositionIkSettings {
    /// The QP task (weights, damping, null-space posture). Default: [`DiffIkSettings::default`].
    /// The velocity and acceleration scales are not used here.
    pub task: DiffIkSettings,
    /// Largest position error accepted as a solution (m). Default 1e-6.
    pub position_tolerance_m: f64,
    /// Largest rotation error accepted as a solution (rad). Default 1e-6.
    pub rotation_tolerance_rad: f64,
    /// Iterations allowed per seed. Default 100.
    pub max_iterations_per_seed: usize,
    /// Largest change of any joint in one iteration (rad or m): the initial trust region.
    /// Default 0.3.
    pub max_step: f64,
    /// Further seeds tried, drawn uniformly within the joint limits (deterministically from
    /// `random_seed`), when the given seed does not converge. Default 8.
    pub restarts: usize,
    /// Seed of the restart sequence (SplitMix64). Default 1.
    pub random_seed: u64,
}

impl Default for PositionIkSettings {
    fn default() -> Self {
        Self {
            task: DiffIkSettings::default(),
            position_tolerance_m: 1e-6,
            rotation_tolerance_rad: 1e-6,
            max_iterations_per_seed: 100,
            max_step: 0.3,
            restarts: 8,
            random_seed: 1,
        }
    }
}

/// A converged positional IK solution.
#[derive(Debug, Clone, PartialEq)]
pub struct IkSolution {
    /// Joint positions (rad or m), within the limits.
    pub positions: DVector<f64>,
    /// Remaining position error (m).
    pub position_error_m: f64,
    /// Remaining rotation error (rad).
    pub rotation_error_rad: f64,
    /// Iterations over all seeds.
    pub iterations: usize,
    /// Seeds tried (1: the given seed converged).
    pub seeds: usize,
}

/// Positional IK by iterating the QP step from a seed (a Levenberg–Marquardt iteration with
/// joint limits as constraints and a trust region), with random restarts.
///
/// A target that cannot be reached within the limits is an error carrying the residual and the
/// best joint positions found: [`KinematicsError::BeyondJointLimits`] when that solution presses
/// against a joint limit, [`KinematicsError::Unreachable`] otherwise.
#[derive(Debug)]
pub struct PositionIk {
    chain: Chain,
    settings: PositionIkSettings,
    task: TaskBuilder,
    qp: BoxQp,
    lower: Vec<f64>,
    upper: Vec<f64>,
}

/// Best point found so far.
#[derive(Debug, Clone)]
struct Candidate {
    positions: DVector<f64>,
    error: PoseError,
    cost: f64,
}

impl PositionIk {
    /// Prepares the solver.
    ///
    /// # Errors
    /// [`KinematicsError::InvalidSetting`] for settings out of range, and
    /// [`KinematicsError::Solver`] if the QP cannot be set up.
    pub fn new(chain: Chain, settings: PositionIkSettings) -> Result<Self, KinematicsError> {
        let task = TaskBuilder::new(&chain, &settings.task)?;
        for (field, value) in [
            ("position_tolerance_m", settings.position_tolerance_m),
            ("rotation_tolerance_rad", settings.rotation_tolerance_rad),
            ("max_step", settings.max_step),
        ] {
            if !(value.is_finite() && value > 0.0) {
                return Err(KinematicsError::InvalidSetting {
                    field,
                    value,
                    allowed: "a finite number > 0",
                });
            }
        }
        if settings.max_iterations_per_seed == 0 {
            return Err(KinematicsError::InvalidSetting {
                field: "max_iterations_per_seed",
                value: 0.0,
                allowed: ">= 1",
            });
        }
        let n = chain.dof();
        Ok(Self {
            qp: BoxQp::new(n)?,
            chain,
            settings,
            task,
            lower: vec![0.0; n],
            upper: vec![0.0; n],
        })
    }

    /// The chain this solver works on.
    #[must_use]
    pub fn chain(&self) -> &Chain {
        &self.chain
    }

    /// The settings in force.
    #[must_use]
    pub fn settings(&self) -> &PositionIkSettings {
        &self.settings
    }

    /// Joint positions that put the tip at `base_from_target`, starting from `seed` (within the
    /// limits), then from the restart seeds.
    ///
    /// # Errors
    /// [`KinematicsError::DimensionMismatch`], [`KinematicsError::NonFinite`] or
    /// [`KinematicsError::OutsideLimits`] for a bad seed, [`KinematicsError::NonFinite`] for a
    /// non-finite target, [`KinematicsError::Unreachable`] or
    /// [`KinematicsError::BeyondJointLimits`] (with the residual) when no seed converges, and
    /// [`KinematicsError::Solver`] if the QP fails.
    pub fn solve(
        &mut self,
        base_from_target: &Isometry3<f64>,
        seed: &[f64],
    ) -> Result<IkSolution, KinematicsError> {
        self.chain.check_within_limits(seed, 0.0)?;
        let target = base_from_target.to_homogeneous();
        check_finite("target pose", target.as_slice())?;
        let mut rng = SplitMix64(self.settings.random_seed);
        let mut best: Option<Candidate> = None;
        let mut iterations = 0;
        let mut start = DVector::from_column_slice(seed);
        for seeds in 1..=self.settings.restarts + 1 {
            if seeds > 1 {
                start = self.random_positions(&mut rng);
            }
            let (candidate, used) = self.descend(base_from_target, start.clone())?;
            iterations += used;
            if self.converged(&candidate.error) {
                return Ok(IkSolution {
                    position_error_m: candidate.error.position_m(),
                    rotation_error_rad: candidate.error.rotation_rad(),
                    positions: candidate.positions,
                    iterations,
                    seeds,
                });
            }
            if best.as_ref().is_none_or(|b| candidate.cost < b.cost) {
                best = Some(candidate);
            }
        }
        let seeds = self.settings.restarts + 1;
        let Some(best) = best else {
            return Err(KinematicsError::Solver {
                status: "no seed was tried".to_owned(),
            });
        };
        let at_limits: Vec<String> = self
            .chain
            .joints()
            .iter()
            .zip(best.positions.iter())
            .filter(|(j, q)| {
                let tol = 1e-6;
                **q <= j.limits.lower + tol || **q >= j.limits.upper - tol
            })
            .map(|(j, _)| j.name.clone())
            .collect();
        let position_residual_m = best.error.position_m();
        let rotation_residual_rad = best.error.rotation_rad();
        let best_positions = best.positions.as_slice().to_vec();
        Err(if at_limits.is_empty() {
            KinematicsError::Unreachable {
                position_residual_m,
                rotation_residual_rad,
                iterations,
                seeds,
                best_positions,
            }
        } else {
            KinematicsError::BeyondJointLimits {
                joints_at_limits: at_limits,
                position_residual_m,
                rotation_residual_rad,
                iterations,
                seeds,
                best_positions,
            }
        })
    }

    fn converged(&self, error: &PoseError) -> bool {
        error.position_m() <= self.settings.position_tolerance_m
            && error.rotation_rad() <= self.settings.rotation_tolerance_rad
    }

    fn evaluate(&self, target: &Isometry3<f64>, positions: DVector<f64>) -> Candidate {
        let error =
            PoseError::between(&self.chain.tip_pose_unchecked(positions.as_slice()), target);
        let task = &self.settings.task;
        let cost = task.linear_weight * error.linear_m.norm_squared()
            + task.angular_weight * error.angular_rad.norm_squared();
        Candidate {
            positions,
            error,
            cost,
        }
    }

    /// Trust-region descent from one seed; returns the best point and the iterations used.
    fn descend(
        &mut self,
        target: &Isometry3<f64>,
        start: DVector<f64>,
    ) -> Result<(Candidate, usize), KinematicsError> {
        let mut current = self.evaluate(target, start);
        let mut radius = self.settings.max_step;
        for iteration in 0..self.settings.max_iterations_per_seed {
            if self.converged(&current.error) {
                return Ok((current, iteration));
            }
            self.chain.tip_pose_and_jacobian_unchecked(
                current.positions.as_slice(),
                &mut self.task.jacobian,
            );
            let e = &current.error;
            let task = Vector6::new(
                e.linear_m.x,
                e.linear_m.y,
                e.linear_m.z,
                e.angular_rad.x,
                e.angular_rad.y,
                e.angular_rad.z,
            );
            // The posture pull and the singularity damping shrink with the error: a null-space
            // step of size s adds a second-order error ~s², and a fixed damping makes the
            // iteration linear near a (nearly) singular solution; scaling both with the error
            // keeps the Gauss–Newton iteration quadratic (as Levenberg–Marquardt with
            // λ ∝ ‖e‖, Sugihara 2011), while the trust region bounds the steps.
            let scale = (current.cost.sqrt() / 0.05).min(1.0);
            self.task
                .build(current.positions.as_slice(), &task, 0.5 * scale, scale);
            for (i, joint) in self.chain.joints().iter().enumerate() {
                let q = current.positions[i];
                self.lower[i] = (joint.limits.lower - q).max(-radius).min(0.0);
                self.upper[i] = (joint.limits.upper - q).min(radius).max(0.0);
            }
            let step = self
                .qp
                .solve(&self.task.p, &self.task.q, &self.lower, &self.upper)?;
            let mut next = &current.positions + step;
            for (q, joint) in next.iter_mut().zip(self.chain.joints()) {
                *q = q.clamp(joint.limits.lower, joint.limits.upper);
            }
            let candidate = self.evaluate(target, next);
            if candidate.cost < current.cost {
                current = candidate;
                radius = (radius * 2.0).min(self.settings.max_step);
            } else {
                radius *= 0.25;
                if radius < 1e-12 {
                    return Ok((current, iteration + 1));
                }
            }
        }
        Ok((current, self.settings.max_iterations_per_seed))
    }

    fn random_positions(&self, rng: &mut SplitMix64) -> DVector<f64> {
        DVector::from_iterator(
            self.chain.dof(),
            self.chain.joints().iter().map(|j| {
                let (lo, hi) = if j.limits.lower.is_finite() && j.limits.upper.is_finite() {
                    (j.limits.lower, j.limits.upper)
                } else {
                    (-std::f64::consts::PI, std::f64::consts::PI)
                };
                lo + (hi - lo) * rng.next_unit()
            }),
        )
    }
}

/// SplitMix64 (Steele, Lea & Flood 2014): a tiny deterministic generator for restart seeds.
#[derive(Debug, Clone)]
struct SplitMix64(u64);

impl SplitMix64 {
    fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }

    /// Uniform in [0, 1).
    fn next_unit(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 / (1u64 << 53) as f64
    }
}
