//! The law of reflection.

use glam::{Vec3, Vec3A};

/// Mirror reflection of `wo` about the normal `n`: **r = −wo + 2 (wo·n) n**.
///
/// `wo` points away from the surface (towards the viewer) and the result points away from the
/// surface too, on the same side as `wo`, with the same angle to the normal. `n` must be unit
/// length; its orientation does not matter (flipping `n` gives the same result). A unit `wo`
/// gives a unit result.
#[inline]
pub fn reflect(wo: Vec3, n: Vec3) -> Vec3 {
    reflect_arriving((-wo).into(), n.into(), wo.dot(n)).into()
}

/// The law of reflection for a ray arriving along `d` (towards the surface) at the unit normal
/// `n` on its side, with **cos θ_i = −d·n** already known: **r = d + 2 cos θ_i n** — [`reflect`]
/// with wo = −d, in SIMD registers.
#[inline]
pub fn reflect_arriving(d: Vec3A, n: Vec3A, cos_i: f32) -> Vec3A {
    d + (2.0 * cos_i) * n
}

#[cfg(test)]
mod tests {
    use super::*;

    fn assert_close(a: Vec3, b: Vec3, tol: f32) {
        assert!((a - b).abs().max_element() <= tol, "{a} != {b}");
    }

    #[test]
    fn arriving_form_matches_reflect() {
        let n = Vec3::new(0.3, 0.9, -0.2).normalize();
        for wo in [Vec3::new(0.5, 0.5, 0.1), Vec3::new(-0.9, 0.1, 0.3), Vec3::Y] {
            let wo = wo.normalize();
            let r = reflect_arriving((-wo).into(), n.into(), wo.dot(n));
            assert_eq!(Vec3::from(r), reflect(wo, n));
        }
    }

    #[test]
    fn normal_incidence_returns_along_the_normal() {
        let n = Vec3::Y;
        assert_close(reflect(Vec3::Y, n), Vec3::Y, 1e-7);
    }

    #[test]
    fn angle_is_preserved_and_tangent_flips() {
        let n = Vec3::new(0.3, 0.9, -0.2).normalize();
        for wo in [
            Vec3::new(0.5, 0.5, 0.1),
            Vec3::new(-0.9, 0.1, 0.3),
            Vec3::new(0.0, 1.0, 0.0),
        ] {
            let wo = wo.normalize();
            let r = reflect(wo, n);
            assert!((r.length() - 1.0).abs() < 1e-6);
            // Same angle to the normal, same side.
            assert!((r.dot(n) - wo.dot(n)).abs() < 1e-6);
            // Tangential components are opposite: r + wo is along n.
            assert!((r + wo).cross(n).length() < 1e-6);
            // Coplanar with wo and n.
            assert!(r.dot(wo.cross(n)).abs() < 1e-6);
        }
    }

    #[test]
    fn normal_orientation_does_not_matter() {
        let n = Vec3::new(0.1, 1.0, 0.4).normalize();
        let wo = Vec3::new(0.7, 0.2, -0.3).normalize();
        assert_close(reflect(wo, n), reflect(wo, -n), 1e-6);
    }
}
