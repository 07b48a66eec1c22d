//! Paper 2 §V-A: the trigger that crops d_raw out of σ\[t\], the cut-off heuristic and the
//! exponential fit α e^(−k t) by log-linear regression with an SVD pseudo-inverse.

use anyhow::{bail, Result};
use nalgebra::{DMatrix, DVector};

/// Paper 2's N_raw: frames kept after the trigger (≈ 17 s at 30 Hz).
pub const N_RAW: usize = 500;
/// Gaussian bandwidth of σ_blurred, samples.
pub const BLUR_SAMPLES: f64 = 10.0;
/// The fit looks at most this many samples.
pub const FIT_WINDOW: usize = 250;

/// Where σ settles after the push: the sensor's noise floor under a liquid at rest.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Baseline {
    /// The settled level, mm²: the minimum of σ_blurred after σ_blurred's peak; 0 where σ is
    /// still falling at the end (the floor lies below what the recording shows).
    pub level: f64,
    /// σ_blurred's peak, mm².
    pub peak_blurred: f64,
    /// The standard deviation of σ over the last frames, mm² (the floor's own flicker).
    pub flicker: f64,
    /// Whether σ levelled off: the median of the last `tail` frames is at least 0.9 of the
    /// median of the `tail` frames before them (the tails' medians scatter by a few % on a flat
    /// floor; σ is itself noisy).
    pub settled: bool,
    /// Frames in each tail: min(100, half the recording).
    pub tail: usize,
    /// The medians of the last tail and of the one before it, mm².
    pub medians: (f64, f64),
}

/// The baseline of `sigma` ([`Baseline`]). Offline: it reads the whole recording, which must
/// run on until the surface settles anyway (N_raw frames after the trigger).
pub fn baseline(sigma: &[f64]) -> Baseline {
    let median = |x: &[f64]| {
        let mut x = x.to_vec();
        x.sort_by(f64::total_cmp);
        x.get(x.len() / 2).copied().unwrap_or(0.0)
    };
    let n = sigma.len();
    let tail = (n / 2).min(100);
    let medians = (
        median(&sigma[n - tail..]),
        median(&sigma[n - 2 * tail..n - tail]),
    );
    let settled = tail > 0 && medians.0 >= 0.9 * medians.1;
    let blurred = gaussian_blur(sigma, BLUR_SAMPLES);
    let top = (0..n).max_by(|i, j| blurred[*i].total_cmp(&blurred[*j]));
    let peak_blurred = top.map_or(0.0, |i| blurred[i]);
    let level = match top {
        Some(i) if settled => blurred[i..].iter().copied().fold(f64::INFINITY, f64::min),
        _ => 0.0,
    };
    let last = &sigma[n - tail..];
    let mean = last.iter().sum::<f64>() / tail.max(1) as f64;
    let flicker =
        (last.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / tail.max(1) as f64).sqrt();
    Baseline {
        level,
        peak_blurred,
        flicker,
        settled,
        tail,
        medians,
    }
}

/// The recording trigger with a threshold that follows the signal over its baseline:
/// θ_t = max(`floor`, b + `rho` × (max σ[..=t] − b)), b the level σ settles to ([`baseline`]);
/// it fires at the first frame at which σ, having exceeded θ_t, falls under it. `rho` = 0 with
/// b = 0 is the paper's fixed θ_sigma = `floor` ([`trigger`]). A fixed threshold waits for the
/// largest pushes' σ to decay all the way down to it (hundreds of frames for milk in a pot,
/// whose peak σ is ten times a small bowl's), so trained models use a relative `rho`
/// (default [`super::TRIGGER_RHO`] = 0.8): the crop starts where σ's rise over the sensor's noise
/// floor has fallen to that fraction of its peak, for every container alike.
/// Measuring the rise from the floor, not from 0, lets pushes that lift σ less than twice over
/// the floor (small bowls at low fill) trigger too; a rise under 3 × the floor's flicker is no
/// push at all.
pub fn trigger_relative(sigma: &[f64], floor: f64, rho: f64) -> Result<usize> {
    fire(sigma, floor, rho).map(|(t, _)| t)
}

/// [`trigger_relative`]'s frame and the threshold θ_t it fired at, mm².
fn fire(sigma: &[f64], floor: f64, rho: f64) -> Result<(usize, f64)> {
    let b = baseline(sigma);
    if b.settled && b.peak_blurred - b.level < 3.0 * b.flicker {
        bail!(
            "σ never lifts clear of the sensor's noise floor: σ_blurred peaks {:.4} mm² over its settled level {:.4} mm², under 3 × the floor's flicker ({:.4} mm²)",
            b.peak_blurred - b.level,
            b.level,
            b.flicker
        );
    }
    let (mut peak, mut armed) = (0.0f64, false);
    for (t, &s) in sigma.iter().enumerate() {
        peak = peak.max(s);
        let theta = floor.max(b.level + rho * (peak - b.level));
        if s > theta {
            armed = true;
        } else if armed && s < theta {
            return Ok((t, theta));
        }
    }
    if !armed {
        bail!("the trigger never fires: σ peaks at {peak:.4} mm², under θ_sigma = {floor:.4} mm²");
    }
    let theta = floor.max(b.level + rho * (peak - b.level));
    bail!(
        "the trigger never re-arms: σ stays above {theta:.4} mm² to the end (peak {peak:.4} mm², median of the last {} frames {:.4} mm²): {}",
        b.tail,
        b.medians.0,
        if b.settled {
            "σ levels off above the threshold"
        } else {
            "σ is still falling: the sequence is too short for the liquid to settle"
        }
    )
}

/// The paper's recording trigger: the first frame at which σ, having exceeded `theta`, falls
/// under it again (the push's own transient is cut off). `Err` names what did not happen.
pub fn trigger(sigma: &[f64], theta: f64) -> Result<usize> {
    let Some(on) = sigma.iter().position(|s| *s > theta) else {
        let peak = sigma.iter().copied().fold(0.0, f64::max);
        bail!("the trigger never fires: σ peaks at {peak:.4} mm², under θ_sigma = {theta:.4} mm²");
    };
    let Some(off) = sigma[on..].iter().position(|s| *s < theta) else {
        bail!("the trigger never re-arms: σ stays above θ_sigma = {theta:.4} mm² after frame {on}");
    };
    Ok(on + off)
}

/// d_raw: the `n_raw` samples of σ from the trigger ([`trigger_relative`]) on, divided by the
/// threshold the trigger fired at. Paper 2's fixed θ_sigma makes every d_raw start at θ ("the
/// amplitude α is implicitly normalized by the data-recording mechanism"); with the threshold
/// following the peak, dividing by it keeps that property (d_raw starts at 1 whatever the push).
pub fn crop(sigma: &[f64], floor: f64, rho: f64, n_raw: usize) -> Result<(usize, Vec<f64>)> {
    let (start, theta) = fire(sigma, floor, rho)?;
    if start + n_raw > sigma.len() {
        bail!(
            "the sequence is too short: the trigger fires at frame {start}, and N_raw = {n_raw} more frames need {} (it has {})",
            start + n_raw,
            sigma.len()
        );
    }
    Ok((
        start,
        sigma[start..start + n_raw]
            .iter()
            .map(|s| s / theta)
            .collect(),
    ))
}

/// Gaussian smoothing with standard deviation `s` samples (truncated at 3 s, weights
/// renormalised at the ends).
pub fn gaussian_blur(x: &[f64], s: f64) -> Vec<f64> {
    let r = (3.0 * s).ceil() as i64;
    let w: Vec<f64> = (-r..=r)
        .map(|k| (-0.5 * (k as f64 / s).powi(2)).exp())
        .collect();
    (0..x.len() as i64)
        .map(|i| {
            let (mut num, mut den) = (0.0, 0.0);
            for k in -r..=r {
                let j = i + k;
                if j >= 0 && (j as usize) < x.len() {
                    let wk = w[(k + r) as usize];
                    num += wk * x[j as usize];
                    den += wk;
                }
            }
            num / den
        })
        .collect()
}

/// The fitted decay of one d_raw.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DecayFit {
    /// Decay rate k, per frame.
    pub k: f64,
    /// Amplitude α (mm², unused by the features).
    pub alpha: f64,
    /// t_min = min(N_raw / 2, argmin σ_blurred) over the first 250 samples.
    pub t_min: usize,
    /// t_cutoff = 0.75 t_min: samples 1 … t_cutoff are fitted.
    pub t_cutoff: usize,
}

/// The paper's fit: σ_blurred, t_min, t_cutoff = 0.75 t_min, then log σ\[t\] = log α − k t over
/// t = 1 … t_cutoff by the SVD pseudo-inverse of M = [1, t]. Samples with σ ≤ 0 (no log) are
/// left out.
pub fn fit_decay(d_raw: &[f64]) -> Result<DecayFit> {
    let window = &d_raw[..d_raw.len().min(FIT_WINDOW)];
    let blurred = gaussian_blur(window, BLUR_SAMPLES);
    let argmin = blurred
        .iter()
        .enumerate()
        .min_by(|a, b| a.1.total_cmp(b.1))
        .map_or(0, |(i, _)| i);
    let t_min = (d_raw.len() / 2).min(argmin);
    let t_cutoff = (0.75 * t_min as f64) as usize;
    let points: Vec<(f64, f64)> = (1..=t_cutoff.min(d_raw.len() - 1))
        .filter(|&t| d_raw[t] > 0.0)
        .map(|t| (t as f64, d_raw[t].ln()))
        .collect();
    if points.len() < 3 {
        bail!(
            "too few samples to fit the decay (t_cutoff = {t_cutoff}, {} positive samples)",
            points.len()
        );
    }
    let m = DMatrix::from_fn(
        points.len(),
        2,
        |i, j| if j == 0 { 1.0 } else { points[i].0 },
    );
    let y = DVector::from_iterator(points.len(), points.iter().map(|p| p.1));
    let pinv = m
        .svd(true, true)
        .pseudo_inverse(1e-12)
        .map_err(|e| anyhow::anyhow!("the decay fit's pseudo-inverse failed: {e}"))?;
    let x = pinv * y;
    Ok(DecayFit {
        k: -x[1],
        alpha: x[0].exp(),
        t_min,
        t_cutoff,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng::SampleRng;

    #[test]
    fn the_fit_recovers_the_decay_of_a_noisy_damped_signal() {
        // σ of a damped sloshing mode: α e^(−k t)(1 + ripple) with 2 % multiplicative noise;
        // k within 2 % (the acceptance).
        for k in [0.01, 0.03, 0.06] {
            let mut rng = SampleRng::new(3, 0, (k * 1e3) as u32, 0);
            let d: Vec<f64> = (0..N_RAW)
                .map(|t| {
                    let t = t as f64;
                    let ripple = 0.05 * (0.9 * t).cos();
                    let noise = 0.02 * rng.next_gaussian() as f64;
                    4.0 * (-k * t).exp() * (1.0 + ripple + noise)
                })
                .collect();
            let fit = fit_decay(&d).unwrap();
            assert!(
                (fit.k / k - 1.0).abs() < 0.02,
                "k = {k}: fitted {} (t_cutoff {})",
                fit.k,
                fit.t_cutoff
            );
            assert!(fit.t_cutoff > 10 && fit.t_cutoff <= 187);
        }
    }

    #[test]
    fn the_trigger_fires_when_sigma_falls_back_under_the_threshold() {
        let sigma = [0.0, 0.1, 2.0, 5.0, 3.0, 0.9, 0.5, 0.2, 0.1, 0.05];
        assert_eq!(trigger(&sigma, 1.0).unwrap(), 5);
        // The relative trigger with ρ = 0 is the paper's; with ρ = ½ it fires once σ has halved
        // from its peak (5 → under 2.5 at frame 5 … here 0.9, since 3.0 is still above).
        assert_eq!(trigger_relative(&sigma, 1.0, 0.0).unwrap(), 5);
        assert_eq!(trigger_relative(&sigma, 0.01, 0.5).unwrap(), 5);
        assert_eq!(trigger_relative(&sigma, 0.01, 0.7).unwrap(), 4);
        assert!(trigger_relative(&sigma, 6.0, 0.5).is_err());
        let (start, d) = crop(&sigma, 1.0, 0.0, 4).unwrap();
        assert_eq!((start, d), (5, vec![0.9, 0.5, 0.2, 0.1]));
        // Relative to the threshold it fired at (½ × the peak 5).
        let (start, d) = crop(&sigma, 0.01, 0.5, 4).unwrap();
        assert_eq!((start, d), (5, vec![0.36, 0.2, 0.08, 0.04]));
        assert!(crop(&sigma, 1.0, 0.0, 6)
            .unwrap_err()
            .to_string()
            .contains("too short"));
        assert!(trigger(&sigma, 9.0)
            .unwrap_err()
            .to_string()
            .contains("never fires"));
        assert!(trigger(&[0.0, 2.0, 3.0], 1.0)
            .unwrap_err()
            .to_string()
            .contains("never re-arms"));
    }

    #[test]
    fn a_trigger_that_never_re_arms_says_whether_noise_or_a_slow_decay_kept_it_up() {
        // A spike on a flickering noise floor of ~4 mm² (the block-matched sensor at 0.85 m):
        // no push.
        let noisy: Vec<f64> = (0..700)
            .map(|t| 4.0 + 0.6 * ((t as f64) * 1.7).sin() + if t == 40 { 1.8 } else { 0.0 })
            .collect();
        let e = trigger_relative(&noisy, 0.5, 0.5).unwrap_err().to_string();
        assert!(
            e.contains("never lifts clear of the sensor's noise floor"),
            "{e}"
        );
        // A decay too slow for the sequence: σ halves only after its end.
        let slow: Vec<f64> = (0..200)
            .map(|t| 10.0 * (-(t as f64) / 400.0).exp())
            .collect();
        let slow = [&[0.0, 12.0][..], &slow].concat();
        assert!(!baseline(&slow).settled);
        let e = trigger_relative(&slow, 0.5, 0.5).unwrap_err().to_string();
        assert!(e.contains("too short for the liquid to settle"), "{e}");
    }

    #[test]
    fn a_weak_push_triggers_where_its_rise_over_the_floor_has_halved() {
        // σ rises 0.55 mm² over a floor of 1.15 and decays at 1/30 per frame: it never halves
        // from its peak, but its rise over the floor halves at t = 30 ln 2 ≈ 21 (frame 22 here,
        // after the leading 0).
        let weak: Vec<f64> = (0..700)
            .map(|t| 1.15 + 0.55 * (-(t as f64) / 30.0).exp())
            .collect();
        let weak = [&[0.0][..], &weak].concat();
        let b = baseline(&weak);
        assert!(b.settled && (b.level - 1.15).abs() < 1e-3, "{b:?}");
        assert_eq!(trigger_relative(&weak, 0.5, 0.5).unwrap(), 22);
        // d_raw is in units of the threshold it fired at, 1.15 + ½ × 0.55.
        let (start, d) = crop(&weak, 0.5, 0.5, 500).unwrap();
        let theta = b.level + 0.5 * (1.7 - b.level);
        assert_eq!(start, 22);
        assert!((d[0] - weak[22] / theta).abs() < 1e-12 && d[0] < 1.0);
        assert!((d[499] - 1.15 / theta).abs() < 1e-3);
    }

    #[test]
    fn the_blur_keeps_constants_and_smooths_steps() {
        let c = gaussian_blur(&[2.0; 50], 10.0);
        assert!(c.iter().all(|v| (v - 2.0).abs() < 1e-12));
        let step: Vec<f64> = (0..100).map(|i| if i < 50 { 0.0 } else { 1.0 }).collect();
        let b = gaussian_blur(&step, 10.0);
        assert!((b[50] - 0.5).abs() < 0.05 && b[20] < 0.01 && b[80] > 0.99);
    }
}
