//! The functional `J` of paper eq. (4.1) with the regularised penalty.

use crate::model::Model;
use crate::variation::local_variation_sq_into;
use crate::{Error, SolveParams};
use mesh_io::VertexGraph;

/// `J(u) = 1/2 sum_l (u_l - f_l)^2 + (alpha/p) sum_l (g_l + eps^2)^(p/2) +
/// (beta/2) sum_l c_l g_l`, `g_l = |grad_w u(X_l)|^2` of eq. (4.4) (paper eq. 4.1 with
/// `phi(t) = |t|^p` regularised as `(t^2 + eps^2)^(p/2)`), for one channel.
///
/// `eps` is [`crate::regularisation_eps`]`(graph, w, f_c, params.eps_rel)`; `c_l` are the
/// optional `beta_factor`s (all 1 when `None`). Units: squared units of `f`.
///
/// Shapes: `w` aligned with `graph.neighbors` (e.g. from [`crate::edge_weights`]),
/// `f_c`, `u_c` and `beta_factor` of length `n = graph.n_vertices()`.
///
/// # Errors
/// [`Error::Param`] for parameters out of range, [`Error::Input`] for a length mismatch, a
/// non-finite value, a negative or asymmetric weight, a negative factor, a malformed graph.
pub fn energy(
    graph: &VertexGraph,
    w: &[f64],
    f_c: &[f64],
    u_c: &[f64],
    params: &SolveParams,
    beta_factor: Option<&[f64]>,
) -> Result<f64, Error> {
    let m = Model::new_checked(graph, w, f_c, beta_factor, params)?;
    crate::model::check_channel(graph.n_vertices(), u_c, "u")?;
    let mut g = vec![0.0; m.n()];
    Ok(energy_of(&m, u_c, &mut g))
}

/// [`energy`] on validated input; `g` is scratch of length n.
pub(crate) fn energy_of(m: &Model<'_>, u: &[f64], g: &mut [f64]) -> f64 {
    local_variation_sq_into(m.graph, m.w, u, g);
    let e2 = m.eps * m.eps;
    let half_p = 0.5 * m.p;
    let mut fid = 0.0;
    let mut pen = 0.0;
    let mut smooth = 0.0;
    for l in 0..m.n() {
        let d = u[l] - m.f[l];
        fid += d * d;
        pen += (g[l] + e2).powf(half_p);
        smooth += m.c_at(l) * g[l];
    }
    0.5 * fid + m.alpha / m.p * pen + 0.5 * m.beta * smooth
}
