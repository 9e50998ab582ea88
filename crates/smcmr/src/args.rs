//! The command line's shape: clap structs only. Parameter flags are `Option`s laid over
//! [`Params::default`] ([`ParamFlags::apply`]); their `[default: ...]` in `--help` is
//! read from `pipeline::params` at start-up ([`command`]), so there is no second copy of
//! any default here.

use clap::{Args, CommandFactory, Parser, Subcommand};
use pipeline::params::{
    Cleanup, Coupling, Feature, KChoice, Method, Params, RayBackend, Refine, SchemeName,
};
use std::path::PathBuf;

/// Partition triangle meshes into meaningful parts (SMCMR variational segmentation).
#[derive(Parser, Debug)]
#[command(name = "smcmr", version, about, long_about = None, propagate_version = true)]
pub struct Cli {
    /// More logging on stderr: -v prints each stage as it finishes (with a timestamp) and
    /// the cache counts, -vv also the solver logs.
    #[arg(short, long, action = clap::ArgAction::Count, global = true)]
    pub verbose: u8,
    /// No progress or warnings on stderr; errors only.
    #[arg(short, long, global = true, conflicts_with = "verbose")]
    pub quiet: bool,
    /// Worker threads (default: all cores).
    #[arg(long, global = true)]
    pub threads: Option<usize>,
    #[command(subcommand)]
    pub cmd: Cmd,
}

/// The subcommands.
#[derive(Subcommand, Debug)]
pub enum Cmd {
    /// Segment meshes (the embedded snowman when none is given): .seg, labels, PLY, VTK, PNG, JSON.
    Segment(SegmentArgs),
    /// Print a mesh's validation report (counts, bounding box, area, defects).
    Info(InfoArgs),
    /// Per-vertex mean curvature H (cotangent Laplace-Beltrami) as an artifact.
    Curvature(StageIo),
    /// The curvature-weighted affinity matrix, eq. (2.1)-(2.2), as an artifact.
    Affinity(AffinityArgs),
    /// The --eigs smallest non-trivial eigenpairs of the affinity matrix as an artifact.
    Spectra(SpectraArgs),
    /// Shape diameter function per vertex (or per face with --faces) as an artifact.
    Sdf(SdfArgs),
    /// Step 1: the SMCMR minimiser u* of each channel of f, as an artifact.
    Solve(SolveArgs),
    /// Step 2: cluster u* into K parts and clean up; writes a labels artifact and optionally a .seg.
    Cluster(ClusterArgs),
    /// Score a segmentation against human segmentations (Princeton benchmark metrics).
    Evaluate(EvaluateArgs),
    /// Run the Princeton benchmark protocol (K = k_mode per mesh, or -k) and write tables.
    Psb(PsbArgs),
    /// Write an artifact as a plain array: .npy, .csv, or .mtx for matrices.
    Export(ExportArgs),
    /// Run an experiment manifest (TOML): meshes in parallel, cached stages, tables, report.
    Run(RunArgs),
    /// Show each target of a manifest as fresh, stale or missing, without running anything.
    Status(ManifestArg),
    /// Remove cache entries no given manifest references (or all with --all).
    Clean(CleanArgs),
    /// Merge the finished rows of a manifest's shards into tables and report.md.
    Report(ManifestArg),
    /// Browse segmentations in a web page on 127.0.0.1: K slider, feature, method, clean-up, heat maps.
    View(ViewArgs),
}

/// `run`.
#[derive(Args, Debug)]
pub struct RunArgs {
    /// The manifest (TOML), e.g. pipelines/demo.toml.
    pub manifest: PathBuf,
    /// Run only shard I of N (0 <= I < N) of the work items, e.g. 0/4.
    #[arg(long)]
    pub shard: Option<String>,
}

/// `status`, `report`.
#[derive(Args, Debug)]
pub struct ManifestArg {
    /// The manifest (TOML).
    pub manifest: PathBuf,
}

/// `clean`.
#[derive(Args, Debug)]
pub struct CleanArgs {
    /// Manifests whose cache entries are kept (their cache folders are cleaned).
    pub manifests: Vec<PathBuf>,
    /// Cache folder to clean (default: the manifests' own).
    #[arg(long)]
    pub cache: Option<PathBuf>,
    /// Remove every entry.
    #[arg(long)]
    pub all: bool,
}

/// `info`.
#[derive(Args, Debug)]
pub struct InfoArgs {
    /// Mesh file (.off, .obj, .ply, .stl).
    pub mesh: PathBuf,
    /// Print the report as JSON.
    #[arg(long)]
    pub json: bool,
}

/// The mesh, the output artifact and the cache of a stage subcommand.
#[derive(Args, Debug)]
pub struct StageIo {
    /// Mesh file (.off, .obj, .ply, .stl).
    pub mesh: PathBuf,
    /// Output artifact.
    #[arg(short, long)]
    pub out: PathBuf,
    /// Cache directory for the upstream stages computed on the way (and this one).
    #[arg(long)]
    pub cache: Option<PathBuf>,
}

/// `affinity`.
#[derive(Args, Debug)]
pub struct AffinityArgs {
    #[command(flatten)]
    pub io: StageIo,
    /// Use this curvature artifact instead of computing it.
    #[arg(long)]
    pub curvature: Option<PathBuf>,
    /// sigma of the affinity weights (2.2), in (0, 1].
    #[arg(long)]
    pub affinity_sigma: Option<f64>,
}

/// `spectra`.
#[derive(Args, Debug)]
pub struct SpectraArgs {
    #[command(flatten)]
    pub io: StageIo,
    /// Use this curvature artifact instead of computing it.
    #[arg(long, conflicts_with = "affinity")]
    pub curvature: Option<PathBuf>,
    /// Use this affinity artifact instead of computing it.
    #[arg(long)]
    pub affinity: Option<PathBuf>,
    /// sigma of the affinity weights (2.2), in (0, 1].
    #[arg(long)]
    pub affinity_sigma: Option<f64>,
    /// Number of non-trivial eigenpairs.
    #[arg(long)]
    pub eigs: Option<usize>,
}

/// `sdf`.
#[derive(Args, Debug)]
pub struct SdfArgs {
    #[command(flatten)]
    pub io: StageIo,
    /// SDF rays per cone.
    #[arg(long)]
    pub rays: Option<usize>,
    /// SDF cone opening angle, degrees.
    #[arg(long)]
    pub cone: Option<f64>,
    /// SDF ray caster: bvh (built in) or embree (builds with `--features embree` only).
    #[arg(long, value_parser = enum_arg::<RayBackend>)]
    pub ray_backend: Option<RayBackend>,
    /// The per-face SDF (stage sdf_faces) instead of the per-vertex one.
    #[arg(long)]
    pub faces: bool,
}

/// `solve`.
#[derive(Args, Debug)]
pub struct SolveArgs {
    #[command(flatten)]
    pub io: StageIo,
    /// Use this eigenpairs artifact as f (spectral mode).
    #[arg(long, conflicts_with = "sdf")]
    pub spectra: Option<PathBuf>,
    /// Use this SDF artifact as f (SDF mode).
    #[arg(long)]
    pub sdf: Option<PathBuf>,
    #[command(flatten)]
    pub feature: FeatureFlags,
    #[command(flatten)]
    pub solve: SolveFlags,
}

/// `cluster`.
#[derive(Args, Debug)]
pub struct ClusterArgs {
    #[command(flatten)]
    pub io: StageIo,
    /// Use this u* artifact (from `smcmr solve`) instead of computing it.
    #[arg(long)]
    pub u: Option<PathBuf>,
    /// Also write the per-input-face labels as a .seg file.
    #[arg(long)]
    pub seg: Option<PathBuf>,
    #[command(flatten)]
    pub params: ParamFlags,
}

/// `segment`.
#[derive(Args, Debug)]
pub struct SegmentArgs {
    /// Mesh files (.off, .obj, .ply, .stl); none: the embedded snowman.
    pub meshes: Vec<PathBuf>,
    /// Output directory.
    #[arg(short, long, default_value = "out")]
    pub out: PathBuf,
    /// Cache directory for stage artifacts (eigenvectors, SDF, ...) shared across runs.
    #[arg(long)]
    pub cache: Option<PathBuf>,
    /// Write only the .seg files (no PLY, VTK, PNG, JSON).
    #[arg(long)]
    pub seg_only: bool,
    /// Write NAME.ply as binary little-endian PLY (half the size) instead of ASCII; meshio 5.3.5 cannot read the face labels of a binary PLY.
    #[arg(long, conflicts_with = "seg_only")]
    pub ply_binary: bool,
    /// Every K of A..B (inclusive) at once, step 1 computed once: NAME.kK.seg, NAME.kK.ply, ... per K.
    #[arg(long, value_parser = k_range_arg, conflicts_with = "k")]
    pub k_range: Option<KRange>,
    #[command(flatten)]
    pub params: ParamFlags,
}

/// The Ks of `--k-range A..B`, ascending.
#[derive(Clone, Debug, PartialEq)]
pub struct KRange(pub Vec<usize>);

/// Parses `--k-range A..B` (inclusive, 1 <= A <= B <= 1000) into its Ks.
pub fn k_range_arg(s: &str) -> Result<KRange, String> {
    let (a, b) = s
        .split_once("..")
        .ok_or_else(|| format!("expected A..B (e.g. 2..12), got '{s}'"))?;
    let num = |x: &str| {
        x.trim()
            .parse::<usize>()
            .map_err(|_| format!("expected A..B with whole numbers (e.g. 2..12), got '{s}'"))
    };
    let (a, b) = (num(a)?, num(b)?);
    if a < 1 || b > 1000 {
        return Err(format!("A..B must lie in 1..1000, got '{s}'"));
    }
    if a > b {
        return Err(format!("A..B needs A <= B, got '{s}'"));
    }
    Ok(KRange((a..=b).collect()))
}

/// Checks `--subset R/M` (`0 <= R < M`), kept as given (the manifest's `meshes.subset`).
fn subset_arg(s: &str) -> Result<String, String> {
    pipeline::psb::parse_subset(s)
        .map(|_| s.to_string())
        .ok_or_else(|| format!("expected R/M with whole numbers 0 <= R < M (e.g. 1/4), got '{s}'"))
}

/// Parses `-k`: a number of parts or `auto`.
fn k_arg(s: &str) -> Result<KChoice, String> {
    s.parse()
}

/// `view`.
#[derive(Args, Debug)]
pub struct ViewArgs {
    /// Mesh files (.off, .obj, .ply, .stl), picked on the page by their order here.
    #[arg(required = true)]
    pub meshes: Vec<PathBuf>,
    /// Cache directory for step 1 [default: $XDG_CACHE_HOME/smcmr or ~/.cache/smcmr].
    #[arg(long)]
    pub cache: Option<PathBuf>,
    /// Port on 127.0.0.1 (default: a free one, printed).
    #[arg(long)]
    pub port: Option<u16>,
    /// Do not open a browser (the address is printed either way).
    #[arg(long)]
    pub no_open: bool,
    /// Largest K of the slider [default: 12].
    #[arg(long)]
    pub kmax: Option<usize>,
    #[command(flatten)]
    pub params: ParamFlags,
}

/// `evaluate`.
#[derive(Args, Debug)]
pub struct EvaluateArgs {
    /// The segmentation to score (.seg, one label per face).
    pub seg: PathBuf,
    /// Human segmentations: .seg files or folders of them.
    #[arg(long, required = true, num_args = 1..)]
    pub human: Vec<PathBuf>,
    /// The mesh the labels refer to (needed for areas and cut distances).
    #[arg(long)]
    pub mesh: PathBuf,
    /// Print JSON.
    #[arg(long)]
    pub json: bool,
}

/// `psb`.
#[derive(Args, Debug)]
pub struct PsbArgs {
    /// Benchmark folder (off/, seg/, meshes.tsv) [default: $SMCMR_PSB, else ../shared/psb unpacked].
    #[arg(long)]
    pub psb: Option<PathBuf>,
    /// Mesh ids (comma-separated); default: all in meshes.tsv.
    #[arg(long, value_delimiter = ',')]
    pub ids: Vec<u32>,
    /// Only ids with id % M == R, given as R/M (e.g. 1/4).
    #[arg(long, value_parser = subset_arg)]
    pub subset: Option<String>,
    /// Output directory (tables, per-mesh outputs).
    #[arg(short, long, default_value = "results/psb")]
    pub out: PathBuf,
    /// Cache directory for stage artifacts.
    #[arg(long)]
    pub cache: Option<PathBuf>,
    /// Write every per-mesh output (PLY, VTK, PNG, JSON), not just .seg.
    #[arg(long)]
    pub all_outputs: bool,
    /// Skip scoring (time the segmentation alone).
    #[arg(long)]
    pub no_eval: bool,
    /// Every K of A..B (inclusive) instead of k_mode, one result folder per K (kA ... kB); needs --cache (step 1 is computed once and shared through it).
    #[arg(long, value_parser = k_range_arg, conflicts_with = "k")]
    pub k_range: Option<KRange>,
    #[command(flatten)]
    pub params: ParamFlags,
}

/// `export`.
#[derive(Args, Debug)]
pub struct ExportArgs {
    /// The artifact.
    pub artifact: PathBuf,
    /// Output file: .npy, .csv, or .mtx (matrices).
    #[arg(short, long)]
    pub out: PathBuf,
    /// Which field of an SDF artifact: raw (mesh units) or normalized [default: raw].
    #[arg(long)]
    pub field: Option<String>,
}

/// Parses a parameter enum (`Feature`, `Method`, ...) by its manifest spelling.
fn enum_arg<T: serde::de::DeserializeOwned>(s: &str) -> Result<T, String> {
    serde_json::from_value(serde_json::Value::String(s.to_string())).map_err(|e| {
        // serde's message lists the allowed spellings: "unknown variant `x`, expected one of ..."
        e.to_string()
    })
}

/// Flags of the shape-function stages (curvature, affinity, spectra, sdf).
#[derive(Args, Debug, Default)]
pub struct FeatureFlags {
    /// Shape function f: spectral | sdf | spectral+sdf.
    #[arg(long, value_parser = enum_arg::<Feature>)]
    pub feature: Option<Feature>,
    /// Eigenpairs computed (spectral).
    #[arg(long)]
    pub eigs: Option<usize>,
    /// Spectral channels d: eigenvectors used by step 1.
    #[arg(short)]
    pub d: Option<usize>,
    /// sigma of the affinity weights (2.2), in (0, 1] (spectral).
    #[arg(long)]
    pub affinity_sigma: Option<f64>,
    /// SDF rays per cone.
    #[arg(long)]
    pub rays: Option<usize>,
    /// SDF cone opening angle, degrees.
    #[arg(long)]
    pub cone: Option<f64>,
    /// SDF ray caster: bvh (built in) | embree (builds with `--features embree` only).
    #[arg(long, value_parser = enum_arg::<RayBackend>)]
    pub ray_backend: Option<RayBackend>,
}

/// Flags of step 1 (`solve`).
#[derive(Args, Debug, Default)]
pub struct SolveFlags {
    /// Exponent p of phi(t) = t^p, in (0, 2] (p < 1 induces sparse gradients).
    #[arg(long)]
    pub p: Option<f64>,
    /// Length regulariser alpha.
    #[arg(long)]
    pub alpha: Option<f64>,
    /// Smooth regulariser beta (0: piecewise constant; > 0: adaptive beta(x)).
    #[arg(long)]
    pub beta: Option<f64>,
    /// sigma of the boundary weights (4.15), in units of the mean squared neighbour difference of f.
    #[arg(long)]
    pub boundary_sigma: Option<f64>,
    /// Relative-change stopping tolerance.
    #[arg(long)]
    pub tol: Option<f64>,
    /// Iteration cap (pfb and exact schemes).
    #[arg(long)]
    pub max_iter: Option<usize>,
    /// Minimisation scheme: irls (early-stopped lagged diffusivity) | pfb (the paper's 4.14) | exact.
    #[arg(long, value_parser = enum_arg::<SchemeName>)]
    pub scheme: Option<SchemeName>,
    /// IRLS outer iterations.
    #[arg(long)]
    pub outer: Option<usize>,
    /// IRLS conjugate-gradient steps per outer iteration.
    #[arg(long)]
    pub cg_max: Option<usize>,
    /// Channel coupling: separate (each channel its own functional, as the paper) | joint (one functional on the joint gradient magnitude: channels share boundaries).
    #[arg(long, value_parser = enum_arg::<Coupling>)]
    pub coupling: Option<Coupling>,
}

/// Flags of step 2 (`cluster`, `labels`).
#[derive(Args, Debug, Default)]
pub struct ClusterFlags {
    /// Number of parts K (seeded clustering: the number of seeds), or auto: the K in 2..--k-max minimising W(K)/W(1) + --k-penalty * K (W: the k-means cost of step 2).
    #[arg(short, value_parser = k_arg)]
    pub k: Option<KChoice>,
    /// -k auto: the largest K tried.
    #[arg(long)]
    pub k_max: Option<usize>,
    /// -k auto: lambda, the share of u*'s total variance a part must explain to be worth adding.
    #[arg(long)]
    pub k_penalty: Option<f64>,
    /// Clustering: kmeans | dp (optimal 1-D thresholds, one channel) | seeded (one part per --seeds vertex).
    #[arg(long, value_parser = enum_arg::<Method>)]
    pub method: Option<Method>,
    /// k-means restarts.
    #[arg(long)]
    pub restarts: Option<usize>,
    /// Random seed (k-means++).
    #[arg(long)]
    pub seed: Option<u64>,
    /// Seed vertices for --method seeded, one per part (comma-separated).
    #[arg(long, value_delimiter = ',')]
    pub seeds: Option<Vec<usize>>,
    /// Clean-up: none (raw clusters) | area (merge pieces under --min-area) | k (then merge down to K).
    #[arg(long, value_parser = enum_arg::<Cleanup>)]
    pub cleanup: Option<Cleanup>,
    /// Minimum piece area for the clean-up, fraction of the surface area.
    #[arg(long)]
    pub min_area: Option<f64>,
    /// --feature spectral+sdf: weight of the SDF channel against the spectral ones in step 2 (each group scaled to unit total variance first).
    #[arg(long)]
    pub sdf_weight: Option<f64>,
    /// Label refinement before the clean-up: none | crease (a graph cut that moves part boundaries onto concave creases).
    #[arg(long, value_parser = enum_arg::<Refine>)]
    pub refine: Option<Refine>,
    /// --refine crease: weight of the boundary length against the fit of u* to the parts.
    #[arg(long)]
    pub refine_lambda: Option<f64>,
    /// --refine crease: concave dihedral angle (degrees) at which a boundary costs 1/e of one on flat ground.
    #[arg(long)]
    pub crease_angle: Option<f64>,
}

/// Every parameter flag.
#[derive(Args, Debug, Default)]
pub struct ParamFlags {
    #[command(flatten)]
    pub feature: FeatureFlags,
    #[command(flatten)]
    pub solve: SolveFlags,
    #[command(flatten)]
    pub cluster: ClusterFlags,
}

/// Lays the flags that were given over `p`, recording each given parameter's name.
macro_rules! lay {
    ($p:ident, $set:ident, $src:expr; $($f:ident),* ; $($o:ident),*) => {{
        $( if let Some(v) = $src.$f.clone() { $p.$f = v; $set.push(stringify!($f)); } )*
        $( if let Some(v) = $src.$o.clone() { $p.$o = Some(v); $set.push(stringify!($o)); } )*
    }};
}

impl FeatureFlags {
    /// Lays the given flags over `p`; pushes their parameter names onto `set`.
    pub fn apply(&self, p: &mut Params, set: &mut Vec<&'static str>) {
        lay!(p, set, self; feature, affinity_sigma, cone, ray_backend; d, eigs, rays);
    }
}

impl SolveFlags {
    /// Lays the given flags over `p`; pushes their parameter names onto `set`.
    pub fn apply(&self, p: &mut Params, set: &mut Vec<&'static str>) {
        lay!(p, set, self; p, beta, boundary_sigma, tol, max_iter, scheme, cg_max, coupling; alpha, outer);
    }
}

impl ClusterFlags {
    /// Lays the given flags over `p`; pushes their parameter names onto `set`.
    pub fn apply(&self, p: &mut Params, set: &mut Vec<&'static str>) {
        lay!(p, set, self; restarts, seed, seeds, min_area, sdf_weight, refine, refine_lambda, crease_angle, k_max, k_penalty; k, method, cleanup);
    }
}

impl AffinityArgs {
    /// Lays the given flags over `p`; pushes their parameter names onto `set`.
    pub fn apply(&self, p: &mut Params, set: &mut Vec<&'static str>) {
        lay!(p, set, self; affinity_sigma;);
    }
}

impl SpectraArgs {
    /// Lays the given flags over `p`; pushes their parameter names onto `set`.
    pub fn apply(&self, p: &mut Params, set: &mut Vec<&'static str>) {
        lay!(p, set, self; affinity_sigma; eigs);
    }
}

impl SdfArgs {
    /// Lays the given flags over `p`; pushes their parameter names onto `set`.
    pub fn apply(&self, p: &mut Params, set: &mut Vec<&'static str>) {
        lay!(p, set, self; cone, ray_backend; rays);
    }
}

impl ParamFlags {
    /// [`Params::default`] with the given flags laid over it, and the names of the
    /// parameters that were given.
    pub fn apply(&self) -> (Params, Vec<&'static str>) {
        let mut p = Params::default();
        let mut set = Vec::new();
        self.feature.apply(&mut p, &mut set);
        self.solve.apply(&mut p, &mut set);
        self.cluster.apply(&mut p, &mut set);
        (p, set)
    }
}

/// The clap command with every parameter flag's `[default: ...]` read from
/// [`Params::default_text`].
pub fn command() -> clap::Command {
    fn with_defaults(mut c: clap::Command) -> clap::Command {
        let ids: Vec<String> = c.get_arguments().map(|a| a.get_id().to_string()).collect();
        for id in ids {
            if let Some(d) = Params::default_text(&id) {
                c = c.mut_arg(&id, |a| {
                    let help = a.get_help().map(|h| h.to_string()).unwrap_or_default();
                    // `--alpha -1` is a value (refused by `Params::validate` with the
                    // parameter's range), not an unknown flag `-1`
                    a.help(format!("{help} [default: {d}]"))
                        .allow_negative_numbers(true)
                });
            }
        }
        let subs: Vec<String> = c
            .get_subcommands()
            .map(|s| s.get_name().to_string())
            .collect();
        for s in subs {
            c = c.mut_subcommand(&s, with_defaults);
        }
        c
    }
    with_defaults(Cli::command())
}

#[cfg(test)]
mod tests {
    use super::*;
    use clap::FromArgMatches;

    fn parse(args: &[&str]) -> Cli {
        let m = command()
            .try_get_matches_from(std::iter::once("smcmr").chain(args.iter().copied()))
            .unwrap();
        Cli::from_arg_matches(&m).unwrap()
    }

    #[test]
    fn no_flag_means_params_default() {
        for sub in ["segment", "psb"] {
            let (p, set) = match parse(&[sub]).cmd {
                Cmd::Segment(a) => a.params.apply(),
                Cmd::Psb(a) => a.params.apply(),
                _ => unreachable!(),
            };
            assert_eq!(p, Params::default(), "{sub}");
            assert!(set.is_empty());
        }
    }

    #[test]
    fn a_negative_parameter_value_is_a_value_and_validation_names_its_range() {
        let Cmd::Segment(a) = parse(&["segment", "--alpha", "-1", "--tol", "-0.5"]).cmd else {
            unreachable!()
        };
        let (p, set) = a.params.apply();
        assert_eq!((p.alpha, p.tol), (Some(-1.0), -0.5));
        assert_eq!(set, vec!["tol", "alpha"]);
        let e = p.validate().unwrap_err().to_string();
        assert!(e.contains("--alpha must be >= 0, got -1"), "{e}");
        // an integer flag still refuses a negative number, as a bad value
        let e = command()
            .try_get_matches_from(["smcmr", "segment", "--rays", "-3"])
            .unwrap_err();
        assert_eq!(e.kind(), clap::error::ErrorKind::ValueValidation);
    }

    #[test]
    fn psb_subset_is_checked_when_parsed() {
        let Cmd::Psb(a) = parse(&["psb", "--subset", "1/4"]).cmd else {
            unreachable!()
        };
        assert_eq!(a.subset.as_deref(), Some("1/4"));
        for bad in ["4/4", "1/0", "x/4", "1"] {
            let e = command()
                .try_get_matches_from(["smcmr", "psb", "--subset", bad])
                .unwrap_err();
            assert_eq!(e.kind(), clap::error::ErrorKind::ValueValidation, "{bad}");
            assert!(e.to_string().contains("0 <= R < M"), "{bad}: {e}");
        }
    }

    #[test]
    fn every_parameter_has_a_flag_and_no_flag_a_default_of_its_own() {
        let c = command();
        let seg = c.find_subcommand("segment").unwrap();
        for n in pipeline::params::NAMES {
            let a = seg
                .get_arguments()
                .find(|a| a.get_id() == *n)
                .unwrap_or_else(|| panic!("segment has no flag for {n}"));
            assert!(
                a.get_default_values().is_empty(),
                "{n} has a clap default; defaults live in Params::default()"
            );
            if let Some(d) = Params::default_text(n) {
                let help = a.get_help().unwrap().to_string();
                assert!(help.ends_with(&format!("[default: {d}]")), "{n}: {help}");
            }
        }
    }

    #[test]
    fn help_defaults_are_the_params_defaults() {
        let c = command();
        let seg = c.find_subcommand("segment").unwrap();
        let help = |n: &str| {
            seg.get_arguments()
                .find(|a| a.get_id() == n)
                .unwrap()
                .get_help()
                .unwrap()
                .to_string()
        };
        let d = Params::default();
        assert!(help("p").ends_with(&format!("[default: {}]", d.p)));
        assert!(help("boundary_sigma").ends_with(&format!("[default: {}]", d.boundary_sigma)));
        assert!(help("affinity_sigma").ends_with(&format!("[default: {}]", d.affinity_sigma)));
        assert!(help("eigs").ends_with("[default: d, the spectral channels used]"));
        // spectral+sdf computes the 6 pairs it reads, the spectral mode its 8
        assert_eq!((d.eigs(), d.part(Feature::Spectral).eigs()), (6, 6));
        let spectral = Params {
            feature: Feature::Spectral,
            ..Params::default()
        };
        assert_eq!(spectral.eigs(), 8);
        assert!(
            help("d").ends_with("[default: 6 for spectral+sdf, 8 for spectral (at most --eigs)]")
        );
        assert!(help("rays").ends_with("[default: 10 for spectral+sdf, 24 for sdf]"));
        assert!(help("restarts").ends_with(&format!("[default: {}]", d.restarts)));
        assert!(help("k_max").ends_with(&format!("[default: {}]", d.k_max)));
        assert!(help("k_penalty").ends_with(&format!("[default: {}]", d.k_penalty)));
    }

    #[test]
    fn k_takes_auto_and_k_range_parses_or_explains() {
        let Cmd::Segment(a) = parse(&["segment", "-k", "auto", "--k-max", "9"]).cmd else {
            unreachable!()
        };
        let (p, set) = a.params.apply();
        assert_eq!((p.k, p.k_max), (Some(KChoice::Auto), 9));
        assert_eq!(set, ["k_max", "k"]);
        assert_eq!(k_range_arg("2..5").unwrap().0, vec![2, 3, 4, 5]);
        assert_eq!(k_range_arg("3..3").unwrap().0, vec![3]);
        let Cmd::Psb(a) = parse(&["psb", "--k-range", "2..4"]).cmd else {
            unreachable!()
        };
        assert_eq!(a.k_range, Some(KRange(vec![2, 3, 4])));
        let Cmd::Segment(a) = parse(&["segment", "--k-range", "3..4"]).cmd else {
            unreachable!()
        };
        assert_eq!(a.k_range, Some(KRange(vec![3, 4])));
        for (bad, why) in [
            ("5..2", "needs A <= B"),
            ("2-5", "expected A..B"),
            ("0..3", "must lie in 1..1000"),
            ("x..3", "whole numbers"),
        ] {
            let e = k_range_arg(bad).unwrap_err();
            assert!(e.contains(why), "{bad}: {e}");
        }
        let e = command()
            .try_get_matches_from(["smcmr", "segment", "-k", "3", "--k-range", "2..4"])
            .unwrap_err()
            .to_string();
        assert!(e.contains("cannot be used with"), "{e}");
    }

    #[test]
    fn flags_land_on_their_parameters() {
        let Cmd::Segment(a) = parse(&[
            "segment",
            "-k",
            "5",
            "-d",
            "3",
            "--p",
            "0.7",
            "--boundary-sigma",
            "4",
            "--affinity-sigma",
            "0.3",
            "--method",
            "kmeans",
            "--cleanup",
            "none",
            "--eigs",
            "9",
        ])
        .cmd
        else {
            unreachable!()
        };
        let (p, mut set) = a.params.apply();
        assert_eq!(
            (p.k, p.d, p.p, p.boundary_sigma, p.affinity_sigma, p.eigs),
            (Some(KChoice::Fixed(5)), Some(3), 0.7, 4.0, 0.3, Some(9))
        );
        assert_eq!(
            (p.method, p.cleanup),
            (Some(Method::Kmeans), Some(Cleanup::None))
        );
        set.sort();
        assert_eq!(
            set,
            [
                "affinity_sigma",
                "boundary_sigma",
                "cleanup",
                "d",
                "eigs",
                "k",
                "method",
                "p"
            ]
        );
    }
}
