//! Running a plan: work items on scoped threads through the shared cache, the per-mesh
//! rows and outputs, `provenance.json`, and `status` (the same walk on a dry cache).

use super::plan::{MeshItem, Plan, Shard, Variant};
use super::report::{read_rows, report};
use crate::cache::Cache;
use crate::error::{Error, Result};
use crate::psb;
use crate::segment::{self, Outputs};
use crate::stages::{self, OnStage, Timing};
use serde::{Deserialize, Serialize};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::Instant;

/// The result for one mesh of one variant.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Row {
    /// Mesh name.
    pub id: String,
    /// Category.
    pub category: String,
    /// K used (with `k = "auto"`, the chosen K).
    pub k: usize,
    /// Whether step 2 chose K (`k = "auto"`).
    #[serde(default)]
    pub k_auto: bool,
    /// The benchmark's k_mode, when the mesh has one (to compare an automatic K with).
    #[serde(default)]
    pub k_mode: Option<usize>,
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

/// `items` in the order the workers take them: within each variant (variants in order,
/// so that two workers rarely need the same mesh's artifacts at once), the largest mesh
/// file first. Why: the items are independent and each is written on its own, so only
/// the wall time depends on the order; taking the longest jobs first keeps a long mesh
/// from running alone at the end (the longest-processing-time rule). File size stands in
/// for the work; an unreadable file counts as empty (its item fails when it runs).
fn largest_first(plan: &Plan, mut items: Vec<(usize, usize)>) -> Vec<(usize, usize)> {
    let size: Vec<u64> = plan
        .meshes
        .iter()
        .map(|m| std::fs::metadata(&m.path).map_or(0, |md| md.len()))
        .collect();
    items.sort_by_key(|&(v, m)| (v, std::cmp::Reverse(size[m])));
    items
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
    on_stage: Option<OnStage>,
) -> Result<RunSummary> {
    let items = largest_first(plan, plan.items(shard));
    let total = items.len();
    // temporaries of an earlier run killed mid-write (its process is gone)
    mesh_io::remove_stale_temporaries(&plan.out);
    for v in &plan.variants {
        let vdir = plan.variant_dir(v);
        for d in [vdir.clone(), vdir.join("rows"), vdir.join("meshes")] {
            mesh_io::remove_stale_temporaries(&d);
        }
    }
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
            ..Outputs::default()
        }
    };
    // Work items run on plain scoped threads, not on rayon's pool: the stages use rayon
    // inside, and a rayon worker waiting for its sub-jobs may steal another work item; if
    // that item needs a cache key the worker itself is computing, it would wait on itself.
    let next = AtomicUsize::new(0);
    let results: std::sync::Mutex<Vec<Result<()>>> = std::sync::Mutex::new(Vec::new());
    let workers = rayon::current_num_threads().clamp(1, total.max(1));
    std::thread::scope(|scope| {
        for _ in 0..workers {
            scope.spawn(|| loop {
                let i = next.fetch_add(1, Ordering::Relaxed);
                let Some(&(vi, mi)) = items.get(i) else { break };
                let v = &plan.variants[vi];
                let m = &plan.meshes[mi];
                let r = run_item(plan, v, m, outputs, cache, on_stage);
                let n = done.fetch_add(1, Ordering::Relaxed) + 1;
                if progress {
                    let el = start.elapsed().as_secs_f64();
                    let eta = el / n as f64 * (total - n) as f64;
                    let what = match &r {
                        Ok(row) => format!(
                            "{} {}: {} segments (K {}{}){}",
                            v.name,
                            row.id,
                            row.segments,
                            row.k,
                            if row.k_auto { " auto" } else { "" },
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
    let failures: Vec<String> = results
        .into_iter()
        .filter_map(|r| r.err().map(|e| e.to_string()))
        .collect();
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
    on_stage: Option<OnStage>,
) -> Result<Row> {
    let t = Instant::now();
    let input = stages::load_mesh(&m.path)?;
    let digest = input.digest.clone();
    let k = plan.k_for(v, m);
    let s = segment::segment(input, &v.params, k, None, cache, on_stage)?;
    let seconds = t.elapsed().as_secs_f64();
    let scores = match (&plan.psb, m.psb_id) {
        (Some(dir), Some(id)) if plan.manifest.output.evaluate => {
            let humans = psb::human_segs(dir, id)?;
            Some(
                evaluate::evaluate(&s.input.mesh, &s.face_labels, &humans)
                    .map_err(|e| Error::stage(&s.input.source, "evaluate", e))?,
            )
        }
        _ => None,
    };
    let vdir = plan.variant_dir(v);
    segment::write_outputs(
        &vdir.join("meshes"),
        &s,
        outputs,
        serde_json::json!({ "scores": scores, "variant": v.name }),
    )?;
    let row = Row {
        id: m.name.clone(),
        category: m.category.clone(),
        k: s.k,
        k_auto: s.k_auto.is_some(),
        k_mode: m.k_mode,
        segments: evaluate::segment_count(&s.face_labels),
        scores,
        seconds,
        timings: s.timings,
        input_digest: digest,
    };
    let rows = vdir.join("rows");
    std::fs::create_dir_all(&rows).map_err(|e| Error::file(&rows, e))?;
    let path = rows.join(format!("{}.json", m.name));
    let text = serde_json::to_string(&row).map_err(|e| Error::file(&path, e))?;
    mesh_io::write_atomic(&path, text.as_bytes())?;
    Ok(row)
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

/// A variant as `provenance.json` records it: every parameter's effective value.
#[derive(Serialize)]
struct VariantRecord {
    name: String,
    params: crate::Params,
    /// alpha per part (`params.alpha` is null when the parts of spectral+sdf differ)
    alpha_by_part: std::collections::BTreeMap<String, f64>,
    k: Option<usize>,
}

fn write_provenance(plan: &Plan, shard: Option<Shard>, seconds: f64) -> Result<()> {
    let mut stage_seconds: std::collections::BTreeMap<String, f64> = Default::default();
    let mut digests: std::collections::BTreeMap<String, String> = Default::default();
    // per variant with `k = "auto"`: the K chosen for each mesh
    let mut chosen: std::collections::BTreeMap<String, std::collections::BTreeMap<String, usize>> =
        Default::default();
    for v in &plan.variants {
        for r in read_rows(plan, v)? {
            if r.k_auto {
                chosen
                    .entry(v.name.clone())
                    .or_default()
                    .insert(r.id.clone(), r.k);
            }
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
        "variants": plan.variants.iter().map(|v| VariantRecord {
            name: v.name.clone(),
            params: v.params.effective(v.k),
            alpha_by_part: v.params.alpha_by_part(),
            k: v.k,
        }).collect::<Vec<_>>(),
        "k": plan.manifest.k,
        "k_auto_chosen": chosen,
        "meshes": plan.meshes.len(),
        "input_digests": digests,
        "machine": { "hostname": host, "cores": std::thread::available_parallelism().map(|n| n.get()).unwrap_or(1), "os": std::env::consts::OS, "arch": std::env::consts::ARCH, "threads": rayon::current_num_threads() },
        "last_shard": shard.map(|s| format!("{}/{}", s.index, s.count)),
        "last_run_wall_seconds": seconds,
        "stage_seconds_summed": stage_seconds,
    });
    let path = plan.out.join("provenance.json");
    let text = serde_json::to_string_pretty(&prov).map_err(|e| Error::file(&path, e))?;
    std::fs::create_dir_all(&plan.out).map_err(|e| Error::file(&plan.out, e))?;
    Ok(mesh_io::write_atomic(&path, text.as_bytes())?)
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

/// One work item's state, as `status` prints it.
#[derive(Clone, Debug, PartialEq)]
pub struct StatusRow {
    /// Variant name.
    pub variant: String,
    /// Mesh name.
    pub mesh: String,
    /// Whether its labels are cached.
    pub freshness: Freshness,
    /// The first stage not in the cache, when one is missing.
    pub missing_from: Option<&'static str>,
    /// Why the item cannot run at all (unreadable mesh, bad K), when it cannot.
    pub error: Option<String>,
}

/// Walks every item through the graph without computing anything (a dry cache); the keys
/// looked up are left in `dry.touched` (for `clean`). An item whose mesh cannot be read
/// is reported as missing with its error.
pub fn status(plan: &Plan, dry: &Cache) -> Vec<StatusRow> {
    let mut out = Vec::new();
    for (vi, mi) in plan.items(None) {
        let v = &plan.variants[vi];
        let m = &plan.meshes[mi];
        let before = dry.stats.reused.load(Ordering::Relaxed);
        let r = stages::load_mesh(&m.path).and_then(|input| {
            segment::segment(input, &v.params, plan.k_for(v, m), None, dry, None)
        });
        let hits = dry.stats.reused.load(Ordering::Relaxed) - before;
        let (freshness, missing_from, error) = match r {
            Ok(_) => (Freshness::Fresh, None, None),
            Err(Error::NotCached { stage }) if hits > 0 => (Freshness::Stale, Some(stage), None),
            Err(Error::NotCached { stage }) => (Freshness::Missing, Some(stage), None),
            Err(e) => (Freshness::Missing, None, Some(e.to_string())),
        };
        out.push(StatusRow {
            variant: v.name.clone(),
            mesh: m.name.clone(),
            freshness,
            missing_from,
            error,
        });
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::manifest::{parse, plan};
    use std::path::Path;

    #[test]
    fn status_reports_missing_then_stale_then_fresh() {
        let base = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../fixtures");
        let dir = std::env::temp_dir().join(format!("smcmr-status-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        let text = "[meshes]\npaths = [\"cube.obj\"]\n[params]\nfeature = \"sdf\"\nrays = 6\n";
        let p = plan(parse(text, "t.toml").unwrap(), &base).unwrap();
        let dry = |c: &Cache| {
            let mut d = Cache::new(c.dir()).unwrap();
            d.dry = true;
            status(&p, &d)
        };
        let cache = Cache::new(Some(&dir)).unwrap();
        let s = dry(&cache);
        assert_eq!(s[0].freshness, Freshness::Missing);
        assert_eq!(s[0].missing_from, Some("sdf"));
        // compute u* only: the item is then stale from `cluster`
        let m = stages::load_mesh(&base.join("cube.obj")).unwrap();
        let mut run = stages::Run::new(&cache, &m, &p.variants[0].params, 4);
        run.get(stages::Stage::Solve).unwrap();
        let s = dry(&cache);
        assert_eq!(
            (s[0].freshness, s[0].missing_from),
            (Freshness::Stale, Some("cluster"))
        );
        run.get(stages::Stage::Labels).unwrap();
        assert_eq!(dry(&cache)[0].freshness, Freshness::Fresh);
        let _ = std::fs::remove_dir_all(&dir);
    }

    /// Within each variant, the largest mesh file first; variants stay in order, and
    /// every item is there once.
    #[test]
    fn items_run_largest_mesh_first_within_each_variant() {
        let base = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../fixtures");
        let text = "[meshes]\npaths = [\"cube.obj\", \"snowman.off\", \"dumbbell.ply\"]\n[params]\nfeature = \"sdf\"\n[sweep]\nrays = [4, 6]\n";
        let p = plan(parse(text, "t.toml").unwrap(), &base).unwrap();
        let size = |m: usize| std::fs::metadata(&p.meshes[m].path).unwrap().len();
        let items = largest_first(&p, p.items(None));
        assert_eq!(items.len(), 6);
        let mut sorted = items.clone();
        sorted.sort();
        let mut all = p.items(None);
        all.sort();
        assert_eq!(sorted, all);
        for w in items.windows(2) {
            let ((v0, m0), (v1, m1)) = (w[0], w[1]);
            assert!(v0 < v1 || (v0 == v1 && size(m0) >= size(m1)), "{items:?}");
        }
        // the fixtures' sizes differ, so the order is not the manifest's
        assert_ne!(items, p.items(None));
    }
}
