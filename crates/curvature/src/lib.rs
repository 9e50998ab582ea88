//! Discrete differential geometry of triangle meshes for smcmr: the cotangent
//! Laplace-Beltrami operator, mixed Voronoi vertex areas and the signed mean curvature
//! (Meyer, Desbrun, Schroeder, Barr 2003, "Discrete Differential-Geometry Operators for
//! Triangulated 2-Manifolds"), plus analytic test shapes.
//!
//! One operation per module:
//! - [`cotmatrix`](mod@cotmatrix): symmetric cotangent edge weights `w_ij = (cot a_ij + cot b_ij) / 2`.
//! - [`massmatrix`]: mixed Voronoi area `A_i` of every vertex.
//! - [`mean_curvature`](mod@mean_curvature): `H_i = -(L X)_i . N_i / 2` with
//!   `(L X)_i = 1/(2 A_i) sum_j (cot a_ij + cot b_ij)(X_j - X_i)`.
//! - [`boundary`]: which vertices lie on a boundary edge.
//! - [`shapes`]: icosphere, open cylinder, torus and plane grid generators.

pub mod boundary;
pub mod cotmatrix;
pub mod massmatrix;
pub mod mean_curvature;
pub mod shapes;

pub use boundary::{boundary_vertices, boundary_vertices_from};
pub use cotmatrix::{cotmatrix, cotmatrix_from, CotMatrix, COT_BOUND};
pub use massmatrix::mixed_voronoi_areas;
pub use mean_curvature::{mean_curvature, mean_curvature_normal};
