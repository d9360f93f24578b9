use super::suite::*;
use super::*;
use glam::Vec3;
use specula::camera::{Camera, AUTO_FOV_DEG};

/// An octahedron: 8 triangles around the origin.
fn octahedron() -> Mesh {
    let p = vec![
        Vec3::X,
        Vec3::NEG_X,
        Vec3::Y,
        Vec3::NEG_Y,
        Vec3::Z,
        Vec3::NEG_Z,
    ];
    let i = vec![
        [0, 2, 4],
        [2, 1, 4],
        [1, 3, 4],
        [3, 0, 4],
        [2, 0, 5],
        [1, 2, 5],
        [3, 1, 5],
        [0, 3, 5],
    ];
    Mesh::new("octahedron", p, i)
}

#[test]
fn subdivision_shares_midpoints_and_keeps_the_area() {
    let m = octahedron();
    let area = |m: &Mesh| -> f32 {
        m.indices
            .iter()
            .map(|t| {
                let [a, b, c] = t.map(|i| m.positions[i as usize]);
                0.5 * (b - a).cross(c - a).length()
            })
            .sum()
    };
    let s = m.clone().subdivided(2);
    assert_eq!(s.triangles(), 8 * 16);
    // A closed mesh: V − E + F = 2 with E = 3F/2.
    assert_eq!(s.positions.len() as i64 - 3 * 128 / 2 + 128, 2);
    assert!((area(&s) - area(&m)).abs() < 1e-4);
    assert_eq!(s.name, "octahedron_x16");
}

#[test]
fn camera_rays_cover_every_pixel_once_in_square_blocks() {
    let b = octahedron().bounds();
    let (w, h) = (40, 24);
    let rays = camera_rays(&b, w, h);
    assert_eq!(rays.len(), (w * h) as usize);
    let gen = Camera::auto(&b, AUTO_FOV_DEG, w as f32 / h as f32).rays(w, h);
    let mut seen = std::collections::HashSet::new();
    for y in 0..h {
        for x in 0..w {
            let r = gen.ray(x as f32 + 0.5, y as f32 + 0.5);
            seen.insert(r.dir.to_array().map(f32::to_bits));
        }
    }
    for r in &rays {
        assert!(seen.remove(&r.dir.to_array().map(f32::to_bits)));
    }
    assert!(seen.is_empty());
    // The first 16 rays are the top-left 4 × 4 block.
    let first: Vec<(u32, u32)> = (0..16).map(morton_xy).collect();
    assert!(first.iter().all(|&(x, y)| x < 4 && y < 4));
}

#[test]
fn random_sets_are_deterministic_and_start_where_documented() {
    let b = octahedron().bounds();
    let a = incoherent_rays(&b, 100, 1);
    assert_eq!(a, incoherent_rays(&b, 100, 1));
    for r in &a {
        assert!(((r.origin - b.center()).length() - b.radius()).abs() < 1e-4);
        assert!((r.dir.length() - 1.0).abs() < 1e-5);
    }
}

#[test]
fn run_produces_a_table_and_a_chart() {
    let mesh = octahedron().subdivided(1);
    let config = Config {
        kinds: RayKind::ALL.to_vec(),
        threads: vec![1, 2],
        reps: 1,
        size: 32,
        packets: true,
    };
    let report = run(&[mesh], &config, &mut |_| {}).unwrap();
    let per_thread_count: usize = RayKind::ALL
        .iter()
        .map(|&k| Variant::for_kind(k, true).len())
        .sum();
    assert_eq!(report.rows.len(), 2 * per_thread_count);
    // All variants agree on the number of hits of each ray set (up to rays through edges).
    for r in &report.rows {
        let first = report
            .rows
            .iter()
            .find(|x| x.kind == r.kind && x.threads == r.threads)
            .unwrap();
        let diff = r.hits.abs_diff(first.hits) as f64;
        assert!(
            diff <= 0.01 * first.hits as f64,
            "{} {:?}",
            r.variant,
            r.kind
        );
        assert!(r.hits > 0);
    }
    let table = report.table();
    assert!(table.contains("| octahedron_x4 | camera 1024 | 1 | obvhs cwbvh |"));
    assert!(table.contains("× embree"));
    let dir = tempfile::tempdir().unwrap();
    let png = dir.path().join("bench.png");
    report.write_chart(&png).unwrap();
    let img = image::open(&png).unwrap().to_rgb8();
    assert!(img.width() >= 520 && img.height() > 300);
}

#[test]
fn rtc_input_has_the_documented_size() {
    let m = octahedron();
    let rays = camera_rays(&m.bounds(), 4, 4);
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("r.bin");
    write_rtc_input(&p, &m, &rays).unwrap();
    let b = std::fs::read(&p).unwrap();
    assert_eq!(&b[..8], b"SPECRAYS");
    assert_eq!(b.len(), 24 + 12 * 6 + 12 * 8 + 32 * 16);
}
