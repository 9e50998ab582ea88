//! Vertex adjacency (CSR) and connected components.

use crate::Mesh;

/// The undirected vertex graph of a mesh in compressed sparse row form: the neighbours of
/// vertex `i` are `neighbors[offsets[i]..offsets[i+1]]`, sorted ascending, without
/// duplicates and without `i` itself.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct VertexGraph {
    /// Row offsets, length #vertices + 1.
    pub offsets: Vec<usize>,
    /// Column indices.
    pub neighbors: Vec<u32>,
}

impl VertexGraph {
    /// Builds the graph from the mesh's triangle edges. O(#triangles log) time.
    pub fn new(mesh: &Mesh) -> Self {
        let n = mesh.n_vertices();
        let mut deg = vec![0usize; n + 1];
        for t in &mesh.triangles {
            for k in 0..3 {
                let (a, b) = (t[k] as usize, t[(k + 1) % 3] as usize);
                if a != b {
                    deg[a] += 1;
                    deg[b] += 1;
                }
            }
        }
        let mut offsets = vec![0usize; n + 1];
        for i in 0..n {
            offsets[i + 1] = offsets[i] + deg[i];
        }
        let mut fill = offsets.clone();
        let mut nb = vec![0u32; offsets[n]];
        for t in &mesh.triangles {
            for k in 0..3 {
                let (a, b) = (t[k] as usize, t[(k + 1) % 3] as usize);
                if a != b {
                    nb[fill[a]] = b as u32;
                    fill[a] += 1;
                    nb[fill[b]] = a as u32;
                    fill[b] += 1;
                }
            }
        }
        // sort and dedup each row, compacting in place
        let mut out_off = vec![0usize; n + 1];
        let mut w = 0usize;
        for i in 0..n {
            let row = &mut nb[offsets[i]..offsets[i + 1]];
            row.sort_unstable();
            let mut last = u32::MAX;
            let start = offsets[i];
            let len = row.len();
            for r in 0..len {
                let v = nb[start + r];
                if v != last {
                    nb[w] = v;
                    w += 1;
                    last = v;
                }
            }
            out_off[i + 1] = w;
        }
        nb.truncate(w);
        VertexGraph {
            offsets: out_off,
            neighbors: nb,
        }
    }

    /// Number of vertices.
    pub fn n_vertices(&self) -> usize {
        self.offsets.len() - 1
    }

    /// Neighbours of vertex `i`.
    #[inline]
    pub fn neighbors(&self, i: usize) -> &[u32] {
        &self.neighbors[self.offsets[i]..self.offsets[i + 1]]
    }

    /// Number of neighbours of vertex `i`.
    #[inline]
    pub fn degree(&self, i: usize) -> usize {
        self.offsets[i + 1] - self.offsets[i]
    }

    /// Number of undirected edges.
    pub fn n_edges(&self) -> usize {
        self.neighbors.len() / 2
    }
}

/// Connected components of a graph given by CSR `offsets`/`neighbors`: returns
/// `(component id per vertex, number of components)`; ids are numbered in order of the
/// smallest vertex of each component.
pub fn csr_components(offsets: &[usize], neighbors: &[u32]) -> (Vec<u32>, usize) {
    let n = offsets.len().saturating_sub(1);
    let mut comp = vec![u32::MAX; n];
    let mut stack = Vec::new();
    let mut c = 0u32;
    for s in 0..n {
        if comp[s] != u32::MAX {
            continue;
        }
        comp[s] = c;
        stack.push(s);
        while let Some(v) = stack.pop() {
            for &u in &neighbors[offsets[v]..offsets[v + 1]] {
                if comp[u as usize] == u32::MAX {
                    comp[u as usize] = c;
                    stack.push(u as usize);
                }
            }
        }
        c += 1;
    }
    (comp, c as usize)
}

/// Connected components of the mesh's vertex graph (isolated vertices are their own
/// component): `(component id per vertex, count)`.
pub fn vertex_components(graph: &VertexGraph) -> (Vec<u32>, usize) {
    csr_components(&graph.offsets, &graph.neighbors)
}

/// The triangle edges bucketed under their smaller endpoint: bucket `a` holds `(b, t)`
/// for every edge `{a, b}`, `a < b`, of triangle `t` (degenerate edges `a == b` left
/// out), sorted by `(b, t)`; a counting sort, O(#triangles), then a small sort per
/// bucket. Buckets exist for every index used (an invalid mesh may index past its
/// vertices), so `n_buckets >= n_vertices`.
pub struct EdgeBuckets {
    /// Bucket `a` is `entries[start[a]..start[a + 1]]`; length `n_buckets + 1`.
    start: Vec<usize>,
    /// `(other endpoint, triangle)` of every edge, each bucket sorted.
    entries: Vec<(u32, u32)>,
}

impl EdgeBuckets {
    /// Buckets the edges of `mesh` and sorts each bucket (once: every reader wants them
    /// in order).
    pub fn new(mesh: &Mesh) -> Self {
        let n = mesh
            .triangles
            .iter()
            .flatten()
            .map(|&v| v as usize + 1)
            .max()
            .unwrap_or(0)
            .max(mesh.n_vertices());
        let mut start = vec![0usize; n + 2];
        for tri in &mesh.triangles {
            for k in 0..3 {
                let (a, b) = (tri[k], tri[(k + 1) % 3]);
                if a != b {
                    start[a.min(b) as usize + 2] += 1;
                }
            }
        }
        for v in 2..n + 2 {
            start[v] += start[v - 1];
        }
        let mut entries = vec![(0u32, 0u32); start[n + 1]];
        for (t, tri) in mesh.triangles.iter().enumerate() {
            for k in 0..3 {
                let (a, b) = (tri[k], tri[(k + 1) % 3]);
                if a != b {
                    let slot = &mut start[a.min(b) as usize + 1];
                    entries[*slot] = (a.max(b), t as u32);
                    *slot += 1;
                }
            }
        }
        // start[a]..start[a + 1] is now bucket a
        start.truncate(n + 1);
        for a in 0..n {
            entries[start[a]..start[a + 1]].sort_unstable();
        }
        EdgeBuckets { start, entries }
    }

    /// Number of buckets (vertex indices).
    pub fn n_buckets(&self) -> usize {
        self.start.len() - 1
    }

    /// Calls `f(a, b, run)` for each distinct edge `{a, b}`, `a < b`, in increasing
    /// `(a, b)`, `run` being its entries `(b, t)` by increasing triangle (one per triangle
    /// side on the edge).
    pub fn for_each_edge(&self, mut f: impl FnMut(u32, u32, &[(u32, u32)])) {
        for a in 0..self.n_buckets() {
            let row = &self.entries[self.start[a]..self.start[a + 1]];
            let mut i = 0;
            while i < row.len() {
                let mut j = i + 1;
                while j < row.len() && row[j].0 == row[i].0 {
                    j += 1;
                }
                f(a as u32, row[i].0, &row[i..j]);
                i = j;
            }
        }
    }
}

/// Every pair of distinct triangles sharing an edge, as `([a, b], t1, t2)` with vertex
/// `a < b` and `t1 < t2`, ordered by edge then triangles. A non-manifold edge gives every
/// pair of its triangles; degenerate edges (`a == b`) give none.
pub fn edge_triangle_pairs(mesh: &Mesh) -> Vec<([u32; 2], u32, u32)> {
    // the sorted buckets of [`EdgeBuckets`]: the order of sorting all (a, b, t) at
    // once, in linear time plus small sorts (3.5M triangles: the full sort was about a
    // second)
    let mut out = Vec::new();
    EdgeBuckets::new(mesh).for_each_edge(|a, b, run| {
        for x in 0..run.len() {
            for y in x + 1..run.len() {
                if run[x].1 != run[y].1 {
                    out.push(([a, b], run[x].1, run[y].1));
                }
            }
        }
    });
    out
}

/// [`edge_triangle_pairs`] by one sort of every `(a, b, t)`: the test reference.
#[cfg(test)]
fn edge_triangle_pairs_by_sort(mesh: &Mesh) -> Vec<([u32; 2], u32, u32)> {
    let mut edges: Vec<(u32, u32, u32)> = Vec::with_capacity(mesh.n_triangles() * 3);
    for (t, tri) in mesh.triangles.iter().enumerate() {
        for k in 0..3 {
            let (a, b) = (tri[k], tri[(k + 1) % 3]);
            if a != b {
                edges.push((a.min(b), a.max(b), t as u32));
            }
        }
    }
    edges.sort_unstable();
    let mut out = Vec::new();
    let mut i = 0;
    while i < edges.len() {
        let mut j = i + 1;
        while j < edges.len() && edges[j].0 == edges[i].0 && edges[j].1 == edges[i].1 {
            j += 1;
        }
        for a in i..j {
            for b in a + 1..j {
                if edges[a].2 != edges[b].2 {
                    out.push(([edges[i].0, edges[i].1], edges[a].2, edges[b].2));
                }
            }
        }
        i = j;
    }
    out
}

/// For each triangle, its neighbours across shared edges (triangles sharing two vertices),
/// in CSR form `(offsets, neighbors)`, each row ascending without repeats. Non-manifold
/// edges connect all their triangles.
pub fn triangle_adjacency(mesh: &Mesh) -> (Vec<usize>, Vec<u32>) {
    let nt = mesh.n_triangles();
    let pairs = edge_triangle_pairs(mesh);
    // both directions of every pair, bucketed by the first triangle, rows sorted and
    // deduplicated: the CSR of sorting all pairs at once
    let mut offsets = vec![0usize; nt + 1];
    for &(_, t1, t2) in &pairs {
        offsets[t1 as usize + 1] += 1;
        offsets[t2 as usize + 1] += 1;
    }
    for t in 0..nt {
        offsets[t + 1] += offsets[t];
    }
    let mut fill = offsets.clone();
    let mut nb = vec![0u32; offsets[nt]];
    for &(_, t1, t2) in &pairs {
        for (s, t) in [(t1, t2), (t2, t1)] {
            nb[fill[s as usize]] = t;
            fill[s as usize] += 1;
        }
    }
    // compact each sorted, deduplicated row in place
    let mut out_off = vec![0usize; nt + 1];
    let mut w = 0;
    for t in 0..nt {
        let (lo, hi) = (offsets[t], offsets[t + 1]);
        nb[lo..hi].sort_unstable();
        let mut last = None;
        for r in lo..hi {
            let x = nb[r];
            if last != Some(x) {
                nb[w] = x;
                w += 1;
                last = Some(x);
            }
        }
        out_off[t + 1] = w;
    }
    nb.truncate(w);
    (out_off, nb)
}

/// [`triangle_adjacency`] by one sort of all pairs: the test reference.
#[cfg(test)]
fn triangle_adjacency_by_sort(mesh: &Mesh) -> (Vec<usize>, Vec<u32>) {
    let nt = mesh.n_triangles();
    let mut pairs: Vec<(u32, u32)> = Vec::new();
    for (_, t1, t2) in edge_triangle_pairs(mesh) {
        pairs.push((t1, t2));
        pairs.push((t2, t1));
    }
    pairs.sort_unstable();
    pairs.dedup();
    let mut offsets = vec![0usize; nt + 1];
    for &(a, _) in &pairs {
        offsets[a as usize + 1] += 1;
    }
    for t in 0..nt {
        offsets[t + 1] += offsets[t];
    }
    (offsets, pairs.into_iter().map(|p| p.1).collect())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn two_tets() -> Mesh {
        let mut v = vec![
            [0.0, 0.0, 0.0],
            [1.0, 0.0, 0.0],
            [0.0, 1.0, 0.0],
            [0.0, 0.0, 1.0],
        ];
        let mut t = vec![[0, 2, 1], [0, 1, 3], [1, 2, 3], [0, 3, 2]];
        for i in 0..4 {
            v.push([v[i][0] + 5.0, v[i][1], v[i][2]]);
        }
        for i in 0..4 {
            let x: [u32; 3] = t[i];
            t.push(x.map(|k| k + 4));
        }
        Mesh::from_triangles(v, t).unwrap()
    }

    #[test]
    fn tetra_graph_is_complete_and_components_split() {
        let m = two_tets();
        let g = VertexGraph::new(&m);
        assert_eq!(g.n_edges(), 12);
        assert_eq!(g.neighbors(0), &[1, 2, 3]);
        assert_eq!(g.neighbors(5), &[4, 6, 7]);
        let (c, n) = vertex_components(&g);
        assert_eq!(n, 2);
        assert_eq!(c[3], 0);
        assert_eq!(c[4], 1);
        let (off, nb) = triangle_adjacency(&m);
        assert_eq!(off[1] - off[0], 3);
        assert!(nb[off[0]..off[1]].iter().all(|&x| x < 4));
    }

    /// The bucketed edge pairs and triangle adjacency equal the sort-everything versions
    /// exactly, on meshes with non-manifold edges, repeated triangles, degenerate
    /// triangles and shuffled vertex numbers.
    #[test]
    fn bucketed_pairs_and_adjacency_equal_the_full_sorts() {
        let mut state = 99u64;
        let mut next = |m: u64| {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            (state % m) as u32
        };
        for trial in 0..30u64 {
            let nv = 5 + trial as usize * 3;
            let v: Vec<[f64; 3]> = (0..nv).map(|i| [i as f64, (i * i) as f64, 1.0]).collect();
            // a few indices past the vertices, as an unvalidated mesh may have
            let t: Vec<[u32; 3]> = (0..3 * nv)
                .map(|_| [next(nv as u64 + 2), next(nv as u64), next(nv as u64)])
                .collect();
            let mut m = two_tets();
            m.vertices = v;
            m.triangles = t;
            assert_eq!(edge_triangle_pairs(&m), edge_triangle_pairs_by_sort(&m));
            assert_eq!(triangle_adjacency(&m), triangle_adjacency_by_sort(&m));
        }
        let m = two_tets();
        assert_eq!(edge_triangle_pairs(&m), edge_triangle_pairs_by_sort(&m));
        assert!(!edge_triangle_pairs(&m).is_empty());
    }
}
