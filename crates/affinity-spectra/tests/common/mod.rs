//! Shared test helpers: graph Laplacians from edge lists, benchmark location.

#![allow(dead_code)]

use affinity_spectra::SymCsr;
use std::path::{Path, PathBuf};

/// Graph Laplacian `D - W` of an undirected weighted edge list on `n` vertices.
pub fn laplacian(n: usize, edges: &[(usize, usize, f64)]) -> SymCsr {
    let mut rows: Vec<Vec<(u32, f64)>> = vec![Vec::new(); n];
    let mut diag = vec![0.0; n];
    for &(a, b, w) in edges {
        rows[a].push((b as u32, -w));
        rows[b].push((a as u32, -w));
        diag[a] += w;
        diag[b] += w;
    }
    let (mut offsets, mut cols, mut vals) = (vec![0], Vec::new(), Vec::new());
    for i in 0..n {
        rows[i].push((i as u32, diag[i]));
        rows[i].sort_by_key(|e| e.0);
        for &(c, v) in &rows[i] {
            cols.push(c);
            vals.push(v);
        }
        offsets.push(cols.len());
    }
    SymCsr::new(n, offsets, cols, vals).unwrap()
}

pub fn path(n: usize) -> SymCsr {
    laplacian(n, &(0..n - 1).map(|i| (i, i + 1, 1.0)).collect::<Vec<_>>())
}

pub fn cycle(n: usize) -> SymCsr {
    laplacian(
        n,
        &(0..n).map(|i| (i, (i + 1) % n, 1.0)).collect::<Vec<_>>(),
    )
}

pub fn grid(m: usize) -> SymCsr {
    let mut e = Vec::new();
    for j in 0..m {
        for i in 0..m {
            if i + 1 < m {
                e.push((j * m + i, j * m + i + 1, 1.0));
            }
            if j + 1 < m {
                e.push((j * m + i, (j + 1) * m + i, 1.0));
            }
        }
    }
    laplacian(m * m, &e)
}

/// The Princeton benchmark folder, or `None` (with a printed message) when it is absent:
/// `SMCMR_PSB`, else `../../target/psb`, else `../../../shared/psb/unpack`; skipped when
/// `../../../shared` does not exist (cargo runs tests in the crate folder).
pub fn psb() -> Option<PathBuf> {
    if let Ok(p) = std::env::var("SMCMR_PSB") {
        return Some(PathBuf::from(p));
    }
    let shared = Path::new("../../../shared");
    if !shared.exists() {
        println!("SKIP: ../shared (benchmark) is absent");
        return None;
    }
    let local = Path::new("../../target/psb");
    if local.join("meshes.tsv").exists() {
        return Some(local.to_path_buf());
    }
    let out = std::process::Command::new(shared.join("psb/unpack"))
        .output()
        .ok()?;
    let p = PathBuf::from(String::from_utf8_lossy(&out.stdout).trim());
    if p.join("off").exists() {
        Some(p)
    } else {
        println!("SKIP: benchmark unpack did not give a folder");
        None
    }
}

pub fn max_residual(l: &SymCsr, values: &[f64], vecs: &[Vec<f64>]) -> f64 {
    values
        .iter()
        .zip(vecs)
        .map(|(lam, v)| {
            let lv = l.matvec(v).unwrap();
            lv.iter()
                .zip(v)
                .map(|(a, b)| (a - lam * b).powi(2))
                .sum::<f64>()
                .sqrt()
        })
        .fold(0.0, f64::max)
}

pub fn max_orthogonality_error(vecs: &[Vec<f64>]) -> f64 {
    let mut worst = 0.0f64;
    for (i, a) in vecs.iter().enumerate() {
        for (j, b) in vecs.iter().enumerate() {
            let d: f64 = a.iter().zip(b).map(|(x, y)| x * y).sum();
            worst = worst.max((d - if i == j { 1.0 } else { 0.0 }).abs());
        }
    }
    worst
}
