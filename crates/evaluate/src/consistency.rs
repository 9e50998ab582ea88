//! Global and local consistency errors (GCE, LCE), area and face-count variants.

use crate::contingency::Contingency;

/// Consistency errors, dimensionless in [0, 1].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Consistency {
    /// GCE with area-measured set differences, averaged over faces (the benchmark's "GCE").
    pub gce: f64,
    /// LCE, area variant (the benchmark's "LCE").
    pub lce: f64,
    /// GCE with face-count-measured set differences (Martin et al.'s original, "GCEf").
    pub gce_f: f64,
    /// LCE, face-count variant ("LCEf").
    pub lce_f: f64,
}

/// Consistency errors of Martin et al. (ICCV 2001) as the Princeton benchmark computes them.
///
/// Per face f, `E(S1,S2,f) = |R(S1,f) \ R(S2,f)| / |R(S1,f)|`; for a face in cell (i, j)
/// that is `1 - n_ij/n_i.` (face counts) or `1 - A_ij/A_i.` (areas; 0 when `A_i. = 0`).
/// `GCE = (1/N) min(sum_f E(S1,S2,f), sum_f E(S2,S1,f))`,
/// `LCE = (1/N) sum_f min(E(S1,S2,f), E(S2,S1,f))`; the outer average is over faces,
/// unweighted, in both variants (segEval's GCEa/LCEa for the area variant).
///
/// All four are 0 when either segmentation is one segment or one face per segment (as
/// segEval and `psb_eval.py` special-case). Symmetric in S1, S2.
pub fn consistency_errors(t: &Contingency) -> Consistency {
    let n = t.n_faces;
    if t.k1 == 1 || t.k2 == 1 || t.k1 == n || t.k2 == n || n == 0 {
        return Consistency {
            gce: 0.0,
            lce: 0.0,
            gce_f: 0.0,
            lce_f: 0.0,
        };
    }
    let (mut g12f, mut g21f, mut lf) = (0.0, 0.0, 0.0);
    let (mut g12a, mut g21a, mut la) = (0.0, 0.0, 0.0);
    for &(i, j, nij, aij) in &t.cells {
        let (i, j) = (i as usize, j as usize);
        let e12 = 1.0 - nij / t.n1[i];
        let e21 = 1.0 - nij / t.n2[j];
        g12f += nij * e12;
        g21f += nij * e21;
        lf += nij * e12.min(e21);
        let ea12 = if t.a1[i] > 0.0 {
            1.0 - aij / t.a1[i]
        } else {
            0.0
        };
        let ea21 = if t.a2[j] > 0.0 {
            1.0 - aij / t.a2[j]
        } else {
            0.0
        };
        g12a += nij * ea12;
        g21a += nij * ea21;
        la += nij * ea12.min(ea21);
    }
    let nf = n as f64;
    Consistency {
        gce: (f64::min(g12a, g21a) / nf).max(0.0),
        lce: (la / nf).max(0.0),
        gce_f: (f64::min(g12f, g21f) / nf).max(0.0),
        lce_f: (lf / nf).max(0.0),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn refinement_has_zero_gce_and_hand_value_otherwise() {
        // S2 refines S1: GCE = LCE = 0.
        let l1 = [0, 0, 0, 1];
        let l2 = [0, 0, 1, 2];
        let t = Contingency::new(&l1, 2, &l2, 3, &[1.0; 4]);
        let c = consistency_errors(&t);
        assert_eq!((c.gce, c.lce, c.gce_f, c.lce_f), (0.0, 0.0, 0.0, 0.0));
        // Crossing: S1 = {01}{23}, S2 = {0}{12}{3}; faces 1 and 2 have E12 = 1/2, E21 = 1/2.
        // Faces 0, 3: E12 = 1/2, E21 = 0. sum E12 = 2, sum E21 = 1 -> GCE = 1/4; LCE = 1/4.
        let l1 = [0, 0, 1, 1];
        let l2 = [0, 1, 1, 2];
        let c = consistency_errors(&Contingency::new(&l1, 2, &l2, 3, &[1.0; 4]));
        assert!((c.gce_f - 0.25).abs() < 1e-15 && (c.lce_f - 0.25).abs() < 1e-15);
        assert!((c.gce - 0.25).abs() < 1e-15 && (c.lce - 0.25).abs() < 1e-15);
    }
}
