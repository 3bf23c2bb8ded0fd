//! Queries: the walk over the levels (finest band first, redirects to refinement levels) and
//! the search of one cell's list, which returns the brute-force minimum bit for bit.

use crate::bvh::{Bvh, Closest, Nearest};

use super::{
    BRICK_CELLS, Candidate, CandidateGrid, DIRECTION_ERROR, DIRECTION_SCALE, Level, NO_BRICK,
    REDIRECT,
};

impl CandidateGrid {
    /// The nearest triangle to `p` when `p` lies in a cell with a list at some level, `None`
    /// elsewhere. `hint`, a leaf index (or `u32::MAX` for none), is tried first; the answer does
    /// not depend on it.
    #[cfg(test)]
    pub(crate) fn nearest(&self, bvh: &Bvh, p: [f64; 3], hint: u32) -> Option<Nearest> {
        self.find(bvh, p, hint, [0.0; 3], PrefetchPlan::OFF)
            .map(|(_, nearest)| nearest)
    }

    /// As [`CandidateGrid::nearest`] for a point that moved by `step_m` since the previous query
    /// (zero when unknown): before searching its own list, the query asks the processor to bring
    /// in what the next three queries along that motion will read, as `plan` says (see
    /// [`Level::prefetch_ahead`]). The answer is the same; only the time of the next queries
    /// changes.
    #[inline(always)]
    pub(crate) fn nearest_moving(
        &self,
        bvh: &Bvh,
        p: [f64; 3],
        hint: u32,
        step_m: [f64; 3],
        plan: PrefetchPlan,
    ) -> Option<Nearest> {
        self.find(bvh, p, hint, step_m, plan)
            .map(|(_, nearest)| nearest)
    }

    /// The index of the level that [`CandidateGrid::nearest`] takes its answer from.
    pub(crate) fn answering_level(&self, bvh: &Bvh, p: [f64; 3]) -> Option<usize> {
        self.find(bvh, p, u32::MAX, [0.0; 3], PrefetchPlan::OFF)
            .map(|(level, _)| level)
    }

    /// The levels over bands, finest first; a redirect leads to the refinement level of the
    /// point's cell (and from there maybe to a finer one), and a refinement level without a
    /// list there hands the point on to the next level over a band.
    #[inline(always)]
    fn find(
        &self,
        bvh: &Bvh,
        p: [f64; 3],
        hint: u32,
        step_m: [f64; 3],
        plan: PrefetchPlan,
    ) -> Option<(usize, Nearest)> {
        for band in 0..self.bands {
            let mut at = band;
            while let Some(lookup) = self.levels[at].nearest(bvh, p, hint, step_m, plan) {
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

impl Level {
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
    fn nearest(
        &self,
        bvh: &Bvh,
        p: [f64; 3],
        hint: u32,
        step_m: [f64; 3],
        plan: PrefetchPlan,
    ) -> Option<Lookup> {
        let [x, y, z] = self.cell_of(p)?;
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
        self.prefetch_ahead(bvh, p, [x, y, z], step_m, plan);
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
}

impl Level {
    /// The cell of this level's lattice holding `p`, `None` outside it. Only finite points
    /// reach here; negative and too-large coordinates are outside.
    #[inline(always)]
    pub(super) fn cell_of(&self, p: [f64; 3]) -> Option<[usize; 3]> {
        let fx = (p[0] - self.origin[0]) * self.inverse_cell_m;
        let fy = (p[1] - self.origin[1]) * self.inverse_cell_m;
        let fz = (p[2] - self.origin[2]) * self.inverse_cell_m;
        // `!(f >= 0)` also turns away a NaN from a non-finite step.
        if !(fx >= 0.0 && fy >= 0.0 && fz >= 0.0) {
            return None;
        }
        let (x, y, z) = (fx as usize, fy as usize, fz as usize);
        if x >= self.dims[0] || y >= self.dims[1] || z >= self.dims[2] {
            return None;
        }
        Some([x, y, z])
    }

    /// The list of a cell, `None` for a cell without one (no brick, empty or a redirect).
    #[inline(always)]
    fn list_of(&self, [x, y, z]: [usize; 3]) -> Option<&[Candidate]> {
        let (brick, local) = self.slot([x, y, z]);
        let k = self.bricks[brick];
        if k == NO_BRICK {
            return None;
        }
        let cell = k as usize * BRICK_CELLS + local;
        let list = &self.candidates[self.starts[cell] as usize..self.starts[cell + 1] as usize];
        list.first()
            .is_some_and(|c| c.leaf < REDIRECT)
            .then_some(list)
    }

    /// Asks the processor to bring in, without waiting for it, what the next queries along the
    /// motion `step_m` will read when they enter a new cell: one step ahead, the records (the
    /// cache lines of `plan`) and the f32 copies of the candidates nearest that cell's centre
    /// (lists are sorted by that distance; [`MotionPrefetch`]); two steps ahead, the cell's list;
    /// three steps ahead, its entry in `starts`. Each stage reads only what an earlier query's
    /// stage asked for, so its own loads are usually in the caches. A stage runs only for a cell
    /// that its step is the first to enter (not the current cell, nor the one a step earlier),
    /// so each runs about once per cell crossed: on the benches' path (4.3 mm cells, 1 mm steps),
    /// a stage every few queries rather than three per query. Nothing here changes an answer:
    /// prefetches are hints.
    ///
    /// Nothing is asked for when the step exceeds the cell (no trajectory to follow), nor with
    /// [`PrefetchPlan::OFF`].
    ///
    /// On a back-to-back haptic path, a query entering a new cell otherwise waits for its list
    /// and then for its nearest triangle's record, one miss after the other, and a query whose
    /// nearest triangle changes waits for that triangle's record (the path's p99:
    /// docs/BENCHMARKS.md#ew-query).
    ///
    /// [`MotionPrefetch`]: crate::MotionPrefetch
    #[inline(always)]
    pub(super) fn prefetch_ahead(
        &self,
        bvh: &Bvh,
        p: [f64; 3],
        here: [usize; 3],
        step_m: [f64; 3],
        plan: PrefetchPlan,
    ) {
        // A step longer than a cell is no trajectory to predict (unrelated points, such as the
        // benches' uniform ones, whose predicted cells' loads would only wait on memory). A NaN
        // component predicts no cell (`cell_of`).
        let longest = step_m[0].abs().max(step_m[1].abs()).max(step_m[2].abs());
        if longest > self.cell_m || plan.is_off() {
            return;
        }
        let at = |k: f64| {
            self.cell_of([
                p[0] + k * step_m[0],
                p[1] + k * step_m[1],
                p[2] + k * step_m[2],
            ])
        };
        let (one, two, three) = (at(1.0), at(2.0), at(3.0));
        // A stage runs only when its step is the first to enter a new cell: at constant motion,
        // the query that sees the cell three steps ahead asks for its `starts` entry, the next
        // one (two steps ahead) for its list, the next for its records, each once per cell.
        let first_in = |cell: Option<[usize; 3]>, before: Option<[usize; 3]>| {
            cell.filter(|cell| Some(*cell) != before && *cell != here)
        };
        if let Some(cell) = first_in(three, two) {
            let (brick, local) = self.slot(cell);
            let k = self.bricks[brick];
            if k != NO_BRICK {
                prefetch(&self.starts[k as usize * BRICK_CELLS + local]);
            }
        }
        if let Some(cell) = first_in(two, one) {
            let (brick, local) = self.slot(cell);
            let k = self.bricks[brick];
            if k != NO_BRICK {
                // The list's place only (its `starts` entries, asked for a query earlier): its
                // candidates are not read here, which would wait for the very lines asked for.
                let index = k as usize * BRICK_CELLS + local;
                let (start, end) = (self.starts[index] as usize, self.starts[index + 1] as usize);
                if let Some(list) = self.candidates.get(start..end) {
                    // 12-byte candidates: a line every 5 of them, and the last one's.
                    for candidate in list.iter().step_by(5) {
                        prefetch(candidate);
                    }
                    if let Some(last) = list.last() {
                        prefetch(last);
                    }
                }
            }
        }
        if let Some(list) = first_in(one, Some(here)).and_then(|cell| self.list_of(cell)) {
            // The lines the closest-point test reads first (for every candidate asked for), then
            // the f32 copies, then the pseudo-normals' lines, which only the winner reads.
            let records = || {
                list.iter()
                    .take(plan.records)
                    .filter_map(|candidate| bvh.triangles.get(candidate.leaf as usize))
            };
            for triangle in records() {
                triangle.prefetch_lines(0..plan.record_lines.min(2));
            }
            for candidate in list.iter().take(plan.sketches) {
                bvh.prefetch_sketch(candidate.leaf);
            }
            if plan.record_lines > 2 {
                for triangle in records() {
                    triangle.prefetch_lines(2..plan.record_lines);
                }
            }
        }
    }
}

/// What [`Level::prefetch_ahead`] asks for one step ahead ([`crate::MotionPrefetch`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) struct PrefetchPlan {
    /// The records of this many candidates of the cell ahead (those nearest its centre).
    pub(crate) records: usize,
    /// Each record's first this many cache lines (of 4).
    pub(crate) record_lines: usize,
    /// The f32 copies of this many.
    pub(crate) sketches: usize,
}

impl PrefetchPlan {
    /// No prefetch ahead at all (no stage runs).
    pub(crate) const OFF: PrefetchPlan = PrefetchPlan {
        records: 0,
        record_lines: 0,
        sketches: 0,
    };

    fn is_off(self) -> bool {
        self == PrefetchPlan::OFF
    }
}

/// Asks the processor to bring the cache line holding `value` into its caches, without waiting
/// for it; a hint with no effect on any value computed.
#[inline(always)]
pub(crate) fn prefetch<T>(value: &T) {
    #[cfg(target_arch = "x86_64")]
    prefetch_x86_64(std::ptr::from_ref(value).cast());
    #[cfg(not(target_arch = "x86_64"))]
    let _ = value;
}

#[cfg(target_arch = "x86_64")]
#[inline(always)]
#[allow(
    unsafe_code,
    reason = "the prefetch instruction has no safe wrapper on stable Rust; it never faults or reads into the program"
)]
fn prefetch_x86_64(address: *const i8) {
    // SAFETY: `_mm_prefetch` only hints the cache hierarchy: it never faults, even on an invalid
    // address, and changes no memory or register the program reads. The address comes from a
    // live reference anyway, and SSE (which it needs) is part of the x86_64 baseline.
    unsafe {
        std::arch::x86_64::_mm_prefetch::<{ std::arch::x86_64::_MM_HINT_T0 }>(address);
    }
}

/// A list query keeps the bounds of this many first candidates on the stack, and computes those of
/// longer lists' other candidates again. 32 hold a typical list (7.0 candidates at level 0 on the
/// default EW, 15 to 40 farther out); keeping 128 made every query clear a 1 KB array (a `memset`
/// call, 4.6 % of a profile of trajectory queries), which cost more than the second computation
/// it saved (docs/BENCHMARKS.md).
const BOUNDS_KEPT: usize = 32;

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
pub(super) fn search_list(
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

/// The nearest triangle so far of a list query.
pub(super) struct Best {
    pub(super) index: u32,
    pub(super) closest: Closest,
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
    pub(super) fn of(bvh: &Bvh, leaf: u32, p: [f64; 3], margin: f64) -> Best {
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
    pub(super) fn consider(&mut self, bvh: &Bvh, leaf: u32, p: [f64; 3]) {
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
