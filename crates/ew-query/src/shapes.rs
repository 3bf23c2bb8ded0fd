//! Closed, manifold, outward-oriented meshes made by formula, for tests, benchmarks and for
//! controller work before a real EW exists.
//!
//! Every function here is deterministic: the same arguments give the same mesh bit for bit.

use nalgebra::{Point3, Vector3};

use crate::ErgonomicWorkspace;

/// A triangle mesh as the query structure takes it.
pub type Mesh = (Vec<Point3<f64>>, Vec<[u32; 3]>);

/// An axis-aligned box with 8 vertices and 12 triangles, counter-clockwise seen from outside.
///
/// `min` must be below `max` on every axis for the mesh to be valid.
#[must_use]
pub fn axis_aligned_box(min: Point3<f64>, max: Point3<f64>) -> Mesh {
    let vertices = (0..8)
        .map(|i| {
            Point3::new(
                if i & 1 == 0 { min.x } else { max.x },
                if i & 2 == 0 { min.y } else { max.y },
                if i & 4 == 0 { min.z } else { max.z },
            )
        })
        .collect();
    let triangles = vec![
        [0, 2, 1],
        [1, 2, 3], // z = min, normal -z
        [4, 5, 6],
        [5, 7, 6], // z = max, normal +z
        [0, 1, 4],
        [1, 5, 4], // y = min, normal -y
        [2, 6, 3],
        [3, 6, 7], // y = max, normal +y
        [0, 4, 2],
        [2, 4, 6], // x = min, normal -x
        [1, 3, 5],
        [3, 7, 5], // x = max, normal +x
    ];
    (vertices, triangles)
}

/// Settings of [`blob`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BlobSettings {
    /// Grid cells along each edge of the underlying cube; the mesh has `12 n²` triangles.
    /// Default 29 (10,092 triangles, the size of a typical EW).
    pub subdivisions: u32,
    /// Centre of the blob, metres. Default `(0.15, 0.30, -0.10)`: in front of and below a
    /// right shoulder, where an EW lies.
    pub centre_m: Point3<f64>,
    /// Semi-axes of the underlying ellipsoid, metres. Default `(0.20, 0.17, 0.22)`.
    pub radii_m: Vector3<f64>,
    /// Relative amplitude of the radial bumps and dents, in `[0, 0.6]` for a valid mesh; 0 gives
    /// an ellipsoid. Default 0.3 (clearly non-convex).
    pub bumpiness: f64,
}

impl Default for BlobSettings {
    fn default() -> Self {
        BlobSettings {
            subdivisions: 29,
            centre_m: Point3::new(0.15, 0.30, -0.10),
            radii_m: Vector3::new(0.20, 0.17, 0.22),
            bumpiness: 0.3,
        }
    }
}

/// A star-shaped, non-convex closed blob: a subdivided cube projected onto the unit sphere,
/// pushed radially by a smooth bump function, scaled to an ellipsoid and moved to `centre_m`.
///
/// Because every surface point is a radial graph over the sphere, the mesh cannot intersect
/// itself; the orientation is decided on the cube, where it is exact.
#[must_use]
pub fn blob(settings: &BlobSettings) -> Mesh {
    let n = settings.subdivisions.max(1);
    let mut index_of = std::collections::HashMap::new();
    let mut vertices = Vec::new();
    let mut vertex = |i: u32, j: u32, k: u32| -> u32 {
        *index_of.entry((i, j, k)).or_insert_with(|| {
            let half = f64::from(n) / 2.0;
            let cube = Vector3::new(
                f64::from(i) - half,
                f64::from(j) - half,
                f64::from(k) - half,
            );
            let d = cube / cube.norm();
            let bump = (3.0 * d.x + 0.5).sin() * (2.0 * d.y - 1.0).cos() * 0.7
                + (4.0 * d.z + 1.5 * d.x).sin() * 0.3;
            let r = 1.0 + settings.bumpiness * bump;
            let p = settings.centre_m
                + Vector3::new(
                    settings.radii_m.x * r * d.x,
                    settings.radii_m.y * r * d.y,
                    settings.radii_m.z * r * d.z,
                );
            vertices.push(p);
            (vertices.len() - 1) as u32
        })
    };
    let mut triangles = Vec::with_capacity(12 * (n * n) as usize);
    // Each face: the fixed axis, its value (0 or n) and the two running axes.
    for axis in 0..3usize {
        for &level in &[0, n] {
            let (u_axis, v_axis) = ((axis + 1) % 3, (axis + 2) % 3);
            let outward = if level == 0 { -1.0 } else { 1.0 };
            for a in 0..n {
                for b in 0..n {
                    let lattice = |du: u32, dv: u32| {
                        let mut c = [0u32; 3];
                        c[axis] = level;
                        c[u_axis] = a + du;
                        c[v_axis] = b + dv;
                        c
                    };
                    let corners = [lattice(0, 0), lattice(1, 0), lattice(1, 1), lattice(0, 1)];
                    // (u, v, axis) is a right-handed cycle, so u × v points along +axis.
                    let quad = if outward > 0.0 {
                        [0, 1, 2, 3]
                    } else {
                        [0, 3, 2, 1]
                    };
                    let ids: Vec<u32> = quad
                        .iter()
                        .map(|&q| {
                            let c = corners[q];
                            vertex(c[0], c[1], c[2])
                        })
                        .collect();
                    triangles.push([ids[0], ids[1], ids[2]]);
                    triangles.push([ids[0], ids[2], ids[3]]);
                }
            }
        }
    }
    (vertices, triangles)
}

/// A haptic-like test path over an EW: `steps` steps of `step_m` from the surface point above
/// the box centre, with a heading that turns a little at random each step and is steered back
/// toward the surface whenever the path is more than `steer_beyond_m` from it, so that the path
/// keeps crossing the boundary. Returns the points and the number of boundary crossings.
///
/// Deterministic for a given `seed` (SplitMix64). ew-query's and modal-controller's benchmarks
/// use it with 1 mm steps and 3 cm.
#[must_use]
pub fn haptic_path(
    ew: &ErgonomicWorkspace,
    seed: u64,
    steps: usize,
    step_m: f64,
    steer_beyond_m: f64,
) -> (Vec<Point3<f64>>, usize) {
    let mut state = seed;
    let mut unit = move || {
        state = state.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = state;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        ((z ^ (z >> 31)) >> 11) as f64 / (1u64 << 53) as f64
    };
    let mut direction = move || loop {
        let v = Vector3::new(2.0 * unit() - 1.0, 2.0 * unit() - 1.0, 2.0 * unit() - 1.0);
        let n = v.norm();
        if n > 1e-3 && n <= 1.0 {
            return v / n;
        }
    };
    let (min, max) = ew.aabb();
    let mut p = ew.closest_point(&Point3::from(
        (min.coords + max.coords) * 0.5 + Vector3::new(0.0, 0.0, 1.0),
    ));
    let mut heading = direction();
    let mut points = Vec::with_capacity(steps);
    let mut crossings = 0;
    let mut was_inside = ew.inside(&p);
    for _ in 0..steps {
        let q = ew.query(&p);
        if q.distance_m > steer_beyond_m {
            // Turn toward the surface: inward if outside, outward if inside.
            let toward = if q.inside {
                q.outward_normal.into_inner()
            } else {
                -q.outward_normal.into_inner()
            };
            heading = (heading + toward * 0.3)
                .try_normalize(0.0)
                .unwrap_or(toward);
        }
        heading = (heading + direction() * 0.05)
            .try_normalize(0.0)
            .unwrap_or(heading);
        p += heading * step_m;
        points.push(p);
        let inside = ew.inside(&p);
        if inside != was_inside {
            crossings += 1;
            was_inside = inside;
        }
    }
    (points, crossings)
}
