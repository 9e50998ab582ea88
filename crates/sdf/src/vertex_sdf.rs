//! Per-vertex shape diameter function, by rays cast from the vertices themselves.
//!
//! For vertex `v` with area-weighted unit normal `n_v` ([`mesh_io::vertex_normals`]) the
//! cone of [`crate::cone::cone_directions`] around `-n_v` is cast from the vertex position,
//! the triangles incident to `v` being transparent (the rays start on them); hits count
//! and are reduced exactly as in [`crate::face_sdf()`]. Vertices without a non-degenerate
//! incident triangle, or with a zero normal, cast no rays.
//!
//! Per-vertex rays (rather than an average of the incident faces' values) sample the
//! diameter at the vertex itself; on a sphere of radius `r` both give about `2r`.

use crate::face_sdf::{fill, scatter, Cone, ConeCaster, Scratch, BATCH};
use crate::{normalize_log, Bvh, Error, SdfParams, Tracer};
use mesh_io::Mesh;
use rayon::prelude::*;

/// Per-vertex SDF. All vectors have one entry per vertex of the mesh, in mesh order.
#[derive(Clone, Debug, PartialEq)]
pub struct VertexSdf {
    /// SDF in mesh units. Vertices flagged in `missed` hold the value
    /// [`crate::fill_missed::fill_missed`] gives them over the vertex graph (mean of
    /// neighbouring vertices, propagated; else the mean over counted vertices; else 0).
    /// Never NaN.
    pub raw: Vec<f64>,
    /// [`normalize_log()`] of `raw` with [`SdfParams::alpha`], in `[0, 1]`.
    pub normalized: Vec<f64>,
    /// `true` for a vertex none of whose rays counted.
    pub missed: Vec<bool>,
}

impl VertexSdf {
    /// Number of vertices flagged in `missed`.
    pub fn n_missed(&self) -> usize {
        self.missed.iter().filter(|m| **m).count()
    }
}

/// Per-vertex SDF of `mesh` (module docs), parallel over vertices (rayon).
///
/// # Errors
/// [`Error::InvalidParam`] when `params` fails [`SdfParams::validate`];
/// [`Error::InvalidMesh`] when the mesh breaks its invariants; [`Error::EmptyMesh`] when
/// it has no triangle or no vertex.
pub fn vertex_sdf(mesh: &Mesh, params: &SdfParams) -> Result<VertexSdf, Error> {
    params.validate()?;
    mesh.validate("sdf input")
        .map_err(|e| Error::InvalidMesh(e.to_string()))?;
    if mesh.triangles.is_empty() || mesh.vertices.is_empty() {
        return Err(Error::EmptyMesh("the mesh has no triangles".into()));
    }
    vertex_sdf_with(mesh, &Bvh::new(mesh), params)
}

/// [`vertex_sdf`] with a ray caster the caller already built over this `mesh` (see
/// [`crate::face_sdf::face_sdf_with`]).
///
/// # Errors
/// [`Error::InvalidParam`] when `params` fails [`SdfParams::validate`];
/// [`Error::EmptyMesh`] when the mesh has no triangle or vertex.
pub fn vertex_sdf_with<T: Tracer>(
    mesh: &Mesh,
    bvh: &T,
    params: &SdfParams,
) -> Result<VertexSdf, Error> {
    params.validate()?;
    if mesh.triangles.is_empty() || mesh.vertices.is_empty() {
        return Err(Error::EmptyMesh("the mesh has no triangles".into()));
    }
    let caster = ConeCaster::new(mesh, bvh, params);
    let normals = mesh_io::vertex_normals(mesh);
    // vertices in first-use order along the BVH leaf order (spatially coherent rays)
    let mut pos = vec![u32::MAX; mesh.vertices.len()];
    let mut order: Vec<u32> = Vec::with_capacity(mesh.vertices.len());
    for &t in bvh.face_order() {
        for &v in &mesh.triangles[t as usize] {
            if pos[v as usize] == u32::MAX {
                pos[v as usize] = order.len() as u32;
                order.push(v);
            }
        }
    }
    // the triangles incident to each vertex, by its position in `order`: the skip test
    // of a ray reads its own cone's short list instead of the hit triangle's corners,
    // which lie anywhere in memory
    let (inc_off, inc) = incident_triangles(&mesh.triangles, &pos, order.len());
    let in_order: Vec<Option<f64>> = order
        .par_chunks(BATCH)
        .enumerate()
        .map_init(Scratch::default, |scratch, (ci, chunk)| {
            let cones: Vec<Option<Cone>> = chunk
                .iter()
                .map(|&v| {
                    let n = normals[v as usize];
                    (n != [0.0; 3]).then_some(Cone {
                        origin: mesh.vertices[v as usize],
                        axis: [-n[0], -n[1], -n[2]],
                    })
                })
                .collect();
            let base = ci * BATCH;
            caster.cast_batch(&cones, scratch, |i, t| {
                let k = base + i;
                inc[inc_off[k]..inc_off[k + 1]].contains(&t)
            })
        })
        .collect::<Vec<Vec<Option<f64>>>>()
        .concat();
    // vertices of degenerate triangles only, or of none, cast no rays
    let vals = scatter(mesh.vertices.len(), &order, in_order);
    let (raw, missed) = fill(mesh, vals, |m| {
        let g = mesh_io::VertexGraph::new(m);
        (g.offsets, g.neighbors)
    });
    let normalized = normalize_log(&raw, params.alpha);
    Ok(VertexSdf {
        raw,
        normalized,
        missed,
    })
}

/// Vertex-to-triangle incidence in compressed rows: row `pos[v]` (rows `0..rows`) lists
/// the triangles having `v` as a corner, in increasing order (a triangle naming `v`
/// twice is listed twice); vertices with `pos[v] == u32::MAX` are left out. Returns
/// `(offsets, triangles)`, `rows + 1` offsets.
fn incident_triangles(tris: &[[u32; 3]], pos: &[u32], rows: usize) -> (Vec<usize>, Vec<u32>) {
    let mut off = vec![0usize; rows + 1];
    for t in tris {
        for &v in t {
            let p = pos[v as usize];
            if p != u32::MAX {
                off[p as usize + 1] += 1;
            }
        }
    }
    for k in 0..rows {
        off[k + 1] += off[k];
    }
    let mut fill = off.clone();
    let mut inc = vec![0u32; off[rows]];
    for (ti, t) in tris.iter().enumerate() {
        for &v in t {
            let p = pos[v as usize];
            if p != u32::MAX {
                inc[fill[p as usize]] = ti as u32;
                fill[p as usize] += 1;
            }
        }
    }
    (off, inc)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn incident_triangles_lists_each_corner_once_per_naming() {
        // two triangles sharing edge 1-2, a degenerate one naming 3 twice; vertex 4 is
        // left out (no position); rows are numbered by `pos`
        let tris = [[0, 1, 2], [2, 1, 3], [3, 3, 1]];
        let pos = [2, 0, 3, 1, u32::MAX];
        let (off, inc) = incident_triangles(&tris, &pos, 4);
        let row = |r: usize| &inc[off[r]..off[r + 1]];
        assert_eq!(row(0), &[0, 1, 2]); // vertex 1
        assert_eq!(row(1), &[1, 2, 2]); // vertex 3, named twice by triangle 2
        assert_eq!(row(2), &[0]); // vertex 0
        assert_eq!(row(3), &[0, 1]); // vertex 2
        assert_eq!(off.len(), 5);
    }
}
