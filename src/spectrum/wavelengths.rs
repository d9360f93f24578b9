//! The four wavelengths a camera path carries (hero-wavelength sampling).
//!
//! A path samples a hero wavelength λ₀ and three companions rotated by a quarter of the range
//! (Wilkie et al. 2014, "Hero wavelength spectral sampling"; the scheme of pbrt-v4's
//! `SampledWavelengths`). Every lane is individually distributed with the same marginal
//! density, so each lane alone gives an unbiased estimate and their average is one too, with
//! lower variance: the lanes are stratified over the range.

use super::cie::{LAMBDA_MAX, LAMBDA_MIN};
use glam::Vec4;

/// Number of wavelengths per path.
pub const N_LANES: usize = 4;

/// Width of the spectral range, nm.
const RANGE: f32 = LAMBDA_MAX - LAMBDA_MIN;

/// The rotation between lanes, `Δ = (λ_max − λ_min) / 4 = 117.5` nm.
pub const LANE_SPACING: f32 = RANGE / N_LANES as f32;

/// Parameters of the "visible" wavelength density `p(λ) ∝ sech²(B(λ − C))` (the shape pbrt-v4
/// uses for `SampleVisibleWavelengths`): `B` in 1/nm, `C` (its peak) in nm.
const VIS_B: f64 = 0.0072;
const VIS_C: f64 = 538.0;

/// Four wavelengths (nm) and the density (1/nm) each was sampled with.
///
/// A lane whose `pdf` is 0 has been terminated (see [`Wavelengths::terminate_secondary`]) and
/// contributes nothing to [`to_xyz`](super::to_xyz).
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Wavelengths {
    lambda: [f32; N_LANES],
    pdf: [f32; N_LANES],
}

impl Wavelengths {
    /// Uniform hero-wavelength sampling (pbrt-v4's rotation scheme):
    ///
    /// * `λ₀ = λ_min + u·(λ_max − λ_min)`,
    /// * `λ_j = λ₀ + j·Δ`, `Δ = 117.5` nm, minus `(λ_max − λ_min)` if it exceeds `λ_max`,
    /// * `pdf_j = 1 / (λ_max − λ_min) = 1/470` nm⁻¹ for every lane.
    ///
    /// `u` should be in `[0, 1)`; values outside are clamped, NaN counts as 0. Stratifying `u`
    /// over a pixel's samples stratifies all four lanes.
    #[cfg(test)]
    pub fn sample(u: f32) -> Self {
        let u = sanitize_u(u);
        let hero = LAMBDA_MIN + u * RANGE;
        let mut lambda = [hero; N_LANES];
        for (j, l) in lambda.iter_mut().enumerate().skip(1) {
            let mut v = hero + j as f32 * LANE_SPACING;
            if v > LAMBDA_MAX {
                v -= RANGE;
            }
            *l = v.clamp(LAMBDA_MIN, LAMBDA_MAX);
        }
        Wavelengths {
            lambda,
            pdf: [1.0 / RANGE; N_LANES],
        }
    }

    /// Importance sampling of the visible range: each lane `j` uses the rotated sample
    /// `u_j = frac(u + j/4)` and the inverse CDF of the truncated density
    ///
    /// `p(λ) = B / (T₁ − T₀) · sech²(B(λ − C))` on `[λ_min, λ_max]`, with `B = 0.0072` nm⁻¹,
    /// `C = 538` nm, `T₀ = tanh(B(λ_min − C))`, `T₁ = tanh(B(λ_max − C))`,
    ///
    /// i.e. `λ_j = C + artanh(T₀ + u_j·(T₁ − T₀)) / B`. The density roughly follows the CMFs'
    /// envelope, so fewer lanes land in the deep red and violet where `x̄, ȳ, z̄ ≈ 0`. The
    /// rotation is done in `u`, so the lanes are stratified in the CDF.
    ///
    /// The inverse CDF is tabulated at 4097 knots `λ_i = F⁻¹(i/4096)` (in f64, once) and
    /// interpolated linearly — no transcendental function per path. The density this samples is
    /// therefore piecewise constant, `p_i = (1/4096) / (λ_{i+1} − λ_i)` on knot interval `i`,
    /// within 0.75 % of `p(λ)` (at the ends of the range, where the knots are up to 1.06 nm
    /// apart); that exact density is the lane's `pdf`. These are the wavelengths of
    /// [`LaneSample::new`]`(u)` (the renderer's form), reordered hero first.
    #[cfg(test)]
    pub fn sample_visible(u: f32) -> Self {
        let s = LaneSample::new(u);
        // The lanes of `LaneSample` are in quarter order; the hero's comes first here.
        let (lambda, pdf) = (s.lambda().to_array(), s.pdf().to_array());
        let lane = |j: usize| (s.hero() + j) % N_LANES;
        Wavelengths {
            lambda: std::array::from_fn(|j| lambda[lane(j)]),
            pdf: std::array::from_fn(|j| pdf[lane(j)]),
        }
    }

    /// Four given wavelengths (nm) and their densities (1/nm).
    pub(super) fn from_parts(lambda: [f32; N_LANES], pdf: [f32; N_LANES]) -> Self {
        Wavelengths { lambda, pdf }
    }

    /// The four wavelengths, nm; lane 0 is the hero.
    #[inline]
    pub fn lambda(&self) -> [f32; N_LANES] {
        self.lambda
    }

    /// The per-lane densities, 1/nm (0 for terminated lanes).
    #[inline]
    #[cfg(test)]
    pub fn pdf(&self) -> [f32; N_LANES] {
        self.pdf
    }

    /// The hero wavelength, nm (the one that survives [`terminate_secondary`](Self::terminate_secondary)).
    #[inline]
    #[cfg(test)]
    pub fn hero(&self) -> f32 {
        self.lambda[0]
    }

    /// Keeps only the hero wavelength, as pbrt-v4's `TerminateSecondary`: call it when the path
    /// meets a wavelength-dependent direction choice (dispersive refraction), after which the
    /// companions' radiance is no longer a valid sample (their path would have gone elsewhere).
    ///
    /// Sets `pdf_j = 0` for `j = 1..3` and divides the hero's pdf by 4. The estimator
    /// [`to_xyz`](super::to_xyz) averages `L_l·cmf(λ_l)/pdf_l` over **all four** lanes,
    /// skipping lanes with `pdf = 0`, so after termination it returns
    /// `¼·L₀·cmf(λ₀)/(pdf₀/4) = L₀·cmf(λ₀)/pdf₀`: the single-wavelength estimator of the hero,
    /// unbiased because the hero's marginal density is `pdf₀`. The integrator keeps computing
    /// all four lanes (no need to zero the companions' throughput; their values are ignored)
    /// and must use the pdfs from this struct, never cached copies. Idempotent.
    #[cfg(test)]
    pub fn terminate_secondary(&mut self) {
        if self.secondary_terminated() {
            return;
        }
        for p in &mut self.pdf[1..] {
            *p = 0.0;
        }
        self.pdf[0] /= N_LANES as f32;
    }

    /// Whether [`terminate_secondary`](Self::terminate_secondary) has been called.
    #[inline]
    #[cfg(test)]
    pub fn secondary_terminated(&self) -> bool {
        self.pdf[1..].iter().all(|&p| p == 0.0)
    }
}

/// Clamps a sample to `[0, 1]` (NaN → 0).
#[inline(always)]
fn sanitize_u(u: f32) -> f32 {
    if u > 0.0 {
        u.min(1.0)
    } else {
        0.0
    }
}

/// The four wavelengths of `Wavelengths::sample_visible` in the compact form the renderer
/// carries per path (8 bytes): the hero sample `u` as a knot interval of the tabulated inverse
/// CDF and a position `f` in it.
///
/// The lanes are rotated by a quarter in `u` and the table has N = 4096 intervals, a
/// multiple of 4, so lane `ℓ` lies in interval `e + ℓ·N/4` (`e < N/4`) at the *same* position
/// `f` for all four lanes. The lanes are kept in this quarter order — lane `ℓ` is the one whose
/// `u` lies in `[ℓ/4, (ℓ+1)/4)` — and [`hero`](Self::hero) says which of them the hero is. So
/// everything a path needs at its wavelengths is a linear interpolation with one weight `f`
/// between two rows of a table indexed by `e` ([`crate::spectrum::LaneTable`]), the same for
/// every lane: no per-lane index, no transpose.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct LaneSample {
    interval: u16,
    hero: u16,
    f: f32,
}

/// Knot intervals per quarter of the hero sample's range.
const QUARTER_KNOTS: usize = VISIBLE_KNOTS / N_LANES;

impl LaneSample {
    /// The sample of hero sample `u` (`[0, 1)`; clamped, NaN counts as 0).
    #[inline(always)]
    pub fn new(u: f32) -> Self {
        let x = sanitize_u(u) * VISIBLE_KNOTS as f32;
        let i = (x as u32).min(VISIBLE_KNOTS as u32 - 1);
        LaneSample {
            interval: (i % QUARTER_KNOTS as u32) as u16,
            hero: (i / QUARTER_KNOTS as u32) as u16,
            f: x - i as f32,
        }
    }

    /// The knot interval `e` of lane 0 (lane `ℓ`'s is `e + ℓ·N/4`), `0 ≤ e < N/4`.
    #[inline]
    pub fn interval(&self) -> usize {
        self.interval as usize
    }

    /// The position of every lane within its knot interval, in `[0, 1]`.
    #[inline]
    pub fn position(&self) -> f32 {
        self.f
    }

    /// The lane that holds the hero wavelength.
    #[inline]
    pub fn hero(&self) -> usize {
        self.hero as usize
    }

    /// The four wavelengths, nm, in quarter order.
    pub fn lambda(&self) -> Vec4 {
        let e = self.interval();
        let (a, b) = (
            Self::interval_lambda(e, false),
            Self::interval_lambda(e, true),
        );
        (a + self.f * (b - a)).clamp(Vec4::splat(LAMBDA_MIN), Vec4::splat(LAMBDA_MAX))
    }

    /// The density (1/nm) each lane was sampled with, in quarter order.
    pub fn pdf(&self) -> Vec4 {
        Self::interval_pdf(self.interval())
    }

    /// Knot intervals per lane: [`interval`](Self::interval) is below this.
    pub const INTERVALS: usize = QUARTER_KNOTS;

    /// The lanes' wavelengths (nm, quarter order) at the start of knot interval `e` of lane 0
    /// (`end` false) or at its end: [`lambda`](Self::lambda) is linear in
    /// [`position`](Self::position) between the two.
    pub fn interval_lambda(e: usize, end: bool) -> Vec4 {
        let t = &*VISIBLE_TABLE;
        Vec4::from_array(std::array::from_fn(|l| {
            t.lambda[Self::lane_knot(e, l) + end as usize]
        }))
    }

    /// The lanes' densities (1/nm, quarter order) on knot interval `e` of lane 0: the
    /// [`pdf`](Self::pdf) of every sample in that interval.
    pub fn interval_pdf(e: usize) -> Vec4 {
        let t = &*VISIBLE_TABLE;
        Vec4::from_array(std::array::from_fn(|l| t.pdf[Self::lane_knot(e, l)]))
    }

    /// The knot interval of lane `l` when lane 0's is `e`.
    #[inline]
    fn lane_knot(e: usize, l: usize) -> usize {
        e.min(QUARTER_KNOTS - 1) + l * QUARTER_KNOTS
    }
}

/// `(T₀, T₁) = (tanh(B(λ_min − C)), tanh(B(λ_max − C)))`, computed once.
fn visible_t_range() -> (f64, f64) {
    static RANGE: std::sync::LazyLock<(f64, f64)> = std::sync::LazyLock::new(|| {
        (
            (VIS_B * (LAMBDA_MIN as f64 - VIS_C)).tanh(),
            (VIS_B * (LAMBDA_MAX as f64 - VIS_C)).tanh(),
        )
    });
    *RANGE
}

/// The truncated `sech²` density of `Wavelengths::sample_visible`, 1/nm (0 outside the range).
pub fn visible_pdf(lambda_nm: f64) -> f64 {
    if !(LAMBDA_MIN as f64..=LAMBDA_MAX as f64).contains(&lambda_nm) {
        return 0.0;
    }
    let (t0, t1) = visible_t_range();
    let c = (VIS_B * (lambda_nm - VIS_C)).cosh();
    VIS_B / ((t1 - t0) * c * c)
}

/// Knot intervals of the tabulated inverse CDF of [`Wavelengths::sample_visible`].
const VISIBLE_KNOTS: usize = 4096;

/// The tabulated inverse CDF: `lambda[i] = F⁻¹(i / N)` (N + 1 knots) and the density sampled
/// on each interval, `pdf[i] = (1/N) / (lambda[i+1] − lambda[i])`.
struct VisibleTable {
    lambda: [f32; VISIBLE_KNOTS + 1],
    pdf: [f32; VISIBLE_KNOTS],
}

static VISIBLE_TABLE: std::sync::LazyLock<VisibleTable> = std::sync::LazyLock::new(|| {
    let knots: Vec<f64> = (0..=VISIBLE_KNOTS)
        .map(|i| visible_inverse_cdf(i as f64 / VISIBLE_KNOTS as f64))
        .collect();
    VisibleTable {
        lambda: std::array::from_fn(|i| knots[i] as f32),
        pdf: std::array::from_fn(|i| {
            (1.0 / (VISIBLE_KNOTS as f64 * (knots[i + 1] - knots[i]))) as f32
        }),
    }
});

/// Its inverse, `λ = C + artanh(T₀ + u·(T₁ − T₀)) / B`, clamped to the range (the knots of
/// [`Wavelengths::sample_visible`]'s table).
fn visible_inverse_cdf(u: f64) -> f64 {
    let (t0, t1) = visible_t_range();
    let t = t0 + u * (t1 - t0);
    (VIS_C + t.atanh() / VIS_B).clamp(LAMBDA_MIN as f64, LAMBDA_MAX as f64)
}

#[cfg(test)]
mod tests;
