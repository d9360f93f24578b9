use super::*;
use glam::Quat;

const N_BK7: f64 = 1.5167984379;

fn dir_at(theta_deg: f32, azimuth_deg: f32) -> Vec3 {
    let (t, p) = (theta_deg.to_radians(), azimuth_deg.to_radians());
    Vec3::new(t.sin() * p.cos(), t.cos(), t.sin() * p.sin())
}

#[test]
fn obeys_snell_and_is_coplanar() {
    let n = Vec3::Y;
    for &(eta, theta) in &[
        (1.5f32, 30.0f32),
        (1.5, 80.0),
        (1.0 / 1.5, 20.0),
        (1.33, 60.0),
    ] {
        let wi = dir_at(theta, 37.0);
        let wt = refract(wi, n, eta).expect("no TIR expected");
        assert!((wt.length() - 1.0).abs() < 1e-5);
        // Transmitted to the other side.
        assert!(wt.dot(n) < 0.0);
        let sin_i = wi.cross(n).length();
        let sin_t = wt.cross(n).length();
        assert!(
            (sin_i - eta * sin_t).abs() < 1e-5,
            "{sin_i} vs {}",
            eta * sin_t
        );
        // Coplanar with wi and n.
        assert!(wt.dot(wi.cross(n)).abs() < 1e-5);
        // The tangential part keeps its direction (opposite to wi's, which points back).
        let tan_i = wi - wi.dot(n) * n;
        let tan_t = wt - wt.dot(n) * n;
        assert!(tan_i.dot(tan_t) <= 0.0);
    }
}

#[test]
fn normal_incidence_goes_straight_through() {
    let wt = refract(Vec3::Y, Vec3::Y, 1.5).unwrap();
    assert!((wt - Vec3::NEG_Y).length() < 1e-6);
}

#[test]
fn normal_orientation_does_not_matter() {
    let wi = dir_at(40.0, 10.0);
    let a = refract(wi, Vec3::Y, 1.5).unwrap();
    let b = refract(wi, Vec3::NEG_Y, 1.5).unwrap();
    assert!((a - b).length() < 1e-6);
}

#[test]
fn total_internal_reflection_beyond_the_critical_angle() {
    let theta_c = critical_angle(N_BK7, 1.0).unwrap().to_degrees();
    assert!((theta_c - 41.24524211).abs() < 1e-7);
    let eta = (1.0 / N_BK7) as f32;
    assert!(refract(dir_at(41.0, 0.0), Vec3::Y, eta).is_some());
    assert!(refract(dir_at(41.5, 0.0), Vec3::Y, eta).is_none());
    assert!(refract(dir_at(89.0, 0.0), Vec3::Y, eta).is_none());
    assert_eq!(critical_angle(1.0, N_BK7), None);
}

#[test]
fn refraction_is_reversible() {
    let wi = dir_at(50.0, 120.0);
    let wt = refract(wi, Vec3::Y, 1.5).unwrap();
    let back = refract(-wt, Vec3::Y, 1.0 / 1.5).unwrap();
    assert!((back + wi).length() < 1e-5);
}

/// The form for an arriving ray with its cosine known (the path tracer's) is `refract`
/// exactly, TIR included; `cos_transmitted` is the cosine of the result.
#[test]
fn arriving_form_matches_refract() {
    let n = Vec3::new(0.2, 0.9, -0.1).normalize();
    for (theta, azimuth) in [(0.0f32, 0.0f32), (30.0, 37.0), (60.0, 200.0), (85.0, 10.0)] {
        let wi = Quat::from_rotation_arc(Vec3::Y, n) * dir_at(theta, azimuth);
        for eta in [1.5f32, 1.0 / 1.5, 1.33, 1.0] {
            let cos_i = wi.dot(n);
            let t = refract_arriving((-wi).into(), n.into(), cos_i, 1.0 / eta);
            assert_eq!(t.map(Vec3::from), refract(wi, n, eta), "{theta}° {eta}");
            let cos_t = cos_transmitted(cos_i, 1.0 / eta);
            assert_eq!(t.is_none(), cos_t.is_none());
            if let (Some(t), Some(cos_t)) = (t, cos_t) {
                assert!((Vec3::from(t).dot(-n) - cos_t).abs() < 1e-6);
            }
        }
    }
}

#[test]
fn invalid_eta_is_none_not_a_panic() {
    for eta in [0.0, -1.0, f32::NAN, f32::INFINITY] {
        assert_eq!(refract(Vec3::Y, Vec3::Y, eta), None);
    }
}

#[test]
fn brewster_angle_of_bk7() {
    assert!((brewster_angle(1.0, N_BK7).to_degrees() - 56.60379906).abs() < 1e-7);
}

#[test]
fn radiance_scale_direction() {
    // Camera path from air into glass: the radiance inside is seen dimmer.
    assert!((radiance_scale_on_transmission(1.0, 1.5) - 1.0 / 2.25).abs() < 1e-15);
    // Camera path inside glass looking out into air: light entering glass is compressed.
    assert!((radiance_scale_on_transmission(1.5, 1.0) - 2.25).abs() < 1e-15);
    // Entering and leaving the same medium cancels.
    let round =
        radiance_scale_on_transmission(1.0, N_BK7) * radiance_scale_on_transmission(N_BK7, 1.0);
    assert!((round - 1.0).abs() < 1e-15);
}
