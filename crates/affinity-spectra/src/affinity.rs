//! The SMCMR affinity matrix, paper eq. (2.1)-(2.2): a graph Laplacian on the mesh's
//! vertex graph with curvature-aware weights.
//!
//! `L_ij = -s_ij` for neighbours `i != j`, `L_ii = sum_j s_ij`, where
//!
//! `w_ij = a_j / #N(X_i) * exp(-|h_i - h_j|^2 / (2 sigma^2))`, `s_ij = (w_ij + w_ji) / 2`,
//!
//! `a_j = |N_tri(X_j)| / mean_k |N_tri(X_k)|` (the total area of the triangles around
//! `X_j`, [`mesh_io::vertex_areas`], divided by its mean so the weights are scale-free),
//! `#N(X_i)` the number of neighbours of `X_i`, and `h = normalize_curvature(despike(H))`
//! (two selective one-ring median passes on spikes only, [`crate::despike()`], then percentile scaling and clipping to
//! `[-1, 1]`, [`crate::normalize_curvature`]).
//!
//! The paper's `w_ij` is not symmetric (`a_j / #N(X_i) != a_i / #N(X_j)`) although it
//! states that the matrix is symmetric positive semi-definite; the arithmetic mean
//! `s_ij` restores symmetry, and with `s_ij >= 0` and zero row sums `L` is a weighted
//! graph Laplacian, hence symmetric positive semi-definite with one zero eigenvalue per
//! connected component of the positive-weight graph.

use crate::despike::despike;
use crate::error::Error;
use crate::normalize::normalize_curvature;
use crate::symcsr::SymCsr;
use mesh_io::{vertex_areas, Mesh, VertexGraph};

/// Default Gaussian width `sigma` of the curvature affinity.
pub const DEFAULT_SIGMA: f64 = 0.5;

/// Builds the affinity matrix `L` (see the module documentation) of `mesh` from its
/// per-vertex mean curvature `h` (any units; despiked with [`despike`] and normalised
/// with [`normalize_curvature`] here) and the Gaussian width `sigma` (dimensionless, in `(0, 1]`,
/// default [`DEFAULT_SIGMA`]).
///
/// Output: `n x n` [`SymCsr`] (n = #vertices) on the vertex-graph pattern plus the full
/// diagonal, dimensionless (weights are O(1/degree)). Isolated vertices get an empty
/// row except a zero diagonal.
///
/// # Errors
/// [`Error::Invalid`] when `h.len() != #vertices`, an `h` entry is not finite, `sigma`
/// is outside `(0, 1]`, the mesh has no vertices, or its total triangle area is zero.
pub fn affinity_matrix(mesh: &Mesh, h: &[f64], sigma: f64) -> Result<SymCsr, Error> {
    let n = mesh.n_vertices();
    if n == 0 {
        return Err(Error::invalid("mesh has no vertices"));
    }
    if h.len() != n {
        return Err(Error::invalid(format!(
            "curvature has {} values for {n} vertices",
            h.len()
        )));
    }
    if let Some(i) = h.iter().position(|x| !x.is_finite()) {
        return Err(Error::invalid(format!(
            "curvature at vertex {i} is not finite"
        )));
    }
    if !(sigma > 0.0 && sigma <= 1.0) {
        return Err(Error::invalid(format!(
            "sigma must be in (0, 1], got {sigma}"
        )));
    }
    let areas = vertex_areas(mesh);
    let mean_area = areas.iter().sum::<f64>() / n as f64;
    if !(mean_area > 0.0 && mean_area.is_finite()) {
        return Err(Error::invalid("mesh has zero (or non-finite) total area"));
    }
    let a: Vec<f64> = areas.iter().map(|x| x / mean_area).collect();
    let g = VertexGraph::new(mesh);
    let hn = normalize_curvature(&despike(&g, h));
    let inv_two_s2 = 1.0 / (2.0 * sigma * sigma);
    let directed = |i: usize, j: usize| {
        let d = hn[i] - hn[j];
        a[j] / g.degree(i) as f64 * (-d * d * inv_two_s2).exp()
    };
    let mut offsets = Vec::with_capacity(n + 1);
    let mut cols = Vec::with_capacity(g.neighbors.len() + n);
    let mut vals = Vec::with_capacity(g.neighbors.len() + n);
    offsets.push(0);
    for i in 0..n {
        let nb = g.neighbors(i);
        let split = nb.partition_point(|&j| (j as usize) < i);
        let diag_pos = vals.len() + split;
        let mut diag = 0.0;
        for (k, &j) in nb.iter().enumerate() {
            if k == split {
                cols.push(i as u32);
                vals.push(0.0);
            }
            let j = j as usize;
            // floating-point addition commutes, so (i, j) and (j, i) get identical values
            let s = 0.5 * (directed(i, j) + directed(j, i));
            cols.push(j as u32);
            vals.push(-s);
            diag += s;
        }
        if split == nb.len() {
            cols.push(i as u32);
            vals.push(0.0);
        }
        vals[diag_pos] = diag;
        offsets.push(cols.len());
    }
    SymCsr::new(n, offsets, cols, vals)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn step_curvature_closed_form() {
        // flat grid, curvature step between columns 3 and 4 (a root of the despike filter)
        let m = curvature::shapes::plane_grid(8, 2.0).unwrap();
        let h: Vec<f64> = m
            .vertices
            .iter()
            .map(|p| if p[0] < 0.9 { 0.0 } else { 4.0 })
            .collect();
        let sigma = 0.5;
        let l = affinity_matrix(&m, &h, sigma).unwrap();
        let g = VertexGraph::new(&m);
        let va = vertex_areas(&m);
        let mean = va.iter().sum::<f64>() / va.len() as f64;
        // normalised h is 0 / 1 (the 95th percentile of |h| is 4)
        let id = |i: usize, j: usize| j * 9 + i;
        for (i, j, gauss) in [
            (id(3, 4), id(4, 4), (-1.0 / (2.0 * sigma * sigma)).exp()),
            (id(4, 4), id(5, 4), 1.0),
            (id(2, 0), id(2, 1), 1.0),
        ] {
            let w = 0.5
                * (va[j] / mean / g.degree(i) as f64 + va[i] / mean / g.degree(j) as f64)
                * gauss;
            assert!((l.get(i, j).unwrap() + w).abs() < 1e-15, "({i}, {j})");
            assert_eq!(l.get(i, j), l.get(j, i));
        }
        for i in 0..l.n {
            let s: f64 = l.vals[l.offsets[i]..l.offsets[i + 1]].iter().sum();
            assert!(s.abs() < 1e-14);
            assert!(l.get(i, i).unwrap() > 0.0);
        }
        assert!(affinity_matrix(&m, &h, 0.0).is_err());
        assert!(affinity_matrix(&m, &h, 1.5).is_err());
        assert!(affinity_matrix(&m, &h[1..], 0.5).is_err());
        let mut bad = h.clone();
        bad[3] = f64::NAN;
        assert!(affinity_matrix(&m, &bad, 0.5).is_err());
        // scale-free: the same matrix for the mesh scaled by 10 (curvature / 10)
        let mut big = m.clone();
        big.vertices
            .iter_mut()
            .for_each(|p| *p = p.map(|x| 10.0 * x));
        let hb: Vec<f64> = h.iter().map(|x| x / 10.0).collect();
        let lb = affinity_matrix(&big, &hb, sigma).unwrap();
        assert!(l
            .vals
            .iter()
            .zip(&lb.vals)
            .all(|(a, b)| (a - b).abs() < 1e-12));
    }
}
