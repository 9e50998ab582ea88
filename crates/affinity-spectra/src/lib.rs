//! The affinity matrix of SMCMR (Huska, Lanza, Morigi, Sgallari, section 2, eq. 2.1-2.2)
//! and its smallest non-trivial eigenpairs.
//!
//! One operation per module:
//! - [`symcsr`]: the sparse symmetric matrix type [`SymCsr`] (CSR, full pattern), its
//!   product with a vector and its Matrix Market text form.
//! - [`despike`](mod@despike): two passes of a one-ring median filter removing isolated curvature
//!   spikes ([`despike()`]).
//! - [`patch_curvature`]: curvature of tiny vertices measured over a larger patch
//!   ([`patch_mean_curvature`]).
//! - [`normalize`]: scale-free curvature for the Gaussian weights
//!   ([`normalize_curvature`]).
//! - [`affinity`]: the graph Laplacian `L = D - W` of curvature-weighted vertex affinities
//!   ([`affinity_matrix`]).
//! - [`nested_dissection`](mod@nested_dissection): the factorisation's fill-reducing
//!   ordering of a large matrix ([`fill_reducing_ordering`]), computable ahead from the
//!   mesh's vertex graph.
//! - [`lanczos`]: the `k` smallest non-trivial eigenpairs of a symmetric positive
//!   semi-definite [`SymCsr`] by shift-invert thick-restart block Lanczos on a sparse
//!   Cholesky factorisation ([`smallest_eigenpairs`]).

pub mod affinity;
pub mod despike;
pub mod error;
pub mod lanczos;
pub mod nested_dissection;
pub mod normalize;
pub mod patch_curvature;
pub mod symcsr;

pub use affinity::{affinity_matrix, AREA_FLOOR, DEFAULT_SIGMA, PATCH_AREA};
pub use despike::{despike, DESPIKE_PASSES};
pub use error::Error;
pub use lanczos::{
    smallest_eigenpairs, smallest_eigenpairs_ordered, smallest_eigenpairs_releasing,
    smallest_eigenpairs_with, Eigenpairs, LanczosOptions, DEFAULT_K,
};
pub use nested_dissection::{fill_reducing_ordering, FillOrdering, NESTED_DISSECTION_FROM_ROWS};
pub use normalize::{curvature_scale, normalize_curvature, normalize_curvature_by};
pub use patch_curvature::patch_mean_curvature;
pub use symcsr::SymCsr;
