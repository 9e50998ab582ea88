//! The per-mesh rows of a run and what is made from them: `per_mesh.tsv`,
//! `per_category.tsv`, `overall.tsv`, `timings.tsv` and `report.md` per variant, and the
//! index `report.md` of a plan.

use super::plan::{Plan, Variant};
use super::runner::Row;
use crate::error::{Error, Result};
use std::path::Path;

/// Reads every row a variant's folder holds (from any shard), in the plan's mesh order.
///
/// # Errors
/// A damaged row file.
pub fn read_rows(plan: &Plan, v: &Variant) -> Result<Vec<Row>> {
    let dir = plan.variant_dir(v).join("rows");
    let mut rows = Vec::new();
    for m in &plan.meshes {
        let p = dir.join(format!("{}.json", m.name));
        if p.is_file() {
            let text = std::fs::read_to_string(&p).map_err(|e| Error::file(&p, e))?;
            rows.push(serde_json::from_str(&text).map_err(|e| Error::file(&p, e))?);
        }
    }
    Ok(rows)
}

/// Writes each variant's tables and `report.md` (with previews when present) from the rows
/// present; returns one overall line per variant.
///
/// # Errors
/// Unwritable files.
pub fn report(plan: &Plan) -> Result<Vec<String>> {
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
        let line = write_tables(&vdir, &rows, &v.name)?;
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
            mesh_io::write_atomic(&vdir.join("report.md"), md.as_bytes())?;
        }
        index.push_str(&format!("- [{}]({}/report.md): {line}\n", v.name, v.name));
        lines.push(line);
    }
    std::fs::create_dir_all(&plan.out).map_err(|e| Error::file(&plan.out, e))?;
    mesh_io::write_atomic(&plan.out.join("report.md"), index.as_bytes())?;
    Ok(lines)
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
pub fn write_tables(out: &Path, rows: &[Row], label: &str) -> Result<String> {
    std::fs::create_dir_all(out).map_err(|e| Error::file(out, e))?;
    let head = "1-RI\tHD\tRm\tRf\tGCE\tLCE\tCD";
    // with `k = "auto"` the K column is the chosen K, beside the benchmark's k_mode
    let auto = rows.iter().any(|r| r.k_auto);
    let mut pm = if auto {
        format!("id\tcategory\tk_auto\tk_mode\tsegments\t{head}\tseconds\n")
    } else {
        format!("id\tcategory\tk\tsegments\t{head}\tseconds\n")
    };
    for r in rows {
        let k = if auto {
            format!(
                "{}\t{}",
                r.k,
                r.k_mode.map_or("-".to_string(), |k| k.to_string())
            )
        } else {
            r.k.to_string()
        };
        pm.push_str(&format!(
            "{}\t{}\t{k}\t{}\t{}\t{:.3}\n",
            r.id,
            r.category,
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
    let k_auto = auto.then(|| k_auto_summary(rows)).flatten();
    if let Some((mean_abs, hist)) = &k_auto {
        md.push_str(&format!(
            "\nK chosen automatically: mean |K_auto - k_mode| {mean_abs:.2}.\n\n| K_auto - k_mode | meshes |\n|---|---|\n"
        ));
        for (d, n) in hist {
            md.push_str(&format!("| {d:+} | {n} |\n"));
        }
    }
    let mut ts = String::from("stage\tseconds_summed\n");
    for (s, v) in &stage_sums {
        ts.push_str(&format!("{s}\t{v:.2}\n"));
    }
    if let Some((mean_abs, hist)) = &k_auto {
        let mut t =
            format!("# mean |K_auto - k_mode| {mean_abs:.4}\nk_auto_minus_k_mode\tmeshes\n");
        for (d, n) in hist {
            t.push_str(&format!("{d}\t{n}\n"));
        }
        mesh_io::write_atomic(&out.join("k_auto.tsv"), t.as_bytes())?;
    }
    for (f, c) in [
        ("per_mesh.tsv", &pm),
        ("per_category.tsv", &pc),
        ("overall.tsv", &ov),
        ("report.md", &md),
        ("timings.tsv", &ts),
    ] {
        mesh_io::write_atomic(&out.join(f), c.as_bytes())?;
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
    let auto_note = k_auto.map_or(String::new(), |(m, _)| {
        format!(" (K auto: mean |K_auto - k_mode| {m:.2})")
    });
    Ok(format!(
        "{label}: {} meshes, mean K {kmean:.2}{auto_note}, segments {segs:.2}, {scores}",
        rows.len()
    ))
}

/// Over the rows whose K was chosen automatically and that have a k_mode: the mean of
/// |K_auto - k_mode| and the histogram of K_auto - k_mode (difference -> meshes, ascending).
fn k_auto_summary(rows: &[Row]) -> Option<(f64, Vec<(i64, usize)>)> {
    let diffs: Vec<i64> = rows
        .iter()
        .filter(|r| r.k_auto)
        .filter_map(|r| r.k_mode.map(|m| r.k as i64 - m as i64))
        .collect();
    if diffs.is_empty() {
        return None;
    }
    let mean = diffs.iter().map(|d| d.abs() as f64).sum::<f64>() / diffs.len() as f64;
    let mut hist = std::collections::BTreeMap::new();
    for d in diffs {
        *hist.entry(d).or_insert(0) += 1;
    }
    Some((mean, hist.into_iter().collect()))
}
