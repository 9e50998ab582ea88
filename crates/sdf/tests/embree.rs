//! The Embree backend (feature `embree`) against the crate's own BVH: the same closest
//! hits, the same skips, and the same SDF fields.
#![cfg(feature = "embree")]

mod common;

use common::{grid_box, icosphere, join, pearson};
use mesh_io::Mesh;
use sdf::{face_sdf_with, vertex_sdf_with, Bvh, EmbreeScene, Error, SdfParams, Tracer};

#[test]
fn embree_hits_match_the_bvh() {
    use rand::{Rng, SeedableRng};
    let (v, f) = icosphere(1.0, [0.0; 3], 3);
    let (v2, f2) = grid_box([-0.3, -0.3, -0.3], [0.4, 0.2, 0.5], 4);
    let mesh = join(&[(v, f), (v2, f2)]);
    let bvh = Bvh::new(&mesh);
    let emb = EmbreeScene::new(&mesh).unwrap();
    assert_eq!(emb.face_order().len(), mesh.triangles.len());
    assert_eq!(Tracer::bounds(&emb), Tracer::bounds(&bvh));
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(5);
    let (mut hits, mut same_tri) = (0, 0);
    for _ in 0..5000 {
        let o = [0, 1, 2].map(|_| rng.gen_range(-1.5..1.5));
        let d = [0, 1, 2].map(|_| rng.gen_range(-1.0..1.0));
        let tmax = rng.gen_range(0.2..4.0);
        let a = Tracer::intersect_skip(&bvh, o, d, tmax, |_| false);
        let b = emb.intersect_skip(o, d, tmax, |_| false);
        match (a, b) {
            (None, None) => {}
            (Some(a), Some(b)) => {
                hits += 1;
                same_tri += usize::from(a.tri == b.tri);
                assert!((a.t - b.t).abs() < 1e-4 * (1.0 + a.t), "{a:?} vs {b:?}");
            }
            (a, b) => {
                // only grazing disagreements at tmax are tolerated
                let t = a.or(b).unwrap().t;
                assert!((t - tmax).abs() < 1e-4, "bvh {a:?} embree {b:?}");
            }
        }
    }
    assert!(hits > 1000, "{hits}");
    // ties on shared edges may name either triangle; nearly all name the same
    assert!(same_tri as f64 > 0.99 * hits as f64, "{same_tri} of {hits}");
    // skipping: through the box's bottom face (z = -0.3) at x = y = 0, then the sphere
    let (o, d) = ([0.0, 0.0, -0.5], [0.0, 0.0, 1.0]);
    let first = emb.intersect_skip(o, d, 10.0, |_| false).unwrap();
    assert!((first.t - 0.2).abs() < 1e-6, "{first:?}");
    let next = emb.intersect_skip(o, d, 10.0, |t| t == first.tri).unwrap();
    let want = Tracer::intersect_skip(&bvh, o, d, 10.0, |t| t == first.tri).unwrap();
    assert!((next.t - want.t).abs() < 1e-6, "{next:?} vs {want:?}");
    assert_eq!(emb.intersect_skip(o, [0.0; 3], 10.0, |_| false), None);
    assert_eq!(
        emb.intersect_skip([f64::NAN, 0.0, 0.0], d, 10.0, |_| false),
        None
    );
}

#[test]
fn embree_sdf_matches_the_bvh_sdf() {
    // a sphere far from the origin (the scene is centred before the f32 conversion)
    let r = 1.5;
    let (v, f) = icosphere(r, [1e3, -2e3, 5e2], 4);
    let mesh = Mesh::from_triangles(v, f).unwrap();
    let emb = EmbreeScene::new(&mesh).unwrap();
    let narrow = SdfParams {
        cone_angle_deg: 2.0,
        ..SdfParams::default()
    };
    let fs = face_sdf_with(&mesh, &emb, &narrow).unwrap();
    assert_eq!(fs.n_missed(), 0);
    assert!(fs.raw.iter().all(|x| (x - 2.0 * r).abs() < 0.01 * r));
    let vs = vertex_sdf_with(&mesh, &emb, &narrow).unwrap();
    assert_eq!(vs.n_missed(), 0);
    assert!(vs.raw.iter().all(|x| (x - 2.0 * r).abs() < 0.01 * r));
    // default cone, two spheres: both backends give the same fields (not boxes: a ray
    // from a box edge that runs exactly along a face plane grazes the far edge, and the
    // two tests may call that either way)
    let (v, f) = icosphere(1.0, [0.0; 3], 3);
    let (v2, f2) = icosphere(0.3, [2.0, 0.5, 0.1], 2);
    let mesh = join(&[(v, f), (v2, f2)]);
    let (bvh, emb) = (Bvh::new(&mesh), EmbreeScene::new(&mesh).unwrap());
    let p = SdfParams::default();
    for (a, b) in [
        (
            face_sdf_with(&mesh, &bvh, &p).unwrap().raw,
            face_sdf_with(&mesh, &emb, &p).unwrap().raw,
        ),
        (
            vertex_sdf_with(&mesh, &bvh, &p).unwrap().raw,
            vertex_sdf_with(&mesh, &emb, &p).unwrap().raw,
        ),
    ] {
        let close = a
            .iter()
            .zip(&b)
            .filter(|(x, y)| (*x - *y).abs() <= 1e-4 * x.abs())
            .count();
        let worst = a
            .iter()
            .zip(&b)
            .map(|(x, y)| (x - y).abs() / x.abs())
            .fold(0.0f64, f64::max);
        println!(
            "pearson {:.7}, {close} of {} within 1e-4, largest relative difference {worst:.3}",
            pearson(&a, &b),
            a.len()
        );
        // Most values agree to rounding; a few percent differ by a few percent, where one
        // of a cone's rays grazes an edge and the two tests (Embree's kernels differ by
        // CPU) call it differently. Measured: 99 %+ within 1e-4 on the CPU of earlier
        // sessions; on an AMD EPYC without AVX-512 (2026-12-21) 1579 of 1600 face and 780
        // of 804 vertex values, Pearson 0.99991 and 0.99988, largest difference 5.9 %.
        assert!(pearson(&a, &b) > 0.9995, "{}", pearson(&a, &b));
        assert!(
            close as f64 >= 0.96 * a.len() as f64,
            "{close} of {}",
            a.len()
        );
        assert!(worst < 0.1, "largest relative difference {worst}");
    }
}

#[test]
fn embree_on_a_benchmark_mesh() {
    let Some(dir) = common::psb() else { return };
    let mesh = mesh_io::read(&dir.join("off/281.off")).unwrap();
    let p = SdfParams {
        rays: 25,
        ..SdfParams::default()
    };
    let a = face_sdf_with(&mesh, &Bvh::new(&mesh), &p).unwrap();
    let b = face_sdf_with(&mesh, &EmbreeScene::new(&mesh).unwrap(), &p).unwrap();
    let r = pearson(&a.raw, &b.raw);
    println!(
        "mesh 281: pearson {r:.7}, missed {} / {}",
        a.n_missed(),
        b.n_missed()
    );
    assert!(r > 0.9999, "{r}");
}

#[test]
fn embree_rejects_a_mesh_without_triangles() {
    let mesh = Mesh::from_triangles(vec![[0.0; 3]; 3], vec![[0, 1, 2]]).unwrap();
    assert!(matches!(EmbreeScene::new(&mesh), Err(Error::EmptyMesh(_))));
}
