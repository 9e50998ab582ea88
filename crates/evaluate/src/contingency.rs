//! The contingency table of two segmentations of one mesh, with face counts and areas.

/// Sparse contingency table of segmentations S1 (evaluated) and S2 (reference).
///
/// For dense labels `i < k1` of S1 and `j < k2` of S2: `n_ij` = number of faces in segment
/// `i` of S1 and `j` of S2, `A_ij` their total area (squared mesh units). Only non-zero
/// cells are stored, sorted by `(i, j)`; the row and column sums `n_i.`, `n_.j`, `A_i.`,
/// `A_.j` are dense. Built in O(N log N) for N faces (never O(N^2) pairs, never a dense
/// `k1 x k2` matrix, so one-face-per-segment segmentations stay cheap).
#[derive(Clone, Debug, PartialEq)]
pub struct Contingency {
    /// Number of faces N.
    pub n_faces: usize,
    /// Number of segments of S1.
    pub k1: usize,
    /// Number of segments of S2.
    pub k2: usize,
    /// Non-zero cells `(i, j, n_ij, A_ij)`, sorted by `(i, j)`.
    pub cells: Vec<(u32, u32, f64, f64)>,
    /// `n_i.` (length k1).
    pub n1: Vec<f64>,
    /// `n_.j` (length k2).
    pub n2: Vec<f64>,
    /// `A_i.` (length k1).
    pub a1: Vec<f64>,
    /// `A_.j` (length k2).
    pub a2: Vec<f64>,
    /// Total area A.
    pub total_area: f64,
}

impl Contingency {
    /// Builds the table from dense labels (`l1[f] < k1`, `l2[f] < k2`) and face areas, all
    /// of length N. Areas are summed in face order within each cell, as `numpy.bincount`.
    ///
    /// The caller guarantees equal lengths and labels in range (see [`crate::compare`],
    /// which checks them); out-of-range labels are clamped into the last segment.
    pub fn new(l1: &[u32], k1: usize, l2: &[u32], k2: usize, areas: &[f64]) -> Self {
        let n = l1.len().min(l2.len()).min(areas.len());
        let k1 = k1.max(1);
        let k2 = k2.max(1);
        let key = |f: usize| -> u64 {
            let i = (l1[f] as u64).min(k1 as u64 - 1);
            let j = (l2[f] as u64).min(k2 as u64 - 1);
            i * k2 as u64 + j
        };
        let mut order: Vec<u32> = (0..n as u32).collect();
        order.sort_by_key(|&f| key(f as usize)); // stable: face order kept within a cell
        let mut cells: Vec<(u32, u32, f64, f64)> = Vec::new();
        let mut n1 = vec![0.0; k1];
        let mut n2 = vec![0.0; k2];
        let mut a1 = vec![0.0; k1];
        let mut a2 = vec![0.0; k2];
        let mut last = u64::MAX;
        for &f in &order {
            let f = f as usize;
            let c = key(f);
            if c != last {
                cells.push(((c / k2 as u64) as u32, (c % k2 as u64) as u32, 0.0, 0.0));
                last = c;
            }
            if let Some(cell) = cells.last_mut() {
                cell.2 += 1.0;
                cell.3 += areas[f];
            }
        }
        for &(i, j, c, a) in &cells {
            n1[i as usize] += c;
            n2[j as usize] += c;
            a1[i as usize] += a;
            a2[j as usize] += a;
        }
        let total_area = a1.iter().sum();
        Contingency {
            n_faces: n,
            k1,
            k2,
            cells,
            n1,
            n2,
            a1,
            a2,
            total_area,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn margins_and_cells_of_a_small_table() {
        let l1 = [0, 0, 1, 1, 1];
        let l2 = [1, 0, 0, 0, 1];
        let areas = [1.0, 2.0, 3.0, 4.0, 5.0];
        let t = Contingency::new(&l1, 2, &l2, 2, &areas);
        assert_eq!(
            t.cells,
            vec![
                (0, 0, 1.0, 2.0),
                (0, 1, 1.0, 1.0),
                (1, 0, 2.0, 7.0),
                (1, 1, 1.0, 5.0)
            ]
        );
        assert_eq!(t.n1, vec![2.0, 3.0]);
        assert_eq!(t.n2, vec![3.0, 2.0]);
        assert_eq!(t.a1, vec![3.0, 12.0]);
        assert_eq!(t.a2, vec![9.0, 6.0]);
        assert_eq!(t.total_area, 15.0);
    }
}
