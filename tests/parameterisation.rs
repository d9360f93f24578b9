//! Texture coordinates and tangents on the shading record (`Scene::shading`) of each shape,
//! traced on every backend, and PLY meshes rendering as their OBJ twins do.

mod common;

use common::SceneHead;
use glam::{Vec2, Vec3, Vec3A};
use specula::accel::{Accel, Backend, Ray};
use specula::scene::{Scene, SurfaceHit};
use std::f32::consts::{PI, TAU};

/// The shading record where the ray from `origin` towards `target` first hits the scene.
fn shade(scene: &Scene, accel: &Accel, origin: Vec3, target: Vec3) -> SurfaceHit {
    let ray = Ray::new(origin, (target - origin).normalize());
    let hit = accel.intersect(&ray).expect("the ray hits");
    scene.shading(&ray, &hit)
}

fn build(text: &str, dir: &std::path::Path, backend: Backend) -> (Scene, Accel) {
    let scene = common::build_toml(&SceneHead::DEFAULT.scene(text), dir);
    let accel = Accel::build(backend, &scene.shapes()).unwrap();
    (scene, accel)
}

fn close(a: Vec3A, b: Vec3A, tol: f32) -> bool {
    (a - b).length() <= tol * b.length().max(1.0)
}

fn quad_uv_is_mitsubas_rectangle(backend: Backend) {
    let dir = common::temp_dir("quad-uv");
    let (c, e1, e2) = (
        Vec3::new(-1.0, -2.0, 0.0),
        Vec3::new(4.0, 0.0, 0.0),
        Vec3::new(0.0, 2.0, 0.0),
    );
    let text = format!(
        "[[material]]\nname = \"m\"\n[[quad]]\ncorner = {:?}\nedge1 = {:?}\nedge2 = {:?}\nmaterial = \"m\"\n",
        c.to_array(),
        e1.to_array(),
        e2.to_array()
    );
    let (scene, accel) = build(&text, &dir, backend);
    for uv in [
        Vec2::new(0.1, 0.2),
        Vec2::new(0.8, 0.3),
        Vec2::new(0.3, 0.9),
        Vec2::new(0.9, 0.7),
    ] {
        let p = c + uv.x * e1 + uv.y * e2;
        let sh = shade(&scene, &accel, p + Vec3::new(0.3, 0.2, 5.0), p);
        assert!((sh.uv - uv).abs().max_element() < 1e-5, "{uv}: {}", sh.uv);
        assert!(close(sh.dpdu, e1.into(), 1e-5), "{uv}: {}", sh.dpdu);
    }
}

fn sphere_uv_is_mitsubas(backend: Backend) {
    let dir = common::temp_dir("sphere-uv");
    let (c, r) = (Vec3::new(1.0, -2.0, 3.0), 2.0);
    let text = format!(
        "[[material]]\nname = \"m\"\n[[sphere]]\ncenter = {:?}\nradius = {r}\nmaterial = \"m\"\n",
        c.to_array()
    );
    let (scene, accel) = build(&text, &dir, backend);
    // The point at (u, v): φ = 2πu from +x towards +y, θ = πv from +z.
    let at = |uv: Vec2| {
        let (phi, theta) = (TAU * uv.x, PI * uv.y);
        c + r * Vec3::new(
            theta.sin() * phi.cos(),
            theta.sin() * phi.sin(),
            theta.cos(),
        )
    };
    for uv in [
        Vec2::new(0.1, 0.3),
        Vec2::new(0.4, 0.6),
        Vec2::new(0.7, 0.2),
        Vec2::new(0.95, 0.8),
    ] {
        let p = at(uv);
        let sh = shade(&scene, &accel, c + 3.0 * (p - c), p);
        assert!((sh.uv - uv).abs().max_element() < 1e-4, "{uv}: {}", sh.uv);
        let h = 1e-3;
        let fd = (at(uv + Vec2::new(h, 0.0)) - at(uv - Vec2::new(h, 0.0))) / (2.0 * h);
        assert!(close(sh.dpdu, fd.into(), 1e-3), "{uv}: {} vs {fd}", sh.dpdu);
        // The tangent lies in the surface.
        assert!(sh.dpdu.dot(sh.ng).abs() < 1e-4 * sh.dpdu.length());
    }
}

/// On a mesh with texture coordinates, moving along `dpdu` by ε moves u by ε and leaves v.
fn mesh_dpdu_is_the_derivative_along_u(backend: Backend) {
    let dir = common::temp_dir("mesh-uv");
    let mesh = common::data("meshes/octahedron-le.ply");
    let text = format!(
        "[[material]]\nname = \"m\"\n[[mesh]]\npath = {:?}\nmaterial = \"m\"\n",
        mesh.display().to_string()
    );
    let (scene, accel) = build(&text, &dir, backend);
    let target = Vec3::new(0.3, 0.25, 0.45);
    let origin = Vec3::new(3.0, 2.5, 4.5);
    let sh = shade(&scene, &accel, origin, target);
    let eps = 1e-3;
    let moved = Vec3::from(sh.p + eps * sh.dpdu);
    let other = shade(&scene, &accel, moved + (origin - target), moved);
    let d = other.uv - sh.uv;
    assert!((d.x - eps).abs() < 1e-5 && d.y.abs() < 1e-5, "{d}");
    assert!(sh.dpdu.dot(sh.ng).abs() < 1e-5 * sh.dpdu.length());
}

/// Without texture coordinates: uv are the barycentrics and dpdu the first edge.
fn mesh_without_uvs_uses_the_barycentrics(backend: Backend) {
    let dir = common::temp_dir("mesh-no-uv");
    std::fs::write(dir.join("t.obj"), "v 0 0 0\nv 2 0 0\nv 0 1 0\nf 1 2 3\n").unwrap();
    let (scene, accel) = build(
        "[[material]]\nname = \"m\"\n[[mesh]]\npath = \"t.obj\"\nmaterial = \"m\"\n",
        &dir,
        backend,
    );
    let p = Vec3::new(0.5, 0.25, 0.0);
    let sh = shade(&scene, &accel, p + Vec3::Z, p);
    assert!((sh.uv - Vec2::new(0.25, 0.25)).length() < 1e-5, "{}", sh.uv);
    assert!(
        close(sh.dpdu, Vec3A::new(2.0, 0.0, 0.0), 1e-6),
        "{}",
        sh.dpdu
    );
}

/// The same octahedron as OBJ and as binary PLY renders to the same pixels.
fn ply_renders_as_its_obj_twin(backend: Backend) {
    let dir = common::temp_dir("ply-render");
    let head = SceneHead {
        camera: Some(([2.0, 1.5, 3.0], [0.0, 0.0, 0.0], 40.0)),
        ..SceneHead::DEFAULT
    };
    let render = |file: &str| {
        let text = head.scene(&format!(
            "[[material]]\nname = \"m\"\nkd = [0.6, 0.5, 0.4]\n[[mesh]]\npath = {:?}\nmaterial = \"m\"\n",
            common::data(file).display().to_string()
        ));
        let (out, _) = common::render_toml(&text, &dir, backend);
        out.film.pixels()
    };
    let obj = render("meshes/octahedron.obj");
    assert!(
        obj.iter().any(|p| (*p - Vec3::ONE).length() > 0.1),
        "the mesh is in view"
    );
    for ply in [
        "meshes/octahedron-le.ply",
        "meshes/octahedron-be.ply",
        "meshes/octahedron-ascii.ply",
    ] {
        assert_eq!(render(ply), obj, "{ply}");
    }
}

on_each_backend!(
    quad_uv_is_mitsubas_rectangle,
    sphere_uv_is_mitsubas,
    mesh_dpdu_is_the_derivative_along_u,
    mesh_without_uvs_uses_the_barycentrics,
    ply_renders_as_its_obj_twin,
);
