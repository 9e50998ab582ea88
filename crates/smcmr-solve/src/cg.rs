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
/// Returns the number of steps taken and the final relative residual
/// `|rhs - A x| / |rhs|` (0 for `rhs = 0`). Cost per step O(#entries).
pub(crate) fn pcg(
    m: &Model<'_>,
    a: &[f64],
    rhs: &[f64],
    x: &mut [f64],
    max_iter: usize,
    rtol: f64,
) -> (usize, f64) {
    let n = m.n();
    let checked = InRange::new(m);
    let inv_diag = jacobi_inv_diag(m, a);
    let mut r = vec![0.0; n];
    apply_system(m, a, x, &mut r);
    for (rl, &bl) in r.iter_mut().zip(rhs) {
        *rl = bl - *rl;
    }
    let rhs_norm = norm(rhs);
    let target = rtol * rhs_norm;
    let mut z: Vec<f64> = r.iter().zip(&inv_diag).map(|(r, d)| r * d).collect();
    let mut p = z.clone();
    let mut q = vec![0.0; n];
    let mut rz = dot(&r, &z);
    let mut rn = norm(&r);
    let mut it = 0;
    // Three passes per step instead of seven (the loop is memory-bound): q = A p with
    // p.q in the same pass; x, r, z with r.z and |r|^2 in one pass; then p. Every sum runs
    // over l in increasing order exactly as the separate `dot`/`norm` passes did, so the
    // iterates are bit for bit those of the textbook loop (tested against it).
    while it < max_iter {
        if rn <= target || rn == 0.0 {
            break;
        }
        let pq = apply_system_dot(&checked, a, &p, &mut q);
        if pq.is_nan() || pq <= 0.0 {
            break;
        }
        let step = rz / pq;
        let (mut rz_new, mut rr) = (0.0, 0.0);
        for ((((xl, rl), zl), (&pl, &ql)), &dl) in x[..n]
            .iter_mut()
            .zip(r.iter_mut())
            .zip(z.iter_mut())
            .zip(p.iter().zip(&q))
            .zip(&inv_diag)
        {
            *xl += step * pl;
            let ri = *rl - step * ql;
            *rl = ri;
            let zi = ri * dl;
            *zl = zi;
            rz_new += ri * zi;
            rr += ri * ri;
        }
        let beta = rz_new / rz;
        for (pl, &zl) in p.iter_mut().zip(&z) {
            *pl = zl + beta * *pl;
        }
        rz = rz_new;
        rn = rr.sqrt();
        it += 1;
    }
    (it, if rhs_norm > 0.0 { rn / rhs_norm } else { 0.0 })
}

/// The Jacobi preconditioner of `I + L_a`: `1 / (1 + sum_j a_lj)` per vertex.
fn jacobi_inv_diag(m: &Model<'_>, a: &[f64]) -> Vec<f64> {
    let off = &m.graph.offsets;
    (0..m.n())
        .map(|l| 1.0 / (1.0 + a[off[l]..off[l + 1]].iter().sum::<f64>()))
        .collect()
}

/// A model whose graph's neighbour indices were all checked to be `< n` (once per solve),
/// so that the matrix passes gather without bounds checks.
struct InRange<'m, 'g> {
    m: &'m Model<'g>,
}

impl<'m, 'g> InRange<'m, 'g> {
    /// # Panics
    /// If a neighbour index is `>= n` (models are built on graphs that passed
    /// [`crate::graph_check::check_graph`]).
    fn new(m: &'m Model<'g>) -> Self {
        let n = m.n();
        assert!(
            m.graph.neighbors.iter().all(|&j| (j as usize) < n),
            "CG: neighbour index out of range"
        );
        InRange { m }
    }
}

/// `q = (I + L_a) p` as [`apply_system`], returning `p . q` summed in vertex order.
fn apply_system_dot(g: &InRange<'_, '_>, a: &[f64], p: &[f64], q: &mut [f64]) -> f64 {
    let m = g.m;
    let off = &m.graph.offsets;
    let nb = &m.graph.neighbors;
    // the gather below skips bounds checks: every neighbour is < n (InRange)
    assert!(p.len() == m.n() && q.len() == m.n());
    let mut pq = 0.0;
    for (l, (ql, &pl)) in q.iter_mut().zip(p).enumerate() {
        let (lo, hi) = (off[l], off[l + 1]);
        let mut s = pl;
        for (&ae, &j) in a[lo..hi].iter().zip(&nb[lo..hi]) {
            // SAFETY: j < n = p.len() (InRange, asserted above)
            s += ae * (pl - unsafe { *p.get_unchecked(j as usize) });
        }
        *ql = s;
        pq += pl * s;
    }
    pq
}

/// The textbook loop (one pass per vector operation), kept as the reference the fused
/// [`pcg`] must match bit for bit.
#[cfg(test)]
pub(crate) fn pcg_reference(
    m: &Model<'_>,
    a: &[f64],
    rhs: &[f64],
    x: &mut [f64],
    max_iter: usize,
    rtol: f64,
) -> usize {
    let n = m.n();
    let inv_diag = jacobi_inv_diag(m, a);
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::SolveParams;
    use rand::{Rng, SeedableRng};

    #[test]
    fn fused_pcg_matches_the_textbook_loop_bit_for_bit() {
        let mesh = curvature::shapes::icosphere(1.0, 4).unwrap();
        let g = mesh_io::VertexGraph::new(&mesh);
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
        let n = mesh.n_vertices();
        let f: Vec<f64> = (0..n).map(|_| rng.gen_range(-1.0..1.0)).collect();
        let w: Vec<f64> = (0..g.neighbors.len())
            .map(|_| rng.gen_range(0.1..1.0))
            .collect();
        let a: Vec<f64> = (0..g.neighbors.len())
            .map(|_| rng.gen_range(0.0..50.0))
            .collect();
        let m = Model::new_unchecked(&g, &w, &f, None, &SolveParams::default());
        for (steps, rtol) in [(1, 0.0), (7, 0.0), (100, 0.0), (10_000, 1e-8)] {
            let (mut x1, mut x2) = (f.clone(), f.clone());
            for v in x1.iter_mut().chain(x2.iter_mut()) {
                *v *= 0.5;
            }
            let (s1, rel) = pcg(&m, &a, &f, &mut x1, steps, rtol);
            let s2 = pcg_reference(&m, &a, &f, &mut x2, steps, rtol);
            assert_eq!(s1, s2, "{steps} steps, rtol {rtol}");
            assert!(x1.iter().zip(&x2).all(|(p, q)| p.to_bits() == q.to_bits()));
            // the reported residual is the true one of the returned iterate
            let mut ax = vec![0.0; n];
            apply_system(&m, &a, &x1, &mut ax);
            let true_rel =
                norm(&ax.iter().zip(&f).map(|(y, b)| b - y).collect::<Vec<_>>()) / norm(&f);
            assert!(
                (rel - true_rel).abs() <= 1e-9 * true_rel.max(1e-30) + 1e-14,
                "{rel} vs {true_rel}"
            );
        }
    }
}
