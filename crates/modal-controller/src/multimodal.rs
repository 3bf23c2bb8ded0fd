//! The thesis's Fig. 4 controller.

use ew_query::{ErgonomicWorkspace, QueryCache};
use haptics::{GuidanceInput, Renderer, Wrench};
use nalgebra::{Isometry3, Point3, UnitQuaternion, Vector3};

use crate::Controller;
use crate::error::ControllerError;
use crate::safety::{Admission, Limiter, VelocityFilter, Watchdog, wrapped_difference};
use crate::settings::{Boundary, EwQueryPolicy, ModeSwitch, MultimodalSettings, RotationLaw};
use crate::so3;
use crate::warm::NextQuery;
use crate::{Command, Diagnostics, Fault, LeaderSample, Mode, Workspaces};

/// Safety margin on the inside bound against rounding in the transform and the distance, m.
const INSIDE_BOUND_MARGIN_M: f64 = 1e-9;

/// The rotation state of the mode law.
#[derive(Debug, Clone, Copy)]
enum RotationState {
    /// SO(3): desired `R_ref`, the accumulated offset `W = R_t`, the alignment `C`
    /// (`R_ref = W R_h C` in pose mode).
    So3 {
        desired: UnitQuaternion<f64>,
        workspace: UnitQuaternion<f64>,
        alignment: UnitQuaternion<f64>,
    },
    /// Fig. 4's Euler vectors: desired `r_ref`, the accumulated `r_offset` and the alignment `a`
    /// (`r_ref = r_h + r_offset + a` in pose mode).
    Euler {
        desired_rad: Vector3<f64>,
        offset_rad: Vector3<f64>,
        alignment_rad: Vector3<f64>,
    },
}

/// A ball in the shoulder frame that lies inside the EW (from the last exact query), and the
/// EW it belongs to (its [`EwKey`]).
#[derive(Debug, Clone, Copy)]
struct InsideBound {
    centre: Point3<f64>,
    radius_m: f64,
    ew_key: EwKey,
}

/// Identifies an EW's content for [`InsideBound`]: the mesh's checksum
/// ([`ErgonomicWorkspace::checksum`], computed once when the EW was built) and its vertex and
/// triangle counts. Never its memory address: another EW can take the place of a dropped one
/// (the bound must not carry over to it), and the same EW can be moved or cloned (the bound
/// stays true).
type EwKey = (u64, usize, usize);

/// The [`EwKey`] of an EW.
fn ew_key(ew: &ErgonomicWorkspace) -> EwKey {
    (ew.checksum(), ew.vertices().len(), ew.triangles().len())
}

/// The previous handle sample the increments are taken from.
#[derive(Debug, Clone, Copy)]
struct Previous {
    timestamp_s: f64,
    position: Point3<f64>,
    angles_rad: Vector3<f64>,
}

/// The ergonomics-based multimodal controller (Fig. 4): translation and rotation each switch
/// between pose mode (inside the EW: the follower follows the handle's increments, rotated by
/// the accumulated offset `R_t`) and velocity mode (outside: the guidance spring pulls the hand
/// back and the follower moves at `−s_p f_h` and `−s_r t_h`, which re-indexes the workspace).
///
/// See the crate documentation for an example and `docs/controller.md` for the laws.
#[derive(Debug, Clone)]
pub struct MultimodalController {
    settings: MultimodalSettings,
    renderer: Renderer,
    cache: QueryCache,
    next_query: NextQuery,
    inside_bound: Option<InsideBound>,
    watchdog: Watchdog,
    limiter: Limiter,
    filter: VelocityFilter,
    desired_position: Vector3<f64>,
    rotation: RotationState,
    previous: Option<Previous>,
    translation_mode: Mode,
    rotation_mode: Mode,
}

impl MultimodalController {
    /// A controller whose follower reference starts at `initial_reference` (the follower's
    /// current pose). The first sample anchors the handle to it.
    ///
    /// # Errors
    ///
    /// [`ControllerError::InvalidSetting`] / [`ControllerError::Guidance`] for a setting out of
    /// range, [`ControllerError::NonFiniteReference`] for a non-finite reference.
    pub fn new(
        settings: MultimodalSettings,
        initial_reference: &Isometry3<f64>,
    ) -> Result<Self, ControllerError> {
        settings.validate()?;
        check_reference(initial_reference)?;
        let renderer = Renderer::new(settings.guidance)?;
        let rotation = match settings.rotation_law {
            RotationLaw::So3 => RotationState::So3 {
                desired: initial_reference.rotation,
                workspace: UnitQuaternion::identity(),
                alignment: UnitQuaternion::identity(),
            },
            RotationLaw::ThesisEuler => RotationState::Euler {
                desired_rad: so3::euler_angles(&initial_reference.rotation),
                offset_rad: Vector3::zeros(),
                alignment_rad: Vector3::zeros(),
            },
        };
        Ok(Self {
            settings,
            renderer,
            cache: QueryCache::new(),
            next_query: NextQuery::default(),
            inside_bound: None,
            watchdog: Watchdog::new(settings.watchdog),
            limiter: Limiter::new(settings.limits, initial_reference),
            filter: VelocityFilter::new(settings.velocity_filter_cutoff_hz),
            desired_position: initial_reference.translation.vector,
            rotation,
            previous: None,
            translation_mode: Mode::Held,
            rotation_mode: Mode::Held,
        })
    }

    /// The settings in use.
    #[must_use]
    pub fn settings(&self) -> &MultimodalSettings {
        &self.settings
    }

    /// The accumulated rotation offset `R_t` (the thesis's `r_offset` as a rotation).
    #[must_use]
    pub fn workspace_rotation(&self) -> UnitQuaternion<f64> {
        match self.rotation {
            RotationState::So3 { workspace, .. } => workspace,
            RotationState::Euler { offset_rad, .. } => euler_rotation(&offset_rad),
        }
    }

    fn desired_rotation(&self) -> UnitQuaternion<f64> {
        match self.rotation {
            RotationState::So3 { desired, .. } => desired,
            RotationState::Euler { desired_rad, .. } => euler_rotation(&desired_rad),
        }
    }

    fn hold(&mut self, fault: Fault, dt_s: f64) -> Command {
        self.next_query.forget();
        self.renderer.reset();
        self.watchdog.forget_sample();
        self.limiter.brake(dt_s);
        self.previous = None;
        self.filter.reset();
        self.translation_mode = Mode::Held;
        self.rotation_mode = Mode::Held;
        // The mode law restarts from the held output.
        let reference = self.limiter.reference();
        self.desired_position = reference.translation.vector;
        self.set_desired_rotation(&reference.rotation);
        let mut diagnostics = Diagnostics::held(fault, reference, self.watchdog.age_s());
        diagnostics.workspace_rotation = self.workspace_rotation();
        diagnostics.reference_velocity_m_per_s = self.limiter.velocity();
        diagnostics.reference_angular_velocity_rad_per_s = self.limiter.angular_velocity();
        Command {
            follower_reference: reference,
            leader_wrench: Wrench::zero(),
            translation_mode: Mode::Held,
            rotation_mode: Mode::Held,
            diagnostics,
        }
    }

    /// Sets the desired rotation, keeping the law's offsets consistent on the next anchor.
    fn set_desired_rotation(&mut self, rotation: &UnitQuaternion<f64>) {
        match &mut self.rotation {
            RotationState::So3 { desired, .. } => *desired = *rotation,
            RotationState::Euler { desired_rad, .. } => {
                *desired_rad = so3::euler_angles(rotation);
            }
        }
    }

    fn run(&mut self, admission: Admission, workspaces: &Workspaces<'_>, dt_s: f64) -> Command {
        let (sample, fresh) = match admission {
            Admission::Fresh(s) => (s, true),
            Admission::Repeat(s) => (s, false),
            Admission::Rejected(fault) => return self.hold(fault, dt_s),
        };
        let placement = &workspaces.device_from_shoulder;
        let placement_finite = placement.translation.vector.iter().all(|x| x.is_finite())
            && placement.rotation.coords.iter().all(|x| x.is_finite());
        if !placement_finite {
            return self.hold(Fault::NonFiniteWorkspace, dt_s);
        }
        let p_h = sample.position_in_device_m;
        self.next_query.observe(&p_h);
        let p_in_shoulder = placement.inverse_transform_point(&p_h);
        let key = ew_key(workspaces.translational);
        let provably_inside = self.settings.ew_query == EwQueryPolicy::SkipWhileProvablyInside
            && self.inside_bound.is_some_and(|b| {
                b.ew_key == key
                    && (p_in_shoulder - b.centre).norm() < b.radius_m - INSIDE_BOUND_MARGIN_M
            });
        let ew = if provably_inside {
            None
        } else {
            let q = workspaces
                .translational
                .query_placed_cached(placement, &p_h, &mut self.cache);
            if !q.is_valid() {
                return self.hold(Fault::NonFiniteWorkspace, dt_s);
            }
            self.inside_bound = (q.inside && q.signed_distance_m < 0.0).then_some(InsideBound {
                centre: p_in_shoulder,
                radius_m: -q.signed_distance_m,
                ew_key: key,
            });
            Some(q)
        };
        let ew_inside = ew.is_none_or(|q| q.inside);
        let ew_distance_m = ew.map_or(0.0, |q| q.distance_m);
        let position_error_m = match ew {
            Some(q) if !q.inside => q.closest_point - p_h,
            _ => Vector3::zeros(),
        };
        let r_h = sample.rotation_angles_rad();
        let rq = workspaces.rotational.check(&r_h);

        // Anchor on the first sample and after a fault: no handle increment is passed on.
        let reanchored = self.previous.is_none();
        let previous = match self.previous {
            Some(previous) => previous,
            None => {
                let anchor = Previous {
                    timestamp_s: sample.timestamp_s,
                    position: p_h,
                    angles_rad: r_h,
                };
                self.anchor_rotation(&sample.rotation, &r_h);
                self.translation_mode = Mode::Held;
                self.rotation_mode = Mode::Held;
                anchor
            }
        };
        if fresh && !reanchored {
            self.filter.update(
                &(p_h - previous.position),
                &wrapped_difference(&r_h, &previous.angles_rad),
                sample.timestamp_s - previous.timestamp_s,
            );
        }

        // Modes, each channel on its own.
        let translation_mode = match (self.settings.boundary, self.translation_mode) {
            (Boundary::Hysteresis { band_m, .. }, Mode::Pose)
                if !ew_inside && ew_distance_m <= band_m =>
            {
                Mode::Pose
            }
            (Boundary::Hysteresis { .. }, Mode::Velocity) if !ew_inside => Mode::Velocity,
            _ if ew_inside => Mode::Pose,
            _ => Mode::Velocity,
        };
        let rotation_mode = match (self.settings.boundary, self.rotation_mode) {
            (Boundary::Hysteresis { band_rad, .. }, Mode::Pose)
                if !rq.inside && rq.violation_rad.amax() <= band_rad =>
            {
                Mode::Pose
            }
            (Boundary::Hysteresis { .. }, Mode::Velocity) if !rq.inside => Mode::Velocity,
            _ if rq.inside => Mode::Pose,
            _ => Mode::Velocity,
        };

        // Guidance (Appendix B): spring toward the closest EW point, box torque.
        let guidance = GuidanceInput {
            position_error_m,
            rotation_error_rad: -rq.violation_rad,
            velocity_m_per_s: self.filter.linear(),
            rotation_rate_rad_per_s: self.filter.angular(),
        };
        let rendered = self.renderer.render(&guidance, dt_s);

        // Rotation first: R_t of this cycle maps this cycle's translation (Fig. 4's order).
        let bumpless = self.settings.mode_switch == ModeSwitch::Bumpless;
        let entering_rotation_pose =
            rotation_mode == Mode::Pose && self.rotation_mode != Mode::Pose;
        let s_r = self.settings.rotation_scale_rad_per_s_per_n_m;
        let mut commanded_angular = Vector3::zeros();
        match &mut self.rotation {
            RotationState::So3 {
                desired,
                workspace,
                alignment,
            } => {
                if rotation_mode == Mode::Pose {
                    if bumpless && entering_rotation_pose && !reanchored {
                        // Bumpless: keep R_t, re-derive C so that R_t R_h C is the held reference.
                        *alignment = sample.rotation.inverse() * workspace.inverse() * *desired;
                        alignment.renormalize_fast();
                    }
                    *desired = *workspace * sample.rotation * *alignment;
                } else {
                    let omega = *workspace * (rendered.box_torque_n_m * -s_r);
                    commanded_angular = omega;
                    let increment = so3::exp(&(omega * dt_s));
                    *desired = increment * *desired;
                    *workspace = increment * *workspace;
                    workspace.renormalize_fast();
                }
                desired.renormalize_fast();
            }
            RotationState::Euler {
                desired_rad,
                offset_rad,
                alignment_rad,
            } => {
                if rotation_mode == Mode::Pose {
                    if bumpless && entering_rotation_pose && !reanchored {
                        *alignment_rad = *desired_rad - r_h - *offset_rad;
                    }
                    *desired_rad = r_h + *offset_rad + *alignment_rad;
                } else {
                    let rate = rendered.box_torque_n_m * -s_r;
                    commanded_angular = rate;
                    let increment = rate * dt_s;
                    *desired_rad += increment;
                    *offset_rad += increment;
                }
            }
        }
        let workspace_rotation = self.workspace_rotation();

        // Translation.
        let entering_translation_pose =
            translation_mode == Mode::Pose && self.translation_mode != Mode::Pose;
        let commanded_velocity = if translation_mode == Mode::Pose {
            let from = if bumpless && entering_translation_pose {
                p_h
            } else {
                previous.position
            };
            self.desired_position += workspace_rotation * (p_h - from);
            Vector3::zeros()
        } else {
            let velocity = workspace_rotation
                * (rendered.spring_force_n * -self.settings.velocity_scale_m_per_s_per_n);
            self.desired_position += velocity * dt_s;
            velocity
        };

        let desired_rotation = self.desired_rotation();
        if !(self.desired_position.iter().all(|x| x.is_finite())
            && desired_rotation.coords.iter().all(|x| x.is_finite()))
        {
            return self.hold(Fault::NonFiniteOutput, dt_s);
        }
        let desired_position = self.desired_position;
        let limits = self
            .limiter
            .track(&desired_position, &desired_rotation, dt_s);

        self.translation_mode = translation_mode;
        self.rotation_mode = rotation_mode;
        self.previous = Some(Previous {
            timestamp_s: sample.timestamp_s,
            position: p_h,
            angles_rad: r_h,
        });

        let translation_offset_m = desired_position - workspace_rotation * p_h.coords;
        Command {
            follower_reference: self.limiter.reference(),
            leader_wrench: rendered.wrench,
            translation_mode,
            rotation_mode,
            diagnostics: Diagnostics {
                fault: None,
                sample_age_s: self.watchdog.age_s(),
                reanchored,
                ew_query: ew,
                rotation_query: Some(rq),
                handle_rotation_rad: r_h,
                desired_reference: Isometry3::from_parts(desired_position.into(), desired_rotation),
                commanded_velocity_m_per_s: commanded_velocity,
                commanded_angular_velocity_rad_per_s: commanded_angular,
                reference_velocity_m_per_s: self.limiter.velocity(),
                reference_angular_velocity_rad_per_s: self.limiter.angular_velocity(),
                workspace_rotation,
                translation_offset_m,
                limits,
                haptic_limits: rendered.limits,
                passivity: rendered.passivity,
            },
        }
    }

    /// Anchors the rotation law to the handle so that the desired rotation is unchanged.
    fn anchor_rotation(&mut self, handle: &UnitQuaternion<f64>, handle_rad: &Vector3<f64>) {
        match &mut self.rotation {
            RotationState::So3 {
                desired,
                workspace,
                alignment,
            } => {
                // Keep R_t; choose C so that R_t R_h C equals the desired rotation.
                *alignment = handle.inverse() * workspace.inverse() * *desired;
                alignment.renormalize_fast();
            }
            RotationState::Euler {
                desired_rad,
                offset_rad,
                alignment_rad,
            } => {
                *alignment_rad = *desired_rad - handle_rad - *offset_rad;
            }
        }
    }
}

impl Controller for MultimodalController {
    fn step(&mut self, sample: &LeaderSample, workspaces: &Workspaces<'_>, dt_s: f64) -> Command {
        let admission = self.watchdog.admit(Some(sample), dt_s);
        self.run(admission, workspaces, dt_s)
    }

    fn step_without_sample(&mut self, workspaces: &Workspaces<'_>, dt_s: f64) -> Command {
        let admission = self.watchdog.admit(None, dt_s);
        self.run(admission, workspaces, dt_s)
    }

    fn prepare_next(&mut self, workspaces: &Workspaces<'_>) {
        self.next_query.warm(workspaces);
    }

    fn update_settings(&mut self, settings: &MultimodalSettings) -> Result<(), ControllerError> {
        settings.validate()?;
        if settings.rotation_law != self.settings.rotation_law {
            return Err(ControllerError::NotChangeableWhileRunning {
                field: "rotation_law",
            });
        }
        self.renderer.set_settings(settings.guidance)?;
        self.limiter.set_limits(settings.limits);
        self.watchdog.set_settings(settings.watchdog);
        self.filter
            .set_cutoff_hz(settings.velocity_filter_cutoff_hz);
        if settings.ew_query != self.settings.ew_query {
            self.inside_bound = None;
        }
        self.settings = *settings;
        Ok(())
    }

    fn follower_reference(&self) -> Isometry3<f64> {
        self.limiter.reference()
    }

    fn reset(&mut self, follower_reference: &Isometry3<f64>) -> Result<(), ControllerError> {
        check_reference(follower_reference)?;
        self.limiter.reset(follower_reference);
        self.next_query.forget();
        self.inside_bound = None;
        self.renderer.reset();
        self.filter.reset();
        self.watchdog.restart();
        self.previous = None;
        self.desired_position = follower_reference.translation.vector;
        self.set_desired_rotation(&follower_reference.rotation);
        self.translation_mode = Mode::Held;
        self.rotation_mode = Mode::Held;
        Ok(())
    }
}

/// The rotation of Euler angles `(x, y, z)`: `Rz(z) Ry(y) Rx(x)`.
pub(crate) fn euler_rotation(angles_rad: &Vector3<f64>) -> UnitQuaternion<f64> {
    UnitQuaternion::from_euler_angles(angles_rad.x, angles_rad.y, angles_rad.z)
}

/// Rejects a non-finite reference.
pub(crate) fn check_reference(reference: &Isometry3<f64>) -> Result<(), ControllerError> {
    if !reference.translation.vector.iter().all(|x| x.is_finite()) {
        return Err(ControllerError::NonFiniteReference {
            what: "translation",
        });
    }
    if !reference.rotation.coords.iter().all(|x| x.is_finite()) {
        return Err(ControllerError::NonFiniteReference { what: "rotation" });
    }
    Ok(())
}
