//! A scene's sloshing over time: the modes of its own container (Rayleigh–Ritz), damped for its
//! liquid, driven by the `[slosh]` push, turned into the free surface of each frame.
//!
//! Damping of a general container uses the cylinder formula of [`super::damping`] for the
//! *equivalent cylinder* (the free surface's radius and the fill depth, with ξ solved from the
//! mode's λ = ξ tanh(ξ h / R)): exact for straight walls, an approximation for bowls (documented;
//! the boundary-layer area differs).

use super::damping::driven_mode;
use super::excitation::{respond, DrivenMode, Motion, Push};
use super::modes::Mode;
use super::ritz::RitzModes;
use crate::geometry::free_surface::RadialWaves;
use crate::geometry::FreeSurface;
use crate::scene::desc::{PushKind, SloshDesc};
use crate::scene::Scene;
use std::sync::Arc;

/// The sloshing model of one scene.
#[derive(Clone, Debug)]
pub struct SloshPlan {
    /// How the container moves.
    pub push: Motion,
    /// Its direction, radians from +x.
    pub direction: f32,
    /// The container's m = 1 modes.
    pub modes: RitzModes,
    /// Their oscillators (as many as used).
    pub driven: Vec<DrivenMode>,
    /// Whether the liquid rings (false: overdamped, e.g. honey).
    pub oscillates: bool,
    /// Mean surface height, metres.
    pub surface_z_m: f32,
    /// Free-surface radius, metres.
    pub surface_radius_m: f64,
    /// Height from the mean surface to the top of the inner wall, metres (spill limit).
    pub freeboard_m: f64,
}

fn invalid(field: &str, message: impl std::fmt::Display) -> String {
    format!("slosh.{field}: {message}")
}

impl SloshPlan {
    /// Plans the sloshing of `scene` under `desc`.
    pub fn new(scene: &Scene, desc: &SloshDesc) -> Result<SloshPlan, String> {
        let d = desc.distance_m as f64;
        if !(d.is_finite() && d.abs() <= 0.5) {
            return Err(invalid(
                "distance_m",
                format!("must be finite and at most 0.5 m (got {d})"),
            ));
        }
        let duration = desc.duration_s.unwrap_or(match desc.push {
            PushKind::Human => 0.15,
            PushKind::Robot => 0.6,
        }) as f64;
        if !(duration.is_finite() && duration > 0.0 && duration <= 30.0) {
            return Err(invalid(
                "duration_s",
                format!("must lie in (0, 30] s (got {duration})"),
            ));
        }
        if !(1..=12).contains(&desc.modes) {
            return Err(invalid(
                "modes",
                format!("must be 1–12 (got {})", desc.modes),
            ));
        }
        let cs = desc.surface_factor as f64;
        if !(cs.is_finite() && (1.0..=3.0).contains(&cs)) {
            return Err(invalid(
                "surface_factor",
                format!("must lie in [1, 3] (got {cs})"),
            ));
        }
        if !desc.direction_deg.is_finite() {
            return Err(invalid("direction_deg", "must be finite"));
        }
        let stroke = match desc.push {
            PushKind::Human => Push::Human {
                distance_m: d,
                duration_s: duration,
            },
            PushKind::Robot => Push::Robot {
                distance_m: d,
                duration_s: duration,
            },
        };
        let push = if desc.back_and_forth {
            Motion::BackAndForth(stroke)
        } else {
            Motion::Once(stroke)
        };
        let modes = super::container::scene_modes(scene, 1, 20)?;
        let count = (desc.modes as usize).min(modes.lambdas.len());
        let rs = modes.surface_radius_m;
        let h = scene.fill.fill_height_m as f64;
        let liquid = scene.liquid;
        let nu = liquid.viscosity_cst as f64 * 1e-6;
        let mut driven = Vec::new();
        let mut oscillates = true;
        for i in 0..count {
            let lambda = modes.lambdas[i];
            let omega = modes.omega(i);
            // Equivalent cylinder: ξ with ξ tanh(ξ h / R) = λ (bisection; ξ ≥ λ).
            let (mut lo, mut hi) = (lambda, lambda / (h / rs).min(1.0).tanh().max(1e-6) + 1.0);
            for _ in 0..100 {
                let mid = 0.5 * (lo + hi);
                if mid * (mid * h / rs).tanh() < lambda {
                    lo = mid;
                } else {
                    hi = mid;
                }
            }
            let xi = 0.5 * (lo + hi);
            let mode = Mode {
                m: 1,
                n: i as u32 + 1,
                k: xi / rs,
                root: xi,
                omega,
            };
            let participation = modes.participation(i);
            let (d, rings) = driven_mode(&mode, rs, h, nu, cs, participation)?;
            if i == 0 {
                oscillates = rings;
            }
            driven.push(d);
        }
        Ok(SloshPlan {
            push,
            direction: desc.direction_deg.to_radians(),
            modes,
            driven,
            oscillates,
            surface_z_m: scene.fill.surface_z_m,
            surface_radius_m: rs,
            freeboard_m: (scene.container.inner_top_z_m - scene.fill.surface_z_m) as f64,
        })
    }

    /// Every mode's wall elevation at `times` (s), refusing a push that would spill or leave the
    /// linear regime (10 % of the surface radius).
    pub fn amplitudes(&self, times: &[f64]) -> Result<Vec<Vec<f64>>, String> {
        let amps = respond(&self.driven, &self.push, times);
        for i in 0..times.len() {
            // The highest point of the surface is at most Σ|x_n| (each shape peaks near 1).
            let peak: f64 = amps.iter().map(|a| a[i]).sum::<f64>().abs();
            if peak > self.freeboard_m {
                return Err(format!(
                    "the push raises the liquid {:.1} mm at the wall at t = {:.2} s, more than the {:.1} mm to the rim: it would spill (push more gently)",
                    peak * 1e3,
                    times[i],
                    self.freeboard_m * 1e3
                ));
            }
            if peak > 0.1 * self.surface_radius_m {
                return Err(format!(
                    "the push raises the liquid {:.1} mm at the wall, beyond the linear model's limit (10 % of the {:.0} mm surface radius)",
                    peak * 1e3,
                    self.surface_radius_m * 1e3
                ));
            }
        }
        Ok(amps)
    }

    /// Where the container's axis is at time `t` (it starts at the origin), metres.
    pub fn offset_at(&self, t: f64) -> glam::Vec2 {
        let d = self.push.displacement(t) as f32;
        glam::Vec2::new(self.direction.cos(), self.direction.sin()) * d
    }

    /// The free surface for the modes' wall elevations `amps`, centred on `centre`. The crest
    /// faces away from the push (the liquid lags behind the container), which the sign of Γ
    /// carries.
    pub fn surface(&self, amps: &[f64], centre: glam::Vec2) -> FreeSurface {
        let modes = self.modes.clone();
        let amps = amps.to_vec();
        let profile = move |r: f64| {
            (0..amps.len())
                .map(|i| amps[i] * modes.shape(i, r))
                .sum::<f64>()
        };
        let mut waves = RadialWaves::from_profile(
            profile,
            (self.surface_radius_m * 1.05) as f32,
            self.direction,
            512,
        );
        waves.centre = centre.to_array();
        FreeSurface::Waves {
            z_m: self.surface_z_m,
            waves: Arc::new(waves),
        }
    }

    /// Spatial variance of the elevation over the free surface, m² (paper 2's σ² of a perfect
    /// sensor): ½ ∫ A(r)² r dr / ∫ r dr for an m = 1 surface (cos² averages to ½).
    pub fn surface_variance(&self, amps: &[f64]) -> f64 {
        let (x, w) = super::ritz::gauss_legendre(32);
        let rs = self.surface_radius_m;
        let (mut num, mut den) = (0.0, 0.0);
        for (xj, wj) in x.iter().zip(&w) {
            let r = 0.5 * (1.0 + xj) * rs;
            let a: f64 = (0..amps.len())
                .map(|i| amps[i] * self.modes.shape(i, r))
                .sum();
            num += wj * a * a * r;
            den += wj * r;
        }
        0.5 * num / den
    }
}
