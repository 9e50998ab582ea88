//! Shared test helpers: an icosphere generator, seeded Gaussian noise, dense reference
//! solves and the Princeton benchmark locator.
#![allow(dead_code, clippy::needless_range_loop)]

use mesh_io::{Mesh, VertexGraph};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::path::PathBuf;

/// Unit icosphere: the icosahedron subdivided `level` times (10 * 4^level + 2 vertices).
pub fn icosphere(level: u32) -> Mesh {
    curvature::shapes::icosphere(1.0, level).expect("valid icosphere parameters")
}

/// Seeded RNG.
pub fn rng(seed: u64) -> ChaCha8Rng {
    ChaCha8Rng::seed_from_u64(seed)
}

/// Standard normal sample (Box-Muller).
pub fn gauss(r: &mut ChaCha8Rng) -> f64 {
    let u1: f64 = r.gen_range(f64::EPSILON..1.0);
    let u2: f64 = r.gen::<f64>();
    (-2.0 * u1.ln()).sqrt() * (2.0 * std::f64::consts::PI * u2).cos()
}

/// Band label 0/1/2 of a unit-sphere point by z (thirds of the sphere's area).
pub fn band(p: &[f64; 3]) -> usize {
    if p[2] < -1.0 / 3.0 {
        0
    } else if p[2] < 1.0 / 3.0 {
        1
    } else {
        2
    }
}

/// Fraction of vertices whose value, rounded to the nearest of 0, 1, 2, equals the label.
pub fn threshold_accuracy(x: &[f64], labels: &[usize]) -> f64 {
    let ok = x
        .iter()
        .zip(labels)
        .filter(|(&v, &l)| {
            let t = if v < 0.5 {
                0
            } else if v < 1.5 {
                1
            } else {
                2
            };
            t == l
        })
        .count();
    ok as f64 / labels.len() as f64
}

/// Dense `(I + L_c) u = f` solved by Gaussian elimination with partial pivoting, where
/// `L_c` is the graph Laplacian with per-entry coefficients `coef` (aligned with the CSR).
pub fn dense_laplacian_solve(g: &VertexGraph, coef: &[f64], f: &[f64]) -> Vec<f64> {
    let n = g.n_vertices();
    let mut a = vec![vec![0.0; n + 1]; n];
    for l in 0..n {
        a[l][l] = 1.0;
        a[l][n] = f[l];
        for e in g.offsets[l]..g.offsets[l + 1] {
            let j = g.neighbors[e] as usize;
            a[l][l] += coef[e];
            a[l][j] -= coef[e];
        }
    }
    for c in 0..n {
        let piv = (c..n)
            .max_by(|&i, &k| a[i][c].abs().total_cmp(&a[k][c].abs()))
            .unwrap();
        a.swap(c, piv);
        for r in c + 1..n {
            let fac = a[r][c] / a[c][c];
            if fac != 0.0 {
                for k in c..=n {
                    a[r][k] -= fac * a[c][k];
                }
            }
        }
    }
    let mut x = vec![0.0; n];
    for r in (0..n).rev() {
        let mut s = a[r][n];
        for k in r + 1..n {
            s -= a[r][k] * x[k];
        }
        x[r] = s / a[r][r];
    }
    x
}

/// Max-norm of the difference of two vectors.
pub fn max_diff(a: &[f64], b: &[f64]) -> f64 {
    a.iter()
        .zip(b)
        .fold(0.0f64, |m, (x, y)| m.max((x - y).abs()))
}

/// The Princeton benchmark folder, or `None` (with a printed message) when `/work/shared`
/// (`../shared` from the repo root) is absent. Honors `SMCMR_PSB`, else `../../target/psb`,
/// unpacking it there if needed.
pub fn psb_dir() -> Option<PathBuf> {
    let shared = PathBuf::from("../../../shared");
    if !shared.is_dir() {
        eprintln!("SKIP: ../shared (the Princeton benchmark) is absent");
        return None;
    }
    if let Ok(p) = std::env::var("SMCMR_PSB") {
        let p = PathBuf::from(p);
        if p.join("off").is_dir() {
            return Some(p);
        }
    }
    let local = PathBuf::from("../../target/psb");
    if local.join(".complete").is_file() {
        return Some(local);
    }
    let out = std::process::Command::new(shared.join("psb/unpack"))
        .arg(&local)
        .output()
        .ok()?;
    if !out.status.success() {
        eprintln!(
            "SKIP: unpacking the benchmark failed: {}",
            String::from_utf8_lossy(&out.stderr)
        );
        return None;
    }
    Some(PathBuf::from(
        String::from_utf8_lossy(&out.stdout).trim().to_string(),
    ))
}
