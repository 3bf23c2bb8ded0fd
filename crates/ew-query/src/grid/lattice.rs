//! A level's lattice: cells of one edge in bricks of 4 × 4 × 4 over a box, and level 0's over
//! the band around the surface.

use super::{BAND_CELLS, BRICK, CELL_PER_EDGE, MAX_CELLS};

/// The lattice of one level: where it starts, its cell edge and its cells per axis.
#[derive(Clone, Copy, Debug)]
pub(super) struct Lattice {
    pub(super) origin: [f64; 3],
    pub(super) cell_m: f64,
    /// Cells per axis, each a multiple of [`BRICK`].
    pub(super) dims: [usize; 3],
}

impl Lattice {
    /// The lattice of cells of edge `cell_m` over the box `min − margin_m ..= max + margin_m`.
    pub(super) fn around(min: [f64; 3], max: [f64; 3], margin_m: f64, cell_m: f64) -> Lattice {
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

    pub(super) fn cell_count(&self) -> usize {
        self.dims[0] * self.dims[1] * self.dims[2]
    }

    pub(super) fn brick_dims(&self) -> [usize; 3] {
        self.dims.map(|d| d / BRICK)
    }

    pub(super) fn centre(&self, cell: [usize; 3]) -> [f64; 3] {
        std::array::from_fn(|axis| self.origin[axis] + (cell[axis] as f64 + 0.5) * self.cell_m)
    }

    /// The cell (clamped to the lattice) holding `p`.
    pub(super) fn cell_of(&self, p: [f64; 3]) -> [usize; 3] {
        std::array::from_fn(|axis| {
            (((p[axis] - self.origin[axis]) / self.cell_m)
                .floor()
                .max(0.0) as usize)
                .min(self.dims[axis] - 1)
        })
    }

    pub(super) fn index(&self, cell: [usize; 3]) -> usize {
        (cell[2] * self.dims[1] + cell[1]) * self.dims[0] + cell[0]
    }

    /// The cell and its row-major index of cell `local` of brick `brick`.
    pub(super) fn brick_cell(&self, brick: usize, local: usize) -> ([usize; 3], usize) {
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
    pub(super) fn half_diagonal_m(&self) -> f64 {
        0.5 * self.cell_m * CELL_INFLATION * 3f64.sqrt()
    }
}

/// [`cell_candidates`] builds a cell's list for the cell enlarged by this factor, so that a point
/// assigned to it by rounded arithmetic is inside.
pub(super) const CELL_INFLATION: f64 = 1.01;

/// Level 0's lattice over the band, and the band's outer radius. Its cell (half the mean edge)
/// grows when the band would need more than [`MAX_CELLS`] cells. Level 0 keeps the cells whose
/// centre lies within the band, so it answers every point within `band_m − h` (h the half
/// diagonal) and the next level takes over from there.
pub(super) fn finest_lattice(mean_edge_m: f64, min: [f64; 3], max: [f64; 3]) -> (Lattice, f64) {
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
