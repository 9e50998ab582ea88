//! One mesh through the whole graph, with per-stage timings, and the per-mesh outputs.

use crate::cache::Cache;
use crate::params::{Feature, Params, DEFAULT_K};
use crate::stages::{self, MeshInput};
use artifact::{Artifact, Payload};
use mesh_io::VertexGraph;
use serde::Serialize;
use std::path::Path;
use std::time::Instant;

/// Wall time of one stage and whether the cache answered it.
#[derive(Clone, Debug, Serialize, serde::Deserialize)]
pub struct Timing {
    /// Stage name.
    pub stage: String,
    /// Wall seconds (including cache look-up).
    pub seconds: f64,
}

/// Everything one segmentation produced.
pub struct Segmentation {
    /// Input.
    pub input: MeshInput,
    /// K used.
    pub k: usize,
    /// The shape function f (per-vertex channels).
    pub f: Vec<Vec<f64>>,
    /// u* (per-vertex channels).
    pub u: Artifact,
    /// Curvature, when it was computed.
    pub h: Option<Artifact>,
    /// Per-vertex cluster labels.
    pub vertex_labels: Vec<u32>,
    /// Per-input-face labels (the benchmark's `.seg`).
    pub face_labels: Vec<u32>,
    /// Per-stage timings.
    pub timings: Vec<Timing>,
    /// Non-fatal warnings (eigen solver, missed rays).
    pub warnings: Vec<String>,
}

fn timed<T>(
    timings: &mut Vec<Timing>,
    stage: &str,
    f: impl FnOnce() -> Result<T, String>,
) -> Result<T, String> {
    let t = Instant::now();
    let r = f()?;
    timings.push(Timing {
        stage: stage.to_string(),
        seconds: t.elapsed().as_secs_f64(),
    });
    Ok(r)
}

/// Runs every stage for one mesh. `k` overrides `params.k` (e.g. the benchmark's k_mode).
///
/// # Errors
/// One line naming the mesh and the failing stage.
pub fn segment(
    input: MeshInput,
    params: &Params,
    k: Option<usize>,
    cache: &Cache,
) -> Result<Segmentation, String> {
    params.validate()?;
    let k = k.or(params.k).unwrap_or(DEFAULT_K);
    let mut t = Vec::new();
    let mut warnings = Vec::new();
    let graph = timed(&mut t, "graph", || Ok(VertexGraph::new(&input.mesh)))?;
    let need_h = params.feature == Feature::Spectral || params.beta > 0.0;
    let h = if need_h {
        Some(timed(&mut t, "curvature", || {
            stages::curvature(cache, &input)
        })?)
    } else {
        None
    };
    let feature = match params.feature {
        Feature::Spectral => {
            let hh = h.as_ref().ok_or("internal: curvature missing")?;
            let l = timed(&mut t, "affinity", || {
                stages::affinity(cache, &input, hh, params.affinity_sigma)
            })?;
            timed(&mut t, "spectra", || {
                stages::spectra(cache, &input.name, &l, params.eigs)
            })?
        }
        Feature::Sdf => timed(&mut t, "sdf", || {
            stages::sdf(cache, &input, params.rays, params.cone, params.ray_backend)
        })?,
    };
    for w in stages::meta_warnings(&feature) {
        warnings.push(format!("{}: {w}", input.name));
    }

    if let Some(n) = feature
        .header
        .meta
        .get("missed_faces")
        .and_then(|v| v.as_u64())
        .filter(|n| *n > 0)
    {
        warnings.push(format!(
            "{}: {n} faces had no SDF ray hit (values filled from neighbours)",
            input.name
        ));
    }
    let f = stages::feature_channels(&feature, params)?;
    if let Payload::Eigen(e) = &feature.payload {
        if e.vectors.len() < params.d() {
            warnings.push(format!(
                "{}: only {} non-trivial eigenvectors available, d = {} requested",
                input.name,
                e.vectors.len(),
                params.d()
            ));
        }
    }
    let u = timed(&mut t, "solve", || {
        stages::solve(cache, &input, &graph, &feature, h.as_ref(), params)
    })?;
    let cl = timed(&mut t, "cluster", || {
        stages::cluster(cache, &input.name, &u, k, params)
    })?;
    let lab = timed(&mut t, "labels", || {
        stages::labels(cache, &input, &u, &cl, k, params)
    })?;
    let Payload::Labels(vl) = &cl.payload else {
        return Err("internal: cluster payload".into());
    };
    let Payload::Labels(fl) = &lab.payload else {
        return Err("internal: labels payload".into());
    };
    Ok(Segmentation {
        k,
        f,
        h,
        vertex_labels: vl.labels.clone(),
        face_labels: fl.labels.clone(),
        u,
        timings: t,
        warnings,
        input,
    })
}

/// Which per-mesh files to write.
#[derive(Clone, Copy, Debug)]
pub struct Outputs {
    /// `NAME.seg` (always useful; cheap).
    pub seg: bool,
    /// `NAME.vlabels` per-vertex labels, coloured `NAME.ply`, `NAME.vtk`.
    pub meshes: bool,
    /// `NAME.png` preview.
    pub png: bool,
    /// `NAME.json` record.
    pub json: bool,
}

impl Default for Outputs {
    fn default() -> Self {
        Outputs {
            seg: true,
            meshes: true,
            png: true,
            json: true,
        }
    }
}

/// Writes the outputs of one segmentation into `dir` (created if missing). Every file is
/// written atomically.
///
/// # Errors
/// One line naming the file that could not be written.
pub fn write_outputs(
    dir: &Path,
    s: &Segmentation,
    params: &Params,
    out: Outputs,
    extra: serde_json::Value,
) -> Result<(), String> {
    std::fs::create_dir_all(dir).map_err(|e| format!("{}: {e}", dir.display()))?;
    let name = &s.input.name;
    let mesh = &s.input.mesh;
    let w = |file: String, bytes: &[u8]| {
        mesh_io::write_atomic(&dir.join(&file), bytes).map_err(|e| e.to_string())
    };
    if out.seg {
        w(
            format!("{name}.seg"),
            mesh_io::seg::to_string(&s.face_labels).as_bytes(),
        )?;
    }
    // per-triangle labels from the per-input-face ones
    let tri_labels: Vec<u32> = mesh
        .source_face
        .iter()
        .map(|&f| s.face_labels[f as usize])
        .collect();
    let nparts = tri_labels
        .iter()
        .copied()
        .max()
        .map_or(0, |m| m as usize + 1);
    let pal = preview::palette(nparts.max(1));
    let face_rgb: Vec<[u8; 3]> = tri_labels.iter().map(|&l| pal[l as usize]).collect();
    if out.meshes {
        w(
            format!("{name}.vlabels"),
            mesh_io::seg::to_string(&s.vertex_labels).as_bytes(),
        )?;
        let vpal = preview::palette(
            s.vertex_labels
                .iter()
                .copied()
                .max()
                .map_or(1, |m| m as usize + 1),
        );
        let vrgb: Vec<[u8; 3]> = s.vertex_labels.iter().map(|&l| vpal[l as usize]).collect();
        let ply = mesh_io::ply::to_bytes(mesh, Some(&vrgb), Some(&face_rgb))
            .map_err(|e| e.to_string())?;
        w(format!("{name}.ply"), &ply)?;
        let u = match &s.u.payload {
            Payload::Field(f) => f.clone(),
            _ => return Err("internal: u payload".into()),
        };
        let n = mesh.n_vertices();
        let inter = |ch: &[Vec<f64>]| -> Vec<f64> {
            (0..n).flat_map(|i| ch.iter().map(move |c| c[i])).collect()
        };
        let fv = inter(&s.f);
        let uv = inter(&u.channels());
        let vl: Vec<f64> = s.vertex_labels.iter().map(|&l| l as f64).collect();
        let hv: Vec<f64> = match s.h.as_ref().map(|a| &a.payload) {
            Some(Payload::Field(h)) => h.channel(0).to_vec(),
            _ => Vec::new(),
        };
        let tl: Vec<f64> = tri_labels.iter().map(|&l| l as f64).collect();
        let mut pd = vec![
            mesh_io::vtk::VtkArray {
                name: "f",
                components: s.f.len(),
                values: &fv,
            },
            mesh_io::vtk::VtkArray {
                name: "u_star",
                components: u.d(),
                values: &uv,
            },
            mesh_io::vtk::VtkArray {
                name: "vertex_label",
                components: 1,
                values: &vl,
            },
        ];
        if !hv.is_empty() {
            pd.push(mesh_io::vtk::VtkArray {
                name: "H",
                components: 1,
                values: &hv,
            });
        }
        let vtk = mesh_io::vtk::to_string(
            mesh,
            &pd,
            &[mesh_io::vtk::VtkArray {
                name: "label",
                components: 1,
                values: &tl,
            }],
        );
        w(format!("{name}.vtk"), vtk.as_bytes())?;
    }
    if out.png {
        let size = 320;
        let img = preview::render(mesh, &face_rgb, size);
        let png = preview::encode_png(&img, 2 * size, 2 * size)?;
        w(format!("{name}.png"), &png)?;
    }
    if out.json {
        let rec = serde_json::json!({
            "mesh": name,
            "input_digest": s.input.digest,
            "vertices": mesh.n_vertices(),
            "faces": mesh.n_input_faces,
            "k": s.k,
            "segments": evaluate::segment_count(&s.face_labels),
            "params": params,
            "timings": s.timings,
            "solver_log": s.u.header.meta.get("log"),
            "warnings": s.warnings,
            "tool_version": env!("CARGO_PKG_VERSION"),
            "extra": extra,
        });
        let text = serde_json::to_string_pretty(&rec).map_err(|e| e.to_string())?;
        w(format!("{name}.json"), text.as_bytes())?;
    }
    Ok(())
}
