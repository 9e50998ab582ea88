//! The discrete functional (4.1) of one channel, with everything it needs bundled:
//! graph, weights, data, per-vertex smoothness factors and the parameters.

use crate::graph_check::mirror_index;
use crate::variation::regularisation_eps_unchecked;
use crate::{Error, SolveParams};
use mesh_io::VertexGraph;

/// One channel's instance of
/// `J(u) = 1/2 |u - f|^2 + (alpha/p) sum_l (g_l + eps^2)^(p/2) + (beta/2) sum_l c_l g_l`,
/// `g_l = sum_{j in N(l)} w_lj (u_j - u_l)^2`. Built only from validated input.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Model<'a> {
    pub graph: &'a VertexGraph,
    pub w: &'a [f64],
    pub f: &'a [f64],
    /// Per-vertex smoothness factors `c_l >= 0`; `None` means all 1.
    pub c: Option<&'a [f64]>,
    pub p: f64,
    pub alpha: f64,
    pub beta: f64,
    pub eps: f64,
    /// `f` is constant on every weighted edge (`g_l(f) = 0` for all `l`): then `u = f`
    /// is the exact global minimiser (every term of `J` is at its minimum).
    pub flat: bool,
}

impl<'a> Model<'a> {
    /// Builds the model on input already validated, computing `eps` from `f`.
    pub fn new_unchecked(
        graph: &'a VertexGraph,
        w: &'a [f64],
        f: &'a [f64],
        c: Option<&'a [f64]>,
        params: &SolveParams,
    ) -> Self {
        let (eps, rms) = regularisation_eps_unchecked(graph, w, f, params.eps_rel);
        Model {
            graph,
            w,
            f,
            c,
            p: params.p,
            alpha: params.alpha,
            beta: params.beta,
            eps,
            flat: rms == 0.0,
        }
    }

    /// Validates everything, then builds the model.
    pub fn new_checked(
        graph: &'a VertexGraph,
        w: &'a [f64],
        f: &'a [f64],
        c: Option<&'a [f64]>,
        params: &SolveParams,
    ) -> Result<Self, Error> {
        params.validate()?;
        crate::graph_check::check_graph(graph)?;
        check_weights(graph, w)?;
        let n = graph.n_vertices();
        check_channel(n, f, "f")?;
        if let Some(c) = c {
            check_beta_factor(n, c)?;
        }
        Ok(Self::new_unchecked(graph, w, f, c, params))
    }

    /// Number of vertices.
    pub fn n(&self) -> usize {
        self.f.len()
    }

    /// The smoothness factor of vertex `l`.
    #[inline]
    pub fn c_at(&self, l: usize) -> f64 {
        self.c.map_or(1.0, |c| c[l])
    }
}

/// Checks a per-vertex vector: length `n`, every value finite.
pub(crate) fn check_channel(n: usize, x: &[f64], name: &str) -> Result<(), Error> {
    if x.len() != n {
        return Err(Error::input(format!(
            "{name} has {} values for {n} vertices",
            x.len()
        )));
    }
    if let Some(l) = x.iter().position(|v| !v.is_finite()) {
        return Err(Error::input(format!("{name} is not finite at vertex {l}")));
    }
    Ok(())
}

/// Checks the per-vertex smoothness factors: length `n`, finite, `>= 0`.
pub(crate) fn check_beta_factor(n: usize, c: &[f64]) -> Result<(), Error> {
    check_channel(n, c, "beta_factor")?;
    if let Some(l) = c.iter().position(|&v| v < 0.0) {
        return Err(Error::input(format!(
            "beta_factor is negative at vertex {l}"
        )));
    }
    Ok(())
}

/// Checks edge weights: aligned with `graph.neighbors`, finite, `>= 0`, and symmetric to
/// within `1e-12` relative to the largest weight (the gradient formula assumes `w_lj == w_jl`).
pub(crate) fn check_weights(graph: &VertexGraph, w: &[f64]) -> Result<(), Error> {
    if w.len() != graph.neighbors.len() {
        return Err(Error::input(format!(
            "{} weights for {} adjacency entries",
            w.len(),
            graph.neighbors.len()
        )));
    }
    if let Some(e) = w.iter().position(|v| !(v.is_finite() && *v >= 0.0)) {
        return Err(Error::input(format!(
            "weight {e} is negative or not finite"
        )));
    }
    let wmax = w.iter().fold(0.0f64, |a, &x| a.max(x));
    let mirror = mirror_index(graph);
    if let Some(e) = (0..w.len()).find(|&e| (w[e] - w[mirror[e]]).abs() > 1e-12 * wmax) {
        return Err(Error::input(format!(
            "weights are not symmetric at adjacency entry {e}"
        )));
    }
    Ok(())
}
