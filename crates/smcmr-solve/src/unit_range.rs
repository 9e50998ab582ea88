//! Affine rescaling of a per-vertex channel to [-1, 1] (how spectral channels are fed to
//! the solver).

/// `y_l = 2 (x_l - min x) / (max x - min x) - 1`, so `min y = -1` and `max y = 1`.
/// A constant channel (or an empty one) maps to all zeros. Shape: returns `x.len()` values.
///
/// # Errors
/// [`crate::Error::Input`] if a value is not finite.
pub fn scale_to_unit_range(x: &[f64]) -> Result<Vec<f64>, crate::Error> {
    if let Some(l) = x.iter().position(|v| !v.is_finite()) {
        return Err(crate::Error::input(format!("value {l} is not finite")));
    }
    let lo = x.iter().copied().fold(f64::INFINITY, f64::min);
    let hi = x.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    let span = hi - lo;
    if !(span > 0.0 && span.is_finite()) {
        return Ok(vec![0.0; x.len()]);
    }
    Ok(x.iter()
        .map(|v| (2.0 * (v - lo) / span - 1.0).clamp(-1.0, 1.0))
        .collect())
}
