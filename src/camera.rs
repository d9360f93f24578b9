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
}
