//! One cell's exact candidate list ([`cell_candidates`]): a superset by the triangle
//! inequality, then the removal of triangles that another one beats everywhere in the cell.

use crate::bvh::{Bvh, Closest, Nearest, Triangle, f32_down};

use super::lattice::CELL_INFLATION;
use super::query::Best;
use super::{Candidate, DIRECTION_SCALE};

/// Reused buffers of [`cell_candidates`].
#[derive(Default)]
pub(super) struct Scratch {
    /// Per superset triangle: distance to the centre, and the unit direction from its closest
    /// point to the centre (zero when the centre lies on it).
    near: Vec<(f64, u32, [f64; 3])>,
    /// Distances of the dominators at the cell's lattice.
    dominators: Vec<(u32, [f64; LATTICE_POINTS])>,
    /// The result, sorted by distance to the centre.
    pub(super) list: Vec<Candidate>,
    /// When the list was left empty because it would have been too long: its triangles.
    pub(super) long_list: Vec<u32>,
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
pub(super) fn cell_candidates(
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
