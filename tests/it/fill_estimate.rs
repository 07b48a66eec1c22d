//! Paper 1's fill-level estimators end to end: two small dataset-one-style sweeps on different
//! seeds (train, test), `liquidsim eval fill TEST --train TRAIN`, and `estimate fill` on one run;
//! plus the clear errors on bad input.

use serde_json::Value;
use std::path::Path;

use crate::common::{expect_ok as ok, run_cli as liquidsim};

/// A reduced dataset one: water, olive oil and milk at half and full, one run of four views
/// (20°–50° from vertical at 0.6–0.8 m), the Kinect at 640x480 with one IR sample per pixel.
fn sweep(dir: &Path, name: &str, seed: u32) -> std::path::PathBuf {
    let text = format!(
        r#"[sweep]
name = "{name}"
seed = {seed}

[axes]
containers = [{{ kind = "mug" }}]
liquids = ["water", "olive_oil", "milk"]
fill_fractions = [0.5, 1.0]
runs = 1
views_per_run = 4

[path]
angle_from_vertical_deg = [20.0, 50.0]
distance_m = [0.6, 0.8]
azimuth_deg = [-90.0, -90.0]

[base]
sensor = {{ profile = "kinect_v1", depth_mode = "block_matching", ir_spp = 1 }}
render = {{ width_px = 640, height_px = 480, spp = 4 }}
"#
    );
    let p = dir.join(format!("{name}.toml"));
    std::fs::write(&p, text).unwrap();
    p
}

fn run_json(report: &Value, liquid: &str, level: f64) -> Vec<Value> {
    report["runs"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|r| {
            r["truth"]["liquid"] == liquid
                && (r["truth"]["fill_fraction"].as_f64().unwrap() - level).abs() < 1e-9
        })
        .cloned()
        .collect()
}

fn eval_fill_on_reduced_dataset_one() {
    let tmp = tempfile::tempdir().unwrap();
    let (train, test) = (tmp.path().join("train"), tmp.path().join("test"));
    for (name, seed, out) in [("fill_train", 21, &train), ("fill_test", 22, &test)] {
        let s = sweep(tmp.path(), name, seed);
        ok(&liquidsim(&[
            "dataset",
            s.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
            "--backend",
            "cpu",
            "--quiet",
        ]));
    }
    let out = tmp.path().join("report");
    let text = ok(&liquidsim(&[
        "eval",
        "fill",
        test.to_str().unwrap(),
        "--train",
        train.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--quiet",
    ]));
    assert!(text.contains("RGB_DEPTH"), "{text}");
    let report: Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("report.json")).unwrap()).unwrap();
    let runs = report["runs"].as_array().unwrap();
    assert_eq!(runs.len(), 6, "one run per liquid and level");
    // Every run is estimated or counted as failed; here the cup is found in every run.
    let failed = runs
        .iter()
        .filter(|r| r["estimate"].get("Err").is_some())
        .count();
    assert_eq!(
        failed,
        0,
        "{:#?}",
        runs.iter().map(|r| &r["estimate"]).collect::<Vec<_>>()
    );

    let t1 = &report["table_i"];
    let mean = |m: &str| t1[m][0].as_f64().unwrap();
    println!(
        "RGB_DEPTH {:.1} RGB {:.1} DEPTH {:.1} HARA14 {:.1} RAW {:.1} mm",
        mean("RGB_DEPTH"),
        mean("RGB"),
        mean("DEPTH"),
        mean("HARA14"),
        mean("RAW")
    );
    // Clear vs opaque by Eq. 22 (the issue asks ≥ 90 %; the paper reached 86.4 %).
    let clear_opaque = report["table_iv"]["all"][0].as_f64().unwrap();
    assert!(clear_opaque >= 90.0, "clear/opaque {clear_opaque} %");
    for r in runs {
        let e = &r["estimate"]["Ok"];
        println!(
            "{} {}: r = {} (opaque {})",
            r["truth"]["liquid"], r["truth"]["fill_fraction"], e["refractiveness"], e["opaque"]
        );
    }
    assert!(
        mean("RGB_DEPTH") < mean("HARA14"),
        "RGB_DEPTH must beat HARA14"
    );
    assert!(mean("RGB_DEPTH") < mean("RAW"), "RGB_DEPTH must beat RAW");

    // Physics the estimators rest on: milk (IR-opaque) reads its true height in the point
    // cloud within a few quantisation steps; water, refracting, reads well below it (Eq. 11 gives
    // 0.27–0.41 of it at 20°–50°; the per-view median of the refracted bottom can read lower
    // where few points return, so only the upper bound is asserted).
    for level in [0.5, 1.0] {
        for r in run_json(&report, "milk", level) {
            let (raw, truth) = (
                r["estimate"]["Ok"]["raw_m"].as_f64().unwrap(),
                r["truth"]["fill_height_m"].as_f64().unwrap(),
            );
            assert!(
                (raw - truth).abs() < 0.004,
                "milk {level}: raw {raw} vs {truth}"
            );
        }
        for r in run_json(&report, "water", level) {
            let (raw, truth) = (
                r["estimate"]["Ok"]["raw_m"].as_f64().unwrap(),
                r["truth"]["fill_height_m"].as_f64().unwrap(),
            );
            let ratio = raw / truth;
            assert!(ratio < 0.5, "water {level}: raw/truth {ratio}");
        }
    }
    // The report's files.
    let md = std::fs::read_to_string(out.join("report.md")).unwrap();
    for section in ["Table I", "Table II", "Table III", "Table IV", "paper"] {
        assert!(md.contains(section), "report.md lacks {section}");
    }
    for png in [
        "errors_by_method.png",
        "error_by_level.png",
        "refractiveness.png",
    ] {
        let img = image::open(out.join(png)).unwrap();
        assert_eq!((img.width(), img.height()), (800, 500));
    }

    // `estimate fill` on one run of the test set with the trained model, as JSON.
    let model = out.join("model.json");
    let estimate_run_0 = |extra: &[&str]| -> Value {
        let mut args = vec![
            "estimate",
            "fill",
            test.to_str().unwrap(),
            "--run",
            "0",
            "--model",
            model.to_str().unwrap(),
            "--json",
        ];
        args.extend_from_slice(extra);
        serde_json::from_str(&ok(&liquidsim(&args))).unwrap()
    };
    let est = estimate_run_0(&[]);
    let h = est["estimate"]["rgb_depth_m"].as_f64().unwrap();
    let same = runs.iter().find(|r| r["truth"]["run"] == 0).unwrap();
    assert_eq!(
        (
            &same["truth"]["liquid"],
            same["truth"]["fill_fraction"].as_f64()
        ),
        (&Value::from("water"), Some(0.5)),
        "run 0 is water at half"
    );
    let truth = same["truth"]["fill_height_m"].as_f64().unwrap();
    assert_eq!(
        h,
        same["estimate"]["Ok"]["rgb_depth_m"].as_f64().unwrap(),
        "CLI and eval agree"
    );
    // The truth is the scene's: half of the default mug's "full" (2 cm below its 95 mm rim,
    // over its 7 mm bottom), and the estimate of this water run lies within 5 mm of it.
    let half_full = 0.5 * (0.095 - 0.02 - 0.007);
    assert!(
        (truth - half_full).abs() < 1e-6,
        "water 0.5: truth {truth} m, half of full {half_full} m"
    );
    assert!(
        (h - truth).abs() < 0.005,
        "estimate fill: {h} m against the truth {truth} m"
    );
    // The same run said to sit in a cup whose inner bottom is 3 mm higher than the trained one:
    // the RGB height (the level circle's height above the table, less the inner bottom) drops by
    // those 3 mm, to the argmax's 0.25 mm grid.
    let trained_bottom = report["model"]["bottom_thickness_m"].as_f64().unwrap();
    let raised = estimate_run_0(&["--cup-bottom-m", &(trained_bottom + 0.003).to_string()]);
    let rgb = est["estimate"]["rgb_m"].as_f64().unwrap();
    let lower = raised["estimate"]["rgb_m"].as_f64().unwrap();
    assert!(
        ((rgb - lower) - 0.003).abs() < 0.0003,
        "a 3 mm higher bottom moved the RGB estimate by {} mm",
        (rgb - lower) * 1e3
    );
}

#[test]
fn estimate_fill_bad_input() {
    let tmp = tempfile::tempdir().unwrap();
    // An empty folder.
    let o = liquidsim(&["estimate", "fill", tmp.path().to_str().unwrap()]);
    assert!(!o.status.success());
    assert!(
        String::from_utf8_lossy(&o.stderr).contains("no sample folders"),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    // A sample without a depth camera.
    let s = tmp.path().join("s");
    std::fs::create_dir(&s).unwrap();
    std::fs::write(s.join("meta.json"), r#"{"cameras": {"rgb": {"width": 4}}}"#).unwrap();
    let o = liquidsim(&["estimate", "fill", s.to_str().unwrap()]);
    assert!(!o.status.success());
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("cameras.ir") && err.contains("meta.json"),
        "{err}"
    );
    // Images that do not match their cameras' sizes.
    let v = tmp.path().join("v");
    std::fs::create_dir(&v).unwrap();
    let cam = |w: u32| {
        format!(
            r#"{{"width": {w}, "height": 4, "fx": 5.0, "fy": 5.0, "cx": 1.5, "cy": 1.5, "T_world_camera": [1,0,0,0, 0,1,0,0, 0,0,1,0, 0,0,0,1]}}"#
        )
    };
    std::fs::write(
        v.join("meta.json"),
        format!(r#"{{"cameras": {{"ir": {}, "rgb": {}}}}}"#, cam(4), cam(4)),
    )
    .unwrap();
    liquidsim::io::formats::write_depth_exr(&v.join("depth.exr"), 4, 4, &[0.7; 16]).unwrap();
    image::RgbImage::new(5, 4).save(v.join("rgb.png")).unwrap();
    let o = liquidsim(&["estimate", "fill", v.to_str().unwrap()]);
    assert!(!o.status.success());
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("rgb.png") && err.contains("5x4") && err.contains("cameras.rgb says 4x4"),
        "{err}"
    );
    // Sizes right, but no cup in a flat depth image.
    image::RgbImage::new(4, 4).save(v.join("rgb.png")).unwrap();
    let o = liquidsim(&["estimate", "fill", v.to_str().unwrap()]);
    assert!(!o.status.success());
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("too few valid depth points") && err.contains("no fill level"),
        "{err}"
    );
    // A damaged model file.
    std::fs::write(tmp.path().join("m.json"), r#"{"bottom_thickness_m": 1}"#).unwrap();
    let o = liquidsim(&[
        "estimate",
        "fill",
        s.to_str().unwrap(),
        "--model",
        tmp.path().join("m.json").to_str().unwrap(),
    ]);
    assert!(!o.status.success());
    assert!(String::from_utf8_lossy(&o.stderr).contains("not a fill-level model"));
    // eval on a folder that is not a dataset.
    let o = liquidsim(&["eval", "fill", tmp.path().to_str().unwrap(), "--quiet"]);
    assert!(!o.status.success());
    assert!(String::from_utf8_lossy(&o.stderr).contains("manifest.jsonl"));
    // A cup bottom below the table, beyond any cup, or not a number: refused before anything
    // is read, and `eval` writes no report folder.
    for bad in ["-0.001", "0.5", "NaN", "inf"] {
        let o = liquidsim(&[
            "estimate",
            "fill",
            v.to_str().unwrap(),
            "--cup-bottom-m",
            bad,
        ]);
        assert_eq!(o.status.code(), Some(1), "{bad}");
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(
            err.contains("--cup-bottom-m")
                && err.contains("inner bottom must be between 0 and 0.1 m"),
            "{bad}: {err}"
        );
        let out = tmp.path().join("report");
        let o = liquidsim(&[
            "eval",
            "fill",
            tmp.path().to_str().unwrap(),
            "--cup-bottom-m",
            bad,
            "--out",
            out.to_str().unwrap(),
            "--quiet",
        ]);
        assert_eq!(o.status.code(), Some(1), "{bad}");
        assert!(
            String::from_utf8_lossy(&o.stderr).contains("--cup-bottom-m"),
            "{bad}"
        );
        assert!(!out.exists(), "{bad}: eval left {}", out.display());
    }
}

/// Eq. 22 tells water from olive oil by their refractive index when the depth is exact
/// (`depth_mode = "ideal"`: triangulation through the refracting surface without block-matching
/// noise). With the Kinect's block matching, the per-view noise (~1 mm) is larger than the 6 %
/// change in h_r(50°)/h_r(20°) between n = 1.33 and 1.47, and the separation is lost; the
/// evaluation reports that (Table III).
#[test]
fn eq22_separates_water_and_olive_oil_with_exact_depth() {
    let tmp = tempfile::tempdir().unwrap();
    let mut dirs = Vec::new();
    for seed in [5, 6] {
        let text = format!(
            r#"[sweep]
name = "n_ideal_{seed}"
seed = {seed}

[axes]
containers = [{{ kind = "mug" }}]
liquids = ["water", "olive_oil"]
fill_fractions = [1.0]
runs = 1
views_per_run = 6

[path]
angle_from_vertical_deg = [20.0, 50.0]
distance_m = [0.7, 0.7]
azimuth_deg = [-90.0, -90.0]

[base]
sensor = {{ profile = "kinect_v1", depth_mode = "ideal" }}
render = {{ width_px = 160, height_px = 120, spp = 1 }}
"#
        );
        let sweep = tmp.path().join(format!("n{seed}.toml"));
        std::fs::write(&sweep, text).unwrap();
        let out = tmp.path().join(format!("d{seed}"));
        ok(&liquidsim(&[
            "dataset",
            sweep.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
            "--backend",
            "cpu",
            "--quiet",
        ]));
        dirs.push(out);
    }
    let out = tmp.path().join("report");
    ok(&liquidsim(&[
        "eval",
        "fill",
        dirs[1].to_str().unwrap(),
        "--train",
        dirs[0].to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--quiet",
    ]));
    let report: Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("report.json")).unwrap()).unwrap();
    for r in report["runs"].as_array().unwrap() {
        let e = &r["estimate"]["Ok"];
        let n = e["refractiveness"].as_f64().expect("a clear liquid");
        let truth = r["truth"]["n_ir"].as_f64().unwrap();
        // Within the grid's reach of the truth (water's 1.328 sits just below n_L = 1.33).
        assert!(
            (n - truth.clamp(1.33, 1.47)).abs() <= 0.015,
            "{}: n {n} vs {truth}",
            r["truth"]["liquid"]
        );
        let (h, h_true) = (
            e["eq22_height_m"].as_f64().unwrap(),
            r["truth"]["fill_height_m"].as_f64().unwrap(),
        );
        assert!(
            (h - h_true).abs() < 0.002,
            "{}: Eq. 22 height {h} vs {h_true}",
            r["truth"]["liquid"]
        );
    }
    assert_eq!(
        report["table_iii"]["real"]["olive_oil vs water"]
            .as_f64()
            .unwrap(),
        100.0
    );
}

/// The paper-scale tests of this file: they run with `LIQUIDSIM_FULL_TESTS=1`
/// (`LIQUIDSIM_FULL_TESTS=1 cargo test --test it paper_scale`) and otherwise skip with a notice.
mod paper_scale {
    #[test]
    fn eval_fill_on_reduced_dataset_one() {
        skip_unless_full!();
        super::eval_fill_on_reduced_dataset_one();
    }
}
