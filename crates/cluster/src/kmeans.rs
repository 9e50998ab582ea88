//! k-means (Lloyd) with k-means++ seeding and seeded restarts.

use crate::points::{dist2, nearest, Points};
use crate::{Clustering, Error};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;

/// Default number of restarts of [`kmeans`].
pub const DEFAULT_RESTARTS: usize = 10;

/// Cap on Lloyd iterations per restart.
pub const MAX_ITERATIONS: usize = 300;

/// k-means clustering of the points `u*(X_i)` (the paper's STEP 2, Sec. 5, with the
/// k-means++ seeding of Arthur & Vassilvitskii 2007): minimises the inertia
/// `sum_i || u*(X_i) - c_{label(i)} ||^2` by Lloyd iterations (assign every point to its
/// nearest centroid, move every centroid to the mean of its points) until no label changes
/// or [`MAX_ITERATIONS`].
///
/// Input: `channels` = d channels, each a `Vec` of the n vertex values. `k` clusters,
/// `restarts` independent runs (use [`DEFAULT_RESTARTS`]), the lowest inertia kept (ties:
/// the earliest run). Seeding is greedy k-means++ (each new centre the best of
/// `2 + floor(ln k)` D^2-sampled candidates, as scikit-learn). Restart `r` draws from
/// `ChaCha8Rng::seed_from_u64(seed)` on stream `r`, so the result is the same bit for bit
/// for the same input and seed, whatever the number of threads (restarts run in parallel).
/// A cluster that empties during the iterations is re-seeded at the point farthest from
/// its centroid.
///
/// Output: labels (length n, values `0..k`, renumbered by first occurrence: vertex 0 has
/// label 0, the next new label is 1, ...), centroids (`k` rows of length d, in label
/// order) and the inertia (squared channel units).
///
/// # Errors
/// As [`Points::from_channels`]; [`Error::Parameter`] for `k = 0` or `restarts = 0`;
/// [`Error::TooManyClusters`] when `k` exceeds the number of distinct points (no
/// clustering with k non-empty clusters of distinct centres exists).
pub fn kmeans(
    channels: &[Vec<f64>],
    k: usize,
    restarts: usize,
    seed: u64,
) -> Result<Clustering, Error> {
    let pts = Points::from_channels(channels)?;
    if k == 0 {
        return Err(Error::Parameter("k must be at least 1".into()));
    }
    if restarts == 0 {
        return Err(Error::Parameter("restarts must be at least 1".into()));
    }
    let distinct = pts.distinct_count();
    if k > distinct {
        return Err(Error::TooManyClusters { k, distinct });
    }
    let mut runs: Vec<Run> = (0..restarts)
        .into_par_iter()
        .map(|r| {
            let mut rng = ChaCha8Rng::seed_from_u64(seed);
            rng.set_stream(r as u64);
            let init = kmeans_plus_plus(&pts, k, &mut rng);
            lloyd(&pts, k, init)
        })
        .collect();
    let mut best = 0;
    for (r, run) in runs.iter().enumerate() {
        if run.inertia < runs[best].inertia {
            best = r;
        }
    }
    let run = runs.swap_remove(best);
    Ok(renumber(run, pts.d))
}

/// One Lloyd run's result.
struct Run {
    labels: Vec<u32>,
    centroids: Vec<f64>,
    inertia: f64,
}

/// Greedy k-means++ seeding; returns `k x d` row-major centres.
fn kmeans_plus_plus(pts: &Points, k: usize, rng: &mut ChaCha8Rng) -> Vec<f64> {
    let (n, d) = (pts.n, pts.d);
    let mut centres = Vec::with_capacity(k * d);
    let first = rng.gen_range(0..n);
    centres.extend_from_slice(pts.row(first));
    let mut closest: Vec<f64> = (0..n).map(|i| dist2(pts.row(i), pts.row(first))).collect();
    let trials = 2 + (k as f64).ln().floor() as usize;
    let mut cum = vec![0.0; n];
    let mut cand_d = vec![0.0; n];
    let mut best_d = vec![0.0; n];
    for _ in 1..k {
        let mut acc = 0.0;
        for (c, &x) in cum.iter_mut().zip(&closest) {
            acc += x;
            *c = acc;
        }
        let mut best: Option<(usize, f64)> = None;
        for _ in 0..trials {
            let cand = if acc > 0.0 {
                let r = rng.gen::<f64>() * acc;
                cum.partition_point(|&c| c <= r).min(n - 1)
            } else {
                // every point coincides with a centre (cannot happen when k <= distinct
                // points); fall back to the farthest point
                (0..n)
                    .max_by(|&a, &b| closest[a].total_cmp(&closest[b]))
                    .unwrap_or(0)
            };
            let p = pts.row(cand);
            let mut s = 0.0;
            for (i, cd) in cand_d.iter_mut().enumerate() {
                *cd = closest[i].min(dist2(pts.row(i), p));
                s += *cd;
            }
            if best.is_none_or(|(_, bs)| s < bs) {
                best = Some((cand, s));
                std::mem::swap(&mut best_d, &mut cand_d);
            }
        }
        if let Some((c, _)) = best {
            centres.extend_from_slice(pts.row(c));
            std::mem::swap(&mut closest, &mut best_d);
        }
    }
    centres
}

/// Lloyd iterations from `centroids` (`k x d`).
fn lloyd(pts: &Points, k: usize, mut centroids: Vec<f64>) -> Run {
    let (n, d) = (pts.n, pts.d);
    let mut labels = vec![u32::MAX; n];
    let mut dists = vec![0.0; n];
    let mut converged = false;
    for _ in 0..MAX_ITERATIONS {
        let mut changed = false;
        for i in 0..n {
            let (j, e) = nearest(pts.row(i), &centroids, d);
            dists[i] = e;
            if labels[i] != j as u32 {
                labels[i] = j as u32;
                changed = true;
            }
        }
        if !changed {
            converged = true;
            break;
        }
        // update step
        let mut sums = vec![0.0; k * d];
        let mut counts = vec![0usize; k];
        for (i, &l) in labels.iter().enumerate() {
            let j = l as usize;
            counts[j] += 1;
            for (s, x) in sums[j * d..(j + 1) * d].iter_mut().zip(pts.row(i)) {
                *s += x;
            }
        }
        for j in 0..k {
            if counts[j] > 0 {
                for c in 0..d {
                    centroids[j * d + c] = sums[j * d + c] / counts[j] as f64;
                }
            } else {
                // re-seed an empty cluster at the point farthest from its centroid
                let far = (0..n)
                    .max_by(|&a, &b| dists[a].total_cmp(&dists[b]))
                    .unwrap_or(0);
                centroids[j * d..(j + 1) * d].copy_from_slice(pts.row(far));
                dists[far] = 0.0;
            }
        }
    }
    // at the iteration cap, re-assign so the labels are nearest to the final centroids
    if !converged {
        for i in 0..n {
            let (j, e) = nearest(pts.row(i), &centroids, d);
            labels[i] = j as u32;
            dists[i] = e;
        }
    }
    let inertia = dists.iter().sum();
    Run {
        labels,
        centroids,
        inertia,
    }
}

/// Renumbers labels by first occurrence and permutes the centroids to match.
fn renumber(run: Run, d: usize) -> Clustering {
    let k = run.centroids.len() / d;
    let mut map = vec![u32::MAX; k];
    let mut next = 0u32;
    let labels: Vec<u32> = run
        .labels
        .iter()
        .map(|&l| {
            let m = &mut map[l as usize];
            if *m == u32::MAX {
                *m = next;
                next += 1;
            }
            *m
        })
        .collect();
    // clusters left empty by the final assignment (possible only at the iteration cap)
    // take the remaining numbers in their old order
    for m in map.iter_mut().filter(|m| **m == u32::MAX) {
        *m = next;
        next += 1;
    }
    let mut centroids = vec![Vec::new(); k];
    for (old, &new) in map.iter().enumerate() {
        centroids[new as usize] = run.centroids[old * d..(old + 1) * d].to_vec();
    }
    Clustering {
        labels,
        centroids,
        inertia: run.inertia,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};

    /// `k` well-separated blobs in 3-D (centres 10 apart, noise < 0.5), points interleaved.
    fn blobs(k: usize, per: usize, seed: u64) -> (Vec<Vec<f64>>, Vec<usize>) {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let mut ch = vec![Vec::new(); 3];
        let mut truth = Vec::new();
        for i in 0..k * per {
            let b = i % k;
            truth.push(b);
            for (c, col) in ch.iter_mut().enumerate() {
                let centre = if c == b % 3 {
                    10.0 * (1 + b / 3) as f64
                } else {
                    0.0
                };
                col.push(centre + rng.gen_range(-0.5..0.5));
            }
        }
        (ch, truth)
    }

    #[test]
    fn recovers_separated_blobs() {
        let (ch, truth) = blobs(6, 50, 3);
        let c = kmeans(&ch, 6, DEFAULT_RESTARTS, 42).unwrap();
        // same partition as the truth: a bijection between labels and blobs
        let mut map = vec![u32::MAX; 6];
        for (i, &t) in truth.iter().enumerate() {
            if map[t] == u32::MAX {
                map[t] = c.labels[i];
            }
            assert_eq!(map[t], c.labels[i], "point {i}");
        }
        let mut m = map.clone();
        m.sort_unstable();
        assert_eq!(m, vec![0, 1, 2, 3, 4, 5]);
        // renumbered by first occurrence; points are interleaved so labels 0..5 come first
        assert_eq!(&c.labels[..6], &[0, 1, 2, 3, 4, 5]);
        // centroids are the cluster means and the inertia their residual
        let mut inertia = 0.0;
        for j in 0..6 {
            let members: Vec<usize> = (0..truth.len())
                .filter(|&i| c.labels[i] == j as u32)
                .collect();
            for (col, &cen) in ch.iter().zip(&c.centroids[j]) {
                let mean = members.iter().map(|&i| col[i]).sum::<f64>() / members.len() as f64;
                assert!((mean - cen).abs() < 1e-12);
            }
            inertia += members
                .iter()
                .map(|&i| {
                    (0..3)
                        .map(|d| (ch[d][i] - c.centroids[j][d]).powi(2))
                        .sum::<f64>()
                })
                .sum::<f64>();
        }
        assert!((inertia - c.inertia).abs() < 1e-9 * inertia);
    }

    #[test]
    fn deterministic_and_restarts_keep_lowest_inertia() {
        let mut rng = ChaCha8Rng::seed_from_u64(9);
        let ch: Vec<Vec<f64>> = (0..2)
            .map(|_| (0..400).map(|_| rng.gen_range(0.0..1.0)).collect())
            .collect();
        let a = kmeans(&ch, 7, 10, 5).unwrap();
        let b = kmeans(&ch, 7, 10, 5).unwrap();
        assert_eq!(a, b);
        assert_eq!(a.inertia.to_bits(), b.inertia.to_bits());
        // the 10-restart result is the best of its 10 single runs (restart r is stream r)
        let pts = Points::from_channels(&ch).unwrap();
        let singles: Vec<f64> = (0..10)
            .map(|r| {
                let mut rng = ChaCha8Rng::seed_from_u64(5);
                rng.set_stream(r);
                lloyd(&pts, 7, kmeans_plus_plus(&pts, 7, &mut rng)).inertia
            })
            .collect();
        let best = singles.iter().copied().fold(f64::INFINITY, f64::min);
        assert_eq!(a.inertia, best);
        assert_eq!(kmeans(&ch, 7, 1, 5).unwrap().inertia, singles[0]);
        assert!(
            singles.iter().any(|&s| s > best),
            "restarts should differ on uniform data"
        );
    }

    #[test]
    fn errors_for_bad_parameters_and_too_few_points() {
        let ch = vec![vec![0.0, 0.0, 1.0, 1.0]];
        assert_eq!(
            kmeans(&ch, 3, 10, 0).unwrap_err(),
            Error::TooManyClusters { k: 3, distinct: 2 }
        );
        assert!(matches!(kmeans(&ch, 0, 10, 0), Err(Error::Parameter(_))));
        assert!(matches!(kmeans(&ch, 1, 0, 0), Err(Error::Parameter(_))));
        // k equal to the number of distinct points: each cluster one distinct value
        let c = kmeans(&ch, 2, 3, 0).unwrap();
        assert_eq!(c.labels, vec![0, 0, 1, 1]);
        assert_eq!(c.inertia, 0.0);
        assert!(matches!(
            kmeans(&[vec![f64::NAN]], 1, 1, 0),
            Err(Error::NonFinite { .. })
        ));
    }
}
