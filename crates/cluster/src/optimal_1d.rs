//! Exact optimal 1-D k-means by dynamic programming (Ckmeans.1d.dp).

use crate::{Clustering, Error};

/// Globally optimal k-means of scalar values (Wang & Song, "Ckmeans.1d.dp", R Journal 2011;
/// Grønlund et al. 2017 for the divide-and-conquer speed-up): in sorted order the optimal
/// clusters are contiguous, so with `x_(0) <= ... <= x_(n-1)` and `cost(i, j)` the sum of
/// squared deviations of `x_(i..=j)` from their mean (O(1) from prefix sums of `x - median`),
///
/// `D[0][j] = cost(0, j)`, `D[q][j] = min_{q <= i <= j} D[q-1][i-1] + cost(i, j)`,
///
/// and the optimal inertia is `D[k-1][n-1]`. The minimising `i` is monotone in `j` (the cost
/// satisfies the quadrangle inequality), so each layer is computed by divide and conquer in
/// O(n log n); of the last only `D[k-1][n-1]` is read, so it is one row over all its
/// candidates, O(n) (the same value and minimiser, tested). O(k n log n) time, O(k n)
/// memory for the back-pointers.
///
/// Output: labels in the input order, numbered by increasing value (cluster 0 holds the
/// smallest values); centroids = cluster means (one-element rows); inertia in squared units
/// of `values`. Equal values always share a cluster in an optimum (moving a copy to the
/// other, equidistant centroid strictly lowers the inertia); among tied optima the DP keeps
/// the smallest cluster starts, so the result is deterministic.
///
/// # Errors
/// [`Error::Empty`] for no values; [`Error::NonFinite`] (channel 0) naming a NaN/infinity;
/// [`Error::Parameter`] for `k = 0`; [`Error::TooManyClusters`] when `k` exceeds the number
/// of distinct values.
pub fn optimal_1d(values: &[f64], k: usize) -> Result<Clustering, Error> {
    let n = values.len();
    if n == 0 {
        return Err(Error::Empty("no values".into()));
    }
    if let Some(v) = values.iter().position(|x| !x.is_finite()) {
        return Err(Error::NonFinite {
            channel: 0,
            vertex: v,
        });
    }
    if k == 0 {
        return Err(Error::Parameter("k must be at least 1".into()));
    }
    if n > u32::MAX as usize {
        return Err(Error::Parameter(format!(
            "{n} values: the 1-D DP indexes at most {} (32-bit back pointers)",
            u32::MAX
        )));
    }
    let order = total_order(values);
    let distinct = 1 + order
        .windows(2)
        .filter(|w| values[w[0]] != values[w[1]])
        .count();
    if k > distinct {
        return Err(Error::TooManyClusters { k, distinct });
    }
    let shift = values[order[n / 2]];
    let mut s1 = vec![0.0; n + 1];
    let mut s2 = vec![0.0; n + 1];
    for (r, &i) in order.iter().enumerate() {
        let x = values[i] - shift;
        s1[r + 1] = s1[r] + x;
        s2[r + 1] = s2[r] + x * x;
    }
    let cost = |i: usize, j: usize| -> f64 {
        let m = (j + 1 - i) as f64;
        let s = s1[j + 1] - s1[i];
        (s2[j + 1] - s2[i] - s * s / m).max(0.0)
    };
    let mut prev: Vec<f64> = (0..n).map(|j| cost(0, j)).collect();
    // back[q - 1]: layer q's minimisers, for the layers 1..k-1 formed whole (layer 0's
    // clusters start at 0, the last layer's start is its one row's minimiser)
    let mut back: Vec<Vec<u32>> = Vec::with_capacity(k.saturating_sub(2));
    let sums = Sums::new(&s1, &s2);
    // layers 1..k-1 whole; of the last only D[k-1][n-1] is read (the backtrack starts
    // there): one row over all its candidates, O(n) instead of O(n log n)
    for q in 1..k.saturating_sub(1) {
        let mut cur = vec![f64::INFINITY; n];
        let mut arg = vec![0u32; n];
        // cur[j], arg[j] for j < q stay (INFINITY, 0), as in the reference layer
        layer(
            &sums,
            &prev,
            &mut cur[q..],
            &mut arg[q..],
            q,
            n - 1,
            q,
            n - 1,
            PAR_FROM,
        );
        back.push(arg);
        prev = cur;
    }
    let last_start = if k > 1 {
        row_min(&sums, &prev, n - 1, k - 1, n - 1).1
    } else {
        0
    };
    // backtrack cluster starts
    let mut sorted_label = vec![0u32; n];
    let mut j = n - 1;
    for q in (0..k).rev() {
        let i = if q == 0 {
            0
        } else if q == k - 1 {
            last_start
        } else {
            back[q - 1][j] as usize
        };
        for l in &mut sorted_label[i..=j] {
            *l = q as u32;
        }
        if i == 0 {
            break;
        }
        j = i - 1;
    }
    let mut labels = vec![0u32; n];
    let mut sums = vec![0.0; k];
    let mut counts = vec![0usize; k];
    for (r, &i) in order.iter().enumerate() {
        labels[i] = sorted_label[r];
        sums[sorted_label[r] as usize] += values[i];
        counts[sorted_label[r] as usize] += 1;
    }
    let means: Vec<f64> = sums
        .iter()
        .zip(&counts)
        .map(|(s, &c)| s / c.max(1) as f64)
        .collect();
    let inertia = values
        .iter()
        .zip(&labels)
        .map(|(x, &l)| (x - means[l as usize]).powi(2))
        .sum();
    Ok(Clustering {
        labels,
        centroids: means.into_iter().map(|m| vec![m]).collect(),
        inertia,
    })
}

/// The indices of `values` in [`f64::total_cmp`] order, equal values in index order (the
/// stable sort's permutation). Sorted as contiguous `(key, index)` records, the key the
/// bits of the value mapped so that unsigned order is `total_cmp`'s: an indirect sort
/// reads two scattered values per comparison, which at 1.77M values took 0.30 s against
/// 0.065 s (random values, one thread, 2026-12-24).
fn total_order(values: &[f64]) -> Vec<usize> {
    let mut keyed: Vec<(u64, u32)> = values
        .iter()
        .enumerate()
        .map(|(i, &x)| (total_key(x), i as u32))
        .collect();
    // the index breaks ties, so the unstable sort gives the stable one's order
    keyed.sort_unstable();
    keyed.into_iter().map(|(_, i)| i as usize).collect()
}

/// `x`'s bits mapped so that unsigned order is [`f64::total_cmp`]'s: negative values
/// (sign bit set) have all bits flipped, the others only the sign bit.
fn total_key(x: f64) -> u64 {
    let b = x.to_bits();
    if b >> 63 == 1 {
        !b
    } else {
        b ^ (1 << 63)
    }
}

/// Output ranges of at least this many entries split into two halves computed on two
/// threads ([`rayon::join`]); below it one thread recurses alone.
const PAR_FROM: usize = 1 << 15;

/// The prefix sums of `x - shift` and `(x - shift)^2` in sorted order (length n + 1),
/// and whether the CPU has AVX2 (detected once, not at each of the n rows per layer).
struct Sums<'a> {
    s1: &'a [f64],
    s2: &'a [f64],
    avx2: bool,
}

impl<'a> Sums<'a> {
    fn new(s1: &'a [f64], s2: &'a [f64]) -> Self {
        #[cfg(target_arch = "x86_64")]
        let avx2 = std::arch::is_x86_feature_detected!("avx2");
        #[cfg(not(target_arch = "x86_64"))]
        let avx2 = false;
        Sums { s1, s2, avx2 }
    }
}

/// One DP layer: `cur[j - jlo] = min_{i in [ilo, min(ihi, j)]} prev[i-1] + cost(i, j)` and
/// `arg[j - jlo]` its smallest minimiser, for `j` in `jlo..=jhi` (`cur` and `arg` hold
/// exactly that range), where `cost(i, j) = max(0, S2 - S1^2 / (j + 1 - i))` with `S1, S2`
/// the sums of `x_(i..=j) - shift` and of their squares (prefix-sum differences).
///
/// Divide and conquer on the monotone minimiser (Grønlund et al. 2017): the middle `j`'s
/// minimiser splits both the `j` range and the `i` range. Each middle `j` is
/// [`row_min`] (four candidates `i` per AVX2 vector where the CPU has it, the scalar
/// loop's arithmetic per candidate); halves of at least `par_from` entries run on two
/// threads. Both change only how the work is scheduled: every `cur` and `arg` equals
/// the one-thread scalar recursion's bit for bit (tested).
#[allow(clippy::too_many_arguments)]
fn layer(
    sums: &Sums,
    prev: &[f64],
    cur: &mut [f64],
    arg: &mut [u32],
    jlo: usize,
    jhi: usize,
    ilo: usize,
    ihi: usize,
    par_from: usize,
) {
    if jlo > jhi {
        return;
    }
    let mid = jlo + (jhi - jlo) / 2;
    let (v, i) = row_min(sums, prev, mid, ilo, ihi.min(mid));
    let (cl, rest) = cur.split_at_mut(mid - jlo);
    let (al, arest) = arg.split_at_mut(mid - jlo);
    rest[0] = v;
    arest[0] = i as u32;
    let (cr, ar) = (&mut rest[1..], &mut arest[1..]);
    let left = |cl: &mut [f64], al: &mut [u32]| {
        if mid > jlo {
            layer(sums, prev, cl, al, jlo, mid - 1, ilo, i, par_from);
        }
    };
    let right = |cr: &mut [f64], ar: &mut [u32]| {
        layer(sums, prev, cr, ar, mid + 1, jhi, i, ihi, par_from);
    };
    if jhi - jlo >= par_from {
        rayon::join(|| left(cl, al), || right(cr, ar));
    } else {
        left(cl, al);
        right(cr, ar);
    }
}

/// `min_{i in [ilo, ihi]} prev[i-1] + cost(i, j)` (see [`layer`]) and the smallest `i`
/// reaching it; `(INFINITY, ilo)` when every candidate is infinite. `1 <= ilo`, `ihi <= j`.
fn row_min(sums: &Sums, prev: &[f64], j: usize, ilo: usize, ihi: usize) -> (f64, usize) {
    #[cfg(target_arch = "x86_64")]
    {
        if ihi >= ilo + 8 && sums.avx2 {
            // SAFETY: AVX2 is present (detected in `Sums::new`).
            return unsafe { row_min_avx2(sums, prev, j, ilo, ihi) };
        }
    }
    row_min_scalar(sums, prev, j, ilo, ihi, (f64::INFINITY, ilo))
}

/// [`row_min`] one candidate at a time from `best` (strictly smaller values replace it).
fn row_min_scalar(
    sums: &Sums,
    prev: &[f64],
    j: usize,
    ilo: usize,
    ihi: usize,
    mut best: (f64, usize),
) -> (f64, usize) {
    let (s1j, s2j) = (sums.s1[j + 1], sums.s2[j + 1]);
    for i in ilo..=ihi {
        let m = (j + 1 - i) as f64;
        let s = s1j - sums.s1[i];
        let v = prev[i - 1] + (s2j - sums.s2[i] - s * s / m).max(0.0);
        if v < best.0 {
            best = (v, i);
        }
    }
    best
}

/// [`row_min`] four candidates per vector: lane `l` keeps the first minimum of the
/// candidates `ilo + l, ilo + l + 4, ...` (strict `<`, as the scalar loop), the tail goes
/// through [`row_min_scalar`], and the overall answer is the smallest value with the
/// smallest index among equal ones: the scalar loop's first minimum. Each candidate's
/// value is the scalar loop's operations in its order (no FMA), so the same bits, except
/// that a zero cost may carry the other sign (`max_pd` against `max`); `-0 == +0`, so the
/// minimiser is the same.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn row_min_avx2(
    sums: &Sums,
    prev: &[f64],
    j: usize,
    ilo: usize,
    ihi: usize,
) -> (f64, usize) {
    use std::arch::x86_64::*;
    let (s1, s2) = (sums.s1, sums.s2);
    let s1j = _mm256_set1_pd(s1[j + 1]);
    let s2j = _mm256_set1_pd(s2[j + 1]);
    let zero = _mm256_setzero_pd();
    let four = _mm256_set1_pd(4.0);
    let m0 = (j + 1 - ilo) as f64;
    // m = j + 1 - i for the four lanes, exact integers (< 2^53)
    let mut m = _mm256_setr_pd(m0, m0 - 1.0, m0 - 2.0, m0 - 3.0);
    let mut best_v = _mm256_set1_pd(f64::INFINITY);
    let mut best_i = _mm256_set1_pd(ilo as f64);
    let mut idx = _mm256_setr_pd(
        ilo as f64,
        ilo as f64 + 1.0,
        ilo as f64 + 2.0,
        ilo as f64 + 3.0,
    );
    let blocks = (ihi + 1 - ilo) / 4;
    for b in 0..blocks {
        let i = ilo + 4 * b;
        // SAFETY: i + 3 <= ihi <= j < n, and prev, s1, s2 have n, n + 1, n + 1 entries
        let (p, a1, a2) = unsafe {
            (
                _mm256_loadu_pd(prev.as_ptr().add(i - 1)),
                _mm256_loadu_pd(s1.as_ptr().add(i)),
                _mm256_loadu_pd(s2.as_ptr().add(i)),
            )
        };
        let s = _mm256_sub_pd(s1j, a1);
        let c = _mm256_sub_pd(
            _mm256_sub_pd(s2j, a2),
            _mm256_div_pd(_mm256_mul_pd(s, s), m),
        );
        let v = _mm256_add_pd(p, _mm256_max_pd(c, zero));
        let lt = _mm256_cmp_pd::<_CMP_LT_OQ>(v, best_v);
        best_v = _mm256_blendv_pd(best_v, v, lt);
        best_i = _mm256_blendv_pd(best_i, idx, lt);
        idx = _mm256_add_pd(idx, four);
        m = _mm256_sub_pd(m, four);
    }
    let (mut vs, mut is) = ([0.0f64; 4], [0.0f64; 4]);
    // SAFETY: four f64 each
    unsafe {
        _mm256_storeu_pd(vs.as_mut_ptr(), best_v);
        _mm256_storeu_pd(is.as_mut_ptr(), best_i);
    }
    let tail = row_min_scalar(sums, prev, j, ilo + 4 * blocks, ihi, (f64::INFINITY, ilo));
    let mut best = tail;
    for l in 0..4 {
        let (v, i) = (vs[l], is[l] as usize);
        if v < best.0 || (v == best.0 && i < best.1) {
            best = (v, i);
        }
    }
    best
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    /// Minimum inertia over all k^n labellings with k non-empty clusters.
    fn brute(x: &[f64], k: usize) -> f64 {
        let n = x.len();
        let mut best = f64::INFINITY;
        let mut lab = vec![0usize; n];
        loop {
            let mut sum = vec![0.0; k];
            let mut cnt = vec![0usize; k];
            for (i, &l) in lab.iter().enumerate() {
                sum[l] += x[i];
                cnt[l] += 1;
            }
            if cnt.iter().all(|&c| c > 0) {
                let e: f64 = lab
                    .iter()
                    .enumerate()
                    .map(|(i, &l)| (x[i] - sum[l] / cnt[l] as f64).powi(2))
                    .sum();
                best = best.min(e);
            }
            let mut p = 0;
            while p < n && lab[p] == k - 1 {
                lab[p] = 0;
                p += 1;
            }
            if p == n {
                return best;
            }
            lab[p] += 1;
        }
    }

    #[test]
    fn equals_brute_force_on_random_inputs() {
        let mut rng = ChaCha8Rng::seed_from_u64(11);
        for trial in 0..200 {
            let n = rng.gen_range(1..=8);
            let k = rng.gen_range(1..=n.min(4));
            // some trials with repeated values (integers), others continuous
            let x: Vec<f64> = (0..n)
                .map(|_| {
                    if trial % 3 == 0 {
                        rng.gen_range(0..4) as f64
                    } else {
                        rng.gen_range(-5.0..5.0)
                    }
                })
                .collect();
            let r = optimal_1d(&x, k);
            let distinct = {
                let mut s = x.clone();
                s.sort_by(f64::total_cmp);
                s.dedup();
                s.len()
            };
            if k > distinct {
                assert_eq!(r.unwrap_err(), Error::TooManyClusters { k, distinct });
                continue;
            }
            let c = r.unwrap();
            let b = brute(&x, k);
            assert!(
                (c.inertia - b).abs() <= 1e-9 * (1.0 + b),
                "trial {trial}: {x:?} k={k}: dp {} brute {b}",
                c.inertia
            );
            // labels ordered by value: cluster means increase
            assert!(c.centroids.windows(2).all(|w| w[0][0] < w[1][0]));
            assert!(c.labels.iter().all(|&l| (l as usize) < k));
        }
    }

    /// The divide and conquer of [`layer`] as it was before the vectors and threads: one
    /// candidate at a time on one thread (the reference).
    fn reference_layer(
        cost: &dyn Fn(usize, usize) -> f64,
        prev: &[f64],
        cur: &mut [f64],
        arg: &mut [u32],
        (jlo, jhi, ilo, ihi): (usize, usize, usize, usize),
    ) {
        if jlo > jhi {
            return;
        }
        let mid = jlo + (jhi - jlo) / 2;
        let mut best = (f64::INFINITY, ilo);
        for i in ilo..=ihi.min(mid) {
            let v = prev[i - 1] + cost(i, mid);
            if v < best.0 {
                best = (v, i);
            }
        }
        cur[mid] = best.0;
        arg[mid] = best.1 as u32;
        if mid > jlo {
            reference_layer(cost, prev, cur, arg, (jlo, mid - 1, ilo, best.1));
        }
        reference_layer(cost, prev, cur, arg, (mid + 1, jhi, best.1, ihi));
    }

    #[test]
    fn layers_equal_the_one_thread_scalar_recursion() {
        // every layer's values and minimisers, vectors and threads (a small par_from, so
        // that the split runs at these sizes) against the reference, on values with many
        // ties (integers, where cost is often exactly 0) and on continuous ones
        let mut rng = ChaCha8Rng::seed_from_u64(5);
        for trial in 0..24 {
            let n = [9, 13, 200, 3001][trial % 4];
            let mut x: Vec<f64> = (0..n)
                .map(|_| {
                    if trial % 3 == 0 {
                        rng.gen_range(0..6) as f64
                    } else {
                        rng.gen_range(-5.0..5.0)
                    }
                })
                .collect();
            x.sort_by(f64::total_cmp);
            let shift = x[n / 2];
            let mut s1 = vec![0.0; n + 1];
            let mut s2 = vec![0.0; n + 1];
            for (r, &v) in x.iter().enumerate() {
                s1[r + 1] = s1[r] + (v - shift);
                s2[r + 1] = s2[r] + (v - shift) * (v - shift);
            }
            let cost = |i: usize, j: usize| -> f64 {
                let m = (j + 1 - i) as f64;
                let s = s1[j + 1] - s1[i];
                (s2[j + 1] - s2[i] - s * s / m).max(0.0)
            };
            let sums = Sums::new(&s1, &s2);
            let mut prev: Vec<f64> = (0..n).map(|j| cost(0, j)).collect();
            for q in 1..n.min(6) {
                let (mut c0, mut a0) = (vec![f64::INFINITY; n], vec![0u32; n]);
                reference_layer(&cost, &prev, &mut c0, &mut a0, (q, n - 1, q, n - 1));
                for par_from in [4, PAR_FROM] {
                    let (mut c1, mut a1) = (vec![f64::INFINITY; n], vec![0u32; n]);
                    layer(
                        &sums,
                        &prev,
                        &mut c1[q..],
                        &mut a1[q..],
                        q,
                        n - 1,
                        q,
                        n - 1,
                        par_from,
                    );
                    assert_eq!(a1, a0, "trial {trial} layer {q} par_from {par_from}");
                    assert!(
                        c1.iter().zip(&c0).all(|(a, b)| a == b),
                        "trial {trial} layer {q}: values differ"
                    );
                }
                // as the last layer, only its last entry is formed, by one row over all
                // candidates: the divide and conquer's value and minimiser
                let (v, i) = row_min(&sums, &prev, n - 1, q, n - 1);
                assert_eq!(
                    (v.to_bits(), i as u32),
                    (c0[n - 1].to_bits(), a0[n - 1]),
                    "trial {trial}: layer {q} as the last"
                );
                prev = c0;
            }
        }
    }

    /// The keyed sort gives the stable indirect sort's permutation: ties in index order,
    /// `-0.0` before `+0.0`, negatives, subnormals and infinities in `total_cmp` order.
    #[test]
    fn total_order_is_the_stable_total_cmp_sort() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(5);
        let specials = [
            0.0,
            -0.0,
            f64::MIN_POSITIVE / 4.0,
            -f64::MIN_POSITIVE / 4.0,
            f64::INFINITY,
            f64::NEG_INFINITY,
            f64::MAX,
            f64::MIN,
            1.0,
            -1.0,
        ];
        let values: Vec<f64> = (0..5000)
            .map(|i| match i % 4 {
                0 => specials[rng.gen_range(0..specials.len())],
                1 => rng.gen_range(-3i32..3) as f64,
                _ => rng.gen_range(-1e3..1e3),
            })
            .collect();
        let mut expect: Vec<usize> = (0..values.len()).collect();
        expect.sort_by(|&a, &b| values[a].total_cmp(&values[b]));
        assert_eq!(total_order(&values), expect);
    }

    #[test]
    fn known_split_and_errors() {
        let x = [10.0, 0.0, 11.0, 1.0, 20.0];
        let c = optimal_1d(&x, 3).unwrap();
        assert_eq!(c.labels, vec![1, 0, 1, 0, 2]);
        assert!((c.inertia - 1.0).abs() < 1e-12);
        // repeated values stay together: [1,0,3,1], k=2 -> {0,1,1},{3}, inertia 2/3
        let c = optimal_1d(&[1.0, 0.0, 3.0, 1.0], 2).unwrap();
        assert!((c.inertia - 2.0 / 3.0).abs() < 1e-12);
        assert_eq!(c.labels, vec![0, 0, 1, 0]);
        assert!(matches!(optimal_1d(&[], 1), Err(Error::Empty(_))));
        assert!(matches!(
            optimal_1d(&[1.0, f64::INFINITY], 1),
            Err(Error::NonFinite { vertex: 1, .. })
        ));
        assert!(matches!(optimal_1d(&[1.0], 0), Err(Error::Parameter(_))));
    }

    #[test]
    fn large_input_agrees_with_lloyd_bound() {
        // On 20k values the DP optimum is never worse than k-means from any start.
        let mut rng = ChaCha8Rng::seed_from_u64(2);
        let x: Vec<f64> = (0..20_000)
            .map(|i| (i % 5) as f64 * 3.0 + rng.gen_range(-2.0..2.0))
            .collect();
        let c = optimal_1d(&x, 5).unwrap();
        let km = crate::kmeans(std::slice::from_ref(&x), 5, 3, 1).unwrap();
        assert!(
            c.inertia <= km.inertia * (1.0 + 1e-12),
            "dp {} kmeans {}",
            c.inertia,
            km.inertia
        );
        let recomputed: f64 = x
            .iter()
            .zip(&c.labels)
            .map(|(v, &l)| (v - c.centroids[l as usize][0]).powi(2))
            .sum();
        assert!((recomputed - c.inertia).abs() < 1e-9 * c.inertia);
    }
}
