//! Scheme 2, iteratively reweighted least squares (plain lagged diffusivity, paper eq.
//! 4.12 with `z = f`) with inexact conjugate-gradient inner solves.

use crate::cg::pcg;
use crate::diffusivity::Scratch;
use crate::energy::energy_of;
use crate::model::Model;
use crate::solve::{rel_change, ChannelLog};
use crate::{Error, SolveParams};

/// From `u^0 = f`, `outer` times: freeze `a = a(u^{k-1})` and run at most `cg_max`
/// Jacobi-PCG steps on `(I + L_a) u = f` warm-started at `u^{k-1}`; stop early when
/// `|u^k - u^{k-1}| / |u^{k-1}| < tol`.
///
/// Majorise-minimise: for `p <= 2`, `t -> (t + eps^2)^(p/2)` is concave, so the quadratic
/// `1/2 |u - f|^2 + 1/2 u^T L_a u + const` touches `J` at `u^{k-1}` and lies above it;
/// CG from `u^{k-1}` only decreases that quadratic, hence `J(u^k) <= J(u^{k-1})` for every
/// `p in (0, 2]`, however few CG steps are run. With the default few outer iterations this
/// is an early-stopped minimisation.
///
/// # Errors
/// [`Error::Numerical`] if an iterate becomes non-finite.
pub(crate) fn run(
    m: &Model<'_>,
    params: &SolveParams,
    outer: usize,
    cg_max: usize,
) -> Result<(Vec<f64>, ChannelLog), Error> {
    let mut s = Scratch::new(m);
    let mut u = m.f.to_vec();
    let mut prev = u.clone();
    let mut log = ChannelLog::start(m.eps, energy_of(m, &u, &mut s.g));
    for k in 0..outer {
        s.coefficients_at(m, &u);
        prev.copy_from_slice(&u);
        let (steps, cg_rel) = pcg(m, &s.a, m.f, &mut u, cg_max, params.cg_tol);
        let rc = rel_change(&u, &prev);
        let j = energy_of(m, &u, &mut s.g);
        if !(j.is_finite() && rc.is_finite()) {
            return Err(Error::numerical(format!(
                "IRLS iterate became non-finite at iteration {}",
                k + 1
            )));
        }
        log.push(j, rc, steps);
        log.inner_residual.push(cg_rel);
        if rc < params.tol {
            break;
        }
    }
    log.residual = crate::gradient::residual_of(m, &u, &mut s);
    Ok((u, log))
}
