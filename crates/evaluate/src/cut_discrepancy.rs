//! Cut Discrepancy between two segmentations.

/// Cut Discrepancy (Chen, Golovinskiy, Funkhouser 2009, Sec. 4.1, as segEval's
/// `EvaluateCutDiscrepancy`): with `C1`, `C2` the cut-vertex sets and `d(v, C)` the edge-graph
/// distance from `v` to the nearest vertex of `C`,
///
/// `CD = ( sum_{v in C1} d(v, C2) + sum_{v in C2} d(v, C1) ) / (|C1| + |C2|) / R`,
///
/// the pooled mean over both sets divided by the average radius `R`. Dimensionless.
///
/// Inputs (all of length #vertices): `cut1`, `cut2` the cut-vertex masks, `dist1`, `dist2`
/// the distances to `C1` and `C2` (mesh units); `radius` = R.
/// Returns NaN when either set is empty or `R <= 0`. When some distances are infinite
/// (cut vertices in a component without cuts of the other segmentation) only the finite
/// ones are averaged, and NaN if none is, as `psb_eval.py`.
pub fn cut_discrepancy(
    cut1: &[bool],
    cut2: &[bool],
    dist1: &[f64],
    dist2: &[f64],
    radius: f64,
) -> f64 {
    let m1 = cut1.iter().filter(|&&c| c).count();
    let m2 = cut2.iter().filter(|&&c| c).count();
    if m1 == 0 || m2 == 0 || radius.is_nan() || radius <= 0.0 {
        return f64::NAN;
    }
    let d12 = cut1.iter().zip(dist2).filter(|(&c, _)| c).map(|(_, &d)| d);
    let d21 = cut2.iter().zip(dist1).filter(|(&c, _)| c).map(|(_, &d)| d);
    let all: Vec<f64> = d12.chain(d21).collect();
    let total: f64 = all.iter().sum();
    if total.is_finite() {
        return total / (m1 + m2) as f64 / radius;
    }
    let finite: Vec<f64> = all.into_iter().filter(|d| d.is_finite()).collect();
    if finite.is_empty() {
        return f64::NAN;
    }
    finite.iter().sum::<f64>() / finite.len() as f64 / radius
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pooled_mean_and_undefined_cases() {
        let c1 = [true, false, false];
        let c2 = [false, true, true];
        let d1 = [0.0, 1.0, 3.0];
        let d2 = [2.0, 0.0, 0.0];
        // C1 -> C2: 2; C2 -> C1: 1 + 3; pooled over 3 vertices = 2; R = 4 -> 0.5.
        assert!((cut_discrepancy(&c1, &c2, &d1, &d2, 4.0) - 0.5).abs() < 1e-15);
        assert!(cut_discrepancy(&[false; 3], &c2, &d1, &d2, 4.0).is_nan());
        assert!(cut_discrepancy(&c1, &c2, &d1, &d2, 0.0).is_nan());
        let inf = [f64::INFINITY, 0.0, 0.0];
        assert!((cut_discrepancy(&c1, &c2, &d1, &inf, 1.0) - 2.0).abs() < 1e-15);
    }
}
