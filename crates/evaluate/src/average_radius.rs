//! Average radius of a surface, the Cut Discrepancy's normaliser.

use mesh_io::Mesh;

/// Average radius `R = sum_f a(f) |c(f) - c| / A`, with `c(f)` the centroid of triangle `f`,
/// `a(f)` its area and `c = sum_f a(f) c(f) / A` the area-weighted surface centroid (gaps'
/// `R3Mesh::AverageRadius`, used by the Princeton benchmark). Mesh units; 0 for a mesh of
/// zero total area.
pub fn average_radius(mesh: &Mesh, areas: &[f64]) -> f64 {
    let cent: Vec<[f64; 3]> = mesh
        .triangles
        .iter()
        .map(|t| {
            let [a, b, c] = t.map(|i| mesh.vertices[i as usize]);
            [
                (a[0] + b[0] + c[0]) / 3.0,
                (a[1] + b[1] + c[1]) / 3.0,
                (a[2] + b[2] + c[2]) / 3.0,
            ]
        })
        .collect();
    let total: f64 = areas.iter().sum();
    if total <= 0.0 || total.is_nan() {
        return 0.0;
    }
    let mut c = [0.0; 3];
    for (p, &a) in cent.iter().zip(areas) {
        for k in 0..3 {
            c[k] += p[k] * a;
        }
    }
    let c = c.map(|x| x / total);
    let s: f64 = cent
        .iter()
        .zip(areas)
        .map(|(p, &a)| {
            a * ((p[0] - c[0]).powi(2) + (p[1] - c[1]).powi(2) + (p[2] - c[2]).powi(2)).sqrt()
        })
        .sum();
    s / total
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn two_equal_triangles_symmetric_about_origin() {
        // Two congruent triangles with centroids at (+-2, 0, 0): R = 2.
        let m = Mesh::from_triangles(
            vec![
                [1.0, -1.0, 0.0],
                [4.0, 0.0, 0.0],
                [1.0, 1.0, 0.0],
                [-1.0, -1.0, 0.0],
                [-1.0, 1.0, 0.0],
                [-4.0, 0.0, 0.0],
            ],
            vec![[0, 1, 2], [3, 4, 5]],
        )
        .unwrap();
        let a = mesh_io::face_areas(&m);
        assert!((average_radius(&m, &a) - 2.0).abs() < 1e-14);
    }
}
