//! One mesh through the whole graph, with per-stage timings, and the per-mesh outputs.

use crate::cache::Cache;
use crate::error::{Error, Result};
use crate::meta::{SolveMeta, StageMeta};
use crate::params::{Params, DEFAULT_K};
pub use crate::stages::Timing;
use crate::stages::{self, MeshInput, OnStage, Run, Stage};
use artifact::{Artifact, Payload};
use std::path::Path;

/// Everything one segmentation produced.
pub struct Segmentation {
    /// Input.
    pub input: MeshInput,
    /// K used.
    pub k: usize,
    /// The parameters in force, every mode-dependent default filled in and K set.
    pub params: Params,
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
    /// Non-fatal warnings (eigen solver, missed rays, a part count other than K).
    pub warnings: Vec<String>,
}

impl Segmentation {
    /// The solver's per-channel logs.
    pub fn solver_log(&self) -> Vec<smcmr_solve::ChannelLog> {
        SolveMeta::of(&self.u).map(|m| m.log).unwrap_or_default()
    }
}

/// Runs every stage for one mesh. K is [`Params::k_for`]`(k, fallback)`: `k` overrides
/// `params.k` (e.g. the benchmark's k_mode); `fallback` is used when neither is set
/// ([`DEFAULT_K`] when `None`). `on_stage` sees each stage as it finishes.
///
/// # Errors
/// One line naming the mesh and the failing stage, or the bad parameter.
pub fn segment(
    input: MeshInput,
    params: &Params,
    k: Option<usize>,
    fallback: Option<usize>,
    cache: &Cache,
    on_stage: Option<OnStage>,
) -> Result<Segmentation> {
    params.validate()?;
    let k = params.k_for(k, fallback.unwrap_or(DEFAULT_K))?;
    let (done, timings, warnings) = {
        let mut run = Run::new(cache, &input, params, k);
        if let Some(f) = on_stage {
            run = run.observe(f);
        }
        run.get(Stage::Labels)?;
        let warnings = stages::warnings(&run);
        let take = |s: Stage| run.artifact(s).cloned();
        let done = (
            take(Stage::of_feature(params.feature)),
            take(Stage::Curvature),
            take(Stage::Solve),
            take(Stage::Cluster),
            take(Stage::Labels),
        );
        (done, run.timings().to_vec(), warnings)
    };
    let internal =
        |what: &str| Error::stage(&input.source, "segment", format!("internal: no {what}"));
    let (Some(feature), h, Some(u), Some(cl), Some(lab)) = done else {
        return Err(internal("artifacts"));
    };
    let f = stages::feature_channels(&feature, params)?;
    let (Payload::Labels(vl), Payload::Labels(fl)) = (cl.payload, lab.payload) else {
        return Err(internal("labels"));
    };
    Ok(Segmentation {
        k,
        params: params.effective(Some(k)),
        f,
        h,
        vertex_labels: vl.labels,
        face_labels: fl.labels,
        u,
        timings,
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
    out: Outputs,
    extra: serde_json::Value,
) -> Result<()> {
    std::fs::create_dir_all(dir).map_err(|e| Error::file(dir, e))?;
    let name = &s.input.name;
    let mesh = &s.input.mesh;
    let w = |file: String, bytes: &[u8]| -> Result<()> {
        Ok(mesh_io::write_atomic(&dir.join(&file), bytes)?)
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
        let ply = mesh_io::ply::to_bytes(mesh, Some(&vrgb), Some(&face_rgb))?;
        w(format!("{name}.ply"), &ply)?;
        let u = match &s.u.payload {
            Payload::Field(f) => f.clone(),
            _ => {
                return Err(Error::stage(
                    &s.input.source,
                    "outputs",
                    "internal: u payload",
                ))
            }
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
        let png = preview::encode_png(&img, 2 * size, 2 * size)
            .map_err(|e| Error::stage(&s.input.source, "outputs", e))?;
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
            "params": s.params,
            "timings": s.timings,
            "solver_log": s.solver_log(),
            "warnings": s.warnings,
            "tool_version": env!("CARGO_PKG_VERSION"),
            "extra": extra,
        });
        let text = serde_json::to_string_pretty(&rec)
            .map_err(|e| Error::stage(&s.input.source, "outputs", e))?;
        w(format!("{name}.json"), text.as_bytes())?;
    }
    Ok(())
}
