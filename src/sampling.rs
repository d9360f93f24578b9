//! Sampling routines shared by every user: piecewise-constant distributions on [0, 1] and
//! [0, 1]², and directions on the sphere and the hemisphere.

use glam::{Vec2, Vec3};

const ONE_MINUS_EPSILON: f32 = 1.0 - f32::EPSILON / 2.0;

/// A piecewise-constant density on [0, 1] with `n` equal cells, sampled by Walker's alias
/// method: a cell is chosen in O(1) with at most two table reads (where a binary search of the
/// CDF reads about log₂ n entries far apart — the cache misses that dominate sampling a large
/// environment map), and the position within it from the rest of the same uniform number.
#[derive(Debug, Clone)]
pub struct Distribution1D {
    func: Vec<f32>,
    /// Per cell: the probability of keeping it when it is drawn uniformly, and the cell taken
    /// otherwise.
    alias: Vec<(f32, u32)>,
    /// ∫₀¹ of the (unnormalised) function.
    integral: f64,
}

impl Distribution1D {
    /// `func` must be non-empty, finite and ≥ 0. An all-zero function gives the uniform
    /// density.
    pub fn new(func: &[f32]) -> Self {
        let n = func.len();
        let weights: Vec<f64> = func.iter().map(|&f| f.max(0.0) as f64).collect();
        let sum: f64 = weights.iter().sum();
        let integral = sum / n as f64;
        Distribution1D {
            func: func.to_vec(),
            alias: alias_table(&weights, sum),
            integral,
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
        self.cell_pdf(self.cell(x))
    }

    /// (x ∈ [0, 1), cell index) for u ∈ [0, 1): a cell drawn with probability proportional to
    /// its value (u·n picks a cell uniformly, its fraction keeps it or takes its alias), x
    /// uniform within it (the fraction left, rescaled).
    #[inline]
    pub fn sample(&self, u: f32) -> (f32, usize) {
        let n = self.cells();
        let x = u.clamp(0.0, ONE_MINUS_EPSILON) * n as f32;
        let i = (x as usize).min(n - 1);
        let frac = (x - i as f32).clamp(0.0, ONE_MINUS_EPSILON);
        let (keep, other) = self.alias[i];
        let (cell, within) = if frac < keep {
            (i, frac / keep)
        } else {
            (other as usize, (frac - keep) / (1.0 - keep))
        };
        let x = ((cell as f32 + within.clamp(0.0, ONE_MINUS_EPSILON)) / n as f32)
            .min(ONE_MINUS_EPSILON);
        (x, cell)
    }

    /// Density of cell `i` (as [`pdf`](Self::pdf) at a point inside it).
    #[inline]
    pub fn cell_pdf(&self, i: usize) -> f32 {
        if self.integral > 0.0 {
            (self.func[i] as f64 / self.integral) as f32
        } else {
            1.0
        }
    }
}

/// Walker's alias table (Vose's construction) for cells of weights `w` summing to `sum`:
/// per cell the probability of keeping it and its alias. Every cell's share, n·w/sum, is
/// its own probability plus what the cells whose alias it is give it. All-zero weights give
/// the uniform table.
fn alias_table(w: &[f64], sum: f64) -> Vec<(f32, u32)> {
    let n = w.len();
    if !(sum > 0.0 && sum.is_finite()) {
        return (0..n as u32).map(|i| (1.0, i)).collect();
    }
    let mut share: Vec<f64> = w.iter().map(|&x| x * n as f64 / sum).collect();
    let mut table: Vec<(f32, u32)> = (0..n as u32).map(|i| (1.0, i)).collect();
    let (mut small, mut large): (Vec<usize>, Vec<usize>) = (0..n).partition(|&i| share[i] < 1.0);
    while let (Some(&s), Some(&l)) = (small.last(), large.last()) {
        small.pop();
        table[s] = (share[s] as f32, l as u32);
        share[l] -= 1.0 - share[s];
        if share[l] < 1.0 {
            large.pop();
            small.push(l);
        }
    }
    // What is left has a share of 1 up to rounding: kept always.
    for i in small.into_iter().chain(large) {
        table[i] = (1.0, i as u32);
    }
    table
}

/// A piecewise-constant density on [0, 1]² over a `width × height` grid (row-major, row 0
/// at v = 0): a marginal over rows and a conditional per row, and the density of each cell in
/// one flat table (a lookup is one read, as the MIS weights of escaping paths need it at
/// random directions).
#[derive(Debug, Clone)]
pub struct Distribution2D {
    conditional: Vec<Distribution1D>,
    marginal: Distribution1D,
    density: Vec<f32>,
    width: usize,
}

impl Distribution2D {
    pub fn new(func: &[f32], width: usize, height: usize) -> Self {
        let conditional: Vec<Distribution1D> = func
            .chunks(width)
            .take(height)
            .map(Distribution1D::new)
            .collect();
        let row_integrals: Vec<f32> = conditional.iter().map(|c| c.integral() as f32).collect();
        let marginal = Distribution1D::new(&row_integrals);
        let density = conditional
            .iter()
            .enumerate()
            .flat_map(|(j, row)| {
                let m = marginal.cell_pdf(j);
                (0..row.cells()).map(move |i| m * row.cell_pdf(i))
            })
            .collect();
        Distribution2D {
            marginal,
            conditional,
            density,
            width,
        }
    }

    /// Number of rows.
    pub fn height(&self) -> usize {
        self.marginal.cells()
    }

    /// (u, v) ∈ [0, 1)² from two uniform numbers: u1 picks the column, u2 the row.
    #[inline]
    pub fn sample(&self, u1: f32, u2: f32) -> Vec2 {
        let (v, row) = self.marginal.sample(u2);
        let (u, _) = self.conditional[row].sample(u1);
        Vec2::new(u, v)
    }

    /// Density at (u, v) ∈ [0, 1]².
    #[inline]
    pub fn pdf(&self, uv: Vec2) -> f32 {
        let row = self.marginal.cell(uv.y);
        let col = self.conditional[0].cell(uv.x);
        self.density[row * self.width + col]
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

    /// The alias method draws each cell with its probability (a χ² test) and positions
    /// uniformly within it; zero cells are never drawn.
    #[test]
    fn alias_sampling_draws_cells_by_their_weight() {
        let func = [0.0f32, 3.0, 1.0, 0.0, 6.0, 0.5, 2.5, 0.0];
        let d = Distribution1D::new(&func);
        let total: f32 = func.iter().sum();
        let n = 400_000;
        let mut counts = [0u64; 8];
        let mut halves = [0u64; 2];
        let mut rng = crate::rng::Rng::new(11, 5);
        for _ in 0..n {
            let (x, cell) = d.sample(rng.uniform());
            assert!(
                (0.0..1.0).contains(&x) && (x * 8.0) as usize == cell,
                "{x} {cell}"
            );
            counts[cell] += 1;
            if cell == 4 {
                halves[((x * 8.0 - 4.0) * 2.0) as usize] += 1;
            }
        }
        let mut chi2 = 0.0;
        for (c, &f) in counts.iter().zip(&func) {
            let expected = n as f64 * (f / total) as f64;
            if expected == 0.0 {
                assert_eq!(*c, 0);
            } else {
                chi2 += (*c as f64 - expected).powi(2) / expected;
            }
        }
        // 4 degrees of freedom: P(χ² > 18.47) = 0.001.
        assert!(chi2 < 18.47, "χ² {chi2}: {counts:?}");
        let h =
            (halves[0] as f64 - halves[1] as f64).abs() / ((halves[0] + halves[1]) as f64).sqrt();
        assert!(h < 4.0, "within-cell positions are not uniform: {halves:?}");
        assert_eq!(Distribution1D::new(&[0.0, 0.0]).sample(0.7).1, 1);
    }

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
