//! Clean-up of face labels: small connected pieces merged into their neighbours.

use crate::Error;
use mesh_io::topology::triangle_adjacency;
use mesh_io::Mesh;
use std::cmp::Reverse;
use std::collections::{BTreeMap, BinaryHeap};

/// Default `min_area_fraction` of [`cleanup`]: pieces below 1 % of the surface area merge.
pub const DEFAULT_MIN_AREA_FRACTION: f64 = 0.01;

/// Splits a face labelling into connected pieces and merges the small ones.
///
/// 1. Pieces = connected components of triangles with equal labels, across shared edges
///    (`mesh_io::topology::triangle_adjacency`).
/// 2. While the smallest piece with a neighbour has area `< min_area_fraction * A` (A = total
///    surface area), it is merged into the neighbouring piece with the longest shared
///    boundary (sum of the Euclidean lengths of the shared edges; ties to the earlier
///    piece) and takes its label; pieces of equal label that become adjacent fuse.
/// 3. With `max_parts = Some(K)`, merging of the smallest piece (same rule) continues until at
///    most K pieces remain.
///
/// 0. First, every *isolated* triangle (no edge neighbour: a degenerate triangle whose
///    corners are one vertex, or a lone floating triangle) is attached to a non-isolated
///    triangle, its *anchor*, and belongs to the anchor's piece from the start (its own
///    label is dropped, its area joins the piece). The anchor is, among the non-isolated
///    triangles sharing a vertex with it, the one with the nearest centroid (Euclidean,
///    ties to the lower index); isolated triangles that share vertices only with other
///    isolated ones take the anchor of such a neighbour (breadth-first); the rest take the
///    non-isolated triangle with the nearest centroid (brute force, O(r n) for r such
///    triangles). So a degenerate face never becomes a part of its own, and with
///    `Some(K)` the result has exactly K parts whenever the mesh has at least K triangles
///    that are not isolated and no edge-connected component beyond the K-th.
///    When every triangle is isolated (a triangle soup), nothing is attached.
///
/// Pieces without any neighbour (an edge-connected component of the mesh that is one
/// piece) are never merged, so fewer than K pieces may be impossible; then more than K
/// remain.
/// Output: one label per input face, the pieces numbered `0..m-1` by first occurrence
/// (face 0 has label 0). Input `face_labels`: one label per input face (triangles take the
/// label of their input face). Areas in squared mesh units; the fraction is dimensionless.
///
/// # Errors
/// [`Error::LengthMismatch`] when `face_labels.len() != mesh.n_input_faces`;
/// [`Error::Parameter`] for a `min_area_fraction` outside `[0, 1]` (or NaN) or
/// `max_parts = Some(0)`.
pub fn cleanup(
    mesh: &Mesh,
    face_labels: &[u32],
    min_area_fraction: f64,
    max_parts: Option<usize>,
) -> Result<Vec<u32>, Error> {
    if face_labels.len() != mesh.n_input_faces {
        return Err(Error::LengthMismatch {
            what: "face labels".into(),
            got: face_labels.len(),
            expected: mesh.n_input_faces,
        });
    }
    if !(0.0..=1.0).contains(&min_area_fraction) {
        return Err(Error::Parameter(format!(
            "min_area_fraction {min_area_fraction} is not in [0, 1]"
        )));
    }
    if max_parts == Some(0) {
        return Err(Error::Parameter("max_parts must be at least 1".into()));
    }
    let nt = mesh.n_triangles();
    let tri_label: Vec<u32> = mesh
        .source_face
        .iter()
        .map(|&f| face_labels[f as usize])
        .collect();
    let (off, nb) = triangle_adjacency(mesh);
    let areas = mesh_io::face_areas(mesh);

    // 0. isolated triangles follow their anchor
    let anchor = anchors(mesh, &off);

    // 1. pieces
    let mut piece = vec![u32::MAX; nt];
    let mut n_pieces = 0usize;
    let mut stack = Vec::new();
    for s in 0..nt {
        if piece[s] != u32::MAX || anchor[s] as usize != s {
            continue;
        }
        piece[s] = n_pieces as u32;
        stack.push(s);
        while let Some(t) = stack.pop() {
            for &u in &nb[off[t]..off[t + 1]] {
                let u = u as usize;
                if piece[u] == u32::MAX && tri_label[u] == tri_label[t] {
                    piece[u] = n_pieces as u32;
                    stack.push(u);
                }
            }
        }
        n_pieces += 1;
    }
    for t in 0..nt {
        piece[t] = piece[anchor[t] as usize];
    }
    let mut g = PieceGraph {
        area: vec![0.0; n_pieces],
        label: vec![0; n_pieces],
        adj: vec![BTreeMap::new(); n_pieces],
        parent: (0..n_pieces as u32).collect(),
        alive: n_pieces,
    };
    for t in 0..nt {
        let p = piece[t] as usize;
        g.area[p] += areas[t];
        g.label[p] = tri_label[anchor[t] as usize];
        for &u in &nb[off[t]..off[t + 1]] {
            let q = piece[u as usize] as usize;
            if q != p {
                let l = shared_length(mesh, t, u as usize);
                *g.adj[p].entry(q as u32).or_insert(0.0) += l;
            }
        }
    }
    let total: f64 = g.area.iter().sum();
    let threshold = min_area_fraction * total;
    let limit = max_parts.unwrap_or(usize::MAX);

    // 2. and 3. merge the smallest piece while it is too small or there are too many
    let mut heap: BinaryHeap<Reverse<(Key, u32)>> = (0..n_pieces)
        .map(|p| Reverse((Key(g.area[p]), p as u32)))
        .collect();
    while let Some(Reverse((Key(a), p))) = heap.pop() {
        let p = p as usize;
        if g.parent[p] as usize != p || a != g.area[p] {
            continue; // merged away or stale entry
        }
        if !(a < threshold || g.alive > limit) {
            break;
        }
        let Some(q) = g.best_neighbour(p) else {
            continue;
        };
        let s = g.merge(p, q);
        heap.push(Reverse((Key(g.area[s]), s as u32)));
    }

    // renumber surviving pieces by first occurrence over input faces
    let per_tri: Vec<u32> = piece.iter().map(|&p| g.find(p as usize) as u32).collect();
    let per_face = mesh.per_input_face(&per_tri);
    let mut map: BTreeMap<u32, u32> = BTreeMap::new();
    Ok(per_face
        .iter()
        .map(|&p| {
            let next = map.len() as u32;
            *map.entry(p).or_insert(next)
        })
        .collect())
}

/// For every triangle its anchor (step 0 of [`cleanup`]): itself when it has an edge
/// neighbour (`off[t] < off[t + 1]`) or when every triangle is isolated, else a
/// non-isolated triangle.
fn anchors(mesh: &Mesh, off: &[usize]) -> Vec<u32> {
    let nt = mesh.n_triangles();
    let isolated: Vec<bool> = (0..nt).map(|t| off[t] == off[t + 1]).collect();
    let mut anchor: Vec<u32> = (0..nt as u32).collect();
    if !isolated.contains(&true) || !isolated.contains(&false) {
        return anchor;
    }
    let centroid = |t: usize| {
        let tri = mesh.triangles[t];
        let mut c = [0.0; 3];
        for &v in &tri {
            let p = mesh.vertices[v as usize];
            for k in 0..3 {
                c[k] += p[k] / 3.0;
            }
        }
        c
    };
    let d2 = |a: [f64; 3], b: [f64; 3]| (0..3).map(|k| (a[k] - b[k]).powi(2)).sum::<f64>();
    // the nearest of `candidates` (non-isolated triangles) to triangle t; ties: lower index
    let nearest = |t: usize, candidates: &mut dyn Iterator<Item = usize>| {
        let c = centroid(t);
        let mut best: Option<(f64, usize)> = None;
        for u in candidates {
            let e = d2(c, centroid(u));
            if best.is_none_or(|(be, bu)| e < be || (e == be && u < bu)) {
                best = Some((e, u));
            }
        }
        best.map(|b| b.1)
    };
    // triangles of each vertex (CSR), each triangle listed once per distinct corner
    let nv = mesh.n_vertices();
    let mut vo = vec![0usize; nv + 1];
    let corners = |t: usize| {
        let mut c = mesh.triangles[t];
        c.sort_unstable();
        [
            Some(c[0]),
            (c[1] != c[0]).then_some(c[1]),
            (c[2] != c[1]).then_some(c[2]),
        ]
    };
    for t in 0..nt {
        for v in corners(t).into_iter().flatten() {
            vo[v as usize + 1] += 1;
        }
    }
    for v in 0..nv {
        vo[v + 1] += vo[v];
    }
    let mut fill = vo.clone();
    let mut vt = vec![0u32; vo[nv]];
    for t in 0..nt {
        for v in corners(t).into_iter().flatten() {
            vt[fill[v as usize]] = t as u32;
            fill[v as usize] += 1;
        }
    }
    let around = |t: usize| {
        corners(t).into_iter().flatten().flat_map(|v| {
            vt[vo[v as usize]..vo[v as usize + 1]]
                .iter()
                .map(|&u| u as usize)
        })
    };
    // isolated triangles sharing a vertex with a non-isolated one, then breadth-first
    let mut done = vec![false; nt];
    let mut queue = std::collections::VecDeque::new();
    for t in (0..nt).filter(|&t| isolated[t]) {
        if let Some(a) = nearest(t, &mut around(t).filter(|&u| !isolated[u])) {
            anchor[t] = a as u32;
            done[t] = true;
            queue.push_back(t);
        }
    }
    while let Some(t) = queue.pop_front() {
        for u in around(t) {
            if isolated[u] && !done[u] {
                anchor[u] = anchor[t];
                done[u] = true;
                queue.push_back(u);
            }
        }
    }
    // the rest: nearest centroid over all non-isolated triangles
    for t in 0..nt {
        if isolated[t] && !done[t] {
            if let Some(a) = nearest(t, &mut (0..nt).filter(|&u| !isolated[u])) {
                anchor[t] = a as u32;
            }
        }
    }
    anchor
}

/// Total f64 order for the heap (areas are finite and non-negative).
#[derive(Clone, Copy, PartialEq)]
struct Key(f64);
impl Eq for Key {}
impl PartialOrd for Key {
    fn partial_cmp(&self, o: &Self) -> Option<std::cmp::Ordering> {
        Some(self.cmp(o))
    }
}
impl Ord for Key {
    fn cmp(&self, o: &Self) -> std::cmp::Ordering {
        self.0.total_cmp(&o.0)
    }
}

/// Length of the edges shared by triangles `t` and `u` (mesh units).
fn shared_length(mesh: &Mesh, t: usize, u: usize) -> f64 {
    let (a, b) = (mesh.triangles[t], mesh.triangles[u]);
    let mut l = 0.0;
    for k in 0..3 {
        let (v, w) = (a[k], a[(k + 1) % 3]);
        if v != w && b.contains(&v) && b.contains(&w) {
            let (p, q) = (mesh.vertices[v as usize], mesh.vertices[w as usize]);
            l += ((p[0] - q[0]).powi(2) + (p[1] - q[1]).powi(2) + (p[2] - q[2]).powi(2)).sqrt();
        }
    }
    l
}

/// Pieces with areas, labels and boundary lengths to their neighbours, under merging.
struct PieceGraph {
    area: Vec<f64>,
    label: Vec<u32>,
    adj: Vec<BTreeMap<u32, f64>>,
    parent: Vec<u32>,
    alive: usize,
}

impl PieceGraph {
    fn find(&mut self, mut p: usize) -> usize {
        while self.parent[p] as usize != p {
            let gp = self.parent[self.parent[p] as usize];
            self.parent[p] = gp;
            p = gp as usize;
        }
        p
    }

    /// The neighbour with the longest shared boundary (ties: the smallest piece id).
    fn best_neighbour(&self, p: usize) -> Option<usize> {
        let mut best: Option<(f64, u32)> = None;
        for (&q, &l) in &self.adj[p] {
            if best.is_none_or(|(bl, _)| l > bl) {
                best = Some((l, q));
            }
        }
        best.map(|b| b.1 as usize)
    }

    /// Merges piece `p` into `q` (the result has q's label), then fuses neighbours of equal
    /// label. Returns the surviving representative.
    fn merge(&mut self, p: usize, q: usize) -> usize {
        let label = self.label[q];
        let mut s = self.join(p, q);
        self.label[s] = label;
        loop {
            let same: Vec<usize> = self.adj[s]
                .keys()
                .map(|&r| r as usize)
                .filter(|&r| self.label[r] == label)
                .collect();
            if same.is_empty() {
                return s;
            }
            for r in same {
                if self.parent[r] as usize == r && r != s {
                    s = self.join(s, r);
                    self.label[s] = label;
                }
            }
        }
    }

    /// Unites two live adjacent pieces (small-to-large on the adjacency maps); returns the
    /// representative.
    fn join(&mut self, a: usize, b: usize) -> usize {
        let (big, small) = if self.adj[a].len() >= self.adj[b].len() {
            (a, b)
        } else {
            (b, a)
        };
        let small_adj = std::mem::take(&mut self.adj[small]);
        self.adj[big].remove(&(small as u32));
        for (r, l) in small_adj {
            let r = r as usize;
            if r == big {
                continue;
            }
            self.adj[r].remove(&(small as u32));
            *self.adj[r].entry(big as u32).or_insert(0.0) += l;
            *self.adj[big].entry(r as u32).or_insert(0.0) += l;
        }
        self.area[big] += self.area[small];
        self.parent[small] = big as u32;
        self.alive -= 1;
        big
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// `w x h` grid of unit squares at x offset `x0`, two triangles per square; triangles
    /// of square (i, j) are `2 (j w + i)` and `+1`.
    fn grid(w: u32, h: u32) -> Mesh {
        let mut v = Vec::new();
        for j in 0..=h {
            for i in 0..=w {
                v.push([i as f64, j as f64, 0.0]);
            }
        }
        let mut t = Vec::new();
        for j in 0..h {
            for i in 0..w {
                let a = j * (w + 1) + i;
                t.push([a, a + 1, a + w + 2]);
                t.push([a, a + w + 2, a + w + 1]);
            }
        }
        Mesh::from_triangles(v, t).unwrap()
    }

    /// Labels from a function of the square (i, j).
    fn paint(w: u32, h: u32, f: impl Fn(u32, u32) -> u32) -> Vec<u32> {
        let mut l = Vec::new();
        for j in 0..h {
            for i in 0..w {
                l.push(f(i, j));
                l.push(f(i, j));
            }
        }
        l
    }

    #[test]
    fn small_island_merges_into_surrounding_part_and_threshold_is_strict() {
        let m = grid(10, 10);
        let l = paint(10, 10, |i, j| if (i, j) == (5, 5) { 7 } else { 3 });
        // island area 1 = 1 % of 100: merged at 2 %, kept at 1 % (not below) and 0.5 %
        assert_eq!(cleanup(&m, &l, 0.02, None).unwrap(), vec![0; 200]);
        for frac in [0.01, 0.005] {
            let out = cleanup(&m, &l, frac, None).unwrap();
            let expect: Vec<u32> = l.iter().map(|&x| u32::from(x == 7)).collect();
            assert_eq!(out, expect, "fraction {frac}");
        }
    }

    #[test]
    fn merges_into_the_longest_shared_boundary() {
        // left (i < 4 and the column i = 4 above j = 2) label 0, right (i >= 5) label 1,
        // a 1 x 3 piece at i = 4, j < 3 labelled 2: boundary 4 with the left, 3 with the right.
        let m = grid(10, 10);
        let l = paint(10, 10, |i, j| {
            if i == 4 && j < 3 {
                2
            } else {
                u32::from(i >= 5)
            }
        });
        let out = cleanup(&m, &l, 0.05, None).unwrap();
        let expect = paint(10, 10, |i, _| u32::from(i >= 5));
        assert_eq!(out, expect);
    }

    #[test]
    fn disconnected_label_splits_and_max_parts_merges_smallest() {
        let m = grid(10, 10);
        // label 0 in two disconnected columns bands (i < 2 and i >= 8), label 1 between
        let l = paint(10, 10, |i, _| u32::from((2..8).contains(&i)));
        let out = cleanup(&m, &l, 0.01, None).unwrap();
        assert_eq!(
            out,
            paint(10, 10, |i, _| if i < 2 {
                0
            } else if i < 8 {
                1
            } else {
                2
            })
        );
        // at most 2 parts: the first of the two equal 20 % bands joins the middle
        let out = cleanup(&m, &l, 0.01, Some(2)).unwrap();
        assert_eq!(out, paint(10, 10, |i, _| u32::from(i >= 8)));
        // four quadrants of equal area, at most 3 parts
        let q = paint(10, 10, |i, j| u32::from(i >= 5) + 2 * u32::from(j >= 5));
        let out = cleanup(&m, &q, 0.0, Some(3)).unwrap();
        let n_parts = 1 + *out.iter().max().unwrap() as usize;
        assert_eq!(n_parts, 3);
        assert_eq!(cleanup(&m, &q, 0.0, Some(4)).unwrap(), q);
    }

    /// The 10 x 10 grid plus extra triangles `extra` (over extra vertices `pts`), each its
    /// own input face.
    fn grid_plus(pts: &[[f64; 3]], extra: &[[u32; 3]]) -> Mesh {
        let g = grid(10, 10);
        let mut v = g.vertices.clone();
        v.extend_from_slice(pts);
        let mut t = g.triangles.clone();
        t.extend_from_slice(extra);
        Mesh::from_triangles(v, t).unwrap()
    }

    #[test]
    fn isolated_and_degenerate_faces_join_the_nearest_part_and_k_is_kept() {
        // four quadrants; vertex 0 is the grid corner (0, 0), in quadrant 0; vertex 120 is
        // (10, 10), in quadrant 3. Extra: a degenerate face [0, 0, 0] labelled 9, a
        // degenerate face at vertex 120 labelled 0 (the "wrong" part), a floating triangle
        // near (10, 0) labelled 5 and a degenerate face on it labelled 6.
        let m = grid_plus(
            &[[11.0, 0.0, 0.0], [12.0, 0.0, 0.0], [11.0, 1.0, 0.0]],
            &[[0, 0, 0], [120, 120, 120], [121, 122, 123], [121, 121, 121]],
        );
        let mut l = paint(10, 10, |i, j| u32::from(i >= 5) + 2 * u32::from(j >= 5));
        l.extend([9, 0, 5, 6]);
        let quadrants = paint(10, 10, |i, j| u32::from(i >= 5) + 2 * u32::from(j >= 5));
        for k in [4, 3, 2, 1] {
            let out = cleanup(&m, &l, 0.0, Some(k)).unwrap();
            let n_parts = 1 + *out.iter().max().unwrap() as usize;
            assert_eq!(n_parts, k, "K = {k}: {out:?}");
            // each extra face has the part of the grid triangle it is attached to
            assert_eq!(out[200], out[0], "degenerate face at vertex 0");
            assert_eq!(out[201], out[199], "degenerate face at vertex 120");
            assert_eq!(
                out[202], out[18],
                "floating triangle, nearest is square (9, 0)"
            );
            assert_eq!(
                out[203], out[18],
                "degenerate face on the floating triangle"
            );
            if k == 4 {
                assert_eq!(&out[..200], &quadrants[..]);
            }
        }
        // without K the zero-area faces do not survive as parts either
        let out = cleanup(&m, &l, 0.0, None).unwrap();
        assert_eq!(&out[..200], &quadrants[..]);
        assert_eq!(out[200..], [0, 3, 1, 1]);
    }

    #[test]
    fn a_triangle_soup_keeps_its_triangles() {
        // every triangle isolated: nothing to attach to, nothing merged
        let m = Mesh::from_triangles(
            vec![[0.0; 3], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [5.0, 0.0, 0.0]],
            vec![[0, 1, 2], [3, 3, 3]],
        )
        .unwrap();
        assert_eq!(cleanup(&m, &[4, 4], 0.5, Some(1)).unwrap(), vec![0, 1]);
    }

    #[test]
    fn isolated_components_stay_and_errors() {
        // two separate grids: a 10 x 10 and a 1 x 1 (1/101 of the area, no neighbour)
        let a = grid(10, 10);
        let b = grid(1, 1);
        let mut v = a.vertices.clone();
        let off = v.len() as u32;
        v.extend(b.vertices.iter().map(|p| [p[0] + 20.0, p[1], p[2]]));
        let mut t = a.triangles.clone();
        t.extend(b.triangles.iter().map(|x| x.map(|i| i + off)));
        let m = Mesh::from_triangles(v, t).unwrap();
        let l: Vec<u32> = (0..202).map(|f| u32::from(f >= 200)).collect();
        assert_eq!(cleanup(&m, &l, 0.05, Some(1)).unwrap(), l);
        assert!(matches!(
            cleanup(&m, &l[..10], 0.01, None),
            Err(Error::LengthMismatch { .. })
        ));
        assert!(matches!(
            cleanup(&m, &l, f64::NAN, None),
            Err(Error::Parameter(_))
        ));
        assert!(matches!(
            cleanup(&m, &l, 0.01, Some(0)),
            Err(Error::Parameter(_))
        ));
    }
}
