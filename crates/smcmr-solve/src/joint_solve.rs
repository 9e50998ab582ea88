//! Step 1 with coupled channels: the minimiser of the joint functional of
//! [`crate::joint_energy`] by lagged diffusivity, all channels as one block.
//!
//! Update. From `U^0 = F`, freeze `B^k_l = (G_l(U^{k-1}) + eps^2)^((p-2)/2)` and the shared
//! coefficients `a^k_lj = w_lj (alpha (B^k_l + B^k_j) + beta (c_l + c_j))`, then solve
//!
//! `(I + L_{a^k}) u^k_c = f_c`   for every channel `c` (one matrix, `d` right-hand sides),
//!
//! the stationarity condition `grad_c J = (I + L_a(U)) u_c - f_c = 0` of
//! [`crate::joint_energy`] with the diffusivity lagged (Vogel and Oman 1996; for vectorial
//! TV, Blomgren and Chan 1998). How far each system is solved is the [`crate::Scheme`]:
//! `Irls` runs at most `cg_max` steps of the multi-right-hand-side Jacobi PCG warm-started at
//! `U^{k-1}`, `outer` times; `Exact` factorises `I + L_a` once per iteration (sparse
//! Cholesky) and solves all `d` columns; `Pfb` takes the explicit per-vertex step (4.14)
//! with the shared coefficients.
//!
//! Monotone energy (majorise-minimise, as for the separate model; e.g. Nikolova and Chan,
//! IEEE Trans. Image Process. 16(6), 2007, on half-quadratic / lagged-diffusivity
//! equivalence): for `p <= 2`, `s -> (alpha/p) (s + eps^2)^(p/2)` is concave, so
//! `(alpha/p)(G + eps^2)^(p/2) <= const + (alpha/2) B^k G` with equality at `U^{k-1}`. The
//! surrogate `Q(U) = sum_c [1/2 |u_c - f_c|^2 + 1/2 u_c^T L_{a^k} u_c] + const` therefore lies
//! above `J` and touches it at `U^{k-1}`; it is a sum of one quadratic per channel, each
//! decreased by every CG step from the warm start, so `J(U^k) <= Q(U^k) <= Q(U^{k-1}) =
//! J(U^{k-1})` for `Irls` with any number of CG steps and for `Exact`. (`Pfb` has no such
//! guarantee, as in the separate model.)
//!
//! The log is one [`ChannelLog`] for the whole block: `J` is the joint functional, the
//! relative change and stationarity residual are Frobenius norms over all channels, inner
//! steps are the most CG steps any channel took, and the CG residual is the block's
//! `|F - A U|_F / |F|_F`.

use crate::block_cg::{pcg_block, Coefs, PAR_FROM_VERTICES};
use crate::exact::Pattern;
use crate::joint_energy::{
    from_block, joint_coefficients_into, joint_energy_of, joint_gradient_of, to_block, JointModel,
};
use crate::solve::{rel_change, ChannelLog};
use crate::{Error, Scheme, SolveParams};
use mesh_io::VertexGraph;

/// Minimises the joint functional for the channels `f` (validated: `d >= 1` channels of
/// `n` finite values, symmetric weights `w`, factors `c`). Returns `u` per channel and one
/// log for the block.
///
/// # Errors
/// [`Error::Numerical`] if an iterate becomes non-finite or the factorisation fails.
pub(crate) fn run(
    graph: &VertexGraph,
    w: &[f64],
    f: &[Vec<f64>],
    c: Option<&[f64]>,
    params: &SolveParams,
) -> Result<(Vec<Vec<f64>>, ChannelLog), Error> {
    let n = graph.n_vertices();
    let d = f.len();
    let fb = to_block(f, n);
    let m = JointModel::new_unchecked(graph, w, &fb, d, c, params);
    let (mut g, mut b) = (vec![0.0; n], vec![0.0; n]);
    let mut a = vec![0.0; graph.neighbors.len()];
    let mut log = ChannelLog::start(m.eps, joint_energy_of(&m, &fb, &mut g));
    if m.flat || n == 0 {
        return Ok((f.to_vec(), log));
    }
    let mut u = fb.clone();
    let mut prev = fb.clone();
    let (iters, what) = match params.scheme {
        Scheme::Irls { outer, .. } => (outer, "IRLS"),
        Scheme::Exact => (params.max_iter, "exact"),
        Scheme::Pfb => (params.max_iter, "PFB"),
    };
    let pattern = match params.scheme {
        Scheme::Exact => Some(Pattern::new(graph)?),
        _ => None,
    };
    let mut values = vec![0.0; pattern.as_ref().map_or(0, Pattern::len)];
    let mut cols = vec![0.0; if pattern.is_some() { n * d } else { 0 }];
    let mut lambda = params.lambda0;
    let fnorm = fb.iter().map(|x| x * x).sum::<f64>().sqrt();
    for k in 0..iters {
        joint_coefficients_into(&m, &u, &mut g, &mut b, &mut a);
        prev.copy_from_slice(&u);
        let inner = match (params.scheme, &pattern) {
            (Scheme::Irls { cg_max, .. }, _) => {
                let st = pcg_block(
                    graph,
                    Coefs::Shared(&a),
                    &fb,
                    &mut u,
                    d,
                    cg_max,
                    params.cg_tol,
                    n >= PAR_FROM_VERTICES,
                );
                let res: f64 = st.residual.iter().map(|r| r * r).sum::<f64>().sqrt();
                log.inner_residual
                    .push(if fnorm > 0.0 { res / fnorm } else { 0.0 });
                st.steps.iter().copied().max().unwrap_or(0)
            }
            (Scheme::Exact, Some(pat)) => {
                for l in 0..n {
                    for ch in 0..d {
                        cols[ch * n + l] = fb[l * d + ch];
                    }
                }
                pat.solve_columns(graph, &a, &mut values, &mut cols, d)?;
                for l in 0..n {
                    for ch in 0..d {
                        u[l * d + ch] = cols[ch * n + l];
                    }
                }
                1
            }
            (Scheme::Exact, None) => return Err(Error::numerical("missing Cholesky pattern")),
            (Scheme::Pfb, _) => {
                pfb_step(&m, &a, &prev, &mut u, lambda);
                lambda *= params.lambda_decay;
                0
            }
        };
        let rc = rel_change(&u, &prev);
        let j = joint_energy_of(&m, &u, &mut g);
        if !(j.is_finite() && rc.is_finite()) {
            return Err(Error::numerical(format!(
                "joint {what} iterate became non-finite at iteration {}",
                k + 1
            )));
        }
        log.push(j, rc, inner);
        if rc < params.tol {
            break;
        }
    }
    let mut grad = vec![0.0; n * d];
    joint_gradient_of(&m, &u, &mut g, &mut b, &mut a, &mut grad);
    log.residual = grad.iter().map(|x| x * x).sum::<f64>().sqrt();
    Ok((from_block(&u, d), log))
}

/// One explicit step (4.14) for every channel with the shared coefficients `a`:
/// `u_cl = ((1 - lambda) v_cl + lambda (f_cl + sum_j a_lj v_cj)) / (1 + lambda sum_j a_lj)`.
fn pfb_step(m: &JointModel<'_>, a: &[f64], v: &[f64], u: &mut [f64], lambda: f64) {
    let (off, nb, d) = (&m.graph.offsets, &m.graph.neighbors, m.d);
    let mut sum_au = vec![0.0; d];
    for l in 0..m.n() {
        let mut sum_a = 0.0;
        sum_au.fill(0.0);
        for e in off[l]..off[l + 1] {
            let j = nb[e] as usize;
            sum_a += a[e];
            for (s, &vj) in sum_au.iter_mut().zip(&v[j * d..(j + 1) * d]) {
                *s += a[e] * vj;
            }
        }
        for (c, &sc) in sum_au.iter().enumerate() {
            let i = l * d + c;
            u[i] = ((1.0 - lambda) * v[i] + lambda * (m.f[i] + sc)) / (1.0 + lambda * sum_a);
        }
    }
}
