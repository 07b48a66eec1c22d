//! Paper 2 §V-A's features: PCA of the raw signals d_raw and of their Fourier power spectra
//! (both fitted on the training set), and the weighted feature vector
//! f = [λ_d f_d, λ_ft f_ft, k].

use nalgebra::{DMatrix, DVector, SymmetricEigen};
use rustfft::{num_complex::Complex, FftPlanner};
use serde::{Deserialize, Serialize};

/// The one-sided power spectrum |X_j|² of `x`, j = 0 … len/2 − 1 (the paper's 250 "non-mirrored"
/// samples of a 500-sample signal; no window, no mean removal: the paper mentions neither).
pub fn power_spectrum(x: &[f64]) -> Vec<f64> {
    let mut buf: Vec<Complex<f64>> = x.iter().map(|v| Complex::new(*v, 0.0)).collect();
    FftPlanner::new()
        .plan_fft_forward(buf.len())
        .process(&mut buf);
    buf[..x.len() / 2].iter().map(|c| c.norm_sqr()).collect()
}

/// A principal-component basis: the mean and the leading eigenvectors of the covariance.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
pub struct Pca {
    /// Mean of the training vectors.
    pub mean: Vec<f64>,
    /// Eigenvectors of the covariance, by decreasing eigenvalue (each of the input's length).
    pub components: Vec<Vec<f64>>,
    /// Their eigenvalues (variances along them).
    pub variances: Vec<f64>,
}

impl Pca {
    /// Fits `keep` components to the rows of `data` (all of one length).
    pub fn fit(data: &[Vec<f64>], keep: usize) -> Pca {
        let (n, dim) = (data.len(), data.first().map_or(0, |r| r.len()));
        let mut mean = vec![0.0; dim];
        for r in data {
            for (m, v) in mean.iter_mut().zip(r) {
                *m += v / n as f64;
            }
        }
        let x = DMatrix::from_fn(n, dim, |i, j| data[i][j] - mean[j]);
        let cov = (x.transpose() * &x) / (n.max(2) - 1) as f64;
        let eig = SymmetricEigen::new(cov);
        let mut order: Vec<usize> = (0..dim).collect();
        order.sort_by(|&a, &b| eig.eigenvalues[b].total_cmp(&eig.eigenvalues[a]));
        let keep = keep.min(dim);
        let components = order[..keep]
            .iter()
            .map(|&k| {
                let c = eig.eigenvectors.column(k);
                // A sign convention, so that a refit gives the same features: largest entry > 0.
                let big = c
                    .iter()
                    .copied()
                    .fold(0.0f64, |a, v| if v.abs() > a.abs() { v } else { a });
                let s = if big < 0.0 { -1.0 } else { 1.0 };
                c.iter().map(|v| s * v).collect()
            })
            .collect();
        let variances = order[..keep]
            .iter()
            .map(|&k| eig.eigenvalues[k].max(0.0))
            .collect();
        Pca {
            mean,
            components,
            variances,
        }
    }

    /// The first `count` projections of `x` onto the components.
    pub fn project(&self, x: &[f64], count: usize) -> Vec<f64> {
        let centred = DVector::from_iterator(x.len(), x.iter().zip(&self.mean).map(|(a, m)| a - m));
        self.components[..count.min(self.components.len())]
            .iter()
            .map(|c| c.iter().zip(centred.iter()).map(|(a, b)| a * b).sum())
            .collect()
    }
}

/// What one sequence contributes before weighting: all projections kept by the bases, and k.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
pub struct Projections {
    /// Projections of d_raw on the raw-signal components.
    pub raw: Vec<f64>,
    /// Projections of its power spectrum on the spectrum components.
    pub spectrum: Vec<f64>,
    /// The decay rate k, per frame.
    pub k: f64,
}

/// The parameter set p = (N_d, N_ft, λ_d, λ_ft).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
pub struct FeatureParams {
    /// Raw-signal components used.
    pub n_d: usize,
    /// Spectrum components used.
    pub n_ft: usize,
    /// Weight of the raw-signal projections.
    pub lambda_d: f64,
    /// Weight of the spectrum projections.
    pub lambda_ft: f64,
}

impl Projections {
    /// f = [λ_d f_d, λ_ft f_ft, k].
    pub fn features(&self, p: &FeatureParams) -> Vec<f64> {
        let mut f: Vec<f64> = self.raw[..p.n_d.min(self.raw.len())]
            .iter()
            .map(|v| p.lambda_d * v)
            .collect();
        f.extend(
            self.spectrum[..p.n_ft.min(self.spectrum.len())]
                .iter()
                .map(|v| p.lambda_ft * v),
        );
        f.push(self.k);
        f
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pca_finds_the_axes_of_a_known_covariance() {
        // Points on an ellipse rotated by 30°: semi-axes 3 and 1, so the covariance's eigenvalues
        // are 9/2 and 1/2 (of a uniform angle, times n/(n−1)) along (cos 30°, sin 30°) and its normal.
        let (c, s) = (30f64.to_radians().cos(), 30f64.to_radians().sin());
        let n = 360;
        let data: Vec<Vec<f64>> = (0..n)
            .map(|i| {
                let t = i as f64 / n as f64 * std::f64::consts::TAU;
                let (a, b) = (3.0 * t.cos(), t.sin());
                vec![5.0 + a * c - b * s, -2.0 + a * s + b * c]
            })
            .collect();
        let pca = Pca::fit(&data, 2);
        let scale = n as f64 / (n - 1) as f64;
        assert!((pca.variances[0] - 4.5 * scale).abs() < 1e-9);
        assert!((pca.variances[1] - 0.5 * scale).abs() < 1e-9);
        assert!((pca.components[0][0].abs() - c).abs() < 1e-9);
        assert!((pca.components[0][1].abs() - s).abs() < 1e-9);
        assert!((pca.mean[0] - 5.0).abs() < 1e-9 && (pca.mean[1] + 2.0).abs() < 1e-9);
        // A point 2 along the first axis from the mean projects to ±2, 0.
        let p = pca.project(&[5.0 + 2.0 * c, -2.0 + 2.0 * s], 2);
        assert!((p[0].abs() - 2.0).abs() < 1e-9 && p[1].abs() < 1e-9);
    }

    #[test]
    fn the_power_spectrum_peaks_at_the_signal_frequency() {
        // 500 samples of cos(2π · 40 t / 500): all power in bin 40, |X|² = (N/2)².
        let x: Vec<f64> = (0..500)
            .map(|t| (std::f64::consts::TAU * 40.0 * t as f64 / 500.0).cos())
            .collect();
        let p = power_spectrum(&x);
        assert_eq!(p.len(), 250);
        assert!((p[40] - 250.0f64.powi(2)).abs() < 1e-6);
        assert!(p.iter().enumerate().all(|(j, v)| j == 40 || *v < 1e-12));
    }
}
