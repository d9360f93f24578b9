//! The camera rays of pixels where no shape of the scene can be seen miss everything and
//! are answered without a traversal (`RayCounts::camera_out_of_view`), on every backend.

mod common;

use common::{render_toml, temp_dir, SceneHead};
use specula::accel::Backend;

const RED_SPHERE: &str = "[[material]]\nname = \"red\"\nillum = 2\nkd = [0.7, 0.1, 0.1]\n\
    [[sphere]]\ncenter = [0, 0, 0]\nradius = 0.5\nmaterial = \"red\"\n";

/// A small sphere in the middle of the view: most batches are out of view and show the white
/// background exactly; the others are traced, and the sphere is there.
fn out_of_view_pixels_show_the_background(backend: Backend) {
    let head = SceneHead {
        camera: Some(([0.0, 0.0, 10.0], [0.0, 0.0, 0.0], 30.0)),
        width: 64,
        height: 64,
        spp: 4,
        mode: Some("rgb"),
        ..SceneHead::DEFAULT
    };
    let dir = temp_dir("view");
    let (out, _) = render_toml(&head.scene(RED_SPHERE), &dir, backend);
    let r = out.rays;
    assert_eq!(r.camera, 64 * 64 * 4);
    // The sphere spans about 11 of the 64 pixels across: well over half the camera rays are
    // out of view, and those that are not include the sphere's.
    assert!(
        r.camera_out_of_view > r.camera / 2 && r.camera_out_of_view < r.camera,
        "{r:?}"
    );
    assert_eq!(r.traced(), r.total() - r.camera_out_of_view);
    let px = out.film.pixels();
    let at = |x: usize, y: usize| px[y * 64 + x];
    for (x, y) in [(0, 0), (63, 0), (0, 63), (63, 63), (5, 32), (32, 5)] {
        assert_eq!(at(x, y), glam::Vec3::ONE, "({x}, {y})");
    }
    let centre = at(32, 32);
    assert!(
        centre.x > 2.0 * centre.y,
        "the red sphere at the centre: {centre}"
    );
}

/// With the eye inside the scene's box (here above a large floor) nothing is out of view.
fn eye_inside_the_bounds_traces_every_camera_ray(backend: Backend) {
    let head = SceneHead {
        camera: Some(([0.0, 1.0, 3.0], [0.0, 0.0, 0.0], 40.0)),
        width: 24,
        height: 24,
        spp: 2,
        mode: Some("rgb"),
        ..SceneHead::DEFAULT
    };
    let floor = "[[quad]]\ncorner = [-20, 0, 20]\nedge1 = [40, 0, 0]\nedge2 = [0, 0, -40]\n\
                 material = \"red\"\n";
    let dir = temp_dir("view-inside");
    let (out, _) = render_toml(&head.scene(&format!("{RED_SPHERE}{floor}")), &dir, backend);
    assert_eq!(out.rays.camera_out_of_view, 0, "{:?}", out.rays);
    assert_eq!(out.rays.traced(), out.rays.total());
}

/// The camera rays out of view see the environment map exactly as traced camera rays that
/// miss do: the same scene in city.exr, once as it is and once with a speck behind the eye
/// (which no camera ray can meet, but which leaves the film mask unbounded, so that every
/// camera ray is traced), gives bit-identical pixels away from the sphere, in both modes.
fn out_of_view_pixels_see_the_environment_as_traced_ones(backend: Backend) {
    let env = common::asset("env/city.exr");
    let background = format!("environment = \"{}\"", env.display());
    let dir = temp_dir("view-env");
    let speck = "[[sphere]]\ncenter = [0, 0, 12]\nradius = 0.01\nmaterial = \"red\"\n";
    for mode in ["rgb", "spectral"] {
        let head = SceneHead {
            camera: Some(([0.0, 0.0, 10.0], [0.0, 0.0, 0.0], 30.0)),
            width: 64,
            height: 48,
            spp: 3,
            mode: Some(mode),
            background: &background,
            ..SceneHead::DEFAULT
        };
        let (masked, _) = render_toml(&head.scene(RED_SPHERE), &dir, backend);
        let (traced, _) = render_toml(&head.scene(&format!("{RED_SPHERE}{speck}")), &dir, backend);
        assert!(
            masked.rays.camera_out_of_view > masked.rays.camera / 2,
            "{mode}"
        );
        assert_eq!(
            traced.rays.camera_out_of_view, 0,
            "{mode}: {:?}",
            traced.rays
        );
        let (a, b) = (masked.film.pixels(), traced.film.pixels());
        let mut compared = 0;
        for (i, (pa, pb)) in a.iter().zip(&b).enumerate() {
            let (x, y) = ((i % 64) as f32 - 32.0, (i / 64) as f32 - 24.0);
            // The sphere covers about 11 pixels across; its cells and their margin stay
            // within 14 pixels of the centre.
            if x.hypot(y) > 14.0 {
                assert_eq!(pa, pb, "{mode}: pixel {i}");
                compared += 1;
            }
        }
        assert!(compared > 2400, "{compared}");
        // A map, not a constant: the comparison can tell directions apart.
        assert!(
            a[0] != a[63] && a[0] != a[64 * 47],
            "{mode}: {:?}",
            [a[0], a[63]]
        );
    }
}

/// `RenderControl::trace_out_of_view` traces the camera rays the film mask would answer, and
/// the image is the same bit for bit, in both modes: the whole film (the sphere's pixels too),
/// with every ray of the masked render now traced.
fn tracing_the_rays_out_of_view_gives_the_same_image(backend: Backend) {
    let env = common::asset("env/city.exr");
    let background = format!("environment = \"{}\"", env.display());
    let dir = temp_dir("view-trace-all");
    for mode in ["rgb", "spectral"] {
        let head = SceneHead {
            camera: Some(([0.0, 0.0, 10.0], [0.0, 0.0, 0.0], 30.0)),
            width: 48,
            height: 40,
            spp: 3,
            mode: Some(mode),
            background: &background,
            ..SceneHead::DEFAULT
        };
        let scene = common::build_toml(&head.scene(RED_SPHERE), &dir);
        let cancel = std::sync::atomic::AtomicBool::new(false);
        let render = |all| common::render_scene_controlled(&scene, backend, &cancel, &|_| {}, all);
        let (masked, traced) = (render(false), render(true));
        assert!(
            masked.rays.camera_out_of_view > masked.rays.camera / 2,
            "{mode}"
        );
        assert_eq!(traced.rays.camera_out_of_view, 0, "{mode}");
        assert_eq!(traced.rays.traced(), masked.rays.total(), "{mode}");
        assert_eq!(masked.film.pixels(), traced.film.pixels(), "{mode}");
        assert_eq!(masked.film.luminance, traced.film.luminance, "{mode}");
    }
}

/// Where the camera's medium (air) absorbs, a ray that escapes brings nothing — out of view
/// or traced alike: with wine for air, the pixels away from the sphere are black, as with
/// every camera ray traced.
fn out_of_view_pixels_through_absorbing_air_are_black(backend: Backend) {
    let dir = temp_dir("view-wine-air");
    let head = SceneHead {
        camera: Some(([0.0, 0.0, 10.0], [0.0, 0.0, 0.0], 30.0)),
        width: 32,
        height: 32,
        spp: 2,
        mode: Some("rgb"),
        ..SceneHead::DEFAULT
    };
    let wine = "[[material]]\nname = \"wine\"\nillum = 12\nmedium = \"MerlotWine\"\n\
                [[sphere]]\ncenter = [0.5, 0, 0]\nradius = 0.1\nmaterial = \"wine\"\n";
    let speck = "[[sphere]]\ncenter = [0, 0, 12]\nradius = 0.01\nmaterial = \"red\"\n";
    for mode in ["rgb", "spectral"] {
        let head = SceneHead {
            mode: Some(mode),
            ..head
        };
        let render = |body: &str| {
            let mut scene = common::build_toml(&head.scene(body), &dir);
            let wine = scene.media.iter().find(|m| m.name == "MerlotWine").unwrap();
            scene.media[0] = wine.clone();
            common::render_scene(&scene, backend)
        };
        let masked = render(&format!("{RED_SPHERE}{wine}"));
        let traced = render(&format!("{RED_SPHERE}{wine}{speck}"));
        assert!(masked.rays.camera_out_of_view > 0, "{mode}");
        assert_eq!(traced.rays.camera_out_of_view, 0, "{mode}");
        let (a, b) = (masked.film.pixels(), traced.film.pixels());
        for (i, (pa, pb)) in a.iter().zip(&b).enumerate() {
            let (x, y) = ((i % 32) as f32 - 16.0, (i / 32) as f32 - 16.0);
            if x.hypot(y) > 10.0 {
                assert_eq!(*pa, glam::Vec3::ZERO, "{mode}: pixel {i}");
                assert_eq!(pa, pb, "{mode}: pixel {i}");
            }
        }
    }
}

on_each_backend!(
    out_of_view_pixels_show_the_background,
    out_of_view_pixels_through_absorbing_air_are_black,
    eye_inside_the_bounds_traces_every_camera_ray,
    out_of_view_pixels_see_the_environment_as_traced_ones,
    tracing_the_rays_out_of_view_gives_the_same_image
);
