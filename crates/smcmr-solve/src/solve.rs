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
    let mut u = Vec::with_capacity(ms.len());
    let mut log = Vec::with_capacity(ms.len());
    for m in &ms {
        if m.flat {
            let (uc, lc) = flat_channel(m);
            u.push(uc);
            log.push(lc);
        } else {
            let (uc, lc) = solved
                .next()
                .ok_or_else(|| Error::numerical("batched IRLS returned too few channels"))?;
            u.push(uc);
            log.push(lc);
        }
    }
    Ok(Solution { u, log, weights: w })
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
}
