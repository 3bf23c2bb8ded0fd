//! Stage 3 of the reconstruction: marching tetrahedra over the Kuhn triangulation of each cell.

use nalgebra::Vector3;
use rayon::prelude::*;

use super::Grid;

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

/// A polygon of one tetrahedron: its crossing edges as (inside vertex, outside vertex)
/// grid indices, in counter-clockwise order seen from outside.
#[derive(Debug, Clone, Copy)]
pub(super) struct Polygon {
    pub(super) edges: [(u32, u32); 4],
    pub(super) len: u8,
}

/// Stage 3: the polygons of every cell with both inside and outside corners, slab by slab in z
/// (deterministic concatenation).
pub(super) fn march(grid: &Grid, inside: &[bool]) -> Vec<Vec<Polygon>> {
    let [cx, cy, cz] = grid.cells();
    (0..cz)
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
                            grid,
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
        .collect()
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
