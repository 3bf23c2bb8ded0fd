//! The inside test alone on the full grid: one byte per cell of the levels over bands, saying
//! whether the cell lies wholly inside, wholly outside, meets the surface (or may, or was split:
//! ask the full query), or has no list there (ask the next level). Computed once after the
//! grid's build from the grid's own exact lists; a point in a one-sided cell is answered by two
//! loads (its brick's entry, then its cell's byte) and no triangle.
//!
//! # Why the byte is the query's answer
//!
//! A cell gets a side only when the exact distance from its centre `c` to the surface exceeds
//! `reach`, the half diagonal of the cell inflated as its list was (`Lattice::half_diagonal_m`),
//! plus margins. The distance is 1-Lipschitz, so no point of the inflated cell (which holds every
//! point assigned to the cell by rounded arithmetic) is on the surface: the cell is connected, so
//! it lies on one side, the side of `c`, which is the query's pseudo-normal test at `c`
//! (`lazy.rs`'s `side_is_inside`, the test a query makes). Millimetres from the surface no
//! rounding can flip that test, so every point of the cell gets the query's `inside`; the tests
//! compare the two on a million points.

use crate::bvh::Bvh;

use super::lattice::CELL_INFLATION;
use super::lazy::side_is_inside;
use super::query::search_list;
use super::{BRICK, BRICK_CELLS, CandidateGrid, Level, NO_BRICK, REDIRECT};

/// The cell meets the surface, may, or was split: the full query answers.
const UNKNOWN: u8 = 0;
/// Every point of the cell is inside.
const INSIDE: u8 = 1;
/// Every point of the cell is outside.
const OUTSIDE: u8 = 2;
/// The cell has no list at this level: the next level over a band decides.
const NO_LIST: u8 = 3;

/// Per level over a band (finest first), per cell with a brick (`64 k + local`, as
/// [`Level::starts`]), one of the bytes above.
#[derive(Clone, Debug)]
pub(crate) struct GridSides {
    levels: Vec<Vec<u8>>,
}

impl GridSides {
    /// The sides of every cell of `grid`'s levels over bands.
    pub(crate) fn new(grid: &CandidateGrid, bvh: &Bvh) -> GridSides {
        GridSides {
            levels: grid.levels[..grid.bands]
                .iter()
                .map(|level| level_sides(level, bvh))
                .collect(),
        }
    }

    /// Bytes held on the heap.
    pub(crate) fn heap_bytes(&self) -> usize {
        self.levels.capacity() * size_of::<Vec<u8>>()
            + self.levels.iter().map(Vec::capacity).sum::<usize>()
    }

    /// Whether `p` (finite) is inside, when the finest level over a band with a list for `p`'s
    /// cell says that cell lies wholly on one side; `None` elsewhere (ask the full query). With
    /// the motion `step_m` since the previous point (zero when unknown), it prefetches for the
    /// next queries as a full query does, so that a path reaching a cell that meets the surface
    /// finds that cell's list and records in the caches.
    #[inline(always)]
    pub(crate) fn side(
        &self,
        grid: &CandidateGrid,
        bvh: &Bvh,
        p: [f64; 3],
        step_m: [f64; 3],
        plan: super::query::PrefetchPlan,
    ) -> Option<bool> {
        for (level, sides) in grid.levels.iter().zip(&self.levels) {
            let Some(cell) = level.cell_of(p) else {
                continue;
            };
            let (brick, local) = level.slot(cell);
            let k = level.bricks[brick];
            if k == NO_BRICK {
                continue;
            }
            let inside = match sides[k as usize * BRICK_CELLS + local] {
                INSIDE => true,
                OUTSIDE => false,
                NO_LIST => continue,
                _ => return None,
            };
            level.prefetch_ahead(bvh, p, cell, step_m, plan);
            return Some(inside);
        }
        None
    }
}

/// One level's bytes.
fn level_sides(level: &Level, bvh: &Bvh) -> Vec<u8> {
    let cells = level.starts.len().saturating_sub(1);
    let mut sides = vec![UNKNOWN; cells];
    // Every point of a cell, inflated as for its list, is within this of its centre.
    let reach = 0.5 * level.cell_m * CELL_INFLATION * 3f64.sqrt() * (1.0 + 1e-9) + 1e-12;
    let [bx, by, _] = level.brick_dims;
    for (brick, &k) in level.bricks.iter().enumerate() {
        if k == NO_BRICK {
            continue;
        }
        let brick_xyz = [brick % bx, (brick / bx) % by, brick / (bx * by)];
        for local in 0..BRICK_CELLS {
            let cell = k as usize * BRICK_CELLS + local;
            let Some(side) = sides.get_mut(cell) else {
                continue;
            };
            let list =
                &level.candidates[level.starts[cell] as usize..level.starts[cell + 1] as usize];
            let Some(first) = list.first() else {
                *side = NO_LIST;
                continue;
            };
            if first.leaf >= REDIRECT {
                continue;
            }
            let xyz = [
                brick_xyz[0] * BRICK + local % BRICK,
                brick_xyz[1] * BRICK + (local / BRICK) % BRICK,
                brick_xyz[2] * BRICK + local / (BRICK * BRICK),
            ];
            let centre: [f64; 3] = std::array::from_fn(|axis| {
                level.origin[axis] + (xyz[axis] as f64 + 0.5) * level.cell_m
            });
            // The list is exact for every point of the cell, its centre included.
            let nearest = search_list(bvh, list, centre, level.cell_m, centre, u32::MAX);
            if nearest.closest.distance_sq.sqrt() > reach {
                *side = if side_is_inside(bvh, nearest.leaf_index, centre) {
                    INSIDE
                } else {
                    OUTSIDE
                };
            }
        }
    }
    sides
}
