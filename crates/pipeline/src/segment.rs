//! One mesh through the whole graph, with per-stage timings, and the per-mesh outputs.

use crate::cache::Cache;
use crate::error::{Error, Result};
use crate::meta::{SolveMeta, StageMeta};
use crate::params::KChoice;
use crate::params::{Params, DEFAULT_K};
pub use crate::stages::Timing;
use crate::stages::{self, KAuto, MeshInput, OnStage, Run, Stage};
use artifact::{Artifact, Payload};
use std::path::Path;

/// Everything one segmentation produced.
pub struct Segmentation {
    /// Input.
    pub input: MeshInput,
    /// K used (with `k = "auto"`, the chosen one).
    pub k: usize,
    /// How K was chosen, with `k = "auto"`.
    pub k_auto: Option<KAuto>,
    /// The parameters in force, every mode-dependent default filled in and K set.
    pub params: Params,
    /// The shape function f (per-vertex channels).
    pub f: Vec<Vec<f64>>,
    /// u* (per-vertex channels).
    pub u: Artifact,
    /// Curvature, when it was computed.
    pub h: Option<Artifact>,
    /// The per-vertex SDF (mesh units), when it was computed.
    pub sdf: Option<Vec<f64>>,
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
/// ([`DEFAULT_K`] when `None`); with `params.k = "auto"` and no `k`, step 2 chooses K
/// ([`Segmentation::k_auto`]). `on_stage` sees each stage as it finishes.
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
    // an override (k_mode, a swept K) replaces `auto`
    let p = match k {
        Some(k) if params.k == Some(KChoice::Auto) => Params {
            k: Some(KChoice::Fixed(k)),
            ..params.clone()
        },
        _ => params.clone(),
    };
    let k = p.k_for(k, fallback.unwrap_or(DEFAULT_K))?;
    let mut run = Run::new(cache, &input, &p, k);
    if let Some(f) = on_stage {
        run = run.observe(f);
    }
    run.get(Stage::Labels)?;
    let s = collect(&run, &p, input.clone())?;
    Ok(s)
}

/// Every K of `ks` for one mesh: step 1 once, then step 2 per K (`--k-range`). Each
/// result is bit for bit the one [`segment`] gives with that K, and its name is
/// `NAME.kK` (so its files are `NAME.k3.seg`, `NAME.k3.ply`, ...).
///
/// # Errors
/// As [`segment`]; [`crate::Error::Param`] for an empty range or seeded clustering, which
/// takes K from its seeds.
pub fn segment_ks(
    input: MeshInput,
    params: &Params,
    ks: &[usize],
    cache: &Cache,
    on_stage: Option<OnStage>,
) -> Result<Vec<Segmentation>> {
    params.validate()?;
    if params.method() == crate::params::Method::Seeded {
        return Err(Error::Param(
            "--k-range: --method seeded takes K from its seeds".into(),
        ));
    }
    let Some(&k0) = ks.first() else {
        return Err(Error::Param("--k-range: no K to run".into()));
    };
    let p = Params {
        k: Some(KChoice::Fixed(k0)),
        ..params.clone()
    };
    let mut first = Run::new(cache, &input, &p, k0);
    if let Some(f) = on_stage {
        first = first.observe(f);
    }
    first.get(Stage::Solve)?;
    let mut out = Vec::new();
    for &k in ks {
        let pk = Params {
            k: Some(KChoice::Fixed(k)),
            ..params.clone()
        };
        let mut run = first.with_k(k);
        run.get(Stage::Labels)?;
        let mut s = collect(&run, &pk, input.clone())?;
        s.input.name = format!("{}.k{k}", input.name);
        out.push(s);
    }
    Ok(out)
}

/// The segmentation a finished run (through `labels`) holds.
fn collect(run: &Run, p: &Params, input: MeshInput) -> Result<Segmentation> {
    let warnings = stages::warnings(run);
    let f = stages::shape_function(run, p)?;
    let sdf = match run.artifact(Stage::Sdf) {
        Some(a) => Some(
            stages::sdf_field(a, artifact::Domain::Vertex, stages::SdfValue::Raw)?
                .channel(0)
                .to_vec(),
        ),
        None => None,
    };
    let internal =
        |what: &str| Error::stage(&input.source, "segment", format!("internal: no {what}"));
    let take = |s: Stage| run.artifact(s).cloned();
    let (h, Some(u), Some(cl), Some(lab)) = (
        take(Stage::Curvature),
        take(Stage::Solve),
        take(Stage::Cluster),
        take(Stage::Labels),
    ) else {
        return Err(internal("artifacts"));
    };
    let (Payload::Labels(vl), Payload::Labels(fl)) = (cl.payload, lab.payload) else {
        return Err(internal("labels"));
    };
    let k = run.k();
    let k_auto = run.k_auto().cloned();
    Ok(Segmentation {
        k,
        // `auto` stays `auto` in the record; the chosen K is beside it
        params: p.effective(if k_auto.is_some() { None } else { Some(k) }),
        k_auto,
        f,
        h,
        sdf,
        vertex_labels: vl.labels,
        face_labels: fl.labels,
        u,
        timings: run.timings().to_vec(),
        warnings,
        input,
    })
}

/// Which per-mesh files to write.
#[derive(Clone, Copy, Debug)]
pub struct Outputs {
    /// `NAME.seg` (always useful; cheap).
    pub seg: bool,
    /// `NAME.vlabels` per-vertex labels, `NAME.ply` (integer labels, a colour per part),
    /// `NAME.vtp` (VTK XML PolyData: f, u*, H, sdf and integer labels), `NAME.vtu` (the
    /// same arrays as an UnstructuredGrid: the `.vtp` is the surface ParaView and pyvista
    /// open, the `.vtu` its twin for meshio, which cannot read `.vtp`), `NAME.obj` with
    /// `NAME.mtl` (a group and a material per part).
    pub meshes: bool,
    /// `NAME.png` preview.
    pub png: bool,
    /// `NAME.json` record.
    pub json: bool,
    /// Encoding of `NAME.ply` (ASCII by default: meshio cannot read the face labels of a
    /// binary PLY).
    pub ply: mesh_io::ply::Encoding,
}

impl Default for Outputs {
    fn default() -> Self {
        Outputs {
            seg: true,
            meshes: true,
            png: true,
            json: true,
            ply: mesh_io::ply::Encoding::Ascii,
        }
    }
}

/// What the VTK files of a segmentation hold: f, u*, H and the raw SDF as Float64 point
/// arrays (when present), the labels as Int32 point (`vertex_labels`) and cell
/// (`tri_labels`, one per triangle) arrays named `label`.
pub struct VtkArrays<'a> {
    /// The shape function, d channels of n values.
    pub f: &'a [Vec<f64>],
    /// u*.
    pub u: &'a artifact::Field,
    /// Mean curvature per vertex, when computed.
    pub h: Option<&'a [f64]>,
    /// The raw per-vertex SDF (mesh units), when computed.
    pub sdf: Option<&'a [f64]>,
    /// Per-vertex cluster labels.
    pub vertex_labels: &'a [u32],
    /// Per-triangle labels.
    pub tri_labels: &'a [u32],
}

/// The `.vtp` (PolyData: ParaView, pyvista) and `.vtu` (UnstructuredGrid: meshio) bytes of
/// one segmentation, the same arrays in both.
///
/// # Errors
/// A label over `i32::MAX`, or arrays of the wrong length ([`mesh_io::MeshError`]).
pub fn vtk_files(mesh: &mesh_io::Mesh, a: &VtkArrays) -> Result<(Vec<u8>, Vec<u8>)> {
    use mesh_io::vtp::{VtpArray, VtpValues};
    let to_i32 = |l: &[u32]| -> Result<Vec<i32>> {
        l.iter()
            .map(|&x| {
                i32::try_from(x).map_err(|_| Error::Param(format!("label {x} exceeds Int32")))
            })
            .collect()
    };
    let (fv, uv) = (interleave(a.f), interleave(&a.u.channels()));
    let (tl, vl) = (to_i32(a.tri_labels)?, to_i32(a.vertex_labels)?);
    let f64s = |name, components, values| VtpArray {
        name,
        values: VtpValues::Float64 { components, values },
    };
    let mut pd = vec![
        f64s("f", a.f.len(), &fv[..]),
        f64s("u", a.u.d(), &uv[..]),
        VtpArray {
            name: "label",
            values: VtpValues::Int32(&vl),
        },
    ];
    if let Some(h) = a.h {
        pd.push(f64s("H", 1, h));
    }
    if let Some(sdf) = a.sdf {
        pd.push(f64s("sdf", 1, sdf));
    }
    let cd = [VtpArray {
        name: "label",
        values: VtpValues::Int32(&tl),
    }];
    Ok((
        mesh_io::vtp::to_bytes(mesh, &pd, &cd)?,
        mesh_io::vtu::to_bytes(mesh, &pd, &cd)?,
    ))
}

/// Channels as one interleaved row-major array (n x d).
fn interleave(ch: &[Vec<f64>]) -> Vec<f64> {
    let n = ch.first().map_or(0, Vec::len);
    (0..n).flat_map(|i| ch.iter().map(move |c| c[i])).collect()
}

/// Writes the outputs of one segmentation into `dir` (created if missing), as one set:
/// every file is rendered in memory first and then written with
/// [`mesh_io::write_all_atomic`], so a failure leaves either the complete set or an error
/// naming the file that failed and the files not written.
///
/// # Errors
/// One line naming the file that could not be written (and what was not).
pub fn write_outputs(
    dir: &Path,
    s: &Segmentation,
    out: Outputs,
    extra: serde_json::Value,
) -> Result<()> {
    std::fs::create_dir_all(dir).map_err(|e| Error::file(dir, e))?;
    let name = &s.input.name;
    let mesh = &s.input.mesh;
    let internal = |e: String| Error::stage(&s.input.source, "outputs", e);
    let mut files: Vec<(std::path::PathBuf, Vec<u8>)> = Vec::new();
    let mut add =
        |ext: &str, bytes: Vec<u8>| files.push((dir.join(format!("{name}.{ext}")), bytes));
    if out.seg {
        add("seg", mesh_io::seg::to_string(&s.face_labels).into_bytes());
    }
    // per-triangle labels from the per-input-face ones; one colour per part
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
    if out.meshes {
        add(
            "vlabels",
            mesh_io::seg::to_string(&s.vertex_labels).into_bytes(),
        );
        add(
            "ply",
            mesh_io::ply::to_bytes_labelled(
                mesh,
                Some(&s.vertex_labels),
                &tri_labels,
                &pal,
                out.ply,
            )?,
        );
        let Payload::Field(u) = &s.u.payload else {
            return Err(internal("internal: u payload".into()));
        };
        let h = match s.h.as_ref().map(|a| &a.payload) {
            Some(Payload::Field(h)) => Some(h.channel(0)),
            _ => None,
        };
        let arrays = VtkArrays {
            f: &s.f,
            u,
            h,
            sdf: s.sdf.as_deref(),
            vertex_labels: &s.vertex_labels,
            tri_labels: &tri_labels,
        };
        let (vtp, vtu) = vtk_files(mesh, &arrays).map_err(|e| internal(e.to_string()))?;
        add("vtp", vtp);
        add("vtu", vtu);
        let mtl = format!("{name}.mtl");
        let obj = mesh_io::obj::to_parts(mesh, &tri_labels, Some((&mtl, &pal)))?;
        add("obj", obj.obj.into_bytes());
        if let Some(m) = obj.mtl {
            add("mtl", m.into_bytes());
        }
    }
    if out.png {
        let size = 320;
        let face_rgb: Vec<[u8; 3]> = tri_labels.iter().map(|&l| pal[l as usize]).collect();
        let img = preview::render(mesh, &face_rgb, size);
        add(
            "png",
            preview::encode_png(&img, 2 * size, 2 * size).map_err(internal)?,
        );
    }
    if out.json {
        let rec = serde_json::json!({
            "mesh": name,
            "file": s.input.source,
            "mesh_digest": s.input.digest,
            "vertices": mesh.n_vertices(),
            "faces": mesh.n_input_faces,
            "k": s.k,
            "k_auto": s.k_auto,
            "segments": evaluate::segment_count(&s.face_labels),
            "params": s.params,
            "alpha_by_part": s.params.alpha_by_part(),
            "timings": s.timings,
            "solver_log": s.solver_log(),
            "warnings": s.warnings,
            "tool_version": env!("CARGO_PKG_VERSION"),
            "extra": extra,
        });
        let text = serde_json::to_string_pretty(&rec).map_err(|e| internal(e.to_string()))?;
        add("json", text.into_bytes());
    }
    Ok(mesh_io::write_all_atomic(&files)?)
}
