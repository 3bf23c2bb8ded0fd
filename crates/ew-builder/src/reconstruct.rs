//! Surface reconstruction: from the RULA-1 cloud and the exact set to a closed, manifold,
//! outward-oriented triangle mesh.
//!
//! 1. **Occupancy.** Grid cells (spacing `resolution_m`) that hold a RULA-1 wrist of a
//!    dense locator sweep ([`SweepPlan::locator`]: only configurations that can score 1)
//!    are occupied; a dilation by `band_cells` (a morphological closing's first half)
//!    marks the cells that can touch the workspace. The sweep locates the set cheaply.
//! 2. **Exact classification.** Every grid vertex of a marked cell is classified with the
//!    exact membership test ([`ExactSet::contains`]); all other vertices are outside.
//!    Because the field is exact there are no sampling holes to close, so the erosion
//!    half of a closing (and the blur a point-splatting field needs) is not needed.
//! 3. **Marching tetrahedra.** Each cell is split into the six tetrahedra of the Kuhn
//!    (Freudenthal) triangulation around its main diagonal, which neighbouring cells
//!    share face by face. A tetrahedron with mixed corners gives one triangle or one quad.
//!    Unlike marching cubes there is no ambiguous case, so the surface is a closed
//!    2-manifold by construction; [`check_mesh`] proves it anyway.
//! 4. **Exact vertices and weld.** Each crossing edge gets one vertex, found by bisecting
//!    the exact test along the edge (`bisection_steps` halvings), and every polygon that
//!    meets that edge uses it: the weld is by edge identity, never by distance.
//! 5. **Orientation.** Each triangle is turned so that its normal points from the inside
//!    corners of its tetrahedron to the outside ones.

use std::collections::HashMap;

use nalgebra::{Point3, Vector3};
use rayon::prelude::*;
use serde::Serialize;

use crate::EwBuilderError;
use crate::exact::ExactSet;
use crate::sweep::SweepPlan;

/// Settings of the reconstruction.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ReconstructSettings {
    /// Grid spacing, metres. Default 0.0075 (the profile's default `resolution_m`).
    pub resolution_m: f64,
    /// Dilation of the occupied cells, in cells. Default 2: the default locator sampling
    /// leaves no gap wider than about one cell in the RULA-1 cloud at 5 mm and coarser
    /// (`inside_vertices_at_band_edge` in [`ReconstructStats`] reports any shortfall).
    pub band_cells: usize,
    /// Halvings of each crossing edge. Default 5 (vertex within 1/64 of an edge of the
    /// exact boundary: 0.2 mm on the longest edge at 7.5 mm spacing).
    pub bisection_steps: u32,
}

impl Default for ReconstructSettings {
    fn default() -> Self {
        Self {
            resolution_m: 0.0075,
            band_cells: 2,
            bisection_steps: 5,
        }
    }
}

/// A triangle mesh with shared vertices.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Mesh {
    /// Vertex positions, metres.
    pub vertices: Vec<Point3<f64>>,
    /// Counter-clockwise seen from outside, zero-based.
    pub triangles: Vec<[u32; 3]>,
}

/// What the topological check proved about a mesh.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct MeshStats {
    /// Vertices.
    pub vertices: usize,
    /// Triangles.
    pub triangles: usize,
    /// Undirected edges (each shared by exactly two triangles).
    pub edges: usize,
    /// Connected components (by shared edges).
    pub components: usize,
    /// Euler characteristic V − E + F (2 per sphere-like component).
    pub euler_characteristic: i64,
    /// Enclosed volume, cubic metres (positive: outward orientation).
    pub volume_m3: f64,
    /// Surface area, square metres.
    pub area_m2: f64,
    /// Smallest triangle area, square metres.
    pub min_triangle_area_m2: f64,
}

/// Numbers about one reconstruction.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct ReconstructStats {
    /// Grid vertices along x, y, z.
    pub grid: [usize; 3],
    /// Cells marked by occupancy and dilation.
    pub band_cells: usize,
    /// Grid vertices classified with the exact test.
    pub classified_vertices: usize,
    /// Grid vertices found inside.
    pub inside_vertices: usize,
    /// Inside vertices next to a cell outside the band: where the exact set may reach
    /// beyond what the sweep located (0 when the sweep's coverage is enough).
    pub inside_vertices_at_band_edge: usize,
    /// Exact-test calls spent on vertex bisection.
    pub bisection_tests: usize,
    /// What [`check_mesh`] proved about the result.
    pub mesh: MeshStats,
}

/// The six tetrahedra of the Kuhn triangulation of the unit cube, as corner indices
/// (`corner = x + 2y + 4z`): each walks from corner 0 to corner 7 along one axis order.
const KUHN_TETRAHEDRA: [[usize; 4]; 6] = [
    [0, 1, 3, 7],
    [0, 1, 5, 7],
    [0, 2, 3, 7],
    [0, 2, 6, 7],
    [0, 4, 5, 7],
    [0, 4, 6, 7],
];

/// A regular grid of vertices `origin + spacing · (i, j, k)`.
#[derive(Debug, Clone, Copy)]
struct Grid {
    origin: Point3<f64>,
    spacing: f64,
    n: [usize; 3],
}

impl Grid {
    fn index(&self, i: usize, j: usize, k: usize) -> usize {
        i + self.n[0] * (j + self.n[1] * k)
    }
    fn position(&self, index: usize) -> Point3<f64> {
        let i = index % self.n[0];
        let j = (index / self.n[0]) % self.n[1];
        let k = index / (self.n[0] * self.n[1]);
        self.origin + self.spacing * Vector3::new(i as f64, j as f64, k as f64)
    }
    fn cells(&self) -> [usize; 3] {
        [self.n[0] - 1, self.n[1] - 1, self.n[2] - 1]
    }
}

/// A polygon of one tetrahedron: its crossing edges as (inside vertex, outside vertex)
/// grid indices, in counter-clockwise order seen from outside.
#[derive(Debug, Clone, Copy)]
struct Polygon {
    edges: [(u32, u32); 4],
    len: u8,
}

/// Reconstructs the boundary of `exact`, located by the RULA-1 wrists of `locator`
/// (usually [`SweepPlan::locator`]; any plan works, a sparse one leaves band-edge cells).
///
/// # Errors
/// [`EwBuilderError::EmptyWorkspace`] when the plan has no RULA-1 configuration;
/// [`EwBuilderError::InvalidMesh`] when the result fails [`check_mesh`] (never expected).
pub fn reconstruct(
    exact: &ExactSet,
    locator: &SweepPlan,
    settings: &ReconstructSettings,
) -> Result<(Mesh, ReconstructStats), EwBuilderError> {
    let h = settings.resolution_m;
    type Bounds = Option<(Point3<f64>, Point3<f64>)>;
    let bounds: Bounds = locator.fold_rula1(
        || None,
        |acc: &mut Bounds, p| {
            *acc = Some(match *acc {
                None => (p, p),
                Some((lo, hi)) => (lo.inf(&p), hi.sup(&p)),
            });
        },
        |a, b| match (a, b) {
            (Some((l1, h1)), Some((l2, h2))) => Some((l1.inf(&l2), h1.sup(&h2))),
            (x, None) | (None, x) => x,
        },
    );
    let Some((lo, hi)) = bounds else {
        return Err(EwBuilderError::EmptyWorkspace {
            configurations: locator.configurations(),
        });
    };
    let margin = (settings.band_cells + 2) as f64 * h;
    let origin = Point3::from(((lo.coords.add_scalar(-margin)) / h).map(f64::floor) * h);
    let extent = hi - origin;
    let n = [0, 1, 2].map(|a| ((extent[a] + margin) / h).ceil() as usize + 1);
    let grid = Grid {
        origin,
        spacing: h,
        n,
    };
    let [cx, cy, cz] = grid.cells();
    let cell_index = |i: usize, j: usize, k: usize| i + cx * (j + cy * k);

    // 1. Occupancy (a bit per cell, or-merged: thread-independent) and dilation
    //    (separable: one pass per axis, Chebyshev radius).
    let words = (cx * cy * cz).div_ceil(64);
    let bits: Vec<u64> = locator.fold_rula1(
        || vec![0u64; words],
        |acc: &mut Vec<u64>, p| {
            let c = (p - origin) / h;
            let (i, j, k) = (c.x as usize, c.y as usize, c.z as usize);
            if i < cx && j < cy && k < cz {
                let cell = cell_index(i, j, k);
                acc[cell / 64] |= 1 << (cell % 64);
            }
        },
        |mut a, b| {
            for (x, y) in a.iter_mut().zip(b) {
                *x |= y;
            }
            a
        },
    );
    let mut cells: Vec<bool> = (0..cx * cy * cz)
        .map(|c| bits[c / 64] >> (c % 64) & 1 == 1)
        .collect();
    drop(bits);
    let radius = settings.band_cells;
    for axis in 0..3 {
        let mut next = cells.clone();
        let dims = [cx, cy, cz];
        for k in 0..cz {
            for j in 0..cy {
                for i in 0..cx {
                    if !cells[cell_index(i, j, k)] {
                        continue;
                    }
                    let here = [i, j, k];
                    let from = here[axis].saturating_sub(radius);
                    let to = (here[axis] + radius).min(dims[axis] - 1);
                    for t in from..=to {
                        let mut at = here;
                        at[axis] = t;
                        next[cell_index(at[0], at[1], at[2])] = true;
                    }
                }
            }
        }
        cells = next;
    }
    let band_cells = cells.iter().filter(|c| **c).count();

    // 2. Exact classification of every vertex of a marked cell.
    let mut needed = vec![false; n[0] * n[1] * n[2]];
    for k in 0..cz {
        for j in 0..cy {
            for i in 0..cx {
                if cells[cell_index(i, j, k)] {
                    for corner in 0..8 {
                        needed[grid.index(
                            i + (corner & 1),
                            j + ((corner >> 1) & 1),
                            k + (corner >> 2),
                        )] = true;
                    }
                }
            }
        }
    }
    let candidates: Vec<usize> = (0..needed.len()).filter(|&v| needed[v]).collect();
    let verdicts: Vec<bool> = candidates
        .par_iter()
        .map(|&v| exact.contains(&grid.position(v)))
        .collect();
    let mut inside = vec![false; needed.len()];
    for (&v, &is_in) in candidates.iter().zip(&verdicts) {
        inside[v] = is_in;
    }
    drop(needed);
    let mut band_edge_inside = 0usize;
    for (&v, _) in candidates
        .iter()
        .zip(&verdicts)
        .filter(|(_, is_in)| **is_in)
    {
        let (i, j, k) = (v % n[0], (v / n[0]) % n[1], v / (n[0] * n[1]));
        let touches_unmarked = (0..8).any(|c| {
            let (ci, cj, ck) = (i + (c & 1), j + ((c >> 1) & 1), k + (c >> 2));
            // Cell (ci-1, cj-1, ck-1) .. (ci, cj, ck) around the vertex.
            ci == 0
                || cj == 0
                || ck == 0
                || ci > cx
                || cj > cy
                || ck > cz
                || !cells[cell_index(ci - 1, cj - 1, ck - 1)]
        });
        band_edge_inside += usize::from(touches_unmarked);
    }

    // 3. Marching tetrahedra, slab by slab in z (deterministic concatenation).
    let slabs: Vec<Vec<Polygon>> = (0..cz)
        .into_par_iter()
        .map(|k| {
            let mut polygons = Vec::new();
            for j in 0..cy {
                for i in 0..cx {
                    // Every cell with an inside corner, marked or not: a cell just outside
                    // the band can share an inside vertex with a marked one.
                    let corners: [usize; 8] = std::array::from_fn(|c| {
                        grid.index(i + (c & 1), j + ((c >> 1) & 1), k + (c >> 2))
                    });
                    let states: [bool; 8] = corners.map(|v| inside[v]);
                    if states.iter().all(|s| *s) || states.iter().all(|s| !*s) {
                        continue;
                    }
                    for tet in KUHN_TETRAHEDRA {
                        if let Some(polygon) = tetrahedron_polygon(
                            &grid,
                            tet.map(|c| corners[c]),
                            tet.map(|c| states[c]),
                        ) {
                            polygons.push(polygon);
                        }
                    }
                }
            }
            polygons
        })
        .collect();

    // 4. One vertex per crossing edge, in order of first use; positions by bisection.
    let mut vertex_of: HashMap<(u32, u32), u32> = HashMap::new();
    let mut edges: Vec<(u32, u32)> = Vec::new();
    for polygon in slabs.iter().flatten() {
        for &edge in &polygon.edges[..usize::from(polygon.len)] {
            vertex_of.entry(edge).or_insert_with(|| {
                edges.push(edge);
                (edges.len() - 1) as u32
            });
        }
    }
    let steps = settings.bisection_steps;
    let vertices: Vec<Point3<f64>> = edges
        .par_iter()
        .map(|&(a, b)| {
            let (mut p_in, mut p_out) = (grid.position(a as usize), grid.position(b as usize));
            for _ in 0..steps {
                let mid = nalgebra::center(&p_in, &p_out);
                if exact.contains(&mid) {
                    p_in = mid;
                } else {
                    p_out = mid;
                }
            }
            nalgebra::center(&p_in, &p_out)
        })
        .collect();

    // 5. Triangles in each polygon's (outward) cycle order; quads split along the
    //    diagonal that keeps the smaller triangle larger.
    let mut triangles = Vec::new();
    for polygon in slabs.iter().flatten() {
        let e = &polygon.edges;
        if polygon.len == 3 {
            triangles.push([vertex_of[&e[0]], vertex_of[&e[1]], vertex_of[&e[2]]]);
            continue;
        }
        let ids = [0, 1, 2, 3].map(|i| vertex_of[&e[i]]);
        let area = |x: u32, y: u32, z: u32| {
            let [a, b, c] = [x, y, z].map(|v| vertices[v as usize]);
            (b - a).cross(&(c - a)).norm()
        };
        let split_02 = area(ids[0], ids[1], ids[2]).min(area(ids[0], ids[2], ids[3]));
        let split_13 = area(ids[1], ids[2], ids[3]).min(area(ids[1], ids[3], ids[0]));
        if split_02 >= split_13 {
            triangles.push([ids[0], ids[1], ids[2]]);
            triangles.push([ids[0], ids[2], ids[3]]);
        } else {
            triangles.push([ids[1], ids[2], ids[3]]);
            triangles.push([ids[1], ids[3], ids[0]]);
        }
    }
    let mesh = Mesh {
        vertices,
        triangles,
    };
    let mesh_stats = check_mesh(&mesh).map_err(|reason| EwBuilderError::InvalidMesh { reason })?;
    let stats = ReconstructStats {
        grid: n,
        band_cells,
        classified_vertices: candidates.len(),
        inside_vertices: verdicts.iter().filter(|v| **v).count(),
        inside_vertices_at_band_edge: band_edge_inside,
        bisection_tests: edges.len() * steps as usize,
        mesh: mesh_stats,
    };
    Ok((mesh, stats))
}

/// The polygon of one tetrahedron (corners as grid indices, their states), if it has one.
///
/// The orientation is decided combinatorially, on the polygon through the edge midpoints
/// (the isosurface of the linear interpolant of the 0/1 states, which separates the
/// inside corners from the outside ones cleanly): its normal must point from the inside
/// corners' centroid toward the outside corners'. The real vertices move along the same
/// edges, so neighbouring polygons stay consistently oriented whatever the bisection finds.
fn tetrahedron_polygon(grid: &Grid, corners: [usize; 4], inside: [bool; 4]) -> Option<Polygon> {
    let mut ins = [0usize; 4];
    let mut outs = [0usize; 4];
    let (mut n_in, mut n_out) = (0, 0);
    for (c, &is_inside) in inside.iter().enumerate() {
        if is_inside {
            ins[n_in] = c;
            n_in += 1;
        } else {
            outs[n_out] = c;
            n_out += 1;
        }
    }
    if n_in == 0 || n_out == 0 {
        return None;
    }
    let position = |c: usize| grid.position(corners[c]);
    let centroid = |set: &[usize]| {
        set.iter()
            .map(|&c| position(c).coords)
            .sum::<Vector3<f64>>()
            / set.len() as f64
    };
    let outward = centroid(&outs[..n_out]) - centroid(&ins[..n_in]);
    let edge = |a: usize, b: usize| (corners[a] as u32, corners[b] as u32);
    let mut local = [(0usize, 0usize); 4];
    let len = match n_in {
        1 => {
            for slot in 0..3 {
                local[slot] = (ins[0], outs[slot]);
            }
            3
        }
        3 => {
            for slot in 0..3 {
                local[slot] = (ins[slot], outs[0]);
            }
            3
        }
        _ => {
            // Two in (a, b), two out (c, d): the quad a-c, a-d, b-d, b-c is a cycle.
            let (a, b, c, d) = (ins[0], ins[1], outs[0], outs[1]);
            local = [(a, c), (a, d), (b, d), (b, c)];
            4
        }
    };
    let mid = |k: usize| nalgebra::center(&position(local[k].0), &position(local[k].1));
    let normal = (mid(1) - mid(0)).cross(&(mid(2) - mid(0)));
    if normal.dot(&outward) < 0.0 {
        local[..len].reverse();
    }
    let mut edges = [(0u32, 0u32); 4];
    for k in 0..len {
        edges[k] = edge(local[k].0, local[k].1);
    }
    Some(Polygon {
        edges,
        len: len as u8,
    })
}

/// Proves that a mesh is closed (every edge shared by exactly two triangles), consistently
/// oriented (each shared edge used once in each direction), manifold at every vertex (its
/// triangles form one fan), free of degenerate triangles and out-of-range indices, and
/// encloses a positive volume (outward orientation).
///
/// # Errors
/// A message naming the failed check and the offending element.
pub fn check_mesh(mesh: &Mesh) -> Result<MeshStats, String> {
    let nv = mesh.vertices.len();
    if mesh.triangles.is_empty() {
        return Err("mesh has no triangles".to_owned());
    }
    if let Some((i, v)) = mesh
        .vertices
        .iter()
        .enumerate()
        .find(|(_, v)| !v.coords.iter().all(|c| c.is_finite()))
    {
        return Err(format!("vertex {i} is not finite: {v}"));
    }
    let mut directed: HashMap<(u32, u32), u32> = HashMap::with_capacity(mesh.triangles.len() * 3);
    let mut min_area = f64::INFINITY;
    let (mut area, mut volume) = (0.0, 0.0);
    for (t, tri) in mesh.triangles.iter().enumerate() {
        if let Some(v) = tri.iter().find(|v| **v as usize >= nv) {
            return Err(format!(
                "triangle {t} uses vertex {v}, but there are only {nv}"
            ));
        }
        if tri[0] == tri[1] || tri[1] == tri[2] || tri[0] == tri[2] {
            return Err(format!("triangle {t} repeats a vertex: {tri:?}"));
        }
        let [a, b, c] = tri.map(|v| mesh.vertices[v as usize]);
        let cross = (b - a).cross(&(c - a));
        let a2 = 0.5 * cross.norm();
        if a2 <= 0.0 {
            return Err(format!("triangle {t} is degenerate (zero area): {tri:?}"));
        }
        min_area = min_area.min(a2);
        area += a2;
        volume += a.coords.dot(&b.coords.cross(&c.coords)) / 6.0;
        for e in 0..3 {
            let key = (tri[e], tri[(e + 1) % 3]);
            if directed.insert(key, t as u32).is_some() {
                return Err(format!(
                    "edge {}-{} is used twice in the same direction (triangle {t}): not consistently oriented or not manifold",
                    key.0, key.1
                ));
            }
        }
    }
    for (&(a, b), &t) in &directed {
        if !directed.contains_key(&(b, a)) {
            return Err(format!(
                "edge {a}-{b} of triangle {t} has no opposite triangle: the mesh is not closed"
            ));
        }
    }
    // Vertex fans: walk around each vertex through the opposite half-edges.
    let mut next_around: HashMap<(u32, u32), u32> = HashMap::with_capacity(directed.len());
    let mut used = vec![0usize; nv];
    for tri in &mesh.triangles {
        for e in 0..3 {
            let (v, a, b) = (tri[e], tri[(e + 1) % 3], tri[(e + 2) % 3]);
            // Around v: from outgoing edge v->a to outgoing edge v->b of the next triangle.
            next_around.insert((v, a), b);
            used[v as usize] += 1;
        }
    }
    let mut visited: HashMap<u32, usize> = HashMap::new();
    for tri in &mesh.triangles {
        for e in 0..3 {
            let v = tri[e];
            if visited.contains_key(&v) {
                continue;
            }
            let start = tri[(e + 1) % 3];
            let mut at = start;
            let mut steps = 0;
            loop {
                let Some(&b) = next_around.get(&(v, at)) else {
                    return Err(format!("vertex {v}: its fan is open"));
                };
                steps += 1;
                // Triangle (v, at, b) has edge b->v; the next triangle around v uses v->b.
                at = b;
                if at == start || steps > used[v as usize] {
                    break;
                }
            }
            if steps != used[v as usize] {
                return Err(format!(
                    "vertex {v} is not manifold: its {} triangles form more than one fan",
                    used[v as usize]
                ));
            }
            visited.insert(v, steps);
        }
    }
    if let Some(v) = (0..nv).find(|&v| used[v] == 0) {
        return Err(format!("vertex {v} is used by no triangle"));
    }
    if volume <= 0.0 {
        return Err(format!(
            "enclosed volume is {volume} m³: the mesh is oriented inward"
        ));
    }
    // Components by union-find over shared edges.
    let mut parent: Vec<usize> = (0..mesh.triangles.len()).collect();
    fn find(parent: &mut [usize], mut x: usize) -> usize {
        while parent[x] != x {
            parent[x] = parent[parent[x]];
            x = parent[x];
        }
        x
    }
    for (&(a, b), &t) in &directed {
        if let Some(&u) = directed.get(&(b, a)) {
            let (ra, rb) = (find(&mut parent, t as usize), find(&mut parent, u as usize));
            if ra != rb {
                parent[ra] = rb;
            }
        }
    }
    let components = (0..parent.len())
        .filter(|&t| find(&mut parent, t) == t)
        .count();
    let edges = directed.len() / 2;
    Ok(MeshStats {
        vertices: nv,
        triangles: mesh.triangles.len(),
        edges,
        components,
        euler_characteristic: nv as i64 - edges as i64 + mesh.triangles.len() as i64,
        volume_m3: volume,
        area_m2: area,
        min_triangle_area_m2: min_area,
    })
}
