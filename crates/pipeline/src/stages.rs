//! The stage graph, one function per stage. This module is the only code that knows
//! which stage feeds which:
//!
//! ```text
//! mesh ─► curvature ─► affinity ─► spectra ─┐
//! mesh ─► sdf ──────────────────────────────┴─► solve ─► cluster ─► labels ─► evaluate
//! ```
//! Each function takes its upstream artifacts and the parameters that matter to it, builds
//! the [`StageKey`] from exactly those, and asks the [`Cache`] for the artifact. The stage
//! crates themselves are pure functions and know nothing of artifacts or caches.

use crate::cache::{Cache, StageKey};
use crate::params::{Cleanup, Feature, Method, Params, RayBackend};
use artifact::{Artifact, Domain, Eigen, Field, Labels, Payload, Sparse};
use mesh_io::{Mesh, VertexGraph};
use serde_json::json;

/// A loaded input mesh and the digest of its file's bytes (touching the file without
/// changing its bytes changes nothing downstream).
pub struct MeshInput {
    /// Display name (file stem).
    pub name: String,
    /// The mesh.
    pub mesh: Mesh,
    /// blake3 of the file bytes.
    pub digest: String,
}

/// Loads a mesh file.
///
/// # Errors
/// The reader's one-line error.
pub fn load_mesh(path: &std::path::Path) -> Result<MeshInput, String> {
    let (mesh, bytes) = mesh_io::read_with_bytes(path).map_err(|e| e.to_string())?;
    let name = path
        .file_stem()
        .and_then(|s| s.to_str())
        .unwrap_or("mesh")
        .to_string();
    Ok(MeshInput {
        name,
        mesh,
        digest: artifact::digest_bytes(&bytes),
    })
}

fn field<'a>(a: &'a Artifact, stage: &str) -> Result<&'a Field, String> {
    match &a.payload {
        Payload::Field(f) => Ok(f),
        p => Err(format!(
            "{stage}: expected a field artifact, found {}",
            p.kind()
        )),
    }
}

/// Stage `curvature`: per-vertex signed mean curvature H (1 / mesh units).
pub fn curvature(cache: &Cache, m: &MeshInput) -> Result<Artifact, String> {
    let key = StageKey {
        stage: "curvature",
        version: 1,
        params: json!({}),
        inputs: vec![m.digest.clone()],
    };
    cache.get_or_compute(key, || {
        let h = curvature::mean_curvature(&m.mesh);
        Ok((
            Payload::Field(Field::from_channels(Domain::Vertex, vec!["H".into()], &[h])),
            json!({}),
        ))
    })
}

/// Stage `affinity`: the symmetrised affinity Laplacian (2.1)-(2.2).
pub fn affinity(
    cache: &Cache,
    m: &MeshInput,
    h: &Artifact,
    sigma: f64,
) -> Result<Artifact, String> {
    let key = StageKey {
        stage: "affinity",
        version: 3,
        params: json!({ "sigma": sigma }),
        inputs: vec![m.digest.clone(), h.header.digest.clone()],
    };
    cache.get_or_compute(key, || {
        let hf = field(h, "affinity")?;
        let l = affinity_spectra::affinity_matrix(&m.mesh, hf.channel(0), sigma)
            .map_err(|e| format!("{}: affinity: {e}", m.name))?;
        Ok((
            Payload::Sparse(Sparse {
                n: l.n,
                offsets: l.offsets,
                cols: l.cols,
                vals: l.vals,
            }),
            json!({}),
        ))
    })
}

/// Stage `spectra`: the `k` smallest non-trivial eigenpairs, vectors scaled to [-1, 1].
pub fn spectra(cache: &Cache, name: &str, l: &Artifact, k: usize) -> Result<Artifact, String> {
    let key = StageKey {
        stage: "spectra",
        version: 1,
        params: json!({ "k": k }),
        inputs: vec![l.header.digest.clone()],
    };
    cache.get_or_compute(key, || {
        let Payload::Sparse(s) = &l.payload else {
            return Err(format!("{name}: spectra needs a sparse matrix artifact"));
        };
        let m =
            affinity_spectra::SymCsr::new(s.n, s.offsets.clone(), s.cols.clone(), s.vals.clone())
                .map_err(|e| format!("{name}: {e}"))?;
        let e = affinity_spectra::smallest_eigenpairs(&m, k)
            .map_err(|e| format!("{name}: eigenpairs: {e}"))?;
        Ok((
            Payload::Eigen(Eigen {
                values: e.values,
                vectors: e.vectors,
            }),
            json!({ "warnings": e.warnings }),
        ))
    })
}

/// Stage `sdf`: shape diameter function, four fields: per-vertex raw (mesh units) and
/// normalised, per-face raw and normalised; the metadata counts missed rays.
///
/// `backend` picks the ray caster; [`RayBackend::Embree`] fails with
/// [`crate::params::EMBREE_MISSING`] in a build without the `embree` feature.
pub fn sdf(
    cache: &Cache,
    m: &MeshInput,
    rays: usize,
    cone: f64,
    backend: RayBackend,
) -> Result<Artifact, String> {
    if !backend.available() {
        return Err(crate::params::EMBREE_MISSING.into());
    }
    let key = StageKey {
        stage: "sdf",
        version: 2,
        params: json!({ "rays": rays, "cone": cone, "backend": backend }),
        inputs: vec![m.digest.clone()],
    };
    cache.get_or_compute(key, || {
        let p = sdf::SdfParams {
            rays,
            cone_angle_deg: cone,
            ..Default::default()
        };
        // one ray caster for both the per-vertex and the per-face rays
        let (v, f) = match backend {
            RayBackend::Bvh => sdf_fields(&m.mesh, &sdf::Bvh::new(&m.mesh), &p),
            #[cfg(feature = "embree")]
            RayBackend::Embree => {
                sdf::EmbreeScene::new(&m.mesh).and_then(|s| sdf_fields(&m.mesh, &s, &p))
            }
            #[cfg(not(feature = "embree"))]
            RayBackend::Embree => unreachable!("checked by RayBackend::available"),
        }
        .map_err(|e| format!("{}: sdf: {e}", m.name))?;
        let vm = v.missed.iter().filter(|x| **x).count();
        let fm = f.missed.iter().filter(|x| **x).count();
        Ok((
            Payload::Fields(vec![
                Field::from_channels(Domain::Vertex, vec!["sdf_raw".into()], &[v.raw]),
                Field::from_channels(Domain::Vertex, vec!["sdf".into()], &[v.normalized]),
                Field::from_channels(Domain::Face, vec!["sdf_raw".into()], &[f.raw]),
                Field::from_channels(Domain::Face, vec!["sdf".into()], &[f.normalized]),
            ]),
            json!({ "missed_vertices": vm, "missed_faces": fm }),
        ))
    })
}

/// Per-vertex and per-face SDF of `mesh` through one ray caster.
fn sdf_fields<T: sdf::Tracer>(
    mesh: &mesh_io::Mesh,
    tracer: &T,
    p: &sdf::SdfParams,
) -> Result<(sdf::VertexSdf, sdf::FaceSdf), sdf::Error> {
    Ok((
        sdf::vertex_sdf_with(mesh, tracer, p)?,
        sdf::face_sdf_with(mesh, tracer, p)?,
    ))
}

/// The non-fatal warnings a stage stored in its artifact's metadata (`meta.warnings`).
pub fn meta_warnings(a: &Artifact) -> Vec<String> {
    a.header
        .meta
        .get("warnings")
        .and_then(|w| w.as_array())
        .into_iter()
        .flatten()
        .filter_map(|w| w.as_str().map(str::to_string))
        .collect()
}

/// The shape function f (per-vertex channels) from a feature artifact.
pub fn feature_channels(feature: &Artifact, p: &Params) -> Result<Vec<Vec<f64>>, String> {
    match (&feature.payload, p.feature) {
        (Payload::Eigen(e), Feature::Spectral) => {
            Ok(e.vectors.iter().take(p.d()).cloned().collect())
        }
        (Payload::Fields(f), Feature::Sdf) if f.len() >= 2 => Ok(vec![f[1].channel(0).to_vec()]),
        (pl, _) => Err(format!(
            "solve: feature artifact of kind {} does not match --feature",
            pl.kind()
        )),
    }
}

/// Adaptive beta factor exp(-(|H| / H90)^2): 1 on flat regions, -> 0 at high-curvature
/// vertices (H90 = 90th percentile of |H|).
pub fn beta_factor(h: &[f64]) -> Vec<f64> {
    let mut a: Vec<f64> = h
        .iter()
        .map(|x| x.abs())
        .filter(|x| x.is_finite())
        .collect();
    if a.is_empty() {
        return vec![1.0; h.len()];
    }
    a.sort_by(f64::total_cmp);
    let h90 = a[(a.len() * 9 / 10).min(a.len() - 1)].max(1e-300);
    h.iter().map(|x| (-(x.abs() / h90).powi(2)).exp()).collect()
}

/// Stage `solve`: u* (step 1), one channel per channel of f.
pub fn solve(
    cache: &Cache,
    m: &MeshInput,
    graph: &VertexGraph,
    feature: &Artifact,
    h: Option<&Artifact>,
    p: &Params,
) -> Result<Artifact, String> {
    let mut inputs = vec![m.digest.clone(), feature.header.digest.clone()];
    if p.beta > 0.0 {
        inputs.push(
            h.map(|a| a.header.digest.clone())
                .ok_or("solve: beta > 0 needs the curvature")?,
        );
    }
    let sp = p.solve_params();
    let params = json!({ "feature": p.feature, "d": if p.feature == Feature::Spectral { p.d() } else { 1 }, "solve": sp });
    let key = StageKey {
        stage: "solve",
        version: 1,
        params,
        inputs,
    };
    cache.get_or_compute(key, || {
        let f = feature_channels(feature, p)?;
        let bf = match (p.beta > 0.0, h) {
            (true, Some(h)) => Some(beta_factor(field(h, "solve")?.channel(0))),
            _ => None,
        };
        let s = smcmr_solve::solve(graph, &f, &sp, bf.as_deref()).map_err(|e| format!("{}: solve: {e}", m.name))?;
        let names = (0..s.u.len()).map(|c| format!("u{c}")).collect();
        let log: Vec<_> = s.log.iter().map(|l| json!({ "iterations": l.iterations, "energy": l.energy, "rel_change": l.rel_change, "residual": l.residual, "eps": l.eps })).collect();
        Ok((Payload::Field(Field::from_channels(Domain::Vertex, names, &s.u)), json!({ "log": log })))
    })
}

/// Stage `cluster`: per-vertex labels from u* (step 2); centroids in the metadata.
pub fn cluster(
    cache: &Cache,
    name: &str,
    u: &Artifact,
    k: usize,
    p: &Params,
) -> Result<Artifact, String> {
    let method = p.method();
    let params = json!({ "k": k, "method": method, "restarts": p.restarts, "seed": p.seed, "seeds": p.seeds });
    let key = StageKey {
        stage: "cluster",
        version: 1,
        params,
        inputs: vec![u.header.digest.clone()],
    };
    cache.get_or_compute(key, || {
        let ch = field(u, "cluster")?.channels();
        let c = match method {
            Method::Kmeans => cluster::kmeans(&ch, k, p.restarts, p.seed),
            Method::Dp => {
                if ch.len() != 1 {
                    return Err(format!(
                        "{name}: --method dp needs one channel, u* has {}",
                        ch.len()
                    ));
                }
                cluster::optimal_1d(&ch[0], k)
            }
            Method::Seeded => cluster::seeded(&ch, &p.seeds),
        }
        .map_err(|e| format!("{name}: cluster: {e}"))?;
        Ok((
            Payload::Labels(Labels {
                domain: Domain::Vertex,
                labels: c.labels,
            }),
            json!({ "centroids": c.centroids, "inertia": c.inertia }),
        ))
    })
}

/// Stage `labels`: vertex labels -> per-input-face labels (majority of the triangle's
/// vertices, ties by the nearest centroid), then the clean-up.
pub fn labels(
    cache: &Cache,
    m: &MeshInput,
    u: &Artifact,
    cl: &Artifact,
    k: usize,
    p: &Params,
) -> Result<Artifact, String> {
    let params = json!({ "cleanup": p.cleanup(), "min_area": p.min_area, "k": k });
    let key = StageKey {
        stage: "labels",
        version: 2,
        params,
        inputs: vec![
            m.digest.clone(),
            u.header.digest.clone(),
            cl.header.digest.clone(),
        ],
    };
    cache.get_or_compute(key, || {
        let ch = field(u, "labels")?.channels();
        let Payload::Labels(vl) = &cl.payload else {
            return Err("labels: expected a labels artifact".into());
        };
        let centroids: Vec<Vec<f64>> = serde_json::from_value(cl.header.meta["centroids"].clone())
            .map_err(|e| format!("labels: centroids: {e}"))?;
        // per input face (polygons of the file), then the clean-up on those
        let faces = cluster::face_labels(&m.mesh, &vl.labels, &ch, &centroids)
            .map_err(|e| format!("{}: {e}", m.name))?;
        let faces = match p.cleanup() {
            Cleanup::None => faces,
            Cleanup::Area => cluster::cleanup(&m.mesh, &faces, p.min_area, None)
                .map_err(|e| format!("{}: {e}", m.name))?,
            Cleanup::K => cluster::cleanup(&m.mesh, &faces, p.min_area, Some(k))
                .map_err(|e| format!("{}: {e}", m.name))?,
        };
        let segments = evaluate::segment_count(&faces);
        Ok((
            Payload::Labels(Labels {
                domain: Domain::Face,
                labels: faces,
            }),
            json!({ "segments": segments }),
        ))
    })
}
