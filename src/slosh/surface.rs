//! The sloshing free surface of an upright cylinder after a push: the m = 1 Bessel modes
//! (the only ones a lateral push excites), each driven through its participation factor and
//! damped by [`super::damping`], summed into the elevation η(r, θ, t) over the mean level.

use super::damping::driven_mode;
use super::excitation::{respond, DrivenMode, Push};
use super::modes::{bessel_j, Cylinder, Mode};

/// Sloshing of one liquid in one cylinder after one push.
#[derive(Clone, Debug)]
pub struct CylinderSlosh {
    /// The container and fill.
    pub cylinder: Cylinder,
    /// The modes (1, n), n = 1 … N.
    pub modes: Vec<Mode>,
    /// Their oscillators.
    pub driven: Vec<DrivenMode>,
    /// Whether the liquid oscillates (false: overdamped, the surface creeps back).
    pub oscillates: bool,
    /// The push.
    pub push: Push,
}

/// The surface at a set of instants: each mode's wall elevation per time.
#[derive(Clone, Debug)]
pub struct SloshHistory {
    /// Times, s.
    pub times: Vec<f64>,
    /// `amplitudes[n][i]`: mode (1, n+1) at `times[i]`, metres at the wall.
    pub amplitudes: Vec<Vec<f64>>,
}

impl CylinderSlosh {
    /// Sets up `modes` radial modes for kinematic viscosity `nu_m2_s` and surface factor
    /// `surface_factor` (1 = clean surface). Overdamped liquids (the boundary layer fills the
    /// cup, or γ ≥ ω) get a critically or over-damped oscillator instead (γ = max(2νk², ω)):
    /// their surface tilts and creeps back without ringing.
    pub fn new(
        cylinder: Cylinder,
        nu_m2_s: f64,
        surface_factor: f64,
        push: Push,
        modes: u32,
    ) -> Result<CylinderSlosh, String> {
        push.check()?;
        if !(cylinder.radius_m > 0.0 && cylinder.depth_m > 0.0) {
            return Err("the cylinder needs a positive radius and fill depth".into());
        }
        let list: Vec<Mode> = (1..=modes.max(1)).map(|n| cylinder.mode(1, n)).collect();
        let mut driven = Vec::new();
        let mut oscillates = true;
        for m in &list {
            let xi = m.root;
            let participation =
                2.0 * xi * (xi * cylinder.depth_m / cylinder.radius_m).tanh() / (xi * xi - 1.0);
            let (d, rings) = driven_mode(
                m,
                cylinder.radius_m,
                cylinder.depth_m,
                nu_m2_s,
                surface_factor,
                participation,
            )?;
            if m.n == 1 {
                oscillates = rings;
            }
            driven.push(d);
        }
        Ok(CylinderSlosh {
            cylinder,
            modes: list,
            driven,
            oscillates,
            push,
        })
    }

    /// The modes' wall elevations at `times` (s, ascending).
    pub fn history(&self, times: &[f64]) -> SloshHistory {
        SloshHistory {
            times: times.to_vec(),
            amplitudes: respond(&self.driven, &self.push.into(), times),
        }
    }

    /// Elevation at polar (r, θ) (θ from the push direction +x) given the modes' wall
    /// elevations `amps`, metres.
    pub fn elevation(&self, amps: &[f64], r: f64, theta: f64) -> f64 {
        let radius = self.cylinder.radius_m;
        self.modes
            .iter()
            .zip(amps)
            .map(|(m, a)| a * bessel_j(1, m.root * r / radius) / bessel_j(1, m.root))
            .sum::<f64>()
            * theta.cos()
    }

    /// Refuses a history whose wall elevation exceeds the freeboard (the liquid would spill) or
    /// the weakly nonlinear limit of the fundamental ([`super::nonlinear`]).
    pub fn check_linear(&self, history: &SloshHistory, freeboard_m: f64) -> Result<(), String> {
        let peak = (0..history.times.len())
            .map(|i| history.amplitudes.iter().map(|a| a[i]).sum::<f64>().abs())
            .fold(0.0, f64::max);
        let c = &self.cylinder;
        let k = self.modes[0].k;
        let limit = super::nonlinear::amplitude_limit_m(k, (k * c.depth_m).tanh());
        super::nonlinear::check_wall_peak(peak, freeboard_m, limit, "")
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::slosh::G;

    fn cup() -> Cylinder {
        Cylinder {
            radius_m: 0.05,
            depth_m: 0.05,
            sigma_n_m: 0.0,
            rho_kg_m3: 1000.0,
        }
    }

    #[test]
    fn a_steady_acceleration_tilts_the_surface_to_minus_a_x_over_g() {
        // Steady state of every mode: x_n = −Γ_n a / ω_n²; their sum is the tilted plane.
        let s = CylinderSlosh::new(
            cup(),
            1e-6,
            1.0,
            Push::Robot {
                distance_m: 0.01,
                duration_s: 1.0,
            },
            40,
        )
        .unwrap();
        let a = 1.0;
        let amps: Vec<f64> = s
            .modes
            .iter()
            .zip(&s.driven)
            .map(|(m, d)| -d.participation * a / (m.omega * m.omega))
            .collect();
        for r in [0.01, 0.025, 0.04] {
            let eta = s.elevation(&amps, r, 0.0);
            assert!(
                (eta / (-a * r / G) - 1.0).abs() < 0.01,
                "r {r}: {eta} vs {}",
                -a * r / G
            );
        }
    }

    /// Fits x(t) = e^{−γt}(A cos ωt + B sin ωt) to samples by scanning γ and ω (linear least
    /// squares for A, B at each), as an estimator would on a 30 Hz recording.
    fn fit_decay(t: &[f64], x: &[f64], omega0: f64) -> f64 {
        let residual = |g: f64, w: f64| {
            let (mut s11, mut s12, mut s22, mut b1, mut b2, mut yy) =
                (0.0, 0.0, 0.0, 0.0, 0.0, 0.0);
            for (ti, xi) in t.iter().zip(x) {
                let e = (-g * ti).exp();
                let (c, s) = (e * (w * ti).cos(), e * (w * ti).sin());
                s11 += c * c;
                s12 += c * s;
                s22 += s * s;
                b1 += c * xi;
                b2 += s * xi;
                yy += xi * xi;
            }
            let det = s11 * s22 - s12 * s12;
            let a = (b1 * s22 - b2 * s12) / det;
            let b = (s11 * b2 - s12 * b1) / det;
            yy - a * b1 - b * b2
        };
        let (mut g, mut w) = (0.1, omega0);
        let (mut dg, mut dw) = (0.1, 0.05 * omega0);
        for _ in 0..60 {
            let mut best = (residual(g, w), g, w);
            for (cg, cw) in [(g + dg, w), (g - dg, w), (g, w + dw), (g, w - dw)] {
                if cg > 0.0 {
                    let r = residual(cg, cw);
                    if r < best.0 {
                        best = (r, cg, cw);
                    }
                }
            }
            if best.1 == g && best.2 == w {
                dg *= 0.5;
                dw *= 0.5;
            }
            g = best.1;
            w = best.2;
        }
        g
    }

    #[test]
    fn a_free_decay_sampled_at_30_hz_fits_the_model_gamma() {
        for cst in [3.0, 20.0, 50.0] {
            let s = CylinderSlosh::new(
                cup(),
                cst * 1e-6,
                1.0,
                Push::Human {
                    distance_m: 0.01,
                    duration_s: 0.15,
                },
                6,
            )
            .unwrap();
            assert!(s.oscillates);
            // 30 Hz from 2 s (higher modes have died out) to 12 s.
            let times: Vec<f64> = (60..360).map(|i| i as f64 / 30.0).collect();
            let h = s.history(&times);
            let wall: Vec<f64> = (0..times.len())
                .map(|i| h.amplitudes.iter().map(|a| a[i]).sum())
                .collect();
            let gamma = fit_decay(&times, &wall, s.driven[0].omega);
            let model = s.driven[0].gamma;
            assert!(
                (gamma / model - 1.0).abs() < 0.05,
                "{cst} cSt: fitted {gamma} vs model {model}"
            );
            // The spatial variance of η over the surface: its envelope decays at 2γ. Compare the
            // mean variance over whole periods a few seconds apart.
            let variance = |amps: &[f64]| {
                let (mut sum, mut sq, mut n) = (0.0, 0.0, 0.0);
                for i in 1..=12 {
                    for j in 0..24 {
                        let r = 0.05 * i as f64 / 12.0;
                        let th = std::f64::consts::TAU * j as f64 / 24.0;
                        let e = s.elevation(amps, r, th);
                        // Area weights r dr dθ.
                        sum += e * r;
                        sq += e * e * r;
                        n += r;
                    }
                }
                sq / n - (sum / n).powi(2)
            };
            let period = std::f64::consts::TAU / s.driven[0].omega;
            let mean_var = |t0: f64| {
                let ts: Vec<f64> = (0..200).map(|k| t0 + period * k as f64 / 200.0).collect();
                let h = s.history(&ts);
                (0..ts.len())
                    .map(|i| variance(&h.amplitudes.iter().map(|a| a[i]).collect::<Vec<_>>()))
                    .sum::<f64>()
                    / ts.len() as f64
            };
            let (t0, t1) = (3.0, 6.0);
            let rate = (mean_var(t0) / mean_var(t1)).ln() / (t1 - t0);
            assert!(
                (rate / (2.0 * model) - 1.0).abs() < 0.05,
                "{cst} cSt: variance decays at {rate}, 2γ = {}",
                2.0 * model
            );
            // Volume: m = 1 modes carry no net volume (mean elevation zero).
            let amps: Vec<f64> = h.amplitudes.iter().map(|a| a[0]).collect();
            let mut mean = 0.0;
            let mut area = 0.0;
            for i in 0..200 {
                for j in 0..64 {
                    let r = 0.05 * (i as f64 + 0.5) / 200.0;
                    let th = std::f64::consts::TAU * (j as f64 + 0.5) / 64.0;
                    mean += s.elevation(&amps, r, th) * r;
                    area += r;
                }
            }
            assert!((mean / area).abs() < 1e-9, "mean elevation {}", mean / area);
        }
    }

    #[test]
    fn honey_creeps_and_a_violent_push_spills() {
        let honey = CylinderSlosh::new(
            cup(),
            5e-3,
            1.0,
            Push::Human {
                distance_m: 0.01,
                duration_s: 0.15,
            },
            4,
        )
        .unwrap();
        assert!(!honey.oscillates);
        let times: Vec<f64> = (0..300).map(|i| 0.15 + i as f64 / 30.0).collect();
        let h = honey.history(&times);
        // No ringing: the wall elevation never changes sign after the push.
        let wall: Vec<f64> = (0..times.len())
            .map(|i| h.amplitudes.iter().map(|a| a[i]).sum())
            .collect();
        let crossings = wall
            .windows(2)
            .filter(|w| w[0].signum() != w[1].signum() && w[0].abs() > 1e-9)
            .count();
        assert!(crossings <= 1, "{crossings} sign changes");
        // Water pushed 10 cm in 0.1 s rises far more than 2 cm at the wall.
        let water = CylinderSlosh::new(
            cup(),
            1e-6,
            1.0,
            Push::Human {
                distance_m: 0.1,
                duration_s: 0.1,
            },
            4,
        )
        .unwrap();
        let times: Vec<f64> = (0..90).map(|i| i as f64 / 30.0).collect();
        let err = water
            .check_linear(&water.history(&times), 0.02)
            .unwrap_err();
        assert!(err.contains("spill"), "{err}");
    }
}
