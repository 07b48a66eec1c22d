//! Sloshing over time: the modes of a real container (Rayleigh–Ritz), damped for its liquid,
//! driven by a `[slosh]` push, turned into the free surface of each frame.
//!
//! Damping of a general container uses the cylinder formula of [`super::damping`] for the
//! *equivalent cylinder* (the free surface's radius and the fill depth, with ξ solved from the
//! mode's λ = ξ tanh(ξ h / R)): exact for straight walls, an approximation for bowls (documented;
//! the boundary-layer area differs).

use super::container::FilledContainer;
use super::damping::driven_mode;
use super::desc::{PushKind, SloshDesc};
use super::excitation::{respond, DrivenMode, Motion, Push};
use super::modes::Mode;
use super::ritz::RitzModes;
use crate::geometry::free_surface::RadialWaves;
use crate::geometry::FreeSurface;
use std::sync::Arc;

/// The wall elevation of frame `i`: the highest point of the surface is at most Σ|x_n| (each
/// shape peaks near 1).
fn wall_peak(amps: &[Vec<f64>], i: usize) -> f64 {
    amps.iter().map(|a| a[i]).sum::<f64>().abs()
}

/// The sloshing model of one filled container under one push.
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
    /// The largest wall elevation the linear model accepts, metres: the weakly nonlinear limit
    /// of the fundamental ([`super::nonlinear`]).
    pub wall_limit_m: f64,
}

/// `distance_m` when neither it nor `peak_fraction` is given, metres.
const DEFAULT_DISTANCE_M: f32 = 0.02;
/// The longest push, metres.
const MAX_DISTANCE_M: f64 = 0.5;

fn invalid(field: &str, message: impl std::fmt::Display) -> String {
    format!("slosh.{field}: {message}")
}

/// The push's duration, seconds: as given, or the push kind's default.
fn duration_s(desc: &SloshDesc) -> f64 {
    desc.duration_s.unwrap_or(match desc.push {
        PushKind::Human => 0.15,
        PushKind::Robot => 0.6,
    }) as f64
}

/// Checks the numbers of a `[slosh]` table on their own (what needs no container or liquid);
/// returns (field inside `slosh`, problem). The scene loader calls it, so that these errors
/// carry the file's line and column.
pub fn check_desc(desc: &SloshDesc) -> Result<(), (&'static str, String)> {
    match (desc.distance_m, desc.peak_fraction) {
        (Some(_), Some(_)) => {
            return Err((
                "peak_fraction",
                "give either distance_m or peak_fraction, not both".into(),
            ))
        }
        (None, Some(f)) => {
            if !(f > 0.0 && f < 1.0) {
                return Err(("peak_fraction", format!("must lie in (0, 1) (got {f})")));
            }
        }
        (d, None) => {
            let d = d.unwrap_or(DEFAULT_DISTANCE_M) as f64;
            if !(d.is_finite() && d.abs() <= MAX_DISTANCE_M) {
                return Err((
                    "distance_m",
                    format!("must be finite and at most {MAX_DISTANCE_M} m (got {d})"),
                ));
            }
        }
    }
    let duration = duration_s(desc);
    if !(duration.is_finite() && duration > 0.0 && duration <= 30.0) {
        return Err((
            "duration_s",
            format!("must lie in (0, 30] s (got {duration})"),
        ));
    }
    if !(1..=12).contains(&desc.modes) {
        return Err(("modes", format!("must be 1–12 (got {})", desc.modes)));
    }
    let cs = desc.surface_factor;
    if !(cs.is_finite() && (1.0..=3.0).contains(&cs)) {
        return Err(("surface_factor", format!("must lie in [1, 3] (got {cs})")));
    }
    let dir = desc.direction_deg;
    if !(dir.is_finite() && (-3600.0..=3600.0).contains(&dir)) {
        return Err((
            "direction_deg",
            format!("must lie in [-3600, 3600] degrees (got {dir})"),
        ));
    }
    Ok(())
}

impl SloshPlan {
    /// Plans the sloshing of the liquid in `container` under `desc`; errors read
    /// `slosh.field: problem` (the scene's `SloshPlan::for_scene` locates them in its file).
    pub fn new(container: &FilledContainer, desc: &SloshDesc) -> Result<SloshPlan, String> {
        check_desc(desc).map_err(|(field, message)| invalid(field, message))?;
        let distance = match desc.peak_fraction {
            Some(_) => None,
            None => Some(desc.distance_m.unwrap_or(DEFAULT_DISTANCE_M) as f64),
        };
        let duration = duration_s(desc);
        let cs = desc.surface_factor as f64;
        let motion = |d: f64| {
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
            if desc.back_and_forth {
                Motion::BackAndForth(stroke)
            } else {
                Motion::Once(stroke)
            }
        };
        let push = motion(distance.unwrap_or(1.0));
        let modes = super::container::modes(container, 1, 20)?;
        let count = (desc.modes as usize).min(modes.lambdas.len());
        let rs = modes.surface_radius_m;
        let h = container.fill_height_m as f64;
        let nu = container.viscosity_cst as f64 * 1e-6;
        let mut driven = Vec::new();
        let mut oscillates = true;
        let mut wall_limit_m = f64::INFINITY;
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
            if i == 0 {
                // The equivalent cylinder's tanh(ξ h / R) is λ / ξ.
                wall_limit_m = super::nonlinear::amplitude_limit_m(xi / rs, (lambda / xi).min(1.0));
            }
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
        let mut plan = SloshPlan {
            push,
            direction: desc.direction_deg.to_radians(),
            modes,
            driven,
            oscillates,
            surface_z_m: container.surface_z_m,
            surface_radius_m: rs,
            freeboard_m: (container.inner_top_z_m - container.surface_z_m) as f64,
            wall_limit_m,
        };
        if let (None, Some(f)) = (distance, desc.peak_fraction) {
            // The response is linear in the distance: scale a 1 m push to the wanted peak.
            let per_metre = plan.response_peak_m(&plan.transient_times());
            let d = f as f64 * plan.peak_allowed_m() / per_metre;
            if !(d.is_finite() && d <= MAX_DISTANCE_M) {
                return Err(invalid(
                    "peak_fraction",
                    format!(
                        "the liquid hardly responds to this push ({:.2} mm at the wall per metre pushed): no distance up to {MAX_DISTANCE_M} m raises it to {:.1} mm",
                        per_metre * 1e3,
                        f as f64 * plan.peak_allowed_m() * 1e3
                    ),
                ));
            }
            plan.push = motion(d);
        }
        Ok(plan)
    }

    /// Times that cover the push and four periods of the fundamental after it at 2 ms, s:
    /// where the response peaks.
    fn transient_times(&self) -> Vec<f64> {
        let omega = self.driven.first().map_or(1.0, |m| m.omega.max(1e-3));
        let end = self.push.duration_s() + 4.0 * std::f64::consts::TAU / omega;
        (0..=(end / 2e-3).ceil() as usize)
            .map(|i| i as f64 * 2e-3)
            .collect()
    }

    /// The distance the container moves, metres (resolved from `peak_fraction` when given).
    pub fn distance_m(&self) -> f64 {
        self.push.push().distance_m()
    }

    /// Every mode's wall elevation at `times` (s), refusing a push that would spill or leave the
    /// weakly nonlinear limit [`SloshPlan::wall_limit_m`].
    pub fn amplitudes(&self, times: &[f64]) -> Result<Vec<Vec<f64>>, String> {
        let amps = respond(&self.driven, &self.push, times);
        let allowed = self.peak_allowed_m();
        for (i, &t) in times.iter().enumerate() {
            let peak = wall_peak(&amps, i);
            // The message (and its formatting) only for a refused frame.
            if peak > allowed {
                super::nonlinear::check_wall_peak(
                    peak,
                    self.freeboard_m,
                    self.wall_limit_m,
                    &format!(" at t = {t:.2} s"),
                )?;
            }
        }
        Ok(amps)
    }

    /// The largest wall elevation the push may raise without spilling or leaving the linear
    /// model, metres.
    pub fn peak_allowed_m(&self) -> f64 {
        self.wall_limit_m.min(self.freeboard_m)
    }

    /// The largest wall elevation of the modes' response at `times`, metres (no checks).
    pub fn response_peak_m(&self, times: &[f64]) -> f64 {
        let amps = respond(&self.driven, &self.push, times);
        (0..times.len())
            .map(|i| wall_peak(&amps, i))
            .fold(0.0, f64::max)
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scene::{load_text, Overrides, Scene};
    use std::path::Path;

    fn try_scene(container: &str, fill: f32, slosh: &str) -> Result<Scene, String> {
        let text = format!(
            "[container]\n{container}\n[liquid]\nname = \"milk\"\nfill_fraction = {fill}\n[camera]\nangle_from_vertical_deg = 30\ndistance_m = 0.6\n[render]\nwidth_px = 8\nheight_px = 6\nspp = 1\n[slosh]\npush = \"human\"\nduration_s = 0.2\n{slosh}\n"
        );
        load_text(
            &text,
            Path::new("t.toml"),
            Path::new("."),
            &Overrides::default(),
        )
        .map_err(|e| e.to_string())
    }

    fn scene(container: &str, fill: f32, slosh: &str) -> Scene {
        try_scene(container, fill, slosh).unwrap()
    }

    fn plan(s: &Scene) -> Result<SloshPlan, String> {
        SloshPlan::new(&s.filled_container(), s.desc.slosh.as_ref().unwrap())
    }

    fn frames() -> Vec<f64> {
        (0..300).map(|k| k as f64 / 30.0).collect()
    }

    #[test]
    fn a_peak_fraction_pushes_each_container_to_that_share_of_its_limit() {
        for (container, fill) in [
            (
                "kind = \"pot\"\nouter_radius_m = 0.055\nheight_m = 0.13",
                0.4,
            ),
            (
                "kind = \"pot\"\nouter_radius_m = 0.11\nheight_m = 0.13",
                0.85,
            ),
            (
                "kind = \"bowl\"\nrim_radius_m = 0.08\ndepth_m = 0.055",
                0.85,
            ),
        ] {
            let s = scene(container, fill, "peak_fraction = 0.7");
            let p = plan(&s).unwrap();
            let peak = p.response_peak_m(&p.transient_times());
            assert!(
                (peak / p.peak_allowed_m() - 0.7).abs() < 1e-6,
                "{container}: {peak} of {}",
                p.peak_allowed_m()
            );
            // The frames see that peak (to within their 33 ms sampling) and pass the checks.
            let amps = p.amplitudes(&frames()).unwrap();
            let seen = (0..300).map(|i| wall_peak(&amps, i)).fold(0.0, f64::max);
            assert!(
                seen <= peak * (1.0 + 1e-6) && seen > 0.9 * peak,
                "{seen} vs {peak}"
            );
            // The same push given as that distance gives the same plan.
            let d = p.distance_m();
            let q = plan(&scene(container, fill, &format!("distance_m = {d}"))).unwrap();
            assert!((q.response_peak_m(&q.transient_times()) - peak).abs() < 1e-5 * peak);
        }
    }

    #[test]
    fn the_limit_is_a_fifth_of_a_deep_pots_radius_and_smaller_in_a_shallow_bowl() {
        let pot = plan(&scene(
            "kind = \"pot\"\nouter_radius_m = 0.055\nheight_m = 0.13",
            0.85,
            "distance_m = 0.001",
        ))
        .unwrap();
        assert!((pot.wall_limit_m / pot.surface_radius_m - 0.2).abs() < 0.01);
        let bowl = plan(&scene(
            "kind = \"bowl\"\nrim_radius_m = 0.06\ndepth_m = 0.045",
            0.4,
            "distance_m = 0.001",
        ))
        .unwrap();
        assert!(
            bowl.wall_limit_m < 0.1 * bowl.surface_radius_m,
            "{}",
            bowl.wall_limit_m
        );
    }

    #[test]
    fn a_push_given_twice_or_a_fraction_out_of_range_is_refused_by_name() {
        let pot = "kind = \"pot\"\nouter_radius_m = 0.055\nheight_m = 0.13";
        // Refused on loading, at the key's line (18 is the first line after duration_s).
        let both = try_scene(pot, 0.5, "distance_m = 0.01\npeak_fraction = 0.5")
            .err()
            .unwrap();
        assert!(
            both.starts_with("t.toml:19:1: slosh.peak_fraction: ") && both.contains("not both"),
            "{both}"
        );
        for f in ["0.0", "1.0", "1.5", "-0.2"] {
            let e = try_scene(pot, 0.5, &format!("peak_fraction = {f}"))
                .err()
                .unwrap();
            assert!(
                e.starts_with("t.toml:18:1: slosh.peak_fraction: ") && e.contains("(0, 1)"),
                "{f}: {e}"
            );
        }
        // A distance past the limit names the limit.
        let e = plan(&scene(pot, 0.5, "distance_m = 0.03"))
            .unwrap()
            .amplitudes(&frames())
            .unwrap_err();
        assert!(e.contains("linear model's limit"), "{e}");
    }
}
