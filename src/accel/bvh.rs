//! The pure-Rust backend: a BVH built and traversed by the `obvhs` crate.
//!
//! All primitives — triangles of every mesh and the analytic spheres — go into one BVH, built
//! from their bounding boxes with obvhs' PLOC builder (preset [`BUILD_PARAMS`]). The primitive
//! records are stored in the BVH's own primitive order, so traversal indexes them directly.
//! Two node layouts are available ([`BvhLayout`]); the compressed 8-wide CWBVH is the default
//! because it traverses faster on this renderer's scenes (see the benches).
//!
//! obvhs' CWBVH traversal skips the nodes a ray leaves within 10⁻⁴ of its origin (the absolute
//! `cwbvh::node::EPSILON`, where the ray's own `tmin` would belong), so it misses every hit
//! closer than that: on a scene a few hundredths of a unit across, the contact shadows, and
//! the far side of a sphere smaller than that. Scenes smaller than [`UNSCALED_EXTENT`] are
//! therefore stored scaled up by a power of two, to at least [`SCALED_EXTENT`], and each ray's
//! origin and range with them: multiplying by a power of two is exact in floating point, so the
//! hits are the scaled scene's, scaled back, and scenes of every other size keep their bits.

use glam::{Vec3, Vec3A};
use obvhs::{aabb::Aabb, bvh2::Bvh2, cwbvh::CwBvh, ray::RayHit, BvhBuildParams};
use std::time::Duration;

use super::{Hit, Ray, Shape, Traverse};

/// obvhs build preset used for both layouts: obvhs' "medium" preset, which its author tunes to
/// take about as long as Embree's build while giving faster traversal.
pub const BUILD_PARAMS: BvhBuildParams = BvhBuildParams::medium_build();

/// The node layout of the obvhs BVH.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum BvhLayout {
    /// Binary BVH.
    Bvh2,
    /// Compressed wide (8-ary) BVH of Ylitie et al. 2017.
    #[default]
    Cwbvh,
}

/// One primitive record, 64 bytes (a cache line).
#[derive(Debug, Clone, Copy)]
struct Prim {
    /// Triangle: vertex 0. Sphere: centre.
    a: Vec3A,
    /// Triangle: edge v1 − v0. Sphere: (radius, 0, 0).
    b: Vec3A,
    /// Triangle: edge v2 − v0. Sphere: unused.
    c: Vec3A,
    geom_id: u32,
    prim_id: u32,
    is_sphere: bool,
}

/// A hit candidate from one primitive: distance and barycentrics.
#[derive(Clone, Copy)]
struct Candidate {
    t: f32,
    u: f32,
    v: f32,
}

const MISS: Candidate = Candidate {
    t: f32::INFINITY,
    u: 0.0,
    v: 0.0,
};

impl Prim {
    fn triangle(p0: Vec3, p1: Vec3, p2: Vec3, geom_id: u32, prim_id: u32) -> Self {
        Prim {
            a: p0.into(),
            b: (p1 - p0).into(),
            c: (p2 - p0).into(),
            geom_id,
            prim_id,
            is_sphere: false,
        }
    }

    fn sphere(center: Vec3, radius: f32, geom_id: u32) -> Self {
        Prim {
            a: center.into(),
            b: Vec3A::new(radius, 0.0, 0.0),
            c: Vec3A::ZERO,
            geom_id,
            prim_id: 0,
            is_sphere: true,
        }
    }

    fn aabb(&self) -> Aabb {
        if self.is_sphere {
            let r = Vec3A::splat(self.b.x);
            Aabb::new(self.a - r, self.a + r)
        } else {
            Aabb::from_points(&[self.a, self.a + self.b, self.a + self.c])
        }
    }

    /// The record of the primitive scaled by `s` (about the origin).
    fn scale(&mut self, s: f32) {
        self.a *= s;
        self.b *= s;
        self.c *= s;
    }

    #[inline(always)]
    fn intersect(&self, origin: Vec3A, dir: Vec3A, tnear: f32, tfar: f32) -> Candidate {
        if self.is_sphere {
            intersect_sphere(self.a, self.b.x, origin, dir, tnear, tfar)
        } else {
            intersect_triangle(self.a, self.b, self.c, origin, dir, tnear, tfar)
        }
    }
}

/// Möller–Trumbore ray/triangle test with `e1 = v1 − v0`, `e2 = v2 − v0`:
/// `p = d × e2`, `det = e1 · p`, `u = (o − v0) · p / det`, `q = (o − v0) × e1`,
/// `v = d · q / det`, `t = e2 · q / det`; a hit needs `u, v ≥ 0`, `u + v ≤ 1` and
/// `tnear ≤ t ≤ tfar`. Both faces are hit (no culling); `(u, v)` weight `v1` and `v2`.
#[inline(always)]
fn intersect_triangle(
    v0: Vec3A,
    e1: Vec3A,
    e2: Vec3A,
    o: Vec3A,
    d: Vec3A,
    tnear: f32,
    tfar: f32,
) -> Candidate {
    let p = d.cross(e2);
    let det = e1.dot(p);
    if det == 0.0 || !det.is_finite() {
        return MISS;
    }
    let inv = 1.0 / det;
    let s = o - v0;
    let u = s.dot(p) * inv;
    if !(0.0..=1.0).contains(&u) {
        return MISS;
    }
    let q = s.cross(e1);
    let v = d.dot(q) * inv;
    if v < 0.0 || u + v > 1.0 {
        return MISS;
    }
    let t = e2.dot(q) * inv;
    if t >= tnear && t <= tfar {
        Candidate { t, u, v }
    } else {
        MISS
    }
}

/// Analytic ray/sphere test: the roots of `|o + t d − c|² = r²`, computed in the
/// numerically stable form `t = q / a`, `t = c' / q` with `q = −(b + sign(b)·√disc)/2`.
/// Returns the nearest root inside `[tnear, tfar]` (so a ray starting inside finds the far side).
#[inline(always)]
fn intersect_sphere(
    center: Vec3A,
    radius: f32,
    o: Vec3A,
    d: Vec3A,
    tnear: f32,
    tfar: f32,
) -> Candidate {
    let f = o - center;
    let a = d.length_squared();
    let b = 2.0 * f.dot(d);
    // Distance from the centre to the ray's line, in the form of Hearn & Baker / Ray Tracing
    // Gems ch. 7, which keeps precision for distant origins.
    let l = f - (f.dot(d) / a) * d;
    let disc = 4.0 * a * (radius * radius - l.length_squared());
    if disc < 0.0 {
        return MISS;
    }
    let root = disc.sqrt();
    let q = if b < 0.0 {
        -0.5 * (b - root)
    } else {
        -0.5 * (b + root)
    };
    let c = f.length_squared() - radius * radius;
    let (mut t0, mut t1) = (q / a, c / q);
    if t0 > t1 {
        std::mem::swap(&mut t0, &mut t1);
    }
    for t in [t0, t1] {
        if t >= tnear && t <= tfar {
            return Candidate { t, u: 0.0, v: 0.0 };
        }
    }
    MISS
}

enum Nodes {
    Bvh2(Bvh2),
    Cwbvh(CwBvh),
}

/// Scenes whose bounding box's largest side is below this are stored scaled up (see the
/// module's comment); at this size obvhs' 10⁻⁴ is 2·10⁻⁴ of the scene, where the renders agree
/// with the same scene at unit scale (`tests/numeric_range.rs`).
pub const UNSCALED_EXTENT: f32 = 0.5;

/// The least extent a scaled-up scene has: here obvhs' 10⁻⁴ is below the rays' own offset
/// from the surfaces they leave (1/32768 of the coordinates' magnitude).
pub const SCALED_EXTENT: f32 = 64.0;

/// The power of two by which a scene of bounding-box extent `extent` is stored: 1 from
/// [`UNSCALED_EXTENT`] on (and for an empty or degenerate scene), else the least one that
/// takes it to [`SCALED_EXTENT`].
fn storage_scale(extent: f32) -> f32 {
    if !(extent > 0.0 && extent < UNSCALED_EXTENT) {
        return 1.0;
    }
    let mut scale = 1.0f32;
    while extent * scale < SCALED_EXTENT && scale < 2f32.powi(100) {
        scale *= 2.0;
    }
    scale
}

/// The obvhs backend: one BVH over all triangles and spheres of a scene.
pub struct BvhAccel {
    nodes: Nodes,
    /// Primitive records in BVH order, in world units times `scale`.
    prims: Vec<Prim>,
    layout: BvhLayout,
    /// The power of two the scene is stored scaled by ([`storage_scale`]), and its inverse.
    scale: f32,
    unscale: f32,
}

impl BvhAccel {
    /// Builds the default layout ([`BvhLayout::Cwbvh`]).
    pub fn build(shapes: &[Shape<'_>]) -> crate::Result<Self> {
        Self::build_with_layout(shapes, BvhLayout::default())
    }

    /// Builds the given layout over `shapes`; `geom_id` is the index into `shapes`.
    pub fn build_with_layout(shapes: &[Shape<'_>], layout: BvhLayout) -> crate::Result<Self> {
        let mut prims = collect_prims(shapes)?;
        let scale = storage_scale(extent(&prims));
        if scale != 1.0 {
            prims.iter_mut().for_each(|p| p.scale(scale));
        }
        let aabbs: Vec<Aabb> = prims.iter().map(Prim::aabb).collect();
        let mut build_time = Duration::ZERO;
        let (nodes, order) = if prims.is_empty() {
            (None, Vec::new())
        } else {
            match layout {
                BvhLayout::Bvh2 => {
                    let bvh =
                        obvhs::bvh2::builder::build_bvh2(&aabbs, BUILD_PARAMS, &mut build_time);
                    let order = bvh.primitive_indices.clone();
                    (Some(Nodes::Bvh2(bvh)), order)
                }
                BvhLayout::Cwbvh => {
                    let bvh =
                        obvhs::cwbvh::builder::build_cwbvh(&aabbs, BUILD_PARAMS, &mut build_time);
                    let order = bvh.primitive_indices.clone();
                    (Some(Nodes::Cwbvh(bvh)), order)
                }
            }
        };
        let prims = order.iter().map(|&i| prims[i as usize]).collect();
        Ok(BvhAccel {
            nodes: nodes.unwrap_or(Nodes::Bvh2(Bvh2::default())),
            prims,
            layout,
            scale,
            unscale: 1.0 / scale,
        })
    }

    /// The node layout in use.
    pub fn layout(&self) -> BvhLayout {
        self.layout
    }

    #[inline(always)]
    fn closest(&self, ray: &Ray) -> Option<Hit> {
        if self.prims.is_empty() {
            return None;
        }
        let o = Vec3A::from(ray.origin) * self.scale;
        let d: Vec3A = ray.dir.into();
        let tnear = ray.tnear * self.scale;
        let oray = obvhs::ray::Ray::new(o, d, tnear, ray.tfar * self.scale);
        let mut hit = RayHit::none();
        let mut best = MISS;
        let mut best_prim = 0usize;
        let mut test = |r: &obvhs::ray::Ray, id: usize| {
            let c = self.prims[id].intersect(o, d, tnear, r.tmax);
            if c.t < r.tmax {
                best = c;
                best_prim = id;
            }
            c.t
        };
        let found = match &self.nodes {
            Nodes::Bvh2(b) => b.ray_traverse(oray, &mut hit, &mut test),
            Nodes::Cwbvh(b) => b.ray_traverse(oray, &mut hit, &mut test),
        };
        if !found || !best.t.is_finite() {
            return None;
        }
        let p = &self.prims[best_prim];
        Some(Hit {
            t: best.t * self.unscale,
            geom_id: p.geom_id,
            prim_id: p.prim_id,
            u: best.u,
            v: best.v,
        })
    }

    #[inline(always)]
    fn any(&self, ray: &Ray) -> bool {
        if self.prims.is_empty() {
            return false;
        }
        let o = Vec3A::from(ray.origin) * self.scale;
        let d: Vec3A = ray.dir.into();
        let (tnear, tfar) = (ray.tnear * self.scale, ray.tfar * self.scale);
        let oray = obvhs::ray::Ray::new(o, d, tnear, tfar);
        let test = |_: &obvhs::ray::Ray, id: usize| self.prims[id].intersect(o, d, tnear, tfar).t;
        let miss = match &self.nodes {
            Nodes::Bvh2(b) => b.ray_traverse_miss(oray, test),
            Nodes::Cwbvh(b) => b.ray_traverse_miss(oray, test),
        };
        !miss
    }
}

/// The largest side of the primitives' bounding box (0 for none).
fn extent(prims: &[Prim]) -> f32 {
    let (mut lo, mut hi) = (Vec3A::splat(f32::INFINITY), Vec3A::splat(f32::NEG_INFINITY));
    for p in prims {
        let b = p.aabb();
        (lo, hi) = (lo.min(b.min), hi.max(b.max));
    }
    if prims.is_empty() {
        0.0
    } else {
        (hi - lo).max_element()
    }
}

/// Turns shapes into primitive records, rejecting non-finite data and bad indices.
fn collect_prims(shapes: &[Shape<'_>]) -> crate::Result<Vec<Prim>> {
    let mut prims = Vec::new();
    for (geom_id, shape) in shapes.iter().enumerate() {
        let geom_id = geom_id as u32;
        match *shape {
            Shape::Triangles { positions, indices } => {
                prims.reserve(indices.len());
                for (prim_id, tri) in indices.iter().enumerate() {
                    let mut p = [Vec3::ZERO; 3];
                    for (k, &i) in tri.iter().enumerate() {
                        p[k] = *positions.get(i as usize).ok_or_else(|| {
                            crate::Error::invalid(format!(
                                "geometry {geom_id}: triangle {prim_id} uses vertex {i}, but there are {} vertices",
                                positions.len()
                            ))
                        })?;
                        if !p[k].is_finite() {
                            return Err(crate::Error::invalid(format!(
                                "geometry {geom_id}: vertex {i} is not finite"
                            )));
                        }
                    }
                    prims.push(Prim::triangle(p[0], p[1], p[2], geom_id, prim_id as u32));
                }
            }
            Shape::Sphere { center, radius } => {
                if !(center.is_finite() && radius.is_finite() && radius > 0.0) {
                    return Err(crate::Error::invalid(format!(
                        "geometry {geom_id}: sphere needs a finite centre and a positive radius"
                    )));
                }
                prims.push(Prim::sphere(center, radius, geom_id));
            }
        }
    }
    Ok(prims)
}

/// obvhs traverses one ray at a time (it has no packets), so the batch methods
/// (`intersect_many`, `occluded_many`, ...) keep their defaults: a batch of its own would only
/// loop over the single-ray queries as they do.
impl Traverse for BvhAccel {
    fn intersect(&self, ray: &Ray) -> Option<Hit> {
        self.closest(ray)
    }
    fn occluded(&self, ray: &Ray) -> bool {
        self.any(ray)
    }
    fn name(&self) -> &'static str {
        "bvh"
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sphere_from_inside_finds_far_side() {
        let c = intersect_sphere(Vec3A::ZERO, 1.0, Vec3A::ZERO, Vec3A::X, 1e-4, f32::INFINITY);
        assert!((c.t - 1.0).abs() < 1e-6);
        let c = intersect_sphere(
            Vec3A::new(-3.0, 0.0, 0.0),
            1.0,
            Vec3A::ZERO,
            Vec3A::X,
            0.0,
            f32::INFINITY,
        );
        assert!(c.t.is_infinite());
    }

    #[test]
    fn both_layouts_agree_with_brute_force() {
        // A small grid of triangles and a sphere; random rays; BVH vs brute force.
        let mut positions = Vec::new();
        let mut indices = Vec::new();
        for i in 0..10 {
            for j in 0..10 {
                let base = positions.len() as u32;
                let (x, y) = (i as f32, j as f32);
                positions.push(Vec3::new(x, y, (x * 0.3).sin()));
                positions.push(Vec3::new(x + 1.0, y, (y * 0.2).cos()));
                positions.push(Vec3::new(x, y + 1.0, 0.5));
                indices.push([base, base + 1, base + 2]);
            }
        }
        let shapes = [
            Shape::Triangles {
                positions: &positions,
                indices: &indices,
            },
            Shape::Sphere {
                center: Vec3::new(5.0, 5.0, 3.0),
                radius: 1.5,
            },
        ];
        let mut rng = crate::rng::Rng::new(7, 0);
        for layout in [BvhLayout::Bvh2, BvhLayout::Cwbvh] {
            let accel = BvhAccel::build_with_layout(&shapes, layout).unwrap();
            let prims = collect_prims(&shapes).unwrap();
            for _ in 0..2000 {
                let o = Vec3::new(rng.uniform() * 12.0 - 1.0, rng.uniform() * 12.0 - 1.0, 6.0);
                let target = Vec3::new(rng.uniform() * 10.0, rng.uniform() * 10.0, 0.0);
                let ray = Ray::new(o, target - o);
                let brute = prims
                    .iter()
                    .map(|p| (p.intersect(o.into(), ray.dir.into(), 0.0, f32::INFINITY), p))
                    .min_by(|a, b| a.0.t.total_cmp(&b.0.t))
                    .filter(|(c, _)| c.t.is_finite());
                let got = accel.intersect(&ray);
                match (got, brute) {
                    (None, None) => {}
                    (Some(h), Some((c, p))) => {
                        assert_eq!((h.geom_id, h.prim_id), (p.geom_id, p.prim_id));
                        assert_eq!(h.t, c.t);
                        assert!(accel.occluded(&ray));
                    }
                    other => panic!("{layout:?}: mismatch {other:?}", other = other.0),
                }
            }
        }
    }

    /// A hit 5·10⁻⁵ from the ray's origin, closer than obvhs' 10⁻⁴: found in a scene a hundredth
    /// of a unit across (stored scaled up), as in the same scene at 2¹⁰ times its size (stored
    /// as given); and the far side of a sphere 2.5·10⁻³ in radius from its centre.
    #[test]
    fn hits_closer_than_obvhs_epsilon_are_found_in_small_scenes() {
        for (size, scale) in [(0.01f32, 8192.0), (0.01 * 1024.0, 1.0)] {
            let positions = [
                Vec3::new(0.0, 0.0, 0.0),
                Vec3::new(size, 0.0, 0.0),
                Vec3::new(0.0, size, 0.0),
            ];
            let shapes = [
                Shape::Triangles {
                    positions: &positions,
                    indices: &[[0, 1, 2]],
                },
                Shape::Sphere {
                    center: Vec3::new(0.0, 0.0, size),
                    radius: size / 4.0,
                },
            ];
            let height = 5e-5 * size / 0.01;
            for layout in [BvhLayout::Bvh2, BvhLayout::Cwbvh] {
                let accel = BvhAccel::build_with_layout(&shapes, layout).unwrap();
                assert_eq!(accel.scale, scale);
                // (Not `-Vec3::Z`: obvhs' CWBVH misses rays with a −0 component.)
                let ray = Ray::new(
                    Vec3::new(size / 4.0, size / 4.0, height),
                    Vec3::new(0.0, 0.0, -1.0),
                );
                let hit = accel
                    .intersect(&ray)
                    .unwrap_or_else(|| panic!("{layout:?} at {size}: no triangle below"));
                assert_eq!(hit.geom_id, 0);
                assert!((hit.t / height - 1.0).abs() < 1e-5, "{layout:?} at {size}");
                assert!(accel.occluded(&ray));
                // From inside the sphere, its far side.
                let ray = Ray::new(Vec3::new(0.0, 0.0, size), Vec3::X);
                let hit = accel.intersect(&ray).expect("the sphere around");
                assert_eq!(hit.geom_id, 1);
                assert!(
                    (hit.t / (size / 4.0) - 1.0).abs() < 1e-5,
                    "{layout:?} at {size}"
                );
            }
        }
    }

    #[test]
    fn storage_scale_is_a_power_of_two_for_small_scenes_only() {
        assert_eq!(storage_scale(0.0), 1.0);
        assert_eq!(storage_scale(f32::NAN), 1.0);
        assert_eq!(storage_scale(UNSCALED_EXTENT), 1.0);
        assert_eq!(storage_scale(1e6), 1.0);
        assert_eq!(storage_scale(0.25), 256.0);
        assert!(storage_scale(1e-3) * 1e-3 >= SCALED_EXTENT);
        assert_eq!(storage_scale(1e-30), 2f32.powi(100));
    }
}
