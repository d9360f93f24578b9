//! specula — a physically based renderer.
//!
//! Geometry is traversed by one of two interchangeable backends ([`accel`]): Intel Embree
//! through FFI (feature `embree`, the default) or the pure-Rust `obvhs` BVH. Everything optical
//! lives in Rust: Fresnel reflection and transmission with real and complex indices
//! ([`optics`]), spectral media read from MPML files ([`media`]), absorption, splitting and
//! Russian roulette ([`integrator`]).
//!
//! The pipeline is camera → acceleration structure → shading record → film → file:
//! [`camera::Camera`] makes rays, a backend returns a minimal [`accel::Hit`],
//! [`scene::Scene::shading`] turns it into positions, normals and a material,
//! the integrator estimates radiance and [`film::Film`] accumulates and writes it.
#![deny(unsafe_code)]

/// Tests of the run-time dispatched kernels: asserts that `$run(dispatch)` — `dispatch` a
/// `&dyn Fn(Op)` that runs a `pulp::WithSimd` operation — equals `$want` on every instruction
/// set this CPU has: the baseline's (pulp's `Scalar`), AVX2 and AVX-512 (x86-64, where
/// present), and `$arch`'s dispatched choice. The message (format arguments) names the case.
#[cfg(test)]
macro_rules! assert_same_on_every_instruction_set {
    ($run:ident, $want:expr, $arch:expr, $($msg:tt)+) => {{
        let case = format!($($msg)+);
        assert_eq!(
            $run(&|op| pulp::WithSimd::with_simd(op, pulp::Scalar)),
            $want,
            "baseline, {case}"
        );
        #[cfg(target_arch = "x86_64")]
        if let Some(simd) = pulp::x86::V3::try_new() {
            assert_eq!($run(&|op| pulp::Simd::vectorize(simd, op)), $want, "AVX2, {case}");
        }
        #[cfg(target_arch = "x86_64")]
        if let Some(simd) = pulp::x86::V4::try_new() {
            assert_eq!($run(&|op| pulp::Simd::vectorize(simd, op)), $want, "AVX-512, {case}");
        }
        let arch: pulp::Arch = $arch;
        assert_eq!($run(&|op| arch.dispatch(op)), $want, "dispatched, {case}");
    }};
}

pub mod accel;
pub mod bsdf;
pub mod camera;
pub mod environment;
pub mod error;
pub mod film;
pub mod image_io;
mod input;
pub mod integrator;
pub mod light;
pub mod media;
pub mod memory;
pub mod optics;
pub mod rng;
pub mod sampling;
pub mod scene;
pub mod spectrum;
pub mod stats;
pub mod texture;

pub use error::{Error, Result};
