//! Pushes: the container's lateral displacement over time, and the forced damped oscillator each
//! mode obeys in the container's frame,
//!
//! ```text
//! ẍ_n + 2 γ_n ẋ_n + ω_n² x_n = −Γ_n a(t),
//! ```
//!
//! x_n the mode's elevation at the wall (m), a(t) the container's acceleration. For an upright
//! cylinder Γ_n = 2 ξ_n tanh(ξ_n h/R) / (ξ_n² − 1) (only m = 1 modes couple to a lateral push): it
//! expands the tilted plane −a x / g of a steady acceleration into the Bessel modes.

/// A lateral push of the container along +x: displacement `distance_m` over `duration_s`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Push {
    /// A human push: near-ballistic, bang-bang acceleration (constant +a for the first half,
    /// −a for the second; the jerk is unbounded at the switches).
    Human {
        /// Distance moved, m.
        distance_m: f64,
        /// Duration, s.
        duration_s: f64,
    },
    /// A robot push: the minimum-jerk profile x = D (10 s³ − 15 s⁴ + 6 s⁵), s = t/T (paper 2 §VII:
    /// jerk-limited).
    Robot {
        /// Distance moved, m.
        distance_m: f64,
        /// Duration, s.
        duration_s: f64,
    },
}

impl Push {
    /// Checks the numbers.
    pub fn check(&self) -> Result<(), String> {
        let (d, t) = self.params();
        if !(d.is_finite() && t.is_finite() && t > 0.0) {
            return Err(format!(
                "a push needs a finite distance and a positive duration (got {d} m over {t} s)"
            ));
        }
        Ok(())
    }

    fn params(&self) -> (f64, f64) {
        match *self {
            Push::Human {
                distance_m,
                duration_s,
            }
            | Push::Robot {
                distance_m,
                duration_s,
            } => (distance_m, duration_s),
        }
    }

    /// How long the push lasts, s.
    pub fn duration_s(&self) -> f64 {
        self.params().1
    }

    /// How far the container moves, metres.
    pub fn distance_m(&self) -> f64 {
        self.params().0
    }

    /// Container displacement at time t, m.
    pub fn displacement(&self, t: f64) -> f64 {
        let (d, dur) = self.params();
        let s = (t / dur).clamp(0.0, 1.0);
        match self {
            Push::Human { .. } => {
                if s < 0.5 {
                    2.0 * d * s * s
                } else {
                    d * (1.0 - 2.0 * (1.0 - s) * (1.0 - s))
                }
            }
            Push::Robot { .. } => d * s.powi(3) * (10.0 - 15.0 * s + 6.0 * s * s),
        }
    }

    /// Container acceleration at time t, m/s².
    pub fn acceleration(&self, t: f64) -> f64 {
        let (d, dur) = self.params();
        if !(0.0..=dur).contains(&t) {
            return 0.0;
        }
        let s = t / dur;
        match self {
            Push::Human { .. } => {
                let a = 4.0 * d / (dur * dur);
                if s < 0.5 {
                    a
                } else {
                    -a
                }
            }
            Push::Robot { .. } => d / (dur * dur) * (60.0 * s - 180.0 * s * s + 120.0 * s.powi(3)),
        }
    }
}

/// How the container moves: one stroke of a [`Push`], or the stroke and its mirror back to the
/// start (paper 2's "fast acceleration/deceleration back and forth movement").
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Motion {
    /// The stroke alone: the container ends `distance_m` away.
    Once(Push),
    /// The stroke, then the same stroke reversed: the container ends where it started.
    BackAndForth(Push),
}

impl From<Push> for Motion {
    fn from(p: Push) -> Motion {
        Motion::Once(p)
    }
}

impl Motion {
    /// The stroke.
    pub fn push(&self) -> &Push {
        match self {
            Motion::Once(p) | Motion::BackAndForth(p) => p,
        }
    }

    /// How long the motion lasts, s.
    pub fn duration_s(&self) -> f64 {
        match self {
            Motion::Once(p) => p.duration_s(),
            Motion::BackAndForth(p) => 2.0 * p.duration_s(),
        }
    }

    /// Container displacement at time t, m.
    pub fn displacement(&self, t: f64) -> f64 {
        match self {
            Motion::Once(p) => p.displacement(t),
            Motion::BackAndForth(p) => {
                let (d, dur) = p.params();
                if t <= dur {
                    p.displacement(t)
                } else {
                    d - p.displacement(t - dur)
                }
            }
        }
    }

    /// Container acceleration at time t, m/s².
    pub fn acceleration(&self, t: f64) -> f64 {
        match self {
            Motion::Once(p) => p.acceleration(t),
            Motion::BackAndForth(p) => {
                let dur = p.duration_s();
                if t <= dur {
                    p.acceleration(t)
                } else {
                    -p.acceleration(t - dur)
                }
            }
        }
    }

    /// Times where the acceleration may jump (the integrator steps onto them), s.
    fn switches(&self) -> Vec<f64> {
        let dur = self.push().duration_s();
        let strokes = if matches!(self, Motion::Once(_)) {
            1
        } else {
            2
        };
        (1..=2 * strokes).map(|k| 0.5 * dur * k as f64).collect()
    }
}

/// One driven mode: ẍ + 2γẋ + ω²x = −Γ a(t).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DrivenMode {
    /// Natural angular frequency (with the boundary-layer shift), rad/s.
    pub omega: f64,
    /// Amplitude decay rate, 1/s.
    pub gamma: f64,
    /// Participation factor Γ (dimensionless).
    pub participation: f64,
}

/// Integrates the modes through `motion` from rest, returning each mode's wall elevation at
/// `times` (ascending, s). Classical RK4 with steps ≤ 1 ms and ≤ 1/50 of the fastest period;
/// the motion's switch points fall on step boundaries.
pub fn respond(modes: &[DrivenMode], motion: &Motion, times: &[f64]) -> Vec<Vec<f64>> {
    let fastest = modes.iter().map(|m| m.omega).fold(1.0, f64::max);
    let max_dt = (std::f64::consts::TAU / fastest / 50.0).min(1e-3);
    let switches = motion.switches();
    let mut out = vec![Vec::with_capacity(times.len()); modes.len()];
    for (k, m) in modes.iter().enumerate() {
        let f = |t: f64, x: f64, v: f64| {
            (
                v,
                -2.0 * m.gamma * v
                    - m.omega * m.omega * x
                    - m.participation * motion.acceleration(t),
            )
        };
        let (mut t, mut x, mut v) = (0.0f64, 0.0f64, 0.0f64);
        for &target in times {
            while t < target - 1e-12 {
                // Stop at every switch of the acceleration, so no step straddles a jump.
                let mut stop = target;
                for &edge in &switches {
                    if t < edge - 1e-12 && edge < stop {
                        stop = edge;
                    }
                }
                let h = (stop - t).min(max_dt);
                let mid = t + 0.5 * h - 1e-12 * h; // evaluate a(t) inside the step
                let (k1x, k1v) = f(t + 1e-12 * h, x, v);
                let (k2x, k2v) = f(mid, x + 0.5 * h * k1x, v + 0.5 * h * k1v);
                let (k3x, k3v) = f(mid, x + 0.5 * h * k2x, v + 0.5 * h * k2v);
                let (k4x, k4v) = f(t + h - 1e-12 * h, x + h * k3x, v + h * k3v);
                x += h / 6.0 * (k1x + 2.0 * k2x + 2.0 * k3x + k4x);
                v += h / 6.0 * (k1v + 2.0 * k2v + 2.0 * k3v + k4v);
                t += h;
            }
            out[k].push(x);
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pushes_move_the_container_by_their_distance_and_start_and_end_at_rest() {
        for push in [
            Push::Human {
                distance_m: 0.03,
                duration_s: 0.2,
            },
            Push::Robot {
                distance_m: 0.03,
                duration_s: 0.8,
            },
        ] {
            push.check().unwrap();
            let (_, dur) = push.params();
            assert!(push.displacement(0.0).abs() < 1e-15);
            assert!((push.displacement(dur) - 0.03).abs() < 1e-12);
            // The acceleration integrates twice to the displacement (trapezoid, fine steps).
            let n = 20_000;
            let h = dur / n as f64;
            let (mut v, mut x) = (0.0, 0.0);
            for i in 0..n {
                let t = i as f64 * h;
                let a = 0.5 * (push.acceleration(t + 1e-9) + push.acceleration(t + h - 1e-9));
                x += v * h + 0.5 * a * h * h;
                v += a * h;
            }
            assert!(v.abs() < 1e-6, "ends at rest: {v}");
            assert!((x - 0.03).abs() < 1e-5, "{x}");
        }
        assert!(Push::Robot {
            distance_m: 0.03,
            duration_s: 0.0
        }
        .check()
        .is_err());
    }

    #[test]
    fn back_and_forth_returns_to_the_start_and_ends_at_rest() {
        for push in [
            Push::Human {
                distance_m: 0.01,
                duration_s: 0.2,
            },
            Push::Robot {
                distance_m: 0.01,
                duration_s: 0.6,
            },
        ] {
            let m = Motion::BackAndForth(push);
            let dur = push.duration_s();
            assert!((m.duration_s() - 2.0 * dur).abs() < 1e-15);
            assert!((m.displacement(dur) - 0.01).abs() < 1e-12, "out");
            assert!(m.displacement(2.0 * dur).abs() < 1e-12, "and back");
            // The acceleration integrates twice to the displacement; the velocity ends at zero.
            let n = 40_000;
            let h = 2.0 * dur / n as f64;
            let (mut v, mut x) = (0.0, 0.0);
            for i in 0..n {
                let t = i as f64 * h;
                let a = 0.5 * (m.acceleration(t + 1e-9) + m.acceleration(t + h - 1e-9));
                x += v * h + 0.5 * a * h * h;
                v += a * h;
                if (i + 1) % 10_000 == 0 {
                    let want = m.displacement(t + h);
                    assert!((x - want).abs() < 1e-5, "t {}: {x} vs {want}", t + h);
                }
            }
            assert!(v.abs() < 1e-6 && x.abs() < 1e-5, "{v} {x}");
        }
    }

    #[test]
    fn a_free_oscillator_decays_at_gamma_and_rings_at_omega() {
        // After a push, x(t) ∝ e^{−γt} cos(ω_d t + φ): compare with the closed form.
        let m = DrivenMode {
            omega: 18.5,
            gamma: 0.3,
            participation: 1.0,
        };
        let push = Push::Human {
            distance_m: 0.01,
            duration_s: 0.1,
        };
        let times: Vec<f64> = (0..300).map(|i| 0.1 + i as f64 / 30.0).collect();
        let x = &respond(&[m], &push.into(), &times)[0];
        // State right after the push from the first two samples is not needed: fit the decay of
        // successive peaks of |x| instead.
        let wd = (m.omega * m.omega - m.gamma * m.gamma).sqrt();
        let fine: Vec<f64> = (0..20_000).map(|i| 0.1 + i as f64 * 5e-4).collect();
        let xf = &respond(&[m], &push.into(), &fine)[0];
        let peaks: Vec<(f64, f64)> = (1..xf.len() - 1)
            .filter(|&i| xf[i].abs() > xf[i - 1].abs() && xf[i].abs() >= xf[i + 1].abs())
            .map(|i| (fine[i], xf[i].abs().ln()))
            .collect();
        let n = peaks.len() as f64;
        let (st, sy) = peaks.iter().fold((0.0, 0.0), |a, p| (a.0 + p.0, a.1 + p.1));
        let (mt, my) = (st / n, sy / n);
        let slope = peaks.iter().map(|p| (p.0 - mt) * (p.1 - my)).sum::<f64>()
            / peaks.iter().map(|p| (p.0 - mt).powi(2)).sum::<f64>();
        assert!(
            (-slope / m.gamma - 1.0).abs() < 0.01,
            "decay {} vs {}",
            -slope,
            m.gamma
        );
        // Peak spacing is half a damped period.
        let spacing = (peaks.last().unwrap().0 - peaks[0].0) / (n - 1.0);
        assert!((spacing / (std::f64::consts::PI / wd) - 1.0).abs() < 0.01);
        assert_eq!(x.len(), 300);
    }
}
