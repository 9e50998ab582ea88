//! Mean curvature measured over a patch of at least a given area, for vertices whose own
//! one-ring is too small to carry a reliable cotangent curvature.
//!
//! The cotangent mean curvature of a vertex is its integrated curvature divided by its
//! area; on a patch of tiny triangles (finely or badly tessellated detail: on benchmark
//! meshes 282, 287 and 291 clusters of 6 to 9 vertices with areas of 0.003 to 0.1 of the
//! mean) the quotient is noise of alternating sign up to 15 times the 95th percentile of
//! `|H|`, so the despike filter cannot tell signal from noise there, and the cluster ends
//! up cut off in the affinity graph (a localised eigenvector with eigenvalue ~3e-5).
//!
//! For such a vertex `i` (relative area `a_i < min_area`) the curvature is instead the
//! area-weighted mean over the smallest ring neighbourhood `R_k(i)` (vertices within `k`
//! edges) whose total relative area reaches `min_area`:
//!
//! `H~_i = sum_{j in R_k(i)} a_j H_j / sum_{j in R_k(i)} a_j`,
//!
//! i.e. the integrated curvature of the patch divided by its area: the same estimator at
//! the scale of a larger patch. Vertices with `a_i >= min_area` keep `H_i`.

use mesh_io::VertexGraph;

/// Replaces the curvature of every vertex with relative area `a[i] < min_area` by the
/// area-weighted mean of `h` over the smallest ring neighbourhood of `i` whose summed
/// relative area reaches `min_area` (see the module documentation); when the vertex's
/// whole connected component is smaller, over the whole component. Reads only the
/// original `h`, so the result does not depend on the vertex order.
///
/// Inputs: `g` the vertex graph, `a` per-vertex areas (any consistent unit; the benchmark
/// caller passes areas divided by their mean), `h` curvature (any units), both of length
/// `g.n_vertices()`; `min_area` in the units of `a`. Output: curvature in the units of `h`.
/// A vertex whose neighbourhood has zero total area keeps its value. Never fails;
/// O(n + the size of the small patches grown).
pub fn patch_mean_curvature(g: &VertexGraph, a: &[f64], h: &[f64], min_area: f64) -> Vec<f64> {
    let n = h.len().min(a.len()).min(g.n_vertices());
    let mut out = h.to_vec();
    let mut mark = vec![usize::MAX; n];
    let mut ring: Vec<usize> = Vec::new();
    let mut next: Vec<usize> = Vec::new();
    for i in 0..n {
        if a[i] >= min_area {
            continue;
        }
        mark[i] = i;
        ring.clear();
        ring.push(i);
        let (mut sa, mut sah) = (a[i], a[i] * h[i]);
        while sa < min_area && !ring.is_empty() {
            next.clear();
            for &u in &ring {
                for &j in g.neighbors(u) {
                    let j = j as usize;
                    if j < n && mark[j] != i {
                        mark[j] = i;
                        next.push(j);
                    }
                }
            }
            for &j in &next {
                sa += a[j];
                sah += a[j] * h[j];
            }
            std::mem::swap(&mut ring, &mut next);
        }
        if sa > 0.0 {
            out[i] = sah / sa;
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn small_vertices_take_the_patch_mean() {
        // path 0 - 1 - 2 - 3 - 4 as a strip of triangles is awkward; use a plane grid and
        // its real areas, then shrink some areas by hand
        let m = curvature::shapes::plane_grid(4, 1.0).unwrap();
        let g = VertexGraph::new(&m);
        let n = m.n_vertices();
        let mut a = vec![1.0; n];
        let h: Vec<f64> = (0..n).map(|i| i as f64).collect();
        // vertex 12 (the centre of the 5 x 5 grid) is tiny: its one-ring reaches 1.0
        a[12] = 0.01;
        let out = patch_mean_curvature(&g, &a, &h, 0.5);
        let nb = g.neighbors(12);
        let sa: f64 = 0.01 + nb.len() as f64;
        let sah: f64 = 0.01 * 12.0 + nb.iter().map(|&j| j as f64).sum::<f64>();
        assert!((out[12] - sah / sa).abs() < 1e-12);
        for i in (0..n).filter(|&i| i != 12) {
            assert_eq!(out[i], h[i]);
        }
        // a tiny vertex whose one-ring is tiny too needs the second ring
        let mut a2 = a.clone();
        for &j in nb {
            a2[j as usize] = 0.01;
        }
        let out = patch_mean_curvature(&g, &a2, &h, 0.5);
        let mut r2: Vec<usize> = nb
            .iter()
            .flat_map(|&j| g.neighbors(j as usize).iter().map(|&k| k as usize))
            .filter(|&k| k != 12 && !nb.contains(&(k as u32)))
            .collect();
        r2.sort_unstable();
        r2.dedup();
        let sa = 0.01 * (1 + nb.len()) as f64 + r2.len() as f64;
        let sah = 0.01 * (12.0 + nb.iter().map(|&j| j as f64).sum::<f64>())
            + r2.iter().map(|&k| k as f64).sum::<f64>();
        assert!(
            (out[12] - sah / sa).abs() < 1e-12,
            "{} vs {}",
            out[12],
            sah / sa
        );
        // the ring vertices (tiny too) are evaluated from the original h, not from out
        let j = nb[0] as usize;
        assert!(out[j] != h[j]);
        // min_area 0 changes nothing; a component smaller than min_area averages whole
        assert_eq!(patch_mean_curvature(&g, &a2, &h, 0.0), h);
        let all = patch_mean_curvature(&g, &vec![0.01; n], &h, 1e9);
        let mean = h.iter().sum::<f64>() / n as f64;
        assert!(all.iter().all(|x| (x - mean).abs() < 1e-9));
    }
}
