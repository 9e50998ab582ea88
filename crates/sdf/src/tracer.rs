//! The closest-hit ray query the SDF needs, over any acceleration structure: the crate's
//! own [`Bvh`], or Embree 3 ([`crate::embree::EmbreeScene`], cargo feature `embree`).

use crate::{Bvh, Hit};

/// A closest-hit ray caster over the triangles of one mesh.
///
/// Implementations must be thread-safe for queries (`Sync`): the SDF casts from all
/// rayon threads at once.
pub trait Tracer: Sync {
    /// Closest hit of the ray `origin + t dir`, `0 < t <= tmax` (`t` in units of
    /// `|dir|`, mesh units for a unit `dir`), ignoring every triangle `tri` (mesh index)
    /// with `skip(tri)`. `None` when nothing is hit, `dir` is zero, or an input is not
    /// finite.
    fn intersect_skip<F: Fn(u32) -> bool>(
        &self,
        origin: [f64; 3],
        dir: [f64; 3],
        tmax: f64,
        skip: F,
    ) -> Option<Hit>;

    /// [`Tracer::intersect_skip`] for each ray `origins[l] + t dirs[l]` into `out[l]`,
    /// ignoring for ray `l` every triangle `tri` with `skip(l, tri)`. The default casts
    /// the rays one at a time; [`Bvh`] traces them in packets (same hits, see
    /// [`Bvh::intersect_packet_skip`]). Callers pass coherent rays (nearby origins,
    /// similar directions) for the packets to pay.
    ///
    /// # Panics
    /// If `origins`, `dirs` and `out` differ in length.
    fn intersect_packet_skip<F: Fn(usize, u32) -> bool>(
        &self,
        origins: &[[f64; 3]],
        dirs: &[[f64; 3]],
        tmax: f64,
        skip: F,
        out: &mut [Option<Hit>],
    ) {
        one_ray_at_a_time(self, origins, dirs, tmax, skip, out)
    }

    /// `(min, max)` bounding box of the triangles, mesh units; `None` when there are none.
    fn bounds(&self) -> Option<([f64; 3], [f64; 3])>;

    /// Every non-degenerate triangle once, in an order in which consecutive triangles are
    /// close in space (rays cast in this order stay cache-friendly; the SDF values do not
    /// depend on it).
    fn face_order(&self) -> &[u32];
}

/// [`Tracer::intersect_packet_skip`] by single rays: `out[l]` is `t`'s
/// [`Tracer::intersect_skip`] of ray `l` (the trait's default, and [`Bvh`]'s way without
/// AVX2 or when a packet's stack overflows).
///
/// # Panics
/// If `origins`, `dirs` and `out` differ in length.
pub(crate) fn one_ray_at_a_time<T: Tracer + ?Sized>(
    t: &T,
    origins: &[[f64; 3]],
    dirs: &[[f64; 3]],
    tmax: f64,
    skip: impl Fn(usize, u32) -> bool,
    out: &mut [Option<Hit>],
) {
    assert!(
        origins.len() == dirs.len() && dirs.len() == out.len(),
        "intersect_packet_skip: {} origins, {} directions, {} outputs",
        origins.len(),
        dirs.len(),
        out.len()
    );
    for (l, ((&o, &d), h)) in origins.iter().zip(dirs).zip(out.iter_mut()).enumerate() {
        *h = t.intersect_skip(o, d, tmax, |tri| skip(l, tri));
    }
}

/// Whether a ray can hit anything: finite origin and direction, non-zero direction,
/// `tmax > 0` (and not NaN). Every [`Tracer`] answers `None` otherwise.
pub(crate) fn ray_is_valid(origin: [f64; 3], dir: [f64; 3], tmax: f64) -> bool {
    tmax > 0.0 && origin.iter().chain(dir.iter()).all(|x| x.is_finite()) && dir != [0.0; 3]
}

impl Tracer for Bvh {
    fn intersect_skip<F: Fn(u32) -> bool>(
        &self,
        origin: [f64; 3],
        dir: [f64; 3],
        tmax: f64,
        skip: F,
    ) -> Option<Hit> {
        Bvh::intersect_skip(self, origin, dir, tmax, skip)
    }

    fn intersect_packet_skip<F: Fn(usize, u32) -> bool>(
        &self,
        origins: &[[f64; 3]],
        dirs: &[[f64; 3]],
        tmax: f64,
        skip: F,
        out: &mut [Option<Hit>],
    ) {
        Bvh::intersect_packet_skip(self, origins, dirs, tmax, skip, out)
    }

    fn bounds(&self) -> Option<([f64; 3], [f64; 3])> {
        Bvh::bounds(self)
    }

    fn face_order(&self) -> &[u32] {
        self.leaf_order()
    }
}
