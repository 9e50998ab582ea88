//! Multi-source shortest-path distance along mesh edges (Dijkstra).

use crate::mesh_edges::MeshEdges;
use mesh_io::Mesh;
use std::cmp::Ordering;
use std::collections::BinaryHeap;

/// The mesh's edge graph with Euclidean edge lengths, in CSR form, as `psb_eval.py` builds
/// it: loops are dropped, and a zero-length edge gets the length `1e-12 x` the mean positive
/// edge length (scipy drops explicit zeros; the reference keeps such edges as short ones).
#[derive(Clone, Debug, PartialEq)]
pub struct EdgeGraph {
    /// CSR offsets, length #vertices + 1.
    pub offsets: Vec<usize>,
    /// Neighbour vertex per entry.
    pub targets: Vec<u32>,
    /// Edge length per entry, mesh units.
    pub lengths: Vec<f64>,
}

impl EdgeGraph {
    /// Builds the graph from the mesh's edges. O(E).
    pub fn new(mesh: &Mesh, edges: &MeshEdges) -> Self {
        let n = mesh.n_vertices();
        let len = |a: u32, b: u32| {
            let (p, q) = (mesh.vertices[a as usize], mesh.vertices[b as usize]);
            ((p[0] - q[0]).powi(2) + (p[1] - q[1]).powi(2) + (p[2] - q[2]).powi(2)).sqrt()
        };
        let w: Vec<f64> = edges.edges.iter().map(|&(a, b)| len(a, b)).collect();
        let pos: Vec<f64> = w.iter().copied().filter(|&x| x > 0.0).collect();
        let tiny = if pos.is_empty() {
            1.0
        } else {
            pos.iter().sum::<f64>() / pos.len() as f64
        } * 1e-12;
        let mut deg = vec![0usize; n + 1];
        for &(a, b) in &edges.edges {
            if a != b {
                deg[a as usize + 1] += 1;
                deg[b as usize + 1] += 1;
            }
        }
        for i in 0..n {
            deg[i + 1] += deg[i];
        }
        let offsets = deg;
        let mut fill = offsets.clone();
        let mut targets = vec![0u32; offsets[n]];
        let mut lengths = vec![0.0; offsets[n]];
        for (e, &(a, b)) in edges.edges.iter().enumerate() {
            if a == b {
                continue;
            }
            let l = if w[e] > 0.0 { w[e] } else { tiny };
            for (s, t) in [(a, b), (b, a)] {
                let k = fill[s as usize];
                targets[k] = t;
                lengths[k] = l;
                fill[s as usize] += 1;
            }
        }
        EdgeGraph {
            offsets,
            targets,
            lengths,
        }
    }

    /// Distance from every vertex to the nearest vertex with `sources[v] == true`, along
    /// graph edges (multi-source Dijkstra, O(E log V)); mesh units. `+inf` for vertices not
    /// connected to any source (everywhere when there is none). `sources` has one entry per
    /// vertex; a shorter mask treats the missing vertices as non-sources.
    pub fn distances_from(&self, sources: &[bool]) -> Vec<f64> {
        self.distances_until(sources, None)
    }

    /// [`Self::distances_from`] exact at the vertices with `targets[v] == true` only: the
    /// search stops once every target is settled, so other entries may be upper bounds
    /// (or `+inf`). The target entries are bit for bit those of the full search (Dijkstra
    /// settles them with the same relaxations, in the same order, before it stops).
    /// A shorter `targets` mask treats the missing vertices as non-targets.
    pub fn distances_to(&self, sources: &[bool], targets: &[bool]) -> Vec<f64> {
        self.distances_until(sources, Some(targets))
    }

    fn distances_until(&self, sources: &[bool], targets: Option<&[bool]>) -> Vec<f64> {
        let n = self.offsets.len().saturating_sub(1);
        let mut dist = vec![f64::INFINITY; n];
        let mut heap = BinaryHeap::new();
        for (v, _) in sources.iter().enumerate().take(n).filter(|(_, &s)| s) {
            dist[v] = 0.0;
            heap.push(Item(0.0, v as u32));
        }
        let is_target = |v: usize| targets.is_none_or(|t| t.get(v).copied().unwrap_or(false));
        let mut pending = match targets {
            Some(t) => t.iter().take(n).filter(|&&x| x).count(),
            None => usize::MAX,
        };
        let mut settled = vec![false; if targets.is_some() { n } else { 0 }];
        while let Some(Item(d, u)) = heap.pop() {
            let u = u as usize;
            if d > dist[u] {
                continue;
            }
            if targets.is_some() && is_target(u) && !std::mem::replace(&mut settled[u], true) {
                pending -= 1;
                if pending == 0 {
                    break;
                }
            }
            for k in self.offsets[u]..self.offsets[u + 1] {
                let v = self.targets[k] as usize;
                let nd = d + self.lengths[k];
                if nd < dist[v] {
                    dist[v] = nd;
                    heap.push(Item(nd, v as u32));
                }
            }
        }
        dist
    }
}

/// Min-heap entry (distance, vertex).
#[derive(PartialEq)]
struct Item(f64, u32);

impl Eq for Item {}

impl PartialOrd for Item {
    fn partial_cmp(&self, other: &Self) -> Option<Ordering> {
        Some(self.cmp(other))
    }
}

impl Ord for Item {
    fn cmp(&self, other: &Self) -> Ordering {
        other
            .0
            .total_cmp(&self.0)
            .then_with(|| other.1.cmp(&self.1))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn strip_distances_are_path_lengths() {
        // A strip of unit squares along x: vertices (i,0) and (i,1), i = 0..4.
        let mut v = Vec::new();
        for i in 0..5 {
            v.push([i as f64, 0.0, 0.0]);
            v.push([i as f64, 1.0, 0.0]);
        }
        let mut t = Vec::new();
        for i in 0..4u32 {
            let (a, b, c, d) = (2 * i, 2 * i + 2, 2 * i + 3, 2 * i + 1);
            t.push([a, b, c]);
            t.push([a, c, d]);
        }
        let m = Mesh::from_triangles(v, t).unwrap();
        let g = EdgeGraph::new(&m, &MeshEdges::new(&m));
        let mut src = vec![false; 10];
        src[0] = true;
        let d = g.distances_from(&src);
        // (4,0) is 4 along the bottom; (4,1) is 3 + sqrt 2 via diagonals or 4 + 1: min 3 + sqrt 2.
        assert!((d[8] - 4.0).abs() < 1e-12);
        assert!((d[9] - (3.0 + 2f64.sqrt())).abs() < 1e-12);
        assert!(g
            .distances_from(&[false; 10])
            .iter()
            .all(|x| x.is_infinite()));
    }

    /// The target-limited search agrees bit for bit with the full one at every target, on
    /// random source and target sets of a real mesh, and stops early (leaves some vertex
    /// unsettled) when the targets are near the sources.
    #[test]
    fn distances_to_matches_the_full_search_at_the_targets() {
        let m = curvature::shapes::icosphere(1.0, 3).unwrap();
        let g = EdgeGraph::new(&m, &MeshEdges::new(&m));
        let n = m.n_vertices();
        let mut state = 12345u64;
        let mut next = || {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            state
        };
        for trial in 0..20 {
            let src: Vec<bool> = (0..n).map(|_| next() % 50 == 0).collect();
            let tgt: Vec<bool> = (0..n).map(|_| next() % (3 + trial) == 0).collect();
            let full = g.distances_from(&src);
            let part = g.distances_to(&src, &tgt);
            for v in (0..n).filter(|&v| tgt[v]) {
                assert_eq!(
                    full[v].to_bits(),
                    part[v].to_bits(),
                    "trial {trial} vertex {v}"
                );
            }
        }
        // one source, its own neighbours as targets: the search ends near the source
        let mut src = vec![false; n];
        src[0] = true;
        let mut tgt = vec![false; n];
        for k in g.offsets[0]..g.offsets[1] {
            tgt[g.targets[k] as usize] = true;
        }
        let part = g.distances_to(&src, &tgt);
        assert!(part.iter().any(|d| d.is_infinite()));
        assert!(g.distances_from(&src).iter().all(|d| d.is_finite()));
    }
}
