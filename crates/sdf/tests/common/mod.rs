//! Test meshes and the PSB locator shared by the integration tests.
#![allow(dead_code)]

use mesh_io::Mesh;
use std::path::PathBuf;

/// Vertices and triangles of a mesh part.
pub type Part = (Vec<[f64; 3]>, Vec<[u32; 3]>);

/// Icosphere of `radius` centred at `c`, `level` midpoint subdivisions (20 * 4^level
/// faces), outward counter-clockwise faces.
pub fn icosphere(radius: f64, c: [f64; 3], level: u32) -> Part {
    let t = (1.0 + 5.0f64.sqrt()) / 2.0;
    let mut v: Vec<[f64; 3]> = vec![
        [-1.0, t, 0.0],
        [1.0, t, 0.0],
        [-1.0, -t, 0.0],
        [1.0, -t, 0.0],
        [0.0, -1.0, t],
        [0.0, 1.0, t],
        [0.0, -1.0, -t],
        [0.0, 1.0, -t],
        [t, 0.0, -1.0],
        [t, 0.0, 1.0],
        [-t, 0.0, -1.0],
        [-t, 0.0, 1.0],
    ];
    let mut f: Vec<[u32; 3]> = vec![
        [0, 11, 5],
        [0, 5, 1],
        [0, 1, 7],
        [0, 7, 10],
        [0, 10, 11],
        [1, 5, 9],
        [5, 11, 4],
        [11, 10, 2],
        [10, 7, 6],
        [7, 1, 8],
        [3, 9, 4],
        [3, 4, 2],
        [3, 2, 6],
        [3, 6, 8],
        [3, 8, 9],
        [4, 9, 5],
        [2, 4, 11],
        [6, 2, 10],
        [8, 6, 7],
        [9, 8, 1],
    ];
    let unit = |p: [f64; 3]| {
        let l = (p[0] * p[0] + p[1] * p[1] + p[2] * p[2]).sqrt();
        [p[0] / l, p[1] / l, p[2] / l]
    };
    for p in &mut v {
        *p = unit(*p);
    }
    for _ in 0..level {
        let mut mid = std::collections::HashMap::new();
        let mut nf = Vec::with_capacity(f.len() * 4);
        for tri in &f {
            let mut m = [0u32; 3];
            for k in 0..3 {
                let (a, b) = (tri[k], tri[(k + 1) % 3]);
                let key = (a.min(b), a.max(b));
                m[k] = *mid.entry(key).or_insert_with(|| {
                    let (pa, pb) = (v[a as usize], v[b as usize]);
                    v.push(unit([pa[0] + pb[0], pa[1] + pb[1], pa[2] + pb[2]]));
                    (v.len() - 1) as u32
                });
            }
            nf.push([tri[0], m[0], m[2]]);
            nf.push([tri[1], m[1], m[0]]);
            nf.push([tri[2], m[2], m[1]]);
            nf.push(m);
        }
        f = nf;
    }
    let v = v
        .into_iter()
        .map(|p| {
            [
                c[0] + radius * p[0],
                c[1] + radius * p[1],
                c[2] + radius * p[2],
            ]
        })
        .collect();
    (v, f)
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
