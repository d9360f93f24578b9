//! The one termination policy of the path tracer: where a path splits, where it plays Russian
//! roulette, where it ends. Every material's shading step asks it the same questions.
//!
//! Depth counts bounces: the camera ray has depth 0 and the rays leaving the `d`-th surface
//! hit depth `d + 1`. At a hit of depth `d`:
//! * `d ≥ max_depth`: the path ends (what the vertex emits still counts);
//! * `d < split`: **splitting** — a BSDF of two delta lobes (a smooth or thin dielectric) is
//!   followed along both, each with its full weight (the course's
//!   L = R L_r + (n_i/n_t)² (1 − R) L_t); any other BSDF along its one sampled direction,
//!   weighted by its sample weight, without roulette;
//! * `d ≥ split`, roulette on: one direction is sampled (a smooth dielectric reflects with
//!   probability R, the course's estimator, which is itself a roulette between its lobes), and
//!   the continuation survives with probability [`survival`] of its weight;
//! * `d ≥ split`, roulette off: the path ends.
//!
//! Inside an absorbing medium, past the split depth, a segment survives with the probability of
//! its transmittance ([`transmittance_survival`]), so that deep paths in dark media end early.

use crate::rng::Rng;
use glam::Vec4;

/// The policy's settings: [`RenderSettings`](crate::scene::RenderSettings)' `max_depth`,
/// `split` and `roulette`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Termination {
    pub max_depth: u32,
    pub split: u32,
    pub roulette: bool,
}

impl Termination {
    /// Whether a path at a hit of depth `depth` scatters on (else only its emission counts).
    #[inline]
    pub fn scatters(&self, depth: u32) -> bool {
        depth < self.max_depth && (self.roulette || depth < self.split)
    }

    /// Whether the hit follows every delta lobe of its BSDF, and no roulette applies.
    #[inline]
    pub fn splits(&self, depth: u32) -> bool {
        depth < self.split
    }
}

/// Survival probabilities within this of 1 are 1: a weight that is 1 up to rounding (a
/// refraction's (η_i/η_t)² undone by η²) must not spend a random number, or two renders that
/// differ only in rounding (the same scene at another scale) would part ways.
const CERTAIN: f32 = 1.0 - 1e-6;

/// Russian roulette with survival probability `p`: the factor 1/p by which a surviving
/// continuation's weight is multiplied, `None` if it ends. Draws a random number only where
/// survival is uncertain.
#[inline]
pub fn roulette(p: f32, rng: &mut Rng) -> Option<f32> {
    if p >= CERTAIN {
        return Some(1.0);
    }
    (p > 0.0 && rng.uniform() < p).then(|| 1.0 / p)
}

/// The survival probability of a continuation with event weight `w` (inactive lanes 0) that
/// crossed a relative index `eta` = η_t/η_i (1 for a reflection):
/// **p = min(1, η² maxₗ wₗ)**. The factor η² undoes the radiance scale (η_i/η_t)² that a
/// transmission's weight carries: it moves no energy, and a path entering glass must not be
/// killed for it (pbrt-v4's `etaScale`). A continuation that carries its whole weight (a
/// smooth dielectric's chosen lobe) always survives; a diffuse bounce survives with its
/// largest reflectance, as the course's roulette does.
#[inline]
pub fn survival(w: Vec4, eta: f32) -> f32 {
    (eta * eta * w.max_element()).min(1.0)
}

/// The survival probability of a segment with transmittance `tr` through an absorbing medium:
/// its luminance in RGB mode (`luminance` the weights of R, G, B), its mean over the active
/// lanes (`active`) in spectral mode, in [0, 1].
#[inline]
pub fn transmittance_survival(tr: Vec4, active: Vec4, luminance: Option<Vec4>) -> f32 {
    match luminance {
        Some(y) => y.dot(tr),
        None => (tr * active).element_sum() / active.element_sum(),
    }
    .clamp(0.0, 1.0)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn splitting_then_roulette_then_the_end() {
        let t = Termination {
            max_depth: 5,
            split: 2,
            roulette: true,
        };
        assert!(t.splits(0) && t.splits(1) && !t.splits(2));
        assert!(t.scatters(4) && !t.scatters(5));
        let no_roulette = Termination {
            roulette: false,
            ..t
        };
        assert!(no_roulette.scatters(1) && !no_roulette.scatters(2));
    }

    #[test]
    fn survival_is_the_largest_weight_up_to_one() {
        assert_eq!(survival(Vec4::new(0.2, 0.7, 0.4, 0.0), 1.0), 0.7);
        assert_eq!(survival(Vec4::new(1.3, 0.7, 0.4, 0.0), 1.0), 1.0);
        // Entering glass: the weight 1/1.5² is radiance scale, not loss.
        assert_eq!(survival(Vec4::splat(1.0 / 2.25), 1.5), 1.0);
        let y = Vec4::new(0.2, 0.7, 0.1, 0.0);
        let half = Vec4::splat(0.5);
        assert!((transmittance_survival(half, Vec4::ONE, Some(y)) - 0.5).abs() < 1e-6);
        let active = Vec4::new(1.0, 0.0, 0.0, 0.0);
        let tr = Vec4::new(0.25, 1.0, 1.0, 1.0);
        assert_eq!(transmittance_survival(tr, active, None), 0.25);
    }

    #[test]
    fn roulette_is_unbiased() {
        let mut rng = Rng::new(7, 0);
        for p in [0.1f32, 0.5, 0.9] {
            let n = 200_000;
            let sum: f64 = (0..n)
                .map(|_| roulette(p, &mut rng).unwrap_or(0.0) as f64)
                .sum();
            let mean = sum / n as f64;
            // The estimator's standard deviation is √((1 − p)/p / n).
            let sigma = (((1.0 - p) / p) as f64 / n as f64).sqrt();
            assert!((mean - 1.0).abs() < 5.0 * sigma, "p {p}: mean {mean}");
        }
        assert_eq!(roulette(1.0, &mut rng), Some(1.0));
        assert_eq!(roulette(0.999_999_94, &mut rng), Some(1.0));
        assert_eq!(roulette(0.0, &mut rng), None);
    }
}
