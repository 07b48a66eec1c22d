//! How far the linear modal model may be driven: the weakly nonlinear limit of a sloshing wave.
//!
//! Linear theory holds while the wave is gentle. Its first error is a shift of the frequency
//! with amplitude, which Tadjbakhsh & Keller (1960) give for standing gravity waves of amplitude
//! a and wavenumber k on liquid of depth h (T = tanh kh):
//!
//! ```text
//! ω / ω₀ = 1 + (k a)² (9 T⁻⁴ − 12 T⁻² − 3 − 2 T²) / 64
//! ```
//!
//! Deep liquid gives Rayleigh's −(ka)²/8 (the period lengthens); the bracket vanishes at the
//! critical depth kh ≈ 1.058 and grows as T⁻⁴ in shallow liquid, where a wave of a few
//! millimetres is already strongly nonlinear. The model accepts a wave while that shift stays
//! within [`MAX_FREQUENCY_SHIFT`] (2 %, the size of the damping model's own uncertainty) and its
//! steepness ka within [`MAX_STEEPNESS`] (a wave height H/λ = ka/π = 0.12, about half of Penney
//! & Price's limiting standing wave, 0.218, so that it never nears breaking where the bracket
//! vanishes).
//!
//! The formula is for plane (2-D) standing waves; applied to the fundamental m = 1 mode of a
//! container with k = ξ/R and T = tanh(ξ h/R) of its equivalent cylinder it is an estimate, not an
//! exact bound. For an upright cylinder of ample depth the limit is ka = 0.37, i.e. a wall
//! elevation of 20 % of the radius.

/// Largest accepted shift of the fundamental's frequency, relative.
pub const MAX_FREQUENCY_SHIFT: f64 = 0.02;
/// Largest accepted steepness k·a (wave height H/λ = 0.12).
pub const MAX_STEEPNESS: f64 = 0.37;

/// Tadjbakhsh & Keller's bracket 9 T⁻⁴ − 12 T⁻² − 3 − 2 T² for T = tanh kh.
pub fn tk_coefficient(tanh_kh: f64) -> f64 {
    let t2 = tanh_kh * tanh_kh;
    9.0 / (t2 * t2) - 12.0 / t2 - 3.0 - 2.0 * t2
}

/// Relative frequency shift ω/ω₀ − 1 of a standing wave of steepness `ka` on depth with
/// tanh(kh) = `tanh_kh`.
pub fn frequency_shift(ka: f64, tanh_kh: f64) -> f64 {
    ka * ka * tk_coefficient(tanh_kh) / 64.0
}

/// The largest amplitude (metres) of a standing wave of wavenumber `k` (1/m) on depth with
/// tanh(kh) = `tanh_kh` that the linear model accepts.
pub fn amplitude_limit_m(k: f64, tanh_kh: f64) -> f64 {
    let c = tk_coefficient(tanh_kh.clamp(1e-3, 1.0)).abs();
    let by_shift = if c > 0.0 {
        (64.0 * MAX_FREQUENCY_SHIFT / c).sqrt()
    } else {
        f64::INFINITY
    };
    by_shift.min(MAX_STEEPNESS) / k
}

/// Refuses a wall elevation `peak_m` (metres) above the `freeboard_m` to the rim (the liquid
/// would spill) or above the linear model's `limit_m` ([`amplitude_limit_m`]). `when` ends the
/// subject of the message (e.g. " at t = 0.52 s", or "").
pub fn check_wall_peak(
    peak_m: f64,
    freeboard_m: f64,
    limit_m: f64,
    when: &str,
) -> Result<(), String> {
    if peak_m > freeboard_m {
        return Err(format!(
            "the push raises the liquid {:.1} mm at the wall{when}, more than the {:.1} mm to the rim: it would spill (push more gently)",
            peak_m * 1e3,
            freeboard_m * 1e3
        ));
    }
    if peak_m > limit_m {
        return Err(format!(
            "the push raises the liquid {:.1} mm at the wall{when}, beyond the linear model's limit of {:.1} mm here (its frequency would shift by over {:.0} % or the wave steepen past k·a = {MAX_STEEPNESS}: push more gently)",
            peak_m * 1e3,
            limit_m * 1e3,
            100.0 * MAX_FREQUENCY_SHIFT,
        ));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_wall_peak_is_refused_by_the_rim_first_then_by_the_limit() {
        assert!(check_wall_peak(0.004, 0.01, 0.005, "").is_ok());
        let spill = check_wall_peak(0.012, 0.01, 0.02, " at t = 0.50 s").unwrap_err();
        assert!(spill.contains("12.0 mm at the wall at t = 0.50 s") && spill.contains("spill"));
        let spill_first = check_wall_peak(0.03, 0.01, 0.02, "").unwrap_err();
        assert!(spill_first.contains("spill"), "{spill_first}");
        let beyond = check_wall_peak(0.006, 0.01, 0.005, "").unwrap_err();
        assert!(
            beyond.contains("linear model's limit of 5.0 mm"),
            "{beyond}"
        );
    }

    #[test]
    fn deep_liquid_gives_rayleighs_shift_and_the_critical_depth_none() {
        // T → 1: −(ka)²/8.
        assert!((frequency_shift(0.3, 1.0) + 0.09 / 8.0).abs() < 1e-12);
        // The bracket changes sign at kh ≈ 1.058 (Tadjbakhsh & Keller's critical depth).
        let (mut lo, mut hi) = (0.5f64, 2.0f64);
        for _ in 0..60 {
            let mid = 0.5 * (lo + hi);
            if tk_coefficient(mid.tanh()) > 0.0 {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        assert!((lo - 1.058).abs() < 2e-3, "critical kh {lo}");
    }

    #[test]
    fn the_limit_is_a_fifth_of_a_deep_cylinders_radius_and_shrinks_in_shallow_liquid() {
        let r = 0.05;
        let k = 1.8412 / r;
        // Deep (kh = 3): the steepness cap binds, a = 0.37/k = 0.2 R.
        let deep = amplitude_limit_m(k, 3.0f64.tanh());
        assert!((deep / r - 0.201).abs() < 0.002, "{deep}");
        // Shallow (kh = 0.5): the shift binds; at that amplitude it is exactly 2 %.
        let t = 0.5f64.tanh();
        let shallow = amplitude_limit_m(k, t);
        assert!(shallow < 0.3 * deep, "{shallow} vs {deep}");
        assert!((frequency_shift(k * shallow, t) - MAX_FREQUENCY_SHIFT).abs() < 1e-12);
    }
}
