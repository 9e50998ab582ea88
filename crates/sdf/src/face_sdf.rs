//! Per-face shape diameter function (CGAL 5.5.1 `CGAL::sdf_values(mesh, map, cone, rays,
//! postprocess = false)`, plus filling and log normalisation).
//!
//! For face `f = (a, b, c)` with outward normal `n = (b - a) x (c - a) / |.|` and centroid
//! `p = (a + b + c) / 3`, the rays `p + t d_i` go in the directions `d_i` of
//! [`crate::cone::cone_directions`] around `-n`, up to `t = ` the bounding box diagonal of
//! the mesh (CGAL casts segments of that length). Each ray's closest hit on a face other
//! than `f` counts when it sees the hit face from its inside, `dot(d_i, n_hit) > 0` (CGAL's
//! "acute angle" test); otherwise the ray counts as missed (the ray is not continued).
//! `SDF(f)` is the [`crate::robust_mean::robust_mean`] of the counted lengths.
//! Zero-area faces cast no rays.

use crate::bvh::PACKET;
use crate::cone::{cone_directions_into, vogel_disk};
use crate::fill_missed::fill_missed;
use crate::robust_mean::robust_mean;
use crate::{normalize_log, Bvh, Error, SdfParams, Tracer};
use mesh_io::vec3::{add, cross, dot, norm, scale, sub};
use mesh_io::Mesh;
use rayon::prelude::*;

/// Per-face SDF. All vectors have one entry per triangle of the mesh, in mesh order.
#[derive(Clone, Debug, PartialEq)]
pub struct FaceSdf {
    /// SDF in mesh units (a length: the local diameter of the shape). Faces flagged in
    /// `missed` hold the value [`crate::fill_missed::fill_missed`] gives them (mean of
    /// neighbouring faces across edges, propagated; else the mean over counted faces;
    /// else 0). Never NaN.
    pub raw: Vec<f64>,
    /// [`normalize_log()`] of `raw` with [`SdfParams::alpha`], in `[0, 1]`.
    pub normalized: Vec<f64>,
    /// `true` for a face none of whose rays counted (open surface, zero-area face, or
    /// every closest hit seen from outside); CGAL writes `-1` for these.
    pub missed: Vec<bool>,
}

impl FaceSdf {
    /// Number of faces flagged in `missed`.
    pub fn n_missed(&self) -> usize {
        self.missed.iter().filter(|m| **m).count()
    }
}

/// Per-face SDF of `mesh` (module docs), parallel over faces (rayon).
///
/// Cost: `T * params.rays` ray casts plus an `O(T log T)` BVH build.
///
/// # Errors
/// [`Error::InvalidParam`] when `params` fails [`SdfParams::validate`];
/// [`Error::InvalidMesh`] when the mesh breaks its invariants; [`Error::EmptyMesh`] when
/// it has no triangle.
pub fn face_sdf(mesh: &Mesh, params: &SdfParams) -> Result<FaceSdf, Error> {
    params.validate()?;
    mesh.validate("sdf input")
        .map_err(|e| Error::InvalidMesh(e.to_string()))?;
    if mesh.triangles.is_empty() {
        return Err(Error::EmptyMesh("the mesh has no triangles".into()));
    }
    face_sdf_with(mesh, &Bvh::new(mesh), params)
}

/// [`face_sdf`] with a ray caster the caller already built over this `mesh` (so the
/// per-face and per-vertex SDF of one mesh share one build): a [`Bvh`], or with the
/// feature `embree` an [`crate::EmbreeScene`]. The mesh is assumed valid (checked by
/// every reader); `bvh` must have been built from it.
///
/// # Errors
/// [`Error::InvalidParam`] when `params` fails [`SdfParams::validate`];
/// [`Error::EmptyMesh`] when the mesh has no triangle.
pub fn face_sdf_with<T: Tracer>(
    mesh: &Mesh,
    bvh: &T,
    params: &SdfParams,
) -> Result<FaceSdf, Error> {
    params.validate()?;
    if mesh.triangles.is_empty() {
        return Err(Error::EmptyMesh("the mesh has no triangles".into()));
    }
    let caster = ConeCaster::new(mesh, bvh, params);
    // faces in BVH leaf order, in batches cast sample-major (see `cast_batch`)
    let order = bvh.face_order();
    let in_order: Vec<Option<f64>> = order
        .par_chunks(BATCH)
        .map_init(Scratch::default, |scratch, chunk| {
            let cones: Vec<Option<Cone>> =
                chunk.iter().map(|&f| face_cone(mesh, f as usize)).collect();
            caster.cast_batch(&cones, scratch, |i, t| t == chunk[i])
        })
        .collect::<Vec<Vec<Option<f64>>>>()
        .concat();
    let vals = scatter(mesh.triangles.len(), order, in_order);
    let (raw, missed) = fill(mesh, vals, mesh_io::topology::triangle_adjacency);
    let normalized = normalize_log(&raw, params.alpha);
    Ok(FaceSdf {
        raw,
        normalized,
        missed,
    })
}

/// Centroid and inward unit normal of face `f`; `None` for a zero-area face.
fn face_cone(mesh: &Mesh, f: usize) -> Option<Cone> {
    let [a, b, c] = mesh.triangles[f].map(|i| mesh.vertices[i as usize]);
    let n = cross(sub(b, a), sub(c, a));
    let l = norm(n);
    if !(l > 0.0 && l.is_finite()) {
        return None;
    }
    Some(Cone {
        origin: scale(add(add(a, b), c), 1.0 / 3.0),
        axis: scale(n, -1.0 / l),
    })
}

/// `out[order[k]] = vals[k]`, `None` for the indices `order` does not name.
pub(crate) fn scatter(n: usize, order: &[u32], vals: Vec<Option<f64>>) -> Vec<Option<f64>> {
    let mut out = vec![None; n];
    for (&i, v) in order.iter().zip(vals) {
        if let Some(slot) = out.get_mut(i as usize) {
            *slot = v;
        }
    }
    out
}

/// Splits per-element results into values and flags and fills the missed ones over the
/// adjacency `adj(mesh)` (CSR `(offsets, neighbors)`).
pub(crate) fn fill(
    mesh: &Mesh,
    vals: Vec<Option<f64>>,
    adj: impl Fn(&Mesh) -> (Vec<usize>, Vec<u32>),
) -> (Vec<f64>, Vec<bool>) {
    let missed: Vec<bool> = vals.iter().map(|v| v.is_none()).collect();
    let mut raw: Vec<f64> = vals.iter().map(|v| v.unwrap_or(0.0)).collect();
    if missed.iter().any(|m| *m) {
        let valid: Vec<bool> = missed.iter().map(|m| !m).collect();
        let (off, nb) = adj(mesh);
        fill_missed(&mut raw, &valid, &off, &nb);
    }
    (raw, missed)
}

/// Elements (faces or vertices) per batch of [`ConeCaster::cast_batch`].
pub(crate) const BATCH: usize = 64;

/// Apex and unit axis (pointing into the object) of one cone of rays.
#[derive(Clone, Copy)]
pub(crate) struct Cone {
    pub(crate) origin: [f64; 3],
    pub(crate) axis: [f64; 3],
}

/// Per-thread buffers of a [`ConeCaster`].
#[derive(Default)]
pub(crate) struct Scratch {
    dirs: Vec<[f64; 3]>,
    lens: Vec<f64>,
    counts: Vec<usize>,
}

/// Casts cones of rays and reduces each to one SDF value.
pub(crate) struct ConeCaster<'a, T: Tracer> {
    /// `(b - a) x (c - a)` of every mesh triangle, for the facing test of a hit: one
    /// read where the triangle's corners would be four anywhere in memory
    crosses: Vec<[f64; 3]>,
    bvh: &'a T,
    samples: Vec<[f64; 2]>,
    cone_rad: f64,
    tmax: f64,
    mads: f64,
}

impl<'a, T: Tracer> ConeCaster<'a, T> {
    pub(crate) fn new(mesh: &'a Mesh, bvh: &'a T, params: &SdfParams) -> Self {
        let tmax = bvh
            .bounds()
            .map(|(lo, hi)| norm(sub(hi, lo)))
            .unwrap_or(0.0);
        let crosses = (0..mesh.triangles.len())
            .into_par_iter()
            .map(|t| mesh_io::geometry::triangle_cross(mesh, t))
            .collect();
        ConeCaster {
            crosses,
            bvh,
            samples: vogel_disk(params.rays),
            cone_rad: params.cone_angle_deg.to_radians(),
            tmax,
            mads: params.outlier_mads,
        }
    }

    /// Robust mean length of the counted rays of each cone (`None` for a `None` cone or
    /// when no ray counts); for cone `i` the triangles with `skip(i, tri)` are
    /// transparent. Rays are cast sample-major (ray `j` of every cone, then ray `j + 1`),
    /// ray `j` of [`PACKET`] neighbouring cones as one packet
    /// ([`Tracer::intersect_packet_skip`]): neighbouring cones have similar axes, so
    /// their rays run nearly parallel through the same BVH nodes (the packets pay: the
    /// sdf stage summed over a quarter of the benchmark 12.3 / 13.6 -> 10.1 / 10.6 s).
    /// Each cone's lengths are kept in sample order, so the result depends neither on
    /// the order nor on the packets.
    pub(crate) fn cast_batch(
        &self,
        cones: &[Option<Cone>],
        s: &mut Scratch,
        skip: impl Fn(usize, u32) -> bool,
    ) -> Vec<Option<f64>> {
        let r = self.samples.len();
        let m = cones.len();
        s.dirs.clear();
        s.dirs.resize(m * r, [0.0; 3]);
        s.lens.clear();
        s.lens.resize(m * r, 0.0);
        s.counts.clear();
        s.counts.resize(m, 0);
        let mut one = Vec::with_capacity(r);
        for (i, c) in cones.iter().enumerate() {
            if let Some(c) = c {
                cone_directions_into(c.axis, self.cone_rad, &self.samples, &mut one);
                s.dirs[i * r..(i + 1) * r].copy_from_slice(&one);
            }
        }
        // sample j of the cones, in packets of neighbouring cones (coherent rays)
        let live: Vec<usize> = (0..m).filter(|&i| cones[i].is_some()).collect();
        let (mut origins, mut dirs) = ([[0.0; 3]; PACKET], [[0.0; 3]; PACKET]);
        let mut hits = [None; PACKET];
        for j in 0..r {
            for group in live.chunks(PACKET) {
                let k = group.len();
                for (l, &i) in group.iter().enumerate() {
                    origins[l] = cones[i].map_or([0.0; 3], |c| c.origin);
                    dirs[l] = s.dirs[i * r + j];
                }
                self.bvh.intersect_packet_skip(
                    &origins[..k],
                    &dirs[..k],
                    self.tmax,
                    |l, t| skip(group[l], t),
                    &mut hits[..k],
                );
                for (l, &i) in group.iter().enumerate() {
                    if let Some(h) = hits[l] {
                        let d = dirs[l];
                        let hn = self.crosses[h.tri as usize];
                        if dot(d, hn) > 0.0 {
                            s.lens[i * r + s.counts[i]] = h.t;
                            s.counts[i] += 1;
                        }
                    }
                }
            }
        }
        (0..m)
            .map(|i| {
                if cones[i].is_some() {
                    robust_mean(&mut s.lens[i * r..i * r + s.counts[i]], self.mads)
                } else {
                    None
                }
            })
            .collect()
    }
}
