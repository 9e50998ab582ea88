//! Per-face and per-vertex geometric quantities.

use crate::vec3::{cross, norm, sub};
use crate::Mesh;

/// Twice-area normal `(b - a) x (c - a)` of triangle `t` (length = 2 * area).
#[inline]
pub fn triangle_cross(mesh: &Mesh, t: usize) -> [f64; 3] {
    let [a, b, c] = mesh.triangles[t].map(|i| mesh.vertices[i as usize]);
    cross(sub(b, a), sub(c, a))
}

/// Area `|(b - a) x (c - a)| / 2` of triangle `t`, in squared mesh units.
#[inline]
pub fn triangle_area(mesh: &Mesh, t: usize) -> f64 {
    0.5 * norm(triangle_cross(mesh, t))
}

/// Unit normal of triangle `t` (right-hand rule on the stored order); the zero vector for
/// a zero-area triangle.
#[inline]
pub fn triangle_normal(mesh: &Mesh, t: usize) -> [f64; 3] {
    let c = triangle_cross(mesh, t);
    let l = norm(c);
    if l > 0.0 {
        [c[0] / l, c[1] / l, c[2] / l]
    } else {
        [0.0; 3]
    }
}

/// Triangle areas ([`triangle_area`]), in squared mesh units; length = #triangles.
pub fn face_areas(mesh: &Mesh) -> Vec<f64> {
    (0..mesh.n_triangles())
        .map(|t| triangle_area(mesh, t))
        .collect()
}

/// Unit triangle normals ([`triangle_normal`]). Length = #triangles.
pub fn face_normals(mesh: &Mesh) -> Vec<[f64; 3]> {
    (0..mesh.n_triangles())
        .map(|t| triangle_normal(mesh, t))
        .collect()
}

/// Area-weighted unit vertex normals (sum of the incident triangles' `(b-a)x(c-a)`,
/// normalised). A vertex with no non-degenerate incident triangle gets the zero vector.
/// Length = #vertices.
pub fn vertex_normals(mesh: &Mesh) -> Vec<[f64; 3]> {
    let mut acc = vec![[0.0f64; 3]; mesh.n_vertices()];
    for t in 0..mesh.n_triangles() {
        let c = triangle_cross(mesh, t);
        for &i in &mesh.triangles[t] {
            let a = &mut acc[i as usize];
            a[0] += c[0];
            a[1] += c[1];
            a[2] += c[2];
        }
    }
    for a in &mut acc {
        let l = norm(*a);
        if l > 0.0 {
            *a = [a[0] / l, a[1] / l, a[2] / l];
        }
    }
    acc
}

/// `|N_tri(X_i)|` of the paper: the total area of the triangles around each vertex, in
/// squared mesh units. Length = #vertices.
pub fn vertex_areas(mesh: &Mesh) -> Vec<f64> {
    let fa = face_areas(mesh);
    let mut out = vec![0.0; mesh.n_vertices()];
    for (t, tri) in mesh.triangles.iter().enumerate() {
        for &i in tri {
            out[i as usize] += fa[t];
        }
    }
    out
}

/// Axis-aligned bounding box `(min, max)`; `None` for a mesh with no vertices.
pub fn bounding_box(mesh: &Mesh) -> Option<([f64; 3], [f64; 3])> {
    let first = *mesh.vertices.first()?;
    let mut lo = first;
    let mut hi = first;
    for v in &mesh.vertices {
        for k in 0..3 {
            lo[k] = lo[k].min(v[k]);
            hi[k] = hi[k].max(v[k]);
        }
    }
    Some((lo, hi))
}

/// Length of the bounding box diagonal (0 for an empty mesh).
pub fn bbox_diagonal(mesh: &Mesh) -> f64 {
    bounding_box(mesh)
        .map(|(lo, hi)| norm(sub(hi, lo)))
        .unwrap_or(0.0)
}
