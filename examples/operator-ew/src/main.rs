//! Build a per-operator Ergonomic Workspace (EW) from a profile with ew-builder:
//! `cargo run --release -p operator-ew [-- PROFILE.toml [OUT.ew.json]]`.
//!
//! The profile (default: `examples/data/operator.toml`) gives the operator's arm lengths, the
//! arm, where the shoulder sits in the leader device's frame, and the build's resolution; every
//! field it leaves out takes ew-builder's default. The build sweeps the 4-DoF arm, scores each
//! configuration with rula-core's arm-only RULA, reconstructs the RULA-1 region as a closed
//! manifold mesh, simplifies it and measures its fidelity against the exact membership test.
//! The EW file (ew-query's format, checksummed; default `operator-ew-out/operator.ew.json`) is
//! written through an output set, so a failed build leaves no file.
#![allow(clippy::print_stdout, reason = "an example prints its report")]

use std::path::{Path, PathBuf};

use ew_builder::{Build, BuildSettings, OperatorProfile};
use output_set::OutputSet;

fn default_profile() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../data/operator.toml")
}

/// Reads the profile and builds its EW (nothing written). The profile's resolution is coarse,
/// so the fidelity targets of a default build are not asked for.
fn build_from(profile_path: &Path) -> Result<Build, ew_builder::EwBuilderError> {
    let profile = OperatorProfile::read(profile_path)?;
    let settings = BuildSettings {
        targets: None,
        created_by: "examples/operator-ew".to_owned(),
        ..BuildSettings::default()
    };
    ew_builder::build(&profile, &settings)
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut args = std::env::args_os().skip(1);
    let profile_path = args.next().map_or_else(default_profile, PathBuf::from);
    let out = args.next().map_or_else(
        || PathBuf::from("operator-ew-out/operator.ew.json"),
        PathBuf::from,
    );
    let built = build_from(&profile_path)?;
    let ew = built.workspace()?;
    let (lo, hi) = ew.aabb();
    println!(
        "{}: upper arm {} m, forearm {} m, {:?} arm, {} m grid",
        built.profile.name,
        built.profile.upper_arm_m,
        built.profile.forearm_m,
        built.profile.arm,
        built.profile.resolution_m
    );
    println!(
        "sweep: {} configurations, {} with arm-only RULA 1",
        built.sweep.configurations,
        built.rula1_in_arm.len()
    );
    println!(
        "EW: {} vertices, {} triangles, volume {:.4} m^3, box [{:.3}, {:.3}, {:.3}] to [{:.3}, {:.3}, {:.3}] m (shoulder frame)",
        ew.vertices().len(),
        ew.triangles().len(),
        ew.volume_m3(),
        lo.x,
        lo.y,
        lo.z,
        hi.x,
        hi.y,
        hi.z
    );
    println!(
        "fidelity: recall {:.4}, precision {:.4}, Hausdorff {:.1} mm",
        built.fidelity.recall,
        built.fidelity.precision,
        built.fidelity.hausdorff_m * 1e3
    );
    if let Some(dir) = out.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir)?;
    }
    let mut outputs = OutputSet::new();
    built.ew_file.write_into(&mut outputs, &out)?;
    outputs.commit()?;
    println!(
        "wrote {} (checksum {})",
        out.display(),
        built.ew_file.checksum()
    );
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use ew_builder::ew_query::ErgonomicWorkspace;
    use ew_builder::nalgebra::{Point3, Vector3};
    use ew_builder::rula_core::arm::{ArmPosture, score_arm};

    /// The committed profile's build, once for both tests.
    fn built() -> &'static Build {
        static BUILT: std::sync::OnceLock<Build> = std::sync::OnceLock::new();
        BUILT.get_or_init(|| build_from(&default_profile()).unwrap())
    }

    /// The thesis's eq. A.1 on elbow positions: `((y > -x) and (z < 0)) or (((x > 0) or
    /// (y > -x)) and (z > 0) and (y >= y_min))`.
    fn thesis_eq_a1(e: &Point3<f64>, y_min_m: f64) -> bool {
        let (x, y, z) = (e.x, e.y, e.z);
        (y > -x && z < 0.0) || ((x > 0.0 || y > -x) && z > 0.0 && y >= y_min_m)
    }

    /// Whether some elbow places the wrist at `w` with arm-only RULA 1, searched by brute force
    /// with rula-core alone: the elbow lies on the circle of points `upper` from the shoulder and
    /// `fore` from the wrist; 720 of its points are scored (elbows below the profile's elbow
    /// filter, as the sweep leaves them out, are skipped).
    fn rula1_by_brute_force(profile: &OperatorProfile, w: &Point3<f64>) -> bool {
        let (upper, fore) = (profile.upper_arm_m, profile.forearm_m);
        let r = w.coords.norm();
        if r >= upper + fore || r <= (upper - fore).abs() || r < 1e-9 {
            return false;
        }
        let axis = w.coords / r;
        let along = (upper * upper - fore * fore + r * r) / (2.0 * r);
        let radius = (upper * upper - along * along).max(0.0).sqrt();
        let helper = if axis.x.abs() < 0.9 {
            Vector3::x()
        } else {
            Vector3::y()
        };
        let Some(u) = axis.cross(&helper).try_normalize(1e-12) else {
            return false;
        };
        let v = axis.cross(&u);
        (0..720).any(|k| {
            let phi = f64::from(k) * std::f64::consts::TAU / 720.0;
            let e = Point3::from(axis * along + (u * phi.cos() + v * phi.sin()) * radius);
            thesis_eq_a1(&e, profile.sweep.elbow_filter_y_min_m)
                && ArmPosture::try_new(e, *w, 0.0, 0.0)
                    .is_ok_and(|p| score_arm(&p, &profile.rula).score == 1)
        })
    }

    /// The built mesh against a brute-force RULA-1 search: points well inside it are RULA-1
    /// reachable, points well outside are not (grid points of a 2 cm lattice over its box, more
    /// than one grid cell from the surface).
    #[test]
    fn the_ew_agrees_with_a_brute_force_rula_search() {
        let built = built();
        let profile = &built.profile;
        assert_eq!(profile.name, "example operator");
        assert!((profile.upper_arm_m - 0.28).abs() < 1e-12);
        // The mesh is in the output shoulder frame; for a right arm with no palm offset that is
        // the arm's frame.
        let ew = ErgonomicWorkspace::from_file(&built.ew_file).unwrap();
        let margin_m = 1.5 * profile.resolution_m;
        let (lo, hi) = ew.aabb();
        let (mut inside, mut inside_agree, mut outside, mut outside_agree) = (0, 0, 0, 0);
        let step = 0.02;
        let mut x = lo.x - 0.05;
        while x <= hi.x + 0.05 {
            let mut y = lo.y - 0.05;
            while y <= hi.y + 0.05 {
                let mut z = lo.z - 0.05;
                while z <= hi.z + 0.05 {
                    let p = Point3::new(x, y, z);
                    let q = ew.query(&p);
                    if q.distance_m > margin_m {
                        let member = rula1_by_brute_force(profile, &p);
                        if q.inside {
                            inside += 1;
                            inside_agree += usize::from(member);
                        } else {
                            outside += 1;
                            outside_agree += usize::from(!member);
                        }
                    }
                    z += step;
                }
                y += step;
            }
            x += step;
        }
        assert!(inside > 100 && outside > 100, "{inside} {outside}");
        assert_eq!(inside_agree, inside, "points inside the EW without RULA 1");
        assert_eq!(outside_agree, outside, "RULA-1 points outside the EW");
        // The thesis's ideal posture for this operator's arm: upper arm hanging, forearm
        // forward and level.
        let ideal = Point3::new(0.0, profile.forearm_m, -profile.upper_arm_m);
        assert!(rula1_by_brute_force(profile, &ideal));
        assert!(ew.query(&ideal).inside);
    }

    /// The committed EW file (examples/data/ew/operator.ew.json, read by examples/haptic-query)
    /// is this example's output for the committed profile, mesh for mesh.
    #[test]
    fn the_committed_ew_file_is_this_examples_output() {
        let built = built();
        let committed = ew_builder::ew_query::EwFile::read(
            &Path::new(env!("CARGO_MANIFEST_DIR")).join("../data/ew/operator.ew.json"),
        )
        .unwrap();
        assert_eq!(committed.checksum(), built.ew_file.checksum());
    }
}
