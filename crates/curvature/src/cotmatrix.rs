//! Cotangent edge weights of the Laplace-Beltrami operator (Pinkall & Polthier 1993;
//! Meyer, Desbrun, Schroeder & Barr 2003, eq. 8).
//!
//! For an edge `ij` with opposite angles `a_ij` and `b_ij` (one per incident triangle),
//! `w_ij = (cot a_ij + cot b_ij) / 2`, so that the cotangent Laplacian is
//! `(L_c f)_i = sum_j w_ij (f_j - f_i)` and the Laplace-Beltrami operator of Meyer et al.
//! is `L f = L_c f / A_i` with `A_i` the mixed Voronoi area
//! ([`crate::massmatrix::mixed_voronoi_areas`]).

use mesh_io::vec3::{cross, dot, norm, sub};
use mesh_io::{Mesh, VertexGraph};

/// Bound on every cotangent: `cot` is clamped to `[-COT_BOUND, COT_BOUND]`, i.e. angles
/// are treated as no smaller than `atan(1/COT_BOUND)` (about 0.057 degrees) and no larger
/// than 180 degrees minus that. This keeps needle and zero-area triangles finite.
pub const COT_BOUND: f64 = 1.0e3;

/// Cotangent of the angle between edge vectors `u` and `v`: `dot(u, v) / |u x v|`,
/// clamped to `[-COT_BOUND, COT_BOUND]`; 0 when `u` or `v` is the zero vector.
#[inline]
pub(crate) fn clamped_cot(u: [f64; 3], v: [f64; 3]) -> f64 {
    let d = dot(u, v);
    let c = norm(cross(u, v));
    if c * COT_BOUND > d.abs() {
        d / c
    } else if d > 0.0 {
        COT_BOUND
    } else if d < 0.0 {
        -COT_BOUND
    } else {
        0.0
    }
}

/// Symmetric off-diagonal cotangent weights in compressed sparse row form, on the pattern
/// of [`VertexGraph`]: the neighbours of vertex `i` are `cols[offsets[i]..offsets[i+1]]`
/// (sorted ascending, no self loops) with weights `weights[..]` at the same positions.
/// `weights` are dimensionless (cotangents); the matrix is symmetric.
#[derive(Clone, Debug, PartialEq)]
pub struct CotMatrix {
    /// Row offsets, length #vertices + 1.
    pub offsets: Vec<usize>,
    /// Column (neighbour) indices, sorted within each row.
    pub cols: Vec<u32>,
    /// `w_ij = (cot a_ij + cot b_ij) / 2` for each stored `(i, j)`.
    pub weights: Vec<f64>,
}

impl CotMatrix {
    /// Number of vertices (rows).
    pub fn n(&self) -> usize {
        self.offsets.len().saturating_sub(1)
    }

    /// The weight `w_ij`, or 0 when `i` and `j` share no edge (or are out of range).
    pub fn weight(&self, i: usize, j: usize) -> f64 {
        if i + 1 >= self.offsets.len() {
            return 0.0;
        }
        let (s, e) = (self.offsets[i], self.offsets[i + 1]);
        match self.cols[s..e].binary_search(&(j as u32)) {
            Ok(p) => self.weights[s + p],
            Err(_) => 0.0,
        }
    }

    /// Applies the cotangent Laplacian to a vector field: `out_i = sum_j w_ij (x_j - x_i)`,
    /// in the units of `x`.
    ///
    /// # Panics
    /// Never; a `x` shorter than [`Self::n`] is treated as zero past its end, and the
    /// output has length [`Self::n`].
    pub fn apply3(&self, x: &[[f64; 3]]) -> Vec<[f64; 3]> {
        let n = self.n();
        let at = |k: usize| x.get(k).copied().unwrap_or([0.0; 3]);
        (0..n)
            .map(|i| {
                let xi = at(i);
                let mut acc = [0.0; 3];
                for p in self.offsets[i]..self.offsets[i + 1] {
                    let d = sub(at(self.cols[p] as usize), xi);
                    let w = self.weights[p];
                    acc[0] += w * d[0];
                    acc[1] += w * d[1];
                    acc[2] += w * d[2];
                }
                acc
            })
            .collect()
    }

    /// The full cotangent Laplacian `L_c` as `(row, col, value)` triplets, row by row:
    /// off-diagonal `w_ij`, diagonal `-sum_j w_ij` (so every row sums to zero).
    pub fn laplacian_triplets(&self) -> Vec<(u32, u32, f64)> {
        let n = self.n();
        let mut out = Vec::with_capacity(self.cols.len() + n);
        for i in 0..n {
            let (s, e) = (self.offsets[i], self.offsets[i + 1]);
            let diag: f64 = -self.weights[s..e].iter().sum::<f64>();
            let split = s + self.cols[s..e].partition_point(|&j| (j as usize) < i);
            let row = i as u32;
            out.extend((s..split).map(|p| (row, self.cols[p], self.weights[p])));
            out.push((row, row, diag));
            out.extend((split..e).map(|p| (row, self.cols[p], self.weights[p])));
        }
        out
    }
}

/// Cotangent weights `w_ij = (cot a_ij + cot b_ij) / 2` of every mesh edge.
///
/// Each triangle adds half the cotangent of each of its corners to the opposite edge;
/// boundary edges get a single term, non-manifold edges one term per incident triangle.
/// Cotangents are clamped to `[-COT_BOUND, COT_BOUND]` ([`COT_BOUND`]), so degenerate,
/// needle and zero-area triangles give finite weights; a corner with a zero-length edge
/// contributes 0. Triangles with a repeated vertex index add nothing.
///
/// Input: any valid [`Mesh`]. Output: a symmetric [`CotMatrix`] on the vertex-graph
/// pattern, dimensionless. Never fails; O(#triangles log degree) time.
pub fn cotmatrix(mesh: &Mesh) -> CotMatrix {
    let g = VertexGraph::new(mesh);
    let mut weights = vec![0.0f64; g.neighbors.len()];
    let mut add = |i: u32, j: u32, w: f64| {
        let (s, e) = (g.offsets[i as usize], g.offsets[i as usize + 1]);
        if let Ok(p) = g.neighbors[s..e].binary_search(&j) {
            weights[s + p] += w;
        }
    };
    for t in &mesh.triangles {
        if t[0] == t[1] || t[1] == t[2] || t[0] == t[2] {
            continue;
        }
        let p = t.map(|i| mesh.vertices[i as usize]);
        for k in 0..3 {
            let (a, b) = ((k + 1) % 3, (k + 2) % 3);
            let c = 0.5 * clamped_cot(sub(p[a], p[k]), sub(p[b], p[k]));
            add(t[a], t[b], c);
            add(t[b], t[a], c);
        }
    }
    CotMatrix {
        offsets: g.offsets,
        cols: g.neighbors,
        weights,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn clamped_cot_matches_closed_form_and_bounds() {
        // 60 degrees
        let c = clamped_cot([1.0, 0.0, 0.0], [0.5, 3f64.sqrt() / 2.0, 0.0]);
        assert!((c - 1.0 / 3f64.sqrt()).abs() < 1e-14);
        // right angle
        assert_eq!(clamped_cot([1.0, 0.0, 0.0], [0.0, 2.0, 0.0]), 0.0);
        // collinear: bounded
        assert_eq!(clamped_cot([1.0, 0.0, 0.0], [2.0, 0.0, 0.0]), COT_BOUND);
        assert_eq!(clamped_cot([1.0, 0.0, 0.0], [-2.0, 0.0, 0.0]), -COT_BOUND);
        assert_eq!(clamped_cot([0.0; 3], [2.0, 0.0, 0.0]), 0.0);
    }

    #[test]
    fn equilateral_triangle_weights() {
        let s = 3f64.sqrt() / 2.0;
        let m = Mesh::from_triangles(
            vec![[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.5, s, 0.0]],
            vec![[0, 1, 2]],
        )
        .unwrap();
        let w = cotmatrix(&m);
        let expect = 0.5 / 3f64.sqrt();
        for (i, j) in [(0, 1), (1, 2), (0, 2), (2, 1)] {
            assert!((w.weight(i, j) - expect).abs() < 1e-14);
        }
        let tr = w.laplacian_triplets();
        assert_eq!(tr.len(), 9);
        for i in 0..3u32 {
            let s: f64 = tr.iter().filter(|t| t.0 == i).map(|t| t.2).sum();
            assert!(s.abs() < 1e-15);
            let d = tr.iter().find(|t| t.0 == i && t.1 == i).unwrap().2;
            assert!((d + 2.0 * expect).abs() < 1e-14);
        }
    }
}
