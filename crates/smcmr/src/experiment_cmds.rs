//! Subcommands over many meshes: `psb`, `run`, `status`, `clean`, `report`, and
//! `evaluate` (one segmentation against its human ones).

use crate::args::{CleanArgs, EvaluateArgs, ManifestArg, PsbArgs, RunArgs};
use crate::cli::{out, Log};
use pipeline::manifest::{self, Freshness};
use pipeline::params::KChoice;
use pipeline::stages;
use pipeline::{psb, Cache, Error, Result};
use std::path::{Path, PathBuf};

/// `smcmr evaluate`.
pub fn evaluate(a: EvaluateArgs) -> Result<()> {
    let mesh = mesh_io::read(&a.mesh)?;
    let seg = mesh_io::seg::read(&a.seg)?;
    let mut files = Vec::new();
    for h in &a.human {
        if h.is_dir() {
            let mut v: Vec<PathBuf> = std::fs::read_dir(h)
                .map_err(|e| Error::file(h, e))?
                .filter_map(|e| e.ok().map(|e| e.path()))
                .filter(|p| p.extension().is_some_and(|x| x == "seg"))
                .collect();
            v.sort();
            if v.is_empty() {
                return Err(Error::file(h, "no .seg files in this folder"));
            }
            files.extend(v);
        } else {
            files.push(h.clone());
        }
    }
    let humans: Vec<Vec<u32>> = files
        .iter()
        .map(|f| mesh_io::seg::read(f))
        .collect::<std::result::Result<_, _>>()?;
    let s = evaluate::evaluate(&mesh, &seg, &humans).map_err(|e| Error::file(&a.seg, e))?;
    if a.json {
        let rec = serde_json::json!({ "seg": a.seg, "humans": files.len(), "segments": evaluate::segment_count(&seg), "scores": s });
        out!(
            "{}",
            serde_json::to_string_pretty(&rec).map_err(|e| Error::file(&a.seg, e))?
        );
    } else {
        out!(
            "{}: {} segments vs {} human segmentations",
            a.seg.display(),
            evaluate::segment_count(&seg),
            files.len()
        );
        out!(
            "1-RI {:.6}  HD {:.6} (Rm {:.6}, Rf {:.6})  GCE {:.6}  LCE {:.6}  CD {:.6}",
            s.ri_error,
            s.hd,
            s.rm,
            s.rf,
            s.gce,
            s.lce,
            s.cd
        );
    }
    Ok(())
}

/// `smcmr psb`: the benchmark as a manifest, K = k_mode per mesh unless `-k` is given.
pub fn psb(a: PsbArgs, log: &Log) -> Result<()> {
    let (p, set) = a.params.apply();
    stages::check_segmentation_flags(&p, &set)?;
    if a.k_range.is_some() && a.cache.is_none() {
        return Err(Error::Param(
            "psb --k-range needs --cache DIR: every K shares step 1 through it".into(),
        ));
    }
    let dir = match &a.psb {
        Some(d) => psb::locate(Some(&d.display().to_string()), Path::new("."))?,
        None => psb::locate(None, Path::new("."))?,
    };
    let k = match p.k {
        Some(KChoice::Fixed(k)) => manifest::KSource::Fixed(k),
        Some(KChoice::Auto) => manifest::KSource::Named("auto".into()),
        None => manifest::KSource::Named("k_mode".into()),
    };
    let mut m = manifest::Manifest {
        name: format!("smcmr psb ({:?})", p.feature).to_lowercase(),
        meshes: manifest::Meshes {
            paths: vec![],
            psb: Some(dir.display().to_string()),
            ids: a.ids,
            subset: a.subset,
        },
        k,
        params: pipeline::Params { k: None, ..p },
        sweep: Default::default(),
        output: manifest::Output {
            dir: a.out.display().to_string(),
            cache: a.cache.map(|c| c.display().to_string()).unwrap_or_default(),
            all_outputs: a.all_outputs,
            evaluate: !a.no_eval,
        },
        set: vec![],
    };
    // --k-range: one variant per K (folders k2, k3, ...), step 1 shared through the cache
    if let Some(ks) = &a.k_range {
        m.sweep_ks(&ks.0);
    }
    let plan = manifest::plan(m, Path::new("."))?;
    execute(&plan, None, log)
}

fn load_plan(path: &Path) -> Result<manifest::Plan> {
    let m = manifest::read(path)?;
    let base = path
        .parent()
        .filter(|p| !p.as_os_str().is_empty())
        .unwrap_or(Path::new("."));
    manifest::plan(m, base).map_err(|e| Error::Manifest(format!("{}: {e}", path.display())))
}

fn execute(plan: &manifest::Plan, shard: Option<manifest::Shard>, log: &Log) -> Result<()> {
    for w in &plan.warnings {
        log.info(&format!("warning: {w}"));
    }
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
    let s = manifest::run(plan, shard, !log.quiet, &cache, log.on_stage())?;
    for l in &s.overall {
        out!("{l}");
    }
    out!("{} mesh runs in {:.1}s wall", s.rows, s.seconds);
    log.cache_report(&cache);
    for f in &s.failures {
        eprintln!("smcmr: error: {f}");
    }
    if !s.failures.is_empty() {
        return Err(Error::Manifest(format!(
            "{} of {} mesh runs failed",
            s.failures.len(),
            s.failures.len() + s.rows
        )));
    }
    Ok(())
}

/// `smcmr run`.
pub fn run(a: RunArgs, log: &Log) -> Result<()> {
    let plan = load_plan(&a.manifest)?;
    let shard = a.shard.as_deref().map(manifest::Shard::parse).transpose()?;
    execute(&plan, shard, log)
}

/// `smcmr status`.
pub fn status(a: ManifestArg) -> Result<()> {
    let plan = load_plan(&a.manifest)?;
    let mut dry = Cache::new(plan.cache.as_deref())?;
    dry.dry = true;
    let (mut fresh, mut stale, mut missing) = (0, 0, 0);
    for r in manifest::status(&plan, &dry) {
        let from = r
            .missing_from
            .map_or(String::new(), |s| format!(" (from {s})"));
        let what = match r.freshness {
            Freshness::Fresh => {
                fresh += 1;
                "fresh".to_string()
            }
            Freshness::Stale => {
                stale += 1;
                format!("stale{from}")
            }
            Freshness::Missing => {
                missing += 1;
                match &r.error {
                    Some(e) => format!("missing: {e}"),
                    None => format!("missing{from}"),
                }
            }
        };
        out!("{}\t{}\t{what}", r.variant, r.mesh);
    }
    out!("{fresh} fresh, {stale} stale, {missing} missing");
    Ok(())
}

/// `smcmr clean`.
pub fn clean(a: CleanArgs, log: &Log) -> Result<()> {
    if a.manifests.is_empty() && !(a.all && a.cache.is_some()) {
        return Err(Error::Param(
            "clean needs manifests to keep (and/or --cache DIR), or --all --cache DIR".into(),
        ));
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

/// `smcmr report`.
pub fn report(a: ManifestArg) -> Result<()> {
    let plan = load_plan(&a.manifest)?;
    for l in manifest::report(&plan)? {
        out!("{l}");
    }
    Ok(())
}
