//! Multi-right-hand-side Jacobi-preconditioned conjugate gradients: `d` systems
//! `(I + L_{a_c}) x_c = rhs_c` on one graph, advanced together so that every step streams
//! the graph (neighbour indices) and the coefficients once for all channels.
//!
//! The coefficients are either one matrix for every channel ([`Coefs::Shared`], the
//! coupled mode) or one matrix per channel ([`Coefs::PerChannel`], the separate mode's
//! lagged systems, stored edge-major: `a[e * d + c]`). Each channel keeps its own CG
//! scalars (step, `beta`, residual, stop), so the iterates are channel by channel those of
//! the single-right-hand-side [`crate::cg`] loop (bit for bit: every sum runs over
//! vertices in the same order, and no operation is fused; tested). This is "several CGs
//! sharing the matrix pass", not O'Leary's block CG with a shared Krylov space: the latter
//! couples the channels' search directions and needs d x d solves and deflation when
//! right-hand sides become dependent, for a step-count gain that the early-stopped IRLS
//! (a fixed cap of CG steps) would not use. The win is memory traffic and vector width:
//! the vertex-major block reads `x_j` for all channels from one cache line and the index
//! `j` once where `d` separate solves read the indices and `x_j` `d` times, and the
//! channel loop runs in SIMD lanes (AVX2 when the CPU has it, chosen at run time; the
//! lanes do the same scalar operations, so the bits do not depend on the CPU).

use crate::graph_check::InRange;
use mesh_io::VertexGraph;

/// Per channel: CG steps taken and the final relative residual `|rhs_c - A x_c| / |rhs_c|`
/// (0 for `rhs_c = 0`).
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct BlockCgStats {
    pub steps: Vec<usize>,
    pub rel_residual: Vec<f64>,
    /// `|rhs_c - A x_c|_2` and `|rhs_c|_2`, to combine into block norms.
    pub residual: Vec<f64>,
    pub rhs_norm: Vec<f64>,
}

/// The coefficients `a` of the `d` systems, aligned with `graph.neighbors`.
#[derive(Clone, Copy, Debug)]
pub(crate) enum Coefs<'a> {
    /// One matrix for every channel: `a[e]`, length #entries.
    Shared(&'a [f64]),
    /// One matrix per channel, edge-major: `a[e * d + c]`, length #entries x d.
    PerChannel(&'a [f64]),
}

/// Solves `(I + L_{a_c}) x_c = rhs_c` for the `d` channels of the vertex-major blocks
/// `rhs` and `x` (`x[l * d + c]`), warm-started from `x`, with the Jacobi preconditioner
/// `1 / (1 + sum_j a_c,lj)`. Channel `c` stops when `|rhs_c - A x_c| <= rtol |rhs_c|`,
/// after `max_iter` steps, or on a breakdown (`p^T A p <= 0`); the others go on. Every
/// step decreases each channel's quadratic `1/2 x_c^T A x_c - rhs_c^T x_c`. Cost per step
/// one pass over the entries (with `d` values per neighbour) plus O(n d).
pub(crate) fn pcg_block(
    graph: &VertexGraph,
    a: Coefs<'_>,
    rhs: &[f64],
    x: &mut [f64],
    d: usize,
    max_iter: usize,
    rtol: f64,
) -> BlockCgStats {
    #[cfg(target_arch = "x86_64")]
    {
        if std::arch::is_x86_feature_detected!("avx2") {
            // SAFETY: the CPU has AVX2 (checked just above).
            return unsafe { pcg_block_avx2(graph, a, rhs, x, d, max_iter, rtol) };
        }
    }
    pcg_block_dispatch(graph, a, rhs, x, d, max_iter, rtol)
}

/// [`pcg_block_dispatch`] compiled with AVX2 enabled (the inlined channel loops then use
/// 4-wide vectors; AVX2 without FMA, so every operation rounds as the scalar one).
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn pcg_block_avx2(
    graph: &VertexGraph,
    a: Coefs<'_>,
    rhs: &[f64],
    x: &mut [f64],
    d: usize,
    max_iter: usize,
    rtol: f64,
) -> BlockCgStats {
    pcg_block_dispatch(graph, a, rhs, x, d, max_iter, rtol)
}

#[inline(always)]
fn pcg_block_dispatch(
    graph: &VertexGraph,
    a: Coefs<'_>,
    rhs: &[f64],
    x: &mut [f64],
    d: usize,
    max_iter: usize,
    rtol: f64,
) -> BlockCgStats {
    // the channel loops are short: with the count known at compile time they unroll and
    // vectorise (the per-channel arithmetic, hence every bit, is the same either way)
    macro_rules! fixed {
        ($($k:literal)*) => {
            match (d, a) {
                $(($k, Coefs::Shared(a)) => pcg_block_n::<$k, true>(graph, a, rhs, x, d, max_iter, rtol),
                  ($k, Coefs::PerChannel(a)) => pcg_block_n::<$k, false>(graph, a, rhs, x, d, max_iter, rtol),)*
                (_, Coefs::Shared(a)) => pcg_block_n::<0, true>(graph, a, rhs, x, d, max_iter, rtol),
                (_, Coefs::PerChannel(a)) => pcg_block_n::<0, false>(graph, a, rhs, x, d, max_iter, rtol),
            }
        };
    }
    fixed!(1 2 3 4 5 6 7 8 9 10 11 12 13 14 15 16)
}

/// [`pcg_block`] with `D` channels fixed at compile time (`D = 0`: any `d`) and the
/// coefficients shared (`SHARED`, `a[e]`) or per channel (`a[e * d + c]`).
#[inline(always)]
fn pcg_block_n<const D: usize, const SHARED: bool>(
    graph: &VertexGraph,
    a: &[f64],
    rhs: &[f64],
    x: &mut [f64],
    d: usize,
    max_iter: usize,
    rtol: f64,
) -> BlockCgStats {
    let d = if D > 0 { D } else { d };
    let n = graph.n_vertices();
    if d == 0 {
        let none = Vec::new();
        return BlockCgStats {
            steps: Vec::new(),
            rel_residual: none.clone(),
            residual: none.clone(),
            rhs_norm: none,
        };
    }
    let off = &graph.offsets;
    // inv_diag[l * d + c] = 1 / (1 + sum_j a_c,lj), summed over j in entry order
    let mut inv_diag = vec![0.0; n * d];
    let mut sums = vec![0.0; if SHARED { 0 } else { d }];
    for (l, il) in inv_diag.chunks_exact_mut(d).enumerate() {
        if SHARED {
            let v = 1.0 / (1.0 + a[off[l]..off[l + 1]].iter().sum::<f64>());
            il.fill(v);
        } else {
            // per channel, the same left-to-right sum as the single-channel loop
            let s = &mut sums[..];
            s.fill(0.0);
            for e in off[l]..off[l + 1] {
                for (sc, &ac) in s.iter_mut().zip(&a[e * d..(e + 1) * d]) {
                    *sc += ac;
                }
            }
            for (v, &sc) in il.iter_mut().zip(s.iter()) {
                *v = 1.0 / (1.0 + sc);
            }
        }
    }
    let mut r = vec![0.0; n * d];
    let mut scratch = vec![0.0; d];
    let checked = InRange::new(graph);
    apply_block_dot::<D, SHARED>(&checked, a, x, d, &mut r, &mut scratch);
    for (rl, &bl) in r.iter_mut().zip(rhs) {
        *rl = bl - *rl;
    }
    let mut rhs_norm = vec![0.0; d];
    let mut rz = vec![0.0; d];
    let mut rr = vec![0.0; d];
    let mut z = vec![0.0; n * d];
    for l in 0..n {
        for c in 0..d {
            let i = l * d + c;
            rhs_norm[c] += rhs[i] * rhs[i];
            z[i] = r[i] * inv_diag[i];
            rz[c] += r[i] * z[i];
            rr[c] += r[i] * r[i];
        }
    }
    for v in rhs_norm.iter_mut().chain(rr.iter_mut()) {
        *v = v.sqrt();
    }
    let mut rn = rr.clone();
    let target: Vec<f64> = rhs_norm.iter().map(|b| rtol * b).collect();
    let mut p = z.clone();
    let mut q = vec![0.0; n * d];
    let mut steps = vec![0usize; d];
    let mut active = vec![true; d];
    let mut step = vec![0.0; d];
    let mut pq = vec![0.0; d];
    let mut rz_new = vec![0.0; d];
    let mut beta = vec![0.0; d];
    for _ in 0..max_iter {
        for c in 0..d {
            if active[c] && (rn[c] <= target[c] || rn[c] == 0.0) {
                active[c] = false;
            }
        }
        if !active.iter().any(|&x| x) {
            break;
        }
        apply_block_dot::<D, SHARED>(&checked, a, &p, d, &mut q, &mut pq);
        for c in 0..d {
            if active[c] && (pq[c].is_nan() || pq[c] <= 0.0) {
                active[c] = false;
            }
            step[c] = if active[c] { rz[c] / pq[c] } else { 0.0 };
        }
        rz_new.fill(0.0);
        rr.fill(0.0);
        if D > 0 && active.iter().all(|&x| x) {
            update::<D>(
                &mut x[..],
                &mut r,
                &mut z,
                &p,
                &q,
                &inv_diag,
                &step,
                &mut rz_new,
                &mut rr,
            );
        } else {
            for ((((xl, rl), zl), (pl, ql)), dl) in x
                .chunks_exact_mut(d)
                .zip(r.chunks_exact_mut(d))
                .zip(z.chunks_exact_mut(d))
                .zip(p.chunks_exact(d).zip(q.chunks_exact(d)))
                .zip(inv_diag.chunks_exact(d))
            {
                for c in 0..d {
                    if !active[c] {
                        continue;
                    }
                    xl[c] += step[c] * pl[c];
                    let ri = rl[c] - step[c] * ql[c];
                    rl[c] = ri;
                    let zi = ri * dl[c];
                    zl[c] = zi;
                    rz_new[c] += ri * zi;
                    rr[c] += ri * ri;
                }
            }
        }
        for c in 0..d {
            beta[c] = if active[c] { rz_new[c] / rz[c] } else { 0.0 };
        }
        // inactive channels' p is never used again (their x, r, z are left alone), so the
        // update runs over every channel without a branch
        for (pl, zl) in p.chunks_exact_mut(d).zip(z.chunks_exact(d)) {
            for c in 0..d {
                pl[c] = zl[c] + beta[c] * pl[c];
            }
        }
        for c in 0..d {
            if active[c] {
                rz[c] = rz_new[c];
                rn[c] = rr[c].sqrt();
                steps[c] += 1;
            }
        }
    }
    let rel_residual = rn
        .iter()
        .zip(&rhs_norm)
        .map(|(r, b)| if *b > 0.0 { r / b } else { 0.0 })
        .collect();
    BlockCgStats {
        steps,
        rel_residual,
        residual: rn,
        rhs_norm,
    }
}

/// The fused x, r, z update with `r.z` and `|r|^2` per channel, every channel active, `D`
/// fixed (the sums in registers, `[f64; D]`, not behind the slices: stores to memory in
/// the loop would serialise every lane on store-to-load forwarding). The same operations
/// as the masked loop of [`pcg_block_n`].
#[inline(always)]
#[allow(clippy::too_many_arguments)]
fn update<const D: usize>(
    x: &mut [f64],
    r: &mut [f64],
    z: &mut [f64],
    p: &[f64],
    q: &[f64],
    inv_diag: &[f64],
    step: &[f64],
    rz_new: &mut [f64],
    rr: &mut [f64],
) {
    let step: [f64; D] = lanes(step);
    let (mut rz, mut r2) = ([0.0; D], [0.0; D]);
    for ((((xl, rl), zl), (pl, ql)), dl) in x
        .chunks_exact_mut(D)
        .zip(r.chunks_exact_mut(D))
        .zip(z.chunks_exact_mut(D))
        .zip(p.chunks_exact(D).zip(q.chunks_exact(D)))
        .zip(inv_diag.chunks_exact(D))
    {
        for c in 0..D {
            xl[c] += step[c] * pl[c];
            let ri = rl[c] - step[c] * ql[c];
            rl[c] = ri;
            let zi = ri * dl[c];
            zl[c] = zi;
            rz[c] += ri * zi;
            r2[c] += ri * ri;
        }
    }
    rz_new.copy_from_slice(&rz);
    rr.copy_from_slice(&r2);
}

/// The first `D` values of `v` as an array (`v.len() >= D`).
#[inline(always)]
fn lanes<const D: usize>(v: &[f64]) -> [f64; D] {
    let mut out = [0.0; D];
    out.copy_from_slice(&v[..D]);
    out
}

/// `Q = (I + L_a) P` per channel (`a` shared or per channel, as in [`pcg_block_n`]), with
/// `pq[c] = p_c . q_c` summed in vertex order in the same pass.
#[inline(always)]
fn apply_block_dot<const D: usize, const SHARED: bool>(
    graph: &InRange<'_>,
    a: &[f64],
    p: &[f64],
    d: usize,
    q: &mut [f64],
    pq: &mut [f64],
) {
    let off = &graph.graph.offsets;
    let nb = &graph.graph.neighbors;
    if D > 0 {
        // the gathers below index p without bounds checks (they were half the loop's
        // instructions): every neighbour is < n (InRange), and p holds n blocks
        assert!(p.len() == q.len() && p.len() == graph.n * D);
        // q_l accumulates in registers, starting from p_l and adding the entries in order:
        // the sums of the slice loop below, bit for bit
        let mut dot = [0.0; D];
        for (l, (ql, pl)) in q.chunks_exact_mut(D).zip(p.chunks_exact(D)).enumerate() {
            let pl: [f64; D] = lanes(pl);
            let mut s = pl;
            let (lo, hi) = (off[l], off[l + 1]);
            let width = if SHARED { 1 } else { D };
            for (&j, ae) in nb[lo..hi]
                .iter()
                .zip(a[lo * width..hi * width].chunks_exact(width))
            {
                let j = j as usize;
                // SAFETY: j < n (InRange) and p.len() == n * D (asserted above)
                let pj: [f64; D] = std::array::from_fn(|c| unsafe { *p.get_unchecked(j * D + c) });
                if SHARED {
                    let ae = ae[0];
                    for c in 0..D {
                        s[c] += ae * (pl[c] - pj[c]);
                    }
                } else {
                    let ae: [f64; D] = lanes(ae);
                    for c in 0..D {
                        s[c] += ae[c] * (pl[c] - pj[c]);
                    }
                }
            }
            ql.copy_from_slice(&s);
            for c in 0..D {
                dot[c] += pl[c] * s[c];
            }
        }
        pq.copy_from_slice(&dot);
        return;
    }
    pq.fill(0.0);
    for (l, (ql, pl)) in q.chunks_exact_mut(d).zip(p.chunks_exact(d)).enumerate() {
        let (lo, hi) = (off[l], off[l + 1]);
        ql.copy_from_slice(pl);
        for e in lo..hi {
            let j = nb[e] as usize;
            let pj = &p[j * d..(j + 1) * d];
            if SHARED {
                let ae = a[e];
                for ((qc, &pc), &pjc) in ql.iter_mut().zip(pl).zip(pj) {
                    *qc += ae * (pc - pjc);
                }
            } else {
                let ae = &a[e * d..(e + 1) * d];
                for (((qc, &pc), &pjc), &ac) in ql.iter_mut().zip(pl).zip(pj).zip(ae) {
                    *qc += ac * (pc - pjc);
                }
            }
        }
        for ((s, &pc), &qc) in pq.iter_mut().zip(pl).zip(ql.iter()) {
            *s += pc * qc;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::cg::pcg;
    use crate::joint_energy::{apply_block, from_block, to_block};
    use crate::model::Model;
    use crate::SolveParams;
    use rand::{Rng, SeedableRng};

    /// The block solve is, channel by channel, the single-right-hand-side CG (same steps,
    /// same bits), and its reported residuals are the true ones of the returned block.
    #[test]
    fn block_pcg_matches_per_channel_pcg_and_reports_true_residuals() {
        let mesh = curvature::shapes::icosphere(1.0, 3).unwrap();
        let g = mesh_io::VertexGraph::new(&mesh);
        let n = mesh.n_vertices();
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(11);
        // 4 channels: a compile-time channel count; 17: the run-time one
        for d in [4, 17] {
            block_matches_single(&g, n, d, &mut rng);
        }
    }

    fn block_matches_single(
        g: &mesh_io::VertexGraph,
        n: usize,
        d: usize,
        rng: &mut rand_chacha::ChaCha8Rng,
    ) {
        let mut f: Vec<Vec<f64>> = (0..d)
            .map(|_| (0..n).map(|_| rng.gen_range(-1.0..1.0)).collect())
            .collect();
        f[3] = vec![0.0; n]; // a zero right-hand side stops at once
        let w: Vec<f64> = vec![1.0; g.neighbors.len()];
        let a: Vec<f64> = (0..g.neighbors.len())
            .map(|_| rng.gen_range(0.0..50.0))
            .collect();
        // a symmetric a (the lagged coefficients are symmetric) makes the system SPD
        let mirror = crate::graph_check::mirror_index(g);
        let a: Vec<f64> = (0..a.len()).map(|e| 0.5 * (a[e] + a[mirror[e]])).collect();
        for (steps, rtol) in [(1, 0.0), (9, 0.0), (100, 0.0), (10_000, 1e-9)] {
            let x0: Vec<Vec<f64>> = f
                .iter()
                .map(|c| c.iter().map(|v| 0.5 * v).collect())
                .collect();
            let mut xb = to_block(&x0, n);
            let fb = to_block(&f, n);
            let st = pcg_block(g, Coefs::Shared(&a), &fb, &mut xb, d, steps, rtol);
            // the portable build of the same kernel gives the same bits as the dispatched one
            let mut xp = to_block(&x0, n);
            let sp = pcg_block_dispatch(g, Coefs::Shared(&a), &fb, &mut xp, d, steps, rtol);
            assert_eq!(sp, st);
            assert!(xp.iter().zip(&xb).all(|(p, q)| p.to_bits() == q.to_bits()));
            // one matrix per channel, all equal, is the shared matrix
            let ap: Vec<f64> = a.iter().flat_map(|&v| std::iter::repeat_n(v, d)).collect();
            let mut xq = to_block(&x0, n);
            let sq = pcg_block(g, Coefs::PerChannel(&ap), &fb, &mut xq, d, steps, rtol);
            assert_eq!(sq, st);
            assert!(xq.iter().zip(&xb).all(|(p, q)| p.to_bits() == q.to_bits()));
            let xs = from_block(&xb, d);
            for c in 0..d {
                let m = Model::new_unchecked(g, &w, &f[c], None, &SolveParams::default());
                let mut x1 = x0[c].clone();
                let (s1, rel) = pcg(&m, &a, &f[c], &mut x1, steps, rtol);
                assert_eq!(st.steps[c], s1, "channel {c}, {steps} steps, rtol {rtol}");
                assert!(
                    x1.iter()
                        .zip(&xs[c])
                        .all(|(p, q)| p.to_bits() == q.to_bits()),
                    "channel {c}: block iterate differs from the single solve"
                );
                assert_eq!(rel.to_bits(), st.rel_residual[c].to_bits());
            }
            // residual check on the block itself: |F - A X| per channel
            let mut ax = vec![0.0; n * d];
            apply_block(g, &a, &xb, d, &mut ax);
            for c in 0..d {
                let res: f64 = (0..n)
                    .map(|l| (fb[l * d + c] - ax[l * d + c]).powi(2))
                    .sum::<f64>()
                    .sqrt();
                assert!(
                    (res - st.residual[c]).abs() <= 1e-9 * res.max(1e-30) + 1e-13,
                    "channel {c}: {res} vs {}",
                    st.residual[c]
                );
                if rtol > 0.0 {
                    assert!(res <= 1e-9 * st.rhs_norm[c] + 1e-300, "channel {c}: {res}");
                }
            }
            assert_eq!(st.steps[3], 0);
        }
    }
}
