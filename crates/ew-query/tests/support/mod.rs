//! Independent reference implementations and test meshes, shared by the integration tests and
//! the benchmark. Nothing here uses the crate's query code.

#![allow(
    dead_code,
    unreachable_pub,
    reason = "each test binary uses a different subset"
)]

use ew_query::nalgebra::{Point3, Vector3};

/// A small deterministic generator (SplitMix64), so tests need no extra dependency.
#[derive(Clone, Debug)]
pub struct Rng(u64);

impl Rng {
    pub fn new(seed: u64) -> Self {
        Rng(seed)
    }

    pub fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^ (z >> 31)
    }

    /// Uniform in [0, 1).
    pub fn unit(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 / (1u64 << 53) as f64
    }

    pub fn range(&mut self, low: f64, high: f64) -> f64 {
        low + (high - low) * self.unit()
    }

    pub fn index(&mut self, n: usize) -> usize {
        (self.next_u64() % n as u64) as usize
    }

    /// A uniformly distributed unit vector.
    pub fn direction(&mut self) -> Vector3<f64> {
        loop {
            let v = Vector3::new(
                self.range(-1.0, 1.0),
                self.range(-1.0, 1.0),
                self.range(-1.0, 1.0),
            );
            let n = v.norm();
            if n > 1e-3 && n <= 1.0 {
                return v / n;
            }
        }
    }
}

/// Closest point of segment `ab` to `p`.
fn closest_on_segment(p: &Point3<f64>, a: &Point3<f64>, b: &Point3<f64>) -> Point3<f64> {
    let ab = b - a;
    let t = ((p - a).dot(&ab) / ab.norm_squared()).clamp(0.0, 1.0);
    a + ab * t
}

/// Closest point of a triangle to `p`, by a formulation different from the crate's (Ericson's
/// Voronoi regions): project onto the plane; if the projection is inside (same-side tests against
/// the three edges), it is the answer; otherwise the nearest of the three edge segments.
pub fn closest_on_triangle(
    p: &Point3<f64>,
    a: &Point3<f64>,
    b: &Point3<f64>,
    c: &Point3<f64>,
) -> Point3<f64> {
    let n = (b - a).cross(&(c - a));
    let n2 = n.norm_squared();
    let projected = p - n * ((p - a).dot(&n) / n2);
    let inside = (b - a).cross(&(projected - a)).dot(&n) >= 0.0
        && (c - b).cross(&(projected - b)).dot(&n) >= 0.0
        && (a - c).cross(&(projected - c)).dot(&n) >= 0.0;
    if inside {
        return projected;
    }
    let candidates = [
        closest_on_segment(p, a, b),
        closest_on_segment(p, b, c),
        closest_on_segment(p, c, a),
    ];
    let mut best = candidates[0];
    for q in &candidates[1..] {
        if (p - q).norm_squared() < (p - best).norm_squared() {
            best = *q;
        }
    }
    best
}

/// Brute force over every triangle: the closest point and its distance.
pub fn brute_force_closest(
    vertices: &[Point3<f64>],
    triangles: &[[u32; 3]],
    p: &Point3<f64>,
) -> (Point3<f64>, f64) {
    let mut best = Point3::origin();
    let mut best_d = f64::INFINITY;
    for t in triangles {
        let q = closest_on_triangle(
            p,
            &vertices[t[0] as usize],
            &vertices[t[1] as usize],
            &vertices[t[2] as usize],
        );
        let d = (p - q).norm();
        if d < best_d {
            best_d = d;
            best = q;
        }
    }
    (best, best_d)
}

/// Generalized winding number (Jacobson et al. 2013): the sum of the signed solid angles of all
/// triangles seen from `p` (Van Oosterom and Strackee 1983), over 4π. 1 inside, 0 outside.
pub fn winding_number(vertices: &[Point3<f64>], triangles: &[[u32; 3]], p: &Point3<f64>) -> f64 {
    let mut total = 0.0;
    for t in triangles {
        let a = vertices[t[0] as usize] - p;
        let b = vertices[t[1] as usize] - p;
        let c = vertices[t[2] as usize] - p;
        let (la, lb, lc) = (a.norm(), b.norm(), c.norm());
        let numerator = a.dot(&b.cross(&c));
        let denominator = la * lb * lc + a.dot(&b) * lc + a.dot(&c) * lb + b.dot(&c) * la;
        total += 2.0 * numerator.atan2(denominator);
    }
    total / (4.0 * std::f64::consts::PI)
}

/// A closed mesh from a set of filled unit voxels (boundary faces, two triangles each), scaled by
/// `cell_m` and moved by `origin_m`. The caller chooses a set without voxels that touch only
/// along an edge or at a corner, so the mesh is manifold.
pub fn voxel_mesh(
    filled: &dyn Fn(i32, i32, i32) -> bool,
    extent: [i32; 3],
    cell_m: f64,
    origin_m: Vector3<f64>,
) -> (Vec<Point3<f64>>, Vec<[u32; 3]>) {
    let mut index = std::collections::HashMap::new();
    let mut vertices = Vec::new();
    let mut vertex = |c: [i32; 3]| -> u32 {
        *index.entry(c).or_insert_with(|| {
            vertices.push(
                Point3::new(f64::from(c[0]), f64::from(c[1]), f64::from(c[2])) * cell_m + origin_m,
            );
            (vertices.len() - 1) as u32
        })
    };
    let mut triangles = Vec::new();
    for x in 0..extent[0] {
        for y in 0..extent[1] {
            for z in 0..extent[2] {
                if !filled(x, y, z) {
                    continue;
                }
                for axis in 0..3 {
                    for &side in &[-1i32, 1] {
                        let mut neighbour = [x, y, z];
                        neighbour[axis] += side;
                        if filled(neighbour[0], neighbour[1], neighbour[2]) {
                            continue;
                        }
                        let (u, v) = ((axis + 1) % 3, (axis + 2) % 3);
                        let mut base = [x, y, z];
                        if side > 0 {
                            base[axis] += 1;
                        }
                        let corner = |du: i32, dv: i32| {
                            let mut c = base;
                            c[u] += du;
                            c[v] += dv;
                            c
                        };
                        let quad = if side > 0 {
                            [corner(0, 0), corner(1, 0), corner(1, 1), corner(0, 1)]
                        } else {
                            [corner(0, 0), corner(0, 1), corner(1, 1), corner(1, 0)]
                        };
                        let ids: Vec<u32> = quad.iter().map(|&c| vertex(c)).collect();
                        triangles.push([ids[0], ids[1], ids[2]]);
                        triangles.push([ids[0], ids[2], ids[3]]);
                    }
                }
            }
        }
    }
    (vertices, triangles)
}

/// A U-shaped channel: a 4 × 3 × 3 block of 5 cm voxels with a 2 × 3 × 2 notch cut from the top.
pub fn notched_block() -> (Vec<Point3<f64>>, Vec<[u32; 3]>) {
    let filled = |x: i32, y: i32, z: i32| {
        let in_block = (0..4).contains(&x) && (0..3).contains(&y) && (0..3).contains(&z);
        let in_notch = (1..3).contains(&x) && (1..3).contains(&z);
        in_block && !in_notch
    };
    voxel_mesh(&filled, [4, 3, 3], 0.05, Vector3::new(-0.1, 0.2, -0.3))
}
