//! Multi-source shortest-path distance along mesh edges (Dijkstra).

use crate::mesh_edges::MeshEdges;
use mesh_io::Mesh;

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
        self.search(RadixHeap::new(), sources, targets)
    }

    /// Dijkstra from `sources` on the queue `heap` (empty), stopping once every target is
    /// settled (all vertices without `targets`).
    fn search<Q: MinQueue>(
        &self,
        mut heap: Q,
        sources: &[bool],
        targets: Option<&[bool]>,
    ) -> Vec<f64> {
        let n = self.offsets.len().saturating_sub(1);
        let mut dist = vec![f64::INFINITY; n];
        for (v, _) in sources.iter().enumerate().take(n).filter(|(_, &s)| s) {
            dist[v] = 0.0;
            heap.push(0.0, v as u32);
        }
        let is_target = |v: usize| targets.is_none_or(|t| t.get(v).copied().unwrap_or(false));
        let mut pending = match targets {
            Some(t) => t.iter().take(n).filter(|&&x| x).count(),
            None => usize::MAX,
        };
        let mut settled = vec![false; if targets.is_some() { n } else { 0 }];
        while let Some((d, u)) = heap.pop() {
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
                    heap.push(nd, v as u32);
                }
            }
        }
        dist
    }
}

/// The priority queue of [`EdgeGraph::search`]: `(distance, vertex)` entries, the smallest
/// distance first; pushes are never below the last pop (Dijkstra's pattern).
trait MinQueue {
    fn push(&mut self, d: f64, v: u32);
    fn pop(&mut self) -> Option<(f64, u32)>;
}

/// A monotone priority queue of `(distance, vertex)` for Dijkstra (a radix heap: Ahuja,
/// Mehlhorn, Orlin, Tarjan, "Faster algorithms for the shortest path problem", J. ACM
/// 37(2), 1990, on the bits of the `f64` key). Keys are non-negative, so their bits order
/// as the numbers do, and every key pushed is at least the last one popped (Dijkstra
/// pushes `d(u) + w >= d(u)`): an entry goes to the bucket of the highest bit in which
/// its key differs from the last popped key; a pop takes bucket 0 (keys equal to it), or
/// else first moves the lowest nonempty bucket down around its minimum. Each entry moves
/// at most 64 times, in practice a few; a push is O(1).
///
/// Among equal keys the pops come in another order than a binary heap's that breaks ties
/// by vertex, and that changes no distance: a vertex's final distance is the smallest
/// `d(u) + w(u, v)` over its neighbours `u` settled before it, whatever the order of
/// equal keys (a neighbour settled after `v` cannot lower it: `d(u) + w >= d(u) >=
/// d(v)`), so every entry is the binary heap's bit for bit (tested). That heap
/// (`std::collections::BinaryHeap`, 16-byte entries compared by `total_cmp`) took a third
/// of a scored benchmark run's CPU.
struct RadixHeap {
    /// The last key popped (bits).
    last: u64,
    buckets: [Vec<(u64, u32)>; 65],
}

impl RadixHeap {
    fn new() -> Self {
        RadixHeap {
            last: 0,
            buckets: std::array::from_fn(|_| Vec::new()),
        }
    }

    /// Bucket of `key` relative to `last`: 0 when equal, else 1 + the highest bit in
    /// which they differ.
    #[inline]
    fn bucket(key: u64, last: u64) -> usize {
        64 - (key ^ last).leading_zeros() as usize
    }
}

impl MinQueue for RadixHeap {
    /// Pushes `d >= 0`, not below the last popped key (debug-checked).
    #[inline]
    fn push(&mut self, d: f64, v: u32) {
        let key = d.to_bits();
        debug_assert!(d >= 0.0 && key >= self.last);
        self.buckets[Self::bucket(key, self.last)].push((key, v));
    }

    /// The entry of smallest key, `None` when empty.
    fn pop(&mut self) -> Option<(f64, u32)> {
        if self.buckets[0].is_empty() {
            let i = (1..65).find(|&i| !self.buckets[i].is_empty())?;
            let mut moved = std::mem::take(&mut self.buckets[i]);
            let min = moved.iter().map(|e| e.0).min()?;
            self.last = min;
            for &(key, v) in &moved {
                // the keys of bucket i agree with `min` above bit i - 1: each lands in
                // a bucket below i
                self.buckets[Self::bucket(key, min)].push((key, v));
            }
            // keep the vector's capacity for the next entries of bucket i
            moved.clear();
            self.buckets[i] = moved;
        }
        let (key, v) = self.buckets[0].pop()?;
        Some((f64::from_bits(key), v))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::cmp::Ordering;
    use std::collections::BinaryHeap;

    /// The search on the binary heap it used before, ordered by (distance, vertex): the
    /// reference of the radix heap.
    fn reference(g: &EdgeGraph, sources: &[bool], targets: Option<&[bool]>) -> Vec<f64> {
        g.search(BinaryHeap::<Item>::new(), sources, targets)
    }

    impl MinQueue for BinaryHeap<Item> {
        fn push(&mut self, d: f64, v: u32) {
            BinaryHeap::push(self, Item(d, v));
        }
        fn pop(&mut self) -> Option<(f64, u32)> {
            BinaryHeap::pop(self).map(|Item(d, v)| (d, v))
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

    /// The radix heap's search gives the binary heap's distances bit for bit, full and
    /// target-limited (at the targets), on an icosphere with jittered vertices (every
    /// length distinct), on a grid with exactly equal lengths (many equal keys: ties
    /// popped in another order) and with zero-length edges (the tiny lengths).
    #[test]
    fn radix_heap_search_is_the_binary_heap_search() {
        let mut next = crate::test_util::xorshift(99);
        let mut sphere = curvature::shapes::icosphere(1.0, 3).unwrap();
        for p in &mut sphere.vertices {
            for x in p.iter_mut() {
                *x += (next() % 1000) as f64 * 1e-5;
            }
        }
        let n = 12;
        let grid = crate::test_util::grid(n);
        // the grid with column 5 collapsed onto column 4: zero-length edges
        let mut v0 = grid.vertices.clone();
        for j in 0..n {
            v0[j * n + 5] = v0[j * n + 4];
        }
        let collapsed = Mesh::from_triangles(v0, grid.triangles.clone()).unwrap();
        for m in [&sphere, &grid, &collapsed] {
            let g = EdgeGraph::new(m, &MeshEdges::new(m));
            let nv = m.n_vertices();
            for trial in 0..30 {
                let src: Vec<bool> = (0..nv).map(|_| next().is_multiple_of(5 + trial)).collect();
                let tgt: Vec<bool> = (0..nv).map(|_| next().is_multiple_of(4)).collect();
                let bits = |d: &[f64]| d.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
                assert_eq!(
                    bits(&g.distances_from(&src)),
                    bits(&reference(&g, &src, None))
                );
                let (got, want) = (g.distances_to(&src, &tgt), reference(&g, &src, Some(&tgt)));
                for v in (0..nv).filter(|&v| tgt[v]) {
                    assert_eq!(
                        got[v].to_bits(),
                        want[v].to_bits(),
                        "trial {trial} vertex {v}"
                    );
                }
            }
        }
    }

    /// Pops come in key order for any monotone sequence of pushes (Dijkstra's pattern:
    /// each push at least the last pop), with equal keys, zero and large keys.
    #[test]
    fn radix_heap_pops_in_key_order() {
        let mut next = crate::test_util::xorshift(7);
        let mut h = RadixHeap::new();
        let mut all = Vec::new();
        let mut last = 0.0f64;
        let mut popped = Vec::new();
        for round in 0..2000 {
            for _ in 0..(next() % 4) {
                let step = match next() % 4 {
                    0 => 0.0,
                    1 => (next() % 3) as f64,
                    2 => (next() % 1000) as f64 * 1e-9,
                    _ => (next() % 1000) as f64 * 1e6,
                };
                let d = last + step;
                h.push(d, round as u32);
                all.push(d);
            }
            if !next().is_multiple_of(3) {
                if let Some((d, _)) = h.pop() {
                    assert!(d >= last);
                    last = d;
                    popped.push(d);
                }
            }
        }
        while let Some((d, _)) = h.pop() {
            assert!(d >= last);
            last = d;
            popped.push(d);
        }
        // every pushed key came out once, in non-decreasing order
        all.sort_by(f64::total_cmp);
        let mut sorted = popped.clone();
        sorted.sort_by(f64::total_cmp);
        assert_eq!(sorted, all);
        assert!(popped.windows(2).all(|w| w[0] <= w[1]));
    }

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
        let mut next = crate::test_util::xorshift(12345);
        for trial in 0..20 {
            let src: Vec<bool> = (0..n).map(|_| next().is_multiple_of(50)).collect();
            let tgt: Vec<bool> = (0..n).map(|_| next().is_multiple_of(3 + trial)).collect();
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
