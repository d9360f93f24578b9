//! Pearson's χ² goodness-of-fit test of a BSDF's `sample` against its `pdf`, in the manner of
//! Mitsuba's `chi2.py` and pbrt-v4's BSDF tests: a histogram of sampled directions over the
//! sphere in cells of equal θ × φ against the pdf integrated over each cell (θ rather than
//! cos θ, so that lobes narrow about the poles are integrated finely enough); cells expecting
//! fewer than [`MIN_EXPECTED`] samples are pooled.

use glam::{Vec2, Vec3};

use super::SurfaceBsdf;
use crate::rng::Rng;

/// Cells in θ and in φ.
const THETA_CELLS: usize = 24;
const PHI_CELLS: usize = 48;
/// Midpoint-rule points per cell and axis for the expected counts, doubled until two
/// estimates agree (peaked lobes need many more than smooth ones).
const SUB: usize = 8;
const SUB_MAX: usize = 128;
/// Cells expecting fewer samples are pooled into one.
const MIN_EXPECTED: f64 = 5.0;

/// A test's outcome; the test failures print it whole.
#[derive(Debug, Clone, Copy)]
#[allow(dead_code)]
pub struct Chi2 {
    pub statistic: f64,
    pub dof: usize,
    pub p_value: f64,
    /// Samples drawn and samples that landed in a delta lobe or were `None`.
    pub samples: usize,
    pub not_counted: usize,
    /// ∫ pdf over the sphere (numerically).
    pub pdf_integral: f64,
}

fn cell_of(w: Vec3) -> usize {
    let c = (w.z.clamp(-1.0, 1.0).acos() / std::f32::consts::PI * THETA_CELLS as f32) as usize;
    let phi = w.y.atan2(w.x).rem_euclid(std::f32::consts::TAU);
    let p = (phi / std::f32::consts::TAU * PHI_CELLS as f32) as usize;
    c.min(THETA_CELLS - 1) * PHI_CELLS + p.min(PHI_CELLS - 1)
}

fn direction(theta: f64, phi: f64) -> Vec3 {
    let (sin, cos) = theta.sin_cos();
    Vec3::new(
        (sin * phi.cos()) as f32,
        (sin * phi.sin()) as f32,
        cos as f32,
    )
}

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

/// The test of any sampler (`sample(u_lobe, u)`: a direction, `None` for a delta lobe or no
/// sample) against a density `pdf(wi)`.
pub fn test_fns(
    sample: impl Fn(f32, Vec2) -> Option<Vec3>,
    pdf: impl Fn(Vec3) -> f32,
    n: usize,
    seed: u64,
) -> Chi2 {
    let mut observed = vec![0f64; THETA_CELLS * PHI_CELLS];
    let mut rng = Rng::new(seed, 0xC412);
    let mut not_counted = 0;
    for _ in 0..n {
        let (ul, u1, u2) = (rng.uniform(), rng.uniform(), rng.uniform());
        match sample(ul, Vec2::new(u1, u2)) {
            Some(wi) => observed[cell_of(wi)] += 1.0,
            None => not_counted += 1,
        }
    }
    let (dt, dp) = (
        std::f64::consts::PI / THETA_CELLS as f64,
        std::f64::consts::TAU / PHI_CELLS as f64,
    );
    let mut expected = vec![0f64; THETA_CELLS * PHI_CELLS];
    let mut integral = 0.0;
    for c in 0..THETA_CELLS {
        for p in 0..PHI_CELLS {
            let midpoint = |sub: usize| {
                let mut sum = 0.0;
                for i in 0..sub {
                    for j in 0..sub {
                        let theta = dt * (c as f64 + (i as f64 + 0.5) / sub as f64);
                        let phi = dp * (p as f64 + (j as f64 + 0.5) / sub as f64);
                        sum += pdf(direction(theta, phi)) as f64 * theta.sin();
                    }
                }
                sum * dt * dp / (sub * sub) as f64
            };
            let (mut sub, mut cell) = (SUB, midpoint(SUB));
            while sub < SUB_MAX {
                let finer = midpoint(2 * sub);
                let converged = (finer - cell).abs() <= 1e-3 * finer + 1e-9;
                (sub, cell) = (2 * sub, finer);
                if converged {
                    break;
                }
            }
            integral += cell;
            expected[c * PHI_CELLS + p] = cell * n as f64;
        }
    }
    let (mut statistic, mut kept) = (0.0, 0usize);
    let (mut pooled_o, mut pooled_e) = (0.0, 0.0);
    for (&o, &e) in observed.iter().zip(&expected) {
        if e < MIN_EXPECTED {
            pooled_o += o;
            pooled_e += e;
        } else {
            statistic += (o - e) * (o - e) / e;
            kept += 1;
        }
    }
    // The pooled cell; samples outside every cell of positive pdf land here too.
    if pooled_e > 0.0 {
        statistic += (pooled_o - pooled_e) * (pooled_o - pooled_e) / pooled_e;
        kept += 1;
    } else if pooled_o > 0.0 {
        statistic = f64::INFINITY;
    }
    let dof = kept.saturating_sub(1).max(1);
    Chi2 {
        statistic,
        dof,
        p_value: chi2_survival(statistic, dof),
        samples: n,
        not_counted,
        pdf_integral: integral,
    }
}

/// P(X ≥ x) for X ~ χ²(k): the regularised upper incomplete gamma Q(k/2, x/2).
pub fn chi2_survival(x: f64, k: usize) -> f64 {
    if !x.is_finite() {
        return 0.0;
    }
    gamma_q(k as f64 / 2.0, x / 2.0)
}

/// ln Γ(a) for a > 0, by Lanczos' approximation (g = 7, 9 terms; |relative error| < 1e-13).
fn ln_gamma(a: f64) -> f64 {
    const G: f64 = 7.0;
    const C: [f64; 9] = [
        0.999_999_999_999_809_9,
        676.520_368_121_885_1,
        -1_259.139_216_722_402_8,
        771.323_428_777_653_1,
        -176.615_029_162_140_6,
        12.507_343_278_686_905,
        -0.138_571_095_265_720_12,
        9.984_369_578_019_572e-6,
        1.505_632_735_149_311_6e-7,
    ];
    if a < 0.5 {
        // Reflection: Γ(a) Γ(1 − a) = π / sin(πa).
        return (std::f64::consts::PI / (std::f64::consts::PI * a).sin()).ln() - ln_gamma(1.0 - a);
    }
    let a = a - 1.0;
    let mut x = C[0];
    for (i, &c) in C.iter().enumerate().skip(1) {
        x += c / (a + i as f64);
    }
    let t = a + G + 0.5;
    0.5 * (2.0 * std::f64::consts::PI).ln() + (a + 0.5) * t.ln() - t + x.ln()
}

/// Q(a, x) = Γ(a, x)/Γ(a): the series of P for x < a + 1, else Legendre's continued fraction
/// evaluated by the modified Lentz method.
fn gamma_q(a: f64, x: f64) -> f64 {
    if x <= 0.0 {
        return 1.0;
    }
    let ln_front = a * x.ln() - x - ln_gamma(a);
    if x < a + 1.0 {
        let (mut term, mut sum, mut ap) = (1.0 / a, 1.0 / a, a);
        for _ in 0..10_000 {
            ap += 1.0;
            term *= x / ap;
            sum += term;
            if term.abs() < sum.abs() * 1e-15 {
                break;
            }
        }
        (1.0 - sum * ln_front.exp()).clamp(0.0, 1.0)
    } else {
        let tiny = 1e-300;
        let mut b = x + 1.0 - a;
        let mut c = 1.0 / tiny;
        let mut d = 1.0 / b;
        let mut h = d;
        for i in 1..10_000 {
            let an = -(i as f64) * (i as f64 - a);
            b += 2.0;
            d = an * d + b;
            if d.abs() < tiny {
                d = tiny;
            }
            c = b + an / c;
            if c.abs() < tiny {
                c = tiny;
            }
            d = 1.0 / d;
            let delta = d * c;
            h *= delta;
            if (delta - 1.0).abs() < 1e-15 {
                break;
            }
        }
        (ln_front.exp() * h).clamp(0.0, 1.0)
    }
}

#[test]
fn chi2_survival_matches_tables() {
    // Critical values: P(χ²(k) ≥ x) for (k, x, p).
    for (k, x, p) in [
        (1, 3.841_458_8, 0.05),
        (10, 18.307_038, 0.05),
        (100, 124.342_13, 0.05),
        (100, 135.806_72, 0.01),
        (1000, 1_106.969, 0.01),
        (2, 2.0, (-1.0f64).exp()),
    ] {
        let got = chi2_survival(x, k);
        assert!(
            (got - p).abs() < 1e-4 * p.max(1e-3),
            "Q({k}, {x}) = {got}, want {p}"
        );
    }
}

/// The test can fail: cosine-weighted samples against the uniform hemisphere's density, and
/// a density 10 % off, are rejected; the right density passes.
#[test]
fn chi2_rejects_a_wrong_density() {
    let cosine = |_ul: f32, u: Vec2| Some(crate::sampling::cosine_hemisphere(Vec3::Z, u.x, u.y));
    let right = |w: Vec3| w.z.max(0.0) * std::f32::consts::FRAC_1_PI;
    let uniform = |w: Vec3| {
        if w.z > 0.0 {
            0.5 * std::f32::consts::FRAC_1_PI
        } else {
            0.0
        }
    };
    let scaled = |w: Vec3| right(w) * (1.0 + 0.1 * w.x);
    assert!(test_fns(cosine, right, 100_000, 1).p_value > 1e-3);
    assert!(test_fns(cosine, uniform, 100_000, 1).p_value < 1e-10);
    assert!(test_fns(cosine, scaled, 100_000, 1).p_value < 1e-6);
}
