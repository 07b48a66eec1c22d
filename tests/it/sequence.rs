//! `liquidsim sequence`: a pushed liquid rendered frame by frame with its modal truth; bad
//! `[slosh]` tables and pushes that would spill are refused before anything is written.

use crate::common;

use std::process::Command;

fn liquidsim() -> Command {
    Command::new(env!("CARGO_BIN_EXE_liquidsim"))
}

const SCENE: &str = r#"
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
[render]
width_px = 48
height_px = 36
spp = 1
[slosh]
push = "robot"
distance_m = 0.005
duration_s = 0.3
"#;

fn run(scene: &str, frames: &str) -> (std::process::Output, tempfile::TempDir) {
    let (dir, path) = common::scene_file("s.toml", scene);
    let o = liquidsim()
        .arg("sequence")
        .arg(&path)
        .arg("--out")
        .arg(dir.path().join("out"))
        .args(["--frames", frames, "--quiet"])
        .output()
        .unwrap();
    (o, dir)
}

#[test]
fn a_pushed_liquid_is_rendered_frame_by_frame_with_its_truth() {
    let (o, dir) = run(SCENE, "8");
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let out = dir.path().join("out");
    let seq: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("sequence.json")).unwrap()).unwrap();
    let frames = seq["per_frame"].as_array().unwrap();
    assert_eq!(frames.len(), 8);
    assert_eq!(seq["oscillates"], true);
    // At rest before the push; moving after it; the container has moved part of the way.
    assert_eq!(frames[0]["surface_variance_m2"], 0.0);
    assert!(frames[6]["surface_variance_m2"].as_f64().unwrap() > 1e-9);
    let moved = frames[6]["container_displacement_m"].as_f64().unwrap();
    assert!(moved > 0.0 && moved < 0.005 + 1e-9);
    // The fundamental of a mug this size rings at about 3.5 Hz (a 3.6 cm surface radius).
    let f = seq["modes"][0]["frequency_hz"].as_f64().unwrap();
    assert!((3.0..4.0).contains(&f), "{f}");
    // The sensor sees the surface move: depth over the liquid differs between frames 0 and 6.
    let read = |k: usize| {
        liquidsim::io::formats::read_depth_exr(&out.join(format!("frames/{k:05}/depth_gt.exr")))
            .unwrap()
            .2
    };
    let labels = image::open(out.join("frames/00000/labels.png"))
        .unwrap()
        .to_luma8();
    let (a, b) = (read(0), read(6));
    let changed = labels
        .pixels()
        .zip(a.iter().zip(&b))
        .filter(|(l, (za, zb))| l.0[0] == 5 && (*za - *zb).abs() > 1e-5)
        .count();
    assert!(changed > 100, "{changed} liquid pixels changed");
    // The container itself moves with the push: the rim's centroid in the IR image shifts along
    // +u (the push is along world +x, the camera's right) by about f · displacement / distance.
    let rim_u = |k: usize| {
        let l = image::open(out.join(format!("frames/{k:05}/labels.png")))
            .unwrap()
            .to_luma8();
        let (mut sum, mut n) = (0.0, 0.0);
        for (u, _, p) in l.enumerate_pixels() {
            if p.0[0] == 6 {
                sum += u as f64;
                n += 1.0;
            }
        }
        sum / n
    };
    let moved7 = frames[7]["container_displacement_m"].as_f64().unwrap();
    let expect = 580.0 * moved7 / 0.6;
    let shift = rim_u(7) - rim_u(0);
    assert!(
        (shift / expect - 1.0).abs() < 0.35,
        "rim moved {shift} px, expected about {expect}"
    );
}

#[test]
fn bad_slosh_tables_and_spilling_pushes_are_refused() {
    for (edit, expect) in [
        ("duration_s = 0.3", "duration_s = 0.3\nmodes = 0"),
        ("duration_s = 0.3", "duration_s = 0.3\nwobble = 1"),
        ("distance_m = 0.005", "distance_m = 0.08"),
        ("duration_s = 0.3", "duration_s = -1.0"),
    ]
    .iter()
    .map(|(a, b)| (common::edit(SCENE, a, b), *b))
    {
        let (o, dir) = run(&edit, "30");
        let err = String::from_utf8_lossy(&o.stderr).to_string();
        assert_eq!(o.status.code(), Some(1), "{expect}: {err}");
        let named = if expect.contains("modes") {
            "slosh.modes"
        } else if expect.contains("wobble") {
            "wobble"
        } else if expect.contains("0.08") {
            "would spill"
        } else {
            "slosh.duration_s"
        };
        assert!(
            err.contains(named) || err.contains("linear model"),
            "{expect}: {err}"
        );
        assert!(!dir.path().join("out").exists(), "{expect}: wrote output");
    }
}

#[test]
fn depth_only_frames_hold_the_same_depth_as_full_frames() {
    let (dir, path) = common::scene_file("s.toml", SCENE);
    let render = |name: &str, outputs: &str| {
        let o = liquidsim()
            .arg("sequence")
            .arg(&path)
            .arg("--out")
            .arg(dir.path().join(name))
            .args(["--frames", "5", "--outputs", outputs, "--quiet"])
            .output()
            .unwrap();
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        dir.path().join(name)
    };
    let (full, depth) = (render("full", "all"), render("depth", "depth"));
    let mut names: Vec<String> = std::fs::read_dir(depth.join("frames/00004"))
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    names.sort();
    assert_eq!(names, ["depth.exr", "meta.json"]);
    // The same seed and frame give the same sensor depth whether or not RGB and IR are written.
    for k in [0, 4] {
        let read = |d: &std::path::Path| {
            liquidsim::io::formats::read_depth_exr(&d.join(format!("frames/{k:05}/depth.exr")))
                .unwrap()
                .2
        };
        let (a, b) = (read(&full), read(&depth));
        assert_eq!(a, b, "frame {k}");
        assert!(a.iter().filter(|z| **z > 0.0).count() > a.len() / 2);
    }
    let seq: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(depth.join("sequence.json")).unwrap())
            .unwrap();
    assert_eq!(seq["outputs"], "depth");
    assert_eq!(seq["viscosity_cst"].as_f64(), Some(3.0));
    // Nothing but the committed folders is left behind.
    let left: Vec<String> = std::fs::read_dir(dir.path())
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|n| n.starts_with('.'))
        .collect();
    assert!(left.is_empty(), "{left:?}");
}

#[test]
fn a_depth_only_sequence_needs_a_sensor() {
    let no_sensor = common::edit(
        SCENE,
        "[sensor]\ndepth_mode = \"ideal\"\nir_spp = 1\nir_noise = false\n",
        "",
    );
    let (dir, path) = common::scene_file("s.toml", &no_sensor);
    let o = liquidsim()
        .arg("sequence")
        .arg(&path)
        .arg("--out")
        .arg(dir.path().join("out"))
        .args(["--frames", "3", "--outputs", "depth", "--quiet"])
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(1), "{err}");
    assert!(err.contains("[sensor]"), "{err}");
    assert!(!dir.path().join("out").exists());
}
