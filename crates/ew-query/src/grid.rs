//! Grids of exact candidate lists around the surface. Level 0 covers the band where the haptic
//! loop spends its time, with cells of half the mean edge; each further level doubles the cell
//! edge and covers the next band outwards, twice as thick, up to [`FAR_MARGIN_M`] beyond the
//! bounding box. A query takes the finest level that has a list for its cell and tests only
//! that list's few triangles; beyond the far margin it falls back to the BVH.
//!
//! The band of a level is a multiple of its cell edge, so a cell is small against its distance
//! from the surface at every level, and lists stay short: about 7 candidates at level 0, 15 to
//! 40 farther out on the default EW ([`crate::ErgonomicWorkspace::grid_levels`]). Where they
//! would not (more than [`MAX_CANDIDATES`], near the centre of a concave hollow, where many
//! triangles are about equally near), the cell is split into eight, up to [`MAX_REFINEMENTS`]
//! times: the refinement levels, which come after the others so that only the points of such
//! cells look at them. A child's list is drawn from its parent's long list, which holds every
//! triangle that can be nearest anywhere in the parent.
//!
//! # Why the lists are exact
//!
//! A cell's list is built in two steps ([`cell_candidates`]): a superset by the triangle
//! inequality, then the removal of triangles that another one beats everywhere in the cell.
//! Every triangle that is nearest (or tied for nearest) to some point of the cell survives both,
//! so the lexicographic minimum of (squared distance, leaf index) over the list equals the one
//! over all triangles: the same answer as the BVH and as brute force, bit for bit. This holds
//! for every point of the cell, whatever its distance from the surface, so which level answers
//! changes only the time a query takes.
//!
//! # Layout
//!
//! Cells are grouped in bricks of 4 × 4 × 4. A brick with no covered cell costs one `u32`; the
//! lists of a covered brick's 64 cells are stored together, so that a path through neighbouring
//! cells reads neighbouring memory. A refinement level's lattice spans only the box of the cells
//! it splits.
//!
//! A query reads a candidate's 256-byte triangle record only when the candidate's 36-byte f32
//! copy ([`crate::bvh::Bvh::sketch_limit_sq`]) cannot rule it out.

use crate::bvh::{Bvh, Closest, Nearest, Triangle, f32_down};

/// Cells per mean edge length: the cell edge is half the mean triangle edge.
const CELL_PER_EDGE: f64 = 0.5;
/// The band is this many cell edges on each side of the surface.
const BAND_CELLS: f64 = 8.0;
/// Cells with more candidates than this are split (refinement levels); lists of up to 256 made
/// the grid answer fewer points at a higher p99 on uniform points (docs/BENCHMARKS.md).
const MAX_CANDIDATES: usize = 128;
/// At the last refinement ([`MAX_REFINEMENTS`]) lists may be this long: scanning one costs a
/// few microseconds, where the BVH takes tens from such points (nearly every triangle about as
/// near as the nearest).
const MAX_CANDIDATES_LAST: usize = 4096;
/// Upper limit on the number of cells of one level, covered or not.
const MAX_CELLS: usize = 4_000_000;
/// The coarser levels cover the bounding box enlarged by this much on every side: farther out a
/// query goes to the BVH.
const FAR_MARGIN_M: f64 = 0.1;
/// A long-list cell is split at most this many times, into cells at least `2^-k` times its edge.
const MAX_REFINEMENTS: u32 = 5;
/// At most this many levels.
const MAX_LEVELS: usize = 8;
/// At most this many candidates in all levels together (12 bytes each: 480 MB). A level that
/// would take the total beyond it is left out, its build stopped as soon as it does; the
/// default EW needs 8.8 M.
const MAX_GRID_CANDIDATES: usize = 40_000_000;
/// Cells per brick edge, and per brick.
const BRICK: usize = 4;
const BRICK_CELLS: usize = BRICK * BRICK * BRICK;
/// [`Level::bricks`] entry of a brick without lists.
const NO_BRICK: u32 = u32::MAX;

/// The grid: its levels, finest first. Level 0 covers the band around the surface with cells of
/// half the mean edge; each further level doubles the cell edge and covers the next band
/// outwards (twice as thick), up to [`FAR_MARGIN_M`] beyond the bounding box.
///
/// A level's list is exact for every point of its cell, whatever its distance, so any level
/// that has a list for `p` gives the exact answer; the finest one has the shortest.
#[derive(Clone, Debug)]
pub(crate) struct CandidateGrid {
    /// The levels over bands, finest first, then the refinement levels (reached only through
    /// the redirects of the cells they split).
    levels: Vec<Level>,
    /// How many of `levels` are over bands.
    bands: usize,
}

/// One level of the grid, as reported by [`ErgonomicWorkspace::grid_levels`] (a diagnostic for
/// sizing and for the benchmarks).
///
/// [`ErgonomicWorkspace::grid_levels`]: crate::ErgonomicWorkspace::grid_levels
#[derive(Clone, Copy, Debug, PartialEq)]
#[non_exhaustive]
pub struct GridLevel {
    /// Cell edge.
    pub cell_m: f64,
    /// The level's lists were built for the cells with a point at most this far from the
    /// surface (and, except at level 0, farther than the previous level's).
    pub band_outer_m: f64,
    /// Cells that have a candidate list.
    pub cells_with_lists: usize,
    /// Candidates over all lists.
    pub candidates: usize,
    /// Bytes those candidates take (12 each).
    pub list_bytes: usize,
    /// 0 for a level that covers a band; `k` for a level that splits the cells of a coarser
    /// level whose lists would have been too long (near the centre of a concave hollow) into
    /// cells `2^k` times smaller. These come last.
    pub refinement: u32,
}

/// Per cell of a lattice being built, a list known to hold every triangle that can be nearest in
/// it (the parent's long list, for a refinement), or `None` to search the BVH for one.
type Superset<'s> = dyn Fn([usize; 3]) -> Option<&'s [u32]> + Sync + 's;

/// What [`Level::build`] returns.
struct Built {
    /// The level, `None` when no cell has a list or the budget was exceeded.
    level: Option<Level>,
    /// Per cell, the distance from its centre to the surface where it was computed, else NaN.
    exact: Vec<f64>,
    /// The cells left without a list because it would have been too long, each with that
    /// list's triangles.
    overflowed: Vec<([usize; 3], Vec<u32>)>,
}

impl Built {
    fn candidates(&self) -> usize {
        self.level
            .as_ref()
            .map_or(0, |level| level.candidates.len())
    }
}

/// One level: per brick, compressed rows of candidates per cell.
#[derive(Clone, Debug)]
struct Level {
    /// The outer radius of the band its lists were built for.
    outer_m: f64,
    /// 0, or `k` for a level whose lists are those of the long-list cells of a coarser level,
    /// its cells `2^k` times smaller.
    refinement: u32,
    origin: [f64; 3],
    inverse_cell_m: f64,
    cell_m: f64,
    /// Cells per axis (a multiple of [`BRICK`]).
    dims: [usize; 3],
    /// Bricks per axis.
    brick_dims: [usize; 3],
    /// Per brick (x fastest): its number `k` among the bricks with lists, or [`NO_BRICK`].
    bricks: Vec<u32>,
    /// The list of cell `i` (x fastest within the brick) of brick `k` is
    /// `candidates[starts[64 k + i] .. starts[64 k + i + 1]]`; an empty list means "ask the
    /// next level". A brick's lists are contiguous.
    starts: Vec<u32>,
    candidates: Vec<Candidate>,
}

/// One triangle of a cell's list.
///
/// `distance_m` (to the cell centre `c`, rounded down) lets a query stop at the first
/// candidate that the triangle inequality puts beyond the best found:
/// `dist(p, t) >= distance_m − |p − c|`. `direction` (the unit vector from the triangle's
/// closest point `q` to `c`) gives a tighter bound for skipping one candidate: the triangle lies
/// in the half-space `(x − q) · g <= 0`, so `dist(p, t) >= distance_m + (p − c) · g`. The
/// direction is stored in 8-bit fixed point (`direction / 127`, each component within `0.5 / 127`
/// of the exact one, so `|ĝ − g| <= 0.0069`), and the query widens the bound by
/// `0.007 |p − c|` for it: 12 bytes per candidate instead of 20.
#[derive(Clone, Copy, Debug)]
struct Candidate {
    distance_m: f32,
    leaf: u32,
    direction: [i8; 3],
}

/// A list query keeps the bounds of this many first candidates on the stack, and computes those of
/// longer lists' other candidates again. 32 hold a typical list (7.0 candidates at level 0 on the
/// default EW, 15 to 40 farther out); keeping 128 made every query clear a 1 KB array (a `memset`
/// call, 4.6 % of a profile of trajectory queries), which cost more than the second computation
/// it saved (docs/BENCHMARKS.md).
const BOUNDS_KEPT: usize = 32;

/// Scale of [`Candidate::direction`].
const DIRECTION_SCALE: f64 = 127.0;
/// Bound on `|ĝ − g|` for the rounded direction (`sqrt(3) · 0.5 / 127 = 0.00682`).
const DIRECTION_ERROR: f64 = 0.007;

/// The lattice of one level: where it starts, its cell edge and its cells per axis.
#[derive(Clone, Copy, Debug)]
struct Lattice {
    origin: [f64; 3],
    cell_m: f64,
    /// Cells per axis, each a multiple of [`BRICK`].
    dims: [usize; 3],
}

impl Lattice {
    /// The lattice of cells of edge `cell_m` over the box `min − margin_m ..= max + margin_m`.
    fn around(min: [f64; 3], max: [f64; 3], margin_m: f64, cell_m: f64) -> Lattice {
        let origin = min.map(|x| x - margin_m);
        let dims = std::array::from_fn(|axis| {
            let extent = max[axis] + margin_m - origin[axis];
            ((extent / cell_m).ceil().max(1.0) as usize).div_ceil(BRICK) * BRICK
        });
        Lattice {
            origin,
            cell_m,
            dims,
        }
    }

    fn cell_count(&self) -> usize {
        self.dims[0] * self.dims[1] * self.dims[2]
    }

    fn brick_dims(&self) -> [usize; 3] {
        self.dims.map(|d| d / BRICK)
    }

    fn centre(&self, cell: [usize; 3]) -> [f64; 3] {
        std::array::from_fn(|axis| self.origin[axis] + (cell[axis] as f64 + 0.5) * self.cell_m)
    }

    /// The cell (clamped to the lattice) holding `p`.
    fn cell_of(&self, p: [f64; 3]) -> [usize; 3] {
        std::array::from_fn(|axis| {
            (((p[axis] - self.origin[axis]) / self.cell_m)
                .floor()
                .max(0.0) as usize)
                .min(self.dims[axis] - 1)
        })
    }

    fn index(&self, cell: [usize; 3]) -> usize {
        (cell[2] * self.dims[1] + cell[1]) * self.dims[0] + cell[0]
    }

    /// The cell and its row-major index of cell `local` of brick `brick`.
    fn brick_cell(&self, brick: usize, local: usize) -> ([usize; 3], usize) {
        let brick_dims = self.brick_dims();
        let (bx, by, bz) = (
            brick % brick_dims[0],
            (brick / brick_dims[0]) % brick_dims[1],
            brick / (brick_dims[0] * brick_dims[1]),
        );
        let (lx, ly, lz) = (
            local % BRICK,
            (local / BRICK) % BRICK,
            local / (BRICK * BRICK),
        );
        let cell = [bx * BRICK + lx, by * BRICK + ly, bz * BRICK + lz];
        (cell, self.index(cell))
    }

    /// Half the diagonal of a cell, inflated as [`cell_candidates`] inflates the cell.
    fn half_diagonal_m(&self) -> f64 {
        0.5 * self.cell_m * CELL_INFLATION * 3f64.sqrt()
    }
}

/// [`cell_candidates`] builds a cell's list for the cell enlarged by this factor, so that a point
/// assigned to it by rounded arithmetic is inside.
const CELL_INFLATION: f64 = 1.01;

impl CandidateGrid {
    /// Builds the grid for a mesh, or `None` when the mesh is too small to profit.
    pub(crate) fn build(bvh: &Bvh, mean_edge_m: f64, min: [f64; 3], max: [f64; 3]) -> Option<Self> {
        Self::build_within(bvh, mean_edge_m, min, max, MAX_GRID_CANDIDATES)
    }

    /// As [`CandidateGrid::build`], with at most `budget` candidates in all levels together:
    /// level 0 first, then the coarser levels from the coarsest, each left out when it would
    /// exceed what is left.
    fn build_within(
        bvh: &Bvh,
        mean_edge_m: f64,
        min: [f64; 3],
        max: [f64; 3],
        budget: usize,
    ) -> Option<Self> {
        if bvh.triangles.len() < 256 || mean_edge_m.is_nan() || mean_edge_m <= 0.0 {
            return None;
        }
        let (lattice, band_m) = finest_lattice(mean_edge_m, min, max);
        let cell_m = lattice.cell_m;
        let marked = near_triangles(bvh, &lattice, BAND_CELLS * cell_m + cell_m);
        // A level over a band: supersets from the BVH, lists of up to MAX_CANDIDATES.
        let band_level = |lattice, window, marked: &[bool], budget| {
            Level::build(
                bvh,
                lattice,
                window,
                marked,
                (&|_| None, MAX_CANDIDATES),
                budget,
            )
        };
        let finest = band_level(lattice, (f64::NEG_INFINITY, band_m), &marked, budget);
        let mut left = budget - finest.candidates();
        // Per level built: its lattice, band and the cells whose lists were too long.
        let mut long_lists = vec![(lattice, (f64::NEG_INFINITY, band_m), finest.overflowed)];
        let finest = finest.level;

        // The levels beyond: cell `2^l` times level 0's, band out to `BAND_CELLS` such cells,
        // until the band reaches every point of the far region (the surface lies in the
        // bounding box, so no point of the region is farther from it than the region's
        // diagonal). Levels with too many cells are left out.
        let diagonal_m = (0..3)
            .map(|axis| (max[axis] - min[axis] + 2.0 * FAR_MARGIN_M).powi(2))
            .sum::<f64>()
            .sqrt();
        let mut far = Vec::new();
        let mut level_cell_m = cell_m;
        for _ in 1..MAX_LEVELS {
            if BAND_CELLS * level_cell_m >= diagonal_m {
                break;
            }
            level_cell_m *= 2.0;
            let lattice = Lattice::around(min, max, FAR_MARGIN_M, level_cell_m);
            if lattice.cell_count() <= MAX_CELLS {
                far.push(lattice);
            }
        }
        // Coarsest first: the distances at a level's cell centres bound those at the next
        // finer level's (the distance is 1-Lipschitz), which marks the cells that can hold a
        // point of that level's band without a query at every cell.
        let mut levels = Vec::new();
        let mut coarser: Option<(Lattice, Vec<(f64, f64)>)> = None;
        for (i, &lattice) in far.iter().enumerate().rev() {
            let inner_m = if i == 0 {
                band_m
            } else {
                BAND_CELLS * far[i - 1].cell_m
            };
            let outer_m = BAND_CELLS * lattice.cell_m;
            // Per cell: bounds on the distance from its centre to the surface.
            let estimate: Vec<(f64, f64)> = match &coarser {
                None => vec![(0.0, f64::INFINITY); lattice.cell_count()],
                Some((parent, bounds)) => (0..lattice.cell_count())
                    .map(|index| {
                        let cell = [
                            index % lattice.dims[0],
                            (index / lattice.dims[0]) % lattice.dims[1],
                            index / (lattice.dims[0] * lattice.dims[1]),
                        ];
                        let centre = lattice.centre(cell);
                        let parent_cell = parent.cell_of(centre);
                        let (low, high) = bounds[parent.index(parent_cell)];
                        let step = distance(centre, parent.centre(parent_cell));
                        ((low - step).max(0.0), high + step)
                    })
                    .collect(),
            };
            let reach = lattice.half_diagonal_m();
            let marked: Vec<bool> = estimate
                .iter()
                .map(|&(low, high)| low - reach <= outer_m && high + reach > inner_m)
                .collect();
            let built = band_level(lattice, (inner_m, outer_m), &marked, left);
            left -= built.candidates();
            long_lists.push((lattice, (inner_m, outer_m), built.overflowed));
            let bounds = estimate
                .into_iter()
                .zip(built.exact)
                .map(|(bound, exact)| {
                    if exact.is_nan() {
                        bound
                    } else {
                        (exact, exact)
                    }
                })
                .collect();
            coarser = Some((lattice, bounds));
            levels.extend(built.level);
        }
        levels.extend(finest);
        levels.reverse();
        let bands = levels.len();
        // The cells whose list would be too long (near the centre of a concave hollow, where
        // many triangles are about equally near) get lists on lattices of half the cell, then a
        // quarter, ..., for the same band. They come after the levels over bands, and such a
        // cell's list becomes a redirect to them, so that only the points of such cells look at
        // them.
        for (mut parent, window, mut cells) in long_lists {
            let Some(mut parent_index) = levels
                .iter()
                .position(|level| level.refinement == 0 && level.cell_m == parent.cell_m)
            else {
                continue;
            };
            for refinement in 1..=MAX_REFINEMENTS {
                if cells.is_empty() {
                    break;
                }
                // The lattice of half the cell over the box of the long-list cells.
                let low: [usize; 3] =
                    std::array::from_fn(|axis| cells.iter().map(|c| c.0[axis]).min().unwrap_or(0));
                let high: [usize; 3] =
                    std::array::from_fn(|axis| cells.iter().map(|c| c.0[axis]).max().unwrap_or(0));
                let child = Lattice {
                    origin: std::array::from_fn(|axis| {
                        parent.origin[axis] + low[axis] as f64 * parent.cell_m
                    }),
                    cell_m: 0.5 * parent.cell_m,
                    dims: std::array::from_fn(|axis| {
                        (2 * (high[axis] - low[axis] + 1)).div_ceil(BRICK) * BRICK
                    }),
                };
                if child.cell_count() > MAX_CELLS {
                    break;
                }
                let mut marked = vec![false; child.cell_count()];
                for (cell, _) in &cells {
                    for sub in 0..8 {
                        let bit = |axis: usize| (sub >> axis) & 1;
                        marked[child.index(std::array::from_fn(|axis| {
                            2 * (cell[axis] - low[axis]) + bit(axis)
                        }))] = true;
                    }
                }
                // A child cell's list is part of its parent's (every point of the child lies in
                // the parent), so the parent's long list replaces the search for a superset.
                let split: Vec<[usize; 3]> = cells.iter().map(|(cell, _)| *cell).collect();
                let parents: std::collections::HashMap<[usize; 3], Vec<u32>> =
                    cells.into_iter().collect();
                let superset = |cell: [usize; 3]| {
                    let parent_cell = std::array::from_fn(|axis| cell[axis] / 2 + low[axis]);
                    parents.get(&parent_cell).map(Vec::as_slice)
                };
                let longest = if refinement == MAX_REFINEMENTS {
                    MAX_CANDIDATES_LAST
                } else {
                    MAX_CANDIDATES
                };
                let built = Level::build(bvh, child, window, &marked, (&superset, longest), left);
                left -= built.candidates();
                let Some(mut level) = built.level else {
                    break;
                };
                level.refinement = refinement;
                let index = levels.len();
                levels[parent_index].redirect(&split, index);
                parent_index = index;
                levels.push(level);
                (parent, cells) = (child, built.overflowed);
            }
        }
        if levels.is_empty() {
            return None;
        }
        Some(CandidateGrid { levels, bands })
    }

    /// Bytes held on the heap.
    pub(crate) fn heap_bytes(&self) -> usize {
        self.levels.capacity() * size_of::<Level>()
            + self.levels.iter().map(Level::heap_bytes).sum::<usize>()
    }

    /// Per level, finest first: its cell edge, outer band radius, cells with a list, and
    /// candidates in all.
    pub(crate) fn levels(&self) -> impl Iterator<Item = GridLevel> + '_ {
        self.levels.iter().map(|level| GridLevel {
            cell_m: level.cell_m,
            band_outer_m: level.outer_m,
            refinement: level.refinement,
            cells_with_lists: level.lists().count(),
            candidates: level.lists().map(<[Candidate]>::len).sum(),
            list_bytes: level.candidates.len() * size_of::<Candidate>(),
        })
    }

    /// The nearest triangle to `p` when `p` lies in a cell with a list at some level, `None`
    /// elsewhere. `hint`, a leaf index (or `u32::MAX` for none), is tried first; the answer does
    /// not depend on it.
    #[inline(always)]
    pub(crate) fn nearest(&self, bvh: &Bvh, p: [f64; 3], hint: u32) -> Option<Nearest> {
        self.find(bvh, p, hint).map(|(_, nearest)| nearest)
    }

    /// The index of the level that [`CandidateGrid::nearest`] takes its answer from.
    pub(crate) fn answering_level(&self, bvh: &Bvh, p: [f64; 3]) -> Option<usize> {
        self.find(bvh, p, u32::MAX).map(|(level, _)| level)
    }

    /// The levels over bands, finest first; a redirect leads to the refinement level of the
    /// point's cell (and from there maybe to a finer one), and a refinement level without a
    /// list there hands the point on to the next level over a band.
    #[inline(always)]
    fn find(&self, bvh: &Bvh, p: [f64; 3], hint: u32) -> Option<(usize, Nearest)> {
        for band in 0..self.bands {
            let mut at = band;
            while let Some(lookup) = self.levels[at].nearest(bvh, p, hint) {
                match lookup {
                    Lookup::Found(nearest) => return Some((at, nearest)),
                    // Refinement levels come after their parents; the check keeps even a
                    // corrupt grid from looping.
                    Lookup::Refined(finer) if finer > at && finer < self.levels.len() => {
                        at = finer;
                    }
                    Lookup::Refined(_) => break,
                }
            }
        }
        None
    }
}

/// Level 0's lattice over the band, and the band's outer radius. Its cell (half the mean edge)
/// grows when the band would need more than [`MAX_CELLS`] cells. Level 0 keeps the cells whose
/// centre lies within the band, so it answers every point within `band_m − h` (h the half
/// diagonal) and the next level takes over from there.
fn finest_lattice(mean_edge_m: f64, min: [f64; 3], max: [f64; 3]) -> (Lattice, f64) {
    let mut cell_m = mean_edge_m * CELL_PER_EDGE;
    let mut lattice;
    loop {
        lattice = Lattice::around(min, max, (BAND_CELLS + 1.0) * cell_m, cell_m);
        if lattice.cell_count() <= MAX_CELLS {
            break;
        }
        cell_m *= 1.25;
    }
    let band_m = BAND_CELLS * cell_m - lattice.half_diagonal_m();
    (lattice, band_m)
}

/// The cells of `lattice` within `reach_m` of some triangle's bounding box.
fn near_triangles(bvh: &Bvh, lattice: &Lattice, reach_m: f64) -> Vec<bool> {
    let mut marked = vec![false; lattice.cell_count()];
    for t in &bvh.triangles {
        let corners = [t.a, add(t.a, t.ab), add(t.a, t.ac)];
        let low: [f64; 3] = std::array::from_fn(|axis| {
            corners
                .iter()
                .map(|c| c[axis])
                .fold(f64::INFINITY, f64::min)
                - reach_m
        });
        let high: [f64; 3] = std::array::from_fn(|axis| {
            corners
                .iter()
                .map(|c| c[axis])
                .fold(f64::NEG_INFINITY, f64::max)
                + reach_m
        });
        let (lo, hi) = (lattice.cell_of(low), lattice.cell_of(high));
        for z in lo[2]..=hi[2] {
            for y in lo[1]..=hi[1] {
                let row = lattice.index([0, y, z]);
                marked[row + lo[0]..=row + hi[0]].fill(true);
            }
        }
    }
    marked
}

impl Level {
    /// Builds the lists of the `marked` cells of `lattice` for the band `inner_m < d <=
    /// outer_m` (see [`cell_candidates`]); also returns, per cell, the distance from its centre
    /// to the surface where it was computed (NaN elsewhere). `None` when no cell has a list, and
    /// when the lists would hold more than `budget` candidates (the build stops then, so that
    /// it never holds much more than that).
    fn build<'s>(
        bvh: &Bvh,
        lattice: Lattice,
        (inner_m, outer_m): (f64, f64),
        marked: &[bool],
        (superset, longest): (&Superset<'s>, usize),
        budget: usize,
    ) -> Built {
        let produced = std::sync::atomic::AtomicUsize::new(0);
        let over_budget = || produced.load(std::sync::atomic::Ordering::Relaxed) > budget;
        let brick_dims = lattice.brick_dims();
        let brick_count = brick_dims[0] * brick_dims[1] * brick_dims[2];
        let covered: Vec<usize> = (0..brick_count)
            .filter(|&brick| {
                (0..BRICK_CELLS).any(|local| marked[lattice.brick_cell(brick, local).1])
            })
            .collect();
        // Each brick independently, on scoped worker threads that take bricks in chunks.
        let build_brick = |scratch: &mut Scratch, brick: usize| {
            let mut lengths = [0u32; BRICK_CELLS];
            let mut distances = [f64::NAN; BRICK_CELLS];
            let mut long = Vec::new();
            let mut brick_candidates = Vec::new();
            let mut hint = u32::MAX;
            for local in 0..BRICK_CELLS {
                let (cell, index) = lattice.brick_cell(brick, local);
                if !marked[index] || over_budget() {
                    continue;
                }
                let window = (inner_m, outer_m);
                let (nearest, d) = cell_candidates(
                    bvh,
                    lattice.centre(cell),
                    lattice.cell_m,
                    window,
                    (hint, superset(cell)),
                    longest,
                    scratch,
                );
                hint = nearest;
                distances[local] = d;
                if !scratch.long_list.is_empty() {
                    long.push((cell, std::mem::take(&mut scratch.long_list)));
                }
                lengths[local] = scratch.list.len() as u32;
                brick_candidates.extend_from_slice(&scratch.list);
                produced.fetch_add(scratch.list.len(), std::sync::atomic::Ordering::Relaxed);
            }
            (brick, lengths, distances, long, brick_candidates)
        };
        let mut built = in_parallel(covered.len(), |i, scratch: &mut Scratch| {
            build_brick(scratch, covered[i])
        });
        if over_budget() {
            return Built {
                level: None,
                exact: vec![f64::NAN; lattice.cell_count()],
                overflowed: Vec::new(),
            };
        }
        built.sort_unstable_by_key(|(brick, _, _, _, _)| *brick);
        let mut exact = vec![f64::NAN; lattice.cell_count()];
        let mut overflowed = Vec::new();
        let mut bricks = vec![NO_BRICK; brick_count];
        let mut starts = vec![0u32];
        let mut candidates = Vec::new();
        for (brick, lengths, distances, long, brick_candidates) in built {
            for (local, d) in distances.into_iter().enumerate() {
                exact[lattice.brick_cell(brick, local).1] = d;
            }
            overflowed.extend(long);
            let fits = u32::try_from(candidates.len() + brick_candidates.len()).is_ok()
                && u32::try_from(starts.len() + BRICK_CELLS).is_ok();
            if brick_candidates.is_empty() || !fits {
                continue;
            }
            bricks[brick] = ((starts.len() - 1) / BRICK_CELLS) as u32;
            let mut end = candidates.len() as u32;
            for length in lengths {
                end += length;
                starts.push(end);
            }
            candidates.extend_from_slice(&brick_candidates);
        }
        if candidates.is_empty() {
            return Built {
                level: None,
                exact,
                overflowed,
            };
        }
        starts.shrink_to_fit();
        candidates.shrink_to_fit();
        let level = Level {
            outer_m,
            refinement: 0,
            origin: lattice.origin,
            inverse_cell_m: 1.0 / lattice.cell_m,
            cell_m: lattice.cell_m,
            dims: lattice.dims,
            brick_dims,
            bricks,
            starts,
            candidates,
        };
        Built {
            level: Some(level),
            exact,
            overflowed,
        }
    }

    /// Bytes held on the heap.
    pub(crate) fn heap_bytes(&self) -> usize {
        self.bricks.capacity() * size_of::<u32>()
            + self.starts.capacity() * size_of::<u32>()
            + self.candidates.capacity() * size_of::<Candidate>()
    }

    /// The nearest triangle to `p` when `p` lies in a cell of this level with a list, the level
    /// to ask when the cell was split, `None` elsewhere.
    ///
    /// Each candidate's lower bound is its half-space bound (see [`Candidate`]) less the rounding
    /// margins. The candidate with the lowest bound is
    /// evaluated first; the others are then visited by increasing distance from the cell centre
    /// `c`, skipped when their bound exceeds the best distance, and the loop stops at the first
    /// whose triangle-inequality bound `dist(c, t) − |p − c|` does. Every skipped triangle is
    /// provably farther, so the result is the same lexicographic minimum as over the whole list.
    #[inline(always)]
    fn nearest(&self, bvh: &Bvh, p: [f64; 3], hint: u32) -> Option<Lookup> {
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
        let (brick, local) = self.slot([x, y, z]);
        let k = self.bricks[brick];
        if k == NO_BRICK {
            return None;
        }
        let cell = k as usize * BRICK_CELLS + local;
        let list = &self.candidates[self.starts[cell] as usize..self.starts[cell + 1] as usize];
        // An empty list (no point of the cell in this level's band, or too many candidates):
        // the next level or the BVH answers.
        let first_leaf = list.first()?.leaf;
        if first_leaf >= REDIRECT {
            return Some(Lookup::Refined((u32::MAX - first_leaf) as usize));
        }
        let centre = [
            self.origin[0] + (x as f64 + 0.5) * self.cell_m,
            self.origin[1] + (y as f64 + 0.5) * self.cell_m,
            self.origin[2] + (z as f64 + 0.5) * self.cell_m,
        ];
        Some(Lookup::Found(search_list(
            bvh,
            list,
            centre,
            self.cell_m,
            p,
            hint,
        )))
    }

    /// The brick of a cell (x fastest) and the cell's place in it (x fastest).
    #[inline(always)]
    fn slot(&self, [x, y, z]: [usize; 3]) -> (usize, usize) {
        slot(self.brick_dims, [x, y, z])
    }

    /// The non-empty candidate lists, redirects left out.
    fn lists(&self) -> impl Iterator<Item = &[Candidate]> + '_ {
        self.starts
            .windows(2)
            .map(|w| &self.candidates[w[0] as usize..w[1] as usize])
            .filter(|list| list.first().is_some_and(|c| c.leaf < REDIRECT))
    }

    /// Replaces the (empty) lists of `cells` with a redirect to level `target`: a one-entry
    /// list whose leaf is `u32::MAX − target`.
    fn redirect(&mut self, cells: &[[usize; 3]], target: usize) {
        let mut redirected = vec![0u64; self.bricks.len()];
        for &cell in cells {
            let (brick, local) = self.slot(cell);
            redirected[brick] |= 1 << local;
        }
        let marker = Candidate {
            distance_m: 0.0,
            leaf: u32::MAX - target as u32,
            direction: [0; 3],
        };
        let mut starts = vec![0u32];
        let mut candidates = Vec::with_capacity(self.candidates.len() + cells.len());
        let mut bricks = vec![NO_BRICK; self.bricks.len()];
        for brick in 0..self.bricks.len() {
            let k = self.bricks[brick];
            if k == NO_BRICK && redirected[brick] == 0 {
                continue;
            }
            bricks[brick] = ((starts.len() - 1) / BRICK_CELLS) as u32;
            for local in 0..BRICK_CELLS {
                if redirected[brick] & (1 << local) != 0 {
                    candidates.push(marker);
                } else if k != NO_BRICK {
                    let cell = k as usize * BRICK_CELLS + local;
                    let list = self.starts[cell] as usize..self.starts[cell + 1] as usize;
                    candidates.extend_from_slice(&self.candidates[list]);
                }
                starts.push(candidates.len() as u32);
            }
        }
        self.bricks = bricks;
        self.starts = starts;
        self.candidates = candidates;
    }
}

/// The nearest triangle to `p` from the candidate list of its cell (centre `centre`, edge
/// `cell_m`), which holds every triangle that is nearest (or tied) somewhere in the cell.
///
/// Each candidate's lower bound is its half-space bound (see [`Candidate`]) less the rounding
/// margins. The candidate with the lowest bound is evaluated first; the others are then visited
/// by increasing distance from the cell centre `c`, skipped when their bound exceeds the best
/// distance, and the loop stops at the first whose triangle-inequality bound
/// `dist(c, t) − |p − c|` does. Every skipped triangle is provably farther, so the result is the
/// same lexicographic minimum as over the whole list.
#[inline(always)]
fn search_list(
    bvh: &Bvh,
    list: &[Candidate],
    centre: [f64; 3],
    cell_m: f64,
    p: [f64; 3],
    hint: u32,
) -> Nearest {
    let offset = [p[0] - centre[0], p[1] - centre[1], p[2] - centre[2]];
    let r = (offset[0] * offset[0] + offset[1] * offset[1] + offset[2] * offset[2]).sqrt();
    let margin = 1e-9 * (1.0 + cell_m);
    // The stored direction is within DIRECTION_ERROR of the exact one, which moves the
    // half-space bound by at most that much times |p − c|.
    let half_space_margin = margin + DIRECTION_ERROR * r;
    let half_space_bound = |candidate: &Candidate| {
        let g = candidate.direction;
        f64::from(candidate.distance_m)
            + (offset[0] * f64::from(g[0])
                + offset[1] * f64::from(g[1])
                + offset[2] * f64::from(g[2]))
                * (1.0 / DIRECTION_SCALE)
    };
    // Evaluating first the candidate with the lowest bound (usually the nearest triangle)
    // makes the first best distance tight, so that the others are skipped. A bound uses only
    // the list itself, so a cold query reads the records of the triangles it evaluates and
    // no others. The bounds of the first BOUNDS_KEPT candidates are kept for the second pass
    // (longer lists compute the rest again): 10 % less time on warm uniform points than
    // computing them all twice (docs/BENCHMARKS.md).
    let bound = |candidate: &Candidate| half_space_bound(candidate) - half_space_margin;
    let mut first = 0;
    let mut first_bound = f64::INFINITY;
    let mut bounds = [0.0f64; BOUNDS_KEPT];
    for (i, candidate) in list.iter().enumerate() {
        let bound = bound(candidate);
        if let Some(kept) = bounds.get_mut(i) {
            *kept = bound;
        }
        if bound < first_bound {
            first_bound = bound;
            first = i;
        }
    }
    // The hint (the previous query's nearest triangle, whose record is in the cache) seeds
    // the best distance when given; any triangle's distance bounds the nearest's, and the
    // list holds every triangle nearest (or tied) at `p`, so the minimum is the same.
    let seed = if (hint as usize) < bvh.triangles.len() {
        hint
    } else {
        list[first].leaf
    };
    let mut best = Best::of(bvh, seed, p, margin);
    if first_bound <= best.distance {
        best.consider(bvh, list[first].leaf, p);
    }
    for (i, candidate) in list.iter().enumerate() {
        let distance_from_centre = f64::from(candidate.distance_m);
        if distance_from_centre - r - margin > best.distance {
            break;
        }
        let bound = bounds.get(i).copied().unwrap_or_else(|| bound(candidate));
        if i == first || bound > best.distance {
            continue;
        }
        best.consider(bvh, candidate.leaf, p);
    }
    let Best {
        index: best_index,
        closest: best,
        ..
    } = best;
    Nearest {
        leaf_index: best_index,
        closest: best,
    }
}

/// The brick of a cell (x fastest) and the cell's place in it (x fastest).
#[inline(always)]
fn slot(brick_dims: [usize; 3], [x, y, z]: [usize; 3]) -> (usize, usize) {
    let brick = ((z / BRICK) * brick_dims[1] + y / BRICK) * brick_dims[0] + x / BRICK;
    let local = ((z % BRICK) * BRICK + y % BRICK) * BRICK + x % BRICK;
    (brick, local)
}

/// Level 0 of the grid with its bricks built on demand ([`crate::Acceleration::LazySurfaceGrid`]):
/// the same lattice, band and lists as [`CandidateGrid`]'s level 0, bit for bit, but a brick's
/// 64 lists are built only when [`LazyGrid::prepare_around`] is asked for a box that touches it,
/// and a query in a brick not built yet (or beyond the band, or in a cell whose list would be
/// longer than [`MAX_CANDIDATES`]) is answered by the BVH. A query reads a brick with one atomic
/// load ([`std::sync::OnceLock::get`]): no lock, no allocation, and a brick, once built, never
/// changes. Building (which allocates) is for the caller's idle time or a helper thread.
#[derive(Clone, Debug)]
pub(crate) struct LazyGrid {
    lattice: Lattice,
    band_m: f64,
    inverse_cell_m: f64,
    brick_dims: [usize; 3],
    bricks: Vec<std::sync::OnceLock<Box<LazyBrick>>>,
}

/// One built brick of a [`LazyGrid`]: the list of cell `i` (x fastest) is
/// `candidates[starts[i] .. starts[i + 1]]`.
#[derive(Clone, Debug)]
struct LazyBrick {
    starts: [u32; BRICK_CELLS + 1],
    candidates: Box<[Candidate]>,
    /// Per cell: [`SIDE_INSIDE`] or [`SIDE_OUTSIDE`] when the whole (inflated) cell lies on one
    /// side of the surface, else [`SIDE_UNKNOWN`].
    sides: [u8; BRICK_CELLS],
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
fn side_is_inside(bvh: &Bvh, leaf: u32, p: [f64; 3]) -> bool {
    let triangle = &bvh.triangles[leaf as usize];
    let closest = triangle.closest(p);
    let c = triangle.point(closest.v, closest.w);
    let n = triangle.normal(closest.feature);
    (p[0] - c[0]) * n[0] + (p[1] - c[1]) * n[1] + (p[2] - c[2]) * n[2] <= 0.0
}

/// The nearest triangle so far of a list query.
struct Best {
    index: u32,
    closest: Closest,
    distance: f64,
    /// [`Bvh::sketch_limit_sq`] of `distance`: a candidate whose f32 copy is farther is skipped.
    sketch_limit_sq: f64,
    /// The query's rounding margin.
    margin: f64,
}

impl Best {
    /// Triangle `leaf` as the best so far for `p`; `margin` widens every bound that rules a
    /// candidate out.
    #[inline(always)]
    fn of(bvh: &Bvh, leaf: u32, p: [f64; 3], margin: f64) -> Best {
        let closest = bvh.triangles[leaf as usize].closest(p);
        Best::from(bvh, leaf, closest, margin)
    }

    #[inline(always)]
    fn from(bvh: &Bvh, index: u32, closest: Closest, margin: f64) -> Best {
        let distance = closest.distance_sq.sqrt();
        Best {
            index,
            closest,
            distance,
            sketch_limit_sq: bvh.sketch_limit_sq(distance, margin),
            margin,
        }
    }

    /// Takes triangle `leaf` when it is nearer, or as near with a lower index. Its compact copy
    /// rules most candidates out without a read of their records.
    #[inline(always)]
    fn consider(&mut self, bvh: &Bvh, leaf: u32, p: [f64; 3]) {
        if leaf == self.index {
            return;
        }
        if bvh.sketch_distance_sq(leaf, p) > self.sketch_limit_sq {
            return;
        }
        let candidate = bvh.triangles[leaf as usize].closest(p);
        if candidate.distance_sq < self.closest.distance_sq
            || (candidate.distance_sq == self.closest.distance_sq && leaf < self.index)
        {
            *self = Best::from(bvh, leaf, candidate, self.margin);
        }
    }
}

/// What one level says of a point.
enum Lookup {
    /// The nearest triangle, from the point's cell's list.
    Found(Nearest),
    /// The point's cell was split: ask this level.
    Refined(usize),
}

/// [`Candidate::leaf`] values from this up mark a redirect ([`Level::redirect`]); leaves are
/// below [`crate::MAX_TRIANGLES`].
const REDIRECT: u32 = u32::MAX - MAX_LEVELS_IN_ALL as u32;
/// At most this many levels, refinement levels included.
const MAX_LEVELS_IN_ALL: usize = MAX_LEVELS * (1 + MAX_REFINEMENTS as usize);

/// Items handed to a worker at a time.
const CHUNK: usize = 16;

/// `f(i)` for every `i < count`, on `std::thread::available_parallelism` scoped threads (one
/// when that is unknown), each with its own `S`; the results in no particular order. Threads
/// end before this returns, so the build leaves nothing running (no pool for the real-time
/// process to share its cores with).
fn in_parallel<T: Send, S: Default>(count: usize, f: impl Fn(usize, &mut S) -> T + Sync) -> Vec<T> {
    let threads = std::thread::available_parallelism()
        .map_or(1, std::num::NonZero::get)
        .min(count.div_ceil(CHUNK))
        .max(1);
    let next = std::sync::atomic::AtomicUsize::new(0);
    let work = || {
        let mut scratch = S::default();
        let mut out = Vec::new();
        loop {
            let start = next.fetch_add(CHUNK, std::sync::atomic::Ordering::Relaxed);
            if start >= count {
                return out;
            }
            for i in start..(start + CHUNK).min(count) {
                out.push(f(i, &mut scratch));
            }
        }
    };
    std::thread::scope(|scope| {
        let helpers: Vec<_> = (1..threads)
            .filter_map(|n| {
                std::thread::Builder::new()
                    .name(format!("ew-query-grid-{n}"))
                    .spawn_scoped(scope, work)
                    .ok()
            })
            .collect();
        // This thread works too; a helper that could not start leaves its share to the others.
        let mut all = work();
        for helper in helpers {
            // A worker panics only if `f` does; re-raise it here.
            match helper.join() {
                Ok(part) => all.extend(part),
                Err(panic) => std::panic::resume_unwind(panic),
            }
        }
        all
    })
}

/// Reused buffers of [`cell_candidates`].
#[derive(Default)]
struct Scratch {
    /// Per superset triangle: distance to the centre, and the unit direction from its closest
    /// point to the centre (zero when the centre lies on it).
    near: Vec<(f64, u32, [f64; 3])>,
    /// Distances of the dominators at the cell's lattice.
    dominators: Vec<(u32, [f64; LATTICE_POINTS])>,
    /// The result, sorted by distance to the centre.
    list: Vec<Candidate>,
    /// When the list was left empty because it would have been too long: its triangles.
    long_list: Vec<u32>,
}

/// Triangles that may dominate others in [`cell_candidates`]: the nearest few to the centre.
/// 32 rather than 8 shortens the lists by 5 % at level 0 and lets more cells of a hollow's middle
/// go unsplit (docs/BENCHMARKS.md).
const DOMINATORS: usize = 32;
/// [`cell_candidates`] tests a triangle on the cell, then on those of its octants where it is not
/// beaten, and so on, this many times: on boxes down to a quarter of the cell's edge.
const SPLITS: u32 = 2;
/// Points per axis of the lattice of the subdivision's box corners.
const LATTICE: usize = (1 << SPLITS) + 1;
const LATTICE_POINTS: usize = LATTICE * LATTICE * LATTICE;

/// The index in the lattice of the point `ijk`.
fn lattice_index(ijk: [usize; 3]) -> usize {
    ijk[0] + LATTICE * ijk[1] + LATTICE * LATTICE * ijk[2]
}

/// The lattice indices of the corners of the box `low ..= low + span`, corner `k` taking the
/// upper end on axis `a` when bit `a` of `k` is set.
fn box_corners(low: [usize; 3], span: usize) -> [usize; 8] {
    std::array::from_fn(|k| {
        lattice_index(std::array::from_fn(|axis| {
            low[axis] + if k & (1 << axis) == 0 { 0 } else { span }
        }))
    })
}

/// The dominance test of [`cell_candidates`].
struct Dominance<'a> {
    bvh: &'a Bvh,
    /// The corners of the subdivision's boxes.
    lattice: &'a [[f64; 3]; LATTICE_POINTS],
    /// The dominators and their distances at `lattice`, computed when first needed (NaN
    /// before): most triangles are dropped on the whole cell, which needs only its corners.
    dominators: &'a mut [(u32, [f64; LATTICE_POINTS])],
    margin: f64,
}

impl Dominance<'_> {
    /// Whether some dominator is nearer than `leaf` everywhere in the box `low ..= low + span`
    /// of the lattice, or else (down to boxes of span 1) in each of its eight octants, each
    /// with `leaf`'s tangent taken at its own centre. `(distance, g)` is the tangent of `leaf`
    /// at the box's centre `box_centre` ([`tangent`]).
    fn dropped(
        &mut self,
        leaf: u32,
        (distance, g): (f64, [f64; 3]),
        box_centre: [f64; 3],
        low: [usize; 3],
        span: usize,
    ) -> bool {
        if g == [0.0; 3] {
            return false;
        }
        let corners = box_corners(low, span);
        let bound = corners.map(|k| {
            let corner = self.lattice[k];
            distance
                + (corner[0] - box_centre[0]) * g[0]
                + (corner[1] - box_centre[1]) * g[1]
                + (corner[2] - box_centre[2]) * g[2]
                - self.margin
        });
        let (bvh, lattice) = (self.bvh, self.lattice);
        let beats = |(other, distances): &mut (u32, [f64; LATTICE_POINTS])| {
            *other != leaf
                && (0..8).all(|i| {
                    let k = corners[i];
                    if distances[k].is_nan() {
                        let closest = bvh.triangles[*other as usize].closest(lattice[k]);
                        distances[k] = closest.distance_sq.sqrt();
                    }
                    distances[k] < bound[i]
                })
        };
        let beaten = self.dominators.iter_mut().any(beats);
        if beaten {
            return true;
        }
        if span < 2 {
            return false;
        }
        let half = span / 2;
        (0..8).all(|sub| {
            let low = [
                low[0] + (sub & 1) * half,
                low[1] + ((sub >> 1) & 1) * half,
                low[2] + ((sub >> 2) & 1) * half,
            ];
            let (lower, upper) = (
                self.lattice[lattice_index(low)],
                self.lattice[lattice_index(low.map(|i| i + half))],
            );
            let sub_centre: [f64; 3] =
                std::array::from_fn(|axis| 0.5 * (lower[axis] + upper[axis]));
            let tangent_there = tangent(self.bvh, leaf, sub_centre);
            self.dropped(leaf, tangent_there, sub_centre, low, half)
        })
    }
}

/// Fills `scratch.list` with the candidate list of the cell at `centre`; returns the nearest
/// triangle of the centre (the next cell's hint) and its distance `d`. The list is left empty
/// when its length would exceed `longest` ([`MAX_CANDIDATES`] but at the last refinement) and
/// when no point of the cell lies in the level's band `inner < dist <= outer`: when
/// `d − h > outer` or `d + h <= inner`, `h` the half diagonal (the distance to the surface is
/// 1-Lipschitz).
///
/// Two steps, both exact:
/// 1. a superset by the triangle inequality: with `t_c` the triangle nearest to the centre `c`
///    and `U` the largest distance from a cell corner to `t_c` (distance to a triangle is convex,
///    so `dist(x, t_c) <= U` in the whole cell), the nearest triangle `t*` of any point `x` of
///    the cell has `dist(x, t*) <= U`, hence `dist(c, t*) <= U + h` with `h` the half diagonal:
///    every triangle within `U + h` of the centre;
/// 2. removal of dominated triangles. A triangle `t` with closest point `q` to the centre lies in
///    the half-space `(x − q) · g <= 0`, `g` the unit vector from `q` to the centre, so
///    `dist(x, t) >= L(x) = dist(c, t) + (x − c) · g` for every `x`. For another triangle `t'`,
///    `dist(x, t') − L(x)` is convex in `x`, so its maximum over the cell is at a corner: when
///    `dist(k, t') < L(k)` at all eight corners `k`, `t'` is strictly nearer than `t` everywhere
///    in the cell and `t` is never the nearest (nor tied), so it is dropped. The nearest triangle
///    of any point of the cell is never dominated, so it stays, and so do all triangles tied with
///    it. A triangle that survives this test is tried again on each of the cell's eight octants,
///    with its tangent half-space taken at the octant's centre (tighter there), against the same
///    dominators at the octant's corners, and an octant where it survives is split once more
///    ([`SPLITS`]); it is dropped when the boxes where it is beaten cover the cell.
///
/// The dominators are the [`DOMINATORS`] triangles nearest to the centre; their distances at
/// the subdivision's corners are computed as the test first needs them.
///
/// The cell is inflated by [`CELL_INFLATION`] so that a point assigned to it by rounded
/// arithmetic is inside.
fn cell_candidates(
    bvh: &Bvh,
    centre: [f64; 3],
    cell_m: f64,
    (inner_m, outer_m): (f64, f64),
    (hint, superset): (u32, Option<&[u32]>),
    longest: usize,
    scratch: &mut Scratch,
) -> (u32, f64) {
    scratch.list.clear();
    scratch.long_list.clear();
    let nearest = match superset {
        Some(leaves) if !leaves.is_empty() => nearest_of(bvh, leaves, centre),
        _ => bvh.nearest(centre, hint),
    };
    let centre_distance = nearest.closest.distance_sq.sqrt();
    let half_edge = 0.5 * cell_m * CELL_INFLATION;
    let half_diagonal = half_edge * 3f64.sqrt();
    if centre_distance - half_diagonal > outer_m || centre_distance + half_diagonal <= inner_m {
        return (nearest.leaf_index, centre_distance);
    }
    // The lattice of the subdivision's box corners, LATTICE points per axis ([`lattice_index`]).
    let step = 2.0 * half_edge / (LATTICE - 1) as f64;
    let point = |ijk: [f64; 3]| -> [f64; 3] {
        std::array::from_fn(|axis| centre[axis] - half_edge + ijk[axis] * step)
    };
    let lattice: [[f64; 3]; LATTICE_POINTS] = std::array::from_fn(|i| {
        point([
            (i % LATTICE) as f64,
            ((i / LATTICE) % LATTICE) as f64,
            (i / (LATTICE * LATTICE)) as f64,
        ])
    });
    let cell_corners = box_corners([0; 3], LATTICE - 1);
    let upper = {
        let triangle = &bvh.triangles[nearest.leaf_index as usize];
        cell_corners
            .iter()
            .map(|&k| triangle.closest(lattice[k]).distance_sq.sqrt())
            .fold(0.0, f64::max)
    };
    let radius = (upper + half_diagonal) * (1.0 + 1e-9) + 1e-9;
    scratch.near.clear();
    let near = &mut scratch.near;
    let mut keep = |leaf: u32, closest: Closest| {
        let (distance, g) = tangent_from(&bvh.triangles[leaf as usize], centre, closest);
        near.push((distance, leaf, g));
    };
    match superset {
        Some(leaves) => {
            for &leaf in leaves {
                let closest = bvh.triangles[leaf as usize].closest(centre);
                if closest.distance_sq <= radius * radius {
                    keep(leaf, closest);
                }
            }
        }
        None => bvh.within(centre, radius, keep),
    }
    scratch
        .near
        .sort_unstable_by(|x, y| x.0.total_cmp(&y.0).then(x.1.cmp(&y.1)));
    scratch.dominators.clear();
    for &(_, leaf, _) in scratch.near.iter().take(DOMINATORS) {
        scratch.dominators.push((leaf, [f64::NAN; LATTICE_POINTS]));
    }
    // Far above every rounding error of the distances involved (about 1e-15 m here).
    let margin = 1e-10 * (1.0 + radius);
    let mut dominance = Dominance {
        bvh,
        lattice: &lattice,
        dominators: &mut scratch.dominators,
        margin,
    };
    let mut list = std::mem::take(&mut scratch.list);
    for &(distance, leaf, g) in &scratch.near {
        // The centre's nearest triangle is never dropped.
        let kept = leaf == nearest.leaf_index
            || !dominance.dropped(leaf, (distance, g), centre, [0; 3], LATTICE - 1);
        if kept {
            list.push(Candidate {
                distance_m: f32_down(distance),
                leaf,
                direction: g.map(|x| (x * DIRECTION_SCALE).round() as i8),
            });
        }
    }
    scratch.list = list;
    if scratch.list.len() > longest {
        scratch
            .long_list
            .extend(scratch.list.iter().map(|candidate| candidate.leaf));
        scratch.list.clear();
    }
    (nearest.leaf_index, centre_distance)
}

/// The nearest of `leaves` to `p`, ties to the lowest leaf index: when `leaves` holds every
/// triangle that is nearest somewhere in a box around `p`, the same as [`Bvh::nearest`].
/// `leaves` is not empty.
fn nearest_of(bvh: &Bvh, leaves: &[u32], p: [f64; 3]) -> Nearest {
    // The f32 copy's tolerance covers the rounding: no extra margin.
    let mut best = Best::of(bvh, leaves[0], p, 0.0);
    for &leaf in &leaves[1..] {
        best.consider(bvh, leaf, p);
    }
    Nearest {
        leaf_index: best.index,
        closest: best.closest,
    }
}

fn distance(a: [f64; 3], b: [f64; 3]) -> f64 {
    ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2) + (a[2] - b[2]).powi(2)).sqrt()
}

/// The distance from `centre` to a triangle and the unit vector from its closest point to
/// `centre` (zero when `centre` lies on it).
fn tangent(bvh: &Bvh, leaf: u32, centre: [f64; 3]) -> (f64, [f64; 3]) {
    let triangle = &bvh.triangles[leaf as usize];
    tangent_from(triangle, centre, triangle.closest(centre))
}

/// As [`tangent`], from the triangle's closest point to `centre` already found.
fn tangent_from(triangle: &Triangle, centre: [f64; 3], closest: Closest) -> (f64, [f64; 3]) {
    let distance = closest.distance_sq.sqrt();
    let q = triangle.point(closest.v, closest.w);
    let g = if distance > 0.0 {
        [
            (centre[0] - q[0]) / distance,
            (centre[1] - q[1]) / distance,
            (centre[2] - q[2]) / distance,
        ]
    } else {
        [0.0; 3]
    };
    (distance, g)
}

fn add(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [a[0] + b[0], a[1] + b[1], a[2] + b[2]]
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::shapes::{BlobSettings, blob};
    use nalgebra::Point3;

    /// A 3,072-triangle blob's BVH, mean edge and bounding box.
    fn blob_bvh() -> (Bvh, f64, [f64; 3], [f64; 3]) {
        let (vertices, triangles) = blob(&BlobSettings {
            subdivisions: 16,
            ..BlobSettings::default()
        });
        let mut edges = 0.0;
        for t in &triangles {
            for i in 0..3 {
                edges += (vertices[t[(i + 1) % 3] as usize] - vertices[t[i] as usize]).norm();
            }
        }
        let mean_edge_m = edges / (3 * triangles.len()) as f64;
        let ew = crate::ErgonomicWorkspace::from_mesh(vertices, triangles).expect("closed");
        let (min, max) = ew.aabb();
        (ew.bvh, mean_edge_m, min.coords.into(), max.coords.into())
    }

    #[test]
    fn the_candidate_budget_leaves_out_the_levels_that_exceed_it() {
        let (bvh, mean_edge_m, min, max) = blob_bvh();
        let full = CandidateGrid::build(&bvh, mean_edge_m, min, max).expect("a grid");
        let counts = |grid: &CandidateGrid, refined: bool| -> Vec<usize> {
            grid.levels
                .iter()
                .filter(|l| (l.refinement > 0) == refined)
                .map(|l| l.lists().map(<[Candidate]>::len).sum::<usize>())
                .collect()
        };
        let total = |grid: &CandidateGrid| -> usize {
            counts(grid, false).iter().chain(&counts(grid, true)).sum()
        };
        let (regular, refined) = (counts(&full, false), counts(&full, true));
        assert!(regular.len() >= 3, "{regular:?}");
        // The blob's middle is far from every side alike: long lists, split there.
        assert!(!refined.is_empty(), "{refined:?}");
        let all: usize = total(&full);
        // Exactly enough: every level.
        let exact = CandidateGrid::build_within(&bvh, mean_edge_m, min, max, all).expect("a grid");
        assert_eq!(exact.levels.len(), full.levels.len());
        // One short: the level built last (the last refinement) no longer fits.
        let short =
            CandidateGrid::build_within(&bvh, mean_edge_m, min, max, all - 1).expect("a grid");
        assert_eq!(counts(&short, false), regular);
        assert_eq!(counts(&short, true), refined[..refined.len() - 1]);
        // One short of the levels over bands: level 0 and the coarsest levels are kept, the
        // finest far level (the last of them built) no longer fits, and refinements only as
        // far as the rest allows.
        let bands: usize = regular.iter().sum();
        let few =
            CandidateGrid::build_within(&bvh, mean_edge_m, min, max, bands - 1).expect("a grid");
        let mut expected = regular.clone();
        expected.remove(1);
        assert_eq!(counts(&few, false), expected);
        assert!(total(&few) < bands);
        // Less than level 0 alone: only far levels that fit, level 0 left out.
        let small = regular[regular.len() - 1];
        let tiny = CandidateGrid::build_within(&bvh, mean_edge_m, min, max, small).expect("a grid");
        assert!(tiny.levels.iter().all(|l| l.cell_m > full.levels[0].cell_m));
        assert!(total(&tiny) <= small);
        assert!(CandidateGrid::build_within(&bvh, mean_edge_m, min, max, 0).is_none());
    }

    /// The lazy grid's lists are the full grid's level-0 lists, cell by cell, bit for bit (a
    /// cell the full grid redirects to a refinement has none: the BVH answers there), and a
    /// brick is built once.
    #[test]
    fn lazy_bricks_hold_the_full_grids_level_0_lists() {
        let (bvh, mean_edge_m, min, max) = blob_bvh();
        let full = CandidateGrid::build(&bvh, mean_edge_m, min, max).expect("a grid");
        let lazy = LazyGrid::new(&bvh, mean_edge_m, min, max).expect("a lazy grid");
        let level = &full.levels[0];
        assert_eq!(level.refinement, 0);
        assert_eq!(
            (level.cell_m, level.dims),
            (lazy.lattice.cell_m, lazy.lattice.dims)
        );
        assert_eq!(level.outer_m, lazy.band_m);
        let centre: [f64; 3] = std::array::from_fn(|axis| 0.5 * (min[axis] + max[axis]));
        let half_width = (0..3).map(|axis| max[axis] - min[axis]).fold(0.0, f64::max);
        assert_eq!(lazy.prepare_around(&bvh, centre, half_width, 3), 3);
        let built = lazy.prepare_around(&bvh, centre, half_width, usize::MAX);
        assert_eq!(built + 3, lazy.bricks.len());
        assert_eq!(lazy.prepare_around(&bvh, centre, half_width, usize::MAX), 0);
        let key = |c: &Candidate| (c.distance_m.to_bits(), c.leaf, c.direction);
        let (mut compared, mut redirected) = (0, 0);
        for brick in 0..lazy.bricks.len() {
            let lists = lazy.bricks[brick].get().expect("built");
            for local in 0..BRICK_CELLS {
                let mine = &lists.candidates
                    [lists.starts[local] as usize..lists.starts[local + 1] as usize];
                let k = level.bricks[brick];
                let theirs: &[Candidate] = if k == NO_BRICK {
                    &[]
                } else {
                    let cell = k as usize * BRICK_CELLS + local;
                    &level.candidates[level.starts[cell] as usize..level.starts[cell + 1] as usize]
                };
                if theirs.first().is_some_and(|c| c.leaf >= REDIRECT) {
                    assert!(mine.is_empty(), "brick {brick} cell {local}");
                    redirected += 1;
                    continue;
                }
                let (a, b): (Vec<_>, Vec<_>) = (
                    mine.iter().map(key).collect(),
                    theirs.iter().map(key).collect(),
                );
                assert_eq!(a, b, "brick {brick} cell {local}");
                compared += usize::from(!mine.is_empty());
            }
        }
        assert!(compared > 10_000, "{compared}");
        let _ = redirected;
    }

    /// A prepared cell that lies wholly on one side answers the inside test alone; its answer is
    /// the BVH query's at every point of it, and most cells away from the surface have one.
    #[test]
    fn lazy_sides_agree_with_the_bvh_query() {
        let (bvh, mean_edge_m, min, max) = blob_bvh();
        let lazy = LazyGrid::new(&bvh, mean_edge_m, min, max).expect("a lazy grid");
        let centre: [f64; 3] = std::array::from_fn(|axis| 0.5 * (min[axis] + max[axis]));
        lazy.prepare_around(&bvh, centre, 1.0, usize::MAX);
        let mut state = 3u64;
        let mut unit = || {
            state = state
                .wrapping_mul(6_364_136_223_846_793_005)
                .wrapping_add(1_442_695_040_888_963_407);
            (state >> 11) as f64 / (1u64 << 53) as f64
        };
        let (mut decided, mut inside) = (0, 0);
        for _ in 0..50_000 {
            let p: [f64; 3] = std::array::from_fn(|axis| {
                min[axis] - 0.02 + (max[axis] - min[axis] + 0.04) * unit()
            });
            let nearest = bvh.nearest(p, u32::MAX);
            let expected = side_is_inside(&bvh, nearest.leaf_index, p);
            if let Some(side) = lazy.side(p) {
                assert_eq!(side, expected, "at {p:?}");
                // Decided cells are away from the surface.
                assert!(nearest.closest.distance_sq.sqrt() > 0.0);
                decided += 1;
                inside += usize::from(side);
            }
        }
        assert!(decided > 5_000 && inside > 500, "{decided} {inside}");
    }

    /// A latitude–longitude sphere of radius 0.2 m: `longitudes` triangles meet at each pole.
    fn lat_long_sphere(longitudes: u32, latitudes: u32) -> (Vec<Point3<f64>>, Vec<[u32; 3]>) {
        use std::f64::consts::PI;
        let mut vertices = vec![Point3::new(0.0, 0.0, 0.2)];
        for k in 1..latitudes {
            let theta = PI * f64::from(k) / f64::from(latitudes);
            for j in 0..longitudes {
                let phi = 2.0 * PI * f64::from(j) / f64::from(longitudes);
                vertices.push(Point3::new(
                    0.2 * theta.sin() * phi.cos(),
                    0.2 * theta.sin() * phi.sin(),
                    0.2 * theta.cos(),
                ));
            }
        }
        let south = vertices.len() as u32;
        vertices.push(Point3::new(0.0, 0.0, -0.2));
        let ring = |k: u32, j: u32| 1 + (k - 1) * longitudes + j % longitudes;
        let mut triangles = Vec::new();
        for j in 0..longitudes {
            triangles.push([0, ring(1, j), ring(1, j + 1)]);
            for k in 1..latitudes - 1 {
                triangles.push([ring(k, j + 1), ring(k, j), ring(k + 1, j)]);
                triangles.push([ring(k, j + 1), ring(k + 1, j), ring(k + 1, j + 1)]);
            }
            triangles.push([south, ring(latitudes - 1, j + 1), ring(latitudes - 1, j)]);
        }
        (vertices, triangles)
    }

    /// Above a pole of a sphere whose poles are vertices of 48 triangles each, all 48 are equally
    /// near (the same computed distance). The grid's answer, the lowest index among them, must
    /// be the BVH's (an independent traversal) for every hint. The million-point exactness test
    /// compares queries, where a wrong tie-break shows only in the rounding of the closest point;
    /// this one compares the triangle itself, among far more ties than a mesh usually has.
    #[test]
    fn ties_of_48_triangles_at_a_vertex_give_the_bvh_answer() {
        let (vertices, triangles) = lat_long_sphere(48, 8);
        let ew = crate::ErgonomicWorkspace::from_mesh(vertices, triangles).expect("closed");
        let (min, max) = ew.aabb();
        let bvh = &ew.bvh;
        let mean_edge_m = 0.2 * std::f64::consts::PI / 8.0;
        let grid = CandidateGrid::build(bvh, mean_edge_m, min.coords.into(), max.coords.into())
            .expect("a grid");
        let mut state = 7u64;
        let mut uniform = |low: f64, high: f64| {
            state = state
                .wrapping_mul(6_364_136_223_846_793_005)
                .wrapping_add(1_442_695_040_888_963_407);
            low + (high - low) * ((state >> 11) as f64 / (1u64 << 53) as f64)
        };
        for i in 0..2_000 {
            let pole_z: f64 = if i % 2 == 0 { 0.2 } else { -0.2 };
            let height_m = uniform(0.001, 0.09);
            let p = [
                uniform(-0.02, 0.02) * height_m,
                uniform(-0.02, 0.02) * height_m,
                pole_z + pole_z.signum() * height_m,
            ];
            let reference = bvh.nearest(p, u32::MAX);
            let ties = bvh
                .triangles
                .iter()
                .filter(|t| t.closest(p).distance_sq == reference.closest.distance_sq)
                .count();
            assert_eq!(ties, 48, "ties at {p:?}");
            let any_leaf = (i * 37 % bvh.triangles.len()) as u32;
            let hints = [u32::MAX, reference.leaf_index, any_leaf];
            for hint in hints {
                let found = grid.nearest(bvh, p, hint).expect("the grid answers");
                assert_eq!(
                    (found.leaf_index, found.closest.distance_sq.to_bits()),
                    (
                        reference.leaf_index,
                        reference.closest.distance_sq.to_bits()
                    ),
                    "at {p:?} with hint {hint}"
                );
            }
        }
    }
}
