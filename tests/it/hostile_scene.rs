//! Hostile scene and sweep input (issue 23, item 2): every bad value is refused with
//! file:line:col: field: problem, before anything large is allocated, and no input panics.

use crate::common;

use liquidsim::dataset::sweep::Sweep;
use liquidsim::scene::{self, Overrides};
use std::io::Write;
use std::path::Path;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

const BASE: &str = r#"[container]
kind = "mug"

[liquid]
name = "water"
fill_fraction = 0.5

[camera]
angle_from_vertical_deg = 30
distance_m = 0.4
"#;

/// The error of scene `text` (named `hostile.toml`); panics if it loads.
fn refuse(text: &str) -> String {
    match scene::load_text(
        text,
        Path::new("hostile.toml"),
        Path::new("."),
        &Overrides::default(),
    ) {
        Ok(_) => panic!("accepted:\n{text}"),
        Err(e) => e.to_string(),
    }
}

/// 1-based line of the first line of `text` that starts with `key`.
fn line_of(text: &str, key: &str) -> usize {
    text.lines()
        .position(|l| l.trim_start().starts_with(key))
        .unwrap_or_else(|| panic!("no {key} in\n{text}"))
        + 1
}

/// `BASE` with `extra` appended; asserts the error is at `key`'s line, names `field` and
/// contains `problem`.
fn assert_refused(extra: &str, key: &str, field: &str, problem: &str) {
    let text = format!("{BASE}{extra}");
    let e = refuse(&text);
    let at = format!("hostile.toml:{}:", line_of(&text, key));
    assert!(e.starts_with(&at), "expected {at} in: {e}");
    assert!(
        e.contains(&format!("{field}: ")),
        "expected {field} in: {e}"
    );
    assert!(e.contains(problem), "expected {problem:?} in: {e}");
}

#[test]
fn a_huge_table_is_refused_before_the_bvh_is_built() {
    // Was: index out of bounds inside obvhs' PLOC build (exit 101).
    assert_refused(
        "[table]\nsize_m = 3.4e38\n",
        "size_m",
        "table.size_m",
        "must lie in [0.01, 100] m (got 340000000000000000000000000000000000000)",
    );
}

#[test]
fn every_float_of_the_scene_has_a_physical_range() {
    let area = |field: &str, v: &str| {
        format!("[[light]]\nkind = \"area\"\ncenter_m = [0.3, 0, 0.5]\nsize_m = [0.2, 0.2]\nradiance_w_sr_m2 = [1, 1, 1]\n{field} = {v}\n")
    };
    let point = |field: &str, v: &str| {
        let mut t = String::from("[[light]]\nkind = \"point\"\n");
        for (f, d) in [
            ("position_m", "[0.3, 0, 0.9]"),
            ("intensity_w_sr", "[1, 1, 1]"),
        ] {
            t += &format!("{f} = {}\n", if f == field { v } else { d });
        }
        t
    };
    let cases: Vec<(String, &str, &str, &str)> = vec![
        (
            point("position_m", "[1e30, 0, 1]"),
            "position_m",
            "light[0].position_m",
            "must lie within 1000 m of the origin",
        ),
        (
            point("intensity_w_sr", "[1e30, 1, 1]"),
            "intensity_w_sr",
            "light[0].intensity_w_sr",
            "each value must lie in [0, 1000000] W/sr",
        ),
        (
            common::edit(&area("size_m", "[1e-30, 0.2]"), "size_m = [0.2, 0.2]\n", ""),
            "size_m",
            "light[0].size_m",
            "must lie in [0.0001, 100] m (got 0.000000000000000000000000000001)",
        ),
        (
            area("look_at_m", "[0, 0, 1e31]"),
            "look_at_m",
            "light[0].look_at_m",
            "within 1000 m",
        ),
        (
            "[environment]\nradiance_rgb = [1e30, 0, 0]\n".into(),
            "radiance_rgb",
            "environment.radiance_rgb",
            "each value must lie in [0, 1000000] W/(sr·m²)",
        ),
        (
            "[table]\nchecker_size_m = 1e30\n".into(),
            "checker_size_m",
            "table.checker_size_m",
            "must lie in [0, 100] m",
        ),
        (
            "[container.glaze]\ncoat_ior = 100\n".into(),
            "coat_ior",
            "container.glaze.coat_ior",
            "must lie in [1, 3]",
        ),
    ];
    for (extra, key, field, problem) in &cases {
        assert_refused(extra, key, field, problem);
    }
    // [camera] fields sit in BASE's table: replace it.
    for (line, field, problem) in [
        (
            "exposure = 1e30",
            "camera.exposure",
            "must lie in [0.000001, 1000000]",
        ),
        (
            "noise_read_std = 10",
            "camera.noise_read_std",
            "must lie in [0, 1]",
        ),
        (
            "noise_shot_gain = 1e9",
            "camera.noise_shot_gain",
            "must lie in [0, 1]",
        ),
        (
            "target_m = [0, 0, 1e30]",
            "camera.target_m",
            "within 1000 m",
        ),
        (
            "azimuth_deg = 1e30",
            "camera.azimuth_deg",
            "must lie in [-3600, 3600] degrees",
        ),
    ] {
        let text = common::edit(
            BASE,
            "distance_m = 0.4\n",
            &format!("distance_m = 0.4\n{line}\n"),
        );
        let e = refuse(&text);
        let key = line.split(' ').next().unwrap();
        let at = format!("hostile.toml:{}:1: {field}: ", line_of(&text, key));
        assert!(e.starts_with(&at) && e.contains(problem), "{line}: {e}");
    }
}

#[test]
fn container_lengths_and_scales_have_physical_ranges() {
    for (table, field, problem) in [
        (
            "kind = \"bowl\"\ndepth_m = 0.0001",
            "container.depth_m",
            "too shallow for its rim radius: the inner sphere's radius would be 32.0 m; at most 10 m",
        ),
        (
            "kind = \"bowl\"\nfoot_height_m = 1e30",
            "container.foot_height_m",
            "must be a finite length in [0, 10] m",
        ),
        (
            "kind = \"mug\"\ninner_fillet_radius_m = 1e30",
            "container.inner_fillet_radius_m",
            "must be a finite length in [0, 10] m",
        ),
        (
            "kind = \"gltf\"\npath = \"cup.glb\"\nscale_m_per_unit = 1e30",
            "container.scale_m_per_unit",
            "must lie in [0.000001, 1000] m per model unit",
        ),
    ] {
        let text = common::edit(BASE, "kind = \"mug\"", table);
        let e = refuse(&text);
        let key = field.rsplit('.').next().unwrap();
        let at = format!("hostile.toml:{}:1: {field}: ", line_of(&text, key));
        assert!(e.starts_with(&at) && e.contains(problem), "{table}: {e}");
    }
}

#[test]
fn ir_intrinsics_that_would_allocate_terabytes_are_refused() {
    // Was: a 128 TB allocation for the projector pattern (SIGABRT); 0.01 asked for GBs.
    for fy in ["1e-6", "0.01"] {
        assert_refused(
            &format!("[sensor]\nir_fy_px = {fy}\n"),
            "ir_fy_px",
            "sensor.ir_fy_px",
            "must lie in [24, 24000] px for an image side of 480 px",
        );
    }
    // Was: 1.6 GB for a 64x48 image with a 1 µm range window.
    assert_refused(
        "[sensor]\nir_width_px = 64\nir_height_px = 48\nir_fx_px = 1e7\nmin_range_m = 0.5\nmax_range_m = 0.500001\nz_ref_m = 0.5\n",
        "ir_fx_px",
        "sensor.ir_fx_px",
        "must lie in [3.2, 3200] px for an image side of 64 px",
    );
    // Even with a sane focal length a 1 µm window holds no second depth level.
    assert_refused(
        "[sensor]\nmin_range_m = 0.5\nmax_range_m = 0.500001\nz_ref_m = 0.5\n",
        "max_range_m",
        "sensor.max_range_m",
        "less than two disparity steps",
    );
    assert_refused(
        "[sensor]\nir_fx_px = 580\nir_fy_px = 4000\n",
        "ir_fy_px",
        "sensor.ir_fy_px",
        "fy / fx = 6.8966 is no real pixel",
    );
}

#[test]
fn the_pattern_size_is_checked_against_its_limit_before_allocating() {
    // Every intrinsic is within range, but the pattern would be ~22 000 x 9 000 texels.
    let text = format!(
        "{BASE}[sensor]\nir_width_px = 4096\nir_height_px = 4096\nir_fx_px = 20000\nmin_range_m = 0.5\nmax_range_m = 0.6\nz_ref_m = 0.55\n"
    );
    let t = Instant::now();
    let e = refuse(&text);
    assert!(
        e.starts_with(&format!("hostile.toml:{}:", line_of(&text, "[sensor]")))
            && e.contains(": sensor: the projector pattern would be 22212x9012 = "),
        "{e}"
    );
    assert!(
        e.contains(&format!(
            "more than the limit of {}",
            liquidsim::sensor::projector::MAX_PATTERN_TEXELS
        )),
        "{e}"
    );
    // Refused from arithmetic alone: no 2.4 GB was allocated and filled first.
    assert!(t.elapsed() < Duration::from_secs(5), "{:?}", t.elapsed());
}

#[test]
fn nonsense_sensor_and_rgb_camera_numbers_are_refused() {
    // Were accepted, giving depth 1.0 m wherever a match was found.
    assert_refused(
        "[sensor]\nbaseline_m = 1e-45\n",
        "baseline_m",
        "sensor.baseline_m",
        "must lie in [0.005, 1] m",
    );
    assert_refused(
        "[sensor]\ndisparity_step_px = 3.4e38\n",
        "disparity_step_px",
        "sensor.disparity_step_px",
        "must lie in [0.0009765625, 1] px",
    );
    assert_refused(
        "[sensor]\nrgb_offset_m = 1e6\n",
        "rgb_offset_m",
        "sensor.rgb_offset_m",
        "must lie in [-1, 1] m (got 1000000)",
    );
    assert_refused(
        "[sensor]\nmin_range_m = 1e-6\n",
        "min_range_m",
        "sensor.min_range_m",
        "must lie in [0.05, 100] m",
    );
    assert_refused(
        "[sensor]\nmax_row_mismatch_px = 1e9\n",
        "max_row_mismatch_px",
        "sensor.max_row_mismatch_px",
        "must lie in [0.01, 16] px",
    );
    // The RGB camera's intrinsics get the same checks as the IR camera's.
    for (line, field, problem) in [
        (
            "fx_px = 1e-30",
            "camera.fx_px",
            "must lie in [32, 32000] px for an image side of 640 px",
        ),
        (
            "cy_px = 1e6",
            "camera.cy_px",
            "must lie inside the image, in [0, 480) px (got 1000000)",
        ),
        ("fy_px = 5000", "camera.fy_px", "is no real pixel"),
    ] {
        let text = common::edit(
            BASE,
            "distance_m = 0.4\n",
            &format!("distance_m = 0.4\n{line}\n"),
        );
        let e = refuse(&text);
        let key = line.split(' ').next().unwrap();
        let at = format!("hostile.toml:{}:1: {field}: ", line_of(&text, key));
        assert!(e.starts_with(&at) && e.contains(problem), "{line}: {e}");
    }
}

#[test]
fn fixed_size_arrays_of_the_wrong_length_are_refused() {
    // Were: the extra elements silently dropped (16 of 16 cases).
    let camera = |line: &str| {
        common::edit(
            BASE,
            "angle_from_vertical_deg = 30\ndistance_m = 0.4\n",
            line,
        )
    };
    let cases = [
        camera("position_m = [0, -0.3, 0.35, 99]\n"),
        camera("position_m = [0, -0.3]\n"),
        camera("angle_from_vertical_deg = 30\ndistance_m = 0.4\ntarget_m = [0, 0, 0.05, 1]\n"),
        camera("position_m = [0, -0.3, 0.35]\nlook_at_m = [0, 0, 0, 0]\n"),
        format!("{BASE}[table]\nalbedo_rgb = [0.1, 0.2, 0.3, 0.4]\n"),
        format!("{BASE}[table]\nchecker_albedo_rgb = [0.1, 0.2]\n"),
        format!("{BASE}[container.glaze]\nalbedo_rgb = [0.1, 0.2, 0.3, 0.4]\n"),
        format!("{BASE}[environment]\nradiance_rgb = [0.1, 0.2, 0.3, 0.4]\n"),
        format!("{BASE}[[light]]\nkind = \"point\"\nposition_m = [0, 0, 1, 2]\nintensity_w_sr = [1, 1, 1]\n"),
        format!("{BASE}[[light]]\nkind = \"point\"\nintensity_w_sr = [1, 1, 1, 1]\nposition_m = [0, 0, 1]\n"),
        format!("{BASE}[[light]]\nkind = \"area\"\ncenter_m = [0, 0, 1]\nsize_m = [1, 1, 1]\nradiance_w_sr_m2 = [1, 1, 1]\n"),
        format!("{BASE}[[light]]\nkind = \"area\"\ncenter_m = [0, 0, 1]\nsize_m = [1, 1]\nradiance_w_sr_m2 = [1, 1, 1, 1]\n"),
    ];
    for text in &cases {
        let e = refuse(text);
        // The error sits on the offending array's own line.
        let bad = text
            .lines()
            .position(|l| {
                l.contains('[') && !l.starts_with('[') && {
                    let n = l.matches(',').count() + 1;
                    let want = if l.starts_with("size_m") { 2 } else { 3 };
                    n != want
                }
            })
            .unwrap()
            + 1;
        assert!(
            e.starts_with(&format!("hostile.toml:{bad}:")),
            "line {bad}: {e}"
        );
        assert!(
            e.contains("invalid length") && e.contains("expected an array of exactly"),
            "{e}"
        );
    }
}

const SWEEP: &str = r#"[sweep]
name = "hostile"
seed = 1

[axes]
containers = [
  { kind = "mug" },
  { kind = "pot" },
]
liquids = ["water", "milk"]
fill_fractions = [0.5]
runs = 1
views_per_run = 1
"#;

/// Writes `text` as a sweep file and loads it.
fn load_sweep(text: &str) -> (tempfile::TempDir, std::path::PathBuf, anyhow::Result<Sweep>) {
    let (dir, path) = common::scene_file("hostile_sweep.toml", text);
    let s = Sweep::load(&path);
    (dir, path, s)
}

fn sweep_error(text: &str) -> String {
    match load_sweep(text).2 {
        Ok(_) => panic!("sweep accepted:\n{text}"),
        Err(e) => format!("{e:#}"),
    }
}

#[test]
fn sweep_arrays_of_the_wrong_length_and_unknown_keys_are_refused() {
    let with = |extra: &str| format!("{SWEEP}{extra}");
    let cases = [
        (
            with("[path]\ndistance_m = [0.6, 0.7, 0.8]\n"),
            "distance_m",
            "invalid length 3",
        ),
        (
            common::edit(
                SWEEP,
                "fill_fractions = [0.5]",
                "fill_fractions = { uniform = [0.2, 0.4, 1.0], count = 2 }",
            ),
            "fill_fractions",
            "invalid length 3",
        ),
        (
            common::edit(
                SWEEP,
                "fill_fractions = [0.5]",
                "fill_fractions = { uniform = [0.2, 1.0], count = 4, seed = 3 }",
            ),
            "fill_fractions",
            "unknown field `seed`, expected one of `uniform`, `count`, `stratified`",
        ),
        (
            with("[sequence]\nframes = 10\npush = \"human\"\ndistance_m = [0.01, 0.02, 0.03]\n"),
            "distance_m = [0.01",
            "invalid length 3",
        ),
    ];
    for (text, key, problem) in &cases {
        let e = sweep_error(text);
        let at = format!("hostile_sweep.toml:{}:", line_of(text, key));
        assert!(
            e.contains(&at) && e.contains(problem),
            "{at} {problem}: {e}"
        );
    }
}

#[test]
fn sweep_counts_are_checked_before_any_allocation() {
    // Was: 16 GB allocated (SIGABRT) before max_samples was looked at; 3e8 spent 1.2 GB.
    for count in ["4000000000", "300000000"] {
        let text = common::edit(
            SWEEP,
            "fill_fractions = [0.5]",
            &format!("fill_fractions = {{ uniform = [0.2, 1.0], count = {count} }}"),
        );
        let t = Instant::now();
        let e = sweep_error(&text);
        assert!(
            e.contains(&format!(
                "hostile_sweep.toml:{}:1: axes.fill_fractions: {count} fill levels; at most 100000",
                line_of(&text, "fill_fractions")
            )),
            "{e}"
        );
        assert!(t.elapsed() < Duration::from_secs(2), "{:?}", t.elapsed());
    }
    // The product of the axes, with checked multiplication: 2·2·1·4e9·4e9 overflows u64.
    let text = common::edit(
        &common::edit(SWEEP, "views_per_run = 1", "views_per_run = 4000000000"),
        "runs = 1\n",
        "runs = 4000000000\n",
    );
    let e = sweep_error(&text);
    assert!(
        e.contains(
            "axes: the axes expand to more than 2^64 samples; no sweep may exceed 4294967296"
        ),
        "{e}"
    );
    let text = common::edit(SWEEP, "runs = 1", "runs = 2000000000");
    let e = sweep_error(&text);
    assert!(e.contains("expand to 8000000000 samples"), "{e}");
}

#[test]
fn a_per_sample_error_names_the_sweep_file_and_the_line_of_its_key() {
    // Was: reported at `:7:8` of the generated scene.
    let text = common::edit(SWEEP, "{ kind = \"pot\" }", "{ kind = \"cup\" }");
    let (_dir, _path, s) = load_sweep(&text);
    let s = s.unwrap();
    // Sample 2 is the second container with the first liquid.
    let spec = s.sample(2);
    assert_eq!(spec.container, 1);
    let e = format!("{:#}", s.load_sample_scene(&spec).err().unwrap());
    let line = line_of(&text, "{ kind = \"cup\" }");
    assert!(
        e.contains(&format!(
            "hostile_sweep.toml:{line}:5: axes.containers[1].kind: unknown variant `cup`"
        )),
        "{e}"
    );
    assert!(e.contains("(sample 2: cup water"), "{e}");
    assert!(e.contains("scene field container.kind"), "{e}");

    // A value from [base] is located at its key in [base].
    let text = format!("{SWEEP}\n[base]\ncamera = {{ fx_px = 1e-30 }}\n");
    let (_dir, _path, s) = load_sweep(&text);
    let s = s.unwrap();
    let e = format!("{:#}", s.load_sample_scene(&s.sample(0)).err().unwrap());
    let line = line_of(&text, "camera = {");
    assert!(
        e.contains(&format!(
            "hostile_sweep.toml:{line}:12: base.camera.fx_px: must lie in [32, 32000] px"
        )),
        "{e}"
    );
}

#[test]
fn slosh_errors_carry_line_and_column() {
    let text = format!("{BASE}\n[slosh]\npush = \"human\"\nduration_s = 100\n");
    let e = refuse(&text);
    assert!(
        e.starts_with(&format!(
            "hostile.toml:{}:1: slosh.duration_s: must lie in (0, 30] s (got 100)",
            line_of(&text, "duration_s")
        )),
        "{e}"
    );
    let text = format!("{BASE}\n[slosh]\npush = \"robot\"\ndirection_deg = 1e30\n");
    let e = refuse(&text);
    assert!(
        e.starts_with(&format!(
            "hostile.toml:{}:1: slosh.direction_deg: must lie in [-3600, 3600]",
            line_of(&text, "direction_deg")
        )),
        "{e}"
    );
    // Errors the model finds later (an empty container) point at the [slosh] table.
    let text = common::edit(BASE, "fill_fraction = 0.5", "fill_fraction = 0.0")
        + "\n[slosh]\npush = \"human\"\n";
    let scene = scene::load_text(
        &text,
        Path::new("hostile.toml"),
        Path::new("."),
        &Overrides::default(),
    )
    .unwrap();
    let e = liquidsim::slosh::sequence::SloshPlan::for_scene(&scene)
        .err()
        .unwrap()
        .to_string();
    let at = format!("hostile.toml:{}:", line_of(&text, "[slosh]"));
    assert!(e.starts_with(&at), "{e}");
    assert!(
        e.ends_with(": slosh: the container is empty: nothing sloshes"),
        "{e}"
    );
}

#[test]
fn user_strings_are_echoed_short_and_escaped() {
    // Was: a 900 KB liquid name echoed whole, control and bidi characters printed raw.
    let long = "x".repeat(900_000);
    let e = refuse(&common::edit(BASE, "\"water\"", &format!("\"{long}\"")));
    assert!(e.len() < 600, "{} bytes", e.len());
    assert!(
        e.contains(&format!(
            "unknown liquid `{}… (900000 characters)`",
            "x".repeat(60)
        )),
        "{}",
        &e[..e.len().min(300)]
    );
    let e = refuse(&common::edit(
        BASE,
        "\"water\"",
        "\"wa\\u202Eter\\u001b[2J\"",
    ));
    assert!(
        e.contains("unknown liquid `wa\\u{202e}ter\\u{1b}[2J`"),
        "{e}"
    );
    assert!(!e.contains('\u{202E}') && !e.contains('\u{1b}'), "{e}");
    // A key is user text too: toml's "unknown field" message quotes it.
    let e = refuse(&format!(
        "{BASE}[table]\n\"\\u202E{}\" = 1\n",
        "k".repeat(100)
    ));
    assert!(e.contains("unknown field `\\u{202e}kkkk"), "{e}");
    assert!(e.contains("… (101 characters)`"), "{e}");
    // In a sweep as well.
    let e = sweep_error(&common::edit(SWEEP, "\"milk\"", "\"mi\\u202Elk\""));
    assert!(e.contains("unknown liquid \"mi\\u{202e}lk\""), "{e}");
}

#[test]
fn devices_and_pipes_are_read_only_up_to_the_size_limit() {
    // Was: `render /dev/zero` grew to 4 GB.
    let t = Instant::now();
    let e = scene::load(Path::new("/dev/zero"), &Overrides::default())
        .err()
        .unwrap()
        .to_string();
    assert_eq!(
        e,
        format!(
            "/dev/zero: larger than the limit of {} bytes (read stopped there; pipes and devices count too)",
            scene::MAX_SCENE_BYTES
        )
    );
    let e = format!("{:#}", Sweep::load(Path::new("/dev/zero")).err().unwrap());
    assert!(
        e.starts_with("/dev/zero: larger than the limit of 1048576 bytes"),
        "{e}"
    );
    assert!(t.elapsed() < Duration::from_secs(5));
}

#[test]
fn a_scene_on_standard_input_fed_forever_is_refused() {
    // `yes | liquidsim render /dev/stdin`: the reader stops after the limit.
    let out = tempfile::tempdir().unwrap();
    let mut child = Command::new(env!("CARGO_BIN_EXE_liquidsim"))
        .args(["render", "/dev/stdin", "--quiet", "--out"])
        .arg(out.path().join("s"))
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let mut stdin = child.stdin.take().unwrap();
    let feeder = std::thread::spawn(move || {
        let line = b"y\n".repeat(4096);
        // Stops when the reader closes the pipe; 64 MiB at most either way.
        for _ in 0..8192 {
            if stdin.write_all(&line).is_err() {
                return;
            }
        }
    });
    let o = child.wait_with_output().unwrap();
    feeder.join().unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success());
    assert!(
        err.contains("/dev/stdin: larger than the limit of 1048576 bytes"),
        "{err}"
    );
    assert!(!out.path().join("s").exists());
}

#[test]
fn a_pattern_png_too_large_for_memory_is_refused_from_its_header() {
    // A PNG header claiming 100000 x 100000 texels (10¹⁰) and no pixel data.
    let mut png = b"\x89PNG\r\n\x1a\n".to_vec();
    let mut ihdr = b"IHDR".to_vec();
    ihdr.extend(100_000u32.to_be_bytes());
    ihdr.extend(100_000u32.to_be_bytes());
    ihdr.extend([16, 0, 0, 0, 0]); // 16-bit grey
    png.extend((ihdr.len() as u32 - 4).to_be_bytes());
    png.extend(&ihdr);
    png.extend(crc32(&ihdr).to_be_bytes());
    // An empty IDAT and IEND: decoders read the header up to the first data chunk.
    for chunk in [&b"IDAT"[..], &b"IEND"[..]] {
        png.extend(0u32.to_be_bytes());
        png.extend(chunk);
        png.extend(crc32(chunk).to_be_bytes());
    }
    let (dir, path) = common::scene_file(
        "scene.toml",
        &format!("{BASE}[sensor]\npattern_png = \"huge.png\"\n"),
    );
    std::fs::write(dir.path().join("huge.png"), &png).unwrap();
    let e = scene::load(&path, &Overrides::default())
        .err()
        .unwrap()
        .to_string();
    assert!(
        e.contains("sensor.pattern_png: ")
            && e.contains(
                "huge.png: the pattern is 100000x100000 = 10000000000 texels; at most 67108864"
            ),
        "{e}"
    );
}

/// CRC-32 (PNG's) of `bytes`.
fn crc32(bytes: &[u8]) -> u32 {
    let mut c = 0xffff_ffffu32;
    for &b in bytes {
        c ^= b as u32;
        for _ in 0..8 {
            c = if c & 1 != 0 {
                0xedb8_8320 ^ (c >> 1)
            } else {
                c >> 1
            };
        }
    }
    !c
}

#[test]
fn every_shipped_scene_and_sweep_still_loads() {
    let root = common::root();
    let mut n = 0;
    for dir in ["scenes", "scenes/sweeps"] {
        let mut files: Vec<_> = std::fs::read_dir(root.join(dir))
            .unwrap()
            .map(|e| e.unwrap().path())
            .filter(|p| p.extension().is_some_and(|x| x == "toml"))
            .collect();
        files.sort();
        for f in files {
            if dir == "scenes" {
                let ov = Overrides {
                    width_px: Some(32),
                    height_px: Some(24),
                    spp: Some(1),
                    seed: None,
                };
                scene::load(&f, &ov).unwrap_or_else(|e| panic!("{e}"));
            } else {
                let s = Sweep::load(&f).unwrap_or_else(|e| panic!("{e:#}"));
                // The first and last sample's scene parse under the strict rules.
                for k in [0, s.len() - 1] {
                    let text = s.scene_text(&s.sample(k));
                    toml::from_str::<liquidsim::scene::SceneDesc>(&text)
                        .unwrap_or_else(|e| panic!("{}: sample {k}: {e}", f.display()));
                }
            }
            n += 1;
        }
    }
    assert_eq!(n, 23);
}
