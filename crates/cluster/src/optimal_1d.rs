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
/// O(n log n): O(k n log n) time, O(k n) memory for the back-pointers.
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
    let mut order: Vec<usize> = (0..n).collect();
    order.sort_by(|&a, &b| values[a].total_cmp(&values[b]));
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
    let mut back: Vec<Vec<u32>> = Vec::with_capacity(k);
    back.push(vec![0; n]);
    for q in 1..k {
        let mut cur = vec![f64::INFINITY; n];
        let mut arg = vec![0u32; n];
        let mut layer = Layer {
            prev: &prev,
            cur: &mut cur,
            arg: &mut arg,
            cost: &cost,
        };
        layer.solve(q, n - 1, q, n - 1);
        back.push(arg);
        prev = cur;
    }
    // backtrack cluster starts
    let mut sorted_label = vec![0u32; n];
    let mut j = n - 1;
    for q in (0..k).rev() {
        let i = back[q][j] as usize;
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

/// One DP layer `q`: `cur[j] = min_{i in [q, j]} prev[i-1] + cost(i, j)`, `arg[j]` the
/// smallest minimiser.
struct Layer<'a, F: Fn(usize, usize) -> f64> {
    prev: &'a [f64],
    cur: &'a mut [f64],
    arg: &'a mut [u32],
    cost: &'a F,
}

impl<F: Fn(usize, usize) -> f64> Layer<'_, F> {
    /// Fills `cur[jlo..=jhi]` knowing the minimisers lie in `[ilo, ihi]`.
    fn solve(&mut self, jlo: usize, jhi: usize, ilo: usize, ihi: usize) {
        if jlo > jhi {
            return;
        }
        let mid = jlo + (jhi - jlo) / 2;
        let mut best = (f64::INFINITY, ilo);
        for i in ilo..=ihi.min(mid) {
            let v = self.prev[i - 1] + (self.cost)(i, mid);
            if v < best.0 {
                best = (v, i);
            }
        }
        self.cur[mid] = best.0;
        self.arg[mid] = best.1 as u32;
        if mid > jlo {
            self.solve(jlo, mid - 1, ilo, best.1);
        }
        self.solve(mid + 1, jhi, best.1, ihi);
    }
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
