//! The `liquidsim render` command end to end: files, determinism, and refusal of bad scenes.

use crate::common;

use std::path::Path;
use std::process::Command;

fn liquidsim() -> Command {
    Command::new(env!("CARGO_BIN_EXE_liquidsim"))
}

fn render(scene: &Path, out: &Path, extra: &[&str]) -> std::process::Output {
    liquidsim()
        .arg("render")
        .arg(scene)
        .arg("--out")
        .arg(out)
        .args(["--width", "96", "--height", "72", "--spp", "2", "--quiet"])
        .args(extra)
        .output()
        .unwrap()
}

const BASE: &str = r#"
[container]
kind = "mug"

[liquid]
name = "water"
fill_fraction = 0.5

[camera]
angle_from_vertical_deg = 30
distance_m = 0.3
noise_read_std = 0.02
"#;

#[test]
fn render_writes_the_sample_files_with_consistent_metadata() {
    let tmp = tempfile::tempdir().unwrap();
    let scene = common::root().join("scenes/mug_water.toml");
    let out = tmp.path().join("sample");
    // Without --quiet (which prints nothing), for the summary line.
    let o = liquidsim()
        .arg("render")
        .arg(&scene)
        .arg("--out")
        .arg(&out)
        .args(["--width", "96", "--height", "72", "--spp", "2"])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let summary = String::from_utf8_lossy(&o.stdout);
    assert!(summary.contains("Mrays/s"), "{summary}");
    for f in ["rgb.png", "depth_gt.exr", "labels.png", "meta.json"] {
        assert!(out.join(f).is_file(), "{f} missing");
    }
    let meta: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("meta.json")).unwrap()).unwrap();
    let rgb = &meta["cameras"]["rgb"];
    assert_eq!(rgb["width"], 96);
    // Intrinsics scale with the image: 525 px at 640 wide becomes 525·96/640 = 78.75 px.
    assert!((rgb["fx"].as_f64().unwrap() - 78.75).abs() < 1e-4);
    assert_eq!(meta["liquid"]["name"], "water");
    let z_s = meta["liquid"]["surface_z_m"].as_f64().unwrap();
    let z_b = meta["container"]["inner_bottom_z_m"].as_f64().unwrap();
    let h = meta["liquid"]["fill_height_m"].as_f64().unwrap();
    assert!((z_s - (z_b + h)).abs() < 1e-6);
    // "Full" is 2 cm below the rim: fill_fraction · (rim − 0.02 − bottom) = fill height.
    let rim = meta["container"]["rim_z_m"].as_f64().unwrap();
    let frac = meta["liquid"]["fill_fraction"].as_f64().unwrap();
    assert!((frac * (rim - 0.02 - z_b) - h).abs() < 1e-6);
    assert_eq!(meta["labels"]["5"], "liquid_surface");
    assert_eq!(meta["files"]["depth_gt.exr"], "rgb");
    // The depth EXR reads back with the image size and metric values.
    let (w, hgt, z) = liquidsim::io::formats::read_depth_exr(&out.join("depth_gt.exr")).unwrap();
    assert_eq!((w, hgt, z.len()), (96, 72, 96 * 72));
    assert!(z.iter().all(|v| v.is_finite() && *v >= 0.0));
    assert!(z.iter().any(|v| (0.1..2.0).contains(v)));
    // No temporary folders are left next to the sample.
    let leftovers: Vec<_> = std::fs::read_dir(tmp.path())
        .unwrap()
        .filter_map(|e| e.ok())
        .filter(|e| e.file_name().to_string_lossy().contains("partial"))
        .collect();
    assert!(leftovers.is_empty());
}

#[test]
fn same_seed_gives_identical_bytes_and_another_seed_other_noise() {
    let (dir, scene) = common::scene_file("noisy.toml", BASE);
    let out = |name: &str| dir.path().join(name);
    for (name, seed) in [("a", "5"), ("b", "5"), ("c", "6")] {
        let o = render(&scene, &out(name), &["--seed", seed]);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    }
    let read = |name: &str| std::fs::read(out(name).join("rgb.png")).unwrap();
    assert_eq!(
        read("a"),
        read("b"),
        "same seed must give identical PNG bytes"
    );
    assert_ne!(read("a"), read("c"));
    // The difference between seeds is noise: zero-mean, and about the size of the read noise
    // (σ = 0.02 linear ≈ 5 sRGB levels mid-grey; two independent draws differ by √2 of that).
    let decode = |name: &str| image::open(out(name).join("rgb.png")).unwrap().to_rgb8();
    let (a, c) = (decode("a"), decode("c"));
    let diffs: Vec<f64> = a
        .as_raw()
        .iter()
        .zip(c.as_raw())
        .map(|(x, y)| *x as f64 - *y as f64)
        .collect();
    let mean = diffs.iter().sum::<f64>() / diffs.len() as f64;
    let std = (diffs.iter().map(|d| (d - mean).powi(2)).sum::<f64>() / diffs.len() as f64).sqrt();
    assert!(mean.abs() < 1.0, "mean difference {mean}");
    assert!((2.0..20.0).contains(&std), "std of the difference {std}");
    // Ground truth does not depend on the seed.
    assert_eq!(
        std::fs::read(out("a").join("labels.png")).unwrap(),
        std::fs::read(out("c").join("labels.png")).unwrap()
    );
}

/// Each bad scene: (name, text, field or fragment that must be named, line).
fn bad_scenes() -> Vec<(&'static str, String, &'static str, usize)> {
    let edit = |from: &str, to: &str| BASE.replacen(from, to, 1);
    vec![
        (
            "unknown_key",
            edit("kind = \"mug\"", "kind = \"mug\"\ncolour = \"red\""),
            "container.colour",
            4,
        ),
        (
            "missing_camera",
            BASE[..BASE.find("[camera]").unwrap()].to_string(),
            "missing field `camera`",
            1,
        ),
        (
            "fill_above_rim",
            edit("fill_fraction = 0.5", "fill_height_m = 0.2"),
            "fill above the rim",
            7,
        ),
        (
            "ior_below_one",
            format!("{BASE}\n[container.glaze]\ncoat_ior = 0.9\n"),
            "container.glaze.coat_ior",
            15,
        ),
        (
            "negative_size",
            edit(
                "kind = \"mug\"",
                "kind = \"mug\"\nwall_thickness_m = -0.004",
            ),
            "container.wall_thickness_m",
            4,
        ),
        (
            "nan_size",
            edit("kind = \"mug\"", "kind = \"mug\"\nheight_m = nan"),
            "container.height_m",
            4,
        ),
        (
            "camera_in_wall",
            edit(
                "angle_from_vertical_deg = 30\ndistance_m = 0.3",
                "position_m = [0.040, 0.0, 0.05]\nlook_at_m = [0.0, 0.0, 0.0]",
            ),
            "inside the container wall",
            10,
        ),
        (
            "zero_resolution",
            format!("{BASE}\n[render]\nwidth_px = 0\n"),
            "render.width_px",
            15,
        ),
        (
            "unknown_liquid",
            edit("name = \"water\"", "name = \"lemonade\""),
            "liquid.name",
            6,
        ),
        (
            "both_fills",
            edit(
                "fill_fraction = 0.5",
                "fill_fraction = 0.5\nfill_height_m = 0.01",
            ),
            "not both",
            7,
        ),
        (
            "bad_kind",
            edit("kind = \"mug\"", "kind = \"cup\""),
            "unknown variant `cup`",
            3,
        ),
        ("not_toml", "[container\nkind = ".to_string(), "bad", 1),
    ]
}

#[test]
fn bad_scenes_are_refused_with_file_line_and_field_and_write_nothing() {
    let tmp = tempfile::tempdir().unwrap();
    let mut messages = Vec::new();
    for (name, text, needle, line) in bad_scenes() {
        let path = tmp.path().join(format!("{name}.toml"));
        std::fs::write(&path, &text).unwrap();
        let out = tmp.path().join(format!("out_{name}"));
        let o = render(&path, &out, &[]);
        let err = String::from_utf8_lossy(&o.stderr).to_string();
        assert!(!o.status.success(), "{name} was accepted");
        assert_eq!(o.status.code(), Some(1), "{name}: {err}");
        let located = format!("{name}.toml:{line}:");
        assert!(
            err.contains(&located),
            "{name}: expected `{located}` in: {err}"
        );
        if name != "not_toml" {
            assert!(
                err.contains(needle),
                "{name}: expected `{needle}` in: {err}"
            );
        }
        assert!(!err.contains("panicked"), "{name} panicked: {err}");
        assert!(!out.exists(), "{name} wrote output");
        messages.push(err);
    }
    // Every error is its own.
    let mut unique = messages.clone();
    unique.sort();
    unique.dedup();
    assert_eq!(unique.len(), messages.len());
    // Nothing but the scene files is left in the folder.
    let n = std::fs::read_dir(tmp.path()).unwrap().count();
    assert_eq!(n, bad_scenes().len());
}

#[test]
fn bad_command_line_values_are_refused() {
    let tmp = tempfile::tempdir().unwrap();
    let scene = common::root().join("scenes/mug_water.toml");
    let out = tmp.path().join("o");
    let o = render(&scene, &out, &["--spp", "0"]);
    assert!(!o.status.success());
    assert!(String::from_utf8_lossy(&o.stderr).contains("--spp"));
    let o = liquidsim()
        .args(["render"])
        .arg(&scene)
        .arg("--out")
        .arg(&out)
        .args(["--width", "0"])
        .output()
        .unwrap();
    assert!(!o.status.success());
    assert!(String::from_utf8_lossy(&o.stderr).contains("--width"));
    let o = liquidsim()
        .args(["render", "no/such/scene.toml", "--out"])
        .arg(&out)
        .output()
        .unwrap();
    assert!(!o.status.success());
    assert!(String::from_utf8_lossy(&o.stderr).contains("no/such/scene.toml"));
    assert!(!out.exists());
}

#[test]
fn output_does_not_depend_on_the_thread_count() {
    let (dir, scene) = common::scene_file("threads.toml", BASE);
    for (name, threads) in [("one", "1"), ("two", "2"), ("three", "3")] {
        let o = liquidsim()
            .env("RAYON_NUM_THREADS", threads)
            .arg("render")
            .arg(&scene)
            .arg("--out")
            .arg(dir.path().join(name))
            .args(["--width", "64", "--height", "48", "--spp", "3", "--quiet"])
            .output()
            .unwrap();
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    }
    let read = |n: &str, f: &str| std::fs::read(dir.path().join(n).join(f)).unwrap();
    for f in ["rgb.png", "depth_gt.exr", "labels.png"] {
        assert_eq!(read("one", f), read("two", f), "{f}");
        assert_eq!(read("one", f), read("three", f), "{f}");
    }
}

#[test]
fn bad_sensor_settings_are_refused_with_the_field_named() {
    let tmp = tempfile::tempdir().unwrap();
    // A pattern of the wrong size and one of the wrong type (colour).
    image::GrayImage::new(10, 10)
        .save(tmp.path().join("small.png"))
        .unwrap();
    image::RgbImage::new(800, 600)
        .save(tmp.path().join("colour.png"))
        .unwrap();
    let cases = [
        (
            "pattern_size",
            "pattern_png = \"small.png\"",
            "sensor.pattern_png",
            "10x10",
        ),
        (
            "pattern_type",
            "pattern_png = \"colour.png\"",
            "sensor.pattern_png",
            "grey",
        ),
        (
            "pattern_missing",
            "pattern_png = \"none.png\"",
            "sensor.pattern_png",
            "none.png",
        ),
        ("z_ref", "z_ref_m = 10.0", "sensor.z_ref_m", "range"),
        (
            "baseline",
            "baseline_m = 0.0",
            "sensor.baseline_m",
            "positive",
        ),
        ("fx", "ir_fx_px = -5.0", "sensor.ir_fx_px", "positive"),
        (
            "cx",
            "ir_cx_px = 1000.0",
            "sensor.ir_cx_px",
            "inside the image",
        ),
        ("window", "window_px = 8", "sensor.window_px", "odd"),
        (
            "speckle",
            "speckle_contrast = 0.6",
            "sensor.speckle_contrast",
            "Landau",
        ),
        (
            "profile",
            "profile = \"kinect_v9\"",
            "sensor.profile",
            "unknown variant",
        ),
        (
            "range",
            "min_range_m = 3.0\nmax_range_m = 2.0",
            "sensor.max_range_m",
            "exceed",
        ),
    ];
    for (name, line, field, fragment) in cases {
        let path = tmp.path().join(format!("{name}.toml"));
        std::fs::write(&path, format!("{BASE}\n[sensor]\n{line}\n")).unwrap();
        let out = tmp.path().join(format!("out_{name}"));
        let o = render(&path, &out, &[]);
        let err = String::from_utf8_lossy(&o.stderr).to_string();
        assert_eq!(o.status.code(), Some(1), "{name}: {err}");
        assert!(err.contains(field), "{name}: expected `{field}` in {err}");
        assert!(
            err.contains(fragment),
            "{name}: expected `{fragment}` in {err}"
        );
        assert!(err.contains(&format!("{name}.toml:")), "{name}: {err}");
        assert!(!out.exists(), "{name} wrote output");
    }
}

#[test]
fn a_sensor_scene_writes_every_per_sample_file() {
    let tmp = tempfile::tempdir().unwrap();
    let scene = common::root().join("scenes/kinect_mug_water.toml");
    let out = tmp.path().join("k");
    let o = render(&scene, &out, &["--cloud"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let meta: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("meta.json")).unwrap()).unwrap();
    for (f, cam) in [
        ("rgb.png", "rgb"),
        ("rgb_depth_gt.exr", "rgb"),
        ("rgb_labels.png", "rgb"),
        ("ir.png", "ir"),
        ("depth.exr", "ir"),
        ("depth_mm.png", "ir"),
        ("depth_gt.exr", "ir"),
        ("labels.png", "ir"),
        ("cloud.ply", "ir"),
    ] {
        assert!(out.join(f).is_file(), "{f} missing");
        assert_eq!(meta["files"][f], cam, "{f}");
    }
    assert_eq!(meta["depth"]["mode"], "block_matching");
    assert_eq!(meta["depth"]["baseline_m"], 0.075);
    assert_eq!(meta["depth"]["disparity_step_px"], 0.125);
    assert_eq!(meta["depth"]["speckle_contrast"], 0.25);
    assert_eq!(meta["cameras"]["ir"]["width"], 640);
    assert!(meta["cameras"]["projector"]["pattern"]["seed"].is_u64());
    // The projector sits 75 mm along the IR camera's x axis (row-major T_world_camera).
    let t = |c: &str, i: usize| meta["cameras"][c]["T_world_camera"][i].as_f64().unwrap();
    let dx = [
        t("projector", 3) - t("ir", 3),
        t("projector", 7) - t("ir", 7),
        t("projector", 11) - t("ir", 11),
    ];
    let x_axis = [t("ir", 0), t("ir", 4), t("ir", 8)];
    let along: f64 = dx.iter().zip(&x_axis).map(|(a, b)| a * b).sum();
    assert!((along - 0.075).abs() < 1e-6, "{along}");
    // depth.exr and depth_mm.png agree to the millimetre; the IR image is 16-bit.
    let (w, h, z) = liquidsim::io::formats::read_depth_exr(&out.join("depth.exr")).unwrap();
    assert_eq!((w, h), (640, 480));
    let mm = image::open(out.join("depth_mm.png")).unwrap().to_luma16();
    for (a, b) in z.iter().zip(mm.pixels()) {
        assert!((a * 1000.0 - b.0[0] as f32).abs() <= 0.5 + 1e-3);
    }
    let valid = z.iter().filter(|v| **v > 0.0).count() as f32 / z.len() as f32;
    assert!(valid > 0.5, "{valid}");
    let ir = image::open(out.join("ir.png")).unwrap();
    assert_eq!(ir.color(), image::ColorType::L16);
    let ply = std::fs::read(out.join("cloud.ply")).unwrap();
    let header = String::from_utf8_lossy(&ply[..200]);
    let n: usize = header
        .lines()
        .find_map(|l| l.strip_prefix("element vertex "))
        .unwrap()
        .parse()
        .unwrap();
    assert_eq!(n, z.iter().filter(|v| **v > 0.0).count());
}

#[test]
fn backend_choice_is_honoured_and_recorded() {
    let tmp = tempfile::tempdir().unwrap();
    let scene = common::root().join("scenes/kinect_mug_water.toml");
    // `gpu` with no matching adapter: a clear error, exit 1, nothing written.
    let out = tmp.path().join("none");
    let o = liquidsim()
        .env("WGPU_ADAPTER_NAME", "no such adapter anywhere")
        .args(["render", "--quiet", "--backend", "gpu", "--out"])
        .arg(&out)
        .arg(&scene)
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(1), "{err}");
    assert!(
        err.contains("no GPU adapter found matching WGPU_ADAPTER_NAME"),
        "{err}"
    );
    assert!(!out.exists());
    // `auto` without one: a one-line notice, the CPU, and the record says so.
    let out = tmp.path().join("auto");
    let o = liquidsim()
        .env("WGPU_ADAPTER_NAME", "no such adapter anywhere")
        .args(["render", "--quiet", "--backend", "auto", "--out"])
        .arg(&out)
        .arg(&scene)
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "{err}");
    assert!(err.contains("rendering on the CPU"), "{err}");
    let meta: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("meta.json")).unwrap()).unwrap();
    assert_eq!(meta["backend"]["sensor"], "cpu");
    assert_eq!(meta["backend"]["rgb"], "cpu");
    assert!(meta["backend"]["adapter"].is_null());
    // A misspelt backend is refused by the parser.
    let o = liquidsim()
        .args(["render", "--backend", "cuda", "--out"])
        .arg(tmp.path().join("x"))
        .arg(&scene)
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("possible values: cpu, gpu, auto"));
}
