//! Scheme 1, the paper's proximal forward-backward iteration with lagged diffusivity:
//! the explicit per-vertex update (4.14), Algorithm 1 step 1.

use crate::diffusivity::Scratch;
use crate::energy::energy_of;
use crate::model::Model;
use crate::solve::{rel_change, ChannelLog};
use crate::{Error, SolveParams};

/// Iterates, from `u^0 = f`,
/// `u^k_l = ((1 - lambda_k) u^{k-1}_l + lambda_k (f_l + sum_j a_lj u^{k-1}_j))
///          / (1 + lambda_k sum_j a_lj)`
/// with `a_lj = a_lj(u^{k-1})` the lagged coefficients (crate docs; the paper prints
/// `alpha gamma_lj + beta w_lj`), `lambda_1 = lambda0`, `lambda_{k+1} = lambda_decay *
/// lambda_k`, until `|u^k - u^{k-1}| / |u^{k-1}| < tol` or `max_iter` iterations.
/// Its fixed points satisfy `grad J = 0`, but every sweep is one Jacobi step of the lagged
/// system with a geometrically shrinking step, so it stalls long before a minimiser.
///
/// # Errors
/// [`Error::Numerical`] if an iterate becomes non-finite.
pub(crate) fn run(m: &Model<'_>, params: &SolveParams) -> Result<(Vec<f64>, ChannelLog), Error> {
    let n = m.n();
    let mut s = Scratch::new(m);
    let mut u = m.f.to_vec();
    let mut next = vec![0.0; n];
    let mut log = ChannelLog::start(m.eps, energy_of(m, &u, &mut s.g));
    let off = &m.graph.offsets;
    let nb = &m.graph.neighbors;
    let mut lambda = params.lambda0;
    for k in 0..params.max_iter {
        s.coefficients_at(m, &u);
        for l in 0..n {
            let mut sum_a = 0.0;
            let mut sum_au = 0.0;
            for e in off[l]..off[l + 1] {
                sum_a += s.a[e];
                sum_au += s.a[e] * u[nb[e] as usize];
            }
            next[l] = ((1.0 - lambda) * u[l] + lambda * (m.f[l] + sum_au)) / (1.0 + lambda * sum_a);
        }
        let rc = rel_change(&next, &u);
        std::mem::swap(&mut u, &mut next);
        let j = energy_of(m, &u, &mut s.g);
        if !(j.is_finite() && rc.is_finite()) {
            return Err(Error::numerical(format!(
                "PFB iterate became non-finite at iteration {}",
                k + 1
            )));
        }
        log.push(j, rc, 0);
        lambda *= params.lambda_decay;
        if rc < params.tol {
            break;
        }
    }
    log.residual = crate::gradient::residual_of(m, &u, &mut s);
    Ok((u, log))
}
