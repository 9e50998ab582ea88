//! Boundary vertices: the endpoints of edges used by exactly one triangle.

use mesh_io::Mesh;

/// Marks every vertex that is an endpoint of a boundary edge, i.e. an undirected edge
/// `{a, b}` (with `a != b`) that belongs to exactly one triangle of `mesh`.
///
/// Edges shared by three or more triangles (non-manifold) count as interior. Vertices
/// used by no triangle are not boundary vertices. Output length = #vertices.
/// Never fails; O(#triangles log #triangles) time.
pub fn boundary_vertices(mesh: &Mesh) -> Vec<bool> {
    let mut edges: Vec<(u32, u32)> = Vec::with_capacity(mesh.triangles.len() * 3);
    for t in &mesh.triangles {
        for k in 0..3 {
            let (a, b) = (t[k], t[(k + 1) % 3]);
            if a != b {
                edges.push((a.min(b), a.max(b)));
            }
        }
    }
    edges.sort_unstable();
    let mut out = vec![false; mesh.n_vertices()];
    let mut i = 0;
    while i < edges.len() {
        let mut j = i + 1;
        while j < edges.len() && edges[j] == edges[i] {
            j += 1;
        }
        if j - i == 1 {
            out[edges[i].0 as usize] = true;
            out[edges[i].1 as usize] = true;
        }
        i = j;
    }
    out
}
