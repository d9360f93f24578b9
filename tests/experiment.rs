//! The roulette-vs-splitting experiment: its variance measures on synthetic estimators with
//! known variance, unbiasedness and 1/spp convergence of its strategies on small scenes, and
//! `specula experiment roulette --quick` end to end.

mod common;

// The experiment is part of the `specula` program, not of the library: compile its source here.
#[allow(dead_code)]
#[path = "../src/cli/chart.rs"]
mod chart;
#[allow(dead_code)]
#[path = "../src/cli/experiment.rs"]
mod experiment;

use crate::experiment::{AcrossRenders, Prepared, Reference, ReferenceInfo, Strategy};
use glam::Vec3;
use specula::accel::Backend;
use specula::rng::Rng;
use specula::stats::efficiency;

/// A reference with exactly known pixels and the given own variance.
fn exact_reference(pixels: Vec<Vec3>, mean_variance: f64) -> Reference {
    Reference {
        width: pixels.len() as u32,
        height: 1,
        pixels,
        info: ReferenceInfo {
            key: String::new(),
            spp: 0,
            settings: String::new(),
            mean_variance,
            mean_luminance: 0.0,
            render_seconds: 0.0,
        },
        path: None,
        cached: false,
    }
}

/// Pixel p's true value (any image: the MSE does not depend on it).
fn truth(p: u64) -> f64 {
    0.25 + 0.5 * ((p % 7) as f64 / 7.0)
}

/// The mean of `n` samples truth(p) + (U − ½), U uniform on [0, 1): variance 1/(12 n).
fn noisy_pixel(seed: u64, p: u64, n: u32) -> f64 {
    let s: f64 = (0..n)
        .map(|s| Rng::for_sample(seed, p, s as u64).uniform_f64() - 0.5)
        .sum();
    truth(p) + s / n as f64
}

/// Grey pixels have luminance equal to their value (the weights sum to 1).
fn grey(v: f64) -> Vec3 {
    Vec3::splat(v as f32)
}

/// The MSE against a known reference of an estimator with known variance matches it within
/// its standard error; so does the MSE against a noisy reference once the reference's own
/// variance is subtracted, the across-renders variance, and the efficiency from them.
#[test]
fn reference_mse_matches_the_analytic_variance_of_a_uniform_estimator() {
    let (pixels, n) = (20_000u64, 8u32);
    let sigma2 = 1.0 / (12.0 * n as f64);
    // Var(e²) for e the mean of n centred uniforms: E e⁴ − σ⁴ = 2σ⁴ + κ₄/n³ with the
    // uniform's fourth cumulant κ₄ = −1/120.
    let var_e2 = 2.0 * sigma2 * sigma2 - 1.0 / 120.0 / (n as f64).powi(3);
    let se = (var_e2 / pixels as f64).sqrt();

    let exact: Vec<Vec3> = (0..pixels).map(|p| grey(truth(p))).collect();
    let image: Vec<Vec3> = (0..pixels).map(|p| grey(noisy_pixel(7, p, n))).collect();
    let mse = experiment::luminance_mse(&image, &exact);
    // f32 pixels: rounding adds ~1e-15, far below the standard error.
    assert!(
        (mse - sigma2).abs() < 3.0 * se,
        "MSE {mse} vs {sigma2} ± {se}"
    );
    let r = exact_reference(exact, 0.0);
    assert_eq!(r.mse(&image), mse);

    // A noisy reference of m samples per pixel (variance 1/(12 m), known): its variance is
    // subtracted; the difference of two independent errors has variance σ² + σ²_ref.
    let m = 64u32;
    let ref_var = 1.0 / (12.0 * m as f64);
    let noisy_ref: Vec<Vec3> = (0..pixels).map(|p| grey(noisy_pixel(99, p, m))).collect();
    let r = exact_reference(noisy_ref, ref_var);
    let total = sigma2 + ref_var;
    let se_noisy = (2.0 * total * total / pixels as f64).sqrt();
    let est = r.mse(&image);
    assert!(
        (est - sigma2).abs() < 3.0 * se_noisy,
        "MSE − σ²_ref {est} vs {sigma2} ± {se_noisy}"
    );

    // Across renders: K renders of one sample each, s² per pixel → 1/12.
    let k = 6u64;
    let mut across = AcrossRenders::new(pixels as usize);
    for seed in 0..k {
        let px: Vec<Vec3> = (0..pixels)
            .map(|p| grey(noisy_pixel(1000 + seed, p, 1)))
            .collect();
        across.add(&px);
    }
    // s² of K uniforms: Var(s²) = (μ₄ − σ⁴ (K−3)/(K−1)) / K with μ₄ = 1/80.
    let s4 = 1.0f64 / 144.0;
    let var_s2 = (1.0 / 80.0 - s4 * (k as f64 - 3.0) / (k as f64 - 1.0)) / k as f64;
    let se_a = (var_s2 / pixels as f64).sqrt();
    let v = across.mean_variance();
    assert!(
        (v - 1.0 / 12.0).abs() < 3.0 * se_a,
        "across {v} vs 1/12 ± {se_a}"
    );

    // Efficiency from the MSE: 1/(σ² t), here within the MSE's relative error.
    let t = 2.5;
    let eps = efficiency(mse, t);
    let expect = 1.0 / (sigma2 * t);
    assert!((eps / expect - 1.0).abs() < 3.0 * se / sigma2);
    assert_eq!(experiment::median(&[3.0, 1.0, 2.0]), 2.0);
    assert_eq!(experiment::median(&[4.0, 1.0, 2.0, 3.0]), 2.5);
    let (mean, se_m) = experiment::mean_se(&[1.0, 2.0, 3.0]);
    assert_eq!(mean, 2.0);
    assert!((se_m - (1.0f64 / 3.0).sqrt()).abs() < 1e-12);
}

fn load(name: &str, env: Option<&str>, backend: Backend) -> Prepared {
    common::asset("bunny00.off");
    common::asset("elephant.off");
    common::asset("env/courtyard.exr");
    Prepared::load_with(&common::root().join("models").join(name), env, backend).unwrap()
}

/// Whether two row means agree within 3 combined standard errors.
fn agree(a: &experiment::Row, b: &experiment::Row) -> bool {
    let tol = 3.0 * (a.bias_se.powi(2) + b.bias_se.powi(2)).sqrt();
    // (1e-5: f32 rounding of a zero-variance image.)
    (a.mean_luminance - b.mean_luminance).abs() <= tol.max(1e-5)
}

/// On small scenes the unbiased strategies of the experiment have equal image means within 3
/// standard errors, and their variance shrinks as 1/spp; the truncated ones ("no roulette,
/// split on N", which end paths at N bounces) lose the light of longer paths.
fn strategies_are_unbiased_and_converge_as_one_over_spp(backend: Backend) {
    let reps = 3;
    // The golden bunny in a constant white environment (the city map's sun makes the variance
    // estimates heavy-tailed; the strategies are the experiment's: roulette, split 1, split 2).
    let mut bunny = load("bunny-gold.toml", None, backend);
    bunny.scene.environment = specula::environment::Environment::constant(Vec3::ONE);
    let base = bunny.base_settings(32, 32, 10);
    let rows: Vec<_> = experiment::Demo::golden_bunny(std::path::Path::new("models"))
        .strategies
        .iter()
        .map(|s| experiment::measure(&bunny, &base, s, reps, None))
        .collect();
    for r in &rows[1..] {
        assert!(
            agree(&rows[0], r),
            "bunny: {} mean {} ± {} vs roulette {} ± {}",
            r.strategy.label,
            r.mean_luminance,
            r.bias_se,
            rows[0].mean_luminance,
            rows[0].bias_se
        );
    }
    // Splitting the first reflection (weight R instead of roulette with p = mean R) cannot
    // raise the variance at this spp.
    assert!(rows[1].variance <= rows[0].variance * 1.05);

    // On the flat background roulette (p = R) is a zero-variance estimator for the lossless
    // glass elephant: every path returns the background.
    let flat = load("elephant-glass.toml", None, backend);
    let rr = experiment::measure(
        &flat,
        &flat.base_settings(32, 32, 4),
        &Strategy::new("RR", 0, true),
        2,
        None,
    );
    assert!(
        rr.variance < 1e-10,
        "flat background: variance {}",
        rr.variance
    );
    assert!((rr.mean_luminance - 0.2126 * 0.8 - 0.7152 * 0.9 - 0.0722).abs() < 1e-5);

    // The glass elephant in the experiment's environment map: roulette without splitting, and
    // roulette after splitting on 2 and on 5 bounces, agree; no roulette ends paths at the
    // split depth.
    let elephant = load(
        "elephant-glass.toml",
        Some(experiment::COURSE_ENVIRONMENT),
        backend,
    );
    let base = elephant.base_settings(32, 32, 4);
    let measure = |s: &Strategy, spp: u32| {
        let b = specula::scene::RenderSettings {
            spp,
            ..base.clone()
        };
        experiment::measure(&elephant, &b, s, reps, None)
    };
    let rr = measure(&Strategy::new("RR", 0, true), 4);
    for split in [2, 5] {
        let r = measure(&Strategy::new("split + RR", split, true), 4);
        assert!(
            agree(&rr, &r),
            "elephant: split {split} + RR mean {} ± {} vs RR {} ± {}",
            r.mean_luminance,
            r.bias_se,
            rr.mean_luminance,
            rr.bias_se
        );
    }
    // Truncation at 16 spp against roulette at 16 spp: the loss (a few per cent) stands well
    // clear of the roulette image's standard error there, whatever the samples drawn.
    let rr16 = measure(&Strategy::new("RR", 0, true), 16);
    let t5 = measure(&Strategy::new("no RR, split 5", 5, false), 16);
    let t10 = measure(&Strategy::new("no RR, split 10", 10, false), 16);
    let loss = |t: &experiment::Row| 1.0 - t.mean_luminance / rr16.mean_luminance;
    eprintln!(
        "elephant 32x32: truncation at 5 bounces loses {:.3} % of the image mean, at 10 bounces {:.3} %",
        100.0 * loss(&t5),
        100.0 * loss(&t10)
    );
    // Truncation only removes light: both are below roulette, 5 bounces more than 10.
    assert!(
        rr16.mean_luminance - t5.mean_luminance > 3.0 * rr16.bias_se,
        "truncation at 5 bounces should lose light: {} vs {} ± {}",
        t5.mean_luminance,
        rr16.mean_luminance,
        rr16.bias_se
    );
    assert!(t10.mean_luminance >= t5.mean_luminance);
    assert!(t10.mean_luminance <= rr16.mean_luminance + 3.0 * rr16.bias_se);

    // 1/spp: 4× the samples, a quarter of the variance (the per-pixel estimate; ±20 %, several
    // times its sampling error here).
    let ratio = rr.variance / rr16.variance;
    assert!(
        (ratio / 4.0 - 1.0).abs() < 0.2,
        "variance ratio 4 spp / 16 spp = {ratio} (expected 4)"
    );
    // The same with the MSE against a reference of 512 spp (its own variance subtracted).
    let ref_settings = specula::scene::RenderSettings {
        spp: 512,
        seed: experiment::REFERENCE_SEED,
        ..base.clone()
    };
    let out = elephant.render(&ref_settings);
    let reference = Reference::from_render(&out, String::new(), &ref_settings);
    let s = Strategy::new("RR", 0, true);
    let a = experiment::measure(&elephant, &base, &s, reps, Some(&reference));
    let b = experiment::measure(
        &elephant,
        &specula::scene::RenderSettings {
            spp: 16,
            ..base.clone()
        },
        &s,
        reps,
        Some(&reference),
    );
    let ratio = a.mse / b.mse;
    // Stratified film positions make the MSE shrink slightly faster than 1/spp at edges.
    assert!(
        (3.2..5.5).contains(&ratio),
        "MSE ratio 4 spp / 16 spp = {ratio} (expected about 4)"
    );
    assert!(
        a.bias.abs() <= 3.0 * a.bias_se,
        "bias {} ± {}",
        a.bias,
        a.bias_se
    );
}

on_each_backend!(strategies_are_unbiased_and_converge_as_one_over_spp);

/// `specula experiment roulette --quick` writes a table with six strategy rows, the roulette
/// check and a PNG chart.
#[test]
fn experiment_roulette_quick_end_to_end() {
    common::asset("bunny00.off");
    common::asset("elephant.off");
    common::asset("env/city.exr");
    let dir = common::temp_dir("experiment-roulette");
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_specula"))
        .current_dir(common::root())
        .args(["experiment", "roulette", "--quick", "-o"])
        .arg(&dir)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let md = std::fs::read_to_string(dir.join("roulette.md")).unwrap();
    // The course's two tables come first; the flat-background table follows.
    let (course, rest) = md
        .split_once("## Glass elephant (flat background)")
        .expect("the flat-background table");
    let labels = [
        "| RR, no splitting |",
        "| split 1 reflection + RR |",
        "| split 2 reflections + RR |",
        "| no RR, split 5 bounces |",
        "| no RR, split 10 bounces |",
    ];
    let rows: Vec<&str> = course
        .lines()
        .filter(|l| labels.iter().any(|s| l.starts_with(s)))
        .collect();
    assert_eq!(rows.len(), 6, "{md}");
    assert!(rest.contains("disappears"));
    let img = image::open(dir.join("roulette.png")).unwrap();
    assert_eq!((img.width(), img.height()), (1500, 520));
    // The JSON: the references are cached, every row has finite numbers, the elephant
    // converges to the background.
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("roulette.json")).unwrap()).unwrap();
    for d in json["demos"].as_array().unwrap() {
        assert!(std::path::Path::new(d["reference_file"].as_str().unwrap()).exists());
        for r in d["rows"].as_array().unwrap() {
            for k in ["seconds", "mse", "variance", "efficiency_mse"] {
                assert!(r[k].as_f64().is_some_and(f64::is_finite), "{k}: {r}");
            }
        }
    }
    let g = json["disappearance"]["rows"].as_array().unwrap();
    let first = g[0]["mean_abs_diff"].as_f64().unwrap();
    let last = g.last().unwrap();
    assert!(last["mean_abs_diff"].as_f64().unwrap() < first / 3.0);
    // A second run reads the references from the cache.
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_specula"))
        .current_dir(common::root())
        .args(["experiment", "roulette", "--quick", "-o"])
        .arg(&dir)
        .output()
        .unwrap();
    assert!(out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("read from the cache"));
    std::fs::remove_dir_all(&dir).unwrap();
}
