//! Exact sloshing modes. Upright cylinder of radius R filled to depth h: η_mn(r, θ) =
//! J_m(k r) cos mθ with k = ξ'_mn / R, ξ'_mn the n-th positive zero of J_m'. Rectangular tank
//! L × W: η = cos(nπx/L) cos(mπy/W), k = π √((n/L)² + (m/W)²). Both obey the capillary–gravity
//! dispersion relation ω² = (g k + σ k³/ρ) tanh(k h).

use super::G;

/// Bessel function of the first kind J_m(x) (libm's `jn`).
pub fn bessel_j(m: u32, x: f64) -> f64 {
    libm::jn(m as i32, x)
}

/// dJ_m/dx = (J_{m−1} − J_{m+1}) / 2 (J_{−1} = −J_1).
pub fn bessel_j_prime(m: u32, x: f64) -> f64 {
    if m == 0 {
        -libm::j1(x)
    } else {
        0.5 * (bessel_j(m - 1, x) - bessel_j(m + 1, x))
    }
}

/// The n-th positive zero (n ≥ 1) of J_m' (x = 0 excluded): bracketed on a grid finer than the
/// zeros' spacing (> 2.4), then bisected to machine precision.
pub fn bessel_j_prime_zero(m: u32, n: u32) -> f64 {
    assert!(n >= 1, "zeros are numbered from 1");
    let step = 0.05;
    let mut x = 1e-3;
    let mut found = 0;
    let f = |x: f64| bessel_j_prime(m, x);
    loop {
        let (a, b) = (x, x + step);
        if f(a) * f(b) < 0.0 {
            found += 1;
            if found == n {
                let (mut lo, mut hi) = (a, b);
                for _ in 0..200 {
                    let mid = 0.5 * (lo + hi);
                    if f(lo) * f(mid) <= 0.0 {
                        hi = mid;
                    } else {
                        lo = mid;
                    }
                    if hi - lo < 1e-15 * hi {
                        break;
                    }
                }
                return 0.5 * (lo + hi);
            }
        }
        x = b;
    }
}

/// Angular frequency ω (rad/s) of a wave of wavenumber `k` (1/m) on liquid `depth_m` deep, with
/// surface tension `sigma_n_m` (N/m) and density `rho_kg_m3`.
pub fn dispersion(k: f64, depth_m: f64, sigma_n_m: f64, rho_kg_m3: f64) -> f64 {
    ((G * k + sigma_n_m * k.powi(3) / rho_kg_m3) * (k * depth_m).tanh()).sqrt()
}

/// One sloshing mode of an exact container.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Mode {
    /// Azimuthal order m (cylinder) or x index n (tank).
    pub m: u32,
    /// Radial index n ≥ 1 (cylinder) or y index m (tank).
    pub n: u32,
    /// Wavenumber, 1/m.
    pub k: f64,
    /// ξ'_mn (cylinder) or k·L (tank): the dimensionless root.
    pub root: f64,
    /// Natural angular frequency, rad/s (inviscid).
    pub omega: f64,
}

impl Mode {
    /// Natural frequency, Hz.
    pub fn frequency_hz(&self) -> f64 {
        self.omega / std::f64::consts::TAU
    }
}

/// An upright cylinder of radius `radius_m` filled to `depth_m`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Cylinder {
    /// Inner radius, m.
    pub radius_m: f64,
    /// Fill depth, m.
    pub depth_m: f64,
    /// Surface tension, N/m (0: gravity waves only).
    pub sigma_n_m: f64,
    /// Liquid density, kg/m³.
    pub rho_kg_m3: f64,
}

impl Cylinder {
    /// Mode (m, n): η = J_m(k r) cos mθ.
    pub fn mode(&self, m: u32, n: u32) -> Mode {
        let root = bessel_j_prime_zero(m, n);
        let k = root / self.radius_m;
        Mode {
            m,
            n,
            k,
            root,
            omega: dispersion(k, self.depth_m, self.sigma_n_m, self.rho_kg_m3),
        }
    }

    /// Surface elevation shape of mode (m, n) at polar (r, θ), unit amplitude at the wall.
    pub fn shape(&self, mode: &Mode, r: f64, theta: f64) -> f64 {
        bessel_j(mode.m, mode.k * r) / bessel_j(mode.m, mode.root) * (mode.m as f64 * theta).cos()
    }
}

/// A rectangular tank `length_m` × `width_m` filled to `depth_m`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RectangularTank {
    /// Length along x, m.
    pub length_m: f64,
    /// Width along y, m.
    pub width_m: f64,
    /// Fill depth, m.
    pub depth_m: f64,
    /// Surface tension, N/m.
    pub sigma_n_m: f64,
    /// Liquid density, kg/m³.
    pub rho_kg_m3: f64,
}

impl RectangularTank {
    /// Mode (nx, ny): η = cos(nx π x/L) cos(ny π y/W), x ∈ [0, L], y ∈ [0, W].
    pub fn mode(&self, nx: u32, ny: u32) -> Mode {
        let k = std::f64::consts::PI
            * ((nx as f64 / self.length_m).powi(2) + (ny as f64 / self.width_m).powi(2)).sqrt();
        Mode {
            m: nx,
            n: ny,
            k,
            root: k * self.length_m,
            omega: dispersion(k, self.depth_m, self.sigma_n_m, self.rho_kg_m3),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bessel_derivative_zeros_match_the_tables() {
        // Abramowitz & Stegun table 9.5 (docs/physics.md §2).
        for (m, n, z) in [
            (1, 1, 1.8412),
            (1, 2, 5.3314),
            (1, 3, 8.5363),
            (2, 1, 3.0542),
            (2, 2, 6.7061),
            (0, 1, 3.8317),
            (0, 2, 7.0156),
            (3, 1, 4.2012),
        ] {
            let x = bessel_j_prime_zero(m, n);
            assert!((x - z).abs() < 1e-4, "ξ'_{m}{n} = {x}, table {z}");
            assert!(bessel_j_prime(m, x).abs() < 1e-12);
        }
    }

    #[test]
    fn cylinder_fundamental_frequency_matches_physics_md() {
        let water = |sigma| Cylinder {
            radius_m: 0.05,
            depth_m: 0.05,
            sigma_n_m: sigma,
            rho_kg_m3: 998.0,
        };
        // docs/physics.md's figures are rounded to 1 mHz (and use g = 9.81; we use standard gravity,
        // 9.80665, which is 0.3 mHz lower): allow 1 mHz.
        let f = water(0.0).mode(1, 1).frequency_hz();
        assert!((f - 2.950).abs() < 1e-3, "{f}");
        let f = water(0.072).mode(1, 1).frequency_hz();
        assert!((f - 2.964).abs() < 1e-3, "{f}");
        // λ = ω² R / g = ξ' tanh(ξ' h / R) = 1.75080 at h = R.
        let m = water(0.0).mode(1, 1);
        let lambda = m.omega.powi(2) * 0.05 / G;
        assert!((lambda - 1.75080).abs() < 1e-4, "{lambda}");
        // The mode shape has zero slope at the wall.
        let c = water(0.0);
        let d = (c.shape(&m, 0.05, 0.0) - c.shape(&m, 0.05 - 1e-6, 0.0)) / 1e-6;
        assert!(d.abs() < 1e-3, "{d}");
    }

    #[test]
    fn rectangular_tank_modes_are_standing_cosines() {
        let t = RectangularTank {
            length_m: 0.2,
            width_m: 0.1,
            depth_m: 1.0,
            sigma_n_m: 0.0,
            rho_kg_m3: 1000.0,
        };
        // Deep water: ω² = g k with k = π/L for the first mode along x.
        let m = t.mode(1, 0);
        assert!((m.omega.powi(2) - G * std::f64::consts::PI / 0.2).abs() < 1e-6);
        let m = t.mode(1, 1);
        let k = std::f64::consts::PI * (25.0f64 + 100.0).sqrt();
        assert!((m.k - k).abs() < 1e-9);
    }
}
