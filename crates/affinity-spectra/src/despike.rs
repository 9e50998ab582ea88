//! Selective one-ring median filter of per-vertex curvature, removing isolated curvature
//! spikes but keeping crease lines.
//!
//! One pass: a *spike* (a vertex with fewer than two neighbours within
//! [`SPIKE_TOL`]` * q` of its own value, `q` the 95th percentile of the raw `|H|`) takes
//! `median { H_j : j = i or j a neighbour of i }` (Tukey's running median on the vertex
//! graph); every other vertex keeps its value. [`despike`] applies [`DESPIKE_PASSES`] = 2
//! passes. Measured on the quarter of the benchmark with ids = 1 mod 4 (76 meshes), spectral
//! mode, d = 8: no filter leaves localised eigenvectors (participation ratio < 0.01) on 18
//! meshes and scores 1-RI 0.1871; the plain median on every vertex leaves 3 and scores 0.1923
//! (it erases the one-vertex-wide concave creases that mark part boundaries, e.g. the
//! necks of the embedded snowman); this selective filter leaves 5 and scores 0.1892. On the Princeton benchmark, meshes with tiny or needle triangles
//! (e.g. mesh 281, areas down to 2.6e-9) have vertices whose cotangent mean curvature is a
//! spike of the opposite sign to all their neighbours; even after
//! [`crate::normalize_curvature`] clips to `[-1, 1]`, each of their edges keeps only a
//! Gaussian factor `exp(-2 / sigma^2)` (3.4e-4 for sigma = 0.5), and the smallest
//! eigenvectors of the affinity matrix become single-vertex modes. A median over the
//! closed one-ring removes any cluster holding fewer than half of a one-ring's values
//! while keeping curvature steps between regions (median filters preserve edges).
//!
//! Why two passes: on patches of alternating-sign noise (mesh 281) one pass can leave a
//! vertex whose median has the opposite sign of all its neighbours' medians; measured on
//! mesh 281, one pass still gives single-vertex eigenvectors (participation ratio 3e-5),
//! two passes give a smallest participation ratio of 0.065 (meshes 1 and 341: 0.074 and
//! 0.140, unchanged by the second pass).

/// Number of one-ring median passes applied by [`despike`].
pub const DESPIKE_PASSES: usize = 2;

use mesh_io::VertexGraph;

/// Relative tolerance of the spike test of [`despike`]: neighbours within
/// `SPIKE_TOL * scale` count as similar (`scale` = the 95th percentile of the raw `|h|`).
pub const SPIKE_TOL: f64 = 0.25;

/// [`DESPIKE_PASSES`] passes of the selective one-ring median of `h` on the vertex graph
/// `g`: in each pass every *spike* (see below) takes the median of its own value and its
/// neighbours' values (for an even count, the mean of the two middle values); every other
/// vertex, and every vertex with fewer than two neighbours, keeps its value.
///
/// Vertex `i` is a spike when fewer than two of its neighbours are within
/// `SPIKE_TOL * scale` of `h_i`; a ridge or crease line (a curvature extremum one vertex
/// wide, typical of part boundaries) has two neighbours along the line and keeps its
/// value, which a plain median filter would erase. `scale` (same units as `h`) is fixed
/// for all passes; [`crate::affinity_matrix`] passes
/// [`crate::normalize::curvature_scale`] of the raw curvature. (Taking it afresh from
/// each pass's input, as an earlier version did, lets it collapse to the noise level of
/// the flat faces on CAD-like meshes once the first pass has removed the edge values, so
/// that the second pass treats that noise as spikes.)
///
/// Input: `h` of length `g.n_vertices()` in any units; output: same length and units.
/// Entries of `g` beyond `h.len()` are ignored (a shorter `h` gives a shorter output).
/// Non-finite values sort by [`f64::total_cmp`] and so cannot become a median unless they
/// dominate the ring. Never fails; O(sum of degree log degree).
pub fn despike(g: &VertexGraph, h: &[f64], scale: f64) -> Vec<f64> {
    let tol = SPIKE_TOL * scale;
    let mut x = h.to_vec();
    for _ in 0..DESPIKE_PASSES {
        x = median_pass(g, &x, tol);
    }
    x
}

/// One pass of the selective one-ring median of [`despike`], with the absolute
/// similarity tolerance `tol` (units of `h`).
fn median_pass(g: &VertexGraph, h: &[f64], tol: f64) -> Vec<f64> {
    let mut ring = Vec::new();
    (0..h.len().min(g.n_vertices()))
        .map(|i| {
            let similar = g
                .neighbors(i)
                .iter()
                .filter_map(|&j| h.get(j as usize))
                .filter(|&&x| (x - h[i]).abs() <= tol)
                .count();
            if similar >= 2 || g.degree(i) < 2 {
                return h[i];
            }
            ring.clear();
            ring.push(h[i]);
            ring.extend(
                g.neighbors(i)
                    .iter()
                    .filter_map(|&j| h.get(j as usize).copied()),
            );
            ring.sort_unstable_by(f64::total_cmp);
            let m = ring.len();
            if m % 2 == 1 {
                ring[m / 2]
            } else {
                0.5 * (ring[m / 2 - 1] + ring[m / 2])
            }
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::normalize::curvature_scale;
    use mesh_io::Mesh;

    #[test]
    fn removes_a_spike_and_keeps_a_step() {
        // a fan of 6 triangles around vertex 0, plus a far triangle
        let mut v = vec![[0.0, 0.0, 0.0]];
        for k in 0..6 {
            let a = k as f64 * std::f64::consts::PI / 3.0;
            v.push([a.cos(), a.sin(), 0.0]);
        }
        let t: Vec<[u32; 3]> = (0..6).map(|k| [0, 1 + k, 1 + (k + 1) % 6]).collect();
        let m = Mesh::from_triangles(v, t).unwrap();
        let g = VertexGraph::new(&m);
        let mut h = vec![1.0; 7];
        h[0] = -50.0;
        let d = median_pass(&g, &h, SPIKE_TOL * curvature_scale(&h));
        assert_eq!(d[0], 1.0);
        // rim vertex 1: ring {1, 0, 2, 6} -> values {1, -50, 1, 1} -> median 1
        assert_eq!(d[1], 1.0);
        assert_eq!(despike(&g, &h, curvature_scale(&h)), vec![1.0; 7]);
        // a straight step across a grid is a root signal: left untouched by both passes
        let grid = curvature::shapes::plane_grid(8, 1.0).unwrap();
        let g = VertexGraph::new(&grid);
        let h: Vec<f64> = grid
            .vertices
            .iter()
            .map(|p| if p[0] < 0.45 { -3.0 } else { 5.0 })
            .collect();
        assert_eq!(despike(&g, &h, curvature_scale(&h)), h);
        // a two-vertex blob inside the grid is removed
        let mut h = vec![0.0; grid.n_vertices()];
        h[4 * 9 + 4] = 7.0;
        h[4 * 9 + 5] = 7.0;
        assert!(despike(&g, &h, curvature_scale(&h))
            .iter()
            .all(|x| *x == 0.0));
        // a one-vertex-wide crease line (a part boundary) survives, although a plain
        // one-ring median would erase it: every line vertex has two similar neighbours
        let h: Vec<f64> = grid
            .vertices
            .iter()
            .map(|p| if (p[0] - 0.5).abs() < 1e-9 { -5.0 } else { 0.0 })
            .collect();
        assert_eq!(h.iter().filter(|x| **x < 0.0).count(), 9);
        // (an open line's end vertex has one similar neighbour, so each pass erodes one
        // vertex at each end; closed crease loops, around a neck, keep every vertex)
        let d = despike(&g, &h, curvature_scale(&h));
        let kept = d.iter().filter(|x| **x < 0.0).count();
        assert_eq!(kept, 5, "{d:?}");
        assert_eq!(
            median_pass(&g, &h, SPIKE_TOL * curvature_scale(&h))
                .iter()
                .filter(|x| **x < 0.0)
                .count(),
            7
        );
    }
}
