//! Pearson's χ² goodness-of-fit test of a direction sampler against its claimed density, for
//! every sampler of directions in the crate (BSDFs, lights): a histogram of sampled directions
//! in cells of equal θ × φ about an axis against the density integrated over each cell (θ
//! rather than cos θ, so that lobes narrow about the axis are integrated finely enough); cells
//! expecting fewer than [`MIN_EXPECTED`] samples are pooled. Test-only.
//!
//! The cells cover the sphere ([`Region::SPHERE`], about +z) or a cap of half-angle θ_max about
//! an axis ([`Region::cap`]), for samplers whose directions fill a small cone (a far sphere, a
//! sun's disc): the cap has the full grid of cells, the rest of the sphere a coarse one, so that
//! a sample outside the cap where the density is 0 still fails the test.

use glam::{Vec2, Vec3};

use crate::bsdf::Frame;
use crate::rng::Rng;

/// Cells in θ and in φ over the region.
const THETA_CELLS: usize = 24;
const PHI_CELLS: usize = 48;
/// Cells in θ and φ over the rest of the sphere, outside a cap.
const OUTER_THETA_CELLS: usize = 6;
const OUTER_PHI_CELLS: usize = 12;
/// Midpoint-rule points per cell and axis for the expected counts, doubled until two
/// estimates agree (peaked lobes need many more than smooth ones).
const SUB: usize = 8;
const SUB_MAX: usize = 128;
const SUB_ZERO: usize = 512;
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

/// Where the histogram's fine cells are: a cap of half-angle `theta_max` about `axis` (the
/// whole sphere for θ_max = π).
#[derive(Debug, Clone, Copy)]
pub struct Region {
    /// Unit axis of the cap (local +z of the cells).
    pub axis: Vec3,
    pub theta_max: f64,
}

impl Region {
    /// The whole sphere about +z.
    pub const SPHERE: Region = Region {
        axis: Vec3::Z,
        theta_max: std::f64::consts::PI,
    };

    /// The cap of half-angle `theta_max` (radians, clamped to π) about the unit `axis`.
    pub fn cap(axis: Vec3, theta_max: f64) -> Region {
        Region {
            axis: axis.normalize(),
            theta_max: theta_max.min(std::f64::consts::PI),
        }
    }

    /// The whole sphere about `axis`.
    pub fn sphere_about(axis: Vec3) -> Region {
        Region::cap(axis, std::f64::consts::PI)
    }

    /// The frame of the cells: +z along the axis (the identity for +z).
    fn frame(&self) -> Frame {
        if self.axis == Vec3::Z {
            Frame {
                s: Vec3::X,
                t: Vec3::Y,
                n: Vec3::Z,
            }
        } else {
            Frame::from_normal(self.axis)
        }
    }
}

/// One cell of the histogram: θ and φ ranges in the region's frame.
#[derive(Debug, Clone, Copy)]
struct Cell {
    theta: (f64, f64),
    phi: (f64, f64),
}

/// The cells of `region`: the cap's fine grid, then the coarse grid of the rest (if any).
struct Grid {
    frame: Frame,
    theta_max: f64,
    cells: Vec<Cell>,
}

impl Grid {
    fn new(region: Region) -> Grid {
        use std::f64::consts::{PI, TAU};
        let mut cells = Vec::new();
        let mut band = |t0: f64, t1: f64, nt: usize, np: usize| {
            for i in 0..nt {
                for j in 0..np {
                    cells.push(Cell {
                        theta: (
                            t0 + (t1 - t0) * i as f64 / nt as f64,
                            t0 + (t1 - t0) * (i + 1) as f64 / nt as f64,
                        ),
                        phi: (TAU * j as f64 / np as f64, TAU * (j + 1) as f64 / np as f64),
                    });
                }
            }
        };
        band(0.0, region.theta_max, THETA_CELLS, PHI_CELLS);
        if region.theta_max < PI {
            band(region.theta_max, PI, OUTER_THETA_CELLS, OUTER_PHI_CELLS);
        }
        Grid {
            frame: region.frame(),
            theta_max: region.theta_max,
            cells,
        }
    }

    /// The (θ, φ) of a world direction in the region's frame.
    fn angles(&self, w: Vec3) -> (f64, f64) {
        let l = self.frame.to_local(w).as_dvec3();
        let theta = l.x.hypot(l.y).atan2(l.z);
        let phi = l.y.atan2(l.x).rem_euclid(std::f64::consts::TAU);
        (theta, phi)
    }

    /// The world direction at (θ, φ) in the region's frame.
    fn direction(&self, theta: f64, phi: f64) -> Vec3 {
        let (sin, cos) = theta.sin_cos();
        let local = Vec3::new(
            (sin * phi.cos()) as f32,
            (sin * phi.sin()) as f32,
            cos as f32,
        );
        self.frame.to_world(local)
    }

    fn cell_of(&self, w: Vec3) -> usize {
        use std::f64::consts::{PI, TAU};
        let (theta, phi) = self.angles(w);
        let fine = THETA_CELLS * PHI_CELLS;
        let p = |n: usize| ((phi / TAU * n as f64) as usize).min(n - 1);
        if theta < self.theta_max || self.cells.len() == fine {
            let c = ((theta / self.theta_max * THETA_CELLS as f64) as usize).min(THETA_CELLS - 1);
            c * PHI_CELLS + p(PHI_CELLS)
        } else {
            let t = (theta - self.theta_max) / (PI - self.theta_max);
            let c = ((t * OUTER_THETA_CELLS as f64) as usize).min(OUTER_THETA_CELLS - 1);
            fine + c * OUTER_PHI_CELLS + p(OUTER_PHI_CELLS)
        }
    }

    /// ∫ pdf over cell `c` by the midpoint rule, refined until two estimates agree; a cell
    /// that holds samples but whose estimates are 0 (a sliver of a light's edge or corner that
    /// the coarse points miss) once more on a grid of [`SUB_ZERO`] points a side.
    fn integral(&self, c: &Cell, pdf: &impl Fn(Vec3) -> f32, sampled: bool) -> f64 {
        let (dt, dp) = (c.theta.1 - c.theta.0, c.phi.1 - c.phi.0);
        let midpoint = |sub: usize| {
            let mut sum = 0.0;
            for i in 0..sub {
                let theta = c.theta.0 + dt * (i as f64 + 0.5) / sub as f64;
                let sin = theta.sin();
                for j in 0..sub {
                    let phi = c.phi.0 + dp * (j as f64 + 0.5) / sub as f64;
                    sum += pdf(self.direction(theta, phi)) as f64 * sin;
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
        if cell == 0.0 && sampled {
            cell = midpoint(SUB_ZERO);
        }
        cell
    }
}

/// The test over the whole sphere about +z of any sampler (`sample(u_lobe, u)`: a direction,
/// `None` for a delta lobe or no sample) against a density `pdf(wi)`, with `n` samples from
/// the seeded stream `seed`.
pub fn test_fns(
    sample: impl Fn(f32, Vec2) -> Option<Vec3>,
    pdf: impl Fn(Vec3) -> f32,
    n: usize,
    seed: u64,
) -> Chi2 {
    test_in(Region::SPHERE, sample, pdf, n, seed)
}

/// [`test_fns`] with the fine cells over `region`.
pub fn test_in(
    region: Region,
    sample: impl Fn(f32, Vec2) -> Option<Vec3>,
    pdf: impl Fn(Vec3) -> f32,
    n: usize,
    seed: u64,
) -> Chi2 {
    let grid = Grid::new(region);
    let mut observed = vec![0f64; grid.cells.len()];
    let mut rng = Rng::new(seed, 0xC412);
    let mut not_counted = 0;
    for _ in 0..n {
        let (ul, u1, u2) = (rng.uniform(), rng.uniform(), rng.uniform());
        match sample(ul, Vec2::new(u1, u2)) {
            Some(wi) => observed[grid.cell_of(wi)] += 1.0,
            None => not_counted += 1,
        }
    }
    let mut integral = 0.0;
    let expected: Vec<f64> = grid
        .cells
        .iter()
        .zip(&observed)
        .map(|(c, &o)| {
            let cell = grid.integral(c, &pdf, o > 0.0);
            integral += cell;
            cell * n as f64
        })
        .collect();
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
