//! k-means and exact 1-D k-means at the size of the largest benchmark mesh
//! (n = 28,000 vertices, d = 5 channels, K = 8).

use criterion::{criterion_group, criterion_main, Criterion};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// Eight Gaussian-ish blobs in 5 dimensions plus uniform noise, deterministic.
fn data(n: usize, d: usize) -> Vec<Vec<f64>> {
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    let centres: Vec<Vec<f64>> = (0..8)
        .map(|_| (0..d).map(|_| rng.gen_range(-1.0..1.0)).collect())
        .collect();
    let mut ch = vec![Vec::with_capacity(n); d];
    for i in 0..n {
        let c = &centres[i % 8];
        for (k, col) in ch.iter_mut().enumerate() {
            let noise: f64 = (0..4).map(|_| rng.gen_range(-0.15..0.15)).sum();
            col.push(c[k] + noise);
        }
    }
    ch
}

fn bench(c: &mut Criterion) {
    let ch = data(28_000, 5);
    let mut g = c.benchmark_group("cluster_n28k");
    g.sample_size(10);
    g.bench_function("kmeans_d5_k8_restarts10", |b| {
        b.iter(|| cluster::kmeans(&ch, 8, 10, 1).map(|c| c.inertia))
    });
    g.bench_function("kmeans_d5_k8_restarts1", |b| {
        b.iter(|| cluster::kmeans(&ch, 8, 1, 1).map(|c| c.inertia))
    });
    g.bench_function("optimal_1d_k8", |b| {
        b.iter(|| cluster::optimal_1d(&ch[0], 8).map(|c| c.inertia))
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
