//! The query structure: [`ErgonomicWorkspace`], its [`Query`] result and the warm-start
//! [`QueryCache`].

use std::sync::Arc;

use nalgebra::{Isometry3, Point3, Unit, Vector3};

use crate::bvh::Bvh;
use crate::grid::{
    BrickBuilder, BrickBuilderSettings, BrickLink, CandidateGrid, GridLevel, GridSides, LazyGrid,
    MAX_BRICK_BUDGET_BYTES, MIN_BRICK_BUDGET_BYTES, PrefetchPlan,
};
use crate::{EwError, EwFile, mesh};

/// Query points farther than this from the origin (in metres, on any axis) are rejected like
/// non-finite ones: no arm reaches there, and the bound keeps squared distances finite.
pub const MAX_QUERY_COORDINATE_M: f64 = 1.0e9;

/// The largest half width of the box that [`ErgonomicWorkspace::prepare_around`] builds at once
/// (metres): a bound on the time one call may take.
pub const MAX_PREPARE_HALF_WIDTH_M: f64 = 0.25;

/// Below this distance (metres) a query point counts as on the surface: it is inside (the EW is a
/// closed set), and the returned normal is the surface's pseudo-normal rather than the direction
/// to the point. The closest point recomputed from a triangle differs from a point on that
/// triangle by rounding (about 1e-16 m at EW scale) in an arbitrary direction, so the sign of
/// `(p − c) · n` alone called some vertices and edge midpoints outside.
const NORMAL_FROM_DIRECTION_MIN_M: f64 = 1.0e-12;

/// What [`ErgonomicWorkspace::from_mesh_with`] precomputes. Every choice gives the same answers,
/// bit for bit; they differ in build time, memory and query time.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
#[non_exhaustive]
pub enum Acceleration {
    /// The BVH only: builds in milliseconds (about 30 ms for 10k triangles) and answers a
    /// trajectory query in under a microsecond at the median. The default, right for tests, offline use
    /// and tools that build many workspaces.
    #[default]
    Bvh,
    /// The BVH plus exact candidate lists on grids around the surface: level 0 (cell = half the
    /// mean edge) over the band of about seven cells where the haptic loop spends its time, then
    /// levels of doubling cells, each over the next band outwards, to 10 cm beyond the bounding
    /// box ([`ErgonomicWorkspace::grid_levels`]). A cell whose list would exceed 128 triangles
    /// (near the middle of a concave hollow, where many triangles are about equally near) is
    /// split into eight, up to five times; the fifth split keeps lists of up to 4,096, which
    /// take a few microseconds to scan where the BVH takes tens. Points beyond the last level
    /// fall back to the BVH (on the default EW, no uniform point of the box + 10 cm does). A list
    /// holds only the triangles that can be nearest somewhere in its cell; a query skips most of
    /// them by per-candidate lower bounds, then by the distance to an f32 copy of the triangle,
    /// and reads the full record of the one or two that may win. Faster than the BVH at the
    /// median and at p99, slow to build (on scoped threads, one per core, all ended when the
    /// build returns) and large ([`ErgonomicWorkspace::acceleration_heap_bytes`]): figures in
    /// docs/BENCHMARKS.md#ew-query. Meshes under 256 triangles get no
    /// grid.
    BvhAndSurfaceGrid,
    /// The BVH plus the surface grid's level 0 (the band of about seven cells around the surface)
    /// with its lists built on demand, brick by brick (4 × 4 × 4 cells), by
    /// [`ErgonomicWorkspace::prepare_around`]: ready as fast as [`Acceleration::Bvh`], and as
    /// fast as [`Acceleration::BvhAndSurfaceGrid`] near the surface where it has been prepared.
    /// Lists are the full grid's level-0 lists, bit for bit; a point whose brick is not built
    /// yet, beyond the band, or in a cell whose list would exceed 128 triangles is answered by
    /// the BVH. The bricks held never take more than a byte budget
    /// ([`ErgonomicWorkspace::set_brick_budget_bytes`], default
    /// [`crate::DEFAULT_BRICK_BUDGET_BYTES`]; about 5 KB per brick of 16 mm on the default EW):
    /// when it is reached, the bricks farthest from the handle are released. A
    /// [`BrickBuilder`] on a thread of the caller's keeps them ahead of the handle
    /// ([`ErgonomicWorkspace::brick_builder`], [`ErgonomicWorkspace::receive_bricks`]). Meshes
    /// under 256 triangles get no grid.
    LazySurfaceGrid,
}

/// The lazy grid's brick budget and what it holds ([`ErgonomicWorkspace::brick_budget`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[non_exhaustive]
pub struct BrickBudget {
    /// The budget, bytes.
    pub budget_bytes: usize,
    /// The bytes the held bricks take (never above the budget).
    pub held_bytes: usize,
    /// Bricks held.
    pub held_bricks: usize,
}

/// The answer to one query; every field in the frame the point was given in.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Query {
    /// Whether the point is inside the EW or on its surface (the EW is a closed set).
    pub inside: bool,
    /// The point of the EW surface nearest to the query point.
    pub closest_point: Point3<f64>,
    /// Euclidean distance to `closest_point`, `>= 0`.
    pub distance_m: f64,
    /// `distance_m`, negated for points strictly inside.
    pub signed_distance_m: f64,
    /// Unit outward normal at the closest point. Off the surface it is the gradient of the signed
    /// distance (the direction from the closest point to the query point outside, the reverse
    /// inside), which equals the face normal in a face's interior and lies in the normal cone at
    /// edges and vertices. On the surface (within 1e-12 m) it is the angle-weighted pseudo-normal
    /// of the feature holding the closest point.
    pub outward_normal: Unit<Vector3<f64>>,
}

impl Query {
    /// The answer for a rejected (non-finite or absurdly far) point: not inside, and every
    /// number NaN so that it cannot be mistaken for a real answer downstream.
    fn invalid() -> Self {
        Query {
            inside: false,
            closest_point: Point3::new(f64::NAN, f64::NAN, f64::NAN),
            distance_m: f64::NAN,
            signed_distance_m: f64::NAN,
            outward_normal: Unit::new_unchecked(Vector3::new(f64::NAN, f64::NAN, f64::NAN)),
        }
    }

    /// Whether this is a real answer (the query point was finite and in range).
    #[must_use]
    pub fn is_valid(&self) -> bool {
        self.distance_m.is_finite()
    }

    /// The same answer expressed in another frame: `target_from_this` maps points of the frame
    /// the query was made in to the target frame.
    #[must_use]
    pub fn transformed(&self, target_from_this: &Isometry3<f64>) -> Self {
        Query {
            inside: self.inside,
            closest_point: target_from_this * self.closest_point,
            distance_m: self.distance_m,
            signed_distance_m: self.signed_distance_m,
            outward_normal: Unit::new_unchecked(
                target_from_this.rotation * self.outward_normal.into_inner(),
            ),
        }
    }
}

/// A warm-start hint for queries along a trajectory: the triangle nearest to the previous point.
///
/// Seeding the search with it tightens the pruning bound from the first step, which is what
/// makes consecutive queries of a haptic loop fast. The answer never depends on the hint: it is
/// the same, bit for bit, as a query without one (see [`ErgonomicWorkspace::query_cached`]).
/// A cache may be shared between workspaces; a hint that does not fit is ignored.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct QueryCache {
    last_leaf_index: Option<u32>,
    /// The previous point's coordinates (`f64::to_bits`, so that the cache stays `Eq`): the
    /// grid predicts the next points along the motion from it and asks the processor for what
    /// they will read (the grid's prefetch); no effect on any answer.
    last_point_bits: Option<[u64; 3]>,
    /// How far ahead that prefetch looks.
    motion_prefetch: MotionPrefetch,
}

/// What [`ErgonomicWorkspace::query_cached`] (full grid) asks the processor for along the
/// motion, without waiting for it: three steps ahead a cell's `starts` entry, two steps ahead its
/// list, one step ahead its candidates' triangle records and f32 copies, each stage asked for by
/// one query and read by the next. Never changes an answer, only its time.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
#[non_exhaustive]
pub enum MotionPrefetch {
    /// No prefetch ahead (the warm start stays).
    Off,
    /// One step ahead, the first two cache lines of the records of the two candidates nearest
    /// the cell's centre and the f32 copies of the first eight: the design of 2026-12-21, kept
    /// for the benches' comparison.
    TwoNearestRecords,
    /// One step ahead, the whole 256-byte records (four lines: the vertex and edge pseudo-normals
    /// too) and the f32 copies of the eight candidates nearest the cell's centre, the whole list
    /// for most level-0 cells (7.0 on average on the default EW): the path's slowest queries are
    /// those whose nearest triangle changes to one whose record is not in the caches. The
    /// default.
    #[default]
    EightNearestRecords,
}

impl MotionPrefetch {
    /// The grid's plan.
    fn plan(self) -> PrefetchPlan {
        match self {
            MotionPrefetch::Off => PrefetchPlan::OFF,
            MotionPrefetch::TwoNearestRecords => PrefetchPlan {
                records: 2,
                record_lines: 2,
                sketches: 8,
            },
            MotionPrefetch::EightNearestRecords => PrefetchPlan {
                records: 8,
                record_lines: 4,
                sketches: 8,
            },
        }
    }
}

impl QueryCache {
    /// An empty cache (the first query searches cold).
    #[must_use]
    pub fn new() -> Self {
        QueryCache::default()
    }

    /// An empty cache whose queries prefetch ahead as `motion_prefetch` says.
    #[must_use]
    pub fn with_motion_prefetch(motion_prefetch: MotionPrefetch) -> Self {
        QueryCache {
            motion_prefetch,
            ..QueryCache::default()
        }
    }

    /// Forgets the previous point and keeps the warm start: the next query predicts no motion
    /// (and prefetches nothing ahead). For a caller whose next point does not continue the last
    /// one (a jump, or two trajectories sharing a cache); the benches use it to measure the
    /// query without the prefetch. Answers never change.
    pub fn forget_position(&mut self) {
        self.last_point_bits = None;
    }

    /// The motion from the previous point to `p` (zero for the first): only where to prefetch.
    fn step_to(&self, p: [f64; 3]) -> [f64; 3] {
        self.last_point_bits.map_or([0.0; 3], |bits| {
            std::array::from_fn(|i| p[i] - f64::from_bits(bits[i]))
        })
    }
}

/// The Ergonomic Workspace prepared for exact queries: a closed, manifold, outward-oriented
/// triangle mesh in the operator's shoulder frame and a bounding-volume hierarchy over it.
///
/// Built once; queries allocate nothing, lock nothing and do no I/O, and the structure is
/// `Send + Sync`, so one instance can serve several threads.
///
/// The inside test uses the angle-weighted pseudo-normals of Bærentzen and Aanæs, "Signed
/// distance computation using the angle weighted pseudonormal", IEEE TVCG 11(3), 2005: the sign
/// of `(p − c) · n` with `c` the closest point and `n` the pseudo-normal of the face, edge or
/// vertex holding `c` is exact for closed manifold meshes.
#[derive(Clone, Debug)]
pub struct ErgonomicWorkspace {
    vertices: Vec<Point3<f64>>,
    triangles: Vec<[u32; 3]>,
    /// Shared with a [`BrickBuilder`] (read-only).
    pub(crate) bvh: Arc<Bvh>,
    /// Exact candidate lists near the surface (`None` for small meshes).
    grid: Option<CandidateGrid>,
    /// One byte per cell of the grid's levels over bands: whether it lies wholly on one side
    /// (for [`ErgonomicWorkspace::inside_cached`]).
    grid_sides: Option<GridSides>,
    /// Level 0's lists built on demand ([`Acceleration::LazySurfaceGrid`]).
    lazy: Option<LazyGrid>,
    aabb_min: Point3<f64>,
    aabb_max: Point3<f64>,
    volume_m3: f64,
    /// [`crate::checksum`] of the mesh, computed once at construction.
    checksum: u64,
}

fn to_array(v: &Vector3<f64>) -> [f64; 3] {
    [v.x, v.y, v.z]
}

/// Unit pseudo-normals per triangle: face, vertices a, b, c (angle weighted), edges ab, bc, ca.
fn pseudo_normals(
    vertices: &[Point3<f64>],
    triangles: &[[u32; 3]],
    neighbors: &[[u32; 3]],
) -> Vec<[[f64; 3]; 7]> {
    let face: Vec<Vector3<f64>> = triangles
        .iter()
        .map(|t| {
            let (a, b, c) = (
                vertices[t[0] as usize],
                vertices[t[1] as usize],
                vertices[t[2] as usize],
            );
            let n = (b - a).cross(&(c - a));
            // Validation rejected zero-area triangles, so the normal exists.
            n.try_normalize(0.0).unwrap_or_else(Vector3::z)
        })
        .collect();
    let mut vertex = vec![Vector3::zeros(); vertices.len()];
    for (t, tri) in triangles.iter().enumerate() {
        for i in 0..3 {
            let p = vertices[tri[i] as usize];
            let u = vertices[tri[(i + 1) % 3] as usize] - p;
            let w = vertices[tri[(i + 2) % 3] as usize] - p;
            let angle = u.cross(&w).norm().atan2(u.dot(&w));
            vertex[tri[i] as usize] += face[t] * angle;
        }
    }
    let vertex: Vec<Vector3<f64>> = vertex
        .iter()
        .map(|n| n.try_normalize(0.0).unwrap_or_else(Vector3::z))
        .collect();
    triangles
        .iter()
        .enumerate()
        .map(|(t, tri)| {
            let edge = |i: usize| {
                let n = face[t] + face[neighbors[t][i] as usize];
                // Two faces of a consistently oriented manifold never cancel exactly unless the
                // surface folds back onto itself; fall back to the face normal then.
                to_array(&n.try_normalize(0.0).unwrap_or(face[t]))
            };
            [
                to_array(&face[t]),
                to_array(&vertex[tri[0] as usize]),
                to_array(&vertex[tri[1] as usize]),
                to_array(&vertex[tri[2] as usize]),
                edge(0),
                edge(1),
                edge(2),
            ]
        })
        .collect()
}

fn point_is_acceptable(p: &Point3<f64>) -> bool {
    p.iter()
        .all(|c| c.is_finite() && c.abs() <= MAX_QUERY_COORDINATE_M)
}

impl ErgonomicWorkspace {
    /// Validates a mesh (see [`EwFile::validate`] for the rules) and builds the query structure.
    ///
    /// `vertices` are in the operator's shoulder frame, metres; `triangles` are zero-based,
    /// counter-clockwise seen from outside.
    ///
    /// # Errors
    ///
    /// The first validation failure: non-finite or out-of-range coordinates, bad indices,
    /// degenerate triangles, an open, non-manifold or inconsistently oriented surface, isolated
    /// vertices, or a component that faces inward.
    pub fn from_mesh(
        vertices: Vec<Point3<f64>>,
        triangles: Vec<[u32; 3]>,
    ) -> Result<Self, EwError> {
        ErgonomicWorkspace::from_mesh_with(vertices, triangles, Acceleration::Bvh)
    }

    /// As [`ErgonomicWorkspace::from_mesh`], choosing what to precompute.
    ///
    /// # Errors
    ///
    /// As [`ErgonomicWorkspace::from_mesh`].
    pub fn from_mesh_with(
        vertices: Vec<Point3<f64>>,
        triangles: Vec<[u32; 3]>,
        acceleration: Acceleration,
    ) -> Result<Self, EwError> {
        let topology = mesh::validate(&vertices, &triangles)?;
        let normals = pseudo_normals(&vertices, &triangles, &topology.neighbors);
        let bvh = Arc::new(Bvh::build(&vertices, &triangles, &normals));
        let mut aabb_min = vertices[0];
        let mut aabb_max = vertices[0];
        for p in &vertices {
            aabb_min = aabb_min.inf(p);
            aabb_max = aabb_max.sup(p);
        }
        let volume_m3 = mesh::enclosed_volume_m3(&vertices, &triangles);
        let checksum = crate::file::checksum(&vertices, &triangles);
        let edge_sum: f64 = triangles
            .iter()
            .map(|t| {
                (0..3)
                    .map(|i| (vertices[t[(i + 1) % 3] as usize] - vertices[t[i] as usize]).norm())
                    .sum::<f64>()
            })
            .sum();
        let mean_edge_m = edge_sum / (3 * triangles.len()) as f64;
        let (min, max) = (
            [aabb_min.x, aabb_min.y, aabb_min.z],
            [aabb_max.x, aabb_max.y, aabb_max.z],
        );
        let (grid, lazy) = match acceleration {
            Acceleration::Bvh => (None, None),
            Acceleration::BvhAndSurfaceGrid => {
                (CandidateGrid::build(&bvh, mean_edge_m, min, max), None)
            }
            Acceleration::LazySurfaceGrid => (None, LazyGrid::new(&bvh, mean_edge_m, min, max)),
        };
        let grid_sides = grid.as_ref().map(|grid| GridSides::new(grid, &bvh));
        Ok(ErgonomicWorkspace {
            vertices,
            triangles,
            bvh,
            grid,
            grid_sides,
            lazy,
            aabb_min,
            aabb_max,
            volume_m3,
            checksum,
        })
    }

    /// Builds the query structure from a file's mesh.
    ///
    /// # Errors
    ///
    /// As [`ErgonomicWorkspace::from_mesh`] (a file read with [`EwFile::read`] has already passed).
    pub fn from_file(file: &EwFile) -> Result<Self, EwError> {
        ErgonomicWorkspace::from_mesh(file.vertices.clone(), file.triangles.clone())
    }

    /// As [`ErgonomicWorkspace::from_file`], choosing what to precompute (for the haptic loop:
    /// [`Acceleration::BvhAndSurfaceGrid`]).
    ///
    /// # Errors
    ///
    /// As [`ErgonomicWorkspace::from_mesh`].
    pub fn from_file_with(file: &EwFile, acceleration: Acceleration) -> Result<Self, EwError> {
        ErgonomicWorkspace::from_mesh_with(
            file.vertices.clone(),
            file.triangles.clone(),
            acceleration,
        )
    }

    /// What was precomputed: [`Acceleration::BvhAndSurfaceGrid`] or
    /// [`Acceleration::LazySurfaceGrid`] only when a grid was built (or can be).
    #[must_use]
    pub fn acceleration(&self) -> Acceleration {
        if self.grid.is_some() {
            Acceleration::BvhAndSurfaceGrid
        } else if self.lazy.is_some() {
            Acceleration::LazySurfaceGrid
        } else {
            Acceleration::Bvh
        }
    }

    /// With [`Acceleration::LazySurfaceGrid`], builds on the calling thread the candidate lists
    /// of up to `max_bricks` bricks not held yet that meet the cube of half edge `half_width_m`
    /// around `p_in_shoulder`, the brick holding the point first; returns how many it installed
    /// (0 with another acceleration, for a rejected point, or when all were held). Answers never
    /// change, only the time queries take there. When the brick budget is reached, the held
    /// brick farthest from the point is released (and freed here) for each new one, as long as
    /// it is farther than the new one; else the call stops.
    ///
    /// It allocates and takes milliseconds per brick on the default EW (4 × 4 × 4 cells of half
    /// the mean edge; docs/BENCHMARKS.md#ew-query): for start-up (a few centimetres around the
    /// handle's first position) and tests. In the haptic loop, a [`BrickBuilder`] on another
    /// thread builds them instead and [`ErgonomicWorkspace::receive_bricks`] installs them.
    /// `half_width_m` is clamped to 0..=[`MAX_PREPARE_HALF_WIDTH_M`].
    pub fn prepare_around(
        &mut self,
        p_in_shoulder: &Point3<f64>,
        half_width_m: f64,
        max_bricks: usize,
    ) -> usize {
        let Some(lazy) = &mut self.lazy else {
            return 0;
        };
        if !point_is_acceptable(p_in_shoulder) || half_width_m.is_nan() {
            return 0;
        }
        lazy.prepare_around(
            &self.bvh,
            [p_in_shoulder.x, p_in_shoulder.y, p_in_shoulder.z],
            half_width_m.clamp(0.0, MAX_PREPARE_HALF_WIDTH_M),
            max_bricks,
        )
    }

    /// Sets the byte budget of the lazy grid's bricks ([`Acceleration::LazySurfaceGrid`]; no
    /// effect with another acceleration). Held bricks beyond it are released (and freed here),
    /// the farthest from `centre_in_shoulder` first. Set it before
    /// [`ErgonomicWorkspace::brick_builder`]: the builder plans with the budget it was made with.
    ///
    /// # Errors
    ///
    /// [`EwError::BrickBudget`] when `bytes` is outside
    /// [`MIN_BRICK_BUDGET_BYTES`]`..=`[`MAX_BRICK_BUDGET_BYTES`].
    pub fn set_brick_budget_bytes(
        &mut self,
        bytes: usize,
        centre_in_shoulder: &Point3<f64>,
    ) -> Result<(), EwError> {
        if !(MIN_BRICK_BUDGET_BYTES..=MAX_BRICK_BUDGET_BYTES).contains(&bytes) {
            return Err(EwError::BrickBudget {
                bytes,
                min: MIN_BRICK_BUDGET_BYTES,
                max: MAX_BRICK_BUDGET_BYTES,
            });
        }
        if let Some(lazy) = &mut self.lazy {
            let c = centre_in_shoulder;
            lazy.set_budget_bytes(bytes, [c.x, c.y, c.z]);
        }
        Ok(())
    }

    /// The lazy grid's brick budget and the bytes its held bricks take (each brick's record and
    /// candidates, as [`ErgonomicWorkspace::set_brick_budget_bytes`] counts them), and how many
    /// bricks it holds; `None` without a lazy grid.
    #[must_use]
    pub fn brick_budget(&self) -> Option<BrickBudget> {
        self.lazy.as_ref().map(|lazy| BrickBudget {
            budget_bytes: lazy.budget_bytes(),
            held_bytes: lazy.held_bytes(),
            held_bricks: lazy.held_bricks(),
        })
    }

    /// The two ends of a builder that keeps the lazy grid's bricks ahead of the handle
    /// ([`Acceleration::LazySurfaceGrid`]; `None` with another acceleration). The
    /// [`BrickBuilder`] shares the BVH and knows the bricks held now; run its
    /// [`BrickBuilder::work`] on a thread of your own. The loop keeps the [`BrickLink`] and,
    /// once a cycle between two queries, calls [`BrickLink::observe`] with the handle's position
    /// and [`ErgonomicWorkspace::receive_bricks`].
    ///
    /// # Errors
    ///
    /// [`EwError::BrickBuilderSetting`] for a setting out of range.
    pub fn brick_builder(
        &self,
        settings: BrickBuilderSettings,
    ) -> Result<Option<(BrickBuilder, BrickLink)>, EwError> {
        settings.validate()?;
        Ok(self
            .lazy
            .as_ref()
            .map(|lazy| BrickBuilder::new(Arc::clone(&self.bvh), lazy, settings, self.checksum)))
    }

    /// Installs the bricks a [`BrickBuilder`] handed over and hands back the ones it released
    /// (they are freed on the builder's thread); returns how many it installed. Real-time safe:
    /// one `try_lock` per mailbox (a busy one is tried again next call), no allocation, no
    /// freeing, no waiting. A link made for another workspace installs nothing.
    pub fn receive_bricks(&mut self, link: &mut BrickLink) -> usize {
        let Some(lazy) = &mut self.lazy else {
            return 0;
        };
        if link.key != (self.checksum, lazy.layout().brick_count()) {
            return 0;
        }
        link.receive(lazy)
    }

    /// Everything about one point in the shoulder frame: inside, closest point, distances and
    /// the outward normal. Allocates nothing.
    ///
    /// A non-finite point, or one beyond [`MAX_QUERY_COORDINATE_M`], gives a [`Query`] with
    /// `inside == false` and NaN numbers ([`Query::is_valid`] is false); use
    /// [`ErgonomicWorkspace::try_query`] to get an error instead.
    #[must_use]
    pub fn query(&self, p_in_shoulder: &Point3<f64>) -> Query {
        self.query_hinted(p_in_shoulder, u32::MAX, [0.0; 3], PrefetchPlan::OFF)
            .0
    }

    /// As [`ErgonomicWorkspace::query`], seeded with and updating a warm-start hint. The result
    /// is identical to `query` for every point; only the time differs.
    #[must_use]
    pub fn query_cached(&self, p_in_shoulder: &Point3<f64>, cache: &mut QueryCache) -> Query {
        let hint = cache.last_leaf_index.unwrap_or(u32::MAX);
        let p = [p_in_shoulder.x, p_in_shoulder.y, p_in_shoulder.z];
        let step_m = cache.step_to(p);
        let plan = cache.motion_prefetch.plan();
        let (query, leaf) = self.query_hinted(p_in_shoulder, hint, step_m, plan);
        if leaf != u32::MAX {
            cache.last_leaf_index = Some(leaf);
            cache.last_point_bits = Some(p.map(f64::to_bits));
        }
        query
    }

    /// As [`ErgonomicWorkspace::query`], but a non-finite or out-of-range point is an error.
    ///
    /// # Errors
    ///
    /// [`EwError::BadPoint`] for a non-finite point or one beyond [`MAX_QUERY_COORDINATE_M`].
    pub fn try_query(&self, p_in_shoulder: &Point3<f64>) -> Result<Query, EwError> {
        if !point_is_acceptable(p_in_shoulder) {
            return Err(EwError::BadPoint {
                x: p_in_shoulder.x,
                y: p_in_shoulder.y,
                z: p_in_shoulder.z,
                limit_m: MAX_QUERY_COORDINATE_M,
            });
        }
        Ok(self.query(p_in_shoulder))
    }

    /// The query for a point given in the leader device's frame, with the EW placed by
    /// `device_from_shoulder` (which may change every cycle; nothing is rebuilt). The result is
    /// in the device frame.
    #[must_use]
    pub fn query_placed(
        &self,
        device_from_shoulder: &Isometry3<f64>,
        p_in_device: &Point3<f64>,
    ) -> Query {
        let p_in_shoulder = device_from_shoulder.inverse_transform_point(p_in_device);
        self.query(&p_in_shoulder).transformed(device_from_shoulder)
    }

    /// As [`ErgonomicWorkspace::query_placed`] with a warm-start hint.
    #[must_use]
    pub fn query_placed_cached(
        &self,
        device_from_shoulder: &Isometry3<f64>,
        p_in_device: &Point3<f64>,
        cache: &mut QueryCache,
    ) -> Query {
        let p_in_shoulder = device_from_shoulder.inverse_transform_point(p_in_device);
        self.query_cached(&p_in_shoulder, cache)
            .transformed(device_from_shoulder)
    }

    /// Queries many points (offline use); consecutive points share a warm-start hint.
    ///
    /// # Errors
    ///
    /// [`EwError::BatchLength`] when `out` is not as long as `points` (nothing is written then).
    pub fn query_batch(&self, points: &[Point3<f64>], out: &mut [Query]) -> Result<(), EwError> {
        if points.len() != out.len() {
            return Err(EwError::BatchLength {
                points: points.len(),
                outputs: out.len(),
            });
        }
        let mut cache = QueryCache::new();
        for (p, slot) in points.iter().zip(out.iter_mut()) {
            *slot = self.query_cached(p, &mut cache);
        }
        Ok(())
    }

    /// Whether the point is inside the EW or on its surface: the same as `query(p).inside`,
    /// through [`ErgonomicWorkspace::inside_cached`]'s shortcuts.
    #[must_use]
    pub fn inside(&self, p: &Point3<f64>) -> bool {
        self.inside_cached(p, &mut QueryCache::new())
    }

    /// The inside test alone, for a loop that needs only the mode: the same answer as
    /// `query_cached(p, cache).inside`, bit for bit, for every point. A point outside the mesh's
    /// bounding box is outside without a search; a point in a cell that lies wholly on one side
    /// of the surface (about 3.8 mm or more from it at level 0 on the default EW) is answered by
    /// one byte of that cell: with [`Acceleration::BvhAndSurfaceGrid`], the finest level over a
    /// band with a list there (computed at the build), with [`Acceleration::LazySurfaceGrid`],
    /// a prepared cell; elsewhere the full query answers (and updates the warm start). A
    /// rejected point is not inside.
    #[must_use]
    pub fn inside_cached(&self, p_in_shoulder: &Point3<f64>, cache: &mut QueryCache) -> bool {
        if !point_is_acceptable(p_in_shoulder) {
            return false;
        }
        // Beyond the box by more than the on-surface distance: no point of the closed set is
        // that near.
        let p = p_in_shoulder;
        let margin = 2.0 * NORMAL_FROM_DIRECTION_MIN_M;
        let (low, high) = (
            self.aabb_min.coords.add_scalar(-margin),
            self.aabb_max.coords.add_scalar(margin),
        );
        if p.x < low.x || p.y < low.y || p.z < low.z || p.x > high.x || p.y > high.y || p.z > high.z
        {
            return false;
        }
        let pa = [p.x, p.y, p.z];
        let side = if let (Some(grid), Some(sides)) = (&self.grid, &self.grid_sides) {
            sides.side(
                grid,
                &self.bvh,
                pa,
                cache.step_to(pa),
                cache.motion_prefetch.plan(),
            )
        } else {
            self.lazy.as_ref().and_then(|lazy| lazy.side(pa))
        };
        if let Some(side) = side {
            // The position only, so that the next full query predicts the motion from here.
            cache.last_point_bits = Some(pa.map(f64::to_bits));
            return side;
        }
        self.query_cached(p_in_shoulder, cache).inside
    }

    /// The nearest point of the EW surface.
    #[must_use]
    pub fn closest_point(&self, p: &Point3<f64>) -> Point3<f64> {
        self.query(p).closest_point
    }

    /// Distance to the EW surface (`>= 0`).
    #[must_use]
    pub fn distance(&self, p: &Point3<f64>) -> f64 {
        self.query(p).distance_m
    }

    /// Signed distance to the EW surface, negative inside.
    #[must_use]
    pub fn signed_distance(&self, p: &Point3<f64>) -> f64 {
        self.query(p).signed_distance_m
    }

    /// The mesh's vertices (shoulder frame, metres).
    #[must_use]
    pub fn vertices(&self) -> &[Point3<f64>] {
        &self.vertices
    }

    /// The mesh's triangles (counter-clockwise seen from outside).
    #[must_use]
    pub fn triangles(&self) -> &[[u32; 3]] {
        &self.triangles
    }

    /// The axis-aligned bounding box `(min, max)` of the mesh in the shoulder frame.
    #[must_use]
    pub fn aabb(&self) -> (Point3<f64>, Point3<f64>) {
        (self.aabb_min, self.aabb_max)
    }

    /// The volume enclosed by the mesh in cubic metres.
    #[must_use]
    pub fn volume_m3(&self) -> f64 {
        self.volume_m3
    }

    /// The mesh's FNV-1a checksum ([`crate::checksum`], the number an EW file's `checksum`
    /// field writes in hex), computed once at construction: two workspaces with the same
    /// checksum hold the same mesh and give the same answers, wherever they live in memory, so
    /// a cache of answers can be keyed by it.
    #[must_use]
    pub fn checksum(&self) -> u64 {
        self.checksum
    }

    /// Heap bytes of the query structures (the BVH with its triangle records, pseudo-normals
    /// included, and the grid's levels when there are any), for sizing a real-time process; the
    /// mesh itself is not counted.
    #[must_use]
    pub fn acceleration_heap_bytes(&self) -> usize {
        self.bvh.heap_bytes()
            + self.grid.as_ref().map_or(0, CandidateGrid::heap_bytes)
            + self.grid_sides.as_ref().map_or(0, GridSides::heap_bytes)
            + self.lazy.as_ref().map_or(0, LazyGrid::heap_bytes)
    }

    /// The levels of the grid, finest first (empty without one): a diagnostic for sizing
    /// a real-time process and for the benchmarks.
    #[must_use]
    pub fn grid_levels(&self) -> Vec<GridLevel> {
        if let Some(lazy) = &self.lazy {
            return vec![lazy.level()];
        }
        self.grid
            .as_ref()
            .map_or_else(Vec::new, |grid| grid.levels().collect())
    }

    /// Which level of the grid answers a query at `p_in_shoulder` from its candidate lists, as an
    /// index into [`ErgonomicWorkspace::grid_levels`]; `None` when the BVH answers: without a grid
    /// ([`Acceleration::Bvh`]), for rejected points, and for points beyond every level or in
    /// cells left to the BVH. A diagnostic (the answer is the same either way); the benchmarks
    /// use it to split latencies, the tests to check that every kind of level is compared with
    /// brute force.
    #[must_use]
    pub fn answering_grid_level(&self, p_in_shoulder: &Point3<f64>) -> Option<usize> {
        if !point_is_acceptable(p_in_shoulder) {
            return None;
        }
        let p = [p_in_shoulder.x, p_in_shoulder.y, p_in_shoulder.z];
        if let Some(lazy) = &self.lazy {
            return lazy.nearest(&self.bvh, p, u32::MAX).map(|_| 0);
        }
        self.grid
            .as_ref()
            .and_then(|grid| grid.answering_level(&self.bvh, p))
    }

    /// Returns the query and the leaf index of the nearest triangle (`u32::MAX` if rejected).
    #[inline]
    /// `step_m`, the motion since the previous query (zero when unknown), and `plan`
    /// ([`MotionPrefetch`]) only tell the grid what to prefetch.
    fn query_hinted(
        &self,
        p: &Point3<f64>,
        hint: u32,
        step_m: [f64; 3],
        plan: PrefetchPlan,
    ) -> (Query, u32) {
        if !point_is_acceptable(p) {
            return (Query::invalid(), u32::MAX);
        }
        let pa = [p.x, p.y, p.z];
        let from_grid = if let Some(grid) = &self.grid {
            grid.nearest_moving(&self.bvh, pa, hint, step_m, plan)
        } else if let Some(lazy) = &self.lazy {
            lazy.nearest(&self.bvh, pa, hint)
        } else {
            None
        };
        let nearest = match from_grid {
            Some(nearest) => nearest,
            None => self.bvh.nearest(pa, hint),
        };
        let leaf = nearest.leaf_index as usize;
        let triangle = &self.bvh.triangles[leaf];
        let c = triangle.point(nearest.closest.v, nearest.closest.w);
        let closest_point = Point3::new(c[0], c[1], c[2]);
        let diff = p - closest_point;
        let distance_m = nearest.closest.distance_sq.sqrt();
        let n = triangle.normal(nearest.closest.feature);
        let pseudo_normal = Vector3::new(n[0], n[1], n[2]);
        let inside = diff.dot(&pseudo_normal) <= 0.0 || distance_m <= NORMAL_FROM_DIRECTION_MIN_M;
        let outward = if distance_m > NORMAL_FROM_DIRECTION_MIN_M {
            let direction = diff / distance_m;
            if inside { -direction } else { direction }
        } else {
            pseudo_normal
        };
        let query = Query {
            inside,
            closest_point,
            distance_m,
            signed_distance_m: if inside { 0.0 - distance_m } else { distance_m },
            // Both candidates are unit vectors already (to rounding).
            outward_normal: Unit::new_unchecked(outward),
        };
        (query, nearest.leaf_index)
    }

    /// The index (into [`ErgonomicWorkspace::triangles`]) of the triangle holding the closest
    /// point, for diagnostics and display; `None` for a rejected point. Ties between equally near
    /// triangles are broken the same way on every call.
    #[must_use]
    pub fn nearest_triangle(&self, p: &Point3<f64>) -> Option<usize> {
        if !point_is_acceptable(p) {
            return None;
        }
        let nearest = self.bvh.nearest([p.x, p.y, p.z], u32::MAX);
        Some(self.bvh.original[nearest.leaf_index as usize] as usize)
    }
}
