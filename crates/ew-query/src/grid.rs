//! A uniform grid of exact candidate lists over the band around the surface, where the haptic
//! loop spends its time. A query in a covered cell tests only that cell's few triangles; anywhere
//! else it falls back to the BVH.
//!
//! # Why the lists are exact
//!
//! For a cell with centre `c` and half diagonal `h`, let `t_c` be the triangle nearest to `c`
//! and `U = max over the cell's corners of dist(corner, t_c)`. The distance to a triangle is
//! convex, so `dist(x, t_c) <= U` for every `x` in the cell, hence the nearest triangle `t*` of
//! any such `x` has `dist(x, t*) <= U`, and `dist(c, t*) <= U + h`. The list holds every triangle
//! with `dist(c, t) <= U + h` (inflated for rounding), so it holds every triangle that can be
//! nearest, ties included, and the lexicographic minimum over the list equals the one over all
//! triangles: the same answer as the BVH and as brute force, bit for bit.

use crate::bvh::{Bvh, Closest, Nearest};

/// Cells per mean edge length: the cell edge is half the mean triangle edge.
const CELL_PER_EDGE: f64 = 0.5;
/// The band is this many cell edges on each side of the surface.
const BAND_CELLS: f64 = 8.0;
/// Cells with more candidates than this are left to the BVH.
const MAX_CANDIDATES: usize = 96;
/// Upper limit on the number of cells (memory: 4 bytes per cell plus the lists).
const MAX_CELLS: usize = 4_000_000;

/// The grid: compressed rows of leaf-order triangle indices per cell.
#[derive(Clone, Debug)]
pub(crate) struct CandidateGrid {
    origin: [f64; 3],
    inverse_cell_m: f64,
    dims: [usize; 3],
    cell_m: f64,
    /// `starts[i] .. starts[i + 1]` is cell `i`'s list; empty means "ask the BVH".
    starts: Vec<u32>,
    /// Per candidate: its distance to the cell centre (f32, rounded down) and its leaf index,
    /// sorted by distance, so that a query can stop at the first candidate that the triangle
    /// inequality puts beyond the best found.
    candidates: Vec<(f32, u32)>,
}

impl CandidateGrid {
    /// Builds the grid for a mesh, or `None` when the mesh is too small to profit.
    pub(crate) fn build(bvh: &Bvh, mean_edge_m: f64, min: [f64; 3], max: [f64; 3]) -> Option<Self> {
        if bvh.triangles.len() < 256 || mean_edge_m.is_nan() || mean_edge_m <= 0.0 {
            return None;
        }
        let mut cell_m = mean_edge_m * CELL_PER_EDGE;
        let mut band_m = cell_m * BAND_CELLS;
        let mut dims;
        let mut origin;
        loop {
            origin = [
                min[0] - band_m - cell_m,
                min[1] - band_m - cell_m,
                min[2] - band_m - cell_m,
            ];
            dims = [0usize; 3];
            for axis in 0..3 {
                let extent = max[axis] + band_m + cell_m - origin[axis];
                dims[axis] = (extent / cell_m).ceil().max(1.0) as usize;
            }
            if dims[0] * dims[1] * dims[2] <= MAX_CELLS {
                break;
            }
            cell_m *= 1.25;
            band_m = cell_m * BAND_CELLS;
        }
        let cell_count = dims[0] * dims[1] * dims[2];
        let inverse_cell_m = 1.0 / cell_m;

        // Mark the cells within the band of some triangle's bounding box.
        let mut marked = vec![false; cell_count];
        let reach = band_m + cell_m;
        for t in &bvh.triangles {
            let corners = [t.a, add(t.a, t.ab), add(t.a, t.ac)];
            let mut lo = [0usize; 3];
            let mut hi = [0usize; 3];
            for axis in 0..3 {
                let low = corners
                    .iter()
                    .map(|c| c[axis])
                    .fold(f64::INFINITY, f64::min)
                    - reach;
                let high = corners
                    .iter()
                    .map(|c| c[axis])
                    .fold(f64::NEG_INFINITY, f64::max)
                    + reach;
                lo[axis] = (((low - origin[axis]) * inverse_cell_m).floor().max(0.0) as usize)
                    .min(dims[axis] - 1);
                hi[axis] = (((high - origin[axis]) * inverse_cell_m).floor().max(0.0) as usize)
                    .min(dims[axis] - 1);
            }
            for z in lo[2]..=hi[2] {
                for y in lo[1]..=hi[1] {
                    let row = (z * dims[1] + y) * dims[0];
                    marked[row + lo[0]..=row + hi[0]].fill(true);
                }
            }
        }

        let half_diagonal = 0.5 * cell_m * 3f64.sqrt();
        // Inflation for rounding: the cell a point is assigned to by `floor` may be off by a hair.
        let slack = 0.01 * cell_m + 1e-9;
        let mut starts = Vec::with_capacity(cell_count + 1);
        let mut candidates = Vec::new();
        let mut list = Vec::with_capacity(4 * MAX_CANDIDATES);
        let mut hint = u32::MAX;
        starts.push(0u32);
        for (index, &is_marked) in marked.iter().enumerate() {
            if is_marked {
                let x = index % dims[0];
                let y = (index / dims[0]) % dims[1];
                let z = index / (dims[0] * dims[1]);
                let centre = [
                    origin[0] + (x as f64 + 0.5) * cell_m,
                    origin[1] + (y as f64 + 0.5) * cell_m,
                    origin[2] + (z as f64 + 0.5) * cell_m,
                ];
                let nearest = bvh.nearest(centre, hint);
                hint = nearest.leaf_index;
                if nearest.closest.distance_sq.sqrt() <= band_m {
                    let triangle = &bvh.triangles[nearest.leaf_index as usize];
                    let mut upper = 0.0f64;
                    for corner in 0..8 {
                        let offset = |bit: usize| if corner & bit == 0 { -0.5 } else { 0.5 };
                        let p = [
                            centre[0] + offset(1) * cell_m,
                            centre[1] + offset(2) * cell_m,
                            centre[2] + offset(4) * cell_m,
                        ];
                        upper = upper.max(triangle.closest(p).distance_sq.sqrt());
                    }
                    let radius = (upper + half_diagonal + slack) * (1.0 + 1e-9) + 1e-9;
                    list.clear();
                    bvh.within(centre, radius, &mut list);
                    if list.len() <= MAX_CANDIDATES
                        && u32::try_from(candidates.len() + list.len()).is_ok()
                    {
                        let start = candidates.len();
                        for &leaf in &list {
                            let d = bvh.triangles[leaf as usize]
                                .closest(centre)
                                .distance_sq
                                .sqrt();
                            candidates.push((f32_down(d), leaf));
                        }
                        candidates[start..]
                            .sort_unstable_by(|x, y| x.0.total_cmp(&y.0).then(x.1.cmp(&y.1)));
                    }
                }
            }
            starts.push(candidates.len() as u32);
        }
        if candidates.is_empty() {
            return None;
        }
        candidates.shrink_to_fit();
        Some(CandidateGrid {
            origin,
            inverse_cell_m,
            cell_m,
            dims,
            starts,
            candidates,
        })
    }

    /// The nearest triangle to `p` when `p` lies in a covered cell, `None` elsewhere.
    ///
    /// Candidates are visited by increasing distance from the cell centre `c`; since
    /// `dist(p, t) >= dist(c, t) − |p − c|`, the loop stops at the first candidate whose bound
    /// exceeds the best distance by more than the rounding margin, and the result is the same
    /// lexicographic minimum as over the whole list.
    #[inline]
    pub(crate) fn nearest(&self, bvh: &Bvh, p: [f64; 3]) -> Option<Nearest> {
        let fx = (p[0] - self.origin[0]) * self.inverse_cell_m;
        let fy = (p[1] - self.origin[1]) * self.inverse_cell_m;
        let fz = (p[2] - self.origin[2]) * self.inverse_cell_m;
        // Only finite points reach here; negative and too-large coordinates are outside.
        if fx < 0.0 || fy < 0.0 || fz < 0.0 {
            return None;
        }
        let (x, y, z) = (fx as usize, fy as usize, fz as usize);
        if x >= self.dims[0] || y >= self.dims[1] || z >= self.dims[2] {
            return None;
        }
        let index = (z * self.dims[1] + y) * self.dims[0] + x;
        let list = &self.candidates[self.starts[index] as usize..self.starts[index + 1] as usize];
        if list.is_empty() {
            return None;
        }
        let centre = [
            self.origin[0] + (x as f64 + 0.5) * self.cell_m,
            self.origin[1] + (y as f64 + 0.5) * self.cell_m,
            self.origin[2] + (z as f64 + 0.5) * self.cell_m,
        ];
        let offset = [p[0] - centre[0], p[1] - centre[1], p[2] - centre[2]];
        let r = (offset[0] * offset[0] + offset[1] * offset[1] + offset[2] * offset[2]).sqrt();
        let margin = 1e-9 * (1.0 + self.cell_m);
        let mut best_index = u32::MAX;
        let mut best = Closest::NONE;
        let mut best_distance = f64::INFINITY;
        for &(distance_from_centre, leaf) in list {
            if f64::from(distance_from_centre) - r - margin > best_distance {
                break;
            }
            let candidate = bvh.triangles[leaf as usize].closest(p);
            if candidate.distance_sq < best.distance_sq
                || (candidate.distance_sq == best.distance_sq && leaf < best_index)
            {
                best = candidate;
                best_index = leaf;
                best_distance = best.distance_sq.sqrt();
            }
        }
        Some(Nearest {
            leaf_index: best_index,
            closest: best,
        })
    }
}

fn add(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [a[0] + b[0], a[1] + b[1], a[2] + b[2]]
}

/// Largest f32 not above `x`.
fn f32_down(x: f64) -> f32 {
    let f = x as f32;
    if f64::from(f) <= x {
        f
    } else if f > 0.0 {
        f32::from_bits(f.to_bits() - 1)
    } else if f == 0.0 {
        -f32::from_bits(1)
    } else {
        f32::from_bits(f.to_bits() + 1)
    }
}
