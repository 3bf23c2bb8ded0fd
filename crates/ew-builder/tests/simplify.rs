//! The simplifier against independent references: exact solids whose volume and corners are
//! known, a genus-1 surface whose Euler characteristic must survive, and sampled two-sided
//! distances to the unsimplified mesh measured with ew-query's exact distance.

#![allow(
    clippy::unwrap_used,
    reason = "test helpers fail loudly on meshes the tests built themselves"
)]
#![allow(
    clippy::field_reassign_with_default,
    reason = "tests read better as default-then-tweak"
)]

use std::f64::consts::TAU;

use ew_builder::ew_query::shapes::{self, BlobSettings};
use ew_builder::ew_query::{ErgonomicWorkspace, EwError};
use ew_builder::nalgebra::{Point3, Vector3};
use ew_builder::{
    BuildSettings, EwBuilderError, Mesh, OperatorProfile, SimplifySettings, build, check_mesh,
    simplify,
};

/// A cube `[0, s]³` whose every face is an `n × n` grid of quads, two triangles each,
/// counter-clockwise seen from outside.
fn tessellated_cube(s: f64, n: usize) -> Mesh {
    let mut vertices = Vec::new();
    let mut index = std::collections::HashMap::new();
    let mut id = |p: [usize; 3], vertices: &mut Vec<Point3<f64>>| -> u32 {
        *index.entry(p).or_insert_with(|| {
            vertices.push(Point3::new(
                p[0] as f64 * s / n as f64,
                p[1] as f64 * s / n as f64,
                p[2] as f64 * s / n as f64,
            ));
            (vertices.len() - 1) as u32
        })
    };
    let mut triangles = Vec::new();
    // For each axis and side: two in-face axes (u, v) with u × v along the outward normal.
    for axis in 0..3 {
        let (u, v) = ((axis + 1) % 3, (axis + 2) % 3);
        for side in [0, n] {
            for i in 0..n {
                for j in 0..n {
                    let corner = |di: usize, dj: usize| {
                        let mut p = [0usize; 3];
                        p[axis] = side;
                        p[u] = i + di;
                        p[v] = j + dj;
                        p
                    };
                    let a = id(corner(0, 0), &mut vertices);
                    let b = id(corner(1, 0), &mut vertices);
                    let c = id(corner(1, 1), &mut vertices);
                    let d = id(corner(0, 1), &mut vertices);
                    if side == n {
                        triangles.push([a, b, c]);
                        triangles.push([a, c, d]);
                    } else {
                        triangles.push([a, c, b]);
                        triangles.push([a, d, c]);
                    }
                }
            }
        }
    }
    Mesh {
        vertices,
        triangles,
    }
}

/// A torus (major radius `r1`, minor `r2`) on an `n1 × n2` parameter grid: closed, genus 1.
fn torus(r1: f64, r2: f64, n1: usize, n2: usize) -> Mesh {
    let mut vertices = Vec::with_capacity(n1 * n2);
    for i in 0..n1 {
        let a = TAU * i as f64 / n1 as f64;
        for j in 0..n2 {
            let b = TAU * j as f64 / n2 as f64;
            vertices.push(Point3::new(
                (r1 + r2 * b.cos()) * a.cos(),
                (r1 + r2 * b.cos()) * a.sin(),
                r2 * b.sin(),
            ));
        }
    }
    let at = |i: usize, j: usize| ((i % n1) * n2 + j % n2) as u32;
    let mut triangles = Vec::with_capacity(2 * n1 * n2);
    for i in 0..n1 {
        for j in 0..n2 {
            triangles.push([at(i, j), at(i + 1, j), at(i + 1, j + 1)]);
            triangles.push([at(i, j), at(i + 1, j + 1), at(i, j + 1)]);
        }
    }
    Mesh {
        vertices,
        triangles,
    }
}

fn workspace(mesh: &Mesh) -> Result<ErgonomicWorkspace, EwError> {
    ErgonomicWorkspace::from_mesh(mesh.vertices.clone(), mesh.triangles.clone())
}

/// Points on a mesh's surface: every vertex plus, per triangle, its centroid and edge
/// midpoints (where a chord departs furthest from a curved original).
fn surface_samples(mesh: &Mesh) -> Vec<Point3<f64>> {
    let mut samples = mesh.vertices.clone();
    for t in &mesh.triangles {
        let [a, b, c] = t.map(|v| mesh.vertices[v as usize].coords);
        samples.push(Point3::from((a + b + c) / 3.0));
        samples.push(Point3::from((a + b) / 2.0));
        samples.push(Point3::from((b + c) / 2.0));
        samples.push(Point3::from((c + a) / 2.0));
    }
    samples
}

/// The sampled symmetric Hausdorff distance between two meshes, each sample measured with
/// ew-query's exact distance to the other mesh.
fn two_sided_distance(a: &Mesh, b: &Mesh) -> f64 {
    let (wa, wb) = (workspace(a).unwrap(), workspace(b).unwrap());
    let a_to_b = surface_samples(a)
        .iter()
        .map(|p| wb.distance(p))
        .fold(0.0, f64::max);
    let b_to_a = surface_samples(b)
        .iter()
        .map(|p| wa.distance(p))
        .fold(0.0, f64::max);
    a_to_b.max(b_to_a)
}

#[test]
fn a_tessellated_cube_collapses_to_its_corners_with_its_exact_volume() {
    let cube = tessellated_cube(0.2, 12);
    let (simple, stats) = simplify(
        &cube,
        &SimplifySettings {
            max_error_m: 1e-9,
            ..SimplifySettings::default()
        },
    )
    .unwrap();
    assert!(
        simple.triangles.len() * 10 < cube.triangles.len(),
        "{} of {} triangles left",
        simple.triangles.len(),
        cube.triangles.len()
    );
    // Every corner survives (no corner can move within 1e-9 m of all its planes), and the
    // faces stay flat: the volume is the cube's.
    for corner in 0..8 {
        let p = Vector3::new(
            f64::from(corner & 1) * 0.2,
            f64::from((corner >> 1) & 1) * 0.2,
            f64::from((corner >> 2) & 1) * 0.2,
        );
        assert!(
            simple
                .vertices
                .iter()
                .any(|v| (v.coords - p).norm() < 1e-12),
            "corner {p:?} lost"
        );
    }
    assert!(
        (stats.mesh.volume_m3 - 0.008).abs() < 1e-12,
        "{}",
        stats.mesh.volume_m3
    );
    assert!(two_sided_distance(&cube, &simple) < 1e-9);
    assert_eq!(stats.mesh.euler_characteristic, 2);
}

#[test]
fn a_torus_keeps_its_genus_and_stays_within_the_bound() {
    let original = torus(0.3, 0.08, 240, 80);
    let before = check_mesh(&original).unwrap();
    assert_eq!(before.euler_characteristic, 0);
    let max_error_m = 0.5e-3;
    let (simple, stats) = simplify(
        &original,
        &SimplifySettings {
            max_error_m,
            ..SimplifySettings::default()
        },
    )
    .unwrap();
    assert_eq!(stats.mesh.euler_characteristic, 0, "genus changed");
    assert_eq!(stats.mesh.components, 1);
    assert!(
        simple.triangles.len() * 2 < original.triangles.len(),
        "{} of {} triangles left",
        simple.triangles.len(),
        original.triangles.len()
    );
    // The bound holds per vertex against the original planes; between vertices a chord can
    // add about a quarter of it (see the module docs), so allow 1.5×.
    let d = two_sided_distance(&original, &simple);
    assert!(d <= 1.5 * max_error_m, "two-sided distance {d} m");
    // ew-query accepts the result and agrees on inside points.
    let ew = workspace(&simple).unwrap();
    assert!(ew.inside(&Point3::new(0.3, 0.0, 0.0)));
    assert!(!ew.inside(&Point3::new(0.0, 0.0, 0.0)));
}

#[test]
fn a_larger_bound_never_keeps_more_triangles_on_the_blob() {
    let (vertices, triangles) = shapes::blob(&BlobSettings::default());
    let mesh = Mesh {
        vertices,
        triangles,
    };
    let mut previous = usize::MAX;
    for max_error_m in [0.0, 0.25e-3, 1e-3, 4e-3] {
        let (simple, _) = simplify(
            &mesh,
            &SimplifySettings {
                max_error_m,
                ..SimplifySettings::default()
            },
        )
        .unwrap();
        assert!(simple.triangles.len() <= previous);
        previous = simple.triangles.len();
        let d = two_sided_distance(&mesh, &simple);
        assert!(d <= 1.5 * max_error_m + 1e-12, "bound {max_error_m}: {d}");
        workspace(&simple).unwrap();
    }
}

#[test]
fn simplification_is_deterministic() {
    let mesh = torus(0.2, 0.05, 120, 40);
    let settings = SimplifySettings::default();
    let (a, _) = simplify(&mesh, &settings).unwrap();
    let (b, _) = simplify(&mesh, &settings).unwrap();
    assert_eq!(a, b);
}

#[test]
fn bad_settings_name_the_field() {
    let mesh = torus(0.2, 0.05, 30, 12);
    for (settings, field) in [
        (
            SimplifySettings {
                max_error_m: f64::NAN,
                ..SimplifySettings::default()
            },
            "simplify.max_error_m",
        ),
        (
            SimplifySettings {
                max_normal_change_deg: 90.0,
                ..SimplifySettings::default()
            },
            "simplify.max_normal_change_deg",
        ),
        (
            SimplifySettings {
                min_quality: -0.1,
                ..SimplifySettings::default()
            },
            "simplify.min_quality",
        ),
    ] {
        match simplify(&mesh, &settings) {
            Err(EwBuilderError::InvalidSetting { field: f, .. }) => assert_eq!(f, field),
            other => panic!("{field}: {other:?}"),
        }
    }
}

#[test]
fn an_open_mesh_is_refused() {
    let mut mesh = torus(0.2, 0.05, 30, 12);
    mesh.triangles.pop();
    assert!(matches!(
        simplify(&mesh, &SimplifySettings::default()),
        Err(EwBuilderError::InvalidMesh { .. })
    ));
}

#[test]
fn the_simplified_ew_stays_near_the_unsimplified_one() {
    // A coarse profile keeps the test quick; the default build's fidelity against the exact
    // set is checked in tests/build.rs on the simplified mesh it delivers.
    let mut profile = OperatorProfile::default();
    profile.resolution_m = 0.01;
    profile.sweep.elbow_points = 1500;
    // Without the rim refinement, which would insert points into both meshes.
    let settings = |simplify| BuildSettings {
        targets: None,
        simplify,
        rims: None,
        ..BuildSettings::default()
    };
    let full = build(&profile, &settings(None)).unwrap();
    let simple_settings = SimplifySettings::default();
    let simple = build(&profile, &settings(Some(simple_settings))).unwrap();
    let stats = simple.simplification.unwrap();
    assert_eq!(stats.triangles_before, full.mesh.triangles);
    assert!(simple.mesh.triangles * 2 < full.mesh.triangles);
    assert_eq!(
        simple.mesh.euler_characteristic,
        full.mesh.euler_characteristic
    );
    let d = two_sided_distance(&full.mesh_in_arm, &simple.mesh_in_arm);
    assert!(d <= 1.5 * simple_settings.max_error_m, "{d} m");
    let relative_volume = (simple.mesh.volume_m3 / full.mesh.volume_m3 - 1.0).abs();
    assert!(
        relative_volume < 0.01,
        "volume changed by {relative_volume}"
    );
}
