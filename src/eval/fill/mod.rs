//! `liquidsim eval fill DATASET [--train DATASET]`: every fill-level method on every run, joined
//! with the ground truth, as the analogues of paper 1's Tables I–IV beside the paper's numbers.
//!
//! Runs are the manifest's `run` groups (one liquid, level and container, several views). Without
//! `--train` the runs are split in two folds (by `run_in_combination` parity, or by `run` parity
//! when every combination has one run): each fold is estimated by the model trained on the other.
//! One model serves every container of a training set (the shipped paper sweeps use one mug).

mod figures;

use super::predictions::{self, PredictionUnit, Predictions, Threshold};
use super::stats::mean_std;
use crate::estimate::fill::depth_model::DepthObservation;
use crate::estimate::fill::{
    check_cup_bottom, features_each, FillEstimate, FillModel, TrainingView, ViewFeatures,
};
use crate::estimate::sensor_files;
use crate::io::output_dir::{OutputDir, OutputKind};
use crate::records::predictions::FillPrediction;
use crate::records::{
    dataset::{DatasetEntry, ManifestEntry},
    meta::MetaSummary,
};
use anyhow::{bail, Context, Result};
use indicatif::{ProgressBar, ProgressStyle};
use rayon::prelude::*;
use serde::Serialize;
use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// The methods, in the paper's order.
pub const METHODS: [&str; 5] = ["RGB_DEPTH", "RGB", "DEPTH", "HARA14", "RAW"];

/// Paper 1, Table I (μ ± σ in mm, then in %): dataset one, dataset two.
pub const PAPER_TABLE_I: [[(f64, f64, f64, f64); 5]; 2] = [
    [
        (3.1, 4.1, 6.7, 10.0),
        (9.0, 11.2, 18.6, 24.6),
        (4.0, 5.0, 9.7, 16.1),
        (10.9, 11.9, 25.6, 33.3),
        (25.2, 18.4, 46.6, 29.6),
    ],
    [
        (7.6, 13.2, 33.6, 68.8),
        (10.6, 17.4, 32.8, 61.5),
        (8.3, 12.4, 35.8, 66.3),
        (19.0, 16.1, 64.0, 75.8),
        (f64::NAN, f64::NAN, f64::NAN, f64::NAN),
    ],
];

/// Paper 1, Table IV: clear vs opaque classification rate (%) at 25/50/75/100 % and overall.
pub const PAPER_TABLE_IV: [(f64, f64); 5] = [
    (0.25, 68.97),
    (0.5, 73.21),
    (0.75, 97.59),
    (1.0, 94.29),
    (f64::NAN, 86.42),
];

/// Paper 1, Table II (error in % of full; HARA14 then RGB_DEPTH) per liquid and level 25/50/75/100 %.
pub const PAPER_TABLE_II: [(&str, [(f64, f64); 4]); 7] = [
    ("water", [(9.6, 9.7), (6.2, 2.9), (4.6, 5.3), (4.7, 10.9)]),
    ("vodka", [(9.4, 4.9), (13.7, 9.0), (6.2, 6.6), (9.6, 8.8)]),
    (
        "olive_oil",
        [(16.5, 6.0), (23.4, 14.0), (20.3, 4.7), (16.7, 3.3)],
    ),
    ("cola", [(19.8, 6.3), (22.2, 7.5), (1.9, 8.9), (4.5, 14.3)]),
    (
        "apple_juice",
        [(18.6, 7.2), (20.3, 2.9), (2.5, 1.8), (12.3, 3.5)],
    ),
    (
        "orange_juice",
        [(62.1, 60.0), (67.6, 5.7), (41.5, 1.9), (16.7, 0.9)],
    ),
    (
        "milk",
        [(67.6, 52.8), (65.9, 4.1), (41.2, 1.6), (16.4, 1.0)],
    ),
];

/// One run's truth, from the manifest and the samples' meta.json.
#[derive(Clone, Debug, Serialize, schemars::JsonSchema)]
pub struct RunTruth {
    /// The manifest's run id.
    pub run: u64,
    /// Run index within its (container, liquid, level) combination.
    pub run_in_combination: u64,
    /// Liquid name.
    pub liquid: String,
    /// Container name.
    pub container: String,
    /// Fill fraction of full.
    pub fill_fraction: f64,
    /// True fill height (m above the inner bottom).
    pub fill_height_m: f64,
    /// True "full" height (m).
    pub full_height_m: f64,
    /// IR refractive index (`None`: IR-opaque).
    pub n_ir: Option<f64>,
    /// The sample folders and their inner-bottom world z.
    pub samples: Vec<(PathBuf, f64)>,
    /// The samples' manifest indices, in the order of `samples` (null where the manifest gives
    /// none: only predictions by sample need them).
    pub indices: Vec<Option<u64>>,
}

/// One evaluated run.
#[derive(Clone, Debug, Serialize, schemars::JsonSchema)]
pub struct RunResult {
    /// The truth.
    pub truth: RunTruth,
    /// The estimate, or why there is none.
    pub estimate: std::result::Result<FillEstimate, String>,
    /// Views that failed (cup not found, unreadable files), with why.
    pub failed_views: Vec<(PathBuf, String)>,
    /// Which fold estimated it.
    pub fold: usize,
    #[serde(skip)]
    observations: Vec<DepthObservation>,
    #[serde(skip)]
    heights: Vec<f64>,
}

impl RunResult {
    /// The height a method gave (m).
    pub fn height(&self, method: &str) -> Option<f64> {
        let e = self.estimate.as_ref().ok()?;
        match method {
            "RGB_DEPTH" => Some(e.rgb_depth_m),
            "RGB" => e.rgb_m,
            "DEPTH" => Some(e.depth_m),
            "HARA14" => Some(e.hara14_m),
            "RAW" => Some(e.raw_m),
            _ => None,
        }
    }
}

/// Level → method → (mean, std) of |error| in % of full.
pub type LevelTable = BTreeMap<String, BTreeMap<String, (f64, f64)>>;

/// The evaluation's results.
#[derive(Clone, Debug, Serialize, schemars::JsonSchema)]
pub struct FillReport {
    /// [`crate::records::FILL_REPORT_VERSION`].
    pub format_version: crate::records::FormatVersion<{ crate::records::FILL_REPORT_VERSION }>,
    /// Evaluated dataset.
    pub dataset: PathBuf,
    /// Training dataset, or "two-fold cross-validation".
    pub training: String,
    /// Sweep name from dataset.json.
    pub sweep: String,
    /// Every run.
    pub runs: Vec<RunResult>,
    /// Table I: method → (mean, std) of |error| in mm and in % of full, and the runs behind it.
    pub table_i: BTreeMap<String, (f64, f64, f64, f64, usize)>,
    /// Table II: liquid → level → method → (mean, std) of |error| in % of full.
    pub table_ii: BTreeMap<String, LevelTable>,
    /// Table III: "real" and "trained" index → (liquid A, liquid B) → classification rate (%).
    pub table_iii: BTreeMap<String, BTreeMap<String, f64>>,
    /// Trained n per clear liquid (mean Eq. 22 r over its training runs).
    pub trained_n: BTreeMap<String, f64>,
    /// Table IV: level → clear/opaque classification rate (%), and "all".
    pub table_iv: BTreeMap<String, (f64, usize)>,
    /// The model(s) used, one per fold.
    pub models: Vec<FillModel>,
    /// The model written to model.json: the `--train` model, or, under cross-validation, one
    /// trained on every run (for `estimate fill --model` on new recordings).
    pub model: FillModel,
    /// A user's estimator scored from `--predictions FILE`, beside the built-in methods.
    pub predictions: Option<FillPredictions>,
    /// The figures `--fail-above METRIC=VALUE` checks ([`FillReport::metric_names`]).
    pub metrics: BTreeMap<String, f64>,
}

/// A user's estimator, scored from its predictions file as the built-in methods are: Table I's
/// row, Table II's breakdown and, where the file says which liquids are opaque, Table IV.
#[derive(Clone, Debug, Serialize, schemars::JsonSchema)]
pub struct FillPredictions {
    /// The predictions file.
    pub file: PathBuf,
    /// Whether its lines name samples (each view scored) or runs.
    pub unit: PredictionUnit,
    /// Every prediction against its truth, in the dataset's order.
    pub scored: Vec<ScoredFillPrediction>,
    /// (mean, std) of |error| in mm and in % of full, and the predictions behind it.
    pub table_i: (f64, f64, f64, f64, usize),
    /// Predictions that were null.
    pub failed: usize,
    /// Liquid → level → (mean, std) of |error| in % of full.
    pub table_ii: BTreeMap<String, BTreeMap<String, (f64, f64)>>,
    /// Level → clear/opaque rate (%) and count, and "all"; empty when the file gives no
    /// `opaque`.
    pub table_iv: BTreeMap<String, (f64, usize)>,
}

/// One prediction and its truth.
#[derive(Clone, Debug, Serialize, schemars::JsonSchema)]
pub struct ScoredFillPrediction {
    /// The sample or run the line named.
    pub id: u64,
    /// Its run.
    pub run: u64,
    /// Liquid name.
    pub liquid: String,
    /// Fill fraction of full.
    pub fill_fraction: f64,
    /// True fill height, m.
    pub fill_height_m: f64,
    /// Predicted fill height, m (null: none).
    pub predicted_m: Option<f64>,
    /// Predicted − true, mm.
    pub error_mm: Option<f64>,
    /// Whether the liquid is IR-opaque.
    pub opaque: bool,
    /// What the line said (null: not given).
    pub predicted_opaque: Option<bool>,
}

/// One estimate to score: a run's (or a view's) truth and a height.
struct Scored<'a> {
    liquid: &'a str,
    fill_fraction: f64,
    truth_m: f64,
    full_m: f64,
    height_m: Option<f64>,
}

/// Table I's row (|error| mean and std in mm and in % of full, count) and Table II's cells
/// (liquid → level → (mean, std) in %) of one method's estimates.
type ErrorTables = (
    (f64, f64, f64, f64, usize),
    BTreeMap<String, BTreeMap<String, (f64, f64)>>,
);

fn error_tables(items: &[Scored]) -> ErrorTables {
    let (mut mm, mut pc) = (Vec::new(), Vec::new());
    let mut groups: BTreeMap<(String, String), Vec<f64>> = BTreeMap::new();
    for it in items {
        if let Some(h) = it.height_m {
            let e = (h - it.truth_m).abs();
            mm.push(e * 1e3);
            pc.push(100.0 * e / it.full_m);
            groups
                .entry((it.liquid.to_string(), level_key(it.fill_fraction)))
                .or_default()
                .push(100.0 * e / it.full_m);
        }
    }
    let (a, b) = mean_std(&mm);
    let (c, d) = mean_std(&pc);
    let mut cells: BTreeMap<String, BTreeMap<String, (f64, f64)>> = BTreeMap::new();
    for ((liquid, level), v) in groups {
        cells.entry(liquid).or_default().insert(level, mean_std(&v));
    }
    ((a, b, c, d, mm.len()), cells)
}

/// Table IV: per level and "all", the rate (%) of right clear/opaque calls among the
/// (fill fraction, call right?) pairs given.
fn clear_opaque_rates(calls: impl Iterator<Item = (f64, bool)>) -> BTreeMap<String, (f64, usize)> {
    let mut by_level: BTreeMap<String, (usize, usize)> = BTreeMap::new();
    for (fraction, ok) in calls {
        for key in [level_key(fraction), "all".to_string()] {
            let c = by_level.entry(key).or_default();
            c.0 += ok as usize;
            c.1 += 1;
        }
    }
    by_level
        .into_iter()
        .map(|(k, (a, n))| (k, (100.0 * a as f64 / n as f64, n)))
        .collect()
}

/// Reads `--predictions FILE` for the dataset's runs (before the long evaluation).
fn read_predictions(file: &Path, runs: &[RunTruth]) -> Result<Predictions<FillPrediction>> {
    let samples = runs
        .iter()
        .flat_map(|r| r.indices.iter().flatten().copied())
        .collect();
    let run_ids = runs.iter().map(|r| r.run).collect();
    let p = predictions::read(file, &samples, &run_ids)?;
    if p.unit == PredictionUnit::Sample {
        if let Some(r) = runs.iter().find(|r| r.indices.iter().any(Option::is_none)) {
            bail!(
                "{}: predicts samples, but the dataset's manifest gives a sample of run {} no \"index\"",
                file.display(),
                r.run
            );
        }
    }
    Ok(p)
}

/// Scores the predictions against the runs' truth.
fn score_predictions(
    file: &Path,
    p: &Predictions<FillPrediction>,
    runs: &[RunTruth],
) -> FillPredictions {
    let mut scored = Vec::new();
    for r in runs {
        let ids: Vec<u64> = match p.unit {
            PredictionUnit::Run => vec![r.run],
            PredictionUnit::Sample => r.indices.iter().flatten().copied().collect(),
        };
        for id in ids {
            let line = &p.by_id[&id];
            scored.push(ScoredFillPrediction {
                id,
                run: r.run,
                liquid: r.liquid.clone(),
                fill_fraction: r.fill_fraction,
                fill_height_m: r.fill_height_m,
                predicted_m: line.fill_height_m,
                error_mm: line.fill_height_m.map(|h| (h - r.fill_height_m) * 1e3),
                opaque: r.n_ir.is_none(),
                predicted_opaque: line.opaque,
            });
        }
    }
    let full: BTreeMap<u64, f64> = runs.iter().map(|r| (r.run, r.full_height_m)).collect();
    let items: Vec<Scored> = scored
        .iter()
        .map(|s| Scored {
            liquid: &s.liquid,
            fill_fraction: s.fill_fraction,
            truth_m: s.fill_height_m,
            full_m: full[&s.run],
            height_m: s.predicted_m,
        })
        .collect();
    let (table_i, table_ii) = error_tables(&items);
    let table_iv = clear_opaque_rates(
        scored
            .iter()
            .filter_map(|s| s.predicted_opaque.map(|o| (s.fill_fraction, o == s.opaque))),
    );
    FillPredictions {
        file: file.to_path_buf(),
        unit: p.unit,
        failed: scored.iter().filter(|s| s.predicted_m.is_none()).count(),
        scored,
        table_i,
        table_ii,
        table_iv,
    }
}

/// A JSON file of the dataset as the record `T`, bounded ([`sensor_files::MAX_TABLE_BYTES`]).
fn read_json<T: serde::de::DeserializeOwned>(path: &Path) -> Result<T> {
    sensor_files::read_json(path, sensor_files::MAX_TABLE_BYTES)
}

/// Reads the runs of a dataset folder and their truth.
pub fn read_runs(dataset: &Path) -> Result<(String, Vec<RunTruth>)> {
    let manifest = dataset.join("manifest.jsonl");
    if !manifest.is_file() {
        bail!(
            "{}: not a dataset folder (no manifest.jsonl; merge shards first)",
            dataset.display()
        );
    }
    let text = sensor_files::read_text(&manifest, sensor_files::MAX_TABLE_BYTES)?;
    let sweep = read_json::<DatasetEntry>(&dataset.join("dataset.json"))
        .ok()
        .and_then(|v| v.sweep)
        .unwrap_or_default();
    let mut runs: BTreeMap<u64, RunTruth> = BTreeMap::new();
    for (k, line) in text
        .lines()
        .enumerate()
        .filter(|(_, l)| !l.trim().is_empty())
    {
        let at = || format!("{}:{}", manifest.display(), k + 1);
        let v: ManifestEntry =
            serde_json::from_str(line).with_context(|| format!("{}: not valid JSON", at()))?;
        let field = |name: &str, f: Option<f64>| -> Result<f64> {
            f.with_context(|| format!("{}: no \"{name}\"", at()))
        };
        let run = v.run.with_context(|| format!("{}: no \"run\"", at()))?;
        let dir = dataset.join(
            v.path
                .as_deref()
                .with_context(|| format!("{}: no \"path\"", at()))?,
        );
        let meta_path = dir.join("meta.json");
        let meta: MetaSummary = read_json(&meta_path)?;
        let inner_bottom = meta
            .container
            .as_ref()
            .and_then(|c| c.inner_bottom_z_m)
            .with_context(|| format!("{}: no container.inner_bottom_z_m", meta_path.display()))?;
        let full = meta
            .liquid
            .as_ref()
            .and_then(|l| l.full_height_m)
            .with_context(|| format!("{}: no liquid.full_height_m", meta_path.display()))?;
        let opaque = v
            .opaque_ir
            .with_context(|| format!("{}: no \"opaque_ir\"", at()))?;
        let liquid = v
            .liquid
            .as_deref()
            .with_context(|| format!("{}: no \"liquid\"", at()))?;
        let entry = runs.entry(run).or_insert(RunTruth {
            run,
            run_in_combination: v.run_in_combination.unwrap_or(0),
            liquid: liquid.to_string(),
            container: v.container.as_deref().unwrap_or("?").to_string(),
            fill_fraction: field("fill_fraction", v.fill_fraction)?,
            fill_height_m: field("fill_height_m", v.fill_height_m)?,
            full_height_m: full,
            n_ir: if opaque {
                None
            } else {
                Some(field("n_830nm", v.n_830nm)?)
            },
            samples: Vec::new(),
            indices: Vec::new(),
        });
        entry.samples.push((dir, inner_bottom));
        entry.indices.push(v.index);
    }
    if runs.is_empty() {
        bail!("{}: the manifest lists no samples", manifest.display());
    }
    Ok((sweep, runs.into_values().collect()))
}

fn features_of(
    runs: &[RunTruth],
    quiet: bool,
    what: &str,
) -> Vec<Vec<(PathBuf, Result<ViewFeatures, String>)>> {
    let total: usize = runs.iter().map(|r| r.samples.len()).sum();
    let bar = if quiet {
        ProgressBar::hidden()
    } else {
        ProgressBar::new(total as u64).with_style(
            ProgressStyle::with_template(&format!(
                "{{spinner}} {what} views {{bar:40}} {{pos}}/{{len}} [{{elapsed}} < {{eta}}]"
            ))
            .expect("static template"),
        )
    };
    let out = runs
        .par_iter()
        .map(|r| {
            let dirs: Vec<PathBuf> = r.samples.iter().map(|(d, _)| d.clone()).collect();
            features_each(&dirs, &|| bar.inc(1))
        })
        .collect();
    bar.finish_and_clear();
    out
}

fn training_views(
    runs: &[&RunTruth],
    feats: &[&Vec<(PathBuf, Result<ViewFeatures, String>)>],
) -> Vec<TrainingView> {
    let mut out = Vec::new();
    for (r, fs) in runs.iter().zip(feats) {
        for ((_, f), (_, bottom)) in fs.iter().zip(&r.samples) {
            if let Ok(f) = f {
                out.push(TrainingView {
                    features: f.clone(),
                    fill_height_m: r.fill_height_m,
                    inner_bottom_z_m: *bottom,
                    n_ir: r.n_ir,
                });
            }
        }
    }
    out
}

/// Evaluates `dataset` (trained on `train`, or by two-fold cross-validation; with
/// `cup_bottom_m`, the models estimate `dataset`'s cup with that inner-bottom height instead of
/// the trained one, [`FillModel::with_cup_bottom`]), scores the `predictions` file of a user's
/// estimator beside the built-in methods, and writes report.md, report.json, model.json and
/// plots into `out`. A `fail_above` metric that the report will not have is refused before the
/// evaluation; whether the thresholds pass is the caller's to check ([`predictions::crossed`] on
/// [`FillReport::metrics`]).
#[allow(clippy::too_many_arguments)] // the CLI's options, each a plain value
pub fn evaluate(
    dataset: &Path,
    train: Option<&Path>,
    cup_bottom_m: Option<f64>,
    predictions: Option<&Path>,
    fail_above: &[Threshold],
    out: &Path,
    quiet: bool,
) -> Result<FillReport> {
    predictions::check_names(fail_above, &FillReport::metric_names(predictions.is_some()))?;
    // Checked before anything is read or written: a bad value fails at once.
    if let Some(b) = cup_bottom_m {
        check_cup_bottom(b).context("--cup-bottom-m")?;
    }
    // The trained models, set to the evaluated cup's inner bottom when it is given.
    let for_cup = |m: FillModel| match cup_bottom_m {
        Some(b) => m.with_cup_bottom(b),
        None => Ok(m),
    };
    // Claimed first: an unusable folder fails before the long evaluation.
    let dir = OutputDir::create(out, OutputKind::EvalFill)?;
    let (sweep, runs) = read_runs(dataset)?;
    let predicted = predictions
        .map(|file| read_predictions(file, &runs).map(|p| score_predictions(file, &p, &runs)))
        .transpose()?;
    let feats = features_of(&runs, quiet, "test");
    // Folds: (model, indices of the runs it estimates).
    let mut folds: Vec<(FillModel, Vec<usize>, BTreeMap<String, f64>)> = Vec::new();
    let training;
    if let Some(train_dir) = train {
        training = train_dir.display().to_string();
        let (_, truns) = read_runs(train_dir)?;
        let tfeats = features_of(&truns, quiet, "training");
        let tr: Vec<&RunTruth> = truns.iter().collect();
        let tf: Vec<_> = tfeats.iter().collect();
        let model = FillModel::train(&training_views(&tr, &tf))
            .with_context(|| format!("training on {}", train_dir.display()))?;
        let tn = trained_indices(&model, &tr, &tf);
        folds.push((model, (0..runs.len()).collect(), tn));
    } else {
        training = "two-fold cross-validation over the runs".into();
        let by_comb = runs.iter().any(|r| r.run_in_combination > 0);
        let fold_of =
            |r: &RunTruth| (if by_comb { r.run_in_combination } else { r.run } % 2) as usize;
        for k in 0..2 {
            let test: Vec<usize> = (0..runs.len())
                .filter(|&i| fold_of(&runs[i]) == k)
                .collect();
            let tr: Vec<&RunTruth> = runs.iter().filter(|r| fold_of(r) != k).collect();
            let tf: Vec<_> = (0..runs.len())
                .filter(|&i| fold_of(&runs[i]) != k)
                .map(|i| &feats[i])
                .collect();
            if test.is_empty() {
                continue;
            }
            if tr.is_empty() {
                bail!(
                    "{}: cross-validation needs at least two runs; pass --train DATASET",
                    dataset.display()
                );
            }
            let model = FillModel::train(&training_views(&tr, &tf))
                .with_context(|| format!("training fold {k} of {}", dataset.display()))?;
            let tn = trained_indices(&model, &tr, &tf);
            folds.push((model, test, tn));
        }
    }
    // After the trained indices, which are the training cups' own.
    for fold in &mut folds {
        fold.0 = for_cup(std::mem::take(&mut fold.0))?;
    }
    let training = match cup_bottom_m {
        Some(b) => format!("{training}; the cup's inner bottom set to {b} m (--cup-bottom-m)"),
        None => training,
    };
    let mut results: Vec<Option<RunResult>> = vec![None; runs.len()];
    for (fold, (model, idx, _)) in folds.iter().enumerate() {
        for &i in idx {
            let (ok, failed): (Vec<_>, Vec<_>) = feats[i].iter().partition(|(_, f)| f.is_ok());
            let views: Vec<ViewFeatures> =
                ok.into_iter().map(|(_, f)| f.clone().unwrap()).collect();
            let failed_views: Vec<(PathBuf, String)> = failed
                .into_iter()
                .map(|(d, f)| (d.clone(), f.clone().unwrap_err()))
                .collect();
            let estimate = model
                .estimate_run(&views, &failed_views)
                .map_err(|e| format!("{e:#}"));
            let (obs, _, h_c) = model.observations(&views);
            let steps = (h_c.max(0.0) / model.height_step_m).floor() as usize;
            results[i] = Some(RunResult {
                truth: runs[i].clone(),
                estimate,
                failed_views,
                fold,
                observations: obs,
                heights: (0..=steps)
                    .map(|k| k as f64 * model.height_step_m)
                    .collect(),
            });
        }
    }
    let model = if train.is_some() {
        folds[0].0.clone()
    } else {
        let all: Vec<&RunTruth> = runs.iter().collect();
        let af: Vec<_> = feats.iter().collect();
        for_cup(
            FillModel::train(&training_views(&all, &af))
                .with_context(|| format!("training on all of {}", dataset.display()))?,
        )?
    };
    let runs: Vec<RunResult> = results.into_iter().flatten().collect();
    let mut report = FillReport {
        format_version: crate::records::FormatVersion,
        model,
        dataset: dataset.to_path_buf(),
        training,
        sweep,
        table_i: BTreeMap::new(),
        table_ii: BTreeMap::new(),
        table_iii: BTreeMap::new(),
        trained_n: BTreeMap::new(),
        table_iv: BTreeMap::new(),
        models: folds.iter().map(|f| f.0.clone()).collect(),
        runs,
        predictions: predicted,
        metrics: BTreeMap::new(),
    };
    tables(&mut report, &folds);
    report.metrics = report.compute_metrics();
    write(&report, &dir.file(""))?;
    dir.commit()?;
    Ok(report)
}

/// Trained refractive index per clear liquid: the mean Eq. 22 index over its training runs
/// (runs called opaque count at n_H).
fn trained_indices(
    model: &FillModel,
    runs: &[&RunTruth],
    feats: &[&Vec<(PathBuf, Result<ViewFeatures, String>)>],
) -> BTreeMap<String, f64> {
    let mut per: BTreeMap<String, Vec<f64>> = BTreeMap::new();
    for (r, fs) in runs.iter().zip(feats) {
        if r.n_ir.is_none() {
            continue;
        }
        let views: Vec<ViewFeatures> = fs
            .iter()
            .filter_map(|(_, f)| f.as_ref().ok().cloned())
            .collect();
        if let Ok(e) = model.estimate(&views) {
            per.entry(r.liquid.clone())
                .or_default()
                .push(e.refractiveness.unwrap_or(model.depth.n_range[1]));
        }
    }
    per.into_iter()
        .map(|(k, v)| (k, v.iter().sum::<f64>() / v.len() as f64))
        .collect()
}

fn level_key(f: f64) -> String {
    format!("{:.0} %", f * 100.0)
}

fn tables(rep: &mut FillReport, folds: &[(FillModel, Vec<usize>, BTreeMap<String, f64>)]) {
    // Table I (all runs) and Table II (per liquid and level): |error| in mm and in % of full.
    for m in METHODS {
        let items: Vec<Scored> = rep
            .runs
            .iter()
            .map(|r| Scored {
                liquid: &r.truth.liquid,
                fill_fraction: r.truth.fill_fraction,
                truth_m: r.truth.fill_height_m,
                full_m: r.truth.full_height_m,
                height_m: r.height(m),
            })
            .collect();
        let (row, cells) = error_tables(&items);
        rep.table_i.insert(m.to_string(), row);
        for (liquid, levels) in cells {
            for (level, cell) in levels {
                rep.table_ii
                    .entry(liquid.clone())
                    .or_default()
                    .entry(level)
                    .or_default()
                    .insert(m.to_string(), cell);
            }
        }
    }
    // Table IV.
    rep.table_iv = clear_opaque_rates(rep.runs.iter().filter_map(|r| {
        let e = r.estimate.as_ref().ok()?;
        Some((r.truth.fill_fraction, e.opaque == r.truth.n_ir.is_none()))
    }));
    // Table III: pairwise classification of clear liquids by Eq. 22 at r ∈ {r_A, r_B}.
    let mut real_n: BTreeMap<String, f64> = BTreeMap::new();
    for r in &rep.runs {
        if let Some(n) = r.truth.n_ir {
            real_n.insert(r.truth.liquid.clone(), n);
        }
    }
    let mut trained: BTreeMap<String, Vec<f64>> = BTreeMap::new();
    for (_, _, tn) in folds {
        for (k, v) in tn {
            trained.entry(k.clone()).or_default().push(*v);
        }
    }
    rep.trained_n = trained
        .iter()
        .map(|(k, v)| (k.clone(), v.iter().sum::<f64>() / v.len() as f64))
        .collect();
    let liquids: Vec<String> = real_n.keys().cloned().collect();
    for (kind, fold_ns) in [("real", None), ("trained", Some(folds))] {
        let mut table = BTreeMap::new();
        for a in &liquids {
            for b in &liquids {
                if a >= b {
                    continue;
                }
                let (mut ok, mut n) = (0usize, 0usize);
                for r in rep
                    .runs
                    .iter()
                    .filter(|r| &r.truth.liquid == a || &r.truth.liquid == b)
                {
                    if r.observations.is_empty() || r.estimate.is_err() {
                        continue;
                    }
                    let model = &folds[r.fold].0;
                    let index = |l: &str| match fold_ns {
                        None => real_n.get(l).copied(),
                        Some(f) => f[r.fold].2.get(l).copied(),
                    };
                    let (Some(na), Some(nb)) = (index(a), index(b)) else {
                        continue;
                    };
                    let best = |nn: f64| {
                        r.heights
                            .iter()
                            .map(|h| model.depth.ln_likelihood_at(&r.observations, *h, nn))
                            .fold(f64::NEG_INFINITY, f64::max)
                    };
                    let says_a = best(na) >= best(nb);
                    ok += (says_a == (&r.truth.liquid == a)) as usize;
                    n += 1;
                }
                if n > 0 {
                    table.insert(format!("{a} vs {b}"), 100.0 * ok as f64 / n as f64);
                }
            }
        }
        rep.table_iii.insert(kind.to_string(), table);
    }
}

/// The metric-name stem of a method: `RGB_DEPTH` → `rgb_depth`.
fn metric_stem(method: &str) -> String {
    method.to_ascii_lowercase()
}

impl FillReport {
    /// The metrics a report has, for `--fail-above`: per method (`rgb_depth`, `rgb`, `depth`,
    /// `hara14`, `raw`, and `predictions` with `--predictions`) `_mean_mm`, `_std_mm`,
    /// `_mean_pct`, `_std_pct` (|error|, % of full) and `_failed` (runs, or predictions, with no
    /// height); `clear_opaque_error_pct` (100 − Table IV's rate) and, when the predictions say
    /// which liquids are opaque, `predictions_clear_opaque_error_pct`.
    pub fn metric_names(with_predictions: bool) -> Vec<String> {
        let mut stems: Vec<String> = METHODS.iter().map(|m| metric_stem(m)).collect();
        if with_predictions {
            stems.push("predictions".into());
        }
        let mut names: Vec<String> = stems
            .iter()
            .flat_map(|s| {
                ["mean_mm", "std_mm", "mean_pct", "std_pct", "failed"].map(|k| format!("{s}_{k}"))
            })
            .collect();
        names.push("clear_opaque_error_pct".into());
        if with_predictions {
            names.push("predictions_clear_opaque_error_pct".into());
        }
        names
    }

    fn compute_metrics(&self) -> BTreeMap<String, f64> {
        let mut m = BTreeMap::new();
        let mut put = |stem: &str, row: (f64, f64, f64, f64, usize), failed: usize| {
            for (k, v) in [
                ("mean_mm", row.0),
                ("std_mm", row.1),
                ("mean_pct", row.2),
                ("std_pct", row.3),
                ("failed", failed as f64),
            ] {
                m.insert(format!("{stem}_{k}"), v);
            }
        };
        for method in METHODS {
            let row = self.table_i[method];
            put(&metric_stem(method), row, self.runs.len() - row.4);
        }
        if let Some(p) = &self.predictions {
            put("predictions", p.table_i, p.failed);
        }
        let error = |t: &BTreeMap<String, (f64, usize)>| {
            t.get("all").map_or(f64::NAN, |(rate, _)| 100.0 - rate)
        };
        m.insert("clear_opaque_error_pct".into(), error(&self.table_iv));
        if let Some(p) = &self.predictions {
            // NaN (null) when the file says nothing of opacity: a threshold on it then fails.
            m.insert(
                "predictions_clear_opaque_error_pct".into(),
                error(&p.table_iv),
            );
        }
        m
    }

    /// Failed runs.
    pub fn failed_runs(&self) -> usize {
        self.runs.iter().filter(|r| r.estimate.is_err()).count()
    }

    /// Failed views over all runs.
    pub fn failed_views(&self) -> usize {
        self.runs.iter().map(|r| r.failed_views.len()).sum()
    }

    /// Which of the paper's datasets this sweep mirrors (0: one, 1: two).
    fn paper_dataset(&self) -> usize {
        usize::from(self.sweep.contains("two"))
    }

    /// A short text summary (Table I and the clear/opaque rate).
    pub fn summary(&self) -> String {
        let mut s = format!(
            "{} runs ({} failed, {} views failed), training: {}\n",
            self.runs.len(),
            self.failed_runs(),
            self.failed_views(),
            self.training
        );
        let p = &PAPER_TABLE_I[self.paper_dataset()];
        for (k, m) in METHODS.iter().enumerate() {
            let (a, b, c, d, n) = self.table_i[*m];
            let _ = writeln!(
                s,
                "  {m:<10} {a:5.1} ± {b:5.1} mm  {c:5.1} ± {d:5.1} %  ({n} runs)   paper: {:.1} ± {:.1} mm",
                p[k].0, p[k].1
            );
        }
        if let Some((rate, n)) = self.table_iv.get("all") {
            let _ = writeln!(s, "  clear/opaque: {rate:.1} % of {n} runs (paper: 86.4 %)");
        }
        if let Some(p) = &self.predictions {
            let (a, b, c, d, n) = p.table_i;
            let _ = writeln!(
                s,
                "  predictions ({}): {a:5.1} ± {b:5.1} mm  {c:5.1} ± {d:5.1} %  ({n} {}s, {} without a height)",
                p.file.display(),
                p.unit,
                p.failed
            );
            if let Some((rate, n)) = p.table_iv.get("all") {
                let _ = writeln!(s, "  predictions clear/opaque: {rate:.1} % of {n}");
            }
        }
        s
    }

    /// The Markdown report.
    pub fn markdown(&self) -> String {
        let pd = self.paper_dataset();
        let mut s = String::new();
        let _ = writeln!(s, "# Fill-level evaluation (paper 1)\n");
        let _ = writeln!(
            s,
            "Dataset `{}` (sweep `{}`), training: {}. {} runs, {} failed; {} views failed.\n",
            self.dataset.display(),
            self.sweep,
            self.training,
            self.runs.len(),
            self.failed_runs(),
            self.failed_views()
        );
        let _ = writeln!(s, "Errors are |estimate − truth| per run; % is of the run's \"full\" height (2 cm below the rim).");
        let _ = writeln!(
            s,
            "Paper numbers are from its dataset {} (real Kinect/Xtion data).\n",
            ["one", "two"][pd]
        );
        let _ = writeln!(s, "## Table I: fill-level error\n\n| Method | μ ± σ [mm] | μ ± σ [%] | runs | paper [mm] | paper [%] |\n|---|---|---|---|---|---|");
        if let Some(p) = &self.predictions {
            let (a, b, c, d, n) = p.table_i;
            let _ = writeln!(
                s,
                "| predictions (`{}`) | {a:.1} ± {b:.1} | {c:.1} ± {d:.1} | {n} {}s, {} null | – | – |",
                p.file.display(),
                p.unit,
                p.failed
            );
        }
        for (k, m) in METHODS.iter().enumerate() {
            let (a, b, c, d, n) = self.table_i[*m];
            let p = PAPER_TABLE_I[pd][k];
            let _ = writeln!(
                s,
                "| {m} | {a:.1} ± {b:.1} | {c:.1} ± {d:.1} | {n} | {:.1} ± {:.1} | {:.1} ± {:.1} |",
                p.0, p.1, p.2, p.3
            );
        }
        let _ = writeln!(s, "\n![errors by method](errors_by_method.png)\n");
        let _ = writeln!(s, "## Table II: error in % of full per liquid and level (HARA14 / RGB_DEPTH; paper in brackets)\n");
        let levels: Vec<String> = [0.25, 0.5, 0.75, 1.0]
            .iter()
            .map(|f| level_key(*f))
            .collect();
        let _ = writeln!(
            s,
            "| Liquid | {} |\n|---|---|---|---|---|",
            levels.join(" | ")
        );
        for (liq, lv) in &self.table_ii {
            let paper = PAPER_TABLE_II
                .iter()
                .find(|(n, _)| n == liq)
                .map(|(_, v)| v);
            let cells: Vec<String> = levels
                .iter()
                .enumerate()
                .map(|(k, l)| match lv.get(l) {
                    Some(ms) => {
                        let h = ms.get("HARA14").copied().unwrap_or((f64::NAN, f64::NAN));
                        let r = ms.get("RGB_DEPTH").copied().unwrap_or((f64::NAN, f64::NAN));
                        let p = paper
                            .map(|p| format!(" [{:.1} / {:.1}]", p[k].0, p[k].1))
                            .unwrap_or_default();
                        format!("{:.1} ± {:.1} / {:.1} ± {:.1}{p}", h.0, h.1, r.0, r.1)
                    }
                    None => "–".into(),
                })
                .collect();
            let _ = writeln!(s, "| {liq} | {} |", cells.join(" | "));
        }
        let _ = writeln!(s, "\n![error by level](error_by_level.png)\n");
        let _ = writeln!(
            s,
            "## Table III: pairwise classification of clear liquids by Eq. 22 (%)\n"
        );
        let _ = writeln!(s, "Each run of liquid A or B is assigned the index (A's or B's) with the higher max-over-h likelihood. \"real\" uses the liquids' tabulated IR indices, \"trained\" the mean Eq. 22 index of the training runs. Paper: 32–94 %, olive oil best separated (its n = 1.47 stands apart).\n");
        let _ = writeln!(s, "| Pair | real n | trained n |\n|---|---|---|");
        if let Some(real) = self.table_iii.get("real") {
            for (pair, rate) in real {
                let t = self
                    .table_iii
                    .get("trained")
                    .and_then(|t| t.get(pair))
                    .map_or("–".into(), |v| format!("{v:.1}"));
                let _ = writeln!(s, "| {pair} | {rate:.1} | {t} |");
            }
        }
        let _ = writeln!(
            s,
            "\nTrained indices: {}\n",
            self.trained_n
                .iter()
                .map(|(k, v)| format!("{k} {v:.3}"))
                .collect::<Vec<_>>()
                .join(", ")
        );
        let _ = writeln!(s, "![refractiveness](refractiveness.png)\n");
        let _ = writeln!(s, "## Table IV: clear vs opaque (Eq. 22: opaque iff r = ∞)\n\n| Level | rate [%] | runs | paper [%] |\n|---|---|---|---|");
        let mut rows: Vec<_> = self.table_iv.iter().collect();
        // Numeric level order, "all" last.
        rows.sort_by(|a, b| {
            let key = |k: &str| {
                k.trim_end_matches(" %")
                    .parse::<f64>()
                    .unwrap_or(f64::INFINITY)
            };
            key(a.0).total_cmp(&key(b.0))
        });
        for (k, (rate, n)) in rows {
            let paper = PAPER_TABLE_IV
                .iter()
                .find(|(f, _)| (k == "all" && f.is_nan()) || level_key(*f) == *k)
                .map_or("–".into(), |p| format!("{:.2}", p.1));
            let _ = writeln!(s, "| {k} | {rate:.1} | {n} | {paper} |");
        }
        if let Some(p) = &self.predictions {
            p.markdown(&mut s, &levels);
        }
        let failed: Vec<&RunResult> = self.runs.iter().filter(|r| r.estimate.is_err()).collect();
        if !failed.is_empty() || self.failed_views() > 0 {
            let _ = writeln!(s, "\n## Failures\n");
            for r in failed {
                let _ = writeln!(
                    s,
                    "- run {} ({} {}): {}",
                    r.truth.run,
                    r.truth.liquid,
                    level_key(r.truth.fill_fraction),
                    r.estimate.as_ref().unwrap_err()
                );
            }
            for r in &self.runs {
                for (d, e) in &r.failed_views {
                    let _ = writeln!(s, "- view {}: {e}", d.display());
                }
            }
        }
        s
    }
}

impl FillPredictions {
    /// The predictions' own section of report.md: Table II and Table IV for them.
    fn markdown(&self, s: &mut String, levels: &[String]) {
        let _ = writeln!(
            s,
            "\n## Predictions of `{}`, per liquid and level\n\nOne prediction per {}; |error| in % of full (μ ± σ, count). {} predictions were null (no height) and are counted as failures, not errors.\n",
            self.file.display(),
            self.unit,
            self.failed
        );
        let _ = writeln!(
            s,
            "| Liquid | {} |\n|---|---|---|---|---|",
            levels.join(" | ")
        );
        for (liq, lv) in &self.table_ii {
            let cells: Vec<String> = levels
                .iter()
                .map(|l| {
                    lv.get(l)
                        .map_or("–".into(), |(m, sd)| format!("{m:.1} ± {sd:.1}"))
                })
                .collect();
            let _ = writeln!(s, "| {liq} | {} |", cells.join(" | "));
        }
        if !self.table_iv.is_empty() {
            let _ = writeln!(s, "\nClear vs opaque: {}", {
                let mut rows: Vec<String> = self
                    .table_iv
                    .iter()
                    .map(|(k, (rate, n))| format!("{k}: {rate:.1} % of {n}"))
                    .collect();
                rows.sort();
                rows.join(", ")
            });
        }
    }
}

fn write(rep: &FillReport, out: &Path) -> Result<()> {
    std::fs::create_dir_all(out).with_context(|| format!("{}: cannot create", out.display()))?;
    let put = |name: &str, bytes: &[u8]| super::write_atomically(out, name, bytes);
    put("report.json", serde_json::to_string_pretty(rep)?.as_bytes())?;
    put(
        "model.json",
        serde_json::to_string_pretty(&rep.model)?.as_bytes(),
    )?;
    figures::write_all(rep, out)?;
    put("report.md", rep.markdown().as_bytes())?;
    Ok(())
}
