//! The scene's numeric range (`specula::scene::MIN_EXTENT`, `MAX_COORDINATE`, documented in
//! docs/scene-format.md): a scene scaled by R renders the image of the same scene at unit
//! scale, on every backend, at both ends of the range; beyond them the scene is refused.
//!
//! The scene is the built-in default scene (a glass, a mirror and a diffuse sphere on a ground
//! quad) with a sun, so that camera rays, reflections, refractions and shadow rays all take
//! part, with every coordinate, radius and the camera scaled by R. The paths' random numbers
//! depend on the pixel and the sample only, so at a scale where the arithmetic holds the two
//! images differ only where rounding tips a ray over an edge.
//!
//! `cargo test --release --test numeric_range -- --ignored --nocapture` prints the sweep behind
//! the range: per backend and R = 10^k, the share of pixels that differ from the unit scale's.

mod common;

use glam::Vec3;
use specula::accel::{Accel, Backend};
use specula::integrator::{self, RenderControl};
use specula::scene::file::SceneFile;
use specula::scene::Scene;
use std::path::Path;
use std::sync::atomic::AtomicBool;

/// The default scene with a sun, every length times `r`.
fn scene_text(r: f64) -> String {
    placed_scene_text(r, 0.0)
}

/// The default scene with a sun, every length times `r`, moved by `offset` along each axis.
fn placed_scene_text(r: f64, offset: f64) -> String {
    let v = |x: f64, y: f64, z: f64| {
        format!(
            "[{:e}, {:e}, {:e}]",
            x * r + offset,
            y * r + offset,
            z * r + offset
        )
    };
    let e = |x: f64, y: f64, z: f64| format!("[{:e}, {:e}, {:e}]", x * r, y * r, z * r);
    let mut s = format!(
        "[camera]\norigin = {}\ntarget = {}\nfov = 40.0\n\
         [film]\nwidth = 48\nheight = 36\n\
         [render]\nspp = 4\nmax_depth = 16\nmode = \"rgb\"\n\
         [background]\ncolor = [0.8, 0.9, 1.0]\n\
         [sun]\ndirection = [1.0, 2.0, 1.5]\nirradiance = [2.0, 2.0, 2.0]\n",
        v(0.0, 1.6, 6.0),
        v(0.0, 0.7, 0.0)
    );
    s += "[[material]]\nname = \"ground\"\nkd = [0.75, 0.75, 0.72]\n\
          [[material]]\nname = \"red\"\nkd = [0.7, 0.12, 0.1]\n\
          [[material]]\nname = \"glass\"\nillum = 4\nni = 1.5\n\
          [[material]]\nname = \"mirror\"\nillum = 3\nks = [0.95, 0.95, 0.95]\n";
    for (c, m) in [
        ((-1.6, 0.8, 0.0), "mirror"),
        ((0.0, 0.8, 0.6), "glass"),
        ((1.6, 0.8, -0.2), "red"),
    ] {
        s += &format!(
            "[[sphere]]\ncenter = {}\nradius = {:e}\nmaterial = \"{m}\"\n",
            v(c.0, c.1, c.2),
            0.8 * r
        );
    }
    s += &format!(
        "[[quad]]\ncorner = {}\nedge1 = {}\nedge2 = {}\nmaterial = \"ground\"\n",
        v(-20.0, 0.0, 20.0),
        e(40.0, 0.0, 0.0),
        e(0.0, 0.0, -40.0)
    );
    s
}

fn build(r: f64) -> specula::Result<Scene> {
    build_text(&scene_text(r))
}

fn build_text(text: &str) -> specula::Result<Scene> {
    let path = Path::new("scaled.toml");
    let file = SceneFile::parse(text, path)?;
    Scene::build(&file, Path::new("."), path)
}

/// The image of `scene` on `backend`.
fn render(scene: &Scene, backend: Backend) -> Vec<Vec3> {
    let shapes = scene.shapes();
    let accel = Accel::build(backend, &shapes).unwrap();
    let cancel = AtomicBool::new(false);
    let control = RenderControl {
        cancel: &cancel,
        progress: &|_| {},
        trace_out_of_view: false,
    };
    let out = specula::with_traverse!(&accel, a => integrator::render(scene, a, &scene.settings, &control));
    out.film.pixels()
}

/// The share of pixels of `b` that differ from `a` by more than 2 % (of the larger value, at
/// least 0.01): a ray tipped over an edge, or arithmetic that no longer holds.
fn differing(a: &[Vec3], b: &[Vec3]) -> f64 {
    assert_eq!(a.len(), b.len());
    let bad = a
        .iter()
        .zip(b)
        .filter(|(a, b)| {
            let scale = a.max(**b).max_element().max(0.01);
            // (A NaN compares false: it differs.)
            !(**a - **b).abs().cmple(Vec3::splat(0.02 * scale)).all()
        })
        .count();
    bad as f64 / a.len() as f64
}

/// At most this share of pixels may differ from the unit scale's at the ends of the range:
/// the sweep finds none there, 0.1–4 % where the small end breaks down gradually (rays
/// tipped over the spheres' silhouettes and the contacts) and 60 % at the large end.
const AGREEING: f64 = 0.005;

fn backends() -> Vec<Backend> {
    Backend::available().to_vec()
}

#[test]
fn the_ends_of_the_range_render_the_unit_scene() {
    // The scene's extent (its bounding box's largest side) is 40 R, the ground quad's, and
    // its largest coordinate 20 R, the quad's corners'.
    for backend in backends() {
        let unit = render(&build(1.0).unwrap(), backend);
        for r in [
            specula::scene::MIN_EXTENT as f64 / 40.0,
            specula::scene::MAX_COORDINATE as f64 / 20.0,
        ] {
            let scene = build(r).unwrap_or_else(|e| panic!("R = {r:e}: {e}"));
            let share = differing(&unit, &render(&scene, backend));
            assert!(
                share <= AGREEING,
                "{}: R = {r:e}: {:.1} % of the pixels differ from R = 1",
                backend.name(),
                100.0 * share
            );
        }
    }
}

#[test]
fn scenes_beyond_the_range_are_refused() {
    for r in [1e-5, 1e-12, 1e8, 1e19, 1e30] {
        let msg = build(r).err().map(|e| e.to_string()).unwrap_or_default();
        assert!(
            msg.starts_with("scaled.toml: ") && msg.contains("outside the range"),
            "R = {r:e}: {msg:?}"
        );
    }
    // 40 across: 10⁴ from the origin is within 1024 extents of it, 10⁵ is not.
    assert!(build_text(&placed_scene_text(1.0, 1e4)).is_ok());
    let msg = build_text(&placed_scene_text(1.0, 1e5))
        .unwrap_err()
        .to_string();
    assert!(
        msg.contains("more than 1024 times its size: outside the range"),
        "{msg}"
    );
}

/// The measurement behind the range (see the module's comment), on scenes built at unit scale
/// and then changed in place (past the checks of `Scene::build`): per backend, the share of
/// pixels that differ from the unit scale's for R = 10^k, k in quarter decades, on the scene
/// above ("scaled") and on a glass sphere of radius R seen from 3R ("sphere"), and for the
/// scene at unit scale moved by 10^k along each axis ("moved"); then the share of pixels in
/// which the two backends differ when the camera is 10^k times as far from its target, its
/// field of view narrowed to match ("far": a change of perspective, so no unit-scale image to
/// compare with). Scaled beyond 10¹⁷, Embree aborts on an assertion and obvhs panics.
#[test]
#[ignore]
fn sweep() {
    // `SWEEP_BACKEND=bvh` sweeps one backend; `SWEEP_DECADES=-8:10` sets the exponents.
    let only = std::env::var("SWEEP_BACKEND").ok();
    let (lo, hi): (i32, i32) = std::env::var("SWEEP_DECADES")
        .ok()
        .and_then(|s| {
            let (a, b) = s.split_once(':')?;
            Some((a.parse().ok()?, b.parse().ok()?))
        })
        .unwrap_or((-8, 10));
    let exponent = |q: i32| q as f64 / 4.0;
    let unit = build_text(&scene_text(1.0)).unwrap();
    let sphere = build_text(&sphere_text(1.0)).unwrap();
    type Variant<'a> = (&'a str, &'a Scene, fn(&mut Scene, f32));
    let variants: [Variant; 3] = [
        ("scaled", &unit, |s, x| place(s, x, 0.0)),
        ("sphere", &sphere, |s, x| place(s, x, 0.0)),
        ("moved", &unit, |s, x| place(s, 1.0, x)),
    ];
    let chosen: Vec<Backend> = backends()
        .into_iter()
        .filter(|b| only.as_deref().is_none_or(|o| o == b.name()))
        .collect();
    for &backend in &chosen {
        for (name, scene, change) in variants {
            let reference = render(scene, backend);
            // Moved further, the camera's origin and target round to one point.
            let range = if name == "moved" {
                0..=4 * hi.min(8)
            } else {
                4 * lo..=4 * hi
            };
            for q in range {
                let mut changed = scene.clone();
                change(&mut changed, 10f64.powf(exponent(q)) as f32);
                let share = differing(&reference, &render(&changed, backend));
                println!(
                    "{} {name} 1e{:+.2}: {:.2} %",
                    backend.name(),
                    exponent(q),
                    100.0 * share
                );
            }
        }
    }
    if let [a, b] = chosen[..] {
        for q in 0..=4 * hi.min(8) {
            let far = 10f64.powf(exponent(q));
            let mut scene = unit.clone();
            let c = &mut scene.camera;
            c.origin = c.target + (c.origin - c.target) * far as f32;
            c.fov_deg = (2.0 * ((c.fov_deg as f64 / 2.0).to_radians().tan() / far).atan())
                .to_degrees() as f32;
            let share = differing(&render(&scene, a), &render(&scene, b));
            println!(
                "{} vs {} far 1e{:+.2}: {:.2} %",
                a.name(),
                b.name(),
                exponent(q),
                100.0 * share
            );
        }
    }
}

/// Scales every length of `scene` (its geometry and camera) by `r`, then moves it by `offset`
/// along each axis.
fn place(scene: &mut Scene, r: f32, offset: f32) {
    use specula::scene::Geometry;
    let at = |p: Vec3| p * r + Vec3::splat(offset);
    for g in &mut scene.geometries {
        match g {
            Geometry::Mesh(m) => m.positions.iter_mut().for_each(|p| *p = at(*p)),
            Geometry::Sphere(s) => {
                s.center = at(s.center);
                s.radius *= r;
            }
        }
    }
    let c = &mut scene.camera;
    (c.origin, c.target) = (at(c.origin), at(c.target));
}

/// A glass sphere of radius `r` at the origin seen from 3r, a diffuse one behind it, a sun.
fn sphere_text(r: f64) -> String {
    format!(
        "[camera]\norigin = [0.0, 0.0, {:e}]\ntarget = [0.0, 0.0, 0.0]\nfov = 60.0\n\
         [film]\nwidth = 64\nheight = 64\n\
         [render]\nspp = 4\nmax_depth = 16\nmode = \"rgb\"\n\
         [background]\ncolor = [0.8, 0.9, 1.0]\n\
         [sun]\ndirection = [1.0, 2.0, 1.5]\nirradiance = [2.0, 2.0, 2.0]\n\
         [[material]]\nname = \"glass\"\nillum = 4\nni = 1.5\n\
         [[material]]\nname = \"red\"\nkd = [0.7, 0.12, 0.1]\n\
         [[sphere]]\ncenter = [0.0, 0.0, 0.0]\nradius = {:e}\nmaterial = \"glass\"\n\
         [[sphere]]\ncenter = [{:e}, 0.0, {:e}]\nradius = {:e}\nmaterial = \"red\"\n",
        3.0 * r,
        r,
        0.8 * r,
        -1.6 * r,
        0.7 * r
    )
}
