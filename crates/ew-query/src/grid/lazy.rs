//! Level 0 with its bricks built on demand ([`crate::Acceleration::LazySurfaceGrid`]).

use crate::bvh::{Bvh, Nearest};

use super::lattice::finest_lattice;
use super::prune::{Scratch, cell_candidates};
use super::query::search_list;
use super::{BRICK, BRICK_CELLS, Candidate, GridLevel, Lattice, MAX_CANDIDATES, slot};

/// Level 0 of the grid with its bricks built on demand ([`crate::Acceleration::LazySurfaceGrid`]):
/// the same lattice, band and lists as [`CandidateGrid`]'s level 0, bit for bit, but a brick's
/// 64 lists are built only when [`LazyGrid::prepare_around`] is asked for a box that touches it,
/// and a query in a brick not built yet (or beyond the band, or in a cell whose list would be
/// longer than [`MAX_CANDIDATES`]) is answered by the BVH. A query reads a brick with one atomic
/// load ([`std::sync::OnceLock::get`]): no lock, no allocation, and a brick, once built, never
/// changes. Building (which allocates) is for the caller's idle time or a helper thread.
#[derive(Clone, Debug)]
pub(crate) struct LazyGrid {
    pub(super) lattice: Lattice,
    pub(super) band_m: f64,
    inverse_cell_m: f64,
    brick_dims: [usize; 3],
    pub(super) bricks: Vec<std::sync::OnceLock<Box<LazyBrick>>>,
}

/// One built brick of a [`LazyGrid`]: the list of cell `i` (x fastest) is
/// `candidates[starts[i] .. starts[i + 1]]`.
#[derive(Clone, Debug)]
pub(super) struct LazyBrick {
    pub(super) starts: [u32; BRICK_CELLS + 1],
    pub(super) candidates: Box<[Candidate]>,
    /// Per cell: [`SIDE_INSIDE`] or [`SIDE_OUTSIDE`] when the whole (inflated) cell lies on one
    /// side of the surface, else [`SIDE_UNKNOWN`].
    pub(super) sides: [u8; BRICK_CELLS],
}

/// [`LazyBrick::sides`]: the cell meets the surface, or may.
const SIDE_UNKNOWN: u8 = 0;
/// [`LazyBrick::sides`]: every point of the cell is inside.
const SIDE_INSIDE: u8 = 1;
/// [`LazyBrick::sides`]: every point of the cell is outside.
const SIDE_OUTSIDE: u8 = 2;

/// Bricks built and candidates held by a [`LazyGrid`].
pub(crate) struct LazyCounts {
    pub(crate) bricks: usize,
    pub(crate) cells_with_lists: usize,
    pub(crate) candidates: usize,
}

impl LazyGrid {
    /// The empty grid for a mesh (no brick built), or `None` when the mesh is too small to
    /// profit, as for [`CandidateGrid::build`].
    pub(crate) fn new(bvh: &Bvh, mean_edge_m: f64, min: [f64; 3], max: [f64; 3]) -> Option<Self> {
        if bvh.triangles.len() < 256 || mean_edge_m.is_nan() || mean_edge_m <= 0.0 {
            return None;
        }
        let (lattice, band_m) = finest_lattice(mean_edge_m, min, max);
        let brick_dims = lattice.brick_dims();
        let count = brick_dims[0] * brick_dims[1] * brick_dims[2];
        Some(LazyGrid {
            lattice,
            band_m,
            inverse_cell_m: 1.0 / lattice.cell_m,
            brick_dims,
            bricks: (0..count).map(|_| std::sync::OnceLock::new()).collect(),
        })
    }

    /// Builds up to `max_bricks` bricks not built yet that meet the box `centre ± half_width_m`,
    /// the one holding `centre` first; returns how many it built. Safe to call from any thread
    /// while others query.
    pub(crate) fn prepare_around(
        &self,
        bvh: &Bvh,
        centre: [f64; 3],
        half_width_m: f64,
        max_bricks: usize,
    ) -> usize {
        let low = self.lattice.cell_of(centre.map(|c| c - half_width_m));
        let high = self.lattice.cell_of(centre.map(|c| c + half_width_m));
        let home = self.lattice.cell_of(centre).map(|c| c / BRICK);
        let index = |b: [usize; 3]| (b[2] * self.brick_dims[1] + b[1]) * self.brick_dims[0] + b[0];
        let mut scratch = Scratch::default();
        let mut built = 0;
        let mut build = |brick: usize| {
            if built >= max_bricks || self.bricks[brick].get().is_some() {
                return;
            }
            let lists = self.build_brick(bvh, brick, &mut scratch);
            // Another thread may have built it meanwhile: the same lists either way.
            if self.bricks[brick].set(Box::new(lists)).is_ok() {
                built += 1;
            }
        };
        build(index(home));
        for bz in low[2] / BRICK..=high[2] / BRICK {
            for by in low[1] / BRICK..=high[1] / BRICK {
                for bx in low[0] / BRICK..=high[0] / BRICK {
                    build(index([bx, by, bz]));
                }
            }
        }
        built
    }

    /// The lists of one brick, exactly as [`Level::build`] makes level 0's: a cell beyond the
    /// band or whose list would exceed [`MAX_CANDIDATES`] gets an empty one (the BVH answers).
    fn build_brick(&self, bvh: &Bvh, brick: usize, scratch: &mut Scratch) -> LazyBrick {
        let mut starts = [0u32; BRICK_CELLS + 1];
        let mut candidates = Vec::new();
        let mut sides = [SIDE_UNKNOWN; BRICK_CELLS];
        let mut hint = u32::MAX;
        // Every point of a cell (inflated as for its list) is within this of its centre.
        let reach = self.lattice.half_diagonal_m() * (1.0 + 1e-9) + 1e-12;
        for local in 0..BRICK_CELLS {
            let (cell, _) = self.lattice.brick_cell(brick, local);
            let centre = self.lattice.centre(cell);
            let (nearest, centre_distance) = cell_candidates(
                bvh,
                centre,
                self.lattice.cell_m,
                (f64::NEG_INFINITY, self.band_m),
                (hint, None),
                MAX_CANDIDATES,
                scratch,
            );
            hint = nearest;
            // No point of the cell is nearer to the surface than `centre_distance − reach`: when
            // that is positive the cell does not meet the surface, and being connected, it lies
            // on the side of its centre.
            if centre_distance > reach && nearest != u32::MAX {
                sides[local] = if side_is_inside(bvh, nearest, centre) {
                    SIDE_INSIDE
                } else {
                    SIDE_OUTSIDE
                };
            }
            candidates.extend_from_slice(&scratch.list);
            starts[local + 1] = candidates.len() as u32;
        }
        LazyBrick {
            starts,
            candidates: candidates.into_boxed_slice(),
            sides,
        }
    }

    /// The nearest triangle to `p` when `p` lies in a built cell with a list, `None` elsewhere.
    #[inline(always)]
    pub(crate) fn nearest(&self, bvh: &Bvh, p: [f64; 3], hint: u32) -> Option<Nearest> {
        let origin = self.lattice.origin;
        let fx = (p[0] - origin[0]) * self.inverse_cell_m;
        let fy = (p[1] - origin[1]) * self.inverse_cell_m;
        let fz = (p[2] - origin[2]) * self.inverse_cell_m;
        if fx < 0.0 || fy < 0.0 || fz < 0.0 {
            return None;
        }
        let (x, y, z) = (fx as usize, fy as usize, fz as usize);
        let dims = self.lattice.dims;
        if x >= dims[0] || y >= dims[1] || z >= dims[2] {
            return None;
        }
        let (brick, local) = slot(self.brick_dims, [x, y, z]);
        let lists = self.bricks[brick].get()?;
        let list =
            &lists.candidates[lists.starts[local] as usize..lists.starts[local + 1] as usize];
        if list.is_empty() {
            return None;
        }
        let cell_m = self.lattice.cell_m;
        let centre = [
            origin[0] + (x as f64 + 0.5) * cell_m,
            origin[1] + (y as f64 + 0.5) * cell_m,
            origin[2] + (z as f64 + 0.5) * cell_m,
        ];
        Some(search_list(bvh, list, centre, cell_m, p, hint))
    }

    /// Whether `p` is inside, when `p` lies in a built cell that lies wholly on one side of the
    /// surface; `None` elsewhere (ask the full query).
    #[inline(always)]
    pub(crate) fn side(&self, p: [f64; 3]) -> Option<bool> {
        let origin = self.lattice.origin;
        let fx = (p[0] - origin[0]) * self.inverse_cell_m;
        let fy = (p[1] - origin[1]) * self.inverse_cell_m;
        let fz = (p[2] - origin[2]) * self.inverse_cell_m;
        if fx < 0.0 || fy < 0.0 || fz < 0.0 {
            return None;
        }
        let (x, y, z) = (fx as usize, fy as usize, fz as usize);
        let dims = self.lattice.dims;
        if x >= dims[0] || y >= dims[1] || z >= dims[2] {
            return None;
        }
        let (brick, local) = slot(self.brick_dims, [x, y, z]);
        match self.bricks[brick].get()?.sides[local] {
            SIDE_INSIDE => Some(true),
            SIDE_OUTSIDE => Some(false),
            _ => None,
        }
    }

    /// Bricks built so far, their cells with lists and their candidates.
    pub(crate) fn counts(&self) -> LazyCounts {
        let mut counts = LazyCounts {
            bricks: 0,
            cells_with_lists: 0,
            candidates: 0,
        };
        for lists in self.bricks.iter().filter_map(std::sync::OnceLock::get) {
            counts.bricks += 1;
            counts.candidates += lists.candidates.len();
            counts.cells_with_lists += lists.starts.windows(2).filter(|w| w[1] > w[0]).count();
        }
        counts
    }

    /// The level as [`crate::ErgonomicWorkspace::grid_levels`] reports it.
    pub(crate) fn level(&self) -> GridLevel {
        let counts = self.counts();
        GridLevel {
            cell_m: self.lattice.cell_m,
            band_outer_m: self.band_m,
            cells_with_lists: counts.cells_with_lists,
            candidates: counts.candidates,
            list_bytes: counts.candidates * size_of::<Candidate>(),
            refinement: 0,
        }
    }

    /// Bytes held on the heap.
    pub(crate) fn heap_bytes(&self) -> usize {
        let counts = self.counts();
        self.bricks.capacity() * size_of::<std::sync::OnceLock<Box<LazyBrick>>>()
            + counts.bricks * size_of::<LazyBrick>()
            + counts.candidates * size_of::<Candidate>()
    }
}

/// The inside test of a query at `p` whose nearest triangle is `leaf`: the sign of `(p − c) · n`
/// with `c` the closest point and `n` the pseudo-normal of its feature.
pub(super) fn side_is_inside(bvh: &Bvh, leaf: u32, p: [f64; 3]) -> bool {
    let triangle = &bvh.triangles[leaf as usize];
    let closest = triangle.closest(p);
    let c = triangle.point(closest.v, closest.w);
    let n = triangle.normal(closest.feature);
    (p[0] - c[0]) * n[0] + (p[1] - c[1]) * n[1] + (p[2] - c[2]) * n[2] <= 0.0
}
