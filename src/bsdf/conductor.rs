//! Conductors, smooth and rough (Mitsuba's `conductor` and `roughconductor`).
//!
//! Parameters:
//! - `eta`, `kappa`: the metal's complex index η + iκ relative to the outside medium, per lane
//!   (from MPML, per wavelength in spectral mode);
//! - `tint`: a factor on the reflectance per lane (Mitsuba's `specular_reflectance`, 1 for a
//!   measured metal);
//! - `microfacet`: `None` for a mirror-smooth metal, else its distribution and roughness.
//!
//! Smooth: a delta reflection with weight F(cos θ_o)·tint. Rough (Cook–Torrance with Smith's
//! height-correlated G): **f = D(m) G(wo, wi) F(wo·m) / (4 cos θ_o cos θ_i)**, m the half
//! vector; sampled through the microfacet normal (visible normals for GGX). One-sided: the
//! back side is black (use the two-sided adapter).

use glam::{Vec2, Vec3, Vec4};

use super::microfacet::Microfacet;
use super::{reflect_about, reflect_z, BsdfSample, Lobe};
use crate::optics::fresnel_conductor;

#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Conductor {
    pub eta: Vec4,
    pub kappa: Vec4,
    pub tint: Vec4,
    pub microfacet: Option<Microfacet>,
}

impl Conductor {
    pub fn new(eta: Vec4, kappa: Vec4, tint: Vec4, microfacet: Option<Microfacet>) -> Self {
        Conductor {
            eta,
            kappa,
            tint,
            microfacet,
        }
    }

    #[inline]
    pub fn lobes(&self) -> Lobe {
        match self.microfacet {
            None => Lobe::REFLECTION | Lobe::SPECULAR,
            Some(_) => Lobe::REFLECTION | Lobe::GLOSSY,
        }
    }

    #[inline]
    fn fresnel(&self, cos: f32) -> Vec4 {
        fresnel_conductor(cos, self.eta, self.kappa) * self.tint
    }

    #[inline]
    pub fn sample(&self, wo: Vec3, u: Vec2) -> Option<BsdfSample> {
        if wo.z <= 0.0 {
            return None;
        }
        let Some(mf) = self.microfacet else {
            return Some(BsdfSample {
                weight: self.fresnel(wo.z),
                wi: reflect_z(wo),
                pdf: 1.0,
                lobe: Lobe::REFLECTION | Lobe::SPECULAR,
                eta: 1.0,
            });
        };
        let m = mf.sample_normal(wo, u);
        let wi = reflect_about(wo, m);
        if wi.z <= 0.0 {
            return None;
        }
        let pdf = mf.pdf_reflection(wo, m);
        if pdf.is_nan() || pdf <= 0.0 || pdf.is_infinite() {
            return None;
        }
        let f = self.glossy(&mf, wo, wi, m);
        Some(BsdfSample {
            weight: f * wi.z / pdf,
            wi,
            pdf,
            lobe: Lobe::REFLECTION | Lobe::GLOSSY,
            eta: 1.0,
        })
    }

    /// D G F / (4 cos θ_o cos θ_i) at the half vector `m`.
    fn glossy(&self, mf: &Microfacet, wo: Vec3, wi: Vec3, m: Vec3) -> Vec4 {
        let d = mf.d(m);
        let g = mf.g(wo, wi);
        self.fresnel(wo.dot(m)) * (d * g / (4.0 * wo.z * wi.z))
    }

    pub fn eval(&self, wo: Vec3, wi: Vec3) -> Vec4 {
        let Some(mf) = self.microfacet else {
            return Vec4::ZERO;
        };
        if wo.z <= 0.0 || wi.z <= 0.0 {
            return Vec4::ZERO;
        }
        let m = (wo + wi).normalize();
        self.glossy(&mf, wo, wi, m)
    }

    /// D_wo(m) / (4 |wo·m|), the half vector's density moved to wi.
    pub fn pdf(&self, wo: Vec3, wi: Vec3) -> f32 {
        let Some(mf) = self.microfacet else {
            return 0.0;
        };
        if wo.z <= 0.0 || wi.z <= 0.0 {
            return 0.0;
        }
        let m = (wo + wi).normalize();
        mf.pdf_reflection(wo, m)
    }
}
