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
//!
//! # Files
//!
//! - `mod.rs`: the grid's and a level's layout ([`CandidateGrid`], `Level`, `Candidate`) and
//!   the limits every phase shares;
//! - `lattice.rs`: a level's lattice of cells and bricks, and level 0's over the band;
//! - `build.rs`: the build phases (level 0, the coarser levels from the coarsest, the
//!   refinement levels of long-list cells), on scoped threads;
//! - `prune.rs`: one cell's exact list (superset, then the dominance test);
//! - `query.rs`: a query's walk over the levels and the search of one list;
//! - `lazy.rs`: level 0 with its bricks built on demand, within a byte budget ([`LazyGrid`]);
//! - `builder.rs`: the builder that keeps them ahead of the handle from another thread
//!   ([`BrickBuilder`], [`BrickLink`]).
//! - `side.rs`: one byte per cell for the inside test alone ([`GridSides`]).

mod build;
mod builder;
mod lattice;
mod lazy;
mod prune;
mod query;
mod side;
#[cfg(test)]
mod tests;

pub use builder::{
    BrickBuilder, BrickBuilderSettings, BrickLink, BuilderStep, MAX_BATCH_BRICKS,
    MAX_LOOKAHEAD_CYCLES,
};
use lattice::Lattice;
pub(crate) use lazy::LazyGrid;
pub use lazy::{DEFAULT_BRICK_BUDGET_BYTES, MAX_BRICK_BUDGET_BYTES, MIN_BRICK_BUDGET_BYTES};
pub(crate) use query::{PrefetchPlan, prefetch};
pub(crate) use side::GridSides;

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

/// [`Candidate::leaf`] values from this up mark a redirect ([`Level::redirect`]); leaves are
/// below [`crate::MAX_TRIANGLES`].
const REDIRECT: u32 = u32::MAX - MAX_LEVELS_IN_ALL as u32;
/// At most this many levels, refinement levels included.
const MAX_LEVELS_IN_ALL: usize = MAX_LEVELS * (1 + MAX_REFINEMENTS as usize);

/// Scale of [`Candidate::direction`].
const DIRECTION_SCALE: f64 = 127.0;
/// Bound on `|ĝ − g|` for the rounded direction (`sqrt(3) · 0.5 / 127 = 0.00682`).
const DIRECTION_ERROR: f64 = 0.007;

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

impl CandidateGrid {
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
}

impl Level {
    /// Bytes held on the heap.
    pub(crate) fn heap_bytes(&self) -> usize {
        self.bricks.capacity() * size_of::<u32>()
            + self.starts.capacity() * size_of::<u32>()
            + self.candidates.capacity() * size_of::<Candidate>()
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
}

/// The brick of a cell (x fastest) and the cell's place in it (x fastest).
#[inline(always)]
fn slot(brick_dims: [usize; 3], [x, y, z]: [usize; 3]) -> (usize, usize) {
    let brick = ((z / BRICK) * brick_dims[1] + y / BRICK) * brick_dims[0] + x / BRICK;
    let local = ((z % BRICK) * BRICK + y % BRICK) * BRICK + x % BRICK;
    (brick, local)
}
