use super::*;
use crate::optics::{brewster_angle, critical_angle};
use proptest::prelude::*;

const TOL: f64 = 1e-9;
const N_BK7: f64 = 1.5167984379;
const AIR: Complex64 = Complex64::new(1.0, 0.0);

fn c(n: f64, k: f64) -> Complex64 {
    Complex64::new(n, k)
}

fn cos_deg(theta: f64) -> f64 {
    theta.to_radians().cos()
}

fn assert_fresnel(got: Fresnel, rs: f64, rp: f64, r: f64, what: &str) {
    for (name, g, want) in [
        ("R_s", got.r_perp, rs),
        ("R_p", got.r_par, rp),
        ("R", got.r, r),
    ] {
        assert!(
            (g - want).abs() < TOL,
            "{what}: {name} = {g:.12}, expected {want:.10}"
        );
    }
}

/// REFERENCE_VALUES.md §3: N-BK7 at 587.6 nm.
#[test]
fn bk7_external_and_internal_table() {
    #[rustfmt::skip]
        let table: [(bool, f64, f64, f64, f64); 13] = [
            (true, 0.0, 0.0421643600, 0.0421643600, 0.0421643600),
            (true, 30.0, 0.0606604787, 0.0267825625, 0.0437215206),
            (true, 45.0, 0.0959779333, 0.0092117637, 0.0525948485),
            (true, 60.0, 0.1823461943, 0.0015700609, 0.0919581276),
            (true, 80.0, 0.5451412145, 0.2357514611, 0.3904463378),
            (true, 89.0, 0.9406268586, 0.8686032440, 0.9046150513),
            (false, 0.0, 0.0421643600, 0.0421643600, 0.0421643600),
            (false, 20.0, 0.0625779059, 0.0254866709, 0.0440322884),
            (false, 30.0, 0.1133852065, 0.0043703589, 0.0588777827),
            (false, 40.0, 0.4607921274, 0.1511185062, 0.3059553168),
            (false, 41.0, 0.7074978508, 0.4471824688, 0.5773401598),
            (false, 42.0, 1.0, 1.0, 1.0),
            (false, 60.0, 1.0, 1.0, 1.0),
        ];
    for (external, theta, rs, rp, r) in table {
        let (n_i, n_t) = if external { (1.0, N_BK7) } else { (N_BK7, 1.0) };
        let what = format!(
            "BK7 {} {theta}°",
            if external { "air->glass" } else { "glass->air" }
        );
        assert_fresnel(
            fresnel_dielectric(cos_deg(theta), n_i, n_t),
            rs,
            rp,
            r,
            &what,
        );
        // The complex formula with k = 0 gives the same, TIR included.
        let fc = fresnel_complex(cos_deg(theta), c(n_i, 0.0), c(n_t, 0.0));
        assert_fresnel(fc, rs, rp, r, &format!("{what} (complex, k = 0)"));
        // And the f32 four-lane form, in a lane next to other pairs of indices.
        let lanes = fresnel_dielectric_lanes(
            cos_deg(theta) as f32,
            Vec4::new(1.0, n_i as f32, 1.33, 2.4),
            Vec4::new(1.0, n_t as f32, 1.0, 1.0),
        );
        assert!(
            (lanes.y as f64 - r).abs() < 2e-6,
            "{what} (lanes): {}",
            lanes.y
        );
        assert_eq!(lanes.x, 0.0, "{what}: equal indices reflect nothing");
    }
}

#[test]
fn bk7_normal_incidence() {
    let r = normal_incidence_reflectance(N_BK7, 0.0);
    assert!((r - 0.0421643600).abs() < TOL);
    assert!((fresnel_dielectric(1.0, 1.0, N_BK7).r - r).abs() < 1e-15);
}

/// REFERENCE_VALUES.md §2: gold at 550 nm, both tables.
#[test]
fn gold_550nm_angular_tables() {
    #[rustfmt::skip]
        let jc: [(f64, f64, f64, f64); 5] = [
            (0.0, 0.7915532837, 0.7915532837, 0.7915532837),
            (30.0, 0.8198323804, 0.7623533354, 0.7910928579),
            (60.0, 0.8952466500, 0.6892989679, 0.7922728089),
            (80.0, 0.9628499933, 0.7645478904, 0.8636989418),
            (89.0, 0.9962099650, 0.9692388955, 0.9827244302),
        ];
    #[rustfmt::skip]
        let pbrt: [(f64, f64, f64, f64); 5] = [
            (0.0, 0.8474782800, 0.8474782800, 0.8474782800),
            (30.0, 0.8684654023, 0.8253284535, 0.8468969279),
            (60.0, 0.9240832110, 0.7625849990, 0.8433341050),
            (80.0, 0.9732964295, 0.8077701469, 0.8905332882),
            (89.0, 0.9972880938, 0.9746876186, 0.9859878562),
        ];
    for (eta, table, name) in [
        (c(0.4241492537, 2.4720507463), jc, "Au J&C"),
        (c(0.3504088361, 2.7140631082), pbrt, "Au pbrt-v4"),
    ] {
        for (theta, rs, rp, r) in table {
            let got = fresnel_complex(cos_deg(theta), AIR, eta);
            assert_fresnel(got, rs, rp, r, &format!("{name} {theta}°"));
            // The f32 closed form, every lane.
            let fast = fresnel_conductor(
                cos_deg(theta) as f32,
                Vec4::splat(eta.re as f32),
                Vec4::splat(eta.im as f32),
            );
            let worst = (fast - Vec4::splat(r as f32)).abs().max_element();
            assert!(worst < 2e-6, "{name} {theta}°: conductor {fast} vs {r}");
        }
    }
}

/// REFERENCE_VALUES.md §1: every metal's normal-incidence reflectance, by the closed form
/// and by the complex Fresnel formula at θ = 0.
#[test]
fn metals_normal_incidence_table() {
    #[rustfmt::skip]
        let table: [(f64, f64, f64); 24] = [
            (1.3830882353, 1.9155000000, 0.4081937189), (0.4241492537, 2.4720507463, 0.7915532837),
            (0.1555737705, 3.6024449649, 0.9565222664), (0.0400000000, 2.6483970588, 0.9802361947),
            (0.0595820896, 3.5973671642, 0.9830537297), (0.0522248244, 4.4093583138, 0.9898343950),
            (1.2404411765, 2.3929411765, 0.5382576915), (1.0066268657, 2.5823074627, 0.6235101484),
            (0.2377985948, 3.6264145199, 0.9352181033), (0.6332384209, 5.4543508072, 0.9218644041),
            (1.0151917820, 6.6272830743, 0.9153687345), (1.5580311881, 7.7124126856, 0.9056093826),
            (1.5084580889, 1.8788498330, 0.3857093383), (0.3504088361, 2.7140631082, 0.8474782800),
            (0.1677895223, 3.1378160184, 0.9401266068), (0.1516909674, 2.4704204676, 0.9183290210),
            (0.1247768295, 3.3395996983, 0.9598079122), (0.1394098384, 4.1287732195, 0.9696026900),
            (1.1658078584, 2.3938568782, 0.5525277197), (0.9581618042, 2.5770647334, 0.6341378863),
            (0.2165606160, 3.6377409287, 0.9411247239), (0.6179529129, 5.4694228160, 0.9240199040),
            (0.9585690152, 6.6869676917, 0.9210266679), (1.4747700229, 7.7941090390, 0.9117863203),
        ];
    for (n, k, want) in table {
        let closed = normal_incidence_reflectance(n, k);
        assert!(
            (closed - want).abs() < TOL,
            "n={n} k={k}: {closed} vs {want}"
        );
        let f = fresnel_complex(1.0, AIR, c(n, k));
        assert_fresnel(f, want, want, want, &format!("n={n} k={k} at 0°"));
    }
}

#[test]
fn total_reflection_beyond_the_critical_angle() {
    let theta_c = critical_angle(N_BK7, 1.0).unwrap();
    for theta in [
        theta_c + 1e-9,
        theta_c + 0.1,
        1.2,
        std::f64::consts::FRAC_PI_2,
    ] {
        assert_eq!(fresnel_dielectric(theta.cos(), N_BK7, 1.0), Fresnel::TOTAL);
        let fc = fresnel_complex(theta.cos(), c(N_BK7, 0.0), AIR);
        assert!((fc.r - 1.0).abs() < 1e-12 && (fc.r_par - 1.0).abs() < 1e-12);
    }
    // Just below it, strictly less than one.
    assert!(fresnel_dielectric((theta_c - 1e-3).cos(), N_BK7, 1.0).r < 1.0);
}

#[test]
fn parallel_reflectance_vanishes_at_brewster() {
    for (n_i, n_t) in [
        (1.0, N_BK7),
        (N_BK7, 1.0),
        (1.0, 1.333),
        (1.0, 2.4174808703),
    ] {
        let theta_b = brewster_angle(n_i, n_t);
        let f = fresnel_dielectric(theta_b.cos(), n_i, n_t);
        assert!(f.r_par < 1e-15, "R_p({n_i}->{n_t}) = {}", f.r_par);
        assert!(f.r_perp > 1e-3);
    }
    let theta_b = brewster_angle(1.0, N_BK7).to_degrees();
    assert!((theta_b - 56.60379906).abs() < 1e-7);
}

#[test]
fn grazing_incidence_reflects_everything() {
    assert_eq!(fresnel_dielectric(0.0, 1.0, 1.5).r, 1.0);
    assert!((fresnel_complex(0.0, AIR, c(0.42, 2.47)).r - 1.0).abs() < 1e-12);
}

#[test]
fn equal_indices_reflect_nothing() {
    assert_eq!(fresnel_dielectric(0.0, 1.5, 1.5), Fresnel::NONE);
    assert_eq!(fresnel_dielectric(0.7, 1.5, 1.5), Fresnel::NONE);
    assert_eq!(
        fresnel_complex(0.0, c(1.3, 0.1), c(1.3, 0.1)),
        Fresnel::NONE
    );
}

#[test]
fn sign_of_cos_is_ignored() {
    assert_eq!(
        fresnel_dielectric(-0.3, 1.0, 1.5),
        fresnel_dielectric(0.3, 1.0, 1.5)
    );
    let eta = c(0.42, 2.47);
    assert_eq!(
        fresnel_complex(-0.3, AIR, eta),
        fresnel_complex(0.3, AIR, eta)
    );
}

#[test]
fn transmittance_is_one_minus_r() {
    let f = fresnel_dielectric(0.5, 1.0, N_BK7);
    assert_eq!(f.t(), 1.0 - f.r);
    assert_eq!(transmittance(0.25), 0.75);
}

/// The wrong root of cos θ_t for gold (air incident): r⊥ → 1/r⊥, R > 1. The branch matters.
#[test]
fn branch_choice_matters_for_a_conductor() {
    let eta = c(0.4241492537, 2.4720507463);
    let cos_i = cos_deg(60.0);
    let cos_t = cos_transmitted(AIR, eta, 1.0 - cos_i * cos_i);
    // The chosen branch is the decaying wave carrying power into the metal.
    let nt_cos_t = eta * cos_t;
    assert!(nt_cos_t.im > 0.0 && nt_cos_t.re > 0.0);
    let right = fresnel_from_cosines(cos_i, cos_t, AIR, eta);
    assert!((right.r_perp - 0.8952466500).abs() < TOL);
    // The other root: unphysical gain. (Unclamped, since `from_polarised` would clamp.)
    let wrong = reflectance_complex(AIR * cos_i, eta * -cos_t);
    assert!((wrong - 1.0 / 0.8952466500).abs() < 1e-8, "{wrong}");
}

/// With an absorbing incident medium, forcing Im(n_t cos θ_t) ≥ 0 gives |r|² ≫ 1 while the
/// principal branch of cos θ_t stays close to the lossless result.
#[test]
fn branch_choice_for_an_absorbing_incident_medium() {
    let (wine, glass) = (c(1.34, 0.05), c(1.5, 0.0));
    let cos_i = cos_deg(30.0);
    let sin2_i = 1.0 - cos_i * cos_i;
    let chosen = cos_transmitted(wine, glass, sin2_i);
    let f = fresnel_complex(cos_i, wine, glass);
    // Nearly the lossless 1.34 -> 1.5 result.
    let lossless = fresnel_dielectric(cos_i, 1.34, 1.5);
    assert!((f.r_perp - lossless.r_perp).abs() < 1e-3 && (f.r_par - lossless.r_par).abs() < 1e-3);
    // The "decaying" rule Im(n_t cos θ_t) >= 0 picks the other root here...
    assert!((glass * chosen).im < 0.0);
    let forced = -chosen;
    assert!((glass * forced).im > 0.0);
    // ...and that root is unphysical.
    let r_perp_forced = reflectance_complex(wine * cos_i, glass * forced);
    assert!(r_perp_forced > 100.0, "{r_perp_forced}");
    // Tiny absorption (real wine, k ~ 1e-8) must not change anything either.
    let tiny = fresnel_complex(cos_i, c(1.34, 1e-8), glass);
    assert!((tiny.r - lossless.r).abs() < 1e-7);
}

#[test]
fn glass_to_absorbing_liquid_is_close_to_dielectric() {
    // Red wine-ish: the imaginary part hardly changes the interface reflectance.
    for theta in [0.0, 30.0, 60.0, 85.0] {
        let a = fresnel_complex(cos_deg(theta), c(N_BK7, 0.0), c(1.34, 1e-6));
        let b = fresnel_dielectric(cos_deg(theta), N_BK7, 1.34);
        assert!((a.r - b.r).abs() < 1e-5, "{theta}: {} vs {}", a.r, b.r);
    }
}

/// [`fresnel_conductor`] (f32) against [`fresnel_complex`] (f64) at one input, lane x (the
/// other lanes fixed cases), within 10⁻⁵ plus 10⁻⁶ / |a + ib|, where a + ib =
/// (n + ik) cos θ_t / n_i (the closed form's √(a² + b²)). Near the critical angle of a
/// lossless medium a + ib → 0 and R is steep in it: the f32 rounding of cos θ_i and of
/// s² = 1 − cos² θ_i (~10⁻⁷ absolute) moves a² + b² by as much and R by ~2·10⁻⁷ / |a + ib|,
/// so the tolerance grows so there, as `prop_dielectric_lanes_equal_f64`'s does with 1 / cos θ_t.
fn check_conductor_closed_form(
    cos_i: f64,
    n_i: f64,
    n: f64,
    k: f64,
) -> Result<(), proptest::test_runner::TestCaseError> {
    let want = fresnel_complex(cos_i, c(n_i, 0.0), c(n, k)).r;
    let lanes = Vec4::new((n / n_i) as f32, 1.0, 2.5, 0.3);
    let kappa = Vec4::new((k / n_i) as f32, 0.0, 3.0, 5.0);
    let got = fresnel_conductor(cos_i as f32, lanes, kappa);
    let eta = c(n, k);
    let nt_cos_t = eta * cos_transmitted(c(n_i, 0.0), eta, 1.0 - cos_i * cos_i) / n_i;
    let tol = 1e-5 + 1e-6 / nt_cos_t.norm();
    prop_assert!(
        (got.x as f64 - want).abs() < tol,
        "{} vs {} (tolerance {tol})",
        got.x,
        want
    );
    prop_assert!(got.cmpge(Vec4::ZERO).all() && got.cmple(Vec4::splat(1.0 + 1e-6)).all());
    Ok(())
}

/// The case proptest found 3.5·10⁻⁵ off the f64 value (the fixed 10⁻⁵ the check had then):
/// a lossless medium of relative index 0.264 seen 0.002° short of its critical angle, where
/// |a + ib| = 0.0044.
#[test]
fn conductor_closed_form_near_the_critical_angle() {
    check_conductor_closed_form(
        0.9645951354891196,
        1.9886374860970863,
        0.5245460162002951,
        0.0,
    )
    .unwrap();
}

fn snell_cos_t(cos_i: f64, n_i: f64, n_t: f64) -> Option<f64> {
    let sin2_t = (n_i / n_t).powi(2) * (1.0 - cos_i * cos_i);
    (sin2_t < 1.0).then(|| (1.0 - sin2_t).sqrt())
}

proptest! {
    #[test]
    fn prop_energy_conservation_and_range(cos_i in 0.0f64..=1.0, n_i in 1.0f64..3.0, n_t in 1.0f64..3.0) {
        let f = fresnel_dielectric(cos_i, n_i, n_t);
        for r in [f.r, f.r_perp, f.r_par] {
            prop_assert!((0.0..=1.0).contains(&r));
        }
        prop_assert!((f.r + f.t() - 1.0).abs() < 1e-15);
        prop_assert!((0.0..=1.0).contains(&f.t()));
        // Dielectrics: s always reflects at least as much as p.
        prop_assert!(f.r_perp >= f.r_par - 1e-15);
    }

    #[test]
    fn prop_reciprocity(cos_i in 0.0f64..=1.0, n_i in 1.0f64..3.0, n_t in 1.0f64..3.0) {
        if let Some(cos_t) = snell_cos_t(cos_i, n_i, n_t) {
            let there = fresnel_dielectric(cos_i, n_i, n_t);
            let back = fresnel_dielectric(cos_t, n_t, n_i);
            prop_assert!((there.r_perp - back.r_perp).abs() < 1e-9);
            prop_assert!((there.r_par - back.r_par).abs() < 1e-9);
            prop_assert!((there.r - back.r).abs() < 1e-9);
        }
    }

    #[test]
    fn prop_complex_with_zero_k_equals_dielectric(cos_i in 0.0f64..=1.0, n_i in 1.0f64..3.0, n_t in 1.0f64..3.0) {
        let d = fresnel_dielectric(cos_i, n_i, n_t);
        let z = fresnel_complex(cos_i, c(n_i, 0.0), c(n_t, 0.0));
        prop_assert!((d.r_perp - z.r_perp).abs() < 1e-12, "{:?} vs {:?}", d, z);
        prop_assert!((d.r_par - z.r_par).abs() < 1e-12, "{:?} vs {:?}", d, z);
        prop_assert!((d.r - z.r).abs() < 1e-12, "{:?} vs {:?}", d, z);
    }

    #[test]
    fn prop_conductor_range_and_decaying_branch(
        cos_i in 0.0f64..=1.0, n_i in 1.0f64..2.0, n in 0.01f64..4.0, k in 0.0f64..8.0,
    ) {
        let eta = c(n, k);
        let cos_t = cos_transmitted(c(n_i, 0.0), eta, 1.0 - cos_i * cos_i);
        let nt_cos_t = eta * cos_t;
        prop_assert!(nt_cos_t.im >= -1e-12 && nt_cos_t.re >= -1e-12, "{nt_cos_t}");
        // Unclamped reflectances are within [0, 1] (up to rounding).
        let rs = reflectance_complex(c(n_i, 0.0) * cos_i, nt_cos_t);
        let rp = reflectance_complex(eta * cos_i, c(n_i, 0.0) * cos_t);
        prop_assert!(rs <= 1.0 + 1e-12 && rp <= 1.0 + 1e-12, "{rs} {rp}");
        let f = fresnel_complex(cos_i, c(n_i, 0.0), eta);
        prop_assert!((0.0..=1.0).contains(&f.r));
        prop_assert!((f.r + f.t() - 1.0).abs() < 1e-15);
    }

    /// The f32 closed form equals the exact complex formula for a non-absorbing incident
    /// medium, lossless media (κ = 0, with total internal reflection) included.
    #[test]
    fn prop_conductor_closed_form_equals_complex(
        cos_i in 0.0f64..=1.0, n_i in 1.0f64..2.0, n in 0.01f64..4.0, k in 0.0f64..8.0,
        lossless in proptest::bool::weighted(0.1),
    ) {
        let k = if lossless { 0.0 } else { k };
        check_conductor_closed_form(cos_i, n_i, n, k)?;
    }

    /// The f32 four-lane form equals the f64 function lane by lane, total internal
    /// reflection and equal indices included.
    #[test]
    fn prop_dielectric_lanes_equal_f64(
        cos_i in -1.0f64..=1.0,
        pairs in proptest::array::uniform4((1.0f64..2.6, 1.0f64..2.6)),
        equal in proptest::bool::weighted(0.1),
    ) {
        let pairs = pairs.map(|(a, b)| if equal { (a, a) } else { (a, b) });
        let n_i = Vec4::from_array(pairs.map(|p| p.0 as f32));
        let n_t = Vec4::from_array(pairs.map(|p| p.1 as f32));
        let got = fresnel_dielectric_lanes(cos_i as f32, n_i, n_t);
        let cos_i = cos_i as f32 as f64;
        for l in 0..4 {
            let (a, b) = (n_i[l] as f64, n_t[l] as f64);
            // Near the critical angle R is steep in cos θ_t = √(1 − sin²θ_t): f32 rounding
            // of sin²θ_t (~10⁻⁷) moves it by ~10⁻⁶ / cos θ_t, and the tolerance grows so.
            let sin2_t = (a / b).powi(2) * (1.0 - cos_i * cos_i);
            let tol = 2e-5 + 1e-6 / (1.0 - sin2_t).abs().sqrt();
            let want = fresnel_dielectric(cos_i, a, b).r;
            prop_assert!((got[l] as f64 - want).abs() < tol, "lane {l}: {} vs {want}", got[l]);
        }
    }

    #[test]
    fn prop_normal_incidence_closed_form(n in 0.01f64..4.0, k in 0.0f64..8.0) {
        let f = fresnel_complex(1.0, AIR, c(n, k));
        prop_assert!((f.r - normal_incidence_reflectance(n, k)).abs() < 1e-12);
    }
}
