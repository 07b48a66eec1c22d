//! Viscous damping of sloshing modes (docs/physics.md §2): the Stokes boundary layer on the wetted
//! walls and bottom of an upright cylinder plus the bulk dissipation 2νk², and the regime beyond
//! which a liquid no longer oscillates.
//!
//! Amplitude decay rate of mode (m, n) with q = ξ h / R (clean surface):
//!
//! ```text
//! γ = (1/(2R)) · sqrt(ν ω / 2) · c_s · [ (ξ² + m²)/(ξ² − m²) + 2 (ξ − q)/sinh(2q) ] + 2 ν k²
//! ```
//!
//! c_s is the surface factor: 1 for a clean surface; measured damping in the literature is
//! 1.4–1.7× the clean value (contaminated surfaces, the contact line), so c_s up to ~2 models real
//! cups. The boundary layer also lowers the frequency: ω_d ≈ ω − γ_BL.
//!
//! The bottom term assumes a layer δ = sqrt(2ν/ω) thin against the depth h. Shallow liquid (a
//! bowl at low fill, where δ/h reaches 0.1–0.3 for cream and buttermilk) gets the exact long-wave
//! solution of a viscous layer on a no-slip bottom instead ([`bottom_layer_factors`]): the
//! liquid still rings there, more heavily damped, and stops ringing only when the layer fills it
//! (h ≲ 0.85 δ).

use super::modes::Mode;

/// How a mode moves after a push.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Regime {
    /// A damped oscillation at `omega_d` (rad/s) decaying at `gamma` (1/s).
    Oscillating {
        /// Amplitude decay rate, 1/s.
        gamma: f64,
        /// Damped angular frequency, rad/s.
        omega_d: f64,
    },
    /// No oscillation: the boundary layer fills the liquid (yogurt, honey) or γ ≥ ω. The surface
    /// creeps back; the linear damped-mode model does not apply.
    Overdamped {
        /// Stokes-layer thickness sqrt(2ν/ω), metres (for the report).
        boundary_layer_m: f64,
    },
}

/// Damping of cylinder mode `mode` (radius `radius_m`, depth `depth_m`) for kinematic viscosity
/// `nu_m2_s` (m²/s; 1 cSt = 1e-6) and surface factor `surface_factor` (≥ 1).
pub fn cylinder_regime(
    mode: &Mode,
    radius_m: f64,
    depth_m: f64,
    nu_m2_s: f64,
    surface_factor: f64,
) -> Result<Regime, String> {
    if !(nu_m2_s.is_finite() && nu_m2_s > 0.0) {
        return Err(format!("viscosity must be positive (got {nu_m2_s} m²/s)"));
    }
    if !(surface_factor.is_finite() && surface_factor >= 1.0) {
        return Err(format!(
            "the surface factor must be ≥ 1 (got {surface_factor})"
        ));
    }
    let (xi, m) = (mode.root, mode.m as f64);
    let omega = mode.omega;
    let layer = (2.0 * nu_m2_s / omega).sqrt();
    let overdamped = Regime::Overdamped {
        boundary_layer_m: layer,
    };
    // The wall layer's theory needs a layer thin against the radius (≤ 10 %): beyond it (yogurt,
    // honey) the liquid is outside the model.
    if depth_m.is_nan() || depth_m <= 0.0 || layer > 0.1 * radius_m {
        return Ok(overdamped);
    }
    let Some(factors) = bottom_layer_factors(depth_m / layer) else {
        // The layer fills the liquid: it creeps back without ringing.
        return Ok(overdamped);
    };
    let q = xi * depth_m / radius_m;
    let wall = (xi * xi + m * m) / (xi * xi - m * m);
    let bottom = 2.0 * (xi - q) / (2.0 * q).sinh();
    let scale = surface_factor * (nu_m2_s * omega / 2.0).sqrt() / (2.0 * radius_m);
    let gamma_bl = scale * (wall + factors.damping * bottom);
    let shift_bl = scale * (wall + factors.shift * bottom);
    let gamma = gamma_bl + 2.0 * nu_m2_s * mode.k * mode.k;
    if gamma >= omega || shift_bl >= omega {
        return Ok(overdamped);
    }
    Ok(Regime::Oscillating {
        gamma,
        omega_d: omega - shift_bl,
    })
}

/// How the bottom layer's damping and frequency shift at finite depth compare with their
/// thin-layer values (both → 1 as h/δ → ∞).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BottomLayerFactors {
    /// Exact damping over the thin-layer ω δ/(4h).
    pub damping: f64,
    /// Exact frequency lowering over the thin-layer ω δ/(4h).
    pub shift: f64,
}

/// The bottom layer's finite-depth factors for depth over layer thickness `h_over_delta`
/// (δ = sqrt(2ν/ω) at the inviscid ω), or `None` where the liquid no longer rings.
///
/// Long waves on a layer of depth h over a no-slip bottom, with a stress-free surface (time
/// dependence e^(−iωt)): the horizontal velocity is u ∝ 1 − cosh μ(h − z)/cosh μh with
/// μ² = −iω/ν, and continuity gives ω² = ω₀² F(μh), F(z) = 1 − tanh z / z. For h ≫ δ,
/// F ≈ 1 − δ(1 + i)/(2h): ω ≈ ω₀ − (1 + i) ω₀ δ/(4h), the thin bottom layer's damping and shift.
/// The root is followed by Newton's method in units of ω₀ (so only h/δ enters:
/// μh = (h/δ) sqrt(−2i ω/ω₀)), continued from h = 50 δ down to the wanted depth; `None` where it reaches the imaginary axis (Re ω ≤ 0.01 ω₀) or
/// Newton fails to converge. Beyond the shallow limit the factors are used as a correction to
/// the finite-kh bottom term: they differ from 1 only where δ/h is not small, which in our
/// containers is shallow liquid (kh < 1).
pub fn bottom_layer_factors(h_over_delta: f64) -> Option<BottomLayerFactors> {
    use nalgebra::Complex;
    if !(h_over_delta.is_finite() && h_over_delta > 0.0) {
        return None;
    }
    let thin = 1.0 / (4.0 * h_over_delta);
    if h_over_delta > 1e3 {
        return Some(BottomLayerFactors {
            damping: 1.0,
            shift: 1.0,
        });
    }
    let minus_2i = Complex::new(0.0, -2.0);
    // F(z) = 1 − tanh z / z, with its series near 0 (cancellation).
    let f = |z: Complex<f64>| {
        if z.norm() < 1e-3 {
            z * z / 3.0
        } else {
            Complex::new(1.0, 0.0) - z.tanh() / z
        }
    };
    // g(w) = w² − F(μh), w = ω/ω₀, at depth ratio s.
    let g = |w: Complex<f64>, s: f64| w * w - f((minus_2i * w).sqrt() * s);
    let newton = |mut w: Complex<f64>, s: f64| {
        for _ in 0..50 {
            let step = 1e-7 * w.norm().max(1e-3);
            let dg = (g(w + step, s) - g(w - step, s)) / (2.0 * step);
            let dw = g(w, s) / dg;
            if !dw.norm().is_finite() {
                return None;
            }
            w -= dw;
            if dw.norm() < 1e-13 {
                return Some(w);
            }
        }
        (g(w, s).norm() < 1e-10).then_some(w)
    };
    // Continuation: follow the root from a thin layer (h = 50 δ, where the thin-layer value is
    // within 1 %) down to the wanted depth, in geometric steps.
    let start = h_over_delta.max(50.0);
    let steps = 60;
    let mut w = Complex::new(1.0 - 1.0 / (4.0 * start), -1.0 / (4.0 * start));
    for i in 0..=steps {
        let s = start * (h_over_delta / start).powf(i as f64 / steps as f64);
        w = newton(w, s)?;
        if w.re <= 0.01 {
            return None;
        }
    }
    Some(BottomLayerFactors {
        damping: -w.im / thin,
        shift: (1.0 - w.re) / thin,
    })
}

/// The oscillator of cylinder mode `mode` with participation `participation`, and whether it
/// rings. Overdamped modes (the boundary layer fills the cup, or γ ≥ ω) get γ = max(2νk², ω):
/// critically damped or slower, so the surface tilts and creeps back without ringing.
pub fn driven_mode(
    mode: &Mode,
    radius_m: f64,
    depth_m: f64,
    nu_m2_s: f64,
    surface_factor: f64,
    participation: f64,
) -> Result<(super::excitation::DrivenMode, bool), String> {
    use super::excitation::DrivenMode;
    Ok(
        match cylinder_regime(mode, radius_m, depth_m, nu_m2_s, surface_factor)? {
            Regime::Oscillating { gamma, omega_d } => (
                DrivenMode {
                    omega: omega_d,
                    gamma,
                    participation,
                },
                true,
            ),
            Regime::Overdamped { .. } => (
                DrivenMode {
                    omega: mode.omega,
                    gamma: (2.0 * nu_m2_s * mode.k * mode.k).max(mode.omega),
                    participation,
                },
                false,
            ),
        },
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::slosh::modes::Cylinder;

    /// A water-density cylinder without surface tension.
    fn cylinder(radius_m: f64, depth_m: f64) -> Cylinder {
        Cylinder {
            radius_m,
            depth_m,
            sigma_n_m: 0.0,
            rho_kg_m3: 1000.0,
        }
    }

    fn cup() -> (Cylinder, Mode) {
        let c = cylinder(0.05, 0.05);
        (c, c.mode(1, 1))
    }

    #[test]
    fn decay_rates_match_physics_md() {
        let (c, m) = cup();
        for (cst, expect) in [(3.0, 0.105), (20.0, 0.304), (50.0, 0.531)] {
            let Regime::Oscillating { gamma, omega_d } =
                cylinder_regime(&m, c.radius_m, c.depth_m, cst * 1e-6, 1.0).unwrap()
            else {
                panic!("{cst} cSt should oscillate");
            };
            assert!(
                (gamma / expect - 1.0).abs() < 0.01,
                "{cst} cSt: γ {gamma} vs {expect}"
            );
            assert!(omega_d < m.omega && omega_d > 0.9 * m.omega);
        }
    }

    #[test]
    fn deep_fill_log_decrement_follows_the_closed_form() {
        // Deep fill: the wall layer alone gives δ = 2π γ_BL / ω = 3.50 ν^½ R^-¾ g^-¼; the bulk
        // term 2νk² (5 % here) is taken out before comparing.
        let c = cylinder(0.05, 0.5);
        let m = c.mode(1, 1);
        let nu = 1e-6;
        let Regime::Oscillating { gamma, .. } = cylinder_regime(&m, 0.05, 0.5, nu, 1.0).unwrap()
        else {
            panic!()
        };
        let delta = std::f64::consts::TAU * (gamma - 2.0 * nu * m.k * m.k) / m.omega;
        let closed = 3.50 * nu.sqrt() * 0.05f64.powf(-0.75) * crate::slosh::G.powf(-0.25);
        assert!((delta / closed - 1.0).abs() < 0.005, "{delta} vs {closed}");
    }

    #[test]
    fn the_bottom_layer_factors_approach_the_thin_layer_and_the_viscous_limits() {
        // Thin layer: 1 + O(δ/h).
        let f = bottom_layer_factors(200.0).unwrap();
        assert!(
            (f.damping - 1.0).abs() < 0.01 && (f.shift - 1.0).abs() < 0.01,
            "{f:?}"
        );
        // h = δ: still rings, nearly critically damped (a grid search of |g| puts the root
        // near ω₀ (0.66 − 0.62 i)).
        let f = bottom_layer_factors(1.0).unwrap();
        let (re, im) = (1.0 - f.shift / 4.0, -f.damping / 4.0);
        let w = nalgebra::Complex::new(re, im);
        let z = (nalgebra::Complex::new(0.0, -2.0) * w).sqrt();
        let residual = w * w - (nalgebra::Complex::new(1.0, 0.0) - z.tanh() / z);
        assert!(residual.norm() < 1e-9, "{w}: residual {residual}");
        assert!((re - 0.66).abs() < 0.02 && (im + 0.62).abs() < 0.02, "{w}");
        // The layer fills the liquid: lubrication creep, no ringing.
        assert!(bottom_layer_factors(0.2).is_none());
        assert!(bottom_layer_factors(0.0).is_none());
        assert!(bottom_layer_factors(f64::NAN).is_none());
        // Damping rises steadily as the liquid gets shallower.
        let d: Vec<f64> = [50.0, 10.0, 5.0, 2.0]
            .iter()
            .map(|s| bottom_layer_factors(*s).unwrap().damping / (4.0 * s))
            .collect();
        assert!(d.windows(2).all(|p| p[1] > p[0]), "{d:?}");
    }

    #[test]
    fn cream_rings_in_a_shallow_bowl() {
        // Paper 2's cream (20 cSt) 11 mm deep on a 45 mm radius (a small bowl at 40 % fill):
        // δ = 1.8 mm, a sixth of the depth. The liquid rings (it did in the paper's trials),
        // damped within 15 % of the thin-layer formula's value.
        let c = cylinder(0.045, 0.011);
        let m = c.mode(1, 1);
        let nu = 20e-6;
        let Regime::Oscillating { gamma, omega_d } =
            cylinder_regime(&m, c.radius_m, c.depth_m, nu, 1.0).unwrap()
        else {
            panic!("cream should ring")
        };
        let q = m.root * c.depth_m / c.radius_m;
        let thin = (nu * m.omega / 2.0).sqrt() / (2.0 * c.radius_m)
            * ((m.root.powi(2) + 1.0) / (m.root.powi(2) - 1.0)
                + 2.0 * (m.root - q) / (2.0 * q).sinh())
            + 2.0 * nu * m.k * m.k;
        assert!(
            gamma > thin && gamma < 1.15 * thin,
            "γ {gamma} vs thin {thin}"
        );
        assert!(omega_d < m.omega && gamma < 0.2 * omega_d);
    }

    #[test]
    fn honey_and_yogurt_do_not_oscillate_and_bad_viscosity_is_refused() {
        let (c, m) = cup();
        for cst in [2_000.0, 10_000.0] {
            assert!(matches!(
                cylinder_regime(&m, c.radius_m, c.depth_m, cst * 1e-6, 1.0).unwrap(),
                Regime::Overdamped { .. }
            ));
        }
        assert!(cylinder_regime(&m, 0.05, 0.05, 0.0, 1.0).is_err());
        assert!(cylinder_regime(&m, 0.05, 0.05, -1e-6, 1.0).is_err());
        assert!(cylinder_regime(&m, 0.05, 0.05, 1e-6, 0.5).is_err());
    }
}
