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
mod tests;
