//! The Embree backend: Intel Embree 3 or 4 through bindgen bindings (see `build.rs`).
//!
//! All `unsafe` code of the crate lives in this module. The submodules own the Embree handles
//! (`device`, `scene`) and make the queries (`query`); this file ties them into a
//! [`Traverse`] backend.
//!
//! Embree is built with `--cfg embree4` for Embree 4; the two APIs differ only in how ray
//! queries are called, which `query` hides.
#![allow(unsafe_code)]

mod device;
mod query;
mod scene;
mod sys;
#[cfg(test)]
mod tests;

use super::{Hit, Ray, Shape, Traverse};
use device::Device;
pub use query::PacketSize;
use scene::Scene;

/// How hard Embree works on the BVH (`RTC_BUILD_QUALITY_*`): higher is slower to build and
/// faster to trace.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum BuildQuality {
    Low,
    /// Embree's default and specula's ([`Options::DEFAULT`]).
    Medium,
    /// Adds spatial splits for triangles. On CGAL's meshes its build takes several times as
    /// long as [`Medium`](Self::Medium)'s (`cargo bench --bench traversal -- build`) and it
    /// saves only a small share of the traversal instructions (callgrind; docs/performance.md,
    /// "What limits speed now"): it pays off only when a scene's traversal takes far longer
    /// than the extra build.
    High,
}

/// Scene build options.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Options {
    /// `RTC_SCENE_FLAG_ROBUST`: watertight, slightly slower traversal. Embree's default
    /// intersector is already consistent on shared edges in practice.
    pub robust: bool,
    pub quality: BuildQuality,
    /// Preferred packet width for [`Traverse::intersect_many`] and
    /// [`Traverse::occluded_many`]; if the Embree library was built without it, the next
    /// smaller supported width (or single rays) is used.
    pub packet: PacketSize,
}

impl Options {
    /// What [`EmbreeAccel::build`] uses: not robust, [`BuildQuality::Medium`],
    /// [`DEFAULT_PACKET`].
    pub const DEFAULT: Options = Options {
        robust: false,
        quality: BuildQuality::Medium,
        packet: DEFAULT_PACKET,
    };
}

impl Default for Options {
    fn default() -> Self {
        Options::DEFAULT
    }
}

/// The default packet width of [`Traverse::intersect_many`]. On coherent camera rays packets
/// of 16 are the fastest of 4/8/16 where Embree has 16-wide kernels, and not slower than 8
/// with Embree forced to AVX2 (`cargo bench --bench traversal`, the `M-camera` groups).
pub const DEFAULT_PACKET: PacketSize = PacketSize::X16;

/// A committed Embree scene over a list of shapes.
pub struct EmbreeAccel {
    // Field order matters: the scene is released before the device. The device is only kept
    // for that (and for its error callback's log).
    scene: Scene,
    _device: Device,
    /// `sphere[geom_id]`: whether that geometry is a sphere (whose hits carry no barycentrics).
    sphere: Box<[bool]>,
    /// The packet width used by `intersect_many` and `occluded_many`; `None` if the library
    /// has no packet support.
    packet: Option<PacketSize>,
}

// SAFETY: the scene is committed in `build` and never modified afterwards; Embree documents
// rtcIntersect*/rtcOccluded* on a committed scene as thread-safe, and they are the only calls
// made through a shared reference (`Device::check`, which reads the error state, is only used
// during `build`). Moving the handles to another thread is allowed by Embree; the error log
// is a `Mutex`.
unsafe impl Send for EmbreeAccel {}
// SAFETY: see `Send` above.
unsafe impl Sync for EmbreeAccel {}

impl EmbreeAccel {
    /// Builds a scene with [`Options::DEFAULT`]. Geometry `i` is `shapes[i]`.
    pub fn build(shapes: &[Shape<'_>]) -> crate::Result<EmbreeAccel> {
        Self::build_with(shapes, Options::DEFAULT)
    }

    /// Builds a scene with the given options. Fails on invalid shapes (non-finite values,
    /// out-of-range indices) and on any error Embree reports while building.
    pub fn build_with(shapes: &[Shape<'_>], options: Options) -> crate::Result<EmbreeAccel> {
        let device = Device::new()?;
        let scene = Scene::build(&device, shapes, options)?;
        let sphere = shapes
            .iter()
            .map(|s| matches!(s, Shape::Sphere { .. }))
            .collect();
        let packet = supported_packet(&device, options.packet);
        Ok(EmbreeAccel {
            scene,
            _device: device,
            sphere,
            packet,
        })
    }

    /// Like [`Traverse::intersect_many`] with a chosen packet width (for measurements).
    pub fn intersect_many_with(&self, packet: PacketSize, rays: &[Ray], hits: &mut [Option<Hit>]) {
        query::intersect_chunks(&self.scene, packet, rays, hits, &self.sphere, |_| true);
    }

    /// Like [`Traverse::occluded_many`] with a chosen packet width, and packets throughout as
    /// in [`intersect_many_with`](Self::intersect_many_with) (for measurements).
    pub fn occluded_many_with(&self, packet: PacketSize, rays: &[Ray], occluded: &mut [bool]) {
        query::occluded_chunks(&self.scene, packet, rays, occluded, |_| true);
    }

    /// The packet width `intersect_many` and `occluded_many` use, if any.
    pub fn packet_size(&self) -> Option<PacketSize> {
        self.packet
    }
}

impl Traverse for EmbreeAccel {
    fn intersect(&self, ray: &Ray) -> Option<Hit> {
        query::intersect1(&self.scene, ray, &self.sphere)
    }

    fn occluded(&self, ray: &Ray) -> bool {
        query::occluded1(&self.scene, ray)
    }

    /// Packets of [`packet_size`](Self::packet_size) where the rays are
    /// [`coherent`](super::coherent), single rays elsewhere.
    fn intersect_many(&self, rays: &[Ray], hits: &mut [Option<Hit>]) {
        let Some(packet) = self.packet else {
            for (ray, hit) in rays.iter().zip(hits.iter_mut()) {
                *hit = self.intersect(ray);
            }
            return;
        };
        query::intersect_chunks(
            &self.scene,
            packet,
            rays,
            hits,
            &self.sphere,
            super::coherent,
        );
    }

    /// As [`intersect_many`](Self::intersect_many): packets where the rays are
    /// [`coherent`](super::coherent), single rays elsewhere.
    fn occluded_many(&self, rays: &[Ray], occluded: &mut [bool]) {
        let Some(packet) = self.packet else {
            for (ray, out) in rays.iter().zip(occluded.iter_mut()) {
                *out = self.occluded(ray);
            }
            return;
        };
        query::occluded_chunks(&self.scene, packet, rays, occluded, super::coherent);
    }

    /// Packets of [`packet_size`](Self::packet_size) throughout (a last chunk of fewer than
    /// [`COHERENT_MIN_RAYS`](super::COHERENT_MIN_RAYS) rays as single rays).
    fn intersect_coherent(&self, rays: &[Ray], hits: &mut [Option<Hit>]) {
        let Some(packet) = self.packet else {
            return self.intersect_many(rays, hits);
        };
        query::intersect_chunks(&self.scene, packet, rays, hits, &self.sphere, |chunk| {
            chunk.len() >= super::COHERENT_MIN_RAYS
        });
    }

    fn name(&self) -> &'static str {
        "embree"
    }
}

/// The widest packet no wider than `preferred` that the library supports.
fn supported_packet(device: &Device, preferred: PacketSize) -> Option<PacketSize> {
    [
        (
            PacketSize::X16,
            sys::RTC_DEVICE_PROPERTY_NATIVE_RAY16_SUPPORTED,
        ),
        (
            PacketSize::X8,
            sys::RTC_DEVICE_PROPERTY_NATIVE_RAY8_SUPPORTED,
        ),
        (
            PacketSize::X4,
            sys::RTC_DEVICE_PROPERTY_NATIVE_RAY4_SUPPORTED,
        ),
    ]
    .into_iter()
    .find(|&(size, prop)| size as usize <= preferred as usize && device.property(prop) != 0)
    .map(|(size, _)| size)
}

/// The Embree library in use, e.g. "Embree 3.13.5 (headers 3.13.5; ray packets 4/8/16; ISA not
/// reported by Embree, CPU has AVX-512)", for `specula info`.
pub fn version() -> String {
    let device = match Device::new() {
        Ok(device) => device,
        Err(e) => return format!("Embree (headers {HEADER_VERSION}): {e}"),
    };
    let [major, minor, patch] = [
        sys::RTC_DEVICE_PROPERTY_VERSION_MAJOR,
        sys::RTC_DEVICE_PROPERTY_VERSION_MINOR,
        sys::RTC_DEVICE_PROPERTY_VERSION_PATCH,
    ]
    .map(|p| device.property(p));
    let packets: Vec<&str> = [
        ("4", sys::RTC_DEVICE_PROPERTY_NATIVE_RAY4_SUPPORTED),
        ("8", sys::RTC_DEVICE_PROPERTY_NATIVE_RAY8_SUPPORTED),
        ("16", sys::RTC_DEVICE_PROPERTY_NATIVE_RAY16_SUPPORTED),
    ]
    .into_iter()
    .filter(|&(_, p)| device.property(p) != 0)
    .map(|(n, _)| n)
    .collect();
    let packets = if packets.is_empty() {
        "no ray packets".to_string()
    } else {
        format!("ray packets {}", packets.join("/"))
    };
    format!(
        "Embree {major}.{minor}.{patch} (headers {HEADER_VERSION}; {packets}; ISA not reported by Embree, {})",
        cpu_simd()
    )
}

/// The Embree headers the bindings were generated from.
const HEADER_VERSION: &str = env!("SPECULA_EMBREE_HEADER_VERSION");

/// The widest SIMD extension of this CPU that Embree has kernels for. Embree picks its ISA at
/// run time from the CPU and what the library was compiled with, and does not say which.
fn cpu_simd() -> &'static str {
    #[cfg(target_arch = "x86_64")]
    {
        if is_x86_feature_detected!("avx512f") && is_x86_feature_detected!("avx512vl") {
            return "CPU has AVX-512";
        }
        if is_x86_feature_detected!("avx2") {
            return "CPU has AVX2";
        }
        if is_x86_feature_detected!("avx") {
            return "CPU has AVX";
        }
        if is_x86_feature_detected!("sse4.2") {
            return "CPU has SSE4.2";
        }
        "CPU has SSE2"
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        "CPU SIMD not inspected"
    }
}
