//! Up to eight channels of Jacobi-preconditioned conjugate gradients in single precision,
//! one SIMD vector of `f32` per vertex: the separate mode's lagged systems
//! `(I + L_{a_c}) x_c = rhs_c`, in blocks of [`LANES`] (8, one AVX2 vector) below
//! [`crate::block_cg::PAR_FROM_VERTICES`] vertices and of [`LANES_LARGE`] (4, one SSE
//! vector) with every pass on all cores from there.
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
//! With eight lanes on one thread (the benchmark's meshes) the matrix pass runs over
//! [`crate::sliced_ell8::SlicedEll8`], built once per solve: two rows side by side, the
//! CSR loop's bits, 5-6 % off the spectral mode's solve stage (quarter of the benchmark).
//!
//! On one large mesh (`par`) the blocks are four lanes wide: the passes there stream from
//! memory, and two groups of four move the bytes one group of eight does, with half its
//! coefficient block (1.77M vertices: 170 instead of 340 MB) and each vector in half the
//! bytes of the `f64` CG it replaced. Each pass runs over fixed chunks of
//! [`crate::block_cg::PAR_ROWS`] rows on the rayon pool, the chunks' partial sums added in
//! chunk order: deterministic whatever the thread count, the sequential iterates to
//! rounding.
//!
//! Accuracy: `f32` carries a relative rounding of 6e-8 per operation. The IRLS runs a
//! fixed cap of CG steps (100) far from the CG's own floor, so the iterates are the
//! double-precision ones to the CG's rounding sensitivity, not bit for bit (measured on
//! the whole benchmark in `docs/results/README.md`; tested here against the `f64` CG).
//!
//! Determinism: the AVX2 kernels and the plain loops do the same scalar operations per
//! lane in the same order (multiply, then add; no FMA), so the bits do not depend on the
//! CPU (tested), and a lane's bits do not depend on the block width (tested).

use crate::block_cg::{BlockCgStats, PAR_ROWS};
use crate::graph_check::InRange;
use crate::sliced_ell8::SlicedEll8;
use mesh_io::VertexGraph;
use rayon::prelude::*;

/// Channels per block below [`crate::block_cg::PAR_FROM_VERTICES`] vertices (one AVX2
/// vector of `f32`).
pub(crate) const LANES: usize = 8;

/// Channels per block on one large mesh (one SSE vector of `f32`; see the module doc).
pub(crate) const LANES_LARGE: usize = 4;

/// [`pcg_block_f32`] with eight lanes, sequential: the benchmark's path.
pub(crate) fn pcg_block8(
    graph: &VertexGraph,
    a: &[f32],
    rhs: &[f32],
    x: &mut [f32],
    max_iter: usize,
    rtol: f64,
) -> BlockCgStats {
    pcg_block_f32::<LANES>(graph, a, rhs, x, max_iter, rtol, false)
}

/// Solves the up to `L` systems `(I + L_{a_c}) x_c = rhs_c` of the vertex-major blocks
/// `rhs`, `x` (`x[l * L + c]`, length `n * L`) with the edge-major coefficients `a`
/// (`a[e * L + c]`, aligned with `graph.neighbors`), warm-started from `x`, Jacobi
/// preconditioner `1 / (1 + sum_j a_c,lj)`. Channel `c` stops when its recurrence residual
/// `|r_c| <= rtol |rhs_c|` (a zero lane stops at once), after `max_iter` steps, or on a
/// breakdown (`p^T A p <= 0` or NaN); the others go on. Cost per step: one pass over the
/// entries with one `4 L`-byte coefficient and one `4 L`-byte neighbour load each, plus
/// O(n L). `par`: each pass over fixed row chunks on the rayon pool (see the module doc).
///
/// # Panics
/// If `L` is not 4 or 8, the lengths are not `n * L` and `#entries * L`, or a neighbour
/// index is `>= n`.
pub(crate) fn pcg_block_f32<const L: usize>(
    graph: &VertexGraph,
    a: &[f32],
    rhs: &[f32],
    x: &mut [f32],
    max_iter: usize,
    rtol: f64,
    par: bool,
) -> BlockCgStats {
    assert!(L == 4 || L == 8, "block width {L}: 4 or 8 lanes");
    let n = graph.n_vertices();
    assert!(rhs.len() == n * L && x.len() == n * L);
    assert!(a.len() == graph.neighbors.len() * L);
    let checked = InRange::new(graph);
    let k = Kernels::detect();
    // eight lanes on one thread: the matrix passes in sliced ELLPACK (the CSR kernel's
    // bits, see `sliced_ell8`), built once per solve
    let ell = (L == LANES && !par)
        .then(|| SlicedEll8::new(&checked, a))
        .flatten();
    let apply = |p: &[f32], q: &mut [f32]| -> [f64; L] {
        match &ell {
            Some(e) => {
                let mut dot = [0.0f64; LANES];
                e.apply_dot(&checked, a, p, q, &mut dot);
                std::array::from_fn(|c| dot[c])
            }
            None => k.apply::<L>(&checked, a, p, q, par),
        }
    };
    let inv_diag = inverse_diagonal::<L>(graph, a);
    let mut r = vec![0.0f32; n * L];
    apply(x, &mut r);
    for (rl, &bl) in r.iter_mut().zip(rhs) {
        *rl = bl - *rl;
    }
    let mut rhs_norm = [0.0f64; L];
    let mut rz = [0.0f64; L];
    let mut rr = [0.0f64; L];
    let mut z = vec![0.0f32; n * L];
    for l in 0..n {
        for c in 0..L {
            let i = l * L + c;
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
    let mut q = vec![0.0f32; n * L];
    let mut steps = [0usize; L];
    let mut active = [true; L];
    for _ in 0..max_iter {
        for c in 0..L {
            if active[c] && (rn[c] <= target[c] || rn[c] == 0.0) {
                active[c] = false;
            }
        }
        if !active.iter().any(|&v| v) {
            break;
        }
        let pq = apply(&p, &mut q);
        let mut step = [0.0f32; L];
        for c in 0..L {
            if active[c] && (pq[c].is_nan() || pq[c] <= 0.0) {
                active[c] = false;
            }
            if active[c] {
                step[c] = (rz[c] / pq[c]) as f32;
            }
        }
        let (rz_new, r2) = k.update::<L>(
            &mut *x, &mut r, &mut z, &p, &q, &inv_diag, &step, &active, par,
        );
        let mut beta = [0.0f32; L];
        for c in 0..L {
            if active[c] {
                beta[c] = (rz_new[c] / rz[c]) as f32;
            }
        }
        // inactive lanes' p is never used again (their x, r, z are left alone)
        k.p_update::<L>(&mut p, &z, &beta, par);
        for c in 0..L {
            if active[c] {
                rz[c] = rz_new[c];
                rn[c] = r2[c].sqrt();
                steps[c] += 1;
            }
        }
    }
    BlockCgStats::from_norms(steps.to_vec(), rn.to_vec(), rhs_norm.to_vec())
}

/// `inv_diag[l * L + c] = 1 / (1 + sum_j a_c,lj)`, summed in `f32` in entry order.
fn inverse_diagonal<const L: usize>(graph: &VertexGraph, a: &[f32]) -> Vec<f32> {
    let off = &graph.offsets;
    let n = graph.n_vertices();
    let mut out = vec![0.0f32; n * L];
    for (l, il) in out.chunks_exact_mut(L).enumerate() {
        let mut s = [0.0f32; L];
        for e in off[l]..off[l + 1] {
            for (sc, &ac) in s.iter_mut().zip(&a[e * L..(e + 1) * L]) {
                *sc += ac;
            }
        }
        for (v, sc) in il.iter_mut().zip(s) {
            *v = 1.0 / (1.0 + sc);
        }
    }
    out
}

/// Adds per-chunk partial sums in chunk order.
fn sum_in_order<const L: usize>(parts: impl IntoIterator<Item = [f64; L]>) -> [f64; L] {
    let mut s = [0.0f64; L];
    for part in parts {
        for c in 0..L {
            s[c] += part[c];
        }
    }
    s
}

/// The three passes of a CG step, in AVX2 or in plain loops (the same bits), over all
/// rows or (`par`) over fixed chunks of [`PAR_ROWS`] rows on the rayon pool.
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

    /// `q = (I + L_a) p` per lane; returns `p_c . q_c` per lane, summed in vertex order
    /// (`par`: within each chunk, the chunks in order).
    fn apply<const L: usize>(
        self,
        graph: &InRange<'_>,
        a: &[f32],
        p: &[f32],
        q: &mut [f32],
        par: bool,
    ) -> [f64; L] {
        let n = graph.n;
        assert!(p.len() == n * L && q.len() == n * L);
        assert!(a.len() == graph.graph.neighbors.len() * L);
        if !par {
            return self.apply_rows::<L>(graph, a, p, q, 0);
        }
        let parts: Vec<[f64; L]> = q
            .par_chunks_mut(PAR_ROWS * L)
            .enumerate()
            .map(|(ci, qc)| self.apply_rows::<L>(graph, a, p, qc, ci * PAR_ROWS))
            .collect();
        sum_in_order(parts)
    }

    /// [`Kernels::apply`] on the rows `r0..r0 + q.len() / L`, `q` holding those rows.
    fn apply_rows<const L: usize>(
        self,
        graph: &InRange<'_>,
        a: &[f32],
        p: &[f32],
        q: &mut [f32],
        r0: usize,
    ) -> [f64; L] {
        assert!(q.len().is_multiple_of(L) && r0 + q.len() / L <= graph.n);
        let mut dot = [0.0f64; L];
        #[cfg(target_arch = "x86_64")]
        if self.avx2 {
            // SAFETY: the CPU has AVX2 (detected); lengths checked here and by `apply`,
            // neighbour indices by `InRange`.
            unsafe {
                match L {
                    8 => lanes8::apply(graph, a, p, q, r0, &mut dot),
                    _ => lanes4::apply(graph, a, p, q, r0, &mut dot),
                }
            }
            return dot;
        }
        apply_scalar::<L>(graph, a, p, q, r0, &mut dot);
        dot
    }

    /// `x += step p`, `r -= step q`, `z = r inv_diag` on the active lanes (the others keep
    /// theirs); returns `r.z` and `|r|^2` of the active lanes (0 elsewhere).
    #[allow(clippy::too_many_arguments)]
    fn update<const L: usize>(
        self,
        x: &mut [f32],
        r: &mut [f32],
        z: &mut [f32],
        p: &[f32],
        q: &[f32],
        inv_diag: &[f32],
        step: &[f32; L],
        act: &[bool; L],
        par: bool,
    ) -> ([f64; L], [f64; L]) {
        let len = x.len();
        assert!(len.is_multiple_of(L));
        assert!(r.len() == len && z.len() == len && p.len() == len && q.len() == len);
        assert!(inv_diag.len() == len);
        if !par {
            return self.update_range::<L>(x, r, z, p, q, inv_diag, step, act);
        }
        let c = PAR_ROWS * L;
        let parts: Vec<([f64; L], [f64; L])> = x
            .par_chunks_mut(c)
            .zip(r.par_chunks_mut(c))
            .zip(z.par_chunks_mut(c))
            .zip(
                p.par_chunks(c)
                    .zip(q.par_chunks(c))
                    .zip(inv_diag.par_chunks(c)),
            )
            .map(|(((xc, rc), zc), ((pc, qc), dc))| {
                self.update_range::<L>(xc, rc, zc, pc, qc, dc, step, act)
            })
            .collect();
        let rz = sum_in_order(parts.iter().map(|s| s.0));
        let r2 = sum_in_order(parts.iter().map(|s| s.1));
        (rz, r2)
    }

    /// [`Kernels::update`] on equal-length slices (a multiple of `L`).
    #[allow(clippy::too_many_arguments)]
    fn update_range<const L: usize>(
        self,
        x: &mut [f32],
        r: &mut [f32],
        z: &mut [f32],
        p: &[f32],
        q: &[f32],
        inv_diag: &[f32],
        step: &[f32; L],
        act: &[bool; L],
    ) -> ([f64; L], [f64; L]) {
        let len = x.len();
        assert!(len.is_multiple_of(L));
        assert!(r.len() == len && z.len() == len && p.len() == len && q.len() == len);
        assert!(inv_diag.len() == len);
        let (mut rz, mut r2) = ([0.0f64; L], [0.0f64; L]);
        #[cfg(target_arch = "x86_64")]
        if self.avx2 {
            // SAFETY: the CPU has AVX2 (detected); lengths checked above.
            unsafe {
                match L {
                    8 => lanes8::update(x, r, z, p, q, inv_diag, step, act, &mut rz, &mut r2),
                    _ => lanes4::update(x, r, z, p, q, inv_diag, step, act, &mut rz, &mut r2),
                }
            }
            return (rz, r2);
        }
        update_scalar::<L>(x, r, z, p, q, inv_diag, step, act, &mut rz, &mut r2);
        (rz, r2)
    }

    /// `p = z + beta p` per lane.
    fn p_update<const L: usize>(self, p: &mut [f32], z: &[f32], beta: &[f32; L], par: bool) {
        assert!(p.len() == z.len() && p.len().is_multiple_of(L));
        if par {
            let c = PAR_ROWS * L;
            p.par_chunks_mut(c)
                .zip(z.par_chunks(c))
                .for_each(|(pc, zc)| self.p_update_range::<L>(pc, zc, beta));
        } else {
            self.p_update_range::<L>(p, z, beta);
        }
    }

    fn p_update_range<const L: usize>(self, p: &mut [f32], z: &[f32], beta: &[f32; L]) {
        assert!(p.len() == z.len() && p.len().is_multiple_of(L));
        #[cfg(target_arch = "x86_64")]
        if self.avx2 {
            // SAFETY: the CPU has AVX2 (detected); lengths checked above.
            unsafe {
                match L {
                    8 => lanes8::p_update(p, z, beta),
                    _ => lanes4::p_update(p, z, beta),
                }
            }
            return;
        }
        for (pl, zl) in p.chunks_exact_mut(L).zip(z.chunks_exact(L)) {
            for c in 0..L {
                pl[c] = zl[c] + beta[c] * pl[c];
            }
        }
    }
}

/// [`Kernels::apply_rows`] in plain Rust (the fallback, and the reference of the SIMD
/// kernels): rows `r0..r0 + q.len() / L`, their `p . q` added into `dot`.
pub(crate) fn apply_scalar<const L: usize>(
    graph: &InRange<'_>,
    a: &[f32],
    p: &[f32],
    q: &mut [f32],
    r0: usize,
    dot: &mut [f64; L],
) {
    let off = &graph.graph.offsets;
    let nb = &graph.graph.neighbors;
    for (ql, l) in q.chunks_exact_mut(L).zip(r0..) {
        let pl: [f32; L] = std::array::from_fn(|c| p[l * L + c]);
        let mut s = pl;
        for e in off[l]..off[l + 1] {
            let j = nb[e] as usize;
            for c in 0..L {
                s[c] += a[e * L + c] * (pl[c] - p[j * L + c]);
            }
        }
        ql.copy_from_slice(&s);
        for c in 0..L {
            dot[c] += f64::from(pl[c]) * f64::from(s[c]);
        }
    }
}

/// [`Kernels::update_range`] in plain Rust, the sums added into `rz` and `r2`.
#[allow(clippy::too_many_arguments)]
fn update_scalar<const L: usize>(
    x: &mut [f32],
    r: &mut [f32],
    z: &mut [f32],
    p: &[f32],
    q: &[f32],
    inv_diag: &[f32],
    step: &[f32; L],
    act: &[bool; L],
    rz: &mut [f64; L],
    r2: &mut [f64; L],
) {
    for i in (0..x.len()).step_by(L) {
        for c in 0..L {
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
}

/// The SIMD kernels for one block width: `$v` the `f32` vector type and its operations,
/// `$halves` its conversion to `$h` vectors of four `f64`, `$mask` the lane mask of the
/// active lanes. The same scalar operations per lane as the plain loops, in the same
/// order (multiply, then add; no FMA).
#[cfg(target_arch = "x86_64")]
macro_rules! simd_kernels {
    ($m:ident, $l:expr, $h:expr, $v:ty, $load:ident, $store:ident, $add:ident, $sub:ident,
     $mul:ident, $and:ident, $blendv:ident, $halves:ident, $mask:ident) => {
        mod $m {
            use super::*;
            use std::arch::x86_64::*;

            const L: usize = $l;

            /// Adds the `$h` accumulators of four `f64` into `out`'s lanes.
            ///
            /// # Safety
            /// The CPU must support AVX2.
            #[target_feature(enable = "avx2")]
            #[inline]
            unsafe fn add_lanes(acc: [__m256d; $h], out: &mut [f64]) {
                let mut tmp = [0.0f64; L];
                for (h, v) in acc.iter().enumerate() {
                    _mm256_storeu_pd(tmp.as_mut_ptr().add(4 * h), *v);
                }
                for (o, t) in out.iter_mut().zip(tmp) {
                    *o += t;
                }
            }

            /// [`apply_scalar`] in intrinsics, one vertex's lanes per vector.
            ///
            /// # Safety
            /// The CPU must support AVX2; the lengths are those [`Kernels::apply_rows`]
            /// checks, `dot.len() == L`.
            #[target_feature(enable = "avx2")]
            pub(super) unsafe fn apply(
                graph: &InRange<'_>,
                a: &[f32],
                p: &[f32],
                q: &mut [f32],
                r0: usize,
                dot: &mut [f64],
            ) {
                let off = &graph.graph.offsets;
                let nb = &graph.graph.neighbors;
                let (pp, ap, qp) = (p.as_ptr(), a.as_ptr(), q.as_mut_ptr());
                let mut acc = [_mm256_setzero_pd(); $h];
                for i in 0..q.len() / L {
                    let l = r0 + i;
                    let pl: $v = $load(pp.add(l * L));
                    let mut s = pl;
                    for e in *off.get_unchecked(l)..*off.get_unchecked(l + 1) {
                        let j = *nb.get_unchecked(e) as usize;
                        let pj = $load(pp.add(j * L));
                        let ae = $load(ap.add(e * L));
                        s = $add(s, $mul(ae, $sub(pl, pj)));
                    }
                    $store(qp.add(i * L), s);
                    let (ph, sh) = ($halves(pl), $halves(s));
                    for h in 0..$h {
                        acc[h] = _mm256_add_pd(acc[h], _mm256_mul_pd(ph[h], sh[h]));
                    }
                }
                add_lanes(acc, dot);
            }

            /// [`update_scalar`] in intrinsics: the stopped lanes are blended back to
            /// their old values and masked out of the sums.
            ///
            /// # Safety
            /// The CPU must support AVX2; the lengths are those [`Kernels::update_range`]
            /// checks, `step`, `act`, `rz`, `r2` of length `L`.
            #[target_feature(enable = "avx2")]
            #[allow(clippy::too_many_arguments)]
            pub(super) unsafe fn update(
                x: &mut [f32],
                r: &mut [f32],
                z: &mut [f32],
                p: &[f32],
                q: &[f32],
                inv_diag: &[f32],
                step: &[f32],
                act: &[bool],
                rz_out: &mut [f64],
                r2_out: &mut [f64],
            ) {
                let mk: $v = $mask(act);
                let st: $v = $load(step.as_ptr());
                let (xp, rp, zp) = (x.as_mut_ptr(), r.as_mut_ptr(), z.as_mut_ptr());
                let (pp, qp, dp) = (p.as_ptr(), q.as_ptr(), inv_diag.as_ptr());
                let mut rz = [_mm256_setzero_pd(); $h];
                let mut r2 = [_mm256_setzero_pd(); $h];
                let mut i = 0;
                while i < x.len() {
                    let xv = $load(xp.add(i));
                    let rv = $load(rp.add(i));
                    let zv = $load(zp.add(i));
                    let xi = $add(xv, $mul(st, $load(pp.add(i))));
                    let ri = $sub(rv, $mul(st, $load(qp.add(i))));
                    let zi = $mul(ri, $load(dp.add(i)));
                    $store(xp.add(i), $blendv(xv, xi, mk));
                    $store(rp.add(i), $blendv(rv, ri, mk));
                    $store(zp.add(i), $blendv(zv, zi, mk));
                    // stopped lanes contribute 0 * 0
                    let (rh, zh) = ($halves($and(ri, mk)), $halves($and(zi, mk)));
                    for h in 0..$h {
                        rz[h] = _mm256_add_pd(rz[h], _mm256_mul_pd(rh[h], zh[h]));
                        r2[h] = _mm256_add_pd(r2[h], _mm256_mul_pd(rh[h], rh[h]));
                    }
                    i += L;
                }
                // a masked lane added +0.0 products: the plain loop leaves it untouched
                let (mut rzl, mut r2l) = ([0.0f64; L], [0.0f64; L]);
                add_lanes(rz, &mut rzl);
                add_lanes(r2, &mut r2l);
                for c in 0..L {
                    if act[c] {
                        rz_out[c] += rzl[c];
                        r2_out[c] += r2l[c];
                    }
                }
            }

            /// `p = z + beta p` in intrinsics (multiply, then add).
            ///
            /// # Safety
            /// The CPU must support AVX2; `p.len() == z.len()`, a multiple of `L`,
            /// `beta.len() == L`.
            #[target_feature(enable = "avx2")]
            pub(super) unsafe fn p_update(p: &mut [f32], z: &[f32], beta: &[f32]) {
                let bv: $v = $load(beta.as_ptr());
                let (pp, zp) = (p.as_mut_ptr(), z.as_ptr());
                let mut i = 0;
                while i < p.len() {
                    let v = $mul(bv, $load(pp.add(i)));
                    $store(pp.add(i), $add($load(zp.add(i)), v));
                    i += L;
                }
            }
        }
    };
}

/// The two `f64` halves of an 8-lane `f32` vector (lanes 0-3 and 4-7).
///
/// # Safety
/// The CPU must support AVX2.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
#[inline]
pub(crate) unsafe fn halves8(v: std::arch::x86_64::__m256) -> [std::arch::x86_64::__m256d; 2] {
    use std::arch::x86_64::*;
    [
        _mm256_cvtps_pd(_mm256_castps256_ps128(v)),
        _mm256_cvtps_pd(_mm256_extractf128_ps(v, 1)),
    ]
}

/// A 4-lane `f32` vector as four `f64`.
///
/// # Safety
/// The CPU must support AVX2.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
#[inline]
unsafe fn halves4(v: std::arch::x86_64::__m128) -> [std::arch::x86_64::__m256d; 1] {
    [std::arch::x86_64::_mm256_cvtps_pd(v)]
}

/// All bits set in the active lanes of eight.
///
/// # Safety
/// The CPU must support AVX2; `act.len() >= 8`.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
#[inline]
unsafe fn mask8(act: &[bool]) -> std::arch::x86_64::__m256 {
    use std::arch::x86_64::*;
    let on = |c: usize| if act[c] { -1i32 } else { 0 };
    _mm256_castsi256_ps(_mm256_setr_epi32(
        on(0),
        on(1),
        on(2),
        on(3),
        on(4),
        on(5),
        on(6),
        on(7),
    ))
}

/// All bits set in the active lanes of four.
///
/// # Safety
/// The CPU must support AVX2; `act.len() >= 4`.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
#[inline]
unsafe fn mask4(act: &[bool]) -> std::arch::x86_64::__m128 {
    use std::arch::x86_64::*;
    let on = |c: usize| if act[c] { -1i32 } else { 0 };
    _mm_castsi128_ps(_mm_setr_epi32(on(0), on(1), on(2), on(3)))
}

#[cfg(target_arch = "x86_64")]
simd_kernels!(
    lanes8,
    8,
    2,
    __m256,
    _mm256_loadu_ps,
    _mm256_storeu_ps,
    _mm256_add_ps,
    _mm256_sub_ps,
    _mm256_mul_ps,
    _mm256_and_ps,
    _mm256_blendv_ps,
    halves8,
    mask8
);

#[cfg(target_arch = "x86_64")]
simd_kernels!(
    lanes4,
    4,
    1,
    __m128,
    _mm_loadu_ps,
    _mm_storeu_ps,
    _mm_add_ps,
    _mm_sub_ps,
    _mm_mul_ps,
    _mm_and_ps,
    _mm_blendv_ps,
    halves4,
    mask4
);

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

    /// The SIMD kernels of both widths are the plain loops bit for bit, with some lanes
    /// stopped, on a row range that does not start at 0.
    #[cfg(target_arch = "x86_64")]
    fn simd_kernels_are_the_plain_loops_for<const L: usize>() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
        let g = ring(53);
        let n = g.n_vertices();
        let a8 = to_f32(&coefficients(&g, &mut rng));
        let a: Vec<f32> = a8
            .chunks_exact(LANES)
            .flat_map(|e| e[..L].to_vec())
            .collect();
        let mut v = || -> Vec<f32> { (0..n * L).map(|_| rng.gen_range(-2.0..2.0)).collect() };
        let (x, r, z, p, q, dg) = (v(), v(), v(), v(), v(), v());
        let checked = InRange::new(&g);
        let (scalar, simd) = (Kernels { avx2: false }, Kernels { avx2: true });
        let same = |u: &[f32], w: &[f32]| u.iter().zip(w).all(|(a, b)| a.to_bits() == b.to_bits());
        let same64 =
            |u: &[f64], w: &[f64]| u.iter().zip(w).all(|(a, b)| a.to_bits() == b.to_bits());
        let (mut q1, mut q2) = (q.clone(), q.clone());
        let rows = 5 * L..40 * L;
        let d1 = scalar.apply_rows::<L>(&checked, &a, &p, &mut q1[rows.clone()], 5);
        let d2 = simd.apply_rows::<L>(&checked, &a, &p, &mut q2[rows.clone()], 5);
        assert!(same(&q1, &q2) && same64(&d1, &d2));
        assert!(q1[rows.start..rows.start + L] != q[rows.start..rows.start + L]);
        assert!(same(&q1[..rows.start], &q[..rows.start]));
        let step: [f32; L] = std::array::from_fn(|c| 0.1 + c as f32 * 0.37);
        let act: [bool; L] = std::array::from_fn(|c| c % 3 != 1);
        let (mut x1, mut r1, mut z1) = (x.clone(), r.clone(), z.clone());
        let (mut x2, mut r2, mut z2) = (x.clone(), r.clone(), z.clone());
        let s1 = scalar.update_range::<L>(&mut x1, &mut r1, &mut z1, &p, &q, &dg, &step, &act);
        let s2 = simd.update_range::<L>(&mut x2, &mut r2, &mut z2, &p, &q, &dg, &step, &act);
        assert!(same(&x1, &x2) && same(&r1, &r2) && same(&z1, &z2));
        assert!(same64(&s1.0, &s2.0) && same64(&s1.1, &s2.1));
        assert_eq!(s1.0[1], 0.0);
        // the stopped lanes kept their values
        for i in (1..n * L).step_by(L) {
            assert_eq!(x1[i].to_bits(), x[i].to_bits());
        }
        let beta: [f32; L] = std::array::from_fn(|c| 0.3 * c as f32 - 1.0);
        let (mut p1, mut p2) = (p.clone(), p.clone());
        scalar.p_update::<L>(&mut p1, &z, &beta, false);
        simd.p_update::<L>(&mut p2, &z, &beta, false);
        assert!(same(&p1, &p2));
    }

    #[cfg(target_arch = "x86_64")]
    #[test]
    fn simd_kernels_are_the_plain_loops() {
        if !std::arch::is_x86_feature_detected!("avx2") {
            eprintln!("skipped: this CPU has no AVX2");
            return;
        }
        simd_kernels_are_the_plain_loops_for::<8>();
        simd_kernels_are_the_plain_loops_for::<4>();
    }

    /// A lane's iterate does not depend on the block width: the four-lane CG gives the
    /// first four lanes of the eight-lane one bit for bit (both sequential). With `par`
    /// (fixed chunks of rows, their sums in chunk order) the iterates are the sequential
    /// ones to rounding (here equal: the `f64` sums differ in their last bits at most,
    /// and the steps are rounded to `f32`), and the same whatever the thread count.
    #[test]
    fn block_width_and_chunking_keep_each_lanes_iterate() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(5);
        // more than two chunks of rows
        let g = ring(2 * PAR_ROWS + 999);
        let n = g.n_vertices();
        let a8 = to_f32(&coefficients(&g, &mut rng));
        let rhs8: Vec<f32> = (0..n * LANES).map(|_| rng.gen_range(-1.0..1.0)).collect();
        let four = |v: &[f32]| -> Vec<f32> {
            v.chunks_exact(LANES)
                .flat_map(|e| e[..4].to_vec())
                .collect()
        };
        let (a4, rhs4) = (four(&a8), four(&rhs8));
        let mut x8 = vec![0.0f32; n * LANES];
        let s8 = pcg_block8(&g, &a8, &rhs8, &mut x8, 40, 1e-5);
        let mut x4 = vec![0.0f32; n * 4];
        let s4 = pcg_block_f32::<4>(&g, &a4, &rhs4, &mut x4, 40, 1e-5, false);
        assert!(x4
            .iter()
            .zip(four(&x8))
            .all(|(a, b)| a.to_bits() == b.to_bits()));
        assert_eq!(s4.steps, s8.steps[..4].to_vec());
        let run_par = |threads: usize| {
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .unwrap();
            let mut x = vec![0.0f32; n * 4];
            let st = pool.install(|| pcg_block_f32::<4>(&g, &a4, &rhs4, &mut x, 40, 1e-5, true));
            (x, st)
        };
        let ((xp1, sp1), (xp2, _)) = (run_par(1), run_par(2));
        assert!(xp1
            .iter()
            .zip(&xp2)
            .all(|(a, b)| a.to_bits() == b.to_bits()));
        let size = x4.iter().map(|v| v.abs()).fold(0.0f32, f32::max);
        let err = x4
            .iter()
            .zip(&xp1)
            .map(|(a, b)| (a - b).abs())
            .fold(0.0f32, f32::max);
        assert!(err <= 1e-4 * size, "par vs sequential: {err} of {size}");
        for c in 0..4 {
            assert!(
                sp1.steps[c].abs_diff(s4.steps[c]) <= 1,
                "{:?} {:?}",
                sp1.steps,
                s4.steps
            );
        }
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
