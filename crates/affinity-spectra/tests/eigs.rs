//! Eigenpairs against closed forms, residuals, orthogonality, trivial pairs, tiny inputs.

mod common;

use affinity_spectra::{
    affinity_matrix, smallest_eigenpairs, smallest_eigenpairs_with, LanczosOptions, SymCsr,
};
use common::{cycle, grid, laplacian, max_orthogonality_error, max_residual, path};
use curvature::shapes::{icosphere, torus};
use mesh_io::Mesh;
use std::f64::consts::PI;

fn check_against(l: &SymCsr, k: usize, expect: &[f64]) {
    let e = smallest_eigenpairs(l, k).unwrap();
    assert!(e.warnings.is_empty(), "{:?}", e.warnings);
    assert_eq!(e.values.len(), k);
    for (i, (got, want)) in e.values.iter().zip(expect).enumerate() {
        assert!(
            (got - want).abs() <= 1e-9 * want.abs().max(1e-12),
            "pair {i}: {got} vs {want}"
        );
    }
    let norm = l.norm_inf();
    assert!(max_residual(l, &e.values, &e.unit_vectors) <= 1e-8 * norm);
    assert!(max_orthogonality_error(&e.unit_vectors) < 1e-10);
    for (v, u) in e.vectors.iter().zip(&e.unit_vectors) {
        // scaled copy of the unit vector, max |v| = 1, first largest entry positive
        let m = u.iter().fold(0.0f64, |a, x| a.max(x.abs()));
        let first = u.iter().position(|x| x.abs() == m).unwrap();
        assert!(u[first] > 0.0 && v[first] == 1.0);
        assert!(v.iter().zip(u).all(|(a, b)| (a - b / m).abs() < 1e-15));
        // orthogonal to the constants
        assert!(u.iter().sum::<f64>().abs() < 1e-10);
    }
}

#[test]
fn path_graph_closed_form_lanczos_and_dense() {
    for n in [1000, 60] {
        let expect: Vec<f64> = (1..=15)
            .map(|k| 2.0 - 2.0 * (PI * k as f64 / n as f64).cos())
            .collect();
        check_against(&path(n), 15, &expect);
    }
}

#[test]
fn cycle_graph_double_eigenvalues() {
    let n = 800;
    let expect: Vec<f64> = (1..=15usize)
        .map(|j| 2.0 - 2.0 * (2.0 * PI * j.div_ceil(2) as f64 / n as f64).cos())
        .collect();
    check_against(&cycle(n), 15, &expect);
}

#[test]
fn grid_graph_closed_form() {
    let m = 25;
    let p: Vec<f64> = (0..m)
        .map(|a| 2.0 - 2.0 * (PI * a as f64 / m as f64).cos())
        .collect();
    let mut all: Vec<f64> = (0..m)
        .flat_map(|a| (0..m).map(move |b| (a, b)))
        .map(|(a, b)| p[a] + p[b])
        .collect();
    all.sort_by(f64::total_cmp);
    check_against(&grid(m), 12, &all[1..13]);
}

fn union(a: &Mesh, b: &Mesh) -> Mesh {
    let off = a.vertices.len() as u32;
    let mut v = a.vertices.clone();
    v.extend(b.vertices.iter().map(|p| [p[0] + 10.0, p[1], p[2]]));
    let mut t = a.triangles.clone();
    t.extend(b.triangles.iter().map(|x| x.map(|i| i + off)));
    Mesh::from_triangles(v, t).unwrap()
}

#[test]
fn two_component_mesh_drops_both_trivial_pairs() {
    let a = icosphere(1.0, 3).unwrap();
    let b = torus(3.0, 1.0, 40, 20).unwrap();
    let m = union(&a, &b);
    let h = curvature::mean_curvature(&m);
    let l = affinity_matrix(&m, &h, 0.5).unwrap();
    let e = smallest_eigenpairs(&l, 10).unwrap();
    assert!(e.warnings.is_empty(), "{:?}", e.warnings);
    assert_eq!(e.n_trivial, 2);
    assert!(e.values.iter().all(|&x| x > 1e-8));
    assert!(max_residual(&l, &e.values, &e.unit_vectors) <= 1e-8 * l.norm_inf());
    assert!(max_orthogonality_error(&e.unit_vectors) < 1e-10);
    let na = a.n_vertices();
    for u in &e.unit_vectors {
        assert!(
            u[..na].iter().sum::<f64>().abs() < 1e-10 && u[na..].iter().sum::<f64>().abs() < 1e-10
        );
    }
    // the spectrum of a disjoint union is the union of the spectra: the affinity of
    // the union restricted to each part equals each part's own matrix only up to the
    // area normalisation, so compare against the sub-blocks of `l` itself
    let block = |lo: usize, hi: usize| {
        let (mut off, mut cols, mut vals) = (vec![0], Vec::new(), Vec::new());
        for i in lo..hi {
            for p in l.offsets[i]..l.offsets[i + 1] {
                cols.push(l.cols[p] - lo as u32);
                vals.push(l.vals[p]);
            }
            off.push(cols.len());
        }
        SymCsr::new(hi - lo, off, cols, vals).unwrap()
    };
    let ea = smallest_eigenpairs(&block(0, na), 10).unwrap();
    let eb = smallest_eigenpairs(&block(na, m.n_vertices()), 10).unwrap();
    let mut merged: Vec<f64> = ea.values.iter().chain(&eb.values).copied().collect();
    merged.sort_by(f64::total_cmp);
    for (got, want) in e.values.iter().zip(&merged) {
        assert!((got - want).abs() <= 1e-9 * want, "{got} vs {want}");
    }
}

#[test]
fn tiny_inputs_return_what_exists_with_a_warning() {
    // one triangle: 3 vertices, 1 component, 2 non-trivial pairs (both 3 for unit weights)
    let l = laplacian(3, &[(0, 1, 1.0), (1, 2, 1.0), (0, 2, 1.0)]);
    let e = smallest_eigenpairs(&l, 15).unwrap();
    assert_eq!(e.values.len(), 2);
    assert_eq!(e.warnings.len(), 1);
    assert!(e.values.iter().all(|x| (x - 3.0).abs() < 1e-12));
    // two separate edges: 2 components, 2 non-trivial pairs of eigenvalue 2 w
    let l = laplacian(4, &[(0, 1, 0.5), (2, 3, 0.5)]);
    let e = smallest_eigenpairs(&l, 3).unwrap();
    assert_eq!((e.values.len(), e.n_trivial), (2, 2));
    assert!(e.values.iter().all(|x| (x - 1.0).abs() < 1e-12));
    // isolated vertices only: nothing non-trivial
    let l = laplacian(2, &[]);
    let e = smallest_eigenpairs(&l, 3).unwrap();
    assert!(e.values.is_empty() && e.warnings.len() == 1);
    assert!(smallest_eigenpairs(&l, 0).unwrap().values.is_empty());
    // a large matrix with one small component among 20,000 isolated vertices: the dense
    // path works on the 3 non-isolated vertices only
    let e = smallest_eigenpairs(
        &laplacian(20_003, &[(20_000, 20_001, 1.0), (20_001, 20_002, 1.0)]),
        15,
    )
    .unwrap();
    assert_eq!(
        (e.values.len(), e.n_trivial, e.warnings.len()),
        (2, 20_001, 1)
    );
    assert!((e.values[0] - 1.0).abs() < 1e-12 && (e.values[1] - 3.0).abs() < 1e-12);
    assert!(e.unit_vectors[0][..20_000].iter().all(|x| *x == 0.0));
    // a sparse-path problem with fewer pairs than asked: many components
    let edges: Vec<(usize, usize, f64)> = (0..300).map(|i| (2 * i, 2 * i + 1, 1.0)).collect();
    let e = smallest_eigenpairs(&laplacian(600, &edges), 5).unwrap();
    assert_eq!((e.values.len(), e.n_trivial), (5, 300));
    assert!(e.values.iter().all(|x| (x - 2.0).abs() < 1e-10));
}

#[test]
fn rejects_non_laplacians_and_bad_options() {
    let bad = SymCsr::new(2, vec![0, 2, 4], vec![0, 1, 0, 1], vec![1.0, 1.0, 1.0, 1.0]).unwrap();
    assert!(smallest_eigenpairs(&bad, 1).is_err());
    let bad = SymCsr::new(
        2,
        vec![0, 2, 4],
        vec![0, 1, 0, 1],
        vec![2.0, -1.0, -1.0, 1.0],
    )
    .unwrap();
    assert!(smallest_eigenpairs(&bad, 1).is_err());
    assert!(smallest_eigenpairs(&SymCsr::new(0, vec![0], vec![], vec![]).unwrap(), 1).is_err());
    let o = LanczosOptions {
        block_size: 0,
        ..Default::default()
    };
    assert!(smallest_eigenpairs_with(&path(10), 1, &o).is_err());
    let o = LanczosOptions {
        tol: f64::NAN,
        ..Default::default()
    };
    assert!(smallest_eigenpairs_with(&path(10), 1, &o).is_err());
}

#[test]
fn deterministic_and_block_size_independent() {
    let l = grid(30);
    let a = smallest_eigenpairs(&l, 8).unwrap();
    let b = smallest_eigenpairs(&l, 8).unwrap();
    assert_eq!(a, b);
    for bs in [1, 2, 7] {
        let o = LanczosOptions {
            block_size: bs,
            ..Default::default()
        };
        let c = smallest_eigenpairs_with(&l, 8, &o).unwrap();
        for (x, y) in a.values.iter().zip(&c.values) {
            assert!((x - y).abs() <= 1e-9 * y, "block {bs}: {x} vs {y}");
        }
    }
}
