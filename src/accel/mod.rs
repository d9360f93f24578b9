//! Ray traversal backends.
//!
//! Each backend answers two questions for one ray — the closest hit ([`Traverse::intersect`])
//! and whether anything is hit at all ([`Traverse::occluded`]) — and returns only a minimal
//! [`Hit`]: distance, geometry and primitive ids, barycentrics. Everything else (positions,
//! normals, materials) is built by backend-independent code in [`crate::scene`].
//!
//! The backend is chosen once per render ([`Accel::build`]); the render loops are generic over
//! [`Traverse`] and dispatched once with [`with_traverse!`](crate::with_traverse), so the hot
//! path has no `dyn` and no per-ray backend switch.

use glam::{Vec3, Vec4};

pub mod bvh;
#[cfg(feature = "embree")]
pub mod embree;

/// A ray `origin + t * dir` for `t` in `[tnear, tfar]`. `dir` need not be normalised; `t` is
/// measured in units of `dir`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Ray {
    pub origin: Vec3,
    pub dir: Vec3,
    pub tnear: f32,
    pub tfar: f32,
}

impl Ray {
    pub fn new(origin: Vec3, dir: Vec3) -> Self {
        Ray {
            origin,
            dir,
            tnear: 0.0,
            tfar: f32::INFINITY,
        }
    }
    pub fn segment(origin: Vec3, dir: Vec3, tnear: f32, tfar: f32) -> Self {
        Ray {
            origin,
            dir,
            tnear,
            tfar,
        }
    }
    pub fn at(&self, t: f32) -> Vec3 {
        self.origin + t * self.dir
    }
}

/// Rays whose directions all lie within this cosine of the first ray's (≈ 37°) count as
/// [`coherent`].
pub const COHERENT_COS: f32 = 0.8;

/// Fewer rays than this are never [`coherent`]: a packet that is mostly empty costs more than
/// its rays traced one by one.
pub const COHERENT_MIN_RAYS: usize = 4;

/// Whether `rays` are coherent enough to be traced as one packet: at least
/// [`COHERENT_MIN_RAYS`] of them, every direction within angle acos([`COHERENT_COS`]) of the
/// first one's. A packet's rays descend the BVH together, so it only pays when they visit
/// mostly the same nodes: on the waves of the demo renders packets are much faster than single
/// rays on the camera rays and the first bounce, and much slower on the scattered rays of deep
/// glass paths. Applied per packet, this test costs a little against packets throughout on the
/// coherent waves and about matches single rays on the scattered ones, so that on the glass
/// elephant it traces all the rays faster than either (`SPECULA_WAVES=1 cargo bench --bench
/// render`).
pub fn coherent(rays: &[Ray]) -> bool {
    let Some(first) = rays.first() else {
        return false;
    };
    if rays.len() < COHERENT_MIN_RAYS {
        return false;
    }
    let (d0, l0) = (first.dir, first.dir.length_squared());
    let cos2 = COHERENT_COS * COHERENT_COS;
    let (x0, y0, z0) = (Vec4::splat(d0.x), Vec4::splat(d0.y), Vec4::splat(d0.z));
    // cos(d, d0) ≥ c without square roots: d·d0 > 0 and (d·d0)² ≥ c² |d|² |d0|², four rays at
    // a time (their directions' coordinates in lanes).
    let within = |q: [&Ray; 4]| {
        let lanes = |f: fn(&Ray) -> f32| Vec4::from_array(q.map(f));
        let (x, y, z) = (lanes(|r| r.dir.x), lanes(|r| r.dir.y), lanes(|r| r.dir.z));
        let c = x * x0 + y * y0 + z * z0;
        let l = x * x + y * y + z * z;
        (c.cmpgt(Vec4::ZERO) & (c * c).cmpge(cos2 * l * l0)).all()
    };
    let quads = rays.chunks_exact(4);
    // A last, partial quad is padded with the first ray, which is tested anyway.
    let rest = quads.remainder();
    quads
        .into_iter()
        .all(|q| within([&q[0], &q[1], &q[2], &q[3]]))
        && (rest.is_empty() || within(std::array::from_fn(|i| rest.get(i).unwrap_or(first))))
}

/// The closest intersection found by a backend.
///
/// For triangles `(u, v)` are the barycentric coordinates of the hit with respect to the second
/// and third vertex (`p = (1 - u - v) p0 + u p1 + v p2`), as Embree defines them. For spheres
/// `prim_id` is 0 and `(u, v)` are unused (0).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Hit {
    pub t: f32,
    pub geom_id: u32,
    pub prim_id: u32,
    pub u: f32,
    pub v: f32,
}

/// What a backend is built from: world-space shapes, indexed by their position in the slice
/// (which becomes [`Hit::geom_id`]).
#[derive(Debug, Clone, Copy)]
pub enum Shape<'a> {
    /// A triangle mesh: vertex positions and one index triple per triangle.
    Triangles {
        positions: &'a [Vec3],
        indices: &'a [[u32; 3]],
    },
    /// An exact (analytic) sphere.
    Sphere { center: Vec3, radius: f32 },
}

/// One traversal backend: closest hit and any hit, for single rays and for batches.
///
/// Implementations are immutable once built and shared by all render threads.
pub trait Traverse: Sync {
    /// The closest hit with `t` in `[ray.tnear, ray.tfar]`, or `None`.
    fn intersect(&self, ray: &Ray) -> Option<Hit>;
    /// Whether any hit with `t` in `[ray.tnear, ray.tfar]` exists.
    fn occluded(&self, ray: &Ray) -> bool;
    /// Closest hits for a batch of rays (a wave of the path tracer: camera rays, then the
    /// rays their paths spawned). Backends with packet traversal override this and trace the
    /// batch's [`coherent`] runs as packets; the default traces the rays one by one.
    fn intersect_many(&self, rays: &[Ray], hits: &mut [Option<Hit>]) {
        for (ray, hit) in rays.iter().zip(hits.iter_mut()) {
            *hit = self.intersect(ray);
        }
    }
    /// Closest hits for a batch of rays known to travel alike, such as a batch's camera rays
    /// (a pinhole's rays through a few neighbouring pixels, every one of them inside the
    /// field of view): backends with packets trace them as packets throughout, without
    /// [`coherent`]'s test. The default is [`intersect_many`](Self::intersect_many).
    fn intersect_coherent(&self, rays: &[Ray], hits: &mut [Option<Hit>]) {
        self.intersect_many(rays, hits)
    }
    /// [`occluded`](Self::occluded) for a batch of rays (a wave's shadow rays), into
    /// `occluded[i]` for `rays[i]`. As with [`intersect_many`](Self::intersect_many), backends
    /// with packet traversal trace the batch's [`coherent`] runs as packets: the shadow rays
    /// of a wave's first hits, all aimed at one light, travel alike. The default traces the
    /// rays one by one.
    fn occluded_many(&self, rays: &[Ray], occluded: &mut [bool]) {
        for (ray, out) in rays.iter().zip(occluded.iter_mut()) {
            *out = self.occluded(ray);
        }
    }
    /// A short human-readable name ("embree", "bvh").
    fn name(&self) -> &'static str;
}

/// Which traversal backend to use.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Backend {
    /// Intel Embree through FFI (needs the `embree` feature).
    #[cfg_attr(feature = "embree", default)]
    Embree,
    /// The pure-Rust BVH of the `obvhs` crate.
    #[cfg_attr(not(feature = "embree"), default)]
    Bvh,
}

impl Backend {
    /// Every backend, whether this build contains it or not (see [`available`](Self::available)).
    pub const ALL: [Backend; 2] = [Backend::Embree, Backend::Bvh];

    /// The backends this build contains.
    pub fn available() -> &'static [Backend] {
        #[cfg(feature = "embree")]
        {
            &[Backend::Embree, Backend::Bvh]
        }
        #[cfg(not(feature = "embree"))]
        {
            &[Backend::Bvh]
        }
    }
    pub fn name(self) -> &'static str {
        match self {
            Backend::Embree => "embree",
            Backend::Bvh => "bvh",
        }
    }
}

/// A built acceleration structure of one of the backends.
pub enum Accel {
    #[cfg(feature = "embree")]
    Embree(embree::EmbreeAccel),
    Bvh(bvh::BvhAccel),
}

impl Accel {
    /// Builds the chosen backend over `shapes`.
    pub fn build(backend: Backend, shapes: &[Shape<'_>]) -> crate::Result<Accel> {
        match backend {
            #[cfg(feature = "embree")]
            Backend::Embree => Ok(Accel::Embree(embree::EmbreeAccel::build(shapes)?)),
            #[cfg(not(feature = "embree"))]
            Backend::Embree => Err(crate::Error::Unsupported(
                "this specula was built without the `embree` feature; use --accel bvh".into(),
            )),
            Backend::Bvh => Ok(Accel::Bvh(bvh::BvhAccel::build(shapes)?)),
        }
    }

    /// The closest hit, dispatched on the backend per call. For tests and tools; render loops
    /// dispatch once with [`with_traverse!`](crate::with_traverse) instead.
    pub fn intersect(&self, ray: &Ray) -> Option<Hit> {
        crate::with_traverse!(self, t => t.intersect(ray))
    }

    /// Whether anything is hit, dispatched per call (see [`Accel::intersect`]).
    pub fn occluded(&self, ray: &Ray) -> bool {
        crate::with_traverse!(self, t => t.occluded(ray))
    }

    /// Whether anything is hit, for each of a batch of rays, dispatched per call (see
    /// [`Accel::intersect`]).
    pub fn occluded_many(&self, rays: &[Ray], occluded: &mut [bool]) {
        crate::with_traverse!(self, t => t.occluded_many(rays, occluded))
    }

    /// The backend's name.
    pub fn name(&self) -> &'static str {
        crate::with_traverse!(self, t => t.name())
    }
}

/// Runs `$body` with `$t` bound to the concrete backend inside `$accel` (an `&Accel`), so that
/// generic code is monomorphised per backend and dispatched once.
#[macro_export]
macro_rules! with_traverse {
    ($accel:expr, $t:ident => $body:expr) => {
        match $accel {
            #[cfg(feature = "embree")]
            $crate::accel::Accel::Embree($t) => $body,
            $crate::accel::Accel::Bvh($t) => $body,
        }
    };
}

#[cfg(test)]
mod tests {
    use super::*;

    fn rays(dirs: &[Vec3]) -> Vec<Ray> {
        dirs.iter().map(|&d| Ray::new(Vec3::ZERO, d)).collect()
    }

    #[test]
    fn coherence_is_the_angle_to_the_first_direction() {
        let c = COHERENT_COS;
        let s = (1.0 - c * c).sqrt();
        // Just inside and just outside the cone, at different lengths (directions need not be
        // normalised).
        let inside = Vec3::new(s * 0.99, 0.0, (1.0 - (s * 0.99).powi(2)).sqrt()) * 3.0;
        let outside = Vec3::new(s * 1.01, 0.0, (1.0 - (s * 1.01).powi(2)).sqrt()) * 0.5;
        let z = Vec3::Z * 2.0;
        assert!(coherent(&rays(&[z, inside, z, inside])));
        assert!(!coherent(&rays(&[z, inside, outside, z])));
        // Opposite directions are never coherent.
        assert!(!coherent(&rays(&[z, z, z, -z])));
        // Too few rays for a packet.
        assert!(!coherent(&rays(&[z; COHERENT_MIN_RAYS - 1])));
        assert!(coherent(&rays(&[z; COHERENT_MIN_RAYS])));
        assert!(!coherent(&[]));
    }

    /// The test runs four rays at a time, a last partial quad padded: one ray outside the cone
    /// makes any set incoherent, wherever it sits (in a full quad or in the partial one), and
    /// any set within the cone is coherent, whatever its length.
    #[test]
    fn one_ray_outside_the_cone_anywhere_breaks_coherence() {
        let c = COHERENT_COS;
        let s = (1.0 - c * c).sqrt();
        let inside = Vec3::new(0.0, s * 0.99, (1.0 - (s * 0.99).powi(2)).sqrt());
        let outside = Vec3::new(-s * 1.01, 0.0, (1.0 - (s * 1.01).powi(2)).sqrt()) * 7.0;
        for n in COHERENT_MIN_RAYS..=17 {
            let mut dirs: Vec<Vec3> = (0..n)
                .map(|i| if i % 3 == 1 { inside * 0.25 } else { Vec3::Z })
                .collect();
            assert!(coherent(&rays(&dirs)), "{n} rays in the cone");
            for k in 1..n {
                let kept = std::mem::replace(&mut dirs[k], outside);
                assert!(!coherent(&rays(&dirs)), "{n} rays, ray {k} outside");
                dirs[k] = -Vec3::Z;
                assert!(!coherent(&rays(&dirs)), "{n} rays, ray {k} opposite");
                dirs[k] = kept;
            }
        }
    }
}
