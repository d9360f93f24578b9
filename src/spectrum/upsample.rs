//! RGB → spectrum upsampling by Smits' method (B. Smits, "An RGB-to-Spectrum Conversion for
//! Reflectances", JGT 4(4), 1999), with the basis spectra recomputed for linear sRGB under D65.
//!
//! # Method
//!
//! Smits writes a reflectance RGB as a non-negative combination of seven basis spectra —
//! white, the secondaries cyan, magenta, yellow and the primaries red, green, blue — using
//! white for the smallest component, the secondary that contains the two larger components for
//! the middle one, and the primary of the largest for the rest. With `r ≤ g ≤ b`, say:
//!
//! `s(λ) = r·W(λ) + (g − r)·C(λ) + (b − g)·B(λ)`,
//!
//! and symmetrically for the other five orderings. The map is continuous, linear within each
//! ordering, and the weights sum to `max(r, g, b)`.
//!
//! Each basis spectrum is, as in the paper, the **smoothest** spectrum that maps exactly to its
//! RGB: it minimises the roughness `Σ_i (s_{i+1} − s_i)²` subject to `rgb(s) = target` and
//! `0 ≤ s ≤ 1`. Here `s` is piecewise linear on 48 nodes every 10 nm over 360–830 nm (Smits used
//! 10 piecewise-constant bins over 380–720 nm), `rgb(s)` is the linear sRGB of the reflectance
//! lit by D65 (`XYZ_TO_LINEAR_SRGB · Σ s·D65·(x̄, ȳ, z̄) / Σ D65·ȳ`, 1 nm sums), white is the
//! constant 1, and the six quadratic programs are solved on first use (ADMM plus an exact
//! active-set polish, `qp.rs`) from the CIE tables — no published basis values are used —,
//! once per process. The fits come out complementary (cyan = 1 − red, etc.).
//!
//! # Properties (tested)
//!
//! * Round trip: because every basis maps exactly to its target and the decomposition is
//!   linear, albedo RGB → spectrum → (× D65) → XYZ → sRGB is exact up to the white's
//!   colorimetric error: the embedded D65 has xy = (0.312727, 0.329023) against sRGB's
//!   (0.3127, 0.3290), so a constant-1 reflectance comes back as sRGB (1 + ε) with |ε| < 3e-4,
//!   and f32 rounding. Measured over 2000 random RGBs plus the primaries and secondaries:
//!   worst 2.4e-4, at white; the fitted bases themselves hit their targets to 1e-9.
//! * Albedo spectra lie in `[0, 1]` (each basis does, and the weights sum to `max ≤ 1`); greys
//!   are exactly flat.
//! * Illuminant RGB (unbounded, e.g. an environment texel): with `m = max(r, g, b)`,
//!   `L(λ) = m · s_{rgb/m}(λ) · D65(λ)/N` where `D65/N` is [`d65_normalised`](super::cie::d65_normalised); by linearity its
//!   XYZ → sRGB is `m · rgb/m = rgb` (same ε), so RGB (1, 1, 1) becomes the unit-luminance D65
//!   spectrum, which renders as sRGB (1, 1, 1).
//! * Inputs are never rejected: negative and NaN components count as 0; albedo components
//!   above 1 are clamped to 1 (a physical albedo cannot exceed 1).
//!
//! For per-lookup use (textures, environment maps), build a `LaneBasis` once per path from
//! its `Wavelengths`; each conversion is then three multiply-adds per lane.

use super::cie::{cmf_samples, d65_at, d65_inverse_luminance, LAMBDA_MIN};
use super::color::xyz_to_srgb_f64;
use super::qp::solve_box_qp;
use super::wavelengths::{Wavelengths, N_LANES};
use glam::{Mat4, Vec3, Vec4};
use std::sync::LazyLock;

/// Number of nodes of the basis spectra.
const N_NODES: usize = 48;
/// Node spacing, nm.
const NODE_STEP: f32 = 10.0;

/// Indices of the six non-white basis spectra.
const CYAN: usize = 0;
const MAGENTA: usize = 1;
const YELLOW: usize = 2;
const RED: usize = 3;
const GREEN: usize = 4;
const BLUE: usize = 5;

/// Per channel (R, G, B): the secondary colour that lacks it, and its primary
/// ([`smits_terms`]).
pub(super) const SECONDARY: [usize; 3] = [CYAN, MAGENTA, YELLOW];
pub(super) const PRIMARY: [usize; 3] = [RED, GREEN, BLUE];

/// The targets (linear sRGB) of the six non-white basis spectra.
const TARGETS: [[f64; 3]; 6] = [
    [0.0, 1.0, 1.0],
    [1.0, 0.0, 1.0],
    [1.0, 1.0, 0.0],
    [1.0, 0.0, 0.0],
    [0.0, 1.0, 0.0],
    [0.0, 0.0, 1.0],
];

/// The fitted basis spectra (node values) and whether each fit met its constraints exactly.
struct SmitsBasis {
    nodes: [[f32; N_NODES]; 6],
    #[cfg_attr(not(test), allow(dead_code))]
    exact: [bool; 6],
    #[cfg_attr(not(test), allow(dead_code))]
    nodes_f64: [Vec<f64>; 6],
}

static BASIS: LazyLock<SmitsBasis> = LazyLock::new(fit_basis);

/// The piecewise-linear "hat" interpolation of the node grid: `(i, f)` with
/// `s(λ) = (1 − f)·s_i + f·s_{i+1}`; wavelengths outside 360–830 nm take the end values.
#[inline]
fn node_weights(lambda: f32) -> (usize, f32) {
    let t = (lambda - LAMBDA_MIN) / NODE_STEP;
    // `max` then `min` maps NaN to 0.
    let t = t.max(0.0).min((N_NODES - 1) as f32);
    let i = (t as usize).min(N_NODES - 2);
    (i, t - i as f32)
}

/// The constraint matrix `A` (3 × 48): `A s` = linear sRGB of the node spectrum `s` as a
/// reflectance under D65, `A[c][i] = Σ_λ hat_i(λ)·D65(λ)·rgb̄_c(λ) / Σ_λ D65(λ)·ȳ(λ)` with
/// `rgb̄ = XYZ_TO_LINEAR_SRGB · (x̄, ȳ, z̄)`, 1 nm sums over 360..=830.
fn constraint_matrix() -> Vec<Vec<f64>> {
    let m = xyz_to_srgb_f64();
    let mut a = vec![vec![0.0; N_NODES]; 3];
    let mut y_sum = 0.0;
    for (lambda, c) in cmf_samples() {
        let d = d65_at(lambda);
        y_sum += d * c[1];
        let (i, f) = node_weights(lambda as f32);
        let f = f as f64;
        for (row, mrow) in a.iter_mut().zip(&m) {
            let v = d * (mrow[0] * c[0] + mrow[1] * c[1] + mrow[2] * c[2]);
            row[i] += (1.0 - f) * v;
            row[i + 1] += f * v;
        }
    }
    for row in &mut a {
        for v in row.iter_mut() {
            *v /= y_sum;
        }
    }
    a
}

/// The roughness form `Q = DᵀD` of the first differences, `½ sᵀ(2Q)s = Σ (s_{i+1} − s_i)²`.
fn roughness_matrix() -> Vec<Vec<f64>> {
    let mut q = vec![vec![0.0; N_NODES]; N_NODES];
    for i in 0..N_NODES - 1 {
        q[i][i] += 1.0;
        q[i + 1][i + 1] += 1.0;
        q[i][i + 1] -= 1.0;
        q[i + 1][i] -= 1.0;
    }
    q
}

fn fit_basis() -> SmitsBasis {
    let a = constraint_matrix();
    let q = roughness_matrix();
    let mut nodes = [[0.0f32; N_NODES]; 6];
    let mut exact = [false; 6];
    let mut nodes_f64: [Vec<f64>; 6] = Default::default();
    for (k, target) in TARGETS.iter().enumerate() {
        let sol = solve_box_qp(&q, &a, target);
        for (n, v) in nodes[k].iter_mut().zip(&sol.s) {
            *n = *v as f32;
        }
        exact[k] = sol.exact;
        nodes_f64[k] = sol.s;
    }
    SmitsBasis {
        nodes,
        exact,
        nodes_f64,
    }
}

/// Albedo RGB with components clamped to `[0, 1]` (NaN → 0).
#[inline]
pub(super) fn clamp_albedo(rgb: Vec3) -> Vec3 {
    let c = |v: f32| if v > 0.0 { v.min(1.0) } else { 0.0 };
    Vec3::new(c(rgb.x), c(rgb.y), c(rgb.z))
}

/// Smits' decomposition of an RGB with non-negative components: `s = w·White + w₁·B_{k₁} +
/// w₂·B_{k₂}` (module doc), returned as `(w, [(k₁, w₁), (k₂, w₂)])`: with the channels sorted
/// as min ≤ mid ≤ max, `w = min`, `w₁ = mid − min` on the secondary colour that lacks the
/// smallest channel (cyan for red, …) and `w₂ = max − mid` on the primary of the largest.
/// Written with selects rather than branches: environment texels come in every channel order,
/// and a branch per order was mispredicted.
#[inline]
pub(super) fn smits_terms(rgb: Vec3) -> (f32, [(usize, f32); 2]) {
    let c = [rgb.x, rgb.y, rgb.z];
    let (r, g, b) = (c[0], c[1], c[2]);
    // Ties: the smallest index is the minimum and the largest the maximum, so that they differ
    // (the tied channel's weight is 0 either way).
    let lo = if r <= g && r <= b {
        0
    } else if g <= b {
        1
    } else {
        2
    };
    let hi = if b >= g && b >= r {
        2
    } else if g >= r {
        1
    } else {
        0
    };
    let mid = 3 - lo - hi;
    (
        c[lo],
        [
            (SECONDARY[lo], c[mid] - c[lo]),
            (PRIMARY[hi], c[hi] - c[mid]),
        ],
    )
}

/// A reflectance-type RGB (albedo, e.g. a diffuse colour `Kd`) as a spectrum in `[0, 1]`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RgbAlbedoSpectrum {
    white: f32,
    terms: [(usize, f32); 2],
}

impl RgbAlbedoSpectrum {
    /// The Smits spectrum of `rgb` (linear sRGB; components clamped to `[0, 1]`, NaN → 0).
    pub fn new(rgb: Vec3) -> Self {
        let (white, terms) = smits_terms(clamp_albedo(rgb));
        RgbAlbedoSpectrum { white, terms }
    }

    /// The reflectance at `lambda_nm` (end values outside 360–830 nm).
    pub fn eval(&self, lambda_nm: f32) -> f32 {
        let (i, f) = node_weights(lambda_nm);
        let nodes = &BASIS.nodes;
        let mut v = self.white;
        for &(k, w) in &self.terms {
            v += w * ((1.0 - f) * nodes[k][i] + f * nodes[k][i + 1]);
        }
        v
    }

    /// The reflectance at the four lanes.
    #[cfg(test)]
    pub(crate) fn eval4(&self, wl: &Wavelengths) -> Vec4 {
        Vec4::from_array(wl.lambda().map(|l| self.eval(l)))
    }
}

/// An illuminant-type RGB (unbounded radiance, e.g. an environment texel or an emitter) as a
/// spectrum: `max(rgb) · s_{rgb/max}(λ) · D65(λ)/N` ([`d65_normalised`](super::cie::d65_normalised)), so RGB (1, 1, 1) is
/// D65 with unit luminance. Negative and NaN components count as 0.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RgbIlluminantSpectrum {
    scale: f32,
    albedo: RgbAlbedoSpectrum,
}

impl RgbIlluminantSpectrum {
    pub fn new(rgb: Vec3) -> Self {
        let (scale, unit) = split_illuminant(rgb);
        RgbIlluminantSpectrum {
            scale,
            albedo: RgbAlbedoSpectrum::new(unit),
        }
    }

    /// The spectral radiance at `lambda_nm` (0 outside 300–830 nm, where D65 is not tabulated).
    pub fn eval(&self, lambda_nm: f32) -> f32 {
        self.scale * self.albedo.eval(lambda_nm) * super::cie::d65_normalised(lambda_nm)
    }

    /// The spectral radiance at the four lanes.
    #[cfg(test)]
    pub(crate) fn eval4(&self, wl: &Wavelengths) -> Vec4 {
        Vec4::from_array(wl.lambda().map(|l| self.eval(l)))
    }
}

/// `(m, rgb/m)` with `m = max(r, g, b)` after mapping negative/NaN components to 0 and capping
/// at `f32::MAX`; `(0, 0)` for black.
#[inline]
pub(super) fn split_illuminant(rgb: Vec3) -> (f32, Vec3) {
    let c = |v: f32| if v > 0.0 { v.min(f32::MAX) } else { 0.0 };
    let rgb = Vec3::new(c(rgb.x), c(rgb.y), c(rgb.z));
    let m = rgb.max_element();
    if m > 0.0 {
        (m, rgb / m)
    } else {
        (0.0, Vec3::ZERO)
    }
}

/// The basis spectra, the unit-luminance D65 and the CIE colour-matching functions evaluated
/// at any four wavelengths: the fast path for converting many RGB values (texels) at fixed
/// wavelengths, and for their final XYZ. (The renderer's paths, whose wavelengths come from
/// [`Wavelengths::sample_visible`], use the [`LaneTable`](super::LaneTable) built from it.)
///
/// Build it once per set of wavelengths ([`LaneBasis::new`]: four lookups in a 1 nm table); then
/// [`albedo`](Self::albedo) and [`illuminant`](Self::illuminant) cost a few comparisons and
/// three 4-wide multiply-adds each. Rebuild it if the wavelengths change (they do not when
/// [`Wavelengths::terminate_secondary`] only changes pdfs). `Default` is all zeros, a
/// placeholder for buffers: every conversion through it gives 0.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub(crate) struct LaneBasis {
    /// The six basis spectra (cyan, magenta, yellow, red, green, blue) across the lanes.
    pub(super) basis: [Vec4; 6],
    /// The unit-luminance D65 across the lanes.
    pub(super) d65: Vec4,
    /// (x̄, ȳ, z̄) per lane.
    pub(super) cmf: [Vec3; N_LANES],
}

/// Every per-wavelength quantity [`LaneBasis`] needs, tabulated every nanometre over
/// 360–830 nm: `[c, m, y, r]`, `[g, b, D65/N, 0]`, `[x̄, ȳ, z̄, 0]`. The basis spectra are
/// piecewise linear on 10 nm nodes, D65 on 5 nm and the CMFs on 1 nm samples, all on this grid,
/// so linear interpolation in the table reproduces each exactly (up to f32 rounding).
static LANE_TABLE: LazyLock<Vec<[Vec4; 3]>> = LazyLock::new(|| {
    let nodes = &BASIS.nodes;
    let inv_n = d65_inverse_luminance();
    (0..LANE_TABLE_LEN)
        .map(|i| {
            let l = LAMBDA_MIN + i as f32;
            let (j, f) = node_weights(l);
            let b: [f32; 6] =
                std::array::from_fn(|k| (1.0 - f) * nodes[k][j] + f * nodes[k][j + 1]);
            let c = super::cie::cmf(l);
            [
                Vec4::new(b[0], b[1], b[2], b[3]),
                Vec4::new(b[4], b[5], super::cie::d65(l) * inv_n, 0.0),
                Vec4::new(c.x, c.y, c.z, 0.0),
            ]
        })
        .collect()
});

/// Rows of [`LANE_TABLE`]: 360..=830 nm.
const LANE_TABLE_LEN: usize = 471;

impl LaneBasis {
    pub fn new(wl: &Wavelengths) -> Self {
        let mut lanes = LaneBasis::default();
        lanes.set(wl);
        lanes
    }

    /// Rebuilds `self` for `wl` in place ([`new`](Self::new) without moving the result).
    #[inline]
    pub fn set(&mut self, wl: &Wavelengths) {
        let table = &*LANE_TABLE;
        let mut rows = [[Vec4::ZERO; 3]; N_LANES];
        for (row, &l) in rows.iter_mut().zip(wl.lambda().iter()) {
            // `max` then `min` maps NaN to λ_min.
            let x = (l - LAMBDA_MIN).max(0.0).min((LANE_TABLE_LEN - 1) as f32);
            let i = (x as u32 as usize).min(LANE_TABLE_LEN - 2);
            let f = x - i as f32;
            let (a, b) = (&table[i], &table[i + 1]);
            *row = std::array::from_fn(|k| a[k].lerp(b[k], f));
        }
        // Rows are per lane; the basis is wanted per spectrum across the lanes: transpose.
        let cmyr = Mat4::from_cols(rows[0][0], rows[1][0], rows[2][0], rows[3][0]).transpose();
        let gbd = Mat4::from_cols(rows[0][1], rows[1][1], rows[2][1], rows[3][1]).transpose();
        self.basis = [
            cmyr.x_axis,
            cmyr.y_axis,
            cmyr.z_axis,
            cmyr.w_axis,
            gbd.x_axis,
            gbd.y_axis,
        ];
        self.d65 = gbd.z_axis;
        self.cmf = rows.map(|r| r[2].truncate());
    }

    /// The path's XYZ from its lane radiances — [`to_xyz`](super::to_xyz) with the CMFs
    /// looked up already: `Σ_l L_l·cmf(λ_l)/pdf_l / (4·∫ȳ)`, lanes with pdf 0 skipped.
    #[inline]
    #[cfg(test)]
    pub fn to_xyz(self, radiance: Vec4, wl: &Wavelengths) -> Vec3 {
        let pdf = wl.pdf();
        let l = radiance.to_array();
        let mut xyz = Vec3::ZERO;
        for i in 0..N_LANES {
            if pdf[i] > 0.0 {
                xyz += self.cmf[i] * (l[i] / pdf[i]);
            }
        }
        xyz * (1.0 / (N_LANES as f32 * super::cie::CIE_Y_INTEGRAL))
    }

    /// Reflectance-type RGB at the lanes, equal to [`RgbAlbedoSpectrum::eval4`].
    #[inline]
    #[cfg(test)]
    pub fn albedo(&self, rgb: Vec3) -> Vec4 {
        self.unit_albedo(clamp_albedo(rgb))
    }

    /// Illuminant-type RGB at the lanes, equal to [`RgbIlluminantSpectrum::eval4`].
    #[inline]
    #[cfg(test)]
    pub fn illuminant(&self, rgb: Vec3) -> Vec4 {
        let (m, unit) = split_illuminant(rgb);
        self.unit_albedo(unit) * (self.d65 * m)
    }

    /// The Smits combination for an RGB already in `[0, 1]³`.
    #[inline]
    #[cfg(test)]
    fn unit_albedo(&self, rgb: Vec3) -> Vec4 {
        let (w, [(k1, w1), (k2, w2)]) = smits_terms(rgb);
        Vec4::splat(w) + self.basis[k1] * w1 + self.basis[k2] * w2
    }
}

#[cfg(test)]
mod tests;
