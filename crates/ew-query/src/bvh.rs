//! The acceleration structure: a flattened bounding-volume hierarchy over the triangles with an
//! exact point–triangle distance, traversed nearest child first with a fixed-size stack.
//!
//! Exactness does not depend on the traversal order or on a warm-start hint: a subtree is skipped
//! only when a lower bound on its distance (box and slab) exceeds the best triangle found so far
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

/// Which part of a triangle holds the closest point. The discriminant indexes
/// [`Bvh::pseudo_normals`].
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
/// (2005), section 5.1.5, with the three edge dot products precomputed.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Triangle {
    pub(crate) a: [f64; 3],
    pub(crate) ab: [f64; 3],
    pub(crate) ac: [f64; 3],
    ab_ab: f64,
    ab_ac: f64,
    ac_ac: f64,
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
    pub(crate) fn new(a: [f64; 3], b: [f64; 3], c: [f64; 3]) -> Self {
        let ab = sub(b, a);
        let ac = sub(c, a);
        Triangle {
            a,
            ab,
            ac,
            ab_ab: dot(ab, ab),
            ab_ac: dot(ab, ac),
            ac_ac: dot(ac, ac),
        }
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

    /// Exact closest point of the triangle to `p` (Ericson's Voronoi-region test).
    #[inline(always)]
    pub(crate) fn closest(&self, p: [f64; 3]) -> Closest {
        let ap = sub(p, self.a);
        let d1 = dot(self.ab, ap);
        let d2 = dot(self.ac, ap);
        let (v, w, feature) = if d1 <= 0.0 && d2 <= 0.0 {
            (0.0, 0.0, Feature::VertexA)
        } else {
            // bp = ap - ab and cp = ap - ac, so the other dot products follow from d1, d2.
            let d3 = d1 - self.ab_ab;
            let d4 = d2 - self.ab_ac;
            let d5 = d1 - self.ab_ac;
            let d6 = d2 - self.ac_ac;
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
        let q = self.point(v, w);
        let d = sub(p, q);
        Closest {
            distance_sq: dot(d, d),
            v,
            w,
            feature,
        }
    }
}

/// A node of the flattened tree, one cache line. Inner nodes (`count == 0`) have their two
/// children at `first` and `first + 1`; leaves hold triangles `first .. first + count` in leaf
/// order.
///
/// Two lower bounds on the distance from a point to any triangle below the node are stored: the
/// bounding box (f32, rounded outward, so it still contains every vertex), and a slab
/// `lo <= n · x <= hi` along the node's mean normal (zero where the triangles face too many ways
/// to make it useful). Near-planar leaves have very thin slabs, which is what prunes the leaves
/// next to the closest one: the ball around a query point touches the surface only there.
#[derive(Clone, Copy, Debug)]
#[repr(C, align(64))]
pub(crate) struct Node {
    min: [f32; 3],
    max: [f32; 3],
    normal: [f32; 3],
    slab_lo: f32,
    slab_hi: f32,
    first: u32,
    count: u32,
}

/// `|n|` of an f32-rounded unit normal is within `1 ± 2^-23`; dividing the slab distance by it
/// is replaced by this safe factor.
const SLAB_SCALE: f64 = 1.0 - 2.5e-7;

/// Largest f32 not above `x` (finite `x` within f32 range).
fn f32_down(x: f64) -> f32 {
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

impl Node {
    const EMPTY: Node = Node {
        min: [0.0; 3],
        max: [0.0; 3],
        normal: [0.0; 3],
        slab_lo: 0.0,
        slab_hi: 0.0,
        first: 0,
        count: 0,
    };

    /// A lower bound on the squared distance from `p` to the node's triangles.
    #[inline(always)]
    fn lower_bound_sq(&self, p: [f64; 3]) -> f64 {
        let dx = (f64::from(self.min[0]) - p[0])
            .max(p[0] - f64::from(self.max[0]))
            .max(0.0);
        let dy = (f64::from(self.min[1]) - p[1])
            .max(p[1] - f64::from(self.max[1]))
            .max(0.0);
        let dz = (f64::from(self.min[2]) - p[2])
            .max(p[2] - f64::from(self.max[2]))
            .max(0.0);
        let s = f64::from(self.normal[0]) * p[0]
            + f64::from(self.normal[1]) * p[1]
            + f64::from(self.normal[2]) * p[2];
        let slab = (f64::from(self.slab_lo) - s)
            .max(s - f64::from(self.slab_hi))
            .max(0.0)
            * SLAB_SCALE;
        (dx * dx + dy * dy + dz * dz).max(slab * slab)
    }
}

/// The mean-normal slab of a set of triangles: the unit normal rounded to f32 and the range of
/// `n · v` over their vertices, rounded outward. A zero normal (no pruning) when the normals
/// cancel so much that the slab would be no thinner than the box.
fn slab(triangles: &[u32], corner: &impl Fn(usize, usize) -> [f64; 3]) -> ([f32; 3], f32, f32) {
    let mut sum = [0.0f64; 3];
    let mut total = 0.0;
    for &t in triangles {
        let (a, b, c) = (
            corner(t as usize, 0),
            corner(t as usize, 1),
            corner(t as usize, 2),
        );
        let (u, v) = (sub(b, a), sub(c, a));
        let n = [
            u[1] * v[2] - u[2] * v[1],
            u[2] * v[0] - u[0] * v[2],
            u[0] * v[1] - u[1] * v[0],
        ];
        for axis in 0..3 {
            sum[axis] += n[axis];
        }
        total += dot(n, n).sqrt();
    }
    let length = dot(sum, sum).sqrt();
    if length.partial_cmp(&(0.5 * total)) != Some(std::cmp::Ordering::Greater) {
        return ([0.0; 3], 0.0, 0.0);
    }
    let normal = sum.map(|x| (x / length) as f32);
    let n = normal.map(f64::from);
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for &t in triangles {
        for i in 0..3 {
            let s = dot(n, corner(t as usize, i));
            lo = lo.min(s);
            hi = hi.max(s);
        }
    }
    (normal, f32_down(lo), f32_up(hi))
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
    /// Original triangle index of each leaf-order triangle.
    pub(crate) original: Vec<u32>,
    /// Unit pseudo-normals per leaf-order triangle, indexed by [`Feature`].
    pub(crate) pseudo_normals: Vec<[[f64; 3]; 7]>,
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
            let mut min = [f64::INFINITY; 3];
            let mut max = [f64::NEG_INFINITY; 3];
            let mut cmin = [f64::INFINITY; 3];
            let mut cmax = [f64::NEG_INFINITY; 3];
            for &t in &order[start..end] {
                for i in 0..3 {
                    let p = corner(t as usize, i);
                    for axis in 0..3 {
                        min[axis] = min[axis].min(p[axis]);
                        max[axis] = max[axis].max(p[axis]);
                    }
                }
                let c = centroids[t as usize];
                for axis in 0..3 {
                    cmin[axis] = cmin[axis].min(c[axis]);
                    cmax[axis] = cmax[axis].max(c[axis]);
                }
            }
            nodes[node].min = min.map(f32_down);
            nodes[node].max = max.map(f32_up);
            let (normal, slab_lo, slab_hi) = slab(&order[start..end], &corner);
            nodes[node].normal = normal;
            nodes[node].slab_lo = slab_lo;
            nodes[node].slab_hi = slab_hi;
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
        let prepared = order
            .iter()
            .map(|&t| {
                Triangle::new(
                    corner(t as usize, 0),
                    corner(t as usize, 1),
                    corner(t as usize, 2),
                )
            })
            .collect();
        let normals = order.iter().map(|&t| pseudo_normals[t as usize]).collect();
        let scale = vertices
            .iter()
            .flat_map(|p| p.iter().map(|c| c.abs()))
            .fold(0.0, f64::max);
        Bvh {
            nodes,
            triangles: prepared,
            original: order,
            pseudo_normals: normals,
            scale,
        }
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

    /// Appends the leaf indices of every triangle whose computed distance to `p` is at most
    /// `radius` (build-time helper; allocates).
    pub(crate) fn within(&self, p: [f64; 3], radius: f64, out: &mut Vec<u32>) {
        let radius_sq = radius * radius;
        let mut stack = vec![0u32];
        while let Some(index) = stack.pop() {
            let node = &self.nodes[index as usize];
            if node.lower_bound_sq(p) > radius_sq {
                continue;
            }
            if node.count > 0 {
                let first = node.first as usize;
                for leaf in first..first + node.count as usize {
                    if self.triangles[leaf].closest(p).distance_sq <= radius_sq {
                        out.push(leaf as u32);
                    }
                }
            } else {
                stack.push(node.first);
                stack.push(node.first + 1);
            }
        }
    }
}
