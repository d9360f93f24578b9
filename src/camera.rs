//! The pinhole camera.

use crate::accel::{Ray, Shape};
use glam::Vec3;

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
    #[inline(always)]
    pub fn ray(&self, x: f32, y: f32) -> Ray {
        Ray::new(self.origin, self.direction(x, y))
    }

    /// The direction of [`ray`](Self::ray): `corner + x·dx + y·dy`, normalised — written out
    /// per component, the operations of glam's `Vec3` arithmetic and `normalize` in their
    /// order, so that a loop of them vectorises.
    #[inline(always)]
    pub fn direction(&self, x: f32, y: f32) -> Vec3 {
        let axis = |k: usize| self.corner[k] + x * self.dx[k] + y * self.dy[k];
        let (a, b, c) = (axis(0), axis(1), axis(2));
        let r = 1.0 / (a * a + b * b + c * c).sqrt();
        Vec3::new(a * r, b * r, c * r)
    }

    /// The eye: every camera ray's origin.
    pub fn origin(&self) -> Vec3 {
        self.origin
    }

    /// The camera's viewing direction.
    pub fn forward(&self) -> Vec3 {
        self.forward
    }

    /// Where on the film the point `p` is seen — the film position (pixels, as
    /// [`ray`](Self::ray) takes them) of the ray towards it —, or `None` if it is not in front
    /// of the eye.
    ///
    /// A ray through film position (x, y) has a direction along `corner + x·dx + y·dy`, whose
    /// component along the viewing direction is 1 (`dx`, `dy` are perpendicular to it and to each
    /// other). With v = p − eye and f the viewing direction, therefore
    /// **x = (v/(v·f) − corner)·dx / |dx|², y = (v/(v·f) − corner)·dy / |dy|²**.
    pub fn film_position(&self, p: Vec3) -> Option<(f32, f32)> {
        self.projection(1.0)(p)
    }

    /// [`film_position`](Self::film_position) in units of `unit` pixels, its divisors computed
    /// once for many points.
    fn projection(&self, unit: f32) -> impl Fn(Vec3) -> Option<(f32, f32)> + Sync + '_ {
        let sx = self.dx / (self.dx.length_squared() * unit);
        let sy = self.dy / (self.dy.length_squared() * unit);
        move |p| {
            let v = p - self.origin;
            let depth = v.dot(self.forward);
            let in_front = depth > 0.0 && depth * depth > 1e-12 * v.length_squared();
            let rel = v / depth - self.corner;
            let (x, y) = (rel.dot(sx), rel.dot(sy));
            (in_front && x.is_finite() && y.is_finite()).then_some((x, y))
        }
    }

    /// Where on the film `bounds` can be seen: a rectangle of film positions outside which no
    /// ray of this camera meets the box, or `None` where that cannot be bounded (a corner of the
    /// box is not in front of the eye).
    ///
    /// The box is convex and in front of the eye, so its image lies within the bounding
    /// rectangle of its eight corners' images ([`film_position`](Self::film_position)); the box
    /// is first widened by 10⁻⁴ of its size and the rectangle by one pixel, far more than the
    /// rounding of either projection. An empty box gives an empty rectangle: no ray meets it.
    pub fn film_bounds(&self, bounds: &Bounds) -> Option<FilmRect> {
        if bounds.is_empty() {
            return Some(FilmRect::EMPTY);
        }
        let margin = 1e-4 * bounds.diagonal().max_element()
            + 1e-6 * bounds.max.abs().max(bounds.min.abs()).max_element();
        let (lo, hi) = (bounds.min - margin, bounds.max + margin);
        let mut rect = FilmRect::EMPTY;
        for i in 0..8 {
            let pick = |bit: usize, a: f32, b: f32| if i & bit == 0 { a } else { b };
            let p = Vec3::new(
                pick(1, lo.x, hi.x),
                pick(2, lo.y, hi.y),
                pick(4, lo.z, hi.z),
            );
            let (x, y) = self.film_position(p)?;
            rect = rect.including(x, y);
        }
        Some(rect.widened(1.0))
    }

    /// The cells of a `width × height` film in which some of `shapes` may be seen
    /// ([`FilmMask`]), or `None` where that cannot be bounded (a triangle's vertex or a
    /// sphere's bounding box not in front of the eye).
    ///
    /// A triangle with its three vertices in front of the eye is seen within the bounding
    /// rectangle of their images (the image of a convex piece in front of the eye is the convex
    /// hull of its corners' images); each triangle's rectangle, widened by a pixel, marks the
    /// cells it meets. A sphere marks those of its bounding box ([`film_bounds`](Self::film_bounds)).
    /// Each vertex is projected once.
    pub fn film_mask(&self, width: u32, height: u32, shapes: &[Shape<'_>]) -> Option<FilmMask> {
        use rayon::prelude::*;
        let mut mask = FilmMask::new(width, height);
        let cell = FilmMask::CELL as f32;
        let to_cells = self.projection(cell);
        let margin = 1.0 / cell;
        for shape in shapes {
            match *shape {
                Shape::Triangles { positions, indices } => {
                    // Per vertex: the cells its image, widened by the margin, spans (x₀, y₀,
                    // x₁, y₁; clamped to one cell beyond the film), or BEHIND.
                    let (cols, rows) = (mask.cols as f32, mask.rows as f32);
                    const BEHIND: [i32; 4] = [i32::MIN; 4];
                    let cells: Vec<[i32; 4]> = positions
                        .par_iter()
                        .map(|&p| match to_cells(p) {
                            Some((x, y)) => [
                                cell_floor(x - margin, cols),
                                cell_floor(y - margin, rows),
                                cell_floor(x + margin, cols),
                                cell_floor(y + margin, rows),
                            ],
                            None => BEHIND,
                        })
                        .collect();
                    if cells.contains(&BEHIND) {
                        return None;
                    }
                    let n = cells.len();
                    if indices.iter().flatten().any(|&i| i as usize >= n) {
                        return None;
                    }
                    let part = indices
                        .par_chunks(4096)
                        .fold(
                            || FilmMask::new(width, height),
                            |mut m, tris| {
                                for t in tris {
                                    let [a, b, c] = t.map(|i| cells[i as usize]);
                                    m.mark_cell_range(
                                        a[0].min(b[0]).min(c[0]),
                                        a[1].min(b[1]).min(c[1]),
                                        a[2].max(b[2]).max(c[2]),
                                        a[3].max(b[3]).max(c[3]),
                                    );
                                }
                                m
                            },
                        )
                        .reduce(|| FilmMask::new(width, height), FilmMask::union);
                    mask = mask.union(part);
                }
                Shape::Sphere { center, radius } => {
                    let r = Vec3::splat(radius);
                    let bounds = Bounds {
                        min: center - r,
                        max: center + r,
                    };
                    mask.mark(self.film_bounds(&bounds)?);
                }
            }
        }
        Some(mask)
    }
}

/// ⌊c⌋ for a cell coordinate, clamped to −1 ..= n first (truncation after a shift by one:
/// baseline x86-64 has no floor instruction). A shifted value that rounds up can give the next
/// cell over; the one-pixel margin the callers add is far wider than that rounding.
#[inline]
fn cell_floor(c: f32, n: f32) -> i32 {
    (c.clamp(-1.0, n) + 1.0) as i32 - 1
}

/// Which cells of a film — squares of [`FilmMask::CELL`] pixels — shapes may be seen in: a ray
/// through a film position in an unmarked cell misses them all ([`RayGen::film_mask`]).
#[derive(Debug, Clone, PartialEq)]
pub struct FilmMask {
    cols: usize,
    rows: usize,
    cells: Vec<bool>,
}

impl FilmMask {
    /// The edge of a cell, in pixels.
    pub const CELL: u32 = 4;

    /// A film of `width × height` pixels with no cell marked.
    pub fn new(width: u32, height: u32) -> FilmMask {
        let (cols, rows) = (
            width.div_ceil(Self::CELL) as usize,
            height.div_ceil(Self::CELL) as usize,
        );
        FilmMask {
            cols,
            rows,
            cells: vec![false; cols * rows],
        }
    }

    /// Marks the cells `x0..=x1` × `y0..=y1` (indices, clipped to the film).
    #[inline]
    fn mark_cell_range(&mut self, x0: i32, y0: i32, x1: i32, y1: i32) {
        let (cols, rows) = (self.cols as i32, self.rows as i32);
        let (x0, y0, x1, y1) = (x0.max(0), y0.max(0), x1.min(cols - 1), y1.min(rows - 1));
        for y in y0..=y1 {
            for x in x0..=x1 {
                self.cells[(y * cols + x) as usize] = true;
            }
        }
    }

    /// Marks every cell that meets the rectangle `rect` of film positions.
    fn mark(&mut self, rect: FilmRect) {
        let cell = Self::CELL as f32;
        let meets = rect.x0 <= rect.x1 && rect.y0 <= rect.y1;
        if !meets {
            return;
        }
        let to_cell = |c: f32, n: usize| cell_floor(c / cell, n as f32);
        self.mark_cell_range(
            to_cell(rect.x0, self.cols),
            to_cell(rect.y0, self.rows),
            to_cell(rect.x1, self.cols),
            to_cell(rect.y1, self.rows),
        );
    }

    /// The cells marked in either.
    fn union(mut self, other: FilmMask) -> FilmMask {
        for (a, b) in self.cells.iter_mut().zip(other.cells) {
            *a |= b;
        }
        self
    }

    /// Whether a marked cell meets the pixels `x0..=x1` × `y0..=y1` (each pixel the unit
    /// square of film positions from its top-left corner).
    pub fn meets_pixels(&self, x0: u32, y0: u32, x1: u32, y1: u32) -> bool {
        let (c, n) = (Self::CELL, self.cols);
        let cells =
            |lo: u32, hi: u32, n: usize| ((lo / c) as usize).min(n)..((hi / c) as usize + 1).min(n);
        let xs = cells(x0, x1, n);
        cells(y0, y1, self.rows)
            .any(|y| !xs.is_empty() && self.cells[y * n + xs.start..y * n + xs.end].contains(&true))
    }

    /// The fraction of the film's cells that are marked.
    pub fn coverage(&self) -> f64 {
        self.cells.iter().filter(|&&c| c).count() as f64 / self.cells.len().max(1) as f64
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
}

/// A camera looking down and sideways at the origin from (1, 2, 5), fov 40°: an oblique
/// view for tests.
#[cfg(test)]
pub(crate) fn oblique_test_camera() -> Camera {
    Camera {
        origin: Vec3::new(1.0, 2.0, 5.0),
        target: Vec3::new(0.0, 0.5, 0.0),
        up: Vec3::Y,
        fov_deg: 40.0,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// [`RayGen::direction`], written out per component, is glam's `normalize` of
    /// `corner + x·dx + y·dy` bit for bit.
    #[test]
    fn direction_is_glam_normalize_bit_for_bit() {
        let g = oblique_test_camera().rays(640, 480);
        let mut rng = crate::rng::Rng::new(3, 4);
        for _ in 0..10_000 {
            let (x, y) = (rng.uniform() * 700.0 - 30.0, rng.uniform() * 520.0 - 20.0);
            let want = (g.corner + x * g.dx + y * g.dy).normalize();
            let got = g.ray(x, y);
            assert_eq!(
                got.dir.to_array().map(f32::to_bits),
                want.to_array().map(f32::to_bits)
            );
            assert_eq!(got.origin, g.origin());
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

    /// The rays of a camera at the origin looking along −Z (fov 40°).
    fn eye_at_origin(w: u32, h: u32) -> RayGen {
        Camera {
            origin: Vec3::ZERO,
            target: Vec3::NEG_Z,
            up: Vec3::Y,
            fov_deg: 40.0,
        }
        .rays(w, h)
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
        let g = eye_at_origin(w, h);
        let around_eye = Bounds {
            min: Vec3::splat(-1.0),
            max: Vec3::splat(1.0),
        };
        assert_eq!(g.film_bounds(&around_eye), None);
        let empty = g.film_bounds(&Bounds::EMPTY).unwrap();
        assert!(empty.x0 > empty.x1, "{empty:?}");
    }

    /// Whether the ray meets the triangle (Möller–Trumbore, both sides).
    fn meets_triangle(ray: &Ray, [a, b, c]: [Vec3; 3]) -> bool {
        let (e1, e2) = (b - a, c - a);
        let p = ray.dir.cross(e2);
        let det = e1.dot(p);
        if det.abs() < 1e-12 {
            return false;
        }
        let s = ray.origin - a;
        let u = s.dot(p) / det;
        let q = s.cross(e1);
        let v = ray.dir.dot(q) / det;
        let t = e2.dot(q) / det;
        u >= 0.0 && v >= 0.0 && u + v <= 1.0 && t > 0.0
    }

    /// Every film position whose ray meets one of the shapes lies in a marked cell of the
    /// mask; the mask is tight (a small triangle marks few cells); a vertex behind the eye
    /// gives `None`.
    #[test]
    fn film_mask_holds_every_ray_that_meets_a_shape() {
        let mut rng = crate::rng::Rng::new(11, 3);
        let (w, h) = (150u32, 110u32);
        for case in 0..60 {
            let mut u = || rng.uniform();
            let cam = Camera {
                origin: Vec3::new(u() - 0.5, u() - 0.5, 4.0 + 2.0 * u()),
                target: Vec3::new(u() - 0.5, u() - 0.5, u() - 0.5) * 0.5,
                up: Vec3::Y,
                fov_deg: 25.0 + 60.0 * u(),
            };
            let mut rnd = || Vec3::new(u() - 0.5, u() - 0.5, u() - 0.5) * 2.0;
            let positions: Vec<Vec3> = (0..30).map(|_| rnd()).collect();
            // Small triangles and a few long ones.
            let indices: Vec<[u32; 3]> =
                (0..10u32).map(|k| [3 * k, 3 * k + 1, 3 * k + 2]).collect();
            let mut positions = positions;
            for k in 0..10 {
                if k % 4 != 0 {
                    let c = positions[3 * k];
                    for j in 1..3 {
                        positions[3 * k + j] = c + (positions[3 * k + j] - c) * 0.05;
                    }
                }
            }
            let center = rnd();
            let shapes = [
                Shape::Triangles {
                    positions: &positions,
                    indices: &indices,
                },
                Shape::Sphere {
                    center,
                    radius: 0.2,
                },
            ];
            let g = cam.rays(w, h);
            let mask = g.film_mask(w, h, &shapes).expect("all in front");
            let tris: Vec<[Vec3; 3]> = indices
                .iter()
                .map(|t| t.map(|i| positions[i as usize]))
                .collect();
            let mut hits = 0;
            for _ in 0..20_000 {
                let (x, y) = (rng.uniform() * w as f32, rng.uniform() * h as f32);
                let ray = g.ray(x, y);
                let oc = ray.origin - center;
                let b = oc.dot(ray.dir);
                let sphere = b * b - (oc.length_squared() - 0.04) >= 0.0 && b < 0.0;
                if sphere || tris.iter().any(|&t| meets_triangle(&ray, t)) {
                    hits += 1;
                    let (px, py) = (x as u32, y as u32);
                    assert!(
                        mask.meets_pixels(px, py, px, py),
                        "case {case}: ({x}, {y}) seen but not marked"
                    );
                }
            }
            assert!(hits > 0, "case {case}: nothing in view");
            assert!(mask.coverage() < 0.9, "case {case}: {}", mask.coverage());
        }
        // One vertex behind the eye: not bounded.
        let g = eye_at_origin(w, h);
        let positions = [
            Vec3::new(0.0, 0.0, -1.0),
            Vec3::new(1.0, 0.0, -1.0),
            Vec3::Z,
        ];
        let shapes = [Shape::Triangles {
            positions: &positions,
            indices: &[[0, 1, 2]],
        }];
        assert_eq!(g.film_mask(w, h, &shapes), None);
        // A single small triangle in front marks a handful of cells.
        let positions = [
            Vec3::new(0.0, 0.0, -5.0),
            Vec3::new(0.01, 0.0, -5.0),
            Vec3::new(0.0, 0.01, -5.0),
        ];
        let shapes = [Shape::Triangles {
            positions: &positions,
            indices: &[[0, 1, 2]],
        }];
        let mask = g.film_mask(w, h, &shapes).unwrap();
        let marked = mask.coverage() * mask.cells.len() as f64;
        assert!((1.0..=4.0).contains(&marked.round()), "{marked} cells");
        assert!(mask.meets_pixels(w / 2, h / 2, w / 2, h / 2));
        assert!(!mask.meets_pixels(0, 0, 10, 10));
    }
}
