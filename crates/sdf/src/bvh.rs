//! Bounding volume hierarchy over a mesh's triangles answering closest-hit ray queries.
//!
//! Build: binned surface area heuristic (Wald, "On fast construction of SAH-based bounding
//! volume hierarchies", IEEE RT 2007): at each node the triangle centroids are binned into
//! 16 bins per axis and the split minimising `A_L P_L + A_R P_R` (surface areas of the
//! child boxes times their numbers of 4-triangle packets, `P = ceil(N / 4)`) is taken
//! when `C_t + (A_L P_L + A_R P_R) / A < P` (node visit cost `C_t = 0.5` packet tests,
//! the best of 0, 0.25, 0.5, 1, 2 by instruction count on PSB meshes 1 and 21); nodes
//! above 8 triangles are always split (object median when every centroid falls in one
//! bin). The three axes are binned in one pass over the node's triangles, each box grown
//! into its bins by one SSE min and max (the per-axis passes' split bit for bit, tested;
//! the build of PSB mesh 1 took 5.97 -> 4.70 ms, of a 20k-face icosphere 18.5 -> 11.2 ms,
//! criterion, 2026-12-24). Subtrees from [`PAR_BUILD_FROM`] triangles build their two
//! children in parallel, into the layout of the sequential loop (the same tree bit for
//! bit). The binary tree is then collapsed into a 4-wide tree (each 4-wide node takes the
//! children of its binary node, repeatedly opening the inner child of largest area until
//! it has four; Wald, Benthin, Boulos, "Getting rid of packets", IEEE RT 2008), whose
//! four child boxes are tested at once with SSE; leaf triangles are stored in packets of
//! four and also tested four at a time. Traversal keeps an explicit stack of deferred
//! children with their entry distances, descends into the nearest hit child first and
//! drops deferred children entered beyond the best hit.
//!
//! Intersection: Möller–Trumbore ("Fast, minimum storage ray/triangle intersection",
//! J. Graphics Tools 1997) in `f32` on coordinates relative to the bounding box centre,
//! edges inclusive and widened by [`BARY_EPS`] (`u, v >= -eps`, `u + v <= 1 + eps`),
//! `det == 0` (ray parallel to the plane) never hits. Without the widening, `f32`
//! rounding let a ray through a shared vertex or edge miss every triangle around it
//! (found against Embree's watertight test: the axis ray of an icosphere vertex, through
//! the antipodal vertex, hit nothing); with it, such a ray hits one of them, at the same
//! distance up to rounding. Node boxes are widened by `1e-5` of the scene's bounding box diagonal
//! so that `f32` rounding never culls a triangle lying on a box face. Hit distances
//! therefore carry a relative error of about `1e-6` of the scene size.
//!
//! Zero-area triangles (`(b - a) x (c - a) == 0` in `f64`) and triangles with an
//! out-of-range index are left out, as CGAL's SDF leaves out collinear faces.

use mesh_io::Mesh;
use std::mem::MaybeUninit;

/// Widening of the barycentric inside test, about 8 `f32` ulps of 1 (see the module
/// documentation).
pub const BARY_EPS: f32 = 1.0 / (1 << 20) as f32;

mod packet8;
pub use packet8::PACKET;

const BINS: usize = 16;
const MAX_LEAF: usize = 8;
const STACK: usize = 192;
/// Cost of visiting a node relative to one 4-triangle packet test, in the SAH.
const TRAVERSAL_COST: f32 = 0.5;

/// A ray hit: `origin + t * dir` lies on triangle `tri` (index into `mesh.triangles`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Hit {
    /// Ray parameter, in units of `|dir|` (mesh units for a unit `dir`), `0 < t <= tmax`.
    pub t: f64,
    /// Index of the hit triangle in the mesh the BVH was built from.
    pub tri: u32,
}

#[derive(Clone, Copy, Debug, Default)]
#[repr(C, align(32))]
struct Node {
    lo: [f32; 3],
    /// Interior: index of the left child (right child = left + 1). Leaf: first triangle in build order.
    first: u32,
    hi: [f32; 3],
    /// 0 for an interior node, else the number of triangles of the leaf.
    count: u32,
}

#[derive(Clone, Copy, Debug, Default)]
#[repr(C, align(64))]
struct Pair([Node; 2]);

impl Node {
    fn area(&self) -> f32 {
        let [a, b, c] = self.lo;
        let [d, e, f] = self.hi;
        Aabb {
            lo: [a, b, c, 0.0],
            hi: [d, e, f, 0.0],
        }
        .half_area()
    }
}

/// Flag of [`Node4::child`] for a leaf slot (the rest is its first packet in `Bvh::tris`).
const LEAF: u32 = 1 << 31;

/// A 4-wide node: child boxes in structure-of-arrays form (`bounds[row][slot]`), for each
/// slot either an inner node index, or `LEAF | first packet` with `count` packets;
/// unused slots have `count == EMPTY` and NaN coordinates (never hit, see `Ray::slab4`).
#[derive(Clone, Copy, Debug)]
#[repr(C, align(64))]
struct Node4 {
    /// rows 0..3: `lo` x, y, z of the four slots; rows 3..6: `hi` x, y, z
    bounds: [[f32; 4]; 6],
    child: [u32; 4],
    count: [u32; 4],
}

const EMPTY: u32 = u32::MAX;

impl Node4 {
    const EMPTY: Node4 = Node4 {
        bounds: [[f32::NAN; 4]; 6],
        child: [0; 4],
        count: [EMPTY; 4],
    };
    fn set(&mut self, slot: usize, b: &Node, child: u32, count: u32) {
        for k in 0..3 {
            self.bounds[k][slot] = b.lo[k];
            self.bounds[k + 3][slot] = b.hi[k];
        }
        self.child[slot] = child;
        self.count[slot] = count;
    }
}

#[derive(Clone, Copy, Debug)]
#[repr(C)]
struct Tri {
    v0: [f32; 3],
    e1: [f32; 3],
    e2: [f32; 3],
}

/// Four triangles of one leaf in structure-of-arrays form (`v0[axis][lane]`); unused
/// lanes are NaN and never hit.
#[derive(Clone, Copy, Debug)]
#[repr(C, align(16))]
struct Tri4 {
    v0: [[f32; 4]; 3],
    e1: [[f32; 4]; 3],
    e2: [[f32; 4]; 3],
}

impl Tri4 {
    /// Packs up to four triangles.
    fn pack(tris: &[Tri]) -> Tri4 {
        let mut p = Tri4 {
            v0: [[f32::NAN; 4]; 3],
            e1: [[f32::NAN; 4]; 3],
            e2: [[f32::NAN; 4]; 3],
        };
        for (l, t) in tris.iter().take(4).enumerate() {
            for k in 0..3 {
                p.v0[k][l] = t.v0[k];
                p.e1[k][l] = t.e1[k];
                p.e2[k][l] = t.e2[k];
            }
        }
        p
    }
}

/// A BVH over the non-degenerate triangles of a mesh (module docs). Immutable after
/// [`Bvh::new`]; queries are `&self` and may run from many threads.
#[derive(Clone, Debug)]
pub struct Bvh {
    /// 4-wide nodes, root first.
    nodes: Vec<Node4>,
    /// Leaf triangles in packets of four; a leaf is a run of packets.
    tris: Vec<Tri4>,
    /// Mesh triangle index per packet lane (`u32::MAX` for unused lanes).
    lane_ids: Vec<[u32; 4]>,
    /// Mesh triangle indices in leaf order.
    ids: Vec<u32>,
    center: [f64; 3],
    lo: [f64; 3],
    hi: [f64; 3],
}

/// A box of the build, in the BVH's centred `f32` frame: lanes 0-2 are x, y, z, lane 3
/// is padding (every box and centroid carries 0 there, so it never matters), so that a
/// [`Aabb::grow`] is one SSE min and one max instead of six scalar selects.
#[derive(Clone, Copy)]
#[repr(C, align(16))]
struct Aabb {
    lo: [f32; 4],
    hi: [f32; 4],
}

impl Aabb {
    const EMPTY: Aabb = Aabb {
        lo: [f32::INFINITY; 4],
        hi: [f32::NEG_INFINITY; 4],
    };
    /// The box of one point (lane 3 of `p` should be 0).
    fn point(p: [f32; 4]) -> Aabb {
        Aabb { lo: p, hi: p }
    }
    // plain comparisons (coordinates are finite): cheaper than NaN-aware `f32::min`;
    // `lo = b < lo ? b : lo`, `hi = b > hi ? b : hi` per lane, which is exactly what
    // `minps(b, lo)` and `maxps(b, hi)` compute (ties and signed zeros included)
    fn grow_point(&mut self, p: [f32; 4]) {
        self.grow(&Aabb::point(p));
    }
    #[inline]
    fn grow(&mut self, b: &Aabb) {
        #[cfg(target_arch = "x86_64")]
        {
            use std::arch::x86_64::*;
            // SAFETY: SSE is part of x86_64; the arrays are four f32, 16-byte aligned
            unsafe {
                let lo = _mm_min_ps(_mm_load_ps(b.lo.as_ptr()), _mm_load_ps(self.lo.as_ptr()));
                let hi = _mm_max_ps(_mm_load_ps(b.hi.as_ptr()), _mm_load_ps(self.hi.as_ptr()));
                _mm_store_ps(self.lo.as_mut_ptr(), lo);
                _mm_store_ps(self.hi.as_mut_ptr(), hi);
            }
        }
        #[cfg(not(target_arch = "x86_64"))]
        self.grow_scalar(b);
    }
    /// [`Aabb::grow`] one lane at a time (the reference, and the other architectures').
    #[cfg_attr(target_arch = "x86_64", allow(dead_code))]
    fn grow_scalar(&mut self, b: &Aabb) {
        for k in 0..4 {
            self.lo[k] = if b.lo[k] < self.lo[k] {
                b.lo[k]
            } else {
                self.lo[k]
            };
            self.hi[k] = if b.hi[k] > self.hi[k] {
                b.hi[k]
            } else {
                self.hi[k]
            };
        }
    }
    fn half_area(&self) -> f32 {
        let d = [
            self.hi[0] - self.lo[0],
            self.hi[1] - self.lo[1],
            self.hi[2] - self.lo[2],
        ];
        if d[0] < 0.0 {
            return 0.0;
        }
        d[0] * d[1] + d[1] * d[2] + d[2] * d[0]
    }
}

impl Bvh {
    /// Builds the hierarchy over `mesh`'s triangles (module docs). Never fails: an empty
    /// mesh, or one whose triangles are all degenerate, gives a BVH that never hits.
    /// Cost `O(T log T)` time, about `100 T` bytes.
    pub fn new(mesh: &Mesh) -> Bvh {
        let nv = mesh.vertices.len();
        let mut keep: Vec<u32> = Vec::with_capacity(mesh.triangles.len());
        let mut lo = [f64::INFINITY; 3];
        let mut hi = [f64::NEG_INFINITY; 3];
        for (t, tri) in mesh.triangles.iter().enumerate() {
            if tri.iter().any(|&i| i as usize >= nv) {
                continue;
            }
            let [a, b, c] = tri.map(|i| mesh.vertices[i as usize]);
            let n = mesh_io::vec3::cross(mesh_io::vec3::sub(b, a), mesh_io::vec3::sub(c, a));
            let l2 = mesh_io::vec3::dot(n, n);
            if !(l2 > 0.0 && l2.is_finite()) {
                continue;
            }
            for p in [a, b, c] {
                for k in 0..3 {
                    lo[k] = lo[k].min(p[k]);
                    hi[k] = hi[k].max(p[k]);
                }
            }
            keep.push(t as u32);
        }
        if keep.is_empty() {
            return Bvh {
                nodes: Vec::new(),
                tris: Vec::new(),
                lane_ids: Vec::new(),
                ids: Vec::new(),
                center: [0.0; 3],
                lo: [0.0; 3],
                hi: [0.0; 3],
            };
        }
        let center = [
            0.5 * (lo[0] + hi[0]),
            0.5 * (lo[1] + hi[1]),
            0.5 * (lo[2] + hi[2]),
        ];
        let rel = |p: [f64; 3]| -> [f32; 3] {
            [
                (p[0] - center[0]) as f32,
                (p[1] - center[1]) as f32,
                (p[2] - center[2]) as f32,
            ]
        };
        let diag = mesh_io::vec3::norm(mesh_io::vec3::sub(hi, lo));
        let pad = (1e-5 * diag) as f32 + f32::MIN_POSITIVE;

        let n = keep.len();
        let mut boxes = Vec::with_capacity(n);
        let mut cents = Vec::with_capacity(n);
        let mut verts = Vec::with_capacity(n);
        for &t in &keep {
            let v = mesh.triangles[t as usize].map(|i| rel(mesh.vertices[i as usize]));
            let mut b = Aabb::EMPTY;
            for p in v {
                b.grow_point([p[0], p[1], p[2], 0.0]);
            }
            cents.push([
                0.5 * (b.lo[0] + b.hi[0]),
                0.5 * (b.lo[1] + b.hi[1]),
                0.5 * (b.lo[2] + b.hi[2]),
                0.0,
            ]);
            boxes.push(b);
            verts.push(v);
        }
        let mut order: Vec<u32> = (0..n as u32).collect();
        let ctx = BuildCtx {
            boxes: &boxes,
            cents: &cents,
            pad,
        };
        let pairs = build_subtree(&mut order, 0, &ctx);
        let flat: Vec<Tri> = order
            .iter()
            .map(|&i| {
                let [a, b, c] = verts[i as usize];
                Tri {
                    v0: a,
                    e1: [b[0] - a[0], b[1] - a[1], b[2] - a[2]],
                    e2: [c[0] - a[0], c[1] - a[1], c[2] - a[2]],
                }
            })
            .collect();
        let ids: Vec<u32> = order.iter().map(|&i| keep[i as usize]).collect();
        let mut tris: Vec<Tri4> = Vec::with_capacity(n / 2 + 1);
        let mut lane_ids: Vec<[u32; 4]> = Vec::with_capacity(n / 2 + 1);
        // packets of the binary leaf `b`: (LEAF | first packet, packet count)
        let mut leaf = |b: &Node| -> (u32, u32) {
            let first = tris.len();
            let (s, e) = (b.first as usize, (b.first + b.count) as usize);
            for c in (s..e).step_by(4) {
                let ce = (c + 4).min(e);
                tris.push(Tri4::pack(&flat[c..ce]));
                let mut l = [u32::MAX; 4];
                l[..ce - c].copy_from_slice(&ids[c..ce]);
                lane_ids.push(l);
            }
            (first as u32 | LEAF, (tris.len() - first) as u32)
        };
        let node = |i: usize| pairs[i >> 1].0[i & 1];
        let mut wide: Vec<Node4> = Vec::with_capacity(pairs.len() / 2 + 1);
        wide.push(Node4::EMPTY);
        // (binary node, wide node to fill)
        let mut todo = vec![(0usize, 0usize)];
        if node(0).count > 0 {
            // a root leaf: one wide node with one leaf slot
            let (code, np) = leaf(&node(0));
            wide[0].set(0, &node(0), code, np);
            todo.clear();
        }
        while let Some((bi, wi)) = todo.pop() {
            // open the largest interior child until there are 4 (or only leaves)
            let b = node(bi);
            let mut kids: Vec<usize> = vec![b.first as usize, b.first as usize + 1];
            while kids.len() < 4 {
                let open = kids
                    .iter()
                    .enumerate()
                    .filter(|(_, &k)| node(k).count == 0)
                    .max_by(|a, b| node(*a.1).area().total_cmp(&node(*b.1).area()))
                    .map(|(j, _)| j);
                let Some(j) = open else { break };
                let k = kids.swap_remove(j);
                kids.push(node(k).first as usize);
                kids.push(node(k).first as usize + 1);
            }
            for (slot, &k) in kids.iter().enumerate() {
                let c = node(k);
                if c.count > 0 {
                    let (code, np) = leaf(&c);
                    wide[wi].set(slot, &c, code, np);
                } else {
                    let w = wide.len();
                    wide.push(Node4::EMPTY);
                    wide[wi].set(slot, &c, w as u32, 0);
                    todo.push((k, w));
                }
            }
        }
        Bvh {
            nodes: wide,
            tris,
            lane_ids,
            ids,
            center,
            lo,
            hi,
        }
    }

    /// Number of triangles in the hierarchy (non-degenerate triangles of the mesh).
    pub fn n_triangles(&self) -> usize {
        self.ids.len()
    }

    /// Mesh triangle indices in leaf order (depth-first order of the leaves). Consecutive
    /// entries are close in space, so casting rays from triangles in this order keeps the
    /// traversal cache-friendly. Degenerate triangles are not listed.
    pub fn leaf_order(&self) -> &[u32] {
        &self.ids
    }

    /// Number of 4-wide nodes; 0 for an empty hierarchy.
    pub fn n_nodes(&self) -> usize {
        self.nodes.len()
    }

    /// `f64` bounding box `(min, max)` of the triangles in the hierarchy, mesh units;
    /// `None` when it holds no triangle.
    pub fn bounds(&self) -> Option<([f64; 3], [f64; 3])> {
        if self.ids.is_empty() {
            None
        } else {
            Some((self.lo, self.hi))
        }
    }

    /// Closest hit of the ray `origin + t dir`, `0 < t <= tmax` (`t` in units of `|dir|`).
    /// `None` when nothing is hit, when `dir` is zero, or when an input is not finite.
    pub fn intersect(&self, origin: [f64; 3], dir: [f64; 3], tmax: f64) -> Option<Hit> {
        self.intersect_skip(origin, dir, tmax, |_| false)
    }

    /// [`Bvh::intersect`] ignoring every triangle `tri` (mesh index) with `skip(tri)`; the
    /// closest non-skipped hit is returned. `skip` is called only for triangles the ray
    /// actually crosses closer than the best hit so far.
    pub fn intersect_skip(
        &self,
        origin: [f64; 3],
        dir: [f64; 3],
        tmax: f64,
        skip: impl Fn(u32) -> bool,
    ) -> Option<Hit> {
        if self.nodes.is_empty() || !crate::tracer::ray_is_valid(origin, dir, tmax) {
            return None;
        }
        let ray = Ray::new(
            [
                (origin[0] - self.center[0]) as f32,
                (origin[1] - self.center[1]) as f32,
                (origin[2] - self.center[2]) as f32,
            ],
            [dir[0] as f32, dir[1] as f32, dir[2] as f32],
        );
        let best = tmax.min(f32::MAX as f64) as f32;
        self.closest_from(0, 0, &ray, best, &skip)
            .map(|(t, tri)| Hit { t: t as f64, tri })
    }

    /// The closest non-skipped hit `(t, triangle)` below `best` in the subtree of child
    /// code `c` (an inner node, or a leaf of `n` packets; `(0, 0)` is the root): the
    /// traversal of [`Bvh::intersect_skip`].
    #[inline(always)]
    fn closest_from(
        &self,
        c: u32,
        n: u32,
        ray: &Ray,
        best: f32,
        skip: &impl Fn(u32) -> bool,
    ) -> Option<(f32, u32)> {
        let (mut c, mut n, mut best) = (c, n, best);
        let mut best_id = u32::MAX;
        // deferred children: (child code, count, entry distance)
        let mut stack = [const { MaybeUninit::<(u32, u32, f32)>::uninit() }; STACK];
        let mut sp = 0usize;
        // current subtree: inner node index, or LEAF | first packet with `n` packets
        loop {
            if c & LEAF != 0 {
                if let Some((t, id)) = self.leaf_hit(c, n, ray, best, skip) {
                    best = t;
                    best_id = id;
                }
            } else {
                let node = &self.nodes[c as usize];
                let (d, mask) = ray.slab4(node, best);
                let rest = mask & mask.wrapping_sub(1);
                if mask != 0 && rest == 0 {
                    // one child hit: descend
                    let s = mask.trailing_zeros() as usize;
                    (c, n) = (node.child[s], node.count[s]);
                    continue;
                }
                if rest != 0 && rest & (rest - 1) == 0 {
                    // two children hit: defer the farther, descend into the nearer
                    let (s0, s1) = (
                        mask.trailing_zeros() as usize,
                        rest.trailing_zeros() as usize,
                    );
                    let (near, far) = if d[s0] <= d[s1] { (s0, s1) } else { (s1, s0) };
                    let h = (node.child[far], node.count[far], d[far]);
                    if sp < STACK {
                        stack[sp] = MaybeUninit::new(h);
                        sp += 1;
                    } else if let Some(r) = self.sub_query(h.0, h.1, ray, best, skip) {
                        best = r.0;
                        best_id = r.1;
                    }
                    (c, n) = (node.child[near], node.count[near]);
                    continue;
                }
                if mask != 0 {
                    // hit slots sorted by entry distance, farthest first
                    let mut hit = [(0u32, 0u32, 0.0f32); 4];
                    let mut nh = 0;
                    let mut m = mask;
                    while m != 0 {
                        let s = m.trailing_zeros() as usize;
                        m &= m - 1;
                        let mut j = nh;
                        while j > 0 && hit[j - 1].2 < d[s] {
                            hit[j] = hit[j - 1];
                            j -= 1;
                        }
                        hit[j] = (node.child[s], node.count[s], d[s]);
                        nh += 1;
                    }
                    // defer all but the nearest, descend into the nearest
                    for &h in &hit[..nh - 1] {
                        if sp < STACK {
                            stack[sp] = MaybeUninit::new(h);
                            sp += 1;
                        } else if let Some(r) = self.sub_query(h.0, h.1, ray, best, skip) {
                            // stack full (tree deeper than about 60, pathological input)
                            best = r.0;
                            best_id = r.1;
                        }
                    }
                    (c, n) = (hit[nh - 1].0, hit[nh - 1].1);
                    continue;
                }
            }
            // pop the nearest deferred subtree the current best hit does not exclude
            loop {
                if sp == 0 {
                    return (best_id != u32::MAX).then_some((best, best_id));
                }
                sp -= 1;
                // SAFETY: every entry below the stack pointer was written by a push above
                let (pc, pn, dist) = unsafe { stack[sp].assume_init() };
                if dist <= best {
                    (c, n) = (pc, pn);
                    break;
                }
            }
        }
    }

    /// Closest non-skipped hit below `best` among the `n` packets of leaf code `c`.
    #[inline(always)]
    fn leaf_hit(
        &self,
        c: u32,
        n: u32,
        ray: &Ray,
        best: f32,
        skip: &impl Fn(u32) -> bool,
    ) -> Option<(f32, u32)> {
        let first = (c & !LEAF) as usize;
        let mut b = best;
        let mut out = None;
        for k in first..first + n as usize {
            let (t, mut mask) = ray.moller_trumbore4(&self.tris[k], b);
            while mask != 0 {
                let l = mask.trailing_zeros() as usize;
                mask &= mask - 1;
                let id = self.lane_ids[k][l];
                if t[l] < b && !skip(id) {
                    b = t[l];
                    out = Some((t[l], id));
                }
            }
        }
        out
    }

    /// Closest hit below `best` in the subtree of child code `c` (leaf with `n` triangles
    /// or inner node), by recursion: the stack overflow path.
    fn sub_query(
        &self,
        c: u32,
        n: u32,
        ray: &Ray,
        best: f32,
        skip: &impl Fn(u32) -> bool,
    ) -> Option<(f32, u32)> {
        let mut out: Option<(f32, u32)> = None;
        let mut b = best;
        if c & LEAF != 0 {
            out = self.leaf_hit(c, n, ray, b, skip);
        } else {
            let node = &self.nodes[c as usize];
            let (d, mask) = ray.slab4(node, b);
            for s in 0..4 {
                if mask & (1 << s) != 0 && d[s] <= b {
                    if let Some(h) = self.sub_query(node.child[s], node.count[s], ray, b, skip) {
                        b = h.0;
                        out = Some(h);
                    }
                }
            }
        }
        out
    }
}

/// A ray in the BVH's centred `f32` frame with its precomputed reciprocal direction.
struct Ray {
    o: [f32; 3],
    d: [f32; 3],
    inv: [f32; 3],
    /// `o * inv`, so that slab distances are `lo * inv - o_inv`
    o_inv: [f32; 3],
    /// row of [`Node4::bounds`] holding the entry (near) plane per axis: `lo` (k) for a
    /// non-negative `inv[k]`, else `hi` (k + 3); the exit row is the other one
    near: [usize; 3],
    /// the exit rows, `near[k] ± 3`
    far: [usize; 3],
}

impl Ray {
    fn new(o: [f32; 3], d: [f32; 3]) -> Ray {
        let inv = [safe_inv(d[0]), safe_inv(d[1]), safe_inv(d[2])];
        let near = [0, 1, 2].map(|k| if inv[k] >= 0.0 { k } else { k + 3 });
        let far = [0, 1, 2].map(|k| if inv[k] >= 0.0 { k + 3 } else { k });
        Ray {
            o,
            d,
            inv,
            o_inv: [o[0] * inv[0], o[1] * inv[1], o[2] * inv[2]],
            near,
            far,
        }
    }

    /// Entry parameters of the ray into the four child boxes of `n` and the mask of the
    /// boxes it meets within `[0, tmax]` (bit `s` for slot `s`); unused slots, whose
    /// coordinates are NaN, are never in the mask.
    ///
    /// `t0 = max(t0, a)` / `t1 = min(t1, b)` follow SSE `maxps` / `minps` (the second
    /// operand when either is NaN), so an all-NaN slot ends with a NaN `t0` and fails
    /// `t0 <= t1`.
    #[inline(always)]
    fn slab4(&self, n: &Node4, tmax: f32) -> ([f32; 4], u32) {
        #[cfg(target_arch = "x86_64")]
        {
            use std::arch::x86_64::*;
            // SAFETY: SSE is part of the x86_64 baseline; the loads read 16-byte aligned
            // `[f32; 4]` rows of a `Node4` (align 64, rows at multiples of 16 bytes).
            unsafe {
                let mut t0 = _mm_setzero_ps();
                let mut t1 = _mm_set1_ps(tmax);
                for k in 0..3 {
                    let (nr, fr) = (self.near[k], self.far[k]);
                    let inv = _mm_set1_ps(self.inv[k]);
                    let oi = _mm_set1_ps(self.o_inv[k]);
                    let a = _mm_sub_ps(_mm_mul_ps(_mm_load_ps(n.bounds[nr].as_ptr()), inv), oi);
                    let b = _mm_sub_ps(_mm_mul_ps(_mm_load_ps(n.bounds[fr].as_ptr()), inv), oi);
                    t0 = _mm_max_ps(t0, a);
                    t1 = _mm_min_ps(t1, b);
                }
                let mask = _mm_movemask_ps(_mm_cmple_ps(t0, t1)) as u32;
                let mut out = [0.0f32; 4];
                _mm_storeu_ps(out.as_mut_ptr(), t0);
                (out, mask)
            }
        }
        #[cfg(not(target_arch = "x86_64"))]
        {
            self.slab4_scalar(n, tmax)
        }
    }

    /// Scalar [`Ray::slab4`] (the non-x86_64 path; compared with the SSE path in tests).
    #[cfg_attr(target_arch = "x86_64", allow(dead_code))]
    #[inline(always)]
    fn slab4_scalar(&self, n: &Node4, tmax: f32) -> ([f32; 4], u32) {
        {
            let mut t0 = [0.0f32; 4];
            let mut t1 = [tmax; 4];
            for k in 0..3 {
                let (nr, fr) = (self.near[k], self.far[k]);
                for s in 0..4 {
                    let a = n.bounds[nr][s] * self.inv[k] - self.o_inv[k];
                    let b = n.bounds[fr][s] * self.inv[k] - self.o_inv[k];
                    t0[s] = if t0[s] > a { t0[s] } else { a };
                    t1[s] = if t1[s] < b { t1[s] } else { b };
                }
            }
            let mut mask = 0;
            for s in 0..4 {
                if t0[s] <= t1[s] {
                    mask |= 1 << s;
                }
            }
            (t0, mask)
        }
    }

    /// Möller–Trumbore on four triangles at once: per lane the parameter `t` and the
    /// mask of lanes hit with `0 < t < tmax` (bit `l` for lane `l`). NaN (unused) lanes,
    /// rays parallel to a triangle (`det == 0`) and misses fail the comparisons.
    #[inline(always)]
    fn moller_trumbore4(&self, p: &Tri4, tmax: f32) -> ([f32; 4], u32) {
        #[cfg(target_arch = "x86_64")]
        {
            use std::arch::x86_64::*;
            // SAFETY: SSE is part of the x86_64 baseline; the loads read 16-byte aligned
            // `[f32; 4]` rows of a `Tri4` (align 16, rows at multiples of 16 bytes).
            unsafe {
                let ld = |r: &[f32; 4]| _mm_load_ps(r.as_ptr());
                let (dx, dy, dz) = (
                    _mm_set1_ps(self.d[0]),
                    _mm_set1_ps(self.d[1]),
                    _mm_set1_ps(self.d[2]),
                );
                let (e1x, e1y, e1z) = (ld(&p.e1[0]), ld(&p.e1[1]), ld(&p.e1[2]));
                let (e2x, e2y, e2z) = (ld(&p.e2[0]), ld(&p.e2[1]), ld(&p.e2[2]));
                let mul = |a, b| _mm_mul_ps(a, b);
                let sub = |a, b| _mm_sub_ps(a, b);
                let add = |a, b| _mm_add_ps(a, b);
                // pv = d x e2
                let px = sub(mul(dy, e2z), mul(dz, e2y));
                let py = sub(mul(dz, e2x), mul(dx, e2z));
                let pz = sub(mul(dx, e2y), mul(dy, e2x));
                let det = add(add(mul(e1x, px), mul(e1y, py)), mul(e1z, pz));
                let inv = _mm_div_ps(_mm_set1_ps(1.0), det);
                let sx = sub(_mm_set1_ps(self.o[0]), ld(&p.v0[0]));
                let sy = sub(_mm_set1_ps(self.o[1]), ld(&p.v0[1]));
                let sz = sub(_mm_set1_ps(self.o[2]), ld(&p.v0[2]));
                let u = mul(add(add(mul(sx, px), mul(sy, py)), mul(sz, pz)), inv);
                // q = s x e1
                let qx = sub(mul(sy, e1z), mul(sz, e1y));
                let qy = sub(mul(sz, e1x), mul(sx, e1z));
                let qz = sub(mul(sx, e1y), mul(sy, e1x));
                let v = mul(add(add(mul(dx, qx), mul(dy, qy)), mul(dz, qz)), inv);
                let t = mul(add(add(mul(e2x, qx), mul(e2y, qy)), mul(e2z, qz)), inv);
                let zero = _mm_setzero_ps();
                let mut ok = _mm_cmpneq_ps(det, zero);
                let neg_eps = _mm_set1_ps(-BARY_EPS);
                ok = _mm_and_ps(ok, _mm_cmpge_ps(u, neg_eps));
                ok = _mm_and_ps(ok, _mm_cmpge_ps(v, neg_eps));
                ok = _mm_and_ps(ok, _mm_cmple_ps(add(u, v), _mm_set1_ps(1.0 + BARY_EPS)));
                ok = _mm_and_ps(ok, _mm_cmpgt_ps(t, zero));
                ok = _mm_and_ps(ok, _mm_cmplt_ps(t, _mm_set1_ps(tmax)));
                let mut out = [0.0f32; 4];
                _mm_storeu_ps(out.as_mut_ptr(), t);
                (out, _mm_movemask_ps(ok) as u32)
            }
        }
        #[cfg(not(target_arch = "x86_64"))]
        {
            self.moller_trumbore4_scalar(p, tmax)
        }
    }

    /// Scalar [`Ray::moller_trumbore4`] (the non-x86_64 path; compared with SSE in tests).
    #[cfg_attr(target_arch = "x86_64", allow(dead_code))]
    #[inline(always)]
    fn moller_trumbore4_scalar(&self, p: &Tri4, tmax: f32) -> ([f32; 4], u32) {
        {
            let (o, d) = (self.o, self.d);
            let mut t = [0.0f32; 4];
            let mut mask = 0;
            for l in 0..4 {
                let e1 = [p.e1[0][l], p.e1[1][l], p.e1[2][l]];
                let e2 = [p.e2[0][l], p.e2[1][l], p.e2[2][l]];
                let pv = cross32(d, e2);
                let det = dot32(e1, pv);
                let inv = 1.0 / det;
                let s = [o[0] - p.v0[0][l], o[1] - p.v0[1][l], o[2] - p.v0[2][l]];
                let u = dot32(s, pv) * inv;
                let q = cross32(s, e1);
                let v = dot32(d, q) * inv;
                t[l] = dot32(e2, q) * inv;
                if det != 0.0
                    && u >= -BARY_EPS
                    && v >= -BARY_EPS
                    && u + v <= 1.0 + BARY_EPS
                    && t[l] > 0.0
                    && t[l] < tmax
                {
                    mask |= 1 << l;
                }
            }
            (t, mask)
        }
    }
}

/// `1 / x` with `|x|` raised to at least `1e-30` (sign kept, `+0` for zero). The result
/// is finite, so slab products are never `0 * inf = NaN`: for a ray parallel to a slab
/// they are 0 or `±1e30` times the gap, i.e. the slab accepts the ray exactly when the
/// origin lies within it.
#[inline(always)]
fn safe_inv(x: f32) -> f32 {
    const TINY: f32 = 1e-30;
    if x.abs() < TINY {
        if x.is_sign_negative() {
            -1.0 / TINY
        } else {
            1.0 / TINY
        }
    } else {
        1.0 / x
    }
}

#[inline(always)]
fn dot32(a: [f32; 3], b: [f32; 3]) -> f32 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

#[inline(always)]
fn cross32(a: [f32; 3], b: [f32; 3]) -> [f32; 3] {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}

/// Triangle count from which a subtree's two children are built in parallel
/// ([`rayon::join`]); smaller subtrees are built by one sequential loop.
const PAR_BUILD_FROM: usize = 1 << 15;

/// What every subtree of the binary build reads: per-triangle boxes and centroids (in
/// the BVH's centred `f32` frame) and the box padding.
struct BuildCtx<'a> {
    boxes: &'a [Aabb],
    cents: &'a [[f32; 4]],
    pad: f32,
}

impl BuildCtx<'_> {
    /// The padded node of box `bb`: a leaf of `count` triangles from `first` (build
    /// order), or with `count == 0` an interior node whose left child is node `first`.
    fn node(&self, bb: &Aabb, first: u32, count: u32) -> Node {
        let pad = self.pad;
        Node {
            lo: [bb.lo[0] - pad, bb.lo[1] - pad, bb.lo[2] - pad],
            first,
            hi: [bb.hi[0] + pad, bb.hi[1] + pad, bb.hi[2] + pad],
            count,
        }
    }

    /// The box of the triangles `order` and where the SAH splits them: `Some(mid)` after
    /// reordering `order` so that `order[..mid]` goes left, `None` for a leaf (module
    /// docs for the rule).
    fn split(&self, order: &mut [u32]) -> (Aabb, Option<usize>) {
        let count = order.len();
        let mut bb = Aabb::EMPTY;
        let mut cb = Aabb::EMPTY;
        for &i in order.iter() {
            bb.grow(&self.boxes[i as usize]);
            cb.grow_point(self.cents[i as usize]);
        }
        if count <= 2 {
            return (bb, None);
        }
        let mid = match best_split(order, self.boxes, self.cents, &cb) {
            Some((axis, k, cost))
                if cost < bb.half_area() * (count.div_ceil(4) as f32 - TRAVERSAL_COST)
                    || count > MAX_LEAF =>
            {
                let c = self.cents;
                let (lo, scale) = (cb.lo[axis], BINS as f32 / (cb.hi[axis] - cb.lo[axis]));
                let m = partition(order, |i| bin(c[i as usize][axis], lo, scale) < k);
                Some(if m == 0 || m == count { count / 2 } else { m })
            }
            None if count > MAX_LEAF => {
                // every centroid in one bin along every axis: object median on the widest
                // axis
                let axis = widest(&cb);
                let c = self.cents;
                order
                    .sort_unstable_by(|&a, &b| c[a as usize][axis].total_cmp(&c[b as usize][axis]));
                Some(count / 2)
            }
            _ => None,
        };
        (bb, mid)
    }
}

/// The binary subtree over the triangles `order` (reordered into leaf order; `base` is
/// the position of `order[0]` in the whole build order, which leaves record): pair 0
/// slot 0 holds the subtree's root, pair 0 slot 1 is unused, and the descendants follow
/// in depth-first order (the children of a node in one pair, the left subtree's pairs
/// before the right's), interior nodes naming their left child by its index in this
/// vector (node `i` is slot `i & 1` of pair `i >> 1`).
///
/// From [`PAR_BUILD_FROM`] triangles the two children are built in parallel and their
/// vectors joined with their interior indices shifted; the layout, the splits and every
/// box are those of the sequential loop, so the tree is the same bit for bit whatever the
/// thread count (tested).
fn build_subtree(order: &mut [u32], base: usize, ctx: &BuildCtx) -> Vec<Pair> {
    if order.len() < PAR_BUILD_FROM {
        return build_sequential(order, base, ctx);
    }
    let count = order.len();
    let (bb, mid) = ctx.split(order);
    let Some(mid) = mid else {
        return vec![Pair([
            ctx.node(&bb, base as u32, count as u32),
            Node::default(),
        ])];
    };
    let (lo, hi) = order.split_at_mut(mid);
    let (l, r) = rayon::join(
        || build_subtree(lo, base, ctx),
        || build_subtree(hi, base + mid, ctx),
    );
    // pair 0: this node; pair 1: its children; then l's descendants (l's pair p at
    // p + 1), then r's (r's pair p at p + l.len())
    let shift = |mut nd: Node, by: usize| {
        if nd.count == 0 {
            nd.first += by as u32;
        }
        nd
    };
    let (dl, dr) = (2, 2 * l.len());
    let mut out = Vec::with_capacity(l.len() + r.len());
    out.push(Pair([ctx.node(&bb, 2, 0), Node::default()]));
    out.push(Pair([shift(l[0].0[0], dl), shift(r[0].0[0], dr)]));
    for (v, d) in [(&l, dl), (&r, dr)] {
        out.extend(
            v[1..]
                .iter()
                .map(|p| Pair([shift(p.0[0], d), shift(p.0[1], d)])),
        );
    }
    out
}

/// [`build_subtree`] by one loop over an explicit stack of unbuilt nodes.
fn build_sequential(order: &mut [u32], base: usize, ctx: &BuildCtx) -> Vec<Pair> {
    let mut pairs: Vec<Pair> = Vec::with_capacity(order.len() / 2 + 1);
    pairs.push(Pair::default());
    // (node index, first, count)
    let mut work: Vec<(usize, usize, usize)> = vec![(0, 0, order.len())];
    while let Some((ni, first, count)) = work.pop() {
        let (bb, mid) = ctx.split(&mut order[first..first + count]);
        pairs[ni >> 1].0[ni & 1] = match mid {
            None => ctx.node(&bb, (base + first) as u32, count as u32),
            Some(mid) => {
                let left = 2 * pairs.len();
                pairs.push(Pair::default());
                work.push((left + 1, first + mid, count - mid));
                work.push((left, first, mid));
                ctx.node(&bb, left as u32, 0)
            }
        };
    }
    pairs
}

fn widest(b: &Aabb) -> usize {
    let e = [b.hi[0] - b.lo[0], b.hi[1] - b.lo[1], b.hi[2] - b.lo[2]];
    if e[0] >= e[1] && e[0] >= e[2] {
        0
    } else if e[1] >= e[2] {
        1
    } else {
        2
    }
}

/// Bin of centroid coordinate `c` for bins starting at `lo`, `scale` bins per unit.
#[inline]
fn bin(c: f32, lo: f32, scale: f32) -> usize {
    (((c - lo) * scale) as usize).min(BINS - 1)
}

/// Best binned SAH split `(axis, k, cost)` of the triangles `idx` (bins `< k` go left);
/// `None` when the centroids have zero extent on every axis.
fn best_split(
    idx: &[u32],
    boxes: &[Aabb],
    cents: &[[f32; 4]],
    cb: &Aabb,
) -> Option<(usize, usize, f32)> {
    // the three axes' bins in one pass over the triangles (each box and centroid read
    // once); an axis whose centroids have no extent is skipped
    let mut scale = [0.0f32; 3];
    let mut axes = [false; 3];
    for axis in 0..3 {
        let ext = cb.hi[axis] - cb.lo[axis];
        if !(ext.is_nan() || ext <= 0.0) {
            scale[axis] = BINS as f32 / ext;
            axes[axis] = true;
        }
    }
    if !axes.iter().any(|&a| a) {
        return None;
    }
    let mut bb = [[Aabb::EMPTY; BINS]; 3];
    let mut cnt = [[0u32; BINS]; 3];
    for &i in idx {
        let (c, b) = (&cents[i as usize], &boxes[i as usize]);
        for axis in 0..3 {
            if axes[axis] {
                let k = bin(c[axis], cb.lo[axis], scale[axis]);
                cnt[axis][k] += 1;
                bb[axis][k].grow(b);
            }
        }
    }
    let mut best: Option<(usize, usize, f32)> = None;
    for axis in (0..3).filter(|&a| axes[a]) {
        sweep(axis, &bb[axis], &cnt[axis], &mut best);
    }
    best
}

/// The SAH sweep over one axis's bins: every split after bin `k - 1` with both sides
/// nonempty, its cost `A_L P_L + A_R P_R`, into `best` when strictly cheaper (so the first
/// axis and the highest `k` win ties).
///
/// Only the splits just below a nonempty bin are evaluated: the splits inside a run of
/// empty bins have the same two sides, so the same cost bit for bit (an empty bin's box
/// is the identity of `grow`), and of those the highest `k`, which the ties keep, is the
/// one below the run's next nonempty bin. The result is the sweep over every bin's
/// (`sweep_every_bin` in the tests), at a cost that follows the nonempty bins: most of a
/// build's nodes hold a few triangles, and there the 16-bin sweeps were about half of it.
fn sweep(
    axis: usize,
    bb: &[Aabb; BINS],
    cnt: &[u32; BINS],
    best: &mut Option<(usize, usize, f32)>,
) {
    let mut nz = [0usize; BINS];
    let mut m = 0;
    for (k, &c) in cnt.iter().enumerate() {
        if c > 0 {
            nz[m] = k;
            m += 1;
        }
    }
    // left areas/counts up to and including the j-th nonempty bin
    let mut la = [0.0f32; BINS];
    let mut lc = [0u32; BINS];
    let mut acc = Aabb::EMPTY;
    let mut c = 0;
    for j in 0..m {
        acc.grow(&bb[nz[j]]);
        c += cnt[nz[j]];
        la[j] = acc.half_area();
        lc[j] = c;
    }
    // the split below the j-th nonempty bin: bins < nz[j] left, the rest right
    let mut acc = Aabb::EMPTY;
    let mut c = 0;
    for j in (1..m).rev() {
        acc.grow(&bb[nz[j]]);
        c += cnt[nz[j]];
        let (nl, nr) = (lc[j - 1], c);
        let cost = la[j - 1] * nl.div_ceil(4) as f32 + acc.half_area() * nr.div_ceil(4) as f32;
        if best.is_none_or(|b| cost < b.2) {
            *best = Some((axis, nz[j], cost));
        }
    }
}

/// Moves the items with `pred` to the front; returns how many there are. The order is
/// that of swapping each item with `pred` to the front as it comes (Lomuto), written with
/// selects instead of a branch on `pred`, which a build's splits cannot predict.
fn partition(s: &mut [u32], pred: impl Fn(u32) -> bool) -> usize {
    let mut m = 0;
    for i in 0..s.len() {
        let (x, y) = (s[i], s[m]);
        let p = pred(x);
        s[m] = if p { x } else { y };
        s[i] = if p { y } else { x };
        m += p as usize;
    }
    m
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};

    /// [`sweep`] as it was, over every bin (the reference of the sweep over the nonempty
    /// bins only).
    fn sweep_every_bin(
        axis: usize,
        bb: &[Aabb; BINS],
        cnt: &[u32; BINS],
        best: &mut Option<(usize, usize, f32)>,
    ) {
        // left areas/counts for splits after bin k
        let mut la = [0.0f32; BINS];
        let mut lc = [0u32; BINS];
        let mut acc = Aabb::EMPTY;
        let mut c = 0;
        for k in 0..BINS {
            acc.grow(&bb[k]);
            c += cnt[k];
            la[k] = acc.half_area();
            lc[k] = c;
        }
        let mut acc = Aabb::EMPTY;
        let mut c = 0;
        for k in (1..BINS).rev() {
            acc.grow(&bb[k]);
            c += cnt[k];
            let (nl, nr) = (lc[k - 1], c);
            if nl == 0 || nr == 0 {
                continue;
            }
            let cost = la[k - 1] * nl.div_ceil(4) as f32 + acc.half_area() * nr.div_ceil(4) as f32;
            if best.is_none_or(|b| cost < b.2) {
                *best = Some((axis, k, cost));
            }
        }
    }

    /// [`best_split`] as it was: one pass over the triangles per axis, the boxes binned
    /// one lane at a time, swept over every bin (the reference of the fused SSE pass and
    /// of the sweep over nonempty bins).
    fn best_split_per_axis(
        idx: &[u32],
        boxes: &[Aabb],
        cents: &[[f32; 4]],
        cb: &Aabb,
    ) -> Option<(usize, usize, f32)> {
        let mut best: Option<(usize, usize, f32)> = None;
        for axis in 0..3 {
            let (lo, hi) = (cb.lo[axis], cb.hi[axis]);
            let ext = hi - lo;
            if ext.is_nan() || ext <= 0.0 {
                continue;
            }
            let scale = BINS as f32 / ext;
            let mut bb = [Aabb::EMPTY; BINS];
            let mut cnt = [0u32; BINS];
            for &i in idx {
                let b = bin(cents[i as usize][axis], lo, scale);
                cnt[b] += 1;
                bb[b].grow_scalar(&boxes[i as usize]);
            }
            sweep_every_bin(axis, &bb, &cnt, &mut best);
        }
        best
    }

    /// The SSE grow is the scalar selects lane for lane (ties, signed zeros, equal
    /// boxes), and the fused three-axis binning finds the per-axis passes' split bit for
    /// bit, on random boxes with repeated and flat (zero-extent) centroids.
    #[test]
    fn fused_binning_is_the_per_axis_split() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
        let vals = [0.0f32, -0.0, 1.0, -1.0, 0.5];
        for _ in 0..2000 {
            let mut pick = || {
                if rng.gen_range(0..3) == 0 {
                    vals[rng.gen_range(0..vals.len())]
                } else {
                    rng.gen_range(-2.0f32..2.0)
                }
            };
            let a = Aabb {
                lo: [pick(), pick(), pick(), 0.0],
                hi: [pick(), pick(), pick(), 0.0],
            };
            let b = Aabb {
                lo: [pick(), pick(), pick(), 0.0],
                hi: [pick(), pick(), pick(), 0.0],
            };
            let (mut x, mut y) = (a, a);
            x.grow(&b);
            y.grow_scalar(&b);
            let bits = |v: &Aabb| {
                v.lo.iter()
                    .chain(&v.hi)
                    .map(|f| f.to_bits())
                    .collect::<Vec<_>>()
            };
            assert_eq!(bits(&x), bits(&y));
        }
        for trial in 0..400 {
            // half the trials few triangles: most bins empty
            let n = if trial % 2 == 0 {
                rng.gen_range(3..24)
            } else {
                rng.gen_range(3..400)
            };
            let flat = trial % 5; // 0..2: that axis flat, else none
            let mut boxes = Vec::with_capacity(n);
            let mut cents = Vec::with_capacity(n);
            for i in 0..n {
                let mut c: [f32; 4] = [0, 1, 2, 3].map(|k| {
                    if k == 3 {
                        0.0
                    } else if i % 5 == 0 {
                        0.125
                    } else {
                        rng.gen_range(-1.0f32..1.0)
                    }
                });
                if flat < 3 {
                    c[flat] = 0.5;
                }
                let h: [f32; 3] = [0, 1, 2].map(|_| rng.gen_range(0.0f32..0.05));
                boxes.push(Aabb {
                    lo: [c[0] - h[0], c[1] - h[1], c[2] - h[2], 0.0],
                    hi: [c[0] + h[0], c[1] + h[1], c[2] + h[2], 0.0],
                });
                cents.push(c);
            }
            let idx: Vec<u32> = (0..n as u32).filter(|i| i % 7 != 3).collect();
            let mut cb = Aabb::EMPTY;
            for &i in &idx {
                cb.grow_point(cents[i as usize]);
            }
            let got = best_split(&idx, &boxes, &cents, &cb).map(|(a, k, c)| (a, k, c.to_bits()));
            let want =
                best_split_per_axis(&idx, &boxes, &cents, &cb).map(|(a, k, c)| (a, k, c.to_bits()));
            assert_eq!(got, want, "trial {trial}");
        }
        // every centroid the same point: no split on any axis
        let one = [Aabb::point([0.5, 0.5, 0.5, 0.0]); 9];
        let cents = [[0.5f32, 0.5, 0.5, 0.0]; 9];
        let idx: Vec<u32> = (0..9).collect();
        let cb = Aabb::point(cents[0]);
        assert!(best_split(&idx, &one, &cents, &cb).is_none());
    }

    /// The branch-free partition leaves the items in the order of the branching one.
    #[test]
    fn partition_keeps_the_lomuto_order() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(5);
        for n in [0usize, 1, 2, 7, 64, 1000] {
            let v: Vec<u32> = (0..n).map(|_| rng.gen_range(0..50)).collect();
            let pred = |x: u32| x.is_multiple_of(3);
            let mut want = v.clone();
            let mut m = 0;
            for i in 0..n {
                if pred(want[i]) {
                    want.swap(i, m);
                    m += 1;
                }
            }
            let mut got = v.clone();
            assert_eq!(partition(&mut got, pred), m);
            assert_eq!(got, want, "n {n}");
        }
    }

    #[test]
    fn parallel_build_is_the_sequential_tree() {
        // random boxes, enough for three levels of parallel splits; with clustered
        // centroids (identical ones too) so that every branch of the split rule runs
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(11);
        let n = 5 * PAR_BUILD_FROM + 123;
        let mut boxes = Vec::with_capacity(n);
        let mut cents = Vec::with_capacity(n);
        for i in 0..n {
            let c: [f32; 3] = if i % 7 == 0 {
                [0.25, 0.25, 0.25]
            } else {
                [0, 1, 2].map(|k| rng.gen_range(-1.0f32..1.0) * (1.0 + k as f32))
            };
            let h: [f32; 3] = [0, 1, 2].map(|_| rng.gen_range(0.0f32..0.01));
            boxes.push(Aabb {
                lo: [c[0] - h[0], c[1] - h[1], c[2] - h[2], 0.0],
                hi: [c[0] + h[0], c[1] + h[1], c[2] + h[2], 0.0],
            });
            cents.push([c[0], c[1], c[2], 0.0]);
        }
        let ctx = BuildCtx {
            boxes: &boxes,
            cents: &cents,
            pad: 1e-5,
        };
        let bits = |p: &[Pair]| -> Vec<u32> {
            p.iter()
                .flat_map(|p| p.0.iter())
                .flat_map(|nd| {
                    let mut v: Vec<u32> = nd.lo.iter().chain(&nd.hi).map(|x| x.to_bits()).collect();
                    v.extend([nd.first, nd.count]);
                    v
                })
                .collect()
        };
        let mut seq_order: Vec<u32> = (0..n as u32).collect();
        let seq = build_sequential(&mut seq_order, 0, &ctx);
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(3)
            .build()
            .unwrap();
        let mut par_order: Vec<u32> = (0..n as u32).collect();
        let par = pool.install(|| build_subtree(&mut par_order, 0, &ctx));
        assert_eq!(par_order, seq_order);
        assert_eq!(par.len(), seq.len());
        assert!(
            bits(&par) == bits(&seq),
            "parallel and sequential trees differ"
        );
        // and it is a tree over every triangle: leaves cover 0..n once
        let mut covered = vec![0u8; n];
        let mut stack = vec![0usize];
        while let Some(i) = stack.pop() {
            let nd = par[i >> 1].0[i & 1];
            if nd.count == 0 {
                stack.extend([nd.first as usize, nd.first as usize + 1]);
            } else {
                for c in &mut covered[nd.first as usize..(nd.first + nd.count) as usize] {
                    *c += 1;
                }
            }
        }
        assert!(covered.iter().all(|&c| c == 1));
    }

    #[test]
    fn simd_and_scalar_kernels_agree() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
        let mut g = |a: f32| rng.gen_range(-a..a);
        let (mut box_hits, mut tri_hits) = (0, 0);
        for _ in 0..2000 {
            let ray = Ray::new([g(1.0), g(1.0), g(1.0)], [g(1.0), g(1.0), g(1.0)]);
            let mut n = Node4::EMPTY;
            for slot in 0..3 {
                let c = [g(1.0), g(1.0), g(1.0)];
                let h = [g(0.5).abs(), g(0.5).abs(), g(0.5).abs()];
                let b = Node {
                    lo: [c[0] - h[0], c[1] - h[1], c[2] - h[2]],
                    first: 0,
                    hi: [c[0] + h[0], c[1] + h[1], c[2] + h[2]],
                    count: 1,
                };
                n.set(slot, &b, 0, 1);
            }
            let (da, ma) = ray.slab4(&n, 2.0);
            let (db, mb) = ray.slab4_scalar(&n, 2.0);
            assert_eq!(ma, mb);
            assert_eq!(ma & 8, 0, "the empty slot is never hit");
            box_hits += ma.count_ones();
            for s in 0..4 {
                if ma & (1 << s) != 0 {
                    assert!((da[s] - db[s]).abs() <= 1e-6 * (1.0 + da[s].abs()));
                }
            }
            let tris: Vec<Tri> = (0..3)
                .map(|_| Tri {
                    v0: [g(1.0), g(1.0), g(1.0)],
                    e1: [g(1.0), g(1.0), g(1.0)],
                    e2: [g(1.0), g(1.0), g(1.0)],
                })
                .collect();
            let p = Tri4::pack(&tris);
            let (ta, ma) = ray.moller_trumbore4(&p, 10.0);
            let (tb, mb) = ray.moller_trumbore4_scalar(&p, 10.0);
            assert_eq!(ma & 8, 0, "the NaN lane is never hit");
            // lanes may differ only on razor-edge cases of rounding
            for l in 0..3 {
                if (ma ^ mb) & (1 << l) == 0 && ma & (1 << l) != 0 {
                    assert!((ta[l] - tb[l]).abs() <= 1e-4 * (1.0 + ta[l].abs()));
                }
            }
            assert!((ma ^ mb).count_ones() <= 1);
            tri_hits += ma.count_ones();
        }
        assert!(box_hits > 200 && tri_hits > 50, "{box_hits} {tri_hits}");
    }
}
