//! Step 1 of SMCMR (Algorithm 1): the partition function of every channel.

use crate::bfs_order::{bfs_order, permute_graph, unpermute_entries, unpermute_vertices};
use crate::block_cg::PAR_FROM_VERTICES;
use crate::block_cg_f32::{LANES, LANES_LARGE};
use crate::graph_check::check_graph;
use crate::model::{check_beta_factor, Model};
use crate::weights::{check_field, edge_weights_unchecked};
use crate::{exact, irls, joint_solve, pfb, Coupling, Error, Scheme, SolveParams};
use mesh_io::VertexGraph;
use rayon::prelude::*;

/// What happened while minimising one channel.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct ChannelLog {
    /// Number of outer iterations run (0 for a channel constant on every edge, which is
    /// returned unchanged as its own exact minimiser).
    pub iterations: usize,
    /// `J(u^k)` for `k = 0..=iterations` (`energy[0] = J(f)`), length `iterations + 1`.
    pub energy: Vec<f64>,
    /// `|u^k - u^{k-1}| / |u^{k-1}|` for `k = 1..=iterations`.
    pub rel_change: Vec<f64>,
    /// Inner steps per iteration: CG steps for IRLS, 1 factorisation for Exact, 0 for PFB.
    /// (Absent from logs written before it was recorded: read as empty.)
    #[serde(default)]
    pub inner: Vec<usize>,
    /// IRLS only: the relative residual `|f - (I + L_a) u| / |f|` of the lagged linear
    /// system when its CG stopped, per iteration (empty for the other schemes, and in logs
    /// written before it was recorded).
    #[serde(default)]
    pub inner_residual: Vec<f64>,
    /// `|grad J(u)|_2` at the returned `u` (see [`crate::stationarity_residual`]).
    pub residual: f64,
    /// The regularisation `eps` used for this channel (units of `f`).
    pub eps: f64,
}

impl ChannelLog {
    pub(crate) fn start(eps: f64, j0: f64) -> Self {
        ChannelLog {
            iterations: 0,
            energy: vec![j0],
            rel_change: Vec::new(),
            inner: Vec::new(),
            inner_residual: Vec::new(),
            residual: 0.0,
            eps,
        }
    }

    pub(crate) fn push(&mut self, j: f64, rc: f64, inner: usize) {
        self.iterations += 1;
        self.energy.push(j);
        self.rel_change.push(rc);
        self.inner.push(inner);
    }
}

/// The partition functions `u` (one per input channel) and how they were obtained.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Solution {
    /// `d` channels of `n` values, units of `f`.
    pub u: Vec<Vec<f64>>,
    /// One log per channel ([`Coupling::Separate`]), or one log for the whole block
    /// ([`Coupling::Joint`]: `J` is then the joint functional, see [`crate::joint_solve`]).
    pub log: Vec<ChannelLog>,
    /// The edge weights (4.15) used, aligned with `graph.neighbors`.
    pub weights: Vec<f64>,
}

/// With `params.coupling = Separate` (default): minimises, independently for every channel
/// `f_c` of `f`, the SMCMR functional (4.1)
/// `J(u) = 1/2 |u - f_c|^2 + (alpha/p) sum_l (|grad_w u_l|^2 + eps^2)^(p/2) +
/// (beta/2) sum_l c_l |grad_w u_l|^2`
/// with the weights `w` of [`crate::edge_weights`] computed once from all channels, `eps`
/// from [`crate::regularisation_eps`] per channel and `c_l = beta_factor[l]` (all 1 when
/// `None`; pass e.g. `exp(-(|H_l| / H90)^2)` so the smoothing vanishes at high curvature).
/// `beta = 0` is the piecewise-constant model (4.2). The scheme is `params.scheme`; the
/// default (IRLS, 3 outer iterations of at most 100 CG steps) is an early-stopped
/// minimisation, see [`Scheme`]. Channels run in parallel (rayon); each iteration costs
/// O(#adjacency entries) except the Cholesky of [`Scheme::Exact`].
///
/// With `params.coupling = Joint`: minimises the coupled functional of
/// [`crate::joint_energy`] over all channels at once (same weights, one `eps` from the joint
/// variation, same scheme), one block solve per iteration ([`crate::joint_solve`]); the
/// log then has one entry for the block.
///
/// From 200k vertices on, the minimisation runs on a breadth-first renumbering of the graph
/// (for cache locality) and the results are numbered back; they then differ from the
/// plain run at rounding level (see `REORDER_FROM_VERTICES` in the source). From the same
/// size the separate mode's channel groups run one after the other with every CG step on
/// all cores and the lagged coefficients stored in single precision (about 40 % of the
/// stage's memory for 8 channels; results within the CG's rounding sensitivity).
///
/// Shapes: `f` is `d` channels of `n = graph.n_vertices()` values; `beta_factor` has `n`
/// values. `d = 0` returns an empty solution.
///
/// # Errors
/// [`Error::Param`] for a parameter out of range (see [`SolveParams::validate`]);
/// [`Error::Input`] for a channel or factor of the wrong length, a NaN/infinite value, a
/// negative factor or a malformed graph; [`Error::Numerical`] if an iterate becomes
/// non-finite or the Cholesky factorisation fails.
pub fn solve(
    graph: &VertexGraph,
    f: &[Vec<f64>],
    params: &SolveParams,
    beta_factor: Option<&[f64]>,
) -> Result<Solution, Error> {
    params.validate()?;
    check_graph(graph)?;
    let n = graph.n_vertices();
    check_field(n, f)?;
    if let Some(c) = beta_factor {
        check_beta_factor(n, c)?;
    }
    if n < REORDER_FROM_VERTICES {
        return solve_valid(graph, f, params, beta_factor);
    }
    // a large mesh: solve on the breadth-first renumbering, then number back
    solve_renumbered(graph, f, params, beta_factor, &bfs_order(graph))
}

/// [`solve_valid`] on `graph` renumbered by `order` (`order[i]`: old index of new vertex
/// `i`), the results numbered back.
fn solve_renumbered(
    graph: &VertexGraph,
    f: &[Vec<f64>],
    params: &SolveParams,
    beta_factor: Option<&[f64]>,
    order: &[u32],
) -> Result<Solution, Error> {
    let (pg, pos) = permute_graph(graph, order);
    let pick = |v: &[f64]| -> Vec<f64> { order.iter().map(|&o| v[o as usize]).collect() };
    let pf: Vec<Vec<f64>> = f.iter().map(|c| pick(c)).collect();
    let pc = beta_factor.map(pick);
    let Solution { u, log, weights } = solve_valid(&pg, &pf, params, pc.as_deref())?;
    drop((pg, pf, pc));
    // one renumbered channel at a time, dropped once numbered back
    let u = u
        .into_iter()
        .map(|uc| unpermute_vertices(order, &uc))
        .collect();
    let weights = unpermute_entries(graph, order, &pos, &weights);
    Ok(Solution { u, log, weights })
}

/// From this many vertices on, [`solve`] works on the breadth-first renumbering of the
/// graph ([`bfs_order`]) and numbers the results back: the kernels' neighbour gathers
/// then stay in cache however the mesh was numbered. Every per-vertex and per-entry
/// quantity is the same function of the renumbered input; only sums over all vertices
/// (dot products, norms, the weights' mean) run in another order, so results differ from
/// the unpermuted solve at rounding level (which the early-stopped IRLS does not damp:
/// forced on every benchmark mesh, the renumbering changed the labels of 66 of 304
/// meshes in the spectral mode, the scores by at most 0.0004: spectral 0.1971 / 0.1910 ->
/// 0.1972 / 0.1912, default 0.1293 / 0.1227 -> 0.1297 / 0.1229, SDF unchanged). Measured
/// on mesh 317 subdivided to 1.77M vertices (its subdivision order, both cores, same
/// session): the spectral-mode solve stage 30.0 -> 23.0 s, the solve command 44.1 ->
/// 30.6 s.
const REORDER_FROM_VERTICES: usize = 200_000;

/// [`solve`] on validated input, in the graph's own numbering.
fn solve_valid(
    graph: &VertexGraph,
    f: &[Vec<f64>],
    params: &SolveParams,
    beta_factor: Option<&[f64]>,
) -> Result<Solution, Error> {
    let n = graph.n_vertices();
    let w = edge_weights_unchecked(graph, f, params.sigma);
    if params.coupling == Coupling::Joint && !f.is_empty() {
        let (u, log) = joint_solve::run(graph, &w, f, beta_factor, params)?;
        return Ok(Solution {
            u,
            log: vec![log],
            weights: w,
        });
    }
    let pattern = match params.scheme {
        Scheme::Exact if n > 0 && !f.is_empty() => Some(exact::Pattern::new(graph)?),
        _ => None,
    };
    if let Scheme::Irls { outer, cg_max } = params.scheme {
        return solve_irls_batched(graph, w, f, beta_factor, params, outer, cg_max);
    }
    let per_channel: Vec<(Vec<f64>, ChannelLog)> = f
        .par_iter()
        .map(|fc| {
            let m = Model::new_unchecked(graph, &w, fc, beta_factor, params);
            if m.flat {
                return Ok(flat_channel(&m));
            }
            match (params.scheme, &pattern) {
                (Scheme::Pfb, _) => pfb::run(&m, params),
                (Scheme::Irls { outer, cg_max }, _) => irls::run(&m, params, outer, cg_max),
                (Scheme::Exact, Some(pat)) => exact::run(&m, params, pat),
                (Scheme::Exact, None) => Err(Error::numerical("missing Cholesky pattern")),
            }
        })
        .collect::<Result<_, Error>>()?;
    let (u, log) = per_channel.into_iter().unzip();
    Ok(Solution { u, log, weights: w })
}

/// The separate mode's IRLS: flat channels are returned as they are, the others go in
/// groups through [`irls::run_batch`], the CG in `params.precision` (default single:
/// [`crate::block_cg_f32`], a group of one channel [`crate::cg_f32`]). Below [`PAR_FROM_VERTICES`] vertices, groups of [`LANES`]
/// (8) channels, one AVX2 vector per vertex serving all eight spectral channels, the
/// groups in parallel; from there, groups of [`LANES_LARGE`] (4), one after the other,
/// each CG pass on every core.
fn solve_irls_batched(
    graph: &VertexGraph,
    w: Vec<f64>,
    f: &[Vec<f64>],
    beta_factor: Option<&[f64]>,
    params: &SolveParams,
    outer: usize,
    cg_max: usize,
) -> Result<Solution, Error> {
    let ms: Vec<Model<'_>> = f
        .iter()
        .map(|fc| Model::new_unchecked(graph, &w, fc, beta_factor, params))
        .collect();
    let (u, log) = irls_models(graph, &ms, params, outer, cg_max)?
        .into_iter()
        .unzip();
    drop(ms);
    Ok(Solution { u, log, weights: w })
}

/// The separate mode's IRLS on ready models (one per channel, each with its own weights,
/// data and regularisers; `params` gives the iteration's `tol`, `cg_tol` and
/// `precision`): the flat channels as they are, the others in blocks of [`LANES`]
/// ([`LANES_LARGE`] from [`PAR_FROM_VERTICES`] vertices) through [`irls::run_batch`].
/// Returns `(u, log)` per model, in order.
fn irls_models(
    graph: &VertexGraph,
    ms: &[Model<'_>],
    params: &SolveParams,
    outer: usize,
    cg_max: usize,
) -> Result<Vec<(Vec<f64>, ChannelLog)>, Error> {
    let work: Vec<usize> = (0..ms.len()).filter(|&c| !ms[c].flat).collect();
    let par = graph.n_vertices() >= PAR_FROM_VERTICES;
    let group = if par { LANES_LARGE } else { LANES };
    let groups: Vec<Vec<Model<'_>>> = work
        .chunks(group)
        .map(|g| g.iter().map(|&c| ms[c]).collect())
        .collect();
    // one large mesh: the groups one after the other, each CG step on every core, four
    // f32 lanes (the passes stream from memory: two groups of four move the bytes of one
    // group of eight with half its coefficient block; against the f64 CG with f32
    // coefficients it replaced, half the bytes per vector, see docs/results); smaller
    // meshes: the groups on the threads, each sequential, eight f32 lanes (the benchmark:
    // where the blocks stay in cache, the lanes per instruction are the cost)
    let solved: Vec<Vec<(Vec<f64>, ChannelLog)>> = if par {
        groups
            .iter()
            .map(|g| irls::run_batch(g, params, outer, cg_max, true))
            .collect::<Result<_, Error>>()?
    } else {
        groups
            .par_iter()
            .map(|g| irls::run_batch(g, params, outer, cg_max, false))
            .collect::<Result<_, Error>>()?
    };
    let mut solved = solved.into_iter().flatten();
    let mut out = Vec::with_capacity(ms.len());
    for m in ms {
        if m.flat {
            out.push(flat_channel(m));
        } else {
            out.push(
                solved
                    .next()
                    .ok_or_else(|| Error::numerical("batched IRLS returned too few channels"))?,
            );
        }
    }
    Ok(out)
}

/// [`solve`] for several groups of channels on one graph, e.g. the spectral channels and
/// the SDF channel of the spectral+sdf mode: group `g` is `(f_g, params_g)` and its
/// [`Solution`] is the minimiser of its own functionals, with the edge weights of its own
/// channels (`f_g`, `params_g.sigma`), its own `alpha`, `p`, `beta` and `eps`, as
/// [`solve`]`(graph, f_g, params_g, beta_factor)` defines them.
///
/// When every group is in the separate mode's IRLS with the same iteration (`outer`,
/// `cg_max`, `tol`, `cg_tol`, `precision`) and the mesh is below 200k vertices, the
/// channels of all groups share the CG blocks: 6 spectral channels and the SDF channel
/// make one block of eight single-precision lanes, where [`solve`] per group would run
/// a block and a single-channel CG. A channel's lane computes what the channel computes
/// alone in that block (the lanes do not mix), so a group whose channels [`solve`]
/// would put in blocks gets the same bits as from [`solve`], and a single channel the
/// result of [`solve`] to within the early-stopped single-precision CG's rounding
/// sensitivity (the block's lane against [`crate::cg_f32`]'s sliced layout; tested).
/// Measured on the 304 benchmark meshes (spectral+sdf, 6 + 1 channels): see
/// docs/results/README.md, "The default mode toward 20x". Otherwise each group is
/// solved by [`solve`].
///
/// Shapes: every `f_g` has channels of `n = graph.n_vertices()` values; `beta_factor`
/// (shared by the groups) has `n` values. Returns one [`Solution`] per group, in order.
///
/// # Errors
/// As [`solve`], for the first group with a bad parameter or channel.
pub fn solve_groups(
    graph: &VertexGraph,
    groups: &[(&[Vec<f64>], &SolveParams)],
    beta_factor: Option<&[f64]>,
) -> Result<Vec<Solution>, Error> {
    check_graph(graph)?;
    let n = graph.n_vertices();
    for (f, params) in groups {
        params.validate()?;
        check_field(n, f)?;
    }
    if let Some(c) = beta_factor {
        check_beta_factor(n, c)?;
    }
    let Some(&(_, p0)) = groups.first() else {
        return Ok(Vec::new());
    };
    let iteration = |p: &SolveParams| match p.scheme {
        Scheme::Irls { outer, cg_max } if p.coupling == Coupling::Separate => {
            Some((outer, cg_max, p.tol, p.cg_tol, p.precision))
        }
        _ => None,
    };
    let shared = iteration(p0)
        .filter(|it| {
            groups
                .iter()
                .all(|(_, p)| iteration(p).as_ref() == Some(it))
        })
        .filter(|_| n < REORDER_FROM_VERTICES && groups.len() > 1);
    let Some((outer, cg_max, ..)) = shared else {
        return groups
            .iter()
            .map(|(f, p)| solve(graph, f, p, beta_factor))
            .collect();
    };
    let weights: Vec<Vec<f64>> = groups
        .iter()
        .map(|(f, p)| edge_weights_unchecked(graph, f, p.sigma))
        .collect();
    let ms: Vec<Model<'_>> = groups
        .iter()
        .zip(&weights)
        .flat_map(|((f, p), w)| {
            f.iter()
                .map(move |fc| Model::new_unchecked(graph, w, fc, beta_factor, p))
        })
        .collect();
    let mut solved = irls_models(graph, &ms, p0, outer, cg_max)?.into_iter();
    drop(ms);
    Ok(groups
        .iter()
        .zip(weights)
        .map(|((f, _), w)| {
            let (u, log) = solved.by_ref().take(f.len()).unzip();
            Solution { u, log, weights: w }
        })
        .collect())
}

/// A channel constant on every weighted edge: `u = f` is the exact minimiser (iterating
/// would only add rounding error), with a log of no iterations.
fn flat_channel(m: &Model<'_>) -> (Vec<f64>, ChannelLog) {
    let mut g = vec![0.0; m.n()];
    let log = ChannelLog::start(m.eps, crate::energy::energy_of(m, m.f, &mut g));
    (m.f.to_vec(), log)
}

/// `|u - prev|_2 / |prev|_2` (with `|prev|` floored at the smallest positive normal number).
pub(crate) fn rel_change(u: &[f64], prev: &[f64]) -> f64 {
    let mut d = 0.0;
    let mut p = 0.0;
    for (a, b) in u.iter().zip(prev) {
        d += (a - b) * (a - b);
        p += b * b;
    }
    (d / p.max(f64::MIN_POSITIVE)).sqrt()
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};

    /// The large-mesh path (solve on a renumbering, number back) is the same solve: the
    /// same weights and iterations, and `u` equal to rounding, for the separate and the
    /// coupled mode, with per-vertex factors. Rounding is `f32`'s in the separate mode
    /// (below 200k vertices its CG runs in single precision, [`crate::block_cg_f32`]) and
    /// `f64`'s in the coupled one.
    #[test]
    fn renumbered_solve_is_the_same_solve() {
        let mesh = curvature::shapes::icosphere(1.0, 3).unwrap();
        let g = VertexGraph::new(&mesh);
        let n = g.n_vertices();
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
        let f: Vec<Vec<f64>> = (0..5)
            .map(|_| (0..n).map(|_| rng.gen_range(-1.0..1.0)).collect())
            .collect();
        let factor: Vec<f64> = (0..n).map(|_| rng.gen_range(0.5..2.0)).collect();
        let scramble: Vec<u32> = (0..n as u32).map(|i| (i * 101) % n as u32).collect();
        for coupling in [Coupling::Separate, Coupling::Joint] {
            let params = SolveParams {
                coupling,
                ..Default::default()
            };
            let a = solve_valid(&g, &f, &params, Some(&factor)).unwrap();
            for order in [scramble.clone(), bfs_order(&g)] {
                let b = solve_renumbered(&g, &f, &params, Some(&factor), &order).unwrap();
                for (x, y) in a.weights.iter().zip(&b.weights) {
                    assert!((x - y).abs() <= 1e-12 * x.abs().max(1e-300), "{x} vs {y}");
                }
                for (la, lb) in a.log.iter().zip(&b.log) {
                    assert_eq!(la.iterations, lb.iterations);
                }
                for ((ua, ub), fc) in a.u.iter().zip(&b.u).zip(&f) {
                    let d = ua
                        .iter()
                        .zip(ub)
                        .fold(0.0f64, |m, (x, y)| m.max((x - y).abs()));
                    // f32 rounds relative to the CG's vectors, whose scale is the data's
                    // (|r| starts at |f - A u|), not the smoothed u's
                    let scale = match coupling {
                        Coupling::Separate => fc.iter().fold(0.0f64, |m, v| m.max(v.abs())),
                        Coupling::Joint => ua.iter().fold(0.0f64, |m, v| m.max(v.abs())),
                    };
                    let tol = match coupling {
                        Coupling::Separate => 1e-6,
                        Coupling::Joint => 1e-8,
                    };
                    assert!(
                        d <= tol * scale,
                        "{coupling:?}: max difference {d:e} of {scale:e}"
                    );
                }
            }
        }
    }

    /// Six "spectral" channels in [-1, 1] (alpha 10) and one "sdf" channel in [0, 1]
    /// (alpha 1, another sigma) on an icosphere: the two groups of the spectral+sdf mode.
    fn two_groups() -> (
        VertexGraph,
        Vec<Vec<f64>>,
        Vec<Vec<f64>>,
        SolveParams,
        SolveParams,
    ) {
        let mesh = curvature::shapes::icosphere(1.0, 3).unwrap();
        let g = VertexGraph::new(&mesh);
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(11);
        // piecewise smooth: a step across a random plane plus noise, so that the
        // boundary weights and the sparsity term both matter
        let mut channel = |lo: f64, hi: f64| -> Vec<f64> {
            let nrm = [rng.gen_range(-1.0..1.0), rng.gen_range(-1.0..1.0), 0.5];
            mesh.vertices
                .iter()
                .map(|v| {
                    let side = v[0] * nrm[0] + v[1] * nrm[1] + v[2] * nrm[2] > 0.0;
                    let base = if side { hi } else { lo };
                    base + 0.05 * (hi - lo) * rng.gen_range(-1.0..1.0)
                })
                .collect()
        };
        let spectral: Vec<Vec<f64>> = (0..6).map(|_| channel(-1.0, 1.0)).collect();
        let sdf = vec![channel(0.0, 1.0)];
        let ps = SolveParams {
            alpha: 10.0,
            ..Default::default()
        };
        let pd = SolveParams {
            alpha: 1.0,
            sigma: 4.0,
            ..Default::default()
        };
        (g, spectral, sdf, ps, pd)
    }

    fn max_abs_diff(a: &[f64], b: &[f64]) -> f64 {
        a.iter()
            .zip(b)
            .fold(0.0f64, |m, (x, y)| m.max((x - y).abs()))
    }

    /// The shared-block path: the six-channel group gets [`solve`]'s bits (its lanes do
    /// not see the seventh), the one-channel group [`solve`]'s weights and iterations and
    /// its u to the single-precision CG's rounding (the block's lane against
    /// `cg_f32`'s sliced layout), each with its own weights.
    #[test]
    fn groups_in_shared_blocks_are_each_group_alone() {
        let (g, spectral, sdf, ps, pd) = two_groups();
        let both = solve_groups(&g, &[(&spectral, &ps), (&sdf, &pd)], None).unwrap();
        assert_eq!(both.len(), 2);
        let alone_s = solve(&g, &spectral, &ps, None).unwrap();
        let alone_d = solve(&g, &sdf, &pd, None).unwrap();
        assert_eq!(both[0], alone_s, "the six-channel group, bit for bit");
        assert_eq!(both[1].weights, alone_d.weights);
        assert_ne!(
            both[1].weights, both[0].weights,
            "each group its own weights"
        );
        assert_eq!(both[1].log[0].iterations, alone_d.log[0].iterations);
        assert_eq!(both[1].log[0].inner, alone_d.log[0].inner);
        let d = max_abs_diff(&both[1].u[0], &alone_d.u[0]);
        assert!(
            d <= 1e-6,
            "sdf channel: max difference {d:e} (data in [0, 1])"
        );
        // and it is not the trivial u = f: the solve did something
        assert!(max_abs_diff(&both[1].u[0], &sdf[0]) > 1e-3);
        for (a, b) in both[1].log[0].energy.iter().zip(&alone_d.log[0].energy) {
            assert!((a - b).abs() <= 1e-6 * b.abs(), "J {a} vs {b}");
        }
    }

    /// Groups that do not share an iteration (another outer count, the coupled mode)
    /// are each solved by [`solve`], bit for bit; no group is an empty answer; bad
    /// input in any group is [`solve`]'s error.
    #[test]
    fn groups_without_a_shared_iteration_fall_back_to_solve() {
        let (g, spectral, sdf, ps, pd) = two_groups();
        let other_outer = SolveParams {
            scheme: Scheme::Irls {
                outer: 2,
                cg_max: 100,
            },
            ..pd
        };
        let joint = SolveParams {
            coupling: Coupling::Joint,
            ..ps
        };
        for (a, b) in [(&ps, &other_outer), (&joint, &pd)] {
            let both = solve_groups(&g, &[(&spectral, a), (&sdf, b)], None).unwrap();
            assert_eq!(both[0], solve(&g, &spectral, a, None).unwrap());
            assert_eq!(both[1], solve(&g, &sdf, b, None).unwrap());
        }
        assert!(solve_groups(&g, &[], None).unwrap().is_empty());
        let mut nan = sdf.clone();
        nan[0][7] = f64::NAN;
        assert!(matches!(
            solve_groups(&g, &[(&spectral, &ps), (&nan, &pd)], None),
            Err(Error::Input(_))
        ));
        let bad = SolveParams { p: -1.0, ..pd };
        assert!(matches!(
            solve_groups(&g, &[(&spectral, &ps), (&sdf, &bad)], None),
            Err(Error::Param(_))
        ));
    }
}
