//! On Princeton benchmark meshes (skipped when absent): the 15 smallest non-trivial
//! eigenpairs converge (including mesh 281 with triangles of area 2.6e-9), satisfy the
//! residual bound, are orthonormal and are not localised (participation ratio).

mod common;

use affinity_spectra::{affinity_matrix, smallest_eigenpairs, DEFAULT_K, DEFAULT_SIGMA};
use common::{max_orthogonality_error, max_residual, psb};

/// Participation ratio `(sum v^2)^2 / (n sum v^4)`: 1 for a constant-magnitude vector,
/// `1/n` for a single-vertex mode.
fn participation_ratio(v: &[f64]) -> f64 {
    let s2: f64 = v.iter().map(|x| x * x).sum();
    let s4: f64 = v.iter().map(|x| x.powi(4)).sum();
    s2 * s2 / (v.len() as f64 * s4)
}

#[test]
fn benchmark_meshes_converge_and_are_delocalised() {
    let Some(dir) = psb() else { return };
    for id in [1, 21, 281, 317, 341] {
        let mesh = mesh_io::read(&dir.join(format!("off/{id}.off"))).unwrap();
        let h = curvature::mean_curvature(&mesh);
        let l = affinity_matrix(&mesh, &h, DEFAULT_SIGMA).unwrap();
        let e = smallest_eigenpairs(&l, DEFAULT_K).unwrap();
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
        let pr = e
            .unit_vectors
            .iter()
            .map(|v| participation_ratio(v))
            .fold(f64::INFINITY, f64::min);
        println!(
            "mesh {id}: n {} components {} min PR {pr:.3} solves {}",
            l.n, e.n_trivial, e.n_solves
        );
        assert!(pr >= 0.01, "mesh {id}: a localised eigenvector, PR {pr}");
    }
}
