//! Throughput benchmarks (`liquidsim bench`, `cargo bench`): closest-hit rays per second for the
//! camera's primary rays and the wall time of a full RGB frame.

use crate::gpu::sensor::GpuSensor;
use crate::gpu::{Backend, GpuContext};
use crate::pipeline;
use crate::scene::desc::DepthMode;
use crate::scene::{self, Overrides};
use anyhow::{Context, Result};
use obvhs::ray::{Ray, RayHit};
use rayon::prelude::*;
use std::path::Path;
use std::time::Instant;

/// Closest-hit rays per second for `dirs` (one image, `PRIMARY_REPEATS` passes, all threads).
fn primary_rate(
    dirs: &[glam::Vec3],
    width: u32,
    trace: &(dyn Fn(glam::Vec3) -> bool + Sync),
) -> f64 {
    let start = Instant::now();
    let hits: usize = (0..PRIMARY_REPEATS)
        .into_par_iter()
        .flat_map(|_| dirs.par_chunks(width as usize))
        .map(|row| row.iter().filter(|d| trace(**d)).count())
        .sum();
    std::hint::black_box(hits);
    (dirs.len() * PRIMARY_REPEATS) as f64 / start.elapsed().as_secs_f64()
}

/// Passes over the image per primary-ray measurement (≈ 0.1–0.5 s on 2 cores, long enough to
/// average out scheduling noise).
const PRIMARY_REPEATS: usize = 20;

/// Results of one benchmark run.
#[derive(Clone, Debug)]
pub struct BenchReport {
    /// Triangles in the world.
    pub triangles: usize,
    /// Primary closest-hit rays per second (all threads).
    pub primary_rays_per_s: f64,
    /// The same rays through obvhs' own traversal and triangle test (reference column).
    pub obvhs_primary_rays_per_s: f64,
    /// Seconds per RGB frame at the requested size and spp (best of the runs).
    pub rgb_frame_s: f64,
    /// All rays per second during the RGB frame (closest hits and shadow segments).
    pub rgb_rays_per_s: f64,
    /// Worker threads.
    pub threads: usize,
    /// Frame width, height, spp.
    pub frame: (u32, u32, u32),
}

/// Runs the benchmark on `scene_path` at `width × height` with `spp`, `runs` times each.
pub fn run(scene_path: &Path, width: u32, height: u32, spp: u32, runs: u32) -> Result<BenchReport> {
    let ov = Overrides {
        width_px: Some(width),
        height_px: Some(height),
        spp: Some(spp),
        seed: None,
    };
    let scene = scene::load(scene_path, &ov)?;
    let cam = scene.camera;
    let dirs: Vec<glam::Vec3> = (0..height)
        .flat_map(|v| (0..width).map(move |u| (u, v)))
        .map(|(u, v)| cam.ray_direction(u as f32, v as f32))
        .collect();
    let world = &scene.world;
    let ours = |d: glam::Vec3| {
        world
            .closest_hit(Ray::new(cam.position.into(), d.into(), 0.0, f32::INFINITY))
            .is_some()
    };
    let reference = |d: glam::Vec3| {
        let ray = Ray::new(cam.position.into(), d.into(), 0.0, f32::INFINITY);
        let mut hit = RayHit::none();
        world
            .bvh
            .ray_traverse(ray, &mut hit, |r, id| world.triangles[id].intersect(r))
    };
    let mut best_primary = 0.0f64;
    let mut best_reference = 0.0f64;
    for _ in 0..runs.max(1) {
        best_primary = best_primary.max(primary_rate(&dirs, width, &ours));
        best_reference = best_reference.max(primary_rate(&dirs, width, &reference));
    }
    let mut best_frame = f64::INFINITY;
    let mut frame_rays = 0.0;
    for _ in 0..runs.max(1) {
        let (_, stats) = pipeline::render_rgb(&scene, &|| {});
        if stats.seconds < best_frame {
            best_frame = stats.seconds;
            frame_rays = stats.rays_per_second();
        }
    }
    Ok(BenchReport {
        triangles: scene.world.triangle_count(),
        primary_rays_per_s: best_primary,
        obvhs_primary_rays_per_s: best_reference,
        rgb_frame_s: best_frame,
        rgb_rays_per_s: frame_rays,
        threads: rayon::current_num_threads(),
        frame: (width, height, spp),
    })
}

impl std::fmt::Display for BenchReport {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let (w, h, spp) = self.frame;
        writeln!(
            f,
            "backend cpu, {} threads, {} triangles",
            self.threads, self.triangles
        )?;
        writeln!(
            f,
            "primary closest-hit rays: {:.1} Mrays/s ({w}x{h}); obvhs' own traversal and triangle test on the same rays: {:.1} Mrays/s",
            self.primary_rays_per_s / 1e6,
            self.obvhs_primary_rays_per_s / 1e6
        )?;
        write!(
            f,
            "RGB frame {w}x{h} at {spp} spp: {:.3} s ({:.1} Mrays/s incl. shadow rays)",
            self.rgb_frame_s,
            self.rgb_rays_per_s / 1e6
        )
    }
}

/// Results of the depth-sensor benchmark.
#[derive(Clone, Debug)]
pub struct SensorBench {
    /// IR image at 1 spp + block matching, seconds per frame (best run).
    pub block_matching_frame_s: f64,
    /// The IR image alone at 1 spp, seconds.
    pub ir_image_s: f64,
    /// Ideal-mode depth, seconds per frame.
    pub ideal_frame_s: f64,
    /// Peak resident memory of the process so far, MB (Linux `VmHWM`), if known.
    pub peak_rss_mb: Option<f64>,
    /// IR image size.
    pub size: (u32, u32),
    /// Primary closest-hit rays per second from the IR camera on the CPU (all threads).
    pub primary_rays_per_s: f64,
    /// The same measurements on the GPU, when one was selected.
    pub gpu: Option<GpuSensorBench>,
}

/// The GPU column of the depth-sensor benchmark (end to end per frame: parameter upload, the
/// kernels, read-back of IR, depth and ground truth into host vectors).
#[derive(Clone, Debug)]
pub struct GpuSensorBench {
    /// Adapter description.
    pub adapter: String,
    /// IR at 1 spp + block matching, seconds per frame (best run, after a warm-up frame).
    pub block_matching_frame_s: f64,
    /// Ideal-mode frame, seconds.
    pub ideal_frame_s: f64,
    /// Primary closest-hit rays per second (the ground-truth kernel, no read-back).
    pub primary_rays_per_s: f64,
}

/// Times one Kinect frame of `scene_path` (which must have a `[sensor]`) in both depth modes.
/// With `backend` other than `cpu`, the GPU column is measured too (the adapter is opened after
/// the CPU column, so the CPU's peak memory does not include the GPU driver).
pub fn run_sensor(scene_path: &Path, runs: u32, backend: Backend) -> Result<SensorBench> {
    let scene = scene::load(scene_path, &Overrides::default())?;
    let Some(sensor) = scene.sensor.as_ref() else {
        anyhow::bail!("{}: the scene has no [sensor] table", scene_path.display());
    };
    let surface = scene.surface.as_ref();
    let (mut bm, mut ir_only, mut ideal) = (f64::INFINITY, f64::INFINITY, f64::INFINITY);
    // The figure: IR at 1 sample per pixel (scenes integrate 4 by default).
    let one_spp = crate::sensor::ir::IrSettings {
        spp: 1,
        ..sensor.ir
    };
    for _ in 0..runs.max(1) {
        let start = Instant::now();
        let image = crate::sensor::ir::render(
            &scene.world,
            surface,
            &sensor.rig,
            &sensor.pattern,
            &one_spp,
            0,
        );
        ir_only = ir_only.min(start.elapsed().as_secs_f64());
        let depth = crate::depth::block_match::depth(
            &image,
            &sensor.reference,
            &sensor.rig.triangulation(),
            &sensor.matcher,
        );
        bm = bm.min(start.elapsed().as_secs_f64());
        std::hint::black_box(depth);
        let start = Instant::now();
        let depth = crate::sensor::ideal_depth::render(&scene.world, surface, &sensor.rig);
        ideal = ideal.min(start.elapsed().as_secs_f64());
        std::hint::black_box(depth);
    }
    let k = sensor.rig.ir.intrinsics;
    let ir_cam = sensor.rig.ir;
    let dirs: Vec<glam::Vec3> = (0..k.height)
        .flat_map(|v| (0..k.width).map(move |u| (u, v)))
        .map(|(u, v)| ir_cam.ray_direction(u as f32, v as f32))
        .collect();
    let world = &scene.world;
    let trace = |d: glam::Vec3| {
        world
            .closest_hit(Ray::new(
                ir_cam.position.into(),
                d.into(),
                0.0,
                f32::INFINITY,
            ))
            .is_some()
    };
    let mut primary = 0.0f64;
    for _ in 0..runs.max(1) {
        primary = primary.max(primary_rate(&dirs, k.width, &trace));
    }
    let peak = peak_rss_mb();
    let gpu = crate::gpu::select(backend)?
        .map(|ctx| gpu_sensor_bench(&ctx, &scene, runs))
        .transpose()?;
    Ok(SensorBench {
        block_matching_frame_s: bm,
        ir_image_s: ir_only,
        ideal_frame_s: ideal,
        peak_rss_mb: peak,
        size: (k.width, k.height),
        primary_rays_per_s: primary,
        gpu,
    })
}

/// The GPU column: the same frames as the CPU column, on `ctx`.
fn gpu_sensor_bench(ctx: &GpuContext, scene: &scene::Scene, runs: u32) -> Result<GpuSensorBench> {
    let sensor = scene.sensor.as_ref().expect("checked by the caller");
    let mut kernels = GpuSensor::new(ctx, &scene.world, sensor, scene.surface.as_ref())?;
    kernels.set_ir_spp(1);
    let mut time = |mode: DepthMode| -> Result<f64> {
        kernels.set_depth_mode(mode);
        kernels.capture(0)?; // warm-up: pipeline compilation, first-touch of buffers
        let mut best = f64::INFINITY;
        for _ in 0..runs.max(1) {
            let start = Instant::now();
            std::hint::black_box(kernels.capture(0)?);
            best = best.min(start.elapsed().as_secs_f64());
        }
        Ok(best)
    };
    let block_matching_frame_s = time(DepthMode::BlockMatching)?;
    let ideal_frame_s = time(DepthMode::Ideal)?;
    let mut primary = 0.0f64;
    for _ in 0..runs.max(1) {
        primary = primary.max(kernels.primary_rays_per_second(PRIMARY_REPEATS as u32)?);
    }
    Ok(GpuSensorBench {
        adapter: ctx.describe(),
        block_matching_frame_s,
        ideal_frame_s,
        primary_rays_per_s: primary,
    })
}

/// Peak resident set size of this process, MB, from `/proc/self/status` (Linux).
pub fn peak_rss_mb() -> Option<f64> {
    let status = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = status.lines().find(|l| l.starts_with("VmHWM:"))?;
    let kb: f64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kb / 1024.0)
}

impl std::fmt::Display for SensorBench {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let (w, h) = self.size;
        writeln!(
            f,
            "Kinect frame {w}x{h}, IR at 1 spp + block matching: {:.3} s = {:.1} frames/s (IR image {:.3} s, matching {:.3} s)",
            self.block_matching_frame_s,
            1.0 / self.block_matching_frame_s,
            self.ir_image_s,
            self.block_matching_frame_s - self.ir_image_s
        )?;
        writeln!(
            f,
            "Kinect frame {w}x{h}, ideal mode: {:.3} s = {:.1} frames/s; peak memory {}",
            self.ideal_frame_s,
            1.0 / self.ideal_frame_s,
            self.peak_rss_mb
                .map_or("unknown".to_string(), |m| format!("{m:.0} MB"))
        )?;
        let Some(g) = &self.gpu else {
            return write!(
                f,
                "IR camera primary rays: {:.1} Mrays/s (cpu); no GPU column (--backend gpu takes any adapter)",
                self.primary_rays_per_s / 1e6
            );
        };
        writeln!(f, "side by side, same scene ({w}x{h}); gpu = {}", g.adapter)?;
        writeln!(f, "{:<44} {:>12} {:>12}", "", "cpu", "gpu")?;
        let fps = |s: f64| format!("{:.1} fps", 1.0 / s);
        writeln!(
            f,
            "{:<44} {:>12} {:>12}",
            "Kinect frame, IR 1 spp + block matching",
            fps(self.block_matching_frame_s),
            fps(g.block_matching_frame_s)
        )?;
        writeln!(
            f,
            "{:<44} {:>12} {:>12}",
            "Kinect frame, ideal mode",
            fps(self.ideal_frame_s),
            fps(g.ideal_frame_s)
        )?;
        write!(
            f,
            "{:<44} {:>12} {:>12}",
            "primary closest-hit rays (IR camera)",
            format!("{:.1} M/s", self.primary_rays_per_s / 1e6),
            format!("{:.1} M/s", g.primary_rays_per_s / 1e6)
        )
    }
}

/// Results of the dataset benchmark.
#[derive(Clone, Debug)]
pub struct DatasetBench {
    /// Sweep name.
    pub sweep: String,
    /// Samples rendered.
    pub samples: u64,
    /// Samples per second (rendering and writing, end to end).
    pub samples_per_s: f64,
    /// Backend description.
    pub backend: String,
    /// Where the time went, stage by stage ([`crate::profile`]), over all samples.
    pub stages: Vec<crate::profile::StageTotal>,
    /// Peak resident memory of the process at the end, MB (Linux; `None` elsewhere).
    pub peak_rss_mb: Option<f64>,
}

/// Renders the first `samples` samples of the sweep at `sweep_path` into a scratch folder
/// (removed afterwards) and reports samples per second.
pub fn run_dataset(sweep_path: &Path, samples: u64, backend: Backend) -> Result<DatasetBench> {
    let sweep = crate::dataset::sweep::Sweep::load(sweep_path)?;
    let gpu = crate::gpu::select(backend)?;
    // A fresh folder of our own, removed with everything in it when the benchmark ends.
    let scratch = tempfile::Builder::new()
        .prefix("liquidsim-bench-")
        .tempdir()
        .context("cannot make a scratch folder for the dataset benchmark")?;
    let opts = crate::dataset::generate::GenerateOptions {
        out: scratch.path().join("dataset"),
        shard: crate::dataset::shard::Shard::ALL,
        yes: true,
        quiet: true,
        limit: Some(samples),
    };
    let summary = crate::dataset::generate::generate(&sweep, &opts, gpu.as_ref())?;
    drop(scratch);
    Ok(DatasetBench {
        sweep: sweep.desc.sweep.name.clone(),
        samples: summary.rendered,
        samples_per_s: summary.samples_per_second(),
        backend: gpu.as_ref().map_or("cpu".to_string(), |g| g.describe()),
        stages: summary.stages,
        peak_rss_mb: peak_rss_mb(),
    })
}

impl std::fmt::Display for DatasetBench {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "dataset {}: {} samples at {:.2} samples/s ({:.2} s per sample) on {}, peak memory {}\n{}",
            self.sweep,
            self.samples,
            self.samples_per_s,
            1.0 / self.samples_per_s.max(1e-9),
            self.backend,
            self.peak_rss_mb
                .map_or("unknown".to_string(), |m| format!("{m:.0} MB")),
            crate::profile::table(&self.stages, self.samples, "sample").trim_end()
        )
    }
}

/// Depth-sequence throughput (issue 7's benchmark): a depth-only `liquidsim sequence` of the
/// scene as given and of the same scene in ideal depth mode, rendered into a scratch folder.
#[derive(Clone, Debug)]
pub struct SequenceBench {
    /// The scene's depth mode as written.
    pub as_given: crate::pipeline::SequenceTimings,
    /// The same sequence with `depth_mode = "ideal"` (no IR image, no block matching).
    pub ideal: crate::pipeline::SequenceTimings,
    /// Depth image size, pixels.
    pub size: (u32, u32),
    /// Depth mode of the scene as written.
    pub mode: &'static str,
    /// Where the as-given CPU sequence's time went, stage by stage ([`crate::profile`]).
    pub stages: Vec<crate::profile::StageTotal>,
    /// The same two sequences on the GPU, when one was selected: (adapter, as given, ideal).
    pub gpu: Option<(
        String,
        crate::pipeline::SequenceTimings,
        crate::pipeline::SequenceTimings,
    )>,
}

/// Renders `frames` depth-only frames of `scene_path` at 30 Hz, as given and in ideal mode, on
/// the CPU and (when `backend` selects one) on the GPU.
pub fn run_sequence(scene_path: &Path, frames: u32, backend: Backend) -> Result<SequenceBench> {
    use crate::pipeline::{render_sequence, SequenceOptions, SequenceOutputs};
    let text = crate::input::read_text_limited(scene_path, scene::MAX_SCENE_BYTES)
        .map_err(|e| anyhow::anyhow!("{}: {e}", scene_path.display()))?;
    let dir = scene_path.parent().unwrap_or(Path::new("."));
    let load = |text: &str| {
        scene::load_text(text, scene_path, dir, &Overrides::default())
            .map_err(|e| anyhow::anyhow!("{e}"))
    };
    let given = load(&text)?;
    let sensor = given.sensor.as_ref().ok_or_else(|| {
        anyhow::anyhow!(
            "{}: the sequence benchmark needs a [sensor] table",
            scene_path.display()
        )
    })?;
    let k = sensor.rig.ir.intrinsics;
    let mode = match sensor.rig.params.depth_mode {
        DepthMode::Ideal => "ideal",
        DepthMode::BlockMatching => "block_matching",
    };
    let mut doc: toml::Table = toml::from_str(&text)?;
    if let Some(toml::Value::Table(s)) = doc.get_mut("sensor") {
        s.insert("depth_mode".into(), toml::Value::String("ideal".into()));
    }
    let ideal = load(&toml::to_string(&doc)?)?;
    // A fresh folder of our own (removed with everything in it when the benchmark ends).
    let scratch_dir = tempfile::Builder::new()
        .prefix("liquidsim-seqbench-")
        .tempdir()
        .context("cannot make a scratch folder for the sequence benchmark")?;
    let scratch = scratch_dir.path().to_path_buf();
    let opts = SequenceOptions {
        frames,
        fps: 30.0,
        outputs: SequenceOutputs::Depth,
    };
    let gpu = crate::gpu::select(backend)?;
    let run = |scene: &scene::Scene, name: &str, gpu: Option<&crate::gpu::GpuContext>| {
        let r = render_sequence(scene, scene_path, &scratch.join(name), &opts, gpu, &|| {});
        if r.is_ok() {
            std::fs::remove_dir_all(scratch.join(name)).ok(); // written by this call
        }
        r
    };
    let before = crate::profile::snapshot();
    let as_given = run(&given, "given", None);
    let stages = crate::profile::since(&before);
    let ideal_t = run(&ideal, "ideal", None);
    let on_gpu = gpu.as_ref().map(|ctx| {
        let g = run(&given, "gpu_given", Some(ctx));
        let i = run(&ideal, "gpu_ideal", Some(ctx));
        (ctx.describe(), g, i)
    });
    drop(scratch_dir);
    let gpu = match on_gpu {
        Some((name, g, i)) => Some((name, g?, i?)),
        None => None,
    };
    Ok(SequenceBench {
        as_given: as_given?,
        ideal: ideal_t?,
        size: (k.width, k.height),
        mode,
        stages,
        gpu,
    })
}

impl std::fmt::Display for SequenceBench {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        writeln!(
            f,
            "depth sequence {}x{}, {} frames at 30 Hz, depth only:",
            self.size.0, self.size.1, self.as_given.frames
        )?;
        writeln!(f, "  cpu {:<15} {}", self.mode, self.as_given)?;
        writeln!(f, "  cpu {:<15} {}", "ideal", self.ideal)?;
        write!(
            f,
            "  cpu {}, stage by stage:\n{}",
            self.mode,
            crate::profile::table(&self.stages, u64::from(self.as_given.frames), "frame")
                .trim_end()
        )?;
        if let Some((adapter, given, ideal)) = &self.gpu {
            write!(
                f,
                "\n  gpu {:<15} {given}\n  gpu {:<15} {ideal}\n  (gpu: {adapter})",
                self.mode, "ideal"
            )?;
        }
        Ok(())
    }
}

/// `liquidsim bench --read DATASET`: how fast a dataset's samples are read back into arrays
/// (`export::arrays::read_sample`, the reader of the Python package's `Dataset`), every sample
/// `runs` times, the best pass reported.
#[derive(Clone, Debug, PartialEq)]
pub struct ReadBench {
    /// Samples read per pass.
    pub samples: usize,
    /// Decoded bytes per sample (all its images), MB.
    pub mb_per_sample: f64,
    /// The best pass's samples/s.
    pub samples_per_s: f64,
}

/// Reads every sample of `dataset` `runs` times (the first pass warms the page cache).
pub fn run_read(dataset: &Path, runs: u32) -> Result<ReadBench> {
    let entries = crate::export::arrays::read_manifest(dataset)?;
    let dirs: Vec<std::path::PathBuf> = entries
        .iter()
        .filter_map(|e| e.get("path").and_then(|p| p.as_str()))
        .map(|p| dataset.join(p))
        .collect();
    let (mut best, mut bytes) = (f64::INFINITY, 0usize);
    for _ in 0..runs.max(1) {
        let start = Instant::now();
        bytes = 0;
        for d in &dirs {
            let s = crate::export::arrays::read_sample(d)?;
            bytes += s.images.iter().map(|i| i.pixels.bytes()).sum::<usize>();
        }
        best = best.min(start.elapsed().as_secs_f64());
    }
    Ok(ReadBench {
        samples: dirs.len(),
        mb_per_sample: bytes as f64 / 1e6 / dirs.len().max(1) as f64,
        samples_per_s: dirs.len() as f64 / best.max(1e-9),
    })
}

impl std::fmt::Display for ReadBench {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "read {} samples ({:.2} MB of arrays each): {:.1} samples/s (best pass, one thread)",
            self.samples, self.mb_per_sample, self.samples_per_s
        )
    }
}
