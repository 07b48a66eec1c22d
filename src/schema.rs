//! The published JSON Schemas (`docs/schema/`), generated from the record types ([`crate::records`]
//! and the estimators' models, estimates and reports, hence a module above all of them): one per
//! kind of file (and per `--json` output of `estimate`), JSON Schema draft 2020-12, describing
//! what liquidsim writes. Objects allow further
//! properties: later versions may add fields without changing `format_version`.

use schemars::generate::SchemaSettings;
use schemars::JsonSchema;
use serde_json::Value;

/// Every published schema: (file name under `docs/schema/`, the schema).
pub fn schemas() -> Vec<(&'static str, Value)> {
    use crate::estimate::fill::{FillEstimate, FillModel};
    use crate::estimate::viscosity::{ViscosityEstimate, ViscosityModel};
    use crate::eval::{fill::FillReport, viscosity::ViscosityReport};
    use crate::records::estimate::{FillEstimateOutput, ViscosityEstimateOutput};
    vec![
        (
            "meta.schema.json",
            schema_of::<crate::records::meta::SampleMeta>(false),
        ),
        (
            "manifest-line.schema.json",
            schema_of::<crate::records::dataset::ManifestLine>(false),
        ),
        (
            "dataset.schema.json",
            schema_of::<crate::records::dataset::DatasetRecord>(false),
        ),
        (
            "sequence.schema.json",
            schema_of::<crate::records::sequence::SequenceRecord>(false),
        ),
        ("report-fill.schema.json", schema_of::<FillReport>(true)),
        (
            "report-viscosity.schema.json",
            schema_of::<ViscosityReport>(true),
        ),
        ("model-fill.schema.json", schema_of::<FillModel>(false)),
        (
            "model-viscosity.schema.json",
            schema_of::<ViscosityModel>(false),
        ),
        (
            "output-marker.schema.json",
            schema_of::<crate::io::output_dir::Marker>(false),
        ),
        (
            "estimate-fill.schema.json",
            schema_of::<FillEstimateOutput<FillEstimate>>(false),
        ),
        (
            "estimate-viscosity.schema.json",
            schema_of::<ViscosityEstimateOutput<ViscosityEstimate>>(false),
        ),
        (
            "export-truth.schema.json",
            schema_of::<crate::records::export::FrameTruthMessage>(false),
        ),
        (
            "export-cameras.schema.json",
            schema_of::<crate::records::export::TumCameras>(false),
        ),
        (
            "predictions-fill.schema.json",
            schema_of::<crate::records::predictions::FillPrediction>(false),
        ),
        (
            "predictions-viscosity.schema.json",
            schema_of::<crate::records::predictions::ViscosityPrediction>(false),
        ),
    ]
}

/// The schema of what serialising a `T` writes. `statistics`: every number may also be null,
/// as serde_json writes a NaN or an infinity (a report's mean over no runs, a failed fit).
fn schema_of<T: JsonSchema>(statistics: bool) -> Value {
    let schema = SchemaSettings::draft2020_12()
        .for_serialize()
        .into_generator()
        .into_root_schema_for::<T>();
    let mut v = schema.to_value();
    drop_rust_formats(&mut v);
    if statistics {
        nullable_numbers(&mut v);
    }
    v
}

// The schemas are JSON Schema documents, not records: they are edited as `Value`s.

/// Removes schemars' Rust-type `format`s (`uint32`, `float`, `double`, ...): they are no JSON
/// Schema formats, and strict validators (ajv) refuse a schema with unknown ones. An unsigned
/// integer keeps its `"minimum": 0`.
fn drop_rust_formats(v: &mut Value) {
    match v {
        Value::Object(o) => {
            // A property *named* `format` holds a schema (an object), never a string.
            if o.get("format").is_some_and(Value::is_string) {
                o.remove("format");
            }
            o.values_mut().for_each(drop_rust_formats);
        }
        Value::Array(a) => a.iter_mut().for_each(drop_rust_formats),
        _ => {}
    }
}

/// Lets every `"type": "number"` of `v` be null too.
fn nullable_numbers(v: &mut Value) {
    match v {
        Value::Object(o) => {
            match o.get_mut("type") {
                Some(t @ Value::String(_)) if t == "number" => {
                    *t = serde_json::json!(["number", "null"]);
                }
                Some(Value::Array(types))
                    if types.iter().any(|t| t == "number")
                        && !types.iter().any(|t| t == "null") =>
                {
                    types.push(Value::from("null"));
                }
                _ => {}
            }
            o.values_mut().for_each(nullable_numbers);
        }
        Value::Array(a) => a.iter_mut().for_each(nullable_numbers),
        _ => {}
    }
}
