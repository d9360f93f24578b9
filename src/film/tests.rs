use super::*;

#[test]
fn srgb_transfer_endpoints_and_knee() {
    assert_eq!(srgb_encode(0.0), 0.0);
    assert!((srgb_encode(1.0) - 1.0).abs() < 1e-6);
    // Continuity at the knee.
    let k = 0.003_130_8f32;
    assert!((12.92 * k - (1.055 * k.powf(1.0 / 2.4) - 0.055)).abs() < 1e-5);
    assert_eq!(
        to_srgb8(&[Vec3::new(0.5, 2.0, f32::NAN)], PngOptions::default()),
        vec![188, 255, 0]
    );
}

#[test]
fn welford3_matches_two_pass_variance_and_merges() {
    let xs: Vec<glam::DVec3> = (0..50)
        .map(|i| {
            let t = i as f64;
            glam::DVec3::new(t.sin(), 0.1 * t, (t * 0.3).cos() + 5.0)
        })
        .collect();
    let mut all = Welford3::default();
    let (mut a, mut b) = (Welford3::default(), Welford3::default());
    for (i, x) in xs.iter().enumerate() {
        all.add(*x);
        if i < 20 {
            a.add(*x)
        } else {
            b.add(*x)
        }
    }
    a.merge(&b);
    let n = xs.len() as f64;
    let mean = xs.iter().copied().sum::<glam::DVec3>() / n;
    let var = xs
        .iter()
        .map(|x| (*x - mean) * (*x - mean))
        .sum::<glam::DVec3>()
        / (n - 1.0)
        / n;
    // Shifted sums per run of 8 (the render's passes), merged: the same statistics.
    let mut runs = Welford3::default();
    for chunk in xs.chunks(8) {
        let mut sums = ShiftedSums::default();
        for x in chunk {
            sums.add(*x);
        }
        runs.merge(&sums.stats());
    }
    for w in [all, a, runs] {
        assert_eq!(w.n, 50);
        assert!((w.variance_of_mean() - var).abs().max_element() < 1e-12);
    }
    // Large equal samples: exactly zero variance, no cancellation.
    let mut same = ShiftedSums::default();
    for _ in 0..8 {
        same.add(1e6 + 0.1);
    }
    assert_eq!(same.stats().m2, 0.0);
    assert_eq!(same.stats().mean, 1e6 + 0.1);
    assert_eq!(ShiftedSums::<f64>::default().stats(), Welford::default());
}

/// The render loop's per-pass runs in f32 lanes (R, G, B, luminance), merged in f64, give
/// the luminance's and the channels' mean and variance of the mean as a two-pass f64
/// computation does (to f32 precision), on HDR-like samples: a bright mean with small
/// spread, and a spread over three decades.
#[test]
fn four_lane_runs_match_two_pass_statistics() {
    for (offset, scale) in [(1000.0f32, 0.5f32), (0.0, 2000.0)] {
        let xs: Vec<Vec3> = (0..64)
            .map(|i| {
                let t = i as f32;
                let u = |f: f32| 0.5 + 0.5 * (f * t).sin();
                Vec3::new(u(1.3), u(0.7), u(2.9).powi(3)) * scale + Vec3::splat(offset)
            })
            .collect();
        let lum = |x: Vec3| x.dot(Vec3::new(0.2126, 0.7152, 0.0722));
        let (mut l, mut c) = (Welford::default(), Welford3::default());
        for chunk in xs.chunks(8) {
            let mut sums = ShiftedSums::default();
            for x in chunk {
                sums.add(glam::Vec4::from((*x, lum(*x))));
            }
            let (sl, sc) = (sums.stats_luminance(), sums.stats_channels());
            l.merge(&sl);
            c.merge(&sc);
        }
        let n = xs.len() as f64;
        let wide: Vec<glam::DVec3> = xs.iter().map(|x| x.as_dvec3()).collect();
        let mean = wide.iter().copied().sum::<glam::DVec3>() / n;
        let var = wide
            .iter()
            .map(|x| (*x - mean) * (*x - mean))
            .sum::<glam::DVec3>()
            / ((n - 1.0) * n);
        let lums: Vec<f64> = xs.iter().map(|x| lum(*x) as f64).collect();
        let lmean = lums.iter().sum::<f64>() / n;
        let lvar = lums.iter().map(|x| (x - lmean) * (x - lmean)).sum::<f64>() / ((n - 1.0) * n);
        let close = |a: f64, b: f64| (a - b).abs() <= 2e-5 * b.abs().max(1e-6);
        assert_eq!((l.n, c.n), (64, 64));
        assert!(
            close(l.mean, lmean) && close(l.variance_of_mean(), lvar),
            "{l:?} {lvar}"
        );
        for k in 0..3 {
            assert!(close(c.mean[k], mean[k]), "{k}: {} {}", c.mean[k], mean[k]);
            let v = c.variance_of_mean()[k];
            assert!(close(v, var[k]), "{k}: {v} {}", var[k]);
        }
    }
}

/// The same pixels give the same file, byte for byte: an image of many tiles, whose
/// compression takes different times (noise and flat areas), written several times.
#[test]
fn exr_files_are_reproducible() {
    let dir = std::env::temp_dir().join(format!("specula-film-rep-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let (w, h) = (640u32, 384u32);
    let mut rng = crate::rng::Rng::new(5, 0);
    let px: Vec<Vec3> = (0..w * h)
        .map(|i| {
            if (i / w / 64 + i % w / 64) % 2 == 0 {
                Vec3::splat(0.25)
            } else {
                Vec3::new(rng.uniform(), rng.uniform(), rng.uniform())
            }
        })
        .collect();
    let bytes: Vec<Vec<u8>> = (0..4)
        .map(|k| {
            let path = dir.join(format!("{k}.exr"));
            write_image(&path, w, h, &px, PngOptions::default()).unwrap();
            std::fs::read(&path).unwrap()
        })
        .collect();
    assert!(bytes.iter().all(|b| *b == bytes[0]));
    let meta = exr::meta::MetaData::read_from_file(dir.join("0.exr"), false).unwrap();
    assert_eq!(
        meta.headers[0].line_order,
        exr::meta::attribute::LineOrder::Increasing
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn exr_round_trip_and_atomic_write() {
    let dir = std::env::temp_dir().join(format!("specula-film-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("a.exr");
    let px: Vec<Vec3> = (0..6).map(|i| Vec3::new(i as f32, 0.5, -1.0)).collect();
    write_image(&path, 3, 2, &px, PngOptions::default()).unwrap();
    let (w, h, back) = read_exr(&path).unwrap();
    assert_eq!((w, h), (3, 2));
    assert_eq!(back, px);
    // Only the final file remains.
    let names: Vec<_> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().file_name())
        .collect();
    assert_eq!(names.len(), 1);
    // A failing write leaves nothing.
    let bad = dir.join("missing-folder").join("b.png");
    assert!(write_image(&bad, 3, 2, &px, PngOptions::default()).is_err());
    assert!(Format::from_path(Path::new("x.jpg")).is_err());
    std::fs::remove_dir_all(&dir).unwrap();
}
