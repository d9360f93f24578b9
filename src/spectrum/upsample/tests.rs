use super::*;
use crate::rng::Rng;
use crate::spectrum::cie::{d65_normalised, spectrum_to_xyz};
use crate::spectrum::color::tests::{assert_within_3se, mean_and_stderr};
use crate::spectrum::color::{to_xyz, xyz_to_linear_srgb};

/// sRGB of an albedo spectrum lit by unit-luminance D65, by 1 nm quadrature.
fn albedo_round_trip(rgb: Vec3) -> Vec3 {
    let s = RgbAlbedoSpectrum::new(rgb);
    xyz_to_linear_srgb(spectrum_to_xyz(|l| s.eval(l) * d65_normalised(l)))
}

fn random_rgb(rng: &mut Rng) -> Vec3 {
    Vec3::new(rng.uniform(), rng.uniform(), rng.uniform())
}

/// Smits' terms rebuild the RGB they came from, in every channel order and with ties: white
/// adds to all channels, a secondary colour to all but the one it lacks, a primary to its
/// own; the weights are never negative.
#[test]
fn smits_terms_rebuild_their_rgb() {
    let secondary_lacks = |k: usize| [CYAN, MAGENTA, YELLOW].iter().position(|&c| c == k);
    let primary_of = |k: usize| [RED, GREEN, BLUE].iter().position(|&c| c == k);
    let v = [0.0, 0.25, 0.5, 1.0];
    for r in v {
        for g in v {
            for b in v {
                let rgb = Vec3::new(r, g, b);
                let (w, [(k1, w1), (k2, w2)]) = smits_terms(rgb);
                assert!(w >= 0.0 && w1 >= 0.0 && w2 >= 0.0, "{rgb}");
                let lacks = secondary_lacks(k1).expect("first term is a secondary");
                let own = primary_of(k2).expect("second term is a primary");
                for ch in 0..3 {
                    let got =
                        w + if ch != lacks { w1 } else { 0.0 } + if ch == own { w2 } else { 0.0 };
                    assert_eq!(got, rgb[ch], "{rgb} channel {ch}");
                }
            }
        }
    }
}

#[test]
fn basis_fits_meet_their_targets_exactly() {
    let b = &*BASIS;
    let a = constraint_matrix();
    for (k, target) in TARGETS.iter().enumerate() {
        assert!(b.exact[k], "basis {k} did not converge");
        let s = &b.nodes_f64[k];
        assert!(
            s.iter().all(|v| (0.0..=1.0).contains(v)),
            "basis {k}: {s:?}"
        );
        for (c, row) in a.iter().enumerate() {
            let v: f64 = row.iter().zip(s).map(|(x, y)| x * y).sum();
            assert!((v - target[c]).abs() < 1e-9, "basis {k} channel {c}: {v}");
        }
    }
    // White (constant 1) is D65 itself: within 3e-4 of sRGB white.
    for (c, row) in a.iter().enumerate() {
        let v: f64 = row.iter().sum();
        assert!((v - 1.0).abs() < 3e-4, "white channel {c}: {v}");
    }
}

#[test]
fn albedo_round_trips() {
    let cases = [
        (Vec3::ZERO, 1e-6),
        (Vec3::ONE, 3e-4),
        (Vec3::splat(0.18), 1e-4),
        (Vec3::splat(0.5), 2e-4),
        (Vec3::X, 3e-4),
        (Vec3::Y, 3e-4),
        (Vec3::Z, 3e-4),
        (Vec3::new(0.0, 1.0, 1.0), 3e-4),
        (Vec3::new(1.0, 0.0, 1.0), 3e-4),
        (Vec3::new(1.0, 1.0, 0.0), 3e-4),
        (Vec3::new(0.8, 0.3, 0.05), 3e-4),
        (Vec3::new(0.1, 0.6, 0.9), 3e-4),
    ];
    for (rgb, tol) in cases {
        let back = albedo_round_trip(rgb);
        let err = (back - rgb).abs().max_element();
        assert!(err <= tol, "{rgb} → {back} (error {err})");
    }
    let mut rng = Rng::new(3, 0);
    let mut worst = 0.0f32;
    for _ in 0..300 {
        let rgb = random_rgb(&mut rng);
        worst = worst.max((albedo_round_trip(rgb) - rgb).abs().max_element());
    }
    assert!(worst <= 3e-4, "worst round-trip error {worst}");
}

#[test]
fn albedo_spectra_are_bounded_and_greys_flat() {
    let mut rng = Rng::new(4, 0);
    let mut inputs: Vec<Vec3> = (0..300).map(|_| random_rgb(&mut rng)).collect();
    inputs.extend([
        Vec3::new(2.0, -1.0, 0.5),
        Vec3::new(f32::NAN, 0.3, f32::INFINITY),
        Vec3::splat(-5.0),
        Vec3::X,
        Vec3::Z,
    ]);
    for rgb in inputs {
        let s = RgbAlbedoSpectrum::new(rgb);
        for l in (340..=850).map(|l| l as f32 + 0.5) {
            let v = s.eval(l);
            assert!((0.0..=1.0 + 1e-6).contains(&v), "{rgb} at {l}: {v}");
        }
    }
    for g in [0.0, 0.04, 0.18, 0.5, 0.9, 1.0] {
        let s = RgbAlbedoSpectrum::new(Vec3::splat(g));
        for l in (360..=830).map(|l| l as f32) {
            assert_eq!(s.eval(l), g);
        }
    }
    // Clamping: out-of-range albedo behaves like its clamped value.
    assert_eq!(
        RgbAlbedoSpectrum::new(Vec3::new(2.0, -1.0, f32::NAN)),
        RgbAlbedoSpectrum::new(Vec3::new(1.0, 0.0, 0.0))
    );
}

#[test]
fn lane_basis_matches_the_spectra() {
    let mut rng = Rng::new(5, 0);
    for _ in 0..200 {
        let wl = Wavelengths::sample(rng.uniform());
        let lb = LaneBasis::new(&wl);
        let rgb = random_rgb(&mut rng);
        let hdr = rgb * 20.0 * rng.uniform();
        let a = RgbAlbedoSpectrum::new(rgb).eval4(&wl);
        assert!((lb.albedo(rgb) - a).abs().max_element() < 1e-6);
        let e = RgbIlluminantSpectrum::new(hdr).eval4(&wl);
        assert!((lb.illuminant(hdr) - e).abs().max_element() < 1e-5 * (1.0 + e.max_element()));
        // The tabulated CMFs give the same XYZ as the CIE tables, terminated lanes too.
        let mut wl = Wavelengths::sample_visible(rng.uniform());
        let lb = LaneBasis::new(&wl);
        let l = Vec4::new(rng.uniform(), rng.uniform(), rng.uniform(), rng.uniform()) * 3.0;
        for _ in 0..2 {
            let (fast, reference) = (lb.to_xyz(l, &wl), to_xyz(l, &wl));
            assert!((fast - reference).abs().max_element() < 1e-5 * reference.max_element());
            wl.terminate_secondary();
        }
    }
    // At and between the tables' own samples, every entry matches its source.
    for l in [360.0f32, 360.5, 401.25, 555.0, 587.6, 829.9, 830.0] {
        let lb = LaneBasis::new(&Wavelengths::sample((l - 360.0) / 470.0));
        let d = super::super::cie::d65(l) * d65_inverse_luminance();
        assert!((lb.d65.x - d).abs() < 1e-6 * d.max(1.0), "D65 at {l}");
        let c = super::super::cie::cmf(l);
        assert!((lb.cmf[0] - c).abs().max_element() < 1e-6, "CMF at {l}");
        let (i, f) = node_weights(l);
        for k in 0..6 {
            let want = (1.0 - f) * BASIS.nodes[k][i] + f * BASIS.nodes[k][i + 1];
            assert!((lb.basis[k].x - want).abs() < 1e-6, "basis {k} at {l}");
        }
    }
    let lb = LaneBasis::new(&Wavelengths::sample(0.5));
    assert_eq!(lb.illuminant(Vec3::new(f32::NAN, -1.0, 0.0)), Vec4::ZERO);
    assert!(!lb.illuminant(Vec3::splat(f32::INFINITY)).is_nan());
}

#[test]
fn illuminant_round_trips() {
    let rt = |rgb: Vec3| {
        let s = RgbIlluminantSpectrum::new(rgb);
        xyz_to_linear_srgb(spectrum_to_xyz(|l| s.eval(l)))
    };
    // RGB (1, 1, 1) is exactly the unit-luminance D65.
    let white = RgbIlluminantSpectrum::new(Vec3::ONE);
    for l in (360..=830).map(|l| l as f32) {
        assert!((white.eval(l) - d65_normalised(l)).abs() < 1e-6);
    }
    let w = rt(Vec3::ONE);
    assert!((w - Vec3::ONE).abs().max_element() < 5e-4, "{w}");
    for rgb in [
        Vec3::new(5.0, 2.0, 0.5),
        Vec3::new(0.01, 0.02, 0.03),
        Vec3::new(100.0, 0.0, 0.0),
        Vec3::new(0.0, 0.0, 3.0),
    ] {
        let back = rt(rgb);
        let err = (back - rgb).abs().max_element() / rgb.max_element();
        assert!(err < 3e-4, "{rgb} → {back}");
    }
    assert_eq!(rt(Vec3::splat(-1.0)), Vec3::ZERO);
}

/// The renderer's acceptance test in miniature: a constant RGB (1, 1, 1) environment seen
/// through the 4-lane estimator averages to sRGB (1, 1, 1) within 0.5 % and within 3 SE of
/// the quadrature value; a coloured one to its RGB.
#[test]
fn constant_environment_renders_as_its_rgb() {
    for (seed, rgb) in [(6, Vec3::ONE), (7, Vec3::new(0.9, 0.4, 0.1))] {
        let spectrum = RgbIlluminantSpectrum::new(rgb);
        let expected = spectrum_to_xyz(|l| spectrum.eval(l));
        let mut rng = Rng::new(seed, 0);
        let (m, se) = mean_and_stderr(200_000, |_| {
            let wl = Wavelengths::sample(rng.uniform());
            to_xyz(LaneBasis::new(&wl).illuminant(rgb), &wl)
        });
        assert_within_3se(m, se, expected, "environment");
        let srgb = xyz_to_linear_srgb(m);
        assert!(
            ((srgb - rgb).abs() / rgb.max_element()).max_element() < 5e-3,
            "{srgb}"
        );
    }
}
