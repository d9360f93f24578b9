use glam::Vec3;

use super::*;

const TRI: [Vec3; 3] = [
    Vec3::new(0.0, 0.0, 0.0),
    Vec3::new(1.0, 0.0, 0.0),
    Vec3::new(0.0, 1.0, 0.0),
];
const TRI_IDX: [[u32; 3]; 1] = [[0, 1, 2]];

fn triangle() -> EmbreeAccel {
    EmbreeAccel::build(&[Shape::Triangles {
        positions: &TRI,
        indices: &TRI_IDX,
    }])
    .unwrap()
}

fn down(x: f32, y: f32) -> Ray {
    Ray::new(Vec3::new(x, y, 1.0), Vec3::new(0.0, 0.0, -1.0))
}

fn close(a: f32, b: f32) -> bool {
    (a - b).abs() <= 1e-5 * (1.0 + a.abs().max(b.abs()))
}

/// A small deterministic generator (xorshift64*), so the tests need no extra crate.
struct Rng(u64);
impl Rng {
    fn f32(&mut self) -> f32 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        (self.0.wrapping_mul(0x2545_f491_4f6c_dd1d) >> 40) as f32 / (1u64 << 24) as f32
    }
    fn vec3(&mut self) -> Vec3 {
        Vec3::new(self.f32(), self.f32(), self.f32())
    }
}

#[test]
fn triangle_hit_and_miss() {
    let accel = triangle();
    let hit = accel.intersect(&down(0.25, 0.5)).expect("hit");
    assert_eq!((hit.geom_id, hit.prim_id), (0, 0));
    assert!(
        close(hit.t, 1.0) && close(hit.u, 0.25) && close(hit.v, 0.5),
        "{hit:?}"
    );
    assert_eq!(accel.intersect(&down(0.75, 0.75)), None);
    assert_eq!(accel.intersect(&down(-0.1, 0.5)), None);
    // Pointing away.
    assert_eq!(
        accel.intersect(&Ray::new(Vec3::new(0.25, 0.25, 1.0), Vec3::Z)),
        None
    );
    // `t` is in units of an unnormalised direction.
    let hit = accel
        .intersect(&Ray::new(
            Vec3::new(0.25, 0.25, 1.0),
            Vec3::new(0.0, 0.0, -4.0),
        ))
        .unwrap();
    assert!(close(hit.t, 0.25), "{hit:?}");
}

#[test]
fn tnear_and_tfar_limit_the_hit() {
    let accel = triangle();
    let seg = |tnear, tfar| {
        let r = down(0.25, 0.25);
        Ray::segment(r.origin, r.dir, tnear, tfar)
    };
    assert!(accel.intersect(&seg(0.0, 1.001)).is_some());
    assert!(accel.intersect(&seg(0.0, 0.999)).is_none());
    assert!(accel.intersect(&seg(0.999, f32::INFINITY)).is_some());
    assert!(accel.intersect(&seg(1.001, f32::INFINITY)).is_none());
    assert!(accel.occluded(&seg(0.0, 1.001)));
    assert!(!accel.occluded(&seg(0.0, 0.999)));
    assert!(!accel.occluded(&seg(1.001, f32::INFINITY)));
}

#[test]
fn back_faces_are_hit() {
    let accel = triangle();
    let hit = accel
        .intersect(&Ray::new(Vec3::new(0.25, 0.25, -2.0), Vec3::Z))
        .expect("back face");
    assert!(
        close(hit.t, 2.0) && close(hit.u, 0.25) && close(hit.v, 0.25),
        "{hit:?}"
    );
    assert!(accel.occluded(&Ray::new(Vec3::new(0.25, 0.25, -2.0), Vec3::Z)));
}

#[test]
fn ray_parallel_to_the_triangle_misses() {
    let accel = triangle();
    // In the triangle's plane, through its interior, and just above it.
    assert_eq!(
        accel.intersect(&Ray::new(Vec3::new(-1.0, 0.25, 0.0), Vec3::X)),
        None
    );
    assert_eq!(
        accel.intersect(&Ray::new(Vec3::new(-1.0, 0.25, 1e-3), Vec3::X)),
        None
    );
    assert!(!accel.occluded(&Ray::new(Vec3::new(-1.0, 0.25, 0.0), Vec3::X)));
}

/// Rays through a shared edge or a shared vertex must hit one of the triangles (no cracks):
/// a fan of 8 triangles around the origin, rays aimed at the origin, along the spokes and
/// across random points of them.
#[test]
fn shared_edges_and_vertices_are_watertight() {
    let n = 8;
    let mut positions = vec![Vec3::ZERO];
    positions.extend((0..n).map(|i| {
        let a = i as f32 / n as f32 * std::f32::consts::TAU;
        Vec3::new(a.cos(), a.sin(), 0.0)
    }));
    let indices: Vec<[u32; 3]> = (0..n).map(|i| [0, 1 + i, 1 + (i + 1) % n]).collect();
    for robust in [false, true] {
        let options = Options {
            robust,
            ..Options::DEFAULT
        };
        let accel = EmbreeAccel::build_with(
            &[Shape::Triangles {
                positions: &positions,
                indices: &indices,
            }],
            options,
        )
        .unwrap();
        let origin = Vec3::new(0.1, 0.2, 1.0);
        let hit = accel
            .intersect(&Ray::new(origin, -origin))
            .expect("ray through the shared vertex");
        assert!(close(hit.t, 1.0), "{hit:?}");
        let mut rng = Rng(7);
        for spoke in &positions[1..] {
            for _ in 0..50 {
                let target = *spoke * rng.f32();
                let origin = Vec3::new(rng.f32() - 0.5, rng.f32() - 0.5, 1.0 + rng.f32());
                let ray = Ray::new(origin, target - origin);
                let hit = accel.intersect(&ray);
                assert!(
                    hit.is_some_and(|h| close(h.t, 1.0)),
                    "robust={robust}: {ray:?} -> {hit:?}"
                );
            }
        }
        // The outer vertex of a single triangle (the edge of the mesh) is part of it.
        let hit = accel.intersect(&Ray::new(Vec3::new(1.0, 0.0, 1.0), -Vec3::Z));
        assert!(hit.is_some(), "robust={robust}: boundary vertex");
    }
}

#[test]
fn sphere_from_outside_and_inside() {
    let center = Vec3::new(0.0, 0.0, 5.0);
    let accel = EmbreeAccel::build(&[Shape::Sphere {
        center,
        radius: 1.0,
    }])
    .unwrap();
    let hit = accel
        .intersect(&Ray::new(Vec3::ZERO, Vec3::Z))
        .expect("front side");
    assert_eq!(
        hit,
        Hit {
            t: hit.t,
            geom_id: 0,
            prim_id: 0,
            u: 0.0,
            v: 0.0
        }
    );
    assert!(close(hit.t, 4.0), "{hit:?}");
    assert_eq!(
        accel.intersect(&Ray::new(Vec3::new(0.0, 1.5, 0.0), Vec3::Z)),
        None
    );

    // From the centre: the far side at t = radius, in any direction.
    for dir in [
        Vec3::Z,
        -Vec3::Z,
        Vec3::X,
        Vec3::new(1.0, -2.0, 0.5).normalize(),
    ] {
        let hit = accel
            .intersect(&Ray::new(center, dir))
            .expect("from inside");
        assert!(close(hit.t, 1.0), "{dir}: {hit:?}");
    }
    // Off-centre from inside, and the way a glass sphere continues a refracted ray: from the
    // entry point with a small tnear, the exit point is found.
    let hit = accel
        .intersect(&Ray::new(center + Vec3::new(0.0, 0.5, 0.0), Vec3::Z))
        .unwrap();
    assert!(close(hit.t, 0.75f32.sqrt()), "{hit:?}");
    let entry = Vec3::new(0.0, 0.0, 4.0);
    let hit = accel
        .intersect(&Ray::segment(entry, Vec3::Z, 1e-4, f32::INFINITY))
        .expect("exit point");
    assert!(close(hit.t, 2.0), "{hit:?}");
    assert!(accel.occluded(&Ray::segment(center, Vec3::X, 0.0, 1.001)));
    assert!(!accel.occluded(&Ray::segment(center, Vec3::X, 0.0, 0.999)));
}

#[test]
fn geometry_ids_are_shape_indices() {
    let empty: [Vec3; 0] = [];
    let shapes = [
        Shape::Sphere {
            center: Vec3::new(0.0, 0.0, 10.0),
            radius: 1.0,
        },
        Shape::Triangles {
            positions: &empty,
            indices: &[],
        },
        Shape::Triangles {
            positions: &TRI,
            indices: &TRI_IDX,
        },
    ];
    let accel = EmbreeAccel::build(&shapes).unwrap();
    assert_eq!(
        accel.intersect(&down(0.25, 0.25)).map(|h| h.geom_id),
        Some(2)
    );
    assert_eq!(
        accel
            .intersect(&Ray::new(Vec3::ZERO, Vec3::Z))
            .map(|h| h.geom_id),
        Some(0)
    );
    let empty_scene = EmbreeAccel::build(&[]).unwrap();
    assert_eq!(empty_scene.intersect(&down(0.25, 0.25)), None);
}

#[test]
fn occluded_by_the_nearest_or_any_shape() {
    let shapes = [
        Shape::Triangles {
            positions: &TRI,
            indices: &TRI_IDX,
        },
        Shape::Sphere {
            center: Vec3::new(0.2, 0.2, -3.0),
            radius: 0.5,
        },
    ];
    let accel = EmbreeAccel::build(&shapes).unwrap();
    assert!(accel.occluded(&down(0.25, 0.25)));
    assert!(accel.occluded(&down(0.2, 0.2)));
    assert!(!accel.occluded(&down(0.9, 0.9)));
    assert!(accel.occluded(&Ray::segment(Vec3::new(0.2, 0.2, -1.0), -Vec3::Z, 0.0, 2.0)));
    assert!(!accel.occluded(&Ray::segment(Vec3::new(0.2, 0.2, -1.0), -Vec3::Z, 0.0, 1.0)));
}

/// 100 small random triangles in [-1, 1]^3 and a sphere among them.
fn cloud(rng: &mut Rng) -> EmbreeAccel {
    let positions: Vec<Vec3> = (0..100)
        .flat_map(|_| {
            let c = rng.vec3() * 2.0 - 1.0;
            [(); 3].map(|_| c + (rng.vec3() - 0.5) * 0.6)
        })
        .collect();
    let indices: Vec<[u32; 3]> = (0..100).map(|i| [3 * i, 3 * i + 1, 3 * i + 2]).collect();
    let shapes = [
        Shape::Triangles {
            positions: &positions,
            indices: &indices,
        },
        Shape::Sphere {
            center: Vec3::new(0.3, -0.2, 0.1),
            radius: 0.3,
        },
    ];
    EmbreeAccel::build(&shapes).unwrap()
}

#[test]
fn packets_match_single_rays() {
    let mut rng = Rng(0x5eed);
    let accel = cloud(&mut rng);
    // 501 rays: every packet width ends with a partly filled packet. Coherent rays from a
    // point and incoherent ones with random origins and segments.
    let eye = Vec3::new(0.0, 0.0, -3.0);
    let mut rays: Vec<Ray> = (0..250)
        .map(|_| {
            Ray::new(
                eye,
                rng.vec3() * Vec3::new(2.0, 2.0, 0.0) - Vec3::new(1.0, 1.0, -3.0),
            )
        })
        .collect();
    rays.extend((0..251).map(|_| {
        let (o, d) = (rng.vec3() * 4.0 - 2.0, rng.vec3() - 0.5);
        Ray::segment(o, d, rng.f32(), 1.0 + 5.0 * rng.f32())
    }));
    let single: Vec<Option<Hit>> = rays.iter().map(|r| accel.intersect(r)).collect();
    let hits = single.iter().filter(|h| h.is_some()).count();
    assert!(
        hits > 100 && hits < 450,
        "{hits} hits: rays should both hit and miss"
    );
    assert!(
        single.iter().flatten().any(|h| h.geom_id == 1),
        "no ray hit the sphere"
    );
    let agrees = |what: &str, packed: &[Option<Hit>]| {
        for (i, (s, p)) in single.iter().zip(packed).enumerate() {
            let same = match (s, p) {
                (None, None) => true,
                (Some(s), Some(p)) if (s.geom_id, s.prim_id) == (p.geom_id, p.prim_id) => {
                    close(s.t, p.t) && (s.u - p.u).abs() < 1e-4 && (s.v - p.v).abs() < 1e-4
                }
                // A near tie between two triangles may go either way.
                (Some(s), Some(p)) => close(s.t, p.t),
                _ => false,
            };
            assert!(
                same,
                "{what} ray {i} {:?}: single {s:?}, packet {p:?}",
                rays[i]
            );
        }
    };
    for size in [PacketSize::X4, PacketSize::X8, PacketSize::X16] {
        let mut packed = vec![None; rays.len()];
        accel.intersect_many_with(size, &rays, &mut packed);
        agrees(&format!("{size:?}"), &packed);
    }
    let mut default = vec![None; rays.len()];
    accel.intersect_many(&rays, &mut default);
    assert_eq!(default.iter().filter(|h| h.is_some()).count(), hits);
    // Packets throughout, incoherent rays included (correct, if slower), and a last chunk
    // of 501 mod 16 = 5 rays.
    let mut coherent = vec![None; rays.len()];
    accel.intersect_coherent(&rays, &mut coherent);
    agrees("intersect_coherent", &coherent);
    // Fewer rays than a packet's minimum go one by one.
    let mut few = vec![None; 3];
    accel.intersect_coherent(&rays[..3], &mut few);
    agrees("intersect_coherent, 3 rays", &few);
}

/// Occlusion packets of every width answer as single rays do, and so does `occluded_many`:
/// for cones of rays of every count from 1 to 40 (every partial packet of every width), for
/// segments of them that end just before or just after the first hit or start past it, and
/// for scattered rays.
#[test]
fn occlusion_packets_match_single_rays() {
    let mut rng = Rng(0x0cc1);
    let accel = cloud(&mut rng);
    let eye = Vec3::new(0.1, 0.2, -3.0);
    let flat = Vec3::new(1.0, 1.0, 0.0);
    let mut batches: Vec<Vec<Ray>> = (1..=40)
        .map(|n| {
            let target = (rng.vec3() * 3.0 - 1.5) * flat;
            (0..n)
                .map(|_| Ray::new(eye, target + (rng.vec3() - 0.5) * 0.4 * flat - eye))
                .collect()
        })
        .collect();
    let segments: Vec<Vec<Ray>> = batches[20..]
        .iter()
        .map(|cone| {
            let seg = |r: &Ray, tnear, tfar| Ray::segment(r.origin, r.dir, tnear, tfar);
            cone.iter()
                .filter_map(|r| Some((r, accel.intersect(r)?.t)))
                .flat_map(|(r, t)| {
                    let (before, after) = (t * (1.0 - 1e-3), t * (1.0 + 1e-3));
                    [
                        seg(r, 0.0, before),
                        seg(r, 0.0, after),
                        seg(r, before, after),
                        seg(r, after, f32::INFINITY),
                    ]
                })
                .collect()
        })
        .collect();
    assert!(segments.iter().any(|s| s.len() > 16), "too few hits");
    batches.extend(segments);
    for n in [1, 5, 16, 37] {
        batches.push(
            (0..n)
                .map(|_| {
                    let (o, d) = (rng.vec3() * 4.0 - 2.0, rng.vec3() - 0.5);
                    Ray::segment(o, d, rng.f32(), 1.0 + 5.0 * rng.f32())
                })
                .collect(),
        );
    }
    let (mut rays, mut occluded) = (0, 0);
    for batch in &batches {
        let single: Vec<bool> = batch.iter().map(|r| accel.occluded(r)).collect();
        // From answers that are all wrong, so that a ray left unanswered shows.
        let check = |what: &str, run: &dyn Fn(&mut [bool])| {
            let mut got: Vec<bool> = single.iter().map(|o| !o).collect();
            run(&mut got);
            assert_eq!(got, single, "{what}, {} rays: {batch:?}", batch.len());
        };
        for size in [PacketSize::X4, PacketSize::X8, PacketSize::X16] {
            check(&format!("{size:?}"), &|out| {
                accel.occluded_many_with(size, batch, out)
            });
        }
        check("occluded_many", &|out| accel.occluded_many(batch, out));
        rays += batch.len();
        occluded += single.iter().filter(|&&o| o).count();
    }
    assert!(
        occluded > rays / 5 && occluded < rays * 4 / 5,
        "{occluded} of {rays} rays occluded: they should both hit and miss"
    );
}

#[test]
fn usable_from_several_threads() {
    let accel = triangle();
    std::thread::scope(|s| {
        for _ in 0..2 {
            s.spawn(|| {
                for i in 0..1000 {
                    let x = i as f32 / 1000.0;
                    assert_eq!(
                        accel.intersect(&down(x * 0.5, 0.25)).is_some(),
                        x * 0.5 <= 0.75
                    );
                }
            });
        }
    });
}

#[test]
fn invalid_shapes_are_errors() {
    let nan = [Vec3::ZERO, Vec3::X, Vec3::new(f32::NAN, 1.0, 0.0)];
    let inf = [Vec3::ZERO, Vec3::X, Vec3::new(0.0, f32::INFINITY, 0.0)];
    for positions in [&nan, &inf] {
        let err = EmbreeAccel::build(&[Shape::Triangles {
            positions,
            indices: &TRI_IDX,
        }])
        .err()
        .expect("non-finite vertex");
        assert!(err.to_string().contains("vertex 2 is not finite"), "{err}");
    }
    let err = EmbreeAccel::build(&[Shape::Triangles {
        positions: &TRI,
        indices: &[[0, 1, 3]],
    }])
    .err()
    .expect("index out of range");
    assert!(err.to_string().contains("shape 0: triangle 0"), "{err}");
    let no_vertices = Shape::Triangles {
        positions: &[],
        indices: &TRI_IDX,
    };
    assert!(EmbreeAccel::build(&[no_vertices]).is_err());
    for (center, radius) in [
        (Vec3::ZERO, 0.0),
        (Vec3::ZERO, -1.0),
        (Vec3::ZERO, f32::NAN),
        (Vec3::splat(f32::INFINITY), 1.0),
    ] {
        let err = EmbreeAccel::build(&[Shape::Sphere { center, radius }])
            .err()
            .expect("bad sphere");
        assert!(err.to_string().contains("sphere"), "{err}");
    }
}

#[test]
fn errors_reported_by_embree_become_errors() {
    let device = Device::new().unwrap();
    device.check("a fresh device").unwrap();
    // An unknown property is an invalid argument, reported through the error callback.
    device.property(0x7fff_0000);
    let err = device.check("querying").unwrap_err();
    assert!(
        matches!(&err, crate::Error::Embree(msg) if msg.starts_with("querying: invalid argument")),
        "{err}"
    );
    device.check("after the error was taken").unwrap();
}

#[test]
fn version_names_the_library() {
    let v = version();
    println!("{v}");
    let major = if cfg!(embree4) {
        "Embree 4."
    } else {
        "Embree 3."
    };
    assert!(v.starts_with(major), "{v}");
    assert!(v.contains("ISA not reported"), "{v}");
}
