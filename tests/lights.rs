//! Lights through whole renders: direct lighting against closed forms (a rectangle and a sphere
//! over a diffuse plane, a point light, a spot's falloff), an emitting enclosure's furnace, the
//! three light strategies (`mis`, `nee`, `bsdf`) agreeing within noise, the side an emitting
//! mesh emits on, blackbody colours, and determinism across thread counts. Each runs on every
//! backend through one macro.

mod common;

use common::SceneHead;
use glam::Vec3;
use specula::accel::Backend;
use specula::scene::{LightSampling, Scene};
use std::f64::consts::PI;

fn lum(v: Vec3) -> f64 {
    (0.2126 * v.x + 0.7152 * v.y + 0.0722 * v.z) as f64
}

/// A render's pixels and, per pixel, the variance of its luminance's mean (s²/n).
struct Image {
    width: usize,
    height: usize,
    pixels: Vec<Vec3>,
    variance: Vec<f64>,
}

impl Image {
    fn of(out: &specula::integrator::RenderOutput) -> Image {
        assert_eq!(out.rays.non_finite, 0, "non-finite samples");
        Image {
            width: out.film.width as usize,
            height: out.film.height as usize,
            pixels: out.film.pixels(),
            variance: out
                .film
                .luminance
                .iter()
                .map(|w| w.variance_of_mean())
                .collect(),
        }
    }

    /// The mean luminance over the pixels `x0..x1 × y0..y1` and its standard error.
    fn region(&self, x0: usize, x1: usize, y0: usize, y1: usize) -> (f64, f64) {
        let (mut sum, mut var, mut n) = (0.0, 0.0, 0.0);
        for y in y0..y1 {
            for x in x0..x1 {
                let i = y * self.width + x;
                sum += lum(self.pixels[i]);
                var += self.variance[i];
                n += 1.0;
            }
        }
        (sum / n, var.sqrt() / n)
    }

    fn mean(&self) -> (f64, f64) {
        self.region(0, self.width, 0, self.height)
    }

    /// The mean colour of the image.
    fn mean_rgb(&self) -> Vec3 {
        self.pixels.iter().copied().sum::<Vec3>() / self.pixels.len() as f32
    }
}

/// Builds the scene of `text` (in `dir`), lets `tweak` change its settings, renders it on
/// `backend`.
fn render_with(
    text: &str,
    dir: &std::path::Path,
    backend: Backend,
    tweak: impl FnOnce(&mut Scene),
) -> (Image, Scene) {
    let mut scene = common::build_toml(text, dir);
    tweak(&mut scene);
    let out = common::render_scene(&scene, backend);
    (Image::of(&out), scene)
}

/// The mean over pixel (x, y)'s footprint on the plane y = 0 of `f` (the radiance a point of
/// the plane sends to the eye), by a `sub × sub` grid of film positions in the pixel (the
/// film's box filter).
fn footprint_mean(
    scene: &Scene,
    w: u32,
    h: u32,
    x: usize,
    y: usize,
    f: &dyn Fn(Vec3) -> f64,
) -> f64 {
    let rays = scene.camera.rays(w, h);
    let sub = 6;
    let mut sum = 0.0;
    for j in 0..sub {
        for i in 0..sub {
            let fx = x as f32 + (i as f32 + 0.5) / sub as f32;
            let fy = y as f32 + (j as f32 + 0.5) / sub as f32;
            let d = rays.direction(fx, fy).as_dvec3();
            let o = rays.origin().as_dvec3();
            assert!(d.y < 0.0, "pixel ({x}, {y}) does not look at the floor");
            let p = o + d * (-o.y / d.y);
            sum += f(p.as_vec3());
        }
    }
    sum / (sub * sub) as f64
}

/// The closed-form image of a diffuse plane: per pixel, the footprint mean of `f`.
fn expected_image(scene: &Scene, w: u32, h: u32, f: &dyn Fn(Vec3) -> f64) -> Vec<f64> {
    (0..h as usize)
        .flat_map(|y| (0..w as usize).map(move |x| (x, y)))
        .map(|(x, y)| footprint_mean(scene, w, h, x, y, f))
        .collect()
}

/// The floor: a diffuse quad of reflectance `rho` in y = 0, normal +y, 40 units wide.
fn floor(rho: f32) -> String {
    format!(
        r#"
[[material]]
name = "floor"
type = "diffuse"
kd = [{rho}, {rho}, {rho}]
[[quad]]
corner = [-20, 0, 20]
edge1 = [40, 0, 0]
edge2 = [0, 0, -40]
material = "floor"
"#
    )
}

/// The view factor from a differential element to a parallel rectangle of sides a × b at
/// distance c, the element on the normal through one of its corners (the catalogue's
/// closed form): F = 1/2π [A/√(1+A²) atan(B/√(1+A²)) + B/√(1+B²) atan(A/√(1+B²))], A = a/c,
/// B = b/c. It is odd in a and in b, so that rectangles not over the element sum with signs.
fn corner_view_factor(a: f64, b: f64, c: f64) -> f64 {
    let (x, y) = (a / c, b / c);
    let (sx, sy) = ((1.0 + x * x).sqrt(), (1.0 + y * y).sqrt());
    (x / sx * (y / sx).atan() + y / sy * (x / sy).atan()) / (2.0 * PI)
}

/// The view factor from the element at (px, pz) of the plane y = 0 (facing +y) to the
/// rectangle [x0, x1] × [z0, z1] at height c.
fn rectangle_view_factor(px: f64, pz: f64, [x0, x1, z0, z1]: [f64; 4], c: f64) -> f64 {
    let f = |x: f64, z: f64| corner_view_factor(x - px, z - pz, c);
    f(x1, z1) - f(x0, z1) - f(x1, z0) + f(x0, z0)
}

/// The closed form itself, against a numerical integral of F = (1/π) ∫ c² / (x² + z² + c²)² dA.
#[test]
fn rectangle_view_factor_is_the_integral() {
    for (px, pz, rect, c) in [
        (0.0, 0.0, [-0.5, 0.5, -0.75, 0.75], 1.0),
        (0.3, -0.9, [-0.5, 0.7, -0.25, 1.0], 0.6),
    ] {
        let n = 1000;
        let (dx, dz) = (
            (rect[1] - rect[0]) / n as f64,
            (rect[3] - rect[2]) / n as f64,
        );
        let mut sum = 0.0;
        for i in 0..n {
            for j in 0..n {
                let x = rect[0] + (i as f64 + 0.5) * dx - px;
                let z = rect[2] + (j as f64 + 0.5) * dz - pz;
                let s2 = x * x + z * z + c * c;
                sum += c * c / (s2 * s2);
            }
        }
        let numeric = sum * dx * dz / PI;
        let closed = rectangle_view_factor(px, pz, rect, c);
        assert!((closed - numeric).abs() < 1e-5, "{closed} vs {numeric}");
    }
}

/// Asserts that every pixel of `img` is `expected` within `k` standard errors plus `rel` of
/// the largest expected value.
fn assert_pixels(img: &Image, expected: &[f64], k: f64, rel: f64, what: &str) {
    let top = expected.iter().copied().fold(0.0, f64::max);
    for (i, (&e, p)) in expected.iter().zip(&img.pixels).enumerate() {
        let got = lum(*p);
        let tol = k * img.variance[i].sqrt() + rel * top;
        assert!(
            (got - e).abs() <= tol,
            "{what}: pixel ({}, {}) = {got}, closed form {e} (tolerance {tol})",
            i % img.width,
            i / img.width
        );
    }
}

/// Asserts that the image mean is the mean of `expected` within `k` standard errors plus `rel`.
fn assert_mean(img: &Image, expected: &[f64], k: f64, rel: f64, what: &str) -> (f64, f64, f64) {
    let want = expected.iter().sum::<f64>() / expected.len() as f64;
    let (got, se) = img.mean();
    assert!(
        (got - want).abs() <= k * se + rel * want,
        "{what}: image mean {got} ± {se}, closed form {want}"
    );
    (got, se, want)
}

const STRATEGIES: [LightSampling; 3] =
    [LightSampling::Mis, LightSampling::Nee, LightSampling::Bsdf];

/// A diffuse plane (ρ = 0.5) under a one-sided rectangular light (1 × 1.5 at height 1, facing
/// down, L_e = 3): the point below its centre reflects L = ρ L_e F, F the view factor of the
/// rectangle from that point (F = 0.31357: L = 0.47035). The camera sees a small patch about
/// that point through a 1° field of view; the closed form is averaged over each pixel's
/// footprint (0.46924 over the image). Direct light only (max_depth 1), for each light
/// strategy, RGB and spectral.
fn rectangle_light_over_a_plane(backend: Backend) {
    let dir = common::temp_dir(&format!("lights-rect-{}", backend.name()));
    let (rho, le, h) = (0.5, 3.0, 1.0);
    let rect = [-0.5, 0.5, -0.75, 0.75];
    for mode in ["rgb", "spectral"] {
        let head = SceneHead {
            camera: Some(([0.0, 0.9, 3.0], [0.0, 0.0, 0.0], 1.0)),
            width: 8,
            height: 8,
            spp: 256,
            max_depth: Some(1),
            mode: Some(mode),
            background: "color = [0, 0, 0]",
            ..SceneHead::DEFAULT
        };
        let text = head.scene(&format!(
            "{}\n[[light]]\ntype = \"area\"\ncorner = [-0.5, {h}, -0.75]\nedge1 = [1, 0, 0]\nedge2 = [0, 0, 1.5]\nradiance = {le}\n",
            floor(rho)
        ));
        for strategy in STRATEGIES {
            let (img, scene) = render_with(&text, &dir, backend, |s| s.settings.lights = strategy);
            let expected = expected_image(&scene, 8, 8, &|p| {
                rho as f64 * le * rectangle_view_factor(p.x as f64, p.z as f64, rect, h)
            });
            let centre = rho as f64 * le * rectangle_view_factor(0.0, 0.0, rect, h);
            assert!(expected.iter().all(|e| (e / centre - 1.0).abs() < 2e-2));
            let what = format!("rectangle {mode} {strategy:?}");
            // Spectral mode's white is D65 to within its own upsampling's precision.
            let rel = if mode == "rgb" { 2e-3 } else { 6e-3 };
            let (got, se, want) = assert_mean(&img, &expected, 4.0, rel, &what);
            eprintln!("{what}: {got:.5} ± {se:.5}, closed form {want:.5}");
        }
    }
}

/// A diffuse plane (ρ = 0.5) under a sphere light (radius 0.5, centre at height 1.5,
/// L_e = 2): the irradiance of a point of the plane is that of a point source of intensity
/// π r² L_e at the centre, E = π L_e (r/D)² cos β (for the point below, (r/d)² = 1/9:
/// L = ρ L_e / 9 = 0.1111; 0.08482 over the image). Checked per pixel and for the image mean
/// over a 12° view of the plane about that point, for each light strategy. (The shadow rays
/// towards the sphere's silhouette, spawned off the plane, once met the sphere before their
/// end: the image was 0.8 % dark, 0.08413 ± 0.00008.)
fn sphere_light_over_a_plane(backend: Backend) {
    let dir = common::temp_dir(&format!("lights-sphere-{}", backend.name()));
    let (rho, le, r, d) = (0.5f64, 2.0f64, 0.5f64, 1.5f64);
    let head = SceneHead {
        camera: Some(([0.0, 0.9, 3.0], [0.0, 0.0, 0.0], 12.0)),
        width: 8,
        height: 8,
        spp: 256,
        max_depth: Some(1),
        mode: Some("rgb"),
        background: "color = [0, 0, 0]",
        ..SceneHead::DEFAULT
    };
    let text = head.scene(&format!(
        "{}\n[[light]]\ntype = \"area\"\ncenter = [0, {d}, 0]\nradius = {r}\nradiance = {le}\n",
        floor(rho as f32)
    ));
    for strategy in STRATEGIES {
        let (img, scene) = render_with(&text, &dir, backend, |s| s.settings.lights = strategy);
        let expected = expected_image(&scene, 8, 8, &|p| {
            let to = Vec3::new(0.0, d as f32, 0.0) - p;
            let d2 = to.length_squared() as f64;
            let cos = (to.y / to.length()) as f64;
            rho * le * r * r / d2 * cos
        });
        let what = format!("sphere {strategy:?}");
        let (got, se, want) = assert_mean(&img, &expected, 4.0, 2e-3, &what);
        eprintln!("{what}: {got:.5} ± {se:.5}, closed form {want:.5}");
        assert_pixels(&img, &expected, 5.0, 3e-3, &what);
    }
}

/// A camera inside a closed sphere that emits L_e = 1 inwards and reflects diffusely with
/// albedo a = 0.6 sees L_e / (1 − a) = 2.5 everywhere: every bounce adds L_e, scaled by a per
/// bounce (roulette is unbiased). RGB and spectral, each light strategy.
fn emitting_enclosure_furnace(backend: Backend) {
    let dir = common::temp_dir(&format!("lights-furnace-{}", backend.name()));
    let a = 0.6f64;
    for mode in ["rgb", "spectral"] {
        let head = SceneHead {
            camera: Some(([0.1, 0.2, 0.3], [1.0, 0.0, 0.0], 90.0)),
            width: 12,
            height: 12,
            spp: 64,
            max_depth: Some(400),
            mode: Some(mode),
            background: "color = [0, 0, 0]",
            ..SceneHead::DEFAULT
        };
        let text = head.scene(&format!(
            r#"
[[material]]
name = "wall"
type = "diffuse"
kd = [{a}, {a}, {a}]
[[sphere]]
center = [0, 0, 0]
radius = 2
material = "wall"
emission = {{ radiance = 1, two_sided = true }}
"#
        ));
        for strategy in STRATEGIES {
            let (img, _) = render_with(&text, &dir, backend, |s| s.settings.lights = strategy);
            let want = 1.0 / (1.0 - a);
            let (got, se) = img.mean();
            let what = format!("enclosure {mode} {strategy:?}");
            eprintln!("{what}: {got:.5} ± {se:.5}, closed form {want:.5}");
            let rel = if mode == "rgb" { 1e-3 } else { 5e-3 };
            assert!(
                (got - want).abs() <= 5.0 * se + rel * want,
                "{what}: mean {got} ± {se}, want {want}"
            );
            for (i, p) in img.pixels.iter().enumerate() {
                let tol = 6.0 * img.variance[i].sqrt() + 0.01 * want;
                assert!((lum(*p) - want).abs() <= tol, "{what}: pixel {i} = {p}");
            }
        }
    }
}

/// The same furnace in a box of six quads emitting inwards (one-sided) with albedo 0.5:
/// L_e / (1 − a) = 2, the quads' area sampling from points on the other walls and on the
/// same wall's plane.
fn emitting_box_furnace(backend: Backend) {
    let dir = common::temp_dir(&format!("lights-box-{}", backend.name()));
    let head = SceneHead {
        camera: Some(([0.2, -0.1, 0.3], [-1.0, 0.3, -0.5], 100.0)),
        width: 12,
        height: 12,
        spp: 64,
        max_depth: Some(400),
        mode: Some("rgb"),
        background: "color = [0, 0, 0]",
        ..SceneHead::DEFAULT
    };
    // The cube [-1, 1]³; each face's edge1 × edge2 points inwards.
    let faces = [
        ([-1, -1, -1], [0, 0, 2], [2, 0, 0]), // y = -1, normal +y
        ([-1, 1, -1], [2, 0, 0], [0, 0, 2]),  // y = 1, normal -y
        ([-1, -1, -1], [0, 2, 0], [0, 0, 2]), // x = -1, normal +x
        ([1, -1, -1], [0, 0, 2], [0, 2, 0]),  // x = 1, normal -x
        ([-1, -1, -1], [2, 0, 0], [0, 2, 0]), // z = -1, normal +z
        ([-1, -1, 1], [0, 2, 0], [2, 0, 0]),  // z = 1, normal -z
    ];
    let mut body =
        String::from("[[material]]\nname = \"wall\"\ntype = \"diffuse\"\nkd = [0.5, 0.5, 0.5]\n");
    for (c, e1, e2) in faces {
        body.push_str(&format!(
            "[[quad]]\ncorner = {c:?}\nedge1 = {e1:?}\nedge2 = {e2:?}\nmaterial = \"wall\"\nemission = {{ radiance = 1 }}\n"
        ));
    }
    let text = head.scene(&body);
    for strategy in STRATEGIES {
        let (img, _) = render_with(&text, &dir, backend, |s| s.settings.lights = strategy);
        let (got, se) = img.mean();
        let what = format!("box {strategy:?}");
        eprintln!("{what}: {got:.5} ± {se:.5}, closed form 2");
        assert!(
            (got - 2.0).abs() <= 5.0 * se + 2e-3,
            "{what}: mean {got} ± {se}, want 2"
        );
    }
}

/// A diffuse sphere and a rough gold sphere on a diffuse floor, lit by a small rectangular
/// light (`light`), or by a constant environment (`environment`).
/// A diffuse clay sphere and a rough gold one of roughness `alpha` side by side on the floor.
fn two_spheres(alpha: f32) -> String {
    format!(
        r#"[[material]]
name = "clay"
type = "diffuse"
kd = [0.7, 0.4, 0.2]
[[material]]
name = "rough_gold"
type = "roughconductor"
medium = "gold"
alpha = {alpha}
[[sphere]]
center = [-0.6, 0.5, 0]
radius = 0.5
material = "clay"
[[sphere]]
center = [0.6, 0.5, 0]
radius = 0.5
material = "rough_gold"
"#
    )
}

fn agreement_scene(mode: &str, lit_by: &str) -> String {
    let (background, light) = match lit_by {
        "light" => (
            "color = [0, 0, 0]",
            "[[light]]\ntype = \"area\"\ncorner = [-0.6, 2.5, -0.4]\nedge1 = [1.2, 0, 0]\nedge2 = [0, 0, 0.8]\nradiance = [6, 5, 4]\n",
        ),
        _ => ("color = [0.9, 1.0, 1.2]", ""),
    };
    let head = SceneHead {
        camera: Some(([0.0, 1.4, 4.5], [0.0, 0.5, 0.0], 40.0)),
        width: 24,
        height: 24,
        spp: 160,
        max_depth: Some(3),
        mode: Some(mode),
        background,
        ..SceneHead::DEFAULT
    };
    head.scene(&format!(
        r#"{}
{}{light}"#,
        floor(0.5),
        two_spheres(0.3)
    ))
}

/// The z-score of two independent estimates with standard errors.
fn z(a: (f64, f64), b: (f64, f64)) -> f64 {
    (a.0 - b.0) / (a.1 * a.1 + b.1 * b.1).sqrt().max(1e-12)
}

/// NEE with MIS, light samples only and BSDF samples only estimate the same image: their image
/// means and the means of 4 × 4 blocks of 6 × 6 pixels agree within 5 standard errors (the
/// film's per-pixel variances), for the area-lit and the environment-lit scene, RGB and
/// spectral.
fn light_strategies_agree(backend: Backend) {
    let dir = common::temp_dir(&format!("lights-agree-{}", backend.name()));
    for mode in ["rgb", "spectral"] {
        for lit_by in ["light", "environment"] {
            let text = agreement_scene(mode, lit_by);
            let images: Vec<(LightSampling, Image)> = STRATEGIES
                .iter()
                .map(|&s| {
                    (
                        s,
                        render_with(&text, &dir, backend, |sc| sc.settings.lights = s).0,
                    )
                })
                .collect();
            let (mean, se) = images[0].1.mean();
            assert!(mean > 0.02, "{mode} {lit_by}: the scene is black ({mean})");
            for (i, (sa, a)) in images.iter().enumerate() {
                for (sb, b) in &images[i + 1..] {
                    let what = format!("{mode} {lit_by}: {sa:?} vs {sb:?}");
                    let zm = z(a.mean(), b.mean());
                    eprintln!(
                        "{what}: means {:?} vs {:?}, z = {zm:.2}",
                        a.mean(),
                        b.mean()
                    );
                    assert!(
                        zm.abs() < 5.0,
                        "{what}: image means {:?} vs {:?}",
                        a.mean(),
                        b.mean()
                    );
                    for by in 0..4 {
                        for bx in 0..4 {
                            let ra = a.region(6 * bx, 6 * bx + 6, 6 * by, 6 * by + 6);
                            let rb = b.region(6 * bx, 6 * bx + 6, 6 * by, 6 * by + 6);
                            let zr = z(ra, rb);
                            assert!(
                                zr.abs() < 5.0,
                                "{what}: block ({bx}, {by}) {ra:?} vs {rb:?}, z = {zr:.2}"
                            );
                        }
                    }
                }
            }
            // MIS is the least noisy of the three where it matters: no worse than either.
            let se_of = |s: LightSampling| images.iter().find(|(t, _)| *t == s).unwrap().1.mean().1;
            assert!(se <= 1.1 * se_of(LightSampling::Nee).max(se_of(LightSampling::Bsdf)));
        }
    }
}

/// A camera straight above the plane y = 0, looking down at it through `fov` degrees.
fn camera_above(height: f32, fov: f32) -> String {
    format!(
        "[camera]\norigin = [0, {height}, 0]\ntarget = [0, 0, 0]\nup = [0, 0, -1]\nfov = {fov}\n"
    )
}

/// A diffuse plane (ρ = 0.6) under a point light of intensity I = 5 at height h = 1.2: each
/// pixel's radiance is the footprint mean of ρ/π · I cos θ / d² (below the light:
/// ρ I / (π h²) = 0.6631), for each light strategy (a delta light is always sampled).
fn point_light_over_a_plane(backend: Backend) {
    let dir = common::temp_dir(&format!("lights-point-{}", backend.name()));
    let (rho, i, h) = (0.6f64, 5.0f64, 1.2f64);
    for mode in ["rgb", "spectral"] {
        let head = SceneHead {
            width: 16,
            height: 16,
            spp: 16,
            max_depth: Some(1),
            mode: Some(mode),
            background: "color = [0, 0, 0]",
            ..SceneHead::DEFAULT
        };
        let text = head.scene(&format!(
            "{}{}[[light]]\ntype = \"point\"\nposition = [0.3, {h}, -0.2]\nintensity = {i}\n",
            camera_above(4.0, 50.0),
            floor(rho as f32)
        ));
        for strategy in STRATEGIES {
            let (img, scene) = render_with(&text, &dir, backend, |s| s.settings.lights = strategy);
            let expected = expected_image(&scene, 16, 16, &|p| {
                let to = Vec3::new(0.3, h as f32, -0.2) - p;
                let d2 = to.length_squared() as f64;
                rho / PI * i * (h / d2.sqrt()) / d2
            });
            let what = format!("point {mode} {strategy:?}");
            let rel = if mode == "rgb" { 2e-3 } else { 6e-3 };
            assert_pixels(&img, &expected, 5.0, rel, &what);
            let (got, se, want) = assert_mean(&img, &expected, 4.0, rel, &what);
            eprintln!("{what}: {got:.5} ± {se:.5}, closed form {want:.5}");
        }
    }
}

/// A spot light (I = 4 at height 2 pointing down, beam 20°, cutoff 30°) over a diffuse plane:
/// within the beam the full ρ/π · I cos θ / d², between beam and cutoff that times the
/// falloff (θ_cut − θ)/(θ_cut − θ_beam), black beyond the cutoff — per pixel, against the
/// footprint mean.
fn spot_light_falloff(backend: Backend) {
    let dir = common::temp_dir(&format!("lights-spot-{}", backend.name()));
    let (rho, i, h) = (0.5f64, 4.0f64, 2.0f64);
    let (beam, cutoff) = (20f64.to_radians(), 30f64.to_radians());
    let head = SceneHead {
        width: 32,
        height: 32,
        spp: 16,
        max_depth: Some(1),
        mode: Some("rgb"),
        background: "color = [0, 0, 0]",
        ..SceneHead::DEFAULT
    };
    let text = head.scene(&format!(
        "{}{}[[light]]\ntype = \"spot\"\nposition = [0, {h}, 0]\ntarget = [0, 0, 0]\nintensity = {i}\nbeam_width = 20\ncutoff_angle = 30\n",
        camera_above(5.0, 36.0),
        floor(rho as f32)
    ));
    let (img, scene) = render_with(&text, &dir, backend, |_| {});
    let radiance = |p: Vec3| {
        let to = (Vec3::new(0.0, h as f32, 0.0) - p).as_dvec3();
        let d = to.length();
        let theta = (to.y / d).acos();
        let falloff = if theta <= beam {
            1.0
        } else if theta >= cutoff {
            0.0
        } else {
            (cutoff - theta) / (cutoff - beam)
        };
        rho / PI * i * falloff * (to.y / d) / (d * d)
    };
    let expected = expected_image(&scene, 32, 32, &radiance);
    assert_pixels(&img, &expected, 5.0, 2e-3, "spot");
    // Pixels wholly within the beam, on the ramp, and wholly beyond the cutoff.
    let rays = scene.camera.rays(32, 32);
    let angle_at = |fx: f32, fy: f32| {
        let d = rays.direction(fx, fy).as_dvec3();
        let o = rays.origin().as_dvec3();
        let p = o + d * (-o.y / d.y);
        (p.x.hypot(p.z) / h).atan()
    };
    let (mut full, mut ramp, mut dark) = (0, 0, 0);
    for y in 0..32 {
        for x in 0..32 {
            let corners = [(0.0, 0.0), (1.0, 0.0), (0.0, 1.0), (1.0, 1.0)]
                .map(|(a, b)| angle_at(x as f32 + a, y as f32 + b));
            let (lo, hi) = corners
                .iter()
                .fold((f64::MAX, 0.0f64), |(l, u), &t| (l.min(t), u.max(t)));
            let got = lum(img.pixels[y * 32 + x]);
            if hi < beam {
                full += 1;
                let lit = radiance(Vec3::ZERO) * (beam.cos()).powi(3) * 0.99;
                assert!(got >= lit, "pixel ({x}, {y}) within the beam is {got}");
            } else if lo > cutoff {
                dark += 1;
                assert_eq!(got, 0.0, "pixel ({x}, {y}) beyond the cutoff is lit");
            } else if lo > beam && hi < cutoff {
                ramp += 1;
            }
        }
    }
    assert!(full > 20 && ramp > 20 && dark > 100, "{full} {ramp} {dark}");
}

/// An area light of `temperature` K seen directly (it fills the view): the image has the
/// luminance given (2), reddish at 2700 K (R > G > B), bluish at 12 000 K (B > G > R); the same
/// in spectral mode, where the blackbody is Planck's law per wavelength.
fn blackbody_colour_and_luminance(backend: Backend) {
    let dir = common::temp_dir(&format!("lights-blackbody-{}", backend.name()));
    for mode in ["rgb", "spectral"] {
        let mut colours = Vec::new();
        for kelvin in [2700, 12000] {
            let head = SceneHead {
                camera: Some(([0.0, 0.0, 0.0], [0.0, 1.0, 0.0], 20.0)),
                width: 8,
                height: 8,
                spp: 64,
                mode: Some(mode),
                background: "color = [0, 0, 0]",
                ..SceneHead::DEFAULT
            };
            // Up is +y: the camera looks up at a light facing down.
            let text = head
                .scene(&format!(
                    "[[light]]\ntype = \"area\"\ncorner = [-5, 1, -5]\nedge1 = [10, 0, 0]\nedge2 = [0, 0, 10]\nradiance = 2\ntemperature = {kelvin}\n"
                ))
                .replace("[camera]\n", "[camera]\nup = [0, 0, -1]\n");
            let (img, _) = render_with(&text, &dir, backend, |_| {});
            let rgb = img.mean_rgb();
            let (y, se) = img.mean();
            eprintln!("{mode} {kelvin} K: mean {rgb}, luminance {y:.4} ± {se:.4}");
            let tol = if mode == "rgb" { 1e-3 } else { 0.02 };
            assert!(
                (y - 2.0).abs() <= 5.0 * se + tol * 2.0,
                "{mode} {kelvin} K: luminance {y} ± {se}, want 2"
            );
            colours.push((kelvin, rgb));
        }
        let (_, warm) = colours[0];
        let (_, cool) = colours[1];
        assert!(
            warm.x > warm.y && warm.y > warm.z,
            "{mode}: 2700 K is {warm}"
        );
        assert!(
            cool.z > cool.y && cool.y > cool.x,
            "{mode}: 12000 K is {cool}"
        );
        assert!(
            warm.x / warm.z > 2.0 && cool.z / cool.x > 1.2,
            "{mode}: {warm} {cool}"
        );
    }
}

/// A scene with a light of every kind: area quad and sphere, point, spot, a sun with a disc,
/// an environment colour, diffuse and rough metal surfaces.
fn every_light_scene(mode: &str) -> String {
    let head = SceneHead {
        camera: Some(([0.0, 1.4, 4.5], [0.0, 0.5, 0.0], 40.0)),
        width: 40,
        height: 30,
        spp: 6,
        max_depth: Some(4),
        mode: Some(mode),
        background: "color = [0.1, 0.12, 0.15]",
        ..SceneHead::DEFAULT
    };
    head.scene(&format!(
        r#"{}
{}emission = {{ radiance = 0.2, temperature = 3000 }}
[[light]]
type = "area"
corner = [-0.6, 2.5, -0.4]
edge1 = [1.2, 0, 0]
edge2 = [0, 0, 0.8]
radiance = [6, 5, 4]
[[light]]
type = "area"
center = [1.5, 1.5, -1]
radius = 0.2
radiance = 8
[[light]]
type = "point"
position = [-1.5, 1.5, 1]
intensity = 3
[[light]]
type = "spot"
position = [0, 3, 2]
target = [0, 0, 0]
intensity = 10
temperature = 4000
[[light]]
type = "directional"
direction = [1, 2, 1]
irradiance = 1.5
angle = 3
"#,
        floor(0.5),
        two_spheres(0.2)
    ))
}

/// The same image, bit for bit, on 1 and 2 threads, with every kind of light (shadow rays
/// traced in waves of their own); another seed gives another image.
fn same_image_for_any_thread_count_with_lights(backend: Backend) {
    let dir = common::temp_dir(&format!("lights-determinism-{}", backend.name()));
    for mode in ["rgb", "spectral"] {
        let scene = common::build_toml(&every_light_scene(mode), &dir);
        assert!(
            scene.lights.all().len() >= 6,
            "{mode}: {} lights",
            scene.lights.all().len()
        );
        let on = |threads: usize, scene: &Scene| {
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .unwrap();
            pool.install(|| common::render_scene(scene, backend))
                .film
                .pixels()
        };
        let one = on(1, &scene);
        let two = on(2, &scene);
        let bits = |v: &[Vec3]| {
            v.iter()
                .map(|p| p.to_array().map(f32::to_bits))
                .collect::<Vec<_>>()
        };
        assert!(bits(&one) == bits(&two), "{mode}: threads 1 and 2 differ");
        assert!(lum(one.iter().copied().sum::<Vec3>()) > 0.0);
        let mut other = scene.clone();
        other.settings.seed += 1;
        let three = on(2, &other);
        let changed = one.iter().zip(&three).filter(|(a, b)| a != b).count();
        assert!(
            changed > one.len() / 2,
            "{mode}: another seed changed {changed} pixels"
        );
    }
}

/// An emitting mesh whose vertex normals point against its winding emits on the normals' side
/// (the scene format's rule) whichever way a path finds it: light samples, BSDF samples that
/// meet it, and the camera seeing it. A square lamp facing down by its normals (up by its
/// winding) over a diffuse plane: the plane's image is the same for the three strategies and
/// lit, and the lamp seen from below is bright.
fn mesh_light_emits_on_its_normals_side(backend: Backend) {
    let dir = common::temp_dir(&format!("lights-mesh-normals-{}", backend.name()));
    std::fs::write(
        dir.join("lamp.obj"),
        "v -0.5 1 -0.5\nv 0.5 1 -0.5\nv 0.5 1 0.5\nv -0.5 1 0.5\nvn 0 -1 0\n\
         f 1//1 3//1 2//1\nf 1//1 4//1 3//1\n",
    )
    .unwrap();
    let head = SceneHead {
        camera: Some(([0.0, 0.9, 3.0], [0.0, 0.0, 0.0], 2.0)),
        width: 8,
        height: 8,
        spp: 64,
        max_depth: Some(1),
        mode: Some("rgb"),
        background: "color = [0, 0, 0]",
        ..SceneHead::DEFAULT
    };
    let lamp = "[[material]]\nname = \"lamp\"\ntype = \"diffuse\"\nkd = [0, 0, 0]\n\
                [[mesh]]\npath = \"lamp.obj\"\nmaterial = \"lamp\"\nemission = { radiance = 2 }\n";
    let text = head.scene(&format!("{}{lamp}", floor(0.5)));
    let mut want = 0.0;
    let images: Vec<(LightSampling, (f64, f64))> = STRATEGIES
        .iter()
        .map(|&s| {
            let (img, scene) = render_with(&text, &dir, backend, |sc| sc.settings.lights = s);
            // Under a unit square at height 1: L = ρ L_e F.
            let square = [-0.5, 0.5, -0.5, 0.5];
            let expected = expected_image(&scene, 8, 8, &|p| {
                0.5 * 2.0 * rectangle_view_factor(p.x as f64, p.z as f64, square, 1.0)
            });
            want = expected.iter().sum::<f64>() / expected.len() as f64;
            (s, img.mean())
        })
        .collect();
    for (s, (got, se)) in &images {
        eprintln!("mesh lamp {s:?}: {got:.5} ± {se:.5}, closed form {want:.5}");
    }
    for (s, (got, se)) in &images {
        assert!(
            (got - want).abs() <= 5.0 * se + 3e-3 * want,
            "mesh lamp {s:?}: the plane is {got} ± {se}, closed form {want}"
        );
    }
    // The camera below the lamp sees its emitting side.
    let below = SceneHead {
        camera: Some(([0.0, 0.2, 0.0], [0.0, 1.0, 0.0], 20.0)),
        max_depth: Some(1),
        ..head
    }
    .scene(lamp)
    .replace("[camera]\n", "[camera]\nup = [0, 0, -1]\n");
    let (img, _) = render_with(&below, &dir, backend, |_| {});
    let (seen, _) = img.mean();
    assert!(
        (seen - 2.0).abs() < 1e-3,
        "the lamp seen from below is {seen}"
    );
}

on_each_backend!(
    rectangle_light_over_a_plane,
    sphere_light_over_a_plane,
    emitting_enclosure_furnace,
    emitting_box_furnace,
    light_strategies_agree,
    point_light_over_a_plane,
    spot_light_falloff,
    blackbody_colour_and_luminance,
    same_image_for_any_thread_count_with_lights,
    mesh_light_emits_on_its_normals_side,
);
