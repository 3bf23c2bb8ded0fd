#![doc = include_str!("../README.md")]
//!
//! ## API
//!
//! Per-operator Ergonomic Workspace (EW): a parallel sweep of the teleoperation thesis's
//! 4-DoF arm, an exact RULA-1 membership reference, a closed manifold mesh, measured
//! fidelity, and files (EW file through ew-query, PLY, OBJ, STL, labelled cloud, preview).
//!
//! Pipeline ([`build`]):
//!
//! 1. [`OperatorProfile`]: arm lengths, which arm, the shoulder's pose in the device frame,
//!    the palm offset, the sweep's sampling and resolution, the arm-only RULA thresholds.
//! 2. [`sweep`]: elbow points on the sphere (the thesis's filter) × elbow bend × upper-arm
//!    rotation of the human arm model ([`arm_model`]), scored with rula-core's arm-only RULA;
//!    the RULA-1 cloud.
//! 3. [`exact::ExactSet`]: decides whether a point is in the exact RULA-1 set.
//! 4. [`reconstruct()`]: occupancy from the cloud, exact classification of the grid,
//!    marching tetrahedra with exact (bisected) vertices, a topological proof ([`reconstruct::check_mesh`]).
//! 5. [`fidelity`]: recall, precision and the Hausdorff distance against the exact set.
//! 6. [`export`]: the EW file (ew-query's format), PLY/OBJ/STL, the labelled cloud, the preview.
//!
//! All frames: the shoulder at the origin, y forward, z up, metres; the sweep works in the
//! arm's own frame (x lateral) and the output is mirrored for the left arm.
//!
//! ```
//! use ew_builder::{build, BuildSettings, OperatorProfile};
//!
//! // A coarse build for the example; `build_default()` gives the full-resolution one.
//! let mut profile = OperatorProfile::default();
//! profile.resolution_m = 0.01;
//! profile.sweep.elbow_points = 1500;
//! let built = build(&profile, &BuildSettings { targets: None, ..BuildSettings::default() })?;
//! assert!(built.mesh.volume_m3 > 0.0);
//! let ew = built.workspace()?;
//! assert!(ew.inside(&ew_builder::nalgebra::Point3::new(0.0, 0.29, -0.30)));
//! assert!(built.fidelity.recall > 0.95);
//! # Ok::<(), ew_builder::EwBuilderError>(())
//! ```

use std::time::Instant;

use ew_query::{ErgonomicWorkspace, EwFile, EwMetadata};
use nalgebra::Point3;
use serde::Serialize;

pub mod arm_model;
mod error;
pub mod exact;
pub mod export;
pub mod fidelity;
pub mod preview;
pub mod profile;
pub mod reconstruct;
pub mod rims;
pub mod simplify;
pub mod sweep;

pub use error::EwBuilderError;
pub use ew_query;
pub use exact::ExactSet;
pub use fidelity::{FidelityReport, FidelitySettings};
pub use nalgebra;
pub use profile::{
    AngleRange, Arm, HumeralRotationLimits, OperatorProfile, ShoulderPose, SweepSettings,
};
pub use reconstruct::{
    Mesh, MeshStats, ReconstructSettings, ReconstructStats, check_mesh, reconstruct,
};
pub use rims::{BandEdgeSampling, RimSettings, RimStats, refine_rims};
pub use rula_core;
pub use simplify::{SimplifySettings, SimplifyStats, simplify};
pub use sweep::{
    LabelledCloud, LocatorSettings, SweepPlan, SweepStats, sweep_labelled, sweep_rula1,
};

/// The fidelity a build must reach; the defaults are the issue's targets.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct FidelityTargets {
    /// Smallest acceptable recall. Default 0.995.
    pub min_recall: f64,
    /// Smallest acceptable precision. Default 0.99.
    pub min_precision: f64,
    /// Largest acceptable symmetric Hausdorff distance, metres. Default 0.005 (the issue's
    /// target). The band-edge rims, where the 7.5 mm grid left set points about 1 cm outside
    /// the mesh, are brought within 2 mm by the rim refinement ([`BuildSettings::rims`],
    /// `docs/ew-builder.md`, "Band-edge rims"); without it the default EW misses this target.
    pub max_hausdorff_m: f64,
}

impl Default for FidelityTargets {
    fn default() -> Self {
        Self {
            min_recall: 0.995,
            min_precision: 0.99,
            max_hausdorff_m: 0.005,
        }
    }
}

impl FidelityTargets {
    /// Checks a report against the targets.
    ///
    /// # Errors
    /// [`EwBuilderError::FidelityBelowTarget`] naming the first figure that misses.
    pub fn check(&self, report: &FidelityReport) -> Result<(), EwBuilderError> {
        if report.recall < self.min_recall {
            return Err(EwBuilderError::FidelityBelowTarget {
                figure: "recall",
                value: report.recall,
                required: format!(">= {}", self.min_recall),
            });
        }
        if report.precision < self.min_precision {
            return Err(EwBuilderError::FidelityBelowTarget {
                figure: "precision",
                value: report.precision,
                required: format!(">= {}", self.min_precision),
            });
        }
        if report.hausdorff_m > self.max_hausdorff_m {
            return Err(EwBuilderError::FidelityBelowTarget {
                figure: "hausdorff_m",
                value: report.hausdorff_m,
                required: format!("<= {}", self.max_hausdorff_m),
            });
        }
        Ok(())
    }
}

/// How a build runs (everything about the operator is in the [`OperatorProfile`]).
#[derive(Debug, Clone, PartialEq)]
pub struct BuildSettings {
    /// Dilation of the occupied cells before exact classification. Default 2.
    pub band_cells: usize,
    /// Halvings per mesh vertex. Default 5.
    pub bisection_steps: u32,
    /// The dense sweep that locates the RULA-1 set for the reconstruction. Default `None`:
    /// [`LocatorSettings::for_resolution`] of the profile's resolution.
    pub locator: Option<LocatorSettings>,
    /// Fidelity sampling. Default: see [`FidelitySettings`].
    pub fidelity: FidelitySettings,
    /// When set, a build that misses these targets fails (and so writes nothing).
    /// Default the issue's targets.
    pub targets: Option<FidelityTargets>,
    /// Free text stored as the EW file's `created_by`. Default `"ew-builder"`.
    pub created_by: String,
    /// Error-bounded simplification of the reconstructed mesh before fidelity is measured.
    /// Default `Some` of [`SimplifySettings::default`] (0.5 mm); `None` keeps the marching
    /// tetrahedra mesh as it is.
    pub simplify: Option<SimplifySettings>,
    /// Rim refinement after simplification ([`rims::refine_rims`]): band-edge boundary
    /// points farther outside the mesh than its tolerance are inserted, resampled more
    /// densely where the mesh missed. Default `Some` of [`RimSettings::default`]: on the
    /// default EW no point of the dense references lies more than 2 mm outside the mesh
    /// (`docs/ew-builder.md`, "Band-edge rims"); `None` keeps the simplified mesh.
    pub rims: Option<RimSettings>,
}

impl Default for BuildSettings {
    fn default() -> Self {
        Self {
            band_cells: 2,
            bisection_steps: 5,
            locator: None,
            fidelity: FidelitySettings::default(),
            targets: Some(FidelityTargets::default()),
            created_by: "ew-builder".to_owned(),
            simplify: Some(SimplifySettings::default()),
            rims: Some(RimSettings::default()),
        }
    }
}

/// The stage a build has reached (for progress bars).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[non_exhaustive]
pub enum BuildStage {
    /// Sweeping the arm.
    Sweep,
    /// Classifying the grid and meshing.
    Reconstruct,
    /// Simplifying the mesh within the error bound.
    Simplify,
    /// Inserting the band-edge rims the grid cut.
    Rims,
    /// Measuring fidelity.
    Fidelity,
    /// Assembling the EW file.
    Assemble,
}

/// Wall-clock seconds per stage.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize)]
pub struct Timings {
    /// The sweep.
    pub sweep_s: f64,
    /// Reconstruction (classification, marching tetrahedra, weld, check).
    pub reconstruct_s: f64,
    /// Simplification (0 when disabled).
    pub simplify_s: f64,
    /// Rim refinement (0 when disabled).
    pub rims_s: f64,
    /// Fidelity measurement (including building the query structure).
    pub fidelity_s: f64,
    /// Assembling and validating the EW file.
    pub assemble_s: f64,
}

/// Everything a build produced.
#[derive(Debug, Clone)]
pub struct Build {
    /// The profile it was built from.
    pub profile: OperatorProfile,
    /// The EW file (mesh in the output shoulder frame, metadata, fidelity), not yet written.
    pub ew_file: EwFile,
    /// The mesh in the arm's own frame (before mirroring and the palm offset).
    pub mesh_in_arm: Mesh,
    /// The RULA-1 cloud in the arm's own frame.
    pub rula1_in_arm: Vec<Point3<f64>>,
    /// Sweep counts.
    pub sweep: SweepStats,
    /// Reconstruction counts.
    pub reconstruction: ReconstructStats,
    /// What the simplification did (`None` when disabled).
    pub simplification: Option<SimplifyStats>,
    /// What the rim refinement did (`None` when disabled).
    pub rims: Option<RimStats>,
    /// What the mesh check proved.
    pub mesh: MeshStats,
    /// The fidelity figures.
    pub fidelity: FidelityReport,
    /// Time per stage.
    pub timings: Timings,
}

impl Build {
    /// The query structure of the EW (output shoulder frame).
    ///
    /// # Errors
    /// [`EwBuilderError::Ew`] if ew-query rejects the mesh (never expected after a build).
    pub fn workspace(&self) -> Result<ErgonomicWorkspace, EwBuilderError> {
        Ok(ErgonomicWorkspace::from_file(&self.ew_file)?)
    }

    /// A JSON summary of the build (counts, mesh check, fidelity, timings).
    #[must_use]
    pub fn summary_json(&self) -> serde_json::Value {
        serde_json::json!({
            "builder": self.ew_file.metadata.builder,
            "resolution_m": self.profile.resolution_m,
            "arm": self.profile.arm,
            "sweep": self.sweep,
            "reconstruction": self.reconstruction,
            "simplification": self.simplification,
            "rims": self.rims,
            "mesh": self.mesh,
            "fidelity": self.fidelity,
            "timings": self.timings,
        })
    }
}

/// Builds the EW of the thesis's operator with the default settings: the quick entry point
/// for simulations and demos.
///
/// # Errors
/// As [`build`].
pub fn build_default() -> Result<Build, EwBuilderError> {
    build(&OperatorProfile::default(), &BuildSettings::default())
}

/// Builds the EW of `profile`.
///
/// # Errors
/// An invalid profile, an empty workspace, a mesh that fails its check, fidelity below
/// `settings.targets`, or ew-query rejecting the result.
pub fn build(profile: &OperatorProfile, settings: &BuildSettings) -> Result<Build, EwBuilderError> {
    build_with_progress(profile, settings, &mut |_| {})
}

/// As [`build`], calling `progress` as each stage starts.
///
/// # Errors
/// As [`build`].
pub fn build_with_progress(
    profile: &OperatorProfile,
    settings: &BuildSettings,
    progress: &mut dyn FnMut(BuildStage),
) -> Result<Build, EwBuilderError> {
    profile.validate()?;
    let mut timings = Timings::default();

    progress(BuildStage::Sweep);
    let start = Instant::now();
    let (rula1, sweep) = sweep_rula1(profile);
    timings.sweep_s = start.elapsed().as_secs_f64();
    if rula1.is_empty() {
        return Err(EwBuilderError::EmptyWorkspace {
            configurations: sweep.configurations,
        });
    }

    progress(BuildStage::Reconstruct);
    let start = Instant::now();
    let exact = ExactSet::new(profile);
    let reconstruction_settings = ReconstructSettings {
        resolution_m: profile.resolution_m,
        band_cells: settings.band_cells,
        bisection_steps: settings.bisection_steps,
    };
    let locator_settings = settings
        .locator
        .unwrap_or_else(|| LocatorSettings::for_resolution(profile.resolution_m));
    let locator = SweepPlan::locator(profile, &locator_settings);
    let (mesh_in_arm, reconstruction) = reconstruct(&exact, &locator, &reconstruction_settings)?;
    let mut mesh_stats = reconstruction.mesh;
    timings.reconstruct_s = start.elapsed().as_secs_f64();

    let (mesh_in_arm, simplification) = match &settings.simplify {
        Some(simplify_settings) => {
            progress(BuildStage::Simplify);
            let start = Instant::now();
            let (mesh, stats) = simplify(&mesh_in_arm, simplify_settings)?;
            timings.simplify_s = start.elapsed().as_secs_f64();
            mesh_stats = stats.mesh;
            (mesh, Some(stats))
        }
        None => (mesh_in_arm, None),
    };

    let (mesh_in_arm, rims) = match &settings.rims {
        Some(rim_settings) => {
            progress(BuildStage::Rims);
            let start = Instant::now();
            let (mesh, stats) = refine_rims(
                &mesh_in_arm,
                &exact,
                &rula1,
                profile.resolution_m,
                rim_settings,
            )?;
            timings.rims_s = start.elapsed().as_secs_f64();
            mesh_stats = stats.mesh;
            (mesh, Some(stats))
        }
        None => (mesh_in_arm, None),
    };

    progress(BuildStage::Fidelity);
    let start = Instant::now();
    let ew_in_arm =
        ErgonomicWorkspace::from_mesh(mesh_in_arm.vertices.clone(), mesh_in_arm.triangles.clone())?;
    let fidelity = fidelity::measure(
        &ew_in_arm,
        &mesh_in_arm,
        &exact,
        &rula1,
        &reconstruction_settings,
        &settings.fidelity,
    );
    timings.fidelity_s = start.elapsed().as_secs_f64();
    if let Some(targets) = &settings.targets {
        targets.check(&fidelity)?;
    }

    progress(BuildStage::Assemble);
    let start = Instant::now();
    let vertices = mesh_in_arm
        .vertices
        .iter()
        .map(|p| profile.output_from_arm(p))
        .collect();
    let triangles = match profile.arm {
        Arm::Right => mesh_in_arm.triangles.clone(),
        // A mirror turns the winding inside out: swap two corners to keep normals outward.
        Arm::Left => mesh_in_arm
            .triangles
            .iter()
            .map(|t| [t[0], t[2], t[1]])
            .collect(),
    };
    let ew_file = EwFile {
        metadata: EwMetadata {
            builder: format!("ew-builder {}", env!("CARGO_PKG_VERSION")),
            created_by: settings.created_by.clone(),
            resolution_m: profile.resolution_m,
            profile: serde_json::to_value(profile).unwrap_or(serde_json::Value::Null),
            fidelity: Some(fidelity.to_ew()),
        },
        vertices,
        triangles,
    };
    // No second validation: the arm-frame mesh passed check_mesh and ew-query's
    // from_mesh, and mirroring with swapped winding preserves every property checked.
    timings.assemble_s = start.elapsed().as_secs_f64();

    Ok(Build {
        profile: profile.clone(),
        ew_file,
        mesh_in_arm,
        rula1_in_arm: rula1,
        sweep,
        reconstruction,
        simplification,
        rims,
        mesh: mesh_stats,
        fidelity,
        timings,
    })
}
