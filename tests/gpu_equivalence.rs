//! The GPU backend against the CPU oracle on the shipped scenes, each seen by the Kinect v1
//! profile in both depth modes: ground-truth depth within 1e-4 m and labels equal on ≥ 99.9 % of
//! pixels, sensor depth equal on ≥ 99 % of the pixels either backend finds valid, and the IR
//! images within a stated mean absolute error.
//!
//! Needs a GPU adapter: in CI (`LIQUIDSIM_CI` set by `.ci/run`, which installs lavapipe and sets
//! `WGPU_BACKEND=vulkan`) a missing adapter fails the test; elsewhere the test prints a notice and
//! returns.

mod common;

use liquidsim::geometry::free_surface::RadialWaves;
use liquidsim::geometry::FreeSurface;
use liquidsim::gpu::rgb::GpuRgb;
use liquidsim::gpu::sensor::GpuSensor;
use liquidsim::gpu::GpuContext;
use liquidsim::scene::Scene;
use liquidsim::sensor::rgb::{self, ground_truth, RayCounter};

fn gpu() -> Option<GpuContext> {
    match GpuContext::open(false) {
        Ok(ctx) => {
            eprintln!("GPU tests on {}", ctx.describe());
            Some(ctx)
        }
        Err(e) if std::env::var_os("LIQUIDSIM_CI").is_some() => {
            panic!("LIQUIDSIM_CI is set but the GPU backend is unavailable: {e}")
        }
        Err(e) => {
            eprintln!("notice: GPU equivalence tests skipped ({e})");
            None
        }
    }
}

/// A shipped scene with the Kinect v1 added (if it has no sensor) in `mode`.
fn shipped_with_sensor(name: &str, mode: &str) -> Scene {
    let root = common::root();
    let mut text = std::fs::read_to_string(root.join("scenes").join(name)).unwrap();
    // Absolute asset paths: the scene is loaded from a temporary folder.
    text = text.replace(
        "path = \"../assets/",
        &format!("path = \"{}/assets/", root.display()),
    );
    if text.contains("[sensor]") {
        text = text.replace("depth_mode = \"block_matching\"", "");
        text = text.replace("[sensor]", &format!("[sensor]\ndepth_mode = \"{mode}\""));
    } else {
        text += &format!("\n[sensor]\ndepth_mode = \"{mode}\"\n");
    }
    common::load_text(&text, 64, 48, 1)
}

struct Agreement {
    gt_close: f64,
    labels_equal: f64,
    depth_equal: f64,
    depth_valid_cpu: f64,
    ir_mae: f64,
    ir_mean: f64,
    ir_off_by_one: f64,
}

fn compare(ctx: &GpuContext, scene: &Scene) -> Agreement {
    let sl = scene.sensor.as_ref().unwrap();
    let cpu = sl.capture(&scene.world, scene.surface.as_ref());
    let mut gpu = GpuSensor::new(ctx, &scene.world, sl, scene.surface.as_ref()).unwrap();
    let g = gpu.capture(sl.ir.frame).unwrap();
    let k = sl.rig.ir.intrinsics;
    let n = (k.width * k.height) as usize;
    let (mut gt_close, mut labels_equal) = (0usize, 0usize);
    for v in 0..k.height {
        for u in 0..k.width {
            let i = (v * k.width + u) as usize;
            let (z, label) = ground_truth(&scene.world, &sl.rig.ir, u as f32, v as f32);
            gt_close += ((z - g.depth_gt[i]).abs() <= 1e-4) as usize;
            labels_equal += (label == g.labels[i]) as usize;
        }
    }
    let (mut either, mut equal, mut valid_cpu) = (0usize, 0usize, 0usize);
    for (a, b) in cpu.depth.z.iter().zip(&g.frame.depth.z) {
        valid_cpu += (*a > 0.0) as usize;
        if *a > 0.0 || *b > 0.0 {
            either += 1;
            // Equal: the same disparity level (depths from one level agree to f32 rounding).
            equal += ((a - b).abs() <= 1e-5 * a.max(*b)) as usize;
        }
    }
    let ir_mae = cpu
        .ir
        .values
        .iter()
        .zip(&g.frame.ir.values)
        .map(|(a, b)| (a - b).abs() as f64)
        .sum::<f64>()
        / n as f64;
    let ir_mean = cpu.ir.values.iter().map(|&a| a as f64).sum::<f64>() / n as f64;
    let ir_off_by_one = cpu
        .ir
        .values
        .iter()
        .zip(&g.frame.ir.values)
        .filter(|(a, b)| (*a - *b).abs() > 1.0)
        .count() as f64
        / n as f64;
    Agreement {
        gt_close: gt_close as f64 / n as f64,
        labels_equal: labels_equal as f64 / n as f64,
        depth_equal: if either == 0 {
            1.0
        } else {
            equal as f64 / either as f64
        },
        depth_valid_cpu: valid_cpu as f64 / n as f64,
        ir_mae,
        ir_mean,
        ir_off_by_one,
    }
}

#[test]
fn gpu_sensor_frames_match_the_cpu_on_the_shipped_scenes() {
    let Some(ctx) = gpu() else { return };
    let scenes = [
        ("kinect_mug_water.toml", "block_matching"),
        ("kinect_mug_water.toml", "ideal"),
        ("mug_water.toml", "ideal"),
        ("mug_milk.toml", "block_matching"),
        ("mug_olive_oil.toml", "ideal"),
        ("mug_cola.toml", "ideal"),
        ("pot_cream.toml", "ideal"),
        ("bowl_buttermilk.toml", "block_matching"),
        ("gltf_mug_water.toml", "ideal"),
    ];
    for (name, mode) in scenes {
        let scene = shipped_with_sensor(name, mode);
        let a = compare(&ctx, &scene);
        eprintln!(
            "{name} {mode}: gt {:.5}, labels {:.5}, depth equal {:.5} (cpu valid {:.3}), IR MAE {:.4} of mean {:.1}, {:.5} of pixels off by > 1",
            a.gt_close, a.labels_equal, a.depth_equal, a.depth_valid_cpu, a.ir_mae, a.ir_mean, a.ir_off_by_one
        );
        assert!(a.gt_close >= 0.999, "{name}: ground truth {}", a.gt_close);
        assert!(a.labels_equal >= 0.999, "{name}: labels {}", a.labels_equal);
        assert!(
            a.depth_equal >= 0.99,
            "{name} {mode}: depth {}",
            a.depth_equal
        );
        // IR, 10-bit units: the kernels run the CPU's arithmetic in f32 on the same random
        // streams, so only rounding (fused multiply-adds, the GPU's exp/log/cos within their ulp
        // bounds) and the rare sub-pixel sample that rounds onto another triangle differ. Bound:
        // a mean error below one step of the 16-bit `ir.png` (1/64 of a 10-bit unit), and at most
        // 0.1 % of pixels apart by more than one unit (a silhouette sample or a noise draw
        // accepted on the other side of a rejection test).
        assert!(a.ir_mae <= 1.0 / 64.0, "{name}: IR MAE {}", a.ir_mae);
        assert!(
            a.ir_off_by_one <= 1e-3,
            "{name}: {} of IR pixels off",
            a.ir_off_by_one
        );
    }
}

#[test]
fn gpu_rgb_frames_match_the_cpu_on_the_shipped_scenes() {
    let Some(ctx) = gpu() else { return };
    let root = common::root();
    // 4 spp on every scene; 16 spp on the one whose shadow rays graze the inner wall under
    // water (where llvmpipe's SIMD lanes once diverged: see gpu::world::TraceGroup).
    for (name, spp) in [
        ("mug_water.toml", 4),
        ("mug_milk.toml", 4),
        ("mug_olive_oil.toml", 4),
        ("mug_cola.toml", 4),
        ("pot_cream.toml", 4),
        ("bowl_buttermilk.toml", 4),
        ("gltf_mug_water.toml", 4),
        ("kinect_mug_water.toml", 16),
    ] {
        let scene = common::load(&root.join("scenes").join(name), 320, 240, spp);
        let cpu = rgb::render(
            &scene.world,
            &scene.camera,
            &scene.rgb,
            &RayCounter::default(),
            &|| {},
        );
        let mut kernel = GpuRgb::new(&ctx, &scene.world, &scene.camera, &scene.rgb).unwrap();
        let gpu = kernel.render(&|| {}).unwrap();
        let n = cpu.labels.len();
        let gt_close = cpu
            .depth_gt
            .iter()
            .zip(&gpu.depth_gt)
            .filter(|(a, b)| (*a - *b).abs() <= 1e-4)
            .count() as f64
            / n as f64;
        let labels = cpu
            .labels
            .iter()
            .zip(&gpu.labels)
            .filter(|(a, b)| a == b)
            .count() as f64
            / n as f64;
        let channels: Vec<i32> = cpu
            .rgb
            .iter()
            .zip(&gpu.rgb)
            .flat_map(|(a, b)| (0..3).map(move |c| a[c] as i32 - b[c] as i32))
            .collect();
        let mae = channels.iter().map(|d| d.abs() as f64).sum::<f64>() / channels.len() as f64;
        let far = channels.iter().filter(|d| d.abs() > 1).count() as f64 / channels.len() as f64;
        let mean = cpu.rgb.iter().flatten().map(|&c| c as f64).sum::<f64>() / (3 * n) as f64;
        let gmean = gpu.rgb.iter().flatten().map(|&c| c as f64).sum::<f64>() / (3 * n) as f64;
        let exact = channels.iter().filter(|d| **d == 0).count();
        eprintln!("{name}: gt {gt_close:.5}, labels {labels:.5}, RGB MAE {mae:.6} of mean {mean:.1} (gpu {gmean:.1}), {far:.5} of channels off by > 1, {} of {} exact", exact, channels.len());
        assert!(gt_close >= 0.999, "{name}: ground truth {gt_close}");
        assert!(labels >= 0.999, "{name}: labels {labels}");
        // 8-bit sRGB: the kernel runs the CPU's transport on the same random streams, so only
        // rounding differs (fused multiply-adds; exp, pow and cos within the GPU's ulp bounds).
        // That flips the 8-bit rounding of an occasional channel by one step and, rarely, sends a
        // sample across a silhouette or the critical angle. Bound: mean error ≤ 0.02 steps and at
        // most 0.1 % of channels apart by more than one step.
        assert!(mae <= 0.02, "{name}: RGB MAE {mae}");
        assert!(
            far <= 1e-3,
            "{name}: {far} of RGB channels off by more than one step"
        );
        assert!(
            (gmean - mean).abs() < 0.05,
            "{name}: mean {gmean} vs {mean}"
        );
    }
}

#[test]
fn a_gpu_sequence_equals_its_frames_captured_one_by_one() {
    let Some(ctx) = gpu() else { return };
    let scene = shipped_with_sensor("kinect_mug_water.toml", "ideal");
    let sl = scene.sensor.as_ref().unwrap();
    let mut kernels = GpuSensor::new(&ctx, &scene.world, sl, scene.surface.as_ref()).unwrap();
    kernels.set_ir_spp(1);
    let frames = [3u32, 7, 11];
    let mut streamed = Vec::new();
    kernels
        .capture_sequence(&frames, |f, c| streamed.push((f, c)))
        .unwrap();
    assert_eq!(streamed.iter().map(|(f, _)| *f).collect::<Vec<_>>(), frames);
    for (f, c) in &streamed {
        let single = kernels.capture(*f).unwrap();
        assert_eq!(c.frame.ir.values, single.frame.ir.values, "frame {f}");
        assert_eq!(c.frame.depth.z, single.frame.depth.z, "frame {f}");
        assert_eq!(c.labels, single.labels, "frame {f}");
    }
    // The noise is keyed by the frame: consecutive frames differ.
    assert_ne!(streamed[0].1.frame.ir.values, streamed[1].1.frame.ir.values);
}

/// `scene` with its flat water surface replaced by a sloshing one: the m = 1 mode's shape
/// J₁(1.8412 r/R), `wall_mm` high at the wall, crest towards `direction` (radians).
fn sloshing(mut scene: Scene, wall_mm: f64, direction: f32) -> Scene {
    let (z, radius) = (scene.fill.surface_z_m, scene.fill.surface_radius_m as f64);
    // J₁ by its series (enough terms for x ≤ 2).
    let j1 = |x: f64| {
        (0..8)
            .fold((0.0, x / 2.0), |(sum, term), k| {
                let next = -term * x * x / (4.0 * (k as f64 + 1.0) * (k as f64 + 2.0));
                (sum + term, next)
            })
            .0
    };
    let amplitude = move |r: f64| 1e-3 * wall_mm * j1(1.8412 * r / radius) / j1(1.8412);
    let waves = RadialWaves::from_profile(amplitude, (radius * 1.05) as f32, direction, 512);
    scene
        .set_surface(FreeSurface::Waves {
            z_m: z,
            waves: std::sync::Arc::new(waves),
        })
        .unwrap();
    scene
}

#[test]
fn gpu_sensor_frames_match_the_cpu_across_a_sloshing_surface() {
    let Some(ctx) = gpu() else { return };
    // Water (the pattern refracts through the moving surface onto the bottom) with waves of
    // 4 mm at the wall: the connection's Newton solve on both backends.
    for mode in ["ideal", "block_matching"] {
        let flat = shipped_with_sensor("kinect_mug_water.toml", mode);
        let flat_depth = flat
            .sensor
            .as_ref()
            .unwrap()
            .capture_depth(&flat.world, flat.surface.as_ref());
        let scene = sloshing(flat, 4.0, 0.7);
        let a = compare(&ctx, &scene);
        eprintln!(
            "sloshing water {mode}: gt {:.5}, labels {:.5}, depth equal {:.5} (cpu valid {:.3}), IR MAE {:.4} of mean {:.1}, {:.5} of pixels off by > 1",
            a.gt_close, a.labels_equal, a.depth_equal, a.depth_valid_cpu, a.ir_mae, a.ir_mean, a.ir_off_by_one
        );
        assert!(a.gt_close >= 0.999 && a.labels_equal >= 0.999);
        assert!(a.depth_equal >= 0.99, "{mode}: depth {}", a.depth_equal);
        assert!(a.ir_mae <= 1.0 / 64.0, "{mode}: IR MAE {}", a.ir_mae);
        assert!(a.ir_off_by_one <= 1e-3, "{mode}: {}", a.ir_off_by_one);
        // The waves move the refracted pattern: the depth differs from the flat surface's.
        let sl = scene.sensor.as_ref().unwrap();
        let waved = sl.capture_depth(&scene.world, scene.surface.as_ref());
        let changed = waved
            .z
            .iter()
            .zip(&flat_depth.z)
            .filter(|(a, b)| a != b)
            .count();
        let liquid = (0..sl.rig.ir.intrinsics.height)
            .flat_map(|v| (0..sl.rig.ir.intrinsics.width).map(move |u| (u, v)))
            .filter(|&(u, v)| {
                ground_truth(&scene.world, &sl.rig.ir, u as f32, v as f32).1
                    == liquidsim::geometry::Label::LiquidSurface as u8
            })
            .count();
        eprintln!("{mode}: {liquid} pixels see the liquid, the waves changed {changed}");
        assert!(
            changed * 2 > liquid,
            "{mode}: the waves changed {changed} of {liquid} pixels"
        );
    }
}

#[test]
fn a_gpu_sensor_moved_to_the_next_frames_world_equals_a_fresh_one() {
    let Some(ctx) = gpu() else { return };
    let first = sloshing(
        shipped_with_sensor("kinect_mug_water.toml", "ideal"),
        3.0,
        0.0,
    );
    let second = sloshing(
        shipped_with_sensor("kinect_mug_water.toml", "ideal"),
        -2.0,
        1.2,
    );
    let sl = first.sensor.as_ref().unwrap();
    let mut moved = GpuSensor::new(&ctx, &first.world, sl, first.surface.as_ref()).unwrap();
    let before = moved.capture(0).unwrap();
    moved
        .set_world(&second.world, second.surface.as_ref())
        .unwrap();
    let after = moved.capture(0).unwrap();
    let fresh = GpuSensor::new(&ctx, &second.world, sl, second.surface.as_ref())
        .unwrap()
        .capture(0)
        .unwrap();
    assert_eq!(after.frame.depth.z, fresh.frame.depth.z);
    assert_eq!(after.frame.ir.values, fresh.frame.ir.values);
    assert_eq!(after.labels, fresh.labels);
    assert_ne!(before.frame.depth.z, after.frame.depth.z);
    // And back to a flat surface (the waves table shrinks to its header).
    let flat = shipped_with_sensor("kinect_mug_water.toml", "ideal");
    moved.set_world(&flat.world, flat.surface.as_ref()).unwrap();
    let cpu = sl.capture_depth(&flat.world, flat.surface.as_ref());
    let gpu = moved.capture(0).unwrap();
    let equal = cpu
        .z
        .iter()
        .zip(&gpu.frame.depth.z)
        .filter(|(a, b)| (*a - *b).abs() <= 1e-5 * a.max(**b))
        .count();
    assert!(
        equal as f64 >= 0.99 * cpu.z.len() as f64,
        "{equal} of {}",
        cpu.z.len()
    );
}

#[test]
fn a_sloshing_water_sequence_renders_alike_on_both_backends() {
    let Some(ctx) = gpu() else { return };
    use liquidsim::dataset::formats::read_depth_exr;
    use liquidsim::pipeline::{render_sequence, SequenceOptions, SequenceOutputs};
    // Water pushed 5 mm: the pattern reaches the bottom through the moving surface. Frames 12–17
    // (0.4–0.57 s) are after the push, with the waves at full height.
    let text = std::fs::read_to_string(common::root().join("scenes/slosh_bench_qvga.toml"))
        .unwrap()
        .replace("name = \"milk\"", "name = \"water\"")
        .replace(
            "ir_width_px = 320\nir_height_px = 240",
            "ir_width_px = 160\nir_height_px = 120",
        )
        .replace("depth_mode = \"block_matching\"", "depth_mode = \"ideal\"");
    let (dir, path) = common::scene_file("scene.toml", &text);
    let opts = SequenceOptions {
        frames: 18,
        fps: 30.0,
        outputs: SequenceOutputs::Depth,
    };
    let out = |name: &str| dir.path().join(name);
    let load = || liquidsim::scene::load(&path, &Default::default()).unwrap();
    render_sequence(&mut load(), &path, &out("cpu"), &opts, None, &|| {}).unwrap();
    render_sequence(&mut load(), &path, &out("gpu"), &opts, Some(&ctx), &|| {}).unwrap();
    let (mut either, mut equal, mut moved) = (0usize, 0usize, 0usize);
    let first = read_depth_exr(&out("cpu").join("frames/00000/depth.exr"))
        .unwrap()
        .2;
    for k in 12..18 {
        let frame = |side: &str| {
            read_depth_exr(&out(side).join(format!("frames/{k:05}/depth.exr")))
                .unwrap()
                .2
        };
        let (cpu, gpu) = (frame("cpu"), frame("gpu"));
        for ((a, b), z0) in cpu.iter().zip(&gpu).zip(&first) {
            if *a > 0.0 || *b > 0.0 {
                either += 1;
                equal += ((a - b).abs() <= 1e-5 * a.max(*b)) as usize;
            }
            moved += (a != z0) as usize;
        }
    }
    let meta: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(out("gpu").join("frames/00012/meta.json")).unwrap(),
    )
    .unwrap();
    eprintln!(
        "sloshing sequence: {equal} of {either} depths equal, {moved} moved; gpu meta backend {}",
        meta["backend"]
    );
    assert_eq!(meta["backend"]["sensor"], "gpu");
    assert!(equal as f64 >= 0.99 * either as f64, "{equal} of {either}");
    assert!(moved > 100, "the surface moved only {moved} depths");
}
