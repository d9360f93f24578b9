//! Spectral colour for the path tracer's spectral mode (hero wavelengths).
//!
//! * [`Wavelengths`]: the four wavelengths a camera path carries — a hero sampled over
//!   360–830 nm plus three companions rotated by 117.5 nm (pbrt-v4's scheme) — and their pdfs;
//!   [`Wavelengths::terminate_secondary`] for dispersion.
//! * [`cie`]: the CIE 1931 2° colour-matching functions [`cmf`], `∫ȳ` ([`CIE_Y_INTEGRAL`]) and
//!   illuminant [`d65`], embedded from `models/cie/`.
//! * [`to_xyz`]: the per-path Monte Carlo estimate of XYZ from the four lanes' radiance,
//!   normalised so that a constant spectrum 1 has `Y = 1`; [`xyz_to_linear_srgb`] and back.
//! * [`upsample`]: RGB → spectrum (Smits 1999, basis refitted for sRGB/D65): reflectance-type
//!   [`RgbAlbedoSpectrum`] and illuminant-type [`RgbIlluminantSpectrum`], and the per-path
//!   fast path [`LaneBasis`] for textures and environment maps.
//! * [`lanes`]: the renderer's path state in spectral mode — a [`LaneSample`] (8 bytes: the
//!   four wavelengths of [`Wavelengths::sample_visible`]) and the [`LaneTable`] of every
//!   spectrum a path needs at them (RGB upsampling, D65, the final colour).
//!
//! Typical use per camera path:
//!
//! ```
//! use glam::{Vec3, Vec4};
//! use specula::spectrum::{to_xyz, xyz_to_linear_srgb, LaneBasis, Wavelengths};
//!
//! let wl = Wavelengths::sample(0.37); // stratified per pixel sample
//! let lanes = LaneBasis::new(&wl);
//! let kd = lanes.albedo(Vec3::new(0.8, 0.3, 0.1)); // reflectance at the 4 wavelengths
//! let env = lanes.illuminant(Vec3::ONE); // radiance of an RGB (1, 1, 1) sky
//! let radiance: Vec4 = kd * env; // one diffuse bounce, say
//! let rgb = xyz_to_linear_srgb(to_xyz(radiance, &wl)); // accumulate over samples
//! assert!(rgb.is_finite());
//! ```

pub mod cie;
mod color;
pub mod lanes;
mod qp;
pub mod upsample;
mod wavelengths;

pub use cie::{cmf, d65, d65_normalised, spectrum_to_xyz, CIE_Y_INTEGRAL, LAMBDA_MAX, LAMBDA_MIN};
pub use color::{
    linear_srgb_to_xyz, to_xyz, xyz_to_linear_srgb, LINEAR_SRGB_TO_XYZ, XYZ_TO_LINEAR_SRGB,
};
pub use lanes::LaneTable;
pub use upsample::{LaneBasis, RgbAlbedoSpectrum, RgbIlluminantSpectrum};
pub use wavelengths::{visible_pdf, LaneSample, Wavelengths, LANE_SPACING, N_LANES};
