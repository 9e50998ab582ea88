//! Shape diameter function (SDF) of a triangle mesh.
//!
//! The SDF of a surface point is the robust mean length of the rays cast from it into the
//! object inside a cone around the inward normal (Shapira, Shamir, Cohen-Or, "Consistent
//! mesh partitioning and skeletonisation using the shape diameter function", The Visual
//! Computer 24, 2008). This crate follows CGAL 5.5.1's `Surface_mesh_segmentation`
//! (`internal/SDF_calculation.h`, `internal/Disk_samplers.h`) call by call:
//!
//! * [`cone`]: ray directions from CGAL's default Vogel disk sampler (radius `i / n`,
//!   angle `i (3 - sqrt 5) pi`, every ray weight 1) lifted onto a cone of opening
//!   `cone_angle` around the axis;
//! * [`bvh`]: a binned-SAH bounding volume hierarchy answering closest-hit queries
//!   (any [`Tracer`] will do: with the cargo feature `embree`, [`embree::EmbreeScene`]
//!   casts the same rays through Embree 3);
//! * a ray counts only when its closest hit sees the ray from the inside of the mesh
//!   (`dot(dir, n_hit) > 0`, `n_hit` the outward normal of the hit triangle);
//! * [`robust_mean`]: rays farther than 1.5 median absolute deviations from the median
//!   are dropped and the rest averaged;
//! * [`face_sdf()`] from face centroids, [`vertex_sdf()`] from vertices;
//! * [`fill_missed`]: values for faces / vertices none of whose rays counted;
//! * [`normalize_log()`]: Shapira et al.'s log normalisation.

// Index loops over fixed-size coordinate arrays read like the formulas they implement.
#![allow(clippy::needless_range_loop)]

pub mod bvh;
pub mod cone;
#[cfg(feature = "embree")]
pub mod embree;
pub mod error;
pub mod face_sdf;
pub mod fill_missed;
pub mod normalize_log;
pub mod params;
pub mod robust_mean;
pub mod tracer;
pub mod vertex_sdf;

pub use bvh::{Bvh, Hit};
#[cfg(feature = "embree")]
pub use embree::EmbreeScene;
pub use error::Error;
pub use face_sdf::{face_sdf, face_sdf_with, FaceSdf};
pub use normalize_log::normalize_log;
pub use params::SdfParams;
pub use tracer::Tracer;
pub use vertex_sdf::{vertex_sdf, vertex_sdf_with, VertexSdf};
