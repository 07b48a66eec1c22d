//! The estimators refuse broken recordings (issue 23, item 3): small recordings are rendered,
//! copies of their files are damaged, and each damage must end in an error that names the file
//! and the reason (a non-zero exit, nothing on stdout), never in a confident number. Where an
//! estimator can go on (a run of several views, a dataset), a broken view is a counted failure
//! with its reason.

use crate::common::{expect_ok, run_cli as liquidsim};
use liquidsim::estimate::viscosity::{
    models::RegressionSelection, surface_motion, LiquidClass, TrainingSignal, ViscosityModel,
};
use liquidsim::io::formats::{read_depth_exr, write_depth_exr};
use serde_json::Value;
use std::path::{Path, PathBuf};
use std::process::Output;

/// A pushed mug of milk, 12 depth frames of 64x48 (a 25° field of view; ideal triangulation:
/// quantised, no noise).
const SEQUENCE_SCENE: &str = r#"
[container]
kind = "mug"
[liquid]
name = "milk"
fill_fraction = 0.7
[camera]
angle_from_vertical_deg = 30
distance_m = 0.6
[sensor]
depth_mode = "ideal"
ir_spp = 1
ir_noise = false
ir_width_px = 64
ir_height_px = 48
ir_fx_px = 145
[render]
width_px = 64
height_px = 48
spp = 1
[slosh]
push = "robot"
distance_m = 0.005
duration_s = 0.3
"#;

/// One view of a mug of milk at 160x120 (ideal depth), enough for the cup fit.
const VIEW_SCENE: &str = r#"
[container]
kind = "mug"
[liquid]
name = "milk"
fill_fraction = 0.75
[camera]
angle_from_vertical_deg = 35
distance_m = 0.6
[sensor]
depth_mode = "ideal"
ir_spp = 1
ir_width_px = 160
ir_height_px = 120
[render]
width_px = 160
height_px = 120
spp = 1
"#;

const FRAMES: usize = 12;

fn render_sequence(dir: &Path) -> PathBuf {
    let scene = dir.join("seq.toml");
    std::fs::write(&scene, SEQUENCE_SCENE).unwrap();
    let out = dir.join("seq");
    let frames = FRAMES.to_string();
    expect_ok(&liquidsim(&[
        "sequence",
        scene.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--frames",
        &frames,
        "--outputs",
        "depth",
        "--backend",
        "cpu",
        "--quiet",
    ]));
    out
}

fn render_view(dir: &Path, name: &str) -> PathBuf {
    let scene = dir.join("view.toml");
    std::fs::write(&scene, VIEW_SCENE).unwrap();
    let out = dir.join(name);
    expect_ok(&liquidsim(&[
        "render",
        scene.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--backend",
        "cpu",
        "--quiet",
    ]));
    out
}

fn copy_dir(from: &Path, to: &Path) {
    std::fs::create_dir_all(to).unwrap();
    for e in std::fs::read_dir(from).unwrap() {
        let e = e.unwrap();
        if e.file_type().unwrap().is_dir() {
            copy_dir(&e.path(), &to.join(e.file_name()));
        } else {
            std::fs::copy(e.path(), to.join(e.file_name())).unwrap();
        }
    }
}

fn frame(seq: &Path, k: usize) -> PathBuf {
    seq.join(format!("frames/{k:05}"))
}

/// The error of a command that must fail: exit 1, nothing on stdout; its stderr.
fn refused(o: Output) -> String {
    let (out, err) = (
        String::from_utf8_lossy(&o.stdout).into_owned(),
        String::from_utf8_lossy(&o.stderr).into_owned(),
    );
    assert_eq!(o.status.code(), Some(1), "stdout: {out}\nstderr: {err}");
    assert!(out.is_empty(), "a refused command printed: {out}");
    err
}

fn estimate_fill(dir: &Path) -> Output {
    liquidsim(&["estimate", "fill", dir.to_str().unwrap(), "--json"])
}

fn read_json(p: &Path) -> Value {
    serde_json::from_str(&std::fs::read_to_string(p).unwrap()).unwrap()
}

fn write_json(p: &Path, v: &Value) {
    std::fs::write(p, serde_json::to_string_pretty(v).unwrap()).unwrap();
}

/// A viscosity model trained on synthetic σ[t] (700 frames: a push to a peak at frame 40, then a
/// decay at a rate per class over a settled floor with a deterministic ripple), enough for
/// `estimate viscosity` to load.
pub(crate) fn synthetic_model(path: &Path) -> ViscosityModel {
    let classes: Vec<LiquidClass> = [("thin", 1.0), ("medium", 10.0), ("thick", 100.0)]
        .iter()
        .map(|(n, v)| LiquidClass {
            name: n.to_string(),
            viscosity_cst: *v,
        })
        .collect();
    let signals: Vec<TrainingSignal> = (0..12)
        .map(|i| {
            let label = i % 3;
            let k = [0.01, 0.03, 0.09][label] * (1.0 + 0.05 * (i / 3) as f64);
            let sigma = (0..700)
                .map(|t| {
                    let floor = 0.01 * (1.0 + 0.2 * ((t * 7 + i) as f64).sin());
                    let push = if t < 20 {
                        0.0
                    } else if t < 40 {
                        (t - 20) as f64 / 20.0
                    } else {
                        (-k * (t - 40) as f64).exp()
                    };
                    floor + push * (1.0 + 0.1 * (0.4 * t as f64).sin())
                })
                .collect();
            TrainingSignal { sigma, label }
        })
        .collect();
    let (model, _) = ViscosityModel::train(
        &signals,
        classes,
        10,
        500,
        0.8,
        RegressionSelection::MinimumError,
    )
    .unwrap();
    std::fs::write(path, serde_json::to_string(&model).unwrap()).unwrap();
    model
}

#[test]
fn viscosity_refuses_frames_without_depth_and_names_them() {
    let tmp = tempfile::tempdir().unwrap();
    let seq = render_sequence(tmp.path());
    let model = tmp.path().join("model.json");
    synthetic_model(&model);
    // The recording as rendered passes every check (σ has one value per frame).
    let good = surface_motion(&seq, 2).unwrap();
    assert_eq!(good.sigma.len(), FRAMES);
    // Frames 4–11 lose all their depth (a covered lens): before, σ read 0 there, a still
    // surface, and the estimate went on.
    let bad = tmp.path().join("dropout");
    copy_dir(&seq, &bad);
    for k in 4..FRAMES {
        write_depth_exr(&frame(&bad, k).join("depth.exr"), 64, 48, &[0.0; 64 * 48]).unwrap();
    }
    let e = format!("{:#}", surface_motion(&bad, 2).unwrap_err());
    assert!(
        e.contains("8 of 12 frames have no depth over the liquid") && e.contains("frames 4–11"),
        "{e}"
    );
    let e = refused(liquidsim(&[
        "estimate",
        "viscosity",
        bad.to_str().unwrap(),
        "--model",
        model.to_str().unwrap(),
    ]));
    assert!(e.contains("frames 4–11") && e.contains("dropout"), "{e}");
    // One frame keeps a third of its readings (a partial dropout over the liquid).
    let part = tmp.path().join("partial");
    copy_dir(&seq, &part);
    let p = frame(&part, 6).join("depth.exr");
    let (w, h, mut z) = read_depth_exr(&p).unwrap();
    for (i, v) in z.iter_mut().enumerate() {
        if i % 3 != 0 {
            *v = 0.0;
        }
    }
    write_depth_exr(&p, w, h, &z).unwrap();
    let e = format!("{:#}", surface_motion(&part, 2).unwrap_err());
    assert!(
        e.contains("1 of 12 frames") && e.ends_with("frames 6"),
        "{e}"
    );
}

#[test]
fn depth_mm_png_must_be_16_bit_millimetres() {
    let tmp = tempfile::tempdir().unwrap();
    let seq = render_sequence(tmp.path());
    // Each frame as depth_mm.png instead of depth.exr: 16-bit millimetres pass, with the same
    // σ as the EXR frames within the 1 mm rounding (σ is a variance over C, in mm²: the rounding
    // adds at most (0.5 mm)² to it).
    let mm = tmp.path().join("mm16");
    copy_dir(&seq, &mm);
    let eight = tmp.path().join("mm8");
    copy_dir(&seq, &eight);
    for k in 0..FRAMES {
        let (w, h, z) = read_depth_exr(&frame(&seq, k).join("depth.exr")).unwrap();
        let px = |x: u32, y: u32| z[(y * w + x) as usize] * 1e3;
        let img16 = image::ImageBuffer::<image::Luma<u16>, Vec<u16>>::from_fn(w, h, |x, y| {
            image::Luma([px(x, y).round() as u16])
        });
        std::fs::remove_file(frame(&mm, k).join("depth.exr")).unwrap();
        img16.save(frame(&mm, k).join("depth_mm.png")).unwrap();
        // 8 bits: depth in centimetres, as a careless converter would store it.
        let img8 = image::GrayImage::from_fn(w, h, |x, y| image::Luma([(px(x, y) / 10.0) as u8]));
        std::fs::remove_file(frame(&eight, k).join("depth.exr")).unwrap();
        img8.save(frame(&eight, k).join("depth_mm.png")).unwrap();
    }
    let (a, b) = (
        surface_motion(&seq, 2).unwrap().sigma,
        surface_motion(&mm, 2).unwrap().sigma,
    );
    for (t, (x, y)) in a.iter().zip(&b).enumerate() {
        assert!((x - y).abs() <= 0.25 + 1e-6, "frame {t}: σ {x} vs {y} mm²");
    }
    let e = format!("{:#}", surface_motion(&eight, 2).unwrap_err());
    assert!(
        e.contains("depth_mm.png")
            && e.contains("must be 16-bit grayscale millimetres, but it is 8-bit grayscale"),
        "{e}"
    );
    // The same in a still view, where it used to end as "no dominant table plane".
    let v = render_view(tmp.path(), "v");
    let (w, h, z) = read_depth_exr(&v.join("depth.exr")).unwrap();
    std::fs::remove_file(v.join("depth.exr")).unwrap();
    image::GrayImage::from_fn(w, h, |x, y| {
        image::Luma([(z[(y * w + x) as usize] * 100.0) as u8])
    })
    .save(v.join("depth_mm.png"))
    .unwrap();
    let e = refused(estimate_fill(&v));
    assert!(
        e.contains("depth_mm.png") && e.contains("8-bit grayscale") && !e.contains("table plane"),
        "{e}"
    );
    // 16-bit, but metres where millimetres belong (0.6 m stored as 1): the sensor's range
    // 0.5–4 m tells the unit.
    let v2 = render_view(tmp.path(), "v2");
    std::fs::remove_file(v2.join("depth.exr")).unwrap();
    image::ImageBuffer::<image::Luma<u16>, Vec<u16>>::from_fn(w, h, |x, y| {
        image::Luma([z[(y * w + x) as usize].round() as u16])
    })
    .save(v2.join("depth_mm.png"))
    .unwrap();
    let e = refused(estimate_fill(&v2));
    assert!(
        e.contains("depth_mm.png") && e.contains("outside the sensor's range 0.5–4 m"),
        "{e}"
    );
}

#[test]
fn a_gap_in_the_frames_names_the_first_missing_frame() {
    let tmp = tempfile::tempdir().unwrap();
    let seq = render_sequence(tmp.path());
    let gap = tmp.path().join("gap");
    copy_dir(&seq, &gap);
    std::fs::remove_dir_all(frame(&gap, 5)).unwrap();
    std::fs::remove_dir_all(frame(&gap, 7)).unwrap();
    let e = format!("{:#}", surface_motion(&gap, 2).unwrap_err());
    assert!(
        e.contains("gap/frames/00005") && e.contains("frame 5 is missing"),
        "{e}"
    );
    // The last frame gone: sequence.json's frame count tells.
    let tail = tmp.path().join("tail");
    copy_dir(&seq, &tail);
    std::fs::remove_dir_all(frame(&tail, FRAMES - 1)).unwrap();
    let e = format!("{:#}", surface_motion(&tail, 2).unwrap_err());
    assert!(
        e.contains("frame 11 is missing") && e.contains("sequence.json says 12 frames"),
        "{e}"
    );
    // A stray folder among the frames is not skipped either.
    let stray = tmp.path().join("stray");
    copy_dir(&seq, &stray);
    std::fs::create_dir(stray.join("frames/notes")).unwrap();
    let e = format!("{:#}", surface_motion(&stray, 2).unwrap_err());
    assert!(
        e.contains("frames/notes") && e.contains("not a frame number"),
        "{e}"
    );
    // A frame whose camera differs from the first's.
    let cam = tmp.path().join("cam");
    copy_dir(&seq, &cam);
    let m = frame(&cam, 3).join("meta.json");
    let mut meta = read_json(&m);
    meta["cameras"]["ir"]["fx"] = 600.0.into();
    write_json(&m, &meta);
    let e = format!("{:#}", surface_motion(&cam, 2).unwrap_err());
    assert!(
        e.contains("frames/00003/meta.json") && e.contains("differs from the first frame's"),
        "{e}"
    );
}

#[test]
fn degenerate_poses_and_intrinsics_are_refused() {
    let tmp = tempfile::tempdir().unwrap();
    let good = render_view(tmp.path(), "good");
    // The view as rendered gives a fill level.
    let est: Value = serde_json::from_str(&expect_ok(&estimate_fill(&good))).unwrap();
    assert!(est["estimate"]["rgb_depth_m"].as_f64().unwrap() > 0.02);
    let identity: Vec<f64> = vec![
        1., 0., 0., 0., 0., 1., 0., 0., 0., 0., 1., 0., 0., 0., 0., 1.,
    ];
    let mut scaled = identity.clone();
    scaled[0] = 2.0;
    let mut mirrored = identity.clone();
    mirrored[10] = -1.0;
    let cases: Vec<(&str, &str, Value, &[&str])> = vec![
        // Before: an all-zero pose answered 0.0 mm.
        (
            "ir",
            "T_world_camera",
            Value::from(vec![0.0; 16]),
            &["cameras.ir.T_world_camera", "last row must be 0 0 0 1"],
        ),
        (
            "rgb",
            "T_world_camera",
            Value::from(scaled),
            &["cameras.rgb.T_world_camera", "not orthonormal"],
        ),
        (
            "ir",
            "T_world_camera",
            Value::from(mirrored),
            &["cameras.ir.T_world_camera", "det -1.0000"],
        ),
        (
            "ir",
            "T_world_camera",
            Value::from(vec![1.0; 15]),
            &["must be 16 numbers"],
        ),
        ("ir", "fx", Value::from(-580.0), &["cameras.ir.fx = -580"]),
        (
            "rgb",
            "fy",
            Value::from(1e-6),
            &["cameras.rgb.fy", "field of view"],
        ),
        (
            "ir",
            "cx",
            Value::from(1e4),
            &["cameras.ir.cx = 10000", "principal point"],
        ),
        (
            "ir",
            "fx",
            Value::from(1e300),
            &["cameras.ir.fx", "not a finite f32"],
        ),
        (
            "ir",
            "width",
            Value::from(1e9),
            &["cameras.ir.width", "whole number of pixels"],
        ),
        (
            "ir",
            "height",
            Value::from(120.5),
            &["cameras.ir.height", "whole number"],
        ),
        (
            "rgb",
            "width",
            Value::from(161),
            &["rgb.png", "160x120", "cameras.rgb says 161x120"],
        ),
    ];
    for (k, (camera, field, value, says)) in cases.into_iter().enumerate() {
        let v = tmp.path().join(format!("case{k}"));
        copy_dir(&good, &v);
        let m = v.join("meta.json");
        let mut meta = read_json(&m);
        meta["cameras"][camera][field] = value;
        write_json(&m, &meta);
        let e = refused(estimate_fill(&v));
        for s in says {
            assert!(e.contains(s), "{camera}.{field}: {e}");
        }
        assert!(e.contains("meta.json") || e.contains("rgb.png"), "{e}");
    }
}

/// A PNG header claiming `w`x`h` 8-bit RGB, and an empty first data chunk.
fn png_header_only(w: u32, h: u32) -> Vec<u8> {
    fn crc32(bytes: &[u8]) -> u32 {
        let mut c = 0xFFFF_FFFFu32;
        for &b in bytes {
            c ^= b as u32;
            for _ in 0..8 {
                c = if c & 1 != 0 {
                    0xEDB8_8320 ^ (c >> 1)
                } else {
                    c >> 1
                };
            }
        }
        !c
    }
    let mut ihdr = b"IHDR".to_vec();
    ihdr.extend(w.to_be_bytes());
    ihdr.extend(h.to_be_bytes());
    ihdr.extend([8, 2, 0, 0, 0]);
    let mut png = b"\x89PNG\r\n\x1a\n".to_vec();
    png.extend(13u32.to_be_bytes());
    png.extend(&ihdr);
    png.extend(crc32(&ihdr).to_be_bytes());
    png.extend(0u32.to_be_bytes());
    png.extend(b"IDAT");
    png.extend(crc32(b"IDAT").to_be_bytes());
    png
}

#[test]
fn corrupt_files_surface_their_reading_error() {
    let tmp = tempfile::tempdir().unwrap();
    let good = render_view(tmp.path(), "good");
    let rgb = std::fs::read(good.join("rgb.png")).unwrap();
    let exr = std::fs::read(good.join("depth.exr")).unwrap();
    let (w, h, z) = read_depth_exr(&good.join("depth.exr")).unwrap();
    let rgb16 = tmp.path().join("rgb16.png");
    image::ImageBuffer::<image::Rgb<u16>, Vec<u16>>::new(w, h)
        .save(&rgb16)
        .unwrap();
    let small = tmp.path().join("small.exr");
    write_depth_exr(&small, w - 1, h, &z[..((w - 1) * h) as usize]).unwrap();
    let cases: Vec<(&str, Vec<u8>, &[&str])> = vec![
        (
            "rgb.png",
            rgb[..rgb.len() / 2].to_vec(),
            &["rgb.png", "damaged PNG"],
        ),
        ("rgb.png", b"garbage, not an image".to_vec(), &["rgb.png"]),
        (
            "rgb.png",
            std::fs::read(&rgb16).unwrap(),
            &["rgb.png", "8-bit RGB or RGBA", "16-bit RGB"],
        ),
        // A header that claims 60000x60000 pixels: refused on its size, before any allocation.
        (
            "rgb.png",
            png_header_only(60_000, 60_000),
            &["rgb.png", "60000x60000", "cameras.rgb says 160x120"],
        ),
        (
            "depth.exr",
            exr[..exr.len() * 2 / 3].to_vec(),
            &["depth.exr", "damaged EXR"],
        ),
        (
            "depth.exr",
            exr[..40].to_vec(),
            &["depth.exr", "not a readable EXR"],
        ),
        (
            "depth.exr",
            b"garbage".to_vec(),
            &["depth.exr", "not a readable EXR"],
        ),
        (
            "depth.exr",
            std::fs::read(&small).unwrap(),
            &["depth.exr", "159x120", "cameras.ir says 160x120"],
        ),
        (
            "meta.json",
            b"{\"cameras\": ".to_vec(),
            &["meta.json", "not valid JSON"],
        ),
    ];
    for (k, (file, bytes, says)) in cases.into_iter().enumerate() {
        let v = tmp.path().join(format!("case{k}"));
        copy_dir(&good, &v);
        std::fs::write(v.join(file), bytes).unwrap();
        let e = refused(estimate_fill(&v));
        for s in says {
            assert!(e.contains(s), "case {k} ({file}): {e}");
        }
        // Before, every one of them ended as "the cup was not found".
        assert!(!e.contains("cup was not found"), "case {k}: {e}");
    }
    // Every truncation of depth.exr is an error naming it, never a panic (stride 37 bytes).
    let cam = liquidsim::estimate::sensor_files::Pinhole {
        width: w,
        height: h,
        fx: 580.0,
        fy: 580.0,
        cx: 79.5,
        cy: 59.5,
    };
    let cut = tmp.path().join("cut");
    std::fs::create_dir(&cut).unwrap();
    for n in (0..exr.len()).step_by(37) {
        std::fs::write(cut.join("depth.exr"), &exr[..n]).unwrap();
        let e = liquidsim::estimate::sensor_files::read_depth(&cut, &cam, [0.5, 4.0]);
        let e = format!("{:#}", e.expect_err("a truncated EXR read"));
        assert!(e.contains("cut/depth.exr"), "{n} bytes: {e}");
    }
    // A run of two views, one broken: the other gives the estimate, the broken one is counted
    // and named.
    let run = tmp.path().join("run");
    copy_dir(&good, &run.join("000000"));
    copy_dir(&good, &run.join("000001"));
    std::fs::write(run.join("000001/depth.exr"), b"garbage").unwrap();
    let o = estimate_fill(&run);
    let est: Value = serde_json::from_str(&expect_ok(&o)).unwrap();
    assert_eq!(est["estimate"]["views"], 1);
    let failed = est["failed_views"].as_array().unwrap();
    assert_eq!(failed.len(), 1);
    let why = failed[0]["error"].as_str().unwrap();
    assert!(
        why.contains("000001/depth.exr") && why.contains("not a readable EXR"),
        "{why}"
    );
    // Both broken: an error that says why each failed.
    std::fs::write(run.join("000000/rgb.png"), b"garbage").unwrap();
    let e = refused(estimate_fill(&run));
    assert!(
        e.contains("2 of 2 views failed")
            && e.contains("000000/rgb.png")
            && e.contains("000001/depth.exr"),
        "{e}"
    );
}

#[test]
fn implausible_model_parameters_are_refused_on_load() {
    let tmp = tempfile::tempdir().unwrap();
    // Viscosity.
    let path = tmp.path().join("model.json");
    let model = synthetic_model(&path);
    let loaded = ViscosityModel::load(&path).unwrap();
    assert_eq!(
        (loaded.window, loaded.n_raw, &loaded.classes),
        (model.window, model.n_raw, &model.classes)
    );
    let good = read_json(&path);
    let cases: Vec<(&str, Value, &str)> = vec![
        ("theta_sigma", Value::from(-1.0), "theta_sigma = -1 mm²"),
        (
            "window",
            Value::from(1_000_000_000u64),
            "window = 1000000000 frames",
        ),
        ("window", Value::from(1), "window = 1 frames"),
        ("n_raw", Value::from(4), "n_raw = 4 frames"),
        ("trigger_rho", Value::from(1.5), "trigger_rho"),
    ];
    for (field, value, says) in cases {
        let mut m = good.clone();
        m[field] = value;
        write_json(&path, &m);
        let e = format!("{:#}", ViscosityModel::load(&path).unwrap_err());
        assert!(e.contains("model.json") && e.contains(says), "{field}: {e}");
    }
    let mut m = good.clone();
    m["classes"][1]["viscosity_cst"] = Value::from(-3.0);
    write_json(&path, &m);
    let e = format!("{:#}", ViscosityModel::load(&path).unwrap_err());
    assert!(e.contains("classes[1]"), "{e}");
    let mut m = good.clone();
    m["regression"]["coefficients"] = Value::from(vec![1.0; 2]);
    write_json(&path, &m);
    let e = format!("{:#}", ViscosityModel::load(&path).unwrap_err());
    assert!(e.contains("regression: "), "{e}");
    let mut m = good.clone();
    m["theta_sigma"] = Value::from(-1.0);
    write_json(&path, &m);
    let seq = tmp.path().join("nowhere");
    let e = refused(liquidsim(&[
        "estimate",
        "viscosity",
        seq.to_str().unwrap(),
        "--model",
        path.to_str().unwrap(),
    ]));
    assert!(e.contains("model.json") && e.contains("theta_sigma"), "{e}");

    // Fill level: the untrained defaults pass; each field out of range names itself.
    let fill = tmp.path().join("fill.json");
    let defaults = serde_json::to_value(liquidsim::estimate::fill::FillModel::default()).unwrap();
    write_json(&fill, &defaults);
    liquidsim::estimate::fill::FillModel::load(&fill).unwrap();
    let set = |pointer: &str, v: Value| {
        let mut m = defaults.clone();
        *m.pointer_mut(pointer).unwrap() = v;
        m
    };
    for (pointer, value, says) in [
        (
            "/height_step_m",
            Value::from(1e-12),
            "height_step_m = 0.000000000001 m",
        ),
        (
            "/bottom_thickness_m",
            Value::from(5.0),
            "bottom_thickness_m = 5 m",
        ),
        (
            "/depth/noise/sigma_r_m",
            Value::from(-0.002),
            "depth.noise.sigma_r_m",
        ),
        ("/depth/p_clear", Value::from(2.0), "depth.p_clear = 2"),
        (
            "/depth/n_range",
            Value::from(vec![1.3, 30.0]),
            "depth.n_range",
        ),
        (
            "/depth/n_nodes",
            Value::from(1_000_000_000u64),
            "depth.n_nodes",
        ),
        (
            "/edge/components/0/sigma_m",
            Value::from(0.0),
            "edge.components[0].sigma_m",
        ),
        (
            "/edge/components/0/weight",
            Value::from(0.5),
            "weights sum to 0.5",
        ),
    ] {
        write_json(&fill, &set(pointer, value));
        let e = refused(liquidsim(&[
            "estimate",
            "fill",
            tmp.path().to_str().unwrap(),
            "--model",
            fill.to_str().unwrap(),
        ]));
        assert!(
            e.contains("fill.json") && e.contains(says),
            "{pointer}: {e}"
        );
    }
}

#[test]
fn eval_fill_counts_a_broken_run_with_its_reason() {
    let tmp = tempfile::tempdir().unwrap();
    let sweep = tmp.path().join("s.toml");
    std::fs::write(
        &sweep,
        r#"[sweep]
name = "hostile"
seed = 3

[axes]
containers = [{ kind = "mug" }]
liquids = ["milk"]
fill_fractions = [0.75]
runs = 3
views_per_run = 3

[path]
angle_from_vertical_deg = [25.0, 45.0]
distance_m = [0.6, 0.6]
azimuth_deg = [-90.0, -90.0]

[base]
sensor = { profile = "kinect_v1", depth_mode = "ideal", ir_spp = 1, ir_width_px = 160, ir_height_px = 120 }
render = { width_px = 160, height_px = 120, spp = 1 }
"#,
    )
    .unwrap();
    let data = tmp.path().join("data");
    expect_ok(&liquidsim(&[
        "dataset",
        sweep.to_str().unwrap(),
        "--out",
        data.to_str().unwrap(),
        "--backend",
        "cpu",
        "--quiet",
    ]));
    // Every view of run 2 loses its depth file's contents.
    let manifest = std::fs::read_to_string(data.join("manifest.jsonl")).unwrap();
    let mut broken = 0;
    for line in manifest.lines() {
        let v: Value = serde_json::from_str(line).unwrap();
        if v["run"] == 2 {
            std::fs::write(
                data.join(v["path"].as_str().unwrap()).join("depth.exr"),
                b"garbage",
            )
            .unwrap();
            broken += 1;
        }
    }
    assert_eq!(broken, 3);
    let out = tmp.path().join("report");
    // Before, a run whose every view failed panicked here (the median of no views).
    expect_ok(&liquidsim(&[
        "eval",
        "fill",
        data.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--quiet",
    ]));
    let report = read_json(&out.join("report.json"));
    let runs = report["runs"].as_array().unwrap();
    assert_eq!(runs.len(), 3);
    let bad = runs.iter().find(|r| r["truth"]["run"] == 2).unwrap();
    let why = bad["estimate"]["Err"].as_str().unwrap();
    assert!(
        why.contains("3 of 3 views failed") && why.contains("depth.exr: not a readable EXR"),
        "{why}"
    );
    assert_eq!(bad["failed_views"].as_array().unwrap().len(), 3);
    for r in runs.iter().filter(|r| r["truth"]["run"] != 2) {
        assert!(
            r["estimate"]["Ok"]["rgb_depth_m"].as_f64().unwrap() > 0.02,
            "{r}"
        );
    }
    // The model eval trained passes the parameter checks of `estimate fill --model`.
    let est: Value = serde_json::from_str(&expect_ok(&liquidsim(&[
        "estimate",
        "fill",
        data.to_str().unwrap(),
        "--run",
        "0",
        "--model",
        out.join("model.json").to_str().unwrap(),
        "--json",
    ])))
    .unwrap();
    assert!(
        est["estimate"]["rgb_depth_m"].as_f64().unwrap() > 0.02,
        "{est}"
    );
}
