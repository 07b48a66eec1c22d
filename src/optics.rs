//! Geometric optics at smooth interfaces: reflection, Snell refraction with total internal
//! reflection, the exact unpolarised Fresnel reflectance of a dielectric, and Beer–Lambert
//! absorption. Mirrored one-to-one by `shaders/optics.wgsl` (GPU backend).
//!
//! Conventions: directions are unit vectors; `i` points *towards* the surface (the travel
//! direction), `n` is the unit normal on the side the ray comes from (`n · i < 0`).

use glam::Vec3;

/// Mirror reflection of travel direction `i` about normal `n`.
pub fn reflect(i: Vec3, n: Vec3) -> Vec3 {
    i - 2.0 * i.dot(n) * n
}

/// Refracts travel direction `i` at normal `n` (facing the incoming side) with relative index
/// `eta = n_incident / n_transmitted`. Returns `None` on total internal reflection.
pub fn refract(i: Vec3, n: Vec3, eta: f32) -> Option<Vec3> {
    let cos_i = -n.dot(i);
    let sin2_t = eta * eta * (1.0 - cos_i * cos_i).max(0.0);
    if sin2_t >= 1.0 {
        return None;
    }
    let cos_t = (1.0 - sin2_t).sqrt();
    Some((eta * i + (eta * cos_i - cos_t) * n).normalize())
}

/// Exact Fresnel reflectance for unpolarised light at a dielectric interface.
///
/// `cos_i` is the cosine of the incidence angle (≥ 0), `eta = n_incident / n_transmitted`.
/// Returns 1 under total internal reflection.
pub fn fresnel_dielectric(cos_i: f32, eta: f32) -> f32 {
    let cos_i = cos_i.clamp(0.0, 1.0);
    let sin2_t = eta * eta * (1.0 - cos_i * cos_i);
    if sin2_t >= 1.0 {
        return 1.0;
    }
    let cos_t = (1.0 - sin2_t).sqrt();
    // r_s and r_p with n_i/n_t = eta: r_s = (η cos_i − cos_t)/(η cos_i + cos_t),
    // r_p = (cos_i − η cos_t)/(cos_i + η cos_t).
    let rs = (eta * cos_i - cos_t) / (eta * cos_i + cos_t);
    let rp = (cos_i - eta * cos_t) / (cos_i + eta * cos_t);
    0.5 * (rs * rs + rp * rp)
}

/// Critical angle for total internal reflection going from index `n_inside` to `n_outside`
/// (radians); `None` if `n_inside <= n_outside`.
pub fn critical_angle(n_inside: f32, n_outside: f32) -> Option<f32> {
    (n_inside > n_outside).then(|| (n_outside / n_inside).asin())
}

/// Brewster's angle from medium `n1` into `n2` (radians): p-polarised reflectance vanishes.
pub fn brewster_angle(n1: f32, n2: f32) -> f32 {
    (n2 / n1).atan()
}

/// Beer–Lambert transmittance over `distance_m` metres with absorption coefficient
/// `sigma_a_per_m` (1/m).
pub fn beer_lambert(sigma_a_per_m: f32, distance_m: f32) -> f32 {
    (-sigma_a_per_m * distance_m).exp()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn refraction_obeys_snell_and_reverses() {
        let n = Vec3::Z;
        let theta: f32 = 0.6;
        let i = Vec3::new(theta.sin(), 0.0, -theta.cos());
        let t = refract(i, n, 1.0 / 1.333).unwrap();
        let sin_t = (t.x * t.x + t.y * t.y).sqrt();
        assert!((theta.sin() - 1.333 * sin_t).abs() < 1e-6);
        // Light path reversibility: refracting back from inside recovers the incident direction.
        let back = refract(-t, -n, 1.333).unwrap();
        assert!((back + i).length() < 1e-6);
    }
}
