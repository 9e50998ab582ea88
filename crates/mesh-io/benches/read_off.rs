//! OFF reader throughput on the largest benchmark mesh (317), reported as MB/s by criterion.
use criterion::{criterion_group, criterion_main, Criterion, Throughput};
use std::path::PathBuf;

fn bench(c: &mut Criterion) {
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../..");
    let path = std::env::var("SMCMR_PSB")
        .map(PathBuf::from)
        .unwrap_or(root.join("target/psb"))
        .join("off/317.off");
    let Ok(bytes) = std::fs::read(&path) else {
        eprintln!(
            "skipping: {} not found (run ../shared/psb/unpack)",
            path.display()
        );
        return;
    };
    let mut g = c.benchmark_group("read_off");
    g.throughput(Throughput::Bytes(bytes.len() as u64));
    g.bench_function("317.off", |b| {
        b.iter(|| mesh_io::off::parse("317.off", &bytes).map(|m| m.n_triangles()))
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
