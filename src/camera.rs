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

    /// Checks that the camera is usable: finite, eye ≠ target, up not zero and not parallel to
    /// the view direction, 0 < fov < 180, and the vectors [`rays`](Self::rays) computes from
    /// them (in f32) finite. Each error names its own cause: a zero `up`, an eye so far from
    /// the target that the distance overflows, and an `up` parallel to the view are three
    /// messages, not one.
    pub fn validate(&self) -> crate::Result<()> {
        let bad = |msg: String| Err(crate::Error::invalid(format!("camera: {msg}")));
        for (name, v) in [
            ("origin", self.origin),
            ("target", self.target),
            ("up", self.up),
        ] {
            if !v.is_finite() {
                return bad(format!("{name} {v} is not finite"));
            }
        }
        if self.up == Vec3::ZERO {
            return bad("up is the zero vector (it gives the image its vertical)".into());
        }
        if self.origin == self.target {
            return bad("origin and target are the same point".into());
        }
        // What `rays` computes, checked as it computes it: in f32, the difference or its
        // squared length can overflow (or underflow) where the f64 distance is unremarkable.
        let distance = (self.target.as_dvec3() - self.origin.as_dvec3()).length();
        let forward = (self.target - self.origin).normalize();
        if !(forward.is_finite() && (forward.length() - 1.0).abs() < 1e-3) {
            let how = if distance > 1.0 { "far" } else { "close" };
            return bad(format!(
                "origin and target are {} apart: too {how} for the viewing direction to be computed in f32",
                shortest(distance)
            ));
        }
        // The f32 test (which a very long or very short `up` fails as its squared length
        // overflows or underflows) decides; f64 tells why.
        let right = forward.cross(self.up).normalize();
        let right_ok = right.is_finite() && (right.length() - 1.0).abs() < 1e-3;
        let parallel = forward.cross(self.up.normalize_or_zero()).length_squared() < 1e-12;
        if parallel || !right_ok {
            let up = self.up.as_dvec3();
            let truly_parallel =
                forward.as_dvec3().cross(up / up.length()).length_squared() < 1e-12;
            if truly_parallel || right_ok {
                return bad(
                    "up is parallel to the viewing direction (from origin to target)".into(),
                );
            }
            let how = if up.length() > 1.0 { "long" } else { "short" };
            return bad(format!(
                "up has length {}: too {how} for the image's axes to be computed in f32 (a unit vector will do)",
                shortest(up.length())
            ));
        }
        if !(self.fov_deg > 0.0 && self.fov_deg < 180.0) {
            return bad(format!("fov {} is not in (0, 180) degrees", self.fov_deg));
        }
        Ok(())
    }
}

/// A length computed in f64 from f32 coordinates, written as the f32 it is close to (`1e38`,
/// not `9.999999680285692e37`) when there is one.
fn shortest(x: f64) -> String {
    let short = x as f32;
    if short.is_finite() && short != 0.0 {
        format!("{short:e}")
    } else {
        format!("{x:e}")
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
mod tests;
