//! Jacobi-preconditioned conjugate gradients for the lagged system `(I + L_a) x = f`.

use crate::diffusivity::apply_system;
use crate::gradient::norm;
use crate::model::Model;

/// Solves `(I + L_a) x = rhs` (symmetric positive definite for `a >= 0`) by conjugate
/// gradients with the Jacobi preconditioner `diag = 1 + sum_j a_lj`, warm-started from the
/// `x` passed in (Hestenes-Stiefel, e.g. Saad, Iterative Methods, Alg. 9.1). Stops when
/// `|rhs - A x| <= rtol |rhs|` or after `max_iter` steps, or on a breakdown
/// (`p^T A p <= 0`, only possible through rounding). Every step decreases the quadratic
/// `1/2 x^T A x - rhs^T x`, so a warm-started truncated solve never increases it.
/// Returns the number of steps taken. Cost per step O(#entries).
pub(crate) fn pcg(
    m: &Model<'_>,
    a: &[f64],
    rhs: &[f64],
    x: &mut [f64],
    max_iter: usize,
    rtol: f64,
) -> usize {
    let n = m.n();
    let off = &m.graph.offsets;
    let mut inv_diag = vec![0.0; n];
    for l in 0..n {
        let s: f64 = a[off[l]..off[l + 1]].iter().sum();
        inv_diag[l] = 1.0 / (1.0 + s);
    }
    let mut r = vec![0.0; n];
    apply_system(m, a, x, &mut r);
    for (rl, &bl) in r.iter_mut().zip(rhs) {
        *rl = bl - *rl;
    }
    let target = rtol * norm(rhs);
    let mut z: Vec<f64> = r.iter().zip(&inv_diag).map(|(r, d)| r * d).collect();
    let mut p = z.clone();
    let mut q = vec![0.0; n];
    let mut rz = dot(&r, &z);
    let mut it = 0;
    while it < max_iter {
        let rn = norm(&r);
        if rn <= target || rn == 0.0 {
            break;
        }
        apply_system(m, a, &p, &mut q);
        let pq = dot(&p, &q);
        if pq.is_nan() || pq <= 0.0 {
            break;
        }
        let step = rz / pq;
        for l in 0..n {
            x[l] += step * p[l];
            r[l] -= step * q[l];
        }
        for l in 0..n {
            z[l] = r[l] * inv_diag[l];
        }
        let rz_new = dot(&r, &z);
        let beta = rz_new / rz;
        for l in 0..n {
            p[l] = z[l] + beta * p[l];
        }
        rz = rz_new;
        it += 1;
    }
    it
}

fn dot(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}
