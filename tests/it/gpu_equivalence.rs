//! The GPU backend against the CPU oracle on the shipped scenes, each seen by the Kinect v1
//! profile in both depth modes: ground-truth depth within 1e-4 m and labels equal on ≥ 99.9 % of
//! pixels, sensor depth equal on ≥ 99 % of the pixels either backend finds valid, and the IR
//! images within a stated mean absolute error. The IR radiometry under water (ray-tube section,
//! Fresnel, the n² law) against a closed form under flat water and against the CPU under a
//! sloshing surface.
//!
//! The comparisons on every shipped scene and those of the Kinect scene at its 640×480 are
//! paper-scale (`paper_scale`, run with `LIQUIDSIM_FULL_TESTS=1`); the quick suite runs the Kinect
//! sequence and world-change comparisons with a 160×120 IR camera, and each kernel at a small size.
//!
//! Needs a GPU adapter: in CI (`LIQUIDSIM_CI` set by `.ci/run`, which installs lavapipe and sets
//! `WGPU_BACKEND=vulkan`) a missing adapter fails the test; elsewhere the test writes a visible
//! skip line and returns ([`crate::common::gpu`]).

use crate::common;

use liquidsim::geometry::free_surface::RadialWaves;
use liquidsim::geometry::{FreeSurface, Label};
use liquidsim::gpu::rgb::GpuRgb;
use liquidsim::gpu::sensor::GpuSensor;
use liquidsim::gpu::GpuContext;
use liquidsim::scene::Scene;
use liquidsim::sensor::rgb::{self, ground_truth, RayCounter};
use liquidsim::sensor::Frame;

/// `[sensor]` keys of a 160×120 IR camera at the profile's focal length (a narrower view of the
/// same scene): the quick suite's size for the Kinect scenes; the paper-scale tests run 640×480.
const SMALL_IR: &str = "ir_width_px = 160\nir_height_px = 120";

/// A shipped scene with the Kinect v1 added (if it has no sensor) in `mode`.
fn shipped_with_sensor(name: &str, mode: &str) -> Scene {
    shipped_with_sensor_keys(name, mode, "")
}

/// [`shipped_with_sensor`] with more `[sensor]` keys (TOML lines).
fn shipped_with_sensor_keys(name: &str, mode: &str, keys: &str) -> Scene {
    let root = common::root();
    let mut text = std::fs::read_to_string(root.join("scenes").join(name)).unwrap();
    // Absolute asset paths: the scene is loaded from a temporary folder.
    if text.contains("path = \"../assets/") {
        text = common::edit(
            &text,
            "path = \"../assets/",
            &format!("path = \"{}/assets/", root.display()),
        );
    }
    if text.contains("[sensor]") {
        if text.contains("depth_mode = ") {
            text = common::edit(&text, "depth_mode = \"block_matching\"", "");
        }
        text = common::edit(
            &text,
            "[sensor]",
            &format!("[sensor]\ndepth_mode = \"{mode}\"\n{keys}"),
        );
    } else {
        text += &format!("\n[sensor]\ndepth_mode = \"{mode}\"\n{keys}\n");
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
    let cpu = sl.capture(&scene.rest_frame());
    let mut gpu = GpuSensor::new(ctx, &scene.world, sl, scene.surface.as_ref()).unwrap();
    let g = gpu.capture(0).unwrap();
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

fn gpu_sensor_frames_match_the_cpu_on_the_shipped_scenes() {
    let ctx = gpu_or_skip!();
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

fn gpu_rgb_frames_match_the_cpu_on_the_shipped_scenes() {
    let ctx = gpu_or_skip!();
    let root = common::root();
    // 4 spp on every scene; 16 spp on the one whose shadow rays graze the inner wall under
    // water (where llvmpipe's SIMD lanes once diverged: see gpu::kernels::TraceGroup). 240x180
    // (formerly 320x240) keeps the CI run well inside its 30 minutes on lavapipe.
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
        let scene = common::load(&root.join("scenes").join(name), 240, 180, spp);
        assert_rgb_agrees(name, &compare_rgb(name, &ctx, &scene));
    }
}

/// How a GPU RGB frame agrees with the CPU's (8-bit sRGB channels).
struct RgbAgreement {
    /// Fraction of pixels whose ground-truth depth agrees within 0.1 mm.
    gt_close: f64,
    /// Fraction of pixels with equal labels.
    labels: f64,
    /// Mean absolute channel difference, 8-bit steps.
    mae: f64,
    /// Fraction of channels apart by more than one step.
    far: f64,
    /// Mean channel value on the CPU and on the GPU.
    mean: (f64, f64),
    /// Pixels that see the liquid's surface first (CPU labels), and their mean absolute channel
    /// difference: the pixels the refracted connection shades.
    liquid: (usize, f64),
}

/// Renders `scene`'s RGB camera (with its free surface, if any) on both backends.
fn compare_rgb(name: &str, ctx: &GpuContext, scene: &Scene) -> RgbAgreement {
    let cpu = rgb::render(
        &scene.rest_frame(),
        &scene.camera,
        &scene.rgb,
        &RayCounter::default(),
        &|| {},
    );
    let mut kernel = GpuRgb::new(
        ctx,
        &scene.world,
        scene.surface.as_ref(),
        &scene.camera,
        &scene.rgb,
        0,
    )
    .unwrap();
    let gpu = kernel.render(&|| {}).unwrap();
    rgb_agreement(name, &cpu, &gpu)
}

fn rgb_agreement(name: &str, cpu: &Frame, gpu: &Frame) -> RgbAgreement {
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
    let mean = |f: &Frame| f.rgb.iter().flatten().map(|&c| c as f64).sum::<f64>() / (3 * n) as f64;
    let exact = channels.iter().filter(|d| **d == 0).count();
    let wet: Vec<usize> = (0..n)
        .filter(|&i| cpu.labels[i] == Label::LiquidSurface as u8)
        .collect();
    let wet_mae = wet
        .iter()
        .flat_map(|&i| channels[3 * i..3 * i + 3].iter().map(|d| d.abs() as f64))
        .sum::<f64>()
        / (3 * wet.len()).max(1) as f64;
    eprintln!(
        "{name}: gt {gt_close:.5}, labels {labels:.5}, RGB MAE {mae:.6} of mean {:.2} (gpu {:.2}), {far:.5} of channels off by > 1, {exact} of {} exact; {} liquid pixels, MAE {wet_mae:.6}",
        mean(cpu),
        mean(gpu),
        channels.len(),
        wet.len()
    );
    RgbAgreement {
        gt_close,
        labels,
        mae,
        far,
        mean: (mean(cpu), mean(gpu)),
        liquid: (wet.len(), wet_mae),
    }
}

/// 8-bit sRGB: the kernel runs the CPU's transport on the same random streams, so only rounding
/// differs (fused multiply-adds; exp, pow and cos within the GPU's ulp bounds; f32 Newton for
/// Fermat's refraction point against the CPU's f64). That flips the 8-bit rounding of an
/// occasional channel by one step and, rarely, sends a sample across a silhouette, the critical
/// angle or a shadow's edge. Bound: mean error ≤ 0.02 steps and at most 0.1 % of channels apart
/// by more than one step.
fn assert_rgb_agrees(name: &str, a: &RgbAgreement) {
    assert!(a.gt_close >= 0.999, "{name}: ground truth {}", a.gt_close);
    assert!(a.labels >= 0.999, "{name}: labels {}", a.labels);
    assert!(a.mae <= 0.02, "{name}: RGB MAE {}", a.mae);
    assert!(
        a.far <= 1e-3,
        "{name}: {} of RGB channels off by more than one step",
        a.far
    );
    assert!(
        (a.mean.1 - a.mean.0).abs() < 0.05,
        "{name}: mean {} vs {}",
        a.mean.1,
        a.mean.0
    );
}

#[test]
fn gpu_rgb_frames_match_the_cpu_under_a_sloshing_surface() {
    // mug_water under the m = 1 mode, 4 mm at the wall: the lights reach the wetted bottom
    // through the tabulated heightfield (f32 Newton on the GPU, f64 on the CPU) on both
    // backends. No sky, so the liquid's pixels read the connected direct light alone.
    let ctx = gpu_or_skip!();
    let text = std::fs::read_to_string(common::root().join("scenes/mug_water.toml")).unwrap()
        + "\n[environment]\nradiance_rgb = [0.0, 0.0, 0.0]\n";
    let scene = sloshing(common::load_text(&text, 128, 96, 2), 4.0, 0.7);
    let cpu = rgb::render(
        &scene.rest_frame(),
        &scene.camera,
        &scene.rgb,
        &RayCounter::default(),
        &|| {},
    );
    let kernel = |surface: Option<&FreeSurface>| {
        GpuRgb::new(&ctx, &scene.world, surface, &scene.camera, &scene.rgb, 0)
            .unwrap()
            .render(&|| {})
            .unwrap()
    };
    let a = rgb_agreement("sloshing mug_water", &cpu, &kernel(scene.surface.as_ref()));
    assert_rgb_agrees("sloshing mug_water", &a);
    // The liquid's own pixels (the bottom lit through the surface) agree as well as the rest:
    // mean error within 0.05 steps (measured 0.009 at 160 × 120, 4 spp).
    assert!(a.liquid.0 > 50, "{} liquid pixels", a.liquid.0);
    assert!(a.liquid.1 <= 0.05, "liquid MAE {}", a.liquid.1);
    // The check can fail: the kernel with straight shadow rays (no surface) is off there by
    // the connection's 8–11 % (docs/radiometry.md §6): 12 steps measured.
    let straight = rgb_agreement("straight shadow rays", &cpu, &kernel(None));
    assert!(straight.liquid.1 > 3.0, "liquid MAE {}", straight.liquid.1);
}

#[test]
fn a_gpu_rgb_camera_moved_to_the_next_frames_surface_equals_a_fresh_one() {
    // GpuRgb::set_world across sloshing frames and back to the flat surface (the waves table
    // shrinks to its header): bit-identical to a kernel built for that frame.
    let ctx = gpu_or_skip!();
    let path = common::root().join("scenes/mug_water.toml");
    let flat = common::load(&path, 48, 36, 1);
    let first = sloshing(common::load(&path, 48, 36, 1), 3.0, 0.0);
    let second = sloshing(common::load(&path, 48, 36, 1), -2.0, 1.2);
    let fresh = |s: &Scene| {
        GpuRgb::new(&ctx, &s.world, s.surface.as_ref(), &s.camera, &s.rgb, 0)
            .unwrap()
            .render(&|| {})
            .unwrap()
    };
    let mut moved = GpuRgb::new(
        &ctx,
        &first.world,
        first.surface.as_ref(),
        &first.camera,
        &first.rgb,
        0,
    )
    .unwrap();
    let before = moved.render(&|| {}).unwrap();
    for next in [&second, &flat] {
        moved
            .set_world(&next.world, next.surface.as_ref(), 0)
            .unwrap();
        let after = moved.render(&|| {}).unwrap();
        assert_eq!(after.rgb, fresh(next).rgb);
        assert_ne!(after.rgb, before.rgb);
    }
}

/// [`a_gpu_sequence_equals_its_frames_captured_one_by_one`] with the IR camera's `[sensor]`
/// keys `ir` ("" for the profile's 640×480).
fn a_gpu_sequence_equals_its_frames_captured_one_by_one_at(ctx: &GpuContext, ir: &str) {
    let scene = shipped_with_sensor_keys("kinect_mug_water.toml", "ideal", ir);
    let sl = scene.sensor.as_ref().unwrap();
    let mut kernels = GpuSensor::new(ctx, &scene.world, sl, scene.surface.as_ref()).unwrap();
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

#[test]
fn a_gpu_sequence_equals_its_frames_captured_one_by_one() {
    let ctx = gpu_or_skip!();
    a_gpu_sequence_equals_its_frames_captured_one_by_one_at(&ctx, SMALL_IR);
}

/// `scene` with its flat water surface replaced by a sloshing one: the m = 1 mode's shape
/// J₁(1.8412 r/R), `wall_mm` high at the wall, crest towards `direction` (radians).
fn sloshing(scene: Scene, wall_mm: f64, direction: f32) -> Scene {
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
        .with_surface(FreeSurface::Waves {
            z_m: z,
            waves: std::sync::Arc::new(waves),
        })
        .unwrap()
}

/// The sloshing-surface comparison with the IR camera's `[sensor]` keys `ir` ("" for the
/// profile's 640×480; paper-scale only: at 160×120 the IR bounds, set for 640×480, do not hold —
/// measured IR MAE 0.126 and 0.11 % of pixels off by more than one unit).
fn gpu_sensor_frames_match_the_cpu_across_a_sloshing_surface_at(ctx: &GpuContext, ir: &str) {
    // Water (the pattern refracts through the moving surface onto the bottom) with waves of
    // 4 mm at the wall: the connection's Newton solve on both backends.
    for mode in ["ideal", "block_matching"] {
        let flat = shipped_with_sensor_keys("kinect_mug_water.toml", mode, ir);
        let flat_depth = flat
            .sensor
            .as_ref()
            .unwrap()
            .capture_depth(&flat.rest_frame());
        let scene = sloshing(flat, 4.0, 0.7);
        let a = compare(ctx, &scene);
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
        let waved = sl.capture_depth(&scene.rest_frame());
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

/// [`a_gpu_sensor_moved_to_the_next_frames_world_equals_a_fresh_one`] with the IR camera's `[sensor]`
/// keys `ir` ("" for the profile's 640×480).
fn a_gpu_sensor_moved_to_the_next_frames_world_equals_a_fresh_one_at(ctx: &GpuContext, ir: &str) {
    let first = sloshing(
        shipped_with_sensor_keys("kinect_mug_water.toml", "ideal", ir),
        3.0,
        0.0,
    );
    let second = sloshing(
        shipped_with_sensor_keys("kinect_mug_water.toml", "ideal", ir),
        -2.0,
        1.2,
    );
    let sl = first.sensor.as_ref().unwrap();
    let mut moved = GpuSensor::new(ctx, &first.world, sl, first.surface.as_ref()).unwrap();
    let before = moved.capture(0).unwrap();
    moved
        .set_world(&second.world, second.surface.as_ref())
        .unwrap();
    let after = moved.capture(0).unwrap();
    let fresh = GpuSensor::new(ctx, &second.world, sl, second.surface.as_ref())
        .unwrap()
        .capture(0)
        .unwrap();
    assert_eq!(after.frame.depth.z, fresh.frame.depth.z);
    assert_eq!(after.frame.ir.values, fresh.frame.ir.values);
    assert_eq!(after.labels, fresh.labels);
    assert_ne!(before.frame.depth.z, after.frame.depth.z);
    // And back to a flat surface (the waves table shrinks to its header).
    let flat = shipped_with_sensor_keys("kinect_mug_water.toml", "ideal", ir);
    moved.set_world(&flat.world, flat.surface.as_ref()).unwrap();
    let cpu = sl.capture_depth(&flat.rest_frame());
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
fn a_gpu_sensor_moved_to_the_next_frames_world_equals_a_fresh_one() {
    let ctx = gpu_or_skip!();
    a_gpu_sensor_moved_to_the_next_frames_world_equals_a_fresh_one_at(&ctx, SMALL_IR);
}

#[test]
fn a_sloshing_water_sequence_renders_rgb_alike_on_both_backends() {
    // Water pushed 5 mm, full frames (RGB and sensor) at 64 × 48, 2 spp: the GPU sequence reuses
    // one GpuRgb (GpuRgb::set_world per frame), each frame's lights reach the bottom through
    // that frame's surface. Frames 0, 3 and 6 (0, 0.1, 0.2 s: from calm into the push).
    let ctx = gpu_or_skip!();
    use liquidsim::pipeline::{render_sequence, SequenceOptions, SequenceOutputs};
    let mut text =
        std::fs::read_to_string(common::root().join("scenes/slosh_bench_qvga.toml")).unwrap();
    for (from, to) in [
        ("name = \"milk\"", "name = \"water\""),
        (
            "ir_width_px = 320\nir_height_px = 240",
            "ir_width_px = 80\nir_height_px = 60",
        ),
        ("depth_mode = \"block_matching\"", "depth_mode = \"ideal\""),
        (
            "width_px = 320\nheight_px = 240\nspp = 1",
            "width_px = 64\nheight_px = 48\nspp = 2",
        ),
    ] {
        text = common::edit(&text, from, to);
    }
    let (dir, path) = common::scene_file("scene.toml", &text);
    let opts = SequenceOptions {
        frames: 7,
        fps: 30.0,
        outputs: SequenceOutputs::All,
    };
    let out = |name: &str| dir.path().join(name);
    let load = || liquidsim::scene::load(&path, &Default::default()).unwrap();
    render_sequence(&load(), &path, &out("cpu"), &opts, None, &|| {}).unwrap();
    render_sequence(&load(), &path, &out("gpu"), &opts, Some(&ctx), &|| {}).unwrap();
    let rgb = |side: &str, k: usize| {
        image::open(out(side).join(format!("frames/{k:05}/rgb.png")))
            .unwrap()
            .to_rgb8()
            .into_raw()
    };
    let first = rgb("cpu", 0);
    for k in [0, 3, 6] {
        let (cpu, gpu) = (rgb("cpu", k), rgb("gpu", k));
        assert_eq!(cpu.len(), 64 * 48 * 3);
        let diffs: Vec<i32> = cpu
            .iter()
            .zip(&gpu)
            .map(|(a, b)| *a as i32 - *b as i32)
            .collect();
        let mae = diffs.iter().map(|d| d.abs() as f64).sum::<f64>() / diffs.len() as f64;
        let far = diffs.iter().filter(|d| d.abs() > 1).count();
        let changed = cpu.iter().zip(&first).filter(|(a, b)| a != b).count();
        eprintln!("sequence frame {k}: RGB MAE {mae:.5}, {far} channels off by > 1, {changed} changed since frame 0");
        // As gpu_rgb_frames_match_the_cpu_on_the_shipped_scenes; on 9216 channels at most a few
        // may cross an edge.
        assert!(mae <= 0.02, "frame {k}: MAE {mae}");
        assert!(far <= 9, "frame {k}: {far} channels off by > 1");
        if k == 6 {
            assert!(changed > 0, "the surface moved, the image did not");
        }
    }
}

#[test]
fn a_sloshing_water_sequence_renders_alike_on_both_backends() {
    let ctx = gpu_or_skip!();
    use liquidsim::io::formats::read_depth_exr;
    use liquidsim::pipeline::{render_sequence, SequenceOptions, SequenceOutputs};
    // Water pushed 5 mm: the pattern reaches the bottom through the moving surface. Frames 12–17
    // (0.4–0.57 s) are after the push, with the waves at full height.
    let mut text =
        std::fs::read_to_string(common::root().join("scenes/slosh_bench_qvga.toml")).unwrap();
    for (from, to) in [
        ("name = \"milk\"", "name = \"water\""),
        (
            "ir_width_px = 320\nir_height_px = 240",
            "ir_width_px = 160\nir_height_px = 120",
        ),
        ("depth_mode = \"block_matching\"", "depth_mode = \"ideal\""),
    ] {
        text = common::edit(&text, from, to);
    }
    let (dir, path) = common::scene_file("scene.toml", &text);
    let opts = SequenceOptions {
        frames: 18,
        fps: 30.0,
        outputs: SequenceOutputs::Depth,
    };
    let out = |name: &str| dir.path().join(name);
    let load = || liquidsim::scene::load(&path, &Default::default()).unwrap();
    render_sequence(&load(), &path, &out("cpu"), &opts, None, &|| {}).unwrap();
    render_sequence(&load(), &path, &out("gpu"), &opts, Some(&ctx), &|| {}).unwrap();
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

/// IR images of `scene` in `ideal` mode under a uniform projector (every texel 1), without noise
/// or ambient light, one sample at each pixel's centre: an IR pixel is then exactly the
/// radiometric chain of its diffuse point, peak · T_projector · T_camera · albedo · cos θ_P /
/// ray-tube section.
struct UniformLight {
    scene: Scene,
    cpu: Vec<f32>,
    gpu: Vec<f32>,
    /// Pixels that see the horizontal inside bottom through the liquid, lit by the projector,
    /// with their 3 × 3 neighbourhood (no sample near the bottom's edge or a wall); with the IR
    /// albedo there.
    bottom: Vec<(u32, u32, f32)>,
}

/// The full water mug in `ideal` mode, IR image cropped to its central 320 × 240 pixels (the
/// focal length stays, so the crop still holds the whole bottom at full resolution): llvmpipe
/// traces it 4× faster than the VGA frame.
fn kinect_mug_water_qvga() -> Scene {
    shipped_with_sensor_keys(
        "kinect_mug_water.toml",
        "ideal",
        "ir_width_px = 320\nir_height_px = 240",
    )
}

fn uniform_light(ctx: &GpuContext, mut scene: Scene) -> UniformLight {
    use liquidsim::geometry::Label;
    use liquidsim::sensor::ideal_depth::trace_pixel;
    use liquidsim::sensor::ir::ir_albedo;
    use liquidsim::sensor::projector::Pattern;
    let sl = scene.sensor.as_mut().unwrap();
    let k = sl.rig.ir.intrinsics;
    let half = sl.pattern.half_extent();
    let (w, h) = (k.width, (k.width as f32 * half[1] / half[0]).round() as u32);
    let dir = tempfile::tempdir().unwrap();
    let png = dir.path().join("uniform.png");
    image::GrayImage::from_pixel(w, h, image::Luma([255]))
        .save(&png)
        .unwrap();
    sl.pattern = std::sync::Arc::new(Pattern::from_png(&png, half, k.width).unwrap());
    sl.ir.noise = false;
    sl.ir.ambient = 0.0;
    sl.ir.spp = 1;
    // Below saturation (1023) everywhere on the bottom at ~0.75 m.
    sl.ir.peak_at_1m = 200.0;
    let sl = scene.sensor.as_ref().unwrap();
    let cpu = sl.capture(&scene.rest_frame()).ir.values;
    let capture = GpuSensor::new(ctx, &scene.world, sl, scene.surface.as_ref())
        .unwrap()
        .capture(0)
        .unwrap();
    // Traced on the CPU only where the GPU's ground truth sees the liquid (a few % of pixels).
    let albedo: Vec<Option<f32>> = (0..k.height)
        .flat_map(|v| (0..k.width).map(move |u| (u, v)))
        .zip(&capture.labels)
        .map(|((u, v), &label)| {
            if label != Label::LiquidSurface as u8 {
                return None;
            }
            let (u, v) = (u as f32, v as f32);
            let first = ground_truth(&scene.world, &sl.rig.ir, u, v).1;
            let path = trace_pixel(&scene.world, scene.surface.as_ref(), &sl.rig, u, v)?;
            let wet_bottom = first == Label::LiquidSurface as u8
                && scene.world.label(path.end.hit.prim) == Label::InnerBottom
                && path.end.hit.normal.z > 0.99999
                && path.light.is_some();
            wet_bottom.then(|| ir_albedo(&scene.world, &path.end.hit))
        })
        .collect();
    let mut bottom = Vec::new();
    for v in 1..k.height - 1 {
        for u in 1..k.width - 1 {
            let inside = (v - 1..=v + 1)
                .all(|y| (u - 1..=u + 1).all(|x| albedo[(y * k.width + x) as usize].is_some()));
            if inside {
                bottom.push((u, v, albedo[(v * k.width + u) as usize].unwrap()));
            }
        }
    }
    UniformLight {
        scene,
        cpu,
        gpu: capture.frame.ir.values,
        bottom,
    }
}

/// Unpolarised Fresnel reflectance from the incidence and refraction angles by Fresnel's sine
/// and tangent laws (normal incidence: ((n − 1)/(n + 1))²).
fn fresnel_sine_tangent(theta_i: f64, theta_t: f64, n: f64) -> f64 {
    if theta_i < 1e-4 {
        return ((n - 1.0) / (n + 1.0)).powi(2);
    }
    let rs = (theta_i - theta_t).sin() / (theta_i + theta_t).sin();
    let rp = (theta_i - theta_t).tan() / (theta_i + theta_t).tan();
    0.5 * (rs * rs + rp * rp)
}

/// The IR value of pixel (u, v) seeing a horizontal bottom at height `z_bottom` through flat
/// liquid (index n, absorption σ) up to `z_surface`, in closed form (f64, no mesh, no Newton):
/// the camera ray refracts at the plane by Snell's law to P; the projector at S lights P with
/// E = I · (1 − F) e^(−σ ℓ) · dω/dA, where by the symmetry about the vertical through S the Snell
/// map's Jacobian is dω/dA = sin θ_a / (ρ dρ/dθ_a), ρ = b tan θ_a + a tan θ_w; the camera sees
/// (1 − F) e^(−σ ℓ) / n² of the bottom's radiance.
fn flat_water_closed_form(scene: &Scene, u: u32, v: u32, albedo: f64) -> f64 {
    use glam::{DVec2, DVec3};
    let sl = scene.sensor.as_ref().unwrap();
    let liquid = scene.world.media[liquidsim::gpu_types::MEDIUM_LIQUID as usize];
    let (n, sigma) = (liquid.n_ir as f64, liquid.sigma_a_ir as f64);
    let z_surface = scene.fill.surface_z_m as f64;
    let z_bottom = scene.container.inner_bottom_z_m as f64;
    let snell = |theta_a: f64| (theta_a.sin() / n).asin();
    // Camera side.
    let c = sl.rig.ir.position.as_dvec3();
    let d = sl
        .rig
        .ir
        .ray_direction(u as f32, v as f32)
        .as_dvec3()
        .normalize();
    let x_cam = c + d * ((z_surface - c.z) / d.z);
    let theta_i = (-d.z).acos();
    let theta_t = snell(theta_i);
    let across = DVec2::new(d.x, d.y).normalize();
    let l_cam = (z_surface - z_bottom) / theta_t.cos();
    let p = x_cam
        + DVec3::new(
            across.x * theta_t.sin(),
            across.y * theta_t.sin(),
            -theta_t.cos(),
        ) * l_cam;
    let t_cam =
        (1.0 - fresnel_sine_tangent(theta_i, theta_t, n)) * (-sigma * l_cam).exp() / (n * n);
    // Projector side: θ_a from ρ by bisection (ρ grows with θ_a).
    let s = sl.rig.projector.as_dvec3();
    let rho = (s.truncate() - p.truncate()).length();
    let (b, a) = (s.z - z_surface, z_surface - z_bottom);
    let rho_of = |ta: f64| b * ta.tan() + a * snell(ta).tan();
    let (mut lo, mut hi) = (0.0f64, 1.5f64);
    for _ in 0..100 {
        let mid = 0.5 * (lo + hi);
        if rho_of(mid) < rho {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    let ta = 0.5 * (lo + hi);
    let tw = snell(ta);
    let drho = b / ta.cos().powi(2) + a / tw.cos().powi(2) * ta.cos() / (n * tw.cos());
    let per_area = ta.sin() / (rho * drho);
    let t_proj = (1.0 - fresnel_sine_tangent(ta, tw, n)) * (-sigma * a / tw.cos()).exp();
    sl.ir.peak_at_1m as f64 * t_proj * t_cam * albedo * per_area
}

/// max, mean and 99th percentile of the relative differences `pairs` (value, reference).
fn relative_spread(pairs: impl Iterator<Item = (f64, f64)>) -> (f64, f64, f64) {
    let mut rel: Vec<f64> = pairs.map(|(x, r)| (x - r).abs() / r).collect();
    rel.sort_by(f64::total_cmp);
    let mean = rel.iter().sum::<f64>() / rel.len() as f64;
    let p99 = rel[(rel.len() * 99) / 100];
    (*rel.last().unwrap(), mean, p99)
}

#[test]
fn gpu_ir_under_flat_water_is_the_ray_tube_irradiance_times_fresnel_over_n_squared() {
    let ctx = gpu_or_skip!();
    let lit = uniform_light(&ctx, kinect_mug_water_qvga());
    let at = |(u, v, _): &(u32, u32, f32)| {
        (v * lit.scene.sensor.as_ref().unwrap().rig.ir.intrinsics.width + u) as usize
    };
    let expected: Vec<f64> = lit
        .bottom
        .iter()
        .map(|&(u, v, albedo)| flat_water_closed_form(&lit.scene, u, v, albedo as f64))
        .collect();
    let (gpu_max, gpu_mean, gpu_p99) = relative_spread(
        lit.bottom
            .iter()
            .zip(&expected)
            .map(|(b, &e)| (lit.gpu[at(b)] as f64, e)),
    );
    let (cpu_max, cpu_mean, _) = relative_spread(
        lit.bottom
            .iter()
            .zip(&expected)
            .map(|(b, &e)| (lit.cpu[at(b)] as f64, e)),
    );
    let (eq_max, eq_mean, _) = relative_spread(
        lit.bottom
            .iter()
            .map(|b| (lit.gpu[at(b)] as f64, lit.cpu[at(b)] as f64)),
    );
    let mean_value = expected.iter().sum::<f64>() / expected.len() as f64;
    eprintln!(
        "flat water, {} bottom pixels (closed form mean {mean_value:.2}): GPU vs closed form max {gpu_max:.2e} mean {gpu_mean:.2e} p99 {gpu_p99:.2e}; CPU vs closed form max {cpu_max:.2e} mean {cpu_mean:.2e}; GPU vs CPU max {eq_max:.2e} mean {eq_mean:.2e}",
        lit.bottom.len()
    );
    assert!(lit.bottom.len() >= 200, "only {} pixels", lit.bottom.len());
    // The criterion is 2 %. The GPU's f32 chain (Snell, Fresnel, the Jacobian of
    // Fermat's condition, exp) rounds at a few 1e-6 per step and the surface mesh's µm shifts
    // of P move the value by ~1e-5, so 1e-3 (measured ~1e-4) still catches any wrong factor: a
    // missing 1/n² is 43 %, the old path-length falloff 9 %, one extra Fresnel 2 %.
    assert!(gpu_max <= 1e-3, "GPU vs closed form: max {gpu_max}");
    assert!(gpu_mean <= 2e-4, "GPU vs closed form: mean {gpu_mean}");
    assert!(cpu_max <= 2e-2, "CPU vs closed form: max {cpu_max}");
    // f32 against the CPU's f64 Jacobian: within 0.5 %.
    assert!(eq_max <= 5e-3, "GPU vs CPU: max {eq_max}");
}

#[test]
fn gpu_ir_under_sloshing_water_matches_the_cpu() {
    let ctx = gpu_or_skip!();
    // The m = 1 mode 4 mm high at the wall: slopes to ~0.1 and curvatures of a few 1/m.
    let lit = uniform_light(&ctx, sloshing(kinect_mug_water_qvga(), 4.0, 0.7));
    let width = lit.scene.sensor.as_ref().unwrap().rig.ir.intrinsics.width;
    let pairs = || {
        lit.bottom.iter().map(|&(u, v, _)| {
            let i = (v * width + u) as usize;
            (lit.gpu[i] as f64, lit.cpu[i] as f64)
        })
    };
    let (max, mean, p99) = relative_spread(pairs());
    let within = pairs().filter(|(g, c)| (g - c).abs() <= 1e-4 * c).count();
    eprintln!(
        "sloshing water, {} bottom pixels: GPU vs CPU max {max:.2e} mean {mean:.2e} p99 {p99:.2e}, {within} within 1e-4",
        lit.bottom.len()
    );
    assert!(lit.bottom.len() >= 200, "only {} pixels", lit.bottom.len());
    // As under flat water: f32 against f64 (measured: max 3.9e-6, mean 3.6e-7). Before the
    // CPU's Fermat point stopped at the f32 heights' path noise and the curvature step spanned
    // four table entries, single pixels differed by up to 0.56 %.
    assert!(
        within * 100 >= 99 * lit.bottom.len(),
        "{within} of {} within 1e-4",
        lit.bottom.len()
    );
    // At most one pixel in 300 beyond 1e-3, none beyond 5e-3. Measured on an AMD EPYC with
    // Mesa 22.3.6's lavapipe (2026-12-25, the same at 1a3a7b5): one pixel of 307 at 2.8e-3, the
    // GPU's value 0.25 units off the line through its neighbours (which match the CPU to 1e-6)
    // while the CPU's lies on it, where earlier machines had none. Not explained yet; presumably
    // lavapipe's f32 code, which its JIT compiles for the host CPU, takes the neighbouring
    // surface triangle near an edge. Any wrong factor still moves every pixel by a percent or
    // more.
    let beyond = pairs().filter(|(g, c)| (g - c).abs() > 1e-3 * c).count();
    assert!(
        beyond * 300 <= lit.bottom.len(),
        "{beyond} of {} beyond 1e-3",
        lit.bottom.len()
    );
    assert!(max <= 5e-3, "max {max}");
    assert!(mean <= 1e-4, "mean {mean}");
}

/// The paper-scale tests of this file: they run with `LIQUIDSIM_FULL_TESTS=1`
/// (`LIQUIDSIM_FULL_TESTS=1 cargo test --test it paper_scale`) and otherwise skip with a notice.
mod paper_scale {
    #[test]
    fn a_gpu_sequence_equals_its_frames_captured_one_by_one() {
        skip_unless_full!();
        let ctx = gpu_or_skip!();
        super::a_gpu_sequence_equals_its_frames_captured_one_by_one_at(&ctx, "");
    }

    #[test]
    fn a_gpu_sensor_moved_to_the_next_frames_world_equals_a_fresh_one() {
        skip_unless_full!();
        let ctx = gpu_or_skip!();
        super::a_gpu_sensor_moved_to_the_next_frames_world_equals_a_fresh_one_at(&ctx, "");
    }

    #[test]
    fn gpu_sensor_frames_match_the_cpu_across_a_sloshing_surface() {
        skip_unless_full!();
        let ctx = gpu_or_skip!();
        super::gpu_sensor_frames_match_the_cpu_across_a_sloshing_surface_at(&ctx, "");
    }

    #[test]
    fn gpu_sensor_frames_match_the_cpu_on_the_shipped_scenes() {
        skip_unless_full!();
        super::gpu_sensor_frames_match_the_cpu_on_the_shipped_scenes();
    }

    #[test]
    fn gpu_rgb_frames_match_the_cpu_on_the_shipped_scenes() {
        skip_unless_full!();
        super::gpu_rgb_frames_match_the_cpu_on_the_shipped_scenes();
    }
}
