//! Plastics, smooth and rough (Mitsuba's `plastic` and `roughplastic`): a dielectric coating
//! over a diffuse base, with the light that bounces between the two.
//!
//! Parameters:
//! - `diffuse` ρ per lane, the base's reflectance in [0, 1];
//! - `specular_tint` per lane, a factor on the coating's reflection (1 for a physical one);
//! - the coating ([`Coating`], built once per material): its index η relative to the
//!   outside, its roughness (`None`: smooth), and the tables that depend only on them;
//! - `nonlinear`: Mitsuba's switch for the colour shift of the internal interreflections.
//!
//! The coating reflects like a dielectric: a delta lobe F(θ_o) when smooth, the rough
//! dielectric's reflection D G F / (4 cos θ_o cos θ_i) when rough. What it transmits scatters
//! in the base, and part of it comes back from the coating's inside (the internal diffuse
//! reflectance F_int, all orders summed):
//! **f_d = ρ' (1 − E(θ_o)) (1 − E(θ_i)) / (π η²)**, with ρ' = ρ / (1 − F_int) (or
//! ρ / (1 − ρ F_int) when `nonlinear`), E the coating's directional reflectance (the
//! Fresnel F for a smooth coating; the rough reflection's albedo, tabulated, for a rough one).
//!
//! Sampling picks the coating with probability ∝ E(θ_o)·w_s against (1 − E(θ_o))(1 − w_s),
//! w_s = mean(tint) / (mean(tint) + mean(ρ)), as Mitsuba does; the base by cosine weighting.

use glam::{Vec2, Vec3, Vec4};
use std::f32::consts::FRAC_1_PI;

use super::microfacet::Microfacet;
use super::{reflect_about, reflect_z, BsdfSample, Lobe};

/// Points of the coating's directional-reflectance table over cos θ ∈ [0, 1].
const TABLE: usize = 16;

/// What a plastic's coating is: index, roughness and the integrals that follow from them.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Coating {
    pub eta: f32,
    pub microfacet: Option<Microfacet>,
    /// E(μ) at μ = k/(TABLE − 1), from outside.
    reflectance: [f32; TABLE],
    /// The internal diffuse reflectance F_int = 2 ∫ E_inside(μ) μ dμ.
    internal: f32,
}

impl Coating {
    /// The coating of index `eta` (> 0, ≠ 1 for a visible coat) and roughness `microfacet`.
    /// Integrates its reflectance numerically: call once per material, not per hit.
    pub fn new(eta: f32, microfacet: Option<Microfacet>) -> Self {
        let reflectance = std::array::from_fn(|k| {
            directional_reflectance(eta, microfacet, k as f32 / (TABLE - 1) as f32)
        });
        // F_int by the midpoint rule in μ from the inside (1/η; total reflection past the
        // critical angle).
        let n = 256;
        let internal = (0..n)
            .map(|k| {
                let mu = (k as f32 + 0.5) / n as f32;
                directional_reflectance(1.0 / eta, microfacet, mu) * 2.0 * mu / n as f32
            })
            .sum::<f32>();
        Coating {
            eta,
            microfacet,
            reflectance,
            internal,
        }
    }

    /// E(cos θ) from outside: the share of light the coating reflects, the rest reaching the
    /// base.
    pub fn reflectance(&self, cos: f32) -> f32 {
        if self.microfacet.is_none() {
            return fresnel(cos, self.eta);
        }
        let x = cos.clamp(0.0, 1.0) * (TABLE - 1) as f32;
        let k = (x as usize).min(TABLE - 2);
        let t = x - k as f32;
        self.reflectance[k] * (1.0 - t) + self.reflectance[k + 1] * t
    }

    /// The internal diffuse reflectance F_int.
    pub fn internal_reflectance(&self) -> f32 {
        self.internal
    }
}

/// The unpolarised Fresnel reflectance of the coating seen from outside at cos θ.
fn fresnel(cos: f32, eta: f32) -> f32 {
    crate::optics::fresnel_dielectric(cos.clamp(0.0, 1.0) as f64, 1.0, eta as f64).r as f32
}

/// The albedo of a coating's reflection lobe for cos θ_o = `mu` (from the side whose relative
/// index is `eta`): F for a smooth one; for a rough one ∫ D G F / (4 cos θ_o) dω_i, by
/// stratified sampling of the microfacet normal.
fn directional_reflectance(eta: f32, microfacet: Option<Microfacet>, mu: f32) -> f32 {
    let Some(mf) = microfacet else {
        return fresnel(mu, eta);
    };
    let mu = mu.max(1e-3);
    let wo = Vec3::new((1.0 - mu * mu).max(0.0).sqrt(), 0.0, mu);
    let n = 48;
    let mut sum = 0.0;
    for i in 0..n {
        for j in 0..n {
            let u = Vec2::new((i as f32 + 0.5) / n as f32, (j as f32 + 0.5) / n as f32);
            let m = mf.sample_normal(wo, u);
            let wi = reflect_about(wo, m);
            let pdf = mf.pdf_reflection(wo, m);
            if wi.z <= 0.0 || pdf <= 0.0 || !pdf.is_finite() {
                continue;
            }
            let f = mf.d(m) * mf.g(wo, wi) * fresnel(wo.dot(m), eta) / (4.0 * wo.z * wi.z);
            sum += f * wi.z / pdf;
        }
    }
    (sum / (n * n) as f32).min(1.0)
}

#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Plastic {
    pub diffuse: Vec4,
    pub specular_tint: Vec4,
    pub coating: Coating,
    pub nonlinear: bool,
}

impl Plastic {
    pub fn new(diffuse: Vec4, specular_tint: Vec4, coating: Coating, nonlinear: bool) -> Self {
        Plastic {
            diffuse,
            specular_tint,
            coating,
            nonlinear,
        }
    }

    pub fn lobes(&self) -> Lobe {
        let coat = if self.coating.microfacet.is_some() {
            Lobe::GLOSSY
        } else {
            Lobe::SPECULAR
        };
        Lobe::REFLECTION | Lobe::DIFFUSE | coat
    }

    /// w_s = mean(tint) / (mean(tint) + mean(ρ)) over the first three lanes.
    fn specular_weight(&self) -> f32 {
        let mean = |v: Vec4| (v.x + v.y + v.z) / 3.0;
        let (s, d) = (mean(self.specular_tint), mean(self.diffuse));
        if s + d > 0.0 {
            s / (s + d)
        } else {
            0.5
        }
    }

    /// The probability of sampling the coating for cos θ_o.
    fn coating_probability(&self, cos_o: f32) -> f32 {
        let e = self.coating.reflectance(cos_o);
        let ws = self.specular_weight();
        let (ps, pd) = (e * ws, (1.0 - e) * (1.0 - ws));
        if ps + pd > 0.0 {
            ps / (ps + pd)
        } else {
            0.0
        }
    }

    /// ρ' = ρ / (1 − F_int), or ρ / (1 − ρ F_int) when nonlinear.
    fn base(&self) -> Vec4 {
        let f = self.coating.internal_reflectance();
        if self.nonlinear {
            self.diffuse / (Vec4::ONE - self.diffuse * f)
        } else {
            self.diffuse / (1.0 - f)
        }
    }

    /// f_d = ρ' (1 − E(θ_o)) (1 − E(θ_i)) / (π η²).
    fn diffuse_value(&self, wo: Vec3, wi: Vec3) -> Vec4 {
        let c = &self.coating;
        let t = (1.0 - c.reflectance(wo.z)) * (1.0 - c.reflectance(wi.z));
        self.base() * (t * FRAC_1_PI / (c.eta * c.eta))
    }

    fn coat_value(&self, mf: &Microfacet, wo: Vec3, wi: Vec3, m: Vec3) -> Vec4 {
        let f = fresnel(wo.dot(m), self.coating.eta);
        self.specular_tint * (mf.d(m) * mf.g(wo, wi) * f / (4.0 * wo.z * wi.z))
    }

    pub fn sample(&self, wo: Vec3, u_lobe: f32, u: Vec2) -> Option<BsdfSample> {
        if wo.z <= 0.0 {
            return None;
        }
        let ps = self.coating_probability(wo.z);
        if u_lobe < ps {
            let Some(mf) = self.coating.microfacet else {
                let f = fresnel(wo.z, self.coating.eta);
                return Some(BsdfSample {
                    weight: self.specular_tint * (f / ps),
                    wi: reflect_z(wo),
                    pdf: ps,
                    lobe: Lobe::REFLECTION | Lobe::SPECULAR,
                    eta: 1.0,
                });
            };
            let m = mf.sample_normal(wo, u);
            let wi = reflect_about(wo, m);
            if wi.z <= 0.0 {
                return None;
            }
            return self.glossy_sample(wo, wi, Lobe::REFLECTION | Lobe::GLOSSY);
        }
        let wi = crate::sampling::cosine_hemisphere(Vec3::Z, u.x, u.y);
        if wi.z <= 0.0 {
            return None;
        }
        if self.coating.microfacet.is_some() {
            return self.glossy_sample(wo, wi, Lobe::REFLECTION | Lobe::DIFFUSE);
        }
        let pdf = (1.0 - ps) * wi.z * FRAC_1_PI;
        Some(BsdfSample {
            weight: self.diffuse_value(wo, wi) * wi.z / pdf,
            wi,
            pdf,
            lobe: Lobe::REFLECTION | Lobe::DIFFUSE,
            eta: 1.0,
        })
    }

    /// A sample of a rough plastic: both lobes have densities, so the weight is the whole
    /// f over the whole pdf (the one-sample MIS of the two lobes).
    fn glossy_sample(&self, wo: Vec3, wi: Vec3, lobe: Lobe) -> Option<BsdfSample> {
        let pdf = self.pdf(wo, wi);
        if pdf.is_nan() || pdf <= 0.0 || pdf.is_infinite() {
            return None;
        }
        Some(BsdfSample {
            weight: self.eval(wo, wi) * wi.z / pdf,
            wi,
            pdf,
            lobe,
            eta: 1.0,
        })
    }

    pub fn eval(&self, wo: Vec3, wi: Vec3) -> Vec4 {
        if wo.z <= 0.0 || wi.z <= 0.0 {
            return Vec4::ZERO;
        }
        let mut f = self.diffuse_value(wo, wi);
        if let Some(mf) = self.coating.microfacet {
            let m = (wo + wi).normalize();
            f += self.coat_value(&mf, wo, wi, m);
        }
        f
    }

    pub fn pdf(&self, wo: Vec3, wi: Vec3) -> f32 {
        if wo.z <= 0.0 || wi.z <= 0.0 {
            return 0.0;
        }
        let ps = self.coating_probability(wo.z);
        let mut pdf = (1.0 - ps) * wi.z * FRAC_1_PI;
        if let Some(mf) = self.coating.microfacet {
            let m = (wo + wi).normalize();
            pdf += ps * mf.pdf_reflection(wo, m);
        }
        pdf
    }
}
