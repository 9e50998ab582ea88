//! `evaluate` of a 4-slab segmentation of benchmark mesh 317 (the largest: 27,726 vertices,
//! 55,448 faces) against all its human segmentations. Falls back to a synthetic 160 x 170
//! grid (54,400 faces) against 8 synthetic references when the benchmark is absent.

use criterion::{criterion_group, criterion_main, Criterion};
use std::path::{Path, PathBuf};

fn slabs(mesh: &mesh_io::Mesh, n: u32) -> Vec<u32> {
    let xs: Vec<f64> = mesh.vertices.iter().map(|v| v[0]).collect();
    let lo = xs.iter().copied().fold(f64::INFINITY, f64::min);
    let hi = xs.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    let w = (hi - lo).max(f64::MIN_POSITIVE);
    mesh.triangles
        .iter()
        .map(|t| (((xs[t[0] as usize] - lo) / w * n as f64) as u32).min(n - 1))
        .collect()
}

fn load() -> (String, mesh_io::Mesh, Vec<Vec<u32>>) {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let psb: Option<PathBuf> = std::env::var("SMCMR_PSB")
        .ok()
        .map(PathBuf::from)
        .or_else(|| {
            let p = root.join("../../target/psb");
            p.join("off/317.off").is_file().then_some(p)
        });
    if let Some(psb) = psb {
        if let Ok(mesh) = mesh_io::read(&psb.join("off/317.off")) {
            let mut humans = Vec::new();
            for k in 0.. {
                match mesh_io::seg::read(&psb.join(format!("seg/317/317_{k}.seg"))) {
                    Ok(h) => humans.push(h),
                    Err(_) => break,
                }
            }
            if !humans.is_empty() {
                return ("mesh317".into(), mesh, humans);
            }
        }
    }
    let (w, h) = (160u32, 170u32);
    let mut v = Vec::new();
    for j in 0..=h {
        for i in 0..=w {
            v.push([i as f64, j as f64, ((i * j) % 7) as f64 * 0.1]);
        }
    }
    let mut t = Vec::new();
    for j in 0..h {
        for i in 0..w {
            let a = j * (w + 1) + i;
            t.push([a, a + 1, a + w + 2]);
            t.push([a, a + w + 2, a + w + 1]);
        }
    }
    let mesh = mesh_io::Mesh::from_triangles(v, t).unwrap_or_default();
    let humans = (2..10).map(|n| slabs(&mesh, n)).collect();
    ("grid".into(), mesh, humans)
}

fn bench(c: &mut Criterion) {
    let (name, mesh, humans) = load();
    let seg = slabs(&mesh, 4);
    let mut g = c.benchmark_group("evaluate");
    g.sample_size(10);
    g.bench_function(format!("{name}_{}humans", humans.len()), |b| {
        b.iter(|| evaluate::evaluate(&mesh, &seg, &humans).map(|s| s.cd))
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
