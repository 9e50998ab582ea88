//! Choosing K from the data: the penalised k-means cost.
//!
//! Given the best k-means cost `W(K)` (the inertia, sum over points of the squared distance
//! to their centroid) for K = 1, 2, ..., Kmax, with `W(1)` the total sum of squares about the
//! mean, the chosen K minimises
//!
//! ```text
//!     score(K) = W(K) / W(1) + lambda * K        (K = 2..=Kmax)
//! ```
//!
//! This is the DP-means objective of Kulis & Jordan ("Revisiting k-means: new algorithms via
//! Bayesian nonparametrics", ICML 2012: the small-variance limit of a Dirichlet-process
//! mixture gives `sum ||x - mu||^2 + lambda K`), with the penalty measured in units of the
//! total sum of squares so that it is scale-free: a part is worth adding when it explains at
//! least the fraction `lambda` of the data's variance. Because `W` is non-increasing in K
//! (for exact minimisers), the choice is the classical "elbow" made precise: the last K
//! whose marginal gain `(W(K-1) - W(K)) / W(1)` exceeded `lambda`, when the gains decrease.
//! Ties go to the smaller K.

use crate::error::Error;
use crate::points::Points;

/// The criterion's result.
#[derive(Clone, Debug, PartialEq)]
pub struct AutoK {
    /// The chosen K.
    pub k: usize,
    /// `W(K) / W(1)` for K = 1, 2, ... (index K - 1), as given.
    pub cost: Vec<f64>,
    /// `score(K)` for K = 1, 2, ... (index K - 1); `score(1)` is listed but never chosen.
    pub score: Vec<f64>,
}

/// The total sum of squares about the mean, `W(1) = sum_i ||x_i - mean||^2`: the k-means
/// cost of one cluster.
///
/// # Errors
/// As [`Points::from_channels`].
pub fn total_inertia(channels: &[Vec<f64>]) -> Result<f64, Error> {
    // the same checks as the clusterings (equal lengths, finite values)
    Points::from_channels(channels)?;
    let mut w = 0.0;
    for ch in channels {
        let n = ch.len().max(1) as f64;
        let mean = ch.iter().sum::<f64>() / n;
        w += ch.iter().map(|x| (x - mean) * (x - mean)).sum::<f64>();
    }
    Ok(w)
}

/// Picks K from the k-means costs `inertia[K - 1] = W(K)` for K = 1..=Kmax (at least
/// K = 1 and 2): the minimiser over K >= 2 of `W(K) / W(1) + lambda K` (see the module
/// documentation for the formula and its reference). Data without any spread
/// (`W(1) = 0`) gets K = 2.
///
/// # Errors
/// [`Error::Parameter`] for fewer than two costs, a cost that is negative or not finite,
/// or `lambda` not finite and non-negative.
pub fn choose_k(inertia: &[f64], lambda: f64) -> Result<AutoK, Error> {
    if inertia.len() < 2 {
        return Err(Error::Parameter(format!(
            "choosing K needs the costs of K = 1 and at least K = 2, got {}",
            inertia.len()
        )));
    }
    if let Some(w) = inertia.iter().find(|w| !(w.is_finite() && **w >= 0.0)) {
        return Err(Error::Parameter(format!(
            "k-means costs must be finite and >= 0, got {w}"
        )));
    }
    if !(lambda.is_finite() && lambda >= 0.0) {
        return Err(Error::Parameter(format!(
            "the K penalty must be finite and >= 0, got {lambda}"
        )));
    }
    let w1 = inertia[0];
    let cost: Vec<f64> = inertia
        .iter()
        .map(|w| if w1 > 0.0 { w / w1 } else { 0.0 })
        .collect();
    let score: Vec<f64> = cost
        .iter()
        .enumerate()
        .map(|(i, c)| c + lambda * (i + 1) as f64)
        .collect();
    let mut k = 2;
    for kk in 3..=score.len() {
        if score[kk - 1] < score[k - 1] {
            k = kk;
        }
    }
    Ok(AutoK { k, cost, score })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::kmeans;
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    /// `k` Gaussian blobs of `per` points each in `d` dimensions: centres on distinct
    /// corners of a cube of side 10 (pairwise at least 10 apart), standard deviation `sd`.
    fn blobs(k: usize, per: usize, d: usize, sd: f64, seed: u64) -> Vec<Vec<f64>> {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let mut ch = vec![Vec::new(); d];
        for c in 0..k {
            for _ in 0..per {
                for (j, chj) in ch.iter_mut().enumerate() {
                    let centre = if (c >> j) & 1 == 1 { 10.0 } else { 0.0 };
                    // Box-Muller
                    let (u1, u2): (f64, f64) = (rng.gen::<f64>().max(1e-300), rng.gen());
                    let g = (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos();
                    chj.push(centre + sd * g);
                }
            }
        }
        ch
    }

    fn pick(ch: &[Vec<f64>], kmax: usize, lambda: f64) -> AutoK {
        let mut w = vec![total_inertia(ch).unwrap()];
        for k in 2..=kmax {
            w.push(kmeans(ch, k, 4, 1).unwrap().inertia);
        }
        choose_k(&w, lambda).unwrap()
    }

    #[test]
    fn finds_the_number_of_well_separated_blobs() {
        // 2..8 blobs in 3 dimensions (corners of the cube), 2..4 in 2 dimensions, and
        // uneven sizes would not change it: every blob explains >= 1/(2k) of the variance
        for (k, d) in [
            (2, 3),
            (3, 3),
            (4, 3),
            (5, 3),
            (6, 3),
            (7, 3),
            (8, 3),
            (3, 2),
            (4, 2),
        ] {
            for seed in [1, 2] {
                let ch = blobs(k, 60, d, 0.8, seed);
                let a = pick(&ch, 12, 0.02);
                assert_eq!(
                    a.k, k,
                    "{k} blobs in {d}-D (seed {seed}): scores {:?}",
                    a.score
                );
            }
        }
    }

    #[test]
    fn the_penalty_trades_parts_for_cost() {
        // a cost curve with its elbow at 4: the gains are 0.5, 0.2, 0.2, 0.01, 0.01, ...
        let w = [1.0, 0.5, 0.3, 0.1, 0.09, 0.08, 0.07];
        assert_eq!(choose_k(&w, 0.05).unwrap().k, 4);
        // a dearer part: only the first, larger gains pay
        assert_eq!(choose_k(&w, 0.3).unwrap().k, 2);
        // parts for free: the largest K (ties to the smaller, so not past the curve's end)
        assert_eq!(choose_k(&w, 0.0).unwrap().k, 7);
        let a = choose_k(&w, 0.05).unwrap();
        assert_eq!(a.cost.len(), 7);
        assert!((a.score[3] - (0.1 + 0.2)).abs() < 1e-12);
        // flat data: K = 2
        assert_eq!(choose_k(&[0.0, 0.0, 0.0], 0.02).unwrap().k, 2);
    }

    #[test]
    fn bad_inputs_are_errors() {
        assert!(choose_k(&[1.0], 0.1).is_err());
        assert!(choose_k(&[1.0, f64::NAN], 0.1).is_err());
        assert!(choose_k(&[1.0, 0.5], -1.0).is_err());
    }
}
