//! A sequence of a pushed, sloshing liquid: its plan (the modal model and every frame's
//! amplitudes), the frame loop, and what each frame writes.
//!
//! The loop overlaps two kinds of work. While frame k renders (parallel: the sensor, the RGB
//! camera), the previous frame's depth files are written and frame k + 1's world is built
//! (mostly serial: the moved container split at its surface, and its BVH). The compiled scene
//! never changes: each frame is a [`SceneFrame`] of its own world, surface and index.

use super::dispatch::{BackendRecord, FrameRenderer};
use super::sample::{meta, write_sample_files};
use crate::depth::DepthImage;
use crate::geometry::FreeSurface;
use crate::gpu::GpuContext;
use crate::io::formats;
use crate::io::output_dir::{OutputDir, OutputKind};
use crate::records::meta::{BackendMeta, CameraName, SampleMeta};
use crate::records::sequence::{FrameTruth, ModeRecord, PushRecord, SequenceRecord};
use crate::records::{tidy_json, FormatVersion};
use crate::scene::desc::SloshDesc;
use crate::scene::waterline::WaterlineBand;
use crate::scene::{Invalid, Scene};
use crate::sensor::static_samples::ChangingBox;
use crate::sensor::SceneFrame;
use crate::slosh::sequence::SloshPlan;
use crate::world::World;
use anyhow::{Context, Result};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::time::Instant;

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
    scene: &Scene,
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
    pub desc: SloshDesc,
    /// Modes, oscillators and push.
    pub plan: SloshPlan,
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
    scene: &Scene,
    scene_path: &Path,
    out: &Path,
    opts: &SequenceOptions,
    gpu: Option<&GpuContext>,
    on_frame: &dyn Fn(),
) -> Result<SequenceTimings> {
    let start = Instant::now();
    let plan = plan_sequence(scene, scene_path, opts)?;
    let band = waterline_band(scene, &plan)
        .map_err(|e| anyhow::anyhow!("{}: {}: {}", scene_path.display(), e.field, e.message))?;
    let mut t = SequenceTimings {
        frames: opts.frames,
        model_s: start.elapsed().as_secs_f64(),
        ..Default::default()
    };
    let frames_dir = out.join("frames");
    std::fs::create_dir_all(&frames_dir)
        .with_context(|| format!("cannot create {}", frames_dir.display()))?;
    let writer = FrameWriter {
        scene,
        scene_path,
        outputs: opts.outputs,
        backend: BackendRecord::all_on(gpu),
    };
    let motion = Motion {
        scene,
        scene_path,
        plan: &plan,
        band: &band,
    };
    let mut renderer = FrameRenderer::new(scene, gpu);
    let mut per_frame = Vec::new();
    // A depth-only frame rendered but not yet written.
    let mut pending: Option<DepthFrame> = None;
    let mut next = Some(motion.moved(0));
    t.surface_s += next.as_ref().map_or(0.0, |m| m.seconds);
    for k in 0..plan.times.len() {
        let moved = next.take().context("the frame was built ahead")?;
        let world = moved.world.map_err(|e| motion.frame_error(k, e))?;
        let frame = SceneFrame {
            index: k as u32,
            world: &world,
            surface: Some(&moved.surface),
        };
        let frame_dir = frames_dir.join(format!("{k:05}"));
        std::fs::create_dir(&frame_dir)
            .with_context(|| format!("cannot create {}", frame_dir.display()))?;
        let written = pending.take();
        renderer.set_changing(motion.changing(k, &moved.surface));
        let renderer = &mut renderer;
        // The frame's parallel rendering beside the serial work: the previous frame's depth
        // files and the next frame's world.
        let (done, (wrote, ahead)) = rayon::join(
            || writer.render(renderer, &frame, &frame_dir),
            || {
                let lap = Instant::now();
                let wrote = written.map(DepthFrame::write).transpose();
                let write_s = lap.elapsed().as_secs_f64();
                let ahead = (k + 1 < plan.times.len()).then(|| motion.moved(k + 1));
                (wrote.map(|_| write_s), ahead)
            },
        );
        let (spent, deferred) = done?;
        pending = deferred;
        t.add_frame(&spent, wrote?);
        if let Some(m) = ahead {
            t.surface_s += m.seconds;
            next = Some(m);
        }
        per_frame.push(motion.truth(k));
        on_frame();
    }
    let lap = Instant::now();
    if let Some(last) = pending.take() {
        last.write()?;
    }
    let record = sequence_record(scene, scene_path, opts, &plan, per_frame);
    formats::write_json(&out.join("sequence.json"), &tidy_json(&record)?)?;
    t.write_s += lap.elapsed().as_secs_f64();
    t.total_s = start.elapsed().as_secs_f64();
    Ok(t)
}

/// How the scene moves from frame to frame: the pushed container's offset and its liquid's
/// surface, from the sequence's plan.
struct Motion<'a> {
    scene: &'a Scene,
    scene_path: &'a Path,
    plan: &'a SequencePlan,
    /// The container split once for every frame's surface.
    band: &'a WaterlineBand,
}

/// The container split for the band of heights that every frame's surface stays in. A frame's
/// surface is linear in its modal amplitudes, so its elevation is at most Σᵢ |aᵢ| Eᵢ, where Eᵢ
/// bounds mode i's surface of unit amplitude ([`FreeSurface::elevation_bound`]); a frame whose
/// surface still left the band would get the whole container split instead.
pub fn waterline_band(scene: &Scene, plan: &SequencePlan) -> Result<WaterlineBand, Invalid> {
    let reach = scene.container_reach_m();
    let modes = plan.amplitudes.len();
    let unit_bound: Vec<f64> = (0..modes)
        .map(|i| {
            let mut unit = vec![0.0; modes];
            unit[i] = 1.0;
            plan.plan
                .surface(&unit, glam::Vec2::ZERO)
                .elevation_bound(reach) as f64
        })
        .collect();
    let frames = plan.times.len();
    let elevation = (0..frames)
        .map(|k| {
            (0..modes)
                .map(|i| plan.amplitudes[i][k].abs() * unit_bound[i])
                .sum::<f64>()
        })
        .fold(0.0f64, f64::max) as f32;
    let z = plan
        .plan
        .surface(&vec![0.0; modes], glam::Vec2::ZERO)
        .mean_z();
    scene.waterline_band(z - elevation, z + elevation)
}

/// Frame k's moving parts, built ahead of its rendering.
struct MovedFrame {
    /// The world: the moved container split at its surface (the error names the frame later).
    world: Result<World, Invalid>,
    /// The liquid's free surface.
    surface: FreeSurface,
    /// Time taken to build them, seconds.
    seconds: f64,
}

impl Motion<'_> {
    /// `amplitudes[mode]` of frame `k`, metres at the wall.
    fn amplitudes_at(&self, k: usize) -> Vec<f64> {
        self.plan.amplitudes.iter().map(|m| m[k]).collect()
    }

    /// The world and surface of frame `k`.
    fn moved(&self, k: usize) -> MovedFrame {
        let lap = Instant::now();
        let plan = &self.plan.plan;
        let (world, surface) = crate::profile::timed(crate::profile::Stage::FrameMotion, || {
            let offset = plan.offset_at(self.plan.times[k]);
            let surface = plan.surface(&self.amplitudes_at(k), offset);
            (self.band.world_at(self.scene, &surface, offset), surface)
        });
        MovedFrame {
            world,
            surface,
            seconds: lap.elapsed().as_secs_f64(),
        }
    }

    /// Where frame `k` may differ from the frame before it, when only its liquid moves: its
    /// container stands where it stood (bit for bit) and its surface stays in the band. `None`
    /// while the push moves the container, and in frame 0.
    fn changing(&self, k: usize, surface: &FreeSurface) -> Option<ChangingBox> {
        let times = &self.plan.times;
        let offset = self.plan.plan.offset_at(times[k]);
        let at_rest = k > 0 && self.plan.plan.offset_at(times[k - 1]) == offset;
        if !(at_rest && self.band.holds(surface)) {
            return None;
        }
        let (lo, hi) = self.band.changing_bounds(offset)?;
        Some(ChangingBox::new(lo, hi))
    }

    /// The error of frame `k` whose world could not be built.
    fn frame_error(&self, k: usize, e: Invalid) -> anyhow::Error {
        anyhow::anyhow!(
            "{}: frame {k}: {}: {}",
            self.scene_path.display(),
            e.field,
            e.message
        )
    }

    /// The truth of frame `k` that `sequence.json` records.
    fn truth(&self, k: usize) -> FrameTruth {
        let (plan, time) = (&self.plan.plan, self.plan.times[k]);
        let a = self.amplitudes_at(k);
        let offset = plan.offset_at(time);
        FrameTruth {
            frame: k,
            t_s: time,
            container_displacement_m: plan.push.displacement(time),
            container_offset_m: [offset.x, offset.y],
            surface_variance_m2: plan.surface_variance(&a),
            modal_amplitudes_m: a,
        }
    }
}

/// Time one frame spent rendering and writing, seconds.
#[derive(Clone, Copy, Debug, Default)]
struct FrameSpent {
    rgb_s: f64,
    sensor_s: f64,
    write_s: f64,
}

impl SequenceTimings {
    /// Adds a frame's times and the time spent writing the previous frame beside it.
    fn add_frame(&mut self, spent: &FrameSpent, wrote_previous_s: f64) {
        self.rgb_s += spent.rgb_s;
        self.sensor_s += spent.sensor_s;
        self.write_s += spent.write_s + wrote_previous_s;
    }
}

/// Renders a sequence's frames and writes (or defers) their files.
struct FrameWriter<'a> {
    scene: &'a Scene,
    scene_path: &'a Path,
    outputs: SequenceOutputs,
    backend: BackendRecord,
}

impl FrameWriter<'_> {
    /// Renders `frame` into `dir`: with `All` its files are written now; a depth-only frame is
    /// returned to be written while the next frame renders.
    fn render(
        &self,
        renderer: &mut FrameRenderer,
        frame: &SceneFrame,
        dir: &Path,
    ) -> Result<(FrameSpent, Option<DepthFrame>)> {
        let mut spent = FrameSpent::default();
        match self.outputs {
            SequenceOutputs::All => {
                let lap = Instant::now();
                let image = renderer.rgb(frame)?;
                spent.rgb_s = lap.elapsed().as_secs_f64();
                let lap = Instant::now();
                let sensor = renderer.sensor(frame)?;
                spent.sensor_s = lap.elapsed().as_secs_f64();
                let lap = Instant::now();
                write_sample_files(
                    self.scene,
                    self.scene_path,
                    frame.index,
                    &image,
                    sensor.as_ref(),
                    &|name| dir.join(name),
                    false,
                    &self.backend,
                )?;
                spent.write_s = lap.elapsed().as_secs_f64();
                Ok((spent, None))
            }
            SequenceOutputs::Depth => {
                let lap = Instant::now();
                let sensor = self
                    .scene
                    .sensor
                    .as_ref()
                    .context("a depth-only sequence needs a sensor (checked by its plan)")?;
                let depth = renderer.depth(sensor, frame)?;
                spent.sensor_s = lap.elapsed().as_secs_f64();
                let deferred = DepthFrame {
                    meta: self.depth_frame_meta(frame.index, &depth),
                    depth,
                    dir: dir.to_path_buf(),
                };
                Ok((spent, Some(deferred)))
            }
        }
    }

    /// The `meta.json` of depth-only frame `index`.
    fn depth_frame_meta(&self, index: u32, depth: &DepthImage) -> SampleMeta {
        let mut meta = meta(self.scene, self.scene_path, index);
        meta.files = BTreeMap::from([
            ("depth.exr".to_string(), Some(CameraName::Ir)),
            ("meta.json".to_string(), None),
        ]);
        meta.backend = Some(BackendMeta {
            rgb: None,
            sensor: self.backend.sensor.to_string(),
            adapter: self.backend.adapter.clone(),
        });
        if let Some(d) = meta.depth.as_mut() {
            d.valid_fraction = Some(f64::from(depth.valid_fraction()));
        }
        meta
    }
}

/// A depth-only sequence frame to write: `depth.exr` (sensor depth, IR camera) and `meta.json`
/// into `dir`.
struct DepthFrame {
    dir: PathBuf,
    depth: DepthImage,
    meta: SampleMeta,
}

impl DepthFrame {
    fn write(self) -> Result<()> {
        let _timer = crate::profile::start(crate::profile::Stage::Write);
        let d = &self.depth;
        formats::write_depth_exr(&self.dir.join("depth.exr"), d.width, d.height, &d.z)?;
        formats::write_json(&self.dir.join("meta.json"), &tidy_json(&self.meta)?)
    }
}

/// `sequence.json`: the sequence's settings, its modes and push, and every frame's truth.
fn sequence_record(
    scene: &Scene,
    scene_path: &Path,
    opts: &SequenceOptions,
    plan: &SequencePlan,
    per_frame: Vec<FrameTruth>,
) -> SequenceRecord {
    let (desc, slosh) = (&plan.desc, &plan.plan);
    let modes: Vec<ModeRecord> = slosh
        .driven
        .iter()
        .enumerate()
        .map(|(i, d)| ModeRecord {
            lambda: slosh.modes.lambdas[i],
            frequency_hz: d.omega / std::f64::consts::TAU,
            gamma_per_s: d.gamma,
            participation: d.participation,
        })
        .collect();
    SequenceRecord {
        format_version: FormatVersion,
        scene: scene_path.to_string_lossy().into_owned(),
        fps: opts.fps,
        frames: opts.frames,
        outputs: opts.outputs,
        liquid: scene.liquid.name.to_string(),
        viscosity_cst: scene.liquid.viscosity_cst,
        oscillates: slosh.oscillates,
        push: PushRecord {
            kind: format!("{:?}", desc.push).to_lowercase(),
            distance_m: slosh.distance_m(),
            peak_fraction: desc.peak_fraction,
            duration_s: slosh.push.push().duration_s(),
            back_and_forth: desc.back_and_forth,
            direction_deg: desc.direction_deg,
            surface_factor: desc.surface_factor,
        },
        surface_radius_m: slosh.surface_radius_m,
        modes,
        per_frame,
    }
}
