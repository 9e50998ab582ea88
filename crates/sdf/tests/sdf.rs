//! Closed-form and reference checks of the SDF on synthetic meshes.

mod common;

use common::{grid_box, icosphere, join};
use mesh_io::Mesh;
use sdf::{face_sdf, vertex_sdf, Bvh, Error, SdfParams};

fn mean(v: &[f64]) -> f64 {
    v.iter().sum::<f64>() / v.len() as f64
}

#[test]
fn sphere_gives_its_diameter() {
    // A chord from a sphere point at angle theta to the inward normal has length
    // 2 r cos(theta); the cone's rays (theta up to 60 deg) average a bit below 2r, and the
    // axis ray alone is exactly 2r. Narrow cone -> 2r within faceting error.
    let r = 1.5;
    let (v, f) = icosphere(r, [0.3, -0.2, 0.1], 4);
    let mesh = Mesh::from_triangles(v, f).unwrap();
    let narrow = face_sdf(
        &mesh,
        &SdfParams {
            cone_angle_deg: 2.0,
            ..SdfParams::default()
        },
    )
    .unwrap();
    assert_eq!(narrow.n_missed(), 0);
    for &x in &narrow.raw {
        assert!((x - 2.0 * r).abs() < 0.01 * r, "{x}");
    }
    // Default cone: every kept ray has length 2r cos(theta_i), theta_i = atan(R_i tan 60);
    // the trimmed mean lies between 2r cos 60 = r and 2r.
    let wide = face_sdf(&mesh, &SdfParams::default()).unwrap();
    let m = mean(&wide.raw);
    assert!(m > 1.5 * r && m < 2.0 * r, "{m}");
    // all faces of a sphere are alike: the spread is faceting noise
    let spread = wide.raw.iter().fold(0.0f64, |a, &x| a.max((x - m).abs()));
    assert!(spread < 0.03 * r, "{spread}");
    let vs = vertex_sdf(
        &mesh,
        &SdfParams {
            cone_angle_deg: 2.0,
            ..SdfParams::default()
        },
    )
    .unwrap();
    assert_eq!(vs.n_missed(), 0);
    for &x in &vs.raw {
        assert!((x - 2.0 * r).abs() < 0.01 * r, "{x}");
    }
}

#[test]
fn thin_box_gives_its_thickness_on_large_faces() {
    let t = 0.05;
    let (v, f) = grid_box([0.0, 0.0, 0.0], [2.0, 2.0, t], 20);
    let mesh = Mesh::from_triangles(v, f).unwrap();
    let s = face_sdf(&mesh, &SdfParams::default()).unwrap();
    assert_eq!(s.n_missed(), 0);
    let normals = mesh_io::face_normals(&mesh);
    let mut checked = 0;
    for (i, tri) in mesh.triangles.iter().enumerate() {
        let c: [f64; 3] = [0, 1, 2].map(|k| {
            tri.iter()
                .map(|&j| mesh.vertices[j as usize][k])
                .sum::<f64>()
                / 3.0
        });
        let interior = c[0] > 0.5 && c[0] < 1.5 && c[1] > 0.5 && c[1] < 1.5;
        if normals[i][2].abs() > 0.99 && interior {
            // rays at angle theta to the normal cross the slab in t / cos(theta); the
            // trimmed mean of CGAL's samples stays within [t, 2t] (cos 60 = 1/2)
            assert!(
                s.raw[i] >= t * (1.0 - 1e-5) && s.raw[i] < 1.6 * t,
                "{}",
                s.raw[i]
            );
            checked += 1;
        }
    }
    assert!(checked > 100);
    // with a narrow cone the large faces give t itself
    let n = face_sdf(
        &mesh,
        &SdfParams {
            cone_angle_deg: 1.0,
            ..SdfParams::default()
        },
    )
    .unwrap();
    for (i, x) in n.raw.iter().enumerate() {
        if normals[i][2].abs() > 0.99 {
            assert!((x - t).abs() < 1e-5, "{x}");
        }
    }
}

#[test]
fn dumbbell_has_two_separated_levels() {
    // two spheres of radius 1 joined by a thin box bar of 0.1 x 0.1 cross-section
    let a = icosphere(1.0, [-2.0, 0.0, 0.0], 3);
    let b = icosphere(1.0, [2.0, 0.0, 0.0], 3);
    let bar = grid_box([-1.2, -0.05, -0.05], [1.2, 0.05, 0.05], 12);
    let nbar = bar.1.len();
    let (na, nb) = (a.1.len(), b.1.len());
    let mesh = join(&[a, b, bar]);
    let s = face_sdf(&mesh, &SdfParams::default()).unwrap();
    let normals = mesh_io::face_normals(&mesh);
    let spheres = &s.raw[..na + nb];
    // bar faces along its length (not the end caps, which sit inside the spheres)
    let bar_side: Vec<f64> = (na + nb..na + nb + nbar)
        .filter(|&i| normals[i][0].abs() < 0.5)
        .filter(|&i| {
            let x = mesh.triangles[i]
                .iter()
                .map(|&j| mesh.vertices[j as usize][0])
                .sum::<f64>()
                / 3.0;
            x.abs() < 0.8
        })
        .map(|i| s.raw[i])
        .collect();
    let bar_max = bar_side.iter().cloned().fold(0.0f64, f64::max);
    let lo = s.raw.iter().cloned().fold(f64::INFINITY, f64::min);
    let hi = s.raw.iter().cloned().fold(0.0f64, f64::max);
    // sphere faces whose cone does not see the bar
    let mut sorted = spheres.to_vec();
    sorted.sort_by(f64::total_cmp);
    let sphere_p10 = sorted[sorted.len() / 10];
    assert!(bar_max < 0.2, "bar {bar_max}");
    assert!(sphere_p10 > 1.4, "sphere {sphere_p10}");
    // the log normalisation keeps them apart and spreads the thin level
    assert!(s.normalized.iter().all(|x| (0.0..=1.0).contains(x)));
    // (x - lo) / (hi - lo) through log(4 s + 1) / log 5, computed here from raw
    let nsdf = |x: f64| ((x - lo) / (hi - lo) * 4.0).ln_1p() / 5.0f64.ln();
    for (i, &x) in s.raw.iter().enumerate() {
        assert!((s.normalized[i] - nsdf(x)).abs() < 1e-12);
    }
    assert!(
        nsdf(sphere_p10) - nsdf(bar_max) > 0.5,
        "{} {}",
        nsdf(sphere_p10),
        nsdf(bar_max)
    );
}

#[test]
fn bvh_agrees_with_brute_force() {
    use rand::{Rng, SeedableRng};
    let (v, f) = icosphere(1.0, [0.0; 3], 3);
    let (v2, f2) = grid_box([-0.3, -0.3, -0.3], [0.4, 0.2, 0.5], 4);
    let mesh = join(&[(v, f), (v2, f2)]);
    let bvh = Bvh::new(&mesh);
    assert_eq!(bvh.n_triangles(), mesh.triangles.len());
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(11);
    let mut hits = 0;
    for _ in 0..3000 {
        let o = [
            rng.gen_range(-1.5..1.5),
            rng.gen_range(-1.5..1.5),
            rng.gen_range(-1.5..1.5),
        ];
        let d = [
            rng.gen_range(-1.0..1.0),
            rng.gen_range(-1.0..1.0),
            rng.gen_range(-1.0..1.0),
        ];
        let tmax = rng.gen_range(0.2..4.0);
        let got = bvh.intersect(o, d, tmax);
        let want = brute(&mesh, o, d, tmax);
        match (got, want) {
            (None, None) => {}
            (Some(g), Some((t, _))) => {
                hits += 1;
                assert!((g.t - t).abs() < 1e-4 * (1.0 + t), "{} vs {t}", g.t);
                // the reported triangle is really hit at that distance (ties between
                // adjacent triangles may name either)
                let (tt, _) = brute_one(&mesh, g.tri as usize, o, d).expect("reported tri is hit");
                assert!((tt - g.t).abs() < 1e-4 * (1.0 + t));
            }
            (g, w) => {
                // only grazing disagreements at tmax or on an edge are tolerated
                let t = g.map(|h| h.t).or(w.map(|x| x.0)).unwrap_or(0.0);
                assert!((t - tmax).abs() < 1e-4, "bvh {g:?} brute {w:?}");
            }
        }
    }
    assert!(hits > 500, "{hits}");
    // skipping the closest triangle returns the next one
    let o = [0.0, 0.0, 0.0];
    let d = [0.0, 0.0, 1.0];
    let first = bvh.intersect(o, d, 10.0).unwrap();
    let second = bvh.intersect_skip(o, d, 10.0, |t| t == first.tri).unwrap();
    assert!(
        (first.t - 0.5).abs() < 1e-6 && (second.t - 1.0).abs() < 1e-2,
        "{first:?} {second:?}"
    );
    assert_eq!(bvh.intersect(o, [0.0; 3], 10.0), None);
    assert_eq!(bvh.intersect([f64::NAN, 0.0, 0.0], d, 10.0), None);
}

/// Exact f64 Möller–Trumbore on one triangle: `(t, tri)` with `t > 0`.
fn brute_one(mesh: &Mesh, i: usize, o: [f64; 3], d: [f64; 3]) -> Option<(f64, usize)> {
    let sub = |a: [f64; 3], b: [f64; 3]| [a[0] - b[0], a[1] - b[1], a[2] - b[2]];
    let cross = |a: [f64; 3], b: [f64; 3]| {
        [
            a[1] * b[2] - a[2] * b[1],
            a[2] * b[0] - a[0] * b[2],
            a[0] * b[1] - a[1] * b[0],
        ]
    };
    let dot = |a: [f64; 3], b: [f64; 3]| a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
    let [a, b, c] = mesh.triangles[i].map(|j| mesh.vertices[j as usize]);
    let (e1, e2) = (sub(b, a), sub(c, a));
    let p = cross(d, e2);
    let det = dot(e1, p);
    if det == 0.0 {
        return None;
    }
    let s = sub(o, a);
    let u = dot(s, p) / det;
    let q = cross(s, e1);
    let v = dot(d, q) / det;
    let t = dot(e2, q) / det;
    (u >= -1e-9 && v >= -1e-9 && u + v <= 1.0 + 1e-9 && t > 0.0).then_some((t, i))
}

fn brute(mesh: &Mesh, o: [f64; 3], d: [f64; 3], tmax: f64) -> Option<(f64, usize)> {
    (0..mesh.triangles.len())
        .filter_map(|i| brute_one(mesh, i, o, d))
        .filter(|h| h.0 <= tmax)
        .min_by(|a, b| a.0.total_cmp(&b.0))
}

#[test]
fn open_meshes_have_no_nan_and_flag_misses() {
    // the lower half of a sphere: every value finite
    let (v, f) = icosphere(1.0, [0.0; 3], 3);
    let f: Vec<[u32; 3]> = f
        .into_iter()
        .filter(|t| t.iter().all(|&i| v[i as usize][2] < 0.05))
        .collect();
    let mesh = Mesh::from_triangles(v, f).unwrap();
    let s = face_sdf(&mesh, &SdfParams::default()).unwrap();
    assert!(s.raw.iter().chain(&s.normalized).all(|x| x.is_finite()));
    let vs = vertex_sdf(&mesh, &SdfParams::default()).unwrap();
    assert!(vs.raw.iter().chain(&vs.normalized).all(|x| x.is_finite()));

    // a closed sphere plus a separate single-sided square facing +z above it (its inward
    // rays go up, away from everything): the square's faces are all missed and, having no
    // valid neighbour, get the mean over the sphere's faces
    let sphere = icosphere(1.0, [0.0; 3], 2);
    let ns = sphere.1.len();
    let sq = grid_box([-1.0, -1.0, 3.0], [1.0, 1.0, 4.0], 3);
    let top: Vec<[u32; 3]> = sq.1[sq.1.len() - 18..].to_vec(); // k = 2, s = 1: z = hi face
    let mesh = join(&[sphere, (sq.0, top)]);
    let normals = mesh_io::face_normals(&mesh);
    assert!(normals[ns..].iter().all(|n| n[2] > 0.99));
    let s = face_sdf(&mesh, &SdfParams::default()).unwrap();
    assert_eq!(s.n_missed(), mesh.triangles.len() - ns);
    assert!(s.missed[ns..].iter().all(|m| *m) && !s.missed[..ns].iter().any(|m| *m));
    let m = mean(&s.raw[..ns]);
    assert!(s.raw[ns..].iter().all(|x| (x - m).abs() < 1e-12));

    // a lone single-sided patch: every ray misses, values are 0 and all flagged
    let (pv, pf) = grid_box([0.0; 3], [1.0, 1.0, 1.0], 2);
    let pm = Mesh::from_triangles(pv, pf[..8].to_vec()).unwrap();
    let ps = face_sdf(&pm, &SdfParams::default()).unwrap();
    assert_eq!(ps.n_missed(), pm.triangles.len());
    assert!(ps.raw.iter().all(|x| *x == 0.0) && ps.normalized.iter().all(|x| *x == 0.0));
    let pvs = vertex_sdf(&pm, &SdfParams::default()).unwrap();
    assert_eq!(pvs.n_missed(), pm.vertices.len());
    assert!(pvs.raw.iter().all(|x| *x == 0.0));
}

#[test]
fn bad_input_is_an_error() {
    let (v, f) = icosphere(1.0, [0.0; 3], 1);
    let mesh = Mesh::from_triangles(v, f).unwrap();
    for p in [
        SdfParams {
            rays: 0,
            ..SdfParams::default()
        },
        SdfParams {
            cone_angle_deg: 0.0,
            ..SdfParams::default()
        },
        SdfParams {
            cone_angle_deg: 180.0,
            ..SdfParams::default()
        },
        SdfParams {
            cone_angle_deg: f64::NAN,
            ..SdfParams::default()
        },
        SdfParams {
            outlier_mads: -1.0,
            ..SdfParams::default()
        },
        SdfParams {
            alpha: 0.0,
            ..SdfParams::default()
        },
    ] {
        assert!(
            matches!(face_sdf(&mesh, &p), Err(Error::InvalidParam(_))),
            "{p:?}"
        );
        assert!(
            matches!(vertex_sdf(&mesh, &p), Err(Error::InvalidParam(_))),
            "{p:?}"
        );
    }
    let empty = Mesh::default();
    assert!(matches!(
        face_sdf(&empty, &SdfParams::default()),
        Err(Error::EmptyMesh(_))
    ));
    assert!(matches!(
        vertex_sdf(&empty, &SdfParams::default()),
        Err(Error::EmptyMesh(_))
    ));
    let mut broken = mesh.clone();
    broken.triangles[0][0] = 1_000_000;
    assert!(matches!(
        face_sdf(&broken, &SdfParams::default()),
        Err(Error::InvalidMesh(_))
    ));
    assert_eq!(
        Bvh::new(&empty).intersect([0.0; 3], [1.0, 0.0, 0.0], 1.0),
        None
    );
}

/// The BVH as a [`sdf::Tracer`] without its packets: the trait's default casts the rays
/// of a packet one at a time.
struct OneByOne<'a>(&'a Bvh);

impl sdf::Tracer for OneByOne<'_> {
    fn intersect_skip<F: Fn(u32) -> bool>(
        &self,
        origin: [f64; 3],
        dir: [f64; 3],
        tmax: f64,
        skip: F,
    ) -> Option<sdf::Hit> {
        self.0.intersect_skip(origin, dir, tmax, skip)
    }
    fn bounds(&self) -> Option<([f64; 3], [f64; 3])> {
        self.0.bounds()
    }
    fn face_order(&self) -> &[u32] {
        self.0.leaf_order()
    }
}

/// The SDF cast in ray packets is the SDF cast ray by ray, bit for bit, per vertex and
/// per face: on the test shapes and on benchmark mesh 1 (when the benchmark is present).
#[test]
fn packets_give_the_sdf_of_single_rays() {
    let (v, f) = icosphere(1.0, [0.0; 3], 3);
    let (v2, f2) = grid_box([-0.3, -0.3, -0.3], [0.4, 0.2, 0.5], 4);
    let mut meshes = vec![
        Mesh::from_triangles(v.clone(), f.clone()).unwrap(),
        join(&[(v, f), (v2, f2)]),
    ];
    if let Some(dir) = common::psb() {
        meshes.push(mesh_io::read(&dir.join("off/1.off")).expect("PSB mesh 1"));
    }
    let params = SdfParams::default();
    for mesh in &meshes {
        let bvh = Bvh::new(mesh);
        let one = OneByOne(&bvh);
        let a = sdf::vertex_sdf_with(mesh, &bvh, &params).unwrap();
        let b = sdf::vertex_sdf_with(mesh, &one, &params).unwrap();
        assert_eq!(a, b, "vertex SDF, {} vertices", mesh.vertices.len());
        let a = sdf::face_sdf_with(mesh, &bvh, &params).unwrap();
        let b = sdf::face_sdf_with(mesh, &one, &params).unwrap();
        assert_eq!(a, b, "face SDF, {} faces", mesh.triangles.len());
    }
}
