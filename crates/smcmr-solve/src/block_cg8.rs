//! Eight channels of Jacobi-preconditioned conjugate gradients in single precision, one
//! AVX2 vector per vertex: the separate mode's lagged systems `(I + L_{a_c}) x_c = rhs_c`
//! on the meshes below [`crate::block_cg::PAR_FROM_VERTICES`] vertices.
//!
//! The algorithm is [`crate::block_cg::pcg_block`]'s, channel by channel (its own step,
//! `beta`, residual and stop per channel), with the vectors `x, r, z, p, q`, the
//! coefficients and the preconditioner stored and combined in `f32`, and every inner
//! product (`p.q`, `r.z`, `|r|^2`, `|rhs|^2`) accumulated in `f64` in vertex order. The
//! steps `rz / pq` and `rz_new / rz` are formed in `f64` and rounded to `f32`. Why: one
//! pass over the graph serves all eight spectral channels where the `f64` CG needed two
//! groups of four, with every vector and coefficient in half the bytes (one 32-byte
//! neighbour gather and one 32-byte coefficient load per entry for eight channels). On the
//! benchmark (76 meshes, spectral mode) that took a quarter of the CPU time of the whole
//! mode. Tried and dropped: Jacobi as a symmetric scaling (`S A S`, no `z` and no
//! preconditioner stream, one operation less per neighbour) measured no gain: the passes
//! wait on their gathers and streams, not on arithmetic.
//!
//! Accuracy: `f32` carries a relative rounding of 6e-8 per operation. The IRLS runs a
//! fixed cap of CG steps (100) far from the CG's own floor, so the iterates are the
//! double-precision ones to the CG's rounding sensitivity, not bit for bit (measured on
//! the whole benchmark in `docs/results/README.md`; tested here against the `f64` CG).
//!
//! Determinism: the AVX2 kernels and the plain loops do the same scalar operations per
//! lane in the same order (multiply, then add; no FMA), so the bits do not depend on the
//! CPU (tested).

use crate::block_cg::BlockCgStats;
use crate::graph_check::InRange;
use mesh_io::VertexGraph;

/// Channels per block (one AVX2 vector of `f32`).
pub(crate) const LANES: usize = 8;

/// Solves the up to eight systems `(I + L_{a_c}) x_c = rhs_c` of the vertex-major blocks
/// `rhs`, `x` (`x[l * 8 + c]`, length `n * 8`) with the edge-major coefficients `a`
/// (`a[e * 8 + c]`, aligned with `graph.neighbors`), warm-started from `x`, Jacobi
/// preconditioner `1 / (1 + sum_j a_c,lj)`. Channel `c` stops when its recurrence residual
/// `|r_c| <= rtol |rhs_c|` (a zero lane stops at once), after `max_iter` steps, or on a
/// breakdown (`p^T A p <= 0` or NaN); the others go on. Cost per step: one pass over the
/// entries with one 32-byte coefficient and one 32-byte neighbour load each, plus O(n).
///
/// # Panics
/// If the lengths are not `n * 8` and `#entries * 8`, or a neighbour index is `>= n`.
pub(crate) fn pcg_block8(
    graph: &VertexGraph,
    a: &[f32],
    rhs: &[f32],
    x: &mut [f32],
    max_iter: usize,
    rtol: f64,
) -> BlockCgStats {
    let n = graph.n_vertices();
    assert!(rhs.len() == n * LANES && x.len() == n * LANES);
    assert!(a.len() == graph.neighbors.len() * LANES);
    let checked = InRange::new(graph);
    let k = Kernels::detect();
    let inv_diag = inverse_diagonal(graph, a);
    let mut r = vec![0.0f32; n * LANES];
    k.apply(&checked, a, x, &mut r);
    for (rl, &bl) in r.iter_mut().zip(rhs) {
        *rl = bl - *rl;
    }
    let mut rhs_norm = [0.0f64; LANES];
    let mut rz = [0.0f64; LANES];
    let mut rr = [0.0f64; LANES];
    let mut z = vec![0.0f32; n * LANES];
    for l in 0..n {
        for c in 0..LANES {
            let i = l * LANES + c;
            rhs_norm[c] += f64::from(rhs[i]) * f64::from(rhs[i]);
            z[i] = r[i] * inv_diag[i];
            rz[c] += f64::from(r[i]) * f64::from(z[i]);
            rr[c] += f64::from(r[i]) * f64::from(r[i]);
        }
    }
    let rhs_norm = rhs_norm.map(f64::sqrt);
    let mut rn = rr.map(f64::sqrt);
    let target = rhs_norm.map(|b| rtol * b);
    let mut p = z.clone();
    let mut q = vec![0.0f32; n * LANES];
    let mut steps = [0usize; LANES];
    let mut active = [true; LANES];
    for _ in 0..max_iter {
        for c in 0..LANES {
            if active[c] && (rn[c] <= target[c] || rn[c] == 0.0) {
                active[c] = false;
            }
        }
        if !active.iter().any(|&v| v) {
            break;
        }
        let pq = k.apply(&checked, a, &p, &mut q);
        let mut step = [0.0f32; LANES];
        for c in 0..LANES {
            if active[c] && (pq[c].is_nan() || pq[c] <= 0.0) {
                active[c] = false;
            }
            if active[c] {
                step[c] = (rz[c] / pq[c]) as f32;
            }
        }
        let (rz_new, r2) = k.update(x, &mut r, &mut z, &p, &q, &inv_diag, &step, &active);
        let mut beta = [0.0f32; LANES];
        for c in 0..LANES {
            if active[c] {
                beta[c] = (rz_new[c] / rz[c]) as f32;
            }
        }
        // inactive lanes' p is never used again (their x, r, z are left alone)
        k.p_update(&mut p, &z, &beta);
        for c in 0..LANES {
            if active[c] {
                rz[c] = rz_new[c];
                rn[c] = r2[c].sqrt();
                steps[c] += 1;
            }
        }
    }
    BlockCgStats::from_norms(steps.to_vec(), rn.to_vec(), rhs_norm.to_vec())
}

/// `inv_diag[l * 8 + c] = 1 / (1 + sum_j a_c,lj)`, summed in `f32` in entry order.
fn inverse_diagonal(graph: &VertexGraph, a: &[f32]) -> Vec<f32> {
    let off = &graph.offsets;
    let n = graph.n_vertices();
    let mut out = vec![0.0f32; n * LANES];
    for (l, il) in out.chunks_exact_mut(LANES).enumerate() {
        let mut s = [0.0f32; LANES];
        for e in off[l]..off[l + 1] {
            for (sc, &ac) in s.iter_mut().zip(&a[e * LANES..(e + 1) * LANES]) {
                *sc += ac;
            }
        }
        for (v, sc) in il.iter_mut().zip(s) {
            *v = 1.0 / (1.0 + sc);
        }
    }
    out
}

/// The three passes of a CG step, in AVX2 or in plain loops (the same bits).
#[derive(Clone, Copy)]
struct Kernels {
    avx2: bool,
}

impl Kernels {
    fn detect() -> Self {
        #[cfg(target_arch = "x86_64")]
        {
            Kernels {
                avx2: std::arch::is_x86_feature_detected!("avx2"),
            }
        }
        #[cfg(not(target_arch = "x86_64"))]
        {
            Kernels { avx2: false }
        }
    }

    /// `q = (I + L_a) p` per lane; returns `p_c . q_c` per lane, summed in vertex order.
    fn apply(self, graph: &InRange<'_>, a: &[f32], p: &[f32], q: &mut [f32]) -> [f64; LANES] {
        let n = graph.n;
        assert!(p.len() == n * LANES && q.len() == n * LANES);
        assert!(a.len() == graph.graph.neighbors.len() * LANES);
        #[cfg(target_arch = "x86_64")]
        if self.avx2 {
            // SAFETY: the CPU has AVX2 (detected); lengths and indices checked above and
            // by `InRange`.
            return unsafe { apply_avx2(graph, a, p, q) };
        }
        apply_scalar(graph, a, p, q)
    }

    /// `x += step p`, `r -= step q`, `z = r inv_diag` on the active lanes (the others keep
    /// theirs); returns `r.z` and `|r|^2` of the active lanes (0 elsewhere).
    #[allow(clippy::too_many_arguments)]
    fn update(
        self,
        x: &mut [f32],
        r: &mut [f32],
        z: &mut [f32],
        p: &[f32],
        q: &[f32],
        inv_diag: &[f32],
        step: &[f32; LANES],
        act: &[bool; LANES],
    ) -> ([f64; LANES], [f64; LANES]) {
        let len = x.len();
        assert!(len.is_multiple_of(LANES));
        assert!(r.len() == len && z.len() == len && p.len() == len && q.len() == len);
        assert!(inv_diag.len() == len);
        #[cfg(target_arch = "x86_64")]
        if self.avx2 {
            // SAFETY: the CPU has AVX2 (detected); lengths checked above.
            return unsafe { update_avx2(x, r, z, p, q, inv_diag, step, act) };
        }
        update_scalar(x, r, z, p, q, inv_diag, step, act)
    }

    /// `p = z + beta p` per lane.
    fn p_update(self, p: &mut [f32], z: &[f32], beta: &[f32; LANES]) {
        assert!(p.len() == z.len() && p.len().is_multiple_of(LANES));
        #[cfg(target_arch = "x86_64")]
        if self.avx2 {
            // SAFETY: the CPU has AVX2 (detected); lengths checked above.
            unsafe { p_update_avx2(p, z, beta) };
            return;
        }
        for (pl, zl) in p.chunks_exact_mut(LANES).zip(z.chunks_exact(LANES)) {
            for c in 0..LANES {
                pl[c] = zl[c] + beta[c] * pl[c];
            }
        }
    }
}

/// [`Kernels::apply`] in plain Rust (the fallback, and the reference of [`apply_avx2`]).
fn apply_scalar(graph: &InRange<'_>, a: &[f32], p: &[f32], q: &mut [f32]) -> [f64; LANES] {
    let off = &graph.graph.offsets;
    let nb = &graph.graph.neighbors;
    let mut dot = [0.0f64; LANES];
    for l in 0..graph.n {
        let pl: [f32; LANES] = std::array::from_fn(|c| p[l * LANES + c]);
        let mut s = pl;
        for e in off[l]..off[l + 1] {
            let j = nb[e] as usize;
            for c in 0..LANES {
                s[c] += a[e * LANES + c] * (pl[c] - p[j * LANES + c]);
            }
        }
        q[l * LANES..(l + 1) * LANES].copy_from_slice(&s);
        for c in 0..LANES {
            dot[c] += f64::from(pl[c]) * f64::from(s[c]);
        }
    }
    dot
}

/// [`Kernels::update`] in plain Rust.
#[allow(clippy::too_many_arguments)]
fn update_scalar(
    x: &mut [f32],
    r: &mut [f32],
    z: &mut [f32],
    p: &[f32],
    q: &[f32],
    inv_diag: &[f32],
    step: &[f32; LANES],
    act: &[bool; LANES],
) -> ([f64; LANES], [f64; LANES]) {
    let mut rz = [0.0f64; LANES];
    let mut r2 = [0.0f64; LANES];
    for i in (0..x.len()).step_by(LANES) {
        for c in 0..LANES {
            if !act[c] {
                continue;
            }
            let k = i + c;
            x[k] += step[c] * p[k];
            let ri = r[k] - step[c] * q[k];
            r[k] = ri;
            let zi = ri * inv_diag[k];
            z[k] = zi;
            rz[c] += f64::from(ri) * f64::from(zi);
            r2[c] += f64::from(ri) * f64::from(ri);
        }
    }
    (rz, r2)
}

/// The two `f64` halves of an `f32` vector (lanes 0-3 and 4-7).
///
/// # Safety
/// The CPU must support AVX2.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
#[inline]
unsafe fn halves(v: std::arch::x86_64::__m256) -> [std::arch::x86_64::__m256d; 2] {
    use std::arch::x86_64::*;
    [
        _mm256_cvtps_pd(_mm256_castps256_ps128(v)),
        _mm256_cvtps_pd(_mm256_extractf128_ps(v, 1)),
    ]
}

/// Stores the two `f64` accumulators of [`halves`] as eight lanes.
///
/// # Safety
/// The CPU must support AVX2.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
#[inline]
unsafe fn lanes_of(v: [std::arch::x86_64::__m256d; 2]) -> [f64; LANES] {
    use std::arch::x86_64::*;
    let mut out = [0.0f64; LANES];
    _mm256_storeu_pd(out.as_mut_ptr(), v[0]);
    _mm256_storeu_pd(out.as_mut_ptr().add(4), v[1]);
    out
}

/// [`apply_scalar`] in AVX2 intrinsics, one vertex's eight lanes per vector.
///
/// # Safety
/// The CPU must support AVX2; the lengths are those [`Kernels::apply`] checks.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn apply_avx2(graph: &InRange<'_>, a: &[f32], p: &[f32], q: &mut [f32]) -> [f64; LANES] {
    use std::arch::x86_64::*;
    let off = &graph.graph.offsets;
    let nb = &graph.graph.neighbors;
    let (pp, ap, qp) = (p.as_ptr(), a.as_ptr(), q.as_mut_ptr());
    let mut dot = [_mm256_setzero_pd(); 2];
    for l in 0..graph.n {
        let pl = _mm256_loadu_ps(pp.add(l * LANES));
        let mut s = pl;
        for e in *off.get_unchecked(l)..*off.get_unchecked(l + 1) {
            let j = *nb.get_unchecked(e) as usize;
            let pj = _mm256_loadu_ps(pp.add(j * LANES));
            let ae = _mm256_loadu_ps(ap.add(e * LANES));
            s = _mm256_add_ps(s, _mm256_mul_ps(ae, _mm256_sub_ps(pl, pj)));
        }
        _mm256_storeu_ps(qp.add(l * LANES), s);
        let (ph, sh) = (halves(pl), halves(s));
        for h in 0..2 {
            dot[h] = _mm256_add_pd(dot[h], _mm256_mul_pd(ph[h], sh[h]));
        }
    }
    lanes_of(dot)
}

/// [`update_scalar`] in AVX2 intrinsics: the stopped lanes are blended back to their old
/// values and masked out of the sums.
///
/// # Safety
/// The CPU must support AVX2; the lengths are those [`Kernels::update`] checks.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
#[allow(clippy::too_many_arguments)]
unsafe fn update_avx2(
    x: &mut [f32],
    r: &mut [f32],
    z: &mut [f32],
    p: &[f32],
    q: &[f32],
    inv_diag: &[f32],
    step: &[f32; LANES],
    act: &[bool; LANES],
) -> ([f64; LANES], [f64; LANES]) {
    use std::arch::x86_64::*;
    let on = |c: usize| if act[c] { -1i32 } else { 0 };
    let mk = _mm256_castsi256_ps(_mm256_setr_epi32(
        on(0),
        on(1),
        on(2),
        on(3),
        on(4),
        on(5),
        on(6),
        on(7),
    ));
    let st = _mm256_loadu_ps(step.as_ptr());
    let (xp, rp, zp) = (x.as_mut_ptr(), r.as_mut_ptr(), z.as_mut_ptr());
    let (pp, qp, dp) = (p.as_ptr(), q.as_ptr(), inv_diag.as_ptr());
    let mut rz = [_mm256_setzero_pd(); 2];
    let mut r2 = [_mm256_setzero_pd(); 2];
    let mut i = 0;
    while i < x.len() {
        let xv = _mm256_loadu_ps(xp.add(i));
        let rv = _mm256_loadu_ps(rp.add(i));
        let zv = _mm256_loadu_ps(zp.add(i));
        let xi = _mm256_add_ps(xv, _mm256_mul_ps(st, _mm256_loadu_ps(pp.add(i))));
        let ri = _mm256_sub_ps(rv, _mm256_mul_ps(st, _mm256_loadu_ps(qp.add(i))));
        let zi = _mm256_mul_ps(ri, _mm256_loadu_ps(dp.add(i)));
        _mm256_storeu_ps(xp.add(i), _mm256_blendv_ps(xv, xi, mk));
        _mm256_storeu_ps(rp.add(i), _mm256_blendv_ps(rv, ri, mk));
        _mm256_storeu_ps(zp.add(i), _mm256_blendv_ps(zv, zi, mk));
        // stopped lanes contribute 0 * 0
        let (rh, zh) = (halves(_mm256_and_ps(ri, mk)), halves(_mm256_and_ps(zi, mk)));
        for h in 0..2 {
            rz[h] = _mm256_add_pd(rz[h], _mm256_mul_pd(rh[h], zh[h]));
            r2[h] = _mm256_add_pd(r2[h], _mm256_mul_pd(rh[h], rh[h]));
        }
        i += LANES;
    }
    let (mut rz, mut r2) = (lanes_of(rz), lanes_of(r2));
    for c in 0..LANES {
        if !act[c] {
            // the plain loop's untouched sums (a masked lane added +0.0 products)
            rz[c] = 0.0;
            r2[c] = 0.0;
        }
    }
    (rz, r2)
}

/// `p = z + beta p` in AVX2 intrinsics (multiply, then add).
///
/// # Safety
/// The CPU must support AVX2; `p.len() == z.len()`, a multiple of 8.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn p_update_avx2(p: &mut [f32], z: &[f32], beta: &[f32; LANES]) {
    use std::arch::x86_64::*;
    let bv = _mm256_loadu_ps(beta.as_ptr());
    let (pp, zp) = (p.as_mut_ptr(), z.as_ptr());
    let mut i = 0;
    while i < p.len() {
        let v = _mm256_mul_ps(bv, _mm256_loadu_ps(pp.add(i)));
        _mm256_storeu_ps(pp.add(i), _mm256_add_ps(_mm256_loadu_ps(zp.add(i)), v));
        i += LANES;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::block_cg::{pcg_block, Coefs};
    use rand::{Rng, SeedableRng};

    /// A ring of `n` vertices with chords to `l +- 3`: every row has 4 neighbours.
    fn ring(n: usize) -> VertexGraph {
        let mut offsets = vec![0usize];
        let mut neighbors = Vec::new();
        for l in 0..n {
            let mut row: Vec<u32> = [n - 3, n - 1, 1, 3]
                .iter()
                .map(|&d| ((l + d) % n) as u32)
                .collect();
            row.sort_unstable();
            neighbors.extend(row);
            offsets.push(neighbors.len());
        }
        VertexGraph { offsets, neighbors }
    }

    /// Symmetric per-lane coefficients `a[e * 8 + c] = a_c(min(l, j), max(l, j))`, spread
    /// over four decades as the lagged coefficients are; lane 7 is zero padding.
    fn coefficients(g: &VertexGraph, rng: &mut rand_chacha::ChaCha8Rng) -> Vec<f64> {
        let n = g.n_vertices();
        let mut table = std::collections::HashMap::new();
        let mut a = vec![0.0f64; g.neighbors.len() * LANES];
        for l in 0..n {
            for e in g.offsets[l]..g.offsets[l + 1] {
                let j = g.neighbors[e] as usize;
                let key = (l.min(j), l.max(j));
                let v: [f64; LANES] = *table.entry(key).or_insert_with(|| {
                    std::array::from_fn(|c| {
                        if c == 7 {
                            0.0
                        } else {
                            10f64.powf(rng.gen_range(-2.0..2.0))
                        }
                    })
                });
                a[e * LANES..(e + 1) * LANES].copy_from_slice(&v);
            }
        }
        a
    }

    fn to_f32(v: &[f64]) -> Vec<f32> {
        v.iter().map(|&x| x as f32).collect()
    }

    /// The AVX2 kernels are the plain loops bit for bit, with some lanes stopped.
    #[cfg(target_arch = "x86_64")]
    #[test]
    fn avx2_kernels_are_the_plain_loops() {
        if !std::arch::is_x86_feature_detected!("avx2") {
            eprintln!("skipped: this CPU has no AVX2");
            return;
        }
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
        let g = ring(53);
        let n = g.n_vertices();
        let a = to_f32(&coefficients(&g, &mut rng));
        let mut v = || -> Vec<f32> { (0..n * LANES).map(|_| rng.gen_range(-2.0..2.0)).collect() };
        let (x, r, z, p, q, dg) = (v(), v(), v(), v(), v(), v());
        let checked = InRange::new(&g);
        let (mut q1, mut q2) = (q.clone(), q.clone());
        let d1 = apply_scalar(&checked, &a, &p, &mut q1);
        // SAFETY: AVX2 checked above; lengths as Kernels::apply checks
        let d2 = unsafe { apply_avx2(&checked, &a, &p, &mut q2) };
        let same = |u: &[f32], w: &[f32]| u.iter().zip(w).all(|(a, b)| a.to_bits() == b.to_bits());
        let same64 =
            |u: &[f64], w: &[f64]| u.iter().zip(w).all(|(a, b)| a.to_bits() == b.to_bits());
        assert!(same(&q1, &q2) && same64(&d1, &d2));
        let step: [f32; LANES] = std::array::from_fn(|c| 0.1 + c as f32 * 0.37);
        let act: [bool; LANES] = std::array::from_fn(|c| c % 3 != 1);
        let (mut x1, mut r1, mut z1) = (x.clone(), r.clone(), z.clone());
        let (mut x2, mut r2, mut z2) = (x.clone(), r.clone(), z.clone());
        let s1 = update_scalar(&mut x1, &mut r1, &mut z1, &p, &q, &dg, &step, &act);
        // SAFETY: AVX2 checked above; equal lengths, a multiple of 8
        let s2 = unsafe { update_avx2(&mut x2, &mut r2, &mut z2, &p, &q, &dg, &step, &act) };
        assert!(same(&x1, &x2) && same(&r1, &r2) && same(&z1, &z2));
        assert!(same64(&s1.0, &s2.0) && same64(&s1.1, &s2.1));
        // the stopped lanes kept their values
        for i in (1..n * LANES).step_by(LANES) {
            assert_eq!(x1[i].to_bits(), x[i].to_bits());
        }
        let beta: [f32; LANES] = std::array::from_fn(|c| 0.3 * c as f32 - 1.0);
        let (mut p1, mut p2) = (p.clone(), p.clone());
        Kernels { avx2: false }.p_update(&mut p1, &z, &beta);
        Kernels { avx2: true }.p_update(&mut p2, &z, &beta);
        assert!(same(&p1, &p2));
    }

    /// Run to convergence, each lane's solution solves its own system to a relative
    /// residual (recomputed in `f64` from the returned `x`) of single precision's order,
    /// and agrees with the double-precision batched CG; the zero padding lane stays zero.
    /// After the benchmark's cap of 100 steps from the same start the two CGs agree to
    /// the `f32` CG's rounding sensitivity.
    #[test]
    fn single_precision_block_solves_each_lane_and_tracks_the_f64_cg() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(11);
        let g = ring(400);
        let n = g.n_vertices();
        let a = coefficients(&g, &mut rng);
        let mut rhs: Vec<f64> = (0..n * LANES).map(|_| rng.gen_range(-1.0..1.0)).collect();
        for l in 0..n {
            rhs[l * LANES + 7] = 0.0;
        }
        let (a32, rhs32) = (to_f32(&a), to_f32(&rhs));
        let mut x32 = vec![0.0f32; n * LANES];
        let st = pcg_block8(&g, &a32, &rhs32, &mut x32, 2000, 1e-6);
        assert_eq!(st.steps[7], 0);
        assert!(x32.iter().skip(7).step_by(LANES).all(|&v| v == 0.0));
        // the true residual of the rounded system, in f64
        let x: Vec<f64> = x32.iter().map(|&v| f64::from(v)).collect();
        let (a_r, rhs_r): (Vec<f64>, Vec<f64>) = (
            a32.iter().map(|&v| f64::from(v)).collect(),
            rhs32.iter().map(|&v| f64::from(v)).collect(),
        );
        for c in 0..7 {
            let (mut res, mut bn) = (0.0, 0.0);
            for l in 0..n {
                let mut ax = x[l * LANES + c];
                for e in g.offsets[l]..g.offsets[l + 1] {
                    let j = g.neighbors[e] as usize;
                    ax += a_r[e * LANES + c] * (x[l * LANES + c] - x[j * LANES + c]);
                }
                res += (rhs_r[l * LANES + c] - ax).powi(2);
                bn += rhs_r[l * LANES + c].powi(2);
            }
            let rel = (res / bn).sqrt();
            assert!(rel < 1e-5, "lane {c}: true relative residual {rel}");
            assert!(st.steps[c] > 10 && st.rel_residual[c] <= 1e-6);
        }
        // against the f64 CG, both converged
        let mut x64 = vec![0.0f64; n * LANES];
        pcg_block(
            &g,
            Coefs::PerChannel(&a),
            &rhs,
            &mut x64,
            LANES,
            2000,
            1e-12,
            false,
        );
        let err = x64
            .iter()
            .zip(&x)
            .map(|(u, v)| (u - v).abs())
            .fold(0.0, f64::max);
        let size = x64.iter().map(|u| u.abs()).fold(0.0, f64::max);
        assert!(err < 1e-4 * size, "converged f32 vs f64: {err} of {size}");
        // a capped run from the same start: close to the f64 iterate, not equal
        let mut x32c = vec![0.0f32; n * LANES];
        pcg_block8(&g, &a32, &rhs32, &mut x32c, 30, 0.0);
        let mut x64c = vec![0.0f64; n * LANES];
        pcg_block(
            &g,
            Coefs::PerChannel(&a),
            &rhs,
            &mut x64c,
            LANES,
            30,
            0.0,
            false,
        );
        let err = x64c
            .iter()
            .zip(&x32c)
            .map(|(u, &v)| (u - f64::from(v)).abs())
            .fold(0.0, f64::max);
        assert!(err < 1e-3 * size, "30 steps, f32 vs f64: {err} of {size}");
    }
}
