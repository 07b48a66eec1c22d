//! The JSON records liquidsim writes, as typed serde structs with their JSON Schemas
//! (`docs/schema/`, one file per record; [`crate::schema::schemas`] generates them).
//!
//! ```text
//! meta.json            meta::SampleMeta        a sample, a sequence frame, a sequence sample
//! manifest.jsonl       dataset::ManifestLine   one line per sample of a dataset
//! dataset.json         dataset::DatasetRecord  which sweep a dataset folder holds
//! sequence.json        sequence::SequenceRecord a sequence's modal truth, frame by frame
//! report.json          eval::fill::FillReport, eval::viscosity::ViscosityReport
//! model.json           estimate::fill::FillModel, estimate::viscosity::ViscosityModel
//! estimate … --json    estimate::FillEstimateOutput, estimate::ViscosityEstimateOutput
//! eval … --predictions predictions::FillPrediction, predictions::ViscosityPrediction (read)
//! ```
//!
//! Each file liquidsim reads back also has a reader's type here, next to its writer's
//! (`meta::SensorMeta`, `dataset::ManifestEntry`, ...): the fields that reader uses, optional,
//! under the writer's names (a test reads each written record back through them).
//!
//! Every record carries a `format_version` ([`FormatVersion`]), an integer per kind of file,
//! from the constants below: it goes up by one when a field is renamed, removed or changes its
//! meaning or unit, never for an added field (readers ignore fields they do not know). Version 1
//! is the shape written before the field existed, so a file without `format_version` is
//! version 1.

pub mod dataset;
pub mod estimate;
pub mod export;
pub mod meta;
pub mod predictions;
pub mod sequence;
mod version;

pub use version::FormatVersion;

/// `meta.json` of a sample, a sequence frame and a sequence sample.
pub const META_VERSION: u32 = 1;
/// A line of `manifest.jsonl` (and of a shard's manifest).
pub const MANIFEST_LINE_VERSION: u32 = 1;
/// `dataset.json`.
pub const DATASET_VERSION: u32 = 1;
/// `sequence.json`.
pub const SEQUENCE_VERSION: u32 = 1;
/// `report.json` of `eval fill`.
pub const FILL_REPORT_VERSION: u32 = 1;
/// `report.json` of `eval viscosity`.
pub const VISCOSITY_REPORT_VERSION: u32 = 1;
/// `model.json` of `eval fill` (`estimate fill --model`).
pub const FILL_MODEL_VERSION: u32 = 1;
/// `model.json` of `eval viscosity` (`estimate viscosity --model`).
pub const VISCOSITY_MODEL_VERSION: u32 = 1;
/// Version of [`export::FrameTruthMessage`] (`export --format mcap`'s truth topic).
pub const EXPORT_TRUTH_VERSION: u32 = 1;
/// Version of [`export::TumCameras`] (`export --format tum`'s `cameras.json`).
pub const EXPORT_CAMERAS_VERSION: u32 = 1;
/// Version of a predictions file's lines ([`predictions::FillPrediction`],
/// [`predictions::ViscosityPrediction`]), which users write for `eval … --predictions`.
pub const PREDICTIONS_VERSION: u32 = 1;

/// Rewrites (formatting only: see [`tidy_json`]) every number of `v` that came from an f32 with the shortest decimal that reads back
/// as the same f32 (`1.3333`, not `1.333299994468689`); f64 numbers are written at f32
/// precision too (7 significant digits, far finer than any quantity a record holds).
pub fn shortest_floats(v: &mut serde_json::Value) {
    use serde_json::Value;
    match v {
        Value::Number(n) if n.is_f64() => {
            if let Some(x) = n.as_f64() {
                let short: f64 = format!("{}", x as f32).parse().unwrap_or(x);
                if let Some(m) = serde_json::Number::from_f64(short) {
                    *n = m;
                }
            }
        }
        Value::Array(a) => a.iter_mut().for_each(shortest_floats),
        Value::Object(o) => o.values_mut().for_each(shortest_floats),
        _ => {}
    }
}

/// `record` as a JSON value with [`shortest_floats`] applied: what `meta.json`, `sequence.json`
/// and the manifest lines hold (keys sorted, so the same record gives the same bytes).
///
/// The value is formatting only, never a record built by hand: serde writes a struct's fields
/// in declaration order and an f32 widened to f64 with all its digits, and the files have
/// always held sorted keys and short numbers.
pub fn tidy_json<T: serde::Serialize>(record: &T) -> serde_json::Result<serde_json::Value> {
    let mut v = serde_json::to_value(record)?;
    shortest_floats(&mut v);
    Ok(v)
}
