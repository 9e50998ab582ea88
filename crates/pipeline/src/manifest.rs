//! Experiment manifests (TOML) and the runner behind `smcmr run`, `status`, `clean`,
//! `report` and `psb`.
//!
//! A manifest names the meshes (paths/globs, or a benchmark folder), every stage parameter
//! (`[params]`, the fields of [`Params`]), an optional grid sweep (`[sweep]`, lists of values
//! per parameter), where K comes from, and what to write. Work items are (variant, mesh)
//! pairs in a fixed order; `--shard I/N` runs the items whose index is `I mod N`, so a job
//! array over a shared cache directory covers everything exactly once, and `report` merges
//! the per-mesh rows the shards wrote.

use crate::cache::{Cache, MISSING};
use crate::params::Params;
use crate::psb;
use crate::segment::{self, Outputs, Timing};
use crate::stages;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::Instant;

/// Where the meshes come from.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Meshes {
    /// Mesh files or glob patterns, relative to the manifest's folder.
    pub paths: Vec<String>,
    /// A benchmark folder (`off/`, `seg/`, `meshes.tsv`), relative to the manifest, or
    /// `"auto"` for `$SMCMR_PSB` / `../shared/psb`.
    pub psb: Option<String>,
    /// Benchmark ids to use (default: all).
    pub ids: Vec<u32>,
    /// Only benchmark ids with `id % M == R`, written `"R/M"`.
    pub subset: Option<String>,
}

/// What to write.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Output {
    /// Results folder, relative to the manifest's folder.
    pub dir: String,
    /// Cache folder, relative to the manifest's folder ("" for none).
    pub cache: String,
    /// Per-mesh PLY, VTK, PNG and JSON besides the `.seg`.
    pub all_outputs: bool,
    /// Score benchmark meshes against their human segmentations (default true); off, a
    /// run times the segmentation alone.
    pub evaluate: bool,
}

impl Default for Output {
    fn default() -> Self {
        Output {
            dir: "results/run".into(),
            cache: "target/smcmr-cache".into(),
            all_outputs: true,
            evaluate: true,
        }
    }
}

/// Source of K for each mesh.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(untagged)]
pub enum KSource {
    /// A fixed K.
    Fixed(usize),
    /// `"k_mode"`: the most frequent segment count of the human segmentations
    /// (benchmark meshes only), or `"params"`: use `params.k`.
    Named(String),
}

/// A manifest.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Manifest {
    /// Experiment name.
    #[serde(default)]
    pub name: String,
    /// Meshes.
    #[serde(default)]
    pub meshes: Meshes,
    /// K per mesh: an integer, `"k_mode"` or `"params"` (default).
    #[serde(default = "default_k")]
    pub k: KSource,
    /// Every parameter, defaults filled.
    #[serde(default)]
    pub params: Params,
    /// Grid sweep: parameter name -> list of values (any field of `params`, and `k`).
    #[serde(default)]
    pub sweep: std::collections::BTreeMap<String, Vec<toml::Value>>,
    /// Outputs.
    #[serde(default)]
    pub output: Output,
}

fn default_k() -> KSource {
    KSource::Named("params".into())
}

/// One parameter variant of a sweep.
#[derive(Clone, Debug, Serialize)]
pub struct Variant {
    /// Folder name (`base` without a sweep, else `p0.7_k4`-style).
    pub name: String,
    /// Its parameters.
    pub params: Params,
    /// A K that overrides the manifest's K source, when swept.
    pub k: Option<usize>,
}

/// One mesh of a manifest.
#[derive(Clone, Debug, Serialize)]
pub struct MeshItem {
    /// Display name (file stem; benchmark id).
    pub name: String,
    /// File.
    pub path: PathBuf,
    /// Category (benchmark) or "-".
    pub category: String,
    /// Benchmark k_mode, when known.
    pub k_mode: Option<usize>,
    /// Benchmark id, when a benchmark mesh.
    pub psb_id: Option<u32>,
}

/// A manifest resolved against its folder: variants and meshes.
pub struct Plan {
    /// The manifest, with every default filled.
    pub manifest: Manifest,
    /// Variants (one without a sweep).
    pub variants: Vec<Variant>,
    /// Meshes, in a fixed order.
    pub meshes: Vec<MeshItem>,
    /// Benchmark folder, when the meshes come from one.
    pub psb: Option<PathBuf>,
    /// Results folder.
    pub out: PathBuf,
    /// Cache folder.
    pub cache: Option<PathBuf>,
}

/// The result for one mesh of one variant.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Row {
    /// Mesh name.
    pub id: String,
    /// Category.
    pub category: String,
    /// K used.
    pub k: usize,
    /// Segments in the result.
    pub segments: usize,
    /// Scores against the human segmentations, when there are any.
    pub scores: Option<evaluate::Scores>,
    /// Wall seconds of the segmentation.
    pub seconds: f64,
    /// Per-stage seconds.
    pub timings: Vec<Timing>,
    /// blake3 of the mesh file.
    pub input_digest: String,
}

/// Reads and parses a manifest file.
///
/// # Errors
/// One line naming the file: unreadable, bad TOML, unknown keys, absurd parameters.
pub fn read(path: &Path) -> Result<Manifest, String> {
    let text = std::fs::read_to_string(path).map_err(|e| format!("{}: {e}", path.display()))?;
    let m: Manifest = toml::from_str(&text).map_err(|e| {
        format!(
            "{}: {}",
            path.display(),
            e.to_string().replace('\n', " ").trim()
        )
    })?;
    m.params
        .validate()
        .map_err(|e| format!("{}: [params]: {e}", path.display()))?;
    Ok(m)
}

fn locate_psb(spec: &str, base: &Path) -> Result<PathBuf, String> {
    if spec != "auto" {
        let p = base.join(spec);
        return if p.join("off").is_dir() {
            Ok(p)
        } else {
            Err(format!(
                "{}: not a benchmark folder (needs off/, seg/, meshes.tsv)",
                p.display()
            ))
        };
    }
    if let Some(p) = std::env::var_os("SMCMR_PSB")
        .map(PathBuf::from)
        .filter(|p| p.join("off").is_dir())
    {
        return Ok(p);
    }
    let mut dir = Some(base.canonicalize().unwrap_or_else(|_| base.to_path_buf()));
    while let Some(d) = dir {
        let u = d.join("../shared/psb/unpack");
        if u.exists() {
            let out = std::process::Command::new(&u)
                .output()
                .map_err(|e| format!("{}: {e}", u.display()))?;
            let p = PathBuf::from(String::from_utf8_lossy(&out.stdout).trim());
            if p.join("off").is_dir() {
                return Ok(p);
            }
        }
        dir = d.parent().map(Path::to_path_buf);
    }
    Err(
        "benchmark not found: set SMCMR_PSB or meshes.psb to a folder with off/, seg/, meshes.tsv"
            .into(),
    )
}

fn sweep_variants(m: &Manifest) -> Result<Vec<Variant>, String> {
    let mut variants = vec![Variant {
        name: "base".into(),
        params: m.params.clone(),
        k: None,
    }];
    if m.sweep.is_empty() {
        return Ok(variants);
    }
    variants[0].name.clear();
    for (key, values) in &m.sweep {
        if values.is_empty() {
            return Err(format!("[sweep] {key}: empty list"));
        }
        let mut next = Vec::new();
        for v in &variants {
            for val in values {
                let mut nv = v.clone();
                let tag = match val {
                    toml::Value::String(s) => s.clone(),
                    other => other.to_string(),
                };
                if key == "k" {
                    let k = val
                        .as_integer()
                        .filter(|k| *k > 0)
                        .ok_or_else(|| format!("[sweep] k: {val} is not a positive integer"))?;
                    nv.k = Some(k as usize);
                } else {
                    let mut table = toml::Value::try_from(&nv.params).map_err(|e| e.to_string())?;
                    let t = table.as_table_mut().ok_or("internal: params table")?;
                    if !t.contains_key(key) && !matches!(key.as_str(), "d" | "method") {
                        return Err(format!("[sweep] {key}: not a parameter"));
                    }
                    t.insert(key.clone(), val.clone());
                    nv.params = table.try_into().map_err(|e: toml::de::Error| {
                        format!(
                            "[sweep] {key} = {val}: {}",
                            e.to_string().replace('\n', " ")
                        )
                    })?;
                    nv.params
                        .validate()
                        .map_err(|e| format!("[sweep] {key} = {val}: {e}"))?;
                }
                nv.name = if nv.name.is_empty() {
                    format!("{key}{tag}")
                } else {
                    format!("{}_{key}{tag}", nv.name)
                };
                next.push(nv);
            }
        }
        variants = next;
    }
    for v in &mut variants {
        v.name = v
            .name
            .chars()
            .map(|c| {
                if c.is_ascii_alphanumeric() || c == '.' || c == '_' || c == '-' {
                    c
                } else {
                    '-'
                }
            })
            .collect();
    }
    Ok(variants)
}

/// Resolves a manifest against `base` (the manifest's folder): expands globs, the benchmark
/// index and the sweep.
///
/// # Errors
/// No meshes, a glob that matches nothing, a missing benchmark, a bad sweep.
pub fn plan(manifest: Manifest, base: &Path) -> Result<Plan, String> {
    let mut meshes = Vec::new();
    let mut psb_dir = None;
    if let Some(spec) = &manifest.meshes.psb {
        let dir = locate_psb(spec, base)?;
        let index = psb::read_index(&dir)?;
        let subset = match &manifest.meshes.subset {
            Some(s) => Some(
                s.split_once('/')
                    .and_then(|(r, m)| Some((r.parse::<u32>().ok()?, m.parse::<u32>().ok()?)))
                    .filter(|(r, m)| *m > 0 && r < m)
                    .ok_or_else(|| {
                        format!("meshes.subset must be \"R/M\" with 0 <= R < M, got '{s}'")
                    })?,
            ),
            None => None,
        };
        for id in &manifest.meshes.ids {
            if !index.iter().any(|e| e.id == *id) {
                return Err(format!(
                    "mesh id {id} is not in {}",
                    dir.join("meshes.tsv").display()
                ));
            }
        }
        for e in &index {
            if (!manifest.meshes.ids.is_empty() && !manifest.meshes.ids.contains(&e.id))
                || subset.is_some_and(|(r, m)| e.id % m != r)
            {
                continue;
            }
            meshes.push(MeshItem {
                name: e.id.to_string(),
                path: dir.join("off").join(format!("{}.off", e.id)),
                category: e.category.clone(),
                k_mode: Some(e.k_mode),
                psb_id: Some(e.id),
            });
        }
        psb_dir = Some(dir);
    }
    for pat in &manifest.meshes.paths {
        let full = base.join(pat);
        let pattern = full.to_string_lossy().to_string();
        let mut found: Vec<PathBuf> = glob::glob(&pattern)
            .map_err(|e| format!("meshes.paths: bad pattern '{pat}': {e}"))?
            .filter_map(Result::ok)
            .collect();
        if found.is_empty() {
            return Err(format!(
                "meshes.paths: '{pat}' matches no file (relative to {})",
                base.display()
            ));
        }
        found.sort();
        for p in found {
            let name = p
                .file_stem()
                .and_then(|s| s.to_str())
                .unwrap_or("mesh")
                .to_string();
            meshes.push(MeshItem {
                name,
                path: p,
                category: "-".into(),
                k_mode: None,
                psb_id: None,
            });
        }
    }
    if meshes.is_empty() {
        return Err("the manifest names no meshes (meshes.paths or meshes.psb)".into());
    }
    if let KSource::Named(s) = &manifest.k {
        match s.as_str() {
            "k_mode" if psb_dir.is_none() => {
                return Err("k = \"k_mode\" needs benchmark meshes (meshes.psb)".into())
            }
            "k_mode" | "params" => {}
            other => {
                return Err(format!(
                    "k must be an integer, \"k_mode\" or \"params\", got \"{other}\""
                ))
            }
        }
    }
    let variants = sweep_variants(&manifest)?;
    let out = base.join(&manifest.output.dir);
    let cache = (!manifest.output.cache.is_empty()).then(|| base.join(&manifest.output.cache));
    Ok(Plan {
        manifest,
        variants,
        meshes,
        psb: psb_dir,
        out,
        cache,
    })
}

/// A shard `I/N` (0 <= I < N).
#[derive(Clone, Copy, Debug)]
pub struct Shard {
    /// This shard's index.
    pub index: usize,
    /// Number of shards.
    pub count: usize,
}

impl Shard {
    /// Parses `I/N`.
    ///
    /// # Errors
    /// Anything but two integers with 0 <= I < N.
    pub fn parse(s: &str) -> Result<Shard, String> {
        s.split_once('/')
            .and_then(|(i, n)| {
                Some(Shard {
                    index: i.trim().parse().ok()?,
                    count: n.trim().parse().ok()?,
                })
            })
            .filter(|s| s.count > 0 && s.index < s.count)
            .ok_or_else(|| format!("--shard must be I/N with 0 <= I < N, got '{s}'"))
    }
}

impl Plan {
    /// Work items `(variant, mesh)` in the fixed order, restricted to a shard.
    pub fn items(&self, shard: Option<Shard>) -> Vec<(usize, usize)> {
        let all =
            (0..self.variants.len()).flat_map(|v| (0..self.meshes.len()).map(move |m| (v, m)));
        all.enumerate()
            .filter(|(i, _)| shard.is_none_or(|s| i % s.count == s.index))
            .map(|(_, x)| x)
            .collect()
    }

    /// K for a mesh under a variant.
    pub fn k_for(&self, v: &Variant, m: &MeshItem) -> Option<usize> {
        v.k.or(match &self.manifest.k {
            KSource::Fixed(k) => Some(*k),
            KSource::Named(s) if s == "k_mode" => m.k_mode,
            _ => None,
        })
    }

    /// Folder of a variant's results.
    pub fn variant_dir(&self, v: &Variant) -> PathBuf {
        self.out.join(&v.name)
    }
}

/// What a run did.
pub struct RunSummary {
    /// Rows computed in this run.
    pub rows: usize,
    /// Failures, one line each.
    pub failures: Vec<String>,
    /// Overall lines, one per variant (after merging all rows present).
    pub overall: Vec<String>,
    /// Wall seconds.
    pub seconds: f64,
}

/// Runs a plan (or one shard of it): meshes in parallel on the current rayon pool, a
/// progress line per finished mesh on stderr, one failing mesh reported and the rest
/// completed. Writes per-mesh outputs and rows, then the tables, `report.md` and
/// `provenance.json` from every row present (so the last shard to finish leaves merged
/// tables; `smcmr report` re-merges at any time).
///
/// # Errors
/// Only for an unusable cache or results folder; mesh failures are in the summary.
pub fn run(
    plan: &Plan,
    shard: Option<Shard>,
    progress: bool,
    cache: &Cache,
) -> Result<RunSummary, String> {
    let items = plan.items(shard);
    let total = items.len();
    let done = AtomicUsize::new(0);
    let start = Instant::now();
    let outputs = if plan.manifest.output.all_outputs {
        Outputs::default()
    } else {
        Outputs {
            seg: true,
            meshes: false,
            png: false,
            json: true,
        }
    };
    // Work items run on plain scoped threads, not on rayon's pool: the stages use rayon
    // inside, and a rayon worker waiting for its sub-jobs may steal another work item; if
    // that item needs a cache key the worker itself is computing, it would wait on itself.
    let next = AtomicUsize::new(0);
    let results: std::sync::Mutex<Vec<Result<(), String>>> = std::sync::Mutex::new(Vec::new());
    let workers = rayon::current_num_threads().clamp(1, total.max(1));
    std::thread::scope(|scope| {
        for _ in 0..workers {
            scope.spawn(|| loop {
                let i = next.fetch_add(1, Ordering::Relaxed);
                let Some(&(vi, mi)) = items.get(i) else { break };
                let v = &plan.variants[vi];
                let m = &plan.meshes[mi];
                let r = run_item(plan, v, m, outputs, cache);
                let n = done.fetch_add(1, Ordering::Relaxed) + 1;
                if progress {
                    let el = start.elapsed().as_secs_f64();
                    let eta = el / n as f64 * (total - n) as f64;
                    let what = match &r {
                        Ok(row) => format!(
                            "{} {}: {} segments (K {}){}",
                            v.name,
                            row.id,
                            row.segments,
                            row.k,
                            row.scores
                                .as_ref()
                                .map_or(String::new(), |s| format!(", 1-RI {:.3}", s.ri_error))
                        ),
                        Err(e) => format!("FAILED {e}"),
                    };
                    eprintln!("[{n}/{total}] {el:.0}s, ETA {eta:.0}s: {what}");
                }
                if let Ok(mut res) = results.lock() {
                    res.push(r.map(|_| ()));
                }
            });
        }
    });
    let results = results.into_inner().unwrap_or_default();
    let failures: Vec<String> = results.into_iter().filter_map(Result::err).collect();
    let seconds = start.elapsed().as_secs_f64();
    let overall = report(plan)?;
    write_provenance(plan, shard, seconds)?;
    Ok(RunSummary {
        rows: total - failures.len(),
        failures,
        overall,
        seconds,
    })
}

fn run_item(
    plan: &Plan,
    v: &Variant,
    m: &MeshItem,
    outputs: Outputs,
    cache: &Cache,
) -> Result<Row, String> {
    let t = Instant::now();
    let input = stages::load_mesh(&m.path)?;
    let digest = input.digest.clone();
    let k = plan.k_for(v, m);
    let s = segment::segment(input, &v.params, k, cache)?;
    let seconds = t.elapsed().as_secs_f64();
    let scores = match (&plan.psb, m.psb_id) {
        (Some(dir), Some(id)) if plan.manifest.output.evaluate => {
            let humans = psb::human_segs(dir, id)?;
            Some(
                evaluate::evaluate(&s.input.mesh, &s.face_labels, &humans)
                    .map_err(|e| format!("{}: evaluate: {e}", m.name))?,
            )
        }
        _ => None,
    };
    let vdir = plan.variant_dir(v);
    segment::write_outputs(
        &vdir.join("meshes"),
        &s,
        &v.params,
        outputs,
        serde_json::json!({ "scores": scores, "variant": v.name }),
    )?;
    let row = Row {
        id: m.name.clone(),
        category: m.category.clone(),
        k: s.k,
        segments: evaluate::segment_count(&s.face_labels),
        scores,
        seconds,
        timings: s.timings,
        input_digest: digest,
    };
    let rows = vdir.join("rows");
    std::fs::create_dir_all(&rows).map_err(|e| format!("{}: {e}", rows.display()))?;
    let text = serde_json::to_string(&row).map_err(|e| e.to_string())?;
    mesh_io::write_atomic(&rows.join(format!("{}.json", m.name)), text.as_bytes())
        .map_err(|e| e.to_string())?;
    Ok(row)
}

/// Reads every row a variant's folder holds (from any shard), in the plan's mesh order.
///
/// # Errors
/// A damaged row file.
pub fn read_rows(plan: &Plan, v: &Variant) -> Result<Vec<Row>, String> {
    let dir = plan.variant_dir(v).join("rows");
    let mut rows = Vec::new();
    for m in &plan.meshes {
        let p = dir.join(format!("{}.json", m.name));
        if p.is_file() {
            let text = std::fs::read_to_string(&p).map_err(|e| format!("{}: {e}", p.display()))?;
            rows.push(serde_json::from_str(&text).map_err(|e| format!("{}: {e}", p.display()))?);
        }
    }
    Ok(rows)
}

/// Writes each variant's tables and `report.md` (with previews when present) from the rows
/// present; returns one overall line per variant.
///
/// # Errors
/// Unwritable files.
pub fn report(plan: &Plan) -> Result<Vec<String>, String> {
    let mut lines = Vec::new();
    let mut index = format!(
        "# {}\n\n",
        if plan.manifest.name.is_empty() {
            "smcmr run"
        } else {
            &plan.manifest.name
        }
    );
    for v in &plan.variants {
        let rows = read_rows(plan, v)?;
        if rows.is_empty() {
            continue;
        }
        let vdir = plan.variant_dir(v);
        let line = psb::write_tables(&vdir, &rows, &v.name)?;
        // previews
        let pngs: Vec<&Row> = rows
            .iter()
            .filter(|r| vdir.join("meshes").join(format!("{}.png", r.id)).is_file())
            .collect();
        if !pngs.is_empty() {
            let mut md = std::fs::read_to_string(vdir.join("report.md")).unwrap_or_default();
            md.push_str("\n## Previews\n\n");
            for r in pngs.iter().take(60) {
                md.push_str(&format!(
                    "**{}** ({} segments, K {})\n\n![{}](meshes/{}.png)\n\n",
                    r.id, r.segments, r.k, r.id, r.id
                ));
            }
            mesh_io::write_atomic(&vdir.join("report.md"), md.as_bytes())
                .map_err(|e| e.to_string())?;
        }
        index.push_str(&format!("- [{}]({}/report.md): {line}\n", v.name, v.name));
        lines.push(line);
    }
    std::fs::create_dir_all(&plan.out).map_err(|e| format!("{}: {e}", plan.out.display()))?;
    mesh_io::write_atomic(&plan.out.join("report.md"), index.as_bytes())
        .map_err(|e| e.to_string())?;
    Ok(lines)
}

fn git_commit() -> String {
    std::process::Command::new("git")
        .args(["rev-parse", "HEAD"])
        .output()
        .ok()
        .filter(|o| o.status.success())
        .map(|o| String::from_utf8_lossy(&o.stdout).trim().to_string())
        .unwrap_or_else(|| "unknown".into())
}

fn write_provenance(plan: &Plan, shard: Option<Shard>, seconds: f64) -> Result<(), String> {
    let mut stage_seconds: std::collections::BTreeMap<String, f64> = Default::default();
    let mut digests: std::collections::BTreeMap<String, String> = Default::default();
    for v in &plan.variants {
        for r in read_rows(plan, v)? {
            digests.insert(r.id.clone(), r.input_digest.clone());
            for t in &r.timings {
                *stage_seconds.entry(t.stage.clone()).or_default() += t.seconds;
            }
        }
    }
    let host = std::fs::read_to_string("/etc/hostname")
        .map(|s| s.trim().to_string())
        .unwrap_or_default();
    let prov = serde_json::json!({
        "tool": "smcmr",
        "tool_version": env!("CARGO_PKG_VERSION"),
        "git_commit": git_commit(),
        "manifest": plan.manifest,
        "variants": plan.variants,
        "meshes": plan.meshes.len(),
        "input_digests": digests,
        "machine": { "hostname": host, "cores": std::thread::available_parallelism().map(|n| n.get()).unwrap_or(1), "os": std::env::consts::OS, "arch": std::env::consts::ARCH, "threads": rayon::current_num_threads() },
        "last_shard": shard.map(|s| format!("{}/{}", s.index, s.count)),
        "last_run_wall_seconds": seconds,
        "stage_seconds_summed": stage_seconds,
    });
    let text = serde_json::to_string_pretty(&prov).map_err(|e| e.to_string())?;
    std::fs::create_dir_all(&plan.out).map_err(|e| format!("{}: {e}", plan.out.display()))?;
    mesh_io::write_atomic(&plan.out.join("provenance.json"), text.as_bytes())
        .map_err(|e| e.to_string())
}

/// Freshness of one work item's final labels.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Freshness {
    /// Every stage is in the cache.
    Fresh,
    /// Some upstream stages are cached, the labels are not.
    Stale,
    /// Nothing is cached.
    Missing,
}

/// Walks every item through the graph without computing anything (a dry cache); returns
/// per item `(variant, mesh, freshness, first missing stage)`. The keys looked up are left
/// in `dry.touched` (for `clean`).
///
/// # Errors
/// Unreadable meshes are reported per item as missing; only an unusable cache errors.
pub fn status(plan: &Plan, dry: &Cache) -> Vec<(String, String, Freshness, Option<String>)> {
    let mut out = Vec::new();
    for (vi, mi) in plan.items(None) {
        let v = &plan.variants[vi];
        let m = &plan.meshes[mi];
        let before = dry.stats.reused.load(Ordering::Relaxed);
        let r = stages::load_mesh(&m.path)
            .and_then(|input| segment::segment(input, &v.params, plan.k_for(v, m), dry));
        let hits = dry.stats.reused.load(Ordering::Relaxed) - before;
        let (f, stage) = match r {
            Ok(_) => (Freshness::Fresh, None),
            Err(e) => {
                let stage = e.strip_prefix(MISSING).map(str::to_string).unwrap_or(e);
                (
                    if hits > 0 {
                        Freshness::Stale
                    } else {
                        Freshness::Missing
                    },
                    Some(stage),
                )
            }
        };
        out.push((v.name.clone(), m.name.clone(), f, stage));
    }
    out
}
