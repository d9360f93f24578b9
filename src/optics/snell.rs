//! Snell's law: the refracted direction, the special angles, and the radiance scale on crossing.

use glam::{Vec3, Vec3A, Vec4};

/// Refraction by Snell's law, **n_i sin θ_i = n_t sin θ_t**, in vector form:
///
/// **w_t = −w_i / η + (cos θ_i / η − cos θ_t) n**, with **η = n_t / n_i**,
/// **cos θ_t = √(1 − sin²θ_i / η²)**, where `n` is oriented towards `wi`.
///
/// * `wi` is a unit direction pointing **away from the surface** on the incident side (for a
///   camera path: `wo = −ray.dir`).
/// * `n` is the unit surface normal. Its orientation does not matter: it is flipped internally
///   to the side of `wi`.
/// * `eta = n_t / n_i`: the index of the side the ray goes **into** over the index of the side
///   `wi` is on (air → glass: `eta = 1.5`; glass → air: `eta = 1/1.5`).
///
/// Returns the unit transmitted direction, pointing away from the surface on the far side (the
/// direction the ray continues in), or `None` on total internal reflection
/// (sin²θ_t ≥ 1) or if `eta` is not a positive finite number.
pub fn refract(wi: Vec3, n: Vec3, eta: f32) -> Option<Vec3> {
    if !(eta > 0.0 && eta.is_finite()) {
        return None;
    }
    let cos_signed = wi.dot(n);
    let (n, cos_i) = if cos_signed < 0.0 {
        (-n, -cos_signed)
    } else {
        (n, cos_signed)
    };
    refract_arriving(Vec3A::from(-wi), n.into(), cos_i, 1.0 / eta).map(Vec3::from)
}

/// Snell's law for a ray arriving along `d` (towards the surface) at the unit normal `n` on its
/// side, with **cos θ_i = −d·n ≥ 0** already known and `inv_eta` = 1/η = n_i / n_t:
/// **w_t = d/η + (cos θ_i/η − cos θ_t) n** — [`refract`] with wi = −d, in SIMD registers;
/// `None` on total internal reflection.
#[inline]
pub fn refract_arriving(d: Vec3A, n: Vec3A, cos_i: f32, inv_eta: f32) -> Option<Vec3A> {
    let cos_t = cos_transmitted(cos_i, inv_eta)?;
    Some(d * inv_eta + (cos_i * inv_eta - cos_t) * n)
}

/// Snell's law for the cosines: **cos θ_t = √(1 − sin²θ_i / η²)**, sin²θ_i = 1 − cos²θ_i,
/// given `cos_i` = cos θ_i ≥ 0 and `inv_eta` = 1/η = n_i / n_t; `None` on total internal
/// reflection (sin²θ_t ≥ 1). [`refract`] builds the direction from it.
#[inline]
pub fn cos_transmitted(cos_i: f32, inv_eta: f32) -> Option<f32> {
    let sin2_i = (1.0 - cos_i * cos_i).max(0.0);
    let sin2_t = sin2_i * (inv_eta * inv_eta);
    if sin2_t >= 1.0 {
        return None;
    }
    Some((1.0 - sin2_t).sqrt())
}

/// The critical angle for total internal reflection, **θ_c = asin(n_t / n_i)** (radians), or
/// `None` when `n_t ≥ n_i` (no total internal reflection from this side).
pub fn critical_angle(n_i: f64, n_t: f64) -> Option<f64> {
    (n_t < n_i).then(|| (n_t / n_i).asin())
}

/// Brewster's angle, **θ_B = atan(n_t / n_i)** (radians): the angle of incidence at which the
/// parallel (p) polarised reflectance vanishes, R∥(θ_B) = 0.
pub fn brewster_angle(n_i: f64, n_t: f64) -> f64 {
    (n_t / n_i).atan()
}

/// Radiance compression on crossing an interface, **(n_i / n_t)²**, stated for the direction a
/// **camera path** travels: the path arrives in the medium of index `n_i` and continues into the
/// medium of index `n_t`.
///
/// Radiance divided by n² (basic radiance) is conserved along a ray and across a smooth
/// interface except for the Fresnel factor, so light crossing from a medium `a` into `b` has
///
/// **L_b = (n_b / n_a)² (1 − R) L_a** — radiance *increases* entering a denser medium.
///
/// Light travels opposite to the camera path, from `n_t` into `n_i`, so the radiance seen on
/// the path's incident side is `L_i = (n_i / n_t)² (1 − R) L_t`. Hence **a path tracer tracing
/// from the camera multiplies its throughput by `radiance_scale_on_transmission(n_i, n_t) · T`**
/// with `n_i` the index on the side of `wo` (where the path comes from) and `n_t` the index of
/// the side it refracts into. Example: a camera in air looking into glass (`n_i = 1`,
/// `n_t = 1.5`) sees the radiance inside the glass scaled by 1/2.25.
///
/// Paths traced from the lights (importance transport) must **not** apply this factor; and a
/// path that enters and leaves the same medium gets `(n_a/n_b)² (n_b/n_a)² = 1`, so the factor
/// only matters for paths that end (on a light or the environment) inside another medium.
pub fn radiance_scale_on_transmission(n_i: f64, n_t: f64) -> f64 {
    let ratio = n_i / n_t;
    ratio * ratio
}

/// [`radiance_scale_on_transmission`], **(n_i / n_t)²**, for four lanes at once in f32 (each
/// lane its own pair of indices), as the path tracer applies it.
#[inline]
pub fn radiance_scale_on_transmission_lanes(n_i: Vec4, n_t: Vec4) -> Vec4 {
    let ratio = n_i / n_t;
    ratio * ratio
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::Quat;

    const N_BK7: f64 = 1.5167984379;

    fn dir_at(theta_deg: f32, azimuth_deg: f32) -> Vec3 {
        let (t, p) = (theta_deg.to_radians(), azimuth_deg.to_radians());
        Vec3::new(t.sin() * p.cos(), t.cos(), t.sin() * p.sin())
    }

    #[test]
    fn obeys_snell_and_is_coplanar() {
        let n = Vec3::Y;
        for &(eta, theta) in &[
            (1.5f32, 30.0f32),
            (1.5, 80.0),
            (1.0 / 1.5, 20.0),
            (1.33, 60.0),
        ] {
            let wi = dir_at(theta, 37.0);
            let wt = refract(wi, n, eta).expect("no TIR expected");
            assert!((wt.length() - 1.0).abs() < 1e-5);
            // Transmitted to the other side.
            assert!(wt.dot(n) < 0.0);
            let sin_i = wi.cross(n).length();
            let sin_t = wt.cross(n).length();
            assert!(
                (sin_i - eta * sin_t).abs() < 1e-5,
                "{sin_i} vs {}",
                eta * sin_t
            );
            // Coplanar with wi and n.
            assert!(wt.dot(wi.cross(n)).abs() < 1e-5);
            // The tangential part keeps its direction (opposite to wi's, which points back).
            let tan_i = wi - wi.dot(n) * n;
            let tan_t = wt - wt.dot(n) * n;
            assert!(tan_i.dot(tan_t) <= 0.0);
        }
    }

    #[test]
    fn normal_incidence_goes_straight_through() {
        let wt = refract(Vec3::Y, Vec3::Y, 1.5).unwrap();
        assert!((wt - Vec3::NEG_Y).length() < 1e-6);
    }

    #[test]
    fn normal_orientation_does_not_matter() {
        let wi = dir_at(40.0, 10.0);
        let a = refract(wi, Vec3::Y, 1.5).unwrap();
        let b = refract(wi, Vec3::NEG_Y, 1.5).unwrap();
        assert!((a - b).length() < 1e-6);
    }

    #[test]
    fn total_internal_reflection_beyond_the_critical_angle() {
        let theta_c = critical_angle(N_BK7, 1.0).unwrap().to_degrees();
        assert!((theta_c - 41.24524211).abs() < 1e-7);
        let eta = (1.0 / N_BK7) as f32;
        assert!(refract(dir_at(41.0, 0.0), Vec3::Y, eta).is_some());
        assert!(refract(dir_at(41.5, 0.0), Vec3::Y, eta).is_none());
        assert!(refract(dir_at(89.0, 0.0), Vec3::Y, eta).is_none());
        assert_eq!(critical_angle(1.0, N_BK7), None);
    }

    #[test]
    fn refraction_is_reversible() {
        let wi = dir_at(50.0, 120.0);
        let wt = refract(wi, Vec3::Y, 1.5).unwrap();
        let back = refract(-wt, Vec3::Y, 1.0 / 1.5).unwrap();
        assert!((back + wi).length() < 1e-5);
    }

    /// The form for an arriving ray with its cosine known (the path tracer's) is `refract`
    /// exactly, TIR included; `cos_transmitted` is the cosine of the result.
    #[test]
    fn arriving_form_matches_refract() {
        let n = Vec3::new(0.2, 0.9, -0.1).normalize();
        for (theta, azimuth) in [(0.0f32, 0.0f32), (30.0, 37.0), (60.0, 200.0), (85.0, 10.0)] {
            let wi = Quat::from_rotation_arc(Vec3::Y, n) * dir_at(theta, azimuth);
            for eta in [1.5f32, 1.0 / 1.5, 1.33, 1.0] {
                let cos_i = wi.dot(n);
                let t = refract_arriving((-wi).into(), n.into(), cos_i, 1.0 / eta);
                assert_eq!(t.map(Vec3::from), refract(wi, n, eta), "{theta}° {eta}");
                let cos_t = cos_transmitted(cos_i, 1.0 / eta);
                assert_eq!(t.is_none(), cos_t.is_none());
                if let (Some(t), Some(cos_t)) = (t, cos_t) {
                    assert!((Vec3::from(t).dot(-n) - cos_t).abs() < 1e-6);
                }
            }
        }
    }

    #[test]
    fn invalid_eta_is_none_not_a_panic() {
        for eta in [0.0, -1.0, f32::NAN, f32::INFINITY] {
            assert_eq!(refract(Vec3::Y, Vec3::Y, eta), None);
        }
    }

    #[test]
    fn brewster_angle_of_bk7() {
        assert!((brewster_angle(1.0, N_BK7).to_degrees() - 56.60379906).abs() < 1e-7);
    }

    #[test]
    fn radiance_scale_direction() {
        // Camera path from air into glass: the radiance inside is seen dimmer.
        assert!((radiance_scale_on_transmission(1.0, 1.5) - 1.0 / 2.25).abs() < 1e-15);
        // Camera path inside glass looking out into air: light entering glass is compressed.
        assert!((radiance_scale_on_transmission(1.5, 1.0) - 2.25).abs() < 1e-15);
        // Entering and leaving the same medium cancels.
        let round =
            radiance_scale_on_transmission(1.0, N_BK7) * radiance_scale_on_transmission(N_BK7, 1.0);
        assert!((round - 1.0).abs() < 1e-15);
    }
}
