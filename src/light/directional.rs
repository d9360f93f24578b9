//! `directional`: light from infinitely far away in one direction (a sun), optionally from a
//! disc of a given angular size.
//!
//! Parameters: `direction` (towards the light); `irradiance` (on a surface facing it: an RGB
//! triple, or a luminance with `temperature`); `angle` (the disc's half-angle in degrees,
//! default 0: a delta light). A disc of half-angle θ and uniform radiance L gives a facing
//! surface E = π L sin²θ; it is sampled uniformly in its cone and can be hit by escaping
//! paths.

use super::{Emission, LightSample};
use crate::bsdf::Frame;
use crate::sampling::{uniform_cone, uniform_cone_pdf};
use glam::{Vec2, Vec3};

#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Directional {
    /// Unit direction towards the light.
    pub direction: Vec3,
    pub irradiance: Emission,
    /// 1 − cos of the half-angle, exactly (0: a delta light).
    pub one_minus_cos: f32,
}

impl Directional {
    /// Whether the light is a single direction.
    #[inline]
    pub fn is_delta(&self) -> bool {
        self.one_minus_cos <= 0.0
    }

    /// The disc's radiance L = E / (π sin²θ) (for a disc light).
    #[inline]
    pub fn radiance(&self) -> Emission {
        let c = self.one_minus_cos;
        let sin2 = (c * (2.0 - c)).max(f32::MIN_POSITIVE);
        self.irradiance.scaled(1.0 / (std::f32::consts::PI * sin2))
    }

    /// Whether a world direction (unit, to f32's rounding) lies within the disc.
    ///
    /// By 1 − cos θ = |dir − axis|² / 2 rather than cos θ ≥ cos θ_max: for a small disc cos θ
    /// is within a few ulps of 1 (the sun's 0.27° is 1.1·10⁻⁵ from it), so the rounding of
    /// the cosine, and of a direction's length, would move the disc's edge by a per cent of
    /// its solid angle; the difference vector keeps its relative precision.
    #[inline]
    pub fn contains(&self, dir: Vec3) -> bool {
        !self.is_delta() && 0.5 * (dir - self.direction).length_squared() <= self.one_minus_cos
    }

    /// The light seen from anywhere: its direction and E (delta), or a uniform direction in
    /// the disc's cone and L.
    #[inline]
    pub fn sample_li(&self, u: Vec2) -> Option<LightSample> {
        if self.is_delta() {
            return Some(LightSample {
                wi: self.direction,
                emission: self.irradiance,
                pdf: 1.0,
                distance: f32::INFINITY,
            });
        }
        let local = uniform_cone(self.one_minus_cos, u.x, u.y);
        let wi = Frame::from_normal(self.direction)
            .to_world(local)
            .normalize();
        Some(LightSample {
            wi,
            emission: self.radiance(),
            pdf: uniform_cone_pdf(self.one_minus_cos),
            distance: f32::INFINITY,
        })
    }

    /// The solid-angle density of [`sample_li`](Self::sample_li) for `wi` (a disc light).
    #[inline]
    pub fn pdf_li(&self, wi: Vec3) -> f32 {
        if self.contains(wi) {
            uniform_cone_pdf(self.one_minus_cos)
        } else {
            0.0
        }
    }

    /// Φ = π R² E over a disc of the scene's radius R.
    pub fn power(&self, scene_radius: f32) -> f32 {
        std::f32::consts::PI * scene_radius * scene_radius * self.irradiance.luminance()
    }
}
