//! `liquidsim export`: what tests/python/test_export.py reads back with independent readers
//! (Foxglove's MCAP reader, the ROS 2 CDR decoder, NumPy), here the parts that need no Python: a
//! dataset exported one recording per sample, the records against their published schemas, the
//! recording's structure, and the refusals.

use crate::common::{expect_ok as ok, run_cli as liquidsim};
use crate::schema::validator;
use std::path::Path;

/// Two still samples at 64x48 RGB and a 640x480 ideal-depth sensor.
const SWEEP: &str = r#"
[sweep]
name = "export"
seed = 5
[axes]
containers = [{ kind = "mug" }]
liquids = ["water"]
fill_fractions = [0.5]
runs = 1
views_per_run = 2
[path]
angle_from_vertical_deg = [25.0, 40.0]
distance_m = [0.6, 0.7]
[base]
sensor = { profile = "kinect_v1", depth_mode = "ideal", ir_spp = 1 }
render = { width_px = 64, height_px = 48, spp = 1 }
"#;

fn dataset(dir: &Path) -> std::path::PathBuf {
    let sweep = dir.join("export.toml");
    std::fs::write(&sweep, SWEEP).unwrap();
    let out = dir.join("dataset");
    ok(&liquidsim(&[
        "dataset",
        sweep.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--backend",
        "cpu",
        "--quiet",
    ]));
    out
}

#[test]
fn a_dataset_exports_one_recording_per_sample_with_its_records_following_the_schemas() {
    let tmp = tempfile::tempdir().unwrap();
    let data = dataset(tmp.path());
    let (tum, mcap) = (tmp.path().join("tum"), tmp.path().join("mcap"));
    for (format, out) in [("tum", &tum), ("mcap", &mcap)] {
        let o = liquidsim(&[
            "export",
            data.to_str().unwrap(),
            "--format",
            format,
            "--out",
            out.to_str().unwrap(),
        ]);
        let stdout = ok(&o);
        assert!(
            stdout.contains("exported 2 frames (2 recordings)"),
            "{stdout}"
        );
    }
    let cameras = validator("export-cameras.schema.json");
    for sample in ["000000", "000001"] {
        let dir = tum.join(sample);
        let text = std::fs::read_to_string(dir.join("cameras.json")).unwrap();
        let v: serde_json::Value = serde_json::from_str(&text).unwrap();
        assert!(cameras.is_valid(&v), "{text}");
        assert_eq!(v["depth_camera"], "ir");
        // The depth PNG of the IR camera: 640x480, 16-bit.
        let depth = image::open(dir.join("depth/0.000000.png")).unwrap();
        assert_eq!(depth.color(), image::ColorType::L16);
        assert_eq!((depth.width(), depth.height()), (640, 480));
        // The recording: one message per topic, the truth a valid record.
        let bytes = std::fs::read(mcap.join(format!("{sample}.mcap"))).unwrap();
        let truth = validator("export-truth.schema.json");
        let mut topics = std::collections::BTreeMap::new();
        for m in mcap::MessageStream::new(&bytes).unwrap() {
            let m = m.unwrap();
            *topics.entry(m.channel.topic.clone()).or_insert(0) += 1;
            assert_eq!(m.channel.message_encoding, "cdr");
            assert_eq!(&m.data[..4], &[0, 1, 0, 0], "CDR little-endian header");
            if m.channel.topic == "/liquidsim/truth" {
                // std_msgs/String: the length with its NUL, the text, the NUL.
                let n = u32::from_le_bytes(m.data[4..8].try_into().unwrap()) as usize;
                let v: serde_json::Value = serde_json::from_slice(&m.data[8..8 + n - 1]).unwrap();
                assert!(truth.is_valid(&v), "{v}");
                assert_eq!(v["liquid"], "water");
            }
        }
        assert_eq!(topics.len(), 9, "{topics:?}");
        assert!(topics.values().all(|&n| n == 1), "{topics:?}");
    }
    // Exporting again over an earlier export replaces it.
    ok(&liquidsim(&[
        "export",
        data.join("samples/000001").to_str().unwrap(),
        "--format",
        "mcap",
        "--out",
        mcap.to_str().unwrap(),
        "--quiet",
    ]));
    assert!(mcap.join("recording.mcap").is_file() && !mcap.join("000000.mcap").exists());
}

#[test]
fn sources_that_are_no_liquidsim_output_and_impossible_requests_are_refused() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("out");
    let run = |src: &Path, extra: &[&str]| {
        let mut args = vec![
            "export",
            src.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
        ];
        args.extend_from_slice(extra);
        liquidsim(&args)
    };
    let fail = |o: std::process::Output, needle: &str| {
        let err = String::from_utf8_lossy(&o.stderr).into_owned();
        assert!(!o.status.success() && err.contains(needle), "{err}");
        assert!(!out.exists(), "nothing is written on a refusal");
    };
    fail(
        run(tmp.path(), &["--format", "tum"]),
        "not a liquidsim output",
    );
    fail(
        run(&tmp.path().join("nowhere"), &["--format", "tum"]),
        "not a folder",
    );
    fail(run(tmp.path(), &["--format", "rosbag"]), "rosbag");
    // A sample without a depth sensor cannot be registered into the RGB camera.
    let sample = tmp.path().join("sample");
    ok(&liquidsim(&[
        "render",
        crate::common::root()
            .join("scenes/mug_water.toml")
            .to_str()
            .unwrap(),
        "--out",
        sample.to_str().unwrap(),
        "--width",
        "32",
        "--height",
        "24",
        "--spp",
        "1",
        "--quiet",
    ]));
    fail(
        run(&sample, &["--format", "tum", "--register", "rgb"]),
        "--register rgb needs the sensor's depth",
    );
    // A damaged meta.json is named.
    std::fs::write(sample.join("meta.json"), "{\"cameras\": 3}").unwrap();
    fail(run(&sample, &["--format", "mcap"]), "meta.json");
}

#[test]
fn a_damaged_sequence_is_refused_naming_the_frame_and_field() {
    let tmp = tempfile::tempdir().unwrap();
    let scene = tmp.path().join("slosh.toml");
    std::fs::write(
        &scene,
        "[container]\nkind = \"mug\"\n[liquid]\nname = \"milk\"\nfill_fraction = 0.7\n[camera]\nangle_from_vertical_deg = 30\ndistance_m = 0.6\n[sensor]\ndepth_mode = \"ideal\"\nir_width_px = 80\nir_height_px = 60\nir_spp = 1\n[render]\nwidth_px = 32\nheight_px = 24\nspp = 1\n[slosh]\npush = \"human\"\ndistance_m = 0.005\nduration_s = 0.3\n",
    )
    .unwrap();
    let seq = tmp.path().join("seq");
    ok(&liquidsim(&[
        "sequence",
        scene.to_str().unwrap(),
        "--out",
        seq.to_str().unwrap(),
        "--frames",
        "3",
        "--outputs",
        "depth",
        "--quiet",
    ]));
    let out = tmp.path().join("out");
    let export = || {
        liquidsim(&[
            "export",
            seq.to_str().unwrap(),
            "--format",
            "tum",
            "--out",
            out.to_str().unwrap(),
        ])
    };
    // A depth-only sequence exports (depth and trajectories, no rgb/).
    ok(&export());
    assert!(out.join("depth.txt").is_file() && !out.join("rgb.txt").exists());
    let fail = |needle: &str| {
        let o = export();
        let err = String::from_utf8_lossy(&o.stderr).into_owned();
        assert!(!o.status.success() && err.contains(needle), "{err}");
    };
    let path = seq.join("sequence.json");
    let good = std::fs::read_to_string(&path).unwrap();
    let mut v: serde_json::Value = serde_json::from_str(&good).unwrap();
    v["per_frame"][0]["t_s"] = serde_json::json!(-1.0);
    std::fs::write(&path, v.to_string()).unwrap();
    fail("per_frame[0].t_s = -1");
    std::fs::write(&path, &good).unwrap();
    std::fs::remove_dir_all(seq.join("frames/00002")).unwrap();
    fail("frame 2 is missing");
    // The earlier export is still there, untouched by the refusals.
    assert!(out.join("depth.txt").is_file());
}
