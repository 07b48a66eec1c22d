//! The predictions of a user's own estimator, one JSON object per line, that `eval fill
//! --predictions FILE` and `eval viscosity --predictions FILE` score against the truth
//! (`docs/schema/predictions-fill.schema.json`, `predictions-viscosity.schema.json`).
//!
//! Each line names what it predicts by `sample` (the manifest's `index`) or by `run` (the
//! manifest's `run`: a fill-level run of several views, or a sequence), never both; one file
//! uses one of the two. A prediction the estimator could not make is `null`: it is counted as a
//! failure, never dropped. Unknown keys are refused, so a misspelt field is an error rather than
//! a silently missing prediction.

use schemars::JsonSchema;
use serde::{Deserialize, Serialize};

/// One line of a fill-level predictions file.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct FillPrediction {
    /// [`crate::records::PREDICTIONS_VERSION`]; may be left out.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub format_version: Option<u32>,
    /// The sample (manifest `index`) this line predicts; or give `run`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub sample: Option<u64>,
    /// The run (manifest `run`, all its views) this line predicts; or give `sample`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub run: Option<u64>,
    /// Predicted fill height above the inner bottom, m; null: the estimator gave none.
    pub fill_height_m: Option<f64>,
    /// Whether the estimator calls the liquid IR-opaque (scored as paper 1's Table IV); may be
    /// left out.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub opaque: Option<bool>,
}

/// One line of a viscosity predictions file: a viscosity, a liquid class, or both.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct ViscosityPrediction {
    /// [`crate::records::PREDICTIONS_VERSION`]; may be left out.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub format_version: Option<u32>,
    /// The sequence (manifest `index`) this line predicts; or give `run`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub sample: Option<u64>,
    /// The sequence by its manifest `run`; or give `sample`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub run: Option<u64>,
    /// Predicted kinematic viscosity, cSt; null (or left out when the file predicts classes
    /// only): none.
    #[serde(default)]
    pub viscosity_cst: Option<f64>,
    /// Predicted liquid (a name of the liquids library); null (or left out when the file
    /// predicts viscosities only): none.
    #[serde(default)]
    pub liquid: Option<String>,
}
