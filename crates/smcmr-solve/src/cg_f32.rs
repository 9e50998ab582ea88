//! One channel of Jacobi-preconditioned conjugate gradients in single precision on the
//! lagged system `(I + L_a) x = rhs`: the separate mode's single-channel CG (the SDF
//! channel of step 1), in place of the `f64` [`crate::cg::pcg`].
//!
//! Storage: the matrix in sliced ELLPACK with slices of eight rows (SELL-8; Kreutzer,
//! Hager, Wellein, Fehske, Bishop, SIAM J. Sci. Comput. 36(5), 2014, sigma = 1): slice `s`
//! holds rows `8 s..8 s + 8`, its entries column by column (entry `k` of its eight rows
//! side by side) and padded to its largest degree, so that one AVX2 vector of eight `f32`
//! carries eight rows through their entries with one gather of `p_j` per column. The
//! vectors `x, r, z, p, q`, the coefficients and the preconditioner are `f32`, padded to a
//! whole number of slices (padding rows have no entries, zero data and stay zero).
//!
//! Arithmetic: per row the CSR loop's, in `f32`: `s = p_l`, then `s = s + a_lj (p_l -
//! p_j)` in entry order (multiply, then add; no FMA). A padding entry names its own row
//! with coefficient `-0.0`, which adds `-0.0`: no change. The inner products `p.q`, `r.z`
//! and `|r|^2` are accumulated in `f64` (each term exact: a product of two `f32`) in eight
//! lanes, lane `r` taking rows `8 s + r`, over fixed chunks of [`PAR_ROWS`] rows; each
//! chunk adds its lanes in lane order and the chunks are added in chunk order. The steps
//! `rz / pq` and `rz_new / rz` are formed in `f64` and rounded to `f32`. So the AVX2
//! kernels and the plain loops give the same bits (tested), and so do one thread and
//! several, sequential and parallel passes (tested): the result depends on the input only.
//!
//! Why: the `f64` CG moved twice the bytes per vector and coefficient, four rows per
//! vector, and added its inner products one row after the other (a chain of dependent
//! adds per pass). Accuracy: the IRLS runs a fixed cap of CG steps far from the CG's own
//! floor, so the iterates are the `f64` ones to the CG's rounding sensitivity (tested
//! against [`crate::cg::pcg`]; whole-benchmark scores in `docs/results/README.md`), as
//! with the multi-channel [`crate::block_cg_f32`].

use crate::block_cg::{PAR_FROM_VERTICES, PAR_ROWS};
use crate::graph_check::InRange;
use rayon::prelude::*;

/// Rows per slice (one AVX2 vector of `f32`).
const C: usize = 8;

/// Slices per chunk of [`PAR_ROWS`] rows.
const CHUNK_SLICES: usize = PAR_ROWS / C;

const _: () = assert!(PAR_ROWS.is_multiple_of(C));

/// The SELL-8 pattern of a vertex graph and, once [`SingleF32::load`] has run, the `f32`
/// coefficients of `I + L_a` and the Jacobi preconditioner; with the CG's vectors, so one
/// value serves every outer iteration of one channel.
pub(crate) struct SingleF32<'g> {
    graph: InRange<'g>,
    /// Slices: `ceil(n / 8)`; vectors have `8 * slices` rows.
    slices: usize,
    /// Slice `s` holds the entry columns `start[s]..start[s + 1]`.
    start: Vec<usize>,
    /// `idx[8 k + r]`: the neighbour of row `8 s + r` in column `k` (its own row in
    /// padding); every one `< 8 * slices <= i32::MAX`.
    idx: Vec<u32>,
    /// `coef[8 k + r]`: its coefficient (`-0.0` in padding).
    coef: Vec<f32>,
    /// `1 / (1 + sum_j a_lj)` per row (formed in `f64`; 1 on padding rows).
    inv_diag: Vec<f32>,
    rhs: Vec<f32>,
    x: Vec<f32>,
    /// Passes over the chunks on the rayon pool (from [`PAR_FROM_VERTICES`] vertices).
    par: bool,
    avx2: bool,
}

impl<'g> SingleF32<'g> {
    /// The pattern of `graph` and the right-hand side `rhs` (length n) rounded to `f32`.
    /// Cost O(n + padded entries).
    ///
    /// # Panics
    /// If `rhs.len() != n`, a neighbour index is `>= n`, or `n` rounded up to a multiple of
    /// eight exceeds `i32::MAX` (the gather's signed 32-bit indices).
    pub(crate) fn new(graph: &'g mesh_io::VertexGraph, rhs: &[f64]) -> Self {
        let graph = InRange::new(graph);
        let n = graph.n;
        assert!(rhs.len() == n, "rhs of length {} for {n} rows", rhs.len());
        let slices = n.div_ceil(C);
        assert!(
            slices * C <= i32::MAX as usize,
            "{n} rows: too many for SELL-8"
        );
        let off = &graph.graph.offsets;
        let nb = &graph.graph.neighbors;
        let deg = |l: usize| if l < n { off[l + 1] - off[l] } else { 0 };
        let mut start = Vec::with_capacity(slices + 1);
        start.push(0);
        for s in 0..slices {
            let w = (0..C).map(|r| deg(s * C + r)).max().unwrap_or(0);
            start.push(start[s] + w);
        }
        let mut idx = vec![0u32; start[slices] * C];
        for s in 0..slices {
            for r in 0..C {
                let l = s * C + r;
                for k in 0..start[s + 1] - start[s] {
                    idx[(start[s] + k) * C + r] =
                        if k < deg(l) { nb[off[l] + k] } else { l as u32 };
                }
            }
        }
        let mut b = vec![0.0f32; slices * C];
        for (bl, &v) in b.iter_mut().zip(rhs) {
            *bl = v as f32;
        }
        SingleF32 {
            graph,
            slices,
            coef: vec![-0.0; idx.len()],
            start,
            idx,
            inv_diag: vec![1.0; slices * C],
            rhs: b,
            x: vec![0.0; slices * C],
            par: n >= PAR_FROM_VERTICES,
            avx2: crate::sliced_ell::has_avx2(),
        }
    }

    /// Rounds the coefficients `a` (aligned with the graph's neighbours, >= 0) into the
    /// slices and forms the preconditioner. Cost O(padded entries).
    ///
    /// # Panics
    /// If `a.len()` is not the graph's entry count.
    pub(crate) fn load(&mut self, a: &[f64]) {
        let off = &self.graph.graph.offsets;
        let n = self.graph.n;
        assert!(a.len() == self.graph.graph.neighbors.len());
        // chunks of slices, each writing its own columns
        let mut parts: Vec<(usize, &mut [f32], &mut [f32])> = Vec::new();
        let (mut coef, mut diag) = (&mut self.coef[..], &mut self.inv_diag[..]);
        let mut s0 = 0;
        while s0 < self.slices {
            let s1 = (s0 + CHUNK_SLICES).min(self.slices);
            let (c, crest) = coef.split_at_mut((self.start[s1] - self.start[s0]) * C);
            let (d, drest) = diag.split_at_mut((s1 - s0) * C);
            parts.push((s0, c, d));
            (coef, diag) = (crest, drest);
            s0 = s1;
        }
        let start = &self.start;
        let fill = |(s0, c, d): &mut (usize, &mut [f32], &mut [f32])| {
            let base = start[*s0];
            for (i, ds) in d.chunks_exact_mut(C).enumerate() {
                let s = *s0 + i;
                for (r, dl) in ds.iter_mut().enumerate() {
                    let l = s * C + r;
                    let (lo, hi) = if l < n { (off[l], off[l + 1]) } else { (0, 0) };
                    let mut sum = 0.0f64;
                    for k in 0..start[s + 1] - start[s] {
                        let at = (start[s] + k - base) * C + r;
                        c[at] = if lo + k < hi {
                            sum += a[lo + k];
                            a[lo + k] as f32
                        } else {
                            -0.0
                        };
                    }
                    *dl = (1.0 / (1.0 + sum)) as f32;
                }
            }
        };
        if self.par {
            parts.par_iter_mut().for_each(fill);
        } else {
            parts.iter_mut().for_each(fill);
        }
    }

    /// Solves `(I + L_a) x = rhs` for the coefficients last [`SingleF32::load`]ed,
    /// warm-started from `x` (length n, rounded to `f32`; the result written back), as
    /// [`crate::cg::pcg`]: stops when the recurrence residual `|r| <= rtol |rhs|`, after
    /// `max_iter` steps, or on a breakdown (`p^T A p <= 0` or NaN). Returns the steps taken
    /// and the final relative residual `|r| / |rhs|` (0 for `rhs = 0`). Cost per step one
    /// pass over the padded entries plus O(n).
    ///
    /// # Panics
    /// If `x.len() != n`.
    pub(crate) fn solve(&mut self, x: &mut [f64], max_iter: usize, rtol: f64) -> (usize, f64) {
        let n = self.graph.n;
        assert!(x.len() == n);
        let rows = self.slices * C;
        for (xl, &v) in self.x.iter_mut().zip(x.iter()) {
            *xl = v as f32;
        }
        let mut r = vec![0.0f32; rows];
        self.apply(&self.x, &mut r);
        let mut z = vec![0.0f32; rows];
        let (mut rz, mut rr, mut bb) = (0.0f64, 0.0f64, 0.0f64);
        for l in 0..rows {
            let rl = self.rhs[l] - r[l];
            r[l] = rl;
            z[l] = rl * self.inv_diag[l];
            rz += f64::from(rl) * f64::from(z[l]);
            rr += f64::from(rl) * f64::from(rl);
            bb += f64::from(self.rhs[l]) * f64::from(self.rhs[l]);
        }
        let rhs_norm = bb.sqrt();
        let target = rtol * rhs_norm;
        let mut rn = rr.sqrt();
        let mut p = z.clone();
        let mut q = vec![0.0f32; rows];
        let mut x32 = std::mem::take(&mut self.x);
        let mut it = 0;
        while it < max_iter {
            if rn <= target || rn == 0.0 {
                break;
            }
            let pq = self.apply(&p, &mut q);
            if pq.is_nan() || pq <= 0.0 {
                break;
            }
            let step = (rz / pq) as f32;
            let (rz_new, r2) = self.update(&mut x32, &mut r, &mut z, &p, &q, step);
            let beta = (rz_new / rz) as f32;
            let dir = |pc: &mut [f32], zc: &[f32]| {
                for (pl, &zl) in pc.iter_mut().zip(zc) {
                    *pl = zl + beta * *pl;
                }
            };
            if self.par {
                p.par_chunks_mut(PAR_ROWS)
                    .zip(z.par_chunks(PAR_ROWS))
                    .for_each(|(pc, zc)| dir(pc, zc));
            } else {
                dir(&mut p, &z);
            }
            rz = rz_new;
            rn = r2.sqrt();
            it += 1;
        }
        for (xl, &v) in x.iter_mut().zip(&x32) {
            *xl = f64::from(v);
        }
        self.x = x32;
        (it, if rhs_norm > 0.0 { rn / rhs_norm } else { 0.0 })
    }

    /// `q = (I + L_a) p` (all padded rows), returning `p.q` summed as the module doc says.
    fn apply(&self, p: &[f32], q: &mut [f32]) -> f64 {
        let one = |(c, qc): (usize, &mut [f32])| -> f64 {
            let s0 = c * CHUNK_SLICES;
            let lanes = if self.avx2 {
                // SAFETY: AVX2 detected; `qc` covers whole slices from s0 (chunks of
                // PAR_ROWS, a multiple of 8, over a multiple of 8 rows); every index in
                // `idx` is < 8 * slices = p.len()
                unsafe { self.apply_avx2(p, qc, s0) }
            } else {
                self.apply_scalar(p, qc, s0)
            };
            lanes.iter().fold(0.0, |s, v| s + v)
        };
        if self.par {
            let parts: Vec<f64> = q.par_chunks_mut(PAR_ROWS).enumerate().map(one).collect();
            parts.into_iter().fold(0.0, |s, v| s + v)
        } else {
            q.chunks_mut(PAR_ROWS)
                .enumerate()
                .map(one)
                .fold(0.0, |s, v| s + v)
        }
    }

    /// The plain loop of [`SingleF32::apply`] over the slices of `q` from `s0`: the lanes'
    /// `p.q`.
    fn apply_scalar(&self, p: &[f32], q: &mut [f32], s0: usize) -> [f64; C] {
        let mut lanes = [0.0f64; C];
        for (i, qs) in q.chunks_exact_mut(C).enumerate() {
            let s = s0 + i;
            for (r, ql) in qs.iter_mut().enumerate() {
                let pl = p[s * C + r];
                let mut acc = pl;
                for k in self.start[s]..self.start[s + 1] {
                    let at = k * C + r;
                    acc += self.coef[at] * (pl - p[self.idx[at] as usize]);
                }
                *ql = acc;
                lanes[r] += f64::from(pl) * f64::from(acc);
            }
        }
        lanes
    }

    /// [`SingleF32::apply_scalar`] with AVX2: eight rows per vector.
    ///
    /// # Safety
    /// The CPU must support AVX2; `q` covers whole slices from `s0`; `p` holds every row
    /// the indices name.
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    unsafe fn apply_avx2(&self, p: &[f32], q: &mut [f32], s0: usize) -> [f64; C] {
        use std::arch::x86_64::*;
        let (pp, ip, cp) = (p.as_ptr(), self.idx.as_ptr(), self.coef.as_ptr());
        let (mut lo, mut hi) = (_mm256_setzero_pd(), _mm256_setzero_pd());
        for (i, qs) in q.chunks_exact_mut(C).enumerate() {
            let s = s0 + i;
            let pl = _mm256_loadu_ps(pp.add(s * C));
            let mut acc = pl;
            for k in *self.start.get_unchecked(s)..*self.start.get_unchecked(s + 1) {
                let j = _mm256_loadu_si256(ip.add(k * C) as *const __m256i);
                let pj = _mm256_i32gather_ps::<4>(pp, j);
                let ak = _mm256_loadu_ps(cp.add(k * C));
                acc = _mm256_add_ps(acc, _mm256_mul_ps(ak, _mm256_sub_ps(pl, pj)));
            }
            _mm256_storeu_ps(qs.as_mut_ptr(), acc);
            let (pl0, pl1) = (_mm256_castps256_ps128(pl), _mm256_extractf128_ps::<1>(pl));
            let (a0, a1) = (_mm256_castps256_ps128(acc), _mm256_extractf128_ps::<1>(acc));
            lo = _mm256_add_pd(lo, _mm256_mul_pd(_mm256_cvtps_pd(pl0), _mm256_cvtps_pd(a0)));
            hi = _mm256_add_pd(hi, _mm256_mul_pd(_mm256_cvtps_pd(pl1), _mm256_cvtps_pd(a1)));
        }
        let mut lanes = [0.0f64; C];
        _mm256_storeu_pd(lanes.as_mut_ptr(), lo);
        _mm256_storeu_pd(lanes.as_mut_ptr().add(4), hi);
        lanes
    }

    #[cfg(not(target_arch = "x86_64"))]
    unsafe fn apply_avx2(&self, _p: &[f32], _q: &mut [f32], _s0: usize) -> [f64; C] {
        unreachable!("avx2 is only detected on x86_64")
    }

    /// `x += step p`, `r -= step q`, `z = r inv_diag` (all padded rows), returning `(r.z,
    /// |r|^2)` summed as the module doc says.
    fn update(
        &self,
        x: &mut [f32],
        r: &mut [f32],
        z: &mut [f32],
        p: &[f32],
        q: &[f32],
        step: f32,
    ) -> (f64, f64) {
        let avx2 = self.avx2;
        let one = |((((xc, rc), zc), (pc, qc)), dc): Chunk<'_>| -> (f64, f64) {
            let (a, b) = if avx2 {
                // SAFETY: AVX2 detected; the chunks are whole slices of equal length
                unsafe { update_avx2(xc, rc, zc, pc, qc, dc, step) }
            } else {
                update_scalar(xc, rc, zc, pc, qc, dc, step)
            };
            (
                a.iter().fold(0.0, |s, v| s + v),
                b.iter().fold(0.0, |s, v| s + v),
            )
        };
        let d = &self.inv_diag;
        let add = |(s, t): (f64, f64), (u, v): (f64, f64)| (s + u, t + v);
        if self.par {
            let parts: Vec<(f64, f64)> = x
                .par_chunks_mut(PAR_ROWS)
                .zip(r.par_chunks_mut(PAR_ROWS))
                .zip(z.par_chunks_mut(PAR_ROWS))
                .zip(p.par_chunks(PAR_ROWS).zip(q.par_chunks(PAR_ROWS)))
                .zip(d.par_chunks(PAR_ROWS))
                .map(one)
                .collect();
            parts.into_iter().fold((0.0, 0.0), add)
        } else {
            x.chunks_mut(PAR_ROWS)
                .zip(r.chunks_mut(PAR_ROWS))
                .zip(z.chunks_mut(PAR_ROWS))
                .zip(p.chunks(PAR_ROWS).zip(q.chunks(PAR_ROWS)))
                .zip(d.chunks(PAR_ROWS))
                .map(one)
                .fold((0.0, 0.0), add)
        }
    }
}

/// One chunk of the update's vectors: `((((x, r), z), (p, q)), inv_diag)`.
type Chunk<'a> = (
    (
        ((&'a mut [f32], &'a mut [f32]), &'a mut [f32]),
        (&'a [f32], &'a [f32]),
    ),
    &'a [f32],
);

/// The plain loop of the update over one chunk: the lanes' `r.z` and `|r|^2`.
fn update_scalar(
    x: &mut [f32],
    r: &mut [f32],
    z: &mut [f32],
    p: &[f32],
    q: &[f32],
    d: &[f32],
    step: f32,
) -> ([f64; C], [f64; C]) {
    let (mut rz, mut rr) = ([0.0f64; C], [0.0f64; C]);
    for l in 0..x.len() {
        x[l] += step * p[l];
        let ri = r[l] - step * q[l];
        r[l] = ri;
        let zi = ri * d[l];
        z[l] = zi;
        rz[l % C] += f64::from(ri) * f64::from(zi);
        rr[l % C] += f64::from(ri) * f64::from(ri);
    }
    (rz, rr)
}

/// [`update_scalar`] with AVX2, eight rows per vector.
///
/// # Safety
/// The CPU must support AVX2; all slices have the same length, a multiple of 8.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn update_avx2(
    x: &mut [f32],
    r: &mut [f32],
    z: &mut [f32],
    p: &[f32],
    q: &[f32],
    d: &[f32],
    step: f32,
) -> ([f64; C], [f64; C]) {
    use std::arch::x86_64::*;
    let st = _mm256_set1_ps(step);
    let (mut rz0, mut rz1, mut rr0, mut rr1) = (
        _mm256_setzero_pd(),
        _mm256_setzero_pd(),
        _mm256_setzero_pd(),
        _mm256_setzero_pd(),
    );
    for l in (0..x.len()).step_by(C) {
        let xv = _mm256_loadu_ps(x.as_ptr().add(l));
        let pv = _mm256_loadu_ps(p.as_ptr().add(l));
        _mm256_storeu_ps(
            x.as_mut_ptr().add(l),
            _mm256_add_ps(xv, _mm256_mul_ps(st, pv)),
        );
        let rv = _mm256_loadu_ps(r.as_ptr().add(l));
        let qv = _mm256_loadu_ps(q.as_ptr().add(l));
        let ri = _mm256_sub_ps(rv, _mm256_mul_ps(st, qv));
        _mm256_storeu_ps(r.as_mut_ptr().add(l), ri);
        let zi = _mm256_mul_ps(ri, _mm256_loadu_ps(d.as_ptr().add(l)));
        _mm256_storeu_ps(z.as_mut_ptr().add(l), zi);
        let (r0, r1) = (
            _mm256_cvtps_pd(_mm256_castps256_ps128(ri)),
            _mm256_cvtps_pd(_mm256_extractf128_ps::<1>(ri)),
        );
        let (z0, z1) = (
            _mm256_cvtps_pd(_mm256_castps256_ps128(zi)),
            _mm256_cvtps_pd(_mm256_extractf128_ps::<1>(zi)),
        );
        rz0 = _mm256_add_pd(rz0, _mm256_mul_pd(r0, z0));
        rz1 = _mm256_add_pd(rz1, _mm256_mul_pd(r1, z1));
        rr0 = _mm256_add_pd(rr0, _mm256_mul_pd(r0, r0));
        rr1 = _mm256_add_pd(rr1, _mm256_mul_pd(r1, r1));
    }
    let (mut rz, mut rr) = ([0.0f64; C], [0.0f64; C]);
    _mm256_storeu_pd(rz.as_mut_ptr(), rz0);
    _mm256_storeu_pd(rz.as_mut_ptr().add(4), rz1);
    _mm256_storeu_pd(rr.as_mut_ptr(), rr0);
    _mm256_storeu_pd(rr.as_mut_ptr().add(4), rr1);
    (rz, rr)
}

#[cfg(not(target_arch = "x86_64"))]
unsafe fn update_avx2(
    _x: &mut [f32],
    _r: &mut [f32],
    _z: &mut [f32],
    _p: &[f32],
    _q: &[f32],
    _d: &[f32],
    _step: f32,
) -> ([f64; C], [f64; C]) {
    unreachable!("avx2 is only detected on x86_64")
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::Model;
    use crate::SolveParams;
    // the f64 CG's fixture: symmetric coefficients, n not a multiple of 8
    use crate::cg::tests::random_system as fixture;

    fn run(
        g: &mesh_io::VertexGraph,
        f: &[f64],
        a: &[f64],
        steps: usize,
        rtol: f64,
        avx2: bool,
        par: bool,
    ) -> (usize, f64, Vec<f64>) {
        let mut s = SingleF32::new(g, f);
        s.avx2 = avx2 && s.avx2;
        s.par = par;
        s.load(a);
        let mut x: Vec<f64> = f.iter().map(|v| 0.5 * v).collect();
        let (it, rel) = s.solve(&mut x, steps, rtol);
        (it, rel, x)
    }

    fn bits(x: &[f64]) -> Vec<u64> {
        x.iter().map(|v| v.to_bits()).collect()
    }

    /// The AVX2 kernels and the plain loops, sequential and chunk-parallel passes on one
    /// thread and on two: the same steps, residual and iterate bit for bit. Level 6 has
    /// 40,962 rows: three chunks, the last one partial and ending in padding rows.
    #[test]
    fn kernels_and_threads_give_the_same_bits() {
        let (g, f, _, a) = fixture(11, 6, 20.0);
        assert!(g.n_vertices() % 8 != 0 && g.n_vertices() > 2 * PAR_ROWS);
        let reference = run(&g, &f, &a, 40, 0.0, false, false);
        for (avx2, par, threads) in [
            (true, false, 1),
            (true, true, 1),
            (true, true, 2),
            (false, true, 2),
        ] {
            let got = rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .unwrap()
                .install(|| run(&g, &f, &a, 40, 0.0, avx2, par));
            assert_eq!(
                got.0, reference.0,
                "avx2 {avx2} par {par} threads {threads}"
            );
            assert_eq!(got.1.to_bits(), reference.1.to_bits());
            assert_eq!(bits(&got.2), bits(&reference.2), "avx2 {avx2} par {par}");
        }
    }

    /// Against the `f64` CG: after a truncated run the iterates agree to single-precision
    /// rounding (relative 1e-4 of the iterate's scale after 20 steps, 1e-3 after 100), run
    /// to a tolerance both stop before the cap at the solution, and the reported residual
    /// is the true one of the returned iterate (evaluated in `f64`) to single precision.
    #[test]
    fn agrees_with_the_double_precision_cg() {
        let (g, f, w, a) = fixture(12, 4, 50.0);
        let n = f.len();
        let m = Model::new_unchecked(&g, &w, &f, None, &SolveParams::default());
        for (steps, rtol, tol) in [(20, 0.0, 1e-4), (100, 0.0, 1e-3), (10_000, 1e-3, 1e-3)] {
            let (it, rel, x) = run(&g, &f, &a, steps, rtol, true, false);
            let mut y: Vec<f64> = f.iter().map(|v| 0.5 * v).collect();
            let (it64, _) = crate::cg::pcg(&m, &a, &f, &mut y, steps, rtol);
            if rtol == 0.0 {
                assert_eq!((it, it64), (steps, steps));
            } else {
                assert!(it < steps && it64 < steps, "{it} / {it64} steps");
            }
            let scale = y.iter().fold(0.0f64, |s, v| s.max(v.abs()));
            let diff = x
                .iter()
                .zip(&y)
                .fold(0.0f64, |s, (p, q)| s.max((p - q).abs()));
            assert!(diff <= tol * scale, "{steps} steps: {diff:e} of {scale:e}");
            let mut ax = vec![0.0; n];
            crate::diffusivity::apply_system(&m, &a, &x, &mut ax);
            let res: f64 = ax.iter().zip(&f).map(|(v, b)| (b - v) * (b - v)).sum();
            let true_rel = res.sqrt() / f.iter().map(|b| b * b).sum::<f64>().sqrt();
            assert!(
                // the recurrence residual leaves the true one at single precision's
                // floor, about eps_f32 |A| |x| / |rhs| (|A| <= 1 + 12 a_max here)
                (rel - true_rel).abs() <= 1e-2 * true_rel + 6e-8 * 601.0,
                "{steps} steps: reported {rel:e}, true {true_rel:e}"
            );
            if rtol > 0.0 {
                assert!(true_rel <= 2.0 * rtol, "{true_rel:e}");
            }
        }
    }

    /// Padding rows stay zero and a zero right-hand side stops at once with residual 0.
    #[test]
    fn zero_rhs_and_padding() {
        let (g, _, _, a) = fixture(13, 2, 5.0);
        let n = g.n_vertices();
        let zero = vec![0.0; n];
        let mut s = SingleF32::new(&g, &zero);
        s.load(&a);
        let mut x = vec![0.0; n];
        assert_eq!(s.solve(&mut x, 50, 1e-6), (0, 0.0));
        let (_, f, _, _) = fixture(14, 2, 5.0);
        let mut s = SingleF32::new(&g, &f);
        s.load(&a);
        let mut x = f.clone();
        s.solve(&mut x, 30, 0.0);
        assert!(s.x[n..].iter().all(|&v| v == 0.0) && s.x.len().is_multiple_of(8));
    }
}
