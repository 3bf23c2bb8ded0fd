//! The one controller factory: which controller, by name, built behind the [`Controller`] trait.

use nalgebra::Isometry3;

use crate::error::ControllerError;
use crate::settings::{BaselineSettings, MultimodalSettings};
use crate::{ClutchController, Controller, ConventionalController, MultimodalController};

/// Which controller to run. Every adapter (teleop-sim, the ROS commander, teleop-runtime) picks
/// its controller through this one type and [`ControllerKind::build`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
#[cfg_attr(
    feature = "serde",
    derive(serde::Serialize, serde::Deserialize),
    serde(rename_all = "kebab-case")
)]
pub enum ControllerKind {
    /// [`MultimodalController`], based on [`MultimodalSettings::default`] (SO(3) rotations,
    /// every safety feature).
    Proposed,
    /// [`MultimodalController`], based on [`MultimodalSettings::thesis`] (Fig. 4 as published).
    ProposedThesis,
    /// [`ConventionalController`]: pose–pose 1:1, the thesis's baseline.
    Conventional,
    /// [`ClutchController`]: pose–pose 1:1 with clutch indexing.
    Clutch,
}

impl ControllerKind {
    /// Every kind, in declaration order.
    pub const ALL: [Self; 4] = [
        Self::Proposed,
        Self::ProposedThesis,
        Self::Conventional,
        Self::Clutch,
    ];

    /// The kind's one spelling in files, tables and parameters (what [`std::fmt::Display`]
    /// writes): `proposed`, `proposed-thesis`, `conventional` or `clutch`.
    #[must_use]
    pub const fn name(self) -> &'static str {
        match self {
            Self::Proposed => "proposed",
            Self::ProposedThesis => "proposed-thesis",
            Self::Conventional => "conventional",
            Self::Clutch => "clutch",
        }
    }

    /// The kind named `name` (as [`ControllerKind::name`] writes it).
    ///
    /// # Errors
    ///
    /// [`ControllerError::UnknownKind`] for any other name.
    pub fn from_name(name: &str) -> Result<Self, ControllerError> {
        Self::ALL
            .into_iter()
            .find(|k| k.name() == name)
            .ok_or_else(|| ControllerError::UnknownKind {
                name: name.to_owned(),
            })
    }

    /// The settings this kind starts from: [`MultimodalSettings::thesis`] for
    /// [`ControllerKind::ProposedThesis`], [`MultimodalSettings::default`] for the others (the
    /// baselines read only its `limits` and `watchdog`).
    #[must_use]
    pub fn default_settings(self) -> MultimodalSettings {
        match self {
            Self::ProposedThesis => MultimodalSettings::thesis(),
            Self::Proposed | Self::Conventional | Self::Clutch => MultimodalSettings::default(),
        }
    }

    /// Builds the controller with `settings`, its reference starting at `initial_reference`
    /// (the follower's measured pose). The pose–pose baselines take `settings.limits` and
    /// `settings.watchdog` ([`BaselineSettings::from`]).
    ///
    /// # Errors
    ///
    /// As the controller's `new`: [`ControllerError::InvalidSetting`] /
    /// [`ControllerError::Guidance`] for a setting out of range,
    /// [`ControllerError::NonFiniteReference`] for a non-finite reference.
    pub fn build(
        self,
        settings: &MultimodalSettings,
        initial_reference: &Isometry3<f64>,
    ) -> Result<Box<dyn Controller + Send>, ControllerError> {
        Ok(match self {
            Self::Proposed | Self::ProposedThesis => {
                Box::new(MultimodalController::new(*settings, initial_reference)?)
            }
            Self::Conventional => Box::new(ConventionalController::new(
                BaselineSettings::from(settings),
                initial_reference,
            )?),
            Self::Clutch => Box::new(ClutchController::new(
                BaselineSettings::from(settings),
                initial_reference,
            )?),
        })
    }
}

impl std::fmt::Display for ControllerKind {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

impl std::str::FromStr for ControllerKind {
    type Err = ControllerError;

    fn from_str(s: &str) -> Result<Self, Self::Err> {
        Self::from_name(s)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{Command, Mode};

    #[test]
    fn every_kind_reads_back_from_its_one_name() {
        for kind in ControllerKind::ALL {
            assert_eq!(ControllerKind::from_name(&kind.to_string()), Ok(kind));
        }
        let e = ControllerKind::from_name("thesis").unwrap_err().to_string();
        assert_eq!(
            e,
            "controller `thesis` is unknown, allowed proposed, proposed-thesis, conventional or clutch"
        );
    }

    #[test]
    fn modes_have_one_spelling() {
        let names: Vec<String> = Mode::ALL.iter().map(ToString::to_string).collect();
        assert_eq!(names, ["pose", "velocity", "clutched", "held"]);
        for mode in Mode::ALL {
            assert_eq!(Mode::from_name(mode.as_str()), Some(mode));
        }
        assert_eq!(Mode::from_name("hold"), None);
    }

    #[test]
    fn the_factory_builds_at_the_given_reference_with_the_kinds_settings() {
        let start = Isometry3::translation(0.4, -0.1, 0.3);
        for kind in ControllerKind::ALL {
            let c = kind.build(&kind.default_settings(), &start).unwrap();
            assert_eq!(c.follower_reference(), start, "{kind}");
        }
        let mut bad = MultimodalSettings::default();
        bad.limits.max_linear_velocity_m_per_s = Some(-1.0);
        for kind in ControllerKind::ALL {
            assert!(kind.build(&bad, &start).is_err(), "{kind}");
        }
        assert_eq!(
            ControllerKind::ProposedThesis.default_settings(),
            MultimodalSettings::thesis()
        );
    }

    #[test]
    fn settings_change_between_steps_without_a_jump_or_are_refused() {
        use crate::{LeaderSample, Workspaces};
        use ew_query::{ErgonomicWorkspace, RotationalWorkspace, shapes};
        use nalgebra::{Point3, UnitQuaternion};
        let (v, t) = shapes::axis_aligned_box(
            Point3::new(-0.05, -0.05, -0.05),
            Point3::new(0.05, 0.05, 0.05),
        );
        let ew = ErgonomicWorkspace::from_mesh(v, t).unwrap();
        let ws = Workspaces {
            translational: &ew,
            device_from_shoulder: Isometry3::identity(),
            rotational: RotationalWorkspace::default(),
        };
        let at = |k: u32, x: f64| {
            LeaderSample::new(
                f64::from(k) * 1e-3,
                Point3::new(x, 0.0, 0.0),
                UnitQuaternion::identity(),
            )
        };
        for kind in ControllerKind::ALL {
            let settings = kind.default_settings();
            let mut c = kind.build(&settings, &Isometry3::identity()).unwrap();
            // 2 cm past the +x face for 0.5 s (velocity mode for the proposed kinds).
            let mut last = c.step(&at(0, 0.0), &ws, 1e-3);
            for k in 1..500 {
                last = c.step(&at(k, 0.07), &ws, 1e-3);
            }
            let mut faster = settings;
            faster.velocity_scale_m_per_s_per_n *= 2.0;
            faster.limits = crate::MotionLimits::default();
            c.update_settings(&faster).unwrap();
            let next = c.step(&at(500, 0.07), &ws, 1e-3);
            let step_m = (next.follower_reference.translation.vector
                - last.follower_reference.translation.vector)
                .norm();
            assert!(step_m <= 0.25e-3 * (1.0 + 1e-9), "{kind}: {step_m}");
            if kind == ControllerKind::Proposed {
                let v = |c: &Command| c.diagnostics.commanded_velocity_m_per_s.norm();
                assert!((v(&next) / v(&last) - 2.0).abs() < 1e-6, "{kind}");
            }
            let mut bad = faster;
            bad.watchdog.stale_after_s = 0.0;
            let e = c.update_settings(&bad).unwrap_err().to_string();
            assert!(e.contains("watchdog.stale_after_s"), "{kind}: {e}");
        }
        let mut c = ControllerKind::Proposed
            .build(&MultimodalSettings::default(), &Isometry3::identity())
            .unwrap();
        let e = c
            .update_settings(&MultimodalSettings::thesis())
            .unwrap_err();
        assert_eq!(
            e,
            ControllerError::NotChangeableWhileRunning {
                field: "rotation_law"
            }
        );
    }

    #[cfg(feature = "serde")]
    fn modal_controller_guidance(stiffness_n_per_m: f64) -> haptics::GuidanceSettings {
        haptics::GuidanceSettings {
            stiffness_n_per_m,
            ..haptics::GuidanceSettings::default()
        }
    }

    #[cfg(feature = "serde")]
    #[test]
    fn settings_read_from_json_with_defaults_for_unset_fields() {
        let s: MultimodalSettings = serde_json::from_str(
            r#"{"velocity_scale_m_per_s_per_n": 0.05, "guidance": {"stiffness_n_per_m": 150.0},
                "boundary": {"hysteresis": {"band_m": 0.003, "band_rad": 0.0}},
                "rotation_law": "thesis_euler"}"#,
        )
        .unwrap();
        let defaults = MultimodalSettings::default();
        let expected = MultimodalSettings {
            velocity_scale_m_per_s_per_n: 0.05,
            guidance: modal_controller_guidance(150.0),
            boundary: crate::Boundary::Hysteresis {
                band_m: 0.003,
                band_rad: 0.0,
            },
            rotation_law: crate::RotationLaw::ThesisEuler,
            ..defaults
        };
        assert_eq!(s, expected);
        let back: MultimodalSettings =
            serde_json::from_str(&serde_json::to_string(&MultimodalSettings::thesis()).unwrap())
                .unwrap();
        assert_eq!(back, MultimodalSettings::thesis());
        let e = serde_json::from_str::<MultimodalSettings>(r#"{"position_scale_m_per_n_s": 0.05}"#)
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("unknown field `position_scale_m_per_n_s`"),
            "{e}"
        );
        let kind: ControllerKind = serde_json::from_str(r#""proposed-thesis""#).unwrap();
        assert_eq!(kind, ControllerKind::ProposedThesis);
    }
}
