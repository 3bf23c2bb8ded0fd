//! The baselines with the same interface: the conventional pose–pose controller and the
//! clutch-based indexing controller.

use ew_query::QueryCache;
use haptics::Wrench;
use nalgebra::{Isometry3, Point3, UnitQuaternion, Vector3};

use crate::Controller;
use crate::error::ControllerError;
use crate::multimodal::check_reference;
use crate::safety::{Admission, Limiter, Watchdog};
use crate::settings::{BaselineSettings, MultimodalSettings};
use crate::warm::NextQuery;
use crate::{ClutchPedal, Command, Diagnostics, Fault, LeaderSample, Mode, Workspaces};

/// Whether the pose–pose core reads the clutch pedal.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Pedal {
    Ignored,
    Read,
}

/// Handle and desired reference at the moment of anchoring.
#[derive(Debug, Clone, Copy)]
struct Anchor {
    handle_position: Point3<f64>,
    handle_rotation: UnitQuaternion<f64>,
    reference_position: Vector3<f64>,
    reference_rotation: UnitQuaternion<f64>,
}

/// The shared pose–pose core: `p_ref = p_ref,a + (p_h − p_h,a)`,
/// `R_ref = (R_h R_h,a⁻¹) R_ref,a` from the last anchor `a`.
#[derive(Debug, Clone)]
struct PosePose {
    settings: BaselineSettings,
    pedal: Pedal,
    watchdog: Watchdog,
    limiter: Limiter,
    cache: QueryCache,
    next_query: NextQuery,
    desired_position: Vector3<f64>,
    desired_rotation: UnitQuaternion<f64>,
    anchor: Option<Anchor>,
}

impl PosePose {
    fn new(
        settings: BaselineSettings,
        pedal: Pedal,
        initial: &Isometry3<f64>,
    ) -> Result<Self, ControllerError> {
        settings.validate()?;
        check_reference(initial)?;
        Ok(Self {
            settings,
            pedal,
            watchdog: Watchdog::new(settings.watchdog),
            limiter: Limiter::new(settings.limits, initial),
            cache: QueryCache::new(),
            next_query: NextQuery::default(),
            desired_position: initial.translation.vector,
            desired_rotation: initial.rotation,
            anchor: None,
        })
    }

    fn hold(&mut self, fault: Fault, dt_s: f64) -> Command {
        self.next_query.forget();
        self.watchdog.forget_sample();
        self.limiter.brake(dt_s);
        self.anchor = None;
        let reference = self.limiter.reference();
        self.desired_position = reference.translation.vector;
        self.desired_rotation = reference.rotation;
        let mut diagnostics = Diagnostics::held(fault, reference, self.watchdog.age_s());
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

    fn run(&mut self, admission: Admission, workspaces: &Workspaces<'_>, dt_s: f64) -> Command {
        let sample = match admission {
            Admission::Fresh(s) | Admission::Repeat(s) => s,
            Admission::Rejected(fault) => return self.hold(fault, dt_s),
        };
        let p_h = sample.position_in_device_m;
        self.next_query.observe(&p_h);
        let r_h = sample.rotation_angles_rad();
        // The EW is not used for control here, only reported (the thesis plots the distance to
        // the EW for the conventional controller too).
        let placement = &workspaces.device_from_shoulder;
        let placement_finite = placement.translation.vector.iter().all(|x| x.is_finite())
            && placement.rotation.coords.iter().all(|x| x.is_finite());
        let ew = placement_finite
            .then(|| {
                workspaces
                    .translational
                    .query_placed_cached(placement, &p_h, &mut self.cache)
            })
            .filter(ew_query::Query::is_valid);
        let rq = workspaces.rotational.check(&r_h);

        let clutched = self.pedal == Pedal::Read && sample.clutch == ClutchPedal::Pressed;
        let mut reanchored = false;
        let mode = if clutched {
            self.anchor = None;
            Mode::Clutched
        } else {
            let anchor = match self.anchor {
                Some(anchor) => anchor,
                None => {
                    reanchored = true;
                    let anchor = Anchor {
                        handle_position: p_h,
                        handle_rotation: sample.rotation,
                        reference_position: self.desired_position,
                        reference_rotation: self.desired_rotation,
                    };
                    self.anchor = Some(anchor);
                    anchor
                }
            };
            self.desired_position = anchor.reference_position + (p_h - anchor.handle_position);
            let mut rotation =
                sample.rotation * anchor.handle_rotation.inverse() * anchor.reference_rotation;
            rotation.renormalize_fast();
            self.desired_rotation = rotation;
            Mode::Pose
        };
        let limits = self
            .limiter
            .track(&self.desired_position, &self.desired_rotation, dt_s);
        let reference = self.limiter.reference();
        Command {
            follower_reference: reference,
            leader_wrench: Wrench::zero(),
            translation_mode: mode,
            rotation_mode: mode,
            diagnostics: Diagnostics {
                fault: None,
                sample_age_s: self.watchdog.age_s(),
                reanchored,
                ew_query: ew,
                rotation_query: Some(rq),
                handle_rotation_rad: r_h,
                desired_reference: Isometry3::from_parts(
                    self.desired_position.into(),
                    self.desired_rotation,
                ),
                commanded_velocity_m_per_s: Vector3::zeros(),
                commanded_angular_velocity_rad_per_s: Vector3::zeros(),
                reference_velocity_m_per_s: self.limiter.velocity(),
                reference_angular_velocity_rad_per_s: self.limiter.angular_velocity(),
                workspace_rotation: UnitQuaternion::identity(),
                translation_offset_m: self.desired_position - p_h.coords,
                limits,
                haptic_limits: haptics::LimitsActive::default(),
                passivity: haptics::PassivityReport::default(),
            },
        }
    }

    fn update_settings(&mut self, settings: &BaselineSettings) -> Result<(), ControllerError> {
        settings.validate()?;
        self.limiter.set_limits(settings.limits);
        self.watchdog.set_settings(settings.watchdog);
        self.settings = *settings;
        Ok(())
    }

    fn reset(&mut self, reference: &Isometry3<f64>) -> Result<(), ControllerError> {
        check_reference(reference)?;
        self.limiter.reset(reference);
        self.next_query.forget();
        self.watchdog.restart();
        self.anchor = None;
        self.desired_position = reference.translation.vector;
        self.desired_rotation = reference.rotation;
        Ok(())
    }
}

/// The one [`Controller`] implementation of the pose–pose baselines: both delegate to their
/// [`PosePose`] core (they differ only in whether the core reads the pedal).
macro_rules! pose_pose_controller {
    ($controller:ty) => {
        impl Controller for $controller {
            fn step(
                &mut self,
                sample: &LeaderSample,
                workspaces: &Workspaces<'_>,
                dt_s: f64,
            ) -> Command {
                let admission = self.core.watchdog.admit(Some(sample), dt_s);
                self.core.run(admission, workspaces, dt_s)
            }

            fn step_without_sample(&mut self, workspaces: &Workspaces<'_>, dt_s: f64) -> Command {
                let admission = self.core.watchdog.admit(None, dt_s);
                self.core.run(admission, workspaces, dt_s)
            }

            fn prepare_next(&mut self, workspaces: &Workspaces<'_>) {
                self.core.next_query.warm(workspaces);
            }

            fn update_settings(
                &mut self,
                settings: &MultimodalSettings,
            ) -> Result<(), ControllerError> {
                self.core.update_settings(&BaselineSettings::from(settings))
            }

            fn follower_reference(&self) -> Isometry3<f64> {
                self.core.limiter.reference()
            }

            fn reset(
                &mut self,
                follower_reference: &Isometry3<f64>,
            ) -> Result<(), ControllerError> {
                self.core.reset(follower_reference)
            }
        }
    };
}

/// The conventional controller the thesis compares against: pose–pose, 1:1, no scaling and no
/// guidance force. The follower's displacement equals the handle's since the first sample (the
/// leader's workspace limits bind). Shares the safety layer (limits, watchdog, NaN guard).
#[derive(Debug, Clone)]
pub struct ConventionalController {
    core: PosePose,
}

impl ConventionalController {
    /// A controller whose reference starts at `initial_reference`; the first sample anchors.
    ///
    /// # Errors
    ///
    /// [`ControllerError::InvalidSetting`] for a setting out of range,
    /// [`ControllerError::NonFiniteReference`] for a non-finite reference.
    pub fn new(
        settings: BaselineSettings,
        initial_reference: &Isometry3<f64>,
    ) -> Result<Self, ControllerError> {
        Ok(Self {
            core: PosePose::new(settings, Pedal::Ignored, initial_reference)?,
        })
    }

    /// The settings in use.
    #[must_use]
    pub fn settings(&self) -> &BaselineSettings {
        &self.core.settings
    }
}

pose_pose_controller!(ConventionalController);

/// The classic clutch-based indexing controller: pose–pose 1:1 while the pedal is released;
/// while it is pressed ([`LeaderSample::clutch`]) the follower holds and the handle can be
/// moved back to a comfortable place; on release the mapping re-anchors there. No guidance force.
#[derive(Debug, Clone)]
pub struct ClutchController {
    core: PosePose,
}

impl ClutchController {
    /// A controller whose reference starts at `initial_reference`; the first sample with the
    /// pedal released anchors.
    ///
    /// # Errors
    ///
    /// As [`ConventionalController::new`].
    pub fn new(
        settings: BaselineSettings,
        initial_reference: &Isometry3<f64>,
    ) -> Result<Self, ControllerError> {
        Ok(Self {
            core: PosePose::new(settings, Pedal::Read, initial_reference)?,
        })
    }

    /// The settings in use.
    #[must_use]
    pub fn settings(&self) -> &BaselineSettings {
        &self.core.settings
    }
}

pose_pose_controller!(ClutchController);
