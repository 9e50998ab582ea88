//! Area-weighted Hamming distance with missing and false-alarm rates.

use crate::contingency::Contingency;

/// Hamming distance `HD` and its two directional parts, dimensionless in [0, 1].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Hamming {
    /// `(Rm + Rf) / 2`.
    pub hd: f64,
    /// Missing rate `Rm = (A - sum_j max_i A_ij) / A` (j over reference segments).
    pub rm: f64,
    /// False-alarm rate `Rf = (A - sum_i max_j A_ij) / A`.
    pub rf: f64,
}

/// Hamming distance (Huang & Dom 1995) as the Princeton benchmark's segEval computes it,
/// area-weighted, with S2 the reference:
///
/// `Rm = D(S1=>S2)/A = (A - sum_j max_i A_ij)/A`, `Rf = (A - sum_i max_j A_ij)/A`,
/// `HD = (Rm + Rf)/2`.
///
/// A zero total area gives all three 0 (as `psb_eval.py`).
pub fn hamming(t: &Contingency) -> Hamming {
    let a = t.total_area;
    if a <= 0.0 {
        return Hamming {
            hd: 0.0,
            rm: 0.0,
            rf: 0.0,
        };
    }
    let mut max_col = vec![0.0f64; t.k2];
    let mut max_row = vec![0.0f64; t.k1];
    for &(i, j, _, aij) in &t.cells {
        let (i, j) = (i as usize, j as usize);
        max_col[j] = max_col[j].max(aij);
        max_row[i] = max_row[i].max(aij);
    }
    let rm = ((a - max_col.iter().sum::<f64>()) / a).max(0.0);
    let rf = ((a - max_row.iter().sum::<f64>()) / a).max(0.0);
    Hamming {
        hd: 0.5 * (rm + rf),
        rm,
        rf,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn one_segment_against_reference() {
        // S1 = one segment, S2 = segments of area 1, 2, 5: Rm = 0, Rf = 1 - 5/8.
        let l1 = [0, 0, 0];
        let l2 = [0, 1, 2];
        let t = Contingency::new(&l1, 1, &l2, 3, &[1.0, 2.0, 5.0]);
        let h = hamming(&t);
        assert_eq!(h.rm, 0.0);
        assert!((h.rf - 3.0 / 8.0).abs() < 1e-15);
        assert!((h.hd - 3.0 / 16.0).abs() < 1e-15);
        // swapping the roles swaps Rm and Rf
        let s = hamming(&Contingency::new(&l2, 3, &l1, 1, &[1.0, 2.0, 5.0]));
        assert_eq!((s.rm, s.rf), (h.rf, h.rm));
    }
}
