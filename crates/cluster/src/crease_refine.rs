//! Boundary refinement on concave creases: a Potts graph cut over the mesh's faces.
//!
//! After step 2, each input face `f` has a part `l_f` in `0..K`. The refinement minimises
//!
//! ```text
//! E(l) = sum_f  (a_f / A) |u_f - c_{l_f}|^2 / s^2                       (data)
//!      + lambda sum_{e = (f, g)} (len_e / sqrt(A)) c(theta_e) [l_f != l_g]  (boundary)
//! ```
//!
//! by alpha-expansion ([`crate::alpha_expansion`]), starting from the given labels:
//! - `u_f` is the mean of u* over the corners of each triangle of `f` (the triangles' terms
//!   add up), `c_l` the part centroids of step 2 (same channel space), `a_f` areas, `A` the
//!   total area, and `s^2 = sum_f a_f min_l |u_f - c_l|^2 / A` the area-mean squared distance
//!   to the nearest centroid, so the data term is dimensionless and sums to about 1;
//! - `len_e / sqrt(A)` makes the boundary term a dimensionless length, so `lambda` means the
//!   same at every mesh resolution and scale (a boundary one surface-diameter long costs
//!   about `lambda`);
//! - `c(theta)` prices the dihedral angle `theta_e` in `[0, pi]` between the two faces'
//!   normals: `exp(-theta / theta0)` across a concave edge (a valley: the far corner of
//!   one triangle lies above the other's plane), `exp(-CONVEX_FACTOR theta / theta0)`
//!   across a convex one, 1 on flat ground. So a boundary is cheap along a concave crease
//!   (the minima rule: D. D. Hoffman, W. A. Richards, "Parts of recognition", Cognition
//!   18, 1984) and dear across flat or convex ground. `CONVEX_FACTOR = 0.2` follows the
//!   convex/concave ratio of the angular distance of S. Katz, A. Tal, "Hierarchical mesh
//!   decomposition using fuzzy clustering and cuts", SIGGRAPH 2003.
//!
//! The result has no higher E than the input labels (moves are kept only when they lower
//! the exactly computed E). Faces of polygons are one node; edges inside a polygon are not
//! boundaries. Labels stay in `0..K`; a part may vanish.

use crate::alpha_expansion::Potts;
use crate::points::{check_centroids, check_channels, dist2};
use crate::Error;
use mesh_io::topology::edge_triangle_pairs;
use mesh_io::vec3::{cross, dot, norm, sub};
use mesh_io::Mesh;
use rayon::prelude::*;

/// Triangles (edges) per parallel task of [`crease_problem`].
const CHUNK: usize = 4096;

/// Convex edges count their angle at this fraction (see the module docs).
pub const CONVEX_FACTOR: f64 = 0.2;
/// Cycles of expansion moves over the labels: one. On the tuning quarter of the benchmark
/// a second cycle (which converged every mesh) changed 1-RI / HD by under 0.0005
/// (0.1197 / 0.1217 with one, 0.1198 / 0.1213 with two or up to four) at twice the time.
pub const MAX_CYCLES: usize = 1;
/// On a mesh of more than [`BAND_ABOVE_FACES`] input faces, each expansion move may
/// relabel only faces at most this many face-adjacency steps from a part boundary
/// ([`Potts::minimise_within`]), so that the refinement's cost stays about linear.
/// Unrestricted moves on such fine meshes push flow along paths as long as the parts and
/// cost about n^2 (one mesh, 317 subdivided: 6.6 s at 221k faces, 130 s at 887k; with the
/// band 0.44 s and 1.5 s). On the benchmark (at most 56k faces) the moves are not
/// restricted: there they relabel regions more than 64 steps wide, and a band of 64
/// raised 1-RI from 0.1299 to 0.1316.
pub const BAND: usize = 16;
/// Meshes with more input faces than this get the [`BAND`]; the others unrestricted moves.
pub const BAND_ABOVE_FACES: usize = 100_000;

/// A boundary edge of the Potts problem: two input faces and the cost of a cut between them.
pub type Edge = (u32, u32, f64);

/// What [`crease_refine`] did.
#[derive(Clone, Debug, PartialEq)]
pub struct Refined {
    /// One label per input face, in `0..K`.
    pub labels: Vec<u32>,
    /// E of the input labels (dimensionless).
    pub energy_before: f64,
    /// E of the result (`<= energy_before`).
    pub energy_after: f64,
    /// Faces whose label changed.
    pub changed: usize,
    /// Cycles over the labels run.
    pub cycles: usize,
}

/// The per-input-face Potts problem of the module docs: data costs (`n_input_faces * K`,
/// row-major) and the boundary edges between distinct input faces.
///
/// `channels`: d channels of n vertex values (u*, in step 2's channel space); `centroids`:
/// K rows of length d. `lambda >= 0`, `theta0 > 0` (radians).
///
/// Runs on all threads of the current pool, with the one-thread loop's bits (tested).
///
/// # Errors
/// [`Error::LengthMismatch`] for channels not of length n or centroids not of length d;
/// [`Error::Empty`] for no channel or no centroid; [`Error::Parameter`] for a negative or
/// non-finite `lambda` or a non-positive `theta0`; [`Error::NonFinite`] for a NaN in u*.
pub fn crease_problem(
    mesh: &Mesh,
    channels: &[Vec<f64>],
    centroids: &[Vec<f64>],
    lambda: f64,
    theta0: f64,
) -> Result<(Vec<f64>, Vec<Edge>), Error> {
    if !(lambda.is_finite() && lambda >= 0.0) {
        return Err(Error::Parameter(format!(
            "refine lambda {lambda} is not a finite number >= 0"
        )));
    }
    if !(theta0.is_finite() && theta0 > 0.0) {
        return Err(Error::Parameter(format!(
            "crease angle {theta0} is not a positive number of radians"
        )));
    }
    let d = channels.len();
    let k = centroids.len();
    check_channels(channels, mesh.n_vertices())?;
    if k == 0 {
        return Err(Error::Empty("no centroids".into()));
    }
    check_centroids(centroids, d)?;
    let nf = mesh.n_input_faces;
    let nt = mesh.n_triangles();
    // every per-triangle and per-edge value below is computed on all threads, each with
    // the arithmetic of a one-thread loop, and every sum over triangles is then taken in
    // triangle order on one thread: the same bits on any number of threads
    let areas: Vec<f64> = (0..nt)
        .into_par_iter()
        .with_min_len(CHUNK)
        .map(|t| mesh_io::triangle_area(mesh, t))
        .collect();
    let total: f64 = areas.iter().sum();
    let total = if total > 0.0 { total } else { 1.0 };

    // data: sum over each face's triangles of a_t |u_t - c_l|^2; per triangle first
    // (`w q_l` for every l, and `w min_l q_l`), then summed per face
    let mut per_triangle = vec![0.0; nt * k];
    let mut nearest_t = vec![0.0; nt];
    per_triangle
        .par_chunks_mut(k)
        .zip(nearest_t.par_iter_mut())
        .enumerate()
        .with_min_len(CHUNK)
        .for_each_init(
            || vec![0.0; d],
            |mean, (t, (row, near))| {
                let tri = &mesh.triangles[t];
                for (c, m) in mean.iter_mut().enumerate() {
                    *m = tri.iter().map(|&v| channels[c][v as usize]).sum::<f64>() / 3.0;
                }
                let w = areas[t] / total;
                let mut best = f64::INFINITY;
                for (x, c) in row.iter_mut().zip(centroids) {
                    let q = dist2(mean, c);
                    *x = w * q;
                    best = best.min(q);
                }
                *near = w * best;
            },
        );
    let nearest: f64 = nearest_t.iter().sum();
    drop(nearest_t);
    let identity = nf == nt
        && mesh
            .source_face
            .iter()
            .enumerate()
            .all(|(t, &f)| f as usize == t);
    let mut data = if identity {
        // one triangle per face: the face's sum is `0 + w q`, which is `w q` (both >= 0)
        per_triangle
    } else {
        let mut data = vec![0.0; nf * k];
        for (t, row) in per_triangle.chunks(k).enumerate() {
            let f = mesh.source_face[t] as usize;
            for (x, v) in data[f * k..(f + 1) * k].iter_mut().zip(row) {
                *x += v;
            }
        }
        data
    };
    if nearest > 0.0 {
        data.par_iter_mut()
            .with_min_len(CHUNK)
            .for_each(|x| *x /= nearest);
    }

    // boundary: triangle edges between distinct input faces
    let normals: Vec<[f64; 3]> = (0..nt)
        .into_par_iter()
        .with_min_len(CHUNK)
        .map(|t| mesh_io::triangle_normal(mesh, t))
        .collect();
    let scale = lambda / total.sqrt();
    let pairs = edge_triangle_pairs(mesh);
    // the weight of every pair (0 inside a face), then the edges of positive weight in
    // pair order, at their exact count (an unindexed parallel collect would hold the list
    // twice for a moment)
    let weights: Vec<f64> = pairs
        .par_iter()
        .with_min_len(CHUNK)
        .map(|&([a, b], t1, t2)| {
            let (a, b, t1, t2) = (a as usize, b as usize, t1 as usize, t2 as usize);
            if mesh.source_face[t1] == mesh.source_face[t2] {
                return 0.0;
            }
            let len = norm(sub(mesh.vertices[a], mesh.vertices[b]));
            scale * len * crease_cost(mesh, &normals, t1, t2, a, b, theta0)
        })
        .collect();
    drop(normals);
    let mut edges = Vec::with_capacity(weights.iter().filter(|&&w| w > 0.0).count());
    for (&(_, t1, t2), &w) in pairs.iter().zip(&weights) {
        if w > 0.0 {
            edges.push((
                mesh.source_face[t1 as usize],
                mesh.source_face[t2 as usize],
                w,
            ));
        }
    }
    Ok((data, edges))
}

/// `c(theta)` of the module docs for the edge `(a, b)` shared by triangles `t1` and `t2`.
fn crease_cost(
    mesh: &Mesh,
    normals: &[[f64; 3]],
    t1: usize,
    t2: usize,
    a: usize,
    b: usize,
    theta0: f64,
) -> f64 {
    let (n1, n2) = (normals[t1], normals[t2]);
    if norm(n1) == 0.0 || norm(n2) == 0.0 {
        return 1.0; // a degenerate triangle: no angle
    }
    let theta = norm(cross(n1, n2)).atan2(dot(n1, n2));
    // the corner of t2 off the edge, above t1's plane = concave
    let far = mesh.triangles[t2]
        .iter()
        .map(|&v| v as usize)
        .find(|&v| v != a && v != b)
        .unwrap_or(a);
    let up = dot(sub(mesh.vertices[far], mesh.vertices[a]), n1);
    let factor = if up > 0.0 { 1.0 } else { CONVEX_FACTOR };
    (-factor * theta / theta0).exp()
}

/// Refines per-input-face part labels (values in `0..centroids.len()`) on concave creases:
/// the graph cut of the module docs. Units: `lambda` dimensionless, `theta0` radians.
///
/// # Errors
/// [`crease_problem`]'s, and [`Error::LengthMismatch`] / [`Error::OutOfRange`] when
/// `face_labels` is not one label in `0..K` per input face.
pub fn crease_refine(
    mesh: &Mesh,
    face_labels: &[u32],
    channels: &[Vec<f64>],
    centroids: &[Vec<f64>],
    lambda: f64,
    theta0: f64,
) -> Result<Refined, Error> {
    if face_labels.len() != mesh.n_input_faces {
        return Err(Error::LengthMismatch {
            what: "face labels".into(),
            got: face_labels.len(),
            expected: mesh.n_input_faces,
        });
    }
    let (data, edges) = crease_problem(mesh, channels, centroids, lambda, theta0)?;
    let p = Potts {
        k: centroids.len(),
        data: &data,
        edges: &edges,
    };
    let band = (face_labels.len() > BAND_ABOVE_FACES).then_some(BAND);
    let (labels, energy_after, cycles) = p.minimise_within(face_labels, MAX_CYCLES, band)?;
    let energy_before = p.energy(face_labels); // checked by `minimise`
    let changed = labels
        .iter()
        .zip(face_labels)
        .filter(|(a, b)| a != b)
        .count();
    Ok(Refined {
        labels,
        energy_before,
        energy_after,
        changed,
        cycles,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A strip folded along the y axis into an L-shaped valley: the floor (x in [-m, 0],
    /// z = 0) and the wall (x = 0, z in [0, m]), 2 rows of unit quads, triangulated.
    fn valley(m: usize) -> Mesh {
        // grid over s in [-m, m] (columns) x y in [0, 2] (rows): s <= 0 on the floor at
        // x = s, z = 0; s > 0 on the wall at x = 0, z = s. Normals point up (+z) on the
        // floor and toward -x on the wall: the inside of the L, a valley.
        let cols = 2 * m + 1;
        let mut v = Vec::new();
        for r in 0..3 {
            for c in 0..cols {
                let s = c as f64 - m as f64;
                let p = if s <= 0.0 {
                    [s, r as f64, 0.0]
                } else {
                    [0.0, r as f64, s]
                };
                v.push(p);
            }
        }
        let mut t = Vec::new();
        for r in 0..2 {
            for c in 0..cols - 1 {
                let a = (r * cols + c) as u32;
                let b = a + 1;
                let d = a + cols as u32;
                let e = d + 1;
                t.push([a, b, e]);
                t.push([a, e, d]);
            }
        }
        Mesh::from_triangles(v, t).unwrap()
    }

    /// [`crease_problem`] as it was on one thread (the reference for the parallel one).
    fn reference_problem(
        mesh: &Mesh,
        channels: &[Vec<f64>],
        centroids: &[Vec<f64>],
        lambda: f64,
        theta0: f64,
    ) -> (Vec<f64>, Vec<Edge>) {
        let (d, k, nf) = (channels.len(), centroids.len(), mesh.n_input_faces);
        let areas = mesh_io::face_areas(mesh);
        let total: f64 = areas.iter().sum();
        let mut data = vec![0.0; nf * k];
        let mut mean = vec![0.0; d];
        let mut nearest = 0.0;
        for (t, tri) in mesh.triangles.iter().enumerate() {
            for (c, m) in mean.iter_mut().enumerate() {
                *m = tri.iter().map(|&v| channels[c][v as usize]).sum::<f64>() / 3.0;
            }
            let f = mesh.source_face[t] as usize;
            let w = areas[t] / total;
            let mut best = f64::INFINITY;
            for (l, c) in centroids.iter().enumerate() {
                let q = dist2(&mean, c);
                data[f * k + l] += w * q;
                best = best.min(q);
            }
            nearest += w * best;
        }
        for x in &mut data {
            *x /= nearest;
        }
        let normals = mesh_io::face_normals(mesh);
        let scale = lambda / total.sqrt();
        let mut edges = Vec::new();
        for ([a, b], t1, t2) in edge_triangle_pairs(mesh) {
            let (a, b, t1, t2) = (a as usize, b as usize, t1 as usize, t2 as usize);
            let (f1, f2) = (mesh.source_face[t1], mesh.source_face[t2]);
            if f1 == f2 {
                continue;
            }
            let len = norm(sub(mesh.vertices[a], mesh.vertices[b]));
            let w = scale * len * crease_cost(mesh, &normals, t1, t2, a, b, theta0);
            if w > 0.0 {
                edges.push((f1, f2, w));
            }
        }
        (data, edges)
    }

    #[test]
    fn the_problem_on_all_threads_is_the_one_thread_problem() {
        // 16k triangles (several parallel tasks), two channels, three centroids; once as
        // triangles, once as quads (two triangles per input face: the per-face sums)
        let mut m = valley(2000);
        let n = m.n_vertices();
        let ch: Vec<Vec<f64>> = (0..2)
            .map(|c| {
                (0..n)
                    .map(|v| ((v * 7 + c * 3) % 11) as f64 * 0.1 - 0.4)
                    .collect()
            })
            .collect();
        let cents = vec![vec![-0.3, 0.1], vec![0.2, 0.0], vec![0.5, -0.2]];
        for quads in [false, true] {
            if quads {
                m.source_face = (0..m.n_triangles() as u32).map(|t| t / 2).collect();
                m.n_input_faces = m.n_triangles() / 2;
            }
            let (d0, e0) = reference_problem(&m, &ch, &cents, 4.0, 0.12);
            let (d1, e1) = crease_problem(&m, &ch, &cents, 4.0, 0.12).unwrap();
            assert_eq!(d1.len(), d0.len());
            assert!(
                d1.iter().zip(&d0).all(|(a, b)| a.to_bits() == b.to_bits()),
                "quads {quads}: data"
            );
            assert_eq!(e1.len(), e0.len(), "quads {quads}: edge count");
            assert!(
                e1.iter()
                    .zip(&e0)
                    .all(|(a, b)| a.0 == b.0 && a.1 == b.1 && a.2.to_bits() == b.2.to_bits()),
                "quads {quads}: edges"
            );
        }
    }

    #[test]
    fn the_crease_is_concave_and_cheap() {
        let m = valley(3);
        let normals = mesh_io::face_normals(&m);
        assert!(
            normals[0][2] > 0.99,
            "floor normal points up: {:?}",
            normals[0]
        );
        // triangles 4, 5 (row 0, column 2) touch the crease from the floor; 6, 7 from the wall
        let crease = (0..m.n_triangles())
            .flat_map(|t1| (0..m.n_triangles()).map(move |t2| (t1, t2)))
            .filter(|&(t1, t2)| t1 != t2)
            .filter_map(|(t1, t2)| {
                let shared: Vec<u32> = m.triangles[t1]
                    .iter()
                    .copied()
                    .filter(|v| m.triangles[t2].contains(v))
                    .collect();
                (shared.len() == 2).then(|| {
                    crease_cost(
                        &m,
                        &normals,
                        t1,
                        t2,
                        shared[0] as usize,
                        shared[1] as usize,
                        0.3,
                    )
                })
            })
            .fold(f64::INFINITY, f64::min);
        // 90 degrees concave: exp(-(pi/2)/0.3)
        assert!((crease - (-(std::f64::consts::FRAC_PI_2) / 0.3).exp()).abs() < 1e-12);
    }

    #[test]
    fn snaps_a_misplaced_boundary_onto_the_crease() {
        let m = valley(3);
        let nt = m.n_triangles(); // 2 rows x 6 columns x 2 = 24
                                  // one channel: +1 on the wall, -1 on the floor but 0 on the floor's column next to
                                  // the crease (x in [-1, 0]), whose triangles are then equally far from both
                                  // centroids: the data term cannot place the boundary, only the crease can. The
                                  // initial labels put that column on the wall (a boundary on flat ground).
        let u: Vec<f64> = m
            .vertices
            .iter()
            .map(|p| {
                if p[2] > 0.0 {
                    1.0
                } else if p[0] < -1.5 {
                    -1.0
                } else {
                    0.0
                }
            })
            .collect();
        let centroids = vec![vec![-1.0], vec![1.0]];
        let on_wall = |t: usize| {
            m.triangles[t]
                .iter()
                .any(|&v| m.vertices[v as usize][2] > 0.0)
        };
        let truth: Vec<u32> = (0..nt).map(|t| on_wall(t) as u32).collect();
        let mut init = truth.clone();
        for (t, l) in init.iter_mut().enumerate() {
            let c = (t / 2) % 6;
            if c == 2 {
                *l = 1; // the floor column next to the crease starts on the wall
            }
        }
        let r = crease_refine(&m, &init, &[u], &centroids, 0.05, 0.3).unwrap();
        assert_eq!(r.labels, truth);
        assert!(r.energy_after < r.energy_before);
        assert_eq!(r.changed, 4);
    }

    #[test]
    fn lambda_zero_is_the_nearest_centroid() {
        let m = valley(2);
        let u: Vec<f64> = m.vertices.iter().map(|p| p[0] + p[2]).collect();
        let centroids = vec![vec![-1.5], vec![0.2], vec![1.5]];
        let init = vec![1; m.n_triangles()];
        let r = crease_refine(&m, &init, std::slice::from_ref(&u), &centroids, 0.0, 0.3).unwrap();
        for (t, tri) in m.triangles.iter().enumerate() {
            let mean = tri.iter().map(|&v| u[v as usize]).sum::<f64>() / 3.0;
            let d: Vec<f64> = centroids.iter().map(|c| (mean - c[0]).powi(2)).collect();
            let best = d.iter().cloned().fold(f64::INFINITY, f64::min);
            assert_eq!(d[r.labels[t] as usize], best, "triangle {t}");
        }
    }

    #[test]
    fn bad_parameters_are_errors() {
        let m = valley(1);
        let u = vec![0.0; m.n_vertices()];
        let c = vec![vec![0.0]];
        let l = vec![0; m.n_triangles()];
        for (lam, th) in [
            (-1.0, 0.3),
            (f64::NAN, 0.3),
            (0.1, 0.0),
            (0.1, f64::INFINITY),
        ] {
            assert!(matches!(
                crease_refine(&m, &l, std::slice::from_ref(&u), &c, lam, th),
                Err(Error::Parameter(_))
            ));
        }
        assert!(matches!(
            crease_refine(&m, &l[1..], std::slice::from_ref(&u), &c, 0.1, 0.3),
            Err(Error::LengthMismatch { .. })
        ));
        let mut nan = u.clone();
        nan[2] = f64::NAN;
        assert!(matches!(
            crease_refine(&m, &l, &[nan], &c, 0.1, 0.3),
            Err(Error::NonFinite { .. })
        ));
        assert!(matches!(
            crease_refine(&m, &[3; 4][..], &[u], &c, 0.1, 0.3).map(|_| ()),
            Err(Error::LengthMismatch { .. }) | Err(Error::OutOfRange { .. })
        ));
    }
}
