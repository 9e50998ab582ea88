//! k-means (Lloyd) with k-means++ seeding and seeded restarts.
//!
//! The result is that of plain Lloyd iterations (assign every point to its nearest
//! centroid, ties to the lowest index; move every centroid to the mean of its points),
//! computed faster without changing a bit of it:
//!
//! - the assignment step is Hamerly's bounded Lloyd (G. Hamerly, "Making k-means even
//!   faster", SIAM SDM 2010): per point an upper bound on the distance to its centroid and
//!   a lower bound on the distance to every other centroid, per centroid half the distance
//!   to its nearest other centroid; a point whose bounds prove its centroid *strictly*
//!   nearest keeps its label without a scan. The bounds are widened by a relative margin
//!   (`1e-12`, more for d > ~2000) plus `1e-150` so that rounding can never make one wrong,
//!   and a point is skipped only when its centroid is nearer than every other by that
//!   margin, so the computed squared distances order the same way: everything not proved
//!   goes to the full scan with Lloyd's tie rule. The bounds are not used (every point
//!   scanned) when a coordinate exceeds `1e150` in magnitude, where squared distances could
//!   overflow;
//! - the update step recomputes, in the same point order, only the sums of clusters whose
//!   membership changed (the others' means are the same bits as before);
//! - k-means++ skips the distance from a point to a candidate when the triangle inequality
//!   through the point's closest centre proves it no smaller than the point's current D^2
//!   (the minimum is then that D^2 either way);
//! - distances use a loop over the d coordinates specialised for d = 1..16, summing in
//!   the same order as [`crate::points::dist2`].
//!
//! `kmeans/reference.rs` keeps the plain implementation; the tests compare against it bit
//! for bit and `examples/kmeans_speed.rs` times both.

use crate::points::{dist2, Points};
use crate::{Clustering, Error};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;

#[cfg(test)]
use crate::points::nearest;
#[cfg(test)]
mod reference;

/// Calls `f::<D>(args)` with the const `D` equal to `d` for d = 1..16, `D = 0` (the
/// dimension read at run time) otherwise.
macro_rules! by_dim {
    ($d:expr, $f:ident::<D>($($a:expr),*)) => {
        match $d {
            1 => $f::<1>($($a),*),
            2 => $f::<2>($($a),*),
            3 => $f::<3>($($a),*),
            4 => $f::<4>($($a),*),
            5 => $f::<5>($($a),*),
            6 => $f::<6>($($a),*),
            7 => $f::<7>($($a),*),
            8 => $f::<8>($($a),*),
            9 => $f::<9>($($a),*),
            10 => $f::<10>($($a),*),
            11 => $f::<11>($($a),*),
            12 => $f::<12>($($a),*),
            13 => $f::<13>($($a),*),
            14 => $f::<14>($($a),*),
            15 => $f::<15>($($a),*),
            16 => $f::<16>($($a),*),
            _ => $f::<0>($($a),*),
        }
    };
}

/// Default number of restarts of [`kmeans`].
pub const DEFAULT_RESTARTS: usize = 10;

/// Cap on Lloyd iterations per restart.
pub const MAX_ITERATIONS: usize = 300;

/// Largest coordinate magnitude for which the bounds and the k-means++ pruning are used:
/// below it no squared distance between points or means of points can overflow.
const BOUNDED_SCALE: f64 = 1e150;

/// Absolute widening of every bound (distance units), covering underflow of tiny squared
/// distances.
const ABS_MARGIN: f64 = 1e-150;

/// k-means clustering of the points `u*(X_i)` (the paper's STEP 2, Sec. 5, with the
/// k-means++ seeding of Arthur & Vassilvitskii 2007): minimises the inertia
/// `sum_i || u*(X_i) - c_{label(i)} ||^2` by Lloyd iterations (assign every point to its
/// nearest centroid, ties to the lowest index, move every centroid to the mean of its
/// points) until no label changes or [`MAX_ITERATIONS`]. The assignment step skips the
/// points whose Hamerly bounds prove their label unchanged (see the module
/// documentation); the result is the same bit for bit as plain Lloyd.
///
/// Input: `channels` = d channels, each a `Vec` of the n vertex values. `k` clusters,
/// `restarts` independent runs (use [`DEFAULT_RESTARTS`]), the lowest inertia kept (ties:
/// the earliest run). Seeding is greedy k-means++ (each new centre the best of
/// `2 + floor(ln k)` D^2-sampled candidates, as scikit-learn). Restart `r` draws from
/// `ChaCha8Rng::seed_from_u64(seed)` on stream `r`, so the result is the same bit for bit
/// for the same input and seed, whatever the number of threads (restarts run in parallel).
/// A cluster that empties during the iterations is re-seeded at the point farthest from
/// its centroid (the last such point on ties). From [`SAMPLE_FROM`] points on the restarts
/// run on a strided subsample and Lloyd's iterations then once on all points (see there).
///
/// Output: labels (length n, values `0..k`, renumbered by first occurrence: vertex 0 has
/// label 0, the next new label is 1, ...), centroids (`k` rows of length d, in label
/// order) and the inertia (squared channel units).
///
/// Cost: O(n d) memory per restart in flight; time about O(n k d) for the seeding and the
/// first iteration, then per iteration O(n) plus O(k d) per point whose bounds fail and
/// O(d) per point of a cluster whose membership changed.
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
    kmeans_sampled(channels, k, restarts, seed, SAMPLE_FROM)
}

/// From this many points on, [`kmeans`] runs its seeded restarts on an evenly strided
/// subsample of about [`SAMPLE_POINTS`] points and then Lloyd's iterations once on all
/// points from the best restart's centroids: the result is still a Lloyd fixed point of
/// the whole set (every label its nearest centroid, every centroid its points' mean), but
/// not the one the full restarts would pick. Lloyd needs more iterations as n grows
/// (measured on mesh 317 subdivided, 8 channels, K = 6: about 20 at 111k, 48 at 444k,
/// 95 at 1.77M points), so ten full restarts grew as n^1.5.
pub const SAMPLE_FROM: usize = 200_000;
/// Target size of the subsample of [`SAMPLE_FROM`].
pub const SAMPLE_POINTS: usize = 100_000;

/// [`kmeans`] with the subsampling threshold `sample_from`.
fn kmeans_sampled(
    channels: &[Vec<f64>],
    k: usize,
    restarts: usize,
    seed: u64,
    sample_from: usize,
) -> Result<Clustering, Error> {
    let pts = Points::from_channels(channels)?;
    if k == 0 {
        return Err(Error::Parameter("k must be at least 1".into()));
    }
    if restarts == 0 {
        return Err(Error::Parameter("restarts must be at least 1".into()));
    }
    // `has_distinct` counts classes of `==`, never more than `distinct_count`: the exact
    // (sorting) count is needed only when it finds fewer than k
    if !pts.has_distinct(k) {
        let distinct = pts.distinct_count();
        if k > distinct {
            return Err(Error::TooManyClusters { k, distinct });
        }
    }
    let bounded = bounds_usable(&pts);
    if pts.n >= sample_from {
        let stride = pts.n.div_ceil(SAMPLE_POINTS).max(2);
        let sub = Points {
            n: pts.n.div_ceil(stride),
            d: pts.d,
            data: pts
                .data
                .chunks_exact(pts.d)
                .step_by(stride)
                .flatten()
                .copied()
                .collect(),
        };
        // the subsample may hold fewer than k distinct points: then all points are used
        if sub.has_distinct(k) || k <= sub.distinct_count() {
            let start = best_restart(&sub, k, restarts, seed, bounded);
            let run = by_dim!(pts.d, iterate::<D>(&pts, k, start.centroids, bounded));
            return Ok(renumber(run, pts.d));
        }
    }
    let run = best_restart(&pts, k, restarts, seed, bounded);
    Ok(renumber(run, pts.d))
}

/// The lowest-inertia run of `restarts` seeded restarts on `pts` (ties: the earliest).
fn best_restart(pts: &Points, k: usize, restarts: usize, seed: u64, bounded: bool) -> Run {
    let mut runs: Vec<Run> = (0..restarts)
        .into_par_iter()
        .map(|r| {
            let mut rng = ChaCha8Rng::seed_from_u64(seed);
            rng.set_stream(r as u64);
            by_dim!(pts.d, run::<D>(pts, k, &mut rng, bounded))
        })
        .collect();
    let mut best = 0;
    for (r, run) in runs.iter().enumerate() {
        if run.inertia < runs[best].inertia {
            best = r;
        }
    }
    runs.swap_remove(best)
}

/// Whether the bounds may be used: every coordinate at most [`BOUNDED_SCALE`] in
/// magnitude (centroids are means of points or points, so they are too).
fn bounds_usable(pts: &Points) -> bool {
    pts.data.iter().all(|x| x.abs() <= BOUNDED_SCALE)
}

/// Relative widening of the bounds for dimension `d`: far above the relative error of a
/// computed distance, about `(d + 3) * EPSILON / 2`.
fn rel_margin(d: usize) -> f64 {
    (8.0 * (d as f64 + 4.0) * f64::EPSILON).max(1e-12)
}

/// One Lloyd run's result.
struct Run {
    labels: Vec<u32>,
    centroids: Vec<f64>,
    inertia: f64,
}

/// Point `i` of the row-major `data`: `D` coordinates, or `d` when `D = 0`.
#[inline(always)]
fn row<const D: usize>(data: &[f64], d: usize, i: usize) -> &[f64] {
    if D > 0 {
        &data[i * D..(i + 1) * D]
    } else {
        &data[i * d..(i + 1) * d]
    }
}

/// Squared distance, the same operations in the same order as [`dist2`] (differences
/// squared, summed from coordinate 0 up, starting from -0.0 as `Iterator::sum`), with
/// the length a constant when `D > 0`.
#[inline(always)]
fn dist<const D: usize>(a: &[f64], b: &[f64]) -> f64 {
    if D > 0 {
        let (a, b) = (&a[..D], &b[..D]);
        let mut s = -0.0;
        for c in 0..D {
            let t = a[c] - b[c];
            s += t * t;
        }
        s
    } else {
        dist2(a, b)
    }
}

/// Nearest of `centroids` (row-major) to `p` as [`crate::points::nearest`] (index and
/// squared distance, ties to the lowest index), and the smallest squared distance to any
/// other centroid (infinity for one centroid).
#[inline(always)]
fn nearest2<const D: usize>(p: &[f64], centroids: &[f64], d: usize) -> (usize, f64, f64) {
    let mut best = (0, f64::INFINITY);
    let mut second = f64::INFINITY;
    for (j, c) in centroids
        .chunks_exact(if D > 0 { D } else { d })
        .enumerate()
    {
        let e = dist::<D>(p, c);
        if e < best.1 {
            second = best.1;
            best = (j, e);
        } else if e < second {
            second = e;
        }
    }
    (best.0, best.1, second)
}

/// Seeding and Lloyd iterations of one restart.
fn run<const D: usize>(pts: &Points, k: usize, rng: &mut ChaCha8Rng, bounded: bool) -> Run {
    let init = seed_centres::<D>(pts, k, rng, bounded);
    iterate::<D>(pts, k, init, bounded)
}

/// Greedy k-means++ seeding; returns `k x d` row-major centres.
#[cfg(test)]
fn kmeans_plus_plus(pts: &Points, k: usize, rng: &mut ChaCha8Rng) -> Vec<f64> {
    by_dim!(pts.d, seed_centres::<D>(pts, k, rng, bounds_usable(pts)))
}

/// Lloyd iterations from `centroids` (`k x d`).
#[cfg(test)]
fn lloyd(pts: &Points, k: usize, centroids: Vec<f64>) -> Run {
    by_dim!(pts.d, iterate::<D>(pts, k, centroids, bounds_usable(pts)))
}

/// Greedy k-means++ seeding (`k x d` row-major centres), drawing from `rng` exactly as
/// the plain version. With `prune`, the distance from point i to a candidate p is skipped
/// when `|c - p|^2 >= 4 (1 + margin) D^2(i)` for the centre c closest to i: then
/// `|x_i - p| >= |c - p| - |x_i - c| >= |x_i - c|`, so `min(D^2(i), |x_i - p|^2)` is
/// `D^2(i)`.
fn seed_centres<const D: usize>(
    pts: &Points,
    k: usize,
    rng: &mut ChaCha8Rng,
    prune: bool,
) -> Vec<f64> {
    let (n, d, data) = (pts.n, pts.d, &pts.data[..]);
    let scale = 1.0 / (4.0 * (1.0 + 2.0 * rel_margin(d)));
    let tiny = ABS_MARGIN * ABS_MARGIN;
    let mut centres = Vec::with_capacity(k * d);
    let first = rng.gen_range(0..n);
    centres.extend_from_slice(row::<D>(data, d, first));
    let p0 = row::<D>(data, d, first);
    let mut closest: Vec<f64> = (0..n)
        .map(|i| dist::<D>(row::<D>(data, d, i), p0))
        .collect();
    // the centre each point's `closest` is the distance to
    let mut owner = vec![0u32; n];
    let trials = 2 + (k as f64).ln().floor() as usize;
    let mut cum = vec![0.0; n];
    let mut cand_d = vec![0.0; n];
    let mut best_d = vec![0.0; n];
    let mut cand_o = vec![0u32; n];
    let mut best_o = vec![0u32; n];
    // per existing centre: the largest D^2(i) for which the candidate's distance is skipped
    let mut limit = vec![-1.0; k];
    for m in 1..k {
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
            let p = row::<D>(data, d, cand);
            if prune {
                for (j, l) in limit[..m].iter_mut().enumerate() {
                    *l = (dist::<D>(row::<D>(&centres, d, j), p) - tiny) * scale;
                }
            }
            let mut s = 0.0;
            let rows = data.chunks_exact(if D > 0 { D } else { d });
            let prev = closest.iter().zip(&owner).zip(rows);
            for ((cd, co), ((&cl, &o), x)) in cand_d.iter_mut().zip(&mut cand_o).zip(prev) {
                let (v, w) = if cl <= limit[o as usize] {
                    (cl, o)
                } else {
                    let e = dist::<D>(x, p);
                    // `cl.min(e)` of the plain version: equal values are the same bits
                    if e < cl {
                        (e, m as u32)
                    } else {
                        (cl, o)
                    }
                };
                *cd = v;
                *co = w;
                s += v;
            }
            if best.is_none_or(|(_, bs)| s < bs) {
                best = Some((cand, s));
                std::mem::swap(&mut best_d, &mut cand_d);
                std::mem::swap(&mut best_o, &mut cand_o);
            }
        }
        if let Some((c, _)) = best {
            centres.extend_from_slice(row::<D>(data, d, c));
            std::mem::swap(&mut closest, &mut best_d);
            std::mem::swap(&mut owner, &mut best_o);
        }
    }
    centres
}

/// Lloyd iterations from `centroids` (`k x d`), Hamerly-bounded when `bounded`.
fn iterate<const D: usize>(pts: &Points, k: usize, mut centroids: Vec<f64>, bounded: bool) -> Run {
    let (n, d, data) = (pts.n, pts.d, &pts.data[..]);
    let rel = rel_margin(d);
    let up = |x: f64| x * (1.0 + rel) + ABS_MARGIN;
    let down = |x: f64| x * (1.0 - rel) - ABS_MARGIN;
    let mut labels = vec![0u32; n];
    // upper[i] >= |x_i - c_label|, lower[i] <= |x_i - c_j| for every other j
    let mut upper = vec![0.0; n];
    let mut lower = vec![0.0; n];
    let mut sums = vec![0.0; k * d];
    let mut counts = vec![0usize; k];
    // clusters whose membership changed in this iteration's assignment
    let mut dirty = vec![true; k];
    let mut old = centroids.clone();
    // per centroid: its movement in the last update (the largest other movement), half the
    // distance to the nearest other centroid
    let mut moved = vec![0.0; k];
    let mut other = vec![0.0; k];
    let mut half = vec![0.0f64; k];
    // the points to check in this iteration
    let mut check = vec![0u32; n];
    let (mut moved1, mut moved1_at, mut moved2) = (0.0, 0, 0.0);
    let mut dists: Vec<f64> = Vec::new();
    let mut converged = false;
    for iteration in 0..MAX_ITERATIONS {
        let mut changed = false;
        if iteration == 0 {
            // every label changes from "none" in the plain version
            for i in 0..n {
                let (j, e1, e2) = nearest2::<D>(row::<D>(data, d, i), &centroids, d);
                labels[i] = j as u32;
                upper[i] = up(e1.sqrt());
                lower[i] = down(e2.sqrt());
            }
            changed = true;
        } else {
            dirty.fill(false);
            // the points whose bounds, moved with the centroids, do not prove their label
            let mut count = 0;
            if bounded {
                for j in 0..k {
                    other[j] = if j == moved1_at { moved2 } else { moved1 };
                    // every other centroid is at least `max(half, lower)` away; a label is kept
                    // unscanned only when its centroid is nearer by the relative margin
                    half[j] *= 1.0 - rel;
                }
                let bounds = upper.iter_mut().zip(lower.iter_mut());
                for (i, ((u, l), &a)) in bounds.zip(&labels).enumerate() {
                    let a = a as usize;
                    *u = up(*u + moved[a]);
                    *l = down(*l - other[a]);
                    let m = half[a].max(*l * (1.0 - rel));
                    check[count] = i as u32;
                    count += usize::from(*u * (1.0 + rel) >= m);
                }
            } else {
                for (i, c) in check.iter_mut().enumerate() {
                    *c = i as u32;
                }
                count = n;
            }
            for &i in &check[..count] {
                let i = i as usize;
                let a = labels[i] as usize;
                let x = row::<D>(data, d, i);
                if bounded {
                    let m = half[a].max(lower[i] * (1.0 - rel));
                    let u = up(dist::<D>(x, row::<D>(&centroids, d, a)).sqrt());
                    upper[i] = u;
                    if u * (1.0 + rel) < m {
                        continue;
                    }
                }
                let (j, e1, e2) = nearest2::<D>(x, &centroids, d);
                upper[i] = up(e1.sqrt());
                lower[i] = down(e2.sqrt());
                if j != a {
                    labels[i] = j as u32;
                    dirty[a] = true;
                    dirty[j] = true;
                    changed = true;
                }
            }
        }
        if !changed {
            converged = true;
            break;
        }
        // update step: the sums of the changed clusters, in point order as the plain version
        old.copy_from_slice(&centroids);
        for j in (0..k).filter(|&j| dirty[j]) {
            counts[j] = 0;
            sums[j * d..(j + 1) * d].fill(0.0);
        }
        for (i, &l) in labels.iter().enumerate() {
            let j = l as usize;
            if dirty[j] {
                counts[j] += 1;
                let s = &mut sums[j * d..(j + 1) * d];
                for (s, x) in s.iter_mut().zip(row::<D>(data, d, i)) {
                    *s += x;
                }
            }
        }
        let mut have_dists = false;
        for j in 0..k {
            if counts[j] > 0 {
                // an unchanged cluster's mean is the same bits as after the last update
                if dirty[j] {
                    for c in 0..d {
                        centroids[j * d + c] = sums[j * d + c] / counts[j] as f64;
                    }
                }
            } else {
                // re-seed an empty cluster at the point farthest from its centroid, with the
                // distances of this iteration's assignment, as the plain version
                if !have_dists {
                    dists.clear();
                    dists.extend((0..n).map(|i| {
                        dist::<D>(row::<D>(data, d, i), row::<D>(&old, d, labels[i] as usize))
                    }));
                    have_dists = true;
                }
                let far = (0..n)
                    .max_by(|&a, &b| dists[a].total_cmp(&dists[b]))
                    .unwrap_or(0);
                centroids[j * d..(j + 1) * d].copy_from_slice(row::<D>(data, d, far));
                dists[far] = 0.0;
            }
        }
        if bounded {
            (moved1, moved1_at, moved2) = (0.0, 0, 0.0);
            for (j, mv) in moved.iter_mut().enumerate() {
                let e = dist::<D>(row::<D>(&old, d, j), row::<D>(&centroids, d, j));
                *mv = up(e.sqrt());
                if *mv > moved1 {
                    (moved2, moved1, moved1_at) = (moved1, *mv, j);
                } else if *mv > moved2 {
                    moved2 = *mv;
                }
            }
            half.fill(f64::INFINITY);
            for j in 0..k {
                for jj in j + 1..k {
                    let e = dist::<D>(row::<D>(&centroids, d, j), row::<D>(&centroids, d, jj));
                    let h = down(0.5 * e.sqrt());
                    half[j] = half[j].min(h);
                    half[jj] = half[jj].min(h);
                }
            }
        }
    }
    // at the iteration cap, re-assign so the labels are nearest to the final centroids
    if !converged {
        for (i, l) in labels.iter_mut().enumerate() {
            *l = nearest2::<D>(row::<D>(data, d, i), &centroids, d).0 as u32;
        }
    }
    let inertia = (0..n)
        .map(|i| {
            dist::<D>(
                row::<D>(data, d, i),
                row::<D>(&centroids, d, labels[i] as usize),
            )
        })
        .sum();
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

    /// Asserts two clusterings equal bit for bit (labels, centroid coordinates, inertia).
    fn assert_bits(a: &Clustering, b: &Clustering, what: &str) {
        assert_eq!(a.labels, b.labels, "labels: {what}");
        assert_eq!(a.centroids.len(), b.centroids.len(), "k: {what}");
        for (j, (x, y)) in a.centroids.iter().zip(&b.centroids).enumerate() {
            let xb: Vec<u64> = x.iter().map(|v| v.to_bits()).collect();
            let yb: Vec<u64> = y.iter().map(|v| v.to_bits()).collect();
            assert_eq!(xb, yb, "centroid {j}: {what}");
        }
        assert_eq!(a.inertia.to_bits(), b.inertia.to_bits(), "inertia: {what}");
    }

    /// Channel data of one of several shapes: 0 uniform, 1 a Gaussian mixture, 2 an
    /// integer grid (many duplicates and exactly tied distances), 3 copies of a few
    /// points, 4 a mixture along a smooth curve plus noise.
    fn data(shape: u32, n: usize, d: usize, rng: &mut ChaCha8Rng) -> Vec<Vec<f64>> {
        let gauss = |rng: &mut ChaCha8Rng| {
            let (u, v): (f64, f64) = (rng.gen_range(1e-12..1.0), rng.gen());
            (-2.0 * u.ln()).sqrt() * (std::f64::consts::TAU * v).cos()
        };
        let mut rows: Vec<Vec<f64>> = Vec::with_capacity(n);
        let blobs: Vec<Vec<f64>> = (0..rng.gen_range(2..12))
            .map(|_| (0..d).map(|_| rng.gen_range(-5.0..5.0)).collect())
            .collect();
        let few: Vec<Vec<f64>> = (0..rng.gen_range(1..40))
            .map(|_| (0..d).map(|_| rng.gen_range(-2..3) as f64).collect())
            .collect();
        let side = rng.gen_range(2..5);
        for i in 0..n {
            let r: Vec<f64> = match shape {
                0 => (0..d).map(|_| rng.gen_range(0.0..1.0)).collect(),
                1 => {
                    let b = &blobs[rng.gen_range(0..blobs.len())];
                    let s = rng.gen_range(0.05..1.0);
                    b.iter().map(|&c| c + s * gauss(rng)).collect()
                }
                2 => (0..d).map(|_| rng.gen_range(0..side) as f64).collect(),
                3 => few[rng.gen_range(0..few.len())].clone(),
                _ => {
                    let t = i as f64 / n as f64;
                    let b = &blobs[(t * blobs.len() as f64) as usize % blobs.len()];
                    (0..d)
                        .map(|c| b[c] + (t * (c + 1) as f64 * 3.0).sin() + 0.1 * gauss(rng))
                        .collect()
                }
            };
            rows.push(r);
        }
        (0..d)
            .map(|c| rows.iter().map(|r| r[c]).collect())
            .collect()
    }

    /// The new kmeans against the plain reference, bit for bit, on `cases` random inputs.
    fn compare_many(cases: usize, seed: u64, n_max: usize, d_max: usize, scale: f64) {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        for case in 0..cases {
            let shape = rng.gen_range(0..5);
            let n = rng.gen_range(1..n_max);
            let d = rng.gen_range(1..=d_max);
            let mut ch = data(shape, n, d, &mut rng);
            for x in ch.iter_mut().flatten() {
                *x *= scale;
            }
            let pts = Points::from_channels(&ch).unwrap();
            let distinct = pts.distinct_count();
            let k = rng.gen_range(1..=distinct.min(30));
            let restarts = rng.gen_range(1..5);
            let s = rng.gen();
            let what = format!("case {case}: shape {shape}, n {n}, d {d}, k {k}, scale {scale}");
            let new = kmeans(&ch, k, restarts, s).unwrap();
            let old = reference::kmeans(&pts, k, restarts, s);
            assert_bits(&new, &old, &what);
            // k-means++ alone, and Lloyd alone from the same start
            let mut r1 = ChaCha8Rng::seed_from_u64(s);
            let mut r2 = r1.clone();
            let init = kmeans_plus_plus(&pts, k, &mut r1);
            let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
            assert_eq!(
                bits(&init),
                bits(&reference::kmeans_plus_plus(&pts, k, &mut r2)),
                "seeding: {what}"
            );
            assert_eq!(r1.gen::<u64>(), r2.gen::<u64>(), "draws: {what}");
        }
    }

    #[test]
    fn same_bits_as_plain_lloyd_on_random_inputs() {
        compare_many(250, 1, 1500, 16, 1.0);
    }

    #[test]
    fn same_bits_as_plain_lloyd_on_larger_inputs() {
        compare_many(12, 2, 20_000, 10, 1.0);
    }

    #[test]
    fn same_bits_beyond_the_specialised_dimensions_and_at_extreme_scales() {
        // d > 16 (dimension at run time)
        compare_many(25, 3, 800, 24, 1.0);
        // tiny values (squared distances underflow) and huge ones (no bounds used)
        compare_many(40, 4, 800, 8, 1e-160);
        compare_many(40, 5, 800, 8, 1e-300);
        compare_many(40, 6, 800, 8, 1e200);
        compare_many(40, 7, 800, 8, 1e151);
    }

    #[test]
    fn same_bits_from_bad_starts_with_empty_clusters() {
        // Lloyd alone from starts with coincident, far-away and tied centroids, so clusters
        // empty and are re-seeded
        let mut rng = ChaCha8Rng::seed_from_u64(11);
        for case in 0..300 {
            let shape = rng.gen_range(0..5);
            let n = rng.gen_range(1..600);
            let d = rng.gen_range(1..=10);
            let ch = data(shape, n, d, &mut rng);
            let pts = Points::from_channels(&ch).unwrap();
            let k = rng.gen_range(1..=30);
            let mut init = Vec::with_capacity(k * d);
            for j in 0..k {
                match rng.gen_range(0..4) {
                    0 if j > 0 => {
                        let c = rng.gen_range(0..j);
                        init.extend_from_within(c * d..(c + 1) * d);
                    }
                    1 => init.extend((0..d).map(|_| rng.gen_range(-100.0..100.0))),
                    2 => init.extend((0..d).map(|_| rng.gen_range(-3..4) as f64 * 0.5)),
                    _ => init.extend_from_slice(pts.row(rng.gen_range(0..n))),
                }
            }
            let new = lloyd(&pts, k, init.clone());
            let old = reference::lloyd(&pts, k, init);
            let what = format!("case {case}: shape {shape}, n {n}, d {d}, k {k}");
            let a = renumber(new, d);
            let b = reference::renumber(old, d);
            assert_bits(&a, &b, &what);
        }
    }

    #[test]
    fn has_distinct_agrees_with_distinct_count() {
        let mut rng = ChaCha8Rng::seed_from_u64(12);
        for _ in 0..200 {
            let shape = rng.gen_range(2..4);
            let (n, d) = (rng.gen_range(1..300), rng.gen_range(1..4));
            let mut ch = data(shape, n, d, &mut rng);
            // signed zeros: the sorting count may split `==` classes, never merge them
            for x in ch.iter_mut().flatten() {
                if *x == 0.0 && rng.gen() {
                    *x = -0.0;
                }
            }
            let pts = Points::from_channels(&ch).unwrap();
            let count = pts.distinct_count();
            let classes = (1..=n + 1).take_while(|&k| pts.has_distinct(k)).count();
            assert!(classes <= count && classes >= 1);
            if !ch.iter().flatten().any(|x| *x == 0.0) {
                assert_eq!(classes, count);
            }
        }
    }

    /// The subsampled path (restarts on every s-th point, one Lloyd on all) ends at a
    /// Lloyd fixed point of the whole set: every label the nearest centroid (strictly or
    /// the lowest index on ties), every centroid the mean of its points; on separated
    /// blobs it is the full restarts' clustering.
    #[test]
    fn subsampled_restarts_end_at_a_lloyd_fixed_point_of_all_points() {
        let (ch, _) = blobs(5, 2000, 9);
        let full = kmeans_sampled(&ch, 5, 4, 1, usize::MAX).unwrap();
        let sampled = kmeans_sampled(&ch, 5, 4, 1, 1000).unwrap();
        assert_eq!(full.labels, sampled.labels);
        assert!((full.inertia - sampled.inertia).abs() <= 1e-9 * full.inertia);
        // overlapping data (uniform noise, 6 clusters): the fixed-point property
        let mut rng = ChaCha8Rng::seed_from_u64(4);
        let ch: Vec<Vec<f64>> = (0..2)
            .map(|_| (0..30_000).map(|_| rng.gen_range(0.0..1.0)).collect())
            .collect();
        let c = kmeans_sampled(&ch, 6, 3, 2, 1000).unwrap();
        let mut sums = [[0.0f64; 2]; 6];
        let mut counts = [0usize; 6];
        for (i, (&x0, &x1)) in ch[0].iter().zip(&ch[1]).enumerate() {
            let l = c.labels[i] as usize;
            let d2 = |j: usize| (x0 - c.centroids[j][0]).powi(2) + (x1 - c.centroids[j][1]).powi(2);
            let nearest = (0..6).min_by(|&a, &b| d2(a).total_cmp(&d2(b))).unwrap();
            assert!(
                d2(l) <= d2(nearest),
                "point {i}: label {l}, nearest {nearest}"
            );
            counts[l] += 1;
            sums[l][0] += x0;
            sums[l][1] += x1;
        }
        for (j, (s, &cnt)) in sums.iter().zip(&counts).enumerate() {
            assert!(cnt > 0);
            for (a, &sa) in s.iter().enumerate() {
                let mean = sa / cnt as f64;
                assert!((mean - c.centroids[j][a]).abs() <= 1e-12, "centroid {j}");
            }
        }
    }
}
