//! A sparse symmetric matrix in compressed sparse row form with the full pattern stored
//! (both triangles), sorted columns, and its Matrix Market text form.

use crate::error::Error;
use std::fmt::Write as _;

/// Sparse symmetric `n x n` matrix, CSR with both triangles stored: row `i` holds columns
/// `cols[offsets[i]..offsets[i+1]]` (strictly increasing) with values `vals[..]` at the
/// same positions, and `A[i][j] == A[j][i]` exactly for every stored entry.
///
/// Because the matrix is symmetric, the same arrays are also its compressed sparse column
/// form. Construct it with [`SymCsr::new`], which checks these invariants.
#[derive(Clone, Debug, PartialEq)]
pub struct SymCsr {
    /// Dimension.
    pub n: usize,
    /// Row offsets, length `n + 1`, non-decreasing, `offsets[0] == 0`.
    pub offsets: Vec<usize>,
    /// Column indices, strictly increasing within each row, each `< n`.
    pub cols: Vec<u32>,
    /// Values, finite, same length as `cols`.
    pub vals: Vec<f64>,
}

impl SymCsr {
    /// Builds the matrix after checking every invariant of [`SymCsr`], including exact
    /// symmetry of values. O(nnz log(row length)).
    ///
    /// # Errors
    /// [`Error::Invalid`] naming the first violated invariant (lengths, offsets, unsorted
    /// or out-of-range columns, non-finite or asymmetric values, `n >= 2^32`).
    pub fn new(
        n: usize,
        offsets: Vec<usize>,
        cols: Vec<u32>,
        vals: Vec<f64>,
    ) -> Result<Self, Error> {
        if n > u32::MAX as usize {
            return Err(Error::invalid(format!(
                "dimension {n} does not fit 32-bit indices"
            )));
        }
        if offsets.len() != n + 1 || offsets[0] != 0 {
            return Err(Error::invalid(
                "offsets must have length n + 1 and start at 0",
            ));
        }
        if cols.len() != vals.len() || offsets[n] != cols.len() {
            return Err(Error::invalid("offsets[n], cols and vals lengths differ"));
        }
        for i in 0..n {
            let (s, e) = (offsets[i], offsets[i + 1]);
            if s > e {
                return Err(Error::invalid(format!("offsets decrease at row {i}")));
            }
            let row = &cols[s..e];
            if row.windows(2).any(|w| w[0] >= w[1]) {
                return Err(Error::invalid(format!(
                    "row {i} columns are not strictly increasing"
                )));
            }
            if row.last().is_some_and(|&c| c as usize >= n) {
                return Err(Error::invalid(format!("row {i} has a column >= {n}")));
            }
        }
        let m = SymCsr {
            n,
            offsets,
            cols,
            vals,
        };
        for i in 0..n {
            for p in m.offsets[i]..m.offsets[i + 1] {
                let v = m.vals[p];
                if !v.is_finite() {
                    return Err(Error::invalid(format!(
                        "entry ({i}, {}) is not finite",
                        m.cols[p]
                    )));
                }
                if m.get(m.cols[p] as usize, i) != Some(v) {
                    return Err(Error::invalid(format!(
                        "entry ({i}, {}) has no equal transpose",
                        m.cols[p]
                    )));
                }
            }
        }
        Ok(m)
    }

    /// The stored value at `(i, j)`, `None` when not in the pattern (or out of range).
    pub fn get(&self, i: usize, j: usize) -> Option<f64> {
        if i >= self.n {
            return None;
        }
        let (s, e) = (self.offsets[i], self.offsets[i + 1]);
        self.cols[s..e]
            .binary_search(&(j as u32))
            .ok()
            .map(|p| self.vals[s + p])
    }

    /// Number of stored entries (both triangles).
    pub fn nnz(&self) -> usize {
        self.cols.len()
    }

    /// `y = A x`.
    ///
    /// # Errors
    /// [`Error::Invalid`] when `x.len() != n`.
    pub fn matvec(&self, x: &[f64]) -> Result<Vec<f64>, Error> {
        if x.len() != self.n {
            return Err(Error::invalid(format!(
                "vector length {} != matrix dimension {}",
                x.len(),
                self.n
            )));
        }
        Ok(self.matvec_unchecked(x))
    }

    /// `A x` for `x.len() == n` (checked by the callers in this crate).
    pub(crate) fn matvec_unchecked(&self, x: &[f64]) -> Vec<f64> {
        (0..self.n)
            .map(|i| {
                let (s, e) = (self.offsets[i], self.offsets[i + 1]);
                self.cols[s..e]
                    .iter()
                    .zip(&self.vals[s..e])
                    .map(|(&c, &v)| v * x[c as usize])
                    .sum()
            })
            .collect()
    }

    /// Largest absolute row sum `max_i sum_j |A_ij|` (the infinity norm, equal to the
    /// 1-norm by symmetry); an upper bound on the spectral norm. 0 for an empty matrix.
    pub fn norm_inf(&self) -> f64 {
        (0..self.n)
            .map(|i| {
                self.vals[self.offsets[i]..self.offsets[i + 1]]
                    .iter()
                    .map(|v| v.abs())
                    .sum::<f64>()
            })
            .fold(0.0, f64::max)
    }

    /// Matrix Market coordinate text, `real symmetric`, lower triangle only (row >= col),
    /// 1-based indices, values printed with the shortest representation that parses back
    /// to the same `f64` (readable by SciPy's `scipy.io.mmread`).
    pub fn to_matrix_market(&self) -> String {
        let lower: usize = (0..self.n)
            .map(|i| {
                self.cols[self.offsets[i]..self.offsets[i + 1]]
                    .iter()
                    .filter(|&&c| c as usize <= i)
                    .count()
            })
            .sum();
        let mut s = String::with_capacity(32 * lower + 100);
        s.push_str("%%MatrixMarket matrix coordinate real symmetric\n");
        // writing to a String cannot fail
        let _ = writeln!(s, "{} {} {}", self.n, self.n, lower);
        for i in 0..self.n {
            for p in self.offsets[i]..self.offsets[i + 1] {
                let c = self.cols[p] as usize;
                if c <= i {
                    let _ = writeln!(s, "{} {} {:e}", i + 1, c + 1, self.vals[p]);
                }
            }
        }
        s
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn small() -> SymCsr {
        // [[2, -1, 0], [-1, 2, -1], [0, -1, 2]]
        SymCsr::new(
            3,
            vec![0, 2, 5, 7],
            vec![0, 1, 0, 1, 2, 1, 2],
            vec![2.0, -1.0, -1.0, 2.0, -1.0, -1.0, 2.0],
        )
        .unwrap()
    }

    #[test]
    fn matvec_and_norm() {
        let a = small();
        assert_eq!(a.matvec(&[1.0, 2.0, 3.0]).unwrap(), vec![0.0, 0.0, 4.0]);
        assert!(a.matvec(&[1.0]).is_err());
        assert_eq!(a.norm_inf(), 4.0);
        assert_eq!(a.get(2, 0), None);
        assert_eq!(a.get(2, 1), Some(-1.0));
    }

    #[test]
    fn rejects_bad_input() {
        assert!(SymCsr::new(2, vec![0, 1, 2], vec![1, 1], vec![1.0, 2.0]).is_err()); // asymmetric
        assert!(SymCsr::new(2, vec![0, 2, 2], vec![1, 0], vec![1.0, 1.0]).is_err()); // unsorted
        assert!(SymCsr::new(2, vec![0, 1, 1], vec![5], vec![1.0]).is_err()); // out of range
        assert!(SymCsr::new(1, vec![0, 1], vec![0], vec![f64::NAN]).is_err());
        assert!(SymCsr::new(1, vec![0], vec![], vec![]).is_err());
        assert!(SymCsr::new(0, vec![0], vec![], vec![]).is_ok());
    }

    #[test]
    fn matrix_market_lower_triangle_round_trips() {
        let a = SymCsr::new(
            2,
            vec![0, 2, 4],
            vec![0, 1, 0, 1],
            vec![0.1, -1.0 / 3.0, -1.0 / 3.0, 7e-300],
        )
        .unwrap();
        let mm = a.to_matrix_market();
        let lines: Vec<&str> = mm.lines().collect();
        assert_eq!(lines[0], "%%MatrixMarket matrix coordinate real symmetric");
        assert_eq!(lines[1], "2 2 3");
        assert_eq!(lines.len(), 5);
        let parse = |l: &str| -> (usize, usize, f64) {
            let f: Vec<&str> = l.split_whitespace().collect();
            (
                f[0].parse().unwrap(),
                f[1].parse().unwrap(),
                f[2].parse().unwrap(),
            )
        };
        assert_eq!(parse(lines[2]), (1, 1, 0.1));
        assert_eq!(parse(lines[3]), (2, 1, -1.0 / 3.0));
        assert_eq!(parse(lines[4]), (2, 2, 7e-300));
    }
}
