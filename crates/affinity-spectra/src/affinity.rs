//! The SMCMR affinity matrix, paper eq. (2.1)-(2.2): a graph Laplacian on the mesh's
//! vertex graph with curvature-aware weights.
//!
//! `L_ij = -s_ij` for neighbours `i != j`, `L_ii = sum_j s_ij`, where
//!
//! `w_ij = a_j / #N(X_i) * exp(-|h_i - h_j|^2 / (2 sigma^2))`, `s_ij = (w_ij + w_ji) / 2`,
//!
//! `a_j = max(|N_tri(X_j)| / mean_k |N_tri(X_k)|, AREA_FLOOR)` (the total area of the
//! triangles around `X_j`, [`mesh_io::vertex_areas`], divided by its mean so the weights
//! are scale-free, and raised to at least [`AREA_FLOOR`] = 0.1),
//! `#N(X_i)` the number of neighbours of `X_i`, and `h` the curvature made robust and
//! scale-free in three steps:
//!
//! 1. `H~ = patch_mean_curvature(H)`: a vertex with less than the mean vertex area
//!    ([`PATCH_AREA`] = 1) takes the area-weighted mean curvature of its smallest ring
//!    neighbourhood reaching that area ([`crate::patch_curvature`]);
//! 2. `despike(H~)`: two selective one-ring median passes on spikes only
//!    ([`crate::despike()`]);
//! 3. `h = clamp(despike(H~) / q, -1, 1)` with `q` the 95th percentile of `|H~|`, taken
//!    *before* the despike and used for its spike test too
//!    ([`crate::normalize::curvature_scale`], [`crate::normalize::normalize_curvature_by`]).
//!
//! The paper's `w_ij` is not symmetric (`a_j / #N(X_i) != a_i / #N(X_j)`) although it
//! states that the matrix is symmetric positive semi-definite; the arithmetic mean
//! `s_ij` restores symmetry, and with `s_ij >= 0` and zero row sums `L` is a weighted
//! graph Laplacian, hence symmetric positive semi-definite with one zero eigenvalue per
//! connected component of the positive-weight graph.
//!
//! Why the floor, the patch and the fixed scale: the smallest eigenvectors must not be
//! modes on a few vertices (they carry no part structure and waste solver channels). A
//! cluster of vertices becomes such a mode when every edge leaving it has a tiny weight,
//! which the paper's formula allows in three ways, each seen on the Princeton benchmark:
//! - a patch of tiny triangles has tiny `a_j` on all its edges (meshes 257, 393: relative
//!   areas 0.001 to 0.009); the floor bounds the area factor;
//! - on such a patch the cotangent curvature, an integrated curvature divided by a tiny
//!   area, is noise of alternating sign up to 15 `q` (meshes 282, 287, 291), and the
//!   clipped differences reach 2 on every edge around it; the patch mean measures it at
//!   the scale of an average vertex instead;
//! - on mostly flat CAD-like meshes the despike removes the sharp-edge values, and a
//!   percentile taken after it fell to the noise level of the flat faces (mesh 329: from
//!   23.5 to 0.014), stretching that noise to `+-1` (meshes 321, 329: single-vertex
//!   modes on flat faces).
//!
//! Measured over all 304 shipped meshes x 15 eigenvectors (participation ratio `PR`;
//! `PR * n` is the effective number of vertices a vector lives on;
//! `benches/localisation.sh`) and on the tuning quarter (ids = 1 mod 4, spectral mode,
//! defaults, `smcmr run` with `subset = "1/4"`):
//!
//! | h pipeline | meshes with PR < 0.01 | with PR * n < 20 | smallest PR * n | quarter 1-RI / HD |
//! |---|---|---|---|---|
//! | despike, then percentile of the despiked H (before) | 34 | 30 | 1.0 | 0.1896 / 0.1858 |
//! | fixed scale | 22 | 18 | 1.0 | 0.1928 / 0.1879 |
//! | fixed scale + area floor 0.1 | 11 | 8 | 1.0 | 0.1920 / 0.1886 |
//! | fixed scale + patch mean, no floor | 11 | 8 | 1.1 | |
//! | fixed scale + area floor + patch mean (now) | 3 | 0 | 57 | 0.1922 / 0.1867 |
//!
//! The three meshes left below PR 0.01 have modes on 97 to 111 vertices (0.3 % of the
//! area): a hand on the human meshes 6 and 19, a real part; two small patches between
//! the legs of armadillo 287. The quarter's 1-RI rose by 0.003 mostly through one mesh (329, K = 3: 0.126
//! with the single-vertex modes, two segments, and 0.392 without, three segments).

use crate::despike::despike;
use crate::error::Error;
use crate::normalize::{curvature_scale, normalize_curvature_by};
use crate::patch_curvature::patch_mean_curvature;
use crate::symcsr::SymCsr;
use mesh_io::{vertex_areas, Mesh, VertexGraph};

/// Lower bound of the relative vertex area `a_j` in the weights (see the module
/// documentation).
pub const AREA_FLOOR: f64 = 0.1;

/// Smallest relative area (in units of the mean vertex area) of the patch over which a
/// vertex's curvature is measured, [`patch_mean_curvature`].
pub const PATCH_AREA: f64 = 1.0;

/// Default Gaussian width `sigma` of the curvature affinity.
pub const DEFAULT_SIGMA: f64 = 0.5;

/// Builds the affinity matrix `L` (see the module documentation) of `mesh` from its
/// per-vertex mean curvature `h` (any units; despiked with [`despike`] and normalised
/// with [`normalize_curvature_by`] by the scale of the raw `h` here) and the Gaussian width `sigma` (dimensionless, in `(0, 1]`,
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
    let rel: Vec<f64> = areas.iter().map(|x| x / mean_area).collect();
    let a: Vec<f64> = rel.iter().map(|x| x.max(AREA_FLOOR)).collect();
    let g = VertexGraph::new(mesh);
    // one scale, of the raw curvature, for the spike test and the normalisation
    let hp = patch_mean_curvature(&g, &rel, h, PATCH_AREA);
    let q = curvature_scale(&hp);
    let hn = normalize_curvature_by(&despike(&g, &hp, q), q);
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
    use crate::normalize::curvature_scale;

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

    /// `-L_ij` for flat curvature (every Gaussian factor 1): the symmetrised area weight
    /// with the area floor.
    fn flat_weight(m: &Mesh, g: &VertexGraph, i: usize, j: usize) -> f64 {
        let va = vertex_areas(m);
        let mean = va.iter().sum::<f64>() / va.len() as f64;
        let a = |k: usize| (va[k] / mean).max(AREA_FLOOR);
        0.5 * (a(j) / g.degree(i) as f64 + a(i) / g.degree(j) as f64)
    }

    #[test]
    fn tiny_vertex_areas_are_floored() {
        // shrink the 5 x 5 block of vertices around the centre of a flat grid towards
        // the centre: its triangles get relative areas far below the floor
        let mut m = curvature::shapes::plane_grid(8, 1.0).unwrap();
        let c = m.vertices[4 * 9 + 4];
        for jj in 2..=6 {
            for ii in 2..=6 {
                let p = &mut m.vertices[jj * 9 + ii];
                *p = [0, 1, 2].map(|k| c[k] + 0.02 * (p[k] - c[k]));
            }
        }
        let va = vertex_areas(&m);
        let mean = va.iter().sum::<f64>() / va.len() as f64;
        assert!(va[4 * 9 + 4] / mean < 0.01);
        let l = affinity_matrix(&m, &vec![0.0; m.n_vertices()], 0.5).unwrap();
        let g = VertexGraph::new(&m);
        for i in 0..m.n_vertices() {
            for &j in g.neighbors(i) {
                let w = flat_weight(&m, &g, i, j as usize);
                assert!(
                    (l.get(i, j as usize).unwrap() + w).abs() < 1e-14,
                    "({i}, {j})"
                );
            }
        }
        // an edge inside the block: both ends below the floor, so the weight is
        // AREA_FLOOR / 2 * (1 / deg i + 1 / deg j), not the paper's near-zero value
        let (i, j) = (4 * 9 + 4, 4 * 9 + 5);
        assert!(va[j] / mean < AREA_FLOOR);
        let w = 0.5 * AREA_FLOOR * (1.0 / g.degree(i) as f64 + 1.0 / g.degree(j) as f64);
        assert!((l.get(i, j).unwrap() + w).abs() < 1e-15);
    }

    #[test]
    fn the_curvature_scale_is_taken_before_the_despike() {
        // flat faces with curvature noise of +-1e-3 and 8 isolated sharp vertices (10 %,
        // above the 95th percentile): the despike removes the sharp values, and the scale
        // must stay theirs (10), not fall to the noise, which would stretch the noise to
        // +-1 and give the flat edges Gaussian factors down to exp(-8)
        let m = curvature::shapes::plane_grid(8, 1.0).unwrap();
        let n = m.n_vertices();
        let mut h: Vec<f64> = (0..n)
            .map(|i| {
                if (i * 7 + i / 9) % 2 == 0 {
                    1e-3
                } else {
                    -1e-3
                }
            })
            .collect();
        let spikes = [20, 24, 38, 42, 56, 60, 30, 50];
        for &s in &spikes {
            h[s] = 10.0;
        }
        assert_eq!(curvature_scale(&h), 10.0);
        let l = affinity_matrix(&m, &h, 0.5).unwrap();
        let g = VertexGraph::new(&m);
        let mut worst: f64 = 1.0;
        for i in 0..n {
            for &j in g.neighbors(i) {
                let gauss = -l.get(i, j as usize).unwrap() / flat_weight(&m, &g, i, j as usize);
                worst = worst.min(gauss);
            }
        }
        // noise differences <= 2e-3 / 10 = 2e-4 -> factors >= exp(-2 * 4e-8)
        assert!(worst > 1.0 - 1e-6, "{worst}");
    }
}
