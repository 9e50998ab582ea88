//! The mathematics of the step-1 solver: gradient, stationarity, closed forms, monotone
//! energy, and recovery of a noisy piecewise-constant function.
#![allow(clippy::needless_range_loop)] // CSR loops index several arrays by entry

mod common;

use common::*;
use mesh_io::VertexGraph;
use smcmr_solve::*;

/// Noisy three-band function on an icosphere: (graph, labels, f).
fn noisy_bands(level: u32, noise: f64, seed: u64) -> (VertexGraph, Vec<usize>, Vec<f64>) {
    let mesh = icosphere(level);
    let g = VertexGraph::new(&mesh);
    let mut r = rng(seed);
    let labels: Vec<usize> = mesh.vertices.iter().map(band).collect();
    let f = labels
        .iter()
        .map(|&l| l as f64 + noise * gauss(&mut r))
        .collect();
    (g, labels, f)
}

fn params(p: f64, alpha: f64, beta: f64, scheme: Scheme) -> SolveParams {
    SolveParams {
        p,
        alpha,
        beta,
        scheme,
        ..SolveParams::default()
    }
}

#[test]
fn analytic_gradient_matches_finite_differences() {
    let (g, _, f) = noisy_bands(2, 0.3, 1);
    let n = g.n_vertices();
    let mut r = rng(2);
    let u: Vec<f64> = f.iter().map(|x| x + 0.2 * gauss(&mut r)).collect();
    let c: Vec<f64> = (0..n).map(|_| 0.2 + gauss(&mut r).abs()).collect();
    let w = edge_weights(&g, std::slice::from_ref(&f), 10.0).unwrap();
    for &(p, beta) in &[(0.8, 0.0), (0.8, 2.0), (1.0, 0.5), (1.5, 1.0), (2.0, 3.0)] {
        let prm = params(p, 3.0, beta, Scheme::Exact);
        let bf = if beta > 0.0 { Some(c.as_slice()) } else { None };
        let grad = energy_gradient(&g, &w, &f, &u, &prm, bf).unwrap();
        let h = 1e-6;
        let mut worst = 0.0f64;
        for l in (0..n).step_by(7) {
            let mut up = u.clone();
            up[l] += h;
            let mut dn = u.clone();
            dn[l] -= h;
            let fd = (energy(&g, &w, &f, &up, &prm, bf).unwrap()
                - energy(&g, &w, &f, &dn, &prm, bf).unwrap())
                / (2.0 * h);
            worst = worst.max((fd - grad[l]).abs() / (1.0 + grad[l].abs()));
        }
        assert!(
            worst < 1e-6,
            "p = {p}, beta = {beta}: gradient vs finite differences off by {worst:e}"
        );
    }
}

#[test]
fn exact_scheme_reaches_a_stationary_point() {
    let (g, _, f) = noisy_bands(3, 0.3, 3);
    for &p in &[0.8, 1.0, 1.5] {
        let prm = SolveParams {
            tol: 1e-13,
            max_iter: 2000,
            ..params(p, 10.0, 0.0, Scheme::Exact)
        };
        let sol = solve(&g, std::slice::from_ref(&f), &prm, None).unwrap();
        let log = &sol.log[0];
        let fnorm = f.iter().map(|x| x * x).sum::<f64>().sqrt();
        // the public residual agrees with the logged one
        let res = stationarity_residual(&g, &sol.weights, &f, &sol.u[0], &prm, None).unwrap();
        assert!((res - log.residual).abs() <= 1e-12 * fnorm.max(1.0));
        assert!(
            res < 1e-6 * fnorm,
            "p = {p}: residual {res:e} (|f| = {fnorm:.3}) after {} iterations",
            log.iterations
        );
        // and it is far below the residual at the start
        let r0 = stationarity_residual(&g, &sol.weights, &f, &f, &prm, None).unwrap();
        assert!(res < 1e-6 * r0);
    }
}

#[test]
fn irls_run_long_converges_to_the_exact_fixed_point() {
    let (g, _, f) = noisy_bands(3, 0.3, 4);
    let p = 1.2; // strictly convex: a unique minimiser
    let exact = SolveParams {
        tol: 1e-13,
        max_iter: 2000,
        ..params(p, 5.0, 0.5, Scheme::Exact)
    };
    // to convergence: the f64 CG (the f32 one stops at its rounding floor, about 1e-6)
    let irls = SolveParams {
        tol: 1e-13,
        cg_tol: 1e-13,
        precision: CgPrecision::Double,
        ..params(
            p,
            5.0,
            0.5,
            Scheme::Irls {
                outer: 2000,
                cg_max: 2000,
            },
        )
    };
    let a = solve(&g, std::slice::from_ref(&f), &exact, None).unwrap();
    let b = solve(&g, std::slice::from_ref(&f), &irls, None).unwrap();
    assert!(b.log[0].residual < 1e-6 * a.log[0].energy[0].sqrt());
    assert!(
        max_diff(&a.u[0], &b.u[0]) < 1e-6,
        "max diff {:e}",
        max_diff(&a.u[0], &b.u[0])
    );
}

#[test]
fn p2_equals_direct_solve_with_derived_constants() {
    let (g, _, f) = noisy_bands(2, 0.3, 5);
    let (alpha, beta) = (3.0, 1.5);
    let w = edge_weights(&g, std::slice::from_ref(&f), 10.0).unwrap();
    // for p = 2, b = 1 and grad J = (I + (2 alpha + 2 beta) L_w) u - f
    let coef: Vec<f64> = w.iter().map(|x| (2.0 * alpha + 2.0 * beta) * x).collect();
    let reference = dense_laplacian_solve(&g, &coef, &f);
    let exact = solve(
        &g,
        std::slice::from_ref(&f),
        &params(2.0, alpha, beta, Scheme::Exact),
        None,
    )
    .unwrap();
    assert!(
        max_diff(&exact.u[0], &reference) < 1e-10,
        "exact off by {:e}",
        max_diff(&exact.u[0], &reference)
    );
    assert!(
        exact.log[0].iterations <= 2,
        "p = 2 needs one solve, got {}",
        exact.log[0].iterations
    );
    let irls = SolveParams {
        cg_tol: 1e-14,
        precision: CgPrecision::Double,
        ..params(
            2.0,
            alpha,
            beta,
            Scheme::Irls {
                outer: 1,
                cg_max: 1000,
            },
        )
    };
    let it = solve(&g, std::slice::from_ref(&f), &irls, None).unwrap();
    assert!(
        max_diff(&it.u[0], &reference) < 1e-9,
        "IRLS off by {:e}",
        max_diff(&it.u[0], &reference)
    );
    // PFB with a constant step lambda = 1 is a contraction for p = 2 and reaches the same point
    let pfb = SolveParams {
        lambda0: 1.0,
        lambda_decay: 1.0,
        tol: 1e-14,
        max_iter: 20000,
        ..params(2.0, alpha, beta, Scheme::Pfb)
    };
    let pf = solve(&g, std::slice::from_ref(&f), &pfb, None).unwrap();
    assert!(
        max_diff(&pf.u[0], &reference) < 1e-8,
        "PFB off by {:e}",
        max_diff(&pf.u[0], &reference)
    );
    // the printed (4.14) constants (alpha gamma + beta w, i.e. 2 alpha + beta) give another point
    let printed: Vec<f64> = w.iter().map(|x| (2.0 * alpha + beta) * x).collect();
    assert!(max_diff(&dense_laplacian_solve(&g, &printed, &f), &reference) > 1e-3);
}

#[test]
fn p2_with_per_vertex_beta_factors_equals_direct_solve() {
    let (g, _, f) = noisy_bands(2, 0.3, 6);
    let n = g.n_vertices();
    let c: Vec<f64> = (0..n)
        .map(|l| {
            if l % 3 == 0 {
                0.0
            } else {
                1.0 + (l % 5) as f64
            }
        })
        .collect();
    let (alpha, beta) = (2.0, 0.7);
    let w = edge_weights(&g, std::slice::from_ref(&f), 10.0).unwrap();
    let mut coef = vec![0.0; w.len()];
    for l in 0..n {
        for e in g.offsets[l]..g.offsets[l + 1] {
            let j = g.neighbors[e] as usize;
            coef[e] = w[e] * (2.0 * alpha + beta * (c[l] + c[j]));
        }
    }
    let reference = dense_laplacian_solve(&g, &coef, &f);
    let sol = solve(
        &g,
        std::slice::from_ref(&f),
        &params(2.0, alpha, beta, Scheme::Exact),
        Some(&c),
    )
    .unwrap();
    assert!(max_diff(&sol.u[0], &reference) < 1e-10);
}

#[test]
fn irls_energy_never_increases() {
    let (g, _, f) = noisy_bands(3, 0.3, 7);
    for &p in &[0.8, 1.0, 1.5, 2.0] {
        for scheme in [
            Scheme::Irls {
                outer: 25,
                cg_max: 3,
            },
            Scheme::Irls {
                outer: 25,
                cg_max: 100,
            },
            Scheme::Exact,
        ] {
            let prm = SolveParams {
                tol: 0.0,
                max_iter: 25,
                ..params(p, 10.0, 0.3, scheme)
            };
            let sol = solve(&g, std::slice::from_ref(&f), &prm, None).unwrap();
            let e = &sol.log[0].energy;
            assert_eq!(e.len(), 26);
            for k in 1..e.len() {
                assert!(
                    e[k] <= e[k - 1] * (1.0 + 1e-12),
                    "p = {p}, {scheme:?}: J rose at {k}: {} -> {}",
                    e[k - 1],
                    e[k]
                );
            }
            assert!(e[25] < e[0]);
        }
    }
}

#[test]
fn p08_recovers_noisy_bands() {
    // J is not scale-free (fidelity ~ s^2, penalty ~ s^p): for values 0/1/2 and noise 0.3 the
    // length term must be weaker than the spectral default alpha = 10, at which the three
    // bands merge into one (collapse is cheaper than ~800 boundary vertices at alpha = 10).
    let (g, labels, f) = noisy_bands(4, 0.3, 8);
    assert_eq!(g.n_vertices(), 2562);
    let acc_f = threshold_accuracy(&f, &labels);
    for scheme in [Scheme::default(), Scheme::Exact, Scheme::Pfb] {
        let prm = SolveParams {
            alpha: 0.3,
            scheme,
            ..SolveParams::default()
        };
        let sol = solve(&g, std::slice::from_ref(&f), &prm, None).unwrap();
        let acc_u = threshold_accuracy(&sol.u[0], &labels);
        eprintln!("{scheme:?}: thresholding f {acc_f:.4}, thresholding u* {acc_u:.4}");
        assert!(acc_u > 0.97, "{scheme:?}: u* accuracy {acc_u}");
        assert!(acc_u > acc_f + 0.03, "{scheme:?}: u* {acc_u} vs f {acc_f}");
    }
}
