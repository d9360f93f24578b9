//! The spectral mode's per-path fast path: everything a path needs at the four wavelengths of
//! a [`LaneSample`] — the Smits basis spectra and D65 (for RGB inputs) and the linear-sRGB
//! matching functions over the sampling density (for the path's final colour) — tabulated per
//! knot interval of [`Wavelengths::sample_visible`]'s inverse CDF ([`LaneTable`]).
//!
//! A [`LaneSample`]'s four lanes share one knot-interval position `f`, so each quantity is one
//! 4-wide `v₀ + f·Δv` from one row of the table: a path carries 8 bytes instead of its
//! wavelengths and a [`LaneBasis`] (192 bytes), and does no per-lane table
//! lookup, index arithmetic or transpose.
//!
//! **What is interpolated.** Within a knot interval the sampled wavelength is linear in `f`
//! (the inverse CDF is piecewise linear), so the table's rows are the spectra at the interval's
//! two end knots and the renderer uses each spectrum interpolated linearly between the knots
//! (0.06–1.06 nm apart) instead of on its own 1 nm (CMFs), 10 nm (basis) or 5 nm (D65) grid.
//! Where a grid point falls inside an interval this differs from
//! [`LaneBasis`] by at most a quarter of the interval times the change of
//! slope there — measured over every interval: 1.1·10⁻⁴ for albedo spectra (≤ 1), 2.4·10⁻³ for
//! D65 (which peaks near 1.2 and has the sharpest kinks), 2.2·10⁻⁴ relative on a path's colour;
//! a constant environment still renders as its RGB within 10⁻³ (tested). The renderer's
//! spectra are thus these knot-interpolated ones, consistently for every lane. The sampling
//! density is constant on each interval, so the matching functions over the density
//! interpolate exactly as the matching functions do.

use super::cie::CIE_Y_INTEGRAL;
use super::color::XYZ_TO_LINEAR_SRGB;
use super::upsample::{clamp_albedo, smits_terms, split_illuminant, LaneBasis, PRIMARY, SECONDARY};
use super::wavelengths::{LaneSample, Wavelengths, N_LANES};
use glam::{Vec3, Vec4};
use std::sync::LazyLock;

/// A quantity across the four lanes at the start of a knot interval and its change across it.
type Ramp = [Vec4; 2];

#[inline]
fn at(r: &Ramp, f: f32) -> Vec4 {
    r[0] + r[1] * f
}

/// The Smits combination of an RGB already in `[0, 1]³` from `row` at position `f`.
#[inline]
fn unit_albedo(row: &Row, f: f32, rgb: Vec3) -> Vec4 {
    let (w, [(k1, w1), (k2, w2)]) = smits_terms(rgb);
    Vec4::splat(w) + at(&row.basis[k1], f) * w1 + at(&row.basis[k2], f) * w2
}

/// One knot interval's row (lanes in quarter order).
#[derive(Debug, Clone, Copy)]
#[repr(C, align(32))]
struct Row {
    /// The six Smits basis spectra (cyan, magenta, yellow, red, green, blue).
    basis: [Ramp; 6],
    /// D65 with unit luminance.
    d65: Ramp,
    /// `(r̄, ḡ, b̄)(λ) / (4·pdf(λ)·∫ȳ)` with `(r̄, ḡ, b̄) = XYZ_TO_LINEAR_SRGB·(x̄, ȳ, z̄)`: a
    /// path's linear sRGB is `Σ_lanes L·(r̄, ḡ, b̄)/(4·pdf·∫ȳ)`, the estimator of
    /// [`to_xyz`](super::to_xyz) followed by [`xyz_to_linear_srgb`](super::xyz_to_linear_srgb).
    rgb: [Ramp; 3],
}

/// The per-knot-interval table of [`LaneSample`]s' spectra (module doc): 1024 rows of 352
/// bytes, built once per process from [`LaneBasis`] at the knots.
#[derive(Debug)]
pub struct LaneTable {
    rows: Vec<Row>,
    /// The expected linear sRGB of [`illuminant`](Self::illuminant) then
    /// [`to_linear_srgb`](Self::to_linear_srgb) over the paths' wavelengths, for the unit
    /// spectra of the Smits terms: white (index 6, the constant 1) and the six basis spectra
    /// ([`expected_illuminant_srgb`](Self::expected_illuminant_srgb)).
    expected: [Vec3; 7],
    /// The vector instructions [`expected_illuminant_srgb_many`](Self::expected_illuminant_srgb_many)
    /// runs on, detected once.
    simd: pulp::Arch,
}

static TABLE: LazyLock<LaneTable> = LazyLock::new(LaneTable::build);

impl LaneTable {
    /// The table (built on first use, ≈ 1 ms after the basis fit).
    pub fn get() -> &'static LaneTable {
        &TABLE
    }

    fn build() -> LaneTable {
        let norm = 1.0 / (N_LANES as f32 * CIE_Y_INTEGRAL);
        let rows = (0..LaneSample::INTERVALS)
            .map(|e| {
                let pdf = LaneSample::interval_pdf(e);
                let at_knots = |end: bool| {
                    let lambda = LaneSample::interval_lambda(e, end).to_array();
                    LaneBasis::new(&Wavelengths::from_parts(lambda, pdf.to_array()))
                };
                let (a, b) = (at_knots(false), at_knots(true));
                let ramp = |x: Vec4, y: Vec4| [x, y - x];
                // Per channel across the lanes: (M·cmf_l)_c / (4·pdf_l·∫ȳ).
                let rgb = |lanes: &LaneBasis| -> [Vec4; 3] {
                    let m: [Vec3; N_LANES] = lanes.cmf.map(|c| XYZ_TO_LINEAR_SRGB * c * norm);
                    std::array::from_fn(|c| Vec4::from_array(m.map(|v| v[c])) / pdf)
                };
                let (ra, rb) = (rgb(&a), rgb(&b));
                Row {
                    basis: std::array::from_fn(|k| ramp(a.basis[k], b.basis[k])),
                    d65: ramp(a.d65, b.d65),
                    rgb: std::array::from_fn(|c| ramp(ra[c], rb[c])),
                }
            })
            .collect::<Vec<Row>>();
        let expected = expected_unit_srgb(&rows);
        LaneTable {
            rows,
            expected,
            simd: pulp::Arch::new(),
        }
    }

    /// What an illuminant-type RGB (an environment texel) seen with a lane-uniform throughput
    /// contributes to a path's linear sRGB *on average over the path's wavelengths*:
    /// `E_u[to_linear_srgb(s(u), illuminant(s(u), rgb))]` for a hero sample `u` uniform on
    /// `[0, 1)`, the expectation of the estimator the two functions make, computed in closed form
    /// from this table's spectra. By the linearity of both in the Smits terms (module doc of
    /// `upsample`) it is `m·(w·E_white + w₁·E_k₁ + w₂·E_k₂)` with the unit spectra's
    /// expectations precomputed once, exactly, from the rows. It equals `rgb` to within the Smits
    /// round trip's colorimetric error and the table's interpolation (< 10⁻³ relative, tested).
    ///
    /// Used where a path's throughput is the same at every wavelength when it meets the
    /// environment (a camera ray that escapes; any escape through lossless, non-dispersive
    /// glass): its contribution is then this expectation, exactly what the wavelength samples
    /// would average to, without their colour noise (the estimator conditioned on the direction,
    /// so unbiased and of lower variance).
    #[inline]
    pub fn expected_illuminant_srgb(&self, rgb: Vec3) -> Vec3 {
        let (m, unit) = split_illuminant(rgb);
        let (w, [(k1, w1), (k2, w2)]) = smits_terms(unit);
        let e = &self.expected;
        (e[WHITE] * w + e[k1] * w1 + e[k2] * w2) * m
    }

    /// [`expected_illuminant_srgb`](Self::expected_illuminant_srgb) of every RGB of `rgb`, in
    /// place: the same bits, in blocks whose loops run as wide as the CPU's vectors go (chosen
    /// at run time; the Smits terms' orderings as selects).
    pub fn expected_illuminant_srgb_many(&self, rgb: &mut [Vec3]) {
        self.simd.dispatch(ExpectedBlocks {
            expected: &self.expected,
            rgb,
        });
    }

    #[inline]
    fn row(&self, s: &LaneSample) -> &Row {
        &self.rows[s.interval()]
    }

    /// Reflectance-type RGB at the lanes of `s`: [`LaneBasis::albedo`](super::LaneBasis::albedo)
    /// on this table's spectra.
    #[inline]
    pub fn albedo(&self, s: &LaneSample, rgb: Vec3) -> Vec4 {
        unit_albedo(self.row(s), s.position(), clamp_albedo(rgb))
    }

    /// Illuminant-type RGB at the lanes of `s`:
    /// [`LaneBasis::illuminant`](super::LaneBasis::illuminant) on this table's spectra.
    #[inline]
    pub fn illuminant(&self, s: &LaneSample, rgb: Vec3) -> Vec4 {
        let (m, unit) = split_illuminant(rgb);
        let (row, f) = (self.row(s), s.position());
        unit_albedo(row, f, unit) * (at(&row.d65, f) * m)
    }

    /// A path's linear sRGB from its lanes' radiance: the hero-wavelength estimator
    /// `XYZ_TO_LINEAR_SRGB · Σ_l L_l·(x̄, ȳ, z̄)(λ_l)/pdf_l / (4·∫ȳ)` ([`to_xyz`](super::to_xyz)).
    /// With `hero_only` (the secondary wavelengths were terminated) only the hero lane counts,
    /// with 4 times the weight — its pdf divided by 4, as
    /// [`Wavelengths::terminate_secondary`] does.
    #[inline]
    pub fn to_linear_srgb(&self, s: &LaneSample, radiance: Vec4, hero_only: bool) -> Vec3 {
        let l = if hero_only {
            hero_lane(s) * (N_LANES as f32 * radiance)
        } else {
            radiance
        };
        let (row, f) = (self.row(s), s.position());
        Vec3::new(
            l.dot(at(&row.rgb[0], f)),
            l.dot(at(&row.rgb[1], f)),
            l.dot(at(&row.rgb[2], f)),
        )
    }
}

/// Index of white (the constant 1) in [`LaneTable::expected`], after the six basis spectra.
const WHITE: usize = 6;

/// [`LaneTable::expected_illuminant_srgb_many`] as a [`pulp::WithSimd`] operation.
struct ExpectedBlocks<'a> {
    expected: &'a [Vec3; 7],
    rgb: &'a mut [Vec3],
}

impl pulp::WithSimd for ExpectedBlocks<'_> {
    type Output = ();

    #[inline(always)]
    fn with_simd<S: pulp::Simd>(self, _simd: S) {
        const B: usize = 64;
        let e = self.expected;
        for block in self.rgb.chunks_mut(B) {
            // The block as channel arrays, padded with black: whole vectors, no remainder.
            let mut c = [[0.0f32; B]; 3];
            for (i, v) in block.iter().enumerate() {
                (c[0][i], c[1][i], c[2][i]) = (v.x, v.y, v.z);
            }
            let mut out = [[0.0f32; B]; 3];
            for i in 0..B {
                let v = expected_by_selects(e, c[0][i], c[1][i], c[2][i]);
                (out[0][i], out[1][i], out[2][i]) = (v[0], v[1], v[2]);
            }
            for (i, v) in block.iter_mut().enumerate() {
                *v = Vec3::new(out[0][i], out[1][i], out[2][i]);
            }
        }
    }
}

/// [`LaneTable::expected_illuminant_srgb`] with [`split_illuminant`] and [`smits_terms`]'s
/// index choices written as selects of values (the same predicates, the same arithmetic in the
/// same order, so the same bits), for loops the compiler vectorises.
/// (Calling `split_illuminant` itself, on a `Vec3`, kept the loop scalar: 22 → 31 ns an
/// escaping sample.)
#[inline(always)]
fn expected_by_selects(e: &[Vec3; 7], r: f32, g: f32, b: f32) -> [f32; 3] {
    let clamp = |v: f32| if v > 0.0 { v.min(f32::MAX) } else { 0.0 };
    let (r, g, b) = (clamp(r), clamp(g), clamp(b));
    let m = r.max(g).max(b);
    let unit = |v: f32| if m > 0.0 { v / m } else { 0.0 };
    let (r, g, b) = (unit(r), unit(g), unit(b));
    let lo_r = r <= g && r <= b;
    let lo_g = !lo_r && g <= b;
    let hi_b = b >= g && b >= r;
    let hi_g = !hi_b && g >= r;
    let hi_r = !hi_b && !hi_g;
    let pick = |is_r: bool, is_g: bool| {
        if is_r {
            r
        } else if is_g {
            g
        } else {
            b
        }
    };
    let lo = pick(lo_r, lo_g);
    let hi = pick(hi_r, hi_g);
    let mid = pick(!lo_r && !hi_r, !lo_g && !hi_g);
    let (w, w1, w2) = (lo, mid - lo, hi - mid);
    std::array::from_fn(|k| {
        // The secondary colour that lacks the smallest channel; the largest's primary.
        let of = |is_r: bool, is_g: bool, k_of: [usize; 3]| {
            if is_r {
                e[k_of[0]][k]
            } else if is_g {
                e[k_of[1]][k]
            } else {
                e[k_of[2]][k]
            }
        };
        let (secondary, primary) = (of(lo_r, lo_g, SECONDARY), of(hi_r, hi_g, PRIMARY));
        (e[WHITE][k] * w + secondary * w1 + primary * w2) * m
    })
}

/// For each unit spectrum of the Smits terms (the six basis spectra, then white), the
/// expectation over a hero sample `u` uniform on `[0, 1)` of the linear sRGB the table's
/// estimator gives it as an illuminant: `(1/E) Σ_e ∫₀¹ Σ_lanes b_e(f)·d_e(f)·r_e,c(f) df` over the
/// `E` knot intervals (each of probability 1/E, its position `f` uniform), where `b`, `d` and
/// `r_c` are the rows' ramps of the spectrum, D65 and channel `c`'s matching function over the
/// density — each linear in `f`, so the integral of their product is exact:
/// `∫₀¹ (a₀ + a₁f)(b₀ + b₁f)(c₀ + c₁f) df = a₀b₀c₀ + (a₀b₀c₁ + a₀b₁c₀ + a₁b₀c₀)/2 +
/// (a₀b₁c₁ + a₁b₀c₁ + a₁b₁c₀)/3 + a₁b₁c₁/4`. Summed in f64.
fn expected_unit_srgb(rows: &[Row]) -> [Vec3; 7] {
    let cubic = |a: [f64; 2], b: [f64; 2], c: [f64; 2]| {
        a[0] * b[0] * c[0]
            + (a[0] * b[0] * c[1] + a[0] * b[1] * c[0] + a[1] * b[0] * c[0]) / 2.0
            + (a[0] * b[1] * c[1] + a[1] * b[0] * c[1] + a[1] * b[1] * c[0]) / 3.0
            + a[1] * b[1] * c[1] / 4.0
    };
    let lane = |r: &Ramp, l: usize| [r[0][l] as f64, r[1][l] as f64];
    let white: Ramp = [Vec4::ONE, Vec4::ZERO];
    let mut sums = [[0.0f64; 3]; 7];
    for row in rows {
        for (k, sum) in sums.iter_mut().enumerate() {
            let spectrum = if k == WHITE { &white } else { &row.basis[k] };
            for (c, v) in sum.iter_mut().enumerate() {
                *v += (0..N_LANES)
                    .map(|l| cubic(lane(spectrum, l), lane(&row.d65, l), lane(&row.rgb[c], l)))
                    .sum::<f64>();
            }
        }
    }
    let n = rows.len() as f64;
    sums.map(|[r, g, b]| Vec3::new((r / n) as f32, (g / n) as f32, (b / n) as f32))
}

/// 1 in the hero's lane of `s`, 0 in the others.
#[inline]
pub fn hero_lane(s: &LaneSample) -> Vec4 {
    let h = s.hero();
    Vec4::from_array(std::array::from_fn(|l| if l == h { 1.0 } else { 0.0 }))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng::Rng;
    use crate::spectrum::{to_xyz, xyz_to_linear_srgb};

    /// The sample's wavelengths in quarter order, and its spectra through [`LaneBasis`].
    fn reference(s: &LaneSample) -> (Wavelengths, LaneBasis) {
        let wl = Wavelengths::from_parts(s.lambda().to_array(), s.pdf().to_array());
        (wl, LaneBasis::new(&wl))
    }

    fn random_rgb(rng: &mut Rng, scale: f32) -> Vec3 {
        Vec3::new(rng.uniform(), rng.uniform(), rng.uniform()) * scale
    }

    /// The table's spectra against [`LaneBasis`] at the same wavelengths (module doc): albedo
    /// (≤ 1) within 2·10⁻⁴, illuminants of RGB ≤ 1 (D65 peaks near 1.2) within 3·10⁻³, the
    /// colour estimate within 3·10⁻⁴ relative.
    #[test]
    fn table_matches_lane_basis() {
        let table = LaneTable::get();
        let mut rng = Rng::new(11, 0);
        let (mut worst_albedo, mut worst_illuminant, mut worst_rgb) = (0.0f32, 0.0f32, 0.0f32);
        for i in 0..20_000 {
            // Every knot interval's ends, and random positions.
            let u = if i < 8192 {
                (i / 2) as f32 / 4096.0 + (i % 2) as f32 * (0.999 / 4096.0)
            } else {
                rng.uniform()
            };
            let s = LaneSample::new(u);
            let (wl, lanes) = reference(&s);
            let rgb = random_rgb(&mut rng, 1.0);
            worst_albedo = worst_albedo.max(
                (table.albedo(&s, rgb) - lanes.albedo(rgb))
                    .abs()
                    .max_element(),
            );
            worst_illuminant = worst_illuminant.max(
                (table.illuminant(&s, rgb) - lanes.illuminant(rgb))
                    .abs()
                    .max_element(),
            );
            let radiance = lanes.illuminant(rgb);
            let expected = xyz_to_linear_srgb(to_xyz(radiance, &wl));
            let got = table.to_linear_srgb(&s, radiance, false);
            let scale = expected.abs().max_element().max(1e-3);
            worst_rgb = worst_rgb.max((got - expected).abs().max_element() / scale);
        }
        // Measured: 1.1e-4, 2.4e-3 and 2.2e-4.
        assert!(worst_albedo < 2e-4, "albedo off by {worst_albedo}");
        assert!(
            worst_illuminant < 3e-3,
            "illuminant off by {worst_illuminant}"
        );
        assert!(worst_rgb < 3e-4, "colour off by {worst_rgb} relative");
    }

    /// The closed-form expectation of an illuminant's colour over the wavelengths against the
    /// estimator it stands for, averaged over 16 positions in each of the 4096 knot intervals
    /// of `u` (the midpoint rule, nearly exact on these slowly varying cubics): within 2·10⁻⁶
    /// relative, for the primaries, secondaries, greys, black and random RGBs up to 50; and
    /// against the RGB itself within 10⁻³ (the Smits round trip and the table's interpolation).
    /// A table whose expectations were off for one basis spectrum, or weighted the intervals
    /// unevenly, fails the first bound.
    #[test]
    fn expected_illuminant_is_the_estimators_mean() {
        let table = LaneTable::get();
        let mut rng = Rng::new(5, 0);
        let mut rgbs = vec![
            Vec3::ZERO,
            Vec3::ONE,
            Vec3::splat(0.25),
            Vec3::X,
            Vec3::Y,
            Vec3::Z,
            Vec3::new(0.0, 1.0, 1.0),
            Vec3::new(1.0, 0.0, 1.0),
            Vec3::new(1.0, 1.0, 0.0),
        ];
        rgbs.extend((0..24).map(|_| random_rgb(&mut rng, 50.0)));
        const PER_INTERVAL: usize = 16;
        let n = 4096 * PER_INTERVAL;
        let (mut worst_mean, mut worst_rgb) = (0.0f64, 0.0f32);
        for rgb in rgbs {
            let mut mean = glam::DVec3::ZERO;
            for i in 0..n {
                let s = LaneSample::new((i as f64 + 0.5) as f32 / n as f32);
                mean += table
                    .to_linear_srgb(&s, table.illuminant(&s, rgb), false)
                    .as_dvec3();
            }
            mean /= n as f64;
            let got = table.expected_illuminant_srgb(rgb);
            let scale = mean.abs().max_element().max(1e-9);
            worst_mean = worst_mean.max((got.as_dvec3() - mean).abs().max_element() / scale);
            let scale = rgb.abs().max_element().max(1e-9);
            worst_rgb = worst_rgb.max((got - rgb).abs().max_element() / scale);
            if rgb == Vec3::ZERO {
                assert_eq!(got, Vec3::ZERO);
            }
        }
        // Measured: 1.1e-7 and 2.6e-4.
        assert!(
            worst_mean < 2e-6,
            "off the estimator's mean by {worst_mean}"
        );
        assert!(worst_rgb < 1e-3, "off the RGB by {worst_rgb}");
    }

    /// The wide kernel gives the scalar expectation's bits on every instruction set, for every
    /// channel order and tie, black, negative, NaN and infinite components, and blocks whole,
    /// partial and several.
    #[test]
    fn expected_illuminant_many_matches_one_at_a_time() {
        let table = LaneTable::get();
        let mut rng = Rng::new(9, 0);
        let mut rgbs: Vec<Vec3> = (0..150).map(|_| random_rgb(&mut rng, 8.0)).collect();
        let special = [
            Vec3::ZERO,
            Vec3::ONE,
            Vec3::new(0.5, 0.5, 0.2),
            Vec3::new(0.2, 0.5, 0.5),
            Vec3::new(0.5, 0.2, 0.5),
            Vec3::new(-1.0, 0.3, 0.2),
            Vec3::new(f32::NAN, 0.3, 0.2),
            Vec3::new(0.1, f32::INFINITY, 0.2),
            Vec3::new(f32::MAX, 1.0, 0.0),
            Vec3::new(1e-30, 3e-30, 2e-30),
        ];
        rgbs[..special.len()].copy_from_slice(&special);
        let bits = |v: &[Vec3]| -> Vec<[u32; 3]> {
            v.iter().map(|c| c.to_array().map(f32::to_bits)).collect()
        };
        for n in [150, 64, 37, 1] {
            let input = &rgbs[..n];
            let alone: Vec<Vec3> = input
                .iter()
                .map(|&c| table.expected_illuminant_srgb(c))
                .collect();
            let run = |f: &dyn Fn(ExpectedBlocks<'_>)| {
                let mut rgb = input.to_vec();
                f(ExpectedBlocks {
                    expected: &table.expected,
                    rgb: &mut rgb,
                });
                bits(&rgb)
            };
            let alone = bits(&alone);
            assert_same_on_every_instruction_set!(run, alone, table.simd, "{n}");
        }
        let mut all = rgbs.clone();
        table.expected_illuminant_srgb_many(&mut all);
        assert_eq!(
            bits(&all)[0],
            bits(&[table.expected_illuminant_srgb(rgbs[0])])[0]
        );
    }

    /// Termination: only the hero lane counts, as `to_xyz` with the terminated pdfs.
    #[test]
    fn hero_only_matches_terminated_wavelengths() {
        let table = LaneTable::get();
        for &u in &[0.03, 0.3, 0.55, 0.8, 0.9999] {
            let s = LaneSample::new(u);
            let mut wl = Wavelengths::sample_visible(u);
            let radiance_hero_first = Vec4::new(0.7, 0.2, 0.5, 0.9);
            // The same radiance in quarter order.
            let mut quarter = [0.0; 4];
            for j in 0..4 {
                quarter[(s.hero() + j) % 4] = radiance_hero_first[j];
            }
            wl.terminate_secondary();
            let expected = xyz_to_linear_srgb(LaneBasis::new(&wl).to_xyz(radiance_hero_first, &wl));
            let got = table.to_linear_srgb(&s, Vec4::from_array(quarter), true);
            assert!(
                (got - expected).abs().max_element() < 5e-4 * expected.abs().max_element(),
                "u {u}: {got} vs {expected}"
            );
            assert_eq!(hero_lane(&s)[s.hero()], 1.0);
            assert_eq!(hero_lane(&s).element_sum(), 1.0);
        }
    }

    /// A constant environment of RGB c, seen directly by stratified samples, averages to c.
    #[test]
    fn constant_environment_renders_as_its_rgb() {
        let table = LaneTable::get();
        for rgb in [
            Vec3::ONE,
            Vec3::new(0.9, 0.4, 0.1),
            Vec3::new(0.05, 0.2, 3.0),
        ] {
            let n = 65_536;
            let mut sum = Vec3::ZERO.as_dvec3();
            for i in 0..n {
                let s = LaneSample::new((i as f32 + 0.5) / n as f32);
                sum += table
                    .to_linear_srgb(&s, table.illuminant(&s, rgb), false)
                    .as_dvec3();
            }
            let mean = (sum / n as f64).as_vec3();
            assert!(
                ((mean - rgb).abs() / rgb.max_element()).max_element() < 1e-3,
                "{rgb}: {mean}"
            );
        }
    }
}
