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

/// A world's triangles as comparable keys: corners, attributes, shading normals and clear
/// bands, bit for bit, sorted (the two builds order them differently).
fn triangle_keys(w: &liquidsim::world::World) -> Vec<Vec<u32>> {
    let mut keys: Vec<Vec<u32>> = (0..w.triangle_count())
        .map(|i| {
            let t = &w.triangles[i];
            let info = w.tri_info[i];
            let mut key: Vec<u32> = [t.v0, t.v1, t.v2]
                .iter()
                .flat_map(|v| v.to_array().map(f32::to_bits))
                .collect();
            key.extend([
                info.material,
                info.label,
                info.front_medium,
                info.back_medium,
                w.clear_bands[i] as u32,
            ]);
            key.extend(w.tri_normals[i].n.iter().flatten().map(|c| c.to_bits()));
            key.extend(w.geo_normals[i].to_array().map(f32::to_bits));
            key
        })
        .collect();
    keys.sort();
    keys
}

#[test]
fn each_frame_split_only_in_the_waterline_band_is_the_frame_split_whole() {
    use liquidsim::pipeline::sequence::{plan_sequence, waterline_band, SequenceOptions};
    use liquidsim::records::sequence::SequenceOutputs;
    // The benchmark's hand push of milk: the surface rises and falls by millimetres while the
    // container slides 5 mm.
    let path = common::root().join("scenes/slosh_bench_qvga.toml");
    let scene = common::load(&path, 64, 48, 1);
    let opts = SequenceOptions {
        frames: 420,
        fps: 30.0,
        outputs: SequenceOutputs::Depth,
    };
    let plan = plan_sequence(&scene, &path, &opts).unwrap();
    let band = waterline_band(&scene, &plan).unwrap();
    let container = scene.container.mesh.triangle_count();
    assert_eq!(
        band.band_triangle_count() + band.outside_triangle_count(),
        container
    );
    // Most of the container is built once: the band is a ring or two of the walls.
    assert!(
        band.band_triangle_count() * 4 < container,
        "{} of {container} triangles in the band",
        band.band_triangle_count()
    );
    let eye = glam::Vec3::new(0.3, -0.1, 0.5);
    let mut hits = 0;
    // The push and the first sloshing (every third frame), then consecutive frames of the
    // decaying wave, whose waterline stays between two rings of wall vertices.
    let frames = (0..40).step_by(3).chain(400..420);
    for k in frames {
        let (time, amps): (f64, Vec<f64>) = (
            plan.times[k],
            plan.amplitudes.iter().map(|a| a[k]).collect(),
        );
        let offset = plan.plan.offset_at(time);
        let surface = plan.plan.surface(&amps, offset);
        assert!(band.holds(&surface), "frame {k} leaves the band");
        let whole = scene.world_at(&surface, offset).unwrap();
        let banded = band.world_at(&scene, &surface, offset).unwrap();
        assert_eq!(triangle_keys(&whole), triangle_keys(&banded), "frame {k}");
        // Rays from above into the cup meet the same surface at the same distance, and
        // shadow rays towards the eye are blocked alike.
        for i in 0..24 {
            for j in 0..24 {
                let target = glam::Vec3::new(
                    offset.x - 0.05 + 0.1 * i as f32 / 23.0,
                    offset.y - 0.05 + 0.1 * j as f32 / 23.0,
                    0.04,
                );
                let dir = (target - eye).normalize();
                let a = whole.intersect(eye, dir, 10.0);
                let b = banded.intersect(eye, dir, 10.0);
                match (a, b) {
                    (Some(a), Some(b)) => {
                        hits += 1;
                        assert_eq!(a.t.to_bits(), b.t.to_bits(), "frame {k} ray {i},{j}");
                        assert_eq!(a.normal, b.normal);
                        assert_eq!(whole.tri_info[a.prim], banded.tri_info[b.prim]);
                        let back = liquidsim::trace::bvh::ray(
                            (a.point + a.normal * 1e-5).into(),
                            (-dir).into(),
                            0.0,
                            10.0,
                        );
                        assert_eq!(
                            whole.any_hit(back).is_some(),
                            banded.any_hit(back).is_some()
                        );
                    }
                    (None, None) => {}
                    _ => panic!("frame {k} ray {i},{j}: a hit in one world only"),
                }
            }
        }
    }
    assert!(hits > 34 * 24 * 24 / 2, "{hits} hits");
    // The waterline crossed no wall vertex in the last frames: their band was refitted, not
    // built, and still gave the same hits.
    assert!(band.refitted_frames() >= 3, "{}", band.refitted_frames());
}
