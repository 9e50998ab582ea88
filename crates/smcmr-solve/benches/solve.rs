//! The default step-1 scheme (IRLS, 3 outer x <= 100 CG), the paper's PFB and the exact
//! Cholesky scheme (tol 1e-4) with d = 5 channels on the largest
//! benchmark mesh (317: 27,726 vertices), or on a level-6 icosphere (40,962 vertices) when
//! the benchmark is absent. The field is the coordinate stand-in of `examples/schemes.rs`.

use criterion::{criterion_group, criterion_main, Criterion};
use smcmr_solve::{scale_to_unit_range, solve, Scheme, SolveParams};
use std::collections::HashMap;
use std::path::PathBuf;

fn icosphere(level: u32) -> mesh_io::Mesh {
    let t = (1.0 + 5f64.sqrt()) / 2.0;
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
    for _ in 0..level {
        let mut mid: HashMap<(u32, u32), u32> = HashMap::new();
        let mut nf = Vec::with_capacity(f.len() * 4);
        for tri in &f {
            let mut m = [0u32; 3];
            for k in 0..3 {
                let (a, b) = (tri[k], tri[(k + 1) % 3]);
                m[k] = *mid.entry((a.min(b), a.max(b))).or_insert_with(|| {
                    let (pa, pb) = (v[a as usize], v[b as usize]);
                    v.push([
                        (pa[0] + pb[0]) / 2.0,
                        (pa[1] + pb[1]) / 2.0,
                        (pa[2] + pb[2]) / 2.0,
                    ]);
                    (v.len() - 1) as u32
                });
            }
            nf.extend([
                [tri[0], m[0], m[2]],
                [tri[1], m[1], m[0]],
                [tri[2], m[2], m[1]],
                m,
            ]);
        }
        f = nf;
    }
    mesh_io::Mesh::from_triangles(v, f).expect("icosphere is valid")
}

fn mesh() -> (String, mesh_io::Mesh) {
    let psb = std::env::var("SMCMR_PSB")
        .map(PathBuf::from)
        .unwrap_or_else(|_| PathBuf::from("../../target/psb"));
    match mesh_io::read(&psb.join("off/317.off")) {
        Ok(m) => ("mesh317".into(), m),
        Err(e) => {
            eprintln!("benchmark mesh 317 unavailable ({e}); using a level-6 icosphere");
            ("icosphere6".into(), icosphere(6))
        }
    }
}

fn bench(c: &mut Criterion) {
    let (name, mesh) = mesh();
    let graph = mesh_io::VertexGraph::new(&mesh);
    let v = &mesh.vertices;
    let raw: [Vec<f64>; 5] = [
        v.iter().map(|p| p[0]).collect(),
        v.iter().map(|p| p[1]).collect(),
        v.iter().map(|p| p[2]).collect(),
        v.iter().map(|p| p[0] * p[1]).collect(),
        v.iter().map(|p| p[1] * p[2]).collect(),
    ];
    let f: Vec<Vec<f64>> = raw
        .iter()
        .map(|c| scale_to_unit_range(c).expect("finite coordinates"))
        .collect();
    let mut g = c.benchmark_group(format!("solve_{name}_d5"));
    g.sample_size(10);
    g.bench_function("irls_3x100_default", |b| {
        b.iter(|| solve(&graph, &f, &SolveParams::default(), None).map(|s| s.log[0].residual))
    });
    let pfb = SolveParams {
        scheme: Scheme::Pfb,
        ..SolveParams::default()
    };
    g.bench_function("pfb_paper", |b| {
        b.iter(|| solve(&graph, &f, &pfb, None).map(|s| s.log[0].residual))
    });
    let exact = SolveParams {
        scheme: Scheme::Exact,
        ..SolveParams::default()
    };
    g.bench_function("exact_tol1e-4", |b| {
        b.iter(|| solve(&graph, &f, &exact, None).map(|s| s.log[0].residual))
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
