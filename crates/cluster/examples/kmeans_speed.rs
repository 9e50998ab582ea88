//! Times `cluster::kmeans` against the plain Lloyd it replaced (`src/kmeans/reference.rs`,
//! included by path) on synthetic data shaped like the benchmark's channels: d = 8, a
//! mixture of parts, each a smooth curve through channel space plus Gaussian noise, k = 7
//! and 15, 4 restarts. Checks that both give the same bits and prints old / new.
//!
//! `cargo run -p cluster --release --example kmeans_speed [n ...]` (default n = 10k,
//! 100k, 1M). Sizes up to 100k are timed as the best of 3 runs, larger ones once.

use cluster::points::{dist2, nearest, Points};
use cluster::Clustering;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::time::Instant;

#[allow(dead_code)]
#[path = "../src/kmeans/reference.rs"]
mod reference;

/// n points in d channels: 12 parts of consecutive points (as a mesh's segments), each a
/// centre plus a smooth curve in its own parameter plus noise of its own spread.
fn data(n: usize, d: usize, seed: u64) -> Vec<Vec<f64>> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let parts = 12;
    let centres: Vec<Vec<f64>> = (0..parts)
        .map(|_| (0..d).map(|_| rng.gen_range(-1.0..1.0)).collect())
        .collect();
    let freq: Vec<f64> = (0..d).map(|_| rng.gen_range(1.0..6.0)).collect();
    let phase: Vec<f64> = (0..d).map(|_| rng.gen_range(0.0..6.3)).collect();
    let spread: Vec<f64> = (0..parts).map(|_| rng.gen_range(0.03..0.25)).collect();
    let mut ch = vec![Vec::with_capacity(n); d];
    for i in 0..n {
        let p = i * parts / n;
        let t = (i * parts) as f64 / n as f64 - p as f64;
        for (c, col) in ch.iter_mut().enumerate() {
            let (u, v): (f64, f64) = (rng.gen_range(1e-12..1.0), rng.gen());
            let g = (-2.0 * u.ln()).sqrt() * (std::f64::consts::TAU * v).cos();
            col.push(centres[p][c] + 0.4 * (freq[c] * t + phase[c]).sin() + spread[p] * g);
        }
    }
    ch
}

fn bits(c: &Clustering) -> (Vec<u32>, Vec<u64>, u64) {
    let cents = c.centroids.iter().flatten().map(|x| x.to_bits()).collect();
    (c.labels.clone(), cents, c.inertia.to_bits())
}

fn main() {
    let sizes: Vec<usize> = std::env::args()
        .skip(1)
        .map(|a| a.parse().expect("sizes are integers"))
        .collect();
    let sizes = if sizes.is_empty() {
        vec![10_000, 100_000, 1_000_000]
    } else {
        sizes
    };
    let (d, restarts, seed) = (8, 4, 1);
    println!(
        "d = {d}, restarts = {restarts}, {} threads",
        rayon::current_num_threads()
    );
    println!(
        "{:>9} {:>3} {:>10} {:>10} {:>7}",
        "n", "k", "old s", "new s", "old/new"
    );
    for &n in &sizes {
        let ch = data(n, d, 7);
        let pts = Points::from_channels(&ch).expect("finite data");
        let reps = if n <= 100_000 { 3 } else { 1 };
        for k in [7, 15] {
            let (mut old_t, mut new_t) = (f64::INFINITY, f64::INFINITY);
            let (mut old, mut new) = (None, None);
            for _ in 0..reps {
                let t = Instant::now();
                // the old entry point also transposed and counted distinct points
                let p = Points::from_channels(&ch).expect("finite data");
                assert!(p.distinct_count() >= k);
                old = Some(reference::kmeans(&pts, k, restarts, seed));
                old_t = old_t.min(t.elapsed().as_secs_f64());
                let t = Instant::now();
                new = Some(cluster::kmeans(&ch, k, restarts, seed).expect("valid input"));
                new_t = new_t.min(t.elapsed().as_secs_f64());
            }
            let (old, new) = (old.expect("ran"), new.expect("ran"));
            assert!(bits(&old) == bits(&new), "n {n} k {k}: results differ");
            println!(
                "{n:>9} {k:>3} {old_t:>10.3} {new_t:>10.3} {:>7.1}",
                old_t / new_t
            );
        }
    }
}
