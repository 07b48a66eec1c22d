//! `liquidsim eval viscosity`: paper 2's protocol on simulated sequences, against the truth.
//!
//! Training (§V-B/C): σ\[t\] of every sequence of the training dataset, the model with its
//! parameter search, and the leave-one-out errors E_NN and E_R with the regression-based
//! classification, per condition (liquid, container, fill) as in Fig. 5. Tests (§VI–VII): every
//! `--test` dataset classified and regressed by the trained model, per condition as in Fig. 6
//! (unseen liquids get the nearest training class and a viscosity). Sequences that fail (no
//! surface found, a trigger that never fires, too short for N_raw) are counted and listed.
//! Also a physics check the paper could not make: the fitted decay k against the model's 2γ.

mod figures;

use super::predictions::{self, PredictionUnit, Threshold};
use crate::estimate::sensor_files::{read_text, MAX_TABLE_BYTES};
use crate::estimate::viscosity::{
    self, models, models::RegressionSelection, signal::DEFAULT_WINDOW, LiquidClass, TrainingSignal,
    Trial, ViscosityModel, TRIGGER_RHO,
};
use crate::io::output_dir::{OutputDir, OutputKind};
use crate::records::predictions::ViscosityPrediction;
use crate::records::{dataset::ManifestEntry, sequence::SequenceEntry};
use anyhow::{bail, Context, Result};
use serde::Serialize;
use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// Paper 2's training figures (§VI): NN leave-one-out errors 7 of 360, regression-based
/// classification errors 12 of 360.
pub const PAPER_TRAINING: (f64, f64) = (7.0 / 360.0, 12.0 / 360.0);
/// Paper 2's optimum parameter sets (N_d, N_ft, λ_d, λ_ft): NN and regression.
pub const PAPER_PARAMS: [(usize, usize, f64, f64); 2] =
    [(15, 6, 5.0 / 15.0, 1.0 / 6.0), (6, 13, 1.0, 1.0)];
/// Paper 2's robot test (§VII): NN classification rates for milk, cream, buttermilk.
pub const PAPER_ROBOT: [(&str, f64); 3] = [("milk", 1.0), ("cream", 0.82), ("buttermilk", 0.0)];

/// One sequence of a dataset with its truth.
#[derive(Clone, Debug, Serialize, schemars::JsonSchema)]
pub struct SequenceTruth {
    /// Folder.
    pub dir: PathBuf,
    /// The manifest's sample index (null where it gives none: only predictions need it).
    pub index: Option<u64>,
    /// The manifest's run (null where it gives none).
    pub run: Option<u64>,
    /// Liquid name.
    pub liquid: String,
    /// Its kinematic viscosity, cSt.
    pub viscosity_cst: f64,
    /// Container kind and index in the sweep's axis.
    pub container: String,
    /// See `container`.
    pub container_index: u64,
    /// Fill fraction of full.
    pub fill_fraction: f64,
    /// Trial (run) number within its combination.
    pub trial: u64,
    /// The fundamental's damping rate γ, 1/s (σ decays at 2γ).
    pub gamma_per_s: f64,
    /// Frame rate, Hz.
    pub fps: f64,
    /// Who pushed: `human` or `robot`.
    pub push: String,
}

impl SequenceTruth {
    /// The condition label of Fig. 5/6: container (index), fill, liquid.
    pub fn condition(&self) -> String {
        format!(
            "{}#{} {:.2} {}",
            self.container, self.container_index, self.fill_fraction, self.liquid
        )
    }
}

/// Reads a sequence dataset's manifest and each sequence's truth.
pub fn read_dataset(dir: &Path) -> Result<Vec<SequenceTruth>> {
    let manifest = dir.join("manifest.jsonl");
    if !manifest.is_file() {
        bail!("{}: not a dataset (no manifest.jsonl)", dir.display());
    }
    let text = read_text(&manifest, MAX_TABLE_BYTES)?;
    let mut out = Vec::new();
    for (i, line) in text.lines().enumerate() {
        let at = || format!("{}:{}", manifest.display(), i + 1);
        let v: ManifestEntry =
            serde_json::from_str(line).with_context(|| format!("{}: damaged", at()))?;
        if v.frames.is_none() {
            bail!(
                "{}: sample {} is a still view, not a sequence: evaluate a sequence sweep",
                at(),
                v.index.map_or("null".to_string(), |k| k.to_string())
            );
        }
        let path = dir.join(
            v.path
                .as_deref()
                .with_context(|| format!("{}: no path", at()))?,
        );
        let seq_path = path.join("sequence.json");
        let seq: SequenceEntry = serde_json::from_str(&read_text(&seq_path, MAX_TABLE_BYTES)?)
            .with_context(|| format!("{}: damaged", seq_path.display()))?;
        let num = |x: Option<f64>, what: &str| x.with_context(|| format!("{}: no {what}", at()));
        let fundamental = seq.modes.as_ref().and_then(|m| m.first());
        out.push(SequenceTruth {
            dir: path.clone(),
            index: v.index,
            run: v.run,
            liquid: v.liquid.unwrap_or_else(|| "?".into()),
            viscosity_cst: num(v.viscosity_cst, "viscosity_cst")?,
            container: v.container.unwrap_or_else(|| "?".into()),
            container_index: v.container_index.unwrap_or(0),
            fill_fraction: num(v.fill_fraction, "fill_fraction")?,
            trial: v.run_in_combination.unwrap_or(0),
            gamma_per_s: fundamental.and_then(|m| m.gamma_per_s).unwrap_or(f64::NAN),
            fps: seq.fps.unwrap_or(30.0),
            push: seq.push.and_then(|p| p.kind).unwrap_or_else(|| "?".into()),
        });
    }
    if out.is_empty() {
        bail!("{}: the dataset holds no sequences", dir.display());
    }
    Ok(out)
}

/// One evaluated sequence.
#[derive(Clone, Debug, Serialize, schemars::JsonSchema)]
pub struct SequenceResult {
    /// Its truth.
    pub truth: SequenceTruth,
    /// The NN class (or the error that stopped it).
    pub nn_class: Option<String>,
    /// The regression's viscosity, cSt.
    pub viscosity_cst: Option<f64>,
    /// The class nearest the regression's viscosity.
    pub regression_class: Option<String>,
    /// Fitted decay k, per frame, and the model's 2γ/fps.
    pub k: Option<(f64, f64)>,
    /// Why it failed, if it did.
    pub error: Option<String>,
}

impl SequenceResult {
    /// A sequence that gave no estimate, and why.
    fn failed(truth: &SequenceTruth, error: String) -> SequenceResult {
        SequenceResult {
            truth: truth.clone(),
            nn_class: None,
            viscosity_cst: None,
            regression_class: None,
            k: None,
            error: Some(error),
        }
    }

    fn nn_correct(&self) -> Option<bool> {
        self.nn_class.as_ref().map(|c| *c == self.truth.liquid)
    }
    fn regression_correct(&self) -> Option<bool> {
        self.regression_class
            .as_ref()
            .map(|c| *c == self.truth.liquid)
    }
}

/// The results of one dataset.
#[derive(Clone, Debug, Serialize, schemars::JsonSchema)]
pub struct DatasetResults {
    /// Its folder.
    pub dataset: PathBuf,
    /// Per sequence.
    pub sequences: Vec<SequenceResult>,
}

impl DatasetResults {
    /// (failed sequences, all).
    pub fn failures(&self) -> (usize, usize) {
        (
            self.sequences.iter().filter(|s| s.error.is_some()).count(),
            self.sequences.len(),
        )
    }

    /// (NN errors, regression-class errors, evaluated) over sequences of known liquids.
    pub fn errors(&self, known: &[String]) -> (usize, usize, usize) {
        let ok: Vec<&SequenceResult> = self
            .sequences
            .iter()
            .filter(|s| s.error.is_none() && known.contains(&s.truth.liquid))
            .collect();
        (
            ok.iter().filter(|s| s.nn_correct() == Some(false)).count(),
            ok.iter()
                .filter(|s| s.regression_correct() == Some(false))
                .count(),
            ok.len(),
        )
    }

    /// Per condition: (NN correct, n, regression mean, std, truth ν).
    pub fn by_condition(&self) -> BTreeMap<String, (usize, usize, f64, f64, f64)> {
        let mut groups: BTreeMap<String, Vec<&SequenceResult>> = BTreeMap::new();
        for s in self.sequences.iter().filter(|s| s.error.is_none()) {
            groups.entry(s.truth.condition()).or_default().push(s);
        }
        groups
            .into_iter()
            .map(|(k, v)| {
                let nus: Vec<f64> = v.iter().filter_map(|s| s.viscosity_cst).collect();
                let (m, sd) = super::stats::mean_std(&nus);
                let correct = v.iter().filter(|s| s.nn_correct() == Some(true)).count();
                (k, (correct, v.len(), m, sd, v[0].truth.viscosity_cst))
            })
            .collect()
    }
}

/// The whole evaluation.
#[derive(Clone, Debug, Serialize, schemars::JsonSchema)]
pub struct ViscosityReport {
    /// [`crate::records::VISCOSITY_REPORT_VERSION`].
    pub format_version: crate::records::FormatVersion<{ crate::records::VISCOSITY_REPORT_VERSION }>,
    /// The training dataset's leave-one-out results.
    pub training: DatasetResults,
    /// E_NN and E_R (cSt) of the chosen parameters.
    pub e_nn: f64,
    /// See `e_nn`.
    pub e_r_cst: f64,
    /// The test datasets' results.
    pub tests: Vec<DatasetResults>,
    /// The trained model.
    pub model: ViscosityModel,
    /// Per training liquid, the mean ratio of the fitted k to the model's 2γ/fps.
    pub k_over_2gamma: BTreeMap<String, f64>,
    /// One trial per training liquid for the plots: (liquid, d_raw, k, α, t_cutoff, spectrum).
    #[serde(skip)]
    pub examples: Vec<(String, Trial)>,
    /// A user's estimator scored from `--predictions FILE` on the training dataset's
    /// sequences, beside the leave-one-out results.
    pub predictions: Option<ViscosityPredictions>,
    /// The figures `--fail-above METRIC=VALUE` checks ([`ViscosityReport::metric_names`]).
    pub metrics: BTreeMap<String, f64>,
}

/// A user's estimator on the dataset's sequences: its classes and viscosities against the
/// truth, as the built-in models' are.
#[derive(Clone, Debug, Serialize, schemars::JsonSchema)]
pub struct ViscosityPredictions {
    /// The predictions file.
    pub file: PathBuf,
    /// Whether its lines name samples or runs (one sequence each either way).
    pub unit: PredictionUnit,
    /// Per sequence: `nn_class` is the predicted liquid, `viscosity_cst` the predicted
    /// viscosity, `regression_class` the training class nearest it; `error` says a line
    /// predicted nothing.
    pub results: DatasetResults,
    /// (wrong, given) liquid predictions.
    pub class_errors: (usize, usize),
    /// (wrong, given) classes nearest the predicted viscosity.
    pub regression_class_errors: (usize, usize),
    /// Root-mean-square error of the predicted viscosities, cSt (null: none given).
    pub rmse_cst: f64,
    /// Lines that predicted nothing.
    pub failed: usize,
}

fn percent_of((wrong, n): (usize, usize)) -> f64 {
    if n == 0 {
        f64::NAN
    } else {
        100.0 * wrong as f64 / n as f64
    }
}

/// Reads `file` for the dataset's sequences: every one needs the id (`index` or `run`) that the
/// file names them by.
fn read_predictions(
    file: &Path,
    truths: &[SequenceTruth],
) -> Result<predictions::Predictions<ViscosityPrediction>> {
    let samples = truths.iter().filter_map(|t| t.index).collect();
    let runs = truths.iter().filter_map(|t| t.run).collect();
    let p = predictions::read::<ViscosityPrediction>(file, &samples, &runs)?;
    for t in truths {
        let (id, name) = match p.unit {
            PredictionUnit::Sample => (t.index, "index"),
            PredictionUnit::Run => (t.run, "run"),
        };
        if id.is_none() {
            bail!(
                "{}: predicts by {}, but the dataset's manifest gives {} no \"{name}\"",
                file.display(),
                p.unit,
                t.dir.display()
            );
        }
    }
    Ok(p)
}

/// Scores the predictions `p` of `file` against the dataset's `truths` (classes from `model`).
fn score_predictions(
    file: &Path,
    p: &predictions::Predictions<ViscosityPrediction>,
    truths: &[SequenceTruth],
    model: &ViscosityModel,
    dataset: &Path,
) -> Result<ViscosityPredictions> {
    let mut sequences = Vec::new();
    let (mut class, mut reg, mut sq) = ((0, 0), (0, 0), Vec::new());
    for t in truths {
        let id = match p.unit {
            PredictionUnit::Sample => t.index,
            PredictionUnit::Run => t.run,
        };
        let Some(line) = id.and_then(|id| p.by_id.get(&id)) else {
            bail!("{}: no prediction for {}", file.display(), t.dir.display());
        };
        if line.viscosity_cst.is_none() && line.liquid.is_none() {
            sequences.push(SequenceResult::failed(t, "no prediction (null)".into()));
            continue;
        }
        if let Some(l) = &line.liquid {
            class.0 += usize::from(*l != t.liquid);
            class.1 += 1;
        }
        let nearest = line.viscosity_cst.map(|nu| {
            let c = model.classes[model.nearest_class(nu)].name.clone();
            reg.0 += usize::from(c != t.liquid);
            reg.1 += 1;
            sq.push((nu - t.viscosity_cst).powi(2));
            c
        });
        sequences.push(SequenceResult {
            truth: t.clone(),
            nn_class: line.liquid.clone(),
            viscosity_cst: line.viscosity_cst,
            regression_class: nearest,
            k: None,
            error: None,
        });
    }
    let failed = sequences.iter().filter(|s| s.error.is_some()).count();
    Ok(ViscosityPredictions {
        file: file.to_path_buf(),
        unit: p.unit,
        results: DatasetResults {
            dataset: dataset.to_path_buf(),
            sequences,
        },
        class_errors: class,
        regression_class_errors: reg,
        rmse_cst: if sq.is_empty() {
            f64::NAN
        } else {
            (sq.iter().sum::<f64>() / sq.len() as f64).sqrt()
        },
        failed,
    })
}

/// The signal and trigger settings paper 2 leaves to the user (§IV's n, §V-A's "manually tuned"
/// θ_sigma).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SignalSettings {
    /// Variance window n, frames (≥ 2).
    pub window: usize,
    /// The trigger's relative threshold ρ in [0, 1) ([`viscosity::crop::trigger_relative`]).
    pub trigger_rho: f64,
}

impl Default for SignalSettings {
    fn default() -> Self {
        SignalSettings {
            window: DEFAULT_WINDOW,
            trigger_rho: TRIGGER_RHO,
        }
    }
}

/// σ\[t\] of every sequence with variance window `window` (errors kept per sequence).
fn signals(truths: &[SequenceTruth], window: usize, quiet: bool) -> Vec<Result<Vec<f64>, String>> {
    let bar = if quiet {
        indicatif::ProgressBar::hidden()
    } else {
        indicatif::ProgressBar::new(truths.len() as u64).with_style(
            indicatif::ProgressStyle::with_template(
                "{spinner} sequences {bar:40} {pos}/{len} [{elapsed} < {eta}]",
            )
            .expect("static template"),
        )
    };
    let out = truths
        .iter()
        .map(|t| {
            let r = viscosity::surface_motion(&t.dir, window)
                .map(|m| m.sigma)
                .map_err(|e| format!("{e:#}"));
            bar.inc(1);
            r
        })
        .collect();
    bar.finish_and_clear();
    out
}

/// What `eval viscosity` scores beside paper 2's models.
#[derive(Clone, Debug, Default)]
pub struct UserEstimator<'a> {
    /// A predictions file for the training dataset's sequences.
    pub predictions: Option<&'a Path>,
    /// `--fail-above` thresholds: a metric the report will not have is refused up front.
    pub fail_above: &'a [Threshold],
}

/// Trains on `train` (σ\[t\] and the trigger as `settings` say, the regression's (N_d, N_ft)
/// chosen by `selection`), evaluates leave-one-out and on every `tests` dataset, scores the
/// `user` predictions, and writes report.md, report.json, model.json and the plots into `out`.
pub fn evaluate(
    train: &Path,
    tests: &[PathBuf],
    out: &Path,
    settings: SignalSettings,
    selection: models::RegressionSelection,
    user: &UserEstimator,
    quiet: bool,
) -> Result<ViscosityReport> {
    predictions::check_names(
        user.fail_above,
        &ViscosityReport::metric_names(tests.len(), user.predictions.is_some()),
    )?;
    if settings.window < 2 {
        bail!(
            "the variance window n must be at least 2 frames (got {})",
            settings.window
        );
    }
    // Before any sequence is read (training checks it again for library callers).
    viscosity::check_trigger_rho(settings.trigger_rho)?;
    let dir = OutputDir::create(out, OutputKind::EvalViscosity)?;
    let truths = read_dataset(train)?;
    // The file is read before the long part (the classes come from the truth alone).
    let read = user
        .predictions
        .map(|file| read_predictions(file, &truths).map(|p| (file, p)))
        .transpose()?;
    let sig = signals(&truths, settings.window, quiet);
    let classes = training_classes(&truths, train)?;
    let label = |name: &str| classes.iter().position(|c| c.name == name).unwrap_or(0);
    let training_signals: Vec<TrainingSignal> = sig
        .iter()
        .zip(&truths)
        .filter(|(s, _)| s.is_ok())
        .map(|(s, t)| TrainingSignal {
            sigma: s.clone().unwrap_or_default(),
            label: label(&t.liquid),
        })
        .collect();
    let (model, trials) = ViscosityModel::train(
        &training_signals,
        classes,
        settings.window,
        viscosity::crop::N_RAW,
        settings.trigger_rho,
        selection,
    )?;
    let loo = leave_one_out(&model, train, &truths, &sig, &trials);
    let tests = tests
        .iter()
        .map(|dir| test_results(&model, dir, quiet))
        .collect::<Result<Vec<_>>>()?;
    let predicted = read
        .map(|(file, p)| score_predictions(file, &p, &truths, &model, train))
        .transpose()?;
    let mut report = ViscosityReport {
        predictions: predicted,
        metrics: BTreeMap::new(),
        format_version: crate::records::FormatVersion,
        e_nn: model.search.nn.best_error,
        e_r_cst: loo.e_r_cst,
        training: loo.results,
        tests,
        k_over_2gamma: loo.k_over_2gamma,
        model,
        examples: loo.examples,
    };
    report.metrics = report.compute_metrics();
    write(&report, &dir.file(""))?;
    dir.commit()?;
    Ok(report)
}

/// The training liquids, by viscosity (at least two).
fn training_classes(truths: &[SequenceTruth], train: &Path) -> Result<Vec<LiquidClass>> {
    let mut classes: Vec<LiquidClass> = Vec::new();
    for t in truths {
        if !classes.iter().any(|c| c.name == t.liquid) {
            classes.push(LiquidClass {
                name: t.liquid.clone(),
                viscosity_cst: t.viscosity_cst,
            });
        }
    }
    classes.sort_by(|a, b| a.viscosity_cst.total_cmp(&b.viscosity_cst));
    if classes.len() < 2 {
        bail!(
            "{}: the training set needs at least two liquids",
            train.display()
        );
    }
    Ok(classes)
}

/// The training set's leave-one-out evaluation.
struct LeaveOneOut {
    /// Per training sequence.
    results: DatasetResults,
    /// The chosen regression's E_R, cSt.
    e_r_cst: f64,
    /// Per liquid, the mean fitted k over the model's 2γ/fps.
    k_over_2gamma: BTreeMap<String, f64>,
    /// The first trial of each liquid, for the plots.
    examples: Vec<(String, Trial)>,
}

/// Leave-one-out predictions of `model` over its training sequences (`truths` of the dataset
/// `train`, their signals `sig` and the trials training made of the usable ones): NN classes
/// and regression viscosities, each trial's decay against the model's, and E_R.
fn leave_one_out(
    model: &ViscosityModel,
    train: &Path,
    truths: &[SequenceTruth],
    sig: &[Result<Vec<f64>, String>],
    trials: &[Result<Trial, String>],
) -> LeaveOneOut {
    let classes = &model.classes;
    // The trials that trained the model, in its order.
    let proj: Vec<_> = model.training.iter().map(|t| t.0.clone()).collect();
    let labels: Vec<usize> = model.training.iter().map(|t| t.1).collect();
    let nn_pred = models::nn_loo(&models::features_all(&proj, &model.nn), &labels);
    let targets: Vec<f64> = labels.iter().map(|l| classes[*l].viscosity_cst).collect();
    let (_, loo) = models::PolyRegression::fit(
        &models::features_all(&proj, &model.regression_params),
        &targets,
    );
    let loo = loo.unwrap_or_else(|| vec![f64::NAN; targets.len()]);
    let mut seqs = Vec::new();
    let mut k_ratio: BTreeMap<String, Vec<f64>> = BTreeMap::new();
    let mut examples: Vec<(String, Trial)> = Vec::new();
    // `next` counts the sequences that trained the model, `usable` those with a signal.
    let mut next = 0;
    let mut usable = 0;
    for (i, t) in truths.iter().enumerate() {
        let err = match &sig[i] {
            Err(e) => Some(e.clone()),
            Ok(_) => {
                let tr = &trials[usable];
                usable += 1;
                tr.as_ref().err().cloned()
            }
        };
        if let Some(e) = err {
            seqs.push(SequenceResult::failed(t, e));
            continue;
        }
        let tr = trials[usable - 1].as_ref().expect("checked");
        let nu = targets[next] - loo[next];
        let expect_k = 2.0 * t.gamma_per_s / t.fps;
        k_ratio
            .entry(t.liquid.clone())
            .or_default()
            .push(tr.fit.k / expect_k);
        if !examples.iter().any(|(l, _)| *l == t.liquid) {
            examples.push((t.liquid.clone(), tr.clone()));
        }
        seqs.push(SequenceResult {
            truth: t.clone(),
            nn_class: Some(classes[nn_pred[next]].name.clone()),
            viscosity_cst: Some(nu),
            regression_class: Some(classes[model.nearest_class(nu)].name.clone()),
            k: Some((tr.fit.k, expect_k)),
            error: None,
        });
        next += 1;
    }
    LeaveOneOut {
        results: DatasetResults {
            dataset: train.to_path_buf(),
            sequences: seqs,
        },
        // The chosen regression's E_R (the map's minimum only under the paper's rule).
        e_r_cst: (loo.iter().map(|e| e * e).sum::<f64>() / loo.len().max(1) as f64).sqrt(),
        k_over_2gamma: k_ratio
            .into_iter()
            .map(|(l, v)| (l, v.iter().sum::<f64>() / v.len() as f64))
            .collect(),
        examples,
    }
}

/// The test dataset `dir` classified and regressed by `model`.
fn test_results(model: &ViscosityModel, dir: &Path, quiet: bool) -> Result<DatasetResults> {
    let truths = read_dataset(dir)?;
    let sig = signals(&truths, model.window, quiet);
    let sequences = truths
        .iter()
        .zip(sig)
        .map(|(t, s)| {
            let est = s.and_then(|s| model.estimate(&s).map_err(|e| format!("{e:#}")));
            match est {
                Ok(e) => SequenceResult {
                    truth: t.clone(),
                    nn_class: Some(e.nn_class),
                    viscosity_cst: Some(e.viscosity_cst),
                    regression_class: Some(model.classes[e.regression_label].name.clone()),
                    k: Some((e.k_per_frame, 2.0 * t.gamma_per_s / t.fps)),
                    error: None,
                },
                Err(e) => SequenceResult::failed(t, e),
            }
        })
        .collect();
    Ok(DatasetResults {
        dataset: dir.to_path_buf(),
        sequences,
    })
}

impl ViscosityReport {
    /// The metrics a report has, for `--fail-above`: the training leave-one-out's
    /// `nn_error_pct`, `regression_class_error_pct`, `regression_rmse_cst` and `failed`; per
    /// `--test` dataset k (from 0) `test{k}_nn_error_pct`, `test{k}_regression_class_error_pct`
    /// and `test{k}_failed` (known liquids); with `--predictions`, `predictions_class_error_pct`,
    /// `predictions_regression_class_error_pct`, `predictions_rmse_cst` and
    /// `predictions_failed`.
    pub fn metric_names(tests: usize, with_predictions: bool) -> Vec<String> {
        let mut names: Vec<String> = [
            "nn_error_pct",
            "regression_class_error_pct",
            "regression_rmse_cst",
            "failed",
        ]
        .map(String::from)
        .to_vec();
        for k in 0..tests {
            for m in ["nn_error_pct", "regression_class_error_pct", "failed"] {
                names.push(format!("test{k}_{m}"));
            }
        }
        if with_predictions {
            for m in [
                "class_error_pct",
                "regression_class_error_pct",
                "rmse_cst",
                "failed",
            ] {
                names.push(format!("predictions_{m}"));
            }
        }
        names
    }

    fn compute_metrics(&self) -> BTreeMap<String, f64> {
        let known = self.known();
        let mut m = BTreeMap::new();
        let (nn, rc, n) = self.training.errors(&known);
        m.insert("nn_error_pct".into(), percent_of((nn, n)));
        m.insert("regression_class_error_pct".into(), percent_of((rc, n)));
        m.insert("regression_rmse_cst".into(), self.e_r_cst);
        m.insert("failed".into(), self.training.failures().0 as f64);
        for (k, t) in self.tests.iter().enumerate() {
            let (nn, rc, n) = t.errors(&known);
            m.insert(format!("test{k}_nn_error_pct"), percent_of((nn, n)));
            m.insert(
                format!("test{k}_regression_class_error_pct"),
                percent_of((rc, n)),
            );
            m.insert(format!("test{k}_failed"), t.failures().0 as f64);
        }
        if let Some(p) = &self.predictions {
            m.insert(
                "predictions_class_error_pct".into(),
                percent_of(p.class_errors),
            );
            m.insert(
                "predictions_regression_class_error_pct".into(),
                percent_of(p.regression_class_errors),
            );
            m.insert("predictions_rmse_cst".into(), p.rmse_cst);
            m.insert("predictions_failed".into(), p.failed as f64);
        }
        m
    }

    fn known(&self) -> Vec<String> {
        self.model.classes.iter().map(|c| c.name.clone()).collect()
    }

    /// A few lines for the terminal.
    pub fn summary(&self) -> String {
        let known = self.known();
        let (f, n) = self.training.failures();
        let (nn, rc, m) = self.training.errors(&known);
        let mut s = format!(
            "training ({} sequences, {f} failed): NN leave-one-out errors {nn}/{m} ({:.1} %; paper 7/360 = 1.9 %), regression-based classification errors {rc}/{m} ({:.1} %; paper 12/360 = 3.3 %), E_R = {:.1} cSt\n",
            n,
            100.0 * nn as f64 / m.max(1) as f64,
            100.0 * rc as f64 / m.max(1) as f64,
            self.e_r_cst
        );
        for t in &self.tests {
            let (f, n) = t.failures();
            let (nn, rc, m) = t.errors(&known);
            let _ = writeln!(
                s,
                "test {} ({n} sequences, {f} failed): NN errors {nn}/{m}, regression-class errors {rc}/{m} (known liquids)",
                t.dataset.display()
            );
        }
        if let Some(p) = &self.predictions {
            let _ = writeln!(s, "{}", p.describe());
        }
        s
    }

    /// report.md.
    pub fn markdown(&self) -> String {
        let known = self.known();
        let mut s = String::new();
        let m = &self.model;
        let _ = writeln!(
            s,
            "# Viscosity estimation (paper 2) against the ground truth\n"
        );
        let _ = writeln!(
            s,
            "Training set: `{}`. Classes: {}. θ_sigma floor {:.4} mm², relative trigger ρ = {} (of σ's rise over the level it settles to), variance window n = {}, N_raw = {}.\n",
            self.training.dataset.display(),
            m.classes
                .iter()
                .map(|c| format!("{} ({} cSt)", c.name, c.viscosity_cst))
                .collect::<Vec<_>>()
                .join(", "),
            m.theta_sigma,
            m.trigger_rho,
            m.window,
            m.n_raw
        );
        let _ = writeln!(s, "## Training, leave-one-out (paper 2 §VI, Fig. 5)\n");
        let (f, n) = self.training.failures();
        let (nn, rc, k) = self.training.errors(&known);
        let _ = writeln!(s, "| measure | liquidsim | paper 2 |\n| --- | --- | --- |");
        let paper = |x: f64| format!("{:.0}/360 = {:.1} %", x * 360.0, 100.0 * x);
        let _ = writeln!(
            s,
            "| NN classification error | {nn}/{k} = {:.1} % | {} |",
            100.0 * nn as f64 / k.max(1) as f64,
            paper(PAPER_TRAINING.0)
        );
        let _ = writeln!(
            s,
            "| regression-based classification error | {rc}/{k} = {:.1} % | {} |",
            100.0 * rc as f64 / k.max(1) as f64,
            paper(PAPER_TRAINING.1)
        );
        let _ = writeln!(s, "| regression E_R | {:.2} cSt | — |", self.e_r_cst);
        let [pn, pr] = PAPER_PARAMS;
        let _ = writeln!(
            s,
            "| NN parameters (N_d, N_ft, λ_d, λ_ft) | ({}, {}, {:.3}, {:.3}) | ({}, {}, {:.3}, {:.3}) |",
            m.nn.n_d, m.nn.n_ft, m.nn.lambda_d, m.nn.lambda_ft, pn.0, pn.1, pn.2, pn.3
        );
        let _ = writeln!(
            s,
            "| regression parameters | ({}, {}, 1, 1) | ({}, {}, {}, {}) |",
            m.regression_params.n_d, m.regression_params.n_ft, pr.0, pr.1, pr.2, pr.3
        );
        let rule = match (m.search.regression_selection, m.search.regression_bound) {
            (RegressionSelection::OneStandardError, Some(b)) => format!(
                "fewest components with E_R ≤ {b:.2} cSt (the minimum {:.2} at ({}, {}) plus one standard error)",
                m.search.regression.best_error,
                m.search.regression.best.n_d,
                m.search.regression.best.n_ft
            ),
            _ => "the lowest E_R".to_string(),
        };
        let _ = writeln!(
            s,
            "| regression (N_d, N_ft) chosen by | {rule} | the lowest E_R |"
        );
        let _ = writeln!(s, "| failed sequences | {f}/{n} | — |\n");
        let _ = writeln!(
            s,
            "Nelder–Mead weights: λ_d = {:.3}/N_d, λ_ft = {:.3}/N_ft (paper: 5/N_d, 1/N_ft).\n",
            m.search.weights.0, m.search.weights.1
        );
        let _ = writeln!(
            s,
            "Physics check: fitted k / the model's 2γ (σ is a variance: it decays at twice the amplitude's rate): {}.\n",
            self.k_over_2gamma
                .iter()
                .map(|(l, r)| format!("{l} {r:.2}"))
                .collect::<Vec<_>>()
                .join(", ")
        );
        conditions_table(&mut s, &self.training);
        for t in &self.tests {
            let (f, n) = t.failures();
            let (nn, rc, k) = t.errors(&known);
            let _ = writeln!(s, "## Test `{}` (paper 2 Fig. 6)\n", t.dataset.display());
            let _ = writeln!(
                s,
                "{n} sequences, {f} failed. Known liquids: NN errors {nn}/{k}, regression-class errors {rc}/{k}. Unseen liquids get the nearest training class (the paper colours those blue).\n"
            );
            if t.sequences.iter().any(|s| s.truth.push == "robot") {
                let rates: Vec<String> = PAPER_ROBOT
                    .iter()
                    .map(|(l, r)| format!("{l} {:.0} %", 100.0 * r))
                    .collect();
                let _ = writeln!(
                    s,
                    "Paper 2's robot test (§VII) classified {} of the time.\n",
                    rates.join(", ")
                );
            }
            conditions_table(&mut s, t);
        }
        if let Some(p) = &self.predictions {
            let _ = writeln!(
                s,
                "## Predictions of `{}`\n\n{}. Beside them, paper 2's models above (leave-one-out on the same sequences). In the table, \"NN correct\" counts the predicted liquids that are right and the viscosity column is the predicted one.\n",
                p.file.display(),
                p.describe()
            );
            conditions_table(&mut s, &p.results);
        }
        let failures: Vec<&SequenceResult> = std::iter::once(&self.training)
            .chain(&self.tests)
            .flat_map(|d| &d.sequences)
            .filter(|s| s.error.is_some())
            .collect();
        if !failures.is_empty() {
            let _ = writeln!(s, "## Failed sequences\n");
            for f in failures {
                let _ = writeln!(
                    s,
                    "- `{}`: {}",
                    f.truth.dir.display(),
                    f.error.as_deref().unwrap_or("")
                );
            }
            s.push('\n');
        }
        let _ = writeln!(s, "Plots: `sigma.png` (σ[t] with the fitted exponential), `spectra.png`, `search_nn.png` and `search_regression.png` (Fig. 4), `conditions.png` (Fig. 5/6).");
        s
    }
}

impl ViscosityPredictions {
    /// One line: class errors, regression-class errors, RMSE, failures.
    fn describe(&self) -> String {
        let (c, n) = self.class_errors;
        let (r, m) = self.regression_class_errors;
        format!(
            "predictions {} ({} sequences, {} predicted nothing): liquid errors {c}/{n}, classes nearest the predicted viscosity wrong {r}/{m}, viscosity RMSE {:.2} cSt",
            self.file.display(),
            self.results.sequences.len(),
            self.failed,
            self.rmse_cst
        )
    }
}

fn conditions_table(s: &mut String, d: &DatasetResults) {
    let _ = writeln!(
        s,
        "| condition (container, fill, liquid) | NN correct | regression ν [cSt] | true ν |\n| --- | --- | --- | --- |"
    );
    for (c, (ok, n, m, sd, nu)) in d.by_condition() {
        // The truth is an f32 in the sweep's liquid table: one decimal shows it as written.
        let _ = writeln!(s, "| {c} | {ok}/{n} | {m:.1} ± {sd:.1} | {nu:.1} |");
    }
    s.push('\n');
}

fn write(rep: &ViscosityReport, out: &Path) -> Result<()> {
    std::fs::create_dir_all(out).with_context(|| format!("{}: cannot create", out.display()))?;
    let put = |name: &str, bytes: &[u8]| super::write_atomically(out, name, bytes);
    put("report.json", serde_json::to_string_pretty(rep)?.as_bytes())?;
    put("model.json", serde_json::to_string(&rep.model)?.as_bytes())?;
    figures::write_all(rep, out)?;
    put("report.md", rep.markdown().as_bytes())?;
    Ok(())
}
