//! What `liquidsim estimate fill --json` and `liquidsim estimate viscosity --json` print: one
//! recording's estimate, named by its folder. Generic over the estimate, whose type is the
//! estimator's (`estimate::fill::FillEstimate`, `estimate::viscosity::ViscosityEstimate`, in a
//! module above this one); [`crate::schema`] publishes the records with them.
//!
//! Printed through a JSON value (keys sorted, as they always were), so the order of the fields
//! here does not show in the output.

use schemars::JsonSchema;
use serde::Serialize;
use std::path::PathBuf;

/// `liquidsim estimate fill RUN --json`: the run's fill level and the views left out.
#[derive(Clone, Debug, PartialEq, Serialize, JsonSchema)]
#[schemars(rename = "FillEstimateOutput")]
pub struct FillEstimateOutput<E> {
    /// The run's folder (a sample, a folder of samples or a dataset), as given.
    pub run: PathBuf,
    /// Every method's answer.
    pub estimate: E,
    /// Views that could not be used, with why (the estimate is of the others).
    pub failed_views: Vec<FailedView>,
}

/// A view `estimate fill` left out.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, JsonSchema)]
pub struct FailedView {
    /// Its sample folder.
    pub dir: PathBuf,
    /// Why it failed (the file and the problem).
    pub error: String,
}

/// `liquidsim estimate viscosity SEQUENCE --json`: the sequence's class and viscosity.
#[derive(Clone, Debug, PartialEq, Serialize, JsonSchema)]
#[schemars(rename = "ViscosityEstimateOutput")]
pub struct ViscosityEstimateOutput<E> {
    /// The sequence folder, as given.
    pub sequence: PathBuf,
    /// The estimate.
    pub estimate: E,
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The records print the bytes the hand-built values printed (the CLI's `--json` output is
    /// unchanged).
    #[test]
    fn the_records_print_as_the_former_values() {
        #[derive(Serialize)]
        struct Estimate {
            zeta: f64,
            alpha: Option<f64>,
        }
        let est = || Estimate {
            zeta: 0.5,
            alpha: None,
        };
        let dir = PathBuf::from("runs/a");
        let failed = [(PathBuf::from("runs/a/1"), "bad".to_string())];
        let former = serde_json::json!({
            "run": dir, "estimate": est(),
            "failed_views": failed.iter().map(|(d, e)| serde_json::json!({"dir": d, "error": e})).collect::<Vec<_>>(),
        });
        let record = serde_json::to_value(FillEstimateOutput {
            run: dir.clone(),
            estimate: est(),
            failed_views: failed
                .iter()
                .map(|(dir, error)| FailedView {
                    dir: dir.clone(),
                    error: error.clone(),
                })
                .collect(),
        })
        .unwrap();
        let pretty = |v: &serde_json::Value| serde_json::to_string_pretty(v).unwrap();
        assert_eq!(pretty(&record), pretty(&former));
        let former = serde_json::json!({ "sequence": dir, "estimate": est() });
        let record = serde_json::to_value(ViscosityEstimateOutput {
            sequence: dir.clone(),
            estimate: est(),
        })
        .unwrap();
        assert_eq!(pretty(&record), pretty(&former));
    }
}
