//! Behaviour at the edges of the public API: bad points, batch lengths, thread safety.

#![allow(clippy::unwrap_used, reason = "tests: a panic is the failure report")]

use ew_query::nalgebra::{Isometry3, Point3, Vector3};
use ew_query::shapes::{self, BlobSettings};
use ew_query::{Acceleration, ErgonomicWorkspace, EwError, Query, QueryCache};
use std::sync::OnceLock;

fn cube() -> ErgonomicWorkspace {
    let (v, t) =
        shapes::axis_aligned_box(Point3::new(-0.1, 0.2, -0.3), Point3::new(0.1, 0.4, -0.1));
    ErgonomicWorkspace::from_mesh(v, t).unwrap()
}

#[test]
fn the_structure_is_send_and_sync() {
    fn check<T: Send + Sync>() {}
    check::<ErgonomicWorkspace>();
    check::<Query>();
    check::<QueryCache>();
    let ew = std::sync::Arc::new(cube());
    let handles: Vec<_> = (0..2)
        .map(|i| {
            let ew = std::sync::Arc::clone(&ew);
            std::thread::Builder::new()
                .name(format!("query-{i}"))
                .spawn(move || ew.query(&Point3::new(0.0, 0.3, -0.2)).inside)
                .unwrap()
        })
        .collect();
    for h in handles {
        assert!(h.join().unwrap());
    }
}

#[test]
fn non_finite_and_absurd_points_are_rejected() {
    let ew = cube();
    for p in [
        Point3::new(f64::NAN, 0.0, 0.0),
        Point3::new(0.0, f64::INFINITY, 0.0),
        Point3::new(0.0, 0.0, 1e12),
    ] {
        let q = ew.query(&p);
        assert!(!q.inside && !q.is_valid() && q.distance_m.is_nan(), "{q:?}");
        assert!(matches!(ew.try_query(&p), Err(EwError::BadPoint { .. })));
        assert_eq!(ew.nearest_triangle(&p), None);
    }
    let mut cache = QueryCache::new();
    assert!(
        !ew.query_cached(&Point3::new(f64::NAN, 0.0, 0.0), &mut cache)
            .is_valid()
    );
    assert!(
        ew.query_cached(&Point3::new(0.0, 0.3, -0.2), &mut cache)
            .inside
    );
}

#[test]
fn batch_checks_lengths() {
    let ew = cube();
    let points = [Point3::new(0.0, 0.3, -0.2), Point3::new(1.0, 1.0, 1.0)];
    let mut out = vec![ew.query(&Point3::origin()); 1];
    assert!(matches!(
        ew.query_batch(&points, &mut out),
        Err(EwError::BatchLength {
            points: 2,
            outputs: 1
        })
    ));
    let mut out = vec![ew.query(&Point3::origin()); 2];
    ew.query_batch(&points, &mut out).unwrap();
    assert!(out[0].inside && !out[1].inside);
    assert_eq!(out[1], ew.query(&points[1]));
}

#[test]
fn single_field_calls_agree_with_query() {
    let (v, t) = shapes::blob(&BlobSettings {
        subdivisions: 12,
        ..BlobSettings::default()
    });
    let ew = ErgonomicWorkspace::from_mesh_with(v, t, Acceleration::BvhAndSurfaceGrid).unwrap();
    assert_eq!(ew.acceleration(), Acceleration::BvhAndSurfaceGrid);
    let (min, max) = ew.aabb();
    assert!(ew.volume_m3() > 0.0);
    for i in 0..200 {
        let f = f64::from(i) / 200.0;
        let p = Point3::new(
            min.x + f * (max.x - min.x),
            0.3,
            min.z + (1.0 - f) * (max.z - min.z),
        );
        let q = ew.query(&p);
        assert_eq!(ew.inside(&p), q.inside);
        assert_eq!(ew.distance(&p), q.distance_m);
        assert_eq!(ew.signed_distance(&p), q.signed_distance_m);
        assert_eq!(ew.closest_point(&p), q.closest_point);
        // The closest point is no farther than the nearest vertex.
        let nearest_vertex = ew
            .vertices()
            .iter()
            .map(|v| (v - p).norm())
            .fold(f64::INFINITY, f64::min);
        assert!(q.distance_m <= nearest_vertex + 1e-12);
        // The closest point lies on the reported triangle.
        let t = ew.triangles()[ew.nearest_triangle(&p).unwrap()];
        let [a, b, c] = t.map(|i| ew.vertices()[i as usize]);
        let n = (b - a).cross(&(c - a)).try_normalize(0.0).unwrap();
        assert!((q.closest_point - a).dot(&n).abs() < 1e-12);
    }
}

/// The default blob's triangles, and the blob with the BVH only and with the grid.
/// The default blob's triangles, without and with the surface grid: built once for the
/// tests that read it (the grid takes tens of seconds on a slow 2-core machine).
fn blob_without_and_with_grid() -> &'static (Vec<[u32; 3]>, ErgonomicWorkspace, ErgonomicWorkspace)
{
    static BLOB: OnceLock<(Vec<[u32; 3]>, ErgonomicWorkspace, ErgonomicWorkspace)> =
        OnceLock::new();
    BLOB.get_or_init(|| {
        let (v, t) = shapes::blob(&BlobSettings::default());
        let plain = ErgonomicWorkspace::from_mesh(v.clone(), t.clone()).unwrap();
        let gridded =
            ErgonomicWorkspace::from_mesh_with(v, t.clone(), Acceleration::BvhAndSurfaceGrid)
                .unwrap();
        (t, plain, gridded)
    })
}

#[test]
fn the_grid_answers_near_the_surface_and_out_to_10_cm_beyond_the_box() {
    let (t, bvh_only, gridded) = blob_without_and_with_grid();
    let (min, max) = gridded.aabb();
    // On the surface (a vertex) and 5 cm beyond the box's corner (a coarser level) the grid
    // answers; a metre beyond the box is beyond every level.
    let on_surface = gridded.vertices()[0];
    assert!(gridded.answering_grid_level(&on_surface).is_some());
    assert!(
        gridded
            .answering_grid_level(&Point3::from(max.coords + Vector3::repeat(0.05)))
            .is_some()
    );
    assert!(
        gridded
            .answering_grid_level(&Point3::from(max.coords + Vector3::repeat(1.0)))
            .is_none()
    );
    // Level 0's cell is half the mean edge; each level doubles the cell and reaches farther.
    // After them come the refinements of the cells whose lists were too long (the blob's
    // middle is about equally far from much of its surface), each for the band of a level
    // above, its cell that level's halved `refinement` times.
    let all_levels = gridded.grid_levels();
    let bands = all_levels.iter().take_while(|l| l.refinement == 0).count();
    let (levels, refined) = all_levels.split_at(bands);
    assert!(!refined.is_empty(), "{all_levels:?}");
    for level in refined {
        assert!(
            level.refinement >= 1 && level.cells_with_lists > 0,
            "{level:?}"
        );
        let parent = levels
            .iter()
            .find(|l| l.band_outer_m == level.band_outer_m)
            .unwrap_or_else(|| panic!("{level:?}: no level with its band"));
        let halved = parent.cell_m / f64::from(1u32 << level.refinement);
        assert!((level.cell_m - halved).abs() < 1e-12, "{level:?}");
    }
    let levels = levels.to_vec();
    assert!(levels.len() >= 2, "{levels:?}");
    assert!(bvh_only.grid_levels().is_empty());
    let (edge_sum, edges) = t.iter().fold((0.0, 0), |(sum, n), tri| {
        let corner = |i: usize| gridded.vertices()[tri[i] as usize];
        let lengths = (0..3).map(|i| (corner((i + 1) % 3) - corner(i)).norm());
        (sum + lengths.sum::<f64>(), n + 3)
    });
    assert!((levels[0].cell_m - 0.5 * edge_sum / f64::from(edges)).abs() < 1e-12);
    for pair in levels.windows(2) {
        assert!(
            (pair[1].cell_m - 2.0 * pair[0].cell_m).abs() < 1e-12,
            "{levels:?}"
        );
        assert!(pair[1].band_outer_m > pair[0].band_outer_m, "{levels:?}");
        assert!(pair[1].cells_with_lists > 0 && pair[1].candidates >= pair[1].cells_with_lists);
    }
    assert!(
        gridded
            .answering_grid_level(&Point3::new(f64::NAN, 0.0, 0.0))
            .is_none()
    );
    assert!(bvh_only.answering_grid_level(&on_surface).is_none());
    // Most points of a thin shell around the surface are covered.
    let covered = (0..100)
        .filter(|&i| {
            let f = f64::from(i) / 100.0;
            let p = Point3::from(min.coords + (max.coords - min.coords) * f);
            let c = gridded.closest_point(&p);
            gridded
                .answering_grid_level(&Point3::from(c.coords + (p - c) * 1e-3))
                .is_some()
        })
        .count();
    assert!(covered >= 90, "{covered} of 100");
}

#[test]
fn placement_is_a_rigid_motion_of_the_answer() {
    let ew = cube();
    let device_from_shoulder =
        Isometry3::new(Vector3::new(0.2, -0.1, 0.05), Vector3::new(0.3, -0.2, 1.0));
    let p_in_shoulder = Point3::new(0.0, 0.5, -0.2);
    let q = ew.query(&p_in_shoulder);
    let placed = ew.query_placed(
        &device_from_shoulder,
        &(device_from_shoulder * p_in_shoulder),
    );
    assert_eq!(placed.inside, q.inside);
    assert!((placed.distance_m - q.distance_m).abs() < 1e-12);
    assert!((placed.closest_point - device_from_shoulder * q.closest_point).norm() < 1e-12);
    let n = device_from_shoulder.rotation * q.outward_normal.into_inner();
    assert!((placed.outward_normal.into_inner() - n).norm() < 1e-12);
}

#[test]
fn the_haptic_path_walks_in_steps_and_keeps_crossing_the_surface() {
    let (v, t) = shapes::blob(&BlobSettings::default());
    let ew = ErgonomicWorkspace::from_mesh(v, t).unwrap();
    let (path, crossings) = shapes::haptic_path(&ew, 3, 20_000, 0.001, 0.03);
    assert_eq!(path.len(), 20_000);
    for pair in path.windows(2) {
        assert!(((pair[1] - pair[0]).norm() - 0.001).abs() < 1e-12);
    }
    // Steering starts beyond 3 cm and turns the heading by at most about 17° a step, so the
    // path cannot get far beyond; it must cross the boundary many times over 20 m.
    let farthest = path.iter().map(|p| ew.distance(p)).fold(0.0, f64::max);
    assert!(farthest < 0.06, "{farthest}");
    assert!(crossings > 50, "{crossings}");
    let counted = path
        .windows(2)
        .filter(|pair| ew.inside(&pair[0]) != ew.inside(&pair[1]))
        .count();
    assert!(counted.abs_diff(crossings) <= 1, "{counted} vs {crossings}");
    assert_eq!(
        shapes::haptic_path(&ew, 3, 20_000, 0.001, 0.03).0,
        path,
        "deterministic"
    );
}

#[test]
fn acceleration_heap_bytes_counts_the_triangle_records_and_the_grid() {
    let (t, plain, gridded) = blob_without_and_with_grid();
    // Each triangle keeps its vertex and edge vectors (9 f64, 72 bytes), its seven f64
    // pseudo-normals (168 bytes), its vertices in f32 (36 bytes) and its original index (4).
    assert!(plain.acceleration_heap_bytes() >= t.len() * (72 + 168 + 36 + 4));
    // The grid adds at least one 12-byte candidate per triangle (every triangle is nearest to
    // the cells just outside its face).
    assert!(
        gridded.acceleration_heap_bytes() >= plain.acceleration_heap_bytes() + 12 * t.len(),
        "{} vs {}",
        gridded.acceleration_heap_bytes(),
        plain.acceleration_heap_bytes()
    );
}

/// The surface counts as inside (the EW is a closed set): a query at a vertex or at the midpoint
/// of an edge, off the axes so that the closest point's arithmetic rounds, must say inside.
/// The sign of `(p − c) · n` alone got some of them wrong: `c`, recomputed from the triangle,
/// differs from `p` by a rounding error whose sign is arbitrary.
#[test]
fn vertices_and_edge_midpoints_are_inside() {
    use ew_query::nalgebra::Rotation3;
    let mut meshes = Vec::new();
    for (subdivisions, angles) in [(12, (0.3, -0.7, 1.1)), (9, (1.3, 0.4, -2.2))] {
        let (v, t) = shapes::blob(&BlobSettings {
            subdivisions,
            bumpiness: 0.4,
            ..BlobSettings::default()
        });
        let rotation = Rotation3::from_euler_angles(angles.0, angles.1, angles.2);
        let moved: Vec<Point3<f64>> = v
            .iter()
            .map(|p| rotation * p + Vector3::new(0.013, 0.21, -0.17))
            .collect();
        meshes.push((moved, t));
    }
    let mut checked = 0;
    for (vertices, triangles) in meshes {
        for acceleration in [Acceleration::Bvh, Acceleration::BvhAndSurfaceGrid] {
            let ew = ErgonomicWorkspace::from_mesh_with(
                vertices.clone(),
                triangles.clone(),
                acceleration,
            )
            .unwrap();
            let mut points = vertices.clone();
            for t in &triangles {
                for i in 0..3 {
                    let (a, b) = (vertices[t[i] as usize], vertices[t[(i + 1) % 3] as usize]);
                    points.push(Point3::from((a.coords + b.coords) * 0.5));
                }
            }
            for p in &points {
                let q = ew.query(p);
                assert!(q.distance_m < 1e-12, "{p:?}: {q:?}");
                assert!(q.inside, "{acceleration:?}: {p:?} on the surface: {q:?}");
                assert!(ew.inside(p));
                checked += 1;
            }
        }
    }
    assert!(checked > 15_000, "{checked}");
}

/// FNV-1a 64 written out here from its definition (offset basis 0xcbf29ce484222325, prime
/// 0x100000001b3) over the format's byte order: every coordinate as little-endian f64, then
/// every index as little-endian u32.
fn fnv1a_of(vertices: &[Point3<f64>], triangles: &[[u32; 3]]) -> u64 {
    let mut bytes = Vec::new();
    for p in vertices {
        for c in [p.x, p.y, p.z] {
            bytes.extend_from_slice(&c.to_le_bytes());
        }
    }
    for t in triangles {
        for i in t {
            bytes.extend_from_slice(&i.to_le_bytes());
        }
    }
    bytes.iter().fold(0xcbf2_9ce4_8422_2325_u64, |hash, &b| {
        (hash ^ u64::from(b)).wrapping_mul(0x0000_0100_0000_01b3)
    })
}

#[test]
fn the_checksum_is_the_meshs_fnv1a_and_follows_its_content_only() {
    let (v, t) =
        shapes::axis_aligned_box(Point3::new(-0.1, 0.2, -0.3), Point3::new(0.1, 0.4, -0.1));
    let ew = ErgonomicWorkspace::from_mesh(v.clone(), t.clone()).unwrap();
    assert_eq!(ew.checksum(), fnv1a_of(&v, &t));
    let clone = ew.clone();
    assert_eq!(clone.checksum(), ew.checksum());
    // The same counts, one coordinate 1 mm further out: another checksum.
    let mut moved = v.clone();
    let far = moved
        .iter()
        .position(|p| p.x > 0.0 && p.y > 0.3 && p.z > -0.2)
        .unwrap();
    moved[far].x += 1e-3;
    let other = ErgonomicWorkspace::from_mesh(moved.clone(), t.clone()).unwrap();
    assert_eq!(other.checksum(), fnv1a_of(&moved, &t));
    assert_ne!(other.checksum(), ew.checksum());
}
