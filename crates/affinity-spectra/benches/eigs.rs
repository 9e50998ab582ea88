//! Criterion bench of the affinity matrix and its 15 smallest non-trivial eigenpairs on a
//! generated torus (20,000 vertices) and, when the Princeton benchmark is present
//! (`SMCMR_PSB` or `../../target/psb`), on mesh 317 (27,726 vertices).
//! Compare against SciPy with `benches/eigs_vs_scipy.sh` at the repository root.

use affinity_spectra::{affinity_matrix, smallest_eigenpairs, DEFAULT_K, DEFAULT_SIGMA};
use criterion::{criterion_group, criterion_main, Criterion};
use std::path::PathBuf;

fn bench(c: &mut Criterion) {
    let mut meshes = vec![(
        "torus_20k".to_string(),
        curvature::shapes::torus(3.0, 1.0, 200, 100).unwrap(),
    )];
    let psb = std::env::var("SMCMR_PSB")
        .map(PathBuf::from)
        .unwrap_or_else(|_| PathBuf::from("../../target/psb"));
    if let Ok(m) = mesh_io::read(&psb.join("off/317.off")) {
        meshes.push(("psb_317".to_string(), m));
    }
    let mut g = c.benchmark_group("affinity_spectra");
    g.sample_size(10);
    for (name, mesh) in &meshes {
        let h = curvature::mean_curvature(mesh);
        g.bench_function(format!("affinity_matrix/{name}"), |b| {
            b.iter(|| affinity_matrix(mesh, &h, DEFAULT_SIGMA).unwrap())
        });
        let l = affinity_matrix(mesh, &h, DEFAULT_SIGMA).unwrap();
        g.bench_function(format!("smallest_eigenpairs_k15/{name}"), |b| {
            b.iter(|| smallest_eigenpairs(&l, DEFAULT_K).unwrap())
        });
    }
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
