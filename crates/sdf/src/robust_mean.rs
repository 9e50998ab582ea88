//! Median/MAD-trimmed mean of ray lengths (CGAL 5.5.1
//! `SDF_calculation::remove_outliers_and_calculate_sdf_value`).
//!
//! With `m = median(d)` and `MAD = median(|d_i - m|)` (for an even count the median is the
//! mean of the two middle values), the result is the mean of the `d_i` with
//! `|d_i - m| <= k MAD`; one length is returned as is; if the kept lengths sum to 0 the
//! median is returned (CGAL's fallback). All rays weigh 1, as with CGAL's default sampler.

/// Trimmed mean of `lengths` (any unit; the result is in the same unit) with the outlier
/// threshold `k = outlier_mads` median absolute deviations (module docs).
///
/// `lengths` is sorted in place (scratch). Returns `None` for an empty slice. NaN lengths
/// sort last (`f64::total_cmp`) and make the result NaN only if they are kept; callers
/// pass finite lengths.
pub fn robust_mean(lengths: &mut [f64], outlier_mads: f64) -> Option<f64> {
    let n = lengths.len();
    match n {
        0 => return None,
        1 => return Some(lengths[0]),
        _ => {}
    }
    lengths.sort_unstable_by(f64::total_cmp);
    let half = n / 2;
    let median = if n % 2 == 1 {
        lengths[half]
    } else {
        0.5 * (lengths[half - 1] + lengths[half])
    };
    let mad = kth_pair_median(lengths, median, half, n.is_multiple_of(2));
    let limit = mad * outlier_mads;
    let (mut sum, mut count) = (0.0, 0usize);
    for &d in lengths.iter() {
        if (d - median).abs() <= limit {
            sum += d;
            count += 1;
        }
    }
    if sum == 0.0 || count == 0 {
        Some(median)
    } else {
        Some(sum / count as f64)
    }
}

/// Median of `|sorted[i] - m|` without allocating: the deviations left of `m` (walking
/// down) and right of `m` (walking up) are each non-decreasing, so merging them from `m`
/// outward visits the deviations in sorted order. Returns the `half`-th smallest deviation
/// (0-based), averaged with the `half - 1`-th when `even`.
fn kth_pair_median(sorted: &[f64], m: f64, half: usize, even: bool) -> f64 {
    let split = sorted.partition_point(|&d| d < m);
    let (mut l, mut r) = (split, split); // next left index is l - 1, next right is r
    let mut prev = 0.0;
    for k in 0..=half {
        let dl = if l > 0 { Some(m - sorted[l - 1]) } else { None };
        let dr = if r < sorted.len() {
            Some(sorted[r] - m)
        } else {
            None
        };
        let take_left = match (dl, dr) {
            (Some(a), Some(b)) => a < b,
            (Some(_), None) => true,
            _ => false,
        };
        let dev = if take_left {
            l -= 1;
            dl.unwrap_or(0.0)
        } else {
            r += 1;
            dr.unwrap_or(0.0)
        };
        if k == half {
            return if even { 0.5 * (prev + dev) } else { dev };
        }
        prev = dev;
    }
    prev
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Direct transcription of CGAL's procedure with explicit sorting.
    fn reference(d: &[f64], k: f64) -> f64 {
        let mut s = d.to_vec();
        s.sort_by(f64::total_cmp);
        let n = s.len();
        let med = |v: &[f64]| {
            if n % 2 == 1 {
                v[n / 2]
            } else {
                0.5 * (v[n / 2 - 1] + v[n / 2])
            }
        };
        let m = med(&s);
        let mut dev: Vec<f64> = s.iter().map(|x| (x - m).abs()).collect();
        dev.sort_by(f64::total_cmp);
        let mad = med(&dev);
        let kept: Vec<f64> = s
            .iter()
            .copied()
            .filter(|x| (x - m).abs() <= k * mad)
            .collect();
        let sum: f64 = kept.iter().sum();
        if sum == 0.0 {
            m
        } else {
            sum / kept.len() as f64
        }
    }

    #[test]
    fn matches_explicit_sort_reference() {
        use rand::{Rng, SeedableRng};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
        for n in 2..40 {
            for _ in 0..50 {
                let d: Vec<f64> = (0..n)
                    .map(|_| {
                        if rng.gen_bool(0.2) {
                            rng.gen_range(0.0..10.0)
                        } else {
                            rng.gen_range(1.0..1.2)
                        }
                    })
                    .collect();
                let mut w = d.clone();
                let got = robust_mean(&mut w, 1.5).unwrap_or(f64::NAN);
                assert!((got - reference(&d, 1.5)).abs() < 1e-12, "n={n} {d:?}");
            }
        }
    }

    #[test]
    fn drops_far_outlier_and_handles_small_inputs() {
        assert_eq!(robust_mean(&mut [], 1.5), None);
        assert_eq!(robust_mean(&mut [3.0], 1.5), Some(3.0));
        // median 2, MAD 0 -> only the three 2s are kept
        assert_eq!(
            robust_mean(&mut [2.0, 100.0, 2.0, 2.0, 1.0], 1.5),
            Some(2.0)
        );
        assert_eq!(robust_mean(&mut [0.0, 0.0, 0.0], 1.5), Some(0.0));
    }
}
