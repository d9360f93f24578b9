//! Shadow-ray waves: `occluded_many` answers each ray of a batch as `occluded` does, on every
//! backend, whether the batch is traced as packets (coherent rays) or ray by ray.

mod common;

use glam::Vec3;
use specula::accel::{coherent, Accel, Backend, Ray, Shape};
use specula::rng::Rng;

/// 100 small random triangles in [-1, 1]³ and a sphere among them.
fn cloud(backend: Backend) -> Accel {
    let mut rng = Rng::new(0x0cc1, 0);
    let mut point = || Vec3::new(rng.uniform(), rng.uniform(), rng.uniform());
    let positions: Vec<Vec3> = (0..100)
        .flat_map(|_| {
            let c = point() * 2.0 - 1.0;
            [(); 3].map(|_| c + (point() - 0.5) * 0.6)
        })
        .collect();
    let indices: Vec<[u32; 3]> = (0..100).map(|i| [3 * i, 3 * i + 1, 3 * i + 2]).collect();
    Accel::build(
        backend,
        &[
            Shape::Triangles {
                positions: &positions,
                indices: &indices,
            },
            Shape::Sphere {
                center: Vec3::new(0.3, -0.2, 0.1),
                radius: 0.3,
            },
        ],
    )
    .unwrap()
}

const EYE: Vec3 = Vec3::new(0.1, 0.2, -3.0);

/// `n` rays from [`EYE`] in a narrow cone about a random point of the cloud's middle plane.
fn cone(rng: &mut Rng, n: usize) -> Vec<Ray> {
    let target = Vec3::new(rng.uniform() * 3.0 - 1.5, rng.uniform() * 3.0 - 1.5, 0.0);
    (0..n)
        .map(|_| {
            let jitter = Vec3::new(rng.uniform() - 0.5, rng.uniform() - 0.5, 0.0) * 0.4;
            Ray::new(EYE, target + jitter - EYE)
        })
        .collect()
}

/// `occluded_many`'s answers, from a start that is wrong for every ray (so that a ray left
/// unanswered shows).
fn many(accel: &Accel, rays: &[Ray]) -> Vec<bool> {
    let mut out: Vec<bool> = rays.iter().map(|r| !accel.occluded(r)).collect();
    accel.occluded_many(rays, &mut out);
    out
}

fn agrees(accel: &Accel, rays: &[Ray], what: &str) -> usize {
    let single: Vec<bool> = rays.iter().map(|r| accel.occluded(r)).collect();
    let got = many(accel, rays);
    for (i, (s, g)) in single.iter().zip(&got).enumerate() {
        assert_eq!(s, g, "{what}, ray {i} of {}: {:?}", rays.len(), rays[i]);
    }
    single.iter().filter(|&&o| o).count()
}

/// Batches of every width from 1 to 40 (every packet width and every partial packet) of rays
/// in a narrow cone: packets wherever there are enough rays.
fn coherent_batches_agree_with_single_rays(backend: Backend) {
    let accel = cloud(backend);
    let mut rng = Rng::new(1, 0);
    accel.occluded_many(&[], &mut []);
    let (mut rays, mut occluded) = (0, 0);
    for n in 1..=40 {
        for _ in 0..4 {
            let batch = cone(&mut rng, n);
            assert_eq!(coherent(&batch), n >= specula::accel::COHERENT_MIN_RAYS);
            occluded += agrees(&accel, &batch, &format!("cone of {n}"));
            rays += n;
        }
    }
    assert!(
        occluded > rays / 5 && occluded < rays * 4 / 5,
        "{occluded} of {rays} rays occluded: they should both hit and miss"
    );
}

/// Rays from random points in random directions, with random segments: no packets.
fn incoherent_batches_agree_with_single_rays(backend: Backend) {
    let accel = cloud(backend);
    let mut rng = Rng::new(2, 0);
    let mut point = || Vec3::new(rng.uniform(), rng.uniform(), rng.uniform());
    let (mut rays, mut occluded) = (0, 0);
    for n in [1, 3, 4, 7, 16, 17, 40] {
        for _ in 0..8 {
            let batch: Vec<Ray> = (0..n)
                .map(|_| {
                    let (o, d, s) = (point() * 4.0 - 2.0, point() - 0.5, point());
                    Ray::segment(o, d, s.x, 1.0 + 5.0 * s.y)
                })
                .collect();
            if n >= 16 {
                assert!(!coherent(&batch));
            }
            occluded += agrees(&accel, &batch, &format!("{n} scattered rays"));
            rays += n;
        }
    }
    assert!(
        occluded > 0 && occluded < rays,
        "{occluded} of {rays} occluded"
    );
}

/// Segments ending just before and just after each cone ray's first blocker, and starting
/// past it (`tnear` > 0), mixed in one coherent batch so that a packet holds them all.
fn segments_stop_before_and_after_the_blocker(backend: Backend) {
    let accel = cloud(backend);
    let mut rng = Rng::new(3, 0);
    let mut checked = 0;
    for n in [4, 9, 16, 23] {
        for _ in 0..6 {
            let mut batch = Vec::new();
            let mut expected = Vec::new();
            for ray in cone(&mut rng, n) {
                let Some(hit) = accel.intersect(&ray) else {
                    continue;
                };
                let (before, after) = (hit.t * (1.0 - 1e-3), hit.t * (1.0 + 1e-3));
                let seg = |tnear, tfar| Ray::segment(ray.origin, ray.dir, tnear, tfar);
                // Before the blocker: nothing. Just past it: the blocker. Around it, from
                // tnear > 0: the blocker. From past it on: whatever lies behind.
                for (r, e) in [
                    (seg(0.0, before), Some(false)),
                    (seg(0.0, after), Some(true)),
                    (seg(before, after), Some(true)),
                    (seg(after, f32::INFINITY), None),
                ] {
                    batch.push(r);
                    expected.push(e);
                }
            }
            if batch.len() < specula::accel::COHERENT_MIN_RAYS {
                continue;
            }
            assert!(coherent(&batch));
            agrees(&accel, &batch, "segments");
            for (i, (got, e)) in many(&accel, &batch).into_iter().zip(&expected).enumerate() {
                if let Some(e) = e {
                    assert_eq!(got, *e, "segment {i}: {:?}", batch[i]);
                    checked += 1;
                }
            }
        }
    }
    assert!(checked > 100, "only {checked} segments checked");
}

on_each_backend!(
    coherent_batches_agree_with_single_rays,
    incoherent_batches_agree_with_single_rays,
    segments_stop_before_and_after_the_blocker,
);
