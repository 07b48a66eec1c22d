//! One sample end to end: render a compiled [`Scene`] and write its files atomically.

use crate::dataset::formats;
use crate::dataset::writer::{OutputDir, OutputKind};
use crate::geometry::Label;
use crate::gpu::rgb::GpuRgb;
use crate::gpu::sensor::GpuSensor;
use crate::gpu::{GpuContext, GpuError};
use crate::records::meta::{
    BackendMeta, CameraModel, CameraName, CameraRecord, Cameras, ContainerRecord, DepthModeName,
    DepthRecord, LiquidRecord, OpticsRecord, PatternRecord, ProjectorRecord, RenderRecord,
    SampleMeta,
};
use crate::records::sequence::{FrameTruth, ModeRecord, PushRecord, SequenceRecord};
use crate::records::{tidy_json, FormatVersion};
use crate::scene::Scene;
use crate::sensor::rgb::{self, RayCounter};
use crate::sensor::structured_light::SensorFrame;
use crate::sensor::{Frame, PinholeCamera};
use anyhow::{Context, Result};
use rayon::prelude::*;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::time::Instant;

/// What a render took.
#[derive(Clone, Copy, Debug)]
pub struct RenderStats {
    /// Wall-clock time of the RGB render, seconds.
    pub seconds: f64,
    /// Ray queries traced (closest hits and shadow segments).
    pub rays: u64,
}

impl RenderStats {
    /// Rays per second.
    pub fn rays_per_second(&self) -> f64 {
        self.rays as f64 / self.seconds.max(1e-9)
    }
}

/// Renders the RGB camera of `scene` on the CPU; `on_row` ticks once per image row.
pub fn render_rgb(scene: &Scene, on_row: &(dyn Fn() + Sync)) -> (Frame, RenderStats) {
    let counter = RayCounter::default();
    let start = Instant::now();
    let frame = rgb::render(
        &scene.world,
        scene.surface.as_ref(),
        &scene.camera,
        &scene.rgb,
        &counter,
        on_row,
    );
    let stats = RenderStats {
        seconds: start.elapsed().as_secs_f64(),
        rays: counter.get(),
    };
    (frame, stats)
}

/// Renders the RGB camera of `scene` on `gpu` when given, else on the CPU. The GPU does not
/// count rays (`stats.rays` is 0 there).
pub fn render_rgb_on(
    scene: &Scene,
    gpu: Option<&GpuContext>,
    on_row: &(dyn Fn() + Sync),
) -> Result<(Frame, RenderStats), GpuError> {
    let Some(ctx) = gpu else {
        return Ok(render_rgb(scene, on_row));
    };
    let start = Instant::now();
    let frame = GpuRgb::new(
        ctx,
        &scene.world,
        scene.surface.as_ref(),
        &scene.camera,
        &scene.rgb,
    )?
    .render(on_row)?;
    Ok((
        frame,
        RenderStats {
            seconds: start.elapsed().as_secs_f64(),
            rays: 0,
        },
    ))
}

/// The depth sensor's part of a sample.
pub struct SensorOutputs {
    /// IR image and sensor depth.
    pub frame: SensorFrame,
    /// First-surface depth in the IR camera, metres (0 = nothing).
    pub depth_gt: Vec<f32>,
    /// Labels in the IR camera.
    pub labels: Vec<u8>,
    /// Wall-clock time of the sensor frame (IR image and depth), seconds.
    pub seconds: f64,
}

/// Which implementation produced each part of a sample (recorded in `meta.json`).
#[derive(Clone, Debug, PartialEq)]
pub struct BackendRecord {
    /// "cpu" or "gpu" for the RGB camera.
    pub rgb: &'static str,
    /// "cpu" or "gpu" for the depth sensor (IR image, depth and its ground truth).
    pub sensor: &'static str,
    /// The GPU adapter, when one was used.
    pub adapter: Option<String>,
}

impl BackendRecord {
    /// Everything on the CPU.
    pub fn cpu() -> Self {
        BackendRecord {
            rgb: "cpu",
            sensor: "cpu",
            adapter: None,
        }
    }
}

/// Captures the scene's depth sensor, if it has one: IR image, sensor depth and the IR camera's
/// ground truth, on `gpu` when given (else on the CPU).
pub fn render_sensor(
    scene: &Scene,
    gpu: Option<&GpuContext>,
) -> Result<Option<SensorOutputs>, GpuError> {
    let Some(sensor) = scene.sensor.as_ref() else {
        return Ok(None);
    };
    let start = Instant::now();
    if let Some(ctx) = gpu {
        let mut kernels = GpuSensor::new(ctx, &scene.world, sensor, scene.surface.as_ref())?;
        let capture = kernels.capture(sensor.ir.frame)?;
        return Ok(Some(SensorOutputs {
            frame: capture.frame,
            depth_gt: capture.depth_gt,
            labels: capture.labels,
            seconds: start.elapsed().as_secs_f64(),
        }));
    }
    let frame = sensor.capture(&scene.world, scene.surface.as_ref());
    let seconds = start.elapsed().as_secs_f64();
    let ir = &sensor.rig.ir;
    let k = ir.intrinsics;
    let (depth_gt, labels): (Vec<f32>, Vec<u8>) = (0..k.height)
        .into_par_iter()
        .flat_map_iter(|v| {
            (0..k.width).map(move |u| rgb::ground_truth(&scene.world, ir, u as f32, v as f32))
        })
        .unzip();
    Ok(Some(SensorOutputs {
        frame,
        depth_gt,
        labels,
        seconds,
    }))
}

/// Writes a sample into `dir` (made with [`OutputDir::create`] before rendering, so that an
/// unusable output folder is reported at once) and commits it, all or nothing: `rgb.png`, `meta.json` and the ground truth;
/// with a sensor also `ir.png`, `depth.exr`, `depth_mm.png` (and `cloud.ply` if `cloud`), the
/// IR camera's truth as `depth_gt.exr`/`labels.png` and the RGB camera's as
/// `rgb_depth_gt.exr`/`rgb_labels.png` (design.md).
pub fn write_sample(
    scene: &Scene,
    scene_path: &Path,
    frame: &Frame,
    sensor: Option<&SensorOutputs>,
    dir: OutputDir,
    cloud: bool,
    backend: &BackendRecord,
) -> Result<PathBuf> {
    write_sample_files(
        scene,
        scene_path,
        frame,
        sensor,
        &|name| dir.file(name),
        cloud,
        backend,
    )?;
    dir.commit()
}

/// The files of [`write_sample`], each written to `file(name)`.
fn write_sample_files(
    scene: &Scene,
    scene_path: &Path,
    frame: &Frame,
    sensor: Option<&SensorOutputs>,
    file: &dyn Fn(&str) -> PathBuf,
    cloud: bool,
    backend: &BackendRecord,
) -> Result<()> {
    let (w, h) = (frame.width, frame.height);
    // Every file goes into the folder and into `meta.json`'s map of which camera it belongs to.
    let mut files = BTreeMap::new();
    let mut put = |name: &str, camera: CameraName, write: &dyn Fn(&Path) -> Result<()>| {
        write(&file(name))?;
        files.insert(name.to_string(), Some(camera));
        Ok::<(), anyhow::Error>(())
    };
    put("rgb.png", CameraName::Rgb, &|p| {
        formats::write_rgb8(p, w, h, &frame.rgb)
    })?;
    match (sensor, scene.sensor.as_ref()) {
        (Some(s), Some(sl)) => {
            let k = sl.rig.ir.intrinsics;
            let (iw, ih) = (k.width, k.height);
            let depth = &s.frame.depth;
            put("rgb_depth_gt.exr", CameraName::Rgb, &|p| {
                formats::write_depth_exr(p, w, h, &frame.depth_gt)
            })?;
            put("rgb_labels.png", CameraName::Rgb, &|p| {
                formats::write_gray8(p, w, h, &frame.labels)
            })?;
            put("ir.png", CameraName::Ir, &|p| {
                formats::write_gray16(p, iw, ih, &s.frame.ir.to_u16())
            })?;
            put("depth.exr", CameraName::Ir, &|p| {
                formats::write_depth_exr(p, iw, ih, &depth.z)
            })?;
            put("depth_mm.png", CameraName::Ir, &|p| {
                formats::write_gray16(p, iw, ih, &depth.millimetres())
            })?;
            put("depth_gt.exr", CameraName::Ir, &|p| {
                formats::write_depth_exr(p, iw, ih, &s.depth_gt)
            })?;
            put("labels.png", CameraName::Ir, &|p| {
                formats::write_gray8(p, iw, ih, &s.labels)
            })?;
            if cloud {
                put("cloud.ply", CameraName::Ir, &|p| {
                    formats::write_ply(p, depth, &k)
                })?;
            }
        }
        _ => {
            put("depth_gt.exr", CameraName::Rgb, &|p| {
                formats::write_depth_exr(p, w, h, &frame.depth_gt)
            })?;
            put("labels.png", CameraName::Rgb, &|p| {
                formats::write_gray8(p, w, h, &frame.labels)
            })?;
        }
    }
    files.insert("meta.json".into(), None);
    let mut meta = meta(scene, scene_path);
    meta.files = files;
    meta.backend = Some(BackendMeta {
        rgb: Some(backend.rgb.to_string()),
        sensor: backend.sensor.to_string(),
        adapter: backend.adapter.clone(),
    });
    if let (Some(s), Some(depth)) = (sensor, meta.depth.as_mut()) {
        depth.valid_fraction = Some(f64::from(s.frame.depth.valid_fraction()));
    }
    formats::write_json(&file("meta.json"), &tidy_json(&meta)?)
}

/// The `meta.json` record of a sample (design.md; `docs/schema/meta.schema.json`) with no files
/// and no backend yet (the writers add them). It holds no timings, so the same scene and seed
/// give the same bytes.
pub fn meta(scene: &Scene, scene_path: &Path) -> SampleMeta {
    let l = scene.liquid;
    let c = &scene.container;
    let f = &scene.fill;
    let labels = Label::ALL
        .iter()
        .map(|l| ((*l as u8).to_string(), l.name().to_string()))
        .collect();
    let mut cameras = Cameras {
        rgb: camera_record(&scene.camera),
        ir: None,
        projector: None,
    };
    let mut depth = None;
    if let Some(sl) = &scene.sensor {
        let ir = &sl.rig.ir;
        cameras.ir = Some(camera_record(ir));
        let mut proj = *ir;
        proj.position = sl.rig.projector;
        let ps = &sl.pattern_settings;
        cameras.projector = Some(ProjectorRecord {
            t_world_camera: proj.world_from_camera_row_major(),
            pattern: PatternRecord {
                seed: ps.seed,
                dots: ps.dots,
                dot_sigma_px: ps.dot_sigma_px,
                centre_dot_gain: ps.centre_gain,
                pincushion: ps.pincushion,
                half_extent: ps.half_extent,
                png: scene
                    .desc
                    .sensor
                    .as_ref()
                    .and_then(|d| d.pattern_png.clone()),
            },
        });
        let p = &sl.rig.params;
        depth = Some(DepthRecord {
            mode: match p.depth_mode {
                crate::scene::desc::DepthMode::Ideal => DepthModeName::Ideal,
                crate::scene::desc::DepthMode::BlockMatching => DepthModeName::BlockMatching,
            },
            profile: p.profile.to_string(),
            baseline_m: p.baseline_m,
            rgb_offset_m: p.rgb_offset_m,
            disparity_step_px: p.disparity_step_px,
            z_ref_m: p.z_ref_m,
            min_range_m: p.min_range_m,
            max_range_m: p.max_range_m,
            max_row_mismatch_px: p.max_row_mismatch_px,
            window_px: sl.matcher.window_px,
            min_correlation: sl.matcher.min_correlation,
            ir_spp: sl.ir.spp,
            ir_peak_at_1m: sl.ir.peak_at_1m,
            ir_ambient: sl.ir.ambient,
            ir_noise: sl.ir.noise,
            speckle_contrast: sl.ir.speckle_contrast,
            valid_fraction: None,
        });
    }
    SampleMeta {
        format_version: FormatVersion,
        liquidsim_version: env!("CARGO_PKG_VERSION").to_string(),
        seed: scene.rgb.seed,
        frame: scene.rgb.frame,
        scene: scene_path.display().to_string(),
        cameras,
        depth,
        liquid: LiquidRecord {
            name: l.name.to_string(),
            n_589nm: l.n_589nm,
            n_830nm: l.n_830nm,
            opaque_ir: l.opaque_ir(),
            opaque_visible: l.opaque_visible(),
            viscosity_cst: l.viscosity_cst,
            density_kg_m3: l.density_kg_m3,
            surface_tension_n_m: l.surface_tension_n_m,
            fill_height_m: f.fill_height_m,
            fill_fraction: f.fill_fraction,
            full_height_m: f.full_height_m,
            surface_z_m: f.surface_z_m,
            visible: optics_record(&l.visible),
            ir: optics_record(&l.ir),
        },
        container: ContainerRecord {
            kind: c.kind.to_string(),
            inner_bottom_z_m: c.inner_bottom_z_m,
            rim_z_m: c.rim_z_m,
            inner_radius_m: (f.fill_height_m > 0.0).then_some(f.surface_radius_m),
            inner_radius_spread: c.inner_radius_spread,
            triangles: c.mesh.triangle_count(),
            source: c.source.as_ref().map(|p| p.display().to_string()),
        },
        labels,
        files: BTreeMap::new(),
        render: RenderRecord {
            spp: scene.rgb.spp,
            max_bounces: scene.rgb.max_bounces,
            exposure: scene.rgb.exposure,
            noise_read_std: scene.rgb.noise_read_std,
            noise_shot_gain: scene.rgb.noise_shot_gain,
        },
        backend: None,
        sequence: None,
    }
}

/// A liquid's optics in one band, as `meta.json` records them.
fn optics_record(o: &crate::scene::liquids::Optics) -> OpticsRecord {
    use crate::scene::liquids::Optics;
    match *o {
        Optics::Clear { n, sigma_a_per_m } => OpticsRecord::Clear { n, sigma_a_per_m },
        Optics::Diffuse { n, albedo } => OpticsRecord::Diffuse { n, albedo },
    }
}

/// A pinhole camera's record in `meta.json`: intrinsics and row-major `T_world_camera`.
fn camera_record(camera: &PinholeCamera) -> CameraRecord {
    let k = camera.intrinsics;
    CameraRecord {
        width: k.width,
        height: k.height,
        fx: k.fx,
        fy: k.fy,
        cx: k.cx,
        cy: k.cy,
        t_world_camera: camera.world_from_camera_row_major(),
        model: CameraModel::Pinhole,
    }
}

pub use crate::records::sequence::SequenceOutputs;

/// How to render a sequence.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SequenceOptions {
    /// Frames, ≥ 1.
    pub frames: u32,
    /// Frame rate, Hz, in (0, 1000]. The Kinect records 30.
    pub fps: f64,
    /// What each frame writes.
    pub outputs: SequenceOutputs,
}

/// Where a sequence's time went, seconds summed over its frames.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct SequenceTimings {
    /// Frames rendered.
    pub frames: u32,
    /// The modal model (plan and every frame's amplitudes).
    pub model_s: f64,
    /// Rebuilding the moved container and the free surface (mesh and BVH), overlapped with the
    /// previous frame's rendering.
    pub surface_s: f64,
    /// The depth sensor (IR image and depth; with `All`, its ground truth too).
    pub sensor_s: f64,
    /// The RGB camera (`All` only).
    pub rgb_s: f64,
    /// Encoding and writing files.
    pub write_s: f64,
    /// Everything, wall clock.
    pub total_s: f64,
}

impl SequenceTimings {
    /// Frames per second of the whole sequence.
    pub fn frames_per_second(&self) -> f64 {
        self.frames as f64 / self.total_s.max(1e-9)
    }
}

impl std::fmt::Display for SequenceTimings {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let per = |s: f64| 1e3 * s / self.frames.max(1) as f64;
        write!(
            f,
            "{} frames in {:.2} s ({:.1} frames/s); per frame: surface {:.1} ms (overlapped), sensor {:.1} ms, rgb {:.1} ms, write {:.1} ms (model {:.1} ms in all)",
            self.frames,
            self.total_s,
            self.frames_per_second(),
            per(self.surface_s),
            per(self.sensor_s),
            per(self.rgb_s),
            per(self.write_s),
            1e3 * self.model_s,
        )
    }
}

/// Renders the `[slosh]` sequence of `scene` (loaded from `scene_path`) into `out`:
/// `frames/NNNNN/` per frame and `sequence.json` with the per-frame truth. The whole folder is
/// written beside `out` and moved into place when complete, so a failure leaves no partial
/// sequence (and an older sequence at `out` stays until the new one is done).
/// Renders on `gpu` when given (RGB and sensor; the surfaces and worlds are built on the CPU).
pub fn render_sequence(
    scene: &mut Scene,
    scene_path: &Path,
    out: &Path,
    opts: &SequenceOptions,
    gpu: Option<&GpuContext>,
    on_frame: &dyn Fn(),
) -> Result<SequenceTimings> {
    let dir = OutputDir::create(out, OutputKind::Sequence)?;
    let timings = render_sequence_into(scene, scene_path, &dir.file(""), opts, gpu, on_frame)?;
    dir.commit()?;
    Ok(timings)
}

/// Most frames a sequence may have (55 min at 30 Hz): the frame times and modal amplitudes are
/// planned for all frames before rendering.
pub const MAX_SEQUENCE_FRAMES: u32 = 100_000;

/// A sequence's modal model, checked: what [`render_sequence`] will render.
pub struct SequencePlan {
    /// The scene's `[slosh]` table.
    pub desc: crate::scene::desc::SloshDesc,
    /// Modes, oscillators and push.
    pub plan: crate::slosh::sequence::SloshPlan,
    /// Frame times, s.
    pub times: Vec<f64>,
    /// `amplitudes[mode][frame]`, metres at the wall.
    pub amplitudes: Vec<Vec<f64>>,
}

/// Plans the sequence of `scene` under `opts` without rendering: refuses a scene without
/// `[slosh]`, bad frame counts or rates, a depth-only sequence without a sensor, and pushes that
/// spill or leave the linear regime. Cheap (milliseconds), so sweeps check every trial first.
pub fn plan_sequence(
    scene: &Scene,
    scene_path: &Path,
    opts: &SequenceOptions,
) -> Result<SequencePlan> {
    use crate::slosh::sequence::SloshPlan;
    let (frames, fps) = (opts.frames, opts.fps);
    let desc = scene.desc.slosh.clone().ok_or_else(|| {
        anyhow::anyhow!("{}: the scene has no [slosh] table", scene_path.display())
    })?;
    if frames == 0
        || frames > MAX_SEQUENCE_FRAMES
        || !(fps.is_finite() && fps > 0.0 && fps <= 1000.0)
    {
        anyhow::bail!("a sequence needs 1 to {MAX_SEQUENCE_FRAMES} frames and a frame rate in (0, 1000] (got {frames} at {fps})");
    }
    if opts.outputs == SequenceOutputs::Depth && scene.sensor.is_none() {
        anyhow::bail!(
            "{}: depth-only sequences need a [sensor] table (the scene has no depth sensor)",
            scene_path.display()
        );
    }
    // Located in the scene file (a sweep maps the field to its own key: `SceneError` downcasts).
    let plan = SloshPlan::for_scene(scene).map_err(anyhow::Error::new)?;
    let times: Vec<f64> = (0..frames).map(|k| k as f64 / fps).collect();
    let amplitudes = plan
        .amplitudes(&times)
        .map_err(|e| anyhow::anyhow!("{}: {e}", scene_path.display()))?;
    Ok(SequencePlan {
        desc,
        plan,
        times,
        amplitudes,
    })
}

/// [`render_sequence`] into the existing folder `out` (no atomic move: the dataset generator's
/// sample folder already is one).
pub fn render_sequence_into(
    scene: &mut Scene,
    scene_path: &Path,
    out: &Path,
    opts: &SequenceOptions,
    gpu: Option<&GpuContext>,
    on_frame: &dyn Fn(),
) -> Result<SequenceTimings> {
    let start = Instant::now();
    let (frames, fps) = (opts.frames, opts.fps);
    let SequencePlan {
        desc,
        plan,
        times,
        amplitudes: amps,
    } = plan_sequence(scene, scene_path, opts)?;
    let mut t = SequenceTimings {
        frames,
        model_s: start.elapsed().as_secs_f64(),
        ..Default::default()
    };
    let frames_dir = out.join("frames");
    std::fs::create_dir_all(&frames_dir)
        .with_context(|| format!("cannot create {}", frames_dir.display()))?;
    let mut per_frame = Vec::new();
    let record = match gpu {
        Some(ctx) => BackendRecord {
            rgb: "gpu",
            sensor: "gpu",
            adapter: Some(ctx.describe()),
        },
        None => BackendRecord::cpu(),
    };
    // On the GPU one sensor serves every frame: the pattern and the reference stay uploaded,
    // each frame replaces the world and the surface's table. So does one RGB camera (its
    // output and staging buffers stay).
    let mut gpu_sensor: Option<GpuSensor> = None;
    let mut gpu_rgb: Option<GpuRgb> = None;
    // A depth-only frame rendered but not yet written.
    let mut pending: Option<DepthFrame> = None;
    // Frame k's world (its moved container split at its surface, and the BVH) is built while
    // frame k − 1 renders and writes: the build is mostly serial, the sensor parallel.
    let amplitudes_at = |k: usize| -> Vec<f64> { amps.iter().map(|m| m[k]).collect() };
    let surface_of = |k: usize| {
        let offset = plan.offset_at(times[k]);
        (plan.surface(&amplitudes_at(k), offset), offset)
    };
    let frame_error = |k: usize, e: crate::scene::Invalid| {
        anyhow::anyhow!(
            "{}: frame {k}: {}: {}",
            scene_path.display(),
            e.field,
            e.message
        )
    };
    let lap = Instant::now();
    let (first, first_offset) = surface_of(0);
    let mut next = Some((scene.world_at(&first, first_offset), first));
    t.surface_s += lap.elapsed().as_secs_f64();
    for (k, time) in times.iter().enumerate() {
        let a = amplitudes_at(k);
        let offset = plan.offset_at(*time);
        let (world, surface) = next.take().expect("built ahead");
        scene.world = world.map_err(|e| frame_error(k, e))?;
        scene.surface = Some(surface);
        scene.rgb.frame = k as u32;
        if let Some(s) = scene.sensor.as_mut() {
            s.ir.frame = k as u32;
        }
        let frame_dir = frames_dir.join(format!("{k:05}"));
        std::fs::create_dir(&frame_dir)
            .with_context(|| format!("cannot create {}", frame_dir.display()))?;
        let scene_now: &Scene = scene;
        let gpu_sensor = &mut gpu_sensor;
        let gpu_rgb = &mut gpu_rgb;
        let written = pending.take();
        let (done, ahead) = rayon::join(
            || -> Result<([f64; 3], Option<DepthFrame>)> {
                let mut spent = [0.0; 3]; // rgb, sensor, write
                let mut deferred = None;
                // The sensor frame on the GPU (None on the CPU path).
                let mut on_gpu = || -> Result<Option<SensorOutputs>> {
                    let (Some(ctx), Some(sl)) = (gpu, scene_now.sensor.as_ref()) else {
                        return Ok(None);
                    };
                    let lap = Instant::now();
                    let surface = scene_now.surface.as_ref();
                    match gpu_sensor {
                        Some(g) => g.set_world(&scene_now.world, surface)?,
                        None => {
                            *gpu_sensor = Some(GpuSensor::new(ctx, &scene_now.world, sl, surface)?)
                        }
                    }
                    let capture = gpu_sensor
                        .as_mut()
                        .expect("set above")
                        .capture(sl.ir.frame)?;
                    Ok(Some(SensorOutputs {
                        frame: capture.frame,
                        depth_gt: capture.depth_gt,
                        labels: capture.labels,
                        seconds: lap.elapsed().as_secs_f64(),
                    }))
                };
                match opts.outputs {
                    SequenceOutputs::All => {
                        let lap = Instant::now();
                        let frame = match gpu {
                            Some(ctx) => {
                                let surface = scene_now.surface.as_ref();
                                let (world, settings) = (&scene_now.world, &scene_now.rgb);
                                match gpu_rgb {
                                    Some(g) => g.set_world(world, surface, settings.frame)?,
                                    None => {
                                        *gpu_rgb = Some(GpuRgb::new(
                                            ctx,
                                            world,
                                            surface,
                                            &scene_now.camera,
                                            settings,
                                        )?)
                                    }
                                }
                                gpu_rgb.as_mut().expect("set above").render(&|| {})?
                            }
                            None => render_rgb(scene_now, &|| {}).0,
                        };
                        spent[0] = lap.elapsed().as_secs_f64();
                        let lap = Instant::now();
                        let sensor = match on_gpu()? {
                            Some(s) => Some(s),
                            None => render_sensor(scene_now, None)?,
                        };
                        spent[1] = lap.elapsed().as_secs_f64();
                        let lap = Instant::now();
                        write_sample_files(
                            scene_now,
                            scene_path,
                            &frame,
                            sensor.as_ref(),
                            &|name| frame_dir.join(name),
                            false,
                            &record,
                        )?;
                        spent[2] = lap.elapsed().as_secs_f64();
                    }
                    SequenceOutputs::Depth => {
                        let lap = Instant::now();
                        let sl = scene_now.sensor.as_ref().expect("checked above");
                        let depth = match on_gpu()? {
                            Some(s) => s.frame.depth,
                            None => sl.capture_depth(&scene_now.world, scene_now.surface.as_ref()),
                        };
                        spent[1] = lap.elapsed().as_secs_f64();
                        // Written while the next frame renders (below).
                        deferred = Some(DepthFrame {
                            meta: depth_frame_meta(scene_now, scene_path, &depth, &record),
                            depth,
                            dir: frame_dir.clone(),
                        });
                    }
                }
                Ok((spent, deferred))
            },
            || {
                // The previous frame's depth files and the next frame's world: serial work
                // beside the parallel sensor.
                let lap = Instant::now();
                let wrote = written.map(|f| f.write()).transpose();
                let write_s = lap.elapsed().as_secs_f64();
                let next = (k + 1 < times.len()).then(|| {
                    let lap = Instant::now();
                    let (surface, offset) = surface_of(k + 1);
                    let world = scene_now.world_at(&surface, offset);
                    (world, surface, lap.elapsed().as_secs_f64())
                });
                (wrote.map(|_| write_s), next)
            },
        );
        let ([rgb_s, sensor_s, write_s], deferred) = done?;
        let (wrote, ahead) = ahead;
        pending = deferred;
        t.rgb_s += rgb_s;
        t.sensor_s += sensor_s;
        t.write_s += write_s + wrote?;
        if let Some((world, surface, seconds)) = ahead {
            t.surface_s += seconds;
            next = Some((world, surface));
        }
        per_frame.push(FrameTruth {
            frame: k,
            t_s: *time,
            container_displacement_m: plan.push.displacement(*time),
            container_offset_m: [offset.x, offset.y],
            surface_variance_m2: plan.surface_variance(&a),
            modal_amplitudes_m: a,
        });
        on_frame();
    }
    let lap = Instant::now();
    if let Some(last) = pending.take() {
        last.write()?;
    }
    let modes: Vec<ModeRecord> = plan
        .driven
        .iter()
        .enumerate()
        .map(|(i, d)| ModeRecord {
            lambda: plan.modes.lambdas[i],
            frequency_hz: d.omega / std::f64::consts::TAU,
            gamma_per_s: d.gamma,
            participation: d.participation,
        })
        .collect();
    let doc = tidy_json(&SequenceRecord {
        format_version: FormatVersion,
        scene: scene_path.to_string_lossy().into_owned(),
        fps,
        frames,
        outputs: opts.outputs,
        liquid: scene.liquid.name.to_string(),
        viscosity_cst: scene.liquid.viscosity_cst,
        oscillates: plan.oscillates,
        push: PushRecord {
            kind: format!("{:?}", desc.push).to_lowercase(),
            distance_m: plan.distance_m(),
            peak_fraction: desc.peak_fraction,
            duration_s: plan.push.push().duration_s(),
            back_and_forth: desc.back_and_forth,
            direction_deg: desc.direction_deg,
            surface_factor: desc.surface_factor,
        },
        surface_radius_m: plan.surface_radius_m,
        modes,
        per_frame,
    })?;
    formats::write_json(&out.join("sequence.json"), &doc)?;
    t.write_s += lap.elapsed().as_secs_f64();
    t.total_s = start.elapsed().as_secs_f64();
    Ok(t)
}

/// A depth-only sequence frame to write: `depth.exr` (sensor depth, IR camera) and `meta.json`
/// into `dir`.
struct DepthFrame {
    dir: PathBuf,
    depth: crate::depth::DepthImage,
    meta: SampleMeta,
}

impl DepthFrame {
    fn write(self) -> Result<()> {
        let d = &self.depth;
        formats::write_depth_exr(&self.dir.join("depth.exr"), d.width, d.height, &d.z)?;
        formats::write_json(&self.dir.join("meta.json"), &tidy_json(&self.meta)?)
    }
}

/// The `meta.json` of a depth-only sequence frame (taken while the scene is at that frame).
fn depth_frame_meta(
    scene: &Scene,
    scene_path: &Path,
    depth: &crate::depth::DepthImage,
    backend: &BackendRecord,
) -> SampleMeta {
    let mut meta = meta(scene, scene_path);
    meta.files = BTreeMap::from([
        ("depth.exr".to_string(), Some(CameraName::Ir)),
        ("meta.json".to_string(), None),
    ]);
    meta.backend = Some(BackendMeta {
        rgb: None,
        sensor: backend.sensor.to_string(),
        adapter: backend.adapter.clone(),
    });
    if let Some(d) = meta.depth.as_mut() {
        d.valid_fraction = Some(f64::from(depth.valid_fraction()));
    }
    meta
}
