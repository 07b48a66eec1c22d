//! Paper 1's RGB model (III-A, Eq. 6–7): the detected edge height h_e is the true height
//! (E = th), the rim shadow a few millimetres below the rim (E = cr), or the cup bottom seen
//! through the liquid (E = cb, V = v), each with Gaussian noise; the mixture weights, the
//! shadow's depth and the noise are fitted on a training split, and BIC picks how many of the
//! three Gaussians the data supports.
//!
//! Choices where the paper is brief (documented in the README):
//! - h_cb(h, α): the bottom's edge seen through a flat surface at h appears where Eq. 9 puts it,
//!   h_cb = (1 − cos α / √(n_cb² − sin² α))·h, with one visible-light index n_cb fitted on the
//!   training split (the estimator does not know the liquid).
//! - The shadow height is h_cr = h_C − δ_cr with the depth δ_cr below the rim fitted.
//! - A uniform floor of weight [`OUTLIER_WEIGHT`] over [−h_C, 2 h_C] keeps one wild edge from
//!   vetoing a height (the product of Eq. 7 is otherwise ruled by its worst view).

use super::depth_model::{ln_normal, raw_height};
use serde::{Deserialize, Serialize};

/// Weight of the uniform outlier floor.
pub const OUTLIER_WEIGHT: f64 = 0.02;
/// Smallest noise standard deviation a component may take (m): half a 1 mm circle step.
pub const MIN_SIGMA_M: f64 = 0.0005;

/// Which edge a detection lies on.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(rename_all = "snake_case")]
pub enum EdgeKind {
    /// The liquid–cup edge at the true height.
    TrueHeight,
    /// The rim's shadow on the inner wall.
    RimShadow,
    /// The cup bottom seen (refracted) through a clear liquid.
    CupBottom,
}

/// One Gaussian of the mixture.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct EdgeComponent {
    /// Its edge.
    pub kind: EdgeKind,
    /// p(E = kind).
    pub weight: f64,
    /// Noise standard deviation (m).
    pub sigma_m: f64,
    /// RimShadow: δ_cr below the rim (m); CupBottom: n_cb; TrueHeight: unused (0).
    pub param: f64,
}

impl EdgeComponent {
    /// The component's mean h_x for true height h, cos α and cup height h_C.
    pub fn mean(&self, h: f64, cos_alpha: f64, h_c: f64) -> f64 {
        match self.kind {
            EdgeKind::TrueHeight => h,
            EdgeKind::RimShadow => h_c - self.param,
            EdgeKind::CupBottom => raw_height(cos_alpha, self.param, h),
        }
    }
}

/// One view's RGB feature.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct EdgeObservation {
    /// Detected edge height above the inner bottom (m).
    pub h_e: f64,
    /// cos α of the RGB camera.
    pub cos_alpha: f64,
    /// Cup height h_C (m) of the view.
    pub h_c: f64,
}

/// The mixture of Eq. 7.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct EdgeMixture {
    /// Its components (one to three).
    pub components: Vec<EdgeComponent>,
}

impl Default for EdgeMixture {
    /// Untrained: the true edge alone, 3 mm noise.
    fn default() -> Self {
        EdgeMixture {
            components: vec![EdgeComponent {
                kind: EdgeKind::TrueHeight,
                weight: 1.0,
                sigma_m: 0.003,
                param: 0.0,
            }],
        }
    }
}

fn ln_sum_exp(a: &[f64]) -> f64 {
    let m = a.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    if m == f64::NEG_INFINITY {
        return m;
    }
    m + a.iter().map(|x| (x - m).exp()).sum::<f64>().ln()
}

impl EdgeMixture {
    /// ln p(h_e | h, α) (with the outlier floor).
    pub fn ln_density(&self, o: &EdgeObservation, h: f64) -> f64 {
        let mut terms: Vec<f64> = self
            .components
            .iter()
            .map(|c| {
                (c.weight * (1.0 - OUTLIER_WEIGHT)).ln()
                    + ln_normal(o.h_e, c.mean(h, o.cos_alpha, o.h_c), c.sigma_m * c.sigma_m)
            })
            .collect();
        terms.push((OUTLIER_WEIGHT / (3.0 * o.h_c.max(0.01))).ln());
        ln_sum_exp(&terms)
    }

    /// ln p(D_he | h, D_α) of Eq. 7.
    pub fn ln_likelihood(&self, obs: &[EdgeObservation], h: f64) -> f64 {
        obs.iter().map(|o| self.ln_density(o, h)).sum()
    }

    /// Free parameters (weights, sigmas, δ_cr, n_cb).
    pub fn parameters(&self) -> usize {
        let k = self.components.len();
        (k - 1)
            + k
            + self
                .components
                .iter()
                .filter(|c| c.kind != EdgeKind::TrueHeight)
                .count()
    }

    /// Fits the mixture with the given components to training detections with known heights by
    /// EM; returns it and its log-likelihood.
    pub fn fit_kinds(kinds: &[EdgeKind], data: &[(EdgeObservation, f64)]) -> (EdgeMixture, f64) {
        let mut mix = EdgeMixture {
            components: kinds
                .iter()
                .map(|&kind| EdgeComponent {
                    kind,
                    weight: 1.0 / kinds.len() as f64,
                    sigma_m: 0.004,
                    param: match kind {
                        EdgeKind::TrueHeight => 0.0,
                        EdgeKind::RimShadow => 0.005,
                        EdgeKind::CupBottom => 1.33,
                    },
                })
                .collect(),
        };
        let k = kinds.len();
        let mut resp = vec![0.0; data.len() * k];
        for _ in 0..100 {
            // E step.
            for (i, (o, h)) in data.iter().enumerate() {
                let l: Vec<f64> = mix
                    .components
                    .iter()
                    .map(|c| {
                        c.weight.max(1e-12).ln()
                            + ln_normal(
                                o.h_e,
                                c.mean(*h, o.cos_alpha, o.h_c),
                                c.sigma_m * c.sigma_m,
                            )
                    })
                    .collect();
                let z = ln_sum_exp(&l);
                for j in 0..k {
                    resp[i * k + j] = (l[j] - z).exp();
                }
            }
            // M step.
            for j in 0..k {
                let rsum: f64 = (0..data.len()).map(|i| resp[i * k + j]).sum();
                let c = &mut mix.components[j];
                c.weight = (rsum / data.len() as f64).max(1e-6);
                if rsum < 1e-9 {
                    continue;
                }
                match c.kind {
                    EdgeKind::TrueHeight => {}
                    EdgeKind::RimShadow => {
                        c.param = data
                            .iter()
                            .enumerate()
                            .map(|(i, (o, _))| resp[i * k + j] * (o.h_c - o.h_e))
                            .sum::<f64>()
                            / rsum;
                    }
                    EdgeKind::CupBottom => {
                        // 1-D search of n_cb minimising the weighted squared residuals.
                        let sse = |n: f64| -> f64 {
                            data.iter()
                                .enumerate()
                                .map(|(i, (o, h))| {
                                    resp[i * k + j]
                                        * (o.h_e - raw_height(o.cos_alpha, n, *h)).powi(2)
                                })
                                .sum()
                        };
                        c.param = (0..=200)
                            .map(|s| 1.0 + s as f64 * 0.005)
                            .min_by(|a, b| sse(*a).total_cmp(&sse(*b)))
                            .unwrap();
                    }
                }
                let var = data
                    .iter()
                    .enumerate()
                    .map(|(i, (o, h))| {
                        resp[i * k + j] * (o.h_e - c.mean(*h, o.cos_alpha, o.h_c)).powi(2)
                    })
                    .sum::<f64>()
                    / rsum;
                c.sigma_m = var.sqrt().max(MIN_SIGMA_M);
            }
        }
        let ll = data
            .iter()
            .map(|(o, h)| {
                let l: Vec<f64> = mix
                    .components
                    .iter()
                    .map(|c| {
                        c.weight.ln()
                            + ln_normal(
                                o.h_e,
                                c.mean(*h, o.cos_alpha, o.h_c),
                                c.sigma_m * c.sigma_m,
                            )
                    })
                    .collect();
                ln_sum_exp(&l)
            })
            .sum();
        (mix, ll)
    }

    /// Fits every subset of the three edges that contains the true one and keeps the one with
    /// the lowest BIC = p ln N − 2 ln L; returns it and the BIC of every candidate.
    pub fn fit(data: &[(EdgeObservation, f64)]) -> (EdgeMixture, Vec<(Vec<EdgeKind>, f64)>) {
        use EdgeKind::*;
        let sets: [&[EdgeKind]; 4] = [
            &[TrueHeight],
            &[TrueHeight, RimShadow],
            &[TrueHeight, CupBottom],
            &[TrueHeight, RimShadow, CupBottom],
        ];
        if data.len() < 3 {
            return (EdgeMixture::default(), Vec::new());
        }
        let n = data.len() as f64;
        let mut best: Option<(EdgeMixture, f64)> = None;
        let mut table = Vec::new();
        for set in sets {
            let (mix, ll) = Self::fit_kinds(set, data);
            let bic = mix.parameters() as f64 * n.ln() - 2.0 * ll;
            table.push((set.to_vec(), bic));
            if best.as_ref().is_none_or(|(_, b)| bic < *b) {
                best = Some((mix, bic));
            }
        }
        (best.unwrap().0, table)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng::SampleRng;

    /// EM and BIC recover a two-edge mixture (true edge and rim shadow) from synthetic detections,
    /// and prefer the single Gaussian for data that has one.
    #[test]
    fn fits_known_mixture_and_bic_picks_its_size() {
        let mut rng = SampleRng::new(5, 0, 0, 0);
        let h_c = 0.088;
        let mut data = Vec::new();
        for i in 0..600 {
            let h = 0.015 + 0.05 * (i % 4) as f64 / 3.0;
            let o = |h_e| EdgeObservation {
                h_e,
                cos_alpha: 0.8,
                h_c,
            };
            if i % 10 < 7 {
                data.push((o(h + 0.002 * rng.next_gaussian() as f64), h));
            } else {
                data.push((o(h_c - 0.006 + 0.001 * rng.next_gaussian() as f64), h));
            }
        }
        let (mix, _) = EdgeMixture::fit(&data);
        assert_eq!(mix.components.len(), 2, "{mix:?}");
        let th = mix
            .components
            .iter()
            .find(|c| c.kind == EdgeKind::TrueHeight)
            .unwrap();
        let cr = mix
            .components
            .iter()
            .find(|c| c.kind == EdgeKind::RimShadow)
            .unwrap();
        assert!(
            (th.weight - 0.7).abs() < 0.05 && (th.sigma_m - 0.002).abs() < 0.0003,
            "{th:?}"
        );
        assert!(
            (cr.param - 0.006).abs() < 0.0003 && (cr.sigma_m - 0.001).abs() < 0.0003,
            "{cr:?}"
        );

        let single: Vec<_> = data
            .iter()
            .filter(|(o, h)| (o.h_e - h).abs() < 0.01)
            .copied()
            .collect();
        let (mix, _) = EdgeMixture::fit(&single);
        assert_eq!(mix.components.len(), 1, "{mix:?}");
    }
}
