//! Ray queries: single rays and packets, for the Embree 3 and Embree 4 calling conventions.
//!
//! Embree 3 passes an `RTCIntersectContext` to every query, Embree 4 optional
//! `RTCIntersectArguments`/`RTCOccludedArguments`. Their initialisers (`rtcInitIntersectContext`,
//! `rtcInitIntersectArguments`, ...) are inline functions in the headers, which bindgen does not
//! emit; they are re-implemented here.

use super::scene::Scene;
use super::sys::{self, RTC_INVALID_GEOMETRY_ID as INVALID};
use crate::accel::{Hit, Ray};

/// What `rtcInitIntersectContext` (embree3/rtcore_common.h) does, with the coherence flag
/// chosen by the caller. Starting from zero also covers the fields that only exist in some
/// Embree configurations (`instStackSize`, `minWidthDistanceFactor`).
#[cfg(not(embree4))]
fn context(coherent: bool) -> sys::RTCIntersectContext {
    let flags = if coherent {
        sys::RTC_INTERSECT_CONTEXT_FLAG_COHERENT
    } else {
        sys::RTC_INTERSECT_CONTEXT_FLAG_INCOHERENT
    };
    let mut ctx = sys::RTCIntersectContext {
        flags,
        filter: None,
        ..Default::default()
    };
    ctx.instID.fill(INVALID);
    ctx
}

/// What `rtcInitIntersectArguments` (embree4/rtcore_scene.h) does, with the coherence flag
/// chosen by the caller; the zeroed start covers `minWidthDistanceFactor` where present.
#[cfg(embree4)]
#[allow(clippy::needless_update)] // `minWidthDistanceFactor` exists only with RTC_MIN_WIDTH
fn intersect_args(coherent: bool) -> sys::RTCIntersectArguments {
    let flags = if coherent {
        sys::RTC_RAY_QUERY_FLAG_COHERENT
    } else {
        sys::RTC_RAY_QUERY_FLAG_INCOHERENT
    };
    sys::RTCIntersectArguments {
        flags,
        feature_mask: sys::RTC_FEATURE_FLAG_ALL,
        context: std::ptr::null_mut(),
        filter: None,
        intersect: None,
        ..Default::default()
    }
}

/// What `rtcInitOccludedArguments` (embree4/rtcore_scene.h) does, with the coherence flag
/// chosen by the caller.
#[cfg(embree4)]
#[allow(clippy::needless_update)] // as above
fn occluded_args(coherent: bool) -> sys::RTCOccludedArguments {
    let flags = if coherent {
        sys::RTC_RAY_QUERY_FLAG_COHERENT
    } else {
        sys::RTC_RAY_QUERY_FLAG_INCOHERENT
    };
    sys::RTCOccludedArguments {
        flags,
        feature_mask: sys::RTC_FEATURE_FLAG_ALL,
        context: std::ptr::null_mut(),
        filter: None,
        occluded: None,
        ..Default::default()
    }
}

fn rtc_ray(ray: &Ray) -> sys::RTCRay {
    sys::RTCRay {
        org_x: ray.origin.x,
        org_y: ray.origin.y,
        org_z: ray.origin.z,
        tnear: ray.tnear,
        dir_x: ray.dir.x,
        dir_y: ray.dir.y,
        dir_z: ray.dir.z,
        time: 0.0,
        tfar: ray.tfar,
        mask: u32::MAX,
        id: 0,
        flags: 0,
    }
}

/// Converts Embree's answer; spheres (`sphere[geom_id]`) get `u = v = 0`.
#[inline(always)]
fn hit(t: f32, geom_id: u32, prim_id: u32, u: f32, v: f32, sphere: &[bool]) -> Option<Hit> {
    if geom_id == INVALID {
        return None;
    }
    let is_sphere = sphere.get(geom_id as usize).copied().unwrap_or(false);
    let (u, v) = if is_sphere { (0.0, 0.0) } else { (u, v) };
    Some(Hit {
        t,
        geom_id,
        prim_id,
        u,
        v,
    })
}

/// The closest hit of one ray.
#[inline]
pub(super) fn intersect1(scene: &Scene, ray: &Ray, sphere: &[bool]) -> Option<Hit> {
    // Embree reads only the IDs of the hit on input (as the C API's initialisation does).
    let mut rayhit = sys::RTCRayHit {
        ray: rtc_ray(ray),
        hit: sys::RTCHit {
            geomID: INVALID,
            primID: INVALID,
            ..Default::default()
        },
    };
    rayhit.hit.instID.fill(INVALID);
    #[cfg(not(embree4))]
    // SAFETY: `scene` is committed (a `Scene` always is) and borrowed for the call; context
    // and ray are initialised as the Embree 3 API requires and live across the call.
    unsafe {
        sys::rtcIntersect1(scene.raw(), &mut context(false), &mut rayhit);
    }
    #[cfg(embree4)]
    // SAFETY: `scene` is committed (a `Scene` always is) and borrowed for the call;
    // arguments and ray are initialised as the Embree 4 API requires and live across the call.
    unsafe {
        sys::rtcIntersect1(scene.raw(), &mut rayhit, &mut intersect_args(false));
    }
    let h = &rayhit.hit;
    hit(rayhit.ray.tfar, h.geomID, h.primID, h.u, h.v, sphere)
}

/// Whether anything is hit by one ray: Embree sets an occluded ray's `tfar` to -inf.
pub(super) fn occluded1(scene: &Scene, ray: &Ray) -> bool {
    let mut ray = rtc_ray(ray);
    #[cfg(not(embree4))]
    // SAFETY: as in `intersect1`.
    unsafe {
        sys::rtcOccluded1(scene.raw(), &mut context(false), &mut ray);
    }
    #[cfg(embree4)]
    // SAFETY: as in `intersect1`.
    unsafe {
        sys::rtcOccluded1(scene.raw(), &mut ray, &mut occluded_args(false));
    }
    ray.tfar == f32::NEG_INFINITY
}

/// A `valid` mask as Embree wants it: -1 for active lanes, aligned to the packet width in
/// bytes (64 covers all widths).
#[repr(C, align(64))]
struct Valid<const N: usize>([i32; N]);

/// A ray packet of one of Embree's widths, kept across the packets of a call: the fields that
/// are the same for every ray (mask, time, flags, id) are set once, and each packet writes only
/// its rays (and, for closest hits, the hit ids Embree expects on input). Closest-hit and
/// occlusion queries share it: `rtcOccluded4/8/16` take the packet's rays alone.
trait Packet {
    /// The width.
    const N: usize;
    fn new() -> Self;
    /// Traces `rays` (at most `N`, as many as `hits`) as one packet into `hits`.
    fn intersect(&mut self, scene: &Scene, rays: &[Ray], hits: &mut [Option<Hit>], sphere: &[bool]);
    /// Tests `rays` (at most `N`, as many as `occluded`) as one packet for any hit.
    fn occluded(&mut self, scene: &Scene, rays: &[Ray], occluded: &mut [bool]);
}

/// Four rays' origin and direction x, and their direction y, z, tnear and tfar, each as four
/// lanes (a 4×4 transpose of each half of the rays).
#[inline(always)]
fn transpose4(q: [&Ray; 4]) -> ([glam::Vec4; 4], [glam::Vec4; 4]) {
    let lo = |r: &Ray| glam::Vec4::new(r.origin.x, r.origin.y, r.origin.z, r.dir.x);
    let hi = |r: &Ray| glam::Vec4::new(r.dir.y, r.dir.z, r.tnear, r.tfar);
    let cols = |f: fn(&Ray) -> glam::Vec4| {
        let m = glam::Mat4::from_cols(f(q[0]), f(q[1]), f(q[2]), f(q[3])).transpose();
        [m.x_axis, m.y_axis, m.z_axis, m.w_axis]
    };
    (cols(lo), cols(hi))
}

/// Defines the [`Packet`] `$name` of width `$n` over Embree's `$rayhit` (whose `ray` is the
/// width's ray packet), `$intersect` and `$occluded`.
macro_rules! packet_type {
    ($name:ident, $n:literal, $rayhit:ident, $intersect:ident, $occluded:ident) => {
        struct $name {
            valid: Valid<$n>,
            p: sys::$rayhit,
        }

        impl $name {
            /// Writes `rays` (at most `N`) into the packet's rays and marks their lanes, and
            /// only those, valid.
            #[inline(always)]
            fn load(&mut self, rays: &[Ray]) {
                let len = rays.len();
                assert!(len <= $n);
                let r = &mut self.p.ray;
                // The rays four at a time; lanes past the last ray (in a partial quad; the
                // width is a multiple of 4) get copies of it, inactive like the rest.
                let mut write = |g: usize, q: [&Ray; 4]| {
                    let lanes = 4 * g..4 * g + 4;
                    let ([ox, oy, oz, dx], [dy, dz, near, far]) = transpose4(q);
                    for (v, field) in [
                        (ox, &mut r.org_x),
                        (oy, &mut r.org_y),
                        (oz, &mut r.org_z),
                        (dx, &mut r.dir_x),
                        (dy, &mut r.dir_y),
                        (dz, &mut r.dir_z),
                        (near, &mut r.tnear),
                        (far, &mut r.tfar),
                    ] {
                        v.write_to_slice(&mut field[lanes.clone()]);
                    }
                };
                let quads = rays.chunks_exact(4);
                let rest = quads.remainder();
                let full = quads.len();
                for (g, q) in quads.enumerate() {
                    write(g, [&q[0], &q[1], &q[2], &q[3]]);
                }
                if let Some(last) = rest.last() {
                    write(full, std::array::from_fn(|i| rest.get(i).unwrap_or(last)));
                }
                self.valid.0 = std::array::from_fn(|i| if i < len { -1 } else { 0 });
            }
        }

        impl Packet for $name {
            const N: usize = $n;

            fn new() -> Self {
                // Inactive lanes are ignored by Embree (zeroed at first, they hold an empty
                // interval; later, rays of an earlier packet).
                let mut p = sys::$rayhit::default();
                p.ray.mask = [u32::MAX; $n];
                p.ray.id = std::array::from_fn(|i| i as u32);
                $name {
                    valid: Valid([0; $n]),
                    p,
                }
            }

            #[inline]
            fn intersect(
                &mut self,
                scene: &Scene,
                rays: &[Ray],
                hits: &mut [Option<Hit>],
                sphere: &[bool],
            ) {
                assert_eq!(rays.len(), hits.len());
                self.load(rays);
                // Embree reads only the IDs of the hit on input (as the C API's initialisation
                // does); all lanes, a fixed width (inactive ones are ignored).
                let h = &mut self.p.hit;
                h.geomID.fill(INVALID);
                h.primID.fill(INVALID);
                for level in h.instID.iter_mut() {
                    level.fill(INVALID);
                }
                #[cfg(not(embree4))]
                // SAFETY: `scene` is committed and borrowed for the call; the valid mask is
                // aligned as required and marks exactly the lanes initialised for this packet;
                // context and packet live across the call.
                unsafe {
                    sys::$intersect(
                        self.valid.0.as_ptr(),
                        scene.raw(),
                        &mut context(true),
                        &mut self.p,
                    );
                }
                #[cfg(embree4)]
                // SAFETY: as for Embree 3, with Embree 4's argument order.
                unsafe {
                    sys::$intersect(
                        self.valid.0.as_ptr(),
                        scene.raw(),
                        &mut self.p,
                        &mut intersect_args(true),
                    );
                }
                let (r, h) = (&self.p.ray, &self.p.hit);
                for (i, out) in hits.iter_mut().enumerate() {
                    *out = hit(r.tfar[i], h.geomID[i], h.primID[i], h.u[i], h.v[i], sphere);
                }
            }

            #[inline]
            fn occluded(&mut self, scene: &Scene, rays: &[Ray], occluded: &mut [bool]) {
                assert_eq!(rays.len(), occluded.len());
                self.load(rays);
                #[cfg(not(embree4))]
                // SAFETY: `scene` is committed and borrowed for the call; the valid mask is
                // aligned as required and marks exactly the lanes initialised for this packet;
                // the rays are a field of the packet's aligned ray-and-hit struct and aligned
                // as that width requires; context and rays live across the call.
                unsafe {
                    sys::$occluded(
                        self.valid.0.as_ptr(),
                        scene.raw(),
                        &mut context(true),
                        &mut self.p.ray,
                    );
                }
                #[cfg(embree4)]
                // SAFETY: as for Embree 3, with Embree 4's argument order.
                unsafe {
                    sys::$occluded(
                        self.valid.0.as_ptr(),
                        scene.raw(),
                        &mut self.p.ray,
                        &mut occluded_args(true),
                    );
                }
                // As for single rays, an occluded lane's `tfar` is set to -inf.
                let far = &self.p.ray.tfar;
                for (out, &t) in occluded.iter_mut().zip(far) {
                    *out = t == f32::NEG_INFINITY;
                }
            }
        }
    };
}

packet_type!(Packet4, 4, RTCRayHit4, rtcIntersect4, rtcOccluded4);
packet_type!(Packet8, 8, RTCRayHit8, rtcIntersect8, rtcOccluded8);
packet_type!(Packet16, 16, RTCRayHit16, rtcIntersect16, rtcOccluded16);

/// Ray packet widths Embree offers (`rtcIntersect4/8/16`, `rtcOccluded4/8/16`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PacketSize {
    X4 = 4,
    X8 = 8,
    X16 = 16,
}

/// What a batch asks of each of its rays, as a packet or as a single ray: its closest hit
/// ([`Closest`]) or whether it is occluded ([`Any`]). Lets one chunking loop serve both.
trait Query: Copy {
    type Answer;
    fn packet<P: Packet>(self, p: &mut P, scene: &Scene, rays: &[Ray], out: &mut [Self::Answer]);
    fn single(self, scene: &Scene, ray: &Ray) -> Self::Answer;
}

/// Closest hits; `sphere[geom_id]` says which geometries are spheres (see [`hit`]).
#[derive(Clone, Copy)]
struct Closest<'a>(&'a [bool]);

impl Query for Closest<'_> {
    type Answer = Option<Hit>;
    #[inline(always)]
    fn packet<P: Packet>(self, p: &mut P, scene: &Scene, rays: &[Ray], out: &mut [Option<Hit>]) {
        p.intersect(scene, rays, out, self.0)
    }
    #[inline(always)]
    fn single(self, scene: &Scene, ray: &Ray) -> Option<Hit> {
        intersect1(scene, ray, self.0)
    }
}

/// Whether anything is hit.
#[derive(Clone, Copy)]
struct Any;

impl Query for Any {
    type Answer = bool;
    #[inline(always)]
    fn packet<P: Packet>(self, p: &mut P, scene: &Scene, rays: &[Ray], out: &mut [bool]) {
        p.occluded(scene, rays, out)
    }
    #[inline(always)]
    fn single(self, scene: &Scene, ray: &Ray) -> bool {
        occluded1(scene, ray)
    }
}

/// Closest hits of `rays` in chunks of `size` (the last one partly filled): a chunk for which
/// `as_packet` says so is traced as one packet, the others one ray at a time.
pub(super) fn intersect_chunks(
    scene: &Scene,
    size: PacketSize,
    rays: &[Ray],
    hits: &mut [Option<Hit>],
    sphere: &[bool],
    as_packet: impl Fn(&[Ray]) -> bool,
) {
    chunks(scene, size, rays, hits, Closest(sphere), as_packet);
}

/// Whether each of `rays` hits anything, in chunks as [`intersect_chunks`].
pub(super) fn occluded_chunks(
    scene: &Scene,
    size: PacketSize,
    rays: &[Ray],
    occluded: &mut [bool],
    as_packet: impl Fn(&[Ray]) -> bool,
) {
    chunks(scene, size, rays, occluded, Any, as_packet);
}

/// `query`'s answers for `rays` in chunks of `size`, packets where `as_packet` says so.
fn chunks<Q: Query>(
    scene: &Scene,
    size: PacketSize,
    rays: &[Ray],
    out: &mut [Q::Answer],
    query: Q,
    as_packet: impl Fn(&[Ray]) -> bool,
) {
    let len = rays.len().min(out.len());
    let (rays, out) = (&rays[..len], &mut out[..len]);
    match size {
        PacketSize::X4 => chunks_of::<Packet4, Q>(scene, rays, out, query, as_packet),
        PacketSize::X8 => chunks_of::<Packet8, Q>(scene, rays, out, query, as_packet),
        PacketSize::X16 => chunks_of::<Packet16, Q>(scene, rays, out, query, as_packet),
    }
}

/// [`chunks`] with packets of type `P`, one packet buffer for the whole call, made when the
/// first packet needs it (the deep waves of a glass path, a few scattered rays each, often
/// need none).
fn chunks_of<P: Packet, Q: Query>(
    scene: &Scene,
    rays: &[Ray],
    out: &mut [Q::Answer],
    query: Q,
    as_packet: impl Fn(&[Ray]) -> bool,
) {
    let mut packet: Option<P> = None;
    for (rays, out) in rays.chunks(P::N).zip(out.chunks_mut(P::N)) {
        if as_packet(rays) {
            query.packet(packet.get_or_insert_with(P::new), scene, rays, out);
        } else {
            for (ray, out) in rays.iter().zip(out.iter_mut()) {
                *out = query.single(scene, ray);
            }
        }
    }
}
