//! On one channel, k-means (a local optimum) can never beat the exact DP optimum, and with
//! k-means++ and 10 restarts it should come close to it.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

#[test]
fn kmeans_inertia_is_at_least_the_1d_optimum_and_close_to_it() {
    let mut rng = ChaCha8Rng::seed_from_u64(17);
    // 28k values from 8 overlapping clusters of different widths and sizes
    let centres = [0.0, 1.0, 1.7, 3.0, 3.4, 5.0, 7.5, 8.0];
    let x: Vec<f64> = (0..28_000)
        .map(|i| {
            let c = (i * i + 3 * i) % 8;
            centres[c] + (c as f64 + 1.0) * 0.05 * (rng.gen::<f64>() + rng.gen::<f64>() - 1.0)
        })
        .collect();
    for k in [2usize, 5, 8, 12] {
        let opt = cluster::optimal_1d(&x, k).unwrap();
        let km =
            cluster::kmeans(std::slice::from_ref(&x), k, cluster::DEFAULT_RESTARTS, 3).unwrap();
        let ratio = km.inertia / opt.inertia;
        println!("k = {k}: kmeans / optimal inertia = {ratio:.6}");
        assert!(ratio >= 1.0 - 1e-12, "k-means below the optimum: {ratio}");
        assert!(ratio < 1.05, "k-means far from the optimum: {ratio}");
    }
}
