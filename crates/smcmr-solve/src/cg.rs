//! Jacobi-preconditioned conjugate gradients for the lagged system `(I + L_a) x = f`.
//!
//! Below [`PAR_FROM_VERTICES`] vertices the matrix pass runs in sliced ELLPACK
//! ([`crate::sliced_ell`], four rows per AVX2 vector) where the CPU has AVX2, with the
//! bits of the CSR loop it replaces (tested there, and through the fused loop's test
//! against the textbook one here). Mesh 317
//! (27.7k vertices), SDF mode's solve stage, alternating runs: 0.155 / 0.159 / 0.153 ->
//! 0.129 / 0.082 / 0.077 s; 317 subdivided once (110.9k): 0.589 / 0.564 / 0.583 -> 0.499
//! / 0.467 / 0.384 s.

use crate::diffusivity::apply_system;
use crate::gradient::norm;
use crate::graph_check::InRange;
use crate::model::Model;
use crate::sliced_ell::SlicedEll;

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
    let chunk = (m.n() >= PAR_FROM_VERTICES).then_some(CHUNK);
    pcg_chunked(m, a, rhs, x, max_iter, rtol, chunk)
}

// From this many vertices on, `pcg`'s passes run over fixed chunks of `CHUNK`
// vertices on rayon's threads, so that one channel of one large mesh (the SDF mode's
// step 1) uses every core. The chunks' partial sums are added in chunk order, so the
// result does not depend on the number of threads; it differs from the one-pass sums by
// rounding (which is why smaller meshes, the benchmark's, keep the one-pass sums). The
// threshold and the chunk are those of the multi-channel `block_cg`.
use crate::block_cg::{PAR_FROM_VERTICES, PAR_ROWS as CHUNK};

/// [`pcg`] with its passes over vertex chunks of `chunk` (in parallel, partial sums added
/// in chunk order) or in one pass (`None`, the sums of the textbook loop).
#[allow(clippy::too_many_arguments)]
fn pcg_chunked(
    m: &Model<'_>,
    a: &[f64],
    rhs: &[f64],
    x: &mut [f64],
    max_iter: usize,
    rtol: f64,
    chunk: Option<usize>,
) -> (usize, f64) {
    use rayon::prelude::*;
    let n = m.n();
    let checked = InRange::new(m.graph);
    // the slices only on the one-pass path (below PAR_FROM_VERTICES): at 1.77M vertices
    // the chunked passes stream from memory and gained nothing (solve stage 3.91 / 3.95 /
    // 4.35 s with CSR, 4.20 / 4.04 / 4.35 s with slices), and the copy would cost 150 MB
    let ell = chunk
        .is_none()
        .then(|| SlicedEll::new(&checked, a))
        .flatten();
    // q = A p on rows l0.., with p.q: the SELL-4 kernel where there is one (the bits of
    // the CSR loop), else the CSR loop
    let apply = |p: &[f64], q: &mut [f64], l0: usize| match &ell {
        Some(e) => e.apply_dot(&checked, p, q, l0, |t, r0, s| {
            apply_system_dot(&checked, a, p, t, r0, s)
        }),
        None => apply_system_dot(&checked, a, p, q, l0, 0.0),
    };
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
    let x = &mut x[..n];
    // Three passes per step instead of seven (the loop is memory-bound): q = A p with
    // p.q in the same pass; x, r, z with r.z and |r|^2 in one pass; then p. Every sum runs
    // over l in increasing order exactly as the separate `dot`/`norm` passes did, so the
    // iterates are bit for bit those of the textbook loop (tested against it).
    while it < max_iter {
        if rn <= target || rn == 0.0 {
            break;
        }
        let pq = match chunk {
            None => apply(&p, &mut q, 0),
            Some(c) => q
                .par_chunks_mut(c)
                .enumerate()
                .map(|(k, qk)| apply(&p, qk, k * c))
                .collect::<Vec<f64>>()
                .into_iter()
                .fold(0.0, |s, v| s + v),
        };
        if pq.is_nan() || pq <= 0.0 {
            break;
        }
        let step = rz / pq;
        let (rz_new, rr) = match chunk {
            None => update(x, &mut r, &mut z, &p, &q, &inv_diag, step),
            Some(c) => x
                .par_chunks_mut(c)
                .zip(r.par_chunks_mut(c))
                .zip(z.par_chunks_mut(c))
                .zip(p.par_chunks(c).zip(q.par_chunks(c)))
                .zip(inv_diag.par_chunks(c))
                .map(|((((xk, rk), zk), (pk, qk)), dk)| update(xk, rk, zk, pk, qk, dk, step))
                .collect::<Vec<(f64, f64)>>()
                .into_iter()
                .fold((0.0, 0.0), |(s, t), (u, v)| (s + u, t + v)),
        };
        let beta = rz_new / rz;
        match chunk {
            None => direction(&mut p, &z, beta),
            Some(c) => p
                .par_chunks_mut(c)
                .zip(z.par_chunks(c))
                .for_each(|(pk, zk)| direction(pk, zk, beta)),
        }
        rz = rz_new;
        rn = rr.sqrt();
        it += 1;
    }
    (it, if rhs_norm > 0.0 { rn / rhs_norm } else { 0.0 })
}

/// `x += step p`, `r -= step q`, `z = r inv_diag` over equal-length slices, returning
/// `(r.z, |r|^2)` summed in index order.
#[inline(always)]
fn update(
    x: &mut [f64],
    r: &mut [f64],
    z: &mut [f64],
    p: &[f64],
    q: &[f64],
    inv_diag: &[f64],
    step: f64,
) -> (f64, f64) {
    let (mut rz_new, mut rr) = (0.0, 0.0);
    for ((((xl, rl), zl), (&pl, &ql)), &dl) in x
        .iter_mut()
        .zip(r.iter_mut())
        .zip(z.iter_mut())
        .zip(p.iter().zip(q))
        .zip(inv_diag)
    {
        *xl += step * pl;
        let ri = *rl - step * ql;
        *rl = ri;
        let zi = ri * dl;
        *zl = zi;
        rz_new += ri * zi;
        rr += ri * ri;
    }
    (rz_new, rr)
}

/// `p = z + beta p` over equal-length slices.
#[inline(always)]
fn direction(p: &mut [f64], z: &[f64], beta: f64) {
    for (pl, &zl) in p.iter_mut().zip(z) {
        *pl = zl + beta * *pl;
    }
}

/// The Jacobi preconditioner of `I + L_a`: `1 / (1 + sum_j a_lj)` per vertex.
fn jacobi_inv_diag(m: &Model<'_>, a: &[f64]) -> Vec<f64> {
    let off = &m.graph.offsets;
    (0..m.n())
        .map(|l| 1.0 / (1.0 + a[off[l]..off[l + 1]].iter().sum::<f64>()))
        .collect()
}

/// Rows `l0..l0 + q.len()` of `q = (I + L_a) p` as [`apply_system`], returning `pq0`
/// plus their `p_l q_l`, added in vertex order.
pub(crate) fn apply_system_dot(
    g: &InRange<'_>,
    a: &[f64],
    p: &[f64],
    q: &mut [f64],
    l0: usize,
    pq0: f64,
) -> f64 {
    let off = &g.graph.offsets;
    let nb = &g.graph.neighbors;
    // the gather below skips bounds checks: every neighbour is < n (InRange)
    assert!(p.len() == g.n && l0 + q.len() <= g.n);
    let mut pq = pq0;
    for (i, ql) in q.iter_mut().enumerate() {
        let l = l0 + i;
        let pl = p[l];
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
pub(crate) mod tests {
    use super::*;
    use crate::SolveParams;
    use rand::{Rng, SeedableRng};

    /// A level-`level` icosphere's graph (2562 vertices at level 4, 40,962 at 6: not
    /// multiples of 8) with random `f` in [-1, 1), weights in [0.1, 1) and symmetric
    /// lagged coefficients (`a_lj = a_jl`, as the IRLS's are) in [0, a_max), from `seed`.
    /// Also the fixture of `cg_f32`'s tests.
    pub(crate) fn random_system(
        seed: u64,
        level: u32,
        a_max: f64,
    ) -> (mesh_io::VertexGraph, Vec<f64>, Vec<f64>, Vec<f64>) {
        let mesh = curvature::shapes::icosphere(1.0, level).unwrap();
        let g = mesh_io::VertexGraph::new(&mesh);
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
        let n = mesh.n_vertices();
        let f: Vec<f64> = (0..n).map(|_| rng.gen_range(-1.0..1.0)).collect();
        let w: Vec<f64> = (0..g.neighbors.len())
            .map(|_| rng.gen_range(0.1..1.0))
            .collect();
        let raw: Vec<f64> = (0..g.neighbors.len())
            .map(|_| rng.gen_range(0.0..a_max))
            .collect();
        let mirror = crate::graph_check::mirror_index(&g);
        let a = (0..raw.len()).map(|e| raw[e].max(raw[mirror[e]])).collect();
        (g, f, w, a)
    }

    #[test]
    fn fused_pcg_matches_the_textbook_loop_bit_for_bit() {
        let (g, f, w, a) = random_system(7, 4, 50.0);
        let n = f.len();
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

    /// The chunked (parallel) passes: the same number of steps, iterates within rounding
    /// of the one-pass loop, and the same bits on one thread and on two.
    #[test]
    fn chunked_pcg_is_the_loop_up_to_rounding_whatever_the_thread_count() {
        let (g, f, w, a) = random_system(8, 4, 5.0);
        let m = Model::new_unchecked(&g, &w, &f, None, &SolveParams::default());
        let run = |threads: usize, chunk: Option<usize>| {
            let mut x = f.clone();
            let out = rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .unwrap()
                .install(|| pcg_chunked(&m, &a, &f, &mut x, 30, 0.0, chunk));
            (out, x)
        };
        let ((s1, r1), x1) = run(1, Some(300));
        let ((s2, r2), x2) = run(2, Some(300));
        assert_eq!((s1, r1.to_bits()), (s2, r2.to_bits()));
        assert!(x1.iter().zip(&x2).all(|(p, q)| p.to_bits() == q.to_bits()));
        let ((s0, _), x0) = run(1, None);
        assert_eq!(s0, s1);
        let scale = x0.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        let diff = x0
            .iter()
            .zip(&x1)
            .fold(0.0f64, |m, (p, q)| m.max((p - q).abs()));
        assert!(
            diff <= 1e-10 * scale,
            "chunked vs one pass: {diff:e} of {scale:e}"
        );
    }
}
