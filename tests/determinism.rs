//! Determinism (same input → bit-identical image for any thread count) and non-finite samples
//! (a scene built to provoke NaN/Inf renders without one).

mod common;

use specula::accel::Backend;
use std::process::Command;

fn render_exr(
    dir: &std::path::Path,
    backend: Backend,
    threads: &str,
    seed: &str,
    name: &str,
) -> Vec<glam::Vec3> {
    let o = Command::new(env!("CARGO_BIN_EXE_specula"))
        .args([
            "render",
            "-q",
            "--size",
            // 16×12 tiles: runs of neighbouring tiles, then single tiles at each pass's end.
            "256x192",
            "--spp",
            "6",
            "--accel",
            backend.name(),
        ])
        .args(["--threads", threads, "--seed", seed, "-o", name])
        .current_dir(dir)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    specula::film::read_exr(&dir.join(name)).unwrap().2
}

fn same_image_for_any_thread_count(backend: Backend) {
    let dir = common::temp_dir(&format!("determinism-{}", backend.name()));
    let one = render_exr(&dir, backend, "1", "7", "t1.exr");
    let two = render_exr(&dir, backend, "2", "7", "t2.exr");
    assert!(
        one.iter()
            .zip(&two)
            .all(|(a, b)| a.to_array().map(f32::to_bits) == b.to_array().map(f32::to_bits)),
        "threads 1 and 2 differ"
    );
    let bytes1 = std::fs::read(dir.join("t1.exr")).unwrap();
    let bytes2 = std::fs::read(dir.join("t2.exr")).unwrap();
    assert!(bytes1 == bytes2, "the EXR files differ");
    let other = render_exr(&dir, backend, "2", "8", "s8.exr");
    let changed = one.iter().zip(&other).filter(|(a, b)| a != b).count();
    assert!(
        changed > one.len() / 4,
        "a different seed changed only {changed} pixels"
    );
}

/// Degenerate and zero-area triangles, grazing rays along a plane, a metal with k = 0, "glass"
/// of index 1, a dielectric of index 1 inside another: every sample must be finite.
fn provoking_scene_has_no_non_finite_samples(backend: Backend) {
    let dir = common::temp_dir(&format!("nan-{}", backend.name()));
    std::fs::write(
        dir.join("odd.obj"),
        "v 0 0 0\nv 1 0 0\nv 2 0 0\nv 0 1 0\nv 0 1 0\nv 1 1 0\n\
         f 1 2 3\nf 4 5 6\nf 1 1 1\nf 1 2 4\nf 2 6 4\n",
    )
    .unwrap();
    std::fs::write(
        dir.join("odd.mpml"),
        "<MPML><Material name=\"kzero\"><RefractiveIndex color=\"mono\">1.5 0</RefractiveIndex></Material>\
         <Material name=\"vacuumglass\"><RefractiveIndex color=\"mono\">1 0</RefractiveIndex></Material></MPML>",
    )
    .unwrap();
    for mode in ["rgb", "spectral"] {
        let head = common::SceneHead {
            camera: Some(([-3.0, 0.0, 0.5], [3.0, 0.0, 0.5], 60.0)),
            width: 40,
            height: 30,
            spp: 8,
            mode: Some(mode),
            ..common::SceneHead::DEFAULT
        };
        let text = head.scene(
            r#"
[media]
file = "odd.mpml"
[[material]]
name = "metal0"
illum = 11
medium = "kzero"
[[material]]
name = "index1"
illum = 4
ni = 1.0
[[material]]
name = "vacuum"
illum = 12
medium = "vacuumglass"
[[mesh]]
path = "odd.obj"
material = "index1"
[[quad]]   # seen exactly edge-on: grazing rays
corner = [-10, 0, -10]
edge1 = [20, 0, 0]
edge2 = [0, 0, 20]
material = "metal0"
[[sphere]]
center = [1, 0.3, 0.5]
radius = 0.3
material = "metal0"
[[sphere]]
center = [1.5, -0.3, 0.5]
radius = 0.3
material = "vacuum"
[[sphere]]
center = [1.5, -0.3, 0.5]
radius = 0.1
material = "index1"
"#,
        );
        let (out, _) = common::render_toml(&text, &dir, backend);
        assert_eq!(
            out.rays.non_finite, 0,
            "{mode}: non-finite samples were produced"
        );
        assert!(out.film.pixels().iter().all(|p| p.is_finite()));
    }
}

fn nan_in_mpml_is_rejected_at_load(_backend: Backend) {
    let dir = common::temp_dir("nan-mpml");
    std::fs::write(
        dir.join("nan.mpml"),
        "<MPML><Material name=\"bad\"><RefractiveIndex color=\"mono\">NaN 0</RefractiveIndex></Material></MPML>",
    )
    .unwrap();
    let path = dir.join("s.toml");
    let file =
        specula::scene::file::SceneFile::parse("[media]\nfile = \"nan.mpml\"\n", &path).unwrap();
    let err = specula::scene::Scene::build(&file, &dir, &path)
        .unwrap_err()
        .to_string();
    assert!(err.contains("nan.mpml:1:"), "{err}");
}

/// Renders `scene` on `backend`, setting the cancel flag from the progress callback once
/// `after` tile passes have finished (at once if `after` is 0).
fn render_cancelled(
    scene: &specula::scene::Scene,
    backend: Backend,
    after: usize,
) -> specula::integrator::RenderOutput {
    use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
    let cancel = AtomicBool::new(after == 0);
    let finished = AtomicUsize::new(0);
    let progress = |_: u64| {
        if finished.fetch_add(1, Ordering::SeqCst) + 1 >= after {
            cancel.store(true, Ordering::SeqCst);
        }
    };
    common::render_scene_with(scene, backend, &cancel, &progress)
}

/// A grey diffuse sphere on the default white background at 16 spp (two passes of 8), built in
/// temporary folder `name`: 40×36 pixels (3×3 tiles, the last row and column partial).
fn grey_sphere(name: &str) -> specula::scene::Scene {
    grey_sphere_sized(name, 40, 36)
}

/// [`grey_sphere`] at `width`×`height` pixels.
fn grey_sphere_sized(name: &str, width: u32, height: u32) -> specula::scene::Scene {
    let head = common::SceneHead {
        width,
        height,
        spp: 16,
        ..common::SceneHead::DEFAULT
    };
    let text = head.scene(
        "[[material]]\nname = \"grey\"\nkd = [0.5, 0.5, 0.5]\n\
         [[sphere]]\ncenter = [0, 0, 0]\nradius = 1\nmaterial = \"grey\"\n",
    );
    common::build_toml(&text, &common::temp_dir(name))
}

/// A render cancelled part-way keeps exactly the tile passes it finished: every pixel has 0, 8
/// or 16 samples, the render's sample count is their sum, the pixels that got both passes equal
/// the full render's bit for bit, those with none are black and those with one are not. A
/// render cancelled before it starts renders nothing. The grey sphere in 3×3 tiles, cancelled
/// after 12 tile passes, and in 21×13 tiles (taken in runs of neighbours), after 400: both in
/// the second pass.
fn cancelled_render_keeps_finished_passes(backend: Backend) {
    let small = grey_sphere(&format!("cancel-{}", backend.name()));
    check_cancelled_render(&small, backend, 12);
    let large = grey_sphere_sized(&format!("cancel-large-{}", backend.name()), 336, 200);
    check_cancelled_render(&large, backend, 400);
}

fn check_cancelled_render(scene: &specula::scene::Scene, backend: Backend, after: usize) {
    let full = common::render_scene(scene, backend);
    assert!(full.complete && full.film.count.iter().all(|&n| n == 16));

    let none = render_cancelled(scene, backend, 0);
    assert!(!none.complete);
    assert_eq!(none.samples_done, 0);
    assert!(none.film.count.iter().all(|&n| n == 0));
    assert!(none.film.sum.iter().all(|&s| s == glam::DVec3::ZERO));

    let part = render_cancelled(scene, backend, after);
    assert!(!part.complete);
    let counts = &part.film.count;
    assert!(
        counts.iter().all(|&n| [0, 8, 16].contains(&n)),
        "{counts:?}"
    );
    let total: u64 = counts.iter().map(|&n| n as u64).sum();
    assert_eq!(part.samples_done, total);
    let both = counts.iter().filter(|&&n| n == 16).count();
    assert!(
        both > 0 && both < counts.len(),
        "{both} pixels got both passes"
    );
    for (p, &n) in counts.iter().enumerate() {
        let (sum, want) = (part.film.sum[p], full.film.sum[p]);
        match n {
            16 => assert_eq!(
                sum.to_array().map(f64::to_bits),
                want.to_array().map(f64::to_bits)
            ),
            0 => assert_eq!(sum, glam::DVec3::ZERO),
            // The first pass only: on the white background or the grey sphere, never black.
            _ => assert!(sum.min_element() > 0.0, "pixel {p}: {sum}"),
        }
    }
}

/// The per-channel statistics of the variance image are kept only when asked for, and keeping
/// them changes nothing else: the same image, sample counts and luminance statistics bit for
/// bit; without them the film has no variance image. On a grey sphere before a white
/// background every sample has R = G = B, so each channel's variance equals the luminance's
/// (the sphere's rim, partly covered pixels, is where there is variance).
fn variance_statistics_only_when_asked(backend: Backend) {
    let mut scene = grey_sphere(&format!("variance-{}", backend.name()));
    scene.settings.mode = specula::scene::Mode::Rgb;
    assert!(!scene.settings.variance_image, "off unless asked for");
    let without = common::render_scene(&scene, backend);
    scene.settings.variance_image = true;
    let with = common::render_scene(&scene, backend);
    assert!(without.film.variance_image().is_none());
    assert!(without.film.channels.is_empty());
    let bits = |v: &[glam::DVec3]| -> Vec<[u64; 3]> {
        v.iter().map(|p| p.to_array().map(f64::to_bits)).collect()
    };
    assert_eq!(bits(&with.film.sum), bits(&without.film.sum));
    assert_eq!(with.film.count, without.film.count);
    assert_eq!(with.film.luminance, without.film.luminance);
    let variance = with.film.variance_image().expect("kept when asked for");
    assert_eq!(variance.len(), 40 * 36);
    // Grey surfaces under a white background: R = G = B in every sample, so each channel's
    // variance is the luminance's (up to f32 rounding of the weighted sum).
    let mut noisy = 0;
    for (v, l) in variance.iter().zip(&with.film.luminance) {
        let lv = l.variance_of_mean() as f32;
        assert!(
            (v.max_element() - lv).abs() <= 1e-5 * lv.max(1e-6)
                && (v.min_element() - lv).abs() <= 1e-5 * lv.max(1e-6),
            "{v} against {lv}"
        );
        noisy += (lv > 0.0) as usize;
    }
    assert!(noisy > 20, "only {noisy} pixels with any variance");
}

on_each_backend!(
    same_image_for_any_thread_count,
    cancelled_render_keeps_finished_passes,
    variance_statistics_only_when_asked,
    provoking_scene_has_no_non_finite_samples,
    nan_in_mpml_is_rejected_at_load
);
