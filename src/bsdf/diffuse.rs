//! Lambertian reflection (Mitsuba's `diffuse`).
//!
//! Parameters: `reflectance` ρ per lane, in [0, 1] (validated by the material).
//! f = ρ/π on the front side, 0 elsewhere; sampled ∝ cos θ (pdf cos θ/π), weight ρ.

use glam::{Vec2, Vec3, Vec4};
use std::f32::consts::FRAC_1_PI;

use super::{BsdfSample, Lobe};

#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Diffuse {
    pub reflectance: Vec4,
}

impl Diffuse {
    pub fn new(reflectance: Vec4) -> Self {
        Diffuse { reflectance }
    }

    #[inline]
    pub fn sample(&self, wo: Vec3, u: Vec2) -> Option<BsdfSample> {
        if wo.z <= 0.0 {
            return None;
        }
        let wi = crate::sampling::cosine_hemisphere(Vec3::Z, u.x, u.y);
        let pdf = wi.z * FRAC_1_PI;
        (pdf > 0.0).then_some(BsdfSample {
            weight: self.reflectance,
            wi,
            pdf,
            lobe: Lobe::REFLECTION | Lobe::DIFFUSE,
            eta: 1.0,
        })
    }

    /// **f = ρ/π** where both directions are in front.
    #[inline]
    pub fn eval(&self, wo: Vec3, wi: Vec3) -> Vec4 {
        if wo.z <= 0.0 || wi.z <= 0.0 {
            return Vec4::ZERO;
        }
        self.reflectance * FRAC_1_PI
    }

    /// **pdf = cos θ_i / π** in front.
    pub fn pdf(&self, wo: Vec3, wi: Vec3) -> f32 {
        if wo.z <= 0.0 || wi.z <= 0.0 {
            return 0.0;
        }
        wi.z * FRAC_1_PI
    }
}
