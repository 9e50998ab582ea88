//! The stage graph. This module is the only code that knows which stage feeds which, which
//! parameters each stage reads, and how a stage's cache key is made:
//!
//! ```text
//! mesh ─► curvature ─► affinity ─► spectra ─┐
//! mesh ─► sdf ──────────────────────────────┴─► solve ─► cluster ─► labels
//!          (curvature also feeds solve when beta > 0)
//! mesh ─► sdf_faces   (per-face SDF: only when asked for; segment never needs it)
//! ```
//! [`Stage::upstream`] is the graph, [`Stage::reads`] the parameters of each stage, and
//! [`Run`] resolves a request: it computes a target stage and whatever it needs upstream
//! (through the [`Cache`]), except the stages whose artifacts were given; in order, or
//! with an exclusive cache ([`Cache::exclusive`]) the SDF beside the spectral chain, and
//! on a large mesh the eigensolver's fill-reducing ordering beside curvature -> affinity
//! (`Run::ensure_beside_ordering`; reported as `ordering`). `segment`, `run`,
//! `psb`, `status` and every stage subcommand go through it. The stage crates themselves
//! are pure functions and know nothing of artifacts or caches.

use crate::cache::{Cache, StageKey};
use crate::error::{Error, Result};
use crate::meta::{
    ClusterMeta, LabelsMeta, NoMeta, RefineStats, SdfMeta, SolveMeta, SpectraMeta, StageMeta,
};
use crate::params::{flag, show, Cleanup, Feature, KChoice, Method, Params, RayBackend, Refine};
use artifact::{Artifact, Domain, Eigen, Field, Labels, Payload, Sparse};
use mesh_io::{Mesh, VertexGraph};
use serde_json::json;
use std::cell::OnceCell;
use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};
use std::time::Instant;

/// An input mesh, its names and the digest every downstream cache key starts from.
#[derive(Clone)]
pub struct MeshInput {
    /// Output name (file stem): `NAME.seg`, `NAME.ply`, ...
    pub name: String,
    /// The file as the user gave it (or `snowman (embedded)`): what messages name.
    pub source: String,
    /// The mesh.
    pub mesh: Mesh,
    /// [`mesh_digest`] of the mesh.
    pub digest: String,
}

impl MeshInput {
    /// Wraps a mesh (from a file, arrays or the embedded default) with its digest.
    pub fn new(name: &str, source: &str, mesh: Mesh) -> MeshInput {
        MeshInput {
            name: name.to_string(),
            source: source.to_string(),
            digest: mesh_digest(&mesh),
            mesh,
        }
    }
}

/// The digest of a mesh's geometry: hex blake3 of its vertex coordinates (f64 little
/// endian), triangles, triangle-to-input-face map and input face count. Two files that
/// parse to the same mesh (an OFF and the same mesh as PLY, or arrays handed over from
/// Python) share every cache entry; touching a file, or reformatting its numbers without
/// changing their values, changes nothing downstream.
pub fn mesh_digest(m: &Mesh) -> String {
    // the bytes go to the hasher in 64 KiB pieces: the digest does not depend on how its
    // input is split, and pieces of many 1 KiB chunks take blake3's wide (AVX2) path where
    // one call per number went block by block (at 1.77M vertices about 0.2 s)
    let mut h = blake3::Hasher::new();
    let mut buf: Vec<u8> = Vec::with_capacity(DIGEST_PIECE + 64);
    let mut put = |h: &mut blake3::Hasher, bytes: &[u8]| {
        buf.extend_from_slice(bytes);
        if buf.len() >= DIGEST_PIECE {
            h.update(&buf);
            buf.clear();
        }
    };
    put(&mut h, b"smcmr mesh v1\0");
    put(&mut h, &(m.vertices.len() as u64).to_le_bytes());
    for v in &m.vertices {
        for c in v {
            put(&mut h, &c.to_le_bytes());
        }
    }
    put(&mut h, &(m.triangles.len() as u64).to_le_bytes());
    for (t, s) in m.triangles.iter().zip(&m.source_face) {
        for i in t {
            put(&mut h, &i.to_le_bytes());
        }
        put(&mut h, &s.to_le_bytes());
    }
    put(&mut h, &(m.n_input_faces as u64).to_le_bytes());
    h.update(&buf);
    h.finalize().to_hex().to_string()
}

/// Bytes per hasher call of [`mesh_digest`].
const DIGEST_PIECE: usize = 64 << 10;

/// Loads a mesh file.
///
/// # Errors
/// The reader's one-line error, naming the file as given.
pub fn load_mesh(path: &Path) -> Result<MeshInput> {
    let mesh = mesh_io::read(path)?;
    Ok(MeshInput::new(
        output_name(path),
        &path.display().to_string(),
        mesh,
    ))
}

/// The first two meshes of `items` (`(output name, path)` pairs, in order) that share an
/// output name: `(name, first path, second path)`, the paths equal when one file is
/// listed twice. Their outputs would overwrite each other.
pub fn name_clash<'a>(
    items: impl IntoIterator<Item = (&'a str, &'a Path)>,
) -> Option<(&'a str, &'a Path, &'a Path)> {
    let mut by_name = std::collections::HashMap::new();
    items
        .into_iter()
        .find_map(|(name, path)| by_name.insert(name, path).map(|first| (name, first, path)))
}

/// The name a mesh file's outputs are written under (`NAME.seg`, `NAME.ply`, ...): its
/// file stem (`a/1.off` -> `1`), or `mesh` when it has none that is UTF-8.
pub fn output_name(path: &Path) -> &str {
    path.file_stem().and_then(|s| s.to_str()).unwrap_or("mesh")
}

/// The embedded default mesh (a snowman of three balls) and its own K (3).
pub fn embedded_mesh() -> (MeshInput, usize) {
    let (mesh, k) = crate::embedded::default_mesh();
    (MeshInput::new("snowman", "snowman (embedded)", mesh), k)
}

/// A stage of the graph.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum Stage {
    /// Per-vertex signed mean curvature H.
    Curvature,
    /// The symmetrised affinity Laplacian (2.1)-(2.2).
    Affinity,
    /// Its smallest non-trivial eigenpairs.
    Spectra,
    /// The shape diameter function per vertex (the SDF mode's f).
    Sdf,
    /// The shape diameter function per face (for `smcmr sdf --faces` and exports only).
    SdfFaces,
    /// Step 1: u*.
    Solve,
    /// Step 2: per-vertex clusters.
    Cluster,
    /// Per-input-face labels after the clean-up.
    Labels,
}

impl Stage {
    /// Every stage, in an order where each comes after its upstream stages.
    pub const ALL: [Stage; 8] = [
        Stage::Curvature,
        Stage::Affinity,
        Stage::Spectra,
        Stage::Sdf,
        Stage::SdfFaces,
        Stage::Solve,
        Stage::Cluster,
        Stage::Labels,
    ];

    /// The stage's name (its subcommand, its artifacts' `stage`, its timing row).
    pub fn name(self) -> &'static str {
        match self {
            Stage::Curvature => "curvature",
            Stage::Affinity => "affinity",
            Stage::Spectra => "spectra",
            Stage::Sdf => "sdf",
            Stage::SdfFaces => "sdf_faces",
            Stage::Solve => "solve",
            Stage::Cluster => "cluster",
            Stage::Labels => "labels",
        }
    }

    /// The stage's version, part of its cache key: bump it whenever the stage's output for
    /// the same inputs and parameters changes.
    pub fn version(self) -> u32 {
        match self {
            Stage::Curvature => 1,
            Stage::Affinity => 3,
            // 2: from 200k rows the Cholesky sweeps run subtrees in parallel (rounding-level
            // differences there; smaller matrices give the same bytes as version 1)
            // 3: from 200k rows a nested-dissection ordering (METIS) instead of AMD
            // (rounding-level differences there; smaller matrices unchanged)
            // 4: from 200k rows Lanczos block size 2 instead of 4 (same)
            // 5: from 200k rows the factor's supernodes unrelaxed (same)
            Stage::Spectra => 5,
            // 3: per-vertex fields only (v2 also cast the per-face rays; now sdf_faces)
            Stage::Sdf => 3,
            Stage::SdfFaces => 1,
            // 2: from 200k vertices the single-channel CG sums over fixed vertex chunks in
            // parallel (rounding-level differences there; smaller meshes unchanged)
            // 3: from 200k vertices on a breadth-first renumbering of the graph (same)
            // 4: from 200k vertices the separate mode's channel groups one after the other,
            // each CG step on every core, lagged coefficients stored in single precision
            // (same; 1.77M vertices, 8 channels: solve peak 2.55 -> 1.49 GB)
            // 5: below 200k vertices the separate mode's CG in single precision, eight
            // channels per vector (rounding-level differences on every mesh; spectral
            // 1-RI / HD on the benchmark 0.1973 / 0.1909 -> 0.1968 / 0.1907)
            // 6: from 200k vertices the separate mode's CG in single precision too, four
            // channels per vector (rounding-level differences there; smaller meshes
            // unchanged: 1.77M vertices, 3,093 of 3.55M faces relabelled)
            // 7: the logged J's penalty as (g + eps^2) b from the b the coefficients use
            // (J within an ulp per term; u and every label unchanged)
            // 8: a single channel's CG (the SDF channel) in single precision, eight rows
            // per vector, inner products in f64 over fixed chunks (rounding-level
            // differences on every mesh with an SDF channel; see docs/results/README.md)
            Stage::Solve => 8,
            // 2: from 200k vertices k-means restarts on a subsample, then one full Lloyd
            // (a different local optimum there; smaller meshes unchanged)
            Stage::Cluster => 2,
            Stage::Labels => 3,
        }
    }

    /// The shape-function stage of a single feature (`spectra` or `sdf`); for
    /// `spectral+sdf` the spectral one (see [`Stage::of_features`] for all).
    pub fn of_feature(f: Feature) -> Stage {
        match f {
            Feature::Spectral | Feature::SpectralSdf => Stage::Spectra,
            Feature::Sdf => Stage::Sdf,
        }
    }

    /// The shape-function stages of a feature, one per part.
    pub fn of_features(f: Feature) -> Vec<Stage> {
        f.parts().iter().map(|p| Stage::of_feature(*p)).collect()
    }

    /// The stages whose artifacts this stage reads, under parameters `p`.
    pub fn upstream(self, p: &Params) -> Vec<Stage> {
        match self {
            Stage::Curvature | Stage::Sdf | Stage::SdfFaces => vec![],
            Stage::Affinity => vec![Stage::Curvature],
            Stage::Spectra => vec![Stage::Affinity],
            Stage::Solve => {
                let mut v = Stage::of_features(p.feature);
                if p.beta > 0.0 {
                    v.push(Stage::Curvature);
                }
                v
            }
            Stage::Cluster => vec![Stage::Solve],
            Stage::Labels => vec![Stage::Solve, Stage::Cluster],
        }
    }

    /// The parameters (names as in [`crate::params::NAMES`]) this stage reads under `p`;
    /// any other parameter has no effect on its output.
    pub fn reads(self, p: &Params) -> Vec<&'static str> {
        match self {
            Stage::Curvature => vec![],
            Stage::Affinity => vec!["affinity_sigma"],
            Stage::Spectra => vec!["eigs"],
            Stage::Sdf | Stage::SdfFaces => vec!["rays", "cone", "ray_backend"],
            Stage::Solve => {
                let mut v = vec![
                    "feature",
                    "p",
                    "alpha",
                    "beta",
                    "boundary_sigma",
                    "tol",
                    "scheme",
                ];
                if p.feature != Feature::Sdf {
                    // the SDF is one channel: nothing to couple
                    v.extend(["d", "coupling"]);
                }
                match p.scheme {
                    crate::params::SchemeName::Irls => v.extend(["outer", "cg_max"]),
                    _ => v.push("max_iter"),
                }
                v
            }
            Stage::Cluster => {
                let mut v = vec!["k", "method"];
                if p.k == Some(KChoice::Auto) {
                    v.extend(["k_max", "k_penalty"]);
                }
                if p.feature == Feature::SpectralSdf {
                    v.push("sdf_weight");
                }
                match p.method() {
                    Method::Kmeans => v.extend(["restarts", "seed"]),
                    Method::Seeded => v.push("seeds"),
                    Method::Dp => {}
                }
                v
            }
            Stage::Labels => {
                let mut v = vec!["k", "cleanup", "refine"];
                if p.cleanup() != Cleanup::None {
                    v.push("min_area");
                }
                if p.refine == Refine::Crease {
                    v.extend(["refine_lambda", "crease_angle"]);
                }
                v
            }
        }
    }
}

/// The stages a request computes to reach `target`, upstream first: `target` and every
/// stage it needs, not descending past the stages in `given` (whose artifacts the caller
/// supplies).
pub fn needed(target: Stage, p: &Params, given: &[Stage]) -> Vec<Stage> {
    fn visit(s: Stage, p: &Params, given: &[Stage], out: &mut BTreeSet<Stage>) {
        if given.contains(&s) || out.contains(&s) {
            return;
        }
        for u in s.upstream(p) {
            visit(u, p, given, out);
        }
        out.insert(s);
    }
    let mut set = BTreeSet::new();
    visit(target, p, given, &mut set);
    Stage::ALL.into_iter().filter(|s| set.contains(s)).collect()
}

/// Refuses parameters the request would not read: each name in `given_names` (parameters
/// the user set explicitly) must be read by one of `stages` (from [`needed`]).
///
/// # Errors
/// [`Error::Inapplicable`] naming the first such parameter (spelled by `spell`, e.g.
/// [`flag`] for the command line), the stages that would read it, and why they do not run.
pub fn check_applicable(
    given_names: &[&str],
    stages: &[Stage],
    p: &Params,
    spell: fn(&str) -> String,
) -> Result<()> {
    let read: BTreeSet<&str> = stages.iter().flat_map(|s| s.reads(p)).collect();
    for n in given_names {
        if read.contains(n) {
            continue;
        }
        let readers: Vec<&str> = Stage::ALL
            .into_iter()
            .filter(|s| s.reads(p).contains(n))
            .map(Stage::name)
            .collect();
        let why = match *n {
            "restarts" | "seed" => format!(
                "it is read by k-means only, and --method is {}",
                show(&p.method())
            ),
            "seeds" => format!(
                "it is read by --method seeded only, and --method is {}",
                show(&p.method())
            ),
            "outer" | "cg_max" => format!(
                "it is read by --scheme irls only, and --scheme is {}",
                show(&p.scheme)
            ),
            "max_iter" => {
                "it is read by --scheme pfb and exact only, and --scheme is irls".to_string()
            }
            "min_area" => "the clean-up is none".to_string(),
            "refine_lambda" | "crease_angle" => {
                "it is read by --refine crease only, and --refine is none".to_string()
            }
            "k_max" | "k_penalty" if p.k != Some(KChoice::Auto) => {
                "it is read by -k auto only, and K is fixed".to_string()
            }
            "d" => "it counts spectral channels, and --feature is sdf".to_string(),
            "coupling" => "the SDF is one channel, and --feature is sdf".to_string(),
            _ if readers.is_empty() => "no stage reads it".to_string(),
            _ => format!(
                "it is read by the {} stage, which this run does not compute{}",
                readers.join("/"),
                if stages
                    .iter()
                    .any(|s| matches!(s, Stage::Solve | Stage::Cluster | Stage::Labels))
                {
                    format!(" (--feature is {})", show(&p.feature))
                } else {
                    String::new()
                }
            ),
        };
        return Err(Error::Inapplicable(format!(
            "{} has no effect here: {why}",
            spell(n)
        )));
    }
    Ok(())
}

/// For a whole segmentation (target `labels`, nothing given): validates `p` and refuses any
/// parameter in `set` (given as flags) that the graph would not read under `p`.
///
/// # Errors
/// As [`Params::validate`] and [`check_applicable`] (flags spelled as on the command line).
pub fn check_segmentation_flags(p: &Params, set: &[&str]) -> Result<()> {
    p.validate()?;
    check_applicable(set, &needed(Stage::Labels, p, &[]), p, flag)
}

/// Which SDF value of the `sdf` artifact: raw (mesh units) or normalised to [0, 1].
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SdfValue {
    /// The robust mean ray length, mesh units.
    Raw,
    /// Log-normalised to [0, 1] (Shapira et al.): the shape function f of SDF mode.
    Normalized,
}

impl SdfValue {
    fn channel_name(self) -> &'static str {
        match self {
            SdfValue::Raw => "sdf_raw",
            SdfValue::Normalized => "sdf",
        }
    }
}

/// One field of an `sdf` artifact, by domain (per vertex / per face) and value.
///
/// # Errors
/// [`Error::Stage`] when the artifact is not an SDF artifact or lacks that field.
pub fn sdf_field(a: &Artifact, domain: Domain, value: SdfValue) -> Result<&Field> {
    let Payload::Fields(fs) = &a.payload else {
        return Err(Error::stage(
            "artifact",
            "sdf",
            format!(
                "expected an SDF (fields) artifact, found {}",
                a.payload.kind()
            ),
        ));
    };
    fs.iter()
        .find(|f| {
            f.domain == domain && f.names.first().map(String::as_str) == Some(value.channel_name())
        })
        .ok_or_else(|| {
            Error::stage(
                "artifact",
                "sdf",
                format!("has no {domain:?} {value:?} field"),
            )
        })
}

/// Wall time of one stage.
#[derive(Clone, Debug, serde::Serialize, serde::Deserialize)]
pub struct Timing {
    /// Stage name (`graph` for the vertex graph, else [`Stage::name`]).
    pub stage: String,
    /// Wall seconds (including the cache look-up).
    pub seconds: f64,
}

/// One finished stage, as reported to a [`Run`]'s observer (for `-v`).
pub struct StageDone<'a> {
    /// The mesh, as its file was given.
    pub mesh: &'a str,
    /// The stage's name.
    pub stage: &'static str,
    /// Wall seconds.
    pub seconds: f64,
    /// Whether the cache answered.
    pub cached: bool,
}

/// An observer of finished stages.
pub type OnStage<'a> = &'a (dyn Fn(&StageDone) + Sync);

fn notify(f: Option<OnStage>, mesh: &str, stage: Stage, seconds: f64, cached: bool) {
    if let Some(f) = f {
        f(&StageDone {
            mesh,
            stage: stage.name(),
            seconds,
            cached,
        });
    }
}

/// One request through the graph for one mesh: give it the artifacts you have
/// ([`Run::give`]), then ask for any stage ([`Run::get`]); it computes exactly the stages
/// [`needed`] names, through the cache, in order (the SDF beside the spectral chain with an exclusive
/// cache), and records their timings.
pub struct Run<'a> {
    cache: &'a Cache,
    mesh: &'a MeshInput,
    params: &'a Params,
    k: usize,
    /// Step 2 chooses K (`k = "auto"`); `k` is then set when `cluster` has run.
    auto: bool,
    k_auto: Option<KAuto>,
    given: BTreeMap<Stage, Artifact>,
    done: BTreeMap<Stage, Artifact>,
    graph: Option<VertexGraph>,
    timings: Vec<Timing>,
    on_stage: Option<OnStage<'a>>,
}

impl<'a> Run<'a> {
    /// A request on `mesh` with parameters `params` (validated by the caller) and K = `k`;
    /// with `params.k = "auto"`, step 2 chooses K instead (see [`Run::k_auto`]).
    pub fn new(cache: &'a Cache, mesh: &'a MeshInput, params: &'a Params, k: usize) -> Self {
        Run {
            cache,
            mesh,
            params,
            k,
            auto: params.k_auto(None),
            k_auto: None,
            given: BTreeMap::new(),
            done: BTreeMap::new(),
            graph: None,
            timings: Vec::new(),
            on_stage: None,
        }
    }

    /// A request for another, fixed K on the same mesh and parameters that shares
    /// everything this one has computed or been given upstream of step 2 (so step 1 is
    /// not computed again, with or without a cache directory): `--k-range`.
    pub fn with_k(&self, k: usize) -> Run<'a> {
        let step2 = |s: &Stage| matches!(s, Stage::Cluster | Stage::Labels);
        let keep = |m: &BTreeMap<Stage, Artifact>| {
            m.iter()
                .filter(|(s, _)| !step2(s))
                .map(|(s, a)| (*s, a.clone()))
                .collect()
        };
        Run {
            cache: self.cache,
            mesh: self.mesh,
            params: self.params,
            k,
            auto: false,
            k_auto: None,
            given: keep(&self.given),
            done: keep(&self.done),
            graph: self.graph.clone(),
            timings: self
                .timings
                .iter()
                .filter(|t| t.stage != Stage::Cluster.name() && t.stage != Stage::Labels.name())
                .cloned()
                .collect(),
            on_stage: self.on_stage,
        }
    }

    /// K in force: the one given, or (after `cluster` ran with `k = "auto"`) the chosen one.
    pub fn k(&self) -> usize {
        self.k
    }

    /// How K was chosen, when `k = "auto"` and `cluster` has run.
    pub fn k_auto(&self) -> Option<&KAuto> {
        self.k_auto.as_ref()
    }

    /// Reports each finished stage to `f`.
    pub fn observe(mut self, f: OnStage<'a>) -> Self {
        self.on_stage = Some(f);
        self
    }

    /// Supplies the artifact of `stage` (read from `path`) instead of computing it.
    ///
    /// # Errors
    /// [`Error::Upstream`] when the artifact comes from another stage, or holds per-vertex
    /// data of another vertex count than this mesh, or (for stages that read the mesh file
    /// directly) was computed from another mesh.
    pub fn give(&mut self, stage: Stage, art: Artifact, path: &Path) -> Result<()> {
        let bad = |msg: String| Error::Upstream {
            path: path.to_path_buf(),
            msg,
        };
        if art.header.stage != stage.name() {
            return Err(bad(format!(
                "expected a {} artifact, found one from stage '{}'",
                stage.name(),
                art.header.stage
            )));
        }
        let reads_mesh = matches!(
            stage,
            Stage::Curvature
                | Stage::Affinity
                | Stage::Sdf
                | Stage::SdfFaces
                | Stage::Solve
                | Stage::Labels
        );
        if reads_mesh && !art.header.inputs.contains(&self.mesh.digest) {
            return Err(bad(format!(
                "was computed from another mesh than {}",
                self.mesh.source
            )));
        }
        let n = self.mesh.mesh.n_vertices();
        let rows = match &art.payload {
            Payload::Field(f) if f.domain == Domain::Vertex => Some(f.n),
            Payload::Eigen(e) => e.vectors.first().map(Vec::len),
            Payload::Sparse(s) => Some(s.n),
            Payload::Labels(l) if l.domain == Domain::Vertex => Some(l.labels.len()),
            _ => None,
        };
        if let Some(r) = rows.filter(|r| *r != n) {
            return Err(bad(format!(
                "has {r} rows, but {} has {n} vertices",
                self.mesh.source
            )));
        }
        self.given.insert(stage, art);
        Ok(())
    }

    /// The stages given so far.
    pub fn given_stages(&self) -> Vec<Stage> {
        self.given.keys().copied().collect()
    }

    /// The artifact of `stage`, computing it and what it needs first.
    ///
    /// # Errors
    /// The first failing stage's error.
    pub fn get(&mut self, stage: Stage) -> Result<&Artifact> {
        self.ensure(stage)?;
        self.art(stage)
    }

    /// The artifact of `stage` if it was given or has been computed.
    pub fn artifact(&self, stage: Stage) -> Option<&Artifact> {
        self.given.get(&stage).or_else(|| self.done.get(&stage))
    }

    /// Removes the artifact of `stage` from the run: `(given, artifact)`, `given` telling
    /// which map it came from (to put it back).
    fn take(&mut self, stage: Stage) -> Result<(bool, Artifact)> {
        if let Some(a) = self.given.remove(&stage) {
            return Ok((true, a));
        }
        self.done
            .remove(&stage)
            .map(|a| (false, a))
            .ok_or_else(|| Error::stage(&self.mesh.source, stage.name(), "internal: not computed"))
    }

    fn art(&self, stage: Stage) -> Result<&Artifact> {
        self.artifact(stage)
            .ok_or_else(|| Error::stage(&self.mesh.source, stage.name(), "internal: not computed"))
    }

    /// Per-stage timings, in the order the stages ran.
    pub fn timings(&self) -> &[Timing] {
        &self.timings
    }

    fn record(&mut self, stage: Stage, art: Artifact, cached: bool, t: Instant) {
        let seconds = t.elapsed().as_secs_f64();
        notify(self.on_stage, &self.mesh.source, stage, seconds, cached);
        self.keep(stage, art, seconds);
    }

    fn keep(&mut self, stage: Stage, art: Artifact, seconds: f64) {
        self.timings.push(Timing {
            stage: stage.name().into(),
            seconds,
        });
        self.done.insert(stage, art);
    }

    /// The missing upstream stages `missing`, which include `sdf`, with an exclusive
    /// cache ([`Cache::exclusive`]): the per-vertex SDF (which needs only the mesh) is
    /// computed beside the others ([`rayon::join`]), so that one large mesh keeps both
    /// cores busy where the spectral chain runs on one (METIS's ordering, the
    /// eigensolver's sequential top supernodes). At 1.77M vertices in the default mode:
    /// 92.5 -> 82.1 s, peak 1.83 -> 2.30 GB. (On a plain thread of its own instead, the
    /// SDF's pool workers and the spectral chain's thread made three on two cores: 87.3
    /// s.) The stages are pure, so the artifacts are those of the sequential order; when
    /// both sides fail, the error is the one that order meets first.
    fn ensure_beside_sdf(&mut self, missing: &[Stage]) -> Result<()> {
        let (c, m, p, on_stage) = (self.cache, self.mesh, self.params, self.on_stage);
        let (sdf_side, rest) = rayon::join(
            || {
                let t = Instant::now();
                let r = sdf(c, m, p.rays(), p.cone, p.ray_backend, Domain::Vertex);
                let seconds = t.elapsed().as_secs_f64();
                if let Ok((_, cached)) = &r {
                    notify(on_stage, &m.source, Stage::Sdf, seconds, *cached);
                }
                (r, seconds)
            },
            || -> Result<()> {
                for u in missing.iter().filter(|u| **u != Stage::Sdf) {
                    self.ensure(*u)?;
                }
                Ok(())
            },
        );
        let (sdf_r, seconds) = sdf_side;
        let sdf_first = missing.first() == Some(&Stage::Sdf);
        match (sdf_r, rest) {
            (Err(e), _) if sdf_first => Err(e),
            (_, Err(e)) => Err(e),
            (Err(e), Ok(())) => Err(e),
            (Ok((art, _)), Ok(())) => {
                self.keep(Stage::Sdf, art, seconds);
                Ok(())
            }
        }
    }

    /// Whether the spectra stage's fill-reducing ordering is to be computed ahead, beside
    /// the curvature and affinity stages ([`Run::ensure_beside_ordering`]): one run at a
    /// time on an exclusive cache, a mesh large enough for the nested-dissection ordering
    /// ([`affinity_spectra::NESTED_DISSECTION_FROM_ROWS`] vertices), the affinity not in
    /// memory, and the chain about to be computed, not read back: no cache directory, or
    /// no cached curvature (the chain's first stage; its key needs only the mesh). When
    /// the curvature is cached the chain runs in order, so that a run whose eigenpairs
    /// are cached never spends the ordering's time.
    fn orders_ahead(&self, missing: &[Stage]) -> bool {
        self.cache.exclusive
            && !self.cache.dry
            && self.mesh.mesh.n_vertices() >= affinity_spectra::NESTED_DISSECTION_FROM_ROWS
            && missing.contains(&Stage::Affinity)
            && self.artifact(Stage::Curvature).is_none()
            && !self.cache.contains(&curvature_key(self.mesh))
    }

    /// The upstream stages `ups` of the spectra stage, with the fill-reducing ordering of
    /// its factorisation ([`affinity_spectra::fill_reducing_ordering`], METIS on one
    /// thread) computed beside them on rayon's pool from the mesh's vertex graph (the
    /// affinity matrix's off-diagonal pattern). The eigensolver checks that the ordering
    /// is for its matrix's pattern and then gives the eigenpairs it gives without it, bit
    /// for bit; this only moves the ordering's time off the chain. 1.77M vertices,
    /// spectral `segment`, alternating runs (2026-12-23): wall 65.2 / 68.5 -> 60.1 / 59.1 s,
    /// the spectra stage 31.2 / 31.2 -> 17.4 / 17.4 s, the same `.seg`. The graph is built
    /// for the ordering and dropped (the solve builds its own after the eigensolver), and
    /// the memory METIS freed on the pool thread is handed back to the system
    /// ([`mesh_io::heap::release_freed_memory`]), so the eigensolver's peak does not grow (1,728,092 ->
    /// 1,693,228 KiB of RSS in the same runs). `None` when the ordering fails: the eigensolver then orders
    /// the matrix itself and reports the problem.
    fn ensure_beside_ordering(
        &mut self,
        ups: &[Stage],
    ) -> Result<Option<affinity_spectra::FillOrdering>> {
        let m = self.mesh;
        let (side, rest) = rayon::join(
            || {
                let t = Instant::now();
                let g = VertexGraph::new(&m.mesh);
                let o = affinity_spectra::fill_reducing_ordering(&g);
                (o, t.elapsed().as_secs_f64())
            },
            || -> Result<()> {
                for u in ups {
                    self.ensure(*u)?;
                }
                Ok(())
            },
        );
        mesh_io::heap::release_freed_memory();
        rest?;
        let (o, seconds) = side;
        // reported like a stage (`-v`, the timings), so that its time is not hidden in
        // the gap between the affinity and the spectra lines
        if let Some(f) = self.on_stage {
            f(&StageDone {
                mesh: &m.source,
                stage: "ordering",
                seconds,
                cached: false,
            });
        }
        self.timings.push(Timing {
            stage: "ordering".into(),
            seconds,
        });
        Ok(o.ok().flatten())
    }

    fn ensure(&mut self, stage: Stage) -> Result<()> {
        if self.artifact(stage).is_some() {
            return Ok(());
        }
        let ups = stage.upstream(self.params);
        let missing: Vec<Stage> = ups
            .iter()
            .copied()
            .filter(|u| self.artifact(*u).is_none())
            .collect();
        let mut ordering = None;
        if self.cache.exclusive && missing.len() >= 2 && missing.contains(&Stage::Sdf) {
            self.ensure_beside_sdf(&missing)?;
        } else if stage == Stage::Spectra && self.orders_ahead(&missing) {
            ordering = self.ensure_beside_ordering(&ups)?;
        } else {
            for u in ups {
                self.ensure(u)?;
            }
        }
        let mut t = Instant::now();
        let (c, m, p, k) = (self.cache, self.mesh, self.params, self.k);
        let (art, cached) = match stage {
            Stage::Curvature => curvature(c, m)?,
            Stage::Affinity => affinity(c, m, self.art(Stage::Curvature)?, p.affinity_sigma)?,
            Stage::Spectra => {
                // out of its map while the eigensolver holds its arrays (no copy of the
                // matrix)
                let (given, mut aff) = self.take(Stage::Affinity)?;
                if !given && m.mesh.n_vertices() >= RELEASE_AFFINITY_FROM {
                    // a large mesh: the eigensolver lets go of the matrix once it is
                    // factorised and gets it back for its last step; the run keeps no
                    // affinity afterwards (nothing downstream reads it; asked for again,
                    // it comes from the cache or is recomputed)
                    let digest = aff.header.digest.clone();
                    let h = self.art(Stage::Curvature)?;
                    let again = || affinity_again(c, m, h, p.affinity_sigma, &digest);
                    spectra(c, m, &mut aff, p.eigs(), ordering, Some(&again))?
                } else {
                    // back in its map afterwards
                    let r = spectra(c, m, &mut aff, p.eigs(), ordering, None);
                    if given {
                        self.given.insert(Stage::Affinity, aff);
                    } else {
                        self.done.insert(Stage::Affinity, aff);
                    }
                    r?
                }
            }
            Stage::Sdf => sdf(c, m, p.rays(), p.cone, p.ray_backend, Domain::Vertex)?,
            Stage::SdfFaces => sdf(c, m, p.rays(), p.cone, p.ray_backend, Domain::Face)?,
            Stage::Solve => {
                let h = if p.beta > 0.0 {
                    Some(self.art(Stage::Curvature)?)
                } else {
                    None
                };
                // the vertex graph only when a solve is computed (a cached u*, as after
                // a change of K, needs none), built at most once and timed as `graph`
                let built: OnceCell<(VertexGraph, f64)> = OnceCell::new();
                let r = {
                    let have = self.graph.as_ref();
                    let g = || -> &VertexGraph {
                        have.unwrap_or_else(|| {
                            &built
                                .get_or_init(|| {
                                    let t = Instant::now();
                                    let g = VertexGraph::new(&m.mesh);
                                    (g, t.elapsed().as_secs_f64())
                                })
                                .0
                        })
                    };
                    match p.feature {
                        Feature::SpectralSdf => {
                            // each part its own functionals (as in its own mode), the
                            // channels of both in shared CG blocks
                            let parts = p
                                .feature
                                .parts()
                                .iter()
                                .map(|f| Ok((self.art(Stage::of_feature(*f))?, p.part(*f))))
                                .collect::<Result<Vec<_>>>()?;
                            solve_parts(c, m, &g, &parts, h, p)
                        }
                        _ => solve(c, m, &g, self.art(Stage::of_feature(p.feature))?, h, p),
                    }
                };
                if let Some((g, seconds)) = built.into_inner() {
                    // the solve's own time leaves the graph's out
                    t += std::time::Duration::from_secs_f64(seconds);
                    self.timings.push(Timing {
                        stage: "graph".into(),
                        seconds,
                    });
                    self.graph = Some(g);
                }
                r?
            }
            Stage::Cluster => {
                // why u* may be too flat for K parts, for the error message
                let why = self
                    .artifact(Stage::Sdf)
                    .and_then(|a| SdfMeta::of(a).ok())
                    .filter(|s| s.missed_vertices == m.mesh.n_vertices())
                    .map(|_| "the SDF is constant: every ray missed on this open surface");
                if self.auto {
                    let (art, cached, choice) =
                        cluster_auto(c, m, self.art(Stage::Solve)?, p, why)?;
                    self.k = choice.k;
                    self.k_auto = Some(choice);
                    (art, cached)
                } else {
                    cluster(c, m, self.art(Stage::Solve)?, k, p, why)?
                }
            }
            Stage::Labels => labels(
                c,
                m,
                self.art(Stage::Solve)?,
                self.art(Stage::Cluster)?,
                self.k,
                p,
            )?,
        };
        self.record(stage, art, cached, t);
        Ok(())
    }
}

fn key(stage: Stage, params: serde_json::Value, inputs: Vec<String>) -> StageKey {
    StageKey {
        stage: stage.name(),
        version: stage.version(),
        params,
        inputs,
    }
}

fn field<'a>(a: &'a Artifact, m: &MeshInput, stage: &'static str) -> Result<&'a Field> {
    match &a.payload {
        Payload::Field(f) => Ok(f),
        p => Err(Error::stage(
            &m.source,
            stage,
            format!("expected a field artifact, found {}", p.kind()),
        )),
    }
}

fn curvature_key(m: &MeshInput) -> StageKey {
    key(Stage::Curvature, json!({}), vec![m.digest.clone()])
}

/// Stage `curvature`: per-vertex signed mean curvature H (1 / mesh units).
fn curvature(cache: &Cache, m: &MeshInput) -> Result<(Artifact, bool)> {
    cache.get_or_compute(curvature_key(m), || {
        let h = curvature::mean_curvature(&m.mesh);
        Ok((
            Payload::Field(Field::from_channels(Domain::Vertex, vec!["H".into()], &[h])),
            NoMeta {},
        ))
    })
}

/// The affinity stage's computation (errors named for `stage`): the one place that makes
/// the matrix, for the stage and for [`affinity_again`].
fn affinity_matrix_of(
    m: &MeshInput,
    h: &Artifact,
    sigma: f64,
    stage: &'static str,
) -> Result<affinity_spectra::SymCsr> {
    let hf = field(h, m, stage)?;
    affinity_spectra::affinity_matrix(&m.mesh, hf.channel(0), sigma)
        .map_err(|e| Error::stage(&m.source, stage, e))
}

fn affinity_key(m: &MeshInput, h: &Artifact, sigma: f64) -> StageKey {
    key(
        Stage::Affinity,
        json!({ "sigma": sigma }),
        vec![m.digest.clone(), h.header.digest.clone()],
    )
}

/// Stage `affinity`: the symmetrised affinity Laplacian (2.1)-(2.2).
fn affinity(cache: &Cache, m: &MeshInput, h: &Artifact, sigma: f64) -> Result<(Artifact, bool)> {
    cache.get_or_compute(affinity_key(m, h, sigma), || {
        let l = affinity_matrix_of(m, h, sigma, "affinity")?;
        Ok((
            Payload::Sparse(Sparse {
                n: l.n,
                offsets: l.offsets,
                cols: l.cols,
                vals: l.vals,
            }),
            NoMeta {},
        ))
    })
}

/// Meshes from this many vertices run the spectra stage with the affinity matrix handed
/// over ([`affinity_spectra::smallest_eigenpairs_releasing`]): 1.77M vertices, 163 MB
/// less while the factor and the Lanczos basis are held, and in every later stage.
/// Below, the matrix is lent and kept (no re-read on the benchmark's meshes).
const RELEASE_AFFINITY_FROM: usize = 200_000;

/// The affinity matrix the spectra stage let go of, back for the eigensolver's last step:
/// the cache entry when it holds the payload of digest `digest`, otherwise recomputed
/// from the mesh and the curvature `h` (the stage is a pure function: the same matrix).
/// 1.77M vertices: 0.59 s from the cache entry, 1.14 s recomputed.
fn affinity_again(
    cache: &Cache,
    m: &MeshInput,
    h: &Artifact,
    sigma: f64,
    digest: &str,
) -> Result<affinity_spectra::SymCsr> {
    if let Some(path) = cache.entry_path(&affinity_key(m, h, sigma).key()) {
        if let Ok(a) = Artifact::read(&path) {
            if let (true, Payload::Sparse(s)) = (a.header.digest == digest, a.payload) {
                // the payload the eigensolver checked and factorised, byte for byte (the
                // digest, verified on reading): not checked again
                return Ok(affinity_spectra::SymCsr {
                    n: s.n,
                    offsets: s.offsets,
                    cols: s.cols,
                    vals: s.vals,
                });
            }
        }
    }
    affinity_matrix_of(m, h, sigma, "spectra")
}

/// Stage `spectra`: the `k` smallest non-trivial eigenpairs, vectors scaled to [-1, 1];
/// `ordering`: the factorisation's fill-reducing ordering when computed ahead (the same
/// eigenpairs, see [`affinity_spectra::smallest_eigenpairs_ordered`]). With `again`, the
/// matrix is handed over: the artifact `l` is left without its arrays, and `again` gives
/// the matrix back for the eigensolver's last step
/// ([`affinity_spectra::smallest_eigenpairs_releasing`]; the same eigenpairs); without,
/// the arrays go back into `l`.
fn spectra(
    cache: &Cache,
    m: &MeshInput,
    l: &mut Artifact,
    k: usize,
    ordering: Option<affinity_spectra::FillOrdering>,
    again: Option<&dyn Fn() -> Result<affinity_spectra::SymCsr>>,
) -> Result<(Artifact, bool)> {
    let key = key(
        Stage::Spectra,
        json!({ "k": k }),
        vec![l.header.digest.clone()],
    );
    cache.get_or_compute(key, || {
        let Payload::Sparse(s) = &mut l.payload else {
            return Err(Error::stage(
                &m.source,
                "spectra",
                "needs a sparse matrix artifact",
            ));
        };
        // the matrix takes the artifact's arrays and gives them back below: at 1.77M
        // vertices a copy was 0.16 GB of the stage's peak. A matrix failing its checks
        // keeps them (dropped), and the artifact stays as invalid as it was.
        use std::mem::take;
        let mat = affinity_spectra::SymCsr::new(
            s.n,
            take(&mut s.offsets),
            take(&mut s.cols),
            take(&mut s.vals),
        )
        .map_err(|e| Error::stage(&m.source, "spectra", e))?;
        let e = match again {
            Some(again) => affinity_spectra::smallest_eigenpairs_releasing(mat, k, ordering, again),
            None => {
                let e = affinity_spectra::smallest_eigenpairs_ordered(&mat, k, ordering);
                (s.offsets, s.cols, s.vals) = (mat.offsets, mat.cols, mat.vals);
                e
            }
        };
        let e = e.map_err(|e| Error::stage(&m.source, "spectra", format!("eigenpairs: {e}")))?;
        Ok((
            Payload::Eigen(Eigen {
                values: e.values,
                vectors: e.vectors,
            }),
            SpectraMeta {
                warnings: e.warnings,
            },
        ))
    })
}

/// Stages `sdf` (`domain` = vertex) and `sdf_faces` (face): the shape diameter function
/// at each vertex or face, two fields: raw (mesh units) and normalised (select with
/// [`sdf_field`]); the metadata counts the elements no ray hit.
fn sdf(
    cache: &Cache,
    m: &MeshInput,
    rays: usize,
    cone: f64,
    backend: RayBackend,
    domain: Domain,
) -> Result<(Artifact, bool)> {
    if !backend.available() {
        return Err(Error::Param(crate::params::EMBREE_MISSING.into()));
    }
    let stage = match domain {
        Domain::Vertex => Stage::Sdf,
        Domain::Face => Stage::SdfFaces,
    };
    let key = key(
        stage,
        json!({ "rays": rays, "cone": cone, "backend": backend }),
        vec![m.digest.clone()],
    );
    cache.get_or_compute(key, || {
        let p = sdf::SdfParams {
            rays,
            cone_angle_deg: cone,
            ..Default::default()
        };
        let (raw, normalized, missed) = match backend {
            RayBackend::Bvh => sdf_of(&m.mesh, &sdf::Bvh::new(&m.mesh), &p, domain),
            #[cfg(feature = "embree")]
            RayBackend::Embree => {
                sdf::EmbreeScene::new(&m.mesh).and_then(|s| sdf_of(&m.mesh, &s, &p, domain))
            }
            #[cfg(not(feature = "embree"))]
            RayBackend::Embree => unreachable!("checked by RayBackend::available"),
        }
        .map_err(|e| Error::stage(&m.source, stage.name(), e))?;
        let meta = match domain {
            Domain::Vertex => SdfMeta {
                missed_vertices: missed,
                missed_faces: 0,
            },
            Domain::Face => SdfMeta {
                missed_vertices: 0,
                missed_faces: missed,
            },
        };
        let ch = |value: SdfValue, data: Vec<f64>| {
            Field::from_channels(domain, vec![value.channel_name().into()], &[data])
        };
        Ok((
            Payload::Fields(vec![
                ch(SdfValue::Raw, raw),
                ch(SdfValue::Normalized, normalized),
            ]),
            meta,
        ))
    })
}

/// The SDF of `mesh` at its vertices or faces through one ray caster: (raw, normalised,
/// number of elements no ray hit).
fn sdf_of<T: sdf::Tracer>(
    mesh: &Mesh,
    tracer: &T,
    p: &sdf::SdfParams,
    domain: Domain,
) -> std::result::Result<(Vec<f64>, Vec<f64>, usize), sdf::Error> {
    let count = |m: &[bool]| m.iter().filter(|x| **x).count();
    Ok(match domain {
        Domain::Vertex => {
            let v = sdf::vertex_sdf_with(mesh, tracer, p)?;
            let n = count(&v.missed);
            (v.raw, v.normalized, n)
        }
        Domain::Face => {
            let f = sdf::face_sdf_with(mesh, tracer, p)?;
            let n = count(&f.missed);
            (f.raw, f.normalized, n)
        }
    })
}

/// The non-fatal warnings of a finished request, one line each, prefixed with the mesh:
/// the eigensolver's, rays that missed, fewer eigenvectors than channels asked for.
pub fn warnings(run: &Run) -> Vec<String> {
    let src = &run.mesh.source;
    let mut w = Vec::new();
    if let Some(a) = run.artifact(Stage::Spectra) {
        if let Ok(m) = SpectraMeta::of(a) {
            w.extend(m.warnings.into_iter().map(|x| format!("{src}: {x}")));
        }
        if let Payload::Eigen(e) = &a.payload {
            let d = run.params.part(Feature::Spectral).d();
            if run.params.feature != Feature::Sdf && e.vectors.len() < d {
                w.push(format!(
                    "{src}: only {} non-trivial eigenvectors available, d = {d} requested",
                    e.vectors.len(),
                ));
            }
        }
    }
    for s in [Stage::Sdf, Stage::SdfFaces] {
        if let Some(m) = run.artifact(s).and_then(|a| SdfMeta::of(a).ok()) {
            for (n, what) in [(m.missed_vertices, "vertices"), (m.missed_faces, "faces")] {
                if n > 0 {
                    w.push(format!(
                        "{src}: {n} {what} had no SDF ray hit (values filled from neighbours)"
                    ));
                }
            }
        }
    }
    if let Some(Payload::Labels(l)) = run.artifact(Stage::Labels).map(|a| &a.payload) {
        let n = evaluate::segment_count(&l.labels);
        if n != run.k {
            let why = match run.params.cleanup() {
                Cleanup::None => "--cleanup none keeps the raw clusters",
                Cleanup::Area => "--cleanup area merges only pieces under --min-area; --cleanup k merges down to K",
                Cleanup::K => "fewer distinct clusters than K",
            };
            w.push(format!("{src}: {n} parts for K = {} ({why})", run.k));
        }
    }
    w
}

/// The shape function f (per-vertex channels) from a single feature's artifact: the first
/// `p.d()` eigenvectors of a `spectra` artifact, or the normalised per-vertex SDF.
///
/// # Errors
/// [`Error::Stage`] when the artifact's kind does not match `p.feature`.
pub fn feature_channels(feature: &Artifact, p: &Params) -> Result<Vec<Vec<f64>>> {
    match (&feature.payload, p.feature) {
        (Payload::Eigen(e), Feature::Spectral) => {
            Ok(e.vectors.iter().take(p.d()).cloned().collect())
        }
        (Payload::Fields(_), Feature::Sdf) => Ok(vec![sdf_field(
            feature,
            Domain::Vertex,
            SdfValue::Normalized,
        )?
        .channel(0)
        .to_vec()]),
        (pl, _) => Err(Error::stage(
            "artifact",
            "solve",
            format!(
                "a {} artifact is no shape function of --feature {}",
                pl.kind(),
                show(&p.feature)
            ),
        )),
    }
}

/// The whole shape function f of a request whose feature stages ran: every part's
/// channels ([`feature_channels`]) in order.
///
/// # Errors
/// A feature stage that has not run, or [`feature_channels`]'s.
pub fn shape_function(run: &Run, p: &Params) -> Result<Vec<Vec<f64>>> {
    let mut f = Vec::new();
    for part in p.feature.parts() {
        f.extend(feature_channels(
            run.art(Stage::of_feature(*part))?,
            &p.part(*part),
        )?);
    }
    Ok(f)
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
fn solve<'g>(
    cache: &Cache,
    m: &MeshInput,
    graph: &dyn Fn() -> &'g VertexGraph,
    feature: &Artifact,
    h: Option<&Artifact>,
    p: &Params,
) -> Result<(Artifact, bool)> {
    let mut inputs = vec![m.digest.clone(), feature.header.digest.clone()];
    if let Some(h) = h.filter(|_| p.beta > 0.0) {
        inputs.push(h.header.digest.clone());
    }
    let sp = stage_solve_params(p);
    // `sp` serialises `coupling` only when joint: separate keys are those made before it
    let key = key(
        Stage::Solve,
        json!({ "feature": p.feature, "d": p.d(), "solve": sp }),
        inputs,
    );
    cache.get_or_compute(key, || {
        let f = feature_channels(feature, p)?;
        let bf = match h.filter(|_| p.beta > 0.0) {
            Some(h) => Some(beta_factor(field(h, m, "solve")?.channel(0))),
            None => None,
        };
        let s = smcmr_solve::solve(graph(), &f, &sp, bf.as_deref())
            .map_err(|e| Error::stage(&m.source, "solve", e))?;
        let names = (0..s.u.len()).map(|c| format!("u{c}")).collect();
        Ok((
            Payload::Field(Field::from_channels(Domain::Vertex, names, &s.u)),
            SolveMeta { log: s.log },
        ))
    })
}

/// The solver parameters stage `solve` runs and keys by under `p`: one channel's joint
/// coupling is the separate one (the same functional), so both share a cache entry.
fn stage_solve_params(p: &Params) -> smcmr_solve::SolveParams {
    let mut sp = p.solve_params();
    if p.d() == 1 {
        sp.coupling = smcmr_solve::Coupling::Separate;
    }
    sp
}

/// Stage `solve` of a combined feature: each part `(artifact, params)` minimised with its
/// own functionals as in its own mode, all parts in one [`smcmr_solve::solve_groups`]
/// (their channels share the CG blocks), the u* channels stacked, each named
/// `GROUP:NAME` (`spectral:u0`, ..., `sdf:u0`), with the parts' logs in the same order.
/// The key holds every part's solve parameters and input digest.
fn solve_parts<'g>(
    cache: &Cache,
    m: &MeshInput,
    graph: &dyn Fn() -> &'g VertexGraph,
    parts: &[(&Artifact, Params)],
    h: Option<&Artifact>,
    p: &Params,
) -> Result<(Artifact, bool)> {
    let mut inputs = vec![m.digest.clone()];
    inputs.extend(parts.iter().map(|(a, _)| a.header.digest.clone()));
    if let Some(h) = h.filter(|_| p.beta > 0.0) {
        inputs.push(h.header.digest.clone());
    }
    let sps: Vec<smcmr_solve::SolveParams> =
        parts.iter().map(|(_, pp)| stage_solve_params(pp)).collect();
    let key = key(
        Stage::Solve,
        json!({
            "feature": p.feature,
            "parts": parts
                .iter()
                .zip(&sps)
                .map(|((_, pp), sp)| json!({ "feature": pp.feature, "d": pp.d(), "solve": sp }))
                .collect::<Vec<_>>(),
        }),
        inputs,
    );
    cache.get_or_compute(key, || {
        let fs = parts
            .iter()
            .map(|(a, pp)| feature_channels(a, pp))
            .collect::<Result<Vec<_>>>()?;
        let bf = match h.filter(|_| p.beta > 0.0) {
            Some(h) => Some(beta_factor(field(h, m, "solve")?.channel(0))),
            None => None,
        };
        let groups: Vec<(&[Vec<f64>], &smcmr_solve::SolveParams)> =
            fs.iter().map(|f| f.as_slice()).zip(&sps).collect();
        let solved = smcmr_solve::solve_groups(graph(), &groups, bf.as_deref())
            .map_err(|e| Error::stage(&m.source, "solve", e))?;
        let (mut names, mut channels, mut log) = (Vec::new(), Vec::new(), Vec::new());
        for ((_, pp), s) in parts.iter().zip(solved) {
            for (c, u) in s.u.into_iter().enumerate() {
                names.push(format!("{}:u{c}", show(&pp.feature)));
                channels.push(u);
            }
            log.extend(s.log);
        }
        Ok((
            Payload::Field(Field::from_channels(Domain::Vertex, names, &channels)),
            SolveMeta { log },
        ))
    })
}

/// The channels step 2 clusters: u* itself for a single feature; for a combined one, each
/// group of channels (by the `GROUP:` prefix of its names) scaled to unit total variance
/// (the sum over its channels of the per-vertex variance is 1), the `sdf` group then
/// multiplied by `sqrt(sdf_weight)`, so that its share of every squared distance is
/// `sdf_weight` times the spectral group's. Why: the groups have different units and channel
/// counts (8 eigenvectors in [-1, 1] against one SDF in [0, 1]); unit total variance makes
/// each group weigh the same in k-means' sum of squares whatever its count and scale.
pub fn cluster_channels(u: &Field, p: &Params) -> Vec<Vec<f64>> {
    let mut ch = u.channels();
    if p.feature != Feature::SpectralSdf {
        return ch;
    }
    let group = |name: &str| name.split_once(':').map_or("", |(g, _)| g).to_string();
    let groups: BTreeSet<String> = u.names.iter().map(|n| group(n)).collect();
    for g in groups {
        let idx: Vec<usize> = (0..ch.len()).filter(|&c| group(&u.names[c]) == g).collect();
        let mut total = 0.0;
        for &c in &idx {
            let n = ch[c].len().max(1) as f64;
            let mean = ch[c].iter().sum::<f64>() / n;
            total += ch[c].iter().map(|x| (x - mean) * (x - mean)).sum::<f64>() / n;
        }
        let w = if g == "sdf" { p.sdf_weight.sqrt() } else { 1.0 };
        let scale = if total > 0.0 { w / total.sqrt() } else { w };
        for &c in &idx {
            for x in &mut ch[c] {
                *x *= scale;
            }
        }
    }
    ch
}

/// Stage `cluster`: per-vertex labels from u* (step 2); centroids in the metadata.
fn cluster(
    cache: &Cache,
    m: &MeshInput,
    u: &Artifact,
    k: usize,
    p: &Params,
    why_flat: Option<&str>,
) -> Result<(Artifact, bool)> {
    let method = p.method();
    let mut kp = json!({ "k": k, "method": method, "restarts": p.restarts, "seed": p.seed, "seeds": p.seeds });
    if p.feature == Feature::SpectralSdf {
        kp["sdf_weight"] = json!(p.sdf_weight);
    }
    let key = key(Stage::Cluster, kp, vec![u.header.digest.clone()]);
    cache.get_or_compute(key, || {
        let ch = cluster_channels(field(u, m, "cluster")?, p);
        let c = match method {
            Method::Kmeans => cluster::kmeans(&ch, k, p.restarts, p.seed),
            Method::Dp => {
                if ch.len() != 1 {
                    return Err(Error::stage(
                        &m.source,
                        "cluster",
                        format!("--method dp needs one channel, u* has {}", ch.len()),
                    ));
                }
                cluster::optimal_1d(&ch[0], k)
            }
            Method::Seeded => cluster::seeded(&ch, &p.seeds),
        }
        .map_err(|e| match (e, why_flat) {
            (e @ cluster::Error::TooManyClusters { .. }, Some(why)) => {
                Error::stage(&m.source, "cluster", format!("{e}: {why}"))
            }
            (e, _) => Error::stage(&m.source, "cluster", e),
        })?;
        Ok((
            Payload::Labels(Labels {
                domain: Domain::Vertex,
                labels: c.labels,
            }),
            ClusterMeta {
                centroids: c.centroids,
                inertia: c.inertia,
            },
        ))
    })
}

/// How `-k auto` chose K for one mesh: what records, `-v` and the benchmark tables show.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct KAuto {
    /// The chosen K.
    pub k: usize,
    /// The largest K tried: `k_max`, or fewer when u* has fewer distinct points.
    pub k_max: usize,
    /// lambda (`k_penalty`).
    pub penalty: f64,
    /// The criterion, in words.
    pub criterion: String,
    /// `W(K) / W(1)` for K = 1, 2, ..., `k_max` (k-means cost over the total sum of squares).
    pub cost: Vec<f64>,
    /// `W(K) / W(1) + lambda K` for the same K; the chosen K minimises it over K >= 2.
    pub score: Vec<f64>,
}

/// The criterion of `-k auto`, as records spell it.
pub const K_AUTO_CRITERION: &str =
    "argmin over K = 2..k_max of W(K)/W(1) + k_penalty * K (penalised k-means cost, DP-means: Kulis & Jordan 2012)";

/// Stage `cluster` with `k = "auto"`: the cluster stage for every K in 2..=`k_max` (each
/// its own cache entry, the very entry `-k K` uses, so `-k auto` gives bit for bit the
/// result of `-k K_auto` and warms the cache for any later K), then
/// [`cluster::choose_k`] on their costs; returns the chosen K's artifact and the choice.
/// K stops at the number of distinct points of u* when that is smaller than `k_max`.
fn cluster_auto(
    cache: &Cache,
    m: &MeshInput,
    u: &Artifact,
    p: &Params,
    why_flat: Option<&str>,
) -> Result<(Artifact, bool, KAuto)> {
    let err = |e: cluster::Error| Error::stage(&m.source, "cluster", e);
    let ch = cluster_channels(field(u, m, "cluster")?, p);
    let w1 = cluster::total_inertia(&ch).map_err(err)?;
    let distinct = cluster::points::Points::from_channels(&ch)
        .map_err(err)?
        .distinct_count();
    let top = p.k_max.min(distinct).max(2);
    let mut w = vec![w1];
    let mut arts = Vec::new();
    for k in 2..=top {
        let (a, cached) = cluster(cache, m, u, k, p, why_flat)?;
        w.push(ClusterMeta::of(&a)?.inertia);
        arts.push((a, cached));
    }
    let a = cluster::choose_k(&w, p.k_penalty).map_err(err)?;
    let (art, cached) = arts.swap_remove(a.k - 2);
    Ok((
        art,
        cached,
        KAuto {
            k: a.k,
            k_max: top,
            penalty: p.k_penalty,
            criterion: K_AUTO_CRITERION.into(),
            cost: a.cost,
            score: a.score,
        },
    ))
}

/// Stage `labels`: vertex labels -> per-input-face labels (majority of the triangle's
/// vertices, ties by the nearest centroid), then the crease refinement (`refine =
/// "crease"`), then the clean-up.
fn labels(
    cache: &Cache,
    m: &MeshInput,
    u: &Artifact,
    cl: &Artifact,
    k: usize,
    p: &Params,
) -> Result<(Artifact, bool)> {
    let mut lp = json!({ "cleanup": p.cleanup(), "min_area": p.min_area, "k": k });
    if p.refine == Refine::Crease {
        // only when refining, so the keys of unrefined labels stay what they were; the
        // cycle count is part of the method (entries of an earlier four-cycle build differ)
        lp["refine"] = json!({ "crease": [p.refine_lambda, p.crease_angle], "cycles": cluster::crease_refine::MAX_CYCLES, "band": [cluster::crease_refine::BAND, cluster::crease_refine::BAND_ABOVE_FACES] });
    }
    let key = key(
        Stage::Labels,
        lp,
        vec![
            m.digest.clone(),
            u.header.digest.clone(),
            cl.header.digest.clone(),
        ],
    );
    cache.get_or_compute(key, || {
        let err = |e: cluster::Error| Error::stage(&m.source, "labels", e);
        let ch = cluster_channels(field(u, m, "labels")?, p);
        let Payload::Labels(vl) = &cl.payload else {
            return Err(Error::stage(
                &m.source,
                "labels",
                "expected a labels artifact",
            ));
        };
        let centroids = ClusterMeta::of(cl)?.centroids;
        // per input face (polygons of the file), then the clean-up on those
        let faces = cluster::face_labels(&m.mesh, &vl.labels, &ch, &centroids).map_err(err)?;
        let (faces, refined) = match p.refine {
            Refine::None => (faces, None),
            Refine::Crease => {
                let r = cluster::crease_refine(
                    &m.mesh,
                    &faces,
                    &ch,
                    &centroids,
                    p.refine_lambda,
                    p.crease_angle.to_radians(),
                )
                .map_err(err)?;
                let stats = RefineStats {
                    energy_before: r.energy_before,
                    energy_after: r.energy_after,
                    changed: r.changed,
                    cycles: r.cycles,
                };
                (r.labels, Some(stats))
            }
        };
        let faces = match p.cleanup() {
            Cleanup::None => faces,
            Cleanup::Area => cluster::cleanup(&m.mesh, &faces, p.min_area, None).map_err(err)?,
            Cleanup::K => cluster::cleanup(&m.mesh, &faces, p.min_area, Some(k)).map_err(err)?,
        };
        let segments = evaluate::segment_count(&faces);
        Ok((
            Payload::Labels(Labels {
                domain: Domain::Face,
                labels: faces,
            }),
            LabelsMeta { segments, refined },
        ))
    })
}

/// Reads an artifact file given on the command line.
///
/// # Errors
/// [`Error::Artifact`] naming the file (unreadable, truncated, altered).
pub fn read_artifact(path: &Path) -> Result<Artifact> {
    Ok(Artifact::read(path)?)
}

/// What a [`StageRequest`] gives: the target's artifact, the warnings, the timings and,
/// with `k = "auto"`, how K was chosen.
pub type StageOutput = (Artifact, Vec<String>, Vec<Timing>, Option<KAuto>);

/// A stage subcommand's request: the target stage, the upstream artifacts given as
/// files, and the parameters the user set explicitly. Resolves the graph, refuses
/// parameters the request would not read, and computes the target.
pub struct StageRequest<'a> {
    /// The stage to produce.
    pub target: Stage,
    /// Upstream artifacts given as files.
    pub given: Vec<(Stage, PathBuf)>,
    /// Names of the parameters set explicitly (checked with [`check_applicable`]).
    pub set: Vec<&'a str>,
}

impl StageRequest<'_> {
    /// Runs the request on `mesh`: the target's artifact, the warnings, the timings and,
    /// with `k = "auto"`, how K was chosen.
    ///
    /// # Errors
    /// A given artifact that does not fit ([`Run::give`]), a parameter the request would
    /// not read ([`check_applicable`]), or the first failing stage.
    pub fn run(
        &self,
        cache: &Cache,
        mesh: &MeshInput,
        params: &Params,
        on_stage: Option<OnStage>,
    ) -> Result<StageOutput> {
        params.validate()?;
        let k = params.k_for(None, crate::params::DEFAULT_K)?;
        let mut run = Run::new(cache, mesh, params, k);
        if let Some(f) = on_stage {
            run = run.observe(f);
        }
        for (s, p) in &self.given {
            run.give(*s, read_artifact(p)?, p)?;
        }
        let stages = needed(self.target, params, &run.given_stages());
        check_applicable(&self.set, &stages, params, flag)?;
        run.get(self.target)?;
        let art = run.art(self.target)?.clone();
        Ok((
            art,
            warnings(&run),
            run.timings().to_vec(),
            run.k_auto().cloned(),
        ))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::params::SchemeName;

    #[test]
    fn the_mesh_digest_is_the_one_of_one_update_per_number() {
        // the pieces change how the bytes reach the hasher, not the digest: cache keys made
        // before stay valid (the embedded mesh is about 100 KiB of numbers: two pieces)
        let (mesh, _) = embedded_mesh();
        let m = &mesh.mesh;
        let mut h = blake3::Hasher::new();
        h.update(b"smcmr mesh v1\0");
        h.update(&(m.vertices.len() as u64).to_le_bytes());
        for v in &m.vertices {
            for c in v {
                h.update(&c.to_le_bytes());
            }
        }
        h.update(&(m.triangles.len() as u64).to_le_bytes());
        for (t, s) in m.triangles.iter().zip(&m.source_face) {
            for i in t {
                h.update(&i.to_le_bytes());
            }
            h.update(&s.to_le_bytes());
        }
        h.update(&(m.n_input_faces as u64).to_le_bytes());
        assert!(m.vertices.len() * 24 + m.triangles.len() * 16 > DIGEST_PIECE);
        assert_eq!(mesh_digest(m), h.finalize().to_hex().to_string());
        assert_eq!(mesh.digest, mesh_digest(m));
    }

    /// The vertex graph is built only for a solve that is computed: a run whose u* comes
    /// from the cache (another K) times no `graph`, and its labels are those of a run
    /// without a cache.
    #[test]
    fn a_cached_solve_builds_no_graph() {
        let (mesh, _) = embedded_mesh();
        let dir = std::env::temp_dir().join(format!("smcmr-lazy-graph-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        let cache = Cache::new(Some(&dir)).unwrap();
        let p = Params {
            feature: Feature::Sdf,
            ..Params::default()
        };
        let stages = |run: &Run| -> Vec<String> {
            let mut v: Vec<String> = run.timings().iter().map(|t| t.stage.clone()).collect();
            v.sort();
            v
        };
        let mut first = Run::new(&cache, &mesh, &p, 3);
        first.get(Stage::Labels).unwrap();
        assert!(stages(&first).contains(&"graph".to_string()));
        let mut again = Run::new(&cache, &mesh, &p, 4);
        let labels = again.get(Stage::Labels).unwrap().clone();
        assert!(
            !stages(&again).contains(&"graph".to_string()),
            "{:?}",
            stages(&again)
        );
        let uncached = Cache::new(None).unwrap();
        let mut fresh = Run::new(&uncached, &mesh, &p, 4);
        assert_eq!(fresh.get(Stage::Labels).unwrap().payload, labels.payload);
        assert!(stages(&fresh).contains(&"graph".to_string()));
        let _ = std::fs::remove_dir_all(&dir);
    }

    #[test]
    fn sdf_beside_the_spectral_chain_gives_the_sequential_artifacts() {
        // the combined feature: sdf runs beside curvature -> affinity -> spectra; each
        // stage is reported once and its artifact is the one a run of that stage alone
        // computes
        let (mesh, _) = embedded_mesh();
        let cache = Cache::new(None).unwrap();
        let p = Params {
            feature: Feature::SpectralSdf,
            ..Params::default()
        };
        let mut cache = cache;
        cache.exclusive = true;
        let seen = std::sync::Mutex::new(Vec::new());
        let f = |d: &StageDone| seen.lock().unwrap().push(d.stage.to_string());
        let mut run = Run::new(&cache, &mesh, &p, 4).observe(&f);
        run.get(Stage::Solve).unwrap();
        let mut names = seen.lock().unwrap().clone();
        names.sort();
        assert_eq!(
            names,
            ["affinity", "curvature", "sdf", "solve", "spectra"].map(String::from)
        );
        let mut timed: Vec<String> = run.timings().iter().map(|t| t.stage.clone()).collect();
        timed.sort();
        assert_eq!(
            timed,
            ["affinity", "curvature", "graph", "sdf", "solve", "spectra"].map(String::from)
        );
        for stage in [Stage::Sdf, Stage::Spectra] {
            let mut alone = Run::new(&cache, &mesh, &p, 4);
            assert_eq!(
                run.artifact(stage),
                Some(alone.get(stage).unwrap()),
                "{}",
                stage.name()
            );
        }
    }

    #[test]
    fn the_ordering_beside_the_chain_gives_the_sequential_eigenpairs() {
        // a mesh large enough for the nested-dissection ordering: with an exclusive cache
        // and nothing cached, the ordering is computed beside curvature -> affinity and
        // handed to the eigensolver; the eigenpairs are those of the run in order, whose
        // eigensolver orders the matrix itself
        let mesh = curvature::shapes::torus(3.0, 1.0, 500, 401).unwrap();
        assert!(mesh.n_vertices() >= affinity_spectra::NESTED_DISSECTION_FROM_ROWS);
        let m = MeshInput::new("torus", "torus", mesh);
        let p = Params {
            feature: Feature::Spectral,
            ..Params::default()
        };
        let dir = std::env::temp_dir().join(format!("smcmr-ordering-{}", std::process::id()));
        let mut cache = Cache::new(Some(&dir)).unwrap();
        cache.exclusive = true;
        let timed = |run: &Run| run.timings().iter().any(|t| t.stage == "ordering");
        let mut ahead = Run::new(&cache, &m, &p, 4);
        let eig = ahead.get(Stage::Spectra).unwrap().clone();
        assert!(timed(&ahead), "the ordering was not computed ahead");
        let meta = SpectraMeta::of(&eig).unwrap();
        assert!(meta.warnings.is_empty(), "{:?}", meta.warnings);
        let plain = Cache::new(None).unwrap();
        let mut in_order = Run::new(&plain, &m, &p, 4);
        assert_eq!(in_order.get(Stage::Spectra).unwrap(), &eig);
        assert!(!timed(&in_order));
        // the chain cached: read back in order, no ordering spent
        let mut again = Run::new(&cache, &m, &p, 4);
        assert_eq!(again.get(Stage::Spectra).unwrap(), &eig);
        assert!(!timed(&again));
        std::fs::remove_dir_all(&dir).ok();
    }

    #[test]
    fn a_failing_side_of_the_parallel_upstream_is_the_error() {
        // the SDF side fails (no Embree in this build), the spectral chain succeeds: the
        // run reports the SDF's error, as the sequential order would
        if RayBackend::Embree.available() {
            eprintln!("skipped: this build has Embree, so its SDF side cannot fail");
            return;
        }
        let (mesh, _) = embedded_mesh();
        let mut cache = Cache::new(None).unwrap();
        cache.exclusive = true;
        let p = Params {
            feature: Feature::SpectralSdf,
            ray_backend: RayBackend::Embree,
            ..Params::default()
        };
        let mut run = Run::new(&cache, &mesh, &p, 4);
        let err = run.get(Stage::Solve).unwrap_err().to_string();
        assert!(err.contains("embree"), "{err}");
        assert!(run.artifact(Stage::Sdf).is_none());
        assert!(run.artifact(Stage::Spectra).is_some());
    }

    /// The large-mesh path (the affinity handed over and got back, here forced on the
    /// embedded mesh) gives the lent path's eigenpairs bit for bit, with the matrix back
    /// from the cache entry or, without one, recomputed; a cache entry with another
    /// payload is not used.
    #[test]
    fn spectra_with_the_affinity_handed_over_gives_the_same_eigenpairs() {
        let (mesh, _) = embedded_mesh();
        let dir = std::env::temp_dir().join(format!("smcmr-spectra-again-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        for cache in [Cache::new(None).unwrap(), Cache::new(Some(&dir)).unwrap()] {
            let sigma = Params::default().affinity_sigma;
            let (h, _) = curvature(&cache, &mesh).unwrap();
            let (aff, _) = affinity(&cache, &mesh, &h, sigma).unwrap();
            let lent = {
                let mut a = aff.clone();
                let (e, _) =
                    spectra(&Cache::new(None).unwrap(), &mesh, &mut a, 6, None, None).unwrap();
                assert_eq!(a, aff);
                e
            };
            let back = affinity_again(&cache, &mesh, &h, sigma, &aff.header.digest).unwrap();
            let Payload::Sparse(s) = &aff.payload else {
                panic!("affinity is not sparse")
            };
            assert_eq!(
                (&back.offsets, &back.cols, &back.vals),
                (&s.offsets, &s.cols, &s.vals)
            );
            let again = || affinity_again(&cache, &mesh, &h, sigma, &aff.header.digest);
            let mut a = aff.clone();
            let (handed, _) = spectra(
                &Cache::new(None).unwrap(),
                &mesh,
                &mut a,
                6,
                None,
                Some(&again),
            )
            .unwrap();
            assert_eq!(handed.payload, lent.payload);
            // the artifact gave its arrays away
            let Payload::Sparse(s) = &a.payload else {
                panic!("affinity is not sparse")
            };
            assert!(s.vals.is_empty());
        }
        // a damaged entry under the key (another digest) is passed over: recomputed
        let cache = Cache::new(Some(&dir)).unwrap();
        let (h, _) = curvature(&cache, &mesh).unwrap();
        let (aff, cached) = affinity(&cache, &mesh, &h, 0.37).unwrap();
        assert!(!cached);
        let back = affinity_again(&cache, &mesh, &h, 0.37, "not the digest").unwrap();
        let Payload::Sparse(s) = &aff.payload else {
            panic!("affinity is not sparse")
        };
        assert_eq!(back.vals, s.vals);
        let _ = std::fs::remove_dir_all(&dir);
    }

    #[test]
    fn spectra_hands_the_affinity_arrays_back() {
        // the eigensolver takes the affinity artifact's arrays without copying: afterwards
        // the artifact must be whole again, computed or given, and an invalid one refused
        let (mesh, _) = embedded_mesh();
        let cache = Cache::new(None).unwrap();
        let p = Params {
            feature: Feature::Spectral,
            ..Params::default()
        };
        let mut run = Run::new(&cache, &mesh, &p, 4);
        let before = run.get(Stage::Affinity).unwrap().clone();
        let eig = run.get(Stage::Spectra).unwrap().clone();
        assert_eq!(run.artifact(Stage::Affinity), Some(&before));
        let Payload::Eigen(e) = &eig.payload else {
            panic!("spectra is not an eigen artifact")
        };
        assert_eq!(e.values.len(), p.eigs());

        let dir = std::env::temp_dir().join(format!("smcmr-spectra-give-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("affinity.art");
        let mut given = Run::new(&cache, &mesh, &p, 4);
        given.give(Stage::Affinity, before.clone(), &path).unwrap();
        assert_eq!(given.get(Stage::Spectra).unwrap(), &eig);
        assert_eq!(given.artifact(Stage::Affinity), Some(&before));

        // a non-symmetric matrix under a valid header: the stage's one-line error
        let mut bad = before.clone();
        if let Payload::Sparse(s) = &mut bad.payload {
            let p = s.offsets[0] + 1;
            s.vals[p] += 1.0;
        }
        let mut broken = Run::new(&cache, &mesh, &p, 4);
        broken.give(Stage::Affinity, bad, &path).unwrap();
        let err = broken.get(Stage::Spectra).unwrap_err().to_string();
        assert!(
            err.contains("spectra") && err.contains("transpose"),
            "{err}"
        );
        let _ = std::fs::remove_dir_all(&dir);
    }

    #[test]
    fn needed_follows_the_graph_and_stops_at_given_stages() {
        let p = Params {
            feature: Feature::Spectral,
            ..Params::default()
        };
        assert_eq!(
            needed(Stage::Labels, &p, &[]),
            vec![
                Stage::Curvature,
                Stage::Affinity,
                Stage::Spectra,
                Stage::Solve,
                Stage::Cluster,
                Stage::Labels
            ]
        );
        let sdf = Params {
            feature: Feature::Sdf,
            ..Params::default()
        };
        assert_eq!(
            needed(Stage::Labels, &sdf, &[]),
            vec![Stage::Sdf, Stage::Solve, Stage::Cluster, Stage::Labels]
        );
        let beta = Params {
            beta: 0.5,
            ..sdf.clone()
        };
        assert_eq!(
            needed(Stage::Solve, &beta, &[]),
            vec![Stage::Curvature, Stage::Sdf, Stage::Solve]
        );
        assert_eq!(
            needed(Stage::Spectra, &p, &[Stage::Affinity]),
            vec![Stage::Spectra]
        );
        assert_eq!(
            needed(Stage::Cluster, &p, &[Stage::Solve]),
            vec![Stage::Cluster]
        );
        // the combination needs both feature stages, never the per-face SDF
        assert_eq!(
            needed(Stage::Solve, &Params::default(), &[]),
            vec![
                Stage::Curvature,
                Stage::Affinity,
                Stage::Spectra,
                Stage::Sdf,
                Stage::Solve
            ]
        );
    }

    #[test]
    fn every_stage_comes_after_its_upstream_in_all() {
        for p in [
            Params::default(),
            Params {
                feature: Feature::Sdf,
                beta: 1.0,
                ..Params::default()
            },
        ] {
            for (i, s) in Stage::ALL.iter().enumerate() {
                for u in s.upstream(&p) {
                    let j = Stage::ALL.iter().position(|x| *x == u).unwrap();
                    assert!(j < i, "{u:?} must come before {s:?}");
                }
            }
        }
    }

    #[test]
    fn every_parameter_is_read_by_some_stage_in_some_mode() {
        let modes = [
            Params::default(),
            Params {
                feature: Feature::Sdf,
                scheme: SchemeName::Pfb,
                method: Some(Method::Seeded),
                ..Params::default()
            },
            Params {
                k: Some(KChoice::Auto),
                ..Params::default()
            },
        ];
        for n in crate::params::NAMES {
            assert!(
                modes
                    .iter()
                    .any(|p| Stage::ALL.iter().any(|s| s.reads(p).contains(n))),
                "no stage reads {n}"
            );
        }
    }

    #[test]
    fn inapplicable_parameters_are_refused_with_the_reason() {
        let p = Params {
            feature: Feature::Spectral,
            ..Params::default()
        };
        let all = needed(Stage::Labels, &p, &[]);
        assert!(check_applicable(&["p", "k", "eigs"], &all, &p, flag).is_ok());
        let e = check_applicable(&["rays"], &all, &p, flag)
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("--rays has no effect here") && e.contains("sdf"),
            "{e}"
        );
        let e = check_applicable(&["seeds"], &all, &p, flag)
            .unwrap_err()
            .to_string();
        assert!(e.contains("--method seeded only"), "{e}");
        let e = check_applicable(&["max_iter"], &all, &p, flag)
            .unwrap_err()
            .to_string();
        assert!(e.contains("--scheme pfb and exact only"), "{e}");
        let e = check_applicable(&["k_max"], &all, &p, flag)
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("--k-max has no effect here: it is read by -k auto only"),
            "{e}"
        );
        let auto = Params {
            k: Some(KChoice::Auto),
            ..p.clone()
        };
        assert!(check_applicable(&["k_max", "k_penalty"], &all, &auto, flag).is_ok());
        // cluster from a given u*: nothing of step 1 applies
        let only = needed(Stage::Cluster, &p, &[Stage::Solve]);
        let e = check_applicable(&["alpha"], &only, &p, flag)
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("--alpha has no effect here") && e.contains("solve"),
            "{e}"
        );
        let sdf = Params {
            feature: Feature::Sdf,
            ..Params::default()
        };
        let all = needed(Stage::Labels, &sdf, &[]);
        let e = check_applicable(&["d"], &all, &sdf, flag)
            .unwrap_err()
            .to_string();
        assert!(e.contains("-d has no effect here"), "{e}");
        // one SDF channel: nothing to couple; the spectral modes read --coupling
        let e = check_applicable(&["coupling"], &all, &sdf, flag)
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("--coupling has no effect here") && e.contains("one channel"),
            "{e}"
        );
        for f in [Feature::Spectral, Feature::SpectralSdf] {
            let q = Params {
                feature: f,
                ..Params::default()
            };
            assert!(Stage::Solve.reads(&q).contains(&"coupling"));
        }
        let e = check_applicable(&["restarts"], &all, &sdf, flag)
            .unwrap_err()
            .to_string();
        assert!(e.contains("k-means only, and --method is dp"), "{e}");
    }
}
