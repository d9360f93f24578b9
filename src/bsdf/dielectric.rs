//! Dielectric interfaces, smooth and rough (Mitsuba's `dielectric` and `roughdielectric`).
//!
//! Parameters:
//! - `eta`: the relative index η = η_inside / η_outside per lane (dispersion: lanes differ);
//!   the normal points to the outside;
//! - `hero`: the lane whose Fresnel term chooses between reflection and refraction and whose
//!   η bends the refracted direction;
//! - `reflect_tint`, `transmit_tint`: factors on the two lobes (Mitsuba's
//!   `specular_reflectance`, `specular_transmittance`; 1 for a physical interface);
//! - `microfacet`: `None` for a smooth interface, else its distribution and roughness.
//!
//! Smooth: reflect with probability R (the hero's Fresnel reflectance), weight F·tint/R, or
//! refract with probability 1 − R, weight (1 − F)·tint / (η'² (1 − R)), η' = η_t/η_i: the
//! course's L = R L_r + (η_i/η_t)² (1 − R) L_t as an estimator. Rough (Walter et al. 2007):
//! - reflection **f_r = D G F / (4 |cos θ_o cos θ_i|)** at the half vector m ∝ wo + wi;
//! - refraction **f_t = D G (1 − F) |wi·m| |wo·m| / (|cos θ_o cos θ_i| (wi·m + wo·m/η')²) / η'²**
//!   at m ∝ wo + η' wi;
//!
//! sampled through the microfacet normal, then reflection or refraction by the hero's F.

use glam::{Vec2, Vec3, Vec4};

use super::microfacet::Microfacet;
use super::{
    fresnel_dielectric, reflect_about, reflect_z, refract_about, same_hemisphere, BsdfSample, Lobe,
};

#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Dielectric {
    pub eta: Vec4,
    pub hero: usize,
    pub reflect_tint: Vec4,
    pub transmit_tint: Vec4,
    pub microfacet: Option<Microfacet>,
}

impl Dielectric {
    /// A physical interface (tints 1) of relative index `eta`, the hero lane 0.
    pub fn new(eta: Vec4, microfacet: Option<Microfacet>) -> Self {
        Dielectric {
            eta,
            hero: 0,
            reflect_tint: Vec4::ONE,
            transmit_tint: Vec4::ONE,
            microfacet,
        }
    }

    #[inline]
    pub fn lobes(&self) -> Lobe {
        let kind = if self.microfacet.is_some() {
            Lobe::GLOSSY
        } else {
            Lobe::SPECULAR
        };
        Lobe::REFLECTION | Lobe::TRANSMISSION | kind
    }

    /// Whether the lanes' indices differ: then only the hero's refraction is exact.
    pub fn is_dispersive(&self) -> bool {
        self.eta != Vec4::splat(self.eta[self.hero])
    }

    /// η' = η_t/η_i per lane for a path arriving from the side of `wo`.
    #[inline]
    fn eta_along(&self, outside: bool) -> Vec4 {
        if outside {
            self.eta
        } else {
            Vec4::ONE / self.eta
        }
    }

    #[inline]
    pub fn sample(&self, wo: Vec3, u_lobe: f32, u: Vec2) -> Option<BsdfSample> {
        if wo.z == 0.0 {
            return None;
        }
        match self.microfacet {
            None => self.sample_smooth(wo, u_lobe),
            Some(mf) => self.sample_rough(&mf, wo, u_lobe, u),
        }
    }

    #[inline]
    fn sample_smooth(&self, wo: Vec3, u_lobe: f32) -> Option<BsdfSample> {
        let outside = wo.z > 0.0;
        let refracted = refract_about(wo, Vec3::Z, self.eta[self.hero]);
        // Where the hero cannot refract (total internal reflection by its Snell's law, even
        // where rounding leaves its F a little below 1), every lane reflects all.
        let f = match refracted {
            Some(_) => fresnel_dielectric(wo.z.abs(), outside, self.eta),
            None => Vec4::ONE,
        };
        let r = f[self.hero];
        let Some((wi, eta)) = refracted.filter(|_| u_lobe >= r && r < 1.0) else {
            return Some(BsdfSample {
                weight: f * self.reflect_tint / r,
                wi: reflect_z(wo),
                pdf: r,
                lobe: Lobe::REFLECTION | Lobe::SPECULAR,
                eta: 1.0,
            });
        };
        let etap = self.eta_along(outside);
        Some(BsdfSample {
            weight: (Vec4::ONE - f) * self.transmit_tint / (etap * etap * (1.0 - r)),
            wi,
            pdf: 1.0 - r,
            lobe: Lobe::TRANSMISSION | Lobe::SPECULAR,
            eta,
        })
    }

    /// Both lobes of a smooth interface with their full weights: reflection F·tint, and
    /// (unless the hero is totally reflected) refraction (1 − F)·tint / η'², η' = η_t/η_i.
    #[inline]
    pub fn branches(&self, wo: Vec3) -> [Option<BsdfSample>; 2] {
        if wo.z == 0.0 {
            return [None, None];
        }
        let outside = wo.z > 0.0;
        let f = fresnel_dielectric(wo.z.abs(), outside, self.eta);
        let refracted = refract_about(wo, Vec3::Z, self.eta[self.hero]);
        // Where the hero cannot refract, neither can a lane: all of it is reflected.
        let r = if refracted.is_none() { Vec4::ONE } else { f };
        let reflection = BsdfSample {
            weight: r * self.reflect_tint,
            wi: reflect_z(wo),
            pdf: 1.0,
            lobe: Lobe::REFLECTION | Lobe::SPECULAR,
            eta: 1.0,
        };
        let refraction = refracted.map(|(wi, eta)| {
            let etap = self.eta_along(outside);
            BsdfSample {
                weight: (Vec4::ONE - f) * self.transmit_tint / (etap * etap),
                wi,
                pdf: 1.0,
                lobe: Lobe::TRANSMISSION | Lobe::SPECULAR,
                eta,
            }
        });
        [Some(reflection), refraction]
    }

    fn sample_rough(&self, mf: &Microfacet, wo: Vec3, u_lobe: f32, u: Vec2) -> Option<BsdfSample> {
        let m = mf.sample_normal(wo, u);
        let wo_m = wo.dot(m);
        if wo_m * wo.z <= 0.0 {
            return None;
        }
        let outside = wo.z > 0.0;
        let f = fresnel_dielectric(wo_m.abs(), outside, self.eta);
        let r = f[self.hero];
        let (wi, eta, pdf, value) = if u_lobe < r || r >= 1.0 {
            let wi = reflect_about(wo, m);
            if !same_hemisphere(wo, wi) {
                return None;
            }
            let pdf = mf.pdf_reflection(wo, m) * r;
            let value = self.reflection(mf, wo, wi, m, f);
            (wi, 1.0, pdf, value)
        } else {
            let (wi, eta) = refract_about(wo, m, self.eta[self.hero])?;
            if same_hemisphere(wo, wi) || wi.z == 0.0 {
                return None;
            }
            let denom = (wi.dot(m) + wo_m / eta).powi(2);
            let pdf = mf.pdf_normal(wo, m) * wi.dot(m).abs() / denom * (1.0 - r);
            let value = self.transmission(mf, wo, wi, m, f, denom);
            (wi, eta, pdf, value)
        };
        if pdf.is_nan() || pdf <= 0.0 || pdf.is_infinite() {
            return None;
        }
        let lobe = if eta == 1.0 && same_hemisphere(wo, wi) {
            Lobe::REFLECTION | Lobe::GLOSSY
        } else {
            Lobe::TRANSMISSION | Lobe::GLOSSY
        };
        Some(BsdfSample {
            weight: value * wi.z.abs() / pdf,
            wi,
            pdf,
            lobe,
            eta,
        })
    }

    /// D G F / (4 |cos θ_o cos θ_i|) · tint.
    fn reflection(&self, mf: &Microfacet, wo: Vec3, wi: Vec3, m: Vec3, f: Vec4) -> Vec4 {
        let scale = mf.d(m) * mf.g(wo, wi) / (4.0 * (wo.z * wi.z).abs());
        f * self.reflect_tint * scale
    }

    /// D G (1 − F) |wi·m| |wo·m| / (|cos θ_o cos θ_i| denom) / η'² · tint: `denom` holds the
    /// hero's η' (the geometry), the radiance scale each lane's.
    fn transmission(
        &self,
        mf: &Microfacet,
        wo: Vec3,
        wi: Vec3,
        m: Vec3,
        f: Vec4,
        denom: f32,
    ) -> Vec4 {
        let geometric =
            mf.d(m) * mf.g(wo, wi) * (wi.dot(m) * wo.dot(m)).abs() / ((wo.z * wi.z).abs() * denom);
        let etap = self.eta_along(wo.z > 0.0);
        (Vec4::ONE - f) * self.transmit_tint * geometric / (etap * etap)
    }

    /// The half vector of a rough interface for `wo`, `wi` (facing +z), its η' and whether
    /// the pair is a reflection; `None` where no facet connects them.
    fn half_vector(&self, wo: Vec3, wi: Vec3) -> Option<(Vec3, f32, bool)> {
        if wo.z == 0.0 || wi.z == 0.0 {
            return None;
        }
        let reflect = same_hemisphere(wo, wi);
        let eta = if reflect {
            1.0
        } else if wo.z > 0.0 {
            self.eta[self.hero]
        } else {
            1.0 / self.eta[self.hero]
        };
        let m = wi * eta + wo;
        if m.length_squared() == 0.0 {
            return None;
        }
        let mut m = m.normalize();
        if m.z < 0.0 {
            m = -m;
        }
        // Facets seen from behind by either direction carry nothing.
        if m.dot(wi) * wi.z < 0.0 || m.dot(wo) * wo.z < 0.0 {
            return None;
        }
        Some((m, eta, reflect))
    }

    pub fn eval(&self, wo: Vec3, wi: Vec3) -> Vec4 {
        let Some(mf) = self.microfacet else {
            return Vec4::ZERO;
        };
        let Some((m, eta, reflect)) = self.half_vector(wo, wi) else {
            return Vec4::ZERO;
        };
        let f = fresnel_dielectric(wo.dot(m).abs(), wo.z > 0.0, self.eta);
        if reflect {
            self.reflection(&mf, wo, wi, m, f)
        } else {
            let denom = (wi.dot(m) + wo.dot(m) / eta).powi(2);
            self.transmission(&mf, wo, wi, m, f, denom)
        }
    }

    pub fn pdf(&self, wo: Vec3, wi: Vec3) -> f32 {
        let Some(mf) = self.microfacet else {
            return 0.0;
        };
        let Some((m, eta, reflect)) = self.half_vector(wo, wi) else {
            return 0.0;
        };
        let r = fresnel_dielectric(wo.dot(m).abs(), wo.z > 0.0, self.eta)[self.hero];
        if reflect {
            mf.pdf_reflection(wo, m) * r
        } else {
            let denom = (wi.dot(m) + wo.dot(m) / eta).powi(2);
            mf.pdf_normal(wo, m) * wi.dot(m).abs() / denom * (1.0 - r)
        }
    }
}
