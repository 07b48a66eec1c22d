//! Paper 2's viscosity estimators on depth sequences ("Discriminating Liquids Using a Robotic
//! Kitchen Assistant"): the surface-motion signal σ\[t\] ([`signal`]) over a
//! circular region C of the liquid surface found in the depth ([`surface`]), the trigger and the
//! exponential decay fit ([`crop`]), PCA features of the raw signal and of its power spectrum
//! ([`features`]), and nearest-neighbour classification and polynomial regression of the
//! kinematic viscosity with the paper's parameter search ([`models`]).
//!
//! ```text
//! frames/NNNNN/depth.exr ─▶ table plane, surface patch S, circle C (first frame)
//!   ─▶ e_t (heights in C) ─▶ v_t (variance over n frames) ─▶ σ[t] (mean of v_t ≥ 0)
//!   ─▶ trigger (σ > θ, then < θ) ─▶ d_raw (N_raw = 500) ─▶ k (log-linear fit), |FFT|²
//!   ─▶ PCA ─▶ f = [λ_d f_d, λ_ft f_ft, k] ─▶ 1-NN class; polynomial regression ν (cSt)
//! ```
//!
//! Choices where the paper is open, in one place: the variance window n = 10 frames; σ as the
//! mean of the variance map (the text's "selective mean"; its formula prints a max); the
//! threshold θ_sigma, "manually tuned" in the paper, is a floor set from the training set to
//! 0.3 × the 10th percentile of the sequences' peak σ, and the trigger also waits for σ's rise
//! over the level it settles to (the sensor's noise floor, read from the recording) to fall to
//! ρ = 0.8 of its running peak ([`crop::trigger_relative`], [`TRIGGER_RHO`]: one fixed θ cannot
//! suit peaks that differ tenfold between containers, and a rise measured from 0 never falls
//! under ρ × its peak where the push lifts σ only a little over the floor); PCA fitted once on the whole training set (unsupervised), leave-one-out applied to
//! the classifier and the regression; regression inputs standardised (least squares is invariant
//! to it, the conditioning is not); the weights λ = c/N with c found by Nelder–Mead at the grid's
//! middle (started from the best points of a log grid), as the paper's search converged to
//! λ_d = 5/N_d, λ_ft = 1/N_ft. The regression's (N_d, N_ft) is the paper's minimum of E_R by
//! default; [`models::RegressionSelection::OneStandardError`] takes instead the fewest components
//! within one standard error of that minimum (E_R's map is flat near its minimum, and models of
//! equal training E_R extrapolate to unseen containers very differently).

pub mod crop;
pub mod features;
pub mod models;
pub mod recording;
pub mod signal;
pub mod surface;

use anyhow::{bail, Context, Result};
use crop::DecayFit;
use features::{power_spectrum, FeatureParams, Pca, Projections};
use models::{PolyRegression, RegressionSelection, SearchMap};
use serde::{Deserialize, Serialize};
use std::path::Path;

/// σ\[t\] of one recording, with the region it was read from.
#[derive(Clone, Debug)]
pub struct SurfaceMotion {
    /// σ\[t\], mm², one per frame.
    pub sigma: Vec<f64>,
    /// Where the elevations were read.
    pub region: surface::SurfaceRegion,
}

/// `estimate viscosity SEQUENCE --model M` as a record (what `--json` prints; the Python
/// bindings' `estimate_viscosity`): the sequence's surface motion classified and regressed by
/// the trained `model`.
pub fn estimate_recording(
    dir: &Path,
    model: &ViscosityModel,
) -> Result<crate::records::estimate::ViscosityEstimateOutput<ViscosityEstimate>> {
    let motion = surface_motion(dir, model.window)?;
    let estimate = model
        .estimate(&motion.sigma)
        .with_context(|| format!("{}: no viscosity estimate", dir.display()))?;
    Ok(crate::records::estimate::ViscosityEstimateOutput {
        sequence: dir.to_path_buf(),
        estimate,
    })
}

/// Reads the sequence at `dir` and computes its σ\[t\] with variance window `window` frames.
/// Refuses a recording in which a frame lost its depth over the liquid
/// ([`signal::check_region_coverage`]): σ would read the dropout as a still surface.
pub fn surface_motion(dir: &Path, window: usize) -> Result<SurfaceMotion> {
    let seq = recording::read_sequence(dir)?;
    let region = surface::find_region(&seq.frames[0], &seq.camera).with_context(|| {
        format!(
            "{}: no surface found in frame 0",
            dir.join("frames/00000").display()
        )
    })?;
    let maps = signal::elevation_maps(&seq, &region);
    signal::check_region_coverage(&maps)
        .with_context(|| format!("{}: a broken recording", dir.display()))?;
    let sigma = signal::sigma_from_maps(&maps, window);
    Ok(SurfaceMotion { sigma, region })
}

/// One cropped trial: where the trigger fired, d_raw, its decay fit and its power spectrum.
#[derive(Clone, Debug)]
pub struct Trial {
    /// Frame at which d_raw starts.
    pub start: usize,
    /// d_raw, in units of the trigger threshold ([`crop::crop`]).
    pub d_raw: Vec<f64>,
    /// The exponential fit.
    pub fit: DecayFit,
    /// |FFT(d_raw)|², one-sided.
    pub spectrum: Vec<f64>,
}

/// Crops σ (trigger floor `theta` mm², relative threshold `rho`) and extracts d_raw's decay
/// and spectrum.
pub fn trial(sigma: &[f64], theta: f64, rho: f64, n_raw: usize) -> Result<Trial> {
    let (start, d_raw) = crop::crop(sigma, theta, rho, n_raw)?;
    let fit = crop::fit_decay(&d_raw)?;
    let spectrum = power_spectrum(&d_raw);
    Ok(Trial {
        start,
        d_raw,
        fit,
        spectrum,
    })
}

/// A liquid class of the training set.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
pub struct LiquidClass {
    /// Its name.
    pub name: String,
    /// Its kinematic viscosity, cSt (the regression's target).
    pub viscosity_cst: f64,
}

/// A trained model: everything `estimate viscosity` needs (`model.json`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
pub struct ViscosityModel {
    /// [`crate::records::VISCOSITY_MODEL_VERSION`]; a model written before the field existed
    /// reads as version 1 (its shape is version 1).
    #[serde(default)]
    pub format_version: crate::records::FormatVersion<{ crate::records::VISCOSITY_MODEL_VERSION }>,
    /// The variance window n, frames.
    pub window: usize,
    /// N_raw, frames.
    pub n_raw: usize,
    /// θ_sigma, mm²: the trigger's floor.
    pub theta_sigma: f64,
    /// The trigger's relative threshold ([`crop::trigger_relative`]).
    pub trigger_rho: f64,
    /// PCA of the raw signals.
    pub pca_raw: Pca,
    /// PCA of the power spectra.
    pub pca_spectrum: Pca,
    /// The classes (label = index).
    pub classes: Vec<LiquidClass>,
    /// The training trials' projections and labels (the NN's memory).
    pub training: Vec<(Projections, usize)>,
    /// Nearest-neighbour parameters (N_d, N_ft, λ_d, λ_ft).
    pub nn: FeatureParams,
    /// Regression parameters.
    pub regression_params: FeatureParams,
    /// The regression fitted on every training trial.
    pub regression: PolyRegression,
    /// The search maps behind `nn` and `regression_params`.
    pub search: Search,
}

/// The parameter search's record.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
pub struct Search {
    /// c_d, c_ft of λ_d = c_d / N_d, λ_ft = c_ft / N_ft (Nelder–Mead).
    pub weights: (f64, f64),
    /// E_NN over the (N_d, N_ft) grid.
    pub nn: SearchMap,
    /// E_R (cSt) over the grid.
    pub regression: SearchMap,
    /// How `regression_params` was chosen from `regression` (models written before the choice
    /// existed took the minimum).
    #[serde(default)]
    pub regression_selection: RegressionSelection,
    /// The E_R bound the one-standard-error rule applied (the minimum plus its standard error),
    /// cSt; `None` under the paper's minimum.
    #[serde(default)]
    pub regression_bound: Option<f64>,
}

/// One labelled training recording.
#[derive(Clone, Debug)]
pub struct TrainingSignal {
    /// σ\[t\].
    pub sigma: Vec<f64>,
    /// Index into the classes.
    pub label: usize,
}

/// What training did with each recording: its trial, or why it has none.
pub type TrainingTrials = Vec<Result<Trial, String>>;

/// The trigger's default relative threshold (`eval viscosity --trigger-rho`): the crop starts
/// once σ's rise over its settled level has fallen to 0.8 of its peak. Chosen on the full training
/// sweep's leave-one-out errors with n = 10: ρ = 0.8–0.9 form a plateau (NN 7–8, regression-based
/// 4–11 errors of 357; ρ = 0.5: 13 and 16), and 0.8 is its lowest ρ, the one that leaves the most
/// of the push itself out of the crop (paper 2's reason for a θ_sigma under the peak).
pub const TRIGGER_RHO: f64 = 0.8;

/// Refuses a trigger threshold ρ outside [0, 1) ([`crop::trigger_relative`]).
pub fn check_trigger_rho(trigger_rho: f64) -> Result<()> {
    if !(0.0..1.0).contains(&trigger_rho) {
        bail!("the trigger's relative threshold ρ must lie in [0, 1) (got {trigger_rho})");
    }
    Ok(())
}

/// Most components searched per PCA.
pub const MAX_COMPONENTS: usize = 20;

impl ViscosityModel {
    /// Trains on `signals` (σ\[t\] with class labels into `classes`, read with variance window
    /// `window`): θ_sigma, the crops with the trigger's relative threshold `trigger_rho`
    /// ([`crop::trigger_relative`]), both PCAs, the parameter searches and the final regression,
    /// its (N_d, N_ft) chosen by `selection`. Recordings whose trial fails are left out (reported
    /// per recording in the returned list).
    pub fn train(
        signals: &[TrainingSignal],
        classes: Vec<LiquidClass>,
        window: usize,
        n_raw: usize,
        trigger_rho: f64,
        selection: RegressionSelection,
    ) -> Result<(ViscosityModel, TrainingTrials)> {
        check_trigger_rho(trigger_rho)?;
        let mut peaks: Vec<f64> = signals
            .iter()
            .map(|s| s.sigma.iter().copied().fold(0.0, f64::max))
            .collect();
        peaks.sort_by(f64::total_cmp);
        let Some(p10) = peaks.get(peaks.len() / 10).copied() else {
            bail!("no training recordings");
        };
        let theta_sigma = 0.3 * p10;
        let trials: TrainingTrials = signals
            .iter()
            .map(|s| trial(&s.sigma, theta_sigma, trigger_rho, n_raw).map_err(|e| e.to_string()))
            .collect();
        let good: Vec<(&Trial, usize)> = trials
            .iter()
            .zip(signals)
            .filter_map(|(t, s)| t.as_ref().ok().map(|t| (t, s.label)))
            .collect();
        if good.len() < 4 {
            // Say why: the first failure stands for the rest (a sweep's recordings usually
            // fail alike, e.g. pushes too weak to lift σ clear of the sensor's noise).
            let first = trials.iter().find_map(|t| t.as_ref().err());
            bail!(
                "only {} of {} training recordings gave a trial: too few to train{}",
                good.len(),
                signals.len(),
                first.map_or(String::new(), |e| format!(" (the first failure: {e})"))
            );
        }
        let keep = MAX_COMPONENTS.min(good.len() - 1);
        let raws: Vec<Vec<f64>> = good.iter().map(|(t, _)| t.d_raw.clone()).collect();
        let spectra: Vec<Vec<f64>> = good.iter().map(|(t, _)| t.spectrum.clone()).collect();
        let pca_raw = Pca::fit(&raws, keep);
        let pca_spectrum = Pca::fit(&spectra, keep);
        let training: Vec<(Projections, usize)> = good
            .iter()
            .map(|(t, l)| {
                (
                    Projections {
                        raw: pca_raw.project(&t.d_raw, keep),
                        spectrum: pca_spectrum.project(&t.spectrum, keep),
                        k: t.fit.k,
                    },
                    *l,
                )
            })
            .collect();
        let proj: Vec<Projections> = training.iter().map(|t| t.0.clone()).collect();
        let labels: Vec<usize> = training.iter().map(|t| t.1).collect();
        let targets: Vec<f64> = labels.iter().map(|l| classes[*l].viscosity_cst).collect();
        let n_max = (keep, keep);
        // Weights: Nelder–Mead on log c at the grid's middle, from a few starts.
        let mid = keep.div_ceil(2);
        let e_nn_at = |c: &[f64], n_d: usize, n_ft: usize| {
            let p = FeatureParams {
                n_d,
                n_ft,
                lambda_d: c[0].exp() / n_d as f64,
                lambda_ft: c[1].exp() / n_ft as f64,
            };
            models::nn_loo_error(&models::features_all(&proj, &p), &labels)
        };
        // E_NN is piecewise constant in the weights, so a simplex started on a plateau stops at
        // once: the starts are a log grid over c ∈ [10⁻⁴, 10²] (k is unweighted, and the PCA
        // projections are in mm² × √N_raw, so the useful range is wide); the best starts are
        // refined.
        let grid: Vec<f64> = (0..=12)
            .map(|i| (10f64).ln() * (-4.0 + 0.5 * i as f64))
            .collect();
        let mut starts: Vec<(f64, [f64; 2])> = grid
            .iter()
            .flat_map(|&a| grid.iter().map(move |&b| [a, b]))
            .map(|c| (e_nn_at(&c, mid, mid), c))
            .collect();
        starts.sort_by(|a, b| a.0.total_cmp(&b.0));
        let mut best_c = (starts[0].0, starts[0].1.to_vec());
        for (_, start) in starts.iter().take(4) {
            let (c, e) = models::nelder_mead(&|c| e_nn_at(c, mid, mid), start, 0.5, 60);
            if e < best_c.0 - 1e-12 {
                best_c = (e, c);
            }
        }
        let (c_d, c_ft) = (best_c.1[0].exp(), best_c.1[1].exp());
        let nn_map = models::grid_search(n_max, &|d, f| (c_d / d as f64, c_ft / f as f64), &|p| {
            Some(models::nn_loo_error(
                &models::features_all(&proj, p),
                &labels,
            ))
        });
        let regression_map = models::grid_search(n_max, &|_, _| (1.0, 1.0), &|p| {
            let inputs = p.n_d + p.n_ft + 1;
            if models::regression_terms(inputs) + 2 > proj.len() {
                return None;
            }
            models::regression_loo_rmse(&models::features_all(&proj, p), &targets)
        });
        if !regression_map.best_error.is_finite() {
            bail!(
                "{} training trials are too few for even the smallest regression",
                proj.len()
            );
        }
        let (regression_params, regression_bound) = match selection {
            RegressionSelection::MinimumError => (regression_map.best, None),
            RegressionSelection::OneStandardError => {
                let (_, loo) = PolyRegression::fit(
                    &models::features_all(&proj, &regression_map.best),
                    &targets,
                );
                let se = loo
                    .as_deref()
                    .and_then(models::rmse_standard_error)
                    .unwrap_or(0.0);
                let bound = regression_map.best_error + se;
                (models::simplest_within(&regression_map, bound), Some(bound))
            }
        };
        let (regression, _) =
            PolyRegression::fit(&models::features_all(&proj, &regression_params), &targets);
        Ok((
            ViscosityModel {
                format_version: crate::records::FormatVersion,
                window,
                n_raw,
                theta_sigma,
                trigger_rho,
                pca_raw,
                pca_spectrum,
                classes,
                training,
                nn: nn_map.best,
                regression_params,
                regression,
                search: Search {
                    weights: (c_d, c_ft),
                    nn: nn_map,
                    regression: regression_map,
                    regression_selection: selection,
                    regression_bound,
                },
            },
            trials,
        ))
    }

    /// The projections of a trial under this model's bases.
    pub fn project(&self, t: &Trial) -> Projections {
        let keep = self.pca_raw.components.len();
        Projections {
            raw: self.pca_raw.project(&t.d_raw, keep),
            spectrum: self.pca_spectrum.project(&t.spectrum, keep),
            k: t.fit.k,
        }
    }

    /// Classifies and regresses the recording with σ\[t\] `sigma`.
    pub fn estimate(&self, sigma: &[f64]) -> Result<ViscosityEstimate> {
        let t = trial(sigma, self.theta_sigma, self.trigger_rho, self.n_raw)?;
        Ok(self.estimate_trial(&t))
    }

    /// [`ViscosityModel::estimate`] of a cropped trial.
    pub fn estimate_trial(&self, t: &Trial) -> ViscosityEstimate {
        let proj = self.project(t);
        let memory: Vec<Vec<f64>> = self
            .training
            .iter()
            .map(|(p, _)| p.features(&self.nn))
            .collect();
        let nn = models::nearest(&proj.features(&self.nn), &memory, None).unwrap_or(0);
        let class = self.training[nn].1;
        let viscosity_cst = self
            .regression
            .predict(&proj.features(&self.regression_params));
        ViscosityEstimate {
            nn_class: self.classes[class].name.clone(),
            nn_label: class,
            viscosity_cst,
            regression_label: self.nearest_class(viscosity_cst),
            k_per_frame: t.fit.k,
            start_frame: t.start,
        }
    }

    /// The class whose viscosity is closest to `nu` (the paper's regression-based
    /// classification).
    pub fn nearest_class(&self, nu: f64) -> usize {
        (0..self.classes.len())
            .min_by(|&a, &b| {
                (self.classes[a].viscosity_cst - nu)
                    .abs()
                    .total_cmp(&(self.classes[b].viscosity_cst - nu).abs())
            })
            .unwrap_or(0)
    }

    /// Reads a `model.json` (at most [`crate::estimate::sensor_files::MAX_TABLE_BYTES`]) and
    /// checks every parameter ([`ViscosityModel::check`]).
    pub fn load(path: &Path) -> Result<ViscosityModel> {
        use crate::estimate::sensor_files::{read_text, MAX_TABLE_BYTES};
        let text = read_text(path, MAX_TABLE_BYTES)?;
        let m: ViscosityModel = serde_json::from_str(&text)
            .with_context(|| format!("{}: not a viscosity model", path.display()))?;
        m.check()
            .with_context(|| format!("{}: not a usable viscosity model", path.display()))?;
        Ok(m)
    }

    /// Checks every parameter's range and that the parts fit together; the error names the field.
    pub fn check(&self) -> Result<()> {
        let m = self;
        if !(2..=MAX_WINDOW).contains(&m.window) {
            bail!(
                "window = {} frames: the variance window must lie in [2, {MAX_WINDOW}]",
                m.window
            );
        }
        if !(8..=MAX_N_RAW).contains(&m.n_raw) {
            bail!(
                "n_raw = {} frames: N_raw must lie in [8, {MAX_N_RAW}]",
                m.n_raw
            );
        }
        if !(m.theta_sigma > 0.0 && m.theta_sigma <= MAX_THETA_SIGMA) {
            bail!(
                "theta_sigma = {} mm²: the trigger's floor must lie in (0, {MAX_THETA_SIGMA}] mm²",
                m.theta_sigma
            );
        }
        check_trigger_rho(m.trigger_rho).context("trigger_rho")?;
        let finite = |field: &str, v: &[f64]| -> Result<()> {
            match v.iter().position(|x| !x.is_finite()) {
                Some(i) => bail!("{field}[{i}] = {} is not finite", v[i]),
                None => Ok(()),
            }
        };
        let keep = m.pca_raw.components.len();
        if keep == 0 || keep > MAX_COMPONENTS {
            bail!("pca_raw.components: {keep} components, must be 1 to {MAX_COMPONENTS}");
        }
        for (name, pca, len) in [
            ("pca_raw", &m.pca_raw, m.n_raw),
            ("pca_spectrum", &m.pca_spectrum, m.n_raw / 2),
        ] {
            if pca.mean.len() != len {
                bail!(
                    "{name}.mean has {} values, N_raw = {} needs {len}",
                    pca.mean.len(),
                    m.n_raw
                );
            }
            if pca.components.len() != keep || pca.variances.len() != keep {
                bail!(
                    "{name}: {} components and {} variances, pca_raw has {keep}",
                    pca.components.len(),
                    pca.variances.len()
                );
            }
            finite(&format!("{name}.mean"), &pca.mean)?;
            finite(&format!("{name}.variances"), &pca.variances)?;
            for (k, c) in pca.components.iter().enumerate() {
                if c.len() != len {
                    bail!("{name}.components[{k}] has {} values, not {len}", c.len());
                }
                finite(&format!("{name}.components[{k}]"), c)?;
            }
            if let Some(k) = pca.variances.iter().position(|v| *v < 0.0) {
                bail!("{name}.variances[{k}] is negative");
            }
        }
        if m.classes.is_empty() {
            bail!("classes is empty");
        }
        for (k, c) in m.classes.iter().enumerate() {
            if c.name.is_empty() || !(c.viscosity_cst > 0.0 && c.viscosity_cst <= MAX_VISCOSITY_CST)
            {
                bail!(
                    "classes[{k}]: a name and a viscosity_cst in (0, {MAX_VISCOSITY_CST}] cSt are needed (got {:?}, {})",
                    c.name,
                    c.viscosity_cst
                );
            }
        }
        if m.training.is_empty() {
            bail!("training is empty: the nearest neighbour has no memory");
        }
        for (k, (p, label)) in m.training.iter().enumerate() {
            if *label >= m.classes.len() {
                bail!(
                    "training[{k}]: label {label}, but there are {} classes",
                    m.classes.len()
                );
            }
            if p.raw.len() != keep || p.spectrum.len() != keep {
                bail!(
                    "training[{k}]: {} raw and {} spectrum projections, the PCAs keep {keep}",
                    p.raw.len(),
                    p.spectrum.len()
                );
            }
            finite(&format!("training[{k}].raw"), &p.raw)?;
            finite(&format!("training[{k}].spectrum"), &p.spectrum)?;
            finite(&format!("training[{k}].k"), &[p.k])?;
        }
        for (name, p) in [("nn", &m.nn), ("regression_params", &m.regression_params)] {
            if !(1..=keep).contains(&p.n_d) || !(1..=keep).contains(&p.n_ft) {
                bail!(
                    "{name}: n_d = {} and n_ft = {} must lie in [1, {keep}] (the PCAs' components)",
                    p.n_d,
                    p.n_ft
                );
            }
            let weight_ok = |w: f64| w.is_finite() && w >= 0.0;
            if !(weight_ok(p.lambda_d) && weight_ok(p.lambda_ft)) {
                bail!(
                    "{name}: lambda_d = {} and lambda_ft = {} must be finite and ≥ 0",
                    p.lambda_d,
                    p.lambda_ft
                );
            }
        }
        let inputs = m.regression_params.n_d + m.regression_params.n_ft + 1;
        let r = &m.regression;
        if r.standardise.len() != inputs || r.coefficients.len() != models::regression_terms(inputs)
        {
            bail!(
                "regression: {} standardisations and {} coefficients, regression_params ({} inputs) need {inputs} and {}",
                r.standardise.len(),
                r.coefficients.len(),
                inputs,
                models::regression_terms(inputs)
            );
        }
        finite("regression.coefficients", &r.coefficients)?;
        if let Some(i) = r
            .standardise
            .iter()
            .position(|(mean, sd)| !(mean.is_finite() && sd.is_finite() && *sd > 0.0))
        {
            bail!(
                "regression.standardise[{i}] = {:?}: a finite mean and a positive deviation are needed",
                r.standardise[i]
            );
        }
        Ok(())
    }
}

/// Longest variance window n a model may ask for, frames (10 s at 30 Hz; the default is 10).
pub const MAX_WINDOW: usize = 300;
/// Longest N_raw a model may ask for, frames (10 minutes at 30 Hz; paper 2's is 500).
pub const MAX_N_RAW: usize = 18_000;
/// Largest trigger floor θ_sigma, mm²: a 10 cm standard deviation of the surface's height, far
/// beyond any slosh that stays in a container (trained floors are around 0.01–1 mm²).
pub const MAX_THETA_SIGMA: f64 = 1e4;
/// Largest class viscosity, cSt (honey is about 10⁴).
pub const MAX_VISCOSITY_CST: f64 = 1e6;

/// What `estimate viscosity` says of one recording.
#[derive(Clone, Debug, PartialEq, Serialize, schemars::JsonSchema)]
pub struct ViscosityEstimate {
    /// The nearest neighbour's class.
    pub nn_class: String,
    /// Its label.
    pub nn_label: usize,
    /// The regression's kinematic viscosity, cSt.
    pub viscosity_cst: f64,
    /// The class nearest in viscosity to the regression's value.
    pub regression_label: usize,
    /// The fitted decay, per frame.
    pub k_per_frame: f64,
    /// Frame where d_raw starts.
    pub start_frame: usize,
}
