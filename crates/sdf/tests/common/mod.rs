//! Test meshes and the PSB locator shared by the integration tests.
#![allow(dead_code)]

use mesh_io::Mesh;
use std::path::PathBuf;

/// Vertices and triangles of a mesh part.
pub type Part = (Vec<[f64; 3]>, Vec<[u32; 3]>);

/// Icosphere of `radius` centred at `c`, `level` midpoint subdivisions (20 * 4^level
/// faces), outward counter-clockwise faces.
pub fn icosphere(radius: f64, c: [f64; 3], level: u32) -> Part {
    let m = curvature::shapes::icosphere(radius, level).expect("valid icosphere parameters");
    let v = m
        .vertices
        .iter()
        .map(|p| [p[0] + c[0], p[1] + c[1], p[2] + c[2]])
        .collect();
    (v, m.triangles)
}

/// Axis-aligned box `[lo, hi]` with each face split into an `n x n` grid of quads (two
/// triangles each), outward counter-clockwise.
pub fn grid_box(lo: [f64; 3], hi: [f64; 3], n: usize) -> Part {
    let mut v = Vec::new();
    let mut f = Vec::new();
    // each face: fixed axis k at side s, in-plane axes (i, j) with i x j = outward
    for k in 0..3 {
        for s in 0..2 {
            let (i, j) = ((k + 1) % 3, (k + 2) % 3);
            let base = v.len() as u32;
            for a in 0..=n {
                for b in 0..=n {
                    let mut p = [0.0; 3];
                    p[k] = if s == 0 { lo[k] } else { hi[k] };
                    p[i] = lo[i] + (hi[i] - lo[i]) * a as f64 / n as f64;
                    p[j] = lo[j] + (hi[j] - lo[j]) * b as f64 / n as f64;
                    v.push(p);
                }
            }
            let id = |a: usize, b: usize| base + (a * (n + 1) + b) as u32;
            for a in 0..n {
                for b in 0..n {
                    let (p00, p10, p01, p11) =
                        (id(a, b), id(a + 1, b), id(a, b + 1), id(a + 1, b + 1));
                    if s == 1 {
                        f.push([p00, p10, p11]);
                        f.push([p00, p11, p01]);
                    } else {
                        f.push([p00, p11, p10]);
                        f.push([p00, p01, p11]);
                    }
                }
            }
        }
    }
    (v, f)
}

/// Concatenates several `(vertices, triangles)` parts into one mesh.
pub fn join(parts: &[Part]) -> Mesh {
    let mut v = Vec::new();
    let mut f = Vec::new();
    for (pv, pf) in parts {
        let base = v.len() as u32;
        v.extend_from_slice(pv);
        f.extend(pf.iter().map(|t| t.map(|i| i + base)));
    }
    Mesh::from_triangles(v, f).expect("valid test mesh")
}

/// The unpacked Princeton benchmark folder, or `None` (with a message) when the shared
/// data is absent.
pub fn psb() -> Option<PathBuf> {
    if let Ok(p) = std::env::var("SMCMR_PSB") {
        let p = PathBuf::from(p);
        if p.join("off").is_dir() {
            return Some(p);
        }
    }
    if !std::path::Path::new("../../../shared").is_dir() {
        eprintln!("SKIP: /work/shared absent, PSB tests skipped");
        return None;
    }
    let local = PathBuf::from("../../target/psb");
    if local.join("off").is_dir() {
        return Some(local);
    }
    let out = std::process::Command::new("../../../shared/psb/unpack")
        .output()
        .ok()?;
    let p = PathBuf::from(String::from_utf8_lossy(&out.stdout).trim().to_string());
    if p.join("off").is_dir() {
        Some(p)
    } else {
        eprintln!("SKIP: PSB could not be unpacked");
        None
    }
}

/// Pearson correlation of two equal-length samples.
pub fn pearson(a: &[f64], b: &[f64]) -> f64 {
    let n = a.len() as f64;
    let ma = a.iter().sum::<f64>() / n;
    let mb = b.iter().sum::<f64>() / n;
    let (mut sab, mut saa, mut sbb) = (0.0, 0.0, 0.0);
    for (x, y) in a.iter().zip(b) {
        sab += (x - ma) * (y - mb);
        saa += (x - ma) * (x - ma);
        sbb += (y - mb) * (y - mb);
    }
    sab / (saa * sbb).sqrt()
}
