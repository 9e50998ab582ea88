//! Analytic test surfaces, triangulated: icosphere, open cylinder, torus, plane grid.
//!
//! All closed or open surfaces are oriented with outward normals (right-hand rule on the
//! stored vertex order), so [`crate::mean_curvature()`] is positive on their convex parts.
//! Shapes are meant for tests and benches of this and other crates.

use mesh_io::vec3::{cross, dot, sub};
use mesh_io::{Mesh, MeshError};
use std::collections::HashMap;
use std::f64::consts::PI;

const NAME: &str = "<curvature::shapes>";

fn positive(what: &str, x: f64) -> Result<(), MeshError> {
    if x.is_finite() && x > 0.0 {
        Ok(())
    } else {
        Err(MeshError::invalid(
            NAME,
            format!("{what} must be finite and > 0, got {x}"),
        ))
    }
}

fn at_least(what: &str, x: usize, min: usize) -> Result<(), MeshError> {
    if x >= min {
        Ok(())
    } else {
        Err(MeshError::invalid(
            NAME,
            format!("{what} must be >= {min}, got {x}"),
        ))
    }
}

/// Icosphere of radius `r` (mesh units) centred at the origin: a regular icosahedron
/// whose triangles are split `subdivisions` times into four, new vertices projected onto
/// the sphere. `10 * 4^s + 2` vertices and `20 * 4^s` triangles.
///
/// # Errors
/// [`MeshError::Invalid`] when `r` is not finite and positive or `subdivisions > 8`
/// (more than 1.3 million triangles).
pub fn icosphere(r: f64, subdivisions: u32) -> Result<Mesh, MeshError> {
    positive("radius", r)?;
    if subdivisions > 8 {
        return Err(MeshError::invalid(
            NAME,
            format!("subdivisions must be <= 8, got {subdivisions}"),
        ));
    }
    let p = (1.0 + 5f64.sqrt()) / 2.0;
    let mut v: Vec<[f64; 3]> = vec![
        [-1.0, p, 0.0],
        [1.0, p, 0.0],
        [-1.0, -p, 0.0],
        [1.0, -p, 0.0],
        [0.0, -1.0, p],
        [0.0, 1.0, p],
        [0.0, -1.0, -p],
        [0.0, 1.0, -p],
        [p, 0.0, -1.0],
        [p, 0.0, 1.0],
        [-p, 0.0, -1.0],
        [-p, 0.0, 1.0],
    ];
    let mut t: Vec<[u32; 3]> = vec![
        [0, 11, 5],
        [0, 5, 1],
        [0, 1, 7],
        [0, 7, 10],
        [0, 10, 11],
        [1, 5, 9],
        [5, 11, 4],
        [11, 10, 2],
        [10, 7, 6],
        [7, 1, 8],
        [3, 9, 4],
        [3, 4, 2],
        [3, 2, 6],
        [3, 6, 8],
        [3, 8, 9],
        [4, 9, 5],
        [2, 4, 11],
        [6, 2, 10],
        [8, 6, 7],
        [9, 8, 1],
    ];
    let unit = |x: [f64; 3]| {
        let l = dot(x, x).sqrt();
        [x[0] / l, x[1] / l, x[2] / l]
    };
    for x in &mut v {
        *x = unit(*x);
    }
    for _ in 0..subdivisions {
        let mut mid: HashMap<(u32, u32), u32> = HashMap::new();
        let mut next = Vec::with_capacity(t.len() * 4);
        for tri in &t {
            let mut m = [0u32; 3];
            for k in 0..3 {
                let (a, b) = (tri[k], tri[(k + 1) % 3]);
                let key = (a.min(b), a.max(b));
                m[k] = *mid.entry(key).or_insert_with(|| {
                    let (pa, pb) = (v[a as usize], v[b as usize]);
                    v.push(unit([pa[0] + pb[0], pa[1] + pb[1], pa[2] + pb[2]]));
                    (v.len() - 1) as u32
                });
            }
            next.push([tri[0], m[0], m[2]]);
            next.push([tri[1], m[1], m[0]]);
            next.push([tri[2], m[2], m[1]]);
            next.push(m);
        }
        t = next;
    }
    // orient outward
    for tri in &mut t {
        let [a, b, c] = tri.map(|i| v[i as usize]);
        let n = cross(sub(b, a), sub(c, a));
        let centroid = [a[0] + b[0] + c[0], a[1] + b[1] + c[1], a[2] + b[2] + c[2]];
        if dot(n, centroid) < 0.0 {
            tri.swap(1, 2);
        }
    }
    for x in &mut v {
        *x = [x[0] * r, x[1] * r, x[2] * r];
    }
    Mesh::from_triangles(v, t)
}

/// Triangulates a `nu x nv` parameter grid whose `u` direction is periodic (and `v`
/// periodic when `v_periodic`), with vertex `(i, j)` at index `j * nu + i`.
fn grid_triangles(nu: usize, nv: usize, v_periodic: bool) -> Vec<[u32; 3]> {
    let rows = if v_periodic { nv } else { nv - 1 };
    let mut t = Vec::with_capacity(2 * nu * rows);
    let id = |i: usize, j: usize| ((j % nv) * nu + (i % nu)) as u32;
    for j in 0..rows {
        for i in 0..nu {
            t.push([id(i, j), id(i + 1, j), id(i + 1, j + 1)]);
            t.push([id(i, j), id(i + 1, j + 1), id(i, j + 1)]);
        }
    }
    t
}

/// Open cylinder (a tube without caps) of radius `r` around the z axis, from
/// `z = -height/2` to `z = height/2`: `n_around` vertices per ring, `n_rings` rings.
/// Mean curvature `1/(2r)`; its two boundary circles are open.
///
/// # Errors
/// [`MeshError::Invalid`] when `r` or `height` is not finite and positive,
/// `n_around < 3` or `n_rings < 2`.
pub fn cylinder(r: f64, height: f64, n_around: usize, n_rings: usize) -> Result<Mesh, MeshError> {
    positive("radius", r)?;
    positive("height", height)?;
    at_least("n_around", n_around, 3)?;
    at_least("n_rings", n_rings, 2)?;
    let mut v = Vec::with_capacity(n_around * n_rings);
    for j in 0..n_rings {
        let z = -0.5 * height + height * j as f64 / (n_rings - 1) as f64;
        for i in 0..n_around {
            let u = 2.0 * PI * i as f64 / n_around as f64;
            v.push([r * u.cos(), r * u.sin(), z]);
        }
    }
    Mesh::from_triangles(v, grid_triangles(n_around, n_rings, false))
}

/// Torus around the z axis with major radius `big_r` and tube radius `r`
/// (`0 < r < big_r`): vertex `(i, j)` at angles `u = 2 pi i / nu` around the axis and
/// `v = 2 pi j / nv` around the tube, position
/// `((R + r cos v) cos u, (R + r cos v) sin u, r sin v)`.
/// Mean curvature `H(v) = (R + 2 r cos v) / (2 r (R + r cos v))`.
///
/// # Errors
/// [`MeshError::Invalid`] when the radii are not finite, positive with `r < big_r`, or
/// `nu < 3` or `nv < 3`.
pub fn torus(big_r: f64, r: f64, nu: usize, nv: usize) -> Result<Mesh, MeshError> {
    positive("major radius", big_r)?;
    positive("tube radius", r)?;
    if r >= big_r {
        return Err(MeshError::invalid(
            NAME,
            format!("tube radius {r} must be < major radius {big_r}"),
        ));
    }
    at_least("nu", nu, 3)?;
    at_least("nv", nv, 3)?;
    let mut v = Vec::with_capacity(nu * nv);
    for j in 0..nv {
        let b = 2.0 * PI * j as f64 / nv as f64;
        for i in 0..nu {
            let a = 2.0 * PI * i as f64 / nu as f64;
            let rho = big_r + r * b.cos();
            v.push([rho * a.cos(), rho * a.sin(), r * b.sin()]);
        }
    }
    Mesh::from_triangles(v, grid_triangles(nu, nv, true))
}

/// Flat square grid in the plane `z = 0` covering `[0, size] x [0, size]` with
/// `(n + 1)^2` vertices (vertex `(i, j)` at index `j * (n + 1) + i`) and `2 n^2`
/// triangles, normals `+z`. Mean curvature 0.
///
/// # Errors
/// [`MeshError::Invalid`] when `size` is not finite and positive or `n < 1`.
pub fn plane_grid(n: usize, size: f64) -> Result<Mesh, MeshError> {
    positive("size", size)?;
    at_least("n", n, 1)?;
    let m = n + 1;
    let mut v = Vec::with_capacity(m * m);
    for j in 0..m {
        for i in 0..m {
            v.push([size * i as f64 / n as f64, size * j as f64 / n as f64, 0.0]);
        }
    }
    let mut t = Vec::with_capacity(2 * n * n);
    let id = |i: usize, j: usize| (j * m + i) as u32;
    for j in 0..n {
        for i in 0..n {
            t.push([id(i, j), id(i + 1, j), id(i + 1, j + 1)]);
            t.push([id(i, j), id(i + 1, j + 1), id(i, j + 1)]);
        }
    }
    Mesh::from_triangles(v, t)
}
