//! Undirected mesh edges with their incident faces, and the cut vertices of a segmentation.

use mesh_io::Mesh;

/// The undirected edges of a triangle mesh, each with the triangles that contain it.
///
/// Edge `e` joins `edges[e].0 <= edges[e].1` and is contained in the triangles
/// `faces[offsets[e]..offsets[e+1]]` (one for a boundary edge, two for a manifold interior
/// edge, more for a non-manifold edge). The edges of degenerate triangles with a repeated
/// vertex are kept (as `psb_eval.py` keeps them), including loops `(a, a)`.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct MeshEdges {
    /// Edge end points, sorted by `(min, max)`.
    pub edges: Vec<(u32, u32)>,
    /// CSR offsets into `faces`, length #edges + 1.
    pub offsets: Vec<usize>,
    /// Incident triangle indices.
    pub faces: Vec<u32>,
}

impl MeshEdges {
    /// Groups the 3 half-edges of every triangle by undirected edge. O(T log T).
    pub fn new(mesh: &Mesh) -> Self {
        let mut he: Vec<(u32, u32, u32)> = Vec::with_capacity(3 * mesh.n_triangles());
        for (t, tri) in mesh.triangles.iter().enumerate() {
            for k in 0..3 {
                let (a, b) = (tri[k], tri[(k + 1) % 3]);
                he.push((a.min(b), a.max(b), t as u32));
            }
        }
        he.sort_unstable();
        let mut edges = Vec::with_capacity(he.len() / 2 + 1);
        let mut offsets = vec![0usize];
        let mut faces = Vec::with_capacity(he.len());
        for (i, &(a, b, t)) in he.iter().enumerate() {
            if i == 0 || (he[i - 1].0, he[i - 1].1) != (a, b) {
                if i > 0 {
                    offsets.push(faces.len());
                }
                edges.push((a, b));
            }
            faces.push(t);
        }
        if !he.is_empty() {
            offsets.push(faces.len());
        }
        MeshEdges {
            edges,
            offsets,
            faces,
        }
    }

    /// Number of undirected edges (loops included).
    pub fn len(&self) -> usize {
        self.edges.len()
    }

    /// True when the mesh has no edges.
    pub fn is_empty(&self) -> bool {
        self.edges.is_empty()
    }

    /// Cut vertices of a segmentation (Chen et al. 2009, Sec. 4.1, as segEval): both end
    /// points of every edge whose incident triangles carry different labels. Boundary edges
    /// of open meshes never cut. `tri_labels` has one label per triangle; returns a mask of
    /// length `n_vertices`.
    pub fn cut_vertex_mask(&self, tri_labels: &[u32], n_vertices: usize) -> Vec<bool> {
        let mut mask = vec![false; n_vertices];
        for (e, &(a, b)) in self.edges.iter().enumerate() {
            let fs = &self.faces[self.offsets[e]..self.offsets[e + 1]];
            let first = tri_labels[fs[0] as usize];
            if fs.iter().any(|&f| tri_labels[f as usize] != first) {
                mask[a as usize] = true;
                mask[b as usize] = true;
            }
        }
        mask
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn square_of_two_triangles() {
        let m = Mesh::from_triangles(
            vec![
                [0.0, 0.0, 0.0],
                [1.0, 0.0, 0.0],
                [1.0, 1.0, 0.0],
                [0.0, 1.0, 0.0],
            ],
            vec![[0, 1, 2], [0, 2, 3]],
        )
        .unwrap();
        let e = MeshEdges::new(&m);
        assert_eq!(e.edges, vec![(0, 1), (0, 2), (0, 3), (1, 2), (2, 3)]);
        assert_eq!(&e.faces[e.offsets[1]..e.offsets[2]], &[0, 1]);
        assert_eq!(e.cut_vertex_mask(&[0, 0], 4), vec![false; 4]);
        assert_eq!(
            e.cut_vertex_mask(&[0, 1], 4),
            vec![true, false, true, false]
        );
    }
}
