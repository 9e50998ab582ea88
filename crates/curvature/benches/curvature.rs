//! Mean curvature (cotangent Laplacian + mixed Voronoi areas) on the largest benchmark
//! mesh (317, 27,726 vertices); an icosphere of similar size when the benchmark is absent.
use criterion::{criterion_group, criterion_main, Criterion};
use std::path::PathBuf;

fn bench(c: &mut Criterion) {
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../..");
    let path = std::env::var("SMCMR_PSB")
        .map(PathBuf::from)
        .unwrap_or(root.join("target/psb"))
        .join("off/317.off");
    let (name, mesh) = match mesh_io::read(&path) {
        Ok(m) => ("psb 317", m),
        Err(_) => {
            eprintln!(
                "{} not found: using a 40,962-vertex icosphere",
                path.display()
            );
            (
                "icosphere 6",
                curvature::shapes::icosphere(1.0, 6).expect("valid icosphere"),
            )
        }
    };
    let mut g = c.benchmark_group("curvature");
    g.bench_function(format!("mean_curvature {name}"), |b| {
        b.iter(|| curvature::mean_curvature(&mesh))
    });
    g.bench_function(format!("cotmatrix {name}"), |b| {
        b.iter(|| curvature::cotmatrix(&mesh))
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
