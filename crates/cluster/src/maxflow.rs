//! Maximum s-t flow / minimum s-t cut by the Boykov-Kolmogorov algorithm.
//!
//! Y. Boykov, V. Kolmogorov, "An experimental comparison of min-cut/max-flow algorithms for
//! energy minimization in vision", IEEE TPAMI 26(9), 2004: two search trees, one grown from
//! the source and one from the sink, through non-saturated edges; where they touch, flow is
//! pushed along the path, nodes whose parent edge saturated become *orphans*, and each
//! orphan adopts a new parent in its tree or is freed. The trees are reused between paths
//! (unlike Dinic's or Edmonds-Karp's searches from scratch), which is what makes it fast on
//! the near-planar graphs with a terminal edge at every node that graph cuts on meshes
//! produce ([`crate::alpha_expansion`]). Orphans pick the parent nearest to the terminal
//! (the distance/timestamp heuristic of Kolmogorov's `maxflow` 3.0). Every loop is
//! iterative: path length is bounded by memory, not by the thread's stack.
//!
//! [`FlowGraph::min_cut_presolved`] first merges the terminal residuals along a
//! breadth-first spanning forest in one pass (an exact reparametrisation, see there),
//! for networks whose terminal capacities are small against their arcs.
//!
//! Terminal edges are kept as one signed residual per node (`source -> i` minus
//! `i -> sink`; the smaller of the two is flow already). Capacities are `f64` (any units,
//! all the same); a residual of at most `1e-12 x` the largest capacity counts as
//! saturated, so round-off never loops.
//!
//! Why our own: no maintained Rust crate offers a max-flow for `f64` capacities with the
//! minimum cut's sides (petgraph's `ford_fulkerson` and `pathfinding`'s `edmonds_karp` are
//! Edmonds-Karp, O(V E^2): on a 55k-face mesh Dinic's algorithm already took seconds per
//! cut where this takes milliseconds). Tested against brute force.
//!
//! Layout: an arc's capacity, head and next arc are one 16-byte record, and a node's search
//! state (tree, parent arc, parent node, distance, timestamp, queued) one 24-byte record,
//! so each step of the searches and of a path walk reads one record instead of one entry
//! in each of five arrays; the parent node is kept beside the parent arc, so a walk up
//! a tree is one chain of dependent loads instead of two. The operations and their order
//! are those of the one-array-per-field version kept in `maxflow_reference.rs`, which the
//! tests match bit for bit.

use std::collections::VecDeque;

/// One directed arc: residual capacity, head node, next arc out of the same tail.
#[derive(Clone, Copy, Debug)]
struct Arc {
    cap: f64,
    to: u32,
    next: u32,
}

/// A node's search state during [`FlowGraph::min_cut`].
#[derive(Clone, Copy, Debug)]
struct Node {
    /// Time of the last distance check.
    ts: u64,
    /// The arc to the parent (from this node), or [`NONE`] / [`TERMINAL`] / [`ORPHAN`].
    parent: u32,
    /// The parent's index when `parent` is an arc (`arcs[parent].to`).
    up: u32,
    /// Distance to the tree's terminal (a heuristic).
    dist: u32,
    /// In the sink tree.
    sink: bool,
    /// In the active queue.
    queued: bool,
}

/// A flow network on nodes `0..n` plus a source and a sink, built edge by edge.
#[derive(Clone, Debug)]
pub struct FlowGraph {
    head: Vec<u32>,
    arcs: Vec<Arc>,
    /// `source -> i` capacities (summed over calls).
    to_source: Vec<f64>,
    /// `i -> sink` capacities.
    to_sink: Vec<f64>,
    /// Residual `source -> i` (> 0) or `i -> sink` (< 0), set by `min_cut`.
    tr_cap: Vec<f64>,
    /// Flow so far.
    flow: f64,
    max_cap: f64,
}

const NONE: u32 = u32::MAX;
const TERMINAL: u32 = u32::MAX - 1;
const ORPHAN: u32 = u32::MAX - 2;

/// The queues of [`FlowGraph::min_cut`].
struct Queues {
    active: VecDeque<u32>,
    orphans: VecDeque<u32>,
}

impl FlowGraph {
    /// An empty network on `n` inner nodes (`0..n`), with a source and a sink.
    pub fn new(n: usize) -> Self {
        FlowGraph {
            head: vec![NONE; n],
            arcs: Vec::new(),
            to_source: vec![0.0; n],
            to_sink: vec![0.0; n],
            tr_cap: Vec::new(),
            flow: 0.0,
            max_cap: 0.0,
        }
    }

    /// Number of inner nodes.
    pub fn n(&self) -> usize {
        self.head.len()
    }

    fn clean(c: f64) -> f64 {
        if c.is_finite() && c > 0.0 {
            c
        } else {
            0.0
        }
    }

    fn arc(&mut self, u: usize, v: usize, c: f64) {
        self.arcs.push(Arc {
            cap: c,
            to: v as u32,
            next: self.head[u],
        });
        self.head[u] = (self.arcs.len() - 1) as u32;
    }

    /// Adds an edge `u -> v` of capacity `c_uv` and its reverse `v -> u` of capacity `c_vu`
    /// (0 for a directed edge) between inner nodes. Non-positive or non-finite capacities
    /// count as 0.
    ///
    /// # Panics
    /// When `u` or `v` is not below `n` (a programming error of the caller).
    pub fn add_edge(&mut self, u: usize, v: usize, c_uv: f64, c_vu: f64) {
        assert!(u < self.n() && v < self.n(), "node out of range");
        let (a, b) = (Self::clean(c_uv), Self::clean(c_vu));
        self.max_cap = self.max_cap.max(a).max(b);
        self.arc(u, v, a);
        self.arc(v, u, b);
    }

    /// Adds terminal capacities of inner node `i`: `source -> i` of `c_s` and `i -> sink`
    /// of `c_t` (adding to earlier ones). In a minimum cut, `c_s` is paid when `i` ends on
    /// the sink side and `c_t` when it ends on the source side.
    ///
    /// # Panics
    /// When `i` is not below `n`.
    pub fn add_terminal(&mut self, i: usize, c_s: f64, c_t: f64) {
        let (a, b) = (Self::clean(c_s), Self::clean(c_t));
        self.max_cap = self.max_cap.max(a).max(b);
        self.to_source[i] += a;
        self.to_sink[i] += b;
    }

    /// Computes a maximum flow. Returns its value and, for each inner node, whether it is
    /// on the source side of a minimum cut (the nodes reachable from the source in the
    /// residual graph). Consumes the capacities: call once.
    pub fn min_cut(&mut self) -> (f64, Vec<bool>) {
        self.init_terminals();
        self.search()
    }

    /// [`FlowGraph::min_cut`] after one pass that moves every node's terminal residual
    /// toward the root of a breadth-first spanning forest, as far as the arcs' residual
    /// capacities allow, leaves first: a source residual `e` of node `c` with parent `p`
    /// is sent along `c -> p` (the arc loses `m = min(e, cap)`, its reverse gains it,
    /// `c`'s residual loses `m` and `p`'s gains it), a sink residual is drawn along
    /// `p -> c` the same way, and where a source and a sink residual meet at one node the
    /// smaller is flow. Each such push is a reparametrisation: every s-t cut's capacity
    /// changes by the same constant (the flow completed), checked case by case on the
    /// two sides of `c` and `p`, so the minimum cuts are those of the network as built
    /// and the flow value is the same (tested against brute force).
    ///
    /// Why: in the expansion moves of the crease refinement every node has a terminal
    /// residual that is small against its arcs, so the search trees of
    /// [`FlowGraph::min_cut`] move the residuals one node at a time along paths as long as
    /// the parts (mesh 318, K = 6: 43.8k augmentations of 190 steps on average in one
    /// move); the pass merges them in one sweep, and the search then augments from the
    /// few nodes where residuals were left (a root, or below an arc the pass saturated).
    /// The cut returned may be another minimum cut than [`FlowGraph::min_cut`]'s when
    /// several exist.
    pub fn min_cut_presolved(&mut self) -> (f64, Vec<bool>) {
        self.init_terminals();
        self.merge_residuals_along_forest();
        self.search()
    }

    /// Both terminal edges of a node carry their smaller capacity as flow at once; the
    /// rest is the node's signed residual `tr_cap` (source > 0, sink < 0).
    fn init_terminals(&mut self) {
        let n = self.n();
        self.flow = (0..n).map(|i| self.to_source[i].min(self.to_sink[i])).sum();
        self.tr_cap = (0..n)
            .map(|i| self.to_source[i] - self.to_sink[i])
            .collect();
    }

    /// The pass of [`FlowGraph::min_cut_presolved`]: a breadth-first forest over the arcs
    /// with residual capacity in either direction (roots in node order), then each node,
    /// deepest first, hands its residual to its parent within the arc's capacity.
    fn merge_residuals_along_forest(&mut self) {
        let n = self.n();
        let eps = 1e-12 * self.max_cap;
        // parent arc (node -> parent) of each node in BFS order; NONE for a root
        let mut parent = vec![NONE; n];
        let mut seen = vec![false; n];
        let mut order: Vec<u32> = Vec::with_capacity(n);
        for r in 0..n {
            if seen[r] {
                continue;
            }
            seen[r] = true;
            let start = order.len();
            order.push(r as u32);
            let mut k = start;
            while k < order.len() {
                let i = order[k] as usize;
                k += 1;
                let mut e = self.head[i];
                while e != NONE {
                    let a = e as usize;
                    let arc = self.arcs[a];
                    let j = arc.to as usize;
                    if !seen[j] && (arc.cap > eps || self.arcs[a ^ 1].cap > eps) {
                        seen[j] = true;
                        // the arc j -> i is the reverse of i -> j
                        parent[j] = (a ^ 1) as u32;
                        order.push(j as u32);
                    }
                    e = arc.next;
                }
            }
        }
        for &c in order.iter().rev() {
            let c = c as usize;
            let a = parent[c];
            if a == NONE {
                continue;
            }
            let a = a as usize;
            let p = self.arcs[a].to as usize;
            let t = self.tr_cap[c];
            // a source residual goes up c -> p, a sink residual is drawn down p -> c
            let m = if t > eps {
                t.min(self.arcs[a].cap)
            } else if t < -eps {
                -((-t).min(self.arcs[a ^ 1].cap))
            } else {
                0.0
            };
            if m.is_nan() || m.abs() <= eps {
                continue;
            }
            self.arcs[a].cap -= m;
            self.arcs[a ^ 1].cap += m;
            self.tr_cap[c] -= m;
            let before = self.tr_cap[p];
            self.tr_cap[p] += m;
            // a source and a sink residual meeting at p: the smaller is flow
            if before * m < 0.0 {
                self.flow += before.abs().min(m.abs());
            }
        }
    }

    /// The Boykov-Kolmogorov searches from the terminal residuals in `tr_cap`.
    fn search(&mut self) -> (f64, Vec<bool>) {
        let n = self.n();
        let eps = 1e-12 * self.max_cap;
        let mut nodes = vec![
            Node {
                ts: 0,
                parent: NONE,
                up: NONE,
                dist: 0,
                sink: false,
                queued: false,
            };
            n
        ];
        let mut q = Queues {
            active: VecDeque::new(),
            orphans: VecDeque::new(),
        };
        for (i, node) in nodes.iter_mut().enumerate() {
            if self.tr_cap[i] > eps || self.tr_cap[i] < -eps {
                node.sink = self.tr_cap[i] < 0.0;
                node.parent = TERMINAL;
                node.dist = 1;
                q.active.push_back(i as u32);
                node.queued = true;
            }
        }
        let mut time: u64 = 0;
        let mut current: Option<usize> = None;
        loop {
            // the node to grow from: the current one if still in a tree, else the next active
            let i = match current.take().filter(|&i| nodes[i].parent != NONE) {
                Some(i) => i,
                None => {
                    let mut found = None;
                    while let Some(i) = q.active.pop_front() {
                        let i = i as usize;
                        nodes[i].queued = false;
                        if nodes[i].parent != NONE {
                            found = Some(i);
                            break;
                        }
                    }
                    match found {
                        Some(i) => i,
                        None => break,
                    }
                }
            };
            // growth: the arc from the source tree to the sink tree, if the trees touch
            let mut middle = NONE;
            let ni = nodes[i];
            let mut e = self.head[i];
            while e != NONE {
                let a = e as usize;
                let arc = self.arcs[a];
                let j = arc.to as usize;
                let res = if ni.sink {
                    self.arcs[a ^ 1].cap
                } else {
                    arc.cap
                };
                if res > eps {
                    let nj = &mut nodes[j];
                    if nj.parent == NONE {
                        nj.sink = ni.sink;
                        nj.parent = (a ^ 1) as u32;
                        nj.up = i as u32;
                        nj.ts = ni.ts;
                        nj.dist = ni.dist + 1;
                        if !nj.queued {
                            nj.queued = true;
                            q.active.push_back(j as u32);
                        }
                    } else if nj.sink != ni.sink {
                        middle = if ni.sink { (a ^ 1) as u32 } else { a as u32 };
                        break;
                    } else if nj.ts <= ni.ts && nj.dist > ni.dist {
                        nj.parent = (a ^ 1) as u32;
                        nj.up = i as u32;
                        nj.ts = ni.ts;
                        nj.dist = ni.dist + 1;
                    }
                }
                e = arc.next;
            }
            time += 1;
            if middle == NONE {
                continue;
            }
            current = Some(i);
            self.augment(middle as usize, &mut nodes, &mut q.orphans, eps);
            // adoption
            while let Some(o) = q.orphans.pop_front() {
                self.adopt(o as usize, time, eps, &mut nodes, &mut q);
            }
        }
        let side = nodes.iter().map(|x| x.parent != NONE && !x.sink).collect();
        (self.flow, side)
    }

    /// Pushes the bottleneck along source -> ... -> tail(a) -> head(a) -> ... -> sink.
    fn augment(&mut self, a: usize, nodes: &mut [Node], orphans: &mut VecDeque<u32>, eps: f64) {
        let tail = self.arcs[a ^ 1].to as usize;
        let head = self.arcs[a].to as usize;
        // bottleneck
        let mut b = self.arcs[a].cap;
        let mut i = tail;
        while nodes[i].parent != TERMINAL {
            let p = nodes[i].parent as usize;
            b = b.min(self.arcs[p ^ 1].cap);
            i = nodes[i].up as usize;
        }
        b = b.min(self.tr_cap[i]);
        let mut i = head;
        while nodes[i].parent != TERMINAL {
            let p = nodes[i].parent as usize;
            b = b.min(self.arcs[p].cap);
            i = nodes[i].up as usize;
        }
        b = b.min(-self.tr_cap[i]);
        // push
        self.arcs[a].cap -= b;
        self.arcs[a ^ 1].cap += b;
        let mut i = tail;
        loop {
            let p = nodes[i].parent;
            if p == TERMINAL {
                self.tr_cap[i] -= b;
                if self.tr_cap[i] <= eps {
                    nodes[i].parent = ORPHAN;
                    orphans.push_back(i as u32);
                }
                break;
            }
            let p = p as usize;
            self.arcs[p].cap += b;
            self.arcs[p ^ 1].cap -= b;
            let up = nodes[i].up as usize;
            if self.arcs[p ^ 1].cap <= eps {
                nodes[i].parent = ORPHAN;
                orphans.push_back(i as u32);
            }
            i = up;
        }
        let mut i = head;
        loop {
            let p = nodes[i].parent;
            if p == TERMINAL {
                self.tr_cap[i] += b;
                if self.tr_cap[i] >= -eps {
                    nodes[i].parent = ORPHAN;
                    orphans.push_back(i as u32);
                }
                break;
            }
            let p = p as usize;
            self.arcs[p ^ 1].cap += b;
            self.arcs[p].cap -= b;
            let up = nodes[i].up as usize;
            if self.arcs[p].cap <= eps {
                nodes[i].parent = ORPHAN;
                orphans.push_back(i as u32);
            }
            i = up;
        }
        self.flow += b;
    }

    /// Finds orphan `i` a new parent in its tree (the one nearest its terminal), or frees
    /// it: its children become orphans and its tree neighbours active.
    fn adopt(&self, i: usize, time: u64, eps: f64, nodes: &mut [Node], q: &mut Queues) {
        const INF: u32 = u32::MAX;
        let si = nodes[i].sink;
        // residual toward i's terminal through arc e (i -> j): j -> i for the source tree
        let res = |e: usize| {
            if si {
                self.arcs[e].cap
            } else {
                self.arcs[e ^ 1].cap
            }
        };
        let mut best = NONE;
        let mut best_up = NONE;
        let mut d_min = INF;
        let mut e = self.head[i];
        while e != NONE {
            let a = e as usize;
            let j = self.arcs[a].to as usize;
            if res(a) > eps && nodes[j].sink == si && nodes[j].parent != NONE {
                // the origin of j: a terminal, or an orphan (then j cannot serve)
                let mut d: u32 = 0;
                let mut k = j;
                loop {
                    let nk = nodes[k];
                    if nk.ts == time {
                        d = d.saturating_add(nk.dist);
                        break;
                    }
                    let p = nk.parent;
                    d = d.saturating_add(1);
                    if p == TERMINAL {
                        nodes[k].ts = time;
                        nodes[k].dist = 1;
                        break;
                    }
                    if p == ORPHAN || p == NONE {
                        d = INF;
                        break;
                    }
                    k = nk.up as usize;
                }
                if d < INF {
                    if d < d_min {
                        best = a as u32;
                        best_up = j as u32;
                        d_min = d;
                    }
                    // mark the path with its distances
                    let mut k = j;
                    let mut dk = d;
                    while nodes[k].ts != time {
                        nodes[k].ts = time;
                        nodes[k].dist = dk;
                        dk = dk.saturating_sub(1);
                        k = nodes[k].up as usize;
                    }
                }
            }
            e = self.arcs[a].next;
        }
        if best != NONE {
            let ni = &mut nodes[i];
            ni.parent = best;
            ni.up = best_up;
            ni.ts = time;
            ni.dist = d_min.saturating_add(1);
            return;
        }
        // no parent: free i
        nodes[i].parent = NONE;
        let mut e = self.head[i];
        while e != NONE {
            let a = e as usize;
            let j = self.arcs[a].to as usize;
            let nj = nodes[j];
            if nj.sink == si && nj.parent != NONE {
                if res(a) > eps && !nj.queued {
                    nodes[j].queued = true;
                    q.active.push_back(j as u32);
                }
                let p = nj.parent;
                if p != TERMINAL && p != ORPHAN && nj.up as usize == i {
                    nodes[j].parent = ORPHAN;
                    q.orphans.push_back(j as u32);
                }
            }
            e = self.arcs[a].next;
        }
    }
}

#[cfg(test)]
#[path = "maxflow_reference.rs"]
mod reference;

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    /// Cut value of a source-side assignment, by definition.
    fn cut_value(n: usize, edges: &[(usize, usize, f64)], side: &[bool]) -> f64 {
        let on_s = |i: usize| {
            if i == n {
                true
            } else if i == n + 1 {
                false
            } else {
                side[i]
            }
        };
        edges
            .iter()
            .filter(|&&(u, v, _)| on_s(u) && !on_s(v))
            .map(|e| e.2)
            .sum()
    }

    #[test]
    fn textbook_network() {
        // CLRS figure 26.1: max flow 23.
        let mut g = FlowGraph::new(4);
        g.add_terminal(0, 16.0, 0.0);
        g.add_terminal(1, 13.0, 0.0);
        for (u, v, c) in [
            (1, 0, 4.0),
            (0, 2, 12.0),
            (2, 1, 9.0),
            (1, 3, 14.0),
            (3, 2, 7.0),
        ] {
            g.add_edge(u, v, c, 0.0);
        }
        g.add_terminal(2, 0.0, 20.0);
        g.add_terminal(3, 0.0, 4.0);
        let (f, side) = g.min_cut();
        assert!((f - 23.0).abs() < 1e-12, "{f}");
        // the minimum cut {s, 0, 1, 3} | {2, t}: 12 + 7 + 4 = 23
        assert_eq!(side, vec![true, true, false, true]);
    }

    #[test]
    fn matches_brute_force_min_cut_on_random_networks() {
        let mut rng = ChaCha8Rng::seed_from_u64(7);
        for trial in 0..200 {
            let n = rng.gen_range(1..=9);
            let mut edges = Vec::new();
            let mut g = FlowGraph::new(n);
            // node n is the source, n + 1 the sink
            for u in 0..n + 2 {
                for v in 0..n + 2 {
                    let direct = u == n && v == n + 1;
                    if u != v && u != n + 1 && v != n && !direct && rng.gen_bool(0.4) {
                        let c = rng.gen_range(0.0..10.0);
                        edges.push((u, v, c));
                        if u == n {
                            g.add_terminal(v, c, 0.0);
                        } else if v == n + 1 {
                            g.add_terminal(u, 0.0, c);
                        } else {
                            g.add_edge(u, v, c, 0.0);
                        }
                    }
                }
            }
            let mut best = f64::INFINITY;
            for mask in 0..1u32 << n {
                let s: Vec<bool> = (0..n).map(|i| mask >> i & 1 == 1).collect();
                best = best.min(cut_value(n, &edges, &s));
            }
            // with and without the residual-merging pass
            let mut h = g.clone();
            for (f, side) in [g.min_cut(), h.min_cut_presolved()] {
                assert!(
                    (f - best).abs() < 1e-9 * (1.0 + best),
                    "trial {trial}: {f} vs {best}"
                );
                // the returned side is a minimum cut, and max flow = min cut
                assert!((cut_value(n, &edges, &side) - best).abs() < 1e-9 * (1.0 + best));
            }
        }
    }

    #[test]
    fn flow_equals_the_returned_cut_on_large_grids() {
        // weak duality: a flow no larger than the capacity of the cut it returns proves
        // both optimal; exercises orphan adoption on graphs too large for brute force
        let mut rng = ChaCha8Rng::seed_from_u64(11);
        for side_len in [30usize, 100] {
            let n = side_len * side_len;
            let mut g = FlowGraph::new(n);
            let mut edges = Vec::new();
            for i in 0..n {
                let (cs, ct) = (rng.gen_range(0.0..1.0f64), rng.gen_range(0.0..1.0f64));
                g.add_terminal(i, cs, ct);
                edges.push((n, i, cs));
                edges.push((i, n + 1, ct));
                let (r, c) = (i / side_len, i % side_len);
                for j in [
                    (c + 1 < side_len).then(|| i + 1),
                    (r + 1 < side_len).then(|| i + side_len),
                ]
                .into_iter()
                .flatten()
                {
                    let (a, b) = (rng.gen_range(0.0..0.7), rng.gen_range(0.0..0.7));
                    g.add_edge(i, j, a, b);
                    edges.push((i, j, a));
                    edges.push((j, i, b));
                }
            }
            let mut h = g.clone();
            let plain = g.min_cut();
            let merged = h.min_cut_presolved();
            for (f, side) in [&plain, &merged] {
                let cut = cut_value(n, &edges, side);
                assert!(
                    (f - cut).abs() < 1e-9 * cut,
                    "{side_len}: flow {f} vs cut {cut}"
                );
                assert!(side.iter().any(|&x| x) && side.iter().any(|&x| !x));
            }
            assert!((plain.0 - merged.0).abs() < 1e-9 * plain.0);
        }
    }

    #[test]
    fn the_packed_layout_is_the_reference_bit_for_bit() {
        // grids with a terminal at every node (the Potts moves' networks), capacities
        // continuous or small integers (many ties, saturations to exactly 0), and some
        // self-loops and parallel edges; flow value bits and every node's side must agree
        let mut rng = ChaCha8Rng::seed_from_u64(23);
        for trial in 0..40 {
            let side_len = [3usize, 10, 40, 90][trial % 4];
            let n = side_len * side_len;
            let ints = trial % 2 == 0;
            let mut draw = |hi: f64| {
                if ints {
                    rng.gen_range(0..4) as f64 * hi / 4.0
                } else {
                    rng.gen_range(0.0..hi)
                }
            };
            let mut specs = Vec::new();
            for i in 0..n {
                specs.push((i, usize::MAX, draw(1.0), draw(1.0)));
                let (r, c) = (i / side_len, i % side_len);
                if c + 1 < side_len {
                    specs.push((i, i + 1, draw(0.7), draw(0.7)));
                }
                if r + 1 < side_len {
                    specs.push((i, i + side_len, draw(0.7), draw(0.7)));
                }
                if i % 17 == 0 {
                    specs.push((i, i, draw(0.5), draw(0.5)));
                    specs.push((i, (i * 7 + 3) % n, draw(0.5), 0.0));
                }
            }
            let mut g = FlowGraph::new(n);
            let mut r = reference::FlowGraph::new(n);
            for &(u, v, a, b) in &specs {
                if v == usize::MAX {
                    g.add_terminal(u, a, b);
                    r.add_terminal(u, a, b);
                } else {
                    g.add_edge(u, v, a, b);
                    r.add_edge(u, v, a, b);
                }
            }
            let (f, side) = g.min_cut();
            let (f0, side0) = r.min_cut();
            assert_eq!(f.to_bits(), f0.to_bits(), "trial {trial}: flow {f} vs {f0}");
            assert_eq!(side, side0, "trial {trial}: cut");
        }
    }

    #[test]
    fn long_path_does_not_overflow_the_stack() {
        // a path of 200k nodes: recursion would need a deep stack
        let n = 200_000;
        let mut g = FlowGraph::new(n);
        g.add_terminal(0, 5.0, 0.0);
        for i in 0..n - 1 {
            g.add_edge(i, i + 1, 3.0 + (i % 7) as f64, 0.0);
        }
        g.add_terminal(n - 1, 0.0, 10.0);
        let (f, side) = g.min_cut();
        assert_eq!(f, 3.0);
        assert!(side[0] && !side[n - 1]);
    }

    /// The Potts moves' regime: terminal residuals tiny against the arcs (a 200 x 200
    /// grid, residuals about 1e-3 of an arc, a weak seam down the middle). The merging
    /// pass must give the same flow as the plain search and a cut of that capacity,
    /// whichever way the residuals' signs fall.
    #[test]
    fn merging_residuals_keeps_the_flow_where_residuals_are_small() {
        let mut rng = ChaCha8Rng::seed_from_u64(5);
        let side_len = 200;
        let n = side_len * side_len;
        for bias in [-0.3, 0.0, 0.3] {
            let mut g = FlowGraph::new(n);
            let mut edges = Vec::new();
            for i in 0..n {
                let (r, c) = (i / side_len, i % side_len);
                let x: f64 = rng.gen_range(-1.0..1.0) + if c < side_len / 2 { bias } else { -bias };
                let (cs, ct) = if x > 0.0 {
                    (1e-3 * x, 0.0)
                } else {
                    (0.0, -1e-3 * x)
                };
                g.add_terminal(i, cs, ct);
                edges.push((n, i, cs));
                edges.push((i, n + 1, ct));
                for j in [
                    (c + 1 < side_len).then(|| i + 1),
                    (r + 1 < side_len).then(|| i + side_len),
                ]
                .into_iter()
                .flatten()
                {
                    let w = if c + 1 == side_len / 2 && j == i + 1 {
                        2e-3
                    } else {
                        1.0
                    };
                    g.add_edge(i, j, w, w);
                    edges.push((i, j, w));
                    edges.push((j, i, w));
                }
            }
            let mut h = g.clone();
            let (f0, s0) = g.min_cut();
            let (f1, s1) = h.min_cut_presolved();
            assert!(
                (f0 - f1).abs() <= 1e-9 * f0.max(1e-300),
                "bias {bias}: {f0} vs {f1}"
            );
            for s in [&s0, &s1] {
                let cut = cut_value(n, &edges, s);
                assert!(
                    (cut - f0).abs() <= 1e-9 * f0,
                    "bias {bias}: cut {cut} vs flow {f0}"
                );
            }
        }
    }
}
