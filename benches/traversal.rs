//! Criterion benches of the traversal backends.
//!
//! ```text
//! cargo bench --bench traversal                    # everything (about 15 minutes)
//! cargo bench --bench traversal -- bunny00-camera  # one mesh and ray set (a regex)
//! RUSTFLAGS="-C target-cpu=native" cargo bench --bench traversal   # obvhs with AVX-512
//! ```
//! Meshes: elephant, bunny00, refined_elephant, armadillo, ChineseDragon-10kv from
//! `models/assets` (`scripts/setup.sh --no-apt`; missing ones are skipped with a message) and
//! refined_elephant subdivided twice at bench time (1→4 midpoint splits, 1,422,848 triangles,
//! [`crate::bench::subdivide`]).
//!
//! Groups, per mesh `M`:
//! - `M-build`: building Embree (build quality Medium, not robust: `Options::DEFAULT`; and
//!   `embree high`, build quality High, the one that adds spatial splits) and obvhs BVH2 and
//!   CWBVH (`BUILD_PARAMS`, obvhs' medium preset); throughput in triangles. Both builders use
//!   all cores (Embree through TBB, obvhs through rayon).
//! - `M-camera`: closest hits of the 1024² camera rays of [`crate::bench::camera_rays`]:
//!   Embree single rays, Embree packets of 4/8/16, obvhs BVH2 and CWBVH.
//! - `M-incoherent`: closest hits of 1024² rays from [`crate::bench::incoherent_rays`]
//!   (origins uniform on the bounding sphere, aimed at points uniform in the bounding box).
//! - `M-shadow`: occlusion of the shadow rays of [`crate::bench::shadow_rays`] (from the
//!   camera hits towards the bounding sphere).
//!
//! Traversal is measured on one thread (the benchmark thread, no rayon); throughput is in rays
//! ("elem/s" = rays/s). `specula bench` measures 1 and more threads.

// The ray sets and the timing of `specula bench`, which is part of the program, not the library.
#[allow(dead_code)]
#[path = "../src/cli/bench/suite.rs"]
mod bench;
use crate::bench::{Accels, Mesh, Out, RayKind, Variant};
use criterion::{criterion_group, criterion_main, Criterion, Throughput};
use specula::accel::bvh::{BvhAccel, BvhLayout};
#[cfg(feature = "embree")]
use specula::accel::embree::{BuildQuality, EmbreeAccel, Options};
use std::hint::black_box;
use std::path::Path;
use std::time::Duration;

/// The suite's mesh names ("refined_elephant_x16" for the subdivided one).
fn suite_name(name: &str, sub: u32) -> String {
    if sub == 0 {
        name.to_string()
    } else {
        format!("{name}_x{}", 4u64.pow(sub))
    }
}

/// Whether the mesh can be skipped without loading it: the command line has a filter that
/// names other meshes of the suite but not this one (criterion would skip its benches, but
/// building the backends and ray sets costs time).
fn filtered_out(name: &str) -> bool {
    let Some(filter) = std::env::args().skip(1).find(|a| !a.starts_with('-')) else {
        return false;
    };
    let names_some = bench::SUITE
        .iter()
        .any(|&(n, s)| filter.contains(&suite_name(n, s)));
    names_some && !filter.contains(name)
}

fn meshes() -> Vec<Mesh> {
    let assets = Path::new(env!("CARGO_MANIFEST_DIR")).join("models/assets");
    let mut out = Vec::new();
    for (name, sub) in bench::SUITE {
        if filtered_out(&suite_name(name, sub)) {
            continue;
        }
        let path = assets.join(format!("{name}.off"));
        if !path.exists() {
            eprintln!(
                "traversal: {} missing (scripts/setup.sh --no-apt fetches it): skipped",
                path.display()
            );
            continue;
        }
        match Mesh::load(&path, sub) {
            Ok(m) => out.push(m),
            Err(e) => eprintln!("traversal: {e}: skipped"),
        }
    }
    out
}

fn traversal(c: &mut Criterion) {
    eprintln!("traversal: {}", bench::machine());
    eprintln!("traversal: {}", bench::settings());
    for mesh in meshes() {
        let shapes = [mesh.shape()];
        let mut g = c.benchmark_group(format!("{}-build", mesh.name));
        g.sample_size(10)
            .warm_up_time(Duration::from_secs(1))
            .measurement_time(Duration::from_secs(5))
            .throughput(Throughput::Elements(mesh.triangles() as u64));
        #[cfg(feature = "embree")]
        g.bench_function("embree", |b| {
            b.iter(|| EmbreeAccel::build_with(black_box(&shapes), Options::DEFAULT).unwrap())
        });
        #[cfg(feature = "embree")]
        g.bench_function("embree high", |b| {
            let high = Options {
                quality: BuildQuality::High,
                ..Options::DEFAULT
            };
            b.iter(|| EmbreeAccel::build_with(black_box(&shapes), high).unwrap())
        });
        for (label, layout) in [
            ("obvhs bvh2", BvhLayout::Bvh2),
            ("obvhs cwbvh", BvhLayout::Cwbvh),
        ] {
            g.bench_function(label, |b| {
                b.iter(|| BvhAccel::build_with_layout(black_box(&shapes), layout).unwrap())
            });
        }
        g.finish();

        let accels = Accels::build(&mesh).expect("building the backends");
        let bounds = mesh.bounds();
        for kind in RayKind::ALL {
            let rays = bench::ray_set(&accels, &bounds, kind, bench::SIZE);
            let mut g = c.benchmark_group(format!("{}-{}", mesh.name, kind.name()));
            g.sample_size(10)
                .warm_up_time(Duration::from_secs(1))
                .measurement_time(Duration::from_secs(4))
                .throughput(Throughput::Elements(rays.len() as u64));
            for variant in Variant::for_kind(kind, true) {
                let mut out = Out::for_kind(kind, rays.len());
                g.bench_function(variant.label(), |b| {
                    b.iter(|| accels.trace(kind, variant, black_box(&rays), &mut out))
                });
            }
            g.finish();
        }
    }
}

criterion_group! {
    name = benches;
    config = Criterion::default();
    targets = traversal
}
criterion_main!(benches);
