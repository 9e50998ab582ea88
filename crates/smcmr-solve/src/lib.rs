//! Step 1 of SMCMR, the sparsity-inducing multi-channel multiple region model of Huska,
//! Lanza, Morigi and Sgallari (paper sections 3-5, Algorithm 1): the per-channel
//! partition function `u` of a field `f` on a mesh's vertex graph.
//!
//! For each channel `f_c` it minimises the paper's eq. (4.1)
//!
//! `J(u) = 1/2 |u - f_c|^2 + (alpha/p) sum_l phi(|grad_w u(X_l)|) + (beta/2) sum_l c_l |grad_w u(X_l)|^2`
//!
//! with `|grad_w u(X_l)|^2 = sum_{j in N(l)} w_lj (u_j - u_l)^2` (eq. 4.4), and these
//! choices, all documented where they are made:
//! - `phi(t) = |t|^p`, `0 < p <= 2`, regularised as `(t^2 + eps^2)^(p/2)` with
//!   `eps = eps_rel * RMS_l |grad_w f_c(X_l)|` ([`regularisation_eps`]);
//! - weights (4.15) in relative units: `w_lj = exp(-|f_l - f_j|^2 / (sigma * m))`,
//!   `m` the mean squared neighbour difference of `f` over all channels ([`edge_weights`]);
//! - per-vertex smoothness factors `c_l` (the paper's adaptive `beta(x)`), default 1.
//!
//! Gradient (derived from `J`, checked by finite differences in the tests):
//! `grad J(u)_l = (u_l - f_l) + sum_j a_lj (u_l - u_j)`,
//! `a_lj = w_lj (alpha (b_l + b_j) + beta (c_l + c_j))`, `b = (|grad_w u|^2 + eps^2)^((p-2)/2)`.
//! Compared with the printed update (4.14), the `alpha` term carries no factor 1/2 and the
//! `beta` term is twice the printed `beta w_lj`.
//!
//! With [`Coupling::Joint`] (beyond the paper) the channels are minimised together under
//! one functional whose sparsity term acts on the joint gradient magnitude
//! `sqrt(sum_c |grad_w u_c|^2)` ([`joint_energy`](mod@joint_energy), [`joint_solve`]): one
//! lagged matrix per iteration for all channels, solved as a block.
//!
//! Three schemes ([`Scheme`]): the paper's PFB update (4.14), IRLS with warm-started
//! Jacobi-PCG inner solves (default; early-stopped after 3 outer iterations), and exact
//! lagged diffusivity with sparse Cholesky inner solves.

mod bfs_order;
mod block_cg;
mod block_cg_f32;
mod cg;
mod cg_f32;
mod diffusivity;
pub mod energy;
pub mod error;
mod exact;
pub mod gradient;
pub mod graph_check;
mod irls;
pub mod joint_energy;
pub mod joint_solve;
mod model;
pub mod params;
mod pfb;
mod sliced_ell;
mod sliced_ell8;
pub mod solve;
pub mod unit_range;
pub mod variation;
pub mod weights;

pub use energy::energy;
pub use error::Error;
pub use gradient::{energy_gradient, stationarity_residual};
pub use graph_check::check_graph;
pub use joint_energy::{joint_energy, joint_energy_gradient};
pub use params::{CgPrecision, Coupling, Scheme, SolveParams};
pub use solve::{solve, solve_groups, ChannelLog, Solution};
pub use unit_range::scale_to_unit_range;
pub use variation::{local_variation_sq, regularisation_eps};
pub use weights::edge_weights;
