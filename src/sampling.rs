//! Sampling routines shared by every user: piecewise-constant distributions on [0, 1] and
//! [0, 1]², and directions on the sphere and the hemisphere.

use glam::{Vec2, Vec3};

const ONE_MINUS_EPSILON: f32 = 1.0 - f32::EPSILON / 2.0;

/// A piecewise-constant density on [0, 1] with `n` equal cells.
#[derive(Debug, Clone)]
pub struct Distribution1D {
    func: Vec<f32>,
    /// n + 1 entries, 0 … 1.
    cdf: Vec<f32>,
    /// ∫₀¹ of the (unnormalised) function.
    integral: f64,
}

impl Distribution1D {
    /// `func` must be non-empty, finite and ≥ 0. An all-zero function gives the uniform
    /// density.
    pub fn new(func: &[f32]) -> Self {
        let n = func.len();
        let mut running = Vec::with_capacity(n + 1);
        let mut acc = 0.0f64;
        running.push(0.0);
        for &f in func {
            acc += f.max(0.0) as f64 / n as f64;
            running.push(acc);
        }
        let cdf = if acc > 0.0 {
            running.iter().map(|&c| (c / acc) as f32).collect()
        } else {
            (0..=n).map(|i| i as f32 / n as f32).collect()
        };
        Distribution1D {
            func: func.to_vec(),
            cdf,
            integral: acc,
        }
    }

    pub fn integral(&self) -> f64 {
        self.integral
    }

    /// The number of cells n.
    pub fn cells(&self) -> usize {
        self.func.len()
    }

    /// The cell containing x ∈ [0, 1].
    fn cell(&self, x: f32) -> usize {
        ((x * self.cells() as f32) as usize).min(self.cells() - 1)
    }

    /// Density at x ∈ [0, 1].
    pub fn pdf(&self, x: f32) -> f32 {
        if self.integral > 0.0 {
            (self.func[self.cell(x)] as f64 / self.integral) as f32
        } else {
            1.0
        }
    }

    /// Inverts the CDF: (x ∈ [0, 1), cell index) for u ∈ [0, 1).
    pub fn sample(&self, u: f32) -> (f32, usize) {
        let u = u.clamp(0.0, ONE_MINUS_EPSILON);
        let i = (self.cdf.partition_point(|&c| c <= u) - 1).min(self.cells() - 1);
        let width = self.cdf[i + 1] - self.cdf[i];
        let du = if width > 0.0 {
            ((u - self.cdf[i]) / width).clamp(0.0, 1.0)
        } else {
            0.0
        };
        let x = ((i as f32 + du) / self.cells() as f32).min(ONE_MINUS_EPSILON);
        (x, i)
    }
}

/// A piecewise-constant density on [0, 1]² over a `width × height` grid (row-major, row 0
/// at v = 0): a marginal over rows and a conditional per row.
#[derive(Debug, Clone)]
pub struct Distribution2D {
    conditional: Vec<Distribution1D>,
    marginal: Distribution1D,
}

impl Distribution2D {
    pub fn new(func: &[f32], width: usize, height: usize) -> Self {
        let conditional: Vec<Distribution1D> = func
            .chunks(width)
            .take(height)
            .map(Distribution1D::new)
            .collect();
        let row_integrals: Vec<f32> = conditional.iter().map(|c| c.integral() as f32).collect();
        Distribution2D {
            marginal: Distribution1D::new(&row_integrals),
            conditional,
        }
    }

    /// Number of rows.
    pub fn height(&self) -> usize {
        self.marginal.cells()
    }

    /// (u, v) ∈ [0, 1)² from two uniform numbers: u1 picks the column, u2 the row.
    pub fn sample(&self, u1: f32, u2: f32) -> Vec2 {
        let (v, row) = self.marginal.sample(u2);
        let (u, _) = self.conditional[row].sample(u1);
        Vec2::new(u, v)
    }

    /// Density at (u, v) ∈ [0, 1]².
    pub fn pdf(&self, uv: Vec2) -> f32 {
        let row = self.marginal.cell(uv.y);
        self.marginal.pdf(uv.y) * self.conditional[row].pdf(uv.x)
    }
}

/// Uniform direction on the unit sphere from [0, 1)².
pub fn uniform_sphere(u1: f32, u2: f32) -> Vec3 {
    let z = 1.0 - 2.0 * u1;
    let r = (1.0 - z * z).max(0.0).sqrt();
    let (s, c) = (std::f32::consts::TAU * u2).sin_cos();
    Vec3::new(r * c, r * s, z)
}

/// Cosine-weighted direction on the hemisphere around `n` (Malley's method: a uniform disk
/// sample lifted to the hemisphere); pdf = cos θ / π.
#[inline]
pub fn cosine_hemisphere(n: Vec3, u1: f32, u2: f32) -> Vec3 {
    let r = u1.sqrt();
    let phi = 2.0 * std::f32::consts::PI * u2;
    let (x, y) = (r * phi.cos(), r * phi.sin());
    let z = (1.0 - u1).max(0.0).sqrt();
    let (t, b) = n.any_orthonormal_pair();
    (x * t + y * b + z * n).normalize()
}

/// Uniform direction in the cone of half-angle θ_max about +z from [0, 1)², given
/// `one_minus_cos` = 1 − cos θ_max (exact for tiny cones, where cos θ_max rounds to 1):
/// cos θ uniform on [cos θ_max, 1]; pdf = 1 / (2π (1 − cos θ_max)).
#[inline]
pub fn uniform_cone(one_minus_cos: f32, u1: f32, u2: f32) -> Vec3 {
    let a = u1 * one_minus_cos;
    // sin²θ = 1 − (1 − a)² = a (2 − a), without the cancellation.
    let r = (a * (2.0 - a)).max(0.0).sqrt();
    let (s, c) = (std::f32::consts::TAU * u2).sin_cos();
    Vec3::new(r * c, r * s, 1.0 - a)
}

/// Solid-angle density of [`uniform_cone`]: 1 / (2π (1 − cos θ_max)).
#[inline]
pub fn uniform_cone_pdf(one_minus_cos: f32) -> f32 {
    1.0 / (std::f32::consts::TAU * one_minus_cos)
}

/// 1 − cos θ for sin²θ = `sin2` ≤ 1, without the cancellation: sin²θ / (1 + cos θ).
#[inline]
pub fn one_minus_cos(sin2: f32) -> f32 {
    let sin2 = sin2.clamp(0.0, 1.0);
    sin2 / (1.0 + (1.0 - sin2).sqrt())
}

/// Uniform barycentrics (b₁, b₂) of the triangle from [0, 1)², area-preserving (the square
/// folded onto the triangle by √u): b₁ = 1 − √u₁, b₂ = u₂ √u₁.
#[inline]
pub fn uniform_triangle(u1: f32, u2: f32) -> Vec2 {
    let s = u1.sqrt();
    Vec2::new(1.0 - s, u2 * s)
}

/// The power heuristic (β = 2) weight of a strategy of density `a` against one of density `b`:
/// a² / (a² + b²) (Veach 1997); 1 where `b` is 0, and 0 where both are.
#[inline]
pub fn power_heuristic(a: f32, b: f32) -> f32 {
    let (a2, b2) = (a * a, b * b);
    if a2 == 0.0 {
        return 0.0;
    }
    if !a2.is_finite() {
        // A density too large to square (a near-delta lobe): that strategy takes it all.
        return if b2.is_finite() || b.is_nan() {
            1.0
        } else {
            0.5
        };
    }
    a2 / (a2 + b2)
}

#[cfg(test)]
pub(crate) mod chi2;

#[cfg(test)]
mod light_sampling_tests {
    use super::*;

    #[test]
    fn power_heuristic_weights_sum_to_one() {
        for (a, b) in [(1.0f32, 1.0f32), (0.3, 7.0), (1e-20, 2.0), (1e30, 1e-3)] {
            let s = power_heuristic(a, b) + power_heuristic(b, a);
            assert!((s - 1.0).abs() < 1e-6, "{a} {b}: {s}");
        }
        assert_eq!(power_heuristic(0.0, 1.0), 0.0);
        assert_eq!(power_heuristic(1.0, 0.0), 1.0);
        assert_eq!(power_heuristic(0.0, 0.0), 0.0);
    }

    #[test]
    fn cone_and_triangle_samples_stay_inside() {
        let mut rng = crate::rng::Rng::new(7, 1);
        for _ in 0..10_000 {
            let (u1, u2) = rng.uniform2();
            let d = uniform_cone(0.1, u1, u2);
            assert!((d.length() - 1.0).abs() < 1e-5 && d.z >= 0.9 - 1e-6);
            let b = uniform_triangle(u1, u2);
            assert!(b.x >= 0.0 && b.y >= 0.0 && b.x + b.y <= 1.0 + 1e-6);
        }
    }
}
