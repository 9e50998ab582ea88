//! Ray directions in a cone around an axis, as CGAL's SDF computes them.
//!
//! Disk samples (CGAL 5.5.1 `Vogel_disk_sampling<Tuple, uniform = false>`, the default
//! sampler of `SDF_calculation`): for `i = 0..n`,
//! `R_i = i / n`, `Q_i = i (3 - sqrt 5) pi`, sample `(R_i cos Q_i, R_i sin Q_i)` with
//! weight one. The radius `i / n` (not `sqrt(i / n)`) concentrates samples near the centre, which is
//! how this sampler favours rays near the axis; CGAL's comment: "use uniform weights, since
//! we already give importance to locations that are close to center".
//!
//! Lifting (`SDF_calculation::calculate_sdf_value_of_point`): with `h = cone_angle / 2`,
//! unit axis `a` and the orthonormal basis `(b1, b2)` of the plane orthogonal to `a`
//! (CGAL's `Plane_3::base1()`, `base2() = a x base1()`, both normalised), the direction of
//! sample `(x, y)` is `cos(h) a + sin(h) (x b1 + y b2)`, normalised. Its angle to the axis
//! is `atan(R tan h) <= h`.

use mesh_io::vec3::{add, cross, norm, scale};

/// CGAL's Vogel disk samples: `n` points `[x, y]` in the unit disk (see module docs).
/// `n = 0` gives an empty vector.
pub fn vogel_disk(n: usize) -> Vec<[f64; 2]> {
    let golden = 3.0 - 5.0f64.sqrt();
    (0..n)
        .map(|i| {
            let q = i as f64 * golden * std::f64::consts::PI;
            let r = i as f64 / n as f64;
            [r * q.cos(), r * q.sin()]
        })
        .collect()
}

/// Orthonormal basis `(b1, b2)` of the plane orthogonal to the unit vector `a`, as CGAL's
/// `Plane_3(p, a).base1()` / `base2()` (normalised): `b1` drops the smallest-magnitude
/// coordinate of `a` (or is an axis when a coordinate of `a` is exactly 0), `b2 = a x b1`.
/// `a` must be a non-zero finite vector; the result is then orthonormal.
pub fn plane_basis(a: [f64; 3]) -> ([f64; 3], [f64; 3]) {
    let b1 = if a[0] == 0.0 {
        [1.0, 0.0, 0.0]
    } else if a[1] == 0.0 {
        [0.0, 1.0, 0.0]
    } else if a[2] == 0.0 {
        [0.0, 0.0, 1.0]
    } else {
        let (x, y, z) = (a[0].abs(), a[1].abs(), a[2].abs());
        if x <= y && x <= z {
            [0.0, -a[2], a[1]]
        } else if y <= x && y <= z {
            [-a[2], 0.0, a[0]]
        } else {
            [-a[1], a[0], 0.0]
        }
    };
    let b1 = scale(b1, 1.0 / norm(b1));
    let b2 = cross(a, b1);
    let b2 = scale(b2, 1.0 / norm(b2));
    (b1, b2)
}

/// Unit ray directions for the disk `samples` in the cone of full opening
/// `cone_angle_rad` (radians, in `(0, pi)`) around the unit axis `axis` (module docs).
/// Returns one direction per sample, in sample order.
pub fn cone_directions(axis: [f64; 3], cone_angle_rad: f64, samples: &[[f64; 2]]) -> Vec<[f64; 3]> {
    let mut out = Vec::with_capacity(samples.len());
    cone_directions_into(axis, cone_angle_rad, samples, &mut out);
    out
}

/// [`cone_directions`] writing into `out` (cleared first), to reuse the allocation.
pub fn cone_directions_into(
    axis: [f64; 3],
    cone_angle_rad: f64,
    samples: &[[f64; 2]],
    out: &mut Vec<[f64; 3]>,
) {
    out.clear();
    let h = 0.5 * cone_angle_rad;
    let (b1, b2) = plane_basis(axis);
    let ax = scale(axis, h.cos());
    let s = h.sin();
    for &[x, y] in samples {
        let d = add(ax, add(scale(b1, s * x), scale(b2, s * y)));
        out.push(scale(d, 1.0 / norm(d)));
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use mesh_io::vec3::dot;

    #[test]
    fn basis_is_orthonormal_for_awkward_axes() {
        for a in [
            [0.0, 0.0, 1.0],
            [1.0, 0.0, 0.0],
            [0.6, 0.8, 0.0],
            [0.48, 0.6, 0.64],
            [-0.64, 0.6, -0.48],
        ] {
            let (b1, b2) = plane_basis(a);
            assert!(
                dot(a, b1).abs() < 1e-15 && dot(a, b2).abs() < 1e-15 && dot(b1, b2).abs() < 1e-15
            );
            assert!((norm(b1) - 1.0).abs() < 1e-15 && (norm(b2) - 1.0).abs() < 1e-15);
        }
    }

    #[test]
    fn directions_stay_inside_the_cone_and_first_is_the_axis() {
        let a = [0.48, 0.6, 0.64];
        let s = vogel_disk(25);
        assert_eq!(s[0], [0.0, 0.0]);
        let d = cone_directions(a, 2.0 * std::f64::consts::PI / 3.0, &s);
        assert!((dot(d[0], a) - 1.0).abs() < 1e-15);
        for (k, di) in d.iter().enumerate() {
            // angle to the axis is atan(R tan 60deg) with R = k / 25
            let want = (k as f64 / 25.0 * 3.0f64.sqrt()).atan();
            assert!((dot(*di, a).acos() - want).abs() < 1e-9, "{k}");
        }
    }
}
