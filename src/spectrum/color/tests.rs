use super::*;
use crate::rng::Rng;
use crate::spectrum::cie::{d65_normalised, spectrum_to_xyz};

/// Mean and standard error (from the sample variance) of `n` vector samples.
pub(crate) fn mean_and_stderr(n: usize, mut sample: impl FnMut(usize) -> Vec3) -> (Vec3, Vec3) {
    let (mut s, mut s2) = ([0.0f64; 3], [0.0f64; 3]);
    for i in 0..n {
        let v = sample(i).to_array();
        for k in 0..3 {
            s[k] += v[k] as f64;
            s2[k] += (v[k] as f64).powi(2);
        }
    }
    let nf = n as f64;
    let mean = s.map(|x| x / nf);
    let var: Vec<f64> = (0..3)
        .map(|k| (s2[k] / nf - mean[k] * mean[k]) * nf / (nf - 1.0))
        .collect();
    let se = Vec3::new(
        (var[0] / nf).sqrt() as f32,
        (var[1] / nf).sqrt() as f32,
        (var[2] / nf).sqrt() as f32,
    );
    (
        Vec3::new(mean[0] as f32, mean[1] as f32, mean[2] as f32),
        se,
    )
}

/// Asserts `|mean − expected| ≤ 3·SE` per component.
pub(crate) fn assert_within_3se(mean: Vec3, se: Vec3, expected: Vec3, what: &str) {
    let dev = (mean - expected).abs();
    assert!(
        dev.cmple(se * 3.0 + Vec3::splat(1e-6)).all(),
        "{what}: mean {mean} expected {expected} (SE {se}, |dev| {dev})"
    );
}

/// A smooth, strongly coloured test spectrum shaped like gold's normal reflectance: low in
/// the blue, a sigmoid rise around 520 nm, high in the red.
pub(crate) fn gold_like(l: f32) -> f32 {
    0.35 + 0.6 / (1.0 + (-(l - 520.0) / 18.0).exp()) + 0.02 * ((l - 360.0) / 60.0).sin()
}

/// Monte Carlo estimate (4-lane estimator) of a spectrum's XYZ.
fn mc_xyz(
    n: usize,
    seed: u64,
    f: impl Fn(f32) -> f32,
    sampler: fn(f32) -> Wavelengths,
    terminate: bool,
) -> (Vec3, Vec3) {
    let mut rng = Rng::new(seed, 0);
    mean_and_stderr(n, |_| {
        let mut wl = sampler(rng.uniform());
        if terminate {
            wl.terminate_secondary();
        }
        let l = wl.lambda();
        to_xyz(Vec4::new(f(l[0]), f(l[1]), f(l[2]), f(l[3])), &wl)
    })
}

#[test]
fn matrices_match_iec_61966_2_1() {
    // The 4-decimal matrices printed in IEC 61966-2-1. The printed inverse was computed from
    // the rounded forward matrix, hence the looser tolerance (the exact inverse starts
    // 3.2409699).
    let fwd = [
        [0.4124, 0.3576, 0.1805],
        [0.2126, 0.7152, 0.0722],
        [0.0193, 0.1192, 0.9505],
    ];
    let inv = [
        [3.2406, -1.5372, -0.4986],
        [-0.9689, 1.8758, 0.0415],
        [0.0557, -0.2040, 1.0570],
    ];
    for i in 0..3 {
        for j in 0..3 {
            assert!((SRGB_TO_XYZ_F64[i][j] - fwd[i][j]).abs() < 1e-4, "{i}{j}");
            assert!((XYZ_TO_SRGB_F64[i][j] - inv[i][j]).abs() < 5e-4, "{i}{j}");
            assert_eq!(LINEAR_SRGB_TO_XYZ.row(i)[j], SRGB_TO_XYZ_F64[i][j] as f32);
        }
    }
    for rgb in [
        Vec3::ONE,
        Vec3::new(0.2, 0.7, 0.1),
        Vec3::new(3.0, 0.0, -0.5),
    ] {
        let back = xyz_to_linear_srgb(linear_srgb_to_xyz(rgb));
        assert!((back - rgb).abs().max_element() < 1e-6, "{rgb} → {back}");
    }
    // White → xy (0.3127, 0.3290), Y = 1.
    let w = linear_srgb_to_xyz(Vec3::ONE);
    assert!((w.y - 1.0).abs() < 1e-6);
    assert!((w.x / w.element_sum() - 0.3127).abs() < 1e-6);
}

/// `L ≡ 1` gives equal-energy white with `Y = 1`, by quadrature and by Monte Carlo.
#[test]
fn constant_spectrum_is_equal_energy_white() {
    let q = spectrum_to_xyz(|_| 1.0);
    assert!((q.y - 1.0).abs() < 1e-6, "{q}");
    // Σx̄ ≈ Σȳ ≈ Σz̄ by the CIE's construction (equal-energy white has x = y = 1/3).
    assert!(
        (q.x - 1.000_08).abs() < 1e-5 && (q.z - 1.000_33).abs() < 1e-5,
        "{q}"
    );
    let (m, se) = mc_xyz(200_000, 1, |_| 1.0, Wavelengths::sample, false);
    assert_within_3se(m, se, q, "L ≡ 1");
    assert!((m.y - 1.0).abs() < 0.01);
}

/// D65 normalised → linear sRGB (1, 1, 1) within 0.5 % (quadrature and Monte Carlo).
#[test]
fn normalised_d65_is_srgb_white() {
    let q = xyz_to_linear_srgb(spectrum_to_xyz(d65_normalised));
    // The tables' white (x, y) = (0.312727, 0.329023) is within 3e-5 of sRGB's.
    assert!((q - Vec3::ONE).abs().max_element() < 5e-4, "{q}");
    let xyz = spectrum_to_xyz(d65_normalised);
    for sampler in [Wavelengths::sample, Wavelengths::sample_visible] {
        let (m, se) = mc_xyz(200_000, 2, d65_normalised, sampler, false);
        assert_within_3se(m, se, xyz, "D65");
        let rgb = xyz_to_linear_srgb(m);
        assert!((rgb - Vec3::ONE).abs().max_element() < 5e-3, "{rgb}");
    }
}

/// The 4-lane estimator is unbiased for a non-trivial spectrum, with uniform and visible
/// sampling, with and without terminating the secondary lanes.
#[test]
fn hero_estimator_is_unbiased() {
    let q = spectrum_to_xyz(gold_like);
    let ramp = |l: f32| (l - 360.0) / 470.0;
    let q_ramp = spectrum_to_xyz(ramp);
    let mut se_full = Vec3::ZERO;
    for (i, sampler) in [Wavelengths::sample, Wavelengths::sample_visible]
        .into_iter()
        .enumerate()
    {
        for terminate in [false, true] {
            let seed = 10 + 2 * i as u64 + terminate as u64;
            let (m, se) = mc_xyz(200_000, seed, gold_like, sampler, terminate);
            assert_within_3se(m, se, q, &format!("gold, sampler {i}, term {terminate}"));
            if i == 0 && !terminate {
                se_full = se;
            }
            if i == 0 && terminate {
                // Four stratified lanes beat one wavelength by a wide margin.
                assert!(se.y > 2.0 * se_full.y, "{se} vs {se_full}");
            }
            let (m, se) = mc_xyz(200_000, seed + 100, ramp, sampler, terminate);
            assert_within_3se(
                m,
                se,
                q_ramp,
                &format!("ramp, sampler {i}, term {terminate}"),
            );
        }
    }
}
