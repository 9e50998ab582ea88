//! Scale-free mean curvature for the Gaussian affinity weights.
//!
//! The paper's weight `exp(-|H_i - H_j|^2 / (2 sigma^2))` with `sigma in (0, 1]` only
//! makes sense for curvature of order 1, but `H` has units 1/length. Dividing by the 95th
//! percentile `q` of `|H|` fixes the units, yet on the Princeton benchmark a few vertices
//! still reach `|H| / q ~ 100`; their edges get weight ~0 and the lowest eigenvectors
//! become single-vertex modes. So the scaled curvature is also clipped:
//!
//! `h_i = clamp(H_i / q, -1, 1)`, `q = 95th percentile of |H|` (nearest rank, of the raw
//! curvature, before [`crate::despike()`]: see [`normalize_curvature_by`]),
//!
//! which saturates the ~5% most curved vertices at +-1 and keeps every difference
//! `|h_i - h_j| <= 2`, i.e. every Gaussian factor `>= exp(-2 / sigma^2)`.

/// The curvature scale `q` used by [`normalize_curvature`] and [`crate::despike()`]: the
/// 95th percentile (nearest rank) of the finite `|h|`; when that is 0 the maximum finite
/// `|h|`; 0 when every entry is 0 or non-finite, or `h` is empty.
///
/// Input: curvature in any units; output: the same units, `>= 0`. Never fails. O(n log n).
pub fn curvature_scale(h: &[f64]) -> f64 {
    let mut mags: Vec<f64> = h
        .iter()
        .filter(|x| x.is_finite())
        .map(|x| x.abs())
        .collect();
    if mags.is_empty() {
        return 0.0;
    }
    mags.sort_unstable_by(f64::total_cmp);
    let rank = ((0.95 * mags.len() as f64).ceil() as usize).clamp(1, mags.len()) - 1;
    if mags[rank] > 0.0 {
        mags[rank]
    } else {
        mags[mags.len() - 1]
    }
}

/// Normalises per-vertex mean curvature to `[-1, 1]`: `clamp(H_i / q, -1, 1)` with
/// `q = `[`curvature_scale`]`(h)`. See [`normalize_curvature_by`].
///
/// Input: curvature in any units (length = #vertices). Output: dimensionless, same
/// length, each entry in `[-1, 1]`. Never fails; empty input gives an empty output.
/// O(n log n).
pub fn normalize_curvature(h: &[f64]) -> Vec<f64> {
    normalize_curvature_by(h, curvature_scale(h))
}

/// `clamp(H_i / q, -1, 1)` for a given scale `q` (same units as `h`, normally
/// [`curvature_scale`] of the *raw* curvature); non-finite entries become 0, and a
/// scale `q <= 0` (or non-finite) gives all zeros.
///
/// [`crate::affinity_matrix`] takes `q` from the raw curvature and applies it to the
/// despiked curvature: the despike filter removes the isolated high values, and on
/// mostly flat (CAD-like) meshes the 95th percentile of the *despiked* curvature drops to
/// the noise level of the flat faces (mesh 329: from 23.5 to 0.014), which would stretch
/// that noise to `+-1` and cut the flat faces into single-vertex eigenvectors.
///
/// Input: any units, output dimensionless in `[-1, 1]`. Never fails. O(n).
pub fn normalize_curvature_by(h: &[f64], q: f64) -> Vec<f64> {
    if !(q > 0.0 && q.is_finite()) {
        return vec![0.0; h.len()];
    }
    h.iter()
        .map(|&x| {
            if x.is_finite() {
                (x / q).clamp(-1.0, 1.0)
            } else {
                0.0
            }
        })
        .collect()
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
