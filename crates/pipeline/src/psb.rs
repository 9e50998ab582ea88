//! The Princeton benchmark protocol: segment each mesh with K = k_mode (the most frequent
//! segment count among its human segmentations), evaluate it against every human
//! segmentation, and tabulate per mesh, per category and overall, with timings.

use crate::manifest::Row;
use serde::Serialize;
use std::path::{Path, PathBuf};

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

fn fmt_opt(s: Option<&evaluate::Scores>) -> String {
    s.map_or_else(|| "-\t-\t-\t-\t-\t-\t-".to_string(), fmt_scores)
}

fn fmt_scores(s: &evaluate::Scores) -> String {
    format!(
        "{:.4}\t{:.4}\t{:.4}\t{:.4}\t{:.4}\t{:.4}\t{:.4}",
        s.ri_error, s.hd, s.rm, s.rf, s.gce, s.lce, s.cd
    )
}

/// Writes `per_mesh.tsv`, `per_category.tsv`, `overall.tsv`, `timings.tsv` and `report.md`
/// into `out`; returns the overall line. Rows without scores (meshes with no human
/// segmentations) count in segments and timings but not in the score means.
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
            fmt_opt(r.scores.as_ref()),
            r.seconds
        ));
    }
    let mut cats: Vec<String> = rows.iter().map(|r| r.category.clone()).collect();
    cats.dedup();
    let mut pc = format!("category\tmeshes\tsegments\t{head}\n");
    let mut md = format!("# {label}\n\n| category | meshes | segments | 1-RI | HD | Rm | Rf | GCE | LCE | CD |\n|---|---|---|---|---|---|---|---|---|---|\n");
    for c in &cats {
        let sel: Vec<&Row> = rows.iter().filter(|r| &r.category == c).collect();
        let sc: Vec<evaluate::Scores> = sel.iter().filter_map(|r| r.scores).collect();
        let s = (!sc.is_empty()).then(|| evaluate::mean_scores(&sc));
        let segs = sel.iter().map(|r| r.segments as f64).sum::<f64>() / sel.len() as f64;
        pc.push_str(&format!(
            "{c}\t{}\t{segs:.2}\t{}\n",
            sel.len(),
            fmt_opt(s.as_ref())
        ));
        md.push_str(&format!(
            "| {c} | {} | {segs:.2} | {} |\n",
            sel.len(),
            fmt_opt(s.as_ref()).replace('\t', " | ")
        ));
    }
    let sc: Vec<evaluate::Scores> = rows.iter().filter_map(|r| r.scores).collect();
    let all = (!sc.is_empty()).then(|| evaluate::mean_scores(&sc));
    let segs = rows.iter().map(|r| r.segments as f64).sum::<f64>() / rows.len().max(1) as f64;
    let kmean = rows.iter().map(|r| r.k as f64).sum::<f64>() / rows.len().max(1) as f64;
    let secs: f64 = rows.iter().map(|r| r.seconds).sum();
    let ov = format!("meshes\tmean_k\tsegments\t{head}\tseconds_summed\n{}\t{kmean:.2}\t{segs:.2}\t{}\t{secs:.1}\n", rows.len(), fmt_opt(all.as_ref()));
    md.push_str(&format!("| **all** | {} | {segs:.2} | {} |\n\nMean K {kmean:.2}; segmentation seconds summed over meshes {secs:.1}.\n", rows.len(), fmt_opt(all.as_ref()).replace('\t', " | ")));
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
    let scores = all.map_or_else(
        || "no human segmentations to score against".to_string(),
        |a| {
            format!(
                "1-RI {:.4}, HD {:.4} (Rm {:.4}, Rf {:.4}), GCE {:.4}, LCE {:.4}, CD {:.4}",
                a.ri_error, a.hd, a.rm, a.rf, a.gce, a.lce, a.cd
            )
        },
    );
    Ok(format!(
        "{label}: {} meshes, mean K {kmean:.2}, segments {segs:.2}, {scores}",
        rows.len()
    ))
}
