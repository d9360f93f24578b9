//! Whole renders that check the optics: white furnaces, the gold sphere, an absorbing slab,
//! roulette against splitting. Each runs on every backend through one macro.

mod common;

use common::SceneHead;
use specula::accel::Backend;

/// A lossless glass sphere (n = 1.5) filling the view, under a constant environment of 1.
fn furnace_sphere(mode: &str, split: u32, roulette: bool) -> String {
    SceneHead {
        camera: Some(([0.0, 0.0, 4.0], [0.0; 3], 30.0)),
        width: 48,
        height: 48,
        max_depth: Some(200),
        split: Some(split),
        roulette: Some(roulette),
        mode: Some(mode),
        ..SceneHead::DEFAULT
    }
    .scene(
        r#"
[[material]]
name = "clear"
illum = 4
ni = 1.5
[[sphere]]
center = [0, 0, 0]
radius = 1
material = "clear"
"#,
    )
}

/// Asserts an image of a white furnace: the mean within 0.5 % of 1 and every pixel within its
/// own noise (6 standard errors, plus 0.5 % for pixels without variance).
fn assert_furnace(out: &specula::integrator::RenderOutput, what: &str) {
    let mean = out.film.mean();
    for c in mean.to_array() {
        assert!((c - 1.0).abs() < 0.005, "{what}: image mean {mean}");
    }
    let px = out.film.pixels();
    for (i, (p, w)) in px.iter().zip(&out.film.luminance).enumerate() {
        let tol = 6.0 * w.variance_of_mean().sqrt() as f32 + 0.005;
        let lum = 0.2126 * p.x + 0.7152 * p.y + 0.0722 * p.z;
        assert!(
            (lum - 1.0).abs() <= tol,
            "{what}: pixel {i} = {p} (tolerance {tol})"
        );
    }
    assert_eq!(out.rays.non_finite, 0);
}

fn furnace_glass_sphere_rgb(backend: Backend) {
    let dir = common::temp_dir(&format!("furnace-rgb-{}", backend.name()));
    for (split, roulette) in [(0, true), (2, true), (6, false)] {
        let (out, _) = common::render_toml(&furnace_sphere("rgb", split, roulette), &dir, backend);
        assert_furnace(&out, &format!("rgb split {split} roulette {roulette}"));
    }
}

fn furnace_glass_sphere_spectral(backend: Backend) {
    let dir = common::temp_dir(&format!("furnace-spectral-{}", backend.name()));
    for (split, roulette) in [(0, true), (2, true)] {
        let (out, _) =
            common::render_toml(&furnace_sphere("spectral", split, roulette), &dir, backend);
        assert_furnace(&out, &format!("spectral split {split} roulette {roulette}"));
    }
}

/// The glass elephant (smooth shading normals on a faceted mesh) in a white furnace, with
/// roulette only and with splitting on the first bounces.
fn furnace_glass_elephant(backend: Backend) {
    let dir = common::temp_dir(&format!("furnace-elephant-{}", backend.name()));
    let mesh = common::asset("elephant.off");
    for (mode, split, roulette) in [("rgb", 0, true), ("rgb", 6, true), ("spectral", 2, true)] {
        let head = SceneHead {
            width: 48,
            height: 48,
            split: Some(split),
            roulette: Some(roulette),
            mode: Some(mode),
            ..SceneHead::DEFAULT
        };
        let text = head.scene(&format!(
            r#"
[[material]]
name = "clear"
illum = 4
ni = 1.5
[[mesh]]
path = "{}"
material = "clear"
"#,
            mesh.display()
        ));
        let (out, _) = common::render_toml(&text, &dir, backend);
        assert_furnace(&out, &format!("elephant {mode} split {split}"));
    }
}

/// A unit gold sphere seen from 100 units away through a 0.2° field of view (the view rays are
/// within 0.1° of parallel), under `head`'s film, settings and white background.
fn gold_sphere_far_away(head: SceneHead<'_>) -> String {
    SceneHead {
        camera: Some(([0.0, 0.0, 100.0], [0.0; 3], 0.2)),
        ..head
    }
    .scene(
        r#"
[[sphere]]
center = [0, 0, 0]
radius = 1
material = "gold"
"#,
    )
}

/// Gold under a constant white environment: at the centre of the sphere the view is normal
/// incidence, so the pixel equals R(0) = ((n−1)² + k²)/((n+1)² + k²) of the index specula
/// uses for each channel (RGB mode: 700, 550, 425 nm).
fn gold_sphere_centre_is_normal_incidence_reflectance(backend: Backend) {
    let dir = common::temp_dir(&format!("gold-{}", backend.name()));
    let text = gold_sphere_far_away(SceneHead {
        width: 3,
        height: 3,
        spp: 4,
        mode: Some("rgb"),
        ..SceneHead::DEFAULT
    });
    let (out, scene) = common::render_toml(&text, &dir, backend);
    let gold = scene
        .media
        .iter()
        .find(|m| m.name == "gold")
        .expect("gold medium");
    let centre = out.film.pixels()[4];
    for (c, lambda) in [700.0, 550.0, 425.0].iter().enumerate() {
        let eta = gold.ior(*lambda);
        let expect = specula::optics::normal_incidence_reflectance(eta.re, eta.im) as f32;
        let got = centre[c];
        assert!(
            (got / expect - 1.0).abs() < 0.005,
            "channel {c}: {got} vs R(0) = {expect}"
        );
    }
}

/// Gold in spectral mode: the centre pixel is the CIE-integrated normal-incidence reflectance
/// of the gold spectrum under the D65 illuminant that RGB (1, 1, 1) upsamples to.
fn gold_sphere_centre_spectral(backend: Backend) {
    let dir = common::temp_dir(&format!("gold-spectral-{}", backend.name()));
    let text = gold_sphere_far_away(SceneHead {
        width: 1,
        height: 1,
        spp: 4096,
        mode: Some("spectral"),
        ..SceneHead::DEFAULT
    });
    let (out, scene) = common::render_toml(&text, &dir, backend);
    let gold = scene.media.iter().find(|m| m.name == "gold").unwrap();
    let xyz = specula::spectrum::spectrum_to_xyz(|l| {
        let eta = gold.ior(l as f64);
        specula::optics::normal_incidence_reflectance(eta.re, eta.im) as f32
            * specula::spectrum::d65_normalised(l)
    });
    let expect = specula::spectrum::xyz_to_linear_srgb(xyz);
    let got = out.film.pixels()[0];
    for c in 0..3 {
        assert!(
            (got[c] / expect[c] - 1.0).abs() < 0.01,
            "channel {c}: {got} vs {expect}"
        );
    }
}

/// A slab of absorbing glass (n = 1.5, σa d = 1) at normal incidence in front of an emitter of
/// radiance 1, black elsewhere: it transmits T = (1 − R)² e^(−σa d) / (1 − R² e^(−2σa d)),
/// R = ((n − 1)/(n + 1))² (Fresnel at both faces, internal reflections summed).
fn absorbing_slab_transmits_the_analytic_amount(backend: Backend) {
    let dir = common::temp_dir(&format!("slab-{}", backend.name()));
    // σa = 4πk/λ with the mono wavelength 575 nm; 1 unit = 1 cm, d = 1 unit: σa d = 1 needs
    // σa = 100 /m, k = 100 · 575e-9 / (4π).
    let k = 100.0 * 575e-9 / (4.0 * std::f64::consts::PI);
    std::fs::write(
        dir.join("slab.mpml"),
        format!(
            "<MPML><Material name=\"tinted\"><RefractiveIndex color=\"mono\">1.5 {k:e}</RefractiveIndex></Material></MPML>"
        ),
    )
    .unwrap();
    for (mode, split, roulette, spp) in [
        ("rgb", 8, false, 16),
        ("rgb", 0, true, 2048),
        ("spectral", 2, true, 2048),
    ] {
        let head = SceneHead {
            camera: Some(([0.0, 0.0, 10.0], [0.0; 3], 1.0)),
            width: 4,
            height: 4,
            spp,
            split: Some(split),
            roulette: Some(roulette),
            mode: Some(mode),
            background: "color = [0, 0, 0]",
            ..SceneHead::DEFAULT
        };
        let text = head.scene(
            r#"
[media]
file = "slab.mpml"
[[material]]
name = "tinted"
illum = 12
[[material]]
name = "emitter"
illum = 0
kd = [0, 0, 0]
ke = [1, 1, 1]
[[quad]]   # front face, normal +z (towards the camera)
corner = [-50, -50, 0]
edge1 = [100, 0, 0]
edge2 = [0, 100, 0]
material = "tinted"
[[quad]]   # back face at z = -1, normal -z
corner = [-50, -50, -1]
edge1 = [0, 100, 0]
edge2 = [100, 0, 0]
material = "tinted"
[[quad]]   # the emitter behind, facing the slab
corner = [-50, -50, -5]
edge1 = [100, 0, 0]
edge2 = [0, 100, 0]
material = "emitter"
"#,
        );
        let (out, _) = common::render_toml(&text, &dir, backend);
        let r: f64 = 0.04;
        let a = (-1.0f64).exp();
        let expect = ((1.0 - r).powi(2) * a / (1.0 - r * r * a * a)) as f32;
        let (mean, se) = common::mean_and_se(&out.film);
        for c in mean.to_array() {
            assert!(
                (c / expect - 1.0).abs() < 0.01,
                "{mode} split {split}: {c} vs {expect} (se {se})"
            );
        }
    }
}

/// Roulette and splitting are unbiased: on the golden bunny and the glass elephant (small
/// renders) their image means agree within 3 standard errors.
fn roulette_and_splitting_agree(backend: Backend) {
    let dir = common::root().join("models");
    common::asset("bunny00.off");
    common::asset("elephant.off");
    common::asset("env/city.exr");
    for (scene, spp) in [("bunny-gold.toml", 8), ("elephant-glass-city.toml", 8)] {
        let mut means = Vec::new();
        // Roulette only, and splitting on the first 2 and 6 bounces followed by roulette (all
        // unbiased; splitting with roulette off ends paths at the split depth, which loses the
        // light of longer paths, so it is not compared here).
        for (split, roulette) in [(0, true), (6, true), (2, true)] {
            let mut s = specula::scene::Scene::load(&dir.join(scene)).unwrap();
            s.settings.width = 48;
            s.settings.height = 48;
            s.settings.spp = spp;
            s.settings.split = split;
            s.settings.roulette = roulette;
            s.settings.max_depth = 64;
            s.settings.mode = specula::scene::Mode::Rgb;
            let out = common::render_scene(&s, backend);
            let (m, se) = common::mean_and_se(&out.film);
            means.push((
                split,
                roulette,
                0.2126 * m.x + 0.7152 * m.y + 0.0722 * m.z,
                se,
            ));
        }
        let (_, _, m0, se0) = means[0];
        for &(split, roulette, m, se) in &means[1..] {
            let tol = 3.0 * (se0 * se0 + se * se).sqrt();
            assert!(
                ((m - m0) as f64).abs() <= tol.max(1e-4),
                "{scene}: split {split} roulette {roulette}: mean {m} vs roulette-only {m0} (3σ = {tol})"
            );
        }
    }
}

on_each_backend!(
    furnace_glass_sphere_rgb,
    furnace_glass_sphere_spectral,
    furnace_glass_elephant,
    gold_sphere_centre_is_normal_incidence_reflectance,
    gold_sphere_centre_spectral,
    absorbing_slab_transmits_the_analytic_amount,
    roulette_and_splitting_agree,
);
