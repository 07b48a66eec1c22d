//! Paper 2 §V-B/C: nearest-neighbour classification with its leave-one-out error E_NN, polynomial
//! regression (linear and squared terms) of the kinematic viscosity with its leave-one-out RMSE
//! E_R, and the parameter search (Nelder–Mead over the weights, exhaustive over N_d and N_ft).

use super::features::{FeatureParams, Projections};
use nalgebra::{DMatrix, DVector};
use serde::{Deserialize, Serialize};

/// Squared Euclidean distance.
fn dist2(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| (x - y).powi(2)).sum()
}

/// Index of the nearest of `set` to `f`, skipping `skip` (ties: the lowest index).
pub fn nearest(f: &[f64], set: &[Vec<f64>], skip: Option<usize>) -> Option<usize> {
    set.iter()
        .enumerate()
        .filter(|(i, _)| Some(*i) != skip)
        .map(|(i, g)| (i, dist2(f, g)))
        .min_by(|a, b| a.1.total_cmp(&b.1).then(a.0.cmp(&b.0)))
        .map(|(i, _)| i)
}

/// Leave-one-out nearest-neighbour predictions: each sample's label from its nearest other.
pub fn nn_loo(features: &[Vec<f64>], labels: &[usize]) -> Vec<usize> {
    (0..features.len())
        .map(|i| nearest(&features[i], features, Some(i)).map_or(usize::MAX, |j| labels[j]))
        .collect()
}

/// E_NN: the fraction of leave-one-out misclassifications.
pub fn nn_loo_error(features: &[Vec<f64>], labels: &[usize]) -> f64 {
    let pred = nn_loo(features, labels);
    pred.iter().zip(labels).filter(|(p, l)| p != l).count() as f64 / labels.len().max(1) as f64
}

/// Linear-and-squared polynomial regression y ≈ c₀ + Σ cᵢ xᵢ + Σ dᵢ xᵢ² on standardised inputs.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
pub struct PolyRegression {
    /// Per input, (mean, standard deviation) of the training set.
    pub standardise: Vec<(f64, f64)>,
    /// Coefficients of [1, x…, x²…].
    pub coefficients: Vec<f64>,
}

/// The design row [1, z…, z²…] of standardised inputs z.
fn design_row(x: &[f64], s: &[(f64, f64)]) -> Vec<f64> {
    let z: Vec<f64> = x.iter().zip(s).map(|(v, (m, d))| (v - m) / d).collect();
    let mut row = vec![1.0];
    row.extend(&z);
    row.extend(z.iter().map(|v| v * v));
    row
}

/// Terms of the regression on `inputs` features.
pub fn regression_terms(inputs: usize) -> usize {
    2 * inputs + 1
}

impl PolyRegression {
    /// Least-squares fit (SVD) of `y` on `x`; also returns the leave-one-out residuals from the
    /// hat matrix (e_i / (1 − h_ii), exact for least squares), or `None` where a sample has
    /// leverage 1 (too few samples for the terms).
    pub fn fit(x: &[Vec<f64>], y: &[f64]) -> (PolyRegression, Option<Vec<f64>>) {
        let (n, m) = (x.len(), x.first().map_or(0, |r| r.len()));
        let standardise: Vec<(f64, f64)> = (0..m)
            .map(|j| {
                let mean = x.iter().map(|r| r[j]).sum::<f64>() / n as f64;
                let var = x.iter().map(|r| (r[j] - mean).powi(2)).sum::<f64>() / n as f64;
                (mean, if var > 0.0 { var.sqrt() } else { 1.0 })
            })
            .collect();
        let rows: Vec<Vec<f64>> = x.iter().map(|r| design_row(r, &standardise)).collect();
        let p = rows.first().map_or(1, |r| r.len());
        let a = DMatrix::from_fn(n, p, |i, j| rows[i][j]);
        let b = DVector::from_column_slice(y);
        let svd = a.clone().svd(true, true);
        let tol = 1e-10 * svd.singular_values.max();
        let coef = svd
            .solve(&b, tol)
            .map(|c| c.iter().copied().collect())
            .unwrap_or(vec![0.0; p]);
        let model = PolyRegression {
            standardise,
            coefficients: coef,
        };
        // Leverages from U's columns of non-negligible singular values.
        let u = svd.u.as_ref().expect("U requested");
        let keep: Vec<usize> = (0..svd.singular_values.len())
            .filter(|&k| svd.singular_values[k] > tol)
            .collect();
        let mut loo = Vec::with_capacity(n);
        for i in 0..n {
            let h: f64 = keep.iter().map(|&k| u[(i, k)].powi(2)).sum();
            if h > 1.0 - 1e-9 {
                return (model, None);
            }
            loo.push((y[i] - model.predict(&x[i])) / (1.0 - h));
        }
        (model, Some(loo))
    }

    /// The regression's value at `x`.
    pub fn predict(&self, x: &[f64]) -> f64 {
        design_row(x, &self.standardise)
            .iter()
            .zip(&self.coefficients)
            .map(|(a, c)| a * c)
            .sum()
    }
}

/// E_R: the leave-one-out RMSE of the regression, `None` with too few samples for its terms.
pub fn regression_loo_rmse(x: &[Vec<f64>], y: &[f64]) -> Option<f64> {
    let (_, loo) = PolyRegression::fit(x, y);
    loo.map(|r| (r.iter().map(|e| e * e).sum::<f64>() / r.len() as f64).sqrt())
}

/// Minimises `f` by the Nelder–Mead simplex from `x0` with initial steps `step` (standard
/// coefficients 1, 2, ½, ½), for at most `iterations` steps. Hand-written: a 2-D simplex is a
/// few dozen lines, against pulling in an optimisation framework for it.
pub fn nelder_mead(
    f: &dyn Fn(&[f64]) -> f64,
    x0: &[f64],
    step: f64,
    iterations: usize,
) -> (Vec<f64>, f64) {
    let n = x0.len();
    let mut simplex: Vec<(Vec<f64>, f64)> = (0..=n)
        .map(|i| {
            let mut x = x0.to_vec();
            if i > 0 {
                x[i - 1] += step;
            }
            let v = f(&x);
            (x, v)
        })
        .collect();
    for _ in 0..iterations {
        simplex.sort_by(|a, b| a.1.total_cmp(&b.1));
        let worst = simplex[n].clone();
        let centroid: Vec<f64> = (0..n)
            .map(|j| simplex[..n].iter().map(|s| s.0[j]).sum::<f64>() / n as f64)
            .collect();
        let along = |t: f64| -> Vec<f64> {
            (0..n)
                .map(|j| centroid[j] + t * (worst.0[j] - centroid[j]))
                .collect()
        };
        let xr = along(-1.0);
        let fr = f(&xr);
        if fr < simplex[0].1 {
            let xe = along(-2.0);
            let fe = f(&xe);
            simplex[n] = if fe < fr { (xe, fe) } else { (xr, fr) };
        } else if fr < simplex[n - 1].1 {
            simplex[n] = (xr, fr);
        } else {
            let xc = along(0.5);
            let fc = f(&xc);
            if fc < worst.1 {
                simplex[n] = (xc, fc);
            } else {
                let best = simplex[0].0.clone();
                for s in simplex.iter_mut().skip(1) {
                    let x: Vec<f64> = (0..n).map(|j| best[j] + 0.5 * (s.0[j] - best[j])).collect();
                    let v = f(&x);
                    *s = (x, v);
                }
            }
        }
        let spread = simplex
            .iter()
            .map(|s| s.1)
            .fold(f64::NEG_INFINITY, f64::max)
            - simplex.iter().map(|s| s.1).fold(f64::INFINITY, f64::min);
        let size = simplex
            .iter()
            .map(|s| dist2(&s.0, &simplex[0].0).sqrt())
            .fold(0.0, f64::max);
        if spread < 1e-12 && size < 1e-6 {
            break;
        }
    }
    simplex.sort_by(|a, b| a.1.total_cmp(&b.1));
    simplex.swap_remove(0)
}

/// An exhaustive search's result: the error over the (N_d, N_ft) grid and its minimum.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
pub struct SearchMap {
    /// `error[n_d − 1][n_ft − 1]` (`None` where the model cannot be fitted).
    pub error: Vec<Vec<Option<f64>>>,
    /// The best parameters (lowest error; ties: fewest components).
    pub best: FeatureParams,
    /// Its error.
    pub best_error: f64,
}

/// Exhaustive search over N_d, N_ft ∈ 1…`n_max` of `error(p)` with λ from `weights(n_d, n_ft)`.
pub fn grid_search(
    n_max: (usize, usize),
    weights: &dyn Fn(usize, usize) -> (f64, f64),
    error: &(dyn Fn(&FeatureParams) -> Option<f64> + Sync),
) -> SearchMap {
    use rayon::prelude::*;
    let cells: Vec<(usize, usize)> = (1..=n_max.0)
        .flat_map(|d| (1..=n_max.1).map(move |f| (d, f)))
        .collect();
    let params: Vec<FeatureParams> = cells
        .iter()
        .map(|&(n_d, n_ft)| {
            let (lambda_d, lambda_ft) = weights(n_d, n_ft);
            FeatureParams {
                n_d,
                n_ft,
                lambda_d,
                lambda_ft,
            }
        })
        .collect();
    let errors: Vec<f64> = params
        .par_iter()
        .map(|p| error(p).unwrap_or(f64::NAN))
        .collect();
    let mut grid = vec![vec![None; n_max.1]; n_max.0];
    let mut best = (f64::INFINITY, usize::MAX, params[0]);
    for (k, p) in params.iter().enumerate() {
        grid[p.n_d - 1][p.n_ft - 1] = errors[k].is_finite().then_some(errors[k]);
        let size = p.n_d + p.n_ft;
        if errors[k].is_finite()
            && (errors[k] < best.0 - 1e-12 || (errors[k] < best.0 + 1e-12 && size < best.1))
        {
            best = (errors[k], size, *p);
        }
    }
    SearchMap {
        error: grid,
        best: best.2,
        best_error: best.0,
    }
}

/// How the regression's (N_d, N_ft) is chosen from its E_R map.
#[derive(
    Clone,
    Copy,
    Debug,
    Default,
    PartialEq,
    Eq,
    Serialize,
    Deserialize,
    clap::ValueEnum,
    schemars::JsonSchema,
)]
#[serde(rename_all = "snake_case")]
pub enum RegressionSelection {
    /// Paper 2 (§V-C): the lowest E_R.
    #[default]
    #[value(name = "minimum")]
    MinimumError,
    /// The fewest inputs (N_d + N_ft; ties: the lower E_R) whose E_R lies within one standard
    /// error of the lowest: Breiman et al.'s one-standard-error rule (Hastie, Tibshirani &
    /// Friedman 2009, §7.10). Not the paper's: on a flat E_R map the minimum is decided by the
    /// training set's noise, and models of equal E_R can extrapolate very differently.
    #[value(name = "one-se")]
    OneStandardError,
}

/// Standard error of a leave-one-out RMSE, from its residuals `e`: the standard error of the
/// mean of e² (sample standard deviation over √n), carried to the root by the delta method,
/// SE(√M) ≈ SE(M)/(2√M). `None` for fewer than two residuals or a zero RMSE.
pub fn rmse_standard_error(e: &[f64]) -> Option<f64> {
    let n = e.len();
    if n < 2 {
        return None;
    }
    let sq: Vec<f64> = e.iter().map(|x| x * x).collect();
    let mse = sq.iter().sum::<f64>() / n as f64;
    if mse <= 0.0 {
        return None;
    }
    let var = sq.iter().map(|s| (s - mse).powi(2)).sum::<f64>() / (n - 1) as f64;
    Some((var / n as f64).sqrt() / (2.0 * mse.sqrt()))
}

/// The cell of `map` with the fewest components (N_d + N_ft) whose error is at most `bound`
/// (ties: the lower error, then the lower N_d), with `map.best`'s weights; `map.best` if none.
pub fn simplest_within(map: &SearchMap, bound: f64) -> FeatureParams {
    let mut pick: Option<(usize, f64, FeatureParams)> = None;
    for (d, row) in map.error.iter().enumerate() {
        for (f, e) in row.iter().enumerate() {
            let Some(e) = *e else { continue };
            if e > bound {
                continue;
            }
            let size = d + f + 2;
            let better = pick
                .as_ref()
                .is_none_or(|(s, pe, _)| size < *s || (size == *s && e < *pe));
            if better {
                let p = FeatureParams {
                    n_d: d + 1,
                    n_ft: f + 1,
                    ..map.best
                };
                pick = Some((size, e, p));
            }
        }
    }
    pick.map_or(map.best, |(_, _, p)| p)
}

/// Features of every projection under `p`.
pub fn features_all(proj: &[Projections], p: &FeatureParams) -> Vec<Vec<f64>> {
    proj.iter().map(|x| x.features(p)).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn leave_one_out_nn_on_a_toy_set() {
        // Two clusters on a line and one point of class 0 sitting inside class 1's cluster: it
        // alone is misclassified under leave-one-out (its neighbours are class 1), and class 1's
        // points next to it still find their own.
        let f: Vec<Vec<f64>> = [0.0, 0.1, 0.2, 5.0, 5.2, 5.4, 5.1]
            .iter()
            .map(|x| vec![*x])
            .collect();
        let labels = [0, 0, 0, 1, 1, 1, 0];
        let pred = nn_loo(&f, &labels);
        assert_eq!(pred, vec![0, 0, 0, 0, 0, 1, 1]);
        assert!((nn_loo_error(&f, &labels) - 3.0 / 7.0).abs() < 1e-12);
    }

    #[test]
    fn loo_regression_residuals_match_refitting_without_each_sample() {
        let x: Vec<Vec<f64>> = (0..12)
            .map(|i| vec![i as f64 * 0.3, ((i * 7) % 5) as f64])
            .collect();
        let y: Vec<f64> = x
            .iter()
            .enumerate()
            .map(|(i, r)| 1.0 + 2.0 * r[0] - 0.5 * r[1] * r[1] + 0.1 * ((i * 3) % 4) as f64)
            .collect();
        let (_, loo) = PolyRegression::fit(&x, &y);
        let loo = loo.unwrap();
        for i in 0..x.len() {
            let xs: Vec<Vec<f64>> = (0..x.len())
                .filter(|&j| j != i)
                .map(|j| x[j].clone())
                .collect();
            let ys: Vec<f64> = (0..x.len()).filter(|&j| j != i).map(|j| y[j]).collect();
            let (m, _) = PolyRegression::fit(&xs, &ys);
            let direct = y[i] - m.predict(&x[i]);
            assert!(
                (loo[i] - direct).abs() < 1e-8,
                "sample {i}: {} vs {direct}",
                loo[i]
            );
        }
        // An exact quadratic is fitted exactly.
        let y2: Vec<f64> = x.iter().map(|r| 3.0 - r[0] + 0.25 * r[1] * r[1]).collect();
        assert!(regression_loo_rmse(&x, &y2).unwrap() < 1e-9);
        // More terms than samples: no leave-one-out error.
        assert!(regression_loo_rmse(&x[..4], &y[..4]).is_none());
    }

    #[test]
    fn standard_error_of_an_rmse_matches_the_closed_form() {
        // e² = 0, 4, 0, 4: MSE 2, sample variance of e² 16/3, SE(MSE) = √(16/3)/2, and the
        // RMSE's SE = SE(MSE)/(2√2).
        let se = rmse_standard_error(&[0.0, 2.0, 0.0, -2.0]).unwrap();
        let expect = (16.0f64 / 3.0).sqrt() / 2.0 / (2.0 * 2f64.sqrt());
        assert!((se - expect).abs() < 1e-12, "{se} vs {expect}");
        // Equal squared residuals: no spread, no standard error.
        assert!(rmse_standard_error(&[1.0, -1.0, 1.0]).unwrap().abs() < 1e-15);
        assert!(rmse_standard_error(&[1.0]).is_none());
        assert!(rmse_standard_error(&[0.0, 0.0]).is_none());
    }

    #[test]
    fn one_standard_error_rule_takes_the_smallest_model_within_the_bound() {
        let best = FeatureParams {
            n_d: 3,
            n_ft: 3,
            lambda_d: 1.0,
            lambda_ft: 1.0,
        };
        // E_R over N_d (rows) × N_ft (columns) = 1…3; the minimum 9.0 sits at (3, 3).
        let map = SearchMap {
            error: vec![
                vec![Some(12.0), Some(9.6), None],
                vec![Some(9.4), Some(9.3), Some(9.2)],
                vec![Some(11.0), Some(9.5), Some(9.0)],
            ],
            best,
            best_error: 9.0,
        };
        // Within 0.5: (1, 2) at 9.6 is out, (2, 1) at 9.4 has the fewest components.
        let p = simplest_within(&map, 9.5);
        assert_eq!((p.n_d, p.n_ft, p.lambda_d), (2, 1, 1.0));
        // Within 0.7: (1, 2) at 9.6 ties (2, 1) on size; the lower error wins.
        let p = simplest_within(&map, 9.7);
        assert_eq!((p.n_d, p.n_ft), (2, 1));
        // A bound wide enough for (1, 1) at 12 takes it.
        let p = simplest_within(&map, 12.0);
        assert_eq!((p.n_d, p.n_ft), (1, 1));
        // A zero band keeps the minimum.
        let p = simplest_within(&map, 9.0);
        assert_eq!((p.n_d, p.n_ft), (3, 3));
    }

    #[test]
    fn nelder_mead_finds_the_rosenbrock_minimum() {
        let f = |x: &[f64]| (1.0 - x[0]).powi(2) + 100.0 * (x[1] - x[0] * x[0]).powi(2);
        let (x, v) = nelder_mead(&f, &[-1.2, 1.0], 0.5, 2000);
        assert!(
            v < 1e-10 && (x[0] - 1.0).abs() < 1e-4 && (x[1] - 1.0).abs() < 1e-4,
            "{x:?} {v}"
        );
    }
}
