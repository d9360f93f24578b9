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

on_each_backend!(
    out_of_view_pixels_show_the_background,
    eye_inside_the_bounds_traces_every_camera_ray
);
