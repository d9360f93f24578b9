use super::*;

/// The chooser picks each light with the probability of its power, and says so: a χ² test of
/// its choices against its pmf.
#[test]
fn chooser_picks_lights_in_proportion_to_their_power() {
    let powers = [3.0f32, 0.0, 1.0, 6.0, 0.5, 0.0];
    let lights = vec![Light::Environment; powers.len()];
    let set = Lights::new(lights, &powers, Vec::new(), false);
    let set = set.chooser(false);
    let total: f32 = powers.iter().sum();
    for (i, p) in powers.iter().enumerate() {
        assert!((set.pmf(i as u32) - p / total).abs() < 1e-6);
    }
    let n = 200_000;
    let mut counts = vec![0u64; powers.len()];
    let mut rng = crate::rng::Rng::new(3, 9);
    for _ in 0..n {
        let (i, pmf) = set.choose(rng.uniform()).unwrap();
        assert_eq!(pmf, set.pmf(i));
        counts[i as usize] += 1;
    }
    let mut chi2 = 0.0;
    let mut dof = 0;
    for (i, &c) in counts.iter().enumerate() {
        let expected = n as f64 * set.pmf(i as u32) as f64;
        if expected == 0.0 {
            assert_eq!(c, 0, "light {i} has no power and was chosen");
            continue;
        }
        chi2 += (c as f64 - expected).powi(2) / expected;
        dof += 1;
    }
    // 3 degrees of freedom: P(χ² > 16.27) = 0.001.
    assert_eq!(dof, 4);
    assert!(chi2 < 16.27, "χ² = {chi2}, counts {counts:?}");
    // The ends of [0, 1) pick the first and last lights with power.
    assert_eq!(set.choose(0.0).unwrap().0, 0);
    assert_eq!(set.choose(1.0 - f32::EPSILON).unwrap().0, 4);
}

#[test]
fn no_power_means_no_choice() {
    let set = Lights::new(vec![Light::Environment], &[0.0], Vec::new(), false);
    assert!(set.chooser(false).is_empty() && set.chooser(false).choose(0.5).is_none());
    assert!(set.environment().is_none());
    assert!(Lights::default().chooser(true).choose(0.3).is_none());
    // A constant environment is left to BSDF sampling under MIS, not under light sampling.
    let set = Lights::new(vec![Light::Environment], &[1.0], Vec::new(), true);
    assert!(set.chooser(true).is_empty() && set.chooser(false).pmf(0) == 1.0);
}
