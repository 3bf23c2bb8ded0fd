#![doc = include_str!("../README.md")]
//!
//! ## API
//!
//! The Ergonomic Workspace (EW) file format and exact queries on it at haptic rates.
//!
//! An EW is a closed, manifold, outward-oriented triangle mesh in the operator's shoulder frame
//! (`docs/ew-file-format.md`). [`EwFile`] reads, validates and writes the file;
//! [`ErgonomicWorkspace`] answers, for one point per haptic cycle and without allocating, whether
//! the point is inside, which surface point is closest, the (signed) distance and the outward
//! normal ([`Query`]). [`RotationalWorkspace`] is the per-axis box on the handle's rotation.
//!
//! The answers are exact (up to floating-point rounding): a bounding-volume hierarchy prunes
//! only subtrees that cannot hold the nearest triangle, and the inside test uses angle-weighted
//! pseudo-normals (Bærentzen and Aanæs 2005), which are exact on closed manifold meshes.
//!
//! # Examples
//!
//! ```
//! use ew_query::nalgebra::{Isometry3, Point3, Vector3};
//! use ew_query::{ErgonomicWorkspace, RotationalWorkspace, shapes};
//!
//! // A 20 cm cube in front of the shoulder stands in for a real EW here.
//! let (vertices, triangles) =
//!     shapes::axis_aligned_box(Point3::new(-0.1, 0.2, -0.3), Point3::new(0.1, 0.4, -0.1));
//! let ew = ErgonomicWorkspace::from_mesh(vertices, triangles)?;
//!
//! let q = ew.query(&Point3::new(0.0, 0.3, -0.2));
//! assert!(q.inside);
//! assert!((q.signed_distance_m + 0.1).abs() < 1e-12);
//!
//! let q = ew.query(&Point3::new(0.0, 0.5, -0.2)); // 10 cm in front of the +y face
//! assert!(!q.inside);
//! assert!((q.distance_m - 0.1).abs() < 1e-12);
//! assert!((q.closest_point - Point3::new(0.0, 0.4, -0.2)).norm() < 1e-12);
//! assert!((q.outward_normal.into_inner() - Vector3::y()).norm() < 1e-12);
//!
//! // The EW moves with the operator: place it in the device frame, nothing is rebuilt.
//! let device_from_shoulder = Isometry3::translation(0.0, -0.3, 0.2);
//! let q = ew.query_placed(&device_from_shoulder, &Point3::new(0.0, 0.0, 0.0));
//! assert!(q.inside);
//!
//! let rotational = RotationalWorkspace::symmetric_deg(15.0)?;
//! let r = rotational.check(&Vector3::new(20.0_f64.to_radians(), 0.0, 0.0));
//! assert!(!r.inside);
//! assert!((r.violation_rad.x - 5.0_f64.to_radians()).abs() < 1e-12);
//! # Ok::<(), ew_query::EwError>(())
//! ```

pub use nalgebra;

mod bvh;
mod error;
mod file;
mod grid;
mod mesh;
mod rotational;
pub mod shapes;
mod workspace;

pub use error::EwError;
pub use file::{
    EwFile, EwMetadata, FORMAT_NAME, FORMAT_VERSION, Fidelity, MAX_FILE_BYTES, checksum,
    checksum_string,
};
pub use grid::{
    BrickBuilder, BrickBuilderSettings, BrickLink, BuilderStep, DEFAULT_BRICK_BUDGET_BYTES,
    GridLevel, MAX_BATCH_BRICKS, MAX_BRICK_BUDGET_BYTES, MAX_LOOKAHEAD_CYCLES,
    MIN_BRICK_BUDGET_BYTES,
};
pub use mesh::{MAX_COORDINATE_M, MAX_TRIANGLES};
pub use rotational::{RotationalQuery, RotationalWorkspace};
pub use workspace::{
    Acceleration, BrickBudget, ErgonomicWorkspace, MAX_PREPARE_HALF_WIDTH_M,
    MAX_QUERY_COORDINATE_M, MotionPrefetch, Query, QueryCache,
};

/// The README's example, compiled and run as a doc test.
#[cfg(doctest)]
#[doc = include_str!("../README.md")]
struct ReadmeDoctests;
