//! Surface parameterisations: the texture coordinates `(u, v)` of a hit and the tangent
//! ∂p/∂u, as Mitsuba 3 and pbrt-v4 define them for each shape.
//!
//! - Triangle meshes with texture coordinates: the vertices' `(u, v)` interpolated with the
//!   barycentrics, and ∂p/∂u from the triangle's positions and `(u, v)` ([`triangle_dpdu`]).
//! - Triangle meshes without: `(u, v)` = the barycentrics `(b1, b2)` of
//!   `p = (1 − b1 − b2) p0 + b1 p1 + b2 p2`, so ∂p/∂u = p1 − p0 (Mitsuba's choice).
//! - Quads: `(0, 0)` at the corner, `(1, 0)` at corner + edge1, `(1, 1)`, `(0, 1)` at
//!   corner + edge2 (Mitsuba's `rectangle`), so ∂p/∂u = edge1: [`QUAD_UVS`].
//! - Spheres: [`sphere_uv`] and [`sphere_dpdu`], about the world axes through the centre.

use glam::{Vec2, Vec3A};
use std::f32::consts::{PI, TAU};

/// The texture coordinates of a quad's corners, in the order `corner`, `corner + edge1`,
/// `corner + edge1 + edge2`, `corner + edge2`.
pub const QUAD_UVS: [Vec2; 4] = [
    Vec2::new(0.0, 0.0),
    Vec2::new(1.0, 0.0),
    Vec2::new(1.0, 1.0),
    Vec2::new(0.0, 1.0),
];

/// Below this |det| of a triangle's texture-coordinate edges its `(u, v)` are taken as
/// degenerate (pbrt-v4's bound).
const DEGENERATE_UV: f32 = 1e-9;

/// ∂p/∂u of the triangle `p` with texture coordinates `t` (pbrt-v4's formula): with
/// Δuv₀₂ = t0 − t2, Δuv₁₂ = t1 − t2, Δp₀₂ = p0 − p2, Δp₁₂ = p1 − p2 and
/// det = Δu₀₂ Δv₁₂ − Δv₀₂ Δu₁₂,
///
/// ∂p/∂u = (Δv₁₂ Δp₀₂ − Δv₀₂ Δp₁₂) / det.
///
/// Where `(u, v)` are degenerate (|det| < 10⁻⁹, or the quotient not finite) it is the edge
/// p1 − p0, the tangent of the barycentric parameterisation, so that an anisotropic surface
/// still has a consistent frame; zero only for a triangle whose first edge is zero.
#[inline]
pub fn triangle_dpdu(p: [Vec3A; 3], t: [Vec2; 3]) -> Vec3A {
    let (duv02, duv12) = (t[0] - t[2], t[1] - t[2]);
    let det = duv02.x * duv12.y - duv02.y * duv12.x;
    let dpdu = (duv12.y * (p[0] - p[2]) - duv02.y * (p[1] - p[2])) / det;
    if det.abs() < DEGENERATE_UV || !dpdu.is_finite() {
        p[1] - p[0]
    } else {
        dpdu
    }
}

/// The texture coordinates of the point at unit offset `n` from a sphere's centre (Mitsuba's
/// `sphere`): u = φ / 2π with φ = atan2(n_y, n_x) in [0, 2π), v = θ / π with θ = acos(n_z).
#[inline]
pub fn sphere_uv(n: Vec3A) -> Vec2 {
    let phi = n.y.atan2(n.x);
    let phi = if phi < 0.0 { phi + TAU } else { phi };
    let theta = n.z.clamp(-1.0, 1.0).acos();
    Vec2::new(phi / TAU, theta / PI)
}

/// ∂p/∂u at offset `d` (not normalised: radius × unit normal) from a sphere's centre, for
/// [`sphere_uv`]: ∂p/∂u = 2π (−d_y, d_x, 0). Zero at the poles, where u is undefined.
#[inline]
pub fn sphere_dpdu(d: Vec3A) -> Vec3A {
    TAU * Vec3A::new(-d.y, d.x, 0.0)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The point of a sphere of radius `r` at the origin with texture coordinates `uv`.
    fn sphere_point(r: f32, uv: Vec2) -> Vec3A {
        let (phi, theta) = (uv.x * TAU, uv.y * PI);
        r * Vec3A::new(
            theta.sin() * phi.cos(),
            theta.sin() * phi.sin(),
            theta.cos(),
        )
    }

    #[test]
    fn sphere_uv_inverts_the_parameterisation_and_dpdu_is_its_derivative() {
        let r = 2.5;
        for &(u, v) in &[(0.1, 0.3), (0.6, 0.5), (0.9, 0.8), (0.25, 0.1), (0.0, 0.5)] {
            let uv = Vec2::new(u, v);
            let p = sphere_point(r, uv);
            let back = sphere_uv(p / r);
            assert!((back - uv).abs().max_element() < 1e-5, "{uv} → {back}");
            // Central differences of p(u, v) along u.
            let h = 1e-3;
            let fd = (sphere_point(r, uv + Vec2::new(h, 0.0))
                - sphere_point(r, uv - Vec2::new(h, 0.0)))
                / (2.0 * h);
            let dpdu = sphere_dpdu(p);
            assert!(
                (fd - dpdu).length() < 1e-3 * dpdu.length().max(1.0),
                "{fd} vs {dpdu}"
            );
        }
    }

    #[test]
    fn sphere_uv_axes_are_mitsubas() {
        // +z is the pole v = 0, +x is u = 0, +y is u = 1/4, −z is v = 1.
        assert!((sphere_uv(Vec3A::Z) - Vec2::new(0.0, 0.0)).length() < 1e-6);
        assert!((sphere_uv(Vec3A::X) - Vec2::new(0.0, 0.5)).length() < 1e-6);
        assert!((sphere_uv(Vec3A::Y) - Vec2::new(0.25, 0.5)).length() < 1e-6);
        assert!((sphere_uv(-Vec3A::Y) - Vec2::new(0.75, 0.5)).length() < 1e-6);
        assert!((sphere_uv(-Vec3A::Z).y - 1.0).abs() < 1e-6);
        // u wraps into [0, 1): just below the +x axis on the −y side is u near 1.
        let u = sphere_uv(Vec3A::new(1.0, -1e-3, 0.0).normalize()).x;
        assert!((0.99..1.0).contains(&u), "{u}");
    }

    #[test]
    fn triangle_dpdu_is_the_derivative_of_position_along_u() {
        let p = [
            Vec3A::new(0.3, -1.0, 2.0),
            Vec3A::new(2.0, 0.5, 1.0),
            Vec3A::new(-0.5, 1.5, 0.2),
        ];
        let t = [
            Vec2::new(0.1, 0.2),
            Vec2::new(0.9, 0.3),
            Vec2::new(0.4, 0.8),
        ];
        // p as an affine function of uv: solve for the barycentrics of (u, v), then mix.
        let at = |uv: Vec2| {
            let (e1, e2, d) = (t[1] - t[0], t[2] - t[0], uv - t[0]);
            let det = e1.x * e2.y - e1.y * e2.x;
            let b1 = (d.x * e2.y - d.y * e2.x) / det;
            let b2 = (e1.x * d.y - e1.y * d.x) / det;
            (1.0 - b1 - b2) * p[0] + b1 * p[1] + b2 * p[2]
        };
        let uv = Vec2::new(0.45, 0.4);
        let h = 1e-2;
        let fd = (at(uv + Vec2::new(h, 0.0)) - at(uv - Vec2::new(h, 0.0))) / (2.0 * h);
        let dpdu = triangle_dpdu(p, t);
        assert!((fd - dpdu).length() < 1e-3, "{fd} vs {dpdu}");
    }

    #[test]
    fn degenerate_uvs_give_the_first_edge() {
        let p = [
            Vec3A::ZERO,
            Vec3A::new(2.0, 0.0, 0.0),
            Vec3A::new(0.0, 3.0, 0.0),
        ];
        let same = [Vec2::splat(0.5); 3];
        assert_eq!(triangle_dpdu(p, same), p[1] - p[0]);
        let collinear = [Vec2::ZERO, Vec2::new(1.0, 1.0), Vec2::new(2.0, 2.0)];
        assert_eq!(triangle_dpdu(p, collinear), p[1] - p[0]);
    }

    #[test]
    fn quad_uvs_make_edge1_the_u_tangent() {
        let (c, e1, e2) = (
            Vec3A::new(1.0, 2.0, 3.0),
            Vec3A::new(2.0, 0.0, 0.0),
            Vec3A::new(0.0, 0.0, -4.0),
        );
        let p = [c, c + e1, c + e1 + e2, c + e2];
        let t = QUAD_UVS;
        // Both of the quad's triangles, as `Scene::build` makes them.
        assert!((triangle_dpdu([p[0], p[1], p[2]], [t[0], t[1], t[2]]) - e1).length() < 1e-6);
        assert!((triangle_dpdu([p[0], p[2], p[3]], [t[0], t[2], t[3]]) - e1).length() < 1e-6);
    }
}
