//! A user's own estimator's predictions (`eval … --predictions FILE`), read and matched to the
//! dataset's samples or runs, and the `--fail-above METRIC=VALUE` thresholds a report's metrics
//! are checked against.
//!
//! The file is JSON lines of [`crate::records::predictions`] records. Every problem is an error
//! that names the file and line: a line that is not such a record, a line naming both or
//! neither of `sample` and `run`, a file mixing the two, an id the dataset does not hold, an id
//! given twice, and ids of the dataset the file leaves out.

use crate::estimate::sensor_files::{read_text, MAX_TABLE_BYTES};
use crate::records::predictions::{FillPrediction, ViscosityPrediction};
use crate::records::PREDICTIONS_VERSION;
use anyhow::{bail, Context, Result};
use serde::de::DeserializeOwned;
use serde::Serialize;
use std::collections::{BTreeMap, BTreeSet};
use std::fmt;
use std::path::Path;
use std::str::FromStr;

/// What the lines of a predictions file name.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, schemars::JsonSchema)]
#[serde(rename_all = "lowercase")]
pub enum PredictionUnit {
    /// A sample (the manifest's `index`): one view, or one sequence.
    Sample,
    /// A run (the manifest's `run`): all views of one fill, or one sequence.
    Run,
}

impl fmt::Display for PredictionUnit {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            PredictionUnit::Sample => "sample",
            PredictionUnit::Run => "run",
        })
    }
}

/// A record that names its sample or run.
pub trait Prediction: DeserializeOwned {
    /// (`sample`, `run`, `format_version`) as given.
    fn key(&self) -> (Option<u64>, Option<u64>, Option<u32>);

    /// Why the predicted values cannot be scored, if they cannot.
    fn problem(&self) -> Option<String> {
        None
    }
}

impl Prediction for FillPrediction {
    fn key(&self) -> (Option<u64>, Option<u64>, Option<u32>) {
        (self.sample, self.run, self.format_version)
    }
}

impl Prediction for ViscosityPrediction {
    fn key(&self) -> (Option<u64>, Option<u64>, Option<u32>) {
        (self.sample, self.run, self.format_version)
    }

    fn problem(&self) -> Option<String> {
        if let Some(v) = self.viscosity_cst.filter(|v| *v <= 0.0) {
            return Some(format!(
                "viscosity_cst: {v} is not a positive viscosity (cSt)"
            ));
        }
        let name = self.liquid.as_deref()?;
        crate::scene::liquids::by_name(name).is_none().then(|| {
            format!(
                "liquid: {} is not a liquid of the library ({})",
                crate::input::user_text(name),
                crate::scene::liquids::names().join(", ")
            )
        })
    }
}

/// A predictions file, matched to the dataset: each id's record (every id of the unit the
/// file uses is present exactly once).
#[derive(Clone, Debug)]
pub struct Predictions<T> {
    /// Sample or run.
    pub unit: PredictionUnit,
    /// id → record.
    pub by_id: BTreeMap<u64, T>,
}

/// Reads `path` and matches it to the dataset's `samples` and `runs` ids (the unit the file
/// uses must cover its ids exactly).
pub fn read<T: Prediction>(
    path: &Path,
    samples: &BTreeSet<u64>,
    runs: &BTreeSet<u64>,
) -> Result<Predictions<T>> {
    let text = read_text(path, MAX_TABLE_BYTES)?;
    let mut unit: Option<(PredictionUnit, usize)> = None;
    let mut by_id: BTreeMap<u64, (usize, T)> = BTreeMap::new();
    for (k, line) in text.lines().enumerate() {
        if line.trim().is_empty() {
            continue;
        }
        let at = format!("{}:{}", path.display(), k + 1);
        let record: T = serde_json::from_str(line).with_context(|| {
            format!("{at}: not a prediction record (docs/schema/predictions-*.schema.json)")
        })?;
        if let Some(problem) = record.problem() {
            bail!("{at}: {problem}");
        }
        let (sample, run, version) = record.key();
        if let Some(v) = version.filter(|v| *v != PREDICTIONS_VERSION) {
            bail!(
                "{at}: format_version {v} is not one this liquidsim reads ({PREDICTIONS_VERSION})"
            );
        }
        let (this, id) = match (sample, run) {
            (Some(s), None) => (PredictionUnit::Sample, s),
            (None, Some(r)) => (PredictionUnit::Run, r),
            (Some(_), Some(_)) => bail!("{at}: gives both \"sample\" and \"run\"; give one"),
            (None, None) => bail!("{at}: gives neither \"sample\" nor \"run\""),
        };
        match unit {
            None => unit = Some((this, k + 1)),
            Some((u, first)) if u != this => bail!(
                "{at}: names a {this}, but line {first} named a {u}: one file predicts samples or runs, not both"
            ),
            _ => {}
        }
        let known = match this {
            PredictionUnit::Sample => samples,
            PredictionUnit::Run => runs,
        };
        if !known.contains(&id) {
            bail!(
                "{at}: {this} {id} is not in the dataset (its {this}s are {})",
                id_ranges(known)
            );
        }
        if let Some((first, _)) = by_id.get(&id) {
            bail!("{at}: {this} {id} is predicted twice (first on line {first})");
        }
        by_id.insert(id, (k + 1, record));
    }
    let Some((unit, _)) = unit else {
        bail!("{}: holds no predictions", path.display());
    };
    let known = match unit {
        PredictionUnit::Sample => samples,
        PredictionUnit::Run => runs,
    };
    let missing: BTreeSet<u64> = known
        .iter()
        .filter(|id| !by_id.contains_key(id))
        .copied()
        .collect();
    if !missing.is_empty() {
        bail!(
            "{}: no prediction for {} of the dataset's {} {unit}s: {unit}s {} (an estimator that gave none writes null)",
            path.display(),
            missing.len(),
            known.len(),
            id_ranges(&missing)
        );
    }
    Ok(Predictions {
        unit,
        by_id: by_id.into_iter().map(|(id, (_, r))| (id, r)).collect(),
    })
}

/// `0-3, 7, 9-12` (at most eight ranges, then `…`).
fn id_ranges(ids: &BTreeSet<u64>) -> String {
    let mut ranges: Vec<(u64, u64)> = Vec::new();
    for &id in ids {
        match ranges.last_mut() {
            Some((_, hi)) if *hi + 1 == id => *hi = id,
            _ => ranges.push((id, id)),
        }
    }
    let mut parts: Vec<String> = ranges
        .iter()
        .take(8)
        .map(|(a, b)| {
            if a == b {
                a.to_string()
            } else {
                format!("{a}-{b}")
            }
        })
        .collect();
    if ranges.len() > 8 {
        parts.push("…".into());
    }
    if parts.is_empty() {
        "none".into()
    } else {
        parts.join(", ")
    }
}

/// `--fail-above METRIC=VALUE`: the run fails when the report's `METRIC` is above `VALUE`
/// (or is not a number: a metric over no runs proves nothing).
#[derive(Clone, Debug, PartialEq)]
pub struct Threshold {
    /// A key of the report's `metrics`.
    pub metric: String,
    /// The largest value that passes.
    pub limit: f64,
}

impl FromStr for Threshold {
    type Err = String;

    fn from_str(s: &str) -> Result<Self, String> {
        let (metric, value) = s
            .split_once('=')
            .ok_or_else(|| format!("`{s}`: expected METRIC=VALUE, e.g. rgb_depth_mean_mm=3"))?;
        let limit: f64 = value
            .trim()
            .parse()
            .map_err(|_| format!("`{s}`: `{value}` is not a number"))?;
        if !limit.is_finite() {
            return Err(format!("`{s}`: the limit must be a finite number"));
        }
        let metric = metric.trim();
        if metric.is_empty()
            || !metric
                .chars()
                .all(|c| c.is_ascii_alphanumeric() || c == '_')
        {
            return Err(format!("`{s}`: `{metric}` is not a metric name"));
        }
        Ok(Threshold {
            metric: metric.to_string(),
            limit,
        })
    }
}

/// Refuses a threshold whose metric the report will not have (before the evaluation runs).
pub fn check_names(thresholds: &[Threshold], names: &[String]) -> Result<()> {
    for t in thresholds {
        if !names.contains(&t.metric) {
            bail!(
                "--fail-above {}: no such metric; this evaluation reports {}",
                t.metric,
                names.join(", ")
            );
        }
    }
    Ok(())
}

/// The thresholds `metrics` crosses, as sentences (empty: all pass).
pub fn crossed(thresholds: &[Threshold], metrics: &BTreeMap<String, f64>) -> Vec<String> {
    thresholds
        .iter()
        .filter_map(|t| match metrics.get(&t.metric) {
            Some(v) if *v <= t.limit => None,
            Some(v) if v.is_nan() => Some(format!(
                "{} is not a number (no runs to measure it on), limit {}",
                t.metric, t.limit
            )),
            Some(v) => Some(format!("{} = {v:.4} is above {}", t.metric, t.limit)),
            None => Some(format!("{} is not in the report", t.metric)),
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn file(text: &str) -> (tempfile::TempDir, std::path::PathBuf) {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("pred.jsonl");
        std::fs::write(&p, text).unwrap();
        (dir, p)
    }

    fn ids(v: &[u64]) -> BTreeSet<u64> {
        v.iter().copied().collect()
    }

    fn err(text: &str) -> String {
        let (_d, p) = file(text);
        format!(
            "{:#}",
            read::<FillPrediction>(&p, &ids(&[0, 1, 2, 3]), &ids(&[0, 1])).unwrap_err()
        )
    }

    #[test]
    fn a_file_covering_the_runs_reads_with_nulls_kept() {
        let (_d, p) = file(
            "{\"run\": 1, \"fill_height_m\": 0.05}\n\n{\"run\": 0, \"fill_height_m\": null}\n",
        );
        let r = read::<FillPrediction>(&p, &ids(&[0, 1, 2, 3]), &ids(&[0, 1])).unwrap();
        assert_eq!(r.unit, PredictionUnit::Run);
        assert_eq!(r.by_id[&1].fill_height_m, Some(0.05));
        assert_eq!(r.by_id[&0].fill_height_m, None);
    }

    #[test]
    fn bad_files_are_refused_with_file_and_line() {
        let e =
            err("{\"run\": 0, \"fill_height_m\": 0.05}\n{\"run\": 0, \"fill_height_m\": 0.04}\n");
        assert!(
            e.contains("pred.jsonl:2: run 0 is predicted twice (first on line 1)"),
            "{e}"
        );
        let e = err("{\"run\": 5, \"fill_height_m\": 0.05}\n");
        assert!(
            e.contains("pred.jsonl:1: run 5 is not in the dataset (its runs are 0-1)"),
            "{e}"
        );
        let e = err("{\"run\": 0, \"fill_height_m\": 0.05}\n");
        assert!(
            e.contains("no prediction for 1 of the dataset's 2 runs: runs 1"),
            "{e}"
        );
        let e = err(
            "{\"sample\": 0, \"fill_height_m\": 0.05}\n{\"run\": 1, \"fill_height_m\": 0.05}\n",
        );
        assert!(
            e.contains("pred.jsonl:2: names a run, but line 1 named a sample"),
            "{e}"
        );
        let e = err("{\"run\": 0, \"fill_height\": 0.05}\n");
        assert!(
            e.contains("pred.jsonl:1: not a prediction record") && e.contains("fill_height"),
            "{e}"
        );
        let e = err("{\"sample\": 0, \"run\": 0, \"fill_height_m\": 0.05}\n");
        assert!(e.contains("gives both"), "{e}");
        let e = err("{\"fill_height_m\": 0.05}\n");
        assert!(e.contains("gives neither"), "{e}");
        let e = err("{\"run\": 0, \"fill_height_m\": 0.05, \"format_version\": 2}\n");
        assert!(e.contains("format_version 2"), "{e}");
        assert!(err("\n").contains("holds no predictions"));
    }

    #[test]
    fn a_viscosity_prediction_names_a_known_liquid_and_a_positive_viscosity() {
        let read_one = |text: &str| {
            let (_d, p) = file(text);
            read::<ViscosityPrediction>(&p, &ids(&[0]), &ids(&[0])).map_err(|e| format!("{e:#}"))
        };
        let e = read_one("{\"sample\": 0, \"liquid\": \"crem\"}\n").unwrap_err();
        assert!(
            e.contains("pred.jsonl:1: liquid: ") && e.contains("crem") && e.contains("cream"),
            "{e}"
        );
        let e = read_one("{\"sample\": 0, \"viscosity_cst\": -3}\n").unwrap_err();
        assert!(
            e.contains("pred.jsonl:1: viscosity_cst: -3 is not a positive"),
            "{e}"
        );
        assert!(
            read_one("{\"sample\": 0, \"liquid\": \"cream\", \"viscosity_cst\": null}\n").is_ok()
        );
    }

    #[test]
    fn thresholds_parse_and_compare() {
        let t: Threshold = "rgb_depth_mean_mm=3".parse().unwrap();
        assert_eq!((t.metric.as_str(), t.limit), ("rgb_depth_mean_mm", 3.0));
        assert!("rgb_depth_mean_mm".parse::<Threshold>().is_err());
        assert!("x=abc".parse::<Threshold>().is_err());
        assert!("x=inf".parse::<Threshold>().is_err());
        assert!("a b=1".parse::<Threshold>().is_err());
        let m: BTreeMap<String, f64> = [("a".to_string(), 2.0), ("b".to_string(), f64::NAN)]
            .into_iter()
            .collect();
        let th = |s: &str| vec![s.parse::<Threshold>().unwrap()];
        assert!(crossed(&th("a=2"), &m).is_empty());
        assert_eq!(crossed(&th("a=1.5"), &m), vec!["a = 2.0000 is above 1.5"]);
        assert_eq!(crossed(&th("b=1"), &m).len(), 1);
        let names = vec!["a".to_string(), "b".to_string()];
        assert!(check_names(&th("a=1"), &names).is_ok());
        let e = check_names(&th("c=1"), &names).unwrap_err().to_string();
        assert!(
            e.contains("no such metric; this evaluation reports a, b"),
            "{e}"
        );
    }
}
