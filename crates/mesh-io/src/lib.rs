//! Triangle meshes for smcmr: reading (OFF, OBJ, PLY), writing (PLY, VTK, OBJ, `.seg`),
//! topology (vertex adjacency, components), a validation report, and atomic writes of one
//! file or a set of files ([`atomic`]).
//!
//! Every reader returns a [`Mesh`]: vertices in the file's units, triangles with `u32`
//! indices, and for every triangle the index of the input polygon it came from
//! ([`Mesh::source_face`]), so per-triangle labels can be written back per input face.
//! Polygons with more than three corners are fan-triangulated from their first corner.
//!
//! Readers never panic and never allocate from an untrusted count before the data proves
//! it: every failure is a [`MeshError`] naming the file and the line or byte offset.

pub mod atomic;
pub mod error;
pub mod geometry;
pub mod heap;
pub mod obj;
pub mod off;
pub mod ply;
pub mod report;
pub mod seg;
pub mod stl;
pub mod topology;
pub mod vec3;
mod vtk_xml;
pub mod vtp;
pub mod vtu;

pub use atomic::{
    remove_stale_temporaries, write_all_atomic, write_all_atomic_with, write_atomic,
    write_atomic_unsynced, write_atomic_with,
};
pub use error::MeshError;
pub use geometry::{
    face_areas, face_normals, triangle_area, triangle_normal, vertex_areas, vertex_normals,
};
pub use topology::{vertex_components, EdgeBuckets, VertexGraph};

use std::path::Path;

/// A triangle mesh.
///
/// Invariants (checked by every reader, relied on by every stage): every coordinate is
/// finite, every index is `< vertices.len()`, and `source_face.len() == triangles.len()`
/// with every entry `< n_input_faces`.
#[derive(Clone, Debug, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Mesh {
    /// Vertex positions, in the file's units.
    pub vertices: Vec<[f64; 3]>,
    /// Triangles as vertex indices, counter-clockwise as in the file.
    pub triangles: Vec<[u32; 3]>,
    /// For each triangle, the input polygon it came from.
    pub source_face: Vec<u32>,
    /// Number of polygons in the input file (equals `triangles.len()` for triangle meshes).
    pub n_input_faces: usize,
}

impl Mesh {
    /// Builds a mesh from triangles (each triangle its own input face), checking the
    /// invariants.
    ///
    /// # Errors
    /// [`MeshError::Invalid`] when a coordinate is not finite or an index is out of range.
    pub fn from_triangles(
        vertices: Vec<[f64; 3]>,
        triangles: Vec<[u32; 3]>,
    ) -> Result<Self, MeshError> {
        let n = triangles.len();
        let m = Mesh {
            vertices,
            triangles,
            source_face: (0..n as u32).collect(),
            n_input_faces: n,
        };
        m.validate("<memory>")?;
        Ok(m)
    }

    /// Number of vertices.
    pub fn n_vertices(&self) -> usize {
        self.vertices.len()
    }

    /// Number of triangles.
    pub fn n_triangles(&self) -> usize {
        self.triangles.len()
    }

    /// Checks the invariants of [`Mesh`]; `name` is used in the error.
    ///
    /// # Errors
    /// [`MeshError::Invalid`] naming the first offending vertex or triangle.
    pub fn validate(&self, name: &str) -> Result<(), MeshError> {
        let nv = self.vertices.len();
        for (i, v) in self.vertices.iter().enumerate() {
            if !v.iter().all(|c| c.is_finite()) {
                return Err(MeshError::invalid(
                    name,
                    format!("vertex {i} has a non-finite coordinate"),
                ));
            }
        }
        if self.source_face.len() != self.triangles.len() {
            return Err(MeshError::invalid(
                name,
                "source_face length differs from triangle count",
            ));
        }
        for (t, tri) in self.triangles.iter().enumerate() {
            if tri.iter().any(|&i| i as usize >= nv) {
                return Err(MeshError::invalid(
                    name,
                    format!("triangle {t} has a vertex index >= {nv}"),
                ));
            }
            if self.source_face[t] as usize >= self.n_input_faces {
                return Err(MeshError::invalid(
                    name,
                    format!("triangle {t} names input face out of range"),
                ));
            }
        }
        Ok(())
    }

    /// Maps per-triangle values to per-input-face values: each input face takes the value
    /// of its first triangle (all triangles of a polygon share one label in practice).
    pub fn per_input_face<T: Copy + Default>(&self, per_triangle: &[T]) -> Vec<T> {
        let mut out = vec![T::default(); self.n_input_faces];
        let mut seen = vec![false; self.n_input_faces];
        for (t, &f) in self.source_face.iter().enumerate() {
            let f = f as usize;
            if !seen[f] {
                seen[f] = true;
                out[f] = per_triangle[t];
            }
        }
        out
    }
}

/// Reads a mesh, choosing the format by extension (`.off`, `.obj`, `.ply`, `.stl`;
/// case-insensitive).
///
/// # Errors
/// A [`MeshError`] naming the file: unknown extension, a directory, I/O failure, or any
/// format error with its line or byte offset. An empty mesh (no triangles) is an error.
pub fn read(path: &Path) -> Result<Mesh, MeshError> {
    read_with_bytes(path).map(|(m, _)| m)
}

/// Like [`read`] but also returns the file's bytes (so callers can hash what was parsed
/// without reading the file twice).
///
/// # Errors
/// As [`read`].
pub fn read_with_bytes(path: &Path) -> Result<(Mesh, Vec<u8>), MeshError> {
    let name = path.display().to_string();
    if path.is_dir() {
        return Err(MeshError::invalid(&name, "is a directory, not a mesh file"));
    }
    let ext = path
        .extension()
        .and_then(|e| e.to_str())
        .map(|e| e.to_ascii_lowercase())
        .unwrap_or_default();
    let parse: fn(&str, &[u8]) -> Result<Mesh, MeshError> = match ext.as_str() {
        "off" => off::parse,
        "obj" => obj::parse,
        "ply" => ply::parse,
        "stl" => stl::parse,
        _ => {
            return Err(MeshError::invalid(
                &name,
                format!("unknown mesh extension '{ext}' (expected .off, .obj, .ply or .stl)"),
            ))
        }
    };
    let bytes = std::fs::read(path).map_err(|e| MeshError::io(&name, e))?;
    let mesh = parse(&name, &bytes)?;
    if mesh.triangles.is_empty() {
        return Err(MeshError::invalid(&name, "mesh has no faces"));
    }
    mesh.validate(&name)?;
    Ok((mesh, bytes))
}
