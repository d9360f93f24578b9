use super::chi2;
use super::*;
use crate::rng::Rng;
use rayon::prelude::*;

/// Gold and copper, (n, k) at 650, 550 and 450 nm (Johnson & Christy 1972, rounded), the
/// fourth lane a copy of the second.
fn gold() -> (Vec4, Vec4) {
    (
        Vec4::new(0.166, 0.433, 1.38, 0.433),
        Vec4::new(3.15, 2.35, 1.91, 2.35),
    )
}

fn copper() -> (Vec4, Vec4) {
    (
        Vec4::new(0.214, 1.02, 1.24, 1.02),
        Vec4::new(3.67, 2.58, 2.40, 2.58),
    )
}

const ALPHAS: [(f32, f32); 6] = [
    (0.05, 0.05),
    (0.2, 0.2),
    (0.5, 0.5),
    (1.0, 1.0),
    (0.05, 0.3),
    (0.5, 0.1),
];

/// Incident directions at θ = 0°, 30°, 60° and 85° (grazing), φ = 0.7 rad.
fn incident(theta_deg: f32) -> Vec3 {
    let (t, phi) = (theta_deg.to_radians(), 0.7f32);
    Vec3::new(t.sin() * phi.cos(), t.sin() * phi.sin(), t.cos())
}

const THETAS: [f32; 4] = [0.0, 30.0, 60.0, 85.0];

/// Every non-delta BSDF configuration the tests cover, named.
fn cases() -> Vec<(String, SurfaceBsdf, Vec3)> {
    let mut out = Vec::new();
    let push = |out: &mut Vec<_>, name: String, bsdf: SurfaceBsdf, wo: Vec3| {
        out.push((name, bsdf, wo));
    };
    for &theta in &THETAS {
        let wo = incident(theta);
        push(
            &mut out,
            format!("diffuse θ={theta}"),
            SurfaceBsdf::plain(Bsdf::Diffuse(Diffuse::new(Vec4::splat(0.7)))),
            wo,
        );
        let mut two = SurfaceBsdf::plain(Bsdf::Diffuse(Diffuse::new(Vec4::splat(0.5))));
        two.two_sided = true;
        push(
            &mut out,
            format!("two-sided diffuse from behind θ={theta}"),
            two,
            -wo,
        );
        let mut masked = SurfaceBsdf::plain(Bsdf::Diffuse(Diffuse::new(Vec4::splat(0.5))));
        masked.opacity = 0.6;
        push(&mut out, format!("masked diffuse θ={theta}"), masked, wo);
        let smooth_plastic = Plastic::new(
            Vec4::new(0.8, 0.4, 0.2, 0.4),
            Vec4::ONE,
            Coating::new(1.49, None),
            false,
        );
        push(
            &mut out,
            format!("plastic θ={theta}"),
            SurfaceBsdf::plain(Bsdf::Plastic(smooth_plastic)),
            wo,
        );
        for distribution in [Distribution::Ggx, Distribution::Beckmann] {
            for &(au, av) in &ALPHAS {
                let mf = Some(Microfacet::new(distribution, au, av));
                let rough = Plastic::new(
                    Vec4::new(0.8, 0.4, 0.2, 0.4),
                    Vec4::ONE,
                    Coating::new(1.49, mf),
                    true,
                );
                push(
                    &mut out,
                    format!("roughplastic {distribution:?} α=({au}, {av}) θ={theta}"),
                    SurfaceBsdf::plain(Bsdf::Plastic(rough)),
                    wo,
                );
                for (metal, (eta, kappa)) in [("gold", gold()), ("copper", copper())] {
                    push(
                        &mut out,
                        format!("{metal} {distribution:?} α=({au}, {av}) θ={theta}"),
                        SurfaceBsdf::plain(Bsdf::Conductor(Conductor::new(
                            eta,
                            kappa,
                            Vec4::ONE,
                            mf,
                        ))),
                        wo,
                    );
                }
                for eta in [1.33f32, 1.5] {
                    for (side, w) in [("outside", wo), ("inside", -wo)] {
                        push(
                            &mut out,
                            format!("dielectric η={eta} {side} {distribution:?} α=({au}, {av}) θ={theta}"),
                            SurfaceBsdf::plain(Bsdf::Dielectric(Dielectric::new(Vec4::splat(eta), mf))),
                            w,
                        );
                    }
                }
            }
        }
    }
    out
}

#[test]
fn sampling_matches_the_pdf_by_chi2() {
    let cases = cases();
    // Šidák: the whole family of tests fails by chance with probability 1 %.
    let alpha = 1.0 - 0.99f64.powf(1.0 / cases.len() as f64);
    let results: Vec<(String, chi2::Chi2)> = cases
        .par_iter()
        .enumerate()
        .map(|(i, (name, bsdf, wo))| {
            (
                name.clone(),
                chi2::test(bsdf, *wo, 100_000, 1000 + i as u64),
            )
        })
        .collect();
    write_table(
        "chi2",
        &format!("| case | p-value |\n|---|---|\n{}", {
            let rows: Vec<String> = results
                .iter()
                .map(|(name, r)| format!("| {name} | {:.3e} |", r.p_value))
                .collect();
            rows.join("\n")
        }),
    );
    let failures: Vec<String> = results
        .iter()
        .filter(|(_, r)| r.p_value < alpha)
        .map(|(name, r)| format!("{name}: {r:?}"))
        .collect();
    assert!(
        failures.is_empty(),
        "{} of {} χ² tests below p = {alpha:.2e}:\n{}",
        failures.len(),
        cases.len(),
        failures.join("\n")
    );
}

/// A sample's pdf and weight agree with `pdf` and `eval`: weight = f·|cos θ_i|/pdf.
#[test]
fn sample_eval_and_pdf_agree() {
    for (name, bsdf, wo) in cases() {
        let mut rng = Rng::new(7, 3);
        for _ in 0..2000 {
            let (ul, u) = (rng.uniform(), Vec2::new(rng.uniform(), rng.uniform()));
            let Some(s) = bsdf.sample(wo, ul, u) else {
                continue;
            };
            if s.lobe.is_specular() {
                continue;
            }
            // A refraction that leaves its facet near grazing (near the critical angle) moves
            // a lot with the facet: recomputing the facet from wi there loses digits in f32.
            if s.lobe.is_transmission() {
                let m = (s.wi * s.eta + wo).normalize();
                if s.wi.dot(m).abs() < 0.1 || wo.dot(m).abs() < 0.1 {
                    continue;
                }
            }
            let pdf = bsdf.pdf(wo, s.wi);
            assert!(
                (pdf - s.pdf).abs() <= 2e-3 * s.pdf.max(pdf) + 1e-6,
                "{name}: sample pdf {} != pdf {pdf} at {:?}",
                s.pdf,
                s.wi
            );
            let want = bsdf.eval(wo, s.wi) * s.wi.z.abs() / s.pdf;
            let tol = 2e-3 * want.max_element().max(s.weight.max_element()) + 1e-6;
            assert!(
                (want - s.weight).abs().max_element() <= tol,
                "{name}: weight {} != f cos/pdf {want}",
                s.weight
            );
            assert!(
                (s.wi.length() - 1.0).abs() < 1e-4,
                "{name}: |wi| = {}",
                s.wi.length()
            );
        }
    }
}

/// f(wo, wi) = f(wi, wo) for reflection; with the radiance scale of transmission,
/// f(wo, wi) / η_o² = f(wi, wo) / η_i² (η of each direction's side).
#[test]
fn eval_is_reciprocal() {
    let mut rng = Rng::new(11, 5);
    for (name, bsdf, wo) in cases() {
        let Bsdf::Dielectric(d) = bsdf.bsdf else {
            for _ in 0..200 {
                let wi = crate::sampling::uniform_sphere(rng.uniform(), rng.uniform());
                let (a, b) = (bsdf.eval(wo, wi), bsdf.eval(wi, wo));
                let tol = 1e-3 * a.max_element().max(b.max_element()) + 1e-6;
                assert!(
                    (a - b).abs().max_element() <= tol,
                    "{name}: {a} != {b} at {wi:?}"
                );
            }
            continue;
        };
        let index = |w: Vec3| if w.z > 0.0 { 1.0 } else { d.eta.x };
        for _ in 0..200 {
            let wi = crate::sampling::uniform_sphere(rng.uniform(), rng.uniform());
            // Facets met at grazing angles are left out: there 1 − cos²θ cancels in f32 and
            // the transmittance, ∝ cos θ_t, loses its digits in one direction only.
            let eta = if wo.z * wi.z > 0.0 {
                1.0
            } else if wo.z > 0.0 {
                d.eta.x
            } else {
                1.0 / d.eta.x
            };
            let m = (wi * eta + wo).normalize();
            if wo.dot(m).abs() < 0.02 || wi.dot(m).abs() < 0.02 {
                continue;
            }
            let a = bsdf.eval(wo, wi) / (index(wo) * index(wo));
            let b = bsdf.eval(wi, wo) / (index(wi) * index(wi));
            let tol = 2e-3 * a.max_element().max(b.max_element()) + 1e-6;
            assert!(
                (a - b).abs().max_element() <= tol,
                "{name}: {a} != {b} at {wi:?}"
            );
        }
    }
}

/// The Monte Carlo albedo — the mean sample weight, transmission counted without its
/// radiance scale — stays ≤ 1 (+1 % for the noise) for every type at α = 0.1, 0.5 and 1, and
/// smooth surfaces.
#[test]
fn albedo_is_at_most_one() {
    let mut configs: Vec<(String, SurfaceBsdf)> = Vec::new();
    let (eta, kappa) = gold();
    for alpha in [None, Some(0.1), Some(0.5), Some(1.0)] {
        for distribution in [Distribution::Ggx, Distribution::Beckmann] {
            let mf = alpha.map(|a| Microfacet::new(distribution, a, a));
            configs.push((
                format!("gold {alpha:?} {distribution:?}"),
                SurfaceBsdf::plain(Bsdf::Conductor(Conductor::new(eta, kappa, Vec4::ONE, mf))),
            ));
            configs.push((
                format!("plastic {alpha:?} {distribution:?}"),
                SurfaceBsdf::plain(Bsdf::Plastic(Plastic::new(
                    Vec4::ONE,
                    Vec4::ONE,
                    Coating::new(1.5, mf),
                    false,
                ))),
            ));
            for eta in [1.33, 1.5] {
                configs.push((
                    format!("dielectric {eta} {alpha:?} {distribution:?}"),
                    SurfaceBsdf::plain(Bsdf::Dielectric(Dielectric::new(Vec4::splat(eta), mf))),
                ));
            }
        }
    }
    configs.push((
        "diffuse".into(),
        SurfaceBsdf::plain(Bsdf::Diffuse(Diffuse::new(Vec4::ONE))),
    ));
    configs.push((
        "thin dielectric".into(),
        SurfaceBsdf::plain(Bsdf::ThinDielectric(ThinDielectric::new(Vec4::splat(1.5)))),
    ));
    let mut table = vec![
        "| BSDF | θ_o | side | albedo (max over lanes) |".to_string(),
        "|---|---|---|---|".to_string(),
    ];
    for (name, bsdf) in configs {
        for &theta in &THETAS {
            for side in [1.0f32, -1.0] {
                let wo = incident(theta) * side;
                if side < 0.0 && !bsdf.lobes().is_transmission() {
                    continue;
                }
                let mut rng = Rng::new(5, theta as u64);
                let n = 50_000;
                let mut sum = Vec4::ZERO;
                for _ in 0..n {
                    let (ul, u) = (rng.uniform(), Vec2::new(rng.uniform(), rng.uniform()));
                    if let Some(s) = bsdf.sample(wo, ul, u) {
                        let unscaled = if s.lobe.is_transmission() {
                            s.eta * s.eta
                        } else {
                            1.0
                        };
                        sum += s.weight * unscaled;
                    }
                }
                let albedo = sum / n as f32;
                table.push(format!(
                    "| {name} | {theta}° | {side} | {:.4} |",
                    albedo.max_element()
                ));
                assert!(
                    albedo.max_element() <= 1.01,
                    "{name} θ={theta} side {side}: albedo {albedo}"
                );
                if bsdf.lobes().is_transmission() && bsdf.lobes().is_specular() {
                    // A lossless smooth interface conserves energy exactly.
                    assert!((albedo.x - 1.0).abs() < 0.01, "{name} θ={theta}: {albedo}");
                }
            }
        }
    }
    write_table("albedo", &table.join("\n"));
}

/// Heitz's weak white furnace: the density of visible normals integrates to 1 over the
/// hemisphere of normals for every direction, ∫ G₁(wo) max(0, wo·m) D(m) / cos θ_o dω_m = 1.
#[test]
fn visible_normals_integrate_to_one() {
    for distribution in [Distribution::Ggx, Distribution::Beckmann] {
        for &(au, av) in &ALPHAS {
            let mf = Microfacet::new(distribution, au, av);
            for theta in [0.0f32, 30.0, 60.0, 80.0] {
                let wo = incident(theta);
                // Midpoint rule in (cos θ_m, φ_m) over the upper hemisphere, fine near the pole
                // where a small α concentrates D.
                let (nc, np) = (4000, 256);
                let mut sum = 0.0f64;
                for i in 0..nc {
                    // cos θ_m = 1 − t², t uniform: dense near cos = 1.
                    let t = (i as f64 + 0.5) / nc as f64;
                    let cos = 1.0 - t * t;
                    let dcos = 2.0 * t / nc as f64;
                    for j in 0..np {
                        let phi = std::f64::consts::TAU * (j as f64 + 0.5) / np as f64;
                        let sin = (1.0 - cos * cos).max(0.0).sqrt();
                        let m = Vec3::new(
                            (sin * phi.cos()) as f32,
                            (sin * phi.sin()) as f32,
                            cos as f32,
                        );
                        sum +=
                            mf.visible_d(wo, m) as f64 * dcos * std::f64::consts::TAU / np as f64;
                    }
                }
                assert!(
                    (sum - 1.0).abs() < 5e-3,
                    "{distribution:?} α=({au}, {av}) θ={theta}: ∫ D_wo = {sum}"
                );
            }
        }
    }
}

/// The smooth lobes as the course's estimators: a mirror-smooth metal reflects with weight
/// F, a smooth dielectric reflects with probability R and refracts with weight
/// (1 − R)/(η² (1 − R)) = 1/η², and total internal reflection always reflects.
#[test]
fn smooth_lobes_are_the_course_estimators() {
    let (eta, kappa) = gold();
    let metal = Conductor::new(eta, kappa, Vec4::ONE, None);
    let wo = incident(30.0);
    let s = metal.sample(wo, Vec2::ZERO).unwrap();
    assert_eq!(s.weight, crate::optics::fresnel_conductor(wo.z, eta, kappa));
    assert_eq!(s.wi, Vec3::new(-wo.x, -wo.y, wo.z));
    assert!(s.lobe.is_specular());

    let glass = Dielectric::new(Vec4::splat(1.5), None);
    let r = crate::optics::fresnel_dielectric(wo.z as f64, 1.0, 1.5).r as f32;
    let refl = glass.sample(wo, r * 0.5, Vec2::ZERO).unwrap();
    assert!((refl.pdf - r).abs() < 1e-6 && (refl.weight.x - 1.0).abs() < 1e-5);
    let refr = glass.sample(wo, (1.0 + r) * 0.5, Vec2::ZERO).unwrap();
    assert!((refr.weight.x - 1.0 / 2.25).abs() < 1e-5, "{}", refr.weight);
    assert!((refr.eta - 1.5).abs() < 1e-6);
    // Snell: sin θ_t = sin θ_i / 1.5.
    let sin_t = (1.0 - refr.wi.z * refr.wi.z).sqrt();
    assert!((sin_t - 0.5 / 1.5).abs() < 1e-5);
    // From inside beyond the critical angle (41.8°): always reflected.
    let inside = -incident(60.0);
    for u in [0.0, 0.5, 0.999] {
        let s = glass.sample(inside, u, Vec2::ZERO).unwrap();
        assert!(s.lobe.contains(Lobe::REFLECTION) && s.wi.z < 0.0);
    }
}

/// Writes a Markdown table of a test's figures to `$SPECULA_BSDF_TABLES/<name>.md` when that
/// variable names a folder (for the validation figures in the docs); nothing otherwise.
fn write_table(name: &str, table: &str) {
    if let Some(dir) = std::env::var_os("SPECULA_BSDF_TABLES") {
        let path = std::path::Path::new(&dir).join(format!("{name}.md"));
        std::fs::write(&path, format!("{table}\n")).unwrap();
    }
}
