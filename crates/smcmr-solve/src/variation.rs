//! Weighted local variation `|grad_w u(X_l)|^2`, paper eq. (4.4), and the regularisation
//! `eps` of the singular power derived from it.

use mesh_io::VertexGraph;

/// Squared weighted local variation at every vertex, paper eq. (4.4):
/// `g_l = sum_{j in N(l)} w_lj (u_j - u_l)^2`, written into `out` (length n).
///
/// Shapes: `w` aligned with `graph.neighbors`, `u` and `out` of length `n`. Callers
/// guarantee the shapes (checked by the public entry points). Cost O(#entries).
pub(crate) fn local_variation_sq_into(graph: &VertexGraph, w: &[f64], u: &[f64], out: &mut [f64]) {
    let off = &graph.offsets;
    let nb = &graph.neighbors;
    for (l, o) in out.iter_mut().enumerate() {
        let ul = u[l];
        let mut s = 0.0;
        for e in off[l]..off[l + 1] {
            let d = u[nb[e] as usize] - ul;
            s += w[e] * d * d;
        }
        *o = s;
    }
}

/// The regularisation of `phi`: `eps = eps_rel * sqrt(mean_l g_l(f_c))`, i.e. `eps_rel`
/// times the RMS over vertices of `|grad_w f_c(X_l)|` (eq. 4.4 applied to the input channel).
///
/// So `eps` has the units of `f_c` and scales with it, and `b = (g + eps^2)^((p-2)/2)` is
/// bounded by `eps^(p-2)`. To keep `b` and the conditioning of the lagged systems bounded
/// when `f_c` is nearly constant, the RMS is floored at `1e-6 * max_l |f_c(l)|` (or at
/// `1e-6` when `f_c` is identically zero). Returns `(eps, rms)`; `eps` is finite and
/// positive for finite inputs of matching shapes, `rms == 0` iff `f_c` is constant on
/// every weighted edge.
pub(crate) fn regularisation_eps_unchecked(
    graph: &VertexGraph,
    w: &[f64],
    f_c: &[f64],
    eps_rel: f64,
) -> (f64, f64) {
    let n = f_c.len();
    let mut g = vec![0.0; n];
    local_variation_sq_into(graph, w, f_c, &mut g);
    let rms = if n == 0 {
        0.0
    } else {
        (g.iter().sum::<f64>() / n as f64).sqrt()
    };
    let scale = f_c.iter().fold(0.0f64, |a, x| a.max(x.abs()));
    let floor = if scale > 0.0 { 1e-6 * scale } else { 1e-6 };
    (eps_rel * rms.max(floor), rms)
}

/// Squared weighted local variation `g_l = sum_{j in N(l)} w_lj (u_j - u_l)^2` at every
/// vertex (paper eq. 4.4). Units: squared units of `u`.
///
/// Shapes: `w` aligned with `graph.neighbors`, `u` of length `n = graph.n_vertices()`;
/// returns `n` values.
///
/// # Errors
/// [`crate::Error::Input`] on a length mismatch, a non-finite value, a negative weight or
/// a malformed graph.
pub fn local_variation_sq(
    graph: &VertexGraph,
    w: &[f64],
    u: &[f64],
) -> Result<Vec<f64>, crate::Error> {
    crate::graph_check::check_graph(graph)?;
    crate::model::check_weights(graph, w)?;
    crate::model::check_channel(graph.n_vertices(), u, "u")?;
    let mut out = vec![0.0; u.len()];
    local_variation_sq_into(graph, w, u, &mut out);
    Ok(out)
}

/// `eps = eps_rel * max(RMS_l |grad_w f_c(X_l)|, floor)`, the regularisation of the
/// singular power used by [`crate::solve()`], [`crate::energy()`] and
/// [`crate::stationarity_residual`]; `floor = 1e-6 * max_l |f_c(l)|` (or `1e-6` for an
/// all-zero channel) keeps it positive. Units of `f_c`.
///
/// # Errors
/// [`crate::Error::Param`] if `eps_rel` is not finite and positive; [`crate::Error::Input`]
/// on a length mismatch, a non-finite value, a negative weight or a malformed graph.
pub fn regularisation_eps(
    graph: &VertexGraph,
    w: &[f64],
    f_c: &[f64],
    eps_rel: f64,
) -> Result<f64, crate::Error> {
    if !(eps_rel > 0.0 && eps_rel.is_finite()) {
        return Err(crate::Error::param(format!(
            "eps_rel = {eps_rel} must be finite and > 0"
        )));
    }
    crate::graph_check::check_graph(graph)?;
    crate::model::check_weights(graph, w)?;
    crate::model::check_channel(graph.n_vertices(), f_c, "f")?;
    Ok(regularisation_eps_unchecked(graph, w, f_c, eps_rel).0)
}
