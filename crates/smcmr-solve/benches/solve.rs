//! The default step-1 scheme (IRLS, 3 outer x <= 100 CG), the paper's PFB and the exact
//! Cholesky scheme (tol 1e-4) with d = 5 channels on the largest
//! benchmark mesh (317: 27,726 vertices), or on a level-6 icosphere (40,962 vertices) when
//! the benchmark is absent. The field is the coordinate stand-in of `examples/schemes.rs`.

use criterion::{criterion_group, criterion_main, Criterion};
use smcmr_solve::{scale_to_unit_range, solve, Scheme, SolveParams};
use std::path::PathBuf;

fn icosphere(level: u32) -> mesh_io::Mesh {
    curvature::shapes::icosphere(1.0, level).expect("valid icosphere parameters")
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
