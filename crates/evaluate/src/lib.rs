//! Princeton Segmentation Benchmark metrics (Chen, Golovinskiy, Funkhouser, "A Benchmark for
//! 3D Mesh Segmentation", ACM TOG 28(3), 2009), exactly as the reference
//! `tools/psb_eval.py` (which follows the benchmark's own segEval tools) computes them:
//! Cut Discrepancy, area-weighted Hamming distance with Rm/Rf, Rand index error over face
//! pairs, and the consistency errors GCE/LCE (area variant) and GCEf/LCEf (face counts).
//!
//! All metrics are errors: 0 = identical, lower is better. The evaluated segmentation is S1,
//! the human reference S2. Labels are one `u32` per input face; their values are irrelevant
//! and a label covering disconnected patches is one segment.

pub mod average_radius;
pub mod consistency;
pub mod contingency;
pub mod cut_discrepancy;
pub mod edge_distance;
pub mod error;
pub mod hamming;
pub mod labels;
pub mod mesh_edges;
pub mod rand_index;

pub use error::Error;
pub use labels::segment_count;

use contingency::Contingency;
use edge_distance::EdgeGraph;
use mesh_edges::MeshEdges;
use mesh_io::Mesh;

/// The benchmark scores of one comparison, or their mean over several (see [`evaluate`]).
/// All dimensionless; `cd` is NaN (serialised as `null`) when undefined.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Scores {
    /// Rand index error `1 - RI` (face pairs, unweighted).
    pub ri_error: f64,
    /// Cut Discrepancy (pooled, / average radius); NaN if a segmentation has no cut.
    #[serde(deserialize_with = "null_as_nan")]
    pub cd: f64,
    /// Hamming distance `(rm + rf) / 2`, area-weighted.
    pub hd: f64,
    /// Hamming missing rate (human = reference).
    pub rm: f64,
    /// Hamming false-alarm rate.
    pub rf: f64,
    /// Global consistency error, area variant (the benchmark's published GCE).
    pub gce: f64,
    /// Local consistency error, area variant.
    pub lce: f64,
    /// Global consistency error, face-count variant.
    pub gce_f: f64,
    /// Local consistency error, face-count variant.
    pub lce_f: f64,
    /// Number of comparisons averaged.
    pub n_cmp: usize,
    /// Number of comparisons with a defined CD (those averaged into `cd`).
    pub n_cd: usize,
}

/// Reads a number, or `null` (how JSON writes NaN) as NaN.
fn null_as_nan<'de, D: serde::Deserializer<'de>>(d: D) -> Result<f64, D::Error> {
    let v: Option<f64> = serde::Deserialize::deserialize(d)?;
    Ok(v.unwrap_or(f64::NAN))
}

/// Per-mesh data every comparison needs: triangle areas, edges, edge graph, average radius.
struct Prepared<'a> {
    mesh: &'a Mesh,
    areas: Vec<f64>,
    edges: MeshEdges,
    graph: EdgeGraph,
    radius: f64,
}

/// One segmentation on a [`Prepared`] mesh: dense per-triangle labels, cut vertices and the
/// distance field to them.
struct Seg {
    labels: Vec<u32>,
    k: usize,
    cut: Vec<bool>,
    dist: Vec<f64>,
}

impl<'a> Prepared<'a> {
    fn new(mesh: &'a Mesh) -> Result<Self, Error> {
        if mesh.n_triangles() == 0 {
            return Err(Error::EmptyMesh);
        }
        if mesh.n_input_faces != mesh.n_triangles() {
            return Err(Error::NotTriangleMesh {
                input_faces: mesh.n_input_faces,
                triangles: mesh.n_triangles(),
            });
        }
        let areas = mesh_io::face_areas(mesh);
        let edges = MeshEdges::new(mesh);
        let graph = EdgeGraph::new(mesh, &edges);
        let radius = average_radius::average_radius(mesh, &areas);
        Ok(Prepared {
            mesh,
            areas,
            edges,
            graph,
            radius,
        })
    }

    fn check(&self, labels: &[u32], what: impl FnOnce() -> String) -> Result<(), Error> {
        if labels.len() != self.mesh.n_input_faces {
            return Err(Error::LengthMismatch {
                what: what(),
                got: labels.len(),
                expected: self.mesh.n_input_faces,
            });
        }
        Ok(())
    }

    fn seg(&self, labels: &[u32], with_cd: bool) -> Seg {
        let per_tri: Vec<u32> = self
            .mesh
            .source_face
            .iter()
            .map(|&f| labels[f as usize])
            .collect();
        let (labels, k) = labels::compact_labels(&per_tri);
        let cut = if with_cd {
            self.edges.cut_vertex_mask(&labels, self.mesh.n_vertices())
        } else {
            Vec::new()
        };
        Seg {
            labels,
            k,
            cut,
            dist: Vec::new(),
        }
    }

    /// Fills `seg.dist`, the distance to `seg`'s cut, exactly at the `targets` (the cut
    /// vertices of the segmentations it will be compared with; CD reads no other entry).
    fn with_dist(&self, mut seg: Seg, targets: &[bool]) -> Seg {
        if !seg.cut.is_empty() {
            seg.dist = self.graph.distances_to(&seg.cut, targets);
        }
        seg
    }

    fn compare(&self, s: &Seg, h: &Seg) -> Scores {
        let t = Contingency::new(&s.labels, s.k, &h.labels, h.k, &self.areas);
        let ham = hamming::hamming(&t);
        let c = consistency::consistency_errors(&t);
        let cd = cut_discrepancy::cut_discrepancy(&s.cut, &h.cut, &s.dist, &h.dist, self.radius);
        Scores {
            ri_error: rand_index::rand_index_error(&t),
            cd,
            hd: ham.hd,
            rm: ham.rm,
            rf: ham.rf,
            gce: c.gce,
            lce: c.lce,
            gce_f: c.gce_f,
            lce_f: c.lce_f,
            n_cmp: 1,
            n_cd: usize::from(!cd.is_nan()),
        }
    }
}

/// All benchmark scores of the segmentation `seg` against one human segmentation `human`.
///
/// `seg` and `human` hold one label per input face of `mesh` (length `mesh.n_input_faces`),
/// which must be an all-triangle mesh (every input face one triangle, as the benchmark's
/// OFF files). Cost: O(N log N) plus two Dijkstra runs on the edge graph.
///
/// # Errors
/// [`Error::LengthMismatch`] naming both counts, [`Error::NotTriangleMesh`],
/// [`Error::EmptyMesh`].
pub fn compare(mesh: &Mesh, seg: &[u32], human: &[u32]) -> Result<Scores, Error> {
    let p = Prepared::new(mesh)?;
    p.check(seg, || "the segmentation".into())?;
    p.check(human, || "the human segmentation".into())?;
    let (s, h) = (p.seg(seg, true), p.seg(human, true));
    let s_cut = s.cut.clone();
    let s = p.with_dist(s, &h.cut);
    let h = p.with_dist(h, &s_cut);
    Ok(p.compare(&s, &h))
}

/// The benchmark's per-mesh scores: the mean of [`compare`]`(mesh, seg, h)` over the human
/// segmentations `h` in `humans`. The CD mean skips comparisons with undefined CD (NaN),
/// and is NaN when all are undefined; `n_cmp` and `n_cd` count the comparisons.
///
/// The mesh data and the distance field of `seg` are computed once for all humans.
///
/// # Errors
/// [`Error::NoHumans`] for an empty `humans`; [`Error::LengthMismatch`] naming the human
/// segmentation's index and both counts; as [`compare`] otherwise.
pub fn evaluate(mesh: &Mesh, seg: &[u32], humans: &[Vec<u32>]) -> Result<Scores, Error> {
    if humans.is_empty() {
        return Err(Error::NoHumans);
    }
    let p = Prepared::new(mesh)?;
    p.check(seg, || "the segmentation".into())?;
    for (i, h) in humans.iter().enumerate() {
        p.check(h, || format!("human segmentation {i}"))?;
    }
    // our distance field is read at every human's cut vertices, each human's at ours
    let hs: Vec<Seg> = humans.iter().map(|h| p.seg(h, true)).collect();
    let mut any_cut = vec![false; mesh.n_vertices()];
    for h in &hs {
        for (a, &c) in any_cut.iter_mut().zip(&h.cut) {
            *a |= c;
        }
    }
    let s = p.with_dist(p.seg(seg, true), &any_cut);
    let rows: Vec<Scores> = hs
        .into_iter()
        .map(|h| p.compare(&s, &p.with_dist(h, &s.cut)))
        .collect();
    Ok(mean_scores(&rows))
}

/// Per-field mean of `rows` (CD over the rows with a defined CD only); `n_cmp`, `n_cd` are
/// summed. All fields NaN for an empty slice.
pub fn mean_scores(rows: &[Scores]) -> Scores {
    let mean = |f: fn(&Scores) -> f64| -> f64 {
        let v: Vec<f64> = rows.iter().map(f).filter(|x| !x.is_nan()).collect();
        if v.is_empty() {
            f64::NAN
        } else {
            v.iter().sum::<f64>() / v.len() as f64
        }
    };
    Scores {
        ri_error: mean(|s| s.ri_error),
        cd: mean(|s| s.cd),
        hd: mean(|s| s.hd),
        rm: mean(|s| s.rm),
        rf: mean(|s| s.rf),
        gce: mean(|s| s.gce),
        lce: mean(|s| s.lce),
        gce_f: mean(|s| s.gce_f),
        lce_f: mean(|s| s.lce_f),
        n_cmp: rows.iter().map(|s| s.n_cmp).sum(),
        n_cd: rows.iter().map(|s| s.n_cd).sum(),
    }
}

/// Helpers of the crate's tests.
#[cfg(test)]
pub(crate) mod test_util {
    use mesh_io::Mesh;

    /// A deterministic xorshift64 stream from `seed` (nonzero).
    pub(crate) fn xorshift(seed: u64) -> impl FnMut() -> u64 {
        let mut state = seed;
        move || {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            state
        }
    }

    /// An `(n - 1) x (n - 1)` grid of unit squares in the plane z = 0 (vertex `j n + i` at
    /// `(i, j)`), two triangles per square.
    pub(crate) fn grid(n: usize) -> Mesh {
        let mut v = Vec::new();
        for j in 0..n {
            for i in 0..n {
                v.push([i as f64, j as f64, 0.0]);
            }
        }
        let n = n as u32;
        let mut t = Vec::new();
        for j in 0..n - 1 {
            for i in 0..n - 1 {
                let a = j * n + i;
                t.push([a, a + 1, a + n + 1]);
                t.push([a, a + n + 1, a + n]);
            }
        }
        Mesh::from_triangles(v, t).unwrap()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A 4 x 4 grid of unit squares in the plane z = 0, two triangles per square (32 faces).
    fn grid() -> Mesh {
        crate::test_util::grid(5)
    }

    /// Left half (x < 2) label 0, right half 1.
    fn halves(m: &Mesh) -> Vec<u32> {
        m.triangles
            .iter()
            .map(|t| {
                let cx: f64 = t.iter().map(|&i| m.vertices[i as usize][0]).sum::<f64>() / 3.0;
                u32::from(cx > 2.0)
            })
            .collect()
    }

    #[test]
    fn identical_segmentations_score_zero() {
        let m = grid();
        let s = halves(&m);
        let relabelled: Vec<u32> = s.iter().map(|&l| 10 - 3 * l).collect();
        let r = compare(&m, &s, &relabelled).unwrap();
        assert_eq!(
            (r.ri_error, r.hd, r.rm, r.rf, r.gce, r.lce),
            (0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
        );
        assert_eq!(r.cd, 0.0);
        assert_eq!(segment_count(&s), 2);
    }

    #[test]
    fn one_segment_and_every_face_closed_forms() {
        // Against the halves (16 + 16 faces, equal areas), N = 32. One segment: the
        // 16 * 16 pairs split by the halves disagree; Rm = 0, Rf = 1/2; CD undefined.
        let m = grid();
        let h = halves(&m);
        let none = vec![0u32; 32];
        let r = compare(&m, &none, &h).unwrap();
        let pairs = 32.0 * 31.0 / 2.0;
        assert!((r.ri_error - 256.0 / pairs).abs() < 1e-15);
        assert_eq!(r.rm, 0.0);
        assert!((r.rf - 0.5).abs() < 1e-15 && (r.hd - 0.25).abs() < 1e-15);
        assert!(r.cd.is_nan() && r.n_cd == 0);
        assert_eq!((r.gce, r.lce), (0.0, 0.0));
        // every face its own segment: pairs together in the halves disagree: 2 C(16,2);
        // Rf = 0, Rm = 1 - 2 (1/32) = 15/16.
        let every: Vec<u32> = (0..32).collect();
        let r = compare(&m, &every, &h).unwrap();
        assert!((r.ri_error - 240.0 / pairs).abs() < 1e-15);
        assert!((r.rm - 15.0 / 16.0).abs() < 1e-15 && r.rf == 0.0);
        // The cut vertices of `every` are all vertices except the corners (4,0) and (0,4),
        // which lie on boundary edges only (the diagonals run (i,j)-(i+1,j+1)). The halves'
        // cut is the 5 vertices of the line x = 2, and grid distances to it are |x - 2|:
        // pooled mean = (5 (2+1+0+1+2) - 2 - 2) / (23 + 5) = 26/28.
        let expect = 26.0 / 28.0 / average_radius::average_radius(&m, &mesh_io::face_areas(&m));
        assert!((r.cd - expect).abs() < 1e-12, "{} vs {}", r.cd, expect);
    }

    #[test]
    fn evaluate_means_over_humans_and_skips_undefined_cd() {
        let m = grid();
        let h = halves(&m);
        let none = vec![7u32; 32];
        let a = compare(&m, &h, &h).unwrap();
        let b = compare(&m, &h, &none).unwrap();
        let e = evaluate(&m, &h, &[h.clone(), none.clone()]).unwrap();
        assert!((e.ri_error - 0.5 * (a.ri_error + b.ri_error)).abs() < 1e-15);
        assert!((e.rm - 0.5 * (a.rm + b.rm)).abs() < 1e-15);
        assert_eq!(e.cd, a.cd);
        assert_eq!((e.n_cmp, e.n_cd), (2, 1));
        let js = serde_json::to_string(&b).unwrap();
        assert!(js.contains("\"cd\":null"), "{js}");
    }

    #[test]
    fn errors_name_the_counts() {
        let m = grid();
        let e = compare(&m, &[0; 31], &[0; 32]).unwrap_err().to_string();
        assert_eq!(
            e,
            "the segmentation has 31 labels, but the mesh has 32 faces"
        );
        let e = evaluate(&m, &[0; 32], &[vec![0; 32], vec![1; 33]])
            .unwrap_err()
            .to_string();
        assert_eq!(
            e,
            "human segmentation 1 has 33 labels, but the mesh has 32 faces"
        );
        assert_eq!(evaluate(&m, &[0; 32], &[]).unwrap_err(), Error::NoHumans);
        let empty = Mesh::default();
        assert_eq!(compare(&empty, &[], &[]).unwrap_err(), Error::EmptyMesh);
        let mut poly = m.clone();
        poly.n_input_faces = 31;
        poly.source_face[31] = 30;
        assert!(matches!(
            compare(&poly, &[0; 31], &[0; 31]),
            Err(Error::NotTriangleMesh { .. })
        ));
    }
}
