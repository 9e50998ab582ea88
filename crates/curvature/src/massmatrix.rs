//! Mixed Voronoi vertex areas (Meyer, Desbrun, Schroeder & Barr 2003, section 3.3,
//! figure 4 "A_Mixed").
//!
//! For a non-obtuse triangle the area of vertex `P` is its Voronoi region
//! `1/8 (|PR|^2 cot Q + |PQ|^2 cot R)`; for an obtuse triangle the vertex at the obtuse
//! angle gets half the triangle area and the two others a quarter each. The areas of a
//! mesh's vertices sum to the mesh's total area.

use mesh_io::vec3::{cross, dot, norm, sub};
use mesh_io::Mesh;

/// Mixed Voronoi area `A_i` of every vertex, in squared mesh units (length = #vertices).
///
/// Zero-area triangles (and triangles with a repeated vertex index) contribute nothing;
/// a vertex used by no triangle of positive area gets 0. Each Voronoi contribution is
/// clamped to `[0, triangle area]`, so the result is finite and non-negative for every
/// valid mesh. Never fails; O(#triangles).
pub fn mixed_voronoi_areas(mesh: &Mesh) -> Vec<f64> {
    let mut out = vec![0.0f64; mesh.n_vertices()];
    for t in &mesh.triangles {
        if t[0] == t[1] || t[1] == t[2] || t[0] == t[2] {
            continue;
        }
        let p = t.map(|i| mesh.vertices[i as usize]);
        let twice = norm(cross(sub(p[1], p[0]), sub(p[2], p[0])));
        let area = 0.5 * twice;
        if !(area.is_finite() && area > 0.0) {
            continue;
        }
        // corner dot products: d[k] = (p[k+1]-p[k]) . (p[k+2]-p[k])
        let e = |a: usize, b: usize| sub(p[b], p[a]);
        let d = [0, 1, 2].map(|k| dot(e(k, (k + 1) % 3), e(k, (k + 2) % 3)));
        if let Some(obtuse) = (0..3).find(|&k| d[k] < 0.0) {
            for k in 0..3 {
                out[t[k] as usize] += if k == obtuse { 0.5 * area } else { 0.25 * area };
            }
        } else {
            // cot of corner k = d[k] / (2 area)
            let cot = d.map(|x| x / twice);
            for k in 0..3 {
                let (a, b) = ((k + 1) % 3, (k + 2) % 3);
                let la = dot(e(k, a), e(k, a));
                let lb = dot(e(k, b), e(k, b));
                // |P p_a|^2 cot(angle at p_b) + |P p_b|^2 cot(angle at p_a)
                let v = (la * cot[b] + lb * cot[a]) / 8.0;
                out[t[k] as usize] += if v.is_finite() {
                    v.clamp(0.0, area)
                } else {
                    area / 3.0
                };
            }
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn equilateral_thirds_and_obtuse_split() {
        let s = 3f64.sqrt() / 2.0;
        let m = Mesh::from_triangles(
            vec![[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.5, s, 0.0]],
            vec![[0, 1, 2]],
        )
        .unwrap();
        let a = mixed_voronoi_areas(&m);
        let total = s / 2.0;
        for x in &a {
            assert!((x - total / 3.0).abs() < 1e-14);
        }
        // obtuse at vertex 2
        let m = Mesh::from_triangles(
            vec![[0.0, 0.0, 0.0], [2.0, 0.0, 0.0], [1.0, 0.2, 0.0]],
            vec![[0, 1, 2]],
        )
        .unwrap();
        let a = mixed_voronoi_areas(&m);
        assert!(
            (a[2] - 0.1).abs() < 1e-14
                && (a[0] - 0.05).abs() < 1e-14
                && (a[1] - 0.05).abs() < 1e-14
        );
        // right triangle: Voronoi of hypotenuse midpoint circumcentre; legs 1,1, area 1/2
        let m = Mesh::from_triangles(
            vec![[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]],
            vec![[0, 1, 2]],
        )
        .unwrap();
        let a = mixed_voronoi_areas(&m);
        assert!(
            (a[0] - 0.25).abs() < 1e-14
                && (a[1] - 0.125).abs() < 1e-14
                && (a[2] - 0.125).abs() < 1e-14
        );
    }
}
