//! Criterion benches: BVH build and per-face SDF (25 rays, CGAL's default count) on a
//! level-5 icosphere (20,480 faces) and, when the shared data is present, on PSB mesh 1.
//! Rays per second = faces * 25 / time.

use criterion::{criterion_group, criterion_main, Criterion, Throughput};
use mesh_io::Mesh;
use sdf::{face_sdf, Bvh, SdfParams};

#[path = "../tests/common/mod.rs"]
mod common;

fn meshes() -> Vec<(String, Mesh)> {
    let (v, f) = common::icosphere(1.0, [0.0; 3], 5);
    let mut out = vec![(
        "icosphere5".to_string(),
        Mesh::from_triangles(v, f).expect("icosphere"),
    )];
    if let Some(dir) = common::psb() {
        if let Ok(m) = mesh_io::read(&dir.join("off/1.off")) {
            out.push(("psb1".to_string(), m));
        }
    }
    out
}

fn bench(c: &mut Criterion) {
    let params = SdfParams {
        rays: 25,
        ..SdfParams::default()
    };
    let mut g = c.benchmark_group("sdf");
    g.sample_size(10);
    g.warm_up_time(std::time::Duration::from_secs(1));
    g.measurement_time(std::time::Duration::from_secs(3));
    for (name, mesh) in meshes() {
        g.throughput(Throughput::Elements(mesh.triangles.len() as u64));
        g.bench_function(format!("bvh_build/{name}"), |b| b.iter(|| Bvh::new(&mesh)));
        g.throughput(Throughput::Elements(
            (mesh.triangles.len() * params.rays) as u64,
        ));
        g.bench_function(format!("face_sdf_25rays/{name}"), |b| {
            b.iter(|| face_sdf(&mesh, &params))
        });
    }
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
