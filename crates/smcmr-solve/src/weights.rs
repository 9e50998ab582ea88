//! Boundary-detecting edge weights, paper eq. (4.15), in relative units.

use crate::graph_check::check_graph;
use crate::Error;
use mesh_io::VertexGraph;

/// Edge weights `w_lj = exp(-|f_l - f_j|^2 / (sigma * m))` for every CSR entry of `graph`
/// (aligned with `graph.neighbors`), from all channels of `f` at once.
///
/// Paper eq. (4.15) is `exp(-|f_l - f_j|^2 / sigma)` with `sigma in (0, 1]`; for spectral
/// channels neighbouring values differ by ~1e-4, which makes every weight ~1 for any such
/// sigma. Here sigma is relative: `m = mean over undirected edges of |f_l - f_j|^2`
/// (`|.|` the Euclidean norm over the `d` channels), so an edge with a typical difference
/// gets `exp(-1/sigma)` whatever the field's scale. If `m == 0` (f constant on every edge)
/// all weights are 1. Weights are exactly symmetric (`w_lj == w_jl`), lie in [0, 1], and
/// the result is invariant under scaling `f` by any non-zero constant.
///
/// Shapes: `f` is `d` channels of `n = graph.n_vertices()` values each; returns
/// `graph.neighbors.len()` values. Cost O(d * #entries).
///
/// # Errors
/// [`Error::Param`] if `sigma` is not finite and positive; [`Error::Input`] if a channel's
/// length differs from `n`, a value is not finite, or the graph is malformed. Zero channels
/// give all weights 1.
pub fn edge_weights(graph: &VertexGraph, f: &[Vec<f64>], sigma: f64) -> Result<Vec<f64>, Error> {
    if !(sigma > 0.0 && sigma.is_finite()) {
        return Err(Error::param(format!(
            "sigma = {sigma} must be finite and > 0"
        )));
    }
    check_graph(graph)?;
    check_field(graph.n_vertices(), f)?;
    Ok(edge_weights_unchecked(graph, f, sigma))
}

/// Checks that every channel has `n` finite values.
pub(crate) fn check_field(n: usize, f: &[Vec<f64>]) -> Result<(), Error> {
    for (c, ch) in f.iter().enumerate() {
        if ch.len() != n {
            return Err(Error::input(format!(
                "channel {c} has {} values for {n} vertices",
                ch.len()
            )));
        }
        if let Some(l) = ch.iter().position(|x| !x.is_finite()) {
            return Err(Error::input(format!(
                "channel {c} is not finite at vertex {l}"
            )));
        }
    }
    Ok(())
}

/// [`edge_weights`] on validated input.
pub(crate) fn edge_weights_unchecked(graph: &VertexGraph, f: &[Vec<f64>], sigma: f64) -> Vec<f64> {
    let n = graph.n_vertices();
    let off = &graph.offsets;
    let nb = &graph.neighbors;
    let mut d2 = vec![0.0f64; nb.len()];
    for ch in f {
        for l in 0..n {
            let fl = ch[l];
            for e in off[l]..off[l + 1] {
                let diff = fl - ch[nb[e] as usize];
                d2[e] += diff * diff;
            }
        }
    }
    // every undirected edge appears twice, so the mean over entries equals the mean over edges
    let m = if d2.is_empty() {
        0.0
    } else {
        d2.iter().sum::<f64>() / d2.len() as f64
    };
    if !(m.is_finite() && m > 0.0) {
        return vec![1.0; nb.len()];
    }
    let scale = 1.0 / (sigma * m);
    for x in &mut d2 {
        *x = (-*x * scale).exp();
    }
    d2
}
