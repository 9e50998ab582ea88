//! `q = (I + L_a) p` for eight `f32` channels at once (the block CG of
//! [`crate::block_cg_f32`] below [`crate::block_cg::PAR_FROM_VERTICES`] vertices) in sliced
//! ELLPACK form (SELL-2): the rows in slices of two, each slice's entries stored column by
//! column (entry `k` of its two rows side by side) and padded to the slice's larger degree
//! (Kreutzer, Hager, Wellein, Fehske, Bishop, "A unified sparse matrix data format for
//! efficient general sparse matrix-vector multiplication on modern processors with wide
//! SIMD units", SIAM J. Sci. Comput. 36(5), 2014; sigma = 1, no row sorting). One entry is
//! one vector of the eight lanes, so no gather is needed: what the slices change is the
//! control flow.
//!
//! Why: the CSR pass ran one row at a time, a chain of dependent adds per row (one add's
//! latency per entry) and a row-end branch whose trip count varies with the degree. The
//! slices carry two rows through their entries side by side, two independent chains and
//! one trip count per slice. Measured on one core, one pass with its `p . q` (PSB meshes
//! 101 / 21 / 281 / 317 / 1, 8.5k to 27.7k vertices, two rounds, 2026-12-24): CSR
//! 8.4-9.2 / 10.5-11.8 / 12.6-12.9 / 12.4-13.3 / 8.4-8.5 ns per row, slices 6.0-7.5 /
//! 6.7-6.8 / 9.3-9.4 / 8.2-9.3 / 6.8-7.2, with 2-8 % padding entries. Slices of four
//! rows were no faster and pad 4-15 %.
//!
//! Bits: every row's sum is the CSR loop's, term by term in entry order: `s = p_l`, then
//! `s = s + a_lj (p_l - p_j)` per lane (multiply, then add; no FMA). A padding entry
//! points at its own row with coefficient `-0.0` in every lane: its term is
//! `-0.0 * (p_l - p_l) = -0.0`, and `s + (-0.0) = s` for every `s` (also `+-0.0`). The
//! `p . q` sums run over the rows in order in the same `f64` accumulators. So `q` and the
//! sums are the CSR kernel's bit for bit (tested).

use crate::block_cg_f32::apply_scalar;
#[cfg(target_arch = "x86_64")]
use crate::block_cg_f32::halves8;
use crate::graph_check::InRange;
use crate::sliced_ell::{has_avx2, sliced_layout};

/// Lanes per entry: one AVX2 vector of `f32`.
const L: usize = 8;

/// Rows per slice.
const C: usize = 2;

/// The pattern and eight-lane coefficients of `I + L_a` in SELL-2, for the full slices of
/// rows `0..2 * (n / 2)`; a last odd row stays in CSR.
pub(crate) struct SlicedEll8 {
    /// Rows of the graph it was built for.
    n: usize,
    /// Slice `s` holds the entry columns `start[s]..start[s + 1]`.
    start: Vec<usize>,
    /// `idx[2 k + r]`: the neighbour of row `2 s + r` in column `k` of its slice (its own
    /// index in padding).
    idx: Vec<u32>,
    /// `coef[(2 k + r) * 8 + c]`: its coefficient in lane `c` (`-0.0` in padding).
    coef: Vec<f32>,
}

impl SlicedEll8 {
    /// The SELL-2 form of the eight-lane coefficients `a` (`a[e * 8 + c]`, aligned with
    /// `graph.neighbors`); `None` without AVX2 (the CSR kernels are the fallback). Cost
    /// O(n + 8 padded entries) time, 36 bytes per padded entry.
    ///
    /// # Panics
    /// If `a.len() != 8 * graph.graph.neighbors.len()`.
    pub(crate) fn new(graph: &InRange<'_>, a: &[f32]) -> Option<Self> {
        if !has_avx2() {
            return None;
        }
        assert!(a.len() == graph.graph.neighbors.len() * L);
        let (start, idx, coef) = sliced_layout(graph, C, a, L, -0.0f32);
        Some(SlicedEll8 {
            n: graph.n,
            start,
            idx,
            coef,
        })
    }

    /// `q = (I + L_a) p` over all rows (vertex-major blocks of eight lanes, `p[l * 8 + c]`)
    /// and each lane's `p_c . q_c` summed over the rows in order into `dot` (added to what
    /// it holds, as the CSR kernel adds): the CSR kernel's bits. The last row of an odd
    /// `n` goes through the CSR loop ([`apply_scalar`]) with `a`, the coefficients `self`
    /// was built from, its term added after the slices' as the CSR pass adds it.
    ///
    /// # Panics
    /// If `graph`, `a`, `p` or `q` are not those `self` was built for.
    pub(crate) fn apply_dot(
        &self,
        graph: &InRange<'_>,
        a: &[f32],
        p: &[f32],
        q: &mut [f32],
        dot: &mut [f64; L],
    ) {
        assert!(graph.n == self.n && p.len() == self.n * L && q.len() == self.n * L);
        assert!(a.len() == graph.graph.neighbors.len() * L);
        let full = (self.start.len() - 1) * C;
        let (head, tail) = q.split_at_mut(full * L);
        // SAFETY: AVX2 was detected when `self` was built; every index in `idx` is a row
        // < n (a neighbour, checked by InRange, or the row itself); `head` holds the full
        // slices' rows and `p` all n rows (checked above).
        unsafe { self.apply_avx2(p, head, dot) };
        apply_scalar::<L>(graph, a, p, tail, full, dot);
    }

    /// The full slices' rows `q` (`2 * (n / 2)` of them), their `p . q` added into `dot`.
    ///
    /// # Safety
    /// The CPU must support AVX2; `q` holds the full slices' rows, `p` all `n` rows.
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    unsafe fn apply_avx2(&self, p: &[f32], q: &mut [f32], dot: &mut [f64; L]) {
        use std::arch::x86_64::*;
        let (pp, qp) = (p.as_ptr(), q.as_mut_ptr());
        let (ip, cp) = (self.idx.as_ptr(), self.coef.as_ptr());
        let mut acc = [_mm256_setzero_pd(); 2];
        // acc += p_l * q_l per lane, in f64
        macro_rules! add_dot {
            ($pl:expr, $s:expr) => {{
                let (ph, sh) = (halves8($pl), halves8($s));
                for h in 0..2 {
                    acc[h] = _mm256_add_pd(acc[h], _mm256_mul_pd(ph[h], sh[h]));
                }
            }};
        }
        for s in 0..self.start.len() - 1 {
            let l = s * C;
            let p0 = _mm256_loadu_ps(pp.add(l * L));
            let p1 = _mm256_loadu_ps(pp.add((l + 1) * L));
            let (mut s0, mut s1) = (p0, p1);
            for k in *self.start.get_unchecked(s)..*self.start.get_unchecked(s + 1) {
                let j0 = *ip.add(k * C) as usize;
                let j1 = *ip.add(k * C + 1) as usize;
                let a0 = _mm256_loadu_ps(cp.add(k * C * L));
                let a1 = _mm256_loadu_ps(cp.add((k * C + 1) * L));
                let d0 = _mm256_sub_ps(p0, _mm256_loadu_ps(pp.add(j0 * L)));
                let d1 = _mm256_sub_ps(p1, _mm256_loadu_ps(pp.add(j1 * L)));
                s0 = _mm256_add_ps(s0, _mm256_mul_ps(a0, d0));
                s1 = _mm256_add_ps(s1, _mm256_mul_ps(a1, d1));
            }
            _mm256_storeu_ps(qp.add(l * L), s0);
            _mm256_storeu_ps(qp.add((l + 1) * L), s1);
            // p . q in row order, as the CSR kernel adds it
            add_dot!(p0, s0);
            add_dot!(p1, s1);
        }
        let mut t = [0.0f64; L];
        _mm256_storeu_pd(t.as_mut_ptr(), acc[0]);
        _mm256_storeu_pd(t.as_mut_ptr().add(4), acc[1]);
        for (o, x) in dot.iter_mut().zip(t) {
            *o += x;
        }
    }

    #[cfg(not(target_arch = "x86_64"))]
    unsafe fn apply_avx2(&self, _p: &[f32], _q: &mut [f32], _dot: &mut [f64; L]) {
        unreachable!("SlicedEll8 is only built with AVX2")
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use mesh_io::VertexGraph;
    use rand::{Rng, SeedableRng};

    /// The slices give the CSR loop's `q` and per-lane `p . q` bit for bit: rows of degree
    /// 0 to 11 (slices of unequal rows, so most have padding), an odd `n` (the last row in
    /// CSR), coefficients over six decades, and `p` with
    /// signed zeros: a row of degree 0 with `p_l = -0.0` beside a row of degree 11 keeps
    /// `q_l = -0.0` only because padding adds `-0.0`.
    #[test]
    fn slices_give_the_csr_loops_bits() {
        if !has_avx2() {
            eprintln!("skipped: this CPU has no AVX2");
            return;
        }
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(11);
        for n in [2 * 45 + 1, 2 * 40, 1, 3] {
            let mut offsets = vec![0usize];
            let mut neighbors = Vec::new();
            for l in 0..n {
                let deg = if l % 6 == 2 { 0 } else { rng.gen_range(1..12) };
                let mut row: Vec<u32> = (0..deg).map(|_| rng.gen_range(0..n as u32)).collect();
                row.sort_unstable();
                row.dedup();
                row.retain(|&j| j as usize != l);
                neighbors.extend(row);
                offsets.push(neighbors.len());
            }
            let g = VertexGraph { offsets, neighbors };
            let a: Vec<f32> = (0..g.neighbors.len() * L)
                .map(|_| 10f32.powf(rng.gen_range(-3.0..3.0)))
                .collect();
            let mut p: Vec<f32> = (0..n * L).map(|_| rng.gen_range(-1.0..1.0)).collect();
            for l in (2..n).step_by(6) {
                for c in 0..L {
                    p[l * L + c] = if c % 2 == 0 { -0.0 } else { 0.0 };
                }
            }
            let checked = InRange::new(&g);
            let ell = SlicedEll8::new(&checked, &a).unwrap();
            if n >= 80 {
                let padded = ell.start.last().unwrap() * C;
                assert!(padded > g.neighbors.len() + n / 4, "little padding to test");
            }
            let mut q1 = vec![1.0f32; n * L];
            let mut q2 = vec![2.0f32; n * L];
            let mut d1 = [0.0f64; L];
            let mut d2 = [0.0f64; L];
            apply_scalar::<L>(&checked, &a, &p, &mut q1, 0, &mut d1);
            ell.apply_dot(&checked, &a, &p, &mut q2, &mut d2);
            assert!(
                q1.iter().zip(&q2).all(|(x, y)| x.to_bits() == y.to_bits()),
                "n = {n}: q differs"
            );
            assert!(
                d1.iter().zip(&d2).all(|(x, y)| x.to_bits() == y.to_bits()),
                "n = {n}: p . q differs: {d1:?} {d2:?}"
            );
            // the signed zero of a row without neighbours survived its slice's padding
            if n > 2 {
                assert!(q2[2 * L] == 0.0 && q2[2 * L].is_sign_negative());
            }
        }
    }
}
