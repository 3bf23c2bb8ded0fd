//! Mesh validation: finite, in range, non-degenerate, closed, manifold, outward oriented.
//!
//! The checks run in a fixed order so that a bad mesh always reports the same first problem:
//! counts, coordinates, indices, degenerate triangles, edges (open, non-manifold, orientation),
//! vertex fans (isolated vertices, pinched vertices), and finally the enclosed volume of every
//! connected component.

use std::collections::HashMap;

use nalgebra::{Point3, Vector3};

use crate::EwError;

/// The largest accepted vertex coordinate magnitude in metres.
///
/// An EW is arm-sized; the bound keeps every squared distance in a query finite.
pub const MAX_COORDINATE_M: f64 = 1.0e6;

/// The largest accepted triangle count (adjacency and the query structure use u32 indices).
pub const MAX_TRIANGLES: usize = (u32::MAX / 2) as usize;

/// Relative area threshold below which a triangle counts as degenerate:
/// `|ab × ac| <= DEGENERATE_RELATIVE_AREA · (longest edge)²`, i.e. the triangle's smallest angle
/// is below about 1e-12 rad and its normal is not defined to working precision.
pub(crate) const DEGENERATE_RELATIVE_AREA: f64 = 1.0e-12;

/// What validation learned about a valid mesh, reused by the query structure.
#[derive(Debug, Clone)]
pub(crate) struct Topology {
    /// For triangle `t` and edge `i` (from corner `i` to corner `i + 1`), the triangle on the
    /// other side of that edge.
    pub(crate) neighbors: Vec<[u32; 3]>,
}

/// Per undirected edge: how many triangles use it, in which direction, and the first two users.
#[derive(Debug, Clone, Copy)]
struct EdgeUse {
    count: u32,
    /// Uses in the direction low index → high index.
    forward: u32,
    first: u32,
    second: u32,
}

fn key(a: u32, b: u32) -> (u32, u32) {
    if a < b { (a, b) } else { (b, a) }
}

/// Validates a mesh and returns its edge adjacency.
pub(crate) fn validate(
    vertices: &[Point3<f64>],
    triangles: &[[u32; 3]],
) -> Result<Topology, EwError> {
    if triangles.len() < 4 {
        return Err(EwError::TooFewTriangles {
            count: triangles.len(),
            minimum: 4,
        });
    }
    if vertices.len() > u32::MAX as usize {
        return Err(EwError::TooManyVertices {
            count: vertices.len(),
            limit: u32::MAX as usize,
        });
    }
    // Adjacency is stored as u32 triangle indices.
    if triangles.len() > MAX_TRIANGLES {
        return Err(EwError::TooManyTriangles {
            count: triangles.len(),
            limit: MAX_TRIANGLES,
        });
    }
    for (vertex, p) in vertices.iter().enumerate() {
        for axis in 0..3 {
            let value = p[axis];
            if !value.is_finite() || value.abs() > MAX_COORDINATE_M {
                return Err(EwError::BadCoordinate {
                    vertex,
                    axis,
                    value,
                    limit_m: MAX_COORDINATE_M,
                });
            }
        }
    }
    for (triangle, t) in triangles.iter().enumerate() {
        for &index in t {
            if index as usize >= vertices.len() {
                return Err(EwError::IndexOutOfRange {
                    triangle,
                    index,
                    vertex_count: vertices.len(),
                });
            }
        }
    }
    for (triangle, t) in triangles.iter().enumerate() {
        if is_degenerate(vertices, *t) {
            return Err(EwError::DegenerateTriangle {
                triangle,
                vertices: *t,
            });
        }
    }

    let edges = edge_uses(triangles);
    let mut neighbors = vec![[0u32; 3]; triangles.len()];
    for (triangle, t) in triangles.iter().enumerate() {
        for i in 0..3 {
            let (a, b) = (t[i], t[(i + 1) % 3]);
            let (low, high) = key(a, b);
            // Every edge of every triangle was inserted, so the lookup cannot fail.
            let Some(use_) = edges.get(&(low, high)) else {
                return Err(EwError::OpenEdge {
                    triangle,
                    edge: [a, b],
                });
            };
            match use_.count {
                1 => {
                    return Err(EwError::OpenEdge {
                        triangle,
                        edge: [a, b],
                    });
                }
                2 => {}
                n => {
                    return Err(EwError::NonManifoldEdge {
                        triangle,
                        edge: [a, b],
                        triangle_count: n as usize,
                    });
                }
            }
            if use_.forward != 1 {
                let mut pair = [use_.first as usize, use_.second as usize];
                pair.sort_unstable();
                return Err(EwError::InconsistentOrientation {
                    triangles: pair,
                    edge: [a, b],
                });
            }
            let other = if use_.first as usize == triangle {
                use_.second
            } else {
                use_.first
            };
            neighbors[triangle][i] = other;
        }
    }

    check_vertex_fans(vertices.len(), triangles)?;
    check_component_volumes(vertices, triangles, &neighbors)?;
    Ok(Topology { neighbors })
}

/// True when a triangle repeats a vertex or its area is negligible against its longest edge.
fn is_degenerate(vertices: &[Point3<f64>], t: [u32; 3]) -> bool {
    if t[0] == t[1] || t[1] == t[2] || t[0] == t[2] {
        return true;
    }
    let a = vertices[t[0] as usize];
    let b = vertices[t[1] as usize];
    let c = vertices[t[2] as usize];
    let (ab, bc, ca) = (b - a, c - b, a - c);
    let longest_sq = ab
        .norm_squared()
        .max(bc.norm_squared())
        .max(ca.norm_squared());
    let twice_area = ab.cross(&(c - a)).norm();
    // Written so that a NaN area also counts as degenerate.
    twice_area.partial_cmp(&(DEGENERATE_RELATIVE_AREA * longest_sq))
        != Some(std::cmp::Ordering::Greater)
}

fn edge_uses(triangles: &[[u32; 3]]) -> HashMap<(u32, u32), EdgeUse> {
    let mut edges: HashMap<(u32, u32), EdgeUse> = HashMap::with_capacity(triangles.len() * 3 / 2);
    for (triangle, t) in triangles.iter().enumerate() {
        let triangle = triangle as u32;
        for i in 0..3 {
            let (a, b) = (t[i], t[(i + 1) % 3]);
            let entry = edges.entry(key(a, b)).or_insert(EdgeUse {
                count: 0,
                forward: 0,
                first: triangle,
                second: triangle,
            });
            entry.count = entry.count.saturating_add(1);
            if a < b {
                entry.forward = entry.forward.saturating_add(1);
            }
            if entry.count == 2 {
                entry.second = triangle;
            }
        }
    }
    edges
}

/// Checks that every vertex is used and that its triangles form exactly one fan.
///
/// Runs after the edge checks, so every edge has exactly two consistently oriented triangles: the
/// link of a vertex (the opposite edges of its triangles) is then a union of directed cycles, and
/// the vertex is manifold exactly when there is one cycle.
fn check_vertex_fans(vertex_count: usize, triangles: &[[u32; 3]]) -> Result<(), EwError> {
    // Compressed rows: for each vertex the link edges (next corner, previous corner).
    let mut counts = vec![0u32; vertex_count + 1];
    for t in triangles {
        for &v in t {
            counts[v as usize + 1] += 1;
        }
    }
    for v in 0..vertex_count {
        counts[v + 1] += counts[v];
    }
    let offsets = counts;
    let mut fill = offsets.clone();
    let mut link = vec![(0u32, 0u32); triangles.len() * 3];
    for t in triangles {
        for i in 0..3 {
            let v = t[i] as usize;
            link[fill[v] as usize] = (t[(i + 1) % 3], t[(i + 2) % 3]);
            fill[v] += 1;
        }
    }
    for vertex in 0..vertex_count {
        let row = &link[offsets[vertex] as usize..offsets[vertex + 1] as usize];
        if row.is_empty() {
            return Err(EwError::IsolatedVertex { vertex });
        }
        // Walk the cycle through the first link edge.
        let start = row[0].0;
        let mut current = row[0].1;
        let mut steps = 1usize;
        while current != start && steps <= row.len() {
            match row.iter().find(|edge| edge.0 == current) {
                Some(edge) => current = edge.1,
                None => break,
            }
            steps += 1;
        }
        if steps != row.len() {
            let fans = count_cycles(row);
            return Err(EwError::NonManifoldVertex { vertex, fans });
        }
    }
    Ok(())
}

/// Number of directed cycles in a link whose every vertex has one in- and one out-edge.
fn count_cycles(row: &[(u32, u32)]) -> usize {
    let mut visited = vec![false; row.len()];
    let mut cycles = 0;
    for first in 0..row.len() {
        if visited[first] {
            continue;
        }
        cycles += 1;
        let mut index = first;
        while !visited[index] {
            visited[index] = true;
            let target = row[index].1;
            match row.iter().position(|edge| edge.0 == target) {
                Some(next) => index = next,
                None => break,
            }
        }
    }
    cycles
}

/// Checks that every edge-connected component encloses a positive volume.
///
/// Volumes are accumulated relative to the centre of the bounding box, which keeps the
/// per-triangle terms small and the sum accurate.
fn check_component_volumes(
    vertices: &[Point3<f64>],
    triangles: &[[u32; 3]],
    neighbors: &[[u32; 3]],
) -> Result<(), EwError> {
    let mut min = vertices[triangles[0][0] as usize];
    let mut max = min;
    for p in vertices {
        min = min.inf(p);
        max = max.sup(p);
    }
    let centre = nalgebra::center(&min, &max);
    let mut component = vec![u32::MAX; triangles.len()];
    let mut stack = Vec::new();
    for seed in 0..triangles.len() {
        if component[seed] != u32::MAX {
            continue;
        }
        component[seed] = seed as u32;
        stack.push(seed as u32);
        let mut six_volume = 0.0;
        while let Some(t) = stack.pop() {
            let tri = triangles[t as usize];
            let a: Vector3<f64> = vertices[tri[0] as usize] - centre;
            let b: Vector3<f64> = vertices[tri[1] as usize] - centre;
            let c: Vector3<f64> = vertices[tri[2] as usize] - centre;
            six_volume += a.dot(&b.cross(&c));
            for &n in &neighbors[t as usize] {
                if component[n as usize] == u32::MAX {
                    component[n as usize] = seed as u32;
                    stack.push(n);
                }
            }
        }
        let volume_m3 = six_volume / 6.0;
        if volume_m3.partial_cmp(&0.0) != Some(std::cmp::Ordering::Greater) {
            return Err(EwError::InwardOrientation {
                triangle: seed,
                volume_m3,
            });
        }
    }
    Ok(())
}

/// Signed volume enclosed by a valid closed mesh (positive for outward orientation).
pub(crate) fn enclosed_volume_m3(vertices: &[Point3<f64>], triangles: &[[u32; 3]]) -> f64 {
    let Some(first) = vertices.first() else {
        return 0.0;
    };
    let mut min = *first;
    let mut max = *first;
    for p in vertices {
        min = min.inf(p);
        max = max.sup(p);
    }
    let centre = nalgebra::center(&min, &max);
    let six_volume: f64 = triangles
        .iter()
        .map(|t| {
            let a = vertices[t[0] as usize] - centre;
            let b = vertices[t[1] as usize] - centre;
            let c = vertices[t[2] as usize] - centre;
            a.dot(&b.cross(&c))
        })
        .sum();
    six_volume / 6.0
}
