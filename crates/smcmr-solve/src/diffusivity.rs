//! Lagged diffusivity: the edge coefficients of the linearised optimality system.
//!
//! Derivation from `J` (eq. 4.1 with the regularised `phi`), for symmetric `w`:
//! `d g_k / d u_l = 2 sum_j w_lj (u_l - u_j)` for `k = l` and `2 w_kl (u_l - u_k)` for
//! `k in N(l)`, and `d/dg [(alpha/p) (g + eps^2)^(p/2)] = (alpha/2) b` with
//! `b = (g + eps^2)^((p-2)/2)`. Hence
//! `dJ/du_l = (u_l - f_l) + sum_{j in N(l)} a_lj (u_l - u_j)`,
//! `a_lj = w_lj (alpha (b_l + b_j) + beta (c_l + c_j))`,
//! i.e. `grad J(u) = (I + L_a(u)) u - f` with `L_a` the graph Laplacian of the coefficients.
//! Compared with the printed eq. (4.14) (`alpha gamma_lj + beta w_lj`, `gamma` of eq. 4.6):
//! the `alpha` term agrees (there is no factor 1/2 as in the operator 4.5), and the `beta`
//! term is twice the printed one (`2 beta w_lj` when every `c_l = 1`).

use crate::model::Model;
use crate::variation::local_variation_sq_into;

/// `b_l = (g_l + eps^2)^((p-2)/2)` at every vertex, from `g = |grad_w u|^2` (eq. 4.4).
/// Exactly 1 for `p = 2`. Bounded by `eps^(p-2)`.
pub(crate) fn lagged_b_into(m: &Model<'_>, g: &[f64], b: &mut [f64]) {
    let e2 = m.eps * m.eps;
    let q = 0.5 * (m.p - 2.0);
    if q == 0.0 {
        b.fill(1.0);
        return;
    }
    for (bl, &gl) in b.iter_mut().zip(g) {
        *bl = lagged_b(gl, e2, q);
    }
}

/// One vertex's `b = (g + e2)^q` (`e2 = eps^2`, `q = (p - 2) / 2`, 1 for `q = 0`): the
/// one formula [`lagged_b_into`] and the energy evaluate, so that they give its bits.
#[inline(always)]
pub(crate) fn lagged_b(g: f64, e2: f64, q: f64) -> f64 {
    if q == 0.0 {
        1.0
    } else {
        (g + e2).powf(q)
    }
}

/// Edge coefficients `a_lj = w_lj (alpha (b_l + b_j) + beta (c_l + c_j))` aligned with
/// `graph.neighbors`, with `b` evaluated at `u` (see the module docs). Scratch `g` and `b`
/// have length n, `a` length #entries. Cost O(#entries).
pub(crate) fn lagged_coefficients_into(
    m: &Model<'_>,
    u: &[f64],
    g: &mut [f64],
    b: &mut [f64],
    a: &mut [f64],
) {
    local_variation_sq_into(m.graph, m.w, u, g);
    lagged_coefficients_from_g(m, g, b, a);
}

/// [`lagged_coefficients_into`] from `g = |grad_w u|^2` already computed at `u`: the
/// same values, one pass over the entries less.
pub(crate) fn lagged_coefficients_from_g(m: &Model<'_>, g: &[f64], b: &mut [f64], a: &mut [f64]) {
    lagged_b_into(m, g, b);
    lagged_coefficients_from_b(m, b, a);
}

/// The coefficients from `b` already computed at `u` (as [`crate::energy::energy_and_b_of`]
/// leaves it): the values of [`lagged_coefficients_into`], without its `pow` per vertex.
pub(crate) fn lagged_coefficients_from_b(m: &Model<'_>, b: &[f64], a: &mut [f64]) {
    let off = &m.graph.offsets;
    let nb = &m.graph.neighbors;
    for l in 0..m.n() {
        for e in off[l]..off[l + 1] {
            a[e] = lagged_coefficient(m, b, e, l, nb[e] as usize);
        }
    }
}

/// One lagged coefficient `a_lj = w_lj (alpha (b_l + b_j) + beta (c_l + c_j))` of entry
/// `e = (l, j)`, from the `b` of [`lagged_b_into`]: the one formula every packing of the
/// coefficients evaluates, so that they all give its bits.
#[inline(always)]
pub(crate) fn lagged_coefficient(m: &Model<'_>, b: &[f64], e: usize, l: usize, j: usize) -> f64 {
    m.w[e] * (m.alpha * (b[l] + b[j]) + m.beta * (m.c_at(l) + m.c_at(j)))
}

/// Workspace for [`lagged_coefficients_into`] and the solvers.
pub(crate) struct Scratch {
    pub g: Vec<f64>,
    pub b: Vec<f64>,
    pub a: Vec<f64>,
}

impl Scratch {
    pub fn new(m: &Model<'_>) -> Self {
        Scratch {
            g: vec![0.0; m.n()],
            b: vec![0.0; m.n()],
            a: vec![0.0; m.graph.neighbors.len()],
        }
    }

    /// Fills `a` with the lagged coefficients at `u`.
    pub fn coefficients_at(&mut self, m: &Model<'_>, u: &[f64]) {
        lagged_coefficients_into(m, u, &mut self.g, &mut self.b, &mut self.a);
    }

    /// Fills `a` with the lagged coefficients at the `u` whose `b` is in `b`.
    pub fn coefficients_from_b(&mut self, m: &Model<'_>) {
        lagged_coefficients_from_b(m, &self.b, &mut self.a);
    }
}

/// `y = (I + L_a) x`: `y_l = x_l + sum_{j in N(l)} a_lj (x_l - x_j)`.
pub(crate) fn apply_system(m: &Model<'_>, a: &[f64], x: &[f64], y: &mut [f64]) {
    let off = &m.graph.offsets;
    let nb = &m.graph.neighbors;
    for (l, (yl, &xl)) in y.iter_mut().zip(x).enumerate() {
        let (lo, hi) = (off[l], off[l + 1]);
        let mut s = xl;
        for (&ae, &j) in a[lo..hi].iter().zip(&nb[lo..hi]) {
            s += ae * (xl - x[j as usize]);
        }
        *yl = s;
    }
}
