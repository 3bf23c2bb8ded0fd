//! The build phases of [`CandidateGrid`]: level 0 over the band, the coarser levels from the
//! coarsest (each bounding the next finer one's distances), then the refinement levels of the
//! cells whose lists were too long, each cell's list by [`super::prune::cell_candidates`], the
//! bricks on scoped threads that end before the build returns.

use crate::bvh::Bvh;

use super::lattice::finest_lattice;
use super::prune::{Scratch, cell_candidates};
use super::{
    BAND_CELLS, BRICK, BRICK_CELLS, Candidate, CandidateGrid, FAR_MARGIN_M, Lattice, Level,
    MAX_CANDIDATES, MAX_CANDIDATES_LAST, MAX_CELLS, MAX_GRID_CANDIDATES, MAX_LEVELS,
    MAX_REFINEMENTS, NO_BRICK,
};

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

impl CandidateGrid {
    /// Builds the grid for a mesh, or `None` when the mesh is too small to profit.
    pub(crate) fn build(bvh: &Bvh, mean_edge_m: f64, min: [f64; 3], max: [f64; 3]) -> Option<Self> {
        Self::build_within(bvh, mean_edge_m, min, max, MAX_GRID_CANDIDATES)
    }

    /// As [`CandidateGrid::build`], with at most `budget` candidates in all levels together:
    /// level 0 first, then the coarser levels from the coarsest, each left out when it would
    /// exceed what is left.
    pub(super) fn build_within(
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

fn distance(a: [f64; 3], b: [f64; 3]) -> f64 {
    ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2) + (a[2] - b[2]).powi(2)).sqrt()
}

fn add(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [a[0] + b[0], a[1] + b[1], a[2] + b[2]]
}
