//! The χ² test of a BSDF's `sample` against its `pdf` ([`crate::sampling::chi2`], the
//! machinery every direction sampler's test shares), in the manner of Mitsuba's `chi2.py` and
//! pbrt-v4's BSDF tests.

use glam::Vec3;

use super::SurfaceBsdf;
use crate::sampling::chi2::test_fns;
pub use crate::sampling::chi2::Chi2;

/// Runs the test of `bsdf` for `wo` with `n` samples from the seeded stream `seed`.
pub fn test(bsdf: &SurfaceBsdf, wo: Vec3, n: usize, seed: u64) -> Chi2 {
    test_fns(
        |ul, u| {
            bsdf.sample(wo, ul, u)
                .filter(|s| !s.lobe.is_specular())
                .map(|s| s.wi)
        },
        |wi| bsdf.pdf(wo, wi),
        n,
        seed,
    )
}
