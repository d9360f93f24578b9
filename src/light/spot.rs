//! `spot`: a point light emitting into a cone, with Mitsuba's falloff.
//!
//! Parameters: `position`, `target` (the cone's axis points from the position to it);
//! `intensity` (W/sr on the axis); `cutoff_angle` (half-angle of the cone in degrees, default
//! 20); `beam_width` (half-angle of full intensity, default ¾ of the cutoff). Between the beam
//! width and the cutoff the intensity falls linearly in the angle to 0, as Mitsuba 3's `spot`.

use super::{Emission, LightSample};
use glam::Vec3;

#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Spot {
    pub position: Vec3,
    /// Unit axis of the cone.
    pub axis: Vec3,
    pub intensity: Emission,
    /// Half-angles in radians: the cutoff, and the beam of full intensity (≤ the cutoff).
    pub cutoff: f32,
    pub beam: f32,
}

impl Spot {
    /// The falloff at cos θ from the axis: 1 within the beam, (θ_cut − θ)/(θ_cut − θ_beam)
    /// between the beam and the cutoff, 0 beyond.
    #[inline]
    pub fn falloff(&self, cos_theta: f32) -> f32 {
        if cos_theta <= self.cutoff.cos() {
            return 0.0;
        }
        if cos_theta >= self.beam.cos() {
            return 1.0;
        }
        let theta = cos_theta.clamp(-1.0, 1.0).acos();
        ((self.cutoff - theta) / (self.cutoff - self.beam)).clamp(0.0, 1.0)
    }

    /// The light seen from `p`: I·falloff / d².
    #[inline]
    pub fn sample_li(&self, p: Vec3) -> Option<LightSample> {
        let (wi, d, d2) = super::point::towards(p, self.position)?;
        let f = self.falloff(-wi.dot(self.axis));
        if f == 0.0 {
            return None;
        }
        Some(LightSample {
            wi,
            emission: self.intensity.scaled(f / d2),
            pdf: 1.0,
            distance: d,
        })
    }

    /// Φ = 2π I ∫ falloff d(cos θ), with the falloff's ramp taken as linear in cos θ:
    /// 2π I (1 − (cos θ_beam + cos θ_cut) / 2).
    pub fn power(&self) -> f32 {
        let c = (self.beam.cos() + self.cutoff.cos()) / 2.0;
        std::f32::consts::TAU * self.intensity.luminance() * (1.0 - c)
    }
}
