use super::*;

/// The CDF of [`visible_pdf`], `F(λ) = (tanh(B(λ − C)) − T₀) / (T₁ − T₀)`.
fn visible_cdf(lambda_nm: f64) -> f64 {
    let (t0, t1) = visible_t_range();
    ((VIS_B * (lambda_nm - VIS_C)).tanh() - t0) / (t1 - t0)
}

#[test]
fn uniform_lanes_are_rotated_by_a_quarter() {
    for &u in &[0.0, 0.1, 0.25, 0.5, 0.74, 0.99, 1.0] {
        let wl = Wavelengths::sample(u);
        let l = wl.lambda();
        assert!((l[0] - (360.0 + 470.0 * u)).abs() < 1e-3);
        for j in 0..4 {
            assert!((360.0..=830.0).contains(&l[j]), "{l:?}");
            assert!((wl.pdf()[j] - 1.0 / 470.0).abs() < 1e-9);
            // λ_j − λ₀ ≡ j·Δ (mod 470).
            let d = (l[j] - l[0] - j as f32 * LANE_SPACING).rem_euclid(470.0);
            assert!(d.min(470.0 - d) < 1e-3, "u={u} {l:?}");
        }
    }
    // Out-of-range and NaN samples are clamped rather than producing wavelengths outside.
    assert_eq!(Wavelengths::sample(f32::NAN).hero(), 360.0);
    assert_eq!(Wavelengths::sample(-3.0).hero(), 360.0);
    assert_eq!(Wavelengths::sample(7.0).hero(), 830.0);
}

/// Stratified hero samples `(s + ½)/n`: the heroes are evenly spaced, and the `4n` lane
/// wavelengths are uniform — their empirical CDF is within `1/n` of the uniform CDF (a
/// Kolmogorov–Smirnov distance), and for `n` a multiple of 4 each of `n` equal bins holds
/// exactly 4 lanes. (For other `n` some companions land exactly on bin edges.)
#[test]
fn stratified_samples_cover_the_range_uniformly() {
    for &n in &[1usize, 3, 4, 16, 37, 64, 256, 1000] {
        let mut all = Vec::new();
        for s in 0..n {
            let wl = Wavelengths::sample((s as f32 + 0.5) / n as f32);
            let expected = 360.0 + 470.0 * (s as f32 + 0.5) / n as f32;
            assert!((wl.hero() - expected).abs() < 1e-3);
            all.extend(wl.lambda().map(|l| (l as f64 - 360.0) / 470.0));
        }
        all.sort_by(f64::total_cmp);
        let m = all.len() as f64;
        let ks = all
            .iter()
            .enumerate()
            .map(|(k, &f)| (k as f64 / m - f).abs().max(((k + 1) as f64 / m - f).abs()))
            .fold(0.0, f64::max);
        assert!(ks <= 1.0 / n as f64 + 1e-6, "n={n}: KS distance {ks}");
        if n % 4 == 0 {
            let mut counts = vec![0usize; n];
            for f in &all {
                counts[((f * n as f64) as usize).min(n - 1)] += 1;
            }
            assert!(counts.iter().all(|&c| c == 4), "n={n}: {counts:?}");
        }
    }
}

#[test]
fn visible_density_is_normalised_and_sampled_by_its_inverse_cdf() {
    // ∫ p = 1 (midpoint rule on 0.01 nm).
    let integral: f64 = (0..47_000)
        .map(|i| visible_pdf(360.0 + (i as f64 + 0.5) * 0.01) * 0.01)
        .sum();
    assert!((integral - 1.0).abs() < 1e-9, "{integral}");
    assert_eq!(visible_pdf(359.0), 0.0);
    for &u in &[0.0, 0.2, 0.5, 0.8, 0.999] {
        let l = visible_inverse_cdf(u);
        assert!((visible_cdf(l) - u).abs() < 1e-9);
    }
    assert!((visible_inverse_cdf(1.0) - 830.0).abs() < 1e-6);
    // Lanes: stratified in the CDF, pdfs match the density.
    let n = 64;
    let mut counts = vec![0usize; n];
    for s in 0..n {
        let wl = Wavelengths::sample_visible((s as f32 + 0.5) / n as f32);
        for (l, p) in wl.lambda().into_iter().zip(wl.pdf()) {
            assert!((360.0..=830.0).contains(&l));
            assert!((p as f64 - visible_pdf(l as f64)).abs() < 7.5e-3 * p as f64);
            let b = ((visible_cdf(l as f64) * n as f64) as usize).min(n - 1);
            counts[b] += 1;
        }
    }
    assert!(counts.iter().all(|&c| c == 4), "{counts:?}");
    // The f32 evaluation against the f64 inverse CDF, densely.
    let mut worst = 0.0f64;
    for i in 0..100_000 {
        // u < 1: at u = 1 the lanes wrap round to λ_min.
        let u = i as f32 / 100_000.0;
        let hero = Wavelengths::sample_visible(u);
        worst = worst.max((hero.hero() as f64 - visible_inverse_cdf(u as f64)).abs());
    }
    assert!(
        worst < 0.01,
        "tabulated wavelengths off by up to {worst} nm"
    );
    // The reported pdf is the exact density of the sampler: within each knot interval
    // the wavelengths are uniform, and the interval holds 1/N of the probability.
    let t = &*VISIBLE_TABLE;
    let mass: f64 = (0..VISIBLE_KNOTS)
        .map(|i| t.pdf[i] as f64 * (t.lambda[i + 1] - t.lambda[i]) as f64)
        .sum();
    assert!((mass - 1.0).abs() < 1e-4, "{mass}");
    for i in [0, 1, 1000, 2048, 4095] {
        let u = (i as f32 + 0.5) / VISIBLE_KNOTS as f32;
        let wl = Wavelengths::sample_visible(u);
        assert_eq!(wl.pdf()[0], t.pdf[i]);
        assert!(wl.hero() > t.lambda[i] && wl.hero() < t.lambda[i + 1]);
    }
}

#[test]
fn terminate_secondary_keeps_only_the_hero() {
    let mut wl = Wavelengths::sample(0.3);
    assert!(!wl.secondary_terminated());
    let before = wl;
    wl.terminate_secondary();
    assert!(wl.secondary_terminated());
    assert_eq!(wl.lambda(), before.lambda());
    assert_eq!(wl.pdf()[0], before.pdf()[0] / 4.0);
    assert_eq!(&wl.pdf()[1..], &[0.0; 3]);
    let once = wl;
    wl.terminate_secondary();
    assert_eq!(wl, once, "idempotent");
}
