//! Rand index error (1 - RI) over face pairs.

use crate::contingency::Contingency;

fn c2(x: f64) -> f64 {
    x * (x - 1.0) / 2.0
}

/// Rand index error of two segmentations (Rand 1971; Chen, Golovinskiy, Funkhouser 2009,
/// Sec. 4.4), faces unweighted, from the contingency table in O(N + cells):
///
/// `1 - RI = [ sum_i C(n_i.,2) + sum_j C(n_.j,2) - 2 sum_ij C(n_ij,2) ] / C(N,2)`,
///
/// the fraction of face pairs on which the two segmentations disagree (together in one,
/// apart in the other). Dimensionless, in [0, 1], symmetric; 0 for N < 2. Uses the exact
/// `C(N,2)` as `psb_eval.py` does.
pub fn rand_index_error(t: &Contingency) -> f64 {
    let n = t.n_faces as f64;
    if t.n_faces < 2 {
        return 0.0;
    }
    let s1: f64 = t.n1.iter().map(|&x| c2(x)).sum();
    let s2: f64 = t.n2.iter().map(|&x| c2(x)).sum();
    let s12: f64 = t.cells.iter().map(|c| c2(c.2)).sum();
    ((s1 + s2 - 2.0 * s12) / (n * (n - 1.0) / 2.0)).max(0.0)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// O(N^2) pair count, the definition.
    fn brute(l1: &[u32], l2: &[u32]) -> f64 {
        let n = l1.len();
        let mut dis = 0usize;
        for a in 0..n {
            for b in a + 1..n {
                if (l1[a] == l1[b]) != (l2[a] == l2[b]) {
                    dis += 1;
                }
            }
        }
        dis as f64 / (n * (n - 1) / 2) as f64
    }

    #[test]
    fn equals_pair_counting() {
        let l1 = [0, 0, 1, 1, 2, 2, 2, 0];
        let l2 = [0, 1, 1, 1, 0, 2, 2, 2];
        let t = Contingency::new(&l1, 3, &l2, 3, &[1.0; 8]);
        assert!((rand_index_error(&t) - brute(&l1, &l2)).abs() < 1e-15);
        let same = Contingency::new(&l1, 3, &l1, 3, &[1.0; 8]);
        assert_eq!(rand_index_error(&same), 0.0);
    }
}
