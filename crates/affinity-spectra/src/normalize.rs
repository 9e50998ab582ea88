//! Scale-free mean curvature for the Gaussian affinity weights.
//!
//! The paper's weight `exp(-|H_i - H_j|^2 / (2 sigma^2))` with `sigma in (0, 1]` only
//! makes sense for curvature of order 1, but `H` has units 1/length. Dividing by the 95th
//! percentile `q` of `|H|` fixes the units, yet on the Princeton benchmark a few vertices
//! still reach `|H| / q ~ 100`; their edges get weight ~0 and the lowest eigenvectors
//! become single-vertex modes. So the scaled curvature is also clipped:
//!
//! `h_i = clamp(H_i / q, -1, 1)`, `q = 95th percentile of |H|` (nearest rank),
//!
//! which saturates the ~5% most curved vertices at +-1 and keeps every difference
//! `|h_i - h_j| <= 2`, i.e. every Gaussian factor `>= exp(-2 / sigma^2)`.

/// Normalises per-vertex mean curvature to `[-1, 1]`: `clamp(H_i / q, -1, 1)` with `q`
/// the 95th percentile (nearest rank) of `|H|`; when `q == 0` the maximum `|H|` is used,
/// and when that is 0 too the result is all zeros. Non-finite entries are treated as 0.
///
/// Input: curvature in any units (length = #vertices). Output: dimensionless, same
/// length, each entry in `[-1, 1]`. Never fails; empty input gives an empty output.
/// O(n log n).
pub fn normalize_curvature(h: &[f64]) -> Vec<f64> {
    let clean: Vec<f64> = h
        .iter()
        .map(|&x| if x.is_finite() { x } else { 0.0 })
        .collect();
    let mut mags: Vec<f64> = clean.iter().map(|x| x.abs()).collect();
    if mags.is_empty() {
        return Vec::new();
    }
    mags.sort_unstable_by(f64::total_cmp);
    let rank = ((0.95 * mags.len() as f64).ceil() as usize).clamp(1, mags.len()) - 1;
    let mut q = mags[rank];
    if q <= 0.0 {
        q = mags[mags.len() - 1];
    }
    if q <= 0.0 {
        return vec![0.0; clean.len()];
    }
    clean.iter().map(|x| (x / q).clamp(-1.0, 1.0)).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn percentile_scaling_and_clipping() {
        // 1..=100: the 95th percentile (nearest rank) is 95
        let h: Vec<f64> = (1..=100).map(|x| x as f64).collect();
        let n = normalize_curvature(&h);
        assert!((n[0] - 1.0 / 95.0).abs() < 1e-15);
        assert!((n[93] - 94.0 / 95.0).abs() < 1e-15);
        assert_eq!(n[94], 1.0);
        assert_eq!(n[99], 1.0);
        // sign kept, spikes clipped, scale invariant, NaN -> 0
        let mut h: Vec<f64> = (0..40).map(|i| (i as f64 - 20.0) / 10.0).collect();
        h.push(1000.0);
        h.push(f64::NAN);
        let a = normalize_curvature(&h);
        let b = normalize_curvature(&h.iter().map(|x| x * 1e-6).collect::<Vec<_>>());
        for (x, y) in a.iter().zip(&b) {
            assert!((x - y).abs() < 1e-12);
        }
        assert!(a.iter().all(|x| (-1.0..=1.0).contains(x)));
        assert_eq!(a[40], 1.0);
        assert_eq!(a[41], 0.0);
        // 42 values: nearest rank ceil(0.95 * 42) = 40 -> q = 1.9 (the 40th smallest |h|)
        assert!((a[21] - 0.1 / 1.9).abs() < 1e-15);
        assert_eq!(a[0], -1.0);
        assert!((a[2] + 1.8 / 1.9).abs() < 1e-15);
        // mostly zero curvature: fall back to the max
        let mut h = vec![0.0; 100];
        h[7] = -4.0;
        let n = normalize_curvature(&h);
        assert_eq!(n[7], -1.0);
        assert!(normalize_curvature(&[0.0, 0.0]).iter().all(|x| *x == 0.0));
        assert!(normalize_curvature(&[]).is_empty());
    }
}
