//! `liquidsim dataset`: shards merged equal one run byte for byte, an interrupted run resumes to
//! the same bytes, bad sweeps and arguments are refused with the file and field named, and
//! `inspect` finds damage.

use crate::common;

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn liquidsim() -> Command {
    Command::new(env!("CARGO_BIN_EXE_liquidsim"))
}

fn dataset(sweep: &Path, out: &Path, extra: &[&str]) -> Output {
    liquidsim()
        .arg("dataset")
        .arg(sweep)
        .arg("--out")
        .arg(out)
        .args(["--backend", "cpu", "--quiet"])
        .args(extra)
        .output()
        .unwrap()
}

/// Every file under `dir` (relative path → bytes).
fn tree(dir: &Path) -> BTreeMap<PathBuf, Vec<u8>> {
    fn walk(root: &Path, dir: &Path, out: &mut BTreeMap<PathBuf, Vec<u8>>) {
        for e in std::fs::read_dir(dir).unwrap() {
            let p = e.unwrap().path();
            if p.is_dir() {
                walk(root, &p, out);
            } else {
                out.insert(
                    p.strip_prefix(root).unwrap().to_path_buf(),
                    std::fs::read(&p).unwrap(),
                );
            }
        }
    }
    let mut out = BTreeMap::new();
    walk(dir, dir, &mut out);
    out
}

fn assert_same_tree(a: &Path, b: &Path) {
    let (ta, tb) = (tree(a), tree(b));
    assert_eq!(
        ta.keys().collect::<Vec<_>>(),
        tb.keys().collect::<Vec<_>>(),
        "file lists differ"
    );
    for (k, v) in &ta {
        assert!(v == &tb[k], "{} differs", k.display());
    }
}

fn ok(o: &Output) {
    assert!(
        o.status.success(),
        "{}\n{}",
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    );
}

#[test]
fn two_shards_merged_equal_one_run_byte_for_byte() {
    let tmp = tempfile::tempdir().unwrap();
    let sweep = common::root().join("scenes/sweeps/quick.toml");
    let whole = tmp.path().join("whole");
    let start = std::time::Instant::now();
    ok(&dataset(&sweep, &whole, &[]));
    eprintln!("quick.toml: {:.1} s", start.elapsed().as_secs_f64());
    let (a, b) = (tmp.path().join("a"), tmp.path().join("b"));
    ok(&dataset(&sweep, &a, &["--shard", "0/2"]));
    ok(&dataset(&sweep, &b, &["--shard", "1/2"]));
    assert!(a.join("manifest.shard-0-of-2.jsonl").is_file());
    let o = liquidsim()
        .args(["dataset", "merge"])
        .arg(&a)
        .arg(&b)
        .output()
        .unwrap();
    ok(&o);
    assert!(String::from_utf8_lossy(&o.stdout).contains("merged 8 of 8 samples"));
    assert_same_tree(&whole, &a);
    // The manifest: one line per sample, by index, with its labels.
    let manifest = std::fs::read_to_string(whole.join("manifest.jsonl")).unwrap();
    let lines: Vec<serde_json::Value> = manifest
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    assert_eq!(lines.len(), 8);
    for (i, l) in lines.iter().enumerate() {
        assert_eq!(l["index"], i as u64);
        assert!(whole
            .join(l["path"].as_str().unwrap())
            .join("rgb.png")
            .is_file());
    }
    let milk_full = lines
        .iter()
        .filter(|l| l["liquid"] == "milk" && l["fill_fraction"] == 1.0)
        .count();
    assert_eq!(milk_full, 2, "one run of two views per combination");
    // A re-run renders nothing and changes nothing.
    let o = dataset(&sweep, &whole, &[]);
    ok(&o);
    assert!(
        String::from_utf8_lossy(&o.stdout).contains("0 rendered"),
        "{}",
        String::from_utf8_lossy(&o.stdout)
    );
    // inspect: sound, then a damaged and a missing sample are found (exit 1).
    let o = liquidsim().arg("inspect").arg(&whole).output().unwrap();
    ok(&o);
    let report = String::from_utf8_lossy(&o.stdout).to_string();
    assert!(report.contains("8 of 8 complete"), "{report}");
    assert!(report.contains("per liquid: milk 4, water 4"), "{report}");
    std::fs::write(whole.join("samples/000002/depth.exr"), b"not an exr").unwrap();
    std::fs::remove_dir_all(whole.join("samples/000005")).unwrap();
    let o = liquidsim().arg("inspect").arg(&whole).output().unwrap();
    assert_eq!(o.status.code(), Some(1));
    let report = String::from_utf8_lossy(&o.stdout).to_string();
    assert!(report.contains("missing: 5"), "{report}");
    assert!(
        report.contains("000002: depth.exr does not decode"),
        "{report}"
    );
    // preview writes a contact sheet of five tiles (3 x 2 grid of 320x240).
    let sheet = tmp.path().join("sheet.png");
    ok(&liquidsim()
        .arg("preview")
        .arg(whole.join("samples/000001"))
        .arg("--out")
        .arg(&sheet)
        .output()
        .unwrap());
    assert_eq!(image::image_dimensions(&sheet).unwrap(), (960, 480));
}

/// A sweep of 12 quick samples (1 IR sample per pixel), long enough to interrupt.
const RESUMABLE: &str = r#"
[sweep]
name = "resumable"
seed = 3

[axes]
containers = [{ kind = "mug" }]
liquids = ["water", "olive_oil", "milk"]
fill_fractions = [0.5, 1.0]
runs = 1
views_per_run = 2

[path]
angle_from_vertical_deg = [25.0, 40.0]
distance_m = [0.6, 0.7]
jitter_angle_deg = 1.0

[base]
sensor = { profile = "kinect_v1", depth_mode = "ideal", ir_spp = 1 }
render = { width_px = 64, height_px = 48, spp = 1 }
"#;

#[test]
fn an_interrupted_run_resumes_to_the_same_bytes() {
    let tmp = tempfile::tempdir().unwrap();
    let sweep = tmp.path().join("resumable.toml");
    std::fs::write(&sweep, RESUMABLE).unwrap();
    let whole = tmp.path().join("whole");
    ok(&dataset(&sweep, &whole, &[]));
    let cut = tmp.path().join("cut");
    let mut child = liquidsim()
        .arg("dataset")
        .arg(&sweep)
        .arg("--out")
        .arg(&cut)
        .args(["--backend", "cpu", "--quiet", "--jobs", "1"])
        .spawn()
        .unwrap();
    let complete = |d: &Path| {
        std::fs::read_dir(d.join("samples"))
            .map(|r| {
                r.filter_map(|e| e.ok())
                    .filter(|e| {
                        e.path().join("meta.json").is_file()
                            && !e.file_name().to_string_lossy().starts_with('.')
                    })
                    .count()
            })
            .unwrap_or(0)
    };
    let deadline = std::time::Instant::now() + std::time::Duration::from_secs(120);
    while complete(&cut) < 3 && std::time::Instant::now() < deadline {
        std::thread::sleep(std::time::Duration::from_millis(20));
    }
    child.kill().unwrap(); // SIGKILL: no chance to clean up
    child.wait().unwrap();
    let done = complete(&cut);
    assert!(
        (3..12).contains(&done),
        "{done} samples complete at the kill"
    );
    ok(&dataset(&sweep, &cut, &[]));
    // No temporary folder survives, and the bytes equal an uninterrupted run's.
    assert_same_tree(&whole, &cut);
}

fn refused(sweep_text: &str, extra: &[&str], expect: &[&str]) {
    let tmp = tempfile::tempdir().unwrap();
    let sweep = tmp.path().join("bad.toml");
    std::fs::write(&sweep, sweep_text).unwrap();
    let out = tmp.path().join("out");
    let o = dataset(&sweep, &out, extra);
    let err = String::from_utf8_lossy(&o.stderr).to_string();
    assert!(!o.status.success(), "accepted: {sweep_text}");
    for e in expect {
        assert!(err.contains(e), "{err:?} lacks {e:?}");
    }
    assert!(!out.exists(), "wrote {} for a refused sweep", out.display());
}

#[test]
fn bad_sweeps_and_arguments_are_refused_with_the_field_named() {
    let good = RESUMABLE;
    refused(
        &common::edit(good, "seed = 3", "seed = 3\ncolour = 1"),
        &[],
        &["bad.toml", "unknown field `colour`"],
    );
    refused(
        &common::edit(good, "runs = 1", "runs = 0"),
        &[],
        &["expands to no samples", "axes.runs"],
    );
    refused(
        &common::edit(
            good,
            "liquids = [\"water\", \"olive_oil\", \"milk\"]",
            "liquids = []",
        ),
        &[],
        &["axes.liquids"],
    );
    refused(
        &common::edit(good, "\"olive_oil\"", "\"ketchup\""),
        &[],
        &["axes.liquids[1]", "unknown liquid \"ketchup\""],
    );
    refused(
        &common::edit(
            good,
            "fill_fractions = [0.5, 1.0]",
            "fill_fractions = [0.5, 1.5]",
        ),
        &[],
        &["axes.fill_fractions[1]"],
    );
    for (fills, says) in [
        (
            "{ uniform = [0.2, 1.0], count = 4, stratified = \"yes\" }",
            "invalid type: string \"yes\", expected a boolean",
        ),
        (
            "{ uniform = [0.2, 1.0], count = 4, stratified = true, stratified = false }",
            "duplicate key `stratified`",
        ),
        (
            "{ uniform = [0.2, 1.0], count = 4, strata = 2 }",
            "unknown field `strata`, expected one of `uniform`, `count`, `stratified`",
        ),
    ] {
        refused(
            &common::edit(
                good,
                "fill_fractions = [0.5, 1.0]",
                &format!("fill_fractions = {fills}"),
            ),
            &[],
            &["bad.toml", says],
        );
    }
    refused(
        &common::edit(good, "seed = 3", "seed = 3\nmax_samples = 5"),
        &[],
        &["12 samples", "max_samples = 5", "--yes"],
    );
    refused(
        &common::edit(good, "[base]", "[base]\ncontainer = { kind = \"pot\" }"),
        &[],
        &["base.container"],
    );
    refused(
        &common::edit(good, "[base]", "[base]\ncamera = { distance_m = 1.0 }"),
        &[],
        &["base.camera.distance_m"],
    );
    refused(
        &common::edit(
            good,
            "angle_from_vertical_deg = [25.0, 40.0]",
            "angle_from_vertical_deg = [25.0, 95.0]",
        ),
        &[],
        &["path.angle_from_vertical_deg"],
    );
    refused(
        &common::edit(
            good,
            "containers = [{ kind = \"mug\" }]",
            "containers = [{ kind = \"mug\", height_m = -1.0 }]",
        ),
        &[],
        &["sample 0", "container.height_m"],
    );
    // A per-sample error points at the sweep file's own line, not at the generated scene's.
    let line = 1 + RESUMABLE
        .lines()
        .position(|l| l.starts_with("containers"))
        .unwrap();
    refused(
        &common::edit(
            good,
            "containers = [{ kind = \"mug\" }]",
            "containers = [{ kind = \"mug\" }, { kind = \"cup\" }]",
        ),
        &[],
        &[&format!("bad.toml:{line}:"), "axes.containers[1]", "cup"],
    );
    // Overlapping or impossible shard specs are refused by the parser.
    let tmp = tempfile::tempdir().unwrap();
    let sweep = tmp.path().join("s.toml");
    std::fs::write(&sweep, good).unwrap();
    for spec in ["3/2", "2/2", "0/0", "a/b"] {
        let o = dataset(&sweep, &tmp.path().join("x"), &["--shard", spec]);
        assert_eq!(o.status.code(), Some(2), "{spec}");
        assert!(
            String::from_utf8_lossy(&o.stderr).contains("--shard"),
            "{spec}"
        );
    }
    // A folder holding another sweep's dataset, or unrelated files, is not written into.
    let out = tmp.path().join("taken");
    std::fs::create_dir_all(&out).unwrap();
    std::fs::write(
        out.join("dataset.json"),
        r#"{"sweep": "other", "sweep_hash": "0123"}"#,
    )
    .unwrap();
    let o = dataset(&sweep, &out, &[]);
    assert_eq!(o.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&o.stderr).contains("holds another sweep's dataset"));
    assert!(!out.join("samples").exists());
    let busy = tmp.path().join("busy");
    std::fs::create_dir_all(&busy).unwrap();
    std::fs::write(busy.join("notes.txt"), "mine").unwrap();
    let o = dataset(&sweep, &busy, &[]);
    assert_eq!(o.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&o.stderr)
        .contains("is not empty and is not a liquidsim dataset (no dataset.json)"));
}

#[test]
fn the_paper_presets_expand_as_section_iv_describes() {
    use liquidsim::dataset::sweep::Sweep;
    let root = common::root();
    let one = Sweep::load(&root.join("scenes/sweeps/paper_fill_dataset_one.toml")).unwrap();
    let two = Sweep::load(&root.join("scenes/sweeps/paper_fill_dataset_two.toml")).unwrap();
    // 7 liquids × 4 levels × 12 (10) runs × 50 views.
    assert_eq!(one.len(), 7 * 4 * 12 * 50);
    assert_eq!(two.len(), 7 * 4 * 10 * 50);
    // Dataset one: a fixed rig, the angle sweeps 20° → 50° exactly along each run.
    let first = one.sample(0);
    let last = one.sample(49);
    assert_eq!(
        (first.view, last.view, first.run_index, last.run_index),
        (0, 49, 0, 0)
    );
    assert!((first.angle_deg - 20.0).abs() < 1e-4 && (last.angle_deg - 50.0).abs() < 1e-4);
    // Dataset two: hand-held jitter around the same path, deterministic per index.
    let jittered: Vec<f32> = (0..50)
        .map(|k| two.sample(k).angle_deg - (20.0 + 30.0 * k as f32 / 49.0))
        .collect();
    let sd = (jittered.iter().map(|d| d * d).sum::<f32>() / 50.0).sqrt();
    assert!((1.0..3.5).contains(&sd), "jitter σ {sd}° (2° asked)");
    // Deterministic per index: a second, independent expansion of the same file, asked for
    // sample 123 first (the first one already drew samples 0–49), gives the same sample and the
    // same scene text; the file under another seed jitters it differently.
    let two_path = root.join("scenes/sweeps/paper_fill_dataset_two.toml");
    let again = Sweep::load(&two_path).unwrap();
    assert_eq!(again.sample(123), two.sample(123));
    assert_eq!(
        again.scene_text(&again.sample(123)),
        two.scene_text(&two.sample(123))
    );
    let tmp = tempfile::tempdir().unwrap();
    let reseeded = tmp.path().join("two_seed_3.toml");
    std::fs::write(
        &reseeded,
        common::edit(
            &std::fs::read_to_string(&two_path).unwrap(),
            "seed = 2\n",
            "seed = 3\n",
        ),
    )
    .unwrap();
    let other = Sweep::load(&reseeded).unwrap().sample(123);
    let same = two.sample(123);
    assert_eq!(
        (&other.liquid, other.level, other.run_index, other.view),
        (&same.liquid, same.level, same.run_index, same.view),
        "the seed moves the jitter, not the grid"
    );
    assert!(
        (other.angle_deg - same.angle_deg).abs() > 1e-3,
        "seed 3 jitters sample 123 as seed 2 does: {} and {}°",
        other.angle_deg,
        same.angle_deg
    );
    // Every combination appears exactly runs × views times.
    let mut counts = BTreeMap::new();
    for k in 0..one.len() {
        let s = one.sample(k);
        *counts.entry((s.liquid.clone(), s.level)).or_insert(0) += 1;
    }
    assert_eq!(counts.len(), 28);
    assert!(counts.values().all(|c| *c == 600));
    // Each sample's scene is a valid scene file.
    for k in [0, 4321, one.len() - 1] {
        liquidsim::dataset::generate::sample_scene(&one, &one.sample(k)).unwrap();
    }
}

/// The independently seeded copies (issue 27) keep their original's grid and change only what
/// they say they change: the seed (run azimuths, views, noise), the fill levels, the cup.
#[test]
fn the_independent_copies_change_only_their_seed_levels_or_cup() {
    use liquidsim::dataset::generate::sample_scene;
    use liquidsim::dataset::sweep::Sweep;
    let dir = common::root().join("scenes/sweeps");
    let load = |name: &str| Sweep::load(&dir.join(name)).unwrap();
    let (one, copy, unseen) = (
        load("paper_fill_dataset_one.toml"),
        load("paper_fill_dataset_one_copy.toml"),
        load("paper_fill_unseen_mug.toml"),
    );
    assert_eq!(copy.len(), one.len());
    assert_eq!(unseen.len(), one.len());
    let seeds = [&one, &copy, &unseen].map(|s| s.desc.sweep.seed);
    assert!(seeds[0] != seeds[1] && seeds[1] != seeds[2] && seeds[0] != seeds[2]);
    // The copy's four levels are drawn anew, one in each quarter of [¼, full] (stratified),
    // none of them dataset one's.
    let levels = |s: &Sweep| {
        let mut l: Vec<f32> = (0..s.len())
            .step_by(600)
            .map(|k| s.sample(k).fill_fraction)
            .collect();
        l.sort_by(f32::total_cmp);
        l.dedup();
        l
    };
    assert_eq!(levels(&one), [0.25, 0.5, 0.75, 1.0]);
    assert_eq!(levels(&unseen), [0.25, 0.5, 0.75, 1.0]);
    let drawn = levels(&copy);
    assert_eq!(drawn.len(), 4, "{drawn:?}");
    assert!(
        drawn.iter().all(|l| ![0.25, 0.5, 0.75, 1.0].contains(l)),
        "{drawn:?}"
    );
    for (k, l) in drawn.iter().enumerate() {
        let part = 0.25 + 0.1875 * k as f32;
        assert!(
            (part..=part + 0.1875).contains(l),
            "level {k}: {l} outside its quarter"
        );
    }
    // Other run azimuths (the same path within a run), other render seeds.
    let mut moved = 0;
    for k in (0..one.len()).step_by(50) {
        let (a, b) = (one.sample(k), copy.sample(k));
        assert_eq!((&a.liquid, a.run, a.view), (&b.liquid, b.run, b.view));
        assert_eq!(a.angle_deg, b.angle_deg);
        assert_ne!(a.seed, b.seed);
        moved += usize::from((a.azimuth_deg - b.azimuth_deg).abs() > 1.0);
    }
    assert!(moved > 300, "{moved} of 336 runs turned");
    // The unseen mug differs from the shipped one in every dimension that the fill model sees.
    let (_, a) = sample_scene(&one, &one.sample(0)).unwrap();
    let (_, b) = sample_scene(&unseen, &unseen.sample(0)).unwrap();
    let (ca, cb) = (&a.container, &b.container);
    assert!(
        (cb.inner_bottom_z_m - ca.inner_bottom_z_m - 0.004).abs() < 1e-4,
        "{} {}",
        ca.inner_bottom_z_m,
        cb.inner_bottom_z_m
    );
    assert!((cb.rim_z_m - ca.rim_z_m - 0.010).abs() < 1e-4);
    let radius = |s: &liquidsim::scene::Scene| {
        s.container
            .mesh
            .positions
            .iter()
            .map(|v| v.x.hypot(v.y))
            .fold(0.0f32, f32::max)
    };
    assert!((radius(&a) - 0.042).abs() < 1e-4 && (radius(&b) - 0.037).abs() < 1e-4);
    // Paper 2's training copy: the same containers, liquids and fills, other pushes.
    let (train, train_copy) = (
        load("paper_viscosity_train.toml"),
        load("paper_viscosity_train_copy.toml"),
    );
    assert_eq!(train.len(), 360);
    assert_eq!(train_copy.len(), 360);
    assert_eq!(train.desc.axes.containers, train_copy.desc.axes.containers);
    let mut pushes = 0;
    for k in 0..train.len() {
        let (a, b) = (train.sample(k), train_copy.sample(k));
        assert_eq!(
            (&a.liquid, a.container, a.fill_fraction),
            (&b.liquid, b.container, b.fill_fraction)
        );
        pushes += usize::from(a.push != b.push);
    }
    assert_eq!(pushes, 360);
}

#[test]
fn an_unwritable_sample_folder_stops_the_run_and_keeps_finished_samples() {
    let tmp = tempfile::tempdir().unwrap();
    let sweep = tmp.path().join("resumable.toml");
    std::fs::write(&sweep, RESUMABLE).unwrap();
    let out = tmp.path().join("d");
    ok(&dataset(&sweep, &out, &["--limit", "2"]));
    let before = tree(&out);
    // Where sample 2 must go, a file stands in the way (as a read-only or full disk would).
    std::fs::write(out.join("samples/000002"), b"in the way").unwrap();
    let o = dataset(&sweep, &out, &[]);
    assert_eq!(o.status.code(), Some(1));
    let err = String::from_utf8_lossy(&o.stderr).to_string();
    assert!(
        err.contains("sample 2") && err.contains("is not a folder"),
        "{err}"
    );
    for (path, bytes) in &before {
        if path.starts_with("samples") {
            assert_eq!(
                &std::fs::read(out.join(path)).unwrap(),
                bytes,
                "{}",
                path.display()
            );
        }
    }
}

/// A sweep of pushed sequences (paper 2): two liquids, two trials each, six frames.
const SEQUENCES: &str = r#"
[sweep]
name = "seq"
seed = 9
[axes]
containers = [{ kind = "pot", outer_radius_m = 0.06, height_m = 0.09 }]
liquids = ["milk", "buttermilk"]
fill_fractions = [0.7]
runs = 2
views_per_run = 1
[path]
angle_from_vertical_deg = [20.0, 20.0]
distance_m = [0.7, 0.7]
[sequence]
frames = 6
push = "human"
distance_m = [0.002, 0.004]
duration_s = [0.1, 0.2]
direction_deg = [0.0, 360.0]
[base]
sensor = { depth_mode = "ideal", ir_width_px = 64, ir_height_px = 48, ir_spp = 1 }
render = { width_px = 32, height_px = 24, spp = 1 }
"#;

#[test]
fn a_sequence_sweep_renders_one_pushed_trial_per_run() {
    let tmp = tempfile::tempdir().unwrap();
    let sweep = tmp.path().join("seq.toml");
    std::fs::write(&sweep, SEQUENCES).unwrap();
    let whole = tmp.path().join("whole");
    ok(&dataset(&sweep, &whole, &[]));
    let manifest = std::fs::read_to_string(whole.join("manifest.jsonl")).unwrap();
    let lines: Vec<serde_json::Value> = manifest
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    assert_eq!(lines.len(), 4);
    let mut pushes = Vec::new();
    for (k, l) in lines.iter().enumerate() {
        assert_eq!(l["frames"], 6);
        let nu = l["viscosity_cst"].as_f64().unwrap();
        assert_eq!(nu, if k < 2 { 3.0 } else { 50.0 }, "{l}");
        let p = &l["push"];
        let d = p["distance_m"].as_f64().unwrap();
        let t = p["duration_s"].as_f64().unwrap();
        let a = p["direction_deg"].as_f64().unwrap();
        assert!(
            (0.002..=0.004).contains(&d) && (0.1..=0.2).contains(&t) && (0.0..=360.0).contains(&a)
        );
        pushes.push((d, t, a));
        // The sample is the sequence: its truth records the same push, frame by frame.
        let dir = whole.join(l["path"].as_str().unwrap());
        let seq: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(dir.join("sequence.json")).unwrap())
                .unwrap();
        assert_eq!(seq["per_frame"].as_array().unwrap().len(), 6);
        assert!((seq["push"]["distance_m"].as_f64().unwrap() - d).abs() < 1e-6);
        assert_eq!(seq["viscosity_cst"].as_f64(), Some(nu));
        for f in 0..6 {
            assert!(dir.join(format!("frames/{f:05}/depth.exr")).is_file());
        }
    }
    // Every trial draws its own push; the two liquids' trials k share none either.
    pushes.sort_by(|a, b| a.partial_cmp(b).unwrap());
    pushes.dedup();
    assert_eq!(pushes.len(), 4);
    // inspect checks every frame's files.
    let o = liquidsim().arg("inspect").arg(&whole).output().unwrap();
    ok(&o);
    let report = String::from_utf8_lossy(&o.stdout);
    assert!(
        report.contains("4 of 4 complete, 0 missing, 0 damaged"),
        "{report}"
    );
    // Shards merged (sub-folders included) equal one run byte for byte.
    let (a, b) = (tmp.path().join("a"), tmp.path().join("b"));
    ok(&dataset(&sweep, &a, &["--shard", "0/2"]));
    ok(&dataset(&sweep, &b, &["--shard", "1/2"]));
    ok(&liquidsim()
        .args(["dataset", "merge"])
        .arg(&a)
        .arg(&b)
        .output()
        .unwrap());
    assert_same_tree(&whole, &a);
}

#[test]
fn a_sweep_by_peak_fraction_records_the_distance_each_trial_resolved_to() {
    let tmp = tempfile::tempdir().unwrap();
    let sweep = tmp.path().join("seq.toml");
    let text = common::edit(
        &common::edit(
            SEQUENCES,
            "distance_m = [0.002, 0.004]",
            "peak_fraction = [0.5, 0.9]",
        ),
        "frames = 6",
        "frames = 30",
    );
    std::fs::write(&sweep, text).unwrap();
    let out = tmp.path().join("out");
    ok(&dataset(&sweep, &out, &[]));
    let manifest = std::fs::read_to_string(out.join("manifest.jsonl")).unwrap();
    let mut distances: Vec<f64> = Vec::new();
    for l in manifest.lines() {
        let l: serde_json::Value = serde_json::from_str(l).unwrap();
        let f = l["push"]["peak_fraction"].as_f64().unwrap();
        assert!((0.5..=0.9).contains(&f), "{l}");
        let d = l["push"]["distance_m"].as_f64().unwrap();
        let dir = out.join(l["path"].as_str().unwrap());
        let seq: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(dir.join("sequence.json")).unwrap())
                .unwrap();
        assert_eq!(seq["push"]["distance_m"].as_f64(), Some(d));
        assert!((seq["push"]["peak_fraction"].as_f64().unwrap() - f).abs() < 1e-6);
        // The scene file keeps the fraction: re-rendering it resolves the same distance.
        let scene = std::fs::read_to_string(dir.join("scene.toml")).unwrap();
        assert!(scene.contains("peak_fraction") && !scene.contains("\ndistance_m = 0.0"));
        // This pot is deep (kh ≈ 2) and far from its rim, so its limit is the steepness cap,
        // a fifth of the surface radius: the frames peak at f of it (sampled every 33 ms).
        let r = seq["surface_radius_m"].as_f64().unwrap();
        let seen = seq["per_frame"]
            .as_array()
            .unwrap()
            .iter()
            .map(|fr| {
                let a = fr["modal_amplitudes_m"].as_array().unwrap();
                a.iter().map(|x| x.as_f64().unwrap()).sum::<f64>().abs()
            })
            .fold(0.0, f64::max);
        let share = seen / (0.2 * r * f);
        assert!((0.85..=1.02).contains(&share), "{share}: {l}");
        distances.push(d);
    }
    assert_eq!(distances.len(), 4);
}

#[test]
fn bad_sequence_sweeps_are_refused_with_the_field_named() {
    refused(
        &common::edit(SEQUENCES, "views_per_run = 1", "views_per_run = 2"),
        &[],
        &["bad.toml", "axes.views_per_run", "must be 1"],
    );
    refused(
        &common::edit(SEQUENCES, "[base]", "[base]\nslosh = { push = \"human\" }"),
        &[],
        &["base.slosh", "[sequence]"],
    );
    refused(
        &common::edit(
            SEQUENCES,
            "distance_m = [0.002, 0.004]",
            "distance_m = [0.004, 0.002]",
        ),
        &[],
        &["sequence.distance_m", "lo <= hi"],
    );
    refused(
        &common::edit(SEQUENCES, "frames = 6", "frames = 0"),
        &[],
        &["sequence.frames"],
    );
    refused(
        &common::edit(SEQUENCES, "push = \"human\"", "push = \"shove\""),
        &[],
        &["unknown variant `shove`"],
    );
    refused(
        &common::edit(
            SEQUENCES,
            "distance_m = [0.002, 0.004]",
            "distance_m = [0.002, 0.004]\npeak_fraction = [0.5, 0.9]",
        ),
        &[],
        &["sequence.peak_fraction", "not both"],
    );
    refused(
        &common::edit(SEQUENCES, "distance_m = [0.002, 0.004]\n", ""),
        &[],
        &["sequence.distance_m", "missing"],
    );
    refused(
        &common::edit(
            SEQUENCES,
            "distance_m = [0.002, 0.004]",
            "peak_fraction = [0.5, 1.2]",
        ),
        &[],
        &["sequence.peak_fraction", "(0, 1)"],
    );
    // A trial whose push would leave the linear regime is named before anything renders.
    refused(
        &common::edit(
            SEQUENCES,
            "distance_m = [0.002, 0.004]",
            "distance_m = [0.002, 0.05]",
        ),
        &[],
        &["sample", "run", "linear model"],
    );
}

#[test]
fn inspect_finds_truncated_files_junk_manifest_lines_and_stray_entries() {
    let tmp = tempfile::tempdir().unwrap();
    let sweep = common::root().join("scenes/sweeps/quick.toml");
    let out = tmp.path().join("ds");
    ok(&dataset(&sweep, &out, &["--limit", "2"]));
    let inspect = || liquidsim().arg("inspect").arg(&out).output().unwrap();
    // Two of eight rendered: only "missing" is wrong so far.
    let o = inspect();
    let report = String::from_utf8_lossy(&o.stdout).to_string();
    assert!(report.contains("2 of 8 complete"), "{report}");
    assert!(
        !report.contains("stray") && !report.contains("bad manifest"),
        "{report}"
    );
    // A truncated rgb.png: its header still names the right size, its pixels are gone.
    let rgb = out.join("samples/000001/rgb.png");
    let bytes = std::fs::read(&rgb).unwrap();
    std::fs::write(&rgb, &bytes[..bytes.len() / 2]).unwrap();
    // Junk in the manifest, and entries that are not the dataset's.
    let manifest = out.join("manifest.jsonl");
    let mut text = std::fs::read_to_string(&manifest).unwrap();
    let first = text.lines().next().unwrap().to_string();
    text += "this is not json\n{\"index\": 99, \"path\": \"samples/000099\"}\n";
    text += &(first + "\n");
    std::fs::write(&manifest, text).unwrap();
    std::fs::create_dir_all(out.join("holiday-photos")).unwrap();
    std::fs::create_dir_all(out.join("samples/000123")).unwrap();
    std::fs::write(out.join("samples/readme.txt"), "x").unwrap();
    let o = inspect();
    assert_eq!(o.status.code(), Some(1));
    let report = String::from_utf8_lossy(&o.stdout).to_string();
    assert!(
        report.contains("000001: rgb.png does not decode"),
        "{report}"
    );
    for needle in [
        "manifest.jsonl:3: not JSON",
        "manifest.jsonl:4: index 99 is not one of the sweep's 8 samples",
        "manifest.jsonl:5: sample 0 is listed twice",
        "holiday-photos: not part of a liquidsim dataset",
        "000123: sample 123 is not one of the sweep's 8 samples",
        "readme.txt: not a sample folder",
    ] {
        assert!(report.contains(needle), "{needle:?} not in {report}");
    }
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("3 bad manifest lines, 3 stray entries"),
        "{err}"
    );
}
