//! Embree 3 as the ray caster of the SDF (cargo feature `embree`; needs Debian's
//! `libembree-dev`, Embree 3.13, through the `embree3` crate).
//!
//! The scene holds the mesh's non-degenerate triangles, with vertices shifted by the
//! centre of their bounding box before the conversion to `f32` (as [`crate::Bvh`] does),
//! so that `f32` precision is relative to the mesh's size, not to its position. Skipped
//! triangles (the ray's own face, or the faces around its vertex) are stepped over by
//! re-casting from just past the skipped hit (`tnear = next_up(t)`), at most
//! [`MAX_SKIPS`] times per ray; Embree's own filter callbacks would do the same work
//! through a C trampoline per candidate.

use crate::bvh::Hit;
use crate::tracer::Tracer;
use crate::Error;
use embree3::{
    BufferUsage, Device, Format, Geometry, GeometryKind, IntersectContext, Ray, RayHit, Scene,
};
use mesh_io::Mesh;

/// How many skipped hits one ray steps over before it counts as a miss.
pub const MAX_SKIPS: usize = 16;

/// An Embree device and committed scene over one mesh's triangles.
pub struct EmbreeScene {
    scene: Scene<'static>,
    // kept alive beside the scene that references it
    _geometry: Geometry<'static>,
    _device: Device,
    /// Mesh triangle index of each Embree primitive.
    ids: Vec<u32>,
    center: [f64; 3],
    lo: [f64; 3],
    hi: [f64; 3],
}

impl EmbreeScene {
    /// Builds the scene over `mesh` (triangles with an out-of-range index or zero area
    /// are left out, as in [`crate::Bvh::new`]).
    ///
    /// # Errors
    /// [`Error::Embree`] when Embree cannot create its device, geometry or buffers (for
    /// example an unsupported CPU); [`Error::EmptyMesh`] when no triangle is left.
    pub fn new(mesh: &Mesh) -> Result<EmbreeScene, Error> {
        let nv = mesh.vertices.len();
        let ids: Vec<u32> = (0..mesh.triangles.len() as u32)
            .filter(|&t| {
                let tri = mesh.triangles[t as usize];
                tri.iter().all(|&i| (i as usize) < nv)
                    && mesh_io::geometry::triangle_cross(mesh, t as usize) != [0.0; 3]
            })
            .collect();
        if ids.is_empty() {
            return Err(Error::EmptyMesh("no non-degenerate triangle".into()));
        }
        let mut lo = [f64::INFINITY; 3];
        let mut hi = [f64::NEG_INFINITY; 3];
        for &t in &ids {
            for &i in &mesh.triangles[t as usize] {
                let p = mesh.vertices[i as usize];
                for k in 0..3 {
                    lo[k] = lo[k].min(p[k]);
                    hi[k] = hi[k].max(p[k]);
                }
            }
        }
        let center = [0, 1, 2].map(|k| 0.5 * (lo[k] + hi[k]));
        let e = |what: &str, err: embree3::Error| Error::Embree(format!("{what}: {err:?}"));
        let device = Device::new().map_err(|x| e("device", x))?;
        let mut g = device
            .create_geometry(GeometryKind::TRIANGLE)
            .map_err(|x| e("geometry", x))?;
        g.set_new_buffer::<[f32; 3]>(BufferUsage::VERTEX, 0, Format::FLOAT3, 12, nv.max(1))
            .map_err(|x| e("vertex buffer", x))?
            .iter_mut()
            .zip(&mesh.vertices)
            .for_each(|(d, p)| *d = [0, 1, 2].map(|k| (p[k] - center[k]) as f32));
        g.set_new_buffer::<[u32; 3]>(BufferUsage::INDEX, 0, Format::UINT3, 12, ids.len())
            .map_err(|x| e("index buffer", x))?
            .iter_mut()
            .zip(&ids)
            .for_each(|(d, &t)| *d = mesh.triangles[t as usize]);
        let geometry = g.commit();
        let mut scene = device.create_scene().map_err(|x| e("scene", x))?;
        scene.attach_geometry(&geometry);
        scene.commit();
        Ok(EmbreeScene {
            scene,
            _geometry: geometry,
            _device: device,
            ids,
            center,
            lo,
            hi,
        })
    }
}

impl Tracer for EmbreeScene {
    fn intersect_skip<F: Fn(u32) -> bool>(
        &self,
        origin: [f64; 3],
        dir: [f64; 3],
        tmax: f64,
        skip: F,
    ) -> Option<Hit> {
        if !crate::tracer::ray_is_valid(origin, dir, tmax) {
            return None;
        }
        let o = [0, 1, 2].map(|k| (origin[k] - self.center[k]) as f32);
        let d = dir.map(|x| x as f32);
        let mut ctx = IntersectContext::incoherent();
        let mut tnear = 0.0f32;
        for _ in 0..=MAX_SKIPS {
            let mut rh = RayHit::from(Ray::segment(o, d, tnear, tmax as f32));
            self.scene.intersect(&mut ctx, &mut rh);
            if !rh.hit.is_valid() {
                return None;
            }
            let t = rh.ray.tfar;
            let tri = self.ids[rh.hit.primID as usize];
            if !skip(tri) {
                return (t > 0.0).then_some(Hit { t: t as f64, tri });
            }
            tnear = t.next_up();
        }
        None
    }

    fn bounds(&self) -> Option<([f64; 3], [f64; 3])> {
        Some((self.lo, self.hi))
    }

    fn face_order(&self) -> &[u32] {
        &self.ids
    }
}
