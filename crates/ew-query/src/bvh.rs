//! The acceleration structure: a flattened bounding-volume hierarchy over the triangles with an
//! exact point–triangle distance, traversed nearest child first with a fixed-size stack.
//!
//! Exactness does not depend on the traversal order or on a warm-start hint: a subtree is skipped
//! only when a lower bound on its distance (an oriented box) exceeds the best triangle found so far
//! by more than every rounding error ([`prune_threshold`]), and among equally near triangles the
//! one with the lowest leaf index wins. The answer is therefore the
//! lexicographic minimum of (squared distance, leaf index) over all triangles, the same value a
//! brute-force loop computes.

use nalgebra::Point3;

/// Most triangles in a leaf.
const LEAF_SIZE: usize = 4;
/// Traversal stack depth. The build splits at the median, so the tree depth is at most
/// `ceil(log2(MAX_TRIANGLES / LEAF_SIZE)) + 1 = 31`, well below this.
const STACK_DEPTH: usize = 64;

/// Which part of a triangle holds the closest point. The discriminant indexes the triangle's
/// pseudo-normals ([`Triangle::normal`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[repr(u8)]
pub(crate) enum Feature {
    Face = 0,
    VertexA = 1,
    VertexB = 2,
    VertexC = 3,
    EdgeAb = 4,
    EdgeBc = 5,
    EdgeCa = 6,
}

/// A triangle prepared for the closest-point test of Ericson, *Real-Time Collision Detection*
/// (2005), section 5.1.5, with its unit pseudo-normals (indexed by [`Feature`]; the face's is the
/// face normal). Everything a query reads about its nearest triangle lies in this one record:
/// the vertex and edge vectors in the first cache line (and the first bytes of the second), then
/// the face normal, then the vertex and edge pseudo-normals. A cold query therefore misses on
/// one record and not also on a separate normal table (an experiment that skipped that table's
/// lookup lowered the trajectory's p99 by about a quarter: docs/BENCHMARKS.md#ew-query).
#[derive(Clone, Copy, Debug)]
#[repr(C, align(128))]
pub(crate) struct Triangle {
    pub(crate) a: [f64; 3],
    pub(crate) ab: [f64; 3],
    pub(crate) ac: [f64; 3],
    normals: [[f64; 3]; 7],
}

/// The closest point of one triangle: `a + v ab + w ac`.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Closest {
    pub(crate) distance_sq: f64,
    pub(crate) v: f64,
    pub(crate) w: f64,
    pub(crate) feature: Feature,
}

impl Closest {
    /// No triangle yet: infinitely far, so that any triangle beats it.
    pub(crate) const NONE: Closest = Closest {
        distance_sq: f64::INFINITY,
        v: 0.0,
        w: 0.0,
        feature: Feature::Face,
    };
}

#[inline(always)]
fn sub(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}

#[inline(always)]
fn dot(a: [f64; 3], b: [f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

impl Triangle {
    /// The triangle `a b c` with its unit pseudo-normals, indexed by [`Feature`].
    pub(crate) fn new(a: [f64; 3], b: [f64; 3], c: [f64; 3], normals: [[f64; 3]; 7]) -> Self {
        Triangle {
            a,
            ab: sub(b, a),
            ac: sub(c, a),
            normals,
        }
    }

    /// The unit pseudo-normal of one feature (for [`Feature::Face`], the face normal).
    #[inline(always)]
    pub(crate) fn normal(&self, feature: Feature) -> [f64; 3] {
        self.normals[feature as usize]
    }

    /// The point `a + v ab + w ac`.
    #[inline(always)]
    pub(crate) fn point(&self, v: f64, w: f64) -> [f64; 3] {
        [
            self.a[0] + v * self.ab[0] + w * self.ac[0],
            self.a[1] + v * self.ab[1] + w * self.ac[1],
            self.a[2] + v * self.ab[2] + w * self.ac[2],
        ]
    }

    /// Asks for the record's cache lines `lines` (of its four: the vertex and edge vectors in
    /// lines 0 and 1, the face normal in line 1, the vertex and edge pseudo-normals in lines 1 to
    /// 3), without waiting for them.
    #[inline(always)]
    pub(crate) fn prefetch_lines(&self, lines: std::ops::Range<usize>) {
        // Offsets 0, 72, 144 and 192 fall in lines 0, 1, 2 and 3 of the 128-aligned record.
        for line in lines {
            match line {
                0 => crate::grid::prefetch(&self.a),
                1 => crate::grid::prefetch(&self.normals[0]),
                2 => crate::grid::prefetch(&self.normals[3]),
                3 => crate::grid::prefetch(&self.normals[5]),
                _ => {}
            }
        }
    }

    /// Exact closest point of the triangle to `p` (Ericson's Voronoi-region test).
    #[inline(always)]
    pub(crate) fn closest(&self, p: [f64; 3]) -> Closest {
        closest_on(self.a, self.ab, self.ac, p)
    }
}

/// The closest point to `p` of the triangle `a`, `a + ab`, `a + ac`: Ericson's Voronoi-region
/// test, the one computation behind every distance of this crate.
#[inline(always)]
fn closest_on(a: [f64; 3], ab: [f64; 3], ac: [f64; 3], p: [f64; 3]) -> Closest {
    let ap = sub(p, a);
    let d1 = dot(ab, ap);
    let d2 = dot(ac, ap);
    let (v, w, feature) = if d1 <= 0.0 && d2 <= 0.0 {
        (0.0, 0.0, Feature::VertexA)
    } else {
        // bp = ap - ab and cp = ap - ac, so the other dot products follow from d1, d2.
        // The edge products are computed here rather than stored, which keeps the record
        // with the pseudo-normals within 256 bytes.
        let ab_ac = dot(ab, ac);
        let d3 = d1 - dot(ab, ab);
        let d4 = d2 - ab_ac;
        let d5 = d1 - ab_ac;
        let d6 = d2 - dot(ac, ac);
        let vc = d1 * d4 - d3 * d2;
        let vb = d5 * d2 - d1 * d6;
        let va = d3 * d6 - d5 * d4;
        if d3 >= 0.0 && d4 <= d3 {
            (1.0, 0.0, Feature::VertexB)
        } else if vc <= 0.0 && d1 >= 0.0 && d3 <= 0.0 {
            (d1 / (d1 - d3), 0.0, Feature::EdgeAb)
        } else if d6 >= 0.0 && d5 <= d6 {
            (0.0, 1.0, Feature::VertexC)
        } else if vb <= 0.0 && d2 >= 0.0 && d6 <= 0.0 {
            (0.0, d2 / (d2 - d6), Feature::EdgeCa)
        } else if va <= 0.0 && (d4 - d3) >= 0.0 && (d5 - d6) >= 0.0 {
            let t = (d4 - d3) / ((d4 - d3) + (d5 - d6));
            (1.0 - t, t, Feature::EdgeBc)
        } else {
            let denom = 1.0 / (va + vb + vc);
            (vb * denom, vc * denom, Feature::Face)
        }
    };
    let q = [
        a[0] + v * ab[0] + w * ac[0],
        a[1] + v * ab[1] + w * ac[1],
        a[2] + v * ab[2] + w * ac[2],
    ];
    let d = sub(p, q);
    Closest {
        distance_sq: dot(d, d),
        v,
        w,
        feature,
    }
}

/// A triangle's vertices rounded to f32: 36 bytes against the record's 256, so that the copies of
/// all triangles (about 1 MB for the default EW) stay in the caches while the records do not. The
/// distance from a point to the rounded triangle is within [`Bvh::sketch_tolerance_m`] of its
/// distance to the triangle, which lets a query rule a candidate out without reading its record.
#[derive(Clone, Copy, Debug)]
#[repr(C)]
pub(crate) struct Sketch([[f32; 3]; 3]);

impl Sketch {
    fn new(a: [f64; 3], b: [f64; 3], c: [f64; 3]) -> Self {
        Sketch([a, b, c].map(|v| v.map(|x| x as f32)))
    }

    /// The squared distance from `p` to the rounded triangle. The differences of f32 values are
    /// exact in f64, so this is the exact computation of [`closest_on`] on the rounded vertices.
    #[inline(always)]
    fn distance_sq(&self, p: [f64; 3]) -> f64 {
        let [a, b, c] = self.0.map(|v| v.map(f64::from));
        closest_on(a, sub(b, a), sub(c, a), p).distance_sq
    }

    /// The distance from `p` to the rounded triangle.
    #[cfg(test)]
    fn distance(&self, p: [f64; 3]) -> f64 {
        self.distance_sq(p).sqrt()
    }
}

/// A node of the flattened tree. Inner nodes (`count == 0`) have their two children at `first`
/// and `first + 1`; leaves hold triangles `first .. first + count` in leaf order.
///
/// The lower bound on the distance from a point to the node's triangles is the distance to an
/// oriented box `lo[i] <= axis_i · x <= hi[i]` holding every vertex. The axes are `u`, `v = n × u`
/// and `n`, rounded to f32, with `v` recomputed from the stored `n` and `u` in the same way at
/// build and query time, so the box the bound uses is exactly the box the vertices were measured
/// in; the ranges are rounded outward. For a near-planar patch `n` is its mean normal and the box
/// is a thin plate, which is what makes the bound tight for points far from the surface: a plate
/// lying to the side of the query point is as far as its nearest edge, where an axis-aligned box
/// around a tilted patch can hold the point itself. Other nodes take the principal axes of their
/// vertices or the coordinate axes, whichever box is smaller.
#[derive(Clone, Copy, Debug)]
#[repr(C, align(64))]
pub(crate) struct Node {
    axis_u: [f32; 3],
    axis_n: [f32; 3],
    lo: [f32; 3],
    hi: [f32; 3],
    first: u32,
    count: u32,
}

/// The stored axes are unit and orthogonal to within f32 rounding (about 1e-7 per component),
/// so `Σ (axis_i · w)^2 <= (1 + 1e-6) |w|^2` for every `w`; the squared bound is scaled down by
/// this safe factor.
const BOX_SCALE: f64 = 1.0 - 4e-6;

/// Largest f32 not above `x` (finite `x` within f32 range).
pub(crate) fn f32_down(x: f64) -> f32 {
    let f = x as f32;
    if f64::from(f) > x {
        next_toward_neg_infinity(f)
    } else {
        f
    }
}

/// Smallest f32 not below `x`.
fn f32_up(x: f64) -> f32 {
    -f32_down(-x)
}

fn next_toward_neg_infinity(f: f32) -> f32 {
    if f == 0.0 {
        -f32::from_bits(1)
    } else if f > 0.0 {
        f32::from_bits(f.to_bits() - 1)
    } else {
        f32::from_bits(f.to_bits() + 1)
    }
}

#[inline(always)]
fn cross(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}

/// The three box axes from the two stored ones: `[u, n × u, n]`.
#[inline(always)]
fn box_axes(axis_u: [f32; 3], axis_n: [f32; 3]) -> [[f64; 3]; 3] {
    let u = axis_u.map(f64::from);
    let n = axis_n.map(f64::from);
    [u, cross(n, u), n]
}

impl Node {
    const EMPTY: Node = Node {
        axis_u: [1.0, 0.0, 0.0],
        axis_n: [0.0, 0.0, 1.0],
        lo: [0.0; 3],
        hi: [0.0; 3],
        first: 0,
        count: 0,
    };

    /// A lower bound on the squared distance from `p` to the node's triangles.
    #[inline(always)]
    fn lower_bound_sq(&self, p: [f64; 3]) -> f64 {
        let axes = box_axes(self.axis_u, self.axis_n);
        let mut sum = 0.0;
        for (i, axis) in axes.iter().enumerate() {
            let s = dot(*axis, p);
            let gap = (f64::from(self.lo[i]) - s)
                .max(s - f64::from(self.hi[i]))
                .max(0.0);
            sum += gap * gap;
        }
        sum * BOX_SCALE
    }
}

/// The oriented box of a set of triangles: the stored axes and the outward-rounded ranges.
fn oriented_box(
    triangles: &[u32],
    corner: &impl Fn(usize, usize) -> [f64; 3],
) -> ([f32; 3], [f32; 3], [f32; 3], [f32; 3]) {
    let points = || {
        triangles
            .iter()
            .flat_map(move |&t| (0..3).map(move |i| corner(t as usize, i)))
    };
    let extents = |axis_u: [f32; 3], axis_n: [f32; 3]| {
        let axes = box_axes(axis_u, axis_n);
        let mut lo = [f64::INFINITY; 3];
        let mut hi = [f64::NEG_INFINITY; 3];
        for p in points() {
            for i in 0..3 {
                let s = dot(axes[i], p);
                lo[i] = lo[i].min(s);
                hi[i] = hi[i].max(s);
            }
        }
        (lo, hi)
    };
    let mut candidates: Vec<([f32; 3], [f32; 3])> = vec![([1.0, 0.0, 0.0], [0.0, 0.0, 1.0])];
    if let Some(frame) = normal_frame(triangles, corner, points()) {
        candidates.push(frame);
    }
    if let Some(frame) = principal_frame(points()) {
        candidates.push(frame);
    }
    let mut best = None;
    let mut best_volume = f64::INFINITY;
    for (axis_u, axis_n) in candidates {
        let (lo, hi) = extents(axis_u, axis_n);
        let size = [hi[0] - lo[0], hi[1] - lo[1], hi[2] - lo[2]];
        // A floor on each side so that flat boxes still compare by their area.
        let floor = 1e-3 * size[0].max(size[1]).max(size[2]) + f64::MIN_POSITIVE;
        let volume = (size[0] + floor) * (size[1] + floor) * (size[2] + floor);
        if volume < best_volume {
            best_volume = volume;
            best = Some((axis_u, axis_n, lo.map(f32_down), hi.map(f32_up)));
        }
    }
    // The coordinate frame is always a candidate with a finite volume.
    best.unwrap_or(([1.0, 0.0, 0.0], [0.0, 0.0, 1.0], [0.0; 3], [0.0; 3]))
}

/// Rounds an orthonormal f64 frame `(u, n)` to the stored f32 axes.
fn stored_frame(u: [f64; 3], n: [f64; 3]) -> ([f32; 3], [f32; 3]) {
    (u.map(|x| x as f32), n.map(|x| x as f32))
}

/// The unit vector along `a`, or `None` for a (near) zero vector.
fn unit(a: [f64; 3]) -> Option<[f64; 3]> {
    let length = dot(a, a).sqrt();
    (length > 1e-300 && length.is_finite()).then(|| a.map(|x| x / length))
}

/// The frame of the mean normal, with `u` along the principal direction of the vertices in the
/// plane; `None` when the normals cancel too much for a plate to fit.
fn normal_frame(
    triangles: &[u32],
    corner: &impl Fn(usize, usize) -> [f64; 3],
    points: impl Iterator<Item = [f64; 3]> + Clone,
) -> Option<([f32; 3], [f32; 3])> {
    let mut sum = [0.0f64; 3];
    let mut total = 0.0;
    for &t in triangles {
        let (a, b, c) = (
            corner(t as usize, 0),
            corner(t as usize, 1),
            corner(t as usize, 2),
        );
        let n = cross(sub(b, a), sub(c, a));
        for axis in 0..3 {
            sum[axis] += n[axis];
        }
        total += dot(n, n).sqrt();
    }
    if dot(sum, sum).sqrt().partial_cmp(&(0.5 * total)) != Some(std::cmp::Ordering::Greater) {
        return None;
    }
    let n = unit(sum)?;
    // Any unit vector orthogonal to n, then the in-plane principal direction.
    let helper = if n[0].abs() < 0.6 {
        [1.0, 0.0, 0.0]
    } else {
        [0.0, 1.0, 0.0]
    };
    let e1 = unit(cross(n, helper))?;
    let e2 = cross(n, e1);
    let (mut count, mut mean) = (0.0, [0.0f64; 2]);
    for p in points.clone() {
        mean[0] += dot(e1, p);
        mean[1] += dot(e2, p);
        count += 1.0;
    }
    mean = mean.map(|m| m / count);
    let (mut cxx, mut cxy, mut cyy) = (0.0, 0.0, 0.0);
    for p in points {
        let (x, y) = (dot(e1, p) - mean[0], dot(e2, p) - mean[1]);
        cxx += x * x;
        cxy += x * y;
        cyy += y * y;
    }
    let angle = 0.5 * (2.0 * cxy).atan2(cxx - cyy);
    let (s, c) = angle.sin_cos();
    let u = [
        c * e1[0] + s * e2[0],
        c * e1[1] + s * e2[1],
        c * e1[2] + s * e2[2],
    ];
    Some(stored_frame(unit(u)?, n))
}

/// The principal axes of the vertices (the eigenvectors of their covariance), `n` along the
/// least spread; `None` when the decomposition fails.
fn principal_frame(points: impl Iterator<Item = [f64; 3]> + Clone) -> Option<([f32; 3], [f32; 3])> {
    let (mut count, mut mean) = (0.0, [0.0f64; 3]);
    for p in points.clone() {
        for axis in 0..3 {
            mean[axis] += p[axis];
        }
        count += 1.0;
    }
    mean = mean.map(|m| m / count);
    let mut covariance = nalgebra::Matrix3::<f64>::zeros();
    for p in points {
        let d = nalgebra::Vector3::new(p[0] - mean[0], p[1] - mean[1], p[2] - mean[2]);
        covariance += d * d.transpose();
    }
    let eigen = covariance.try_symmetric_eigen(1e-12, 100)?;
    let mut order = [0usize, 1, 2];
    order.sort_by(|&i, &j| eigen.eigenvalues[j].total_cmp(&eigen.eigenvalues[i]));
    let column = |i: usize| {
        let c = eigen.eigenvectors.column(order[i]);
        [c[0], c[1], c[2]]
    };
    let n = unit(column(2))?;
    let u0 = column(0);
    let along = dot(u0, n);
    let u = unit([
        u0[0] - along * n[0],
        u0[1] - along * n[1],
        u0[2] - along * n[2],
    ])?;
    Some(stored_frame(u, n))
}

/// The bound of [`Bvh::sketch_tolerance_m`] for a mesh whose coordinates are at most `scale` in
/// magnitude. Rounding a coordinate `x` to f32 moves it by at most `|x| 2^-24`, so a vertex moves
/// by at most `sqrt(3) scale 2^-24`, and every point of the triangle (a convex combination of
/// the vertices) by no more: the two triangles are within that Hausdorff distance, and so are
/// their distances from any point. The f64 arithmetic of the two distances adds errors of about
/// `1e-16 (scale + |p|)`, covered by the relative factor and the absolute term (a point queried
/// through the grid lies within the mesh's box enlarged by a few decimetres).
fn sketch_tolerance_m(scale: f64) -> f64 {
    3f64.sqrt() * scale * f64::from(f32::EPSILON) * 0.5 * 1.01 + 1e-12 * (1.0 + scale)
}

/// The square of `distance_m + tolerance_m`, raised by a relative `1e-12` to cover the rounding
/// of the squares ([`Bvh::sketch_limit_sq`]).
#[inline(always)]
fn sketch_limit_sq(distance_m: f64, tolerance_m: f64) -> f64 {
    let limit = distance_m + tolerance_m;
    limit * limit * (1.0 + 1e-12)
}

/// The pruning threshold for a best squared distance: a node is skipped only when its lower
/// bound exceeds this. The margins (absolute, scaled by the coordinates involved, and relative)
/// exceed every rounding error of the bounds, so a triangle whose computed distance ties or beats
/// the best is never pruned, and the result equals the brute-force minimum bit for bit.
#[inline(always)]
fn prune_threshold(best_sq: f64, margin: f64) -> f64 {
    let r = best_sq.sqrt() + margin;
    r * r * (1.0 + 1e-12)
}

/// The nearest triangle found by a traversal.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Nearest {
    /// Leaf-order index of the triangle.
    pub(crate) leaf_index: u32,
    pub(crate) closest: Closest,
}

/// The tree, its triangles in leaf order, and the data the inside test needs.
#[derive(Clone, Debug)]
pub(crate) struct Bvh {
    nodes: Vec<Node>,
    pub(crate) triangles: Vec<Triangle>,
    /// The triangles' vertices rounded to f32, in leaf order ([`Sketch`]).
    sketches: Vec<Sketch>,
    /// A bound on `|dist(p, sketch) − dist(p, triangle)|` for every point `p` ([`Sketch`]).
    sketch_tolerance_m: f64,
    /// Original triangle index of each leaf-order triangle.
    pub(crate) original: Vec<u32>,
    /// Largest coordinate magnitude of the mesh, for the rounding margin.
    scale: f64,
}

impl Bvh {
    /// Builds the tree. `pseudo_normals` is indexed by original triangle.
    pub(crate) fn build(
        vertices: &[Point3<f64>],
        triangles: &[[u32; 3]],
        pseudo_normals: &[[[f64; 3]; 7]],
    ) -> Self {
        let corner = |t: usize, i: usize| -> [f64; 3] {
            let p = vertices[triangles[t][i] as usize];
            [p.x, p.y, p.z]
        };
        let centroids: Vec<[f64; 3]> = (0..triangles.len())
            .map(|t| {
                let (a, b, c) = (corner(t, 0), corner(t, 1), corner(t, 2));
                [
                    (a[0] + b[0] + c[0]) / 3.0,
                    (a[1] + b[1] + c[1]) / 3.0,
                    (a[2] + b[2] + c[2]) / 3.0,
                ]
            })
            .collect();
        let mut order: Vec<u32> = (0..triangles.len() as u32).collect();
        let mut nodes = Vec::with_capacity(2 * triangles.len() / LEAF_SIZE + 2);
        nodes.push(Node::EMPTY);
        let mut work = vec![(0usize, 0usize, triangles.len())];
        while let Some((node, start, end)) = work.pop() {
            let mut cmin = [f64::INFINITY; 3];
            let mut cmax = [f64::NEG_INFINITY; 3];
            for &t in &order[start..end] {
                let c = centroids[t as usize];
                for axis in 0..3 {
                    cmin[axis] = cmin[axis].min(c[axis]);
                    cmax[axis] = cmax[axis].max(c[axis]);
                }
            }
            let (axis_u, axis_n, lo, hi) = oriented_box(&order[start..end], &corner);
            nodes[node].axis_u = axis_u;
            nodes[node].axis_n = axis_n;
            nodes[node].lo = lo;
            nodes[node].hi = hi;
            if end - start <= LEAF_SIZE {
                nodes[node].first = start as u32;
                nodes[node].count = (end - start) as u32;
                continue;
            }
            let extent = [cmax[0] - cmin[0], cmax[1] - cmin[1], cmax[2] - cmin[2]];
            let axis = if extent[0] >= extent[1] && extent[0] >= extent[2] {
                0
            } else if extent[1] >= extent[2] {
                1
            } else {
                2
            };
            let mid = start + (end - start) / 2;
            order[start..end].select_nth_unstable_by(mid - start, |&x, &y| {
                let (cx, cy) = (centroids[x as usize][axis], centroids[y as usize][axis]);
                cx.total_cmp(&cy).then(x.cmp(&y))
            });
            let left = nodes.len();
            nodes.push(Node::EMPTY);
            nodes.push(Node::EMPTY);
            nodes[node].first = left as u32;
            nodes[node].count = 0;
            work.push((left + 1, mid, end));
            work.push((left, start, mid));
        }
        let (prepared, sketches): (Vec<Triangle>, Vec<Sketch>) = order
            .iter()
            .map(|&t| {
                let [a, b, c] = [0, 1, 2].map(|i| corner(t as usize, i));
                (
                    Triangle::new(a, b, c, pseudo_normals[t as usize]),
                    Sketch::new(a, b, c),
                )
            })
            .unzip();
        let scale = vertices
            .iter()
            .flat_map(|p| p.iter().map(|c| c.abs()))
            .fold(0.0, f64::max);
        Bvh {
            nodes,
            triangles: prepared,
            sketches,
            sketch_tolerance_m: sketch_tolerance_m(scale),
            original: order,
            scale,
        }
    }

    /// Bytes held on the heap.
    pub(crate) fn heap_bytes(&self) -> usize {
        self.nodes.capacity() * size_of::<Node>()
            + self.triangles.capacity() * size_of::<Triangle>()
            + self.sketches.capacity() * size_of::<Sketch>()
            + self.original.capacity() * size_of::<u32>()
    }

    /// The squared distance from `p` to triangle `leaf`'s compact [`Sketch`], to compare with
    /// [`Bvh::sketch_limit_sq`]: read from 36 bytes that stay in the caches, not the record.
    #[inline(always)]
    pub(crate) fn sketch_distance_sq(&self, leaf: u32, p: [f64; 3]) -> f64 {
        self.sketches[leaf as usize].distance_sq(p)
    }

    /// Asks the processor for triangle `leaf`'s [`Sketch`] (nothing for an index out of range).
    #[inline(always)]
    pub(crate) fn prefetch_sketch(&self, leaf: u32) {
        if let Some(sketch) = self.sketches.get(leaf as usize) {
            crate::grid::prefetch(sketch);
        }
    }

    /// A triangle whose sketch is farther than this (squared) from `p` is farther than
    /// `distance_m + margin_m` itself: the sketch's distance is within the tolerance of the
    /// triangle's, and the relative term covers the rounding of the squares. No square root per
    /// candidate.
    #[inline(always)]
    pub(crate) fn sketch_limit_sq(&self, distance_m: f64, margin_m: f64) -> f64 {
        sketch_limit_sq(distance_m + margin_m, self.sketch_tolerance_m)
    }

    /// The nearest triangle to `p`; `hint` is a leaf index tried first to tighten the bound.
    ///
    /// The result is independent of `hint` (see the module documentation).
    #[inline]
    pub(crate) fn nearest(&self, p: [f64; 3], hint: u32) -> Nearest {
        let mut best_index = u32::MAX;
        let mut best = Closest::NONE;
        if let Some(triangle) = self.triangles.get(hint as usize) {
            best = triangle.closest(p);
            best_index = hint;
        }
        let margin = 1e-12 * (1.0 + p[0].abs().max(p[1].abs()).max(p[2].abs()) + self.scale);
        let mut threshold = prune_threshold(best.distance_sq, margin);
        let mut stack = [(0u32, 0.0f64); STACK_DEPTH];
        let mut depth = 0usize;
        let mut node = &self.nodes[0];
        loop {
            if node.count > 0 {
                let first = node.first as usize;
                let last = first + node.count as usize;
                for (offset, triangle) in self.triangles[first..last].iter().enumerate() {
                    let candidate = triangle.closest(p);
                    let index = (first + offset) as u32;
                    if candidate.distance_sq < best.distance_sq
                        || (candidate.distance_sq == best.distance_sq && index < best_index)
                    {
                        best = candidate;
                        best_index = index;
                        threshold = prune_threshold(best.distance_sq, margin);
                    }
                }
            } else {
                let left_index = node.first as usize;
                let left = &self.nodes[left_index];
                let right = &self.nodes[left_index + 1];
                let dl = left.lower_bound_sq(p);
                let dr = right.lower_bound_sq(p);
                let (near, near_d, far, far_d) = if dl <= dr {
                    (left_index, dl, left_index + 1, dr)
                } else {
                    (left_index + 1, dr, left_index, dl)
                };
                if near_d <= threshold {
                    if far_d <= threshold {
                        stack[depth] = (far as u32, far_d);
                        depth += 1;
                    }
                    node = &self.nodes[near];
                    continue;
                }
            }
            // Pop the next subtree that can still hold a nearer (or equally near) triangle.
            let mut next = None;
            while depth > 0 {
                depth -= 1;
                let (index, d) = stack[depth];
                if d <= threshold {
                    next = Some(index);
                    break;
                }
            }
            match next {
                Some(index) => node = &self.nodes[index as usize],
                None => break,
            }
        }
        Nearest {
            leaf_index: best_index,
            closest: best,
        }
    }

    /// Calls `visit` with the leaf index and closest point of every triangle whose computed
    /// distance to `p` is at most `radius` (a build-time helper).
    pub(crate) fn within(&self, p: [f64; 3], radius: f64, mut visit: impl FnMut(u32, Closest)) {
        let radius_sq = radius * radius;
        // Each inner node pops one entry and pushes two, so the stack never holds more than the
        // depth plus one (at most 32, see STACK_DEPTH).
        let mut stack = [0u32; STACK_DEPTH];
        let mut depth = 1usize;
        while depth > 0 {
            depth -= 1;
            let node = &self.nodes[stack[depth] as usize];
            if node.lower_bound_sq(p) > radius_sq {
                continue;
            }
            if node.count > 0 {
                let first = node.first as usize;
                for leaf in first..first + node.count as usize {
                    let closest = self.triangles[leaf].closest(p);
                    if closest.distance_sq <= radius_sq {
                        visit(leaf as u32, closest);
                    }
                }
            } else {
                stack[depth] = node.first;
                stack[depth + 1] = node.first + 1;
                depth += 2;
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// SplitMix64, uniform in `[low, high)`.
    fn uniform(state: &mut u64, low: f64, high: f64) -> f64 {
        *state = state.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = *state;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        let unit = ((z ^ (z >> 31)) >> 11) as f64 / (1u64 << 53) as f64;
        low + (high - low) * unit
    }

    #[test]
    fn a_sketch_distance_is_within_the_tolerance_and_the_tolerance_is_tight_and_needed() {
        let mut state = 7;
        for scale in [0.5, 1.0, 3.0, 1e3] {
            let tolerance = sketch_tolerance_m(scale);
            let mut worst: f64 = 0.0;
            // The squared limit a query compares the sketch with: never exceeded at the
            // triangle's own distance, but exceeded somewhere without the tolerance.
            let (mut never_beyond, mut beyond_without_tolerance) = (true, false);
            for _ in 0..20_000 {
                // A triangle of 1 mm to 5 cm somewhere within `scale` of the origin, and a point
                // within 20 cm of it.
                let size = uniform(&mut state, 0.001, 0.05);
                let a: [f64; 3] = std::array::from_fn(|_| uniform(&mut state, -scale, scale));
                let corner = |state: &mut u64| -> [f64; 3] {
                    std::array::from_fn(|i| {
                        (a[i] + uniform(state, -size, size)).clamp(-scale, scale)
                    })
                };
                let (b, c) = (corner(&mut state), corner(&mut state));
                let p: [f64; 3] = std::array::from_fn(|i| a[i] + uniform(&mut state, -0.2, 0.2));
                let exact = closest_on(a, sub(b, a), sub(c, a), p).distance_sq.sqrt();
                let sketch = Sketch::new(a, b, c);
                let sketched = sketch.distance(p);
                worst = worst.max((sketched - exact).abs());
                // A query skips a triangle when its sketch is beyond the limit of the best
                // distance: with the triangle itself as the best, it must never be skipped.
                let sketched_sq = sketch.distance_sq(p);
                never_beyond &= sketched_sq <= sketch_limit_sq(exact, tolerance);
                beyond_without_tolerance |= sketched_sq > sketch_limit_sq(exact, 0.0);
            }
            assert!(worst <= tolerance, "scale {scale}: {worst} > {tolerance}");
            assert!(
                never_beyond,
                "scale {scale}: a sketch beyond the limit of its own triangle's distance"
            );
            // Not vacuous: without the tolerance, some sketch is beyond the limit.
            assert!(
                beyond_without_tolerance,
                "scale {scale}: the tolerance is never needed"
            );
            // Not vacuous: rounding to f32 does move the distances by a good part of it.
            assert!(
                worst >= tolerance / 20.0,
                "scale {scale}: {worst} vs {tolerance}"
            );
        }
    }
}
