//! Scheme 2, iteratively reweighted least squares (plain lagged diffusivity, paper eq.
//! 4.12 with `z = f`) with inexact conjugate-gradient inner solves.

use crate::block_cg::{pcg_block, Coefs};
use crate::block_cg_f32::{pcg_block8, pcg_block_f32, LANES, LANES_LARGE};
use crate::cg::pcg;
use crate::cg_f32::SingleF32;
use crate::diffusivity::{lagged_b_into, lagged_coefficient, Scratch};
use crate::energy::{energy_and_b_of, energy_of};
use crate::gradient::residual_from_b;
use crate::model::Model;
use crate::solve::{rel_change, ChannelLog};
use crate::variation::local_variation_sq_into;
use crate::{CgPrecision, Error, SolveParams};
use rayon::prelude::*;

/// From `u^0 = f`, `outer` times: freeze `a = a(u^{k-1})` and run at most `cg_max`
/// Jacobi-PCG steps on `(I + L_a) u = f` warm-started at `u^{k-1}`; stop early when
/// `|u^k - u^{k-1}| / |u^{k-1}| < tol`.
///
/// Majorise-minimise: for `p <= 2`, `t -> (t + eps^2)^(p/2)` is concave, so the quadratic
/// `1/2 |u - f|^2 + 1/2 u^T L_a u + const` touches `J` at `u^{k-1}` and lies above it;
/// CG from `u^{k-1}` only decreases that quadratic, hence `J(u^k) <= J(u^{k-1})` for every
/// `p in (0, 2]`, however few CG steps are run. With the default few outer iterations this
/// is an early-stopped minimisation.
///
/// # Errors
/// [`Error::Numerical`] if an iterate becomes non-finite.
pub(crate) fn run(
    m: &Model<'_>,
    params: &SolveParams,
    outer: usize,
    cg_max: usize,
) -> Result<(Vec<f64>, ChannelLog), Error> {
    run_with(m, params, outer, |a, u| {
        pcg(m, a, m.f, u, cg_max, params.cg_tol)
    })
}

/// [`run`] with the CG in single precision ([`crate::cg_f32`]): the coefficients, data and
/// iterate rounded to `f32` for each inner solve, the result that of [`run`] to the
/// early-stopped CG's rounding sensitivity (tested). What [`crate::solve()`] runs for a
/// single channel (the SDF channel); from [`crate::block_cg::PAR_FROM_VERTICES`] vertices
/// each CG pass runs on every core.
///
/// # Errors
/// As [`run`].
pub(crate) fn run_single(
    m: &Model<'_>,
    params: &SolveParams,
    outer: usize,
    cg_max: usize,
) -> Result<(Vec<f64>, ChannelLog), Error> {
    let mut cg = SingleF32::new(m.graph, m.f);
    run_with(m, params, outer, |a, u| {
        cg.load(a);
        cg.solve(u, cg_max, params.cg_tol)
    })
}

/// The outer loop of [`run`], each inner solve `cg(a, u)` (coefficients, warm start and
/// result; returns the steps and relative residual).
fn run_with(
    m: &Model<'_>,
    params: &SolveParams,
    outer: usize,
    mut cg: impl FnMut(&[f64], &mut [f64]) -> (usize, f64),
) -> Result<(Vec<f64>, ChannelLog), Error> {
    let mut s = Scratch::new(m);
    let mut u = m.f.to_vec();
    let mut prev = u.clone();
    let mut log = ChannelLog::start(m.eps, energy_and_b_of(m, &u, &mut s.g, &mut s.b));
    for k in 0..outer {
        // s.b holds b at u: from the energy of u^0 = f, then from `record`'s
        s.coefficients_from_b(m);
        prev.copy_from_slice(&u);
        let (steps, cg_rel) = cg(&s.a, &mut u);
        let rc = record(
            m,
            &u,
            &prev,
            &mut s.g,
            Some(&mut s.b),
            &mut log,
            k,
            steps,
            cg_rel,
        )?;
        if rc < params.tol {
            break;
        }
    }
    log.residual = residual_from_b(m, &u, &s.b, &mut s.a);
    Ok((u, log))
}

/// Logs outer iteration `k` (0-based) of one channel: `J(u)`, the relative change from
/// `prev`, the CG steps and residual; returns the relative change. `g` is scratch of
/// length n; with `b` (length n) the lagged `b` at `u` is left there.
///
/// # Errors
/// [`Error::Numerical`] if `J(u)` or the change is not finite.
#[allow(clippy::too_many_arguments)]
fn record(
    m: &Model<'_>,
    u: &[f64],
    prev: &[f64],
    g: &mut [f64],
    b: Option<&mut [f64]>,
    log: &mut ChannelLog,
    k: usize,
    steps: usize,
    cg_rel: f64,
) -> Result<f64, Error> {
    let rc = rel_change(u, prev);
    let j = match b {
        Some(b) => energy_and_b_of(m, u, g, b),
        None => energy_of(m, u, g),
    };
    if !(j.is_finite() && rc.is_finite()) {
        return Err(Error::numerical(format!(
            "IRLS iterate became non-finite at iteration {}",
            k + 1
        )));
    }
    log.push(j, rc, steps);
    log.inner_residual.push(cg_rel);
    Ok(rc)
}

/// [`run`] for several channels at once (the separate mode: each channel its own model,
/// coefficients and stop), with the inner CG solves of every outer iteration advanced
/// together on per-channel coefficients, in the arithmetic of `params.precision`. With
/// [`CgPrecision::Double`] the CG is
/// [`pcg_block`] and, channel by channel, the result, the log and every bit are those of
/// [`run`] (tested): only the memory layout differs (the channels' vectors interleaved
/// vertex-major, their coefficients edge-major), which lets one pass over the graph serve
/// every channel in SIMD lanes. With [`CgPrecision::Single`] (what [`crate::solve()`] uses;
/// at most [`LANES`] channels, [`LANES_LARGE`] with `par`) it is [`pcg_block_f32`]: the
/// coefficients, data and iterates rounded to `f32` as they are packed, eight (four)
/// lanes whatever the channel count, the result that of `Double` to the early-stopped
/// CG's rounding sensitivity (tested). On the benchmark's 304 meshes: spectral 1-RI / HD
/// 0.1973 / 0.1909 -> 0.1968 / 0.1907, and a quarter less CPU for the whole mode.
///
/// `par` (one large mesh, from [`crate::block_cg::PAR_FROM_VERTICES`]): the coefficients,
/// the CG steps and the per-channel bookkeeping run on every core (the CG's sums over
/// fixed row chunks), and the coefficient block is stored in single precision also with
/// `Double` (1.77M vertices, 4 channels: 340 -> 170 MB). The CG then solves the system
/// with rounded coefficients (relative change <= 6e-8 per entry, still symmetric and
/// diagonally dominant); the result is that of `par = false` to within the CG's rounding
/// sensitivity (tested), not bit for bit. A single channel runs [`run`] with `Double`
/// and [`run_single`] with `Single` (both chunk-parallel from the same size).
///
/// # Errors
/// As [`run`], for the first channel whose iterate becomes non-finite.
///
/// # Panics
/// With `Single`, if there are more channels than lanes.
pub(crate) fn run_batch(
    ms: &[Model<'_>],
    params: &SolveParams,
    outer: usize,
    cg_max: usize,
    par: bool,
) -> Result<Vec<(Vec<f64>, ChannelLog)>, Error> {
    let precision = params.precision;
    let Some(m0) = ms.first() else {
        return Ok(Vec::new());
    };
    if ms.len() == 1 {
        return Ok(vec![match precision {
            CgPrecision::Double => run(m0, params, outer, cg_max)?,
            CgPrecision::Single => run_single(m0, params, outer, cg_max)?,
        }]);
    }
    let lanes = if par { LANES_LARGE } else { LANES };
    assert!(
        precision == CgPrecision::Double || ms.len() <= lanes,
        "{} channels in one block of {lanes} f32 lanes",
        ms.len()
    );
    let graph = m0.graph;
    let n = graph.n_vertices();
    let ne = graph.neighbors.len();
    // one scratch for the group: each channel's coefficients go straight into the block
    let mut s = Scratch::new(m0);
    let mut u: Vec<Vec<f64>> = ms.iter().map(|m| m.f.to_vec()).collect();
    let mut prev = vec![0.0; n];
    // per channel the lagged b at its current iterate, as the energy leaves it (the
    // sequential path's coefficients come from it)
    let mut bv: Vec<Vec<f64>> = vec![vec![0.0; n]; if par { 0 } else { ms.len() }];
    let mut logs: Vec<ChannelLog> = ms
        .iter()
        .zip(&u)
        .enumerate()
        .map(|(c, (m, uc))| {
            let j = if par {
                energy_of(m, uc, &mut s.g)
            } else {
                energy_and_b_of(m, uc, &mut s.g, &mut bv[c])
            };
            ChannelLog::start(m.eps, j)
        })
        .collect();
    let mut active: Vec<usize> = (0..ms.len()).collect();
    let (mut a, mut xb, mut fb) = (Vec::new(), Vec::new(), Vec::new());
    let mut a32: Vec<f32> = Vec::new();
    let (mut a8, mut x8, mut f8): (Vec<f32>, Vec<f32>, Vec<f32>) =
        (Vec::new(), Vec::new(), Vec::new());
    for k in 0..outer {
        if active.is_empty() {
            break;
        }
        // the block has `d` lanes, the active channels and zero padding (a lane with zero
        // data and coefficients stays zero and is stopped at once); in double precision
        // not on one large mesh's path, whose passes are memory-bound: there a padded
        // lane is a quarter more stream (1.77M vertices, solve stage 20.7 / 22.4 -> 23.1
        // / 24.3 s padded); in single precision the block is always four or eight wide
        let single = precision == CgPrecision::Single;
        let d = match (single, par) {
            (true, _) => lanes,
            (false, true) => active.len(),
            (false, false) => lanes_for(active.len()),
        };
        // every lane of an active channel is written below; only padding needs zeros
        if d > active.len() {
            a.clear();
            xb.clear();
            fb.clear();
            a8.clear();
            x8.clear();
            f8.clear();
        }
        if single {
            a8.resize(ne * d, 0.0);
            x8.resize(n * d, 0.0);
            f8.resize(n * d, 0.0);
        } else {
            if par {
                a32.resize(ne * d, 0.0);
            } else {
                a.resize(ne * d, 0.0);
            }
            xb.resize(n * d, 0.0);
            fb.resize(n * d, 0.0);
        }
        match (single, par) {
            (true, true) => {
                block_coefficients_par(ms, &active, d, &u, &mut a8, &mut x8, &mut f8);
            }
            (false, true) => {
                block_coefficients_par(ms, &active, d, &u, &mut a32, &mut xb, &mut fb);
            }
            (true, false) => {
                pack_block(ms, &active, &bv, &u, d, &mut a8, &mut x8, &mut f8);
            }
            (false, false) => {
                pack_block(ms, &active, &bv, &u, d, &mut a, &mut xb, &mut fb);
            }
        }
        let st = if single && par {
            // one large mesh: four f32 lanes, each pass on every core
            pcg_block_f32::<LANES_LARGE>(graph, &a8, &f8, &mut x8, cg_max, params.cg_tol, true)
        } else if single {
            // the benchmark's path: eight f32 lanes (see crate::block_cg_f32)
            pcg_block8(graph, &a8, &f8, &mut x8, cg_max, params.cg_tol)
        } else {
            pcg_block(
                graph,
                if par {
                    Coefs::PerChannelF32(&a32)
                } else {
                    Coefs::PerChannel(&a)
                },
                &fb,
                &mut xb,
                d,
                cg_max,
                params.cg_tol,
                par,
            )
        };
        let mut still = Vec::with_capacity(active.len());
        if par {
            // each active channel on its own thread: unpack, relative change, energy
            let mut work: Vec<(usize, usize, &mut Vec<f64>, &mut ChannelLog)> = u
                .iter_mut()
                .zip(logs.iter_mut())
                .enumerate()
                .filter_map(|(c, (uc, lc))| {
                    active
                        .iter()
                        .position(|&x| x == c)
                        .map(|slot| (c, slot, uc, lc))
                })
                .collect();
            let rcs: Vec<Result<(usize, f64), Error>> = work
                .par_iter_mut()
                .map(|(c, slot, uc, lc)| {
                    let prev = std::mem::take(&mut **uc);
                    let next: Vec<f64> = if single {
                        (0..n).map(|l| f64::from(x8[l * d + *slot])).collect()
                    } else {
                        (0..n).map(|l| xb[l * d + *slot]).collect()
                    };
                    **uc = next;
                    let mut g = vec![0.0; n];
                    let (steps, cg_rel) = (st.steps[*slot], st.rel_residual[*slot]);
                    record(&ms[*c], uc, &prev, &mut g, None, lc, k, steps, cg_rel)
                        .map(|rc| (*c, rc))
                })
                .collect();
            for r in rcs {
                let (c, rc) = r?;
                if rc >= params.tol {
                    still.push(c);
                }
            }
        } else {
            for (slot, &c) in active.iter().enumerate() {
                prev.copy_from_slice(&u[c]);
                if single {
                    for l in 0..n {
                        u[c][l] = f64::from(x8[l * d + slot]);
                    }
                } else {
                    for l in 0..n {
                        u[c][l] = xb[l * d + slot];
                    }
                }
                let (steps, cg_rel) = (st.steps[slot], st.rel_residual[slot]);
                let rc = record(
                    &ms[c],
                    &u[c],
                    &prev,
                    &mut s.g,
                    Some(&mut bv[c]),
                    &mut logs[c],
                    k,
                    steps,
                    cg_rel,
                )?;
                if rc >= params.tol {
                    still.push(c);
                }
            }
        }
        active = still;
    }
    drop((a, a32, xb, fb, a8, x8, f8));
    Ok(ms
        .iter()
        .zip(u)
        .zip(logs)
        .enumerate()
        .map(|(c, ((m, uc), mut log))| {
            log.residual = if par {
                crate::gradient::residual_of(m, &uc, &mut s)
            } else {
                residual_from_b(m, &uc, &bv[c], &mut s.a)
            };
            (uc, log)
        })
        .collect())
}

/// The block width [`pcg_block`] gets for `c` channels: `c` rounded up to a multiple of
/// four from 3 to 16 channels (the CG's channel loops then run in whole 4-wide vectors;
/// with 7 channels, say, after one has stopped, they ran as scalar code), `c` otherwise.
fn lanes_for(c: usize) -> usize {
    if (3..=16).contains(&c) {
        c.div_ceil(4) * 4
    } else {
        c
    }
}

/// A lane of the sequential path's blocks: `f64` as computed, or rounded to `f32`.
trait Lane: Copy {
    fn of(v: f64) -> Self;
}

impl Lane for f64 {
    #[inline(always)]
    fn of(v: f64) -> f64 {
        v
    }
}

impl Lane for f32 {
    #[inline(always)]
    fn of(v: f64) -> f32 {
        v as f32
    }
}

/// The sequential path's packing: the lagged coefficients of the `active` channels from
/// their `b` in `bv` (indexed by channel) into the edge-major block `a` (`a[e * d +
/// slot]`), their iterates and data into the vertex-major `x` and `f` (`x[l * d + slot]`),
/// in one pass over the entries for every channel; padding lanes are left as they
/// are. Each value is [`lagged_coefficient`]'s, so the `f64` block has the bits of
/// [`crate::diffusivity::lagged_coefficients_into`] and the `f32` block their rounding.
#[allow(clippy::too_many_arguments)]
fn pack_block<T: Lane>(
    ms: &[Model<'_>],
    active: &[usize],
    bv: &[Vec<f64>],
    u: &[Vec<f64>],
    d: usize,
    a: &mut [T],
    x: &mut [T],
    f: &mut [T],
) {
    let graph = ms[active[0]].graph;
    let n = graph.n_vertices();
    let off = &graph.offsets;
    let nb = &graph.neighbors;
    for l in 0..n {
        for e in off[l]..off[l + 1] {
            let j = nb[e] as usize;
            let ae = &mut a[e * d..e * d + active.len()];
            for (&c, v) in active.iter().zip(ae.iter_mut()) {
                *v = T::of(lagged_coefficient(&ms[c], &bv[c], e, l, j));
            }
        }
        for (slot, &c) in active.iter().enumerate() {
            x[l * d + slot] = T::of(u[c][l]);
            f[l * d + slot] = T::of(ms[c].f[l]);
        }
    }
}

/// The lagged coefficients of the `active` channels into the edge-major block `a`
/// (`a[e * d + slot]`, `d >= active.len()` lanes, the padding left as it is), and their
/// iterates and data into the vertex-major blocks `xb` and `fb`, on every core: each
/// channel's `g` and `b` on its own thread, then the rows in chunks. Each value is [`lagged_coefficient`]'s, as in [`Scratch::coefficients_at`] and
/// [`pack_block`], so the same bits.
fn block_coefficients_par<T: Lane + Send>(
    ms: &[Model<'_>],
    active: &[usize],
    d: usize,
    u: &[Vec<f64>],
    a: &mut [f32],
    xb: &mut [T],
    fb: &mut [T],
) {
    let graph = ms[active[0]].graph;
    let n = graph.n_vertices();
    let bs: Vec<Vec<f64>> = active
        .par_iter()
        .map(|&c| {
            let m = &ms[c];
            let mut g = vec![0.0; n];
            local_variation_sq_into(m.graph, m.w, &u[c], &mut g);
            let mut b = vec![0.0; n];
            lagged_b_into(m, &g, &mut b);
            b
        })
        .collect();
    let off = &graph.offsets;
    let nb = &graph.neighbors;
    let rows = crate::block_cg::PAR_ROWS;
    // rows r0..r1 own the entries off[r0]..off[r1]: split `a` at those offsets
    let mut a_chunks: Vec<(usize, &mut [f32])> = Vec::new();
    let mut rest = a;
    let mut r0 = 0;
    while r0 < n {
        let r1 = (r0 + rows).min(n);
        let (head, tail) = rest.split_at_mut((off[r1] - off[r0]) * d);
        a_chunks.push((r0, head));
        rest = tail;
        r0 = r1;
    }
    a_chunks
        .into_par_iter()
        .zip(xb.par_chunks_mut(rows * d).zip(fb.par_chunks_mut(rows * d)))
        .for_each(|((r0, ac), (xc, fc))| {
            let base = off[r0];
            let r1 = (r0 + rows).min(n);
            for l in r0..r1 {
                for e in off[l]..off[l + 1] {
                    let j = nb[e] as usize;
                    for (slot, &c) in active.iter().enumerate() {
                        let v = lagged_coefficient(&ms[c], &bs[slot], e, l, j);
                        ac[(e - base) * d + slot] = v as f32;
                    }
                }
                for (slot, &c) in active.iter().enumerate() {
                    xc[(l - r0) * d + slot] = T::of(u[c][l]);
                    fc[(l - r0) * d + slot] = T::of(ms[c].f[l]);
                }
            }
        });
}

#[cfg(test)]
mod tests {
    use super::*;

    /// `params` with the CG in `precision`.
    fn with(params: &SolveParams, precision: CgPrecision) -> SolveParams {
        SolveParams {
            precision,
            ..*params
        }
    }
    use rand::{Rng, SeedableRng};

    /// The batched IRLS is, channel by channel, the single-channel one: same iterates to
    /// the bit, same logs, including channels that stop at different outer iterations.
    #[test]
    fn batch_matches_single_channel_runs_bit_for_bit() {
        let mesh = curvature::shapes::icosphere(1.0, 3).unwrap();
        let g = mesh_io::VertexGraph::new(&mesh);
        let n = mesh.n_vertices();
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(5);
        let pos: Vec<[f64; 3]> = mesh.vertices.clone();
        for d in [2usize, 3, 4, 6, 8, 13, 17] {
            let f: Vec<Vec<f64>> = (0..d)
                .map(|c| {
                    (0..n)
                        .map(|l| {
                            let v = pos[l][c % 3];
                            // piecewise data plus noise; channel 1 on a large offset, so its
                            // relative change is below tol at once and it leaves the batch
                            let s = if v > 0.1 * c as f64 - 0.3 { 1.0 } else { -1.0 };
                            let offset = if c == 1 { 1e4 } else { 0.0 };
                            offset + s + 0.2 * rng.gen_range(-1.0..1.0)
                        })
                        .collect()
                })
                .collect();
            let params = SolveParams {
                tol: 1e-3,
                ..SolveParams::default()
            };
            let w = crate::weights::edge_weights_unchecked(&g, &f, params.sigma);
            let ms: Vec<Model<'_>> = f
                .iter()
                .map(|fc| Model::new_unchecked(&g, &w, fc, None, &params))
                .collect();
            for (outer, cg_max) in [(1, 5), (3, 100), (6, 40)] {
                let batch = run_batch(
                    &ms,
                    &with(&params, CgPrecision::Double),
                    outer,
                    cg_max,
                    false,
                )
                .unwrap();
                if outer == 6 {
                    // the case this test is for: channels leave the batch at different times
                    let its: Vec<usize> = batch.iter().map(|(_, l)| l.iterations).collect();
                    assert!(its.iter().min() < its.iter().max(), "d {d}: {its:?}");
                }
                for (c, m) in ms.iter().enumerate() {
                    let (u1, log1) = run(m, &params, outer, cg_max).unwrap();
                    let (ub, logb) = &batch[c];
                    assert!(
                        u1.iter().zip(ub).all(|(p, q)| p.to_bits() == q.to_bits()),
                        "d {d}, channel {c}, outer {outer}, cg {cg_max}: iterates differ"
                    );
                    assert_eq!(&log1, logb, "d {d}, channel {c}: logs differ");
                }
            }
        }
    }

    /// `d` channels, channel `c` +-1 on either side of the plane `x_{c mod 3} = slope c +
    /// offset` plus uniform noise of amplitude 0.2 (drawn vertex by vertex, channel after
    /// channel).
    fn two_sided_channels(
        mesh: &mesh_io::Mesh,
        d: usize,
        (slope, offset): (f64, f64),
        rng: &mut rand_chacha::ChaCha8Rng,
    ) -> Vec<Vec<f64>> {
        let pos = &mesh.vertices;
        (0..d)
            .map(|c| {
                pos.iter()
                    .map(|p| {
                        let s = if p[c % 3] > slope * c as f64 + offset {
                            1.0
                        } else {
                            -1.0
                        };
                        s + 0.2 * rng.gen_range(-1.0..1.0)
                    })
                    .collect()
            })
            .collect()
    }

    /// On one large mesh's path (`par`: chunked CG on every core, single-precision
    /// coefficients) the batched IRLS gives the sequential batch's result to within the
    /// rounding sensitivity of the early-stopped CG, with the same iteration counts.
    #[test]
    fn parallel_batch_matches_the_sequential_batch() {
        let mesh = curvature::shapes::icosphere(1.0, 6).unwrap();
        let g = mesh_io::VertexGraph::new(&mesh);
        let n = mesh.n_vertices();
        assert!(n > 2 * crate::block_cg::PAR_ROWS);
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(9);
        let f = two_sided_channels(&mesh, 4, (0.2, -0.3), &mut rng);
        let params = SolveParams::default();
        let w = crate::weights::edge_weights_unchecked(&g, &f, params.sigma);
        let ms: Vec<Model<'_>> = f
            .iter()
            .map(|fc| Model::new_unchecked(&g, &w, fc, None, &params))
            .collect();
        let seq = run_batch(&ms, &with(&params, CgPrecision::Double), 3, 100, false).unwrap();
        let par = run_batch(&ms, &with(&params, CgPrecision::Double), 3, 100, true).unwrap();
        for (c, ((us, ls), (up, lp))) in seq.iter().zip(&par).enumerate() {
            assert_eq!(ls.iterations, lp.iterations, "channel {c}");
            assert_eq!(ls.inner, lp.inner, "channel {c}");
            let range = us.iter().fold(0.0f64, |m, v| m.max(v.abs()));
            let diff = us
                .iter()
                .zip(up)
                .fold(0.0f64, |m, (p, q)| m.max((p - q).abs()));
            assert!(diff > 0.0, "channel {c}: the parallel path did not run");
            // measured 1.2e-4 of the range (the early-stopped CG amplifies rounding; a wrong
            // coefficient or slot would be O(1))
            assert!(diff <= 1e-3 * range, "channel {c}: {diff:e} of {range:e}");
            for (es, ep) in ls.energy.iter().zip(&lp.energy) {
                assert!(
                    (es - ep).abs() <= 1e-6 * es.abs(),
                    "channel {c}: J {es} vs {ep}"
                );
            }
        }
    }

    /// The single-precision paths (`CgPrecision::Single`: the benchmark's eight f32 lanes,
    /// one large mesh's four, a single channel's [`run_single`]) give the double-precision batch's result to within the early-stopped CG's rounding sensitivity
    /// (measured: `u` to 6.1e-4 of its range, `J` to 1.2e-5, most channels 3e-7; a wrong
    /// lane, slot or coefficient would be O(1)), with the same iteration counts, `J`
    /// decreasing at every outer iteration (the majorise-minimise property survives the
    /// rounding); the lanes beyond the group's channels are padding and do not leak into
    /// them (5 and 3 channels).
    #[test]
    fn single_precision_batch_tracks_the_double_batch() {
        let mesh = curvature::shapes::icosphere(1.0, 4).unwrap();
        let g = mesh_io::VertexGraph::new(&mesh);
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(21);
        // (channels, par): eight lanes with padding and full; one large mesh's four lanes
        // (its packing, kernels and unpacking; the row chunks are tested in
        // block_cg_f32) with padding and full
        // and one channel: `run_single`'s SELL-8 CG against `run`'s f64 one
        for (d, par) in [
            (5usize, false),
            (8, false),
            (3, true),
            (4, true),
            (1, false),
        ] {
            let f = two_sided_channels(&mesh, d, (0.15, -0.4), &mut rng);
            let params = SolveParams::default();
            let w = crate::weights::edge_weights_unchecked(&g, &f, params.sigma);
            let ms: Vec<Model<'_>> = f
                .iter()
                .map(|fc| Model::new_unchecked(&g, &w, fc, None, &params))
                .collect();
            let dbl = run_batch(&ms, &with(&params, CgPrecision::Double), 3, 100, false).unwrap();
            let sgl = run_batch(&ms, &with(&params, CgPrecision::Single), 3, 100, par).unwrap();
            for (c, ((ud, ld), (us, ls))) in dbl.iter().zip(&sgl).enumerate() {
                assert_eq!(ld.iterations, ls.iterations, "d {d}, channel {c}");
                let range = ud.iter().fold(0.0f64, |m, v| m.max(v.abs()));
                let diff = ud
                    .iter()
                    .zip(us)
                    .fold(0.0f64, |m, (p, q)| m.max((p - q).abs()));
                assert!(diff > 0.0, "d {d}, channel {c}: the f32 path did not run");
                assert!(
                    diff <= 3e-3 * range,
                    "d {d}, channel {c}: {diff:e} of {range:e}"
                );
                for (ed, es) in ld.energy.iter().zip(&ls.energy) {
                    assert!(
                        (ed - es).abs() <= 5e-5 * ed.abs(),
                        "d {d}, channel {c}: J {ed} vs {es}"
                    );
                }
                assert!(
                    ls.energy.windows(2).all(|j| j[1] < j[0]),
                    "d {d}, channel {c}: J {:?}",
                    ls.energy
                );
            }
        }
    }
}
