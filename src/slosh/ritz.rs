//! Sloshing modes of any axisymmetric container by Rayleigh–Ritz on the liquid's meridian domain.
//!
//! The velocity potential of azimuthal order m is φ = ψ(r, z) cos mθ, harmonic in the liquid, with
//! no flow through the wetted wall and ∂φ/∂z = κ φ on the free surface (κ = ω²/g). κ is the
//! stationary value of the Rayleigh quotient
//!
//! ```text
//! κ = ∫_V |∇φ|² dV / ∫_S φ² dS,
//! ```
//!
//! in which the wall condition is natural: any trial space of functions works, and harmonic ones
//! converge fastest. The trial space here is the regular solid harmonics ρ^l P_l^m(cos ϑ) about
//! the centre of the free surface (polynomials in r and z, harmonic by construction), l = m … m +
//! N − 1. Both integrals are taken by Gauss–Legendre quadrature over the meridian (r from the axis
//! to the wall, composite in z), the generalised eigenproblem A c = κ B c is solved through the
//! Cholesky factor of A (B is singular: odd l − m vanish on the surface), and λ = κ·R_s = ω² R_s/g
//! is returned with R_s the free-surface radius. Exact cases (tests): cylinder at h = R,
//! λ = 1.75080; 45° cone, λ = 1; half-full hemisphere, λ ≈ 1.5602 (McIver 1989).

use nalgebra::{DMatrix, SymmetricEigen};

/// Sloshing eigenvalues of one azimuthal order.
#[derive(Clone, Debug, PartialEq)]
pub struct RitzModes {
    /// Azimuthal order m.
    pub m: u32,
    /// Free-surface radius R_s, metres.
    pub surface_radius_m: f64,
    /// λ = ω² R_s / g, ascending.
    pub lambdas: Vec<f64>,
    /// Per mode, the coefficients of its potential in the solid harmonics (lengths in units of
    /// R_s), scaled so that the surface shape is 1 at the wall.
    pub coefficients: Vec<Vec<f64>>,
}

impl RitzModes {
    /// Angular frequency ω of mode `i` (0 = fundamental), rad/s.
    pub fn omega(&self, i: usize) -> f64 {
        (self.lambdas[i] * super::G / self.surface_radius_m).sqrt()
    }

    /// Surface elevation shape of mode `i` at radius `r_m` (times cos mθ): ψ_i(r, 0), 1 at the
    /// wall (the elevation η = ∂φ/∂z / … is κ φ on the surface, so it has the potential's shape).
    pub fn shape(&self, i: usize, r_m: f64) -> f64 {
        let c = &self.coefficients[i];
        let mut v = vec![(0.0, 0.0, 0.0); c.len()];
        solid_harmonics(self.m, r_m / self.surface_radius_m, 0.0, &mut v);
        c.iter().zip(&v).map(|(c, v)| c * v.0).sum()
    }

    /// Participation factor Γ_i of mode `i` in a lateral acceleration (m = 1 only): the
    /// coefficient of ψ_i in the expansion of r over the surface, times κ_i = λ_i / R_s, so that
    /// ẍ_i + ω_i² x_i = −Γ_i a(t) for the wall elevation x_i (a cylinder gives
    /// 2 ξ tanh(ξ h/R)/(ξ² − 1)).
    pub fn participation(&self, i: usize) -> f64 {
        let (x, w) = gauss_legendre(48);
        let (mut num, mut den) = (0.0, 0.0);
        for (xj, wj) in x.iter().zip(&w) {
            let r = 0.5 * (1.0 + xj) * self.surface_radius_m;
            let psi = self.shape(i, r);
            num += wj * r * psi * r;
            den += wj * psi * psi * r;
        }
        self.lambdas[i] / self.surface_radius_m * num / den
    }
}

/// Solves for the modes of order `m ≥ 1` of liquid `depth_m` deep in a container whose inner wall
/// has radius `radius_at(z)` at height z above the lowest wetted point (z ∈ [0, depth_m]), with
/// `terms` solid harmonics (12–20 converge to well under 0.5 % for the shapes of the tests).
pub fn solve(
    radius_at: &dyn Fn(f64) -> f64,
    depth_m: f64,
    m: u32,
    terms: usize,
) -> Result<RitzModes, String> {
    if m == 0 {
        return Err("order m = 0 needs the volume constraint: not implemented (a lateral push excites m = 1 only)".into());
    }
    if !(depth_m.is_finite() && depth_m > 0.0) {
        return Err(format!("fill depth must be positive (got {depth_m} m)"));
    }
    let rs = radius_at(depth_m);
    if !(rs.is_finite() && rs > 0.0) {
        return Err(format!("the free surface has no extent (radius {rs} m)"));
    }
    // Below about two surface radii the liquid barely moves (a cylinder's fundamental feels its
    // bottom through tanh(1.84 h/R): 1 − 5·10⁻³ at h = 1.5 R, 1 − 5·10⁻⁴ at 2 R), while the solid
    // harmonics grow like ρ^l and make the Gram matrix singular: a deeper liquid is solved on its
    // top MAX_DEPTH_RADII·R_s, its wall shape there kept.
    let skip = (depth_m - MAX_DEPTH_RADII * rs).max(0.0);
    let h = (depth_m - skip) / rs; // dimensionless depth; lengths are in units of R_s from here on
    let radius_at = |z: f64| radius_at(z + skip);
    // Fewer terms where the full set is numerically dependent (deep or very narrow domains).
    let mut n = terms.max(2);
    loop {
        match solve_terms(&radius_at, rs, h, m, n) {
            Err(_) if n > MIN_TERMS => n -= 2,
            other => return other,
        }
    }
}

/// Truncation depth of the Ritz domain, in free-surface radii.
const MAX_DEPTH_RADII: f64 = 2.5;

/// Fewest solid harmonics tried before giving up.
const MIN_TERMS: usize = 8;

/// [`solve`] with `n` terms on the dimensionless depth `h` (surface radius `rs`, metres).
fn solve_terms(
    radius_at: &dyn Fn(f64) -> f64,
    rs: f64,
    h: f64,
    m: u32,
    n: usize,
) -> Result<RitzModes, String> {
    let (xq, wq) = gauss_legendre(24);
    let segments = 16;
    let mut a = DMatrix::<f64>::zeros(n, n);
    let mut b = DMatrix::<f64>::zeros(n, n);
    let mut values = vec![(0.0, 0.0, 0.0); n];
    // Volume: z from −h to 0 in `segments` pieces, r from 0 to the wall at that height.
    for s in 0..segments {
        let (z0, z1) = (
            -h + h * s as f64 / segments as f64,
            -h + h * (s + 1) as f64 / segments as f64,
        );
        for (xi, wi) in xq.iter().zip(&wq) {
            let z = 0.5 * (z0 + z1) + 0.5 * (z1 - z0) * xi;
            let wz = 0.5 * (z1 - z0) * wi;
            let wall = radius_at((z + h) * rs) / rs;
            if wall.is_nan() || wall <= 0.0 {
                continue;
            }
            for (xj, wj) in xq.iter().zip(&wq) {
                let r = 0.5 * wall * (1.0 + xj);
                let w = wz * 0.5 * wall * wj * r;
                solid_harmonics(m, r, z, &mut values);
                for i in 0..n {
                    let (pi, ri, zi) = values[i];
                    for j in 0..=i {
                        let (pj, rj, zj) = values[j];
                        let v = ri * rj + zi * zj + (m * m) as f64 * pi * pj / (r * r);
                        a[(i, j)] += w * v;
                    }
                }
            }
        }
    }
    // Free surface: z = 0, r ∈ [0, 1].
    for (xj, wj) in xq.iter().zip(&wq) {
        let r = 0.5 * (1.0 + xj);
        let w = 0.5 * wj * r;
        solid_harmonics(m, r, 0.0, &mut values);
        for i in 0..n {
            for j in 0..=i {
                b[(i, j)] += w * values[i].0 * values[j].0;
            }
        }
    }
    for i in 0..n {
        for j in 0..i {
            a[(j, i)] = a[(i, j)];
            b[(j, i)] = b[(i, j)];
        }
    }
    // Jacobi scaling keeps the Cholesky factor well conditioned.
    let scale: Vec<f64> = (0..n).map(|i| 1.0 / a[(i, i)].sqrt()).collect();
    for i in 0..n {
        for j in 0..n {
            a[(i, j)] *= scale[i] * scale[j];
            b[(i, j)] *= scale[i] * scale[j];
        }
    }
    let chol = a.clone().cholesky().ok_or(format!(
        "the trial functions are linearly dependent on this domain (even with {n} terms)"
    ))?;
    let l = chol.l();
    let l_inv = l.clone().try_inverse().ok_or("singular Cholesky factor")?;
    let c = &l_inv * &b * l_inv.transpose();
    let c = (&c + c.transpose()) * 0.5;
    let eig = SymmetricEigen::new(c);
    let mut modes: Vec<(f64, Vec<f64>)> = Vec::new();
    let l_inv_t = l_inv.transpose();
    for (k, mu) in eig.eigenvalues.iter().enumerate() {
        if *mu <= 1e-12 {
            continue; // no surface motion: not a sloshing mode
        }
        let y = eig.eigenvectors.column(k);
        let c = &l_inv_t * y;
        let mut coef: Vec<f64> = (0..n).map(|i| c[i] * scale[i]).collect();
        // Scale to a unit surface shape at the wall (r = R_s, z = 0).
        let mut v = vec![(0.0, 0.0, 0.0); n];
        solid_harmonics(m, 1.0, 0.0, &mut v);
        let wall: f64 = coef.iter().zip(&v).map(|(c, v)| c * v.0).sum();
        if wall.abs() > 1e-300 {
            coef.iter_mut().for_each(|c| *c /= wall);
        }
        modes.push((1.0 / mu, coef));
    }
    modes.sort_by(|a, b| a.0.total_cmp(&b.0));
    Ok(RitzModes {
        m,
        surface_radius_m: rs,
        lambdas: modes.iter().map(|m| m.0).collect(),
        coefficients: modes.into_iter().map(|m| m.1).collect(),
    })
}

/// Regular solid harmonics of order m, degrees m … m + N − 1, at (r, z), with their r and z
/// derivatives: (ψ, ∂ψ/∂r, ∂ψ/∂z) into `out`. Recurrence (in ρ² = r² + z²):
/// (l − m + 1) R_{l+1} = (2l + 1) z R_l − (l + m) ρ² R_{l−1}, R_m = r^m, R_{m−1} = 0.
fn solid_harmonics(m: u32, r: f64, z: f64, out: &mut [(f64, f64, f64)]) {
    let mf = m as f64;
    let mut prev = (0.0, 0.0, 0.0);
    let mut cur = (r.powi(m as i32), mf * r.powi(m as i32 - 1), 0.0);
    let rho2 = r * r + z * z;
    for (k, slot) in out.iter_mut().enumerate() {
        *slot = cur;
        let l = (m as usize + k) as f64;
        let a = 2.0 * l + 1.0;
        let c = l + mf;
        let d = l - mf + 1.0;
        let next = (
            (a * z * cur.0 - c * rho2 * prev.0) / d,
            (a * z * cur.1 - c * (2.0 * r * prev.0 + rho2 * prev.1)) / d,
            (a * (cur.0 + z * cur.2) - c * (2.0 * z * prev.0 + rho2 * prev.2)) / d,
        );
        prev = cur;
        cur = next;
    }
}

/// Gauss–Legendre nodes and weights on [−1, 1] (Newton on P_n from Tricomi's first guess).
pub fn gauss_legendre(n: usize) -> (Vec<f64>, Vec<f64>) {
    let mut x = vec![0.0; n];
    let mut w = vec![0.0; n];
    for i in 0..n {
        let mut t = (std::f64::consts::PI * (i as f64 + 0.75) / (n as f64 + 0.5)).cos();
        let mut dp = 0.0;
        for _ in 0..100 {
            let (mut p0, mut p1) = (1.0, t);
            for k in 2..=n {
                let p2 = ((2 * k - 1) as f64 * t * p1 - (k - 1) as f64 * p0) / k as f64;
                p0 = p1;
                p1 = p2;
            }
            dp = n as f64 * (t * p1 - p0) / (t * t - 1.0);
            let dt = p1 / dp;
            t -= dt;
            if dt.abs() < 1e-15 {
                break;
            }
        }
        x[i] = t;
        w[i] = 2.0 / ((1.0 - t * t) * dp * dp);
    }
    (x, w)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn quadrature_integrates_polynomials_exactly() {
        let (x, w) = gauss_legendre(24);
        for k in 0..47 {
            let got: f64 = x.iter().zip(&w).map(|(x, w)| w * x.powi(k)).sum();
            let exact = if k % 2 == 1 {
                0.0
            } else {
                2.0 / (k as f64 + 1.0)
            };
            assert!((got - exact).abs() < 1e-13, "x^{k}: {got} vs {exact}");
        }
    }

    #[test]
    fn solid_harmonics_are_harmonic() {
        // ∇²(ψ cos mθ) = ψ_rr + ψ_r / r − m² ψ / r² + ψ_zz = 0, by finite differences.
        for m in 1..=2u32 {
            let mut v = vec![(0.0, 0.0, 0.0); 8];
            let psi = |r: f64, z: f64, k: usize, v: &mut Vec<(f64, f64, f64)>| {
                solid_harmonics(m, r, z, v);
                v[k]
            };
            let (r, z, e) = (0.6, -0.3, 1e-4);
            for k in 0..8 {
                let c = psi(r, z, k, &mut v);
                let lap = (psi(r + e, z, k, &mut v).0 - 2.0 * c.0 + psi(r - e, z, k, &mut v).0)
                    / (e * e)
                    + (psi(r, z + e, k, &mut v).0 - 2.0 * c.0 + psi(r, z - e, k, &mut v).0)
                        / (e * e)
                    + c.1 / r
                    - (m * m) as f64 * c.0 / (r * r);
                assert!(
                    lap.abs() < 1e-4 * (1.0 + c.0.abs()),
                    "m {m} l {}: {lap}",
                    m as usize + k
                );
                // The analytic derivatives agree with finite differences.
                let dr = (psi(r + e, z, k, &mut v).0 - psi(r - e, z, k, &mut v).0) / (2.0 * e);
                let dz = (psi(r, z + e, k, &mut v).0 - psi(r, z - e, k, &mut v).0) / (2.0 * e);
                assert!((dr - c.1).abs() < 1e-6 && (dz - c.2).abs() < 1e-6);
            }
        }
    }

    #[test]
    fn ritz_reproduces_the_cylinder_the_cone_and_the_hemisphere() {
        // Cylinder, h = R: λ = ξ' tanh ξ' = 1.75080.
        let cyl = solve(&|_| 0.05, 0.05, 1, 16).unwrap();
        assert!(
            (cyl.lambdas[0] / 1.75080 - 1.0).abs() < 0.005,
            "{:?}",
            cyl.lambdas
        );
        // The second radial mode of the cylinder: ξ'_12 tanh(ξ'_12) = 5.3314 · tanh 5.3314.
        let second = 5.3314f64 * 5.3314f64.tanh();
        assert!(
            (cyl.lambdas[1] / second - 1.0).abs() < 0.01,
            "{:?}",
            cyl.lambdas
        );
        // 45° cone, vertex down: λ = 1 exactly.
        let cone = solve(&|z| z, 0.04, 1, 16).unwrap();
        assert!((cone.lambdas[0] - 1.0).abs() < 0.005, "{:?}", cone.lambdas);
        // Half-full hemisphere (sphere radius R = depth): λ = 1.5602.
        let r = 0.06;
        let sphere = |z: f64| (r * r - (r - z) * (r - z)).max(0.0).sqrt();
        let hemi = solve(&sphere, r, 1, 18).unwrap();
        assert!(
            (hemi.lambdas[0] / 1.5602 - 1.0).abs() < 0.005,
            "{:?}",
            hemi.lambdas
        );
        // Frequencies: ω = sqrt(λ g / R_s).
        assert!((cyl.omega(0) - (1.75080 * super::super::G / 0.05).sqrt()).abs() < 0.05);
    }

    #[test]
    fn deep_liquids_are_solved_on_their_moving_top() {
        // Cylinders 1.5, 3 and 6 radii deep: λ = ξ' tanh(ξ' h/R) (ξ' = 1.84118), within 0.5 %;
        // the deeper ones used to make the Gram matrix singular.
        let xi = 1.84118f64;
        for depth_radii in [1.5, 3.0, 6.0] {
            let (r, h) = (0.04, 0.04 * depth_radii);
            let cyl = solve(&|_| r, h, 1, 20).unwrap();
            let exact = xi * (xi * depth_radii).tanh();
            assert!(
                (cyl.lambdas[0] / exact - 1.0).abs() < 0.005,
                "h = {depth_radii} R: {} vs {exact}",
                cyl.lambdas[0]
            );
        }
    }

    #[test]
    fn ritz_mode_shapes_and_participation_match_the_cylinder_and_the_tilted_plane() {
        use crate::slosh::modes::{bessel_j, bessel_j_prime_zero};
        let (r, h) = (0.05, 0.05);
        let cyl = solve(&|_| r, h, 1, 16).unwrap();
        for n in 0..2 {
            let xi = bessel_j_prime_zero(1, n as u32 + 1);
            // Shape: J1(ξ r/R)/J1(ξ).
            for f in [0.3, 0.7] {
                let exact = bessel_j(1, xi * f) / bessel_j(1, xi);
                assert!(
                    (cyl.shape(n, f * r) - exact).abs() < 0.01,
                    "mode {n} at {f}"
                );
            }
            let exact = 2.0 * xi * (xi * h / r).tanh() / (xi * xi - 1.0);
            assert!(
                (cyl.participation(n) / exact - 1.0).abs() < 0.01,
                "Γ_{n}: {} vs {exact}",
                cyl.participation(n)
            );
        }
        // Any container: Σ Γ_i / κ_i ψ_i(r) rebuilds r (the steady tilt −a r cos θ / g).
        let rr = 0.06;
        let sphere = |z: f64| (rr * rr - (rr - z) * (rr - z)).max(0.0).sqrt();
        let hemi = solve(&sphere, rr, 1, 18).unwrap();
        for f in [0.3, 0.6] {
            let x = f * hemi.surface_radius_m;
            let sum: f64 = (0..6)
                .map(|i| {
                    hemi.participation(i) / (hemi.lambdas[i] / hemi.surface_radius_m)
                        * hemi.shape(i, x)
                })
                .sum();
            assert!((sum / x - 1.0).abs() < 0.02, "r {x}: {sum}");
        }
    }

    #[test]
    fn ritz_follows_the_sphere_table_at_other_fills() {
        // docs/physics.md: λ = ω² R / g with R the sphere radius, for h/R = 0.6 and 1.4.
        let r = 0.05;
        let sphere = |z: f64| (r * r - (r - z) * (r - z)).max(0.0).sqrt();
        for (fill, expect) in [(0.6, 1.263), (1.4, 2.123)] {
            let modes = solve(&sphere, fill * r, 1, 18).unwrap();
            let lambda_sphere = modes.lambdas[0] * r / modes.surface_radius_m;
            assert!(
                (lambda_sphere / expect - 1.0).abs() < 0.01,
                "h/R {fill}: {lambda_sphere} vs {expect}"
            );
        }
    }
}
