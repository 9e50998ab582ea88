//! Boundary vertices: the endpoints of edges used by exactly one triangle.

use mesh_io::{EdgeBuckets, Mesh};

/// Marks every vertex that is an endpoint of a boundary edge, i.e. an undirected edge
/// `{a, b}` (with `a != b`) that belongs to exactly one triangle of `mesh`.
///
/// Edges shared by three or more triangles (non-manifold) count as interior. Vertices
/// used by no triangle are not boundary vertices. Output length = #vertices.
/// Never fails; O(#triangles) time plus small sorts (the edges of each vertex).
pub fn boundary_vertices(mesh: &Mesh) -> Vec<bool> {
    // the edges bucketed under their smaller endpoint; an edge is a boundary edge when its
    // other endpoint occurs once in its bucket. At 1.77M vertices one sort of all 10.6M
    // edges took 0.42-0.46 s of the curvature stage.
    boundary_vertices_from(mesh, &EdgeBuckets::new(mesh))
}

/// [`boundary_vertices`] from the mesh's [`EdgeBuckets`] (which
/// [`crate::cotmatrix_from`] reads too).
///
/// # Panics
/// If `buckets` are not `mesh`'s.
pub fn boundary_vertices_from(mesh: &Mesh, buckets: &EdgeBuckets) -> Vec<bool> {
    let mut out = vec![false; buckets.n_buckets()];
    buckets.for_each_edge(|a, b, run| {
        if run.len() == 1 {
            out[a as usize] = true;
            out[b as usize] = true;
        }
    });
    out.truncate(mesh.n_vertices());
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    /// One sort of every edge (the implementation before the buckets): the reference.
    fn by_one_sort(mesh: &Mesh) -> Vec<bool> {
        let mut edges: Vec<(u32, u32)> = Vec::new();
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

    #[test]
    fn buckets_mark_the_vertices_one_sort_marks() {
        // a cylinder (two boundary loops), then with triangles removed (holes), a
        // non-manifold fin (an edge of three triangles), a degenerate triangle, a
        // duplicate triangle and an unused vertex
        let mut m = crate::shapes::cylinder(1.0, 2.0, 24, 9).unwrap();
        assert_eq!(boundary_vertices(&m), by_one_sort(&m));
        assert_eq!(boundary_vertices(&m).iter().filter(|&&b| b).count(), 48);
        m.triangles.retain(|t| t[0] % 7 != 3);
        let t0 = m.triangles[10];
        let fin = m.vertices.len() as u32;
        m.vertices.push([5.0, 5.0, 5.0]);
        m.vertices.push([6.0, 5.0, 5.0]); // unused
        m.triangles.push([t0[0], t0[1], fin]);
        m.triangles.push([t0[2], t0[2], fin]);
        m.triangles.push(m.triangles[3]);
        let nt = m.triangles.len();
        m.source_face = (0..nt as u32).collect();
        m.n_input_faces = nt;
        let b = boundary_vertices(&m);
        assert_eq!(b, by_one_sort(&m));
        assert!(!b[fin as usize + 1]);
        assert!(b.iter().any(|&x| x) && b.iter().any(|&x| !x));
    }
}
