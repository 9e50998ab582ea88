//! The solver on a real benchmark mesh (241, 3,478 vertices) with the coordinate stand-in
//! field; skipped when the Princeton benchmark (../shared) is absent.

mod common;

use mesh_io::VertexGraph;
use smcmr_solve::*;

fn coordinate_field(mesh: &mesh_io::Mesh) -> Vec<Vec<f64>> {
    (0..3)
        .map(|k| {
            let c: Vec<f64> = mesh.vertices.iter().map(|p| p[k]).collect();
            scale_to_unit_range(&c).unwrap()
        })
        .collect()
}

#[test]
fn benchmark_mesh_exact_is_stationary_and_irls_descends() {
    let Some(psb) = common::psb_dir() else { return };
    let mesh = mesh_io::read(&psb.join("off/241.off")).unwrap();
    let g = VertexGraph::new(&mesh);
    let f = coordinate_field(&mesh);
    let exact = SolveParams {
        scheme: Scheme::Exact,
        tol: 1e-10,
        max_iter: 500,
        ..SolveParams::default()
    };
    let sol = solve(&g, &f, &exact, None).unwrap();
    for (c, log) in sol.log.iter().enumerate() {
        let fnorm = f[c].iter().map(|x| x * x).sum::<f64>().sqrt();
        let r0 = stationarity_residual(&g, &sol.weights, &f[c], &f[c], &exact, None).unwrap();
        assert!(
            log.residual < 1e-6 * fnorm,
            "channel {c}: residual {:e}",
            log.residual
        );
        assert!(log.residual < 1e-6 * r0);
        assert!(log.energy.windows(2).all(|e| e[1] <= e[0] * (1.0 + 1e-12)));
    }
    let irls = solve(&g, &f, &SolveParams::default(), None).unwrap();
    for (c, log) in irls.log.iter().enumerate() {
        assert_eq!(log.iterations, 3);
        assert!(log.inner.iter().all(|&k| k <= 100));
        assert!(
            log.energy.windows(2).all(|e| e[1] <= e[0] * (1.0 + 1e-12)),
            "channel {c}"
        );
        // the logged energy is the public J
        let j = energy(
            &g,
            &irls.weights,
            &f[c],
            &irls.u[c],
            &SolveParams::default(),
            None,
        )
        .unwrap();
        assert!((j - log.energy[3]).abs() <= 1e-12 * j);
    }
}
