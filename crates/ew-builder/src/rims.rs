//! The band edges and their rims: where a fixed grid loses the exact set.
//!
//! The exact RULA-1 set is bounded in part by *band-edge faces*: the two spheres where the
//! elbow bend reaches an edge of RULA's lower-arm band (60° and 100°: every set point on them
//! is a boundary point, [`ExactSet::band_edge_radii_m`]) and the two planes of the wrist-x
//! band ([`ExactSet::band_edge_planes_x_m`]). Where such a face meets another (the plane, the
//! flexion and abduction limits, the elbow filter) the set has a sharp rim, often a thin
//! wedge. Marching tetrahedra on a grid bisects its vertices onto the boundary but cuts every
//! rim by a chord, and a wedge thinner than a cell loses its tip: the default 7.5 mm grid left
//! set points more than 6 mm outside the mesh there.
//!
//! - [`band_edge_samples`] finds boundary points on those faces and at their rims: it starts
//!   from RULA-1 sweep wrists near a face, projects them onto it (kept when the exact test
//!   accepts them), and walks along the face (great circles on a sphere, lines in a plane) in
//!   eight directions until the exact test flips, then bisects: the last point inside is a
//!   rim point. The fidelity measurement uses them for the exact → mesh Hausdorff distance.
//! - [`refine_rims`] inserts such points into the mesh where they lie outside it by more than
//!   a tolerance (greedy insertion, nearest first: the nearest triangle is split in three at
//!   the point, or its nearest edge and the twin in four), then walks the faces again from
//!   the points it missed with half the step, for a few rounds, so the samples are densest
//!   where the set is thin; the mesh stays closed, manifold and outward.

use std::collections::HashMap;

use nalgebra::{Point3, Vector3};
use rayon::prelude::*;
use serde::Serialize;

use crate::error::EwBuilderError;
use crate::exact::ExactSet;
use crate::reconstruct::{Mesh, MeshStats, PairHasher, PairMap, check_mesh};

/// Triangles by grid cell, hashed with [`PairHasher`].
type CellMap = HashMap<(i64, i64, i64), Vec<u32>, std::hash::BuildHasherDefault<PairHasher>>;

/// Insertion passes of [`refine_rims`].
const RIM_PASSES: usize = 6;
/// A new triangle must not turn more than 90° from its replaced triangle (cosine).
const MIN_TURN_COS: f64 = 0.0;
/// Steps of a local walk from a miss (a resampling round).
const LOCAL_WALK_STEPS: usize = 6;
/// Halvings of a local walk's last step (a 3.75 mm step: within 0.06 mm).
const LOCAL_BISECTIONS: u32 = 6;
/// A resampled miss stands for the others within this many local steps (one walk each).
const MISS_CELL_STEPS: f64 = 3.0;

/// How [`band_edge_samples`] samples one set of faces.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BandEdgeSampling {
    /// Start points per face (evenly strided over the eligible sweep wrists).
    pub starts_per_face: usize,
    /// Offset of the strided starts and of the walking directions, as a fraction of a stride
    /// (0 to 1): two samplings with different phases share no start and no direction.
    pub phase: f64,
    /// Walking step along the face, metres.
    pub step_m: f64,
    /// Halvings of the last step when the walk leaves the set.
    pub bisection_steps: u32,
    /// Walking steps before a walk gives up.
    pub max_steps: usize,
}

/// A face of the band edges: a sphere about the shoulder or a plane `x = c`.
#[derive(Debug, Clone, Copy)]
enum Face {
    Sphere(f64),
    PlaneX(f64),
}

impl Face {
    fn distance(&self, p: &Point3<f64>) -> f64 {
        match *self {
            Face::Sphere(r) => (p.coords.norm() - r).abs(),
            Face::PlaneX(c) => (p.x - c).abs(),
        }
    }
    fn project(&self, p: &Point3<f64>) -> Option<Point3<f64>> {
        match *self {
            Face::Sphere(r) => p
                .coords
                .try_normalize(f64::MIN_POSITIVE)
                .map(|u| Point3::from(r * u)),
            Face::PlaneX(c) => Some(Point3::new(c, p.y, p.z)),
        }
    }
    /// Two unit tangents of the face at `p` (on the face).
    fn tangents(&self, p: &Point3<f64>) -> (Vector3<f64>, Vector3<f64>) {
        match *self {
            Face::Sphere(_) => {
                let n = p
                    .coords
                    .try_normalize(f64::MIN_POSITIVE)
                    .unwrap_or_else(Vector3::z);
                let u = n
                    .cross(&Vector3::z())
                    .try_normalize(1e-9)
                    .unwrap_or_else(Vector3::x);
                (u, n.cross(&u))
            }
            Face::PlaneX(_) => (Vector3::y(), Vector3::z()),
        }
    }
    /// The point reached from `p` after `s` metres along the face in tangent direction `t`.
    fn walk(&self, p: &Point3<f64>, t: &Vector3<f64>, s: f64) -> Point3<f64> {
        match *self {
            Face::Sphere(r) => {
                let n = p.coords / r;
                let (sin, cos) = (s / r).sin_cos();
                Point3::from(r * (cos * n + sin * t))
            }
            Face::PlaneX(_) => p + s * t,
        }
    }
}

fn faces(exact: &ExactSet) -> Vec<Face> {
    let mut faces: Vec<Face> = exact
        .band_edge_radii_m()
        .into_iter()
        .map(Face::Sphere)
        .collect();
    faces.extend(exact.band_edge_planes_x_m().map(Face::PlaneX));
    faces
}

/// Boundary points of `exact` on its band-edge faces and at their rims, found from the sweep
/// wrists `cloud_m` (arm frame); deterministic, in face, start, direction order. Every point
/// returned is accepted by the exact test and lies on a band-edge face (so on the boundary);
/// the last point of each walk lies within `step_m / 2^bisection_steps` of a rim.
#[must_use]
pub fn band_edge_samples(
    exact: &ExactSet,
    cloud_m: &[Point3<f64>],
    sampling: &BandEdgeSampling,
) -> Vec<Point3<f64>> {
    face_samples(exact, cloud_m, sampling)
        .into_iter()
        .map(|s| s.point)
        .collect()
}

/// A boundary point on band-edge face `face` (an index into [`faces`]).
#[derive(Debug, Clone, Copy)]
struct FaceSample {
    face: usize,
    point: Point3<f64>,
}

/// As [`band_edge_samples`], with the face of each point.
fn face_samples(
    exact: &ExactSet,
    cloud_m: &[Point3<f64>],
    sampling: &BandEdgeSampling,
) -> Vec<FaceSample> {
    let mut out = Vec::new();
    for (index, face) in faces(exact).into_iter().enumerate() {
        let near: Vec<&Point3<f64>> = cloud_m
            .iter()
            .filter(|p| face.distance(p) <= sampling.step_m)
            .collect();
        if near.is_empty() || sampling.starts_per_face == 0 {
            continue;
        }
        let stride = (near.len() as f64 / sampling.starts_per_face as f64).max(1.0);
        let starts: Vec<Point3<f64>> = (0..sampling.starts_per_face)
            .map(|i| ((i as f64 + sampling.phase) * stride) as usize)
            .take_while(|&i| i < near.len())
            .filter_map(|i| face.project(near[i]))
            .collect();
        let walks: Vec<Vec<Point3<f64>>> = starts
            .par_iter()
            .map(|start| walk_to_rims(exact, face, start, sampling, false))
            .collect();
        out.extend(
            walks
                .into_iter()
                .flatten()
                .map(|point| FaceSample { face: index, point }),
        );
    }
    out
}

/// Walks from `start` (on `face`) along the face in eight directions until the exact test
/// flips, bisects, and returns the rim point of each walk and two face points behind it
/// (`every_step`: every face point the walk passed too); nothing when `start` is not in the
/// set.
fn walk_to_rims(
    exact: &ExactSet,
    face: Face,
    start: &Point3<f64>,
    sampling: &BandEdgeSampling,
    every_step: bool,
) -> Vec<Point3<f64>> {
    if !exact.contains(start) {
        return Vec::new();
    }
    let (u, v) = face.tangents(start);
    let mut found = Vec::new();
    for k in 0..8 {
        let angle = std::f64::consts::FRAC_PI_4 * (k as f64 + sampling.phase);
        let t = angle.cos() * u + angle.sin() * v;
        let mut inside_s = 0.0;
        for step in 1..=sampling.max_steps {
            let s = step as f64 * sampling.step_m;
            let q = face.walk(start, &t, s);
            if exact.contains(&q) {
                inside_s = s;
                if every_step {
                    found.push(q);
                }
                continue;
            }
            let mut outside_s = s;
            for _ in 0..sampling.bisection_steps {
                let mid = 0.5 * (inside_s + outside_s);
                if exact.contains(&face.walk(start, &t, mid)) {
                    inside_s = mid;
                } else {
                    outside_s = mid;
                }
            }
            // The rim point and two face points behind it, where a chord cuts deepest.
            for back in [2.0, 1.0] {
                let b = inside_s - back * 0.25 * sampling.step_m;
                if b > 0.0 {
                    let q = face.walk(start, &t, b);
                    if exact.contains(&q) {
                        found.push(q);
                    }
                }
            }
            if inside_s > 0.0 {
                found.push(face.walk(start, &t, inside_s));
            }
            break;
        }
    }
    found
}

/// Settings of [`refine_rims`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RimSettings {
    /// A rim sample farther than this outside the mesh is inserted, metres. Default 0.0008.
    pub tolerance_m: f64,
    /// How the rims are sampled first (default 160 starts per face, phase 0, 7.5 mm steps).
    pub sampling: BandEdgeSampling,
    /// Resampling rounds after the first: each walks the faces again from the samples of
    /// the last round that lay farther than `resample_beyond_m` outside the mesh, with half
    /// the last step, and inserts what lies outside. Default 4 (steps down to 0.47 mm).
    pub resample_rounds: usize,
    /// See `resample_rounds`, metres. Default 0.001.
    pub resample_beyond_m: f64,
    /// Most points inserted. Default 20,000.
    pub max_insertions: usize,
}

impl Default for RimSettings {
    fn default() -> Self {
        Self {
            tolerance_m: 0.0008,
            sampling: BandEdgeSampling {
                starts_per_face: 160,
                phase: 0.0,
                step_m: 0.0075,
                bisection_steps: 10,
                max_steps: 60,
            },
            resample_rounds: 4,
            resample_beyond_m: 0.001,
            max_insertions: 20_000,
        }
    }
}

/// What [`refine_rims`] did.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct RimStats {
    /// Band-edge boundary points sampled (all rounds).
    pub samples: usize,
    /// Sampling rounds run (the first and the resampling rounds that found misses).
    pub rounds: usize,
    /// Of those, outside the mesh by more than the tolerance before refinement.
    pub outside_before: usize,
    /// Points inserted into the mesh.
    pub inserted: usize,
    /// Largest distance of a sample outside the mesh before refinement, metres.
    pub worst_before_m: f64,
    /// What [`check_mesh`] proved about the result.
    pub mesh: MeshStats,
}

/// The closest point of triangle `abc` to `p` (Ericson, Real-Time Collision Detection, 5.1.5).
/// Which feature of a triangle a closest point lies on.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Feature {
    /// A corner (0, 1, 2).
    Corner,
    /// The edge from corner `i` to corner `i + 1`.
    Edge(usize),
    /// The interior.
    Face,
}

fn closest_on_triangle(
    p: &Vector3<f64>,
    a: &Vector3<f64>,
    b: &Vector3<f64>,
    c: &Vector3<f64>,
) -> (Vector3<f64>, Feature) {
    let (ab, ac, ap) = (b - a, c - a, p - a);
    let (d1, d2) = (ab.dot(&ap), ac.dot(&ap));
    if d1 <= 0.0 && d2 <= 0.0 {
        return (*a, Feature::Corner);
    }
    let bp = p - b;
    let (d3, d4) = (ab.dot(&bp), ac.dot(&bp));
    if d3 >= 0.0 && d4 <= d3 {
        return (*b, Feature::Corner);
    }
    let vc = d1 * d4 - d3 * d2;
    if vc <= 0.0 && d1 >= 0.0 && d3 <= 0.0 {
        return (a + ab * (d1 / (d1 - d3)), Feature::Edge(0));
    }
    let cp = p - c;
    let (d5, d6) = (ab.dot(&cp), ac.dot(&cp));
    if d6 >= 0.0 && d5 <= d6 {
        return (*c, Feature::Corner);
    }
    let vb = d5 * d2 - d1 * d6;
    if vb <= 0.0 && d2 >= 0.0 && d6 <= 0.0 {
        return (a + ac * (d2 / (d2 - d6)), Feature::Edge(2));
    }
    let va = d3 * d6 - d5 * d4;
    if va <= 0.0 && (d4 - d3) >= 0.0 && (d5 - d6) >= 0.0 {
        return (
            b + (c - b) * ((d4 - d3) / ((d4 - d3) + (d5 - d6))),
            Feature::Edge(1),
        );
    }
    let denom = 1.0 / (va + vb + vc);
    (a + ab * (vb * denom) + ac * (vc * denom), Feature::Face)
}

/// Whether the segment `p q` crosses the triangle `abc` (Möller and Trumbore), ends excluded.
fn segment_crosses(p: &Vector3<f64>, q: &Vector3<f64>, [a, b, c]: &[Vector3<f64>; 3]) -> bool {
    let dir = q - p;
    let (e1, e2) = (b - a, c - a);
    let h = dir.cross(&e2);
    let det = e1.dot(&h);
    if det.abs() < 1e-18 {
        return false;
    }
    let inv = 1.0 / det;
    let s = p - a;
    let u = inv * s.dot(&h);
    if !(0.0..=1.0).contains(&u) {
        return false;
    }
    let qv = s.cross(&e1);
    let v = inv * dir.dot(&qv);
    if v < 0.0 || u + v > 1.0 {
        return false;
    }
    let t = inv * e2.dot(&qv);
    t > 1e-9 && t < 1.0 - 1e-9
}

/// A mesh being refined, with a hash grid of its live triangles.
struct Refiner {
    positions: Vec<Vector3<f64>>,
    triangles: Vec<[u32; 3]>,
    alive: Vec<bool>,
    cell_m: f64,
    cells: CellMap,
    /// The live triangle of each directed edge.
    edge_triangle: PairMap<u32>,
}

impl Refiner {
    fn new(mesh: &Mesh, cell_m: f64) -> Self {
        let mut r = Refiner {
            positions: mesh.vertices.iter().map(|p| p.coords).collect(),
            triangles: Vec::with_capacity(mesh.triangles.len() + 1024),
            alive: Vec::with_capacity(mesh.triangles.len() + 1024),
            cell_m,
            cells: CellMap::default(),
            edge_triangle: PairMap::with_capacity_and_hasher(
                mesh.triangles.len() * 3,
                std::hash::BuildHasherDefault::default(),
            ),
        };
        for t in &mesh.triangles {
            r.add(*t);
        }
        r
    }

    fn key(&self, p: &Vector3<f64>) -> (i64, i64, i64) {
        let c = p / self.cell_m;
        (c.x.floor() as i64, c.y.floor() as i64, c.z.floor() as i64)
    }

    fn add(&mut self, t: [u32; 3]) {
        let id = self.triangles.len() as u32;
        self.triangles.push(t);
        self.alive.push(true);
        for e in 0..3 {
            self.edge_triangle.insert((t[e], t[(e + 1) % 3]), id);
        }
        let [a, b, c] = t.map(|v| self.positions[v as usize]);
        let (lo, hi) = (self.key(&a.inf(&b).inf(&c)), self.key(&a.sup(&b).sup(&c)));
        for i in lo.0..=hi.0 {
            for j in lo.1..=hi.1 {
                for k in lo.2..=hi.2 {
                    self.cells.entry((i, j, k)).or_default().push(id);
                }
            }
        }
    }

    /// The nearest live triangle within `2 cell_m` of `p`: (distance, triangle, signed side:
    /// positive when `p` is on the outer side of that triangle's plane, feature). The search
    /// stops at the first triangle within `enough_m` (then not necessarily the nearest).
    fn nearest(&self, p: &Vector3<f64>, enough_m: f64) -> Option<(f64, u32, f64, Feature)> {
        self.nearest_within(p, 1, enough_m)
            .or_else(|| self.nearest_within(p, 2, enough_m))
    }

    /// As [`Refiner::nearest`], searching `reach` cells around `p` (so within `reach` cells),
    /// nearest cell first: a triangle lies in every cell its box meets, so once a cell is
    /// farther than the best distance no later cell holds a nearer closest point.
    fn nearest_within(
        &self,
        p: &Vector3<f64>,
        reach: i64,
        enough_m: f64,
    ) -> Option<(f64, u32, f64, Feature)> {
        let (i, j, k) = self.key(p);
        let mut cells: Vec<(f64, (i64, i64, i64))> = Vec::with_capacity(125);
        for di in -reach..=reach {
            for dj in -reach..=reach {
                for dk in -reach..=reach {
                    let key = (i + di, j + dj, k + dk);
                    let lo = Vector3::new(key.0 as f64, key.1 as f64, key.2 as f64) * self.cell_m;
                    let gap = (lo - p)
                        .sup(&(p - lo).add_scalar(-self.cell_m))
                        .sup(&Vector3::zeros());
                    cells.push((gap.norm_squared(), key));
                }
            }
        }
        cells.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
        let mut best: Option<(f64, u32, Vector3<f64>, Feature)> = None;
        for (gap2, key) in cells {
            if best.is_some_and(|(bd, _, _, _)| gap2 > bd * bd || bd <= enough_m) {
                break;
            }
            for &t in self.cells.get(&key).into_iter().flatten() {
                if !self.alive[t as usize] {
                    continue;
                }
                let [a, b, c] = self.triangles[t as usize].map(|v| self.positions[v as usize]);
                let (q, feature) = closest_on_triangle(p, &a, &b, &c);
                let d = (p - q).norm();
                if best.is_none_or(|(bd, bt, _, _)| d < bd || (d == bd && t < bt)) {
                    best = Some((d, t, p - q, feature));
                }
            }
        }
        best.filter(|(d, _, _, _)| *d <= reach as f64 * self.cell_m)
            .map(|(d, t, offset, feature)| (d, t, self.side(t, feature, &offset), feature))
    }

    fn longest_edge(&self, t: u32) -> f64 {
        let [a, b, c] = self.triangles[t as usize].map(|v| self.positions[v as usize]);
        (b - a).norm().max((c - b).norm()).max((a - c).norm())
    }

    fn normal(&self, t: u32) -> Vector3<f64> {
        let [a, b, c] = self.triangles[t as usize].map(|v| self.positions[v as usize]);
        (b - a)
            .cross(&(c - a))
            .try_normalize(0.0)
            .unwrap_or_default()
    }

    /// Which side of the surface `offset` (from the closest point) points to: positive
    /// outside. On a face its normal decides, on an edge the sum of both faces' normals
    /// (the edge's pseudo-normal); at a corner it is not decided (0).
    fn side(&self, t: u32, feature: Feature, offset: &Vector3<f64>) -> f64 {
        match feature {
            Feature::Face => self.normal(t).dot(offset),
            Feature::Edge(e) => {
                let tri = self.triangles[t as usize];
                let (a, b) = (tri[e], tri[(e + 1) % 3]);
                self.edge_triangle
                    .get(&(b, a))
                    .map_or(0.0, |&u| (self.normal(t) + self.normal(u)).dot(offset))
            }
            Feature::Corner => 0.0,
        }
    }

    /// Whether the new triangles `tris` (vertex `new` at `p`, replacing `removed`) stay clear
    /// of every other live triangle near them: no edge of one crosses the other.
    fn clear_of_others(
        &self,
        tris: &[[u32; 3]],
        p: &Vector3<f64>,
        new: u32,
        removed: &[u32],
    ) -> bool {
        let at = |v: u32| {
            if v == new {
                *p
            } else {
                self.positions[v as usize]
            }
        };
        let (mut lo, mut hi) = (*p, *p);
        for tri in tris {
            for &v in tri {
                lo = lo.inf(&at(v));
                hi = hi.sup(&at(v));
            }
        }
        let (klo, khi) = (self.key(&lo), self.key(&hi));
        let mut seen: Vec<u32> = Vec::new();
        for i in klo.0..=khi.0 {
            for j in klo.1..=khi.1 {
                for k in klo.2..=khi.2 {
                    seen.extend(self.cells.get(&(i, j, k)).into_iter().flatten().copied());
                }
            }
        }
        seen.sort_unstable();
        seen.dedup();
        for &t in &seen {
            if !self.alive[t as usize] || removed.contains(&t) {
                continue;
            }
            let old = self.triangles[t as usize];
            let old_p = old.map(|v| self.positions[v as usize]);
            let (old_lo, old_hi) = (
                old_p[0].inf(&old_p[1]).inf(&old_p[2]),
                old_p[0].sup(&old_p[1]).sup(&old_p[2]),
            );
            // Boxes apart: no edge of one can cross the other.
            if (0..3).any(|a| old_lo[a] > hi[a] || old_hi[a] < lo[a]) {
                continue;
            }
            for tri in tris {
                let new_p = tri.map(at);
                for e in 0..3 {
                    let (x, y) = (tri[e], tri[(e + 1) % 3]);
                    if !old.contains(&x)
                        && !old.contains(&y)
                        && segment_crosses(&new_p[e], &new_p[(e + 1) % 3], &old_p)
                    {
                        return false;
                    }
                    let (x, y) = (old[e], old[(e + 1) % 3]);
                    if !tri.contains(&x)
                        && !tri.contains(&y)
                        && segment_crosses(&old_p[e], &old_p[(e + 1) % 3], &new_p)
                    {
                        return false;
                    }
                }
            }
        }
        true
    }

    /// Whether the new triangles `tris` (vertex `new` at `p`) are neither degenerate nor
    /// turned over: each faces the side its replaced triangle (`normals[i]`) faced. A tent
    /// over a sharp edge can fold one side back over its neighbours, which share a vertex
    /// with it and so escape the crossing tests.
    fn new_triangles_ok(
        &self,
        tris: &[[u32; 3]],
        normals: &[Vector3<f64>],
        p: &Vector3<f64>,
        new: u32,
    ) -> bool {
        tris.iter().zip(normals).all(|(tri, normal)| {
            let [x, y, z] = tri.map(|v| {
                if v == new {
                    *p
                } else {
                    self.positions[v as usize]
                }
            });
            let cross = (y - x).cross(&(z - x));
            let area2 = cross.norm();
            let longest = (y - x)
                .norm_squared()
                .max((z - x).norm_squared())
                .max((z - y).norm_squared());
            area2 > 1e-3 * longest && cross.dot(normal) > MIN_TURN_COS * area2
        })
    }

    /// Splits the edge `e` of triangle `t` and its twin at the new vertex `p` (two triangles
    /// become four); false (and nothing changed) when a new triangle would be degenerate.
    fn split_edge(&mut self, t: u32, e: usize, p: Vector3<f64>) -> bool {
        let tri = self.triangles[t as usize];
        let (a, b, c) = (tri[e], tri[(e + 1) % 3], tri[(e + 2) % 3]);
        let Some(&u) = self.edge_triangle.get(&(b, a)) else {
            return false;
        };
        let other = self.triangles[u as usize];
        let Some(d) = other.iter().copied().find(|&v| v != a && v != b) else {
            return false;
        };
        let new = self.positions.len() as u32;
        let tris = [[a, new, c], [new, b, c], [b, new, d], [new, a, d]];
        let (nt, nu) = (self.normal(t), self.normal(u));
        if !self.new_triangles_ok(&tris, &[nt, nt, nu, nu], &p, new)
            || !self.clear_of_others(&tris, &p, new, &[t, u])
        {
            return false;
        }
        self.positions.push(p);
        for old in [t, u] {
            self.alive[old as usize] = false;
            let o = self.triangles[old as usize];
            for k in 0..3 {
                self.edge_triangle.remove(&(o[k], o[(k + 1) % 3]));
            }
        }
        for tri in tris {
            self.add(tri);
        }
        true
    }

    /// Splits triangle `t` in three at the new vertex `p`; false (and nothing changed) when a
    /// new triangle would be degenerate.
    fn split_face(&mut self, t: u32, p: Vector3<f64>) -> bool {
        let [a, b, c] = self.triangles[t as usize];
        let new = self.positions.len() as u32;
        let tris = [[a, b, new], [b, c, new], [c, a, new]];
        let n = self.normal(t);
        if !self.new_triangles_ok(&tris, &[n, n, n], &p, new)
            || !self.clear_of_others(&tris, &p, new, &[t])
        {
            return false;
        }
        self.positions.push(p);
        self.alive[t as usize] = false;
        for k in 0..3 {
            self.edge_triangle
                .remove(&([a, b, c][k], [a, b, c][(k + 1) % 3]));
        }
        for tri in tris {
            self.add(tri);
        }
        true
    }

    fn into_mesh(self) -> Mesh {
        Mesh {
            vertices: self.positions.into_iter().map(Point3::from).collect(),
            triangles: self
                .triangles
                .into_iter()
                .zip(self.alive)
                .filter_map(|(t, alive)| alive.then_some(t))
                .collect(),
        }
    }
}

/// Brings the band-edge rims of `exact` within `settings.tolerance_m` of `mesh` (arm frame,
/// closed, manifold, outward): rim samples ([`band_edge_samples`] from the sweep wrists
/// `cloud_m`) farther outside than the tolerance are inserted, nearest first, each splitting
/// its nearest triangle in three (or its nearest edge and the twin in four); a sample whose
/// distance has dropped below the tolerance by then is skipped. Then up to
/// `settings.resample_rounds` rounds walk the faces again from the samples that lay more than
/// `settings.resample_beyond_m` outside, with half the last step, and insert what lies
/// outside. Deterministic (serial insertion in a fixed order).
///
/// # Errors
/// [`EwBuilderError::InvalidMesh`] when the result fails [`check_mesh`] (never expected).
pub fn refine_rims(
    mesh: &Mesh,
    exact: &ExactSet,
    cloud_m: &[Point3<f64>],
    resolution_m: f64,
    settings: &RimSettings,
) -> Result<(Mesh, RimStats), EwBuilderError> {
    let all_faces = faces(exact);
    let mut samples = face_samples(exact, cloud_m, &settings.sampling);
    let mut refiner = Refiner::new(mesh, resolution_m.max(1e-4));
    let mut worst_before_m = 0.0f64;
    let mut outside_before = 0usize;
    let mut total_samples = 0usize;
    let mut inserted = 0usize;
    let mut rounds = 0usize;
    for round in 0..=settings.resample_rounds {
        rounds = round + 1;
        total_samples += samples.len();
        let mut outside: Vec<(f64, usize)> = samples
            .par_iter()
            .enumerate()
            .filter_map(|(i, s)| {
                refiner
                    .nearest(&s.point.coords, settings.tolerance_m)
                    .filter(|(d, _, side, _)| *d > settings.tolerance_m && *side > 0.0)
                    .map(|(d, _, _, _)| (d, i))
            })
            .collect();
        // Nearest first, in passes: each insertion moves the surface towards the samples
        // beyond it, and no tent may rise above its base's longest edge or a cell (steeper tents could
        // pierce the surface nearby; every tent is also tested against the triangles around
        // it), so the mesh grows out to the rims a step at a time.
        outside.sort_by(|x, y| x.0.total_cmp(&y.0).then(x.1.cmp(&y.1)));
        if round == 0 {
            worst_before_m = outside.last().map_or(0.0, |x| x.0);
            outside_before = outside.len();
        }
        if outside.is_empty() {
            break;
        }
        // Where the mesh missed, the next round walks the face again from the misses with
        // half the step: samples get denser where the set is thin (a layer or wedge that
        // the grid cut off), one walk per few local steps.
        let cell_m = MISS_CELL_STEPS * settings.sampling.step_m / 2f64.powi(round as i32 + 1);
        let mut seen: HashMap<(i64, i64, i64), (), std::hash::BuildHasherDefault<PairHasher>> =
            HashMap::default();
        let misses: Vec<FaceSample> = outside
            .iter()
            .rev()
            .filter(|&&(d, _)| d > settings.resample_beyond_m)
            .map(|&(_, i)| samples[i])
            .filter(|m| {
                let c = m.point.coords / cell_m;
                seen.insert(
                    (c.x.floor() as i64, c.y.floor() as i64, c.z.floor() as i64),
                    (),
                )
                .is_none()
            })
            .collect();
        for _pass in 0..RIM_PASSES {
            let mut left = Vec::new();
            let mut progressed = false;
            for &(d0, i) in &outside {
                if inserted >= settings.max_insertions {
                    break;
                }
                let p = samples[i].point.coords;
                let Some((d, t, side, feature)) = refiner.nearest(&p, settings.tolerance_m) else {
                    left.push((d0, i));
                    continue;
                };
                if d <= settings.tolerance_m || side <= 0.0 {
                    continue;
                }
                if d > refiner.longest_edge(t).min(refiner.cell_m) {
                    left.push((d, i));
                    continue;
                }
                let done = match feature {
                    Feature::Face => refiner.split_face(t, p),
                    Feature::Edge(e) => refiner.split_edge(t, e, p),
                    Feature::Corner => false,
                };
                if done {
                    inserted += 1;
                    progressed = true;
                } else {
                    left.push((d, i));
                }
            }
            if !progressed {
                break;
            }
            left.sort_by(|x, y| x.0.total_cmp(&y.0).then(x.1.cmp(&y.1)));
            outside = left;
        }
        if round == settings.resample_rounds {
            break;
        }
        let local = BandEdgeSampling {
            step_m: settings.sampling.step_m / 2f64.powi(round as i32 + 1),
            max_steps: LOCAL_WALK_STEPS,
            bisection_steps: LOCAL_BISECTIONS,
            phase: 0.5 / (round as f64 + 2.0),
            ..settings.sampling
        };
        samples = misses
            .par_iter()
            .flat_map_iter(|m| {
                walk_to_rims(exact, all_faces[m.face], &m.point, &local, true)
                    .into_iter()
                    .map(move |point| FaceSample {
                        face: m.face,
                        point,
                    })
            })
            .collect();
    }
    let refined = refiner.into_mesh();
    let mesh_stats = check_mesh(&refined).map_err(|reason| EwBuilderError::InvalidMesh {
        reason: format!("after rim refinement: {reason}"),
    })?;
    let stats = RimStats {
        samples: total_samples,
        rounds,
        outside_before,
        inserted,
        worst_before_m,
        mesh: mesh_stats,
    };
    Ok((refined, stats))
}
