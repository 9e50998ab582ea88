//! The embedded default mesh: a procedurally generated snowman (three balls of radii 1.0,
//! 0.75 and 0.5 stacked along y, the benchmark's up axis, joined at creased necks), a closed genus-0 surface of
//! revolution with 3 natural parts. Generated, never downloaded.

use mesh_io::Mesh;

/// Profile radius at height z: the largest of the three balls' cross-section radii.
fn profile(z: f64) -> f64 {
    const BALLS: [(f64, f64); 3] = [(0.0, 1.0), (1.45, 0.75), (2.5, 0.5)];
    BALLS
        .iter()
        .map(|&(c, r)| (r * r - (z - c) * (z - c)).max(0.0).sqrt())
        .fold(0.0, f64::max)
}

/// The snowman with `rings` latitude rings and `around` points per ring
/// (defaults 96 x 64: 6,146 vertices, 12,288 triangles). Outward-oriented.
pub fn snowman(rings: usize, around: usize) -> Mesh {
    let (z0, z1) = (-1.0, 3.0);
    let mut v = vec![[0.0, z0, 0.0]];
    for i in 1..rings {
        // cosine spacing: denser near the poles, where the profile changes fastest
        let s = i as f64 / rings as f64;
        let z = z0 + (z1 - z0) * (1.0 - (std::f64::consts::PI * s).cos()) / 2.0;
        let r = profile(z);
        for j in 0..around {
            let a = 2.0 * std::f64::consts::PI * j as f64 / around as f64;
            v.push([r * a.cos(), z, -r * a.sin()]);
        }
    }
    v.push([0.0, z1, 0.0]);
    let top = (v.len() - 1) as u32;
    let ring = |i: usize, j: usize| (1 + (i - 1) * around + j % around) as u32;
    let mut t = Vec::new();
    for j in 0..around {
        t.push([0, ring(1, j + 1), ring(1, j)]);
    }
    for i in 1..rings - 1 {
        for j in 0..around {
            t.push([ring(i, j), ring(i, j + 1), ring(i + 1, j + 1)]);
            t.push([ring(i, j), ring(i + 1, j + 1), ring(i + 1, j)]);
        }
    }
    for j in 0..around {
        t.push([ring(rings - 1, j), ring(rings - 1, j + 1), top]);
    }
    let n = t.len();
    Mesh {
        vertices: v,
        triangles: t,
        source_face: (0..n as u32).collect(),
        n_input_faces: n,
    }
}

/// The default embedded mesh and its natural part count.
pub fn default_mesh() -> (Mesh, usize) {
    (snowman(96, 64), 3)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn snowman_is_a_clean_closed_outward_surface() {
        let (m, k) = default_mesh();
        assert_eq!(k, 3);
        let r = mesh_io::report::report(&m);
        assert!(r.is_clean(), "{r}");
        // outward: the signed volume is positive and near the balls' union volume
        let vol: f64 = m
            .triangles
            .iter()
            .map(|t| {
                let [a, b, c] = t.map(|i| m.vertices[i as usize]);
                (a[0] * (b[1] * c[2] - b[2] * c[1]) - a[1] * (b[0] * c[2] - b[2] * c[0])
                    + a[2] * (b[0] * c[1] - b[1] * c[0]))
                    / 6.0
            })
            .sum();
        let balls = 4.0 / 3.0 * std::f64::consts::PI * (1.0f64 + 0.421875 + 0.125);
        assert!(vol > 0.8 * balls && vol < balls, "volume {vol} vs {balls}");
    }
}
