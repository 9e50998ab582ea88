//! The coupled-channel mode (`Coupling::Joint`): its gradient against finite differences of
//! the joint functional, monotone energy, equality with the separate mode for one channel,
//! stationarity of the exact scheme, and shared boundaries.
#![allow(clippy::needless_range_loop)]

mod common;

use common::*;
use mesh_io::VertexGraph;
use smcmr_solve::*;

/// Three channels on an icosphere: two noisy step functions of z with the SAME boundary at
/// z = 0 but different jump sizes, and one of x with its boundary elsewhere.
fn channels(level: u32, noise: f64, seed: u64) -> (VertexGraph, Vec<Vec<f64>>) {
    let mesh = icosphere(level);
    let g = VertexGraph::new(&mesh);
    let mut r = rng(seed);
    let mut f = vec![Vec::new(), Vec::new(), Vec::new()];
    for v in &mesh.vertices {
        let up = if v[2] > 0.0 { 1.0 } else { 0.0 };
        f[0].push(up + noise * gauss(&mut r));
        f[1].push(0.5 * up + noise * gauss(&mut r));
        f[2].push(if v[0] > 0.3 { 1.0 } else { -1.0 } + noise * gauss(&mut r));
    }
    (g, f)
}

fn joint(p: f64, alpha: f64, beta: f64, scheme: Scheme) -> SolveParams {
    SolveParams {
        p,
        alpha,
        beta,
        scheme,
        coupling: Coupling::Joint,
        ..SolveParams::default()
    }
}

#[test]
fn joint_gradient_matches_finite_differences_of_the_joint_energy() {
    let (g, f) = channels(2, 0.3, 1);
    let n = g.n_vertices();
    let mut r = rng(2);
    let u: Vec<Vec<f64>> = f
        .iter()
        .map(|c| c.iter().map(|x| x + 0.2 * gauss(&mut r)).collect())
        .collect();
    let fac: Vec<f64> = (0..n).map(|_| 0.2 + gauss(&mut r).abs()).collect();
    let w = edge_weights(&g, &f, 10.0).unwrap();
    for &(p, beta) in &[(0.8, 0.0), (0.8, 2.0), (1.0, 0.5), (1.5, 1.0), (2.0, 3.0)] {
        let prm = joint(p, 3.0, beta, Scheme::Exact);
        let bf = (beta > 0.0).then_some(fac.as_slice());
        let grad = joint_energy_gradient(&g, &w, &f, &u, &prm, bf).unwrap();
        let h = 1e-6;
        let mut worst = 0.0f64;
        for c in 0..f.len() {
            for l in (c..n).step_by(7) {
                let mut up = u.clone();
                up[c][l] += h;
                let mut dn = u.clone();
                dn[c][l] -= h;
                let fd = (joint_energy(&g, &w, &f, &up, &prm, bf).unwrap()
                    - joint_energy(&g, &w, &f, &dn, &prm, bf).unwrap())
                    / (2.0 * h);
                worst = worst.max((fd - grad[c][l]).abs() / (1.0 + grad[c][l].abs()));
            }
        }
        assert!(
            worst < 1e-6,
            "p = {p}, beta = {beta}: joint gradient vs finite differences off by {worst:e}"
        );
        // the coupling is real: the joint gradient is not the separate channels' gradients
        let sep = energy_gradient(&g, &w, &f[0], &u[0], &prm, bf).unwrap();
        if p < 2.0 {
            assert!(max_diff(&sep, &grad[0]) > 1e-3, "p = {p}: no coupling");
        }
    }
}

#[test]
fn joint_energy_never_increases_under_irls_and_exact() {
    let (g, f) = channels(3, 0.3, 3);
    for &p in &[0.8, 1.0, 1.5] {
        for scheme in [
            Scheme::Irls {
                outer: 20,
                cg_max: 3,
            },
            Scheme::Irls {
                outer: 20,
                cg_max: 100,
            },
            Scheme::Exact,
        ] {
            let prm = SolveParams {
                tol: 0.0,
                max_iter: 20,
                ..joint(p, 1.0, 0.3, scheme)
            };
            let sol = solve(&g, &f, &prm, None).unwrap();
            assert_eq!(sol.u.len(), 3);
            assert_eq!(sol.log.len(), 1, "one log for the block");
            let e = &sol.log[0].energy;
            assert_eq!(e.len(), 21);
            for k in 1..e.len() {
                assert!(
                    e[k] <= e[k - 1] * (1.0 + 1e-12),
                    "p = {p}, {scheme:?}: J rose at {k}: {} -> {}",
                    e[k - 1],
                    e[k]
                );
            }
            assert!(e[20] < 0.9 * e[0], "p = {p}, {scheme:?}: J barely fell");
            // the logged J is the public joint energy of the returned u
            let j = joint_energy(&g, &sol.weights, &f, &sol.u, &prm, None).unwrap();
            assert!((j - e[20]).abs() <= 1e-12 * j, "{j} vs {}", e[20]);
        }
    }
}

#[test]
fn joint_exact_reaches_a_stationary_point_of_the_joint_energy() {
    let (g, f) = channels(3, 0.3, 4);
    let prm = SolveParams {
        tol: 1e-13,
        max_iter: 2000,
        ..joint(1.0, 1.0, 0.0, Scheme::Exact)
    };
    let sol = solve(&g, &f, &prm, None).unwrap();
    let grad = joint_energy_gradient(&g, &sol.weights, &f, &sol.u, &prm, None).unwrap();
    let res = grad.iter().flatten().map(|x| x * x).sum::<f64>().sqrt();
    let fnorm = f.iter().flatten().map(|x| x * x).sum::<f64>().sqrt();
    assert!((res - sol.log[0].residual).abs() <= 1e-10 * fnorm);
    assert!(res < 1e-8 * fnorm, "joint stationarity residual {res:e}");
    // and the start is far from stationary, so the check can fail
    let g0 = joint_energy_gradient(&g, &sol.weights, &f, &f, &prm, None).unwrap();
    assert!(g0.iter().flatten().map(|x| x * x).sum::<f64>().sqrt() > 1e-2 * fnorm);
}

#[test]
fn one_channel_joint_equals_separate() {
    let (g, f) = channels(3, 0.3, 5);
    let one = std::slice::from_ref(&f[0]);
    let fac: Vec<f64> = (0..g.n_vertices())
        .map(|l| 0.5 + (l % 3) as f64 * 0.25)
        .collect();
    for scheme in [Scheme::default(), Scheme::Exact, Scheme::Pfb] {
        for beta in [0.0, 0.5] {
            // the joint mode's CG is f64; so is the separate one's here, to compare bits
            let sep = SolveParams {
                max_iter: 30,
                beta,
                scheme,
                precision: CgPrecision::Double,
                ..SolveParams::default()
            };
            let jnt = SolveParams {
                coupling: Coupling::Joint,
                ..sep
            };
            let bf = (beta > 0.0).then_some(fac.as_slice());
            let a = solve(&g, one, &sep, bf).unwrap();
            let b = solve(&g, one, &jnt, bf).unwrap();
            let diff = max_diff(&a.u[0], &b.u[0]);
            assert!(diff <= 1e-12, "{scheme:?}, beta {beta}: differ by {diff:e}");
            assert_eq!(a.log[0].iterations, b.log[0].iterations);
            for (x, y) in a.log[0].energy.iter().zip(&b.log[0].energy) {
                assert!((x - y).abs() <= 1e-12 * x.abs(), "{scheme:?}: J {x} vs {y}");
            }
            assert!((a.log[0].eps - b.log[0].eps).abs() <= 1e-15 * a.log[0].eps);
            let e1 = energy(&g, &a.weights, &f[0], &a.u[0], &sep, bf).unwrap();
            let e2 =
                joint_energy(&g, &a.weights, one, std::slice::from_ref(&a.u[0]), &sep, bf).unwrap();
            assert!((e1 - e2).abs() <= 1e-12 * e1);
        }
    }
}

/// Two channels jumping at the same place: the joint mode pays for the shared boundary
/// once, so on a weak channel whose jump alone is not worth its length it keeps the jump
/// that the separate mode flattens away.
#[test]
fn joint_channels_share_their_boundary() {
    let (g, f) = channels(3, 0.05, 6);
    let mesh = icosphere(3);
    // a weak, clean copy of the z-boundary next to a strong one
    let weak: Vec<f64> = mesh
        .vertices
        .iter()
        .map(|v| if v[2] > 0.0 { 0.08 } else { 0.0 })
        .collect();
    let ff = vec![f[0].clone(), weak];
    let base = SolveParams {
        alpha: 0.3,
        ..SolveParams::default()
    };
    let jump = |u: &[f64]| {
        let (mut hi, mut lo, mut nh, mut nl) = (0.0, 0.0, 0.0, 0.0);
        for (v, x) in mesh.vertices.iter().zip(u) {
            if v[2] > 0.2 {
                hi += x;
                nh += 1.0;
            } else if v[2] < -0.2 {
                lo += x;
                nl += 1.0;
            }
        }
        hi / nh - lo / nl
    };
    let sep = solve(&g, &ff, &base, None).unwrap();
    let jnt = solve(
        &g,
        &ff,
        &SolveParams {
            coupling: Coupling::Joint,
            ..base
        },
        None,
    )
    .unwrap();
    let (js, jj) = (jump(&sep.u[1]), jump(&jnt.u[1]));
    assert!(
        jj > 0.06 && jj > 1.5 * js,
        "weak channel's jump: separate {js:.4}, joint {jj:.4} (input 0.08)"
    );
}

#[test]
fn joint_input_errors_are_one_line() {
    let (g, f) = channels(1, 0.1, 7);
    let w = edge_weights(&g, &f, 10.0).unwrap();
    let prm = joint(0.8, 1.0, 0.0, Scheme::default());
    let short = vec![f[0].clone(), f[1][..3].to_vec()];
    for e in [
        joint_energy(&g, &w, &f, &short, &prm, None).unwrap_err(),
        joint_energy(&g, &w, &f, &f[..2], &prm, None).unwrap_err(),
        joint_energy_gradient(&g, &w[..2], &f, &f, &prm, None).unwrap_err(),
    ] {
        let s = e.to_string();
        assert!(!s.is_empty() && !s.contains('\n'), "{s}");
    }
    let mut nan = f.clone();
    nan[2][4] = f64::NAN;
    assert!(solve(&g, &nan, &prm, None).is_err());
    // zero channels: an empty solution in both modes
    let s = solve(&g, &[], &prm, None).unwrap();
    assert!(s.u.is_empty() && s.log.is_empty());
}
