//! Cotangent edge weights of the Laplace-Beltrami operator (Pinkall & Polthier 1993;
//! Meyer, Desbrun, Schroeder & Barr 2003, eq. 8).
//!
//! For an edge `ij` with opposite angles `a_ij` and `b_ij` (one per incident triangle),
//! `w_ij = (cot a_ij + cot b_ij) / 2`, so that the cotangent Laplacian is
//! `(L_c f)_i = sum_j w_ij (f_j - f_i)` and the Laplace-Beltrami operator of Meyer et al.
//! is `L f = L_c f / A_i` with `A_i` the mixed Voronoi area
//! ([`crate::massmatrix::mixed_voronoi_areas`]).

use mesh_io::vec3::{cross, dot, norm, sub};
#[cfg(doc)]
use mesh_io::VertexGraph;
use mesh_io::{EdgeBuckets, Mesh};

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
/// contributes 0. Triangles with a repeated vertex index add nothing (their edges are in
/// the pattern, with weight 0 if nothing else adds to them).
///
/// Input: any valid [`Mesh`]. Output: a symmetric [`CotMatrix`] on the vertex-graph
/// pattern ([`VertexGraph::new`]'s rows), dimensionless. Never fails; O(#triangles) time
/// plus small sorts (see [`cotmatrix_from`]).
pub fn cotmatrix(mesh: &Mesh) -> CotMatrix {
    cotmatrix_from(mesh, &EdgeBuckets::new(mesh))
}

/// [`cotmatrix`] from the mesh's [`EdgeBuckets`], which the caller may read again (the
/// curvature stage's [`crate::boundary_vertices_from`] does).
///
/// Each distinct edge `{a, b}` is visited once, in increasing `(a, b)`, with its
/// triangles in increasing order: its weight is `0 + c_t1 + c_t2 + ...` in triangle
/// order, the sum the per-triangle scatter formed, and row `v` receives its neighbours
/// below `v` (from the buckets before `v`'s) before those above, each in increasing
/// order, so the rows come out sorted without a sort or a search. The half cotangents are
/// formed first, in one pass over the triangles, and each edge reads its few. This
/// replaced a scatter of every corner's term into [`VertexGraph::new`]'s rows (two binary
/// searches per corner): the curvature command at 1.77M vertices went 1.555 / 1.477 /
/// 1.495 -> 1.268 / 1.304 / 1.366 s (alternating binaries, 2026-12-24), with the same
/// artifact bytes there and on all 304 benchmark meshes. Memory: 24 bytes per triangle
/// for the half cotangents, beside the buckets' 8 per triangle side.
///
/// # Panics
/// If `buckets` are not `mesh`'s, or a triangle indexes past the vertices (an invalid
/// mesh).
pub fn cotmatrix_from(mesh: &Mesh, buckets: &EdgeBuckets) -> CotMatrix {
    let n = mesh.n_vertices();
    let mut offsets = vec![0usize; n + 1];
    buckets.for_each_edge(|a, b, _| {
        offsets[a as usize + 1] += 1;
        offsets[b as usize + 1] += 1;
    });
    for i in 0..n {
        offsets[i + 1] += offsets[i];
    }
    // half the cotangent at each corner, in one pass over the triangles in order (0 for
    // a triangle with a repeated vertex, which adds nothing)
    let half_cots: Vec<[f64; 3]> = mesh
        .triangles
        .iter()
        .map(|t| {
            if t[0] == t[1] || t[1] == t[2] || t[0] == t[2] {
                return [0.0; 3];
            }
            let p = t.map(|i| mesh.vertices[i as usize]);
            std::array::from_fn(|k| {
                let (a, b) = ((k + 1) % 3, (k + 2) % 3);
                0.5 * clamped_cot(sub(p[a], p[k]), sub(p[b], p[k]))
            })
        })
        .collect();
    let mut fill = offsets[..n].to_vec();
    let mut cols = vec![0u32; offsets[n]];
    let mut weights = vec![0.0f64; offsets[n]];
    buckets.for_each_edge(|a, b, run| {
        let mut w = 0.0;
        for &(_, t) in run {
            let tri = mesh.triangles[t as usize];
            if tri[0] == tri[1] || tri[1] == tri[2] || tri[0] == tri[2] {
                continue;
            }
            // the corner opposite {a, b}
            let k = (0..3).find(|&k| tri[k] != a && tri[k] != b).unwrap_or(0);
            w += half_cots[t as usize][k];
        }
        for (i, j) in [(a, b), (b, a)] {
            let at = &mut fill[i as usize];
            cols[*at] = j;
            weights[*at] = w;
            *at += 1;
        }
    });
    CotMatrix {
        offsets,
        cols,
        weights,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The per-triangle scatter into the vertex graph's rows (the implementation before
    /// the buckets): the reference.
    fn by_scatter(mesh: &Mesh) -> CotMatrix {
        let g = mesh_io::VertexGraph::new(mesh);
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

    fn assert_same_bits(a: &CotMatrix, b: &CotMatrix) {
        assert_eq!(a.offsets, b.offsets);
        assert_eq!(a.cols, b.cols);
        assert!(a
            .weights
            .iter()
            .zip(&b.weights)
            .all(|(x, y)| x.to_bits() == y.to_bits()));
    }

    /// The buckets give the scatter's pattern and weights bit for bit: on a jittered
    /// sphere (every weight a sum of two terms in triangle order), and on a cylinder with
    /// holes, a non-manifold fin (an edge of three triangles), triangles with a repeated
    /// vertex (their edge in the pattern, nothing added), a duplicate triangle, a needle
    /// and an unused vertex.
    #[test]
    fn buckets_give_the_scatters_bits() {
        let mut m = crate::shapes::icosphere(1.0, 3).unwrap();
        for (i, v) in m.vertices.iter_mut().enumerate() {
            let s = 1.0 + 0.1 * ((i * 7919 % 101) as f64 / 101.0 - 0.5);
            *v = v.map(|x| x * s);
        }
        assert_same_bits(&cotmatrix(&m), &by_scatter(&m));
        let mut m = crate::shapes::cylinder(1.0, 2.0, 24, 9).unwrap();
        m.triangles.retain(|t| t[0] % 7 != 3);
        let t0 = m.triangles[10];
        let fin = m.vertices.len() as u32;
        m.vertices.push([5.0, 5.0, 5.0]);
        m.vertices.push([6.0, 5.0, 5.0]); // unused
        m.vertices.push([0.0, 0.0, 1e-9]); // a needle's tip
        m.triangles.push([t0[0], t0[1], fin]);
        m.triangles.push([t0[2], t0[2], fin]);
        m.triangles.push([fin, t0[1], fin]);
        m.triangles.push(m.triangles[3]);
        m.triangles.push([t0[0], fin + 2, t0[1]]);
        let nt = m.triangles.len();
        m.source_face = (0..nt as u32).collect();
        m.n_input_faces = nt;
        let w = cotmatrix(&m);
        assert_same_bits(&w, &by_scatter(&m));
        // the fin's vertex: its edge to t0[2] only from the repeated-vertex triangle
        assert_eq!(w.weight(fin as usize, t0[2] as usize), 0.0);
        assert!(w.weight(t0[0] as usize, t0[1] as usize) != 0.0);
    }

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
