//! `q = (I + L_a) p` for one channel in sliced ELLPACK form (SELL-4): the rows in slices
//! of four, each slice's entries stored column by column (entry `k` of its four rows side
//! by side) and padded to the slice's largest degree, so that one AVX2 vector of four
//! `f64` carries four rows through their entries with one gather of `p_j` per column
//! (Kreutzer, Hager, Wellein, Fehske, Bishop, "A unified sparse matrix data format for
//! efficient general sparse matrix-vector multiplication on modern processors with wide
//! SIMD units", SIAM J. Sci. Comput. 36(5), 2014; here without the row sorting, sigma = 1).
//!
//! Why: the single-channel CG's pass ([`crate::cg`], the SDF channel of step 1) ran one
//! row at a time, a chain of dependent adds per row and a row-end branch whose trip
//! count varies from row to row; the slices run four rows in step, with one trip count
//! per slice.
//!
//! Bits: every row's sum is the CSR loop's, term by term in entry order:
//! `s = p_l`, then `s = s + a_lj (p_l - p_j)` (multiply, then add; no FMA). A padding
//! entry points at its own row with coefficient `-0.0`: its term is
//! `-0.0 * (p_l - p_l) = -0.0` and `s + (-0.0) = s` for every `s` (also `+-0.0`), so the
//! result is the CSR loop's bit for bit (tested), and so is the `p . q` summed over the
//! rows in order.

use crate::graph_check::InRange;

/// Rows per slice (one AVX2 vector of `f64`).
const C: usize = 4;

/// The pattern and coefficients of `I + L_a` in SELL-4, for the full slices of rows
/// `0..4 * (n / 4)`; the last `n % 4` rows stay in CSR.
pub(crate) struct SlicedEll {
    /// Rows of the graph it was built for.
    n: usize,
    /// Slice `s` holds the entry columns `start[s]..start[s + 1]`.
    start: Vec<usize>,
    /// `idx[4 k + r]`: the neighbour of row `4 s + r` in column `k` of its slice (its own
    /// index in padding); every one `< n <= i32::MAX`, so the gather's signed 32-bit lanes
    /// read the same bits.
    idx: Vec<u32>,
    /// `coef[4 k + r]`: its coefficient (`-0.0` in padding).
    coef: Vec<f64>,
}

impl SlicedEll {
    /// The SELL-4 form of the coefficients `a` (aligned with `graph.neighbors`); `None`
    /// without AVX2 (the CSR loop is the fallback) or when an index does not fit the
    /// gather's 32-bit signed indices. Cost O(n + padded entries).
    pub(crate) fn new(graph: &InRange<'_>, a: &[f64]) -> Option<Self> {
        if !has_avx2() || graph.n > i32::MAX as usize {
            return None;
        }
        assert!(a.len() == graph.graph.neighbors.len());
        let (start, idx, coef) = sliced_layout(graph, C, a, 1, -0.0);
        Some(SlicedEll {
            n: graph.n,
            start,
            idx,
            coef,
        })
    }

    /// Rows `l0..l0 + q.len()` of `q = (I + L_a) p` (`l0` a multiple of 4), returning
    /// their `p_l q_l` summed in row order: the bits of the CSR loop `csr_rows(rows,
    /// first row, sum so far)`, which the rows after the last whole slice of the range
    /// are handed to.
    ///
    /// # Panics
    /// If `l0` is not a multiple of 4, or `graph`, the rows or `p` are not those `self`
    /// was built for.
    pub(crate) fn apply_dot(
        &self,
        graph: &InRange<'_>,
        p: &[f64],
        q: &mut [f64],
        l0: usize,
        csr_rows: impl FnOnce(&mut [f64], usize, f64) -> f64,
    ) -> f64 {
        assert!(graph.n == self.n && p.len() == self.n && l0 + q.len() <= self.n);
        assert!(l0.is_multiple_of(C));
        let full = (self.start.len() - 1) * C;
        // whole slices from l0; the rest (past the last full slice, or a range ending
        // inside a slice) goes to the CSR loop
        let end = l0 + ((l0 + q.len()).min(full).max(l0) - l0) / C * C;
        let (head, tail) = q.split_at_mut(end - l0);
        // SAFETY: AVX2 was detected when `self` was built; `head` covers full slices
        // `l0 / 4..end / 4`, every index in `idx` is a row < n = p.len() (a neighbour,
        // InRange, or the row itself).
        let pq = unsafe { self.apply_slices_avx2(p, head, l0) };
        if tail.is_empty() {
            pq
        } else {
            // rows past the last full slice: the CSR loop, its sum continuing in order
            csr_rows(tail, end, pq)
        }
    }

    /// The full slices covering `q` (rows `l0..l0 + q.len()`, whole slices).
    ///
    /// # Safety
    /// The CPU must support AVX2; `q` covers whole slices within the first
    /// `start.len() - 1`; `p` holds every row the indices name.
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    unsafe fn apply_slices_avx2(&self, p: &[f64], q: &mut [f64], l0: usize) -> f64 {
        use std::arch::x86_64::*;
        let (pp, ip, cp) = (p.as_ptr(), self.idx.as_ptr(), self.coef.as_ptr());
        let mut pq = 0.0;
        for (i, qs) in q.chunks_exact_mut(C).enumerate() {
            let s = l0 / C + i;
            let pl = _mm256_loadu_pd(pp.add(s * C));
            let mut acc = pl;
            for k in *self.start.get_unchecked(s)..*self.start.get_unchecked(s + 1) {
                let j = _mm_loadu_si128(ip.add(k * C) as *const __m128i);
                let pj = _mm256_i32gather_pd::<8>(pp, j);
                let ak = _mm256_loadu_pd(cp.add(k * C));
                acc = _mm256_add_pd(acc, _mm256_mul_pd(ak, _mm256_sub_pd(pl, pj)));
            }
            _mm256_storeu_pd(qs.as_mut_ptr(), acc);
            // p . q in row order, as the CSR loop adds it
            for (r, &qr) in qs.iter().enumerate() {
                pq += *pp.add(s * C + r) * qr;
            }
        }
        pq
    }

    #[cfg(not(target_arch = "x86_64"))]
    unsafe fn apply_slices_avx2(&self, _p: &[f64], _q: &mut [f64], _l0: usize) -> f64 {
        unreachable!("SlicedEll is only built with AVX2")
    }
}

/// The sliced ELLPACK layout of `graph`'s rows in slices of `c`, for coefficients of
/// `lanes` values per entry (`a[e * lanes..(e + 1) * lanes]`, aligned with
/// `graph.neighbors`): slice `s` (rows `c s..c s + c`, the full slices only) holds the
/// entry columns `start[s]..start[s + 1]`, as many as its largest degree; `idx[c k + r]`
/// is the neighbour of row `c s + r` in column `k`, and `coef[(c k + r) * lanes..]` its
/// coefficients. A padding entry points at its own row with `pad` in every lane. Rows
/// past the last full slice are not in it. Cost O(n + lanes * padded entries).
pub(crate) fn sliced_layout<T: Copy>(
    graph: &InRange<'_>,
    c: usize,
    a: &[T],
    lanes: usize,
    pad: T,
) -> (Vec<usize>, Vec<u32>, Vec<T>) {
    let off = &graph.graph.offsets;
    let nb = &graph.graph.neighbors;
    assert!(a.len() == nb.len() * lanes);
    let slices = graph.n / c;
    let mut start = Vec::with_capacity(slices + 1);
    start.push(0);
    for s in 0..slices {
        let w = (0..c)
            .map(|r| off[s * c + r + 1] - off[s * c + r])
            .max()
            .unwrap_or(0);
        start.push(start[s] + w);
    }
    let cols = start[slices];
    let mut idx = vec![0u32; cols * c];
    let mut coef = vec![pad; cols * c * lanes];
    for s in 0..slices {
        for r in 0..c {
            let l = s * c + r;
            let (lo, hi) = (off[l], off[l + 1]);
            for k in 0..start[s + 1] - start[s] {
                let at = (start[s] + k) * c + r;
                if lo + k < hi {
                    idx[at] = nb[lo + k];
                    coef[at * lanes..(at + 1) * lanes]
                        .copy_from_slice(&a[(lo + k) * lanes..(lo + k + 1) * lanes]);
                } else {
                    idx[at] = l as u32;
                }
            }
        }
    }
    (start, idx, coef)
}

/// Whether the CPU has AVX2 (the sliced kernels' requirement).
pub(crate) fn has_avx2() -> bool {
    #[cfg(target_arch = "x86_64")]
    {
        std::arch::is_x86_feature_detected!("avx2")
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        false
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use mesh_io::VertexGraph;
    use rand::{Rng, SeedableRng};

    /// The CSR loop the slices replace.
    fn csr(g: &InRange<'_>, a: &[f64], p: &[f64], q: &mut [f64], l0: usize, pq: f64) -> f64 {
        crate::cg::apply_system_dot(g, a, p, q, l0, pq)
    }

    /// The slices give the CSR loop's `q` and `p . q` bit for bit, on rows of degree 0 to
    /// 11 (slices of very different widths, so most rows have padding), a tail of three
    /// rows past the last slice, row ranges that start inside the graph and end inside
    /// the slices or the tail, and `p` with signed zeros: a row of degree 0 with `p_l =
    /// -0.0` in a padded slice keeps `q_l = -0.0` only because padding adds `-0.0`.
    #[test]
    fn slices_give_the_csr_loops_bits() {
        if !has_avx2() {
            eprintln!("skipped: this CPU has no AVX2");
            return;
        }
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
        let n = 4 * 37 + 3;
        let mut offsets = vec![0usize];
        let mut neighbors = Vec::new();
        for l in 0..n {
            let deg = if l % 9 == 4 { 0 } else { rng.gen_range(1..12) };
            let mut row: Vec<u32> = (0..deg).map(|_| rng.gen_range(0..n as u32)).collect();
            row.sort_unstable();
            row.dedup();
            row.retain(|&j| j as usize != l);
            neighbors.extend(row);
            offsets.push(neighbors.len());
        }
        let g = VertexGraph { offsets, neighbors };
        let a: Vec<f64> = (0..g.neighbors.len())
            .map(|_| 10f64.powf(rng.gen_range(-3.0..3.0)))
            .collect();
        let mut p: Vec<f64> = (0..n).map(|_| rng.gen_range(-1.0..1.0)).collect();
        for l in (4..n).step_by(9) {
            p[l] = -0.0;
        }
        for l in (7..n).step_by(13) {
            p[l] = 0.0;
        }
        let checked = InRange::new(&g);
        let ell = SlicedEll::new(&checked, &a).unwrap();
        let padded = ell.start.last().unwrap() * C;
        assert!(padded > g.neighbors.len() + n / 4, "little padding to test");
        for (l0, len) in [(0, n), (8, n - 8), (0, 40), (12, 61), (4 * 36, 7)] {
            let mut q1 = vec![1.0; len];
            let mut q2 = vec![2.0; len];
            let d1 = csr(&checked, &a, &p, &mut q1, l0, 0.0);
            let d2 = ell.apply_dot(&checked, &p, &mut q2, l0, |t, r0, s| {
                csr(&checked, &a, &p, t, r0, s)
            });
            assert!(
                q1.iter().zip(&q2).all(|(x, y)| x.to_bits() == y.to_bits()),
                "rows {l0}..{}",
                l0 + len
            );
            assert_eq!(d1.to_bits(), d2.to_bits(), "rows {l0}..{}", l0 + len);
        }
        // the signed zero of a row without neighbours survived its slice's padding
        let mut q = vec![0.0; n];
        ell.apply_dot(&checked, &p, &mut q, 0, |t, r0, s| {
            csr(&checked, &a, &p, t, r0, s)
        });
        assert!(q[4].is_sign_negative() && q[4] == 0.0);
    }
}
