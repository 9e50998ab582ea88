//! The Boykov-Kolmogorov max-flow as it was before the packed layout of
//! [`super::FlowGraph`] (one array per field): the tests' reference, which the packed one
//! must match bit for bit (flow value and cut).
#![allow(dead_code)]

use std::collections::VecDeque;

/// A flow network on nodes `0..n` plus a source and a sink, built edge by edge.
#[derive(Clone, Debug)]
pub struct FlowGraph {
    head: Vec<u32>,
    next: Vec<u32>,
    to: Vec<u32>,
    cap: Vec<f64>,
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

impl FlowGraph {
    /// An empty network on `n` inner nodes (`0..n`), with a source and a sink.
    pub fn new(n: usize) -> Self {
        FlowGraph {
            head: vec![NONE; n],
            next: Vec::new(),
            to: Vec::new(),
            cap: Vec::new(),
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
        self.to.push(v as u32);
        self.cap.push(c);
        self.next.push(self.head[u]);
        self.head[u] = (self.to.len() - 1) as u32;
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
        let n = self.n();
        let eps = 1e-12 * self.max_cap;
        // both terminal edges of a node carry their smaller capacity as flow at once
        self.flow = (0..n).map(|i| self.to_source[i].min(self.to_sink[i])).sum();
        self.tr_cap = (0..n)
            .map(|i| self.to_source[i] - self.to_sink[i])
            .collect();
        let mut parent = vec![NONE; n];
        let mut sink = vec![false; n];
        let mut ts = vec![0u64; n];
        let mut dist = vec![0u32; n];
        let mut active = VecDeque::new();
        let mut queued = vec![false; n];
        let mut orphans: VecDeque<u32> = VecDeque::new();
        for i in 0..n {
            if self.tr_cap[i] > eps || self.tr_cap[i] < -eps {
                sink[i] = self.tr_cap[i] < 0.0;
                parent[i] = TERMINAL;
                dist[i] = 1;
                active.push_back(i as u32);
                queued[i] = true;
            }
        }
        let mut time: u64 = 0;
        let mut current: Option<usize> = None;
        loop {
            // the node to grow from: the current one if still in a tree, else the next active
            let i = match current.take().filter(|&i| parent[i] != NONE) {
                Some(i) => i,
                None => {
                    let mut found = None;
                    while let Some(i) = active.pop_front() {
                        let i = i as usize;
                        queued[i] = false;
                        if parent[i] != NONE {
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
            let mut e = self.head[i];
            while e != NONE {
                let a = e as usize;
                let j = self.to[a] as usize;
                let res = if sink[i] {
                    self.cap[a ^ 1]
                } else {
                    self.cap[a]
                };
                if res > eps {
                    if parent[j] == NONE {
                        sink[j] = sink[i];
                        parent[j] = (a ^ 1) as u32;
                        ts[j] = ts[i];
                        dist[j] = dist[i] + 1;
                        if !queued[j] {
                            queued[j] = true;
                            active.push_back(j as u32);
                        }
                    } else if sink[j] != sink[i] {
                        middle = if sink[i] { (a ^ 1) as u32 } else { a as u32 };
                        break;
                    } else if ts[j] <= ts[i] && dist[j] > dist[i] {
                        parent[j] = (a ^ 1) as u32;
                        ts[j] = ts[i];
                        dist[j] = dist[i] + 1;
                    }
                }
                e = self.next[a];
            }
            time += 1;
            if middle == NONE {
                continue;
            }
            current = Some(i);
            self.augment(middle as usize, &mut parent, &mut orphans, eps);
            // adoption
            while let Some(o) = orphans.pop_front() {
                self.adopt(
                    o as usize,
                    time,
                    eps,
                    (&mut parent, &sink, &mut ts, &mut dist),
                    (&mut active, &mut queued, &mut orphans),
                );
            }
        }
        let side = (0..n).map(|i| parent[i] != NONE && !sink[i]).collect();
        (self.flow, side)
    }

    /// Pushes the bottleneck along source -> ... -> tail(a) -> head(a) -> ... -> sink.
    fn augment(&mut self, a: usize, parent: &mut [u32], orphans: &mut VecDeque<u32>, eps: f64) {
        let tail = self.to[a ^ 1] as usize;
        let head = self.to[a] as usize;
        // bottleneck
        let mut b = self.cap[a];
        let mut i = tail;
        while parent[i] != TERMINAL {
            let p = parent[i] as usize;
            b = b.min(self.cap[p ^ 1]);
            i = self.to[p] as usize;
        }
        b = b.min(self.tr_cap[i]);
        let mut i = head;
        while parent[i] != TERMINAL {
            let p = parent[i] as usize;
            b = b.min(self.cap[p]);
            i = self.to[p] as usize;
        }
        b = b.min(-self.tr_cap[i]);
        // push
        self.cap[a] -= b;
        self.cap[a ^ 1] += b;
        let mut i = tail;
        loop {
            let p = parent[i];
            if p == TERMINAL {
                self.tr_cap[i] -= b;
                if self.tr_cap[i] <= eps {
                    parent[i] = ORPHAN;
                    orphans.push_back(i as u32);
                }
                break;
            }
            let p = p as usize;
            self.cap[p] += b;
            self.cap[p ^ 1] -= b;
            let up = self.to[p] as usize;
            if self.cap[p ^ 1] <= eps {
                parent[i] = ORPHAN;
                orphans.push_back(i as u32);
            }
            i = up;
        }
        let mut i = head;
        loop {
            let p = parent[i];
            if p == TERMINAL {
                self.tr_cap[i] += b;
                if self.tr_cap[i] >= -eps {
                    parent[i] = ORPHAN;
                    orphans.push_back(i as u32);
                }
                break;
            }
            let p = p as usize;
            self.cap[p ^ 1] += b;
            self.cap[p] -= b;
            let up = self.to[p] as usize;
            if self.cap[p] <= eps {
                parent[i] = ORPHAN;
                orphans.push_back(i as u32);
            }
            i = up;
        }
        self.flow += b;
    }

    /// Finds orphan `i` a new parent in its tree (the one nearest its terminal), or frees
    /// it: its children become orphans and its tree neighbours active.
    #[allow(clippy::type_complexity)]
    fn adopt(
        &self,
        i: usize,
        time: u64,
        eps: f64,
        (parent, sink, ts, dist): (&mut [u32], &[bool], &mut [u64], &mut [u32]),
        (active, queued, orphans): (&mut VecDeque<u32>, &mut [bool], &mut VecDeque<u32>),
    ) {
        const INF: u32 = u32::MAX;
        let si = sink[i];
        // residual toward i's terminal through arc e (i -> j): j -> i for the source tree
        let res = |e: usize| if si { self.cap[e] } else { self.cap[e ^ 1] };
        let mut best = NONE;
        let mut d_min = INF;
        let mut e = self.head[i];
        while e != NONE {
            let a = e as usize;
            let j = self.to[a] as usize;
            if res(a) > eps && sink[j] == si && parent[j] != NONE {
                // the origin of j: a terminal, or an orphan (then j cannot serve)
                let mut d: u32 = 0;
                let mut k = j;
                loop {
                    if ts[k] == time {
                        d = d.saturating_add(dist[k]);
                        break;
                    }
                    let p = parent[k];
                    d = d.saturating_add(1);
                    if p == TERMINAL {
                        ts[k] = time;
                        dist[k] = 1;
                        break;
                    }
                    if p == ORPHAN || p == NONE {
                        d = INF;
                        break;
                    }
                    k = self.to[p as usize] as usize;
                }
                if d < INF {
                    if d < d_min {
                        best = a as u32;
                        d_min = d;
                    }
                    // mark the path with its distances
                    let mut k = j;
                    let mut dk = d;
                    while ts[k] != time {
                        ts[k] = time;
                        dist[k] = dk;
                        dk = dk.saturating_sub(1);
                        k = self.to[parent[k] as usize] as usize;
                    }
                }
            }
            e = self.next[a];
        }
        if best != NONE {
            parent[i] = best;
            ts[i] = time;
            dist[i] = d_min.saturating_add(1);
            return;
        }
        // no parent: free i
        parent[i] = NONE;
        let mut e = self.head[i];
        while e != NONE {
            let a = e as usize;
            let j = self.to[a] as usize;
            if sink[j] == si && parent[j] != NONE {
                if res(a) > eps && !queued[j] {
                    queued[j] = true;
                    active.push_back(j as u32);
                }
                let p = parent[j];
                if p != TERMINAL && p != ORPHAN && self.to[p as usize] as usize == i {
                    parent[j] = ORPHAN;
                    orphans.push_back(j as u32);
                }
            }
            e = self.next[a];
        }
    }
}
