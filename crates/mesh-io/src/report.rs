//! Validation report: what a mesh is like, and what later stages should know about it.

use crate::geometry::{bbox_diagonal, bounding_box, face_areas};
use crate::topology::{csr_components, vertex_components, VertexGraph};
use crate::Mesh;

/// Summary of a mesh's geometry and topology (see [`report`]).
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct Report {
    /// Number of vertices.
    pub vertices: usize,
    /// Number of triangles (after triangulation).
    pub triangles: usize,
    /// Number of polygons in the input file.
    pub input_faces: usize,
    /// Bounding box minimum corner, mesh units.
    pub bbox_min: [f64; 3],
    /// Bounding box maximum corner, mesh units.
    pub bbox_max: [f64; 3],
    /// Total surface area, squared mesh units.
    pub surface_area: f64,
    /// Connected components of the vertex graph, counting only referenced vertices.
    pub components: usize,
    /// Edges used by exactly one triangle.
    pub boundary_edges: usize,
    /// Closed loops formed by the boundary edges.
    pub boundary_loops: usize,
    /// Edges used by more than two triangles.
    pub non_manifold_edges: usize,
    /// Vertices whose incident triangles form more than one fan.
    pub non_manifold_vertices: usize,
    /// Triangles with zero area (relative to the bounding box diagonal squared, 1e-14) or a
    /// repeated vertex index.
    pub degenerate_faces: usize,
    /// Vertices at exactly the same position as an earlier vertex.
    pub duplicate_vertices: usize,
    /// Vertices used by no triangle.
    pub unreferenced_vertices: usize,
    /// Manifold edges whose two triangles traverse them in the same direction.
    pub inconsistently_oriented_edges: usize,
}

impl Report {
    /// True when the mesh is a single closed, consistently oriented 2-manifold without
    /// degenerate faces or stray vertices.
    pub fn is_clean(&self) -> bool {
        self.components == 1
            && self.boundary_edges == 0
            && self.non_manifold_edges == 0
            && self.non_manifold_vertices == 0
            && self.degenerate_faces == 0
            && self.duplicate_vertices == 0
            && self.unreferenced_vertices == 0
            && self.inconsistently_oriented_edges == 0
    }
}

/// Computes the [`Report`] of a mesh. O(T log T) time.
pub fn report(mesh: &Mesh) -> Report {
    let nv = mesh.n_vertices();
    let (lo, hi) = bounding_box(mesh).unwrap_or(([0.0; 3], [0.0; 3]));
    let areas = face_areas(mesh);
    let diag = bbox_diagonal(mesh);
    let tiny = 1e-14 * diag * diag;
    let degenerate_faces = mesh
        .triangles
        .iter()
        .zip(&areas)
        .filter(|(t, &a)| a <= tiny || t[0] == t[1] || t[1] == t[2] || t[0] == t[2])
        .count();

    let mut used = vec![false; nv];
    for t in &mesh.triangles {
        for &i in t {
            used[i as usize] = true;
        }
    }
    let unreferenced_vertices = used.iter().filter(|u| !**u).count();
    let graph = VertexGraph::new(mesh);
    let (_, ncomp) = vertex_components(&graph);
    let components = ncomp - unreferenced_vertices;

    // edges: (min, max, forward?) per triangle side
    let mut edges: Vec<(u32, u32, bool)> = Vec::with_capacity(mesh.n_triangles() * 3);
    for t in &mesh.triangles {
        for k in 0..3 {
            let (a, b) = (t[k], t[(k + 1) % 3]);
            if a != b {
                edges.push((a.min(b), a.max(b), a < b));
            }
        }
    }
    edges.sort_unstable();
    let mut boundary = Vec::new();
    let (mut non_manifold_edges, mut inconsistent) = (0, 0);
    let mut i = 0;
    while i < edges.len() {
        let mut j = i + 1;
        while j < edges.len() && edges[j].0 == edges[i].0 && edges[j].1 == edges[i].1 {
            j += 1;
        }
        match j - i {
            1 => boundary.push((edges[i].0, edges[i].1)),
            2 => {
                if edges[i].2 == edges[i + 1].2 {
                    inconsistent += 1;
                }
            }
            _ => non_manifold_edges += 1,
        }
        i = j;
    }
    // boundary loops = components of the boundary-edge graph
    let boundary_loops = {
        let mut verts: Vec<u32> = boundary.iter().flat_map(|&(a, b)| [a, b]).collect();
        verts.sort_unstable();
        verts.dedup();
        let idx = |v: u32| verts.binary_search(&v).unwrap_or(0);
        let m = verts.len();
        let mut deg = vec![0usize; m + 1];
        for &(a, b) in &boundary {
            deg[idx(a) + 1] += 1;
            deg[idx(b) + 1] += 1;
        }
        for k in 0..m {
            deg[k + 1] += deg[k];
        }
        let mut fill = deg.clone();
        let mut nb = vec![0u32; deg[m]];
        for &(a, b) in &boundary {
            let (ia, ib) = (idx(a), idx(b));
            nb[fill[ia]] = ib as u32;
            fill[ia] += 1;
            nb[fill[ib]] = ia as u32;
            fill[ib] += 1;
        }
        csr_components(&deg, &nb).1
    };

    // non-manifold vertices: incident triangles connected through edges at the vertex
    let mut inc_off = vec![0usize; nv + 1];
    for t in &mesh.triangles {
        for &v in t {
            inc_off[v as usize + 1] += 1;
        }
    }
    for k in 0..nv {
        inc_off[k + 1] += inc_off[k];
    }
    let mut fill = inc_off.clone();
    let mut inc = vec![0u32; inc_off[nv]];
    for (ti, t) in mesh.triangles.iter().enumerate() {
        for &v in t {
            inc[fill[v as usize]] = ti as u32;
            fill[v as usize] += 1;
        }
    }
    let mut non_manifold_vertices = 0;
    let mut parent: Vec<usize> = Vec::new();
    for v in 0..nv {
        let tris = &inc[inc_off[v]..inc_off[v + 1]];
        if tris.len() < 2 {
            continue;
        }
        parent.clear();
        parent.extend(0..tris.len());
        fn find(p: &mut [usize], mut x: usize) -> usize {
            while p[x] != x {
                p[x] = p[p[x]];
                x = p[x];
            }
            x
        }
        for a in 0..tris.len() {
            for b in a + 1..tris.len() {
                let ta = mesh.triangles[tris[a] as usize];
                let tb = mesh.triangles[tris[b] as usize];
                let shares = ta.iter().any(|&x| x != v as u32 && tb.contains(&x));
                if shares {
                    let (ra, rb) = (find(&mut parent, a), find(&mut parent, b));
                    parent[ra] = rb;
                }
            }
        }
        let roots = (0..tris.len())
            .filter(|&a| find(&mut parent, a) == a)
            .count();
        if roots > 1 {
            non_manifold_vertices += 1;
        }
    }

    let mut keyed: Vec<([u64; 3], usize)> = mesh
        .vertices
        .iter()
        .enumerate()
        .map(|(i, p)| (p.map(|c| (c + 0.0).to_bits()), i))
        .collect();
    keyed.sort_unstable();
    let duplicate_vertices = keyed.windows(2).filter(|w| w[0].0 == w[1].0).count();

    Report {
        vertices: nv,
        triangles: mesh.n_triangles(),
        input_faces: mesh.n_input_faces,
        bbox_min: lo,
        bbox_max: hi,
        surface_area: areas.iter().sum(),
        components,
        boundary_edges: boundary.len(),
        boundary_loops,
        non_manifold_edges,
        non_manifold_vertices,
        degenerate_faces,
        duplicate_vertices,
        unreferenced_vertices,
        inconsistently_oriented_edges: inconsistent,
    }
}

impl std::fmt::Display for Report {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        writeln!(f, "vertices                 {}", self.vertices)?;
        writeln!(
            f,
            "triangles                {} (from {} input faces)",
            self.triangles, self.input_faces
        )?;
        writeln!(
            f,
            "bounding box             [{:.6}, {:.6}, {:.6}] .. [{:.6}, {:.6}, {:.6}]",
            self.bbox_min[0],
            self.bbox_min[1],
            self.bbox_min[2],
            self.bbox_max[0],
            self.bbox_max[1],
            self.bbox_max[2]
        )?;
        writeln!(f, "surface area             {:.6}", self.surface_area)?;
        writeln!(f, "components               {}", self.components)?;
        writeln!(
            f,
            "boundary edges / loops   {} / {}",
            self.boundary_edges, self.boundary_loops
        )?;
        writeln!(f, "non-manifold edges       {}", self.non_manifold_edges)?;
        writeln!(f, "non-manifold vertices    {}", self.non_manifold_vertices)?;
        writeln!(f, "degenerate faces         {}", self.degenerate_faces)?;
        writeln!(f, "duplicate vertices       {}", self.duplicate_vertices)?;
        writeln!(f, "unreferenced vertices    {}", self.unreferenced_vertices)?;
        writeln!(
            f,
            "inconsistent orientation {} edges",
            self.inconsistently_oriented_edges
        )?;
        write!(
            f,
            "verdict                  {}",
            if self.is_clean() {
                "closed manifold, clean"
            } else {
                "see flags above"
            }
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn tet() -> (Vec<[f64; 3]>, Vec<[u32; 3]>) {
        (
            vec![
                [0.0, 0.0, 0.0],
                [1.0, 0.0, 0.0],
                [0.0, 1.0, 0.0],
                [0.0, 0.0, 1.0],
            ],
            vec![[0, 2, 1], [0, 1, 3], [1, 2, 3], [0, 3, 2]],
        )
    }

    #[test]
    fn closed_tetrahedron_is_clean() {
        let (v, t) = tet();
        let r = report(&Mesh::from_triangles(v, t).unwrap());
        assert!(r.is_clean(), "{r}");
        assert!((r.surface_area - (1.5 + 3f64.sqrt() / 2.0)).abs() < 1e-12);
    }

    #[test]
    fn flags_each_defect() {
        let (mut v, mut t) = tet();
        t.pop(); // open: 3 boundary edges, one loop
        v.push([0.0, 0.0, 0.0]); // duplicate and unreferenced
        t.push([1, 1, 2]); // degenerate, repeated index
        let r = report(&Mesh::from_triangles(v.clone(), t.clone()).unwrap());
        assert_eq!(r.boundary_loops, 1);
        assert_eq!(r.duplicate_vertices, 1);
        assert_eq!(r.unreferenced_vertices, 1);
        assert_eq!(r.degenerate_faces, 1);
        // flip one triangle of a closed tet: 3 inconsistent edges
        let (v2, mut t2) = tet();
        t2[0] = [0, 1, 2];
        let r = report(&Mesh::from_triangles(v2, t2).unwrap());
        assert_eq!(r.inconsistently_oriented_edges, 3);
        // three triangles on one edge: non-manifold edge
        let v3 = vec![
            [0.0, 0.0, 0.0],
            [1.0, 0.0, 0.0],
            [0.0, 1.0, 0.0],
            [0.0, -1.0, 0.0],
            [0.0, 0.0, 1.0],
        ];
        let r = report(&Mesh::from_triangles(v3, vec![[0, 1, 2], [1, 0, 3], [0, 1, 4]]).unwrap());
        assert_eq!(r.non_manifold_edges, 1);
        // two triangles touching at one vertex (bow tie): non-manifold vertex
        let v4 = vec![
            [0.0, 0.0, 0.0],
            [1.0, 0.0, 0.0],
            [1.0, 1.0, 0.0],
            [-1.0, 0.0, 0.0],
            [-1.0, -1.0, 0.0],
        ];
        let r = report(&Mesh::from_triangles(v4, vec![[0, 1, 2], [0, 3, 4]]).unwrap());
        assert_eq!(r.non_manifold_vertices, 1);
        assert_eq!(r.components, 1);
        assert_eq!(r.boundary_loops, 1);
    }
}
