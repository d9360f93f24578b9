//! Microfacet distributions for rough conductors, dielectrics and plastics, in the local
//! shading frame (z is the macro-surface normal).
//!
//! Parameters:
//! - `distribution`: [`Distribution::Ggx`] (Trowbridge–Reitz) or [`Distribution::Beckmann`];
//! - `alpha_u`, `alpha_v`: roughness along the tangent (x) and the bitangent (y); equal for an
//!   isotropic surface. Validated by the material (finite, > 0); below [`SMOOTH_ALPHA`] a
//!   material is treated as smooth (a delta lobe) instead.
//!
//! Masking is Smith's, shadowing–masking height-correlated:
//! G(wo, wi) = 1 / (1 + Λ(wo) + Λ(wi)). GGX samples the distribution of normals visible from
//! `wo` (Heitz 2018); Beckmann samples D(m) cos θ_m, with the matching pdf.

use glam::{Vec2, Vec3};
use std::f32::consts::PI;

/// Roughness below which a material is smooth: a delta lobe instead of a microfacet one.
pub const SMOOTH_ALPHA: f32 = 1e-4;

/// The shape of the distribution of microfacet normals.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Distribution {
    /// Trowbridge–Reitz (GGX): long tails, visible normals sampled exactly.
    Ggx,
    /// Beckmann: a Gaussian distribution of slopes.
    Beckmann,
}

impl Distribution {
    /// The scene-file names, `ggx` and `beckmann`.
    pub fn from_name(name: &str) -> Option<Self> {
        match name {
            "ggx" => Some(Distribution::Ggx),
            "beckmann" => Some(Distribution::Beckmann),
            _ => None,
        }
    }
}

/// A microfacet distribution with roughness α_u (along x) and α_v (along y).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Microfacet {
    pub distribution: Distribution,
    pub alpha_u: f32,
    pub alpha_v: f32,
}

impl Microfacet {
    pub fn new(distribution: Distribution, alpha_u: f32, alpha_v: f32) -> Self {
        Microfacet {
            distribution,
            alpha_u,
            alpha_v,
        }
    }

    /// The density of microfacet normals, normalised so that ∫ D(m) cos θ_m dω_m = 1:
    /// GGX **D = 1 / (π α_u α_v cos⁴θ (1 + tan²θ (cos²φ/α_u² + sin²φ/α_v²))²)**, Beckmann
    /// **D = exp(−tan²θ (cos²φ/α_u² + sin²φ/α_v²)) / (π α_u α_v cos⁴θ)**; 0 below the horizon.
    pub fn d(&self, m: Vec3) -> f32 {
        let cos2 = m.z * m.z;
        if m.z <= 0.0 {
            return 0.0;
        }
        // tan²θ (cos²φ/α_u² + sin²φ/α_v²) = (x²/α_u² + y²/α_v²) / z².
        let e = (m.x * m.x / (self.alpha_u * self.alpha_u)
            + m.y * m.y / (self.alpha_v * self.alpha_v))
            / cos2;
        let cos4 = cos2 * cos2;
        let norm = PI * self.alpha_u * self.alpha_v * cos4;
        match self.distribution {
            Distribution::Ggx => 1.0 / (norm * (1.0 + e) * (1.0 + e)),
            Distribution::Beckmann => (-e).exp() / norm,
        }
    }

    /// α in the azimuth of `w`: √(α_u² cos²φ + α_v² sin²φ).
    fn alpha_along(&self, w: Vec3) -> f32 {
        let r2 = w.x * w.x + w.y * w.y;
        if r2 <= 0.0 {
            return self.alpha_u;
        }
        ((self.alpha_u * self.alpha_u * w.x * w.x + self.alpha_v * self.alpha_v * w.y * w.y) / r2)
            .sqrt()
    }

    /// Smith's auxiliary function Λ(w): GGX **Λ = (√(1 + α² tan²θ) − 1) / 2**; Beckmann, with
    /// a = 1/(α tan θ), **Λ = (erf(a) − 1)/2 + e^(−a²) / (2a√π)**.
    pub fn lambda(&self, w: Vec3) -> f32 {
        let cos2 = w.z * w.z;
        let sin2 = (1.0 - cos2).max(0.0);
        if sin2 == 0.0 {
            return 0.0;
        }
        if cos2 == 0.0 {
            return f32::INFINITY;
        }
        let alpha = self.alpha_along(w);
        let tan2 = sin2 / cos2;
        match self.distribution {
            Distribution::Ggx => 0.5 * ((1.0 + alpha * alpha * tan2).sqrt() - 1.0),
            Distribution::Beckmann => {
                let a = 1.0 / (alpha * tan2.sqrt());
                let a = a as f64;
                (0.5 * (erf(a) - 1.0) + (-a * a).exp() / (2.0 * a * std::f64::consts::PI.sqrt()))
                    as f32
            }
        }
    }

    /// Smith's masking G₁(w) = 1 / (1 + Λ(w)).
    pub fn g1(&self, w: Vec3) -> f32 {
        1.0 / (1.0 + self.lambda(w))
    }

    /// Height-correlated shadowing–masking **G(wo, wi) = 1 / (1 + Λ(wo) + Λ(wi))**.
    pub fn g(&self, wo: Vec3, wi: Vec3) -> f32 {
        1.0 / (1.0 + self.lambda(wo) + self.lambda(wi))
    }

    /// The density of normals visible from `w` (Heitz 2014):
    /// **D_w(m) = G₁(w) max(0, w·m) D(m) / |cos θ_w|**; it integrates to 1 over m.
    pub fn visible_d(&self, w: Vec3, m: Vec3) -> f32 {
        let cos = w.z.abs();
        if cos == 0.0 {
            return 0.0;
        }
        // The side of the surface `w` is on sees the normals facing it.
        let wm = w.z.signum() * w.dot(m);
        self.g1(w) * wm.max(0.0) * self.d(m) / cos
    }

    /// The solid-angle density of [`sample_normal`](Self::sample_normal)'s normal `m` for `w`.
    pub fn pdf_normal(&self, w: Vec3, m: Vec3) -> f32 {
        match self.distribution {
            Distribution::Ggx => self.visible_d(w, m),
            Distribution::Beckmann => self.d(m) * m.z.max(0.0),
        }
    }

    /// A microfacet normal (upper hemisphere) for the direction `w` (either side; the sample
    /// is for the side `w` is on, mirrored to z > 0): GGX by Heitz 2018's visible-normal
    /// sampling, Beckmann from D(m) cos θ_m.
    pub fn sample_normal(&self, w: Vec3, u: Vec2) -> Vec3 {
        match self.distribution {
            Distribution::Ggx => {
                let w = if w.z < 0.0 { -w } else { w };
                sample_ggx_visible(w, self.alpha_u, self.alpha_v, u)
            }
            Distribution::Beckmann => {
                // tan²θ = −α² ln(1 − u₁) along the azimuth φ drawn for the elliptical slopes.
                let phi = 2.0 * PI * u.y;
                let (s, c) = phi.sin_cos();
                // Slopes (α_u c, α_v s)·√(−ln(1 − u₁)), the anisotropic Gaussian's inverse CDF.
                let r = (-(1.0 - u.x).max(f32::MIN_POSITIVE).ln()).sqrt();
                let (sx, sy) = (self.alpha_u * c * r, self.alpha_v * s * r);
                Vec3::new(-sx, -sy, 1.0).normalize()
            }
        }
    }
}

/// Heitz 2018, "Sampling the GGX distribution of visible normals": stretch `w` (z > 0) to
/// the unit-roughness configuration, sample the projected hemisphere, unstretch.
fn sample_ggx_visible(w: Vec3, alpha_u: f32, alpha_v: f32, u: Vec2) -> Vec3 {
    let wh = Vec3::new(alpha_u * w.x, alpha_v * w.y, w.z).normalize();
    let len2 = wh.x * wh.x + wh.y * wh.y;
    let t1 = if len2 > 0.0 {
        Vec3::new(-wh.y, wh.x, 0.0) / len2.sqrt()
    } else {
        Vec3::X
    };
    let t2 = wh.cross(t1);
    let r = u.x.sqrt();
    let phi = 2.0 * PI * u.y;
    let (s, c) = phi.sin_cos();
    let p1 = r * c;
    let mut p2 = r * s;
    let blend = 0.5 * (1.0 + wh.z);
    p2 = (1.0 - blend) * (1.0 - p1 * p1).max(0.0).sqrt() + blend * p2;
    let p3 = (1.0 - p1 * p1 - p2 * p2).max(0.0).sqrt();
    let nh = p1 * t1 + p2 * t2 + p3 * wh;
    Vec3::new(alpha_u * nh.x, alpha_v * nh.y, nh.z.max(1e-6)).normalize()
}

/// The error function, |error| < 1.2·10⁻⁷ (Numerical Recipes' erfc by Chebyshev fit, written
/// for specula): erf(x) = 1 − t·exp(−x² + P(t)) with t = 1/(1 + |x|/2).
pub fn erf(x: f64) -> f64 {
    let z = x.abs();
    let t = 1.0 / (1.0 + 0.5 * z);
    const C: [f64; 10] = [
        -1.265_512_23,
        1.000_023_68,
        0.374_091_96,
        0.096_784_18,
        -0.186_288_06,
        0.278_868_07,
        -1.135_203_98,
        1.488_515_87,
        -0.822_152_23,
        0.170_872_77,
    ];
    let mut p = 0.0;
    for &c in C.iter().rev() {
        p = p * t + c;
    }
    let erfc = t * (-z * z + p).exp();
    if x >= 0.0 {
        1.0 - erfc
    } else {
        erfc - 1.0
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn erf_matches_known_values() {
        for (x, want) in [
            (0.0, 0.0),
            (0.5, 0.520_499_877_8),
            (1.0, 0.842_700_792_9),
            (2.0, 0.995_322_265),
            (-1.0, -0.842_700_792_9),
        ] {
            assert!(
                (erf(x) - want).abs() < 2e-7,
                "erf({x}) = {} != {want}",
                erf(x)
            );
        }
    }
}
