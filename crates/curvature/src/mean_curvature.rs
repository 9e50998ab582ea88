//! Signed mean curvature from the cotangent Laplace-Beltrami operator (Meyer, Desbrun,
//! Schroeder & Barr 2003, eq. 8):
//!
//! `K(X_i) = (L X)_i = 1/(2 A_i) sum_j (cot a_ij + cot b_ij)(X_j - X_i) = -2 H_i N_i`,
//!
//! so `H_i = -(L X)_i . N_i / 2`, with `A_i` the mixed Voronoi area and `N_i` the
//! area-weighted unit vertex normal ([`mesh_io::vertex_normals`]).
//!
//! Normalisation: the SMCMR paper (Huska et al., section 2) divides by `2 |N_tri(X_i)|`,
//! the full one-ring area, which is three times the vertex's own area and so yields `H/3`;
//! this module uses the mixed Voronoi area of Meyer et al. instead, which gives `H`
//! itself (`1/r` on a sphere of radius `r`).

use crate::boundary::boundary_vertices_from;
use crate::cotmatrix::cotmatrix_from;
use crate::massmatrix::mixed_voronoi_areas;
use mesh_io::vec3::dot;
use mesh_io::{vertex_normals, EdgeBuckets, Mesh, VertexGraph};

/// The mean curvature normal `(L X)_i = (1/A_i) sum_j w_ij (X_j - X_i)` of every vertex
/// (equal to `-2 H_i N_i` on a smooth surface), in 1/(mesh units); length = #vertices.
///
/// A vertex whose mixed Voronoi area is 0 (isolated, or only on zero-area triangles)
/// gets the zero vector. No boundary treatment is applied. Never fails.
pub fn mean_curvature_normal(mesh: &Mesh) -> Vec<[f64; 3]> {
    mean_curvature_normal_from(mesh, &EdgeBuckets::new(mesh))
}

/// [`mean_curvature_normal`] from the mesh's edge buckets.
fn mean_curvature_normal_from(mesh: &Mesh, buckets: &EdgeBuckets) -> Vec<[f64; 3]> {
    let w = cotmatrix_from(mesh, buckets);
    let area = mixed_voronoi_areas(mesh);
    let lx = w.apply3(&mesh.vertices);
    lx.into_iter()
        .zip(area)
        .map(|(v, a)| {
            let r = [v[0] / a, v[1] / a, v[2] / a];
            if a > 0.0 && r.iter().all(|x| x.is_finite()) {
                r
            } else {
                [0.0; 3]
            }
        })
        .collect()
}

/// Signed mean curvature `H_i = -(L X)_i . N_i / 2` per vertex, in 1/(mesh units);
/// length = #vertices. Positive on a convex surface whose triangles are oriented with
/// outward normals (a sphere of radius `r` gives `1/r`); the sign flips with the
/// orientation.
///
/// Special cases (never NaN or infinite):
/// - a vertex with zero mixed Voronoi area or a zero vertex normal gets 0;
/// - a boundary vertex (on an edge with one triangle) gets the mean of `H` over its
///   interior neighbours, or 0 when it has none, because the cotangent formula at a
///   boundary vertex measures the boundary's geodesic curvature rather than `H`.
///
/// Never fails; O(#triangles log degree).
pub fn mean_curvature(mesh: &Mesh) -> Vec<f64> {
    // one bucketing of the edges serves the cotangent weights and the boundary
    let buckets = EdgeBuckets::new(mesh);
    let lx = mean_curvature_normal_from(mesh, &buckets);
    let normals = vertex_normals(mesh);
    let boundary = boundary_vertices_from(mesh, &buckets);
    drop(buckets);
    let mut h: Vec<f64> = lx
        .iter()
        .zip(&normals)
        .zip(&boundary)
        .map(|((v, n), &b)| {
            let x = -0.5 * dot(*v, *n);
            if b || !x.is_finite() {
                0.0
            } else {
                x
            }
        })
        .collect();
    if boundary.iter().any(|&b| b) {
        let g = VertexGraph::new(mesh);
        let interior_h = h.clone();
        for (i, hi) in h.iter_mut().enumerate() {
            if !boundary[i] {
                continue;
            }
            let (mut s, mut c) = (0.0, 0usize);
            for &j in g.neighbors(i) {
                if !boundary[j as usize] {
                    s += interior_h[j as usize];
                    c += 1;
                }
            }
            *hi = if c > 0 { s / c as f64 } else { 0.0 };
        }
    }
    h
}
