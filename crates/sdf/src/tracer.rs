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

    /// `(min, max)` bounding box of the triangles, mesh units; `None` when there are none.
    fn bounds(&self) -> Option<([f64; 3], [f64; 3])>;

    /// Every non-degenerate triangle once, in an order in which consecutive triangles are
    /// close in space (rays cast in this order stay cache-friendly; the SDF values do not
    /// depend on it).
    fn face_order(&self) -> &[u32];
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

    fn bounds(&self) -> Option<([f64; 3], [f64; 3])> {
        Bvh::bounds(self)
    }

    fn face_order(&self) -> &[u32] {
        self.leaf_order()
    }
}
