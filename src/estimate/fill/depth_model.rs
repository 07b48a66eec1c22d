//! Paper 1's depth model (III-B): the raw height h_r a structured-light sensor reads through a
//! flat refracting surface, its noise, and the likelihoods of Eq. 20 and Eq. 22.
//!
//! Heights are in metres above the inner cup bottom; `cos_alpha` is the cosine of the viewing
//! angle from the cup axis. The paper writes N(x; μ, σ) with σ a variance; here
//! [`DepthNoise`] holds standard deviations and squares them where the paper's σ is meant.

use serde::{Deserialize, Serialize};

/// Refractiveness r: a refractive index for clear liquids, or ∞ for opaque ones (they act as
/// diffuse surfaces for the IR pattern).
pub const OPAQUE: f64 = f64::INFINITY;

/// f(x; n, h) of Eq. 11: the raw height read through a liquid of index `n` filled to `h`, seen
/// at cos α = `x`. `n = ∞` gives `h` (Eq. 14).
pub fn raw_height(x: f64, n: f64, h: f64) -> f64 {
    if n.is_infinite() {
        return h;
    }
    (1.0 - x / (n * n - 1.0 + x * x).sqrt()) * h
}

/// ∂f/∂x of Eq. 13: (1 − n²) h / (n² − 1 + x²)^{3/2}; 0 for n = ∞.
pub fn raw_height_dx(x: f64, n: f64, h: f64) -> f64 {
    if n.is_infinite() {
        return 0.0;
    }
    (1.0 - n * n) * h / (n * n - 1.0 + x * x).powf(1.5)
}

/// HARA14's inversion of Eq. 11 for one index: the true height that reads `h_r`.
pub fn height_from_raw(h_r: f64, x: f64, n: f64) -> f64 {
    h_r / raw_height(x, n, 1.0)
}

/// The noise of Eq. 12: ν_r on the raw height and ν_α on cos α (standard deviations).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct DepthNoise {
    /// Standard deviation of the raw height (m).
    pub sigma_r_m: f64,
    /// Standard deviation of cos α (dimensionless).
    pub sigma_cos_alpha: f64,
}

impl Default for DepthNoise {
    /// Untrained defaults: 2 mm on h_r (a few Kinect quantisation steps at 0.6–0.8 m) and 0.02 on
    /// cos α (about 2° at 40°).
    fn default() -> Self {
        DepthNoise {
            sigma_r_m: 0.002,
            sigma_cos_alpha: 0.02,
        }
    }
}

impl DepthNoise {
    /// σ(n) of Eq. 13 (a variance, m²).
    pub fn variance(&self, x: f64, n: f64, h: f64) -> f64 {
        let d = raw_height_dx(x, n, h);
        d * d * self.sigma_cos_alpha.powi(2) + self.sigma_r_m.powi(2)
    }
}

/// One view's depth feature.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct DepthObservation {
    /// Raw height above the inner bottom (m).
    pub h_r: f64,
    /// cos α.
    pub cos_alpha: f64,
}

/// The clear-liquid index range [n_L, n_H] of Eq. 18 (the paper's household liquids).
pub const CLEAR_RANGE: [f64; 2] = [1.33, 1.47];

/// ln N(x; μ, var).
pub fn ln_normal(x: f64, mu: f64, var: f64) -> f64 {
    -0.5 * ((x - mu).powi(2) / var + (std::f64::consts::TAU * var).ln())
}

/// The depth model's parameters: noise, the clear-liquid prior p(T = cl) and the index range.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct DepthModel {
    /// Noise of Eq. 12.
    pub noise: DepthNoise,
    /// p(T = cl) of Eq. 16 (0.5: no preference, as the paper gives none).
    pub p_clear: f64,
    /// [n_L, n_H] of Eq. 18.
    pub n_range: [f64; 2],
    /// Simpson nodes of the integral over n in Eq. 20 (odd).
    pub n_nodes: usize,
}

impl Default for DepthModel {
    fn default() -> Self {
        DepthModel {
            noise: DepthNoise::default(),
            p_clear: 0.5,
            n_range: CLEAR_RANGE,
            n_nodes: 29,
        }
    }
}

impl DepthModel {
    /// p(h_r | h, α, T = cl) of Eq. 20's first term: N(h_r; f(cos α; n, h), σ(n)) averaged over
    /// n uniform on [n_L, n_H] (Eq. 18's density 1/(n_H − n_L); Simpson's rule).
    pub fn clear_likelihood(&self, o: &DepthObservation, h: f64) -> f64 {
        let m = self.n_nodes.max(3) | 1;
        let [lo, hi] = self.n_range;
        let dn = (hi - lo) / (m - 1) as f64;
        let mut sum = 0.0;
        for k in 0..m {
            let n = lo + k as f64 * dn;
            let wgt = if k == 0 || k == m - 1 {
                1.0
            } else if k % 2 == 1 {
                4.0
            } else {
                2.0
            };
            let var = self.noise.variance(o.cos_alpha, n, h);
            sum += wgt * ln_normal(o.h_r, raw_height(o.cos_alpha, n, h), var).exp();
        }
        sum * dn / 3.0 / (hi - lo)
    }

    /// p(h_r | h, α, T = op) = N(h_r; h, σ_r) (Eq. 14).
    pub fn opaque_likelihood(&self, o: &DepthObservation, h: f64) -> f64 {
        ln_normal(o.h_r, h, self.noise.sigma_r_m.powi(2)).exp()
    }

    /// ln p(D_hr | h, D_α) of Eq. 20 (a floor of 1e-300 per view keeps a far outlier finite).
    pub fn ln_likelihood(&self, obs: &[DepthObservation], h: f64) -> f64 {
        obs.iter()
            .map(|o| {
                let p = self.p_clear * self.clear_likelihood(o, h)
                    + (1.0 - self.p_clear) * self.opaque_likelihood(o, h);
                p.max(1e-300).ln()
            })
            .sum()
    }

    /// ln Π N(h_r; f(cos α; r, h), σ(r)) of Eq. 22 for one refractiveness r.
    pub fn ln_likelihood_at(&self, obs: &[DepthObservation], h: f64, r: f64) -> f64 {
        obs.iter()
            .map(|o| {
                ln_normal(
                    o.h_r,
                    raw_height(o.cos_alpha, r, h),
                    self.noise.variance(o.cos_alpha, r, h),
                )
            })
            .sum()
    }

    /// The refractiveness grid of Eq. 22: n_L to n_H in steps of 0.0025, then ∞.
    pub fn r_grid(&self) -> Vec<f64> {
        let [lo, hi] = self.n_range;
        let steps = ((hi - lo) / 0.0025).round() as usize;
        let mut g: Vec<f64> = (0..=steps)
            .map(|k| lo + (hi - lo) * k as f64 / steps as f64)
            .collect();
        g.push(OPAQUE);
        g
    }

    /// Eq. 22: argmax over h ∈ `heights` and r ∈ `rs` → (h, r, ln-likelihood).
    pub fn refractiveness(
        &self,
        obs: &[DepthObservation],
        heights: &[f64],
        rs: &[f64],
    ) -> (f64, f64, f64) {
        let mut best = (0.0, OPAQUE, f64::NEG_INFINITY);
        for &r in rs {
            for &h in heights {
                let l = self.ln_likelihood_at(obs, h, r);
                if l > best.2 {
                    best = (h, r, l);
                }
            }
        }
        best
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Eq. 11 against the ray construction it comes from: a ray at α from the axis enters a flat
    /// surface at height h, refracts to α_l, and meets the bottom; its straight extension in air
    /// meets the vertical through that bottom point at h_r (the Fig. 3 geometry with α = β).
    #[test]
    fn eq11_matches_snell_construction() {
        for &(alpha_deg, n, h) in &[
            (20.0f64, 1.33, 0.05),
            (45.0, 1.47, 0.03),
            (60.0, 1.36, 0.07),
        ] {
            let a = alpha_deg.to_radians();
            let al = (a.sin() / n).asin();
            // Horizontal run of the refracted ray down to the bottom, then the height at which the
            // unrefracted ray covers the same run.
            let run = h * al.tan();
            let h_apparent_depth = run / a.tan();
            let h_r = h - h_apparent_depth;
            let f = raw_height(a.cos(), n, h);
            assert!((f - h_r).abs() < 1e-12, "{alpha_deg}° n={n}: {f} vs {h_r}");
        }
        assert_eq!(raw_height(0.5, OPAQUE, 0.04), 0.04);
    }

    /// ∂f/∂x of Eq. 13 against a central difference.
    #[test]
    fn eq13_derivative() {
        for &(x, n, h) in &[(0.9f64, 1.33, 0.05), (0.6, 1.47, 0.02)] {
            let e = 1e-6;
            let fd = (raw_height(x + e, n, h) - raw_height(x - e, n, h)) / (2.0 * e);
            assert!((raw_height_dx(x, n, h) - fd).abs() < 1e-7 * h.max(1.0));
        }
    }

    fn synthetic(n: f64, h: f64, sigma_r: f64, count: usize) -> Vec<DepthObservation> {
        let mut rng = crate::rng::SampleRng::new(3, 0, 0, 0);
        (0..count)
            .map(|k| {
                let alpha = (20.0 + 30.0 * k as f64 / count as f64).to_radians();
                let x = alpha.cos();
                DepthObservation {
                    h_r: raw_height(x, n, h) + sigma_r * rng.next_gaussian() as f64,
                    cos_alpha: x,
                }
            })
            .collect()
    }

    /// The clear-liquid integral of Eq. 20 is a normalised density in h_r (integrates to 1).
    #[test]
    fn eq20_clear_term_is_a_density() {
        let m = DepthModel::default();
        let dh = 1e-5;
        let total: f64 = (0..8000)
            .map(|k| {
                let o = DepthObservation {
                    h_r: -0.01 + k as f64 * dh,
                    cos_alpha: 0.8,
                };
                m.clear_likelihood(&o, 0.05) * dh
            })
            .sum();
        assert!((total - 1.0).abs() < 2e-3, "{total}");
    }

    /// Eq. 22 recovers the index and height that generated the data, and calls opaque data ∞.
    #[test]
    fn eq22_peaks_at_generating_index() {
        let m = DepthModel {
            noise: DepthNoise {
                sigma_r_m: 0.0005,
                sigma_cos_alpha: 0.002,
            },
            ..Default::default()
        };
        let heights: Vec<f64> = (0..=400).map(|k| k as f64 * 0.00025).collect();
        for &n in &[1.34, 1.40, 1.46] {
            let obs = synthetic(n, 0.05, 0.0005, 200);
            let (h, r, _) = m.refractiveness(&obs, &heights, &m.r_grid());
            assert!((r - n).abs() < 0.012, "n={n}: r={r}");
            assert!((h - 0.05).abs() < 0.002, "n={n}: h={h}");
        }
        let obs = synthetic(OPAQUE, 0.04, 0.0005, 50);
        let (h, r, _) = m.refractiveness(&obs, &heights, &m.r_grid());
        assert!(r.is_infinite() && (h - 0.04).abs() < 0.0005, "h={h} r={r}");
        // Eq. 20's marginal likelihood over h peaks at the truth for clear data too.
        let obs = synthetic(1.40, 0.05, 0.0005, 100);
        let best = heights
            .iter()
            .copied()
            .max_by(|a, b| {
                m.ln_likelihood(&obs, *a)
                    .total_cmp(&m.ln_likelihood(&obs, *b))
            })
            .unwrap();
        assert!((best - 0.05).abs() < 0.004, "{best}");
    }
}
