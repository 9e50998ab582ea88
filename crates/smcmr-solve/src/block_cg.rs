//! Multi-right-hand-side Jacobi-preconditioned conjugate gradients: `d` systems
//! `(I + L_{a_c}) x_c = rhs_c` on one graph, advanced together so that every step streams
//! the graph (neighbour indices) and the coefficients once for all channels.
//!
//! The coefficients are either one matrix for every channel ([`Coefs::Shared`], the
//! coupled mode) or one matrix per channel ([`Coefs::PerChannel`], the separate mode's
//! lagged systems, stored edge-major: `a[e * d + c]`). Each channel keeps its own CG
//! scalars (step, `beta`, residual, stop), so the iterates are channel by channel those of
//! the single-right-hand-side [`crate::cg`] loop (bit for bit: every sum runs over
//! vertices in the same order, and no operation is fused; tested). This is "several CGs
//! sharing the matrix pass", not O'Leary's block CG with a shared Krylov space: the latter
//! couples the channels' search directions and needs d x d solves and deflation when
//! right-hand sides become dependent, for a step-count gain that the early-stopped IRLS
//! (a fixed cap of CG steps) would not use. The win is memory traffic and vector width:
//! the vertex-major block reads `x_j` for all channels from one cache line and the index
//! `j` once where `d` separate solves read the indices and `x_j` `d` times, and the
//! channel loop runs in SIMD lanes (AVX2 when the CPU has it, chosen at run time; the
//! lanes do the same scalar operations, so the bits do not depend on the CPU).

use crate::graph_check::InRange;
use mesh_io::VertexGraph;
use rayon::prelude::*;

/// Per channel: CG steps taken and the final relative residual `|rhs_c - A x_c| / |rhs_c|`
/// (0 for `rhs_c = 0`).
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct BlockCgStats {
    pub steps: Vec<usize>,
    pub rel_residual: Vec<f64>,
    /// `|rhs_c - A x_c|_2` and `|rhs_c|_2`, to combine into block norms.
    pub residual: Vec<f64>,
    pub rhs_norm: Vec<f64>,
}

impl BlockCgStats {
    /// The stats of a finished solve from its per-channel step counts, final residual
    /// norms `|r_c|` and right-hand-side norms `|rhs_c|` (relative residual 0 for
    /// `rhs_c = 0`).
    pub fn from_norms(steps: Vec<usize>, residual: Vec<f64>, rhs_norm: Vec<f64>) -> Self {
        let rel_residual = residual
            .iter()
            .zip(&rhs_norm)
            .map(|(r, b)| if *b > 0.0 { r / b } else { 0.0 })
            .collect();
        BlockCgStats {
            steps,
            rel_residual,
            residual,
            rhs_norm,
        }
    }
}

/// The coefficients `a` of the `d` systems, aligned with `graph.neighbors`.
#[derive(Clone, Copy, Debug)]
pub(crate) enum Coefs<'a> {
    /// One matrix for every channel: `a[e]`, length #entries.
    Shared(&'a [f64]),
    /// One matrix per channel, edge-major: `a[e * d + c]`, length #entries x d.
    PerChannel(&'a [f64]),
    /// As `PerChannel`, stored in single precision (half the stream of the matrix pass;
    /// the arithmetic stays double: the system solved is the one with the rounded
    /// coefficients, still symmetric and diagonally dominant).
    PerChannelF32(&'a [f32]),
}

/// A stored coefficient: read as `f64`.
pub(crate) trait Coef: Copy + Send + Sync {
    fn get(self) -> f64;
    /// The slice itself when the coefficients are `f64` (the AVX2 matrix pass reads
    /// those directly), `None` otherwise.
    fn as_f64(a: &[Self]) -> Option<&[f64]>;
}

impl Coef for f64 {
    #[inline(always)]
    fn get(self) -> f64 {
        self
    }
    #[inline(always)]
    fn as_f64(a: &[f64]) -> Option<&[f64]> {
        Some(a)
    }
}

impl Coef for f32 {
    #[inline(always)]
    fn get(self) -> f64 {
        f64::from(self)
    }
    #[inline(always)]
    fn as_f64(_: &[f32]) -> Option<&[f64]> {
        None
    }
}

/// Solves `(I + L_{a_c}) x_c = rhs_c` for the `d` channels of the vertex-major blocks
/// `rhs` and `x` (`x[l * d + c]`), warm-started from `x`, with the Jacobi preconditioner
/// `1 / (1 + sum_j a_c,lj)`. Channel `c` stops when `|rhs_c - A x_c| <= rtol |rhs_c|`,
/// after `max_iter` steps, or on a breakdown (`p^T A p <= 0`); the others go on. Every
/// step decreases each channel's quadratic `1/2 x_c^T A x_c - rhs_c^T x_c`. Cost per step
/// one pass over the entries (with `d` values per neighbour) plus O(n d).
///
/// `par`: run the row loops of every step on the rayon pool, in fixed chunks of
/// [`PAR_ROWS`] rows whose partial sums are added in chunk order (deterministic whatever
/// the thread count, but summed in another order than the sequential loop: the same
/// iterates to rounding, not bit for bit). For one large mesh, where the separate mode
/// then solves its channel groups one after the other instead of two at once.
#[allow(clippy::too_many_arguments)]
pub(crate) fn pcg_block(
    graph: &VertexGraph,
    a: Coefs<'_>,
    rhs: &[f64],
    x: &mut [f64],
    d: usize,
    max_iter: usize,
    rtol: f64,
    par: bool,
) -> BlockCgStats {
    #[cfg(target_arch = "x86_64")]
    {
        if std::arch::is_x86_feature_detected!("avx2") {
            // SAFETY: the CPU has AVX2 (checked just above).
            return unsafe { pcg_block_avx2(graph, a, rhs, x, d, max_iter, rtol, par) };
        }
    }
    pcg_block_dispatch(graph, a, rhs, x, d, max_iter, rtol, par)
}

/// Rows per chunk of the parallel loops of [`pcg_block`] (`par`): large enough that a
/// chunk's work (about 0.1-0.5 ms) dwarfs the pool's hand-off, small enough to balance
/// two threads.
pub(crate) const PAR_ROWS: usize = 16_384;

/// Graphs from this many vertices run [`pcg_block`] with `par` (one large mesh; the
/// benchmark's meshes, at most 28k vertices, keep the sequential loops and their bits).
pub(crate) const PAR_FROM_VERTICES: usize = 200_000;

/// [`pcg_block_dispatch`] compiled with AVX2 enabled (the inlined channel loops then use
/// 4-wide vectors; AVX2 without FMA, so every operation rounds as the scalar one).
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
#[allow(clippy::too_many_arguments)]
unsafe fn pcg_block_avx2(
    graph: &VertexGraph,
    a: Coefs<'_>,
    rhs: &[f64],
    x: &mut [f64],
    d: usize,
    max_iter: usize,
    rtol: f64,
    par: bool,
) -> BlockCgStats {
    pcg_block_dispatch(graph, a, rhs, x, d, max_iter, rtol, par)
}

#[inline(always)]
#[allow(clippy::too_many_arguments)]
fn pcg_block_dispatch(
    graph: &VertexGraph,
    a: Coefs<'_>,
    rhs: &[f64],
    x: &mut [f64],
    d: usize,
    max_iter: usize,
    rtol: f64,
    par: bool,
) -> BlockCgStats {
    // the channel loops are short: with the count known at compile time they unroll and
    // vectorise (the per-channel arithmetic, hence every bit, is the same either way)
    macro_rules! fixed {
        ($($k:literal)*) => {
            match (d, a) {
                $(($k, Coefs::Shared(a)) => pcg_block_n::<$k, true, f64>(graph, a, rhs, x, d, max_iter, rtol, par),
                  ($k, Coefs::PerChannel(a)) => pcg_block_n::<$k, false, f64>(graph, a, rhs, x, d, max_iter, rtol, par),)*
                (_, Coefs::Shared(a)) => pcg_block_n::<0, true, f64>(graph, a, rhs, x, d, max_iter, rtol, par),
                (_, Coefs::PerChannel(a)) => pcg_block_n::<0, false, f64>(graph, a, rhs, x, d, max_iter, rtol, par),
                $(($k, Coefs::PerChannelF32(a)) => pcg_block_n::<$k, false, f32>(graph, a, rhs, x, d, max_iter, rtol, par),)*
                (_, Coefs::PerChannelF32(a)) => pcg_block_n::<0, false, f32>(graph, a, rhs, x, d, max_iter, rtol, par),
            }
        };
    }
    fixed!(1 2 3 4 5 6 7 8 9 10 11 12 13 14 15 16)
}

/// [`pcg_block`] with `D` channels fixed at compile time (`D = 0`: any `d`) and the
/// coefficients shared (`SHARED`, `a[e]`) or per channel (`a[e * d + c]`).
#[inline(always)]
#[allow(clippy::too_many_arguments)]
fn pcg_block_n<const D: usize, const SHARED: bool, T: Coef>(
    graph: &VertexGraph,
    a: &[T],
    rhs: &[f64],
    x: &mut [f64],
    d: usize,
    max_iter: usize,
    rtol: f64,
    par: bool,
) -> BlockCgStats {
    let d = if D > 0 { D } else { d };
    // the chunked loops need the channel count at compile time
    let par = par && D > 0;
    let n = graph.n_vertices();
    if d == 0 {
        let none = Vec::new();
        return BlockCgStats {
            steps: Vec::new(),
            rel_residual: none.clone(),
            residual: none.clone(),
            rhs_norm: none,
        };
    }
    let off = &graph.offsets;
    // inv_diag[l * d + c] = 1 / (1 + sum_j a_c,lj), summed over j in entry order
    let mut inv_diag = vec![0.0; n * d];
    let mut sums = vec![0.0; if SHARED { 0 } else { d }];
    for (l, il) in inv_diag.chunks_exact_mut(d).enumerate() {
        if SHARED {
            let v = 1.0 / (1.0 + a[off[l]..off[l + 1]].iter().map(|v| v.get()).sum::<f64>());
            il.fill(v);
        } else {
            // per channel, the same left-to-right sum as the single-channel loop
            let s = &mut sums[..];
            s.fill(0.0);
            for e in off[l]..off[l + 1] {
                for (sc, &ac) in s.iter_mut().zip(&a[e * d..(e + 1) * d]) {
                    *sc += ac.get();
                }
            }
            for (v, &sc) in il.iter_mut().zip(s.iter()) {
                *v = 1.0 / (1.0 + sc);
            }
        }
    }
    let mut r = vec![0.0; n * d];
    let mut scratch = vec![0.0; d];
    let checked = InRange::new(graph);
    apply_block_dot::<D, SHARED, T>(&checked, a, x, d, &mut r, &mut scratch);
    for (rl, &bl) in r.iter_mut().zip(rhs) {
        *rl = bl - *rl;
    }
    let mut rhs_norm = vec![0.0; d];
    let mut rz = vec![0.0; d];
    let mut rr = vec![0.0; d];
    let mut z = vec![0.0; n * d];
    for l in 0..n {
        for c in 0..d {
            let i = l * d + c;
            rhs_norm[c] += rhs[i] * rhs[i];
            z[i] = r[i] * inv_diag[i];
            rz[c] += r[i] * z[i];
            rr[c] += r[i] * r[i];
        }
    }
    for v in rhs_norm.iter_mut().chain(rr.iter_mut()) {
        *v = v.sqrt();
    }
    let mut rn = rr.clone();
    let target: Vec<f64> = rhs_norm.iter().map(|b| rtol * b).collect();
    let mut p = z.clone();
    let mut q = vec![0.0; n * d];
    let mut steps = vec![0usize; d];
    let mut active = vec![true; d];
    let mut step = vec![0.0; d];
    let mut pq = vec![0.0; d];
    let mut rz_new = vec![0.0; d];
    let mut beta = vec![0.0; d];
    for _ in 0..max_iter {
        for c in 0..d {
            if active[c] && (rn[c] <= target[c] || rn[c] == 0.0) {
                active[c] = false;
            }
        }
        if !active.iter().any(|&x| x) {
            break;
        }
        if par {
            apply_block_dot_par::<D, SHARED, T>(&checked, a, &p, &mut q, &mut pq);
        } else {
            apply_block_dot::<D, SHARED, T>(&checked, a, &p, d, &mut q, &mut pq);
        }
        for c in 0..d {
            if active[c] && (pq[c].is_nan() || pq[c] <= 0.0) {
                active[c] = false;
            }
            step[c] = if active[c] { rz[c] / pq[c] } else { 0.0 };
        }
        rz_new.fill(0.0);
        rr.fill(0.0);
        if D > 0 {
            // every lane in vector form, the stopped channels' x, r, z left as they are
            let act: [bool; D] = std::array::from_fn(|c| active[c]);
            let upd: UpdateFn<D> = if par { update_par::<D> } else { update::<D> };
            upd(
                &mut x[..],
                &mut r,
                &mut z,
                &p,
                &q,
                &inv_diag,
                &step,
                &act,
                &mut rz_new,
                &mut rr,
            );
        } else {
            for ((((xl, rl), zl), (pl, ql)), dl) in x
                .chunks_exact_mut(d)
                .zip(r.chunks_exact_mut(d))
                .zip(z.chunks_exact_mut(d))
                .zip(p.chunks_exact(d).zip(q.chunks_exact(d)))
                .zip(inv_diag.chunks_exact(d))
            {
                for c in 0..d {
                    if !active[c] {
                        continue;
                    }
                    xl[c] += step[c] * pl[c];
                    let ri = rl[c] - step[c] * ql[c];
                    rl[c] = ri;
                    let zi = ri * dl[c];
                    zl[c] = zi;
                    rz_new[c] += ri * zi;
                    rr[c] += ri * ri;
                }
            }
        }
        for c in 0..d {
            beta[c] = if active[c] { rz_new[c] / rz[c] } else { 0.0 };
        }
        // inactive channels' p is never used again (their x, r, z are left alone), so the
        // update runs over every channel without a branch
        let p_update = |p: &mut [f64], z: &[f64]| {
            #[cfg(target_arch = "x86_64")]
            if D.is_multiple_of(4)
                && D > 0
                && D <= 16
                && std::arch::is_x86_feature_detected!("avx2")
            {
                // SAFETY: the CPU has AVX2 (checked just above); D is a multiple of 4, <= 16.
                unsafe { p_update_avx2::<D>(p, z, &beta) };
                return;
            }
            for (pl, zl) in p.chunks_exact_mut(d).zip(z.chunks_exact(d)) {
                for c in 0..d {
                    pl[c] = zl[c] + beta[c] * pl[c];
                }
            }
        };
        if par {
            // element-wise: the same bits as the sequential loop
            p.par_chunks_mut(PAR_ROWS * d)
                .zip(z.par_chunks(PAR_ROWS * d))
                .for_each(|(pc, zc)| p_update(pc, zc));
        } else {
            p_update(&mut p, &z);
        }
        for c in 0..d {
            if active[c] {
                rz[c] = rz_new[c];
                rn[c] = rr[c].sqrt();
                steps[c] += 1;
            }
        }
    }
    BlockCgStats::from_norms(steps, rn, rhs_norm)
}

/// The signature shared by [`update`] and [`update_par`]: `x, r, z, p, q, inv_diag, step,
/// act, rz_new, rr`.
type UpdateFn<const D: usize> = fn(
    &mut [f64],
    &mut [f64],
    &mut [f64],
    &[f64],
    &[f64],
    &[f64],
    &[f64],
    &[bool; D],
    &mut [f64],
    &mut [f64],
);

/// The fused x, r, z update with `r.z` and `|r|^2` per channel, `D` fixed (the sums in
/// registers, `[f64; D]`, not behind the slices: stores to memory in the loop would
/// serialise every lane on store-to-load forwarding). Channels with `act[c] = false` keep
/// their `x`, `r`, `z` and get zero sums. The active channels' operations are those of
/// the masked loop of [`pcg_block_n`], so the same bits. For `D` a multiple of 4 up to 16
/// on a CPU with AVX2, [`update_avx2`] (LLVM left this loop scalar, with a branch per
/// lane, a third of the CG's time on the benchmark).
#[inline(always)]
#[allow(clippy::too_many_arguments)]
fn update<const D: usize>(
    x: &mut [f64],
    r: &mut [f64],
    z: &mut [f64],
    p: &[f64],
    q: &[f64],
    inv_diag: &[f64],
    step: &[f64],
    act: &[bool; D],
    rz_new: &mut [f64],
    rr: &mut [f64],
) {
    #[cfg(target_arch = "x86_64")]
    if D.is_multiple_of(4) && D <= 16 && std::arch::is_x86_feature_detected!("avx2") {
        // SAFETY: the CPU has AVX2 (checked just above); D is a multiple of 4, <= 16.
        unsafe { update_avx2::<D>(x, r, z, p, q, inv_diag, step, act, rz_new, rr) };
        return;
    }
    update_scalar::<D>(x, r, z, p, q, inv_diag, step, act, rz_new, rr)
}

/// [`update`] in plain Rust (the fallback, and the reference of [`update_avx2`]).
#[inline(always)]
#[allow(clippy::too_many_arguments)]
fn update_scalar<const D: usize>(
    x: &mut [f64],
    r: &mut [f64],
    z: &mut [f64],
    p: &[f64],
    q: &[f64],
    inv_diag: &[f64],
    step: &[f64],
    act: &[bool; D],
    rz_new: &mut [f64],
    rr: &mut [f64],
) {
    let step: [f64; D] = lanes(step);
    let (mut rz, mut r2) = ([0.0; D], [0.0; D]);
    for ((((xl, rl), zl), (pl, ql)), dl) in x
        .chunks_exact_mut(D)
        .zip(r.chunks_exact_mut(D))
        .zip(z.chunks_exact_mut(D))
        .zip(p.chunks_exact(D).zip(q.chunks_exact(D)))
        .zip(inv_diag.chunks_exact(D))
    {
        for c in 0..D {
            if !act[c] {
                continue;
            }
            xl[c] += step[c] * pl[c];
            let ri = rl[c] - step[c] * ql[c];
            rl[c] = ri;
            let zi = ri * dl[c];
            zl[c] = zi;
            rz[c] += ri * zi;
            r2[c] += ri * ri;
        }
    }
    rz_new.copy_from_slice(&rz);
    rr.copy_from_slice(&r2);
}

/// [`update`] in AVX2 intrinsics, four channels per vector: the same operations per lane
/// in the same order (multiply, then add or subtract; no FMA), so the same bits; the
/// stopped channels' lanes are blended back to their old values and masked out of the
/// sums.
///
/// # Safety
/// The CPU must support AVX2; `D.is_multiple_of(4)`, `D <= 16`.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
#[allow(clippy::too_many_arguments)]
unsafe fn update_avx2<const D: usize>(
    x: &mut [f64],
    r: &mut [f64],
    z: &mut [f64],
    p: &[f64],
    q: &[f64],
    inv_diag: &[f64],
    step: &[f64],
    act: &[bool; D],
    rz_new: &mut [f64],
    rr: &mut [f64],
) {
    use std::arch::x86_64::*;
    const MAXV: usize = 4;
    let nv = D / 4;
    let len = x.len();
    assert!(D.is_multiple_of(4) && nv <= MAXV && len.is_multiple_of(D));
    assert!(r.len() == len && z.len() == len && p.len() == len && q.len() == len);
    assert!(inv_diag.len() == len && step.len() >= D && rz_new.len() >= D && rr.len() >= D);
    let mut st = [_mm256_setzero_pd(); MAXV];
    let mut mk = [_mm256_setzero_pd(); MAXV];
    let on = |c: usize| if act[c] { -1i64 } else { 0 };
    for k in 0..nv {
        st[k] = _mm256_loadu_pd(step.as_ptr().add(4 * k));
        let c = 4 * k;
        mk[k] = _mm256_castsi256_pd(_mm256_set_epi64x(on(c + 3), on(c + 2), on(c + 1), on(c)));
    }
    let mut rz = [_mm256_setzero_pd(); MAXV];
    let mut r2 = [_mm256_setzero_pd(); MAXV];
    let (xp, rp, zp) = (x.as_mut_ptr(), r.as_mut_ptr(), z.as_mut_ptr());
    let (pp, qp, dp) = (p.as_ptr(), q.as_ptr(), inv_diag.as_ptr());
    let mut o = 0;
    while o < len {
        for k in 0..nv {
            let i = o + 4 * k;
            let xv = _mm256_loadu_pd(xp.add(i));
            let rv = _mm256_loadu_pd(rp.add(i));
            let zv = _mm256_loadu_pd(zp.add(i));
            let xi = _mm256_add_pd(xv, _mm256_mul_pd(st[k], _mm256_loadu_pd(pp.add(i))));
            let ri = _mm256_sub_pd(rv, _mm256_mul_pd(st[k], _mm256_loadu_pd(qp.add(i))));
            let zi = _mm256_mul_pd(ri, _mm256_loadu_pd(dp.add(i)));
            _mm256_storeu_pd(xp.add(i), _mm256_blendv_pd(xv, xi, mk[k]));
            _mm256_storeu_pd(rp.add(i), _mm256_blendv_pd(rv, ri, mk[k]));
            _mm256_storeu_pd(zp.add(i), _mm256_blendv_pd(zv, zi, mk[k]));
            rz[k] = _mm256_add_pd(rz[k], _mm256_and_pd(_mm256_mul_pd(ri, zi), mk[k]));
            r2[k] = _mm256_add_pd(r2[k], _mm256_and_pd(_mm256_mul_pd(ri, ri), mk[k]));
        }
        o += D;
    }
    for k in 0..nv {
        _mm256_storeu_pd(rz_new.as_mut_ptr().add(4 * k), rz[k]);
        _mm256_storeu_pd(rr.as_mut_ptr().add(4 * k), r2[k]);
    }
}

/// `p <- z + beta p` per channel in AVX2 intrinsics (the closure in [`pcg_block_n`] is
/// compiled without the caller's target features): the same multiply, then add, per lane.
///
/// # Safety
/// The CPU must support AVX2; `D.is_multiple_of(4)`, `D <= 16`.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn p_update_avx2<const D: usize>(p: &mut [f64], z: &[f64], beta: &[f64]) {
    use std::arch::x86_64::*;
    const MAXV: usize = 4;
    let nv = D / 4;
    let len = p.len();
    assert!(
        D.is_multiple_of(4)
            && nv <= MAXV
            && len.is_multiple_of(D)
            && z.len() == len
            && beta.len() >= D
    );
    let mut bv = [_mm256_setzero_pd(); MAXV];
    for (k, b) in bv.iter_mut().enumerate().take(nv) {
        *b = _mm256_loadu_pd(beta.as_ptr().add(4 * k));
    }
    let (pp, zp) = (p.as_mut_ptr(), z.as_ptr());
    let mut o = 0;
    while o < len {
        for (k, b) in bv.iter().enumerate().take(nv) {
            let i = o + 4 * k;
            let v = _mm256_mul_pd(*b, _mm256_loadu_pd(pp.add(i)));
            _mm256_storeu_pd(pp.add(i), _mm256_add_pd(_mm256_loadu_pd(zp.add(i)), v));
        }
        o += D;
    }
}

/// [`update`] on chunks of [`PAR_ROWS`] rows in parallel; the chunks' sums are added in
/// chunk order.
#[inline(always)]
#[allow(clippy::too_many_arguments)]
fn update_par<const D: usize>(
    x: &mut [f64],
    r: &mut [f64],
    z: &mut [f64],
    p: &[f64],
    q: &[f64],
    inv_diag: &[f64],
    step: &[f64],
    act: &[bool; D],
    rz_new: &mut [f64],
    rr: &mut [f64],
) {
    let len = PAR_ROWS * D;
    let sums: Vec<([f64; D], [f64; D])> = x
        .par_chunks_mut(len)
        .zip(r.par_chunks_mut(len))
        .zip(z.par_chunks_mut(len))
        .zip(p.par_chunks(len).zip(q.par_chunks(len)))
        .zip(inv_diag.par_chunks(len))
        .map(|((((xc, rc), zc), (pc, qc)), dc)| {
            let (mut a, mut b) = ([0.0; D], [0.0; D]);
            update_rows::<D>(xc, rc, zc, pc, qc, dc, step, act, &mut a, &mut b);
            (a, b)
        })
        .collect();
    rz_new.fill(0.0);
    rr.fill(0.0);
    for (a, b) in &sums {
        for c in 0..D {
            rz_new[c] += a[c];
            rr[c] += b[c];
        }
    }
}

/// [`update`] on one chunk, compiled with AVX2 when the CPU has it (a closure on a pool
/// thread does not inherit the caller's target features).
#[inline(always)]
#[allow(clippy::too_many_arguments)]
fn update_rows<const D: usize>(
    x: &mut [f64],
    r: &mut [f64],
    z: &mut [f64],
    p: &[f64],
    q: &[f64],
    inv_diag: &[f64],
    step: &[f64],
    act: &[bool; D],
    rz_new: &mut [f64],
    rr: &mut [f64],
) {
    #[cfg(target_arch = "x86_64")]
    {
        #[target_feature(enable = "avx2")]
        #[allow(clippy::too_many_arguments)]
        unsafe fn avx2<const D: usize>(
            x: &mut [f64],
            r: &mut [f64],
            z: &mut [f64],
            p: &[f64],
            q: &[f64],
            inv_diag: &[f64],
            step: &[f64],
            act: &[bool; D],
            rz_new: &mut [f64],
            rr: &mut [f64],
        ) {
            update::<D>(x, r, z, p, q, inv_diag, step, act, rz_new, rr)
        }
        if std::arch::is_x86_feature_detected!("avx2") {
            // SAFETY: the CPU has AVX2 (checked just above).
            return unsafe { avx2::<D>(x, r, z, p, q, inv_diag, step, act, rz_new, rr) };
        }
    }
    update::<D>(x, r, z, p, q, inv_diag, step, act, rz_new, rr)
}

/// [`apply_block_dot`] (`D > 0`) on chunks of [`PAR_ROWS`] rows in parallel; the chunks'
/// `p . q` are added in chunk order.
#[inline(always)]
fn apply_block_dot_par<const D: usize, const SHARED: bool, T: Coef>(
    graph: &InRange<'_>,
    a: &[T],
    p: &[f64],
    q: &mut [f64],
    pq: &mut [f64],
) {
    assert!(D > 0 && p.len() == q.len() && p.len() == graph.n * D);
    let dots: Vec<[f64; D]> = q
        .par_chunks_mut(PAR_ROWS * D)
        .enumerate()
        .map(|(ci, qc)| apply_rows_dispatch::<D, SHARED, T>(graph, a, p, qc, ci * PAR_ROWS))
        .collect();
    pq.fill(0.0);
    for dot in &dots {
        for c in 0..D {
            pq[c] += dot[c];
        }
    }
}

/// [`apply_rows`] compiled with AVX2 when the CPU has it.
#[inline(always)]
fn apply_rows_dispatch<const D: usize, const SHARED: bool, T: Coef>(
    graph: &InRange<'_>,
    a: &[T],
    p: &[f64],
    q: &mut [f64],
    r0: usize,
) -> [f64; D] {
    #[cfg(target_arch = "x86_64")]
    {
        #[target_feature(enable = "avx2")]
        unsafe fn avx2<const D: usize, const SHARED: bool, T: Coef>(
            graph: &InRange<'_>,
            a: &[T],
            p: &[f64],
            q: &mut [f64],
            r0: usize,
        ) -> [f64; D] {
            apply_rows::<D, SHARED, T>(graph, a, p, q, r0)
        }
        if std::arch::is_x86_feature_detected!("avx2") {
            // SAFETY: the CPU has AVX2 (checked just above).
            return unsafe { avx2::<D, SHARED, T>(graph, a, p, q, r0) };
        }
    }
    apply_rows::<D, SHARED, T>(graph, a, p, q, r0)
}

/// Rows `r0 .. r0 + q.len() / D` of `Q = (I + L_a) P` into `q`, and their `p . q` per
/// channel: the loop of [`apply_block_dot`] for `D > 0`.
#[inline(always)]
fn apply_rows<const D: usize, const SHARED: bool, T: Coef>(
    graph: &InRange<'_>,
    a: &[T],
    p: &[f64],
    q: &mut [f64],
    r0: usize,
) -> [f64; D] {
    #[cfg(target_arch = "x86_64")]
    if !SHARED && D.is_multiple_of(4) && D <= 16 && std::arch::is_x86_feature_detected!("avx2") {
        if let Some(a) = T::as_f64(a) {
            // SAFETY: the CPU has AVX2 (checked just above); D is a multiple of 4, <= 16.
            return unsafe { apply_rows_avx2::<D>(graph, a, p, q, r0) };
        }
    }
    let off = &graph.graph.offsets;
    let nb = &graph.graph.neighbors;
    // the gathers index p without bounds checks: every neighbour is < n (InRange), and p
    // holds n blocks
    assert!(p.len() == graph.n * D && r0 * D + q.len() <= p.len());
    let mut dot = [0.0; D];
    let width = if SHARED { 1 } else { D };
    for (i, ql) in q.chunks_exact_mut(D).enumerate() {
        let l = r0 + i;
        let pl: [f64; D] = lanes(&p[l * D..]);
        let mut s = pl;
        let (lo, hi) = (off[l], off[l + 1]);
        for (&j, ae) in nb[lo..hi]
            .iter()
            .zip(a[lo * width..hi * width].chunks_exact(width))
        {
            let j = j as usize;
            // SAFETY: j < n (InRange) and p.len() == n * D (asserted above)
            let pj: [f64; D] = std::array::from_fn(|c| unsafe { *p.get_unchecked(j * D + c) });
            if SHARED {
                let ae = ae[0].get();
                for c in 0..D {
                    s[c] += ae * (pl[c] - pj[c]);
                }
            } else {
                let ae: [f64; D] = std::array::from_fn(|c| ae[c].get());
                for c in 0..D {
                    s[c] += ae[c] * (pl[c] - pj[c]);
                }
            }
        }
        ql.copy_from_slice(&s);
        for c in 0..D {
            dot[c] += pl[c] * s[c];
        }
    }
    dot
}

/// [`apply_rows`] for per-channel `f64` coefficients in AVX2 intrinsics, four channels
/// per vector: per lane the same subtract, multiply, add in entry order, and the same
/// `p . q` sum, so the same bits (tested against the plain loop).
///
/// # Safety
/// The CPU must support AVX2; `D % 4 == 0`, `D <= 16`.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn apply_rows_avx2<const D: usize>(
    graph: &InRange<'_>,
    a: &[f64],
    p: &[f64],
    q: &mut [f64],
    r0: usize,
) -> [f64; D] {
    use std::arch::x86_64::*;
    const MAXV: usize = 4;
    let nv = D / 4;
    let off = &graph.graph.offsets;
    let nb = &graph.graph.neighbors;
    let rows = q.len() / D;
    // the loads below are unchecked: every neighbour is < n (InRange), p holds n blocks,
    // a holds D values per entry of the rows
    assert!(D.is_multiple_of(4) && nv <= MAXV && q.len().is_multiple_of(D));
    assert!(p.len() == graph.n * D && r0 + rows <= graph.n && off.len() > r0 + rows);
    assert!(a.len() >= off[r0 + rows] * D && off[r0 + rows] <= nb.len());
    let (pp, ap, qp) = (p.as_ptr(), a.as_ptr(), q.as_mut_ptr());
    let mut dot = [_mm256_setzero_pd(); MAXV];
    for i in 0..rows {
        let l = r0 + i;
        let mut pl = [_mm256_setzero_pd(); MAXV];
        for (k, v) in pl.iter_mut().enumerate().take(nv) {
            *v = _mm256_loadu_pd(pp.add(l * D + 4 * k));
        }
        let mut s = pl;
        for e in off[l]..off[l + 1] {
            let j = *nb.get_unchecked(e) as usize;
            for k in 0..nv {
                let pj = _mm256_loadu_pd(pp.add(j * D + 4 * k));
                let ae = _mm256_loadu_pd(ap.add(e * D + 4 * k));
                s[k] = _mm256_add_pd(s[k], _mm256_mul_pd(ae, _mm256_sub_pd(pl[k], pj)));
            }
        }
        for k in 0..nv {
            _mm256_storeu_pd(qp.add(i * D + 4 * k), s[k]);
            dot[k] = _mm256_add_pd(dot[k], _mm256_mul_pd(pl[k], s[k]));
        }
    }
    let mut out = [0.0; D];
    for (k, v) in dot.iter().enumerate().take(nv) {
        _mm256_storeu_pd(out.as_mut_ptr().add(4 * k), *v);
    }
    out
}

/// The first `D` values of `v` as an array (`v.len() >= D`).
#[inline(always)]
fn lanes<const D: usize>(v: &[f64]) -> [f64; D] {
    let mut out = [0.0; D];
    out.copy_from_slice(&v[..D]);
    out
}

/// `Q = (I + L_a) P` per channel (`a` shared or per channel, as in [`pcg_block_n`]), with
/// `pq[c] = p_c . q_c` summed in vertex order in the same pass.
#[inline(always)]
fn apply_block_dot<const D: usize, const SHARED: bool, T: Coef>(
    graph: &InRange<'_>,
    a: &[T],
    p: &[f64],
    d: usize,
    q: &mut [f64],
    pq: &mut [f64],
) {
    let off = &graph.graph.offsets;
    let nb = &graph.graph.neighbors;
    if D > 0 {
        // the gathers index p without bounds checks (they were half the loop's
        // instructions): checked in `apply_rows`
        assert!(p.len() == q.len() && p.len() == graph.n * D);
        let dot = apply_rows::<D, SHARED, T>(graph, a, p, q, 0);
        pq.copy_from_slice(&dot);
        return;
    }
    pq.fill(0.0);
    for (l, (ql, pl)) in q.chunks_exact_mut(d).zip(p.chunks_exact(d)).enumerate() {
        let (lo, hi) = (off[l], off[l + 1]);
        ql.copy_from_slice(pl);
        for e in lo..hi {
            let j = nb[e] as usize;
            let pj = &p[j * d..(j + 1) * d];
            if SHARED {
                let ae = a[e].get();
                for ((qc, &pc), &pjc) in ql.iter_mut().zip(pl).zip(pj) {
                    *qc += ae * (pc - pjc);
                }
            } else {
                let ae = &a[e * d..(e + 1) * d];
                for (((qc, &pc), &pjc), &ac) in ql.iter_mut().zip(pl).zip(pj).zip(ae) {
                    *qc += ac.get() * (pc - pjc);
                }
            }
        }
        for ((s, &pc), &qc) in pq.iter_mut().zip(pl).zip(ql.iter()) {
            *s += pc * qc;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::cg::pcg;
    use crate::joint_energy::{apply_block, from_block, to_block};
    use crate::model::Model;
    use crate::SolveParams;
    use rand::{Rng, SeedableRng};

    /// The AVX2 updates are the plain loops bit for bit, with some channels stopped (their
    /// x, r, z untouched, zero sums) and every vector width they serve.
    #[cfg(target_arch = "x86_64")]
    #[test]
    fn avx2_updates_are_the_plain_loops() {
        if !std::arch::is_x86_feature_detected!("avx2") {
            eprintln!("skipped: this CPU has no AVX2");
            return;
        }
        fn case<const D: usize>(rng: &mut rand_chacha::ChaCha8Rng) {
            let len = 37 * D;
            let mut v = || -> Vec<f64> { (0..len).map(|_| rng.gen_range(-2.0..2.0)).collect() };
            let (x, r, z, p, q, dg) = (v(), v(), v(), v(), v(), v());
            let step: Vec<f64> = (0..D).map(|c| 0.1 + c as f64 * 0.37).collect();
            let act: [bool; D] = std::array::from_fn(|c| c % 3 != 1);
            let (mut x1, mut r1, mut z1) = (x.clone(), r.clone(), z.clone());
            let (mut x2, mut r2, mut z2) = (x.clone(), r.clone(), z.clone());
            let (mut a1, mut b1, mut a2, mut b2) =
                (vec![9.0; D], vec![9.0; D], vec![7.0; D], vec![7.0; D]);
            update_scalar::<D>(
                &mut x1, &mut r1, &mut z1, &p, &q, &dg, &step, &act, &mut a1, &mut b1,
            );
            // SAFETY: AVX2 checked above; D is a multiple of 4, <= 16
            unsafe {
                update_avx2::<D>(
                    &mut x2, &mut r2, &mut z2, &p, &q, &dg, &step, &act, &mut a2, &mut b2,
                )
            };
            let same =
                |u: &[f64], w: &[f64]| u.iter().zip(w).all(|(a, b)| a.to_bits() == b.to_bits());
            assert!(
                same(&x1, &x2)
                    && same(&r1, &r2)
                    && same(&z1, &z2)
                    && same(&a1, &a2)
                    && same(&b1, &b2),
                "D {D}"
            );
            for c in (0..D).filter(|&c| !act[c]) {
                assert_eq!((a1[c], b1[c]), (0.0, 0.0), "D {D}");
                assert!(
                    (0..37).all(|l| x1[l * D + c] == x[l * D + c] && r1[l * D + c] == r[l * D + c])
                );
            }
            assert_ne!(x1, x, "D {D}: the active channels moved");
            let beta: Vec<f64> = (0..D).map(|c| 0.9 - c as f64 * 0.05).collect();
            let (mut p1, mut p2) = (p.clone(), p.clone());
            for (pl, zl) in p1.chunks_exact_mut(D).zip(z.chunks_exact(D)) {
                for c in 0..D {
                    pl[c] = zl[c] + beta[c] * pl[c];
                }
            }
            // SAFETY: as above
            unsafe { p_update_avx2::<D>(&mut p2, &z, &beta) };
            assert!(same(&p1, &p2), "D {D}: p update");
        }
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
        case::<4>(&mut rng);
        case::<8>(&mut rng);
        case::<12>(&mut rng);
        case::<16>(&mut rng);
    }

    /// The block solve is, channel by channel, the single-right-hand-side CG (same steps,
    /// same bits), and its reported residuals are the true ones of the returned block.
    #[test]
    fn block_pcg_matches_per_channel_pcg_and_reports_true_residuals() {
        let mesh = curvature::shapes::icosphere(1.0, 3).unwrap();
        let g = mesh_io::VertexGraph::new(&mesh);
        let n = mesh.n_vertices();
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(11);
        // 4 channels: a compile-time channel count; 17: the run-time one
        for d in [4, 17] {
            block_matches_single(&g, n, d, &mut rng);
        }
    }

    fn block_matches_single(
        g: &mesh_io::VertexGraph,
        n: usize,
        d: usize,
        rng: &mut rand_chacha::ChaCha8Rng,
    ) {
        let mut f: Vec<Vec<f64>> = (0..d)
            .map(|_| (0..n).map(|_| rng.gen_range(-1.0..1.0)).collect())
            .collect();
        f[3] = vec![0.0; n]; // a zero right-hand side stops at once
        let w: Vec<f64> = vec![1.0; g.neighbors.len()];
        let a: Vec<f64> = (0..g.neighbors.len())
            .map(|_| rng.gen_range(0.0..50.0))
            .collect();
        // a symmetric a (the lagged coefficients are symmetric) makes the system SPD
        let mirror = crate::graph_check::mirror_index(g);
        let a: Vec<f64> = (0..a.len()).map(|e| 0.5 * (a[e] + a[mirror[e]])).collect();
        for (steps, rtol) in [(1, 0.0), (9, 0.0), (100, 0.0), (10_000, 1e-9)] {
            let x0: Vec<Vec<f64>> = f
                .iter()
                .map(|c| c.iter().map(|v| 0.5 * v).collect())
                .collect();
            let mut xb = to_block(&x0, n);
            let fb = to_block(&f, n);
            let st = pcg_block(g, Coefs::Shared(&a), &fb, &mut xb, d, steps, rtol, false);
            // the portable build of the same kernel gives the same bits as the dispatched one
            let mut xp = to_block(&x0, n);
            let sp = pcg_block_dispatch(g, Coefs::Shared(&a), &fb, &mut xp, d, steps, rtol, false);
            assert_eq!(sp, st);
            assert!(xp.iter().zip(&xb).all(|(p, q)| p.to_bits() == q.to_bits()));
            // one matrix per channel, all equal, is the shared matrix
            let ap: Vec<f64> = a.iter().flat_map(|&v| std::iter::repeat_n(v, d)).collect();
            let mut xq = to_block(&x0, n);
            let sq = pcg_block(
                g,
                Coefs::PerChannel(&ap),
                &fb,
                &mut xq,
                d,
                steps,
                rtol,
                false,
            );
            assert_eq!(sq, st);
            assert!(xq.iter().zip(&xb).all(|(p, q)| p.to_bits() == q.to_bits()));
            let xs = from_block(&xb, d);
            for c in 0..d {
                let m = Model::new_unchecked(g, &w, &f[c], None, &SolveParams::default());
                let mut x1 = x0[c].clone();
                let (s1, rel) = pcg(&m, &a, &f[c], &mut x1, steps, rtol);
                assert_eq!(st.steps[c], s1, "channel {c}, {steps} steps, rtol {rtol}");
                assert!(
                    x1.iter()
                        .zip(&xs[c])
                        .all(|(p, q)| p.to_bits() == q.to_bits()),
                    "channel {c}: block iterate differs from the single solve"
                );
                assert_eq!(rel.to_bits(), st.rel_residual[c].to_bits());
            }
            // residual check on the block itself: |F - A X| per channel
            let mut ax = vec![0.0; n * d];
            apply_block(g, &a, &xb, d, &mut ax);
            for c in 0..d {
                let res: f64 = (0..n)
                    .map(|l| (fb[l * d + c] - ax[l * d + c]).powi(2))
                    .sum::<f64>()
                    .sqrt();
                assert!(
                    (res - st.residual[c]).abs() <= 1e-9 * res.max(1e-30) + 1e-13,
                    "channel {c}: {res} vs {}",
                    st.residual[c]
                );
                if rtol > 0.0 {
                    assert!(res <= 1e-9 * st.rhs_norm[c] + 1e-300, "channel {c}: {res}");
                }
            }
            assert_eq!(st.steps[3], 0);
        }
    }

    /// The chunked parallel loops (`par`, several chunks of [`PAR_ROWS`] rows) give the
    /// sequential iterates to rounding, the same on 1 and 2 threads to the bit; single
    /// precision coefficients solve the rounded system to the asked residual, and its
    /// solution is the double-precision one to within the rounding of the coefficients.
    #[test]
    fn parallel_chunks_and_single_precision_coefficients() {
        let mesh = curvature::shapes::icosphere(1.0, 6).unwrap();
        let g = mesh_io::VertexGraph::new(&mesh);
        let n = mesh.n_vertices();
        assert!(n > 2 * PAR_ROWS, "{n} vertices: fewer than three chunks");
        let d = 4;
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(17);
        let f: Vec<Vec<f64>> = (0..d)
            .map(|_| (0..n).map(|_| rng.gen_range(-1.0..1.0)).collect())
            .collect();
        let mirror = crate::graph_check::mirror_index(&g);
        let a: Vec<f64> = (0..g.neighbors.len() * d)
            .map(|_| rng.gen_range(0.0..50.0))
            .collect();
        // symmetric per channel, edge-major
        let a: Vec<f64> = (0..a.len())
            .map(|i| 0.5 * (a[i] + a[mirror[i / d] * d + i % d]))
            .collect();
        let a32: Vec<f32> = a.iter().map(|&v| v as f32).collect();
        let fb = to_block(&f, n);
        let run = |coefs: Coefs<'_>, steps: usize, rtol: f64, par: bool, threads: usize| {
            let mut x = vec![0.0; n * d];
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .unwrap();
            let st = pool.install(|| pcg_block(&g, coefs, &fb, &mut x, d, steps, rtol, par));
            (x, st)
        };
        // 100 steps, as the IRLS caps them
        let (xs, ss) = run(Coefs::PerChannel(&a), 100, 0.0, false, 1);
        let (xp, sp) = run(Coefs::PerChannel(&a), 100, 0.0, true, 2);
        let (xp1, sp1) = run(Coefs::PerChannel(&a), 100, 0.0, true, 1);
        assert_eq!(sp, sp1);
        assert!(xp.iter().zip(&xp1).all(|(p, q)| p.to_bits() == q.to_bits()));
        assert_eq!(ss.steps, sp.steps);
        let scale = xs.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        let diff = xs
            .iter()
            .zip(&xp)
            .fold(0.0f64, |m, (p, q)| m.max((p - q).abs()));
        assert!(
            diff > 0.0 || scale == 0.0,
            "the chunked sums should round differently"
        );
        assert!(
            diff <= 1e-10 * scale,
            "parallel vs sequential: {diff:e} of {scale:e}"
        );
        // converged: the f32 system's residual, and the distance to the f64 solution
        let (x64, _) = run(Coefs::PerChannel(&a), 10_000, 1e-12, false, 1);
        let (x32, s32) = run(Coefs::PerChannelF32(&a32), 10_000, 1e-12, true, 2);
        let a32w: Vec<f64> = a32.iter().map(|&v| f64::from(v)).collect();
        for c in 0..d {
            assert!(
                s32.rel_residual[c] <= 1e-12,
                "channel {c}: {:e}",
                s32.rel_residual[c]
            );
            // the reported residual is the true one of the rounded system
            let mut ax = vec![0.0; n];
            let xc: Vec<f64> = (0..n).map(|l| x32[l * d + c]).collect();
            let ac: Vec<f64> = (0..g.neighbors.len()).map(|e| a32w[e * d + c]).collect();
            let m = Model::new_unchecked(&g, &ac, &f[c], None, &SolveParams::default());
            crate::diffusivity::apply_system(&m, &ac, &xc, &mut ax);
            let res = (0..n)
                .map(|l| (f[c][l] - ax[l]).powi(2))
                .sum::<f64>()
                .sqrt();
            let fnorm = f[c].iter().map(|v| v * v).sum::<f64>().sqrt();
            assert!(res <= 2e-12 * fnorm, "channel {c}: residual {res:e}");
        }
        let scale = x64.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        let diff = x64
            .iter()
            .zip(&x32)
            .fold(0.0f64, |m, (p, q)| m.max((p - q).abs()));
        assert!(
            diff > 0.0 && diff <= 1e-6 * scale,
            "f32 vs f64 coefficients: {diff:e}"
        );
    }
}
