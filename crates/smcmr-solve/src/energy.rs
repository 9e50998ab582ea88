//! The functional `J` of paper eq. (4.1) with the regularised penalty.

use crate::diffusivity::{lagged_b, lagged_b_into};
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

/// [`energy`] on validated input; `g` is scratch of length n, left holding
/// `|grad_w u|^2` at `u`.
pub(crate) fn energy_of(m: &Model<'_>, u: &[f64], g: &mut [f64]) -> f64 {
    local_variation_sq_into(m.graph, m.w, u, g);
    let (e2, q) = (m.eps * m.eps, 0.5 * (m.p - 2.0));
    penalised(m, u, g, |l| lagged_b(g[l], e2, q))
}

/// [`energy_of`] that also leaves the lagged `b` at `u` in `b` (length n,
/// [`crate::diffusivity::lagged_b_into`]'s bits), for the next coefficients: one `pow`
/// per vertex serves both.
pub(crate) fn energy_and_b_of(m: &Model<'_>, u: &[f64], g: &mut [f64], b: &mut [f64]) -> f64 {
    local_variation_sq_into(m.graph, m.w, u, g);
    lagged_b_into(m, g, b);
    penalised(m, u, g, |l| b[l])
}

/// `J` from `g` and each vertex's `b_l = (g_l + eps^2)^((p-2)/2)`: the penalty term
/// `(g_l + eps^2)^(p/2)` is evaluated as `(g_l + eps^2) b_l`, which the coefficients need
/// anyway (within an ulp of the direct power; `J` is logged, nothing is decided on it).
fn penalised(m: &Model<'_>, u: &[f64], g: &[f64], b: impl Fn(usize) -> f64) -> f64 {
    let e2 = m.eps * m.eps;
    let mut fid = 0.0;
    let mut pen = 0.0;
    let mut smooth = 0.0;
    for l in 0..m.n() {
        let d = u[l] - m.f[l];
        fid += d * d;
        pen += (g[l] + e2) * b(l);
        smooth += m.c_at(l) * g[l];
    }
    0.5 * fid + m.alpha / m.p * pen + 0.5 * m.beta * smooth
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::diffusivity::Scratch;
    use crate::gradient::{residual_from_b, residual_of};
    use rand::{Rng, SeedableRng};

    /// `J` with the penalty as `(g + eps^2) b` is the direct power sum within an ulp per
    /// term, for `p` below, at and above 1 and at 2 (where `b = 1` and both are exact);
    /// `energy_and_b_of` gives `energy_of`'s bits and leaves `lagged_b_into`'s `b`; the
    /// residual from that `b` is `residual_of`'s, bit for bit.
    #[test]
    fn the_penalty_through_b_is_the_power() {
        let mesh = curvature::shapes::icosphere(1.0, 3).unwrap();
        let g = mesh_io::VertexGraph::new(&mesh);
        let n = g.n_vertices();
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(2);
        let f: Vec<f64> = (0..n).map(|_| rng.gen_range(-1.0..1.0)).collect();
        let u: Vec<f64> = f.iter().map(|x| 0.7 * x + 0.1).collect();
        for p in [0.5, 0.8, 1.0, 1.5, 2.0] {
            let params = SolveParams {
                p,
                ..SolveParams::default()
            };
            let w =
                crate::weights::edge_weights_unchecked(&g, std::slice::from_ref(&f), params.sigma);
            let m = Model::new_unchecked(&g, &w, &f, None, &params);
            let mut gs = vec![0.0; n];
            let j = energy_of(&m, &u, &mut gs);
            // the direct sum of the powers
            let e2 = m.eps * m.eps;
            let (mut fid, mut pen) = (0.0, 0.0);
            for l in 0..n {
                fid += (u[l] - f[l]) * (u[l] - f[l]);
                pen += (gs[l] + e2).powf(0.5 * p);
            }
            let direct = 0.5 * fid + m.alpha / p * pen;
            assert!(
                (j - direct).abs() <= 1e-14 * direct,
                "p {p}: {j} vs {direct}"
            );
            if p == 2.0 {
                assert_eq!(j.to_bits(), direct.to_bits());
            }
            let mut s = Scratch::new(&m);
            let jb = energy_and_b_of(&m, &u, &mut s.g, &mut s.b);
            assert_eq!(jb.to_bits(), j.to_bits(), "p {p}");
            let mut b = vec![0.0; n];
            lagged_b_into(&m, &gs, &mut b);
            assert!(b.iter().zip(&s.b).all(|(x, y)| x.to_bits() == y.to_bits()));
            let from_b = residual_from_b(&m, &u, &s.b, &mut s.a);
            let mut s2 = Scratch::new(&m);
            assert_eq!(from_b.to_bits(), residual_of(&m, &u, &mut s2).to_bits());
            assert!(from_b > 0.0);
        }
    }
}
