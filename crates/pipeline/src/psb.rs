//! The Princeton benchmark protocol: segment each mesh with K = k_mode (the most frequent
//! segment count among its human segmentations), evaluate it against every human
//! segmentation, and tabulate per mesh, per category and overall, with timings.

use crate::error::{Error, Result};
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

/// A benchmark subset `R/M` (the ids with `id % M == R`): `Some((R, M))` when `s` is two
/// whole numbers with `0 <= R < M`, else `None`.
pub fn parse_subset(s: &str) -> Option<(u32, u32)> {
    let (r, m) = s.split_once('/')?;
    let (r, m) = (r.trim().parse::<u32>().ok()?, m.trim().parse::<u32>().ok()?);
    (r < m).then_some((r, m))
}

/// Reads `DIR/meshes.tsv`.
///
/// # Errors
/// One line naming the file and the bad line.
pub fn read_index(dir: &Path) -> Result<Vec<Entry>> {
    let p = dir.join("meshes.tsv");
    let text = std::fs::read_to_string(&p).map_err(|e| Error::file(&p, e))?;
    let mut out = Vec::new();
    for (i, line) in text.lines().enumerate().skip(1) {
        if line.trim().is_empty() {
            continue;
        }
        let c: Vec<&str> = line.split('\t').collect();
        let bad = || {
            Error::Manifest(format!(
                "{}: line {}: expected id, category, faces, vertices, human_segs, k_mode",
                p.display(),
                i + 1
            ))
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
pub fn human_segs(dir: &Path, id: u32) -> Result<Vec<Vec<u32>>> {
    let d = dir.join("seg").join(id.to_string());
    let mut files: Vec<PathBuf> = std::fs::read_dir(&d)
        .map_err(|e| Error::file(&d, e))?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|x| x == "seg"))
        .collect();
    files.sort();
    files.iter().map(|f| Ok(mesh_io::seg::read(f)?)).collect()
}

/// Finds the benchmark folder (one with `off/`, `seg/`, `meshes.tsv`): `spec` relative to
/// `base` when it is given and not `"auto"`; otherwise `$SMCMR_PSB`, then the first
/// `../shared/psb/unpack` found walking up from `base` (run to unpack it; it prints the
/// folder).
///
/// # Errors
/// [`Error::Manifest`] when the named folder is not a benchmark or none is found.
pub fn locate(spec: Option<&str>, base: &Path) -> Result<PathBuf> {
    let is_psb = |p: &Path| p.join("off").is_dir();
    if let Some(spec) = spec.filter(|s| *s != "auto") {
        let p = base.join(spec);
        return if is_psb(&p) {
            Ok(p)
        } else {
            Err(Error::Manifest(format!(
                "{}: not a benchmark folder (needs off/, seg/, meshes.tsv)",
                p.display()
            )))
        };
    }
    if let Some(p) = std::env::var_os("SMCMR_PSB")
        .map(PathBuf::from)
        .filter(|p| is_psb(p))
    {
        return Ok(p);
    }
    let mut dir = Some(base.canonicalize().unwrap_or_else(|_| base.to_path_buf()));
    while let Some(d) = dir {
        let u = d.join("../shared/psb/unpack");
        if u.exists() {
            let out = std::process::Command::new(&u)
                .output()
                .map_err(|e| Error::file(&u, e))?;
            let p = PathBuf::from(String::from_utf8_lossy(&out.stdout).trim());
            if is_psb(&p) {
                return Ok(p);
            }
        }
        dir = d.parent().map(Path::to_path_buf);
    }
    Err(Error::Manifest(
        "benchmark not found: pass --psb DIR or set SMCMR_PSB (or meshes.psb in a manifest) \
         to a folder with off/, seg/, meshes.tsv"
            .into(),
    ))
}
