//! Input validation, edge weights in closed form, and degenerate inputs.
#![allow(clippy::needless_range_loop)] // CSR loops index several arrays by entry

mod common;

use common::*;
use mesh_io::{Mesh, VertexGraph};
use smcmr_solve::*;

/// Two triangles sharing the edge 1-2: vertices 0..4, edges 01 02 12 13 23.
fn quad() -> VertexGraph {
    let m = Mesh::from_triangles(
        vec![
            [0.0, 0.0, 0.0],
            [1.0, 0.0, 0.0],
            [0.0, 1.0, 0.0],
            [1.0, 1.0, 0.0],
        ],
        vec![[0, 1, 2], [1, 3, 2]],
    )
    .unwrap();
    VertexGraph::new(&m)
}

#[test]
fn edge_weights_closed_form() {
    let g = quad();
    // two channels; squared differences per edge: 01: 1+0, 02: 4+1, 12: 1+1, 13: 4+4, 23: 1+1
    let f = vec![vec![0.0, 1.0, 2.0, 3.0], vec![0.0, 0.0, 1.0, 2.0]];
    let sigma = 2.0;
    let m = (1.0 + 5.0 + 2.0 + 8.0 + 2.0) / 5.0;
    let w = edge_weights(&g, &f, sigma).unwrap();
    let expect = |d2: f64| (-d2 / (sigma * m)).exp();
    let d2 = |a: usize, b: usize| {
        let mut s = 0.0;
        for c in &f {
            s += (c[a] - c[b]) * (c[a] - c[b]);
        }
        s
    };
    for l in 0..4 {
        for e in g.offsets[l]..g.offsets[l + 1] {
            let j = g.neighbors[e] as usize;
            assert!((w[e] - expect(d2(l, j))).abs() < 1e-15);
        }
    }
    // scale invariance: the relative sigma makes w independent of the field's units
    let f2: Vec<Vec<f64>> = f
        .iter()
        .map(|c| c.iter().map(|x| 1e-4 * x).collect())
        .collect();
    let w2 = edge_weights(&g, &f2, sigma).unwrap();
    assert!(max_diff(&w, &w2) < 1e-12);
    // constant field: all weights 1
    let w3 = edge_weights(&g, &[vec![5.0; 4]], sigma).unwrap();
    assert!(w3.iter().all(|&x| x == 1.0));
}

#[test]
fn edge_weights_are_symmetric_on_a_sphere() {
    let g = VertexGraph::new(&icosphere(3));
    let mut r = rng(11);
    let f: Vec<Vec<f64>> = (0..3)
        .map(|_| (0..g.n_vertices()).map(|_| gauss(&mut r)).collect())
        .collect();
    let w = edge_weights(&g, &f, 10.0).unwrap();
    for l in 0..g.n_vertices() {
        for e in g.offsets[l]..g.offsets[l + 1] {
            let j = g.neighbors[e] as usize;
            let k = g.offsets[j] + g.neighbors(j).binary_search(&(l as u32)).unwrap();
            assert_eq!(w[e], w[k]);
            assert!(w[e] > 0.0 && w[e] <= 1.0);
        }
    }
}

#[test]
fn rejects_bad_input_and_parameters() {
    let g = quad();
    let f = vec![vec![0.0, 1.0, 2.0, 3.0]];
    let ok = SolveParams::default();
    let bad = |p: SolveParams| matches!(solve(&g, &f, &p, None), Err(Error::Param(_)));
    assert!(bad(SolveParams { p: 0.0, ..ok }));
    assert!(bad(SolveParams { p: 2.5, ..ok }));
    assert!(bad(SolveParams { p: f64::NAN, ..ok }));
    assert!(bad(SolveParams { alpha: -1.0, ..ok }));
    assert!(bad(SolveParams { beta: -1.0, ..ok }));
    assert!(bad(SolveParams { sigma: 0.0, ..ok }));
    assert!(bad(SolveParams { eps_rel: 0.0, ..ok }));
    assert!(bad(SolveParams {
        tol: f64::NAN,
        ..ok
    }));
    assert!(bad(SolveParams {
        lambda_decay: 1.5,
        ..ok
    }));
    assert!(bad(SolveParams {
        scheme: Scheme::Irls {
            outer: 0,
            cg_max: 5
        },
        ..ok
    }));
    let input =
        |f: &[Vec<f64>], c: Option<&[f64]>| matches!(solve(&g, f, &ok, c), Err(Error::Input(_)));
    assert!(input(&[vec![0.0, f64::NAN, 2.0, 3.0]], None));
    assert!(input(&[vec![0.0, 1.0, 2.0]], None));
    assert!(input(&f, Some(&[1.0, 1.0, 1.0])));
    assert!(input(&f, Some(&[1.0, -1.0, 1.0, 1.0])));
    assert!(input(&f, Some(&[1.0, f64::INFINITY, 1.0, 1.0])));
    let mut broken = g.clone();
    broken.neighbors[0] = 9;
    assert!(matches!(
        solve(&broken, &f, &ok, None),
        Err(Error::Input(_))
    ));
    let mut asym = g.clone();
    asym.neighbors.remove(0);
    for o in asym.offsets.iter_mut().skip(1) {
        *o -= 1;
    }
    assert!(matches!(solve(&asym, &f, &ok, None), Err(Error::Input(_))));
    let w = edge_weights(&g, &f, 10.0).unwrap();
    let mut w_asym = w.clone();
    w_asym[0] *= 0.5;
    assert!(matches!(
        energy(&g, &w_asym, &f[0], &f[0], &ok, None),
        Err(Error::Input(_))
    ));
    assert!(matches!(
        energy(&g, &w[1..], &f[0], &f[0], &ok, None),
        Err(Error::Input(_))
    ));
    // the messages are one line
    let msg = solve(&g, &[vec![0.0, 1.0]], &ok, None)
        .unwrap_err()
        .to_string();
    assert!(!msg.contains('\n') && msg.contains("channel 0"));
}

#[test]
fn degenerate_inputs_have_exact_answers() {
    let g = quad();
    // zero channels: nothing to do
    let s = solve(&g, &[], &SolveParams::default(), None).unwrap();
    assert!(s.u.is_empty() && s.log.is_empty());
    // a constant channel is its own minimiser, for every scheme
    for scheme in [Scheme::default(), Scheme::Exact, Scheme::Pfb] {
        let p = SolveParams {
            scheme,
            ..SolveParams::default()
        };
        let s = solve(&g, &[vec![2.5; 4], vec![0.0; 4]], &p, None).unwrap();
        assert_eq!(s.u[0], vec![2.5; 4]);
        assert_eq!(s.u[1], vec![0.0; 4]);
        assert_eq!(s.log[0].residual, 0.0);
    }
    // an empty graph
    let empty = VertexGraph {
        offsets: vec![0],
        neighbors: vec![],
    };
    let s = solve(&empty, &[vec![]], &SolveParams::default(), None).unwrap();
    assert_eq!(s.u, vec![Vec::<f64>::new()]);
    // alpha = beta = 0: J = 1/2 |u - f|^2 + const, minimised by u = f
    let f = vec![vec![0.0, 1.0, 2.0, 3.0]];
    let p = SolveParams {
        alpha: 0.0,
        scheme: Scheme::Exact,
        ..SolveParams::default()
    };
    let s = solve(&g, &f, &p, None).unwrap();
    assert!(max_diff(&s.u[0], &f[0]) < 1e-15);
}

#[test]
fn energy_closed_form_on_two_triangles() {
    let g = quad();
    let f = vec![0.0, 1.0, 2.0, 3.0];
    let u = vec![0.5, 1.0, 1.0, 2.0];
    let w = vec![1.0; g.neighbors.len()];
    let prm = SolveParams {
        p: 1.0,
        alpha: 2.0,
        beta: 3.0,
        ..SolveParams::default()
    };
    let c = [1.0, 0.0, 2.0, 1.0];
    let eps = regularisation_eps(&g, &w, &f, prm.eps_rel).unwrap();
    // g_l = sum_j (u_j - u_l)^2 over neighbours: 0:{1,2}, 1:{0,2,3}, 2:{0,1,3}, 3:{1,2}
    let gl = [0.25 + 0.25, 0.25 + 0.0 + 1.0, 0.25 + 0.0 + 1.0, 1.0 + 1.0];
    let fid = 0.5 * (0.25 + 0.0 + 1.0 + 1.0);
    let pen: f64 = gl.iter().map(|x| (x + eps * eps).sqrt()).sum();
    let smooth: f64 = gl.iter().zip(&c).map(|(x, c)| c * x).sum();
    let expect = fid + 2.0 * pen + 1.5 * smooth;
    let got = energy(&g, &w, &f, &u, &prm, Some(&c)).unwrap();
    assert!((got - expect).abs() < 1e-12, "{got} vs {expect}");
    assert_eq!(local_variation_sq(&g, &w, &u).unwrap(), gl.to_vec());
    // eps = 0.01 * RMS of |grad f|: g(f) = [1+4, 1+1+4, 4+1+1, 4+1]
    let rms = ((5.0 + 6.0 + 6.0 + 5.0) / 4.0f64).sqrt();
    assert!((eps - 0.01 * rms).abs() < 1e-15);
}

#[test]
fn unit_range_is_an_affine_map_onto_minus_one_one() {
    let y = scale_to_unit_range(&[3.0, 5.0, 4.0, 7.0]).unwrap();
    assert_eq!(y, vec![-1.0, 0.0, -0.5, 1.0]);
    assert_eq!(scale_to_unit_range(&[2.0, 2.0]).unwrap(), vec![0.0, 0.0]);
    assert!(scale_to_unit_range(&[]).unwrap().is_empty());
    assert!(matches!(
        scale_to_unit_range(&[1.0, f64::NAN]),
        Err(Error::Input(_))
    ));
}
