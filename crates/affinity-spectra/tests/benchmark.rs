//! On Princeton benchmark meshes (skipped when absent): the 15 smallest non-trivial
//! eigenpairs converge (including mesh 281 with triangles of area 2.6e-9), satisfy the
//! residual bound, are orthonormal and are not localised (participation ratio), and on
//! every shipped mesh no eigenvector lives on fewer than 20 vertices.

mod common;

use affinity_spectra::{
    affinity_matrix, smallest_eigenpairs, Eigenpairs, SymCsr, DEFAULT_K, DEFAULT_SIGMA,
};
use common::{max_orthogonality_error, max_residual, psb};

/// Participation ratio `(sum v^2)^2 / (n sum v^4)`: 1 for a constant-magnitude vector,
/// `1/n` for a single-vertex mode.
fn participation_ratio(v: &[f64]) -> f64 {
    let s2: f64 = v.iter().map(|x| x * x).sum();
    let s4: f64 = v.iter().map(|x| x.powi(4)).sum();
    s2 * s2 / (v.len() as f64 * s4)
}

/// The default affinity matrix of benchmark mesh `id` and its default eigenpairs.
fn spectra_of(dir: &std::path::Path, id: u32) -> (SymCsr, Eigenpairs) {
    let mesh = mesh_io::read(&dir.join(format!("off/{id}.off"))).unwrap();
    let h = curvature::mean_curvature(&mesh);
    let l = affinity_matrix(&mesh, &h, DEFAULT_SIGMA).unwrap();
    let e = smallest_eigenpairs(&l, DEFAULT_K).unwrap();
    (l, e)
}

/// The smallest participation ratio over the eigenvectors.
fn min_participation_ratio(e: &Eigenpairs) -> f64 {
    e.unit_vectors
        .iter()
        .map(|v| participation_ratio(v))
        .fold(f64::INFINITY, f64::min)
}

#[test]
fn benchmark_meshes_converge_and_are_delocalised() {
    let Some(dir) = psb() else { return };
    // 1, 21, 281, 317, 341: one per kind of trouble seen while building; 257, 321, 329,
    // 393: the meshes with single- or few-vertex modes before the affinity's fixed scale,
    // area floor and patch curvature (see affinity_spectra::affinity)
    for id in [1, 21, 257, 281, 317, 321, 329, 341, 393] {
        let (l, e) = spectra_of(&dir, id);
        assert!(e.warnings.is_empty(), "mesh {id}: {:?}", e.warnings);
        assert_eq!(e.values.len(), DEFAULT_K, "mesh {id}");
        let res = max_residual(&l, &e.values, &e.unit_vectors);
        assert!(res <= 1e-8 * l.norm_inf(), "mesh {id}: residual {res:e}");
        assert!(
            max_orthogonality_error(&e.unit_vectors) < 1e-10,
            "mesh {id}"
        );
        assert!(
            e.values.windows(2).all(|w| w[0] <= w[1]) && e.values[0] > 0.0,
            "mesh {id}"
        );
        let pr = min_participation_ratio(&e);
        println!(
            "mesh {id}: n {} components {} min PR {pr:.3} solves {}",
            l.n, e.n_trivial, e.n_solves
        );
        assert!(pr >= 0.01, "mesh {id}: a localised eigenvector, PR {pr}");
    }
}

/// Every shipped mesh, all 15 vectors: none lives on fewer than 20 vertices
/// (`PR * n >= 20`), and only the three meshes documented in
/// `affinity_spectra::affinity` (a hand on 6 and 19, two small patches on 287, each
/// mode on about 100 vertices) have one with `PR < 0.01`. Before the affinity's fixed
/// scale, area floor and patch curvature, 30 meshes had a mode on fewer than 20
/// vertices (most on one).
#[test]
fn no_eigenvector_of_any_benchmark_mesh_is_localised() {
    let Some(dir) = psb() else { return };
    let tsv = std::fs::read_to_string(dir.join("meshes.tsv")).unwrap();
    let ids: Vec<u32> = tsv
        .lines()
        .skip(1)
        .map(|l| l.split('\t').next().unwrap().parse().unwrap())
        .collect();
    assert_eq!(ids.len(), 304);
    let mut below = Vec::new();
    for id in ids {
        let (l, e) = spectra_of(&dir, id);
        let n = l.n as f64;
        let pr = min_participation_ratio(&e);
        assert!(
            pr * n >= 20.0,
            "mesh {id}: an eigenvector on {:.1} vertices",
            pr * n
        );
        if pr < 0.01 {
            below.push(id);
        }
    }
    println!("meshes with an eigenvector of PR < 0.01: {below:?}");
    assert!(
        below.iter().all(|id| [6, 19, 287].contains(id)),
        "{below:?}"
    );
}
