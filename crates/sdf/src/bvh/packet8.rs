//! Closest hits of up to eight rays at once: one traversal of the 4-wide tree serves a
//! packet of rays, each ray in one lane of an AVX2 vector (Wald, Slusallek, Benthin,
//! Wagner, "Interactive rendering with coherent ray tracing", Eurographics 2001, with
//! masked per-lane bounds).
//!
//! What a packet shares is the traversal: a node's four child boxes are fetched and
//! tested once for all eight rays, the traversal's branches are taken once for the
//! packet, and the eight rays' slab and triangle tests are independent instructions
//! where a single ray's are one dependency chain. It pays when the rays are coherent:
//! the SDF casts the same cone sample from eight neighbouring vertices (neighbouring in
//! the BVH's leaf order), whose rays leave from nearby points in nearby directions.
//! They still part ways below the top of the tree (mesh 317: 51 node visits per packet
//! with 3.3 of 8 lanes active, 26 leaf visits with 1.7), so a subtree that only one lane
//! enters goes to that ray's own traversal (`Bvh::closest_from`: four boxes or four
//! triangles per SSE test, nothing to mask). Per-vertex SDF of PSB meshes 317 / 101 /
//! 21 / 281 on one thread, best of five, two rounds alternating binaries: single rays
//! 0.710-0.791 / 0.120-0.141 / 0.278-0.345 / 0.545-0.685 s; packets with the handoff
//! 0.482-0.512 / 0.098-0.099 / 0.208-0.212 / 0.454-0.463 s (packets without it: about
//! the single rays' time on 317, 0.794 s).
//!
//! Every per-lane quantity is the single-ray arithmetic of [`Bvh::intersect_skip`]
//! (`Ray::slab4`, `Ray::moller_trumbore4`) in the same operations and order, so each
//! ray's box and triangle tests give the single ray's bits. The closest hit therefore has
//! the single ray's distance; only when two triangles are hit at exactly the same `f32`
//! distance (a ray through a shared edge) may the packet, which visits the tree in
//! another order, report the other of the two (the single ray keeps the first found).

use super::{Bvh, Hit, Node4, Ray, EMPTY, LEAF, STACK};
use crate::tracer::{one_ray_at_a_time, ray_is_valid};
use std::mem::MaybeUninit;

/// Rays per packet: the lanes of an AVX2 `f32` vector.
pub const PACKET: usize = 8;

impl Bvh {
    /// [`Bvh::intersect_skip`] for each ray `origins[l] + t dirs[l]`, `0 < t <= tmax`,
    /// into `out[l]`, ignoring for ray `l` every triangle `tri` with `skip(l, tri)`.
    /// The rays go through the tree in packets of [`PACKET`] (module docs) when the CPU
    /// has AVX2, else one at a time; either way `out[l]` is the single ray's hit, up to
    /// which of two triangles hit at exactly the same distance is reported. An invalid
    /// ray (see [`Bvh::intersect`]) gets `None`.
    ///
    /// # Panics
    /// If `origins`, `dirs` and `out` differ in length.
    pub fn intersect_packet_skip(
        &self,
        origins: &[[f64; 3]],
        dirs: &[[f64; 3]],
        tmax: f64,
        skip: impl Fn(usize, u32) -> bool,
        out: &mut [Option<Hit>],
    ) {
        assert!(origins.len() == dirs.len() && dirs.len() == out.len());
        #[cfg(target_arch = "x86_64")]
        if !self.nodes.is_empty() && std::arch::is_x86_feature_detected!("avx2") {
            for (k, ((o, d), h)) in origins
                .chunks(PACKET)
                .zip(dirs.chunks(PACKET))
                .zip(out.chunks_mut(PACKET))
                .enumerate()
            {
                let base = k * PACKET;
                // SAFETY: AVX2 is present (checked above)
                unsafe { self.packet_avx2(o, d, tmax, &|l, t| skip(base + l, t), h, STACK) };
            }
            return;
        }
        one_ray_at_a_time(self, origins, dirs, tmax, skip, out);
    }

    /// One packet of at most [`PACKET`] rays (lanes beyond `origins.len()` and invalid
    /// rays are inactive from the start), with at most `cap <= STACK` deferred subtrees
    /// (`STACK` but in the test of the overflow path). Returns whether they did not fit
    /// and the rays went one at a time.
    ///
    /// # Safety
    /// The CPU must support AVX2.
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    unsafe fn packet_avx2(
        &self,
        origins: &[[f64; 3]],
        dirs: &[[f64; 3]],
        tmax: f64,
        skip: &dyn Fn(usize, u32) -> bool,
        out: &mut [Option<Hit>],
        cap: usize,
    ) -> bool {
        use std::arch::x86_64::*;
        let m = origins.len();
        // per lane: the single ray of `intersect_skip`, in structure-of-arrays form
        let mut o = [[0.0f32; PACKET]; 3];
        let mut d = [[0.0f32; PACKET]; 3];
        let mut inv = [[0.0f32; PACKET]; 3];
        let mut oinv = [[0.0f32; PACKET]; 3];
        let mut best = [f32::NEG_INFINITY; PACKET];
        let mut ids = [u32::MAX; PACKET];
        let mut live = 0u32;
        let tmax32 = tmax.min(f32::MAX as f64) as f32;
        let mut rays: [Ray; PACKET] = std::array::from_fn(|_| Ray::new([0.0; 3], [1.0, 0.0, 0.0]));
        for l in 0..m {
            if !ray_is_valid(origins[l], dirs[l], tmax) {
                continue;
            }
            rays[l] = Ray::new(
                [0, 1, 2].map(|k| (origins[l][k] - self.center[k]) as f32),
                dirs[l].map(|x| x as f32),
            );
            let ray = &rays[l];
            for k in 0..3 {
                o[k][l] = ray.o[k];
                d[k][l] = ray.d[k];
                inv[k][l] = ray.inv[k];
                oinv[k][l] = ray.o_inv[k];
            }
            best[l] = tmax32;
            live |= 1 << l;
        }
        if live != 0 {
            let mut p = Lanes {
                rays,
                o: [_mm256_setzero_ps(); 3],
                d: [_mm256_setzero_ps(); 3],
                inv: [_mm256_setzero_ps(); 3],
                oinv: [_mm256_setzero_ps(); 3],
            };
            for k in 0..3 {
                p.o[k] = _mm256_loadu_ps(o[k].as_ptr());
                p.d[k] = _mm256_loadu_ps(d[k].as_ptr());
                p.inv[k] = _mm256_loadu_ps(inv[k].as_ptr());
                p.oinv[k] = _mm256_loadu_ps(oinv[k].as_ptr());
            }
            if !self.traverse_avx2(&p, live, &mut best, &mut ids, skip, cap) {
                // the deferred-subtree stack overflowed (a tree deeper than about 60,
                // pathological input): the rays one at a time
                one_ray_at_a_time(self, origins, dirs, tmax, skip, out);
                return true;
            }
        }
        for l in 0..m {
            out[l] = (ids[l] != u32::MAX).then(|| Hit {
                t: best[l] as f64,
                tri: ids[l],
            });
        }
        false
    }

    /// The packet traversal: per lane, the closest non-skipped hit below `best[l]` into
    /// `best[l]`, `ids[l]` (untouched for a lane without one); `live` are the active
    /// lanes. Returns `false` if more than `cap` subtrees had to be deferred (the results
    /// are then incomplete).
    ///
    /// # Safety
    /// The CPU must support AVX2.
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    unsafe fn traverse_avx2(
        &self,
        p: &Lanes,
        live: u32,
        best: &mut [f32; PACKET],
        ids: &mut [u32; PACKET],
        skip: &dyn Fn(usize, u32) -> bool,
        cap: usize,
    ) -> bool {
        use std::arch::x86_64::*;
        let inf = _mm256_set1_ps(f32::INFINITY);
        let zero = _mm256_setzero_ps();
        let mut bestv = _mm256_loadu_ps(best.as_ptr());
        // deferred children: child code, packet count, per-lane entry distance (+inf for
        // the lanes that miss the child's box)
        // uninitialised: zeroing its 7.7 KB for every packet showed as memset in perf
        let mut stack = [const { MaybeUninit::<(u32, u32, [f32; PACKET])>::uninit() }; STACK];
        let mut sp = 0usize;
        // current subtree and the lanes that enter it
        let (mut c, mut n, mut act) = (0u32, 0u32, live);
        loop {
            if act & (act - 1) == 0 {
                // one lane left in this subtree: its own ray's traversal (four boxes or
                // four triangles per test, no lanes to mask)
                let l = act.trailing_zeros() as usize;
                if let Some((t, id)) = self.closest_from(c, n, &p.rays[l], best[l], &|t| skip(l, t))
                {
                    best[l] = t;
                    ids[l] = id;
                    bestv = _mm256_loadu_ps(best.as_ptr());
                }
            } else if c & LEAF != 0 {
                if self.leaf_avx2(c, n, p, act, best, ids, skip) {
                    bestv = _mm256_loadu_ps(best.as_ptr());
                }
            } else {
                let node: &Node4 = &self.nodes[c as usize];
                // per slot: (entry distances, lanes hitting, nearest entry over them)
                let mut hit = [(0u32, 0u32, zero, 0u32, 0.0f32); 4];
                let mut nh = 0usize;
                for s in 0..4 {
                    if node.count[s] == EMPTY {
                        continue;
                    }
                    let mut t0 = zero;
                    let mut t1 = bestv;
                    for k in 0..3 {
                        let lo = _mm256_set1_ps(node.bounds[k][s]);
                        let hi = _mm256_set1_ps(node.bounds[k + 3][s]);
                        let a = _mm256_sub_ps(_mm256_mul_ps(lo, p.inv[k]), p.oinv[k]);
                        let b = _mm256_sub_ps(_mm256_mul_ps(hi, p.inv[k]), p.oinv[k]);
                        // the near plane is lo's for inv >= 0, else hi's (as `Ray::near`):
                        // the smaller of the two, bit for bit
                        t0 = _mm256_max_ps(t0, _mm256_min_ps(a, b));
                        t1 = _mm256_min_ps(t1, _mm256_max_ps(a, b));
                    }
                    let mask = _mm256_movemask_ps(_mm256_cmp_ps::<_CMP_LE_OQ>(t0, t1)) as u32 & act;
                    if mask == 0 {
                        continue;
                    }
                    let t0m = _mm256_blendv_ps(inf, t0, lane_mask(mask));
                    hit[nh] = (node.child[s], node.count[s], t0m, mask, hmin(t0m));
                    nh += 1;
                }
                if nh > 0 {
                    // nearest (by the packet's nearest entry) last
                    for i in 1..nh {
                        let mut j = i;
                        while j > 0 && hit[j - 1].4 < hit[j].4 {
                            hit.swap(j - 1, j);
                            j -= 1;
                        }
                    }
                    for h in &hit[..nh - 1] {
                        if sp >= cap.min(STACK) {
                            return false;
                        }
                        let mut t = [0.0f32; PACKET];
                        _mm256_storeu_ps(t.as_mut_ptr(), h.2);
                        stack[sp] = MaybeUninit::new((h.0, h.1, t));
                        sp += 1;
                    }
                    (c, n, act) = (hit[nh - 1].0, hit[nh - 1].1, hit[nh - 1].3);
                    continue;
                }
            }
            // pop the nearest deferred subtree some lane still needs: entered at or
            // before that lane's best hit (as the single ray's `dist <= best`)
            loop {
                if sp == 0 {
                    return true;
                }
                sp -= 1;
                // SAFETY: every entry below the stack pointer was written by a push above
                let (pc, pn, t) = stack[sp].assume_init();
                let t = _mm256_loadu_ps(t.as_ptr());
                let need = _mm256_movemask_ps(_mm256_cmp_ps::<_CMP_LE_OQ>(t, bestv)) as u32;
                if need != 0 {
                    (c, n, act) = (pc, pn, need);
                    break;
                }
            }
        }
    }

    /// Möller–Trumbore of the active lanes against the `n` packets of leaf code `c`,
    /// triangle by triangle, in `Ray::moller_trumbore4`'s operations; a lane's hit closer
    /// than its best and not skipped becomes its best. Returns whether any best changed.
    ///
    /// # Safety
    /// The CPU must support AVX2.
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    #[allow(clippy::too_many_arguments)]
    unsafe fn leaf_avx2(
        &self,
        c: u32,
        n: u32,
        p: &Lanes,
        act: u32,
        best: &mut [f32; PACKET],
        ids: &mut [u32; PACKET],
        skip: &dyn Fn(usize, u32) -> bool,
    ) -> bool {
        use std::arch::x86_64::*;
        let first = (c & !LEAF) as usize;
        let mut bestv = _mm256_loadu_ps(best.as_ptr());
        let mut changed = false;
        let zero = _mm256_setzero_ps();
        let neg_eps = _mm256_set1_ps(-super::BARY_EPS);
        let one_eps = _mm256_set1_ps(1.0 + super::BARY_EPS);
        let one = _mm256_set1_ps(1.0);
        let (dx, dy, dz) = (p.d[0], p.d[1], p.d[2]);
        // macros, not closures: the intrinsics inline into this AVX2 function
        macro_rules! mul {
            ($a:expr, $b:expr) => {
                _mm256_mul_ps($a, $b)
            };
        }
        macro_rules! sub {
            ($a:expr, $b:expr) => {
                _mm256_sub_ps($a, $b)
            };
        }
        macro_rules! add {
            ($a:expr, $b:expr) => {
                _mm256_add_ps($a, $b)
            };
        }
        macro_rules! bc {
            ($r:expr, $a:expr, $l:expr) => {
                _mm256_set1_ps($r[$a][$l])
            };
        }
        for k in first..first + n as usize {
            let tri = &self.tris[k];
            for l in 0..4 {
                let id = self.lane_ids[k][l];
                if id == u32::MAX {
                    continue;
                }
                let (e1x, e1y, e1z) = (bc!(tri.e1, 0, l), bc!(tri.e1, 1, l), bc!(tri.e1, 2, l));
                let (e2x, e2y, e2z) = (bc!(tri.e2, 0, l), bc!(tri.e2, 1, l), bc!(tri.e2, 2, l));
                // pv = d x e2
                let px = sub!(mul!(dy, e2z), mul!(dz, e2y));
                let py = sub!(mul!(dz, e2x), mul!(dx, e2z));
                let pz = sub!(mul!(dx, e2y), mul!(dy, e2x));
                let det = add!(add!(mul!(e1x, px), mul!(e1y, py)), mul!(e1z, pz));
                let inv = _mm256_div_ps(one, det);
                let sx = sub!(p.o[0], bc!(tri.v0, 0, l));
                let sy = sub!(p.o[1], bc!(tri.v0, 1, l));
                let sz = sub!(p.o[2], bc!(tri.v0, 2, l));
                let u = mul!(add!(add!(mul!(sx, px), mul!(sy, py)), mul!(sz, pz)), inv);
                // q = s x e1
                let qx = sub!(mul!(sy, e1z), mul!(sz, e1y));
                let qy = sub!(mul!(sz, e1x), mul!(sx, e1z));
                let qz = sub!(mul!(sx, e1y), mul!(sy, e1x));
                let v = mul!(add!(add!(mul!(dx, qx), mul!(dy, qy)), mul!(dz, qz)), inv);
                let t = mul!(add!(add!(mul!(e2x, qx), mul!(e2y, qy)), mul!(e2z, qz)), inv);
                let mut ok = _mm256_cmp_ps::<_CMP_NEQ_UQ>(det, zero);
                ok = _mm256_and_ps(ok, _mm256_cmp_ps::<_CMP_GE_OQ>(u, neg_eps));
                ok = _mm256_and_ps(ok, _mm256_cmp_ps::<_CMP_GE_OQ>(v, neg_eps));
                ok = _mm256_and_ps(ok, _mm256_cmp_ps::<_CMP_LE_OQ>(add!(u, v), one_eps));
                ok = _mm256_and_ps(ok, _mm256_cmp_ps::<_CMP_GT_OQ>(t, zero));
                ok = _mm256_and_ps(ok, _mm256_cmp_ps::<_CMP_LT_OQ>(t, bestv));
                let mut mask = _mm256_movemask_ps(ok) as u32 & act;
                if mask == 0 {
                    continue;
                }
                let mut tl = [0.0f32; PACKET];
                _mm256_storeu_ps(tl.as_mut_ptr(), t);
                while mask != 0 {
                    let lane = mask.trailing_zeros() as usize;
                    mask &= mask - 1;
                    if !skip(lane, id) {
                        best[lane] = tl[lane];
                        ids[lane] = id;
                        changed = true;
                    }
                }
                bestv = _mm256_loadu_ps(best.as_ptr());
            }
        }
        changed
    }
}

/// A packet's rays in the BVH's centred frame, one ray per lane (see `Ray`), and the
/// rays themselves for the single-ray traversal.
#[cfg(target_arch = "x86_64")]
struct Lanes {
    rays: [Ray; PACKET],
    o: [std::arch::x86_64::__m256; 3],
    d: [std::arch::x86_64::__m256; 3],
    inv: [std::arch::x86_64::__m256; 3],
    oinv: [std::arch::x86_64::__m256; 3],
}

/// The all-ones / all-zeros lane mask of the bits of `m` (bit `l` for lane `l`).
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn lane_mask(m: u32) -> std::arch::x86_64::__m256 {
    use std::arch::x86_64::*;
    let bits = _mm256_set_epi32(128, 64, 32, 16, 8, 4, 2, 1);
    let sel = _mm256_and_si256(_mm256_set1_epi32(m as i32), bits);
    _mm256_castsi256_ps(_mm256_cmpeq_epi32(sel, bits))
}

/// Smallest of the eight lanes (no NaN lanes).
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn hmin(v: std::arch::x86_64::__m256) -> f32 {
    use std::arch::x86_64::*;
    let m = _mm_min_ps(_mm256_castps256_ps128(v), _mm256_extractf128_ps::<1>(v));
    let m = _mm_min_ps(m, _mm_movehl_ps(m, m));
    let m = _mm_min_ss(m, _mm_shuffle_ps::<0b01>(m, m));
    _mm_cvtss_f32(m)
}

#[cfg(test)]
mod tests {
    use super::*;
    use mesh_io::Mesh;
    use rand::{Rng, SeedableRng};

    /// A sphere of 1280 triangles and a box of 192 inside it: rays cross several surfaces.
    fn scene() -> Mesh {
        let mut m = curvature::shapes::icosphere(1.0, 3).unwrap();
        let base = m.vertices.len() as u32;
        let (lo, hi) = ([-0.3, -0.2, -0.4], [0.4, 0.3, 0.2]);
        // a box of 12 triangles, each face split in two, its corners
        for i in 0..8u32 {
            m.vertices
                .push([0, 1, 2].map(|k| if i >> k & 1 == 0 { lo[k] } else { hi[k] }));
        }
        for [a, b, c, d] in [
            [0u32, 1, 3, 2],
            [4, 6, 7, 5],
            [0, 4, 5, 1],
            [2, 3, 7, 6],
            [0, 2, 6, 4],
            [1, 5, 7, 3],
        ] {
            m.triangles.push([base + a, base + b, base + c]);
            m.triangles.push([base + a, base + c, base + d]);
        }
        m
    }

    /// `(origins, directions)` of one packet.
    type Rays = (Vec<[f64; 3]>, Vec<[f64; 3]>);

    /// Packets of random sizes: coherent ones (from neighbouring points, nearly parallel,
    /// as the SDF casts them) and incoherent ones, with invalid rays among them and a
    /// different skip set per ray.
    fn packets(seed: u64) -> Vec<Rays> {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
        let mut out = Vec::new();
        for k in 0..400 {
            let m = rng.gen_range(1..=2 * PACKET + 3);
            let o0: [f64; 3] = [0, 1, 2].map(|_| rng.gen_range(-0.9..0.9));
            let d0: [f64; 3] = [0, 1, 2].map(|_| rng.gen_range(-1.0..1.0));
            let coherent = k % 2 == 0;
            let mut os = Vec::with_capacity(m);
            let mut ds = Vec::with_capacity(m);
            for _ in 0..m {
                let (mut o, mut d) = if coherent {
                    (
                        [0, 1, 2].map(|a| o0[a] + rng.gen_range(-0.05..0.05)),
                        [0, 1, 2].map(|a| d0[a] + rng.gen_range(-0.1..0.1)),
                    )
                } else {
                    (
                        [0, 1, 2].map(|_| rng.gen_range(-1.5..1.5)),
                        [0, 1, 2].map(|_| rng.gen_range(-1.0..1.0)),
                    )
                };
                match rng.gen_range(0..40) {
                    0 => d = [0.0; 3],
                    1 => o[1] = f64::NAN,
                    2 => d[2] = f64::INFINITY,
                    // axis-parallel: the slab test's 1e-30 reciprocal
                    3 => d = [0.0, 0.0, -1.0],
                    _ => {}
                }
                os.push(o);
                ds.push(d);
            }
            out.push((os, ds));
        }
        out
    }

    fn skip(l: usize, t: u32) -> bool {
        l % 3 == 1 && t.is_multiple_of(4)
    }

    /// Every ray of a packet gets its single ray's hit: the same triangle at the same
    /// `f32` distance (random rays meet no exact ties), misses and invalid rays `None`.
    #[test]
    fn packets_give_the_single_ray_hits() {
        let mesh = scene();
        let bvh = Bvh::new(&mesh);
        let (mut hits, mut rays) = (0, 0);
        for tmax in [3.0, 0.7, f64::INFINITY] {
            for (os, ds) in packets(5) {
                let mut out = vec![None; os.len()];
                bvh.intersect_packet_skip(&os, &ds, tmax, skip, &mut out);
                for l in 0..os.len() {
                    let want = bvh.intersect_skip(os[l], ds[l], tmax, |t| skip(l, t));
                    assert_eq!(out[l], want, "ray {l} of {}, tmax {tmax}", os.len());
                    hits += want.is_some() as usize;
                    rays += 1;
                }
            }
        }
        // the comparison means something: many rays hit (4834 of 11958 when written)
        assert!(hits > rays / 3, "{hits} of {rays}");
        #[cfg(target_arch = "x86_64")]
        if !std::arch::is_x86_feature_detected!("avx2") {
            eprintln!("no AVX2 on this CPU: packets went one ray at a time");
        }
    }

    /// When the deferred subtrees do not fit (forced here with room for one), the packet
    /// falls back to single rays and still gets their hits.
    #[cfg(target_arch = "x86_64")]
    #[test]
    fn a_full_stack_falls_back_to_single_rays() {
        if !std::arch::is_x86_feature_detected!("avx2") {
            eprintln!("no AVX2 on this CPU: nothing to test");
            return;
        }
        let mesh = scene();
        let bvh = Bvh::new(&mesh);
        let mut overflowed = 0;
        for (os, ds) in packets(9) {
            for (o, d) in os.chunks(PACKET).zip(ds.chunks(PACKET)) {
                let mut out = vec![None; o.len()];
                // SAFETY: AVX2 checked above
                let fell_back = unsafe { bvh.packet_avx2(o, d, 3.0, &skip, &mut out, 1) };
                for l in 0..o.len() {
                    assert_eq!(out[l], bvh.intersect_skip(o[l], d[l], 3.0, |t| skip(l, t)));
                }
                overflowed += fell_back as usize;
            }
        }
        assert!(overflowed > 100, "{overflowed}");
    }
}
