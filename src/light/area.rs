//! `area`: emitting surfaces — the triangles of emitting meshes and quads, and spheres.
//!
//! Parameters (of the emission on a shape, or of an `area` light's own shape): `radiance` (an
//! RGB triple, or a luminance with `temperature`); `two_sided` (default false: the surface
//! emits on the side its geometric normal points to). Triangles are sampled uniformly by area
//! (a quad is its two triangles); a sphere seen from outside by the solid angle of its visible
//! cap (uniform in the cone it subtends), from inside by area.

use super::{Emission, LightSample};
use crate::bsdf::Frame;
use crate::sampling::{
    one_minus_cos, uniform_cone, uniform_cone_pdf, uniform_sphere, uniform_triangle,
};
use glam::{Vec2, Vec3};

/// Solid-angle density of a point sampled by area density 1/A, seen at distance d under
/// cos θ_l from the light's normal: d² / (A |cos θ_l|).
#[inline]
pub fn area_to_solid_angle(d2: f32, cos_light: f32, area: f32) -> f32 {
    d2 / (area * cos_light.abs())
}

/// One emitting triangle.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Triangle {
    pub p0: Vec3,
    pub e1: Vec3,
    pub e2: Vec3,
    /// Unit normal of the emitting side (or of the front, for a two-sided one).
    pub n: Vec3,
    pub area: f32,
    pub radiance: Emission,
    pub two_sided: bool,
}

impl Triangle {
    /// The triangle p0, p1, p2 emitting `radiance` on the side of `front` (a unit normal
    /// parallel to the winding's); `None` if it is degenerate.
    pub fn new(
        [p0, p1, p2]: [Vec3; 3],
        front: Vec3,
        radiance: Emission,
        two_sided: bool,
    ) -> Option<Triangle> {
        let (e1, e2) = (p1 - p0, p2 - p0);
        let c = e1.cross(e2);
        let area = 0.5 * c.length();
        if !(area > 0.0 && area.is_finite()) {
            return None;
        }
        let n = c.normalize();
        Some(Triangle {
            p0,
            e1,
            e2,
            n: if n.dot(front) < 0.0 { -n } else { n },
            area,
            radiance,
            two_sided,
        })
    }

    /// Whether a ray in direction `wi` sees the emitting side.
    #[inline]
    fn emits_towards(&self, wi: Vec3) -> bool {
        self.two_sided || wi.dot(self.n) < 0.0
    }

    /// A point uniform on the triangle, seen from `p`.
    #[inline]
    pub fn sample_li(&self, p: Vec3, u: Vec2) -> Option<LightSample> {
        let b = uniform_triangle(u.x, u.y);
        let q = self.p0 + b.x * self.e1 + b.y * self.e2;
        let to = q - p;
        let d2 = to.length_squared();
        let d = d2.sqrt();
        let wi = to / d;
        if !(d > 0.0 && d.is_finite() && self.emits_towards(wi)) {
            return None;
        }
        let pdf = area_to_solid_angle(d2, wi.dot(self.n), self.area);
        if !(pdf.is_finite() && pdf > 0.0) {
            return None;
        }
        Some(LightSample {
            wi,
            emission: self.radiance,
            pdf,
            distance: d,
        })
    }

    /// The density of [`sample_li`](Self::sample_li) for the point at `distance` along `wi`.
    #[inline]
    pub fn pdf_li(&self, wi: Vec3, distance: f32) -> f32 {
        if !self.emits_towards(wi) {
            return 0.0;
        }
        area_to_solid_angle(distance * distance, wi.dot(self.n), self.area)
    }

    /// Φ = π A L, twice that for a two-sided one (luminance).
    pub fn power(&self) -> f32 {
        let sides = if self.two_sided { 2.0 } else { 1.0 };
        std::f32::consts::PI * self.area * self.radiance.luminance() * sides
    }
}

/// An emitting sphere (its outside; the inside too for a two-sided one).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Sphere {
    pub center: Vec3,
    pub radius: f32,
    pub radiance: Emission,
    pub two_sided: bool,
}

/// Where the cone sampling of a sphere seen from outside applies: the point is farther than
/// this many radii from the centre (closer in, the cone is nearly a hemisphere and f32 loses
/// the cap's edge; sampling by area serves).
const CONE_MIN_DISTANCE: f32 = 1.0 + 1e-3;

impl Sphere {
    /// 1 − cos θ_max of the cone the sphere subtends from `p`, if `p` is outside (far enough
    /// for the cone to be exact).
    #[inline]
    fn cone(&self, p: Vec3) -> Option<(Vec3, f32, f32)> {
        let to = self.center - p;
        let dc2 = to.length_squared();
        let r2 = self.radius * self.radius;
        if dc2 <= r2 * CONE_MIN_DISTANCE * CONE_MIN_DISTANCE {
            return None;
        }
        let dc = dc2.sqrt();
        Some((to / dc, dc, one_minus_cos(r2 / dc2)))
    }

    /// A direction towards the sphere from `p`.
    #[inline]
    pub fn sample_li(&self, p: Vec3, u: Vec2) -> Option<LightSample> {
        let Some((axis, dc, omc)) = self.cone(p) else {
            return self.sample_area(p, u);
        };
        let local = uniform_cone(omc, u.x, u.y);
        let wi = Frame::from_normal(axis).to_world(local).normalize();
        // The nearer intersection along wi: t = dc cos θ − √(r² − dc² sin²θ).
        let cos = local.z;
        let sin2 = (local.x * local.x + local.y * local.y).max(0.0);
        let disc = (self.radius * self.radius - dc * dc * sin2).max(0.0);
        let distance = (dc * cos - disc.sqrt()).max(0.0);
        Some(LightSample {
            wi,
            emission: self.radiance,
            pdf: uniform_cone_pdf(omc),
            distance,
        })
    }

    /// A point uniform on the sphere (for `p` inside it or on its surface), if that side emits.
    fn sample_area(&self, p: Vec3, u: Vec2) -> Option<LightSample> {
        let n = uniform_sphere(u.x, u.y);
        let q = self.center + self.radius * n;
        let to = q - p;
        let d2 = to.length_squared();
        let d = d2.sqrt();
        let wi = to / d;
        if !(d > 0.0 && d.is_finite()) || !(self.two_sided || wi.dot(n) < 0.0) {
            return None;
        }
        let pdf = area_to_solid_angle(d2, wi.dot(n), self.area());
        (pdf.is_finite() && pdf > 0.0).then_some(LightSample {
            wi,
            emission: self.radiance,
            pdf,
            distance: d,
        })
    }

    fn area(&self) -> f32 {
        4.0 * std::f32::consts::PI * self.radius * self.radius
    }

    /// The density of [`sample_li`](Self::sample_li) from `p` for the point at `distance`
    /// along `wi`.
    #[inline]
    pub fn pdf_li(&self, p: Vec3, wi: Vec3, distance: f32) -> f32 {
        if let Some((_, _, omc)) = self.cone(p) {
            return uniform_cone_pdf(omc);
        }
        let q = p + wi * distance;
        let n = (q - self.center).normalize();
        if !(self.two_sided || wi.dot(n) < 0.0) {
            return 0.0;
        }
        area_to_solid_angle(distance * distance, wi.dot(n), self.area())
    }

    /// Φ = π A L of the outside (luminance).
    pub fn power(&self) -> f32 {
        std::f32::consts::PI * self.area() * self.radiance.luminance()
    }
}
