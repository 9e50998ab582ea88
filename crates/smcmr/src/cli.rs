//! Argument parsing and the subcommands. Each subcommand is a few lines over the library
//! crates; the stage graph lives in `pipeline::stages`.

use artifact::{export, Artifact, Domain, Payload};
use clap::{Args, Parser, Subcommand, ValueEnum};
use pipeline::params::{Cleanup, Feature, Method, Params, RayBackend, SchemeName};
use pipeline::segment::{self, Outputs};
use pipeline::stages::{self, MeshInput};
use pipeline::{manifest, Cache};
use std::path::{Path, PathBuf};
use std::time::Instant;

/// Partition triangle meshes into meaningful parts (SMCMR variational segmentation).
#[derive(Parser, Debug)]
#[command(name = "smcmr", version, about, long_about = None, propagate_version = true)]
pub struct Cli {
    /// More logging on stderr (-v: per-stage lines and cache counts, -vv: solver logs).
    #[arg(short, long, action = clap::ArgAction::Count, global = true)]
    verbose: u8,
    /// No progress or warnings on stderr; errors only.
    #[arg(short, long, global = true, conflicts_with = "verbose")]
    quiet: bool,
    /// Worker threads (default: all cores).
    #[arg(long, global = true)]
    threads: Option<usize>,
    #[command(subcommand)]
    cmd: Cmd,
}

#[derive(Subcommand, Debug)]
enum Cmd {
    /// Segment meshes (the embedded snowman when none is given): .seg, labels, PLY, VTK, PNG, JSON.
    Segment(SegmentArgs),
    /// Print a mesh's validation report (counts, bounding box, area, defects).
    Info(InfoArgs),
    /// Per-vertex mean curvature H (cotangent Laplace-Beltrami) as an artifact.
    Curvature(StageIo),
    /// The curvature-weighted affinity matrix, eq. (2.1)-(2.2), as an artifact.
    Affinity(AffinityArgs),
    /// The k smallest non-trivial eigenpairs of the affinity matrix as an artifact.
    Spectra(SpectraArgs),
    /// Shape diameter function (per vertex and per face) as an artifact.
    Sdf(SdfArgs),
    /// Step 1: the SMCMR minimiser u* of each channel of f, as an artifact.
    Solve(SolveArgs),
    /// Step 2: cluster u* into K parts; writes a labels artifact and optionally a .seg.
    Cluster(ClusterArgs),
    /// Score a segmentation against human segmentations (Princeton benchmark metrics).
    Evaluate(EvaluateArgs),
    /// Run the Princeton benchmark protocol (K = k_mode per mesh) and write tables.
    Psb(PsbArgs),
    /// Write an artifact as a plain array: .npy, .csv, or .mtx for matrices.
    Export(ExportArgs),
    /// Run an experiment manifest (TOML): meshes in parallel, cached stages, tables, report.
    Run(RunArgs),
    /// Show each target of a manifest as fresh, stale or missing, without running anything.
    Status(StatusArgs),
    /// Remove cache entries no given manifest references (or all with --all).
    Clean(CleanArgs),
    /// Merge the finished rows of a manifest's shards into tables and report.md.
    Report(StatusArgs),
}

#[derive(Args, Debug)]
struct RunArgs {
    /// The manifest (TOML), e.g. pipelines/demo.toml.
    manifest: PathBuf,
    /// Run only shard I of N (0 <= I < N) of the work items, e.g. 0/4.
    #[arg(long)]
    shard: Option<String>,
}

#[derive(Args, Debug)]
struct StatusArgs {
    /// The manifest (TOML).
    manifest: PathBuf,
}

#[derive(Args, Debug)]
struct CleanArgs {
    /// Manifests whose cache entries are kept (their cache folders are cleaned).
    manifests: Vec<PathBuf>,
    /// Cache folder to clean (default: the manifests' own).
    #[arg(long)]
    cache: Option<PathBuf>,
    /// Remove every entry.
    #[arg(long)]
    all: bool,
}

#[derive(Args, Debug)]
struct InfoArgs {
    /// Mesh file (.off, .obj, .ply).
    mesh: PathBuf,
    /// Print the report as JSON.
    #[arg(long)]
    json: bool,
}

#[derive(Args, Debug)]
struct StageIo {
    /// Mesh file (.off, .obj, .ply).
    mesh: PathBuf,
    /// Output artifact.
    #[arg(short, long)]
    out: PathBuf,
}

#[derive(Args, Debug)]
struct AffinityArgs {
    #[command(flatten)]
    io: StageIo,
    /// sigma of the affinity weights (2.2), in (0, 1].
    #[arg(long, default_value_t = 0.5)]
    sigma: f64,
    /// Use this curvature artifact instead of computing it.
    #[arg(long)]
    curvature: Option<PathBuf>,
}

#[derive(Args, Debug)]
struct SpectraArgs {
    #[command(flatten)]
    io: StageIo,
    /// Number of non-trivial eigenpairs.
    #[arg(short, default_value_t = 15)]
    k: usize,
    /// sigma of the affinity weights (2.2), in (0, 1].
    #[arg(long, default_value_t = 0.5)]
    sigma: f64,
    /// Use this curvature artifact instead of computing it.
    #[arg(long)]
    curvature: Option<PathBuf>,
    /// Use this affinity artifact instead of computing it.
    #[arg(long)]
    affinity: Option<PathBuf>,
}

#[derive(Args, Debug)]
struct SdfArgs {
    #[command(flatten)]
    io: StageIo,
    /// Rays per cone.
    #[arg(long, default_value_t = 30)]
    rays: usize,
    /// Cone opening angle, degrees.
    #[arg(long, default_value_t = 120.0)]
    cone: f64,
    /// Ray caster: bvh (built in) or embree (builds with `--features embree` only).
    #[arg(long, value_enum, default_value = "bvh")]
    ray_backend: RayBackendArg,
}

#[derive(Args, Debug)]
struct SolveArgs {
    #[command(flatten)]
    io: StageIo,
    /// Eigenpairs artifact (spectral mode).
    #[arg(long, conflicts_with = "sdf")]
    spectra: Option<PathBuf>,
    /// SDF artifact (SDF mode).
    #[arg(long)]
    sdf: Option<PathBuf>,
    #[command(flatten)]
    p: ParamArgs,
}

#[derive(Args, Debug)]
struct ClusterArgs {
    #[command(flatten)]
    io: StageIo,
    /// u* artifact from `smcmr solve`.
    #[arg(long)]
    u: PathBuf,
    /// Also write the per-input-face labels as a .seg file.
    #[arg(long)]
    seg: Option<PathBuf>,
    #[command(flatten)]
    p: ParamArgs,
}

#[derive(Clone, Copy, Debug, ValueEnum)]
enum FeatureArg {
    Spectral,
    Sdf,
}
#[derive(Clone, Copy, Debug, ValueEnum)]
enum MethodArg {
    Kmeans,
    Dp,
    Seeded,
}
#[derive(Clone, Copy, Debug, ValueEnum)]
enum RayBackendArg {
    Bvh,
    Embree,
}
impl From<RayBackendArg> for RayBackend {
    fn from(a: RayBackendArg) -> Self {
        match a {
            RayBackendArg::Bvh => RayBackend::Bvh,
            RayBackendArg::Embree => RayBackend::Embree,
        }
    }
}
#[derive(Clone, Copy, Debug, ValueEnum)]
enum CleanupArg {
    None,
    Area,
    K,
}
#[derive(Clone, Copy, Debug, ValueEnum)]
enum SchemeArg {
    Irls,
    Pfb,
    Exact,
}

/// Every segmentation parameter; defaults are the benchmark-chosen ones.
#[derive(Args, Debug)]
struct ParamArgs {
    /// Shape function f.
    #[arg(long, value_enum, default_value = "spectral")]
    feature: FeatureArg,
    /// Number of parts K [default: 4; 3 for the embedded mesh].
    #[arg(short)]
    k: Option<usize>,
    /// Spectral channels d (eigenvectors used by step 1) [default: 8].
    #[arg(short)]
    d: Option<usize>,
    /// Eigenpairs computed.
    #[arg(long, default_value_t = 15)]
    eigs: usize,
    /// sigma of the affinity weights (2.2), in (0, 1].
    #[arg(long, default_value_t = 0.5)]
    affinity_sigma: f64,
    /// SDF rays per cone.
    #[arg(long, default_value_t = 30)]
    rays: usize,
    /// SDF cone angle, degrees.
    #[arg(long, default_value_t = 120.0)]
    cone: f64,
    /// SDF ray caster: bvh (built in) or embree (builds with `--features embree` only).
    #[arg(long, value_enum, default_value = "bvh")]
    ray_backend: RayBackendArg,
    /// Exponent p of phi(t) = t^p, in (0, 2] (p < 1 induces sparse gradients).
    #[arg(long, default_value_t = 0.8)]
    p: f64,
    /// Length regulariser alpha [default: 10 for spectral, 1 for sdf].
    #[arg(long)]
    alpha: Option<f64>,
    /// Smooth regulariser beta (0: piecewise constant; >0: adaptive beta(x)).
    #[arg(long, default_value_t = 0.0)]
    beta: f64,
    /// sigma of the boundary weights (4.15), in units of the mean squared neighbour difference of f.
    #[arg(long, default_value_t = 10.0)]
    sigma: f64,
    /// Relative-change stopping tolerance.
    #[arg(long, default_value_t = 1e-4)]
    tol: f64,
    /// Iteration cap (PFB and exact schemes).
    #[arg(long, default_value_t = 200)]
    max_iter: usize,
    /// Minimisation scheme: irls (early-stopped lagged diffusivity, default), pfb (the paper's 4.14), exact.
    #[arg(long, value_enum, default_value = "irls")]
    scheme: SchemeArg,
    /// IRLS outer iterations.
    #[arg(long, default_value_t = 3)]
    outer: usize,
    /// IRLS conjugate-gradient steps per outer iteration.
    #[arg(long, default_value_t = 100)]
    cg_max: usize,
    /// Clustering [default: kmeans for spectral, dp for sdf].
    #[arg(long, value_enum)]
    method: Option<MethodArg>,
    /// k-means restarts.
    #[arg(long, default_value_t = 4)]
    restarts: usize,
    /// Random seed (k-means++).
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Seed vertices for --method seeded, one per part (comma-separated).
    #[arg(long, value_delimiter = ',')]
    seeds: Vec<usize>,
    /// Clean-up: none (raw clusters), area (merge pieces under --min-area), k (then merge down to K) [default: area for spectral, k for sdf].
    #[arg(long, value_enum)]
    cleanup: Option<CleanupArg>,
    /// Minimum piece area for the clean-up, fraction of the surface area.
    #[arg(long, default_value_t = 0.01)]
    min_area: f64,
}

impl ParamArgs {
    fn params(&self) -> Result<Params, String> {
        let p = Params {
            feature: match self.feature {
                FeatureArg::Spectral => Feature::Spectral,
                FeatureArg::Sdf => Feature::Sdf,
            },
            k: self.k,
            d: self.d,
            eigs: self.eigs,
            affinity_sigma: self.affinity_sigma,
            rays: self.rays,
            cone: self.cone,
            ray_backend: self.ray_backend.into(),
            p: self.p,
            alpha: self.alpha,
            beta: self.beta,
            sigma: self.sigma,
            tol: self.tol,
            max_iter: self.max_iter,
            scheme: match self.scheme {
                SchemeArg::Irls => SchemeName::Irls,
                SchemeArg::Pfb => SchemeName::Pfb,
                SchemeArg::Exact => SchemeName::Exact,
            },
            outer: self.outer,
            cg_max: self.cg_max,
            method: self.method.map(|m| match m {
                MethodArg::Kmeans => Method::Kmeans,
                MethodArg::Dp => Method::Dp,
                MethodArg::Seeded => Method::Seeded,
            }),
            restarts: self.restarts,
            seed: self.seed,
            seeds: self.seeds.clone(),
            cleanup: self.cleanup.map(|c| match c {
                CleanupArg::None => Cleanup::None,
                CleanupArg::Area => Cleanup::Area,
                CleanupArg::K => Cleanup::K,
            }),
            min_area: self.min_area,
        };
        p.validate()?;
        Ok(p)
    }
}

#[derive(Args, Debug)]
struct SegmentArgs {
    /// Mesh files (.off, .obj, .ply); none: the embedded snowman.
    meshes: Vec<PathBuf>,
    /// Output directory.
    #[arg(short, long, default_value = "out")]
    out: PathBuf,
    /// Cache directory for stage artifacts (eigenvectors, SDF, ...) shared across runs.
    #[arg(long)]
    cache: Option<PathBuf>,
    /// Write only the .seg files (no PLY, VTK, PNG, JSON).
    #[arg(long)]
    seg_only: bool,
    #[command(flatten)]
    p: ParamArgs,
}

#[derive(Args, Debug)]
struct EvaluateArgs {
    /// The segmentation to score (.seg, one label per face).
    seg: PathBuf,
    /// Human segmentations: .seg files or folders of them.
    #[arg(long, required = true, num_args = 1..)]
    human: Vec<PathBuf>,
    /// The mesh the labels refer to (needed for areas and cut distances).
    #[arg(long)]
    mesh: PathBuf,
    /// Print JSON.
    #[arg(long)]
    json: bool,
}

#[derive(Args, Debug)]
struct PsbArgs {
    /// Benchmark folder (off/, seg/, meshes.tsv) [default: $SMCMR_PSB, else ../shared/psb unpacked].
    #[arg(long)]
    psb: Option<PathBuf>,
    /// Mesh ids (comma-separated); default: all in meshes.tsv.
    #[arg(long, value_delimiter = ',')]
    ids: Vec<u32>,
    /// Only ids with id % M == R, given as R/M (e.g. 1/4).
    #[arg(long)]
    subset: Option<String>,
    /// Use this K for every mesh instead of k_mode.
    #[arg(long)]
    fixed_k: Option<usize>,
    /// Output directory (tables, per-mesh outputs).
    #[arg(short, long, default_value = "results/psb")]
    out: PathBuf,
    /// Cache directory for stage artifacts.
    #[arg(long)]
    cache: Option<PathBuf>,
    /// Write every per-mesh output (PLY, VTK, PNG, JSON), not just .seg.
    #[arg(long)]
    all_outputs: bool,
    /// Skip scoring (time the segmentation alone).
    #[arg(long)]
    no_eval: bool,
    #[command(flatten)]
    p: ParamArgs,
}

#[derive(Args, Debug)]
struct ExportArgs {
    /// The artifact.
    artifact: PathBuf,
    /// Output file: .npy, .csv, or .mtx (matrices).
    #[arg(short, long)]
    out: PathBuf,
    /// Which field of a multi-field artifact (SDF: raw [per face, mesh units], normalized, vertex, vertex-normalized).
    #[arg(long)]
    field: Option<String>,
}

struct Log {
    verbose: u8,
    quiet: bool,
}

impl Log {
    fn info(&self, s: &str) {
        if !self.quiet {
            eprintln!("{s}");
        }
    }
    fn v(&self, s: &str) {
        if self.verbose > 0 {
            eprintln!("{s}");
        }
    }
}

/// Runs the parsed command line.
///
/// # Errors
/// A one-line message.
pub fn run(cli: Cli) -> Result<(), String> {
    if let Some(t) = cli.threads {
        if t == 0 {
            return Err("--threads must be >= 1".into());
        }
        rayon::ThreadPoolBuilder::new()
            .num_threads(t)
            .build_global()
            .map_err(|e| e.to_string())?;
    }
    let log = Log {
        verbose: cli.verbose,
        quiet: cli.quiet,
    };
    match cli.cmd {
        Cmd::Info(a) => info(a),
        Cmd::Curvature(a) => {
            let m = stages::load_mesh(&a.mesh)?;
            let h = stages::curvature(&Cache::default(), &m)?;
            write_art(&h, &a.out, &log)
        }
        Cmd::Affinity(a) => {
            let m = stages::load_mesh(&a.io.mesh)?;
            let cache = Cache::default();
            let h = upstream(a.curvature.as_deref(), &m, "curvature", || {
                stages::curvature(&cache, &m)
            })?;
            let l = stages::affinity(&cache, &m, &h, a.sigma)?;
            write_art(&l, &a.io.out, &log)
        }
        Cmd::Spectra(a) => {
            let m = stages::load_mesh(&a.io.mesh)?;
            let cache = Cache::default();
            let l = match &a.affinity {
                Some(p) => read_kind(p, "sparse")?,
                None => {
                    let h = upstream(a.curvature.as_deref(), &m, "curvature", || {
                        stages::curvature(&cache, &m)
                    })?;
                    stages::affinity(&cache, &m, &h, a.sigma)?
                }
            };
            let t = Instant::now();
            let e = stages::spectra(&cache, &m.name, &l, a.k)?;
            log.v(&format!("spectra: {:.3}s", t.elapsed().as_secs_f64()));
            warn_meta(&e, &log);
            write_art(&e, &a.io.out, &log)
        }
        Cmd::Sdf(a) => {
            let m = stages::load_mesh(&a.io.mesh)?;
            let t = Instant::now();
            let s = stages::sdf(&Cache::default(), &m, a.rays, a.cone, a.ray_backend.into())?;
            log.v(&format!("sdf: {:.3}s", t.elapsed().as_secs_f64()));
            write_art(&s, &a.io.out, &log)
        }
        Cmd::Solve(a) => {
            let mut p = a.p.params()?;
            let m = stages::load_mesh(&a.io.mesh)?;
            let (feat, kind) = match (&a.spectra, &a.sdf) {
                (Some(s), _) => {
                    p.feature = Feature::Spectral;
                    (s, "eigen")
                }
                (None, Some(s)) => {
                    p.feature = Feature::Sdf;
                    (s, "fields")
                }
                _ => return Err("solve needs --spectra EIG.art or --sdf SDF.art".into()),
            };
            let f = read_kind(feat, kind)?;
            let cache = Cache::default();
            let h = if p.beta > 0.0 {
                Some(stages::curvature(&cache, &m)?)
            } else {
                None
            };
            let g = mesh_io::VertexGraph::new(&m.mesh);
            let u = stages::solve(&cache, &m, &g, &f, h.as_ref(), &p)?;
            log_solver(&u, &log);
            write_art(&u, &a.io.out, &log)
        }
        Cmd::Cluster(a) => {
            let p = a.p.params()?;
            let m = stages::load_mesh(&a.io.mesh)?;
            let u = read_kind(&a.u, "field")?;
            let k = p.k.unwrap_or(pipeline::params::DEFAULT_K);
            let cache = Cache::default();
            let cl = stages::cluster(&cache, &m.name, &u, k, &p)?;
            let lab = stages::labels(&cache, &m, &u, &cl, k, &p)?;
            if let (Some(path), Payload::Labels(l)) = (&a.seg, &lab.payload) {
                mesh_io::seg::write(path, &l.labels).map_err(|e| e.to_string())?;
            }
            write_art(&lab, &a.io.out, &log)
        }
        Cmd::Segment(a) => segment_cmd(a, &log),
        Cmd::Evaluate(a) => evaluate_cmd(a),
        Cmd::Psb(a) => psb_cmd(a, &log),
        Cmd::Export(a) => export_cmd(a, &log),
        Cmd::Run(a) => run_cmd(a, &log),
        Cmd::Status(a) => status_cmd(a),
        Cmd::Clean(a) => clean_cmd(a, &log),
        Cmd::Report(a) => {
            let plan = load_plan(&a.manifest)?;
            for l in manifest::report(&plan)? {
                println!("{l}");
            }
            Ok(())
        }
    }
}

fn info(a: InfoArgs) -> Result<(), String> {
    let m = mesh_io::read(&a.mesh).map_err(|e| e.to_string())?;
    let r = mesh_io::report::report(&m);
    if a.json {
        println!(
            "{}",
            serde_json::to_string_pretty(&r).map_err(|e| e.to_string())?
        );
    } else {
        println!("{}\n{r}", a.mesh.display());
    }
    Ok(())
}

fn write_art(a: &Artifact, out: &Path, log: &Log) -> Result<(), String> {
    a.write(out).map_err(|e| e.to_string())?;
    log.v(&format!(
        "wrote {} ({} artifact, digest {})",
        out.display(),
        a.header.kind,
        &a.header.digest[..16]
    ));
    Ok(())
}

fn read_kind(p: &Path, kind: &str) -> Result<Artifact, String> {
    let a = Artifact::read(p).map_err(|e| e.to_string())?;
    if a.header.kind != kind {
        return Err(format!(
            "{}: expected a {kind} artifact, found {}",
            p.display(),
            a.header.kind
        ));
    }
    Ok(a)
}

/// Reads an upstream artifact given on the command line (checking it was made from this
/// mesh) or computes it.
fn upstream(
    path: Option<&Path>,
    m: &MeshInput,
    stage: &str,
    compute: impl FnOnce() -> Result<Artifact, String>,
) -> Result<Artifact, String> {
    match path {
        None => compute(),
        Some(p) => {
            let a = Artifact::read(p).map_err(|e| e.to_string())?;
            if a.header.stage != stage {
                return Err(format!(
                    "{}: expected a {stage} artifact, found one from stage '{}'",
                    p.display(),
                    a.header.stage
                ));
            }
            if !a.header.inputs.contains(&m.digest) {
                return Err(format!(
                    "{}: was computed from another mesh than {}",
                    p.display(),
                    m.name
                ));
            }
            Ok(a)
        }
    }
}

fn warn_meta(a: &Artifact, log: &Log) {
    for w in stages::meta_warnings(a) {
        log.info(&format!("warning: {w}"));
    }
}

fn log_solver(u: &Artifact, log: &Log) {
    if log.verbose == 0 {
        return;
    }
    for (c, l) in u
        .header
        .meta
        .get("log")
        .and_then(|l| l.as_array())
        .into_iter()
        .flatten()
        .enumerate()
    {
        // the numbers of a JSON array, each formatted by `fmt`, joined by `sep`
        let join = |key: &str, fmt: fn(f64) -> String, sep: &str| {
            l[key]
                .as_array()
                .map(|v| {
                    v.iter()
                        .filter_map(|x| x.as_f64())
                        .map(fmt)
                        .collect::<Vec<_>>()
                        .join(sep)
                })
                .unwrap_or_default()
        };
        let e = join("energy", |x| format!("{x:.6e}"), " -> ");
        let rc = join("rel_change", |x| format!("{x:.2e}"), " ");
        eprintln!("solve channel {c}: {} iterations, J {e}; rel. change {rc}; stationarity residual {:.3e}", l["iterations"], l["residual"].as_f64().unwrap_or(f64::NAN));
    }
}

fn segment_cmd(a: SegmentArgs, log: &Log) -> Result<(), String> {
    let mut p = a.p.params()?;
    let cache = Cache::new(a.cache.as_deref())?;
    let outputs = if a.seg_only {
        Outputs {
            seg: true,
            meshes: false,
            png: false,
            json: false,
        }
    } else {
        Outputs::default()
    };
    let inputs: Vec<Option<PathBuf>> = if a.meshes.is_empty() {
        vec![None]
    } else {
        a.meshes.iter().cloned().map(Some).collect()
    };
    let total = inputs.len();
    let mut failed = 0;
    for (i, path) in inputs.iter().enumerate() {
        let t = Instant::now();
        let input = match path {
            Some(path) => stages::load_mesh(path),
            None => {
                let (mesh, k) = pipeline::embedded::default_mesh();
                if p.k.is_none() {
                    p.k = Some(k);
                }
                let bytes = mesh_io::off::to_string(&mesh);
                Ok(MeshInput {
                    name: "snowman".into(),
                    digest: artifact::digest_bytes(bytes.as_bytes()),
                    mesh,
                })
            }
        };
        let r = input.and_then(|input| {
            log.info(&format!(
                "[{}/{total}] {}: {} vertices, {} faces",
                i + 1,
                input.name,
                input.mesh.n_vertices(),
                input.mesh.n_input_faces
            ));
            let s = segment::segment(input, &p, None, &cache)?;
            for w in &s.warnings {
                log.info(&format!("warning: {w}"));
            }
            for t in &s.timings {
                log.v(&format!("  {:<10} {:.3}s", t.stage, t.seconds));
            }
            log_solver(&s.u, log);
            segment::write_outputs(&a.out, &s, &p, outputs, serde_json::json!({}))?;
            Ok(s)
        });
        match r {
            Ok(s) => log.info(&format!(
                "[{}/{total}] {}: {} parts (K = {}) in {:.2}s -> {}",
                i + 1,
                s.input.name,
                evaluate::segment_count(&s.face_labels),
                s.k,
                t.elapsed().as_secs_f64(),
                a.out.join(format!("{}.seg", s.input.name)).display()
            )),
            Err(e) if total == 1 => return Err(e),
            Err(e) => {
                failed += 1;
                eprintln!("smcmr: error: {e}");
            }
        }
    }
    for w in cache.warnings.lock().map(|w| w.clone()).unwrap_or_default() {
        log.info(&format!("warning: {w}"));
    }
    log.v(&cache.stats.summary());
    if failed > 0 {
        return Err(format!("{failed} of {total} meshes failed"));
    }
    Ok(())
}

fn evaluate_cmd(a: EvaluateArgs) -> Result<(), String> {
    let mesh = mesh_io::read(&a.mesh).map_err(|e| e.to_string())?;
    let seg = mesh_io::seg::read(&a.seg).map_err(|e| e.to_string())?;
    let mut files = Vec::new();
    for h in &a.human {
        if h.is_dir() {
            let mut v: Vec<PathBuf> = std::fs::read_dir(h)
                .map_err(|e| format!("{}: {e}", h.display()))?
                .filter_map(|e| e.ok().map(|e| e.path()))
                .filter(|p| p.extension().is_some_and(|x| x == "seg"))
                .collect();
            v.sort();
            if v.is_empty() {
                return Err(format!("{}: no .seg files in this folder", h.display()));
            }
            files.extend(v);
        } else {
            files.push(h.clone());
        }
    }
    let humans: Vec<Vec<u32>> = files
        .iter()
        .map(|f| mesh_io::seg::read(f).map_err(|e| e.to_string()))
        .collect::<Result<_, _>>()?;
    let s = evaluate::evaluate(&mesh, &seg, &humans)
        .map_err(|e| format!("{}: {e}", a.seg.display()))?;
    if a.json {
        println!("{}", serde_json::to_string_pretty(&serde_json::json!({ "seg": a.seg, "humans": files.len(), "segments": evaluate::segment_count(&seg), "scores": s })).map_err(|e| e.to_string())?);
    } else {
        println!(
            "{}: {} segments vs {} human segmentations",
            a.seg.display(),
            evaluate::segment_count(&seg),
            files.len()
        );
        println!(
            "1-RI {:.6}  HD {:.6} (Rm {:.6}, Rf {:.6})  GCE {:.6}  LCE {:.6}  CD {:.6}",
            s.ri_error, s.hd, s.rm, s.rf, s.gce, s.lce, s.cd
        );
    }
    Ok(())
}

/// Locates the benchmark: `--psb`, `$SMCMR_PSB`, or `../shared/psb/unpack`.
fn locate_psb(arg: Option<PathBuf>) -> Result<PathBuf, String> {
    if let Some(p) = arg
        .or_else(|| std::env::var_os("SMCMR_PSB").map(PathBuf::from))
        .filter(|p| p.join("off").is_dir())
    {
        return Ok(p);
    }
    for up in ["../shared/psb/unpack", "../../shared/psb/unpack"] {
        let u = Path::new(up);
        if u.exists() {
            let out = std::process::Command::new(u)
                .output()
                .map_err(|e| format!("{up}: {e}"))?;
            let p = PathBuf::from(String::from_utf8_lossy(&out.stdout).trim());
            if p.join("off").is_dir() {
                return Ok(p);
            }
        }
    }
    Err("benchmark not found: pass --psb DIR (with off/, seg/, meshes.tsv) or set SMCMR_PSB".into())
}

fn psb_cmd(a: PsbArgs, log: &Log) -> Result<(), String> {
    let p = a.p.params()?;
    let dir = locate_psb(a.psb)?;
    let m = manifest::Manifest {
        name: format!("smcmr psb ({:?})", p.feature).to_lowercase(),
        meshes: manifest::Meshes {
            paths: vec![],
            psb: Some(dir.display().to_string()),
            ids: a.ids,
            subset: a.subset,
        },
        k: a.fixed_k.map_or(
            manifest::KSource::Named("k_mode".into()),
            manifest::KSource::Fixed,
        ),
        params: p,
        sweep: Default::default(),
        output: manifest::Output {
            dir: a.out.display().to_string(),
            cache: a.cache.map(|c| c.display().to_string()).unwrap_or_default(),
            all_outputs: a.all_outputs,
            evaluate: !a.no_eval,
        },
    };
    let plan = manifest::plan(m, Path::new("."))?;
    execute(&plan, None, log)
}

fn load_plan(path: &Path) -> Result<manifest::Plan, String> {
    let m = manifest::read(path)?;
    let base = path
        .parent()
        .filter(|p| !p.as_os_str().is_empty())
        .unwrap_or(Path::new("."));
    manifest::plan(m, base).map_err(|e| format!("{}: {e}", path.display()))
}

fn execute(plan: &manifest::Plan, shard: Option<manifest::Shard>, log: &Log) -> Result<(), String> {
    let cache = Cache::new(plan.cache.as_deref())?;
    log.info(&format!(
        "{} variant(s) x {} mesh(es){}; results in {}",
        plan.variants.len(),
        plan.meshes.len(),
        shard.map_or(String::new(), |s| format!(
            ", shard {}/{}",
            s.index, s.count
        )),
        plan.out.display()
    ));
    let s = manifest::run(plan, shard, !log.quiet, &cache)?;
    for l in &s.overall {
        println!("{l}");
    }
    println!("{} mesh runs in {:.1}s wall", s.rows, s.seconds);
    for w in cache.warnings.lock().map(|w| w.clone()).unwrap_or_default() {
        log.info(&format!("warning: {w}"));
    }
    log.v(&cache.stats.summary());
    for f in &s.failures {
        eprintln!("smcmr: error: {f}");
    }
    if !s.failures.is_empty() {
        return Err(format!(
            "{} of {} mesh runs failed",
            s.failures.len(),
            s.failures.len() + s.rows
        ));
    }
    Ok(())
}

fn run_cmd(a: RunArgs, log: &Log) -> Result<(), String> {
    let plan = load_plan(&a.manifest)?;
    let shard = a.shard.as_deref().map(manifest::Shard::parse).transpose()?;
    execute(&plan, shard, log)
}

fn status_cmd(a: StatusArgs) -> Result<(), String> {
    let plan = load_plan(&a.manifest)?;
    let mut dry = Cache::new(plan.cache.as_deref())?;
    dry.dry = true;
    let rows = manifest::status(&plan, &dry);
    let (mut fresh, mut stale, mut missing) = (0, 0, 0);
    for (v, m, f, stage) in &rows {
        let what = match f {
            manifest::Freshness::Fresh => {
                fresh += 1;
                "fresh".to_string()
            }
            manifest::Freshness::Stale => {
                stale += 1;
                format!("stale (from {})", stage.as_deref().unwrap_or("?"))
            }
            manifest::Freshness::Missing => {
                missing += 1;
                format!(
                    "missing{}",
                    stage
                        .as_deref()
                        .filter(|s| !s.contains(' '))
                        .map_or(String::new(), |s| format!(" (from {s})"))
                )
            }
        };
        println!("{v}\t{m}\t{what}");
    }
    println!("{fresh} fresh, {stale} stale, {missing} missing");
    Ok(())
}

fn clean_cmd(a: CleanArgs, log: &Log) -> Result<(), String> {
    if a.manifests.is_empty() && !(a.all && a.cache.is_some()) {
        return Err(
            "clean needs manifests to keep (and/or --cache DIR), or --all --cache DIR".into(),
        );
    }
    let mut keep = std::collections::BTreeSet::new();
    let mut dirs: Vec<PathBuf> = a.cache.iter().cloned().collect();
    for m in &a.manifests {
        let plan = load_plan(m)?;
        let mut dry = Cache::new(plan.cache.as_deref())?;
        dry.dry = true;
        manifest::status(&plan, &dry);
        keep.extend(dry.touched.lock().map(|t| t.clone()).unwrap_or_default());
        if a.cache.is_none() {
            dirs.extend(plan.cache.clone());
        }
    }
    dirs.sort();
    dirs.dedup();
    for d in dirs {
        let c = Cache::new(Some(&d))?;
        let (removed, kept) = c.clean(if a.all { None } else { Some(&keep) })?;
        log.info(&format!(
            "{}: removed {removed} entries, kept {kept}",
            d.display()
        ));
    }
    Ok(())
}

fn export_cmd(a: ExportArgs, log: &Log) -> Result<(), String> {
    let art = Artifact::read(&a.artifact).map_err(|e| e.to_string())?;
    let ext = a
        .out
        .extension()
        .and_then(|e| e.to_str())
        .unwrap_or("")
        .to_ascii_lowercase();
    let name = a.artifact.display().to_string();
    let write =
        |bytes: &[u8], path: &Path| mesh_io::write_atomic(path, bytes).map_err(|e| e.to_string());
    let dense = |arr: &export::Array, names: Option<&[String]>| -> Result<(), String> {
        match ext.as_str() {
            "npy" => write(&export::to_npy(arr), &a.out),
            "csv" => write(export::to_csv(arr, names).as_bytes(), &a.out),
            _ => Err(format!(
                "{}: unknown export format '.{ext}' (use .npy or .csv)",
                a.out.display()
            )),
        }
    };
    match &art.payload {
        Payload::Sparse(s) => {
            if ext != "mtx" {
                return Err(format!("{name}: a matrix exports to .mtx (Matrix Market)"));
            }
            write(export::to_matrix_market(s).as_bytes(), &a.out)?;
        }
        Payload::Eigen(e) => {
            let ch: Vec<&[f64]> = e.vectors.iter().map(|v| v.as_slice()).collect();
            dense(&export::rows_from_channels(&ch), None)?;
            let vals = a.out.with_extension(format!("eigenvalues.{ext}"));
            let va = export::Array::F64 {
                rows: e.values.len(),
                cols: 1,
                data: e.values.clone(),
            };
            match ext.as_str() {
                "npy" => write(&export::to_npy(&va), &vals)?,
                _ => write(export::to_csv(&va, None).as_bytes(), &vals)?,
            }
            log.info(&format!(
                "wrote {} ({} x {}) and {}",
                a.out.display(),
                e.vectors.first().map_or(0, |v| v.len()),
                e.vectors.len(),
                vals.display()
            ));
            return Ok(());
        }
        Payload::Field(f) => {
            let ch: Vec<&[f64]> = (0..f.d()).map(|c| f.channel(c)).collect();
            dense(&export::rows_from_channels(&ch), Some(&f.names))?;
        }
        Payload::Fields(fs) => {
            let want = a.field.as_deref().unwrap_or("raw");
            let pick = match want {
                "raw" => fs
                    .iter()
                    .find(|f| f.domain == Domain::Face && f.names[0].ends_with("_raw")),
                "normalized" => fs
                    .iter()
                    .find(|f| f.domain == Domain::Face && !f.names[0].ends_with("_raw")),
                "vertex" => fs
                    .iter()
                    .find(|f| f.domain == Domain::Vertex && f.names[0].ends_with("_raw")),
                "vertex-normalized" => fs
                    .iter()
                    .find(|f| f.domain == Domain::Vertex && !f.names[0].ends_with("_raw")),
                other => {
                    return Err(format!(
                    "--field must be raw, normalized, vertex or vertex-normalized, got '{other}'"
                ))
                }
            }
            .ok_or_else(|| format!("{name}: has no '{want}' field"))?;
            dense(
                &export::rows_from_channels(&[pick.channel(0)]),
                Some(&pick.names),
            )?;
        }
        Payload::Labels(l) => dense(
            &export::Array::U32 {
                rows: l.labels.len(),
                data: &l.labels,
            },
            None,
        )?,
        Payload::Mesh(_) => return Err(format!("{name}: a mesh artifact has no array to export")),
    }
    log.info(&format!("wrote {}", a.out.display()));
    Ok(())
}
