//! The plain k-means (Lloyd) that [`crate::kmeans()`] replaced, kept verbatim as the
//! reference its results are compared against bit for bit (tests and the
//! `kmeans_speed` example, which includes this file by path). It names what it uses
//! through `super::` so that it compiles both inside the crate and in the example.

use super::{dist2, nearest, ChaCha8Rng, Clustering, Points};
use rand::{Rng, SeedableRng};
use rayon::prelude::*;

/// Cap on Lloyd iterations per restart (as [`crate::kmeans::MAX_ITERATIONS`]).
const MAX_ITERATIONS: usize = 300;

/// The old `kmeans` after its checks (`1 <= k <= distinct points`, `restarts >= 1`).
pub fn kmeans(pts: &Points, k: usize, restarts: usize, seed: u64) -> Clustering {
    let mut runs: Vec<Run> = (0..restarts)
        .into_par_iter()
        .map(|r| {
            let mut rng = ChaCha8Rng::seed_from_u64(seed);
            rng.set_stream(r as u64);
            let init = kmeans_plus_plus(pts, k, &mut rng);
            lloyd(pts, k, init)
        })
        .collect();
    let mut best = 0;
    for (r, run) in runs.iter().enumerate() {
        if run.inertia < runs[best].inertia {
            best = r;
        }
    }
    let run = runs.swap_remove(best);
    renumber(run, pts.d)
}

/// One Lloyd run's result.
pub struct Run {
    pub labels: Vec<u32>,
    pub centroids: Vec<f64>,
    pub inertia: f64,
}

/// Greedy k-means++ seeding; returns `k x d` row-major centres.
pub fn kmeans_plus_plus(pts: &Points, k: usize, rng: &mut ChaCha8Rng) -> Vec<f64> {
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
pub fn lloyd(pts: &Points, k: usize, mut centroids: Vec<f64>) -> Run {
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
                let far = (0..n)
                    .max_by(|&a, &b| dists[a].total_cmp(&dists[b]))
                    .unwrap_or(0);
                centroids[j * d..(j + 1) * d].copy_from_slice(pts.row(far));
                dists[far] = 0.0;
            }
        }
    }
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
pub fn renumber(run: Run, d: usize) -> Clustering {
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
