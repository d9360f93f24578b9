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

/// What `rtcInitOccludedArguments` (embree4/rtcore_scene.h) does.
#[cfg(embree4)]
#[allow(clippy::needless_update)] // as above
fn occluded_args() -> sys::RTCOccludedArguments {
    sys::RTCOccludedArguments {
        flags: sys::RTC_RAY_QUERY_FLAG_INCOHERENT,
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

/// Whether anything is hit by one ray.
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
        sys::rtcOccluded1(scene.raw(), &mut ray, &mut occluded_args());
    }
    ray.tfar == f32::NEG_INFINITY
}

/// Ray packet widths Embree offers (`rtcIntersect4/8/16`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PacketSize {
    X4 = 4,
    X8 = 8,
    X16 = 16,
}

/// A `valid` mask as Embree wants it: -1 for active lanes, aligned to the packet width in
/// bytes (64 covers all widths).
#[repr(C, align(64))]
struct Valid<const N: usize>([i32; N]);

/// Defines `$name(scene, rays, hits, sphere)` tracing up to `$n` rays as one packet.
macro_rules! packet_fn {
    ($name:ident, $n:literal, $rayhit:ident, $intersect:ident) => {
        fn $name(scene: &Scene, rays: &[Ray], hits: &mut [Option<Hit>], sphere: &[bool]) {
            assert!(rays.len() <= $n && rays.len() == hits.len());
            let mut valid = Valid([0i32; $n]);
            // Inactive lanes are ignored by Embree; zeroed they also hold an empty interval.
            let mut p = sys::$rayhit::default();
            for (i, ray) in rays.iter().enumerate() {
                valid.0[i] = -1;
                let (r, h) = (&mut p.ray, &mut p.hit);
                (r.org_x[i], r.org_y[i], r.org_z[i]) = (ray.origin.x, ray.origin.y, ray.origin.z);
                (r.dir_x[i], r.dir_y[i], r.dir_z[i]) = (ray.dir.x, ray.dir.y, ray.dir.z);
                (r.tnear[i], r.tfar[i], r.time[i]) = (ray.tnear, ray.tfar, 0.0);
                (r.mask[i], r.id[i], r.flags[i]) = (u32::MAX, i as u32, 0);
                (h.geomID[i], h.primID[i]) = (INVALID, INVALID);
                for level in h.instID.iter_mut() {
                    level[i] = INVALID;
                }
            }
            #[cfg(not(embree4))]
            // SAFETY: `scene` is committed and borrowed for the call; the valid mask is aligned
            // as required and marks exactly the initialised lanes; context and packet live
            // across the call.
            unsafe {
                sys::$intersect(valid.0.as_ptr(), scene.raw(), &mut context(true), &mut p);
            }
            #[cfg(embree4)]
            // SAFETY: as for Embree 3, with Embree 4's argument order.
            unsafe {
                sys::$intersect(
                    valid.0.as_ptr(),
                    scene.raw(),
                    &mut p,
                    &mut intersect_args(true),
                );
            }
            for (i, out) in hits.iter_mut().enumerate() {
                let h = &p.hit;
                *out = hit(
                    p.ray.tfar[i],
                    h.geomID[i],
                    h.primID[i],
                    h.u[i],
                    h.v[i],
                    sphere,
                );
            }
        }
    };
}

packet_fn!(intersect4, 4, RTCRayHit4, rtcIntersect4);
packet_fn!(intersect8, 8, RTCRayHit8, rtcIntersect8);
packet_fn!(intersect16, 16, RTCRayHit16, rtcIntersect16);

/// Closest hits of `rays` traced in packets of `size` (the last one partly filled).
pub(super) fn intersect_packets(
    scene: &Scene,
    size: PacketSize,
    rays: &[Ray],
    hits: &mut [Option<Hit>],
    sphere: &[bool],
) {
    let n = size as usize;
    let len = rays.len().min(hits.len());
    let (rays, hits) = (&rays[..len], &mut hits[..len]);
    let trace = match size {
        PacketSize::X4 => intersect4,
        PacketSize::X8 => intersect8,
        PacketSize::X16 => intersect16,
    };
    for (rays, hits) in rays.chunks(n).zip(hits.chunks_mut(n)) {
        trace(scene, rays, hits, sphere);
    }
}
