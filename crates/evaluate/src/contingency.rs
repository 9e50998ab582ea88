//! The contingency table of two segmentations of one mesh, with face counts and areas.

/// Sparse contingency table of segmentations S1 (evaluated) and S2 (reference).
///
/// For dense labels `i < k1` of S1 and `j < k2` of S2: `n_ij` = number of faces in segment
/// `i` of S1 and `j` of S2, `A_ij` their total area (squared mesh units). Only non-zero
/// cells are stored, sorted by `(i, j)`; the row and column sums `n_i.`, `n_.j`, `A_i.`,
/// `A_.j` are dense. Built in O(N + k1 k2) through a dense table when `k1 k2 <= 4 N`
/// ([`DENSE_CELLS_PER_FACE`]), otherwise by a stable sort of the faces in O(N log N)
/// (never O(N^2) pairs, so one-face-per-segment segmentations stay cheap); both give the
/// same table to the bit.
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

/// [`Contingency::new`] fills a dense `k1 x k2` table when it has at most this many cells
/// per face.
pub const DENSE_CELLS_PER_FACE: u64 = 4;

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
        let mut cells: Vec<(u32, u32, f64, f64)> = Vec::new();
        if (k1 as u64) * (k2 as u64) <= DENSE_CELLS_PER_FACE * n.max(1) as u64 {
            // few cells (the benchmark: k1, k2 <= 30): a dense table filled in face order,
            // each cell's sums the same additions in the same order as the sorted path's
            let kk = k1 * k2;
            let mut count = vec![0.0f64; kk];
            let mut area = vec![0.0f64; kk];
            for (f, &af) in areas.iter().enumerate().take(n) {
                let c = key(f) as usize;
                count[c] += 1.0;
                area[c] += af;
            }
            for c in (0..kk).filter(|&c| count[c] > 0.0) {
                cells.push(((c / k2) as u32, (c % k2) as u32, count[c], area[c]));
            }
        } else {
            let mut order: Vec<u32> = (0..n as u32).collect();
            order.sort_by_key(|&f| key(f as usize)); // stable: face order kept within a cell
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
        }
        let mut n1 = vec![0.0; k1];
        let mut n2 = vec![0.0; k2];
        let mut a1 = vec![0.0; k1];
        let mut a2 = vec![0.0; k2];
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

    /// The dense and the sorted path build the same table to the bit (areas summed in
    /// face order within each cell either way), on random labels with many small areas.
    #[test]
    fn dense_and_sorted_paths_agree_bit_for_bit() {
        let mut next = crate::test_util::xorshift(99);
        for (n, k1, k2) in [(1000usize, 7usize, 11usize), (500, 3, 40), (64, 64, 64)] {
            let l1: Vec<u32> = (0..n).map(|_| (next() % k1 as u64) as u32).collect();
            let l2: Vec<u32> = (0..n).map(|_| (next() % k2 as u64) as u32).collect();
            let areas: Vec<f64> = (0..n)
                .map(|_| (next() % 1000) as f64 * 1e-3 + 1e-7)
                .collect();
            let t = Contingency::new(&l1, k1, &l2, k2, &areas);
            // the same labels as a table too large for the dense path: relabel S2 sparsely
            // inside a huge k2, then map the cells back
            let big = 8 * n * k2;
            let l2s: Vec<u32> = l2.iter().map(|&j| j * 8 * n as u32).collect();
            let ts = Contingency::new(&l1, k1, &l2s, big, &areas);
            assert!((k1 * big) as u64 > DENSE_CELLS_PER_FACE * n as u64);
            let back: Vec<(u32, u32, f64, f64)> = ts
                .cells
                .iter()
                .map(|&(i, j, c, a)| (i, j / (8 * n as u32), c, a))
                .collect();
            assert_eq!(t.cells.len(), back.len());
            for (x, y) in t.cells.iter().zip(&back) {
                assert_eq!((x.0, x.1, x.2), (y.0, y.1, y.2));
                assert_eq!(x.3.to_bits(), y.3.to_bits());
            }
            assert_eq!(t.n1, ts.n1);
            assert_eq!(
                t.a1.iter().map(|v| v.to_bits()).collect::<Vec<_>>(),
                ts.a1.iter().map(|v| v.to_bits()).collect::<Vec<_>>()
            );
            assert_eq!(t.total_area.to_bits(), ts.total_area.to_bits());
        }
    }
}
