//! Snell, Fresnel and total internal reflection against closed forms.

use glam::Vec3;
use liquidsim::optics::*;

#[test]
fn normal_incidence_reflectance_is_the_closed_form() {
    for n in [1.0f32, 1.3333, 1.47, 1.5, 2.4] {
        let expected = ((n - 1.0) / (n + 1.0)).powi(2);
        // From air into the medium and from the medium into air: same at normal incidence.
        assert!(
            (fresnel_dielectric(1.0, 1.0 / n) - expected).abs() < 1e-6,
            "n = {n}"
        );
        assert!(
            (fresnel_dielectric(1.0, n) - expected).abs() < 1e-6,
            "n = {n}"
        );
    }
    // Water: 2.04 %: (0.3333 / 2.3333)² = 0.020405.
    assert!((fresnel_dielectric(1.0, 1.0 / 1.3333) - 0.020_405).abs() < 1e-5);
}

#[test]
fn reflectance_at_brewster_is_pure_s_polarised() {
    let n = 1.3333f32;
    let b = brewster_angle(1.0, n);
    // atan(1.3333) = 53.1294°.
    assert!((b.to_degrees() - 53.1294).abs() < 1e-3);
    // At Brewster's angle r_p = 0, so the unpolarised R is half of R_s, with
    // R_s = ((cos_i - n cos_t)/(cos_i + n cos_t))² and θ_t = 90° − θ_B.
    let (ci, ct) = (b.cos(), (std::f32::consts::FRAC_PI_2 - b).cos());
    let rs = ((ci - n * ct) / (ci + n * ct)).powi(2);
    assert!((fresnel_dielectric(ci, 1.0 / n) - 0.5 * rs).abs() < 1e-6);
}

#[test]
fn total_internal_reflection_starts_at_the_critical_angle() {
    let n = 1.3333f32;
    let c = critical_angle(n, 1.0).unwrap();
    assert!((c - (1.0 / n).asin()).abs() < 1e-7);
    assert!((c.to_degrees() - 48.591).abs() < 0.01);
    assert!(critical_angle(1.0, n).is_none());
    let dir = |theta: f32| Vec3::new(theta.sin(), 0.0, theta.cos()); // upward, inside water
    let normal = Vec3::NEG_Z; // facing the ray (the surface normal points down into the water)
    assert!(refract(dir(c - 1e-3), normal, n).is_some());
    assert!(refract(dir(c + 1e-3), normal, n).is_none());
    assert_eq!(fresnel_dielectric((c + 1e-3).cos(), n), 1.0);
    assert!(fresnel_dielectric((c - 1e-2).cos(), n) < 1.0);
    // Grazing exit just below the critical angle: the refracted ray skims the surface.
    let t = refract(dir(c - 1e-4), normal, n).unwrap();
    assert!(t.z.abs() < 0.03 && t.z > 0.0);
}

#[test]
fn refraction_follows_snell_at_many_angles() {
    for n in [1.3281f32, 1.36, 1.468] {
        for deg in [0.0f32, 10.0, 30.0, 45.0, 60.0, 80.0, 89.0] {
            let th = deg.to_radians();
            let i = Vec3::new(th.sin(), 0.0, -th.cos());
            let t = refract(i, Vec3::Z, 1.0 / n).unwrap();
            assert!((t.length() - 1.0).abs() < 1e-6);
            let sin_t = t.x.hypot(t.y);
            assert!((th.sin() - n * sin_t).abs() < 2e-6, "n {n} angle {deg}");
            assert!(t.z < 0.0, "the refracted ray goes on into the liquid");
        }
    }
}

#[test]
fn fresnel_conserves_energy_and_is_reciprocal() {
    // R is the same for the reversed path (Stokes relations): R(θ_i, n1→n2) = R(θ_t, n2→n1).
    let n = 1.47f32;
    for deg in [5.0f32, 25.0, 45.0, 70.0, 85.0] {
        let ti = deg.to_radians();
        let tt = (ti.sin() / n).asin();
        let a = fresnel_dielectric(ti.cos(), 1.0 / n);
        let b = fresnel_dielectric(tt.cos(), n);
        assert!((a - b).abs() < 1e-5, "{deg}: {a} vs {b}");
        assert!((0.0..=1.0).contains(&a));
    }
    // Grazing incidence reflects everything.
    assert!(fresnel_dielectric(1e-6, 1.0 / n) > 0.999);
}

#[test]
fn beer_lambert_is_exponential() {
    assert!((beer_lambert(2.9, 0.1) - (-0.29f32).exp()).abs() < 1e-7);
    assert_eq!(beer_lambert(0.0, 5.0), 1.0);
    // Additivity of optical depth.
    let (a, b) = (beer_lambert(30.0, 0.01), beer_lambert(30.0, 0.02));
    assert!((a * b - beer_lambert(30.0, 0.03)).abs() < 1e-6);
}
