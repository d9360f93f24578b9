//! The pinhole camera.

use crate::accel::Ray;
use glam::{Vec3, Vec4};

/// A pinhole camera: eye position, look-at target, up vector and vertical field of view.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Camera {
    pub origin: Vec3,
    pub target: Vec3,
    pub up: Vec3,
    /// Vertical field of view in degrees.
    pub fov_deg: f32,
}

/// An axis-aligned box.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Bounds {
    pub min: Vec3,
    pub max: Vec3,
}

impl Bounds {
    pub const EMPTY: Bounds = Bounds {
        min: Vec3::splat(f32::INFINITY),
        max: Vec3::splat(f32::NEG_INFINITY),
    };
    pub fn extend(&mut self, p: Vec3) {
        self.min = self.min.min(p);
        self.max = self.max.max(p);
    }
    pub fn union(self, o: Bounds) -> Bounds {
        Bounds {
            min: self.min.min(o.min),
            max: self.max.max(o.max),
        }
    }
    pub fn is_empty(&self) -> bool {
        !(self.min.cmple(self.max).all())
    }
    pub fn center(&self) -> Vec3 {
        0.5 * (self.min + self.max)
    }
    pub fn diagonal(&self) -> Vec3 {
        self.max - self.min
    }
    /// Radius of the sphere centred at [`Bounds::center`] that contains the box.
    pub fn radius(&self) -> f32 {
        0.5 * self.diagonal().length()
    }
}

/// The direction, from the target towards the eye, that [`Camera::auto`] looks from: in front
/// (+Z) and a little above (+Y).
pub const AUTO_VIEW_DIR: Vec3 = Vec3::new(0.0, 0.25, 1.0);

/// Default vertical field of view of [`Camera::auto`], in degrees.
pub const AUTO_FOV_DEG: f32 = 40.0;

impl Camera {
    /// Frames `bounds` automatically. The rule: look at the box centre from the direction
    /// [`AUTO_VIEW_DIR`] (front, slightly above) with up = +Y, at the distance where the box's
    /// bounding sphere (radius r) just fits the narrower of the two fields of view, plus a 5 %
    /// margin: d = 1.05 r / sin(fov_min / 2).
    pub fn auto(bounds: &Bounds, fov_deg: f32, aspect: f32) -> Camera {
        let (center, radius) = if bounds.is_empty() {
            (Vec3::ZERO, 1.0)
        } else {
            (bounds.center(), bounds.radius().max(1e-6))
        };
        let half_v = 0.5 * fov_deg.to_radians();
        let half_h = (half_v.tan() * aspect).atan();
        let half = half_v.min(half_h);
        let dist = 1.05 * radius / half.sin();
        Camera {
            origin: center + dist * AUTO_VIEW_DIR.normalize(),
            target: center,
            up: Vec3::Y,
            fov_deg,
        }
    }

    /// Precomputes the ray generator for an image of `width × height` pixels.
    pub fn rays(&self, width: u32, height: u32) -> RayGen {
        let forward = (self.target - self.origin).normalize();
        let right = forward.cross(self.up).normalize();
        let up = right.cross(forward);
        let tan_half = (0.5 * self.fov_deg.to_radians()).tan();
        let aspect = width as f32 / height as f32;
        RayGen {
            origin: self.origin,
            forward,
            dx: right * (2.0 * tan_half * aspect / width as f32),
            dy: -up * (2.0 * tan_half / height as f32),
            corner: forward - right * (tan_half * aspect) + up * tan_half,
        }
    }

    /// Checks that the camera is usable: finite, eye ≠ target, up not parallel to the view
    /// direction, 0 < fov < 180.
    pub fn validate(&self) -> crate::Result<()> {
        let fwd = self.target - self.origin;
        if !(self.origin.is_finite() && self.target.is_finite() && self.up.is_finite()) {
            return Err(crate::Error::invalid(
                "camera: origin, target and up must be finite",
            ));
        }
        if fwd.length_squared() == 0.0 {
            return Err(crate::Error::invalid(
                "camera: origin and target are the same point",
            ));
        }
        if fwd
            .normalize()
            .cross(self.up.normalize_or_zero())
            .length_squared()
            < 1e-12
        {
            return Err(crate::Error::invalid(
                "camera: up is parallel to the viewing direction",
            ));
        }
        if !(self.fov_deg > 0.0 && self.fov_deg < 180.0) {
            return Err(crate::Error::invalid(format!(
                "camera: fov {} is not in (0, 180) degrees",
                self.fov_deg
            )));
        }
        Ok(())
    }
}

/// Generates primary rays for film positions.
#[derive(Debug, Clone, Copy)]
pub struct RayGen {
    origin: Vec3,
    forward: Vec3,
    dx: Vec3,
    dy: Vec3,
    corner: Vec3,
}

impl RayGen {
    /// The ray through film position `(x, y)` in pixels (`(0, 0)` is the top-left corner of the
    /// top-left pixel; pixel centres are at half-integers). The direction is normalised.
    #[inline]
    pub fn ray(&self, x: f32, y: f32) -> Ray {
        let d = (self.corner + x * self.dx + y * self.dy).normalize();
        Ray::new(self.origin, d)
    }

    /// [`ray`](Self::ray) for four film positions at once, the normalisation in SIMD (one
    /// square root and one division for the four).
    #[inline]
    pub fn rays4(&self, x: Vec4, y: Vec4) -> [Ray; 4] {
        let axis = |c: usize| Vec4::splat(self.corner[c]) + x * self.dx[c] + y * self.dy[c];
        let (dx, dy, dz) = (axis(0), axis(1), axis(2));
        let inv = Vec4::ONE / (dx * dx + dy * dy + dz * dz).sqrt();
        let (dx, dy, dz) = (
            (dx * inv).to_array(),
            (dy * inv).to_array(),
            (dz * inv).to_array(),
        );
        std::array::from_fn(|l| Ray::new(self.origin, Vec3::new(dx[l], dy[l], dz[l])))
    }

    /// The camera's viewing direction.
    pub fn forward(&self) -> Vec3 {
        self.forward
    }

    /// Where on the film `bounds` can be seen: a rectangle of film positions (pixels, as
    /// [`ray`](Self::ray) takes them) outside which no ray of this camera meets the box, or
    /// `None` where that cannot be bounded (a corner of the box is not in front of the eye).
    ///
    /// A ray through film position (x, y) has a direction along `corner + x·dx + y·dy`, whose
    /// component along the viewing direction is 1 (`dx`, `dy` are perpendicular to it and to each
    /// other). A point p in front of the eye, v = p − eye, is therefore seen at
    /// **x = (v/(v·f) − corner)·dx / |dx|², y = (v/(v·f) − corner)·dy / |dy|²**. The box is
    /// convex and in front of the eye, so its image lies within the bounding rectangle of its
    /// eight corners' images; the box is first widened by 10⁻⁴ of its size and the rectangle by
    /// one pixel, far more than the rounding of either projection. An empty box gives an empty
    /// rectangle: no ray meets it.
    pub fn film_bounds(&self, bounds: &Bounds) -> Option<FilmRect> {
        if bounds.is_empty() {
            return Some(FilmRect::EMPTY);
        }
        let margin = 1e-4 * bounds.diagonal().max_element()
            + 1e-6 * bounds.max.abs().max(bounds.min.abs()).max_element();
        let (lo, hi) = (bounds.min - margin, bounds.max + margin);
        let (dx2, dy2) = (self.dx.length_squared(), self.dy.length_squared());
        let mut rect = FilmRect::EMPTY;
        for i in 0..8 {
            let pick = |bit: usize, a: f32, b: f32| if i & bit == 0 { a } else { b };
            let p = Vec3::new(
                pick(1, lo.x, hi.x),
                pick(2, lo.y, hi.y),
                pick(4, lo.z, hi.z),
            );
            let v = p - self.origin;
            let depth = v.dot(self.forward);
            let in_front = depth.is_finite() && depth > 1e-6 * v.length();
            if !in_front {
                return None;
            }
            let rel = v / depth - self.corner;
            let (x, y) = (rel.dot(self.dx) / dx2, rel.dot(self.dy) / dy2);
            if !(x.is_finite() && y.is_finite()) {
                return None;
            }
            rect = rect.including(x, y);
        }
        Some(rect.widened(1.0))
    }
}

/// A rectangle of film positions (pixels; x to the right, y down), `x0 ≤ x ≤ x1`,
/// `y0 ≤ y ≤ y1`; empty if `x0 > x1`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FilmRect {
    pub x0: f32,
    pub y0: f32,
    pub x1: f32,
    pub y1: f32,
}

impl FilmRect {
    /// The rectangle that contains nothing.
    pub const EMPTY: FilmRect = FilmRect {
        x0: f32::INFINITY,
        y0: f32::INFINITY,
        x1: f32::NEG_INFINITY,
        y1: f32::NEG_INFINITY,
    };

    fn including(self, x: f32, y: f32) -> FilmRect {
        FilmRect {
            x0: self.x0.min(x),
            y0: self.y0.min(y),
            x1: self.x1.max(x),
            y1: self.y1.max(y),
        }
    }

    fn widened(self, by: f32) -> FilmRect {
        FilmRect {
            x0: self.x0 - by,
            y0: self.y0 - by,
            x1: self.x1 + by,
            y1: self.y1 + by,
        }
    }

    /// Whether it meets the rectangle of pixels `x0..=x1` × `y0..=y1` (each pixel the unit
    /// square of film positions from its top-left corner).
    pub fn meets_pixels(&self, x0: u32, y0: u32, x1: u32, y1: u32) -> bool {
        self.x0 <= (x1 + 1) as f32
            && x0 as f32 <= self.x1
            && self.y0 <= (y1 + 1) as f32
            && y0 as f32 <= self.y1
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn four_rays_at_once_equal_single_rays() {
        let cam = Camera {
            origin: Vec3::new(1.0, 2.0, 5.0),
            target: Vec3::new(0.0, 0.5, 0.0),
            up: Vec3::Y,
            fov_deg: 40.0,
        };
        let g = cam.rays(640, 480);
        let (x, y) = (
            Vec4::new(0.0, 17.25, 320.5, 640.0),
            Vec4::new(0.0, 400.75, 240.5, 480.0),
        );
        let four = g.rays4(x, y);
        for l in 0..4 {
            let one = g.ray(x[l], y[l]);
            assert_eq!(four[l].origin, one.origin);
            assert!(
                four[l].dir.abs_diff_eq(one.dir, 1e-6),
                "{l}: {four:?} vs {one:?}"
            );
        }
    }

    #[test]
    fn centre_ray_looks_at_target_and_corners_span_fov() {
        let cam = Camera {
            origin: Vec3::new(0.0, 0.0, 5.0),
            target: Vec3::ZERO,
            up: Vec3::Y,
            fov_deg: 90.0,
        };
        let g = cam.rays(200, 100);
        let c = g.ray(100.0, 50.0);
        assert!((c.dir - Vec3::NEG_Z).length() < 1e-6);
        // Top edge centre: 45° up.
        let top = g.ray(100.0, 0.0).dir;
        assert!((top.y.atan2(-top.z).to_degrees() - 45.0).abs() < 1e-4);
        // Right edge: horizontal half-angle atan(2 tan 45°).
        let right = g.ray(200.0, 50.0).dir;
        assert!((right.x.atan2(-right.z) - 2.0f32.atan()).abs() < 1e-5);
    }

    #[test]
    fn auto_frames_the_bounding_sphere() {
        let b = Bounds {
            min: Vec3::splat(-1.0),
            max: Vec3::splat(1.0),
        };
        let cam = Camera::auto(&b, 40.0, 1.0);
        let d = (cam.origin - cam.target).length();
        let r = 3f32.sqrt();
        // The bounding sphere subtends just under the field of view.
        let half = (r / d).asin().to_degrees();
        assert!(half < 20.0 && half > 18.5, "{half}");
        assert!(cam.validate().is_ok());
    }

    /// Whether the ray meets the box (slab test).
    fn meets(ray: &Ray, b: &Bounds) -> bool {
        let inv = ray.dir.recip();
        let (t0, t1) = ((b.min - ray.origin) * inv, (b.max - ray.origin) * inv);
        let (near, far) = (t0.min(t1).max_element(), t0.max(t1).min_element());
        far >= near.max(0.0)
    }

    /// Every ray that meets the box passes through the film rectangle `film_bounds` gives; the
    /// rectangle is tight (within a few pixels of the film positions of the rays that meet it);
    /// boxes reaching behind the eye give `None`, an empty box an empty rectangle.
    #[test]
    fn film_bounds_hold_every_ray_that_meets_the_box() {
        let mut rng = crate::rng::Rng::new(7, 1);
        let (w, h) = (160u32, 120u32);
        let mut bounded = 0;
        for case in 0..200 {
            let mut u = || rng.uniform();
            let c = Vec3::new(u() - 0.5, u() - 0.5, u() - 0.5) * 2.0;
            let half = Vec3::new(u(), u(), u()) * 0.8 + Vec3::splat(0.05);
            let b = Bounds {
                min: c - half,
                max: c + half,
            };
            let cam = Camera {
                origin: Vec3::new(u() - 0.5, u() - 0.5, 2.0 + 4.0 * u())
                    * if case % 7 == 0 { 0.3 } else { 1.0 },
                target: Vec3::new(u() - 0.5, u() - 0.5, u() - 0.5),
                up: Vec3::Y,
                fov_deg: 20.0 + 100.0 * u(),
            };
            let g = cam.rays(w, h);
            let Some(r) = g.film_bounds(&b) else {
                // Only when some corner is not in front of the eye.
                let f = g.forward();
                let behind = (0..8).any(|i| {
                    let p = Vec3::new(
                        if i & 1 == 0 { b.min.x } else { b.max.x },
                        if i & 2 == 0 { b.min.y } else { b.max.y },
                        if i & 4 == 0 { b.min.z } else { b.max.z },
                    );
                    (p - cam.origin).dot(f) <= 0.01
                });
                assert!(behind, "case {case}: unbounded with the box in front");
                continue;
            };
            bounded += 1;
            let mut seen = FilmRect::EMPTY;
            // Film positions anywhere, and densely (≈ 4 a pixel) within the rectangle.
            let (cx0, cy0) = (r.x0.clamp(0.0, w as f32), r.y0.clamp(0.0, h as f32));
            let (cw, ch) = (
                r.x1.clamp(0.0, w as f32) - cx0,
                r.y1.clamp(0.0, h as f32) - cy0,
            );
            let dense = (4.0 * cw * ch) as usize;
            for k in 0..4000 + dense {
                let (x, y) = if k < 4000 {
                    (rng.uniform() * w as f32, rng.uniform() * h as f32)
                } else {
                    (cx0 + rng.uniform() * cw, cy0 + rng.uniform() * ch)
                };
                if meets(&g.ray(x, y), &b) {
                    assert!(
                        r.x0 <= x && x <= r.x1 && r.y0 <= y && y <= r.y1,
                        "case {case}: ({x}, {y}) outside {r:?}"
                    );
                    seen = seen.including(x, y);
                }
            }
            // Tight: the rectangle is the box's image, give or take the margins (the one-pixel
            // widening and the sampling), where that image is inside the film.
            if seen.x0 <= seen.x1
                && seen.x0 > 4.0
                && seen.x1 < w as f32 - 4.0
                && seen.y0 > 4.0
                && seen.y1 < h as f32 - 4.0
            {
                let slack = (seen.x0 - r.x0)
                    .max(r.x1 - seen.x1)
                    .max(seen.y0 - r.y0)
                    .max(r.y1 - seen.y1);
                assert!(slack < 2.5, "case {case}: {r:?} around {seen:?}");
            }
        }
        assert!(bounded > 100, "{bounded} of 200 cases bounded");
        let g = Camera {
            origin: Vec3::ZERO,
            target: Vec3::NEG_Z,
            up: Vec3::Y,
            fov_deg: 40.0,
        }
        .rays(w, h);
        let around_eye = Bounds {
            min: Vec3::splat(-1.0),
            max: Vec3::splat(1.0),
        };
        assert_eq!(g.film_bounds(&around_eye), None);
        let empty = g.film_bounds(&Bounds::EMPTY).unwrap();
        assert!(!empty.meets_pixels(0, 0, w - 1, h - 1));
    }
}
