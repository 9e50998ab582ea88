//! Mean curvature and Laplacian properties on analytic shapes against closed forms.

use curvature::shapes::{cylinder, icosphere, plane_grid, torus};
use curvature::{boundary_vertices, cotmatrix, mean_curvature, mixed_voronoi_areas};
use mesh_io::{face_areas, Mesh};

fn total_area(m: &Mesh) -> f64 {
    face_areas(m).iter().sum()
}

#[test]
fn sphere_mean_curvature_is_inverse_radius() {
    for r in [0.5, 2.0] {
        let m = icosphere(r, 4).unwrap();
        let h = mean_curvature(&m);
        let worst = h.iter().map(|x| (x * r - 1.0).abs()).fold(0.0, f64::max);
        // measured 7.2e-6 at 4 subdivisions (1% would be enough for segmentation)
        assert!(worst < 1e-4, "r={r}: max relative error {worst}");
        // the orientation flips the sign
        let mut flipped = m.clone();
        for t in &mut flipped.triangles {
            t.swap(1, 2);
        }
        let hf = mean_curvature(&flipped);
        assert!(hf.iter().zip(&h).all(|(a, b)| (a + b).abs() < 1e-12));
    }
}

#[test]
fn mixed_areas_sum_to_total_area() {
    for m in [
        icosphere(1.0, 3).unwrap(),
        torus(3.0, 1.0, 40, 17).unwrap(),
        cylinder(1.0, 3.0, 7, 5).unwrap(),
    ] {
        let a = mixed_voronoi_areas(&m);
        let s: f64 = a.iter().sum();
        let t = total_area(&m);
        assert!((s - t).abs() < 1e-12 * t, "{s} vs {t}");
        assert!(a.iter().all(|x| *x > 0.0));
    }
}

#[test]
fn cylinder_mean_curvature_is_half_inverse_radius() {
    // a regular cylinder mesh gives 1/(2r) to rounding (measured 6e-14), also at the
    // open ends, where boundary vertices take their interior neighbours' mean
    let r = 1.5;
    let m = cylinder(r, 6.0, 96, 41).unwrap();
    let h = mean_curvature(&m);
    let b = boundary_vertices(&m);
    assert_eq!(b.iter().filter(|x| **x).count(), 2 * 96);
    for (i, v) in m.vertices.iter().enumerate() {
        if v[2].abs() < 2.5 {
            let rel = (h[i] * 2.0 * r - 1.0).abs();
            assert!(
                rel < 1e-9,
                "vertex {i} z={} H={} expected {}",
                v[2],
                h[i],
                0.5 / r
            );
        }
    }
    // boundary vertices take the mean of interior neighbours: close to 1/(2r) too
    for i in (0..m.n_vertices()).filter(|&i| b[i]) {
        assert!(
            (h[i] * 2.0 * r - 1.0).abs() < 1e-9,
            "boundary vertex {i}: {}",
            h[i]
        );
    }
}

#[test]
fn torus_mean_curvature_matches_closed_form() {
    let (big_r, r) = (3.0, 1.0);
    // measured: max error 5.2e-4 of max |H| on this 180 x 60 grid
    let m = torus(big_r, r, 180, 60).unwrap();
    let h = mean_curvature(&m);
    let mut worst = 0.0f64;
    for (i, p) in m.vertices.iter().enumerate() {
        let rho = (p[0] * p[0] + p[1] * p[1]).sqrt();
        let v = p[2].atan2(rho - big_r);
        let exact = (big_r + 2.0 * r * v.cos()) / (2.0 * r * (big_r + r * v.cos()));
        // scale the error by max |H| (H crosses zero on the inner side)
        worst = worst.max((h[i] - exact).abs() / (0.5 * (big_r + 2.0 * r) / (r * (big_r + r))));
    }
    assert!(worst < 2e-3, "max error relative to max |H|: {worst}");
}

#[test]
fn plane_has_zero_curvature_and_linear_precision() {
    let mut m = plane_grid(12, 2.0).unwrap();
    let b = boundary_vertices(&m);
    // jitter interior vertices in-plane (deterministically): still flat
    for (i, v) in m.vertices.iter_mut().enumerate() {
        if !b[i] {
            v[0] += 0.03 * ((i * 7919 % 13) as f64 / 13.0 - 0.5);
            v[1] += 0.03 * ((i * 104729 % 11) as f64 / 11.0 - 0.5);
        }
    }
    let h = mean_curvature(&m);
    assert!(
        h.iter().all(|x| x.abs() < 1e-12),
        "{:?}",
        h.iter().fold(0.0f64, |a, x| a.max(x.abs()))
    );
    // the cotangent Laplacian reproduces linear functions at interior vertices
    let w = cotmatrix(&m);
    let lx = w.apply3(&m.vertices);
    for i in (0..m.n_vertices()).filter(|&i| !b[i]) {
        assert!(
            lx[i].iter().all(|c| c.abs() < 1e-12),
            "vertex {i}: {:?}",
            lx[i]
        );
    }
}

#[test]
fn laplacian_rows_sum_to_zero_and_is_symmetric() {
    let m = torus(2.0, 0.7, 23, 11).unwrap();
    let w = cotmatrix(&m);
    let tr = w.laplacian_triplets();
    let mut sums = vec![0.0; m.n_vertices()];
    for &(i, j, x) in &tr {
        sums[i as usize] += x;
        assert!((w.weight(j as usize, i as usize) - if i == j { 0.0 } else { x }).abs() < 1e-15);
    }
    assert!(sums.iter().all(|s| s.abs() < 1e-12));
    // rows are sorted with the diagonal in place
    for win in tr.windows(2) {
        assert!(win[0].0 < win[1].0 || (win[0].0 == win[1].0 && win[0].1 < win[1].1));
    }
}

#[test]
fn degenerate_triangles_give_finite_values() {
    // a zero-area (collinear) triangle attached to a normal one, a needle and an unused vertex
    let v = vec![
        [0.0, 0.0, 0.0],
        [1.0, 0.0, 0.0],
        [0.5, 0.0, 0.0],
        [0.5, 1.0, 0.0],
        [2.0, 0.0, 0.0],
        [2.0, 1e-12, 1e-13],
        [9.0, 9.0, 9.0],
    ];
    let t = vec![[0, 1, 2], [0, 1, 3], [1, 4, 5], [2, 2, 3]];
    let m = Mesh::from_triangles(v, t).unwrap();
    let w = cotmatrix(&m);
    assert!(w
        .weights
        .iter()
        .all(|x| x.is_finite() && x.abs() <= curvature::COT_BOUND));
    let a = mixed_voronoi_areas(&m);
    assert!(a.iter().all(|x| x.is_finite() && *x >= 0.0));
    assert_eq!(a[6], 0.0);
    let h = mean_curvature(&m);
    assert!(h.iter().all(|x| x.is_finite()));
    assert_eq!(h[6], 0.0);
    // a mesh made only of zero-area triangles
    let m = Mesh::from_triangles(
        vec![[0.0; 3], [1.0, 0.0, 0.0], [2.0, 0.0, 0.0]],
        vec![[0, 1, 2]],
    )
    .unwrap();
    assert!(mean_curvature(&m).iter().all(|x| *x == 0.0));
    // empty mesh
    assert!(mean_curvature(&Mesh::default()).is_empty());
}

#[test]
fn shapes_reject_bad_parameters() {
    assert!(icosphere(f64::NAN, 1).is_err());
    assert!(icosphere(1.0, 9).is_err());
    assert!(torus(1.0, 2.0, 10, 10).is_err());
    assert!(cylinder(1.0, 1.0, 2, 3).is_err());
    assert!(plane_grid(0, 1.0).is_err());
    let s = icosphere(1.0, 2).unwrap();
    assert_eq!((s.n_vertices(), s.n_triangles()), (162, 320));
}
