//! The Princeton benchmark protocol: segment each mesh with K = k_mode (the most frequent
//! segment count among its human segmentations), evaluate it against every human
//! segmentation, and tabulate per mesh, per category and overall, with timings.

use crate::cache::Cache;
use crate::params::Params;
use crate::segment::{self, Outputs};
use crate::stages;
use rayon::prelude::*;
use serde::Serialize;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::Instant;

/// One row of `meshes.tsv`.
#[derive(Clone, Debug, Serialize)]
pub struct Entry {
    /// Mesh id.
    pub id: u32,
    /// Category name.
    pub category: String,
    /// k_mode.
    pub k_mode: usize,
}

/// Reads `DIR/meshes.tsv`.
///
/// # Errors
/// One line naming the file and the bad line.
pub fn read_index(dir: &Path) -> Result<Vec<Entry>, String> {
    let p = dir.join("meshes.tsv");
    let text = std::fs::read_to_string(&p).map_err(|e| format!("{}: {e}", p.display()))?;
    let mut out = Vec::new();
    for (i, line) in text.lines().enumerate().skip(1) {
        if line.trim().is_empty() {
            continue;
        }
        let c: Vec<&str> = line.split('\t').collect();
        let bad = || {
            format!(
                "{}: line {}: expected id, category, faces, vertices, human_segs, k_mode",
                p.display(),
                i + 1
            )
        };
        if c.len() < 6 {
            return Err(bad());
        }
        out.push(Entry {
            id: c[0].parse().map_err(|_| bad())?,
            category: c[1].to_string(),
            k_mode: c[5].parse().map_err(|_| bad())?,
        });
    }
    Ok(out)
}

/// The human segmentations of mesh `id`: `DIR/seg/ID/*.seg`, sorted by name.
///
/// # Errors
/// Missing folder or unreadable file.
pub fn human_segs(dir: &Path, id: u32) -> Result<Vec<Vec<u32>>, String> {
    let d = dir.join("seg").join(id.to_string());
    let mut files: Vec<PathBuf> = std::fs::read_dir(&d)
        .map_err(|e| format!("{}: {e}", d.display()))?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|x| x == "seg"))
        .collect();
    files.sort();
    files
        .iter()
        .map(|f| mesh_io::seg::read(f).map_err(|e| e.to_string()))
        .collect()
}

/// The result for one benchmark mesh.
#[derive(Clone, Debug, Serialize)]
pub struct Row {
    /// Mesh id.
    pub id: u32,
    /// Category.
    pub category: String,
    /// K used.
    pub k: usize,
    /// Segments in the result.
    pub segments: usize,
    /// Scores averaged over the human segmentations.
    pub scores: evaluate::Scores,
    /// Wall seconds for the segmentation.
    pub seconds: f64,
    /// Per-stage seconds.
    pub timings: Vec<segment::Timing>,
}

/// Options of a benchmark run.
pub struct RunOptions<'a> {
    /// Benchmark folder.
    pub psb: &'a Path,
    /// Ids to run (in order).
    pub ids: Vec<u32>,
    /// Fixed K for every mesh instead of k_mode.
    pub fixed_k: Option<usize>,
    /// Where per-mesh outputs and tables go.
    pub out: &'a Path,
    /// Which per-mesh files to write.
    pub outputs: Outputs,
    /// Print progress to stderr.
    pub progress: bool,
}

/// Runs the protocol. Meshes run in parallel on the current rayon pool; a failing mesh is
/// reported and the others complete.
///
/// # Errors
/// Only for a missing index; per-mesh failures are returned in the second element.
pub fn run(
    opts: &RunOptions,
    params: &Params,
    cache: &Cache,
) -> Result<(Vec<Row>, Vec<String>), String> {
    let index = read_index(opts.psb)?;
    let entries: Vec<Entry> = opts
        .ids
        .iter()
        .filter_map(|id| index.iter().find(|e| e.id == *id).cloned())
        .collect();
    let total = entries.len();
    let done = AtomicUsize::new(0);
    let start = Instant::now();
    let results: Vec<Result<Row, String>> = entries
        .par_iter()
        .map(|e| {
            let r = run_one(opts, e, params, cache);
            let n = done.fetch_add(1, Ordering::Relaxed) + 1;
            if opts.progress {
                let el = start.elapsed().as_secs_f64();
                let eta = el / n as f64 * (total - n) as f64;
                let what = match &r {
                    Ok(row) => format!(
                        "mesh {} 1-RI {:.3} segs {}/{}",
                        row.id, row.scores.ri_error, row.segments, row.k
                    ),
                    Err(err) => format!("FAILED {err}"),
                };
                eprintln!("[{n}/{total}] {el:.0}s elapsed, ETA {eta:.0}s: {what}");
            }
            r
        })
        .collect();
    let mut rows = Vec::new();
    let mut failures = Vec::new();
    for r in results {
        match r {
            Ok(row) => rows.push(row),
            Err(e) => failures.push(e),
        }
    }
    rows.sort_by_key(|r| r.id);
    Ok((rows, failures))
}

fn run_one(opts: &RunOptions, e: &Entry, params: &Params, cache: &Cache) -> Result<Row, String> {
    let t = Instant::now();
    let input = stages::load_mesh(&opts.psb.join("off").join(format!("{}.off", e.id)))?;
    let k = opts.fixed_k.unwrap_or(e.k_mode);
    let s = segment::segment(input, params, Some(k), cache)?;
    let seconds = t.elapsed().as_secs_f64();
    let humans = human_segs(opts.psb, e.id)?;
    let scores = evaluate::evaluate(&s.input.mesh, &s.face_labels, &humans)
        .map_err(|err| format!("mesh {}: evaluate: {err}", e.id))?;
    segment::write_outputs(
        &opts.out.join("meshes"),
        &s,
        params,
        opts.outputs,
        serde_json::json!({ "scores": scores }),
    )?;
    Ok(Row {
        id: e.id,
        category: e.category.clone(),
        k,
        segments: evaluate::segment_count(&s.face_labels),
        scores,
        seconds,
        timings: s.timings,
    })
}

fn fmt_scores(s: &evaluate::Scores) -> String {
    format!(
        "{:.4}\t{:.4}\t{:.4}\t{:.4}\t{:.4}\t{:.4}\t{:.4}",
        s.ri_error, s.hd, s.rm, s.rf, s.gce, s.lce, s.cd
    )
}

/// Writes `per_mesh.tsv`, `per_category.tsv`, `overall.tsv` and `report.md` into `out`;
/// returns the overall line.
///
/// # Errors
/// A file that cannot be written.
pub fn write_tables(out: &Path, rows: &[Row], label: &str) -> Result<String, String> {
    std::fs::create_dir_all(out).map_err(|e| format!("{}: {e}", out.display()))?;
    let head = "1-RI\tHD\tRm\tRf\tGCE\tLCE\tCD";
    let mut pm = format!("id\tcategory\tk\tsegments\t{head}\tseconds\n");
    for r in rows {
        pm.push_str(&format!(
            "{}\t{}\t{}\t{}\t{}\t{:.3}\n",
            r.id,
            r.category,
            r.k,
            r.segments,
            fmt_scores(&r.scores),
            r.seconds
        ));
    }
    let mut cats: Vec<String> = rows.iter().map(|r| r.category.clone()).collect();
    cats.dedup();
    let mut pc = format!("category\tmeshes\tsegments\t{head}\n");
    let mut md = format!("# {label}\n\n| category | meshes | segments | 1-RI | HD | Rm | Rf | GCE | LCE | CD |\n|---|---|---|---|---|---|---|---|---|---|\n");
    for c in &cats {
        let sel: Vec<&Row> = rows.iter().filter(|r| &r.category == c).collect();
        let s = evaluate::mean_scores(&sel.iter().map(|r| r.scores.clone()).collect::<Vec<_>>());
        let segs = sel.iter().map(|r| r.segments as f64).sum::<f64>() / sel.len() as f64;
        pc.push_str(&format!(
            "{c}\t{}\t{segs:.2}\t{}\n",
            sel.len(),
            fmt_scores(&s)
        ));
        md.push_str(&format!(
            "| {c} | {} | {segs:.2} | {} |\n",
            sel.len(),
            fmt_scores(&s).replace('\t', " | ")
        ));
    }
    let all = evaluate::mean_scores(&rows.iter().map(|r| r.scores.clone()).collect::<Vec<_>>());
    let segs = rows.iter().map(|r| r.segments as f64).sum::<f64>() / rows.len().max(1) as f64;
    let kmean = rows.iter().map(|r| r.k as f64).sum::<f64>() / rows.len().max(1) as f64;
    let secs: f64 = rows.iter().map(|r| r.seconds).sum();
    let ov = format!("meshes\tmean_k\tsegments\t{head}\tseconds_summed\n{}\t{kmean:.2}\t{segs:.2}\t{}\t{secs:.1}\n", rows.len(), fmt_scores(&all));
    md.push_str(&format!("| **all** | {} | {segs:.2} | {} |\n\nMean K {kmean:.2}; segmentation seconds summed over meshes {secs:.1}.\n", rows.len(), fmt_scores(&all).replace('\t', " | ")));
    // per-stage sums
    let mut stage_sums: Vec<(String, f64)> = Vec::new();
    for r in rows {
        for t in &r.timings {
            match stage_sums.iter_mut().find(|(s, _)| s == &t.stage) {
                Some(e) => e.1 += t.seconds,
                None => stage_sums.push((t.stage.clone(), t.seconds)),
            }
        }
    }
    let mut ts = String::from("stage\tseconds_summed\n");
    for (s, v) in &stage_sums {
        ts.push_str(&format!("{s}\t{v:.2}\n"));
    }
    for (f, c) in [
        ("per_mesh.tsv", &pm),
        ("per_category.tsv", &pc),
        ("overall.tsv", &ov),
        ("report.md", &md),
        ("timings.tsv", &ts),
    ] {
        mesh_io::write_atomic(&out.join(f), c.as_bytes()).map_err(|e| e.to_string())?;
    }
    Ok(format!("{label}: {} meshes, mean K {kmean:.2}, segments {segs:.2}, 1-RI {:.4}, HD {:.4} (Rm {:.4}, Rf {:.4}), GCE {:.4}, LCE {:.4}, CD {:.4}", rows.len(), all.ri_error, all.hd, all.rm, all.rf, all.gce, all.lce, all.cd))
}
