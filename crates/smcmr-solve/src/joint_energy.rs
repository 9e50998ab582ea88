//! The coupled-channel functional (beyond the paper): one `J` over all `d` channels whose
//! sparsity term acts on the joint gradient magnitude, its gradient, and the lagged
//! coefficients shared by every channel.
//!
//! With `U = (u_1, ..., u_d)` and the joint squared variation
//! `G_l(U) = sum_c g_l(u_c) = sum_c sum_{j in N(l)} w_lj (u_cj - u_cl)^2` (eq. 4.4 summed
//! over channels),
//!
//! `J(U) = 1/2 sum_c |u_c - f_c|^2 + (alpha/p) sum_l (G_l + eps^2)^(p/2) + (beta/2) sum_l c_l G_l`,
//!
//! i.e. `phi(sqrt(sum_c |grad_w u_c|_l^2))` with `phi(t) = t^p` regularised as in the
//! separate model. This is the vectorial ("colour") total variation of Blomgren and Chan
//! (IEEE Trans. Image Process. 7(3), 1998; Sapiro and Ringach, ibid. 5(11), 1996) with
//! `phi = t^p` on the weighted vertex graph: a vertex pays for a jump once, whichever
//! channels jump there, so channels are drawn to put their boundaries in the same places.
//! The fidelity and the `beta` term are sums over channels, as in the separate model.
//!
//! Derivation (for symmetric `w`, as [`crate::energy_gradient`] channel by channel):
//! `G_k` depends on channel `c` only through `g_k(u_c)`, so
//! `dG_k/du_cl = 2 sum_j w_lj (u_cl - u_cj)` for `k = l`, `2 w_kl (u_cl - u_ck)` for
//! `k in N(l)`, and `d/dG [(alpha/p) (G + eps^2)^(p/2)] = (alpha/2) B` with
//! `B_l = (G_l + eps^2)^((p-2)/2)`. Hence, for every channel `c`,
//!
//! `dJ/du_cl = (u_cl - f_cl) + sum_{j in N(l)} a_lj (u_cl - u_cj)`,
//! `a_lj = w_lj (alpha (B_l + B_j) + beta (c_l + c_j))`,
//!
//! that is `grad_c J(U) = (I + L_a(U)) u_c - f_c` with ONE Laplacian `L_a` for all channels
//! (in the separate model each channel has its own `b`). Lagged diffusivity (Vogel and
//! Oman, SIAM J. Sci. Comput. 17(1), 1996) freezes `B` at the previous iterate, so every
//! iteration solves one matrix with `d` right-hand sides ([`crate::joint_solve`]).
//!
//! `eps = eps_rel * max(RMS_l sqrt(G_l(F)), floor)`, `floor = 1e-6 * max_{l,c} |f_cl|`
//! (`1e-6` for `F = 0`): the separate model's rule applied to the joint variation, so
//! `eps^2` is the sum of the channels' `eps_c^2` (floors aside), and with `d = 1` both
//! models are the same functional.
//!
//! Storage: a block is vertex-major, `x[l * d + c]`, so one pass over the CSR entries of
//! the graph serves all channels.

use crate::graph_check::check_graph;
use crate::model::{check_beta_factor, check_weights};
use crate::weights::check_field;
use crate::{Error, SolveParams};
use mesh_io::VertexGraph;

/// The coupled functional's instance: graph, weights, the data block `F` (vertex-major,
/// `n * d`), factors and parameters. Built only from validated input.
#[derive(Clone, Copy, Debug)]
pub(crate) struct JointModel<'a> {
    pub graph: &'a VertexGraph,
    pub w: &'a [f64],
    /// `F` vertex-major: `f[l * d + c]`.
    pub f: &'a [f64],
    pub d: usize,
    pub c: Option<&'a [f64]>,
    pub p: f64,
    pub alpha: f64,
    pub beta: f64,
    pub eps: f64,
    /// `F` constant on every weighted edge in every channel: `U = F` is the minimiser.
    pub flat: bool,
}

impl<'a> JointModel<'a> {
    /// Builds the model on validated input (`f` vertex-major with `d` channels), computing
    /// `eps` from `F` (see the module docs).
    pub fn new_unchecked(
        graph: &'a VertexGraph,
        w: &'a [f64],
        f: &'a [f64],
        d: usize,
        c: Option<&'a [f64]>,
        params: &SolveParams,
    ) -> Self {
        let n = graph.n_vertices();
        let mut g = vec![0.0; n];
        joint_variation_sq_into(graph, w, f, d, &mut g);
        let rms = if n == 0 {
            0.0
        } else {
            (g.iter().sum::<f64>() / n as f64).sqrt()
        };
        let scale = f.iter().fold(0.0f64, |a, x| a.max(x.abs()));
        let floor = if scale > 0.0 { 1e-6 * scale } else { 1e-6 };
        JointModel {
            graph,
            w,
            f,
            d,
            c,
            p: params.p,
            alpha: params.alpha,
            beta: params.beta,
            eps: params.eps_rel * rms.max(floor),
            flat: rms == 0.0,
        }
    }

    /// Number of vertices.
    pub fn n(&self) -> usize {
        self.graph.n_vertices()
    }

    /// The smoothness factor of vertex `l`.
    #[inline]
    pub fn c_at(&self, l: usize) -> f64 {
        self.c.map_or(1.0, |c| c[l])
    }
}

/// `G_l = sum_{j in N(l)} sum_c w_lj (x_cj - x_cl)^2` for a vertex-major block `x` with `d`
/// channels, into `out` (length n). Summed entry by entry, channel by channel, so that with
/// `d = 1` it is bit for bit the separate model's `g`. Cost O(d * #entries).
pub(crate) fn joint_variation_sq_into(
    graph: &VertexGraph,
    w: &[f64],
    x: &[f64],
    d: usize,
    out: &mut [f64],
) {
    let off = &graph.offsets;
    let nb = &graph.neighbors;
    for (l, o) in out.iter_mut().enumerate() {
        let xl = &x[l * d..(l + 1) * d];
        let mut s = 0.0;
        for e in off[l]..off[l + 1] {
            let j = nb[e] as usize;
            let xj = &x[j * d..(j + 1) * d];
            for (a, b) in xj.iter().zip(xl) {
                let diff = a - b;
                s += w[e] * diff * diff;
            }
        }
        *o = s;
    }
}

/// `J(U)` of the module docs on validated input; `g` is scratch of length n.
pub(crate) fn joint_energy_of(m: &JointModel<'_>, u: &[f64], g: &mut [f64]) -> f64 {
    joint_variation_sq_into(m.graph, m.w, u, m.d, g);
    let e2 = m.eps * m.eps;
    let half_p = 0.5 * m.p;
    let d = m.d;
    let (mut fid, mut pen, mut smooth) = (0.0, 0.0, 0.0);
    for l in 0..m.n() {
        for c in 0..d {
            let r = u[l * d + c] - m.f[l * d + c];
            fid += r * r;
        }
        pen += (g[l] + e2).powf(half_p);
        smooth += m.c_at(l) * g[l];
    }
    0.5 * fid + m.alpha / m.p * pen + 0.5 * m.beta * smooth
}

/// The shared lagged coefficients `a_lj = w_lj (alpha (B_l + B_j) + beta (c_l + c_j))`,
/// `B_l = (G_l(U) + eps^2)^((p-2)/2)`, aligned with `graph.neighbors`; `g` and `b` are
/// scratch of length n. Cost O(d * #entries).
pub(crate) fn joint_coefficients_into(
    m: &JointModel<'_>,
    u: &[f64],
    g: &mut [f64],
    b: &mut [f64],
    a: &mut [f64],
) {
    joint_variation_sq_into(m.graph, m.w, u, m.d, g);
    let e2 = m.eps * m.eps;
    let q = 0.5 * (m.p - 2.0);
    if q == 0.0 {
        b.fill(1.0);
    } else {
        for (bl, &gl) in b.iter_mut().zip(g.iter()) {
            *bl = (gl + e2).powf(q);
        }
    }
    let off = &m.graph.offsets;
    let nb = &m.graph.neighbors;
    for l in 0..m.n() {
        let (bl, cl) = (b[l], m.c_at(l));
        for e in off[l]..off[l + 1] {
            let j = nb[e] as usize;
            a[e] = m.w[e] * (m.alpha * (bl + b[j]) + m.beta * (cl + m.c_at(j)));
        }
    }
}

/// `Y = (I + L_a) X` for vertex-major blocks with `d` channels:
/// `y_cl = x_cl + sum_{j in N(l)} a_lj (x_cl - x_cj)`, summed per channel in the order of
/// the single-channel product. One pass over the entries for all channels.
pub(crate) fn apply_block(graph: &VertexGraph, a: &[f64], x: &[f64], d: usize, y: &mut [f64]) {
    let off = &graph.offsets;
    let nb = &graph.neighbors;
    for l in 0..graph.n_vertices() {
        let (lo, hi) = (off[l], off[l + 1]);
        let xl = &x[l * d..(l + 1) * d];
        let yl = &mut y[l * d..(l + 1) * d];
        yl.copy_from_slice(xl);
        for (&ae, &j) in a[lo..hi].iter().zip(&nb[lo..hi]) {
            let xj = &x[j as usize * d..(j as usize + 1) * d];
            for ((yc, &xc), &xjc) in yl.iter_mut().zip(xl).zip(xj) {
                *yc += ae * (xc - xjc);
            }
        }
    }
}

/// `grad J(U)` (vertex-major) on validated input: `(I + L_a(U)) u_c - f_c` per channel.
pub(crate) fn joint_gradient_of(
    m: &JointModel<'_>,
    u: &[f64],
    g: &mut [f64],
    b: &mut [f64],
    a: &mut [f64],
    out: &mut [f64],
) {
    joint_coefficients_into(m, u, g, b, a);
    apply_block(m.graph, a, u, m.d, out);
    for (o, &f) in out.iter_mut().zip(m.f) {
        *o -= f;
    }
}

/// Channels (`d` vectors of `n`) to a vertex-major block.
pub(crate) fn to_block(x: &[Vec<f64>], n: usize) -> Vec<f64> {
    let d = x.len();
    let mut out = vec![0.0; n * d];
    for (c, ch) in x.iter().enumerate() {
        for (l, &v) in ch.iter().enumerate() {
            out[l * d + c] = v;
        }
    }
    out
}

/// A vertex-major block with `d` channels back to `d` vectors of `n`.
pub(crate) fn from_block(x: &[f64], d: usize) -> Vec<Vec<f64>> {
    let n = x.len().checked_div(d).unwrap_or(0);
    (0..d)
        .map(|c| (0..n).map(|l| x[l * d + c]).collect())
        .collect()
}

/// Validates the inputs of the public functions and builds the blocks.
fn checked_blocks(
    graph: &VertexGraph,
    w: &[f64],
    f: &[Vec<f64>],
    u: &[Vec<f64>],
    params: &SolveParams,
    beta_factor: Option<&[f64]>,
) -> Result<(Vec<f64>, Vec<f64>), Error> {
    params.validate()?;
    check_graph(graph)?;
    check_weights(graph, w)?;
    let n = graph.n_vertices();
    check_field(n, f)?;
    if u.len() != f.len() {
        return Err(Error::input(format!(
            "u has {} channels, f has {}",
            u.len(),
            f.len()
        )));
    }
    check_field(n, u)?;
    if let Some(c) = beta_factor {
        check_beta_factor(n, c)?;
    }
    Ok((to_block(f, n), to_block(u, n)))
}

/// The coupled functional `J(U)` of the module docs,
/// `1/2 sum_c |u_c - f_c|^2 + (alpha/p) sum_l (G_l + eps^2)^(p/2) + (beta/2) sum_l c_l G_l`,
/// with `eps` from `F` (module docs) and `c_l = beta_factor[l]` (all 1 when `None`).
/// With one channel it equals [`crate::energy()`]. Units: squared units of `f`.
///
/// Shapes: `w` aligned with `graph.neighbors`; `f` and `u` are `d` channels of
/// `n = graph.n_vertices()` values; `beta_factor` has `n` values.
///
/// # Errors
/// [`Error::Param`] for parameters out of range, [`Error::Input`] for a shape mismatch, a
/// non-finite value, a negative or asymmetric weight, a negative factor, a malformed graph.
pub fn joint_energy(
    graph: &VertexGraph,
    w: &[f64],
    f: &[Vec<f64>],
    u: &[Vec<f64>],
    params: &SolveParams,
    beta_factor: Option<&[f64]>,
) -> Result<f64, Error> {
    let (fb, ub) = checked_blocks(graph, w, f, u, params, beta_factor)?;
    let m = JointModel::new_unchecked(graph, w, &fb, f.len(), beta_factor, params);
    let mut g = vec![0.0; m.n()];
    Ok(joint_energy_of(&m, &ub, &mut g))
}

/// The gradient of [`joint_energy`], one vector per channel:
/// `grad_c J(U) = (u_c - f_c) + L_a u_c` with the shared `a_lj` of the module docs.
///
/// # Errors
/// As [`joint_energy`].
pub fn joint_energy_gradient(
    graph: &VertexGraph,
    w: &[f64],
    f: &[Vec<f64>],
    u: &[Vec<f64>],
    params: &SolveParams,
    beta_factor: Option<&[f64]>,
) -> Result<Vec<Vec<f64>>, Error> {
    let (fb, ub) = checked_blocks(graph, w, f, u, params, beta_factor)?;
    let m = JointModel::new_unchecked(graph, w, &fb, f.len(), beta_factor, params);
    let n = m.n();
    let (mut g, mut b) = (vec![0.0; n], vec![0.0; n]);
    let mut a = vec![0.0; graph.neighbors.len()];
    let mut out = vec![0.0; ub.len()];
    joint_gradient_of(&m, &ub, &mut g, &mut b, &mut a, &mut out);
    Ok(from_block(&out, f.len()))
}
