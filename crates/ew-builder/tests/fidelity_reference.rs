//! The fidelity report against independent dense references of the exact set's boundary:
//!
//! - the issue's denser sweep (12,000 elbow points, 1.25° bend and 2.5° rotation steps): forward
//!   kinematics scored with rula-core, independent of the exact test and of the report's
//!   sampling;
//! - a brute-force lattice of the two band-edge spheres (radii from the law of cosines written
//!   here, 200,000 Fibonacci points each, kept where `ExactSet::contains` accepts them: a
//!   sampling independent of the report's walks, which start from the sweep);
//! - the point the issue measured 4.21 mm outside the default mesh;
//! - band-edge walks of a phase, step and start count that neither the refinement nor the
//!   report uses (held out).
//!
//! Each reference point in the set but outside the mesh is at a distance from the mesh that the
//! exact → mesh Hausdorff distance must bound. Before the band-edge sampling the report gave
//! 3.56 mm while these references hold points 6.1 mm outside.

use std::sync::OnceLock;

use ew_builder::ew_query::ErgonomicWorkspace;
use ew_builder::nalgebra::{Point3, Vector3};
use ew_builder::{
    BandEdgeSampling, Build, BuildSettings, ExactSet, OperatorProfile, RimSettings, build,
    build_default, check_mesh, sweep_rula1,
};
use rayon::prelude::*;

fn default_build() -> &'static Build {
    static BUILD: OnceLock<Build> = OnceLock::new();
    BUILD.get_or_init(|| build_default().expect("the default build meets its targets"))
}

/// The issue's denser sweep of the default operator (RULA-1 wrists, arm frame).
fn dense_sweep() -> &'static [Point3<f64>] {
    static CLOUD: OnceLock<Vec<Point3<f64>>> = OnceLock::new();
    CLOUD.get_or_init(|| {
        let mut dense = OperatorProfile::default();
        dense.sweep.elbow_points = 12_000;
        dense.sweep.elbow_bend_deg.step_deg = 1.25;
        dense.sweep.upper_arm_rotation_deg.step_deg = 2.5;
        sweep_rula1(&dense).0
    })
}

/// Set points on the spheres where the bend is 60° and 100° (RULA's lower-arm band edges).
fn band_edge_sphere_lattice(exact: &ExactSet) -> Vec<Point3<f64>> {
    let (l1, l2) = (0.30f64, 0.29f64);
    let mut out = Vec::new();
    for bend_deg in [60.0f64, 100.0] {
        let r = (l1 * l1 + l2 * l2 + 2.0 * l1 * l2 * bend_deg.to_radians().cos()).sqrt();
        let n = 200_000;
        for i in 0..n {
            let z = 1.0 - (2.0 * i as f64 + 1.0) / n as f64;
            let t = i as f64 * 2.399_963_229_728_653;
            let s = (1.0 - z * z).sqrt();
            let p = Point3::new(r * s * t.cos(), r * s * t.sin(), r * z);
            if exact.contains(&p) {
                out.push(p);
            }
        }
    }
    out
}

/// Distances outside `ew` of the points (0 inside).
fn outside_distances(ew: &ErgonomicWorkspace, points: &[Point3<f64>]) -> Vec<f64> {
    points
        .iter()
        .map(|p| if ew.inside(p) { 0.0 } else { ew.distance(p) })
        .collect()
}

fn max(d: &[f64]) -> f64 {
    d.iter().copied().fold(0.0, f64::max)
}

fn arm_frame_workspace(b: &Build) -> ErgonomicWorkspace {
    ErgonomicWorkspace::from_mesh(
        b.mesh_in_arm.vertices.clone(),
        b.mesh_in_arm.triangles.clone(),
    )
    .expect("ew-query accepts a built mesh")
}

#[test]
fn the_reports_exact_to_mesh_hausdorff_bounds_the_dense_references() {
    let b = default_build();
    let ew = arm_frame_workspace(b);
    let exact = ExactSet::new(&b.profile);
    let issue_point = Point3::new(-0.14835, -0.25517, -0.23826);
    assert!(exact.contains(&issue_point));
    let sweep = max(&outside_distances(&ew, dense_sweep()));
    let lattice = max(&outside_distances(&ew, &band_edge_sphere_lattice(&exact)));
    let issue = max(&outside_distances(&ew, &[issue_point]));
    // A held-out walk sampling: other starts, directions and steps than the refinement's
    // (phase 0, resampling 0.1 to 0.25) and the report's (0.5).
    let held_out_sampling = BandEdgeSampling {
        starts_per_face: 300,
        phase: 0.625,
        step_m: 0.010,
        bisection_steps: 8,
        max_steps: 40,
    };
    let held_out_points =
        ew_builder::rims::band_edge_samples(&exact, &b.rula1_in_arm, &held_out_sampling);
    assert!(held_out_points.len() > 10_000, "{}", held_out_points.len());
    let held_out = max(&outside_distances(&ew, &held_out_points));
    let reported = b.fidelity.hausdorff_exact_to_mesh_m;
    println!(
        "report {:.2} mm; dense sweep {:.2}, sphere lattice {:.2}, issue point {:.2}, held-out walks {:.2} mm",
        reported * 1e3,
        sweep * 1e3,
        lattice * 1e3,
        issue * 1e3,
        held_out * 1e3
    );
    for (name, reference) in [
        ("dense sweep", sweep),
        ("sphere lattice", lattice),
        ("issue point", issue),
        ("held-out walks", held_out),
    ] {
        assert!(
            reported >= reference,
            "{name}: a set point {reference} m outside the mesh, the report says {reported} m"
        );
    }
    assert!(b.fidelity.hausdorff_m >= reported);
    assert!(
        b.fidelity.band_edge_samples > 10_000,
        "{}",
        b.fidelity.band_edge_samples
    );
}

/// Points of `points` that lie more than 2 mm outside `ew`, and the worst distance.
fn beyond_2_mm(ew: &ErgonomicWorkspace, points: &[Point3<f64>]) -> (usize, f64) {
    let d = outside_distances(ew, points);
    (d.iter().filter(|d| **d > 0.002).count(), max(&d))
}

/// Intersection over union of the mesh's inside and the exact set on a 6 mm lattice over
/// the exact set's bounding box, and the lattice points farther than `far_m` from the surface
/// on which the two disagree (a folded or self-crossing mesh answers wrongly far from it).
fn volume_iou(ew: &ErgonomicWorkspace, exact: &ExactSet, far_m: f64) -> (f64, usize) {
    let (lo, hi) = exact.bounds();
    let h = 0.006;
    let n = (hi - lo).map(|e| (e / h).ceil() as usize);
    let (both, either, wrong) = (0..n.z)
        .into_par_iter()
        .map(|k| {
            let (mut both, mut either, mut wrong) = (0usize, 0usize, 0usize);
            for j in 0..n.y {
                for i in 0..n.x {
                    let p = lo + h * Vector3::new(i as f64, j as f64, k as f64);
                    let (a, b) = (ew.inside(&p), exact.contains(&p));
                    both += usize::from(a && b);
                    either += usize::from(a || b);
                    wrong += usize::from(a != b && ew.distance(&p) > far_m);
                }
            }
            (both, either, wrong)
        })
        .reduce(|| (0, 0, 0), |x, y| (x.0 + y.0, x.1 + y.1, x.2 + y.2));
    (both as f64 / either.max(1) as f64, wrong)
}

#[test]
fn the_default_ew_holds_every_reference_point_within_2_mm() {
    let b = default_build();
    let ew = arm_frame_workspace(b);
    let exact = ExactSet::new(&b.profile);
    let lattice = band_edge_sphere_lattice(&exact);
    // The references are not the refinement's samples: those are walk points from the
    // default sweep's wrists (none of them a lattice point; the dense sweep's steps are not
    // the default's).
    let refinement_samples = ew_builder::rims::band_edge_samples(
        &exact,
        &b.rula1_in_arm,
        &RimSettings::default().sampling,
    );
    let key = |p: &Point3<f64>| (p.coords * 1e7).map(|c| c.round() as i64);
    let sampled: std::collections::HashSet<_> = refinement_samples.iter().map(key).collect();
    assert!(
        lattice
            .iter()
            .chain(dense_sweep())
            .all(|p| !sampled.contains(&key(p)))
    );
    assert!(lattice.len() > 20_000, "{}", lattice.len());
    let issue_point = Point3::new(-0.14835, -0.25517, -0.23826);
    for (name, points) in [
        ("dense sweep", dense_sweep()),
        ("sphere lattice", &lattice[..]),
        ("issue point", &[issue_point][..]),
    ] {
        let (count, worst) = beyond_2_mm(&ew, points);
        println!(
            "{name}: {} points, worst {:.2} mm outside",
            points.len(),
            worst * 1e3
        );
        assert_eq!(
            count, 0,
            "{name}: {count} points beyond 2 mm, worst {worst} m"
        );
    }
    assert!(b.rims.is_some_and(|r| r.inserted > 0));
    assert!(
        b.fidelity.hausdorff_m <= 0.005,
        "{}",
        b.fidelity.hausdorff_m
    );
}

#[test]
fn rim_refinement_keeps_the_mesh_closed_and_swells_it_little() {
    let b = default_build();
    let settings = BuildSettings {
        rims: None,
        targets: None,
        ..BuildSettings::default()
    };
    let plain = build(&b.profile, &settings).expect("the unrefined build");
    check_mesh(&b.mesh_in_arm).expect("closed, manifold, outward");
    let exact = ExactSet::new(&b.profile);
    let (ew, plain_ew) = (arm_frame_workspace(b), arm_frame_workspace(&plain));
    // Without the refinement the references find the rims; with it, none beyond 2 mm.
    let lattice = band_edge_sphere_lattice(&exact);
    let (before, worst_before) = beyond_2_mm(&plain_ew, &lattice);
    assert!(before > 0, "the reference no longer finds the rims");
    let (after, _) = beyond_2_mm(&ew, &lattice);
    assert!(after < before);
    let far_m = 1.5 * b.profile.resolution_m;
    let ((iou, wrong), (plain_iou, _)) = (
        volume_iou(&ew, &exact, far_m),
        volume_iou(&plain_ew, &exact, far_m),
    );
    assert_eq!(
        wrong, 0,
        "lattice points far from the surface on the wrong side"
    );
    let (f, p) = (&b.fidelity, &plain.fidelity);
    println!(
        "lattice beyond 2 mm {before} -> {after} (worst {:.2} mm before); IoU {plain_iou:.4} -> {iou:.4}; \
         precision {:.4} -> {:.4} (strict {:.4} -> {:.4}); mesh -> exact {:.2} -> {:.2} mm; \
         volume {:.3} -> {:.3} L",
        worst_before * 1e3,
        p.precision,
        f.precision,
        p.precision_strict,
        f.precision_strict,
        p.hausdorff_mesh_to_exact_m * 1e3,
        f.hausdorff_mesh_to_exact_m * 1e3,
        plain.mesh.volume_m3 * 1e3,
        b.mesh.volume_m3 * 1e3
    );
    // The tents add set volume and little else.
    assert!(iou >= plain_iou - 0.001, "IoU {plain_iou} -> {iou}");
    assert!(f.precision >= 0.99 && f.precision_strict >= p.precision_strict - 0.001);
    assert!(f.hausdorff_mesh_to_exact_m <= p.hausdorff_mesh_to_exact_m + 0.0005);
}
