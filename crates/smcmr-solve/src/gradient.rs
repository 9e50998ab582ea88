//! The gradient of `J` (eq. 4.1, regularised) and the stationarity residual `|grad J|`.

use crate::diffusivity::{apply_system, Scratch};
use crate::model::Model;
use crate::{Error, SolveParams};
use mesh_io::VertexGraph;

/// `grad J(u)_l = (u_l - f_l) + sum_{j in N(l)} a_lj (u_l - u_j)` with
/// `a_lj = w_lj (alpha (b_l + b_j) + beta (c_l + c_j))`, `b_l = (g_l + eps^2)^((p-2)/2)`
/// evaluated at `u` (derivation in the crate docs): the exact gradient of [`crate::energy()`].
///
/// Shapes and `eps` as in [`crate::energy()`]; returns `n` values in units of `f`.
///
/// # Errors
/// As [`crate::energy()`].
pub fn energy_gradient(
    graph: &VertexGraph,
    w: &[f64],
    f_c: &[f64],
    u_c: &[f64],
    params: &SolveParams,
    beta_factor: Option<&[f64]>,
) -> Result<Vec<f64>, Error> {
    let m = Model::new_checked(graph, w, f_c, beta_factor, params)?;
    crate::model::check_channel(graph.n_vertices(), u_c, "u")?;
    let mut s = Scratch::new(&m);
    let mut out = vec![0.0; m.n()];
    gradient_of(&m, u_c, &mut s, &mut out);
    Ok(out)
}

/// Euclidean norm `|grad J(u)|_2` of [`energy_gradient`]: zero exactly at stationary points
/// of the regularised functional. Units of `f`.
///
/// # Errors
/// As [`crate::energy()`].
pub fn stationarity_residual(
    graph: &VertexGraph,
    w: &[f64],
    f_c: &[f64],
    u_c: &[f64],
    params: &SolveParams,
    beta_factor: Option<&[f64]>,
) -> Result<f64, Error> {
    let gr = energy_gradient(graph, w, f_c, u_c, params, beta_factor)?;
    Ok(norm(&gr))
}

/// [`energy_gradient`] on validated input.
pub(crate) fn gradient_of(m: &Model<'_>, u: &[f64], s: &mut Scratch, out: &mut [f64]) {
    s.coefficients_at(m, u);
    apply_system(m, &s.a, u, out);
    for (o, &f) in out.iter_mut().zip(m.f) {
        *o -= f;
    }
}

/// [`stationarity_residual`] on validated input.
pub(crate) fn residual_of(m: &Model<'_>, u: &[f64], s: &mut Scratch) -> f64 {
    let mut out = vec![0.0; m.n()];
    gradient_of(m, u, s, &mut out);
    norm(&out)
}

/// [`stationarity_residual`] from `b` already computed at `u` (as
/// [`crate::energy::energy_and_b_of`] leaves it): the bits of [`residual_of`] without its
/// pass for `g` and its `pow` per vertex. `a` is scratch of #entries.
pub(crate) fn residual_from_b(m: &Model<'_>, u: &[f64], b: &[f64], a: &mut [f64]) -> f64 {
    crate::diffusivity::lagged_coefficients_from_b(m, b, a);
    let mut out = vec![0.0; m.n()];
    apply_system(m, a, u, &mut out);
    for (o, &f) in out.iter_mut().zip(m.f) {
        *o -= f;
    }
    norm(&out)
}

/// Euclidean norm.
pub(crate) fn norm(x: &[f64]) -> f64 {
    x.iter().map(|v| v * v).sum::<f64>().sqrt()
}
