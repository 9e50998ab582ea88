//! A breadth-first renumbering of a vertex graph, for memory locality.
//!
//! Step 1's kernels gather `x_j` for every neighbour `j` of every vertex `l`. When the
//! numbering of a large mesh is scattered (a subdivided mesh appends its edge midpoints
//! at the end; many pipelines emit vertices in no spatial order), almost every gather
//! misses the cache. Breadth-first numbering (Cuthill & McKee 1969, without the degree
//! sort and the reversal) puts each vertex's neighbours in the previous, the same or the
//! next level set, so consecutive rows read nearby blocks.
//!
//! Measured on mesh 317 subdivided to 1.77M vertices (vertices in trimesh's subdivision
//! order), the spectral-mode solve stage: 42.8 s as numbered, 33.1 s with the mesh's
//! vertices renumbered along a Morton curve; in another run 30.0 s as numbered and
//! 23.0 s on this breadth-first numbering (see `solve`).

use mesh_io::VertexGraph;

/// The breadth-first order of `graph`: `order[i]` is the old index of new vertex `i`.
/// Each connected component starts at its lowest-numbered vertex and is numbered
/// completely before the next; neighbours are queued in the graph's entry order. A
/// permutation of `0..n` (isolated vertices keep their place in the sequence of
/// starts). O(n + #entries) time. `graph` must be valid ([`crate::check_graph`]).
pub(crate) fn bfs_order(graph: &VertexGraph) -> Vec<u32> {
    let n = graph.n_vertices();
    let mut seen = vec![false; n];
    let mut order: Vec<u32> = Vec::with_capacity(n);
    for s in 0..n {
        if seen[s] {
            continue;
        }
        seen[s] = true;
        let mut head = order.len();
        order.push(s as u32);
        while head < order.len() {
            let v = order[head] as usize;
            head += 1;
            for &j in &graph.neighbors[graph.offsets[v]..graph.offsets[v + 1]] {
                if !std::mem::replace(&mut seen[j as usize], true) {
                    order.push(j);
                }
            }
        }
    }
    order
}

/// `graph` renumbered by `order` (`order[i]` = old index of new vertex `i`): new row `i`
/// is old row `order[i]` with its neighbours renamed, in ascending order as a
/// [`VertexGraph`] keeps them. Also returns `pos[e]`: new entry `e` of row `i` is entry
/// `offsets[order[i]] + pos[e]` of `graph` ([`unpermute_entries`] carries per-entry
/// values back).
pub(crate) fn permute_graph(graph: &VertexGraph, order: &[u32]) -> (VertexGraph, Vec<u32>) {
    let n = order.len();
    let mut inv = vec![0u32; n];
    for (i, &o) in order.iter().enumerate() {
        inv[o as usize] = i as u32;
    }
    let mut offsets = Vec::with_capacity(n + 1);
    offsets.push(0usize);
    let mut neighbors = Vec::with_capacity(graph.neighbors.len());
    let mut pos = Vec::with_capacity(graph.neighbors.len());
    let mut row: Vec<(u32, u32)> = Vec::new();
    for &o in order {
        let (lo, hi) = (graph.offsets[o as usize], graph.offsets[o as usize + 1]);
        row.clear();
        row.extend(
            graph.neighbors[lo..hi]
                .iter()
                .enumerate()
                .map(|(k, &j)| (inv[j as usize], k as u32)),
        );
        row.sort_unstable();
        neighbors.extend(row.iter().map(|&(j, _)| j));
        pos.extend(row.iter().map(|&(_, k)| k));
        offsets.push(neighbors.len());
    }
    (VertexGraph { offsets, neighbors }, pos)
}

/// Per-entry values of the renumbered graph (`permute_graph(graph, order)`, which gave
/// `pos`) in the entry order of `graph`.
pub(crate) fn unpermute_entries(
    graph: &VertexGraph,
    order: &[u32],
    pos: &[u32],
    values: &[f64],
) -> Vec<f64> {
    let mut out = vec![0.0; values.len()];
    let mut e = 0;
    for &o in order {
        let (lo, hi) = (graph.offsets[o as usize], graph.offsets[o as usize + 1]);
        for _ in lo..hi {
            out[lo + pos[e] as usize] = values[e];
            e += 1;
        }
    }
    out
}

/// Per-vertex values of the renumbered graph in the numbering of the original.
pub(crate) fn unpermute_vertices(order: &[u32], values: &[f64]) -> Vec<f64> {
    let mut out = vec![0.0; values.len()];
    for (&o, &v) in order.iter().zip(values) {
        out[o as usize] = v;
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn graph_of(n: usize, edges: &[(u32, u32)]) -> VertexGraph {
        let mut rows: Vec<Vec<u32>> = vec![Vec::new(); n];
        for &(a, b) in edges {
            rows[a as usize].push(b);
            rows[b as usize].push(a);
        }
        let mut offsets = vec![0];
        let mut neighbors = Vec::new();
        for r in rows {
            neighbors.extend(r);
            offsets.push(neighbors.len());
        }
        VertexGraph { offsets, neighbors }
    }

    #[test]
    fn breadth_first_levels_and_components() {
        // a path numbered 0 - 3 - 1 - 4 - 2 plus a separate edge 5 - 7 and isolated 6
        let g = graph_of(8, &[(0, 3), (3, 1), (1, 4), (4, 2), (5, 7)]);
        assert_eq!(bfs_order(&g), vec![0, 3, 1, 4, 2, 5, 7, 6]);
        // a star: the centre's neighbours follow it in entry order
        let g = graph_of(5, &[(2, 4), (2, 0), (2, 3), (2, 1)]);
        assert_eq!(bfs_order(&g), vec![0, 2, 4, 3, 1]);
    }

    #[test]
    fn permuted_graph_is_the_same_graph() {
        let mesh = curvature::shapes::icosphere(1.0, 2).unwrap();
        let g = VertexGraph::new(&mesh);
        let order = bfs_order(&g);
        let mut sorted = order.clone();
        sorted.sort_unstable();
        assert!(sorted.iter().enumerate().all(|(i, &o)| o as usize == i));
        let (p, pos) = permute_graph(&g, &order);
        crate::check_graph(&p).unwrap();
        // per-entry values: each entry tagged with its old (row, neighbour) pair
        let tag = |l: usize, j: u32| (l * 1000 + j as usize) as f64;
        let mut tags = Vec::new();
        for (i, &o) in order.iter().enumerate() {
            for &j in &p.neighbors[p.offsets[i]..p.offsets[i + 1]] {
                tags.push(tag(o as usize, order[j as usize]));
            }
        }
        let back = unpermute_entries(&g, &order, &pos, &tags);
        for l in 0..g.n_vertices() {
            let (lo, hi) = (g.offsets[l], g.offsets[l + 1]);
            for (&b, &j) in back[lo..hi].iter().zip(&g.neighbors[lo..hi]) {
                assert_eq!(b, tag(l, j));
            }
        }
        let vals: Vec<f64> = order.iter().map(|&o| o as f64).collect();
        let back = unpermute_vertices(&order, &vals);
        assert!(back.iter().enumerate().all(|(l, &v)| v == l as f64));
        // breadth-first numbering keeps neighbours close: the bandwidth shrinks against a
        // scrambled numbering of the same graph
        let bw = |g: &VertexGraph| {
            (0..g.n_vertices())
                .flat_map(|l| {
                    g.neighbors[g.offsets[l]..g.offsets[l + 1]]
                        .iter()
                        .map(move |&j| l.abs_diff(j as usize))
                })
                .max()
                .unwrap()
        };
        let n = g.n_vertices();
        let scramble: Vec<u32> = (0..n as u32).map(|i| (i * 97) % n as u32).collect();
        let (s, _) = permute_graph(&g, &scramble);
        let (b, _) = permute_graph(&s, &bfs_order(&s));
        assert!(
            bw(&b) * 3 < bw(&s),
            "bfs bandwidth {} vs scrambled {}",
            bw(&b),
            bw(&s)
        );
    }
}
