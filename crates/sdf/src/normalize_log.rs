//! Log normalisation of SDF values (Shapira, Shamir, Cohen-Or 2008, section 3.2):
//! `nsdf(x) = log((x - min) / (max - min) * alpha + 1) / log(alpha + 1)`, mapping
//! `[min, max]` onto `[0, 1]` while spreading the small (thin-part) values; the paper uses
//! `alpha = 4`.

/// `nsdf` of every entry of `raw` (any unit; output dimensionless in `[0, 1]`), with `min`
/// and `max` over the finite entries. Same length as `raw`.
///
/// Degenerate inputs never panic: non-finite entries map to 0; when all finite entries are
/// equal (or there is none) every output is 0; an `alpha` that is not finite and positive
/// gives the `alpha -> 0` limit, the linear normalisation `(x - min) / (max - min)`.
pub fn normalize_log(raw: &[f64], alpha: f64) -> Vec<f64> {
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for &x in raw.iter().filter(|x| x.is_finite()) {
        lo = lo.min(x);
        hi = hi.max(x);
    }
    let range = hi - lo;
    if !(range > 0.0 && range.is_finite()) {
        return vec![0.0; raw.len()];
    }
    let log_ok = alpha.is_finite() && alpha > 0.0;
    let denom = (alpha + 1.0).ln();
    raw.iter()
        .map(|&x| {
            if !x.is_finite() {
                return 0.0;
            }
            let s = ((x - lo) / range).clamp(0.0, 1.0);
            if log_ok {
                (s * alpha).ln_1p() / denom
            } else {
                s
            }
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn closed_form_values() {
        let v = normalize_log(&[2.0, 4.0, 3.0, f64::NAN], 4.0);
        assert_eq!(v[0], 0.0);
        assert!((v[1] - 1.0).abs() < 1e-15);
        assert!((v[2] - 3.0f64.ln() / 5.0f64.ln()).abs() < 1e-15);
        assert_eq!(v[3], 0.0);
        let lin = normalize_log(&[2.0, 4.0, 3.0], f64::NAN);
        assert_eq!(lin, vec![0.0, 1.0, 0.5]);
        assert_eq!(normalize_log(&[1.0, 1.0], 4.0), vec![0.0, 0.0]);
        assert!(normalize_log(&[], 4.0).is_empty());
    }
}
