//! The published JSON Schemas (`docs/schema/`): they are the record types' schemas (regenerate
//! with `LIQUIDSIM_BLESS=1 cargo test --test it schema`), and every JSON file that `render`,
//! `sequence`, `dataset` and both evaluations write validates against them, checked by an
//! independent validator (the `jsonschema` crate). Renders are tiny (32x24 to 160x120, one
//! sample per pixel, ideal depth).

use crate::common;

use crate::common::{expect_ok as ok, run_cli as liquidsim};
use serde_json::Value;
use std::path::{Path, PathBuf};

fn schema_dir() -> PathBuf {
    common::root().join("docs/schema")
}

/// The committed schema `name`, as a validator.
pub fn validator(name: &str) -> jsonschema::Validator {
    let path = schema_dir().join(name);
    let text = std::fs::read_to_string(&path).unwrap_or_else(|e| {
        panic!(
            "{}: {e} (run LIQUIDSIM_BLESS=1 cargo test --test it schema)",
            path.display()
        )
    });
    let schema: Value = serde_json::from_str(&text).unwrap();
    jsonschema::draft202012::new(&schema)
        .unwrap_or_else(|e| panic!("{}: not a valid schema: {e}", path.display()))
}

/// Why `value` does not match schema `name` (empty: it does).
fn violations(name: &str, value: &Value) -> Vec<String> {
    validator(name)
        .iter_errors(value)
        .map(|e| format!("{}: {e}", e.instance_path()))
        .collect()
}

fn read_json(path: &Path) -> Value {
    let text = std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    serde_json::from_str(&text).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

/// Asserts that the JSON file at `path` matches schema `name` and carries format version 1.
fn assert_valid(name: &str, path: &Path) -> Value {
    let v = read_json(path);
    assert_valid_value(name, &v, &path.display().to_string());
    v
}

fn assert_valid_value(name: &str, v: &Value, what: &str) {
    let errors = violations(name, v);
    assert!(
        errors.is_empty(),
        "{what} against {name}:\n{}",
        errors.join("\n")
    );
    assert_eq!(v["format_version"], 1, "{what}");
}

/// Every file named `file_name` under `dir`, sub-folders included.
fn find(dir: &Path, file_name: &str) -> Vec<PathBuf> {
    let mut out = Vec::new();
    for e in std::fs::read_dir(dir).unwrap() {
        let p = e.unwrap().path();
        if p.is_dir() {
            out.extend(find(&p, file_name));
        } else if p.file_name().is_some_and(|n| n == file_name) {
            out.push(p);
        }
    }
    out.sort();
    out
}

#[test]
fn the_published_schemas_are_the_record_types_schemas() {
    let dir = schema_dir();
    let bless = std::env::var_os("LIQUIDSIM_BLESS").is_some_and(|v| v == "1");
    let mut stale = Vec::new();
    let schemas = liquidsim::schema::schemas();
    assert_eq!(schemas.len(), 15);
    for (name, schema) in &schemas {
        let text = serde_json::to_string_pretty(schema).unwrap() + "\n";
        let path = dir.join(name);
        if bless {
            std::fs::create_dir_all(&dir).unwrap();
            std::fs::write(&path, &text).unwrap();
        } else if std::fs::read_to_string(&path).ok().as_deref() != Some(text.as_str()) {
            stale.push(name.to_string());
        }
        // Each is a valid draft 2020-12 schema for the independent validator.
        jsonschema::draft202012::new(schema).unwrap_or_else(|e| panic!("{name}: {e}"));
    }
    // No schema of a record that no longer exists stays behind.
    if !bless {
        for e in std::fs::read_dir(&dir).unwrap() {
            let name = e.unwrap().file_name().to_string_lossy().into_owned();
            if name.ends_with(".schema.json") && !schemas.iter().any(|(n, _)| *n == name) {
                stale.push(name);
            }
        }
    }
    assert!(
        stale.is_empty(),
        "docs/schema/{{{}}} differ from the record types: regenerate with LIQUIDSIM_BLESS=1 cargo test --test it schema",
        stale.join(",")
    );
}

#[test]
fn the_schemas_reject_records_that_break_them() {
    // A real meta.json shape, then broken in one place each: the validation is not vacuous.
    let tmp = tempfile::tempdir().unwrap();
    let (_d, scene) = common::scene_file("s.toml", STILL);
    let out = tmp.path().join("plain");
    ok(&render(&scene, &out));
    let meta = assert_valid("meta.schema.json", &out.join("meta.json"));
    let broken = |edit: &dyn Fn(&mut Value)| {
        let mut m = meta.clone();
        edit(&mut m);
        violations("meta.schema.json", &m).join("\n")
    };
    let e = broken(&|m| m["cameras"]["rgb"]["fx"] = "525".into());
    assert!(
        e.contains("/cameras/rgb/fx") && e.contains("is not of type"),
        "{e}"
    );
    let e = broken(&|m| m["format_version"] = 2.into());
    assert!(e.contains("/format_version"), "{e}");
    let e = broken(&|m| {
        m.as_object_mut().unwrap().remove("format_version");
    });
    assert!(
        e.contains("\"format_version\" is a required property"),
        "{e}"
    );
    let e = broken(&|m| m["cameras"]["rgb"]["T_world_camera"] = serde_json::json!([1.0, 2.0]));
    assert!(e.contains("/cameras/rgb/T_world_camera"), "{e}");
    let e = broken(&|m| m["files"]["rgb.png"] = "left".into());
    assert!(e.contains("/files/rgb.png"), "{e}");
    // An added field is allowed: readers ignore what they do not know.
    assert_eq!(broken(&|m| m["note"] = "hello".into()), "");
}

/// A mug of water; with `[sensor]` appended, the Kinect in ideal-depth mode at 32x24.
const STILL: &str = r#"
[container]
kind = "mug"
[liquid]
name = "water"
fill_fraction = 0.6
[camera]
angle_from_vertical_deg = 35
distance_m = 0.6
"#;

const SENSOR: &str = r#"
[sensor]
depth_mode = "ideal"
ir_width_px = 32
ir_height_px = 24
ir_spp = 1
"#;

fn render(scene: &Path, out: &Path) -> std::process::Output {
    liquidsim(&[
        "render",
        scene.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--width",
        "32",
        "--height",
        "24",
        "--spp",
        "1",
        "--backend",
        "cpu",
        "--quiet",
    ])
}

#[test]
fn renders_with_and_without_a_sensor_write_valid_meta() {
    let tmp = tempfile::tempdir().unwrap();
    for (name, text) in [
        ("plain", STILL.to_string()),
        ("kinect", format!("{STILL}{SENSOR}")),
    ] {
        let (_d, scene) = common::scene_file("s.toml", &text);
        let out = tmp.path().join(name);
        ok(&render(&scene, &out));
        let meta = assert_valid("meta.schema.json", &out.join("meta.json"));
        let marker = assert_valid(
            "output-marker.schema.json",
            &out.join(".liquidsim-output.json"),
        );
        assert_eq!(marker["kind"], "sample");
        // The shape docs/architecture.md documents is kept.
        assert_eq!(meta["liquid"]["name"], "water");
        assert_eq!(meta["cameras"]["rgb"]["width"], 32);
        assert_eq!(meta["backend"]["rgb"], "cpu");
        assert!(meta["backend"]["adapter"].is_null());
        if name == "kinect" {
            assert_eq!(meta["files"]["depth.exr"], "ir");
            assert_eq!(meta["depth"]["mode"], "ideal");
            assert_eq!(meta["cameras"]["ir"]["width"], 32);
            assert!(meta["cameras"]["projector"]["T_world_camera"].is_array());
            let valid = meta["depth"]["valid_fraction"].as_f64().unwrap();
            assert!((0.0..=1.0).contains(&valid), "{valid}");
        } else {
            assert!(meta["depth"].is_null());
            assert_eq!(meta["files"]["depth_gt.exr"], "rgb");
            assert!(meta["cameras"].get("ir").is_none());
        }
    }
}

const SLOSH: &str = r#"
[render]
width_px = 32
height_px = 24
spp = 1
[slosh]
push = "robot"
distance_m = 0.004
duration_s = 0.3
"#;

#[test]
fn sequences_write_valid_records_for_every_frame() {
    let tmp = tempfile::tempdir().unwrap();
    let (_d, scene) = common::scene_file("s.toml", &format!("{STILL}{SENSOR}{SLOSH}"));
    for outputs in ["all", "depth"] {
        let out = tmp.path().join(outputs);
        ok(&liquidsim(&[
            "sequence",
            scene.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
            "--frames",
            "2",
            "--outputs",
            outputs,
            "--backend",
            "cpu",
            "--quiet",
        ]));
        let seq = assert_valid("sequence.schema.json", &out.join("sequence.json"));
        let marker = assert_valid(
            "output-marker.schema.json",
            &out.join(".liquidsim-output.json"),
        );
        assert_eq!(marker["kind"], "sequence");
        assert_eq!(seq["frames"], 2);
        assert_eq!(seq["outputs"], outputs);
        assert_eq!(seq["per_frame"].as_array().unwrap().len(), 2);
        let metas = find(&out, "meta.json");
        assert_eq!(metas.len(), 2, "{metas:?}");
        for m in &metas {
            let meta = assert_valid("meta.schema.json", m);
            assert_eq!(meta["files"]["depth.exr"], "ir");
            // Depth-only frames render no RGB image and say so.
            assert_eq!(meta["backend"].get("rgb").is_none(), outputs == "depth");
        }
    }
}

/// A still sweep (2 of its 4 samples rendered) and a sequence sweep of one depth-only trial.
const STILL_SWEEP: &str = r#"
[sweep]
name = "schema_still"
seed = 3
[axes]
containers = [{ kind = "mug" }]
liquids = ["water", "milk"]
fill_fractions = [0.5, 1.0]
runs = 1
views_per_run = 1
[path]
angle_from_vertical_deg = [30.0, 30.0]
distance_m = [0.6, 0.6]
[base]
sensor = { depth_mode = "ideal", ir_width_px = 32, ir_height_px = 24, ir_spp = 1 }
render = { width_px = 32, height_px = 24, spp = 1 }
"#;

const SEQUENCE_SWEEP: &str = r#"
[sweep]
name = "schema_sequence"
seed = 4
[axes]
containers = [{ kind = "mug" }]
liquids = ["water"]
fill_fractions = [0.6]
runs = 1
views_per_run = 1
[path]
angle_from_vertical_deg = [30.0, 30.0]
distance_m = [0.6, 0.6]
[sequence]
frames = 2
outputs = "depth"
push = "human"
distance_m = [0.002, 0.003]
duration_s = [0.1, 0.2]
direction_deg = [0.0, 360.0]
[base]
sensor = { depth_mode = "ideal", ir_width_px = 32, ir_height_px = 24, ir_spp = 1 }
render = { width_px = 32, height_px = 24, spp = 1 }
"#;

fn dataset(sweep_text: &str, dir: &Path, name: &str, extra: &[&str]) -> PathBuf {
    let sweep = dir.join(format!("{name}.toml"));
    std::fs::write(&sweep, sweep_text).unwrap();
    let out = dir.join(name);
    let mut args = vec![
        "dataset",
        sweep.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--backend",
        "cpu",
        "--quiet",
    ];
    args.extend(extra);
    ok(&liquidsim(&args));
    out
}

#[test]
fn datasets_write_valid_records() {
    let tmp = tempfile::tempdir().unwrap();
    let still = dataset(STILL_SWEEP, tmp.path(), "still", &["--limit", "2"]);
    let id = assert_valid("dataset.schema.json", &still.join("dataset.json"));
    for marker in find(&still.join("samples"), ".liquidsim-output.json") {
        assert_valid("output-marker.schema.json", &marker);
    }
    assert_eq!(
        (id["sweep"].as_str(), id["samples"].as_u64()),
        (Some("schema_still"), Some(4))
    );
    let manifest = std::fs::read_to_string(still.join("manifest.jsonl")).unwrap();
    let lines: Vec<&str> = manifest.lines().collect();
    assert_eq!(lines.len(), 2);
    for (k, line) in lines.iter().enumerate() {
        let v: Value = serde_json::from_str(line).unwrap();
        assert_valid_value(
            "manifest-line.schema.json",
            &v,
            &format!("manifest line {}", k + 1),
        );
        assert_eq!(v["index"], k as u64);
        assert!(v["push"].is_null() && v["frames"].is_null());
    }
    let metas = find(&still.join("samples"), "meta.json");
    assert_eq!(metas.len(), 2);
    for m in &metas {
        assert_valid("meta.schema.json", m);
    }

    let seq = dataset(SEQUENCE_SWEEP, tmp.path(), "sequence", &[]);
    assert_valid("dataset.schema.json", &seq.join("dataset.json"));
    let line: Value = serde_json::from_str(
        std::fs::read_to_string(seq.join("manifest.jsonl"))
            .unwrap()
            .trim(),
    )
    .unwrap();
    assert_valid_value(
        "manifest-line.schema.json",
        &line,
        "the sequence's manifest line",
    );
    assert_eq!(line["frames"], 2);
    let sample = seq.join(line["path"].as_str().unwrap());
    let record = assert_valid("sequence.schema.json", &sample.join("sequence.json"));
    let top = assert_valid("meta.schema.json", &sample.join("meta.json"));
    // The sample's meta.json records the push as rendered, `sequence.json`'s.
    assert_eq!(top["sequence"]["push"], record["push"]);
    assert_eq!(top["files"]["frames/00001/depth.exr"], "ir");
    let frames = find(&sample.join("frames"), "meta.json");
    assert_eq!(frames.len(), 2);
    for m in &frames {
        assert_valid("meta.schema.json", m);
    }
}

#[test]
fn a_damaged_meta_json_is_named_when_the_manifest_is_written() {
    // The manifest line is typed: a sample whose meta.json lost a number is refused by file and
    // field (it used to become a `null` in the manifest).
    let tmp = tempfile::tempdir().unwrap();
    let still = dataset(STILL_SWEEP, tmp.path(), "still", &["--limit", "1"]);
    let meta_path = still.join("samples/000000/meta.json");
    let mut meta = read_json(&meta_path);
    meta["liquid"]["fill_height_m"] = "deep".into();
    std::fs::write(&meta_path, meta.to_string()).unwrap();
    let sweep = tmp.path().join("still.toml");
    let o = liquidsim(&[
        "dataset",
        sweep.to_str().unwrap(),
        "--out",
        still.to_str().unwrap(),
        "--backend",
        "cpu",
        "--quiet",
        "--limit",
        "1",
    ]);
    assert!(!o.status.success());
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("samples/000000/meta.json")
            && err.contains("liquid.fill_height_m is not a number (got \"deep\")"),
        "{err}"
    );
    let manifest = std::fs::read_to_string(still.join("manifest.jsonl")).unwrap();
    assert_eq!(manifest.lines().count(), 1, "the earlier manifest stays");
}

/// A dataset a fill model can be trained on (a clear and an opaque liquid, four views at
/// 160x120: large enough for the cup fits); the same sweep under another seed is the test set.
const FILL_SWEEP: &str = r#"
[sweep]
name = "schema_fill"
seed = 5
[axes]
containers = [{ kind = "mug" }]
liquids = ["water", "milk"]
fill_fractions = [1.0]
runs = 1
views_per_run = 2
[path]
angle_from_vertical_deg = [20.0, 50.0]
distance_m = [0.7, 0.7]
azimuth_deg = [-90.0, -90.0]
[base]
sensor = { profile = "kinect_v1", depth_mode = "ideal", ir_width_px = 160, ir_height_px = 120, ir_spp = 1 }
render = { width_px = 160, height_px = 120, spp = 1 }
"#;

#[test]
fn eval_fill_writes_a_valid_report_and_model() {
    let tmp = tempfile::tempdir().unwrap();
    let train = dataset(FILL_SWEEP, tmp.path(), "fill", &[]);
    let test_sweep = common::edit(
        &common::edit(FILL_SWEEP, "seed = 5", "seed = 6"),
        "name = \"schema_fill\"",
        "name = \"schema_fill_test\"",
    );
    let data = dataset(&test_sweep, tmp.path(), "fill_test", &[]);
    let out = tmp.path().join("report");
    ok(&liquidsim(&[
        "eval",
        "fill",
        data.to_str().unwrap(),
        "--train",
        train.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--quiet",
    ]));
    let report = assert_valid("report-fill.schema.json", &out.join("report.json"));
    let marker = assert_valid(
        "output-marker.schema.json",
        &out.join(".liquidsim-output.json"),
    );
    assert_eq!(marker["kind"], "eval_fill");
    assert_eq!(report["runs"].as_array().unwrap().len(), 2);
    let model = assert_valid("model-fill.schema.json", &out.join("model.json"));
    assert_eq!(report["model"], model);
    // The model written is the model read: a model loads with its version, and without it
    // (written before format_version existed) as version 1; a later version is refused.
    let loaded = liquidsim::estimate::fill::FillModel::load(&out.join("model.json")).unwrap();
    assert_eq!(serde_json::to_value(&loaded).unwrap(), model);
    let mut old = model.clone();
    old.as_object_mut().unwrap().remove("format_version");
    let old_path = tmp.path().join("old.json");
    std::fs::write(&old_path, old.to_string()).unwrap();
    let read = liquidsim::estimate::fill::FillModel::load(&old_path).unwrap();
    assert_eq!(read, loaded);
    let mut newer = model.clone();
    newer["format_version"] = 2.into();
    std::fs::write(&old_path, newer.to_string()).unwrap();
    let e = format!(
        "{:#}",
        liquidsim::estimate::fill::FillModel::load(&old_path).unwrap_err()
    );
    assert!(
        e.contains("old.json")
            && e.contains("format_version 2 is newer than this liquidsim reads (1)"),
        "{e}"
    );
}

/// σ[t] of a synthetic push: flat noise floor, a rise over 10 frames, then an exponential
/// decay at `k` per frame (mm²), with a deterministic ripple so that no two are alike.
fn synthetic_sigma(k: f64, phase: f64) -> Vec<f64> {
    (0..160)
        .map(|t| {
            let t = t as f64;
            let ripple = 0.02 * (1.0 + (0.7 * t + phase).sin());
            let push = if t < 20.0 {
                0.0
            } else if t < 30.0 {
                (t - 20.0) / 10.0
            } else {
                (-k * (t - 30.0)).exp()
            };
            0.05 + push + ripple
        })
        .collect()
}

#[test]
fn a_viscosity_report_and_model_are_valid() {
    use liquidsim::estimate::viscosity::{
        models::RegressionSelection, LiquidClass, TrainingSignal, ViscosityModel,
    };
    use liquidsim::eval::viscosity::{
        DatasetResults, SequenceResult, SequenceTruth, ViscosityReport,
    };
    let classes = vec![
        LiquidClass {
            name: "water".into(),
            viscosity_cst: 1.0,
        },
        LiquidClass {
            name: "cream".into(),
            viscosity_cst: 50.0,
        },
    ];
    let signals: Vec<TrainingSignal> = (0..10)
        .map(|i| TrainingSignal {
            sigma: synthetic_sigma(if i % 2 == 0 { 0.05 } else { 0.2 }, i as f64),
            label: i % 2,
        })
        .collect();
    let (model, trials) = ViscosityModel::train(
        &signals,
        classes,
        10,
        64,
        0.8,
        RegressionSelection::MinimumError,
    )
    .unwrap();
    assert!(trials.iter().all(|t| t.is_ok()), "{trials:?}");
    let model_json = serde_json::to_value(&model).unwrap();
    assert_valid_value(
        "model-viscosity.schema.json",
        &model_json,
        "the viscosity model",
    );
    // A report as `eval viscosity` writes it (its Serialize is report.json), with a failed
    // sequence and a NaN truth (written as null).
    let truth = |liquid: &str| SequenceTruth {
        dir: PathBuf::from("samples/000000"),
        index: Some(0),
        run: Some(0),
        liquid: liquid.into(),
        viscosity_cst: 1.0,
        container: "mug".into(),
        container_index: 0,
        fill_fraction: 0.6,
        trial: 0,
        gamma_per_s: f64::NAN,
        fps: 30.0,
        push: "robot".into(),
    };
    let e = model.estimate(&signals[0].sigma).unwrap();
    let training = DatasetResults {
        dataset: PathBuf::from("train"),
        sequences: vec![
            SequenceResult {
                truth: truth("water"),
                nn_class: Some(e.nn_class.clone()),
                viscosity_cst: Some(e.viscosity_cst),
                regression_class: Some("water".into()),
                k: Some((e.k_per_frame, 0.05)),
                error: None,
            },
            SequenceResult {
                truth: truth("cream"),
                nn_class: None,
                viscosity_cst: None,
                regression_class: None,
                k: None,
                error: Some("no trigger".into()),
            },
        ],
    };
    let report = ViscosityReport {
        format_version: Default::default(),
        training: training.clone(),
        e_nn: model.search.nn.best_error,
        e_r_cst: f64::NAN,
        tests: vec![training],
        model: model.clone(),
        k_over_2gamma: [("water".to_string(), 1.1)].into(),
        examples: Vec::new(),
        predictions: None,
        metrics: [("nn_error_pct".to_string(), f64::NAN)].into(),
    };
    let report_json: Value =
        serde_json::from_str(&serde_json::to_string_pretty(&report).unwrap()).unwrap();
    assert!(report_json["e_r_cst"].is_null());
    assert_valid_value(
        "report-viscosity.schema.json",
        &report_json,
        "the viscosity report",
    );
    // A model without format_version loads as version 1; a later version is refused.
    let tmp = tempfile::tempdir().unwrap();
    let path = tmp.path().join("model.json");
    let mut old = model_json.clone();
    old.as_object_mut().unwrap().remove("format_version");
    std::fs::write(&path, old.to_string()).unwrap();
    assert_eq!(ViscosityModel::load(&path).unwrap(), model);
    old["format_version"] = 7.into();
    std::fs::write(&path, old.to_string()).unwrap();
    let e = format!("{:#}", ViscosityModel::load(&path).unwrap_err());
    assert!(
        e.contains("model.json")
            && e.contains("format_version 7 is newer than this liquidsim reads (1)"),
        "{e}"
    );
}
