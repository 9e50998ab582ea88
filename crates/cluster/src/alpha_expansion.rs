//! Multi-label Potts energy minimisation by alpha-expansion moves.
//!
//! Minimises `E(l) = sum_i D_i(l_i) + sum_{(i,j,w)} w [l_i != l_j]` over labellings
//! `l in {0..K-1}^n` (Boykov, Veksler, Zabih, "Fast approximate energy minimization via
//! graph cuts", IEEE TPAMI 23(11), 2001). One *expansion move* on label `a` lets every node
//! either keep its label or take `a`; the best such move is a minimum s-t cut
//! ([`crate::maxflow`]) of the graph of Kolmogorov and Zabih ("What energy functions can be
//! minimized via graph cuts?", TPAMI 26(2), 2004), since the Potts term is a metric. With
//! `x_i = 1` meaning "i takes a" (sink side of the cut):
//! - data: `source -> i` of `D_i(a)` (paid when it switches), `i -> sink` of `D_i(l_i)`;
//! - an edge `(i, j, w)` with `l_i = l_j != a`: `i <-> j` of `w` both ways;
//! - with `l_i != l_j`, neither `a`: `w (1 - x_j) + w (1 - x_i) x_j`, i.e. `j -> sink` of
//!   `w` and `i -> j` of `w` (exact on all four cases: `w, w, w, 0`);
//! - with `l_j = a` (fixed): `i -> sink` of `w` (paid when `i` keeps its label).
//!
//! Each move's max-flow is [`FlowGraph::min_cut_presolved`]: the terminal residuals are
//! first merged along a spanning forest (an exact reparametrisation), which on the crease
//! refinement's networks (data terms about 500 times smaller than a boundary edge's
//! weight) took the benchmark's labels stage from 14.2-14.4 to 8.5-10.0 s summed, every
//! `.seg` the same.
//!
//! Moves cycle over the labels until one whole cycle lowers E by no more than a relative
//! 1e-12, or `max_cycles`; a move is kept only when it lowers the exactly recomputed E,
//! so E never rises. The local minimum is within a factor 2 of the global one (Potts), and
//! for K = 2 from a constant labelling the first move is the exact binary optimum.

use crate::maxflow::FlowGraph;
use crate::Error;

/// A Potts problem: `n` nodes, `k` labels, data costs row-major (`data[i * k + l]` = cost
/// of node `i` taking label `l`, any units), and undirected weighted edges `(i, j, w)`
/// (`w >= 0`, the same units; an edge listed twice counts twice).
#[derive(Clone, Copy, Debug)]
pub struct Potts<'a> {
    /// Number of labels K.
    pub k: usize,
    /// Data costs, length `n * k`.
    pub data: &'a [f64],
    /// Edges `(i, j, w)` with `i, j < n`.
    pub edges: &'a [(u32, u32, f64)],
}

impl Potts<'_> {
    /// Number of nodes `n = data.len() / k`.
    pub fn n(&self) -> usize {
        self.data.len() / self.k.max(1)
    }

    /// `E(labels)` as defined in the module docs.
    pub fn energy(&self, labels: &[u32]) -> f64 {
        let k = self.k;
        let d: f64 = labels
            .iter()
            .enumerate()
            .map(|(i, &l)| self.data[i * k + l as usize])
            .sum();
        let s: f64 = self
            .edges
            .iter()
            .filter(|e| labels[e.0 as usize] != labels[e.1 as usize])
            .map(|e| e.2)
            .sum();
        d + s
    }

    fn check(&self, init: &[u32]) -> Result<(), Error> {
        if self.k == 0 {
            return Err(Error::Parameter(
                "alpha expansion needs K >= 1 labels".into(),
            ));
        }
        let n = self.n();
        if self.data.len() != n * self.k || init.len() != n {
            return Err(Error::LengthMismatch {
                what: "initial labels".into(),
                got: init.len(),
                expected: n,
            });
        }
        if let Some(i) = self.data.iter().position(|x| !x.is_finite() || *x < 0.0) {
            return Err(Error::Parameter(format!(
                "data cost {} of node {} is not a finite non-negative number",
                self.data[i],
                i / self.k
            )));
        }
        for &(i, j, w) in self.edges {
            if i as usize >= n || j as usize >= n {
                return Err(Error::OutOfRange {
                    what: "edge node".into(),
                    index: i.max(j) as usize,
                    bound: n,
                });
            }
            if !w.is_finite() || w < 0.0 {
                return Err(Error::Parameter(format!(
                    "edge ({i}, {j}) has weight {w}, not a finite non-negative number"
                )));
            }
        }
        if let Some(&l) = init.iter().find(|&&l| l as usize >= self.k) {
            return Err(Error::OutOfRange {
                what: "initial label".into(),
                index: l as usize,
                bound: self.k,
            });
        }
        Ok(())
    }

    /// The best expansion of `labels` on label `a` (labels taking `a` or keeping theirs),
    /// among the nodes with `free[i]` (all others keep their labels; `None`: every node).
    fn expand(&self, labels: &[u32], a: u32, free: Option<&[bool]>) -> Vec<u32> {
        let k = self.k;
        let is_free = |i: usize| free.is_none_or(|f| f[i]);
        // the network has one node per variable node (free, not already `a`), numbered in
        // node order: the others are fixed, and in a network over all nodes they would be
        // isolated (no arc, no terminal), so leaving them out gives the same max-flow run,
        // step for step, on arrays the size of the band instead of the mesh
        let mut idx = vec![u32::MAX; labels.len()];
        let mut m = 0u32;
        for (i, &l) in labels.iter().enumerate() {
            if l != a && is_free(i) {
                idx[i] = m;
                m += 1;
            }
        }
        let var = |i: usize| idx[i] != u32::MAX;
        let mut g = FlowGraph::new(m as usize);
        for (i, &l) in labels.iter().enumerate() {
            if var(i) {
                g.add_terminal(
                    idx[i] as usize,
                    self.data[i * k + a as usize],
                    self.data[i * k + l as usize],
                );
            }
        }
        for &(i, j, w) in self.edges {
            let (i, j) = (i as usize, j as usize);
            let (li, lj) = (labels[i], labels[j]);
            if w <= 0.0 || i == j {
                continue;
            }
            let (vi, vj) = (idx[i] as usize, idx[j] as usize);
            // a node is variable when free and not already `a`; a fixed node keeps its label
            match (var(i), var(j)) {
                (false, false) => {}
                (true, false) => fixed_neighbour(&mut g, vi, li, lj, a, w),
                (false, true) => fixed_neighbour(&mut g, vj, lj, li, a, w),
                (true, true) if li == lj => g.add_edge(vi, vj, w, w),
                (true, true) => {
                    g.add_terminal(vj, 0.0, w);
                    g.add_edge(vi, vj, w, 0.0);
                }
            }
        }
        let (_, source_side) = g.min_cut_presolved();
        labels
            .iter()
            .zip(&idx)
            .map(|(&l, &v)| {
                if v == u32::MAX || source_side[v as usize] {
                    l
                } else {
                    a
                }
            })
            .collect()
    }

    /// Alpha-expansion from `init`: the labelling reached, its energy and the number of
    /// cycles over the labels run.
    ///
    /// # Errors
    /// [`Error::Parameter`] for K = 0, a negative or non-finite cost or weight;
    /// [`Error::LengthMismatch`] when `init` or `data` do not have n (n * K) entries;
    /// [`Error::OutOfRange`] for an edge node `>= n` or an initial label `>= K`.
    pub fn minimise(
        &self,
        init: &[u32],
        max_cycles: usize,
    ) -> Result<(Vec<u32>, f64, usize), Error> {
        self.minimise_within(init, max_cycles, None)
    }

    /// [`Potts::minimise`] with every expansion move restricted to a band: with
    /// `band = Some(r)`, only the nodes at most `r` edges from a *boundary node* (one with a
    /// neighbour of another label), boundaries as they are when the move starts, may take
    /// the move's label; the others keep theirs (their edges to the band become data
    /// terms, exactly). Each move is then the exact best move within its band, so E still
    /// never rises, and `band = None` (or a band as wide as the graph) is
    /// [`Potts::minimise`] bit for bit. A connected component without a boundary (one
    /// label throughout) is free as a whole, as in an unrestricted move; elsewhere a move
    /// no longer creates a region away from the existing boundaries.
    ///
    /// Why: with data costs that are small against the edge weights (a boundary-length
    /// energy on a fine mesh), the max-flow of a full move pushes flow along paths as long
    /// as the parts, and its cost grows about as n^2 (measured: 6.6 s at 221k faces,
    /// 130 s at 887k); within a band of fixed width the paths are at most about `2 r`
    /// long and the cost is linear in the band's size.
    ///
    /// # Errors
    /// As [`Potts::minimise`].
    pub fn minimise_within(
        &self,
        init: &[u32],
        max_cycles: usize,
        band: Option<usize>,
    ) -> Result<(Vec<u32>, f64, usize), Error> {
        self.check(init)?;
        let adjacency = band.map(|_| Adjacency::new(self.n(), self.edges));
        let mut labels = init.to_vec();
        let mut e = self.energy(&labels);
        let mut cycles = 0;
        while cycles < max_cycles {
            cycles += 1;
            let start = e;
            for a in 0..self.k as u32 {
                let free = match (&adjacency, band) {
                    (Some(adj), Some(r)) => Some(adj.band(&labels, r)),
                    _ => None,
                };
                let cand = self.expand(&labels, a, free.as_deref());
                let ec = self.energy(&cand);
                if ec < e {
                    labels = cand;
                    e = ec;
                }
            }
            if start - e <= 1e-12 * start.abs() {
                break;
            }
        }
        Ok((labels, e, cycles))
    }
}

/// `i` is variable (label `li`, may take `a`), its neighbour keeps `lj`: the edge costs `w`
/// when `i` takes `a != lj` (source -> i) and when `i` keeps `li != lj` (i -> sink).
fn fixed_neighbour(g: &mut FlowGraph, i: usize, li: u32, lj: u32, a: u32, w: f64) {
    let take = if a != lj { w } else { 0.0 };
    let keep = if li != lj { w } else { 0.0 };
    g.add_terminal(i, take, keep);
}

/// The node adjacency of a Potts problem's edges (CSR) and its connected components, for
/// the band of [`Potts::minimise_within`] (built once per minimisation).
struct Adjacency {
    offsets: Vec<usize>,
    targets: Vec<u32>,
    /// Component of every node ([`mesh_io::topology::csr_components`]) and their count.
    component: Vec<u32>,
    components: usize,
}

impl Adjacency {
    fn new(n: usize, edges: &[(u32, u32, f64)]) -> Self {
        let mut offsets = vec![0usize; n + 1];
        for &(i, j, _) in edges {
            offsets[i as usize + 1] += 1;
            offsets[j as usize + 1] += 1;
        }
        for i in 0..n {
            offsets[i + 1] += offsets[i];
        }
        let mut fill = offsets.clone();
        let mut targets = vec![0u32; offsets[n]];
        for &(i, j, _) in edges {
            for (s, t) in [(i, j), (j, i)] {
                targets[fill[s as usize]] = t;
                fill[s as usize] += 1;
            }
        }
        let (component, components) = mesh_io::topology::csr_components(&offsets, &targets);
        Adjacency {
            offsets,
            targets,
            component,
            components,
        }
    }

    /// Nodes at most `r` edges from a boundary node of `labels` (breadth-first), and every
    /// node of a component without a boundary (one label throughout: free as a whole, as
    /// in an unrestricted move, so a band of any width gives that move). O(n + E).
    fn band(&self, labels: &[u32], r: usize) -> Vec<bool> {
        let n = labels.len();
        let nb = |i: usize| &self.targets[self.offsets[i]..self.offsets[i + 1]];
        let mut dist = vec![usize::MAX; n];
        let mut bounded = vec![false; self.components];
        let mut queue = std::collections::VecDeque::new();
        for i in 0..n {
            if nb(i).iter().any(|&j| labels[j as usize] != labels[i]) {
                dist[i] = 0;
                bounded[self.component[i] as usize] = true;
                queue.push_back(i);
            }
        }
        while let Some(i) = queue.pop_front() {
            if dist[i] >= r {
                continue;
            }
            for &j in nb(i) {
                let j = j as usize;
                if dist[j] == usize::MAX {
                    dist[j] = dist[i] + 1;
                    queue.push_back(j);
                }
            }
        }
        (0..n)
            .map(|i| dist[i] <= r || !bounded[self.component[i] as usize])
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    fn random_problem(
        rng: &mut ChaCha8Rng,
        n: usize,
        k: usize,
    ) -> (Vec<f64>, Vec<(u32, u32, f64)>) {
        let data = (0..n * k).map(|_| rng.gen_range(0.0..4.0)).collect();
        let mut edges = Vec::new();
        for i in 0..n {
            for j in i + 1..n {
                if rng.gen_bool(0.35) {
                    edges.push((i as u32, j as u32, rng.gen_range(0.0..2.0)));
                }
            }
        }
        (data, edges)
    }

    fn brute_force(p: &Potts) -> f64 {
        let (n, k) = (p.n(), p.k);
        let mut best = f64::INFINITY;
        let mut l = vec![0u32; n];
        loop {
            best = best.min(p.energy(&l));
            let mut i = 0;
            while i < n {
                l[i] += 1;
                if (l[i] as usize) < k {
                    break;
                }
                l[i] = 0;
                i += 1;
            }
            if i == n {
                return best;
            }
        }
    }

    #[test]
    fn two_labels_from_a_constant_labelling_is_the_exact_optimum() {
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        for trial in 0..100 {
            let n = rng.gen_range(1..=11);
            let (data, edges) = random_problem(&mut rng, n, 2);
            let p = Potts {
                k: 2,
                data: &data,
                edges: &edges,
            };
            let (l, e, _) = p.minimise(&vec![0; n], 10).unwrap();
            let best = brute_force(&p);
            assert!(
                (e - best).abs() < 1e-9,
                "trial {trial}: {e} vs optimum {best}"
            );
            assert!((p.energy(&l) - e).abs() < 1e-12);
        }
    }

    #[test]
    fn never_raises_the_energy_and_stays_within_twice_the_optimum() {
        let mut rng = ChaCha8Rng::seed_from_u64(5);
        for trial in 0..60 {
            let n = rng.gen_range(1..=8);
            let k = rng.gen_range(2..=4);
            let (data, edges) = random_problem(&mut rng, n, k);
            let p = Potts {
                k,
                data: &data,
                edges: &edges,
            };
            let init: Vec<u32> = (0..n).map(|_| rng.gen_range(0..k as u32)).collect();
            let (l, e, _) = p.minimise(&init, 20).unwrap();
            assert!(e <= p.energy(&init) + 1e-12, "trial {trial}");
            assert!((p.energy(&l) - e).abs() < 1e-12);
            let best = brute_force(&p);
            assert!(
                e <= 2.0 * best + 1e-9,
                "trial {trial}: {e} vs optimum {best}"
            );
            // a local minimum: no single expansion lowers it
            for a in 0..k as u32 {
                assert!(p.energy(&p.expand(&l, a, None)) >= e - 1e-9);
            }
        }
    }

    #[test]
    fn a_restricted_move_is_the_best_move_within_its_band_and_never_raises_the_energy() {
        let mut rng = ChaCha8Rng::seed_from_u64(9);
        for trial in 0..150 {
            let n = rng.gen_range(2..=10);
            let k = rng.gen_range(2..=4);
            let (data, edges) = random_problem(&mut rng, n, k);
            let p = Potts {
                k,
                data: &data,
                edges: &edges,
            };
            let init: Vec<u32> = (0..n).map(|_| rng.gen_range(0..k as u32)).collect();
            let free: Vec<bool> = (0..n).map(|_| rng.gen_bool(0.6)).collect();
            let a = rng.gen_range(0..k as u32);
            let got = p.expand(&init, a, Some(&free));
            // only free nodes move, and only to a
            for i in 0..n {
                assert!(
                    got[i] == init[i] || (free[i] && got[i] == a),
                    "trial {trial}"
                );
            }
            // brute force over every subset of the variable nodes taking a
            let var: Vec<usize> = (0..n).filter(|&i| free[i] && init[i] != a).collect();
            let mut best = f64::INFINITY;
            for mask in 0u32..1 << var.len() {
                let mut l = init.clone();
                for (b, &i) in var.iter().enumerate() {
                    if mask >> b & 1 == 1 {
                        l[i] = a;
                    }
                }
                best = best.min(p.energy(&l));
            }
            assert!((p.energy(&got) - best).abs() <= 1e-9, "trial {trial}");
            // whole runs with a band: E never rises
            for r in [0, 1, 2] {
                let (l, e, _) = p.minimise_within(&init, 5, Some(r)).unwrap();
                assert!(e <= p.energy(&init) + 1e-12, "trial {trial}, band {r}");
                assert!((p.energy(&l) - e).abs() < 1e-9);
            }
        }
    }

    #[test]
    fn a_band_as_wide_as_the_graph_is_the_unrestricted_minimisation() {
        let mut rng = ChaCha8Rng::seed_from_u64(13);
        for trial in 0..100 {
            let n = rng.gen_range(2..=40);
            let k = rng.gen_range(2..=5);
            let (data, mut edges) = random_problem(&mut rng, n, k);
            // sparse graphs with several components, some of one label only
            edges.retain(|_| rng.gen_bool(0.15));
            let p = Potts {
                k,
                data: &data,
                edges: &edges,
            };
            let init: Vec<u32> = (0..n).map(|_| rng.gen_range(0..k as u32)).collect();
            let full = p.minimise(&init, 4).unwrap();
            let wide = p.minimise_within(&init, 4, Some(n)).unwrap();
            assert_eq!(full.0, wide.0, "trial {trial}");
            assert_eq!(full.1.to_bits(), wide.1.to_bits(), "trial {trial}");
        }
    }

    #[test]
    fn a_band_limits_how_far_one_move_reaches() {
        // a chain of 40 nodes, all label 0 but the last; every node prefers label 1 and
        // the edges are cheap: the full move on label 1 relabels the whole chain, a move
        // within a band of 3 only the nodes up to 3 edges from the boundary nodes 38, 39
        let n = 40;
        let mut data = Vec::new();
        for _ in 0..n {
            data.extend([1.0, 0.0]);
        }
        let edges: Vec<(u32, u32, f64)> = (0..n as u32 - 1).map(|i| (i, i + 1, 0.1)).collect();
        let p = Potts {
            k: 2,
            data: &data,
            edges: &edges,
        };
        let mut init = vec![0u32; n];
        init[n - 1] = 1;
        let (full, _, _) = p.minimise(&init, 1).unwrap();
        assert!(full.iter().all(|&l| l == 1));
        let (banded, e, _) = p.minimise_within(&init, 1, Some(3)).unwrap();
        // boundary nodes 38 and 39; within 3 edges of them: 35..=39
        let expect: Vec<u32> = (0..n).map(|i| u32::from(i >= 35)).collect();
        assert_eq!(banded, expect);
        assert!((e - p.energy(&expect)).abs() < 1e-12);
        // a constant labelling has no boundary: its component is free as a whole, and the
        // move on label 1 relabels it all, as the unrestricted move does
        let (all, _, _) = p.minimise_within(&[0; 40], 1, Some(5)).unwrap();
        assert!(all.iter().all(|&l| l == 1));
    }

    #[test]
    fn known_cut_on_a_chain() {
        // five nodes in a chain; nodes 0-1 prefer label 0, 3-4 prefer 1, node 2 is
        // indifferent; the edge (2, 3) is cheap (a crease), the others dear: the cut goes
        // there.
        let data = [0.0, 5.0, 0.0, 5.0, 1.0, 1.0, 5.0, 0.0, 5.0, 0.0];
        let edges = [(0, 1, 3.0), (1, 2, 3.0), (2, 3, 0.5), (3, 4, 3.0)];
        let p = Potts {
            k: 2,
            data: &data,
            edges: &edges,
        };
        let (l, e, _) = p.minimise(&[1, 1, 1, 1, 1], 10).unwrap();
        assert_eq!(l, vec![0, 0, 0, 1, 1]);
        assert!((e - 1.5).abs() < 1e-12);
    }

    #[test]
    fn bad_input_is_an_error() {
        let data = [0.0, 1.0];
        let p = Potts {
            k: 2,
            data: &data,
            edges: &[(0, 3, 1.0)],
        };
        assert!(matches!(p.minimise(&[0], 5), Err(Error::OutOfRange { .. })));
        let p = Potts {
            k: 2,
            data: &data,
            edges: &[(0, 0, -1.0)],
        };
        assert!(matches!(p.minimise(&[0], 5), Err(Error::Parameter(_))));
        let nan = [f64::NAN, 1.0];
        let p = Potts {
            k: 2,
            data: &nan,
            edges: &[],
        };
        assert!(matches!(p.minimise(&[0], 5), Err(Error::Parameter(_))));
        let p = Potts {
            k: 2,
            data: &data,
            edges: &[],
        };
        assert!(matches!(p.minimise(&[2], 5), Err(Error::OutOfRange { .. })));
        assert!(matches!(
            p.minimise(&[0, 0], 5),
            Err(Error::LengthMismatch { .. })
        ));
    }
}
