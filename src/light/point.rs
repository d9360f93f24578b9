//! `point`: an isotropic point light.
//!
//! Parameters: `position`; `intensity` (W/sr: an RGB triple, or a luminance with
//! `temperature`). Radiant intensity I arrives at distance d as irradiance I / d² on a surface
//! facing it. A delta light: found by light sampling only.

use super::{Emission, LightSample};
use glam::Vec3;

#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Point {
    pub position: Vec3,
    pub intensity: Emission,
}

/// The unit direction from `p` to a point light at `position`, the distance and its square;
/// `None` where they coincide or are too far apart for f32.
#[inline]
pub(super) fn towards(p: Vec3, position: Vec3) -> Option<(Vec3, f32, f32)> {
    let to = position - p;
    let d2 = to.length_squared();
    if d2 == 0.0 || !d2.is_finite() {
        return None;
    }
    let d = d2.sqrt();
    Some((to / d, d, d2))
}

impl Point {
    /// The light seen from `p`: direction, I / d², distance.
    #[inline]
    pub fn sample_li(&self, p: Vec3) -> Option<LightSample> {
        let (wi, d, d2) = towards(p, self.position)?;
        Some(LightSample {
            wi,
            emission: self.intensity.scaled(1.0 / d2),
            pdf: 1.0,
            distance: d,
        })
    }

    /// Φ = 4π I (luminance).
    pub fn power(&self) -> f32 {
        4.0 * std::f32::consts::PI * self.intensity.luminance()
    }
}
